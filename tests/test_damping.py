"""Damping injection k_v in kappa_F: Section V generalised, and every method runs it.

kappa_F = f_c + k_f (f_c^d - f_c) - k_v x2 closes m x1'' + (k_f b_c + k_v) x1' + k_f k_c x1
= k_f f_c^d in contact: the same set-point, zeta_F = (k_f b_c + k_v)/(2 sqrt(k_f k_c m)).
The promises tested: Q_f is what Lemma 5.1's derivative gives for that loop, the design's
certificate holds (certified starts and impacts do not bounce), the methods agree, and
k_v = 0 is the paper's design to the bit.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hybridforce.config.load import config_from_mapping
from hybridforce.core.model import kappa_F
from hybridforce.core.robot import Robot
from hybridforce.simulation.batch import run_batch
from hybridforce.simulation.driver import simulate
from hybridforce.simulation.robot_loop import run_robot
from hybridforce.synthesis.design import design
from hybridforce.synthesis.lyapunov import force_loop_matrix, k_f_interval, q_matrix


def _design(k_c=500.0, b_c=0.3, f_c_d=5.0, k_v=20.0, **controller):
    return design(
        config_from_mapping(
            {
                "environment": {"k_c": k_c, "b_c": b_c},
                "setpoint": {"f_c_d": f_c_d},
                "controller": {"k_v": k_v, **controller},
            }
        )
    )


def test_k_v_zero_is_the_paper_design_to_the_bit():
    a = design(
        config_from_mapping({"environment": {"k_c": 10.0, "b_c": 0.3}, "setpoint": {"f_c_d": 5.0}})
    )
    b = _design(10.0, 0.3, 5.0, k_v=0.0)
    assert a.to_dict()["controller"] == b.to_dict()["controller"]
    assert np.array_equal(a.P_f, b.P_f) and np.array_equal(a.Q_f, b.Q_f)
    assert a.x2_star == b.x2_star and a.r_max == b.r_max


def test_kappa_F_subtracts_k_v_x2_and_keeps_the_set_point():
    d = _design(k_v=7.0)
    u = kappa_F(d.loop_params())
    assert u(0.0, 2.0, 3.0) == pytest.approx(3.0 + d.k_f * (5.0 - 3.0) - 7.0 * 2.0)
    # at rest on the set-point the input is f_c^d whatever k_v
    assert u(d.x1_F, 0.0, 5.0) == pytest.approx(5.0)


@settings(max_examples=60, deadline=None)
@given(
    k_c=st.floats(1.0, 1000.0),
    b_c=st.floats(0.01, 3.0),
    f_c_d=st.floats(0.5, 20.0),
    k_v=st.floats(0.0, 200.0),
    mass=st.sampled_from([1.0, 0.01, 0.002]),
)
def test_q_f_is_the_lyapunov_derivative_of_the_damped_loop(k_c, b_c, f_c_d, k_v, mass):
    """Q_f = -(A_F^T P_f + P_f A_F) with A_F's damping (k_f b_c + k_v)/m; a passing design has Q_f > 0."""
    d = design(
        config_from_mapping(
            {
                "environment": {"k_c": k_c, "b_c": b_c},
                "setpoint": {"f_c_d": f_c_d},
                "controller": {"k_v": k_v},
                "plant": {"mass": mass},
            }
        )
    )
    g, h = d.k_f / mass, k_v / mass
    A = force_loop_matrix(k_c, b_c, g, h)
    assert A[1, 1] == pytest.approx(-(d.k_f * b_c + k_v) / mass)
    Q = q_matrix(d.P_f, k_c, b_c, g, h)
    np.testing.assert_allclose(Q, d.Q_f, rtol=1e-12, atol=1e-12 * np.abs(Q).max())
    # V_F' = -z^T Q_f z along z' = A_F z, at random z
    rng = np.random.default_rng(0)
    for z in rng.normal(size=(5, 2)):
        vdot = 2.0 * z @ d.P_f @ (A @ z)
        assert vdot == pytest.approx(-z @ Q @ z, rel=1e-9, abs=1e-12 * (z @ z) * np.abs(Q).max())
    q_pd = bool(np.linalg.eigvalsh(Q)[0] > 0.0)
    passed = {c.name: c.passed for c in d.checks}
    assert passed["Q_f positive definite (Lemma 5.1, eq. (11))"] == q_pd
    if d.ok:
        assert q_pd


@settings(max_examples=40, deadline=None)
@given(
    P_rho=st.floats(0.001, 0.999),
    k_c=st.floats(1.0, 500.0),
    b_c=st.floats(0.05, 2.0),
    k_v=st.floats(0.0, 100.0),
)
def test_the_k_f_interval_is_exact_with_damping(P_rho, k_c, b_c, k_v):
    """Inside the interval Q_f > 0; just outside its ends it is not."""
    from hybridforce.synthesis.lyapunov import lyapunov_matrix

    P = lyapunov_matrix(P_rho, k_c, b_c)
    span = k_f_interval(P, k_c, b_c, k_v)
    if span is None:
        return
    lo, hi = span
    mid = 0.5 * (lo + hi) if math.isfinite(hi) else 2.0 * lo + 1.0
    assert np.linalg.eigvalsh(q_matrix(P, k_c, b_c, mid, k_v))[0] > 0.0
    if lo > 0.0:
        assert np.linalg.eigvalsh(q_matrix(P, k_c, b_c, lo * (1 - 1e-6), k_v))[0] <= 1e-9


@pytest.mark.parametrize("k_v", [0.0, 5.0, 20.0, 80.0])
def test_certified_starts_and_impacts_do_not_bounce(k_v):
    """very_stiff (k_c 500): starts from rest up to d_cert and impacts up to x2* land and settle."""
    d = _design(500.0, 0.3, 5.0, k_v=k_v, k_f=0.8)
    assert d.ok, [c.name for c in d.checks if not c.passed]
    p = d.loop_params()
    dc = d.certified.distance
    starts = [(-f * dc, 0.0) for f in (0.05, 0.5, 0.999)] + [
        (0.0, f * d.x2_star) for f in (0.0, 0.5, 1.0)
    ]
    for x0 in starts:
        r = simulate(p, x0, t_max=60.0, dense=False)
        assert not r.metrics.bounced, x0
        assert r.metrics.final_q == 1
        assert abs(r.metrics.final_force - 5.0) <= 0.02 * 5.0, (x0, r.metrics.final_force)


def test_damping_speeds_up_settling_on_a_stiff_surface():
    """The force loop's settling time falls as k_v rises (zeta_F from 0.006 to about 0.5)."""
    times = []
    for k_v in (0.0, 20.0):
        d = _design(500.0, 0.3, 5.0, k_v=k_v, k_f=0.8)
        r = simulate(d.loop_params(), (-0.5 * d.certified.distance, 0.0), t_max=60.0)
        times.append(r.metrics.settling_time)
    assert times[1] is not None and (times[0] is None or times[1] < 0.2 * times[0])


@pytest.mark.parametrize("k_v", [3.0, 40.0])
def test_exact_and_ivp_agree_with_damping(k_v):
    d = _design(100.0, 0.3, 5.0, k_v=k_v)
    p = d.loop_params()
    a = simulate(p, (-0.5, 0.0), t_max=5.0)
    b = simulate(p, (-0.5, 0.0), t_max=5.0, method="ivp")
    assert (a.metrics.bounced, a.metrics.jumps) == (b.metrics.bounced, b.metrics.jumps)
    assert b.metrics.final_force == pytest.approx(a.metrics.final_force, rel=1e-6)
    ta = [e.t for e in a.events]
    tb = [e.t for e in b.events]
    assert len(ta) == len(tb) and np.allclose(ta, tb, rtol=1e-7, atol=1e-9)


def test_the_batch_and_the_sampled_loop_take_k_v():
    """The batched engine equals the scalar run; the robot loop at a high rate approaches it."""
    d = _design(100.0, 0.3, 5.0, k_v=10.0)
    p = d.loop_params()
    x0 = np.array([(-0.05, 0.0), (-0.2, 0.0), (0.0, 0.5 * d.x2_star)])
    b = run_batch(p, x0, 0, law="hybrid", t_max=5.0)
    for i, s in enumerate(x0):
        r = simulate(p, tuple(s), t_max=5.0, dense=False)
        assert b.final_x[i][0] == pytest.approx(r.metrics.final_state[0], rel=1e-9, abs=1e-12)
        assert bool(b.bounced[i]) == r.metrics.bounced
    fast = run_robot(p, Robot(rate=20000.0), (-0.2, 0.0), t_max=5.0, record=False)
    exact = simulate(p, (-0.2, 0.0), t_max=5.0, dense=False).metrics
    assert fast.bounced == exact.bounced
    assert fast.final_force == pytest.approx(exact.final_force, rel=1e-3)
