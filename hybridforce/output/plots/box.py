"""The coverage map of a box of surfaces: every surface checked, coloured by its worst margin.

It draws what :func:`hybridforce.studies.verify_box.verify_box` computed (the
report's box section, :mod:`hybridforce.studies.dossier`): one marker per
surface over k_c x b_c (log axes), coloured on a diverging colormap centred
at 0 (blue: passes with room; white: on a bound; red: fails), the box's
outline, its worst surface and its nominal one marked and labelled.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Rectangle
from matplotlib.ticker import NullLocator

from hybridforce.output.plots.layout import num, save_figure

__all__ = ["plot_box_coverage"]

#: The diverging colormap of the margins (blue passes, red fails), saturated beyond +-_CLIP.
_CMAP = "RdBu"
_CLIP = 1.0


def _limits(lo: float, hi: float) -> tuple[float, float]:
    """Log-axis limits around [lo, hi] with some room (a box of zero width gets a decade's tenth)."""
    if hi > lo:
        pad = (hi / lo) ** 0.08
        return lo / pad, hi * pad
    return lo / 1.25, hi * 1.25


def plot_box_coverage(
    surfaces: Sequence,
    box,
    worst=None,
    nominal=None,
    ran: dict | None = None,
    title: str | None = None,
    path=None,
) -> Figure:
    """The box's coverage map: each surface checked, coloured by its worst margin.

    Parameters
    ----------
    surfaces : sequence of (float, float, float, bool, bool)
        Each surface: k_c (N/mm), b_c (N s/mm), its worst margin
        (dimensionless, :func:`hybridforce.synthesis.robust.surface_margin`),
        whether every check passes there, and whether it is a grid surface
        (drawn as a square; a random one as a circle).
    box : ((float, float), (float, float))
        (k_lo, k_hi), (b_lo, b_hi), drawn as the outline.
    worst : (float, float, float), optional
        The worst surface and its margin, marked and labelled.
    nominal : (float, float), optional
        The nominal surface, marked and labelled.
    ran : dict, optional
        The surface the report's runs used (``{k_c, b_c, which}``), marked
        when it is neither the nominal nor the worst.
    title : str, optional
        Replaces the title.
    path : str or os.PathLike, optional
        Where to write the figure, atomically.

    Returns
    -------
    Figure
    """
    (k_lo, k_hi), (b_lo, b_hi) = box
    fig = Figure(figsize=(9.6, 6.8))
    ax = fig.add_axes((0.1, 0.25, 0.64, 0.6), label="coverage map")
    cax = fig.add_axes((0.79, 0.25, 0.025, 0.6), label="colourbar")
    margins = [float(m) for _, _, m, _, _ in surfaces if math.isfinite(m)]
    biggest = max([abs(m) for m in margins] + [1e-3])
    top = min(biggest, _CLIP)  # beyond +-1 the colour saturates (the bar's ends say so)
    norm = Normalize(vmin=-top, vmax=top)  # centred at 0: the colour's depth is the same for +m, -m
    from matplotlib import colormaps

    cmap = colormaps[_CMAP]
    ax.add_patch(
        Rectangle(
            (k_lo, b_lo), k_hi - k_lo, b_hi - b_lo, fill=False, ec="0.35", lw=1.2, ls="--",
            zorder=1,
        )
    )  # fmt: skip
    for grid_pts, marker, size in ((True, "s", 150), (False, "o", 90)):
        pts = [s for s in surfaces if bool(s[4]) is grid_pts]
        if not pts:
            continue
        ax.scatter(
            [s[0] for s in pts], [s[1] for s in pts], c=[s[2] for s in pts], cmap=cmap, norm=norm,
            marker=marker, s=size, edgecolors=["#b3261e" if not s[3] else "0.3" for s in pts],
            linewidths=[2.0 if not s[3] else 0.6 for s in pts], zorder=3,
        )  # fmt: skip
    handles = [
        Line2D([], [], marker="s", ls="", mfc="0.85", mec="0.3", ms=9, label="grid surface"),
        Line2D([], [], marker="o", ls="", mfc="0.85", mec="0.3", ms=8, label="random surface"),
        Line2D([], [], marker="s", ls="", mfc="white", mec="#b3261e", mew=2, ms=9,
               label="a check fails there"),
        Line2D([], [], color="0.35", ls="--", lw=1.2, label="the box"),
    ]  # fmt: skip
    above = True  # the worst's label above its marker (the nominal's then goes below)
    if worst is not None:
        k, b, m = worst
        ax.scatter([k], [b], marker="o", s=520, facecolors="none", edgecolors="black", lw=2.2,
                   zorder=4, label="worst")  # fmt: skip
        inside_right = k > math.sqrt(k_lo * k_hi) if k_hi > k_lo else False
        above = b <= math.sqrt(b_lo * b_hi) if b_hi > b_lo else True
        ax.annotate(
            f"worst: k_c = {num(k)} N/mm,\nb_c = {num(b)} N s/mm, margin {num(m)}",
            (k, b), xytext=(-14 if inside_right else 14, 18 if above else -18),
            textcoords="offset points", ha="right" if inside_right else "left",
            va="bottom" if above else "top", fontsize=9.5, zorder=6,
            bbox=dict(boxstyle="round,pad=0.25", fc="white", ec="black", lw=0.8),
            arrowprops=dict(arrowstyle="-", color="black", lw=0.8),
        )  # fmt: skip
        handles.append(Line2D([], [], marker="o", ls="", mfc="none", mec="black", mew=2.2, ms=15,
                              label="worst surface (smallest margin)"))  # fmt: skip
    if nominal is not None:
        ax.scatter([nominal[0]], [nominal[1]], marker="*", s=260, c="#e08a00", ec="black",
                   lw=0.8, zorder=5)  # fmt: skip
        ax.annotate(
            "nominal", (nominal[0], nominal[1]), xytext=(10, -12 if above else 10),
            textcoords="offset points", va="top" if above else "bottom", fontsize=9.5, zorder=6, bbox=dict(boxstyle="round,pad=0.2", fc="white", ec="0.7"),
        )  # fmt: skip
        handles.append(Line2D([], [], marker="*", ls="", mfc="#e08a00", mec="black", ms=13,
                              label="nominal surface"))  # fmt: skip
    if ran is not None and ran.get("which") == "given":
        ax.scatter([ran["k_c"]], [ran["b_c"]], marker="X", s=160, c="black", zorder=5)
        handles.append(Line2D([], [], marker="X", ls="", color="black", ms=10,
                              label="the surface the report ran (--surface)"))  # fmt: skip
    ax.set_xscale("log")
    ax.set_yscale("log")
    for axis, values in (
        (ax.xaxis, [s[0] for s in surfaces if s[4]]),
        (ax.yaxis, [s[1] for s in surfaces if s[4]]),
    ):
        ticks = sorted(set(values))  # the grid's values, as plain numbers
        axis.set_ticks(ticks, labels=[num(v) for v in ticks])
        axis.set_minor_locator(NullLocator())
    xs = [s[0] for s in surfaces] + [k_lo, k_hi]
    ys = [s[1] for s in surfaces] + [b_lo, b_hi]
    if ran is not None:
        xs.append(ran["k_c"])
        ys.append(ran["b_c"])
    ax.set_xlim(*_limits(min(xs), max(xs)))
    ax.set_ylim(*_limits(min(ys), max(ys)))
    ax.set_xlabel(r"contact stiffness $k_c$ (N/mm)")
    ax.set_ylabel(r"contact damping $b_c$ (N s/mm)")
    ax.grid(True, which="both", color="0.92", lw=0.6)
    fig.legend(handles=handles, loc="lower center", bbox_to_anchor=(0.47, 0.01), ncol=3,
               fontsize=8.5, frameon=False)  # fmt: skip
    from matplotlib.cm import ScalarMappable

    low, high = min(margins, default=0.0) < -top, max(margins, default=0.0) > top
    extend = {(True, True): "both", (True, False): "min", (False, True): "max"}.get(
        (low, high), "neither"
    )
    bar = fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), cax=cax, extend=extend)
    bar.set_label("worst margin over the checks (relative slack, dimensionless;\n"
                  "> 0 passes with room, < 0 fails)", fontsize=9)  # fmt: skip
    failing = sum(1 for s in surfaces if not s[3])
    head = title or (
        f"The box's coverage: {len(surfaces)} surfaces checked, "
        + ("every check passes on each" if not failing else f"{failing} FAIL a check")
    )
    fig.suptitle(head, fontsize=11.5, x=0.47, y=0.97, color="#b3261e" if failing else "black")
    fig.text(
        0.47, 0.905,
        "colour: the smallest margin of any check on that surface (design checks and simulation)",
        ha="center", fontsize=9, color="0.3",
    )  # fmt: skip
    if path is not None:
        save_figure(fig, path)
    return fig
