"""Tests of the hybrid-time simulation of H_cl (Section IV-D).

The exact simulator (:mod:`hybridforce.simulation.driver`, closed form) is checked
against the reference (:mod:`hybridforce.simulation.ivp`, scipy ``solve_ivp`` with
event functions) on the same hybrid semantics, and both against the
semantics themselves: events lie on their guards, an arrival in the jump set
D jumps at that instant, chattering ends the run as ``j_max``, and a start
certified by the design (Section V, method.md §6) does not bounce.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.linalg import expm
from scipy.optimize import brentq

from hybridforce.config.model import Config, ControllerSpec, Environment, Setpoint, default_config
from hybridforce.core.closed_form import all_roots, first_up_root, flow_state
from hybridforce.core.contact import KelvinVoigt, piece_flow
from hybridforce.core.model import Flow, Guard, kappa_F, kappa_P
from hybridforce.simulation.driver import simulate
from hybridforce.simulation.engine import StopInside, enters_at_once
from hybridforce.simulation.ivp import MAX_STEP
from hybridforce.synthesis.design import design

# Table I's environments (b_c = 0.3, f_c_d = 5) with k_f = 430, 40, 4, 0.8
# (k_c = 10: the text's 40, not the table's misprinted 16; method.md §4).
ENVS = {1.0: 430.0, 10.0: 40.0, 100.0: 4.0, 500.0: 0.8}
LAWS = ("hybrid", "disc")
CONTACTS = ("kelvin-voigt", "unilateral")
STARTS = (
    "free -1",
    "free -3",
    "free fast",
    "contact 0.2",
    "contact x1_F",
    "inside D",
    "q1 free",
    "q1 below gamma1",
)
T_MAX = 2.5


@functools.cache
def designed(k_c: float):
    d = design(Config(Environment(k_c, 0.3), Setpoint(5.0), ControllerSpec(k_f=ENVS[k_c])))
    assert d.ok, [c for c in d.checks if not c.passed]
    return d


def start(p, name: str) -> tuple[tuple[float, float], int]:
    """(x0, q0) of a named start: free space, in contact, inside D, q = 1 below gamma1."""
    return {
        "free -1": ((-1.0, 0.0), 0),
        "free -3": ((-3.0, 0.0), 0),
        "free fast": ((-0.5, 5.0), 0),
        "contact 0.2": ((0.2, 0.0), 0),
        "contact x1_F": ((p.x1_F, 1.0), 0),
        "inside D": (((p.gamma2 + 0.5) / p.k_c, 0.0), 0),  # q = 0, f_c = gamma2 + 0.5
        "q1 free": ((-0.5, 0.0), 1),  # f_c = 0 <= gamma1
        "q1 below gamma1": ((0.5 * p.gamma1 / p.k_c, 0.0), 1),  # f_c = gamma1 / 2
    }[name]


SCENARIOS = [(k_c, law, c, s) for k_c in ENVS for law in LAWS for c in CONTACTS for s in STARTS]


def _id(sc) -> str:
    k_c, law, c, s = sc
    return f"kc{k_c:g}-{law}-{c}-{s.replace(' ', '_')}"


@functools.cache
def runs(sc):
    """(exact, ivp) results of one scenario, computed once per test session."""
    k_c, law, c, s = sc
    p = designed(k_c).loop_params()
    x0, q0 = start(p, s)
    return tuple(
        simulate(p, x0, q0, law=law, contact=c, t_max=T_MAX, method=m) for m in ("exact", "ivp")
    )


def close(a, b, tol: float) -> bool:
    if a is None or b is None:
        return a is b
    return abs(a - b) <= tol * max(1.0, abs(a), abs(b))


# ---------------------------------------------------------------------------
# exact vs solve_ivp


@pytest.mark.parametrize("sc", SCENARIOS, ids=_id)
def test_exact_matches_ivp(sc):
    ex, iv = runs(sc)
    assert (ex.method, iv.method) == ("exact", "ivp")
    assert [(e.kind, e.q, e.j) for e in ex.events] == [(e.kind, e.q, e.j) for e in iv.events]
    for a, b in zip(ex.events, iv.events):
        assert abs(a.t - b.t) <= 1e-6, (a, b)
        assert np.allclose(a.x, b.x, rtol=1e-6, atol=1e-6), (a, b)
    ma, mb = ex.metrics, iv.metrics
    for key in ("bounced", "bounces", "jumps", "termination", "final_q", "exceeds_f_c_max"):
        assert getattr(ma, key) == getattr(mb, key), key
    for key in (
        "impact_velocity",
        "peak_penetration",
        "peak_force",
        "force_overshoot",
        "settling_time",
        "final_force",
        "min_contact_force",
    ):
        assert close(getattr(ma, key), getattr(mb, key), 1e-6), (
            key,
            getattr(ma, key),
            getattr(mb, key),
        )
    assert np.allclose(ma.final_state, mb.final_state, rtol=1e-6, atol=1e-6)


def test_scenarios_cover_the_interesting_cases():
    """The cross-check is not vacuous: it sees bounces, impacts, both jump directions and re-contacts."""
    kinds = {e.kind for sc in SCENARIOS for e in runs(sc)[0].events}
    assert kinds == {"contact", "release", "jump"}
    assert any(runs(sc)[0].metrics.bounced for sc in SCENARIOS)
    assert any(
        not runs(sc)[0].metrics.bounced and runs(sc)[0].metrics.impact_velocity for sc in SCENARIOS
    )
    assert {e.q for sc in SCENARIOS for e in runs(sc)[0].events if e.kind == "jump"} == {0, 1}


# ---------------------------------------------------------------------------
# events lie on their guards


def _piece_before(res, i: int):
    """Index of the flow piece that ends at event i (the last one before it in hybrid time)."""
    e = res.events[i]
    j = e.j - 1 if e.kind == "jump" else e.j
    return max(k for k, pc in enumerate(res.pieces) if pc.j == j and pc.t1 == e.t)


def _arrival(res, i: int) -> bool:
    """True when jump i is an arrival in D, not a threshold crossing.

    An arrival happens at the start (no flow before it) or where the contact
    region changed (the pieces either side of the jump differ in region);
    a threshold jump has the same region on both sides.
    """
    e = res.events[i]
    before = [pc for pc in res.pieces if pc.j == e.j - 1 and pc.t1 == e.t]
    after = [pc for pc in res.pieces if pc.j == e.j and pc.t0 == e.t]
    if not before:
        return True
    if after:
        return (before[-1].side, before[-1].contact) != (after[0].side, after[0].contact)
    prev = res.events[i - 1] if i else None  # the run ended at the jump
    return (
        prev is not None and prev.kind in ("contact", "release") and prev.t == e.t and prev.x == e.x
    )


def _check_on_guards(res, state_at, tol_x: float, tol_f: float) -> None:
    """Assert every event of ``res`` is on its guard line; ``state_at(e, k, tau)``: its state, piece k, time tau."""
    p = res.params
    for i, e in enumerate(res.events):
        if e.kind == "jump" and _arrival(res, i):
            continue
        k = _piece_before(res, i)
        pc = res.pieces[k]
        x1, x2 = state_at(e, k, e.t - pc.t0)
        kv = p.k_c * x1 + p.b_c * x2
        if e.kind == "jump":
            assert res.law == "hybrid", (
                "disc law jumps are all arrivals: it has no threshold guards"
            )
            gamma = p.gamma2 if e.q == 1 else p.gamma1
            assert abs(kv - gamma) <= tol_f * max(1.0, abs(gamma)), (e, kv, gamma)
        elif k + 1 < len(res.pieces) and res.pieces[k + 1].side == pc.side:
            # unilateral: contact lost (or regained) on the line k_c x1 + b_c x2 = 0, with x1 > 0
            assert res.contact == "unilateral"
            assert abs(kv) <= tol_x * max(1.0, abs(p.k_c * x1) + abs(p.b_c * x2)), (e, kv)
        else:
            assert abs(x1) <= tol_x, (e, x1)


@pytest.mark.parametrize("sc", SCENARIOS, ids=_id)
def test_exact_events_lie_on_their_guards(sc):
    """Re-evaluated from each piece's start by the closed form, every event is on its guard."""
    ex = runs(sc)[0]
    _check_on_guards(
        ex, lambda e, k, tau: flow_state(ex.pieces[k].flow, *ex.pieces[k].x0, tau), 1e-12, 1e-9
    )


def _expm_state(f: Flow, x0, tau: float) -> tuple[float, float]:
    """x(tau) of x' = A x + b by the matrix exponential of the augmented system."""
    M = np.zeros((3, 3))
    M[:2, :2] = [[0.0, 1.0], [-f.k, -f.d]]
    M[1, 2] = f.u
    x = expm(M * tau) @ np.array([x0[0], x0[1], 1.0])
    return float(x[0]), float(x[1])


@pytest.mark.parametrize("sc", SCENARIOS[::5], ids=_id)
def test_exact_events_on_guards_by_expm(sc):
    """The same check with an independent integrator of each piece (scipy.linalg.expm)."""
    ex = runs(sc)[0]
    _check_on_guards(
        ex, lambda e, k, tau: _expm_state(ex.pieces[k].flow, ex.pieces[k].x0, tau), 1e-10, 1e-9
    )


@pytest.mark.parametrize("sc", SCENARIOS, ids=_id)
def test_ivp_events_lie_on_their_guards(sc):
    """solve_ivp's located event states are on the guards; re-integrated exactly, to the solver tolerance."""
    iv = runs(sc)[1]
    _check_on_guards(iv, lambda e, k, tau: e.x, 1e-12, 1e-9)
    _check_on_guards(
        iv, lambda e, k, tau: flow_state(iv.pieces[k].flow, *iv.pieces[k].x0, tau), 1e-7, 1e-7
    )


def test_threshold_jumps_are_checked():
    """The on-guard test does meet jumps on the threshold lines gamma2 and gamma1, and arrivals in D."""
    n_thr = n_arr = 0
    for sc in SCENARIOS:
        ex = runs(sc)[0]
        for i, e in enumerate(ex.events):
            if e.kind == "jump" and ex.law == "hybrid":
                n_arr += _arrival(ex, i)
                n_thr += not _arrival(ex, i)
    assert n_thr >= 20 and n_arr >= 10


# ---------------------------------------------------------------------------
# grazing: a guard crossed and crossed back inside one solver step

# Starts just beyond a no-bounce frontier of the Table I sweep (benchmarks/run.py,
# sweep.ivp_subset; design with k_f of the row, k_p 2, k_d 0.5), where the event
# that decides the bounce is a shallow crossing: the release x1 = 0 (disc) or the
# switch back to kappa_P at f_c = gamma1 (hybrid). Continued on its piece's flow,
# the guard is crossed back within one solver step, so a sign test at the step
# ends alone (solve_ivp's events) reports no event and no bounce.
GRAZES = [
    (50.0, 8.0, "disc", -1.9),
    (10.0, 40.0, "disc", -41.11690256787672),
    (20.0, 20.0, "hybrid", -8.438192747817586),
    (20.0, 20.0, "disc", -9.304357086597893),
    (100.0, 4.0, "disc", -0.620682637546905),
    (200.0, 2.0, "hybrid", -0.21203801557450475),
    (500.0, 0.8, "disc", -0.05305753324880169),
]


@functools.cache
def graze_runs(k_c: float, k_f: float, law: str, x1_0: float):
    d = design(Config(Environment(k_c, 0.3), Setpoint(5.0), ControllerSpec(k_f=k_f)))
    assert d.ok
    return tuple(
        simulate(d.loop_params(), (x1_0, 0.0), 0, law=law, t_max=10.0, method=m)
        for m in ("exact", "ivp")
    )


def _deciding(res) -> tuple[int, tuple[float, float, float]]:
    """(index, guard line n1, n2, o) of the event a graze case turns on: the first release, or jump back to q = 0."""
    p = res.params
    if res.law == "disc":
        return next(i for i, e in enumerate(res.events) if e.kind == "release"), (-1.0, 0.0, 0.0)
    return next(i for i, e in enumerate(res.events) if e.kind == "jump" and e.q == 0), (
        -p.k_c,
        -p.b_c,
        p.gamma1,
    )


@pytest.mark.parametrize("case", GRAZES, ids=lambda c: f"kc{c[0]:g}-{c[2]}-{c[3]:.6g}")
def test_grazing_cases_graze(case):
    """The cases are what they claim: the deciding crossing is undone within one solver step (max_step)."""
    ex = graze_runs(*case)[0]
    i, line = _deciding(ex)
    pc = ex.pieces[_piece_before(ex, i)]
    T, step = pc.t1 - pc.t0, MAX_STEP * pc.flow.time_scale
    roots = [
        r for r in all_roots(pc.flow, *pc.x0, *line, T + step) if r > 0.5 * T
    ]  # not the start on the line
    assert abs(roots[0] - T) <= 1e-9 * T
    assert len(roots) >= 2 and roots[1] - T < step, (roots, T, step)


@pytest.mark.parametrize("case", GRAZES, ids=lambda c: f"kc{c[0]:g}-{c[2]}-{c[3]:.6g}")
def test_grazing_exact_matches_ivp(case):
    """On a shallow re-crossing inside one step both methods see the same bounce and the same events."""
    ex, iv = graze_runs(*case)
    assert ex.metrics.bounced
    for key in ("bounced", "bounces", "jumps", "termination", "final_q"):
        assert getattr(ex.metrics, key) == getattr(iv.metrics, key), key
    assert [(e.kind, e.q, e.j) for e in ex.events] == [(e.kind, e.q, e.j) for e in iv.events]
    for a, b in zip(ex.events, iv.events):
        assert abs(a.t - b.t) <= 1e-6, (a, b)
        assert np.allclose(a.x, b.x, rtol=1e-6, atol=1e-6), (a, b)


@settings(max_examples=25, deadline=None)
@given(depth=st.floats(1e-7, 1e-2), lead=st.floats(1.5, 8.0))
def test_ivp_finds_a_dip_below_the_surface(depth, lead):
    """In contact under kappa_F (disc law), x1 dips to -depth and comes back: both methods release there.

    The start is the state ``lead`` half-widths of the dip before its bottom
    (-depth, 0), by the closed form run backwards; a dip of depth 1e-7 mm lasts
    microseconds, far less than a solver step.
    """
    p = designed(10.0).loop_params()
    f = piece_flow(kappa_F(p), KelvinVoigt(p.k_c, p.b_c), contact=True)
    half = np.sqrt(2.0 * depth / (f.u - f.k * -depth))  # x1'' = u - k x1 at the bottom
    tau = lead * half
    assume(tau < 0.5 * f.time_scale)
    x0 = flow_state(f, -depth, 0.0, -tau)
    assume(x0[0] > 0.0)
    ex, iv = (simulate(p, x0, 1, law="disc", t_max=2.0 * tau, method=m) for m in ("exact", "ivp"))
    assert [e.kind for e in ex.events][:2] == ["release", "jump"]
    assert [(e.kind, e.q, e.j) for e in ex.events] == [(e.kind, e.q, e.j) for e in iv.events]
    for a, b in zip(ex.events, iv.events):
        assert abs(a.t - b.t) <= 1e-6 * max(1.0, tau) + 1e-3 * half, (a, b, half)
    assert ex.metrics.bounced == iv.metrics.bounced


# ---------------------------------------------------------------------------
# the semantics of D


@pytest.mark.parametrize("method", ["exact", "ivp"])
@pytest.mark.parametrize("x0", [(-20.0, 0.0), (-0.5, 10.0)])
def test_impact_inside_D_jumps_at_the_impact_instant(method, x0):
    """f_c jumps from 0 to b_c x2 at x1 = 0: with b_c x2 >= gamma2 the switch to kappa_F is at impact.

    A simulator that only watched sign changes of f_c - gamma2 would keep
    kappa_P in contact instead.
    """
    d = designed(10.0)
    p = d.loop_params()
    r = simulate(p, x0, 0, t_max=3.0, method=method)
    contact, jump = r.events[0], r.events[1]
    assert contact.kind == "contact" and jump.kind == "jump"
    assert p.b_c * contact.x[1] >= p.gamma2
    assert jump.t == contact.t and jump.x == contact.x and jump.q == 1 and jump.j == 1
    assert r.metrics.impact_velocity > d.x2_star  # outside the certified set, yet:
    assert not any(pc.q == 0 and pc.contact for pc in r.pieces)
    assert not r.metrics.bounced and r.metrics.jumps == 1


@pytest.mark.parametrize("method", ["exact", "ivp"])
@pytest.mark.parametrize("k_c", list(ENVS))
def test_start_inside_D_jumps_at_once(method, k_c):
    p = designed(k_c).loop_params()
    for name, q_new in (("inside D", 1), ("q1 free", 0), ("q1 below gamma1", 0)):
        x0, q0 = start(p, name)
        r = simulate(p, x0, q0, t_max=0.5, method=method)
        e = r.events[0]
        assert (e.kind, e.t, e.j, e.q, e.x) == ("jump", 0.0, 1, q_new, x0), name
        assert r.arc.t[np.argmax(r.arc.j == 1)] == 0.0


@pytest.mark.parametrize("k_c", [1.0, 10.0, 100.0])
@pytest.mark.parametrize("law", LAWS)
def test_long_run_converges_to_force_equilibrium(k_c, law):
    """Lemma 5.1: under kappa_F in contact the state tends to (x1_F, 0).

    (k_c = 500 with k_f = 0.8 decays as e^{-0.12 t}: 1e-9 needs t > 100 s.)
    """
    p = designed(k_c).loop_params()
    r = simulate(p, (-1.0, 0.0), 0, law=law, t_max=100.0)
    assert r.termination == "t_max" and r.metrics.final_q == 1
    assert abs(r.metrics.final_state[0] - p.x1_F) <= 1e-9
    assert abs(r.metrics.final_state[1]) <= 1e-9
    assert abs(r.metrics.final_force - p.f_c_d) <= 1e-9 * p.f_c_d
    assert r.metrics.settling_time is not None and r.metrics.settling_time < 100.0


# ---------------------------------------------------------------------------
# chattering and failures as data


def chattering_params():
    """A deliberately bad design for the threshold law (no hysteresis): gamma2 = 7 N > f_c_d = 5 N.

    On the line f_c = gamma2, kappa_P (x1_d = 10 mm: it pushes towards
    f_c = k_c k_p x1_d / (k_p + k_c) = 16.7 N) drives f_c up, and kappa_F
    drives f_c down towards f_c_d. Each vector field points into the other
    mode's jump set, so the solution jumps q 0 -> 1 -> 0 -> ... at a single
    instant: a Zeno solution, which must end the run as ``j_max``.
    """
    return dataclasses.replace(design(default_config()).loop_params(), gamma2=7.0, x1_d=10.0)


@pytest.mark.parametrize("method", ["exact", "ivp"])
@pytest.mark.parametrize("contact", CONTACTS)
def test_chattering_hits_j_max(method, contact):
    p = chattering_params()
    r = simulate(
        p, (-1.0, 0.0), 0, law="threshold", contact=contact, t_max=5.0, j_max=50, method=method
    )
    m = r.metrics
    assert r.termination == "j_max" and m.jumps == 50
    assert "Zeno" in r.message and "j_max = 50" in r.message
    jumps = [e for e in r.events if e.kind == "jump"]
    assert len(jumps) == 50 and [e.j for e in jumps] == list(range(1, 51))
    assert [e.q for e in jumps] == [1, 0] * 25
    t_star = jumps[-1].t
    assert t_star < 1.0  # stopped at the chattering instant, not run on to t_max
    assert all(abs(e.t - t_star) <= 1e-9 for e in jumps[2:])  # all at one instant
    f_c = p.k_c * m.final_state[0] + p.b_c * m.final_state[1]
    assert abs(f_c - p.gamma2) <= 1e-9 * p.gamma2  # still on the threshold line


def test_chattering_instant_agrees():
    p = chattering_params()
    a, b = (
        simulate(p, (-1.0, 0.0), 0, law="threshold", t_max=5.0, j_max=20, method=m)
        for m in ("exact", "ivp")
    )
    assert [e.kind for e in a.events] == [e.kind for e in b.events]
    assert abs(a.events[-1].t - b.events[-1].t) <= 1e-6


def test_hysteresis_does_not_chatter():
    """Same gains with the hybrid law (gamma1 < gamma2): no Zeno."""
    r = simulate(chattering_params(), (-1.0, 0.0), 0, law="hybrid", t_max=5.0, j_max=50)
    assert r.termination == "t_max" and r.metrics.jumps < 50


def test_enters_at_once():
    """On a guard line the direction of the flow decides, not the sign of a rounded value."""
    f = Flow(4.0, 1.0, 2.0)
    up, down = Guard(1.0, 0.0, 0.0, "contact"), Guard(-1.0, 0.0, 0.0, "release")
    assert enters_at_once(f, 0.0, 1.0, up) and not enters_at_once(f, 0.0, 1.0, down)
    # tangent (x2 = 0): the acceleration u - k x1 = 2 > 0 decides
    assert enters_at_once(f, 0.0, 0.0, up) and not enters_at_once(f, 0.0, 0.0, down)


def test_settled_stop_agrees():
    """The early stop inside {V_F <= r_max} (checked at event points) ends both runs at the switch to kappa_F."""
    d = designed(10.0)
    p = d.loop_params()
    stop = StopInside(d.P_f, p.x1_F, d.r_max * (1.0 - 1e-9))
    a, b = (simulate(p, (-1.0, 0.0), 0, t_max=T_MAX, stop=stop, method=m) for m in ("exact", "ivp"))
    assert a.termination == b.termination == "settled"
    assert "certified set" in a.message
    assert a.events[-1].kind == "jump" and abs(a.arc.t[-1] - a.events[-1].t) == 0.0
    assert abs(a.arc.t[-1] - b.arc.t[-1]) <= 1e-6


def test_unknown_method():
    with pytest.raises(ValueError, match="unknown method"):
        simulate(designed(10.0).loop_params(), method="euler")


# ---------------------------------------------------------------------------
# determinism


@pytest.mark.parametrize("method", ["exact", "ivp"])
def test_same_input_same_result(method):
    p = designed(100.0).loop_params()
    a, b = (
        simulate(p, (0.2, 0.0), 0, contact="unilateral", t_max=T_MAX, method=method)
        for _ in range(2)
    )
    assert a.to_dict() == b.to_dict()
    for f in ("t", "j", "x", "q", "dense_t", "dense_x", "dense_f_c"):
        assert np.array_equal(getattr(a.arc, f), getattr(b.arc, f)), f
    assert len(a.arc.dense_t) > 0


# ---------------------------------------------------------------------------
# the design's promise: a certified start does not bounce (method.md §6)


def free_flight_impact(p, dist: float) -> float:
    """Impact velocity (mm/s) of the kappa_P free flight from rest at (-dist, 0), in closed form."""
    f = piece_flow(kappa_P(p), KelvinVoigt(p.k_c, p.b_c), contact=False)
    t = first_up_root(f, -dist, 0.0, Guard(1.0, 0.0, 0.0, "contact"), 1e4)
    return 0.0 if t is None else flow_state(f, -dist, 0.0, t)[1]


def certified_distance(p, x2_star: float) -> float:
    """The d whose free flight from (-d, 0) reaches x1 = 0 at exactly x2* (root finding)."""
    hi = 1.0
    while free_flight_impact(p, hi) < x2_star:
        hi *= 2.0
    return brentq(
        lambda s: free_flight_impact(p, s) - x2_star,
        0.0,
        hi,
        xtol=1e-15,
        rtol=4 * np.finfo(float).eps,
    )


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    k_c=st.floats(0.5, 1000.0),
    b_c=st.floats(0.05, 5.0),
    contact=st.sampled_from(CONTACTS),
)
def test_certified_start_does_not_bounce(k_c, b_c, contact):
    d = design(Config(Environment(k_c, b_c), Setpoint(5.0)))
    assume(d.ok)
    p = d.loop_params()
    dist = certified_distance(p, d.x2_star)
    r = simulate(p, (-dist, 0.0), 0, law="hybrid", contact=contact, t_max=30.0, dense=False)
    m = r.metrics
    assert m.impact_velocity is not None and m.impact_velocity <= d.x2_star * (1.0 + 1e-9)
    assert not m.bounced, (k_c, b_c, dist, r.events)
    assert m.final_q == 1 and m.jumps == 1


def test_a_contact_model_without_closed_form_routes_to_ivp(monkeypatch):
    """A non-affine contact model has no closed form: simulate() runs it on the ivp method."""
    import hybridforce.core.contact as contact

    class Curved(contact.KelvinVoigt):
        name = "curved-test"
        is_affine = False

    monkeypatch.setitem(contact.CONTACT_MODELS, Curved.name, Curved)
    p = design(default_config()).loop_params()
    r = simulate(p, (-1.0, 0.0), 0, contact=Curved.name, t_max=2.0, dense=False)
    assert r.method == "ivp" and r.contact == Curved.name
    ref = simulate(p, (-1.0, 0.0), 0, t_max=2.0, dense=False)
    assert [e.kind for e in r.events] == [e.kind for e in ref.events]


def test_a_settling_time_needs_a_tenth_of_the_run_after_it():
    """Hunt-Crossley contact, 60 s: the force enters the band at ~60 s, so it has not settled."""
    from hybridforce.simulation.results import credible_settling

    assert credible_settling(None, 10.0) == (None, None)
    assert credible_settling(5.0, 10.0) == (5.0, None)
    assert credible_settling(9.5, 10.0) == (None, 9.5)
    assert credible_settling(9.0, 10.0) == (9.0, None)  # exactly a tenth left counts
    d = design(default_config())
    r = simulate(d.loop_params(), (-1.0, 0.0), t_max=60.0, contact="hunt-crossley", dense=False)
    m = r.metrics
    assert m.settling_time is None and m.settled_late is not None and m.settled_late > 54.0
    assert r.to_dict()["settling_time"] is None
    ok = simulate(d.loop_params(), (-1.0, 0.0), t_max=10.0, dense=False).metrics
    assert ok.settling_time is not None and ok.settled_late is None
