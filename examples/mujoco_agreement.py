"""MuJoCo against hforce's sampled loop: the tables of docs/mujoco.md, regenerated.

    python examples/mujoco_agreement.py            # agreement, convergence and timing tables

Every shipped design's certified cases (the export check's: starts at 0.1,
0.5 and 0.9 d_cert, impacts at 0.5 and 0.9 x2*, two starts in force control)
and starts outside the certified set (2 and 10 d_cert, and (-1, 0)) run in
MuJoCo (the exported controller on MuJoCo's contact) and in the sampled loop
with the unilateral contact. Needs the ``mujoco`` extra.
"""

from __future__ import annotations

import os
import time

from hybridforce.config.load import load_config
from hybridforce.output.export import exported_python
from hybridforce.simulation.mujoco_loop import run_mujoco
from hybridforce.simulation.robot_loop import run_robot
from hybridforce.studies.engines import compare_engines, run_pair
from hybridforce.studies.export_check import replay_cases
from hybridforce.studies.run import file_design
from hybridforce.synthesis.certify import certified_distance

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FILES = [None, "configs/stiff.yaml", "configs/very_stiff.yaml", "configs/robot_foam.yaml",
         "configs/robot_steel.yaml"]  # fmt: skip


def _design(path):
    return file_design(load_config(None if path is None else os.path.join(ROOT, path))).design


def _g(x):
    return "-" if x is None else f"{x:.4g}"


def agreement() -> None:
    print("| design | case | bounced (MuJoCo / sampled) | switches | impact (mm/s) | peak f_c (N) "
          "| final f_c (N) | largest difference |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|")
    n = agree = 0
    for path in FILES:
        d = _design(path)
        d_cert = certified_distance(d.loop_params(), d.x2_star).distance
        cases = [(c, x0, q0, min(t, 3.0)) for c, x0, q0, t in replay_cases(d)
                 if c.startswith(("start -0.5", "impact 0.9"))]  # fmt: skip
        cases += [("start -2 d_cert", (-2 * d_cert, 0.0), 0, 3.0),
                  ("start -10 d_cert", (-10 * d_cert, 0.0), 0, 3.0),
                  ("start (-1, 0)", (-1.0, 0.0), 0, 3.0)]  # fmt: skip
        got = compare_engines(d, exported_python, cases)
        for c in got.cases:
            m, s = c.mujoco, c.sampled
            n += 1
            agree += c.agree
            print(
                f"| {path or 'worked example'} | {c.name} | "
                f"{'yes' if m['bounced'] else 'no'} / {'yes' if s['bounced'] else 'no'} | "
                f"{m['jumps']} / {s['jumps']} | {_g(m['impact_velocity'])} / "
                f"{_g(s['impact_velocity'])} | {_g(m['peak_force'])} / {_g(s['peak_force'])} | "
                f"{_g(m['final_force'])} / {_g(s['final_force'])} | "
                f"{100 * max(c.differences.values()):.3g} %{'' if c.agree else ' (NO)'} |"
            )
    print(f"\n{agree} of {n} cases agree (same verdicts and switches, 1 % on impact, peak, final).")


def convergence() -> None:
    d = _design("configs/robot_steel.yaml")
    h = 1.0 / d.robot.rate
    print("\n| MuJoCo steps per sample | step (s) | peak f_c (N) | sampled loop (N) | difference "
          "| bound k_c dt / b_c |")  # fmt: skip
    print("|---|---|---|---|---|---|")
    for n in (10, 20, 40, 80, 200, 400, 800):
        mj, s, cal = run_pair(d, exported_python, (-1.0, 0.0), 0, 0.3, timestep=h / n)
        diff = (mj.peak_force - s.peak_force) / s.peak_force
        print(
            f"| {n} | {h / n:.3g} | {mj.peak_force:.6g} | {s.peak_force:.6g} | {100 * diff:.3g} % "
            f"| {100 * d.k_c * h / n / d.b_c:.3g} % |"
        )


def timing() -> None:
    print("\n| design | run | MuJoCo (s) | sampled (s) | ratio | steps per sample |")
    print("|---|---|---|---|---|---|")
    for path in (None, "configs/robot_foam.yaml", "configs/robot_steel.yaml"):
        d = _design(path)
        robot = d.robot.at_rate(d.robot.rate or 1000.0).with_contact("unilateral", d.k_c, d.f_c_d)
        p = d.loop_params()
        t0 = time.perf_counter()
        _, cal = run_mujoco(p, robot, (-1.0, 0.0), 0, exported_python(d), t_max=5.0)
        mj = time.perf_counter() - t0
        t0 = time.perf_counter()
        run_robot(p, robot, (-1.0, 0.0), 0, t_max=5.0)
        sampled = time.perf_counter() - t0
        print(f"| {path or 'worked example'} | 5 s from (-1, 0) | {mj:.3g} | {sampled:.3g} | "
              f"{mj / sampled:.0f} | {cal.steps_per_sample} |")  # fmt: skip


if __name__ == "__main__":
    agreement()
    convergence()
    timing()
