"""``hforce tune``'s tables: the baseline design beside the tuned one, the constraints, the front.

No numerics here: every number comes from :class:`~hybridforce.studies.tune.TuneResult`.
"""

from __future__ import annotations

import math

from hybridforce.output.formats import fmt
from hybridforce.output.terminal import FitTable, table, verdict_cell
from hybridforce.studies.tune import objective_value

__all__ = ["tune_tables"]


def _d_cert(c) -> str:
    v = c.d_cert
    return "unbounded" if v == math.inf else fmt(v)


def _settle(c) -> str:
    if c.settling_time is None:
        return "bounces" if c.bounced else ("-" if c.bounced is None else "not settled")
    return fmt(c.settling_time)


def _value(v: float, objective: str) -> str:
    if objective == "distance" and v == math.inf:
        return "unbounded"
    return fmt(v)


def tune_tables(r, plain: bool = False) -> list[FitTable]:
    """The tune result: baseline and tuned side by side, the constraints, the Pareto front.

    Parameters
    ----------
    r : TuneResult
        The result of :func:`hybridforce.studies.tune.tune`.
    plain : bool
        Plain ASCII (not a terminal).

    Returns
    -------
    list of FitTable
        The comparison, the constraints with their verdicts, and the Pareto front.
    """
    tuned = r.tuned or r.best
    label = "tuned" if r.tuned is not None else "best reached (infeasible)"
    lim = r.constraints
    with_rate = lim["rate_max"] is not None
    base, new = r.baseline, tuned
    rows = [
        ("k_p", "N/mm", fmt(_k(base, "k_p")), fmt(_k(new, "k_p"))),
        ("k_d", "N s/mm", fmt(_k(base, "k_d")), fmt(_k(new, "k_d"))),
        ("k_f", "", fmt(_k(base, "k_f")), fmt(_k(new, "k_f"))),
        ("k_v", "N s/mm", fmt(_k(base, "k_v")), fmt(_k(new, "k_v"))),
        ("x1_d", "mm", fmt(_k(base, "x1_d")), fmt(_k(new, "x1_d"))),
        ("gamma1, gamma2", "N", _pair(base, "gamma1", "gamma2"), _pair(new, "gamma1", "gamma2")),
        ("rho", "", fmt(_k(base, "rho")), fmt(_k(new, "rho"))),
        ("zeta_F", "", fmt(base.zeta_F), fmt(new.zeta_F)),
        ("settling time (simulated)", "s", _settle(base), _settle(new)),
        ("d_cert", "mm", _d_cert(base), _d_cert(new)),
        ("x2*", "mm/s", fmt(base.x2_star), fmt(new.x2_star)),
    ]
    if with_rate or base.rate_min_done:
        rows.append(("rate_min", "Hz", fmt(base.rate_min), fmt(new.rate_min)))
    rows.append(
        (
            f"objective: {r.objective}",
            {"distance": "mm", "impact": "mm/s", "settling": "s"}[r.objective],
            _value(r.baseline_value, r.objective),
            _value(r.value, r.objective),
        )
    )
    rows.append(
        ("passes every constraint", "", _first_failed(base), "yes" if r.ok else _first_failed(new))
    )
    notes = [
        f"{r.evaluations} designs evaluated (seed {r.seed}, budget {r.budget}); the settling time "
        "is simulated from rest at 0.9 d_cert (10 x1_d where K0 is unbounded), the approach "
        "included, " + ("on the robot's sampled loop" if with_rate else "on the exact loop"),
    ]
    if r.binding:
        notes.append(f"infeasible: {r.binding}")
    compare = table(
        f"hforce tune: the file's design and the {label} one ({r.objective})",
        ["quantity", "unit", "baseline (the file)", label],
        rows,
        plain=plain,
        notes=notes,
        nowrap=(1, 2, 3),
    )
    cons = [
        ("every design check passes (Section V, Remark 5.2, f_c_max)", "Design.ok", "yes"),
        ("zeta_F", f">= {fmt(lim['damping_min'])}", fmt(new.zeta_F)),
        ("no bounce from the certified start", "0 bounces", _bounce(new)),
        ("force settling time", f"<= {fmt(lim['settling_time'])} s", _settle(new)),
    ]
    if with_rate:
        cons.append(("rate_min", f"<= {fmt(lim['rate_max'])} Hz", fmt(new.rate_min)))
    cons.append(("hforce verify of the design file", "exit 0", "yes" if r.ok else "-"))
    stage = 6 if r.ok else new.stage
    order = [0, 1, 2, 3] + ([4] if with_rate else []) + [5]
    cons_rows = [(*row, verdict_cell(stage > i, plain)) for row, i in zip(cons, order, strict=True)]
    out = [
        compare,
        table(
            f"constraints ({label})",
            ["constraint", "bound", "value", "verdict"],
            cons_rows,
            plain=plain,
        ),
    ]
    if r.pareto:
        cols = [f"{r.objective}", "settling time (s)", "d_cert (mm)", "x2* (mm/s)", "zeta_F"]
        if with_rate:
            cols.append("rate_min (Hz)")
        prow = []
        for c in r.pareto:
            row = [
                _value(objective_value(c, r.objective), r.objective),
                _settle(c),
                _d_cert(c),
                fmt(c.x2_star),
                fmt(c.zeta_F),
            ]
            if with_rate:
                row.append(fmt(c.rate_min))
            prow.append(row)
        out.append(
            table("Pareto front (feasible designs before rate_min)", cols, prow, plain=plain)
        )
    return out


def _k(c, key: str):
    d = c.design
    return None if d is None else getattr(d, key)


def _pair(c, a: str, b: str) -> str:
    return f"{fmt(_k(c, a))}, {fmt(_k(c, b))}"


def _bounce(c) -> str:
    return "-" if c.bounced is None else ("bounces" if c.bounced else "none")


def _first_failed(c) -> str:
    if c.failed is None:
        return "yes"
    return f"no: {c.failed}" + (f" ({c.detail})" if c.detail else "")
