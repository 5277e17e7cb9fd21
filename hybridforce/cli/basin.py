"""``hforce basin``: a grid of initial states, which reach f_c^d without bouncing, against the certified sets."""

from __future__ import annotations

import sys
from enum import Enum
from pathlib import Path

import typer

from hybridforce.cli import options as opt
from hybridforce.cli.budget import (
    BASIN_CSV_PER_POINT,
    BASIN_PER_POINT,
    BASIN_PLOT_PER_POINT,
    PER_WORKER,
    PLOT_FIXED,
    Budget,
    executor,
    workers,
)
from hybridforce.cli.console import closing, emit, fail, progress
from hybridforce.cli.files import check_outputs, load_design, write, write_plot

__all__ = ["BasinMethod", "basin_cmd"]


class BasinMethod(str, Enum):
    exact = "exact"
    sampled = "sampled"


def basin_cmd(
    config: opt.Config = None,
    x1: str | None = typer.Option(
        None,
        "--x1",
        help="Range of x1 (mm), A..B.  [default: -2 d_cert..2 x1_F]",
        show_default=False,
    ),
    x2: str | None = typer.Option(
        None, "--x2", help="Range of x2 (mm/s), C..D.  [default: -2 x2*..2 x2*]", show_default=False
    ),
    grid: int = typer.Option(
        50,
        "--grid",
        help="Points per axis (N x N grid), >= 2; when the x1 range crosses the surface, "
        "N columns on x1 < 0 and --contact-grid more on x1 >= 0.",
    ),
    contact_grid: int | None = typer.Option(
        None,
        "--contact-grid",
        help="Columns of their own on the contact side 0 <= x1 <= B when A < 0 < B "
        "(0: one evenly spaced N x N grid), 0 or >= 2.  [default: N]",
        show_default=False,
    ),
    law: opt.BasinLaw = opt.law(
        opt.LAW_HELP + "; both: hybrid and disc side by side.", default=opt.BasinLaw("hybrid")
    ),
    q0: int = opt.q0("Initial logic state of every run."),
    t_max: float = opt.t_max(
        20.0,
        "Length of each run (s, at most 1e4); runs stop early inside a certified invariant set.",
    ),
    method: BasinMethod | None = opt.method(
        "exact: the continuous loop in closed form; sampled: the robot's sampled loop "
        "(noise-free; the file's filter, bias, delay, u_max and mass), a grid row at a time.  "
        "[default: sampled when the file sets controller.rate, else exact]"
    ),
    rate: float | None = opt.rate(
        "Controller rate (Hz) of --method sampled.  [default: the file's controller.rate, else 1000]"
    ),
    jobs: int = opt.jobs("chunks of grid rows in parallel"),
    scheduler: opt.Scheduler = None,
    json_: opt.Json = False,
    csv_file: Path | None = opt.csv(
        "Write one row per grid point: x1, x2, bounced, jumps, converged, certified, law."
    ),
    plot_file: Path | None = opt.plot(
        "Draw the grid coloured by outcome, with the certified sets, as PNG."
    ),
    max_memory: opt.MaxMemory = opt.DEFAULT_MAX_MEMORY,
    surface: str | None = opt.surface(),
) -> None:
    """Which initial states reach the force set-point without bouncing, against the certified sets.

    Simulates H_cl (exact) from every point of a grid of initial states with
    logic state q0 (N x N; when the x1 range crosses the surface, N columns on
    x1 < 0 and --contact-grid columns on x1 >= 0, so the contact side keeps its
    resolution) and sets the outcome against the design's certified
    estimates: K0 (starts whose free flight reaches the surface at impact
    velocity <= x2*) for q0 = 0, L_VF(r_max) for q0 = 1. A certified start
    that bounces is a defect: reported on stderr, exit code 1. Bad ranges or
    grid sizes: exit code 2.

    \b
    Examples:
      hforce basin --grid 200 --jobs 2 --plot basin.png
      hforce basin configs/stiff.yaml --law both --json
      hforce basin --x1 -5..1 --x2 -10..10 --q0 1 --csv basin.csv
      hforce basin robot.yaml --method sampled --rate 200 --plot basin200.png
      hforce basin box.yaml --surface 40,0.3   # a box's controller on one surface of it
    """
    from hybridforce.output import formats, tables
    from hybridforce.studies import basin as bs

    where = opt.parse_surface(surface)
    if grid < 2:
        raise fail(f"hforce: error: --grid: expected a whole number >= 2, found {grid}")
    n_contact = grid if contact_grid is None else contact_grid
    if n_contact < 0 or n_contact == 1:
        raise fail(
            f"hforce: error: --contact-grid: expected 0 or a whole number >= 2, found {n_contact}"
        )
    try:
        r1 = bs.parse_range(x1, "--x1") if x1 is not None else None
        r2 = bs.parse_range(x2, "--x2") if x2 is not None else None
    except ValueError as e:
        raise fail(f"hforce: error: {e}") from None
    laws = ["hybrid", "disc"] if law.value == "both" else [law.value]
    jobs = workers(jobs, grid, scheduler)
    per = BASIN_PER_POINT + BASIN_CSV_PER_POINT * (csv_file is not None)
    per += BASIN_PLOT_PER_POINT * (plot_file is not None)
    budget = Budget(max_memory)
    cols = grid + n_contact  # at most: the contact columns exist when the x1 range crosses 0
    flags = f"--grid {grid}" + (f" --contact-grid {n_contact}" if contact_grid is not None else "")
    budget.add(grid * cols * len(laws) * per, f"{flags} ({grid * cols * len(laws)} runs)")
    budget.add(PER_WORKER * jobs * (jobs > 1), f"--jobs {jobs}")
    budget.add(PLOT_FIXED * (plot_file is not None), "--plot (matplotlib and the figure)")
    budget.check()
    check_outputs(("--csv", csv_file), ("--plot", plot_file), inputs=[("CONFIG", config)])
    chosen = load_design(config, where)
    d = chosen.design
    robot = None
    if method is BasinMethod.sampled or (method is None and d.robot.sampled):
        robot = d.robot.at_rate(rate if rate is not None else (d.robot.rate or 1000.0))
        if robot.contact != "kelvin-voigt":
            raise fail(
                f"hforce: error: --method sampled: expected kelvin-voigt contact for the basin, "
                f"found environment.model {robot.contact}"
            )
    dg = bs.default_grid(d, q0, grid)
    try:
        g = bs.Grid(
            r1 if r1 is not None else dg.x1, r2 if r2 is not None else dg.x2, grid, n_contact
        )
    except ValueError as e:  # the library names its parameters; say which option set each
        name, _, rest = str(e).partition(": ")
        flag = {"x1": "--x1", "x2": "--x2", "n": "--grid", "n_contact": "--contact-grid"}.get(
            name, name
        )
        raise fail(f"hforce: error: {flag}: {rest}") from None
    if not bs.certificate_valid(d):
        failed = ", ".join(c.name for c in d.checks if not c.passed)
        sys.stderr.write(
            f"warning: the design fails its checks ({failed}): no certified set to compare with\n"
        )
    results = []
    with (
        executor(jobs, scheduler) as ex,
        closing(progress("basin", grid * len(laws))) as advance,
    ):
        for i, lw in enumerate(laws):
            results.append(
                bs.basin(
                    d,
                    g,
                    lw,
                    q0,
                    t_max=t_max,
                    progress=lambda k, n, i=i: advance(i * grid + k, grid * len(laws)),
                    robot=robot,
                    executor=ex,
                )
            )
    doc = {**bs.basin_doc(d, results), "surface": chosen.surface}
    if csv_file is not None:
        write(
            csv_file,
            formats.csv_text(bs.CSV_COLUMNS, (row for r in results for row in r.csv_rows())),
            "grid",
        )
    if plot_file is not None:
        from hybridforce.output import plots

        write_plot(plot_file, lambda path: plots.plot_basin(results, design=d, path=path))
    for r in results:
        if r.defect:
            pts = "; ".join(f"({x:.6g}, {y:.6g})" for x, y in r.defect_points())
            sys.stderr.write(
                f"hforce: DEFECT: {r.law} law, q0 = {r.q0}: {r.certified_bounced} certified starts bounced and "
                f"{r.certified_not_converged} did not converge, e.g. {pts}\n"
            )
    emit(
        json_,
        lambda: doc,
        lambda plain: [tables.basin_table(results, d, g, q0, plain=plain, surface=chosen.surface)],
    )
    raise typer.Exit(1 if doc["defect"] else 0)
