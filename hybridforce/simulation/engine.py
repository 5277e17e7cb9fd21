"""The hybrid event loop of H_cl, and the protocol a simulation method implements.

:class:`EventLoop` is the hybrid semantics of Section IV-D on hybrid time
(t, j), independent of how a piece is integrated. A simulation method
(:data:`hybridforce.simulation.driver.METHODS`) subclasses it and supplies the
numerics protocol documented there: ``exact`` (closed form,
:mod:`hybridforce.simulation.exact`) and ``ivp`` (scipy's DOP853, :mod:`hybridforce.simulation.ivp`).
The sampled loop (:mod:`hybridforce.studies.noise`) has a clock of its own and is
registered beside them.

**Actuator saturation.** With a finite ``LoopParams.u_max`` the plant is
driven by u = clip(kappa(x, f_c), -u_max, u_max). The loop carries a
saturation state s in {-1, 0, +1} beside q and the contact flags. Inside a
piece the controller is affine in x and f_c, so the limits kappa = +-u_max
are the guards ``n . x + o + c f_c = 0`` of kind ``"saturation"``
(:meth:`~hybridforce.core.contact.ContactModel.level_guard`: lines for an affine
contact model), and the saturated piece, m x2' = +-u_max - f_c, is affine
too (:func:`~hybridforce.core.contact.saturated_flow`): the exact method stays
closed form. s is set by these events and re-decided wherever a state
arrives (the start, a contact event, a jump), ties on a limit going the way
the flow goes. A change of s is recorded as an event of kind ``saturate``
(s becomes +-1) or ``desaturate`` (s becomes 0); it neither changes contact
nor jumps. With u_max = inf there is no saturation state, no guard and no
event: the loop is the unsaturated one, bit for bit.

**Contact models that are not affine** (Hunt-Crossley) have force
thresholds that are curves (:class:`~hybridforce.core.contact.ForceGuard`); the
loop decides a guard fired at t = 0 by the flow's direction on the model's
own force, and only the ``ivp`` method runs them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import partial

import numpy as np

from hybridforce.core.contact import (
    ContactModel,
    HuntCrossley,
    contact_model,
    piece_flow,
    saturated_flow,
)
from hybridforce.core.laws import SwitchingLaw, switching_law
from hybridforce.core.model import AffineControl, Flow, Guard, lyapunov_value
from hybridforce.simulation.results import (
    Event,
    HybridArc,
    Metrics,
    PendingMetrics,
    Piece,
    SimulationResult,
    Termination,
    credible_settling,
    empty_dense,
    termination_message,
)

_INF = math.inf

__all__ = [
    "EventLoop",
    "StopInside",
    "as_contact_model",
    "build_metrics",
    "build_result",
    "control_input",
    "enters_at_once",
]


@dataclass(frozen=True)
class StopInside:
    """Stop early once q = 1, in contact, inside {V_F <= r}: nothing can happen after.

    Attributes
    ----------
    P : ndarray, shape (2, 2)
        P_f.
    x1_F : float
        The force-loop equilibrium (mm).
    r : float
        The level.

    Used by analyses that only need the verdict (bounce or not); ``r`` must be
    a level whose sub-level set lies in x1 >= 0 and misses ell_gamma1.
    """

    P: np.ndarray
    x1_F: float
    r: float

    def __call__(self, x1: float, x2: float, q: int, contact: bool) -> bool:
        if q != 1 or not contact:
            return False
        return lyapunov_value(self.P, self.x1_F, x1, x2) <= self.r


def enters_at_once(f: Flow, x1: float, x2: float, guard: Guard) -> bool:
    """True when the flow of ``f`` from a point *on* ``guard``'s line enters g >= 0 at once.

    Decided by the direction of the flow (g' > 0, or g' = 0 < g''), not by the
    sign of g at the point, which is rounding noise on the line.

    Parameters
    ----------
    f : Flow
        The affine piece.
    x1, x2 : float
        A state on the guard's line.
    guard : Guard
        The event.

    Returns
    -------
    bool
        Whether the flow enters g >= 0 at once.
    """
    a = -f.k * x1 - f.d * x2 + f.u
    g1 = guard.n1 * x2 + guard.n2 * a
    if g1 != 0.0:
        return g1 > 0.0
    return guard.n1 * a + guard.n2 * (-f.k * x2 - f.d * a) > 0.0


def _reverse(g: Guard, h: Guard | None) -> bool:
    """True when ``g`` watches the boundary of ``h`` from its other side."""
    return g.reverse_of(h)


def _enters_along(guard: Guard, x1: float, x2: float, accel) -> bool:
    """As :func:`enters_at_once`, for any guard and any flow x1' = x2, x2' = accel(x1, x2).

    g' = grad g . (x2, a); when it is 0 the sign of g'' is taken from g' a
    short step along the flow (a tangency: rare, and decided either way on
    rounding noise).
    """
    a = accel(x1, x2)
    g1 = guard.rate(x1, x2, x2, a)
    if g1 != 0.0:
        return g1 > 0.0
    h = 1e-9  # s
    y1, y2 = x1 + h * x2, x2 + h * a
    return guard.rate(y1, y2, y2, accel(y1, y2)) > 0.0


def control_input(c: AffineControl, x1: float, x2: float, f_c: float, u_max: float) -> float:
    """u = clip(kappa(x, f_c), -u_max, u_max): the controller through the actuator.

    Parameters
    ----------
    c : AffineControl
        The controller of the current mode.
    x1, x2 : float
        The state (mm, mm/s).
    f_c : float
        The contact force (N).
    u_max : float
        The actuator limit (N); ``inf``: u is kappa itself, untouched.

    Returns
    -------
    float
        The input u (N).
    """
    u = c(x1, x2, f_c)
    if u_max == math.inf:
        return u
    return min(max(u, -u_max), u_max)


class EventLoop:
    """The hybrid event loop of one run: the semantics of H_cl, without numerics.

    :meth:`go` runs the loop and :meth:`result` freezes it into a
    :class:`~hybridforce.simulation.results.SimulationResult`. A simulation method
    subclasses it and implements the numerics protocol:

    * :meth:`locate` (f, guards, T) -> (tau, guard or None, x1, x2): the first
      guard to fire on the current piece within T, and the state there. It must
      put the event *on* the guard: the loop applies the event as located and
      never re-tests set membership a hair short of it.
    * :meth:`extent` () -> (max x1 on the surface side, max f_c, min f_c in contact)
      over :attr:`pieces`.
    * :meth:`settling` (final_force) -> time after which f_c stays within 2 % of
      f_c_d, or None.
    * :meth:`dense_output` () -> the dense fields of
      :class:`~hybridforce.simulation.results.HybridArc` (samples for plots).

    The loop itself owns the hybrid semantics: jumps keep x and t and add one
    to j; jumps have priority on C and D; a state that arrives in a jump set
    jumps at that instant; a guard the state sits on fires at t = 0 only when
    the flow enters it (:func:`enters_at_once`). It stops at t_max, at j_max
    (Zeno or chattering), at a non-finite state, inside ``stop`` (a certified
    invariant set), or after too many events without a jump.
    """

    method = ""
    #: The method needs an affine contact model (a closed form).
    needs_affine = False

    def __init__(
        self, p, model: ContactModel, sw: SwitchingLaw, ctrl, x1, x2, q0, t_max, j_max, stop
    ):
        self.p, self.model, self.sw, self.ctrl = p, model, sw, ctrl
        self.x0 = (x1, x2)
        self.q0 = q0
        self.t_max, self.j_max, self.stop = t_max, j_max, stop
        self.t, self.j, self.x1, self.x2 = 0.0, 0, x1, x2
        self.events: list[Event] = []
        self.pieces: list[Piece] = []
        self.points: list[tuple[float, int, float, float, int]] = []
        self.bounces = 0
        self.touched = False
        self.impact: float | None = None
        self.termination = Termination.T_MAX
        self.on: Guard | None = None  # guard of the event just applied: x lies on its line
        self.u_max = float(p.u_max)
        self.sat = 0  # actuator saturation: u = sat * u_max when +-1, kappa when 0
        self._flows: dict[tuple[int, bool], Flow] = {}  # unsaturated flows by (q, contact)
        if stop is not None and not self._stop_certified(stop):
            self.stop = None

    @classmethod
    def start(
        cls, params, x0, q0: int, law: str, contact: str | ContactModel, t_max: float, j_max: int,
        stop,
    ):  # fmt: skip
        """Build the run from names (contact model, law) and run the loop to its end.

        Parameters
        ----------
        params : LoopParams
            The loop.
        x0 : (float, float)
            Initial state (mm, mm/s).
        q0 : int
            Initial mode.
        law : str
            Registered law.
        contact : str or ContactModel
            A registered contact model by name (built with params.k_c, params.b_c),
            or a model instance (its own parameters, e.g. a
            :class:`~hybridforce.core.contact.HuntCrossley`).
        t_max : float
            Final flow time (s).
        j_max : int
            Jump limit.
        stop : StopInside or None
            Early stop.

        Returns
        -------
        EventLoop
            The finished run (``result`` freezes it).
        """
        model = as_contact_model(contact, params)
        if cls.needs_affine and not model.is_affine:
            raise ValueError(f"contact model {model.name!r} is not affine: use the ivp method")
        sw = switching_law(law, params)
        run = cls(
            params, model, sw, sw.controllers(), float(x0[0]), float(x0[1]), int(q0),
            float(t_max), int(j_max), stop,
        )  # fmt: skip
        run.go()
        return run

    def _jump(self, q: int) -> None:
        self.points.append((self.t, self.j, self.x1, self.x2, self.q))
        self.j += 1
        self.q = q
        self.events.append(Event(self.t, self.j, "jump", (self.x1, self.x2), q))
        self.points.append((self.t, self.j, self.x1, self.x2, self.q))

    def go(self) -> None:
        x1, x2, q = self.x1, self.x2, self.q0
        c = self.ctrl[q]
        fa = self.model.force(x1, x2, True)
        acc = control_input(c, x1, x2, fa, self.u_max) - fa
        self.side, self.contact = self.model.classify(x1, x2, acc)
        self.touched = self.side and self.contact
        self.q = q
        self.points.append((0.0, 0, x1, x2, q))
        fc = self.model.force(x1, x2, self.contact)
        qn = self.sw.initial_q(q, x1, x2, fc, self.side)
        if qn != q:
            self._jump(qn)
        saturable = self.u_max != math.inf
        arrived = True  # the state has just arrived: the saturation state is re-decided
        watched: dict[tuple[int, bool, bool], list[Guard]] = {}
        limit = 20 * self.j_max + 10_000
        for _ in range(limit):
            if self.j >= self.j_max:
                self.termination = Termination.J_MAX
                return
            if self.stop is not None and self.stop(self.x1, self.x2, self.q, self.contact):
                self.termination = Termination.SETTLED
                return
            if saturable and arrived:
                self._set_sat(self._classify_sat())
            arrived = True
            f = self._flow()
            # the guards of a region and mode are the same all run long: built once per key
            key = (self.q, self.side, self.contact)
            try:
                guards = watched[key]
            except KeyError:
                guards = watched[key] = self.model.guards(self.side, self.contact) + self.sw.guards(
                    self.q, self.side, self.contact, self.model
                )
            if saturable:
                guards = guards + self._sat_guards()
            hit = self._at_once(f, guards)
            if hit is not None:
                tau, x1n, x2n = 0.0, self.x1, self.x2
            else:
                tau, hit, x1n, x2n = self.locate(f, guards, self.t_max - self.t)
            self.on = hit
            self.pieces.append(
                Piece(
                    self.t,
                    self.t + tau,
                    self.j,
                    self.q,
                    self.contact,
                    self.side,
                    f,
                    (self.x1, self.x2),
                )
            )
            self.t += tau
            self.x1, self.x2 = x1n, x2n
            if not (-_INF < x1n < _INF and -_INF < x2n < _INF):  # not both finite
                self.termination = Termination.NON_FINITE
                self.points.append((self.t, self.j, x1n, x2n, self.q))
                return
            if hit is None:
                self.termination = Termination.T_MAX
                self.points.append((self.t, self.j, x1n, x2n, self.q))
                return
            if hit.kind == "jump":
                self._jump(hit.q)
                continue
            if hit.kind == "saturation":
                self.points.append((self.t, self.j, x1n, x2n, self.q))
                self._set_sat(hit.sat)
                arrived = False
                continue
            was_side = self.side
            self.side, self.contact = bool(hit.side), bool(hit.contact)
            if was_side and not self.side and self.touched:
                self.bounces += 1
            if hit.kind in ("contact", "release"):
                self.points.append((self.t, self.j, x1n, x2n, self.q))
                self.events.append(Event(self.t, self.j, hit.kind, (x1n, x2n), self.q))
                if hit.kind == "contact":
                    if not was_side and self.impact is None:
                        self.impact = x2n
                    self.touched = True
            fc = self.model.force(x1n, x2n, self.contact)
            qn = self.sw.settle(self.q, x1n, x2n, fc, self.side)
            if qn != self.q:
                self._jump(qn)
        self.termination = Termination.EVENT_LIMIT

    # -- actuator saturation ---------------------------------------------------

    def _flow(self) -> Flow:
        """The affine flow of the current piece (q, contact region, saturation state).

        Unsaturated flows are built once per (q, contact) and kept for the run.
        """
        if self.sat:
            return saturated_flow(self.sat * self.u_max, self.model, self.contact, self.p.mass)
        key = (self.q, self.contact)
        try:
            return self._flows[key]
        except KeyError:
            f = self._flows[key] = piece_flow(
                self.ctrl[self.q], self.model, self.contact, self.p.mass
            )
            return f

    def accel_function(self):
        """x2' = (u - f_c) / m on the current piece, u through the actuator limit: a function of (x1, x2).

        Returns
        -------
        callable
            accel(x1, x2) -> x2' (mm/s^2).
        """
        u, model, contact, m, um = (
            self.ctrl[self.q],
            self.model,
            self.contact,
            self.p.mass,
            self.u_max,
        )

        if um == math.inf:

            def accel(y1, y2):
                fc = model.force(y1, y2, contact)
                return (u(y1, y2, fc) - fc) / m

        else:

            def accel(y1, y2):
                fc = model.force(y1, y2, contact)
                return (min(max(u(y1, y2, fc), -um), um) - fc) / m

        return accel

    def _limit_guard(self, sign: float, leave: bool, sat: int) -> Guard:
        """sign (kappa - sign u_max) >= 0 on the current piece (reversed when ``leave``)."""
        c = self.ctrl[self.q]
        w = -sign if leave else sign
        af = c.af if self.contact else 0.0
        return self.model.level_guard(
            -w * c.a1, -w * c.a2, w * (c.u0 - sign * self.u_max), w * af, "saturation", sat=sat
        )

    def _sat_guards(self) -> list[Guard]:
        """Saturation events from the current state s: reaching a limit, or leaving it."""
        if self.sat == 0:
            return [self._limit_guard(1.0, False, 1), self._limit_guard(-1.0, False, -1)]
        return [self._limit_guard(float(self.sat), True, 0)]

    def _classify_sat(self) -> int:
        """The saturation state of a state that has just arrived; on a limit, the way the flow goes."""
        f = piece_flow(self.ctrl[self.q], self.model, self.contact, self.p.mass)
        for s in (1, -1):
            gd = self._limit_guard(float(s), False, s)
            g = gd.value(self.x1, self.x2)
            if g > 0.0 or (g == 0.0 and self._enters(f, gd)):
                return s
        return 0

    def _set_sat(self, s: int) -> None:
        if s == self.sat:
            return
        self.sat = s
        kind = "desaturate" if s == 0 else "saturate"
        self.events.append(Event(self.t, self.j, kind, (self.x1, self.x2), self.q))

    def _stop_certified(self, stop) -> bool:
        """Whether ``stop``'s set is invariant here: an affine model, and u below u_max on it.

        The certified sets (V_F <= r in force control) are those of eq. (5)
        and an unsaturated kappa_F. With a finite u_max the stop is kept only
        when |kappa_F| < u_max over the whole ellipse (its maximum there is
        closed form), so the actuator cannot saturate after the stop.
        """
        if not self.model.is_affine:
            return False
        if self.u_max == math.inf:
            return True
        if not isinstance(stop, StopInside) or 1 not in self.ctrl:
            return False
        c = self.ctrl[1]
        l1 = -c.a1 + c.af * self.model.k_c
        l2 = -c.a2 + c.af * self.model.b_c
        centre = l1 * stop.x1_F + c.u0
        lv = np.array([l1, l2])
        reach = math.sqrt(max(0.0, stop.r * float(lv @ np.linalg.solve(stop.P, lv))))
        return abs(centre) + reach < self.u_max

    def _at_once(self, f: Flow, guards: list[Guard]) -> Guard | None:
        """A guard that fires at t = 0: x is on its line and the flow enters it."""
        x1, x2, on = self.x1, self.x2, self.on
        for gd in guards:
            if type(gd) is Guard:  # a line: Guard.value and Guard.reverse_of, inline
                at = gd.n1 * x1 + gd.n2 * x2 + gd.o == 0.0 or (
                    on is not None
                    and on.linear
                    and gd.n1 == -on.n1
                    and gd.n2 == -on.n2
                    and gd.o == -on.o
                )
            else:
                at = gd.value(x1, x2) == 0.0 or _reverse(gd, on)
            if at and self._enters(f, gd):
                return gd
        return None

    def _enters(self, f: Flow, gd: Guard) -> bool:
        """Whether the current piece's flow enters ``gd`` at once from x (on its boundary)."""
        if gd.linear and self.model.is_affine:
            return enters_at_once(f, self.x1, self.x2, gd)
        return _enters_along(gd, self.x1, self.x2, self.accel_function())

    def locate(
        self, f: Flow, guards: list[Guard], T: float
    ) -> tuple[float, Guard | None, float, float]:
        """(tau, guard or None, x1, x2): the first guard to fire on the piece within T."""
        raise NotImplementedError

    def extent(self) -> tuple[float, float, float]:
        """(max x1 on the surface side, max f_c, min f_c in contact) over the pieces."""
        raise NotImplementedError

    def settling(self, final_force: float) -> float | None:
        """Time after which f_c stays within +-2 % of f_c_d to the end, or None."""
        raise NotImplementedError

    def dense_output(self) -> dict:
        """The dense fields of the arc (samples for plots)."""
        raise NotImplementedError

    def result(
        self, law: str, contact: str | ContactModel | None, dense: bool, f_c_max: float | None
    ) -> SimulationResult:
        """Freeze the run: :func:`build_result` (metrics and arc are built outside the loop)."""
        name = contact if isinstance(contact, str) else self.model.name
        return build_result(self, law, name, dense, f_c_max)


def as_contact_model(contact: str | ContactModel, params) -> ContactModel:
    """The contact model of a run: ``contact`` itself, or the registered one of that name.

    Parameters
    ----------
    contact : str or ContactModel
        A name of :data:`~hybridforce.core.contact.CONTACT_MODELS` (built with
        ``params.k_c``, ``params.b_c`` and the defaults of its own
        parameters: ``hunt-crossley`` matched to k_c at the force loop's
        equilibrium x1_F, as the command line and a file's ``environment``
        build it) or a model.
    params : LoopParams
        The loop.

    Returns
    -------
    ContactModel
    """
    if isinstance(contact, ContactModel):
        return contact
    if contact == HuntCrossley.name:
        return HuntCrossley.matched(params.k_c, params.b_c, params.x1_F)
    return contact_model(contact, params.k_c, params.b_c)


def build_result(
    loop: EventLoop, law: str, contact: str, dense: bool, f_c_max: float | None
) -> SimulationResult:
    """The SimulationResult of a finished run: arc, events, metrics (through the method's hooks).

    Parameters
    ----------
    loop : EventLoop
        A run after :meth:`EventLoop.go`.
    law, contact : str
        Names for the result.
    dense : bool
        Also sample the arc densely (the method's ``dense_output``).
    f_c_max : float or None
        Maximum allowed force, for ``exceeds_f_c_max``.

    Returns
    -------
    SimulationResult
    """
    if not loop.points or loop.points[-1][0] != loop.t or loop.points[-1][1] != loop.j:
        loop.points.append((loop.t, loop.j, loop.x1, loop.x2, loop.q))
    pts = np.array([(t, j, a, b, q) for t, j, a, b, q in loop.points], dtype=float)
    arc_kw = dict(t=pts[:, 0], j=pts[:, 1].astype(int), x=pts[:, 2:4], q=pts[:, 4].astype(int))
    arc = HybridArc(**arc_kw, **(loop.dense_output() if dense else empty_dense()))
    metrics = PendingMetrics(partial(build_metrics, loop, f_c_max), loop.termination)
    return SimulationResult(
        params=loop.p, x0=loop.x0, q0=loop.q0, law=law, contact=contact, method=loop.method, t_max=loop.t_max,
        j_max=loop.j_max, arc=arc, events=tuple(loop.events), metrics=metrics,
        message=termination_message(loop.termination, loop.t, loop.j), f_c_max=f_c_max, pieces=tuple(loop.pieces),
    )  # fmt: skip


def build_metrics(loop: EventLoop, f_c_max: float | None) -> Metrics:
    """The Metrics of a finished run, exact where the method's ``extent`` and ``settling`` are.

    Parameters
    ----------
    loop : EventLoop
        A run after :meth:`EventLoop.go`.
    f_c_max : float or None
        Maximum allowed force.

    Returns
    -------
    Metrics
    """
    fd = loop.p.f_c_d
    pen, peak, low = loop.extent()
    final_force = loop.model.force(loop.x1, loop.x2, loop.contact)
    touched_any = any(pc.contact for pc in loop.pieces) or loop.contact
    settle, late = credible_settling(loop.settling(final_force), loop.t)
    return Metrics(
        bounced=loop.bounces > 0,
        bounces=loop.bounces,
        jumps=loop.j,
        impact_velocity=loop.impact,
        peak_penetration=pen,
        peak_force=peak,
        exceeds_f_c_max=None if f_c_max is None else bool(peak > f_c_max),
        force_overshoot=max(0.0, peak - fd) / fd if touched_any else None,
        settling_time=settle,
        final_state=(loop.x1, loop.x2),
        final_q=loop.q,
        final_force=final_force,
        termination=loop.termination,
        min_contact_force=low if math.isfinite(low) else None,
        settled_late=late,
    )
