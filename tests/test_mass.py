"""Properties any system of units must satisfy: the design and the loop do not care about units.

The numbers of the package are in mm, s and N, mass in N s^2/mm. Nothing in
the physics picks those units, so changing one must map a design onto the
same design in the new units:

1. Force unit: forces times c (mass, k_c, b_c, k_p, k_d, f_c_d, f_c_max times
   c; positions, times and the dimensionless k_f unchanged). Every length,
   velocity and Lyapunov number of the design is unchanged, every threshold
   is times c, every check gives the same verdict. With plant.mass 1.0 given,
   the design is the default one bit for bit.
2. Time unit: t' = c t, with P_f given. (m, k_c, b_c, k_p, k_d, k_f, P_f)
   becomes (m c^2, k_c, c b_c, k_p, c k_d, k_f, T P_f T), T = diag(1, c), and
   lengths, forces, r_max and the certified distance are unchanged, x2* is
   divided by c. Not invariant, by construction, and asserted as such: eq.
   (10)'s rotation R(beta), beta = arctan(-k_c/b_c), mixes mm with mm/s, so the
   checks that compare P_f with eq. (9)/(10)'s eigenvector and the decay rate
   lambda_min(Q_f)/lambda_max(P_f) (eigenvalues of matrices on (mm, mm/s))
   depend on the time unit.
3. The closed loop: the two force-scaled designs, simulated from the same
   start, follow the same trajectory with forces times c (exact method, and
   the robot's sampled loop with its bias and actuator limit scaled too).

Units: mm, s, N; mass in N s^2/mm (1 kg = 0.001).
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hybridforce.config.load import config_from_mapping
from hybridforce.config.model import default_config
from hybridforce.core.robot import Robot, SensorFilter
from hybridforce.simulation.driver import simulate
from hybridforce.simulation.robot_loop import run_robot
from hybridforce.synthesis.design import design

#: Environments and position gains: the worked example, a soft and two stiff
#: surfaces (two with f_c_max), and a 2 kg arm.
ENVS = [
    {"k_c": 10.0, "b_c": 0.3, "f_c_d": 5.0, "mass": 1.0, "k_p": 2.0, "k_d": 0.5},
    {"k_c": 1.0, "b_c": 0.5, "f_c_d": 2.0, "mass": 1.0, "k_p": 2.0, "k_d": 0.5},
    {"k_c": 100.0, "b_c": 0.3, "f_c_d": 10.0, "f_c_max": 30.0, "mass": 1.0, "k_p": 2.0, "k_d": 0.5},
    {"k_c": 50.0, "b_c": 2.0, "f_c_d": 20.0, "f_c_max": 40.0, "mass": 1.0, "k_p": 2.0, "k_d": 0.5},
    {"k_c": 10.0, "b_c": 0.3, "f_c_d": 5.0, "mass": 0.002, "k_p": 0.8, "k_d": 0.8},
]
ENV_IDS = ["worked", "soft", "stiff-fmax", "damped-fmax", "arm-2kg"]

#: What a force unit leaves alone (lengths, velocities, Lyapunov numbers, k_f) ...
SAME = (
    "x1_d", "x2_star", "rho", "x1_F", "r_max", "k_f", "beta", "x1_d_min", "x2_star_sup",
    "decay_rate", "k_f_eq12",
)  # fmt: skip
#: ... and what it multiplies by c (forces).
TIMES_C = ("gamma1", "gamma2", "gamma1_max", "gamma2_min", "gamma2_max", "gamma2_max_switch")

#: Checks that compare P_f with the eigenvector (1/k_c, -1/b_c) of eqs. (9), (10), (13):
#: their verdicts depend on the time unit (see the module docstring).
COORDINATE_CHECKS = {
    "rho in admissible interval",
    "eq. (9) eigenvector (1/k_c, -1/b_c) of P_f",
    "eq. (13) p2 < p1",
}
EQ9 = "eq. (9) eigenvector (1/k_c, -1/b_c) of P_f"

#: A change of force unit over six decades, log-uniform.
FACTORS = st.floats(-3.0, 3.0).map(lambda e: 10.0**e)


def _mapping(env: dict, *, force: float = 1.0, **controller) -> dict:
    """The configuration of ``env`` in a force unit ``force`` times smaller (forces times c)."""
    c = force
    sp = {"f_c_d": c * env["f_c_d"]}
    if "f_c_max" in env:
        sp["f_c_max"] = c * env["f_c_max"]
    ctl = {"k_p": c * env["k_p"], "k_d": c * env["k_d"], **controller}
    return {
        "environment": {"k_c": c * env["k_c"], "b_c": c * env["b_c"]},
        "setpoint": sp,
        "plant": {"mass": c * env["mass"]},
        "controller": ctl,
    }


@functools.cache
def _base(i: int):
    """The synthesised design of ENVS[i] in the package's units."""
    d = design(config_from_mapping(_mapping(ENVS[i])))
    assert d.ok, [c.name for c in d.checks if not c.passed]
    return d


def _rel(a: float, b: float) -> float:
    if a == b:
        return 0.0
    return abs(a - b) / max(abs(a), abs(b))


def _verdicts(d) -> list[tuple[str, bool]]:
    return [(c.name, c.passed) for c in d.checks]


def _assert_force_scaled(d0, d1, c: float, rel: float) -> None:
    for k in SAME:
        a, b = getattr(d0, k), getattr(d1, k)
        assert _rel(a, b) <= rel, (k, a, b)
    for k in TIMES_C:
        a, b = c * getattr(d0, k), getattr(d1, k)
        assert _rel(a, b) <= rel, (k, a, b)
    assert np.allclose(d1.P_f, d0.P_f, rtol=rel, atol=rel * np.max(np.abs(d0.P_f)))
    assert np.allclose(d1.Q_f, d0.Q_f, rtol=rel, atol=rel * np.max(np.abs(d0.Q_f)))
    for a, b in zip(d0.rho_interval, d1.rho_interval):
        assert _rel(a, b) <= rel
    for a, b in zip(d0.k_f_interval, d1.k_f_interval):
        assert _rel(a, b) <= rel
    assert _rel(d0.certified.distance, d1.certified.distance) <= rel
    assert _rel(c * d0.impacts.peak_force, d1.impacts.peak_force) <= rel
    assert _verdicts(d0) == _verdicts(d1)
    assert d1.ok == d0.ok


# ---------------------------------------------------------------------------
# 1. Force unit


@given(c=FACTORS, i=st.sampled_from(range(len(ENVS))))
@settings(max_examples=20, deadline=None)
def test_force_unit_maps_the_design_onto_itself(c, i):
    """With rho fixed (the base design's), the synthesis is force-unit invariant to rel 1e-9."""
    d0 = _base(i)
    d1 = design(config_from_mapping(_mapping(ENVS[i], force=c, rho=d0.rho)))
    _assert_force_scaled(d0, d1, c, rel=1e-9)


@given(c=FACTORS, i=st.sampled_from(range(len(ENVS))))
@settings(max_examples=20, deadline=None)
def test_force_unit_with_synthesised_rho_changes_nothing_physical(c, i):
    """Every key synthesised: the same design within rel 5e-5 (rho is an optimiser's argmax).

    Observed at worst 2.4e-6 in rho and r_max (see the xfail below): far below
    anything physical, and the same verdict on every check.
    """
    d0 = _base(i)
    d1 = design(config_from_mapping(_mapping(ENVS[i], force=c)))
    _assert_force_scaled(d0, d1, c, rel=5e-5)


@pytest.mark.xfail(
    strict=True,
    reason=(
        "design.best_rho is not force-unit invariant beyond ~1e-6: it maximises "
        "lambda_min(Q_f)/lambda_max(P_f), a flat maximum whose lambda_min(Q_f) "
        "(cond(Q_f) ~ 1e5) carries rounding noise, so the bounded scalar search "
        "stops at a different rho when g = k_f/m and k_c, b_c are rounded in "
        "another force unit: rel 2.4e-6 in rho (2.3e-6 in r_max, 1.8e-7 in gamma1) "
        "for k_c 1, b_c 0.5, f_c_d 2 at c = 1.2589254117941675 (10^0.1, as numpy.geomspace "
        "rounds it); 1.5e-8 in rho for the worked "
        "example at c = 0.37"
    ),
)
@pytest.mark.parametrize(
    "i, c", [(1, 1.2589254117941675), (0, 0.37)], ids=["soft-c=10^0.1", "worked-c=0.37"]
)
def test_synthesised_rho_is_force_unit_invariant_to_1e_9(i, c):
    d0 = _base(i)
    d1 = design(config_from_mapping(_mapping(ENVS[i], force=c)))
    assert _rel(d0.rho, d1.rho) <= 1e-9


def test_force_bandwidth_sets_the_same_dimensionless_k_f():
    """k_f = m omega^2 / k_c: dimensionless, so a force unit leaves it (and omega) alone."""
    for i, env in enumerate(ENVS):
        d0 = _base(i)
        assert d0.k_f == pytest.approx(env["mass"] * 20.0**2 / env["k_c"], rel=1e-15)
        d1 = design(config_from_mapping(_mapping(env, force=1e3)))
        assert d1.k_f == pytest.approx(d0.k_f, rel=1e-15)


def test_unit_mass_given_is_the_default_design_bit_for_bit():
    mapping = {
        "environment": {"k_c": 10.0, "b_c": 0.3},
        "setpoint": {"f_c_d": 5.0},
        "plant": {"mass": 1.0},
    }
    cfg = config_from_mapping(mapping, source="<defaults>")
    assert cfg.robot.mass == 1.0 and "plant.mass" in cfg.given
    a = design(default_config()).to_dict()
    b = design(cfg).to_dict()
    for k in ("robot", "given"):
        a.pop(k), b.pop(k)
    assert a == b


# ---------------------------------------------------------------------------
# 2. Time unit


def _time_mapping(env: dict, k_f: float, P: np.ndarray, c: float) -> dict:
    """ENVS-style ``env`` with k_f and P_f given, in a time unit c times smaller (t' = c t)."""
    T = np.diag([1.0, c])
    sp = {"f_c_d": env["f_c_d"]}
    if "f_c_max" in env:
        sp["f_c_max"] = env["f_c_max"]
    return {
        "environment": {"k_c": env["k_c"], "b_c": c * env["b_c"]},
        "setpoint": sp,
        "plant": {"mass": c * c * env["mass"]},
        "controller": {
            "k_p": env["k_p"],
            "k_d": c * env["k_d"],
            "k_f": k_f,
            "P_f": (T @ P @ T).tolist(),
        },
    }


@functools.cache
def _time_base(i: int):
    """ENVS[i] with its synthesised k_f and P_f given back (c = 1 of the time scaling)."""
    d = _base(i)
    d0 = design(config_from_mapping(_time_mapping(ENVS[i], d.k_f, d.P_f, 1.0)))
    assert d0.ok
    return d0


TIME_FACTORS = st.floats(-2.0, 2.0).map(lambda e: 10.0**e)


@given(c=TIME_FACTORS, i=st.sampled_from(range(len(ENVS))))
@settings(max_examples=20, deadline=None)
def test_time_unit_keeps_lengths_forces_and_levels(c, i):
    d0 = _time_base(i)
    d1 = design(config_from_mapping(_time_mapping(ENVS[i], d0.k_f, d0.P_f, c)))
    for k in ("x1_d", "gamma1", "gamma2", "r_max", "x1_F", "gamma1_max", "gamma2_min", "k_f"):
        assert _rel(getattr(d0, k), getattr(d1, k)) <= 1e-9, k
    assert _rel(d0.x2_star / c, d1.x2_star) <= 1e-9
    assert _rel(d0.certified.distance, d1.certified.distance) <= 1e-9
    # Q_f transforms as a quadratic form of the new time derivative: Q' = T Q T / c
    T = np.diag([1.0, c])
    assert np.allclose(d1.Q_f, T @ d0.Q_f @ T / c, rtol=1e-9, atol=1e-9 * np.max(np.abs(d1.Q_f)))
    # every check but those comparing P_f with eq. (9)'s eigenvector keeps its verdict
    changed = {a for (a, p), (b, q) in zip(_verdicts(d0), _verdicts(d1)) if p != q}
    assert changed <= COORDINATE_CHECKS
    assert [n for n, _ in _verdicts(d0)] == [n for n, _ in _verdicts(d1)]


@pytest.mark.parametrize("c", [0.1, 10.0])
@pytest.mark.parametrize("i", range(len(ENVS)), ids=ENV_IDS)
def test_time_unit_moves_the_eq9_residual_and_the_decay_rate(i, c):
    """Documented, not a failure: eq. (9)'s eigenvector and decay_rate depend on the time unit.

    (1/k_c, -1/b_c) in the new unit is T^-1 times the old one, while P_f goes to
    T P_f T: it is no longer an eigenvector, and the check's residual is what
    changes (from rounding level to well above its 1e-9 bound). The decay rate
    is a ratio of eigenvalues of Q_f and P_f, which a change of the time unit
    does not preserve.
    """
    d0 = _time_base(i)
    d1 = design(config_from_mapping(_time_mapping(ENVS[i], d0.k_f, d0.P_f, c)))
    r0 = next(x.value for x in d0.checks if x.name == EQ9)
    r1 = next(x.value for x in d1.checks if x.name == EQ9)
    assert r0 <= 1e-14
    assert r1 > 1e-9
    assert not next(x.passed for x in d1.checks if x.name == EQ9)
    assert _rel(d0.decay_rate, d1.decay_rate) > 1e-3
    # the invariant parts stay: lengths, forces, the level of V_F, and Q_f > 0
    assert _rel(d0.r_max, d1.r_max) <= 1e-9 and _rel(d0.gamma2, d1.gamma2) <= 1e-9
    q = "Q_f positive definite (Lemma 5.1, eq. (11))"
    assert next(x.passed for x in d1.checks if x.name == q)


# ---------------------------------------------------------------------------
# 3. The closed loop


@functools.cache
def _scaled_pair(i: int, c: float):
    d0 = _base(i)
    d1 = design(config_from_mapping(_mapping(ENVS[i], force=c, rho=d0.rho)))
    return d0, d1


@pytest.mark.parametrize("c", [1e-3, 0.37, 42.0, 1e3])
@pytest.mark.parametrize("i", [0, 2, 4], ids=[ENV_IDS[0], ENV_IDS[2], ENV_IDS[4]])
def test_force_scaled_loops_follow_the_same_trajectory(i, c):
    d0, d1 = _scaled_pair(i, c)
    x0 = (-0.9 * min(d0.certified.distance, 1.0), 0.0)
    a = simulate(d0.loop_params(), x0, t_max=3.0)
    b = simulate(d1.loop_params(), x0, t_max=3.0)
    assert [(e.kind, e.j, e.q) for e in a.events] == [(e.kind, e.j, e.q) for e in b.events]
    assert len(a.events) >= 2  # a contact and a switch at least
    for e, f in zip(a.events, b.events):
        assert f.t == pytest.approx(e.t, rel=1e-9, abs=1e-12)
        assert np.allclose(f.x, e.x, rtol=1e-9, atol=1e-12)
    A, B = a.arc, b.arc
    assert np.allclose(B.dense_t, A.dense_t, rtol=1e-9, atol=1e-12)
    assert np.allclose(B.dense_x, A.dense_x, rtol=1e-9, atol=1e-9)
    assert np.allclose(B.dense_f_c, c * A.dense_f_c, rtol=1e-9, atol=1e-9 * c * d0.f_c_d)
    ma, mb = a.metrics, b.metrics
    assert (ma.bounced, ma.jumps, ma.final_q) == (mb.bounced, mb.jumps, mb.final_q)
    assert mb.impact_velocity == pytest.approx(ma.impact_velocity, rel=1e-9)
    assert mb.peak_force == pytest.approx(c * ma.peak_force, rel=1e-9)
    assert mb.final_force == pytest.approx(c * ma.final_force, rel=1e-9)


@pytest.mark.parametrize("c", [1e-3, 42.0])
def test_force_scaled_robots_follow_the_same_trajectory(c):
    """The sampled loop too: mass, bias and actuator limit are forces (or force per acceleration)."""
    d0, d1 = _scaled_pair(0, c)
    filt = SensorFilter("lowpass", cutoff=30.0)
    r0 = Robot(mass=d0.mass, rate=1000.0, filter=filt, bias=0.2, u_max=4.0, delay_samples=1.0)
    r1 = Robot(
        mass=d1.mass, rate=1000.0, filter=filt, bias=0.2 * c, u_max=4.0 * c, delay_samples=1.0
    )
    a = run_robot(d0.loop_params(), r0, (-1.0, 0.0), t_max=3.0)
    b = run_robot(d1.loop_params(), r1, (-1.0, 0.0), t_max=3.0)
    assert a.bounced and (a.bounces, a.jumps) == (b.bounces, b.jumps)  # u_max binds: a bounce
    assert [(e.kind, e.q) for e in a.events] == [(e.kind, e.q) for e in b.events]
    for e, f in zip(a.events, b.events):
        assert f.t == pytest.approx(e.t, rel=1e-9)
    assert np.allclose(b.x, a.x, rtol=1e-9, atol=1e-9)
    assert np.allclose(b.u, c * a.u, rtol=1e-9, atol=1e-9 * c)
    assert np.allclose(b.f_meas, c * a.f_meas, rtol=1e-9, atol=1e-9 * c)
    assert math.isclose(b.final_force, c * a.final_force, rel_tol=1e-9)
