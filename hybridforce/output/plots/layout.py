"""What the figures share: colours and styles, boxes, the zoom inset, legends, labels, saving.

Nothing here draws data: it chooses where things go (the views of a phase
plane, where its zoom fits, where a label hides the fewest points) and how
they look (one colour per mode q, one style per switching line). Units are
the paper's: mm, mm/s, N, s.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np
from matplotlib.figure import Figure

from hybridforce.core.laws import LAWS
from hybridforce.io import write_bytes_atomic

__all__ = [
    "ELLIPSE_COLOUR",
    "ENV_COLOUR",
    "GAMMA_STYLE",
    "LAW_NAMES",
    "Q_COLOURS",
    "Q_LABELS",
    "X2STAR_COLOUR",
    "Box",
    "Legend",
    "Plan",
    "axes_size_pt",
    "fill_phase",
    "num",
    "path_points",
    "phase_axes",
    "phase_legend",
    "plan_views",
    "plural",
    "q_mask",
    "right_labels",
    "save_figure",
    "union",
    "unused_gammas",
]


# ---------------------------------------------------------------------------
# Colours and styles

# q = 0 (kappa_P) and q = 1 (kappa_F): one colour each, everywhere.
Q_COLOURS = {0: "#1f5fa8", 1: "#d1342b"}
Q_LABELS = {0: r"$q = 0$: position control $\kappa_P$", 1: r"$q = 1$: force control $\kappa_F$"}
GAMMA_STYLE = {
    1: dict(color="#7b3f9e", ls=(0, (6, 2, 1, 2)), lw=1.3),
    2: dict(color="#1a8a5a", ls=(0, (6, 2, 1, 2)), lw=1.3),
}
ELLIPSE_COLOUR = "#e08a00"
ENV_COLOUR = "#f1ead9"
X2STAR_COLOUR = "#0b8a8a"
LAW_NAMES = {name: cls.label for name, cls in LAWS.items()}


def q_mask(q: np.ndarray, qq: int) -> np.ndarray:
    """Samples drawn in the colour of ``qq``: where q == qq, plus the first sample after each such run.

    The extra sample joins a segment to the next one, so sampled runs (one
    sample per switch) draw without gaps; exact arcs repeat the jump point, so
    for them it adds nothing visible.

    Parameters
    ----------
    q : ndarray of int, shape (n,)
        The mode of each sample (``arc.dense_q``).
    qq : int
        The mode drawn, 0 or 1.

    Returns
    -------
    ndarray of bool, shape (n,)
        The samples to draw in the colour of ``qq`` (a new array; ``q`` is not changed).
    """
    m = q == qq
    m[1:] |= m[:-1]
    return m


def unused_gammas(law: str) -> set[int]:
    """Which thresholds a law ignores: the disc. law switches on x1 = 0, the threshold law on gamma2 only.

    Parameters
    ----------
    law : str
        A switching law's registry name (:data:`hybridforce.core.laws.LAWS`).

    Returns
    -------
    set of int
        The indices (1 for gamma1, 2 for gamma2) the law does not use; empty
        for a name that is not registered.
    """
    return {1, 2} - set(LAWS[law].thresholds) if law in LAWS else set()


# ---------------------------------------------------------------------------
# Words


def num(x: float, digits: int = 3) -> str:
    """A number with ``digits`` significant figures, without trailing noise.

    Parameters
    ----------
    x : float
        The number.
    digits : int
        Significant figures.

    Returns
    -------
    str
        ``x`` in the ``g`` format (trailing zeros dropped).
    """
    return f"{x:.{digits}g}"


def plural(n: int, word: str) -> str:
    """``n`` and ``word``, in the plural unless n is 1 ("1 jump", "2 switches").

    Parameters
    ----------
    n : int
        The count.
    word : str
        The noun in the singular; its plural adds "es" after ch, sh, s, x, else "s".

    Returns
    -------
    str
        "n word" or "n words".
    """
    if n == 1:
        return f"{n} {word}"
    return f"{n} {word}{'es' if word.endswith(('ch', 'sh', 's', 'x')) else 's'}"


# ---------------------------------------------------------------------------
# Boxes in the phase plane (mm, mm/s)


@dataclass(frozen=True)
class Box:
    """An axis-aligned rectangle in the phase plane (mm, mm/s)."""

    x0: float
    x1: float
    y0: float
    y1: float

    @staticmethod
    def of(pts: np.ndarray) -> Box | None:
        pts = np.asarray(pts, dtype=float).reshape(-1, 2)
        pts = pts[np.all(np.isfinite(pts), axis=1)]
        if len(pts) == 0:
            return None
        return Box(
            float(pts[:, 0].min()),
            float(pts[:, 0].max()),
            float(pts[:, 1].min()),
            float(pts[:, 1].max()),
        )

    def union(self, other: Box | None) -> Box:
        if other is None:
            return self
        return Box(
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
    ) -> Box:
        fy = fx if fy is None else fy
        w, h = max(self.w, min_w), max(self.h, min_h)
        cx, cy = 0.5 * (self.x0 + self.x1), 0.5 * (self.y0 + self.y1)
        return Box(
            cx - w * (0.5 + fx), cx + w * (0.5 + fx), cy - h * (0.5 + fy), cy + h * (0.5 + fy)
        )


def union(boxes) -> Box | None:
    """The smallest box holding every box of ``boxes`` that is not None (None when none is).

    Parameters
    ----------
    boxes : iterable of Box or None
        The boxes (mm, mm/s); None entries are skipped.

    Returns
    -------
    Box or None
        Their union, or None when every entry is None (or there is none).
    """
    out = None
    for b in boxes:
        if b is not None:
            out = b if out is None else out.union(b)
    return out


# ---------------------------------------------------------------------------
# Limits and the zoom inset


def _view_boxes(runs, params_list, geoms) -> tuple[Box, Box | None]:
    """The main view (whole trajectories and geometry) and the detail box near the surface.

    The detail box holds the design geometry (ellipse, equilibria, x2*) and the
    part of every trajectory with x1 >= 0, plus a sliver of x1 < 0 so the surface
    shows. It is None when there is nothing to zoom on.
    """
    traj = union(Box.of(r.arc.dense_x) for r in runs)
    starts = Box.of(np.array([r.x0 for r in runs], dtype=float))
    pts = []
    for p in params_list:
        pts += [(p.x1_F, 0.0), (p.x1_P, 0.0)]
    for g in geoms:
        if "x2_star" in g:
            pts.append((0.0, g["x2_star"]))
    marks = Box.of(np.array(pts, dtype=float))
    ell = union(Box.of(g["ellipse"]) for g in geoms if "ellipse" in g)
    geom = union([marks, ell])
    vp = union(Box.of(g["vp"][1]) for g in geoms if "vp" in g)  # in the main view, not the zoom
    contact_parts = []
    for r in runs:
        x = r.arc.dense_x
        contact_parts.append(Box.of(x[x[:, 0] >= 0.0]))
    contact = union(contact_parts)
    main = union([traj, starts, geom, vp, Box(0.0, 0.0, 0.0, 0.0)])
    main = main.padded(
        0.05,
        0.07,
        min_w=max(abs(main.x0), abs(main.x1), 1e-3) * 0.2,
        min_h=max(abs(main.y0), abs(main.y1), 1e-3) * 0.2,
    )
    if ell is None and contact is None:
        return main, None
    detail = union([geom, contact])
    sliver = 0.12 * max(detail.x1, detail.w, 1e-9)
    detail = detail.union(Box(-sliver, -sliver, 0.0, 0.0))
    detail = detail.padded(0.06, 0.07, min_w=1e-6, min_h=1e-6)
    return main, detail


def _needs_inset(main: Box, detail: Box | None) -> bool:
    """Zoom when the surface region would be squeezed below ~35 % of the main view."""
    if detail is None:
        return False
    return detail.w < 0.35 * main.w or detail.h < 0.35 * main.h


def path_points(runs, main: Box, per_run: int = 600, curves=()) -> np.ndarray:
    """Points spread evenly along every trajectory and curve, in axes fraction of ``main`` (geometry only).

    Parameters
    ----------
    runs : sequence of SimulationResult
        The runs; their dense samples, their start x0 and event states are used.
    main : Box
        The view (mm, mm/s) the fractions are taken of.
    per_run : int
        Points per trajectory or curve, evenly spaced in arc length (in axes fraction).
    curves : sequence of array_like, shape (m, 2)
        Further curves (mm, mm/s): ellipses, switching lines, ...

    Returns
    -------
    ndarray, shape (k, 2)
        The points in axes fraction of ``main``: ``per_run`` per trajectory and
        curve (a curve of one point, or of zero length, as it is; non-finite
        samples dropped), then each run's start and event states repeated 20
        times (so that a marker weighs like a stretch of path).
    """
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
    main: Box, detail: Box, runs, tolerance: float = 0.01, curves=()
) -> list[float] | None:
    """Where an inset hides (almost) nothing: [x, y, w, h] in axes fraction, or None.

    Candidate rectangles leave room for the inset's tick labels inside the
    main axes. A candidate is scored by the share of trajectory length (and
    event markers) it would cover and by its overlap with the zoomed region;
    None means no place is free enough and the zoom gets its own panel.
    """
    pts = path_points(runs, main, curves=curves)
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


def _indicate(ax, axz, detail: Box, inset: bool) -> None:
    """Outline the zoomed region in ``ax``; connect it to an inset, not to a side panel."""
    if inset:
        ax.indicate_inset_zoom(axz, edgecolor="0.3", alpha=0.8)
    else:
        ax.indicate_inset([detail.x0, detail.y0, detail.w, detail.h], edgecolor="0.3", alpha=0.8)


@dataclass(frozen=True)
class Plan:
    """Views of one phase plane: main, detail, and how the detail is shown (inset, side panel or not at all)."""

    main: Box
    detail: Box | None
    rect: list[float] | None
    panel: bool

    @property
    def zoom(self) -> bool:
        return self.rect is not None or self.panel


def plan_views(runs, params_list, geoms, *, per_run: bool = False) -> Plan:
    """Choose the views; with ``per_run`` (several designs) the zoom covers the runs that are small in the main view.

    The detail view is shown when it would be squeezed below about 35 % of
    the main view: in an inset where one hides (almost) no data, else in a
    side panel.

    Parameters
    ----------
    runs : sequence of SimulationResult
        The runs drawn, with dense samples.
    params_list : sequence of LoopParams
        Their loops (for the equilibria x1_F, x1_P); one per geometry.
    geoms : sequence of dict
        Their designs' geometry (:func:`~hybridforce.output.plots.phase.design_geometry`).
    per_run : bool
        One design per run (``params_list`` and ``geoms`` parallel to ``runs``):
        the zoom is the union of the runs' own detail boxes that need it.

    Returns
    -------
    Plan
        The main view, the detail box, and the inset rectangle (axes fraction)
        or ``panel`` True for a side panel.
    """
    main, detail = _view_boxes(runs, params_list, geoms)
    if per_run and len(runs) > 1:
        own = [_view_boxes([r], [p], [g])[1] for r, p, g in zip(runs, params_list, geoms)]
        detail = union(b for b in own if b is not None and _needs_inset(main, b))
    if not _needs_inset(main, detail):
        return Plan(main, detail, None, False)
    rect = _place_zoom(main, detail, runs, curves=[g["ellipse"] for g in geoms if "ellipse" in g])
    return Plan(main, detail, rect, rect is None)


def phase_axes(fig, spec, plan: Plan):
    """The main phase axes in ``spec`` and, when zooming, the inset or a side panel.

    Parameters
    ----------
    fig : Figure
        The figure the axes are added to.
    spec : SubplotSpec
        The grid cell of the phase plane (split in two for a side panel).
    plan : Plan
        The views (:func:`plan_views`).

    Returns
    -------
    (Axes, Axes or None)
        The main axes (label ``"phase"``) and the zoom axes (label ``"zoom"``:
        an inset or a side panel), None when there is no zoom.
    """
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


def fill_phase(ax, axz, plan: Plan, draw) -> None:
    """Call ``draw(axes, view, main)`` for the main view and the zoom, then outline the zoomed region.

    Parameters
    ----------
    ax : Axes
        The main phase axes.
    axz : Axes or None
        The zoom axes (:func:`phase_axes`), or None for no zoom.
    plan : Plan
        The views: ``plan.main`` for ``ax``, ``plan.detail`` for ``axz``.
    draw : callable
        ``draw(axes, view, main)`` with ``view`` a :class:`Box` and ``main``
        True for the main axes, False for the zoom.
    """
    draw(ax, plan.main, True)
    if axz is not None:
        draw(axz, plan.detail, False)
        _indicate(ax, axz, plan.detail, plan.rect is not None)
    ax.set_xlabel(r"$x_1$: position (mm)")
    ax.set_ylabel(r"$x_2$: velocity (mm/s)")


# ---------------------------------------------------------------------------
# Legends and labels


class Legend:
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


def phase_legend(lax, leg: Legend, ncol: int, fontsize: float = 9) -> None:
    """The entries of ``leg`` in ``ncol`` columns, filling the axes ``lax`` (its own, frameless).

    Parameters
    ----------
    lax : Axes
        Axes of its own for the legend; its axis is turned off and its label set to ``"legend"``.
    leg : Legend
        The entries, in their rank order.
    ncol : int
        Columns of the legend.
    fontsize : float
        Font size (pt).
    """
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


def axes_size_pt(ax) -> tuple[float, float]:
    """Width and height of ``ax`` in points, before drawing (an inset's from its locator).

    Parameters
    ----------
    ax : Axes
        The axes.

    Returns
    -------
    (float, float)
        Width and height (pt), each at least 1.
    """
    fig = ax.get_figure()
    loc = ax.get_axes_locator()
    bb = loc(ax, None) if loc is not None else ax.get_position()
    return (
        max(bb.width * fig.get_figwidth() * 72.0, 1.0),
        max(bb.height * fig.get_figheight() * 72.0, 1.0),
    )


def right_labels(ax, items: list[tuple[float, str, str]], fontsize: float = 9.5) -> None:
    """Labels of horizontal reference lines in the right margin, each beside its line.

    Lines closer than a label's height share one label (their names joined,
    top first), so no label is pushed away from its line; labels stay within
    the axes' height. Call after the limits are final.

    Parameters
    ----------
    ax : Axes
        The axes (linear or log y scale).
    items : list of (float, str, str)
        One (y, text, colour) per line, y in the data units of ``ax``; a
        shared label takes the colour of its lines when they agree, else dark grey.
        Nothing is written when the list is empty.
    fontsize : float
        Font size (pt).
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

    h = 1.15 * fontsize / axes_size_pt(ax)[1]  # a label's height, in axes fraction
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

    ext = os.path.splitext(os.fspath(path))[1].lstrip(".").lower() or "png"
    buf = io.BytesIO()
    fig.savefig(buf, format=ext, dpi=dpi)
    write_bytes_atomic(path, buf.getvalue())
