"""The layers of a phase plane: trajectory, events, environment, switching lines, design sets, equilibria.

:func:`fig7_phase` puts them together into the phase plane of Fig. 7 (main
view, zoom and legend), which :func:`~hybridforce.output.plots.simulation.plot_simulation`
and :func:`~hybridforce.output.plots.studies.plot_noise` draw. The only
computing is cheap geometry: the level set L_VF(r_max), the certified level
set of V_P and the lines ell_gamma.
"""

from __future__ import annotations

import math

import numpy as np
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from hybridforce.output.plots.layout import (
    ELLIPSE_COLOUR,
    ENV_COLOUR,
    GAMMA_STYLE,
    Q_COLOURS,
    Q_LABELS,
    X2STAR_COLOUR,
    Box,
    Legend,
    Plan,
    axes_size_pt,
    fill_phase,
    num,
    path_points,
    phase_axes,
    phase_legend,
    plural,
    q_mask,
    unused_gammas,
)
from hybridforce.synthesis.certify import position_level

__all__ = [
    "design_geometry",
    "draw_design",
    "draw_environment",
    "draw_equilibria",
    "draw_events",
    "draw_gammas",
    "draw_trajectory",
    "events_of",
    "fig7_phase",
    "level_set_ellipse",
    "position_level_arc",
]

_VP_COLOUR = "#3f6fb5"
_MAX_JUMP_MARKERS = 25


# ---------------------------------------------------------------------------
# Geometry (cheap, no dynamics)


def level_set_ellipse(
    P: np.ndarray, centre: tuple[float, float], r: float, n: int = 361
) -> np.ndarray:
    """Points of the ellipse {x : (x - c)^T P (x - c) = r}, shape (n, 2).

    Parameters
    ----------
    P : ndarray, shape (2, 2)
        Symmetric positive definite matrix (P_f of Lemma 5.1).
    centre : (float, float)
        Centre c, (x1_F, 0) for L_VF (mm, mm/s).
    r : float
        Level, r_max for the largest level set inside x1 >= 0.
    n : int
        Number of points (the first and last coincide).

    Returns
    -------
    ndarray, shape (n, 2)
        The points.
    """
    lam, V = np.linalg.eigh(np.asarray(P, dtype=float))
    if not (lam[0] > 0.0 and r > 0.0 and math.isfinite(r)):
        raise ValueError(
            f"level set needs P positive definite and r > 0; got eigenvalues {lam.tolist()} and r = {r!r}"
        )
    th = np.linspace(0.0, 2.0 * math.pi, n)
    u = np.vstack([np.cos(th), np.sin(th)]) * np.sqrt(r / lam)[:, None]
    return (V @ u).T + np.asarray(centre, dtype=float)


def position_level_arc(p, x2_star: float, n: int = 241) -> tuple[float, np.ndarray] | None:
    """The level c_P of V_P the design certifies and its arc in x1 <= 0, shape (n, 2).

    V_P(x) = m x2^2 / 2 + k_p (x1 - x1_d)^2 / 2 (the free-flight energy of the
    position loop, :func:`hybridforce.synthesis.certify.position_lyapunov_value`) and
    c_P = V_P(0, x2*) (:func:`hybridforce.synthesis.certify.position_level`): the arc of
    the ellipse {V_P = c_P} centred at (x1_d, 0) from (0, -x2*) round to
    (0, x2*). Every start inside it, with x1 < 0, is in K0.

    Parameters
    ----------
    p : LoopParams
        The loop (k_p, k_d, x1_d, mass, u_max).
    x2_star : float
        The largest certified impact velocity (mm/s).
    n : int
        Number of points on the arc.

    Returns
    -------
    (float, ndarray) or None
        c_P (N mm) and the arc's points (mm, mm/s); None when no level is certified.
    """

    c = position_level(p, x2_star)
    if c is None:
        return None
    a1, a2 = math.sqrt(2.0 * c / p.k_p), math.sqrt(2.0 * c / p.mass)
    th0 = math.acos(min(1.0, max(-1.0, -p.x1_d / a1)))
    th = np.linspace(th0, 2.0 * math.pi - th0, n)
    pts = np.column_stack([p.x1_d + a1 * np.cos(th), a2 * np.sin(th)])
    pts[[0, -1], 0] = 0.0  # on the surface, not a rounding error beside it
    return c, pts


def design_geometry(d, p, *, position_level: bool = False) -> dict:
    """Ellipse points and the marks a design adds, or {} when there is none or it is degenerate.

    With ``position_level`` also the certified level set of V_P (key ``vp``:
    c_P and its arc in x1 <= 0), drawn by the Fig. 7 phase plane.

    Parameters
    ----------
    d : Design or None
        The design (its P_f, x1_F, r_max, x2_star); None gives {}.
    p : LoopParams
        The loop of the run drawn (for the level set of V_P).
    position_level : bool
        Add the certified level set of V_P (:func:`position_level_arc`).

    Returns
    -------
    dict
        Any of: ``ellipse`` (ndarray, shape (361, 2): L_VF(r_max), mm and mm/s;
        absent when P_f is not positive definite or r_max is not a positive
        number), ``x2_star`` (float, mm/s, when finite), ``vp`` ((c_P, arc) of
        :func:`position_level_arc`) and ``vp_note`` (the legend's reason, when
        the level set of V_P is missing because of an actuator limit).
    """
    if d is None:
        return {}
    out: dict = {}
    try:
        out["ellipse"] = level_set_ellipse(d.P_f, (d.x1_F, 0.0), d.r_max)
    except (ValueError, np.linalg.LinAlgError):
        pass
    if d.x2_star is not None and math.isfinite(d.x2_star):
        out["x2_star"] = float(d.x2_star)
        arc = position_level_arc(p, float(d.x2_star)) if position_level else None
        if arc is not None:
            out["vp"] = arc
        elif position_level and not math.isfinite(p.u_max):
            pass
        elif position_level:  # the legend says why the position loop's level set is missing
            out["vp_note"] = (
                r"no level set of $V_P$ drawn: $\kappa_P$ clipped at $u_{\max}$ may raise $V_P$"
            )
    return out


def events_of(r, kind: str) -> np.ndarray:
    """The states of a run's events of ``kind`` (jump, contact, release), shape (n, 2).

    Parameters
    ----------
    r : SimulationResult
        The run.
    kind : str
        The event kind: ``"jump"``, ``"contact"``, ``"release"`` (or any other
        :class:`~hybridforce.core.model.Guard` kind).

    Returns
    -------
    ndarray, shape (n, 2)
        The states (mm, mm/s) at those events, in time order; (0, 2) when there is none.
    """
    pts = [e.x for e in r.events if e.kind == kind]
    return np.array(pts, dtype=float).reshape(-1, 2)


# ---------------------------------------------------------------------------
# Drawing pieces


def draw_trajectory(
    ax, r, *, ls="-", lw=1.8, alpha=1.0, leg: Legend | None = None, colour=None, zorder=3
):
    """One trajectory in the phase plane, coloured by q unless ``colour`` is given.

    Parameters
    ----------
    ax : Axes
        The phase axes.
    r : SimulationResult
        The run, with dense samples.
    ls, lw, alpha, zorder
        Line style, width (pt), opacity and z-order of the line.
    leg : Legend or None
        Gets the entries of the colours of q (only when ``colour`` is None).
    colour : colour or None
        One colour for the whole trajectory instead of one per mode q.

    Returns
    -------
    Line2D or None
        The line when ``colour`` is given (for a legend entry), else None.
    """
    x, q = r.arc.dense_x, r.arc.dense_q
    if colour is not None:
        (h,) = ax.plot(x[:, 0], x[:, 1], color=colour, ls=ls, lw=lw, alpha=alpha, zorder=zorder)
        return h
    for qq in (0, 1):
        m = q_mask(q, qq)
        if not m.any():
            continue
        (h,) = ax.plot(
            np.where(m, x[:, 0], np.nan),
            np.where(m, x[:, 1], np.nan),
            color=Q_COLOURS[qq],
            ls=ls,
            lw=lw,
            alpha=alpha,
            zorder=zorder,
        )
        if leg is not None:
            leg.add(Q_LABELS[qq], Line2D([], [], color=Q_COLOURS[qq], lw=2.2), rank=qq)
    return None


def draw_events(
    ax,
    r,
    leg: Legend | None,
    *,
    small: bool = False,
    colour=None,
    alpha=1.0,
    start_label: str | None = None,
) -> None:
    """Jump, contact and release markers, and the start x0.

    Parameters
    ----------
    ax : Axes
        The phase axes.
    r : SimulationResult
        The run.
    leg : Legend or None
        Gets an entry per kind of marker drawn.
    small : bool
        Smaller markers, and no jump markers on a run with more than 25 jumps
        (one of several runs).
    colour : colour or None
        Face colour of the jump and start markers (default yellow and black).
    alpha : float
        Opacity of the markers.
    start_label : str or None
        The legend entry of the start; default its state x0 and mode q0.
    """
    s = 0.7 if small else 1.0
    c = events_of(r, "contact")
    if len(c):
        h = ax.scatter(
            c[:, 0],
            c[:, 1],
            s=90 * s,
            marker="^",
            facecolor="white",
            edgecolor="black",
            lw=1.2,
            zorder=6,
            alpha=alpha,
        )
        if leg is not None:
            leg.add("contact: $x_1$ reaches 0", h, rank=11)
    rl = events_of(r, "release")
    if len(rl):
        h = ax.scatter(
            rl[:, 0],
            rl[:, 1],
            s=90 * s,
            marker="v",
            facecolor="#bbbbbb",
            edgecolor="black",
            lw=1.2,
            zorder=6,
            alpha=alpha,
        )
        if leg is not None:
            leg.add("release: contact lost", h, rank=12)
    jp = events_of(r, "jump")
    if small and len(jp) > _MAX_JUMP_MARKERS:
        jp = jp[
            :0
        ]  # a chattering run: its colour by q shows the switches; markers would hide the path
        if leg is not None:
            leg.add(
                f"(jumps not marked on runs with more than {_MAX_JUMP_MARKERS})",
                Line2D([], [], ls=""),
                rank=13,
            )
    if len(jp):
        h = ax.scatter(
            jp[:, 0],
            jp[:, 1],
            s=34 * s,
            marker="D",
            facecolor=colour or "#ffd21f",
            edgecolor="black",
            lw=0.9,
            zorder=7,
            alpha=alpha,
        )
        if leg is not None:
            leg.add("jump: $q$ switches", h, rank=13)
    h = ax.scatter(
        [r.x0[0]],
        [r.x0[1]],
        s=60 * s,
        marker="o",
        facecolor=colour or "black",
        edgecolor="black",
        zorder=8,
        alpha=alpha,
    )
    if leg is not None:
        leg.add(
            start_label or rf"start $x^0$ = ({num(r.x0[0])}, {num(r.x0[1])}), $q^0$ = {r.q0}",
            h,
            rank=10,
        )


def draw_environment(ax, view: Box, leg: Legend | None) -> None:
    """Shade x1 >= 0 and draw the surface x1 = 0.

    Parameters
    ----------
    ax : Axes
        The phase axes.
    view : Box
        The view drawn (mm, mm/s): the shading reaches past its right edge.
    leg : Legend or None
        Gets the entry of the work environment.
    """
    ax.axvspan(0.0, max(view.x1, 0.0) + abs(view.w), color=ENV_COLOUR, zorder=0, lw=0)
    ax.axvline(0.0, color="black", lw=1.1, zorder=1)
    ax.axhline(0.0, color="0.6", lw=0.6, zorder=1)
    if leg is not None:
        leg.add(
            r"work environment $x_1 \geq 0$, surface $x_1 = 0$",
            Patch(facecolor=ENV_COLOUR, edgecolor="black", lw=1.0),
            rank=20,
        )


def _gamma_line(p, gamma: float, x_hi: float) -> tuple[np.ndarray, np.ndarray]:
    """ell_gamma: x2 = -(k_c/b_c) x1 + gamma/b_c for 0 <= x1 <= x_hi (f_c = 0 for x1 < 0)."""
    x = np.array([0.0, max(x_hi, 0.0)])
    return x, (gamma - p.k_c * x) / p.b_c


def draw_gammas(
    ax,
    p,
    view: Box,
    leg: Legend | None,
    *,
    label_lines: bool,
    which=(1, 2),
    colour=None,
    lw=None,
    zorder=2,
    law: str = "hybrid",
    avoid=None,
    taken=None,
) -> None:
    """The switching lines ell_gamma1 and ell_gamma2, drawn for x1 >= 0 only.

    With ``label_lines`` each line gets its name beside it, placed away from
    the points ``avoid`` and the label boxes ``taken`` (:func:`_label_line`).

    Parameters
    ----------
    ax : Axes
        The phase axes.
    p : LoopParams
        The loop: k_c, b_c and gamma1, gamma2 (N) give ell_gamma:
        k_c x1 + b_c x2 = gamma.
    view : Box
        The view drawn (mm, mm/s): the lines reach past its right edge.
    leg : Legend or None
        Gets an entry per line (only when ``colour`` is None).
    label_lines : bool
        Write each line's name beside it.
    which : tuple of int
        The lines drawn: 1 for gamma1, 2 for gamma2.
    colour : colour or None
        One colour for the lines instead of their own styles.
    lw : float or None
        Line width (pt) instead of the style's.
    zorder : float
        z-order of the lines.
    law : str
        The switching law: a threshold it does not use is drawn faint (and
        the legend says so).
    avoid : ndarray, shape (k, 2), or None
        Points in axes fraction of ``view`` a label should not cover (:func:`path_points`).
    taken : list of tuple or None
        Label boxes (x0, x1, y0, y1) in axes fraction already placed; each new label's box is appended.
    """
    unused = unused_gammas(law)
    for i in which:
        gamma = p.gamma1 if i == 1 else p.gamma2
        st = dict(GAMMA_STYLE[i])
        if colour is not None:
            st["color"] = colour
        if lw is not None:
            st["lw"] = lw
        if i in unused:
            st["alpha"] = 0.45
        x, y = _gamma_line(p, gamma, view.x1 + abs(view.w))
        ax.plot(x, y, zorder=zorder, **st)
        if leg is not None and colour is None:
            note = f" (not used by the {law} law)" if i in unused else ""
            leg.add(
                rf"$\ell_{{\gamma_{i}}}$: $f_c = \gamma_{i}$ = {num(gamma)} N{note}",
                Line2D([], [], **st),
                rank=20 + i,
            )
        if label_lines:
            _label_line(
                ax, p, gamma, view, rf"$\ell_{{\gamma_{i}}}$", st["color"], avoid=avoid, taken=taken
            )


def _label_line(ax, p, gamma, view: Box, text: str, colour, *, avoid=None, taken=None, fontsize=11):
    """Write ``text`` beside ell_gamma where its box covers the fewest drawn points.

    Candidates lie along the visible part of the line, on either side of it;
    a candidate is scored by the points of ``avoid`` (trajectories, curves and
    markers in axes fraction of ``view``, :func:`path_points`) under its box
    and by its overlap with the boxes in ``taken`` (labels already placed,
    appended to). Ties go to the highest place. Nothing is written when the
    line is not in the view.
    """
    W, H = axes_size_pt(ax)
    w, h, off = 2.1 * fontsize / W, 1.5 * fontsize / H, 5.0 / W
    pts = np.empty((0, 2)) if avoid is None else np.asarray(avoid, dtype=float).reshape(-1, 2)
    taken = [] if taken is None else taken
    best = None
    for order, frac in enumerate(np.linspace(0.94, 0.06, 23)):
        y = view.y0 + frac * view.h
        x = (gamma - p.b_c * y) / p.k_c
        if not (0.0 <= x <= view.x1 and x >= view.x0):
            continue
        fx = (x - view.x0) / view.w
        for side in (1, -1):
            x0 = fx + off if side > 0 else fx - off - w
            box = (x0, x0 + w, frac - 0.5 * h, frac + 0.5 * h)
            if box[0] < 0.0 or box[1] > 1.0:
                continue
            mx, my = 0.25 * w, 0.25 * h
            inside = (
                (pts[:, 0] > box[0] - mx)
                & (pts[:, 0] < box[1] + mx)
                & (pts[:, 1] > box[2] - my)
                & (pts[:, 1] < box[3] + my)
            )
            clash = sum(
                max(0.0, min(box[1], b[1]) - max(box[0], b[0]))
                * max(0.0, min(box[3], b[3]) - max(box[2], b[2]))
                > 0.0
                for b in taken
            )
            key = (1000 * clash + int(inside.sum()), order, side < 0)
            if best is None or key < best[0]:
                best = (key, x, y, side, box)
    if best is None:
        return
    _, x, y, side, box = best
    taken.append(box)
    ax.annotate(
        text,
        (x, y),
        xytext=(5 * side, 0),
        textcoords="offset points",
        color=colour,
        fontsize=fontsize,
        va="center",
        ha="left" if side > 0 else "right",
        zorder=9,
    )


def draw_design(
    ax, geom: dict, d, leg: Legend | None, *, colour=None, label_x2: bool = False, lw=1.8
) -> None:
    """L_VF(r_max) and the impact-velocity bound x2* on x1 = 0.

    Also the certified level set of V_P and its note, when ``geom`` has them.

    Parameters
    ----------
    ax : Axes
        The phase axes.
    geom : dict
        The design's geometry (:func:`design_geometry`); what it lacks is not drawn.
    d : Design or None
        The design (its r_max and mass, for the legend).
    leg : Legend or None
        Gets the entries (only when ``colour`` is None).
    colour : colour or None
        Draw only the ellipse's outline, dotted, in this colour (one of
        several runs); the level set of V_P and x2* are then left out.
    label_x2 : bool
        Write x2* beside its mark.
    lw : float
        Line width (pt) of the ellipse.
    """
    failing = d is not None and not d.ok  # drawn, but as what the design does not certify
    note = ": not certified" if failing else ""
    if "ellipse" in geom:
        e = geom["ellipse"]
        c = colour or ("0.45" if failing else ELLIPSE_COLOUR)
        if colour is None:
            ax.fill(e[:, 0], e[:, 1], color=c, alpha=0.08 if failing else 0.13, zorder=1, lw=0)
        ls = (0, (5, 3)) if failing else "-" if colour is None else ":"
        ax.plot(e[:, 0], e[:, 1], color=c, lw=lw, zorder=2, ls=ls)
        if leg is not None and colour is None:
            leg.add(
                rf"level set $L_{{V_F}}(r_{{\max}})$, $r_{{\max}}$ = {num(d.r_max)}" + note,
                Patch(facecolor=(*_rgb(c), 0.13), edgecolor=c, lw=1.8, ls="--" if failing else "-"),
                rank=23,
            )
    if "vp" in geom and colour is None:
        c_P, arc = geom["vp"]
        ax.fill(arc[:, 0], arc[:, 1], color=_VP_COLOUR, alpha=0.09, zorder=1, lw=0)
        ax.plot(arc[:, 0], arc[:, 1], color=_VP_COLOUR, lw=1.4, ls=(0, (4, 1.5)), zorder=2)
        if leg is not None:
            m = "" if d is None or d.mass == 1.0 else "m "
            leg.add(
                rf"level set $V_P \leq c_P$ = {num(c_P)} in $x_1 < 0$: inside $K_0$, impact $\leq x_2^*$"
                + note
                + "\n"
                rf"($V_P = {m}x_2^2/2 + k_p (x_1 - x_1^d)^2/2$, the free flight's energy)",
                Patch(facecolor=(*_rgb(_VP_COLOUR), 0.09), edgecolor=_VP_COLOUR, lw=1.4, ls="--"),
                rank=25,
            )
    if "vp_note" in geom and colour is None and leg is not None:
        leg.add(geom["vp_note"], Line2D([], [], ls=""), rank=25)
    if "x2_star" in geom and colour is None:
        xs = geom["x2_star"]
        ax.plot(
            [0.0, 0.0],
            [0.0, xs],
            color=X2STAR_COLOUR,
            lw=4.0,
            alpha=0.55,
            zorder=4,
            solid_capstyle="butt",
        )
        ax.scatter([0.0], [xs], marker="_", s=260, color=X2STAR_COLOUR, lw=2.5, zorder=5)
        if leg is not None:
            leg.add(
                rf"impact velocities $0 \leq x_2 \leq x_2^*$ = {num(xs)} mm/s on $x_1 = 0$" + note,
                Line2D([], [], color=X2STAR_COLOUR, lw=4.0, alpha=0.7),
                rank=24,
            )
        if label_x2:
            ax.annotate(
                r"$x_2^*$",
                (0.0, xs),
                xytext=(-6, 0),
                textcoords="offset points",
                ha="right",
                va="center",
                color=X2STAR_COLOUR,
                fontsize=11,
                zorder=9,
            )


def _rgb(c) -> tuple[float, float, float]:
    from matplotlib.colors import to_rgb

    return to_rgb(c)


def draw_equilibria(ax, p, leg: Legend | None, *, colour=None, only_F: bool = False, s=1.0) -> None:
    """(x1_P, 0): position-loop equilibrium in contact; (x1_F, 0): force set-point (Fig. 6).

    Parameters
    ----------
    ax : Axes
        The phase axes.
    p : LoopParams
        The loop (its x1_P and x1_F, mm).
    leg : Legend or None
        Gets the entries (that of (x1_F, 0) only when ``colour`` is None).
    colour : colour or None
        Face colour of the (x1_F, 0) marker instead of that of q = 1.
    only_F : bool
        Draw (x1_F, 0) only.
    s : float
        Scale of the marker areas.
    """
    if not only_F:
        h = ax.scatter(
            [p.x1_P],
            [0.0],
            marker="s",
            s=55 * s,
            facecolor="white",
            edgecolor=Q_COLOURS[0],
            lw=1.8,
            zorder=8,
        )
        if leg is not None:
            leg.add(rf"$(x_1^P, 0)$ = ({num(p.x1_P)}, 0): position-control equilibrium", h, rank=14)
    h = ax.scatter(
        [p.x1_F],
        [0.0],
        marker="*",
        s=170 * s,
        facecolor=colour or Q_COLOURS[1],
        edgecolor="black",
        lw=0.7,
        zorder=8,
    )
    if leg is not None and colour is None:
        leg.add(rf"$(x_1^F, 0)$ = ({num(p.x1_F)}, 0): force set-point", h, rank=15)


# ---------------------------------------------------------------------------
# The phase plane of Fig. 7


def _phase_layers(
    ax, view: Box, runs, noise_free, p, d, geom, leg: Legend | None, *, detail: bool, colours=None
):
    """Everything of the Fig. 7 phase plane, drawn into ``ax`` for the given view.

    ``colours``: one colour per run (the noisy runs of a noise study), instead of one per mode q.
    """
    many = len(runs) > 1 or noise_free is not None
    every = runs + ([noise_free] if noise_free is not None else [])
    same = len({(tuple(r.x0), r.q0) for r in every}) == 1
    start = None if same else r"start $x^0$ of each run"
    draw_environment(ax, view, leg)
    avoid = taken = None
    if detail:  # the lines get their names here: away from every drawn path and mark
        curves = [g for k in ("ellipse",) if k in geom for g in [geom[k]]]
        if "vp" in geom:
            curves.append(geom["vp"][1])
        for gamma in (p.gamma1, p.gamma2):
            curves.append(np.column_stack(_gamma_line(p, gamma, view.x1 + abs(view.w))))
        curves.append(np.array([[0.0, view.y0], [0.0, view.y1]]))  # the surface
        marks = np.array([(p.x1_F, 0.0), (p.x1_P, 0.0)], dtype=float)
        fm = np.column_stack([(marks[:, 0] - view.x0) / view.w, (marks[:, 1] - view.y0) / view.h])
        avoid = np.vstack([path_points(every, view, curves=curves), np.repeat(fm, 20, axis=0)])
        taken = []
        if "x2_star" in geom:  # the x2* label, left of (0, x2*)
            W, H = axes_size_pt(ax)
            fx = (0.0 - view.x0) / view.w
            fy = (geom["x2_star"] - view.y0) / view.h
            taken.append((fx - (6 + 24) / W, fx - 6 / W, fy - 9 / H, fy + 9 / H))
            taken.append((fx - 9 / W, fx + 9 / W, fy - 3 / H, fy + 3 / H))  # its marker
    draw_gammas(
        ax, p, view, leg, label_lines=detail, law=(noise_free or runs[0]).law, avoid=avoid,
        taken=taken,
    )  # fmt: skip
    draw_design(ax, geom, d, leg, label_x2=detail)
    for i, r in enumerate(runs):
        c = None if colours is None else colours[i]
        draw_trajectory(
            ax, r, lw=1.3 if many else 1.9, alpha=(0.75 if c is not None else 0.6) if many else 1.0,
            leg=leg, colour=c,
        )  # fmt: skip
        draw_events(ax, r, leg, small=many, alpha=0.8 if many else 1.0, start_label=start)
    if noise_free is not None:  # behind the noisy runs, thinner: their switches stay visible
        draw_trajectory(ax, noise_free, ls=(0, (5, 2.5)), lw=1.5, alpha=0.9, leg=leg, zorder=2.5)
        draw_events(ax, noise_free, leg, start_label=start)
    draw_equilibria(ax, p, leg)
    ax.set_xlim(view.x0, view.x1)
    ax.set_ylim(view.y0, view.y1)


def fig7_phase(
    fig,
    spec,
    legend_spec,
    plan: Plan,
    runs,
    noise_free,
    p,
    design,
    geom,
    runs_label: str | None = None,
    run_colours=None,
    run_labels=None,
) -> None:
    """The Fig. 7 phase plane (with zoom) in ``spec`` and its legend in ``legend_spec``.

    Parameters
    ----------
    fig : Figure
        The figure.
    spec, legend_spec : SubplotSpec
        The grid cells of the phase plane (with its zoom) and of the legend.
    plan : Plan
        The views (:func:`~hybridforce.output.plots.layout.plan_views`).
    runs : list of SimulationResult
        The runs drawn, with dense samples; several are drawn thinner and transparent.
    noise_free : SimulationResult or None
        A noise-free run drawn dashed behind them (Fig. 9).
    p : LoopParams
        The loop whose switching lines and equilibria are drawn.
    design : Design or None
        The design (for the legend of its level set).
    geom : dict
        Its geometry (:func:`design_geometry`).
    runs_label : str or None
        The legend entry of the runs when there are several (default "N runs
        (solid, transparent)").
    run_colours : sequence of colours, optional
        One colour per run (each noisy run of a noise study its own), instead
        of the colours of q; the switches stay marked by their events.
    run_labels : sequence of str, optional
        With ``run_colours``: each run's legend entry (e.g. its sigma), instead
        of ``runs_label``.
    """
    ax, axz = phase_axes(fig, spec, plan)
    leg = Legend()

    def draw(a, view, main):
        _phase_layers(
            a,
            view,
            runs,
            noise_free,
            p,
            design,
            geom,
            leg if main else None,
            detail=not (main and plan.zoom),
            colours=run_colours,
        )

    fill_phase(ax, axz, plan, draw)
    if design is not None and not design.ok:
        ax.set_title("phase plane: the design FAILS its checks, nothing drawn is certified",
                     fontsize=11, color="#b3261e")  # fmt: skip
    else:
        ax.set_title("phase plane", fontsize=11)
    if noise_free is not None:
        leg.add(
            "noise-free run (dashed)", Line2D([], [], color="0.2", ls=(0, (5, 2.5)), lw=2.0), rank=3
        )
    if run_colours is not None and run_labels is not None:
        # each run's colour named in a legend of its own, inside the phase plane where it is emptiest
        handles = [Line2D([], [], color=c, lw=2.2) for c in run_colours]
        inner = ax.legend(
            handles, list(run_labels), loc="best", fontsize=8.5, framealpha=0.92,
            title=runs_label or "noisy runs", title_fontsize=8.5,
        )  # fmt: skip
        inner.set_zorder(20)
        leg.add(
            f"{plural(len(runs), 'noisy run')}: one colour each, named in the phase plane",
            Line2D([], [], color=run_colours[-1], lw=1.3, alpha=0.75),
            rank=4,
        )
    elif len(runs) > 1 or noise_free is not None:
        leg.add(
            runs_label or f"{plural(len(runs), 'run')} (solid, transparent)",
            Line2D([], [], color="0.2", lw=1.3, alpha=0.6),
            rank=4,
        )
    phase_legend(fig.add_subplot(legend_spec), leg, 3 if plan.panel else 2)
