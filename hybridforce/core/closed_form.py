"""The closed form of one affine piece of H_cl, and its events to machine precision (scalar).

Each piece of the closed loop is ``m x1'' = -k x1 - d x2 + u`` in normalised
form (:class:`hybridforce.core.model.Flow`): a 2x2 linear system with a
constant input, solved here explicitly (over-, critically and under-damped,
and the degenerate k = 0 pieces). A guard ``g(t) = n . x(t) + o`` (the surface
x1 = 0, a threshold f_c = gamma) is then a constant plus a combination of
``e^{-dt/2} C(t)`` and ``e^{-dt/2} S(t)``; its derivative has the same form,
so its critical points are known in closed form. Between two critical points
``g`` is monotone, and a sign change there brackets exactly one root, which a
safeguarded Newton iteration on the closed-form slope locates to machine
precision (:func:`first_up_root`). No event can be missed between samples,
because there are no samples.

The array counterpart, many lanes at once, is :mod:`hybridforce.core.closed_form_arrays`.
"""

from __future__ import annotations

import math

import numpy as np

from hybridforce.core.model import Flow, Guard, cs
from hybridforce.core.roots import brentq

__all__ = [
    "affine_states",
    "all_roots",
    "extremes",
    "first_up_root",
    "flow_state",
    "flow_states",
    "guard_critical",
    "last_root",
    "root_start",
    "settling_time",
]


_EPS4 = 4.0 * np.finfo(float).eps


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
        if f.s < 0.0:  # underdamped: cs(f, t) inline
            w = f.r
            e = math.exp(-f.h * t)
            ec, es = e * math.cos(w * t), e * math.sin(w * t) / w
        else:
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

    The :class:`~hybridforce.core.model.Flow` formula (cosh/cos/1 and sinh/sin/t,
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
    """g(t) = n . x(t) + o along one piece, with its critical points in closed form.

    The closed form is evaluated inline from the flow's constants
    (:class:`~hybridforce.core.model.Flow` ``h``, ``r``) on an underdamped piece,
    the common case: the same arithmetic as :func:`~hybridforce.core.model.cs`,
    without its call.
    """

    __slots__ = ("f", "g_inf", "P", "Q", "A1", "B1", "crit", "amp", "w", "phi", "quad", "h", "g0")

    def __init__(self, f: Flow, x1: float, x2: float, n1: float, n2: float, o: float):
        self.f = f
        self.w = 0.0
        self.amp = None
        if f.k > 0.0:
            k = f.k
            h = f.h
            self.h = h
            xe = f.u / k
            y0 = x1 - xe
            self.g_inf = n1 * xe + o
            P = n1 * y0 + n2 * x2
            Q = n1 * (x2 + h * y0) + n2 * (-h * x2 - k * y0)
            self.P, self.Q = P, Q
            # g(0): the closed form at t = 0, where e^0 C(0) = 1 and e^0 S(0) = 0 exactly
            self.g0 = self.g_inf + 1.0 * P + 0.0 * Q
            s = f.s
            a1 = Q - h * P  # g' = e^{-dt/2} (a1 C + b1 S)
            b1 = s * P - h * Q
            self.A1, self.B1 = a1, b1
            self.quad = None
            if s < 0.0:
                w = f.r
                self.w = w
                self.phi = math.atan2(b1 / w, a1)
                self.amp = math.hypot(P, Q / w)
                self.crit = None
            elif s > 0.0:
                mu = f.r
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
            self.g0 = c0 + 0.0 * (c1 + 0.0 * c2)
            self.g_inf = math.nan
            self.crit = [-c1 / (2.0 * c2)] if c2 != 0.0 and -c1 / (2.0 * c2) > 0.0 else []

    def __call__(self, t: float) -> float:
        if self.amp is not None:  # underdamped: cs(f, t) inline
            w = self.w
            e = math.exp(-self.h * t)
            return self.g_inf + e * math.cos(w * t) * self.P + e * math.sin(w * t) / w * self.Q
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
        if self.amp is not None:
            w = self.w
            e = math.exp(-self.h * t)
            ec, es = e * math.cos(w * t), e * math.sin(w * t) / w
        else:
            ec, es = cs(self.f, t)
        return self.g_inf + ec * self.P + es * self.Q, ec * self.A1 + es * self.B1

    def breakpoints(self, T: float) -> list[float]:
        """The critical points of g in (0, T), in order, then T."""
        if self.crit is not None:
            return [c for c in sorted(self.crit) if 0.0 < c < T] + [T]
        w = self.w
        base = self.phi + 0.5 * math.pi
        m = math.floor(-base / math.pi) + 1
        out = []
        while True:
            c = (base + m * math.pi) / w
            if c >= T:
                break
            if c > 0.0:
                out.append(c)
            m += 1
        out.append(T)
        return out

    def first_breakpoint(self, T: float) -> float:
        """The first critical point of g in (0, T), or T."""
        if self.crit is not None:
            return next((c for c in sorted(self.crit) if 0.0 < c < T), T)
        w = self.w
        base = self.phi + 0.5 * math.pi
        m = math.floor(-base / math.pi) + 1
        while True:
            c = (base + m * math.pi) / w
            if c >= T:
                return T
            if c > 0.0:
                return c
            m += 1

    def decayed_below(self, t: float) -> bool:
        """True when g can no longer reach 0 after t (decaying oscillation, g_inf < 0)."""
        if self.amp is None or self.g_inf >= 0.0:
            return False
        return self.amp * math.exp(-0.5 * self.f.d * t) < -self.g_inf


def guard_critical(
    f: Flow, x0: tuple[float, float], guard: Guard, before: float | None = None, n: int = 0
) -> int | float | None:
    """The critical points of ``g(t) = n . x(t) + o`` along a piece's closed form, t > 0.

    With ``before``: how many lie in (0, before). Otherwise: g at the
    critical point of index ``n`` (0 the first), or None when g has fewer
    (it is monotone from there on). The closed form is followed past the
    end of the piece, so this measures how near a run came to an event it
    did not fire, or how far past the event it fired the piece would have
    gone (:func:`hybridforce.studies.frontier.parting_margins`).

    Parameters
    ----------
    f : Flow
        The affine piece.
    x0 : (float, float)
        The state at the start of the piece (mm, mm/s).
    guard : Guard
        A linear guard.
    before : float, optional
        A time (s) on the piece.
    n : int
        Index of the critical point, without ``before``.

    Returns
    -------
    int, float or None
        The count (with ``before``), else g there or None.
    """
    g = _Scalar(f, float(x0[0]), float(x0[1]), guard.n1, guard.n2, guard.o)
    if g.crit is not None:
        crit = sorted(c for c in g.crit if c > 0.0)
        if before is not None:
            return sum(1 for c in crit if c < before)
        return g(crit[n]) if n < len(crit) else None
    # underdamped: (base + m pi) / w, m = m0, m0 + 1, ... (all positive)
    base = g.phi + 0.5 * math.pi
    m0 = math.floor(-base / math.pi) + 1
    if (base + m0 * math.pi) / g.w <= 0.0:
        m0 += 1
    if before is not None:
        return max(0, math.ceil((before * g.w - base) / math.pi) - m0)
    return g((base + (m0 + n) * math.pi) / g.w)


def root_start(a: float, b: float, ga: float, gb: float | None) -> float:
    """Where a root search on [a, b] begins: the midpoint, or (given gb = g(b)) the root of a half cosine.

    The half cosine runs from ga at a to gb at b, flat at both ends. A
    bracket of :func:`first_up_root` lies between critical points of g (or
    0, or T), where g is close to such a half wave; Newton from there takes
    about half the steps it takes from the midpoint (and the same root, to
    its convergence test).

    Parameters
    ----------
    a, b : float
        The bracket (s), a < b.
    ga : float
        g(a).
    gb : float or None
        g(b), or None when it is not known (then the midpoint).

    Returns
    -------
    float
        The starting point (s), in [a, b].
    """
    if gb is None:
        return 0.5 * (a + b)
    c = 1.0 - 2.0 * ga / (ga - gb)
    if c != c:  # NaN: both ends overflowed; the midpoint
        c = 0.0
    return a + (b - a) * math.acos(min(1.0, max(-1.0, c))) / math.pi


def _root(g: _Scalar, a: float, b: float, ga: float, gb: float | None = None) -> float:
    """The root of g in [a, b] (g monotone there, changing sign; ga = g(a), gb = g(b) if known): :func:`_brent`.

    On an underdamped piece the same iteration as :func:`_brent`, step for
    step, with the closed form and the absolute values inline (no call per
    step but the exponential, cosine and sine); otherwise, and should it not
    converge, :func:`_brent` itself. It starts at :func:`root_start`.
    """
    if g.amp is None:
        return _brent(g, a, b, root_start(a, b, ga, gb))
    w, h, gi, P, Q, A1, B1 = g.w, g.h, g.g_inf, g.P, g.Q, g.A1, g.B1
    exp, cos, sin = math.exp, math.cos, math.sin
    sign = 1.0 if ga < 0.0 else -1.0
    lo, hi = a, b
    x = root_start(a, b, ga, gb)
    dx_old = dx = hi - lo
    e = exp(-h * x)
    ec, es = e * cos(w * x), e * sin(w * x) / w
    f, df = sign * (gi + ec * P + es * Q), sign * (ec * A1 + es * B1)
    for _ in range(2000):
        if f == 0.0:
            return x
        if f < 0.0:
            lo = x
        else:
            hi = x
        two_f, lim = 2.0 * f, dx_old * df
        two_f, lim = (two_f if two_f >= 0.0 else -two_f), (lim if lim >= 0.0 else -lim)
        if ((x - hi) * df - f) * ((x - lo) * df - f) > 0.0 or two_f > lim:
            dx_old, dx = dx, 0.5 * (hi - lo)
            xn = lo + dx
        else:
            dx_old, dx = dx, f / df
            xn = x - dx
        if xn == x or (dx if dx >= 0.0 else -dx) <= _EPS4 * (xn if xn >= 0.0 else -xn):
            return xn
        x = xn
        e = exp(-h * x)
        ec, es = e * cos(w * x), e * sin(w * x) / w
        f, df = sign * (gi + ec * P + es * Q), sign * (ec * A1 + es * B1)
    return _brent(g, a, b)


def _brent(g: _Scalar, a: float, b: float, x: float | None = None) -> float:
    """The root of g in [a, b], where g is monotone and changes sign; the search starts at x (the midpoint).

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
    if x is None:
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
    ta, ga = 0.0, g.g0
    if g.amp is None:  # at most one critical point: no oscillation to cut short
        for tb in g.breakpoints(T):
            gb = g(tb)
            if ga < 0.0 <= gb:
                return _root(g, ta, tb, ga, gb) if gb != 0.0 else tb
            ta, ga = tb, gb
        return None
    # underdamped: the critical points (base + m pi) / w in (0, T), then T, one at a time
    w, pi, amp, g_inf = g.w, math.pi, g.amp, g.g_inf
    base = g.phi + 0.5 * pi
    m = math.floor(-base / pi) + 1
    first = True
    while True:
        tb = (base + m * pi) / w
        m += 1
        last = tb >= T
        if last:
            tb = T
        elif not tb > 0.0:
            continue
        gb = g(tb)
        if ga < 0.0 <= gb:
            return _root(g, ta, tb, ga, gb) if gb != 0.0 else tb
        if not last and (ga < gb < 0.0 or ga > gb > 0.0):
            return None  # a maximum below 0 (or a minimum above it): every later one is too
        if (
            not first
            and gb < 0.0
            and g_inf < 0.0
            and amp * math.exp(-0.5 * f.d * tb) < -g_inf  # g.decayed_below(tb)
        ):
            return None
        if last:
            return None
        first = False
        ta, ga = tb, gb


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
    ta, ga = 0.0, g.g0
    for tb in g.breakpoints(T):
        gb = g(tb)
        if ga * gb < 0.0:
            out.append(_root(g, ta, tb, ga, gb))
        elif gb == 0.0:
            out.append(tb)
        ta, ga = tb, gb
        if g.amp is not None and g.amp * math.exp(-0.5 * f.d * tb) < abs(g.g_inf):
            break
    return out


def _last_bracket_from(
    f: Flow, x1: float, x2: float, n1: float, n2: float, o: float, T: float
) -> tuple | None:
    """Where ``max(all_roots(...))`` lies: (a, b, g, g(a), g(b)), (t, t, g, 0.0, 0.0) at an exact zero, or None.

    The same scan as :func:`all_roots`. Its brackets are consecutive, so its
    roots increase and the last one is the largest: only the last bracket
    with a sign change needs a root search (:func:`_bracket_root`).
    """
    g = _Scalar(f, x1, x2, n1, n2, o)
    ta, ga = 0.0, g.g0
    best = None
    if g.amp is None:
        for tb in g.breakpoints(T):
            gb = g(tb)
            if ga * gb < 0.0:
                best = (ta, tb, g, ga, gb)
            elif gb == 0.0:
                best = (tb, tb, g, 0.0, 0.0)
            ta, ga = tb, gb
        return best
    w, pi, amp, d = g.w, math.pi, g.amp, f.d
    lim = g.g_inf if g.g_inf >= 0.0 else -g.g_inf
    base = g.phi + 0.5 * pi
    m = math.floor(-base / pi) + 1
    while True:
        tb = (base + m * pi) / w
        m += 1
        last = tb >= T
        if last:
            tb = T
        elif not tb > 0.0:
            continue
        gb = g(tb)
        if ga * gb < 0.0:
            best = (ta, tb, g, ga, gb)
        elif gb == 0.0:
            best = (tb, tb, g, 0.0, 0.0)
        ta, ga = tb, gb
        if last or amp * math.exp(-0.5 * d * tb) < lim:
            return best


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
    lo = hi = g.g0
    if g.amp is None:
        for tb in g.breakpoints(T):
            v = g(tb)
            if v < lo:
                lo = v
            if v > hi:
                hi = v
        return lo, hi
    # underdamped: the first two critical points in (0, T), or T before them
    w, pi = g.w, math.pi
    base = g.phi + 0.5 * pi
    m = math.floor(-base / pi) + 1
    interior = 0
    while interior < 2:
        tb = (base + m * pi) / w
        m += 1
        last = tb >= T
        if last:
            tb = T
        elif not tb > 0.0:
            continue
        v = g(tb)
        if v < lo:
            lo = v
        if v > hi:
            hi = v
        if last:
            break
        interior += 1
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
    br = _last_bracket(f, x1, x2, n1, n2, o, T)
    return None if br is None else _bracket_root(br)


def _last_bracket(
    f: Flow, x1: float, x2: float, n1: float, n2: float, o: float, T: float
) -> tuple | None:
    """The bracket of :func:`last_root`'s root: (start, a, b, g, g(a), g(b), (x1, x2, n1, n2, o, T)) or None.

    ``start`` is where the search begins (see :func:`last_root`); a, b, g
    are on the piece restarted there, and the last element is that search's
    arguments (for :func:`_bracket_root`'s fallback). a == b is an exact zero.
    """
    g = _Scalar(f, x1, x2, n1, n2, o)
    start = 0.0
    if g.amp is not None and g.w > 0.0:
        crit = g.first_breakpoint(T)
        if crit < T:
            h = 0.5 * f.d
            y = abs(g(crit) - g.g_inf) * math.exp(h * crit) if h > 0.0 else abs(g(crit) - g.g_inf)
            t_end = T
            if h > 0.0 and g.g_inf != 0.0 and y > 0.0:
                t_end = min(T, max(0.0, math.log(y / abs(g.g_inf)) / h))
            start = max(0.0, t_end - 4.0 * math.pi / g.w)
    if start > 0.0:
        y1, y2 = flow_state(f, x1, x2, start)
        args = (y1, y2, n1, n2, o, T - start)
        br = _last_bracket_from(f, *args)
        if br is None and g(start) == 0.0:
            br = (0.0, 0.0, g, 0.0, 0.0)
    else:
        args = (x1, x2, n1, n2, o, T)
        br = _last_bracket_from(f, *args)
    return None if br is None else (start, *br, args)


def _bracket_root(br: tuple) -> float:
    """start + the root in a bracket of :func:`_last_bracket` (start + max(all_roots) after start)."""
    start, a, b, g, ga, gb, args = br
    if a == b:
        return start + b
    r = _root(g, a, b, ga, gb)
    if not a <= r <= b:  # never returned by a search: all_roots' own maximum, to be sure
        r = max(all_roots(g.f, *args))
    return start + r


def settling_time(
    pieces,
    k_c: float,
    b_c: float,
    f_c_d: float,
    final_force: float,
    band: float = 0.02,
    force_extremes=None,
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
    force_extremes : sequence, optional
        Per piece, (min, max) of f_c over it (as :func:`extremes` gives) or
        None: extremes already computed (by ``ExactLoop.extent``) are not
        computed again.

    Returns
    -------
    float or None
        The settling time (s), or None when the run ends outside the band.
    """
    lo, hi = (1.0 - band) * f_c_d, (1.0 + band) * f_c_d
    if not pieces or not (lo <= final_force <= hi):
        return None
    for i in range(len(pieces) - 1, -1, -1):
        pc = pieces[i]
        T = pc.t1 - pc.t0
        if not pc.contact:
            return pc.t1
        ext = force_extremes[i] if force_extremes is not None else None
        mn, mx = ext if ext is not None else extremes(pc.flow, *pc.x0, k_c, b_c, 0.0, T)
        if lo <= mn and mx <= hi:
            continue
        # the later of the last roots of f_c - hi and f_c - lo; a bracket that ends before
        # the other begins holds the earlier root, and is not searched
        bh = _last_bracket(pc.flow, *pc.x0, k_c, b_c, -hi, T)
        bl = _last_bracket(pc.flow, *pc.x0, k_c, b_c, -lo, T)
        if bh is not None and bl is not None:
            if bh[0] + bh[2] <= bl[0] + bl[1]:
                bh = None
            elif bl[0] + bl[2] <= bh[0] + bh[1]:
                bl = None
        if bh is None and bl is None:
            return pc.t1
        if bl is None:
            return pc.t0 + _bracket_root(bh)
        if bh is None:
            return pc.t0 + _bracket_root(bl)
        return pc.t0 + max(_bracket_root(bh), _bracket_root(bl))
    return pieces[0].t0
