"""
Checkpoints of a run, so that a run stopped mid-way (a killed process, a session's end, a preempted job) resumes
where its last checkpoint left it instead of from the start.

A checkpoint is the folder ``RUN/checkpoint/``: the model (``model.zip``: parameters, optimizer states, timestep
and update counts), the replay buffer of an off-policy model (``replay_buffer.pkl``; while it is not full, its
transitions so far alone: :func:`save_buffer`), the training VecNormalize statistics (``vecnormalize.pkl``), the
best weights so far and their statistics, the evaluation curve so far and the state of the evaluation callback
(``evaluation.npz``), ``diagnostics.csv`` and ``train_log.csv`` so far, and ``checkpoint.json`` (the run's spec,
its timesteps, the training seconds so far, the resumptions before). It is written into ``checkpoint.tmp/`` and
then swapped in by two renames (the checkpoint of before becomes ``checkpoint.old/`` for the moment between them),
so a kill at any moment leaves a whole checkpoint: :func:`find` takes ``checkpoint/``, or ``checkpoint.old/`` where
the kill came between the renames.

Checkpoints are taken at the start of a rollout, right after an update: an on-policy model's rollout buffer is
then empty and an off-policy model has stored every transition so far. One more is taken at the end of ``learn()``
(``finished`` in its ``checkpoint.json``), before the run's final evaluation of 50 episodes or so: a run stopped in
that evaluation resumes into it, without training again. What a resumed run does not restore is the
training envs' own state: they start new episodes (from the run's seed and the timestep of the checkpoint), as
SB3's ``learn`` after ``load`` does, so a resumed run is not the same, step for step, as one never stopped.

A checkpoint is not taken at its word: :func:`sb3_hopper.experiments.judge.inspect_checkpoint` checks
``checkpoint.json`` against the checkpoint's files (the timesteps its ``model.zip`` trained, the evaluations of
``evaluation.npz``, the run's budget) and takes the files' word where the record says more (a run "finished" short of
its budget trains the rest), and :func:`restore_model` checks what it loads (the seed, the hyperparameters, the replay
buffer's transitions). This module writes, finds, reads and restores a checkpoint; the judge decides whether it is
one to resume from (:func:`sb3_hopper.experiments.judge.resumable`). A checkpoint with a file
missing, unreadable or of another moment is a :class:`BrokenCheckpoint`: the run sets it aside (:func:`set_aside`,
kept as ``checkpoint.broken-N/``) and starts again from the last whole state.
"""

import copy
import json
import os
import pickle
import shutil
import time
import zipfile
import zlib
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.save_util import save_to_pkl
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

from sb3_hopper.callbacks.auc_eval import AUCEvalCallback
from sb3_hopper.callbacks.diagnostics import PolicyDiagnosticsCallback
from sb3_hopper.callbacks.train_log import TrainLogCallback
from sb3_hopper.common.files import broken_name, read_json, write_atomically

CHECKPOINT = "checkpoint"
FORMAT = "sb3-hopper checkpoint"
# Copied into the checkpoint from the run folder, and back on resuming: what the run folder held at the checkpoint
_RUN_FILES = ("best_model.zip", "best_model_vecnormalize.pkl", "diagnostics.csv", "train_log.csv")
# The run folder's files of a stopped run, which a run started again from scratch does not take over (set_aside_run)
_STOPPED_RUN_FILES = (*_RUN_FILES, "evaluations.npz", "evaluations.csv", "interrupted.json", "model.zip",
                      "vecnormalize.pkl", "result.json")  # fmt: skip
# Hyperparameters that a checkpoint's model must share with the run it resumes (the built model's, from its entry)
_SHARED = ("gamma", "gae_lambda", "n_steps", "n_epochs", "batch_size", "buffer_size", "learning_starts", "tau",
           "gradient_steps", "ent_coef", "vf_coef", "max_grad_norm", "learning_rate", "critic_learning_rate",
           "n_critic_updates", "target_update_interval", "normalize_advantage")  # fmt: skip
# What loading a damaged file raises (a truncated zip or pickle, a file of another kind): the checkpoint is broken.
# Not MemoryError (nor a CUDA out-of-memory error, below): the machine's, not the file's
UNREADABLE = (OSError, EOFError, ValueError, KeyError, IndexError, TypeError, AttributeError, RuntimeError,
              pickle.UnpicklingError, zipfile.BadZipFile, zlib.error)  # fmt: skip


class BrokenCheckpoint(Exception):
    """A checkpoint that cannot be resumed from: a file missing, unreadable, or not of the same moment of the same run
    as the others (the message names the file and what is wrong). The run sets it aside (:func:`set_aside`)."""


class CheckpointWarning(UserWarning):
    """A checkpoint's record corrected by its files, or a checkpoint set aside as broken."""


def _trimmed(buffer: Any) -> bool:
    """Whether :func:`save_buffer` writes ``buffer`` as its filled part: a plain ``ReplayBuffer`` not yet full."""
    return type(buffer) is ReplayBuffer and not buffer.full and buffer.pos + 1 < buffer.buffer_size


def save_buffer(model: OffPolicyAlgorithm, path: Path) -> None:
    """
    ``model``'s replay buffer into ``path``, as ``save_replay_buffer`` writes it, but while a plain
    :class:`~stable_baselines3.common.buffers.ReplayBuffer` is not full, only its transitions so far and the slot
    after them (where an ``optimize_memory_usage`` buffer keeps the last next observation): SB3 preallocates the
    buffer, and written whole a 1M buffer of Hopper-v4 is ~190 MB from the first checkpoint on (the report's SAC).
    :func:`restore_buffer` gives the arrays their length back. A buffer of another class is written whole.
    """
    buffer = model.replay_buffer
    if buffer is None or not _trimmed(buffer):
        model.save_replay_buffer(path)
        return
    trimmed = copy.copy(buffer)  # the same arrays; the copy's are views of their filled part, pickled alone
    for name, value in vars(buffer).items():
        if isinstance(value, np.ndarray) and len(value) == buffer.buffer_size:
            setattr(trimmed, name, value[: buffer.pos + 1])
    save_to_pkl(path, trimmed, model.verbose)


def restore_buffer(buffer: ReplayBuffer) -> None:
    """Give the arrays of a buffer that :func:`save_buffer` wrote trimmed their length back (zeros after the slot
    after the last transition, as a new buffer's); a buffer written whole is left as it is."""
    if not _trimmed(buffer):
        return
    end = buffer.pos + 1
    for name, value in list(vars(buffer).items()):
        if isinstance(value, np.ndarray) and len(value) == end:
            whole = np.zeros((buffer.buffer_size, *value.shape[1:]), dtype=value.dtype)
            whole[:end] = value
            setattr(buffer, name, whole)


def _fsynced(folder: Path) -> None:
    """Every file of ``folder`` on the disk, before the rename that makes it the checkpoint."""
    for path in folder.iterdir():
        descriptor = os.open(path, os.O_RDONLY)
        try:
            os.fsync(descriptor)
        finally:
            os.close(descriptor)


def find(folder: Path) -> Path | None:
    """
    The run folder's last checkpoint: ``checkpoint/`` whatever it holds (it appears whole, by a rename: one with a file
    missing, its ``checkpoint.json`` too, was damaged since, and is found to be set aside, not trained over), and
    whatever it is (a file of that name is no checkpoint: found, to be set aside with the stopped run's files, not
    removed with them), else ``checkpoint.old/`` (whole between the two renames of a checkpoint), or None.
    """
    if (folder / CHECKPOINT).exists():
        return folder / CHECKPOINT
    if (folder / f"{CHECKPOINT}.old" / "checkpoint.json").is_file():
        return folder / f"{CHECKPOINT}.old"
    return None


def read(checkpoint: Path) -> dict[str, Any] | None:
    """A checkpoint's ``checkpoint.json``, or None where it is not one (unreadable, or of another format)."""
    try:
        manifest = read_json(checkpoint / "checkpoint.json")
    except (OSError, ValueError):  # a folder, a FIFO, nested too deep too (read_json)
        return None
    return manifest if isinstance(manifest, dict) and manifest.get("format") == FORMAT else None


def record_resumption(checkpoint: Path, resumed: list[dict[str, Any]]) -> None:
    """Write ``resumed`` (the resumptions so far, the one starting now included) into the checkpoint's
    ``checkpoint.json``, whole: a run stopped again before its next checkpoint resumes from this one, and keeps them."""
    path = checkpoint / "checkpoint.json"
    text = json.dumps({**read_json(path), "resumed": resumed}, indent=2) + "\n"
    write_atomically(path, lambda work: work.write_text(text))


def remove(folder: Path) -> None:
    """Remove the run folder's checkpoints (a finished run needs none: a replay buffer is large)."""
    for name in (CHECKPOINT, f"{CHECKPOINT}.old", f"{CHECKPOINT}.tmp"):
        shutil.rmtree(folder / name, ignore_errors=True)


def set_aside(checkpoint: Path) -> Path:
    """Rename a checkpoint that cannot be resumed from to ``checkpoint.broken-N`` beside it (the first N free): kept as
    it is, never found again (:func:`find`) nor removed (:func:`remove`). A file in a checkpoint's place goes into a
    folder of that name, as ``checkpoint.broken-N/checkpoint``: the stopped run's files join it there
    (:func:`set_aside_run`)."""
    target = broken_name(checkpoint.parent / CHECKPOINT)
    if checkpoint.is_dir():
        os.rename(checkpoint, target)
    else:
        target.mkdir()
        os.rename(checkpoint, target / checkpoint.name)
    return target


def set_aside_run(folder: Path, aside: Path) -> None:
    """Move the run folder's files of the stopped run (its curve, best model, logs, ``interrupted.json``) into
    ``aside/run/`` (a checkpoint set aside): a run started again from scratch begins in a folder of its own files."""
    for name in _STOPPED_RUN_FILES:
        if (folder / name).exists() or (folder / name).is_symlink():  # a folder in a file's place too: kept with them
            (aside / "run").mkdir(exist_ok=True)
            os.replace(folder / name, aside / "run" / name)


class RunCheckpoint(BaseCallback):
    """
    Write the run's checkpoint (see the module) at the first rollout start at or past every multiple of
    ``checkpoint_freq`` timesteps, and at the end of ``learn()`` (``finished``; an off-policy model's without its replay
    buffer: it trains no more).

    :param folder: the run folder (the checkpoint goes to ``folder/checkpoint/``)
    :param checkpoint_freq: timesteps between checkpoints
    :param manifest: what ``checkpoint.json`` records besides the timesteps (the run's spec, the resumptions before)
    :param evaluation: the run's evaluation callback, whose curve and best model the checkpoint keeps
    :param diagnostics: the run's diagnostics callback, whose rows the checkpoint keeps
    :param seconds_before: training seconds of the run before this ``learn()`` (a resumed run's)
    """

    def __init__(
        self,
        folder: Path,
        checkpoint_freq: int,
        manifest: dict[str, Any],
        evaluation: AUCEvalCallback | None = None,
        diagnostics: PolicyDiagnosticsCallback | None = None,
        seconds_before: float = 0.0,
    ):
        super().__init__()
        if not isinstance(checkpoint_freq, int) or checkpoint_freq < 1:
            raise ValueError(f"checkpoint_freq={checkpoint_freq!r} is invalid: expected an integer >= 1 (timesteps)")
        self.folder = Path(folder)
        self.checkpoint_freq = checkpoint_freq
        self.manifest = manifest
        self.evaluation = evaluation
        self.diagnostics = diagnostics
        self.seconds_before = seconds_before
        self._next = checkpoint_freq
        self._start = 0.0
        self.saved: list[int] = []  # the timesteps of the checkpoints written

    def _on_training_start(self) -> None:
        self._start = time.perf_counter()
        self._next = (self.num_timesteps // self.checkpoint_freq + 1) * self.checkpoint_freq

    def _on_rollout_start(self) -> None:
        if self.num_timesteps >= self._next:
            self._next = (self.num_timesteps // self.checkpoint_freq + 1) * self.checkpoint_freq
            self.save()

    def _on_step(self) -> bool:
        return True

    def _on_training_end(self) -> None:
        # The trained model, before the run's final evaluation: a stop there resumes into that evaluation alone, where
        # it would train again from the last checkpoint (up to checkpoint_freq steps, or the whole budget before one)
        self.save(finished=True)

    def seconds(self) -> float:
        """Training seconds of the run so far (those before this ``learn()`` and this one's)."""
        return self.seconds_before + time.perf_counter() - self._start

    def save(self, finished: bool = False) -> None:
        """Write the checkpoint of now, whole (``checkpoint.tmp/``, then two renames); ``finished``: the one at the end of
        ``learn()``, recorded as such (``checkpoint.json``'s ``finished``), from which a run resumes without training."""
        model = self.model
        work = self.folder / f"{CHECKPOINT}.tmp"
        shutil.rmtree(work, ignore_errors=True)
        work.mkdir(parents=True)
        model.save(work / "model.zip")
        # The finished one trains no more: no buffer, unless a callback ended learn() short of its budget (a rerun
        # trains the rest: the judge's inspect_checkpoint)
        if isinstance(model, OffPolicyAlgorithm) and (not finished or model.num_timesteps < model._total_timesteps):
            save_buffer(model, work / "replay_buffer.pkl")
        statistics = model.get_vec_normalize_env()
        if statistics is not None:
            statistics.save(str(work / "vecnormalize.pkl"))
        for name in _RUN_FILES:
            if (self.folder / name).is_file():
                shutil.copy2(self.folder / name, work / name)
        evaluation: dict[str, Any] = {}
        if self.evaluation is not None:
            evaluation = {
                "eval_seconds": self.evaluation.eval_seconds,
                "best_mean_reward": float(self.evaluation.best_mean_reward),
                "last_mean_reward": float(self.evaluation.last_mean_reward),
            }
            probe = self.evaluation.best_probe
            arrays = {
                "timesteps": np.array(self.evaluation.timesteps, dtype=np.int64),
                "results": np.array(self.evaluation.results, dtype=np.float64),
                "ep_lengths": np.array(self.evaluation.ep_lengths, dtype=np.int64),
            }
            if probe is not None:
                arrays.update(probe_observations=probe[0], probe_actions=probe[1])
            np.savez(work / "evaluation.npz", **arrays)  # type: ignore[arg-type]
        record = {
            "format": FORMAT,
            **self.manifest,
            "timesteps": int(model.num_timesteps),
            "train_seconds": round(self.seconds(), 1),
            "evaluation": evaluation,
            "finished": finished,
            "time": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        }
        (work / "checkpoint.json").write_text(json.dumps(record, indent=2) + "\n")
        _fsynced(work)
        current, old = self.folder / CHECKPOINT, self.folder / f"{CHECKPOINT}.old"
        shutil.rmtree(old, ignore_errors=True)
        if current.exists():
            os.replace(current, old)
        os.replace(work, current)
        shutil.rmtree(old, ignore_errors=True)
        self.saved.append(int(model.num_timesteps))


def restore_model(
    checkpoint: Path, model: BaseAlgorithm, env: VecEnv, device: Any, seed: int, budget: int | None = None
) -> tuple[BaseAlgorithm, VecEnv]:
    """
    The model and training env of a checkpoint: ``model``'s class loaded on ``env`` (its VecNormalize statistics
    restored), with its replay buffer; its envs start new episodes, seeded from ``seed`` and the timestep. What is
    loaded is checked against the run: ``model``'s seed and hyperparameters (``model`` is the run's, built from its
    entry), no more timesteps than ``budget`` and a rollout, a replay buffer of as many transitions as the timesteps.

    :return: the loaded model and its training env (a new VecNormalize where training normalizes)
    :raises BrokenCheckpoint: a file is missing or unreadable (the message names it), or not of this run
    """
    normalizes = isinstance(env, VecNormalize)
    if normalizes:
        env = _loaded(checkpoint / "vecnormalize.pkl", lambda path: VecNormalize.load(str(path), env.venv))  # type: ignore[attr-defined]
    loaded = _loaded(checkpoint / "model.zip", lambda path: type(model).load(path, env=env, device=device))
    if loaded.seed != model.seed:
        raise BrokenCheckpoint(f"model.zip is of seed {loaded.seed}, not {model.seed}: a checkpoint of another run")
    for name in _SHARED:
        mine, theirs = getattr(model, name, None), getattr(loaded, name, None)
        if isinstance(mine, (bool, int, float, str)) and mine != theirs:
            raise BrokenCheckpoint(f"model.zip has {name}={theirs!r}, this run {mine!r}: a checkpoint of another run")
    rollout = _rollout(model)
    if budget is not None and rollout is not None and loaded.num_timesteps >= budget + rollout:
        raise BrokenCheckpoint(
            f"model.zip has trained {loaded.num_timesteps} timesteps, past the budget of {budget} (and a last rollout of "
            f"{rollout}): a checkpoint of a longer run"
        )
    buffer_path = checkpoint / "replay_buffer.pkl"
    if isinstance(loaded, OffPolicyAlgorithm) and buffer_path.is_file():

        def load_buffer(path: Path) -> None:
            loaded.load_replay_buffer(path)
            restore_buffer(loaded.replay_buffer)  # type: ignore[arg-type]

        _loaded(buffer_path, load_buffer)
        buffer = loaded.replay_buffer
        # Each env step stored its envs' transitions in one slot; the step whose callback ended learn() stored none (SB3
        # counts the step, then returns before storing it): a finished checkpoint's buffer may be one slot short
        if type(buffer) is ReplayBuffer:
            made, slots = loaded.num_timesteps // loaded.n_envs, buffer.buffer_size
            if not any((buffer.full, buffer.pos) == (steps >= slots, steps % slots) for steps in (made, made - 1)):
                held = slots if buffer.full else buffer.pos
                raise BrokenCheckpoint(
                    f"replay_buffer.pkl holds {held} transitions (of each env), where model.zip's "
                    f"{loaded.num_timesteps} timesteps made {made}: a buffer of another moment"
                )
    if normalizes and (checkpoint / "best_model.zip").is_file():
        _loaded(checkpoint / "best_model_vecnormalize.pkl", lambda path: pickle.loads(path.read_bytes()))
    # The envs start anew: the observation saved with the model is not theirs
    loaded._last_obs = None  # type: ignore[assignment]
    loaded.set_random_seed(seed + loaded.num_timesteps)
    return loaded, env


def _loaded(path: Path, load: Any) -> Any:
    """``load(path)``, a damaged or missing file a :class:`BrokenCheckpoint` naming it (a machine out of memory is not)."""
    if not path.is_file():
        raise BrokenCheckpoint(f"{path.name} is missing")
    try:
        return load(path)
    except UNREADABLE as error:
        if "out of memory" in str(error).lower():
            raise
        raise BrokenCheckpoint(f"{path.name} is unreadable ({type(error).__name__}: {str(error)[:200]})") from error


def _rollout(model: BaseAlgorithm) -> int | None:
    """The most timesteps a last rollout adds past the budget (``learn`` ends the one it is in); None: no bound known
    (an off-policy model that trains every few episodes)."""
    if isinstance(model, OffPolicyAlgorithm):
        frequency = model.train_freq
        unit = getattr(getattr(frequency, "unit", None), "value", None)
        return int(frequency.frequency) * model.n_envs if unit == "step" else None  # type: ignore[union-attr]
    steps = getattr(model, "n_steps", None)
    return int(steps) * model.n_envs if isinstance(steps, int) else None


def restore_run(
    checkpoint: Path,
    folder: Path,
    evaluation: AUCEvalCallback | None,
    diagnostics: PolicyDiagnosticsCallback | None,
    manifest: dict[str, Any],
    train_log: TrainLogCallback | None = None,
) -> None:
    """
    Put the run folder and the run's callbacks back at the checkpoint: the best model of then, ``diagnostics.csv``
    and ``train_log.csv`` of then, the evaluation curve of then (``evaluations.npz``/``.csv`` rewritten: evaluations
    made after the checkpoint are dropped, the resumed run makes them again).
    """
    for name in _RUN_FILES:
        if (checkpoint / name).is_file():
            shutil.copy2(checkpoint / name, folder / name)
        else:
            (folder / name).unlink(missing_ok=True)
    if evaluation is not None and (checkpoint / "evaluation.npz").is_file():
        with np.load(checkpoint / "evaluation.npz") as arrays:
            evaluation.timesteps = [int(step) for step in arrays["timesteps"]]
            evaluation.results = [[float(value) for value in row] for row in arrays["results"]]
            evaluation.ep_lengths = [[int(value) for value in row] for row in arrays["ep_lengths"]]
            if "probe_observations" in arrays:
                evaluation.best_probe = (arrays["probe_observations"], arrays["probe_actions"])
        evaluation.eval_seconds = float(manifest.get("evaluation", {}).get("eval_seconds", 0.0))
        # The best and last means are the curve's, not the record's: a best claimed above the curve would keep the
        # best model of before from every better one
        means = [float(np.mean(row)) for row in evaluation.results]
        evaluation.best_mean_reward = -np.inf
        for mean in means:  # as AUCEvalCallback keeps it: a NaN mean is never the best
            if mean > evaluation.best_mean_reward:
                evaluation.best_mean_reward = mean
        evaluation.last_mean_reward = means[-1] if means else -np.inf
        if evaluation.timesteps and evaluation.log_path is not None:
            evaluation._write(*evaluation.auc)
    if diagnostics is not None and (folder / "diagnostics.csv").is_file():
        diagnostics.restore(folder / "diagnostics.csv")
    if train_log is not None and (folder / "train_log.csv").is_file():
        train_log.restore(folder / "train_log.csv")
