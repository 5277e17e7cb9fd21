"""One controller for a box of surfaces: Section V over k_c in [k_lo, k_hi], b_c in [b_lo, b_hi].

The controller (k_p, k_d, k_f, x1_d, gamma1, gamma2) is shared; each surface
keeps a certificate of its own, P_f(k_c, b_c) of eq. (10). The objective is
the worst-case certified impact velocity: one x2* = v that every surface
certifies, each with the P_f of eq. (10) whose x2* is v (the ``margin``
rule, :func:`hybridforce.synthesis.lyapunov.rho_for_x2_star`). For a given v the shared
values follow from the per-surface bounds of items a)-e) and Remark 5.2:

* k_f: given, or m omega^2 / k_c at the nominal (geometric-mean) surface;
* x1_d = x1_d_factor * max over the box of x1_d_min(k_c, b_c);
* gamma1 at gamma1_position of [0, min gamma1_max];
* gamma2 at gamma2_position of [max gamma2_min, min(min gamma2_max, min gamma2_max_switch)].

The largest v for which every surface then passes every check of
:func:`hybridforce.synthesis.design.design` is found by bisection on log v. When no v
works, the conflicting conditions are named with the surfaces that set them,
and the widest sub-box around the nominal surface that admits a controller
is reported.

Coverage is what was computed, and no more: every check is run on an N x N
grid of surfaces (geometric in k_c and b_c, corners included), ``grid:N^2``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from hybridforce.config.load import config_to_mapping
from hybridforce.config.model import Config
from hybridforce.synthesis.design import Design, design, position_gains
from hybridforce.synthesis.lyapunov import (
    impact_velocity_bound,
    lyapunov_matrix,
    rho_for_x2_star,
    rho_interval,
)

__all__ = [
    "GRID",
    "CheckCoverage",
    "RobustCheck",
    "RobustDesign",
    "box_config_mapping",
    "check_coverage",
    "config_at",
    "coverage",
    "design_at",
    "grid_surfaces",
    "in_box",
    "nominal_design",
    "robust_design",
    "surface_config",
    "surface_margin",
    "worst_surface",
]

#: Surfaces per axis of the box checked (N x N).
GRID = 5
_V_STEPS = 14  # bisection steps on log v
_SUB_STEPS = 8  # bisection steps on the sub-box


def grid_surfaces(box, n: int = GRID) -> list[tuple[float, float]]:
    """The N x N surfaces (k_c, b_c) checked: geometric in each axis, corners included.

    Parameters
    ----------
    box : ((float, float), (float, float))
        (k_lo, k_hi), (b_lo, b_hi).
    n : int
        Points per axis.

    Returns
    -------
    list of (float, float)
    """
    (k_lo, k_hi), (b_lo, b_hi) = box
    ks = np.unique(np.geomspace(k_lo, k_hi, n)) if k_hi > k_lo else np.array([k_lo])
    bs = np.unique(np.geomspace(b_lo, b_hi, n)) if b_hi > b_lo else np.array([b_lo])
    return [(float(k), float(b)) for k in ks for b in bs]


@dataclass(frozen=True)
class RobustCheck:
    """One condition over the box: passed everywhere checked, how it was covered, the worst surface.

    ``scale`` is the worst surface's check's :attr:`~hybridforce.synthesis.checks.Check.scale`
    (for the tables' rounding noise; not in the JSON).
    """

    name: str
    passed: bool
    coverage: str
    worst: dict
    detail: str = ""
    scale: float | None = None

    def to_dict(self) -> dict:
        return {k: v for k, v in self.__dict__.items() if k != "scale"}


@dataclass(frozen=True, eq=False)
class RobustDesign:
    """A controller shared by every surface of a box, and what covers the claim.

    Attributes
    ----------
    box : ((float, float), (float, float))
        (k_lo, k_hi), (b_lo, b_hi).
    grid : int
        Surfaces per axis checked.
    objective : str
        What was maximised.
    controller : dict or None
        k_p, k_d, k_f, x1_d, gamma1, gamma2 (None when no controller was found).
    x2_star_worst : float or None
        The certified impact velocity common to the box (mm/s).
    checks : tuple of RobustCheck
        Every check of Section V over the box.
    conflict : str or None
        Why no shared controller exists, naming the conditions and surfaces.
    subrange : ((float, float), (float, float)) or None
        The widest sub-box around the nominal surface that admits one (when
        the box does not).
    designs : list of (float, float, Design)
        The per-surface designs with the shared controller.
    surfaces : tuple of (float, float, tuple of Check)
        Every surface checked and its checks, the rows behind ``checks``
        (:func:`robust_design`: the grid's design checks; ``verify_box``: the
        grid's and the random surfaces', with the simulation evidence). Not in
        the JSON; the report's coverage map draws it.
    """

    box: tuple
    grid: int
    objective: str
    controller: dict | None
    x2_star_worst: float | None
    checks: tuple[RobustCheck, ...]
    conflict: str | None = None
    subrange: tuple | None = None
    designs: list = field(default_factory=list, repr=False)
    source: str = "<defaults>"
    surfaces: tuple = field(default=(), repr=False)

    @property
    def ok(self) -> bool:
        """A controller was found and every check passes on every surface checked."""
        return self.controller is not None and all(c.passed for c in self.checks)

    def to_dict(self) -> dict:
        """The JSON form: ``robust.{box, objective, x2_star_worst, checks, subrange, ...}``."""
        box = lambda b: None if b is None else {"k_c": list(b[0]), "b_c": list(b[1])}  # noqa: E731
        return {
            "source": self.source,
            "robust": {
                "box": box(self.box),
                "grid": f"{self.grid}x{self.grid}",
                "objective": self.objective,
                "controller": self.controller,
                "x2_star_worst": self.x2_star_worst,
                "checks": [c.to_dict() for c in self.checks],
                "conflict": self.conflict,
                "subrange": box(self.subrange),
            },
            "ok": self.ok,
        }


_OBJECTIVE = (
    "maximise the worst-case certified impact velocity x2* over the box: one x2* that every "
    "surface certifies, each with its own P_f of eq. (10)"
)


def config_at(cfg: Config, k: float, b: float, **controller) -> Config:
    """The configuration of one surface of the box, with controller keys fixed.

    Parameters
    ----------
    cfg : Config
        The file's configuration (its environment may hold ranges).
    k, b : float
        The surface: contact stiffness k_c (N/mm) and damping b_c (N s/mm).
    **controller
        Fields of the :class:`~hybridforce.config.model.ControllerSpec` to set
        (e.g. ``k_f``, ``rho``, ``x1_d``, ``gamma1``, ``P_f=None``).

    Returns
    -------
    Config
        ``cfg`` with k_c = k, b_c = b, no k_c or b_c range, and the controller changed.
    """
    env = replace(cfg.environment, k_c=k, b_c=b, k_c_range=None, b_c_range=None)
    return replace(cfg, environment=env, controller=replace(cfg.controller, **controller))


def _rho_for(s, span, f_c_d: float, v: float) -> float:
    """The rho of eq. (10) whose x2* is v at surface s, kept inside its admissible interval.

    Below the interval's smallest x2* (at its upper end) the surface certifies
    more than v; that is the most lenient choice it has.
    """
    k, b = s
    lo, hi = span
    inner = (lo + 1e-3 * (hi - lo), hi - 1e-3 * (hi - lo))  # keep Q_f well inside > 0
    r = rho_for_x2_star(k, b, f_c_d / k, v)
    if r is None:
        r = (
            inner[1]
            if v < impact_velocity_bound(lyapunov_matrix(inner[1], k, b), f_c_d / k)
            else inner[0]
        )
    return min(max(r, inner[0]), inner[1])


class _Attempt:
    """The shared controller for one common x2* = v, and the designs it gives on every surface."""

    def __init__(self, cfg: Config, surfaces, k_f: float, spans: dict, v: float):
        ctl = cfg.controller
        self.conflict = None
        base = {"k_f": k_f, "margin": None, "P_f": None}
        fd = cfg.setpoint.f_c_d
        rho = {s: _rho_for(s, spans[s], fd, v) for s in surfaces}
        first = {s: design(config_at(cfg, *s, **base, rho=rho[s], x1_d=ctl.x1_d)) for s in surfaces}
        self.v = min(d.x2_star for d in first.values())  # what every surface certifies
        x1d_s = max(surfaces, key=lambda s: first[s].x1_d_min)
        x1_d = ctl.x1_d if ctl.x1_d is not None else ctl.x1_d_factor * first[x1d_s].x1_d_min
        second = {s: design(config_at(cfg, *s, **base, rho=rho[s], x1_d=x1_d)) for s in surfaces}
        g1_s = min(surfaces, key=lambda s: second[s].gamma1_max)
        g1_hi = second[g1_s].gamma1_max
        gamma1 = ctl.gamma1 if ctl.gamma1 is not None else ctl.gamma1_position * g1_hi
        lo_s = max(surfaces, key=lambda s: second[s].gamma2_min)
        hi_s = min(surfaces, key=lambda s: second[s].gamma2_max)
        sw_s = min(surfaces, key=lambda s: second[s].gamma2_max_switch)
        lo, hi = second[lo_s].gamma2_min, second[hi_s].gamma2_max
        sw = second[sw_s].gamma2_max_switch
        top, top_s, top_name = (hi, hi_s, "gamma2_max (item e))")
        if math.isfinite(sw) and sw < hi:
            top, top_s, top_name = (sw, sw_s, "gamma2_max_switch (Remark 5.2)")
        if not lo <= top and ctl.gamma2 is None:
            self.conflict = (
                f"gamma2_min = b_c x2* = {_g(lo)} N at k_c = {_g(lo_s[0])}, b_c = {_g(lo_s[1])} "
                f"(x2* = {_g(second[lo_s].x2_star)} mm/s, the least its admissible P_f reach) lies above "
                f"{top_name} = {_g(top)} N at k_c = {_g(top_s[0])}, b_c = {_g(top_s[1])} "
                f"(x1_d = {_g(x1_d)} mm)"
            )
        gamma2 = ctl.gamma2 if ctl.gamma2 is not None else lo + ctl.gamma2_position * (top - lo)
        self.controller = {
            "k_p": ctl.k_p, "k_d": ctl.k_d, "k_f": k_f, "x1_d": x1_d, "gamma1": gamma1, "gamma2": gamma2,
        }  # fmt: skip
        fixed = dict(base, x1_d=x1_d, gamma1=gamma1, gamma2=gamma2)
        self.designs = {s: design(config_at(cfg, *s, **fixed, rho=rho[s])) for s in surfaces}
        self.ok = self.conflict is None and all(d.ok for d in self.designs.values())
        if self.conflict is None and not self.ok:
            bad = [(s, c) for s, d in self.designs.items() for c in d.checks if not c.passed]
            (k, b), c = bad[0]
            names = sorted({c.name for _, c in bad})
            self.conflict = f"with x2* = {_g(v)} mm/s: {'; '.join(names)} fail(s), first at k_c = {_g(k)}, b_c = {_g(b)}"


def _spans(cfg: Config, surfaces, k_f: float) -> tuple[dict, dict, str | None]:
    """Each surface's admissible rho interval and x2*_sup for k_f, or why one has none."""
    spans, sups = {}, {}
    m = cfg.robot.mass
    for k, b in surfaces:
        span = rho_interval(k, b, k_f / m)
        if span is None:
            return (
                spans,
                sups,
                (
                    f"Lemma 5.1: no P_f of eq. (10) has Q_f > 0 for k_f = {_g(k_f)} at k_c = {_g(k)}, "
                    f"b_c = {_g(b)} (the shared force gain does not fit the whole box)"
                ),
            )
        spans[(k, b)] = span
        sups[(k, b)] = impact_velocity_bound(lyapunov_matrix(span[0], k, b), cfg.setpoint.f_c_d / k)
    return spans, sups, None


def _search(cfg: Config, surfaces, k_f: float, progress=None):
    """The attempt with the largest feasible common x2*, or the most lenient failing one."""
    spans, sups, why = _spans(cfg, surfaces, k_f)
    if why is not None:
        return None, why
    v_hi = min(sups.values()) * (1.0 - 1e-6)
    best = _Attempt(cfg, surfaces, k_f, spans, v_hi)
    if progress:
        progress(1, _V_STEPS + 2)
    if best.ok:
        return best, None
    lo_v = v_hi * 1e-4
    low = _Attempt(cfg, surfaces, k_f, spans, lo_v)
    if progress:
        progress(2, _V_STEPS + 2)
    if not low.ok:
        return None, low.conflict
    hi_v, good = v_hi, low
    for i in range(_V_STEPS):  # invariant: lo_v feasible, hi_v not
        mid = math.sqrt(lo_v * hi_v)
        at = _Attempt(cfg, surfaces, k_f, spans, mid)
        if at.ok:
            lo_v, good = mid, at
        else:
            hi_v = mid
        if progress:
            progress(3 + i, _V_STEPS + 2)
    return good, None


def _shrink(box, nominal, s: float):
    """The sub-box around the nominal surface, a fraction s of the way (in log) to the edges."""
    (k_lo, k_hi), (b_lo, b_hi) = box
    k0, b0 = nominal
    return (
        (k0 * (k_lo / k0) ** s, k0 * (k_hi / k0) ** s),
        (b0 * (b_lo / b0) ** s, b0 * (b_hi / b0) ** s),
    )


def coverage(name: str, checks_by_surface: dict, cover: str | None = None) -> RobustCheck:
    """One check over the surfaces: passed everywhere?, and the worst surface.

    ``checks_by_surface`` maps (k_c, b_c) to that surface's checks; the worst
    is a failing one, else the one with the smallest value. A surface that
    lacks the check (its simulation was not run) counts against it.

    Parameters
    ----------
    name : str
        The check's name (at least one surface must have it).
    checks_by_surface : dict
        ``{(k_c, b_c): [Check, ...]}``, every surface of the cover.
    cover : str, optional
        How the box was covered, for the result's ``coverage``; default ``grid:N``
        with N the surfaces that have the check.

    Returns
    -------
    RobustCheck
        Passed when no surface fails and none lacks the check; ``worst`` holds
        the worst surface's k_c, b_c and value (the first failing surface,
        else the smallest finite value).
    """
    rows = [(s, c) for s, cs in checks_by_surface.items() for c in cs if c.name == name]
    failing = [(s, c) for s, c in rows if not c.passed]
    numeric = [(s, c) for s, c in rows if isinstance(c.value, float) and math.isfinite(c.value)]
    if failing:
        (k, b), c = failing[0]
    elif numeric:
        (k, b), c = min(numeric, key=lambda r: r[1].value)
    else:
        (k, b), c = rows[0]
    missing = len(checks_by_surface) - len(rows)
    detail = (
        f"{len(failing)} of {len(rows)} surfaces fail" if failing else f"passes on all {len(rows)}"
    ) + (f" ({missing} not simulated: their design checks fail)" if missing else "")
    return RobustCheck(
        name, not failing and not missing, cover or f"grid:{len(rows)}",
        {"k_c": k, "b_c": b, "value": c.value}, detail, c.scale,
    )  # fmt: skip


def robust_design(cfg: Config, n: int = GRID, progress=None) -> RobustDesign:
    """Synthesise one controller for every surface of the file's box (Section V over the box).

    Parameters
    ----------
    cfg : Config
        A configuration whose ``environment.k_c`` and/or ``b_c`` is a range.
    n : int
        Surfaces per axis checked (an n x n grid, corners included).
    progress : callable, optional
        ``progress(done, total)``.

    Returns
    -------
    RobustDesign

    Raises
    ------
    ValueError
        Without a box, or with ``rho`` or ``P_f`` given (each surface needs its own).
    """
    box = cfg.box
    if box is None:
        raise ValueError(
            "robust_design needs environment.k_c or environment.b_c as a range [lo, hi]"
        )
    if cfg.controller.rho is not None or cfg.controller.P_f is not None:
        raise ValueError(
            "a box needs a P_f per surface: controller.rho and controller.P_f cannot be given"
        )
    nominal = (cfg.environment.k_c, cfg.environment.b_c)
    surfaces = grid_surfaces(box, n)
    m = cfg.robot.mass
    # the position gains as design() chooses them (the paper's loop on a mass != 1), fixed for
    # every surface, so that the controller reported and the designs checked are one
    ctl, _rule = position_gains(cfg, cfg.controller, m)
    if (ctl.k_p, ctl.k_d) != (cfg.controller.k_p, cfg.controller.k_d):
        cfg = replace(cfg, controller=ctl, given=cfg.given | {"controller.k_p", "controller.k_d"})
    k_f = ctl.k_f if ctl.k_f is not None else m * ctl.force_bandwidth**2 / nominal[0]
    if len(surfaces) == 1:  # a box of zero width: the nominal design, exactly
        d = design(config_at(cfg, *surfaces[0]))
        designs = {surfaces[0]: d}
        checks = tuple(
            coverage(c.name, {s: d.checks for s, d in designs.items()}) for c in d.checks
        )
        return RobustDesign(
            box, 1, "the nominal design (a box of zero width)", d.controller_dict(), d.x2_star, checks,
            None if d.ok else "the nominal design fails its checks", None, [(*surfaces[0], d)], cfg.source,
            ((*surfaces[0], tuple(d.checks)),),
        )  # fmt: skip
    best, conflict = _search(cfg, surfaces, k_f, progress)
    subrange = None
    if best is None:
        # the widest sub-box around the nominal surface that admits a controller
        lo, hi = 0.0, 1.0
        for _ in range(_SUB_STEPS):
            mid = 0.5 * (lo + hi)
            sub = grid_surfaces(_shrink(box, nominal, mid), min(n, 3))
            ok, _ = _search(cfg, sub, k_f)
            lo, hi = (mid, hi) if ok is not None else (lo, mid)
        subrange = _shrink(box, nominal, lo) if lo > 0.0 else None
        if subrange is None:
            conflict += "; no sub-box around the nominal surface admits a controller either" + (
                " (the nominal surface fails alone)" if not nominal_design(cfg).ok else ""
            )
        return RobustDesign(box, n, _OBJECTIVE, None, None, (), conflict, subrange, [], cfg.source)
    names = [c.name for c in next(iter(best.designs.values())).checks]
    by_surface = {s: d.checks for s, d in best.designs.items()}
    checks = tuple(coverage(name, by_surface) for name in names)
    designs = [(k, b, d) for (k, b), d in best.designs.items()]
    rows = tuple((k, b, tuple(d.checks)) for k, b, d in designs)
    return RobustDesign(
        box, n, _OBJECTIVE, best.controller, best.v, checks, None, None, designs, cfg.source, rows
    )


def design_at(cfg: Config, r: RobustDesign, k_c: float, b_c: float) -> Design:
    """The design of one surface of the box with the shared controller and a P_f of its own.

    Any surface, not only the grid's: P_f is the eq. (10) matrix whose x2* is
    the box's common x2* (kept inside the surface's admissible rho interval),
    as :func:`robust_design` chose it on the grid.

    Parameters
    ----------
    cfg : Config
        The box's configuration.
    r : RobustDesign
        A design over the box that found a controller.
    k_c, b_c : float
        The surface (N/mm, N s/mm).

    Returns
    -------
    Design
        Its checks say whether Section V holds there.

    Raises
    ------
    ValueError
        When ``r`` has no controller.
    """
    return design(surface_config(cfg, r, k_c, b_c))


def surface_config(cfg: Config, r: RobustDesign, k_c: float, b_c: float) -> Config:
    """The one-surface configuration whose design is :func:`design_at`'s.

    So that a one-surface study (``verify``) can run the box's controller on
    that surface from a configuration, as it runs any file.

    Parameters
    ----------
    cfg : Config
        The box's configuration.
    r : RobustDesign
        A design over the box that found a controller.
    k_c, b_c : float
        The surface (N/mm, N s/mm).

    Returns
    -------
    Config
        ``cfg`` at (k_c, b_c), its controller fixed to the box's and its rho chosen.

    Raises
    ------
    ValueError
        When ``r`` has no controller.
    """
    if r.controller is None:
        raise ValueError("the robust design found no controller")
    ctl = r.controller
    span = rho_interval(k_c, b_c, ctl["k_f"] / cfg.robot.mass)
    keys = dict(
        k_f=ctl["k_f"],
        x1_d=ctl["x1_d"],
        gamma1=ctl["gamma1"],
        gamma2=ctl["gamma2"],
        margin=None,
        P_f=None,
    )
    if span is None:  # no certificate: the design reports the failing Q_f check
        return config_at(cfg, k_c, b_c, rho=None, **keys)
    rho = _rho_for((k_c, b_c), span, cfg.setpoint.f_c_d, r.x2_star_worst)
    return config_at(cfg, k_c, b_c, rho=rho, **keys)


def surface_margin(checks) -> float:
    """A surface's worst margin: the smallest :attr:`~hybridforce.synthesis.checks.Check.margin` of its checks.

    Dimensionless: >= 0 when every check passes (positive: with room), <= 0
    when one fails (each check's verdict decides the sign of its margin,
    whatever its own tolerance). A failing check without a margin of its own (not computed)
    counts as -1; a surface none of whose checks has a margin counts as 0
    (passing) or -1 (failing).

    Parameters
    ----------
    checks : iterable of Check
        One surface's checks.

    Returns
    -------
    float
    """
    margins = []
    for c in checks:
        if c.margin is not None and math.isfinite(c.margin):
            # the verdict decides the sign (a check's own tolerance can leave a passing one at -1e-12)
            margins.append(max(c.margin, 0.0) if c.passed else min(c.margin, 0.0))
        elif not c.passed:
            margins.append(-1.0)
    return min(margins, default=0.0)


def worst_surface(r: RobustDesign) -> tuple[float, float, float]:
    """The box's worst surface: the one checked with the smallest :func:`surface_margin`.

    Over :attr:`RobustDesign.surfaces` (for :func:`robust_design`, the grid
    and its design checks; for ``verify_box``, every surface it checked);
    the first of equals, in grid order.

    Parameters
    ----------
    r : RobustDesign
        A design over the box with its surfaces.

    Returns
    -------
    (float, float, float)
        k_c (N/mm), b_c (N s/mm) and its worst margin.

    Raises
    ------
    ValueError
        When ``r`` checked no surface (the box admits no controller).
    """
    if not r.surfaces:
        raise ValueError("the box admits no controller: no surface was checked")
    k, b, checks = min(r.surfaces, key=lambda row: surface_margin(row[2]))
    return k, b, surface_margin(checks)


@dataclass(frozen=True)
class CheckCoverage:
    """One check over the surfaces of a box: how many pass, its worst margin and where.

    Attributes
    ----------
    name : str
        The check.
    passing, checked : int
        Surfaces where it passes, and surfaces checked (a surface that lacks the
        check, its simulation not run, counts as checked and not passing).
    margin : float or None
        Its smallest :attr:`~hybridforce.synthesis.checks.Check.margin` over the
        surfaces where it fails (when it fails somewhere), else over all; None
        when those have none.
    k_c, b_c : float
        Where it is worst: that smallest margin's surface, else the first
        failing surface, else :func:`coverage`'s worst.
    """

    name: str
    passing: int
    checked: int
    margin: float | None
    k_c: float
    b_c: float


def check_coverage(r: RobustDesign) -> tuple[CheckCoverage, ...]:
    """Every check's coverage over the surfaces a box's design or verification checked.

    Read from :attr:`RobustDesign.surfaces` and :attr:`RobustDesign.checks`;
    nothing is recomputed.

    Parameters
    ----------
    r : RobustDesign
        A design over the box with its surfaces (``robust_design`` or ``verify_box``).

    Returns
    -------
    tuple of CheckCoverage
        In the order of ``r.checks``.
    """
    out = []
    for rc in r.checks:
        rows = [(k, b, c) for k, b, cs in r.surfaces for c in cs if c.name == rc.name]
        passing = sum(1 for _, _, c in rows if c.passed)
        pool = [row for row in rows if not row[2].passed] or rows  # a failing surface first
        scored = [row for row in pool if row[2].margin is not None]
        margin = None
        if scored:
            k, b, c = min(scored, key=lambda row: row[2].margin)
            margin = c.margin
        elif pool:
            k, b, _ = pool[0]
        else:
            k, b = rc.worst["k_c"], rc.worst["b_c"]
        out.append(CheckCoverage(rc.name, passing, len(r.surfaces), margin, k, b))
    return tuple(out)


def in_box(box, k_c: float, b_c: float, rtol: float = 1e-9) -> bool:
    """Whether a surface lies in the box (ends included, to ``rtol`` relative).

    Parameters
    ----------
    box : ((float, float), (float, float))
        (k_lo, k_hi), (b_lo, b_hi).
    k_c, b_c : float
        The surface (N/mm, N s/mm).
    rtol : float
        Relative slack at the ends.

    Returns
    -------
    bool
    """
    (k_lo, k_hi), (b_lo, b_hi) = box
    return k_lo * (1 - rtol) <= k_c <= k_hi * (1 + rtol) and b_lo * (1 - rtol) <= b_c <= b_hi * (
        1 + rtol
    )


def _g(x: float) -> str:
    return f"{x:.4g}"


def nominal_design(cfg: Config) -> Design:
    """The design at the nominal surface (for the commands that take one surface).

    Parameters
    ----------
    cfg : Config
        The configuration; its environment's nominal k_c and b_c are used,
        its ranges dropped.

    Returns
    -------
    Design
        :func:`~hybridforce.synthesis.design.design` of that one surface.
    """
    return design(config_at(cfg, cfg.environment.k_c, cfg.environment.b_c))


def box_config_mapping(cfg: Config, r: RobustDesign) -> dict:
    """The box's robust design in the input format: the box, the set-point, its one controller.

    What ``hforce design BOX -o FILE`` writes. The controller keys are explicit
    (k_p, k_d, k_f, x1_d, gamma1, gamma2, and the file's own law and robot keys);
    P_f is not written, since each surface of the box gets its own (Lemma 5.1).
    ``hforce simulate``, ``verify``, ``basin``, ``noise`` and ``report`` on that
    file run this controller.

    Parameters
    ----------
    cfg : Config
        The box file's configuration.
    r : RobustDesign
        Its robust design, with a controller.

    Returns
    -------
    dict
        ``{section: {key: value}}``, ready for :func:`hybridforce.config.load.dump_config_yaml`.

    Raises
    ------
    ValueError
        When the robust design found no controller.
    """
    if r.controller is None:
        raise ValueError("the box admits no controller: nothing to write")
    (k_lo, k_hi), (b_lo, b_hi) = cfg.box
    given = config_to_mapping(cfg, only_given=True)
    env = {**given.get("environment", {})}
    env["k_c"] = [k_lo, k_hi] if k_hi > k_lo else k_lo
    env["b_c"] = [b_lo, b_hi] if b_hi > b_lo else b_lo
    out = {**given, "environment": env}
    out["setpoint"] = {**given.get("setpoint", {}), "f_c_d": cfg.setpoint.f_c_d}
    ctl = {
        k: v for k, v in given.get("controller", {}).items() if k not in ("rho", "P_f", "margin")
    }
    for key in ("force_bandwidth", "x1_d_factor", "gamma1_position", "gamma2_position"):
        ctl.pop(key, None)
    ctl.update({k: float(v) for k, v in r.controller.items()})
    out["controller"] = ctl
    return out
