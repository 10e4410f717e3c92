"""Per seed, a screen variant's evaluation curve in numbers: what docs/results/stability.md quotes of the curves.

    python bench/curve_summary.py docs/results/stability_1m/one_step_ac_tuned/tuned

Each run's mean evaluation return (``evaluations.npz``) every 100k steps, its best evaluation and where, the first
step at which it stands (``--stand``: 900, the alive bonus of a 1000-step episode, about), the share of its
evaluations at or above it, and the range of the curve from ``--after`` steps on.
"""

import argparse
import sys
from pathlib import Path

import numpy as np

from sb3_hopper.experiments.report import load_curve, load_runs


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("folder", type=Path)
    parser.add_argument("--stand", type=float, default=900.0, help="the return of standing (default: 900)")
    parser.add_argument("--after", type=int, default=200_000, help="the range from this step on (default: 200000)")
    args = parser.parse_args(argv)
    print(f"| row | seed | every 100k steps | best (at) | first >= {args.stand:.0f} | share >= {args.stand:.0f} "
          f"| range from {args.after} |")  # fmt: skip
    print("|---|---|---|---|---|---|---|")
    for run in load_runs(args.folder):
        steps, returns = load_curve(args.folder, run["row"], run["seed"])
        marks = ", ".join(f"{returns[np.argmin(np.abs(steps - step))]:.0f}" for step in range(0, int(steps[-1]) + 1, 100_000))
        standing = returns >= args.stand
        first = f"{steps[np.argmax(standing)]:.0f}" if standing.any() else "-"
        late = returns[steps >= args.after]  # none where the run is shorter than --after (a 100k SAC run)
        span = f"{late.min():.0f}-{late.max():.0f}" if late.size else "-"
        print(
            f"| {run['row']} | {run['seed']} | {marks} | {returns.max():.0f} ({steps[np.argmax(returns)]:.0f}) | {first} | "
            f"{standing.mean():.2f} | {span} |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
