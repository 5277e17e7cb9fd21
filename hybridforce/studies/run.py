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

import math
import os
from dataclasses import dataclass, replace

from hybridforce.config.load import load_config
from hybridforce.config.model import Config
from hybridforce.errors import UsageError
from hybridforce.simulation.driver import simulate
from hybridforce.simulation.mujoco_loop import CONTACTS, run_mujoco
from hybridforce.simulation.options import RunOptions
from hybridforce.simulation.results import SimulationResult
from hybridforce.simulation.robot_loop import robot_result, simulate_robot
from hybridforce.studies.robotcheck import check_work
from hybridforce.synthesis.certify import start_outside
from hybridforce.synthesis.design import Design, design
from hybridforce.synthesis.robust import (
    RobustDesign,
    config_at,
    in_box,
    robust_design,
    surface_config,
    worst_surface,
)

__all__ = [
    "DEFAULT_START",
    "FileDesign",
    "FileRun",
    "file_design",
    "sampled_for",
    "simulate_file",
]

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
    surface : dict
        The surface that ran, :attr:`FileDesign.surface`.
    chosen : FileDesign or None
        The design's provenance (:func:`file_design`), for a study that goes on
        with the same surface (the report's verify).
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
    surface: dict | None = None
    chosen: FileDesign | None = None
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


@dataclass(frozen=True, eq=False)
class FileDesign:
    """The design a file's one-surface commands run, on which surface, and why.

    Attributes
    ----------
    config : Config
        A one-surface configuration whose :func:`~hybridforce.synthesis.design.design`
        is ``design`` (so a study such as verify can start from it).
    design : Design
        The design that runs.
    surface : dict
        ``{k_c, b_c, which, covered}``: the surface (N/mm, N s/mm); ``which`` is
        ``nominal`` (the file's surface, or a box's nominal one), ``worst`` (the
        box's worst, :func:`hybridforce.synthesis.robust.worst_surface`) or
        ``given`` (``--surface K_C,B_C``); ``covered`` says whether the file's
        certificate covers it (the box, or the file's one surface).
    notes : tuple of str
        What to tell the user: a box's surface, a surface the certificate does
        not cover.
    box : RobustDesign or None
        The box's robust design (None for a one-surface file).
    """

    config: Config
    design: Design
    surface: dict
    notes: tuple[str, ...]
    box: RobustDesign | None = None


def _surface_spec(surface) -> str | tuple[float, float] | None:
    """Check ``surface``: None, ``"nominal"``, ``"worst"`` or two positive finite numbers."""
    if surface is None or surface == "nominal":
        return None
    if surface == "worst":
        return "worst"
    try:
        k, b = (float(v) for v in surface)
    except (TypeError, ValueError):
        raise UsageError(
            f"--surface: expected 'worst' or two numbers K_C,B_C (N/mm, N s/mm), found {surface!r}"
        ) from None
    if not all(math.isfinite(v) and v > 0 for v in (k, b)):
        raise UsageError(
            f"--surface: expected two positive finite numbers K_C,B_C (N/mm, N s/mm), found {_g(k)},{_g(b)}"
        )
    return k, b


def _provenance(d: Design, cfg: Config, rho_rule: str | None = None) -> Design:
    """``d`` with the keys the file did not give listed as synthesised, not given.

    Run on another surface (or a box's), the controller's keys are fixed in
    the configuration, so the design sees them as given; the file gave only
    those in ``cfg.given``. ``rho_rule`` replaces the rule of a rho so fixed.
    """
    keys = [
        k for k in d.given if k not in ("k_p", "k_d", "k_v") and f"controller.{k}" not in cfg.given
    ]
    if not keys:
        return d
    given = tuple(k for k in d.given if k not in keys)
    synth = d.synthesised + tuple(k for k in keys if k not in d.synthesised)
    lyap = d.lyapunov
    if "rho" in keys and rho_rule is not None:
        lyap = replace(lyap, rho_rule=rho_rule)
    return replace(d, given=given, synthesised=synth, lyapunov=lyap)


def _box_words(box) -> str:
    (k_lo, k_hi), (b_lo, b_hi) = box
    return f"k_c in [{_g(k_lo)}, {_g(k_hi)}] N/mm, b_c in [{_g(b_lo)}, {_g(b_hi)}] N s/mm"


def file_design(cfg: Config, surface=None) -> FileDesign:
    """The design a file's one-surface commands run, on which surface, and what to say about it.

    One surface: its Section V design. A box of surfaces (``k_c`` or ``b_c`` a
    range): the box's one robust controller (:func:`hybridforce.synthesis.robust.robust_design`)
    on the nominal surface, so that simulate, verify, basin, noise and report run the
    controller ``hforce design`` certifies for the box (a file written by
    ``hforce design BOX -o`` fixes that controller and gives the same design).

    ``surface`` runs that controller on another surface instead: ``"worst"``,
    the box's worst surface (:func:`hybridforce.synthesis.robust.worst_surface`
    over the robust design's grid and its design checks), or ``(k_c, b_c)``
    with a P_f of that surface's own (:func:`hybridforce.synthesis.robust.design_at`).
    A surface outside the box is run with a warning that the box's
    certificate does not cover it. On a one-surface file, ``(k_c, b_c)`` runs
    the file's controller (k_p, k_d, k_f, x1_d, gamma1, gamma2 fixed; P_f by
    the file's own rule at the new surface), with the same warning; ``"worst"``
    needs a box.

    Parameters
    ----------
    cfg : Config
        The configuration.
    surface : None, ``"nominal"``, ``"worst"`` or (float, float)
        Which surface runs (None: the nominal one).

    Returns
    -------
    FileDesign

    Raises
    ------
    UsageError
        ``surface`` not ``"worst"`` nor two positive finite numbers; ``"worst"``
        on a one-surface file or on a box that admits no controller.
    """
    spec = _surface_spec(surface)
    chosen = _file_design(cfg, spec)
    env = cfg.environment
    if spec is not None and env.model == "hunt-crossley" and env.k is not None:
        note = (
            f"warning: environment.k = {_g(env.k)} is given: the Hunt-Crossley surface keeps it; "
            "--surface moves only the Kelvin-Voigt k_c, b_c the controller is designed and checked on"
        )
        chosen = replace(chosen, notes=(*chosen.notes, note))
    return chosen


def _file_design(cfg: Config, spec) -> FileDesign:
    """:func:`file_design` for a checked ``spec`` (None, ``"worst"`` or (k_c, b_c))."""
    env = cfg.environment
    nominal = (env.k_c, env.b_c)
    if cfg.box is None:
        if spec == "worst":
            raise UsageError(
                f"{cfg.source}: --surface worst: expected a box of surfaces (environment.k_c or b_c "
                f"a range [lo, hi]), found one surface k_c = {_g(env.k_c)} N/mm, b_c = {_g(env.b_c)} N s/mm"
            )
        d0 = design(cfg)
        if spec is None or spec == nominal:
            which = "nominal" if spec is None else "given"
            where = {"k_c": d0.k_c, "b_c": d0.b_c, "which": which, "covered": True}
            return FileDesign(cfg, d0, where, ())
        k, b = spec
        one = config_at(cfg, k, b, **d0.controller_dict())
        note = (
            f"warning: the surface k_c = {_g(k)} N/mm, b_c = {_g(b)} N s/mm is not the file's "
            f"(k_c = {_g(env.k_c)}, b_c = {_g(env.b_c)}): the file's certificate does not cover it; "
            "this runs the file's controller there, and the checks of that surface's own design "
            "say whether Section V holds"
        )
        where = {"k_c": k, "b_c": b, "which": "given", "covered": False}
        return FileDesign(one, _provenance(design(one), cfg), where, (note,))
    box = robust_design(cfg)
    if box.controller is None:  # no controller for the box: the nominal surface's own design
        if spec == "worst":
            raise UsageError(
                f"{cfg.source}: --surface worst: expected a box that admits a controller, found "
                f"none ({box.conflict})"
            )
        one = config_at(cfg, *nominal)
        d0 = design(one)
        what = "the nominal surface's own design (the box admits no controller)"
        if spec is not None:
            one = config_at(cfg, *spec, **d0.controller_dict())
    else:
        one = None
        what = "the box's robust controller"
    if spec is None:
        k, b, which, words = *nominal, "nominal", "its nominal surface"
    elif spec == "worst":
        k, b, m = worst_surface(box)
        which, words = (
            "worst",
            f"its worst surface (worst margin {m:.3g} over the design checks of its grid)",
        )
    else:
        (k, b), which, words = spec, "given", "the surface given"
    covered = in_box(cfg.box, k, b)
    one = one if one is not None else surface_config(cfg, box, k, b)
    notes = [
        f"note: the file gives a box of surfaces; this runs {what} on {words} "
        f"k_c = {_g(k)} N/mm, b_c = {_g(b)} N s/mm"
    ]
    if not covered:
        notes.append(
            f"warning: the surface k_c = {_g(k)} N/mm, b_c = {_g(b)} N s/mm lies outside the box "
            f"({_box_words(cfg.box)}): the box's certificate does not cover it; the checks of that "
            "surface's own design say whether Section V holds there"
        )
    where = {"k_c": k, "b_c": b, "which": which, "covered": covered}
    why = None
    if box.x2_star_worst is not None and box.controller is not None:
        why = f"the box's common x2* = {_g(box.x2_star_worst)} mm/s (each surface its own P_f)"
    return FileDesign(one, _provenance(design(one), cfg, why), where, tuple(notes), box)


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
    surface=None,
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
    surface : None, ``"worst"`` or (float, float)
        The surface the file's controller runs on (:func:`file_design`; None:
        the file's nominal surface).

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
    chosen = file_design(cfg, surface)
    d = chosen.design
    notes = list(chosen.notes)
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
                            dense, controller, timestep, outside, notes, progress, chosen)  # fmt: skip
    clean = None
    if not sampled or sigma is not None:
        clean = simulate(
            p, start, q0, method=cont, law=law, contact=robot.contact_model(d.k_c, d.b_c),
            t_max=t_max, j_max=j_max, f_c_max=d.f_c_max, dense=dense,
        )  # fmt: skip
    r = clean
    if sampled:
        rate_used = rate if rate is not None else (robot.rate or 1000.0)
        check_work(d, robot.at_rate(rate_used), [("run", 0.0, start, t_max)], "simulate",
                   noisy=bool(sigma or sigma_x))  # fmt: skip
        r = simulate_robot(
            p, robot.at_rate(rate_used), start, q0, law=law, t_max=t_max, j_max=j_max,
            f_c_max=d.f_c_max, sigma=sigma or 0.0, sigma_x=sigma_x, seed=seed, record=dense,
        )  # fmt: skip
    ran = "sampled" if sampled else cont
    return FileRun(
        d, r, clean if sampled else None, ran, outside, tuple(notes), chosen.surface, chosen
    )


def _mujoco_file(
    d, robot, start, q0, law, t_max, j_max, rate, sigma, sigma_x, seed, dense, controller,
    timestep, outside, notes, progress, chosen,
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
    return FileRun(d, r, None, "mujoco", outside, tuple(notes), chosen.surface, chosen,
                   engine=cal.to_dict())  # fmt: skip
