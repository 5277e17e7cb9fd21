"""Terminal tables at 80, 120 and 200 columns: every number and verdict stays intact.

Each command runs once with ``--json`` and once per width with its table output; every
number of the JSON that the table prints (formatted as the table formats it) must appear
unbroken at every width at least as often as at 200 columns, and the fields each table is about
must appear at all. PASS/FAIL verdicts are counted against the JSON checks.
"""

from __future__ import annotations

import json
import re

import pytest
from rich.console import Console
from typer.testing import CliRunner

from hybridforce.cli import console
from hybridforce.cli.app import app
from hybridforce.output import formats
from hybridforce.output import tables as report

WIDTHS = (80, 120, 200)

COMMANDS = {
    "design": ["design"],
    "verify": ["verify", "configs/paper_printed.yaml", "--impacts", "11", "--starts", "11"],
    "simulate": ["simulate"],
    "sweep": ["sweep", "--kc", "10,50"],
    "noise": ["noise", "--runs", "5", "--t-max", "2"],
    "basin": ["basin", "--law", "both", "--grid", "6"],
}


def _invoke(monkeypatch, argv, width=None) -> str:
    if width is not None:
        monkeypatch.setattr(
            console,
            "stdout",
            lambda: Console(highlight=False, width=width, no_color=True, emoji=False),
        )
    r = CliRunner().invoke(app, argv + (["--json"] if width is None else []))
    assert r.exception is None or isinstance(r.exception, SystemExit), r.output
    return r.stdout


@pytest.fixture(scope="module")
def outputs():
    """{command: (json document, {width: text})}."""
    mp = pytest.MonkeyPatch()
    try:
        out = {}
        for name, argv in COMMANDS.items():
            doc = json.loads(_invoke(mp, argv))
            out[name] = (doc, {w: _invoke(mp, argv, w) for w in WIDTHS})
        return out
    finally:
        mp.undo()


def _numbers(obj):
    if isinstance(obj, dict):
        for v in obj.values():
            yield from _numbers(v)
    elif isinstance(obj, list):
        for v in obj:
            yield from _numbers(v)
    elif isinstance(obj, (int, float)) and not isinstance(obj, bool):
        yield obj


def _count(token: str, text: str) -> int:
    return len(re.findall(r"(?<![\w.])" + re.escape(token) + r"(?![\w.])", text))


def _tokens(doc) -> set[str]:
    return {formats.fmt(x, d) for x in _numbers(doc) for d in (3, 4, 5, 6)}


def _noise(v) -> bool:
    """A check value that is zero to rounding (every check scale here is >= 1e-3)."""
    return v is not None and abs(v) < 1e-15


def _required(name: str, doc) -> list[str]:
    """The numbers each table exists to show, as it formats them."""
    if name in ("design", "verify"):  # rounding noise prints as 0 (test below), the rest intact
        return [formats.fmt(c["value"], 6) for c in doc["checks"] if not _noise(c["value"])]
    if name == "noise":
        keys = ("sigma", "runs", "bounce_rate", "switches_mean", "switches_max")
        keys += ("force_error_mean", "force_error_sd", "peak_force_max", "impact_velocity_max")
        keys += ("false_detection_runs", "false_detections_mean", "impacts_above_x2_star")
        return [formats.fmt(r[k]) for r in doc["results"] for k in keys]
    if name == "basin":
        keys = ("no_bounce_fraction", "success_fraction", "certified_fraction")
        return [formats.fmt(r[k]) for r in doc["by_law"].values() for k in keys]
    if name == "sweep":
        out = []
        for r in doc["rows"]:
            out += [formats.fmt(r["x1_d"], 5), formats.fmt(r["x2_star"], 5)]
            out += [formats.fmt(r[k]) for k in ("k_c", "gamma1", "gamma2", "hcl_certified")]
            out += [formats.fmt(r[k]) for k in ("hcl_simulated", "disc_simulated")]
        return out
    if name == "simulate":
        return [formats.fmt(doc[k]) for k in ("impact_velocity", "peak_penetration", "peak_force")]
    raise AssertionError(name)


@pytest.mark.parametrize("name", list(COMMANDS))
@pytest.mark.parametrize("width", WIDTHS)
def test_numbers_and_verdicts_intact(outputs, name: str, width: int) -> None:
    doc, texts = outputs[name]
    text, wide = texts[width], texts[200]
    assert max(len(line) for line in text.splitlines()) <= width
    for tok in _required(name, doc):
        assert _count(tok, text) >= 1, (name, width, tok)
    for tok in _tokens(doc):
        # a split table repeats its first column, so narrower may show more, never fewer
        assert _count(tok, text) >= _count(tok, wide), (name, width, tok)
    if "checks" in doc:
        passed = sum(c["passed"] for c in doc["checks"])
        assert _count("PASS", text) == passed
        assert _count("FAIL", text) == len(doc["checks"]) - passed


def test_check_details_go_below_the_table(outputs) -> None:
    doc, texts = outputs["verify"]
    details = [c["detail"] for c in doc["checks"] if c["detail"]]
    text = texts[200]
    table_end = text.rindex("+\n")
    for k, detail in enumerate(details, 1):
        i = text.index(f"\n[{k}] ") + 1
        assert i > table_end
        assert detail.split()[0] in text[i:]
        assert " ".join(text[i:].split()).startswith(" ".join(f"[{k}] {detail}".split()))


def test_sweep_negative_frontiers_as_ratios(outputs) -> None:
    _, texts = outputs["sweep"]
    text = texts[200]
    assert re.search(r"\(\d[\d.]*x (closer|farther)\)", text)
    assert not re.search(r"-\d[\d.]* \([+-]\d+%\)\*?\s*\|\s*-\d[\d.]* \([+-]\d+%\)", text)


def test_simulate_wording_and_rounding_noise(outputs) -> None:
    doc, texts = outputs["simulate"]
    text = texts[200]
    assert "after 1 jumps" not in text and "after 1 jump" in text
    assert "x2* = " in text
    assert "2.77556e-16" not in text
    assert doc["message"].endswith("after 1 jumps")  # the JSON keeps its wording


@pytest.mark.parametrize(
    "argv", [["design"], ["verify", "--impacts", "3", "--starts", "3"]], ids=["design", "verify"]
)
def test_check_tables_show_rounding_noise_as_zero(monkeypatch, argv) -> None:
    doc = json.loads(_invoke(monkeypatch, argv))
    noisy = [c for c in doc["checks"] if c["value"] and _noise(c["value"])]
    assert noisy  # the JSON keeps the raw residuals (eq. (9), min x1 over L_VF(r_max))
    for width in (80, 200):
        text = _invoke(monkeypatch, argv, width)
        for c in noisy:
            assert formats.fmt(c["value"], 6) not in text, (width, c["name"])
    rows = [line for line in text.splitlines() if any(c["name"] in line for c in noisy)]
    assert len(rows) == len(noisy) and all(re.search(r"\|\s*0\s*\|", r) for r in rows), rows


def test_rounding_noise_rule_is_relative_to_the_check_scale() -> None:
    from hybridforce.synthesis.checks import Check
    from hybridforce.synthesis.robust import RobustCheck

    assert report.check_value(Check("c", True, -8.9e-16, "", scale=0.5)) == 0.0
    assert report.check_value(Check("c", True, -8.9e-16, "", scale=1e-6)) == -8.9e-16
    assert report.check_value(Check("c", True, 2e-17, "")) == 2e-17  # no scale: shown as is
    assert report.check_value(Check("c", False, None, "")) is None
    worst = {"k_c": 5.0, "b_c": 0.3, "value": 8.5e-18}
    from hybridforce.output.robust import worst_value

    assert worst_value(RobustCheck("c", True, "grid:25", worst, scale=1.0)) == 0.0
    assert "scale" not in RobustCheck("c", True, "grid:25", worst, scale=1.0).to_dict()


def test_a_noise_tables_continuations_repeat_law_and_sigma():
    """At 80 columns the noise table splits; every part keeps the columns that identify a row."""
    import io

    from rich.console import Console

    from hybridforce import design, load_config
    from hybridforce.output import tables
    from hybridforce.studies.noise import noise_study

    d = design(load_config(None))
    res = noise_study(d.loop_params(), (0.0, 1.0), ("hybrid", "disc"), runs=2, t_max=0.5)
    buf = io.StringIO()
    Console(file=buf, width=80, no_color=True, highlight=False).print(
        tables.noise_table(res, "noise", plain=True)
    )
    parts = buf.getvalue().split("(continued)")
    assert len(parts) >= 2
    for part in parts:
        assert "law" in part and "sigma" in part
