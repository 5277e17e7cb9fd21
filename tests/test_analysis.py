"""Tests of hybridforce.studies.frontier: the frontier search, the certified start, bounce verdicts.

The frontier search (method.md §6, "simulated") is checked first on synthetic
bounce sets whose answer is known by construction, including sets that are
not intervals, where a plain bisection over the search range would be wrong.
Then the frontier of real rows (Table I, k_c = 10 and 100) is checked by
simulating, with :func:`hybridforce.simulation.driver.simulate` directly and no early
stop, inside the reported no-bounce interval and at the reported first bounce.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hybridforce.config.model import Config, ControllerSpec, Environment, Setpoint
from hybridforce.simulation.driver import simulate
from hybridforce.studies.frontier import (
    bounce_runs,
    bounce_test,
    free_flight_impact,
    frontier,
    scan_points,
)
from hybridforce.synthesis.certify import certified_distance
from hybridforce.synthesis.design import design

RTOL = 1e-7


class Recorder:
    """A bounce predicate that remembers every distance it was asked about."""

    def __init__(self, pred):
        self.pred = pred
        self.calls: list[float] = []

    def __call__(self, d: float) -> bool:
        self.calls.append(d)
        return bool(self.pred(d))


def check_bracket(fr, edge: float, rtol: float = RTOL) -> None:
    """clean is a no-bounce start just short of ``edge``, first_bounce one at or beyond it."""
    assert fr.first_bounce is not None
    assert fr.clean < edge <= fr.first_bounce
    assert fr.first_bounce - fr.clean <= rtol * fr.first_bounce


# ---------------------------------------------------------------------------
# synthetic bounce sets


def test_frontier_set_with_a_hole():
    """Bounces on [3, 5] and on [8, inf): a hole (5, 8) between two bouncing sets."""
    b = Recorder(lambda d: 3.0 <= d <= 5.0 or d >= 8.0)
    fr = frontier(b, scale=1.0, search_range=100.0)
    check_bracket(fr, 3.0)
    assert fr.clean == pytest.approx(3.0, rel=RTOL)
    assert fr.first_bounce == pytest.approx(3.0, rel=RTOL)
    assert fr.runs == len(b.calls)
    assert fr.search_range == 100.0


def test_frontier_no_bounce_anywhere():
    """A set that bounces nowhere: the whole search range is clean, no first bounce."""
    b = Recorder(lambda d: False)
    fr = frontier(b, scale=0.5, search_range=40.0)
    assert fr.first_bounce is None
    assert fr.clean == fr.search_range == 40.0
    assert max(b.calls) == 40.0  # the scan reached the end of the range
    assert fr.runs == len(b.calls)


def test_frontier_bounces_only_on_an_island():
    """Bounces only on [3, 5]: a bisection over [0, range] (both ends clean) has no bracket at all."""
    fr = frontier(lambda d: 3.0 <= d <= 5.0, scale=1.0, search_range=100.0)
    check_bracket(fr, 3.0)


def test_frontier_not_an_interval_beyond_the_first_bracket():
    """Islands and isolated points beyond the first bouncing start do not move the answer.

    The refinement only ever asks inside the first bracket [last clean, first hit].
    """
    islands = [(2.0, 2.4), (6.0, 6.5), (9.0, 12.0)]

    def pred(d):
        return any(a <= d <= b for a, b in islands) or d >= 30.0 or abs(d - 7.0) < 1e-3

    b = Recorder(pred)
    fr = frontier(b, scale=1.0, search_range=100.0)
    check_bracket(fr, 2.0)
    scan_end = next(i for i, d in enumerate(b.calls) if pred(d))
    bracket = (b.calls[scan_end - 1], b.calls[scan_end])
    assert all(bracket[0] <= d <= bracket[1] for d in b.calls[scan_end + 1 :])
    # the scan is monotone outward until the first hit
    assert all(x < y for x, y in zip(b.calls[:scan_end], b.calls[1 : scan_end + 1]))


def test_frontier_island_wider_than_the_step_is_found():
    """Far from the surface the step is growth * d; an island wider than that is not stepped over.

    At d = 50 with growth 0.02 the step is 1 mm; an island of 1.2 mm must be hit.
    Bounces beyond 80 mm too, so missing the island would give clean ~ 80.
    """
    b = Recorder(lambda d: 50.0 <= d <= 51.2 or d >= 80.0)
    fr = frontier(b, scale=1.0, search_range=100.0, growth=0.02)
    check_bracket(fr, 50.0)
    steps = np.diff(sorted(d for d in b.calls if d < 50.0))
    assert steps.max() < 1.2


def test_frontier_narrow_island_is_a_documented_limitation():
    """An island narrower than the scan step can be stepped over (the docstring of ``frontier`` says so).

    This pins the documented behaviour: when no scan point lands in the island,
    the next bouncing set is reported, and the bracket is still a true bracket.
    """
    b = Recorder(lambda d: 50.0 <= d <= 50.0001 or d >= 80.0)
    fr = frontier(b, scale=1.0, search_range=100.0, growth=0.02)
    assert not any(50.0 <= d <= 50.0001 for d in b.calls)
    check_bracket(fr, 80.0)


def test_frontier_first_scan_point_bounces():
    """Bouncing from the very first start: the bracket is [0, first scan point]."""
    fr = frontier(lambda d: d >= 0.01, scale=1.0, search_range=10.0)
    check_bracket(fr, 0.01)


@settings(max_examples=300, deadline=None)
@given(
    scale=st.floats(1e-6, 1e3),
    search_range=st.floats(1e-3, 1e3),
    growth=st.floats(1e-3, 0.5),
)
def test_scan_points_are_the_scan_of_frontier_float_for_float(scale, search_range, growth):
    """frontiers() runs scan_points() in a batch and must ask exactly what frontier() asks."""
    asked = Recorder(lambda d: False)
    frontier(asked, scale, search_range, growth)
    assert np.array_equal(np.array(asked.calls), scan_points(scale, search_range, growth))


# ---------------------------------------------------------------------------
# real rows: Table I, b_c = 0.3 N s/mm, f_c_d = 5 N, k_p = 2, k_d = 0.5


@functools.cache
def row_design(k_c: float, k_f: float):
    d = design(
        Config(Environment(k_c, 0.3), Setpoint(5.0), ControllerSpec(k_p=2.0, k_d=0.5, k_f=k_f))
    )
    assert d.ok, [c.name for c in d.checks if not c.passed]
    return d


# k_f from Table I (k_c = 10: the text's 40, not the misprinted 16; method.md §4).
ROWS = [(10.0, 40.0), (100.0, 4.0)]


@functools.cache
def row_frontier(k_c: float, k_f: float, law: str, aimed: bool = False):
    d = row_design(k_c, k_f)
    dc = certified_distance(d.loop_params(), d.x2_star).distance
    run_at = bounce_runs(d, law) if aimed else None
    return frontier(bounce_test(d, law), dc, 100.0, run_at=run_at)


@pytest.mark.parametrize("aimed", [False, True], ids=["bisection", "aimed"])
@pytest.mark.parametrize("law", ["hybrid", "disc"])
@pytest.mark.parametrize("k_c,k_f", ROWS)
def test_row_frontier_by_simulation(k_c, k_f, law, aimed):
    """Inside the frontier no start bounces; at the reported first bounce the arm bounces.

    Simulated with simulate() directly (full t_max = 10 s, no early stop), so
    the check does not share the search's shortcut. Both refinements: bisection,
    and the runs aimed by the parting margins.
    """
    d = row_design(k_c, k_f)
    p = d.loop_params()
    fr = row_frontier(k_c, k_f, law, aimed)
    assert fr.first_bounce is not None, "Table I rows 10 and 100 bounce within 100 mm"
    assert fr.first_bounce - fr.clean <= 1e-6 * fr.first_bounce
    inside = [fr.clean * (1 - 1e-3)] + list(np.geomspace(1e-3 * fr.clean, 0.9 * fr.clean, 6))
    for dist in inside:
        r = simulate(p, (-dist, 0.0), 0, law=law, t_max=10.0)
        assert not r.metrics.bounced, (
            f"start -{dist} mm bounced, inside the frontier -{fr.clean} mm"
        )
    r = simulate(p, (-fr.first_bounce, 0.0), 0, law=law, t_max=10.0)
    assert r.metrics.bounced


@pytest.mark.parametrize("k_c,k_f", ROWS)
def test_certified_start(k_c, k_f):
    """The certified start (method.md §6) hits the surface at exactly x2*, and does not bounce."""
    d = row_design(k_c, k_f)
    p = d.loop_params()
    dc = certified_distance(p, d.x2_star).distance
    assert free_flight_impact(p, dc) == pytest.approx(d.x2_star, rel=1e-9)
    r = simulate(p, (-dc, 0.0), 0, t_max=10.0)
    assert r.metrics.impact_velocity == pytest.approx(d.x2_star, rel=1e-9)
    assert not r.metrics.bounced
    # it lies inside the simulated no-bounce interval
    assert dc <= row_frontier(k_c, k_f, "hybrid").clean


def test_free_flight_impact_grows_with_distance():
    """The monotonicity certified_distance relies on: farther starts hit harder."""
    p = row_design(10.0, 40.0).loop_params()
    v = [free_flight_impact(p, dist) for dist in np.geomspace(1e-3, 50.0, 12)]
    assert all(b > a > 0 for a, b in zip(v, v[1:]))
