"""docs/your_task.md: every snippet runs as it stands."""

import pathlib
import re

import pytest

PAGE = pathlib.Path(__file__).resolve().parent.parent / "docs" / "your_task.md"
SNIPPETS = re.findall(r"```python\n(.*?)```", PAGE.read_text(), flags=re.DOTALL)


def test_the_page_has_its_snippets():
    assert len(SNIPPETS) == 8


@pytest.mark.parametrize("index", range(len(SNIPPETS)))
def test_the_snippet_runs(index, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    exec(compile(SNIPPETS[index], f"your_task.md snippet {index}", "exec"), {"__name__": "doc"})
