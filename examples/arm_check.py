"""Does the 1-DOF certificate hold on the shipped MuJoCo arm? (docs/mujoco.md, "The arm").

Runs :func:`hybridforce.studies.arm_check.arm_rows` on the shipped arm's example
design (hybridforce/models/planar_arm.yaml) with hforce's exported Python
controller, every variant of :data:`~hybridforce.studies.arm_check.VARIANTS`,
prints the Markdown table of docs/mujoco.md and draws its figure.

Run from the repository root: ``python examples/arm_check.py [FIGURE.png]``
(default docs/mujoco_arm.png). Needs the mujoco and plot extras.
"""

from __future__ import annotations

import sys
import time

from hybridforce.config.load import load_config
from hybridforce.core.arm import load_model, shipped_arm, shipped_design
from hybridforce.output.export import python_source
from hybridforce.output.plots.arm import plot_arm_rows
from hybridforce.studies.arm_check import VARIANTS, arm_masses, arm_rows, design_for_mass
from hybridforce.studies.export_check import exported_controller
from hybridforce.synthesis.design import design


def factory(d, law, rate):
    """hforce's Python export of ``d``, a fresh controller."""
    ns: dict = {}
    exec(python_source(exported_controller(d, law)), ns)
    return ns["HybridForceController"]()


def _f(x, fmt="{:.3g}"):
    return "–" if x is None else fmt.format(x)


def main(figure: str = "docs/mujoco_arm.png") -> None:
    cfg = load_config(shipped_design())
    d = design(cfg)
    pose = cfg.plant.mass_from.pose
    masses = arm_masses(load_model(shipped_arm()), pose)
    print(f"design: mass {d.robot.mass * 1000:.4g} kg, d_cert {d.certified.distance:.4g} mm, "
          f"x2* {d.x2_star:.4g} mm/s; Lambda_held {masses['lambda_held']:.4g} kg")  # fmt: skip
    t0 = time.perf_counter()
    rows = arm_rows(d, factory, pose=pose, variants=tuple(VARIANTS))
    print(
        f"{len(rows)} arm runs and {2 * len(rows)} 1-DOF runs in {time.perf_counter() - t0:.1f} s\n"
    )
    print("| variant | start | bounce arm / 1-DOF | impact v (mm/s) arm / 1-DOF | peak force (N) "
          "arm / 1-DOF / held | settling (s) arm / 1-DOF / held | Lambda_n (kg) min..max |")  # fmt: skip
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        a, o, h = r.arm, r.one_dof, r.one_dof_held
        start = f"(-{r.at:.3g}, 0)" if r.kind == "start" else f"(0, {r.at:.3g})"
        print(
            f"| {r.variant} | {start} | {a.bounces} / {o.bounces} | "
            f"{_f(a.impact_velocity, '{:.4g}')} / {_f(o.impact_velocity, '{:.4g}')} | "
            f"{a.peak_force:.3f} / {o.peak_force:.3f} / {h.peak_force:.3f} | "
            f"{_f(a.settling_time)} / {_f(o.settling_time)} / {_f(h.settling_time)} | "
            f"{r.effective_mass[1]:.4f}..{r.effective_mass[2]:.4f} |"
        )
    lam_max = max(r.effective_mass[2] for r in rows if r.variant == "shipped")
    for name, mass in (("largest Lambda_n", lam_max), ("Lambda_held", masses["lambda_held"])):
        dm = design_for_mass(cfg, mass / 1000.0)
        margin = arm_rows(dm, factory, pose=pose, n_starts=2, n_impacts=2, label=name)
        worst = max(r.arm.peak_force for r in margin)
        print(f"\nmargin: designed for {name} = {mass:.4g} kg: ok {dm.ok}, d_cert "
              f"{dm.certified.distance:.4g} mm, x2* {dm.x2_star:.4g} mm/s; on the arm "
              f"{sum(r.arm.bounced for r in margin)} of {len(margin)} bounce, peak {worst:.3f} N")  # fmt: skip
    plot_arm_rows(
        rows, figure, title="shipped arm, planar_arm.yaml: arm (markers) vs 1-DOF (lines)"
    )
    print(f"\nwrote {figure}")


if __name__ == "__main__":
    main(*sys.argv[1:])
