"""What ``hforce simulate FILE`` runs, as one library call: the file's design on the file's loop.

:func:`simulate_file` reads a configuration (a path, a :class:`Config`, or
None for the worked example), designs it, decides which loop the file asks
for (:func:`sampled_for`: the robot's sampled loop when the file sets
``controller.rate`` or noise is asked for, else the exact continuous loop),
and runs it from the start, on the file's robot and contact model. The CLI
only parses, calls this and renders: the same numbers come out of
``hforce simulate FILE --json`` and of ``simulate_file(FILE).result.to_dict()``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, replace

from hybridforce.config.load import load_config
from hybridforce.config.model import Config
from hybridforce.simulation.driver import simulate
from hybridforce.simulation.mujoco_loop import CONTACTS, run_mujoco
from hybridforce.simulation.options import RunOptions
from hybridforce.simulation.results import SimulationResult
from hybridforce.simulation.robot_loop import robot_result, simulate_robot
from hybridforce.synthesis.certify import start_outside
from hybridforce.synthesis.design import Design, design
from hybridforce.synthesis.robust import design_at, robust_design

__all__ = ["DEFAULT_START", "FileRun", "file_design", "sampled_for", "simulate_file"]

#: The start of ``hforce simulate`` without ``--x0``: Fig. 7's (mm, mm/s).
DEFAULT_START = (-1.0, 0.0)


@dataclass(frozen=True, eq=False)
class FileRun:
    """One run of a file's design, as ``hforce simulate`` makes it.

    Attributes
    ----------
    design : Design
        The file's design (Section V; a box file: the box's robust controller on
        its nominal surface).
    result : SimulationResult
        The run.
    noise_free : SimulationResult or None
        The noise-free run beside a noisy one (None without noise).
    method : str
        ``exact``, ``ivp``, ``sampled`` or ``mujoco``: the loop that ran.
    outside : str or None
        Why the start lies outside the certified set, or None when it is inside
        (or noise makes the question moot).
    notes : tuple of str
        What the user should know about the run (a failing design, a box's
        nominal surface, a start the design does not certify, a robot whose
        sampling the continuous method does not model).
    engine : dict or None
        With ``mujoco``: the calibration and time step
        (:meth:`hybridforce.simulation.mujoco_loop.Calibration.to_dict`), the JSON's ``mujoco``.
    """

    design: Design
    result: SimulationResult
    noise_free: SimulationResult | None
    method: str
    outside: str | None
    notes: tuple[str, ...]
    engine: dict | None = None

    @property
    def failed(self) -> bool:
        """The run failed (:attr:`hybridforce.simulation.results.Metrics.failed`): exit code 1."""
        return self.result.metrics.failed


def sampled_for(cfg: Config, method: str | None, sigma: float | None) -> bool:
    """Whether a file's run is the sampled loop: asked for, noisy, or a robot with a rate.

    Parameters
    ----------
    cfg : Config
        The configuration.
    method : str or None
        The method asked for (None: the file decides).
    sigma : float or None
        Force noise asked for (N); any noise runs the sampled loop.

    Returns
    -------
    bool
    """
    return method == "sampled" or sigma is not None or (method is None and cfg.robot.sampled)


def _g(x: float) -> str:
    return f"{x:.6g}"


def file_design(cfg: Config) -> tuple[Design, str | None]:
    """The design a file's one-surface commands run, and what to say about a box.

    One surface: its Section V design. A box of surfaces (``k_c`` or ``b_c`` a
    range): the box's one robust controller (:func:`hybridforce.synthesis.robust.robust_design`)
    on the nominal surface, so that simulate, basin, noise and report run the
    controller ``hforce design`` certifies for the box (a file written by
    ``hforce design BOX -o`` fixes that controller and gives the same design).

    Parameters
    ----------
    cfg : Config
        The configuration.

    Returns
    -------
    (Design, str or None)
        The design, and a note for the user when the file is a box.
    """
    if cfg.box is None:
        return design(cfg), None
    env = cfg.environment
    box = robust_design(cfg)
    if box.controller is not None:  # the box's one controller, on the nominal surface
        d, what = design_at(cfg, box, env.k_c, env.b_c), "the box's robust controller"
    else:
        d, what = design(cfg), "the nominal surface's own design (the box admits no controller)"
    note = (
        f"note: the file gives a box of surfaces; this runs {what} on its nominal surface "
        f"k_c = {_g(env.k_c)} N/mm, b_c = {_g(env.b_c)} N s/mm"
    )
    return d, note


def simulate_file(
    config: str | os.PathLike[str] | Config | None = None,
    x0: tuple[float, float] | None = None,
    q0: int = 0,
    *,
    law: str = "hybrid",
    contact: str | None = None,
    t_max: float = 10.0,
    j_max: int = 1000,
    method: str | None = None,
    rate: float | None = None,
    sigma: float | None = None,
    sigma_x: float = 0.0,
    seed: int = 0,
    dense: bool = True,
    controller=None,
    timestep: float | None = None,
    progress=None,
) -> FileRun:
    """Design a file and run it as ``hforce simulate FILE`` does.

    Parameters
    ----------
    config : path, Config or None
        The file (None: the paper's worked example).
    x0 : (float, float), optional
        Start (mm, mm/s); default :data:`DEFAULT_START`.
    q0 : int
        Initial mode (0 position control, 1 force control).
    law : str
        A registered switching law.
    contact : str, optional
        A contact model by name, instead of the file's ``environment.model``.
    t_max : float
        Final time (s).
    j_max : int
        Jump limit.
    method : str, optional
        ``exact``, ``ivp``, ``sampled`` or ``mujoco``; default :func:`sampled_for`'s choice.
    rate : float, optional
        The sampled loop's rate (Hz); default the file's ``controller.rate``, else 1000.
    sigma, sigma_x : float
        Force (N) and position (mm) noise; ``sigma`` runs the sampled loop.
    seed : int
        Noise seed.
    dense : bool
        Keep the dense samples (for a CSV or a figure); without them a sampled run
        keeps no samples, so its memory does not grow with t_max.
    controller : callable, optional
        With ``method="mujoco"`` (required there): ``controller(design, law, rate)``
        returns a fresh controller (``reset``, ``step``, ``mode``), for example
        :func:`hybridforce.output.export.exported_python`, the Python export.
    timestep : float, optional
        With ``method="mujoco"``: MuJoCo's step (s); default
        :func:`hybridforce.simulation.mujoco_loop.calibrate`'s choice.
    progress : callable, optional
        With ``method="mujoco"``: ``progress(done, total)`` in samples.

    Returns
    -------
    FileRun

    Examples
    --------
    >>> from hybridforce import simulate_file
    >>> run = simulate_file("configs/robot_foam.yaml")
    >>> run.method, run.result.metrics.bounced
    ('sampled', False)

    Raises
    ------
    ValueError
        With ``method="mujoco"``: no ``controller``, or a contact model MuJoCo's
        linear contact does not represent.
    """
    cfg = config if isinstance(config, Config) else load_config(config)
    robot = cfg.robot
    sampled = sampled_for(cfg, method, sigma)
    d, box_note = file_design(cfg)
    notes = [] if box_note is None else [box_note]
    if not d.ok:
        failed = ", ".join(c.name for c in d.checks if not c.passed)
        notes.append(f"warning: the design fails its checks ({failed}); simulating it anyway")
    if contact is not None and contact != robot.contact:
        robot = robot.with_contact(contact, d.k_c, d.f_c_d)
    start = tuple(x0) if x0 is not None else DEFAULT_START
    outside = None if sigma is not None else start_outside(d, start, q0, law)
    if outside is not None:
        notes.append(
            f"note: the start ({_g(start[0])}, {_g(start[1])}), q0 = {q0}, is outside the certified "
            f"set: {outside}; the design promises nothing for it"
        )
    cont = "ivp" if method == "ivp" else "exact"
    if not sampled and robot.rate is not None and method != "mujoco":
        notes.append(
            f"note: --method {cont}: the controller's rate, delay and sensor are not modelled"
        )
    p = d.loop_params()
    if method == "mujoco":
        return _mujoco_file(d, robot, start, q0, law, t_max, j_max, rate, sigma, sigma_x, seed,
                            dense, controller, timestep, outside, notes, progress)  # fmt: skip
    clean = None
    if not sampled or sigma is not None:
        clean = simulate(
            p, start, q0, method=cont, law=law, contact=robot.contact_model(d.k_c, d.b_c),
            t_max=t_max, j_max=j_max, f_c_max=d.f_c_max, dense=dense,
        )  # fmt: skip
    r = clean
    if sampled:
        rate_used = rate if rate is not None else (robot.rate or 1000.0)
        r = simulate_robot(
            p, robot.at_rate(rate_used), start, q0, law=law, t_max=t_max, j_max=j_max,
            f_c_max=d.f_c_max, sigma=sigma or 0.0, sigma_x=sigma_x, seed=seed, record=dense,
        )  # fmt: skip
    ran = "sampled" if sampled else cont
    return FileRun(d, r, clean if sampled else None, ran, outside, tuple(notes))


def _mujoco_file(
    d, robot, start, q0, law, t_max, j_max, rate, sigma, sigma_x, seed, dense, controller,
    timestep, outside, notes, progress,
) -> FileRun:  # fmt: skip
    """simulate_file's MuJoCo run: the controller at the rate on MuJoCo's contact."""
    if controller is None:
        raise ValueError(
            "method mujoco: expected controller, a factory (design, law, rate) -> controller, "
            "for example hybridforce.output.export.exported_python; found none"
        )
    if robot.contact not in CONTACTS:
        raise ValueError(
            f"--method mujoco: expected contact {' or '.join(CONTACTS)} (MuJoCo's contact is a "
            f"linear spring-damper), found {robot.contact}"
        )
    if robot.contact != "unilateral":
        notes.append(
            "note: --method mujoco: MuJoCo's contact cannot pull; compare with --method sampled "
            "--contact unilateral"
        )
    rate_used = float(rate if rate is not None else (robot.rate or 1000.0))
    rb = robot.at_rate(rate_used).with_contact("unilateral", d.k_c, d.f_c_d)
    p = d.loop_params()
    o = RunOptions(
        law=law, t_max=t_max, j_max=j_max, f_c_max=d.f_c_max, sigma=sigma or 0.0,
        sigma_x=sigma_x, seed=seed, record=dense,
    )  # fmt: skip
    run, cal = run_mujoco(p, rb, start, q0, controller(d, law, rate_used), o, timestep=timestep,
                          progress=progress)  # fmt: skip
    r = robot_result(p, rb, start, q0, o, run, method="mujoco", contact="unilateral",
                     note=" in MuJoCo")  # fmt: skip
    step = f"MuJoCo step {cal.timestep:.3g} s ({cal.steps_per_sample} per sample)"
    r = replace(r, message=f"{r.message}; {step}")
    return FileRun(d, r, None, "mujoco", outside, tuple(notes), engine=cal.to_dict())
