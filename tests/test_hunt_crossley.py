"""The Hunt-Crossley contact model: f_c = max(0, k x1^n (1 + 1.5 alpha x2)), on physics.

Never a pull; a free impact's coefficient of restitution e ~ 1 - alpha v;
with n = 1 and no damping it is the linear spring clamped at zero (the
``unilateral`` model with b_c = 0); and a run through ``simulate`` agrees
with an independent ``solve_ivp`` integration (:func:`test_saturation.reference_run`).
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_saturation import reference_run

from hybridforce.config.model import default_config
from hybridforce.core.contact import (
    CONTACT_MODELS,
    ForceGuard,
    HuntCrossley,
    contact_model,
    matched_k,
)
from hybridforce.core.model import LoopParams
from hybridforce.simulation.driver import simulate, verdict
from hybridforce.simulation.exact import run_exact
from hybridforce.synthesis.design import design


@pytest.fixture(scope="module")
def p0():
    """The worked example: k_c 10, b_c 0.3, f_c_d 5."""
    return design(default_config()).loop_params()


def _hc(p, **kw):
    return HuntCrossley.matched(p.k_c, p.b_c, p.x1_F, **kw)


# ---------------------------------------------------------------------------
# The force law


@settings(max_examples=200, deadline=None)
@given(
    x1=st.floats(-1e3, 1e3),
    x2=st.floats(-1e5, 1e5),
    k=st.floats(1e-3, 1e4),
    n=st.floats(1.0, 3.0),
    alpha=st.floats(0.0, 1e-1),
)
def test_never_a_tensile_force(x1, x2, k, n, alpha):
    """f_c >= 0 everywhere, in either region, scalar and vectorised; 0 off the surface."""
    hc = HuntCrossley(10.0, 0.3, k=k, n=n, alpha=alpha)
    for contact in (True, False):
        assert hc.force(x1, x2, contact) >= 0.0
    assert hc.measured_force(x1, x2) >= 0.0
    arr = hc.force_array(
        np.array([x1, -abs(x1) - 1.0]), np.array([x2, x2]), np.array([x1 >= 0, False])
    )
    assert np.all(arr >= 0.0) and arr[1] == 0.0
    if x1 < 0.0:
        assert hc.measured_force(x1, x2) == 0.0
    # where the region says "contact", the law is k x1^n (1 + 1.5 alpha x2) itself, unclamped
    side, contact = hc.classify(x1, x2, 0.0)
    if contact:
        want = k * max(x1, 0.0) ** n * (1.0 + 1.5 * alpha * x2)
        assert hc.active_force(x1, x2) == pytest.approx(want, rel=1e-12, abs=1e-300)


def test_force_is_continuous_at_impact_and_at_release():
    """No jump in f_c at x1 = 0 (the damping vanishes there), none on the release line."""
    hc = HuntCrossley(10.0, 0.3, k=14.0, n=1.5, alpha=2e-4)
    assert hc.force(0.0, 500.0, True) == 0.0
    assert hc.force(0.3, -1.0 / (1.5 * 2e-4), True) == 0.0
    assert hc.lam == pytest.approx(1.5 * 2e-4 * 14.0)


def test_matched_k_gives_the_kelvin_voigt_spring_force_at_x1_F():
    for n in (1.0, 1.5, 2.3):
        k = matched_k(10.0, 0.5, n)
        assert k * 0.5**n == pytest.approx(10.0 * 0.5, rel=1e-14)
    hc = HuntCrossley.matched(10.0, 0.3, 0.5)
    assert hc.force(0.5, 0.0, True) == pytest.approx(5.0, rel=1e-14)


@settings(max_examples=100, deadline=None)
@given(x1=st.floats(1e-3, 10.0), x2=st.floats(-3000.0, 3000.0), n=st.floats(1.0, 2.5))
def test_force_gradient_and_force_guard(x1, x2, n):
    """The gradient (used for g' = grad g . x') is the force's, and a force threshold is a ForceGuard."""
    hc = HuntCrossley(10.0, 0.3, k=14.0, n=n, alpha=2e-4)
    g1, g2 = hc.force_gradient(x1, x2)
    h = 1e-6
    d1 = (hc.active_force(x1 + h * x1, x2) - hc.active_force(x1 - h * x1, x2)) / (2 * h * x1)
    d2 = (hc.active_force(x1, x2 + h * 1e3) - hc.active_force(x1, x2 - h * 1e3)) / (2 * h * 1e3)
    assert g1 == pytest.approx(d1, rel=1e-6, abs=1e-9)
    assert g2 == pytest.approx(d2, rel=1e-6, abs=1e-12)
    up = hc.level_guard(0.0, 0.0, -2.0, 1.0, "jump", q=1)
    down = hc.level_guard(0.0, 0.0, 2.0, -1.0, "jump", q=0)
    assert isinstance(up, ForceGuard) and not up.linear
    assert up.value(x1, x2) == pytest.approx(hc.active_force(x1, x2) - 2.0)
    assert down.reverse_of(up) and up.reverse_of(down) and not up.reverse_of(up)
    # the region guards stay lines: the release is the line x2 = -1/(1.5 alpha)
    assert all(g.linear for s in (True, False) for c in (True, False) for g in hc.guards(s, c))


# ---------------------------------------------------------------------------
# Physics: the coefficient of restitution


def _free_impact(v: float, hc: HuntCrossley, mass: float) -> float:
    """Exit speed over impact speed of a mass launched at v into the surface with u = 0."""
    p = LoopParams(
        k_c=10.0, b_c=0.3, k_p=0.0, k_d=0.0, k_f=1.0, x1_d=0.0, f_c_d=5.0,
        gamma1=1e8, gamma2=2e8, mass=mass,
    )  # fmt: skip  # kappa_P = 0, and force control never comes on
    # contact lasts ~ (m^2 / (k^2 v^(n-1)))^(1/(n+1)): at most a few seconds here
    r = simulate(p, (-1e-3, v), contact=hc, t_max=5.0, dense=False)
    kinds = [e.kind for e in r.events]
    assert kinds == ["contact", "release"], kinds
    assert r.metrics.impact_velocity == pytest.approx(v, rel=1e-12)
    return -r.events[1].x[1] / v


@pytest.mark.parametrize(
    ("n", "mass", "k"), [(1.5, 1.0, 15.0), (1.0, 0.001, 10.0), (2.0, 0.01, 40.0)]
)
def test_restitution_falls_with_impact_velocity_as_one_minus_alpha_v(n, mass, k):
    """e(v) = 1 - alpha v to first order in alpha v, whatever n, k and m (Hunt and Crossley 1975).

    The energy lost over one impact is, to first order, 2 alpha v times the
    kinetic energy, so e = 1 - alpha v + O((alpha v)^2). Measured here the
    second-order term is +(alpha v)^2 to within 20 %; the test allows
    1.05 (alpha v)^2 (at alpha v = 0.2: 0.042 of e = 0.8).
    """
    alpha = 2e-4
    hc = HuntCrossley(10.0, 0.3, k=k, n=n, alpha=alpha)
    es = []
    for v in (5.0, 50.0, 250.0, 1000.0):
        e = _free_impact(v, hc, mass)
        av = alpha * v
        assert abs(e - hc.restitution(v)) <= 1.05 * av * av, (v, e)
        assert 0.0 < e < 1.0
        es.append(e)
    assert all(a > b for a, b in zip(es, es[1:], strict=False)), es  # harder impact, less bounce


def test_no_damping_is_a_perfect_bounce():
    hc = HuntCrossley(10.0, 0.3, k=15.0, n=1.5, alpha=0.0)
    assert _free_impact(100.0, hc, 1.0) == pytest.approx(1.0, abs=1e-8)


# ---------------------------------------------------------------------------
# n = 1: the linear spring


def test_n1_without_damping_is_the_clamped_linear_spring(p0):
    """n = 1, k = matched_k = k_c, alpha = 0: f_c = k_c x1 on x1 >= 0, i.e. ``unilateral`` with b_c = 0.

    Hunt-Crossley's damping lam x1^n x2 is position-weighted, so no alpha
    makes it eq. (5)'s b_c x2 (their units differ); the models coincide
    exactly only without damping, and that case is compared run for run:
    Hunt-Crossley on ivp against ``unilateral`` on the exact method.
    """
    p = dataclasses.replace(p0, b_c=0.0)
    hc = HuntCrossley(p.k_c, 0.0, k=matched_k(p.k_c, p.x1_F, 1.0), n=1.0, alpha=0.0)
    assert hc.k == p.k_c
    for x0 in [(-5.0, 0.0), (-1.0, 2.0)]:
        a = simulate(p, x0, contact=hc, t_max=3.0, dense=False)
        b = simulate(p, x0, contact="unilateral", t_max=3.0, dense=False)
        assert a.method == "ivp" and b.method == "exact"
        assert [e.kind for e in a.events] == [e.kind for e in b.events]
        for ea, eb in zip(a.events, b.events, strict=True):
            assert abs(ea.t - eb.t) <= 1e-8
        assert np.allclose(a.metrics.final_state, b.metrics.final_state, atol=1e-7)
        assert a.metrics.peak_force == pytest.approx(b.metrics.peak_force, rel=1e-8)
        assert a.metrics.bounces == b.metrics.bounces and a.metrics.jumps == b.metrics.jumps


def test_n1_with_lam_x1F_equal_b_c_is_kelvin_voigt_at_the_set_point(p0):
    """n = 1, k = k_c and lam x1_F = b_c: the same linearisation as eq. (5) at (x1_F, 0).

    So the force loop has the same equilibrium and the same local dynamics:
    from inside the certified region both settle on (x1_F, 0) with f_c = f_c_d.
    """
    alpha = p0.b_c / (1.5 * p0.k_c * p0.x1_F)
    hc = HuntCrossley(p0.k_c, p0.b_c, k=p0.k_c, n=1.0, alpha=alpha)
    assert hc.force_gradient(p0.x1_F, 0.0) == pytest.approx((p0.k_c, p0.b_c), rel=1e-14)
    a = simulate(p0, (p0.x1_F * 1.1, 0.05), 1, contact=hc, t_max=10.0, dense=False)
    b = simulate(p0, (p0.x1_F * 1.1, 0.05), 1, contact="unilateral", t_max=10.0, dense=False)
    for r in (a, b):
        assert r.metrics.jumps == 0 and not r.metrics.bounced
        assert r.metrics.final_force == pytest.approx(p0.f_c_d, rel=1e-6)
        assert r.metrics.final_state[0] == pytest.approx(p0.x1_F, rel=1e-6)
    assert a.metrics.settling_time == pytest.approx(b.metrics.settling_time, rel=0.2)


# ---------------------------------------------------------------------------
# A closed-loop run against an independent integration


def _hc_force(hc):
    return lambda y1, y2: max(0.0, hc.k * max(y1, 0.0) ** hc.n * (1.0 + 1.5 * hc.alpha * y2))


@pytest.mark.parametrize(
    ("x0", "u_max", "alpha"),
    [((-5.0, 0.0), np.inf, 2e-4), ((-1.0, 0.0), np.inf, 2e-3), ((-5.0, 0.0), 8.0, 2e-4)],
)
def test_hunt_crossley_run_agrees_with_an_independent_solve_ivp(p0, x0, u_max, alpha):
    """simulate(..., method='ivp') and solve_ivp with events: same verdict, switch times within 1e-6 s."""
    p = dataclasses.replace(p0, u_max=u_max)
    hc = _hc(p, alpha=alpha)
    r = simulate(p, x0, contact=hc, t_max=5.0, dense=True, method="ivp")
    assert r.contact == "hunt-crossley" and r.method == "ivp"
    events, xf, qf = reference_run(p, x0, force=_hc_force(hc), t_max=5.0, beta=1.5 * alpha)
    assert [e.kind for e in r.events] == [e[1] for e in events]
    assert r.metrics.jumps == sum(e[1] == "jump" for e in events) > 0
    assert r.metrics.bounces == sum(e[1] == "release" for e in events)
    assert r.metrics.final_q == qf
    for a, b in zip(r.events, events, strict=True):
        assert abs(a.t - b[0]) <= 1e-6, (a, b)
    assert np.allclose(r.metrics.final_state, xf, atol=1e-6)
    # the switches are on the model's own force: f_c = gamma2 up, gamma1 down
    prev = None
    for e in r.events:
        if e.kind == "jump" and not (prev is not None and prev.t == e.t):
            level = p.gamma2 if e.q == 1 else p.gamma1
            assert hc.active_force(*e.x) == pytest.approx(level, rel=1e-9)
        prev = e
    # the metrics use the model's force: the dense f_c is Hunt-Crossley's, and the peak
    # (polished on the interpolant) is at least the plot samples' and close to it
    a = r.arc
    inside = a.dense_f_c > 0.0
    f = np.array([hc.active_force(x1, x2) for x1, x2 in a.dense_x[inside]])
    assert np.allclose(a.dense_f_c[inside], f, rtol=1e-12)
    assert r.metrics.peak_force >= a.dense_f_c.max() - 1e-12
    assert r.metrics.peak_force <= a.dense_f_c.max() * 1.01
    v = verdict(p, x0, contact=hc, t_max=5.0)
    assert (v.bounces, v.jumps, v.final_q) == (r.metrics.bounces, r.metrics.jumps, qf)


# ---------------------------------------------------------------------------
# Names and routing


def test_registry_and_parameters(p0):
    assert CONTACT_MODELS["hunt-crossley"] is HuntCrossley
    hc = contact_model("hunt-crossley", 10.0, 0.3, k=14.0, n=1.5, alpha=1e-4)
    assert (hc.k, hc.n, hc.alpha, hc.is_affine) == (14.0, 1.5, 1e-4, False)
    with pytest.raises(ValueError, match="needs its stiffness k"):
        contact_model("hunt-crossley", 10.0, 0.3)
    with pytest.raises(ValueError, match="takes no parameters"):
        contact_model("kelvin-voigt", 10.0, 0.3, k=1.0)
    with pytest.raises(ValueError, match="hunt-crossley"):
        contact_model("hunt-crossley", 10.0, 0.3, k=14.0, stiffness=3.0)
    for bad in (dict(k=-1.0), dict(k=1.0, n=0.5), dict(k=1.0, alpha=-1e-3)):
        with pytest.raises(ValueError):
            HuntCrossley(10.0, 0.3, **bad)
    with pytest.raises(ValueError, match="not affine"):
        run_exact(p0, (-1.0, 0.0), contact=_hc(p0))
    r = simulate(p0, (-1.0, 0.0), contact=_hc(p0), t_max=1.0, dense=False)  # exact -> ivp
    assert r.method == "ivp" and r.contact == "hunt-crossley"


def test_a_model_instance_is_the_named_model(p0):
    """Passing a model instance runs the same loop as its name (Kelvin-Voigt: bit for bit)."""
    from hybridforce.core.contact import KelvinVoigt

    for method in ("exact", "ivp"):
        a = simulate(p0, (-1.0, 0.0), t_max=2.0, dense=False, method=method)
        b = simulate(
            p0, (-1.0, 0.0), contact=KelvinVoigt(p0.k_c, p0.b_c), t_max=2.0, dense=False,
            method=method,
        )  # fmt: skip
        assert b.contact == "kelvin-voigt" and a.metrics == b.metrics
        assert [(e.t, e.x) for e in a.events] == [(e.t, e.x) for e in b.events]


def test_by_name_alone_a_run_gets_the_model_matched_at_x1_F(p0):
    """``contact="hunt-crossley"`` in the library (the sweep passes names) is the command line's default model."""
    from hybridforce.core.robot import Robot
    from hybridforce.simulation.engine import as_contact_model

    hc = as_contact_model("hunt-crossley", p0)
    robot = Robot().with_contact("hunt-crossley", p0.k_c, p0.f_c_d)
    want = robot.contact_model(p0.k_c, p0.b_c)
    assert isinstance(hc, HuntCrossley)
    assert (hc.k, hc.n, hc.alpha) == pytest.approx((want.k, want.n, want.alpha), rel=1e-12)
    a = simulate(p0, (-1.0, 0.0), contact="hunt-crossley", t_max=1.0, dense=False)
    b = simulate(p0, (-1.0, 0.0), contact=want, t_max=1.0, dense=False)
    assert a.method == "ivp" and a.metrics == b.metrics


def test_sweep_on_hunt_crossley_runs():
    """``hforce sweep --contact hunt-crossley`` is offered: it runs (a short range keeps the ivp runs few)."""
    from typer.testing import CliRunner

    from hybridforce.cli.app import app

    r = CliRunner().invoke(
        app,
        ["sweep", "--kc", "10", "--contact", "hunt-crossley", "--search-range", "0.05", "--json"],
    )
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert doc["options"]["contact"] == "hunt-crossley" and len(doc["rows"]) == 1
