"""``hforce design``: the Section V synthesis and every check it relies on (a box: robust design).

Its start-up is a goal (issue 14, tests/test_startup.py): this module imports
nothing of the library at import time, and the body nothing of scipy or
matplotlib.
"""

from __future__ import annotations

import sys
from pathlib import Path

import typer

from hybridforce.cli import options as opt
from hybridforce.cli.console import StageProgress, emit, fail, progress
from hybridforce.cli.files import check_outputs, read_config, write

__all__ = ["design_cmd"]


def design_cmd(
    config: opt.Config = None,
    json_: opt.Json = False,
    output: Path | None = opt.output(
        "Write the complete design as YAML (every controller key explicit, P_f included)."
    ),
    rate_min: bool | None = typer.Option(
        None,
        "--rate-min/--no-rate-min",
        help="Find rate_min, the lowest controller rate at which no certified start bounces and "
        "the force settles (bisection).  [default: when the file describes a robot]",
        show_default=False,
    ),
) -> None:
    """Synthesise the hybrid controller of Section V and check every condition it relies on.

    Reads k_c, b_c and f_c^d (and any controller key you fix) from YAML, runs
    Lemma 5.1 and items a)-e), and prints each value with its admissible range.
    Exit code 0 when every check passes, 1 when one fails, 2 for bad input.

    \b
    Examples:
      hforce design                          # the paper's worked example
      hforce design configs/stiff.yaml --json
      hforce design env.yaml -o design.yaml  # then: hforce simulate design.yaml
      hforce design configs/robot_foam.yaml  # a 2 kg arm at 500 Hz: robot table, rate_min
    """
    check_outputs(("-o", output), inputs=[("CONFIG", config)])
    cfg = read_config(config)
    if cfg.box is not None:
        _robust_design(cfg, json_, output)
    from hybridforce.synthesis.design import design

    d = design(cfg)  # one surface: what load_design(config) gives, without reading the file again
    if output is not None:
        from hybridforce.config.load import dump_config_yaml

        header = (
            f"hforce design of {d.source}: every controller key explicit, P_f included.",
            "Units: mm, s, N. Re-run: hforce design THIS_FILE",
        )
        write(output, dump_config_yaml(d.to_config_mapping(), header=header), "design")
    from hybridforce.studies.robotcheck import design_on_robot

    stages = StageProgress()
    try:
        rd = design_on_robot(d, find_rate_min=rate_min, progress=stages)
    finally:
        stages.close()
    d, rmin, robot_ev = rd.design, rd.rate_min, rd.evidence

    def doc():
        out_doc = d.to_dict()
        if rmin is not None:
            out_doc["rate_min"] = rmin.to_dict()
        return out_doc

    def render(plain: bool):
        from hybridforce.output import tables

        *parts, nxt = tables.design_tables(d, plain=plain)
        yield from parts
        if not d.robot.ideal or rmin is not None:
            yield tables.robot_table(d.robot, rmin, robot_ev, plain=plain, mass_from=d.mass_from)
        yield nxt

    emit(json_, doc, render)
    raise typer.Exit(0 if rd.ok else 1)


def _robust_design(cfg, json_: bool, output) -> None:
    """``hforce design`` on a box of surfaces (environment.k_c or b_c a range)."""
    from hybridforce.synthesis.robust import robust_design

    if cfg.controller.rho is not None or cfg.controller.P_f is not None:
        raise fail(
            "hforce: error: controller.rho / controller.P_f: expected neither with a box "
            "(each surface gets its own P_f), found one"
        )
    advance, close = progress("robust design", 16)
    try:
        r = robust_design(cfg, progress=advance)
    finally:
        close()
    if output is not None:
        if r.controller is None:
            sys.stderr.write(f"note: -o {output}: the box admits no controller; nothing written\n")
        else:
            from hybridforce.config.load import dump_config_yaml
            from hybridforce.synthesis.robust import box_config_mapping

            header = (
                f"hforce design of {cfg.source}: one controller for the box of surfaces.",
                "Units: mm, s, N. simulate/verify/basin/noise/report run this controller.",
            )
            write(output, dump_config_yaml(box_config_mapping(cfg, r), header=header), "design")
    from hybridforce.output import robust as robust_out

    emit(json_, r.to_dict, lambda plain: robust_out.robust_tables(r, plain=plain))
    raise typer.Exit(0 if r.ok else 1)
