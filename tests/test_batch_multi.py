"""Several designs in one batch, lanes that end at their first bounce, and the joint frontier searches.

``run_batch(loops, x0, which=...)`` gives every lane its own loop; a lane
must come out exactly as it would in a batch of its own loop alone (the
same floats, not merely close), since the sweep's frontiers rely on it.
``until_bounce`` may only shorten bouncing lanes. ``analysis.frontiers``
must give :func:`~hybridforce.studies.frontier.frontier`'s results bit for bit.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hybridforce import paper
from hybridforce.config.model import Config, ControllerSpec, Environment, Setpoint
from hybridforce.core.contact import KelvinVoigt
from hybridforce.core.laws import law_names
from hybridforce.simulation.batch import run_batch
from hybridforce.simulation.results import Termination
from hybridforce.studies.frontier import (
    bounce_runs,
    bounce_test,
    frontier,
    frontiers,
    scan_points,
    stop_for,
)
from hybridforce.synthesis.certify import certified_distance
from hybridforce.synthesis.design import design

FIELDS = (
    "bounced", "bounces", "jumps", "contacts", "releases", "pieces", "final_x", "final_q",
    "termination", "impact", "scalar", "first_switch", "final_contact", "last_x0", "last_t0",
)  # fmt: skip

_DESIGNS: dict = {}


def _design(k_c: float, b_c: float = 0.3, k_d: float = 0.5):
    key = (k_c, b_c, k_d)
    if key not in _DESIGNS:
        _DESIGNS[key] = design(
            Config(Environment(k_c, b_c), Setpoint(5.0), ControllerSpec(k_d=k_d))
        )
    return _DESIGNS[key]


def _starts(d, n: int, rng) -> np.ndarray:
    p = d.loop_params()
    dc = certified_distance(p, d.x2_star).distance
    reach = 3.0 * (dc if math.isfinite(dc) else 30.0)
    x2s = d.x2_star if math.isfinite(d.x2_star) else 5.0
    x1 = rng.uniform(-reach, 4.0 * p.x1_F, n)
    x2 = rng.uniform(-3.0 * x2s, 3.0 * x2s, n)
    x2[: n // 3] = 0.0  # from rest, as the frontier scans
    return np.column_stack([x1, x2])


def _equal(a, b, lanes=slice(None)) -> None:
    for name in FIELDS:
        x, y = getattr(a, name)[lanes], getattr(b, name)
        assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), name


surfaces = st.lists(
    st.tuples(
        st.floats(0.0, math.log10(500.0)).map(lambda e: round(10.0**e, 3)),
        st.sampled_from([0.05, 0.3, 2.0]),
        st.sampled_from([0.5, 4.0]),
    ),
    min_size=2,
    max_size=4,
)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    surfaces,
    st.sampled_from(law_names()),
    st.sampled_from(["kelvin-voigt", "unilateral"]),
    st.booleans(),
    st.integers(0, 2**32 - 1),
)
def test_several_loops_in_one_batch_equal_each_alone(surf, law, contact, with_stop, seed):
    """Every lane of a mixed batch equals its own loop's batch, field by field, exactly."""
    rng = np.random.default_rng(seed)
    ds = [_design(*s) for s in surf]
    loops = [d.loop_params() for d in ds]
    stops = [stop_for(d, law) if with_stop else None for d in ds]
    x0s = [_starts(d, 40, rng) for d in ds]
    which = np.concatenate([np.full(len(x), k) for k, x in enumerate(x0s)])
    order = rng.permutation(which.size)  # lanes of the loops interleaved
    x0, which = np.vstack(x0s)[order], which[order]
    q0 = rng.integers(0, 2, which.size)
    both = run_batch(
        loops, x0, q0, law=law, contact=contact, t_max=2.0, j_max=100, stop=stops, which=which
    )
    for k in range(len(ds)):
        mine = which == k
        alone = run_batch(
            loops[k], x0[mine], q0[mine], law=law, contact=contact, t_max=2.0, j_max=100,
            stop=stops[k],
        )  # fmt: skip
        _equal(both, alone, mine)


def test_loops_of_other_damping_regimes_share_a_batch():
    """k_c = 1 has an overdamped force loop, k_c = 10 an underdamped one: one batch, each exact."""
    ds = [_design(1.0), _design(10.0), _design(500.0)]
    loops = [d.loop_params() for d in ds]
    stops = [stop_for(d, "hybrid") for d in ds]
    x0 = np.vstack([_starts(d, 200, np.random.default_rng(k)) for k, d in enumerate(ds)])
    which = np.repeat(np.arange(3), 200)
    both = run_batch(loops, x0, 0, stop=stops, which=which)
    for k in range(3):
        _equal(both, run_batch(loops[k], x0[which == k], 0, stop=stops[k]), which == k)


@settings(max_examples=20, deadline=None)
@given(
    st.sampled_from([1.0, 10.0, 100.0]),
    st.sampled_from(law_names()),
    st.integers(0, 2**32 - 1),
)
def test_until_bounce_only_shortens_bouncing_lanes(k_c, law, seed):
    d = _design(k_c)
    p, stop = d.loop_params(), stop_for(d, law)
    x0 = _starts(d, 300, np.random.default_rng(seed))
    full = run_batch(p, x0, 0, law=law, stop=stop, t_max=5.0, j_max=100)
    short = run_batch(p, x0, 0, law=law, stop=stop, t_max=5.0, j_max=100, until_bounce=True)
    assert np.array_equal(full.bounced, short.bounced)
    b = full.bounced
    ended = short.termination[b & ~short.scalar]
    assert np.all(ended == Termination.BOUNCED.code)
    assert np.all(short.bounces[b] >= 1)
    assert np.all(short.pieces <= full.pieces)
    _equal(short, run_batch(p, x0[~b], 0, law=law, stop=stop, t_max=5.0, j_max=100), ~b)


def _search(d, law: str) -> tuple:
    dc = certified_distance(d.loop_params(), d.x2_star).distance
    return d, law, dc if math.isfinite(dc) else 100.0


def _scalar_frontier(d, law, scale, contact="kelvin-voigt", rng=100.0):
    return frontier(bounce_test(d, law, contact), scale, rng, run_at=bounce_runs(d, law, contact))


def test_frontiers_are_frontier_bit_for_bit_on_table_one():
    searches = [_search(_design(r.k_c), law) for r in paper.TABLE_I for law in ("hybrid", "disc")]
    want = [_scalar_frontier(*s) for s in searches]
    assert frontiers(searches) == want
    assert any(f.first_bounce is not None for f in want)  # the bisection was exercised
    assert any(f.first_bounce is None for f in want)  # and the scan without a bounce


def test_frontiers_on_unilateral_contact_and_a_short_range():
    searches = [_search(_design(k_c), law) for k_c in (5.0, 20.0) for law in law_names()]
    for contact, rng in (("unilateral", 100.0), ("kelvin-voigt", 3.0)):
        want = [_scalar_frontier(d, law, scale, contact, rng) for d, law, scale in searches]
        assert frontiers(searches, contact, search_range=rng) == want


@pytest.mark.parametrize("stages", [(None,), (1, 2, 130, 131, None), (40, 400, None)])
def test_frontiers_do_not_depend_on_the_scan_stages(monkeypatch, stages):
    """A stage ends anywhere, before, at or after a first bounce (k_c = 10: point 130 of 191): the same results."""
    import hybridforce.studies.frontier as analysis

    searches = [
        _search(_design(k_c), law) for k_c in (5.0, 10.0, 200.0) for law in ("hybrid", "disc")
    ]
    want = [_scalar_frontier(*s) for s in searches]
    monkeypatch.setattr(analysis, "SCAN_STAGES", stages)
    assert frontiers(searches) == want


def test_a_search_that_found_its_first_bounce_runs_no_further_stage(monkeypatch):
    import hybridforce.simulation.batch as batch
    import hybridforce.studies.frontier as analysis

    lanes = []
    real = batch.run_batch

    def counting(*args, **kw):
        lanes.append(len(args[1]))
        return real(*args, **kw)

    monkeypatch.setattr(analysis, "run_batch", counting)  # frontier imports it at the top
    search = _search(_design(200.0), "hybrid")
    pts = scan_points(search[2], 100.0)
    (f,) = frontiers([search])
    first = int(np.argmax(pts >= f.first_bounce))  # the scan's first bouncing point
    assert first < analysis.SCAN_STAGES[0] < pts.size  # the case this test is about
    assert lanes == [analysis.SCAN_STAGES[0]]


def test_frontier_runs_count_the_sequential_search():
    """``runs`` is what frontier() would have run: the scan up to the first bounce and the refinement's runs."""
    d, law, scale = _search(_design(10.0), "hybrid")
    (f,) = frontiers([(d, law, scale)])
    pts = scan_points(scale, 100.0)
    first = int(np.argmax(pts >= f.first_bounce - 1e-12 * f.first_bounce)) + 1
    assert first < f.runs <= first + 40


def test_bad_lanes_are_refused():
    d = _design(10.0)
    p = d.loop_params()
    x0 = np.zeros((2, 2))
    with pytest.raises(ValueError, match="which must index"):
        run_batch([p], x0, which=[0, 1])
    with pytest.raises(ValueError, match="stops"):
        run_batch([p, p], x0, which=[0, 1], stop=[None])
    with pytest.raises(ValueError, match="by name"):
        run_batch([p, p], x0, which=[0, 1], contact=KelvinVoigt(10.0, 0.3))
