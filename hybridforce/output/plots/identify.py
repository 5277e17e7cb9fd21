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
    order = np.argsort(d)
    for name, fit in r.fits.items():
        colour, line = _STYLE.get(name, ("k", ":"))
        pred = fit.predict(r.x, r.v) - fit.bias
        width = 1.8 if name == r.model else 1.0
        top.plot(d[order], pred[order], line, color=colour, lw=width, alpha=0.8,
                 label=f"{name} fit" + (" (chosen)" if name == r.model else ""))  # fmt: skip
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
