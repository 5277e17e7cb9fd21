"""Results -> tables (rich on a terminal, else plain ASCII), JSON, CSV, Markdown. No numerics here."""

from __future__ import annotations

import io
import math
import re
import sys
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from hybridforce import paper


def jsonable(obj: Any) -> Any:
    """Plain JSON values: numpy to Python, non-finite floats to null, tuples to lists."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        x = float(obj)
        return x if math.isfinite(x) else None
    return obj


def to_json(obj: Any) -> str:
    """One JSON document (strict: no NaN), for stdout."""
    import json  # here, not at the top: the text tables need neither json nor csv

    return json.dumps(jsonable(obj), indent=2, allow_nan=False)


def fmt(x: Any, digits: int = 4) -> str:
    """A number for a table: 4 significant digits, '-' for None/NaN."""
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    if isinstance(x, (float, np.floating)):
        if not math.isfinite(x):
            return "-"
        return f"{x:.{digits}g}"
    return str(x)


def _interval(lo, hi, digits=4) -> str:
    return f"[{fmt(lo, digits)}, {fmt(hi, digits)}]"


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
    several tables, each repeating the first column. ``notes`` are printed below the
    table as a numbered list.

    The table holds plain strings (rich objects are made only when rich renders it),
    and :meth:`plain_text` writes the ASCII table itself, character for character as
    rich would, where it can be sure of that.
    """

    def __init__(self, title, columns, rows, plain=False, header=True, notes=(), nowrap=()):
        self.title = title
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
        cur = [0]
        used = 1 + cost(0)
        for i in range(1, n):
            if used + cost(i) > max_width and len(cur) > 1:
                groups.append(cur)
                cur = [0]
                used = 1 + cost(0)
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
) -> FitTable:
    """A table that fits the console; ``plain`` for output that is not a terminal (ASCII).

    Columns in ``nowrap`` (and any column of short cells) never wrap; ``notes`` go below.
    """
    return FitTable(title, columns, rows, plain, header, notes, nowrap)


def verdict(ok: bool, plain: bool) -> Any:
    """PASS or FAIL: a plain string when ``plain``, else a rich Text coloured green or bold red."""
    word = "PASS" if ok else "FAIL"
    if plain:
        return word
    from rich.text import Text

    return Text(word, style="green" if ok else "bold red")


# ---------------------------------------------------------------------------
# design


def design_tables(d, plain: bool = False) -> list[FitTable]:
    """The design as two tables: values with their admissible ranges, then the checks."""
    worked = paper.is_worked_example(d.k_c, d.b_c, d.f_c_d, d.k_f, d.k_p, d.k_d)
    pp = paper.WORKED_EXAMPLE if worked else {}

    def pv(key):
        v = pp.get(key)
        return fmt(v) if v is not None else ""

    src = lambda key: "given" if key in d.given else "synthesised"  # noqa: E731
    rows = [
        ("k_c", "N/mm", fmt(d.k_c), "> 0", "input", pv("k_c")),
        ("b_c", "N s/mm", fmt(d.b_c), "> 0", "input", pv("b_c")),
        (
            "f_c^d",
            "N",
            fmt(d.f_c_d),
            f"(0, {fmt(d.f_c_max)})" if d.f_c_max else "> 0",
            "input",
            pv("f_c_d"),
        ),
        (
            "k_p, k_d",
            "",
            f"{fmt(d.k_p)}, {fmt(d.k_d)}",
            "> 0",
            "given" if "k_p" in d.given or "k_d" in d.given else "default",
            pv("k_p"),
        ),
        (
            "k_f",
            "",
            fmt(d.k_f),
            _interval(*d.k_f_interval) if d.k_f_interval else "empty",
            src("k_f"),
            pv("k_f"),
        ),
        ("  eq. (12) bound", "", "", f"(0, {fmt(d.k_f_eq12)})", "as printed", ""),
        ("beta", "rad", fmt(d.beta, 6), "", "arctan(-k_c/b_c)", ""),
        (
            "rho = p2/p1",
            "",
            fmt(d.rho, 6),
            _interval(*d.rho_interval, digits=6) if d.rho_interval else "empty",
            "max decay rate" if d.rho_rule.startswith("max decay") else d.rho_rule,
            "",
        ),
        (
            "P_f [a c; c b]",
            "",
            matrix_text(d.P_f),
            "P_f > 0, eq. (9)",
            src("P_f"),
            "a 2, b 0.01, c 0.06" if worked else "",
        ),
        ("Q_f", "", matrix_text(d.Q_f), "Q_f > 0", "eq. (11)", ""),
        ("x1_F", "mm", fmt(d.x1_F), "", "f_c^d/k_c", ""),
        (
            "x2* (impact speed)",
            "mm/s",
            fmt(d.x2_star),
            f"<= x2*_sup = {fmt(d.x2_star_sup)}",
            "",
            pv("x2_star"),
        ),
        ("r_max", "", fmt(d.r_max), "", "", pv("r_max")),
        (
            "gamma1",
            "N",
            fmt(d.gamma1),
            _interval(d.gamma1_min, d.gamma1_max),
            src("gamma1"),
            pv("gamma1"),
        ),
        ("  gamma1_max", "N", fmt(d.gamma1_max), "", "item b)", pv("gamma1_max")),
        ("x1_d", "mm", fmt(d.x1_d), f">= x1_d_min = {fmt(d.x1_d_min)}", src("x1_d"), pv("x1_d")),
        ("  x1_d_min", "mm", fmt(d.x1_d_min), "", "item c)", pv("x1_d_min")),
        (
            "gamma2",
            "N",
            fmt(d.gamma2),
            _interval(d.gamma2_min, d.gamma2_max),
            src("gamma2"),
            pv("gamma2"),
        ),
        ("  gamma2_min", "N", fmt(d.gamma2_min), "", "item d)", pv("gamma2_min")),
        ("  gamma2_max", "N", fmt(d.gamma2_max), "", "item e)", pv("gamma2_max")),
    ]
    cols = ["quantity", "unit", "value", "admissible", "source"]
    if worked:
        cols.append("paper (Sec. VII)")
    else:
        rows = [r[:5] for r in rows]
    t1 = table(f"hforce design: {d.source}", cols, rows, plain, nowrap=(2,))
    t2 = checks_table(d.checks, plain, title=f"checks: {'all pass' if d.ok else 'FAILED'}")
    return [t1, t2]


def check_value(c) -> Any:
    """A check's value as a table shows it: rounding noise (within 1e-12 of its ``scale``) as 0."""
    scale = getattr(c, "scale", None)
    if scale is None or c.value is None or not math.isfinite(c.value):
        return c.value
    return _clean(c.value, abs(scale))


def _worst_value(c) -> Any:
    """A robust check's worst value as a table shows it (rounding noise as 0)."""
    v, scale = c.worst.get("value"), getattr(c, "scale", None)
    if scale is None or not isinstance(v, float) or not math.isfinite(v):
        return v
    return _clean(v, abs(scale))


def checks_table(checks, plain: bool = False, title: str = "checks") -> FitTable:
    notes = [c.detail for c in checks if c.detail]
    rows, k = [], 0
    for c in checks:
        k += bool(c.detail)
        ref = f"[{k}]" if c.detail else ""
        rows.append((c.name, verdict(c.passed, plain), fmt(check_value(c), 6), c.bound, ref))
    return table(title, ["check", "result", "value", "bound", "note"], rows, plain, notes=notes)


def matrix_text(M) -> str:
    """A 2x2 matrix on one line: [a c; c b]."""
    return f"[{fmt(M[0, 0])} {fmt(M[0, 1])}; {fmt(M[1, 0])} {fmt(M[1, 1])}]"


# ---------------------------------------------------------------------------
# simulate


def _clean(x: float, scale: float) -> float:
    """Rounding noise (|x| < 1e-12 of the run's scale) as 0, for a table only."""
    return 0.0 if abs(x) < 1e-12 * scale else x


def simulation_tables(r, plain: bool = False, x2_star: float | None = None) -> list[FitTable]:
    """A run as a summary table and its event list; ``x2_star`` (the design's) beside the impact."""
    m = r.metrics
    p = r.params
    x1s = [abs(e.x[0]) for e in r.events] + [abs(r.x0[0]), abs(m.final_state[0])]
    x2s = [abs(e.x[1]) for e in r.events] + [abs(r.x0[1]), abs(m.final_state[1])]
    s1 = max([v for v in x1s if math.isfinite(v)] + [1.0])
    s2 = max([v for v in x2s if math.isfinite(v)] + [1.0])
    impact = "no impact from x1 < 0"
    if m.impact_velocity is not None:
        impact = f"{fmt(m.impact_velocity)} mm/s"
        if x2_star is not None:
            impact += f" (x2* = {fmt(x2_star)} mm/s)"
    message = r.message  # the JSON keeps its wording; one jump is "1 jump" here
    if message.endswith(" after 1 jumps"):
        message = message[: -len("jumps")] + "jump"
    rows = [
        ("law / contact / method", f"{r.law} / {r.contact} / {r.method}"),
        ("start x0, q0", f"({fmt(r.x0[0])} mm, {fmt(r.x0[1])} mm/s), q0 = {r.q0}"),
        ("bounced", ("yes, " + str(m.bounces) + " times") if m.bounced else "no"),
        ("jumps", fmt(m.jumps)),
        ("impact velocity", impact),
        ("peak penetration", f"{fmt(m.peak_penetration)} mm"),
        (
            "peak force",
            f"{fmt(m.peak_force)} N"
            + (
                f" (f_c_max {fmt(r.f_c_max)}: {'EXCEEDED' if m.exceeds_f_c_max else 'ok'})"
                if r.f_c_max
                else ""
            ),
        ),
        (
            "force overshoot",
            f"{fmt(100 * m.force_overshoot, 3)} % of f_c^d"
            if m.force_overshoot is not None
            else "-",
        ),
        (
            "settling time (2 %)",
            f"{fmt(m.settling_time)} s" if m.settling_time is not None else "not settled",
        ),
        (
            "final state",
            f"({fmt(_clean(m.final_state[0], s1), 6)} mm, {fmt(_clean(m.final_state[1], s2), 3)}"
            f" mm/s), q = {m.final_q}",
        ),
        ("final force", f"{fmt(m.final_force, 6)} N (set-point {fmt(p.f_c_d)} N)"),
        ("termination", f"{m.termination}: {message}"),
    ]
    t1 = table("hforce simulate", ["", ""], rows, plain, header=False)
    ev = [
        (
            fmt(e.t, 6),
            str(e.j),
            e.kind,
            fmt(_clean(e.x[0], s1), 6),
            fmt(_clean(e.x[1], s2), 6),
            str(e.q),
        )
        for e in r.events[:50]
    ]
    title = "events" + (f" (first 50 of {len(r.events)})" if len(r.events) > 50 else "")
    t2 = table(title, ["t (s)", "j", "kind", "x1 (mm)", "x2 (mm/s)", "q after"], ev, plain)
    return [t1, t2]


def csv_text(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    """CSV text with a header row; floats with repr precision, None as empty."""
    import csv

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for r in rows:
        w.writerow(
            [
                "" if v is None else (repr(float(v)) if isinstance(v, (float, np.floating)) else v)
                for v in r
            ]
        )
    return buf.getvalue()


def simulation_csv(r) -> str:
    """Dense samples of a run: t, j, x1, x2, q, f_c."""
    a = r.arc
    rows = zip(a.dense_t, a.dense_j, a.dense_x[:, 0], a.dense_x[:, 1], a.dense_q, a.dense_f_c)
    return csv_text(
        ["t", "j", "x1", "x2", "q", "f_c"],
        ((t, int(j), x1, x2, int(q), f) for t, j, x1, x2, q, f in rows),
    )


def markdown_table(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    """A GitHub-flavoured Markdown table."""
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    for r in rows:
        out.append("| " + " | ".join(v if isinstance(v, str) else fmt(v) for v in r) + " |")
    return "\n".join(out) + "\n"


# ---------------------------------------------------------------------------
# sweep (Table I)

SWEEP_COLUMNS = (
    "k_c", "k_f", "x1_d", "x1_d paper", "x2*", "x2* paper", "gamma1", "gamma2",
    "H_cl certified", "H_cl simulated", "H_cl first bounce", "H_cl paper",
    "disc simulated", "disc first bounce", "disc paper",
)  # fmt: skip


def _with_dev(value, dev, digits=4) -> str:
    if value is None:
        return "none"
    s = fmt(value, digits)
    if dev is not None:
        s += f" ({100 * dev:+.0f}%)" + ("*" if abs(dev) > 0.05 else "")
    return s


def _ratio_to_printed(value, dev) -> str:
    """A negative frontier against the printed one as a ratio of distances (signed % mislead).

    With value and printed both < 0, ``dev = (value - printed)/|printed|`` gives
    ``value/printed = 1 - dev``: above 1 the start is farther from the surface than printed.
    """
    if value is None:
        return "none"
    s = fmt(value)
    if dev is None:
        return s
    r = 1 - dev
    if not value < 0 or not r > 0:
        return _with_dev(value, dev)
    star = "*" if abs(dev) > 0.05 else ""
    if r >= 1:
        return f"{s} ({r:.3g}x farther){star}"
    return f"{s} ({1 / r:.3g}x closer){star}"


def _frontier_cell(value, first_bounce, dev) -> str:
    """A simulated frontier; with no bounce in the search range it is only a bound (no deviation)."""
    if first_bounce is None:
        return f"<= {fmt(value)} (no bounce in range)"
    return _ratio_to_printed(value, dev)


def sweep_cells(r) -> list[str]:
    """One Table I row as strings, deviations from the paper in parentheses, '*' over 5 %."""
    p = r.paper or {}
    dv = r.deviation or {}
    return [
        fmt(r.k_c), fmt(r.k_f) + ("" if p.get("k_f") in (None, r.k_f) else f" (printed {fmt(p['k_f'])})"),
        _with_dev(r.x1_d, dv.get("x1_d"), 5), fmt(p.get("x1_d"), 5) if p else "-",
        _with_dev(r.x2_star, dv.get("x2_star"), 5), fmt(p.get("x2_star"), 5) if p else "-",
        fmt(r.gamma1), fmt(r.gamma2),
        _ratio_to_printed(r.hcl_certified, dv.get("hcl_certified")), _frontier_cell(r.hcl_simulated, r.hcl_first_bounce, dv.get("hcl_simulated")),
        fmt(r.hcl_first_bounce) if r.hcl_first_bounce is not None else "none", fmt(p.get("hcl")) if p else "-",
        _frontier_cell(r.disc_simulated, r.disc_first_bounce, dv.get("disc_simulated")),
        fmt(r.disc_first_bounce) if r.disc_first_bounce is not None else "none", fmt(p.get("disc")) if p else "-",
    ]  # fmt: skip


def sweep_table(rows, plain: bool = False, title: str = "Table I, regenerated") -> FitTable:
    """The whole of Table I in one table (wide: for files and wide terminals)."""
    return table(title, SWEEP_COLUMNS, [sweep_cells(r) for r in rows], plain)


def sweep_tables(rows, plain: bool = False) -> list[FitTable]:
    """Table I as two narrower tables: the design columns, then the frontier columns (mm)."""
    cells = [sweep_cells(r) for r in rows]
    design_cols = [0, 1, 2, 3, 4, 5, 6, 7]
    frontier_cols = [0, 8, 9, 10, 11, 12, 13, 14]
    pick = lambda idx: ([SWEEP_COLUMNS[i] for i in idx], [[c[i] for i in idx] for c in cells])  # noqa: E731
    h1, r1 = pick(design_cols)
    h2, r2 = pick(frontier_cols)
    note = (
        " (starts x1^0 < 0 in mm; in parentheses the distance against the paper's, * over 5 % off)"
    )
    return [
        table("Table I, regenerated: design", h1, r1, plain),
        table("Table I, regenerated: no-bounce frontiers" + note, h2, r2, plain),
    ]


def sweep_fixed_table(rows, plain: bool = False) -> FitTable:
    """``sweep --design``: where the one fixed controller stops working, row by row (mm).

    Parameters
    ----------
    rows : sequence of Row
        Sweep rows with ``fixed``.
    plain : bool
        Plain ASCII (not a terminal).

    Returns
    -------
    Table
    """
    out = []
    for r in rows:
        f = r.fixed
        cert = "-" if f["hcl_certified"] is None else fmt(f["hcl_certified"])
        out.append([
            fmt(r.k_c), verdict(f["design_ok"], plain), fmt(f["x2_star"]) if f["x2_star"] is not None else "-",
            cert, fmt(f["hcl_simulated"]), fmt(r.hcl_simulated), ", ".join(f["failed_checks"]) or "-",
        ])  # fmt: skip
    cols = [
        "k_c",
        "fixed: checks",
        "fixed: x2*",
        "fixed: certified",
        "fixed: simulated",
        "per-row: simulated",
        "fixed: failing checks",
    ]
    return table(
        "one fixed controller (--design) across the rows, beside the per-row designs",
        cols,
        out,
        plain,
    )


def sweep_markdown(rows) -> str:
    return markdown_table(SWEEP_COLUMNS, [sweep_cells(r) for r in rows])


SWEEP_CSV_KEYS = (
    "k_c", "b_c", "f_c_d", "k_f", "k_p", "k_d", "x1_d", "x2_star", "gamma1", "gamma2",
    "hcl_certified", "hcl_simulated", "hcl_first_bounce", "disc_simulated", "disc_first_bounce",
)  # fmt: skip


def sweep_csv(rows) -> str:
    hdr = list(SWEEP_CSV_KEYS) + [
        "paper_x1_d",
        "paper_x2_star",
        "paper_k_f",
        "paper_hcl",
        "paper_disc",
    ]
    out = []
    for r in rows:
        d = r.to_dict()
        p = r.paper or {}
        out.append(
            [d[k] for k in SWEEP_CSV_KEYS]
            + [p.get(k) for k in ("x1_d", "x2_star", "k_f", "hcl", "disc")]
        )
    return csv_text(hdr, out)


def noise_table(res, title: str, plain: bool = False) -> FitTable:
    """The noise study as one table: a row per (law, sigma) cell.

    A false detection is a switch to force control while the true x1 < 0
    (in free air); an impact > x2* is a first contact faster than the design
    certifies (``-`` without x2*).

    Parameters
    ----------
    res : sequence of NoiseCell
        The study's cells.
    title : str
        The table's title.
    plain : bool
        Plain ASCII (not a terminal).

    Returns
    -------
    Table
    """
    cols = [
        "law", "sigma (N)", "runs", "bounce rate", "switches mean", "switches max",
        "f_c error mean (N)", "f_c error sd (N)", "peak f_c max (N)", "share > f_c_max",
        "impact max (mm/s)", "runs with a false detection", "false detections per run",
        "runs with impact > x2*",
    ]  # fmt: skip
    rows = [
        (
            r.law,
            r.sigma,
            r.runs,
            r.bounce_rate,
            r.switches_mean,
            r.switches_max,
            r.force_error_mean,
            r.force_error_sd,
            r.peak_force_max,
            r.exceed_rate,
            r.impact_velocity_max,
            r.false_detection_runs,
            r.false_detections_mean,
            r.impacts_above_x2_star,
        )  # fmt: skip
        for r in res
    ]
    if any(r.diverged_rate > 0 for r in res):  # the loop blew up: say how often
        cols.append("diverged")
        rows = [(*row, r.diverged_rate) for row, r in zip(rows, res)]
    return table(title, cols, rows, plain=plain)


def verify_tables(rep, plain: bool = False) -> list[FitTable]:
    """The verification as two tables: the controller with where each key came from, then the checks.

    Parameters
    ----------
    rep : VerifyReport
        The verification.
    plain : bool
        Plain ASCII (not a terminal).

    Returns
    -------
    list of Table
    """
    d = rep.design
    values = {**d.controller_dict(), "P_f": d.P_f}

    def source(k: str) -> str:
        if k in d.given:
            return "given"
        return "default (Sec. VII)" if k in ("k_p", "k_d") else "synthesised (Sec. V)"

    rows = [(k, matrix_text(v) if k == "P_f" else fmt(v, 6), source(k)) for k, v in values.items()]
    rows.append(("given", ", ".join(d.given) or "-", ""))
    rows.append(("synthesised", ", ".join(d.synthesised) or "-", ""))
    title = f"hforce verify: {d.source}" + ("" if rep.law == "hybrid" else f", law {rep.law}")
    out = [table(title, ["key", "value", "source"], rows, plain)]
    if not d.robot.ideal or rep.rate_min is not None:
        out.append(robot_table(d.robot, rep.rate_min, rep.evidence.get("robot"), plain))
    out.append(
        checks_table(rep.checks, plain, title=f"checks: {'all pass' if rep.ok else 'FAILED'}")
    )
    return out


def robot_table(robot, rate_min=None, evidence=None, plain: bool = False) -> FitTable:
    """The robot model, rate_min and the worst robot run, as one key/value table.

    Parameters
    ----------
    robot : Robot
        The robot model.
    rate_min : RateMin, optional
        The lowest working rate.
    evidence : dict, optional
        ``robot_evidence``'s JSON evidence (for the worst case).
    plain : bool
        Plain ASCII (not a terminal).

    Returns
    -------
    Table
    """
    r = robot.to_dict()
    rows = [
        ("mass", f"{fmt(robot.mass, 6)} N s^2/mm" + (" (the paper's unit mass)" if robot.mass == 1.0 else f" = {fmt(robot.mass * 1e3, 6)} kg")),
        ("rate", "continuous" if robot.rate is None else f"{fmt(robot.rate, 6)} Hz"),
        ("delay", f"{fmt(r['delay'], 6)} s" + ("" if r["delay_samples"] is None else f" ({fmt(r['delay_samples'], 6)} samples)")),
        ("filter", robot.filter.describe(robot.rate)),
        ("bias", f"{fmt(robot.bias, 6)} N"),
        ("u_max", "none" if r["u_max"] is None else f"{fmt(robot.u_max, 6)} N"),
        ("contact", robot.contact + "".join(f", {k} {fmt(v, 6)}" for k, v in robot.contact_params)),
    ]  # fmt: skip
    if rate_min is not None:
        value = (
            f"none up to {fmt(rate_min.high, 6)} Hz"
            if rate_min.rate is None
            else (
                f"<= {fmt(rate_min.rate, 6)} Hz"
                if rate_min.at_bottom
                else f"{fmt(rate_min.rate, 6)} Hz"
            )
        )
        rows.append(
            (
                "rate_min",
                f"{value} (bisection, tol {rate_min.tol:g} relative; {rate_min.runs} certified starts per rate)",
            )
        )
    worst = (evidence or {}).get("worst")
    if worst:
        what = (
            f"{worst['bounces']} bounce(s)"
            if worst["bounced"]
            else ("unsettled" if not worst["settled"] else "no bounce")
        )
        start = f"({fmt(worst['x0'][0], 6)}, {fmt(worst['x0'][1], 6)})"
        rows.append(
            (
                "worst run",
                f"from {start}: {what}, peak {fmt(worst['peak_force'], 6)} N, final {fmt(worst['final_force'], 6)} N",
            )
        )
    return table("robot", ["key", "value"], rows, plain)


def robust_tables(r, plain: bool = False, command: str = "design") -> list[FitTable]:
    """A robust design: the box and its shared controller, then every check with its coverage.

    Parameters
    ----------
    r : RobustDesign
        The design over the box.
    plain : bool
        Plain ASCII (not a terminal).
    command : str
        The command, for the title.

    Returns
    -------
    list of Table
    """
    (k_lo, k_hi), (b_lo, b_hi) = r.box
    rows = [
        ("box", f"k_c in [{fmt(k_lo, 6)}, {fmt(k_hi, 6)}] N/mm, b_c in [{fmt(b_lo, 6)}, {fmt(b_hi, 6)}] N s/mm"),
        ("checked on", f"{r.grid} x {r.grid} surfaces (geometric, corners included)" if r.grid > 1 else "one surface"),
        ("objective", r.objective),
    ]  # fmt: skip
    if r.controller is not None:
        rows += [(k, fmt(v, 6)) for k, v in r.controller.items()]
        rows.append(("x2* worst", f"{fmt(r.x2_star_worst, 6)} mm/s (every surface certifies it)"))
    if r.conflict:
        rows.append(("conflict", r.conflict))
    if r.subrange is not None:
        (a, b), (c, e) = r.subrange
        rows.append(
            (
                "sub-box that admits one",
                f"k_c in [{fmt(a, 6)}, {fmt(b, 6)}], b_c in [{fmt(c, 6)}, {fmt(e, 6)}] "
                "(checked on a 3 x 3 grid)",
            )
        )
    out = [table(f"hforce {command} over a box: {r.source}", ["key", "value"], rows, plain)]
    if r.checks:
        crow = [
            (c.name, verdict(c.passed, plain), c.coverage, f"k_c {fmt(c.worst['k_c'], 4)}, b_c {fmt(c.worst['b_c'], 4)}: {fmt(_worst_value(c), 4)}", c.detail)
            for c in r.checks
        ]  # fmt: skip
        out.append(
            table(
                f"checks over the box: {'all pass' if r.ok else 'FAILED'}",
                ["check", "result", "coverage", "worst surface", "detail"],
                crow,
                plain,
            )
        )
    return out


def basin_table(results, design, grid, q0: int, plain: bool = False) -> FitTable:
    """The basin study as one table: a row per law.

    Parameters
    ----------
    results : sequence of BasinResult
        One per law.
    design : Design
        The design (for its source).
    grid : Grid
        The grid of initial states.
    q0 : int
        The initial mode of every run.
    plain : bool
        Plain ASCII (not a terminal).

    Returns
    -------
    Table
    """
    cols = [
        "law", "no bounce", "no bounce & converged", "certified", "certified bounced",
        "certified not converged", "certified set",
    ]  # fmt: skip
    rows = [
        (
            r.law,
            r.no_bounce_fraction,
            r.success_fraction,
            r.certified_fraction,
            r.certified_bounced,
            r.certified_not_converged,
            r.certificate,
        )  # fmt: skip
        for r in results
    ]
    title = (
        f"hforce basin: {design.source}, q0 = {q0}, {grid.describe()}, "
        f"x1 in [{grid.x1[0]:.4g}, {grid.x1[1]:.4g}] mm, x2 in [{grid.x2[0]:.4g}, {grid.x2[1]:.4g}] mm/s"
    )
    return table(title, cols, rows, plain=plain)


# ---------------------------------------------------------------------------
# HTML: one self-contained page (inline CSS, images as data URIs, no fetches)

_CSS = """
body{font:15px/1.45 system-ui,-apple-system,'Segoe UI',sans-serif;margin:2em auto;max-width:72em;color:#1d1d1f;padding:0 1em}
h1{font-size:1.6em;margin-bottom:.2em}h2{font-size:1.25em;border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:2em}
table{border-collapse:collapse;margin:.6em 0 1em;font-size:.92em}td,th{border:1px solid #d0d0d0;padding:.25em .55em;vertical-align:top;text-align:left}
th{background:#f3f3f3}td.num{text-align:right;white-space:nowrap;font-variant-numeric:tabular-nums}
.pass{color:#11703a;font-weight:600}.fail{color:#b3261e;font-weight:600}
.meta{color:#555;font-size:.9em}.meta code{font-size:.95em}img{max-width:100%;height:auto;border:1px solid #e4e4e4}
@media print{body{max-width:none}h2{page-break-after:avoid}img{page-break-inside:avoid}}
"""

# Marks, for a browser test, how many images decoded (inline: nothing is fetched).
_SCRIPT = (
    "window.addEventListener('load',function(){var im=document.images,ok=0;"
    "for(var i=0;i<im.length;i++){if(im[i].complete&&im[i].naturalWidth>0)ok++;}"
    "document.body.setAttribute('data-images',ok+'/'+im.length);});"
)


def _esc(x: Any) -> str:
    import html

    return html.escape(str(x), quote=True)


def _html_table(headers: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    """An HTML table; numbers right-aligned and never wrapped, verdicts coloured."""
    out = ["<table><tr>" + "".join(f"<th>{_esc(h)}</th>" for h in headers) + "</tr>"]
    for row in rows:
        cells = []
        for v in row:
            if v in ("PASS", "FAIL"):
                cells.append(f'<td class="{v.lower()}">{v}</td>')
            elif isinstance(v, (int, float)) and not isinstance(v, bool):
                cells.append(f'<td class="num">{_esc(fmt(v, 6))}</td>')
            else:
                cells.append(f"<td>{_esc(v)}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    return "".join(out) + "</table>"


def _img(png: bytes, alt: str) -> str:
    import base64

    return f'<p><img alt="{_esc(alt)}" src="data:image/png;base64,{base64.b64encode(png).decode()}"></p>'


def _checks_html(checks) -> str:
    return _html_table(
        ["check", "result", "value", "bound", "detail"],
        [(c.name, "PASS" if c.passed else "FAIL", "-" if c.value is None else check_value(c), c.bound, c.detail) for c in checks],
    )  # fmt: skip


def html_report(dossier, command: str, version: str) -> str:
    """The design report as one self-contained HTML page.

    Parameters
    ----------
    dossier : Dossier
        What :func:`hybridforce.studies.dossier.build` computed.
    command : str
        The exact command that made it (for the header).
    version : str
        The tool's version.

    Returns
    -------
    str
        The page: inline CSS, images as data URIs, no external reference.
    """
    import json

    d, run, rep = dossier.design, dossier.run, dossier.verify
    parts = [
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
        f"<title>hforce design report: {_esc(dossier.source)}</title><style>{_CSS}</style></head><body>",
        f"<h1>Hybrid force control: design report</h1><p class='meta'>hybridforce {_esc(version)} · input "
        f"<code>{_esc(dossier.source)}</code> ({_esc(dossier.digest)}) · made by <code>{_esc(command)}</code></p>",
        f"<p><b>Verdict:</b> the design {'passes' if d.ok else 'fails'} its checks "
        f"(<span class='{'pass' if d.ok else 'fail'}'>{'PASS' if d.ok else 'FAIL'}</span>); verification "
        f"<span class='{'pass' if rep.ok else 'fail'}'>{'PASS' if rep.ok else 'FAIL'}</span>.</p>",
        "<h2>Environment and robot</h2>",
        _html_table(["key", "value"], [("k_c (N/mm)", d.k_c), ("b_c (N s/mm)", d.b_c), ("f_c^d (N)", d.f_c_d),
                                       ("f_c_max (N)", "-" if d.f_c_max is None else d.f_c_max)]
                    + [(k, "-" if v is None else (json.dumps(v) if isinstance(v, dict) else v)) for k, v in d.robot.to_dict().items()]),
        "<h2>Design (Section V)</h2>",
        _html_table(["key", "value", "source"], [(k, v, "given" if k in d.given else "synthesised") for k, v in d.controller_dict().items()]
                    + [("x2* (mm/s)", d.x2_star, "item d)"), ("r_max", d.r_max, "Lemma 5.1"), ("rho", d.rho, d.rho_rule)]),
        _checks_html(d.checks),
        "<h2>The Fig. 7 run</h2>",
        _html_table(["quantity", "value"], [
            ("start (mm, mm/s)", f"({fmt(run.x0[0], 6)}, {fmt(run.x0[1], 6)})"), ("bounced", "yes" if run.metrics.bounced else "no"),
            ("jumps", run.metrics.jumps), ("impact velocity (mm/s)", run.metrics.impact_velocity if run.metrics.impact_velocity is not None else "-"),
            ("peak force (N)", run.metrics.peak_force), ("settling time (s)", run.metrics.settling_time if run.metrics.settling_time is not None else "-"),
        ]),
        _img(dossier.figures["run"], "Fig. 7: phase plane and time plots"),
    ]  # fmt: skip
    if dossier.basin:
        parts.append("<h2>Basin of the set-point, with the certified sets</h2>")
        parts.append(_html_table(
            ["law", "no bounce", "no bounce & converged", "certified", "certified bounced", "certified set"],
            [(r.law, r.no_bounce_fraction, r.success_fraction, r.certified_fraction, r.certified_bounced, r.certificate) for r in dossier.basin],
        ))  # fmt: skip
        parts.append(_img(dossier.figures["basin"], "basin map"))
    if dossier.noise:
        parts.append("<h2>Measurement noise (sampled at 1 kHz)</h2>")
        parts.append(_html_table(
            ["law", "sigma (N)", "runs", "bounce rate", "switches (mean)", "force error sd (N)", "peak force (N)", "impact velocity max (mm/s)",
             "runs with a false detection (q = 1 at x1 < 0)", "runs with impact > x2*"],
            [(r.law, r.sigma, r.runs, r.bounce_rate, r.switches_mean, r.force_error_sd, r.peak_force_max,
              "-" if r.impact_velocity_max is None else r.impact_velocity_max, r.false_detection_runs,
              "-" if r.impacts_above_x2_star is None else r.impacts_above_x2_star) for r in dossier.noise],
        ))  # fmt: skip
        parts.append(_img(dossier.figures["noise"], "noise study"))
    parts.append("<h2>Verification</h2>")
    parts.append(_checks_html(rep.checks))
    if rep.rate_min is not None:
        rm = rep.rate_min
        parts.append(f"<p>rate_min: {'none up to ' + fmt(rm.high, 6) if rm.rate is None else fmt(rm.rate, 6)} Hz "
                     f"(bisection, tolerance {rm.tol:g} relative).</p>")  # fmt: skip
    if dossier.sweep:
        parts.append("<h2>Table I, regenerated beside the printed numbers</h2>")
        parts.append(_html_table(SWEEP_COLUMNS, [sweep_cells(r) for r in dossier.sweep]))
    parts.append(f"<script>{_SCRIPT}</script></body></html>")
    return "\n".join(parts)
