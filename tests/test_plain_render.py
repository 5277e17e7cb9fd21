"""Off a terminal the tables are written without rich, and the bytes are rich's.

:meth:`hybridforce.output.terminal.FitTable.plain_text` renders a plain table itself and
:class:`hybridforce.cli.console.PlainStdout` prints it, so that ``hforce design`` need
not import rich's console. The promise: wherever ``plain_text`` answers, its text
is exactly what rich writes on the console ``hforce`` uses off a terminal
(``Console(highlight=False, width=200, no_color=True, emoji=False)``), and
where it cannot be sure it declines (None) and rich prints. Each command's
output is compared with its output through rich (``TTY_COMPATIBLE=0``: rich
decides "not a terminal" itself, so the fast path is off).
"""

from __future__ import annotations

import io
import os
import string
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st
from rich.console import Console
from rich.text import Text
from typer.testing import CliRunner

from hybridforce.cli import console
from hybridforce.cli.app import app
from hybridforce.output import tables as report
from hybridforce.output import terminal

REPO = Path(__file__).resolve().parents[1]
WIDTH = 200


def _rich(*tables) -> str:
    """What rich writes for ``tables`` on hforce's console off a terminal."""
    buf = io.StringIO()
    console = Console(file=buf, highlight=False, width=WIDTH, no_color=True, emoji=False)
    for t in tables:
        console.print(t)
    return buf.getvalue()


def _table_width(t: terminal.FitTable) -> int:
    """The width a table that fits takes, from its strings: each column as wide as its longest."""
    cols = []
    for i, c in enumerate(t.columns):
        cells = [r[i] for r in t.rows] + ([c] if t.header else [])
        cols.append(max([1] + [len(s) for s in cells]))
    return 1 + sum(w + 3 for w in cols)


# ---------------------------------------------------------------------------
# the renderer against rich, table by table

ASCII = string.ascii_letters + string.digits + " .,:;()+-*/=<>%'_|#&^~!?{}$@`\"]"
words = st.text(ASCII, max_size=12) | st.text(string.ascii_lowercase, min_size=21, max_size=45)
numbers = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**9), 10**9),
    st.floats(allow_nan=True, allow_infinity=True),
)


@st.composite
def ascii_tables(draw, max_cols=6):
    """Tables within the fast path: printable ASCII (no '[' or '\\' in a title), header or not."""
    n = draw(st.integers(1, max_cols))
    header = draw(st.booleans())
    columns = draw(st.lists(words, min_size=n, max_size=n))
    cell = words | numbers
    rows = draw(
        st.lists(st.lists(cell, min_size=n, max_size=n), min_size=0 if header else 1, max_size=6)
    )
    title = draw(st.text(ASCII, max_size=40))
    notes = draw(
        st.lists(
            st.text(ASCII, max_size=60) | st.text(ASCII, min_size=180, max_size=196), max_size=3
        )
    )
    nowrap = draw(st.sets(st.integers(0, n - 1)))
    return terminal.table(
        title, columns, rows, plain=True, header=header, notes=notes, nowrap=nowrap
    )


@given(ascii_tables())
def test_plain_text_is_riches_output(t) -> None:
    out = t.plain_text(WIDTH)
    if _table_width(t) <= WIDTH and len(t.title) <= _table_width(t):
        assert out is not None  # in the fast path's domain it answers...
    if out is not None:
        assert out == _rich(t)  # ...and whenever it answers, with rich's very characters


anything = st.text(max_size=30) | st.text(string.printable, max_size=30) | words
unusual = st.one_of(
    anything,
    st.sampled_from(
        ["[bold]x[/bold]", "a [red]b", "\\[x]", "[1] x", "x [-1, 2]", "é", "a\tb", "a\nb"]
    ),
    st.text(string.ascii_lowercase + " ", min_size=150, max_size=260),
)


@st.composite
def any_tables(draw):
    """Anything a caller may pass: any text, markup, tabs, newlines, tables too wide to fit, splits."""
    n = draw(st.integers(1, 16))
    header = draw(st.booleans())
    columns = draw(st.lists(unusual, min_size=n, max_size=n))
    rows = draw(st.lists(st.lists(unusual | numbers, min_size=n, max_size=n), max_size=4))
    title = draw(unusual)
    notes = draw(st.lists(unusual, max_size=2))
    return terminal.table(title, columns, rows, plain=True, header=header, notes=notes)


@given(any_tables())
def test_plain_text_answers_only_with_riches_output(t) -> None:
    out = t.plain_text(WIDTH)
    if out is not None:
        assert out == _rich(t)


def test_a_split_table_in_the_fast_path() -> None:
    """Twenty columns that need two tables, each at its natural width."""
    cols = [f"c {i}" for i in range(20)]
    rows = [[f"{1000 + i * j:g}.5 mm" for j in range(20)] for i in range(4)]
    t = terminal.table("study: twenty columns", cols, rows, plain=True, notes=["one note"])
    out = t.plain_text(WIDTH)
    assert out is not None and "study (continued)" in out
    assert out == _rich(t)


@pytest.mark.parametrize(
    "title", ["x in [-1.5, 2] mm", "[1] and [2]", "a ] b [", "TITLE [A]"], ids=repr
)
def test_brackets_that_are_not_markup_stay_on_the_fast_path(title: str) -> None:
    t = terminal.table(title, ["a", "b"], [["a cell", "another cell"]], plain=True)
    out = t.plain_text(WIDTH)
    assert out is not None and out.startswith(title)
    assert out == _rich(t)


# Each reason to decline, with a table that has it; rich prints these.
DECLINED = {
    "wider than 200": terminal.table("wide", ["a", "b"], [["x" * 120, "y" * 120]], plain=True),
    "wraps a long text column": terminal.table(
        "wrap", ["k", "v"], [["k", " ".join(["word"] * 60)]], plain=True
    ),
    "a rich cell": terminal.table("styled", ["a"], [[Text("red", style="red")]], plain=True),
    "a verdict with colour": terminal.table(
        "verdict", ["a"], [[terminal.verdict_cell(True, plain=False)]], plain=True
    ),
    "markup in the title": terminal.table("a [bold]b[/bold]", ["a"], [["1"]], plain=True),
    "an escaped bracket in the title": terminal.table("a \\[b] c", ["a"], [["1"]], plain=True),
    "a title longer than the table": terminal.table("t" * 30, ["a"], [["1"]], plain=True),
    "a note longer than the console": terminal.table("n", ["a"], [["1"]], True, notes=["x" * 200]),
    "not ASCII": terminal.table("mu", ["a"], [["5 µm"]], plain=True),
    "a newline in a cell": terminal.table("nl", ["a"], [["1\n2"]], plain=True),
    "a tab in a header": terminal.table("tab", ["a\tb"], [["1"]], plain=True),
    "not plain (a terminal's box)": terminal.table("box", ["a"], [["1"]], plain=False),
    "no header and no rows": terminal.table("empty", ["a"], [], plain=True, header=False),
    "no columns": terminal.table("none", [], [], plain=True),
}


@pytest.mark.parametrize("name", list(DECLINED))
def test_declines_where_identity_is_not_certain(name: str, capsys) -> None:
    t = DECLINED[name]
    assert t.plain_text(WIDTH) is None
    if not t.columns:
        return  # rich's own renderer cannot lay out a table without columns either
    console.PlainStdout().print(t)  # the fallback: rich prints it, to the same stdout
    assert capsys.readouterr().out == _rich(t)


def test_the_fallback_is_taken_for_a_table_wider_than_200(capsys, monkeypatch) -> None:
    """PlainStdout prints a table that plain_text declines through rich's console."""
    made = []
    real = console.plain_console
    monkeypatch.setattr(console, "plain_console", lambda: made.append(1) or real())
    out = console.PlainStdout()
    narrow = terminal.table("narrow", ["a"], [["a cell"]], plain=True)
    out.print(narrow)
    assert made == []  # the fast path: no rich console
    wide = DECLINED["wider than 200"]
    out.print(wide)
    out.print(narrow)
    assert made == [1]  # rich's console, made once
    text = capsys.readouterr().out
    assert text == _rich(narrow, wide, narrow)
    assert max(len(line) for line in text.splitlines()) <= WIDTH


def test_plain_stdout_is_not_a_terminal() -> None:
    assert console.PlainStdout().is_terminal is False


# ---------------------------------------------------------------------------
# rich's terminal test, replayed: stdout() off a terminal is PlainStdout only when rich agrees


class _Stream(io.StringIO):
    def __init__(self, tty):
        super().__init__()
        self._tty = tty

    def isatty(self):
        if isinstance(self._tty, Exception):
            raise self._tty
        return self._tty


@pytest.mark.parametrize(
    "tty, env, plain",
    [
        (False, {}, True),
        (True, {}, False),
        (False, {"FORCE_COLOR": "1"}, False),
        (False, {"FORCE_COLOR": ""}, False),
        (False, {"TTY_COMPATIBLE": "1"}, False),
        (False, {"TTY_COMPATIBLE": "0"}, False),
        (ValueError("closed"), {}, False),
    ],
)
def test_stdout_is_plain_only_when_certainly_not_a_terminal(monkeypatch, tty, env, plain) -> None:
    for k in ("FORCE_COLOR", "TTY_COMPATIBLE"):
        monkeypatch.delenv(k, raising=False)
    for k, v in env.items():
        monkeypatch.setenv(k, v)
    monkeypatch.setattr(sys, "stdout", _Stream(tty))
    out = console.stdout()
    assert isinstance(out, console.PlainStdout) is plain
    if plain:  # rich, asked the same, says not a terminal
        assert not Console(highlight=False).is_terminal


def test_stdout_without_isatty_asks_rich(monkeypatch) -> None:
    class NoIsatty:
        def write(self, s):
            return len(s)

        def flush(self):
            pass

    monkeypatch.setattr(sys, "stdout", NoIsatty())
    assert not isinstance(console.stdout(), console.PlainStdout)


# ---------------------------------------------------------------------------
# every command that prints tables: the same bytes with and without the fast path

COMMANDS = {
    "design": ["design"],
    "design printed": ["design", "configs/paper_printed.yaml"],
    "design stiff": ["design", "configs/stiff.yaml"],
    "design robot": ["design", "configs/robot_foam.yaml"],
    "design box": ["design", "tests/data/box.yaml"],
    "simulate": ["simulate"],
    "verify": ["verify", "configs/paper_printed.yaml", "--impacts", "11", "--starts", "11"],
    "verify box": ["verify", "tests/data/box.yaml", "--impacts", "3", "--starts", "3"],
    "sweep": ["sweep", "--kc", "10,50"],
    "sweep fixed": ["sweep", "--kc", "10,50", "--design", "configs/paper_example.yaml"],
    "noise": ["noise", "--runs", "5", "--t-max", "2"],
    "basin": ["basin", "--law", "both", "--grid", "6"],
}
# the commands whose every table the fast path writes (the others: some or none, rich the rest)
ALL_FAST = {"design", "design printed", "design stiff", "design robot", "design box", "simulate"}


def _invoke(monkeypatch, argv, fast: bool) -> tuple[str, int, list[bool]]:
    """stdout, exit code and, per table printed, whether plain_text answered."""
    answered = []
    real = terminal.FitTable.plain_text

    def spy(self, max_width=200):
        out = real(self, max_width)
        answered.append(out is not None)
        return out

    monkeypatch.setattr(terminal.FitTable, "plain_text", spy)
    monkeypatch.delenv("FORCE_COLOR", raising=False)
    if fast:
        monkeypatch.delenv("TTY_COMPATIBLE", raising=False)
    else:
        monkeypatch.setenv("TTY_COMPATIBLE", "0")  # rich: not a terminal; the fast path: off
    r = CliRunner().invoke(app, argv)
    monkeypatch.undo()
    assert r.exception is None or isinstance(r.exception, SystemExit), r.output
    return r.stdout, r.exit_code, answered


@pytest.mark.parametrize("name", list(COMMANDS))
def test_command_output_is_riches(monkeypatch, name: str) -> None:
    argv = COMMANDS[name]
    fast, code, answered = _invoke(monkeypatch, argv, fast=True)
    slow, slow_code, slow_answered = _invoke(monkeypatch, argv, fast=False)
    assert slow_answered == []  # through rich only
    assert answered  # the tables went through PlainStdout
    assert fast.encode() == slow.encode()
    assert code == slow_code
    assert "|" in fast and "+--" in fast  # tables were printed
    if name in ALL_FAST:
        assert all(answered), answered


def test_design_output_is_riches_rendering_of_design_tables(monkeypatch) -> None:
    """A subprocess's stdout (a pipe) against rich printing report.design_tables of design()."""
    from hybridforce.config.load import load_config
    from hybridforce.synthesis.design import design

    monkeypatch.chdir(REPO)  # the design's source is the path as given
    env = {**os.environ, "PYTHONPATH": str(REPO), "OPENBLAS_NUM_THREADS": "1"}
    for k in ("FORCE_COLOR", "TTY_COMPATIBLE"):
        env.pop(k, None)
    for path in ("configs/paper_example.yaml", "configs/paper_printed.yaml"):
        proc = subprocess.run(
            [sys.executable, "-m", "hybridforce", "design", path],
            capture_output=True, cwd=REPO, env=env, timeout=60,
        )  # fmt: skip
        d = design(load_config(Path(path)))
        assert proc.stdout == _rich(*report.design_tables(d, plain=True)).encode(), path
