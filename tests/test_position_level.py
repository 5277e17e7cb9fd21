"""V_P, the position loop's free-flight energy, and its certified level c_P (docs/method.md, section 6)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hybridforce.config.model import default_config
from hybridforce.simulation.driver import simulate
from hybridforce.synthesis.certify import position_level, position_lyapunov_value, start_outside
from hybridforce.synthesis.design import design

D = design(default_config())
P = D.loop_params()
C_P = position_level(P, D.x2_star)


def _inside(theta: float, s: float) -> tuple[float, float]:
    """A point of {V_P <= c_P}: polar coordinates on the ellipse centred at (x1_d, 0)."""
    a1, a2 = math.sqrt(2 * C_P / P.k_p), math.sqrt(2 * C_P / P.mass)
    return P.x1_d + s * a1 * math.cos(theta), s * a2 * math.sin(theta)


def test_level_is_V_P_at_the_fastest_certified_impact():
    assert C_P == pytest.approx(0.5 * D.x2_star**2 + 0.5 * P.k_p * P.x1_d**2, rel=1e-15)
    assert position_lyapunov_value(P, 0.0, D.x2_star) == C_P
    assert position_lyapunov_value(P, 0.0, -D.x2_star) == C_P
    # its left end on the x1 axis, as docs/method.md quotes it
    assert P.x1_d - math.sqrt(2 * C_P / P.k_p) == pytest.approx(-1.906, abs=5e-4)


@settings(max_examples=60, deadline=None)
@given(st.floats(0.0, 2 * math.pi), st.floats(0.0, 0.999))
def test_every_start_inside_the_level_set_left_of_the_surface_is_in_K0(theta, s):
    x1, x2 = _inside(theta, s)
    if not x1 < 0.0:
        return
    assert start_outside(D, (x1, x2), 0, "hybrid") is None
    r = simulate(P, (x1, x2), 0, t_max=10.0)
    assert not r.metrics.bounced
    assert 0.0 <= r.metrics.impact_velocity <= D.x2_star * (1 + 1e-9)


@settings(max_examples=30, deadline=None)
@given(st.floats(0.0, 2 * math.pi), st.floats(0.05, 0.999))
def test_V_P_does_not_grow_along_the_free_flight(theta, s):
    x1, x2 = _inside(theta, s)
    if not x1 < -1e-3:
        return
    r = simulate(P, (x1, x2), 0, t_max=10.0)
    x = r.arc.dense_x
    free = np.cumprod(x[:, 0] < 0.0).astype(bool)  # up to the first contact
    v = position_lyapunov_value(P, x[free, 0], x[free, 1])
    assert np.all(np.diff(v) <= 1e-9 * C_P)


def test_a_larger_level_holds_starts_that_hit_too_fast():
    # just left of the surface at a speed above x2*: V_P is just above c_P, and K0 refuses it
    x = (-1e-6, D.x2_star * 1.01)
    assert position_lyapunov_value(P, *x) > C_P
    assert start_outside(D, x, 0, "hybrid") is not None


@pytest.mark.parametrize(
    "change",
    [
        {"k_p": 0.0},
        {"k_p": -1.0},
        {"k_d": -0.1},
        {"x1_d": 0.0},
        {"x1_d": -1.0},
        {"u_max": 50.0},
    ],
)
def test_no_level_where_the_argument_fails(change):
    assert position_level(dataclasses.replace(P, **change), D.x2_star) is None


@pytest.mark.parametrize("x2_star", [0.0, -1.0, math.nan, math.inf, None])
def test_no_level_without_a_positive_x2_star(x2_star):
    assert position_level(P, x2_star) is None


def test_mass_enters_the_kinetic_term():
    heavy = dataclasses.replace(P, mass=0.002)
    assert position_lyapunov_value(heavy, 0.0, 3.0) == pytest.approx(
        0.5 * 0.002 * 9.0 + 0.5 * P.k_p * P.x1_d**2
    )
