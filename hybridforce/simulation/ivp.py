"""The closed loop H_cl on scipy's ``solve_ivp`` solver DOP853, for cross-checks (Section IV-D).

The hybrid semantics are those of :mod:`hybridforce.simulation.driver` by construction:
the event loop (region changes, arrival in D, jumps, bounce counting) is
:class:`~hybridforce.simulation.engine.EventLoop`'s, and only the numerics are replaced.

* Each piece is integrated by DOP853 (rtol 1e-10, atol 1e-12) from the plant
  (4) under the controller of q, x2' = kappa(x, f_c, q) - f_c, with f_c from
  the contact model in the current region: the right-hand side is built from
  the model objects, not from the closed-form :class:`~hybridforce.core.model.Flow`.
* The solver is stepped by hand (``DOP853.step``), and after every step each
  guard ``g = n . x + o`` is tested on that step's dense output: the event is
  the first t where g goes from < 0 to >= 0 (direction +1), located by
  Brent's method on the interpolant (xtol = rtol = 4 eps, as ``solve_ivp``
  locates events). A step is at most a quarter of the piece's time scale
  1/sqrt(k), and ``g' = n . x'`` solves the same linear ODE as x, so its
  zeros are at least pi/w >= pi/sqrt(k) apart (w <= sqrt(k) the damped
  frequency; a non-oscillating piece, or k = 0, has at most one): g has at
  most one critical point inside a step.
  A sign change of g' between the step ends (g' from the right-hand side)
  brackets it; it is located on the interpolant too, and g is then tested
  on both monotone halves. So a shallow dip above the guard within one step
  (a grazing re-crossing) is found, where a sign test at the step ends only
  (``solve_ivp``'s events) misses it.
* The located event *is* the event: its state is handed to the event loop,
  which applies the guard's effect; membership is never re-tested a hair
  short of the guard, and the test is strict (g < 0 before), so a restart on
  a guard does not fire it again. A restart on the *reverse* of that guard
  (the threshold law switching back) is decided by the flow's direction in
  the shared loop (``EventLoop._at_once``), not by a sign test at t = 0.
* A solver failure (step status ``failed``) ends the run as ``non_finite``.
* Metrics come from the solver's dense output: fine samples, with extremes
  and band crossings polished on the interpolant, of the contact model's own
  force (:meth:`~hybridforce.core.contact.ContactModel.active_force`).
* Actuator saturation (a finite ``LoopParams.u_max``): the right-hand side
  clips u = clip(kappa, -u_max, u_max) itself, and the loop's saturation
  events (:mod:`hybridforce.simulation.engine`) split the pieces at the kinks, so no
  step straddles one.
* A contact model that is not affine (``hunt-crossley``) runs here: its
  force enters the right-hand side, and its force thresholds (curves,
  :class:`~hybridforce.core.contact.ForceGuard`) are located like lines, g and
  g' = grad g . x' evaluated on the interpolant. The step is capped at a
  fifth of the affine one, as the piece's time scale is then only nominal.

References
----------
R. Carloni, R. G. Sanfelice, A. R. Teel, C. Melchiorri, "A Hybrid Control
Strategy for Robust Contact Detection and Force Regulation", Section IV-D.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import DOP853, OdeSolution
from scipy.optimize import brentq, minimize_scalar

from hybridforce.core.model import Flow, Guard, LoopParams
from hybridforce.simulation.engine import EventLoop
from hybridforce.simulation.exact import dense_samples
from hybridforce.simulation.options import RunOptions, run_options
from hybridforce.simulation.results import SimulationResult

__all__ = [
    "ATOL",
    "MAX_SAMPLES",
    "MAX_STEP",
    "MAX_STEP_NONAFFINE",
    "METHOD",
    "MIN_SAMPLES",
    "RTOL",
    "SAMPLES_PER_PERIOD",
    "SETTLING_BAND",
    "IvpLoop",
    "simulate_ivp",
]

METHOD = "DOP853"  # the solver class below; solve_ivp's name for it
RTOL = 1e-10
ATOL = 1e-12
SAMPLES_PER_PERIOD = 200
MIN_SAMPLES = 64
MAX_SAMPLES = 20_000
SETTLING_BAND = 0.02  # as simulate.settling_time
MAX_STEP = 0.25  # in units of the piece's time scale: < pi, so at most one critical point of a guard per step
MAX_STEP_NONAFFINE = 0.05  # the same, for a contact model whose time scale is only nominal
_XTOL = 4.0 * np.finfo(float).eps  # as solve_ivp locates events


def simulate_ivp(
    params: LoopParams,
    x0: tuple[float, float] = (-1.0, 0.0),
    q0: int = 0,
    options: RunOptions | None = None,
    **changes,
) -> SimulationResult:
    """Simulate H_cl from (x0, q0) with scipy's DOP853 and guards tested on its dense output.

    Same parameters and result as :func:`hybridforce.simulation.driver.simulate`
    (which calls this for ``method="ivp"``); the result has ``method="ivp"``.
    Event times agree with the exact method to about the solver tolerance
    (rtol 1e-10). Verdicts (bounces, jumps, termination) agree exactly, also
    on grazing contact (a shallow re-crossing inside one solver step is found
    by bracketing the guard's extremum), unless the extremum is within the
    solver tolerance of the guard.

    Parameters
    ----------
    params : LoopParams
        Plant, contact and controller numbers.
    x0 : (float, float)
        Initial position (mm) and velocity (mm/s).
    q0 : {0, 1}
        Initial logic state.
    options : RunOptions, optional
        How the run is made (:class:`~hybridforce.simulation.options.RunOptions`).
    **changes
        Fields of ``options`` to change.

    Returns
    -------
    SimulationResult
    """
    o = run_options(options, changes)
    run = IvpLoop.start(params, x0, q0, o.law, o.contact, o.t_max, o.j_max, o.stop)
    return run.result(o.law, o.contact, o.dense, o.f_c_max)


def _root(fun, a: float, b: float) -> float:
    """Root of ``fun`` in [a, b] where it goes from < 0 to >= 0, by Brent's method.

    The sign test that chose [a, b] used values carried from the step ends;
    if the interpolant disagrees at an end (rounding), the root is that end.
    """
    fa = fun(a)
    if fa >= 0.0:
        return a
    fb = fun(b)
    if fb <= 0.0:
        return b
    return brentq(fun, a, b, xtol=_XTOL, rtol=_XTOL)


def _first_up(
    sol, gd: Guard, accel, ta: float, tb: float, ga: float, gb: float, da: float, db: float
) -> float | None:
    """First t in (ta, tb] where ``gd`` goes from < 0 to >= 0 along one step, or None.

    ``sol`` is the step's interpolant and ``accel(x1, x2)`` the acceleration;
    ``ga, gb`` are g and ``da, db`` are g' = n . x' at the step ends. g has at
    most one critical point in the step (:data:`MAX_STEP`), where g' changes sign.
    """

    def g(t):
        y = sol(t)
        return gd.value(float(y[0]), float(y[1]))

    def dg(t):
        y1, y2 = (float(v) for v in sol(t))
        return gd.rate(y1, y2, y2, accel(y1, y2))

    if da > 0.0 > db and ga < 0.0 and gb < 0.0:  # a maximum inside: a dip above the guard?
        tc = _root(lambda t: -dg(t), ta, tb)
        return _root(g, ta, tc) if g(tc) >= 0.0 else None
    if da < 0.0 < db and ga >= 0.0 and gb >= 0.0:  # a minimum inside: below the guard and back?
        tc = _root(dg, ta, tb)
        return _root(g, tc, tb) if g(tc) < 0.0 else None
    if ga < 0.0 <= gb:  # exactly one upward root in the step
        return tb if gb == 0.0 else _root(g, ta, tb)
    return None


def _n_samples(f: Flow, T: float) -> int:
    """Samples that resolve a piece of length T (s) on its time scale."""
    scale = 2.0 * math.pi / math.sqrt(f.k) if f.k > 0 else max(T, 1e-12)
    return int(min(MAX_SAMPLES, max(MIN_SAMPLES, math.ceil(SAMPLES_PER_PERIOD * T / scale) + 1)))


class IvpLoop(EventLoop):
    """The event loop of :class:`~hybridforce.simulation.engine.EventLoop` with DOP853 numerics, stepped by hand."""

    method = "ivp"

    def __init__(self, *args):
        super().__init__(*args)
        self.sols: dict[int, object] = {}  # piece index -> OdeSolution on local time [0, t1 - t0]

    def locate(self, f, guards, T):
        x1, x2 = self.x1, self.x2
        if T <= 0.0:
            return 0.0, None, x1, x2
        accel = self.accel_function()  # u through the actuator limit, f_c from the model

        def rhs(t, y):
            return [y[1], accel(y[0], y[1])]

        step = MAX_STEP if self.model.is_affine else MAX_STEP_NONAFFINE
        solver = DOP853(rhs, 0.0, [x1, x2], T, rtol=RTOL, atol=ATOL, max_step=step * f.time_scale)
        ts, steps = [0.0], []
        # per guard: g and g' = n . x' at the current step start
        gs = [g.value(x1, x2) for g in guards]
        ds = [g.rate(x1, x2, x2, accel(x1, x2)) for g in guards]
        while solver.status == "running":
            solver.step()
            if solver.status == "failed":  # reported as a non-finite state
                self._keep(ts, steps)
                return ts[-1], None, math.nan, math.nan
            ta, tb = solver.t_old, solver.t
            y1, y2 = float(solver.y[0]), float(solver.y[1])
            a = accel(y1, y2)
            sol = solver.dense_output()
            hit, te = None, tb
            for i, gd in enumerate(guards):
                gb = gd.value(y1, y2)
                db = gd.rate(y1, y2, y2, a)
                r = _first_up(sol, gd, accel, ta, tb, gs[i], gb, ds[i], db)
                if r is not None and (r < te or hit is None):
                    hit, te = gd, r
                gs[i], ds[i] = gb, db
            if hit is not None:
                if te > ts[-1] or not steps:
                    ts.append(te)
                    steps.append(sol)
                self._keep(ts, steps)
                y = sol(te)
                return float(te), hit, float(y[0]), float(y[1])
            ts.append(tb)
            steps.append(sol)
        self._keep(ts, steps)
        return T, None, float(solver.y[0]), float(solver.y[1])

    def _keep(self, ts, steps) -> None:
        """Store the dense output of the piece being located (local time [0, ts[-1]])."""
        if steps:
            self.sols[len(self.pieces)] = OdeSolution(ts, steps)

    # -- dense output ------------------------------------------------------

    def _states(self, i: int, tt: np.ndarray) -> np.ndarray:
        """States (n, 2) of piece i at local times tt, from the solver's interpolant."""
        sol = self.sols.get(i)
        if sol is None:  # a piece of zero length
            return np.tile(self.pieces[i].x0, (len(tt), 1))
        return np.asarray(sol(tt)).T.reshape(len(tt), 2)

    def _samples(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        pc = self.pieces[i]
        T = pc.t1 - pc.t0
        tt = np.linspace(0.0, T, _n_samples(pc.flow, T))
        return tt, self._states(i, tt)

    def _value(self, i: int, w):
        """t -> w . x(t) on piece i; ``w`` None: t -> f_c(x(t)) by the contact model's force."""
        sol = self.sols[i]
        if w is None:
            force = self.model.active_force
            return lambda t: float(force(*(float(v) for v in sol(t))))
        return lambda t: float(np.dot(w, sol(t)))

    def _force_weights(self):
        """(k_c, b_c) when f_c is that line in contact, else None (use the model's force)."""
        return (self.model.k_c, self.model.b_c) if self.model.is_affine else None

    def _forces(self, xx: np.ndarray) -> np.ndarray:
        """f_c at the contact states ``xx`` (n, 2)."""
        if self.model.is_affine:
            return self.model.k_c * xx[:, 0] + self.model.b_c * xx[:, 1]
        return np.asarray(self.model.active_force(xx[:, 0], xx[:, 1]), dtype=float)

    def _extreme(self, i: int, tt, vals, w, sign: float) -> float:
        """Max (sign = 1) or min (sign = -1) of w . x (or f_c, w None) on piece i: best sample, polished."""
        k = int(np.argmax(sign * vals))
        best = float(vals[k])
        if len(tt) < 3 or self.sols.get(i) is None:
            return best
        a, b = tt[max(k - 1, 0)], tt[min(k + 1, len(tt) - 1)]
        g = self._value(i, w)
        r = minimize_scalar(
            lambda t: -sign * g(t),
            bounds=(a, b),
            method="bounded",
            options={"xatol": 1e-14 * max(1.0, b)},
        )
        return float(sign * max(sign * best, -r.fun))

    def extent(self):
        w = self._force_weights()
        pen, peak, low = 0.0, 0.0, math.inf
        for i, pc in enumerate(self.pieces):
            if not (pc.side or pc.contact):
                continue
            tt, xx = self._samples(i)
            if pc.side:
                pen = max(pen, self._extreme(i, tt, xx[:, 0], (1.0, 0.0), 1.0))
            if pc.contact:
                f = self._forces(xx)
                peak = max(peak, self._extreme(i, tt, f, w, 1.0))
                low = min(low, self._extreme(i, tt, f, w, -1.0))
        return pen, peak, low

    def settling(self, final_force):
        """As :func:`hybridforce.core.closed_form.settling_time`, on samples, the last band crossing polished."""
        fd, w = self.p.f_c_d, self._force_weights()
        lo, hi = (1.0 - SETTLING_BAND) * fd, (1.0 + SETTLING_BAND) * fd
        if not self.pieces or not (lo <= final_force <= hi):
            return None
        for i in reversed(range(len(self.pieces))):
            pc = self.pieces[i]
            if not pc.contact:
                return pc.t1
            tt, xx = self._samples(i)
            f = self._forces(xx)
            out = np.nonzero((f < lo) | (f > hi))[0]
            if out.size == 0:
                continue
            k = int(out[-1])
            if k == len(tt) - 1:
                return pc.t1
            edge = hi if f[k] > hi else lo
            g = self._value(i, w)
            return pc.t0 + brentq(
                lambda t, g=g, edge=edge: g(t) - edge, tt[k], tt[k + 1], xtol=1e-15
            )
        return self.pieces[0].t0

    def dense_output(self):
        return dense_samples(self.pieces, self.model, states=self._states)
