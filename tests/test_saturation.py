"""Actuator saturation u = clip(kappa, -u_max, u_max), exact in continuous time.

The exact method carries a saturation state and locates the limits
kappa = +-u_max as guards (lines inside a piece); the ivp method clips u in
its right-hand side. Both are checked against an independent integration
(:func:`reference_run`: scipy's ``solve_ivp`` of m x'' = clip(kappa) - f_c,
the hybrid law's switching and the kinks of the clip as terminal events),
and the input recovered from each piece's flow is checked against the limit.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from hybridforce.config.model import default_config
from hybridforce.core.closed_form import flow_states
from hybridforce.core.contact import KelvinVoigt
from hybridforce.simulation.driver import simulate
from hybridforce.simulation.exact import ExactLoop
from hybridforce.synthesis.design import design

SAT_KINDS = ("saturate", "desaturate")


@pytest.fixture(scope="module")
def p0():
    """The worked example: k_c 10, b_c 0.3, f_c_d 5 (unsaturated)."""
    return design(default_config()).loop_params()


def kappa(p, q: int, x1: float, x2: float, f: float) -> float:
    """kappa_P (eq. (6)) or kappa_F (eq. (7)), as printed."""
    if q == 0:
        return -p.k_p * (x1 - p.x1_d) - p.k_d * x2
    return f + p.k_f * (p.f_c_d - f)


def reference_run(p, x0, force=None, t_max=5.0, beta=None, max_step=5e-3):
    """An independent run of the hybrid law: solve_ivp (DOP853, rtol 1e-10) between terminal events.

    m x2' = clip(kappa_q(x, f_c), -u_max, u_max) - f_c, with f_c = force(x) in
    contact (Kelvin-Voigt by default). Events: the surface x1 = 0 (contact,
    release), ``1 + beta x2 = 0`` (Hunt-Crossley's release line, when beta is
    given), f_c = gamma2 upward in q = 0 and f_c = gamma1 downward in q = 1
    (jumps), and, with a finite u_max, the kinks kappa = +-u_max (saturation
    events; which ones are watched follows the saturation state, so a restart
    on a kink does not fire it again). At every arrival (contact, release, a
    jump) the jump map and the saturation state are applied to the state.

    Returns (events, final state, q) with events a list of (t, kind, x1, x2).
    """
    if force is None:

        def force(y1, y2):
            return p.k_c * y1 + p.b_c * y2

    um, m = p.u_max, p.mass
    t, x1, x2 = 0.0, float(x0[0]), float(x0[1])
    assert x1 < 0.0
    q, contact, s = 0, False, 0
    events: list[tuple[float, str, float, float]] = []

    def fc(y1, y2, c):
        return force(y1, y2) if c else 0.0

    def arrive():
        nonlocal q, s
        f = fc(x1, x2, contact)
        if q == 0 and f >= p.gamma2:
            q = 1
            events.append((t, "jump", x1, x2))
        elif q == 1 and f <= p.gamma1:
            q = 0
            events.append((t, "jump", x1, x2))
        if math.isfinite(um):
            k = kappa(p, q, x1, x2, f)
            sn = 1 if k > um else -1 if k < -um else 0
            if sn != s:
                events.append((t, "saturate" if sn else "desaturate", x1, x2))
            s = sn

    arrive()
    while t < t_max:
        qq, cc = q, contact

        def rhs(_, y, qq=qq, cc=cc):
            f = fc(y[0], y[1], cc)
            u = kappa(p, qq, y[0], y[1], f)
            u = min(max(u, -um), um)
            return [y[1], (u - f) / m]

        watch = []  # (g, direction, kind)
        if not cc:
            watch.append((lambda _, y: y[0], 1.0, "contact"))
        else:
            watch.append((lambda _, y: y[0], -1.0, "release"))
            if beta is not None:
                watch.append((lambda _, y: 1.0 + beta * y[1], -1.0, "release-line"))
            if qq == 0:
                watch.append((lambda _, y: force(y[0], y[1]) - p.gamma2, 1.0, "jump"))
            else:
                watch.append((lambda _, y: force(y[0], y[1]) - p.gamma1, -1.0, "jump"))
        if math.isfinite(um):

            def kap(_, y, qq=qq, cc=cc):
                return kappa(p, qq, y[0], y[1], fc(y[0], y[1], cc))

            if s == 0:
                watch.append((lambda t_, y: kap(t_, y) - um, 1.0, "saturate+"))
                watch.append((lambda t_, y: kap(t_, y) + um, -1.0, "saturate-"))
            else:
                watch.append((lambda t_, y, s=s: kap(t_, y) - s * um, -float(s), "desaturate"))
        funs = []
        for g, d, _ in watch:
            g.terminal, g.direction = True, d
            funs.append(g)
        sol = solve_ivp(
            rhs, (t, t_max), [x1, x2], method="DOP853", rtol=1e-10, atol=1e-12,
            events=funs, max_step=max_step,
        )  # fmt: skip
        hits = [(float(te[0]), i) for i, te in enumerate(sol.t_events) if len(te)]
        if not hits:
            t, x1, x2 = float(sol.t[-1]), float(sol.y[0, -1]), float(sol.y[1, -1])
            break
        te, i = min(hits)
        t = te
        x1, x2 = (float(v) for v in sol.y_events[i][0])
        kind = watch[i][2]
        if kind == "contact":
            contact = True
            events.append((t, "contact", x1, x2))
            arrive()
        elif kind in ("release", "release-line"):
            contact = False
            events.append((t, "release", x1, x2))
            arrive()
        elif kind == "jump":
            q = 1 - q
            events.append((t, "jump", x1, x2))
            arrive()
        else:
            s = 1 if kind == "saturate+" else -1 if kind == "saturate-" else 0
            events.append((t, "desaturate" if s == 0 else "saturate", x1, x2))
    return events, (x1, x2), q


def _agree(r, ref, tol=1e-6):
    """A package run and the reference: same events in order, times and final states within tol."""
    events, xf, qf = ref
    assert [e.kind for e in r.events] == [e[1] for e in events]
    for a, b in zip(r.events, events, strict=True):
        assert abs(a.t - b[0]) <= tol, (a, b)
    assert np.allclose(r.metrics.final_state, xf, rtol=0.0, atol=tol)
    assert r.metrics.final_q == qf
    assert r.metrics.jumps == sum(e[1] == "jump" for e in events)


def _on_guards(p, r):
    """Every located event lies on its guard (events at an arrival are decided there, not located)."""
    prev = None
    for e in r.events:
        x1, x2 = e.x
        arrival = prev is not None and prev.t == e.t
        if e.kind == "contact":
            assert abs(x1) <= 1e-12
        elif e.kind in SAT_KINDS and not arrival and e.t > 0.0:
            f = p.k_c * x1 + p.b_c * x2 if x1 >= -1e-12 and e.q == 1 else 0.0
            u = abs(kappa(p, e.q, x1, x2, f))
            assert abs(u - p.u_max) <= 1e-9 * max(1.0, p.u_max), (e, u)
        elif e.kind == "jump" and not arrival:
            f = p.k_c * x1 + p.b_c * x2
            level = p.gamma2 if e.q == 1 else p.gamma1
            assert abs(f - level) <= 1e-9 * max(1.0, level), (e, f)
        prev = e


CASES = [
    # (x0, u_max, what): kappa_P at (-5, 0) is 13.2 N, kappa_F's transients far above f_c_d
    ((-5.0, 0.0), 8.0, "saturated on the approach and in contact"),
    ((-5.0, 0.0), 3.0, "u_max < f_c_d: the force set-point is out of reach"),
    ((-1.0, 0.0), 6.0, "unsaturated approach, saturated in contact"),
]


@pytest.mark.parametrize(("x0", "u_max", "what"), CASES)
def test_saturated_runs_agree_exact_ivp_and_reference(p0, x0, u_max, what):
    """exact, ivp and an independent solve_ivp give the same hybrid arc, to 1e-6."""
    p = dataclasses.replace(p0, u_max=u_max)
    ex = simulate(p, x0, t_max=5.0, dense=False)
    iv = simulate(p, x0, t_max=5.0, dense=False, method="ivp")
    kinds = [e.kind for e in ex.events]
    assert "saturate" in kinds, what
    if x0 == (-1.0, 0.0):  # no saturation before the surface
        assert kinds.index("saturate") > kinds.index("contact")
    else:
        assert kinds[0] == "saturate" and ex.events[0].t == 0.0
    assert any(e.kind == "saturate" and e.x[0] > 0.0 for e in ex.events), "saturates in contact"
    ref = reference_run(p, x0, t_max=5.0)
    _agree(ex, ref)
    _agree(iv, ref)
    assert [e.kind for e in iv.events] == kinds
    for a, b in zip(ex.events, iv.events, strict=True):
        assert abs(a.t - b.t) <= 1e-8
    _on_guards(p, ex)


def test_unreachable_set_point_saturates_at_u_max(p0):
    """With u_max < f_c_d the force loop sits on the limit: f_c tends to u_max, not f_c_d.

    Held at u = u_max the loop is the surface alone (m x'' = u_max - k_c x1 - b_c x2),
    which decays at b_c / 2m = 0.15 /s: 200 s leave e^-30 of the transient.
    """
    p = dataclasses.replace(p0, u_max=3.0)
    r = simulate(p, (0.2, 0.0), 1, t_max=200.0, dense=False)
    assert r.metrics.final_q == 1 and r.events[0].kind == "saturate"
    assert r.metrics.final_force == pytest.approx(3.0, abs=1e-6)
    assert r.metrics.final_state[0] == pytest.approx(3.0 / p.k_c, abs=1e-6)


def _inputs(p, r, n=40):
    """u = m x2' + f_c recovered from each piece's flow at n samples, and clip(kappa) there."""
    model = KelvinVoigt(p.k_c, p.b_c)
    us, want = [], []
    for pc in r.pieces:
        T = pc.t1 - pc.t0
        xx = flow_states(pc.flow, *pc.x0, np.linspace(0.0, T, n))
        f = pc.flow
        acc = -f.k * xx[:, 0] - f.d * xx[:, 1] + f.u
        fc = model.active_force(xx[:, 0], xx[:, 1]) if pc.contact else np.zeros(n)
        us.append(p.mass * acc + fc)
        k = np.array([kappa(p, pc.q, a, b, c) for (a, b), c in zip(xx, fc, strict=True)])
        want.append(np.clip(k, -p.u_max, p.u_max))
    return np.concatenate(us), np.concatenate(want)


@settings(max_examples=30, deadline=None)
@given(
    u_max=st.floats(0.5, 40.0),
    x1=st.floats(-10.0, -0.05),
    x2=st.floats(-5.0, 20.0),
    mass=st.sampled_from([1.0, 0.5, 2.0]),
)
def test_u_never_exceeds_u_max(p0, u_max, x1, x2, mass):
    """At every sample of every piece, the input the flow applies is clip(kappa), so |u| <= u_max."""
    p = dataclasses.replace(p0, u_max=u_max, mass=mass)
    r = simulate(p, (x1, x2), t_max=4.0, dense=False)
    u, want = _inputs(p, r)
    assert np.all(np.abs(u) <= u_max * (1.0 + 1e-9) + 1e-9), np.max(np.abs(u))
    assert np.allclose(u, want, rtol=1e-7, atol=1e-7 * max(1.0, u_max))


@pytest.mark.parametrize("method", ["exact", "ivp"])
@pytest.mark.parametrize("x0", [(-5.0, 0.0), (-1.0, 3.0)])
def test_huge_u_max_is_the_unsaturated_run(p0, method, x0):
    """u_max = 1e12 never binds: the run is the unsaturated one, bit for bit."""
    a = simulate(p0, x0, t_max=5.0, dense=False, method=method)
    b = simulate(dataclasses.replace(p0, u_max=1e12), x0, t_max=5.0, dense=False, method=method)
    assert [(e.t, e.kind, e.x) for e in a.events] == [(e.t, e.kind, e.x) for e in b.events]
    assert a.metrics == b.metrics


def test_saturated_run_is_closed_form(p0):
    """The exact method's saturated pieces are affine flows at +-u_max (no step anywhere)."""
    p = dataclasses.replace(p0, u_max=8.0)
    run = ExactLoop.start(p, (-5.0, 0.0), 0, "hybrid", "kelvin-voigt", 5.0, 1000, None)
    held = [pc for pc in run.pieces if abs(pc.flow.u) == 8.0 and pc.flow.k in (0.0, p.k_c)]
    assert held, "some piece is held at the limit"
    assert any(not pc.contact and pc.flow.k == 0.0 and pc.flow.d == 0.0 for pc in held)
