"""The plant and its controllers: loop parameters, the closed-form flow, kappa_P and kappa_F.

Everything here is affine, and that is the point: the plant (4) is a unit
mass (or mass m: the flow divides by it), the contact force (5) is linear in the state on each side of the
surface, and both controllers (6), (7) are affine in the state and in f_c.
So on every *piece* (a controller, and a contact region) the closed loop is

    x1' = x2,    x2' = -k x1 - d x2 + u,

which :class:`Flow` integrates in closed form. The boundaries between pieces
(the surface x1 = 0, the lines f_c = gamma) are lines ``n . x + o = 0``, and
crossing one is an *event* (:class:`Guard`).

A switching law (:mod:`hybridforce.core.laws`) decides which controller is on (the
logic variable ``q``); a contact model (:mod:`hybridforce.core.contact`) decides
which states are in contact. Each is one class in its module with a registry
entry.

An actuator limit ``u_max`` (:class:`LoopParams`) keeps the loop piecewise
affine: where u = clip(kappa, -u_max, u_max) is held at a limit the piece is
m x2' = +-u_max - f_c (:func:`hybridforce.core.contact.saturated_flow`), and the limits kappa = +-u_max
are lines of the piece (guards of kind ``"saturation"``; the event loop,
:mod:`hybridforce.simulation.engine`, carries the saturation state).

Units are the paper's: mm, s, N; mass in N s^2/mm (1 kg = 0.001), 1 by default.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

__all__ = [
    "AffineControl",
    "Flow",
    "ForceControl",
    "Guard",
    "LoopParams",
    "PositionControl",
    "cs",
    "kappa_F",
    "kappa_P",
    "lyapunov_value",
]

# ---------------------------------------------------------------------------
# Parameters of the closed loop


@dataclass(frozen=True)
class LoopParams:
    """Numbers that define one closed loop H_cl (Section IV-D).

    Attributes
    ----------
    k_c, b_c : float
        Contact stiffness (N/mm) and damping (N s/mm), eq. (5).
    k_p, k_d : float
        Position gains of kappa_P, eq. (6).
    k_f : float
        Force gain of kappa_F, eq. (7).
    x1_d : float
        Position set-point x1^d (mm).
    f_c_d : float
        Force set-point f_c^d (N).
    gamma1, gamma2 : float
        Hysteresis thresholds (N), gamma1 < gamma2.
    extra : tuple of (str, float)
        Parameters of other switching laws (:mod:`hybridforce.core.laws`), by name.
    mass : float
        Effective mass m of the plant m x1'' = u - f_c (N s^2/mm; 1 kg = 0.001).
        The paper's plant (4) is m = 1.
    u_max : float
        Actuator limit (N): u is saturated to [-u_max, u_max]; ``inf`` for none.
    k_v : float
        Velocity damping injected into kappa_F (N s/mm): u = f_c + k_f (f_c^d - f_c) - k_v x2.
        0, the default, is the paper's kappa_F exactly.
    """

    k_c: float
    b_c: float
    k_p: float
    k_d: float
    k_f: float
    x1_d: float
    f_c_d: float
    gamma1: float
    gamma2: float
    extra: tuple[tuple[str, float], ...] = ()
    mass: float = 1.0
    u_max: float = math.inf
    k_v: float = 0.0

    def param(self, name: str, default: float) -> float:
        """A switching law's own parameter from ``extra`` (e.g. ``phi1``), or ``default``."""
        return dict(self.extra).get(name, default)

    @property
    def x1_F(self) -> float:
        """Force-loop equilibrium position f_c^d / k_c (mm)."""
        return self.f_c_d / self.k_c

    @property
    def x1_P(self) -> float:
        """Position-loop equilibrium in contact, k_p x1_d / (k_p + k_c) (mm), Fig. 6."""
        return self.k_p * self.x1_d / (self.k_p + self.k_c)


# ---------------------------------------------------------------------------
# Closed-form flow of one affine piece


@dataclass(frozen=True)
class Flow:
    """The affine flow x1' = x2, x2' = -k x1 - d x2 + u, in closed form.

    With y = x1 - u/k (k > 0), s = d^2/4 - k and the functions
    C(t) = cosh/cos/1 and S(t) = sinh(mu t)/mu, sin(w t)/w, t
    (s > 0, s < 0, s = 0), the solution is

        y(t)  = e^{-dt/2} [ y0 C + (v0 + d y0 / 2) S ]
        x2(t) = e^{-dt/2} [ v0 C - (d v0 / 2 + k y0) S ]

    which is stable through critical damping. With k = 0 (and d = 0) the flow
    is constant acceleration: x1 = x1_0 + v0 t + u t^2 / 2.

    The per-flow constants of the closed form are computed once, at
    construction: ``s`` = d^2/4 - k, ``h`` = d/2 and ``r`` = sqrt(|s|)
    (w when s < 0, mu when s > 0, 0 at critical damping). They are not
    fields: equality, hashing and the repr are those of (k, d, u).
    """

    k: float
    d: float
    u: float
    s: float = field(init=False, repr=False, compare=False)
    h: float = field(init=False, repr=False, compare=False)
    r: float = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        # written into __dict__ (the class is frozen): no __setattr__ per constant
        v = self.__dict__
        s = 0.25 * self.d * self.d - self.k
        v["s"] = s
        v["h"] = 0.5 * self.d
        v["r"] = math.sqrt(-s if s < 0.0 else s)

    @property
    def x1_eq(self) -> float:
        """Equilibrium position u/k (mm); NaN when k = 0."""
        return self.u / self.k if self.k > 0 else math.nan

    @property
    def time_scale(self) -> float:
        """A characteristic time of the piece (s): 1/|eigenvalue| scale."""
        if self.k > 0:
            return 1.0 / math.sqrt(self.k)
        return 1.0


def cs(flow: Flow, t: float) -> tuple[float, float]:
    """Return (e^{-dt/2} C(t), e^{-dt/2} S(t)) for ``flow``, overflow-safe.

    Parameters
    ----------
    flow : Flow
        The piece; its ``s``, ``h``, ``r`` choose and scale C and S.
    t : float
        Time along the piece (s), >= 0.

    Returns
    -------
    (float, float)
        e^{-dt/2} C(t) and e^{-dt/2} S(t) (the latter in s), with C, S of
        :class:`Flow`; for s > 0 and mu t >= 1 each is formed from
        e^{(+-mu - d/2) t} so that e^{-dt/2} cosh(mu t) cannot overflow.
    """
    s = flow.s
    h = flow.h
    if s < 0.0:
        w = flow.r
        e = math.exp(-h * t)
        return e * math.cos(w * t), e * math.sin(w * t) / w
    if s > 0.0:
        mu = flow.r
        z = mu * t
        if z < 1.0:
            e = math.exp(-h * t)
            sh = t if z == 0.0 else math.sinh(z) / mu
            return e * math.cosh(z), e * sh
        e1 = math.exp((mu - h) * t)
        e2 = math.exp((-mu - h) * t)
        return 0.5 * (e1 + e2), 0.5 * (e1 - e2) / mu
    e = math.exp(-h * t)
    return e, e * t


# ---------------------------------------------------------------------------
# Controllers: u = -a1 x1 - a2 x2 + af f_c + u0


@dataclass(frozen=True)
class AffineControl:
    """A controller u = -a1 x1 - a2 x2 + af f_c + u0 (affine in x and f_c)."""

    a1: float
    a2: float
    af: float
    u0: float

    def __call__(self, x1: float, x2: float, f_c: float) -> float:
        return -self.a1 * x1 - self.a2 * x2 + self.af * f_c + self.u0


@dataclass(frozen=True)
class PositionControl(AffineControl):
    """kappa_P, eq. (6), evaluated as printed: -k_p (x1 - x1_d) - k_d x2 (numpy-broadcast)."""

    k_p: float = 0.0
    k_d: float = 0.0
    x1_d: float = 0.0

    def __call__(self, x1, x2, f_c):
        return -self.k_p * (x1 - self.x1_d) - self.k_d * x2


@dataclass(frozen=True)
class ForceControl(AffineControl):
    """kappa_F, eq. (7), evaluated as printed: f_c + k_f (f_c_d - f_c), less k_v x2 (numpy-broadcast).

    With damping injection k_v > 0 (N s/mm) the loop in contact is
    m x1'' + (k_f b_c + k_v) x1' + k_f k_c x1 = k_f f_c^d: the same set-point,
    more damping (docs/method.md §10). k_v = 0 is the paper's kappa_F, to the bit.
    """

    k_f: float = 0.0
    f_c_d: float = 0.0
    k_v: float = 0.0

    def __call__(self, x1, x2, f_c):
        u = f_c + self.k_f * (self.f_c_d - f_c)
        return u - self.k_v * x2 if self.k_v else u


def kappa_P(p: LoopParams) -> AffineControl:
    """Position controller, eq. (6): -k_p (x1 - x1_d) - k_d x2.

    Parameters
    ----------
    p : LoopParams
        The loop (its k_p, k_d, x1_d are used).

    Returns
    -------
    AffineControl
        A :class:`PositionControl` with a1 = k_p, a2 = k_d, af = 0,
        u0 = k_p x1_d.
    """
    return PositionControl(p.k_p, p.k_d, 0.0, p.k_p * p.x1_d, p.k_p, p.k_d, p.x1_d)


def kappa_F(p: LoopParams) -> AffineControl:
    """Force controller, eq. (7): f_c + k_f (f_c_d - f_c), with the damping k_v x2 subtracted.

    Parameters
    ----------
    p : LoopParams
        The loop (its k_f, f_c_d and k_v are used).

    Returns
    -------
    AffineControl
        A :class:`ForceControl` with a1 = 0, a2 = k_v, af = 1 - k_f, u0 = k_f f_c_d.
    """
    return ForceControl(0.0, p.k_v, 1.0 - p.k_f, p.k_f * p.f_c_d, p.k_f, p.f_c_d, p.k_v)


# ---------------------------------------------------------------------------
# Guards: events where n . x + o crosses zero upward


@dataclass(frozen=True)
class Guard:
    """An event: ``n1 x1 + n2 x2 + o`` reaches zero from below.

    ``kind`` is ``"contact"``, ``"release"``, ``"side"`` (a region boundary
    that is not a change of contact), ``"jump"`` or ``"saturation"`` (the
    actuator enters or leaves its limit: neither a contact change nor a jump).
    ``contact``/``side`` give the region after a region event; ``q`` the mode
    after a jump; ``sat`` the saturation state (-1, 0, +1) after a saturation
    event.

    A guard of a contact model whose force is not affine is not a line
    (:class:`hybridforce.core.contact.ForceGuard`); it overrides :meth:`value`,
    :meth:`gradient` and :meth:`reverse_of`, and has ``linear`` False.
    """

    n1: float
    n2: float
    o: float
    kind: str
    contact: bool | None = None
    side: bool | None = None
    q: int | None = None
    sat: int | None = None

    #: The guard is the line n . x + o = 0 (the closed form can locate it).
    linear: ClassVar[bool] = True

    def value(self, x1: float, x2: float) -> float:
        """g(x) = n1 x1 + n2 x2 + o."""
        return self.n1 * x1 + self.n2 * x2 + self.o

    def gradient(self, x1: float, x2: float) -> tuple[float, float]:
        """(dg/dx1, dg/dx2) at x: the normal (n1, n2) of a line."""
        return self.n1, self.n2

    def rate(self, x1: float, x2: float, v: float, a: float) -> float:
        """g' = grad g . (v, a) along a flow with x1' = v, x2' = a."""
        g1, g2 = self.gradient(x1, x2)
        return g1 * v + g2 * a

    def reverse_of(self, other: Guard | None) -> bool:
        """True when this guard watches the boundary of ``other`` from its other side."""
        return (
            other is not None
            and other.linear
            and self.n1 == -other.n1
            and self.n2 == -other.n2
            and self.o == -other.o
        )


def lyapunov_value(P: np.ndarray, x1_F: float, x1, x2):
    """V_F(x) = z^T P_f z with z = (x1 - x1_F, x2); numpy-broadcast over x1, x2.

    Parameters
    ----------
    P : ndarray, shape (2, 2)
        P_f of Lemma 5.1, eq. (10).
    x1_F : float
        Force-loop equilibrium f_c^d / k_c (mm).
    x1, x2 : float or ndarray
        Position (mm) and velocity (mm/s).

    Returns
    -------
    float or ndarray
        V_F at the given states.
    """
    if isinstance(x1, float) and isinstance(x2, float):  # the event loop's scalar path
        z1 = x1 - x1_F
        return float(P[0, 0] * z1 * z1 + 2.0 * P[0, 1] * z1 * x2 + P[1, 1] * x2 * x2)
    z1 = np.asarray(x1, dtype=float) - x1_F
    z2 = np.asarray(x2, dtype=float)
    out = P[0, 0] * z1 * z1 + 2.0 * P[0, 1] * z1 * z2 + P[1, 1] * z2 * z2
    return float(out) if np.ndim(out) == 0 else out
