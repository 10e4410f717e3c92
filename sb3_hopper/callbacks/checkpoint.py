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
"""

import copy
import json
import os
import shutil
import time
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
from sb3_hopper.common.files import write_atomically

CHECKPOINT = "checkpoint"
FORMAT = "sb3-hopper checkpoint"
# Copied into the checkpoint from the run folder, and back on resuming: what the run folder held at the checkpoint
_RUN_FILES = ("best_model.zip", "best_model_vecnormalize.pkl", "diagnostics.csv", "train_log.csv")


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
    """The run folder's last whole checkpoint (``checkpoint/``, or ``checkpoint.old/`` between the two renames), or None."""
    for name in (CHECKPOINT, f"{CHECKPOINT}.old"):
        if (folder / name / "checkpoint.json").is_file():
            return folder / name
    return None


def read(checkpoint: Path) -> dict[str, Any] | None:
    """A checkpoint's ``checkpoint.json``, or None where it is not one (unreadable, or of another format)."""
    try:
        manifest = json.loads((checkpoint / "checkpoint.json").read_text())
    except (OSError, ValueError):
        return None
    return manifest if isinstance(manifest, dict) and manifest.get("format") == FORMAT else None


def record_resumption(checkpoint: Path, resumed: list[dict[str, Any]]) -> None:
    """Write ``resumed`` (the resumptions so far, the one starting now included) into the checkpoint's
    ``checkpoint.json``, whole: a run stopped again before its next checkpoint resumes from this one, and keeps them."""
    path = checkpoint / "checkpoint.json"
    text = json.dumps({**json.loads(path.read_text()), "resumed": resumed}, indent=2) + "\n"
    write_atomically(path, lambda work: work.write_text(text))


def remove(folder: Path) -> None:
    """Remove the run folder's checkpoints (a finished run needs none: a replay buffer is large)."""
    for name in (CHECKPOINT, f"{CHECKPOINT}.old", f"{CHECKPOINT}.tmp"):
        shutil.rmtree(folder / name, ignore_errors=True)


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
        if isinstance(model, OffPolicyAlgorithm) and not finished:  # the finished one trains no more: no buffer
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


def restore_model(checkpoint: Path, model: BaseAlgorithm, env: VecEnv, device: Any, seed: int) -> tuple[BaseAlgorithm, VecEnv]:
    """
    The model and training env of a checkpoint: ``model``'s class loaded on ``env`` (its VecNormalize statistics
    restored), with its replay buffer; its envs start new episodes, seeded from ``seed`` and the timestep.

    :return: the loaded model and its training env (a new VecNormalize where training normalizes)
    """
    if isinstance(env, VecNormalize):
        env = VecNormalize.load(str(checkpoint / "vecnormalize.pkl"), env.venv)
    loaded = type(model).load(checkpoint / "model.zip", env=env, device=device)
    if isinstance(loaded, OffPolicyAlgorithm) and (checkpoint / "replay_buffer.pkl").is_file():
        loaded.load_replay_buffer(checkpoint / "replay_buffer.pkl")
        restore_buffer(loaded.replay_buffer)  # type: ignore[arg-type]
    # The envs start anew: the observation saved with the model is not theirs
    loaded._last_obs = None  # type: ignore[assignment]
    loaded.set_random_seed(seed + loaded.num_timesteps)
    return loaded, env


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
        state = manifest.get("evaluation", {})
        evaluation.eval_seconds = float(state.get("eval_seconds", 0.0))
        evaluation.best_mean_reward = float(state.get("best_mean_reward", -np.inf))
        evaluation.last_mean_reward = float(state.get("last_mean_reward", -np.inf))
        if evaluation.timesteps and evaluation.log_path is not None:
            evaluation._write(*evaluation.auc)
    if diagnostics is not None and (folder / "diagnostics.csv").is_file():
        diagnostics.restore(folder / "diagnostics.csv")
    if train_log is not None and (folder / "train_log.csv").is_file():
        train_log.restore(folder / "train_log.csv")
