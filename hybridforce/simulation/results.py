"""What a simulation returns: events, the hybrid arc, metrics, and the result itself.

Every simulation method (:data:`hybridforce.simulation.driver.METHODS`) returns a
:class:`SimulationResult`; analyses that need only the outcome get a
:class:`Verdict`. Failures are data: ``termination`` says how a run ended.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from hybridforce.core.laws import law_parameters
from hybridforce.core.model import Flow, LoopParams

__all__ = [
    "Event",
    "HybridArc",
    "Metrics",
    "PendingMetrics",
    "Piece",
    "SimulationResult",
    "SETTLE_MARGIN",
    "Termination",
    "credible_settling",
    "Verdict",
    "empty_dense",
    "termination_message",
]


class Termination(StrEnum):
    """How a run ended. A ``str``: its value is what the JSON prints (``"t_max"`` ...).

    ``bounced`` ends only a batched run that stops at its first bounce
    (:func:`hybridforce.simulation.batch.run_batch`, ``until_bounce``).
    """

    T_MAX = "t_max"
    J_MAX = "j_max"
    NON_FINITE = "non_finite"
    EVENT_LIMIT = "event_limit"
    SETTLED = "settled"
    BOUNCED = "bounced"

    @property
    def code(self) -> int:
        """The small integer the batched engine stores for this termination."""
        return _TERMINATION_ORDER.index(self)

    @classmethod
    def from_code(cls, code: int) -> Termination:
        """The termination stored as ``code`` (:attr:`code`)."""
        return _TERMINATION_ORDER[code]


_TERMINATION_ORDER = tuple(Termination)


@dataclass(frozen=True)
class Event:
    """One event point of the hybrid arc.

    ``kind`` is ``contact`` (x1 reaches the surface, or the unilateral
    surface is touched again), ``release`` (contact is lost), ``jump``
    (q changes), or, with an actuator limit, ``saturate``/``desaturate``
    (u reaches or leaves +-u_max). ``x`` is the state at the event, ``q`` the mode after it,
    ``j`` the jump counter after it.
    """

    t: float
    j: int
    kind: str
    x: tuple[float, float]
    q: int

    def to_dict(self) -> dict:
        return {"t": self.t, "j": self.j, "kind": self.kind, "x": list(self.x), "q": self.q}


@dataclass(frozen=True, eq=False)
class Piece:
    """One flow interval [t0, t1] at fixed (j, q, contact) with its closed-form flow."""

    t0: float
    t1: float
    j: int
    q: int
    contact: bool
    side: bool
    flow: Flow
    x0: tuple[float, float]


@dataclass(frozen=True, eq=False)
class HybridArc:
    """The solution on its hybrid time domain.

    ``t``, ``j``, ``x`` (n, 2), ``q`` hold every piece boundary (before and
    after each jump, so a jump appears as two points with the same t).
    ``dense_*`` hold samples for plotting, with ``dense_f_c`` the contact
    force; an empty array when dense output was not asked for.
    ``dense_u`` and ``dense_f_meas``, when a method records them (the sampled
    loop), hold the input u the actuator applied and the measured (filtered,
    noisy) force at the same samples; None when the method does not record
    them (the continuous methods: there u = kappa_q(x, f_c) and the measured
    force is the true one).
    """

    t: np.ndarray
    j: np.ndarray
    x: np.ndarray
    q: np.ndarray
    dense_t: np.ndarray
    dense_j: np.ndarray
    dense_x: np.ndarray
    dense_q: np.ndarray
    dense_f_c: np.ndarray
    dense_u: np.ndarray | None = None
    dense_f_meas: np.ndarray | None = None


@dataclass(frozen=True)
class Metrics:
    """What happened, in numbers (units: mm, mm/s, N, s)."""

    bounced: bool
    bounces: int
    jumps: int
    impact_velocity: float | None
    peak_penetration: float
    peak_force: float
    exceeds_f_c_max: bool | None
    force_overshoot: float | None
    settling_time: float | None
    final_state: tuple[float, float]
    final_q: int
    final_force: float
    termination: str
    min_contact_force: float | None = None
    #: The time the force entered the band for good, when it did in the run's last tenth:
    #: too late to call it settled (:func:`credible_settling`); None otherwise.
    settled_late: float | None = None

    #: Terminations that are a failure of the run: Zeno or chattering, divergence, grazing.
    FAILED_TERMINATIONS = ("j_max", "non_finite", "event_limit")

    @property
    def failed(self) -> bool:
        """The run failed: it bounced, chattered (j_max), diverged, grazed, or exceeded f_c_max.

        Every command that runs one start exits 1 on this, and only on this.
        """
        return (
            self.bounced
            or self.termination in self.FAILED_TERMINATIONS
            or bool(self.exceeds_f_c_max)
        )

    def to_dict(self) -> dict:
        """The JSON form (docs/json.md)."""
        return {
            "bounced": self.bounced,
            "bounces": self.bounces,
            "jumps": self.jumps,
            "impact_velocity": self.impact_velocity,
            "peak_penetration": self.peak_penetration,
            "peak_force": self.peak_force,
            "exceeds_f_c_max": self.exceeds_f_c_max,
            "force_overshoot": self.force_overshoot,
            "settling_time": self.settling_time,
            "final_state": list(self.final_state),
            "final_q": self.final_q,
            "final_force": self.final_force,
            "termination": self.termination,
            "min_contact_force": self.min_contact_force,
        }


class _LazyMetrics:
    """The ``metrics`` field of :class:`SimulationResult`: built on first access.

    A method may give the result its :class:`Metrics`, or a function of no
    arguments that builds them, with a ``termination`` attribute (a
    :class:`PendingMetrics`); the function is called once, on first access,
    and its Metrics kept. A run whose metrics are never read never computes
    them.
    """

    def __set_name__(self, owner, name):
        self.slot = "_" + name

    def __get__(self, obj, objtype=None):
        if obj is None:
            raise AttributeError("metrics")  # the class attribute: no default for the dataclass
        v = obj.__dict__[self.slot]
        if not isinstance(v, Metrics):
            v = obj.__dict__[self.slot] = v()
        return v

    def __set__(self, obj, value):
        obj.__dict__[self.slot] = value


class PendingMetrics:
    """Metrics not built yet: ``build()`` builds them, ``termination`` is known already.

    Parameters
    ----------
    build : callable
        build() -> Metrics.
    termination : str
        How the run ended (a :class:`Termination`).
    """

    __slots__ = ("build", "termination")

    def __init__(self, build, termination: str):
        self.build = build
        self.termination = termination

    def __call__(self) -> Metrics:
        return self.build()


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """A simulation of H_cl: arc, events, metrics and how it ended.

    Failures are data: ``termination`` is one of ``t_max``, ``j_max``
    (Zeno or chattering: the run hit the jump limit), ``non_finite``,
    ``settled`` (stopped early inside a certified set) or ``event_limit``;
    ``message`` says it in words.

    ``metrics`` may be given as a :class:`PendingMetrics`: they are then
    built on first access (once; the result keeps them), so a run whose
    metrics are never read does not compute them. ``termination`` does not
    build them.
    """

    params: LoopParams
    x0: tuple[float, float]
    q0: int
    law: str
    contact: str
    method: str
    t_max: float
    j_max: int
    arc: HybridArc
    events: tuple[Event, ...]
    metrics: Metrics = _LazyMetrics()  # type: ignore[assignment]  # a descriptor, no default
    message: str
    f_c_max: float | None = None
    pieces: tuple[Piece, ...] = field(default=(), repr=False)

    @property
    def termination(self) -> str:
        return self.__dict__["_metrics"].termination  # Metrics or PendingMetrics: not built here

    def __getstate__(self) -> dict:
        self.metrics  # noqa: B018  # built before pickling: the function that builds them is not picklable
        return dict(self.__dict__)

    def to_dict(self, events: bool = True) -> dict:
        p = self.params
        out = {
            "method": self.method,
            "law": self.law,
            "contact": self.contact,
            "x0": list(self.x0),
            "q0": self.q0,
            "t_max": self.t_max,
            "j_max": self.j_max,
            "environment": {"k_c": p.k_c, "b_c": p.b_c},
            "setpoint": {"f_c_d": p.f_c_d, "f_c_max": self.f_c_max},
            "controller": {
                "k_p": p.k_p,
                "k_d": p.k_d,
                "k_f": p.k_f,
                "x1_d": p.x1_d,
                "gamma1": p.gamma1,
                "gamma2": p.gamma2,
                **({"k_v": p.k_v} if p.k_v else {}),
                **law_parameters(p, [self.law]),
            },
            **self.metrics.to_dict(),
            "message": self.message,
        }
        if events:
            out["events"] = [e.to_dict() for e in self.events]
            a = self.arc
            out["arc"] = {
                "t": a.t.tolist(),
                "j": a.j.tolist(),
                "x": a.x.tolist(),
                "q": a.q.tolist(),
            }
        return out


@dataclass(frozen=True)
class Verdict:
    """The outcome of a run without its arc or metrics: what a frontier or a grid needs."""

    bounced: bool
    bounces: int
    jumps: int
    final_state: tuple[float, float]
    final_q: int
    termination: str


#: A settling time counts only when at least this share of the run is left after it.
SETTLE_MARGIN = 0.1


def credible_settling(t_settle: float | None, t_end: float) -> tuple[float | None, float | None]:
    """A run's settling time, or None when the force entered the band in the run's last tenth.

    The force "settles" at the last time it enters the ±2 % band and stays to
    the end; that says little when the run ends right after. So a settling
    time counts only when at least :data:`SETTLE_MARGIN` of the run remains.

    Parameters
    ----------
    t_settle : float or None
        The last entry into the band (s), or None when the run ends outside it.
    t_end : float
        The run's end (s).

    Returns
    -------
    (float or None, float or None)
        The settling time to report, and the late entry when it was rejected.
    """
    if t_settle is None or t_end <= 0.0:
        return t_settle, None
    if t_end - t_settle < SETTLE_MARGIN * t_end:
        return None, t_settle
    return t_settle, None


def termination_message(term: str, t: float, j: int) -> str:
    """A sentence for each way a run can end.

    Parameters
    ----------
    term : str
        A :class:`Termination`.
    t : float
        The final flow time (s).
    j : int
        The final jump count.

    Returns
    -------
    str
    """
    return {
        "t_max": f"reached t_max at t = {t:.6g} s after {j} jumps",
        "j_max": f"Zeno or chattering: hit the jump limit j_max = {j} at t = {t:.6g} s",
        "non_finite": f"state became non-finite at t = {t:.6g} s",
        "settled": f"stopped at t = {t:.6g} s inside the certified set (force control, V_F <= r)",
        "event_limit": f"too many contact events without jumps by t = {t:.6g} s (grazing contact)",
    }[term]


def empty_dense() -> dict:
    """The dense fields of a :class:`HybridArc` without samples (dense output not asked for).

    Returns
    -------
    dict
        Empty arrays for every dense field.
    """
    e = np.empty(0)
    return dict(
        dense_t=e,
        dense_j=e.astype(int),
        dense_x=np.empty((0, 2)),
        dense_q=e.astype(int),
        dense_f_c=e,
    )
