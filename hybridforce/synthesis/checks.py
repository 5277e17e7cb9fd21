"""Every condition a design of Section V relies on, each a :class:`Check` with its value and bound.

:func:`hybridforce.synthesis.design.design` builds the design's parts and asks
this module for its checks: Lemma 5.1 and items a)-e) (:func:`section_checks`),
Remark 5.2 and f_c_max over the certified impacts (:func:`certificate_checks`),
the loops' dynamics when the file asks for them (:func:`dynamics_checks`), the
numbers being finite (:func:`finite_check`) and the switching law's own
(:func:`law_checks`). A check never raises: an infeasible design fails them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hybridforce.config.model import ControllerSpec
from hybridforce.core.laws import LAWS
from hybridforce.core.model import LoopParams
from hybridforce.synthesis.certify import SWITCH_TOL
from hybridforce.synthesis.lyapunov import min_over_level_set

__all__ = [
    "CHECK_DAMPING",
    "CHECK_FINITE",
    "CHECK_PEAK",
    "CHECK_SETTLING",
    "CHECK_SWITCH",
    "Check",
    "certificate_checks",
    "dynamics_checks",
    "finite_check",
    "fmt6",
    "law_checks",
    "rel_tol",
    "section_checks",
    "slack_above",
    "slack_below",
    "slack_in",
]


def fmt6(x: float) -> str:
    """A number in a check's bound or detail: 6 significant digits.

    Parameters
    ----------
    x : float

    Returns
    -------
    str
    """
    return f"{x:.6g}"


def rel_tol(scale: float) -> float:
    """The rounding slack of a check on a value of size ``scale``: 1e-9 of it.

    Parameters
    ----------
    scale : float

    Returns
    -------
    float
    """
    return 1e-9 * max(abs(scale), 1e-300)


def slack_below(value: float, bound: float) -> float:
    """The margin of ``value < bound``: (bound - value) / |bound|, positive when it holds.

    Parameters
    ----------
    value, bound : float

    Returns
    -------
    float
    """
    return (bound - value) / max(abs(bound), 1e-300)


def slack_above(value: float, bound: float) -> float:
    """The margin of ``value > bound``: (value - bound) / |bound|, positive when it holds.

    Parameters
    ----------
    value, bound : float

    Returns
    -------
    float
    """
    return (value - bound) / max(abs(bound), 1e-300)


def slack_in(value: float, low: float, high: float) -> float:
    """The margin of ``low <= value <= high``: the distance to the nearer end over the width.

    At most 0.5 (the middle), negative outside.

    Parameters
    ----------
    value, low, high : float

    Returns
    -------
    float
    """
    width = high - low
    if not width > 0:
        return -1.0 if not low <= value <= high else 0.0
    return min(value - low, high - value) / width


@dataclass(frozen=True)
class Check:
    """One condition the design relies on: name, verdict, value and its bound.

    ``scale`` (optional, not in the JSON) is the size the value is measured
    against, in its unit: a value within 1e-12 of it is rounding noise, which
    the tables show as 0 (the JSON keeps the raw value).

    ``margin`` (optional, not in the JSON) is the check's signed relative
    slack, dimensionless: positive when it passes, negative when it fails,
    0 on the bound (:func:`slack_below`, :func:`slack_above`, :func:`slack_in`;
    a check counting failing runs: minus the fraction that fail). None when
    the check has no such number: an identity checked to rounding (eq. (9)),
    a bound met by construction (L_VF(r_max) touches x1 = 0: r_max is its
    largest level inside), positive definiteness and rho inside its interval
    (rho is P_f's free parameter, chosen per surface: where it sits trades x2*
    against the decay rate, it is not a distance to failure), a count that
    is 0. The
    worst margin of a surface of a box is the smallest of its checks'
    (:func:`hybridforce.synthesis.robust.surface_margin`).
    """

    name: str
    passed: bool
    value: float | None
    bound: str
    detail: str = ""
    scale: float | None = None
    margin: float | None = None

    def to_dict(self) -> dict:
        """The JSON form: ``{name, passed, value, bound, detail}``."""
        return {
            "name": self.name,
            "passed": self.passed,
            "value": self.value,
            "bound": self.bound,
            "detail": self.detail,
        }


def section_checks(cfg, ctl: ControllerSpec, gains, lyap, bounds) -> list[Check]:
    """Every condition of Section V, each with its value and bound.

    Parameters
    ----------
    cfg : Config
        The configuration (environment and set-point).
    ctl : ControllerSpec
        Its controller keys.
    gains : Gains
        The design's controller (k_f, x1_d, gamma1, gamma2).
    lyap : Lyapunov
        Its P_f, Q_f, rho and the rho interval.
    bounds : Bounds
        Its x1_F, r_max and items a)-e).

    Returns
    -------
    list of Check
    """
    k_f, x1_d, g1, g2 = gains.k_f, gains.x1_d, gains.gamma1, gains.gamma2
    P, Q, rho, span = lyap.P_f, lyap.Q_f, lyap.rho, lyap.rho_interval
    x1_F, r_max, x1d_min = bounds.x1_F, bounds.r_max, bounds.x1_d_min
    g1_min, g1_max, g2_min, g2_max = (
        bounds.gamma1_min,
        bounds.gamma1_max,
        bounds.gamma2_min,
        bounds.gamma2_max,
    )
    k_c, b_c, f_c_d = cfg.environment.k_c, cfg.environment.b_c, cfg.setpoint.f_c_d
    out: list[Check] = []
    evP = np.linalg.eigvalsh(P)
    evQ = np.linalg.eigvalsh(Q)
    out.append(
        Check("P_f positive definite", bool(evP[0] > 0), float(evP[0]), "lambda_min(P_f) > 0")
    )
    out.append(
        Check(
            "Q_f positive definite (Lemma 5.1, eq. (11))",
            bool(evQ[0] > 0),
            float(evQ[0]),
            "lambda_min(Q_f) > 0",
            f"k_f = {fmt6(k_f)}",
        )
    )
    if span is None:
        out.append(
            Check(
                "rho in admissible interval",
                False,
                float(rho),
                "empty: no P_f of eq. (10) has Q_f > 0 for this k_f",
            )
        )
    else:
        inside = span[0] < rho < span[1]
        out.append(
            Check(
                "rho in admissible interval",
                bool(inside),
                float(rho),
                f"({fmt6(span[0])}, {fmt6(span[1])})",
            )
        )
    # eq. (9): (1/k_c, -1/b_c) is an eigenvector of P_f
    v = np.array([1.0 / k_c, -1.0 / b_c])
    v /= np.linalg.norm(v)
    Pv = P @ v
    resid = float(np.linalg.norm(Pv - (v @ Pv) * v) / max(np.linalg.norm(P, 2), 1e-300))
    out.append(
        Check(
            "eq. (9) eigenvector (1/k_c, -1/b_c) of P_f",
            resid <= 1e-9,
            resid,
            "<= 1e-9 (relative residual)",
            scale=1.0,
        )
    )
    # eq. (13)
    a, c = float(P[0, 0]), float(P[0, 1])
    lam = float(v @ Pv)
    other = float(np.trace(P) - lam)
    out.append(
        Check(
            "eq. (13) p2 < p1",
            bool(lam < other),
            lam / other if other else math.inf,
            "p2/p1 < 1",
            "p2: eigenvalue along (1/k_c, -1/b_c)",
            margin=slack_below(lam / other, 1.0) if other else None,
        )
    )
    ratio = a / c if c > 0 else math.inf
    out.append(
        Check(
            "eq. (13) a/c < 2 k_c/b_c",
            bool(ratio < 2 * k_c / b_c),
            ratio,
            f"< {fmt6(2 * k_c / b_c)}",
            margin=slack_below(ratio, 2 * k_c / b_c),
        )
    )
    out.append(
        Check(
            "gamma1 in [gamma1_min, gamma1_max]",
            bool(g1_min <= g1 <= g1_max),
            g1,
            f"[{fmt6(g1_min)}, {fmt6(g1_max)}]",
            margin=slack_in(g1, g1_min, g1_max),
        )
    )
    out.append(
        Check(
            "gamma2 in [gamma2_min, gamma2_max]",
            bool(g2_min <= g2 <= g2_max),
            g2,
            f"[{fmt6(g2_min)}, {fmt6(g2_max)}]",
            margin=slack_in(g2, g2_min, g2_max),
        )
    )
    out.append(
        Check("gamma1 < gamma2", bool(g1 < g2), g1, f"< {fmt6(g2)}", margin=slack_below(g1, g2))
    )
    out.append(
        Check(
            "x1_d >= x1_d_min",
            bool(x1_d >= x1d_min * (1 - 1e-12)),
            x1_d,
            f">= {fmt6(x1d_min)}",
            margin=slack_above(x1_d, x1d_min),
        )  # fmt: skip
    )
    if evP[0] > 0 and r_max > 0:
        x1_low = x1_F + min_over_level_set(P, r_max, np.array([1.0, 0.0]))
        out.append(
            Check(
                "L_VF(r_max) inside x1 >= 0",
                bool(x1_low >= -rel_tol(x1_F)),
                x1_low,
                ">= 0 (min x1 over the level set, numerical)",
                scale=x1_F,
            )
        )
        f_low = f_c_d + min_over_level_set(P, r_max, np.array([k_c, b_c]))
        out.append(
            Check(
                "ell_gamma1 misses L_VF(r_max)",
                bool(f_low > g1),
                f_low,
                f"> gamma1 = {fmt6(g1)} (min f_c over the level set, numerical)",
                margin=slack_above(f_low, g1),
            )
        )
    else:
        out.append(Check("L_VF(r_max) inside x1 >= 0", False, None, "needs P_f > 0 and r_max > 0"))
        out.append(
            Check("ell_gamma1 misses L_VF(r_max)", False, None, "needs P_f > 0 and r_max > 0")
        )
    if cfg.setpoint.f_c_max is not None:
        fm = cfg.setpoint.f_c_max
        out.append(
            Check(
                "0 < f_c_d < f_c_max",
                bool(0 < f_c_d < fm),
                f_c_d,
                f"(0, {fmt6(fm)})",
                margin=slack_below(f_c_d, fm),
            )  # fmt: skip
        )
    return out


CHECK_SWITCH = "Remark 5.2: impacts 0 <= v <= x2* switch inside L_VF(r_max)"


CHECK_PEAK = "peak force over certified impacts <= f_c_max"


CHECK_FINITE = "design numbers finite"


def certificate_checks(f_c_max, certifiable, scan, g2_switch, gamma2, x2_star) -> list[Check]:
    """Remark 5.2 on every impact (0, v), 0 <= v <= x2*, and the peak force against f_c_max.

    Parameters
    ----------
    f_c_max : float or None
        The largest force allowed (N).
    certifiable : bool
        P_f > 0 and r_max, x2* positive and finite: the impacts were scanned.
    scan : ImpactScan or None
        The impact scan.
    g2_switch : float
        gamma2_max_switch (N).
    gamma2 : float
        The threshold chosen (N).
    x2_star : float
        The admissible impact velocity (mm/s).

    Returns
    -------
    list of Check
    """
    out: list[Check] = []
    if not certifiable or scan is None:
        why = "not computed: needs P_f > 0 and positive, finite r_max, x2* and x1_d"
        out.append(Check(CHECK_SWITCH, False, None, "V_F/r_max <= 1 at the switch", why))
        if f_c_max is not None:
            out.append(Check(CHECK_PEAK, False, None, f"<= {fmt6(f_c_max)}", why))
        return out
    where = f"checked on {scan.n} impact velocities in [0, {fmt6(x2_star)}] mm/s, worst refined"
    if scan.no_switch:
        detail = (
            f"{where}: {len(scan.no_switch)} never reach ell_gamma2 under kappa_P "
            f"(first at v = {fmt6(scan.no_switch[0])} mm/s)"
        )
        value = None
    else:
        detail = (
            f"{where}: worst V_F/r_max = {scan.worst_ratio:.9g} at v = {fmt6(scan.worst_v)} mm/s"
        )
        value = scan.worst_ratio
    if math.isfinite(g2_switch):
        detail += f"; gamma2 = {fmt6(gamma2)} chosen in [gamma2_min, {fmt6(g2_switch)}]"
    out.append(
        Check(
            CHECK_SWITCH,
            scan.switches_inside,
            value,
            f"V_F/r_max <= 1 (+{SWITCH_TOL:g}) at the switch",
            detail,
            margin=None if value is None else slack_below(value, 1.0 + SWITCH_TOL),
        )
    )
    if f_c_max is not None:
        ok = bool(math.isfinite(scan.peak_force) and scan.peak_force <= f_c_max)
        detail = (
            f"{where}: peak f_c {fmt6(scan.peak_force)} N at v = {fmt6(scan.peak_v)} mm/s "
            "(starts outside K0 and noisy runs can push harder)"
        )
        peak = scan.peak_force
        margin = slack_below(peak, f_c_max) if math.isfinite(peak) else None
        out.append(Check(CHECK_PEAK, ok, peak, f"<= {fmt6(f_c_max)}", detail, margin=margin))
    return out


#: The hard checks on the loops' dynamics, by name.
CHECK_SETTLING = "force settles within setpoint.settling_time"


CHECK_DAMPING = "force loop damped: zeta_F >= controller.damping_min"


def dynamics_checks(sp, ctl: ControllerSpec, dyn) -> list[Check]:
    """``setpoint.settling_time`` and ``controller.damping_min``, when given: hard checks.

    Parameters
    ----------
    sp : Setpoint
        The set-point (its ``settling_time``).
    ctl : ControllerSpec
        The controller keys (its ``damping_min``).
    dyn : Dynamics
        The design's loops.

    Returns
    -------
    list of Check
    """
    out = []
    f = dyn.force
    if sp.settling_time is not None:
        t = math.inf if f.settling_time is None else f.settling_time
        out.append(
            Check(
                CHECK_SETTLING, bool(t <= sp.settling_time), t, f"<= {fmt6(sp.settling_time)} s",
                f"predicted 2 % settling of the force loop (omega_F = {fmt6(f.omega)} rad/s, "
                f"zeta_F = {fmt6(f.zeta)})", margin=slack_below(t, sp.settling_time) if math.isfinite(t) else None,
            )
        )  # fmt: skip
    if ctl.damping_min is not None:
        out.append(
            Check(
                CHECK_DAMPING, bool(f.zeta >= ctl.damping_min), f.zeta,
                f">= {fmt6(ctl.damping_min)}", "zeta_F = (k_f b_c + k_v)/(2 sqrt(k_f k_c m))",
                margin=slack_above(f.zeta, ctl.damping_min),
            )
        )  # fmt: skip
    return out


def finite_check(P, Q, x2_star, r_max, g1_max, x1_d, gamma2, scan) -> Check:
    """Every number the design relies on is finite (no overflow or underflow to 0 in the synthesis).

    Parameters
    ----------
    P, Q : ndarray, shape (2, 2)
        P_f and Q_f.
    x2_star, r_max, g1_max, x1_d, gamma2 : float
        The design's numbers.
    scan : ImpactScan or None
        The impact scan (its peak force).

    Returns
    -------
    Check
    """
    named = {
        "P_f": float(np.max(np.abs(P))),
        "Q_f": float(np.max(np.abs(Q))),
        "x2*": x2_star,
        "r_max": r_max,
        "gamma1_max": g1_max,
        "x1_d": x1_d,
        "gamma2": gamma2,
    }
    if scan is not None:
        named["peak force"] = scan.peak_force
    bad = [k for k, v in named.items() if not math.isfinite(v)]
    if r_max == 0.0 or x2_star == 0.0:
        bad.append("r_max or x2* underflows to 0")
    detail = (
        "non-finite: " + ", ".join(bad) if bad else "P_f, Q_f, x2*, r_max, gamma1_max, x1_d, gamma2"
    )
    return Check(CHECK_FINITE, not bad, float(len(bad)), "0 non-finite", detail)


def law_checks(ctl: ControllerSpec, p: LoopParams) -> list[Check]:
    """The checks of every switching law whose own keys the file gives (e.g. phi2 > x1_F).

    Parameters
    ----------
    ctl : ControllerSpec
        The controller keys (the law parameters given).
    p : LoopParams
        The design's loop.

    Returns
    -------
    list of Check
    """
    given = {name for name, _ in ctl.law_params}
    out: list[Check] = []
    for law in LAWS.values():
        if given & {q.name for q in law.params}:
            out += [Check(*c) for c in law(p).design_checks()]
    return out
