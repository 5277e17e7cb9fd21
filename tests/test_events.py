"""Event location on one piece: the first upward root, never missed, on the guard.

The closed form brackets roots between the critical points of g(t) = n . x(t) + o.
These tests check that promise against a brute-force scan of the same closed form
on a fine grid, for random pieces (under-, over- and critically damped, and
constant acceleration) and random guards.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st

from hybridforce.model import Flow, Guard
from hybridforce.simulate import first_up_root, flow_state, flow_states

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
