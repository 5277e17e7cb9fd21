"""Event location on one piece: the first upward root, never missed, on the guard.

The closed form brackets roots between the critical points of g(t) = n . x(t) + o.
These tests check that promise against a brute-force scan of the same closed form
on a fine grid, for random pieces (under-, over- and critically damped, and
constant acceleration) and random guards.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

from hybridforce.core.closed_form import first_up_root, flow_state, flow_states
from hybridforce.core.model import Flow, Guard

finite = dict(allow_nan=False, allow_infinity=False)


@st.composite
def pieces(draw):
    kind = draw(st.sampled_from(["under", "over", "critical", "free"]))
    if kind == "free":
        return Flow(0.0, 0.0, draw(st.floats(-50, 50, **finite)))
    k = draw(st.floats(0.05, 2000.0, **finite))
    if kind == "under":
        d = draw(st.floats(0.0, 0.99, **finite)) * 2.0 * math.sqrt(k)
    elif kind == "over":
        d = draw(st.floats(1.01, 20.0, **finite)) * 2.0 * math.sqrt(k)
    else:
        d = 2.0 * math.sqrt(k)
    return Flow(k, d, draw(st.floats(-50, 50, **finite)) * k)


@settings(max_examples=300, deadline=None)
# found by hypothesis: a root at t ~ 1e-112 on a constant-acceleration piece (Newton halves its way there)
@example(f=Flow(0.0, 0.0, -1.0), x1=3.8005986140313505e-225, x2=0.0, n1=-1.0, n2=0.0, o=0.0)
@given(
    f=pieces(),
    x1=st.floats(-5, 5, **finite),
    x2=st.floats(-50, 50, **finite),
    n1=st.floats(-10, 10, **finite),
    n2=st.floats(-1, 1, **finite),
    o=st.floats(-5, 5, **finite),
)
def test_first_up_root_is_never_missed_and_lies_on_the_guard(f, x1, x2, n1, n2, o):
    T = 3.0 if f.k == 0 else min(3.0, 12.0 * 2 * math.pi / math.sqrt(f.k))
    g = Guard(n1, n2, o, "jump")
    t = first_up_root(f, x1, x2, g, T)
    grid = np.linspace(0.0, T, 200_001)
    xs = flow_states(f, x1, x2, grid)
    vals = n1 * xs[:, 0] + n2 * xs[:, 1] + o
    scale = max(1.0, float(np.max(np.abs(vals))))
    h = grid[1] - grid[0]
    # grid crossings from clearly below to clearly above (not grazing within rounding)
    up = np.nonzero((vals[:-1] < -1e-9 * scale) & (vals[1:] >= 1e-9 * scale))[0]
    if g.value(x1, x2) >= 0:
        up = up[grid[up] > h]  # a start on or past the guard does not fire at t = 0
    if up.size:
        assert t is not None, "a crossing the grid sees was missed"
        assert t <= grid[up[0] + 1] + 1e-12
    if t is not None:
        y1, y2 = flow_state(f, x1, x2, t)
        assert abs(g.value(y1, y2)) <= 1e-9 * scale
        # nothing crossed up earlier, beyond rounding
        before = grid < t - h
        assert not np.any(vals[before] > 1e-7 * scale) or g.value(x1, x2) >= 0


# ---------------------------------------------------------------------------
# Lightly damped pieces: the searches end after the first maximum or minimum that
# decides them, so they cost a few evaluations whatever the number of oscillations.


@st.composite
def light_pieces(draw):
    k = draw(st.floats(1.0, 1e6, **finite))
    zeta = draw(st.floats(1e-5, 0.05, **finite))
    return Flow(k, 2.0 * zeta * math.sqrt(k), draw(st.floats(-5, 5, **finite)) * k)


@settings(max_examples=150, deadline=None)
@given(
    f=light_pieces(),
    x1=st.floats(-10, 10, **finite),
    x2=st.floats(-10, 10, **finite),
    o=st.floats(-10, 10, **finite),
)
def test_lightly_damped_searches_agree_with_a_dense_scan(f, x1, x2, o):
    from hybridforce.core.closed_form import extremes, last_root

    w = math.sqrt(f.k)
    T = 40 * 2 * math.pi / w  # forty periods: a dense scan can afford that
    tt = np.linspace(0.0, T, 40 * 400 + 1)
    g = flow_states(f, x1, x2, tt)[:, 0] + o
    assume(
        abs(g[0]) > 1e-9 * (1 + abs(o) + abs(f.x1_eq))
    )  # a start on the guard is rounding's call
    lo, hi = extremes(f, x1, x2, 1.0, 0.0, o, T)
    assert lo <= g.min() + 1e-9 * (1 + abs(g.min())) and hi >= g.max() - 1e-9 * (1 + abs(g.max()))
    up = np.nonzero((g[:-1] < 0) & (g[1:] >= 0))[0]
    t = first_up_root(f, x1, x2, Guard(1.0, 0.0, o, "jump"), T)
    if t is None:
        assert len(up) == 0 or abs(g[up[0] + 1]) < 1e-6 * (1 + abs(o))  # only a grazing touch
    else:
        assert abs(flow_state(f, x1, x2, t)[0] + o) <= 1e-7 * (1 + abs(x1) + abs(o) + abs(f.x1_eq))
    sign = np.nonzero(np.sign(g[:-1]) * np.sign(g[1:]) < 0)[0]
    r = last_root(f, x1, x2, 1.0, 0.0, o, T)
    if len(sign):
        assert r is not None and r >= tt[sign[-1]] - 1e-9 * T


def test_many_oscillations_cost_no_more_than_a_few():
    """k_p 2e5, k_d 0.026 (Q ~ 3e4): the free flight from x1 = 0 used to scan 1e7 half periods."""
    import importlib
    from unittest import mock

    sim = importlib.import_module("hybridforce.core.closed_form")  # the closed form lives there

    f = Flow(199640.0, 0.026449, 199640.0 * 1.0)
    with mock.patch.object(sim, "cs", wraps=sim.cs) as calls:
        assert first_up_root(f, 0.0, 0.0, Guard(1.0, 0.0, 0.0, "contact"), 7.5e4) is None
        assert first_up_root(f, -1.0, 0.0, Guard(-1.0, 0.0, -5.0, "release"), 7.5e4) is None
        sim.extremes(f, -1.0, 0.0, 1.0, 0.0, 0.0, 7.5e4)
    assert calls.call_count < 20  # evaluations, not seconds: 7.5e4 s holds 1e7 half periods
