"""``hforce identify``'s tables: both fits side by side with their intervals, and the fit quality.

No numerics here: every number comes from
:class:`~hybridforce.studies.identify.IdentifyResult`.
"""

from __future__ import annotations

import math

from hybridforce.output.formats import fmt
from hybridforce.output.terminal import FitTable, table

__all__ = ["fit_quality_lines", "identify_tables"]

_UNITS = {"k_c": "N/mm", "b_c": "N s/mm", "k": "N/mm^n", "n": "", "alpha": "s/mm"}


def fit_quality_lines(r) -> list[str]:
    """The fit quality as short lines (the table's notes, and the comment block of ``-o``).

    Parameters
    ----------
    r : IdentifyResult
        The result of :func:`hybridforce.studies.identify.identify`.

    Returns
    -------
    list of str
    """
    fit = r.fit
    lines = [
        f"log {r.source}: {r.n_samples} samples, {r.n_contact_samples} in contact, "
        f"{r.n_segments} contact segment(s), {fmt(r.rate)} Hz",
        f"model {r.model}; residual rms {fmt(r.residual_rms)} N, "
        f"free-air noise sigma {fmt(r.noise_sigma)} N",
        f"surface at x = {fmt(r.surfaces_log[r.model])} (log units), bias {fmt(fit.bias)} N",
        f"velocity: {'the log' if r.velocity == 'log' else 'Savitzky-Golay derivative of x'}; "
        f"{fmt(100 * r.level)} % intervals by a {r.bootstrap} bootstrap "
        f"({r.n_boot} replicates, seed {r.seed})",
    ]
    for name, other in r.fits.items():
        lines.append(
            f"{name}: AIC {fmt(other.aic, 6)}, BIC {fmt(other.bic, 6)}, "
            f"rms {fmt(math.sqrt(other.rss / other.n))} N"
        )
    return lines


def identify_tables(r, plain: bool = False) -> list[FitTable]:
    """The estimates of both models (the chosen one first) and the fit quality.

    Parameters
    ----------
    r : IdentifyResult
        The result of :func:`hybridforce.studies.identify.identify`.
    plain : bool
        Plain ASCII (not a terminal).

    Returns
    -------
    list of FitTable
    """
    rows = []
    order = [r.model] + [m for m in r.fits if m != r.model]
    for name in order:
        fit = r.fits[name]
        ci = r.ci.get(name, {})
        mark = " (chosen)" if name == r.model else ""
        for key, value in fit.params.items():
            lo, hi = ci.get(key, (None, None))
            interval = "-" if lo is None else f"[{fmt(lo)}, {fmt(hi)}]"
            rows.append((name + mark, key, _UNITS[key], fmt(value), interval))
        rows.append((name + mark, "bias", "N", fmt(fit.bias), "-"))
        rows.append((name + mark, "surface", "log units", fmt(r.surfaces_log[name]), "-"))
    est = table(
        f"hforce identify {r.source}",
        ["model", "parameter", "unit", "estimate", f"{fmt(100 * r.level)} % interval"],
        rows,
        plain=plain,
        notes=fit_quality_lines(r),
    )
    return [est]
