"""The design report as one self-contained HTML page (inline CSS, images as data URIs, no fetches).

:func:`html_report` writes what :func:`hybridforce.studies.dossier.build`
computed; it formats, it never computes.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

from hybridforce.output.formats import SWEEP_COLUMNS, fmt, sweep_cells
from hybridforce.output.tables import check_value

__all__ = ["html_report"]


_CSS = """
body{font:15px/1.45 system-ui,-apple-system,'Segoe UI',sans-serif;margin:2em auto;max-width:72em;color:#1d1d1f;padding:0 1em}
h1{font-size:1.6em;margin-bottom:.2em}h2{font-size:1.25em;border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:2em}
.scroll{overflow-x:auto;max-width:100%}table{border-collapse:collapse;margin:.6em 0 1em;font-size:.92em}td,th{border:1px solid #d0d0d0;padding:.25em .55em;vertical-align:top;text-align:left}
th{background:#f3f3f3}td.num{text-align:right;white-space:nowrap;font-variant-numeric:tabular-nums}
.pass{color:#11703a;font-weight:600}.fail{color:#b3261e;font-weight:600}.warn{color:#9a6700;font-weight:600}
.meta{color:#555;font-size:.9em;overflow-wrap:anywhere}.meta code{font-size:.95em}img{max-width:100%;height:auto;border:1px solid #e4e4e4}
.note{background:#fff6dd;border-left:4px solid #e0a800;padding:.4em .8em}
@media print{body{max-width:none}h2{page-break-after:avoid}img{page-break-inside:avoid}
.scroll{overflow:visible}thead{display:table-header-group}tr{page-break-inside:avoid}}
"""

# Marks, for a browser test, how many images decoded (inline: nothing is fetched), and
# whether anything overflows the page's width (tables scroll inside their own box).
_SCRIPT = (
    "window.addEventListener('load',function(){var im=document.images,ok=0;"
    "for(var i=0;i<im.length;i++){if(im[i].complete&&im[i].naturalWidth>0)ok++;}"
    "document.body.setAttribute('data-images',ok+'/'+im.length);"
    "var w=document.documentElement;"
    "document.body.setAttribute('data-overflow',w.scrollWidth>w.clientWidth?'yes':'no');});"
)


def _text(x: Any) -> str:
    """``str(x)`` that can be written as UTF-8: a file name's undecodable bytes become U+FFFD.

    A name that is not UTF-8 (``b'caf\\xe9.yaml'``) reaches Python as lone
    surrogates (PEP 383), which no UTF-8 page may hold.
    """
    text = str(x)
    try:
        return text.encode("utf-8", "surrogateescape").decode("utf-8", "replace")
    except UnicodeEncodeError:  # a surrogate that no byte made
        return text.encode("utf-8", "replace").decode("utf-8")


def _esc(x: Any) -> str:
    import html

    return html.escape(_text(x), quote=True)


def _html_table(headers: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    """An HTML table; numbers right-aligned and never wrapped, verdicts coloured."""
    out = [
        "<div class='scroll'><table><thead><tr>"
        + "".join(f"<th>{_esc(h)}</th>" for h in headers)
        + "</tr></thead><tbody>"
    ]
    for row in rows:
        cells = []
        for v in row:
            if v in ("PASS", "FAIL", "WARN"):
                cells.append(f'<td class="{v.lower()}">{v}</td>')
            elif isinstance(v, (int, float)) and not isinstance(v, bool):
                cells.append(f'<td class="num">{_esc(fmt(v, 6))}</td>')
            else:
                cells.append(f"<td>{_esc(v)}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    return "".join(out) + "</tbody></table></div>"


def _img(png: bytes, alt: str) -> str:
    import base64

    return f'<p><img alt="{_esc(alt)}" src="data:image/png;base64,{base64.b64encode(png).decode()}"></p>'


def _run_words(dossier) -> str:
    """How the Fig. 7 run was made: the same run as ``hforce simulate FILE``."""
    run, rate = dossier.run, dossier.design.robot.rate
    how = (
        f"the robot's sampled loop at {fmt(rate, 6)} Hz"
        if dossier.run_method == "sampled"
        else "the continuous loop, exact on hybrid time"
    )
    return f"As 'hforce simulate' runs it: {how}, from x0 = ({fmt(run.x0[0], 6)}, {fmt(run.x0[1], 6)}), q0 = 0, {fmt(run.t_max, 4)} s."


def _checks_html(checks) -> str:
    return _html_table(
        ["check", "result", "value", "bound", "detail"],
        [(c.name, "PASS" if c.passed else "FAIL", "-" if c.value is None else check_value(c), c.bound, c.detail) for c in checks],
    )  # fmt: skip


def _robot_rows(robot) -> list[tuple]:
    """The robot model with units, as the terminal's robot table gives it (no raw JSON)."""
    r = robot
    filt = r.filter
    if filt.kind == "none":
        f = "none"
    elif filt.kind == "lowpass":
        f = (
            f"low-pass, cutoff {fmt(filt.cutoff, 4)} Hz"
            if filt.cutoff
            else f"low-pass, a = {fmt(filt.coefficient, 4)}"
        )
    else:
        f = f"moving average of {filt.samples} samples"
    return [
        ("mass", f"{fmt(r.mass, 6)} N s²/mm" + (" (the paper's unit mass)" if r.mass == 1.0 else f" = {fmt(r.mass * 1000, 6)} kg")),
        ("controller rate", "continuous (not sampled)" if r.rate is None else f"{fmt(r.rate, 6)} Hz"),
        ("delay", f"{fmt(r.delay_at(r.rate) if r.rate else r.delay, 6)} s"),
        ("force filter", f),
        ("sensor bias", f"{fmt(r.bias, 6)} N"),
        ("actuator limit u_max", "none" if r.u_max == float("inf") else f"{fmt(r.u_max, 6)} N"),
        ("contact model", r.contact),
    ]  # fmt: skip


def _surface_rows(dossier) -> list[tuple]:
    """Which surface the report's runs used, when it is not a one-surface file's own."""
    where = dossier.surface
    rows = []
    if dossier.box is not None:
        (k_lo, k_hi), (b_lo, b_hi) = dossier.box.box
        rows.append(
            (
                "box",
                f"k_c in [{fmt(k_lo, 6)}, {fmt(k_hi, 6)}] N/mm, b_c in [{fmt(b_lo, 6)}, {fmt(b_hi, 6)}] N s/mm",
            )
        )
    if where is not None and (dossier.box is not None or where["which"] != "nominal"):
        words = {"nominal": "the nominal surface", "worst": "the box's worst surface",
                 "given": "the surface given by --surface"}[where["which"]]  # fmt: skip
        if not where.get("covered", True):
            words += " (NOT covered by the certificate)"
        rows.append(("surface run", words))
    return rows


def _design_rows(d) -> list[tuple]:
    """The controller with units and where each number came from."""
    units = {
        "k_p": "N/mm",
        "k_d": "N s/mm",
        "k_f": "",
        "k_v": "N s/mm",
        "x1_d": "mm",
        "gamma1": "N",
        "gamma2": "N",
    }

    def source(k):
        if k in d.given:
            return "given"
        return f"default: {d.gain_rule}" if k in ("k_p", "k_d") else "synthesised (Section V)"

    rows = [
        (f"{k} ({units[k]})" if units.get(k) else k, v, source(k))
        for k, v in d.controller_dict().items()
    ]
    rows += [
        ("x2* (mm/s)", d.x2_star, "item d)"),
        ("r_max", d.r_max, "Lemma 5.1"),
        ("rho", d.rho, d.rho_rule),
    ]
    if d.certified is not None:
        rows.append(
            (
                "d_cert (mm)",
                "unbounded" if d.certified.unbounded else d.certified.distance,
                "K0 on the x1 axis",
            )
        )
    if d.dynamics is not None:
        for name, loop in (
            ("kappa_P, free air", d.dynamics.position),
            ("kappa_F, contact", d.dynamics.force),
        ):
            t = "never" if loop.settling_time is None else f"{fmt(loop.settling_time, 4)} s"
            rows.append(
                (
                    name,
                    f"omega {fmt(loop.omega, 4)} rad/s, zeta {fmt(loop.zeta, 4)}, settles {t}",
                    "linear loop",
                )
            )
    return rows  # fmt: skip


def _box_html(dossier) -> list[str]:
    """A box's section: what was checked, the coverage map, every check's coverage over the box."""
    rb = dossier.box
    (k_lo, k_hi), (b_lo, b_hi) = rb.box
    ok = rb.ok
    parts = [
        "<h2>The box of surfaces</h2>",
        f"<p>One controller for every surface of the box k_c in [{fmt(k_lo, 6)}, {fmt(k_hi, 6)}] N/mm, "
        f"b_c in [{fmt(b_lo, 6)}, {fmt(b_hi, 6)}] N s/mm, each surface with a P_f of its own; "
        f"verified on {len(dossier.box_map)} surfaces ({_esc(rb.checks[0].coverage if rb.checks else '-')}): "
        f"<span class='{'pass' if ok else 'fail'}'>{'PASS' if ok else 'FAIL'}</span>.</p>",
    ]
    if rb.x2_star_worst is not None:
        parts.append(f"<p class='meta'>The certified impact velocity common to the box: x2* = "
                     f"{fmt(rb.x2_star_worst, 6)} mm/s.</p>")  # fmt: skip
    if rb.conflict:
        parts.append(f"<p class='note'>{_esc(rb.conflict)}</p>")
    if dossier.box_worst is not None:
        k, b, m = dossier.box_worst
        parts.append(
            f"<p class='meta'>Worst surface (the smallest margin of any check): k_c = {fmt(k, 6)} N/mm, "
            f"b_c = {fmt(b, 6)} N s/mm, margin {fmt(m, 4)}. A margin is a check's relative slack, "
            "dimensionless: above 0 it passes with room, below 0 it fails.</p>"
        )
    if "box" in dossier.figures:
        parts.append(
            _img(dossier.figures["box"], "coverage map of the box: worst margin per surface")
        )
    rows = []
    for c in dossier.box_coverage:
        where = (
            "-" if c.margin is None and c.passing == c.checked
            else f"k_c = {fmt(c.k_c, 6)}, b_c = {fmt(c.b_c, 6)}"
        )  # fmt: skip
        rows.append((
            c.name, "PASS" if c.passing == c.checked else "FAIL", f"{c.passing} / {c.checked}",
            "-" if c.margin is None else c.margin, where,
        ))  # fmt: skip
    parts.append(_html_table(
        ["check", "result", "surfaces passing / checked", "worst margin", "where it is worst"], rows
    ))  # fmt: skip
    return parts


def html_report(dossier, command: str, version: str) -> str:
    """The design report as one self-contained HTML page.

    Parameters
    ----------
    dossier : Dossier
        What :func:`hybridforce.studies.dossier.build` computed.
    command : str
        The exact command that made it (for the header).
    version : str
        The tool's version.

    Returns
    -------
    str
        The page: inline CSS, images as data URIs, no external reference.
    """

    d, run, rep = dossier.design, dossier.run, dossier.verify
    parts = [
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
        "<meta name='viewport' content='width=device-width, initial-scale=1'>",
        f"<title>hforce design report: {_esc(dossier.source)}</title><style>{_CSS}</style></head><body>",
        f"<h1>Hybrid force control: design report</h1><p class='meta'>hybridforce {_esc(version)} · input "
        f"<code>{_esc(dossier.source)}</code> ({_esc(dossier.digest)}) · made by <code>{_esc(command)}</code></p>",
        f"<p><b>Verdict:</b> the design {'passes' if d.ok else 'fails'} its checks "
        f"(<span class='{'pass' if d.ok else 'fail'}'>{'PASS' if d.ok else 'FAIL'}</span>); verification "
        f"<span class='{'pass' if rep.ok else 'fail'}'>{'PASS' if rep.ok else 'FAIL'}</span>.</p>",
        "<h2>Environment and robot</h2>",
        _html_table(["key", "value"], _surface_rows(dossier) + [("k_c", f"{fmt(d.k_c, 6)} N/mm"), ("b_c", f"{fmt(d.b_c, 6)} N s/mm"),
                                       ("f_c^d", f"{fmt(d.f_c_d, 6)} N"), ("f_c_max", "none" if d.f_c_max is None else f"{fmt(d.f_c_max, 6)} N")]
                    + _robot_rows(d.robot)),
        "<h2>Design (Section V)</h2>",
        _html_table(["key", "value", "source"], _design_rows(d)),
        *([f"<p class='note'><b>Warnings</b> ({'the design passes, but' if d.ok else 'besides its failing checks'}):</p>",
           _html_table(["warning", "value", "limit", "detail"], [(w.name, w.value, w.limit, w.detail) for w in d.warnings])]
          if d.warnings else []),
        "<h2>The Fig. 7 run</h2>",
        f"<p class='meta'>{_esc(_run_words(dossier))}</p>",
        *[f"<p class='note'>{_esc(n)}</p>" for n in dossier.run_notes],
        _html_table(["quantity", "value"], [
            ("start (mm, mm/s)", f"({fmt(run.x0[0], 6)}, {fmt(run.x0[1], 6)})"), ("bounced", "yes" if run.metrics.bounced else "no"),
            ("jumps", run.metrics.jumps), ("impact velocity (mm/s)", run.metrics.impact_velocity if run.metrics.impact_velocity is not None else "-"),
            ("peak force (N)", run.metrics.peak_force), ("settling time (s)", run.metrics.settling_time if run.metrics.settling_time is not None else "-"),
        ]),
        _img(dossier.figures["run"], "Fig. 7: phase plane and time plots"),
    ]  # fmt: skip
    if dossier.box is not None:
        parts += _box_html(dossier)
    if dossier.basin:
        parts.append("<h2>Basin of the set-point, with the certified sets</h2>")
        parts.append(_html_table(
            ["law", "no bounce", "no bounce & converged", "certified", "certified bounced", "certified set"],
            [(r.law, r.no_bounce_fraction, r.success_fraction, r.certified_fraction, r.certified_bounced, r.certificate) for r in dossier.basin],
        ))  # fmt: skip
        parts.append(_img(dossier.figures["basin"], "basin map"))
    if dossier.noise:
        parts.append("<h2>Measurement noise (sampled at 1 kHz)</h2>")
        parts.append(_html_table(
            ["law", "sigma (N)", "runs", "bounce rate", "switches (mean)", "force error sd (N)", "peak force (N)", "impact velocity max (mm/s)",
             "runs with a false detection (q = 1 at x1 < 0)", "runs with impact > x2*"],
            [(r.law, r.sigma, r.runs, r.bounce_rate, r.switches_mean, r.force_error_sd, r.peak_force_max,
              "-" if r.impact_velocity_max is None else r.impact_velocity_max, r.false_detection_runs,
              "-" if r.impacts_above_x2_star is None else r.impacts_above_x2_star) for r in dossier.noise],
        ))  # fmt: skip
        parts.append(_img(dossier.figures["noise"], "noise study"))
    parts.append("<h2>Checks and verification</h2>")
    parts.append(
        "<p class='meta'>Every check of Section V, then the simulation evidence (verify).</p>"
    )
    parts.append(_checks_html(rep.checks))
    if rep.rate_min is not None:
        rm = rep.rate_min
        parts.append(f"<p>rate_min: {'none up to ' + fmt(rm.high, 6) if rm.rate is None else fmt(rm.rate, 6)} Hz "
                     f"(bisection, tolerance {rm.tol:g} relative).</p>")  # fmt: skip
    if dossier.sweep:
        parts.append("<h2>Table I, regenerated beside the printed numbers</h2>")
        parts.append(_html_table(SWEEP_COLUMNS, [sweep_cells(r) for r in dossier.sweep]))
    parts.append(f"<script>{_SCRIPT}</script></body></html>")
    return _text("\n".join(parts))  # whatever was missed, the page stays UTF-8
