"""Tables on a terminal (rich) or off one (plain ASCII, written without rich where it can be).

:class:`FitTable` fits the console's width without breaking a number, verdict
or word, and writes itself as plain text character for character as rich
would (:meth:`FitTable.plain_text`), so that ``hforce`` off a terminal need
not import rich's console. rich is imported only when rich renders.
"""

from __future__ import annotations

import re
import sys
from collections.abc import Iterable, Sequence
from typing import Any

from hybridforce.output.formats import fmt

__all__ = ["FitTable", "table", "verdict_cell"]


def _cell(v: Any) -> Any:
    """A table cell: a string as it is shown, or a rich renderable given by the caller (kept)."""
    if isinstance(v, str):
        return v
    text = sys.modules.get("rich.text")  # a rich Text can exist only once rich.text is imported
    if text is not None and isinstance(v, text.Text):
        return v
    return fmt(v)


def _plain(c: Any) -> str:
    return c if isinstance(c, str) else c.plain


_WRAP_AT = 20  # a column with a cell longer than this wraps at spaces; the others never wrap

# rich's markup tags (rich.markup.RE_TAGS): a table title is a str, which rich reads as markup
_MARKUP_TAG = re.compile(r"((\\*)\[([a-z#/@][^[]*?)])")


class FitTable:
    """A rich table that fits the console without breaking a number, verdict or word.

    Columns whose cells are all short never wrap; longer (text) columns wrap only at
    spaces. When the columns cannot all fit at those widths, the table is split into
    several tables, each repeating the first ``keys`` columns (the ones that identify
    a row: 1 by default; the noise table repeats law and sigma) and never separating
    the columns of a ``together`` run (a value and its admissible range). ``notes``
    are printed below the table as a numbered list.

    The table holds plain strings (rich objects are made only when rich renders it),
    and :meth:`plain_text` writes the ASCII table itself, character for character as
    rich would, where it can be sure of that.
    """

    def __init__(
        self,
        title,
        columns,
        rows,
        plain=False,
        header=True,
        notes=(),
        nowrap=(),
        keys=1,
        together=(),
    ):
        self.title = title
        self.keys = max(1, min(int(keys), len(columns) - 1)) if len(columns) > 1 else 1
        self.nowrap = set(nowrap)
        self.columns = list(columns)
        self.together = [sorted(set(g)) for g in together]
        for g in self.together:
            if g and (g != list(range(g[0], g[-1] + 1)) or g[0] < self.keys):
                raise ValueError(f"together: {g} is not a run of columns after the keys")
        self.rows = [[_cell(v) for v in r] for r in rows]
        self.plain = plain
        self.header = header
        self.notes = [n for n in notes if n]

    def _widths(self):
        """(natural, minimum, wraps) per column, in characters."""
        out = []
        for i, c in enumerate(self.columns):
            cells = [_plain(r[i]) for r in self.rows]
            heads = [c] if self.header else []
            natural = max([len(x) for x in cells + heads] or [1])
            wraps = i not in self.nowrap and any(len(x) > _WRAP_AT for x in cells)
            words = [w for x in cells + heads for w in x.split()]
            longest_word = max([len(w) for w in words] or [1])
            if wraps:
                minimum = longest_word
            else:
                minimum = max([len(x) for x in cells] + [longest_word] + [1])
            out.append((natural, minimum, wraps))
        return out

    def _units(self) -> list[list[int]]:
        """The columns after the keys in runs that one part of a split table keeps together."""
        group = {i: k for k, g in enumerate(self.together) for i in g}
        units: list[list[int]] = []
        for i in range(self.keys, len(self.columns)):
            if units and i in group and group.get(units[-1][-1]) == group[i]:
                units[-1].append(i)
            else:
                units.append([i])
        return units

    def _layout(self, max_width):
        """[(title, column indices, widths)] per table printed: the split and the column widths.

        ``widths`` is ``(natural, minimum, wraps)`` per column, with a fourth entry, the
        width given to rich, for the columns of a table that does not fit at natural width.
        A part is filled with whole units (:meth:`_units`: a column, or columns kept
        together) while their minimum widths fit; a unit that cannot fit beside the keys
        even alone makes a part of its own, wider than ``max_width``.
        """
        w = self._widths()
        cost = lambda i, key=1: w[i][key] + 3  # noqa: E731  (padding 2, separator 1)
        groups: list[list[int]] = []
        head = list(range(self.keys))
        cur = list(head)
        used = 1 + sum(cost(i) for i in head)
        for unit in self._units():
            extra = sum(cost(i) for i in unit)
            if used + extra > max_width and len(cur) > len(head):
                groups.append(cur)
                cur = list(head)
                used = 1 + sum(cost(j) for j in head)
            cur += unit
            used += extra
        groups.append(cur)
        out = []
        for g, idx in enumerate(groups):
            natural = 1 + sum(cost(i, 0) for i in idx)
            widths = list(w)
            if natural > max_width:  # text columns at their minimum, then widened in turn
                fixed = {i: w[i][1] for i in idx}
                spare = max_width - 1 - sum(fixed[i] + 3 for i in idx)
                grow = [i for i in idx if w[i][2]]
                while spare > 0 and grow:
                    for i in list(grow):
                        if spare <= 0:
                            break
                        if fixed[i] < w[i][0]:
                            fixed[i] += 1
                            spare -= 1
                        else:
                            grow.remove(i)
                for i in idx:
                    widths[i] = (*w[i][:3], fixed[i])
            title = self.title if g == 0 else f"{self.title.split(':')[0]} (continued)"
            out.append((title, idx, widths))
        return out

    def _make(self, title, idx, widths):
        from rich import box
        from rich.table import Table
        from rich.text import Text

        t = Table(
            title=title,
            box=box.ASCII2 if self.plain else box.SIMPLE_HEAVY,
            title_justify="left",
            show_header=self.header,
        )
        for i in idx:
            natural, minimum, wraps = widths[i][:3]
            t.add_column(
                Text(self.columns[i], no_wrap=False),  # a header wraps at its spaces
                no_wrap=not wraps,
                overflow="fold",
                min_width=minimum,
                width=widths[i][3] if len(widths[i]) > 3 else None,
            )

        def cell(c, wraps):
            if isinstance(c, str):
                return Text(c) if wraps else Text(c, no_wrap=True)
            if wraps:
                return c
            c = c.copy()
            c.no_wrap = True
            return c

        for r in self.rows:
            t.add_row(*[cell(r[i], widths[i][2]) for i in idx])
        return t

    def __rich_console__(self, console, options):
        from rich.text import Text

        for title, idx, widths in self._layout(options.max_width):
            yield self._make(title, idx, widths)
        for k, note in enumerate(self.notes, 1):
            yield Text(f"[{k}] {note}")
        if self.notes:
            yield Text("")

    def plain_text(self, max_width: int = 100) -> str | None:
        """The table as rich prints it on a plain console ``max_width`` wide, without rich.

        Parameters
        ----------
        max_width : int
            The console's width (``hforce`` off a terminal: ``COLUMNS``, else 100).

        Returns
        -------
        str or None
            The text, each line ending in a newline: the parts of :meth:`_layout`
            (continuation tables repeating the ``keys`` columns), text columns
            wrapped at spaces, titles and notes wrapped, identical to what a rich
            ``Console(width=max_width, no_color=True, emoji=False, highlight=False)``
            writes for this table wherever every part fits at its columns' minimum
            widths. A part that does not (a cell or a word wider than the console
            beside the keys) is written at those minimum widths, wider than the
            console, where rich would crop its cells: nothing is cut. None where
            rich must print it (rich cannot be matched with certainty): not
            ``plain``, a cell that is a rich object, text other than printable
            ASCII, markup in a title, ragged rows, no columns, no header and no rows.
        """
        n = len(self.columns)
        if not self.plain or n == 0 or (not self.header and not self.rows):
            return None
        texts = [self.title, *self.columns, *self.notes]
        for r in self.rows:
            if len(r) != n or not all(isinstance(c, str) for c in r):
                return None
            texts += r
        if not all(isinstance(s, str) and s.isascii() and s.isprintable() for s in texts):
            return None
        title = self.title
        if "[" in title and ("\\" in title or _MARKUP_TAG.search(title)):
            return None
        out: list[str] = []
        for title, idx, widths in self._layout(max_width):
            # rich: the natural width, at least min_width; or the width the layout gives
            cw = [widths[i][3] if len(widths[i]) > 3 else max(widths[i][:2]) for i in idx]
            table_width = 1 + sum(c + 3 for c in cw)
            if title:
                out += _wrap(title, table_width, pad=True)
            rule = "+" + "+".join("-" * (c + 2) for c in cw) + "+"
            out.append(rule)
            if self.header:  # a heading wraps at its spaces, in every column
                heads = [_wrap(self.columns[i], c, pad=True) for i, c in zip(idx, cw)]
                out += _row(heads, bottom=True)  # rich aligns a header row at the bottom
                out.append(rule)
            for r in self.rows:
                out += _row(
                    [
                        _wrap(r[i], c, pad=True) if widths[i][2] else [r[i].ljust(c)]
                        for i, c in zip(idx, cw)
                    ]
                )
            out.append(rule)
        for k, note in enumerate(self.notes, 1):
            out += _wrap(f"[{k}] {note}", max_width, pad=False)
        if self.notes:
            out.append("")
        return "".join(line + "\n" for line in out)


_WORD = re.compile(r"\s*\S+\s*")  # rich._wrap.re_word: a word and the spaces after it


def _wrap(text: str, width: int, pad: bool) -> list[str]:
    """One line of printable ASCII wrapped as rich's ``Text.wrap`` (overflow fold) does.

    Lines break before a word that does not fit (a word wider than ``width`` is folded),
    keep their trailing spaces up to ``width``, and are padded to ``width`` when ``pad``
    (justify left) or left as they are (justify default, a note).
    """
    width = max(width, 1)
    breaks: list[int] = []
    offset = 0
    for m in _WORD.finditer(text):
        start, word = m.start(), m.group(0)
        length = len(word.rstrip())
        if width - offset >= length:
            offset += len(word)
        elif length > width:  # folded across lines
            pieces = [word[k : k + width] for k in range(0, len(word), width)]
            for last, piece in ((j == len(pieces) - 1, p) for j, p in enumerate(pieces)):
                if start:
                    breaks.append(start)
                if last:
                    offset = len(piece)
                else:
                    start += len(piece)
        elif offset and start:
            breaks.append(start)
            offset = len(word)
    cuts = [0, *breaks, len(text)]
    lines = []
    for a, b in zip(cuts, cuts[1:]):
        line = text[a:b]
        if len(line) > width:  # rich's rstrip_end: spaces beyond the width go
            excess = len(line) - width
            spaces = len(line) - len(line.rstrip())
            line = line[: len(line) - min(spaces, excess)]
        line = line[:width]
        lines.append(line.ljust(width) if pad else line)
    return lines


def _row(cells: list[list[str]], bottom: bool = False) -> list[str]:
    """The lines of one table row: each cell's lines, padded below (the header: above) with blanks."""
    height = max(len(c) for c in cells)
    widths = [len(c[0]) for c in cells]
    blank = lambda c, w: [" " * w] * (height - len(c))  # noqa: E731
    cells = [blank(c, w) + c if bottom else c + blank(c, w) for c, w in zip(cells, widths)]
    return ["|" + "|".join(f" {c[k]} " for c in cells) + "|" for k in range(height)]


def table(
    title: str,
    columns: Sequence[str],
    rows: Iterable[Sequence[Any]],
    plain: bool = False,
    header: bool = True,
    notes: Sequence[str] = (),
    nowrap: Iterable[int] = (),
    keys: int = 1,
    together: Iterable[Sequence[int]] = (),
) -> FitTable:
    """A table that fits the console; ``plain`` for output that is not a terminal (ASCII).

    Columns in ``nowrap`` (and any column of short cells) never wrap; ``notes`` go below.

    Parameters
    ----------
    title : str
        The title, above the table.
    columns : sequence of str
        The column headings.
    rows : iterable of sequence
        The rows; a cell is a str, a rich Text (kept), or a value written by
        :func:`~hybridforce.output.formats.fmt`.
    plain : bool
        Plain ASCII (not a terminal).
    header : bool
        Show the column headings.
    notes : sequence of str
        Printed below the table as a numbered list (empty ones dropped).
    nowrap : iterable of int
        Indices of columns that never wrap.
    keys : int
        Leading columns that identify a row, repeated in every part of a split table.
    together : iterable of sequence of int
        Runs of adjacent columns after the keys that a split never separates (a
        value and its admissible range).

    Returns
    -------
    FitTable
        The table, rendered when printed.
    """
    return FitTable(title, columns, rows, plain, header, notes, nowrap, keys, together)


def verdict_cell(ok: bool | None, plain: bool) -> Any:
    """PASS, FAIL or WARN (``ok`` None): a plain string when ``plain``, else a coloured rich Text.

    Parameters
    ----------
    ok : bool or None
        The verdict: PASS when True, FAIL when False, WARN when None.
    plain : bool
        Return a str (for output that is not a terminal).

    Returns
    -------
    str or rich.text.Text
        ``"PASS"``, ``"FAIL"`` or ``"WARN"``.
    """
    word = "WARN" if ok is None else "PASS" if ok else "FAIL"
    if plain:
        return word
    from rich.text import Text

    return Text(word, style="yellow" if ok is None else "green" if ok else "bold red")
