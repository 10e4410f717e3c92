"""One run: an algorithm's env and model built from its entry, trained with periodic evaluation, its best weights scored.

``sb3-hopper train``, ``sb3-hopper reproduce`` (local and Ray) and the bench scripts all go through
:func:`run`, so a run folder and its ``result.json`` have one format whoever made them:

| file | what |
|---|---|
| ``config.yml`` | the algorithm, env, seed, budget, config file, the entry's keys as used, the run options |
| ``model.zip`` (``vecnormalize.pkl``) | the final model (also written on Ctrl-C, SIGTERM, SIGHUP or an error in training) |
| ``interrupted.json`` | only in a run stopped by Ctrl-C, SIGTERM or SIGHUP: the signal, the timesteps trained, the time |
| ``best_model.zip`` (``best_model_vecnormalize.pkl``), ``evaluations.npz`` / ``.csv`` | ``AUCEvalCallback`` |
| ``diagnostics.csv`` | ``PolicyDiagnosticsCallback``, where ``diagnostics_freq`` asks for it (on-policy algorithms) |
| ``train_log.csv`` | ``TrainLogCallback``: an off-policy model's training values every 1000 steps (SAC's alpha and losses) |
| ``result.json`` | the run's numbers (:data:`RESULT_KEYS`) |

Evaluation envs: the periodic ones from ``seed + 10_000`` on, the final ones from ``seed + 20_000`` on,
``eval_envs`` of them at once (one an episode at most).

This module builds, trains and writes one run; whether the files a run rests on are what they claim (a checkpoint to
resume from, a run to reuse) is judged in :mod:`sb3_hopper.experiments.judge`, which :func:`run` is given as its
``resume`` judge (this layer imports nothing of the experiments layer).
"""

import contextlib
import importlib.metadata
import json
import os
import signal
import time
import warnings
from collections.abc import Callable, Iterator, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
import yaml
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.logger import configure
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

from sb3_hopper import registry
from sb3_hopper.callbacks import checkpoint
from sb3_hopper.callbacks.auc_eval import EVAL_ENVS, AUCEvalCallback
from sb3_hopper.callbacks.checkpoint import RunCheckpoint
from sb3_hopper.callbacks.diagnostics import PolicyDiagnosticsCallback
from sb3_hopper.callbacks.train_log import TRAIN_LOG_FREQ, TrainLogCallback
from sb3_hopper.common.config import ZOO_KEYS, ConfigError, constructor_parameters
from sb3_hopper.common.files import broken_name, read_json, write_atomically
from sb3_hopper.common.vec_env import make_vec_env
from sb3_hopper.configs import RunOptions, ZooEntry, load_entry
from sb3_hopper.registry import Algo

# The keys of result.json, in order
RESULT_KEYS = (
    "row",  # the algorithm's registry name (the results row; a SAC run on SBX: NAME_sbx)
    "env", "seed", "timesteps", "updates", "train_seconds", "eval_seconds", "fps",
    "weights",  # the weights the final evaluation scored: "best" (best periodic evaluation) or "final"
    "performance", "performance_std", "final_episodes", "eval_envs",
    "best_eval_mean", "auc", "auc_normalized", "evaluations", "versions",
    "threads",  # torch's intra-op threads, and XLA's flags on the SBX engine (None: JAX's own pool)
    "spec",  # what the run was made under (spec_record): reproduce reuses a run only when it matches
    "resumed",  # where the run was resumed from a checkpoint: its timesteps, the time, the interruption (none: [])
)  # fmt: skip
_PACKAGES = ("sb3-hopper", "stable-baselines3", "torch", "gymnasium", "mujoco", "numpy")
_SBX_PACKAGES = ("sbx-rl", "jax", "flax")


@dataclass(frozen=True)
class RunSpec:
    """
    What one run trains and how it is measured.

    :param algo: the algorithm's name (:mod:`sb3_hopper.registry`; a SAC entry runs on ``options.engine``)
    :param env_id: the env id, the config entry's key
    :param seed: the seed of the model and of the training envs
    :param timesteps: the budget (None: the entry's ``n_timesteps``; an SB3 baseline has no entry: give it)
    :param config: a zoo-format YAML file (None: the packaged entry)
    :param overrides: entry keys replaced or added (``-p key=value``)
    :param options: the VecEnv backend, EnvPool threads, SAC engine and torch device
    :param eval_freq: timesteps between evaluations (0: none, and the final weights are scored)
    :param eval_episodes: episodes an evaluation
    :param eval_at_start: whether to evaluate once before training
    :param final_episodes: episodes of the final evaluation
    :param eval_envs: evaluation envs stepped at once (at most one an episode)
    :param log_interval: ``learn()``'s ``log_interval`` (None: the record's)
    :param diagnostics_freq: timesteps between measurements of an on-policy update into ``diagnostics.csv``
        (:class:`~sb3_hopper.callbacks.PolicyDiagnosticsCallback`; 0: none); it only measures, the run trains the same
    :param checkpoint_freq: timesteps between checkpoints of the run (:mod:`sb3_hopper.callbacks.checkpoint`; 0:
        none): a run stopped mid-way resumes from its last one when it is run again into the same folder (with
        :func:`run`'s ``resume`` judge)
    :param trusted: packages whose classes the entry's ``env_wrapper`` / ``callback`` may name, besides the defaults
    """

    algo: str
    env_id: str = "Hopper-v4"
    seed: int = 0
    timesteps: int | None = None
    config: str | None = None
    overrides: dict[str, Any] = field(default_factory=dict)
    options: RunOptions = field(default_factory=RunOptions)
    eval_freq: int = 10_000
    eval_episodes: int = 10
    eval_at_start: bool = False
    final_episodes: int = 50
    eval_envs: int = EVAL_ENVS
    log_interval: int | None = None
    diagnostics_freq: int = 0
    checkpoint_freq: int = 0
    trusted: tuple[str, ...] = ()

    @property
    def record(self) -> Algo:
        """The registry's record this run trains (a SAC entry: the one of its engine)."""
        return registry.on_engine(self.algo, self.options.engine)


def spec_record(spec: RunSpec) -> dict[str, Any]:
    """
    What a run was made under, as its ``result.json`` records it (``spec``): every field of ``spec`` as JSON values,
    the config file as an absolute path.
    """
    record = asdict(spec)
    record["config"] = str(Path(spec.config).resolve()) if spec.config else None
    return json.loads(json.dumps(record, default=repr))


def accepted_overrides(algo: str, overrides: dict[str, Any]) -> dict[str, Any]:
    """The overrides that ``algo`` accepts (its class's arguments and the zoo keys): ``buffer_size`` leaves REINFORCE alone."""
    accepted = {*constructor_parameters(registry.REGISTRY[algo].algo_class), *ZOO_KEYS}
    return {key: value for key, value in overrides.items() if key in accepted}


def load_spec_entry(spec: RunSpec) -> ZooEntry | None:
    """The checked config entry of the run, with its overrides; None for an SB3 algorithm with its defaults (no entry)."""
    if spec.record.config is None:
        return None
    return load_entry(spec.algo, spec.env_id, spec.config, spec.overrides, trusted=spec.trusted, engine=spec.options.engine)


def make_eval_env(spec: RunSpec, entry: ZooEntry | None, seed: int, episodes: int) -> VecEnv:
    """An evaluation VecEnv for ``episodes`` episodes: ``spec.eval_envs`` envs from ``seed`` on, one an episode at most
    (an env without an episode to run would step for nothing); frozen normalisation when the entry normalizes."""
    n_envs = min(spec.eval_envs, episodes)
    if entry is None:
        return make_vec_env(spec.env_id, n_envs=n_envs, seed=seed, vec_env=spec.options.vec_env)
    return entry.make_env(seed=seed, n_envs=n_envs, training=False, options=spec.options)


def build(spec: RunSpec, verbose: int = 0) -> tuple[ZooEntry | None, VecEnv, BaseAlgorithm]:
    """The run's entry, training env and model (a bad combination of arguments fails here, before anything is written)."""
    entry = load_spec_entry(spec)
    if entry is None:
        env = make_vec_env(spec.env_id, seed=spec.seed, vec_env=spec.options.vec_env)
        cls: Any = spec.record.algo_class  # an SB3 class, with its defaults
        model = cls("MlpPolicy", env, seed=spec.seed, device=spec.options.device, verbose=verbose)
        return None, env, model
    env = entry.make_env(seed=spec.seed, options=spec.options)
    return entry, env, entry.make_model(env, spec.options, seed=spec.seed, verbose=verbose)


def _plain(value: Any) -> Any:
    """A YAML-safe copy: numbers, strings, lists and dicts as they are, anything else as its repr."""
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, (list, tuple)):
        return [_plain(item) for item in value]
    if isinstance(value, dict):
        return {str(key): _plain(item) for key, item in value.items()}
    return repr(value)


def versions(record: Algo) -> dict[str, str]:
    """The versions of the libraries a run of ``record`` depends on (the SBX engine's too)."""
    names = _PACKAGES + (_SBX_PACKAGES if record.engine == "sbx" else ())  # only SAC records have another engine
    found = {}
    for name in names:
        try:
            found[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            continue
    return found


def threads(record: Algo) -> dict[str, Any]:
    """The threads a run of ``record`` computed on: torch's count, and on the SBX engine the ``XLA_FLAGS`` JAX read."""
    found: dict[str, Any] = {"torch": th.get_num_threads()}
    if record.engine == "sbx":
        found["xla_flags"] = os.environ.get("XLA_FLAGS")
    return found


def _config_record(spec: RunSpec, entry: ZooEntry | None, model: BaseAlgorithm, timesteps: int) -> dict[str, Any]:
    config: dict[str, Any] = {"algo": spec.algo, "env": spec.env_id, "seed": spec.seed, "n_timesteps": timesteps}
    # The YAML file given with --config, or None for the packaged one (portable across machines)
    config["config"] = spec.config
    config["vec_env"] = spec.options.vec_env
    config["sac_backend"] = spec.options.engine
    config["hyperparams"] = {**(entry.raw if entry is not None else {}), "n_timesteps": timesteps}
    # Every constructor argument as the model holds it, defaults included (for the record; not read back)
    config["resolved"] = {
        name: _plain(getattr(model, name)) for name in constructor_parameters(type(model)) if hasattr(model, name)
    }
    return config


def save_model(model: BaseAlgorithm, env: VecEnv, folder: Path) -> None:
    """
    ``model.zip``, and ``vecnormalize.pkl`` when training normalizes, each written whole or not at all
    (:func:`~sb3_hopper.common.files.write_atomically`).

    :raises OSError: a file could not be written (its message names it); the file of before, if any, is kept
    """
    write_atomically(folder / "model.zip", model.save)
    if isinstance(env, VecNormalize):
        write_atomically(folder / "vecnormalize.pkl", lambda path: env.save(str(path)))


# Signals that stop a command as Ctrl-C does, the exit status 128 + their number: Ctrl-C, `kill`'s default (and a
# batch system's or a container's stop), a closed terminal
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


class Interrupted(KeyboardInterrupt):
    """
    A signal that stops a run as Ctrl-C does (``sb3-hopper`` raises it on SIGTERM and SIGHUP): the model trained so
    far is saved and the run folder marked (``interrupted.json``).

    :param signum: the signal's number
    """

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum

    def __reduce__(self) -> tuple[Any, ...]:  # pickled (to another process) by its number, not its args
        return type(self), (self.signum,)


def _note(error: BaseException, note: str) -> None:
    """Add ``note`` to ``error``'s ``__notes__`` (``BaseException.add_note`` of Python 3.11, by hand for 3.10)."""
    error.__notes__ = [*getattr(error, "__notes__", ()), note]


def _keep_what_was_trained(model: BaseAlgorithm, env: VecEnv, folder: Path, error: BaseException) -> None:
    """Save the model after ``error`` stopped its training; a save that fails is a note of ``error``, which goes on."""
    try:
        save_model(model, env, folder)
    except Exception as failure:  # a full disk, say: the reason training stopped is still the news
        _note(error, f"the model trained so far could not be saved: {failure}")


@contextlib.contextmanager
def _marked_if_interrupted(folder: Path, model: BaseAlgorithm) -> Iterator[None]:
    """On Ctrl-C or a stop signal (:class:`Interrupted`), write ``folder/interrupted.json``: the signal, the timesteps
    trained and the time; the interrupt goes on."""
    try:
        yield
    except KeyboardInterrupt as interrupt:
        record = {
            "signal": signal.Signals(getattr(interrupt, "signum", signal.SIGINT)).name,
            "timesteps": int(model.num_timesteps),
            "time": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        }
        try:
            write_atomically(folder / "interrupted.json", lambda path: path.write_text(json.dumps(record) + "\n"))
        except OSError as failure:
            _note(interrupt, f"the run folder could not be marked interrupted: {failure}")
        raise


def _interruption(path: Path) -> dict[str, Any] | None:
    """What ``interrupted.json`` recorded of the stop a run resumes after (None: none); one that is not a record (cut
    short by a kill, edited, nested too deep, a folder) is said so, rather than failing every rerun."""
    if not (path.exists() or path.is_symlink()):
        return None
    try:
        record = read_json(path)
    except (OSError, ValueError) as error:
        record = None
        reason = f"{type(error).__name__}: {error}"
    else:
        reason = "" if isinstance(record, dict) else f"{type(record).__name__}, not a record"
    if reason:
        kept = f"; it is kept as {broken_name(path)}" if path.is_dir() and not path.is_symlink() else ""
        warnings.warn(
            f"{path} is unreadable ({reason}): the resumption records no interruption{kept}",
            checkpoint.CheckpointWarning,
            stacklevel=3,
        )
        return {"unreadable": reason}
    return record


def _clear_interruption(path: Path) -> None:
    """``interrupted.json`` out of the way of the resumed run, once its resumption is recorded: removed, or a folder in
    its place (someone's) kept under :func:`~sb3_hopper.common.files.broken_name`."""
    if path.is_dir() and not path.is_symlink():
        os.rename(path, broken_name(path))
    else:
        path.unlink(missing_ok=True)


# The judge of a run folder's checkpoint (sb3_hopper.experiments.judge.resumable): the checkpoint to resume from and
# its record (``broken`` where it cannot be resumed from), or None where the folder holds none or one of another run
Resume = Callable[[Path, RunSpec], tuple[Path, dict[str, Any]] | None]


def _not_resumed(folder: Path, judged: bool) -> ConfigError:
    """Why a run is not trained into ``folder``, which holds a checkpoint: its judge found it another run's
    (``judged``), or no judge was given to check it. Nothing in ``folder`` is overwritten."""
    found = checkpoint.find(folder)
    if judged:
        return ConfigError(
            f"{folder} holds a checkpoint of another run (another spec or entry): give another folder, or remove "
            f"{found} to train this one from the start"
        )
    return ConfigError(
        f"{folder} holds a checkpoint ({found}) and run() was given no judge of it: pass "
        "resume=sb3_hopper.experiments.judge.resumable to resume from it where it is this run's, or remove it to train "
        "this run from the start"
    )


def run(
    spec: RunSpec,
    folder: Path,
    callbacks: Sequence[BaseCallback] = (),
    verbose: int = 0,
    log_formats: Sequence[str] = (),
    progress_bar: bool = False,
    *,
    resume: Resume | None = None,
) -> dict[str, Any]:
    """
    Build, train and evaluate one run into ``folder`` (made once the model is built); return its result, also written
    as ``result.json``.

    The final evaluation scores the best weights of the periodic evaluations (``weights="best"``), or the final
    weights where there was none, on ``final_episodes`` episodes of fresh envs. On Ctrl-C, a stop signal
    (:class:`Interrupted`) or an error during training the model is saved to ``model.zip`` and the exception goes on
    (a save that fails is a note of it); on Ctrl-C or a stop signal, in training or in the final evaluation, the
    folder is marked ``interrupted.json``. ``config.yml``, the models, ``interrupted.json`` and ``result.json`` are
    written whole or not at all: a write that fails (a full disk) raises an OSError naming the file and keeps the file
    of before. With ``spec.checkpoint_freq`` the run writes checkpoints into ``folder``; a run into a folder that holds
    one resumes from the checkpoint that ``resume`` gives, and its ``result.json`` records where (``resumed``). A
    checkpoint that cannot be resumed from (a file missing, unreadable, of another moment or of another run) is set aside
    as ``checkpoint.broken-N`` (kept, with a warning naming what is wrong, and never counted as a resumption) and the
    run goes on from the whole checkpoint before it (``resume`` is asked again), or from the start (the stopped run's
    files go with it). A folder that holds a checkpoint is refused with a ConfigError, before anything is written,
    where ``resume`` is None or finds it another run's.

    :param spec: what to train and how to measure it
    :param folder: the run folder (made here if it is not there, after the model is built: a bad argument leaves none
        behind)
    :param callbacks: more callbacks for ``learn()`` (the entry's own ``callback`` list comes first)
    :param verbose: SB3 verbosity of the model and the evaluation callback
    :param log_formats: formats of the SB3 logger writing into ``folder`` (e.g. ``("stdout", "csv")``; none: SB3's default)
    :param progress_bar: SB3's progress bar
    :param resume: the judge of the folder's checkpoint, called with ``folder`` and ``spec``: the checkpoint to resume
        from and its record (``broken``: what makes it one to set aside), or None where the folder holds none or one of
        another run (:func:`sb3_hopper.experiments.judge.resumable`, which ``train`` and ``reproduce`` give). None: no
        judge, and a folder that holds a checkpoint is refused
    """
    try:
        entry, env, model = build(spec, verbose)
    except ConfigError:
        raise
    except (ValueError, TypeError, gym.error.Error) as error:  # before anything is written: no half-made run folder
        raise ConfigError(f"{spec.algo} entry {spec.env_id!r}: {error}") from error
    timesteps = spec.timesteps or (entry.n_timesteps if entry is not None else None)
    if timesteps is None:
        raise ConfigError(f"timesteps=None is invalid for {spec.algo!r}: it has no config entry to take a budget from")
    if not isinstance(spec.diagnostics_freq, int) or spec.diagnostics_freq < 0:
        raise ConfigError(f"diagnostics_freq={spec.diagnostics_freq!r} is invalid: expected an integer >= 0 (0: none)")
    if spec.diagnostics_freq and not isinstance(model, OnPolicyAlgorithm):
        raise ConfigError(
            f"diagnostics_freq={spec.diagnostics_freq} is invalid for {spec.algo!r}: the diagnostics measure on-policy "
            f"updates, and {type(model).__name__} is not an OnPolicyAlgorithm (give 0)"
        )
    if not isinstance(spec.checkpoint_freq, int) or spec.checkpoint_freq < 0:
        raise ConfigError(f"checkpoint_freq={spec.checkpoint_freq!r} is invalid: expected an integer >= 0 (0: none)")
    point = None  # the checkpoint resumed from, and its record
    if folder.is_dir() and checkpoint.find(folder) is not None:  # never trained over: resumed, or refused
        if resume is None:
            raise _not_resumed(folder, judged=False)
        point = resume(folder, spec)
        if point is None:
            raise _not_resumed(folder, judged=True)
    aside = None
    while point is not None:  # the last checkpoint that loads whole; each broken one set aside (kept), then the next
        try:
            if "broken" in point[1]:
                raise checkpoint.BrokenCheckpoint(point[1]["broken"])
            model, env = checkpoint.restore_model(point[0], model, env, spec.options.device, spec.seed, timesteps)
            break
        except checkpoint.BrokenCheckpoint as problem:
            broken, aside = point[0], checkpoint.set_aside(point[0])
            env.close()
            entry, env, model = build(spec, verbose)  # fresh: a failed load may have seeded its envs
            assert resume is not None  # a checkpoint was judged
            point = resume(folder, spec)
            if point is None and checkpoint.find(folder) is not None:
                raise _not_resumed(folder, judged=True) from None
            warnings.warn(
                f"{broken}: {problem}; set aside as {aside}, and the run "
                + (f"resumes from {point[0]}" if point is not None else "starts again from the start"),
                checkpoint.CheckpointWarning,
                stacklevel=2,
            )
    if aside is not None and point is None:  # from scratch: the stopped run's files go with its checkpoint
        checkpoint.set_aside_run(folder, aside)
    resumed: list[dict[str, Any]] = []
    seconds_before = 0.0
    if point is not None:
        saved, manifest = point
        seconds_before = float(manifest.get("train_seconds", 0.0))
        stopped = folder / "interrupted.json"
        resumed = [*manifest.get("resumed", []), {
            "timesteps": int(model.num_timesteps),  # its model's count (the judge's inspection): not the record's word
            "time": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "interrupted": _interruption(stopped),
        }]  # fmt: skip
        checkpoint.record_resumption(saved, resumed)  # a stop before the next checkpoint resumes from this one again
        _clear_interruption(stopped)
    folder.mkdir(parents=True, exist_ok=True)
    config = yaml.safe_dump(_config_record(spec, entry, model, timesteps), sort_keys=False)
    write_atomically(folder / "config.yml", lambda path: path.write_text(config))
    with _marked_if_interrupted(folder, model):
        if log_formats:
            model.set_logger(configure(str(folder), list(log_formats)))

        all_callbacks: list[BaseCallback] = entry.make_callbacks() if entry is not None else []
        evaluation = None
        if spec.eval_freq > 0:
            evaluation = AUCEvalCallback(
                make_eval_env(spec, entry, spec.seed + 10_000, spec.eval_episodes),
                eval_freq=spec.eval_freq,
                n_eval_episodes=spec.eval_episodes,
                eval_at_start=spec.eval_at_start,
                log_path=str(folder),
                best_model_save_path=str(folder),
                verbose=verbose,
            )
            all_callbacks.append(evaluation)
        diagnostics = None
        if spec.diagnostics_freq:
            diagnostics = PolicyDiagnosticsCallback(spec.diagnostics_freq, log_path=str(folder))
            all_callbacks.append(diagnostics)
        train_log = None
        if isinstance(model, OffPolicyAlgorithm):  # SAC's alpha and losses, every TRAIN_LOG_FREQ steps
            train_log = TrainLogCallback(TRAIN_LOG_FREQ, log_path=str(folder))
            all_callbacks.append(train_log)
        if point is not None:  # the folder and the callbacks as they were at the checkpoint
            checkpoint.restore_run(point[0], folder, evaluation, diagnostics, point[1], train_log)
        if spec.checkpoint_freq:
            manifest = {"spec": spec_record(spec), "resumed": resumed}
            all_callbacks.append(
                RunCheckpoint(folder, spec.checkpoint_freq, manifest, evaluation, diagnostics, seconds_before)
            )
        all_callbacks += callbacks
        start = time.perf_counter()
        # A run whose checkpoint is finished (a stop came in the final evaluation) has its budget trained: it goes
        # straight to its final evaluation. One that a callback ended short of its budget trains the rest (its callbacks
        # decide again): its record's word "finished" is not taken for the timesteps its model lacks
        try:
            if timesteps > model.num_timesteps:
                model.learn(
                    timesteps - model.num_timesteps,  # all of it, or what a resumed run has left
                    callback=CallbackList(all_callbacks),
                    log_interval=spec.log_interval or spec.record.log_interval,
                    reset_num_timesteps=point is None,
                    progress_bar=progress_bar,
                )
        except BaseException as error:  # Ctrl-C, a stop signal, or an error such as a NaN loss: keep what was trained
            _keep_what_was_trained(model, env, folder, error)
            raise
        # A resumed run: its seconds up to the checkpoint and this call's (not those lost after the checkpoint)
        train_seconds = seconds_before + time.perf_counter() - start
        save_model(model, env, folder)

        # The best weights (or the final ones), evaluated on fresh envs of a third seed
        final_env = make_eval_env(spec, entry, spec.seed + 20_000, spec.final_episodes)
        scored, weights = model, "final"
        if (folder / "best_model.zip").is_file():
            scored, weights = type(model).load(folder / "best_model.zip", device=spec.options.device), "best"
            if evaluation is not None:
                evaluation.check_best(scored, str(folder / "best_model.zip"))
        statistics = folder / ("best_model_vecnormalize.pkl" if weights == "best" else "vecnormalize.pkl")
        if isinstance(final_env, VecNormalize):
            if not statistics.is_file():  # scored on a fresh VecNormalize, its observations would be raw ones
                raise ConfigError(
                    f"{statistics} is missing: the {weights} weights of this run were trained on normalized observations "
                    "and cannot be scored without their statistics"
                )
            final_env = VecNormalize.load(str(statistics), final_env.venv)
            final_env.training, final_env.norm_reward = False, False
        returns, _ = evaluate_policy(scored, final_env, n_eval_episodes=spec.final_episodes, return_episode_rewards=True)
        evaluated = evaluation is not None and bool(evaluation.timesteps)  # none when the budget ended before the first
        auc, auc_normalized = evaluation.auc if evaluated else (None, None)  # type: ignore[union-attr]
        result = {
            "row": spec.record.name,
            "env": spec.env_id,
            "seed": spec.seed,
            "timesteps": int(model.num_timesteps),
            "updates": int(getattr(model, "_n_updates", 0)),
            "train_seconds": round(train_seconds, 1),
            "eval_seconds": round(evaluation.eval_seconds, 1) if evaluation is not None else 0.0,  # part of train_seconds
            "fps": round(model.num_timesteps / train_seconds),
            "weights": weights,
            "performance": float(np.mean(returns)),
            "performance_std": float(np.std(returns)),
            "final_episodes": spec.final_episodes,
            "eval_envs": spec.eval_envs,
            "best_eval_mean": float(evaluation.best_mean_reward) if evaluated else None,  # type: ignore[union-attr]
            "auc": auc,
            "auc_normalized": auc_normalized,
            "evaluations": len(evaluation.timesteps) if evaluated else 0,  # type: ignore[union-attr]
            "versions": versions(spec.record),
            "threads": threads(spec.record),
            "spec": spec_record(spec),
            "resumed": resumed,
        }
        write_atomically(folder / "result.json", lambda path: path.write_text(json.dumps(result, indent=2) + "\n"))
    checkpoint.remove(folder)  # the run is whole: its checkpoints (a replay buffer is large) are not needed
    return result
