"""Results -> the tables of each command (design, simulate, sweep, noise, verify, basin). No numerics here.

Each function returns :class:`~hybridforce.output.terminal.FitTable` values,
plain ASCII when ``plain`` (off a terminal), for the command line to print.
"""

from __future__ import annotations

import math
from typing import Any

from hybridforce import paper
from hybridforce.output.formats import SWEEP_COLUMNS, fmt, sweep_cells
from hybridforce.output.terminal import FitTable, table, verdict_cell

__all__ = [
    "basin_table",
    "check_value",
    "checks_table",
    "clean_value",
    "design_tables",
    "matrix_text",
    "next_step_command",
    "next_step_table",
    "noise_table",
    "robot_table",
    "simulation_tables",
    "surface_words",
    "sweep_fixed_table",
    "sweep_table",
    "sweep_tables",
    "verify_tables",
]


def _interval(lo, hi, digits=4) -> str:
    return f"[{fmt(lo, digits)}, {fmt(hi, digits)}]"


# ---------------------------------------------------------------------------
# design


def design_tables(d, plain: bool = False) -> list[FitTable]:
    """The design as two tables: values with their admissible ranges, then the checks.

    Parameters
    ----------
    d : Design
        The design (:func:`hybridforce.synthesis.design.design`).
    plain : bool
        Plain ASCII (not a terminal).

    Returns
    -------
    list of FitTable
        The values (quantity, unit, value, admissible range, source; and the
        paper's Section VII values when ``d`` is its worked example), then
        :func:`checks_table` of ``d.checks``.
    """
    worked = paper.is_worked_example(d.k_c, d.b_c, d.f_c_d, d.k_f, d.k_p, d.k_d)
    pp = paper.WORKED_EXAMPLE if worked else {}

    def pv(key):
        v = pp.get(key)
        return fmt(v) if v is not None else ""

    src = lambda key: "given" if key in d.given else "synthesised"  # noqa: E731
    rows = [
        ("k_c", "N/mm", fmt(d.k_c), "> 0", "input", pv("k_c")),
        ("b_c", "N s/mm", fmt(d.b_c), "> 0", "input", pv("b_c")),
        (
            "f_c^d",
            "N",
            fmt(d.f_c_d),
            f"(0, {fmt(d.f_c_max)})" if d.f_c_max else "> 0",
            "input",
            pv("f_c_d"),
        ),
        (
            "k_p, k_d",
            "",
            f"{fmt(d.k_p)}, {fmt(d.k_d)}",
            "> 0",
            "given" if "k_p" in d.given or "k_d" in d.given else "default",
            pv("k_p"),
        ),
        (
            "k_f",
            "",
            fmt(d.k_f),
            _interval(*d.k_f_interval) if d.k_f_interval else "empty",
            src("k_f"),
            pv("k_f"),
        ),
        ("  eq. (12) bound", "", "", f"(0, {fmt(d.k_f_eq12)})", "as printed", ""),
        ("beta", "rad", fmt(d.beta, 6), "", "arctan(-k_c/b_c)", ""),
        (
            "rho = p2/p1",
            "",
            fmt(d.rho, 6),
            _interval(*d.rho_interval, digits=6) if d.rho_interval else "empty",
            "max decay rate" if d.rho_rule.startswith("max decay") else d.rho_rule,
            "",
        ),
        (
            "P_f [a c; c b]",
            "",
            matrix_text(d.P_f),
            "P_f > 0, eq. (9)",
            src("P_f"),
            "a 2, b 0.01, c 0.06" if worked else "",
        ),
        ("Q_f", "", matrix_text(d.Q_f), "Q_f > 0", "eq. (11)", ""),
        ("x1_F", "mm", fmt(d.x1_F), "", "f_c^d/k_c", ""),
        (
            "x2* (impact speed)",
            "mm/s",
            fmt(d.x2_star),
            f"<= x2*_sup = {fmt(d.x2_star_sup)}",
            "",
            pv("x2_star"),
        ),
        ("r_max", "", fmt(d.r_max), "", "", pv("r_max")),
        (
            "gamma1",
            "N",
            fmt(d.gamma1),
            _interval(d.gamma1_min, d.gamma1_max),
            src("gamma1"),
            pv("gamma1"),
        ),
        ("  gamma1_max", "N", fmt(d.gamma1_max), "", "item b)", pv("gamma1_max")),
        ("x1_d", "mm", fmt(d.x1_d), f">= x1_d_min = {fmt(d.x1_d_min)}", src("x1_d"), pv("x1_d")),
        ("  x1_d_min", "mm", fmt(d.x1_d_min), "", "item c)", pv("x1_d_min")),
        (
            "gamma2",
            "N",
            fmt(d.gamma2),
            _interval(d.gamma2_min, d.gamma2_max),
            src("gamma2"),
            pv("gamma2"),
        ),
        ("  gamma2_min", "N", fmt(d.gamma2_min), "", "item d)", pv("gamma2_min")),
        ("  gamma2_max", "N", fmt(d.gamma2_max), "", "item e)", pv("gamma2_max")),
        *_certified_rows(d),
        *_dynamics_rows(d),
    ]
    cols = ["quantity", "unit", "value", "admissible", "source"]
    if worked:
        cols.append("paper (Sec. VII)")
    else:
        rows = [r[:5] for r in rows]
    # a split keeps each value beside its admissible range
    t1 = table(f"hforce design: {d.source}", cols, rows, plain, nowrap=(2,), together=[(2, 3)])
    warned = " (with warnings)" if d.ok and d.warnings else ""
    title = f"checks: {'all pass' + warned if d.ok else 'FAILED'}"
    t2 = checks_table(d.checks, plain, title=title, warnings=d.warnings)
    return [t1, t2, next_step_table(d, plain)]


def _certified_rows(d) -> list[tuple]:
    """d_cert and the peak force of the certified impacts: what an engineer acts on."""
    rows = []
    if d.k_v:
        rows.append(("k_v", "N s/mm", fmt(d.k_v), ">= 0", "given", ""))
    c = d.certified
    if c is not None:
        value = "unbounded" if c.unbounded else fmt(c.distance)
        rows.append(("d_cert (start from rest)", "mm", value, "", "K0 on the x1 axis", ""))
    if d.impacts is not None:
        bound = f"<= f_c_max = {fmt(d.f_c_max)}" if d.f_c_max else ""
        rows.append(
            ("peak f_c, certified impacts", "N", fmt(d.impacts.peak_force), bound, "Remark 5.2", "")
        )
    return rows


def _dynamics_rows(d) -> list[tuple]:
    """omega, zeta and the predicted settling time of kappa_P (free air) and kappa_F (contact)."""
    if d.dynamics is None:
        return []

    def cell(loop) -> str:
        t = "never" if loop.settling_time is None else f"{fmt(loop.settling_time)} s"
        return f"omega {fmt(loop.omega)} rad/s, zeta {fmt(loop.zeta)}, settles {t}"

    return [
        ("kappa_P in free air", "", cell(d.dynamics.position), "", d.gain_rule, ""),
        ("kappa_F in contact", "", cell(d.dynamics.force), "", "k_f, k_v, k_c, b_c, m", ""),
    ]


def next_step_command(d) -> str:
    """The command to run next: simulate from just inside d_cert, or verify a failing design.

    Parameters
    ----------
    d : Design
        The design.

    Returns
    -------
    str
        A command line to copy (the start at 0.9 d_cert, or 10 x1_d where K0 is unbounded).
    """
    src = "" if d.source in ("<defaults>", "<mapping>") else f" {d.source}"
    if not d.ok:
        return f"hforce verify{src}"
    c = d.certified
    if c is None or c.unbounded or not c.distance > 0:
        x0 = -10.0 * d.x1_d
    else:
        x0 = -0.9 * c.distance
    return f"hforce simulate{src} --x0 {x0:.4g},0 --plot run.png"


def next_step_table(d, plain: bool = False) -> FitTable:
    """One line: the command to run next (:func:`next_step_command`).

    Parameters
    ----------
    d : Design
        The design.
    plain : bool
        Plain ASCII (not a terminal).

    Returns
    -------
    FitTable
    """
    return table("next", ["command"], [[next_step_command(d)]], plain, header=False)


def check_value(c) -> Any:
    """A check's value as a table shows it: rounding noise (within 1e-12 of its ``scale``) as 0.

    Parameters
    ----------
    c : Check
        The check; its ``value`` and, when it has one, its ``scale``.

    Returns
    -------
    float or None
        0.0 when |value| < 1e-12 |scale|, else the value as it is (also when
        there is no scale, or the value is None or not finite).
    """
    scale = getattr(c, "scale", None)
    if scale is None or c.value is None or not math.isfinite(c.value):
        return c.value
    return clean_value(c.value, abs(scale))


def checks_table(checks, plain: bool = False, title: str = "checks", warnings=()) -> FitTable:
    """Checks with their verdict, value and bound, then WARN rows; each detail a numbered note.

    Parameters
    ----------
    checks : sequence of Check
        The checks, in the order shown.
    plain : bool
        Plain ASCII (not a terminal): the verdicts as plain PASS/FAIL/WARN.
    title : str
        The table's title.
    warnings : sequence of PracticalWarning
        Shown after the checks as WARN rows, their details as notes.

    Returns
    -------
    FitTable
        Columns check, result, value (:func:`check_value`, 6 digits), bound,
        note (``[k]``, the k-th note below, for a row with a detail).
    """
    notes = [c.detail for c in checks if c.detail] + [w.detail for w in warnings]
    rows, k = [], 0
    for c in checks:
        k += bool(c.detail)
        ref = f"[{k}]" if c.detail else ""
        rows.append((c.name, verdict_cell(c.passed, plain), fmt(check_value(c), 6), c.bound, ref))
    for w in warnings:
        k += 1
        rows.append((w.name, verdict_cell(None, plain), fmt(w.value, 6), w.limit, f"[{k}]"))
    cols = ["check", "result", "value", "bound", "note"]
    return table(title, cols, rows, plain, notes=notes, together=[(2, 3)])  # value beside bound


def matrix_text(M) -> str:
    """A 2x2 matrix on one line: [a c; c b].

    Parameters
    ----------
    M : ndarray, shape (2, 2)
        The matrix (P_f, Q_f).

    Returns
    -------
    str
        ``[M00 M01; M10 M11]``, each entry through :func:`~hybridforce.output.formats.fmt`.
    """
    return f"[{fmt(M[0, 0])} {fmt(M[0, 1])}; {fmt(M[1, 0])} {fmt(M[1, 1])}]"


# ---------------------------------------------------------------------------
# simulate


def clean_value(x: float, scale: float) -> float:
    """Rounding noise (|x| < 1e-12 of the run's scale) as 0, for a table only.

    Parameters
    ----------
    x : float
        The value.
    scale : float
        The run's (or the check's) scale.

    Returns
    -------
    float
    """
    return 0.0 if abs(x) < 1e-12 * scale else x


def surface_words(surface: dict) -> str:
    """The surface a run used, in words: ``k_c = 5 N/mm, b_c = 0.3 N s/mm (the box's worst)``.

    Parameters
    ----------
    surface : dict
        ``{k_c, b_c, which, covered}`` (:class:`hybridforce.studies.run.FileDesign`).

    Returns
    -------
    str
    """
    which = {"nominal": "nominal", "worst": "the box's worst", "given": "--surface"}.get(
        surface["which"], surface["which"]
    )
    cover = "" if surface.get("covered", True) else "; NOT covered by the certificate"
    return f"k_c = {fmt(surface['k_c'])} N/mm, b_c = {fmt(surface['b_c'])} N s/mm ({which}{cover})"


def simulation_tables(
    r, plain: bool = False, x2_star: float | None = None, surface: dict | None = None
) -> list[FitTable]:
    """A run as a summary table and its event list; ``x2_star`` (the design's) beside the impact.

    Parameters
    ----------
    r : SimulationResult
        The run (its metrics, events, params and message).
    plain : bool
        Plain ASCII (not a terminal).
    x2_star : float, optional
        The design's impact-velocity bound (mm/s), shown beside the impact velocity.
    surface : dict, optional
        The surface that ran (:func:`surface_words`): a row of its own unless
        it is the file's nominal one.

    Returns
    -------
    list of FitTable
        The summary (law, start, bounces, jumps, impact, peaks, settling,
        final state and force, termination), then the first 50 events (t, j,
        kind, x1, x2, q after).
    """
    m = r.metrics
    p = r.params
    x1s = [abs(e.x[0]) for e in r.events] + [abs(r.x0[0]), abs(m.final_state[0])]
    x2s = [abs(e.x[1]) for e in r.events] + [abs(r.x0[1]), abs(m.final_state[1])]
    s1 = max([v for v in x1s if math.isfinite(v)] + [1.0])
    s2 = max([v for v in x2s if math.isfinite(v)] + [1.0])
    impact = "no impact from x1 < 0"
    if m.impact_velocity is not None:
        impact = f"{fmt(m.impact_velocity)} mm/s"
        if x2_star is not None:
            impact += f" (x2* = {fmt(x2_star)} mm/s)"
    message = r.message  # the JSON keeps its wording; one jump is "1 jump" here
    if message.endswith(" after 1 jumps"):
        message = message[: -len("jumps")] + "jump"
    rows = [
        ("law / contact / method", f"{r.law} / {r.contact} / {r.method}"),
        ("start x0, q0", f"({fmt(r.x0[0])} mm, {fmt(r.x0[1])} mm/s), q0 = {r.q0}"),
        ("bounced", ("yes, " + str(m.bounces) + " times") if m.bounced else "no"),
        ("jumps", fmt(m.jumps)),
        ("impact velocity", impact),
        ("peak penetration", f"{fmt(m.peak_penetration)} mm"),
        (
            "peak force",
            f"{fmt(m.peak_force)} N"
            + (
                f" (f_c_max {fmt(r.f_c_max)}: {'EXCEEDED' if m.exceeds_f_c_max else 'ok'})"
                if r.f_c_max
                else ""
            ),
        ),
        (
            "force overshoot",
            f"{fmt(100 * m.force_overshoot, 3)} % of f_c^d"
            if m.force_overshoot is not None
            else "-",
        ),
        (
            "settling time (2 %)",
            f"{fmt(m.settling_time)} s"
            if m.settling_time is not None
            else "not settled"
            if m.settled_late is None
            else f"not settled: entered the band at {fmt(m.settled_late)} s, with under 10 % "
            "of the run left (run longer: --t-max)",
        ),
        (
            "final state",
            f"({fmt(clean_value(m.final_state[0], s1), 6)} mm, {fmt(clean_value(m.final_state[1], s2), 3)}"
            f" mm/s), q = {m.final_q}",
        ),
        ("final force", f"{fmt(m.final_force, 6)} N (set-point {fmt(p.f_c_d)} N)"),
        ("termination", f"{m.termination}: {message}"),
    ]
    if surface is not None and surface["which"] != "nominal":
        rows.insert(1, ("surface", surface_words(surface)))
    t1 = table("hforce simulate", ["", ""], rows, plain, header=False)
    ev = [
        (
            fmt(e.t, 6),
            str(e.j),
            e.kind,
            fmt(clean_value(e.x[0], s1), 6),
            fmt(clean_value(e.x[1], s2), 6),
            str(e.q),
        )
        for e in r.events[:50]
    ]
    title = "events" + (f" (first 50 of {len(r.events)})" if len(r.events) > 50 else "")
    t2 = table(title, ["t (s)", "j", "kind", "x1 (mm)", "x2 (mm/s)", "q after"], ev, plain)
    return [t1, t2]


# ---------------------------------------------------------------------------
# sweep (Table I)


def sweep_table(rows, plain: bool = False, title: str = "Table I, regenerated") -> FitTable:
    """The whole of Table I in one table (wide: for files and wide terminals).

    Parameters
    ----------
    rows : sequence of Row
        The rows of :func:`hybridforce.studies.sweep.sweep`.
    plain : bool
        Plain ASCII (not a terminal).
    title : str
        The table's title.

    Returns
    -------
    FitTable
        The columns of :data:`~hybridforce.output.formats.SWEEP_COLUMNS`,
        cells by :func:`~hybridforce.output.formats.sweep_cells`.
    """
    return table(title, SWEEP_COLUMNS, [sweep_cells(r) for r in rows], plain)


def sweep_tables(rows, plain: bool = False) -> list[FitTable]:
    """Table I as two narrower tables: the design columns, then the frontier columns (mm).

    Parameters
    ----------
    rows : sequence of Row
        The rows of :func:`hybridforce.studies.sweep.sweep`.
    plain : bool
        Plain ASCII (not a terminal).

    Returns
    -------
    list of FitTable
        The design columns (k_c to gamma2), then k_c and the frontier columns.
    """
    cells = [sweep_cells(r) for r in rows]
    design_cols = [0, 1, 2, 3, 4, 5, 6, 7]
    frontier_cols = [0, 8, 9, 10, 11, 12, 13, 14]
    pick = lambda idx: ([SWEEP_COLUMNS[i] for i in idx], [[c[i] for i in idx] for c in cells])  # noqa: E731
    h1, r1 = pick(design_cols)
    h2, r2 = pick(frontier_cols)
    note = (
        " (starts x1^0 < 0 in mm; in parentheses the distance against the paper's, * over 5 % off)"
    )
    return [
        table("Table I, regenerated: design", h1, r1, plain),
        table("Table I, regenerated: no-bounce frontiers" + note, h2, r2, plain),
    ]


def sweep_fixed_table(rows, plain: bool = False) -> FitTable:
    """``sweep --design``: where the one fixed controller stops working, row by row (mm).

    Parameters
    ----------
    rows : sequence of Row
        Sweep rows with ``fixed``.
    plain : bool
        Plain ASCII (not a terminal).

    Returns
    -------
    Table
    """
    out = []
    for r in rows:
        f = r.fixed
        cert = "-" if f["hcl_certified"] is None else fmt(f["hcl_certified"])
        out.append([
            fmt(r.k_c), verdict_cell(f["design_ok"], plain), fmt(f["x2_star"]) if f["x2_star"] is not None else "-",
            cert, fmt(f["hcl_simulated"]), fmt(r.hcl_simulated), ", ".join(f["failed_checks"]) or "-",
        ])  # fmt: skip
    cols = [
        "k_c",
        "fixed: checks",
        "fixed: x2*",
        "fixed: certified",
        "fixed: simulated",
        "per-row: simulated",
        "fixed: failing checks",
    ]
    return table(
        "one fixed controller (--design) across the rows, beside the per-row designs",
        cols,
        out,
        plain,
    )


# ---------------------------------------------------------------------------
# noise, verify, robot, robust, basin


def noise_table(res, title: str, plain: bool = False) -> FitTable:
    """The noise study as one table: a row per (law, sigma) cell.

    A false detection is a switch to force control while the true x1 < 0
    (in free air); an impact > x2* is a first contact faster than the design
    certifies (``-`` without x2*).

    Parameters
    ----------
    res : sequence of NoiseCell
        The study's cells.
    title : str
        The table's title.
    plain : bool
        Plain ASCII (not a terminal).

    Returns
    -------
    Table
    """
    cols = [
        "law", "sigma (N)", "runs", "bounce rate", "switches mean", "switches max",
        "f_c error mean (N)", "f_c error sd (N)", "peak f_c max (N)", "share > f_c_max",
        "impact max (mm/s)", "runs with a false detection", "false detections per run",
        "runs with impact > x2*",
    ]  # fmt: skip
    rows = [
        (
            r.law,
            r.sigma,
            r.runs,
            r.bounce_rate,
            r.switches_mean,
            r.switches_max,
            r.force_error_mean,
            r.force_error_sd,
            r.peak_force_max,
            r.exceed_rate,
            r.impact_velocity_max,
            r.false_detection_runs,
            r.false_detections_mean,
            r.impacts_above_x2_star,
        )  # fmt: skip
        for r in res
    ]
    if any(r.diverged_rate > 0 for r in res):  # the loop blew up: say how often
        cols.append("diverged")
        rows = [(*row, r.diverged_rate) for row, r in zip(rows, res)]
    return table(title, cols, rows, plain=plain, keys=2)  # a continuation repeats law and sigma


def verify_tables(rep, plain: bool = False, surface: dict | None = None) -> list[FitTable]:
    """The verification as two tables: the controller with where each key came from, then the checks.

    Parameters
    ----------
    rep : VerifyReport
        The verification.
    plain : bool
        Plain ASCII (not a terminal).
    surface : dict, optional
        The surface verified (:func:`surface_words`): a row of its own unless
        it is the file's nominal one.

    Returns
    -------
    list of Table
    """
    d = rep.design
    values = {**d.controller_dict(), "P_f": d.P_f}

    position = ("k_p", "k_d")

    def source(k: str) -> str:
        if k in d.given:
            return "given"
        return f"default: {d.gain_rule}" if k in position else "synthesised (Sec. V)"

    rows = [(k, matrix_text(v) if k == "P_f" else fmt(v, 6), source(k)) for k, v in values.items()]
    defaults = [k for k in position if k not in d.given]
    rows.append(("given", ", ".join(d.given) or "-", ""))
    rows.append(("defaults", ", ".join(defaults) or "-", ""))
    rows.append(
        ("synthesised", ", ".join(k for k in d.synthesised if k not in position) or "-", "")
    )
    if surface is not None and surface["which"] != "nominal":
        rows.insert(0, ("surface", surface_words(surface), "--surface"))
    title = f"hforce verify: {d.source}" + ("" if rep.law == "hybrid" else f", law {rep.law}")
    out = [table(title, ["key", "value", "source"], rows, plain)]
    if not d.robot.ideal or rep.rate_min is not None:
        out.append(robot_table(d.robot, rep.rate_min, rep.evidence.get("robot"), plain,
                               mass_from=d.mass_from))  # fmt: skip
    warned = " (with warnings)" if rep.ok and d.warnings else ""
    title = f"checks: {'all pass' + warned if rep.ok else 'FAILED'}"
    out.append(checks_table(rep.checks, plain, title=title, warnings=d.warnings))
    return out


def robot_table(
    robot, rate_min=None, evidence=None, plain: bool = False, mass_from=None
) -> FitTable:
    """The robot model, rate_min and the worst robot run, as one key/value table.

    Parameters
    ----------
    robot : Robot
        The robot model.
    rate_min : RateMin, optional
        The lowest working rate.
    evidence : dict, optional
        ``robot_evidence``'s JSON evidence (for the worst case).
    plain : bool
        Plain ASCII (not a terminal).
    mass_from : dict, optional
        The design's ``mass_from`` (``plant.mass_from``: the arm's model, site and pose).

    Returns
    -------
    Table
    """
    r = robot.to_dict()
    rows = [
        ("mass", f"{fmt(robot.mass, 6)} N s^2/mm" + (" (the paper's unit mass)" if robot.mass == 1.0 else f" = {fmt(robot.mass * 1e3, 6)} kg")),
        *(
            []
            if mass_from is None
            else [(
                "mass from",
                f"Lambda_n of {mass_from['model']} at site {mass_from['site']}, pose "
                f"[{', '.join(fmt(a, 6) for a in mass_from['pose'])}] rad (plant.mass_from)",
            )]
        ),  # fmt: skip
        ("rate", "continuous" if robot.rate is None else f"{fmt(robot.rate, 6)} Hz"),
        ("delay", f"{fmt(r['delay'], 6)} s" + ("" if r["delay_samples"] is None else f" ({fmt(r['delay_samples'], 6)} samples)")),
        ("filter", robot.filter.describe(robot.rate)),
        ("bias", f"{fmt(robot.bias, 6)} N"),
        ("u_max", "none" if r["u_max"] is None else f"{fmt(robot.u_max, 6)} N"),
        ("contact", robot.contact + "".join(f", {k} {fmt(v, 6)}" for k, v in robot.contact_params)),
    ]  # fmt: skip
    if rate_min is not None:
        value = (
            f"none up to {fmt(rate_min.high, 6)} Hz"
            if rate_min.rate is None
            else (
                f"<= {fmt(rate_min.rate, 6)} Hz"
                if rate_min.at_bottom
                else f"{fmt(rate_min.rate, 6)} Hz"
            )
        )
        rows.append(
            (
                "rate_min",
                f"{value} (bisection, tol {rate_min.tol:g} relative; {rate_min.runs} certified starts per rate)",
            )
        )
    worst = (evidence or {}).get("worst")
    if worst:
        what = (
            f"{worst['bounces']} bounce(s)"
            if worst["bounced"]
            else ("unsettled" if not worst["settled"] else "no bounce")
        )
        start = f"({fmt(worst['x0'][0], 6)}, {fmt(worst['x0'][1], 6)})"
        rows.append(
            (
                "worst run",
                f"from {start}: {what}, peak {fmt(worst['peak_force'], 6)} N, final {fmt(worst['final_force'], 6)} N",
            )
        )
    return table("robot", ["key", "value"], rows, plain)


def basin_table(
    results, design, grid, q0: int, plain: bool = False, surface: dict | None = None
) -> FitTable:
    """The basin study as one table: a row per law.

    Parameters
    ----------
    results : sequence of BasinResult
        One per law.
    design : Design
        The design (for its source).
    grid : Grid
        The grid of initial states.
    q0 : int
        The initial mode of every run.
    plain : bool
        Plain ASCII (not a terminal).
    surface : dict, optional
        The surface the runs used (:func:`surface_words`), named in the title
        unless it is the file's nominal one.

    Returns
    -------
    Table
    """
    cols = [
        "law", "no bounce", "no bounce & converged", "certified", "certified bounced",
        "certified not converged", "certified set",
    ]  # fmt: skip
    rows = [
        (
            r.law,
            r.no_bounce_fraction,
            r.success_fraction,
            r.certified_fraction,
            r.certified_bounced,
            r.certified_not_converged,
            r.certificate,
        )  # fmt: skip
        for r in results
    ]
    title = (
        f"hforce basin: {design.source}, q0 = {q0}, {grid.describe()}, "
        f"x1 in [{grid.x1[0]:.4g}, {grid.x1[1]:.4g}] mm, x2 in [{grid.x2[0]:.4g}, {grid.x2[1]:.4g}] mm/s"
    )
    if surface is not None and surface["which"] != "nominal":
        title += f"; surface {surface_words(surface)}"
    return table(title, cols, rows, plain=plain)
