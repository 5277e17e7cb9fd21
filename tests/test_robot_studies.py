"""The robot in the studies: the vectorised sampled loop (noise, sweep, basin) agrees with the single-run one."""

from __future__ import annotations

import numpy as np
import pytest

from hybridforce.config.load import config_from_mapping
from hybridforce.config.model import default_config
from hybridforce.core.robot import Robot, SensorFilter
from hybridforce.simulation.robot_loop import run_robot
from hybridforce.simulation.sampled_batch import run_sampled
from hybridforce.studies.basin import Grid, basin
from hybridforce.synthesis.design import design

ROBOTS = [
    Robot(rate=500.0),
    Robot(
        rate=500.0,
        bias=0.3,
        filter=SensorFilter("lowpass", cutoff=20.0),
        u_max=8.0,
        delay_samples=1.5,
    ),
    Robot(rate=200.0, filter=SensorFilter("moving-average", samples=5), delay_samples=2.0),
    Robot(rate=300.0, filter=SensorFilter("lowpass", coefficient=0.3), delay=0.004, bias=-0.2),
]


@pytest.mark.parametrize(
    "robot", ROBOTS, ids=["plain", "bias-filter-umax-delay", "average-delay", "coef-delay-s"]
)
def test_vectorised_loop_agrees_with_the_single_run_loop(robot):
    p = design(default_config()).loop_params()
    x0s = np.array([[-1.0, 0.0], [-2.0, 0.0], [0.0, 3.0], [-0.3, 4.0]])
    many = run_sampled(p, x0s, runs=len(x0s), rate=robot.rate, robot=robot, t_max=4.0)
    for i, x0 in enumerate(x0s):
        one = run_robot(p, robot, tuple(x0), t_max=4.0, record=False)
        assert many.bounces[i] == one.bounces and many.switches[i] == one.jumps
        np.testing.assert_allclose(many.final_x[i], one.final_x, rtol=1e-9, atol=1e-9)


def test_sampled_basin_runs_the_robot_and_reports_its_outcome():
    d = design(
        config_from_mapping({"environment": {"k_c": 10.0, "b_c": 0.3}, "setpoint": {"f_c_d": 5.0}})
    )
    g = Grid((-3.0, 0.5), (-5.0, 5.0), 8)
    exact = basin(d, g, t_max=8.0)
    fast = basin(d, g, t_max=8.0, robot=Robot(rate=2000.0))
    # at 2 kHz the sampled loop is close to the continuous one: the same certified starts hold
    assert fast.certified_bounced == 0 == exact.certified_bounced
    assert abs(fast.no_bounce_fraction - exact.no_bounce_fraction) <= 2 / 64
    slow = basin(d, g, t_max=8.0, robot=Robot(rate=10.0))  # below rate_min: nothing settles
    assert slow.converged_fraction < fast.converged_fraction


@pytest.mark.parametrize(
    "robot",
    [*ROBOTS, Robot(rate=30.0), Robot(rate=1000.0, u_max=6.0)],
    ids=lambda r: f"{r.rate:g}Hz",
)
@pytest.mark.parametrize("x0", [(-1.0, 0.0), (-2.0, 0.0), (0.0, 3.0), (0.2, -1.0)])
def test_fast_path_is_the_scalar_path_to_rounding(robot, x0):
    """Many samples at once (the block map) against one at a time: the same run."""
    p = design(default_config()).loop_params()
    a = run_robot(p, robot, x0, t_max=6.0, fast=False)
    b = run_robot(p, robot, x0, t_max=6.0, fast=True)
    assert (a.bounces, a.jumps, a.termination) == (b.bounces, b.jumps, b.termination)
    assert [e.kind for e in a.events] == [e.kind for e in b.events]
    np.testing.assert_allclose([e.t for e in a.events], [e.t for e in b.events], rtol=0, atol=1e-9)
    np.testing.assert_allclose(a.x, b.x, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(a.u, b.u, rtol=1e-9, atol=1e-9)
    assert abs(a.peak_force - b.peak_force) <= 1e-9 * max(1.0, a.peak_force)
    assert a.settling_time == b.settling_time


from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@settings(max_examples=40, deadline=None)
@given(
    rate=st.floats(200.0, 3000.0),  # below ~100 Hz the k_c = 1 force loop (k_f 400) is unstable
    kind=st.sampled_from(["none", "cutoff", "coefficient", "average"]),
    delay=st.floats(0.0, 3.0),
    bias=st.floats(-0.5, 0.5),
    u_max=st.sampled_from([float("inf"), 6.0, 20.0]),
    k_c=st.sampled_from([1.0, 10.0, 100.0]),
    x1=st.floats(-3.0, 0.5),
    x2=st.floats(-5.0, 8.0),
)
def test_fast_path_agrees_with_the_scalar_path_on_random_robots(
    rate, kind, delay, bias, u_max, k_c, x1, x2
):
    """Over random robots, surfaces and starts: the block path changes nothing but the speed."""
    d = _design_for(k_c)
    filt = {
        "none": SensorFilter(),
        "cutoff": SensorFilter("lowpass", cutoff=0.05 * rate),
        "coefficient": SensorFilter("lowpass", coefficient=0.3),
        "average": SensorFilter("moving-average", samples=4),
    }[kind]
    robot = Robot(rate=rate, filter=filt, delay_samples=delay, bias=bias, u_max=u_max)
    p = d.loop_params()
    a = run_robot(p, robot, (x1, x2), t_max=3.0, fast=False, record=False)
    b = run_robot(p, robot, (x1, x2), t_max=3.0, fast=True, record=False)
    assert (a.bounces, a.jumps, a.termination) == (b.bounces, b.jumps, b.termination)
    if a.settling_time is None or a.settling_time > 0.9 * 3.0:
        # an unsettled run (or one that enters the band only in its last tenth) may pass
        # through growing pieces (a sampled force loop past its stability limit), which
        # amplify any rounding difference: only the verdicts compare
        return
    scale = 1.0 + max(abs(v) for v in a.final_x)
    assert max(abs(u - v) for u, v in zip(a.final_x, b.final_x)) <= 1e-7 * scale
    assert abs(a.peak_force - b.peak_force) <= 1e-7 * (1.0 + a.peak_force)
    assert abs(a.peak_penetration - b.peak_penetration) <= 1e-7 * (1.0 + a.peak_penetration)
    assert a.settling_time == b.settling_time
    assert (a.min_contact_force is None) == (b.min_contact_force is None)
    if a.min_contact_force is not None:
        assert abs(a.min_contact_force - b.min_contact_force) <= 1e-7 * (1.0 + a.peak_force)


@pytest.mark.parametrize("robot", [Robot(rate=1000.0), *ROBOTS], ids=lambda r: f"{r.rate:g}Hz")
@pytest.mark.parametrize("law", ["hybrid", "threshold", "disc", "position-hysteresis"])
def test_the_tail_skips_the_settled_run_and_changes_no_result(robot, law):
    """Once a converging piece provably cannot switch, saturate, leave the surface or move a
    metric, the run jumps to its exact end state: every result is the sample-by-sample one."""
    p = design(default_config()).loop_params()
    a = run_robot(p, robot, (-1.0, 0.0), law=law, t_max=10.0, fast=False, record=False)
    b = run_robot(p, robot, (-1.0, 0.0), law=law, t_max=10.0, fast=True, record=False)
    assert a.skipped == 0
    assert b.skipped > 0, "the settled run should end by the tail"
    assert (a.bounces, a.jumps, a.termination, a.final_q) == (
        b.bounces,
        b.jumps,
        b.termination,
        b.final_q,
    )
    assert [e.kind for e in a.events] == [e.kind for e in b.events]
    assert a.settling_time == b.settling_time
    for name in (
        "peak_force",
        "peak_penetration",
        "min_contact_force",
        "final_force",
        "impact_velocity",
    ):
        assert getattr(a, name) == pytest.approx(getattr(b, name), rel=1e-9, abs=1e-9), name
    np.testing.assert_allclose(a.final_x, b.final_x, rtol=1e-9, atol=1e-9)


def test_the_tail_keeps_out_of_recorded_runs_and_settling_windows():
    """Recorded samples and the early stop on a settling window need every sample: no tail."""
    p = design(default_config()).loop_params()
    robot = Robot(rate=1000.0)
    assert run_robot(p, robot, (-1.0, 0.0), record=True).skipped == 0
    r = run_robot(p, robot, (-1.0, 0.0), record=False, stop_settled=(5.0, 0.05, 1.0))
    assert r.skipped == 0 and r.termination == "settled"


_DESIGNS: dict = {}


def _design_for(k_c: float):
    if k_c not in _DESIGNS:
        _DESIGNS[k_c] = design(
            config_from_mapping(
                {"environment": {"k_c": k_c, "b_c": 0.3}, "setpoint": {"f_c_d": 5.0}}
            )
        )
    return _DESIGNS[k_c]


@settings(max_examples=40, deadline=None)
@given(
    rate=st.floats(300.0, 3000.0),
    law=st.sampled_from(["hybrid", "threshold", "disc", "position-hysteresis"]),
    contact=st.sampled_from(["kelvin-voigt", "unilateral"]),
    kind=st.sampled_from(["none", "cutoff", "average"]),
    delay=st.floats(0.0, 2.0),
    bias=st.floats(-0.3, 0.3),
    u_max=st.sampled_from([float("inf"), 8.0]),
    k_c=st.sampled_from([1.0, 10.0, 100.0]),
    x1=st.floats(-2.0, 0.3),
    x2=st.floats(-2.0, 5.0),
)
def test_the_tail_changes_nothing_on_random_robots_laws_and_surfaces(
    rate, law, contact, kind, delay, bias, u_max, k_c, x1, x2
):
    """Wherever the tail fires, the run's verdicts and metrics are those of stepping every sample."""
    d = _design_for(k_c)
    filt = {
        "none": SensorFilter(),
        "cutoff": SensorFilter("lowpass", cutoff=0.05 * rate),
        "average": SensorFilter("moving-average", samples=3),
    }[kind]
    robot = Robot(
        rate=rate, filter=filt, delay_samples=delay, bias=bias, u_max=u_max, contact=contact
    )
    p = d.loop_params()
    a = run_robot(p, robot, (x1, x2), law=law, t_max=6.0, fast=False, record=False)
    b = run_robot(p, robot, (x1, x2), law=law, t_max=6.0, fast=True, record=False)
    assert (a.bounces, a.jumps, a.termination, a.final_q) == (
        b.bounces,
        b.jumps,
        b.termination,
        b.final_q,
    )
    if not b.skipped:
        return
    assert a.settling_time == b.settling_time
    for name in ("peak_force", "peak_penetration", "min_contact_force", "final_force"):
        va, vb = getattr(a, name), getattr(b, name)
        assert (va is None) == (vb is None)
        if va is not None:
            assert abs(va - vb) <= 1e-7 * (1.0 + abs(a.peak_force)), name
    np.testing.assert_allclose(a.final_x, b.final_x, rtol=1e-7, atol=1e-7)


def test_the_noise_figure_draws_the_robot_the_study_ran():
    """``noise --plot`` on a robot: its traces are runs of the robot's loop, as the study's runs are."""
    from hybridforce.simulation.robot_loop import simulate_robot
    from hybridforce.studies.noise import noise_traces

    d = design(default_config())
    p = d.loop_params()
    robot = ROBOTS[1]
    traces, clean = noise_traces(p, [0.0, 1.0], (-1.0, 0.0), 0, 2.0, 1000.0, 0.0, 3, robot)
    assert len(traces) == 1  # sigma = 0 is the noise-free run, not a trace
    rb = robot.at_rate(1000.0)
    want = simulate_robot(p, rb, (-1.0, 0.0), 0, t_max=2.0, sigma=1.0, seed=3)
    np.testing.assert_array_equal(traces[0].arc.x, want.arc.x)
    quiet = simulate_robot(p, rb, (-1.0, 0.0), 0, t_max=2.0)
    np.testing.assert_array_equal(clean.arc.x, quiet.arc.x)
    ideal, ideal_clean = noise_traces(p, [1.0], (-1.0, 0.0), 0, 2.0, 1000.0, 0.0, 3)
    assert not np.array_equal(
        ideal_clean.arc.x, clean.arc.x
    )  # the robot's loop is not the ideal one
