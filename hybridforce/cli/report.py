"""``hforce report``: one self-contained HTML report of a design, for a reviewer."""

from __future__ import annotations

import sys
from pathlib import Path

import typer

from hybridforce.cli import options as opt
from hybridforce.cli.console import fail, input_errors, progress
from hybridforce.cli.files import (
    check_outputs,
    check_stdin,
    have_matplotlib,
    read_config,
    read_input,
    write,
)

__all__ = ["report_cmd"]


def report_cmd(
    config: opt.Config = None,
    output: Path = opt.output(
        "The HTML file to write; - is stdout (a file or a pipe, not a terminal).", required=True
    ),
    sweep_file: Path | None = opt.input_file(
        "--sweep", "Add the Table I comparison for this sweep file.", metavar="SWEEP"
    ),
    noise: bool = typer.Option(False, "--noise", help="Add a noise summary (100 runs per cell)."),
    basin: bool = typer.Option(
        False,
        "--basin",
        help="Add the basin map (both laws; 60 rows, 60 columns on x1 < 0 and 60 on x1 >= 0).",
    ),
    surface: str | None = opt.surface(
        opt.SURFACE_HELP.replace(
            "  [default:",
            " A box file's report adds its box section "
            "(coverage map, every check's coverage) whatever the surface.  [default:",
        )
    ),
) -> None:
    """Write one self-contained HTML report: design, checks, the Fig. 7 run, verification.

    Inline CSS, figures embedded as PNG data, nothing fetched: readable offline
    and printable; -o - writes it to stdout (a file or a pipe), the figures
    inside it. The header states the tool version, the input file's
    SHA-256 and the exact command. CONFIG or --sweep (one of them) may be -, stdin. Exit code 0 when the design and its
    verification pass, 1 otherwise, 2 for bad input.

    \b
    Examples:
      hforce report -o report.html
      hforce report configs/robot_foam.yaml -o foam.html --basin --noise
      hforce report -o table1.html --sweep configs/table1.yaml
      hforce report box.yaml -o box.html --surface worst   # a box: its coverage, runs on its worst surface
      generate-env | hforce report - -o - | gzip > report.html.gz
    """
    from hybridforce import __version__
    from hybridforce.output import figures, html
    from hybridforce.studies import dossier

    if not have_matplotlib():
        raise fail(
            "hforce: error: report needs matplotlib for its figures: pip install 'hybridforce[plot]'"
        )
    where = opt.parse_surface(surface)
    inputs = [("CONFIG", config), ("--sweep", sweep_file)]
    check_stdin(inputs)
    check_outputs(("-o", output), inputs=inputs, stdout_ok=True)
    # each input is read once: stdin cannot be read again, and the digest is of what was read
    config_bytes = read_input(config)
    cfg = read_config(config, config_bytes)
    sweep_bytes = read_input(sweep_file)
    if sweep_file is not None:
        from hybridforce.config.sweep_file import load_sweep_config

        with input_errors():
            load_sweep_config(sweep_file, sweep_bytes)
    stages = (
        ["simulate", "verify"]
        + ["box"] * (cfg.box is not None)
        + ["basin"] * basin
        + ["noise"] * noise
        + ["sweep"] * (sweep_file is not None)
    )
    advance, close = progress("report", len(stages))
    done = []

    def step(stage: str) -> None:
        done.append(stage)
        advance(len(done) - 1, len(stages))

    try:
        with input_errors():
            doc = dossier.build(
                config, basin_grid=60 if basin else 0, noise_runs=100 if noise else 0,
                sweep_file=sweep_file, progress=step, surface=where, config_bytes=config_bytes,
                sweep_bytes=sweep_bytes,
            )  # fmt: skip
        doc = figures.with_figures(doc)
    finally:
        close()
    command = "hforce " + " ".join(sys.argv[1:]) if sys.argv[1:] else "hforce report"
    write(output, html.html_report(doc, command, __version__), "report")
    raise typer.Exit(0 if doc.ok else 1)
