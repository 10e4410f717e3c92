"""ReportSAC next to SB3's SAC with identical arguments, timed in alternation (machine drift hits both alike).

With ``start_steps`` equal to ``learning_starts`` the two take the same actions and updates (a test checks
that they end with identical parameters), so any gap is the cost of the subclass.

    python bench/sac_overhead.py      # writes bench/results/sac_overhead.md
"""

import argparse
import statistics
import sys
import time
import warnings
from pathlib import Path

import torch as th
from stable_baselines3 import SAC
from stable_baselines3.common.env_util import make_vec_env

from sb3_hopper import ReportSAC

ARGS = dict(
    learning_rate=3e-4, buffer_size=1_000_000, learning_starts=500, batch_size=512, tau=0.005, gamma=0.99,
    train_freq=50, gradient_steps=50, policy_kwargs=dict(net_arch=[256, 256]), seed=0, device="cpu",
)  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=300, help="timed steps per repeat, after 600 warm-up steps")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "sac_overhead.md")
    args = parser.parse_args()
    warnings.filterwarnings("ignore", message=".*is out of date.*")
    th.set_num_threads(1)
    rates: dict[str, list[float]] = {"SB3 SAC": [], "ReportSAC (start_steps=500)": []}
    for _ in range(args.repeats):
        for name, cls, extra in (("SB3 SAC", SAC, {}), ("ReportSAC (start_steps=500)", ReportSAC, {"start_steps": 500})):
            model = cls("MlpPolicy", make_vec_env("Hopper-v4", seed=0), **ARGS, **extra)
            model.learn(600)
            start = time.perf_counter()
            model.learn(args.steps, reset_num_timesteps=False)
            rates[name].append(args.steps / (time.perf_counter() - start))
            print(f"{name}: {rates[name][-1]:.1f} steps/s", flush=True)
    base = statistics.median(rates["SB3 SAC"])
    lines = [
        "# ReportSAC next to SB3's SAC, identical arguments, Hopper-v4",
        "",
        f"`python bench/sac_overhead.py {' '.join(sys.argv[1:])}`".replace(" `", "`") + f": {args.repeats} alternations of "
        f"{args.steps} timed steps after 600 warm-up steps (training from step 500), one torch thread.",
        "",
        "| run | steps/s (median) | each repeat | / SB3 SAC |",
        "|---|---|---|---|",
    ]
    for name, values in rates.items():
        each = ", ".join(f"{value:.1f}" for value in values)
        lines.append(f"| {name} | {statistics.median(values):.1f} | {each} | {statistics.median(values) / base:.2f} |")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines) + "\n")
    print(args.out.read_text())


if __name__ == "__main__":
    main()
