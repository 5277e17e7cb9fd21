"""Golden outputs: every command's JSON, compared with what was recorded.

``tests/golden/<name>.json`` holds one case each (argv, exit code, parsed JSON
output), written by ``python tests/golden/record.py``. Each case is rerun
in-process and compared structurally: the same exit code; identical strings,
bools, ints, nulls, list lengths and dict keys (so verdicts, events and counts
are identical); floats equal within 1e-9 relative, or 1e-12 absolute near 0.

A change meant to move the numbers regenerates the files with record.py (and
the diff shows what moved); any other change must leave them as they are.
"""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import pytest

GOLDEN = Path(__file__).parent / "golden"
REL_TOL = 1e-9
ABS_TOL = 1e-12


def _load_record():
    spec = importlib.util.spec_from_file_location("golden_record", GOLDEN / "record.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


RECORD = _load_record()
NAMES = sorted(RECORD.CASES)


#: Keys added to the output after the goldens were recorded (new information, not a change).
ADDED = {
    "$.law",
    "impact_velocity_mean",
    "impact_velocity_max",
    "$.robot",
    "$.rate_min",
    "robot",
    "fixed",
    "$.x2_star",
    "false_detection_runs",
    "false_detections_mean",
    "impacts_above_x2_star",
    # issue 22: the law's own parameters under controller; issue 23: the loops' dynamics,
    # the rule of the position gains, the practical warnings, k_v when it is not 0
    "phi1",
    "phi2",
    "$.dynamics",
    "$.position_gains",
    "$.warnings",
    "k_v",
    # issue 23 §5: verify's suggestion (null without --suggest)
    "$.suggestion",
    # issue 24: the surface that ran ({k_c, b_c, which, covered}; --surface)
    "$.surface",
}


def differences(expected, actual, path: str = "$") -> list[str]:
    """Every place where ``actual`` departs from ``expected``, as readable lines."""
    # bool before int: bool is an int in Python, and True must not equal 1 here.
    if isinstance(expected, bool) or isinstance(actual, bool):
        if type(expected) is not type(actual) or expected != actual:
            return [f"{path}: expected {expected!r}, got {actual!r}"]
        return []
    if isinstance(expected, float) and isinstance(actual, float):
        if math.isnan(expected) and math.isnan(actual):
            return []
        if math.isinf(expected) or math.isinf(actual):
            return [] if expected == actual else [f"{path}: expected {expected!r}, got {actual!r}"]
        if math.isclose(expected, actual, rel_tol=REL_TOL, abs_tol=ABS_TOL):
            return []
        return [f"{path}: expected {expected!r}, got {actual!r}"]
    if type(expected) is not type(actual):
        return [
            f"{path}: expected {type(expected).__name__} {expected!r}, "
            f"got {type(actual).__name__} {actual!r}"
        ]
    if isinstance(expected, dict):
        missing = [key for key in expected if key not in actual]
        extra = [
            key
            for key in actual
            if key not in expected and f"{path}.{key}" not in ADDED and key not in ADDED
        ]
        if missing or extra:
            return [f"{path}: keys missing {missing}, unexpected {extra}"]
        found: list[str] = []
        for key in expected:
            found += differences(expected[key], actual[key], f"{path}.{key}")
        return found
    if isinstance(expected, list):
        if len(expected) != len(actual):
            return [f"{path}: length {len(expected)} != {len(actual)}"]
        found = []
        for i, (e, a) in enumerate(zip(expected, actual)):
            found += differences(e, a, f"{path}[{i}]")
        return found
    if expected != actual:
        return [f"{path}: expected {expected!r}, got {actual!r}"]
    return []


def test_every_case_has_its_file_and_every_file_its_case():
    files = {path.stem for path in GOLDEN.glob("*.json")}
    assert files == set(NAMES)


@pytest.mark.parametrize("name", NAMES)
def test_golden(name: str):
    stored = json.loads((GOLDEN / f"{name}.json").read_text(encoding="utf-8"))
    assert stored["argv"] == RECORD.CASES[name], "argv changed: rerun tests/golden/record.py"
    exit_code, output = RECORD.run_case(stored["argv"])
    assert exit_code == stored["exit_code"]
    found = differences(stored["output"], output)
    assert not found, f"hforce {' '.join(stored['argv'])}:\n" + "\n".join(found[:40])


def test_the_comparison_is_as_strict_as_it_says():
    base = {"a": 1.0, "b": [1, "x", None, True], "c": 0.0}
    assert differences(base, {"a": 1.0 + 5e-10, "b": [1, "x", None, True], "c": 5e-13}) == []
    assert differences(base, {"a": 1.0 + 5e-9, "b": [1, "x", None, True], "c": 0.0})
    assert differences(base, {"a": 1.0, "b": [1, "x", None, True], "c": 1e-11})
    assert differences(base, {"a": 1.0, "b": [1.0, "x", None, True], "c": 0.0})  # int vs float
    assert differences(base, {"a": 1.0, "b": [1, "x", None, 1], "c": 0.0})  # bool vs int
    assert differences(base, {"a": 1.0, "b": [1, "y", None, True], "c": 0.0})
    assert differences(base, {"a": 1.0, "b": [1, "x", None], "c": 0.0})
    assert differences(base, {"a": 1.0, "b": [1, "x", None, True]})
    assert differences({"x": math.inf}, {"x": 1e308})
    assert differences({"x": 1, "y": 2}, {"y": 2, "x": 1}) == []  # key order is free
    assert differences({"x": math.nan}, {"x": math.nan}) == []
