"""The time plots of Fig. 7: x1, x2, f_c, u, V_F / r_max and q against t, and their window.

:func:`draw_time` fills the panels that
:func:`~hybridforce.output.plots.simulation.plot_simulation` lays out;
:func:`time_window` and :func:`switch_burst` choose what they show.
"""

from __future__ import annotations

import math

import numpy as np
from matplotlib.lines import Line2D

from hybridforce.core.laws import switching_law
from hybridforce.core.model import kappa_F, kappa_P
from hybridforce.output.plots.layout import (
    ELLIPSE_COLOUR,
    GAMMA_STYLE,
    Q_COLOURS,
    X2STAR_COLOUR,
    num,
    plural,
    q_mask,
    right_labels,
    unused_gammas,
)
from hybridforce.simulation.engine import control_input
from hybridforce.synthesis.certify import lyapunov_value

__all__ = ["draw_time", "lyapunov_ratio", "switch_burst", "time_panels", "time_window"]

_MEAS_COLOUR = "0.55"
_MAX_JUMP_LINES = 40


def _time_trace(ax, t, y, q, *, ls="-", lw=1.5, alpha=1.0, colour=None, zorder=2.0):
    if colour is not None:
        ax.plot(t, y, color=colour, ls=ls, lw=lw, alpha=alpha, zorder=zorder)
        return
    for qq in (0, 1):
        m = q_mask(q, qq)
        if m.any():
            ax.plot(
                t,
                np.where(m, y, np.nan),
                color=Q_COLOURS[qq],
                ls=ls,
                lw=lw,
                alpha=alpha,
                zorder=zorder,
            )


def _input_trace(r) -> np.ndarray:
    """The input u (N) at the dense samples of a run.

    What the sampled loop applied (``arc.dense_u``) when the run recorded it;
    else u = clip(kappa_q(x, f_c), -u_max, u_max) of the run's own law, as
    :func:`hybridforce.simulation.engine.control_input` computes it on the continuous loop.
    """
    a = r.arc
    if a.dense_u is not None and len(a.dense_u) == len(a.dense_t):
        return np.asarray(a.dense_u, dtype=float)

    p = r.params
    try:
        ctrl = switching_law(r.law, p).controllers()
    except (KeyError, ValueError):
        ctrl = {0: kappa_P(p), 1: kappa_F(p)}
    x, q, f = a.dense_x, a.dense_q, a.dense_f_c
    return np.array(
        [control_input(ctrl[int(qq)], x1, x2, fc, p.u_max) for (x1, x2), qq, fc in zip(x, q, f)],
        dtype=float,
    )


def _measured_force(r) -> np.ndarray | None:
    """The measured force of a sampled run where it differs from the true one, else None."""
    fm = r.arc.dense_f_meas
    if fm is None or len(fm) != len(r.arc.dense_t) or len(fm) == 0:
        return None
    fm = np.asarray(fm, dtype=float)
    scale = max(float(np.nanmax(np.abs(r.arc.dense_f_c))), r.params.f_c_d, 1e-12)
    if not np.nanmax(np.abs(fm - r.arc.dense_f_c)) > 1e-9 * scale:
        return None
    return fm


def time_window(runs, noise_free=None) -> tuple[float, float, str]:
    """The t range to show: the whole run, or every event and the settling when they come early.

    The window holds every jump, contact and release of every run and the
    time after which f_c stays within 2 % of f_c^d (of the noise-free run when
    there is one: a noisy force leaves the band again and again); it is the
    whole run when that force never settles.

    Parameters
    ----------
    runs : list of SimulationResult
        The runs drawn, with dense samples.
    noise_free : SimulationResult, optional
        A noise-free run; its settling decides the window instead of the runs'.

    Returns
    -------
    (float, float, str)
        The start and end of the window (s), and a note for the t axis's
        label (empty when the whole run is shown).
    """
    every = runs + ([noise_free] if noise_free is not None else [])
    t0 = min(float(r.arc.dense_t[0]) for r in every)
    t_end = max(float(r.arc.dense_t[-1]) for r in every)
    ref = [noise_free] if noise_free is not None else runs
    acts = []
    for r in ref:
        m = r.metrics
        if m.settling_time is None or m.termination not in ("t_max", "settled"):
            return t0, t_end, ""
        acts.append(m.settling_time)
    settled = max(acts)
    acts += [e.t for r in every for e in r.events]
    act = max(acts)
    if not act > t0:
        return t0, t_end, ""
    show = max(1.6 * act, act + 0.3 * (act - t0), t0 + 0.15 * (t_end - t0))
    if show >= 0.7 * t_end:
        return t0, t_end, ""
    whose = "noise-free force" if noise_free is not None else "force"
    switches = (
        "every switch, and " if any(e.kind == "jump" for r in every for e in r.events) else ""
    )
    return (
        t0,
        show,
        f"; shown to {num(show)} s of {num(t_end)} s: {switches}the {whose} within 2 % of $f_c^d$ after {num(settled)} s",
    )


def switch_burst(every, t_lo: float, t_hi: float) -> tuple[float, float] | None:
    """A short interval holding every switch shown, when they are too close to read in the window.

    Three or more switches (all runs together) within 8 % of the window get a
    zoom of their own; None otherwise.

    Parameters
    ----------
    every : sequence of SimulationResult
        All the runs drawn (the noise-free one included).
    t_lo, t_hi : float
        The window shown (s).

    Returns
    -------
    (float, float) or None
        The interval (s), the switches' span padded on both sides; None when
        fewer than three switches fall in the window or they are not close.
    """
    ts = sorted(e.t for r in every for e in r.events if e.kind == "jump" and t_lo <= e.t <= t_hi)
    if len(ts) < 3:
        return None
    span, width = ts[-1] - ts[0], t_hi - t_lo
    if not (0.0 < span < 0.08 * width):
        return None
    pad = max(0.3 * span, 0.002 * width)
    return ts[0] - pad, ts[-1] + pad


def time_panels(design, geom) -> list[str]:
    """The time plots of Fig. 7, top to bottom (V_F / r_max only with a design's level set).

    Parameters
    ----------
    design : Design or None
        The design drawn.
    geom : dict
        Its geometry (:func:`~hybridforce.output.plots.phase.design_geometry`):
        V_F / r_max is plotted when it has an ``ellipse``.

    Returns
    -------
    list of str
        The panels' keys: ``x1``, ``x2``, ``f_c``, ``u``, [``V_F``,] ``q``.
    """
    vf = design is not None and "ellipse" in geom
    return ["x1", "x2", "f_c", "u"] + (["V_F"] if vf else []) + ["q"]


def draw_time(axes: dict, runs, noise_free, p, d, f_c_max, zoom_ax=None, burst=None) -> None:
    """x1, x2, f_c, u, V_F / r_max and q against t (s), sharing the t axis, and the switch zoom.

    Parameters
    ----------
    axes : dict of str to Axes
        The panels, keyed as :func:`time_panels` names them, top to bottom
        (the last gets the t axis's label; ``V_F`` is optional).
    runs : list of SimulationResult
        The runs, with dense samples.
    noise_free : SimulationResult or None
        A noise-free run drawn dashed and lighter behind them.
    p : LoopParams
        The loop: the reference lines x1_F, f_c^d, gamma1, gamma2, +-u_max.
    d : Design or None
        The design: x2* on the x2 panel, P_f and r_max for V_F / r_max.
    f_c_max : float or None
        The force limit f_c hat (N) drawn on the f_c panel, or None.
    zoom_ax : Axes, optional
        The axes of the switch zoom (q against t), below the panels.
    burst : (float, float), optional
        The interval (s) of the switch zoom (:func:`switch_burst`).
    """
    ax1, ax2, axf, axu, axq = (axes[k] for k in ("x1", "x2", "f_c", "u", "q"))
    axv = axes.get("V_F")
    many = len(runs) > 1 or noise_free is not None
    # (run, ls, lw, alpha, zorder, q colour): the noise-free run behind and lighter,
    # so the noisy runs (and their switches) stay visible on top of it
    styles = [(r, "-", 1.2 if many else 1.6, 0.7 if many else 1.0, 3.0, "0.1") for r in runs]
    if noise_free is not None:
        styles.insert(0, (noise_free, (0, (5, 2.5)), 1.0, 0.9, 2.0, "0.62"))
    t_start, t_show, note = time_window(runs, noise_free)
    t_show = t_show if t_show > t_start else t_start + 1.0
    measured = False
    vf_shown = []
    for r, ls, lw, alpha, z, qc in styles:
        a = r.arc
        t, q = a.dense_t, a.dense_q
        kw = dict(ls=ls, lw=lw, alpha=alpha, zorder=z)
        _time_trace(ax1, t, a.dense_x[:, 0], q, **kw)
        _time_trace(ax2, t, a.dense_x[:, 1], q, **kw)
        _time_trace(axf, t, a.dense_f_c, q, **kw)
        fm = _measured_force(r)
        if fm is not None:  # thin, behind the true force
            axf.plot(t, fm, color=_MEAS_COLOUR, lw=0.6, alpha=0.9, zorder=1.5)
            measured = True
        _time_trace(axu, t, _input_trace(r), q, **kw)
        if axv is not None:
            v = np.maximum(lyapunov_ratio(d, a.dense_x), 1e-300)
            _time_trace(axv, t, v, q, **kw)
            vf_shown.append(v[(t >= t_start) & (t <= t_show)])
        for ax in [axq] + ([zoom_ax] if zoom_ax is not None else []):
            ax.plot(a.t, a.q, drawstyle="steps-post", color=qc, ls=ls, lw=lw + 0.1, zorder=z)
    # jump instants of a single run, as faint vertical lines across the plots
    if not many:
        jt = [e.t for e in runs[0].events if e.kind == "jump"]
        if len(jt) <= _MAX_JUMP_LINES:
            for ax in list(axes.values()) + ([zoom_ax] if zoom_ax is not None else []):
                for tj in jt:
                    ax.axvline(tj, color="0.55", lw=0.7, ls=":", zorder=0)
    ref = dict(lw=1.0, zorder=1)
    ax1.axhline(0.0, color="black", **ref)
    ax1.axhline(p.x1_F, color="0.35", ls="--", **ref)
    ax2.axhline(0.0, color="0.6", lw=0.6)
    axf.axhline(p.f_c_d, color="0.2", ls="--", **ref)
    axu.axhline(0.0, color="0.6", lw=0.6)
    unused = unused_gammas((noise_free or runs[0]).law)
    for i, gamma in ((1, p.gamma1), (2, p.gamma2)):
        axf.axhline(
            gamma,
            color=GAMMA_STYLE[i]["color"],
            ls=":",
            lw=1.4,
            alpha=0.45 if i in unused else 1.0,
        )
    if f_c_max is not None:
        axf.axhline(f_c_max, color="#b00000", ls="-.", lw=1.2)
    x2s = None if d is None else d.x2_star
    if x2s is not None and math.isfinite(x2s):
        ax2.axhline(x2s, color=X2STAR_COLOUR, ls=":", lw=1.2)
    u_lines = []
    if math.isfinite(p.u_max):
        for sgn in (1.0, -1.0):
            axu.axhline(sgn * p.u_max, color="#b00000", ls="-.", lw=1.1)
        u_lines = [(p.u_max, r"$u_{\max}$", "#b00000"), (-p.u_max, r"$-u_{\max}$", "#b00000")]
    ax1.set_ylabel(r"$x_1$ (mm)")
    ax2.set_ylabel(r"$x_2$ (mm/s)")
    axf.set_ylabel(r"$f_c$ (N)")
    axu.set_ylabel(r"$u$ (N)")
    axq.set_ylabel(r"$q$")
    for ax in [axq] + ([zoom_ax] if zoom_ax is not None else []):
        ax.set_yticks([0, 1], [r"0: $\kappa_P$", r"1: $\kappa_F$"])
        ax.set_ylim(-0.25, 1.25)
    axq.set_xlabel(r"$t$ (s)" + note)
    axq.set_xlim(t_start, t_show)
    for ax in axes.values():
        ax.grid(True, color="0.9", lw=0.6)
        ax.margins(y=0.08)
    if axv is not None:
        axv.set_yscale("log")
        axv.axhline(1.0, color=ELLIPSE_COLOUR, ls="--", lw=1.2, zorder=1)
        axv.set_ylabel(r"$V_F / r_{\max}$")
        vals = np.concatenate(vf_shown) if vf_shown else np.array([1.0])
        vals = vals[np.isfinite(vals) & (vals > 0)]
        top = max(float(vals.max()) if len(vals) else 1.0, 1.0)
        bottom = max(float(vals.min()) if len(vals) else 1.0, 1e-8)  # dimensionless: a fixed floor
        axv.set_ylim(min(bottom, 1.0) / 3.0, top * 3.0)
    if zoom_ax is not None and burst is not None:
        axq.axvspan(*burst, color="#ffd21f", alpha=0.35, zorder=0, lw=0)
        zoom_ax.set_xlim(*burst)
        zoom_ax.axvspan(*burst, color="#ffd21f", alpha=0.12, zorder=0, lw=0)
        zoom_ax.grid(True, color="0.9", lw=0.6)
        zoom_ax.set_ylabel(r"$q$")
        n = sum(
            1 for r in runs for e in r.events if e.kind == "jump" and burst[0] <= e.t <= burst[1]
        )
        whose = (
            ""
            if noise_free is None
            else (" of the noisy run" if len(runs) == 1 else " of the noisy runs")
        )
        zoom_ax.set_xlabel(
            r"$t$ (s): zoom on the shaded interval of the $q$ plot above"
            + f"\n{plural(n, 'switch')}{whose}"
            + ("; the noise-free run light, dashed" if noise_free is not None else "")
        )
    for ax in list(axes.values())[:-1]:
        ax.tick_params(labelbottom=False)
    if measured:
        axf.legend(
            [
                Line2D([], [], color=Q_COLOURS[1], lw=1.4),
                Line2D([], [], color=_MEAS_COLOUR, lw=0.8),
            ],
            [r"true $f_c$ (colour: $q$)", r"measured $f_c$ (what the law sees)"],
            loc="lower right",
            fontsize=8,
            framealpha=0.9,
        )
    # labels of the reference lines, outside the data, after the limits are final
    right_labels(ax1, [(0.0, "surface", "black"), (p.x1_F, r"$x_1^F$", "0.35")])
    items = [
        (p.f_c_d, r"$f_c^d$", "0.2"),
        (p.gamma1, r"$\gamma_1$", GAMMA_STYLE[1]["color"]),
        (p.gamma2, r"$\gamma_2$", GAMMA_STYLE[2]["color"]),
    ]
    if f_c_max is not None:
        items.append((f_c_max, r"$\hat f_c$", "#b00000"))
    right_labels(axf, items)
    if x2s is not None and math.isfinite(x2s):
        right_labels(ax2, [(x2s, r"$x_2^*$", X2STAR_COLOUR)])
    if u_lines:
        right_labels(axu, u_lines)
    if axv is not None:
        right_labels(axv, [(1.0, r"$V_F = r_{\max}$", ELLIPSE_COLOUR)])


def lyapunov_ratio(d, x: np.ndarray) -> np.ndarray:
    """V_F(x) / r_max at states ``x`` (n, 2): below 1 inside the certified level set L_VF(r_max).

    Parameters
    ----------
    d : Design
        Its P_f, x1_F and r_max.
    x : ndarray, shape (n, 2)
        States (mm, mm/s).

    Returns
    -------
    ndarray, shape (n,)
    """

    x = np.asarray(x, dtype=float).reshape(-1, 2)
    return np.asarray(lyapunov_value(d.P_f, d.x1_F, x[:, 0], x[:, 1]), dtype=float) / d.r_max
