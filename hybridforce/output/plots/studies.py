"""The study figures: Table I's sweep (Fig. 8 and the frontiers), the noise study (Fig. 9), the basin map.

They draw what :mod:`hybridforce.studies` computed; the only geometry here is
the exact boundary of K0 (:func:`hybridforce.synthesis.certify.k0_boundary`)
and the ellipse L_VF(r_max), drawn over the basin map.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from hybridforce.core.laws import LAWS
from hybridforce.output.plots.layout import (
    ELLIPSE_COLOUR,
    GAMMA_STYLE,
    LAW_NAMES,
    num,
    plan_views,
    plural,
    save_figure,
    unused_gammas,
)
from hybridforce.output.plots.phase import design_geometry, fig7_phase, level_set_ellipse
from hybridforce.output.plots.simulation import (
    check_dense,
    plot_phase_portraits,
    run_header,
    run_verdict,
)
from hybridforce.synthesis.certify import k0_boundary

__all__ = ["plot_basin", "plot_frontiers", "plot_noise", "plot_sweep"]


# ---------------------------------------------------------------------------
# Table I (hforce sweep)


def plot_sweep(
    rows, trajectories: Mapping[str, tuple], path=None, title: str | None = None
) -> Figure:
    """Fig. 8 for a stiffness sweep: :func:`plot_phase_portraits` of ``{label: (result, design)}``.

    Parameters
    ----------
    rows : sequence of sweep rows
        The regenerated Table I rows (used for the title only).
    trajectories : mapping of str to (SimulationResult, Design)
        One run per row, as returned by ``sweep.run_sweep_trajectories``.
    path : str or os.PathLike, optional
        Where to write the figure, atomically.
    title : str, optional
        Figure title.

    Returns
    -------
    Figure
    """
    rows = list(rows)
    results = {k: v[0] for k, v in trajectories.items()}
    designs = {k: v[1] for k, v in trajectories.items() if v[1] is not None}
    if title is None:
        n = len(results)
        ks = sorted(r.k_c for r in rows)
        span = f"k_c {num(ks[0])} to {num(ks[-1])} N/mm" if ks else "k_c"
        if rows and all(getattr(r, "fixed", None) for r in rows):
            what = "one fixed controller (sweep --design)"
        else:
            what = "each stiffness's own design"
        title = (
            rf"sweep of {span} ({len(rows)} rows): $\mathcal{{H}}_{{cl}}$ at {n} "
            f"{'stiffness' if n == 1 else 'stiffnesses'} with {what}, from a start it certifies "
            "(-0.9 mm where it certifies none)"
        )
    top = plot_phase_portraits(results, designs, title=title)
    bottom = plot_frontiers(rows)
    if path is not None:
        _save_stacked([top, bottom], path)
    return top


def plot_frontiers(rows) -> Figure:
    """Table I's last columns against k_c (log axes): distance |x1^0| of each frontier (mm).

    H_cl certified and simulated, disc. simulated, with the paper's printed
    (H_cl) and (disc.) columns as open markers where the row has them.

    Parameters
    ----------
    rows : sequence of Row
        The rows of :func:`hybridforce.studies.sweep.sweep`; a row with no
        bounce in the search range is marked as a lower bound.

    Returns
    -------
    Figure
        The figure (not saved).
    """
    fig = Figure(figsize=(17.0, 5.2))
    ax = fig.add_subplot(1, 1, 1)
    kc = np.array([r.k_c for r in rows])
    series = [
        (
            "H_cl certified (free flight hits the surface at x2*)",
            [r.hcl_certified for r in rows],
            "C0",
            "-",
            "o",
        ),
        (
            "H_cl simulated (largest no-bounce interval)",
            [r.hcl_simulated for r in rows],
            "C3",
            "-",
            "s",
        ),
        ("disc. simulated", [r.disc_simulated for r in rows], "C2", "--", "^"),
    ]
    for label, vals, c, ls, m in series:
        v = np.abs(np.array(vals, dtype=float))
        ax.plot(kc, v, color=c, ls=ls, marker=m, label=label)
    fixed = [r for r in rows if getattr(r, "fixed", None)]
    if fixed:  # sweep --design: the one fixed controller on every surface
        fk = np.array([r.k_c for r in fixed])
        cert = [
            np.nan if r.fixed["hcl_certified"] is None else abs(r.fixed["hcl_certified"])
            for r in fixed
        ]
        ax.plot(fk, cert, color="C1", ls="-", marker="D", lw=2.2,
                label="fixed controller (--design): certified")  # fmt: skip
        ax.plot(fk, [abs(r.fixed["hcl_simulated"]) for r in fixed], color="C1", ls=":",
                marker="d", lw=2.2, label="fixed controller (--design): simulated")  # fmt: skip
    none = [r.k_c for r in rows if r.hcl_first_bounce is None]
    if none:
        ax.plot(
            none,
            [abs(r.hcl_simulated) for r in rows if r.hcl_first_bounce is None],
            ls="",
            marker="$\\uparrow$",
            ms=14,
            color="C3",
            label="no bounce within the search range (a lower bound)",
        )
    pk = [(r.k_c, r.paper) for r in rows if r.paper]
    if pk:
        ax.plot(
            [k for k, _ in pk],
            [abs(p["hcl"]) for _, p in pk],
            ls="",
            marker="o",
            mfc="none",
            mec="C0",
            ms=11,
            mew=1.6,
            label="paper, (H_cl) column",
        )
        ax.plot(
            [k for k, _ in pk],
            [abs(p["disc"]) for _, p in pk],
            ls="",
            marker="^",
            mfc="none",
            mec="C2",
            ms=11,
            mew=1.6,
            label="paper, (disc.) column",
        )
    same = all(
        math.isclose(r.hcl_simulated, r.disc_simulated, rel_tol=1e-3, abs_tol=1e-9) for r in rows
    )
    if same and rows:
        ax.text(
            0.99, 0.97, "H_cl and disc. simulated coincide on every row", transform=ax.transAxes,
            ha="right", va="top", fontsize=9.5, bbox=dict(boxstyle="round", fc="white", ec="0.7"),
        )  # fmt: skip
    ax.set_xscale("log")
    ax.set_yscale("log")
    if 0 < len(kc) <= 12:  # the rows' own stiffnesses, in plain numbers, instead of 2 x 10^1
        from matplotlib.ticker import NullFormatter

        ax.set_xticks(kc, [num(float(k)) for k in kc])
        ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel(r"contact stiffness $k_c$ (N/mm)")
    ax.set_ylabel(r"farthest no-bounce start $|x_1^0|$ (mm)")
    ax.set_title(
        "no-bounce frontiers against stiffness (Table I's last columns; starts from rest, q0 = 0)"
    )
    ax.grid(True, which="both", alpha=0.3)
    # beside the axes: inside, it would hide the markers of the paper's columns
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=9.5, borderaxespad=0.0)
    fig.subplots_adjust(left=0.07, right=0.75, top=0.9, bottom=0.13)
    return fig


def _save_stacked(figs, path, dpi: int = 110) -> None:
    """Render figures and stack them vertically into one PNG, atomically."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    imgs = []
    for f in figs:
        canvas = FigureCanvasAgg(f)
        f.set_dpi(dpi)
        canvas.draw()
        imgs.append(np.asarray(canvas.buffer_rgba()))
    w = max(i.shape[1] for i in imgs)
    padded = [np.pad(i, ((0, 0), (0, w - i.shape[1]), (0, 0)), constant_values=255) for i in imgs]
    stacked = np.vstack(padded)
    out = Figure(figsize=(w / dpi, stacked.shape[0] / dpi), dpi=dpi)
    out.figimage(stacked, 0, 0)
    save_figure(out, path, dpi=dpi)


# ---------------------------------------------------------------------------
# Measurement noise (hforce noise, Fig. 9)


def _free_air_switches(r) -> int:
    """Switches of a run to force control (q = 1) at a state with x1 < 0: false detections."""
    return sum(1 for e in r.events if e.kind == "jump" and e.q == 1 and e.x[0] < 0.0)


def _noise_verdict(traces, sigmas, design) -> str:
    """What the drawn noisy runs did, in words: bounces, switches, false detections, fast impacts."""
    n = len(traces)
    nb = sum(1 for r in traces if r.metrics.bounced)
    js = [r.metrics.jumps for r in traces]
    jr = f"{min(js)}" if min(js) == max(js) else f"{min(js)} to {max(js)}"
    named = sigmas is not None and len(sigmas) == n

    def at(rs) -> str:  # "sigma = 1, 2 N" for the runs rs
        return (
            rf"$\sigma$ = {', '.join(num(float(s)) for s, r in zip(sigmas, traces) if r in rs)} N"
        )

    parts = [f"{plural(n, 'noisy run')}" + (f" ({at(traces)})" if named else "")]
    word = "switch" if max(js) == 1 else "switches"
    parts[0] += f": {nb} bounced, {jr} {word} of $q$ per run"
    false = [r for r in traces if _free_air_switches(r)]
    if false:
        parts.append(
            "force control in free air "
            + (f"at {at(false)}" if named else f"in {len(false)} of {n}")
        )
    x2s = getattr(design, "x2_star", None)
    if x2s is not None and math.isfinite(x2s):
        fast = [
            r
            for r in traces
            if r.metrics.impact_velocity is not None and r.metrics.impact_velocity > x2s
        ]
        if fast:
            top = max(r.metrics.impact_velocity for r in fast)
            speed = f"{num(top)} mm/s" if len(fast) == 1 else f"up to {num(top)} mm/s"
            parts.append(
                r"impact above $x_2^*$ "
                + (f"at {at(fast)}" if named else f"in {len(fast)} of {n}")
                + f" ({speed})"
            )
    return "; ".join(parts)


def _swept_noise(results) -> str:
    """The noise a study varies: ``sigma`` (force, N) or ``sigma_x`` (position, mm)."""
    sig = {float(r.sigma) for r in results}
    sig_x = {float(getattr(r, "sigma_x", 0.0)) for r in results}
    if len(sig) > 1:
        return "sigma"
    if len(sig_x) > 1 or (sig == {0.0} and sig_x - {0.0}):
        return "sigma_x"
    return "sigma"


#: The sequential colormap of the noisy runs, and the part of it used (its lightest end is too pale).
_NOISE_CMAP, _NOISE_CMAP_RANGE = "viridis", (0.0, 0.82)


def _noise_run_colours(traces, sigmas, results) -> tuple[list | None, list | None]:
    """One colour per noisy run, by its noise level on a sequential colormap, and its legend entry.

    Runs are ordered by sigma (their colour darkest for the least noise); with
    position noise the entry names sigma_x too. Without ``sigmas`` (one per
    trace) the runs are numbered.
    """
    if not traces:
        return None, None
    from matplotlib import colormaps

    cmap = colormaps[_NOISE_CMAP]
    lo, hi = _NOISE_CMAP_RANGE
    n = len(traces)
    named = sigmas is not None and len(sigmas) == n
    order = sorted(range(n), key=lambda i: float(sigmas[i])) if named else list(range(n))
    rank = {i: k for k, i in enumerate(order)}
    colours = [cmap(lo + (hi - lo) * (rank[i] / (n - 1) if n > 1 else 0.5)) for i in range(n)]
    sig_x = sorted({float(getattr(r, "sigma_x", 0.0)) for r in results} - {0.0})
    sx = rf", $\sigma_x$ = {num(sig_x[0])} mm" if len(sig_x) == 1 else ""
    if named:
        labels = [rf"$\sigma$ = {num(float(s))} N{sx}" for s in sigmas]
    else:
        labels = [f"run {i + 1}" for i in range(n)]
    return colours, labels


def plot_noise(
    results, traces, clean, design=None, path=None, title: str | None = None, sigmas=None
) -> Figure:
    """Fig. 9 and the Monte Carlo summary: noisy runs (solid) over the noise-free one (dashed).

    Left: the phase plane of :func:`~hybridforce.output.plots.simulation.plot_simulation`
    with the noisy ``traces`` drawn solid, each in its own colour of a sequential
    colormap (viridis, ordered by sigma and named in the legend), and
    ``clean`` dashed, coloured by q. Right, against the
    force-noise sd sigma on a numeric axis, one colour per switching law, from
    the study ``results``: the share of runs that bounced (a panel that says
    so when none did); the share of runs with a false detection (a switch to
    force control while x1 < 0) and with a first impact above x2*; and the
    switches per run (mean, and max as open markers).

    Parameters
    ----------
    results : sequence of NoiseResult
        Cells (law, sigma) of ``noise.noise_study``.
    traces : sequence of SimulationResult
        Noisy runs with dense samples (one per sigma > 0, say).
    clean : SimulationResult
        The noise-free run.
    design : Design, optional
        Adds L_VF(r_max) and x2* to the phase plane.
    path : str or os.PathLike, optional
        Where to write the figure, atomically.
    title : str, optional
        Replaces the first title line.
    sigmas : sequence of float, optional
        The force-noise sd of each trace (N), for the legend and the header.

    Returns
    -------
    Figure
    """
    traces = list(traces)
    check_dense(clean, "clean")
    for i, r in enumerate(traces):
        check_dense(r, f"traces[{i}]")
    runs = traces if traces else [clean]
    noise_free = clean if traces else None
    p = clean.params
    geom = design_geometry(design, p)
    plan = plan_views(runs + ([clean] if traces else []), [p], [geom])
    head = title
    if head is None:
        head = run_header(clean)
        if clean.method in (
            "sampled",
            "mujoco",
        ):  # the robot's loop: its rate and mass make the line too long
            head = head.replace(":  ", " — measurement noise (Fig. 9)\n", 1)
        else:
            head += " — measurement noise (Fig. 9)"
    verdict = f"noise-free: {run_verdict(clean, design)}" + (
        f"\n{_noise_verdict(traces, sigmas, design)}" if traces else ""
    )
    lines = 1 + head.count("\n") + verdict.count("\n") + 1
    fig = Figure(figsize=(20.5 if plan.panel else 15.5, 8.8))
    outer = fig.add_gridspec(
        1,
        2,
        width_ratios=[2.05 if plan.panel else 1.2, 0.85],
        left=0.05,
        right=0.97,
        top=0.935 - 0.025 * lines,
        bottom=0.065,
        wspace=0.16,
    )
    left = outer[0].subgridspec(2, 1, height_ratios=[4.6, 1.0], hspace=0.16)
    right = outer[1].subgridspec(3, 1, height_ratios=[0.62, 1.0, 1.15], hspace=0.12)
    results = list(results)
    colours, labels = _noise_run_colours(traces, sigmas, results)
    fig7_phase(
        fig, left[0], left[1], plan, runs, noise_free, p, design, geom,
        run_colours=colours, run_labels=labels,
    )  # fmt: skip

    axb = fig.add_subplot(right[0], label="bounce rate")
    axf = fig.add_subplot(right[1], sharex=axb, label="false detections")
    axs = fig.add_subplot(right[2], sharex=axb, label="switches")
    x2s = getattr(design, "x2_star", None)
    law_colours = {name: cls.colour for name, cls in LAWS.items()}
    law_handles = []
    fast_drawn = False
    swept = _swept_noise(results)  # "sigma" (N) or "sigma_x" (mm): the quantity the study varies
    for law in dict.fromkeys(r.law for r in results):
        cells = sorted((r for r in results if r.law == law), key=lambda r: getattr(r, swept))
        xs = [float(getattr(r, swept)) for r in cells]  # on a real axis
        c = law_colours.get(law, None)
        name = LAW_NAMES.get(law, law)
        axb.plot(xs, [100.0 * r.bounce_rate for r in cells], marker="o", color=c, lw=1.8)
        law_handles.append(Line2D([], [], color=c, marker="o", lw=1.8, label=name))
        axf.plot(
            xs,
            [100.0 * r.false_detection_runs / r.runs for r in cells],
            marker="o",
            color=c,
            lw=1.8,
        )
        fast = [r.impacts_above_x2_star for r in cells]
        if all(v is not None for v in fast):
            fast_drawn = True
            axf.plot(
                xs,
                [100.0 * v / r.runs for v, r in zip(fast, cells)],
                marker="s",
                mfc="white",
                color=c,
                lw=1.4,
                ls=(0, (4, 2)),
            )
        axs.plot(xs, [max(r.switches_mean, 1e-1) for r in cells], marker="o", color=c, lw=1.8)
        axs.plot(
            xs, [max(r.switches_max, 1e-1) for r in cells], marker="o", mfc="white", ls="", color=c
        )
    total = sum(r.runs for r in results)
    bounced = sum(round(r.bounce_rate * r.runs) for r in results)
    axb.set_ylabel("bounced (%)")
    axb.set_ylim(-8, 108)
    axb.set_yticks([0, 50, 100])
    if results and bounced == 0:
        axb.text(
            0.97,
            0.5,
            f"no bounce in {total} runs\n({len(results)} cells of {results[0].runs})",
            transform=axb.transAxes,
            ha="right",
            va="center",
            fontsize=10,
            bbox=dict(boxstyle="round,pad=0.3", fc="white", ec="0.75"),
        )
    axb.set_title(
        f"Monte Carlo: {results[0].runs} runs per cell" if results else "Monte Carlo", fontsize=11
    )
    axb.legend(
        handles=law_handles,
        fontsize=8.5,
        loc="upper left" if bounced == 0 else "best",
        framealpha=0.9,
    )
    axf.set_ylabel("runs (%)")
    axf.set_ylim(-8, 108)
    style = [
        Line2D(
            [],
            [],
            color="0.3",
            marker="o",
            lw=1.8,
            label="false detection: $q \\to 1$ at $x_1 < 0$",
        )
    ]
    if fast_drawn:
        style.append(
            Line2D(
                [],
                [],
                color="0.3",
                marker="s",
                mfc="white",
                lw=1.4,
                ls=(0, (4, 2)),
                label=rf"first impact $> x_2^*$ = {num(x2s)} mm/s",
            )
        )
    axf.legend(handles=style, fontsize=8.5, loc="best", framealpha=0.9)
    axs.set_yscale("log")
    axs.set_ylabel("switches of $q$ per run")
    axs.set_xlabel(
        r"force-noise sd $\sigma$ (N)" if swept == "sigma" else r"position-noise sd $\sigma_x$ (mm)"
    )
    axs.legend(
        handles=[
            Line2D([], [], color="0.3", marker="o", lw=1.8, label="mean"),
            Line2D([], [], color="0.3", marker="o", mfc="white", ls="", label="max"),
        ],
        fontsize=8.5,
        loc="upper left",
        framealpha=0.9,
    )
    if results:
        vals = [float(getattr(r, swept)) for r in results]
        lo, hi = min(vals), max(vals)
        pad = 0.05 * (hi - lo) if hi > lo else (0.5 * abs(hi) if hi else 0.5)
        axb.set_xlim(lo - pad, hi + pad)
    for a in (axb, axf):
        a.tick_params(labelbottom=False)
    for a in (axb, axf, axs):
        a.grid(True, color="0.9", lw=0.6)
    fig.suptitle(f"{head}\n{verdict}", fontsize=11.5, y=0.985)
    if path is not None:
        save_figure(fig, path)
    return fig


# ---------------------------------------------------------------------------
# Basin of initial states (hforce basin)


_BASIN_COLOURS = ("#b9dfb0", "#e8887f", "#c9c9c9")  # no bounce & converged, bounced, not converged
_BASIN_LABELS = ("no bounce, reaches $f_c^d$", "bounced", "no bounce, not converged")


def _edges(xs: np.ndarray, lo: float | None = None, hi: float | None = None) -> np.ndarray:
    """Cell edges of evenly spaced values: midpoints, half a step beyond the ends (or ``lo``/``hi``)."""
    xs = np.asarray(xs, dtype=float)
    h = (xs[1] - xs[0]) if xs.size > 1 else 1.0
    e = np.concatenate([[xs[0] - 0.5 * h], 0.5 * (xs[1:] + xs[:-1]), [xs[-1] + 0.5 * h]])
    if lo is not None:
        e[0] = lo
    if hi is not None:
        e[-1] = hi
    return e


def _k0_curve(design, x1_min: float) -> np.ndarray | None:
    """The exact boundary of K0 (closed along the surface), or None when it cannot be drawn."""

    x2s = getattr(design, "x2_star", math.nan)
    if not (math.isfinite(x2s) and x2s > 0):
        return None
    b = k0_boundary(design.loop_params(), x2s, x1_min=x1_min)
    if b[-1, 0] == 0.0:  # back on the surface: close the region along x1 = 0
        b = np.vstack([b, b[:1]])
    return b


def _grid_words(g) -> str:
    """The grid's shape for a title."""
    if not g.split:
        return f"{g.n} x {g.n} grid"
    return rf"{g.n} rows of $x_2$; {g.n} columns on $x_1 < 0$, {g.n_contact} on $x_1 \geq 0$"


def _basin_sets(ax, r, design, handles: dict, x1_min: float, side: str) -> None:
    """The certified set (solid) and the comparison set (dashed) of one result, drawn exactly.

    K0 is the free-flight orbit through (0, x2*) (:func:`~hybridforce.synthesis.certify.k0_boundary`),
    L_VF(r_max) its ellipse; without a design, the masks' contours stand in.
    """
    for which, mask, ls, lw in (
        (r.certificate, r.certified, "-", 2.0),
        (r.reference, r.reference_mask, "--", 1.6),
    ):
        if not mask.any():
            continue
        lvf = which.startswith("L_VF")
        if (side == "free" and lvf) or (side == "contact" and not lvf):
            pts = None  # K0 lies in x1 <= 0, L_VF(r_max) in x1 >= 0
        elif design is None:
            ax.contour(r.x1, r.x2, mask.astype(float), levels=[0.5], colors=[ELLIPSE_COLOUR],
                       linewidths=lw, linestyles=ls, zorder=4)  # fmt: skip
            pts = np.empty((0, 2))
        elif lvf:
            pts = level_set_ellipse(design.P_f, (design.x1_F, 0.0), design.r_max)
        else:
            pts = _k0_curve(design, x1_min)
        if pts is not None and len(pts):
            ax.plot(pts[:, 0], pts[:, 1], color=ELLIPSE_COLOUR, lw=lw, ls=ls, zorder=4,
                    clip_on=not (side == "free" and not lvf))  # fmt: skip
        name = r"$L_{V_F}(r_{max})$" if lvf else "$K_0$"
        if ls == "-":
            label = f"certified set {name}" + (" (exact)" if design is not None else "")
        else:
            label = rf"{name} of $\mathcal{{H}}_c$ (not a certificate here)"
        handles.setdefault(label, Line2D([], [], color=ELLIPSE_COLOUR, lw=lw, ls=ls))


def _basin_panel(ax, r, cols, edges, design, handles: dict, side: str, x1_min: float) -> None:
    """One panel of a basin map: the columns ``cols`` of ``r``, coloured by outcome, and the sets."""
    from matplotlib.colors import BoundaryNorm, ListedColormap

    code = np.where(r.bounced, 1, np.where(r.converged, 0, 2))[:, cols]
    ax.pcolormesh(
        edges, _edges(r.x2), code, cmap=ListedColormap(_BASIN_COLOURS),
        norm=BoundaryNorm([-0.5, 0.5, 1.5, 2.5], 3), shading="flat", zorder=0, rasterized=True,
    )  # fmt: skip
    for c, lab in zip(_BASIN_COLOURS, _BASIN_LABELS):
        handles.setdefault(lab, Patch(facecolor=c, edgecolor="0.5"))
    ax.axvline(0.0, color="black", lw=1.4, zorder=3)
    handles.setdefault("surface $x_1 = 0$", Line2D([], [], color="black", lw=1.4))
    if design is not None and side != "free" and edges[-1] > 0.0:
        xs = np.array([0.0, edges[-1]])  # the lines f_c = gamma live in contact, x1 >= 0
        for i, gamma in ((1, design.gamma1), (2, design.gamma2)):
            if i in unused_gammas(r.law):  # a law that never switches on this line
                continue
            st = dict(GAMMA_STYLE[i])
            ax.plot(xs, (gamma - design.k_c * xs) / design.b_c, zorder=3, **st)
            handles.setdefault(
                rf"$\ell_{{\gamma_{i}}}$: $f_c = \gamma_{i}$ = {num(gamma)} N", Line2D([], [], **st)
            )
    _basin_sets(ax, r, design, handles, x1_min, side)
    bad = (r.certified & (r.bounced | ~r.converged))[:, cols]
    if bad.any():
        iy, ix = np.nonzero(bad)
        ax.plot(r.x1[cols][ix], r.x2[iy], "kx", ms=5, zorder=5)
        handles.setdefault(
            "DEFECT: certified start failed", Line2D([], [], color="black", marker="x", ls="")
        )
    ax.set_xlim(edges[0], edges[-1])
    ax.set_ylim(_edges(r.x2)[0], _edges(r.x2)[-1])


def plot_basin(results: Sequence, design=None, path=None, title: str | None = None) -> Figure:
    """The grid of initial states coloured by outcome, one panel per law, with the certified sets.

    When the grid gives the contact side columns of its own (:class:`~hybridforce.studies.basin.Grid`
    with ``n_contact``), each law has two panels with their own x1 scales: the
    free side x1 < 0 and the contact side x1 >= 0, joined at the surface. The
    certified sets are drawn exactly, not as contours of the grid: K0 as the
    kappa_P free-flight orbit through (0, x2*), closed along the surface, and
    L_VF(r_max) as its ellipse.

    Parameters
    ----------
    results : sequence of :class:`~hybridforce.studies.basin.BasinResult`
        One per law (hybrid and disc. side by side when both are given).
    design : Design, optional
        For the exact K0 and L_VF(r_max) and the lines ell_gamma1, ell_gamma2
        (without it, the certified masks are outlined on the grid).
    path : path-like, optional
        Where to save the figure (PNG).
    title : str, optional
        Replaces the figure's title.

    Returns
    -------
    Figure
    """
    results = list(results)
    n = max(1, len(results))
    split = bool(results) and results[0].grid.split
    fig = Figure(figsize=((8.6 if split else 6.4) * n + 0.4, 6.6), layout="constrained")
    fig.get_layout_engine().set(wspace=0.0)  # the two panels of a law meet at the surface
    subs = fig.subfigures(1, n, squeeze=False, wspace=0.06)[0] if n > 1 else [fig]
    handles: dict = {}
    for sub, r in zip(subs, results):
        x1_min = float(r.x1[0]) - (float(r.x1[-1]) - float(r.x1[0]))
        if split:
            free, contact = np.nonzero(r.x1 < 0.0)[0], np.nonzero(r.x1 >= 0.0)[0]
            ax, axc = sub.subplots(1, 2, sharey=True, width_ratios=[1.45, 1.0])
            _basin_panel(ax, r, free, _edges(r.x1[free], hi=0.0), design, handles, "free", x1_min)
            _basin_panel(axc, r, contact, _edges(r.x1[contact], lo=0.0), design, handles, "contact",
                         x1_min)  # fmt: skip
            ax.set_xlabel("$x_1^0$ (mm), free space")
            axc.set_xlabel("$x_1^0$ (mm), in contact (own scale)")
            axc.tick_params(labelleft=False)
            for a, x in ((ax, 1.0), (axc, 0.0)):  # the x1 scale changes at the surface: say so
                a.plot([x, x], [0.0, 1.0], transform=a.transAxes, ls="", marker=[(-1, -2), (1, 2)],
                       ms=11, mew=1.2, color="black", clip_on=False, zorder=6)  # fmt: skip
        else:
            ax = sub.subplots(1, 1)
            _basin_panel(ax, r, np.arange(r.x1.size), _edges(r.x1), design, handles, "both", x1_min)
            ax.set_xlabel("$x_1^0$ (mm)")
        ax.set_ylabel("$x_2^0$ (mm/s)")
        law = LAW_NAMES.get(r.law, r.law)
        how = getattr(r, "method", "exact")
        head = (
            f"{law}, $q_0 = {r.q0}$"
            + ("" if how == "exact" else f", the robot's loop {how}")
            + f"\nno bounce {100 * r.no_bounce_fraction:.1f} %, "
            f"certified {100 * r.certified_fraction:.1f} %"
            + (f", {r.certified_bounced} certified bounced" if r.certified_bounced else "")
        )
        if n > 1:
            sub.suptitle(head, fontsize=10.5)
        else:
            ax.set_title(head, fontsize=10.5, loc="left")
    order = [*_BASIN_LABELS, "surface $x_1 = 0$"]
    labels = order + [k for k in handles if k not in order]
    labels = [k for k in labels if k in handles]
    fig.legend(
        [handles[k] for k in labels], labels, loc="outside lower center",
        ncol=min(2 if n == 1 and not split else 4, len(labels)), fontsize=8.5, frameon=False,
    )  # fmt: skip
    g = results[0].grid if results else None
    head = (
        title
        if title is not None
        else (
            f"Initial states reaching $f_c^d$ without bouncing ({_grid_words(g)}, $t_{{max}}$ = {num(results[0].t_max)} s)"
            if g
            else "basin"
        )
    )
    fig.suptitle(head, fontsize=11.5)
    if path is not None:
        save_figure(fig, path)
    return fig
