"""The figures of a design report, drawn from a computed :class:`~hybridforce.studies.dossier.Dossier`.

Each section's figure is drawn by :mod:`hybridforce.output.plots` and kept as
PNG bytes, so the HTML page embeds them and fetches nothing.
"""

from __future__ import annotations

import io
from dataclasses import replace

from hybridforce.output import plots

__all__ = ["png", "with_figures"]


def png(fig) -> bytes:
    """A matplotlib figure as PNG bytes (the figure is then closed).

    Parameters
    ----------
    fig : matplotlib.figure.Figure

    Returns
    -------
    bytes
    """
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    return buf.getvalue()


def with_figures(dossier):
    """The dossier with its figures drawn: the Fig. 7 run, a box's coverage map, and the basin and noise studies when present.

    Parameters
    ----------
    dossier : Dossier
        :func:`hybridforce.studies.dossier.build`'s result.

    Returns
    -------
    Dossier
        The same, with ``figures`` filled (section name -> PNG bytes).
    """

    d = dossier.design
    figures = {"run": png(plots.plot_simulation(dossier.run, design=d))}
    if dossier.box_map:
        figures["box"] = png(
            plots.plot_box_coverage(
                dossier.box_map, dossier.box.box, worst=dossier.box_worst,
                nominal=dossier.nominal, ran=dossier.surface,
            )
        )  # fmt: skip
    if dossier.basin:
        figures["basin"] = png(plots.plot_basin(dossier.basin, design=d))
    if dossier.noise and dossier.noise_traces is not None:
        traces, clean = dossier.noise_traces
        figures["noise"] = png(
            plots.plot_noise(
                dossier.noise, traces, clean, design=d, sigmas=list(dossier.noise_sigmas)
            )
        )
    return replace(dossier, figures=figures)
