"""``sb3-hopper reproduce`` on this machine: plan the missing (row, seed) runs of a protocol, run them on a local
process pool, write the table and the figure.

A run is written to ``OUT/runs/ROW/seedS/`` in one rename of a finished temporary folder, so a table never
reads a half-written run. A rerun reuses a run only when what it was made under (its ``result.json``'s
``spec``; for a run of before that record, the folder's ``protocol.json``) matches what is asked, and stops
with a message otherwise (``redo=True`` / ``--redo`` moves such runs to ``OUT/superseded/`` and trains them
again). A run of before ``config.yml`` cannot be checked against an entry edited since: it is reused with a
warning, and redone with ``--redo``. A corrupt run is redone, its folder moved aside. One reproduction at a
time writes to a folder (a lock); its workers die with it. :func:`run_jobs` runs any list of (row, seed,
protocol) jobs, each in a process of its own: a worker that crashes or is killed fails its run only.
"""

import contextlib
import ctypes
import errno
import fcntl
import multiprocessing
import os
import shutil
import signal
import stat
import sys
import time
import traceback
from collections.abc import Callable, Iterator, Sequence
from dataclasses import replace
from multiprocessing.connection import wait
from pathlib import Path
from typing import IO, Any

import torch as th
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

from sb3_hopper.callbacks import checkpoint
from sb3_hopper.common.files import own_files, read_json
from sb3_hopper.experiments.folder import FolderError, to_stderr, work_dir, write_record
from sb3_hopper.experiments.judge import (
    check_folders,
    check_ours,
    check_planned,
    check_protocol_change,
    differences,
    made_under_another,
    read_run,
    record_protocol,
    resumable,
    scan,
    steps_left,
    stopped_differences,
    whole_work,
)
from sb3_hopper.experiments.protocol import Protocol, check_protocol, counted, result_row, run_dir, run_spec
from sb3_hopper.experiments.report import write_diagnostics_plots, write_plot, write_table, write_train_log_plots
from sb3_hopper.registry import SAC
from sb3_hopper.run import STOP_SIGNALS, build, run


class ReproduceError(ValueError):
    """A reproduction that cannot start as asked: the folder is in use, or runs there were made under another protocol."""


# Timesteps trained by the runs of this process tree, shown by the parent's progress bar (set in each worker)
_STEPS: Any = None
_STEP_REPORT = 500


class CountSteps(BaseCallback):
    """Adds the run's timesteps to the process tree's shared counter every few hundred steps (the progress bar's)."""

    def __init__(self) -> None:
        super().__init__()
        self._reported = 0

    def _on_step(self) -> bool:
        if _STEPS is not None and self.num_timesteps - self._reported >= _STEP_REPORT:
            with _STEPS.get_lock():
                _STEPS.value += self.num_timesteps - self._reported
            self._reported = self.num_timesteps
        return True


def _die_with_parent() -> None:
    """Ask Linux to end this process when its parent dies (PR_SET_PDEATHSIG), and end it now if the parent is gone."""
    parent = os.getppid()
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG = 1
    if os.getppid() != parent:
        os._exit(1)


def train_run(row: str, seed: int, protocol: Protocol, out: Path, progress_bar: bool = False) -> dict[str, Any]:
    """
    Train one (row, seed) through :func:`sb3_hopper.run.run` into a temporary folder, renamed whole when it is done;
    skipped when already there. A temporary folder left by a run stopped mid-way resumes from its last checkpoint
    where it is one of this run's (:func:`~sb3_hopper.experiments.judge.resumable`, the ``resume`` judge it gives
    :func:`~sb3_hopper.run.run`). A whole run of this spec and entry there (its process stopped between its
    ``result.json`` and the rename, :func:`~sb3_hopper.experiments.judge.whole_work`) is renamed, not trained again.
    Else the run starts anew: a folder of another protocol or entry (``--redo``, an edit) that holds a checkpoint or a
    whole run moves to ``OUT/superseded/``, as a finished run of before does, with a warning line saying how it differs,
    so what was trained is not deleted; one with neither (a failed try, a stop before the first checkpoint) is removed.
    A file in the place of the temporary folder is a FolderError naming it (nothing is removed).
    """
    final = run_dir(out, result_row(row, protocol), seed)
    if (final / "result.json").is_file():
        return read_json(final / "result.json")
    one_thread()
    work = work_dir(out, row, seed, protocol)
    spec = run_spec(row, seed, protocol)
    whole = whole_work(out, row, seed, protocol)
    if whole is not None:  # a run whose process stopped between its last write and the rename below
        checkpoint.remove(work)
        shutil.rmtree(final, ignore_errors=True)
        os.replace(work, final)
        return whole
    check_folders(out, [result_row(row, protocol)])  # a file in the place of work: a sentence, nothing removed
    if work.exists() and resumable(work, spec) is None:
        if checkpoint.find(work) is not None or (work / "result.json").is_file():  # of another spec or entry: kept
            why = "; ".join(stopped_differences(work, spec)) or "a whole run of another spec or entry"
            target = set_aside(out, work)
            to_stderr(f"warning: {work} holds a stopped run of another spec or entry ({why}): it is moved to {target} "
                      "and the run starts from the start")  # fmt: skip
        else:  # no checkpoint (none yet, or checkpoint_freq=0): nothing to resume, as a failed try leaves it
            shutil.rmtree(work, ignore_errors=True)
    if work.is_dir():  # resumed: its files (a cp -rs or cp -al copy's, linked to another folder's) are made its own
        own_files(work)
    result = run(spec, work, callbacks=[CountSteps()], progress_bar=progress_bar, resume=resumable)
    shutil.rmtree(final, ignore_errors=True)
    os.replace(work, final)  # the run appears whole, or not at all
    return result


# XLA's flags for one thread (the SBX engine's JAX reads them when it starts)
XLA_ONE_THREAD = "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"


def one_thread() -> None:
    """
    One compute thread for the run in this process: torch's, and JAX's when its backend has not started yet (it reads
    ``XLA_FLAGS`` then; flags set by the user are kept). Runs side by side on shared cores thrash with a pool each.
    """
    th.set_num_threads(1)
    if not _jax_started():
        os.environ.setdefault("XLA_FLAGS", XLA_ONE_THREAD)


def _jax_started() -> bool:
    """Whether JAX's backend is up in this process (importing JAX, as reading the SBX engine's class does, is not)."""
    bridge = sys.modules.get("jax._src.xla_bridge")
    return bool(getattr(bridge, "_backends", None))


def _worker(row: str, seed: int, protocol: Protocol, out: str, progress_bar: bool = False) -> dict[str, Any]:
    try:
        return train_run(row, seed, protocol, Path(out), progress_bar=progress_bar)
    except Exception:
        return {"row": row, "seed": seed, "error": traceback.format_exc(limit=5)}


def plan(
    protocol: Protocol, out: Path, redo: bool = False, echo: Callable[[str], None] = print
) -> tuple[list[tuple[str, int]], list[dict[str, Any]]]:
    """
    The (row, seed) runs still to do, and the results of those to reuse.

    The folder must be one of ours (:func:`~sb3_hopper.experiments.judge.check_ours`), of the env and protocol of
    ``protocol`` (its record's :data:`~sb3_hopper.experiments.folder.FOLDER_FIELDS`), and hold no two runs of one
    identity; else a ReproduceError says so before anything is trained. With ``redo`` a folder of another protocol
    takes this one: each of its runs made under another moves to ``OUT/superseded/`` (and is trained again when this
    call asks for it). A run is reused only when its record matches ``protocol``; one that does not raises a
    ReproduceError naming the runs and the differences (with ``redo``: it is moved aside and done again); a corrupt
    one, or one whose record is of another row or seed than its folder, is moved aside with a warning and done again.
    A run without ``config.yml`` (made before it was written) is reused with a warning that its entry is unchecked,
    and with ``redo`` done again.
    """
    todo, reused, aside = survey(protocol, out, redo, echo)
    for folder in aside:
        set_aside(out, folder)
    return todo, reused


def set_aside(out: Path, folder: Path) -> Path:
    """Move the run folder ``folder`` (under ``out/runs/``) to ``out/superseded/TIME/`` (``TIME-2``, ... where a move of
    the same second is there), keeping its path under ``runs/``; return where it went."""
    stamp = time.strftime("%Y%m%d-%H%M%S")
    for index in range(1, 1000):
        target = out / "superseded" / (stamp if index == 1 else f"{stamp}-{index}") / folder.relative_to(out / "runs")
        if not target.exists():
            break
    target.parent.mkdir(parents=True, exist_ok=True)
    os.replace(folder, target)
    return target


def survey(
    protocol: Protocol, out: Path, redo: bool = False, echo: Callable[[str], None] = print, dry: bool = False
) -> tuple[list[tuple[str, int]], list[dict[str, Any]], list[Path]]:
    """:func:`plan`'s checks and answer, with nothing moved: the runs to do, the results to reuse, and the run folders
    that ``plan`` moves to ``superseded/`` (what ``--dry-run`` reports is what the run itself would do)."""
    record = ours(out)
    if record is not None and (out / "runs").is_dir():
        try:
            scan(out, warn=lambda _: None)  # two runs of one identity: refused before anything is trained
        except FolderError as error:
            raise ReproduceError(str(error)) from None
    legacy = record_protocol(record) if record is not None else None
    try:
        changed = check_protocol_change(out, legacy, protocol, redo)
    except FolderError as error:
        raise ReproduceError(str(error)) from None
    todo, reused, mismatched, aside = [], [], [], []
    unrecorded: dict[str, int] = {}  # a row's reused runs made before config.yml
    for row in protocol.rows:
        for seed in protocol.seeds:
            folder = run_dir(out, result_row(row, protocol), seed)
            if not folder.exists():
                todo.append((row, seed))
                continue
            result, problem, differences_ = read_run(folder, row, seed, protocol, legacy)
            if result is None:
                moved = (
                    "it would move to superseded/ and be done again" if dry else "it is moved to superseded/ and done again"
                )
                echo(f"warning: {folder} is not a whole run ({problem}): {moved}")
                aside.append(folder)
                todo.append((row, seed))
                continue
            unchecked = not (folder / "config.yml").is_file()  # made before it: its entry's keys are not known
            if redo and (differences_ or unchecked):
                aside.append(folder)
                todo.append((row, seed))
            elif differences_:
                mismatched.append(f"{folder.relative_to(out)} ({'; '.join(differences_)})")
            else:
                reused.append(result)
                if unchecked:
                    unrecorded[row] = unrecorded.get(row, 0) + 1
    try:  # a run of this call's that a folder of another name records: refused before it is trained twice
        check_folders(out, [result_row(row, protocol) for row in protocol.rows])
        check_planned(out, [(result_row(row, protocol), seed) for row, seed in todo])
    except FolderError as error:
        raise ReproduceError(str(error)) from None
    if mismatched:
        shown = "; ".join(mismatched[:3]) + (f"; and {len(mismatched) - 3} more" if len(mismatched) > 3 else "")
        raise ReproduceError(
            f"{out} holds {counted(len(mismatched), 'run')} made under another protocol: {shown}. Give the protocol they were "
            "made under, another --out, or --redo to train them again (the old runs move to superseded/)"
        )
    if changed:  # --redo on a folder of another protocol: the runs this call does not ask for move aside too
        asked = {run_dir(out, result_row(row, protocol), seed) for row in protocol.rows for seed in protocol.seeds}
        others = made_under_another(out, protocol, legacy, asked)
        if others:
            echo(f"warning: {out} holds {counted(len(others), 'run')} that this call does not ask for, made under the "
                 f"folder's protocol of before ({_first_five(out, others)}): they move to superseded/ and are not "
                 "trained again")  # fmt: skip
            aside += others
    for row, count in unrecorded.items():
        echo(
            f"warning: {out} holds {counted(count, 'run')} of {row} with no entry keys (made before config.yml), reused as "
            "runs of the entry as it reads now, unchecked; --redo trains them again"
        )
    return todo, reused, aside


def _first_five(out: Path, folders: list[Path]) -> str:
    """The first five of ``folders``, relative to ``out`` and comma-separated, with ``...`` where there are more."""
    return ", ".join(str(folder.relative_to(out)) for folder in folders[:5]) + (", ..." if len(folders) > 5 else "")


def ours(out: Path) -> dict[str, Any] | None:
    """The record of ``out``, a results folder of ours (None: a new one); a ReproduceError for any other path."""
    try:
        return check_ours(out)
    except FolderError as error:
        raise ReproduceError(str(error)) from None


def _unmade(out: Path, error: OSError) -> ReproduceError:
    return ReproduceError(f"--out {out} cannot be made ({error.strerror or error}): give a folder that can be created")


def _in_use(out: Path, lock: IO[str]) -> ReproduceError:
    lock.seek(0)
    holder = lock.read().strip() or "another process"
    return ReproduceError(f"{out} is being written by another reproduction ({holder}): wait for it to end, or stop it")


def check_writable(out: Path) -> None:
    """What :func:`folder_lock` refuses, with nothing made: ``out`` cannot be created, or another reproduction holds it
    (a lock that is a symbolic link holds nothing here: the run replaces it)."""
    ours(out)
    lock_path = out / ".lock"
    kind = _lock_kind(lock_path)
    if kind is not None:
        if kind != "link":
            _refuse_if_held(out, lock_path)
        return
    parent = out
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise _unmade(out, NotADirectoryError(errno.ENOTDIR, os.strerror(errno.ENOTDIR)))
    if not os.access(parent, os.W_OK | os.X_OK):
        raise _unmade(out, PermissionError(errno.EACCES, os.strerror(errno.EACCES)))


def _lock_kind(path: Path) -> str | None:
    """What ``OUT/.lock`` is, its links not followed: None (absent), ``"own"`` (a file of one name), ``"shared"`` (a
    file of other names too: a ``cp -al`` copy's), ``"link"`` (a symbolic link, or another kind of file).

    :raises ReproduceError: it is a folder (a lock is a file; nothing there is replaced)
    """
    try:
        info = os.lstat(path)
    except (FileNotFoundError, NotADirectoryError):  # no folder there yet (or a file in its path: said elsewhere)
        return None
    if stat.S_ISDIR(info.st_mode):
        raise ReproduceError(f"{path} is a folder: a results folder's lock is a file of that name; move the folder away")
    if not stat.S_ISREG(info.st_mode):
        return "link"
    return "own" if info.st_nlink == 1 else "shared"


def _refuse_if_held(out: Path, path: Path) -> None:
    """A ReproduceError where a process holds the lock file ``path`` (read, not followed, never written)."""
    with os.fdopen(os.open(path, os.O_RDONLY | os.O_NOFOLLOW), "r") as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise _in_use(out, lock) from None
        fcntl.flock(lock, fcntl.LOCK_UN)


def _lock(out: Path) -> IO[str]:
    """
    ``OUT/.lock`` opened and locked for this reproduction, never through a link. A lock that is a symbolic link (a
    ``cp -rs`` copy's, or any) or a file shared with another folder (``cp -al``) is first replaced by a file of this
    folder's own: what it leads to is never truncated or written, and a copy is never locked with its original (a
    shared lock that a process holds is refused as in use, not replaced). The check and the replacement hold a lock
    on the folder itself, so that two reproductions started together lock one file.

    :raises ReproduceError: another reproduction holds it, or ``.lock`` is a folder
    :raises OSError: it cannot be opened or replaced (a folder without write permission)
    """
    path = out / ".lock"
    folder = os.open(out, os.O_RDONLY | os.O_DIRECTORY)
    try:
        deadline = time.monotonic() + 10.0  # held for a few system calls by a reproduction: a longer hold is another's
        while True:  # released when the descriptor is closed, below
            try:
                fcntl.flock(folder, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() > deadline:
                    raise ReproduceError(f"{out} is locked by another process (a lock on the folder itself): wait for it "
                                         "to end, or stop it") from None  # fmt: skip
                time.sleep(0.05)
        kind = _lock_kind(path)
        if kind == "shared":
            _refuse_if_held(out, path)
        if kind in (None, "own"):
            lock = os.fdopen(os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o666), "r+")
        else:  # the link, or this folder's name of the shared file, is replaced: what it leads to is untouched
            fresh = out / f".lock.{os.getpid()}.tmp"
            with contextlib.suppress(FileNotFoundError):
                fresh.unlink()
            lock = os.fdopen(os.open(fresh, os.O_RDWR | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o666), "r+")
            os.replace(fresh, path)
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            error = _in_use(out, lock)
            lock.close()
            raise error from None
        return lock
    finally:
        os.close(folder)


@contextlib.contextmanager
def folder_lock(out: Path) -> Iterator[None]:
    """Hold ``OUT/.lock`` while a reproduction writes to ``out``: a second one is refused (the lock goes with the
    process that holds it, and with its workers), and so is a path that is not a results folder of ours. The lock is
    this folder's own file (:func:`_lock`): a link there is replaced, never followed."""
    ours(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise _unmade(out, error) from None
    with _lock(out) as lock:
        lock.seek(0)
        lock.truncate()
        lock.write(f"process {os.getpid()}, since {time.strftime('%Y-%m-%d %H:%M:%S')}\n")
        lock.flush()
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def calibrate(protocol: Protocol, steps: int = 600) -> dict[str, float]:
    """
    Training steps per second of each row on a short run (SAC with its updates starting at once).

    The rate counts the steps the run took (``num_timesteps``), not ``steps``: an on-policy model collects whole
    rollouts, so ``learn(steps)`` takes up to a rollout more (PPO's 512-step rollout, 1024 steps for 600). The clock
    starts after a warm-up that holds a SAC model's first updates: the SBX engine compiles its update then, which
    took longer than the 600 steps themselves and halved the estimate.
    """
    one_thread()
    rates = {}
    for row in protocol.rows:
        spec = run_spec(row, 0, protocol)
        warmup = 100
        if issubclass(spec.record.algo_class, OffPolicyAlgorithm):  # its updates from the start, the first (SBX
            # compiles it) before the clock: learn ends the rollout it is in, whatever train_freq, and trains after it.
            # Without it the rate is of the random steps before learning_starts (CrossQ's 5000: 100 x too fast)
            early = {"learning_starts": 100, **({"start_steps": 100} if spec.record.family == SAC else {})}
            spec = replace(spec, overrides={**spec.overrides, **early})
            warmup = 200
        _, _, model = build(spec)
        model.learn(warmup)
        before, start = model.num_timesteps, time.perf_counter()
        model.learn(steps, reset_num_timesteps=False)
        rates[row] = (model.num_timesteps - before) / (time.perf_counter() - start)
    return rates


# One run for run_jobs: (row, seed, protocol, results folder)
Job = tuple[str, int, Protocol, Path]


def _import_envs(env_ids: set[str]) -> None:
    """
    Import the module of each env id's entry point in this process, before the workers are forked: they inherit it,
    instead of importing it each. Importing gymnasium's MuJoCo envs also imports ``glfw``, which runs a ``python -c``
    version probe; in a worker, Ctrl-C (which the workers ignore, and so does the probe) stops the worker under the probe,
    which then prints a BrokenPipeError traceback into the user's terminal. An id that does not resolve is left for the
    run to report.
    """
    import gymnasium as gym
    from gymnasium.envs.registration import load_env_creator

    for env_id in sorted(env_ids):
        with contextlib.suppress(Exception):
            entry_point = gym.spec(env_id).entry_point
            if isinstance(entry_point, str):
                load_env_creator(entry_point)


def _child(job: Job, connection: Any, counter: Any) -> None:
    """A worker process's body: one run, its result sent back (an exception is a failed run's result)."""
    global _STEPS
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    # SIGTERM (the parent stopping its workers, or PR_SET_PDEATHSIG) and SIGHUP end a worker at once: the parent's
    # handlers (sb3-hopper's, which stop a command as Ctrl-C does) are not a worker's. One ignored (nohup) stays so
    for signum in (signal.SIGTERM, signal.SIGHUP):
        if signal.getsignal(signum) is not signal.SIG_IGN:
            signal.signal(signum, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)  # blocked by the parent around the fork
    _die_with_parent()
    _STEPS = counter
    row, seed, protocol, out = job
    connection.send(_worker(row, seed, protocol, str(out)))
    connection.close()


def run_jobs(jobs: Sequence[Job], workers: int | None = None, retries: int = 0) -> list[dict[str, Any]]:
    """
    Run ``jobs`` through :func:`train_run`, ``workers`` at a time, each in a process of its own (one worker: in this
    process), with one progress bar over them. A run that raises, or whose process crashes or is killed, is a failed
    run's result (an ``error`` key) and the others go on. On Ctrl-C no new run starts, the running ones are stopped
    (their temporary folders are never read) and KeyboardInterrupt goes on, with the results so far in its ``args``.

    :param jobs: ``(row, seed, protocol, out)`` tuples (several protocols and folders may mix)
    :param workers: parallel runs (default: the CPU count)
    :param retries: how many times a failed run is tried again (its process crashed or was killed, or it raised)
    :return: a result per job, in the order they finished
    """
    from tqdm.auto import tqdm

    show = bool(jobs) and sys.stderr.isatty()
    bar = tqdm(total=len(jobs), desc="runs", unit="run", disable=not show)
    if retries < 0:
        raise ValueError(f"retries={retries!r} is invalid: expected an integer >= 0")
    results: list[dict[str, Any]] = []
    result: dict[str, Any] | None
    tries: dict[int, int] = {}  # job index -> runs tried
    if (workers or os.cpu_count() or 1) == 1:
        try:
            for row, seed, protocol, out in jobs:
                bar.set_postfix_str(f"{row} seed {seed}")
                done = _worker(row, seed, protocol, str(out), show)
                for _ in range(retries):
                    if "error" not in done:
                        break
                    done = _worker(row, seed, protocol, str(out), show)
                results.append(done)
                bar.update()
        except KeyboardInterrupt as interrupt:
            interrupt.args = (results,)
            raise
        finally:
            bar.close()
        return results
    _import_envs({protocol.env_id for _, _, protocol, _ in jobs})
    context = multiprocessing.get_context("fork")
    counter = context.Value("q", 0)
    total_steps = sum(protocol.timesteps for _, _, protocol, _ in jobs)
    waiting = list(enumerate(jobs))
    running: dict[Any, tuple[Any, Any, tuple[int, Job]]] = {}  # sentinel -> (process, connection, (index, job))
    last = ""
    try:
        while waiting or running:
            while waiting and len(running) < (workers or os.cpu_count() or 1):
                index, job = waiting.pop(0)
                tries[index] = tries.get(index, 0) + 1
                receive, send = context.Pipe(duplex=False)
                process = context.Process(target=_child, args=(job, send, counter), daemon=True)
                # A stop signal between the fork and the child's own handlers would reach the child: block them meanwhile
                signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
                try:
                    process.start()
                finally:
                    signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)
                send.close()
                running[process.sentinel] = (process, receive, (index, job))
            for sentinel in wait(list(running), timeout=2.0):
                process, receive, (index, job) = running.pop(sentinel)  # type: ignore[index]
                row, seed = job[0], job[1]
                result = None
                with contextlib.suppress(EOFError, OSError):
                    if receive.poll():
                        result = receive.recv()
                process.join()
                if result is None:  # no result: the process died without one
                    how = (
                        f"killed by signal {-process.exitcode}"
                        if (process.exitcode or 0) < 0
                        else f"exit code {process.exitcode}"
                    )
                    result = {"row": row, "seed": seed, "error": f"its worker process ended without a result ({how})"}
                if "error" in result and tries[index] <= retries:
                    waiting.append((index, job))  # tried again, later
                    continue
                results.append(result)
                bar.update()
                if "error" not in result:
                    last = f"; last: {result['row']} seed {result['seed']} {result['performance']:.0f}"
            # The running runs' steps, over all runs still to do
            bar.set_postfix_str(f"steps {counter.value}/{total_steps}{last}")
    except KeyboardInterrupt as interrupt:
        for process, _, _ in running.values():
            process.terminate()
        for process, _, _ in running.values():
            process.join()
        interrupt.args = (results,)
        raise
    finally:
        bar.close()
    return results


def reproduce(
    protocol: Protocol,
    out: Path,
    workers: int | None = None,
    echo: Callable[[str], None] = print,
    redo: bool = False,
    retries: int = 0,
) -> list[dict[str, Any]]:
    """
    Run every missing (row, seed) of ``protocol`` into ``out``, ``workers`` at a time, then write the table and figure.

    :param retries: how many times a failed run is tried again
    :param redo: train again the runs made under another protocol (they move to ``OUT/superseded/``), instead of stopping
    :return: the results of the runs (reused ones included); failures have an ``error`` key
    :raises ReproduceError: the folder is in use, or holds runs of another protocol (without ``redo``)
    :raises KeyboardInterrupt: on Ctrl-C, once the running runs are stopped (the message says how to resume)
    :raises ValueError: an override that no row takes, or a value a row's entry rejects (before ``out`` is made)
    """
    check_protocol(protocol)
    with folder_lock(out):
        todo, results = start(protocol, out, redo, echo)
        on = counted(workers or os.cpu_count() or 1, "worker")
        echo(f"{counted(len(results), 'run')} already there, {len(todo)} to run on {on}")
        try:
            results += run_jobs([(row, seed, protocol, out) for row, seed in todo], workers, retries)
        except KeyboardInterrupt as interrupt:
            done = len(interrupt.args[0]) if interrupt.args else 0
            echo(f"interrupted: {counted(len(results) + done, 'run')} done, {len(todo) - done} not; "
                 "the same command resumes the missing ones")  # fmt: skip
            raise
        return finish(out, results, echo)


def start(
    protocol: Protocol, out: Path, redo: bool = False, echo: Callable[[str], None] = print
) -> tuple[list[tuple[str, int]], list[dict[str, Any]]]:
    """Check the folder and the runs already in ``out`` (:func:`plan`), then write its record (``protocol.json``: made
    with the folder, the rows, seeds and entries of this call added); return the runs still to do and the results of
    those reused."""
    record = ours(out)
    out.mkdir(parents=True, exist_ok=True)
    todo, reused = plan(protocol, out, redo, echo)
    if record is not None and differences(record_protocol(record), protocol):  # --redo: the folder takes this protocol
        # Its rows' runs of before are in superseded/ now: their entries go, the rows and seeds asked stay
        record = {key: record[key] for key in ("rows", "seeds", "created") if key in record}
    write_record(out, protocol, record)
    return todo, reused


def finish(out: Path, results: list[dict[str, Any]], echo: Callable[[str], None] = print) -> list[dict[str, Any]]:
    """Report the failed runs, write the table and figures of the finished ones; return ``results``."""
    failures = [result for result in results if "error" in result]
    for result in failures:
        echo(f"run {result['row']} seed {result['seed']} failed:\n{result['error']}")
    if len(failures) < len(results):
        found = scan(out)
        write_table(out, found)
        write_plot(out, found)
        write_diagnostics_plots(out, found)
        write_train_log_plots(out, found)
    echo(f"{counted(len(results) - len(failures), 'run')} done, {len(failures)} failed; results in {out}")
    return results


def dry_run(
    protocol: Protocol, out: Path, workers: int | None, echo: Callable[[str], None] = print, redo: bool = False
) -> None:
    """Print the runs still to do (each that resumes from a checkpoint, with the steps it has left, or needs no more
    training) and an estimate of their training time from a short calibration: after the real run's checks
    (:func:`check_writable`, :func:`survey`, with ``redo`` as the run would have it), with nothing made or moved."""
    check_protocol(protocol)
    check_writable(out)
    # A run of an earlier entry or another protocol is refused here as there (with redo: it is done again)
    todo, _, aside = survey(protocol, out, redo=redo, echo=echo, dry=True)
    if aside:
        echo(f"{counted(len(aside), 'run')} of {out} would move to superseded/ ({_first_five(out, aside)})")
    n_workers = workers or os.cpu_count() or 1
    echo(f"env {protocol.env_id}; {protocol.timesteps} steps per run; evaluation: {protocol.eval_episodes} episodes every "
         f"{protocol.eval_freq} steps and at the start; best weights: {protocol.final_episodes} episodes")  # fmt: skip
    echo(f"rows: {', '.join(protocol.rows)}; seeds: {', '.join(map(str, protocol.seeds))}; {counted(len(todo), 'run')} to do")
    left = {(row, seed): steps_left(out, row, seed, protocol) for row, seed in todo}
    for (row, seed), steps in left.items():
        if steps < protocol.timesteps:
            if steps:
                done = f"resumes from its checkpoint, {steps} steps to go"
            elif whole_work(out, row, seed, protocol) is not None:
                done = "whole, to be renamed"
            else:
                done = "trained, its final evaluation to do"
            echo(f"  {row} seed {seed}: {done}")
    rates = calibrate(replace(protocol, rows=tuple(sorted({row for (row, _), steps in left.items() if steps}))))
    total = sum(steps / rates[row] for (row, _), steps in left.items() if steps)
    for row in sorted(rates):
        count = sum(1 for (r, _), steps in left.items() if r == row and steps)
        minutes = protocol.timesteps / rates[row] / 60
        rate = f"~{rates[row]:.0f} training steps/s here"
        echo(f"  {row}: {counted(count, 'run')} to train, {rate}, ~{minutes:.1f} min a whole run")
    on = counted(n_workers, "worker")
    echo(f"estimated: ~{total / n_workers / 60:.0f} min of training on {on} (evaluations come on top)")
