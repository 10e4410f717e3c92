"""The cost of an evaluation of the report's protocol (20 deterministic episodes) on 1, 5, 10 and 20 envs at once.

One fixed policy per case: the tuned GAE entry trained for ``--train-steps`` (a hopper that stands and hops, long
episodes, the case that dominates a run's evaluation once it learns) and the same entry untrained (short
episodes). For each, every count of evaluation envs is timed in turns (``--repeats`` rounds), each round on
fresh envs of new seeds; the returns of all rounds are pooled per count and compared with the 1-env
evaluation's (two-sample Kolmogorov-Smirnov): the batched evaluation measures the same distribution.
A run of the dense 100k protocol makes 101 such evaluations; the table gives their cost at each count.

    python bench/eval_cost.py     # writes bench/results/eval_cost.{json,md} (a few minutes here)
"""

import argparse
import json
import os
import platform
import statistics
import time
from pathlib import Path
from typing import Any

import numpy as np
import stable_baselines3
import torch as th
from scipy import stats
from stable_baselines3.common.evaluation import evaluate_policy

from sb3_hopper.configs import load_entry

ENTRY, ENV_ID = "gae_reinforce_tuned", "Hopper-v4"
COUNTS = (1, 5, 10, 20)
EVALUATIONS_PER_RUN = 101  # the dense protocol: every 1000 steps over 100k, and at the start


def measure(model: Any, entry: Any, vec_normalize: Any, episodes: int, repeats: int) -> dict[int, dict[str, Any]]:
    """Seconds per evaluation and the pooled returns for each count of envs, timed in turns."""
    seconds: dict[int, list[float]] = {n: [] for n in COUNTS}
    returns: dict[int, list[float]] = {n: [] for n in COUNTS}
    for repeat in range(repeats):
        for n_envs in COUNTS:
            env = entry.make_env(seed=1000 * (repeat + 1) + 100 * n_envs, n_envs=n_envs, training=False)
            if vec_normalize is not None:
                env.obs_rms = vec_normalize.obs_rms
            start = time.perf_counter()
            rewards, _ = evaluate_policy(model, env, n_eval_episodes=episodes, return_episode_rewards=True)
            seconds[n_envs].append(time.perf_counter() - start)
            returns[n_envs] += [float(reward) for reward in rewards]  # type: ignore[union-attr]
            env.close()
    out = {}
    for n_envs in COUNTS:
        median = statistics.median(seconds[n_envs])
        out[n_envs] = {
            "seconds": median,
            "range": [min(seconds[n_envs]), max(seconds[n_envs])],
            "speedup": statistics.median(seconds[1]) / median,
            "per_run_minutes": median * EVALUATIONS_PER_RUN / 60,
            "mean_return": float(np.mean(returns[n_envs])),
            "std_return": float(np.std(returns[n_envs])),
            "episodes": len(returns[n_envs]),
            "ks_pvalue_vs_1": float(stats.ks_2samp(returns[1], returns[n_envs]).pvalue),
        }
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--train-steps", type=int, default=50_000, help="training of the fixed policy (default: 50000)")
    parser.add_argument("--episodes", type=int, default=20, help="episodes an evaluation (default: 20, the report's)")
    parser.add_argument("--repeats", type=int, default=3, help="timed rounds (default: 3)")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results", help="output folder")
    args = parser.parse_args()
    th.set_num_threads(1)  # as every run of reproduce

    entry = load_entry(ENTRY, ENV_ID)
    cases = {}
    for name, steps in (("untrained", 0), (f"trained {args.train_steps} steps", args.train_steps)):
        env = entry.make_env(seed=0)
        model = entry.make_model(env, seed=0, device="cpu")
        if steps:
            model.learn(steps)
        vec_normalize = model.get_vec_normalize_env()
        cases[name] = measure(model, entry, vec_normalize, args.episodes, args.repeats)
        print(name, json.dumps(cases[name], indent=1))

    record = {
        "command": "python bench/eval_cost.py",
        "entry": ENTRY,
        "env": ENV_ID,
        "episodes": args.episodes,
        "repeats": args.repeats,
        "cpus": os.cpu_count(),
        "torch_threads": 1,
        "versions": {"python": platform.python_version(), "stable_baselines3": stable_baselines3.__version__,
                     "torch": th.__version__},
        "cases": cases,
    }  # fmt: skip
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "eval_cost.json").write_text(json.dumps(record, indent=2) + "\n")
    lines = [
        "# The cost of an evaluation: envs stepped at once",
        "",
        f"`{record['command']}`: {args.episodes} deterministic episodes an evaluation of `{ENTRY}` on {ENV_ID}, "
        f"through `evaluate_policy` on a DummyVecEnv of N envs (frozen `VecNormalize`), medians of {args.repeats} "
        f"rounds timed in turns; {os.cpu_count()} CPUs, 1 torch thread. Per run: {EVALUATIONS_PER_RUN} evaluations "
        "(the dense 100k protocol). Returns pooled over the rounds; KS: two-sample Kolmogorov-Smirnov p-value "
        "against the 1-env evaluation's returns.",
        "",
        "| policy | eval envs | seconds an evaluation | range | speed-up | minutes per run | return (mean ± std) "
        "| episodes | KS p vs 1 env |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, rows in cases.items():
        for n_envs, row in rows.items():
            lines.append(
                f"| {name} | {n_envs} | {row['seconds']:.2f} | {row['range'][0]:.2f}-{row['range'][1]:.2f} | "
                f"{row['speedup']:.2f} | {row['per_run_minutes']:.1f} | {row['mean_return']:.0f} ± {row['std_return']:.0f} | "
                f"{row['episodes']} | {row['ks_pvalue_vs_1']:.2f} |"
            )
    (args.out / "eval_cost.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
