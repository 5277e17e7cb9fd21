"""Section V synthesis, made exact: a complete controller H_c for one environment, and its checks.

:func:`design` chooses (or takes as given) k_f, P_f (through rho), gamma1,
x1_d and gamma2 by Lemma 5.1 and items a)-e) (the closed forms are
:mod:`hybridforce.synthesis.lyapunov`'s), certifies every impact up to x2*
against Remark 5.2 (:mod:`hybridforce.synthesis.certify`), and checks every
condition the certificate relies on. An infeasible request is not an error:
it comes back as a :class:`Design` whose checks fail.

References
----------
R. Carloni, R. G. Sanfelice, A. R. Teel, C. Melchiorri, "A Hybrid Control
Strategy for Robust Contact Detection and Force Regulation", Section V.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from hybridforce.config.model import Config, ControllerSpec
from hybridforce.core.model import LoopParams
from hybridforce.core.robot import Robot
from hybridforce.synthesis.certify import (
    CertifiedDistance,
    ImpactScan,
    certified_distance,
    impact,
    impact_scan,
)
from hybridforce.synthesis.checks import (
    Check,
    certificate_checks,
    dynamics_checks,
    finite_check,
    law_checks,
    section_checks,
)
from hybridforce.synthesis.dynamics import (
    Dynamics,
    PracticalWarning,
    dynamics_of,
    practical_warnings,
)
from hybridforce.synthesis.lyapunov import (
    best_rho,
    beta_angle,
    decay_rate,
    gamma1_max_of,
    impact_velocity_bound,
    k_f_eq12,
    k_f_interval,
    lyapunov_matrix,
    q_matrix,
    r_max_of,
    rho_for_x2_star,
    rho_interval,
)

__all__ = [
    "MASS_RULE",
    "Bounds",
    "Design",
    "Gains",
    "Lyapunov",
    "design",
]

# ---------------------------------------------------------------------------
# Lemma 5.1


# ---------------------------------------------------------------------------
# Numerical (not formula) checks of the level set


# ---------------------------------------------------------------------------
# The design


class _In:
    """A read-only alias of a field of one of the design's parts (``d.x2_star`` is ``d.bounds.x2_star``)."""

    def __init__(self, part: str):
        self.part = part

    def __set_name__(self, owner, name: str) -> None:
        self.name = name

    def __get__(self, obj, objtype=None):
        if obj is None:
            return self
        return getattr(getattr(obj, self.part), self.name)


@dataclass(frozen=True)
class Gains:
    """The controller's numbers, the JSON's ``controller``: kappa_P, kappa_F and the thresholds.

    Attributes
    ----------
    k_p : float
        Position gain (N/mm), eq. (6).
    k_d : float
        Velocity gain (N s/mm), eq. (6).
    k_f : float
        Force gain, eq. (7).
    x1_d : float
        Position set-point (mm), eq. (6).
    gamma1, gamma2 : float
        The hysteresis thresholds (N), gamma1 < gamma2.
    law_params : tuple of (str, float)
        The switching law's own parameters given in the file (e.g. phi1, phi2).
    k_v : float
        Velocity damping injected into kappa_F (N s/mm); 0 is the paper's kappa_F.
    """

    k_p: float
    k_d: float
    k_f: float
    x1_d: float
    gamma1: float
    gamma2: float
    law_params: tuple[tuple[str, float], ...] = ()
    k_v: float = 0.0

    def to_dict(self) -> dict:
        """The numbers k_p, k_d, k_f, x1_d, gamma1, gamma2, and k_v when it is not 0."""
        out = {
            "k_p": self.k_p,
            "k_d": self.k_d,
            "k_f": self.k_f,
            "x1_d": self.x1_d,
            "gamma1": self.gamma1,
            "gamma2": self.gamma2,
        }
        if self.k_v:
            out["k_v"] = self.k_v
        return out


@dataclass(frozen=True, eq=False)
class Lyapunov:
    """Lemma 5.1's Lyapunov function of the force loop, the JSON's ``lyapunov``.

    Attributes
    ----------
    P_f, Q_f : ndarray, shape (2, 2)
        eq. (10) and eq. (11).
    rho : float
        p2/p1 of P_f.
    rho_interval : (float, float) or None
        The rho with Q_f > 0 (None: empty).
    rho_rule : str
        How rho was chosen.
    beta : float
        arctan(-k_c/b_c) (rad).
    decay_rate : float
        lambda_min(Q_f)/lambda_max(P_f) (1/s).
    """

    P_f: np.ndarray
    Q_f: np.ndarray
    rho: float
    rho_interval: tuple[float, float] | None
    rho_rule: str
    beta: float
    decay_rate: float

    def to_dict(self) -> dict:
        """The JSON form."""
        return {
            "P_f": self.P_f.tolist(),
            "Q_f": self.Q_f.tolist(),
            "rho": self.rho,
            "rho_interval": _interval(self.rho_interval),
            "rho_rule": self.rho_rule,
            "beta": self.beta,
            "decay_rate": self.decay_rate,
        }


@dataclass(frozen=True, eq=False)
class Bounds:
    """Items a)-e) and the certificate, the JSON's ``bounds``.

    Attributes
    ----------
    x1_F : float
        f_c_d/k_c (mm), the force loop's equilibrium.
    x2_star, x2_star_sup : float
        The admissible impact velocity (mm/s), and its supremum over the admissible P_f.
    r_max : float
        The largest level of V_F inside x1 >= 0.
    gamma1_min, gamma1_max, x1_d_min, gamma2_min, gamma2_max : float
        Items a)-e).
    k_f_interval : (float, float) or None
        The k_f with Q_f > 0 for this P_f; ``k_f_eq12`` the printed eq. (12).
    gamma2_max_switch : float
        The largest gamma2 whose fastest certified impact switches inside L_VF(r_max).
    impacts : ImpactScan or None
        Remark 5.2 on every impact 0 <= v <= x2*.
    certified : CertifiedDistance or None
        K0 along the x1 axis.
    """

    x1_F: float
    x2_star: float
    x2_star_sup: float | None
    r_max: float
    gamma1_min: float
    gamma1_max: float
    x1_d_min: float
    gamma2_min: float
    gamma2_max: float
    k_f_interval: tuple[float, float] | None
    k_f_eq12: float
    gamma2_max_switch: float = math.nan
    impacts: ImpactScan | None = None
    certified: CertifiedDistance | None = None

    def to_dict(self) -> dict:
        """The JSON form."""
        return {
            "x1_F": self.x1_F,
            "x2_star": self.x2_star,
            "x2_star_sup": self.x2_star_sup,
            "r_max": self.r_max,
            "gamma1_min": self.gamma1_min,
            "gamma1_max": self.gamma1_max,
            "x1_d_min": self.x1_d_min,
            "gamma2_min": self.gamma2_min,
            "gamma2_max": self.gamma2_max,
            "k_f_interval": _interval(self.k_f_interval),
            "k_f_eq12": self.k_f_eq12,
            "gamma2_max_switch": self.gamma2_max_switch,
            "switch_ratio_worst": None if self.impacts is None else self.impacts.worst_ratio,
            "peak_force_certified": None if self.impacts is None else self.impacts.peak_force,
            "certified_start": None if self.certified is None else self.certified.to_dict(),
        }


def _interval(s):
    return None if s is None else [s[0], s[1]]


@dataclass(frozen=True, eq=False)
class Design:
    """A complete hybrid controller H_c for one environment (Section V).

    Its parts mirror its JSON (:meth:`to_dict`): :attr:`controller`
    (:class:`Gains`), :attr:`lyapunov` (:class:`Lyapunov`) and :attr:`bounds`
    (:class:`Bounds`). Each part's fields are also attributes of the design
    under the paper's symbols (``d.x2_star`` is ``d.bounds.x2_star``).
    ``given`` lists the controller keys taken from the input, ``synthesised``
    those computed here.
    """

    k_c: float
    b_c: float
    f_c_d: float
    f_c_max: float | None
    controller: Gains
    lyapunov: Lyapunov
    bounds: Bounds
    checks: tuple[Check, ...]
    source: str = "<defaults>"
    given: tuple[str, ...] = ()
    synthesised: tuple[str, ...] = ()
    extra: dict = field(default_factory=dict)
    mass: float = 1.0
    robot: Robot = field(default_factory=Robot)
    robot_keys: dict = field(default_factory=dict)
    dynamics: Dynamics | None = None
    warnings: tuple[PracticalWarning, ...] = ()
    gain_rule: str = "given"
    mass_from: dict | None = None

    k_p = _In("controller")
    k_d = _In("controller")
    k_f = _In("controller")
    x1_d = _In("controller")
    gamma1 = _In("controller")
    gamma2 = _In("controller")
    law_params = _In("controller")
    k_v = _In("controller")
    P_f = _In("lyapunov")
    Q_f = _In("lyapunov")
    rho = _In("lyapunov")
    rho_interval = _In("lyapunov")
    rho_rule = _In("lyapunov")
    beta = _In("lyapunov")
    decay_rate = _In("lyapunov")
    x1_F = _In("bounds")
    x2_star = _In("bounds")
    x2_star_sup = _In("bounds")
    r_max = _In("bounds")
    gamma1_min = _In("bounds")
    gamma1_max = _In("bounds")
    x1_d_min = _In("bounds")
    gamma2_min = _In("bounds")
    gamma2_max = _In("bounds")
    k_f_interval = _In("bounds")
    k_f_eq12 = _In("bounds")
    gamma2_max_switch = _In("bounds")
    impacts = _In("bounds")
    certified = _In("bounds")

    @property
    def ok(self) -> bool:
        """Whether every check passes."""
        return all(c.passed for c in self.checks)

    @property
    def x1_P(self) -> float:
        """x1_P = k_p x1_d / (k_p + k_c) (mm): the position loop's equilibrium in contact."""
        return self.k_p * self.x1_d / (self.k_p + self.k_c)

    def loop_params(self):
        """The :class:`~hybridforce.core.model.LoopParams` of this design (law keys in ``extra``)."""
        return LoopParams(
            self.k_c,
            self.b_c,
            self.k_p,
            self.k_d,
            self.k_f,
            self.x1_d,
            self.f_c_d,
            self.gamma1,
            self.gamma2,
            self.law_params,
            mass=self.mass,
            u_max=self.robot.u_max,
            k_v=self.k_v,
        )

    def controller_dict(self) -> dict:
        """The six controller numbers k_p, k_d, k_f, x1_d, gamma1, gamma2."""
        return self.controller.to_dict()

    def to_dict(self) -> dict:
        """The JSON form printed by ``hforce design --json`` (docs/json.md)."""
        return {
            "source": self.source,
            "environment": {"k_c": self.k_c, "b_c": self.b_c},
            "setpoint": {"f_c_d": self.f_c_d, "f_c_max": self.f_c_max},
            "controller": self.controller.to_dict(),
            "lyapunov": self.lyapunov.to_dict(),
            "bounds": self.bounds.to_dict(),
            "dynamics": None if self.dynamics is None else self.dynamics.to_dict(),
            "position_gains": self.gain_rule,
            "robot": self.robot.to_dict()
            | ({} if self.mass_from is None else {"mass_from": self.mass_from}),
            "given": list(self.given),
            "synthesised": list(self.synthesised),
            "checks": [c.to_dict() for c in self.checks],
            "warnings": [w.to_dict() for w in self.warnings],
            "ok": self.ok,
        }

    def to_config_mapping(self) -> dict:
        """The design in the input format, every controller key explicit (``design -o``)."""
        env = {"k_c": self.k_c, "b_c": self.b_c}
        sp = {"f_c_d": self.f_c_d}
        if self.f_c_max is not None:
            sp["f_c_max"] = self.f_c_max
        ctl = {**self.controller_dict(), "P_f": self.P_f.tolist()}  # k_v when not 0
        out = {"environment": env, "setpoint": sp, "controller": ctl}
        for section, keys in self.robot_keys.items():  # the robot, as the file gave it
            out.setdefault(section, {}).update(keys)
        return out


def design(cfg: Config) -> Design:
    """Synthesise (or complete) a hybrid controller from a configuration.

    Keys given in ``cfg.controller`` are used as given and checked; absent
    ones are synthesised by Section V (docs/method.md §3-§5). An infeasible
    request is not an error: it comes back as a design whose checks fail.

    Parameters
    ----------
    cfg : Config
        Environment (k_c, b_c), set-point (f_c_d, f_c_max) and controller keys.

    Returns
    -------
    Design
        The controller, its bounds and every check.
    """
    env, sp, ctl = cfg.environment, cfg.setpoint, cfg.controller
    k_c, b_c, f_c_d = env.k_c, env.b_c, sp.f_c_d
    m = cfg.robot.mass  # the plant m x1'' = u - f_c; m = 1 is the paper's
    ctl, gain_rule = position_gains(cfg, ctl, m)
    given: list[str] = []
    synth: list[str] = []
    x1_F = f_c_d / k_c
    beta = beta_angle(k_c, b_c)

    # k_f -------------------------------------------------------------------
    if ctl.k_f is not None:
        k_f = ctl.k_f
        given.append("k_f")
    else:
        k_f = m * ctl.force_bandwidth**2 / k_c
        synth.append("k_f")
    # A_F, hence Q_f and Lemma 5.1, depend on k_f and m only through g = k_f / m
    g = k_f / m if m != 1.0 else k_f
    h = ctl.k_v / m if m != 1.0 else ctl.k_v  # the injected damping, per unit mass
    span = rho_interval(k_c, b_c, g, h)
    x2_sup = impact_velocity_bound(lyapunov_matrix(span[0], k_c, b_c), x1_F) if span else None

    # P_f -------------------------------------------------------------------
    if ctl.P_f is not None:
        P = np.array(ctl.P_f, dtype=float)
        ev = np.linalg.eigvalsh(P)
        rho = float(ev[0] / ev[1]) if ev[1] > 0 else math.nan
        rule = "given P_f"
        given.append("P_f")
    else:
        synth.append("P_f")
        if ctl.rho is not None:
            rho, rule = ctl.rho, "given rho"
            given.append("rho")
        elif ctl.margin is not None:
            rule = f"x2* = (1 - {ctl.margin:g}) x2*_sup"
            target = (1.0 - ctl.margin) * (x2_sup if x2_sup is not None else math.nan)
            if ctl.margin == 0.0 and span is not None:
                # x2*_sup is attained only at the open end span[0], where Q_f is singular:
                # take that end exactly, so the rho check fails whatever the rounding.
                r = span[0]
            else:
                r = rho_for_x2_star(k_c, b_c, x1_F, target) if x2_sup is not None else None
            rho = r if r is not None else (span[1] if span else 0.5)
            given.append("margin")
        elif span is not None:
            rho, rule = (
                best_rho(k_c, b_c, g, span, h),
                "max decay rate lambda_min(Q_f)/lambda_max(P_f)",
            )
            synth.append("rho")
        else:
            # no admissible rho: report the best over (0, 1); the Q_f check fails
            rho, rule = (
                best_rho(k_c, b_c, g, (1e-9, 1.0 - 1e-9), h),
                "no admissible rho (best over (0, 1))",
            )
            synth.append("rho")
        P = lyapunov_matrix(rho, k_c, b_c)

    Q = q_matrix(P, k_c, b_c, g, h)
    b = float(P[1, 1])
    P_pd = bool(np.all(np.linalg.eigvalsh(P) > 0.0))
    r_max = r_max_of(P, x1_F) if b > 0 else math.nan
    x2_star = impact_velocity_bound(P, x1_F) if b > 0 else math.nan
    g1_min = 0.0
    g1_max = gamma1_max_of(P, k_c, b_c, f_c_d, r_max) if P_pd else math.nan
    x1d_min = x2_star * b_c * (ctl.k_p + k_c) / (ctl.k_p * k_c)
    g2_min = b_c * x2_star

    if ctl.gamma1 is not None:
        gamma1 = ctl.gamma1
    else:
        gamma1 = g1_min + ctl.gamma1_position * (g1_max - g1_min)
    given += [k for k in ("x1_d", "gamma1", "gamma2") if getattr(ctl, k) is not None]
    if "controller.k_v" in cfg.given:
        given.append("k_v")
    synth += [k for k in ("x1_d", "gamma1", "gamma2") if getattr(ctl, k) is None]
    base = LoopParams(
        k_c, b_c, ctl.k_p, ctl.k_d, k_f, math.nan, f_c_d, gamma1, math.nan, mass=m, k_v=ctl.k_v
    )
    certifiable = P_pd and _positive_finite(r_max) and _positive_finite(x2_star)
    x1_d, gamma2, g2_max, g2_switch, scan = _choose_x1d_gamma2(
        ctl, base, P, r_max, x2_star, x1d_min, g2_min, certifiable
    )
    certified = None
    if certifiable and _positive_finite(x1_d):
        certified = certified_distance(replace(base, x1_d=x1_d, gamma2=gamma2), x2_star)

    gains = Gains(ctl.k_p, ctl.k_d, k_f, x1_d, gamma1, gamma2, ctl.law_params, ctl.k_v)
    lyap = Lyapunov(P, Q, rho, span, rule, beta, decay_rate(P, Q) if P_pd else math.nan)
    bounds = Bounds(
        x1_F, x2_star, x2_sup, r_max, g1_min, g1_max, x1d_min, g2_min, g2_max,
        _scaled(k_f_interval(P, k_c, b_c, h), m), m * k_f_eq12(P, k_c, b_c), g2_switch, scan,
        certified,
    )  # fmt: skip
    checks = section_checks(cfg, ctl, gains, lyap, bounds)
    dyn = dynamics_of(ctl.k_p, ctl.k_d, k_f, ctl.k_v, k_c, b_c, m)
    checks += dynamics_checks(sp, ctl, dyn)
    checks += certificate_checks(sp.f_c_max, certifiable, scan, g2_switch, gamma2, x2_star)
    checks.append(finite_check(P, Q, x2_star, r_max, g1_max, x1_d, gamma2, scan))
    checks += law_checks(ctl, replace(base, x1_d=x1_d, gamma2=gamma2, extra=ctl.law_params))
    given = [k for k in ("k_p", "k_d") if f"controller.{k}" in cfg.given] + given
    synth = [k for k in ("k_p", "k_d") if f"controller.{k}" not in cfg.given] + synth
    d_cert = certified.distance if certified is not None else math.nan
    warnings = practical_warnings(dyn, d_cert, x2_star, ctl.k_p, ctl.k_d, m, cfg.practical)
    return Design(
        k_c=k_c, b_c=b_c, f_c_d=f_c_d, f_c_max=sp.f_c_max, controller=gains, lyapunov=lyap,
        bounds=bounds, checks=tuple(checks), source=cfg.source, given=tuple(given),
        synthesised=tuple(synth), mass=m, robot=cfg.robot, robot_keys=_robot_keys(cfg),
        mass_from=_mass_from(cfg),
        dynamics=dyn, warnings=tuple(warnings), gain_rule=gain_rule,
    )  # fmt: skip


#: The robot's keys of a file, by section (``design -o`` writes them back).
_ROBOT_KEYS = {
    "environment": ("model", "k", "n", "alpha"),
    "controller": ("rate", "delay", "delay_samples"),
    "plant": ("mass",),
    "sensor": ("filter", "cutoff", "coefficient", "samples", "bias"),
    "actuator": ("u_max",),
}


def _mass_from(cfg: Config) -> dict | None:
    """Where the mass came from (``plant.mass_from``), for the JSON and the robot table."""
    ref = cfg.plant.mass_from
    if ref is None:
        return None
    return {"model": ref.model, "site": ref.site, "pose": list(ref.pose),
            "effective_mass_kg": ref.effective_mass}  # fmt: skip


def _robot_keys(cfg: Config) -> dict:
    """The robot keys the file gave, as {section: {key: value}}."""
    out: dict = {}
    for section, keys in _ROBOT_KEYS.items():
        body = getattr(cfg, section)
        got = {k: getattr(body, k) for k in keys if f"{section}.{k}" in cfg.given}
        if got:
            out[section] = got
    return out


def _scaled(span: tuple[float, float] | None, m: float) -> tuple[float, float] | None:
    """An interval of g = k_f / m as an interval of k_f."""
    if span is None or m == 1.0:
        return span
    return (m * span[0], m * span[1])


def _positive_finite(x: float) -> bool:
    return math.isfinite(x) and x > 0


#: Fallback x1_d factors tried, in order, when the requested one admits no gamma2 (x1_d synthesised).
_X1D_FALLBACK = (0.75, 0.5, 0.25, 0.1)
#: gamma2 values tried across [gamma2_min, gamma2_max] for the fastest impact.
_GAMMA2_GRID = 17


def _top_ratio(p: LoopParams, P: np.ndarray, r_max: float, x2_star: float) -> float:
    """V_F/r_max at the switch of the fastest certified impact, (0, x2*)."""
    return impact(p, P, r_max, x2_star).ratio


def _gamma2_switch_max(p, P, r_max, x2_star, g2_min, g2_max) -> float:
    """The largest g with every gamma2 in [gamma2_min, g] switching the impact (0, x2*) inside.

    Scans the fastest impact on a grid of gamma2, then bisects the first
    failing cell. At gamma2_min the impact switches on the boundary of
    L_VF(r_max) itself and, to first order, enters it, so the interval is
    never empty; it can be narrow when kappa_P pushes hard.
    """
    if not g2_max > g2_min:
        return g2_max
    grid = np.linspace(g2_min, g2_max, _GAMMA2_GRID)
    ok = [_top_ratio(replace(p, gamma2=float(g)), P, r_max, x2_star) <= 1.0 for g in grid[1:]]
    if all(ok):
        return g2_max
    k = ok.index(False) + 1
    lo, hi = float(grid[k - 1]), float(grid[k])
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        if _top_ratio(replace(p, gamma2=mid), P, r_max, x2_star) <= 1.0:
            lo = mid
        else:
            hi = mid
    return lo


def _choose_x1d_gamma2(ctl, base, P, r_max, x2_star, x1d_min, g2_min, certifiable):
    """x1_d and gamma2 such that every impact 0 <= v <= x2* switches inside L_VF(r_max).

    Items c)-e) bound gamma2 by [gamma2_min, gamma2_max]; Remark 5.2 asks in
    addition that the switch on ell_gamma2 happen inside L_VF(r_max). A
    synthesised gamma2 is placed at ``gamma2_position`` of
    [gamma2_min, min(gamma2_max, gamma2_max_switch)], and checked on every
    impact by :func:`~hybridforce.synthesis.certify.impact_scan`. When that fails (or the
    usable gamma2 range collapses) and both x1_d and gamma2 are synthesised,
    smaller x1_d (gentler kappa_P) are tried (docs/method.md §5).

    Returns (x1_d, gamma2, gamma2_max, gamma2_max_switch, scan or None).
    """
    factors = [ctl.x1_d_factor] if ctl.x1_d is None else [math.nan]
    if ctl.x1_d is None and ctl.gamma2 is None:
        factors += [
            1.0 + (ctl.x1_d_factor - 1.0) * f for f in _X1D_FALLBACK if ctl.x1_d_factor > 1.0
        ]
    first = None
    for factor in factors:
        x1_d = ctl.x1_d if ctl.x1_d is not None else factor * x1d_min
        g2_max = base.k_c * min(base.k_p * x1_d / (base.k_p + base.k_c), base.x1_F)
        p = replace(base, x1_d=x1_d)
        if ctl.gamma2 is not None:
            gamma2, g2_switch = ctl.gamma2, math.nan
        else:
            gamma2 = g2_min + ctl.gamma2_position * (g2_max - g2_min)
            g2_switch = math.nan
        if not certifiable or not _positive_finite(x1_d):
            return x1_d, gamma2, g2_max, g2_switch, None
        if ctl.gamma2 is None:
            g2_switch = _gamma2_switch_max(p, P, r_max, x2_star, g2_min, g2_max)
            gamma2 = g2_min + ctl.gamma2_position * (g2_switch - g2_min)
        scan = impact_scan(replace(p, gamma2=gamma2), P, r_max, x2_star)
        # a slower impact can be worse than the fastest: shrink towards gamma2_min
        shrunk = False
        for _ in range(12):
            if scan.switches_inside or ctl.gamma2 is not None:
                break
            shrunk, hi = True, gamma2
            gamma2 = g2_min + ctl.gamma2_position * (hi - g2_min)
            scan = impact_scan(replace(p, gamma2=gamma2), P, r_max, x2_star)
        if shrunk and scan.switches_inside:
            g2_switch = gamma2  # the largest gamma2 found for which every impact switches inside
        wide = ctl.gamma2 is not None or g2_switch - g2_min > 1e-6 * max(g2_max - g2_min, 0.0)
        choice = (x1_d, gamma2, g2_max, g2_switch, scan)
        first = first or choice
        if scan.switches_inside and wide:
            return choice
    return first


#: The rule of the default position gains on a mass m != 1 (docs/method.md §13).
MASS_RULE = (
    "the paper's kappa_P (omega_P = sqrt(2) rad/s, zeta_P = 0.177) on m = {m:g}: "
    "k_p = 2 m, k_d = 0.5 m"
)


def position_gains(cfg: Config, ctl: ControllerSpec, m: float) -> tuple[ControllerSpec, str]:
    """k_p and k_d: as given; the paper's on its unit mass; else the paper's loop on mass m.

    Parameters
    ----------
    cfg : Config
        The configuration (which keys it gave).
    ctl : ControllerSpec
        Its controller keys.
    m : float
        The mass (N s^2/mm).

    Returns
    -------
    (ControllerSpec, str)
        The controller keys with k_p and k_d chosen, and the rule that chose them.

    The paper's k_p = 2, k_d = 0.5 are for its unit mass of 1 N s^2/mm (1000 kg).
    On another mass, with neither gain given, the defaults keep kappa_P's natural
    frequency sqrt(k_p/m) and damping ratio k_d/(2 sqrt(k_p m)): k_p = 2 m and
    k_d = 0.5 m, so that m = 1 is the paper's design to the bit.
    """
    given = {k for k in ("k_p", "k_d") if f"controller.{k}" in cfg.given}
    if given:
        return ctl, "given" if given == {"k_p", "k_d"} else f"{', '.join(sorted(given))} given"
    if m == 1.0:
        return ctl, "the paper's (Section VII), for its unit mass"
    return replace(ctl, k_p=ctl.k_p * m, k_d=ctl.k_d * m), MASS_RULE.format(m=m)
