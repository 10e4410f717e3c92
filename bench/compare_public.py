"""Our Hopper-v4 results next to the report's and the public numbers for the same algorithms.

Reads ``reproduce`` folders (their ``runs/ROW/seedS/result.json`` and ``evaluations.npz``) and writes one
markdown table: per row, seeds, performance (best weights), the normalized AUC (average return over the
evaluation curve), the final evaluation (mean over seeds of the last point of the curve), and the public
figure of the same algorithm at the same budget.

    python bench/compare_public.py docs/results/tuned_100k docs/results/reproduce_onpolicy_100k \
        docs/results/report_sac_100k docs/results/tuned_sac_100k docs/results/tuned_1m --out docs/results/public_comparison.md
"""

import argparse
import sys
from pathlib import Path

import numpy as np

from sb3_hopper import registry
from sb3_hopper.experiments.report import folder_protocol, load_curve, load_runs, row_label

# Public numbers on Hopper (the project's design notes, section 3): normalized AUC at 100k / final return at
# 100k / final return at 1M. Tianshou: MuJoCo benchmark, Hopper-v3, 10 seeds (sampled actions for the
# on-policy algorithms); Spinning Up: VPG with GAE, its benchmark page (3 seeds).
PUBLIC = {
    "reinforce": ("Tianshou REINFORCE", 68, 199, 390),
    "gae_reinforce": ("Spinning Up VPG (GAE)", 99, None, 391),
    "one_step_ac": ("Tianshou A2C (the closest public actor-critic)", 478, 683, 1224),
    "one_step_ac_online": ("Tianshou A2C (the closest public actor-critic)", 478, 683, 1224),
    "sac_auto": ("Tianshou SAC", 1009, 2614, 3532),
    "sac_fixed": ("Tianshou SAC", 1009, 2614, 3532),
    # Windows bootstrapped with V at the cut: an n-step actor-critic, not REINFORCE
    "reinforce_nstep_tuned": ("Tianshou A2C (the closest public n-step actor-critic)", 478, 683, 1224),
}


def public_row(name: str) -> str:
    """The key of ``PUBLIC`` for a record: its own, or the report's entry it derives from."""
    record = registry.REGISTRY.get(name)
    return name if name in PUBLIC or record is None or record.derives_from is None else record.derives_from


def rows_of(folder: Path) -> list[dict]:
    """A results folder's rows in the table's order, with each run's performance, normalized AUC and last evaluation."""
    by_row: dict[str, list[dict]] = {}
    protocol = folder_protocol(folder)
    for run in load_runs(folder):
        by_row.setdefault(run["row"], []).append(run)
    return [
        {
            "row": name,
            "label": row_label(name, runs, protocol, folder),
            "timesteps": runs[0]["timesteps"],
            "seeds": len(runs),
            "performance": [run["performance"] for run in runs],
            "auc_normalized": [run["auc_normalized"] for run in runs],
            "final": [float(load_curve(folder, name, run["seed"])[1][-1]) for run in runs],
        }
        for name, runs in by_row.items()
    ]


def cell(values: list[float]) -> str:
    return f"{np.mean(values):.0f} ± {np.std(values):.0f}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("folders", type=Path, nargs="+")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    lines = [
        "# Ours next to the report and the public numbers (Hopper)",
        "",
        "Ours: Hopper-v4, deterministic evaluation; mean ± std over seeds. Performance: the best weights re-evaluated "
        "(50 episodes); AUC normalized: the average return over the evaluation curve; final: the last evaluation "
        "of the curve. Public: Tianshou's MuJoCo benchmark (Hopper-v3, 10 seeds, sampled actions for its on-policy "
        "algorithms) and Spinning Up's benchmark, as quoted in the design notes; the public figure is the one at "
        "the same budget (normalized AUC and final return at 100k; final return at 1M).",
        "",
        "| results folder | row | steps | seeds | performance | AUC normalized | final evaluation | report: performance "
        "| public algorithm | public: AUC normalized at 100k | public: final return at this budget |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for folder in args.folders:
        for row in rows_of(folder):
            record = registry.REGISTRY.get(row["row"])
            label = row["label"]
            report = record.report if record is not None else None
            public = PUBLIC.get(public_row(row["row"]))
            at_100k = row["timesteps"] < 500_000  # an episode-mode run ends a few steps past its budget
            public_final = (public[2] if at_100k else public[3]) if public else None
            report_cell = f"{report[0]:.0f} ± {report[1]:.0f}" if report else "-"
            lines.append(
                f"| {folder.name} | {label} | {row['timesteps']} | {row['seeds']} | {cell(row['performance'])} | "
                f"{cell(row['auc_normalized'])} | {cell(row['final'])} | {report_cell} | "
                f"{public[0] if public else '-'} | {public[1] if public and at_100k else '-'} | "
                f"{public_final if public_final is not None else '-'} |"
            )
    text = "\n".join(lines) + "\n"
    args.out.write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
