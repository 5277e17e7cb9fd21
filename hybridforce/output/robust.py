"""The tables of a robust design: a box of surfaces, its one controller, every check's coverage."""

from __future__ import annotations

import math
from typing import Any

from hybridforce.output.formats import fmt
from hybridforce.output.tables import clean_value
from hybridforce.output.terminal import FitTable, table, verdict_cell

__all__ = ["robust_tables", "worst_value"]


def worst_value(c) -> Any:
    """A robust check's worst value as a table shows it (rounding noise as 0).

    Parameters
    ----------
    c : RobustCheck
        The check over the box.

    Returns
    -------
    Any
        Its worst value, 0 where it is within 1e-12 of the check's scale.
    """
    v, scale = c.worst.get("value"), getattr(c, "scale", None)
    if scale is None or not isinstance(v, float) or not math.isfinite(v):
        return v
    return clean_value(v, abs(scale))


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
            (c.name, verdict_cell(c.passed, plain), c.coverage, f"k_c {fmt(c.worst['k_c'], 4)}, b_c {fmt(c.worst['b_c'], 4)}: {fmt(worst_value(c), 4)}", c.detail)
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
