"""Results -> matplotlib figures (Fig. 7, Fig. 8 and the Fig. 9 look).

This module only draws. It reads :class:`~hybridforce.simulation.driver.SimulationResult`
and :class:`~hybridforce.synthesis.design.Design` values and computes nothing beyond cheap
geometry: the level-set ellipse L_VF(r_max), the switching lines ell_gamma and
axis limits. It is imported only when a plot is asked for.

Figures are built with :class:`matplotlib.figure.Figure` directly, never through
``pyplot``: nothing is registered in pyplot's global figure list, no GUI backend
is touched (rendering is Agg, headless) and the caller owns the returned figure.

Units are the paper's: mm, mm/s, N, s.

References
----------
R. Carloni, R. G. Sanfelice, A. R. Teel, C. Melchiorri, "A Hybrid Control
Strategy for Robust Contact Detection and Force Regulation", Sections III-V
(the lines ell_gamma1, ell_gamma2 and the level set L_VF(r_max), Fig. 6) and
Section VII (Figs. 7-9).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from hybridforce.core.laws import LAWS

__all__ = [
    "level_set_ellipse",
    "lyapunov_ratio",
    "plot_noise",
    "plot_phase_portraits",
    "plot_simulation",
    "plot_sweep",
    "position_level_arc",
    "save_figure",
]

# q = 0 (kappa_P) and q = 1 (kappa_F): one colour each, everywhere.
Q_COLOURS = {0: "#1f5fa8", 1: "#d1342b"}
Q_LABELS = {0: r"$q = 0$: position control $\kappa_P$", 1: r"$q = 1$: force control $\kappa_F$"}
_GAMMA_STYLE = {
    1: dict(color="#7b3f9e", ls=(0, (6, 2, 1, 2)), lw=1.3),
    2: dict(color="#1a8a5a", ls=(0, (6, 2, 1, 2)), lw=1.3),
}
_ELLIPSE_COLOUR = "#e08a00"
_ENV_COLOUR = "#f1ead9"
_X2STAR_COLOUR = "#0b8a8a"
_VP_COLOUR = "#3f6fb5"
_MEAS_COLOUR = "0.55"
_LAW_NAMES = {name: cls.label for name, cls in LAWS.items()}
_CONTACT_NAMES = {
    "kelvin-voigt": "Kelvin-Voigt contact, eq. (5)",
    "unilateral": "unilateral contact",
    "hunt-crossley": "Hunt-Crossley contact",
}
_MAX_JUMP_LINES = 40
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


@dataclass(frozen=True)
class _Box:
    """An axis-aligned rectangle in the phase plane (mm, mm/s)."""

    x0: float
    x1: float
    y0: float
    y1: float

    @staticmethod
    def of(pts: np.ndarray) -> _Box | None:
        pts = np.asarray(pts, dtype=float).reshape(-1, 2)
        pts = pts[np.all(np.isfinite(pts), axis=1)]
        if len(pts) == 0:
            return None
        return _Box(
            float(pts[:, 0].min()),
            float(pts[:, 0].max()),
            float(pts[:, 1].min()),
            float(pts[:, 1].max()),
        )

    def union(self, other: _Box | None) -> _Box:
        if other is None:
            return self
        return _Box(
            min(self.x0, other.x0),
            max(self.x1, other.x1),
            min(self.y0, other.y0),
            max(self.y1, other.y1),
        )

    @property
    def w(self) -> float:
        return self.x1 - self.x0

    @property
    def h(self) -> float:
        return self.y1 - self.y0

    def padded(
        self, fx: float, fy: float | None = None, min_w: float = 1e-3, min_h: float = 1e-3
    ) -> _Box:
        fy = fx if fy is None else fy
        w, h = max(self.w, min_w), max(self.h, min_h)
        cx, cy = 0.5 * (self.x0 + self.x1), 0.5 * (self.y0 + self.y1)
        return _Box(
            cx - w * (0.5 + fx), cx + w * (0.5 + fx), cy - h * (0.5 + fy), cy + h * (0.5 + fy)
        )


def _union(boxes) -> _Box | None:
    out = None
    for b in boxes:
        if b is not None:
            out = b if out is None else out.union(b)
    return out


# ---------------------------------------------------------------------------
# Input checks and small helpers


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


def _check_dense(r, what: str) -> None:
    """Raise a clear ValueError when a result has no dense samples to draw."""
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


def _g(x: float, digits: int = 3) -> str:
    """A number with ``digits`` significant figures, without trailing noise."""
    return f"{x:.{digits}g}"


def _plural(n: int, word: str) -> str:
    if n == 1:
        return f"{n} {word}"
    return f"{n} {word}{'es' if word.endswith(('ch', 'sh', 's', 'x')) else 's'}"


def _x1_P(p) -> float:
    return p.k_p * p.x1_d / (p.k_p + p.k_c)


def _events(r, kind: str) -> np.ndarray:
    pts = [e.x for e in r.events if e.kind == kind]
    return np.array(pts, dtype=float).reshape(-1, 2)


def _design_geometry(d, p, *, position_level: bool = False) -> dict:
    """Ellipse points and the marks a design adds, or {} when there is none or it is degenerate.

    With ``position_level`` also the certified level set of V_P (key ``vp``:
    c_P and its arc in x1 <= 0), drawn by the Fig. 7 phase plane.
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

    Returns
    -------
    (float, ndarray) or None
        c_P (N mm) and the arc's points (mm, mm/s); None when no level is certified.
    """
    from hybridforce.synthesis.certify import position_level

    c = position_level(p, x2_star)
    if c is None:
        return None
    a1, a2 = math.sqrt(2.0 * c / p.k_p), math.sqrt(2.0 * c / p.mass)
    th0 = math.acos(min(1.0, max(-1.0, -p.x1_d / a1)))
    th = np.linspace(th0, 2.0 * math.pi - th0, n)
    pts = np.column_stack([p.x1_d + a1 * np.cos(th), a2 * np.sin(th)])
    pts[[0, -1], 0] = 0.0  # on the surface, not a rounding error beside it
    return c, pts


# ---------------------------------------------------------------------------
# Limits and the zoom inset


def _view_boxes(runs, params_list, geoms) -> tuple[_Box, _Box | None]:
    """The main view (whole trajectories and geometry) and the detail box near the surface.

    The detail box holds the design geometry (ellipse, equilibria, x2*) and the
    part of every trajectory with x1 >= 0, plus a sliver of x1 < 0 so the surface
    shows. It is None when there is nothing to zoom on.
    """
    traj = _union(_Box.of(r.arc.dense_x) for r in runs)
    starts = _Box.of(np.array([r.x0 for r in runs], dtype=float))
    pts = []
    for p in params_list:
        pts += [(p.x1_F, 0.0), (_x1_P(p), 0.0)]
    for g in geoms:
        if "x2_star" in g:
            pts.append((0.0, g["x2_star"]))
    marks = _Box.of(np.array(pts, dtype=float))
    ell = _union(_Box.of(g["ellipse"]) for g in geoms if "ellipse" in g)
    geom = _union([marks, ell])
    vp = _union(_Box.of(g["vp"][1]) for g in geoms if "vp" in g)  # in the main view, not the zoom
    contact_parts = []
    for r in runs:
        x = r.arc.dense_x
        contact_parts.append(_Box.of(x[x[:, 0] >= 0.0]))
    contact = _union(contact_parts)
    main = _union([traj, starts, geom, vp, _Box(0.0, 0.0, 0.0, 0.0)])
    main = main.padded(
        0.05,
        0.07,
        min_w=max(abs(main.x0), abs(main.x1), 1e-3) * 0.2,
        min_h=max(abs(main.y0), abs(main.y1), 1e-3) * 0.2,
    )
    if ell is None and contact is None:
        return main, None
    detail = _union([geom, contact])
    sliver = 0.12 * max(detail.x1, detail.w, 1e-9)
    detail = detail.union(_Box(-sliver, -sliver, 0.0, 0.0))
    detail = detail.padded(0.06, 0.07, min_w=1e-6, min_h=1e-6)
    return main, detail


def _needs_inset(main: _Box, detail: _Box | None) -> bool:
    """Zoom when the surface region would be squeezed below ~35 % of the main view."""
    if detail is None:
        return False
    return detail.w < 0.35 * main.w or detail.h < 0.35 * main.h


def _path_points(runs, main: _Box, per_run: int = 600, curves=()) -> np.ndarray:
    """Points spread evenly along every trajectory and curve, in axes fraction of ``main`` (geometry only)."""
    out = []
    for x in [r.arc.dense_x for r in runs] + [np.asarray(c, dtype=float) for c in curves]:
        x = x[np.all(np.isfinite(x), axis=1)]
        f = np.column_stack([(x[:, 0] - main.x0) / main.w, (x[:, 1] - main.y0) / main.h])
        if len(f) > 1:
            s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(f, axis=0).T))])
            if s[-1] > 0:
                u = np.linspace(0.0, s[-1], per_run)
                f = np.column_stack([np.interp(u, s, f[:, 0]), np.interp(u, s, f[:, 1])])
        out.append(f)
    for r in runs:
        marks = np.array([r.x0, *[e.x for e in r.events]], dtype=float).reshape(-1, 2)
        fm = np.column_stack([(marks[:, 0] - main.x0) / main.w, (marks[:, 1] - main.y0) / main.h])
        out.append(np.repeat(fm, 20, axis=0))
    return np.vstack(out) if out else np.empty((0, 2))


def _place_zoom(
    main: _Box, detail: _Box, runs, tolerance: float = 0.01, curves=()
) -> list[float] | None:
    """Where an inset hides (almost) nothing: [x, y, w, h] in axes fraction, or None.

    Candidate rectangles leave room for the inset's tick labels inside the
    main axes. A candidate is scored by the share of trajectory length (and
    event markers) it would cover and by its overlap with the zoomed region;
    None means no place is free enough and the zoom gets its own panel.
    """
    pts = _path_points(runs, main, curves=curves)
    zx0, zx1 = (detail.x0 - main.x0) / main.w, (detail.x1 - main.x0) / main.w
    zy0, zy1 = (detail.y0 - main.y0) / main.h, (detail.y1 - main.y0) / main.h
    m = 0.025  # clearance around the inset, and room for its tick labels (0.06 left, 0.07 below)
    for size in (0.46, 0.4):
        scored = []
        for i, cx in enumerate(np.linspace(0.075, 0.985 - size, 4)):
            for k, cy in enumerate(np.linspace(0.085, 0.985 - size, 4)):
                x0, x1, y0, y1 = cx - 0.06 - m, cx + size + m, cy - 0.07 - m, cy + size + m
                inside = (pts[:, 0] > x0) & (pts[:, 0] < x1) & (pts[:, 1] > y0) & (pts[:, 1] < y1)
                ox = max(0.0, min(x1, zx1) - max(x0, zx0))
                oy = max(0.0, min(y1, zy1) - max(y0, zy0))
                score = (float(inside.mean()) if len(pts) else 0.0) + 10.0 * ox * oy / (size * size)
                scored.append((score, i + k, [float(cx), float(cy), size, size]))
        score, _, rect = min(scored, key=lambda s: s[:2])
        if score <= tolerance:
            return rect
    return None


def _indicate(ax, axz, detail: _Box, inset: bool) -> None:
    """Outline the zoomed region in ``ax``; connect it to an inset, not to a side panel."""
    if inset:
        ax.indicate_inset_zoom(axz, edgecolor="0.3", alpha=0.8)
    else:
        ax.indicate_inset([detail.x0, detail.y0, detail.w, detail.h], edgecolor="0.3", alpha=0.8)


# ---------------------------------------------------------------------------
# Drawing pieces


class _Legend:
    """Legend entries collected once per label, sorted by a rank (trajectory first, geometry last)."""

    def __init__(self):
        self._items: dict[str, tuple[int, int, object]] = {}

    def add(self, label: str, handle, rank: int = 50) -> None:
        if label not in self._items:
            self._items[label] = (rank, len(self._items), handle)

    def _sorted(self):
        return sorted(self._items.items(), key=lambda kv: kv[1][:2])

    @property
    def handles(self) -> list:
        return [v[2] for _, v in self._sorted()]

    @property
    def labels(self) -> list[str]:
        return [k for k, _ in self._sorted()]


def _q_mask(q: np.ndarray, qq: int) -> np.ndarray:
    """Samples drawn in the colour of ``qq``: where q == qq, plus the first sample after each such run.

    The extra sample joins a segment to the next one, so sampled runs (one
    sample per switch) draw without gaps; exact arcs repeat the jump point, so
    for them it adds nothing visible.
    """
    m = q == qq
    m[1:] |= m[:-1]
    return m


def _draw_trajectory(
    ax, r, *, ls="-", lw=1.8, alpha=1.0, leg: _Legend | None = None, colour=None, zorder=3
):
    """One trajectory in the phase plane, coloured by q unless ``colour`` is given."""
    x, q = r.arc.dense_x, r.arc.dense_q
    if colour is not None:
        (h,) = ax.plot(x[:, 0], x[:, 1], color=colour, ls=ls, lw=lw, alpha=alpha, zorder=zorder)
        return h
    for qq in (0, 1):
        m = _q_mask(q, qq)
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


def _draw_events(
    ax,
    r,
    leg: _Legend | None,
    *,
    small: bool = False,
    colour=None,
    alpha=1.0,
    start_label: str | None = None,
):
    """Jump, contact and release markers, and the start x0."""
    s = 0.7 if small else 1.0
    c = _events(r, "contact")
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
    rl = _events(r, "release")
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
    jp = _events(r, "jump")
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
            start_label or rf"start $x^0$ = ({_g(r.x0[0])}, {_g(r.x0[1])}), $q^0$ = {r.q0}",
            h,
            rank=10,
        )


def _draw_environment(ax, view: _Box, leg: _Legend | None):
    """Shade x1 >= 0 and draw the surface x1 = 0."""
    ax.axvspan(0.0, max(view.x1, 0.0) + abs(view.w), color=_ENV_COLOUR, zorder=0, lw=0)
    ax.axvline(0.0, color="black", lw=1.1, zorder=1)
    ax.axhline(0.0, color="0.6", lw=0.6, zorder=1)
    if leg is not None:
        leg.add(
            r"work environment $x_1 \geq 0$, surface $x_1 = 0$",
            Patch(facecolor=_ENV_COLOUR, edgecolor="black", lw=1.0),
            rank=20,
        )


def _gamma_line(p, gamma: float, x_hi: float) -> tuple[np.ndarray, np.ndarray]:
    """ell_gamma: x2 = -(k_c/b_c) x1 + gamma/b_c for 0 <= x1 <= x_hi (f_c = 0 for x1 < 0)."""
    x = np.array([0.0, max(x_hi, 0.0)])
    return x, (gamma - p.k_c * x) / p.b_c


def _unused_gammas(law: str) -> set[int]:
    """Which thresholds a law ignores: the disc. law switches on x1 = 0, the threshold law on gamma2 only."""
    return {1, 2} - set(LAWS[law].thresholds) if law in LAWS else set()


def _draw_gammas(
    ax,
    p,
    view: _Box,
    leg: _Legend | None,
    *,
    label_lines: bool,
    which=(1, 2),
    colour=None,
    lw=None,
    zorder=2,
    law: str = "hybrid",
    avoid=None,
    taken=None,
):
    """The switching lines ell_gamma1 and ell_gamma2, drawn for x1 >= 0 only.

    With ``label_lines`` each line gets its name beside it, placed away from
    the points ``avoid`` and the label boxes ``taken`` (:func:`_label_line`).
    """
    unused = _unused_gammas(law)
    for i in which:
        gamma = p.gamma1 if i == 1 else p.gamma2
        st = dict(_GAMMA_STYLE[i])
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
                rf"$\ell_{{\gamma_{i}}}$: $f_c = \gamma_{i}$ = {_g(gamma)} N{note}",
                Line2D([], [], **st),
                rank=20 + i,
            )
        if label_lines:
            _label_line(
                ax, p, gamma, view, rf"$\ell_{{\gamma_{i}}}$", st["color"], avoid=avoid, taken=taken
            )


def _axes_size_pt(ax) -> tuple[float, float]:
    """Width and height of ``ax`` in points, before drawing (an inset's from its locator)."""
    fig = ax.get_figure()
    loc = ax.get_axes_locator()
    bb = loc(ax, None) if loc is not None else ax.get_position()
    return (
        max(bb.width * fig.get_figwidth() * 72.0, 1.0),
        max(bb.height * fig.get_figheight() * 72.0, 1.0),
    )


def _label_line(
    ax, p, gamma, view: _Box, text: str, colour, *, avoid=None, taken=None, fontsize=11
):
    """Write ``text`` beside ell_gamma where its box covers the fewest drawn points.

    Candidates lie along the visible part of the line, on either side of it;
    a candidate is scored by the points of ``avoid`` (trajectories, curves and
    markers in axes fraction of ``view``, :func:`_path_points`) under its box
    and by its overlap with the boxes in ``taken`` (labels already placed,
    appended to). Ties go to the highest place. Nothing is written when the
    line is not in the view.
    """
    W, H = _axes_size_pt(ax)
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


def _draw_design(
    ax, geom: dict, d, leg: _Legend | None, *, colour=None, label_x2: bool = False, lw=1.8
):
    """L_VF(r_max) and the impact-velocity bound x2* on x1 = 0."""
    if "ellipse" in geom:
        e = geom["ellipse"]
        c = colour or _ELLIPSE_COLOUR
        if colour is None:
            ax.fill(e[:, 0], e[:, 1], color=c, alpha=0.13, zorder=1, lw=0)
        ax.plot(e[:, 0], e[:, 1], color=c, lw=lw, zorder=2, ls="-" if colour is None else ":")
        if leg is not None and colour is None:
            leg.add(
                rf"level set $L_{{V_F}}(r_{{\max}})$, $r_{{\max}}$ = {_g(d.r_max)}",
                Patch(facecolor=(*_rgb(c), 0.13), edgecolor=c, lw=1.8),
                rank=23,
            )
    if "vp" in geom and colour is None:
        c_P, arc = geom["vp"]
        ax.fill(arc[:, 0], arc[:, 1], color=_VP_COLOUR, alpha=0.09, zorder=1, lw=0)
        ax.plot(arc[:, 0], arc[:, 1], color=_VP_COLOUR, lw=1.4, ls=(0, (4, 1.5)), zorder=2)
        if leg is not None:
            m = "" if d is None or d.mass == 1.0 else "m "
            leg.add(
                rf"level set $V_P \leq c_P$ = {_g(c_P)} in $x_1 < 0$: inside $K_0$, impact $\leq x_2^*$"
                "\n"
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
            color=_X2STAR_COLOUR,
            lw=4.0,
            alpha=0.55,
            zorder=4,
            solid_capstyle="butt",
        )
        ax.scatter([0.0], [xs], marker="_", s=260, color=_X2STAR_COLOUR, lw=2.5, zorder=5)
        if leg is not None:
            leg.add(
                rf"impact velocities $0 \leq x_2 \leq x_2^*$ = {_g(xs)} mm/s on $x_1 = 0$",
                Line2D([], [], color=_X2STAR_COLOUR, lw=4.0, alpha=0.7),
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
                color=_X2STAR_COLOUR,
                fontsize=11,
                zorder=9,
            )


def _rgb(c) -> tuple[float, float, float]:
    from matplotlib.colors import to_rgb

    return to_rgb(c)


def _draw_equilibria(ax, p, leg: _Legend | None, *, colour=None, only_F: bool = False, s=1.0):
    """(x1_P, 0): position-loop equilibrium in contact; (x1_F, 0): force set-point (Fig. 6)."""
    if not only_F:
        h = ax.scatter(
            [_x1_P(p)],
            [0.0],
            marker="s",
            s=55 * s,
            facecolor="white",
            edgecolor=Q_COLOURS[0],
            lw=1.8,
            zorder=8,
        )
        if leg is not None:
            leg.add(
                rf"$(x_1^P, 0)$ = ({_g(_x1_P(p))}, 0): position-control equilibrium", h, rank=14
            )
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
        leg.add(rf"$(x_1^F, 0)$ = ({_g(p.x1_F)}, 0): force set-point", h, rank=15)


def _phase_layers(
    ax, view: _Box, runs, noise_free, p, d, geom, leg: _Legend | None, *, detail: bool
):
    """Everything of the Fig. 7 phase plane, drawn into ``ax`` for the given view."""
    many = len(runs) > 1 or noise_free is not None
    every = runs + ([noise_free] if noise_free is not None else [])
    same = len({(tuple(r.x0), r.q0) for r in every}) == 1
    start = None if same else r"start $x^0$ of each run"
    _draw_environment(ax, view, leg)
    avoid = taken = None
    if detail:  # the lines get their names here: away from every drawn path and mark
        curves = [g for k in ("ellipse",) if k in geom for g in [geom[k]]]
        if "vp" in geom:
            curves.append(geom["vp"][1])
        for gamma in (p.gamma1, p.gamma2):
            curves.append(np.column_stack(_gamma_line(p, gamma, view.x1 + abs(view.w))))
        curves.append(np.array([[0.0, view.y0], [0.0, view.y1]]))  # the surface
        marks = np.array([(p.x1_F, 0.0), (_x1_P(p), 0.0)], dtype=float)
        fm = np.column_stack([(marks[:, 0] - view.x0) / view.w, (marks[:, 1] - view.y0) / view.h])
        avoid = np.vstack([_path_points(every, view, curves=curves), np.repeat(fm, 20, axis=0)])
        taken = []
        if "x2_star" in geom:  # the x2* label, left of (0, x2*)
            W, H = _axes_size_pt(ax)
            fx = (0.0 - view.x0) / view.w
            fy = (geom["x2_star"] - view.y0) / view.h
            taken.append((fx - (6 + 24) / W, fx - 6 / W, fy - 9 / H, fy + 9 / H))
            taken.append((fx - 9 / W, fx + 9 / W, fy - 3 / H, fy + 3 / H))  # its marker
    _draw_gammas(
        ax, p, view, leg, label_lines=detail, law=(noise_free or runs[0]).law, avoid=avoid,
        taken=taken,
    )  # fmt: skip
    _draw_design(ax, geom, d, leg, label_x2=detail)
    for r in runs:
        _draw_trajectory(ax, r, lw=1.3 if many else 1.9, alpha=0.6 if many else 1.0, leg=leg)
        _draw_events(ax, r, leg, small=many, alpha=0.8 if many else 1.0, start_label=start)
    if noise_free is not None:  # behind the noisy runs, thinner: their switches stay visible
        _draw_trajectory(ax, noise_free, ls=(0, (5, 2.5)), lw=1.5, alpha=0.9, leg=leg, zorder=2.5)
        _draw_events(ax, noise_free, leg, start_label=start)
    _draw_equilibria(ax, p, leg)
    ax.set_xlim(view.x0, view.x1)
    ax.set_ylim(view.y0, view.y1)


# ---------------------------------------------------------------------------
# Time plots


def _time_trace(ax, t, y, q, *, ls="-", lw=1.5, alpha=1.0, colour=None, zorder=2.0):
    if colour is not None:
        ax.plot(t, y, color=colour, ls=ls, lw=lw, alpha=alpha, zorder=zorder)
        return
    for qq in (0, 1):
        m = _q_mask(q, qq)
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
    from hybridforce.core.laws import switching_law
    from hybridforce.simulation.engine import control_input

    p = r.params
    try:
        ctrl = switching_law(r.law, p).controllers()
    except (KeyError, ValueError):
        from hybridforce.core.model import kappa_F, kappa_P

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


def _right_labels(ax, items: list[tuple[float, str, str]], fontsize: float = 9.5):
    """Labels of horizontal reference lines in the right margin, each beside its line.

    Lines closer than a label's height share one label (their names joined,
    top first), so no label is pushed away from its line; labels stay within
    the axes' height. Call after the limits are final.
    """
    if not items:
        return
    lo, hi = ax.get_ylim()
    log = ax.get_yscale() == "log"

    def frac(y: float) -> float:
        if log:
            a, b, v = math.log10(lo), math.log10(hi), math.log10(max(y, 1e-300))
        else:
            a, b, v = lo, hi, y
        return (v - a) / (b - a) if b > a else 0.5

    h = 1.15 * fontsize / _axes_size_pt(ax)[1]  # a label's height, in axes fraction
    groups: list[list[tuple[float, str, str]]] = []
    for f, text, c in sorted((frac(y), text, c) for y, text, c in items):
        if groups and f - groups[-1][-1][0] < h:
            groups[-1].append((f, text, c))
        else:
            groups.append([(f, text, c)])
    placed: list[float] = []
    for g in groups:
        f = float(np.mean([m[0] for m in g]))
        f = min(max(f, 0.5 * h), 1.0 - 0.5 * h)
        if placed:
            f = max(f, placed[-1] + h)
        placed.append(f)
    for f, g in zip(placed, groups):
        colours = {c for _, _, c in g}
        ax.annotate(
            ", ".join(text for _, text, _ in reversed(g)),
            (1.0, f),
            xycoords="axes fraction",
            xytext=(5, 0),
            textcoords="offset points",
            ha="left",
            va="center",
            fontsize=fontsize,
            color=g[0][2] if len(colours) == 1 else "0.2",
            annotation_clip=False,
        )


def _time_window(runs, noise_free=None) -> tuple[float, float, str]:
    """The t range to show: the whole run, or every event and the settling when they come early.

    The window holds every jump, contact and release of every run and the
    time after which f_c stays within 2 % of f_c^d (of the noise-free run when
    there is one: a noisy force leaves the band again and again); it is the
    whole run when that force never settles.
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
        f"; shown to {_g(show)} s of {_g(t_end)} s: {switches}the {whose} within 2 % of $f_c^d$ after {_g(settled)} s",
    )


def _switch_burst(every, t_lo: float, t_hi: float) -> tuple[float, float] | None:
    """A short interval holding every switch shown, when they are too close to read in the window.

    Three or more switches (all runs together) within 8 % of the window get a
    zoom of their own; None otherwise.
    """
    ts = sorted(e.t for r in every for e in r.events if e.kind == "jump" and t_lo <= e.t <= t_hi)
    if len(ts) < 3:
        return None
    span, width = ts[-1] - ts[0], t_hi - t_lo
    if not (0.0 < span < 0.08 * width):
        return None
    pad = max(0.3 * span, 0.002 * width)
    return ts[0] - pad, ts[-1] + pad


def _time_panels(design, geom) -> list[str]:
    """The time plots of Fig. 7, top to bottom (V_F / r_max only with a design's level set)."""
    vf = design is not None and "ellipse" in geom
    return ["x1", "x2", "f_c", "u"] + (["V_F"] if vf else []) + ["q"]


def _draw_time(axes: dict, runs, noise_free, p, d, f_c_max, zoom_ax=None, burst=None):
    """x1, x2, f_c, u, V_F / r_max and q against t (s), sharing the t axis, and the switch zoom."""
    ax1, ax2, axf, axu, axq = (axes[k] for k in ("x1", "x2", "f_c", "u", "q"))
    axv = axes.get("V_F")
    many = len(runs) > 1 or noise_free is not None
    # (run, ls, lw, alpha, zorder, q colour): the noise-free run behind and lighter,
    # so the noisy runs (and their switches) stay visible on top of it
    styles = [(r, "-", 1.2 if many else 1.6, 0.7 if many else 1.0, 3.0, "0.1") for r in runs]
    if noise_free is not None:
        styles.insert(0, (noise_free, (0, (5, 2.5)), 1.0, 0.9, 2.0, "0.62"))
    t_start, t_show, note = _time_window(runs, noise_free)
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
    unused = _unused_gammas((noise_free or runs[0]).law)
    for i, gamma in ((1, p.gamma1), (2, p.gamma2)):
        axf.axhline(
            gamma,
            color=_GAMMA_STYLE[i]["color"],
            ls=":",
            lw=1.4,
            alpha=0.45 if i in unused else 1.0,
        )
    if f_c_max is not None:
        axf.axhline(f_c_max, color="#b00000", ls="-.", lw=1.2)
    x2s = None if d is None else d.x2_star
    if x2s is not None and math.isfinite(x2s):
        ax2.axhline(x2s, color=_X2STAR_COLOUR, ls=":", lw=1.2)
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
        axv.axhline(1.0, color=_ELLIPSE_COLOUR, ls="--", lw=1.2, zorder=1)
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
            + f"\n{_plural(n, 'switch')}{whose}"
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
    _right_labels(ax1, [(0.0, "surface", "black"), (p.x1_F, r"$x_1^F$", "0.35")])
    items = [
        (p.f_c_d, r"$f_c^d$", "0.2"),
        (p.gamma1, r"$\gamma_1$", _GAMMA_STYLE[1]["color"]),
        (p.gamma2, r"$\gamma_2$", _GAMMA_STYLE[2]["color"]),
    ]
    if f_c_max is not None:
        items.append((f_c_max, r"$\hat f_c$", "#b00000"))
    _right_labels(axf, items)
    if x2s is not None and math.isfinite(x2s):
        _right_labels(ax2, [(x2s, r"$x_2^*$", _X2STAR_COLOUR)])
    if u_lines:
        _right_labels(axu, u_lines)
    if axv is not None:
        _right_labels(axv, [(1.0, r"$V_F = r_{\max}$", _ELLIPSE_COLOUR)])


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
    from hybridforce.synthesis.certify import lyapunov_value

    x = np.asarray(x, dtype=float).reshape(-1, 2)
    return np.asarray(lyapunov_value(d.P_f, d.x1_F, x[:, 0], x[:, 1]), dtype=float) / d.r_max


# ---------------------------------------------------------------------------
# Titles


def _header(r) -> str:
    p = r.params
    law = _LAW_NAMES.get(r.law, r.law)
    contact = _CONTACT_NAMES.get(r.contact, r.contact)
    if r.method == "sampled":  # the robot's loop: its rate (and mass) belong in the title
        contact += ", " + r.message.split(";")[0]
        if p.mass != 1.0:
            contact += f", m = {_g(p.mass * 1e3, 4)} kg"
    elif p.mass != 1.0:
        contact += f", m = {_g(p.mass * 1e3, 4)} kg"
    return (
        f"{law}, {contact}:  $k_c$ = {_g(p.k_c, 4)} N/mm, $b_c$ = {_g(p.b_c, 4)} N s/mm, $f_c^d$ = {_g(p.f_c_d, 4)} N,  "
        f"$k_f$ = {_g(p.k_f, 4)}, $\\gamma_1$ = {_g(p.gamma1)} N, $\\gamma_2$ = {_g(p.gamma2)} N, $x_1^d$ = {_g(p.x1_d)} mm"
    )


def _verdict(r, d=None, short: bool = False) -> str:
    """What happened, in words: bounces, jumps, impact velocity, settling."""
    m = r.metrics
    parts = [
        "no bounce" if not m.bounced else f"bounced {_plural(m.bounces, 'time')}",
        _plural(m.jumps, "jump"),
    ]
    if m.impact_velocity is None:
        parts.append("no impact")
    else:
        s = f"impact {_g(m.impact_velocity)} mm/s"
        if d is not None and d.x2_star is not None and math.isfinite(d.x2_star):
            s += (
                r" $\leq$ " if m.impact_velocity <= d.x2_star else " > "
            ) + rf"$x_2^*$ = {_g(d.x2_star)}"
        parts.append(s)
    if not short:
        parts.append(
            f"settled (2 %) at {_g(m.settling_time)} s"
            if m.settling_time is not None
            else "force not settled"
        )
        if m.exceeds_f_c_max:
            parts.append(rf"peak $f_c$ {_g(m.peak_force)} N > $\hat f_c$")
        if m.termination not in ("t_max", "settled"):
            parts.append(r.message)
    return ", ".join(parts)


def _many_verdict(runs) -> str:
    """The outcome of several runs in a line."""
    n = len(runs)
    nb = sum(1 for r in runs if r.metrics.bounced)
    js = [r.metrics.jumps for r in runs]
    jr = f"{min(js)}" if min(js) == max(js) else f"{min(js)}-{max(js)}"
    what = _plural(n, "run")
    if n == 1:
        return f"{what}: {_verdict(runs[0], short=True)}"
    return f"{what}: {nb} bounced, jumps {jr}"


# ---------------------------------------------------------------------------
# Saving


def save_figure(fig: Figure, path: str | os.PathLike[str], *, dpi: int = 110) -> None:
    """Save ``fig`` atomically: a temporary file in the same directory, then :func:`os.replace`.

    The format follows the file's extension (PNG when it has none). A reader
    sees the old file or the new one, never half of one; on any failure the
    temporary file is removed and an existing ``path`` is left as it was. An
    existing file keeps its permission bits; a new one gets ``0o666 & ~umask``.

    Parameters
    ----------
    fig : Figure
        The figure.
    path : str or os.PathLike
        Target file.
    dpi : int
        Resolution.
    """
    import io

    from hybridforce.io import write_bytes_atomic

    ext = os.path.splitext(os.fspath(path))[1].lstrip(".").lower() or "png"
    buf = io.BytesIO()
    fig.savefig(buf, format=ext, dpi=dpi)
    write_bytes_atomic(path, buf.getvalue())


# ---------------------------------------------------------------------------
# The phase-plane block shared by the figures


@dataclass(frozen=True)
class _Plan:
    """Views of one phase plane: main, detail, and how the detail is shown (inset, side panel or not at all)."""

    main: _Box
    detail: _Box | None
    rect: list[float] | None
    panel: bool

    @property
    def zoom(self) -> bool:
        return self.rect is not None or self.panel


def _plan(runs, params_list, geoms, *, per_run: bool = False) -> _Plan:
    """Choose the views; with ``per_run`` (several designs) the zoom covers the runs that are small in the main view."""
    main, detail = _view_boxes(runs, params_list, geoms)
    if per_run and len(runs) > 1:
        own = [_view_boxes([r], [p], [g])[1] for r, p, g in zip(runs, params_list, geoms)]
        detail = _union(b for b in own if b is not None and _needs_inset(main, b))
    if not _needs_inset(main, detail):
        return _Plan(main, detail, None, False)
    rect = _place_zoom(main, detail, runs, curves=[g["ellipse"] for g in geoms if "ellipse" in g])
    return _Plan(main, detail, rect, rect is None)


def _phase_axes(fig, spec, plan: _Plan):
    """The main phase axes in ``spec`` and, when zooming, the inset or a side panel."""
    if plan.panel:
        sub = spec.subgridspec(1, 2, width_ratios=[1.2, 0.85], wspace=0.17)
        ax, axz = fig.add_subplot(sub[0], label="phase"), fig.add_subplot(sub[1], label="zoom")
        axz.set_title("zoom near the surface", fontsize=11)
        axz.set_xlabel(r"$x_1$ (mm)")
        axz.set_ylabel(r"$x_2$ (mm/s)")
        return ax, axz
    ax = fig.add_subplot(spec, label="phase")
    if plan.rect is None:
        return ax, None
    axz = ax.inset_axes(plan.rect, zorder=20, label="zoom")  # above every artist of the main axes
    axz.tick_params(labelsize=8)
    axz.set_title("zoom near the surface", fontsize=9, pad=3)
    return ax, axz


def _fill_phase(ax, axz, plan: _Plan, draw) -> None:
    """Call ``draw(axes, view, main)`` for the main view and the zoom, then outline the zoomed region."""
    draw(ax, plan.main, True)
    if axz is not None:
        draw(axz, plan.detail, False)
        _indicate(ax, axz, plan.detail, plan.rect is not None)
    ax.set_xlabel(r"$x_1$: position (mm)")
    ax.set_ylabel(r"$x_2$: velocity (mm/s)")


def _phase_legend(lax, leg: _Legend, ncol: int, fontsize: float = 9) -> None:
    lax.set_label("legend")
    lax.axis("off")
    lax.legend(
        leg.handles,
        leg.labels,
        loc="upper center",
        ncol=ncol,
        fontsize=fontsize,
        frameon=False,
        borderaxespad=0.0,
        columnspacing=1.5,
        handlelength=2.2,
    )


def _fig7_phase(
    fig,
    spec,
    legend_spec,
    plan: _Plan,
    runs,
    noise_free,
    p,
    design,
    geom,
    runs_label: str | None = None,
) -> None:
    """The Fig. 7 phase plane (with zoom) in ``spec`` and its legend in ``legend_spec``."""
    ax, axz = _phase_axes(fig, spec, plan)
    leg = _Legend()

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
        )

    _fill_phase(ax, axz, plan, draw)
    ax.set_title("phase plane", fontsize=11)
    if noise_free is not None:
        leg.add(
            "noise-free run (dashed)", Line2D([], [], color="0.2", ls=(0, (5, 2.5)), lw=2.0), rank=3
        )
    if len(runs) > 1 or noise_free is not None:
        leg.add(
            runs_label or f"{_plural(len(runs), 'run')} (solid, transparent)",
            Line2D([], [], color="0.2", lw=1.3, alpha=0.6),
            rank=4,
        )
    _phase_legend(fig.add_subplot(legend_spec), leg, 3 if plan.panel else 2)


def _check_runs(runs, noise_free) -> None:
    for i, r in enumerate(runs):
        _check_dense(r, "result" if len(runs) == 1 else f"result[{i}]")
    if noise_free is not None:
        _check_dense(noise_free, "noise_free")


# ---------------------------------------------------------------------------
# Public figures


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
    (:func:`position_level_arc`; none with an actuator limit, and the legend
    says so). When the region near the surface would be too small to read, a
    zoom shows it: an inset where it hides no data, else a panel beside.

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
    geom = _design_geometry(design, p, position_level=True)
    every = runs + ([noise_free] if noise_free is not None else [])
    plan = _plan(every, [p], [geom])
    names = _time_panels(design, geom)
    t_start, t_show, _ = _time_window(runs, noise_free)
    burst = _switch_burst(every, t_start, t_show if t_show > t_start else t_start + 1.0)

    height = 11.6 + (1.25 if burst else 0.0)
    width = 20.5 if plan.panel else 15.5
    fig = Figure(figsize=(width, height))
    sampled_noisy = noise_free is not None and any(r.method == "sampled" for r in runs)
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
    _fig7_phase(fig, left[0], left[1], plan, runs, noise_free, p, design, geom)
    taxes = {names[0]: fig.add_subplot(right[0], label=f"time:{names[0]}")}
    for i, n in enumerate(names[1:], start=1):
        taxes[n] = fig.add_subplot(right[i], sharex=taxes[names[0]], label=f"time:{n}")
    _draw_time(taxes, runs, noise_free, p, design, r0.f_c_max, zoom_ax=zoom_ax, burst=burst)
    taxes[names[0]].set_title(r"time plots (colour: $q$)", fontsize=11)

    head = title if title is not None else _header(r0)
    if noise_free is not None:
        # a sampled run says how it was sampled and its noise (its message, before the "; ")
        notes = {r.message.split(";")[0] for r in runs if r.method == "sampled"}
        note = notes.pop() if len(notes) == 1 and all(r.method == "sampled" for r in runs) else None
        verdict = f"noise-free: {_verdict(noise_free, design)}  |  {_many_verdict(runs)}"
        if note:
            verdict += f"\n{'the noisy run' if len(runs) == 1 else 'the noisy runs'}: {note}"
    elif len(runs) > 1:
        verdict = _many_verdict(runs)
    else:
        verdict = _verdict(runs[0], design)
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
        _check_dense(r, f"result {k!r}")
    designs = dict(designs or {})
    labels = list(results_by_label)
    runs = [results_by_label[k] for k in labels]
    geoms = [_design_geometry(designs.get(k), r.params) for k, r in zip(labels, runs)]
    geoms = [{k: v for k, v in g.items() if k == "ellipse"} for g in geoms]
    plan = _plan(runs, [r.params for r in runs], geoms, per_run=True)
    from matplotlib import colormaps

    cmap = colormaps["tab10"]
    colours = [cmap(i % 10) for i in range(len(runs))]

    fig = Figure(figsize=(17.0 if plan.panel else 11.0, 9.6))
    gs = fig.add_gridspec(
        2, 1, height_ratios=[4.4, 1.0], left=0.07, right=0.98, top=0.93, bottom=0.045, hspace=0.14
    )
    ax, axz = _phase_axes(fig, gs[0], plan)
    leg = _Legend()

    def draw(a, view: _Box, main: bool):
        _draw_environment(a, view, None)
        for lab, r, g, c in zip(labels, runs, geoms, colours):
            _draw_gammas(a, r.params, view, None, label_lines=False, which=(2,), colour=c, lw=1.1)
            _draw_design(a, g, designs.get(lab), None, colour=c, lw=1.3)
            h = _draw_trajectory(a, r, colour=c, lw=1.8)
            _draw_events(a, r, None, small=True, colour=c)
            _draw_equilibria(a, r.params, None, colour=c, only_F=True)
            if main:
                leg.add(f"{lab}: {_verdict(r, designs.get(lab), short=True)}", h, rank=0)
        a.set_xlim(view.x0, view.x1)
        a.set_ylim(view.y0, view.y1)

    _fill_phase(ax, axz, plan, draw)
    leg.add(
        r"work environment $x_1 \geq 0$, surface $x_1 = 0$",
        Patch(facecolor=_ENV_COLOUR, edgecolor="black", lw=1.0),
        rank=60,
    )
    leg.add(
        r"$\ell_{\gamma_2}$ of each run ($x_1 \geq 0$), dash-dot",
        Line2D([], [], color="0.3", ls=_GAMMA_STYLE[2]["ls"], lw=1.1),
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
    if any(len(_events(r, "contact")) for r in runs):
        leg.add(
            "contact ($x_1$ reaches 0)",
            Line2D([], [], marker="^", ls="", ms=8, mfc="white", mec="black"),
        )
    _phase_legend(fig.add_subplot(gs[1]), leg, 2, fontsize=9.5)
    fig.suptitle(
        title if title is not None else "phase portraits (Fig. 8): one trajectory per run",
        fontsize=12,
    )
    if path is not None:
        save_figure(fig, path)
    return fig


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
        title = rf"Fig. 8: $\mathcal{{H}}_{{cl}}$ for {n} {'stiffness' if n == 1 else 'stiffnesses'}, each from a start its design certifies"
    top = plot_phase_portraits(results, designs, title=title)
    bottom = plot_frontiers(rows)
    if path is not None:
        _save_stacked([top, bottom], path)
    return top


def plot_frontiers(rows) -> Figure:
    """Table I's last columns against k_c (log axes): distance |x1^0| of each frontier (mm).

    H_cl certified and simulated, disc. simulated, with the paper's printed
    (H_cl) and (disc.) columns as open markers where the row has them.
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

        ax.set_xticks(kc, [_g(float(k)) for k in kc])
        ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel(r"contact stiffness $k_c$ (N/mm)")
    ax.set_ylabel(r"farthest no-bounce start $|x_1^0|$ (mm)")
    ax.set_title(
        "Table I, last columns: no-bounce frontiers against stiffness (starts from rest, q0 = 0)"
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
        return rf"$\sigma$ = {', '.join(_g(float(s)) for s, r in zip(sigmas, traces) if r in rs)} N"

    parts = [f"{_plural(n, 'noisy run')}" + (f" ({at(traces)})" if named else "")]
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
            speed = f"{_g(top)} mm/s" if len(fast) == 1 else f"up to {_g(top)} mm/s"
            parts.append(
                r"impact above $x_2^*$ "
                + (f"at {at(fast)}" if named else f"in {len(fast)} of {n}")
                + f" ({speed})"
            )
    return "; ".join(parts)


def plot_noise(
    results, traces, clean, design=None, path=None, title: str | None = None, sigmas=None
) -> Figure:
    """Fig. 9 and the Monte Carlo summary: noisy runs (solid) over the noise-free one (dashed).

    Left: the phase plane of :func:`plot_simulation` with the noisy ``traces``
    drawn solid and transparent and ``clean`` dashed. Right, against the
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
    _check_dense(clean, "clean")
    for i, r in enumerate(traces):
        _check_dense(r, f"traces[{i}]")
    runs = traces if traces else [clean]
    noise_free = clean if traces else None
    p = clean.params
    geom = _design_geometry(design, p)
    plan = _plan(runs + ([clean] if traces else []), [p], [geom])
    head = title
    if head is None:
        head = _header(clean)
        if clean.method == "sampled":  # the robot's loop: its rate and mass make the line too long
            head = head.replace(":  ", " — measurement noise (Fig. 9)\n", 1)
        else:
            head += " — measurement noise (Fig. 9)"
    verdict = f"noise-free: {_verdict(clean, design)}" + (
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
    label = None
    if sigmas is not None and traces:
        label = rf"noisy runs, $\sigma$ = {', '.join(_g(float(v)) for v in sigmas)} N (solid, transparent)"
    _fig7_phase(fig, left[0], left[1], plan, runs, noise_free, p, design, geom, runs_label=label)

    results = list(results)
    axb = fig.add_subplot(right[0], label="bounce rate")
    axf = fig.add_subplot(right[1], sharex=axb, label="false detections")
    axs = fig.add_subplot(right[2], sharex=axb, label="switches")
    x2s = getattr(design, "x2_star", None)
    law_colours = {name: cls.colour for name, cls in LAWS.items()}
    law_handles = []
    fast_drawn = False
    for law in dict.fromkeys(r.law for r in results):
        cells = sorted((r for r in results if r.law == law), key=lambda r: r.sigma)
        xs = [float(r.sigma) for r in cells]  # sigma on a real axis, in N
        c = law_colours.get(law, None)
        name = _LAW_NAMES.get(law, law)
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
                label=rf"first impact $> x_2^*$ = {_g(x2s)} mm/s",
            )
        )
    axf.legend(handles=style, fontsize=8.5, loc="best", framealpha=0.9)
    axs.set_yscale("log")
    axs.set_ylabel("switches of $q$ per run")
    axs.set_xlabel(r"force-noise sd $\sigma$ (N)")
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
        lo, hi = min(r.sigma for r in results), max(r.sigma for r in results)
        pad = 0.05 * (hi - lo) if hi > lo else 0.5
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
    from hybridforce.synthesis.certify import k0_boundary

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
            ax.contour(r.x1, r.x2, mask.astype(float), levels=[0.5], colors=[_ELLIPSE_COLOUR],
                       linewidths=lw, linestyles=ls, zorder=4)  # fmt: skip
            pts = np.empty((0, 2))
        elif lvf:
            pts = level_set_ellipse(design.P_f, (design.x1_F, 0.0), design.r_max)
        else:
            pts = _k0_curve(design, x1_min)
        if pts is not None and len(pts):
            ax.plot(pts[:, 0], pts[:, 1], color=_ELLIPSE_COLOUR, lw=lw, ls=ls, zorder=4,
                    clip_on=not (side == "free" and not lvf))  # fmt: skip
        name = r"$L_{V_F}(r_{max})$" if lvf else "$K_0$"
        if ls == "-":
            label = f"certified set {name}" + (" (exact)" if design is not None else "")
        else:
            label = rf"{name} of $\mathcal{{H}}_c$ (not a certificate here)"
        handles.setdefault(label, Line2D([], [], color=_ELLIPSE_COLOUR, lw=lw, ls=ls))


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
            if i in _unused_gammas(r.law):  # a law that never switches on this line
                continue
            st = dict(_GAMMA_STYLE[i])
            ax.plot(xs, (gamma - design.k_c * xs) / design.b_c, zorder=3, **st)
            handles.setdefault(
                rf"$\ell_{{\gamma_{i}}}$: $f_c = \gamma_{i}$ = {_g(gamma)} N", Line2D([], [], **st)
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
        law = _LAW_NAMES.get(r.law, r.law)
        head = (
            f"{law}, $q_0 = {r.q0}$\nno bounce {100 * r.no_bounce_fraction:.1f} %, "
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
            f"Initial states reaching $f_c^d$ without bouncing ({_grid_words(g)}, $t_{{max}}$ = {_g(results[0].t_max)} s)"
            if g
            else "basin"
        )
    )
    fig.suptitle(head, fontsize=11.5)
    if path is not None:
        save_figure(fig, path)
    return fig
