"""A single run of ``simulate``: metrics on first access, and the fast paths equal the plain ones.

Issue 14 cut the Python calls of one run (benchmarks/run.py, ``calls``):
metrics are built when first read; the closed form is evaluated inline on
underdamped pieces; the last root of a settling search is searched in its
last bracket only; dense samples are computed for all pieces at once. Each
of these must change nothing: here every fast path is compared, bit for
bit, with the plain computation it replaces (written out below as it was,
a generator of critical points, ``cs`` per evaluation, a root search in
every bracket, ``np.linspace`` per piece).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import pickle

import numpy as np
import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

from hybridforce.config.model import Config, ControllerSpec, Environment, Setpoint
from hybridforce.core.closed_form import (
    _brent,
    _Scalar,
    extremes,
    first_up_root,
    flow_states,
    last_root,
    root_start,
    settling_time,
)
from hybridforce.core.contact import contact_model
from hybridforce.core.model import Flow, Guard
from hybridforce.simulation.driver import simulate, verdict
from hybridforce.simulation.engine import build_metrics
from hybridforce.simulation.exact import ExactLoop, dense_samples
from hybridforce.simulation.results import Metrics, PendingMetrics
from hybridforce.synthesis.design import design

# ---------------------------------------------------------------------------
# The plain computations, as they were before the fast paths


def _cs(f: Flow, t: float) -> tuple[float, float]:
    """e^{-dt/2} C(t), e^{-dt/2} S(t) from k and d alone (nothing cached)."""
    s = 0.25 * f.d * f.d - f.k
    h = 0.5 * f.d
    if s < 0.0:
        w = math.sqrt(-s)
        e = math.exp(-h * t)
        return e * math.cos(w * t), e * math.sin(w * t) / w
    if s > 0.0:
        mu = math.sqrt(s)
        z = mu * t
        if z < 1.0:
            e = math.exp(-h * t)
            sh = t if z == 0.0 else math.sinh(z) / mu
            return e * math.cosh(z), e * sh
        e1, e2 = math.exp((mu - h) * t), math.exp((-mu - h) * t)
        return 0.5 * (e1 + e2), 0.5 * (e1 - e2) / mu
    e = math.exp(-h * t)
    return e, e * t


class _Plain:
    """g(t) = n . x(t) + o: one ``_cs`` per evaluation, critical points from a generator."""

    def __init__(self, f, x1, x2, n1, n2, o):
        self.f, self.amp, self.w = f, None, 0.0
        if f.k > 0.0:
            k, d = f.k, f.d
            h = 0.5 * d
            xe = f.u / k
            y0 = x1 - xe
            self.g_inf = n1 * xe + o
            P = n1 * y0 + n2 * x2
            Q = n1 * (x2 + h * y0) + n2 * (-h * x2 - k * y0)
            self.P, self.Q = P, Q
            s = 0.25 * d * d - k
            a1, b1 = Q - h * P, s * P - h * Q
            self.A1, self.B1, self.quad = a1, b1, None
            if s < 0.0:
                w = math.sqrt(-s)
                self.w, self.phi = w, math.atan2(b1 / w, a1)
                self.amp, self.crit = math.hypot(P, Q / w), None
            elif s > 0.0:
                mu = math.sqrt(s)
                r = -a1 * mu / b1 if b1 != 0.0 else math.inf
                self.crit = [math.atanh(r) / mu] if 0.0 < r < 1.0 else []
            else:
                self.crit = [-a1 / b1] if b1 != 0.0 and -a1 / b1 > 0.0 else []
        else:
            c0, c1, c2 = n1 * x1 + n2 * x2 + o, n1 * x2 + n2 * f.u, 0.5 * n1 * f.u
            self.quad, self.g_inf = (c0, c1, c2), math.nan
            self.crit = [-c1 / (2.0 * c2)] if c2 != 0.0 and -c1 / (2.0 * c2) > 0.0 else []

    def __call__(self, t):
        if self.quad is not None:
            c0, c1, c2 = self.quad
            return c0 + t * (c1 + t * c2)
        ec, es = _cs(self.f, t)
        return self.g_inf + ec * self.P + es * self.Q

    def with_slope(self, t):
        if self.quad is not None:
            c0, c1, c2 = self.quad
            return c0 + t * (c1 + t * c2), c1 + 2.0 * t * c2
        ec, es = _cs(self.f, t)
        return self.g_inf + ec * self.P + es * self.Q, ec * self.A1 + es * self.B1

    def breakpoints(self, T):
        if self.crit is not None:
            for c in sorted(self.crit):
                if 0.0 < c < T:
                    yield c
            yield T
            return
        base = self.phi + 0.5 * math.pi
        m = math.floor(-base / math.pi) + 1
        while True:
            c = (base + m * math.pi) / self.w
            if c >= T:
                break
            if c > 0.0:
                yield c
            m += 1
        yield T

    def decayed_below(self, t):
        if self.amp is None or self.g_inf >= 0.0:
            return False
        return self.amp * math.exp(-0.5 * self.f.d * t) < -self.g_inf


def plain_first_up_root(f, x1, x2, guard, T, half_cosine=True):
    g = _Plain(f, x1, x2, guard.n1, guard.n2, guard.o)
    ta, ga = 0.0, g(0.0)
    first = True
    for tb in g.breakpoints(T):
        gb = g(tb)
        if ga < 0.0 <= gb:
            if gb == 0.0:
                return tb
            return _brent(g, ta, tb, root_start(ta, tb, ga, gb) if half_cosine else None)
        if g.amp is not None and tb < T and (ga < gb < 0.0 or ga > gb > 0.0):
            return None
        if not first and g.decayed_below(tb) and gb < 0.0:
            return None
        first = False
        ta, ga = tb, gb
    return None


def plain_all_roots(f, x1, x2, n1, n2, o, T):
    g = _Plain(f, x1, x2, n1, n2, o)
    out = []
    ta, ga = 0.0, g(0.0)
    for tb in g.breakpoints(T):
        gb = g(tb)
        if ga * gb < 0.0:
            out.append(_brent(g, ta, tb, root_start(ta, tb, ga, gb)))
        elif gb == 0.0:
            out.append(tb)
        ta, ga = tb, gb
        if g.amp is not None and g.amp * math.exp(-0.5 * f.d * tb) < abs(g.g_inf):
            break
    return out


def plain_extremes(f, x1, x2, n1, n2, o, T):
    g = _Plain(f, x1, x2, n1, n2, o)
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


def plain_flow_state(f, x1, x2, t):
    if f.k > 0.0:
        xe = f.u / f.k
        y0 = x1 - xe
        ec, es = _cs(f, t)
        h = 0.5 * f.d
        return (xe + ec * y0 + es * (x2 + h * y0), ec * x2 - es * (h * x2 + f.k * y0))
    if f.d == 0.0:
        return (x1 + x2 * t + 0.5 * f.u * t * t, x2 + f.u * t)
    e = math.exp(-f.d * t)
    ve = f.u / f.d
    return (x1 + ve * t + (x2 - ve) * (1.0 - e) / f.d, ve + (x2 - ve) * e)


def plain_last_root(f, x1, x2, n1, n2, o, T):
    g = _Plain(f, x1, x2, n1, n2, o)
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
        plain_all_roots(f, *plain_flow_state(f, x1, x2, start), n1, n2, o, T - start)
        if start > 0.0
        else plain_all_roots(f, x1, x2, n1, n2, o, T)
    )
    if start > 0.0 and g(start) == 0.0:
        roots.append(0.0)
    return start + max(roots) if roots else None


def plain_settling_time(pieces, k_c, b_c, f_c_d, final_force, band=0.02):
    lo, hi = (1.0 - band) * f_c_d, (1.0 + band) * f_c_d
    if not pieces or not (lo <= final_force <= hi):
        return None
    for pc in reversed(pieces):
        T = pc.t1 - pc.t0
        if not pc.contact:
            return pc.t1
        mn, mx = plain_extremes(pc.flow, *pc.x0, k_c, b_c, 0.0, T)
        if lo <= mn and mx <= hi:
            continue
        roots = [plain_last_root(pc.flow, *pc.x0, k_c, b_c, -edge, T) for edge in (hi, lo)]
        roots = [r for r in roots if r is not None]
        return pc.t0 + max(roots) if roots else pc.t1
    return pieces[0].t0


def plain_dense(pieces, model, per_period=64, min_pts=12, max_pts=2000):
    ts, js, xs, qs, fs = [], [], [], [], []
    for pc in pieces:
        T = pc.t1 - pc.t0
        f = pc.flow
        scale = 2.0 * math.pi / math.sqrt(f.k) if f.k > 0 else max(T, 1e-12)
        n = int(min(max_pts, max(min_pts, math.ceil(per_period * T / scale) + 1)))
        tt = np.linspace(0.0, T, n)
        xx = flow_states(f, *pc.x0, tt)
        ts.append(pc.t0 + tt)
        js.append(np.full(n, pc.j))
        qs.append(np.full(n, pc.q))
        xs.append(xx)
        fs.append(model.active_force(xx[:, 0], xx[:, 1]) if pc.contact else np.zeros(n))
    return dict(
        dense_t=np.concatenate(ts), dense_j=np.concatenate(js), dense_x=np.vstack(xs),
        dense_q=np.concatenate(qs), dense_f_c=np.concatenate(fs),
    )  # fmt: skip


def same(a, b) -> bool:
    """Bit for bit: equal floats with equal signs (NaN equal to NaN), or both None."""
    if a is None or b is None:
        return a is b
    if isinstance(a, tuple):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    return (a == b and math.copysign(1.0, a) == math.copysign(1.0, b)) or (
        math.isnan(a) and math.isnan(b)
    )


# ---------------------------------------------------------------------------
# Pieces and guards

# under-, over- and critically damped pieces, and constant acceleration (k = d = 0)
flows = st.one_of(
    st.builds(
        Flow,
        st.floats(0.01, 2000.0),
        st.floats(0.0, 60.0),
        st.floats(-500.0, 500.0),
    ),
    st.builds(
        lambda k, u: Flow(k, 2.0 * math.sqrt(k), u),
        st.sampled_from([1.0, 4.0, 0.25]),
        st.floats(-50.0, 50.0),
    ),  # fmt: skip
    st.builds(lambda u: Flow(0.0, 0.0, u), st.floats(-100.0, 100.0)),
)
coords = st.floats(-10.0, 10.0)
horizons = st.floats(1e-3, 20.0)


@settings(max_examples=400)
@given(flows, coords, st.floats(-50.0, 50.0), coords, coords, coords, horizons)
@example(
    Flow(400.0, 12.0, 200.0), 0.0, 2.5, 10.0, 0.3, -5.1, 9.27
)  # the worked example's force loop
def test_first_up_root_and_extremes_match_the_plain_search(f, x1, x2, n1, n2, o, T):
    guard = Guard(n1, n2, o, "jump")
    assert same(first_up_root(f, x1, x2, guard, T), plain_first_up_root(f, x1, x2, guard, T))
    assert same(extremes(f, x1, x2, n1, n2, o, T), plain_extremes(f, x1, x2, n1, n2, o, T))
    g = _Scalar(f, x1, x2, n1, n2, o)
    assert same(g.g0, _Plain(f, x1, x2, n1, n2, o)(0.0))
    assert same(g(0.5 * T), _Plain(f, x1, x2, n1, n2, o)(0.5 * T))


@given(st.floats(-5.0, 5.0), st.floats(0.1, 10.0), st.floats(0.1, 50.0), st.floats(0.0, 10.0))
def test_root_start_is_the_root_of_an_undamped_half_wave(c, A, w, a):
    """g = c - A cos(w (t - a)) rises from its minimum at a to its maximum at a + pi/w: the start is its root."""
    assume(abs(c) < 0.99 * A)
    b = a + math.pi / w
    t0 = root_start(a, b, c - A, c + A)
    assert a <= t0 <= b
    assert c - A * math.cos(w * (t0 - a)) == pytest.approx(0.0, abs=1e-9 * A)
    assert root_start(a, b, c - A, None) == 0.5 * (a + b)
    assert root_start(a, b, -math.inf, math.inf) == pytest.approx(0.5 * (a + b))  # overflowed ends
    assert a <= root_start(a, b, -1.0, math.inf) <= b


@settings(max_examples=400)
@given(flows, coords, st.floats(-50.0, 50.0), coords, coords, coords, horizons)
def test_where_the_root_search_starts_changes_its_steps_not_its_root(f, x1, x2, n1, n2, o, T):
    """From the half cosine or from the midpoint: the same event, to rounding."""
    guard = Guard(n1, n2, o, "jump")
    r = first_up_root(f, x1, x2, guard, T)
    m = plain_first_up_root(f, x1, x2, guard, T, half_cosine=False)
    assert (r is None) == (m is None)
    if r is not None:
        assert r == pytest.approx(m, rel=1e-9, abs=1e-12)


@settings(max_examples=400)
@given(flows, coords, st.floats(-50.0, 50.0), coords, coords, coords, horizons)
@example(Flow(400.0, 12.0, 200.0), 0.68, 2.5, 10.0, 0.3, -5.1, 9.27)
@example(Flow(400.0, 12.0, 200.0), 0.68, 2.5, 10.0, 0.3, -4.9, 9.27)
def test_last_root_is_the_largest_of_all_roots(f, x1, x2, n1, n2, o, T):
    assert same(last_root(f, x1, x2, n1, n2, o, T), plain_last_root(f, x1, x2, n1, n2, o, T))


def test_flow_constants_are_computed_once_and_are_not_fields():
    f = Flow(400.0, 12.0, 200.0)
    assert (f.s, f.h, f.r) == (0.25 * 12.0 * 12.0 - 400.0, 6.0, math.sqrt(364.0))
    assert f == Flow(400.0, 12.0, 200.0) and hash(f) == hash(Flow(400.0, 12.0, 200.0))
    assert repr(f) == "Flow(k=400.0, d=12.0, u=200.0)"
    g = dataclasses.replace(f, d=40.0)  # recomputed, not copied
    assert (g.s, g.h, g.r) == (0.0, 20.0, 0.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        f.s = 1.0  # type: ignore[misc]


# ---------------------------------------------------------------------------
# Whole runs


@functools.cache
def _params(k_c: float, u_max: float, mass: float):
    k_f = {10.0: 40.0, 100.0: 4.0, 500.0: 0.8}[k_c]
    cfg = Config(Environment(k_c, 0.3), Setpoint(5.0), ControllerSpec(k_p=2.0, k_d=0.5, k_f=k_f))
    return dataclasses.replace(design(cfg).loop_params(), u_max=u_max, mass=mass)


runs = st.fixed_dictionaries(
    {
        "p": st.builds(
            _params,
            st.sampled_from([10.0, 100.0, 500.0]),
            st.sampled_from([math.inf, math.inf, 8.0]),
            st.sampled_from([1.0, 1.0, 0.5]),
        ),
        "x0": st.tuples(st.floats(-5.0, 1.0), st.floats(-10.0, 10.0)),
        "q0": st.sampled_from([0, 0, 1]),
        "law": st.sampled_from(["hybrid", "disc", "threshold", "position-hysteresis"]),
        "contact": st.sampled_from(["kelvin-voigt", "unilateral"]),
        "t_max": st.sampled_from([10.0, 3.0]),
    }
)


def _loop(r):
    return ExactLoop.start(r["p"], r["x0"], r["q0"], r["law"], r["contact"], r["t_max"], 1000, None)


def _simulate(r, **kw):
    return simulate(
        r["p"], r["x0"], r["q0"], law=r["law"], contact=r["contact"], t_max=r["t_max"], **kw
    )


@settings(max_examples=60)
@given(runs, st.sampled_from([None, 6.0]))
def test_lazy_metrics_equal_eager_ones(r, f_c_max):
    eager = build_metrics(_loop(r), f_c_max)
    res = _simulate(r, dense=False, f_c_max=f_c_max)
    assert res.termination == eager.termination  # known before the metrics are built
    lazy = res.metrics
    assert isinstance(lazy, Metrics) and res.metrics is lazy  # built once, then kept
    assert all(
        same(a, b) if isinstance(a, float | tuple) else a == b
        for a, b in zip(dataclasses.astuple(lazy), dataclasses.astuple(eager), strict=True)
    )


@settings(max_examples=60)
@given(runs)
def test_settling_and_dense_match_the_plain_computation(r):
    loop = _loop(r)
    m = loop.model
    final = m.force(loop.x1, loop.x2, loop.contact)
    loop.extent()  # the force extremes settling reuses
    fd = loop.p.f_c_d
    assert same(loop.settling(final), plain_settling_time(loop.pieces, m.k_c, m.b_c, fd, final))
    assert same(
        settling_time(loop.pieces, m.k_c, m.b_c, fd, final),
        plain_settling_time(loop.pieces, m.k_c, m.b_c, fd, final),
    )
    got, want = dense_samples(loop.pieces, m), plain_dense(loop.pieces, m)
    for key, arr in want.items():
        assert got[key].dtype == arr.dtype and got[key].shape == arr.shape, key
        assert np.array_equal(got[key], arr, equal_nan=True), key
        assert np.array_equal(np.signbit(got[key]), np.signbit(arr)), key


@settings(max_examples=60)
@given(runs)
def test_the_run_without_metrics_or_dense_output_is_the_same_run(r):
    full = _simulate(r)
    bare = _simulate(r, dense=False)
    v = verdict(r["p"], r["x0"], r["q0"], law=r["law"], contact=r["contact"], t_max=r["t_max"])
    m = full.metrics
    assert (v.bounced, v.bounces, v.jumps, v.final_q, v.termination) == (
        m.bounced, m.bounces, m.jumps, m.final_q, m.termination,
    )  # fmt: skip
    assert same(v.final_state, m.final_state)
    assert bare.events == full.events and bare.message == full.message
    assert np.array_equal(bare.arc.x, full.arc.x) and np.array_equal(bare.arc.t, full.arc.t)
    assert bare.arc.dense_t.size == 0 and full.arc.dense_t.size > 0


def _start_without_extent(monkeypatch):
    def refuse(self):
        raise AssertionError("metrics built")

    monkeypatch.setattr(ExactLoop, "extent", refuse)


def test_metrics_never_read_are_never_built(monkeypatch):
    _start_without_extent(monkeypatch)
    p = _params(10.0, math.inf, 1.0)
    res = simulate(p, (-1.0, 0.0))
    assert res.termination == "t_max" and res.message.startswith("reached t_max")
    assert res.arc.dense_t.size > 0 and res.events
    assert isinstance(res.__dict__["_metrics"], PendingMetrics)
    with pytest.raises(AssertionError, match="metrics built"):
        res.metrics  # noqa: B018


def test_a_pickled_result_carries_its_metrics():
    p = _params(10.0, math.inf, 1.0)
    res = simulate(p, (-1.0, 0.0))
    back = pickle.loads(pickle.dumps(res))  # before the metrics were read
    assert back.metrics == simulate(p, (-1.0, 0.0)).metrics
    assert back.metrics.settling_time is not None


def test_a_method_may_still_give_its_metrics_at_once():
    res = simulate(_params(10.0, math.inf, 1.0), (-1.0, 0.0), dense=False)
    again = dataclasses.replace(res, metrics=res.metrics)  # a Metrics, as sampled and noise give
    assert again.metrics is res.metrics and again.termination == res.termination


def test_every_contact_model_shares_the_dense_path():
    loop = ExactLoop.start(
        _params(100.0, math.inf, 1.0), (-3.0, 0.0), 0, "hybrid", "unilateral", 10.0, 1000, None
    )
    m = contact_model("unilateral", 100.0, 0.3)
    got, want = dense_samples(loop.pieces, m), plain_dense(loop.pieces, m)
    assert all(np.array_equal(got[k], want[k]) for k in want)
