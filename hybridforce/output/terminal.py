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
    a row: 1 by default; the noise table repeats law and sigma). ``notes`` are printed below the
    table as a numbered list.

    The table holds plain strings (rich objects are made only when rich renders it),
    and :meth:`plain_text` writes the ASCII table itself, character for character as
    rich would, where it can be sure of that.
    """

    def __init__(self, title, columns, rows, plain=False, header=True, notes=(), nowrap=(), keys=1):
        self.title = title
        self.keys = max(1, min(int(keys), len(columns) - 1)) if len(columns) > 1 else 1
        self.nowrap = set(nowrap)
        self.columns = list(columns)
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

    def _layout(self, max_width):
        """[(title, column indices, widths)] per table printed: the split and the column widths.

        ``widths`` is ``(natural, minimum, wraps)`` per column, with a fourth entry, the
        width given to rich, for the columns of a table that does not fit at natural width.
        """
        w = self._widths()
        cost = lambda i, key=1: w[i][key] + 3  # noqa: E731  (padding 2, separator 1)
        n = len(self.columns)
        groups: list[list[int]] = []
        head = list(range(self.keys))
        cur = list(head)
        used = 1 + sum(cost(i) for i in head)
        for i in range(self.keys, n):
            if used + cost(i) > max_width and len(cur) > len(head):
                groups.append(cur)
                cur = list(head)
                used = 1 + sum(cost(j) for j in head)
            cur.append(i)
            used += cost(i)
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

    def plain_text(self, max_width: int = 200) -> str | None:
        """The table as rich prints it on a plain console ``max_width`` wide, without rich.

        Parameters
        ----------
        max_width : int
            The console's width (``hforce`` off a terminal: 200).

        Returns
        -------
        str or None
            The text, each line ending in a newline, identical to what a rich
            ``Console(width=max_width, no_color=True, emoji=False, highlight=False)``
            writes for this table; None where that identity is not certain (print
            with rich then): not ``plain``, a cell that is a rich object, text other
            than printable ASCII, a table that does not fit at its natural width, a
            title or note that would wrap, markup in a title, ragged rows, no columns,
            no header and no rows.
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
        out = []
        for title, idx, widths in self._layout(max_width):
            if any(len(widths[i]) > 3 for i in idx):  # columns narrowed: rich wraps them
                return None
            cw = [max(widths[i][0], widths[i][1]) for i in idx]  # rich: natural, at least min_width
            table_width = 1 + sum(c + 3 for c in cw)
            if table_width > max_width:
                return None
            if title:
                if len(title) > table_width:  # it would wrap
                    return None
                if "[" in title and ("\\" in title or _MARKUP_TAG.search(title)):
                    return None
                out.append(title.ljust(table_width))
            rule = "+" + "+".join("-" * (c + 2) for c in cw) + "+"
            out.append(rule)
            lines = ([[self.columns[i] for i in idx]] if self.header else []) + [
                [r[i] for i in idx] for r in self.rows
            ]
            for k, cells in enumerate(lines):
                out.append("|" + "|".join(f" {s.ljust(c)} " for s, c in zip(cells, cw)) + "|")
                if k == 0 and self.header:
                    out.append(rule)
            out.append(rule)
        for k, note in enumerate(self.notes, 1):
            line = f"[{k}] {note}"
            if len(line) > max_width:
                return None
            out.append(line)
        if self.notes:
            out.append("")
        return "".join(line + "\n" for line in out)


def table(
    title: str,
    columns: Sequence[str],
    rows: Iterable[Sequence[Any]],
    plain: bool = False,
    header: bool = True,
    notes: Sequence[str] = (),
    nowrap: Iterable[int] = (),
    keys: int = 1,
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

    Returns
    -------
    FitTable
        The table, rendered when printed.
    """
    return FitTable(title, columns, rows, plain, header, notes, nowrap, keys)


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
