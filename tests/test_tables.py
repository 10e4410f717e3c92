"""The committed tables are what their command writes.

Each results folder under docs/results/ (a ``protocol.json``) holds the ``table.md`` and ``results.csv`` that
``sb3-hopper table FOLDER`` writes from its runs: rebuilt here in memory (nothing is written into docs/results) and
compared byte for byte. A folder that a reproduction is writing (its ``.lock`` held, or a ``.seedN.tmp`` run folder
under a row) is skipped, named: its files change under the test. A table that differs is rebuilt with the command:
``sb3-hopper table FOLDER``.
"""

from pathlib import Path
from typing import Any

import pytest

from sb3_hopper.experiments.folder import WORK_FOLDER, FolderRuns
from sb3_hopper.experiments.judge import scan
from sb3_hopper.experiments.report import results_csv, table_markdown
from sb3_hopper.experiments.reproduce import ReproduceError, check_writable

ROOT = Path(__file__).parent.parent
RESULTS = ROOT / "docs" / "results"
FOLDERS = sorted(path.parent for path in RESULTS.rglob("protocol.json") if "runs" not in path.relative_to(RESULTS).parts)


def in_progress(out: Path) -> str | None:
    """Why ``out`` is being written now (a held ``.lock``, a run folder being written, a variant of a screen queued:
    its record written, no run yet), or None."""
    if not (out / "runs").is_dir():
        return f"{out} has no runs yet"
    try:
        check_writable(out)
    except ReproduceError as error:
        return str(error)
    writing = sorted(str(path.relative_to(out)) for path in out.glob("runs/*/.*") if WORK_FOLDER.fullmatch(path.name))
    return f"{out} has runs being written ({', '.join(writing)})" if writing else None


def committed(path: Path) -> str | None:
    """A committed file's text, its line ends as they are (results.csv's are CSV's, \\r\\n); None where there is none."""
    return path.read_bytes().decode() if path.is_file() else None


@pytest.mark.parametrize("out", FOLDERS, ids=[str(out.relative_to(RESULTS)) for out in FOLDERS])
def test_a_committed_table_is_what_its_command_writes(out):
    why = in_progress(out)
    if why is not None:
        pytest.skip(f"in progress: {why}")
    found = scan(out, warn=lambda _: None)
    rebuild = f"rebuild it with: sb3-hopper table {out.relative_to(ROOT)}"
    assert committed(out / "results.csv") == results_csv(found.runs), f"results.csv is not what table writes; {rebuild}"
    assert committed(out / "table.md") == table_markdown(out, found), f"table.md is not what table writes; {rebuild}"


def test_the_committed_folders_are_found():
    assert len(FOLDERS) > 50 and RESULTS / "report_1m" in FOLDERS
    assert RESULTS / "screen_1m" / "Ant-v4" / "gae_reinforce_tuned" / "fix0" in FOLDERS  # nested ones too


def _run(row: str, seed: int, versions: dict[str, str] | None) -> dict[str, Any]:
    run = {"row": row, "seed": seed, "env": "Hopper-v4", "performance": 100.0, "auc": 1e7, "auc_normalized": 100.0}
    return {**run, "versions": versions} if versions is not None else run


def _versions_lines(runs: list[dict[str, Any]], tmp_path: Path) -> list[str]:
    """The lines of a table of ``runs`` between its protocol line and its results (rows of no entry: not checked)."""
    fields = {"env_id": "Hopper-v4", "timesteps": 1000, "eval_episodes": 1, "eval_freq": 100, "final_episodes": 1}
    text = table_markdown(tmp_path, FolderRuns(record=None, runs=runs, fields=fields))
    return text.split("Protocol: ")[1].split("| algorithm |")[0].strip().splitlines()[2:]


def test_the_table_groups_the_runs_by_their_library_versions(tmp_path):
    old = {"gymnasium": "1.4.0", "mujoco": "4.0.1", "torch": "2.13.0+cpu"}
    new = {**old, "mujoco": "4.2.0"}
    # One set for all runs: one line
    assert _versions_lines([_run("a", 0, old), _run("a", 1, old)], tmp_path) == [
        "Libraries of the runs: gymnasium 1.4.0, mujoco 4.0.1, torch 2.13.0+cpu."
    ]
    # Several: what they share on the line, the rest a row a set, the runs named by row and seed ranges, "not
    # recorded" (runs of before the record) a set of its own, last
    runs = [_run("a", 0, None), *(_run("a", seed, old) for seed in (1, 2, 4)), _run("b", 0, new), _run("b", 1, old)]
    assert _versions_lines(runs, tmp_path) == [
        "Libraries of the runs that record them: gymnasium 1.4.0, torch 2.13.0+cpu; by run:",
        "",
        "| mujoco | runs (row seeds) |",
        "|---|---|",
        "| 4.0.1 | a 1-2, 4; b 1 |",
        "| 4.2.0 | b 0 |",
        "| not recorded | a 0 |",
    ]
    # A library one set lacks (another engine's) is not passed off as shared; one set and runs of before: "as above"
    lines = _versions_lines([_run("a", 0, old), _run("b", 0, {**old, "jax": "0.10.2"})], tmp_path)
    assert lines[0] == "Libraries of the runs: gymnasium 1.4.0, mujoco 4.0.1, torch 2.13.0+cpu; by run:"
    assert lines[2:] == ["| jax | runs (row seeds) |", "|---|---|", "| not recorded | a 0 |", "| 0.10.2 | b 0 |"]
    lines = _versions_lines([_run("a", 0, None), _run("a", 1, old)], tmp_path)
    assert lines[2:] == ["| versions | runs (row seeds) |", "|---|---|", "| as above | a 1 |", "| not recorded | a 0 |"]
    assert _versions_lines([_run("a", 0, None)], tmp_path) == []  # none recorded: no line
