"""The results table and the learning-curve figure of a ``reproduce`` folder, rebuilt from its runs alone."""

import csv
import functools
import io
import textwrap
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from sb3_hopper import registry
from sb3_hopper.callbacks.auc_eval import REPORT_AUC_SCALE, report_auc
from sb3_hopper.common.config import ConfigError
from sb3_hopper.common.files import write_atomically
from sb3_hopper.configs import RunOptions
from sb3_hopper.experiments.folder import FINAL_EVALUATIONS, KEPT, FolderRuns, to_stderr
from sb3_hopper.experiments.judge import entry_changes, read_record, scan
from sb3_hopper.experiments.protocol import counted, run_dir
from sb3_hopper.run import RunSpec, accepted_overrides

RESULT_COLUMNS = ("row", "seed", "env", "timesteps", "performance", "performance_std", "final_episodes",
                  "best_eval_mean", "best_eval_at", "final", "kept", "auc", "auc_normalized", "evaluations",
                  "train_seconds")  # fmt: skip

# The report's AUC unit (sb3_hopper.callbacks.REPORT_AUC_SCALE, where it is defined), under the name bench scripts import
AUC_UNIT = REPORT_AUC_SCALE


def load_runs(out: Path, warn: Callable[[str], None] = to_stderr) -> list[dict[str, Any]]:
    """The runs a table of ``out`` counts (:func:`sb3_hopper.experiments.judge.scan`); every run folder left out is
    named through ``warn`` with the reason."""
    return scan(out, warn).runs


def load_curve(out: Path, row: str, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A run's evaluation curve: timesteps and mean return."""
    data = np.load(run_dir(out, row, seed) / "evaluations.npz")
    return data["timesteps"].astype(float), data["results"].reshape(len(data["results"]), -1).mean(axis=1)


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
    """A results folder's record, ``protocol.json`` (:func:`~sb3_hopper.experiments.judge.read_record`); empty where
    there is none."""
    return read_record(out) or {}


def _header(found: FolderRuns, runs: list[dict[str, Any]]) -> list[str]:
    """The title and protocol line of a table: what its counted runs were made under (not what protocol.json says)."""
    fields = found.fields
    if fields is None:
        return ["# Results", "", "No run of this folder is counted: the runs below are left out.", ""]
    return [
        f"# Results on {fields['env_id']}",
        "",
        f"Protocol: {fields['timesteps']} steps a run; evaluation of {fields['eval_episodes']} "
        f"deterministic episodes every {fields['eval_freq']} steps and at the start{_batched(fields)}; "
        f"performance = the best weights of a run over {fields['final_episodes']} episodes.",
        "",
        *_libraries(runs),
    ]


def _libraries(runs: list[dict[str, Any]]) -> list[str]:
    """
    The lines of a table that name the library versions its runs were made with (each run's ``versions``). Where all
    runs record one set, one line names it. Otherwise the line names the versions that every run recording its
    versions shares, and a small table gives the others, a row a set of versions (runs that record none are a set of
    their own, "not recorded"), with the runs of each (:func:`_runs_named`): a MuJoCo or torch release can change the
    numbers a seed gives, so a row averaged over two of them says so rather than passing for one. No line where no run
    records its versions.
    """
    groups: dict[tuple[tuple[str, str], ...] | None, list[dict[str, Any]]] = {}  # a set of versions -> its runs
    for run in runs:
        recorded = run.get("versions")
        recorded = recorded if isinstance(recorded, dict) else {}  # a run of before the record: none
        versions = tuple(sorted((str(library), str(version)) for library, version in recorded.items())) or None
        groups.setdefault(versions, []).append(run)
    sets = [dict(versions) for versions in groups if versions is not None]
    if not sets:
        return []
    if len(groups) == 1:
        return [
            "Libraries of the runs: " + ", ".join(f"{library} {version}" for library, version in sets[0].items()) + ".",
            "",
        ]
    libraries = sorted({library for versions in sets for library in versions})
    shared = [library for library in libraries if all(versions.get(library) == sets[0].get(library) for versions in sets)]
    differ = [library for library in libraries if library not in shared]
    whose = "the runs that record them" if None in groups else "the runs"
    named = ", ".join(f"{library} {sets[0][library]}" for library in shared)
    lead = f"Libraries of {whose}: {named}; by run:" if shared else f"Libraries of {whose}, by run:"
    columns = differ or ["versions"]
    lines = [lead, "", f"| {' | '.join(columns)} | runs (row seeds) |", "|---" * (len(columns) + 1) + "|"]
    for versions, group in sorted(groups.items(), key=lambda item: item[0] is None):  # "not recorded" last
        if versions is None:
            cells = ["not recorded"] * len(columns)
        elif differ:  # a library a set lacks (another engine's): "not recorded" there
            cells = [dict(versions).get(library, "not recorded") for library in differ]
        else:
            cells = ["as above"]
        lines.append(f"| {' | '.join(cells)} | {_runs_named(group)} |")
    return [*lines, ""]


def _runs_named(runs: list[dict[str, Any]]) -> str:
    """Runs named compactly, a row at a time with its seeds in ranges: ``gae_reinforce 0-4; reinforce 0, 2-3``."""
    seeds: dict[str, list[int]] = {}
    for run in runs:
        seeds.setdefault(run["row"], []).append(run["seed"])
    named = []
    for row, row_seeds in seeds.items():
        ranges: list[list[int]] = []
        for seed in sorted(row_seeds):
            if ranges and seed == ranges[-1][-1] + 1:
                ranges[-1].append(seed)
            else:
                ranges.append([seed])
        named.append(f"{row} " + ", ".join(str(r[0]) if len(r) == 1 else f"{r[0]}-{r[-1]}" for r in ranges))
    return "; ".join(named)


def _left_out(found: FolderRuns) -> list[str]:
    """The section of a table that names the run folders it does not count (none: no section)."""
    if not found.left_out:
        return []
    return ["", "## Not counted", "", *(f"- `{name}`: {why}" for name, why in found.left_out)]


def results_csv(runs: list[dict[str, Any]]) -> str:
    """The text of ``results.csv``: a line a counted run, the columns of :data:`RESULT_COLUMNS` (CSV's line ends)."""
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=RESULT_COLUMNS, extrasaction="ignore")
    writer.writeheader()
    writer.writerows(runs)
    return buffer.getvalue()


def table_markdown(out: Path, found: FolderRuns) -> str:
    """The text of ``table.md`` (the report's format, and the run folders left out with the reason) of the runs
    ``found`` in ``out`` (:func:`scan`); nothing is written."""
    runs = found.runs
    protocol = found.record or {}
    by_row: dict[str, list[dict[str, Any]]] = {}
    for run in runs:
        by_row.setdefault(run["row"], []).append(run)
    # The report's numbers are of Hopper: beside the runs of another task they would compare unlike with unlike
    hopper = found.fields is not None and str(found.fields["env_id"]).startswith("Hopper-")
    lines = [
        *_header(found, runs),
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
        auc = [report_auc(run["auc"]) for run in row_runs]
        final = [run["final"] for run in row_runs if "final" in run]
        kept = sum(run.get("kept", False) for run in row_runs)
        iqm, low, high = iqm_ci(performance)
        report = row.report if row is not None and hopper else None
        lines.append(
            f"| {row_label(name, row_runs, protocol, out)} | {len(row_runs)} | "
            f"{np.mean(performance):.0f} ± {np.std(performance):.0f} | "
            f"{iqm:.0f} [{low:.0f}, {high:.0f}] | {np.mean(normalized):.0f} ± {np.std(normalized):.0f} | "
            f"{np.mean(auc):.1f} ± {np.std(auc):.1f} | "
            f"{f'{np.mean(final):.0f} ± {np.std(final):.0f}' if final else '-'} | {kept}/{len(row_runs)} | "
            + (f"{report[0]:.0f} ± {report[1]:.0f} | {report[2]:.0f} ± {report[3]:.0f} |" if report else "- | - |")
        )
    return "\n".join([*lines, *_left_out(found)]) + "\n"


def write_table(out: Path, found: FolderRuns | None = None) -> str:
    """Write ``results.csv`` (:func:`results_csv`) and ``table.md`` (:func:`table_markdown`), each whole and never
    through a link (:func:`~sb3_hopper.common.files.write_atomically`); return the markdown. ``found``: the folder's
    :func:`scan`, where the caller has it."""
    found = found or scan(out)
    rows, text = results_csv(found.runs), table_markdown(out, found)
    # Each file to a temporary name, renamed over its own: a link there is replaced, never written through
    write_atomically(out / "results.csv", lambda path: path.write_text(rows, newline=""))
    write_atomically(out / "table.md", lambda path: path.write_text(text))
    return text


def write_plot(out: Path, found: FolderRuns | None = None) -> Path:
    """``learning_curves.png``: mean evaluation return vs timesteps, shaded ± std over seeds, a line per row (the runs
    a table counts: ``found``, else the folder's :func:`scan`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    found = found or scan(out)
    runs, protocol = found.runs, found.record or {}
    figure, axes = plt.subplots(figsize=(8, 5))
    for name in dict.fromkeys(run["row"] for run in runs):
        row_runs = [run for run in runs if run["row"] == name]
        curves = [load_curve(out, name, run["seed"]) for run in row_runs]
        grid = curves[0][0]
        values = np.stack([np.interp(grid, t, y) for t, y in curves])
        mean, std = values.mean(axis=0), values.std(axis=0)
        label = row_label(name, row_runs, protocol, out)
        # A label with overrides can be long: wrapped, so the legend stays inside the figure
        (line,) = axes.plot(grid, mean, label=textwrap.fill(f"{label} ({counted(len(curves), 'seed')})", 90))
        axes.fill_between(grid, mean - std, mean + std, color=line.get_color(), alpha=0.2)
    env = runs[0]["env"] if runs else ""
    axes.set(xlabel="timesteps", ylabel="mean evaluation return", title=f"{env}: mean ± std over seeds")
    axes.grid(alpha=0.3)
    axes.legend(fontsize=8)
    figure.tight_layout()
    path = out / "learning_curves.png"
    write_atomically(path, lambda temporary: figure.savefig(temporary, dpi=120, format="png"))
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


# The panels of a SAC row's training figure (train_log.csv, the logger's train/ values every 1000 steps)
TRAIN_LOG_PANELS = (
    ("return", "mean evaluation return", False),
    ("ent_coef", "entropy coefficient alpha", True),
    ("actor_loss", "actor loss", False),
    ("critic_loss", "critic loss", True),
)


def load_diagnostics(
    folder: Path, warn: Callable[[str], None] = to_stderr, name: str = "diagnostics.csv"
) -> dict[str, np.ndarray]:
    """A run's ``diagnostics.csv`` (or ``name``: ``train_log.csv``) as columns (an empty cell: NaN); empty where there
    is none, or where it is not one (named through ``warn``)."""
    path = folder / name
    plots = "diagnostics" if name == "diagnostics.csv" else "training plots"
    if not path.is_file():
        return {}
    try:
        with path.open() as file:
            rows = list(csv.DictReader(file))
        keys = rows[0] if rows else ()
        columns = {key: np.array([float(row[key]) if row[key] else np.nan for row in rows]) for key in keys}
    except (OSError, ValueError, TypeError, csv.Error) as error:
        warn(f"warning: {path} is left out of the {plots}: not a {name} of ours ({type(error).__name__})")
        return {}
    if columns and "timesteps" not in columns:
        warn(f"warning: {path} is left out of the {plots}: it has no timesteps column")
        return {}
    return columns


def write_diagnostics_plots(out: Path, found: FolderRuns | None = None) -> list[Path]:
    """``diagnostics_ROW.png`` for each row whose runs measured their updates (``--diagnostics-freq``): a panel a
    quantity (:data:`DIAGNOSTIC_PANELS`), a line a seed, next to its evaluation curve (the runs a table counts:
    ``found``, else the folder's :func:`scan`; a ``diagnostics.csv`` that is not one is named and left out)."""
    return _write_panels(out, found, "diagnostics", DIAGNOSTIC_PANELS, (3, 3), "what each update does")


def write_train_log_plots(out: Path, found: FolderRuns | None = None) -> list[Path]:
    """``train_log_ROW.png`` for each row whose runs logged their training values (``train_log.csv``: every SAC
    run): alpha and the actor's and critic's losses (:data:`TRAIN_LOG_PANELS`), a line a seed, next to its
    evaluation curve."""
    return _write_panels(out, found, "train_log", TRAIN_LOG_PANELS, (1, 4), "alpha and the losses")


def _write_panels(
    out: Path,
    found: FolderRuns | None,
    kind: str,
    panels: tuple[tuple[str, str, bool], ...],
    shape: tuple[int, int],
    what: str,
) -> list[Path]:
    """``KIND_ROW.png`` of each row whose runs hold ``KIND.csv``: a panel of ``panels`` a quantity, a line a seed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    found = found or scan(out)
    runs, protocol = found.runs, found.record or {}
    paths = []
    for name in dict.fromkeys(run["row"] for run in runs):
        row_runs = [run for run in runs if run["row"] == name]
        seeds = [run["seed"] for run in row_runs]
        measured = {seed: load_diagnostics(run_dir(out, name, seed), name=f"{kind}.csv") for seed in seeds}
        measured = {seed: columns for seed, columns in measured.items() if columns}
        if not measured:
            continue
        figure, grid = plt.subplots(*shape, figsize=(13 * shape[1] / 3, 3 * shape[0] + 0.5), sharex=True, squeeze=False)
        for axes, (key, title, log) in zip(grid.flat, panels, strict=True):
            for index, (seed, columns) in enumerate(measured.items()):
                color = f"C{index}"
                if key == "return":
                    x, y = load_curve(out, name, seed)
                else:
                    missing = np.full(len(columns["timesteps"]), np.nan)
                    x, y = columns["timesteps"], columns.get(key, missing)
                axes.plot(x, y, color=color, lw=1, label=f"seed {seed}")
                if key == "std_mean":
                    low, high = columns.get("std_min", missing), columns.get("std_max", missing)
                    axes.fill_between(x, low, high, color=color, alpha=0.15)
            axes.set_title(title, fontsize=9)
            if log:
                axes.set_yscale("log")
            axes.grid(alpha=0.3)
        grid[0, 0].legend(fontsize=7)
        for axes in grid[-1]:
            axes.set_xlabel("timesteps")
        label = row_label(name, row_runs, protocol, out)
        figure.suptitle(textwrap.fill(f"{label}: {what} ({runs[0]['env']})", 160))
        figure.tight_layout()
        path = out / f"{kind}_{name}.png"
        write_atomically(path, functools.partial(figure.savefig, dpi=100, format="png"))
        plt.close(figure)
        paths.append(path)
    return paths
