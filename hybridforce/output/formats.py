"""Results -> text that is not a terminal table: JSON, numbers, CSV, Markdown, Table I's cells.

No numerics here: :func:`fmt` is how every table, page and file writes a
number, :func:`sweep_cells` how a Table I row reads beside the paper's.
"""

from __future__ import annotations

import io
import math
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

__all__ = [
    "SWEEP_COLUMNS",
    "SWEEP_CSV_KEYS",
    "csv_text",
    "fmt",
    "jsonable",
    "markdown_table",
    "simulation_csv",
    "sweep_cells",
    "sweep_csv",
    "sweep_markdown",
    "to_json",
]


def jsonable(obj: Any) -> Any:
    """Plain JSON values: numpy to Python, non-finite floats to null, tuples to lists.

    Parameters
    ----------
    obj : Any
        A value, recursing through dicts, lists, tuples and ndarrays; values of
        other types (str, None, ...) are returned as they are.

    Returns
    -------
    Any
        The same structure with dict keys as str, numpy scalars and arrays as
        Python numbers and lists, and NaN/inf as None.
    """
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
    """One JSON document (strict: no NaN), for stdout.

    Parameters
    ----------
    obj : Any
        The value, made plain by :func:`jsonable`.

    Returns
    -------
    str
        The JSON text, indented by 2, without a trailing newline.
    """
    import json  # here, not at the top: the text tables need neither json nor csv

    return json.dumps(jsonable(obj), indent=2, allow_nan=False)


def fmt(x: Any, digits: int = 4) -> str:
    """A number for a table: 4 significant digits, '-' for None/NaN.

    Parameters
    ----------
    x : Any
        The value: None, a bool, an int, a float (Python or numpy), or anything
        else (written with ``str``).
    digits : int
        Significant digits of a float.

    Returns
    -------
    str
        '-' for None and non-finite floats, 'yes'/'no' for a bool, the integer
        for an int, ``{x:.{digits}g}`` for a float, else ``str(x)``.
    """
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


def csv_text(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    """CSV text with a header row; floats with repr precision, None as empty.

    Parameters
    ----------
    header : sequence of str
        The column names.
    rows : iterable of sequence
        The rows, one value per column.

    Returns
    -------
    str
        The CSV text, lines ending in ``\\n``.
    """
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
    """Dense samples of a run: t, j, x1, x2, q, f_c.

    Parameters
    ----------
    r : SimulationResult
        The run; its arc's ``dense_*`` samples are written (no rows when it
        was run without dense output).

    Returns
    -------
    str
        CSV text (:func:`csv_text`): one row per sample, t (s), j, x1 (mm),
        x2 (mm/s), q, f_c (N).
    """
    a = r.arc
    rows = zip(a.dense_t, a.dense_j, a.dense_x[:, 0], a.dense_x[:, 1], a.dense_q, a.dense_f_c)
    return csv_text(
        ["t", "j", "x1", "x2", "q", "f_c"],
        ((t, int(j), x1, x2, int(q), f) for t, j, x1, x2, q, f in rows),
    )


def markdown_table(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    """A GitHub-flavoured Markdown table.

    Parameters
    ----------
    header : sequence of str
        The column names.
    rows : iterable of sequence
        The rows; a str cell is written as it is, any other through :func:`fmt`.

    Returns
    -------
    str
        The table, one line per row, ending in a newline.
    """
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
        pct = round(100 * dev)
        s += (f" ({pct:+d}%)" if pct else " (0%)") + ("*" if abs(dev) > 0.05 else "")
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
    """One Table I row as strings, deviations from the paper in parentheses, '*' over 5 %.

    Parameters
    ----------
    r : Row
        A row of :func:`hybridforce.studies.sweep.sweep`; its ``paper`` and
        ``deviation`` give the printed values and the relative deviations.

    Returns
    -------
    list of str
        One cell per column of :data:`SWEEP_COLUMNS`. Negative frontiers are
        set against the printed ones as ratios ("1.2x farther"), a frontier
        with no bounce in the search range as a bound, a missing value as
        "none" (or "-" where the row is not the paper's).
    """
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


def sweep_markdown(rows) -> str:
    """Table I (:data:`SWEEP_COLUMNS`, :func:`sweep_cells`) as a Markdown table.

    Parameters
    ----------
    rows : iterable of Row
        The rows of :func:`hybridforce.studies.sweep.sweep`.

    Returns
    -------
    str
        The Markdown table (:func:`markdown_table`).
    """
    return markdown_table(SWEEP_COLUMNS, [sweep_cells(r) for r in rows])


SWEEP_CSV_KEYS = (
    "k_c", "b_c", "f_c_d", "k_f", "k_p", "k_d", "x1_d", "x2_star", "gamma1", "gamma2",
    "hcl_certified", "hcl_simulated", "hcl_first_bounce", "disc_simulated", "disc_first_bounce",
)  # fmt: skip


def sweep_csv(rows) -> str:
    """Table I as CSV: the row values (:data:`SWEEP_CSV_KEYS`), then the paper's printed ones.

    Parameters
    ----------
    rows : iterable of Row
        The rows of :func:`hybridforce.studies.sweep.sweep`.

    Returns
    -------
    str
        CSV text (:func:`csv_text`) with the columns of :data:`SWEEP_CSV_KEYS`
        and ``paper_x1_d``, ``paper_x2_star``, ``paper_k_f``, ``paper_hcl``,
        ``paper_disc`` (empty where the row is not the paper's).
    """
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
