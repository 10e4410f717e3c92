"""The Python examples of README.md and docs/ run (at a small budget)."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).parent.parent
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
EXAMPLES = [(page, block) for page in PAGES for block in re.findall(r"```python\n(.*?)```", page.read_text(), flags=re.DOTALL)]


@pytest.mark.parametrize(("page", "block"), EXAMPLES, ids=[f"{page.name}-{i}" for i, (page, _) in enumerate(EXAMPLES)])
def test_example_runs(page, block, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    small = (
        block.replace("100_000", "300")
        .replace("eval_freq=1000", "eval_freq=100")
        .replace("n_eval_episodes=20", "n_eval_episodes=1")
    )
    exec(compile(small, str(page), "exec"), {})


def test_a_recorded_command_names_no_path_of_the_machine_it_ran_on():
    """A benchmark's results record the command that made them (`bench/throughput.py`, `bench/sac_engines.py`).

    An absolute path in it is the machine's, not the repository's, and cannot be run anywhere else.
    """
    recorded = [
        (str(path.relative_to(ROOT)), command)
        for path in sorted((ROOT / "bench" / "results").rglob("*.json"))
        for command in re.findall(r'"command": "((?:[^"\\]|\\.)*)"', path.read_text())
    ]
    assert recorded, "no recorded command found under bench/results"
    absolute = [(path, command) for path, command in recorded if re.search(r"(^|\s)'?/", command)]
    assert not absolute, f"commands with an absolute path: {absolute}"


def test_a_command_is_recorded_as_a_shell_takes_it_with_the_checkouts_paths_relative(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT / "bench"))
    from throughput import command_line

    monkeypatch.chdir(tmp_path)
    outside = tmp_path.parent / "elsewhere"
    argv = ["bench/throughput.py", "--groups", "DummyVecEnv, 8", "--out", str(tmp_path / "bench" / "x"), str(outside)]
    monkeypatch.setattr("sys.argv", argv)
    # Quoted where a shell splits, relative under the working directory, and a path outside it left as it is
    assert command_line() == f"python bench/throughput.py --groups 'DummyVecEnv, 8' --out bench/x {outside}"
