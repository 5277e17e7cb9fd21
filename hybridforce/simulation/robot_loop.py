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
from dataclasses import dataclass, replace

import numpy as np

from hybridforce.core.closed_form import affine_states, extremes, first_up_root, flow_state
from hybridforce.core.contact import ContactModel, contact_model
from hybridforce.core.laws import switching_law
from hybridforce.core.model import Flow, LoopParams
from hybridforce.core.robot import Robot
from hybridforce.simulation.options import RunOptions, run_options
from hybridforce.simulation.results import (
    Event,
    HybridArc,
    Metrics,
    SimulationResult,
    Termination,
    termination_message,
)

__all__ = ["RobotRun", "run_robot", "simulate_robot"]

_SETTLE_BAND = 0.02  # as the continuous methods' settling time
_RK4_ANGLE = 0.05  # radians of the contact oscillation per RK4 sub-step
_RK4_MAX = 4096  # sub-steps per interval, at most
_MAX_CROSSINGS = 100_000  # surface crossings in one interval before the run stops (event_limit)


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
        Samples the run did not step through because :meth:`_Block.tail`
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

    @property
    def bounced(self) -> bool:
        """Whether the arm left the surface after touching it."""
        return self.bounces > 0


#: Per-piece data of :class:`_Block` (maps, powers, eigen-structure, tail functionals), shared
#: by the runs of a study: a memo of pure functions of the block's fingerprint and the piece,
#: dropped whole when it grows past _MEMO_MAX entries.
_MEMO: dict = {}
_MEMO_MAX = 512


def _memo_put(key, value) -> None:
    if key not in _MEMO and len(_MEMO) >= _MEMO_MAX:
        _MEMO.clear()
    _MEMO[key] = value


def _memo(key, build):
    got = _MEMO.get(key, _MEMO)
    if got is _MEMO:
        if len(_MEMO) >= _MEMO_MAX:
            _MEMO.clear()
        got = _MEMO[key] = build()
    return got


class _Tape:
    """The recorded samples: the scalar path's in lists, the blocks' kept as arrays.

    Columns: t, x1, x2, q, true force, measured force, command.
    """

    def __init__(self):
        self.parts: list[tuple] = []
        self.cur: tuple[list, ...] = tuple([] for _ in range(7))
        self.n = 0
        self.last_fm = self.last_u = 0.0

    def add(self, t, x1, x2, q, f_true, f_meas, u) -> None:
        for col, v in zip(self.cur, (t, x1, x2, q, f_true, f_meas, u)):
            col.append(v)
        self.n += 1
        self.last_fm, self.last_u = f_meas, u

    def add_block(self, t, x1, x2, q, f_true, f_meas, u) -> None:
        if not len(t):
            return
        self._flush()
        self.parts.append((t, x1, x2, np.full(len(t), q), f_true, f_meas, u))
        self.n += len(t)
        self.last_fm, self.last_u = float(f_meas[-1]), float(u[-1])

    def _flush(self) -> None:
        if self.cur[0]:
            self.parts.append(tuple(np.asarray(c) for c in self.cur))
            self.cur = tuple([] for _ in range(7))

    def arrays(self) -> tuple[np.ndarray, ...]:
        """(t, x (n, 2), q, f_true, f_meas, u)."""
        self._flush()
        if not self.parts:
            cols = [np.empty(0) for _ in range(7)]
        else:
            cols = [np.concatenate([p[i] for p in self.parts]) for i in range(7)]
        t, x1, x2, q, ft, fm, u = cols
        x = np.column_stack([x1, x2]).astype(float) if len(t) else np.empty((0, 2))
        return (
            t.astype(float),
            x,
            q.astype(int),
            ft.astype(float),
            fm.astype(float),
            u.astype(float),
        )


class _Plant:
    """Exact intervals of the plant m x1'' = u - f_c under a held u, with crossing location."""

    def __init__(self, model: ContactModel, mass: float, f_scale: float):
        self.model, self.m = model, mass
        self.affine = model.is_affine
        self.exhausted = False
        self._phi: dict = {}
        self.kc, self.bc = model.k_c, model.b_c
        if not self.affine:  # the stiffest contact the run meets: where the spring force is f_scale
            self.k_rate = math.sqrt(max(self._stiffness(f_scale), 1e-300) / mass)

    def _stiffness(self, f: float) -> float:
        """d f / d x1 of the model at the penetration where its spring force is f (non-affine)."""
        x = 1e-6
        for _ in range(200):  # grow until the force exceeds f
            if self.model.force(x, 0.0, True) >= f:
                break
            x *= 2.0
        e = 1e-6 * x
        return (self.model.force(x + e, 0.0, True) - self.model.force(x - e, 0.0, True)) / (2 * e)

    def flow(self, contact: bool, u: float) -> Flow:
        """The affine piece of the region under u (affine models)."""
        m = self.m
        if contact:
            return Flow(self.kc / m, self.bc / m, u / m)
        return Flow(0.0, 0.0, u / m)

    def step(self, x1, x2, side, contact, u, dt):
        """Flow for dt from (x1, x2) in the region (side, contact), splitting at crossings.

        Returns (x1, x2, side, contact, crossings, peak, pen): crossings is a
        list of (time into the interval, x1, x2, guard, side before); peak and
        pen are the largest f_c in contact and x1 on the surface side over
        the interval (-inf when the region was never visited).
        """
        crossings = []
        left, t0 = dt, 0.0
        peak = pen = -math.inf
        for _ in range(_MAX_CROSSINGS):
            tau, guard, y1, y2 = self._locate(x1, x2, side, contact, u, left)
            if contact:
                peak = max(peak, self._piece_max(x1, x2, contact, u, tau, self.kc, self.bc, y1, y2))
            if side:
                pen = max(pen, self._piece_max(x1, x2, contact, u, tau, 1.0, 0.0, y1, y2))
            if guard is None:
                return y1, y2, side, contact, crossings, peak, pen
            was = side
            side, contact = bool(guard.side), bool(guard.contact)
            if was != side:
                y1 = 0.0  # on the surface, exactly
            t0 += tau
            crossings.append((t0, y1, y2, guard, was))
            x1, x2 = y1, y2
            left -= tau
            if left <= 0.0:
                break
        else:
            self.exhausted = True  # grazing: the run ends as event_limit
        return x1, x2, side, contact, crossings, peak, pen

    def _piece_max(self, x1, x2, contact, u, tau, n1, n2, y1, y2):
        """Max of n1 x1 + n2 x2 (f_c when n2 != 0) over [0, tau] of the current piece.

        Affine contact: exact, the ends and, where the derivative changes sign
        from + to - or the piece turns more than half a period, the interior
        maximum in closed form. Otherwise (free side, non-affine): the ends.
        """
        if not self.affine:
            if n2 == 0.0:
                return max(x1, y1)
            return max(self.model.force(x1, x2, True), self.model.force(y1, y2, True))
        ends = max(n1 * x1 + n2 * x2, n1 * y1 + n2 * y2)
        if tau <= 0.0:
            return ends
        f = self.flow(contact, u)
        a0 = -f.k * x1 - f.d * x2 + f.u
        a1 = -f.k * y1 - f.d * y2 + f.u
        d0, d1 = n1 * x2 + n2 * a0, n1 * y2 + n2 * a1
        fast = f.s < 0.0 and math.sqrt(-f.s) * tau > math.pi
        if fast or (d0 > 0.0 and d1 < 0.0):
            return max(ends, extremes(f, x1, x2, n1, n2, 0.0, tau)[1])
        return ends

    def _advance(self, x1, x2, contact, u, dt):
        if self.affine or not contact:
            return flow_state(self.flow(contact, u), x1, x2, dt)
        return self._rk4(x1, x2, u, dt, self._substeps(dt))

    def _locate(self, x1, x2, side, contact, u, dt):
        """(tau, guard or None, x1, x2): the first region event within dt, and the state there."""
        guards = self.model.guards(side, contact)
        if not contact and not side:
            return self._free(x1, x2, u, dt, guards)
        if not self.affine and contact:
            return self._rk4_locate(x1, x2, u, dt, guards)
        f = self.flow(contact, u)
        y1, y2 = flow_state(f, x1, x2, dt)
        a0 = -f.k * x1 - f.d * x2 + f.u
        a1 = -f.k * y1 - f.d * y2 + f.u
        fast = f.s < 0.0 and math.sqrt(-f.s) * dt > math.pi
        best, hit = dt, None
        for g in guards:
            ge = g.value(y1, y2)
            d0 = g.n1 * x2 + g.n2 * a0
            d1 = g.n1 * y2 + g.n2 * a1
            if ge >= 0.0 or fast or (d0 > 0.0 and d1 < 0.0):
                r = first_up_root(f, x1, x2, g, best)
                if r is not None and (r < best or hit is None):
                    best, hit = r, g
        if hit is None:
            return dt, None, y1, y2
        z1, z2 = flow_state(f, x1, x2, best)
        return best, hit, z1, z2

    def _free(self, x1, x2, u, dt, guards):
        """Free flight: x1 = x1_0 + x2 t + a t^2 / 2 reaches 0 at its first root in (0, dt]."""
        a = u / self.m
        # roots of (a/2) t^2 + x2 t + x1 = 0, the smallest positive one
        t = _first_quadratic_root(0.5 * a, x2, x1, dt)
        if t is None:
            return dt, None, x1 + x2 * dt + 0.5 * a * dt * dt, x2 + a * dt
        g = next(g for g in guards if g.kind == "contact")
        return t, g, 0.0, x2 + a * t

    # -- non-affine contact: RK4 -------------------------------------------

    def _substeps(self, dt: float) -> int:
        return int(min(_RK4_MAX, max(4, math.ceil(dt * self.k_rate / _RK4_ANGLE))))

    def _accel(self, x1, x2, u):
        return (u - self.model.force(x1, x2, True)) / self.m

    def _rk4(self, x1, x2, u, dt, n):
        h = dt / n
        for _ in range(n):
            x1, x2 = self._rk4_step(x1, x2, u, h)
        return x1, x2

    def _rk4_step(self, x1, x2, u, h):
        acc = self._accel
        k1v, k1a = x2, acc(x1, x2, u)
        k2v, k2a = x2 + 0.5 * h * k1a, acc(x1 + 0.5 * h * k1v, x2 + 0.5 * h * k1a, u)
        k3v, k3a = x2 + 0.5 * h * k2a, acc(x1 + 0.5 * h * k2v, x2 + 0.5 * h * k2a, u)
        k4v, k4a = x2 + h * k3a, acc(x1 + h * k3v, x2 + h * k3a, u)
        return (
            x1 + h / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v),
            x2 + h / 6.0 * (k1a + 2 * k2a + 2 * k3a + k4a),
        )

    def _rk4_locate(self, x1, x2, u, dt, guards):
        n = self._substeps(dt)
        h = dt / n
        for i in range(n):
            y1, y2 = self._rk4_step(x1, x2, u, h)
            for g in guards:
                if g.value(y1, y2) >= 0.0:
                    lo, hi = 0.0, h
                    for _ in range(60):  # bisection on the RK4 step length
                        mid = 0.5 * (lo + hi)
                        m1, m2 = self._rk4_step(x1, x2, u, mid)
                        if g.value(m1, m2) >= 0.0:
                            hi = mid
                        else:
                            lo = mid
                    z1, z2 = self._rk4_step(x1, x2, u, hi)
                    return i * h + hi, g, z1, z2
            x1, x2 = y1, y2
        return dt, None, x1, x2


def _first_quadratic_root(a: float, b: float, c: float, T: float) -> float | None:
    """Smallest t in (0, T] with a t^2 + b t + c >= 0 reached from c < 0 (free flight to x1 = 0)."""
    if a == 0.0:
        if b <= 0.0:
            return None
        t = -c / b
        return t if 0.0 < t <= T else None
    disc = b * b - 4.0 * a * c
    if disc < 0.0:
        return None
    sq = math.sqrt(disc)
    q = -0.5 * (b + math.copysign(sq, b))
    roots = sorted(r for r in ((q / a) if a != 0 else math.inf, (c / q) if q != 0 else math.inf))
    for r in roots:
        if 0.0 < r <= T:
            return r
    return None


class _Sensor:
    """The force channel: bias, noise, and the filter state."""

    def __init__(self, robot: Robot, rate: float):
        f = robot.filter
        self.kind = f.kind if not f.ideal else "none"
        self.a = f.alpha(rate)
        self.n = f.samples
        self.y: float | None = None
        self.buf: deque[float] = deque()
        self.total = 0.0
        self.count = 0

    def read(self, x: float) -> float:
        if self.kind == "none":
            return x
        if self.kind == "lowpass":
            self.y = x if self.y is None else self.y + self.a * (x - self.y)
            return self.y
        # moving average of the last n readings, settled on the first
        if not self.buf:
            self.buf.extend([x] * self.n)
            self.total = x * self.n
            return x
        old = self.buf.popleft()
        self.buf.append(x)
        self.count += 1
        if self.count % 1024 == 0:  # re-sum now and then: no drift over long runs
            self.total = math.fsum(self.buf)
        else:
            self.total += x - old
        return self.total / self.n


def _f_scale(p: LoopParams, f_c_max: float | None) -> float:
    """The force scale the run's stiffness is resolved at (non-affine contact)."""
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
    plant = _Plant(model, robot.mass, _f_scale(p, f_c_max))
    sw = switching_law(law, p)
    ctrl = sw.controllers()
    sensor = _Sensor(robot, rate)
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
    sent: list[float] = []
    events: list[Event] = []
    tape = _Tape()
    termination = Termination.T_MAX
    k = 0
    if stop_settled is not None:
        s_force, s_band, s_window = stop_settled
        s_need = max(int(math.ceil(s_window * rate)), 50)
    calm = 0  # samples in a row at the target force, in force control and in contact
    blk = (
        _Block(plant, sw, ctrl, robot, rate, d_whole, d_frac, sensor)
        if fast and rng is None
        else None
    )
    wait = 0  # samples on the scalar path before the next block is tried
    # the tail (:meth:`_Block.tail`) ends a run early with its exact end state; it changes no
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
            z = _state(x1, x2, sensor, sent, blk)
            st = blk._measure(z[:, None], q, contact, 0)[3][0]
            sat = 1 if st > u_max else -1 if st < -u_max else 0
            key = (q, side, contact, sat)
            if blk.key is not None and blk.key != key:  # a new piece after an event: it often
                blk.K = 128  # ends soon (a switch after a contact)
            if tail_ok and ((calm_block and blk.key == key) or k == tail_at):
                zN, j = blk.tail(z, key, n - k, low, peak, pen, (lo_band, hi_band))
                if zN is not None:  # nothing can happen until the end: jump there
                    skipped = n - k
                    _restore(zN, sensor, blk)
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
                sent.extend(uj.tolist())
                _restore(Z[:, J], sensor, blk)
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
        u_now = sent[max(0, k - d_whole)]
        if d_frac > 0.0:
            parts = ((d_frac, sent[max(0, k - d_whole - 1)]), (h - d_frac, u_now))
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
        events=tuple(events), skipped=skipped,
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
    law, t_max, j_max, f_c_max = o.law, o.t_max, o.j_max, o.f_c_max
    sigma, sigma_x, seed = o.sigma, o.sigma_x, o.seed
    r = run_robot(params, robot, x0, q0, replace(o, record=True, record_from=0.0))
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
    end_t = float(r.t[-1]) if len(r.t) else 0.0
    pts.append((end_t, r.jumps, r.final_x, r.final_q))
    arc = HybridArc(
        t=np.array([a[0] for a in pts]), j=np.array([a[1] for a in pts]),
        x=np.array([a[2] for a in pts], dtype=float), q=np.array([a[3] for a in pts]),
        dense_t=t, dense_j=J, dense_x=X, dense_q=Q, dense_f_c=F, dense_u=U, dense_f_meas=Fm,
    )  # fmt: skip
    touched = any(e.kind == "contact" for e in r.events) or (len(F) and F[0] > 0)
    m = Metrics(
        bounced=r.bounced, bounces=r.bounces, jumps=r.jumps, impact_velocity=r.impact_velocity,
        peak_penetration=r.peak_penetration, peak_force=r.peak_force,
        exceeds_f_c_max=None if f_c_max is None else bool(r.peak_force > f_c_max),
        force_overshoot=max(0.0, r.peak_force - params.f_c_d) / params.f_c_d if touched else None,
        settling_time=r.settling_time, final_state=r.final_x, final_q=r.final_q,
        final_force=r.final_force, termination=r.termination, min_contact_force=r.min_contact_force,
    )  # fmt: skip
    how = (
        f"reached t_max = {t_max:g} s after {r.jumps} switches"
        if r.termination == "t_max"
        else termination_message(r.termination, end_t, r.jumps)
    )
    noise = (
        f", sigma = {sigma:g} N, sigma_x = {sigma_x:g} mm, seed {seed}" if sigma or sigma_x else ""
    )
    msg = f"sampled at {robot.rate:g} Hz{noise}; {how}"
    return SimulationResult(
        params=params, x0=(float(x0[0]), float(x0[1])), q0=int(q0), law=law, contact=robot.contact,
        method="sampled", t_max=t_max, j_max=int(j_max), arc=arc, events=r.events, metrics=m,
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


class _Block:
    """Advance a noise-free run many samples at a time while its piece cannot change.

    Between events (a switch of q, a change of saturation, a surface crossing)
    the sampled loop on an affine surface is an affine map z -> A z + c of
    the augmented state z = (x1, x2, filter state, the commands still in the
    delay line). Its powers (cached per piece, by doubling) give the next K
    samples in one matrix product. The block is kept up to the first sample
    where anything could happen: the law would switch, the saturation would
    change, a guard of the region could be reached inside an interval (its
    derivative turns from + to - there, or the interval ends past it), the
    state is not finite, or the early stop would fire. That sample, and the
    next few, run on the scalar path, which handles events exactly. Interior
    maxima of f_c and x1 inside accepted intervals are found in closed form,
    as on the scalar path, so the metrics are the same to rounding. A piece whose
    map grows (spectral radius above 1) is left to the scalar path: its powers
    would amplify their own rounding.

    :meth:`tail` ends a run whose converging piece provably cannot change
    anything any more, in closed form (docs/method.md, section 12). The maps,
    powers and tail data of a piece are memoised in ``_MEMO`` under the
    block's fingerprint ``fp`` (everything they depend on), so the runs of a
    study share them.
    """

    K_MIN, K_MAX = 16, 2048

    def __init__(self, plant, sw, ctrl, robot, rate, d_whole, d_frac, sensor):
        self.plant, self.sw, self.ctrl = plant, sw, ctrl
        self.m, self.h = robot.mass, 1.0 / rate
        self.bias, self.u_max = robot.bias, robot.u_max
        self.d_whole, self.d_frac = d_whole, d_frac
        self.kind = sensor.kind
        self.a = sensor.a
        self.N = sensor.n
        self.L = d_whole + (1 if d_frac > 0.0 else 0)  # past commands in the state
        self.nf = {"none": 0, "lowpass": 1, "moving-average": self.N - 1}[self.kind]
        self.n = 2 + self.nf + self.L
        self.law_levels = sw.decision_levels
        # everything the piece maps depend on (the memo's key, with the piece)
        self.fp = (
            type(plant.model).__name__, plant.kc, plant.bc, self.m, self.h, self.bias, self.u_max,
            d_whole, d_frac, self.kind, self.a, self.N, tuple(sorted(ctrl.items())),
            tuple(sw.decision_levels(q) for q in sorted(ctrl)),
        )  # fmt: skip
        # the longest block: K_MAX, or fewer powers of a large state (at most ~4 MB of them)
        self.k_max = int(max(self.K_MIN, min(self.K_MAX, 5e5 / (self.n + 1) ** 2)))
        self.K = 1024
        self.cut = False  # the last block stopped short, at a sample where something happens
        self.key = None  # the piece of the last block
        self.usable = plant.affine and self.nf <= 32

    # -- the step of one piece, on columns of states ---------------------

    def _parts(self):
        if self.d_frac > 0.0:
            return ((self.d_frac, self.d_whole), (self.h - self.d_frac, self.d_whole - 1))
        return ((self.h, self.d_whole - 1),)

    def _measure(self, Z, q, contact, sat):
        """Measured force, u before saturation and the command sent, for states Z (n, m)."""
        pl = self.plant
        x1, x2 = Z[0], Z[1]
        f = pl.kc * x1 + pl.bc * x2 if contact else np.zeros_like(x1)
        raw = f + self.bias
        if self.kind == "lowpass":
            fm = Z[2] + self.a * (raw - Z[2])
        elif self.kind == "moving-average":
            fm = (raw + Z[2 : 2 + self.nf].sum(axis=0)) / self.N
        else:
            fm = raw
        ulin = np.asarray(self.ctrl[q](x1, x2, fm), dtype=float) + 0.0 * x1
        u = ulin if sat == 0 else np.full_like(ulin, sat * self.u_max)
        return f, raw, fm, ulin, u

    def _applied(self, Z, u, lag):
        """The command acting in a part: u_(k - lag - 1) from the delay line (lag -1: u_k)."""
        if lag < 0:
            return u
        return Z[2 + self.nf + lag]

    def _step(self, Z, q, side, contact, sat):
        """One sample of the piece for every column of Z (the affine map, evaluated)."""
        f, raw, fm, ulin, u = self._measure(Z, q, contact, sat)
        kk, dd = (self.plant.kc / self.m, self.plant.bc / self.m) if contact else (0.0, 0.0)
        x1, x2 = Z[0], Z[1]
        for dur, lag in self._parts():
            x1, x2 = affine_states(kk, dd, self._applied(Z, u, lag) / self.m, x1, x2, dur)
        out = np.empty_like(Z)
        out[0], out[1] = x1, x2
        if self.kind == "lowpass":
            out[2] = fm
        elif self.kind == "moving-average" and self.nf:
            out[2] = raw
            out[3 : 2 + self.nf] = Z[2 : 1 + self.nf]
        if self.L:
            base = 2 + self.nf
            out[base] = u
            out[base + 1 : base + self.L] = Z[base : base + self.L - 1]
        return out

    def _map(self, key):
        """(A, c) of the piece ``key``: one sample is z -> A z + c (memoised)."""

        def build():
            n = self.n
            E = np.vstack([np.zeros((1, n)), np.eye(n)]).T  # columns: 0, e_1, ..., e_n
            S = self._step(E, *key)
            c = S[:, 0]
            return S[:, 1:] - c[:, None], c

        return _memo((self.fp, key, "map"), build)

    def _eig(self, key):
        """Eigenvalues and eigenvectors of the piece's A (memoised)."""
        return _memo((self.fp, key, "eig"), lambda: np.linalg.eig(self._map(key)[0]))

    def _modal(self, key):
        """Eigen-structure of a converging piece, or None (memoised).

        A dict with lam, V (A = V diag(lam) V^-1), Vinv, rho = max |lam|, cond
        (the condition number of V) and the fixed point z*; None when A has an
        eigenvalue on or outside the unit circle, or V is singular.
        """

        def build():
            A, c = self._map(key)
            lam, V = self._eig(key)
            rho = float(max(abs(lam)))
            if not np.all(np.isfinite(lam)) or rho >= 1.0 - 1e-12:
                return None
            try:
                Vinv = np.linalg.inv(V)
            except np.linalg.LinAlgError:
                return None
            # Frobenius norms: an upper bound of the 2-norm condition number, without an SVD
            with np.errstate(over="ignore", invalid="ignore"):
                cond = float(np.linalg.norm(V) * np.linalg.norm(Vinv))
            if not cond < 1e12:
                return None
            zstar = np.linalg.solve(np.eye(self.n) - A, c)
            return {"lam": lam, "V": V, "Vinv": Vinv, "rho": rho, "cond": cond, "zstar": zstar}

        return _memo((self.fp, key, "modal"), build)

    def _samples(self, z, key, K):
        """Samples k .. k + K of the piece from z, as columns (n, K + 1), or None (it grows).

        From memoised powers of the homogeneous map [[A, c], [0, 1]], grown by
        doubling as longer blocks are asked for: as accurate as stepping the
        map one sample at a time (the modal form z* + V diag(lam^j) w loses
        cond(V) ulps, which a switching loop can amplify). A piece with an
        eigenvalue outside the unit circle is left to the scalar path: its
        powers would amplify their own rounding.
        """
        mkey = (self.fp, key, "powers")
        P = _MEMO.get(mkey)
        if P is None:
            A, c = self._map(key)
            if max(abs(self._eig(key)[0])) > 1.0 + 1e-9:
                _MEMO[mkey] = P = False
            else:
                n = self.n
                M = np.eye(n + 1)
                M[:n, :n], M[:n, n] = A, c
                P = M[None]
        if P is False:
            return None
        if len(P) < K:
            while len(P) < K:
                P = np.concatenate([P, P @ P[-1]], axis=0)
            P = P[: self.k_max]
        _memo_put(mkey, P)
        zz = np.append(z, 1.0)
        return np.concatenate([z[:, None], (P[:K] @ zz)[:, :-1].T], axis=1)

    # -- the tail: a converging piece that can no longer change ---------

    _TAIL_GRID = 8  # points of each interval part where the intersample envelope is taken
    _TAIL_ALLOW = 2.0  # allowance on the intersample envelope for the points between them

    def _affine_rows(self, vals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(offset, row) of affine functionals given by their values on the columns 0, e_1..e_n."""
        vals = np.atleast_2d(vals)
        return vals[:, 0], vals[:, 1:] - vals[:, :1]

    def _tail_data(self, key):
        """The eigen-structure of the piece ``key`` and the functionals its tail must respect."""
        return _memo((self.fp, key, "tail"), lambda: self._build_tail(key))

    def _build_tail(self, key):
        q, side, contact, sat = key
        n, pl = self.n, self.plant
        kk, dd = (pl.kc / self.m, pl.bc / self.m) if contact else (0.0, 0.0)
        if sat != 0 or not contact or self.law_levels(q) is None:
            return None
        if (
            kk > 0.0
            and 0.25 * dd * dd < kk
            and math.sqrt(kk - 0.25 * dd * dd) * self.h > 0.25 * math.pi
        ):
            return None  # the intersample grid would be too coarse
        md = self._modal(key)
        if md is None or md["cond"] > 1e8 or md["rho"] >= 1.0 - 1e-9:
            return None  # growing, defective or nearly so: the modal bound would be loose
        lam, V, Vinv, zstar = md["lam"], md["V"], md["Vinv"], md["zstar"]
        E = np.vstack([np.zeros((1, n)), np.eye(n)]).T  # columns: 0, e_1, ..., e_n
        f, raw, fm, ulin, u = self._measure(E, q, contact, sat)
        var = {"x1": E[0], "x2": E[1], "f": fm}
        # sample functionals: the true force (the settling band, the minimum), the law's
        # variables (their levels), and the unsaturated command
        levels = self.law_levels(q)
        rows_s = [f, f] + [var[v] for v, _ in levels] + [ulin]
        # intersample functionals: f_c and x1 along every part, and the region's guards
        rows_i = []
        a1, a2 = E[0], E[1]
        guards = pl.model.guards(side, contact)
        grid = np.arange(1, self._TAIL_GRID + 1)[:, None] / self._TAIL_GRID
        for dur, lag in self._parts():
            ua = self._applied(E, u, lag) / self.m
            b1, b2 = affine_states(kk, dd, ua, a1, a2, dur * grid)  # (grid, n + 1)
            rows_i.append(pl.kc * b1 + pl.bc * b2)
            rows_i.append(b1)
            rows_i += [g.n1 * b1 + g.n2 * b2 + g.o for g in guards]
            a1, a2 = b1[-1], b2[-1]
        os_, Ms = self._affine_rows(np.array(rows_s))
        oi, Mi = self._affine_rows(np.concatenate(rows_i, axis=0))
        data = {
            "lam": lam, "rho": md["rho"], "V": V, "Vinv": Vinv, "zstar": zstar, "levels": levels, "n_g": len(guards),
            "Ms": Ms, "cs": os_ + Ms @ zstar, "absMVs": np.abs(Ms @ V),
            "Mi": Mi, "ci": oi + Mi @ zstar, "absMVi": np.abs(Mi @ V),
        }  # fmt: skip
        return data

    def tail(self, z, key, n_left, low, peak, pen, band):
        """The state n_left samples on, if nothing can happen until then.

        A piece whose affine map z -> A z + c converges (spectral radius < 1)
        and is diagonalisable, A = V diag(lambda) V^-1, has z_k - z* =
        V diag(lambda^k) w with w = V^-1 (z_0 - z*), so an affine functional
        l stays within b_j = sum_i |(l V)_i| |w_i| |lambda_i|^j of l(z*) at every
        sample k >= j (the bound only shrinks). If, with b_0, that envelope
        keeps the true force above the run's minimum and on one side of each edge of the settling band, every
        variable of the law on its side of each of the law's
        levels (:meth:`~hybridforce.core.laws.SwitchingLaw.decision_levels`), the
        command inside the actuator limit, and, at the points of a grid of
        every interval (with an allowance of 2x for the points between), f_c
        and x1 below the run's peaks and every guard of the region below
        zero, then no sample until the end can switch, saturate, cross the
        surface or change a metric, and the end state is
        z* + V diag(lambda^n) w.

        Returns
        -------
        (ndarray or None, int or None)
            The end state, or None and the number of samples after which the
            same test will pass (from max |lambda|^j), or None when it never will.
        """
        data = self._tail_data(key)
        if data is None:
            return None, None
        w = data["Vinv"] @ (z - data["zstar"])
        aw = np.abs(w)
        lo_band, hi_band = band
        cs, ci = data["cs"], data["ci"]
        # margins: how far each bound may reach (rows of the sample and intersample functionals)
        # the settling band: the force stays inside it, or stays out of it on one side (then
        # the last sample outside it is the final one, as stepping would find)
        c = cs[0]
        band_m = (
            min(c - lo_band, hi_band - c)
            if lo_band <= c <= hi_band
            else max(lo_band - c, c - hi_band)
        )
        ms = [band_m, c - low]
        for i, (_, level) in enumerate(data["levels"]):
            ms.append(abs(cs[2 + i] - level))
        ms.append(self.u_max - abs(cs[-1]))
        ds = data["absMVs"] @ aw
        g = self._TAIL_GRID
        lim = np.empty((2 + data["n_g"], 1))
        lim[0], lim[1], lim[2:] = peak, pen, 0.0
        ci3 = ci.reshape(-1, 2 + data["n_g"], g)
        mi = (lim[None] - ci3).ravel()
        di = self._TAIL_ALLOW * (data["absMVi"] @ aw)
        ms = np.array(ms)
        if ms.min() <= 0.0 or mi.min() <= 0.0:
            return None, None  # the fixed point itself is too close to a limit
        if (ds < ms).all() and (di < mi).all():
            zN = data["zstar"] + (data["V"] @ (data["lam"] ** n_left * w)).real
            return (zN if np.all(np.isfinite(zN)) else None), None
        # not yet: every bound shrinks at least as rho^j (rho = max |lambda|)
        with np.errstate(divide="ignore"):
            over = max(np.max(np.log(ds / ms)), np.max(np.log(di / mi)))
        rho = data["rho"]
        j = 1 if rho <= 0.0 else int(math.ceil(over / -math.log(rho))) + 1
        return None, j

    # -- one block ------------------------------------------------------

    def advance(self, z, q, side, contact, sat, k, n_left, calm_need, calm, settle):
        """Run up to K samples from z; return (J, Z, measured, metrics) or None."""
        K = min(self.K, n_left, self.k_max)
        if K < 4:
            return None
        key = self.key = (q, side, contact, sat)
        Z = self._samples(z, key, K)  # (n, K + 1): samples k..k+K
        if Z is None:
            return None
        K = Z.shape[1] - 1
        pre = Z[:, :K]
        f, raw, fm, ulin, u = self._measure(pre, q, contact, sat)
        bad = ~np.isfinite(Z[:, 1:]).all(axis=0)
        qn = self.sw.decide(np.full(K, q), pre[0], pre[1], fm)
        bad |= qn != q
        st = np.where(ulin > self.u_max, 1, np.where(ulin < -self.u_max, -1, 0))
        bad |= st != sat
        # region guards inside every interval part
        kk, dd = (self.plant.kc / self.m, self.plant.bc / self.m) if contact else (0.0, 0.0)
        if kk > 0.0 and 0.25 * dd * dd < kk and math.sqrt(kk - 0.25 * dd * dd) * self.h > math.pi:
            return None  # the piece turns more than half a period per sample: scalar path
        guards = self.plant.model.guards(side, contact)
        a1, a2 = pre[0], pre[1]
        ends = []
        for dur, lag in self._parts():
            ua = self._applied(pre, u, lag) / self.m
            b1, b2 = affine_states(kk, dd, ua, a1, a2, dur)
            acc0 = -kk * a1 - dd * a2 + ua
            acc1 = -kk * b1 - dd * b2 + ua
            for g in guards:
                g1 = g.n1 * b1 + g.n2 * b2 + g.o
                d0 = g.n1 * a2 + g.n2 * acc0
                d1 = g.n1 * b2 + g.n2 * acc1
                bad |= g1 >= 0.0
                # an interior maximum of g: does it reach the guard? (closed form, as the scalar path)
                for i in np.nonzero((d0 > 0.0) & (d1 < 0.0) & ~bad)[0]:
                    fl = Flow(kk, dd, float(ua[i]))
                    top = extremes(fl, float(a1[i]), float(a2[i]), g.n1, g.n2, g.o, dur)[1]
                    if top >= 0.0:
                        bad[i] = True
                        break
            ends.append((a1, a2, b1, b2, ua, dur, acc0, acc1))
            a1, a2 = b1, b2
        if settle is not None:
            s_force, s_band = settle
            ok = (q == 1) & contact & (np.abs(f - s_force) <= s_band)
            # run[j]: samples in a row with ok, ending at j (continuing the scalar path's count)
            idx = np.arange(K)
            last_bad = np.maximum.accumulate(np.where(ok, -1, idx))
            run = np.where(last_bad < 0, calm + idx + 1, idx - last_bad)
            bad |= run > calm_need
        J = int(np.argmax(bad)) if bad.any() else K
        calm_out = int(run[J - 1]) if settle is not None and J > 0 else 0
        self.cut = J < K
        if J == 0:
            self.K = 64
            return None
        # a whole block: try four times as many; a cut one: twice what it got (the cut is
        # exact whatever K was, and a short block costs about as much as a long one)
        self.K = min(self.k_max, 4 * self.K) if J == K else max(64, 2 * J)
        # metrics over the accepted samples and intervals
        pk = pen = -math.inf
        pl = self.plant
        for a1, a2, b1, b2, ua, dur, acc0, acc1 in ends:
            a1, a2, b1, b2 = a1[:J], a2[:J], b1[:J], b2[:J]
            ua, acc0, acc1 = ua[:J], acc0[:J], acc1[:J]
            for n1, n2, which in ((pl.kc, pl.bc, "f"), (1.0, 0.0, "x")):
                if (which == "f" and not contact) or (which == "x" and not side):
                    continue
                v = np.maximum(n1 * a1 + n2 * a2, n1 * b1 + n2 * b2)
                inner = np.nonzero((n1 * a2 + n2 * acc0 > 0.0) & (n1 * b2 + n2 * acc1 < 0.0))[0]
                best = float(v.max())
                for i in inner:
                    fl = Flow(kk, dd, float(ua[i]))
                    best = max(best, extremes(fl, float(a1[i]), float(a2[i]), n1, n2, 0.0, dur)[1])
                if which == "f":
                    pk = max(pk, best)
                else:
                    pen = max(pen, best)
        return J, Z[:, : J + 1], (f[:J], fm[:J], u[:J]), (pk, pen), calm_out


def _state(x1, x2, sensor, sent, blk: _Block) -> np.ndarray:
    """The augmented state z of :class:`_Block` from the scalar path's state."""
    z = [x1, x2]
    if blk.kind == "lowpass":
        z.append(sensor.y)
    elif blk.kind == "moving-average":
        buf = sensor.buf
        z += [buf[-1 - i] for i in range(blk.nf)]
    z += [sent[-1 - i] for i in range(blk.L)]
    return np.array(z, dtype=float)


def _restore(z: np.ndarray, sensor, blk: _Block) -> None:
    """Put the filter state of z back into the scalar path's sensor."""
    if blk.kind == "lowpass":
        sensor.y = float(z[2])
    elif blk.kind == "moving-average":
        # oldest first; the oldest slot is dropped at the next reading, so any value does
        vals = [0.0] + [float(z[2 + i]) for i in reversed(range(blk.nf))]
        sensor.buf = deque(vals)
        sensor.total = math.fsum(vals)
