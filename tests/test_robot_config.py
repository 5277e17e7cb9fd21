"""The robot's keys in a file: each class of bad input has its own test; rate_min is checked by simulation."""

from __future__ import annotations

import json
import math

import pytest

from hybridforce.config.load import config_from_mapping, load_config
from hybridforce.core.robot import Robot, SensorFilter
from hybridforce.errors import ConfigError
from hybridforce.studies.robotcheck import _passes, rate_min, robot_cases
from hybridforce.studies.verify import verify
from hybridforce.synthesis.design import design

BASE = {"environment": {"k_c": 10.0, "b_c": 0.3}, "setpoint": {"f_c_d": 5.0}}


def _with(**sections) -> dict:
    out = {k: dict(v) for k, v in BASE.items()}
    for name, body in sections.items():
        out.setdefault(name, {}).update(body)
    return out


def _problems(data) -> list:
    with pytest.raises(ConfigError) as e:
        config_from_mapping(data, "robot.yaml")
    return e.value.problems


def _keys(data) -> list[str]:
    return [p.key for p in _problems(data)]


# ---------------------------------------------------------------------------
# good input


def test_no_robot_keys_is_the_ideal_robot():
    assert config_from_mapping(BASE).robot == Robot()
    assert config_from_mapping(BASE).robot.ideal


def test_every_robot_key_is_read():
    cfg = config_from_mapping(
        _with(
            environment={"model": "hunt-crossley", "n": 1.5, "alpha": 1e-4},
            plant={"mass": 0.002},
            controller={"rate": 500.0, "delay_samples": 2.0},
            sensor={"cutoff": 30.0, "bias": 0.1},
            actuator={"u_max": 50.0},
        )
    )
    r = cfg.robot
    assert (r.mass, r.rate, r.delay_at(500.0), r.bias, r.u_max) == (0.002, 500.0, 0.004, 0.1, 50.0)
    assert r.filter == SensorFilter("lowpass", cutoff=30.0)
    assert math.isclose(r.filter.alpha(500.0), 1 - math.exp(-2 * math.pi * 30 / 500))
    params = dict(r.contact_params)
    # matched to Kelvin-Voigt: the same spring force at x1_F
    x1_F = 5.0 / 10.0
    assert math.isclose(params["k"] * x1_F**1.5, 10.0 * x1_F)
    assert (params["n"], params["alpha"]) == (1.5, 1e-4)
    assert not r.ideal


def test_filter_kind_is_inferred_and_coefficient_read_as_ros_writes_it():
    cfg = config_from_mapping(_with(controller={"rate": 100.0}, sensor={"coefficient": 0.05}))
    assert cfg.robot.filter.kind == "lowpass" and cfg.robot.filter.alpha(100.0) == 0.05
    cfg = config_from_mapping(_with(controller={"rate": 100.0}, sensor={"samples": 100}))
    assert cfg.robot.filter == SensorFilter("moving-average", samples=100)


def test_design_output_keeps_the_robot(tmp_path):
    from hybridforce.config.load import dump_config_yaml

    cfg = config_from_mapping(
        _with(plant={"mass": 0.5}, controller={"rate": 800.0}, actuator={"u_max": 40.0})
    )
    d = design(cfg)
    path = tmp_path / "d.yaml"
    path.write_text(dump_config_yaml(d.to_config_mapping()), encoding="utf-8")
    again = load_config(path)
    assert again.robot == cfg.robot
    assert design(again).controller_dict() == d.controller_dict()


# ---------------------------------------------------------------------------
# bad input: one test per class


def test_unknown_contact_model_is_named_with_a_suggestion():
    (p,) = _problems(_with(environment={"model": "hunt-crosley"}))
    assert p.key == "environment.model" and "hunt-crossley" in p.hint


def test_unknown_filter_kind():
    problems = _problems(_with(controller={"rate": 100.0}, sensor={"filter": "kalman"}))
    assert [p.key for p in problems] == ["sensor.filter"]


def test_filter_without_its_parameter():
    assert _keys(_with(controller={"rate": 100.0}, sensor={"filter": "lowpass"})) == [
        "sensor.filter"
    ]


def test_parameter_of_another_filter():
    keys = _keys(
        _with(controller={"rate": 100.0}, sensor={"filter": "lowpass", "cutoff": 5.0, "samples": 4})
    )
    assert keys == ["sensor.samples"]


def test_cutoff_and_coefficient_together():
    assert "sensor.coefficient" in _keys(
        _with(controller={"rate": 100.0}, sensor={"cutoff": 5.0, "coefficient": 0.1})
    )


def test_non_integer_moving_average():
    assert _keys(_with(controller={"rate": 100.0}, sensor={"samples": 2.5})) == ["sensor.samples"]


@pytest.mark.parametrize(
    "section, key",
    [
        ("controller", "delay"),
        ("controller", "delay_samples"),
        ("sensor", "bias"),
        ("sensor", "cutoff"),
    ],
)
def test_sampled_keys_need_a_rate(section, key):
    problems = _problems(_with(**{section: {key: 0.01}}))
    assert [p.key for p in problems] == [f"{section}.{key}"]
    assert "controller.rate" in problems[0].expected


def test_delay_twice():
    keys = _keys(_with(controller={"rate": 100.0, "delay": 0.01, "delay_samples": 1.0}))
    assert keys == ["controller.delay_samples"]


def test_hunt_crossley_parameters_on_another_model():
    assert _keys(_with(environment={"n": 1.5})) == ["environment.n"]


@pytest.mark.parametrize(
    "section, key, value",
    [
        ("plant", "mass", 0.0),
        ("plant", "mass", -1.0),
        ("controller", "rate", 0.5),
        ("controller", "delay", -0.1),
        ("sensor", "coefficient", 1.5),
        ("actuator", "u_max", 0.0),
        ("environment", "n", 0.5),
    ],
)
def test_robot_values_outside_their_ranges(section, key, value):
    extra = {"controller": {"rate": 100.0}} if section == "sensor" else {}
    if section == "environment":
        extra = {"environment": {"model": "hunt-crossley"}}
    data = _with(**extra)
    data.setdefault(section, {})[key] = value
    assert _keys(data) == [f"{section}.{key}"]


def test_bad_robot_file_is_exit_2_with_one_line(tmp_path):
    from typer.testing import CliRunner

    from hybridforce.cli.app import app

    f = tmp_path / "robot.yaml"
    f.write_text(
        "environment: {k_c: 10.0, b_c: 0.3}\nsetpoint: {f_c_d: 5.0}\nplant: {mass: -2.0}\n",
        encoding="utf-8",
    )
    r = CliRunner().invoke(app, ["design", str(f)])
    assert r.exit_code == 2
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert len(lines) == 1, lines
    assert lines[0].startswith(f"hforce: error: {f}:3: plant.mass: expected"), lines[0]
    assert "found -2.0" in lines[0]


# ---------------------------------------------------------------------------
# rate_min, checked by simulation just above and just below


@pytest.mark.parametrize(
    "robot",
    [Robot(), Robot(filter=SensorFilter("lowpass", cutoff=15.0), delay_samples=1.0)],
    ids=["ideal", "filter-and-delay"],
)
def test_rate_min_passes_just_above_and_fails_just_below(robot):
    d = design(config_from_mapping(BASE))
    rm = rate_min(d, robot, n=2)
    assert rm.rate is not None and not rm.at_bottom
    cases = robot_cases(d, 2, 2)
    assert _passes(d, robot.at_rate(rm.rate * 1.001), "hybrid", cases)
    assert not _passes(d, robot.at_rate(rm.rate / (1 + rm.tol) ** 1.5), "hybrid", cases)


def test_verify_reports_the_robot_and_json_keys(tmp_path):
    cfg = config_from_mapping(
        _with(plant={"mass": 1.0}, controller={"rate": 200.0}, sensor={"cutoff": 40.0})
    )
    rep = verify(cfg, impacts=5, starts=5, robot_runs=3, with_rate_min=True)
    doc = json.loads(json.dumps(rep.to_dict()))
    assert set(doc["robot"]) >= {"mass", "rate", "delay", "filter", "bias", "u_max", "contact"}
    assert doc["rate_min"]["rate"] is not None
    names = [c["name"] for c in doc["checks"]]
    assert any(n.startswith("robot:") for n in names)
    assert doc["evidence"]["robot"]["worst"]["x0"]


def test_design_with_a_robot_runs_the_robot_checks_as_verify_does():
    from typer.testing import CliRunner

    from hybridforce.cli.app import app

    r = CliRunner().invoke(app, ["design", "configs/robot_foam.yaml", "--json"])
    doc = json.loads(r.output)
    robot_checks = [c for c in doc["checks"] if c["name"].startswith("robot:")]
    assert len(robot_checks) == 3 and doc["rate_min"]["rate"] is not None
    assert r.exit_code == (0 if doc["ok"] else 1) and doc["ok"] == all(
        c["passed"] for c in doc["checks"]
    )
    v = json.loads(
        CliRunner()
        .invoke(
            app,
            ["verify", "configs/robot_foam.yaml", "--json", "--impacts", "11", "--starts", "11"],
        )
        .output
    )
    assert {c["name"]: c["passed"] for c in robot_checks} == {
        c["name"]: c["passed"] for c in v["checks"] if c["name"].startswith("robot:")
    }
