"""The frontier's refinement aimed by margins (``analysis.refine``, ``parting_margins``).

``refine`` must keep a verdict-checked bracket whatever the margins say: with
smooth margins it closes in a handful of runs, with lying or missing ones it
still closes, no slower than a bounded multiple of bisection. The margins of
real runs must change sign at the frontier and shrink to zero there, which is
what makes them worth aiming with. ``exact.guard_critical`` is checked against
a dense sampling of the closed form.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from hybridforce import paper
from hybridforce.config.model import Config, ControllerSpec, Environment, Setpoint
from hybridforce.core.closed_form import flow_states, guard_critical
from hybridforce.core.contact import HuntCrossley
from hybridforce.core.model import Flow, Guard
from hybridforce.studies.frontier import (
    bounce_runs,
    bounce_test,
    frontier,
    parting_margins,
    refine,
    scan_points,
)
from hybridforce.synthesis.certify import certified_distance
from hybridforce.synthesis.design import design

RTOL = 1e-7


def _bisection_runs(a: float, b: float, rtol: float) -> int:
    n = 0
    while b - a > rtol * b:
        a, n = 0.5 * (a + b), n + 1  # the worst case: the far end stays
    return n


def _check(a, b, r, rtol=RTOL):
    assert a < r <= b  # clean below the edge, bouncing at or beyond it
    assert b - a <= rtol * b


@settings(max_examples=150, deadline=None)
@given(
    r=st.floats(1e-3, 80.0),
    lo=st.floats(0.0, 0.999),
    hi=st.floats(1.0001, 1.5),
    curve=st.floats(-0.9, 0.9),
    scale=st.floats(1e-6, 1e6),
)
def test_smooth_margins_close_the_bracket_in_few_runs(r, lo, hi, curve, scale):
    """A smooth margin through zero at the edge r: a valid bracket, in well under the runs of bisection."""
    a, b = lo * r, hi * r
    width = b - a

    def margin(d):
        z = (r - d) / width
        return scale * z * (1.0 + curve * z)

    a1, b1, runs = refine(
        lambda d: d, a, b, RTOL, lambda d: d >= r, lambda u, v: (margin(u), margin(v))
    )
    _check(a1, b1, r)
    assert runs <= 0.6 * (_bisection_runs(a, b, RTOL) + 2)


@settings(max_examples=150, deadline=None)
@given(
    r=st.floats(1e-3, 80.0),
    lo=st.floats(0.0, 0.999),
    hi=st.floats(1.0001, 1.5),
    seed=st.integers(0, 2**32 - 1),
    missing=st.floats(0.0, 1.0),
)
def test_lying_margins_still_give_a_valid_bracket(r, lo, hi, seed, missing):
    """Margins of the right signs but arbitrary sizes, or none: still a valid bracket, in bounded runs."""
    rng = np.random.default_rng(seed)
    a, b = lo * r, hi * r

    def margins(u, v):
        if rng.random() < missing:
            return None
        return float(rng.uniform(1e-12, 1e3)), -float(rng.uniform(1e-12, 1e3))

    a1, b1, runs = refine(lambda d: d, a, b, RTOL, lambda d: d >= r, margins)
    _check(a1, b1, r)
    assert runs <= 3 * _bisection_runs(a, b, RTOL) + 2


def test_a_bracket_whose_ends_disagree_is_refused():
    with pytest.raises(ValueError, match="not a bracket"):
        refine(lambda d: d, 1.0, 2.0, RTOL, lambda d: d >= 5.0, lambda u, v: None)
    with pytest.raises(ValueError, match="not a bracket"):
        refine(lambda d: d, 1.0, 2.0, RTOL, lambda d: d >= 0.5, lambda u, v: None)


def test_the_surface_end_is_never_run():
    """a = 0 (the first scan point bounced) is the surface itself: refine does not simulate it."""
    asked = []

    def at(d):
        asked.append(d)
        return d

    a, b, runs = refine(at, 0.0, 1.0, RTOL, lambda d: d >= 0.3, lambda u, v: (0.3 - u, 0.3 - v))
    _check(a, b, 0.3)
    assert 0.0 not in asked and runs == len(asked)


# ---------------------------------------------------------------------------
# real rows


def _design(k_c: float):
    k_f = next(r.k_f for r in paper.TABLE_I if r.k_c == k_c)
    return design(
        Config(Environment(k_c, 0.3), Setpoint(5.0), ControllerSpec(k_p=2.0, k_d=0.5, k_f=k_f))
    )


def _scan_bracket(d, law):
    dc = certified_distance(d.loop_params(), d.x2_star).distance
    test = bounce_test(d, law)
    pts = scan_points(dc if math.isfinite(dc) else 100.0, 100.0)
    j = next(i for i, x in enumerate(pts) if test(x))
    return (pts[j - 1] if j else 0.0), pts[j]


@pytest.mark.parametrize("law", ["hybrid", "disc"])
@pytest.mark.parametrize("k_c", [10.0, 100.0, 500.0])
def test_parting_margins_change_sign_and_vanish_at_the_frontier(k_c, law):
    """Clean > 0 > bouncing at the scan's bracket, and both shrink with the bracket toward the edge."""
    d = _design(k_c)
    run_at = bounce_runs(d, law)
    a, b = _scan_bracket(d, law)
    ma, mb = parting_margins(run_at(a), run_at(b))
    assert ma > 0.0 > mb
    a1, b1, _ = refine(run_at, a, b, RTOL, lambda r: r.bounces > 0, parting_margins)
    ma1, mb1 = parting_margins(run_at(a1), run_at(b1))
    assert ma1 > 0.0 > mb1
    assert max(ma1, -mb1) < 1e-3 * max(ma, -mb)


def test_aimed_refinement_runs_fewer_than_bisection_on_table_one():
    """The point of the margins: Table I's brackets close in fewer runs, at equally valid brackets."""
    aimed = bisect = 0
    for row in paper.TABLE_I:
        d = _design(row.k_c)
        dc = certified_distance(d.loop_params(), d.x2_star).distance
        for law in ("hybrid", "disc"):
            scale = dc if math.isfinite(dc) else 100.0
            f0 = frontier(bounce_test(d, law), scale, 100.0)
            f1 = frontier(bounce_test(d, law), scale, 100.0, run_at=bounce_runs(d, law))
            assert (f0.first_bounce is None) == (f1.first_bounce is None)
            if f0.first_bounce is None:
                assert f0 == f1
                continue
            # the same first bracket of the scan, refined to overlapping brackets
            assert f1.clean < f0.first_bounce and f0.clean < f1.first_bounce
            aimed, bisect = aimed + f1.runs, bisect + f0.runs
    assert 0 < aimed < bisect


def test_no_exact_runs_on_a_contact_model_that_is_not_affine():
    d = _design(10.0)
    assert bounce_runs(d, "hybrid", HuntCrossley.matched(d.k_c, d.b_c, d.x1_F)) is None


# ---------------------------------------------------------------------------
# guard_critical


flows = st.one_of(
    st.builds(Flow, st.floats(0.5, 400.0), st.floats(0.0, 60.0), st.floats(-200.0, 200.0)),
    st.builds(lambda u: Flow(0.0, 0.0, u), st.floats(-50.0, 50.0)),
)


@settings(max_examples=200, deadline=None)
@given(
    f=flows,
    x1=st.floats(-5.0, 5.0),
    x2=st.floats(-50.0, 50.0),
    n1=st.floats(-20.0, 20.0),
    n2=st.sampled_from([0.0, 0.3, 1.0]),
    T=st.floats(0.05, 3.0),
)
def test_guard_critical_agrees_with_a_dense_sampling(f, x1, x2, n1, n2, T):
    """The count of critical points of g before T, and g at each, against g and g' sampled on a fine grid."""
    if abs(n1) + n2 < 1e-3:
        return
    assume(f.d * T < 18.0)  # decayed below the grid's rounding: no sign of g' to sample
    guard = Guard(n1, n2, 0.7, "side")
    t = np.linspace(0.0, T, 20001)
    y1, y2 = flow_states(f, x1, x2, t).T
    g = n1 * y1 + n2 * y2 + 0.7
    gp = n1 * y2 + n2 * (-f.k * y1 - f.d * y2 + f.u)  # g', from the state
    scale = np.abs(g).max()
    assume(np.ptp(g) > 1e-6 * scale)  # g flat to the grid: no turn to compare
    turns = np.nonzero(np.sign(gp[:-1]) * np.sign(gp[1:]) < 0.0)[0] + 1
    # a turn within a few grid steps of 0 or T, or two turns that close, is not resolved by the grid
    assume(all(5 < i < t.size - 6 for i in turns) and np.all(np.diff(turns) > 5))
    a, b = (
        guard_critical(f, (x1, x2), guard, before=T * 0.9995),
        guard_critical(f, (x1, x2), guard, before=T),
    )
    assume(a == b)
    assert guard_critical(f, (x1, x2), guard, before=T) == len(turns)
    for n, i in enumerate(turns):
        v = guard_critical(f, (x1, x2), guard, n=n)
        assert v == pytest.approx(g[i], rel=1e-5, abs=1e-5 * scale)  # the grid's resolution
