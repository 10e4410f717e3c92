"""The results table and the learning-curve figure of a ``reproduce`` folder, rebuilt from its runs alone."""

import csv
import json
import sys
import textwrap
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from sb3_hopper import registry
from sb3_hopper.common.config import ConfigError
from sb3_hopper.configs import RunOptions
from sb3_hopper.experiments.protocol import run_dir
from sb3_hopper.run import RunSpec, accepted_overrides, entry_changes

RESULT_COLUMNS = ("row", "seed", "env", "timesteps", "performance", "performance_std", "final_episodes",
                  "best_eval_mean", "best_eval_at", "final", "kept", "auc", "auc_normalized", "evaluations",
                  "train_seconds")  # fmt: skip

# What a user who keeps the last model gets, beside the best weights' performance: "final" is the mean return of the
# last FINAL_EVALUATIONS periodic evaluations of a run, and a run "kept" what it learned when its final is at least
# KEPT x its performance (issue 16's criterion); "best_eval_at" is the timestep of the best periodic evaluation (the
# best weights'). All three come from evaluations.npz when the run is loaded.
FINAL_EVALUATIONS = 3
KEPT = 0.8


# The report does not state its AUC's unit; its figures fit numpy.trapz of the mean return over timesteps divided by
# 1e6 (its 41 for REINFORCE with GAE: an average return of 410 over the first 100k steps, its 79 for SAC: 790)
AUC_UNIT = 1e6


# What a finished run's result.json must hold for a table to count it
REQUIRED_KEYS = ("row", "seed", "env", "timesteps", "performance", "auc", "auc_normalized", "evaluations")


def load_result(folder: Path) -> tuple[dict[str, Any] | None, str | None]:
    """A finished run's result, or None and what is wrong with the folder (unreadable, incomplete, no curve)."""
    try:
        result = json.loads((folder / "result.json").read_text())
    except (OSError, ValueError) as error:
        return None, f"result.json is unreadable ({type(error).__name__}: {error})"
    missing = [key for key in REQUIRED_KEYS if not isinstance(result, dict) or key not in result]
    if missing:
        return None, f"result.json lacks {', '.join(missing)}"
    try:
        with np.load(folder / "evaluations.npz") as data:
            timesteps = data["timesteps"]
            results = data["results"] if len(timesteps) == len(data["results"]) else None
    except (OSError, ValueError, KeyError) as error:
        return None, f"evaluations.npz is unreadable ({type(error).__name__})"
    if results is None:
        return None, "evaluations.npz is not a curve (its timesteps and results differ in length)"
    if len(results):
        means = results.reshape(len(results), -1).mean(axis=1)
        result["best_eval_at"] = int(timesteps[int(np.argmax(means))])  # the first best, as EvalCallback saves it
        result["final"] = float(np.mean(means[-FINAL_EVALUATIONS:]))
        result["kept"] = bool(result["final"] >= KEPT * result["performance"])
    return result, None


def _to_stderr(message: str) -> None:
    print(message, file=sys.stderr)


def load_runs(out: Path, warn: Callable[[str], None] = _to_stderr) -> list[dict[str, Any]]:
    """Every finished run of a results folder (a run's folder appears only once it is complete); a run folder that is
    not whole (unreadable or incomplete result.json, no curve) is named through ``warn`` and left out."""
    if not (out / "runs").is_dir():
        raise FileNotFoundError(f"{out} holds no runs (no {out / 'runs'} folder): give a results folder of reproduce")
    runs = []
    for folder in sorted(path.parent for path in (out / "runs").glob("*/seed*/result.json")):
        result, problem = load_result(folder)
        if result is None:
            warn(f"warning: {folder.relative_to(out)} is left out: {problem}")
        else:
            runs.append(result)
    order = list(registry.REGISTRY)
    return sorted(runs, key=lambda run: (order.index(run["row"]) if run["row"] in order else len(order), run["seed"]))


def load_curve(out: Path, row: str, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A run's evaluation curve: timesteps and mean return."""
    data = np.load(run_dir(out, row, seed) / "evaluations.npz")
    return data["timesteps"].astype(float), data["results"].mean(axis=1)


def iqm_ci(values: list[float], confidence: float = 0.95, seed: int = 0) -> tuple[float, float, float]:
    """Interquartile mean over seeds with a percentile bootstrap confidence interval (rliable's method, via SciPy)."""
    from scipy import stats

    x = np.asarray(values, dtype=float)
    iqm = float(stats.trim_mean(x, 0.25))
    if len(x) < 2 or np.all(x == x[0]):
        return iqm, iqm, iqm
    interval = stats.bootstrap(
        (x,), lambda sample, axis=-1: stats.trim_mean(sample, 0.25, axis=axis), confidence_level=confidence,
        method="percentile", n_resamples=2000, rng=np.random.default_rng(seed),
    ).confidence_interval  # fmt: skip
    return iqm, float(interval.low), float(interval.high)


def _batched(protocol: dict[str, Any]) -> str:
    """The protocol line's note on batched evaluation (protocols before it evaluated one env at a time)."""
    n_envs = protocol.get("eval_envs", 1)
    return f" ({n_envs} envs stepped at once)" if n_envs > 1 else ""


def row_label(name: str, runs: list[dict[str, Any]], protocol: dict[str, Any] | None = None, out: Path | None = None) -> str:
    """
    A row's label in tables and figures: its record's, and what its runs were made with that the label does not
    describe: the entry overrides (``-p``; a tuned label's rollout unit, say, no longer holds after ``n_steps=32``),
    and, with ``out``, the keys of the entry as it was when they ran, where it has been edited since (the label is
    today's entry's).

    :param name: the row
    :param runs: the row's runs (their ``result.json``)
    :param protocol: the folder's ``protocol.json``: its ``extra`` are the overrides of runs that record no ``spec``
        (those the row takes, as ``run_spec`` gives them to it)
    :param out: the results folder of the runs: each run's ``config.yml`` is compared with the entry as it reads now
        (None: not compared)
    """
    algo = registry.REGISTRY.get(name)
    label = algo.label if algo is not None else name
    extra = (protocol or {}).get("extra") or {}
    legacy = accepted_overrides(name, extra) if algo is not None else extra
    made_with: list[dict[str, Any]] = []  # the distinct overrides (dicts: the same keys in another order are the same)
    earlier: list[dict[str, Any]] = []  # the distinct keys of an edited entry, as the runs had them
    for run in runs:
        overrides = (run["spec"].get("overrides") or {}) if "spec" in run else legacy
        if overrides not in made_with:
            made_with.append(overrides)
        if out is not None and algo is not None and "seed" in run:
            then = _entry_then(name, run, overrides, out)
            if then not in earlier:
                earlier.append(then)
    if earlier not in ([], [{}]):
        changes = (
            "runs made with different earlier versions of the entry"
            if len(earlier) > 1
            else "made with an earlier version of the entry (" + ", ".join(f"{k}={v}" for k, v in earlier[0].items()) + ")"
        )
        label = f"{label}, {changes}"
    if made_with in ([], [{}]):  # no runs, or none with overrides
        return label
    if len(made_with) > 1:
        return f"{label}, runs with different overrides"
    return f"{label}, overridden: " + ", ".join(f"{key}={value}" for key, value in made_with[0].items())


def _entry_then(name: str, run: dict[str, Any], overrides: dict[str, Any], out: Path) -> dict[str, Any]:
    """The entry keys that a run of ``out`` had and the entry as it reads now has not, with the run's values."""
    spec_record = run.get("spec") or {}
    spec = RunSpec(
        algo=name,
        env_id=run.get("env", "Hopper-v4"),
        config=spec_record.get("config"),
        overrides=overrides,
        options=RunOptions(engine=(spec_record.get("options") or {}).get("engine", "sb3")),
    )
    try:
        changes = entry_changes(run_dir(out, name, run["seed"]), spec)
    except (ConfigError, OSError, ImportError):  # its config file is gone, or its engine not installed: not compared
        return {}
    return {key: old for key, (old, _) in changes.items()}


def folder_protocol(out: Path) -> dict[str, Any]:
    """A results folder's ``protocol.json`` (that of its last ``reproduce`` call); empty where there is none."""
    return json.loads((out / "protocol.json").read_text()) if (out / "protocol.json").is_file() else {}


def write_table(out: Path) -> str:
    """Write ``results.csv`` (one line a run) and ``table.md`` (the report's format); return the markdown."""
    runs = load_runs(out)
    with open(out / "results.csv", "w", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=RESULT_COLUMNS, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(runs)
    protocol = folder_protocol(out)
    by_row: dict[str, list[dict[str, Any]]] = {}
    for run in runs:
        by_row.setdefault(run["row"], []).append(run)
    lines = [
        f"# Results on {protocol.get('env_id', runs[0]['env'] if runs else '?')}",
        "",
        f"Protocol: {protocol.get('timesteps', '?')} steps a run; evaluation of {protocol.get('eval_episodes', '?')} "
        f"deterministic episodes every {protocol.get('eval_freq', '?')} steps and at the start{_batched(protocol)}; "
        f"performance = the best weights of a run over {protocol.get('final_episodes', '?')} episodes.",
        "",
        "| algorithm | seeds | performance (mean ± std over seeds) | performance IQM [95% CI] "
        "| sample efficiency: AUC normalized = average return over the curve (mean ± std) "
        "| AUC in the report's unit: return x steps / 1e6 (mean ± std) "
        f"| final: mean of the last {FINAL_EVALUATIONS} evaluations (mean ± std) "
        f"| seeds with final ≥ {KEPT} x performance | report: performance "
        "| report: AUC (unit unstated; return x steps / 1e6 fits it) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, row_runs in by_row.items():
        row = registry.REGISTRY.get(name)
        performance = [run["performance"] for run in row_runs]
        normalized = [run["auc_normalized"] for run in row_runs]
        auc = [run["auc"] / AUC_UNIT for run in row_runs]
        final = [run["final"] for run in row_runs if "final" in run]
        kept = sum(run.get("kept", False) for run in row_runs)
        iqm, low, high = iqm_ci(performance)
        report = row.report if row is not None else None
        lines.append(
            f"| {row_label(name, row_runs, protocol, out)} | {len(row_runs)} | "
            f"{np.mean(performance):.0f} ± {np.std(performance):.0f} | "
            f"{iqm:.0f} [{low:.0f}, {high:.0f}] | {np.mean(normalized):.0f} ± {np.std(normalized):.0f} | "
            f"{np.mean(auc):.1f} ± {np.std(auc):.1f} | "
            f"{f'{np.mean(final):.0f} ± {np.std(final):.0f}' if final else '-'} | {kept}/{len(row_runs)} | "
            + (f"{report[0]:.0f} ± {report[1]:.0f} | {report[2]:.0f} ± {report[3]:.0f} |" if report else "- | - |")
        )
    text = "\n".join(lines) + "\n"
    (out / "table.md").write_text(text)
    return text


def write_plot(out: Path) -> Path:
    """``learning_curves.png``: mean evaluation return vs timesteps, shaded ± std over seeds, a line per row."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = load_runs(out)
    protocol = folder_protocol(out)
    figure, axes = plt.subplots(figsize=(8, 5))
    for name in dict.fromkeys(run["row"] for run in runs):
        row_runs = [run for run in runs if run["row"] == name]
        curves = [load_curve(out, name, run["seed"]) for run in row_runs]
        grid = curves[0][0]
        values = np.stack([np.interp(grid, t, y) for t, y in curves])
        mean, std = values.mean(axis=0), values.std(axis=0)
        label = row_label(name, row_runs, protocol, out)
        # A label with overrides can be long: wrapped, so the legend stays inside the figure
        (line,) = axes.plot(grid, mean, label=textwrap.fill(f"{label} ({len(curves)} seeds)", 90))
        axes.fill_between(grid, mean - std, mean + std, color=line.get_color(), alpha=0.2)
    env = runs[0]["env"] if runs else ""
    axes.set(xlabel="timesteps", ylabel="mean evaluation return", title=f"{env}: mean ± std over seeds")
    axes.grid(alpha=0.3)
    axes.legend(fontsize=8)
    figure.tight_layout()
    path = out / "learning_curves.png"
    figure.savefig(path, dpi=120)
    plt.close(figure)
    return path


# The panels of a row's diagnostics figure: (diagnostics.csv column, title, log scale); "return" is the evaluation curve
DIAGNOSTIC_PANELS = (
    ("return", "mean evaluation return", False),
    ("std_mean", "policy std (mean; range over states)", True),
    ("out_of_bounds", "action means out of bounds (fraction)", False),
    ("entropy", "entropy", False),
    ("kl", "KL of one update", True),
    ("grad_norm", "actor gradient norm (before clipping)", True),
    ("explained_variance", "critic explained variance", False),
    ("value_loss", "value loss", True),
    ("advantage_std", "advantage std (before normalisation)", True),
)


def load_diagnostics(folder: Path) -> dict[str, np.ndarray]:
    """A run's ``diagnostics.csv`` as columns (an empty cell: NaN); empty where there is none."""
    path = folder / "diagnostics.csv"
    if not path.is_file():
        return {}
    with path.open() as file:
        rows = list(csv.DictReader(file))
    return {key: np.array([float(row[key]) if row[key] else np.nan for row in rows]) for key in (rows[0] if rows else ())}


def write_diagnostics_plots(out: Path) -> list[Path]:
    """``diagnostics_ROW.png`` for each row whose runs measured their updates (``--diagnostics-freq``): a panel a
    quantity (:data:`DIAGNOSTIC_PANELS`), a line a seed, next to its evaluation curve."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = load_runs(out)
    protocol = folder_protocol(out)
    paths = []
    for name in dict.fromkeys(run["row"] for run in runs):
        row_runs = [run for run in runs if run["row"] == name]
        seeds = [run["seed"] for run in row_runs]
        measured = {seed: load_diagnostics(run_dir(out, name, seed)) for seed in seeds}
        measured = {seed: columns for seed, columns in measured.items() if columns}
        if not measured:
            continue
        figure, grid = plt.subplots(3, 3, figsize=(13, 9), sharex=True)
        for axes, (key, title, log) in zip(grid.flat, DIAGNOSTIC_PANELS, strict=True):
            for index, (seed, columns) in enumerate(measured.items()):
                color = f"C{index}"
                if key == "return":
                    x, y = load_curve(out, name, seed)
                else:
                    x, y = columns["timesteps"], columns.get(key, np.full(len(columns["timesteps"]), np.nan))
                axes.plot(x, y, color=color, lw=1, label=f"seed {seed}")
                if key == "std_mean":
                    axes.fill_between(x, columns["std_min"], columns["std_max"], color=color, alpha=0.15)
            axes.set_title(title, fontsize=9)
            if log:
                axes.set_yscale("log")
            axes.grid(alpha=0.3)
        grid[0, 0].legend(fontsize=7)
        for axes in grid[-1]:
            axes.set_xlabel("timesteps")
        label = row_label(name, row_runs, protocol, out)
        figure.suptitle(textwrap.fill(f"{label}: what each update does ({runs[0]['env']})", 160))
        figure.tight_layout()
        path = out / f"diagnostics_{name}.png"
        figure.savefig(path, dpi=100)
        plt.close(figure)
        paths.append(path)
    return paths
