"""The certified sets of a design, one copy each: V_F, K0 and the Remark 5.2 impacts.

* :func:`lyapunov_value`: V_F(x) = (x - (x1_F, 0))^T P_f (x - (x1_F, 0)) (Lemma 5.1).
* :func:`impact_velocity_sup` and :func:`free_flight_impact`: the position-controlled
  free flight from rest, (-d, 0) under kappa_P, and the velocity at which it
  reaches the surface; :func:`certified_distance` turns x2* into K0 along the
  x1 axis, and says when every start from rest is certified.
* :func:`position_lyapunov_value` and :func:`position_level`: V_P, the energy of
  the position-controlled free flight, and the largest level c_P of it whose
  part in x1 < 0 the design certifies (it lies in K0; docs/method.md, section 6).
* :func:`k0_boundary`: the boundary of K0 in the phase plane, exactly: the
  free-flight orbit that reaches the surface at (0, x2*).
* :func:`impact_scan`: Remark 5.2 made a computation. Every impact (0, v),
  0 <= v <= x2*, flows under kappa_P in contact until f_c reaches gamma2, and
  must switch there inside L_VF(r_max); the scan gives the worst V_F/r_max at
  the switch and the peak contact force after it.

The design (:mod:`hybridforce.synthesis.design`) and the verification
(:mod:`hybridforce.studies.verify`) both call these functions, so the two can never
disagree about a certified set.

References
----------
R. Carloni, R. G. Sanfelice, A. R. Teel, C. Melchiorri, "A Hybrid Control
Strategy for Robust Contact Detection and Force Regulation", Lemma 5.1,
Remark 5.2, Theorem 6.3.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from hybridforce.core.closed_form import affine_states, extremes, first_up_root, flow_state
from hybridforce.core.closed_form_arrays import TINY, first_up_roots, lane_states
from hybridforce.core.contact import KelvinVoigt, piece_flow
from hybridforce.core.model import Guard, LoopParams, kappa_F, kappa_P, lyapunov_value
from hybridforce.core.roots import brentq, minimize_bounded

__all__ = [
    "CertifiedDistance",
    "ImpactScan",
    "certified_distance",
    "free_flight",
    "free_flight_from",
    "free_flight_impact",
    "impact",
    "impact_scan",
    "impact_velocity",
    "impact_velocity_sup",
    "in_K0",
    "in_K0_array",
    "in_level_set",
    "in_level_set_array",
    "k0_boundary",
    "lyapunov_value",
    "position_level",
    "position_lyapunov_value",
    "safe_level",
    "start_outside",
    "switch_time",
]

#: Relative slack on V_F/r_max <= 1 at the switch: rounding, not physics.
SWITCH_TOL = 1e-9


def safe_level(
    P: np.ndarray,
    k_c: float,
    b_c: float,
    f_c_d: float,
    floor: float | None,
    r_max: float,
) -> float | None:
    """A level r with {V_F <= r} inside x1 >= 0 and f_c > ``floor`` on it.

    Under kappa_F, V_F decreases, so such a set is invariant: once a run is
    inside it with q = 1 in contact, nothing can happen any more. The level is
    shrunk by 1e-9 so that the conclusion does not hang on rounding.

    Parameters
    ----------
    P : ndarray, shape (2, 2)
        P_f.
    k_c, b_c : float
        Contact stiffness (N/mm) and damping (N s/mm).
    f_c_d : float
        Force set-point (N).
    floor : float or None
        The force below which the law leaves force control inside x1 >= 0
        (:meth:`~hybridforce.core.laws.SwitchingLaw.force_floor`: gamma1 for H_c, 0
        for the disc. law); None when it has no such set.
    r_max : float
        The largest level inside x1 >= 0.

    Returns
    -------
    float or None
        The level, or None when there is none.
    """
    if floor is None or not (r_max > 0):
        return None
    w = np.array([k_c, b_c])
    wPw = float(w @ np.linalg.solve(P, w))
    r_f = (f_c_d - floor) ** 2 / wPw if f_c_d > floor else 0.0
    r = min(r_max, r_f) * (1.0 - 1e-9)
    return r if r > 0 else None


# ---------------------------------------------------------------------------
# Free flight under kappa_P and K0 along the x1 axis


def slowest_rate(k: float, d: float) -> float:
    """The slowest decay rate (1/s) of x'' + d x' + k x = 0: d/2, or k/(d/2 + sqrt(d^2/4 - k))."""
    h = 0.5 * d
    s = h * h - k
    return h if s <= 0.0 else k / (h + math.sqrt(s))


def _horizon(p: LoopParams) -> float:
    """A time (s) by which any free flight or in-contact approach is long decided.

    1000 time constants of the slowest of the three loops (free flight, kappa_P in
    contact, kappa_F in contact): a start 10^12 times farther than x1_d arrives
    within 28 of them.
    """
    pieces = [
        (p.k_p, p.k_d),
        (p.k_p + p.k_c, p.k_d + p.b_c),
        (p.k_f * p.k_c, p.k_f * p.b_c + p.k_v),
    ]
    return 1e3 / min(slowest_rate(k / p.mass, d / p.mass) for k, d in pieces)


def free_flight(p: LoopParams, d: float) -> tuple[float, float] | None:
    """(time, velocity) at which the kappa_P free flight from rest at (-d, 0) reaches x1 = 0.

    Exact: the first root of x1(t) on the closed-form piece q = 0, x1 < 0.

    Parameters
    ----------
    p : LoopParams
        The loop (k_p, k_d, x1_d are used).
    d : float
        Distance from the surface (mm), > 0.

    Returns
    -------
    (float, float) or None
        Arrival time (s) and velocity (mm/s), or None when the flight never
        reaches the surface.
    """
    return free_flight_from(p, -d, 0.0)


def free_flight_from(p: LoopParams, x1: float, x2: float) -> tuple[float, float] | None:
    """(time, velocity) at which the kappa_P free flight from (x1 < 0, x2) reaches x1 = 0.

    Parameters
    ----------
    p : LoopParams
        The loop.
    x1, x2 : float
        The start (mm, mm/s), x1 < 0.

    Returns
    -------
    (float, float) or None
        Arrival time (s) and velocity (mm/s), or None when it never arrives.
    """
    f = piece_flow(kappa_P(p), KelvinVoigt(p.k_c, p.b_c), False, p.mass)
    t = first_up_root(f, x1, x2, Guard(1.0, 0.0, 0.0, "contact"), _horizon(p))
    return None if t is None else (t, flow_state(f, x1, x2, t)[1])


def free_flight_impact(p: LoopParams, d: float) -> float | None:
    """Impact velocity x2 (mm/s) at x1 = 0 of the kappa_P free flight from rest at (-d, 0).

    Parameters
    ----------
    p : LoopParams
        The loop.
    d : float
        Distance from the surface (mm), > 0.

    Returns
    -------
    float or None
        The velocity at the surface (:func:`free_flight`), or None.
    """
    hit = free_flight(p, d)
    return None if hit is None else hit[1]


def position_lyapunov_value(p: LoopParams, x1, x2):
    """V_P(x) = m x2^2 / 2 + k_p (x1 - x1_d)^2 / 2: the energy of the free flight under kappa_P.

    Along the free flight (q = 0, x1 < 0: m x2' = -k_p (x1 - x1_d) - k_d x2)
    V_P' = -k_d x2^2 <= 0, whatever the contact model (there is no contact).
    Numpy-broadcast over x1, x2.

    Parameters
    ----------
    p : LoopParams
        The loop (k_p, x1_d and the mass are used).
    x1, x2 : float or ndarray
        Position (mm) and velocity (mm/s).

    Returns
    -------
    float or ndarray
        V_P (N mm).
    """
    return 0.5 * p.mass * np.square(x2) + 0.5 * p.k_p * np.square(np.subtract(x1, p.x1_d))


def position_level(p: LoopParams, x2_star: float) -> float | None:
    """c_P = V_P(0, x2*): the largest level of V_P whose part in x1 < 0 lies in K0.

    A free flight that starts in {V_P <= c_P, x1 < 0} stays in that set (V_P
    does not grow) and reaches the surface (x1_d > 0 lies outside the piece),
    where V_P(0, v) = m v^2 / 2 + k_p x1_d^2 / 2 <= c_P gives 0 <= v <= x2*:
    the start is in K0. Any larger level holds starts just left of (0, v) with
    v > x2*. None when the argument does not apply: k_p <= 0, k_d < 0,
    x1_d <= 0, an actuator limit (u is clipped, and V_P may grow), or x2* not
    a positive number.

    Parameters
    ----------
    p : LoopParams
        The loop.
    x2_star : float
        The largest certified impact velocity (mm/s).

    Returns
    -------
    float or None
        c_P (N mm), or None.
    """
    if not (p.k_p > 0.0 and p.k_d >= 0.0 and p.x1_d > 0.0 and p.u_max == math.inf):
        return None
    if x2_star is None or not (math.isfinite(x2_star) and x2_star > 0.0):
        return None
    return float(position_lyapunov_value(p, 0.0, x2_star))


def impact_velocity_sup(p: LoopParams) -> float:
    """sup over d > 0 of the free-flight impact velocity from rest at (-d, 0) (mm/s).

    The PD loop m x1'' = -k_p (x1 - x1_d) - k_d x1' from rest at -d reaches 0
    with velocity (d + x1_d) (-h'(t*)), where h is its normalised step
    response and h(t*) = x1_d / (d + x1_d). Underdamped (k_d^2 < 4 k_p), h
    crosses 0 with a non-zero slope, so the velocity grows without bound as
    d grows. Over- or critically damped, h stays positive and -h'/h tends to
    the slow rate lambda = k_d/2m - sqrt(k_d^2/4m^2 - k_p/m), so the velocity
    tends to lambda x1_d from below and never reaches it.

    Parameters
    ----------
    p : LoopParams
        The loop (k_p, k_d, x1_d).

    Returns
    -------
    float
        lambda x1_d, or ``inf`` for an underdamped position loop.
    """
    k, d = p.k_p / p.mass, p.k_d / p.mass  # the unit-mass loop x1'' = -k (x1 - x1_d) - d x1'
    s = 0.25 * d * d - k
    if s < 0.0:
        return math.inf
    h = 0.5 * d
    # lambda = h - sqrt(h^2 - k), written without cancellation
    lam = k / (h + math.sqrt(s))
    return lam * p.x1_d


def k0_boundary(p: LoopParams, x2_star: float, x1_min: float = -math.inf) -> np.ndarray:
    """The boundary of K0 in x1 < 0: the kappa_P free-flight orbit through (0, x2*), backwards.

    A start (x1 < 0, x2) with q = 0 is in K0 when its free flight first reaches
    x1 = 0 at a velocity in [0, x2*] (:func:`free_flight_from`). Orbits of the
    free flight do not cross, and each point of x1 < 0 reaches the surface
    faster the farther out its orbit lies, so K0 is the region enclosed by the
    orbit that arrives at (0, x2*) and the surface x1 = 0: this function
    follows that orbit backwards in time, in closed form, until it is back on
    x1 = 0 (at (0, -w), located to rounding), or until x1 < ``x1_min`` (K0 is
    then unbounded there, as for an overdamped kappa_P whose impacts stay
    below x2*). Every point of it hits the surface at exactly x2*.

    Parameters
    ----------
    p : LoopParams
        The loop (k_p, k_d, x1_d, mass).
    x2_star : float
        The admissible impact velocity (mm/s), > 0.
    x1_min : float
        Where to stop an orbit that does not come back (mm); it must be finite
        when the orbit does not return within 1000 time constants.

    Returns
    -------
    ndarray, shape (m, 2)
        Points (x1, x2) from (0, x2*) backwards in time: the last one is on
        x1 = 0 with x2 < 0, or the first one with x1 < ``x1_min``.

    Raises
    ------
    ValueError
        If x2* is not a positive finite number.
    """
    if not (math.isfinite(x2_star) and x2_star > 0):
        raise ValueError(f"x2* = {x2_star!r} is not a positive admissible impact velocity")
    f = piece_flow(kappa_P(p), KelvinVoigt(p.k_c, p.b_c), False, p.mass)
    step = 1.0 / max(math.sqrt(f.k), f.d, 1e-300)  # a characteristic time of the flight (s)

    def at(tau):  # the state tau seconds before reaching (0, x2*)
        return affine_states(f.k, f.d, f.u, 0.0, x2_star, -np.asarray(tau, dtype=float))

    out = [np.array([[0.0, x2_star]])]
    t0 = 0.0
    with np.errstate(over="ignore", invalid="ignore"):
        for _ in range(1000):
            taus = t0 + step * np.arange(1, 129) / 128.0
            x1, x2 = at(taus)
            finite = np.isfinite(x1) & np.isfinite(x2)
            back = np.nonzero(finite & (x1 >= 0.0))[0]
            gone = np.nonzero(~finite | (x1 < x1_min))[0]
            if back.size and (not gone.size or back[0] < gone[0]):
                i = back[0]
                lo = taus[i - 1] if i else t0
                tr = brentq(lambda t: float(at(t)[0]), lo, taus[i], xtol=1e-15, rtol=1e-15)
                end = np.column_stack(at(tr))
                end[0, 0] = 0.0
                out += [np.column_stack([x1[:i], x2[:i]]), end]
                return np.vstack(out)
            if gone.size:
                i = gone[0] + int(finite[gone[0]])  # keep the first point past x1_min
                out.append(np.column_stack([x1[:i], x2[:i]]))
                if finite[gone[0]]:
                    return np.vstack(out)
                break
            out.append(np.column_stack([x1, x2]))
            t0 = taus[-1]
    if not math.isfinite(x1_min):
        raise ValueError("the free-flight orbit through (0, x2*) does not return: give x1_min")
    return np.vstack(out)


@dataclass(frozen=True)
class CertifiedDistance:
    """K0 along the x1 axis: starts (-d, 0) with 0 < d <= ``distance`` are certified.

    ``distance`` is ``inf`` when every start from rest is certified, and
    ``reason`` then says why; ``impact_sup`` is the supremum of the
    free-flight impact velocity (mm/s).
    """

    distance: float
    impact_sup: float
    reason: str = ""

    @property
    def unbounded(self) -> bool:
        """Whether every start from rest is certified."""
        return math.isinf(self.distance)

    def to_dict(self) -> dict:
        """The JSON form: ``null`` distance when unbounded, with the reason."""
        return {
            "distance": None if self.unbounded else self.distance,
            "unbounded": self.unbounded,
            "impact_sup": None if math.isinf(self.impact_sup) else self.impact_sup,
            "reason": self.reason,
        }


def certified_distance(p: LoopParams, x2_star: float) -> CertifiedDistance:
    """Distance d (mm) whose free-flight impact velocity from (-d, 0) equals x2*.

    The impact velocity grows with d (the PD free flight from rest is a
    monotone approach), so d is the unique root, and every start in [-d, 0)
    hits the surface no faster than x2*. When the velocity never reaches x2*
    (:func:`impact_velocity_sup` <= x2*), every start from rest is certified
    and the distance is ``inf``.

    Parameters
    ----------
    p : LoopParams
        The loop.
    x2_star : float
        The admissible impact velocity (mm/s), > 0.

    Returns
    -------
    CertifiedDistance

    Raises
    ------
    ValueError
        If x2* is not a positive finite number.
    """
    if not (math.isfinite(x2_star) and x2_star > 0):
        raise ValueError(f"x2* = {x2_star!r} is not a positive admissible impact velocity")
    sup = impact_velocity_sup(p)
    if sup <= x2_star:
        reason = (
            f"the position loop is overdamped (k_d^2 >= 4 {'m ' if p.mass != 1.0 else ''}k_p): free flight from rest reaches the "
            f"surface below lambda x1_d = {sup:.6g} mm/s <= x2* = {x2_star:.6g} mm/s from any distance"
        )
        return CertifiedDistance(math.inf, sup, reason)

    def f(d: float) -> float:
        v = free_flight_impact(p, d)
        return (v if v is not None else 0.0) - x2_star

    hi = max(1e-9, p.x1_d)
    while f(hi) < 0.0:
        hi *= 2.0
        if hi > 1e12:  # unreachable when sup > x2*; a guard against rounding
            return CertifiedDistance(math.inf, sup, "no start from rest reaches x2*")
    d = float(brentq(f, 0.0, hi, xtol=1e-300, rtol=4 * np.finfo(float).eps, maxiter=200))
    return CertifiedDistance(d, sup)


# ---------------------------------------------------------------------------
# Remark 5.2: impacts (0, v), 0 <= v <= x2*


@dataclass(frozen=True)
class Impact:
    """One impact (0, v), q = 0: where it switches to kappa_F and how hard it then pushes.

    ``switch`` is None when the impact never reaches ell_gamma2 (it leaves the
    surface, or the position loop's contact force stays below gamma2);
    ``t_switch`` is the time (s) from the impact to the switch.
    """

    v: float
    switch: tuple[float, float] | None
    ratio: float
    peak_force: float
    t_switch: float = math.nan


def impact(p: LoopParams, P: np.ndarray, r_max: float, v: float) -> Impact:
    """Follow the impact (0, v) under kappa_P in contact to ell_gamma2, then kappa_F (closed form).

    Parameters
    ----------
    p : LoopParams
        The loop.
    P : ndarray, shape (2, 2)
        P_f.
    r_max : float
        The largest level of V_F inside x1 >= 0.
    v : float
        Impact velocity (mm/s), >= 0.

    Returns
    -------
    Impact
        Where it switches, V_F/r_max there, the peak force after it, and when.
    """
    fp, ff, T, _, _ = _impact_pieces(p)
    up = switch_time(p, v)
    if not math.isfinite(up):
        return Impact(v, None, math.inf, math.nan)
    if up == 0.0:
        x = (0.0, v)
    else:
        x = flow_state(fp, 0.0, v, up)
    ratio = lyapunov_value(P, p.x1_F, *x) / r_max
    peak = max(p.gamma2, extremes(ff, x[0], x[1], p.k_c, p.b_c, 0.0, T)[1])
    return Impact(v, x, ratio, peak, up)


@functools.lru_cache(maxsize=256)
def _impact_pieces(p: LoopParams) -> tuple:
    """What every impact of a loop shares: the kappa_P and kappa_F pieces in contact, the
    horizon, and the guards of the switch (f_c = gamma2) and of a release (x1 = 0).

    An impact scan asks about a hundred impacts of one loop; these are built once.
    """
    model = KelvinVoigt(p.k_c, p.b_c)
    return (
        piece_flow(kappa_P(p), model, True, p.mass),
        piece_flow(kappa_F(p), model, True, p.mass),
        _horizon(p),
        Guard(p.k_c, p.b_c, -p.gamma2, "jump"),
        Guard(-1.0, 0.0, 0.0, "release"),
    )


def switch_time(p: LoopParams, v: float) -> float:
    """Time (s) from the impact (0, v) under kappa_P in contact to the switch on ell_gamma2 (:func:`impact`'s).

    0 when b_c v >= gamma2 (the jump happens at the impact), ``inf`` when the
    flow leaves the surface first or never reaches gamma2 within the horizon.

    Parameters
    ----------
    p : LoopParams
        The loop.
    v : float
        Impact velocity (mm/s), >= 0.

    Returns
    -------
    float
        The time (s).
    """
    if p.b_c * v >= p.gamma2:  # arrives inside D_0
        return 0.0
    fp, _, T, to_gamma2, release_guard = _impact_pieces(p)
    up = first_up_root(fp, 0.0, v, to_gamma2, T)
    if up is None:
        return math.inf
    release = first_up_root(fp, 0.0, v, release_guard, up)
    if release is not None and release < up:
        return math.inf
    return up


@dataclass(frozen=True)
class ImpactScan:
    """Remark 5.2 over the impacts (0, v), v in [0, x2*].

    Attributes
    ----------
    n : int
        Impact velocities sampled (both ends included), before refinement.
    worst_ratio : float
        The largest V_F/r_max at the switch (``inf`` when some impact never switches).
    worst_v : float
        The impact velocity (mm/s) where it occurs.
    peak_force : float
        The largest contact force (N) over the impacts, up to the switch and after it.
    peak_v : float
        The impact velocity where it occurs.
    no_switch : tuple of float
        Sampled impact velocities that never switch to kappa_F.
    """

    n: int
    worst_ratio: float
    worst_v: float
    peak_force: float
    peak_v: float
    no_switch: tuple[float, ...]

    @property
    def switches_inside(self) -> bool:
        """Every impact switches to kappa_F inside L_VF(r_max)."""
        return not self.no_switch and self.worst_ratio <= 1.0 + SWITCH_TOL


def _refine_max(fun, grid: np.ndarray, values: np.ndarray) -> tuple[float, float]:
    """Refine the largest sample of a smooth function of v by a bounded 1-D search."""
    i = int(np.argmax(values))
    best_v, best = float(grid[i]), float(values[i])
    lo, hi = float(grid[max(i - 1, 0)]), float(grid[min(i + 1, len(grid) - 1)])
    if hi > lo and math.isfinite(best):
        res = minimize_bounded(lambda v: -fun(v), (lo, hi), xatol=1e-10 * hi)
        if -res.fun > best:
            best_v, best = float(res.x), float(-res.fun)
    return best_v, best


def impact_scan(
    p: LoopParams, P: np.ndarray, r_max: float, x2_star: float, n: int = 65
) -> ImpactScan:
    """Remark 5.2 as a computation: every impact (0, v), 0 <= v <= x2*, and its switch.

    Each impact flows under kappa_P in contact (closed form) to the first
    upward crossing of ell_gamma2 (f_c = gamma2), where H_c jumps to q = 1;
    an impact with b_c v >= gamma2 jumps at once. The state there must lie in
    L_VF(r_max): then Lemma 5.1 keeps it in x1 >= 0 with f_c > gamma1 for
    ever. The worst V_F/r_max and the peak force are taken over ``n`` evenly
    spaced v, and each is then refined by a bounded search between the
    neighbours of its worst sample.

    Parameters
    ----------
    p : LoopParams
        The loop.
    P : ndarray, shape (2, 2)
        P_f.
    r_max : float
        The largest level of V_F inside x1 >= 0.
    x2_star : float
        The admissible impact velocity (mm/s).
    n : int, optional
        Impact velocities sampled, both ends included (>= 2).

    Returns
    -------
    ImpactScan
    """
    grid = np.linspace(0.0, x2_star, max(int(n), 2))
    impacts = [impact(p, P, r_max, float(v)) for v in grid]
    no_switch = tuple(im.v for im in impacts if im.switch is None)
    ratios = np.array([im.ratio for im in impacts])
    peaks = np.array([im.peak_force if im.switch is not None else -math.inf for im in impacts])
    if no_switch:
        i = int(np.argmax(ratios))
        worst_v, worst = float(grid[i]), math.inf
    else:
        worst_v, worst = _refine_max(lambda v: impact(p, P, r_max, v).ratio, grid, ratios)
    if np.all(np.isneginf(peaks)):
        peak_v, peak = math.nan, math.nan
    else:
        peak_v, peak = _refine_max(
            lambda v: (lambda im: im.peak_force if im.switch is not None else -math.inf)(
                impact(p, P, r_max, v)
            ),
            grid,
            peaks,
        )
    return ImpactScan(len(grid), worst, worst_v, peak, peak_v, no_switch)


def start_outside(design, x0: tuple[float, float], q0: int, law: str) -> str | None:
    """Why a start is outside the design's certified sets, or None when it is inside.

    For H_c: with q0 = 0, K0 (the free flight under kappa_P reaches the surface
    at an impact velocity in [0, x2*]; on the x1 axis, d <= d_cert); with
    q0 = 1, L_VF(r_max). Other laws have no certified set of their own.

    Parameters
    ----------
    design : Design
        The design (x2*, P_f, r_max, the certified distance).
    x0 : (float, float)
        The start (mm, mm/s).
    q0 : int
        The initial mode.
    law : str
        The switching law simulated.

    Returns
    -------
    str or None
        A sentence for the user, or None when the start is certified.
    """
    x1, x2 = float(x0[0]), float(x0[1])
    if law != "hybrid":
        return f"the {law} law has no certified set: only H_c's starts are certified"
    if not design.ok or design.certified is None:
        return "the design fails its checks, so nothing is certified"
    if q0 == 1:
        ratio = lyapunov_value(design.P_f, design.x1_F, x1, x2) / design.r_max
        return None if ratio <= 1.0 else f"V_F/r_max = {ratio:.4g} > 1 (outside L_VF(r_max))"
    if x1 > 0.0:
        return "q0 = 0 inside the surface is not in K0 (K0 starts at x1 <= 0)"
    cert = design.certified
    if x2 == 0.0 and x1 < 0.0 and not cert.unbounded:
        d = -x1
        if d <= cert.distance:
            return None
        return (
            f"x1 = {x1:.4g} mm is {d / cert.distance:.3g} x the certified distance "
            f"d_cert = {cert.distance:.4g} mm (K0 along the x1 axis)"
        )
    hit = (0.0, x2) if x1 == 0.0 else free_flight_from(design.loop_params(), x1, x2)
    if hit is not None and 0.0 <= hit[1] <= design.x2_star:
        return None
    v = "never reaches the surface" if hit is None else f"reaches the surface at {hit[1]:.4g} mm/s"
    return f"the free flight {v}; K0 needs 0 <= v <= x2* = {design.x2_star:.4g} mm/s"


def impact_velocity(p, x1: float, x2: float) -> float | None:
    """Velocity (mm/s) at which the kappa_P free flight from (x1 < 0, x2) first reaches x1 = 0, or None.

    Parameters
    ----------
    p : LoopParams
        The loop (k_p, k_d, x1_d, mass; the flight is unsaturated).
    x1, x2 : float
        The start (mm, mm/s), x1 < 0.

    Returns
    -------
    float or None
        The impact velocity x2 (mm/s) at the first arrival (:func:`free_flight_from`),
        or None when the flight never reaches the surface.
    """
    hit = free_flight_from(p, x1, x2)
    return None if hit is None else hit[1]


def in_K0(p, x2_star: float, x1: float, x2: float) -> bool:
    """The start (x1, x2), q0 = 0, is in K0: its free flight hits x1 = 0 at a velocity in [0, x2*].

    Parameters
    ----------
    p : LoopParams
        The loop (its kappa_P free flight).
    x2_star : float
        The admissible impact velocity x2* (mm/s).
    x1, x2 : float
        The start (mm, mm/s).

    Returns
    -------
    bool
        False for x1 > 0; for x1 = 0, whether 0 <= x2 <= x2*; for x1 < 0,
        whether the flight arrives with 0 <= v <= x2* (:func:`impact_velocity`).
    """
    if x1 > 0.0:
        return False
    if x1 == 0.0:
        return 0.0 <= x2 <= x2_star
    v = impact_velocity(p, x1, x2)
    return v is not None and 0.0 <= v <= x2_star


def in_level_set(P: np.ndarray, x1_F: float, r: float, x1: float, x2: float) -> bool:
    """V_F(x) = (x - (x1_F, 0))^T P_f (x - (x1_F, 0)) <= r.

    Parameters
    ----------
    P : ndarray, shape (2, 2)
        P_f of Lemma 5.1.
    x1_F : float
        The force-loop equilibrium f_c^d / k_c (mm).
    r : float
        The level (r_max for L_VF(r_max)).
    x1, x2 : float
        The state (mm, mm/s).

    Returns
    -------
    bool
        Whether x lies in the level set {V_F <= r}.
    """
    return lyapunov_value(P, x1_F, x1, x2) <= r


def in_level_set_array(P: np.ndarray, x1_F: float, r: float, x1, x2) -> np.ndarray:
    """V_F(x) <= r for arrays of states (:func:`in_level_set`, the same arithmetic).

    Parameters
    ----------
    P : ndarray, shape (2, 2)
        P_f.
    x1_F : float
        The force-loop equilibrium (mm).
    r : float
        The level.
    x1, x2 : ndarray
        States (mm, mm/s).

    Returns
    -------
    ndarray of bool
    """
    x1 = np.asarray(x1, dtype=float)
    x2 = np.broadcast_to(np.asarray(x2, dtype=float), x1.shape)
    return np.asarray(lyapunov_value(P, x1_F, x1, x2) <= r)


def in_K0_array(p: LoopParams, x2_star: float, x1, x2) -> np.ndarray:
    """:func:`in_K0` for arrays of starts (q0 = 0).

    The kappa_P free flight from every x1 < 0 to the surface, its first root
    by :func:`first_up_roots`; a start whose impact velocity lies within
    rounding of 0 or x2*, or whose root search is unsure, is decided by the
    scalar function.

    Parameters
    ----------
    p : LoopParams
        The loop.
    x2_star : float
        The admissible impact velocity (mm/s).
    x1, x2 : ndarray
        Starts (mm, mm/s).

    Returns
    -------
    ndarray of bool
    """
    x1 = np.asarray(x1, dtype=float)
    x2 = np.broadcast_to(np.asarray(x2, dtype=float), x1.shape)
    a1, a2 = x1.ravel(), x2.ravel()
    out = np.zeros(a1.shape, dtype=bool)
    on = a1 == 0.0
    out[on] = (0.0 <= a2[on]) & (a2[on] <= x2_star)
    neg = np.nonzero(a1 < 0.0)[0]
    if neg.size:
        f = piece_flow(kappa_P(p), KelvinVoigt(p.k_c, p.b_c), False, p.mass)
        T = np.full(neg.size, _horizon(p))
        r, unsure = first_up_roots(f, a1[neg], a2[neg], 1.0, 0.0, 0.0, T, np.ones(neg.size, bool))
        got = ~np.isnan(r)
        v = np.full(neg.size, np.nan)
        if got.any():
            v[got] = lane_states(f, a1[neg][got], a2[neg][got], r[got])[1]
        inside = got & (0.0 <= v) & (v <= x2_star)
        scale = abs(x2_star) + np.abs(v)
        unsure |= got & ((np.abs(v) <= TINY * scale) | (np.abs(v - x2_star) <= TINY * scale))
        out[neg] = inside
        for i in neg[unsure]:
            out[i] = in_K0(p, x2_star, float(a1[i]), float(a2[i]))
    return out.reshape(x1.shape)
