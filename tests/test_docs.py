"""The Python examples of README.md and docs/ run (at a small budget)."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parent.parent
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
EXAMPLES = [(page, block) for page in PAGES for block in re.findall(r"```python\n(.*?)```", page.read_text(), flags=re.DOTALL)]


@pytest.mark.parametrize(("page", "block"), EXAMPLES, ids=[f"{page.name}-{i}" for i, (page, _) in enumerate(EXAMPLES)])
def test_example_runs(page, block, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    # Every learn(N) at a tiny budget (N, or an entry's budget, is what the page tells a reader to run)
    small = (
        re.sub(r"\.learn\(\s*(?:[\d_]+|entry\.n_timesteps)", ".learn(300", block)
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


def paragraphs(text: str) -> list[str]:
    """A page's running text, a paragraph each: without code blocks, tables, headings, images and HTML comments."""
    text = re.sub(r"```.*?```", "\n\n", text, flags=re.DOTALL)
    text = re.sub(r"<!--.*?-->", "\n\n", text, flags=re.DOTALL)
    keep = ["" if line.lstrip().startswith(("|", "#", "![")) else line for line in text.splitlines()]
    return [" ".join(part.split()) for part in "\n".join(keep).split("\n\n") if part.strip()]


def sentences(text: str) -> list[str]:
    """A sentence ends a paragraph, or at . ! or ? before a space and a capital, a backquote or a bracket (not at
    "e.g. x" or "1.5")."""
    return [part for paragraph in paragraphs(text) for part in re.split(r"(?<=[.!?])\s+(?=[A-Z`(\[*\\])", paragraph)]


def test_no_readme_sentence_is_longer_than_40_words():
    long = [sentence for sentence in sentences((ROOT / "README.md").read_text()) if len(sentence.split()) > 40]
    assert not long, "README sentences of more than 40 words:\n" + "\n".join(long)


def test_the_sentence_splitter_counts_what_a_reader_counts():
    text = "One two. `Three` four,\ne.g. five 1.5 six!\n\n| a. B | c |\n```bash\nx. Y\n```\nSeven (eight):\n\nNine"
    assert sentences(text) == ["One two.", "`Three` four, e.g. five 1.5 six!", "Seven (eight):", "Nine"]


def readme_commands() -> list[str]:
    """The commands of README.md's bash blocks, in order: each line split at ``&&``, its comment cut."""
    blocks = re.findall(r"```bash\n(.*?)```", (ROOT / "README.md").read_text(), flags=re.DOTALL)
    lines = [line.split("  #")[0].strip() for block in blocks for line in block.splitlines()]
    return [command.strip() for line in lines if line for command in line.split("&&")]


# Tiny budgets for README's training commands: what "runs as written" can afford in a test
TINY_TRAIN = ["--timesteps", "300", "--eval-freq", "0", "--final-eval-episodes", "2", "--no-progress-bar"]


def test_every_readme_command_runs_as_written(tmp_path):
    """Each `sb3-hopper` command of the README runs in one folder, in the README's order (a training at a tiny
    budget); each `pip install` names extras the package has; what cannot run here is named, not skipped silently."""
    import tomllib

    extras = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"])
    ran = []
    for command in readme_commands():
        words = command.split()
        if words[:2] == ["pip", "install"]:
            for target in words[2:]:
                named = re.fullmatch(r'"?(?:\.|sb3-hopper)\[([a-z,]+)\]"?', target)
                assert named is None or set(named.group(1).split(",")) <= extras, command
            continue
        if words[0] in ("git", "cd", "python", "bash") or words[:2] == ["sb3-hopper", "record"]:
            continue  # the clone, the test command itself, a bench script, rendering (tests/test_record.py)
        assert words[0] == "sb3-hopper", f"a README command this test does not know: {command}"
        argv = words[1:] + (TINY_TRAIN if words[1] == "train" else [])
        result = subprocess.run([sys.executable, "-m", "sb3_hopper.cli", *argv], cwd=tmp_path, capture_output=True,
                                text=True, timeout=300)  # fmt: skip
        assert result.returncode == 0, f"{command}:\n{result.stderr[-2000:]}"
        ran.append(command)
    assert any(command.startswith("sb3-hopper train gae_reinforce_tuned") for command in ran), ran
