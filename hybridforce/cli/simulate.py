"""``hforce simulate``: one run of the closed loop, exact on hybrid time or the robot's sampled loop."""

from __future__ import annotations

import sys
from enum import Enum
from pathlib import Path

import typer

from hybridforce.cli import options as opt
from hybridforce.cli.budget import (
    CSV_PER_SAMPLE,
    J_MAX_LIMIT,
    PLOT_PER_SAMPLE,
    ROBOT_PER_ENTRY,
    SAMPLED_PER_SAMPLE,
    T_MAX_IVP_LIMIT,
    Budget,
    samples,
)
from hybridforce.cli.console import closing, emit, fail, input_errors, num, progress
from hybridforce.cli.files import check_outputs, read_config, write, write_plot

__all__ = ["Method", "simulate_cmd"]


class Method(str, Enum):
    exact = "exact"
    ivp = "ivp"
    sampled = "sampled"
    mujoco = "mujoco"


def simulate_cmd(
    config: opt.Config = None,
    x0: str | None = opt.x0("Initial state X1,X2 in mm and mm/s.  [default: -1,0 (Fig. 7)]"),
    q0: int = opt.q0("Initial logic state: 0 position control, 1 force control."),
    law: opt.Law = opt.law(),
    contact: opt.Contact | None = opt.contact(
        opt.CONTACT_HELP + ".  [default: the file's environment.model, else kelvin-voigt]"
    ),
    t_max: float = opt.t_max(10.0, "Final time (s), at most 1e4 (1e3 with --method ivp)."),
    j_max: int = typer.Option(
        1000,
        "--j-max",
        callback=opt.whole(1, J_MAX_LIMIT),
        help="Jump limit (also the switch limit of --sigma); reaching it is reported as Zeno/chattering.",
    ),
    method: Method | None = opt.method(
        "exact: closed form; ivp: scipy's DOP853 (cross-check, and non-affine contact); "
        "sampled: the robot's sampled loop at --rate; mujoco: the exported controller at --rate "
        "on MuJoCo's own contact (extra [mujoco]; docs/mujoco.md).  [default: sampled when the "
        "file sets controller.rate or --sigma is given, else exact]"
    ),
    json_: opt.Json = False,
    csv_file: Path | None = opt.csv("Write dense samples t, j, x1, x2, q, f_c."),
    plot_file: Path | None = opt.plot(
        "Draw the Fig. 7 picture (phase plane and time plots) as PNG."
    ),
    sigma: float | None = typer.Option(
        None,
        "--sigma",
        help="Force-measurement noise sd (N): run the sampled, noisy loop (Fig. 9).",
        show_default=False,
        callback=opt.non_negative,
    ),
    sigma_x: float = opt.sigma_x("Position-measurement noise sd (mm), with --sigma."),
    seed: int = opt.seed("Noise seed (>= 0), with --sigma."),
    rate: float | None = opt.rate(
        "Controller rate (Hz, zero-order hold, at most 1e6) of the sampled loop.  "
        "[default: the file's controller.rate, else 1000]"
    ),
    max_memory: opt.MaxMemory = opt.DEFAULT_MAX_MEMORY,
    model: Path | None = typer.Option(
        None,
        "--model",
        metavar="ARM.xml",
        help="With --method mujoco: run the design on this MuJoCo arm (MJCF with a 'tool' site "
        "over a table; hybridforce/models/planar_arm.xml is shipped): the force along the "
        "normal through J^T, a PD holding the tangential position and the tool's angle. "
        "Without CONFIG: the shipped arm's example design.",
        show_default=False,
    ),
    surface: str | None = opt.surface(),
) -> None:
    """Simulate the closed loop H_cl on hybrid time (t, j) and say what happened.

    Did the arm bounce off the surface, how hard did it hit, how did the force
    settle? With no CONFIG, runs the paper's worked example from x0 = (-1, 0),
    q0 = 0 (Fig. 7). Exit code 1 when the arm bounced, chattered (hit j_max),
    diverged or exceeded f_c_max; 2 for bad input.

    \b
    Examples:
      hforce simulate --plot fig7.png
      hforce simulate configs/stiff.yaml --x0 -0.5,0 --law disc --json
      hforce simulate design.yaml --csv run.csv
      hforce simulate --sigma 0.5 --seed 1 --plot fig9.png   # noisy, sampled at 1 kHz
      hforce simulate robot.yaml --method sampled --rate 200   # the robot's loop at 200 Hz
      hforce simulate configs/robot_foam.yaml --method mujoco --json   # in MuJoCo
      hforce simulate --method mujoco --model hybridforce/models/planar_arm.xml   # on the arm
      hforce simulate box.yaml --surface worst   # a box's controller on its worst surface
    """
    from hybridforce.studies.run import sampled_for, simulate_file

    where = opt.parse_surface(surface)
    if model is not None and where is not None:
        raise fail(
            f"hforce: error: --surface {surface}: expected no --surface with --model (the arm's "
            "table is the file's surface), found both"
        )

    if model is not None and method is not Method.mujoco:
        found = "none" if method is None else f"--method {method.value}"
        raise fail(f"hforce: error: --model: expected --method mujoco with it, found {found}")
    if model is not None and config is None:
        from hybridforce.studies.arm_check import shipped_design

        config = Path(shipped_design())
    cfg = read_config(config)
    robot = cfg.robot  # the file's robot decides the defaults below
    sampled = sampled_for(cfg, None if method is None else method.value, sigma)
    rate_used = rate if rate is not None else (robot.rate or 1000.0)
    opt.check_noise([sigma] if sigma is not None else [], sigma_x, rate_used, 1)
    if method is Method.ivp and t_max > T_MAX_IVP_LIMIT:
        raise fail(
            f"hforce: error: --t-max {num(t_max)}: expected at most {num(T_MAX_IVP_LIMIT)} s with "
            "--method ivp (solve_ivp takes about 7 ms per simulated second), "
            f"found {num(t_max)}"
        )
    if sigma is not None and method is not None and method not in (Method.sampled, Method.mujoco):
        raise fail(
            f"hforce: error: --sigma: expected --method sampled or mujoco (the noisy loop is "
            f"sampled), found --method {method.value}"
        )
    factory = None
    if method is Method.mujoco:
        factory = _mujoco_factory(cfg, contact)
        _mujoco_steps(cfg, t_max, rate_used)
        if model is not None:
            _arm(cfg, config, model, x0, q0, law, t_max, j_max, rate, json_, csv_file, plot_file,
                 factory)  # fmt: skip
        sampled = True  # the same per-sample budget
    if sampled:
        n = samples(t_max, rate_used)
        budget = Budget(max_memory)
        # the samples are kept only for a dense output (--csv, --plot); a verdict keeps none
        dense = csv_file is not None or plot_file is not None
        per = SAMPLED_PER_SAMPLE * dense + CSV_PER_SAMPLE * (csv_file is not None)
        per += PLOT_PER_SAMPLE * (plot_file is not None)
        budget.add(n * per, f"--t-max {num(t_max)} at --rate {num(rate_used)} ({n} samples)")
        # the robot's own buffers: its moving average and its delay line
        window = robot.filter.samples if robot.filter.kind == "moving-average" else 0
        line = robot.delay_at(rate_used) * rate_used + 3
        budget.add((window + line) * ROBOT_PER_ENTRY, "the robot's filter and delay line")
        budget.check()
    check_outputs(("--csv", csv_file), ("--plot", plot_file), inputs=[("CONFIG", config)])

    bar = progress("MuJoCo", samples(t_max, rate_used)) if factory else None
    with closing(bar or ((lambda done, total: None), (lambda: None))) as advance, input_errors():
        run = simulate_file(
            cfg, x0, q0, law=law.value, contact=None if contact is None else contact.value,
            t_max=t_max, j_max=j_max, method=None if method is None else method.value, rate=rate,
            sigma=sigma, sigma_x=sigma_x, seed=seed, surface=where,
            dense=csv_file is not None or plot_file is not None, controller=factory,
            progress=advance if factory else None,
        )  # fmt: skip
    for note in run.notes:
        sys.stderr.write(note + "\n")
    d, r = run.design, run.result
    from hybridforce.output import formats, tables

    if csv_file is not None:
        write(csv_file, formats.simulation_csv(r), "samples")
    if plot_file is not None:
        # the noise-free run is drawn beside a noisy one only
        from hybridforce.output import plots

        write_plot(
            plot_file,
            lambda path: plots.plot_simulation(r, path=path, design=d, noise_free=run.noise_free),
        )
    extra = {"surface": run.surface} | ({} if run.engine is None else {"mujoco": run.engine})
    emit(
        json_,
        lambda: {**r.to_dict(), **extra},
        lambda plain: tables.simulation_tables(
            r, plain=plain, x2_star=d.x2_star, surface=run.surface
        ),
    )
    if run.failed and run.outside is not None:
        sys.stderr.write(
            "note: exit 1 because the run failed (bounced, chattered, diverged or exceeded "
            "f_c_max) from a start the design does not certify\n"
        )
    raise typer.Exit(1 if run.failed else 0)


def _mujoco_factory(cfg, contact):
    """The exported controller's factory for --method mujoco; one line and exit 2 without it."""
    from hybridforce.simulation.mujoco_loop import CONTACTS, mujoco_available

    if not mujoco_available():
        raise fail(
            "hforce: error: --method mujoco: expected the optional package mujoco, found it not "
            "installed: pip install 'hybridforce[mujoco]'"
        )
    name = contact.value if contact is not None else cfg.robot.contact
    if name not in CONTACTS:
        raise fail(
            f"hforce: error: --method mujoco: expected contact {' or '.join(CONTACTS)} (MuJoCo's "
            f"contact is a linear spring-damper), found {name}"
        )
    from hybridforce.output.export import exported_python

    return exported_python


def _arm(cfg, config, model, x0, q0, law, t_max, j_max, rate, json_, csv_file, plot_file, factory):
    """--method mujoco --model ARM.xml: the file's design on the MuJoCo arm; exits."""
    from hybridforce.studies.arm_check import simulate_arm_file

    check_outputs(("--csv", csv_file), ("--plot", plot_file), inputs=[("CONFIG", config),
                                                                      ("--model", model)])  # fmt: skip
    if not model.is_file():
        raise fail(f"hforce: error: --model {model}: expected an MJCF file, found none there")
    try:
        rate_used = rate if rate is not None else (cfg.robot.rate or 1000.0)
        with closing(progress("MuJoCo arm", samples(t_max, rate_used))) as advance:
            run = simulate_arm_file(
                cfg, x0, q0, factory, model=str(model), law=law.value, t_max=t_max, j_max=j_max,
                dense=csv_file is not None or plot_file is not None, rate=rate, progress=advance,
            )  # fmt: skip
    except ValueError as e:
        raise fail(f"hforce: error: --model {model}: {e}") from None
    from hybridforce.studies.run import DEFAULT_START
    from hybridforce.synthesis.certify import start_outside

    d, r = run.design, run.result
    start = tuple(x0) if x0 is not None else DEFAULT_START
    outside = start_outside(d, start, q0, law.value)
    notes = list(run.notes)
    if outside is not None:
        notes.append(
            f"note: the start ({start[0]:.6g}, {start[1]:.6g}), q0 = {q0}, is outside the "
            f"certified set: {outside}; the design promises nothing for it"
        )
    for note in notes:
        sys.stderr.write(note + "\n")
    from hybridforce.output import formats, tables

    if csv_file is not None:
        write(csv_file, formats.simulation_csv(r), "samples")
    if plot_file is not None:
        from hybridforce.output import plots

        write_plot(plot_file, lambda path: plots.plot_simulation(r, path=path, design=d))

    from hybridforce.output import mujoco as mujoco_tables

    def render(plain: bool):
        yield from tables.simulation_tables(r, plain=plain, x2_star=d.x2_star)
        yield mujoco_tables.arm_table(run.arm, plain=plain)

    emit(json_, lambda: {**r.to_dict(), "arm": run.arm}, render)
    raise typer.Exit(1 if run.failed else 0)


def _mujoco_steps(cfg, t_max: float, rate: float) -> None:
    """Refuse up front a MuJoCo run of more physics steps than MUJOCO_STEPS_LIMIT, naming why."""
    from hybridforce.cli.budget import MUJOCO_STEPS_LIMIT
    from hybridforce.simulation.mujoco_loop import calibrate

    env = cfg.environment
    cal = calibrate(cfg.robot.mass, env.k_c, env.b_c, rate)
    steps = samples(t_max, rate) * cal.steps_per_sample
    if steps > MUJOCO_STEPS_LIMIT:
        raise fail(
            f"hforce: error: --t-max {num(t_max)}: expected at most {MUJOCO_STEPS_LIMIT:.3g} MuJoCo "
            f"steps with --method mujoco, found {steps:.3g} ({cal.steps_per_sample} per sample at "
            f"{num(rate)} Hz, set by the {cal.limit}): lower --t-max or --rate"
        )
