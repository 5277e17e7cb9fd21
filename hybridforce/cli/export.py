"""``hforce export``: the design's controller as Python, C or a ROS 2 parameters file."""

from __future__ import annotations

import sys
from pathlib import Path

import typer

from hybridforce.cli import options as opt
from hybridforce.cli.console import emit, emit_stderr, fail
from hybridforce.cli.files import check_outputs, load_design, write

__all__ = ["export_cmd"]

LANGS = ("python", "c", "ros2", "mjcf")
UNITS = ("mm", "si")


def _choice(flag: str, choices: tuple[str, ...]):
    """A callback: the value one of ``choices``, else one line and exit 2."""

    def check(value: str | None) -> str | None:
        if value is None:
            raise fail(f"hforce: error: {flag}: expected one of {', '.join(choices)}, found none")
        if value not in choices:
            raise fail(
                f"hforce: error: {flag}: expected one of {', '.join(choices)}, found {value!r}"
            )
        return value

    return check


def export_cmd(
    config: opt.Config = None,
    lang: str = typer.Option(
        None,
        "--lang",
        callback=_choice("--lang", LANGS),
        metavar="python|c|ros2|mjcf",
        help="python: one standard-library file (class HybridForceController); c: one "
        "header-only C99 file, no allocation; ros2: a parameters file "
        "(hybrid_force_controller: ros__parameters:); mjcf: the 1-DOF loop as a MuJoCo model, "
        "its contact calibrated to the surface (the calibration explained in comments).",
        show_default=False,
    ),
    output: Path | None = opt.output("Write the export to FILE.  [default: stdout]"),
    units: str = typer.Option(
        "mm",
        "--units",
        callback=_choice("--units", UNITS),
        metavar="mm|si",
        help="What the exported controller takes: mm (mm, mm/s, N: the design's units) or si "
        "(m, m/s, N, converted to mm inside).",
    ),
    law: opt.Law = opt.law(f"The switching law exported. {opt.LAW_HELP}."),
    check: bool = typer.Option(
        False,
        "--check",
        help="Replay hforce's sampled loop (the certified starts 0.1, 0.5, 0.9 d_cert from rest, "
        "impacts at 0.5 and 0.9 x2*, and two starts in force control) through the export and "
        "compare its u with the loop's, sample by sample, to 1e-12 relative; C is compiled "
        "with the system's cc. Exit 1 when they differ.",
    ),
    json_: bool = typer.Option(
        False,
        "--json",
        help="With --check: print the check as one JSON document on stdout (the export then "
        "goes only to -o).",
    ),
) -> None:
    """Export the design's controller: kappa_P, kappa_F, the law, the filter and u_max, baked in.

    One call of step(f_measured, x1, x2) is one sample at the design's rate
    (controller.rate, else 1000 Hz): it filters the measured force as the
    design's sensor filter does, lets the law decide the mode, computes u and
    saturates it to u_max. The delay and the sensor bias belong to the robot,
    and the mass enters only through the gains: the controller is given none.
    Exit code 0, 1 when --check finds a difference, 2 for bad input.

    \b
    Examples:
      hforce export configs/robot_foam.yaml --lang python -o controller.py
      hforce export configs/robot_foam.yaml --lang c -o hforce_controller.h --check
      hforce export design.yaml --lang ros2 --units si -o params.yaml
      hforce export configs/robot_foam.yaml --lang python --check --json
      hforce export configs/robot_foam.yaml --lang mjcf -o foam.xml --check
    """
    from hybridforce.output.export import check_table, python_source, render
    from hybridforce.studies.export_check import check_export, exported_controller

    if json_ and not check:
        raise fail("hforce: error: --json: expected --check with it, found none")
    check_outputs(("-o", output), inputs=[("CONFIG", config)])
    d = load_design(config).design
    path = config if config is not None and str(config) != "-" else None
    e = exported_controller(d, law.value, units, path)
    if lang == "mjcf":
        _mjcf(d, output, json_, check)
    text = render(e, lang)
    if output is not None and str(output) != "-":
        write(output, text, f"{lang} export")
    elif not json_:
        sys.stdout.write(text)
    if not check:
        raise typer.Exit(0)
    if lang == "ros2":
        res = check_export(d, python_source(e), "ros2", units, law.value, parameters=text)
    else:
        res = check_export(d, text, lang, units, law.value)

    if json_:
        emit(True, res.to_dict, lambda plain: [])
    elif res.skipped is not None:
        sys.stderr.write(f"export --check ({res.lang}): skipped: {res.skipped}\n")
    else:  # on stderr, the export may be on stdout; the last line is the verdict
        emit_stderr(lambda plain: [check_table(res, plain)])
        sys.stderr.write(
            f"largest relative difference {res.max_rel_diff:.3g} "
            f"(tolerance {res.tolerance:g}): {'ok' if res.ok else 'FAILED'}\n"
        )
    raise typer.Exit(0 if res.ok or res.skipped is not None else 1)


def _mjcf(d, output, json_: bool, check: bool) -> None:
    """--lang mjcf: write the model; with --check, probe its contact against k_c x1 + b_c x2."""
    from hybridforce.output.export import mjcf_source
    from hybridforce.simulation.mujoco_loop import mujoco_available, probe_contact

    text = mjcf_source(d)
    if output is not None and str(output) != "-":
        write(output, text, "mjcf export")
    elif not json_:
        sys.stdout.write(text)
    if not check:
        raise typer.Exit(0)
    if not mujoco_available():
        raise fail(
            "hforce: error: --check with --lang mjcf: expected the optional package mujoco, found "
            "it not installed: pip install 'hybridforce[mujoco]'"
        )
    probes = probe_contact(text, d.k_c, d.b_c)
    tol = 1e-9
    worst = max(abs(got - exp) / max(abs(exp), 1e-300) for _, exp, got in probes)
    ok = worst <= tol

    def doc() -> dict:
        return {
            "lang": "mjcf", "tolerance": tol, "ok": ok, "max_rel_diff": worst,
            "probes": [{"probe": n, "expected": e, "mujoco": g} for n, e, g in probes],
        }  # fmt: skip

    def lines(plain: bool):
        yield "export --check (mjcf): MuJoCo's contact force in the model against k_c x1 + b_c x2"
        for n, exp, got in probes:
            yield f"  {n:<28} expected {exp:.10g} N  MuJoCo {got:.10g} N"
        yield f"largest relative difference {worst:.3g} (tolerance {tol:g}): {'ok' if ok else 'FAILED'}"

    if json_:
        emit(True, doc, lines)
    else:
        sys.stderr.write("".join(s + "\n" for s in lines(True)))
    raise typer.Exit(0 if ok else 1)
