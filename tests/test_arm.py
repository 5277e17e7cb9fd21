"""The arm in MuJoCo (issue 26, part 2): Lambda_n, the pose solver, J^T, the certificate, mass_from.

Lambda_n is checked against an independent planar three-link formula (the
links' masses and rod inertias of the MJCF header, their own kinematics); the
pose solver against the site's pose; the J^T mapping by a static push; the
example design's certified starts on the arm; each bad ``plant.mass_from``
by its own test.
"""

from __future__ import annotations

import importlib.util
import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

mujoco = pytest.importorskip("mujoco")

from hybridforce.config.load import load_config  # noqa: E402
from hybridforce.core.arm import (  # noqa: E402
    effective_mass,
    load_model,
    shipped_arm,
    shipped_design,
    solve_pose,
    tool_pose,
)
from hybridforce.output.export import python_source  # noqa: E402
from hybridforce.simulation.mujoco_arm import run_arm  # noqa: E402
from hybridforce.simulation.robot_loop import run_robot  # noqa: E402
from hybridforce.studies.arm_check import arm_masses, arm_rows, simulate_arm_file  # noqa: E402
from hybridforce.studies.export_check import exported_controller  # noqa: E402
from hybridforce.synthesis.design import design  # noqa: E402

#: The shipped arm's links as its header states them: length (m), mass (kg), I_yy about the COM
#: (m L^2 / 12, as the MJCF writes it: 0.8 * 0.25^2 / 12 = 0.0041667).
LINKS = ((0.3, 1.2, 0.009), (0.25, 0.8, 0.0041667), (0.1, 0.3, 0.00025))


def factory(d, law, rate):
    """hforce's Python export, a fresh controller."""
    ns: dict = {}
    exec(python_source(exported_controller(d, law)), ns)
    return ns["HybridForceController"]()


@pytest.fixture(scope="module")
def arm():
    return load_model(shipped_arm())


@pytest.fixture(scope="module")
def example():
    cfg = load_config(shipped_design())
    return cfg, design(cfg)


def _planar_lambda(q) -> float:
    """1/(n^T J M^-1 J^T n) from the planar three-link formula (no MuJoCo).

    A rotation about +y by phi takes a link's x axis to (cos phi, -sin phi) in (x, z).
    """
    phi = np.cumsum(q)
    du = [np.array([-math.sin(a), -math.cos(a)]) for a in phi]
    M = np.zeros((3, 3))
    for i, (length, mass, inertia) in enumerate(LINKS):
        com = 0.5 * length if i < 2 else 0.05
        Jv = np.zeros((2, 3))
        for j in range(i + 1):  # d p_com / d q_j: the links from j on, up to the COM
            for k in range(j, i + 1):
                Jv[:, j] += (com if k == i else LINKS[k][0]) * du[k]
        Jw = np.array([1.0 if j <= i else 0.0 for j in range(3)])
        M += mass * Jv.T @ Jv + inertia * np.outer(Jw, Jw)
    Jtip = np.zeros((2, 3))
    for j in range(3):
        for k in range(j, 3):
            Jtip[:, j] += LINKS[k][0] * du[k]
    n = np.array([0.0, -1.0])
    row = n @ Jtip
    return float(1.0 / (row @ np.linalg.solve(M, row)))


@settings(max_examples=40, deadline=None)
@given(
    st.floats(-1.5, 1.5),
    st.floats(0.2, 2.8),
    st.floats(-2.0, 2.0),
)
def test_effective_mass_is_the_planar_three_link_formula(q1, q2, q3):
    m = load_model(shipped_arm())
    q = (q1, q2, q3)
    assert effective_mass(m, q) == pytest.approx(_planar_lambda(q), rel=1e-9)


@settings(max_examples=30, deadline=None)
@given(st.floats(0.25, 0.45), st.floats(-0.003, 0.08))
def test_pose_solver_puts_the_tool_where_asked(x, height):
    m = load_model(shipped_arm())
    q = solve_pose(m, x, height)
    data = mujoco.MjData(m)
    data.qpos[:] = q
    mujoco.mj_kinematics(m, data)
    px, pz, a = tool_pose(m, data)
    assert px == pytest.approx(x, abs=1e-9)
    assert pz == pytest.approx(height, abs=1e-9)
    assert a == pytest.approx(math.pi / 2, abs=1e-9)


def test_pose_solver_refuses_a_target_out_of_reach(arm):
    with pytest.raises(ValueError, match="no pose"):
        solve_pose(arm, 2.0, 0.0)


class _Push:
    """A controller that pushes u along the normal, whatever it reads."""

    def __init__(self, u):
        self.u, self.mode = u, 1
        self.forces: list[float] = []

    def reset(self, q0=0):
        self.mode = 1

    def step(self, f, x1, x2):
        self.forces.append(f)
        return self.u


@pytest.mark.parametrize("u", [2.0, 6.0])
def test_a_static_push_reads_u_through_j_transpose(example, u):
    """Pushing u N along the normal through J^T, gravity compensated: the table reads u."""
    _cfg, d = example
    p = d.loop_params()
    c = _Push(u)
    start = (u / p.k_c, 0.0)  # where the spring alone holds u
    r, info = run_arm(p, d.robot, start, 1, c, t_max=1.5, pose=_cfg.plant.mass_from.pose)
    assert r.bounces == 0
    assert r.final_force == pytest.approx(u, rel=2e-3)
    assert r.final_x[0] == pytest.approx(u / p.k_c, rel=2e-3)  # MuJoCo's contact is k_c x1
    assert c.forces[-1] == pytest.approx(u, rel=2e-3)  # what the controller was fed
    assert info.stiffness_spread < 1e-5


def test_the_contact_is_calibrated_away_from_the_contact_pose(example):
    """MuJoCo's constraint scale is pose-free (efc_diagA): the same k_c at another pose."""
    _cfg, d = example
    p = d.loop_params()
    m = load_model(shipped_arm())
    other = solve_pose(m, 0.45, 0.0)
    assert abs(effective_mass(m, other) / effective_mass(m, _cfg.plant.mass_from.pose) - 1) > 0.2
    r, _info = run_arm(p, d.robot, (2.0, 0.0), 1, _Push(4.0), t_max=1.5, pose=other)
    assert r.final_force == pytest.approx(4.0, rel=2e-3)
    assert r.final_x[0] == pytest.approx(2.0, rel=2e-3)


def test_example_design_certified_starts_do_not_bounce_on_the_arm(example, tmp_path):
    """What the study found (docs/mujoco.md): the 1-DOF certificate holds on the shipped arm."""
    cfg, d = example
    rows = arm_rows(d, factory, pose=cfg.plant.mass_from.pose, n_starts=1, n_impacts=1)
    if importlib.util.find_spec("matplotlib") is not None:
        from hybridforce.output.plots.arm import plot_arm_rows

        plot_arm_rows(rows, tmp_path / "arm.png")
        assert (tmp_path / "arm.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [r.kind for r in rows] == ["start", "impact"]
    for r in rows:
        assert not r.arm.bounced and not r.one_dof.bounced
        assert r.arm.settling_time is not None
        assert r.arm.final_force == pytest.approx(d.f_c_d, rel=0.02)
        assert r.arm.peak_force == pytest.approx(r.one_dof.peak_force, rel=0.05)
        assert r.arm.peak_force <= d.f_c_max
        lo, hi = r.effective_mass[1], r.effective_mass[2]
        assert lo <= r.effective_mass[0] <= hi
    start = rows[0]
    assert start.arm.impact_velocity == pytest.approx(start.one_dof.impact_velocity, rel=0.05)


def test_without_joint_damping_a_pd_tuned_on_held_inertia_does_not_settle(example):
    """What the study found: the joint damping hides a 167 Hz limit cycle of a PD on held inertias."""
    cfg, d = example
    x0 = (-d.certified.distance, 0.0)
    kw = dict(t_max=2.0, pose=cfg.plant.mass_from.pose, joint_damping=0.0)
    bad, _ = run_arm(d.loop_params(), d.robot, x0, 0, factory(d, "hybrid", 1e3), pd_on="held", **kw)
    good, _ = run_arm(d.loop_params(), d.robot, x0, 0, factory(d, "hybrid", 1e3), **kw)
    assert not bad.bounced and bad.settling_time is None
    assert good.settling_time is not None


def test_simulate_arm_file_defaults_to_the_shipped_design():
    run = simulate_arm_file(None, None, 0, factory, t_max=1.0)
    assert run.result.method == "mujoco"
    assert run.result.contact == "unilateral"
    em = run.arm["effective_mass"]
    assert em["min"] <= em["at_contact"] <= em["max"]
    assert em["at_contact"] == pytest.approx(run.design.robot.mass * 1000, rel=0.02)
    assert not run.result.metrics.bounced
    one = run_robot(
        run.design.loop_params(),
        run.design.robot.with_contact("unilateral", run.design.k_c, run.design.f_c_d),
        (-1.0, 0.0),
        0,
        t_max=1.0,
    )
    assert run.result.metrics.impact_velocity == pytest.approx(one.impact_velocity, rel=0.05)


def test_arm_masses_held_is_at_least_lambda_n(arm, example):
    cfg, _d = example
    m = arm_masses(arm, cfg.plant.mass_from.pose)
    assert m["lambda_held"] >= m["lambda_n"]
    assert m["lambda_n"] == pytest.approx(cfg.plant.mass * 1000, rel=1e-12)


# ---------------------------------------------------------------------------
# plant.mass_from in a file


def test_mass_from_sets_the_mass_to_lambda_n(arm, example):
    cfg, _d = example
    assert cfg.plant.mass == pytest.approx(effective_mass(arm, cfg.plant.mass_from.pose) / 1000)
    assert cfg.plant.mass_from.path == str(shipped_arm())


def _bad(tmp_path, plant: str) -> tuple[int, list[str], str]:
    from typer.testing import CliRunner

    from hybridforce.cli.app import app

    f = tmp_path / "arm.yaml"
    f.write_text(
        f"environment: {{k_c: 2.0, b_c: 0.05}}\nsetpoint: {{f_c_d: 5.0}}\nplant:\n{plant}",
        encoding="utf-8",
    )
    r = CliRunner().invoke(app, ["design", str(f)])
    return r.exit_code, [ln for ln in r.output.splitlines() if ln.strip()], str(f)


ARM = str(shipped_arm())


def test_mass_and_mass_from_together_is_one_line_exit_2(tmp_path):
    code, lines, f = _bad(
        tmp_path, f"  mass: 0.001\n  mass_from: {{model: {ARM}, pose: [0, 1, 0.5]}}\n"
    )
    assert code == 2 and len(lines) == 1, lines
    assert lines[0].startswith(f"hforce: error: {f}:5: plant.mass_from: expected only one of")


def test_mass_from_missing_model_file_is_one_line_exit_2(tmp_path):
    code, lines, f = _bad(tmp_path, "  mass_from: {model: nowhere.xml, pose: [0, 1, 0.5]}\n")
    assert code == 2 and len(lines) == 1, lines
    assert f"{f}:4: plant.mass_from.model: expected an existing MJCF file" in lines[0]
    assert str(tmp_path / "nowhere.xml") in lines[0]  # relative to the file


def test_mass_from_unreadable_model_is_one_line_exit_2(tmp_path):
    (tmp_path / "junk.xml").write_text("<mujoco><body></mujoco>", encoding="utf-8")
    code, lines, _f = _bad(tmp_path, "  mass_from: {model: junk.xml, pose: [0, 1, 0.5]}\n")
    assert code == 2 and len(lines) == 1, lines
    assert "plant.mass_from.model: expected an MJCF model MuJoCo reads" in lines[0]


def test_mass_from_unknown_site_is_one_line_exit_2(tmp_path):
    code, lines, _f = _bad(
        tmp_path, f"  mass_from: {{model: {ARM}, site: flange, pose: [0, 1, 0.5]}}\n"
    )
    assert code == 2 and len(lines) == 1, lines
    assert "plant.mass_from.site: expected a site of" in lines[0] and "(tool)" in lines[0]
    assert "found 'flange'" in lines[0]


def test_mass_from_wrong_pose_length_is_one_line_exit_2(tmp_path):
    code, lines, _f = _bad(tmp_path, f"  mass_from: {{model: {ARM}, pose: [0, 1]}}\n")
    assert code == 2 and len(lines) == 1, lines
    assert "plant.mass_from.pose: expected a list of 3 joint angles" in lines[0]
    assert "found a list of 2 items" in lines[0]


def test_mass_from_pose_not_numbers_is_one_line_exit_2(tmp_path):
    code, lines, _f = _bad(tmp_path, f"  mass_from: {{model: {ARM}, pose: [0, one, 0.5]}}\n")
    assert code == 2 and len(lines) == 1, lines
    assert "plant.mass_from.pose[1]: expected a number" in lines[0]


def test_mass_from_not_a_mapping_is_one_line_exit_2(tmp_path):
    code, lines, _f = _bad(tmp_path, "  mass_from: arm.xml\n")
    assert code == 2 and len(lines) == 1, lines
    assert "plant.mass_from: expected a mapping {model: MJCF file" in lines[0]


def test_mass_from_without_pose_is_one_line_exit_2(tmp_path):
    code, lines, _f = _bad(tmp_path, f"  mass_from: {{model: {ARM}}}\n")
    assert code == 2 and len(lines) == 1, lines
    assert "plant.mass_from.pose" in lines[0] and "found nothing" in lines[0]


def test_mass_from_without_mujoco_says_how_to_install_it(tmp_path):
    f = tmp_path / "arm.yaml"
    f.write_text(
        "environment: {k_c: 2.0, b_c: 0.05}\nsetpoint: {f_c_d: 5.0}\n"
        f"plant:\n  mass_from: {{model: {ARM}, pose: [0, 1, 0.5]}}\n",
        encoding="utf-8",
    )
    code = (
        "import sys; sys.modules['mujoco'] = None\n"  # import mujoco now raises ImportError
        "from hybridforce.cli.app import main\n"
        f"sys.argv = ['hforce', 'design', {str(f)!r}]\n"
        "main()\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, lines
    assert "plant.mass_from: expected MuJoCo installed" in lines[0]
    assert "pip install 'hybridforce[mujoco]'" in lines[0]


def test_a_written_mass_from_file_loads_back_to_the_same_mass(tmp_path, example):
    from hybridforce.config.load import config_to_mapping, dump_config_yaml

    cfg, _d = example
    out = tmp_path / "elsewhere" / "d.yaml"
    out.parent.mkdir()
    out.write_text(dump_config_yaml(config_to_mapping(cfg, only_given=True)), encoding="utf-8")
    again = load_config(out)
    assert again.plant.mass == cfg.plant.mass
    assert again.plant.mass_from.path == cfg.plant.mass_from.path
