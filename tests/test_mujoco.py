"""The MuJoCo method: its contact calibrated and tested, not assumed; its runs against the sampled loop.

The calibration tests read MuJoCo's own constraint force on the model hforce
builds, and compare it with the paper's spring-damper k_c x1 + b_c x2: at
rest (static), moving (velocity), pushed (the applied force's leak) and
pushed slowly until it settles (quasi-static). Two tests show the traps the
calibration avoids. The agreement tests run designs in MuJoCo and in hforce's
sampled loop with the unilateral contact (an independent integration: exact
closed form between samples), and ask for the same verdicts and switch
counts and 1 % on the impact velocity, the peak force and the final force.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

mujoco = pytest.importorskip("mujoco")

from hybridforce.config.load import load_config  # noqa: E402
from hybridforce.output.export import exported_python  # noqa: E402
from hybridforce.simulation.mujoco_loop import (  # noqa: E402
    MIN_IMPEDANCE,
    calibrate,
    load_model,
    point_mass_mjcf,
    run_mujoco,
)
from hybridforce.studies.engines import TOLERANCE, compare_engines, run_pair  # noqa: E402
from hybridforce.studies.export_check import replay_cases  # noqa: E402
from hybridforce.studies.run import file_design  # noqa: E402
from hybridforce.synthesis.certify import certified_distance  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

masses = st.sampled_from([0.002, 0.01, 1.0])  # a 2 kg arm, 10 kg, the paper's 1000 kg
stiffness = st.floats(0.5, 5000.0)
damping = st.floats(0.0, 5.0)


def _force(m, d, x1, x2, u=0.0):
    """MuJoCo's contact force (N) at penetration x1 (mm), velocity x2 (mm/s), push u (N)."""
    d.qpos[0], d.qvel[0], d.qfrc_applied[0] = x1 * 1e-3, x2 * 1e-3, u
    mujoco.mj_forward(m, d)
    return float(d.efc_force[0]) if d.nefc else 0.0


def _model(mass, k_c, b_c, rate=1000.0, **kw):
    return load_model(point_mass_mjcf(calibrate(mass, k_c, b_c, rate), **kw))


@settings(max_examples=25)
@given(mass=masses, k_c=stiffness, b_c=damping, x1=st.floats(1e-4, 2.0))
def test_static_force_is_k_c_x1(mass, k_c, b_c, x1):
    m, d = _model(mass, k_c, b_c)
    assert _force(m, d, x1, 0.0) == pytest.approx(k_c * x1, rel=1e-9)


@settings(max_examples=25)
@given(mass=masses, k_c=stiffness, b_c=damping, x1=st.floats(1e-3, 2.0), x2=st.floats(-1.0, 50.0))
def test_moving_force_is_k_c_x1_plus_b_c_x2(mass, k_c, b_c, x1, x2):
    m, d = _model(mass, k_c, b_c)
    expected = max(0.0, k_c * x1 + b_c * x2)  # MuJoCo's contact cannot pull
    assert _force(m, d, x1, x2) == pytest.approx(expected, rel=1e-9, abs=1e-12 * k_c)


@settings(max_examples=25)
@given(mass=masses, k_c=stiffness, b_c=damping, u=st.floats(-200.0, 200.0))
def test_an_applied_force_leaks_only_the_minimum_impedance(mass, k_c, b_c, u):
    m, d = _model(mass, k_c, b_c)
    x1, x2 = 0.5, 0.1
    spring = k_c * x1 + b_c * x2
    leak = _force(m, d, x1, x2, u) - spring
    # f = k x + b v + d u: the leak is d u with d at MuJoCo's minimum impedance
    assert leak == pytest.approx(MIN_IMPEDANCE * u, rel=1e-6, abs=1e-9 * max(spring, 1.0))


@pytest.mark.parametrize(
    "mass,k_c,b_c", [(1.0, 10.0, 0.3), (0.002, 2.0, 0.05), (0.002, 2000.0, 2.0)]
)
def test_quasi_static_push_reads_k_c(mass, k_c, b_c):
    """A push ramped slowly to U and held: the penetration settles at U (1 - d) / k_c."""
    m, d = _model(mass, k_c, b_c, rate=50.0)  # a coarse rate: the step follows the period
    period = 2 * math.pi / math.sqrt(k_c / mass)
    U = 10.0
    ramp = 50 * period
    n = int(math.ceil(1.5 * ramp / m.opt.timestep))
    for i in range(n):
        t = i * m.opt.timestep
        d.qfrc_applied[0] = U * min(1.0, t / ramp)
        mujoco.mj_step(m, d)
    x1 = d.qpos[0] * 1e3
    assert abs(d.qvel[0] * 1e3) < 1e-3 * U / k_c / period
    assert U / x1 == pytest.approx(k_c / (1 - MIN_IMPEDANCE), rel=2e-3)


def test_trap_one_solref_is_per_unit_mass():
    """The 'obvious' SI solref (-k, -b) on the paper's 1000 kg arm is 1000 x too stiff."""
    cal = calibrate(1.0, 10.0, 0.3, 1000.0)
    assert cal.solref == (-10.0, -0.3)  # k_c / m: the same number in mm or in SI
    naive = point_mass_mjcf(cal).replace(
        f'solref="{cal.solref[0]!r} {cal.solref[1]!r}"', 'solref="-10000.0 -300.0"'
    )
    m, d = load_model(naive)
    assert _force(m, d, 0.1, 0.0) == pytest.approx(1000 * 10.0 * 0.1, rel=1e-9)


def test_trap_two_impedance_feeds_the_push_into_the_force():
    """With solimp d = 0.99 a quasi-static push reads 100 x the stiffness."""
    text = point_mass_mjcf(calibrate(1.0, 10.0, 0.3, 1000.0))
    si = " ".join(repr(v) for v in calibrate(1.0, 10.0, 0.3, 1000.0).solimp)
    m, d = load_model(text.replace(si, "0.99 0.99 0.001 0.5 2.0"))
    # at rest under a push of 10 N the force balances it where k x + 0.99 u = u
    f = _force(m, d, 0.01, 0.0, 10.0)
    assert f == pytest.approx(10.0 * 0.01 + 0.99 * 10.0, rel=1e-6)


def test_the_step_follows_the_contact_and_the_rate():
    steel = calibrate(0.002, 2000.0, 2.0, 500.0)
    assert steel.limit == "surface time constant"
    assert steel.timestep <= 2.0 / 2000.0 / 100.0 + 1e-18
    foam = calibrate(0.002, 2.0, 0.05, 500.0)
    assert foam.limit == "sample" and foam.steps_per_sample == 20
    paper = calibrate(1.0, 10.0, 0.3, 1000.0)
    assert paper.timestep * paper.steps_per_sample == pytest.approx(1e-3, rel=1e-12)


# ---------------------------------------------------------------------------
# agreement with the sampled loop


def _design(path):
    return file_design(load_config(None if path is None else os.path.join(ROOT, path))).design


#: (file, cases): certified starts and impacts of the export check, and starts outside the
#: certified set (2 and 10 x d_cert, bouncing starts): 21 cases in all, with the next test.
CASES = [
    (None, None),
    ("configs/robot_foam.yaml", None),
    ("configs/stiff.yaml", [("bouncing start", (-1.0, 0.0), 0, 3.0)]),
    ("configs/very_stiff.yaml", [("bouncing start", (-1.0, 0.0), 0, 2.0)]),
    ("configs/robot_steel.yaml", "steel"),
]


@pytest.mark.parametrize("path,cases", CASES, ids=lambda v: str(v)[:30])
def test_mujoco_agrees_with_the_sampled_loop(path, cases):
    d = _design(path)
    if cases == "steel":  # 200 MuJoCo steps per sample: three certified cases, 1 s each
        keep = ("start -0.5 d_cert", "impact 0.9 x2*", "free air at -x1_F in force control")
        cases = [(n, x0, q0, 1.0) for n, x0, q0, t in replay_cases(d) if n in keep]
    got = compare_engines(d, exported_python, cases)
    assert len(got.cases) >= 1
    for c in got.cases:
        assert c.mujoco["bounced"] == c.sampled["bounced"], c.name
        assert c.mujoco["jumps"] == c.sampled["jumps"], c.name
        for key, diff in c.differences.items():
            assert diff <= TOLERANCE, (c.name, key, diff)
    if cases is None or path.endswith("steel.yaml"):  # certified cases: no bounce in either
        assert got.ok and not got.certified_bounce


@pytest.mark.parametrize("frac", [2.0, 10.0])
def test_mujoco_agrees_outside_the_certified_set(frac):
    d = _design("configs/robot_foam.yaml")
    d_cert = certified_distance(d.loop_params(), d.x2_star).distance
    got = compare_engines(d, exported_python, [("start", (-frac * d_cert, 0.0), 0, 2.0)])
    assert got.agree, got.cases[0].differences


def test_steel_impact_converges_with_the_step():
    """On steel the first step in contact adds k_c v dt to the damper's b_c v: first order."""
    d = _design("configs/robot_steel.yaml")
    h = 1.0 / d.robot.rate
    errs = []
    for n in (40, 160):
        mj, s, cal = run_pair(d, exported_python, (-1.0, 0.0), 0, 0.3, timestep=h / n)
        errs.append(abs(mj.peak_force - s.peak_force) / s.peak_force)
    mj, s, cal = run_pair(d, exported_python, (-1.0, 0.0), 0, 0.3)
    calibrated = abs(mj.peak_force - s.peak_force) / s.peak_force
    assert errs[0] > 0.01 > calibrated  # 40 per sample misses 1 %; the calibrated step meets it
    assert errs[1] < errs[0]


def test_same_seed_same_run():
    d = _design("configs/robot_foam.yaml")
    robot = d.robot.with_contact("unilateral", d.k_c, d.f_c_d)
    p = d.loop_params()
    runs = [
        run_mujoco(p, robot, (-1.0, 0.0), 0, exported_python(d), t_max=0.5, sigma=0.2, seed=s)[0]
        for s in (3, 3, 4)
    ]
    assert runs[0].peak_force == runs[1].peak_force and runs[0].jumps == runs[1].jumps
    assert runs[0].final_x == runs[1].final_x
    assert runs[0].final_x != runs[2].final_x


# ---------------------------------------------------------------------------
# the command line


def _hforce(*args, env=None):
    return subprocess.run(
        [sys.executable, "-m", "hybridforce", *args], capture_output=True, text=True, cwd=ROOT,
        env=env, timeout=300,
    )  # fmt: skip


def test_simulate_mujoco_json_has_the_metrics_of_the_other_methods():
    a = _hforce(
        "simulate", "configs/robot_foam.yaml", "--method", "mujoco", "--json", "--t-max", "1"
    )
    b = _hforce("simulate", "configs/robot_foam.yaml", "--method", "sampled", "--contact",
                "unilateral", "--json", "--t-max", "1")  # fmt: skip
    assert a.returncode == b.returncode == 0, a.stderr
    ja, jb = json.loads(a.stdout), json.loads(b.stdout)
    assert set(jb) <= set(ja) and ja["method"] == "mujoco"
    assert ja["mujoco"]["steps_per_sample"] >= 20
    assert ja["bounced"] == jb["bounced"] and ja["jumps"] == jb["jumps"]
    assert ja["peak_force"] == pytest.approx(jb["peak_force"], rel=TOLERANCE)


def test_mujoco_on_hunt_crossley_is_one_line_exit_2():
    r = _hforce("simulate", "configs/robot_foam.yaml", "--method", "mujoco", "--contact",
                "hunt-crossley")  # fmt: skip
    assert r.returncode == 2
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert "hunt-crossley" in r.stderr


def test_without_the_extra_the_option_says_how_to_install(tmp_path):
    fake = tmp_path / "mujoco"
    fake.mkdir()
    (fake / "__init__.py").write_text("raise ImportError('no mujoco here')\n")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), ROOT])}
    r = _hforce("simulate", "--method", "mujoco", env=env)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "pip install 'hybridforce[mujoco]'" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_verify_engine_mujoco_reports_the_agreement():
    r = _hforce("verify", "configs/robot_foam.yaml", "--engine", "mujoco", "--json",
                "--impacts", "5", "--starts", "5")  # fmt: skip
    assert r.returncode == 0, r.stderr
    eng = json.loads(r.stdout)["engine"]
    assert eng["name"] == "mujoco" and eng["ok"] and eng["agree"]
    assert len(eng["cases"]) == 7 and not eng["certified_bounce"]


def test_verify_engine_bad_value_is_one_line_exit_2():
    r = _hforce("verify", "--engine", "drake")
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "--engine" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_export_mjcf_loads_and_reproduces_the_surface(tmp_path):
    out = tmp_path / "foam.xml"
    r = _hforce("export", "configs/robot_foam.yaml", "--lang", "mjcf", "-o", str(out), "--check",
                "--json")  # fmt: skip
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["ok"] and len(doc["probes"]) == 4
    text = out.read_text()
    assert "PER UNIT MASS" in text and "minimum" in text  # both traps explained
    d = _design("configs/robot_foam.yaml")
    m, _ = load_model(text)
    cal = calibrate(d.robot.mass, d.k_c, d.b_c, d.robot.rate)
    assert m.opt.timestep == pytest.approx(cal.timestep, rel=1e-12)
    assert tuple(m.geom_solref[0]) == pytest.approx(cal.solref, rel=1e-12)


ARM = os.path.join(ROOT, "hybridforce", "models", "planar_arm.xml")


def test_simulate_on_the_arm_reports_lambda_n_along_the_run():
    r = _hforce("simulate", "--method", "mujoco", "--model", ARM, "--json", "--t-max", "1",
                "--x0", "-0.2,0")  # fmt: skip
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    em = doc["arm"]["effective_mass"]
    assert em["min"] <= em["at_contact"] <= em["max"]
    assert doc["method"] == "mujoco" and not doc["bounced"]
    assert "outside the certified set" not in r.stderr  # 0.2 mm < d_cert = 0.303 mm


@pytest.mark.parametrize(
    "args,fragment",
    [
        (["--model", ARM], "--method mujoco"),
        (["--method", "sampled", "--model", ARM], "--method mujoco"),
        (["--method", "mujoco", "--model", "nowhere.xml"], "nowhere.xml"),
    ],
)
def test_bad_model_is_one_line_exit_2(args, fragment):
    r = _hforce("simulate", *args)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert fragment in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_a_mujoco_run_of_too_many_steps_is_refused_up_front():
    """robot_steel needs 200 MuJoCo steps per sample: 1000 s at 500 Hz is 1e8 steps."""
    r = _hforce("simulate", "configs/robot_steel.yaml", "--method", "mujoco", "--t-max", "1000")
    assert r.returncode == 2 and "Traceback" not in r.stderr
    line = r.stderr.strip().splitlines()
    assert len(line) == 1 and "--t-max" in line[0] and "MuJoCo steps" in line[0]


def test_surface_with_model_is_one_line_exit_2():
    r = _hforce("simulate", "--method", "mujoco", "--model", ARM, "--surface", "3,0.1")
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "--surface" in r.stderr and len(r.stderr.strip().splitlines()) == 1
