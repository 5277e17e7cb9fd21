"""The robot's loop: a sampled, delayed controller on a plant that flows exactly between samples.

A real controller runs at ``rate`` Hz. At each sample t_k = k h (h = 1/rate)
it reads the position and the force sensor, filters the force
(:class:`~hybridforce.core.robot.SensorFilter`), lets the switching law decide on
those measured values (:meth:`~hybridforce.core.laws.SwitchingLaw.settle`),
computes u from the controller of the new mode, saturates it to
[-u_max, u_max] and sends it. The actuator applies it ``delay`` after the
sample and holds it (zero-order hold) until the next command arrives.

Between samples the plant m x1'' = u - f_c flows under a constant u. On an
affine contact model (Kelvin-Voigt, unilateral) every interval is a piece of
closed form, and the surface crossings inside it are located exactly: in
free flight x1 is a quadratic in t (its first root is taken in closed form),
in contact the crossing is the first root of the closed form
(:func:`~hybridforce.core.closed_form.first_up_root`), looked for only where one can lie
(the guard is reached at the end, or has an interior maximum, or the piece
oscillates more than half a period per interval). A non-affine model
(Hunt-Crossley) is integrated by classical RK4 with enough sub-steps per
interval to resolve its contact frequency, and crossings are located on the
sub-steps by bisection; that is checked against scipy at tight tolerance in
the tests.

Measurement model, at each sample: f_meas = filter(f_c + bias + sigma n_k),
x1_meas = x1 + sigma_x n'_k, x2 exact, with n_k, n'_k standard normal draws
from ``numpy.random.default_rng(SeedSequence([seed]))`` (force first). The
filter starts settled on the first measurement; before the first command
arrives (a delay), the actuator holds the first command.

Units are the paper's: mm, s, N; mass in N s^2/mm.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from hybridforce.core.contact import ContactModel, contact_model
from hybridforce.core.laws import switching_law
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
from hybridforce.simulation.robot_block import Block, block_restore, block_state
from hybridforce.simulation.robot_plant import Plant, Sensor, Tape

__all__ = ["RobotRun", "force_scale", "robot_result", "run_robot", "simulate_robot"]

_SETTLE_BAND = 0.02  # as the continuous methods' settling time


@dataclass(frozen=True, eq=False)
class RobotRun:
    """One run of the robot's loop (units: mm, mm/s, N, s).

    Attributes
    ----------
    bounces, jumps : int
        Returns to x1 < 0 after first contact; changes of q.
    impact_velocity : float or None
        x2 at the first crossing into x1 >= 0 from x1 < 0.
    peak_force, peak_penetration : float
        Largest true f_c and x1 (exact on affine contact: interior maxima of
        each interval are found in closed form).
    min_contact_force : float or None
        Smallest true f_c at the samples in contact.
    settling_time : float or None
        Sample time after which the true f_c stays within 2 % of f_c_d, or None.
    final_x : (float, float)
    final_q : int
    final_force : float
    termination : str
        ``t_max``, ``j_max``, ``non_finite``, ``event_limit`` (more than
        100,000 surface crossings within one interval), or with the early
        stops of :func:`run_robot`, ``settled`` or ``bounced``.
    t, x, q, f_true, f_meas, u : ndarray
        The samples (empty unless recorded): time, state (n, 2), mode after
        the decision, true and measured (filtered) force, command sent.
    events : tuple of Event
        Contacts and releases (at their exact times) and jumps (at samples).
    skipped : int
        Samples the run did not step through because :meth:`Block.tail`
        proved that nothing could happen in them (0 when samples are recorded).
    """

    bounces: int
    jumps: int
    impact_velocity: float | None
    peak_force: float
    peak_penetration: float
    min_contact_force: float | None
    settling_time: float | None
    final_x: tuple[float, float]
    final_q: int
    final_force: float
    termination: str
    t: np.ndarray
    x: np.ndarray
    q: np.ndarray
    f_true: np.ndarray
    f_meas: np.ndarray
    u: np.ndarray
    events: tuple[Event, ...]
    skipped: int = 0
    #: The time the run ended (s): t_max, or the sample where it stopped early.
    t_end: float = 0.0

    @property
    def bounced(self) -> bool:
        """Whether the arm left the surface after touching it."""
        return self.bounces > 0


def force_scale(p: LoopParams, f_c_max: float | None) -> float:
    """The force scale (N) a run's stiffness is resolved at (non-affine contact).

    Parameters
    ----------
    p : LoopParams
        The controller and set-point.
    f_c_max : float or None
        The force limit.

    Returns
    -------
    float
        max(3 f_c_d, 3 |gamma2|, f_c_max).
    """
    return max(3.0 * p.f_c_d, 3.0 * abs(p.gamma2), f_c_max or 0.0)


def run_robot(
    p: LoopParams,
    robot: Robot,
    x0: tuple[float, float],
    q0: int = 0,
    options: RunOptions | None = None,
    **changes,
) -> RobotRun:
    """Run the robot's sampled loop from (x0, q0) for t_max seconds.

    Parameters
    ----------
    p : LoopParams
        The controller and the nominal surface (its ``mass`` and ``u_max``
        are taken from ``robot``).
    robot : Robot
        Mass, rate (required), delay, filter, bias, actuator limit.
    x0 : (float, float)
        Initial state (mm, mm/s).
    q0 : int
        Initial mode.
    options : RunOptions, optional
        How the run is made (:class:`~hybridforce.simulation.options.RunOptions`):
        the law (it decides on the measured values), the true surface
        (``contact``: a model instance, else the robot's own), t_max, j_max
        (the run stops at its ``j_max``-th switch), the noise (sigma, sigma_x,
        seed), f_c_max (it sets the stiffness resolved on non-affine contact),
        and the robot loop's own fields (record, record_from, stop_settled,
        stop_on_bounce, fast).
    **changes
        Fields of ``options`` to change.

    Returns
    -------
    RobotRun

    Raises
    ------
    ValueError
        Without a rate.
    """
    o = run_options(options, changes)
    law, t_max, j_max, seed, f_c_max = o.law, o.t_max, o.j_max, o.seed, o.f_c_max
    sigma, sigma_x, record, record_from = o.sigma, o.sigma_x, o.record, o.record_from
    stop_settled, stop_on_bounce, fast = o.stop_settled, o.stop_on_bounce, o.fast
    model = o.contact if isinstance(o.contact, ContactModel) else None
    if robot.rate is None:
        raise ValueError("the sampled loop needs robot.rate (Hz)")
    rate = float(robot.rate)
    h = 1.0 / rate
    n = int(round(t_max * rate))
    if model is None:
        model = contact_model(robot.contact, p.k_c, p.b_c, **dict(robot.contact_params))
    plant = Plant(model, robot.mass, force_scale(p, f_c_max))
    sw = switching_law(law, p)
    ctrl = sw.controllers()
    sensor = Sensor(robot, rate)
    bias, u_max = robot.bias, robot.u_max
    delay = robot.delay_at(rate)
    d_whole = int(math.floor(delay * rate + 1e-9))
    d_frac = delay - d_whole * h
    if d_frac < 1e-9 * h:
        d_frac = 0.0
    rng = np.random.default_rng(np.random.SeedSequence([int(seed)])) if (sigma or sigma_x) else None
    fd = p.f_c_d
    lo_band, hi_band = (1 - _SETTLE_BAND) * fd, (1 + _SETTLE_BAND) * fd

    x1, x2 = float(x0[0]), float(x0[1])
    q = int(q0)
    acc = (ctrl[q](x1, x2, model.kv(x1, x2)) - model.kv(x1, x2)) / robot.mass
    side, contact = model.classify(x1, x2, acc)
    touched = side and contact
    bounces = jumps = 0
    impact = None
    f0 = model.force(x1, x2, contact)
    peak = f0 if contact else 0.0
    pen = max(0.0, x1) if side else 0.0
    low = f0 if contact else math.inf
    last_out = 0.0  # time of the last sample outside the band
    # the commands sent, the last d_whole + 3 only (a run's memory must not grow with t_max);
    # the first one is kept apart: it acts until the first command's delay has passed
    sent: deque[float] = deque(maxlen=d_whole + 3)
    first_u: list[float] = []
    events: list[Event] = []
    tape = Tape()
    termination = Termination.T_MAX
    k = 0
    if stop_settled is not None:
        s_force, s_band, s_window = stop_settled
        s_need = max(int(math.ceil(s_window * rate)), 50)
    calm = 0  # samples in a row at the target force, in force control and in contact
    blk = (
        Block(plant, sw, ctrl, robot, rate, d_whole, d_frac, sensor)
        if fast and rng is None
        else None
    )
    wait = 0  # samples on the scalar path before the next block is tried
    # the tail (:meth:`Block.tail`) ends a run early with its exact end state; it changes no
    # metric, but it keeps no samples and does not count a settling window
    tail_ok = not record and stop_settled is None
    calm_block = False  # the last block ran uneventfully: worth trying the tail
    tail_at = -1  # the sample where the tail's test is due to pass
    skipped = 0
    settle_arg = None if stop_settled is None else (s_force, s_band)
    k = -1
    while k < n:
        k += 1
        if blk is not None and blk.usable and k >= d_whole + 2 and k < n and wait <= 0:
            z = block_state(x1, x2, sensor, sent, blk)
            st = blk._measure(z[:, None], q, contact, 0)[3][0]
            sat = 1 if st > u_max else -1 if st < -u_max else 0
            key = (q, side, contact, sat)
            if blk.key is not None and blk.key != key:  # a new piece after an event: it often
                blk.K = 128  # ends soon (a switch after a contact)
            if tail_ok and ((calm_block and blk.key == key) or k == tail_at):
                zN, j = blk.tail(z, key, n - k, low, peak, pen, (lo_band, hi_band))
                if zN is not None:  # nothing can happen until the end: jump there
                    skipped = n - k
                    block_restore(zN, sensor, blk)
                    x1, x2 = float(zN[0]), float(zN[1])
                    k = n - 1
                    continue
                # the test will pass j samples on (if nothing happens first): stop the block there
                tail_at = k + j if j is not None and j < n - k else -1
                if tail_at > 0:
                    blk.K = max(blk.K, j)
            left = tail_at - k if tail_at > k else n - k
            got = blk.advance(
                z, q, side, contact, sat, k, left, s_need if stop_settled else 0, calm, settle_arg
            )
            calm_block = False
            if got is None:
                wait = 2
            else:
                J, Z, (fj, fmj, uj), (pk, pen_b), calm_b = got
                calm_block = J >= 64
                if blk.cut:
                    wait = 1  # that sample is the scalar path's
                tj = (k + np.arange(J)) * h
                out = (fj < lo_band) | (fj > hi_band)
                if out.any():
                    last_out = float(tj[np.nonzero(out)[0][-1]])
                if contact:
                    low = min(low, float(fj.min()))
                peak, pen = max(peak, pk), max(pen, pen_b)
                if stop_settled is not None:
                    calm = calm_b
                if record:
                    keep = tj >= record_from
                    tape.add_block(
                        tj[keep], Z[0, :J][keep], Z[1, :J][keep], q, fj[keep], fmj[keep], uj[keep]
                    )
                if not first_u:
                    first_u.append(float(uj[0]))
                sent.extend(uj.tolist())
                block_restore(Z[:, J], sensor, blk)
                x1, x2 = float(Z[0, J]), float(Z[1, J])
                k += J - 1
                continue
        wait -= 1
        t = k * h
        f_true = model.force(x1, x2, contact)
        if not (math.isfinite(x1) and math.isfinite(x2)):
            termination = Termination.NON_FINITE
            break
        if not lo_band <= f_true <= hi_band:
            last_out = t
        if contact:
            low = min(low, f_true)
        if stop_settled is not None:
            calm = calm + 1 if (q == 1 and contact and abs(f_true - s_force) <= s_band) else 0
            if calm > s_need:
                termination = Termination.SETTLED
                if record:
                    tape.add(t, x1, x2, q, f_true, tape.last_fm if tape.n else f_true, tape.last_u)
                break
        if k == n:
            if record:
                tape.add(t, x1, x2, q, f_true, tape.last_fm if tape.n else f_true, tape.last_u)
            break
        raw = f_true + bias
        x1m = x1
        if rng is not None:
            if sigma:
                raw += sigma * rng.standard_normal()
            if sigma_x:
                x1m = x1 + sigma_x * rng.standard_normal()
        fm = sensor.read(raw)
        qn = sw.settle(q, x1m, x2, fm, x1m >= 0.0)
        if qn != q:
            q = qn
            jumps += 1
            events.append(Event(t, jumps, "jump", (x1, x2), q))
        u = float(ctrl[q](x1m, x2, fm))
        if u > u_max:
            u = u_max
        elif u < -u_max:
            u = -u_max
        if record and t >= record_from:
            tape.add(t, x1, x2, q, f_true, fm, u)
        if jumps >= j_max:
            termination = Termination.J_MAX
            break
        # the command sent at sample i acts from t_i + delay: in [t_k, t_k + d_frac) the
        # one of sample k - d_whole - 1, then that of k - d_whole (the first before any)
        sent.append(u)
        if not first_u:
            first_u.append(u)
        u_now = sent[-(d_whole + 1)] if k >= d_whole else first_u[0]
        if d_frac > 0.0:
            u_before = sent[-(d_whole + 2)] if k >= d_whole + 1 else first_u[0]
            parts = ((d_frac, u_before), (h - d_frac, u_now))
        else:
            parts = ((h, u_now),)
        t_in = t
        for dt, uc in parts:
            y1, y2, nside, ncontact, crossings, pk, pp = plant.step(x1, x2, side, contact, uc, dt)
            peak, pen = max(peak, pk), max(pen, pp)
            for tc, c1, c2, g, was in crossings:
                tt = t_in + tc
                if g.kind in ("contact", "release"):
                    events.append(Event(tt, jumps, g.kind, (c1, c2), q))
                if g.kind == "contact":
                    if not was and impact is None:
                        impact = c2
                    touched = True
                if was and not g.side and touched:
                    bounces += 1
            x1, x2, side, contact = y1, y2, nside, ncontact
            t_in += dt
        if plant.exhausted:
            termination = Termination.EVENT_LIMIT
            break
        if stop_on_bounce and bounces:
            termination = "bounced"
            break
    final_force = model.force(x1, x2, contact)
    settle = None
    if termination == "t_max" and lo_band <= final_force <= hi_band:
        settle = last_out + h if last_out > 0.0 or not lo_band <= f0 <= hi_band else 0.0
        settle = min(settle, n * h)
    rt, rx, rq, rft, rfm, ru = tape.arrays()
    return RobotRun(
        bounces=bounces, jumps=jumps, impact_velocity=impact, peak_force=peak, peak_penetration=pen,
        min_contact_force=low if math.isfinite(low) else None, settling_time=settle,
        final_x=(x1, x2), final_q=q, final_force=final_force, termination=termination,
        t=rt, x=rx, q=rq, f_true=rft, f_meas=rfm, u=ru,
        events=tuple(events), skipped=skipped, t_end=min(max(k, 0), n) * h,
    )  # fmt: skip


def simulate_robot(
    params: LoopParams,
    robot: Robot,
    x0: tuple[float, float],
    q0: int = 0,
    options: RunOptions | None = None,
    **changes,
) -> SimulationResult:
    """One run of the robot's loop as a :class:`~hybridforce.simulation.results.SimulationResult`.

    The dense output is the samples, with the exact contact and release
    points merged in; jumps happen at samples.

    Parameters
    ----------
    params : LoopParams
        The controller and nominal surface.
    robot : Robot
        The robot (its rate is required).
    x0 : (float, float)
        Initial state (mm, mm/s).
    q0 : int
        Initial mode.
    options : RunOptions, optional
        How the run is made (:func:`run_robot`'s options).
    **changes
        Fields of ``options`` to change.

    Returns
    -------
    SimulationResult
    """
    o = run_options(options, changes)
    # the samples are the dense output: kept only when asked for (o.record), so a run whose
    # output needs none (a verdict, the JSON) does not grow with t_max
    o = o._replace(record_from=0.0)
    return robot_result(params, robot, x0, q0, o, run_robot(params, robot, x0, q0, o))


def robot_result(
    params: LoopParams,
    robot: Robot,
    x0: tuple[float, float],
    q0: int,
    options: RunOptions,
    r: RobotRun,
    *,
    method: str = "sampled",
    contact: str | None = None,
    note: str = "",
) -> SimulationResult:
    """A sampled run (:class:`RobotRun`) as a :class:`~hybridforce.simulation.results.SimulationResult`.

    The shared tail of every sampled loop (hforce's own, and the MuJoCo
    loops): the dense output is the samples with the contact and release
    points merged in, and the metrics are the run's.

    Parameters
    ----------
    params : LoopParams
        The controller and nominal surface.
    robot : Robot
        The robot that ran (its rate and delay place the samples and commands).
    x0 : (float, float)
        Initial state (mm, mm/s).
    q0 : int
        Initial mode.
    options : RunOptions
        The run's options.
    r : RobotRun
        The run.
    method : str
        The method's name in the result (``sampled``, ``mujoco``).
    contact : str, optional
        The contact model's name in the result; default the robot's.
    note : str
        Said after the rate in the message (how the run was made).

    Returns
    -------
    SimulationResult
    """
    o = options
    law, t_max, j_max, f_c_max = o.law, o.t_max, o.j_max, o.f_c_max
    sigma, sigma_x, seed = o.sigma, o.sigma_x, o.seed
    # dense output: the samples, and the exact crossings between them
    t, X, Q, F = r.t, r.x, r.q, r.f_true
    cross = [e for e in r.events if e.kind != "jump"]
    if cross:
        ct = np.array([e.t for e in cross])
        idx = np.searchsorted(t, ct, side="right")
        t = np.insert(t, idx, ct)
        X = np.insert(X, idx, np.array([e.x for e in cross]), axis=0)
        Q = np.insert(Q, idx, np.array([e.q for e in cross]))
        F = np.insert(F, idx, np.array([_force_after(e, params, robot) for e in cross]))
    # what the loop applied and measured, at the same instants: u is the command of the
    # last sample whose delay has passed (the first command before any arrived), the
    # measured force that of the last sample (held between samples)
    delay = robot.delay_at(float(robot.rate)) if robot.rate else 0.0
    U = Fm = None
    if len(r.t):
        iu = np.clip(np.searchsorted(r.t + delay, t, side="right") - 1, 0, len(r.t) - 1)
        im = np.clip(np.searchsorted(r.t, t, side="right") - 1, 0, len(r.t) - 1)
        U, Fm = r.u[iu], r.f_meas[im]
    jumps = [e for e in r.events if e.kind == "jump"]
    J = np.zeros(len(t), dtype=int)
    for e in jumps:
        J[t >= e.t] += 1
    pts = [(0.0, 0, (float(x0[0]), float(x0[1])), int(q0))]
    for e in jumps:
        pts += [(e.t, e.j - 1, e.x, 1 - e.q), (e.t, e.j, e.x, e.q)]
    end_t = float(r.t[-1]) if len(r.t) else r.t_end
    pts.append((end_t, r.jumps, r.final_x, r.final_q))
    arc = HybridArc(
        t=np.array([a[0] for a in pts]), j=np.array([a[1] for a in pts]),
        x=np.array([a[2] for a in pts], dtype=float), q=np.array([a[3] for a in pts]),
        dense_t=t, dense_j=J, dense_x=X, dense_q=Q, dense_f_c=F, dense_u=U, dense_f_meas=Fm,
    )  # fmt: skip
    touched = any(e.kind == "contact" for e in r.events) or (len(F) and F[0] > 0)
    settle, late = credible_settling(r.settling_time, end_t)
    m = Metrics(
        bounced=r.bounced, bounces=r.bounces, jumps=r.jumps, impact_velocity=r.impact_velocity,
        peak_penetration=r.peak_penetration, peak_force=r.peak_force,
        exceeds_f_c_max=None if f_c_max is None else bool(r.peak_force > f_c_max),
        force_overshoot=max(0.0, r.peak_force - params.f_c_d) / params.f_c_d if touched else None,
        settling_time=settle, final_state=r.final_x, final_q=r.final_q,
        final_force=r.final_force, termination=r.termination, min_contact_force=r.min_contact_force,
        settled_late=late,
    )  # fmt: skip
    how = (
        f"reached t_max = {t_max:g} s after {r.jumps} switch{'' if r.jumps == 1 else 'es'}"
        if r.termination == "t_max"
        else termination_message(r.termination, end_t, r.jumps)
    )
    noise = (
        f", sigma = {sigma:g} N, sigma_x = {sigma_x:g} mm, seed {seed}" if sigma or sigma_x else ""
    )
    msg = f"sampled at {robot.rate:g} Hz{noise}{note}; {how}"
    return SimulationResult(
        params=params, x0=(float(x0[0]), float(x0[1])), q0=int(q0), law=law,
        contact=contact or robot.contact, method=method, t_max=t_max, j_max=int(j_max), arc=arc, events=r.events, metrics=m,
        message=msg, f_c_max=f_c_max,
    )  # fmt: skip


def _force_after(e: Event, p: LoopParams, robot: Robot) -> float:
    """f_c at a contact event (the surface's force there; 0 at a release)."""
    if e.kind == "release":
        return 0.0
    model = contact_model(robot.contact, p.k_c, p.b_c, **dict(robot.contact_params))
    return model.force(e.x[0], e.x[1], True)


# ---------------------------------------------------------------------------
# Fast path: many samples at once while nothing can change
