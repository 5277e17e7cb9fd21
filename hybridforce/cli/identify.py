"""``hforce identify``: fit the contact of a force/position log; -o writes an environment file."""

from __future__ import annotations

from enum import Enum
from pathlib import Path

import typer

from hybridforce.cli import options as opt
from hybridforce.cli.console import emit, fail, input_errors
from hybridforce.cli.files import check_outputs, write, write_plot

__all__ = ["Model", "Units", "identify_cmd"]

Model = Enum("Model", {k: k for k in ("auto", "kelvin-voigt", "hunt-crossley")}, type=str)
Units = Enum("Units", {k: k for k in ("mm", "si")}, type=str)


def identify_cmd(
    log: Path = typer.Argument(
        ...,
        help="CSV log with a header row: t (s), x, f (N), optional v.",
        parser=opt.in_path,
        metavar="LOG.csv",
        show_default=False,
    ),
    columns: str | None = typer.Option(
        None,
        "--columns",
        help="Map the roles to the header's names: t=time,x=z,f=fz,v=vz.",
        show_default=False,
        metavar="MAP",
    ),
    units: Units = typer.Option(
        Units("mm"), "--units", help="mm: mm, mm/s, N; si: m, m/s, N (converted to mm)."
    ),
    normal: int = typer.Option(
        1, "--normal", help="1: x grows towards the surface; -1: flip x (and v)."
    ),
    model: Model = typer.Option(
        Model("auto"),
        "--model",
        help="The contact model to write; auto: the lower BIC of the two fits.",
    ),
    box: float | None = typer.Option(
        None,
        "--box",
        help="Write k_c and b_c as their confidence interval at this level (e.g. 0.95), so "
        "that 'hforce design' makes one robust controller for the box.",
        show_default=False,
        metavar="LEVEL",
    ),
    fd: float | None = typer.Option(
        None,
        "--fd",
        help="setpoint.f_c_d of -o (N).  [default: the median steady contact force of the log]",
        show_default=False,
        metavar="F",
    ),
    seed: int = opt.seed("Seed of the bootstrap: one seed, one answer."),
    boot: int = typer.Option(
        200, "--boot", help="Bootstrap replicates of the confidence intervals.", metavar="N"
    ),
    output: Path | None = opt.output(
        "Write an environment file that 'hforce design' reads (environment, setpoint, "
        "controller.rate, sensor.bias)."
    ),
    plot_file: Path | None = opt.plot(
        "Draw force against penetration with the fitted curves, and the residuals, to a PNG."
    ),
    json_: opt.Json = False,
) -> None:
    """Identify the contact from a log: surface, sensor bias, Kelvin-Voigt and Hunt-Crossley fits.

    Estimates the surface position and the sensor bias, fits eq. (5)
    (k_c, b_c, linear least squares) and Hunt-Crossley (k, n, alpha, nonlinear
    least squares), picks the better by BIC, and gives seeded bootstrap
    confidence intervals. Without a v column the velocity is the
    Savitzky-Golay derivative of x, which biases b_c low (docs/identify.md).
    Exit code 0 on success, 2 for a bad log (one line naming the file and line).

    \b
    Examples:
      hforce identify press.csv -o env.yaml      # then: hforce design env.yaml
      hforce identify log.csv --columns t=time,x=z,f=fz --units si --normal -1 --json
      hforce identify log.csv --box 0.95 -o box.yaml --plot fit.png
    """
    if normal not in (1, -1):
        raise fail(f"hforce: error: --normal: expected 1 or -1, found {normal}")
    if box is not None and not 0.5 <= box < 1.0:
        raise fail(f"hforce: error: --box: expected a level in [0.5, 1), found {box}")
    if fd is not None:
        opt.in_range(fd, (1e-6, 1e6), "--fd", " N")
    if not 20 <= boot <= 10000:
        raise fail(f"hforce: error: --boot: expected a whole number in [20, 10000], found {boot}")
    check_outputs(("-o", output), ("--plot", plot_file), inputs=[("LOG", log)])
    from hybridforce.config.log_file import parse_columns, read_log
    from hybridforce.studies.identify import identify

    with input_errors():
        data = read_log(str(log), parse_columns(columns), units.value, normal)
        r = identify(data, model=model.value, seed=seed, n_boot=boot, box_level=box)
    if output is not None:
        from hybridforce.config.load import dump_config_yaml
        from hybridforce.output.identify import fit_quality_lines

        steady = (
            f"setpoint.f_c_d = {fd:g} N (--fd)"
            if fd is not None
            else "setpoint.f_c_d: the median steady contact force of the log (choose yours)"
        )
        header = (
            f"hforce identify of {log}: units mm, s, N. Design: hforce design THIS_FILE",
            *fit_quality_lines(r),
            steady,
            "controller.rate: the log's sample rate (sensor.bias needs a sampled controller)",
            "plant.mass is not identified: add the arm's mass along the normal",
        )
        if box is not None:
            header += (f"k_c, b_c: their {box:g} confidence intervals (a box: robust design)",)
        if r.model == "hunt-crossley":
            header += ("k_c, b_c: the Kelvin-Voigt fit, the nominal surface of the design",)
        write(output, dump_config_yaml(r.to_config_mapping(fd), header=header), "environment")
    if plot_file is not None:
        from hybridforce.output.plots import plot_identify

        write_plot(plot_file, lambda p: plot_identify(r, path=p))

    def render(plain: bool):
        from hybridforce.output.identify import identify_tables

        yield from identify_tables(r, plain=plain)

    emit(json_, lambda: {"identify": r.to_dict()}, render)
    raise typer.Exit(0)
