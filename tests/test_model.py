"""Tests of the affine pieces of H_cl (:mod:`hybridforce.core.model`) and their closed-form flow."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy.linalg import expm

from hybridforce.config.model import default_config
from hybridforce.core.closed_form import flow_state, flow_states
from hybridforce.core.contact import contact_model, piece_flow
from hybridforce.core.laws import switching_law
from hybridforce.core.model import Flow, Guard, cs, kappa_F, kappa_P
from hybridforce.synthesis.design import design


def controllers(p):
    return kappa_P(p), kappa_F(p)


X0 = (0.7, -1.3)
TIMES = (0.0, 1e-9, 0.01, 0.3, 1.0, 2.5, 7.0)


def expm_state(f: Flow, x0, t: float) -> np.ndarray:
    """x(t) of x' = [[0, 1], [-k, -d]] x + (0, u) by the matrix exponential of the augmented system."""
    M = np.array([[0.0, 1.0, 0.0], [-f.k, -f.d, f.u], [0.0, 0.0, 0.0]])
    return (expm(M * t) @ np.array([x0[0], x0[1], 1.0]))[:2]


def textbook(f: Flow, x0, t: float) -> np.ndarray:
    """The second-order formulas with y = x1 - u/k: e^{-zeta w t}(...) for each damping case."""
    y0, v0 = x0[0] - f.u / f.k, x0[1]
    h, s = 0.5 * f.d, f.s
    if s < 0:
        w = math.sqrt(-s)
        y = math.exp(-h * t) * (y0 * math.cos(w * t) + (v0 + h * y0) / w * math.sin(w * t))
        v = math.exp(-h * t) * (v0 * math.cos(w * t) - (h * v0 + f.k * y0) / w * math.sin(w * t))
    elif s > 0:
        r1, r2 = -h + math.sqrt(s), -h - math.sqrt(s)
        c1 = (v0 - r2 * y0) / (r1 - r2)
        c2 = y0 - c1
        y = c1 * math.exp(r1 * t) + c2 * math.exp(r2 * t)
        v = c1 * r1 * math.exp(r1 * t) + c2 * r2 * math.exp(r2 * t)
    else:
        a = v0 + h * y0
        y = (y0 + a * t) * math.exp(-h * t)
        v = (a - h * (y0 + a * t)) * math.exp(-h * t)
    return np.array([y + f.u / f.k, v])


def near_critical(k: float, s: float) -> Flow:
    """A flow with d^2/4 - k = s (up to rounding of d)."""
    return Flow(k, 2.0 * math.sqrt(k + s), 3.0)


CASES = {
    "underdamped": Flow(4.0, 1.0, 3.0),
    "overdamped": Flow(4.0, 10.0, 3.0),
    "critical": Flow(4.0, 4.0, 3.0),
    "stiff overdamped (kc = 1, q = 1)": Flow(430.0, 129.0, 2150.0),
    "lightly damped (kc = 500, q = 1)": Flow(400.0, 0.24, 4.0),
}


@pytest.mark.parametrize("name", list(CASES))
def test_flow_matches_expm_and_textbook(name):
    f = CASES[name]
    for t in TIMES:
        x = np.array(flow_state(f, *X0, t))
        scale = max(1.0, np.abs(x).max())
        assert np.allclose(x, expm_state(f, X0, t), rtol=0, atol=1e-12 * scale), (t, x)
        assert np.allclose(x, textbook(f, X0, t), rtol=0, atol=1e-12 * scale), (t, x)


@pytest.mark.parametrize("s", [1e-12, -1e-12])
def test_near_critical_damping_has_no_cancellation(s):
    """At d^2/4 - k = +-1e-12 the closed form stays within rounding of the critical one.

    The textbook overdamped formula divides by r1 - r2 = 2 sqrt(s) = 2e-6 and
    is off by ~2e-10 there; Flow's C/S form stays within ~4e-15 of expm.
    """
    f = near_critical(4.0, s)
    assert f.s != 0.0 and math.copysign(1.0, f.s) == math.copysign(1.0, s) and abs(f.s) < 1e-11
    crit = Flow(4.0, 4.0, 3.0)
    for t in TIMES:
        x = np.array(flow_state(f, *X0, t))
        assert np.allclose(x, expm_state(f, X0, t), rtol=0, atol=1e-13), t
        # moving s by 1e-12 moves x by O(|s| t^2 e^{-2t}): far below 1e-11
        assert np.allclose(x, textbook(crit, X0, t), rtol=0, atol=1e-11), t


def test_constant_acceleration_piece():
    """q = 1 out of contact: x2' = k_f f_c_d, no stiffness, no damping."""
    f = Flow(0.0, 0.0, 200.0)
    for t in TIMES:
        assert np.allclose(
            flow_state(f, *X0, t),
            (X0[0] + X0[1] * t + 100.0 * t * t, X0[1] + 200.0 * t),
            rtol=1e-15,
            atol=1e-15,
        )
        assert np.allclose(flow_state(f, *X0, t), expm_state(f, X0, t), rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize(
    "f",
    [*CASES.values(), near_critical(4.0, 1e-12), near_critical(4.0, -1e-12), Flow(0.0, 0.0, 2.0)],
)
def test_vectorised_flow_matches_scalar_without_overflow(f):
    t = np.array([0.0, 1e-6, 0.1, 1.0, 10.0, 100.0, 1e3])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        xs = flow_states(f, *X0, t)
        ec, es = cs(f, 1e4)
    assert np.isfinite(ec) and np.isfinite(es)
    for ti, x in zip(t, xs):
        assert np.allclose(x, flow_state(f, *X0, ti), rtol=1e-13, atol=1e-14), ti


# ---------------------------------------------------------------------------
# pieces, contact models, laws


@pytest.fixture(scope="module")
def params():
    return design(default_config()).loop_params()


@pytest.mark.parametrize("name", ["kelvin-voigt", "unilateral"])
def test_piece_flow_is_the_plant(params, name):
    """x2' of each piece equals kappa(x, f_c, q) - f_c (eq. (4) with (5)-(7)) in its region."""
    model = contact_model(name, params.k_c, params.b_c)
    rng = np.random.default_rng(0)
    for q, ctrl in enumerate(controllers(params)):
        for contact in (False, True):
            f = piece_flow(ctrl, model, contact)
            for x1, x2 in rng.normal(size=(20, 2)):
                fc = model.force(x1, x2, contact)
                assert math.isclose(
                    -f.k * x1 - f.d * x2 + f.u, ctrl(x1, x2, fc) - fc, rel_tol=1e-12, abs_tol=1e-12
                ), (q, contact)


def test_section_v_pieces(params):
    """The four pieces of method.md §1."""
    p = params
    model = contact_model("kelvin-voigt", p.k_c, p.b_c)
    kP, kF = controllers(p)
    assert piece_flow(kP, model, False) == Flow(p.k_p, p.k_d, p.k_p * p.x1_d)
    assert piece_flow(kP, model, True) == Flow(p.k_p + p.k_c, p.k_d + p.b_c, p.k_p * p.x1_d)
    f = piece_flow(kF, model, True)
    assert (
        math.isclose(f.k, p.k_f * p.k_c)
        and math.isclose(f.d, p.k_f * p.b_c)
        and math.isclose(f.u, p.k_f * p.f_c_d)
    )
    assert math.isclose(f.x1_eq, p.x1_F)
    assert piece_flow(kF, model, False) == Flow(0.0, 0.0, p.k_f * p.f_c_d)


def test_contact_models(params):
    kv = contact_model("kelvin-voigt", 10.0, 0.3)
    un = contact_model("unilateral", 10.0, 0.3)
    assert kv.measured_force(0.1, -10.0) == pytest.approx(-2.0)  # Kelvin-Voigt pulls
    assert un.measured_force(0.1, -10.0) == 0.0
    assert kv.classify(0.0, 0.0, 1.0) == (True, True) and kv.classify(0.0, 0.0, -1.0) == (
        False,
        False,
    )
    assert un.classify(0.1, -10.0, 0.0) == (True, False)
    for m in (kv, un):
        for side, contact in {m.classify(x1, x2, 0.0) for x1, x2 in [(-1, 0), (1, 0), (0.1, -10)]}:
            assert all(
                isinstance(g, Guard) and g.kind in ("contact", "release", "side")
                for g in m.guards(side, contact)
            )
    with pytest.raises(ValueError, match="unknown contact model"):
        contact_model("rigid", 1.0, 1.0)


def test_switching_laws(params):
    p = params
    hy, disc, thr = (switching_law(n, p) for n in ("hybrid", "disc", "threshold"))
    assert (
        hy.settle(0, 0, 0, p.gamma2, True) == 1
        and hy.settle(0, 0, 0, 0.5 * (p.gamma1 + p.gamma2), True) == 0
    )
    assert (
        hy.settle(1, 0, 0, p.gamma1, True) == 0
        and hy.settle(1, 0, 0, 0.5 * (p.gamma1 + p.gamma2), True) == 1
    )
    assert disc.settle(0, 0, 0, 0.0, True) == 1 and disc.settle(1, 0, 0, 9.0, False) == 0
    assert (
        thr.settle(1, 0, 0, p.gamma2, True) == 1
        and thr.settle(1, 0, 0, p.gamma2 * (1 - 1e-12), True) == 0
    )
    model = contact_model("kelvin-voigt", p.k_c, p.b_c)
    assert hy.guards(0, False, False, model) == []
    (g,) = hy.guards(0, True, True, model)
    assert g.value(p.gamma2 / p.k_c, 0.0) == pytest.approx(0.0, abs=1e-15) and g.q == 1
    with pytest.raises(ValueError, match="unknown switching law"):
        switching_law("bang-bang", p)
