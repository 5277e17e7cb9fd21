"""``hforce sweep``: the paper's Table I (H_cl against the disc. law) beside the printed numbers."""

from __future__ import annotations

from enum import Enum
from pathlib import Path

import typer

from hybridforce.cli import options as opt
from hybridforce.cli.budget import (
    PER_WORKER,
    SWEEP_PER_ROW,
    SWEEP_PLOT_PER_ROW,
    SWEEP_SAMPLES_LIMIT,
    Budget,
    executor,
    samples,
    workers,
)
from hybridforce.cli.console import emit, fail, input_errors, num, progress
from hybridforce.cli.files import check_outputs, read_config, write, write_plot

__all__ = ["Bounce", "Integrator", "sweep_cmd"]


class Integrator(str, Enum):
    exact = "exact"
    sampled = "sampled"
    euler = "euler"


class Bounce(str, Enum):
    x1 = "x1"
    force = "force"


def _sweep_range(key: str) -> tuple[float, float]:
    """The supported range of a sweep number (the same as in a sweep file)."""
    from hybridforce.config.schema import SWEEP_RANGES

    return SWEEP_RANGES[key]


def sweep_cmd(
    config: Path | None = typer.Argument(
        None,
        help="Sweep YAML (a 'sweep:' section, e.g. configs/table1.yaml); - reads stdin. Options override it.",
        show_default=False,
        parser=opt.in_path,
        metavar="SWEEP",
    ),
    kc: str | None = typer.Option(
        None,
        "--kc",
        help="Stiffnesses: a list 1,5,10 or a range A..B (1-2-5 series inside it).  [default: Table I's rows]",
        show_default=False,
    ),
    points: int | None = typer.Option(
        None,
        "--points",
        help="With a range: N log-spaced values instead of the 1-2-5 series.",
        show_default=False,
    ),
    bc: float | None = typer.Option(
        None, "--bc", help="Contact damping b_c (N s/mm).  [default: 0.3]", show_default=False
    ),
    fd: float | None = typer.Option(
        None, "--fd", help="Desired force f_c^d (N).  [default: 5]", show_default=False
    ),
    force_bandwidth: float | None = typer.Option(
        None,
        "--force-bandwidth",
        help="omega (rad/s): k_f = omega^2/k_c for rows without a paper k_f.  [default: 20]",
        show_default=False,
    ),
    contact: opt.Contact | None = opt.contact(
        "Contact model of the frontier runs.  [default: kelvin-voigt]"
    ),
    bounce: Bounce | None = typer.Option(
        None,
        "--bounce",
        help="x1: back to x1 < 0 after contact (the paper); force: f_c < 0.  [default: x1]",
        show_default=False,
    ),
    printed_kf: bool = typer.Option(
        False,
        "--printed-kf",
        help="Use Table I's k_f as printed (16 for k_c = 10, a misprint) instead of the text's 40.",
    ),
    search_range: float | None = typer.Option(
        None,
        "--search-range",
        help="Farthest start tried by the frontier search (mm).  [default: 100]",
        show_default=False,
    ),
    integrator: Integrator = typer.Option(
        Integrator.exact,
        "--integrator",
        help="Frontier runs: exact (continuous controller, closed form); sampled (controller at --rate, ZOH, exact plant); euler (explicit Euler at 1/--rate). Variants for the reproduction report.",
    ),
    rate: float = opt.rate(
        "Controller rate (Hz, at most 1e6) for --integrator sampled|euler.", default=1000.0
    ),
    jobs: int = opt.jobs("chunks of rows in parallel"),
    scheduler: opt.Scheduler = None,
    json_: opt.Json = False,
    csv_file: Path | None = opt.csv("Write the table as CSV."),
    md_file: Path | None = opt.markdown("Write the table as Markdown."),
    plot_file: Path | None = opt.plot(
        "Draw Fig. 8 (trajectories for several k_c) and the frontiers against k_c, as PNG.",
    ),
    design_file: Path | None = opt.input_file(
        "--design",
        "A design file (hforce design -o): run its one fixed controller on every row, beside "
        "the per-row designs, to see where it stops working.",
    ),
    max_memory: opt.MaxMemory = opt.DEFAULT_MAX_MEMORY,
) -> None:
    """Regenerate the paper's Table I, H_cl against the disc. law, beside the printed numbers.

    For each stiffness: the Section V design (k_f, x1_d, x2*, gamma1, gamma2)
    and the no-bounce frontiers, as start positions x1^0 < 0 (mm): certified
    (free flight hits the surface at x2*) and simulated (far end of the largest
    no-bounce interval from the surface), for H_cl and for disc. Deviations
    from the paper over 5 % are marked '*'. Exit code 1 when a row's design
    fails a check.

    \b
    Examples:
      hforce sweep                           # Table I's rows
      hforce sweep --kc 1..500 --jobs 2
      hforce sweep --kc 1..1000 --points 20 --plot frontiers.png
      hforce sweep configs/table1.yaml --markdown table1.md
      hforce design -o d.yaml && hforce sweep --kc 1..500 --design d.yaml  # one controller
    """
    from hybridforce.config.schema import SUPPORTED_RANGES
    from hybridforce.config.sweep_file import SweepFile, load_sweep_config
    from hybridforce.output import formats, tables
    from hybridforce.studies import sweep as sw

    check_outputs(
        ("--csv", csv_file), ("--markdown", md_file), ("--plot", plot_file),
        inputs=[("SWEEP", config), ("--design", design_file)],
    )  # fmt: skip
    with input_errors():
        base = load_sweep_config(config) if config is not None else SweepFile()
    flags = {"b_c": "--bc", "f_c_d": "--fd", "force_bandwidth": "--force-bandwidth"}
    flags["search_range"] = "--search-range"
    given = {
        "b_c": bc,
        "f_c_d": fd,
        "force_bandwidth": force_bandwidth,
        "search_range": search_range,
    }
    for key, v in given.items():
        if v is not None:
            opt.in_range(v, _sweep_range(key), flags[key])
    spec_file = base.override(
        **given,
        contact=None if contact is None else contact.value,
        bounce=None if bounce is None else bounce.value,
    )
    opts_kw = spec_file.options()
    if integrator is not Integrator.exact:
        if opts_kw.get("contact", "kelvin-voigt") != "kelvin-voigt":
            raise fail(
                "hforce: error: --integrator sampled|euler supports --contact kelvin-voigt only"
            )
        t_run = opts_kw.get("t_max", sw.SweepOptions.t_max)
        samples(t_run, rate, SWEEP_SAMPLES_LIMIT, "frontier run", "t_max")
        opts_kw.update(integrator=integrator.value, rate=rate)
    if design_file is not None:
        from hybridforce.synthesis.design import design

        fd = design(read_config(design_file))
        opts_kw["fixed"] = (fd.k_p, fd.k_d, fd.k_f, fd.x1_d, fd.gamma1, fd.gamma2)
    opts = sw.SweepOptions(printed_k_f=printed_kf, **opts_kw)
    spec = kc if kc is not None else base.k_c
    spec = list(spec) if isinstance(spec, tuple) else spec
    npts = points if points is not None else base.points
    per_row = SWEEP_PER_ROW + SWEEP_PLOT_PER_ROW * (plot_file is not None)
    if npts is not None:
        budget = Budget(max_memory)
        budget.add(npts * per_row, f"--points {npts}")
        budget.check()
    try:
        if spec is None:
            if npts is not None:
                raise ValueError("--points needs a range A..B for --kc")
            k_cs = [r.k_c for r in sw.paper.TABLE_I]
        elif isinstance(spec, list):
            k_cs = spec
        else:
            k_cs = sw.parse_kc(spec, npts)
    except ValueError as e:
        raise fail(f"hforce: error: --kc: {e}") from None
    low, high = SUPPORTED_RANGES["environment.k_c"]
    outside = [k for k in k_cs if not low <= k <= high]
    if outside:
        raise fail(
            f"hforce: error: --kc {spec if isinstance(spec, str) else num(outside[0])}: expected "
            f"stiffnesses in [{num(low)}, {num(high)}] N/mm, found {num(outside[0])}"
        )
    jobs = workers(jobs, len(k_cs), scheduler)
    budget = Budget(max_memory)
    budget.add(len(k_cs) * per_row, f"--kc ({len(k_cs)} rows)")
    budget.add(PER_WORKER * jobs * (jobs > 1), f"--jobs {jobs}")
    budget.check()
    with executor(jobs, scheduler) as ex:
        advance, close = progress("sweep", len(k_cs))
        try:
            rows = sw.sweep(k_cs, opts, progress=advance, executor=ex)
        finally:
            close()
    if csv_file is not None:
        write(csv_file, formats.sweep_csv(rows), "table")
    if md_file is not None:
        write(md_file, formats.sweep_markdown(rows), "table")
    if plot_file is not None:
        from hybridforce.output import plots

        trajectories = sw.run_sweep_trajectories(rows, opts=opts)  # simulate, then draw
        write_plot(plot_file, lambda p: plots.plot_sweep(rows, trajectories, path=p))

    def render(plain: bool):
        yield from tables.sweep_tables(rows, plain=plain)
        if opts.fixed is not None:
            yield tables.sweep_fixed_table(rows, plain=plain)

    emit(json_, lambda: {"options": opts.__dict__, "rows": [r.to_dict() for r in rows]}, render)
    raise typer.Exit(1 if any(r.failed for r in rows) else 0)
