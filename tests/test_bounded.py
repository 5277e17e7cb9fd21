"""Bounded work for every combination of options inside the supported ranges (issue 24).

Each case that used to run past 120 s (or past 5 GB) is now either refused up
front, exit 2 with one line naming the keys whose product is the limit, or
completes. A subprocess ``timeout=`` is only a hang guard, never a timing
assertion. The memory estimate of ``simulate`` is checked against the peak
RSS of a run large enough that its own memory dominates.
"""

from __future__ import annotations

import math
import os
import random
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from hybridforce.config.load import load_config
from hybridforce.studies.robotcheck import WORK_LIMIT, robot_cases, robot_work
from hybridforce.synthesis.design import design

REPO = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "PYTHONPATH": str(REPO), "OPENBLAS_NUM_THREADS": "1"}
FOAM = yaml.safe_load((REPO / "configs" / "robot_foam.yaml").read_text())
GUARD = 600  # s: a hang guard only


def _hforce(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "hybridforce", *args],
        capture_output=True, text=True, env=ENV, timeout=GUARD,
    )  # fmt: skip


def _file(tmp_path: Path, data: dict, name: str = "c.yaml") -> str:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    return str(path)


def _foam(**changes) -> dict:
    data = {k: dict(v) for k, v in FOAM.items()}
    for dotted, value in changes.items():
        section, key = dotted.split("__")
        if value is None:
            data[section].pop(key, None)
        else:
            data[section][key] = value
    return data


def _refused(r: subprocess.CompletedProcess, *fragments: str) -> None:
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert "Traceback" not in r.stderr
    for fragment in fragments:
        assert fragment in lines[0], lines[0]


@pytest.mark.parametrize("command", ["design", "simulate", "verify"])
def test_rate_1e7_is_outside_the_supported_range(command: str, tmp_path: Path) -> None:
    r = _hforce(command, _file(tmp_path, _foam(controller__rate=1e7)))
    _refused(r, "controller.rate", "[1, 1e+06]")


def test_a_delay_line_past_1e4_samples_names_delay_times_rate(tmp_path: Path) -> None:
    cfg = _foam(controller__rate=1e6, controller__delay_samples=None, controller__delay=10.0)
    _refused(
        _hforce("design", _file(tmp_path, cfg)), "controller.delay", "controller.rate", "1e+07"
    )


def test_a_delay_of_1e4_samples_runs_on_the_scalar_path(tmp_path: Path) -> None:
    cfg = _foam(controller__rate=10000.0, controller__delay_samples=10000)
    r = _hforce("simulate", _file(tmp_path, cfg), "--t-max", "2", "--json")
    assert r.returncode in (0, 1), r.stderr


@pytest.mark.parametrize("command", ["design", "verify", "simulate"])
def test_a_1e_3_hz_cutoff_completes(command: str, tmp_path: Path) -> None:
    r = _hforce(command, _file(tmp_path, _foam(sensor__cutoff=1e-3)))
    assert r.returncode in (0, 1), r.stderr


def test_a_moving_average_of_1e5_samples_at_1e6_hz_is_refused_by_its_work(
    tmp_path: Path,
) -> None:
    cfg = _foam(
        controller__rate=1e6, sensor__filter="moving-average", sensor__cutoff=None,
        sensor__samples=100000,
    )  # fmt: skip
    _refused(_hforce("design", _file(tmp_path, cfg)), "controller.rate", "units of work")


HC_TINY = {
    "environment": {"k_c": 2.0, "b_c": 0.05, "model": "hunt-crossley", "k": 1e9},
    "setpoint": {"f_c_d": 10.0},
    "plant": {"mass": 1e-9},
}


@pytest.mark.parametrize("command", ["design", "verify", "simulate"])
def test_hunt_crossley_with_a_tiny_mass_and_the_largest_k_names_k_over_m(
    command: str, tmp_path: Path
) -> None:
    _refused(_hforce(command, _file(tmp_path, HC_TINY)), "environment.k", "rad/s", "plant.mass")


def test_verify_on_a_hunt_crossley_box_is_within_the_work_budget(tmp_path: Path) -> None:
    # the 35 surfaces' robot runs, counted in work units, as verify_box refuses them
    cfg = {
        "environment": {"k_c": [1.0, 4.0], "b_c": 0.05, "model": "hunt-crossley"},
        "setpoint": {"f_c_d": 10.0},
        "plant": {"mass": 0.002},
    }
    d = design(load_config(_file(tmp_path, cfg)))
    assert 35 * robot_work(d, d.robot, robot_cases(d, 5, 5)) <= WORK_LIMIT
    stiff = {**cfg, "environment": {**cfg["environment"], "k_c": [1e4, 4e4]}}
    _refused(_hforce("verify", _file(tmp_path, stiff, "b.yaml")), "every surface", "units of work")


def test_a_slowly_landing_design_is_refused_naming_the_run_length(tmp_path: Path) -> None:
    cfg = {
        "environment": {"k_c": 1.7e5, "b_c": 0.3},
        "setpoint": {"f_c_d": 9e-4},
        "controller": {"k_d": 2.6e4},
        "plant": {"mass": 27.0},
    }
    path = _file(tmp_path, cfg)
    _refused(_hforce("design", path), "the runs' length", "rate_min", "--no-rate-min")
    assert _hforce("design", path, "--no-rate-min").returncode in (0, 1)


def _random_config(rng: random.Random) -> dict:
    def log(lo: float, hi: float) -> float:
        return float(f"{math.exp(rng.uniform(math.log(lo), math.log(hi))):.3g}")

    cfg: dict = {
        "environment": {"k_c": log(1e-4, 1e7), "b_c": log(1e-6, 1e4)},
        "setpoint": {"f_c_d": log(1e-6, 1e6)},
        "controller": {"k_p": log(1e-6, 1e8), "k_d": log(1e-6, 1e6)},
        "plant": {"mass": log(1e-9, 1e6)},
    }
    if rng.random() < 0.5:
        cfg["controller"]["rate"] = log(1.0, 1e6)
    return cfg


@pytest.mark.parametrize("seed", range(4))
def test_design_on_random_configurations_completes_or_is_refused(seed: int, tmp_path: Path) -> None:
    cfg = _random_config(random.Random(seed))
    r = _hforce("design", _file(tmp_path, cfg), "--json")
    assert r.returncode in (0, 1, 2), r.stderr
    assert "Traceback" not in r.stderr
    if r.returncode == 2:
        assert len(r.stderr.strip().splitlines()) == 1, r.stderr


def test_sweep_points_past_the_row_limit_are_refused(tmp_path: Path) -> None:
    path = _file(tmp_path, {"sweep": {"k_c": "1..1000", "points": 10**7}})
    _refused(_hforce("sweep", path), "sweep.points", "[1, 1000]")
    _refused(_hforce("report", "-o", str(tmp_path / "r.html"), "--sweep", path), "sweep.points")


def test_a_k_c_list_past_the_row_limit_is_refused(tmp_path: Path) -> None:
    path = _file(tmp_path, {"sweep": {"k_c": [1.0 + i for i in range(1001)]}})
    _refused(_hforce("sweep", path), "sweep.k_c", "at most 1000")


_PEAK = (
    # VmHWM, the peak RSS of this process's own memory map (reset at exec); ru_maxrss would
    # start from the parent's RSS at fork (Linux keeps the high-water mark across exec), so a
    # child of a large pytest process would report at least that
    "import atexit, sys\n"
    "def peak():\n"
    "    for line in open('/proc/self/status'):\n"
    "        if line.startswith('VmHWM:'):\n"
    "            sys.stderr.write('peak ' + line.split()[1] + '\\n')\n"
    "atexit.register(peak)\n"
    "sys.argv = ['hforce', *sys.argv[1:]]\n"
    "from hybridforce.cli.app import main\n"
    "main()\n"
)


def _peak_kib(*args: str) -> int:
    r = subprocess.run(
        [sys.executable, "-c", _PEAK, *args], capture_output=True, text=True, env=ENV,
        timeout=GUARD,
    )  # fmt: skip
    assert r.returncode in (0, 1), r.stderr
    return int(r.stderr.strip().splitlines()[-1].split()[1])


def test_the_memory_estimate_of_simulate_csv_is_within_30_percent_of_the_peak(
    tmp_path: Path,
) -> None:
    path = _file(tmp_path, _foam(controller__rate=10000.0))
    # the same run without a dense output keeps no samples: the difference is the samples' memory
    base = _peak_kib("simulate", path, "--t-max", "100", "--json")
    peak = _peak_kib("simulate", path, "--t-max", "100", "--csv", str(tmp_path / "o.csv"))
    measured = (peak - base) * 1024
    # the estimate, as --max-memory reports it: refused just below it, accepted above
    r = _hforce("simulate", path, "--t-max", "100", "--csv", str(tmp_path / "p.csv"),
                "--max-memory", "1M")  # fmt: skip
    text = r.stderr.split("needs about ")[1].split(";")[0]
    value, unit = text.split()
    estimate = float(value) * {"MiB": 1 << 20, "GiB": 1 << 30, "KiB": 1 << 10}[unit]
    assert abs(estimate - measured) <= 0.3 * measured, (estimate, measured)


@pytest.mark.parametrize(
    "changes,args",
    [
        (
            {
                "controller__rate": 1e6,
                "sensor__filter": "moving-average",
                "sensor__samples": 1000,
                "sensor__cutoff": None,
            },
            [],
        ),
        ({"controller__rate": 1e6}, ["--sigma", "0.5"]),
    ],
    ids=["a long moving average at 1 MHz", "noise at 1 MHz"],
)
def test_simulate_off_the_fast_path_is_refused_by_its_work(tmp_path, changes, args):
    """10 s at 1 MHz on the scalar path (75 units a sample) is past the work limit: refused."""
    r = _hforce("simulate", _file(tmp_path, _foam(**changes)), *args)
    _refused(r, "controller.rate", "simulate within")
    assert "--t-max" in r.stderr


def _estimate(r: subprocess.CompletedProcess) -> float:
    text = r.stderr.split("needs about ")[1].split(";")[0]
    value, unit = text.split()
    return float(value) * {"MiB": 1 << 20, "GiB": 1 << 30, "KiB": 1 << 10}[unit]


@pytest.mark.parametrize("output", [[], ["--csv", "b.csv"], ["--plot", "b.png"]],
                         ids=["json", "csv", "plot"])  # fmt: skip
def test_the_memory_estimate_of_basin_is_within_30_percent_of_the_peak(tmp_path, output):
    """basin on 600 x 1200 starts (7.2e5 runs): the estimate against VmHWM over a tiny grid's."""
    if "--plot" in output:
        pytest.importorskip("matplotlib")
    out = [str(tmp_path / a) if a.endswith((".csv", ".png")) else a for a in output]
    base = _peak_kib("basin", "--grid", "4", "--t-max", "1", "--json")
    peak = _peak_kib("basin", "--grid", "600", "--t-max", "1", *(out or ["--json"]))
    measured = (peak - base) * 1024
    estimate = _estimate(_hforce("basin", "--grid", "600", "--t-max", "1", *(out or ["--json"]),
                                 "--max-memory", "1M"))  # fmt: skip
    assert abs(estimate - measured) <= 0.3 * measured, (estimate, measured)
