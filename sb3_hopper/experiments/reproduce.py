"""``sb3-hopper reproduce`` on this machine: plan the missing (row, seed) runs of a protocol, run them on a local
process pool, write the table and the figure.

A run is written to ``OUT/runs/ROW/seedS/`` in one rename of a finished temporary folder, so a table never
reads a half-written run, and a rerun skips the runs that are there. :func:`run_jobs` runs any list of
(row, seed, protocol) jobs on the pool (``bench/ablation.py`` uses it).
"""

import json
import multiprocessing
import os
import shutil
import sys
import time
import traceback
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

import torch as th
from stable_baselines3.common.callbacks import BaseCallback

from sb3_hopper.experiments.protocol import Protocol, result_row, run_dir, run_spec
from sb3_hopper.experiments.report import write_plot, write_table
from sb3_hopper.registry import SAC
from sb3_hopper.run import build, run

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


def _init_worker(counter: Any) -> None:
    global _STEPS
    _STEPS = counter


def train_run(row: str, seed: int, protocol: Protocol, out: Path, progress_bar: bool = False) -> dict[str, Any]:
    """Train one (row, seed) through :func:`sb3_hopper.run.run` into a temporary folder, renamed whole when it is done;
    skipped when already there."""
    final = run_dir(out, result_row(row, protocol), seed)
    if (final / "result.json").is_file():
        return json.loads((final / "result.json").read_text())
    th.set_num_threads(1)
    work = final.parent / f".{final.name}.tmp"
    shutil.rmtree(work, ignore_errors=True)
    result = run(run_spec(row, seed, protocol), work, callbacks=[CountSteps()], progress_bar=progress_bar)
    shutil.rmtree(final, ignore_errors=True)
    os.replace(work, final)  # the run appears whole, or not at all
    return result


def _worker(row: str, seed: int, protocol: Protocol, out: str, progress_bar: bool = False) -> dict[str, Any]:
    try:
        return train_run(row, seed, protocol, Path(out), progress_bar=progress_bar)
    except Exception:
        return {"row": row, "seed": seed, "error": traceback.format_exc(limit=5)}


def plan(protocol: Protocol, out: Path) -> list[tuple[str, int]]:
    """The (row, seed) runs still to do."""
    return [
        (row, seed)
        for row in protocol.rows
        for seed in protocol.seeds
        if not (run_dir(out, result_row(row, protocol), seed) / "result.json").is_file()
    ]


def calibrate(protocol: Protocol, steps: int = 600) -> dict[str, float]:
    """Training steps per second of each row on a short run (SAC with its updates starting at once)."""
    th.set_num_threads(1)
    rates = {}
    for row in protocol.rows:
        spec = run_spec(row, 0, protocol)
        if spec.record.family == SAC:  # its updates from the start
            spec = replace(spec, overrides={**spec.overrides, "start_steps": 100, "learning_starts": 100})
        _, _, model = build(spec)
        model.learn(100)
        start = time.perf_counter()
        model.learn(steps, reset_num_timesteps=False)
        rates[row] = steps / (time.perf_counter() - start)
    return rates


# One run for run_jobs: (row, seed, protocol, results folder)
Job = tuple[str, int, Protocol, Path]


def run_jobs(jobs: Sequence[Job], workers: int | None = None) -> list[dict[str, Any]]:
    """
    Run ``jobs`` through :func:`train_run`, ``workers`` at a time in local processes (one: in this process), with one
    progress bar over them; a run already in its folder is read, not trained.

    :param jobs: ``(row, seed, protocol, out)`` tuples (several protocols and folders may mix)
    :param workers: parallel runs (default: the CPU count)
    :return: a result per job, in the order they finished; a failed run's has an ``error`` key (the others go on)
    """
    from tqdm.auto import tqdm

    show = bool(jobs) and sys.stderr.isatty()
    bar = tqdm(total=len(jobs), desc="runs", unit="run", disable=not show)
    results: list[dict[str, Any]] = []
    if (workers or os.cpu_count() or 1) == 1:
        for row, seed, protocol, out in jobs:
            bar.set_postfix_str(f"{row} seed {seed}")
            results.append(_worker(row, seed, protocol, str(out), show))
            bar.update()
        bar.close()
        return results
    counter = multiprocessing.Value("q", 0)
    total_steps = sum(protocol.timesteps for _, _, protocol, _ in jobs)
    with ProcessPoolExecutor(max_workers=workers, initializer=_init_worker, initargs=(counter,)) as pool:
        pending: set[Future] = {pool.submit(_worker, row, seed, protocol, str(out)) for row, seed, protocol, out in jobs}
        last = ""
        try:
            while pending:
                finished, pending = wait(pending, timeout=2.0, return_when=FIRST_COMPLETED)
                for future in finished:
                    result = future.result()
                    results.append(result)
                    bar.update()
                    if "error" not in result:
                        last = f"; last: {result['row']} seed {result['seed']} {result['performance']:.0f}"
                # The running runs' steps, over all runs still to do
                bar.set_postfix_str(f"steps {counter.value}/{total_steps}{last}")
        except KeyboardInterrupt:
            for future in pending:
                future.cancel()
            raise
    bar.close()
    return results


def reproduce(
    protocol: Protocol,
    out: Path,
    workers: int | None = None,
    echo: Callable[[str], None] = print,
) -> list[dict[str, Any]]:
    """
    Run every missing (row, seed) of ``protocol`` into ``out``, ``workers`` at a time, then write the table and figure.

    :return: the results of the runs (finished earlier ones included); failures have an ``error`` key
    """
    todo, results = start(protocol, out)
    echo(f"{len(results)} runs already there, {len(todo)} to run on {workers or os.cpu_count()} workers")
    results += run_jobs([(row, seed, protocol, out) for row, seed in todo], workers)
    return finish(out, results, echo)


def start(protocol: Protocol, out: Path) -> tuple[list[tuple[str, int]], list[dict[str, Any]]]:
    """Write ``protocol.json`` into ``out``; return the runs still to do and the results of those already there."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "protocol.json").write_text(json.dumps(asdict(protocol), indent=2) + "\n")
    todo = plan(protocol, out)
    done = [(row, seed) for row in protocol.rows for seed in protocol.seeds if (row, seed) not in todo]
    return todo, [
        json.loads((run_dir(out, result_row(row, protocol), seed) / "result.json").read_text()) for row, seed in done
    ]


def finish(out: Path, results: list[dict[str, Any]], echo: Callable[[str], None] = print) -> list[dict[str, Any]]:
    """Report the failed runs, write the table and figure of the finished ones; return ``results``."""
    failures = [result for result in results if "error" in result]
    for result in failures:
        echo(f"run {result['row']} seed {result['seed']} failed:\n{result['error']}")
    if len(failures) < len(results):
        write_table(out)
        write_plot(out)
    echo(f"{len(results) - len(failures)} runs done, {len(failures)} failed; results in {out}")
    return results


def dry_run(protocol: Protocol, out: Path, workers: int | None, echo: Callable[[str], None] = print) -> None:
    """Print the runs still to do and an estimate of their training time from a short calibration."""
    todo = plan(protocol, out)
    n_workers = workers or os.cpu_count() or 1
    echo(f"env {protocol.env_id}; {protocol.timesteps} steps per run; evaluation: {protocol.eval_episodes} episodes every "
         f"{protocol.eval_freq} steps and at the start; best weights: {protocol.final_episodes} episodes")  # fmt: skip
    echo(f"rows: {', '.join(protocol.rows)}; seeds: {', '.join(map(str, protocol.seeds))}; {len(todo)} runs to do")
    rates = calibrate(replace(protocol, rows=tuple(sorted({row for row, _ in todo}))))
    total = sum(protocol.timesteps / rates[row] for row, _ in todo)
    for row in sorted(rates):
        count = sum(1 for r, _ in todo if r == row)
        minutes = protocol.timesteps / rates[row] / 60
        echo(f"  {row}: {count} runs, ~{rates[row]:.0f} training steps/s here, ~{minutes:.1f} min a run")
    echo(f"estimated: ~{total / n_workers / 60:.0f} min of training on {n_workers} workers (evaluations come on top)")
