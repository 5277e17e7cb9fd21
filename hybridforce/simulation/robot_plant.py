"""The robot loop's plant and sensor: exact flow between samples, and the measurement model.

:class:`Plant` flows m x1'' = u - f_c under a held u over one sample
interval. On an affine contact model (Kelvin-Voigt, unilateral) the interval
is a piece of closed form and the surface crossings inside it are located
exactly: in free flight x1 is a quadratic in t (its first root in closed
form), in contact the crossing is the first root of the closed form
(:func:`~hybridforce.core.closed_form.first_up_root`), looked for only where
one can lie. A non-affine model (Hunt-Crossley) is integrated by classical
RK4 with enough sub-steps per interval to resolve its contact frequency, the
crossings located on the sub-steps by bisection. :class:`Sensor` is the
force filter; :class:`Tape` records the samples.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from hybridforce.core.closed_form import extremes, first_up_root, flow_state
from hybridforce.core.contact import ContactModel
from hybridforce.core.model import Flow
from hybridforce.core.robot import Robot

__all__ = ["MAX_CROSSINGS", "Plant", "Sensor", "Tape"]

_RK4_ANGLE = 0.05  # radians of the contact oscillation per RK4 sub-step
_RK4_MAX = 4096  # sub-steps per interval, at most


MAX_CROSSINGS = 100_000  # surface crossings in one interval before the run stops (event_limit)


class Tape:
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


class Plant:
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
        for _ in range(MAX_CROSSINGS):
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
        return self._rk4(x1, x2, u, dt, self.substeps(dt))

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

    def substeps(self, dt: float) -> int:
        """RK4 sub-steps of an interval of ``dt`` seconds (non-affine contact).

        Parameters
        ----------
        dt : float
            The interval (s).

        Returns
        -------
        int
        """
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
        n = self.substeps(dt)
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


class Sensor:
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
