"""The benchmark beyond Hopper: per task, our tuned entries, the report's GAE-REINFORCE settings (the untuned baseline)
and the PPO anchor, all under one protocol, beside the public numbers with their metric and source.

    python bench/benchmark.py    # docs/results/benchmark.md, each folder's table and figure, README.md's table

Every cell comes from a committed ``reproduce`` folder, ``docs/results/benchmark_1m/ENV`` (its ``README.md`` gives the
commands): the runs its table counts (``sb3_hopper.experiments.judge.scan``). A row without runs says so. The v5
check rows come from ``docs/results/benchmark_1m/ENV-v5``.
"""

import argparse
import csv
import sys
from pathlib import Path
from typing import Any

import numpy as np
from compare_public import PUBLIC as HOPPER_PUBLIC
from report_table import write_between

from sb3_hopper import registry
from sb3_hopper.experiments.report import KEPT, load_curve, load_runs, row_label, write_plot, write_table

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "docs" / "results"
FOLDERS = RESULTS / "benchmark_1m"
SCREENS = RESULTS / "screen_1m"
TASKS = ("Walker2d", "HalfCheetah", "Ant")
# The rows of a task's table, in order: our tuned entries, the untuned baseline, the anchor
ROWS = ("gae_reinforce_tuned", "reinforce_tuned", "gae_reinforce", "ppo_zoo")
ON_POLICY_OURS = ("gae_reinforce_tuned", "reinforce_tuned")
# Public numbers at 1M steps (the project's design notes, section 3b, collected 2026-12): per task, (source, metric,
# value). The metrics differ, so each is named; none is our protocol.
TIANSHOU = "Tianshou README: best seed-mean over its evaluation points, 10 seeds, v3 (flatters against a final score)"
ZOO = "rl-zoo3 benchmark.md: one run, final model, v3"
CLEANRL = "CleanRL: mean return of the last 100 training episodes, 3 seeds, v4"
PUBLIC: dict[str, list[tuple[str, str, float]]] = {
    "Walker2d": [("Tianshou REINFORCE", TIANSHOU, 391), ("Tianshou A2C", TIANSHOU, 1092), ("Tianshou PPO", TIANSHOU, 3589),
                 ("rl-zoo3 A2C", ZOO, 582), ("rl-zoo3 PPO", ZOO, 3479), ("CleanRL PPO", CLEANRL, 2288)],
    "HalfCheetah": [("Tianshou REINFORCE", TIANSHOU, 512), ("Tianshou A2C", TIANSHOU, 1830),
                    ("Tianshou PPO", TIANSHOU, 5784), ("rl-zoo3 A2C", ZOO, 3041), ("rl-zoo3 PPO", ZOO, 5819),
                    ("CleanRL PPO", CLEANRL, 1443)],
    "Ant": [("Tianshou REINFORCE", TIANSHOU, 179), ("Tianshou A2C", TIANSHOU, 3485), ("Tianshou PPO", TIANSHOU, 3258),
            ("rl-zoo3 A2C", ZOO, -44), ("rl-zoo3 PPO", ZOO, 1327)],
}  # fmt: skip
# The targets for the final score (mean of the last 3 evaluations): (name, value, what it is)
TARGETS: dict[str, list[tuple[str, float, str]]] = {
    "Walker2d": [("must", 1092, "Tianshou A2C"), ("goal", 3589, "Tianshou PPO"),
                 ("REINFORCE", 1173, "3 x Tianshou REINFORCE")],
    "HalfCheetah": [("must", 3041, "rl-zoo3 A2C, one run"), ("goal", 5784, "Tianshou PPO"),
                    ("REINFORCE", 1536, "3 x Tianshou REINFORCE")],
    "Ant": [("must", 3485, "Tianshou A2C"), ("goal", 3485, "Tianshou A2C, which tops its PPO there"),
            ("REINFORCE", 537, "3 x Tianshou REINFORCE")],
}  # fmt: skip
# What a target is checked against: the best tuned on-policy entry's final, or the REINFORCE entry's
TARGET_ROWS = {"must": ON_POLICY_OURS, "goal": ON_POLICY_OURS, "REINFORCE": ("reinforce_tuned",)}
# SAC beyond Hopper (issue 30): the tuned SAC entry at 100k steps a task, in docs/results/benchmark_sac_100k/ENV, under
# Tianshou's evaluation schedule (10 test episodes every 5000 steps), beside the public SAC numbers at 100k
SAC_FOLDERS = RESULTS / "benchmark_sac_100k"
# The diagnostics runs (benchmark_1m/diagnostics/ENV): how often they measure an update, where the page's ranges start
# (past the first rollouts' transient) and how many last evaluations show the curve's swings
DIAGNOSTICS_FREQ = 50_000
DIAGNOSTICS_FROM = 100_000
LAST_EVALUATIONS = 20
SAC_ROWS = ("sac_tuned_sbx", "sac_tuned")
TIANSHOU_100K = (
    "Tianshou SAC: the seed-mean at its last evaluation point <= 100k steps, from its per-seed curves, 10 seeds, v3"
)
CROSSQ = "CrossQ paper: CrossQ (not SAC), IQM of 10 seeds at 100k steps, read from its figure (± 5%)"
SAC_PUBLIC: dict[str, list[tuple[str, str, float]]] = {
    "Hopper": [("Tianshou SAC", TIANSHOU_100K, HOPPER_PUBLIC["sac_auto"][2]), ("CrossQ", CROSSQ, 2450)],
    "Walker2d": [("Tianshou SAC", TIANSHOU_100K, 1305), ("CrossQ", CROSSQ, 3260)],
    "HalfCheetah": [("Tianshou SAC", TIANSHOU_100K, 6515), ("CrossQ", CROSSQ, 7310)],
    "Ant": [("Tianshou SAC", TIANSHOU_100K, 1020), ("CrossQ", CROSSQ, 2390)],
}
# The AUC target, set on Hopper only: the normalized AUC of the same Tianshou SAC runs as its final above
SAC_AUC_TARGETS = {"Hopper": (f"{HOPPER_PUBLIC['sac_auto'][0]}'s", HOPPER_PUBLIC["sac_auto"][1])}
# Where the untrained policy already scores near a target (its evaluation at step 0)
UNTRAINED = {
    "Ant": (
        "An Ant that stands still collects the healthy reward, 1 a step for 1000 steps, so a deterministic untrained "
        "policy scores about 1000 here: the REINFORCE target (537) is below it and says nothing about learning on "
        "Ant; read Ant's rows by how far they rise above it. Tianshou's on-policy numbers are of sampled actions, "
        "on v3, whose reward also subtracts contact costs (v4's default leaves them out)."
    ),
}
# Every row is run to 5 seeds (0-4); why one has fewer
SEEDS = 5
FEWER_SEEDS = (
    "Their other seeds are not run yet: the benchmark's runs are made over several sessions of 2 cores, a folder "
    "committed as its runs complete (the plan and its cost: `docs/results/benchmark_1m/README.md`)."
)
# The PPO anchor's plan (issue 27): 3 seeds a task, 5 where compute allows
ANCHOR_FEWER = (
    "The PPO anchor's plan is 3 seeds a task, 5 where compute allows: its runs take {low:.0f}-{high:.0f} min each "
    "on one core here (this task's), and the cores went to this package's rows first."
)
BEGIN, END = "<!-- beyond-hopper: bench/benchmark.py -->", "<!-- /beyond-hopper -->"
PAGE = "docs/results/benchmark.md"


def spread(values: list[float]) -> str:
    return f"{np.mean(values):.0f} ± {np.std(values):.0f}"


def runs_of(folder: Path) -> dict[str, list[dict[str, Any]]]:
    """The counted runs of ``folder`` by row (none when it has no runs yet); a row run with overrides is refused."""
    runs = load_runs(folder) if (folder / "runs").is_dir() else []
    by_row: dict[str, list[dict[str, Any]]] = {}
    for run in runs:
        by_row.setdefault(run["row"], []).append(run)
    for row, row_runs in by_row.items():
        label = row_label(row, row_runs, out=folder)
        if label != registry.REGISTRY[row].label:
            raise SystemExit(f"{folder}: the runs of {row} are not its entry as it is ({label}): give runs without overrides")
    return by_row


def final(runs: list[dict[str, Any]]) -> float:
    return float(np.mean([run["final"] for run in runs]))


def row_line(label: str, runs: list[dict[str, Any]]) -> str:
    if not runs:
        return f"| {label} | not run yet | | | | | |"
    hours = sum(run["train_seconds"] for run in runs) / 3600  # evaluations included (result.json's train_seconds)
    return (
        f"| {label} | {spread([run['performance'] for run in runs])} | {spread([run['final'] for run in runs])} | "
        f"{sum(run['kept'] for run in runs)}/{len(runs)} | {spread([run['auc_normalized'] for run in runs])} | "
        f"{' '.join(str(run['seed']) for run in sorted(runs, key=lambda run: run['seed']))} | {hours:.1f} |"
    )


def step0_scores(folder: Path, by_row: dict[str, list[dict[str, Any]]]) -> list[float]:
    """Each run's evaluation at step 0: what the untrained policy scores."""
    return [float(load_curve(folder, row, run["seed"])[1][0]) for row, runs in by_row.items() for run in runs]


def untrained_line(task: str, folder: Path, by_row: dict[str, list[dict[str, Any]]]) -> str:
    """What the policy scores before any update (the evaluation at step 0, mean over every run of the folder): the
    floor a learning curve starts from, which a return target should be read against."""
    starts = step0_scores(folder, by_row)
    if not starts:
        return f"The untrained policy's score on {task}-v4: not run yet."
    line = (
        f"The untrained policy's score (the evaluation at step 0, over the {len(starts)} runs above): "
        f"{np.mean(starts):.1f} (from {min(starts):.1f} to {max(starts):.1f})."
    )
    if task in UNTRAINED:
        line += f" {UNTRAINED[task]}"
    return line


def against(score: float, target: float) -> str:
    """A score against a target: met, by how much above it, or missed, by how much."""
    return f"met (+{score - target:.0f})" if score >= target else f"missed by {target - score:.0f}"


def best_ours(by_row: dict[str, list[dict[str, Any]]], rows: tuple[str, ...]) -> tuple[str, float] | None:
    """The row of ``rows`` with the highest mean final, and that final (None: none of them has runs)."""
    scored = [(row, final(by_row[row])) for row in rows if by_row.get(row)]
    return max(scored, key=lambda item: item[1]) if scored else None


def task_section(task: str) -> tuple[list[str], dict[str, list[dict[str, Any]]]]:
    folder = FOLDERS / f"{task}-v4"
    by_row = runs_of(folder)
    if by_row:
        write_table(folder)
        write_plot(folder)
    lines = [
        f"## {task}-v4",
        "",
        "| row | best weights (50 episodes) | final (last 3 evaluations) | kept | normalized AUC | seeds | worker-hours |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in ROWS:
        lines.append(row_line(f"{registry.REGISTRY[row].label} (`{row}`)", by_row.get(row, [])))
    short = [f"`{row}` ({len(by_row.get(row, []))})" for row in ROWS if len(by_row.get(row, [])) < SEEDS]
    if short:
        lines += ["", f"Rows below {SEEDS} seeds: {', '.join(short)}. {FEWER_SEEDS}"]
        anchor = [run["train_seconds"] / 60 for run in by_row.get("ppo_zoo", [])]
        if anchor and len(anchor) < SEEDS:
            lines[-1] += " " + ANCHOR_FEWER.format(low=min(anchor), high=max(anchor))
    lines += ["", f"Public numbers at 1M steps ({task}; none of them is this protocol):", ""]
    lines += ["| source | return | metric |", "|---|---|---|"]
    lines += [f"| {source} | {value:.0f} | {metric} |" for source, metric, value in PUBLIC[task]]
    lines += ["", untrained_line(task, folder, by_row)]
    lines += ["", "Targets (the final of our entries against the issue's targets):", ""]
    anchor = f"{final(by_row['ppo_zoo']):.0f}" if by_row.get("ppo_zoo") else "not run yet"
    for name, value, what in TARGETS[task]:
        best = best_ours(by_row, TARGET_ROWS[name])
        if best is None:
            verdict = "not run yet"
        else:
            row, score = best
            verdict = f"`{row}` {score:.0f}: {against(score, value)}"
        lines.append(f"- {name}: final >= {value:.0f} ({what}): {verdict}; the PPO anchor's final: {anchor}.")
    if by_row:
        figure = (folder / "learning_curves.png").relative_to(RESULTS)
        lines += ["", f"![{task}-v4 learning curves]({figure.as_posix()})"]
    lines += diagnostics_lines(task)
    for algo in ON_POLICY_OURS:
        screen = SCREENS / f"{task}-v4" / algo / "ablation.md"
        if screen.is_file():  # the screen's table as bench/ablation.py wrote it, its variants' folders beside it
            where = screen.relative_to(RESULTS).as_posix()
            lines += ["", f"Screen of `{algo}` on {task}-v4 (`{where}`, its command in `screen_1m/README.md`):", ""]
            lines += [line for line in screen.read_text().splitlines() if line.startswith("|")]
    return [*lines, ""], by_row


def diagnostics_lines(task: str) -> list[str]:
    """
    What ``--diagnostics-freq`` measured on the tuned GAE entry of ``task``, seed 0 (``benchmark_1m/diagnostics/ENV``,
    a run of its own, under the benchmark's protocol): the policy's std, its action means against the bounds, the KL of
    an update, the critic's explained variance and the learning rate, beside the evaluation curve's swings. The facts
    a missed target is read against (none: no such run).
    """
    folder = FOLDERS / "diagnostics" / f"{task}-v4"
    row = "gae_reinforce_tuned"
    runs = runs_of(folder).get(row, [])
    if not runs:
        return []
    run = runs[0]
    path = folder / "runs" / row / f"seed{run['seed']}" / "diagnostics.csv"
    if not path.is_file():
        raise SystemExit(f"{path} is missing: the diagnostics folder's run was made without --diagnostics-freq")
    with open(path, newline="") as file:
        measured = [{key: float(value) for key, value in line.items() if value != ""} for line in csv.DictReader(file)]
    later = [line for line in measured if line["timesteps"] >= DIAGNOSTICS_FROM]
    if not later:
        raise SystemExit(f"{path} has no measurement from {DIAGNOSTICS_FROM} steps on: give the run a longer budget")
    steps, returns = load_curve(folder, row, run["seed"])
    last = returns[-LAST_EVALUATIONS:]
    peak = int(np.argmax(returns))
    where = folder.relative_to(RESULTS).as_posix()
    figure = f"{where}/diagnostics_{row}.png"

    def span(key: str, lines: list[dict[str, float]], digits: int = 2) -> str:
        values = [line[key] for line in lines if key in line]
        return f"{min(values):.{digits}g}-{max(values):.{digits}g}"

    return [
        "",
        f"Diagnostics of `{row}` on {task}-v4 (`{where}`: seed {run['seed']}, a run of its own under this protocol with "
        f"`--diagnostics-freq {DIAGNOSTICS_FREQ}`; best weights {run['performance']:.0f}, final {run['final']:.0f}). "
        f"From {DIAGNOSTICS_FROM // 1000}k steps on: the policy's std (mean over states) {span('std_mean', later)}; "
        f"the fraction of action means outside the bounds at most {max(line['out_of_bounds'] for line in later):.2g}; "
        f"the KL of an update: median {np.median([line['kl'] for line in later]):.2g}, at most "
        f"{max(line['kl'] for line in later):.2g}; the critic's explained variance {span('explained_variance', later)}; "
        f"the learning rate {measured[0]['learning_rate']:.2g} at the start, decayed linearly. The evaluation curve peaks at "
        f"{returns[peak]:.0f} ({int(steps[peak]) // 1000}k steps), and over its last {LAST_EVALUATIONS} evaluations "
        f"ranges over {min(last):.0f}-{max(last):.0f}.",
        "",
        f"![{task}-v4 diagnostics of {row}]({figure})",
    ]


def hopper_section() -> list[str]:
    """Hopper-v4's tuned rows (``docs/results/tuned_1m``: this protocol, its evaluations one env at a time) and the
    v5 check rows."""
    by_row = runs_of(RESULTS / "tuned_1m")
    lines = [
        "## Hopper-v4 and the v5 check",
        "",
        "The tuned entries on Hopper-v4 from `docs/results/tuned_1m` (the same protocol, its evaluation episodes run "
        "one env at a time; [tuning.md](tuning.md)), and the v5 check rows of each task: the same entry on the v5 id "
        "(`docs/results/benchmark_1m/ENV-v5`), 3 seeds each: a check of whether v5 falls in v4's range, not a "
        "benchmark row of its own.",
        "",
        "| row | best weights (50 episodes) | final (last 3 evaluations) | kept | normalized AUC | seeds | worker-hours |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in ON_POLICY_OURS:
        lines.append(row_line(f"{registry.REGISTRY[row].label} (`{row}`), Hopper-v4", by_row.get(row, [])))
    verdicts = []
    for task in ("Hopper", *TASKS):
        v4 = by_row if task == "Hopper" else runs_of(FOLDERS / f"{task}-v4")
        for row, runs in runs_of(FOLDERS / f"{task}-v5").items():
            lines.append(row_line(f"v5 check: {registry.REGISTRY[row].label} (`{row}`), {task}-v5", runs))
            if v4.get(row):
                verdicts.append(v5_verdict(task, row, runs, v4[row]))
    rule = (
        "Whether each v5 check falls in its v4 row's range (the v5 mean final inside the v4 row's mean final ± one "
        "standard deviation over its seeds):"
    )
    anchor = hopper_anchor_lines()
    return [*lines, "", rule, "", *verdicts, *anchor, ""] if verdicts else [*lines, *anchor, ""]


def hopper_anchor_lines() -> list[str]:
    """Hopper-v4 in its benchmark folder (``benchmark_1m/Hopper-v4``: 10 evaluation envs at once, MuJoCo 4.2.0), the
    tuned rows beside the PPO anchor, and issue 48's must on Hopper: the best tuned final against 0.9 x the anchor's."""
    by_row = runs_of(FOLDERS / "Hopper-v4")
    if not by_row:
        return []
    lines = [
        "",
        "The same rows in `docs/results/benchmark_1m/Hopper-v4`, beside the PPO anchor (the task folders' protocol, "
        "MuJoCo 4.2.0 where `tuned_1m`'s runs had 4.0.1 and 4.1.0):",
        "",
        "| row | best weights (50 episodes) | final (last 3 evaluations) | kept | normalized AUC | seeds | worker-hours |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in (*ON_POLICY_OURS, "ppo_zoo"):
        lines.append(row_line(f"{registry.REGISTRY[row].label} (`{row}`), Hopper-v4", by_row.get(row, [])))
    anchor, ours = by_row.get("ppo_zoo", []), [(row, by_row[row]) for row in ON_POLICY_OURS if by_row.get(row)]
    if anchor and ours:
        row, runs = max(ours, key=lambda item: final(item[1]))
        target = 0.9 * final(anchor)
        kept = sum(run["kept"] for run in runs)
        lines += ["", f"The best tuned final on Hopper-v4, `{row}`'s {final(runs):.0f}, against 0.9 x the PPO anchor's "
                      f"final ({target:.0f}): {'met' if final(runs) >= target else 'missed'} by "
                      f"{abs(final(runs) - target):.0f}; it keeps {kept} of {len(runs)} seeds (the must asks 4)."]  # fmt: skip
    return lines


def v5_verdict(task: str, row: str, v5: list[dict[str, Any]], v4: list[dict[str, Any]]) -> str:
    """One line: the v5 check's mean final against the v4 row's mean final ± std, and on which side it falls."""
    v4_finals = [run["final"] for run in v4]
    low, high = np.mean(v4_finals) - np.std(v4_finals), np.mean(v4_finals) + np.std(v4_finals)
    ours = final(v5)
    where = "inside it" if low <= ours <= high else (f"below it by {low - ours:.0f}" if ours < low else
                                                     f"above it by {ours - high:.0f}")  # fmt: skip
    return (
        f"- {task}-v5, `{row}`: final {spread([run['final'] for run in v5])} ({len(v5)} seeds) against v4's "
        f"{spread(v4_finals)} ({len(v4)} seeds, {low:.0f}-{high:.0f}): {ours - np.mean(v4_finals):+.0f}, {where}."
    )


def sac_margin(task: str, folder: Path, by_row: dict[str, list[dict[str, Any]]]) -> str:
    """One task's line of margins: our best SAC row's mean final against each public SAC number at 100k, and, where
    the untrained policy already scores near them (``UNTRAINED``), what it scores in these runs."""
    best = best_ours(by_row, SAC_ROWS)
    if best is None:
        return f"- {task}-v4: not run yet."
    row, score = best
    verdicts = [f"{source} {value:.0f}: {against(score, value)}" for source, _, value in SAC_PUBLIC[task]]
    if task in SAC_AUC_TARGETS:
        auc = float(np.mean([run["auc_normalized"] for run in by_row[row]]))
        source, value = SAC_AUC_TARGETS[task]
        verdicts.append(f"normalized AUC {auc:.0f} against {source} {value:.0f}: {against(auc, value)}")
    line = f"- {task}-v4, `{row}` final {score:.0f} ({len(by_row[row])} seeds): {'; '.join(verdicts)}."
    if task in UNTRAINED:
        start = np.mean(step0_scores(folder, {row: by_row[row]}))
        line += f" The untrained policy scores {start:.0f} in these runs (their evaluation at step 0)."
    return line


def sac_section() -> tuple[list[str], dict[str, dict[str, list[dict[str, Any]]]]]:
    """The tuned SAC entry at 100k steps on each task (``docs/results/benchmark_sac_100k/ENV-v4``), beside the public
    SAC numbers at that budget; and each task's runs by row."""
    lines = [
        "## SAC at 100k steps",
        "",
        "The tuned SAC entry (`sac_tuned`, Hopper's settings on every task) at 100k steps, 10 deterministic evaluation "
        "episodes every 5000 steps and at the start (Tianshou's schedule: its SAC is evaluated every 5000 steps over "
        "10 episodes), best weights over 50 (`docs/results/benchmark_sac_100k/ENV-v4`, its commands in that folder's "
        "README.md; a row names its engine). Hopper's row is the adopted entry's runs under the report's dense "
        "protocol, that of its screen (`docs/results/tuned_sac_100k`: 20 episodes every 1000 steps), so its final is "
        "the mean over its last 3000 steps, not 15,000. One difference of budget: Tianshou's script collects its "
        "10,000 random steps before its trainer, whose step count starts after them (its 100k is 110k env steps); "
        "ours are counted in the 100k.",
        "",
        "| task | row | best weights (50 episodes) | final (last 3 evaluations) | kept | normalized AUC | seeds | "
        "worker-hours | public SAC at 100k |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    margins, found = [], {}
    for task in ("Hopper", *TASKS):
        # Hopper's row: the adopted entry's 5 seeds under the report's dense protocol (its screen's)
        folder = RESULTS / "tuned_sac_100k" if task == "Hopper" else SAC_FOLDERS / f"{task}-v4"
        by_row = found[task] = runs_of(folder)
        if by_row:
            write_table(folder)
            write_plot(folder)
        public = "; ".join(f"{source} {value:.0f}" for source, _, value in SAC_PUBLIC[task])
        rows = [row for row in SAC_ROWS if by_row.get(row)] or [SAC_ROWS[0]]
        for row in rows:
            cells = row_line(f"{registry.REGISTRY[row].label} (`{row}`)", by_row.get(row, []))
            lines.append(f"| {task}-v4 {cells} {public} |")
        margins.append(sac_margin(task, folder, by_row))
    lines += ["", "Our mean final against the public numbers at 100k (a task's SAC row with the highest mean final):", ""]
    lines += margins
    sources = sorted({(source, metric) for entries in SAC_PUBLIC.values() for source, metric, _ in entries})
    lines += ["", "The public numbers' metrics (none of them is this protocol):", ""]
    lines += [f"- {metric}." for _, metric in sources]
    return [*lines, ""], found


def ours_cell(by_row: dict[str, list[dict[str, Any]]], rows: tuple[str, ...]) -> str:
    best = best_ours(by_row, rows)
    return "not run yet" if best is None else f"{best[1]:.0f} (`{best[0]}`, {len(by_row[best[0]])} seeds)"


def readme_table(
    found: dict[str, dict[str, list[dict[str, Any]]]], sac_found: dict[str, dict[str, list[dict[str, Any]]]]
) -> str:
    """The README's two tables: per task, our best on-policy final at 1M beside the best public on-policy number, and
    the tuned SAC entry's final at 100k beside Tianshou's SAC (the public SAC number of that budget and metric)."""
    lines = [
        "| task | ours: best on-policy final at 1M | best public on-policy number at 1M |",
        "|---|---|---|",
    ]
    for task in TASKS:
        source, metric, value = max(PUBLIC[task], key=lambda item: item[2])
        lines.append(f"| {task}-v4 | {ours_cell(found[task], ON_POLICY_OURS)} | {value:.0f} ({source}; "
                     f"{metric.split(':')[1].strip()}) |")  # fmt: skip
    lines += [
        "",
        "SAC at 100k steps (10 evaluation episodes every 5000 steps): our tuned entry's final beside Tianshou's SAC. "
        f"Tianshou's number is {TIANSHOU_100K.split(':')[1].strip()}; its 100k are 110k env steps.",
        "",
        "| task | ours: tuned SAC final at 100k | Tianshou SAC at 100k |",
        "|---|---|---|",
    ]
    floors = []
    for task in TASKS:
        (value,) = [value for source, _, value in SAC_PUBLIC[task] if source == "Tianshou SAC"]
        lines.append(f"| {task}-v4 | {ours_cell(sac_found[task], SAC_ROWS)} | {value:.0f} |")
        best = best_ours(sac_found[task], SAC_ROWS)
        if task in UNTRAINED and best is not None:
            start = np.mean(step0_scores(SAC_FOLDERS / f"{task}-v4", {best[0]: sac_found[task][best[0]]}))
            why = UNTRAINED[task].split(":")[0]  # its first clause: why the untrained policy scores that
            floors.append(f"{task}-v4's untrained policy scores {start:.0f} in these runs (their step-0 evaluation). {why}.")
    if floors:
        lines += ["", *floors]
    lines.append(f"\nEvery row, the PPO anchor run here and the public numbers: [{PAGE}]({PAGE}).")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--readme", type=Path, default=ROOT / "README.md")
    args = parser.parse_args(argv)
    lines = [
        "# Beyond Hopper: a benchmark on Walker2d, HalfCheetah and Ant",
        "",
        "Made by `python bench/benchmark.py` from the folders of `docs/results/benchmark_1m/` (their `README.md` "
        "gives the commands that made them). Protocol: 1M steps a run, 10 deterministic evaluation episodes every "
        "10,000 steps and at the start, best weights scored over 50 episodes; final = the mean of the last 3 "
        f"evaluations, the score of the model a run ends with; kept = the seeds whose final is at least {KEPT} x "
        "their best weights' score; normalized AUC = the average return over the evaluation curve. Mean ± std "
        "over seeds; worker-hours = the runs' training time, evaluations included, summed (one core a run).",
        "",
    ]
    found = {}
    for task in TASKS:
        section, found[task] = task_section(task)
        lines += section
    lines += hopper_section()
    sac_lines, sac_found = sac_section()
    lines += sac_lines
    page = "\n".join(lines)
    (ROOT / PAGE).write_text(page)
    write_between(args.readme, BEGIN, END, readme_table(found, sac_found))
    print(page)
    return 0


if __name__ == "__main__":
    sys.exit(main())
