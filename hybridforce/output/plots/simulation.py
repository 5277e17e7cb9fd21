"""The run figures: one run as in Fig. 7 (:func:`plot_simulation`), several as in Fig. 8.

Also the checks of a result's dense samples and the title lines (what the run
was, what it did) that the study figures share.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from hybridforce.output.plots.layout import (
    ENV_COLOUR,
    GAMMA_STYLE,
    LAW_NAMES,
    Box,
    Legend,
    fill_phase,
    num,
    phase_axes,
    phase_legend,
    plan_views,
    plural,
    save_figure,
)
from hybridforce.output.plots.phase import (
    design_geometry,
    draw_design,
    draw_environment,
    draw_equilibria,
    draw_events,
    draw_gammas,
    draw_trajectory,
    events_of,
    fig7_phase,
)
from hybridforce.output.plots.time import draw_time, switch_burst, time_panels, time_window

__all__ = ["check_dense", "plot_phase_portraits", "plot_simulation", "run_header", "run_verdict"]

_CONTACT_NAMES = {
    "kelvin-voigt": "Kelvin-Voigt contact, eq. (5)",
    "unilateral": "unilateral contact",
    "hunt-crossley": "Hunt-Crossley contact",
}


# ---------------------------------------------------------------------------
# Input checks


def _as_runs(result) -> list:
    """A result or a sequence of results -> a non-empty list."""
    if isinstance(result, Sequence) and not isinstance(result, (str, bytes)):
        runs = list(result)
        if not runs:
            raise ValueError(
                "plot_simulation: got an empty list of results; expected at least one SimulationResult"
            )
        return runs
    return [result]


def check_dense(r, what: str) -> None:
    """Raise a clear ValueError when a result has no dense samples to draw.

    Parameters
    ----------
    r : SimulationResult
        The result (anything without an ``arc`` is refused too).
    what : str
        How the messages name it (e.g. ``"result[2]"``).

    Raises
    ------
    ValueError
        When ``r`` has no arc, no dense samples, or dense arrays (t, x, q,
        f_c) of different lengths.
    """
    arc = getattr(r, "arc", None)
    if arc is None:
        raise ValueError(f"{what}: expected a SimulationResult, got {type(r).__name__}")
    n = len(arc.dense_t)
    if n == 0 or len(arc.dense_x) == 0:
        raise ValueError(
            f"{what} has no dense samples (arc.dense_t is empty): simulate it with dense=True to plot it"
        )
    if not (len(arc.dense_x) == n == len(arc.dense_q) == len(arc.dense_f_c)):
        raise ValueError(
            f"{what}: dense arrays disagree in length: dense_t {n}, dense_x {len(arc.dense_x)}, "
            f"dense_q {len(arc.dense_q)}, dense_f_c {len(arc.dense_f_c)}"
        )


def _check_runs(runs, noise_free) -> None:
    for i, r in enumerate(runs):
        check_dense(r, "result" if len(runs) == 1 else f"result[{i}]")
    if noise_free is not None:
        check_dense(noise_free, "noise_free")


# ---------------------------------------------------------------------------
# Titles


def run_header(r) -> str:
    """The first title line of a run: its law, contact model and parameters.

    Parameters
    ----------
    r : SimulationResult
        The run (its law, contact, method, message and params).

    Returns
    -------
    str
        The line (matplotlib mathtext): the law's name, the contact model (with
        the sampled loop's rate, and the mass in kg unless m = 1), then k_c,
        b_c, f_c^d, k_f, gamma1, gamma2 and x1_d with units.
    """
    p = r.params
    law = LAW_NAMES.get(r.law, r.law)
    contact = _CONTACT_NAMES.get(r.contact, r.contact)
    if r.method in (
        "sampled",
        "mujoco",
    ):  # the robot's loop: its rate (and mass) belong in the title
        contact += ", " + r.message.split(";")[0]
        if p.mass != 1.0:
            contact += f", m = {num(p.mass * 1e3, 4)} kg"
    elif p.mass != 1.0:
        contact += f", m = {num(p.mass * 1e3, 4)} kg"
    return (
        f"{law}, {contact}:  $k_c$ = {num(p.k_c, 4)} N/mm, $b_c$ = {num(p.b_c, 4)} N s/mm, $f_c^d$ = {num(p.f_c_d, 4)} N,  "
        f"$k_f$ = {num(p.k_f, 4)}"
        + (f", $k_v$ = {num(p.k_v, 4)} N s/mm" if getattr(p, "k_v", 0.0) else "")
        + f", $\\gamma_1$ = {num(p.gamma1)} N, $\\gamma_2$ = {num(p.gamma2)} N, $x_1^d$ = {num(p.x1_d)} mm"
    )


def run_verdict(r, d=None, short: bool = False) -> str:
    """What happened, in words: bounces, jumps, impact velocity, settling.

    Parameters
    ----------
    r : SimulationResult
        The run (its metrics, and its message when it did not end at t_max or settled).
    d : Design, optional
        Compares the impact velocity with its x2*.
    short : bool
        Bounces, jumps and impact only (no settling, peak force or termination).

    Returns
    -------
    str
        The comma-separated verdict (matplotlib mathtext).
    """
    m = r.metrics
    parts = [
        "no bounce" if not m.bounced else f"bounced {plural(m.bounces, 'time')}",
        plural(m.jumps, "jump"),
    ]
    if m.impact_velocity is None:
        parts.append("no impact")
    else:
        s = f"impact {num(m.impact_velocity)} mm/s"
        if d is not None and d.x2_star is not None and math.isfinite(d.x2_star):
            s += (
                r" $\leq$ " if m.impact_velocity <= d.x2_star else " > "
            ) + rf"$x_2^*$ = {num(d.x2_star)}"
        parts.append(s)
    if not short:
        parts.append(
            f"settled (2 %) at {num(m.settling_time)} s"
            if m.settling_time is not None
            else "force not settled"
        )
        if m.exceeds_f_c_max:
            parts.append(rf"peak $f_c$ {num(m.peak_force)} N > $\hat f_c$")
        if m.termination not in ("t_max", "settled"):
            parts.append(r.message)
    return ", ".join(parts)


def _many_verdict(runs) -> str:
    """The outcome of several runs in a line."""
    n = len(runs)
    nb = sum(1 for r in runs if r.metrics.bounced)
    js = [r.metrics.jumps for r in runs]
    jr = f"{min(js)}" if min(js) == max(js) else f"{min(js)}-{max(js)}"
    what = plural(n, "run")
    if n == 1:
        return f"{what}: {run_verdict(runs[0], short=True)}"
    return f"{what}: {nb} bounced, jumps {jr}"


# ---------------------------------------------------------------------------
# Figures


def plot_simulation(
    result, path=None, design=None, title: str | None = None, noise_free=None
) -> Figure:
    """Draw one run as in Fig. 7: the phase plane and x1, x2, f_c, u, V_F / r_max, q against t.

    The phase plane (x1 in mm, x2 in mm/s) shows the trajectory coloured by q,
    the switching lines ell_gamma1 and ell_gamma2 (Section III, drawn for
    x1 >= 0 where f_c = k_c x1 + b_c x2), the surface x1 = 0 with the work
    environment shaded, the equilibria (x1_P, 0) and (x1_F, 0), the jump,
    contact and release points and the start x0. With a design it adds the
    level set L_VF(r_max) = {x : (x - (x1_F, 0))^T P_f (x - (x1_F, 0)) = r_max}
    and the admissible impact velocities 0 <= x2 <= x2* on x1 = 0 (Fig. 6),
    and the position controller's certified level set {V_P <= c_P} in x1 < 0
    (:func:`~hybridforce.output.plots.phase.position_level_arc`; none with an
    actuator limit, and the legend says so). When the region near the surface
    would be too small to read, a zoom shows it: an inset where it hides no
    data, else a panel beside.

    The time plots share one window: the whole run, or, when everything
    happens early, a window holding every jump, contact and release of every
    run and the settling of the force (of the noise-free run when given); the
    x axis label says so. The input u is what a sampled run applied
    (``arc.dense_u``), else kappa_q(x, f_c) through the actuator limit.
    V_F / r_max (with a design) is on a log axis with the line 1, the edge of
    L_VF(r_max). A run that records its measured force (the sampled loop)
    gets it drawn thin and grey behind the true f_c. When three or more
    switches fall within 8 % of the window, a panel below zooms on them.
    A noise-free run is drawn behind the others, thinner and lighter.

    Parameters
    ----------
    result : SimulationResult or sequence of SimulationResult
        The run, with dense samples. A sequence (e.g. noisy runs, Fig. 9)
        is drawn solid with transparency; geometry comes from the first.
    path : str or os.PathLike, optional
        Where to write the figure (PNG unless the extension says otherwise),
        atomically.
    design : Design, optional
        Adds L_VF(r_max) and x2*.
    title : str, optional
        Replaces the first title line (law, contact model, parameters); the
        verdict line is always shown.
    noise_free : SimulationResult, optional
        A noise-free run drawn dashed behind the others (Fig. 9); ignored when
        it is one of ``result`` itself.

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    ValueError
        If a result has no dense samples (simulate with ``dense=True``).
    """
    runs = _as_runs(result)
    if noise_free is not None and any(noise_free is r for r in runs):
        noise_free = None  # the run itself: there is no noisy run to compare it with
    _check_runs(runs, noise_free)
    r0 = noise_free if noise_free is not None else runs[0]
    p = r0.params
    geom = design_geometry(design, p, position_level=True)
    every = runs + ([noise_free] if noise_free is not None else [])
    plan = plan_views(every, [p], [geom])
    names = time_panels(design, geom)
    t_start, t_show, _ = time_window(runs, noise_free)
    burst = switch_burst(every, t_start, t_show if t_show > t_start else t_start + 1.0)

    height = 11.6 + (1.25 if burst else 0.0)
    width = 20.5 if plan.panel else 15.5
    fig = Figure(figsize=(width, height))
    sampled_noisy = noise_free is not None and any(r.method in ("sampled", "mujoco") for r in runs)
    top = 1.0 - (1.17 if sampled_noisy else 0.95) / height
    bottom = (0.8 if burst else 0.62) / height
    outer = fig.add_gridspec(
        1,
        2,
        width_ratios=[2.05 if plan.panel else 1.2, 1.0],
        left=0.05 if plan.panel else 0.055,
        right=1.0 - 1.1 / width,  # room for the labels of the reference lines
        top=top,
        bottom=bottom,
        wspace=0.12 if plan.panel else 0.15,
    )
    left = outer[0].subgridspec(2, 1, height_ratios=[4.4, 1.25], hspace=0.13)
    right_spec = outer[1]
    zoom_ax = None
    if burst:
        split = right_spec.subgridspec(2, 1, height_ratios=[len(names) - 0.4, 0.8], hspace=0.11)
        right_spec = split[0]
        zoom_ax = fig.add_subplot(split[1], label="time:q zoom")
    ratios = [1.0] * (len(names) - 1) + [0.6]
    right = right_spec.subgridspec(len(names), 1, height_ratios=ratios, hspace=0.1)
    fig7_phase(fig, left[0], left[1], plan, runs, noise_free, p, design, geom)
    taxes = {names[0]: fig.add_subplot(right[0], label=f"time:{names[0]}")}
    for i, n in enumerate(names[1:], start=1):
        taxes[n] = fig.add_subplot(right[i], sharex=taxes[names[0]], label=f"time:{n}")
    draw_time(taxes, runs, noise_free, p, design, r0.f_c_max, zoom_ax=zoom_ax, burst=burst)
    taxes[names[0]].set_title(r"time plots (colour: $q$)", fontsize=11)

    head = title if title is not None else run_header(r0)
    if noise_free is not None:
        # a sampled run says how it was sampled and its noise (its message, before the "; ")
        notes = {r.message.split(";")[0] for r in runs if r.method in ("sampled", "mujoco")}
        note = (
            notes.pop()
            if len(notes) == 1 and all(r.method in ("sampled", "mujoco") for r in runs)
            else None
        )
        verdict = f"noise-free: {run_verdict(noise_free, design)}  |  {_many_verdict(runs)}"
        if note:
            verdict += f"\n{'the noisy run' if len(runs) == 1 else 'the noisy runs'}: {note}"
    elif len(runs) > 1:
        verdict = _many_verdict(runs)
    else:
        verdict = run_verdict(runs[0], design)
        if runs[0].method in (
            "sampled",
            "mujoco",
        ):  # say how it was sampled (the message before the "; ")
            verdict += f"; {runs[0].message.split(';')[0]}"
    fig.suptitle(f"{head}\n{verdict}", fontsize=11.5, y=1.0 - 0.12 / height)
    if path is not None:
        save_figure(fig, path)
    return fig


def plot_phase_portraits(
    results_by_label: Mapping[str, object],
    designs: Mapping[str, object] | None = None,
    path=None,
    title: str | None = None,
) -> Figure:
    """Several trajectories in one phase plane, as in Fig. 8 (e.g. one per stiffness).

    Each run gets its own colour, with its switching line ell_gamma2 (dash-dot,
    x1 >= 0), its force set-point (x1_F, 0) (star) and its jumps (diamonds);
    with a design for its label, also its level set L_VF(r_max) (dotted).

    Parameters
    ----------
    results_by_label : mapping of str to SimulationResult
        Runs with dense samples, keyed by their legend label.
    designs : mapping of str to Design, optional
        Designs keyed by the same labels (any subset).
    path : str or os.PathLike, optional
        Where to write the figure, atomically.
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    ValueError
        If there are no results, or a result has no dense samples.
    """
    if not results_by_label:
        raise ValueError(
            "plot_phase_portraits: got no results; expected a mapping label -> SimulationResult"
        )
    for k, r in results_by_label.items():
        check_dense(r, f"result {k!r}")
    designs = dict(designs or {})
    labels = list(results_by_label)
    runs = [results_by_label[k] for k in labels]
    geoms = [design_geometry(designs.get(k), r.params) for k, r in zip(labels, runs)]
    geoms = [{k: v for k, v in g.items() if k == "ellipse"} for g in geoms]
    plan = plan_views(runs, [r.params for r in runs], geoms, per_run=True)
    from matplotlib import colormaps

    cmap = colormaps["tab10"]
    colours = [cmap(i % 10) for i in range(len(runs))]

    fig = Figure(figsize=(17.0 if plan.panel else 11.0, 9.6))
    gs = fig.add_gridspec(
        2, 1, height_ratios=[4.4, 1.0], left=0.07, right=0.98, top=0.93, bottom=0.045, hspace=0.14
    )
    ax, axz = phase_axes(fig, gs[0], plan)
    leg = Legend()

    def draw(a, view: Box, main: bool):
        draw_environment(a, view, None)
        for lab, r, g, c in zip(labels, runs, geoms, colours):
            draw_gammas(a, r.params, view, None, label_lines=False, which=(2,), colour=c, lw=1.1)
            draw_design(a, g, designs.get(lab), None, colour=c, lw=1.3)
            h = draw_trajectory(a, r, colour=c, lw=1.8)
            draw_events(a, r, None, small=True, colour=c)
            draw_equilibria(a, r.params, None, colour=c, only_F=True)
            if main:
                leg.add(f"{lab}: {run_verdict(r, designs.get(lab), short=True)}", h, rank=0)
        a.set_xlim(view.x0, view.x1)
        a.set_ylim(view.y0, view.y1)

    fill_phase(ax, axz, plan, draw)
    leg.add(
        r"work environment $x_1 \geq 0$, surface $x_1 = 0$",
        Patch(facecolor=ENV_COLOUR, edgecolor="black", lw=1.0),
        rank=60,
    )
    leg.add(
        r"$\ell_{\gamma_2}$ of each run ($x_1 \geq 0$), dash-dot",
        Line2D([], [], color="0.3", ls=GAMMA_STYLE[2]["ls"], lw=1.1),
    )
    if any("ellipse" in g for g in geoms):
        leg.add(
            r"$L_{V_F}(r_{\max})$ of each run, dotted", Line2D([], [], color="0.3", ls=":", lw=1.3)
        )
    leg.add(
        r"force set-point $(x_1^F, 0)$",
        Line2D([], [], marker="*", ls="", ms=12, mfc="0.5", mec="black"),
    )
    leg.add("jump ($q$ switches)", Line2D([], [], marker="D", ls="", ms=6, mfc="0.5", mec="black"))
    leg.add(r"start $x^0$", Line2D([], [], marker="o", ls="", ms=6, mfc="0.5", mec="black"))
    if any(len(events_of(r, "contact")) for r in runs):
        leg.add(
            "contact ($x_1$ reaches 0)",
            Line2D([], [], marker="^", ls="", ms=8, mfc="white", mec="black"),
        )
    phase_legend(fig.add_subplot(gs[1]), leg, 2, fontsize=9.5)
    fig.suptitle(
        title if title is not None else "phase portraits (Fig. 8): one trajectory per run",
        fontsize=12,
    )
    if path is not None:
        save_figure(fig, path)
    return fig
