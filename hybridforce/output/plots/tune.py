"""``hforce tune --plot``: the Pareto front of the objective against the settling time (and rate_min).

Only draws: every number comes from :class:`~hybridforce.studies.tune.TuneResult`.
A certified start distance that is unbounded (K0 is the whole approach) is
drawn at the top of its axis, marked "unbounded".
"""

from __future__ import annotations

import math

from matplotlib.figure import Figure

from hybridforce.output.plots.layout import save_figure
from hybridforce.studies.tune import objective_value

__all__ = ["plot_tune"]

_UNITS = {"distance": "d_cert (mm)", "impact": "x2* (mm/s)", "settling": "settling time (s)"}


def _ys(values: list[float]) -> tuple[list[float], float | None]:
    """Finite values as they are, infinite ones at a ceiling above the finite (or None)."""
    finite = [v for v in values if math.isfinite(v)]
    if len(finite) == len(values):
        return values, None
    top = 1.5 * max(finite) if finite else 1.0
    return [v if math.isfinite(v) else top for v in values], top


def plot_tune(r, path=None) -> Figure:
    """The Pareto front of a tune run: the objective against the settling time, and rate_min.

    Parameters
    ----------
    r : TuneResult
        The result of :func:`hybridforce.studies.tune.tune`.
    path : str or os.PathLike, optional
        Where to write the figure, atomically.

    Returns
    -------
    Figure
    """
    with_rate = r.constraints["rate_max"] is not None
    fig = Figure(figsize=(11.0 if with_rate else 6.5, 4.6), layout="constrained")
    axes = fig.subplots(1, 2 if with_rate else 1, squeeze=False)[0]
    pts = list(r.pareto)
    second = "d_cert" if r.objective == "settling" else "settling"
    xs = [objective_value(c, second) for c in pts]
    ys, top = _ys([objective_value(c, r.objective) for c in pts])
    ax = axes[0]
    ax.plot(xs, ys, "o-", color="tab:blue", label="Pareto front (feasible)")
    lim = r.constraints["settling_time"]
    if second == "settling":
        ax.axvline(lim, color="tab:red", ls="--", lw=1, label=f"settling limit {lim:g} s")
    marks = [(r.baseline, "baseline (the file)", "s", "tab:gray")]
    if r.tuned is not None:
        marks.append((r.tuned, "tuned", "*", "tab:orange"))
    for c, label, marker, colour in marks:
        x, y = objective_value(c, second), objective_value(c, r.objective)
        if math.isfinite(x) and (math.isfinite(y) or top is not None):
            ax.plot([x], [y if math.isfinite(y) else top], marker, ms=11, color=colour, label=label)
    if top is not None:
        ax.axhline(top, color="0.6", lw=0.8, ls=":")
        ax.annotate("unbounded", (0.02, top), xycoords=("axes fraction", "data"), va="bottom")
    finite = [x for x in xs if math.isfinite(x)]
    if second == "settling" and finite and min(finite) > 0.0:
        ax.set_xscale("log")  # settling times of a tuned loop sit decades below the limit
    ax.set_xlabel(_UNITS[second] + (" (log scale)" if ax.get_xscale() == "log" else ""))
    ax.set_ylabel(_UNITS[r.objective])
    ax.set_title(f"objective '{r.objective}' against {_UNITS[second]}")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    if with_rate:
        ax2 = axes[1]
        have = [(c.rate_min, y) for c, y in zip(pts, ys, strict=True) if c.rate_min is not None]
        if have:
            ax2.plot([a for a, _ in have], [b for _, b in have], "o", color="tab:blue",
                     label="Pareto points")  # fmt: skip
        top_rate = r.constraints["rate_max"]
        ax2.axvline(top_rate, color="tab:red", ls="--", lw=1,
                    label=f"rate/2 = {top_rate:g} Hz")  # fmt: skip
        if r.tuned is not None and r.tuned.rate_min is not None:
            y = objective_value(r.tuned, r.objective)
            ax2.plot([r.tuned.rate_min], [y if math.isfinite(y) else top], "*", ms=11,
                     color="tab:orange", label="tuned")  # fmt: skip
        ax2.set_xlabel("rate_min (Hz)")
        ax2.set_ylabel(_UNITS[r.objective])
        ax2.set_title("objective against rate_min")
        ax2.grid(alpha=0.3)
        ax2.legend(fontsize=8, loc="best")
    if path is not None:
        save_figure(fig, path)
    return fig
