"""``hforce tune``: choose the gains of a file's environment and robot (a seeded search)."""

from __future__ import annotations

import os
from enum import Enum
from pathlib import Path

import typer

from hybridforce.cli import options as opt
from hybridforce.cli.console import StageProgress, emit, fail
from hybridforce.cli.files import check_outputs, read_config, write, write_plot

__all__ = ["Objective", "tune_cmd"]

Objective = Enum("Objective", {k: k for k in ("distance", "impact", "settling")}, type=str)


def tune_cmd(
    config: opt.Config = None,
    output: Path | None = opt.output(
        "Write the tuned design as YAML (every controller key explicit, P_f included)."
    ),
    objective: Objective = typer.Option(
        Objective("distance"),
        "--objective",
        help="What to maximise: distance (the certified start distance d_cert), impact (the "
        "admissible impact velocity x2*) or settling (the shortest force settling time).",
    ),
    settling_time: float | None = typer.Option(
        None,
        "--settling-time",
        help="Longest force settling time (s, +-2 %), simulated from rest at the certified "
        "start.  [default: setpoint.settling_time of the file, else 1]",
        show_default=False,
        metavar="S",
    ),
    damping_min: float | None = typer.Option(
        None,
        "--damping-min",
        help="Least damping ratio zeta_F of the force loop.  [default: controller.damping_min "
        "of the file, else 0.5]",
        show_default=False,
        metavar="Z",
    ),
    seed: int = opt.seed("Seed of the search: one seed, one answer."),
    budget: int = typer.Option(
        800,
        "--budget",
        help="Designs the search evaluates (each about 3 ms, plus a simulation for those that "
        "pass the design's checks).",
    ),
    plot_file: Path | None = opt.plot(
        "Draw the Pareto front (objective against settling time, and rate_min) to a PNG."
    ),
    json_: opt.Json = False,
) -> None:
    """Tune the controller for the file's environment and robot: gains, thresholds and rho.

    Searches k_p, k_d, k_f (its bandwidth), k_v, the x1_d factor, the threshold
    positions and the margin of x2* (hence rho) for the best OBJECTIVE subject
    to: every check of 'hforce design' passes; zeta_F >= --damping-min; from
    rest at the certified start (0.9 d_cert) the arm does not bounce and the
    force settles within --settling-time on the robot's sampled loop (the exact
    loop without a robot rate); with a robot rate, rate_min <= half of it; and
    the tuned file passes 'hforce verify'. Prints the file's design beside the
    tuned one. Exit code 0 when a design satisfies every constraint, 1 when
    none does (the binding constraint is named), 2 for bad input.

    \b
    Examples:
      hforce tune configs/robot_foam.yaml -o tuned.yaml   # then: hforce verify tuned.yaml
      hforce tune configs/very_stiff.yaml --objective impact --json
      hforce tune env.yaml --settling-time 0.5 --damping-min 0.7 --plot pareto.png
    """
    if not 10 <= budget <= 100000:
        raise fail(
            f"hforce: error: --budget: expected a whole number in [10, 100000], found {budget}"
        )
    for flag, value, bounds in (
        ("--settling-time", settling_time, (1e-3, 100.0)),
        ("--damping-min", damping_min, (1e-3, 10.0)),
    ):
        if value is not None:
            opt.in_range(value, bounds, flag)
    check_outputs(("-o", output), ("--plot", plot_file))
    if output is not None and config is not None and _same_file(output, config):
        raise fail(
            f"hforce: error: -o {output}: expected a file other than the input, found the input"
        )
    cfg = read_config(config)
    if cfg.box is not None:
        raise fail(
            "hforce: error: environment: expected one surface, found a box (tune a surface; "
            "'hforce design' covers a box)"
        )
    from hybridforce.studies.tune import DEFAULT_DAMPING_MIN, DEFAULT_SETTLING_TIME, tune

    if settling_time is None:
        settling_time = cfg.setpoint.settling_time or DEFAULT_SETTLING_TIME
    if damping_min is None:
        damping_min = cfg.controller.damping_min or DEFAULT_DAMPING_MIN
    stages = StageProgress()
    try:
        r = tune(
            cfg, objective=objective.value, settling_time=settling_time,
            damping_min=damping_min, seed=seed, budget=budget, progress=stages,
        )  # fmt: skip
    finally:
        stages.close()
    d = (r.tuned or r.best).design
    if output is not None and r.tuned is not None:
        from hybridforce.config.load import dump_config_yaml

        header = (
            f"hforce tune of {d.source} (objective {r.objective}, seed {r.seed}): every "
            "controller key explicit, P_f included.",
            "Units: mm, s, N. Check it: hforce verify THIS_FILE",
        )
        write(output, dump_config_yaml(d.to_config_mapping(), header=header), "tuned design")
    if plot_file is not None:
        from hybridforce.output.plots import plot_tune

        write_plot(plot_file, lambda p: plot_tune(r, path=p))

    def doc():
        out = d.to_dict() if d is not None else {}
        out["tune"] = r.to_dict()
        return out

    def render(plain: bool):
        from hybridforce.output.tune import tune_tables

        yield from tune_tables(r, plain=plain)

    emit(json_, doc, render)
    if r.binding:
        import sys

        sys.stderr.write(f"hforce tune: no design satisfies every constraint: {r.binding}\n")
    raise typer.Exit(0 if r.ok else 1)


def _same_file(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.realpath(a) == os.path.realpath(b)
