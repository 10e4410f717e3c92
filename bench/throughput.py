"""Training throughput on Hopper-v4: sb3_hopper's algorithms next to SB3's A2C, in one run.

Every figure is measured in this one process, so they share the machine's state: a warm-up
``learn()``, then ``--repeats`` timed ``learn()`` calls of ``--steps`` steps each (fewer for the
online one-step actor-critic, which updates every step), reported as median and spread.
Models start untrained, so episode-mode figures are those of the first episodes (short
episodes: many updates per step).

    python bench/throughput.py                 # writes bench/results/throughput.{json,md}
    python bench/throughput.py --steps 2000 --sac-steps 100 --repeats 1 --out bench/results/quick   # a quick look
"""

import argparse
import json
import os
import platform
import statistics
import sys
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import stable_baselines3
import torch as th
from stable_baselines3 import A2C, SAC
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.env_util import make_vec_env

import sb3_hopper
from sb3_hopper import GAEReinforce, OneStepActorCritic, Reinforce, ReportSAC

ENV_ID = "Hopper-v4"


def env_only(steps: int) -> float:
    """Random actions through the same DummyVecEnv the algorithms get."""
    env = make_vec_env(ENV_ID, n_envs=1, seed=0)
    env.reset()
    actions = np.stack([env.action_space.sample() for _ in range(steps)])[:, None, :]
    start = time.perf_counter()
    for action in actions:
        env.step(action)
    return steps / (time.perf_counter() - start)


def training_fps(make_model: Callable[[], BaseAlgorithm], steps: int, warmup: int, repeats: int) -> list[float]:
    model = make_model()
    model.learn(warmup)
    rates = []
    for _ in range(repeats):
        start_steps = model.num_timesteps
        start = time.perf_counter()
        model.learn(steps, reset_num_timesteps=False)
        rates.append((model.num_timesteps - start_steps) / (time.perf_counter() - start))
    return rates


def cases(steps: int, sac_steps: int) -> list[tuple[str, type[BaseAlgorithm], dict[str, Any], int, int]]:
    """(name, class, arguments, timed steps per repeat, warm-up steps), all on one Hopper-v4 env."""
    # The report's SAC, and SB3's SAC with identical arguments (SB3 cannot split start steps from the first
    # update, so both start acting and updating at 500 steps: the comparison is the cost of the subclass)
    sac: dict[str, Any] = dict(
        learning_rate=3e-4, buffer_size=1_000_000, learning_starts=500, batch_size=512, tau=0.005, gamma=0.99,
        train_freq=50, gradient_steps=50, policy_kwargs=dict(net_arch=[256, 256]),
    )  # fmt: skip
    warm = quarter = max(steps // 4, 100)
    return [
        ("SB3 A2C (n_steps=5, its default)", A2C, {}, steps, warm),
        ("SB3 A2C (n_steps=2048)", A2C, {"n_steps": 2048}, steps, warm),
        ("SB3 A2C (n_steps=1, an update every step)", A2C, {"n_steps": 1}, quarter, warm),
        ("Reinforce (episodes, 80 critic steps)", Reinforce, {}, steps, warm),
        ("GAEReinforce (episodes, 80 critic steps)", GAEReinforce, {}, steps, warm),
        ("Reinforce (n_steps=2048, 80 critic steps)", Reinforce, {"n_steps": 2048}, steps, warm),
        ("Reinforce (n_steps=2048, 1 critic step)", Reinforce, {"n_steps": 2048, "n_critic_updates": 1}, steps, warm),
        ("OneStepActorCritic offline", OneStepActorCritic, {}, steps, warm),
        ("OneStepActorCritic online", OneStepActorCritic, {"online": True}, quarter, warm),
        ("SB3 SAC (the report's arguments)", SAC, sac, sac_steps, 1000),
        ("ReportSAC (same arguments, start_steps=500)", ReportSAC, {**sac, "start_steps": 500}, sac_steps, 1000),
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=8192, help="timed steps per repeat (default: 8192)")
    parser.add_argument("--repeats", type=int, default=3, help="timed repeats per figure (default: 3)")
    parser.add_argument("--sac-steps", type=int, default=500, help="timed SAC steps per repeat (default: 500)")
    parser.add_argument("--threads", type=int, default=1, help="torch threads (default: 1)")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results", help="output folder")
    args = parser.parse_args()
    warnings.filterwarnings("ignore", message=".*is out of date.*")
    th.set_num_threads(args.threads)

    env_rate = statistics.median(env_only(args.steps) for _ in range(args.repeats))
    rows = [{"name": "env only (DummyVecEnv, random actions)", "median_fps": env_rate, "fps": [env_rate]}]
    print(f"{rows[0]['name']:<45} {env_rate:8.0f} steps/s", flush=True)
    a2c_rate = None
    for name, cls, kwargs, steps, warmup in cases(args.steps, args.sac_steps):

        def factory(cls: type[BaseAlgorithm] = cls, kwargs: dict[str, Any] = kwargs) -> BaseAlgorithm:
            return cls("MlpPolicy", make_vec_env(ENV_ID, n_envs=1, seed=0), seed=0, device="cpu", **kwargs)

        rates = training_fps(factory, steps, warmup, args.repeats)
        median = statistics.median(rates)
        a2c_rate = a2c_rate or median
        rows.append({"name": name, "median_fps": median, "fps": rates})
        print(f"{name:<45} {median:8.0f} steps/s  [{min(rates):.0f}-{max(rates):.0f}]", flush=True)

    for row in rows:
        row["vs_env_only"] = row["median_fps"] / env_rate
        row["vs_sb3_a2c_default"] = row["median_fps"] / a2c_rate  # type: ignore[operator]
    sac_rate = next(row["median_fps"] for row in rows if row["name"].startswith("SB3 SAC"))
    for row in rows:
        row["vs_sb3_sac"] = row["median_fps"] / sac_rate if "SAC" in row["name"] else None
    meta = {
        "command": "python " + " ".join(sys.argv),
        "env": ENV_ID,
        "n_envs": 1,
        "steps_per_repeat": args.steps,
        "repeats": args.repeats,
        "torch_threads": args.threads,
        "cpu_count": os.cpu_count(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "versions": {
            "sb3_hopper": sb3_hopper.__version__,
            "stable_baselines3": stable_baselines3.__version__,
            "torch": th.__version__,
            "gymnasium": gym.__version__,
            "numpy": np.__version__,
        },
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "throughput.json").write_text(json.dumps({"meta": meta, "rows": rows}, indent=2) + "\n")
    lines = [
        f"# Training throughput on {ENV_ID}, one env (DummyVecEnv)",
        "",
        f"`{meta['command']}`: {args.repeats} repeats of {args.steps} steps after a warm-up, torch threads "
        f"{args.threads}, {meta['cpu_count']} CPUs; SB3 {stable_baselines3.__version__}, torch {th.__version__}.",
        "",
        "| run | steps/s (median) | range | / env only | / SB3 A2C default | / SB3 SAC |",
        "|---|---|---|---|---|---|",
    ]
    for row in rows:
        lines.append(
            f"| {row['name']} | {row['median_fps']:.0f} | {min(row['fps']):.0f}-{max(row['fps']):.0f} | "
            f"{row['vs_env_only']:.2f} | {row['vs_sb3_a2c_default']:.2f} | "
            + (f"{row['vs_sb3_sac']:.2f} |" if row.get("vs_sb3_sac") else " |")
        )
    (args.out / "throughput.md").write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out / 'throughput.md'}")


if __name__ == "__main__":
    main()
