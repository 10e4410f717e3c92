"""Faults against `sb3-hopper reproduce`: a killed main process, a killed worker, Ctrl-C, a corrupt run, another
protocol, a second reproduction. After each, every run a table counts is whole and the table says what ran.
A results folder as a ledger: a call of another protocol, a copied or moved run, an edited record, typed garbage.
Faults against `sb3-hopper train`: two runs of one name at once, SIGTERM and SIGHUP, a closed terminal, a full disk."""

import errno
import io
import json
import os
import pty
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.vec_env import DummyVecEnv

from sb3_hopper import OneStepActorCritic, Reinforce, cli
from sb3_hopper.callbacks import AUCEvalCallback
from sb3_hopper.cli import main
from sb3_hopper.experiments.report import load_runs
from sb3_hopper.run import save_model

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
    assert "is a results folder of another protocol" in err and "eval_episodes 1 (this call: 2)" in err and "--redo" in err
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


# A results folder is a ledger: a table never mixes protocols or envs, never counts a copy, never trusts a name over a
# run's own record, never overwrites a user's files; a run's garbage is named in the table, never a traceback.

# Runs of a few seconds: two evaluations and the one at the start
SMALL = ["--rows", "reinforce", "--timesteps", "600", "--eval-freq", "300", "--eval-episodes", "1",
         "--final-episodes", "1", "--eval-envs", "1", "--workers", "1"]  # fmt: skip


def exit_code(argv):
    try:
        return main(argv)
    except SystemExit as error:  # argparse's own refusals
        return error.code


@pytest.fixture(scope="module")
def made(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("made") / "results"
    assert main(["reproduce", *SMALL, "--seeds", "0", "1", "--out", str(out)]) == 0
    return out


@pytest.fixture
def results(made, tmp_path) -> Path:
    """A copy of a finished folder of two REINFORCE runs (seeds 0 and 1) of 600 steps, for a test to spoil."""
    out = tmp_path / "results"
    shutil.copytree(made, out)
    return out


def table(out: Path, capsys) -> tuple[int, str, str]:
    code = exit_code(["table", str(out)])
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    return code, (out / "table.md").read_text() if (out / "table.md").is_file() else "", captured.err


def row_line(text: str) -> str:
    (line,) = [line for line in text.splitlines() if line.startswith("| REINFORCE without GAE")]
    return line


def test_a_call_of_another_budget_or_env_is_refused_before_training(results, capsys):
    before = sorted(path.name for path in (results / "runs" / "reinforce").iterdir())
    capsys.readouterr()
    later = [*SMALL[: SMALL.index("--timesteps")], "--timesteps", "1800", *SMALL[SMALL.index("--eval-freq") :]]
    assert exit_code(["reproduce", *later, "--seeds", "2", "--out", str(results)]) == 2
    err = capsys.readouterr().err
    assert "is a results folder of another protocol than this call's: timesteps 600 (this call: 1800)" in err
    assert exit_code(["reproduce", *SMALL, "--seeds", "2", "--env", "HalfCheetah-v4", "--out", str(results)]) == 2
    assert "env_id 'Hopper-v4' (this call: 'HalfCheetah-v4')" in capsys.readouterr().err
    assert exit_code(["reproduce", *later, "--seeds", "2", "--dry-run", "--out", str(results)]) == 2  # as it would be
    assert "timesteps 600 (this call: 1800)" in capsys.readouterr().err
    assert sorted(path.name for path in (results / "runs" / "reinforce").iterdir()) == before  # nothing trained
    # --redo makes it a folder of the new protocol: the runs of the old one move aside, even those not asked for
    assert exit_code(["reproduce", *later, "--seeds", "1", "--redo", "--out", str(results)]) == 0
    # Seed 0, not asked for: moved, not trained again
    assert "holds 1 run that this call does not ask for" in capsys.readouterr().out
    text = (results / "table.md").read_text()
    assert "Protocol: 1800 steps a run" in text and "| REINFORCE without GAE | 1 |" in text
    assert len(list(results.glob("superseded/*/reinforce/seed*/result.json"))) == 2


def test_the_header_is_the_runs_and_an_edited_record_relabels_nothing(results, capsys):
    record = json.loads((results / "protocol.json").read_text())
    (results / "protocol.json").write_text(json.dumps({**record, "timesteps": 3000, "eval_episodes": 7}))
    code, text, err = table(results, capsys)
    assert code == 0 and "3000 steps" not in text and "7 deterministic" not in text and "| REINFORCE" not in text
    (line,) = [line for line in text.splitlines() if line.startswith("- `runs/reinforce/seed0`: made under another")]
    assert "eval_episodes 1 (the folder's: 7)" in line and "timesteps 600 (the folder's: 3000)" in line
    assert "runs/reinforce/seed1 is left out" in err
    (results / "protocol.json").write_text(json.dumps({**record, "timesteps": "many"}))
    code, _, err = table(results, capsys)
    assert code == 2 and "protocol.json: timesteps is 'many': expected an integer >= 1" in err
    for entries in ("x", [1], {"reinforce": "x"}):
        (results / "protocol.json").write_text(json.dumps({**record, "entries": entries}))
        code, _, err = table(results, capsys)
        assert code == 2 and "protocol.json: entries is" in err and "expected a mapping of rows" in err
    (results / "protocol.json").write_text(json.dumps(record))
    code, text, _ = table(results, capsys)
    assert code == 0 and "Protocol: 600 steps a run; evaluation of 1 deterministic" in text


@pytest.mark.parametrize("copy", ["seed0.bak", "seed0 (copy)", "seed00", "seed+0"])
def test_a_copied_run_folder_is_named_and_never_counted(results, capsys, copy):
    shutil.copytree(results / "runs" / "reinforce" / "seed0", results / "runs" / "reinforce" / copy)
    code, text, err = table(results, capsys)
    assert code == 0 and row_line(text).startswith("| REINFORCE without GAE | 2 |")
    assert f"- `runs/reinforce/{copy}`: outside the layout runs/ROW/seedN" in text and copy in err
    assert len((results / "results.csv").read_text().splitlines()) == 3


def test_a_run_is_its_own_record_not_its_folder_name(results, capsys):
    # A folder whose result.json repeats another's seed: two folders of one identity, an error naming both
    shutil.copytree(results / "runs" / "reinforce" / "seed0", results / "runs" / "reinforce" / "seed7")
    code, _, err = table(results, capsys)
    assert code == 2 and "runs/reinforce/seed0 and runs/reinforce/seed7 both record the run reinforce seed 0" in err
    assert exit_code(["reproduce", *SMALL, "--seeds", "0", "1", "--out", str(results)]) == 2  # before any training
    assert "both record the run reinforce seed 0" in capsys.readouterr().err
    shutil.rmtree(results / "runs" / "reinforce" / "seed7")
    # A run moved under another row's folder: its record says reinforce, the folder another row
    shutil.move(results / "runs" / "reinforce" / "seed1", results / "runs" / "one_step_ac" / "seed1")
    code, text, _ = table(results, capsys)
    assert code == 0 and row_line(text).startswith("| REINFORCE without GAE | 1 |") and "one-step" not in text
    assert "`runs/one_step_ac/seed1`: its result.json is of reinforce seed 1, its folder of one_step_ac seed 1" in text


def test_a_run_renamed_into_another_seed_is_refused_before_its_seed_is_trained(results, capsys):
    shutil.move(results / "runs" / "reinforce" / "seed1", results / "runs" / "reinforce" / "seed7")
    table_before = (results / "table.md").read_bytes()
    capsys.readouterr()
    for dry in ([], ["--dry-run"]):
        assert exit_code(["reproduce", *SMALL, "--seeds", "0", "1", "--out", str(results), *dry]) == 2
        err = capsys.readouterr().err
        assert "runs/reinforce/seed7 records the run reinforce seed 1, which this call would train into " in err
        assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    # Nothing trained (it was, and only then refused): no seed1, no temporary folder, the table of before
    assert sorted(path.name for path in (results / "runs" / "reinforce").iterdir()) == ["seed0", "seed7"]
    assert (results / "table.md").read_bytes() == table_before


def test_a_run_of_before_its_spec_is_checked_on_what_it_recorded_itself(results, capsys):
    # A run whose result.json records no spec (made before it): its config.yml still says its budget
    path = results / "runs" / "reinforce" / "seed1" / "result.json"
    path.write_text(json.dumps({key: value for key, value in json.loads(path.read_text()).items() if key != "spec"}))
    config = results / "runs" / "reinforce" / "seed1" / "config.yml"
    config.write_text(config.read_text().replace("n_timesteps: 600", "n_timesteps: 900"))
    capsys.readouterr()
    assert exit_code(["reproduce", *SMALL, "--seeds", "0", "1", "--out", str(results)]) == 2  # not reused
    assert "runs/reinforce/seed1 (timesteps: 900 -> 600)" in capsys.readouterr().err
    code, text, _ = table(results, capsys)
    assert code == 0 and row_line(text).startswith("| REINFORCE without GAE | 1 |")
    assert "`runs/reinforce/seed1`: made under another protocol: timesteps 900 (the folder's: 600)" in text


def test_the_reports_hopper_numbers_stand_beside_hopper_runs_only(results, capsys):
    _, text, _ = table(results, capsys)
    assert row_line(text).endswith("| 1508 ± 38 | 28 ± 7 |")  # Hopper-v4: the report's own row
    for path in results.glob("runs/reinforce/seed*/result.json"):  # the same runs, recorded as Walker2d's
        result = json.loads(path.read_text())
        path.write_text(json.dumps({**result, "env": "Walker2d-v4", "spec": {**result["spec"], "env_id": "Walker2d-v4"}}))
    record = json.loads((results / "protocol.json").read_text())
    (results / "protocol.json").write_text(json.dumps({**record, "env_id": "Walker2d-v4"}))
    _, text, _ = table(results, capsys)
    assert "# Results on Walker2d-v4" in text and row_line(text).endswith("| - | - |")


def test_a_row_never_averages_runs_of_another_protocol_or_entry(results, capsys):
    # A run of another budget put into the folder by hand: left out and named, the other counted
    path = results / "runs" / "reinforce" / "seed1" / "result.json"
    result = json.loads(path.read_text())
    path.write_text(json.dumps({**result, "spec": {**result["spec"], "timesteps": 3000}}))
    code, text, _ = table(results, capsys)
    assert code == 0 and row_line(text).startswith("| REINFORCE without GAE | 1 |")
    assert "`runs/reinforce/seed1`: made under another protocol: timesteps 3000 (the folder's: 600)" in text
    path.write_text(json.dumps(result))
    # A run of another entry (its config.yml's keys): left out and named
    config = results / "runs" / "reinforce" / "seed0" / "config.yml"
    config.write_text(config.read_text().replace("gamma: 0.99", "gamma: 0.5"))
    code, text, _ = table(results, capsys)
    assert code == 0 and row_line(text).startswith("| REINFORCE without GAE | 1 |")
    assert "`runs/reinforce/seed0`: made with other entry keys than its row's other runs: gamma" in text


# (file, what is written into it) of seed 1: each is named in table.md and the run left out, the other run counted
GARBAGE = {
    "performance a string": ("result.json", lambda result: {**result, "performance": "abc"}, "performance is 'abc'"),
    "performance null": ("result.json", lambda result: {**result, "performance": None}, "performance is None"),
    "auc a list": ("result.json", lambda result: {**result, "auc": [1, 2]}, "auc is [1, 2]"),
    "seed a string": ("result.json", lambda result: {**result, "seed": "1"}, "seed is '1'"),
    "seed a bool": ("result.json", lambda result: {**result, "seed": True}, "seed is True"),
    "row a number": ("result.json", lambda result: {**result, "row": 3}, "row is 3"),
    "performance infinite": ("result.json", lambda result: {**result, "performance": float("inf")}, "performance is inf"),
    "spec a string": ("result.json", lambda result: {**result, "spec": "x"}, "spec is 'x'"),
    "a list": ("result.json", lambda result: [result], "result.json is list, not a mapping"),
    "truncated": ("result.json", None, "result.json is unreadable"),
    "an empty curve": ("evaluations.npz", {"timesteps": np.zeros(0), "results": np.zeros((0, 1))}, "an empty curve"),
    "a curve of strings": ("evaluations.npz", {"timesteps": np.array(["a"]), "results": np.array([["b"]])}, "not a curve"),
    "a curve with NaN": ("evaluations.npz", {"timesteps": np.arange(2), "results": np.array([[1.0], [np.nan]])},
                         "non-finite returns"),
    "config.yml a list": ("config.yml", "- 1\n- 2\n", "config.yml is not a run's record"),
    "config.yml keys of two types": ("config.yml", "hyperparams:\n  1: 2\n  gamma: 0.99\n", "config.yml is not a run's"),
    # Each of these stopped the table and plot (a traceback, or an error naming no file) or was counted as it came
    "nested too deep": ("result.json", "[" * 100_000 + "]" * 100_000, "nested deeper than Python's stack"),
    "spec options a string": ("result.json", lambda result: {**result, "spec": {**result["spec"], "options": "x"}},
                              "its spec's options is 'x': expected a mapping of run options"),
    "a forged auc": ("result.json", lambda result: {**result, "auc": 5e9}, "auc 5000000000.0 does not match its evaluations"),
    "a forged auc_normalized": ("result.json", lambda result: {**result, "auc_normalized": 12345},
                                "auc_normalized 12345 does not match its evaluations.npz"),
    "a NaN timestep": ("evaluations.npz", lambda curve: {**curve, "timesteps": np.array([0.0, np.nan, 600.0])},
                       "its timesteps [0.0, nan, 600.0] are not counts of timesteps"),
    "complex returns": ("evaluations.npz", lambda curve: {**curve, "results": curve["results"] + 1j}, "not a curve"),
    "steps out of order": ("evaluations.npz", lambda curve: {**curve, "timesteps": np.array([600, 0, 10**18])},
                           "not one a timestep, in order"),
    "steps past the budget": ("evaluations.npz", lambda curve: {**curve, "timesteps": curve["timesteps"] * 1000},
                              "its evaluations end at 600000, past the run's"),
}  # fmt: skip


@pytest.mark.parametrize("case", GARBAGE)
def test_typed_garbage_in_a_run_is_a_named_left_out_run(results, capsys, case):
    name, content, message = GARBAGE[case]
    path = results / "runs" / "reinforce" / "seed1" / name
    if name == "result.json":
        text = path.read_text()
        path.write_text(text[:30] if content is None else content if isinstance(content, str) else
                        json.dumps(content(json.loads(text))))  # fmt: skip
    elif name == "evaluations.npz":
        with np.load(path) as curve:
            np.savez(path, **(content(dict(curve)) if callable(content) else content))
    else:
        path.write_text(content)
    code, text, err = table(results, capsys)
    assert code == 0 and row_line(text).startswith("| REINFORCE without GAE | 1 |"), text
    (line,) = [line for line in text.splitlines() if line.startswith("- `runs/reinforce/seed1`")]
    assert message in line and "runs/reinforce/seed1 is left out" in err
    assert exit_code(["plot", str(results)]) == 0 and "Traceback" not in capsys.readouterr().err


@pytest.mark.parametrize("kind", ["fifo", "device"])
def test_a_result_that_is_no_regular_file_is_never_read_and_is_named(results, capsys, kind):
    path = results / "runs" / "reinforce" / "seed1" / "result.json"
    path.unlink()
    if kind == "fifo":
        os.mkfifo(path)  # its read waited for a writer forever
    else:
        path.symlink_to("/dev/zero")  # its read filled the memory
    code, text, err = table(results, capsys)
    assert code == 0 and row_line(text).startswith("| REINFORCE without GAE | 1 |")
    assert "runs/reinforce/seed1 is left out: result.json is unreadable (ValueError: not a regular file" in err


def test_a_garbage_diagnostics_file_is_named_and_the_figures_are_made(results, capsys):
    (results / "runs" / "reinforce" / "seed0" / "diagnostics.csv").write_text("timesteps,kl\n1,abc\n")
    (results / "runs" / "reinforce" / "seed1" / "diagnostics.csv").write_text("kl\n1\n")
    assert exit_code(["plot", str(results)]) == 0
    err = capsys.readouterr().err
    assert "seed0/diagnostics.csv is left out of the diagnostics" in err and "has no timesteps column" in err
    assert "Traceback" not in err


@pytest.mark.parametrize(
    "there", [{"results.csv": "mine\n"}, {"table.md": "# my notes\n"}, {"protocol.json": '{"mine": 1}'}, {"a.txt": ""}]
)
def test_out_into_a_folder_that_is_not_ours_is_refused_and_nothing_is_touched(tmp_path, capsys, there):
    out = tmp_path / "mine"
    out.mkdir()
    for name, text in there.items():
        (out / name).write_text(text)
    assert exit_code(["reproduce", *SMALL, "--seeds", "0", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert re.search(r"--out .*mine is a folder that is not a results folder|mine/protocol.json is not the record", err)
    assert "Traceback" not in err and {path.name: path.read_text() for path in out.iterdir()} == there
    assert exit_code(["reproduce", *SMALL, "--seeds", "0", "--out", str(out / next(iter(there)))]) == 2
    assert "is a file: give a folder" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--seeds", "0", "0"], r"seeds=\[0, 0\] names 0 twice: give each once"),
        (["--seeds", "1", "--rows", "reinforce", "reinforce"], r"rows=\['reinforce', 'reinforce'\] names reinforce twice"),
        (["--seeds", "0", "--timesteps", "200"], r"timesteps=200 is below eval_freq=300: a run would be scored on its "
                                                r"untrained weights"),
    ],
    ids=["duplicate seeds", "duplicate rows", "timesteps below eval_freq"],
)  # fmt: skip
def test_reproduce_refuses_a_meaningless_call(tmp_path, capsys, argv, message):
    assert exit_code(["reproduce", *SMALL, *argv, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert re.search(message, err) and "Traceback" not in err and not (tmp_path / "out").exists()


@pytest.fixture
def cartpole_entry(tmp_path):
    path = tmp_path / "cartpole.yml"
    path.write_text("CartPole-v1:\n  n_timesteps: 200\n  policy: MlpPolicy\n  n_critic_updates: 2\n")
    return path


def train_argv(entry: Path, logs: Path, *extra: str) -> list[str]:
    """`train` of a tiny REINFORCE run on CartPole (a few seconds)."""
    return ["train", "reinforce", "--env", "CartPole-v1", "--config", str(entry), "--eval-freq", "0",
            "--final-eval-episodes", "1", "--log-dir", str(logs), "--verbose", "0", "--no-progress-bar", *extra]  # fmt: skip


def test_two_trains_of_one_name_started_together_get_a_folder_each(tmp_path, cartpole_entry, monkeypatch, capsys):
    together = threading.Barrier(2)
    claim = cli._new_run_dir

    def at_once(log_dir: Path, name: str) -> Path:  # both look for a free folder at the same moment
        together.wait(timeout=60)
        return claim(log_dir, name)

    monkeypatch.setattr(cli, "_new_run_dir", at_once)
    logs = tmp_path / "logs"
    codes: list[int] = []
    trains = [threading.Thread(target=lambda: codes.append(main(train_argv(cartpole_entry, logs)))) for _ in range(2)]
    for thread in trains:
        thread.start()
    for thread in trains:
        thread.join(timeout=120)
    assert codes == [0, 0]
    runs = sorted(logs.iterdir())
    assert [run.name for run in runs] == ["reinforce_CartPole-v1_seed0", "reinforce_CartPole-v1_seed0_2"]
    out = capsys.readouterr().out
    for run in runs:  # each a whole run of its own
        assert {"config.yml", "model.zip", "progress.csv", "result.json"} <= {path.name for path in run.iterdir()}
        assert Reinforce.load(run / "model.zip").num_timesteps == json.loads((run / "result.json").read_text())["timesteps"]
        assert out.count(f"run saved in {run}\n") == 1


def _signals_as_from_a_shell() -> None:
    """Ctrl-C, SIGTERM and SIGHUP as a shell leaves them to a command it starts: the default action, not blocked."""
    stops = {signal.SIGINT, signal.SIGTERM, signal.SIGHUP}
    for signum in stops:
        signal.signal(signum, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, stops)


def _as_under_nohup() -> None:
    """As ``nohup`` starts a command: SIGHUP ignored."""
    _signals_as_from_a_shell()
    signal.signal(signal.SIGHUP, signal.SIG_IGN)


def start_train(entry: Path, logs: Path, preexec=_signals_as_from_a_shell, **streams) -> subprocess.Popen:
    """A long `train` (online one-step actor-critic: an update a step) in a process of its own."""
    argv = ["one_step_ac", "--env", "CartPole-v1", "--config", str(entry), "--timesteps", "200000", "--eval-freq", "0",
            "--log-dir", str(logs), "--verbose", "0", "--no-progress-bar", "-p", "online=true"]  # fmt: skip
    return subprocess.Popen([sys.executable, "-m", "sb3_hopper.cli", "train", *argv], start_new_session=True,
                            preexec_fn=preexec, **streams)  # fmt: skip


def training(run: Path) -> bool:
    """Whether the run has trained some steps: a row in its progress.csv (every 100 steps)."""
    path = run / "progress.csv"
    return path.is_file() and len(path.read_text().splitlines()) >= 2


def assert_saved_and_marked(run: Path, name: str) -> None:
    model = OneStepActorCritic.load(run / "model.zip")
    marked = json.loads((run / "interrupted.json").read_text())
    assert marked["signal"] == name and marked["timesteps"] == model.num_timesteps >= 100 and model.online
    assert not (run / "result.json").exists() and not list(run.glob(".*"))  # no temporary file left


@pytest.mark.parametrize(("signum", "status"), [(signal.SIGTERM, 143), (signal.SIGHUP, 129)], ids=["SIGTERM", "SIGHUP"])
def test_a_stop_signal_during_train_saves_the_model_and_marks_the_folder(signum, status, tmp_path, cartpole_entry):
    run = tmp_path / "logs" / "one_step_ac_CartPole-v1_seed0"
    process = start_train(cartpole_entry, tmp_path / "logs", stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_for(lambda: training(run))
    process.send_signal(signum)
    _, err = process.communicate(timeout=60)
    name = signal.Signals(signum).name
    assert process.returncode == status, err
    assert err.splitlines() == [f"sb3-hopper train: interrupted by {name}; the model trained so far is in {run / 'model.zip'}"]
    assert_saved_and_marked(run, name)


def test_under_nohup_a_hangup_is_ignored_and_a_second_sigterm_does_not_cut_the_save_short(tmp_path, cartpole_entry):
    run = tmp_path / "logs" / "one_step_ac_CartPole-v1_seed0"
    process = start_train(cartpole_entry, tmp_path / "logs", preexec=_as_under_nohup, stdout=subprocess.PIPE,
                          stderr=subprocess.PIPE, text=True)  # fmt: skip
    wait_for(lambda: training(run))
    process.send_signal(signal.SIGHUP)
    time.sleep(1.0)
    assert process.poll() is None  # still training
    process.send_signal(signal.SIGTERM)
    process.send_signal(signal.SIGTERM)  # a second kill while the first one's save may be running
    _, err = process.communicate(timeout=60)
    assert process.returncode == 143, err
    assert err.splitlines() == [
        f"sb3-hopper train: interrupted by SIGTERM; the model trained so far is in {run / 'model.zip'}"
    ]
    assert_saved_and_marked(run, "SIGTERM")


def test_a_hangup_of_a_closed_terminal_still_saves_the_model_and_exits_129(tmp_path, cartpole_entry):
    # The terminal of the run (a pseudo-terminal) goes away: its writes fail from then on
    master, terminal = pty.openpty()
    run = tmp_path / "logs" / "one_step_ac_CartPole-v1_seed0"
    process = start_train(cartpole_entry, tmp_path / "logs", stdin=terminal, stdout=terminal, stderr=terminal)
    os.close(terminal)
    reader = threading.Thread(target=lambda: _drain(master), daemon=True)  # as a terminal shows what the run writes
    reader.start()
    wait_for(lambda: training(run))
    os.close(master)
    process.send_signal(signal.SIGHUP)
    assert process.wait(timeout=60) == 129
    assert_saved_and_marked(run, "SIGHUP")


def _drain(descriptor: int) -> None:
    try:
        while os.read(descriptor, 4096):
            pass
    except OSError:  # closed
        pass


class FullDisk(io.BufferedWriter):
    """A file being written on a disk with ``room`` bytes left: a write past them writes what fits, then fails."""

    def __init__(self, path: Path, room: int):
        super().__init__(io.FileIO(path, "wb"))
        self.room = room

    def write(self, data) -> int:
        if len(data) > self.room:
            super().write(bytes(data[: self.room]))
            self.room = 0
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        self.room -= len(data)
        return super().write(data)


def test_a_full_disk_while_saving_keeps_the_files_of_before_and_names_the_file(tmp_path, cartpole_entry, monkeypatch, capsys):
    logs = tmp_path / "logs"
    assert main(train_argv(cartpole_entry, logs, "--eval-freq", "100", "--eval-episodes", "1")) == 0
    run = logs / "reinforce_CartPole-v1_seed0"
    before = {name: (run / name).read_bytes() for name in ("model.zip", "best_model.zip")}
    model = Reinforce.load(run / "model.zip", env=DummyVecEnv([lambda: gym.make("CartPole-v1")]))
    evaluation = AUCEvalCallback(
        DummyVecEnv([lambda: gym.make("CartPole-v1")]), eval_freq=1, n_eval_episodes=1, best_model_save_path=str(run),
        verbose=0, warn=False,
    )  # fmt: skip
    open_file = Path.open

    def on_a_full_disk(path, mode="r", *args, **kwargs):
        return FullDisk(path, room=1000) if mode == "wb" else open_file(path, mode, *args, **kwargs)

    monkeypatch.setattr(Path, "open", on_a_full_disk)
    saves = {
        "model.zip": lambda: save_model(model, model.get_env(), run),
        "best_model.zip": lambda: model.learn(100, callback=evaluation, reset_num_timesteps=False),
    }
    for name, save in saves.items():
        with pytest.raises(OSError) as error:
            save()
        assert f"cannot write {run / name}: [Errno 28] No space left on device" in str(error.value)
        assert (run / name).read_bytes() == before[name]
    assert not list(run.glob(".*"))  # no temporary file left

    # At the command line: one line naming the file, exit 2
    capsys.readouterr()
    assert main(train_argv(cartpole_entry, logs)) == 2
    err = capsys.readouterr().err
    assert err.splitlines() == [
        f"sb3-hopper train: error: cannot write {run}_2/model.zip: [Errno 28] No space left on device; the file of "
        "before, if any, is kept"
    ]
    # Ctrl-C whose save fails: still an interrupt (exit 130), and the line says why there is no model
    interrupted = ["-p", "callback=envs.InterruptAt", "--trust", "envs"]
    assert main(train_argv(cartpole_entry, logs, *interrupted)) == 130
    err = capsys.readouterr().err
    assert err.startswith("sb3-hopper train: interrupted; the model trained so far could not be saved: cannot write")
    assert f"{run}_3/model.zip: [Errno 28]" in err and json.loads((logs / f"{run.name}_3" / "interrupted.json").read_text())


def test_sigterm_to_reproduce_stops_it_as_ctrl_c_does(tmp_path):
    out = tmp_path / "results"
    # Runs long enough that the signal finds them training on a loaded machine (ARGS' runs can all end first)
    args = [*ARGS[: ARGS.index("--timesteps") + 1], "20000", *ARGS[ARGS.index("--timesteps") + 2 :]]
    process = subprocess.Popen(
        [sys.executable, "-m", "sb3_hopper.cli", "reproduce", "--out", str(out), *args],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
        preexec_fn=_signals_as_from_a_shell,
    )  # fmt: skip
    wait_for(lambda: len(children(process.pid)) == 2)
    workers = children(process.pid)
    process.send_signal(signal.SIGTERM)  # to the main process only: it stops its workers
    stdout, err = process.communicate(timeout=60)
    assert process.returncode == 143
    assert "the same command resumes the missing ones" in stdout
    assert "sb3-hopper reproduce: interrupted by SIGTERM" in err and "Traceback" not in err
    assert not any(Path(f"/proc/{pid}").exists() and "Z" not in Path(f"/proc/{pid}/stat").read_text().split()[2]
                   for pid in workers)  # fmt: skip


@pytest.mark.parametrize("command", ["table", "plot"])
def test_table_and_plot_keep_the_files_of_a_folder_that_is_not_a_results_folder(tmp_path, capsys, command):
    # A user's own folder with a runs/ of its own (TensorBoard's name) and files of the names a table writes
    (tmp_path / "runs" / "exp1").mkdir(parents=True)
    files = {"table.md": "my notes\n", "results.csv": "a,b\n1,2\n", "learning_curves.png": "not a png"}
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    assert main([command, str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "is not a results folder of reproduce (no protocol.json" in err and "Traceback" not in err
    assert {name: (tmp_path / name).read_text() for name in files} == files
    assert sorted(path.name for path in tmp_path.iterdir()) == sorted([*files, "runs"])


def test_table_rebuilds_a_folder_of_before_protocol_json_whose_runs_are_all_left_out(tmp_path, capsys):
    run = tmp_path / "runs" / "reinforce" / "seed0"
    run.mkdir(parents=True)
    (run / "result.json").write_text("{truncated")
    assert main(["table", str(tmp_path)]) == 0
    assert "`runs/reinforce/seed0`: result.json is unreadable" in (tmp_path / "table.md").read_text()
