"""``hforce verify``: any design's checks, plus simulation evidence for Remark 5.2 (a box too)."""

from __future__ import annotations

from pathlib import Path

import typer

from hybridforce.cli import options as opt
from hybridforce.cli.budget import VERIFY_PER_RUN, Budget, executor
from hybridforce.cli.console import StageProgress, closing, emit, fail, progress
from hybridforce.cli.files import check_outputs, load_design, read_config, same_file, write

__all__ = ["verify_cmd"]


def _count(value: int, what: str) -> int:
    if value < 2:
        raise fail(f"hforce: error: {what}: expected a whole number >= 2, found {value}")
    return value


def verify_cmd(
    config: opt.Config = None,
    impacts: int = typer.Option(
        201, "--impacts", help="Impact velocities sampled in [0, x2*] (Remark 5.2)."
    ),
    starts: int = typer.Option(
        101, "--starts", help="Starts (-d, 0) sampled in K0 along the x1 axis."
    ),
    t_max: float = opt.t_max(20.0, "Length of each simulation (s), at most 1e4."),
    law: opt.Law = opt.law(f"The law simulated for the evidence. {opt.LAW_HELP}."),
    jobs: int = opt.jobs("chunks of evidence runs, or of surfaces of a box, in parallel"),
    scheduler: opt.Scheduler = None,
    json_: opt.Json = False,
    max_memory: opt.MaxMemory = opt.DEFAULT_MAX_MEMORY,
    suggest: bool = typer.Option(
        False,
        "--suggest",
        help="For a design that fails, find the nearest design that passes: the smallest relative "
        "change to the controller keys CONFIG gave (thresholds and x1_d before P_f, k_v, then "
        "k_f, k_p, k_d), confirmed by verify. The exit code stays verify's own.",
    ),
    output: Path | None = opt.output(
        "With --suggest: write the suggested design as YAML (every controller key explicit, "
        "as 'hforce design -o'); not CONFIG itself."
    ),
    engine: str | None = typer.Option(
        None,
        "--engine",
        metavar="mujoco",
        help="Also run the certified starts and impacts (and two starts in force control) in "
        "MuJoCo: the exported controller on MuJoCo's own contact, beside hforce's sampled loop "
        "with the unilateral contact; exit 1 when they disagree (verdicts, switches, 1 % on "
        "impact, peak and final force) or a certified start bounces there. Extra [mujoco].",
        show_default=False,
    ),
    surface: str | None = opt.surface(
        opt.SURFACE_HELP.replace(
            "[default:", "Without it, a box is checked on its grid and random surfaces.  [default:"
        )
    ),
) -> None:
    """Verify any design: every check of 'hforce design', plus simulation evidence for Remark 5.2.

    Keys given in CONFIG are checked as given; absent ones are synthesised as
    'hforce design' does, and the output says which is which. Then, by exact
    simulation: impacts at every sampled v in [0, x2*] switch to force control
    inside L_VF(r_max), never bounce and regulate f_c to f_c^d; every sampled
    start of K0 lands without bouncing. With a robot in CONFIG (plant.mass,
    controller.rate, sensor, actuator, environment.model), the certified
    starts also run on the robot's loop; rate_min, the lowest controller rate
    that works, is always reported. With a box of surfaces (environment.k_c
    or b_c a range), the controller is checked on a 5 x 5 grid of surfaces
    and 10 random ones (seed 0), each with its own P_f, and each check
    reports its coverage and worst surface. With --suggest, a design that
    fails also gets the nearest design that passes (what changed, from what to
    what, and which failing check each change repairs), written by -o. Exit
    code 0 when every check passes, 1 when one fails (with --suggest too: the
    code is the input's verdict, not the suggestion's), 2 for bad input.

    \b
    Examples:
      hforce verify configs/paper_printed.yaml   # the printed P_f: fails Q_f
      hforce design -o d.yaml && hforce verify d.yaml
      hforce verify configs/stiff.yaml --json
      hforce verify configs/robot_steel.yaml     # the certified starts on the robot's loop
      hforce verify configs/follow_up.yaml --suggest -o fixed.yaml   # then: hforce verify fixed.yaml
      hforce verify configs/robot_foam.yaml --engine mujoco   # the certified starts in MuJoCo too
      hforce verify box.yaml --surface worst   # the box's controller on its worst surface only
    """
    from hybridforce.output import mujoco as mujoco_tables
    from hybridforce.output import robust as robust_out
    from hybridforce.output import tables
    from hybridforce.studies.verify import verify

    where = opt.parse_surface(surface)
    _count(impacts, "--impacts")
    _count(starts, "--starts")
    if suggest and where is not None:
        raise fail(
            "hforce: error: --suggest: expected the file's own surface, found --surface "
            f"{surface} (a suggestion is a design for the file, not for another surface)"
        )
    if output is not None and not suggest:
        raise fail(f"hforce: error: -o {output}: expected --suggest with it, found none")
    check_outputs(("-o", output))
    if output is not None and config is not None and same_file(output, config):
        raise fail(
            f"hforce: error: -o {output}: expected a file other than CONFIG, found CONFIG itself"
        )
    if engine is not None:
        _check_engine(engine)
    budget = Budget(max_memory)
    budget.add((impacts + starts) * VERIFY_PER_RUN, f"--impacts {impacts} and --starts {starts}")
    budget.check()
    cfg = read_config(config)
    chosen = None
    if where is not None:  # the file's controller on one other surface: verify that surface
        chosen = load_design(config, where)
        cfg = chosen.config
    if cfg.box is not None:
        if suggest:
            raise fail(
                "hforce: error: --suggest: expected one surface, found a box "
                "(environment.k_c or b_c a range)"
            )
        from hybridforce.studies.verify_box import verify_box
        from hybridforce.synthesis.robust import GRID, grid_surfaces

        total = len(grid_surfaces(cfg.box, GRID)) + 10
        with executor(jobs, scheduler) as ex, closing(progress("surfaces", total)) as advance:
            rb = verify_box(
                cfg, impacts=impacts, starts=starts, t_max=t_max, law=law.value, progress=advance,
                executor=ex,
            )  # fmt: skip
        eng = _engine(cfg, engine, law.value)

        def render_box(plain: bool):
            yield from robust_out.robust_tables(rb, plain=plain, command="verify")
            if eng is not None:
                yield mujoco_tables.engine_table(eng, plain=plain)

        emit(
            json_,
            lambda: (
                {**rb.to_dict(), "suggestion": None}
                | ({} if eng is None else {"engine": eng.to_dict()})
            ),
            render_box,
        )
        raise typer.Exit(0 if rb.ok and (eng is None or eng.ok) else 1)
    stages = StageProgress()
    try:
        with executor(jobs, scheduler) as ex:
            rep = verify(
                cfg, impacts=impacts, starts=starts, t_max=t_max, law=law.value,
                with_rate_min=True, progress=stages, executor=ex,
            )  # fmt: skip
    finally:
        stages.close()
    if chosen is not None:  # the same numbers; where each key came from is the file's
        from dataclasses import replace

        rep = replace(rep, design=chosen.design)
    sug = None
    if suggest and not rep.ok:
        from hybridforce.studies.suggest import suggest as find

        with executor(jobs, scheduler) as ex:
            sug = find(
                cfg, rep, impacts=impacts, starts=starts, t_max=t_max, law=law.value, executor=ex
            )
    if output is not None:
        _write_suggestion(output, rep, sug)
    eng = _engine(cfg, engine, law.value)

    def render(plain: bool):
        yield from tables.verify_tables(rep, plain=plain, surface=ran)
        if eng is not None:
            yield mujoco_tables.engine_table(eng, plain=plain)
        if suggest:
            from hybridforce.output.suggest import suggestion_table

            wrote = output if output is not None and (sug is None or sug.ok) else None
            yield suggestion_table(sug, plain=plain, output=wrote)

    d = rep.design
    ran = chosen.surface if chosen is not None else {
        "k_c": d.k_c, "b_c": d.b_c, "which": "nominal", "covered": True,
    }  # fmt: skip

    def doc() -> dict:
        out = {
            **rep.to_dict(),
            "suggestion": None if sug is None else sug.to_dict(),
            "surface": ran,
        }
        return out if eng is None else {**out, "engine": eng.to_dict()}

    emit(json_, doc, render)
    raise typer.Exit(0 if rep.ok and (eng is None or eng.ok) else 1)


def _check_engine(engine: str) -> None:
    """--engine: mujoco, installed; else one line and exit 2."""
    if engine != "mujoco":
        raise fail(f"hforce: error: --engine: expected mujoco, found {engine!r}")
    from hybridforce.simulation.mujoco_loop import mujoco_available

    if not mujoco_available():
        raise fail(
            "hforce: error: --engine mujoco: expected the optional package mujoco, found it not "
            "installed: pip install 'hybridforce[mujoco]'"
        )


def _engine(cfg, engine: str | None, law: str):
    """--engine mujoco: the file's design (a box: its controller on the nominal surface) in MuJoCo."""
    if engine is None:
        return None
    from hybridforce.output.export import exported_python
    from hybridforce.studies.engines import compare_engines
    from hybridforce.studies.run import file_design

    d = file_design(cfg).design
    from hybridforce.cli.budget import MUJOCO_STEPS_LIMIT
    from hybridforce.simulation.mujoco_loop import calibrate

    rate = d.robot.rate or 1000.0
    cal = calibrate(d.robot.mass, d.k_c, d.b_c, rate)
    steps = 7 * 5.0 * rate * cal.steps_per_sample  # seven cases of at most 5 s
    if steps > 7 * MUJOCO_STEPS_LIMIT:
        raise fail(
            f"hforce: error: --engine mujoco: expected at most {7 * MUJOCO_STEPS_LIMIT:.3g} MuJoCo "
            f"steps, found up to {steps:.3g} ({cal.steps_per_sample} per sample at {rate:g} Hz, "
            f"set by the {cal.limit}): lower controller.rate"
        )
    with closing(progress("MuJoCo", 7)) as advance:
        try:
            return compare_engines(d, exported_python, law=law, progress=advance)
        except ValueError as e:
            raise fail(f"hforce: error: {e}") from None


def _write_suggestion(output: Path, rep, sug) -> None:
    """-o: the suggested design (or the input's own, when it passes); nothing when none passes."""
    from hybridforce.cli.console import stderr
    from hybridforce.config.load import dump_config_yaml

    d = rep.design
    if sug is None:
        from hybridforce.studies.suggest import controller_mapping

        mapping = {**d.to_config_mapping(), "controller": controller_mapping(d)}
        what = "it passes verify unchanged"
    elif sug.ok:
        mapping = sug.to_config_mapping()
        what = "changed: " + ", ".join(
            f"{c.key}" if c.key == "P_f" else f"{c.key} {c.was:.6g} -> {c.now:.6g}"
            for c in sug.changes
        )
    else:
        stderr().print(f"no design that passes verify was found: {output} not written")
        return
    header = (
        f"hforce verify --suggest of {d.source}: the nearest design found that passes verify,",
        "every controller key explicit.",
        what,
        "Units: mm, s, N. Re-run: hforce verify THIS_FILE",
    )
    write(output, dump_config_yaml(mapping, header=header), "suggested design")
