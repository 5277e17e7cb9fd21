"""The closed form of one affine piece for arrays of lanes: the batched engine's numerics.

:func:`hybridforce.core.closed_form.first_up_root`, written for arrays: on
each piece ``g(t) = n . x(t) + o`` is a constant plus
``e^{-dt/2} (P C(t) + Q S(t))`` (or a quadratic on the constant-acceleration
piece), its critical points are closed form (an arctan, an artanh, or a
ratio), the first bracket ``g < 0 <= g`` between them is found by the same
walk as the scalar code, and the root is located by the same safeguarded
Newton iteration (``rtsafe``), vectorised over the lanes, to a few ulps.
A lane whose search is unsure (a decision within :data:`TINY` of its scale,
or no convergence) is flagged, never guessed: its caller reruns it on the
scalar engine.
"""

from __future__ import annotations

import math

import numpy as np

from hybridforce.core.model import Flow

__all__ = [
    "CRIT",
    "OVER",
    "QUAD",
    "TINY",
    "UNDER",
    "LaneFlow",
    "first_up_roots",
    "lane_states",
    "regime",
]

_EPS4 = 4.0 * np.finfo(float).eps
#: A decision value within this fraction of its own scale is rounding noise: the lane goes scalar.
TINY = 1e-9
#: Critical points walked per root search before a lane goes scalar (the scalar walk needs at most 4).
_WALK = 6
#: Newton/bisection iterations per root before a lane goes scalar.
_NEWTON = 200


#: The closed form a piece takes: constant acceleration (k = 0), under-, over- or critically damped.
QUAD, UNDER, OVER, CRIT = range(4)


class LaneFlow:
    """The flows of a set of lanes, one per lane, of one regime: a :class:`Flow` whose k, d, u are arrays.

    A batch of several loops (``run_batch(..., which=...)``) gives each lane
    its own coefficients; the closed forms below take either, elementwise,
    with the same arithmetic.
    """

    __slots__ = ("k", "d", "u", "s", "regime")

    def __init__(self, k: np.ndarray, d: np.ndarray, u: np.ndarray, regime: int):
        self.k, self.d, self.u, self.regime = k, d, u, regime
        self.s = 0.25 * d * d - k

    def take(self, m: np.ndarray) -> LaneFlow:
        """The lanes ``m`` (an index or mask array) only."""
        return LaneFlow(self.k[m], self.d[m], self.u[m], self.regime)


def regime(f) -> int:
    """The closed form of a piece (:data:`QUAD` ... :data:`CRIT`).

    Parameters
    ----------
    f : Flow or LaneFlow
        The piece; a :class:`LaneFlow` carries its regime (all its lanes share it).

    Returns
    -------
    int
        :data:`QUAD` when k <= 0, else :data:`UNDER`, :data:`OVER` or
        :data:`CRIT` as s = d^2/4 - k is < 0, > 0 or 0.
    """
    if isinstance(f, LaneFlow):
        return f.regime
    if f.k <= 0.0:
        return QUAD
    s = f.s
    return UNDER if s < 0.0 else OVER if s > 0.0 else CRIT


def _cs(f: Flow | LaneFlow, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(e^{-dt/2} C(t), e^{-dt/2} S(t)) of :func:`hybridforce.core.model.cs`, for an array of t."""
    s = f.s
    h = 0.5 * f.d
    kind = regime(f)
    if kind == UNDER:
        w = np.sqrt(-s)
        e = np.exp(-h * t)
        return e * np.cos(w * t), e * np.sin(w * t) / w
    if kind == OVER:
        mu = np.sqrt(s)
        z = mu * t
        small = z < 1.0
        e = np.exp(-h * t)
        zs = np.where(small, z, 0.0)
        sh = np.where(z == 0.0, t, np.sinh(zs) / mu)
        e1 = np.exp((mu - h) * np.where(small, 0.0, t))
        e2 = np.exp((-mu - h) * np.where(small, 0.0, t))
        return (
            np.where(small, e * np.cosh(zs), 0.5 * (e1 + e2)),
            np.where(small, e * sh, 0.5 * (e1 - e2) / mu),
        )
    e = np.exp(-h * t)
    return e, e * t


def lane_states(f: Flow, x1, x2, t) -> tuple[np.ndarray, np.ndarray]:
    """State after time t on the piece ``f`` from (x1, x2), elementwise over arrays.

    The formula of :func:`hybridforce.core.closed_form.flow_state` (not of
    ``exact.affine_states``), so a lane equals the scalar run to rounding.

    Parameters
    ----------
    f : Flow
        The affine piece (k = 0 only with d = 0, as in H_cl).
    x1, x2, t : ndarray
        Initial states (mm, mm/s) and times (s), one shape.

    Returns
    -------
    (ndarray, ndarray)
        x1(t), x2(t).
    """
    x1, x2, t = (np.asarray(v, dtype=float) for v in (x1, x2, t))
    if regime(f) != QUAD:
        xe = f.u / f.k
        y0 = x1 - xe
        ec, es = _cs(f, t)
        h = 0.5 * f.d
        return xe + ec * y0 + es * (x2 + h * y0), ec * x2 - es * (h * x2 + f.k * y0)
    if np.any(f.d != 0.0):
        raise ValueError("a k = 0 piece with damping does not occur in H_cl")
    return x1 + x2 * t + 0.5 * f.u * t * t, x2 + f.u * t


class _G:
    """g(t) = n . x(t) + o along one piece for an array of lanes (the scalar ``exact._Scalar``)."""

    def __init__(self, f: Flow | LaneFlow, x1, x2, n1, n2, o):
        self.f = f
        kind = regime(f)
        self.quad = kind == QUAD
        if not self.quad:
            k, d = f.k, f.d
            h = 0.5 * d
            xe = f.u / k
            y0 = x1 - xe
            self.g_inf = n1 * xe + o
            P = n1 * y0 + n2 * x2
            Q = n1 * (x2 + h * y0) + n2 * (-h * x2 - k * y0)
            self.P, self.Q = P, Q
            s = f.s
            self.A1 = Q - h * P
            self.B1 = s * P - h * Q
            self.under = kind == UNDER
        else:
            u = f.u
            self.c0 = n1 * x1 + n2 * x2 + o
            self.c1 = n1 * x2 + n2 * u
            self.c2 = 0.5 * n1 * u
            self.under = False

    def take(self, m: np.ndarray) -> _G:
        """The lanes ``m`` (an index or mask array) only."""
        out = object.__new__(_G)
        out.f = self.f.take(m) if isinstance(self.f, LaneFlow) else self.f
        out.quad, out.under = self.quad, self.under
        names = ("c0", "c1", "c2") if self.quad else ("g_inf", "P", "Q", "A1", "B1")
        for name in names:
            setattr(out, name, getattr(self, name)[m])
        return out

    def value(self, t) -> tuple[np.ndarray, np.ndarray]:
        """(g(t), the magnitude of its terms) per lane."""
        if self.quad:
            a, b = self.c1 * t, self.c2 * t * t
            return self.c0 + t * (self.c1 + t * self.c2), np.abs(self.c0) + np.abs(a) + np.abs(b)
        ec, es = _cs(self.f, t)
        a, b = ec * self.P, es * self.Q
        return self.g_inf + a + b, np.abs(self.g_inf) + np.abs(a) + np.abs(b)

    def with_slope(self, t) -> tuple[np.ndarray, np.ndarray]:
        if self.quad:
            return self.c0 + t * (self.c1 + t * self.c2), self.c1 + 2.0 * t * self.c2
        ec, es = _cs(self.f, t)
        return self.g_inf + ec * self.P + es * self.Q, ec * self.A1 + es * self.B1

    def candidates(self, T: np.ndarray) -> np.ndarray:
        """Critical points (shape (K, n)), in order; NaN or <= 0 entries are skipped, >= T ends."""
        n = T.shape[0]
        f = self.f
        if self.quad:
            c1, c2 = self.c1, self.c2
            with np.errstate(divide="ignore", invalid="ignore"):
                c = -c1 / (2.0 * c2)
            c = np.where((c2 != 0.0) & (c > 0.0), c, np.nan)
            return np.vstack([c, np.full(n, np.inf)])
        a1, b1 = self.A1, self.B1
        s = f.s
        kind = regime(f)
        if kind == UNDER:
            w = np.sqrt(-s)
            phi = np.arctan2(b1 / w, a1)
            base = phi + 0.5 * math.pi
            m = np.floor(-base / math.pi) + 1
            self.amp = np.hypot(self.P, self.Q / w)
            return np.vstack([(base + (m + i) * math.pi) / w for i in range(_WALK)])
        with np.errstate(divide="ignore", invalid="ignore"):
            if kind == OVER:
                mu = np.sqrt(s)
                r = np.where(b1 != 0.0, -a1 * mu / b1, np.inf)
                ok = (0.0 < r) & (r < 1.0)
                c = np.where(ok, np.arctanh(np.where(ok, r, 0.0)) / mu, np.nan)
            else:
                c = np.where(b1 != 0.0, -a1 / b1, np.nan)
                c = np.where(c > 0.0, c, np.nan)
        return np.vstack([c, np.full(n, np.inf)])


def _quad_root(g: _G, a, b):
    """The cancellation-free root of the quadratic in [a, b] (``exact._quadratic_root_in``), NaN if none."""
    c0, c1, c2 = g.c0, g.c1, g.c2
    with np.errstate(divide="ignore", invalid="ignore"):
        disc = c1 * c1 - 4.0 * c2 * c0
        q = -0.5 * (c1 + np.copysign(np.sqrt(np.maximum(disc, 0.0)), c1))
        r1 = np.where(c2 == 0.0, np.where(c1 != 0.0, -c0 / c1, np.nan), q / c2)
        r2 = np.where((c2 != 0.0) & (q != 0.0), c0 / q, np.nan)
    r1 = np.where((c2 != 0.0) & (disc < 0.0), np.nan, r1)
    r2 = np.where((c2 != 0.0) & (disc < 0.0), np.nan, r2)
    in1 = (a <= r1) & (r1 <= b)
    in2 = (a <= r2) & (r2 <= b)
    return np.where(in1 & in2, np.minimum(r1, r2), np.where(in1, r1, np.where(in2, r2, np.nan)))


def _rtsafe(g: _G, a, b, ga=None, gb=None) -> tuple[np.ndarray, np.ndarray]:
    """The root of g in [a, b] per lane (g monotone, changing sign; ga = g(a), gb = g(b) if known): (root, unsure).

    It starts where :func:`hybridforce.core.closed_form.root_start` starts, elementwise.
    """
    n = a.shape[0]
    out = np.full(n, np.nan)
    unsure = np.zeros(n, dtype=bool)
    idx = np.arange(n)
    if g.quad:
        r = _quad_root(g, a, b)
        got = ~np.isnan(r)
        out[got] = r[got]
        idx = idx[~got]
        if idx.size == 0:
            return out, unsure
        g, a, b = g.take(idx), a[idx], b[idx]
        ga = None if ga is None else ga[idx]
        gb = None if gb is None else gb[idx]
    if ga is None:
        ga, _ = g.value(a)
    sign = np.where(ga < 0.0, 1.0, -1.0)
    lo, hi = a.copy(), b.copy()
    if gb is None:
        x = 0.5 * (lo + hi)
    else:
        with np.errstate(divide="ignore", invalid="ignore"):
            c = 1.0 - 2.0 * ga / (ga - gb)
            c = np.where(np.isnan(c), 0.0, np.clip(c, -1.0, 1.0))  # NaN: the midpoint
        x = a + (b - a) * np.arccos(c) / math.pi
    dx_old = dx = hi - lo
    f, df = g.with_slope(x)
    f, df = sign * f, sign * df
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for _ in range(_NEWTON):
            zero = f == 0.0
            out[idx[zero]] = x[zero]
            lo = np.where(f < 0.0, x, lo)
            hi = np.where(f < 0.0, hi, x)
            bis = (((x - hi) * df - f) * ((x - lo) * df - f) > 0.0) | (
                np.abs(2.0 * f) > np.abs(dx_old * df)
            )
            dx_old = dx
            dx = np.where(bis, 0.5 * (hi - lo), f / df)
            xn = np.where(bis, lo + dx, x - dx)
            done = ~zero & ((xn == x) | (np.abs(dx) <= _EPS4 * np.abs(xn)))
            out[idx[done]] = xn[done]
            keep = ~(zero | done)
            if not keep.any():
                return out, unsure
            if not keep.all():
                g = g.take(keep)
                idx, xn, lo, hi, dx, dx_old, sign = (
                    v[keep] for v in (idx, xn, lo, hi, dx, dx_old, sign)
                )
            x = xn
            f, df = g.with_slope(x)
            f, df = sign * f, sign * df
    unsure[idx] = True
    return out, unsure


def first_up_roots(
    f: Flow, x1, x2, n1, n2, o, T, exact_start=None
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`hybridforce.core.closed_form.first_up_root` for arrays of lanes on one piece.

    The first t in (0, T] where ``n . x(t) + o`` goes from < 0 to >= 0, by the
    scalar code's walk over the critical points and its safeguarded Newton
    iteration, elementwise.

    Parameters
    ----------
    f : Flow
        The affine piece (one for every lane).
    x1, x2 : ndarray
        Initial states (mm, mm/s).
    n1, n2, o : float or ndarray
        The guard n1 x1 + n2 x2 + o >= 0 (per lane, or one for all).
    T : ndarray
        Horizons (s).
    exact_start : ndarray of bool, optional
        Lanes whose state is exactly the scalar run's (an input, not the end
        of a flowed piece): their g(0) needs no rounding check.

    Returns
    -------
    (ndarray, ndarray)
        The event times (NaN: none within T) and ``unsure``, the lanes where a
        decision was within rounding of zero or the search did not converge
        (their result is not to be used: run them on the scalar engine).
    """
    x1, x2, T = (np.asarray(v, dtype=float) for v in (x1, x2, T))
    n = x1.shape[0]
    n1, n2, o = (np.broadcast_to(np.asarray(v, dtype=float), (n,)) for v in (n1, n2, o))
    if exact_start is None:
        exact_start = np.zeros(n, dtype=bool)
    g = _G(f, x1, x2, n1, n2, o)
    out = np.full(n, np.nan)
    unsure = np.zeros(n, dtype=bool)
    ta = np.zeros(n)
    ga, mag = g.value(ta)
    unsure |= ~exact_start & (ga != 0.0) & (np.abs(ga) <= TINY * mag)
    first = np.ones(n, dtype=bool)
    live = np.ones(n, dtype=bool)
    bra_a = np.zeros(n)
    bra_b = np.zeros(n)
    bra_ga = np.zeros(n)
    bra_gb = np.zeros(n)
    bracket = np.zeros(n, dtype=bool)
    cands = g.candidates(T)
    under = g.under
    rows = list(cands)
    with np.errstate(invalid="ignore", over="ignore"):
        for c in rows:
            if not live.any():
                break
            is_T = ~(c < T)  # inf and >= T end the walk; NaN: skip
            is_T &= ~np.isnan(c)
            step = live & (is_T | (c > 0.0))
            if not step.any():
                continue
            tb = np.where(is_T, T, c)
            gb, magb = g.value(np.where(step, tb, 0.0))
            unsure |= step & (np.abs(gb) <= TINY * magb)
            up = step & (ga < 0.0) & (0.0 <= gb)
            exact_hit = up & (gb == 0.0)
            out[exact_hit] = tb[exact_hit]
            br = up & ~exact_hit
            bra_a[br], bra_b[br], bracket[br] = ta[br], tb[br], True
            bra_ga[br], bra_gb[br] = ga[br], gb[br]
            live &= ~up
            step &= ~up
            stop = step & is_T
            if under:
                amp = g.amp
                stop |= step & ~is_T & (((ga < gb) & (gb < 0.0)) | ((ga > gb) & (gb > 0.0)))
                decayed = (g.g_inf < 0.0) & (amp * np.exp(-0.5 * f.d * tb) < -g.g_inf)
                stop |= step & ~first & decayed & (gb < 0.0)
            live &= ~stop
            step &= ~stop
            first = np.where(step, False, first)
            ta = np.where(step, tb, ta)
            ga = np.where(step, gb, ga)
    unsure |= live  # the walk did not end within _WALK critical points
    if bracket.any():
        ib = np.nonzero(bracket)[0]
        r, bad = _rtsafe(g.take(ib), bra_a[ib], bra_b[ib], bra_ga[ib], bra_gb[ib])
        out[ib] = r
        unsure[ib] |= bad
    return out, unsure
