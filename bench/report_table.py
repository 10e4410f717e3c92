"""The report's results table beside ours: per report row, the report's numbers, ours with the report's settings at the
matched budget, ours tuned, and the best public number at that budget, each cell from a committed results folder.

    python bench/report_table.py    # writes docs/results/report_table.md and README.md's headline table

docs/results/report_table.md has every number (AUCs, finals beside best weights, the SAC rows at 500k); README.md's
headline table (between its markers) has one number a cell: like beside like, the report's best weights beside ours
with the report's settings, our tuned entry's final beside the best public final at the same budget.

A cell names its seeds; a row or budget without committed runs says so (nothing from a 5k-step run is used).
"""

import argparse
import collections
import re
import sys
from pathlib import Path

import numpy as np

from sb3_hopper import registry
from sb3_hopper.callbacks import report_auc
from sb3_hopper.experiments.report import folder_protocol, load_runs, row_label

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "docs" / "results"
# (report row, folder of its report-settings runs at the matched budget, that budget, folder and row of the tuned runs)
ROWS = (
    ("gae_reinforce", "report_1m", "1M", "tuned_1m", "gae_reinforce_tuned"),
    ("reinforce", "report_1m", "1M", "tuned_1m", "reinforce_tuned"),
    ("one_step_ac_online", "report_1m", "1M", "tuned_1m", "one_step_ac_online_tuned"),
    ("one_step_ac", "report_1m", "1M", "tuned_1m", "one_step_ac_tuned"),
    ("sac_auto", "report_sac_100k", "100k", "tuned_sac_100k", "sac_tuned_sbx"),
    ("sac_fixed", "report_sac_100k", "100k", "tuned_sac_100k", "sac_tuned_sbx"),
)
# The report's SAC at a longer budget (issue 30: does the budget explain the gap?), on the SBX engine, 2 seeds a row
LONG_SAC = ("report_sac_500k", "500k")
# The dense 100k runs of the report's settings: the AUC over the report's budget
AUC_FOLDERS = ("reproduce_onpolicy_100k", "report_sac_100k")
# What a SAC run's engine is called in a cell (result.json's spec.options.engine)
ENGINES = {"sb3": "SB3", "sbx": "SBX"}
# Public numbers on Hopper (DESIGN.md section 3): final return at 100k / at 1M, and the source
# (the headline table names the source by its first words, before the first comma)
PUBLIC = {
    "gae_reinforce": ("Spinning Up VPG (GAE), 3 seeds", None, 391),
    "reinforce": ("Tianshou REINFORCE, Hopper-v3, 10 seeds", 199, 390),
    "one_step_ac_online": ("Tianshou A2C (the closest actor-critic), Hopper-v3", 683, 1224),
    "one_step_ac": ("Tianshou A2C (the closest actor-critic), Hopper-v3", 683, 1224),
    "sac_auto": ("Tianshou SAC, Hopper-v3, 10 seeds", 2614, 3532),
    "sac_fixed": ("Tianshou SAC, Hopper-v3, 10 seeds", 2614, 3532),
}
# The on-policy rows' 1M protocol (an evaluation every 10,000 steps) for the SAC rows, on a Ray cluster
CLUSTER = (
    "`sb3-hopper reproduce --rows sac_auto sac_fixed --timesteps 1000000 --eval-freq 10000 "
    "--out docs/results/report_sac_1m --backend ray --address auto`"
)
# The libraries whose versions move a run's numbers (each run's result.json records them)
LIBRARIES = ("mujoco", "gymnasium", "stable-baselines3", "torch")
BEGIN, END = "<!-- report-table: bench/report_table.py -->", "<!-- /report-table -->"


def runs_of(folder: str, row: str) -> list[dict]:
    """The runs of ``row`` in ``folder``: the entry as it is (a run made with overrides is not the row the cell names)."""
    path = RESULTS / folder
    runs = [run for run in load_runs(path) if run["row"] == row] if (path / "runs").is_dir() else []
    label = row_label(row, runs, folder_protocol(path), path)
    if runs and label != registry.REGISTRY[row].label:
        raise SystemExit(
            f"{folder}: the runs of {row} are not its entry as it is ({label}): give runs of the entry as it reads now, "
            "without overrides"
        )
    return runs


def cell(values: list[float], digits: int = 0) -> str:
    return f"{np.mean(values):.{digits}f} ± {np.std(values):.{digits}f} ({len(values)} seed{'' if len(values) == 1 else 's'})"


def performance(folder: str | None, row: str | None) -> str:
    """Best weights' performance, and the final policy's score (the mean of the last 3 evaluations) beside it."""
    runs = runs_of(folder, row) if folder and row else []
    if not runs:
        return "not run yet"
    final = f"{np.mean([run['final'] for run in runs]):.0f} ± {np.std([run['final'] for run in runs]):.0f}"
    return f"{cell([run['performance'] for run in runs])}, final {final}{engine(runs)}"


def engine(runs: list[dict]) -> str:
    """For SAC runs, which engine made them, as their result.json records it (a cell's runs are of one row, and an
    engine's runs have a row of their own: ``sac_auto`` is SB3's, ``sac_auto_sbx`` SBX's)."""
    if registry.REGISTRY[runs[0]["row"]].family != registry.SAC:
        return ""
    engines = {run["spec"]["options"]["engine"] for run in runs}
    assert len(engines) == 1, f"one cell mixes engines: {sorted(engines)}"
    return f", {ENGINES[engines.pop()]} engine"


def long_sac(row: str) -> str:
    """The SAC row's cell at the longer budget (its SBX runs; a row without them says so)."""
    folder, budget = LONG_SAC
    runs = runs_of(folder, registry.on_engine(row, "sbx").name)
    if not runs:
        return f"{budget}: not run yet ({CLUSTER} runs 1M on a cluster)"
    return f"{performance(folder, registry.on_engine(row, 'sbx').name)} at {budget}"


def auc(row: str) -> str:
    for folder in AUC_FOLDERS:
        runs = [run for run in runs_of(folder, row) if run["timesteps"] < 200_000]
        if runs:
            return cell([report_auc(run["auc"]) for run in runs], digits=1)
    return "not run yet"


def table() -> str:
    lines = [
        "| report's row | report: performance | report: AUC | ours, report's settings: performance, final (budget) "
        "| ours, report's settings: AUC over 100k | ours, tuned: performance, final (budget) | best public: final "
        "return at the same budget |",
        "|---|---|---|---|---|---|---|",
    ]
    for row, folder, budget, tuned_folder, tuned_row in ROWS:
        record = registry.REGISTRY[row]
        assert record.report is not None
        report_perf, report_std, report_auc, report_auc_std = record.report
        elsewhere = f"; {long_sac(row)}" if record.family == registry.SAC else ""
        ours = f"{performance(folder, row)} at {budget}{elsewhere}"
        if tuned_row is None:
            tuned = "-"
        else:
            tuned_budget = "1M" if "1m" in tuned_folder else "100k"
            tuned = f"{performance(tuned_folder, tuned_row)} at {tuned_budget}, `{tuned_row}`"
        source, at_100k, at_1m = PUBLIC[row]
        public = at_100k if budget == "100k" else at_1m
        lines.append(
            f"| {record.label} | {report_perf:.0f} ± {report_std:.0f} | {report_auc:.0f} ± {report_auc_std:.0f} | {ours} "
            f"| {auc(row)} | {tuned} | {public if public is not None else '-'} at {budget} ({source}) |"
        )
    return "\n".join(lines) + "\n"


def spread(values: list[float]) -> str:
    return f"{np.mean(values):.0f} ± {np.std(values):.0f}"


def headline() -> str:
    """README's table: one number a cell, each column one metric; the seed counts are checked to be equal."""
    lines = [
        "| report's row (budget; our tuned entry) | report: best weights | ours, report's settings: best weights "
        "| ours, tuned: final | best public: final |",
        "|---|---|---|---|---|",
    ]
    seeds, versions = set(), collections.defaultdict(set)
    unrecorded = counted = 0
    for row, folder, budget, tuned_folder, tuned_row in ROWS:
        record = registry.REGISTRY[row]
        assert record.report is not None
        ours, tuned = runs_of(folder, row), runs_of(tuned_folder, tuned_row)
        seeds |= {len(ours), len(tuned)}
        for run in ours + tuned:
            recorded = run.get("versions") or {}
            unrecorded += not recorded
            counted += 1
            for library in LIBRARIES:
                if recorded:
                    versions[library].add(recorded.get(library, "not recorded"))
        source, at_100k, at_1m = PUBLIC[row]
        public = at_100k if budget == "100k" else at_1m
        lines.append(
            f"| {record.label} ({budget}; `{tuned_row}`) | {record.report[0]:.0f} ± {record.report[1]:.0f} "
            f"| {spread([run['performance'] for run in ours]) if ours else 'not run yet'} "
            f"| {spread([run['final'] for run in tuned]) if tuned else 'not run yet'} "
            f"| {public if public is not None else '-'} ({source.split(',')[0]}) |"
        )
    assert len(seeds) == 1, f"the headline table's cells have different seed counts: {sorted(seeds)}"
    used = ", ".join(f"{library} {' or '.join(sorted(versions[library]))}" for library in LIBRARIES)
    lines += ["", f"Each of our cells: mean ± std over {seeds.pop()} seeds. The runs' libraries: {used}."]
    if unrecorded:
        lines[-1] += f" {unrecorded} of the {counted} runs predate the record of versions in their result.json."
    return "\n".join(lines) + "\n"


def write_between(readme: Path, begin: str, end: str, text: str) -> None:
    """Put ``text`` between the ``begin`` and ``end`` markers of ``readme`` (left as it is without them)."""
    content = readme.read_text()
    if begin in content and end in content:
        pattern = re.compile(re.escape(begin) + ".*?" + re.escape(end), re.DOTALL)
        readme.write_text(pattern.sub(lambda _: f"{begin}\n{text}{end}", content))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--readme", type=Path, default=ROOT / "README.md")
    args = parser.parse_args(argv)
    text = table()
    (RESULTS / "report_table.md").write_text(text)
    write_between(args.readme, BEGIN, END, headline())
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
