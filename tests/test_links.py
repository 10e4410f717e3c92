"""Links, copies and forged records in a results folder: nothing is written outside the folder, nothing is scored silently
wrong. A link to a file is replaced, its target never written; a folder that is a link is refused in one line; a
symlink-farm copy (``cp -rs``) or a hard-linked backup (``cp -al``) keeps the files of the folder it was made from; a
record of a future version is refused and never rewritten."""

import fcntl
import json
import os
import shutil
import subprocess
from dataclasses import replace
from pathlib import Path

import pytest

pytest.importorskip("matplotlib")
pytest.importorskip("scipy")

from envs import InterruptAt

from sb3_hopper.cli import main
from sb3_hopper.common import files
from sb3_hopper.experiments.protocol import Protocol, run_spec
from sb3_hopper.experiments.reproduce import reproduce
from sb3_hopper.run import run

# Runs of a few seconds: two evaluations and the one at the start
SMALL = ["--rows", "reinforce", "--timesteps", "600", "--eval-freq", "300", "--eval-episodes", "1",
         "--final-episodes", "1", "--eval-envs", "1", "--workers", "1"]  # fmt: skip
# The same protocol for the Python API, with a checkpoint every 200 steps (a stopped run resumes)
PROTOCOL = Protocol(timesteps=600, eval_freq=300, eval_episodes=1, final_episodes=1, eval_envs=1, seeds=(0, 1),
                    rows=("reinforce",), checkpoint_freq=200)  # fmt: skip


def exit_code(argv: list[str]) -> int:
    try:
        return main(argv)
    except SystemExit as error:  # argparse's own refusals
        return int(error.code or 0)


def tree(folder: Path) -> dict[str, object]:
    """Every entry under ``folder`` (links not followed): a file's bytes, a link's target, a folder's name."""
    found: dict[str, object] = {}
    for root, folders, names in os.walk(folder):
        for name in [*folders, *names]:
            path = Path(root) / name
            key = str(path.relative_to(folder))
            if path.is_symlink():
                found[key] = ("link", os.readlink(path))
            elif path.is_dir():
                found[key] = "folder"
            else:
                found[key] = path.read_bytes()
    return found


def seeds_in_table(out: Path) -> str:
    (line,) = [line for line in (out / "table.md").read_text().splitlines() if line.startswith("| REINFORCE")]
    return line.split("|")[2].strip()


@pytest.fixture(scope="module")
def made(tmp_path_factory) -> Path:
    """A finished folder of two REINFORCE runs (seeds 0 and 1) of 600 steps."""
    out = tmp_path_factory.mktemp("made") / "results"
    assert main(["reproduce", *SMALL, "--seeds", "0", "1", "--out", str(out)]) == 0
    return out


@pytest.fixture
def results(made, tmp_path) -> Path:
    """A copy of ``made`` for a test to spoil."""
    out = tmp_path / "results"
    shutil.copytree(made, out)
    return out


@pytest.fixture(scope="module")
def stopped(tmp_path_factory) -> Path:
    """A folder of ``PROTOCOL``: seed 1 finished, seed 0 stopped after its checkpoint at 400 steps (in .seed0.tmp)."""
    out = tmp_path_factory.mktemp("stopped") / "results"
    reproduce(replace(PROTOCOL, seeds=(1,)), out, workers=1, echo=lambda _: None)
    with pytest.raises(KeyboardInterrupt):
        run(run_spec("reinforce", 0, PROTOCOL), out / "runs" / "reinforce" / ".seed0.tmp", callbacks=[InterruptAt(450)])
    assert (out / "runs" / "reinforce" / ".seed0.tmp" / "checkpoint" / "checkpoint.json").is_file()
    return out


def test_a_lock_that_is_a_link_or_shared_is_replaced_and_its_target_never_written(results, tmp_path, capsys):
    mine = tmp_path / "notes.txt"
    mine.write_text("my notes\n")
    (results / ".lock").unlink()
    (results / ".lock").symlink_to(mine)
    assert exit_code(["reproduce", *SMALL, "--seeds", "0", "1", "--out", str(results)]) == 0
    assert mine.read_text() == "my notes\n"  # was truncated and overwritten with the lock's line
    assert not (results / ".lock").is_symlink() and "process" in (results / ".lock").read_text()
    # A lock hard-linked with another folder's (cp -al), held there: this folder has its own, and is not "in use"
    other = tmp_path / "other.lock"
    other.write_text("process 1, since then\n")
    (results / ".lock").unlink()
    os.link(other, results / ".lock")
    with open(other) as held:
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
        capsys.readouterr()
        assert exit_code(["reproduce", *SMALL, "--seeds", "0", "1", "--out", str(results)]) == 2
        assert "is being written by another reproduction (process 1, since then)" in capsys.readouterr().err
        fcntl.flock(held, fcntl.LOCK_UN)
    assert exit_code(["reproduce", *SMALL, "--seeds", "0", "1", "--out", str(results)]) == 0
    assert other.read_text() == "process 1, since then\n" and os.stat(results / ".lock").st_nlink == 1
    # A link to the lock of a folder being written (a cp -rs copy of it): the copy is another folder, not in use
    (results / ".lock").unlink()
    (results / ".lock").symlink_to(other)
    with open(other) as held:
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
        assert exit_code(["reproduce", *SMALL, "--seeds", "0", "1", "--dry-run", "--out", str(results)]) == 0
        assert exit_code(["reproduce", *SMALL, "--seeds", "0", "1", "--out", str(results)]) == 0
    assert other.read_text() == "process 1, since then\n" and not (results / ".lock").is_symlink()


@pytest.mark.parametrize(
    ("command", "name"),
    [("table", "table.md"), ("table", "results.csv"), ("plot", "learning_curves.png"), ("reproduce", "table.md"),
     ("reproduce", "results.csv"), ("reproduce", "learning_curves.png"), ("reproduce", "protocol.json")],
)  # fmt: skip
def test_a_file_of_the_folder_that_is_a_link_is_replaced_and_its_target_never_written(results, tmp_path, command, name):
    mine = tmp_path / f"mine_{name}"
    if name == "protocol.json":  # a record of the folder's, with a seed fewer: the call adds it, in the folder's own
        record = json.loads((results / name).read_text())
        mine.write_text(json.dumps({**record, "seeds": [0]}))
    else:
        mine.write_text("a user's own file\n")
    before = mine.read_bytes()
    (results / name).unlink()
    (results / name).symlink_to(mine)
    argv = [command, str(results)]
    if command == "reproduce":
        argv = ["reproduce", *SMALL, "--seeds", "0", "1", "--out", str(results)]
    assert exit_code(argv) == 0
    assert mine.read_bytes() == before
    assert not (results / name).is_symlink() and (results / name).stat().st_size > 0
    if name == "protocol.json":
        assert json.loads((results / name).read_text())["seeds"] == [0, 1]
    assert not list(results.glob(".*.tmp*"))  # no temporary file left


def test_a_leftover_temporary_that_is_a_link_is_not_written_through(tmp_path):
    mine = tmp_path / "mine.txt"
    mine.write_text("mine\n")
    path = tmp_path / "folder" / "table.md"
    path.parent.mkdir()
    files.temporary_name(path).symlink_to(mine)  # as a cp -rs copy of a folder that was stopped mid-write holds it
    files.write_atomically(path, lambda file: file.write_text("new\n"))
    assert mine.read_text() == "mine\n" and path.read_text() == "new\n" and not files.temporary_name(path).exists()


@pytest.mark.parametrize(
    "linked", ["runs", "runs/reinforce", "runs/reinforce/seed2", "runs/reinforce/.seed2.tmp", "superseded"]
)
@pytest.mark.parametrize("command", ["reproduce", "table"])
def test_a_folder_inside_that_is_a_link_is_refused_in_one_line(results, made, tmp_path, capsys, linked, command):
    elsewhere = tmp_path / "elsewhere"  # another results folder, whose folder the link leads to
    shutil.copytree(made, elsewhere)
    target = elsewhere / linked
    if linked.endswith("seed2") or linked.endswith(".seed2.tmp"):
        shutil.copytree(made / "runs" / "reinforce" / "seed0", target)
    target.mkdir(parents=True, exist_ok=True)
    if (results / linked).exists():
        shutil.rmtree(results / linked)
    (results / linked).symlink_to(target, target_is_directory=True)
    kept, table_before = tree(elsewhere), (results / "table.md").read_bytes()
    capsys.readouterr()
    argv = [command, str(results)]
    if command == "reproduce":
        argv = ["reproduce", *SMALL, "--seeds", "0", "1", "2", "--out", str(results)]
    assert exit_code(argv) == 2
    err = capsys.readouterr().err
    assert f"{results / linked} is a symbolic link to {target}" in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert tree(elsewhere) == kept and (results / "table.md").read_bytes() == table_before  # nothing written


def test_a_dangling_run_folder_link_is_refused_and_a_link_to_a_file_is_read(results, tmp_path, capsys):
    (results / "runs" / "reinforce" / "seed2").symlink_to(tmp_path / "nowhere")
    capsys.readouterr()
    assert exit_code(["reproduce", *SMALL, "--seeds", "0", "1", "2", "--out", str(results)]) == 2
    assert f"seed2 is a symbolic link to {tmp_path / 'nowhere'}, outside the results folder" in capsys.readouterr().err
    assert not (tmp_path / "nowhere").exists()
    (results / "runs" / "reinforce" / "seed2").unlink()
    notes = tmp_path / "notes.txt"
    notes.write_text("mine\n")
    (results / "runs" / "notes.txt").symlink_to(notes)  # a link to a file: no folder of the ledger, left out and named
    assert exit_code(["table", str(results)]) == 0
    assert "`runs/notes.txt`: not a row folder" in (results / "table.md").read_text()
    assert notes.read_text() == "mine\n"


@pytest.mark.parametrize("where", ["runs", "superseded", "runs/reinforce", "runs/reinforce/.seed2.tmp"])
@pytest.mark.parametrize("dry", [False, True], ids=["run", "dry run"])
def test_a_file_where_a_folder_belongs_is_one_sentence_and_kept(results, capsys, where, dry):
    (results / "runs" / "reinforce" / "seed1" / "result.json").write_text("{")  # a run to move to superseded/ too
    path = results / where
    if path.is_dir():
        shutil.rmtree(path)
    path.write_text("my notes\n")
    kept = tree(results)
    capsys.readouterr()
    argv = ["reproduce", *SMALL, "--seeds", "0", "1", "2", "--out", str(results), *(["--dry-run"] if dry else [])]
    assert exit_code(argv) == 2  # a worker's traceback for each run, or a bare errno, before
    err = capsys.readouterr().err
    assert f"error: {path} is a file where reproduce needs a folder" in err and "move it away" in err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    lock = {".lock"}  # the lock's line (of this call's process) aside
    assert {key: value for key, value in tree(results).items() if key not in lock} == {
        key: value for key, value in kept.items() if key not in lock
    }  # the file, and every run: nothing read into, moved or removed


@pytest.mark.parametrize("how", ["nested", "folder"])
def test_a_record_nested_too_deep_or_a_folder_is_one_sentence_naming_it(results, capsys, how):
    record = results / "protocol.json"
    if how == "nested":
        record.write_text('{"a": ' * 50_000 + "1" + "}" * 50_000)
    else:
        record.unlink()
        record.mkdir()
    why = "ValueError: nested deeper than Python's stack" if how == "nested" else "IsADirectoryError"
    for argv in (["table", str(results)], ["reproduce", *SMALL, "--seeds", "0", "1", "--out", str(results)]):
        capsys.readouterr()
        # Before: a RecursionError naming no file (exit 1); a folder, a table as of a folder without a record, and
        # reproduce's "no protocol.json, and it holds ..., protocol.json"
        assert exit_code(argv) == 2
        err = capsys.readouterr().err
        assert f"{record} is unreadable ({why}" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("kind", ["folder", "fifo"])
def test_a_lock_that_is_no_file_is_a_sentence_or_replaced(results, capsys, kind):
    (results / ".lock").unlink()
    if kind == "folder":
        (results / ".lock").mkdir()
    else:
        os.mkfifo(results / ".lock")
    capsys.readouterr()
    code = exit_code(["reproduce", *SMALL, "--seeds", "0", "1", "--out", str(results)])
    err = capsys.readouterr().err
    assert "Traceback" not in err
    if kind == "folder":  # nothing of the user's is replaced
        assert code == 2 and f"{results / '.lock'} is a folder: a results folder's lock is a file" in err
        assert (results / ".lock").is_dir()
    else:
        assert code == 0 and (results / ".lock").is_file()


@pytest.mark.parametrize("how", ["-rs", "-al"], ids=["symlink farm", "hard links"])
def test_a_copy_is_written_in_itself_and_never_in_its_original(stopped, tmp_path, how):
    original = tmp_path / "results"
    shutil.copytree(stopped, original)
    copy = tmp_path / "copy"
    subprocess.run(["cp", how, str(original), str(copy)], check=True)
    kept = tree(original)
    assert seeds_in_table(original) == "1"
    # The copy resumes its stopped run (from the original's checkpoint, its files copied first) and adds seed 2
    reproduce(replace(PROTOCOL, seeds=(0, 1, 2)), copy, workers=1, echo=lambda _: None)
    assert exit_code(["table", str(copy)]) == 0 and exit_code(["plot", str(copy)]) == 0
    assert tree(original) == kept  # byte for byte, its stopped run's files and its lock too
    assert seeds_in_table(original) == "1" and seeds_in_table(copy) == "3"
    stopped_at = json.loads((original / "runs" / "reinforce" / ".seed0.tmp" / "checkpoint" / "checkpoint.json").read_text())
    resumed = json.loads((copy / "runs" / "reinforce" / "seed0" / "result.json").read_text())["resumed"]
    assert resumed[0]["timesteps"] == stopped_at["timesteps"]
    assert exit_code(["table", str(original)]) == 0 and seeds_in_table(original) == "1"  # still its own runs


def test_own_files_copies_linked_and_shared_files_and_leaves_the_others(tmp_path):
    elsewhere = tmp_path / "elsewhere"
    (elsewhere / "sub").mkdir(parents=True)
    (elsewhere / "linked.csv").write_text("a\n")
    (elsewhere / "shared.csv").write_text("b\n")
    (elsewhere / "sub" / "deep.csv").write_text("c\n")
    folder = tmp_path / "run"
    folder.mkdir()
    (folder / "linked.csv").symlink_to(elsewhere / "linked.csv")
    os.link(elsewhere / "shared.csv", folder / "shared.csv")
    (folder / "sub").symlink_to(elsewhere / "sub", target_is_directory=True)
    (folder / "dangling.csv").symlink_to(tmp_path / "nowhere.csv")
    (folder / "own.csv").write_text("d\n")
    own = (folder / "own.csv").stat().st_ino
    files.own_files(folder)
    for name in ("linked.csv", "shared.csv", "sub/deep.csv"):
        path = folder / name
        assert not path.is_symlink() and path.stat().st_nlink == 1 and path.read_text() == (elsewhere / name).read_text()
    assert not (folder / "sub").is_symlink() and not os.path.lexists(folder / "dangling.csv")
    assert (folder / "own.csv").stat().st_ino == own  # a file of its own is left as it is
    with open(folder / "shared.csv", "a") as file:  # a write in place stays in the folder
        file.write("more\n")
    assert (elsewhere / "shared.csv").read_text() == "b\n" and not (tmp_path / "nowhere.csv").exists()


@pytest.mark.parametrize("version", [3, 99, "2", 2.0, True, None, 0, -1])
@pytest.mark.parametrize("command", ["reproduce", "dry-run", "table", "plot"])
def test_a_record_of_a_future_or_unknown_version_is_refused_and_never_rewritten(results, capsys, version, command):
    record = json.loads((results / "protocol.json").read_text())
    (results / "protocol.json").write_text(json.dumps({**record, "version": version}))
    kept = tree(results)
    capsys.readouterr()
    argv = {
        "reproduce": ["reproduce", *SMALL, "--seeds", "0", "1", "--out", str(results)],
        "dry-run": ["reproduce", *SMALL, "--seeds", "0", "1", "--dry-run", "--out", str(results)],
    }.get(command, [command, str(results)])
    assert exit_code(argv) == 2
    err = capsys.readouterr().err
    assert f"{results / 'protocol.json'} is of version {version!r}" in err
    assert "this sb3-hopper reads versions 1 to 2" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert tree(results) == kept  # the record, the table, the lock: nothing rewritten


def test_a_record_of_a_version_it_reads_or_of_before_versions_is_taken(results):
    record = json.loads((results / "protocol.json").read_text())
    for written in ({**record, "version": 1}, {key: value for key, value in record.items() if key != "version"}):
        (results / "protocol.json").write_text(json.dumps(written))
        assert exit_code(["table", str(results)]) == 0
