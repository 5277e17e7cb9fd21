"""Contact identification from a log: surface, bias, Kelvin-Voigt and Hunt-Crossley fits, CIs.

What ``hforce identify LOG.csv`` computes (docs/identify.md), from a checked
:class:`~hybridforce.config.log_file.ContactLog` (the CSV is read in
``config``, the layer that reads input files; this module never sees text):

1. **Velocity.** The log's own ``v`` when it has one; else x differentiated
   by a Savitzky-Golay filter (:data:`SAVGOL_WINDOW` samples, polynomial
   order :data:`SAVGOL_ORDER`, at the median sample interval). The filter is
   a low-pass: it attenuates and, at the ends of the log, delays v, so b_c
   (and alpha) fitted on a smoothed v are biased *low* for motion whose
   frequency approaches the filter's cut-off (about 0.6 fs / window). Log v
   when you can.
2. **Surface and bias, first guess.** The free-air level is the median force
   of the 10 % of samples farthest from the surface, its noise the MAD there;
   contact is first taken where the force exceeds that level by
   max(6 sigma, 5 % of the force range), and the surface guess ``s0`` is the
   least x of those samples.
3. **Kelvin-Voigt, eq. (5).** For a surface s, the bias is the mean force of
   the free-air samples (x <= s) and (k_c, b_c) the linear least squares of
   f - bias = k_c (x - s) + b_c v on the contact samples (x > s); s is the
   minimiser of the total squared residual (a grid on [s0 - D/2, s0 + D/10],
   D = max x - s0, refined by a bounded scalar search).
4. **Hunt-Crossley** (:class:`~hybridforce.core.contact.HuntCrossley`):
   f - bias = max(0, k d^n (1 + 1.5 alpha v)), d = max(x - s, 0), by
   ``scipy.optimize.least_squares`` over (bias, s, k, n, alpha), n in [1, 3],
   alpha in [0, 1] s/mm (the config's ranges), from two starts.
5. **Model choice.** BIC = N ln(RSS/N) + p ln N over all N samples (p = 4:
   bias, s, k_c, b_c; p = 5: bias, s, k, n, alpha); ``auto`` takes the lower
   BIC. AIC (2p in place of p ln N) is reported too.
6. **Noise.** ``noise_sigma`` is the sd of the free-air force, ``residual_rms``
   the rms residual of the chosen fit over every sample.
7. **Confidence intervals** by a seeded percentile bootstrap: with
   :data:`MIN_SEGMENTS` or more contact segments (runs of contact samples: an
   approach and a bounce or a release each), the log is cut between segments
   and the pieces resampled with replacement (the errors within a press may
   be correlated); with fewer, the residuals of the fit are resampled. Each
   replicate refits from the estimate.

Units: mm, mm/s, N, s (the log's own units only for ``surface``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hybridforce.config.log_file import ContactLog
from hybridforce.errors import ConfigError, Problem

__all__ = [
    "MIN_CONTACT_SAMPLES",
    "MIN_SEGMENTS",
    "MODEL_KEYS",
    "SAVGOL_ORDER",
    "SAVGOL_WINDOW",
    "Fit",
    "IdentifyResult",
    "contact_segments",
    "fit_hunt_crossley",
    "fit_kelvin_voigt",
    "identify",
    "savgol_velocity",
]

#: Samples of the Savitzky-Golay window that differentiates x when the log has no v.
SAVGOL_WINDOW = 9
#: Polynomial order of that filter.
SAVGOL_ORDER = 2
#: Fewer contact samples than this is a bad log.
MIN_CONTACT_SAMPLES = 20
#: From this many contact segments on, the bootstrap resamples segments (else residuals).
MIN_SEGMENTS = 5
#: The parameters of each model, by their config names.
MODEL_KEYS = {"kelvin-voigt": ("k_c", "b_c"), "hunt-crossley": ("k", "n", "alpha")}
_P = {"kelvin-voigt": 4, "hunt-crossley": 5}


@dataclass(frozen=True)
class Fit:
    """One model fitted to a log.

    Attributes
    ----------
    model : str
        ``kelvin-voigt`` or ``hunt-crossley``.
    params : dict
        The model's parameters by config name (k_c, b_c; or k, n, alpha).
    bias : float
        Sensor bias (N).
    surface : float
        Surface position (mm, along the inward normal).
    rss : float
        Residual sum of squares over every sample (N^2).
    n : int
        Samples.
    """

    model: str
    params: dict
    bias: float
    surface: float
    rss: float
    n: int

    @property
    def aic(self) -> float:
        """Akaike's criterion N ln(RSS/N) + 2p."""
        return self.n * math.log(max(self.rss, 1e-300) / self.n) + 2 * _P[self.model]

    @property
    def bic(self) -> float:
        """Schwarz's criterion N ln(RSS/N) + p ln N."""
        return self.n * math.log(max(self.rss, 1e-300) / self.n) + _P[self.model] * math.log(self.n)

    def predict(self, x: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The measured force the fit predicts (N), bias included.

        Parameters
        ----------
        x, v : ndarray
            Position (mm) and velocity (mm/s).

        Returns
        -------
        ndarray
        """
        d = x - self.surface
        if self.model == "kelvin-voigt":
            p = self.params
            return self.bias + np.where(d > 0, p["k_c"] * d + p["b_c"] * v, 0.0)
        return self.bias + _hc_force(d, v, self.params["k"], self.params["n"], self.params["alpha"])


def _hc_force(d, v, k, n, alpha):
    dp = np.maximum(d, 0.0)
    return np.maximum(0.0, k * dp**n * (1.0 + 1.5 * alpha * v))


def savgol_velocity(t: np.ndarray, x: np.ndarray) -> np.ndarray:
    """dx/dt by a Savitzky-Golay filter (:data:`SAVGOL_WINDOW`, :data:`SAVGOL_ORDER`).

    Parameters
    ----------
    t, x : ndarray
        Time (s) and position (mm); the median sample interval is used.

    Returns
    -------
    ndarray
        Velocity (mm/s), smoothed: attenuated and delayed at high frequency.
    """
    from scipy.signal import savgol_filter

    window = min(SAVGOL_WINDOW, len(x) - (1 - len(x) % 2))
    dt = float(np.median(np.diff(t)))
    return savgol_filter(x, window, min(SAVGOL_ORDER, window - 1), deriv=1, delta=dt)


def _kv_at(s: float, x, v, f):
    """(bias, k_c, b_c, rss) of eq. (5) with the surface at s."""
    c = x > s
    free = ~c
    if free.sum() < 2 or c.sum() < 3:
        return math.nan, math.nan, math.nan, math.inf
    bias = float(f[free].mean())
    a = np.column_stack((x[c] - s, v[c]))
    y = f[c] - bias
    coef, *_ = np.linalg.lstsq(a, y, rcond=None)
    rss = float(((f[free] - bias) ** 2).sum() + ((y - a @ coef) ** 2).sum())
    return bias, float(coef[0]), float(coef[1]), rss


def fit_kelvin_voigt(x, v, f, bracket: tuple[float, float], grid: int = 81) -> Fit:
    """Eq. (5) by least squares, the surface by a profile search in ``bracket``.

    Parameters
    ----------
    x, v, f : ndarray
        Position (mm), velocity (mm/s), force (N).
    bracket : (float, float)
        Where the surface is sought (mm).
    grid : int
        Grid points before the bounded refinement (0: the refinement alone).

    Returns
    -------
    Fit
    """
    from scipy.optimize import minimize_scalar

    lo, hi = bracket
    if grid:
        ss = np.linspace(lo, hi, grid)
        rss = [_kv_at(s, x, v, f)[3] for s in ss]
        i = int(np.argmin(rss))
        step = (hi - lo) / (grid - 1)
        lo, hi = ss[i] - step, ss[i] + step
    r = minimize_scalar(
        lambda s: _kv_at(s, x, v, f)[3], bounds=(lo, hi), method="bounded",
        options={"xatol": 1e-6 * max(1.0, abs(hi - lo))},
    )  # fmt: skip
    s = float(r.x)
    bias, k_c, b_c, rss = _kv_at(s, x, v, f)
    return Fit("kelvin-voigt", {"k_c": k_c, "b_c": b_c}, bias, s, rss, len(f))


def fit_hunt_crossley(x, v, f, starts, bracket: tuple[float, float]) -> Fit:
    """Hunt-Crossley by nonlinear least squares (``scipy.optimize.least_squares``).

    Parameters
    ----------
    x, v, f : ndarray
        Position (mm), velocity (mm/s), force (N).
    starts : list of (bias, s, k, n, alpha)
        Starting points; the best result is kept.
    bracket : (float, float)
        Bounds of the surface (mm).

    Returns
    -------
    Fit
    """
    from scipy.optimize import least_squares

    lo, hi = bracket

    def res(p):
        return p[0] + _hc_force(x - p[1], v, math.exp(p[2]), p[3], p[4]) - f

    best = None
    for b0, s0, k0, n0, a0 in starts:
        p0 = [b0, min(max(s0, lo), hi), math.log(max(k0, 1e-9)), min(max(n0, 1.0), 3.0), a0]
        p0[4] = min(max(p0[4], 0.0), 1.0)
        r = least_squares(
            res, p0, bounds=([-np.inf, lo, -30.0, 1.0, 0.0], [np.inf, hi, 30.0, 3.0, 1.0]),
            x_scale="jac", max_nfev=400,
        )  # fmt: skip
        if best is None or r.cost < best.cost:
            best = r
    p = best.x
    params = {"k": math.exp(p[2]), "n": float(p[3]), "alpha": float(p[4])}
    return Fit("hunt-crossley", params, float(p[0]), float(p[1]), 2 * float(best.cost), len(f))


def contact_segments(contact: np.ndarray) -> list[tuple[int, int]]:
    """The runs of contact samples, as [start, stop) index pairs.

    Parameters
    ----------
    contact : ndarray of bool
        The contact flag of each sample.

    Returns
    -------
    list of (int, int)
    """
    c = np.concatenate(([0], contact.astype(np.int8), [0]))
    edges = np.flatnonzero(np.diff(c))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True))


@dataclass(frozen=True)
class IdentifyResult:
    """What ``hforce identify`` found (the JSON's ``identify``).

    Attributes
    ----------
    source : str
        The log's name.
    model : str
        The chosen contact model (a registry name).
    fits : dict
        Model name -> :class:`Fit`, both models.
    ci : dict
        Model name -> {param: (lo, hi)} at ``level`` (the chosen model, and
        Kelvin-Voigt always).
    level : float
        The confidence level of ``ci``.
    box : dict or None
        {k_c: (lo, hi), b_c: (lo, hi)} at the ``--box`` level, or None.
    box_level : float or None
        That level.
    noise_sigma, residual_rms : float
        Free-air force sd and the chosen fit's rms residual (N).
    n_samples, n_contact_samples, n_segments : int
        Samples, contact samples and contact segments.
    surfaces_log : dict
        Model name -> its surface in the log's position units and sign.
    f_c_d : float
        The median steady contact force (N), the set-point written by ``-o``.
    rate : float
        The log's sample rate (Hz), 1 / median interval.
    velocity : str
        ``log`` or ``savgol`` (where v came from).
    bootstrap : str
        ``segments`` or ``residuals``.
    n_boot, seed : int
        Bootstrap replicates and their seed.
    t, x, v, f : ndarray
        The samples (mm, mm/s, N, s), for the plot.
    """

    source: str
    model: str
    fits: dict
    ci: dict
    level: float
    box: dict | None
    box_level: float | None
    noise_sigma: float
    residual_rms: float
    n_samples: int
    n_contact_samples: int
    n_segments: int
    surfaces_log: dict
    f_c_d: float
    rate: float
    velocity: str
    bootstrap: str
    n_boot: int
    seed: int
    t: np.ndarray = field(repr=False, compare=False)
    x: np.ndarray = field(repr=False, compare=False)
    v: np.ndarray = field(repr=False, compare=False)
    f: np.ndarray = field(repr=False, compare=False)

    @property
    def fit(self) -> Fit:
        """The chosen model's fit."""
        return self.fits[self.model]

    def to_dict(self) -> dict:
        """The JSON's ``identify``: model, params, ci, fit quality, alternatives.

        Returns
        -------
        dict
        """
        fit = self.fit
        alternatives = {}
        for name, other in self.fits.items():
            if name == self.model:
                continue
            alternatives[name] = {
                "params": dict(other.params),
                "ci": {k: list(v) for k, v in self.ci.get(name, {}).items()} or None,
                "bias": other.bias,
                "surface": self.surfaces_log[name],
                "residual_rms": math.sqrt(other.rss / other.n),
                "aic": other.aic,
                "bic": other.bic,
            }
        return {
            "model": self.model,
            "params": dict(fit.params),
            "ci": {k: list(v) for k, v in self.ci[self.model].items()},
            "level": self.level,
            "residual_rms": self.residual_rms,
            "noise_sigma": self.noise_sigma,
            "bias": fit.bias,
            "surface": self.surfaces_log[self.model],
            "n_samples": self.n_samples,
            "n_contact_samples": self.n_contact_samples,
            "n_segments": self.n_segments,
            "aic": fit.aic,
            "bic": fit.bic,
            "alternatives": alternatives,
            "f_c_d": self.f_c_d,
            "rate": self.rate,
            "velocity": self.velocity,
            "bootstrap": self.bootstrap,
            "n_boot": self.n_boot,
            "seed": self.seed,
            "box": {k: list(v) for k, v in self.box.items()} if self.box else None,
        }

    def to_config_mapping(self, f_c_d: float | None = None) -> dict:
        """The environment file ``-o`` writes: environment, setpoint, controller.rate, sensor.bias.

        Parameters
        ----------
        f_c_d : float, optional
            The set-point; default :attr:`f_c_d`, the median steady contact force.

        Returns
        -------
        dict
            A config mapping (:func:`~hybridforce.config.load.dump_config_yaml`).
        """
        kv = self.fits["kelvin-voigt"].params

        def clamp(v, lo, hi):
            return float(min(max(v, lo), hi))

        env: dict = {}
        if self.box is not None:
            env["k_c"] = [clamp(v, 1e-4, 1e7) for v in self.box["k_c"]]
            env["b_c"] = [clamp(v, 1e-6, 1e4) for v in self.box["b_c"]]
        else:
            env["k_c"] = clamp(kv["k_c"], 1e-4, 1e7)
            env["b_c"] = clamp(kv["b_c"], 1e-6, 1e4)
        env["model"] = self.model
        if self.model == "hunt-crossley":
            p = self.fit.params
            env["k"] = clamp(p["k"], 1e-6, 1e9)
            env["n"] = clamp(p["n"], 1.0, 3.0)
            env["alpha"] = clamp(p["alpha"], 0.0, 1.0)
        return {
            "environment": env,
            "setpoint": {"f_c_d": clamp(self.f_c_d if f_c_d is None else f_c_d, 1e-6, 1e6)},
            "controller": {"rate": clamp(self.rate, 1.0, 1e7)},
            "sensor": {"bias": clamp(self.fit.bias, -1e6, 1e6)},
        }


def _bad(log: ContactLog, line, expected: str, found: str) -> ConfigError:
    return ConfigError(Problem(log.source, "", expected, found, line=line))


def _fit_both(x, v, f, bracket, kv0: Fit | None = None, hc0: Fit | None = None, which=None):
    """Both fits (``which``: the models to fit), from a previous fit when given (bootstrap)."""
    out = {}
    if which is None or "kelvin-voigt" in which:
        if kv0 is None:
            out["kelvin-voigt"] = fit_kelvin_voigt(x, v, f, bracket)
        else:
            w = 0.05 * (bracket[1] - bracket[0])
            br = (max(bracket[0], kv0.surface - w), min(bracket[1], kv0.surface + w))
            out["kelvin-voigt"] = fit_kelvin_voigt(x, v, f, br, grid=11)
    if which is None or "hunt-crossley" in which:
        if hc0 is None:
            kv = out["kelvin-voigt"]
            starts = []
            for s in (kv.surface, kv.surface - 0.1 * (bracket[1] - bracket[0])):
                d = np.maximum(x - s, 0.0)
                c = d > 0
                y = f[c] - kv.bias
                dn = d[c] ** 1.5
                k0 = float((dn @ y) / max(dn @ dn, 1e-300)) if c.any() else 1.0
                fmed = float(np.median(np.abs(y))) if c.any() else 1.0
                a0 = max(kv.params["b_c"], 0.0) / (1.5 * max(fmed, 1e-9))
                starts.append((kv.bias, s, max(k0, 1e-6), 1.5, min(a0, 0.5)))
        else:
            p = hc0.params
            starts = [(hc0.bias, hc0.surface, p["k"], p["n"], p["alpha"])]
        out["hunt-crossley"] = fit_hunt_crossley(x, v, f, starts, bracket)
    return out


def identify(
    log: ContactLog,
    model: str = "auto",
    seed: int = 0,
    n_boot: int = 200,
    level: float = 0.95,
    box_level: float | None = None,
) -> IdentifyResult:
    """Identify the contact of a log: surface, bias, both models, the better one, CIs.

    Parameters
    ----------
    log : ContactLog
        The checked log (:func:`~hybridforce.config.log_file.read_log`).
    model : str
        ``auto`` (the lower BIC), ``kelvin-voigt`` or ``hunt-crossley``.
    seed : int
        Seed of the bootstrap: one seed, one answer.
    n_boot : int
        Bootstrap replicates.
    level : float
        Confidence level of the reported intervals.
    box_level : float, optional
        Also the k_c, b_c intervals at this level (``--box``).

    Returns
    -------
    IdentifyResult

    Raises
    ------
    ConfigError
        No contact, or fewer than :data:`MIN_CONTACT_SAMPLES` contact samples.
    """
    t, x, f = log.t, log.x, log.f
    velocity = "log" if log.v is not None else "savgol"
    v = log.v if log.v is not None else savgol_velocity(t, x)
    n = len(f)
    if n < MIN_CONTACT_SAMPLES + 5:
        raise _bad(
            log, int(log.lines[-1]), f"at least {MIN_CONTACT_SAMPLES} contact samples",
            f"{n} samples in all",
        )  # fmt: skip
    far = x <= np.quantile(x, 0.1)
    bias0 = float(np.median(f[far]))
    sigma0 = 1.4826 * float(np.median(np.abs(f[far] - bias0)))
    span = float(f.max() - bias0)
    thr = bias0 + max(6.0 * sigma0, 0.05 * span)
    hit = f > thr
    if span <= 0 or hit.sum() < MIN_CONTACT_SAMPLES:
        line = int(log.lines[np.flatnonzero(hit)[0]]) if hit.any() else int(log.lines[-1])
        raise _bad(
            log, line, f"at least {MIN_CONTACT_SAMPLES} contact samples (force above the "
            "free-air level)", f"{int(hit.sum())}" + (" (no contact)" if not hit.any() else ""),
        )  # fmt: skip
    s0 = float(x[hit].min())
    big = float(x.max() - s0)
    bracket = (s0 - 0.5 * big, s0 + 0.1 * big)
    fits = _fit_both(x, v, f, bracket)
    chosen = model if model != "auto" else min(fits, key=lambda m: fits[m].bic)
    fit = fits[chosen]
    contact = x > fit.surface
    n_contact = int(contact.sum())
    if n_contact < MIN_CONTACT_SAMPLES:
        i = np.flatnonzero(contact)
        line = int(log.lines[i[0]]) if i.size else int(log.lines[-1])
        raise _bad(log, line, f"at least {MIN_CONTACT_SAMPLES} contact samples", f"{n_contact}")
    segments = contact_segments(contact)
    free = ~contact
    noise = float(np.std(f[free], ddof=1)) if free.sum() >= 3 else math.nan
    resid = f - fit.predict(x, v)
    rms = float(math.sqrt(np.mean(resid**2)))
    if not math.isfinite(noise):
        noise = rms

    # bootstrap
    which = {"kelvin-voigt", chosen}
    rng = np.random.default_rng(seed)
    kind = "segments" if len(segments) >= MIN_SEGMENTS else "residuals"
    if kind == "segments":
        cuts = [0] + [(a[1] + b[0]) // 2 for a, b in zip(segments, segments[1:])] + [n]
        pieces = [np.arange(a, b) for a, b in zip(cuts, cuts[1:])]
    fitted = fit.predict(x, v)
    draws: dict[str, list] = {m: [] for m in which}
    for _ in range(n_boot):
        if kind == "segments":
            idx = np.concatenate([pieces[i] for i in rng.integers(0, len(pieces), len(pieces))])
            xb, vb, fb = x[idx], v[idx], f[idx]
        else:
            xb, vb, fb = x, v, fitted + resid[rng.integers(0, n, n)]
        try:
            bf = _fit_both(xb, vb, fb, bracket, fits["kelvin-voigt"], fits["hunt-crossley"], which)
        except (ValueError, np.linalg.LinAlgError):
            continue
        for m in which:
            draws[m].append([bf[m].params[k] for k in MODEL_KEYS[m]])

    def intervals(m, lev):
        d = np.asarray(draws[m], dtype=float)
        if d.size == 0:
            return {k: (math.nan, math.nan) for k in MODEL_KEYS[m]}
        q = np.nanquantile(d, [(1 - lev) / 2, (1 + lev) / 2], axis=0)
        return {k: (float(q[0, j]), float(q[1, j])) for j, k in enumerate(MODEL_KEYS[m])}

    ci = {m: intervals(m, level) for m in which}
    box = intervals("kelvin-voigt", box_level) if box_level is not None else None

    # the steady contact force: contact samples moving slowly
    fc = f[contact] - fit.bias
    slow = np.abs(v[contact]) <= 0.1 * np.quantile(np.abs(v[contact]), 0.95)
    f_c_d = float(np.median(fc[slow] if slow.sum() >= 5 else fc))
    rate = float(f"{1.0 / float(np.median(np.diff(t))):.9g}")
    return IdentifyResult(
        log.source, chosen, fits, ci, level, box, box_level, noise, rms, n, n_contact,
        len(segments), {m: log.to_log_units(q.surface) for m, q in fits.items()}, f_c_d, rate, velocity, kind, n_boot,
        seed, t, x, v, f,
    )  # fmt: skip
