"""`hforce report`'s files: ``-o -`` (stdout), ``-`` (stdin) as CONFIG or ``--sweep``, odd names.

Each test runs the real command in a subprocess, with real pipes, files and
terminals as its stdin and stdout, and checks the promise: the exit code,
what is on stdout, and exactly one line on stderr, never a traceback.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PAPER = REPO / "configs" / "paper_example.yaml"
ENV = {**os.environ, "PYTHONPATH": str(REPO), "OPENBLAS_NUM_THREADS": "1"}
SWEEP = b"sweep:\n  k_c: [10]\n"  # one Table I row: quick

pytest.importorskip("matplotlib")


def _report(*args, stdin=None, stdout=subprocess.PIPE, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "hybridforce", "report", *args],
        input=stdin, stdout=stdout, stderr=subprocess.PIPE, env=ENV, cwd=cwd or REPO, timeout=300,
    )  # fmt: skip


def _one_line(err: bytes) -> str:
    text = err.decode("utf-8", "replace")
    assert "Traceback" not in text, text
    lines = text.strip().splitlines()
    assert len(lines) == 1, text
    return lines[0]


def _is_page(html: bytes) -> str:
    text = html.decode("utf-8")  # the page is UTF-8, whatever its input's name
    assert text.startswith("<!DOCTYPE html>") and text.rstrip().endswith("</html>")
    assert "data:image/png;base64," in text  # the figures are inside it, never beside it
    return text


def test_dash_o_into_a_pipe_is_the_page_and_writes_no_other_file(tmp_path):
    r = _report(str(PAPER), "-o", "-", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    _is_page(r.stdout)
    assert _one_line(r.stderr) == "wrote report to stdout"
    assert list(tmp_path.iterdir()) == []  # no figure files beside it, no file named '-'


def test_dash_o_into_a_file_is_the_page(tmp_path):
    out = tmp_path / "page.html"
    with out.open("wb") as f:
        r = _report(str(PAPER), "-o", "-", stdout=f)
    assert r.returncode == 0, r.stderr
    _is_page(out.read_bytes())
    assert _one_line(r.stderr) == "wrote report to stdout"


def test_dash_o_on_a_terminal_is_refused_before_any_work():
    import pty

    parent, child = pty.openpty()
    try:
        r = _report(str(PAPER), "-o", "-", stdout=child)
        os.close(child)
        child = -1
        os.set_blocking(parent, False)
        try:
            shown = os.read(parent, 65536)
        except OSError:  # nothing written (EAGAIN), or the terminal closed (EIO)
            shown = b""
    finally:
        if child >= 0:
            os.close(child)
        os.close(parent)
    assert r.returncode == 2
    assert shown == b""  # no HTML on the terminal
    assert _one_line(r.stderr) == (
        "hforce: error: -o -: expected stdout redirected to a file or a pipe "
        "(the output is not text for a terminal), found a terminal"
    )


def test_dash_o_into_the_config_itself_is_refused_and_the_config_kept(tmp_path):
    cfg = tmp_path / "env.yaml"
    cfg.write_bytes(PAPER.read_bytes())
    with cfg.open("ab") as f:  # stdout is the input file (appended to, not truncated)
        r = _report(str(cfg), "-o", "-", stdout=f)
    assert r.returncode == 2
    assert "expected a file other than an input" in _one_line(r.stderr)
    assert cfg.read_bytes() == PAPER.read_bytes()


def test_a_config_on_stdin_is_read_once_and_hashed_as_read(tmp_path):
    text = PAPER.read_bytes()
    out = tmp_path / "r.html"
    r = _report("-", "-o", str(out), stdin=text)
    assert r.returncode == 0, r.stderr
    page = _is_page(out.read_bytes())
    assert "sha256:" + hashlib.sha256(text).hexdigest() in page
    assert "<code>/dev/stdin</code>" in page
    named = _report(str(PAPER), "-o", "-")
    assert named.returncode == 0, named.stderr
    # the same design from the pipe as from the file (the same numbers in its tables)
    strip = lambda s: s.split("<h2>", 1)[1]  # noqa: E731 - after the header (name, hash, command)
    assert strip(page) == strip(named.stdout.decode("utf-8"))


def test_a_bad_config_on_stdin_is_one_line_exit_2(tmp_path):
    bad = PAPER.read_bytes().replace(b"k_c: 10.0", b"k_c: -1")  # one problem, on line 9
    r = _report("-", "-o", str(tmp_path / "r.html"), stdin=bad)
    assert r.returncode == 2
    assert _one_line(r.stderr).startswith("hforce: error: /dev/stdin:9: environment.k_c: expected")
    assert not (tmp_path / "r.html").exists()


def test_a_sweep_file_on_stdin_adds_table_i(tmp_path):
    out = tmp_path / "r.html"
    r = _report("-o", str(out), "--sweep", "-", stdin=SWEEP)
    assert r.returncode in (0, 1), r.stderr
    assert "Table I, regenerated" in _is_page(out.read_bytes())


def test_both_inputs_on_stdin_is_one_line_exit_2(tmp_path):
    r = _report("-", "--sweep", "-", "-o", str(tmp_path / "r.html"), stdin=PAPER.read_bytes())
    assert r.returncode == 2
    assert _one_line(r.stderr) == (
        "hforce: error: --sweep -: expected at most one input read from stdin, "
        "found CONFIG - too (stdin can be read only once)"
    )
    assert list(tmp_path.iterdir()) == []


@pytest.mark.skipif(sys.platform == "darwin", reason="macOS file names must be UTF-8")
def test_a_config_whose_name_is_not_utf8_is_reported_with_a_safe_name(tmp_path):
    name = os.path.join(os.fsencode(tmp_path), b"caf\xe9 <b>.yaml")
    with open(name, "wb") as f:
        f.write(PAPER.read_bytes())
    out = tmp_path / "r.html"
    r = subprocess.run(
        [os.fsencode(sys.executable), b"-m", b"hybridforce", b"report", name, b"-o", os.fsencode(out)],
        capture_output=True, env=ENV, cwd=REPO, timeout=300,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    page = _is_page(out.read_bytes())
    assert "caf\ufffd &lt;b&gt;.yaml</title>" in page  # the byte replaced, the name escaped
    assert "<b>.yaml" not in page
    assert "\udce9" not in page
