"""docs/workflow.md: a log of an independent simulation -> identify -> design -> export -> the arm."""

from __future__ import annotations

import importlib.util
import shutil
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.skipif(
    shutil.which("cc") is None and shutil.which("gcc") is None, reason="no C compiler"
)
def test_the_round_trip_lands_without_a_bounce(tmp_path, capsys):
    spec = importlib.util.spec_from_file_location("round_trip", REPO / "examples" / "round_trip.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.main(tmp_path) == 0
    out = capsys.readouterr().out
    assert "round trip: ok" in out and "'bounced': False" in out
    assert "largest relative difference 0" in out
