"""Training throughput on Hopper-v4: sb3_hopper's algorithms next to the env alone and SB3's A2C, PPO and SAC, in one run.

Every figure is measured in this one process, so they share the machine's state. Runs are grouped
by VecEnv (gymnasium through ``DummyVecEnv`` with 1 and 8 envs, ``SubprocVecEnv`` with 8, EnvPool
with 8 envs on 1 and 2 threads); within a group each model is built and warmed up once, then the
group's figures are timed in turns, ``--repeats`` rounds of one ``learn()`` each (so a drifting
machine hits them alike), and each is reported as median and range. The env-only figure of a group
is random actions through the very same kind of VecEnv, timed in the same turns.

Models start untrained, so episode-mode figures are those of the first episodes (short episodes:
many updates per step).

    python bench/throughput.py                 # writes bench/results/throughput.{json,md}
    python bench/throughput.py --steps 2048 --sac-steps 100 --repeats 1 --out quick-look   # a quick look
"""

import argparse
import json
import os
import platform
import shlex
import statistics
import sys
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import stable_baselines3
import torch as th
from stable_baselines3 import A2C, PPO, SAC
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.vec_env import VecEnv

import sb3_hopper
from sb3_hopper import GAEReinforce, OneStepActorCritic, Reinforce, ReportSAC
from sb3_hopper.common.vec_env import make_vec_env
from sb3_hopper.sac.preset import sb3_sac_arguments

ENV_ID = "Hopper-v4"
# The report's SAC arguments; SB3's SAC cannot split start steps from the first update, so ReportSAC
# gets start_steps=learning_starts: the two then take the same actions and updates (a test checks it)
SAC_ARGS: dict[str, Any] = sb3_sac_arguments()


@dataclass
class Case:
    """One timed figure: a model on a group's VecEnv (or the env alone when ``cls`` is None)."""

    name: str
    cls: type[BaseAlgorithm] | None
    kwargs: dict[str, Any] = field(default_factory=dict)
    steps: int = 0  # timed steps per repeat (0: the group's default)
    warmup: int = 0  # warm-up steps (0: a quarter of the timed steps)
    baseline: str | None = None  # the name of the figure this one is compared with


@dataclass
class Group:
    """Figures on one kind of VecEnv."""

    name: str
    n_envs: int
    vec_env: str
    num_threads: int | None
    cases: list[Case]


def command_line() -> str:
    """The command that ran, as a shell would take it, with paths under the working directory written relative.

    A results file names what made it and nothing of the machine it ran on.
    """
    cwd = Path.cwd()

    def relative(arg: str) -> str:
        path = Path(arg)
        return str(path.relative_to(cwd)) if path.is_absolute() and path.is_relative_to(cwd) else arg

    return "python " + shlex.join(relative(arg) for arg in sys.argv)


def groups(sac_steps: int) -> list[Group]:
    """The benchmark's figures, grouped by VecEnv."""
    a2c, a2c_default, a2c_every_step = "SB3 A2C (n_steps=256)", "SB3 A2C (n_steps=5, its default)", "SB3 A2C (n_steps=1)"
    sb3_sac = "SB3 SAC (the report's arguments)"
    ppo = Case("SB3 PPO (n_steps=256: 2048-step rollouts)", PPO, {"n_steps": 256})
    one_critic_step = {"n_steps": 256, "n_critic_updates": 1}
    gae_1 = Case("GAEReinforce (n_steps=256, 1 critic step)", GAEReinforce, one_critic_step, baseline=a2c)
    gae_80 = Case("GAEReinforce (n_steps=256, 80 critic steps)", GAEReinforce, {"n_steps": 256}, baseline=a2c)
    reinforce_1 = Case("Reinforce (n_steps=256, 1 critic step)", Reinforce, one_critic_step, baseline=a2c)
    reinforce_80 = Case("Reinforce (n_steps=256, 80 critic steps)", Reinforce, {"n_steps": 256}, baseline=a2c)
    return [
        Group("gymnasium, DummyVecEnv, 8 envs", 8, "dummy", None, [
            Case(a2c_default, A2C), Case(a2c, A2C, {"n_steps": 256}), ppo, gae_1, gae_80, reinforce_1, reinforce_80,
        ]),
        Group("gymnasium, SubprocVecEnv, 8 envs", 8, "subproc", None, [Case(a2c, A2C, {"n_steps": 256}), gae_1]),
        Group("EnvPool, 8 envs, 1 thread", 8, "envpool", 1, [Case(a2c, A2C, {"n_steps": 256}), gae_1]),
        Group("EnvPool, 8 envs, 2 threads", 8, "envpool", 2, [Case(a2c, A2C, {"n_steps": 256}), ppo, gae_1, gae_80]),
        Group("gymnasium, DummyVecEnv, 16 envs", 16, "dummy", None, [
            Case(a2c_every_step, A2C, {"n_steps": 1}),
            # The tuned online entry's update (one_step_ac_online_tuned.yml), without its VecNormalize
            Case("OneStepActorCritic online (16 envs x 1 step, max_grad_norm=0.5)", OneStepActorCritic,
                 {"online": True, "max_grad_norm": 0.5}, baseline=a2c_every_step),
        ]),
        Group("gymnasium, DummyVecEnv, 1 env", 1, "dummy", None, [
            Case(a2c_default, A2C),
            Case(a2c_every_step, A2C, {"n_steps": 1}, steps=-4),
            Case("SB3 PPO (its default, n_steps=2048)", PPO),
            Case("Reinforce (the report's: episodes, 80 critic steps)", Reinforce, baseline=a2c_default),
            Case("GAEReinforce (the report's: episodes, 80 critic steps)", GAEReinforce, baseline=a2c_default),
            Case("OneStepActorCritic offline (the report's: episodes)", OneStepActorCritic, baseline=a2c_default),
            Case("OneStepActorCritic online", OneStepActorCritic, {"online": True}, steps=-4, baseline=a2c_every_step),
            Case(sb3_sac, SAC, SAC_ARGS, steps=sac_steps, warmup=600),
            Case("ReportSAC (same arguments)", ReportSAC, {**SAC_ARGS, "start_steps": 500}, steps=sac_steps, warmup=600,
                 baseline=sb3_sac),
        ]),
    ]  # fmt: skip


def _vec_env(group: Group) -> VecEnv:
    return make_vec_env(ENV_ID, n_envs=group.n_envs, seed=0, vec_env=group.vec_env, num_threads=group.num_threads)


def _env_only(env: VecEnv, steps: int) -> Callable[[], float]:
    """A timer of random actions through ``env``."""
    env.reset()
    n_steps = max(steps // env.num_envs, 1)
    actions = np.random.default_rng(0).uniform(-1, 1, (n_steps, env.num_envs, *env.action_space.shape)).astype(np.float32)

    def run() -> float:
        start = time.perf_counter()
        for action in actions:
            env.step(action)
        return n_steps * env.num_envs / (time.perf_counter() - start)

    return run


def _training(model: BaseAlgorithm, steps: int) -> Callable[[], float]:
    """A timer of ``learn(steps)`` continuing ``model``'s training."""

    def run() -> float:
        start_steps = model.num_timesteps
        start = time.perf_counter()
        model.learn(steps, reset_num_timesteps=False)
        return (model.num_timesteps - start_steps) / (time.perf_counter() - start)

    return run


def run_group(group: Group, steps: int, repeats: int) -> list[dict[str, Any]]:
    """Build and warm up every figure of a group, then time them in turns."""
    env_only_name = f"env only ({group.name}, random actions)"
    timers: list[tuple[str, Case | None, Callable[[], float], VecEnv]] = []
    env = _vec_env(group)
    timers.append((env_only_name, None, _env_only(env, steps), env))
    for case in group.cases:
        case_steps = case.steps if case.steps > 0 else steps // -case.steps if case.steps < 0 else steps
        env = _vec_env(group)
        model = case.cls("MlpPolicy", env, seed=0, device="cpu", **case.kwargs)  # type: ignore[misc]
        model.learn(case.warmup or max(case_steps // 4, 100))
        timers.append((case.name, case, _training(model, case_steps), env))
    rates: dict[str, list[float]] = {name: [] for name, *_ in timers}
    for _ in range(repeats):
        for name, _case, timer, _env in timers:
            rates[name].append(timer())
    for *_, env in timers:
        env.close()
    env_rate = statistics.median(rates[env_only_name])
    rows = []
    for name, case, *_ in timers:
        median = statistics.median(rates[name])
        row = {
            "group": group.name,
            "name": name,
            "median_fps": median,
            "fps": rates[name],
            "vs_env_only": median / env_rate,
            "baseline": case.baseline if case else None,
            "vs_baseline": median / statistics.median(rates[case.baseline]) if case and case.baseline else None,
        }
        rows.append(row)
        spread = f"[{min(rates[name]):.0f}-{max(rates[name]):.0f}]"
        print(f"{group.name:<36} {name:<58} {median:8.0f} steps/s  {spread}", flush=True)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=16384, help="timed steps per repeat (default: 16384)")
    parser.add_argument("--repeats", type=int, default=3, help="timed repeats per figure (default: 3)")
    parser.add_argument("--sac-steps", type=int, default=300, help="timed SAC steps per repeat (default: 300)")
    parser.add_argument("--threads", type=int, default=None, help="torch threads (default: torch's own)")
    parser.add_argument("--groups", nargs="+", default=None, help="only the groups whose name contains one of these")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results", help="output folder")
    args = parser.parse_args()
    warnings.filterwarnings("ignore", message=".*is out of date.*")
    if args.threads is not None:
        th.set_num_threads(args.threads)

    rows: list[dict[str, Any]] = []
    for group in groups(args.sac_steps):
        if args.groups and not any(part in group.name for part in args.groups):
            continue
        rows += run_group(group, args.steps, args.repeats)

    meta = {
        "command": command_line(),
        "env": ENV_ID,
        "steps_per_repeat": args.steps,
        "sac_steps_per_repeat": args.sac_steps,
        "repeats": args.repeats,
        "torch_threads": th.get_num_threads(),
        "cpu_count": os.cpu_count(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "versions": {
            "sb3_hopper": sb3_hopper.__version__,
            "stable_baselines3": stable_baselines3.__version__,
            "torch": th.__version__,
            "gymnasium": gym.__version__,
            "numpy": np.__version__,
            "envpool": _version("envpool"),
        },
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "throughput.json").write_text(json.dumps({"meta": meta, "rows": rows}, indent=2) + "\n")
    lines = [
        f"# Training throughput on {ENV_ID}",
        "",
        f"`{meta['command']}`: per VecEnv, {args.repeats} rounds of {args.steps} timed steps per figure "
        f"({args.sac_steps} for SAC, a quarter for the every-step updates) after a warm-up, figures timed in turns; "
        f"torch threads {meta['torch_threads']}, {meta['cpu_count']} CPUs; SB3 {stable_baselines3.__version__}, "
        f"torch {th.__version__}, envpool {meta['versions']['envpool']}.",
        "",
        "| VecEnv | run | steps/s (median) | range | / env only | / baseline | baseline |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        vs = f"{row['vs_baseline']:.2f}" if row["vs_baseline"] else ""
        lines.append(
            f"| {row['group']} | {row['name']} | {row['median_fps']:.0f} | {min(row['fps']):.0f}-{max(row['fps']):.0f} | "
            f"{row['vs_env_only']:.2f} | {vs} | {row['baseline'] or ''} |"
        )
    (args.out / "throughput.md").write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out / 'throughput.md'}")


def _version(package: str) -> str | None:
    try:
        from importlib.metadata import version

        return version(package)
    except Exception:
        return None


if __name__ == "__main__":
    main()
