"""The exact method: each affine piece of H_cl integrated in closed form, events to machine precision.

The flow is piecewise affine (:mod:`hybridforce.model`), so each piece is
integrated in closed form and each event (the surface x1 = 0, a threshold
f_c = gamma) is the first upward root of ``g(t) = n . x(t) + o`` along the
closed-form solution. ``g`` is a constant plus a combination of
``e^{-dt/2} C(t)`` and ``e^{-dt/2} S(t)``; its derivative has the same form,
so its critical points are known in closed form. Between two critical points
``g`` is monotone, and a sign change there brackets exactly one root, which a
safeguarded Newton iteration on the closed-form slope locates to machine
precision. No event can be missed between samples, because there are no
samples: no step size appears anywhere. :class:`ExactLoop` plugs these
numerics into the event loop of :mod:`hybridforce.engine`.

Actuator saturation (a finite ``LoopParams.u_max``) keeps all of this: the
limits kappa = +-u_max are lines inside a piece and the saturated piece
m x2' = +-u_max - f_c is affine (:mod:`hybridforce.engine`), so a saturated
run is closed form too, its saturation events located like any other. A
contact model that is not affine (``hunt-crossley``) has no closed form and
is refused here with a message naming the ``ivp`` method.
"""

from __future__ import annotations

import math

import numpy as np

from .contact import ContactModel
from .engine import EventLoop, StopInside
from .model import Flow, Guard, LoopParams, cs
from .results import SimulationResult, empty_dense

__all__ = [
    "ExactLoop",
    "affine_states",
    "all_roots",
    "dense_samples",
    "extremes",
    "first_up_root",
    "flow_state",
    "flow_states",
    "last_root",
    "run_exact",
    "settling_time",
]

_EPS4 = 4.0 * np.finfo(float).eps

# ---------------------------------------------------------------------------
# Closed form along one piece


def flow_state(f: Flow, x1: float, x2: float, t: float) -> tuple[float, float]:
    """State after time t (s) on the piece ``f`` from (x1, x2).

    Parameters
    ----------
    f : Flow
        The affine piece.
    x1, x2 : float
        Initial position (mm) and velocity (mm/s) on the piece.
    t : float
        Time on the piece (s).

    Returns
    -------
    (float, float)
        x1(t), x2(t).
    """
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

    Parameters
    ----------
    k, d : float
        Stiffness and damping of the piece.
    u, x1, x2, t : float or ndarray
        Input, initial state and times, broadcast together.

    Returns
    -------
    (ndarray, ndarray)
        x1(t), x2(t).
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
    """Vectorised :func:`flow_state`: states at times ``t`` (shape (n,)) -> (n, 2).

    Parameters
    ----------
    f : Flow
        The affine piece.
    x1, x2 : float
        Initial position (mm) and velocity (mm/s) on the piece.
    t : ndarray, shape (n,)
        Times on the piece (s).

    Returns
    -------
    ndarray, shape (n, 2)
        The states.
    """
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
    from .roots import brentq  # scipy's, ported (hybridforce.roots)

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

    Parameters
    ----------
    f : Flow
        The affine piece.
    x1, x2 : float
        Initial position (mm) and velocity (mm/s) on the piece.
    guard : Guard
        The event n . x + o >= 0.
    T : float
        Horizon (s).

    Returns
    -------
    float or None
        The event time on the piece, or None.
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


def all_roots(
    f: Flow, x1: float, x2: float, n1: float, n2: float, o: float, T: float
) -> list[float]:
    """Every root of n . x(t) + o in (0, T], either direction.

    Parameters
    ----------
    f : Flow
        The affine piece.
    x1, x2 : float
        Initial position (mm) and velocity (mm/s) on the piece.
    n1, n2, o : float
        The linear function n1 x1 + n2 x2 + o.
    T : float
        Horizon (s).

    Returns
    -------
    list of float
        The roots in (0, T].
    """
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

    Parameters
    ----------
    f : Flow
        The affine piece.
    x1, x2 : float
        Initial position (mm) and velocity (mm/s) on the piece.
    n1, n2, o : float
        The linear function n1 x1 + n2 x2 + o.
    T : float
        Horizon (s).

    Returns
    -------
    (float, float)
        The minimum and maximum over [0, T].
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

    Parameters
    ----------
    f : Flow
        The affine piece.
    x1, x2 : float
        Initial position (mm) and velocity (mm/s) on the piece.
    n1, n2, o : float
        The linear function n1 x1 + n2 x2 + o.
    T : float
        Horizon (s).

    Returns
    -------
    float or None
        The last root in (0, T], or None.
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


def settling_time(
    pieces, k_c: float, b_c: float, f_c_d: float, final_force: float, band: float = 0.02
) -> float | None:
    """Time after which f_c stays within +-band*f_c_d of f_c_d to the end, or None.

    Parameters
    ----------
    pieces : sequence of Piece
        The flow pieces of a run.
    k_c, b_c : float
        Contact stiffness and damping.
    f_c_d : float
        Force set-point (N).
    final_force : float
        f_c at the end of the run (N).
    band : float
        Relative half-width of the band.

    Returns
    -------
    float or None
        The settling time (s), or None when the run ends outside the band.
    """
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


def dense_samples(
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

    Parameters
    ----------
    pieces : sequence of Piece
        The flow pieces of a run.
    model : ContactModel
        The contact model (for f_c).
    per_period, min_pts, max_pts : int
        Samples per oscillation period, and bounds per piece.
    states : callable, optional
        states(i, tt) -> (n, 2) states of piece i (the closed form by default).

    Returns
    -------
    dict
        The dense fields of a HybridArc.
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
        fs.append(model.active_force(xx[:, 0], xx[:, 1]) if pc.contact else np.zeros(n))
    if not ts:
        return empty_dense()
    return dict(
        dense_t=np.concatenate(ts), dense_j=np.concatenate(js), dense_x=np.vstack(xs),
        dense_q=np.concatenate(qs), dense_f_c=np.concatenate(fs),
    )  # fmt: skip


class ExactLoop(EventLoop):
    """The event loop with closed-form numerics (the ``exact`` method)."""

    method = "exact"
    needs_affine = True

    def locate(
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

    def extent(self) -> tuple[float, float, float]:
        """(max x1 on the surface side, max f_c, min f_c in contact) over the pieces, exactly."""
        kc, bc = self.model.k_c, self.model.b_c
        pen, peak, low = 0.0, 0.0, math.inf
        for pc in self.pieces:
            T = pc.t1 - pc.t0
            if pc.side:
                pen = max(pen, extremes(pc.flow, *pc.x0, 1.0, 0.0, 0.0, T)[1])
            if pc.contact:
                mn, mx = extremes(pc.flow, *pc.x0, kc, bc, 0.0, T)
                peak, low = max(peak, mx), min(low, mn)
        return pen, peak, low

    def settling(self, final_force: float) -> float | None:
        m = self.model
        return settling_time(self.pieces, m.k_c, m.b_c, self.p.f_c_d, final_force)

    def dense_output(self) -> dict:
        return dense_samples(self.pieces, self.model)


def run_exact(
    params: LoopParams,
    x0: tuple[float, float],
    q0: int = 0,
    *,
    law: str = "hybrid",
    contact: str | ContactModel = "kelvin-voigt",
    t_max: float = 10.0,
    j_max: int = 1000,
    dense: bool = True,
    f_c_max: float | None = None,
    stop: StopInside | None = None,
) -> SimulationResult:
    """The ``exact`` method of :func:`hybridforce.simulate.simulate` (same parameters).

    Parameters
    ----------
    params : LoopParams
        The loop.
    x0 : (float, float)
        Initial state (mm, mm/s).
    q0 : int
        Initial mode.
    law : str
        Registered law.
    contact : str or ContactModel
        Registered contact model, by name, or a model instance; it must be
        affine. The result's ``contact`` is its name.
    t_max : float
        Final flow time (s).
    j_max : int
        Jump limit.
    dense : bool
        Also return samples for plotting.
    f_c_max : float, optional
        Maximum allowed force.
    stop : StopInside, optional
        Early stop for verdict-only analyses.

    Returns
    -------
    SimulationResult
    """
    run = ExactLoop.start(params, x0, q0, law, contact, t_max, j_max, stop)
    return run.result(law, contact, dense, f_c_max)
