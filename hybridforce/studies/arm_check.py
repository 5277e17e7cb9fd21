"""Does the 1-DOF certificate hold on an arm? The certified starts and impacts, on MuJoCo's arm.

A design (Section V) certifies the paper's loop: one mass m along the
normal. On an arm (:mod:`hybridforce.simulation.mujoco_arm`) the mass along
the normal is Lambda_n(q), which changes along the approach; the tangential
and orientation PD couple into the normal through the arm's inertia; the
joints are damped. :func:`arm_rows` runs each certified start (-d, 0),
0 < d <= d_cert, and each impact (0, v), 0 < v <= x2* (the design's
``bounds``; :func:`hybridforce.studies.robotcheck.robot_cases`) twice: on
the arm, and in hforce's 1-DOF sampled loop on unilateral contact with the
design's mass (:func:`hybridforce.simulation.robot_loop.run_robot`), and
puts the bounce verdicts, impact velocities, peak forces, settling times and
the range of Lambda_n side by side. ``variants`` vary one thing at a time:
the joint damping set to 0, tangential friction between tip and table.

:func:`arm_masses` gives the masses the normal can see at a pose: Lambda_n
(the other task directions free) and Lambda_held, the normal entry of the
task-space inertia (J M^-1 J^T)^-1 (the tangential position and the angle
held rigidly, as a stiff PD does); a design for the larger one is the margin
:func:`arm_rows` can be run with (``mass``).

:func:`simulate_arm_file` is what ``hforce simulate FILE --method mujoco``
runs: the file's design on the arm from one start, as a
:class:`~hybridforce.simulation.results.SimulationResult` with the same
metrics as every other method, and the arm's own numbers as a JSON dict.

Units: mm, mm/s, N, s; masses in kg where said, else N s^2/mm.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from hybridforce.config.load import load_config
from hybridforce.config.model import Config
from hybridforce.core.arm import effective_mass, load_model, shipped_arm, shipped_design, solve_pose
from hybridforce.simulation.mujoco_arm import ArmInfo, arm_model, arm_task_inertia, run_arm
from hybridforce.simulation.options import RunOptions
from hybridforce.simulation.results import SimulationResult
from hybridforce.simulation.robot_loop import RobotRun, robot_result, run_robot
from hybridforce.studies.robotcheck import robot_cases
from hybridforce.studies.run import DEFAULT_START
from hybridforce.synthesis.design import Design, design

__all__ = [
    "VARIANTS",
    "ArmFileRun",
    "ArmRow",
    "RunSummary",
    "arm_masses",
    "arm_rows",
    "arm_setup",
    "design_for_mass",
    "simulate_arm_file",
]

#: One thing changed at a time: name -> keyword arguments of :func:`run_arm`.
VARIANTS: dict[str, dict[str, Any]] = {
    "shipped": {},
    "no joint damping": {"joint_damping": 0.0},
    "friction 0.5": {"friction": 0.5},
    "PD on held inertia": {"pd_on": "held"},
    "PD on held inertia, no joint damping": {"pd_on": "held", "joint_damping": 0.0},
}

#: A factory of fresh controllers: (design, law, rate) -> an object with reset and step.
ControllerFactory = Callable[[Design, str, float], Any]


@dataclass(frozen=True)
class RunSummary:
    """The metrics of one run that the comparison puts side by side (mm/s, N, s)."""

    bounced: bool
    bounces: int
    impact_velocity: float | None
    peak_force: float
    settling_time: float | None
    final_force: float

    @classmethod
    def of(cls, r: RobotRun) -> RunSummary:
        """The summary of a run.

        Parameters
        ----------
        r : RobotRun
            The run.

        Returns
        -------
        RunSummary
        """
        return cls(
            r.bounced, r.bounces, r.impact_velocity, r.peak_force, r.settling_time, r.final_force
        )


@dataclass(frozen=True)
class ArmRow:
    """One certified start on the arm and in the 1-DOF loop.

    Attributes
    ----------
    variant : str
        A key of :data:`VARIANTS` (or ``margin`` names): what was changed.
    kind : str
        ``start`` (-d, 0) or ``impact`` (0, v).
    at : float
        d (mm) or v (mm/s).
    x0 : (float, float)
        The start.
    t_max : float
        The runs' length (s).
    arm, one_dof : RunSummary
        The arm's run and the 1-DOF loop's (the design's mass).
    one_dof_held : RunSummary
        The 1-DOF loop with the mass Lambda_held (:func:`arm_masses`) at the contact
        pose: the normal's mass with the tangential position and the angle held.
    effective_mass : (float, float, float)
        Lambda_n (kg) at the first contact, its min and max over the arm's run.
    drift, tilt : float
        The tool's largest tangential (mm) and orientation (rad) error.
    """

    variant: str
    kind: str
    at: float
    x0: tuple[float, float]
    t_max: float
    arm: RunSummary
    one_dof: RunSummary
    one_dof_held: RunSummary
    effective_mass: tuple[float, float, float]
    drift: float
    tilt: float

    @property
    def agrees(self) -> bool:
        """The arm and the 1-DOF loop give the same bounce verdict."""
        return self.arm.bounced == self.one_dof.bounced


def arm_setup(cfg: Config, model: Any = None) -> tuple[Any, str, np.ndarray, list[str]]:
    """The arm a file's design runs on: model, site, contact pose, and notes.

    ``model`` given wins; else the file's ``plant.mass_from`` model; else the
    shipped arm. The pose is ``plant.mass_from``'s when its model is the one
    run, else the shipped arm's contact pose (the tool vertical on the table
    at x = 0.35 m).

    Parameters
    ----------
    cfg : Config
        The file.
    model : str, Path or None
        An MJCF file to run instead.

    Returns
    -------
    (mujoco.MjModel, str, numpy.ndarray, list of str)
    """
    ref = cfg.plant.mass_from
    notes: list[str] = []
    if model is None:
        path = ref.path if ref is not None else str(shipped_arm())
    else:
        path = os.path.abspath(os.fspath(model))
    m = load_model(path)
    if ref is not None and os.path.samefile(ref.path, path):
        site, pose = ref.site, np.asarray(ref.pose, dtype=float)
    else:
        site, pose = "tool", solve_pose(m, 0.35, 0.0, "tool")
    lam = effective_mass(m, pose, site)
    mass = cfg.robot.mass
    if not math.isclose(mass * 1000.0, lam, rel_tol=1e-6):
        notes.append(
            f"note: the design's mass is {mass:.6g} N s^2/mm; the arm's Lambda_n at its contact "
            f"pose is {lam:.6g} kg = {lam / 1000.0:.6g} N s^2/mm"
        )
    return m, site, pose, notes


def arm_masses(model: Any, pose: Any, site: str = "tool") -> dict[str, float]:
    """The masses (kg) the normal sees at a pose: Lambda_n, and Lambda_held with x and the angle held.

    Parameters
    ----------
    model : mujoco.MjModel
        The arm.
    pose : array_like
        The pose (rad).
    site : str
        The tool site.

    Returns
    -------
    dict
        ``lambda_n`` = 1/(n^T J M^-1 J^T n); ``lambda_held`` = the normal entry of
        (J M^-1 J^T)^-1 over the rows (normal, x, angle).
    """
    lam_task = arm_task_inertia(model, pose, site)
    return {"lambda_n": effective_mass(model, pose, site), "lambda_held": float(lam_task[0, 0])}


def arm_rows(
    d: Design,
    controller_factory: ControllerFactory,
    *,
    law: str = "hybrid",
    model: Any = None,
    site: str = "tool",
    pose: Any = None,
    n_starts: int = 4,
    n_impacts: int = 4,
    variants: tuple[str, ...] = ("shipped",),
    one_dof: Design | None = None,
    label: str | None = None,
) -> list[ArmRow]:
    """The certified starts and impacts of a design, on the arm and in the 1-DOF loop.

    Parameters
    ----------
    d : Design
        The design run on the arm (its robot's rate, delay and bias).
    controller_factory : callable
        ``(design, law, rate) -> controller``: a fresh controller per run.
    law : str
        The switching law.
    model : str, Path, mujoco.MjModel or None
        The arm (default the shipped one).
    site : str
        The tool site.
    pose : array_like, optional
        The contact pose; default the shipped arm's.
    n_starts, n_impacts : int
        How many starts (-d, 0) up to d_cert and impacts (0, v) up to x2*.
    variants : tuple of str
        Keys of :data:`VARIANTS`.
    one_dof : Design, optional
        The design whose certified starts are run and whose 1-DOF loop is the
        prediction (default ``d``): a margin design runs ``d``'s controller on
        the arm from ``one_dof``'s starts.
    label : str, optional
        The rows' variant name (default the variant's key).

    Returns
    -------
    list of ArmRow
    """
    ref = one_dof or d
    m = arm_model(model)
    if pose is None:
        pose = solve_pose(m, 0.35, 0.0, site)
    rate = float(d.robot.rate or 1000.0)
    robot = d.robot.at_rate(rate)
    p = d.loop_params()
    ref_p = ref.loop_params()
    ref_robot = ref.robot.at_rate(rate).with_contact("unilateral", ref.k_c, ref.f_c_d)
    held = replace(ref_robot, mass=arm_masses(m, pose, site)["lambda_held"] / 1000.0)
    out: list[ArmRow] = []
    cases = robot_cases(ref, n_starts, n_impacts)
    for name in variants:
        extra = VARIANTS[name]
        for kind, at, x0, t_max in cases:
            r1 = run_robot(ref_p, ref_robot, x0, 0, law=law, t_max=t_max, record=False)
            r2 = run_robot(ref_p, held, x0, 0, law=law, t_max=t_max, record=False)
            r, info = run_arm(
                p, robot, x0, 0, controller_factory(d, law, rate), t_max=t_max, record=False,
                model=m, site=site, pose=pose, **extra,
            )  # fmt: skip
            out.append(
                ArmRow(
                    label or name,
                    kind,
                    at,
                    x0,
                    t_max,
                    RunSummary.of(r),
                    RunSummary.of(r1),
                    RunSummary.of(r2),
                    (info.at_contact, info.min, info.max),
                    info.drift,
                    info.tilt,
                )  # fmt: skip
            )
    return out


@dataclass(frozen=True, eq=False)
class ArmFileRun:
    """One run of a file's design on the arm, as ``hforce simulate --method mujoco`` makes it.

    Attributes
    ----------
    design : Design
        The file's design.
    result : SimulationResult
        The run (method ``mujoco``, contact ``unilateral``).
    arm : dict
        The arm's numbers (:meth:`~hybridforce.simulation.mujoco_arm.ArmInfo.to_dict`):
        ``effective_mass.{at_contact, min, max}`` (kg), the tool's drift and tilt.
    info : ArmInfo
        The same, as a value.
    notes : tuple of str
        What the user should know (a mass that is not the arm's).
    """

    design: Design
    result: SimulationResult
    arm: dict
    info: ArmInfo
    notes: tuple[str, ...]

    @property
    def failed(self) -> bool:
        """The run failed (:attr:`hybridforce.simulation.results.Metrics.failed`)."""
        return self.result.metrics.failed


def simulate_arm_file(
    config: str | os.PathLike[str] | Config | None,
    x0: tuple[float, float] | None,
    q0: int,
    controller_factory: ControllerFactory,
    *,
    model: Any = None,
    law: str = "hybrid",
    t_max: float = 3.0,
    j_max: int = 1000,
    dense: bool = True,
    rate: float | None = None,
    friction: float | None = None,
    joint_damping: float | None = None,
    progress: Any = None,
) -> ArmFileRun:
    """Design a file and run its controller on the arm: ``hforce simulate FILE --method mujoco``.

    Parameters
    ----------
    config : path, Config or None
        The file; None: the shipped arm's example design
        (``hybridforce/models/planar_arm.yaml``).
    x0 : (float, float), optional
        Start along the normal (mm, mm/s); default :data:`~hybridforce.studies.run.DEFAULT_START`.
    q0 : int
        Initial mode.
    controller_factory : callable
        ``(design, law, rate) -> controller`` (``reset``, ``step``, ``mode``):
        the CLI and the tests build hforce's Python export.
    model : str, Path or None
        The MJCF arm (``--model``); default the file's ``plant.mass_from``
        model, else the shipped arm.
    law : str
        The switching law.
    t_max : float
        Final time (s).
    j_max : int
        The run stops at this many switches.
    dense : bool
        Keep the samples (a CSV, a figure).
    rate : float, optional
        Controller rate (Hz); default the file's ``controller.rate``, else 1000.
    friction : float, optional
        Tip-table friction (condim 3); default frictionless.
    joint_damping : float, optional
        Every joint's damping (N m s/rad); default the model's.
    progress : callable, optional
        ``progress(done, total)`` in samples.

    Returns
    -------
    ArmFileRun
    """
    if config is None:
        config = shipped_design()
    cfg = config if isinstance(config, Config) else load_config(config)
    d = design(cfg)
    m, site, pose, notes = arm_setup(cfg, model)
    if not d.ok:
        failed = ", ".join(c.name for c in d.checks if not c.passed)
        notes.append(f"warning: the design fails its checks ({failed}); simulating it anyway")
    rate_used = float(rate if rate is not None else (d.robot.rate or 1000.0))
    robot = d.robot.at_rate(rate_used)
    start = tuple(x0) if x0 is not None else DEFAULT_START
    p = d.loop_params()
    o = RunOptions(law=law, t_max=t_max, j_max=j_max, f_c_max=d.f_c_max, record=dense)
    run, info = run_arm(
        p, robot, start, q0, controller_factory(d, law, rate_used), o, model=m, site=site,
        pose=pose, friction=friction, joint_damping=joint_damping, progress=progress,
    )  # fmt: skip
    shown = robot.with_contact("unilateral", d.k_c, d.f_c_d)
    note = (
        f", on the MuJoCo arm (Lambda_n {info.min:.4g}..{info.max:.4g} kg, "
        f"step {info.timestep:.3g} s)"
    )
    res = robot_result(
        p, shown, start, q0, o, run, method="mujoco", contact="unilateral", note=note
    )
    return ArmFileRun(d, res, info.to_dict(), info, tuple(notes))


def design_for_mass(cfg: Config, mass: float) -> Design:
    """The file's design for another mass (N s^2/mm): a margin, e.g. the largest Lambda_n / 1000.

    Parameters
    ----------
    cfg : Config
        The file.
    mass : float
        The mass to design for (N s^2/mm).

    Returns
    -------
    Design
    """
    return design(replace(cfg, plant=replace(cfg.plant, mass=mass, mass_from=None)))
