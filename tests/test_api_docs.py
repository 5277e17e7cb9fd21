"""docs/api.md: every Python example on the page runs, in order, from the repository root."""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PAGE = REPO / "docs" / "api.md"
BLOCKS = re.findall(r"```python\n(.*?)```", PAGE.read_text(encoding="utf-8"), flags=re.DOTALL)


def test_the_page_has_examples():
    assert len(BLOCKS) >= 8


def test_every_example_runs(capsys):
    pytest.importorskip("matplotlib")
    namespace: dict = {}
    cwd = os.getcwd()
    os.chdir(REPO)
    try:
        for i, block in enumerate(BLOCKS):
            try:
                exec(compile(block, f"docs/api.md block {i + 1}", "exec"), namespace)
            except Exception as e:  # the block and its error, not a bare traceback
                raise AssertionError(f"docs/api.md, example {i + 1} failed: {e!r}\n{block}") from e
    finally:
        os.chdir(cwd)
    out = capsys.readouterr().out
    assert "environment.k_c" in out  # the last example printed the bad key
