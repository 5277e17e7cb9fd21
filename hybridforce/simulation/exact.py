"""The exact method: each affine piece of H_cl integrated in closed form, events to machine precision.

The flow is piecewise affine (:mod:`hybridforce.core.model`), so each piece is
integrated in closed form and each event (the surface x1 = 0, a threshold
f_c = gamma) is the first upward root of ``g(t) = n . x(t) + o`` along the
closed-form solution. ``g`` is a constant plus a combination of
``e^{-dt/2} C(t)`` and ``e^{-dt/2} S(t)``; its derivative has the same form,
so its critical points are known in closed form. Between two critical points
``g`` is monotone, and a sign change there brackets exactly one root, which a
safeguarded Newton iteration on the closed-form slope locates to machine
precision. No event can be missed between samples, because there are no
samples: no step size appears anywhere. :class:`ExactLoop` plugs these
numerics into the event loop of :mod:`hybridforce.simulation.engine`.

Actuator saturation (a finite ``LoopParams.u_max``) keeps all of this: the
limits kappa = +-u_max are lines inside a piece and the saturated piece
m x2' = +-u_max - f_c is affine (:mod:`hybridforce.simulation.engine`), so a saturated
run is closed form too, its saturation events located like any other. A
contact model that is not affine (``hunt-crossley``) has no closed form and
is refused here with a message naming the ``ivp`` method.
"""

from __future__ import annotations

import math

import numpy as np

from hybridforce.core.closed_form import (
    extremes,
    first_up_root,
    flow_state,
    flow_states,
    settling_time,
)
from hybridforce.core.contact import ContactModel
from hybridforce.core.model import Flow, Guard, LoopParams
from hybridforce.simulation.engine import EventLoop
from hybridforce.simulation.options import RunOptions, run_options
from hybridforce.simulation.results import SimulationResult, empty_dense

__all__ = ["ExactLoop", "dense_samples", "run_exact"]


# ---------------------------------------------------------------------------
# Closed form along one piece


def dense_samples(
    pieces,
    model: ContactModel,
    per_period: int = 64,
    min_pts: int = 12,
    max_pts: int = 2000,
    states=None,
) -> dict:
    """Samples of every piece for plotting, resolving each piece's time scale.

    ``states(i, tt)`` gives the states (n, 2) of piece i at local times tt;
    the closed form by default. Each piece gets
    ``min(max_pts, max(min_pts, ceil(per_period T / scale) + 1))`` samples
    spaced as ``np.linspace(0, T, n)`` (scale: the period 2 pi / sqrt(k), or
    T). With the closed form the pieces are sampled together, in one set of
    array operations for all the underdamped pieces (the same arithmetic,
    element by element, as :func:`flow_states` on each piece).

    Parameters
    ----------
    pieces : sequence of Piece
        The flow pieces of a run.
    model : ContactModel
        The contact model (for f_c).
    per_period, min_pts, max_pts : int
        Samples per oscillation period, and bounds per piece.
    states : callable, optional
        states(i, tt) -> (n, 2) states of piece i (the closed form by default).

    Returns
    -------
    dict
        The dense fields of a HybridArc.
    """
    if not pieces:
        return empty_dense()
    P = len(pieces)
    rows = np.array(
        [
            (pc.t0, pc.t1, pc.flow.k, pc.flow.d, pc.flow.u, *pc.x0, pc.j, pc.q, pc.contact)
            for pc in pieces
        ],
        dtype=float,
    )  # j and q are small integers, exact as floats
    t0, k = rows[:, 0], rows[:, 2]
    T = rows[:, 1] - t0
    pos = k > 0.0
    scale = np.where(pos, 2.0 * math.pi / np.sqrt(np.where(pos, k, 1.0)), np.maximum(T, 1e-12))
    n = np.minimum(max_pts, np.maximum(min_pts, np.ceil(per_period * T / scale) + 1)).astype(int)
    # np.linspace(0, T, n) on every piece at once: i * (T / (n - 1)), the last sample T itself
    pid = np.arange(P).repeat(n)
    ends = n.cumsum()
    idx = np.arange(ends[-1], dtype=float) - (ends - n).repeat(n)
    div = (n - 1)[pid]
    Ts = T[pid]
    step = Ts / div
    zero = step == 0.0  # linspace's special case (gh-5437): i / (n - 1) * T
    tt = (np.where(zero, idx / div * Ts, idx * step) if zero.any() else idx * step) + 0.0
    tt[ends - 1] = T
    if states is None:
        xx = np.empty((len(tt), 2))
        h = 0.5 * rows[:, 3]
        under = pos & (h * h - k < 0.0)  # affine_states' underdamped branch
        if under.all():
            xx[:, 0], xx[:, 1] = _underdamped_states(rows, n, tt)
        else:
            if under.any():
                m = under[pid]
                xx[m, 0], xx[m, 1] = _underdamped_states(rows[under], n[under], tt[m])
            for i in (~under).nonzero()[0]:
                sl = slice(ends[i] - n[i], ends[i])
                pc = pieces[i]
                xx[sl] = flow_states(pc.flow, *pc.x0, tt[sl])
    else:
        xx = np.vstack([states(i, tt[ends[i] - n[i] : ends[i]]) for i in range(P)])
    jqc = rows[:, 7:10].astype(int)[pid]
    contact = jqc[:, 2] != 0
    fc = np.zeros(len(tt))
    if contact.any():
        fc[contact] = model.active_force(xx[contact, 0], xx[contact, 1])
    return dict(
        dense_t=t0[pid] + tt, dense_j=jqc[:, 0], dense_x=xx, dense_q=jqc[:, 1], dense_f_c=fc,
    )  # fmt: skip


def _underdamped_states(rows: np.ndarray, n: np.ndarray, t: np.ndarray):
    """:func:`affine_states`' underdamped branch for pieces at once: ``rows`` (k, d, u, x1, x2 in
    columns 2-6) has one row per piece, ``n`` its sample count, ``t`` the samples in order.

    The per-piece constants are computed per piece, with the same arithmetic
    as the scalar call, and repeated over the piece's samples.
    """
    k, d, u, x1, x2 = rows[:, 2:7].T
    xe = u / k
    y0 = x1 - xe
    h = 0.5 * d
    w = np.sqrt(-(h * h - k))
    b1, b2 = x2 + h * y0, h * x2 + k * y0
    nh, w, xe, y0, b1, x2, b2 = np.array((-h, w, xe, y0, b1, x2, b2)).repeat(n, axis=1)
    e = np.exp(nh * t)
    wt = w * t
    ec, es = e * np.cos(wt), e * np.sin(wt) / w
    return xe + ec * y0 + es * b1, ec * x2 - es * b2


class ExactLoop(EventLoop):
    """The event loop with closed-form numerics (the ``exact`` method)."""

    method = "exact"
    needs_affine = True
    #: Per piece, (min, max) of f_c as :meth:`extent` found them, for :meth:`settling`.
    _force_extremes: list | None = None

    def locate(
        self, f: Flow, guards: list[Guard], T: float
    ) -> tuple[float, Guard | None, float, float]:
        """(tau, guard or None, x1, x2): the first guard to fire on the piece within T, in closed form."""
        tau, hit = T, None
        for gd in guards:
            r = first_up_root(f, self.x1, self.x2, gd, tau)
            if r is not None and (r < tau or hit is None):
                tau, hit = r, gd
        x1n, x2n = flow_state(f, self.x1, self.x2, tau)
        return tau, hit, x1n, x2n

    def extent(self) -> tuple[float, float, float]:
        """(max x1 on the surface side, max f_c, min f_c in contact) over the pieces, exactly."""
        kc, bc = self.model.k_c, self.model.b_c
        pen, peak, low = 0.0, 0.0, math.inf
        fext = self._force_extremes = [None] * len(self.pieces)
        i = 0
        for pc in self.pieces:
            T = pc.t1 - pc.t0
            if pc.side:
                v = extremes(pc.flow, *pc.x0, 1.0, 0.0, 0.0, T)[1]
                if v > pen:  # max(pen, v)
                    pen = v
            if pc.contact:
                mn, mx = fext[i] = extremes(pc.flow, *pc.x0, kc, bc, 0.0, T)
                if mx > peak:
                    peak = mx
                if mn < low:
                    low = mn
            i += 1
        return pen, peak, low

    def settling(self, final_force: float) -> float | None:
        m = self.model
        return settling_time(
            self.pieces,
            m.k_c,
            m.b_c,
            self.p.f_c_d,
            final_force,
            force_extremes=self._force_extremes,
        )

    def dense_output(self) -> dict:
        return dense_samples(self.pieces, self.model)


def run_exact(
    params: LoopParams,
    x0: tuple[float, float] = (-1.0, 0.0),
    q0: int = 0,
    options: RunOptions | None = None,
    **changes,
) -> SimulationResult:
    """The ``exact`` method of :func:`hybridforce.simulation.driver.simulate`.

    Parameters
    ----------
    params : LoopParams
        The loop.
    x0 : (float, float)
        Initial state (mm, mm/s).
    q0 : int
        Initial mode.
    options : RunOptions, optional
        How the run is made (:class:`~hybridforce.simulation.options.RunOptions`);
        the contact model must be affine. The result's ``contact`` is its name.
    **changes
        Fields of ``options`` to change.

    Returns
    -------
    SimulationResult
    """
    o = run_options(options, changes)
    run = ExactLoop.start(params, x0, q0, o.law, o.contact, o.t_max, o.j_max, o.stop)
    return run.result(o.law, o.contact, o.dense, o.f_c_max)
