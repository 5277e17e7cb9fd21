"""Sampled, noisy closed loop, vectorised across runs: the run under Theorem 6.4 and Fig. 9.

The controller runs at ``rate`` Hz with a zero-order hold. At each sample it
sees the true contact force and position plus independent Gaussian noise
(``sigma`` in N, ``sigma_x`` in mm); the switching logic and both controllers
use only these measured values. Between samples the plant flows exactly
under the held input: x2' = u - f_c(x), which is affine on each side of the
surface, so each interval is integrated in closed form and the surface
crossing inside it is located by bisection on the closed form, on the runs
that cross only. Every run flows for the same sample period, so the closed
form's exponentials and cosines are computed once per sample (a 0-d time
broadcast over the runs: the same numbers as elementwise).

All runs advance together as numpy arrays. Noise comes from
``numpy.random.default_rng(SeedSequence([seed, *key]))``, so a result depends
only on the seed and the key, never on the machine or on ``jobs``. The study
of many such runs is :mod:`hybridforce.studies.noise`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hybridforce.core.closed_form import affine_states
from hybridforce.core.laws import LAWS, switching_law
from hybridforce.core.model import LoopParams
from hybridforce.core.robot import Robot
from hybridforce.simulation.options import RunOptions, run_options
from hybridforce.simulation.results import (
    Event,
    HybridArc,
    Metrics,
    SimulationResult,
    Termination,
    credible_settling,
    termination_message,
)
from hybridforce.simulation.robot_loop import simulate_robot

__all__ = ["SAMPLED_LAWS", "SampledRuns", "run_sampled", "sampled_result", "simulate_sampled"]


#: Every registered law runs in the sampled loop (through its vectorised ``decide``).
SAMPLED_LAWS = tuple(LAWS)


@dataclass(frozen=True, eq=False)
class SampledRuns:
    """Outcome of ``runs`` sampled runs (arrays of shape (runs,)), plus traces of run 0.

    Attributes
    ----------
    bounces, switches : int arrays
        Returns to x1 < 0 after first contact; changes of q.
    free_air_switches : int array
        Switches to force control (q = 1) at a sample where the true x1 < 0:
        the law detected a contact that was not there (a false detection).
    peak_force : float array
        Largest true f_c seen (N), at samples and surface crossings.
    err_mean, err_sd : float arrays
        Mean and sd of the true f_c - f_c_d over the last second (N).
    impact_velocity : float array
        x2 at the first crossing into x1 >= 0 (NaN if none).
    min_force : float array
        Smallest true f_c seen in contact (N; +inf if never in contact).
    final_x, final_q : arrays
    diverged : bool array
        The state became non-finite (NaN or inf): the loop diverged. The run's
        numbers are then NaN from that sample on.
    reached_j_max : bool array
        The run stopped at ``j_max`` switches (Zeno/chattering), if a limit was set.
    trace_t, trace_x, trace_q, trace_f : arrays
        Samples of the first ``trace`` runs, shape (trace, n) (or empty); they
        end early at the sample where every run diverged or reached ``j_max``.
    """

    bounces: np.ndarray
    switches: np.ndarray
    free_air_switches: np.ndarray
    peak_force: np.ndarray
    err_mean: np.ndarray
    err_sd: np.ndarray
    impact_velocity: np.ndarray
    min_force: np.ndarray
    final_x: np.ndarray
    final_q: np.ndarray
    diverged: np.ndarray
    reached_j_max: np.ndarray
    trace_t: np.ndarray
    trace_x: np.ndarray
    trace_q: np.ndarray
    trace_f: np.ndarray


def _step(x1, x2, u, side, t, k_c, b_c, euler, every=None):
    """Advance by t (array) on the region given by ``side`` (bool array), per unit mass.

    ``every``: ``side.all()``, when the caller knows it.
    """
    if euler:
        f = np.where(side, k_c * x1 + b_c * x2, 0.0)
        return x1 + t * x2, x2 + t * (u - f)
    if side.all() if every is None else every:  # every run in contact: the contact piece only
        return affine_states(k_c, b_c, u, x1, x2, t)
    if not side.any():
        return affine_states(0.0, 0.0, u, x1, x2, t)
    a1, a2 = affine_states(k_c, b_c, u, x1, x2, t)
    f1, f2 = affine_states(0.0, 0.0, u, x1, x2, t)
    return np.where(side, a1, f1), np.where(side, a2, f2)


def run_sampled(
    p: LoopParams,
    x0: tuple[float, float] | np.ndarray,
    q0: int = 0,
    *,
    law: str = "hybrid",
    runs: int = 1,
    t_max: float = 10.0,
    rate: float = 1000.0,
    sigma: float = 0.0,
    sigma_x: float = 0.0,
    seed: int = 0,
    key: tuple[int, ...] = (),
    integrator: str = "exact",
    trace: int = 0,
    j_max: int | None = None,
    robot=None,
) -> SampledRuns:
    """Simulate ``runs`` sampled closed loops at once (Kelvin-Voigt contact, eq. (5)).

    A run whose state becomes non-finite is marked ``diverged``; the loop
    stops early once every run has diverged (or reached ``j_max``).

    Parameters
    ----------
    p : LoopParams
        The loop: gains, thresholds, k_c, b_c, mass, and u_max (without ``robot``).
    x0 : (2,) or (runs, 2) array
        Initial states (mm, mm/s); one per run, or one for all.
    q0 : int
        Initial logic state.
    law : str
        A law of :data:`hybridforce.core.laws.LAWS`; it decides on the measured
        values (:meth:`~hybridforce.core.laws.SwitchingLaw.decide`).
    runs : int
        Number of runs, each with its own noise.
    t_max : float
        Length of each run (s); it has round(t_max * rate) samples.
    rate : float
        Controller rate (Hz), zero-order hold.
    sigma, sigma_x : float
        Standard deviations of the force (N) and position (mm) noise.
    seed : int or numpy.random.SeedSequence
        Seed; with ``key`` it fixes every noise sample (a SeedSequence is
        used as it is, and ``key`` is ignored).
    key : tuple of int
        Appended to ``seed`` in the SeedSequence (e.g. the indices of a
        noise cell's law and sigma), so that each key gets noise of its own.
    integrator : {"exact", "euler"}
        "exact": closed-form flow between samples; "euler": one explicit
        Euler step per sample (the naive simulation, for comparison only).
    trace : int
        Number of runs whose samples are kept (for plots and single runs).
    j_max : int, optional
        Switch limit of a single run (``runs == 1``): the run stops at the
        sample where its ``j_max``-th switch happens, as the exact simulator
        stops at its ``j_max``-th jump. ``None``: no limit.
    robot : Robot, optional
        The robot's sensor bias, filter, actuator limit and delay
        (:mod:`hybridforce.core.robot`), with the semantics of
        :mod:`hybridforce.simulation.robot_loop`; its rate is ``rate`` (Kelvin-Voigt contact).

    Returns
    -------
    SampledRuns
        Per-run outcomes (arrays of shape (runs,)) and the samples of the
        first ``trace`` runs.

    Raises
    ------
    ValueError
        When ``j_max`` is given with ``runs`` != 1.
    """
    sw = switching_law(law, p)
    if j_max is not None and runs != 1:
        raise ValueError("j_max applies to a single run (runs == 1)")
    with np.errstate(all="ignore"):  # a diverging run is reported, not warned about
        return _run_sampled(
            p, x0, q0, sw, runs, t_max, rate, sigma, sigma_x, seed, key, integrator, trace, j_max,
            robot,
        )  # fmt: skip


def _run_sampled(
    p, x0, q0, sw, runs, t_max, rate, sigma, sigma_x, seed, key, integrator, trace, j_max,
    robot=None,
) -> SampledRuns:  # fmt: skip
    """The loop of :func:`run_sampled`."""
    if isinstance(seed, np.random.SeedSequence):  # a chunk of a noise cell (noise_study)
        rng = np.random.default_rng(seed)
    else:
        rng = np.random.default_rng(np.random.SeedSequence([int(seed), *[int(k) for k in key]]))
    ctrl = sw.controllers()
    two_modes = sorted(ctrl) == [0, 1]
    h = 1.0 / rate
    n = int(round(t_max * rate))
    X = np.broadcast_to(np.asarray(x0, dtype=float), (runs, 2))
    x1, x2 = X[:, 0].copy(), X[:, 1].copy()
    kc, bc, fd, m = p.k_c, p.b_c, p.f_c_d, p.mass
    ks, bs = kc / m, bc / m  # the flow of m x2' = u - f_c, per unit mass
    # the robot's sensor and actuator (robot.py): bias, filter, limit, delay
    bias = 0.0 if robot is None else robot.bias
    u_max = p.u_max if robot is None else robot.u_max
    filt = None if robot is None or robot.filter.ideal else robot.filter
    alpha = 1.0 if filt is None else filt.alpha(rate)
    delay = 0.0 if robot is None else robot.delay_at(rate)
    d_whole = int(math.floor(delay * rate + 1e-9))
    d_frac = delay - d_whole * h
    d_frac = 0.0 if d_frac < 1e-9 * h else d_frac
    sent = np.zeros((d_whole + 2, runs))  # ring of the commands u_k, slot k % (d_whole + 2)
    y = np.zeros(runs)
    ring = None if filt is None or filt.kind != "moving-average" else np.zeros((filt.samples, runs))
    total = np.zeros(runs)
    # on the surface (x1 = 0) the side is the one the flow goes to, as the exact engine classifies
    a0 = ctrl[int(q0)](x1, x2, np.where(x1 >= 0.0, kc * x1 + bc * x2, 0.0)) - kc * x1 - bc * x2
    side = (x1 > 0.0) | ((x1 == 0.0) & ((x2 > 0.0) | ((x2 == 0.0) & (a0 >= 0.0))))
    q = np.full(runs, int(q0))
    touched = side.copy()
    bounces = np.zeros(runs, dtype=int)
    switches = np.zeros(runs, dtype=int)
    false_up = np.zeros(runs, dtype=int)  # switches to kappa_F while the true x1 < 0
    peak = np.where(side, kc * x1 + bc * x2, 0.0)
    low = np.where(side, kc * x1 + bc * x2, np.inf)
    impact = np.full(runs, np.nan)
    last = max(0, n - int(round(rate)))
    esum = np.zeros(runs)
    esq = np.zeros(runs)
    ecount = 0
    euler = integrator == "euler"
    tr = min(trace, runs)
    tx = np.empty((tr, n + 1, 2))
    tq = np.empty((tr, n + 1), dtype=int)
    tf = np.empty((tr, n + 1))
    diverged = np.zeros(runs, dtype=bool)
    limited = np.zeros(runs, dtype=bool)
    end = n

    def flow(x1, x2, side, a, dur):
        """Flow for dur (s) under the unit-mass input a, splitting at surface crossings."""
        nonlocal impact, bounces, touched, peak, low
        if not euler and dur > 0.0 and side.all():  # the common case: all in contact, none leaves
            y1, y2 = affine_states(ks, bs, a, x1, x2, dur)
            if not (y1 < 0.0).any():
                return y1, y2, side
        rem = np.full(runs, dur)
        for it in range(4):
            every = bool(side.all())
            # the first pass flows every run for the same dur: its closed-form coefficients
            # are computed once (a 0-d t, the same numbers as elementwise)
            y1, y2 = _step(x1, x2, a, side, dur if it == 0 else rem, ks, bs, euler, every)
            cross = (y1 < 0.0 if every else np.where(side, y1 < 0.0, y1 >= 0.0)) & (rem > 0)
            if not euler and not every:  # (a dip needs a run in free flight)
                # free flight can rise through the surface and fall back within the period
                tv = np.where(a < 0, -x2 / np.where(a < 0, a, -1.0), -1.0)
                dip = (
                    (~side)
                    & (~cross)
                    & (rem > 0)
                    & (tv > 0)
                    & (tv < rem)
                    & (x1 + x2 * tv + 0.5 * a * tv * tv >= 0.0)
                )
                cross_end = np.where(dip, tv, rem)
                cross = cross | dip
            else:
                cross_end = rem
            if not cross.any():
                return y1, y2, side
            # bisection on the runs that cross only (elementwise: the same numbers as on all)
            ic = np.nonzero(cross)[0]
            cx1, cx2, ca, cs = x1[ic], x2[ic], np.broadcast_to(a, (runs,))[ic], side[ic]
            lo = np.zeros(ic.size)
            hi = cross_end[ic]
            for _b in range(60):
                mid = 0.5 * (lo + hi)
                m1, _ = _step(cx1, cx2, ca, cs, mid, ks, bs, euler)
                past = np.where(cs, m1 < 0.0, m1 >= 0.0)
                hi = np.where(past, mid, hi)
                lo = np.where(past, lo, mid)
            tau = rem.copy()
            tau[ic] = hi
            z1, z2 = _step(x1, x2, a, side, tau, ks, bs, euler)
            entering = cross & ~side
            leaving = cross & side
            impact = np.where(entering & np.isnan(impact) & (x1 < 0), z2, impact)
            bounces += leaving & touched
            touched |= entering
            z1 = np.where(cross, 0.0, z1)
            peak = np.maximum(peak, np.where(entering, bc * z2, 0.0))
            low = np.minimum(low, np.where(leaving, bc * z2, np.inf))
            side = np.where(cross, ~side, side)
            x1, x2 = z1, z2
            rem = np.where(cross, rem - tau, 0.0)
            if not (rem > 0).any():
                return x1, x2, side
        x1, x2 = _step(x1, x2, a, side, rem, ks, bs, euler)
        return x1, x2, side

    def force(x1, x2, side, every):
        f = kc * x1 + bc * x2
        return f if every else np.where(side, f, 0.0)

    every = bool(side.all())
    f_true = force(x1, x2, side, every)
    for k in range(n + 1):
        diverged |= ~(np.isfinite(x1) & np.isfinite(x2))
        if tr:
            tx[:, k, 0], tx[:, k, 1], tf[:, k] = x1[:tr], x2[:tr], f_true[:tr]
        if k >= last:
            e = f_true - fd
            esum += e
            esq += e * e
            ecount += 1
        if k == n or diverged.all():
            if tr:
                tq[:, k] = q[:tr]
            end = k
            break
        f_m = f_true + sigma * rng.standard_normal(runs) if sigma > 0 else f_true
        x1_m = x1 + sigma_x * rng.standard_normal(runs) if sigma_x > 0 else x1
        if bias:
            f_m = f_m + bias
        if filt is not None:  # settled on the first reading, as sampled.py's sensor
            if ring is not None:
                if k == 0:
                    ring[:] = f_m
                    total = f_m * filt.samples
                else:
                    slot = k % filt.samples
                    total = total + f_m - ring[slot]
                    ring[slot] = f_m
                    if k % 1024 == 0:
                        total = ring.sum(axis=0)
                f_m = total / filt.samples
            else:
                y = f_m if k == 0 else y + alpha * (f_m - y)
                f_m = y
        qn = sw.decide(q, x1_m, x2, f_m)
        switched = qn != q
        if switched.any():
            switches += switched
            false_up += switched & (qn == 1) & ~side
        q = qn
        if tr:
            tq[:, k] = q[:tr]
        if j_max is not None and switches[0] >= j_max:
            limited[:] = True
            end = k
            break
        if two_modes:  # kappa_F where q = 1, kappa_P elsewhere, on the measured values
            u = np.where(q == 1, ctrl[1](x1_m, x2, f_m), ctrl[0](x1_m, x2, f_m))
        else:
            u = np.zeros(runs)
            for mode, c in ctrl.items():  # each mode's controller, on the measured values
                u = np.where(q == mode, c(x1_m, x2, f_m), u)
        if math.isfinite(u_max):
            u = np.clip(u, -u_max, u_max)
        if robot is None or (d_whole == 0 and d_frac == 0.0):
            x1, x2, side = flow(x1, x2, side, u / m if m != 1.0 else u, h)
        else:
            size = d_whole + 2
            sent[k % size] = u
            now = sent[max(0, k - d_whole) % size] if k >= d_whole else sent[0]
            if d_frac > 0.0:
                prev = sent[(k - d_whole - 1) % size] if k >= d_whole + 1 else sent[0]
                x1, x2, side = flow(x1, x2, side, prev / m, d_frac)
                x1, x2, side = flow(x1, x2, side, now / m, h - d_frac)
            else:
                x1, x2, side = flow(x1, x2, side, now / m, h)
        every = bool(side.all())
        f_true = force(x1, x2, side, every)  # the next sample's true force
        peak = np.maximum(peak, f_true)
        low = np.minimum(low, f_true if every else np.where(side, f_true, np.inf))
    if ecount:
        mean = esum / ecount
        sd = np.sqrt(np.maximum(esq / ecount - mean * mean, 0.0))
    else:  # stopped before the last second
        mean = sd = np.full(runs, np.nan)
    mean = np.where(diverged, np.nan, mean)
    sd = np.where(diverged, np.nan, sd)
    m = end + 1
    return SampledRuns(
        bounces=bounces, switches=switches, free_air_switches=false_up, peak_force=peak, err_mean=mean, err_sd=sd, impact_velocity=impact,
        min_force=low, final_x=np.column_stack([x1, x2]), final_q=q, diverged=diverged, reached_j_max=limited,
        trace_t=np.arange(m) * h if tr else np.empty(0), trace_x=tx[:, :m], trace_q=tq[:, :m], trace_f=tf[:, :m],
    )  # fmt: skip


def simulate_sampled(
    params: LoopParams,
    x0: tuple[float, float] = (-1.0, 0.0),
    q0: int = 0,
    options: RunOptions | None = None,
    **changes,
) -> SimulationResult:
    """The ``sampled`` method of :func:`hybridforce.simulation.driver.simulate`: one run of the robot's loop.

    A thin adapter to :func:`hybridforce.simulation.robot_loop.simulate_robot`: without a
    ``robot`` it is the paper's loop (its mass and u_max) sampled at ``rate``.

    Parameters
    ----------
    params : LoopParams
        The loop.
    x0 : (float, float)
        Initial state (mm, mm/s).
    q0 : int
        Initial mode.
    options : RunOptions, optional
        How the run is made (:class:`~hybridforce.simulation.options.RunOptions`):
        without ``robot`` it is the paper's loop (the loop's mass and u_max)
        sampled at ``rate`` on ``contact``; a robot's own rate wins over
        ``rate``. ``dense`` is ignored (the samples are the dense output) and
        ``stop`` is not supported (the sampled loop has no early stop).
    **changes
        Fields of ``options`` to change.

    Returns
    -------
    SimulationResult
    """

    o = run_options(options, changes)
    robot = o.robot
    if robot is None:
        name = o.contact if isinstance(o.contact, str) else o.contact.name
        robot = Robot(mass=params.mass, rate=float(o.rate), u_max=params.u_max, contact=name)
    elif robot.rate is None:
        robot = robot.at_rate(o.rate)
    return simulate_robot(params, robot, x0, q0, o._replace(contact="kelvin-voigt"))


def sampled_result(
    p: LoopParams,
    x0,
    q0: int,
    law: str,
    t_max: float,
    rate: float,
    sigma: float,
    sigma_x: float,
    seed: int,
    f_c_max=None,
    j_max: int | None = None,
):
    """One noisy run as a :class:`~hybridforce.simulation.results.SimulationResult` (method ``sampled``).

    Events are read off the samples: a jump is a change of q between samples,
    a contact/release a change of side. Times are sample times. The run ends
    at t_max, at its ``j_max``-th switch (termination ``j_max``) or at the first
    sample whose state is not finite (termination ``non_finite``).

    Parameters
    ----------
    p : LoopParams
        The loop.
    x0 : (float, float)
        Initial state (mm, mm/s).
    q0 : int
        Initial mode.
    law : str
        A law of :data:`hybridforce.core.laws.LAWS`.
    t_max : float
        Length of the run (s).
    rate : float
        Controller rate (Hz).
    sigma, sigma_x : float
        Standard deviations of the force (N) and position (mm) noise.
    seed : int
        Seed of the noise (:func:`run_sampled`).
    f_c_max : float, optional
        Force limit (N): the metrics say whether the peak force exceeds it.
    j_max : int, optional
        Switch limit; None for none.

    Returns
    -------
    SimulationResult
        The run (contact ``kelvin-voigt``, method ``sampled``), its samples as
        the dense output, its message saying rate, noise and seed.
    """

    r = run_sampled(
        p,
        x0,
        q0,
        law=law,
        runs=1,
        t_max=t_max,
        rate=rate,
        sigma=sigma,
        sigma_x=sigma_x,
        seed=seed,
        trace=1,
        j_max=j_max,
    )
    t, X, Q, F = r.trace_t, r.trace_x[0], r.trace_q[0], r.trace_f[0]
    finite = np.isfinite(X).all(axis=1)
    side = X[:, 0] >= 0
    # a jump at sample k: q changed there (from q0 at k = 0); a contact/release: side changed
    jumped = Q != np.concatenate(([int(q0)], Q[:-1]))
    crossed = np.zeros(len(t), dtype=bool)
    crossed[1:] = (side[1:] != side[:-1]) & finite[1:] & finite[:-1]
    js = np.cumsum(jumped)
    events = []
    for k in np.nonzero(jumped | crossed)[0]:
        x = (float(X[k, 0]), float(X[k, 1]))
        if crossed[k]:
            kind = "contact" if side[k] else "release"
            events.append(Event(float(t[k]), int(js[k] - jumped[k]), kind, x, int(Q[k - 1])))
        if jumped[k]:
            events.append(Event(float(t[k]), int(js[k]), "jump", x, int(Q[k])))
    # the hybrid time domain: the start, both sides of every jump (same t), the end
    pts = [(float(t[0]), 0, X[0], int(q0))]
    for e in events:
        if e.kind == "jump":
            pts += [(e.t, e.j - 1, np.array(e.x), 1 - e.q), (e.t, e.j, np.array(e.x), e.q)]
    pts.append((float(t[-1]), int(js[-1]), X[-1], int(Q[-1])))
    arc = HybridArc(
        t=np.array([a[0] for a in pts]), j=np.array([a[1] for a in pts]), x=np.array([a[2] for a in pts]),
        q=np.array([a[3] for a in pts]), dense_t=t, dense_j=js, dense_x=X, dense_q=Q, dense_f_c=F,
    )  # fmt: skip
    lo, hi = 0.98 * p.f_c_d, 1.02 * p.f_c_d
    outside = np.nonzero(~((F >= lo) & (F <= hi)))[0]
    settle = (
        None
        if (outside.size and outside[-1] == len(F) - 1)
        else (float(t[outside[-1] + 1]) if outside.size else 0.0)
    )
    settle, late = credible_settling(settle, float(t[-1]))
    iv = float(r.impact_velocity[0])
    contact_f = F[side & finite]
    if r.diverged[0]:
        termination = Termination.NON_FINITE
    elif r.reached_j_max[0]:
        termination = Termination.J_MAX
    else:
        termination = Termination.T_MAX
    peak_x1 = float(np.max(X[finite, 0])) if finite.any() else 0.0
    m = Metrics(
        bounced=bool(r.bounces[0] > 0), bounces=int(r.bounces[0]), jumps=int(r.switches[0]),
        impact_velocity=None if math.isnan(iv) else iv, peak_penetration=max(0.0, peak_x1),
        peak_force=float(r.peak_force[0]), exceeds_f_c_max=None if f_c_max is None else bool(r.peak_force[0] > f_c_max),
        force_overshoot=max(0.0, float(r.peak_force[0]) - p.f_c_d) / p.f_c_d if side.any() else None,
        settling_time=settle, final_state=(float(X[-1, 0]), float(X[-1, 1])), final_q=int(Q[-1]),
        final_force=float(F[-1]), termination=termination,
        min_contact_force=float(contact_f.min()) if contact_f.size else None,
        settled_late=late,
    )  # fmt: skip
    how = (
        f"reached t_max = {t_max:g} s after {m.jumps} switch{'' if m.jumps == 1 else 'es'}"
        if termination == "t_max"
        else termination_message(termination, float(t[-1]), m.jumps)
    )
    msg = (
        f"sampled at {rate:g} Hz, sigma = {sigma:g} N, sigma_x = {sigma_x:g} mm, seed {seed}; {how}"
    )
    return SimulationResult(
        params=p, x0=tuple(map(float, x0)), q0=q0, law=law, contact="kelvin-voigt", method="sampled", t_max=t_max,
        j_max=0 if j_max is None else int(j_max), arc=arc, events=tuple(events), metrics=m, message=msg, f_c_max=f_c_max,
    )  # fmt: skip
