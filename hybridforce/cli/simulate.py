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
from hybridforce.cli.console import emit, fail, num
from hybridforce.cli.files import check_outputs, read_config, write, write_plot

__all__ = ["Method", "simulate_cmd"]


class Method(str, Enum):
    exact = "exact"
    ivp = "ivp"
    sampled = "sampled"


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
        "sampled: the robot's sampled loop at --rate.  [default: sampled when the file sets "
        "controller.rate or --sigma is given, else exact]"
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
    """
    from hybridforce.studies.run import sampled_for, simulate_file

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
    if sigma is not None and method is not None and method is not Method.sampled:
        raise fail(
            f"hforce: error: --sigma: expected --method sampled (the noisy loop is sampled), "
            f"found --method {method.value}"
        )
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

    run = simulate_file(
        cfg, x0, q0, law=law.value, contact=None if contact is None else contact.value,
        t_max=t_max, j_max=j_max, method=None if method is None else method.value, rate=rate,
        sigma=sigma, sigma_x=sigma_x, seed=seed, dense=csv_file is not None or plot_file is not None,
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
    emit(
        json_, r.to_dict, lambda plain: tables.simulation_tables(r, plain=plain, x2_star=d.x2_star)
    )
    if run.failed and run.outside is not None:
        sys.stderr.write(
            "note: exit 1 because the run failed (bounced, chattered, diverged or exceeded "
            "f_c_max) from a start the design does not certify\n"
        )
    raise typer.Exit(1 if run.failed else 0)
