"""The ``sb3-hopper`` command: train from a zoo config entry, evaluate a saved model, run rl_zoo3.

sb3-hopper train reinforce --env Hopper-v4 [--timesteps N] [--seed S] [--config FILE] [-p key=value ...]
sb3-hopper evaluate logs/reinforce_Hopper-v4_seed0 [--episodes 50] [--seeds 0 1 2]
sb3-hopper zoo train --algo reinforce --env Hopper-v4 ...   (rl_zoo3's own loop, the `zoo` extra)
"""

import argparse
import dataclasses
import importlib.util
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
import yaml
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.logger import configure
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

from sb3_hopper.callbacks import EVAL_ENVS, AUCEvalCallback
from sb3_hopper.common.config import ALGOS, ConfigError, ZooEntry, check_algo, constructor_parameters, load_entry
from sb3_hopper.common.vec_env import VEC_ENVS
from sb3_hopper.sac import BACKENDS

# log_interval of learn(): on-policy algorithms count updates (episodes, or steps online), SAC episodes;
# a tuned entry logs as its report entry
LOG_INTERVAL = {"one_step_ac_online": 5000, "sac_auto": 10, "sac_fixed": 10}
DEFAULT_LOG_INTERVAL = 100
RUN_FILES = ("model.zip", "best_model.zip", "evaluations.npz", "evaluations.csv", "config.yml", "progress.csv", "result.json")


def _algo_name(text: str) -> str:
    try:
        check_algo(text)
    except ConfigError as error:
        raise argparse.ArgumentTypeError(str(error)) from None
    return text


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text}")
    return value


def _scalar(text: str) -> Any:
    """A command-line value: int, float (``1e-3`` too, which YAML reads as a string), else YAML."""
    for convert in (int, float):
        try:
            return convert(text)
        except ValueError:
            pass
    return yaml.safe_load(text)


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
    commands = parser.add_subparsers(dest="command", required=True, metavar="{train,evaluate,reproduce,table,plot,zoo}")

    train = commands.add_parser("train", help="train from a config entry, evaluating periodically")
    train.add_argument("algo", type=_algo_name, metavar="ALGO", help=f"one of: {', '.join(ALGOS)}")
    train.add_argument("--env", default="Hopper-v4", help="env id, the config entry (default: Hopper-v4)")
    train.add_argument("--timesteps", type=_positive_int, default=None, help="budget (default: the entry's n_timesteps)")
    train.add_argument("--seed", type=int, default=0, help="random seed (default: 0)")
    train.add_argument("--config", type=Path, default=None, help="zoo-format YAML file (default: the packaged one)")
    train.add_argument("--n-envs", type=_positive_int, default=None, help="number of envs (default: the entry's)")
    train.add_argument("--log-dir", type=Path, default=Path("logs"), help="where runs are written (default: logs)")
    train.add_argument("--device", default="cpu", help="torch device (default: cpu)")
    train.add_argument(
        "-p", "--hyperparams", type=_override, nargs="+", action="extend", default=[], metavar="KEY=VALUE",
        help="override or add entry keys, e.g. -p learning_rate=1e-3 n_critic_updates=20",
    )  # fmt: skip
    train.add_argument("--eval-freq", type=int, default=10_000, help="evaluate every N timesteps, 0: never (default: 10000)")
    train.add_argument("--eval-episodes", type=_positive_int, default=10, help="episodes per evaluation (default: 10)")
    train.add_argument("--final-eval-episodes", type=_positive_int, default=50, help="final evaluation (default: 50)")
    train.add_argument(
        "--eval-envs", type=_positive_int, default=EVAL_ENVS, help=f"evaluation envs stepped at once (default: {EVAL_ENVS})"
    )
    train.add_argument("--log-interval", type=_positive_int, default=None, help="learn()'s log_interval")
    train.add_argument("--threads", type=_positive_int, default=None, help="torch threads (default: torch's)")
    train.add_argument(
        "--vec-env", choices=VEC_ENVS, default="dummy", help="VecEnv backend (default: dummy; envpool: its extra)"
    )
    train.add_argument("--envpool-threads", type=_positive_int, default=None, help="EnvPool's threads (default: EnvPool's)")
    train.add_argument(
        "--sac-backend", choices=tuple(BACKENDS), default="sb3", help="engine of the SAC entries (default: sb3)"
    )
    train.add_argument("--no-progress-bar", action="store_true", help="hide the progress bar")
    train.add_argument("--verbose", type=int, default=1, help="SB3 verbosity (default: 1)")

    evaluate = commands.add_parser("evaluate", help="evaluate a saved model (a run folder or a model .zip)")
    evaluate.add_argument("path", type=Path, help="run folder of `train`, or a model .zip inside one")
    evaluate.add_argument("--episodes", type=_positive_int, default=50, help="episodes per seed (default: 50)")
    evaluate.add_argument("--seeds", type=int, nargs="+", default=[0], help="evaluation env seeds (default: 0)")
    evaluate.add_argument("--stochastic", action="store_true", help="sample actions instead of the deterministic policy")
    evaluate.add_argument("--device", default="cpu", help="torch device (default: cpu)")

    reproduce = commands.add_parser("reproduce", help="the report's protocol over rows x seeds: table and figure")
    reproduce.add_argument("--out", type=Path, default=Path("results"), help="results folder (default: results)")
    reproduce.add_argument("--env", default="Hopper-v4", help="env id (default: Hopper-v4)")
    reproduce.add_argument("--rows", nargs="+", default=None, help="rows to run (default: the report's six)")
    reproduce.add_argument("--extra-rows", action="store_true", help="add SB3's A2C, PPO and TD3 with their defaults")
    reproduce.add_argument("--seeds", type=int, nargs="+", default=None, help="seeds (default: 0 1 2 3 4)")
    reproduce.add_argument("--timesteps", type=_positive_int, default=None, help="steps a run (default: 100000)")
    reproduce.add_argument("--eval-freq", type=_positive_int, default=None, help="steps between evaluations (default: 1000)")
    reproduce.add_argument("--eval-episodes", type=_positive_int, default=None, help="episodes an evaluation (default: 20)")
    reproduce.add_argument("--final-episodes", type=_positive_int, default=None, help="episodes for the best weights (50)")
    reproduce.add_argument(
        "--eval-envs", type=_positive_int, default=None, help=f"evaluation envs stepped at once (default: {EVAL_ENVS})"
    )
    reproduce.add_argument("--workers", type=_positive_int, default=None, help="parallel runs (default: the CPU count)")
    reproduce.add_argument("--vec-env", choices=VEC_ENVS, default=None, help="VecEnv backend (default: dummy)")
    reproduce.add_argument("--sac-backend", choices=tuple(BACKENDS), default=None, help="SAC engine (default: sb3)")
    reproduce.add_argument("--backend", choices=("local", "ray"), default="local", help="where runs go (default: local)")
    reproduce.add_argument("--address", default=None, help="Ray cluster address (default: a local Ray instance)")
    reproduce.add_argument("--sac-gpus", type=float, default=0.0, help="GPUs per SAC task on Ray (default: 0)")
    reproduce.add_argument("--max-retries", type=int, default=2, help="retries of a failed Ray task (default: 2)")
    reproduce.add_argument("--quick", action="store_true", help="tiny budgets, 2 seeds: every file in a few minutes")
    reproduce.add_argument("--dry-run", action="store_true", help="print the plan and a time estimate, train nothing")
    reproduce.add_argument(
        "-p", "--hyperparams", type=_override, nargs="+", action="extend", default=[], metavar="KEY=VALUE",
        help="override entry keys of every row of ours, e.g. -p buffer_size=100000",
    )  # fmt: skip
    for name, text in (("table", "rebuild results.csv and table.md"), ("plot", "rebuild learning_curves.png")):
        rebuild = commands.add_parser(name, help=f"{text} from a results folder, without training")
        rebuild.add_argument("out", type=Path, help="a results folder of `reproduce`")

    zoo = commands.add_parser("zoo", help="rl_zoo3's train/enjoy with our algorithms and configs (the `zoo` extra)")
    zoo.add_argument("zoo_command", choices=["train", "enjoy"], help="the rl_zoo3 script")
    zoo.add_argument("zoo_args", nargs=argparse.REMAINDER, help="its arguments, passed through")
    return parser


def _plain(value: Any) -> Any:
    """A YAML-safe copy: numbers, strings, lists and dicts as they are, anything else as its repr."""
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, (list, tuple)):
        return [_plain(item) for item in value]
    if isinstance(value, dict):
        return {str(key): _plain(item) for key, item in value.items()}
    return repr(value)


def _new_run_dir(log_dir: Path, name: str) -> Path:
    """A fresh folder: an earlier run of the same name is never overwritten."""
    run_dir, index = log_dir / name, 1
    while run_dir.exists() and any(run_dir.iterdir()):
        index += 1
        run_dir = log_dir / f"{name}_{index}"
    run_dir.mkdir(parents=True, exist_ok=True)
    return run_dir


def _save(model: Any, env: VecEnv, run_dir: Path) -> None:
    model.save(run_dir / "model.zip")
    if isinstance(env, VecNormalize):
        env.save(str(run_dir / "vecnormalize.pkl"))


def _evaluate(model: Any, env: VecEnv, episodes: int, deterministic: bool = True) -> list[float]:
    rewards, _ = evaluate_policy(
        model, env, n_eval_episodes=episodes, deterministic=deterministic, return_episode_rewards=True
    )
    return [float(reward) for reward in rewards]  # type: ignore[union-attr]


def train(args: argparse.Namespace) -> dict[str, Any]:
    """``sb3-hopper train``: build from the entry, train, save the run folder, evaluate; return the result."""
    overrides = dict(args.hyperparams)
    if args.n_envs is not None:
        overrides["n_envs"] = args.n_envs
    entry = load_entry(args.algo, args.env, args.config, overrides)
    if args.envpool_threads is not None and args.vec_env != "envpool":
        raise ConfigError(f"--envpool-threads {args.envpool_threads} needs --vec-env envpool (got --vec-env {args.vec_env})")
    entry = dataclasses.replace(entry, vec_env=args.vec_env, num_threads=args.envpool_threads, sac_backend=args.sac_backend)
    n_timesteps = args.timesteps or entry.n_timesteps
    if args.threads is not None:
        th.set_num_threads(args.threads)
    env = entry.make_env(seed=args.seed)
    # Built before anything is written: a bad combination fails here, leaving no half-made run folder
    try:
        model = entry.make_model(env, seed=args.seed, device=args.device, verbose=args.verbose)
    except ValueError as error:
        raise ConfigError(f"{args.algo} entry {args.env!r}: {error}") from error

    run_dir = _new_run_dir(args.log_dir, f"{args.algo}_{args.env}_seed{args.seed}")
    # config: the YAML file given with --config, or None for the packaged one (portable across machines)
    config_file = str(args.config) if args.config is not None else None
    config = {"algo": args.algo, "env": args.env, "seed": args.seed, "n_timesteps": n_timesteps, "config": config_file}
    config["vec_env"] = args.vec_env
    config["sac_backend"] = args.sac_backend
    config["hyperparams"] = {**entry.raw, "n_timesteps": n_timesteps}
    # Every constructor argument as the model holds it, defaults included (for the record; not read back)
    config["resolved"] = {
        name: _plain(getattr(model, name)) for name in constructor_parameters(type(model)) if hasattr(model, name)
    }
    (run_dir / "config.yml").write_text(yaml.safe_dump(config, sort_keys=False))
    formats = ["stdout", "csv"] + (["tensorboard"] if importlib.util.find_spec("tensorboard") else [])
    model.set_logger(configure(str(run_dir), formats if args.verbose > 0 else formats[1:]))

    callbacks: list[BaseCallback] = entry.make_callbacks()
    # One env an episode at most: an env without an episode to run would step for nothing
    eval_env = entry.make_env(seed=args.seed + 10_000, n_envs=min(args.eval_envs, args.eval_episodes), training=False)
    if args.eval_freq > 0:
        callbacks.append(
            AUCEvalCallback(
                eval_env,
                eval_freq=args.eval_freq,
                n_eval_episodes=args.eval_episodes,
                best_model_save_path=str(run_dir),
                log_path=str(run_dir),
                verbose=args.verbose,
            )
        )
    progress_bar = not args.no_progress_bar and all(importlib.util.find_spec(name) for name in ("tqdm", "rich"))
    start = time.perf_counter()
    try:
        model.learn(
            n_timesteps,
            callback=CallbackList(callbacks),
            log_interval=args.log_interval or LOG_INTERVAL.get(args.algo.removesuffix("_tuned"), DEFAULT_LOG_INTERVAL),
            progress_bar=progress_bar,
        )
    except BaseException as error:  # Ctrl-C, or an error such as a NaN loss: keep what was trained
        _save(model, env, run_dir)
        print(
            f"\n{type(error).__name__} at {model.num_timesteps} steps: model saved to {run_dir / 'model.zip'}", file=sys.stderr
        )
        raise
    train_seconds = time.perf_counter() - start
    _save(model, env, run_dir)

    if isinstance(env, VecNormalize) and isinstance(eval_env, VecNormalize):
        eval_env.obs_rms = env.obs_rms
    rewards = _evaluate(model, eval_env, args.final_eval_episodes)
    result = {
        "algo": args.algo,
        "env": args.env,
        "seed": args.seed,
        "run_dir": str(run_dir),
        "timesteps": model.num_timesteps,
        "updates": model._n_updates,
        "train_seconds": round(train_seconds, 1),
        "fps": round(model.num_timesteps / train_seconds),
        "eval_episodes": args.final_eval_episodes,
        "eval_envs": args.eval_envs,
        "mean_reward": float(np.mean(rewards)),
        "std_reward": float(np.std(rewards)),
    }
    (run_dir / "result.json").write_text(json.dumps(result, indent=2) + "\n")
    return result


def _load_run(path: Path, device: str) -> tuple[Any, ZooEntry, Path]:
    model_path = path if path.suffix == ".zip" else path / "model.zip"
    run_dir = model_path.parent
    if not model_path.is_file():
        raise ConfigError(f"no model at {str(model_path)!r}: give a run folder of `sb3-hopper train` or its model .zip")
    config_file = run_dir / "config.yml"
    if not config_file.is_file():
        raise ConfigError(f"{str(config_file)!r} is missing: `evaluate` needs the config.yml that `train` writes")
    config = yaml.safe_load(config_file.read_text())
    hyperparams = {key: value for key, value in config["hyperparams"].items() if key != "n_timesteps"}
    entry = load_entry(config["algo"], config["env"], config["config"], hyperparams)
    entry = dataclasses.replace(entry, vec_env=config.get("vec_env", "dummy"), sac_backend=config.get("sac_backend", "sb3"))
    return entry.algo_class.load(model_path, device=device), entry, run_dir


def evaluate(args: argparse.Namespace) -> dict[str, Any]:
    """``sb3-hopper evaluate``: mean and std of the return of a saved model, per seed and overall."""
    model, entry, run_dir = _load_run(args.path, args.device)
    per_seed = {}
    for seed in args.seeds:
        env: VecEnv
        if (run_dir / "vecnormalize.pkl").is_file():
            normalized = VecNormalize.load(str(run_dir / "vecnormalize.pkl"), entry.make_env(seed, n_envs=1, normalize=False))
            normalized.training, normalized.norm_reward = False, False
            env = normalized
        else:
            env = entry.make_env(seed, n_envs=1, training=False)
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
    }


def _protocol(args: argparse.Namespace) -> Any:
    from dataclasses import replace

    from sb3_hopper.experiments.reproduce import EXTRA_ROWS, QUICK, Protocol, parse_rows

    protocol = QUICK if args.quick else Protocol()
    rows = parse_rows(args.rows) if args.rows else protocol.rows
    if args.extra_rows:
        rows = rows + tuple(row.name for row in EXTRA_ROWS if row.name not in rows)
    changes = {
        "env_id": args.env,
        "rows": rows,
        "seeds": tuple(args.seeds) if args.seeds else protocol.seeds,
        "extra": dict(args.hyperparams),
    }
    for key in ("timesteps", "eval_freq", "eval_episodes", "final_episodes", "eval_envs", "vec_env", "sac_backend"):
        if getattr(args, key) is not None:
            changes[key] = getattr(args, key)
    return replace(protocol, **changes)


def _experiments(command: str, args: argparse.Namespace) -> int:
    try:
        import matplotlib  # noqa: F401
        import scipy  # noqa: F401
        import tqdm  # noqa: F401
    except ImportError as error:
        print(f"{command} needs the experiments extra ({error.name} is missing): pip install \"sb3-hopper[experiments]\"",
              file=sys.stderr)  # fmt: skip
        return 2
    from sb3_hopper.experiments.report import write_plot, write_table
    from sb3_hopper.experiments.reproduce import dry_run, reproduce

    if command == "table":
        print(write_table(args.out))
    elif command == "plot":
        print(write_plot(args.out))
    elif args.dry_run:
        dry_run(_protocol(args), args.out, args.workers)
    elif args.backend == "ray":
        from sb3_hopper.experiments.ray_backend import reproduce_ray

        try:
            results = reproduce_ray(
                _protocol(args), args.out, args.address, args.workers, sac_gpus=args.sac_gpus, max_retries=args.max_retries
            )
        except ImportError as error:
            print(error, file=sys.stderr)
            return 2
        if any("error" in result for result in results):
            return 1
        print((args.out / "table.md").read_text())
    else:
        results = reproduce(_protocol(args), args.out, args.workers)
        if any("error" in result for result in results):
            return 1
        print((args.out / "table.md").read_text())
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """The console script: parse ``argv`` (default: the command line), run the subcommand, return the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command == "zoo":
        from sb3_hopper.zoo import run_zoo

        return run_zoo(args.zoo_command, args.zoo_args)
    try:
        if args.command in ("reproduce", "table", "plot"):
            return _experiments(args.command, args)
        if args.command == "train":
            result = train(args)
            print(
                f"{result['algo']} on {result['env']} (seed {result['seed']}): {result['timesteps']} steps in "
                f"{result['train_seconds']} s ({result['fps']} steps/s); final evaluation over "
                f"{result['eval_episodes']} episodes: {result['mean_reward']:.1f} +/- {result['std_reward']:.1f}; "
                f"run saved in {result['run_dir']}"
            )
        else:
            result = evaluate(args)
            for seed, (mean, std) in result["per_seed"].items():
                print(f"seed {seed}: {mean:.1f} +/- {std:.1f} over {args.episodes} episodes")
            print(f"{result['algo']} on {result['env']}: {result['mean_reward']:.1f} +/- {result['std_reward']:.1f} "
                  f"over {result['episodes']} episodes")  # fmt: skip
    except ValueError as error:  # a bad config entry, row or hyperparameter, raised before training
        if not isinstance(error, ConfigError) and args.command != "reproduce":
            raise
        parser.error(str(error))
    except KeyboardInterrupt:
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
