"""Faults against `sb3-hopper reproduce`: a killed main process, a killed worker, Ctrl-C, a corrupt run, another
protocol, a second reproduction. After each, every run a table counts is whole and the table says what ran."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from sb3_hopper.cli import main
from sb3_hopper.experiments.report import load_runs

# Runs of a few seconds each, two at a time
ARGS = ["--rows", "reinforce", "one_step_ac", "--seeds", "0", "1", "--timesteps", "1500", "--eval-freq", "500",
        "--eval-episodes", "1", "--final-episodes", "1", "--workers", "2"]  # fmt: skip


def _as_from_a_shell() -> None:
    """Ctrl-C as a shell leaves it to a command it starts: the default action, not blocked. A pytest-xdist worker
    can have SIGINT ignored, which a child inherits, and Python then installs no KeyboardInterrupt handler."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


def start(out: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "sb3_hopper.cli", "reproduce", "--out", str(out), *ARGS, *extra],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
        preexec_fn=_as_from_a_shell,
    )  # fmt: skip


def children(pid: int) -> list[int]:
    path = Path(f"/proc/{pid}/task/{pid}/children")
    return [int(child) for child in path.read_text().split()] if path.exists() else []


def wait_for(condition, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.2)


def assert_whole(out: Path) -> list[dict]:
    """Every run folder holds a whole run, and the table counts exactly those."""
    runs = load_runs(out)
    for run in runs:
        folder = out / "runs" / run["row"] / f"seed{run['seed']}"
        assert {"result.json", "evaluations.npz", "config.yml"} <= {path.name for path in folder.iterdir()}
        assert run["spec"]["timesteps"] == 1500 and run["timesteps"] >= 1500
    return runs


def test_a_killed_main_process_takes_its_workers_and_a_rerun_finishes_the_rest(tmp_path):
    out = tmp_path / "results"
    process = start(out)
    wait_for(lambda: len(children(process.pid)) == 2)  # both workers training
    workers = children(process.pid)
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    wait_for(lambda: not any(Path(f"/proc/{pid}").exists() and "Z" not in Path(f"/proc/{pid}/stat").read_text().split()[2]
                             for pid in workers), timeout=10)  # fmt: skip
    rerun = start(out)  # at once: no orphan holds the folder or writes into it
    stdout, err = rerun.communicate(timeout=300)
    assert rerun.returncode == 0, err
    assert len(assert_whole(out)) == 4 and "0 failed" in stdout


def test_a_killed_worker_fails_its_run_only(tmp_path):
    out = tmp_path / "results"
    process = start(out)
    wait_for(lambda: len(children(process.pid)) == 2)
    os.kill(children(process.pid)[0], signal.SIGKILL)
    stdout, _ = process.communicate(timeout=300)
    assert process.returncode == 1  # a failed run
    assert "ended without a result (killed by signal 9)" in stdout
    runs = assert_whole(out)
    assert len(runs) == 3 and (out / "table.md").is_file()
    rerun = start(out)  # the failed run is missing: a rerun does it
    rerun.communicate(timeout=300)
    assert rerun.returncode == 0 and len(assert_whole(out)) == 4


def test_ctrl_c_starts_nothing_new_and_says_how_to_resume(tmp_path):
    out = tmp_path / "results"
    process = start(out)
    wait_for(lambda: len(children(process.pid)) == 2)
    os.killpg(process.pid, signal.SIGINT)  # as a terminal sends it, to the whole group
    stdout, err = process.communicate(timeout=60)
    assert process.returncode == 130
    assert "the same command resumes the missing ones" in stdout and "interrupted" in err and "Traceback" not in err
    assert len(list(out.glob("runs/*/seed*/result.json"))) < 4 and not children(process.pid)
    rerun = start(out)
    rerun.communicate(timeout=300)
    assert rerun.returncode == 0 and len(assert_whole(out)) == 4


def test_a_second_reproduction_of_the_same_folder_is_refused(tmp_path, capsys):
    out = tmp_path / "results"
    process = start(out)
    wait_for(lambda: len(children(process.pid)) == 2)
    assert main(["reproduce", "--out", str(out), *ARGS]) == 2
    assert "is being written by another reproduction (process" in capsys.readouterr().err
    process.communicate(timeout=300)
    assert process.returncode == 0 and len(assert_whole(out)) == 4


@pytest.fixture
def finished(tmp_path):
    out = tmp_path / "results"
    assert main(["reproduce", "--out", str(out), *ARGS]) == 0
    return out


def test_a_corrupt_run_is_redone_and_the_old_one_kept_aside(finished, capsys):
    result = finished / "runs" / "reinforce" / "seed1" / "result.json"
    result.write_text('{"row": "reinforce", "se')  # truncated
    capsys.readouterr()
    assert main(["reproduce", "--out", str(finished), *ARGS]) == 0
    assert "runs/reinforce/seed1 is not a whole run (result.json is unreadable" in capsys.readouterr().out
    assert len(assert_whole(finished)) == 4
    (aside,) = finished.glob("superseded/*/reinforce/seed1/result.json")
    assert aside.read_text() == '{"row": "reinforce", "se'


def test_another_protocol_on_the_same_folder_is_refused_then_redone_on_request(finished, capsys):
    before = json.loads((finished / "runs" / "reinforce" / "seed0" / "result.json").read_text())
    capsys.readouterr()
    changed = [*ARGS[: ARGS.index("--eval-episodes")], "--eval-episodes", "2", *ARGS[ARGS.index("--final-episodes") :]]
    assert main(["reproduce", "--out", str(finished), *changed]) == 2
    err = capsys.readouterr().err
    assert "4 runs in" in err and "eval_episodes: 1 -> 2" in err and "--redo" in err
    assert json.loads((finished / "runs" / "reinforce" / "seed0" / "result.json").read_text()) == before  # untouched
    assert "evaluation of 1 deterministic episodes" in (finished / "table.md").read_text()  # the table still says what ran
    assert main(["reproduce", "--out", str(finished), *changed, "--redo"]) == 0
    runs = load_runs(finished)
    assert len(runs) == 4 and all(run["spec"]["eval_episodes"] == 2 for run in runs)
    assert "evaluation of 2 deterministic episodes" in (finished / "table.md").read_text()
    assert len(list(finished.glob("superseded/*/*/seed*/result.json"))) == 4  # the old runs are kept


def test_a_killed_worker_is_retried_when_asked(tmp_path):
    out = tmp_path / "results"
    process = start(out, "--max-retries", "1")
    wait_for(lambda: len(children(process.pid)) == 2)
    os.kill(children(process.pid)[0], signal.SIGKILL)
    process.communicate(timeout=300)
    assert process.returncode == 0 and len(assert_whole(out)) == 4  # the killed run, tried again, finished
