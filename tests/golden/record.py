"""Record the golden JSON outputs that ``tests/test_golden.py`` compares against.

Each case is one ``hforce`` command line, run in-process with typer's
``CliRunner`` from the repository root (so a config path in the output reads
as typed). One file per case, ``tests/golden/<name>.json``, holding the argv,
the exit code and the parsed JSON document printed on stdout.

Regenerate every case (after a change that is meant to move the numbers):

    python tests/golden/record.py

or only some of them:

    python tests/golden/record.py simulate_default sweep_default
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

from typer.testing import CliRunner

from hybridforce.cli.app import app

GOLDEN = Path(__file__).resolve().parent
REPO = GOLDEN.parents[1]

# name -> argv (without the program name; --json is part of every argv).
# The noise cases are shortened with --t-max: a noise cell costs about
# 0.06 s per simulated second whatever --runs is, and the whole golden test
# should stay near 20 s.
CASES: dict[str, list[str]] = {
    # (a) each command with its defaults
    "design_default": ["design", "--json"],
    "simulate_default": ["simulate", "--json"],
    "sweep_default": ["sweep", "--json"],
    "noise_default_short": ["noise", "--json", "--runs", "50", "--t-max", "2"],
    "verify_default": ["verify", "--json"],
    "basin_default": ["basin", "--json"],
    # (b) varied runs
    "simulate_disc_x0_-20": ["simulate", "--json", "--law", "disc", "--x0", "-20,0"],
    "simulate_threshold": ["simulate", "--json", "--law", "threshold"],
    "simulate_unilateral_x0_-5": [
        "simulate",
        "--json",
        "--contact",
        "unilateral",
        "--x0",
        "-5,0",
    ],
    "simulate_ivp": ["simulate", "--json", "--method", "ivp"],
    "simulate_stiff_x0_-0.5": ["simulate", "configs/stiff.yaml", "--json", "--x0", "-0.5,0"],
    "simulate_q0_1_x0_0.4": ["simulate", "--json", "--q0", "1", "--x0", "0.4,0"],
    "simulate_sigma_0.5_seed_3": ["simulate", "--json", "--sigma", "0.5", "--seed", "3"],
    "simulate_sigma_1_threshold_seed_1": [
        "simulate",
        "--json",
        "--sigma",
        "1",
        "--law",
        "threshold",
        "--seed",
        "1",
    ],
    "simulate_x0_-1_60_bounces": ["simulate", "--json", "--x0", "-1,60"],
    "simulate_very_stiff_disc_x0_-5_bounces": [
        "simulate",
        "configs/very_stiff.yaml",
        "--json",
        "--law",
        "disc",
        "--x0",
        "-5,0",
    ],
    "simulate_very_stiff_disc_j_max_3": [
        "simulate",
        "configs/very_stiff.yaml",
        "--json",
        "--law",
        "disc",
        "--x0",
        "-5,0",
        "--j-max",
        "3",
    ],
    "noise_three_laws_sigma_0_1_seed_2": [
        "noise",
        "--json",
        "--law",
        "hybrid,threshold,disc",
        "--sigma",
        "0,1",
        "--runs",
        "20",
        "--seed",
        "2",
        "--t-max",
        "3",
    ],
    "sweep_kc_5_50_unilateral": ["sweep", "--json", "--kc", "5,50", "--contact", "unilateral"],
    "sweep_kc_10_sampled": ["sweep", "--json", "--kc", "10", "--integrator", "sampled"],
    "basin_grid_12_both": ["basin", "--json", "--grid", "12", "--law", "both"],
    "basin_grid_10_q0_1": ["basin", "--json", "--grid", "10", "--q0", "1"],
    "verify_paper_printed": ["verify", "configs/paper_printed.yaml", "--json"],
    "design_very_stiff": ["design", "configs/very_stiff.yaml", "--json"],
    # (c) robot files, a box design, a fixed-design sweep (recorded before the layout move)
    "design_robot_foam": ["design", "configs/robot_foam.yaml", "--json"],
    "design_robot_steel": ["design", "configs/robot_steel.yaml", "--json"],
    "design_box": ["design", "tests/data/box.yaml", "--json"],
    "simulate_robot_foam": ["simulate", "configs/robot_foam.yaml", "--json"],
    "simulate_robot_steel_x0_-0.2": [
        "simulate",
        "configs/robot_steel.yaml",
        "--json",
        "--x0",
        "-0.2,0",
    ],
    "verify_robot_foam": ["verify", "configs/robot_foam.yaml", "--json"],
    "sweep_design_stiff": ["sweep", "--json", "--kc", "5,50", "--design", "configs/stiff.yaml"],
    "basin_robot_foam_grid_8": ["basin", "configs/robot_foam.yaml", "--json", "--grid", "8"],
    "noise_robot_foam_seed_4": [
        "noise",
        "configs/robot_foam.yaml",
        "--json",
        "--sigma",
        "0.2",
        "--runs",
        "10",
        "--seed",
        "4",
        "--t-max",
        "2",
    ],
}


def runner() -> CliRunner:
    """A runner that keeps stdout and stderr apart (as in tests/test_cli.py)."""
    try:
        return CliRunner(mix_stderr=False)  # type: ignore[call-arg]
    except TypeError:
        return CliRunner()


def run_case(argv: list[str]) -> tuple[int, object]:
    """Run ``hforce *argv`` in-process from the repository root.

    Returns the exit code and the JSON document parsed from stdout.
    """
    cwd = os.getcwd()
    os.chdir(REPO)
    try:
        result = runner().invoke(app, argv)
    finally:
        os.chdir(cwd)
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        raise RuntimeError(f"hforce {' '.join(argv)} raised {result.exception!r}")
    return result.exit_code, json.loads(result.stdout)


def record(name: str) -> Path:
    """Run case ``name`` and write ``tests/golden/<name>.json``."""
    argv = CASES[name]
    exit_code, output = run_case(argv)
    path = GOLDEN / f"{name}.json"
    document = {"argv": argv, "exit_code": exit_code, "output": output}
    path.write_text(json.dumps(document, indent=1) + "\n", encoding="utf-8")
    return path


def main(names: list[str]) -> int:
    unknown = [name for name in names if name not in CASES]
    if unknown:
        print(f"unknown case(s): {', '.join(unknown)}", file=sys.stderr)
        return 2
    for name in names or list(CASES):
        path = record(name)
        print(f"{path.relative_to(REPO)}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
