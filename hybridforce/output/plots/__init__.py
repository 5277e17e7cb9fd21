"""Results -> matplotlib figures (Fig. 7, Fig. 8 and the Fig. 9 look).

This package only draws. It reads :class:`~hybridforce.simulation.driver.SimulationResult`
and :class:`~hybridforce.synthesis.design.Design` values and computes nothing beyond cheap
geometry: the level-set ellipse L_VF(r_max), the switching lines ell_gamma and
axis limits. It is imported only when a plot is asked for.

Figures are built with :class:`matplotlib.figure.Figure` directly, never through
``pyplot``: nothing is registered in pyplot's global figure list, no GUI backend
is touched (rendering is Agg, headless) and the caller owns the returned figure.

Units are the paper's: mm, mm/s, N, s.

Modules, each importing only those above it:

- :mod:`~hybridforce.output.plots.layout`: colours and styles, boxes, the zoom
  inset, legends, label placement, :func:`save_figure`;
- :mod:`~hybridforce.output.plots.phase` and :mod:`~hybridforce.output.plots.time`:
  the phase-plane layers and the time plots;
- :mod:`~hybridforce.output.plots.simulation`: :func:`plot_simulation` (Fig. 7) and
  :func:`plot_phase_portraits` (Fig. 8);
- :mod:`~hybridforce.output.plots.studies`: :func:`plot_sweep`, :func:`plot_frontiers`,
  :func:`plot_noise`, :func:`plot_basin`;
- :mod:`~hybridforce.output.plots.box`: :func:`plot_box_coverage` (the report's box section);
- :mod:`~hybridforce.output.plots.tune`: :func:`plot_tune` (``hforce tune --plot``);
- :mod:`~hybridforce.output.plots.identify`: :func:`plot_identify` (``hforce identify --plot``).

References
----------
R. Carloni, R. G. Sanfelice, A. R. Teel, C. Melchiorri, "A Hybrid Control
Strategy for Robust Contact Detection and Force Regulation", Sections III-V
(the lines ell_gamma1, ell_gamma2 and the level set L_VF(r_max), Fig. 6) and
Section VII (Figs. 7-9).
"""

from __future__ import annotations

from hybridforce.output.plots.box import plot_box_coverage
from hybridforce.output.plots.identify import plot_identify
from hybridforce.output.plots.layout import save_figure
from hybridforce.output.plots.phase import level_set_ellipse, position_level_arc
from hybridforce.output.plots.simulation import plot_phase_portraits, plot_simulation
from hybridforce.output.plots.studies import plot_basin, plot_frontiers, plot_noise, plot_sweep
from hybridforce.output.plots.time import lyapunov_ratio
from hybridforce.output.plots.tune import plot_tune

__all__ = [
    "plot_simulation",
    "position_level_arc",
    "plot_phase_portraits",
    "plot_sweep",
    "plot_frontiers",
    "plot_noise",
    "plot_basin",
    "plot_box_coverage",
    "plot_tune",
    "plot_identify",
    "level_set_ellipse",
    "lyapunov_ratio",
    "save_figure",
]
