"""`hforce report`: one self-contained HTML page, checked in a real headless browser (Debian's chromium)."""

from __future__ import annotations

import base64
import io
import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest
from typer.testing import CliRunner

from hybridforce.cli.app import app

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def page(tmp_path_factory) -> tuple[Path, str]:
    out = tmp_path_factory.mktemp("report") / "report.html"
    r = CliRunner().invoke(
        app, ["report", str(REPO / "configs/robot_foam.yaml"), "-o", str(out), "--basin"]
    )
    assert r.exit_code in (0, 1), r.output
    return out, out.read_text(encoding="utf-8")


def test_the_page_is_self_contained(page):
    _, text = page
    assert not re.search(r"""(src|href)\s*=\s*["'](https?:|//)""", text), "an external reference"
    assert "<link" not in text and "@import" not in text
    srcs = re.findall(r'<img[^>]*src="([^"]+)"', text)
    assert len(srcs) >= 2 and all(s.startswith("data:image/png;base64,") for s in srcs)


def test_every_image_decodes_with_a_non_zero_size(page):
    from PIL import Image

    _, text = page
    for src in re.findall(r'<img[^>]*src="data:image/png;base64,([^"]+)"', text):
        im = Image.open(io.BytesIO(base64.b64decode(src)))
        assert im.size[0] > 100 and im.size[1] > 100


def test_the_header_makes_the_report_reproducible(page):
    from hybridforce import __version__

    _, text = page
    assert f"hybridforce {__version__}" in text and "sha256:" in text and "hforce" in text


def test_every_verdict_of_design_json_appears_in_the_page(page):
    _, text = page
    r = CliRunner().invoke(app, ["design", str(REPO / "configs/robot_foam.yaml"), "--json"])
    doc = json.loads(r.output)
    import html

    plain = html.unescape(re.sub(r"<[^>]+>", " ", text))
    for c in doc["checks"]:
        if c["name"].startswith("robot:"):
            continue  # design's robot checks appear in the page's verification section
        row = re.search(re.escape(c["name"]) + r"\s+(PASS|FAIL)", plain)
        assert row and row.group(1) == ("PASS" if c["passed"] else "FAIL"), c["name"]


def test_a_report_needs_an_output_file():
    r = CliRunner().invoke(app, ["report"])
    assert r.exit_code == 2


@pytest.mark.skipif(
    CHROMIUM is None, reason="Debian's chromium is not installed (.ci/run installs it)"
)
def test_the_page_renders_in_chromium_without_console_errors(page, tmp_path):
    path, _ = page
    url = path.as_uri()
    base = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars"]
    dom = subprocess.run(
        [*base, "--virtual-time-budget=5000", "--enable-logging=stderr", "--v=0", "--dump-dom", url],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert dom.returncode == 0, dom.stderr[-2000:]
    console = [ln for ln in dom.stderr.splitlines() if "CONSOLE" in ln or "Uncaught" in ln]
    assert not console, console
    m = re.search(r'data-images="(\d+)/(\d+)"', dom.stdout)
    assert m and m.group(1) == m.group(2) and int(m.group(2)) >= 2, "an image did not decode"
    shot = tmp_path / "shot.png"
    r = subprocess.run(
        [*base, "--window-size=1280,2400", f"--screenshot={shot}", url],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert r.returncode == 0 and shot.exists(), r.stderr[-2000:]
    from PIL import Image

    im = Image.open(shot).convert("L")
    assert im.size[0] == 1280
    lo, hi = im.getextrema()
    assert hi - lo > 100, "the screenshot is blank"
    import numpy as np

    dark = int((np.asarray(im) < 128).sum())
    assert dark > 0.002 * im.size[0] * im.size[1], "almost nothing drawn"


@pytest.mark.skipif(
    CHROMIUM is None, reason="Debian's chromium is not installed (.ci/run installs it)"
)
@pytest.mark.parametrize("width", [420, 1280])
def test_nothing_overflows_the_page(page, width, tmp_path):
    """At a phone's 420 px and a laptop's 1280 px, tables scroll in their own box: the page does not."""
    path, _ = page
    dom = subprocess.run(
        [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
         f"--user-data-dir={tmp_path / 'profile'}", f"--window-size={width},2000",
         "--virtual-time-budget=5000", "--dump-dom", path.as_uri()],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert dom.returncode == 0, dom.stderr[-2000:]
    m = re.search(r'data-overflow="(\w+)"', dom.stdout)
    assert m, "the page's script did not run"
    assert m.group(1) == "no", f"the page overflows {width} px"


def test_the_report_is_the_cli(page):
    """The Fig. 7 run is the run 'hforce simulate FILE' makes: the robot's sampled loop, same numbers."""
    _, html = page
    r = CliRunner().invoke(app, ["simulate", str(REPO / "configs/robot_foam.yaml"), "--json"])
    sim = json.loads(r.stdout)
    assert sim["method"] == "sampled"
    assert "sampled loop at 500 Hz" in html
    from hybridforce.output.formats import fmt

    assert fmt(sim["impact_velocity"], 6) in html and fmt(sim["peak_force"], 6) in html
    assert "outside the certified set" in html  # (-1, 0) is beyond d_cert = 0.9 mm: said so
    # one check table (the verification's, which holds the design's checks)
    assert html.count("<th>check</th>") == 1
    assert "<meta name='viewport'" in html and "display:table-header-group" in html
    assert '{"kind"' not in html  # the robot with units, not raw JSON


# ---------------------------------------------------------------------------
# a box of surfaces: its own section (issue 24)


@pytest.fixture(scope="module")
def box_page(tmp_path_factory) -> tuple[Path, str, Path]:
    import yaml

    tmp = tmp_path_factory.mktemp("box_report")
    src = tmp / "box.yaml"
    src.write_text(
        yaml.safe_dump(
            {"environment": {"k_c": [5.0, 50.0], "b_c": [0.2, 0.4]}, "setpoint": {"f_c_d": 5.0}}
        )
    )
    out = tmp / "box.html"
    r = CliRunner().invoke(app, ["report", str(src), "-o", str(out), "--surface", "worst"])
    assert r.exit_code == 0, r.output
    return out, out.read_text(encoding="utf-8"), src


def _plain(text: str) -> str:
    import html

    return html.unescape(re.sub(r"<[^>]+>", " ", text))


def test_a_box_report_has_its_coverage_map_and_every_checks_coverage(box_page):
    from hybridforce.config.load import load_config
    from hybridforce.studies.verify_box import verify_box

    _, text, src = box_page
    assert "<h2>The box of surfaces</h2>" in text
    assert 'alt="coverage map of the box: worst margin per surface"' in text
    rb = verify_box(load_config(src), impacts=51, starts=51, random=10)
    plain = _plain(text)
    section = plain[plain.index("The box of surfaces") : plain.index("Checks and verification")]
    for c in rb.checks:  # one row per check of the box's verification, with its count
        assert re.search(re.escape(c.name) + r"\s+PASS\s+35 / 35", section), c.name
    assert "worst margin" in section and "where it is worst" in section


def test_a_box_report_runs_and_verifies_the_box_controller_on_the_surface_asked_for(box_page):
    from hybridforce.config.load import load_config
    from hybridforce.output.formats import fmt
    from hybridforce.synthesis.robust import robust_design, worst_surface

    _, text, src = box_page
    r = robust_design(load_config(src))
    k, b, _ = worst_surface(r)
    plain = _plain(text)
    assert re.search(r"surface run\s+the box's worst surface", plain)
    design_part = plain[plain.index("Design (Section V)") : plain.index("The Fig. 7 run")]
    for key in ("gamma1", "gamma2", "x1_d"):  # the box's controller, not the surface's own design
        assert fmt(r.controller[key], 6) in design_part, key
    env = plain[plain.index("Environment and robot") : plain.index("Design (Section V)")]
    assert f"{fmt(k, 6)} N/mm" in env and f"{fmt(b, 6)} N s/mm" in env


def test_a_one_surface_report_has_no_box_section(page):
    _, text = page
    assert "The box of surfaces" not in text and "coverage map" not in text


@pytest.mark.skipif(
    CHROMIUM is None, reason="Debian's chromium is not installed (.ci/run installs it)"
)
def test_the_box_report_does_not_overflow_a_phone(box_page, tmp_path):
    path, _, _ = box_page
    dom = subprocess.run(
        [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
         f"--user-data-dir={tmp_path / 'profile'}", "--window-size=420,2000",
         "--virtual-time-budget=5000", "--dump-dom", path.as_uri()],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert dom.returncode == 0, dom.stderr[-2000:]
    assert 'data-overflow="no"' in dom.stdout
    m = re.search(r'data-images="(\d+)/(\d+)"', dom.stdout)
    assert m and m.group(1) == m.group(2) and int(m.group(2)) >= 2


def test_a_box_report_on_a_surface_outside_it_says_so_and_fails(tmp_path):
    """k_c = 80 lies outside [5, 50]: the report says the certificate does not cover it, and the
    box's controller fails its checks there (exit 1); its warnings do not claim the design passes."""
    out = tmp_path / "out.html"
    r = CliRunner().invoke(
        app, ["report", str(REPO / "tests/data/box.yaml"), "-o", str(out), "--surface", "80,0.3"]
    )
    assert r.exit_code == 1, r.output
    plain = _plain(out.read_text(encoding="utf-8"))
    assert re.search(r"surface run\s+the surface given by --surface \(NOT covered", plain)
    assert "the box's certificate does not cover it" in plain
    assert "the design passes, but" not in plain
