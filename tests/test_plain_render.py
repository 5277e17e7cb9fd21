"""Off a terminal the tables are written without rich, and the bytes are rich's.

:meth:`hybridforce.output.terminal.FitTable.plain_text` renders a plain table itself and
:class:`hybridforce.cli.console.PlainStdout` prints it, so that ``hforce design`` need
not import rich's console. Off a terminal the width is ``COLUMNS`` if it is a positive
integer, else 100 (:func:`hybridforce.cli.console.plain_width`). The promises:

- wherever every part of a table fits the width at its columns' minimum widths,
  ``plain_text`` is exactly what rich writes on the console ``hforce`` uses off a
  terminal (``Console(highlight=False, width=W, no_color=True, emoji=False)``):
  the same continuation tables, repeating the ``keys`` columns, the same wrapping;
- every line fits the width, except the lines of a part made of the keys and one
  unit (a column, or columns kept ``together``) that cannot fit even at its
  minimum widths: such a part is written whole, where rich would crop it;
- the cells printed are the table's cells, each in its row and column;
- a value stays beside its admissible range (design's and the checks' tables);
- rich prints only what cannot be matched with certainty (a rich cell, text
  other than printable ASCII, markup in a title).

Each command's output is compared with its output through rich (``TTY_COMPATIBLE=0``:
rich decides "not a terminal" itself, so the fast path is off) at 80, 100 and 200
columns.
"""

from __future__ import annotations

import functools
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
WIDTH = 100  # off a terminal, without COLUMNS
WIDTHS = st.integers(40, 240)


def _rich(*tables, width: int = WIDTH) -> str:
    """What rich writes for ``tables`` on hforce's console off a terminal, ``width`` wide."""
    buf = io.StringIO()
    console = Console(file=buf, highlight=False, width=width, no_color=True, emoji=False)
    for t in tables:
        console.print(t)
    return buf.getvalue()


def _minimum(t: terminal.FitTable, i: int) -> int:
    """Column i's narrowest width that breaks no word: a column with a cell over 20
    characters (not ``nowrap``) wraps at spaces (its longest word), any other keeps
    its cells whole (its longest cell); a heading wraps at its spaces."""
    cells = [r[i] for r in t.rows]
    words = [w for x in cells + ([t.columns[i]] if t.header else []) for w in x.split()]
    longest_word = max([len(w) for w in words] or [1])
    if i not in t.nowrap and any(len(x) > 20 for x in cells):
        return longest_word
    return max([len(x) for x in cells] + [longest_word, 1])


def _units(t: terminal.FitTable) -> list[list[int]]:
    """The columns after the keys, grouped as a split must keep them (``together``)."""
    together = {i: k for k, g in enumerate(t.together) for i in g}
    units: list[list[int]] = []
    for i in range(t.keys, len(t.columns)):
        if units and i in together and together.get(units[-1][-1]) == together[i]:
            units[-1].append(i)
        else:
            units.append([i])
    return units


def _part_minimum(t: terminal.FitTable, unit: list[int]) -> int:
    """The narrowest table of the keys and ``unit`` (borders and padding included)."""
    return 1 + sum(_minimum(t, i) + 3 for i in [*range(t.keys), *unit])


def _unsplittable(t: terminal.FitTable, width: int) -> list[list[int]]:
    """The units (the keys alone, for a table of keys only) that cannot fit beside the keys."""
    return [u for u in _units(t) or [[]] if _part_minimum(t, u) > width]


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
    keys = draw(st.integers(1, 3))
    together = []
    if n >= 3 and draw(st.booleans()):
        start = draw(st.integers(1, n - 2))
        together.append(range(start, draw(st.integers(start + 1, n - 1)) + 1))
    keys = min(keys, min([g[0] for g in together] or [n]))
    return terminal.table(
        title, columns, rows, True, header, notes, nowrap, keys=keys, together=together
    )


@given(ascii_tables(max_cols=10), WIDTHS)
def test_plain_text_is_riches_output(t, width) -> None:
    """Printable ASCII always takes the fast path; where rich need crop nothing, its bytes are rich's."""
    out = t.plain_text(width)
    assert out is not None
    if "[" in t.title or "\\" in t.title:
        return  # rich reads a title as markup: see test_brackets_that_are_not_markup...
    if not _unsplittable(t, width):
        assert out == _rich(t, width=width)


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


@given(any_tables(), WIDTHS)
def test_plain_text_answers_only_with_riches_output(t, width) -> None:
    out = t.plain_text(width)
    if out is not None and not _unsplittable(t, width):
        assert out == _rich(t, width=width)


@pytest.mark.parametrize("width", [100, 200])
def test_a_split_table_in_the_fast_path(width: int) -> None:
    """Twenty columns that need several tables, each at its natural width."""
    cols = [f"c {i}" for i in range(20)]
    rows = [[f"{1000 + i * j:g}.5 mm" for j in range(20)] for i in range(4)]
    t = terminal.table("study: twenty columns", cols, rows, plain=True, notes=["one note"])
    out = t.plain_text(width)
    assert out is not None and "study (continued)" in out
    assert out == _rich(t, width=width)
    assert max(len(line) for line in out.splitlines()) <= width


def test_a_wrapped_and_split_table_in_the_fast_path() -> None:
    """Long text columns wrap at spaces, headings at theirs (bottom-aligned), as rich does."""
    words = "the quick brown fox jumps over the lazy dog".split()
    rows = [[f"row {i}", " ".join(words[i:] + words[:i]), str(10**i), "x" * 15] for i in range(5)]
    cols = ["name", "a long description of the row", "a number with a long heading", "code"]
    t = terminal.table("wrapped: a study", cols, rows, True, notes=["n " * 60])
    for width in (40, 50, 60, 80):
        out = t.plain_text(width)
        assert out == _rich(t, width=width), width
        assert max(len(line) for line in out.splitlines()) <= width


# ---------------------------------------------------------------------------
# every line fits, every cell is printed: the plain output read back


def _read_back(t: terminal.FitTable, text: str):
    """The parts of ``text``: [(title lines, rule, columns, rows)]; then the note lines.

    ``columns`` are the headings (their lines' words joined), ``rows`` the cells, a row
    starting at each line whose first cell is not blank (the tables read back here give
    every row a first cell).
    """
    lines = text.splitlines()
    parts, k = [], 0
    while k < len(lines) and not lines[k].startswith("["):
        titles = []
        while not lines[k].startswith("+-"):
            titles.append(lines[k])
            k += 1
        rule = lines[k]
        bars = [j for j, ch in enumerate(rule) if ch == "+"]
        k += 1

        def cells(line, bars=bars):
            return [line[a + 2 : b - 1] for a, b in zip(bars, bars[1:])]

        block = []
        while not lines[k].startswith("+-"):
            block.append(cells(lines[k]))
            k += 1
        k += 1
        heads = [""] * (len(bars) - 1)
        if t.header:
            heads = [" ".join(" ".join(c[j] for c in block).split()) for j in range(len(heads))]
            block = []
            while not lines[k].startswith("+-"):
                block.append(cells(lines[k]))
                k += 1
            k += 1
        rows = []
        for c in block:
            if c[0].strip() or not rows:
                rows.append([[] for _ in c])
            for j, x in enumerate(c):
                rows[-1][j] += x.split()
        parts.append((titles, rule, heads, [[" ".join(x) for x in r] for r in rows]))
    return parts, lines[k:]


@st.composite
def studies(draw):
    """Tables as the commands make them: a row label, then numbers, words and long text."""
    n = draw(st.integers(2, 16))
    header = draw(st.booleans())
    word = st.text(string.ascii_lowercase + string.digits + "._-=<>()", min_size=1, max_size=14)
    text = st.lists(word, min_size=1, max_size=12).map(" ".join)
    columns = draw(st.lists(text, min_size=n, max_size=n))
    nrows = draw(st.integers(1, 5))
    rows = [
        [f"r{i}", *draw(st.lists(word | text | numbers, min_size=n - 1, max_size=n - 1))]
        for i in range(nrows)
    ]
    title = draw(st.text(string.ascii_lowercase + " :", max_size=60))
    notes = draw(st.lists(text, max_size=3))
    keys = draw(st.integers(1, 3))
    together = []
    if n >= 4 and draw(st.booleans()):
        start = draw(st.integers(1, n - 2))
        together.append(range(start, start + 2))
        keys = min(keys, start)
    nowrap = draw(st.sets(st.integers(0, n - 1)))
    return terminal.table(title, columns, rows, True, header, notes, nowrap, keys, together)


@given(studies(), WIDTHS)
def test_every_line_fits_and_every_cell_is_printed(t, width) -> None:
    out = t.plain_text(width)
    assert out is not None
    parts, notes = _read_back(t, out)
    keys = list(range(t.keys))
    want_heads = [" ".join(c.split()) if t.header else "" for c in t.columns]
    want_rows = [[" ".join(c.split()) for c in r] for r in t.rows]
    seen = []
    wide = _unsplittable(t, width)
    for p, (titles, rule, heads, rows) in enumerate(parts):
        # which columns the part shows: the keys, then columns of the table in order
        idx = keys + list(range(t.keys, len(t.columns)))[len(seen) :][: len(heads) - t.keys]
        seen += idx[len(keys) :]
        assert heads == [want_heads[i] for i in idx]  # the keys head every part
        assert rows == [[r[i] for i in idx] for r in want_rows]  # each cell in its place
        for u in _units(t):  # a unit (a value and its range) is never split
            assert set(u) <= set(idx) or not set(u) & set(idx)
        title = t.title if p == 0 else f"{t.title.split(':')[0]} (continued)"
        assert "".join("".join(titles).split()) == "".join(title.split())  # a long word folds
        if len(rule) > width:  # only the keys and one unit that cannot fit: nothing cut
            assert idx[t.keys :] in wide
        for line in titles:
            assert len(line) <= max(width, len(rule))
    assert seen == list(range(t.keys, len(t.columns)))  # every column, once
    assert all(len(line) <= width for line in notes)  # a note folds: it always fits
    expected = "".join(f"[{k}] {n}" for k, n in enumerate(t.notes, 1))
    assert "".join("".join(notes).split()) == "".join(expected.split())


def test_a_cell_wider_than_the_console_is_printed_whole() -> None:
    """A number (a cell that never wraps) wider than the console: its part is wider, not cut.

    rich would crop it (its last resort, ``ratio_reduce``): the plain writer prints
    the part at its minimum widths instead, so a line may then exceed the width.
    """
    big = "1234567890" * 6
    t = terminal.table("wide: cell", ["k", "a", "b"], [["r0", "x", big]], plain=True)
    out = t.plain_text(40)
    assert big in out
    assert max(len(line) for line in out.splitlines()) == 1 + (2 + 3) + (len(big) + 3)
    assert big not in _rich(t, width=40)  # rich: cropped
    assert "wide (continued)" in out  # b went to a part of its own, beside the key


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
    "a rich cell": terminal.table("styled", ["a"], [[Text("red", style="red")]], plain=True),
    "a verdict with colour": terminal.table(
        "verdict", ["a"], [[terminal.verdict_cell(True, plain=False)]], plain=True
    ),
    "markup in the title": terminal.table("a [bold]b[/bold]", ["a"], [["1"]], plain=True),
    "an escaped bracket in the title": terminal.table("a \\[b] c", ["a"], [["1"]], plain=True),
    "not ASCII": terminal.table("mu", ["a"], [["5 µm"]], plain=True),
    "a newline in a cell": terminal.table("nl", ["a"], [["1\n2"]], plain=True),
    "a tab in a header": terminal.table("tab", ["a\tb"], [["1"]], plain=True),
    "not plain (a terminal's box)": terminal.table("box", ["a"], [["1"]], plain=False),
    "no header and no rows": terminal.table("empty", ["a"], [], plain=True, header=False),
    "no columns": terminal.table("none", [], [], plain=True),
}


# What the fast path used to decline and now writes as rich does.
ANSWERED = {
    "wider than the console: split": terminal.table(
        "wide", ["k", "a", "b"], [["r", "x" * 60, "y" * 60]], plain=True
    ),
    "wraps a long text column": terminal.table(
        "wrap", ["k", "v"], [["k", " ".join(["word"] * 60)]], plain=True
    ),
    "a title longer than the table": terminal.table("t" * 30, ["a"], [["1"]], plain=True),
    "a note longer than the console": terminal.table("n", ["a"], [["1"]], True, notes=["x" * 250]),
    "a note that wraps at spaces": terminal.table("n", ["a"], [["1"]], True, notes=["word " * 50]),
}


@pytest.mark.parametrize("name", list(ANSWERED))
def test_answers_what_it_used_to_decline(name: str) -> None:
    t = ANSWERED[name]
    out = t.plain_text(WIDTH)
    assert out is not None and out == _rich(t)


@pytest.mark.parametrize("name", list(DECLINED))
def test_declines_where_identity_is_not_certain(name: str, capsys, monkeypatch) -> None:
    monkeypatch.delenv("COLUMNS", raising=False)
    t = DECLINED[name]
    assert t.plain_text(WIDTH) is None
    if not t.columns:
        return  # rich's own renderer cannot lay out a table without columns either
    console.PlainStdout().print(t)  # the fallback: rich prints it, to the same stdout
    assert capsys.readouterr().out == _rich(t)


def test_the_fallback_is_taken_for_a_rich_cell(capsys, monkeypatch) -> None:
    """PlainStdout prints a table that plain_text declines through rich's console."""
    monkeypatch.delenv("COLUMNS", raising=False)
    made = []
    real = console.plain_console
    monkeypatch.setattr(
        console, "plain_console", lambda stderr=False: made.append(1) or real(stderr)
    )
    out = console.PlainStdout()
    narrow = terminal.table("narrow", ["a"], [["a cell"]], plain=True)
    out.print(narrow)
    assert made == []  # the fast path: no rich console
    wide = DECLINED["not ASCII"]
    out.print(wide)
    out.print(narrow)
    assert made == [1]  # rich's console, made once
    text = capsys.readouterr().out
    assert text == _rich(narrow, wide, narrow)
    assert max(len(line) for line in text.splitlines()) <= WIDTH


# ---------------------------------------------------------------------------
# the width off a terminal: COLUMNS if it is a positive integer, else 100


@pytest.mark.parametrize("value, width", [("80", 80), ("240", 240), (" 120 ", 120), ("7", 7)])
def test_columns_sets_the_width(monkeypatch, value: str, width: int) -> None:
    monkeypatch.setenv("COLUMNS", value)
    assert console.plain_width() == width
    assert console.PlainStdout().width == width
    assert console.plain_console().width == width  # rich's fallback: the same width


def test_without_columns_the_width_is_100(monkeypatch) -> None:
    monkeypatch.delenv("COLUMNS", raising=False)
    assert console.plain_width() == 100 == console.PlainStdout().width


@pytest.mark.parametrize(
    "value",
    ["", "   ", "abc", "0", "-5", "+80", "80.5", "1e3", "80 cols", "\u0663\u0660"],
    ids=["empty", "spaces", "letters", "zero", "negative", "signed", "decimal", "exponent",
         "trailing words", "non-ASCII digits"],
)  # fmt: skip
def test_columns_that_is_not_a_positive_integer_falls_back_to_100(monkeypatch, value) -> None:
    monkeypatch.setenv("COLUMNS", value)
    assert console.plain_width() == 100


def test_garbage_columns_prints_as_at_100(monkeypatch) -> None:
    """``COLUMNS=abc hforce design | cat``: no failure, the tables of 100 columns."""
    monkeypatch.delenv("FORCE_COLOR", raising=False)
    monkeypatch.delenv("TTY_COMPATIBLE", raising=False)
    monkeypatch.setenv("COLUMNS", "abc")
    garbage = CliRunner().invoke(app, ["design"])
    monkeypatch.setenv("COLUMNS", "100")
    hundred = CliRunner().invoke(app, ["design"])
    assert garbage.exit_code == 0 and garbage.stderr == ""
    assert garbage.stdout == hundred.stdout
    assert max(len(line) for line in garbage.stdout.splitlines()) == 100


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
    "tune": ["tune", "--budget", "20"],
    "identify": ["identify", "LOG", "--boot", "20"],
}


@pytest.fixture(scope="module")
def contact_log(tmp_path_factory) -> Path:
    """A Kelvin-Voigt log of five presses, as tests/test_identify.py makes them."""
    from test_identify import make_log

    return make_log(tmp_path_factory.mktemp("log") / "log.csv", presses=5)


def _invoke(monkeypatch, argv, fast: bool, width: int) -> tuple[str, int, list[bool]]:
    """stdout, exit code and, per table printed, whether plain_text answered."""
    answered = []
    real = terminal.FitTable.plain_text

    def spy(self, max_width=100):
        out = real(self, max_width)
        answered.append(out is not None)
        return out

    monkeypatch.setattr(terminal.FitTable, "plain_text", spy)
    monkeypatch.delenv("FORCE_COLOR", raising=False)
    monkeypatch.setenv("COLUMNS", str(width))
    if fast:
        monkeypatch.delenv("TTY_COMPATIBLE", raising=False)
    else:
        monkeypatch.setenv("TTY_COMPATIBLE", "0")  # rich: not a terminal; the fast path: off
    r = CliRunner().invoke(app, argv)
    monkeypatch.undo()
    assert r.exception is None or isinstance(r.exception, SystemExit), r.output
    return r.stdout, r.exit_code, answered


@pytest.mark.parametrize("width", [80, 100, 200])
@pytest.mark.parametrize("name", list(COMMANDS))
def test_command_output_is_riches(monkeypatch, name: str, width: int, contact_log) -> None:
    """Every table of every command: the fast path, rich's bytes, within COLUMNS, cells whole."""
    argv = [str(contact_log) if a == "LOG" else a for a in COMMANDS[name]]
    fast, code, answered = _invoke(monkeypatch, argv, fast=True, width=width)
    slow, slow_code, slow_answered = _invoke(monkeypatch, argv, fast=False, width=width)
    assert slow_answered == []  # through rich only
    assert answered and all(answered), answered  # every table went through PlainStdout
    assert fast.encode() == slow.encode()
    assert code == slow_code
    assert "|" in fast and "+--" in fast  # tables were printed
    assert max(len(line) for line in fast.splitlines()) <= width


@pytest.mark.parametrize("width", [80, 100, 200])
def test_export_check_report_fits_on_stderr(monkeypatch, width: int, tmp_path) -> None:
    """``export --check``'s runs, a table on stderr (the export may be on stdout), within COLUMNS."""
    argv = ["export", "configs/robot_foam.yaml", "--lang", "python", "--check"]
    argv += ["-o", str(tmp_path / "c.py")]
    texts = []
    for fast in (True, False):
        monkeypatch.delenv("FORCE_COLOR", raising=False)
        monkeypatch.setenv("COLUMNS", str(width))
        if fast:
            monkeypatch.delenv("TTY_COMPATIBLE", raising=False)
        else:
            monkeypatch.setenv("TTY_COMPATIBLE", "0")
        r = CliRunner().invoke(app, argv)
        monkeypatch.undo()
        assert r.exit_code == 0, r.output
        texts.append(r.stderr.split("\n", 1)[1])  # after "wrote python export to ..."
    fast, slow = texts
    assert fast == slow  # rich's bytes
    lines = fast.splitlines()
    assert max(len(line) for line in lines) <= width
    assert lines[-1] == "largest relative difference 0 (tolerance 1e-12): ok"
    assert sum(line.endswith("| ok     |") for line in lines) == 7  # every run, one row each
    assert "| free air at -x1_F in force control |" in fast


@functools.cache
def _range_tables() -> list[terminal.FitTable]:
    """design's tables (the worked example: six columns) and verify's, with a value and its range."""
    from hybridforce.config.load import load_config
    from hybridforce.config.model import default_config
    from hybridforce.studies.verify import verify
    from hybridforce.synthesis.design import design

    printed = load_config(REPO / "configs" / "paper_printed.yaml")  # a failing check
    rep = verify(printed, impacts=3, starts=3)
    return [
        *report.design_tables(design(default_config()), plain=True)[:2],
        report.verify_tables(rep, plain=True)[-1],
    ]


@pytest.mark.parametrize("width", [40, 60, 79, 80, 81, 90, 100, 120, 160, 200, 240])
def test_a_value_stays_beside_its_admissible_range(width: int) -> None:
    """design's value and admissible columns, and the checks' value and bound, share a part."""
    for k, t in enumerate(_range_tables()):
        range_column = "admissible" if "admissible" in t.columns else "bound"
        parts, _ = _read_back(t, t.plain_text(width))
        shown = [heads for _, _, heads, _ in parts]
        assert sum("value" in heads for heads in shown) == 1, t.title
        assert all(("value" in heads) == (range_column in heads) for heads in shown), (
            t.title,
            shown,
        )
        if k == 0 and width <= 128:  # not vacuous: design's table is split up to 128
            assert len(parts) > 1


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
