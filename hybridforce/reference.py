"""The closed loop H_cl on scipy's ``solve_ivp``, for cross-checks (Section IV-D).

The hybrid semantics are those of :mod:`hybridforce.simulate` by construction:
the event loop (region changes, arrival in D, jumps, bounce counting) is
:class:`~hybridforce.simulate._Run`'s, and only the numerics are replaced.

* Each piece is integrated by DOP853 (rtol 1e-10, atol 1e-12) from the plant
  (4) under the controller of q, x2' = kappa(x, f_c, q) - f_c, with f_c from
  the contact model in the current region: the right-hand side is built from
  the model objects, not from the closed-form :class:`~hybridforce.model.Flow`.
* Each guard ``n . x + o`` is one terminal event with ``direction = +1``
  (crossing from < 0 to >= 0). The located event *is* the event: its state is
  handed to the event loop, which applies the guard's effect; membership is
  never re-tested a hair short of the guard, so a restart on a guard does not
  fire it again. A restart on the *reverse* of that guard (the threshold law
  switching back) is decided by the flow's direction in the shared loop
  (``_Run._at_once``), not by the solver's sign test at t = 0.
* A solver failure (``status = -1``) ends the run as ``non_finite``.
* Metrics come from the solver's dense output: fine samples, with extremes
  and band crossings polished on the interpolant.

References
----------
R. Carloni, R. G. Sanfelice, A. R. Teel, C. Melchiorri, "A Hybrid Control
Strategy for Robust Contact Detection and Force Regulation", Section IV-D.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, minimize_scalar

from .model import Flow, Guard, LoopParams, contact_model, controllers, switching_law
from .simulate import SimulationResult, StopInside, _dense, _Run

METHOD = "DOP853"
RTOL = 1e-10
ATOL = 1e-12
SAMPLES_PER_PERIOD = 200
MIN_SAMPLES = 64
MAX_SAMPLES = 20_000
SETTLING_BAND = 0.02  # as simulate.settling_time


def simulate_ivp(
    params: LoopParams,
    x0: tuple[float, float] = (-1.0, 0.0),
    q0: int = 0,
    *,
    law: str = "hybrid",
    contact: str = "kelvin-voigt",
    t_max: float = 10.0,
    j_max: int = 1000,
    dense: bool = True,
    f_c_max: float | None = None,
    stop: StopInside | None = None,
) -> SimulationResult:
    """Simulate H_cl from (x0, q0) with ``solve_ivp`` and event functions.

    Same parameters and result as :func:`hybridforce.simulate.simulate`
    (which calls this for ``method="ivp"``); the result has ``method="ivp"``.
    Event times agree with the exact method to about the solver tolerance
    (rtol 1e-10); verdicts (bounces, jumps, termination) agree exactly except
    on grazing contact.

    Parameters
    ----------
    params : LoopParams
        Plant, contact and controller numbers.
    x0 : (float, float)
        Initial position (mm) and velocity (mm/s).
    q0 : {0, 1}
        Initial logic state.
    law, contact : str
        Switching law and contact model, by name (:mod:`hybridforce.model`).
    t_max : float
        Final flow time (s).
    j_max : int
        Jump limit (Zeno or chattering).
    dense : bool
        Also return samples for plotting.
    f_c_max : float, optional
        Maximum allowed force (N), for the ``exceeds_f_c_max`` verdict.
    stop : StopInside, optional
        Early stop for verdict-only analyses.

    Returns
    -------
    SimulationResult
    """
    model = contact_model(contact, params.k_c, params.b_c)
    sw = switching_law(law, params)
    run = _IvpRun(params, model, sw, controllers(params), float(x0[0]), float(x0[1]), int(q0), float(t_max), int(j_max), stop)
    run.go()
    return run.result(law, contact, dense, f_c_max)


def _event(g: Guard):
    """The guard as a terminal, upward solve_ivp event function."""

    def ev(t, y):
        return g.n1 * y[0] + g.n2 * y[1] + g.o

    ev.terminal = True
    ev.direction = 1.0
    return ev


def _n_samples(f: Flow, T: float) -> int:
    """Samples that resolve a piece of length T (s) on its time scale."""
    scale = 2.0 * math.pi / math.sqrt(f.k) if f.k > 0 else max(T, 1e-12)
    return int(min(MAX_SAMPLES, max(MIN_SAMPLES, math.ceil(SAMPLES_PER_PERIOD * T / scale) + 1)))


class _IvpRun(_Run):
    """The event loop of :class:`_Run` with solve_ivp numerics."""

    method = "ivp"

    def __init__(self, *args):
        super().__init__(*args)
        self.sols: dict[int, object] = {}  # piece index -> OdeSolution on local time [0, t1 - t0]

    def _locate(self, f, guards, T):
        x1, x2 = self.x1, self.x2
        if T <= 0.0:
            return 0.0, None, x1, x2
        u, model, contact = self.ctrl[self.q], self.model, self.contact

        def rhs(t, y):
            fc = model.force(y[0], y[1], contact)
            return [y[1], u(y[0], y[1], fc) - fc]

        events = [_event(g) for g in guards]
        # steps of a quarter time scale, so that a guard crossed twice within one step is not missed
        sol = solve_ivp(rhs, (0.0, T), [x1, x2], method=METHOD, rtol=RTOL, atol=ATOL, events=events, dense_output=True, max_step=0.25 * f.time_scale)
        self.sols[len(self.pieces)] = sol.sol
        if sol.status == -1:  # solver failure: reported as a non-finite state
            return float(sol.t[-1]), None, math.nan, math.nan
        if sol.status == 1:
            i = min((i for i, te in enumerate(sol.t_events) if te.size), key=lambda i: sol.t_events[i][0])
            y = sol.y_events[i][0]
            return float(sol.t_events[i][0]), guards[i], float(y[0]), float(y[1])
        return T, None, float(sol.y[0, -1]), float(sol.y[1, -1])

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

    def _value(self, i: int, w: tuple[float, float]):
        """t -> w . x(t) on piece i."""
        sol = self.sols[i]
        return lambda t: float(np.dot(w, sol(t)))

    def _extreme(self, i: int, tt, vals, w, sign: float) -> float:
        """Max (sign = 1) or min (sign = -1) of w . x on piece i: best sample ``vals``, polished on the interpolant."""
        k = int(np.argmax(sign * vals))
        best = float(vals[k])
        if len(tt) < 3 or self.sols.get(i) is None:
            return best
        a, b = tt[max(k - 1, 0)], tt[min(k + 1, len(tt) - 1)]
        g = self._value(i, w)
        r = minimize_scalar(lambda t: -sign * g(t), bounds=(a, b), method="bounded", options={"xatol": 1e-14 * max(1.0, b)})
        return float(sign * max(sign * best, -r.fun))

    def _extent(self):
        kc, bc = self.p.k_c, self.p.b_c
        pen, peak, low = 0.0, 0.0, math.inf
        for i, pc in enumerate(self.pieces):
            if not (pc.side or pc.contact):
                continue
            tt, xx = self._samples(i)
            if pc.side:
                pen = max(pen, self._extreme(i, tt, xx[:, 0], (1.0, 0.0), 1.0))
            if pc.contact:
                f = kc * xx[:, 0] + bc * xx[:, 1]
                peak = max(peak, self._extreme(i, tt, f, (kc, bc), 1.0))
                low = min(low, self._extreme(i, tt, f, (kc, bc), -1.0))
        return pen, peak, low

    def _settling(self, final_force):
        """As :func:`hybridforce.simulate.settling_time`, on samples, the last band crossing polished."""
        kc, bc, fd = self.p.k_c, self.p.b_c, self.p.f_c_d
        lo, hi = (1.0 - SETTLING_BAND) * fd, (1.0 + SETTLING_BAND) * fd
        if not self.pieces or not (lo <= final_force <= hi):
            return None
        for i in reversed(range(len(self.pieces))):
            pc = self.pieces[i]
            if not pc.contact:
                return pc.t1
            tt, xx = self._samples(i)
            f = kc * xx[:, 0] + bc * xx[:, 1]
            out = np.nonzero((f < lo) | (f > hi))[0]
            if out.size == 0:
                continue
            k = int(out[-1])
            if k == len(tt) - 1:
                return pc.t1
            edge = hi if f[k] > hi else lo
            g = self._value(i, (kc, bc))
            return pc.t0 + brentq(lambda t: g(t) - edge, tt[k], tt[k + 1], xtol=1e-15)
        return self.pieces[0].t0

    def _dense_kw(self):
        return _dense(self.pieces, self.model, states=self._states)
