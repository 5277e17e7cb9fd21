"""``hforce identify --plot``: force against penetration with the fitted curves, and the residuals.

Only draws: every number comes from :class:`~hybridforce.studies.identify.IdentifyResult`
(the fits' :meth:`~hybridforce.studies.identify.Fit.predict` evaluates each model).
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from hybridforce.output.plots.layout import save_figure

__all__ = ["plot_identify"]

_STYLE = {"kelvin-voigt": ("tab:blue", "-"), "hunt-crossley": ("tab:red", "--")}


def plot_identify(r, path=None) -> Figure:
    """Two panels: the measured force minus the bias against penetration, with both fits; residuals.

    Parameters
    ----------
    r : IdentifyResult
        The result of :func:`hybridforce.studies.identify.identify`.
    path : str or os.PathLike, optional
        Where to write the figure, atomically.

    Returns
    -------
    Figure
    """
    fig = Figure(figsize=(9.0, 7.0))
    top, bottom = fig.subplots(2, 1)
    chosen = r.fit
    d = r.x - chosen.surface
    top.plot(d, r.f - chosen.bias, ".", ms=2, color="0.55", label="log (bias removed)")
    # a fit's force depends on the velocity too: its value at every logged state as points,
    # and its curve at rest (v = 0) as a line, which a quasi-static press would follow
    grid = np.linspace(float(d.min()), float(d.max()), 400)
    for name, fit in r.fits.items():
        colour, line = _STYLE.get(name, ("k", ":"))
        chosen_one = name == r.model
        pred = fit.predict(r.x, r.v) - fit.bias
        top.plot(d, pred, ".", ms=2.5 if chosen_one else 1.5, color=colour, alpha=0.7,
                 label=f"{name} fit at the logged states" + (" (chosen)" if chosen_one else ""))  # fmt: skip
        rest = fit.predict(grid + fit.surface, np.zeros_like(grid)) - fit.bias
        top.plot(grid, rest, line, color=colour, lw=1.8 if chosen_one else 1.0,
                 label=f"{name} at rest (v = 0)")  # fmt: skip
    top.axvline(0.0, color="k", lw=0.6)
    top.set_xlabel("penetration x - surface (mm)")
    top.set_ylabel("force - bias (N)")
    top.set_title(f"hforce identify {r.source}: {r.model}")
    top.legend(loc="upper left", fontsize=8)
    resid = r.f - chosen.predict(r.x, r.v)
    bottom.plot(r.t, resid, ".", ms=2, color=_STYLE.get(r.model, ("k", "-"))[0])
    bottom.axhline(0.0, color="k", lw=0.6)
    bottom.set_xlabel("time (s)")
    bottom.set_ylabel(f"residual of {r.model} (N)")
    fig.tight_layout()
    if path is not None:
        save_figure(fig, path)
    return fig
