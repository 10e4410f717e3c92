"""Per seed, what a screen variant's updates did: the numbers that docs/results/stability.md quotes.

    python bench/diagnostics_summary.py docs/results/stability_1m/one_step_ac_online_tuned/tuned

Reads each run's ``result.json`` and ``diagnostics.csv`` (``--diagnostics-freq``): performance and final; the mean
std's range from ``--after`` steps on; the highest std and the lowest over states from ``--late`` steps on, with the
range of the fraction of action means out of bounds there; the medians of the critic's explained variance and of
the KL of an update from ``--after`` on; the KL at ``--after`` and at the last measurement, and there the mean std
and the fraction out of bounds.
"""

import argparse
import csv
import statistics
import sys
from pathlib import Path

from sb3_hopper.experiments.report import load_runs, run_dir


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("folder", type=Path)
    parser.add_argument("--after", type=int, default=80_000, help="from this step on (default: 80000)")
    parser.add_argument("--late", type=int, default=500_000, help="late training, from this step on (default: 500000)")
    args = parser.parse_args(argv)
    print(
        "| row | seed | performance | final (x performance) | mean std | highest std (late) | lowest std (late) "
        "| out of bounds (late) | explained variance (median) | KL (median) | KL: first, last "
        "| last: mean std, out of bounds |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for run in load_runs(args.folder):
        path = run_dir(args.folder, run["row"], run["seed"]) / "diagnostics.csv"
        if not path.is_file():
            continue
        with path.open() as file:
            rows = [{key: float(value) for key, value in row.items() if value} for row in csv.DictReader(file)]
        after = [row for row in rows if row["timesteps"] >= args.after]
        late = [row for row in rows if row["timesteps"] >= args.late]
        if not after or not late:
            continue
        std = [row["std_mean"] for row in after]
        bounds = [row["out_of_bounds"] for row in late]
        print(
            f"| {run['row']} | {run['seed']} | {run['performance']:.0f} | {run['final']:.0f} "
            f"({run['final'] / run['performance']:.2f} x) | "
            f"{min(std):.2f}-{max(std):.2f} | {max(row['std_max'] for row in late):.2f} | "
            f"{min(row['std_min'] for row in late):.3f} | {min(bounds):.2f}-{max(bounds):.2f} | "
            f"{statistics.median(row['explained_variance'] for row in after if 'explained_variance' in row):.3f} | "
            f"{statistics.median(row['kl'] for row in after):.1e} | {after[0]['kl']:.1e}, {rows[-1]['kl']:.1e} | "
            f"{rows[-1]['std_mean']:.2f}, {rows[-1]['out_of_bounds']:.2f} |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
