"""The ``sb3-hopper`` command: train from a zoo config entry, evaluate a saved model, run rl_zoo3.

sb3-hopper train reinforce --env Hopper-v4 [--timesteps N] [--seed S] [--config FILE] [-p key=value ...]
sb3-hopper evaluate logs/reinforce_Hopper-v4_seed0 [--episodes 50] [--seeds 0 1 2]
sb3-hopper record logs/reinforce_Hopper-v4_seed0 [--out video.gif] [--seconds 4]   (a GIF or an MP4 of the best weights)
sb3-hopper zoo train --algo reinforce --env Hopper-v4 ...   (rl_zoo3's own loop, the `zoo` extra)
"""

import argparse
import contextlib
import dataclasses
import importlib.util
import os
import re
import signal
import sys
import tempfile
import threading
import traceback
import warnings
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import IO, Any

import numpy as np
import torch as th
import yaml
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

from sb3_hopper import __version__, registry
from sb3_hopper.callbacks import EVAL_ENVS
from sb3_hopper.callbacks.auc_eval import same_space
from sb3_hopper.common import video
from sb3_hopper.common.config import ConfigError, check_trusted, read_run_config
from sb3_hopper.common.extras import require
from sb3_hopper.common.files import write_atomically
from sb3_hopper.common.vec_env import VEC_ENVS
from sb3_hopper.configs import RunOptions, ZooEntry, load_entry
from sb3_hopper.experiments.judge import check_rebuildable, check_statistics, resumable, scan, statistics_of
from sb3_hopper.experiments.protocol import EXTRA_ROWS, QUICK, Protocol, parse_rows
from sb3_hopper.experiments.ray_backend import reproduce_ray
from sb3_hopper.experiments.report import write_diagnostics_plots, write_plot, write_table, write_train_log_plots
from sb3_hopper.experiments.reproduce import dry_run, reproduce
from sb3_hopper.run import STOP_SIGNALS, Interrupted, RunSpec, run
from sb3_hopper.sac import BACKENDS
from sb3_hopper.zoo import run_zoo

RUN_FILES = ("model.zip", "best_model.zip", "evaluations.npz", "evaluations.csv", "config.yml", "progress.csv", "result.json")


def _algo_name(text: str) -> str:
    try:
        registry.get(text, registry.TRAIN_NAMES)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None
    return text


def _whole(text: str, accepted: str) -> int:
    """An integer of the command line: digits, or a whole number written as a float (``1e6`` for a budget)."""
    try:
        return int(text)
    except ValueError:
        pass
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not value.is_integer():  # nan and inf are not
        raise argparse.ArgumentTypeError(f"expected {accepted}, got {text!r}")
    return int(value)


def _positive_int(text: str) -> int:
    value = _whole(text, "an integer >= 1")
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text}")
    return value


def _non_negative_int(text: str) -> int:
    value = _whole(text, "an integer >= 0")
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text}")
    return value


def _scalar(text: str) -> Any:
    """A command-line value: int, float (``1e-3`` too, which YAML reads as a string), else YAML, else the text."""
    for convert in (int, float):
        try:
            return convert(text)
        except ValueError:
            pass
    try:
        return yaml.safe_load(text)
    except (yaml.YAMLError, ValueError, RecursionError):
        # Not YAML (`dict(**{...})`, `@x`): the text, which the key's own check then names, not a traceback of argparse's
        return text


def _positive_float(text: str) -> float:
    value = float(text)
    if not 0 < value < float("inf"):
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text}")
    return value


def _seed(text: str) -> int:
    value = _whole(text, "a seed in 0..2**32-1")
    if not 0 <= value < 2**32:
        raise argparse.ArgumentTypeError(f"expected a seed in 0..2**32-1, got {text}")
    return value


def _device(text: str) -> str:
    try:
        if text != "auto":  # SB3's: a GPU where there is one
            th.device(text)
    except RuntimeError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a torch device: accepted are cpu, cuda, cuda:N, mps, auto"
        ) from None
    return text


def _package(text: str) -> str:
    try:
        return check_trusted([text])[0]
    except ConfigError as error:
        raise argparse.ArgumentTypeError(str(error).removeprefix("--trust ")) from None  # argparse names --trust


def _override(text: str) -> tuple[str, Any]:
    key, sep, value = text.partition("=")
    if not sep or not key:
        raise argparse.ArgumentTypeError(f"expected key=value, got {text!r}")
    return key.strip(), _scalar(value)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``sb3-hopper`` and its subcommands."""
    parser = argparse.ArgumentParser(
        prog="sb3-hopper", description=__doc__.splitlines()[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    parser.add_argument("--debug", action="store_true", help="show the full traceback of a failure")
    commands = parser.add_subparsers(dest="command", required=True, metavar="{train,evaluate,record,reproduce,table,plot,zoo}")

    train = commands.add_parser("train", help="train from a config entry, evaluating periodically")
    train.add_argument("algo", type=_algo_name, metavar="ALGO", help=f"one of: {', '.join(registry.TRAIN_NAMES)}")
    train.add_argument("--env", default="Hopper-v4", help="env id, the config entry (default: Hopper-v4)")
    train.add_argument("--timesteps", type=_positive_int, default=None, help="budget (default: the entry's n_timesteps)")
    train.add_argument("--seed", type=_seed, default=0, help="random seed (default: 0)")
    train.add_argument("--config", type=Path, default=None, help="zoo-format YAML file (default: the packaged one)")
    train.add_argument("--n-envs", type=_positive_int, default=None, help="number of envs (default: the entry's)")
    train.add_argument("--log-dir", type=Path, default=Path("logs"), help="where runs are written (default: logs)")
    train.add_argument("--device", type=_device, default="cpu", help="torch device (default: cpu)")
    train.add_argument(
        "-p", "--hyperparams", type=_override, nargs="+", action="extend", default=[], metavar="KEY=VALUE",
        help="override or add entry keys, e.g. -p learning_rate=1e-3 n_critic_updates=20",
    )  # fmt: skip
    train.add_argument(
        "--eval-freq", type=_non_negative_int, default=10_000, help="evaluate every N timesteps, 0: never (default: 10000)"
    )
    train.add_argument("--eval-episodes", type=_positive_int, default=10, help="episodes per evaluation (default: 10)")
    train.add_argument("--final-eval-episodes", type=_positive_int, default=50, help="final evaluation (default: 50)")
    train.add_argument(
        "--eval-envs", type=_positive_int, default=EVAL_ENVS, help=f"evaluation envs stepped at once (default: {EVAL_ENVS})"
    )
    train.add_argument("--log-interval", type=_positive_int, default=None, help="learn()'s log_interval")
    train.add_argument(
        "--diagnostics-freq", type=_non_negative_int, default=0, metavar="N",
        help="measure an update every N steps into diagnostics.csv (on-policy algorithms; default: 0, none)",
    )  # fmt: skip
    train.add_argument("--threads", type=_positive_int, default=None, help="torch threads (default: torch's)")
    train.add_argument(
        "--vec-env", choices=VEC_ENVS, default="dummy", help="VecEnv backend (default: dummy; envpool: its extra)"
    )
    train.add_argument("--envpool-threads", type=_positive_int, default=None, help="EnvPool's threads (default: EnvPool's)")
    train.add_argument(
        "--sac-backend", choices=tuple(BACKENDS), default=None, help="engine of the SAC entries (default: sb3; NAME_sbx: sbx)"
    )
    train.add_argument(
        "--trust", type=_package, nargs="+", default=[], metavar="PACKAGE",
        help="packages whose modules the entry's env_wrapper / callback may import, besides the wrapper and callback "
        "modules of gymnasium, SB3, sb3_contrib, rl_zoo3 and sb3_hopper (importing a module runs its code)",
    )  # fmt: skip
    train.add_argument("--no-progress-bar", action="store_true", help="hide the progress bar")
    train.add_argument("--verbose", type=int, default=1, help="SB3 verbosity (default: 1)")

    evaluate = commands.add_parser("evaluate", help="evaluate a saved model (a run folder or a model .zip)")
    evaluate.add_argument("path", type=Path, help="run folder of `train`, or a model .zip inside one")
    evaluate.add_argument("--episodes", type=_positive_int, default=50, help="episodes per seed (default: 50)")
    evaluate.add_argument("--seeds", type=_seed, nargs="+", default=[0], help="evaluation env seeds (default: 0)")
    evaluate.add_argument("--stochastic", action="store_true", help="sample actions instead of the deterministic policy")
    evaluate.add_argument("--device", type=_device, default="cpu", help="torch device (default: cpu)")
    evaluate.add_argument(
        "--raw-observations", action="store_true",
        help="score a run that normalizes its observations on raw ones, on purpose (without its VecNormalize "
        "statistics, which are needed otherwise: a missing statistics file is an error); said in a warning",
    )  # fmt: skip
    evaluate.add_argument(
        "--trust", type=_package, nargs="+", default=[], metavar="PACKAGE",
        help="as train's --trust: the packages the run's env_wrapper / callback need (never read from the run folder)",
    )  # fmt: skip

    record = commands.add_parser("record", help="render deterministic episodes of a saved model into a GIF or an MP4")
    record.add_argument(
        "path",
        type=Path,
        metavar="RUN",
        help="run folder of `train` or `reproduce` (its best weights), or a model .zip in one",
    )
    record.add_argument(
        "--out", type=Path, default=None,
        help="the file, a GIF or an MP4 by its suffix .gif / .mp4 (default: RUN/video.gif, in the model's folder)",
    )  # fmt: skip
    record.add_argument("--force", action="store_true", help="overwrite --out where it exists (default: refuse)")
    record.add_argument("--episodes", type=_positive_int, default=1, help="episodes (default: 1)")
    bound = record.add_mutually_exclusive_group()
    bound.add_argument(
        "--max-steps",
        type=_positive_int,
        default=None,
        metavar="N",
        help="stop after N env steps in all (default: the episodes' end)",
    )
    bound.add_argument(
        "--seconds",
        type=_positive_float,
        default=None,
        metavar="S",
        help="stop after S seconds of simulated time (S x render_fps steps)",
    )
    record.add_argument(
        "--fps", type=_positive_float, default=None,
        help="frames a second, every round(render_fps / FPS)-th step kept so the file plays in real time (default: the "
        "env's render_fps, a frame a step; a GIF's frame time is whole centiseconds, 2 at least: Hopper's GIF has 25)",
    )  # fmt: skip
    record.add_argument("--width", type=_positive_int, default=320, help="frame width in pixels (default: 320)")
    record.add_argument("--height", type=_positive_int, default=240, help="frame height in pixels (default: 240)")
    record.add_argument("--seed", type=_seed, default=0, help="env seed (default: 0)")
    record.add_argument(
        "--camera", default=None,
        help="the model's camera to render from, by name (default: track, the camera of gymnasium's MuJoCo locomotion "
        "models that follows the body, where the model has it, else free); free: gymnasium's own default, a free "
        "camera that stays where the episode starts. A name the model has not is an error",
    )  # fmt: skip
    record.add_argument(
        "--raw-observations", action="store_true", help="as evaluate's: render and score on raw observations, on purpose"
    )
    record.add_argument("--device", type=_device, default="cpu", help="torch device (default: cpu)")
    record.add_argument("--trust", type=_package, nargs="+", default=[], metavar="PACKAGE", help="as evaluate's --trust")

    reproduce = commands.add_parser("reproduce", help="the report's protocol over rows x seeds: table and figure")
    reproduce.add_argument("--out", type=Path, default=Path("results"), help="results folder (default: results)")
    reproduce.add_argument("--env", default="Hopper-v4", help="env id (default: Hopper-v4)")
    reproduce.add_argument("--rows", nargs="+", default=None, help="rows to run (default: the report's six)")
    reproduce.add_argument(
        "--extra-rows",
        action="store_true",
        help="add SB3's A2C, PPO and TD3 with their defaults, and DDPG with rl_zoo3's settings",
    )
    reproduce.add_argument("--seeds", type=_seed, nargs="+", default=None, help="seeds (default: 0 1 2 3 4)")
    reproduce.add_argument("--timesteps", type=_positive_int, default=None, help="steps a run (default: 100000)")
    reproduce.add_argument("--eval-freq", type=_positive_int, default=None, help="steps between evaluations (default: 1000)")
    reproduce.add_argument("--eval-episodes", type=_positive_int, default=None, help="episodes an evaluation (default: 20)")
    reproduce.add_argument("--final-episodes", type=_positive_int, default=None, help="episodes for the best weights (50)")
    reproduce.add_argument(
        "--eval-envs", type=_positive_int, default=None, help=f"evaluation envs stepped at once (default: {EVAL_ENVS})"
    )
    reproduce.add_argument(
        "--diagnostics-freq", type=_non_negative_int, default=None, metavar="N",
        help="measure an update every N steps into each on-policy run's diagnostics.csv (default: 0, none)",
    )  # fmt: skip
    reproduce.add_argument(
        "--checkpoint-freq", type=_non_negative_int, default=None, metavar="N",
        help="checkpoint each run every N steps; a run stopped mid-way resumes from its last checkpoint at the next "
        "call (default: 50000; 0: none)",
    )  # fmt: skip
    reproduce.add_argument("--workers", type=_positive_int, default=None, help="parallel runs (default: the CPU count)")
    reproduce.add_argument("--vec-env", choices=VEC_ENVS, default=None, help="VecEnv backend (default: dummy)")
    reproduce.add_argument("--sac-backend", choices=tuple(BACKENDS), default=None, help="SAC engine (default: sb3)")
    reproduce.add_argument("--backend", choices=("local", "ray"), default="local", help="where runs go (default: local)")
    reproduce.add_argument("--address", default=None, help="Ray cluster address (default: a local Ray instance)")
    reproduce.add_argument("--sac-gpus", type=float, default=0.0, help="GPUs per SAC task on Ray (default: 0)")
    reproduce.add_argument(
        "--max-retries", type=_non_negative_int, default=None, help="retries of a failed run (default: 2 on Ray, 0 locally)"
    )
    reproduce.add_argument("--quick", action="store_true", help="tiny budgets, 2 seeds: every file in a few minutes")
    reproduce.add_argument("--dry-run", action="store_true", help="print the plan and a time estimate, train nothing")
    reproduce.add_argument(
        "--redo",
        action="store_true",
        help="train again the runs made under another protocol or entry, and those too old to be checked (no config.yml); "
        "the old runs are kept in OUT/superseded/",
    )
    reproduce.add_argument(
        "-p", "--hyperparams", type=_override, nargs="+", action="extend", default=[], metavar="KEY=VALUE",
        help="override entry keys of every row of ours, e.g. -p buffer_size=100000",
    )  # fmt: skip
    rebuilt = (("table", "rebuild results.csv and table.md"), ("plot", "rebuild learning_curves.png (diagnostics_ROW.png)"))
    for name, text in rebuilt:
        rebuild = commands.add_parser(name, help=f"{text} from a results folder, without training")
        rebuild.add_argument("out", type=Path, help="a results folder of `reproduce`")

    zoo = commands.add_parser("zoo", help="rl_zoo3's train/enjoy with our algorithms and configs (the `zoo` extra)")
    zoo.add_argument("zoo_command", choices=["train", "enjoy"], help="the rl_zoo3 script")
    zoo.add_argument("zoo_args", nargs=argparse.REMAINDER, help="its arguments, passed through")
    return parser


# The namespace separator of an env id (gymnasium's `phys2d/CartPole-v1`) in a run folder's name: "/" would make the
# name a path of two folders. "+" is in no env id (gymnasium's ENV_ID_RE takes word characters, ":", "-" and "." only),
# so `reinforce_phys2d+CartPole-v1_seed0` is the name of that id alone, and no two ids share one (`phys2d-CartPole-v1`
# or `phys2d__CartPole-v1` are env ids of their own). The name is a label: `evaluate` and `record` read the env id
# from the run's config.yml, never from the folder's name
NAMESPACE_IN_NAMES = "+"


def run_name(algo: str, env_id: str, seed: int) -> str:
    """The name of `train`'s run folder: ``ALGO_ENV_seedS``, a namespaced env id's "/" as :data:`NAMESPACE_IN_NAMES`."""
    return f"{algo}_{env_id.replace('/', NAMESPACE_IN_NAMES)}_seed{seed}"


def _new_run_dir(log_dir: Path, name: str) -> Path:
    """
    Claim a fresh run folder in ``log_dir`` (made if missing): ``NAME``, else ``NAME_2``, ``NAME_3``, ..., the first
    that one ``os.mkdir`` makes. The mkdir is atomic, so two runs started together never share a folder; a folder
    that exists, even empty, is never reused (it may be another run's fresh claim), so no earlier run is overwritten.
    """
    if log_dir.exists() and not log_dir.is_dir():  # mkdir would say only "File exists"
        raise ConfigError(f"--log-dir {str(log_dir)!r} is not a folder: give a folder for the runs (made if missing)")
    log_dir.mkdir(parents=True, exist_ok=True)
    run_dir, index = log_dir / name, 1
    while True:
        try:
            os.mkdir(run_dir)
            return run_dir
        except FileExistsError:
            index += 1
            run_dir = log_dir / f"{name}_{index}"


def _evaluate(model: Any, env: VecEnv, episodes: int, deterministic: bool = True) -> list[float]:
    rewards, _ = evaluate_policy(
        model, env, n_eval_episodes=episodes, deterministic=deterministic, return_episode_rewards=True
    )
    return [float(reward) for reward in rewards]  # type: ignore[union-attr]


def is_terminal(stream: IO[str] | None) -> bool:
    """Whether ``stream`` is a terminal (False for a file, a pipe, a closed stream, or none)."""
    try:
        return stream is not None and stream.isatty()
    except (AttributeError, ValueError, OSError):  # no isatty, closed, detached
        return False


def use_progress_bar(stream: IO[str] | None, hidden: bool = False) -> bool:
    """
    Whether `train` shows SB3's progress bar, which rich draws on ``stream`` (sys.stdout): only on a terminal, where
    it gives the ETA (into a file rich writes a single line at the end), not with ``--no-progress-bar`` (``hidden``),
    and only with tqdm and rich (the `experiments` extra), without which SB3's ``ProgressBarCallback`` raises.
    """
    return not hidden and is_terminal(stream) and all(importlib.util.find_spec(name) for name in ("tqdm", "rich"))


def train(args: argparse.Namespace) -> dict[str, Any]:
    """``sb3-hopper train``: one run (:func:`sb3_hopper.run.run`) into a fresh folder of ``--log-dir``; return its result."""
    overrides = dict(args.hyperparams)
    if args.n_envs is not None:
        overrides["n_envs"] = args.n_envs
    if args.envpool_threads is not None and args.vec_env != "envpool":
        raise ConfigError(f"--envpool-threads {args.envpool_threads} needs --vec-env envpool (got --vec-env {args.vec_env})")
    if args.threads is not None:
        th.set_num_threads(args.threads)
    # A results row of another SAC engine (NAME_sbx) trains the entry NAME on that engine
    record, algo = registry.REGISTRY[args.algo], registry.on_engine(args.algo, "sb3").name
    engine = args.sac_backend or record.engine
    if record.engine != "sb3" and engine != record.engine:
        raise ConfigError(f"--sac-backend {engine} contradicts {args.algo}, the entry {algo} on the {record.engine} "
                          f"engine: drop --sac-backend, or train {algo}")  # fmt: skip
    spec = RunSpec(
        algo=algo,
        env_id=args.env,
        seed=args.seed,
        timesteps=args.timesteps,
        config=str(args.config) if args.config is not None else None,
        overrides=overrides,
        options=RunOptions(vec_env=args.vec_env, num_threads=args.envpool_threads, engine=engine, device=args.device),
        eval_freq=args.eval_freq,
        eval_episodes=args.eval_episodes,
        final_episodes=args.final_eval_episodes,
        eval_envs=args.eval_envs,
        log_interval=args.log_interval,
        diagnostics_freq=args.diagnostics_freq,
        trusted=tuple(args.trust),
    )
    run_dir = args.run_dir = _new_run_dir(args.log_dir, run_name(args.algo, args.env, args.seed))
    formats = ["stdout", "csv"] + (["tensorboard"] if importlib.util.find_spec("tensorboard") else [])
    progress_bar = use_progress_bar(sys.stdout, hidden=args.no_progress_bar)
    log_formats = formats if args.verbose > 0 else formats[1:]
    try:
        result = run(spec, run_dir, verbose=args.verbose, log_formats=log_formats, progress_bar=progress_bar, resume=resumable)
    except BaseException:
        # Failed before writing anything (a bad argument found while building): no half-made run folder is left.
        # rmdir removes only an empty folder: a run that wrote something keeps it all
        with contextlib.suppress(OSError):
            run_dir.rmdir()
        raise
    return {**result, "run_dir": str(run_dir)}


def _load_run(
    path: Path, device: str, trusted: Sequence[str] = (), model_name: str = "model.zip"
) -> tuple[Any, ZooEntry, RunOptions, Path]:
    model_path = path if path.suffix == ".zip" else path / model_name
    run_dir = model_path.parent
    if not model_path.is_file():
        raise ConfigError(f"no model at {str(model_path)!r}: give a run folder of `sb3-hopper train` or its model .zip")
    config_file = run_dir / "config.yml"
    if not config_file.is_file():
        raise ConfigError(f"{str(config_file)!r} is missing: a saved model is read with the config.yml that `train` writes")
    name = f"{str(config_file)!r}"
    try:
        # Bounded as a --config file, each value too (an alias bomb in the run's hyperparams is the run's file's, said so)
        config = read_run_config(config_file, name)
        hyperparams = {key: value for key, value in config["hyperparams"].items() if key != "n_timesteps"}
        algo, env_id, config_path = config["algo"], config["env"], config.get("config")
    except (TypeError, KeyError, AttributeError) as error:
        raise ConfigError(f"{name} is not the config.yml of a run ({type(error).__name__}: {error})") from None
    options = RunOptions(vec_env=config.get("vec_env", "dummy"), engine=config.get("sac_backend", "sb3"), device=device)
    # Trust comes from the command line only, never from the folder (a run's config.yml records what train trusted)
    entry = load_entry(algo, env_id, config_path, hyperparams, trusted=trusted, engine=options.engine)
    cls = entry.algo_class(options)
    try:
        model = cls.load(model_path, device=device)
    except Exception as error:  # a truncated or foreign file: SB3 raises whatever its reader met
        raise ConfigError(
            f"{str(model_path)!r} is not a {cls.__name__} model of this run ({type(error).__name__}: {error})"
        ) from None
    env = entry.make_env(0, n_envs=1, training=False, options=options)
    fits = same_space(model.observation_space, env.observation_space) and same_space(model.action_space, env.action_space)
    env.close()  # built to check the spaces only: the commands make their own
    if not fits:
        raise ConfigError(
            f"{str(model_path)!r} does not fit its run's env {env_id}: its spaces are {model.observation_space} and "
            f"{model.action_space}, the env's {env.observation_space} and {env.action_space}"
        )
    return model, entry, options, run_dir


def _frozen_env(entry: ZooEntry, options: RunOptions, statistics: Path, seed: int, raw: bool = False) -> VecEnv:
    """
    One evaluation env of ``entry``: where the run normalizes, ``VecNormalize`` with the saved ``statistics`` (checked
    by :func:`~sb3_hopper.experiments.judge.check_statistics`), frozen; ``raw``: without ``VecNormalize``, the
    observations as the env gives them. A statistics file beside a run that does not normalize is not read: its
    config.yml is the record.
    """
    if raw:
        return entry.make_env(seed, n_envs=1, normalize=False, options=options)
    if entry.normalize is not None and statistics.is_file():
        raw_env = entry.make_env(seed, n_envs=1, normalize=False, options=options)
        normalized = VecNormalize.load(str(statistics), raw_env)
        normalized.training, normalized.norm_reward = False, False
        return normalized
    return entry.make_env(seed, n_envs=1, training=False, options=options)


def evaluate(args: argparse.Namespace) -> dict[str, Any]:
    """``sb3-hopper evaluate``: mean and std of the return of a saved model, per seed and overall."""
    model, entry, options, run_dir = _load_run(args.path, args.device, args.trust)
    model_path = args.path if args.path.suffix == ".zip" else run_dir / "model.zip"
    statistics = statistics_of(model_path)
    raw = check_statistics("evaluate", entry, model_path, statistics, args.raw_observations, warn=_tell)
    per_seed = {}
    for seed in args.seeds:
        env = _frozen_env(entry, options, statistics, seed, raw=args.raw_observations)
        per_seed[seed] = _evaluate(model, env, args.episodes, deterministic=not args.stochastic)
    rewards = [reward for seed_rewards in per_seed.values() for reward in seed_rewards]
    return {
        "model": str(args.path),
        "algo": entry.algo,
        "env": entry.env_id,
        "episodes": len(rewards),
        "mean_reward": float(np.mean(rewards)),
        "std_reward": float(np.std(rewards)),
        "per_seed": {seed: (float(np.mean(values)), float(np.std(values))) for seed, values in per_seed.items()},
        "raw_observations": raw,
    }


def _missing_folders(folder: Path) -> list[Path]:
    """The folders of ``folder``'s path that do not exist, the deepest first: those that making it would make."""
    return [path for path in (folder, *folder.parents) if not path.exists()]


def record(args: argparse.Namespace) -> dict[str, Any]:
    """
    ``sb3-hopper record``: deterministic episodes of a saved model (a run folder's best weights, ``best_model.zip``,
    else its final ones) rendered offscreen into a GIF or an MP4, loaded as ``evaluate`` loads it; the file is written
    whole or not at all, and a folder made for it is removed again where it is not written. Everything that can be
    checked is checked before the first episode: the file's format, writer and folder, the OpenGL backend, the model,
    its statistics, the camera.
    """
    folder = args.path.parent if args.path.suffix == ".zip" else args.path
    out = args.out if args.out is not None else folder / "video.gif"
    video.check_writer(out, args.width, args.height)
    if out.exists() and not args.force:
        raise ConfigError(f"{str(out)!r} exists: give another --out, or --force to overwrite it")
    video.offscreen_gl(args.width, args.height)  # before the first MuJoCo env is built (video's docstring says why)
    name = "best_model.zip" if (args.path / "best_model.zip").is_file() else "model.zip"
    model, entry, options, run_dir = _load_run(args.path, args.device, args.trust, name)
    model_path = args.path if args.path.suffix == ".zip" else run_dir / name
    if not video.is_mujoco(entry.env_id):
        raise ConfigError(f"`record` renders MuJoCo envs offscreen: {entry.env_id} is not one")
    statistics = statistics_of(model_path)
    raw = check_statistics("record", entry, model_path, statistics, args.raw_observations, warn=_tell)
    # The entry's own camera, if any, gives way to --camera's (free: none)
    env_kwargs = {key: value for key, value in entry.env_kwargs.items() if key not in ("camera_name", "camera_id")}
    camera = video.pick_camera(args.camera, entry.env_id, video.camera_names(entry.env_id, env_kwargs))
    rendering = dataclasses.replace(
        entry,
        env_kwargs={
            **env_kwargs,
            "render_mode": "rgb_array",
            "width": args.width,
            "height": args.height,
            **({"camera_name": camera} if camera is not None else {}),
        },
    )
    # In this process whatever the run's backend: EnvPool renders nothing, and one env needs no subprocess
    options = dataclasses.replace(options, vec_env="dummy", num_threads=None)
    env = _frozen_env(rendering, options, statistics, args.seed, raw=args.raw_observations)
    recordings: list[video.Recording] = []
    made = _missing_folders(out.parent)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        write_atomically(
            out,
            lambda path: recordings.append(
                video.record(model, env, path, args.episodes, args.max_steps, args.seconds, args.fps)
            ),
        )
    except BaseException:
        for path in made:  # only what is empty: rmdir removes nothing else
            with contextlib.suppress(OSError):
                path.rmdir()
        raise
    finally:
        env.close()  # frees the renderer's OpenGL context before the interpreter's exit would
    (recording,) = recordings
    return {
        "out": str(out),
        "model": str(model_path),
        "algo": entry.algo,
        "env": entry.env_id,
        "width": args.width,
        "height": args.height,
        "bytes": out.stat().st_size,
        "camera": camera,
        "raw_observations": raw,
        **dataclasses.asdict(recording),
    }


def _protocol(args: argparse.Namespace) -> Any:
    protocol = QUICK if args.quick else Protocol()
    rows = parse_rows(args.rows) if args.rows else protocol.rows
    if args.extra_rows:
        rows = rows + tuple(name for name in EXTRA_ROWS if name not in rows)
    changes = {
        "env_id": args.env,
        "rows": rows,
        "seeds": tuple(args.seeds) if args.seeds else protocol.seeds,
        "extra": dict(args.hyperparams),
    }
    for key in (
        "timesteps",
        "eval_freq",
        "eval_episodes",
        "final_episodes",
        "eval_envs",
        "vec_env",
        "sac_backend",
        "diagnostics_freq",
        "checkpoint_freq",
    ):
        if getattr(args, key) is not None:
            changes[key] = getattr(args, key)
    return dataclasses.replace(protocol, **changes)


def _experiments(command: str, args: argparse.Namespace) -> int:
    try:
        require(("matplotlib", "scipy", "tqdm"), "experiments", f"sb3-hopper {command}")
    except ImportError as error:
        print(error, file=sys.stderr)
        return 2
    if command in ("table", "plot"):
        check_rebuildable(args.out)
    if command == "table":
        print(write_table(args.out))
    elif command == "plot":
        found = scan(args.out)  # once: each run left out is named once, for all the figures
        print(write_plot(args.out, found))
        for path in [*write_diagnostics_plots(args.out, found), *write_train_log_plots(args.out, found)]:
            print(path)
    elif args.dry_run:
        dry_run(_protocol(args), args.out, args.workers, redo=args.redo)
    elif args.backend == "ray":
        try:
            results = reproduce_ray(
                _protocol(args),
                args.out,
                args.address,
                args.workers,
                sac_gpus=args.sac_gpus,
                max_retries=2 if args.max_retries is None else args.max_retries,
                redo=args.redo,
            )
        except ImportError as error:
            print(error, file=sys.stderr)
            return 2
        if any("error" in result for result in results):
            return 1
        print((args.out / "table.md").read_text())
    else:
        results = reproduce(_protocol(args), args.out, args.workers, redo=args.redo, retries=args.max_retries or 0)
        if any("error" in result for result in results):
            return 1
        print((args.out / "table.md").read_text())
    return 0


# A user's mistake (a bad argument, file or folder, a missing extra): one line, exit status 2
USER_ERRORS = (ValueError, OSError, ImportError)


def _traceback_file(args: argparse.Namespace, text: str) -> Path | None:
    """
    Write a failure's traceback ``text``: into the run folder of `train` when it exists, else (or when that fails, on a
    full disk say) into a new temporary file; return where, None where neither could be written.
    """
    run_dir = getattr(args, "run_dir", None)
    if run_dir is not None and Path(run_dir).is_dir():
        with contextlib.suppress(OSError):
            write_atomically(Path(run_dir) / "error.txt", lambda path: path.write_text(text))
            return Path(run_dir) / "error.txt"
    with contextlib.suppress(OSError):
        handle, name = tempfile.mkstemp(prefix="sb3-hopper-error-", suffix=".txt")
        with os.fdopen(handle, "w") as file:
            file.write(text)
        return Path(name)
    return None


def _saved(args: argparse.Namespace) -> str:
    """What `train` kept of an interrupted or failed run, for the message."""
    run_dir = getattr(args, "run_dir", None)
    model = Path(run_dir) / "model.zip" if run_dir is not None else None
    return f"; the model trained so far is in {model}" if model is not None and model.is_file() else ""


def _notes(error: BaseException) -> str:
    """The notes of ``error`` (a save that failed after it, say), for the message."""
    return "".join(f"; {note}" for note in getattr(error, "__notes__", ()))


def _tell(line: str) -> None:
    """Print ``line`` on stderr, unless the terminal is gone (a write after SIGHUP fails): a hang-up is no traceback."""
    try:
        print(line, file=sys.stderr)
        sys.stdout.flush()
        sys.stderr.flush()
    except OSError:
        # What is still buffered would fail again when Python exits, which then exits 120: send it nowhere instead
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(OSError, ValueError):
                os.dup2(os.open(os.devnull, os.O_WRONLY), stream.fileno())


@contextlib.contextmanager
def _stop_signals_interrupt() -> Iterator[None]:
    """
    While a command runs, SIGTERM and SIGHUP raise :class:`~sb3_hopper.run.Interrupted`, as Ctrl-C (SIGINT) raises a
    KeyboardInterrupt: a run saves the model trained so far and marks its folder. A signal ignored when the command
    starts (``nohup``) stays ignored. Once one of them has come, SIGTERM and SIGHUP are ignored, so that a second
    ``kill`` does not cut the save short (a second Ctrl-C still does). The handlers of before are put back after; off
    the main thread (the only one Python runs signal handlers in) nothing changes.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    stopping = False

    def interrupt(signum: int, frame: Any) -> None:
        # Ignored here, not by SIG_IGN: a signal that comes with the first would be reported "ignored due to race
        # condition" on stderr
        nonlocal stopping
        if stopping and signum != signal.SIGINT:
            return
        stopping = True
        raise Interrupted(signum)

    # None: a handler not installed from Python, left alone
    previous = {signum: signal.getsignal(signum) for signum in STOP_SIGNALS}
    replaced = {signum: handler for signum, handler in previous.items() if handler not in (signal.SIG_IGN, None)}
    for signum in replaced:
        signal.signal(signum, interrupt)
    try:
        yield
    finally:
        for signum, handler in replaced.items():
            signal.signal(signum, handler)


# An ANSI escape sequence: CSI (colours, cursor moves) or a two-character escape
_ANSI_ESCAPE = re.compile(r"\x1b(?:\[[0-?]*[ -/]*[@-~]|[@-Z\\-_])")


@contextlib.contextmanager
def _plain_warnings() -> Iterator[None]:
    """
    While a command runs, each distinct warning (category and text) is shown once, and, where its stream (stderr) is
    no terminal, without ANSI escape sequences (gymnasium colours its ``WARN:`` yellow). Python's own "once" forgets
    what it showed whenever the warning filters change (importing sympy does, and starting a subprocess, in the middle
    of a run), so gymnasium's "Hopper-v4 is out of date" came once for each env made. ``warnings.showwarning`` is put
    back after.
    """
    show = warnings.showwarning
    shown: set[tuple[type[Warning], str]] = set()

    def showwarning(
        message: Warning | str, category: type[Warning], filename: str, lineno: int, file: Any = None, line: Any = None
    ) -> None:
        text = str(message)
        if (category, text) in shown:
            return
        shown.add((category, text))
        if "\x1b" in text and not is_terminal(sys.stderr if file is None else file):
            message = _ANSI_ESCAPE.sub("", text)
        show(message, category, filename, lineno, file, line)

    warnings.showwarning = showwarning
    try:
        yield
    finally:
        warnings.showwarning = show


def main(argv: Sequence[str] | None = None) -> int:
    """
    The console script: parse ``argv`` (default: the command line), run the subcommand, return the exit status:
    0 done; 1 a failure during training (one line, the traceback in a file, or shown with ``--debug``) or failed
    runs of ``reproduce``; 2 a user's mistake (one line naming it); 128 + the signal's number on Ctrl-C (130), SIGTERM
    (143) or SIGHUP (129), each of which `train` answers by saving the model trained so far.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        with _stop_signals_interrupt(), _plain_warnings():
            return _run_command(args)
    except KeyboardInterrupt as interrupt:
        signum = getattr(interrupt, "signum", signal.SIGINT)
        by = "" if signum == signal.SIGINT else f" by {signal.Signals(signum).name}"
        _tell(f"sb3-hopper {args.command}: interrupted{by}{_saved(args)}{_notes(interrupt)}")
        return 128 + signum
    except USER_ERRORS as error:
        if args.debug:
            raise
        _tell(f"sb3-hopper {args.command}: error: {error}{_notes(error)}")
        return 2
    except Exception as error:
        if args.debug:
            raise
        path = _traceback_file(args, traceback.format_exc())
        where = f"full traceback: {path}" if path is not None else "the traceback could not be written"
        _tell(f"sb3-hopper {args.command}: {type(error).__name__}: {error}{_saved(args)}{_notes(error)} ({where})")
        return 1


def _run_command(args: argparse.Namespace) -> int:
    """Run the parsed subcommand; its exceptions are ``main``'s to report."""
    if args.command == "zoo":
        return run_zoo(args.zoo_command, args.zoo_args)
    if args.command in ("reproduce", "table", "plot"):
        return _experiments(args.command, args)
    if args.command == "train":
        result = train(args)
        print(
            f"{result['row']} on {result['env']} (seed {result['seed']}): {result['timesteps']} steps in "
            f"{result['train_seconds']} s ({result['fps']} steps/s); {result['weights']} weights evaluated over "
            f"{result['final_episodes']} episodes: {result['performance']:.1f} +/- {result['performance_std']:.1f}; "
            f"run saved in {result['run_dir']}"
        )
    elif args.command == "record":
        result = record(args)
        returns = ", ".join(f"{value:.1f}" for value in result["returns"])
        cut = f" (the last cut after {result['steps']} steps in all)" if result["cut"] else ""
        raw = " on raw observations (--raw-observations)" if result["raw_observations"] else ""
        camera = f"camera {result['camera']}" if result["camera"] is not None else "the free camera"
        print(
            f"wrote {result['out']}: {result['frames']} frames of {result['width']}x{result['height']} at "
            f"{result['fps']:g} fps, {result['bytes']} bytes; {result['algo']} on {result['env']} "
            f"({Path(result['model']).name}){raw}, returns {returns}{cut}, from {camera}"
        )
    else:
        result = evaluate(args)
        for seed, (mean, std) in result["per_seed"].items():
            print(f"seed {seed}: {mean:.1f} +/- {std:.1f} over {args.episodes} episodes")
        raw = ", on raw observations (--raw-observations)" if result["raw_observations"] else ""
        print(f"{result['algo']} on {result['env']}: {result['mean_reward']:.1f} +/- {result['std_reward']:.1f} "
              f"over {result['episodes']} episodes{raw}")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
