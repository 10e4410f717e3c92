"""Two runs of bench/throughput.py side by side: each figure before and after a change, and their ratio.

    python bench/compare_throughput.py bench/results/custom_policy_before bench/results/custom_policy_after \
        --out bench/results/custom_policy.md
"""

import argparse
import json
import sys
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("before", type=Path, help="folder of the first run's throughput.json")
    parser.add_argument("after", type=Path, help="folder of the second run's throughput.json")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    before, after = (json.loads((folder / "throughput.json").read_text())["rows"] for folder in (args.before, args.after))
    by_name = {(row["group"], row["name"]): row for row in before}
    lines = [
        f"# Throughput before and after (`{args.before}` vs `{args.after}`)",
        "",
        "Medians of the runs' rounds, steps per second (range over rounds); `bench/throughput.py`, the same groups.",
        "The machine's speed drifts between two runs: SB3's own figures and the env alone move too. The last two",
        "columns compare each figure with its own run's env alone, and with its own run's baseline where it has one",
        "(SB3's figure of the same VecEnv): those ratios cancel the drift that hits a whole group.",
        "",
        "| VecEnv | run | before | after | after / before | / env only: before, after | / baseline: before, after |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in after:
        old = by_name.get((row["group"], row["name"]))
        if old is None:
            continue
        baseline = (
            f"{old['vs_baseline']:.2f}, {row['vs_baseline']:.2f}" if row.get("vs_baseline") and old.get("vs_baseline") else ""
        )
        lines.append(
            f"| {row['group']} | {row['name']} | {old['median_fps']:.0f} ({min(old['fps']):.0f}-{max(old['fps']):.0f}) "
            f"| {row['median_fps']:.0f} ({min(row['fps']):.0f}-{max(row['fps']):.0f}) "
            f"| {row['median_fps'] / old['median_fps']:.2f} "
            f"| {old['vs_env_only']:.2f}, {row['vs_env_only']:.2f} | {baseline} |"
        )
    args.out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
