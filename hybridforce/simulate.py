"""Exact hybrid-time simulation of the closed loop H_cl (Section IV-D).

The flow is piecewise affine (:mod:`hybridforce.model`), so each piece is
integrated in closed form and each event (the surface x1 = 0, a threshold
f_c = gamma) is the first upward root of ``g(t) = n . x(t) + o`` along the
closed-form solution. ``g`` is a constant plus a combination of
``e^{-dt/2} C(t)`` and ``e^{-dt/2} S(t)``; its derivative has the same form,
so its critical points are known in closed form. Between two critical points
``g`` is monotone, and a sign change there brackets exactly one root, which
Brent's method locates to machine precision. No event can be missed between
samples, because there are no samples: no step size appears anywhere.

Hybrid time: a jump keeps x and t, changes q and adds one to j. Jumps have
priority on C ∩ D. A state that *arrives* in D (at the start, or at an
impact with b_c x2 >= gamma2) jumps at that instant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from .contact import ContactModel, contact_model
from .laws import SwitchingLaw, switching_law
from .model import Flow, Guard, LoopParams, cs, piece_flow

_EPS4 = 4.0 * np.finfo(float).eps
TERMINATIONS = ("t_max", "j_max", "non_finite", "settled", "event_limit")


# ---------------------------------------------------------------------------
# Closed form along one piece


def flow_state(f: Flow, x1: float, x2: float, t: float) -> tuple[float, float]:
    """State after time t (s) on the piece ``f`` from (x1, x2)."""
    if f.k > 0.0:
        xe = f.u / f.k
        y0 = x1 - xe
        ec, es = cs(f, t)
        h = 0.5 * f.d
        return (xe + ec * y0 + es * (x2 + h * y0), ec * x2 - es * (h * x2 + f.k * y0))
    # k = 0: x2' = -d x2 + u; only d = 0 occurs in H_cl
    if f.d == 0.0:
        return (x1 + x2 * t + 0.5 * f.u * t * t, x2 + f.u * t)
    e = math.exp(-f.d * t)
    ve = f.u / f.d
    return (x1 + ve * t + (x2 - ve) * (1.0 - e) / f.d, ve + (x2 - ve) * e)


def affine_states(k: float, d: float, u, x1, x2, t) -> tuple[np.ndarray, np.ndarray]:
    """Closed form of x1' = x2, x2' = -k x1 - d x2 + u, numpy-broadcast over u, x1, x2, t.

    The :class:`~hybridforce.model.Flow` formula (cosh/cos/1 and sinh/sin/t,
    scaled by e^{-dt/2}), overflow-safe for long overdamped intervals.
    Returns (x1(t), x2(t)).
    """
    t = np.asarray(t, dtype=float)
    if k > 0.0:
        xe = u / k
        y0 = x1 - xe
        h = 0.5 * d
        s = h * h - k
        if s < 0.0:
            w = math.sqrt(-s)
            e = np.exp(-h * t)
            ec, es = e * np.cos(w * t), e * np.sin(w * t) / w
        elif s > 0.0:
            mu = math.sqrt(s)
            e1, e2 = np.exp((mu - h) * t), np.exp((-mu - h) * t)
            small = mu * t < 1.0
            ec = 0.5 * (e1 + e2)
            es = np.where(
                small, np.exp(-h * t) * np.sinh(np.minimum(mu * t, 1.0)) / mu, 0.5 * (e1 - e2) / mu
            )
        else:
            e = np.exp(-h * t)
            ec, es = e, e * t
        return xe + ec * y0 + es * (x2 + h * y0), ec * x2 - es * (h * x2 + k * y0)
    if d == 0.0:
        return x1 + x2 * t + 0.5 * u * t * t, x2 + u * t
    e = np.exp(-d * t)
    ve = u / d
    return x1 + ve * t + (x2 - ve) * (1.0 - e) / d, ve + (x2 - ve) * e


def flow_states(f: Flow, x1: float, x2: float, t: np.ndarray) -> np.ndarray:
    """Vectorised :func:`flow_state`: states at times ``t`` (shape (n,)) -> (n, 2)."""
    return np.column_stack(affine_states(f.k, f.d, f.u, x1, x2, t))


class _Scalar:
    """g(t) = n . x(t) + o along one piece, with its critical points in closed form."""

    __slots__ = ("f", "g_inf", "P", "Q", "A1", "B1", "crit", "amp", "w", "phi", "quad")

    def __init__(self, f: Flow, x1: float, x2: float, n1: float, n2: float, o: float):
        self.f = f
        self.w = 0.0
        self.amp = None
        if f.k > 0.0:
            k, d = f.k, f.d
            h = 0.5 * d
            xe = f.u / k
            y0 = x1 - xe
            self.g_inf = n1 * xe + o
            P = n1 * y0 + n2 * x2
            Q = n1 * (x2 + h * y0) + n2 * (-h * x2 - k * y0)
            self.P, self.Q = P, Q
            s = f.s
            a1 = Q - h * P  # g' = e^{-dt/2} (a1 C + b1 S)
            b1 = s * P - h * Q
            self.A1, self.B1 = a1, b1
            self.quad = None
            if s < 0.0:
                w = math.sqrt(-s)
                self.w = w
                self.phi = math.atan2(b1 / w, a1)
                self.amp = math.hypot(P, Q / w)
                self.crit = None
            elif s > 0.0:
                mu = math.sqrt(s)
                r = -a1 * mu / b1 if b1 != 0.0 else math.inf
                self.crit = [math.atanh(r) / mu] if 0.0 < r < 1.0 else []
            else:
                self.crit = [-a1 / b1] if b1 != 0.0 and -a1 / b1 > 0.0 else []
        else:
            # constant acceleration (d = 0): g is a quadratic in t
            u = f.u
            c0 = n1 * x1 + n2 * x2 + o
            c1 = n1 * x2 + n2 * u
            c2 = 0.5 * n1 * u
            self.quad = (c0, c1, c2)
            self.g_inf = math.nan
            self.crit = [-c1 / (2.0 * c2)] if c2 != 0.0 and -c1 / (2.0 * c2) > 0.0 else []

    def __call__(self, t: float) -> float:
        if self.quad is not None:
            c0, c1, c2 = self.quad
            return c0 + t * (c1 + t * c2)
        ec, es = cs(self.f, t)
        return self.g_inf + ec * self.P + es * self.Q

    def with_slope(self, t: float) -> tuple[float, float]:
        """(g(t), g'(t)) from one evaluation of the closed form."""
        if self.quad is not None:
            c0, c1, c2 = self.quad
            return c0 + t * (c1 + t * c2), c1 + 2.0 * t * c2
        ec, es = cs(self.f, t)
        return self.g_inf + ec * self.P + es * self.Q, ec * self.A1 + es * self.B1

    def breakpoints(self, T: float):
        """Yield the critical points of g in (0, T), in order, then T."""
        if self.crit is not None:
            for c in sorted(self.crit):
                if 0.0 < c < T:
                    yield c
            yield T
            return
        w = self.w
        base = self.phi + 0.5 * math.pi
        m = math.floor(-base / math.pi) + 1
        while True:
            c = (base + m * math.pi) / w
            if c >= T:
                break
            if c > 0.0:
                yield c
            m += 1
        yield T

    def decayed_below(self, t: float) -> bool:
        """True when g can no longer reach 0 after t (decaying oscillation, g_inf < 0)."""
        if self.amp is None or self.g_inf >= 0.0:
            return False
        return self.amp * math.exp(-0.5 * self.f.d * t) < -self.g_inf


def _brent(g: _Scalar, a: float, b: float) -> float:
    """The root of g in [a, b], where g is monotone and changes sign.

    Safeguarded Newton (``rtsafe``): g' is known in closed form, a Newton step
    is taken when it stays inside the bracket and shrinks fast enough, else the
    bracket is bisected. Converged when the step is a few ulps of t.
    """
    if g.quad is not None:
        r = _quadratic_root_in(g.quad, a, b)
        if r is not None:
            return r
    sign = 1.0 if g(a) < 0.0 else -1.0
    lo, hi = a, b
    x = 0.5 * (lo + hi)
    dx_old = dx = hi - lo
    f, df = g.with_slope(x)
    f, df = sign * f, sign * df
    for _ in range(2000):
        if f == 0.0:
            return x
        if f < 0.0:
            lo = x
        else:
            hi = x
        if ((x - hi) * df - f) * ((x - lo) * df - f) > 0.0 or abs(2.0 * f) > abs(dx_old * df):
            dx_old, dx = dx, 0.5 * (hi - lo)
            xn = lo + dx
        else:
            dx_old, dx = dx, f / df
            xn = x - dx
        if xn == x or abs(dx) <= _EPS4 * abs(xn):
            return xn
        x = xn
        f, df = g.with_slope(x)
        f, df = sign * f, sign * df
    return brentq(g, a, b, xtol=1e-300, rtol=_EPS4, maxiter=2000)


def _quadratic_root_in(c: tuple[float, float, float], a: float, b: float) -> float | None:
    """The root of c0 + c1 t + c2 t^2 in [a, b], by the cancellation-free formula, or None."""
    c0, c1, c2 = c
    if c2 == 0.0:
        roots = [-c0 / c1] if c1 != 0.0 else []
    else:
        disc = c1 * c1 - 4.0 * c2 * c0
        if disc < 0.0:
            return None
        q = -0.5 * (c1 + math.copysign(math.sqrt(disc), c1))
        roots = [q / c2] + ([c0 / q] if q != 0.0 else [])
    inside = [r for r in roots if a <= r <= b]
    return min(inside) if inside else None


def first_up_root(f: Flow, x1: float, x2: float, guard: Guard, T: float) -> float | None:
    """First t in (0, T] where ``guard`` goes from < 0 to >= 0, or None.

    A piece that starts on (or past) the guard, moving away, does not fire
    at t = 0: the event that put it there was already applied.

    On an underdamped piece the local maxima of g lie on g_inf + Y e^{-d t/2}
    at equally spaced times, so they decrease, and the minima increase: once
    a maximum is below 0, none after it can reach 0, and once a minimum is
    above 0, g never goes below 0 again to cross upward. The search ends there. The cost is a few
    evaluations whatever the number of oscillations in (0, T].
    """
    g = _Scalar(f, x1, x2, guard.n1, guard.n2, guard.o)
    ta, ga = 0.0, g(0.0)
    first = True
    for tb in g.breakpoints(T):
        gb = g(tb)
        if ga < 0.0 <= gb:
            return _brent(g, ta, tb) if gb != 0.0 else tb
        if g.amp is not None and tb < T and (ga < gb < 0.0 or ga > gb > 0.0):
            return None  # a maximum below 0 (or a minimum above it): every later one is too
        if not first and g.decayed_below(tb) and gb < 0.0:
            return None
        first = False
        ta, ga = tb, gb
    return None


def enters_at_once(f: Flow, x1: float, x2: float, guard: Guard) -> bool:
    """True when the flow of ``f`` from a point *on* ``guard``'s line enters g >= 0 at once.

    Decided by the direction of the flow (g' > 0, or g' = 0 < g''), not by the
    sign of g at the point, which is rounding noise on the line.
    """
    a = -f.k * x1 - f.d * x2 + f.u
    g1 = guard.n1 * x2 + guard.n2 * a
    if g1 != 0.0:
        return g1 > 0.0
    return guard.n1 * a + guard.n2 * (-f.k * x2 - f.d * a) > 0.0


def _reverse(g: Guard, h: Guard | None) -> bool:
    """True when ``g`` watches the line of ``h`` from its other side."""
    return h is not None and g.n1 == -h.n1 and g.n2 == -h.n2 and g.o == -h.o


def all_roots(
    f: Flow, x1: float, x2: float, n1: float, n2: float, o: float, T: float
) -> list[float]:
    """Every root of n . x(t) + o in (0, T], either direction."""
    g = _Scalar(f, x1, x2, n1, n2, o)
    out = []
    ta, ga = 0.0, g(0.0)
    for tb in g.breakpoints(T):
        gb = g(tb)
        if ga * gb < 0.0:
            out.append(_brent(g, ta, tb))
        elif gb == 0.0:
            out.append(tb)
        ta, ga = tb, gb
        if g.amp is not None and g.amp * math.exp(-0.5 * f.d * tb) < abs(g.g_inf):
            break
    return out


def extremes(
    f: Flow, x1: float, x2: float, n1: float, n2: float, o: float, T: float
) -> tuple[float, float]:
    """(min, max) of n . x(t) + o over [0, T], exactly (endpoints and critical points).

    On an underdamped piece the first interior maximum and minimum bound every
    later one (the oscillation decays), so at most two critical points are
    evaluated besides the ends.
    """
    g = _Scalar(f, x1, x2, n1, n2, o)
    lo = hi = g(0.0)
    interior = 0
    for tb in g.breakpoints(T):
        v = g(tb)
        lo, hi = min(lo, v), max(hi, v)
        if g.amp is not None and tb < T:
            interior += 1
            if interior == 2:
                break
    return lo, hi


def last_root(
    f: Flow, x1: float, x2: float, n1: float, n2: float, o: float, T: float
) -> float | None:
    """The last root of n . x(t) + o in (0, T], either direction, or None.

    On an underdamped piece the oscillation about g_inf has amplitude
    Y e^{-d t/2} at its critical points, so it can cross 0 only while
    Y e^{-d t/2} > |g_inf|: the search starts two periods before that time
    (or before T) instead of at 0.
    """
    g = _Scalar(f, x1, x2, n1, n2, o)
    start = 0.0
    if g.amp is not None and g.w > 0.0:
        crit = next(iter(g.breakpoints(T)))
        if crit < T:
            h = 0.5 * f.d
            y = abs(g(crit) - g.g_inf) * math.exp(h * crit) if h > 0.0 else abs(g(crit) - g.g_inf)
            t_end = T
            if h > 0.0 and g.g_inf != 0.0 and y > 0.0:
                t_end = min(T, max(0.0, math.log(y / abs(g.g_inf)) / h))
            start = max(0.0, t_end - 4.0 * math.pi / g.w)
    roots = (
        all_roots(f, *flow_state(f, x1, x2, start), n1, n2, o, T - start)
        if start > 0.0
        else all_roots(f, x1, x2, n1, n2, o, T)
    )
    if start > 0.0 and g(start) == 0.0:
        roots.append(0.0)
    return start + max(roots) if roots else None


# ---------------------------------------------------------------------------
# Results


@dataclass(frozen=True)
class Event:
    """One event point of the hybrid arc.

    ``kind`` is ``contact`` (x1 reaches the surface, or the unilateral
    surface is touched again), ``release`` (contact is lost) or ``jump``
    (q changes). ``x`` is the state at the event, ``q`` the mode after it,
    ``j`` the jump counter after it.
    """

    t: float
    j: int
    kind: str
    x: tuple[float, float]
    q: int

    def to_dict(self) -> dict:
        return {"t": self.t, "j": self.j, "kind": self.kind, "x": list(self.x), "q": self.q}


@dataclass(frozen=True, eq=False)
class Piece:
    """One flow interval [t0, t1] at fixed (j, q, contact) with its closed-form flow."""

    t0: float
    t1: float
    j: int
    q: int
    contact: bool
    side: bool
    flow: Flow
    x0: tuple[float, float]


@dataclass(frozen=True, eq=False)
class HybridArc:
    """The solution on its hybrid time domain.

    ``t``, ``j``, ``x`` (n, 2), ``q`` hold every piece boundary (before and
    after each jump, so a jump appears as two points with the same t).
    ``dense_*`` hold samples for plotting, with ``dense_f_c`` the contact
    force; an empty array when dense output was not asked for.
    """

    t: np.ndarray
    j: np.ndarray
    x: np.ndarray
    q: np.ndarray
    dense_t: np.ndarray
    dense_j: np.ndarray
    dense_x: np.ndarray
    dense_q: np.ndarray
    dense_f_c: np.ndarray


@dataclass(frozen=True)
class Metrics:
    """What happened, in numbers (units: mm, mm/s, N, s)."""

    bounced: bool
    bounces: int
    jumps: int
    impact_velocity: float | None
    peak_penetration: float
    peak_force: float
    exceeds_f_c_max: bool | None
    force_overshoot: float | None
    settling_time: float | None
    final_state: tuple[float, float]
    final_q: int
    final_force: float
    termination: str
    min_contact_force: float | None = None

    def to_dict(self) -> dict:
        return {
            "bounced": self.bounced,
            "bounces": self.bounces,
            "jumps": self.jumps,
            "impact_velocity": self.impact_velocity,
            "peak_penetration": self.peak_penetration,
            "peak_force": self.peak_force,
            "exceeds_f_c_max": self.exceeds_f_c_max,
            "force_overshoot": self.force_overshoot,
            "settling_time": self.settling_time,
            "final_state": list(self.final_state),
            "final_q": self.final_q,
            "final_force": self.final_force,
            "termination": self.termination,
            "min_contact_force": self.min_contact_force,
        }


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """A simulation of H_cl: arc, events, metrics and how it ended.

    Failures are data: ``termination`` is one of ``t_max``, ``j_max``
    (Zeno or chattering: the run hit the jump limit), ``non_finite``,
    ``settled`` (stopped early inside a certified set) or ``event_limit``;
    ``message`` says it in words.
    """

    params: LoopParams
    x0: tuple[float, float]
    q0: int
    law: str
    contact: str
    method: str
    t_max: float
    j_max: int
    arc: HybridArc
    events: tuple[Event, ...]
    metrics: Metrics
    message: str
    f_c_max: float | None = None
    pieces: tuple[Piece, ...] = field(default=(), repr=False)

    @property
    def termination(self) -> str:
        return self.metrics.termination

    def to_dict(self, events: bool = True) -> dict:
        p = self.params
        out = {
            "method": self.method,
            "law": self.law,
            "contact": self.contact,
            "x0": list(self.x0),
            "q0": self.q0,
            "t_max": self.t_max,
            "j_max": self.j_max,
            "environment": {"k_c": p.k_c, "b_c": p.b_c},
            "setpoint": {"f_c_d": p.f_c_d, "f_c_max": self.f_c_max},
            "controller": {
                "k_p": p.k_p,
                "k_d": p.k_d,
                "k_f": p.k_f,
                "x1_d": p.x1_d,
                "gamma1": p.gamma1,
                "gamma2": p.gamma2,
            },
            **self.metrics.to_dict(),
            "message": self.message,
        }
        if events:
            out["events"] = [e.to_dict() for e in self.events]
            a = self.arc
            out["arc"] = {
                "t": a.t.tolist(),
                "j": a.j.tolist(),
                "x": a.x.tolist(),
                "q": a.q.tolist(),
            }
        return out

    def plot(self, path=None, design=None, **kw):
        """Draw the Fig. 7 picture (phase plane and time plots); see :mod:`hybridforce.plots`."""
        from . import plots

        return plots.plot_simulation(self, path=path, design=design, **kw)


# ---------------------------------------------------------------------------
# The simulator


@dataclass(frozen=True)
class StopInside:
    """Stop early once q = 1, in contact, inside {V_F <= r}: nothing can happen after.

    Used by analyses that only need the verdict (bounce or not); ``r`` must be
    a level whose sub-level set lies in x1 >= 0 and misses ell_gamma1.
    """

    P: np.ndarray
    x1_F: float
    r: float

    def __call__(self, x1: float, x2: float, q: int, contact: bool) -> bool:
        if q != 1 or not contact:
            return False
        z1 = x1 - self.x1_F
        P = self.P
        return P[0, 0] * z1 * z1 + 2.0 * P[0, 1] * z1 * x2 + P[1, 1] * x2 * x2 <= self.r


def simulate(
    params: LoopParams,
    x0: tuple[float, float] = (-1.0, 0.0),
    q0: int = 0,
    *,
    law: str = "hybrid",
    contact: str = "kelvin-voigt",
    t_max: float = 10.0,
    j_max: int = 1000,
    method: str = "exact",
    dense: bool = True,
    f_c_max: float | None = None,
    stop: StopInside | None = None,
) -> SimulationResult:
    """Simulate H_cl from (x0, q0) on hybrid time.

    Parameters
    ----------
    params : LoopParams
        Plant, contact and controller numbers.
    x0 : (float, float)
        Initial position (mm) and velocity (mm/s).
    q0 : {0, 1}
        Initial logic state (0: position control, 1: force control).
    law : str
        ``hybrid`` (H_c, Section IV), ``disc`` (Section III) or ``threshold``.
    contact : str
        ``kelvin-voigt`` (eq. (5)) or ``unilateral``.
    t_max : float
        Final flow time (s).
    j_max : int
        Jump limit; reaching it ends the run as Zeno/chattering.
    method : {"exact", "ivp"}
        Closed form (default) or scipy ``solve_ivp`` (:mod:`hybridforce.reference`).
    dense : bool
        Also return samples for plotting.
    f_c_max : float, optional
        Maximum allowed force, for the ``exceeds_f_c_max`` verdict.
    stop : StopInside, optional
        Early stop for verdict-only analyses.

    Returns
    -------
    SimulationResult
    """
    if method == "ivp":
        from .reference import simulate_ivp

        return simulate_ivp(
            params,
            x0,
            q0,
            law=law,
            contact=contact,
            t_max=t_max,
            j_max=j_max,
            dense=dense,
            f_c_max=f_c_max,
            stop=stop,
        )
    if method != "exact":
        raise ValueError(f"unknown method {method!r}; expected 'exact' or 'ivp'")
    model = contact_model(contact, params.k_c, params.b_c)
    sw = switching_law(law, params)
    ctrl = sw.controllers()
    run = _Run(
        params, model, sw, ctrl, float(x0[0]), float(x0[1]), int(q0), float(t_max), int(j_max), stop
    )
    run.go()
    return run.result(law, contact, dense, f_c_max)


@dataclass(frozen=True)
class Verdict:
    """The outcome of a run without its arc or metrics: what a frontier or a grid needs."""

    bounced: bool
    bounces: int
    jumps: int
    final_state: tuple[float, float]
    final_q: int
    termination: str


def verdict(
    params: LoopParams,
    x0: tuple[float, float],
    q0: int = 0,
    *,
    law: str = "hybrid",
    contact: str = "kelvin-voigt",
    t_max: float = 10.0,
    j_max: int = 1000,
    stop: StopInside | None = None,
) -> Verdict:
    """Run :func:`simulate` (exact) and keep only the verdict.

    The same event loop, without dense samples or metrics (which cost as much
    as the run itself), for analyses that simulate thousands of starts.
    """
    model = contact_model(contact, params.k_c, params.b_c)
    sw = switching_law(law, params)
    run = _Run(
        params,
        model,
        sw,
        sw.controllers(),
        float(x0[0]),
        float(x0[1]),
        int(q0),
        float(t_max),
        int(j_max),
        stop,
    )
    run.go()
    return Verdict(run.bounces > 0, run.bounces, run.j, (run.x1, run.x2), run.q, run.termination)


class _Run:
    """Mutable state of one exact run; :meth:`result` freezes it.

    :meth:`go` is the event loop (the hybrid semantics). :meth:`_locate`,
    :meth:`_extent`, :meth:`_settling` and :meth:`_dense_kw` are the
    closed-form numerics, which :mod:`hybridforce.reference` replaces.
    """

    method = "exact"

    def __init__(
        self, p, model: ContactModel, sw: SwitchingLaw, ctrl, x1, x2, q0, t_max, j_max, stop
    ):
        self.p, self.model, self.sw, self.ctrl = p, model, sw, ctrl
        self.x0 = (x1, x2)
        self.q0 = q0
        self.t_max, self.j_max, self.stop = t_max, j_max, stop
        self.t, self.j, self.x1, self.x2 = 0.0, 0, x1, x2
        self.events: list[Event] = []
        self.pieces: list[Piece] = []
        self.points: list[tuple[float, int, float, float, int]] = []
        self.bounces = 0
        self.touched = False
        self.impact: float | None = None
        self.termination = "t_max"
        self.on: Guard | None = None  # guard of the event just applied: x lies on its line

    def _jump(self, q: int) -> None:
        self.points.append((self.t, self.j, self.x1, self.x2, self.q))
        self.j += 1
        self.q = q
        self.events.append(Event(self.t, self.j, "jump", (self.x1, self.x2), q))
        self.points.append((self.t, self.j, self.x1, self.x2, self.q))

    def go(self) -> None:
        x1, x2, q = self.x1, self.x2, self.q0
        c = self.ctrl[q]
        acc = c(x1, x2, self.model.kv(x1, x2)) - self.model.kv(x1, x2)
        self.side, self.contact = self.model.classify(x1, x2, acc)
        self.touched = self.side and self.contact
        self.q = q
        self.points.append((0.0, 0, x1, x2, q))
        fc = self.model.force(x1, x2, self.contact)
        qn = self.sw.initial_q(q, x1, x2, fc, self.side)
        if qn != q:
            self._jump(qn)
        limit = 20 * self.j_max + 10_000
        for _ in range(limit):
            if self.j >= self.j_max:
                self.termination = "j_max"
                return
            if self.stop is not None and self.stop(self.x1, self.x2, self.q, self.contact):
                self.termination = "settled"
                return
            f = piece_flow(self.ctrl[self.q], self.model, self.contact)
            guards = self.model.guards(self.side, self.contact) + self.sw.guards(
                self.q, self.side, self.contact, self.model
            )
            hit = self._at_once(f, guards)
            if hit is not None:
                tau, x1n, x2n = 0.0, self.x1, self.x2
            else:
                tau, hit, x1n, x2n = self._locate(f, guards, self.t_max - self.t)
            self.on = hit
            self.pieces.append(
                Piece(
                    self.t,
                    self.t + tau,
                    self.j,
                    self.q,
                    self.contact,
                    self.side,
                    f,
                    (self.x1, self.x2),
                )
            )
            self.t += tau
            self.x1, self.x2 = x1n, x2n
            if not (math.isfinite(x1n) and math.isfinite(x2n)):
                self.termination = "non_finite"
                self.points.append((self.t, self.j, x1n, x2n, self.q))
                return
            if hit is None:
                self.termination = "t_max"
                self.points.append((self.t, self.j, x1n, x2n, self.q))
                return
            if hit.kind == "jump":
                self._jump(hit.q)
                continue
            was_side = self.side
            self.side, self.contact = bool(hit.side), bool(hit.contact)
            if was_side and not self.side and self.touched:
                self.bounces += 1
            if hit.kind in ("contact", "release"):
                self.points.append((self.t, self.j, x1n, x2n, self.q))
                self.events.append(Event(self.t, self.j, hit.kind, (x1n, x2n), self.q))
                if hit.kind == "contact":
                    if not was_side and self.impact is None:
                        self.impact = x2n
                    self.touched = True
            fc = self.model.force(x1n, x2n, self.contact)
            qn = self.sw.settle(self.q, x1n, x2n, fc, self.side)
            if qn != self.q:
                self._jump(qn)
        self.termination = "event_limit"

    def _at_once(self, f: Flow, guards: list[Guard]) -> Guard | None:
        """A guard that fires at t = 0: x is on its line and the flow enters it."""
        for gd in guards:
            if (gd.value(self.x1, self.x2) == 0.0 or _reverse(gd, self.on)) and enters_at_once(
                f, self.x1, self.x2, gd
            ):
                return gd
        return None

    def _locate(
        self, f: Flow, guards: list[Guard], T: float
    ) -> tuple[float, Guard | None, float, float]:
        """(tau, guard or None, x1, x2): the first guard to fire on the piece within T, in closed form."""
        tau, hit = T, None
        for gd in guards:
            r = first_up_root(f, self.x1, self.x2, gd, tau)
            if r is not None and (r < tau or hit is None):
                tau, hit = r, gd
        x1n, x2n = flow_state(f, self.x1, self.x2, tau)
        return tau, hit, x1n, x2n

    def _extent(self) -> tuple[float, float, float]:
        """(max x1 on the surface side, max f_c, min f_c in contact) over the pieces, exactly."""
        kc, bc = self.p.k_c, self.p.b_c
        pen, peak, low = 0.0, 0.0, math.inf
        for pc in self.pieces:
            T = pc.t1 - pc.t0
            if pc.side:
                pen = max(pen, extremes(pc.flow, *pc.x0, 1.0, 0.0, 0.0, T)[1])
            if pc.contact:
                mn, mx = extremes(pc.flow, *pc.x0, kc, bc, 0.0, T)
                peak, low = max(peak, mx), min(low, mn)
        return pen, peak, low

    def _settling(self, final_force: float) -> float | None:
        return settling_time(self.pieces, self.p.k_c, self.p.b_c, self.p.f_c_d, final_force)

    def _dense_kw(self) -> dict:
        return _dense(self.pieces, self.model)

    def result(
        self, law: str, contact: str, dense: bool, f_c_max: float | None
    ) -> SimulationResult:
        if not self.points or self.points[-1][0] != self.t or self.points[-1][1] != self.j:
            self.points.append((self.t, self.j, self.x1, self.x2, self.q))
        pts = np.array([(t, j, a, b, q) for t, j, a, b, q in self.points], dtype=float)
        arc_kw = dict(t=pts[:, 0], j=pts[:, 1].astype(int), x=pts[:, 2:4], q=pts[:, 4].astype(int))
        arc = HybridArc(**arc_kw, **(self._dense_kw() if dense else _empty_dense()))
        metrics = self._metrics(f_c_max)
        return SimulationResult(
            params=self.p, x0=self.x0, q0=self.q0, law=law, contact=contact, method=self.method, t_max=self.t_max,
            j_max=self.j_max, arc=arc, events=tuple(self.events), metrics=metrics,
            message=termination_message(metrics.termination, self.t, self.j), f_c_max=f_c_max, pieces=tuple(self.pieces),
        )  # fmt: skip

    def _metrics(self, f_c_max: float | None) -> Metrics:
        fd = self.p.f_c_d
        pen, peak, low = self._extent()
        final_force = self.model.force(self.x1, self.x2, self.contact)
        touched_any = any(pc.contact for pc in self.pieces) or self.contact
        return Metrics(
            bounced=self.bounces > 0,
            bounces=self.bounces,
            jumps=self.j,
            impact_velocity=self.impact,
            peak_penetration=pen,
            peak_force=peak,
            exceeds_f_c_max=None if f_c_max is None else bool(peak > f_c_max),
            force_overshoot=max(0.0, peak - fd) / fd if touched_any else None,
            settling_time=self._settling(final_force),
            final_state=(self.x1, self.x2),
            final_q=self.q,
            final_force=final_force,
            termination=self.termination,
            min_contact_force=low if math.isfinite(low) else None,
        )


def settling_time(
    pieces, k_c: float, b_c: float, f_c_d: float, final_force: float, band: float = 0.02
) -> float | None:
    """Time after which f_c stays within +-band*f_c_d of f_c_d to the end, or None."""
    lo, hi = (1.0 - band) * f_c_d, (1.0 + band) * f_c_d
    if not pieces or not (lo <= final_force <= hi):
        return None
    for pc in reversed(pieces):
        T = pc.t1 - pc.t0
        if not pc.contact:
            return pc.t1
        mn, mx = extremes(pc.flow, *pc.x0, k_c, b_c, 0.0, T)
        if lo <= mn and mx <= hi:
            continue
        roots = [last_root(pc.flow, *pc.x0, k_c, b_c, -edge, T) for edge in (hi, lo)]
        roots = [r for r in roots if r is not None]
        return pc.t0 + max(roots) if roots else pc.t1
    return pieces[0].t0


def termination_message(term: str, t: float, j: int) -> str:
    """A sentence for each way a run can end."""
    return {
        "t_max": f"reached t_max at t = {t:.6g} s after {j} jumps",
        "j_max": f"Zeno or chattering: hit the jump limit j_max = {j} at t = {t:.6g} s",
        "non_finite": f"state became non-finite at t = {t:.6g} s",
        "settled": f"stopped at t = {t:.6g} s inside the certified set (force control, V_F <= r)",
        "event_limit": f"too many contact events without jumps by t = {t:.6g} s (grazing contact)",
    }[term]


def _empty_dense() -> dict:
    e = np.empty(0)
    return dict(
        dense_t=e,
        dense_j=e.astype(int),
        dense_x=np.empty((0, 2)),
        dense_q=e.astype(int),
        dense_f_c=e,
    )


def _dense(
    pieces,
    model: ContactModel,
    per_period: int = 64,
    min_pts: int = 12,
    max_pts: int = 2000,
    states=None,
) -> dict:
    """Samples of every piece for plotting, resolving each piece's time scale.

    ``states(i, tt)`` gives the states (n, 2) of piece i at local times tt;
    the closed form by default.
    """
    ts, js, xs, qs, fs = [], [], [], [], []
    for i, pc in enumerate(pieces):
        T = pc.t1 - pc.t0
        f = pc.flow
        scale = 2.0 * math.pi / math.sqrt(f.k) if f.k > 0 else max(T, 1e-12)
        n = int(min(max_pts, max(min_pts, math.ceil(per_period * T / scale) + 1)))
        tt = np.linspace(0.0, T, n)
        xx = flow_states(f, *pc.x0, tt) if states is None else states(i, tt)
        ts.append(pc.t0 + tt)
        js.append(np.full(n, pc.j))
        qs.append(np.full(n, pc.q))
        xs.append(xx)
        fs.append(model.kv(xx[:, 0], xx[:, 1]) if pc.contact else np.zeros(n))
    if not ts:
        return _empty_dense()
    return dict(
        dense_t=np.concatenate(ts), dense_j=np.concatenate(js), dense_x=np.vstack(xs),
        dense_q=np.concatenate(qs), dense_f_c=np.concatenate(fs),
    )  # fmt: skip
