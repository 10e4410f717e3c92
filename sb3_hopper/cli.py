"""The ``sb3-hopper`` command.

``sb3-hopper train ALGO`` trains one of the report's on-policy algorithms with its defaults (the
report's settings), saves the model and prints the final evaluation of its deterministic policy.
"""

import argparse
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy

from sb3_hopper.common.pg_algorithm import PolicyGradientAlgorithm
from sb3_hopper.one_step_ac import OneStepActorCritic
from sb3_hopper.reinforce import GAEReinforce, Reinforce

# Name on the command line -> (class, constructor arguments): one entry per row of the report's table
ALGOS: dict[str, tuple[type[PolicyGradientAlgorithm], dict[str, Any]]] = {
    "reinforce": (Reinforce, {}),
    "gae_reinforce": (GAEReinforce, {}),
    "one_step_ac": (OneStepActorCritic, {"online": False}),
    "one_step_ac_online": (OneStepActorCritic, {"online": True}),
}


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text}")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="sb3-hopper", description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True)
    train = commands.add_parser("train", help="train an algorithm and print its final evaluation")
    train.add_argument("algo", choices=sorted(ALGOS), help="the algorithm (a row of the report's table)")
    train.add_argument("--env", default="Hopper-v4", help="Gymnasium env id (default: Hopper-v4)")
    train.add_argument("--timesteps", type=_positive_int, default=100_000, help="training budget (default: 100000)")
    train.add_argument("--seed", type=int, default=0, help="random seed (default: 0)")
    train.add_argument("--n-envs", type=_positive_int, default=1, help="number of envs (several need --n-steps)")
    train.add_argument("--n-steps", type=_positive_int, default=None, help="fixed-steps rollouts instead of episodes")
    train.add_argument("--eval-episodes", type=_positive_int, default=50, help="final evaluation episodes (default: 50)")
    train.add_argument("--log-dir", type=Path, default=Path("logs"), help="where the model is saved (default: logs)")
    train.add_argument("--device", default="cpu", help="torch device (default: cpu)")
    train.add_argument("--threads", type=_positive_int, default=None, help="torch threads (default: torch's)")
    train.add_argument("--verbose", type=int, default=0, help="SB3 verbosity (default: 0)")
    return parser


def train(args: argparse.Namespace) -> dict[str, Any]:
    cls, kwargs = ALGOS[args.algo]
    kwargs = dict(kwargs)
    if args.n_steps is not None:
        if args.algo.startswith("one_step_ac"):
            raise SystemExit(f"--n-steps is not accepted by {args.algo}: its rollout unit is fixed (online or offline)")
        kwargs["n_steps"] = args.n_steps
    if args.threads is not None:
        th.set_num_threads(args.threads)
    env = make_vec_env(args.env, n_envs=args.n_envs, seed=args.seed)
    eval_env = make_vec_env(args.env, n_envs=1, seed=args.seed + 10_000)
    model = cls("MlpPolicy", env, seed=args.seed, device=args.device, verbose=args.verbose, **kwargs)
    start = time.perf_counter()
    model.learn(args.timesteps, progress_bar=sys.stderr.isatty())
    train_seconds = time.perf_counter() - start

    run_dir = args.log_dir / f"{args.algo}_{args.env}_seed{args.seed}"
    run_dir.mkdir(parents=True, exist_ok=True)
    model.save(run_dir / "model.zip")
    episode_rewards, _ = evaluate_policy(
        model, eval_env, n_eval_episodes=args.eval_episodes, deterministic=True, return_episode_rewards=True
    )
    result = {
        "algo": args.algo,
        "env": args.env,
        "seed": args.seed,
        "timesteps": model.num_timesteps,
        "updates": model._n_updates,
        "train_seconds": round(train_seconds, 1),
        "fps": round(model.num_timesteps / train_seconds),
        "eval_episodes": args.eval_episodes,
        "mean_reward": float(np.mean(episode_rewards)),
        "std_reward": float(np.std(episode_rewards)),
        "arguments": {key: str(value) if isinstance(value, Path) else value for key, value in vars(args).items()},
    }
    (run_dir / "result.json").write_text(json.dumps(result, indent=2) + "\n")
    return result


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command == "train":
        try:
            result = train(args)
        except ValueError as error:  # a bad hyperparameter combination, raised before training
            parser.error(str(error))
        print(
            f"{result['algo']} on {result['env']} (seed {result['seed']}): {result['timesteps']} steps in "
            f"{result['train_seconds']} s ({result['fps']} steps/s); final evaluation over "
            f"{result['eval_episodes']} episodes: {result['mean_reward']:.1f} +/- {result['std_reward']:.1f}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
