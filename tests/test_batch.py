"""The batched exact engine (hybridforce/batch.py) against the scalar engine, start by start.

How many starts are compared with the scalar engine: every one. The cases
below run 102,624 starts through :func:`~hybridforce.simulation.batch.run_batch` (six
designs: the paper's worked example, stiff k_c = 100, soft k_c = 1,
an overdamped and a critically damped kappa_P, and a 2 kg arm; the four
registered laws; Kelvin-Voigt and unilateral contact; early stop on and off;
q0 = 0 and 1; t_max 1, 2 or 5 s and j_max 100, so that chattering runs end;
a separate test takes j_max down to 1), and each start is also run on
:class:`~hybridforce.simulation.exact.ExactLoop` (the scalar reference): the verdict
(bounced, by :func:`hybridforce.studies.frontier.bounced`'s ``x1`` definition, which
is ``Verdict.bounced``), the counts of bounces, jumps, contact and release
events and pieces, the termination and the final q must be equal, and the
final state equal to 1e-8 (relative) or 1e-9 (absolute). The starts mix
random states with the hard cases: starts on every guard (the surface, the
thresholds gamma1 and gamma2, the position-hysteresis bands), at rest on the
surface, at the equilibria, and the grazing starts of the k_c = 10 frontier
(−30.0967 mm), found by :func:`hybridforce.studies.frontier.frontier` and refined by
bisection to adjacent floats, with starts at it and within a few ulps and
1e-12..1e-9 mm of it. Property checks (hypothesis) cover the root finder:
an event lies on its guard and agrees with the scalar
:func:`~hybridforce.core.closed_form.first_up_root`; a lane's result does not depend on
the batch it runs in; the same input gives the same output.
"""

from __future__ import annotations

import math
import zlib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hybridforce.config.model import Config, ControllerSpec, Environment, Plant, Setpoint
from hybridforce.core.closed_form import first_up_root
from hybridforce.core.closed_form_arrays import first_up_roots
from hybridforce.core.laws import law_names
from hybridforce.core.model import Flow, Guard
from hybridforce.simulation.batch import run_batch
from hybridforce.simulation.exact import ExactLoop
from hybridforce.simulation.results import Termination
from hybridforce.studies.frontier import bounce_test, frontier, stop_for
from hybridforce.synthesis.certify import certified_distance
from hybridforce.synthesis.certify import in_K0 as scalar_in_K0
from hybridforce.synthesis.certify import in_K0_array as in_K0
from hybridforce.synthesis.certify import in_level_set as scalar_in_level_set
from hybridforce.synthesis.certify import in_level_set_array as in_level_set
from hybridforce.synthesis.design import design

DESIGNS = {
    "worked": dict(k_c=10.0),
    "stiff": dict(k_c=100.0),
    "soft": dict(k_c=1.0),
    "overdamped": dict(k_c=10.0, k_d=4.0),  # kappa_P free flight: d^2/4 - k = 2 > 0
    "critical": dict(k_c=10.0, k_p=1.0, k_d=2.0),  # d^2/4 - k = 0 exactly
    "heavy": dict(k_c=10.0, mass=0.002),
}

_CACHE: dict = {}


def _design(name: str):
    if name not in _CACHE:
        kw = dict(DESIGNS[name])
        k_c = kw.pop("k_c")
        mass = kw.pop("mass", None)
        cfg = Config(Environment(k_c, 0.3), Setpoint(5.0), ControllerSpec(**kw))
        if mass is not None:
            cfg = Config(cfg.environment, cfg.setpoint, cfg.controller, plant=Plant(mass))
        _CACHE[name] = design(cfg)
    return _CACHE[name]


def _special_starts(d, p) -> np.ndarray:
    """Starts on guards, at rest on the surface, at equilibria."""
    x2s = d.x2_star if math.isfinite(d.x2_star) else 1.0
    pts = [
        (0.0, 0.0), (0.0, x2s), (0.0, -x2s), (0.0, 1e-300), (-0.0, 0.0), (-1e-300, 0.0),
        (0.0, p.gamma2 / p.b_c), (0.0, p.gamma1 / p.b_c), (p.gamma1 / p.k_c, 0.0),
        (p.gamma2 / p.k_c, 0.0), (p.x1_F, 0.0), (p.x1_P, 0.0), (-p.x1_d, 0.0),
        (0.5 * p.x1_F, 0.0), (-0.5 * p.x1_F, 0.0), (3.0 * p.x1_F, 0.0), (-3.0 * p.x1_F, 0.0),
        (p.x1_F, -p.k_c * p.x1_F / p.b_c), (1.0, -p.k_c / p.b_c),
    ]  # fmt: skip
    return np.array(pts, dtype=float)


def _starts(d, p, n: int, rng) -> np.ndarray:
    dc = certified_distance(p, d.x2_star).distance if d.ok else 30.0
    reach = 3.0 * (dc if math.isfinite(dc) else 30.0)
    x2s = d.x2_star if math.isfinite(d.x2_star) else 5.0
    x1 = rng.uniform(-reach, 4.0 * p.x1_F, n)
    x2 = rng.uniform(-3.0 * x2s, 3.0 * x2s, n)
    x1[: n // 10] = rng.uniform(-2.0 * p.x1_F, 4.0 * p.x1_F, n // 10)  # near the surface
    x2[n // 10 : n // 5] = 0.0  # from rest
    return np.vstack([_special_starts(d, p), np.column_stack([x1, x2])])


def _compare(p, x0, q0, law, contact, t_max, j_max, stop) -> tuple[int, int]:
    """Assert batch == scalar on every start; returns (starts, lanes the batch sent to scalar)."""
    r = run_batch(p, x0, q0, law=law, contact=contact, t_max=t_max, j_max=j_max, stop=stop)
    terms = r.terminations()
    q0 = np.broadcast_to(np.asarray(q0), (len(x0),))
    for i in range(len(x0)):
        t_end = float(t_max[i]) if np.ndim(t_max) else t_max
        run = ExactLoop.start(p, tuple(x0[i]), int(q0[i]), law, contact, t_end, j_max, stop)
        kinds = [e.kind for e in run.events]
        got = (
            bool(r.bounced[i]), int(r.bounces[i]), int(r.jumps[i]), int(r.contacts[i]),
            int(r.releases[i]), int(r.pieces[i]), int(r.final_q[i]), terms[i],
        )  # fmt: skip
        want = (
            run.bounces > 0, run.bounces, run.j, kinds.count("contact"), kinds.count("release"),
            len(run.pieces), run.q, run.termination,
        )  # fmt: skip
        assert got == want, f"start {x0[i].tolist()} q0 {q0[i]} {law} {contact}: {got} != {want}"
        np.testing.assert_allclose(
            r.final_x[i], (run.x1, run.x2), rtol=1e-8, atol=1e-9, err_msg=f"start {x0[i].tolist()}"
        )
        if run.impact is None:
            assert math.isnan(r.impact[i])
        else:
            assert r.impact[i] == pytest.approx(run.impact, rel=1e-8, abs=1e-9)
        # the outputs verify's evidence reads: the first switch, the final contact, the last piece
        up = next((e.x for e in run.events if e.kind == "jump" and e.q == 1), None)
        if up is None:
            assert np.isnan(r.first_switch[i]).all(), f"start {x0[i].tolist()}: no switch"
        else:
            np.testing.assert_allclose(r.first_switch[i], up, rtol=1e-8, atol=1e-9)
        assert bool(r.final_contact[i]) == run.contact
        last = run.pieces[-1] if run.pieces else None
        want_x0 = tuple(x0[i]) if last is None else last.x0
        np.testing.assert_allclose(r.last_x0[i], want_x0, rtol=1e-8, atol=1e-9)
        # t0 as tight as the states: a nearly grazing return to the surface turns a state's
        # rounding into ~1e-11 s (a start of the stiff design, disc law, was off by 7e-11 s)
        assert r.last_t0[i] == pytest.approx(0.0 if last is None else last.t0, rel=1e-9, abs=1e-9)
    return len(x0), int(r.scalar.sum())


CASES = [
    (name, law, contact, with_stop)
    for name in DESIGNS
    for law in law_names()
    for contact in ("kelvin-voigt", "unilateral")
    for with_stop in (True, False)
]


@pytest.mark.parametrize("name,law,contact,with_stop", CASES)
def test_batch_agrees_with_scalar(name, law, contact, with_stop):
    """~1,070 starts per case x 96 cases: batch and scalar agree start by start."""
    d = _design(name)
    p = d.loop_params()
    stop = stop_for(d, law) if (with_stop and d.ok) else None
    # not hash(), which changes from one process to the next
    seed = zlib.crc32(repr((name, law, contact, with_stop)).encode())
    rng = np.random.default_rng(seed)
    x0 = _starts(d, p, 1050, rng)
    q0 = rng.integers(0, 2, len(x0))
    t_max = float(rng.choice([1.0, 2.0, 5.0]))
    n, _ = _compare(p, x0, q0, law, contact, t_max, 100, stop)
    assert n >= 1050


def test_batch_total_starts():
    """The agreement cases above cover at least 1e5 starts in total (each also run on scalar)."""
    total = 0
    for name, *_ in CASES:
        d = _design(name)
        total += len(_special_starts(d, d.loop_params())) + 1050
    assert total >= 100_000


def test_batch_j_max_and_chattering():
    """A small j_max ends runs as the scalar engine does (threshold chatters on the very stiff surface)."""
    d = design(Config(Environment(500.0, 0.3), Setpoint(5.0), ControllerSpec()))
    p = d.loop_params()
    rng = np.random.default_rng(3)
    x0 = np.column_stack([rng.uniform(-5.0, 0.02, 400), rng.uniform(-5.0, 5.0, 400)])
    for law, j_max in (("disc", 3), ("threshold", 2), ("hybrid", 1), ("position-hysteresis", 4)):
        _compare(p, x0, 0, law, "kelvin-voigt", 10.0, j_max, None)
    r = run_batch(p, x0, 0, law="disc", j_max=3)
    assert "j_max" in r.terminations()


def _grazing_frontier():
    """The k_c = 10 frontier from analysis.frontier, refined by scalar bisection to adjacent floats."""
    d = _design("worked")
    p = d.loop_params()
    test = bounce_test(d, "hybrid", "kelvin-voigt", 10.0, "x1")
    fr = frontier(test, certified_distance(p, d.x2_star).distance, 100.0)
    a, b = fr.clean, fr.first_bounce
    assert a == pytest.approx(30.0967, abs=1e-4)
    while True:
        m = 0.5 * (a + b)
        if m in (a, b):
            break
        if test(m):
            b = m
        else:
            a = m
    return d, p, a, b


def test_grazing_starts_at_the_frontier():
    """Starts at the k_c = 10 frontier, within ulps and 1e-12..1e-9 mm: the same verdicts as scalar."""
    d, p, a, b = _grazing_frontier()
    assert math.nextafter(a, math.inf) == b  # the verdict flips between adjacent floats
    ds = {a, b}
    for k in range(1, 9):
        ds |= {a - k * math.ulp(a), b + k * math.ulp(b)}
    for e in (1e-12, 1e-11, 1e-10, 1e-9):
        ds |= {a - e, a + e, b - e, b + e}
    dd = np.array(sorted(ds))
    x0 = np.vstack(
        [np.column_stack([-dd, np.zeros(dd.size)])]
        + [np.column_stack([-dd, np.full(dd.size, v)]) for v in (1e-12, -1e-12, 1e-9)]
    )
    stop = stop_for(d, "hybrid")
    for law in ("hybrid", "threshold"):
        for contact in ("kelvin-voigt", "unilateral"):
            for s in (stop, None):
                _compare(p, x0, 0, law, contact, 10.0, 1000, s)
    r = run_batch(p, x0, 0, law="hybrid", stop=stop)
    assert r.scalar.any()  # the grazing lanes are recognised and handed to the reference
    assert r.bounced.any() and not r.bounced.all()


def test_unsupported_batches_run_on_the_scalar_engine():
    """An actuator limit (or a model that is not affine) runs every lane on the reference."""
    from dataclasses import replace

    d = _design("worked")
    p = replace(d.loop_params(), u_max=20.0)
    x0 = np.array([[-5.0, 0.0], [-30.0, 0.0], [0.0, 10.0]])
    n, sent = _compare(p, x0, 0, "hybrid", "kelvin-voigt", 10.0, 1000, None)
    assert sent == n


def test_bad_law_is_refused():
    p = _design("worked").loop_params()
    with pytest.raises(ValueError, match="unknown switching law"):
        run_batch(p, np.zeros((1, 2)), law="nope")


@pytest.mark.parametrize("law", law_names())
def test_a_t_max_per_lane_agrees_with_scalar_and_with_one_t_max(law):
    """t_max per lane: each lane is the scalar run to its own t_max, and equal t_max give the same bits."""
    d = _design("worked")
    p = d.loop_params()
    rng = np.random.default_rng(11)
    x0 = _starts(d, p, 300, rng)
    t_max = rng.uniform(0.5, 20.0, len(x0))
    _compare(p, x0, 0, law, "kelvin-voigt", t_max, 1000, None)
    one = run_batch(p, x0, 0, law=law, t_max=7.5)
    each = run_batch(p, x0, 0, law=law, t_max=np.full(len(x0), 7.5))
    for f in ("bounces", "jumps", "final_x", "final_q", "termination", "pieces", "first_switch"):
        np.testing.assert_array_equal(getattr(one, f), getattr(each, f))


def test_same_input_same_output_and_batch_independence():
    """Running twice, or a lane alone, or in reversed order gives the same numbers bit for bit."""
    d = _design("worked")
    p = d.loop_params()
    rng = np.random.default_rng(7)
    x0 = np.column_stack([rng.uniform(-60.0, 1.0, 300), rng.uniform(-5.0, 5.0, 300)])
    stop = stop_for(d, "hybrid")
    r1 = run_batch(p, x0, 0, stop=stop)
    r2 = run_batch(p, x0, 0, stop=stop)
    r3 = run_batch(p, x0[::-1], 0, stop=stop)
    for f in ("bounces", "jumps", "final_x", "final_q", "termination", "pieces"):
        np.testing.assert_array_equal(getattr(r1, f), getattr(r2, f))
        np.testing.assert_array_equal(getattr(r1, f), getattr(r3, f)[::-1])
    one = run_batch(p, x0[5:6], 0, stop=stop)
    np.testing.assert_array_equal(one.final_x[0], r1.final_x[5])
    assert set(r1.terminations()) <= set(Termination)


FLOWS = [
    Flow(12.0, 0.8, 2.0),  # underdamped
    Flow(2.0, 0.5, 4.0),  # underdamped, light
    Flow(2.0, 4.0, 4.0),  # overdamped
    Flow(1.0, 2.0, 1.0),  # critically damped
    Flow(0.0, 0.0, 200.0),  # constant acceleration
    Flow(0.0, 0.0, -3.0),
]


@settings(max_examples=60, deadline=None)
@given(
    st.sampled_from(FLOWS),
    st.lists(st.tuples(st.floats(-50, 50), st.floats(-50, 50)), min_size=1, max_size=40),
    st.tuples(st.floats(-10, 10), st.floats(-2, 2), st.floats(-20, 20)),
    st.floats(1e-3, 20.0),
)
def test_roots_lie_on_their_guard_and_match_scalar(f, states, line, T):
    """Each event lies on its guard (g = 0 to rounding), below it before (from g < 0), and equals the scalar root."""
    n1, n2, o = line
    x = np.array(states, dtype=float)
    Tv = np.full(len(x), T)
    r, unsure = first_up_roots(f, x[:, 0], x[:, 1], n1, n2, o, Tv)
    from hybridforce.core.closed_form_arrays import lane_states as flow_states

    for i in range(len(x)):
        if unsure[i]:
            continue
        ref = first_up_root(f, x[i, 0], x[i, 1], Guard(n1, n2, o, "jump"), T)
        if ref is None:
            assert math.isnan(r[i])
            continue
        assert r[i] == pytest.approx(ref, rel=1e-9, abs=1e-12)
        y1, y2 = flow_states(f, x[i, 0], x[i, 1], r[i])
        big = 1.0 + max(abs(x[i, 0]), abs(x[i, 1]), abs(float(y1)), abs(float(y2)), abs(f.u))
        scale = (abs(n1) + abs(n2)) * big + abs(o)
        assert abs(n1 * y1 + n2 * y2 + o) <= 1e-9 * scale
        if n1 * x[i, 0] + n2 * x[i, 1] + o < -1e-9 * scale:  # from below: g < 0 up to the event
            tt = np.linspace(0.0, r[i], 9)[1:-1]
            z1, z2 = flow_states(f, np.full(7, x[i, 0]), np.full(7, x[i, 1]), tt)
            assert np.all(n1 * z1 + n2 * z2 + o < 1e-9 * scale)


@settings(max_examples=30, deadline=None)
@given(st.lists(st.tuples(st.floats(-80, 1), st.floats(-10, 10)), min_size=1, max_size=50))
def test_certified_sets_vectorised(states):
    """in_K0 and in_level_set for arrays equal the scalar functions start by start."""
    d = _design("worked")
    p = d.loop_params()
    x = np.array(states, dtype=float)
    k0 = in_K0(p, d.x2_star, x[:, 0], x[:, 1])
    lv = in_level_set(d.P_f, d.x1_F, d.r_max, x[:, 0], x[:, 1])
    for i, (a, b) in enumerate(states):
        assert bool(k0[i]) == scalar_in_K0(p, d.x2_star, a, b)
        assert bool(lv[i]) == bool(scalar_in_level_set(d.P_f, d.x1_F, d.r_max, a, b))


def test_certified_sets_on_the_K0_boundary():
    """Starts whose impact velocity is x2* (the K0 boundary) are decided as the scalar function does."""
    d = _design("worked")
    p = d.loop_params()
    dc = certified_distance(p, d.x2_star).distance
    xs = np.array(
        [-dc, math.nextafter(-dc, 0.0), math.nextafter(-dc, -math.inf), -dc * (1 + 1e-12)]
    )
    k0 = in_K0(p, d.x2_star, xs, np.zeros(4))
    assert [bool(v) for v in k0] == [scalar_in_K0(p, d.x2_star, float(a), 0.0) for a in xs]
