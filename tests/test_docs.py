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
