"""The table of ``hforce verify --suggest``: what changed, from what to what, and why."""

from __future__ import annotations

from hybridforce.output.formats import fmt
from hybridforce.output.terminal import FitTable, table

__all__ = ["suggestion_table"]


def _value(v) -> str:
    """A controller value: a number, or P_f as ``[a c; c b]``."""
    if isinstance(v, list):
        return f"[{fmt(v[0][0])} {fmt(v[0][1])}; {fmt(v[1][0])} {fmt(v[1][1])}]"
    return fmt(v, 6)


def suggestion_table(s, plain: bool = False, output=None) -> FitTable:
    """The suggestion as one table: each changed key, was, now, its relative change and why.

    Parameters
    ----------
    s : Suggestion or None
        :func:`hybridforce.studies.suggest.suggest`'s answer (None: the design passes).
    plain : bool
        Plain ASCII (not a terminal).
    output : path, optional
        Where ``-o`` wrote the suggested design (named in the last note).

    Returns
    -------
    FitTable
    """
    if s is None:
        return table(
            "suggestion: none needed, the design passes verify",
            ["key", "was", "now", "change", "repairs"],
            [],
            plain,
        )
    rows, notes = [], []
    for c in s.changes:
        change = "-" if c.relative is None else f"{100 * c.relative:.3g} %"
        why = "; ".join(c.repairs) if c.given else "synthesised: follows the keys changed"
        if c.note:
            notes.append(f"{c.key}: {c.note}")
        rows.append((c.key, _value(c.was), _value(c.now), change, why or "-"))
    if s.ok:
        title = (
            f"suggestion: passes verify (relative change {s.relative_change:.3g}; "
            f"released {', '.join(s.released)})"
        )
    else:
        title = "suggestion: FAILED, no release of the given keys passes verify"
        failing = [c.name for c in s.report.checks if not c.passed]
        notes.append("the fully synthesised design still fails: " + "; ".join(failing))
    if output is not None:
        notes.append(f"written to {output}; check it with: hforce verify {output}")
    return table(title, ["key", "was", "now", "change", "repairs"], rows, plain, notes=notes)
