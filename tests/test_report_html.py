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
