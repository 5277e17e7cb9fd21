"""Plant, contact models, controllers and switching laws of H_cl.

Everything here is affine, and that is the point: the plant (4) is a unit
mass, the contact force (5) is linear in the state on each side of the
surface, and both controllers (6), (7) are affine in the state and in f_c.
So on every *piece* (a controller, and a contact region) the closed loop is

    x1' = x2,    x2' = -k x1 - d x2 + u,

which :class:`Flow` integrates in closed form. The boundaries between pieces
(the surface x1 = 0, the lines f_c = gamma) are lines ``n . x + o = 0``, and
crossing one is an *event* (:class:`Guard`).

A switching law decides which controller is on (the logic variable ``q``);
a contact model decides which states are in contact. Each is a small class
with a registry entry, so a new law or contact model is a small addition here.

Units are the paper's: mm, s, N, unit mass.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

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
    """

    k: float
    d: float
    u: float

    @property
    def s(self) -> float:
        return 0.25 * self.d * self.d - self.k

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
    """Return (e^{-dt/2} C(t), e^{-dt/2} S(t)) for ``flow``, overflow-safe."""
    s = flow.s
    h = 0.5 * flow.d
    if s < 0.0:
        w = math.sqrt(-s)
        e = math.exp(-h * t)
        return e * math.cos(w * t), e * math.sin(w * t) / w
    if s > 0.0:
        mu = math.sqrt(s)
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


def kappa_P(p: LoopParams) -> AffineControl:
    """Position controller, eq. (6): -k_p (x1 - x1_d) - k_d x2."""
    return AffineControl(p.k_p, p.k_d, 0.0, p.k_p * p.x1_d)


def kappa_F(p: LoopParams) -> AffineControl:
    """Force controller, eq. (7): f_c + k_f (f_c_d - f_c)."""
    return AffineControl(0.0, 0.0, 1.0 - p.k_f, p.k_f * p.f_c_d)


def controllers(p: LoopParams) -> tuple[AffineControl, AffineControl]:
    """(kappa_P, kappa_F): the controller selected by q = 0 and q = 1."""
    return kappa_P(p), kappa_F(p)


# ---------------------------------------------------------------------------
# Guards: events where n . x + o crosses zero upward


@dataclass(frozen=True)
class Guard:
    """An event: ``n1 x1 + n2 x2 + o`` reaches zero from below.

    ``kind`` is ``"contact"``, ``"release"``, ``"side"`` (a region boundary
    that is not a change of contact), or ``"jump"``. ``contact``/``side``
    give the region after a region event; ``q`` the mode after a jump.
    """

    n1: float
    n2: float
    o: float
    kind: str
    contact: bool | None = None
    side: bool | None = None
    q: int | None = None

    def value(self, x1: float, x2: float) -> float:
        return self.n1 * x1 + self.n2 * x2 + self.o


# ---------------------------------------------------------------------------
# Contact models


class ContactModel:
    """Interface of a contact model: the force, and the region guards.

    The simulator tracks two flags: ``side`` (x1 >= 0) and ``contact`` (the
    contact force law is active). Both change only at located events.
    """

    name: ClassVar[str]

    def __init__(self, k_c: float, b_c: float):
        self.k_c = k_c
        self.b_c = b_c

    def kv(self, x1: float, x2: float) -> float:
        """Kelvin-Voigt force k_c x1 + b_c x2 (N), eq. (5), without the region test."""
        return self.k_c * x1 + self.b_c * x2

    def force(self, x1: float, x2: float, contact: bool) -> float:
        """Contact force f_c (N) in the given region."""
        return self.kv(x1, x2) if contact else 0.0

    def measured_force(self, x1: float, x2: float) -> float:
        """f_c by the model's own definition at a point (no region flags)."""
        raise NotImplementedError

    def classify(self, x1: float, x2: float, accel_in_contact: float) -> tuple[bool, bool]:
        """(side, contact) of an initial state; ties on x1 = 0 go the way the flow goes."""
        raise NotImplementedError

    def guards(self, side: bool, contact: bool) -> list[Guard]:
        """Region events to watch from the region (side, contact)."""
        raise NotImplementedError


def _side_of(x1: float, x2: float, accel: float) -> bool:
    if x1 != 0.0:
        return x1 > 0.0
    if x2 != 0.0:
        return x2 > 0.0
    return accel >= 0.0


class KelvinVoigt(ContactModel):
    """The paper's law, eq. (5): f_c = k_c x1 + b_c x2 whenever x1 >= 0 (it can pull)."""

    name = "kelvin-voigt"

    def measured_force(self, x1: float, x2: float) -> float:
        return self.kv(x1, x2) if x1 >= 0.0 else 0.0

    def classify(self, x1, x2, accel_in_contact):
        side = _side_of(x1, x2, accel_in_contact)
        return side, side

    def guards(self, side, contact):
        if side:
            return [Guard(-1.0, 0.0, 0.0, "release", contact=False, side=False)]
        return [Guard(1.0, 0.0, 0.0, "contact", contact=True, side=True)]


class Unilateral(ContactModel):
    """Eq. (5) clamped at zero: a surface can push but not pull.

    In contact while x1 >= 0 and k_c x1 + b_c x2 >= 0. Losing contact with
    x1 >= 0 (the arm retreats faster than the surface recovers) is a
    ``release`` event; touching the still-compressed surface again is a
    ``contact`` event.
    """

    name = "unilateral"

    def measured_force(self, x1: float, x2: float) -> float:
        return max(0.0, self.kv(x1, x2)) if x1 >= 0.0 else 0.0

    def classify(self, x1, x2, accel_in_contact):
        side = _side_of(x1, x2, accel_in_contact)
        if not side:
            return False, False
        f = self.kv(x1, x2)
        if f != 0.0:
            return True, f > 0.0
        # on f = 0: contact if the force grows, i.e. k_c x2 + b_c x2' >= 0
        return True, self.k_c * x2 + self.b_c * accel_in_contact >= 0.0

    def guards(self, side, contact):
        kc, bc = self.k_c, self.b_c
        if not side:
            return [Guard(1.0, 0.0, 0.0, "contact", contact=True, side=True)]
        if contact:
            return [
                Guard(-1.0, 0.0, 0.0, "release", contact=False, side=False),
                Guard(-kc, -bc, 0.0, "release", contact=False, side=True),
            ]
        return [
            Guard(kc, bc, 0.0, "contact", contact=True, side=True),
            Guard(-1.0, 0.0, 0.0, "side", contact=False, side=False),
        ]


CONTACT_MODELS: dict[str, type[ContactModel]] = {
    KelvinVoigt.name: KelvinVoigt,
    Unilateral.name: Unilateral,
}


def contact_model(name: str, k_c: float, b_c: float) -> ContactModel:
    """Build a contact model by name (``kelvin-voigt`` or ``unilateral``)."""
    try:
        return CONTACT_MODELS[name](k_c, b_c)
    except KeyError:
        raise ValueError(
            f"unknown contact model {name!r}; expected one of {sorted(CONTACT_MODELS)}"
        ) from None


# ---------------------------------------------------------------------------
# Switching laws


class SwitchingLaw:
    """Interface of a switching law: which controller (q) is on.

    ``settle`` is the jump map applied when a state *arrives* somewhere
    (at the start, or after a contact event): it returns the new q, so an
    arrival inside the jump set D jumps at once. ``guards`` are the law's own
    events, located on the flow; their effect is applied as located, never
    re-tested a hair short of the guard.
    """

    name: ClassVar[str]

    def __init__(self, p: LoopParams):
        self.p = p

    def initial_q(self, q0: int, x1: float, x2: float, f_c: float, side: bool) -> int:
        return self.settle(q0, x1, x2, f_c, side)

    def settle(self, q: int, x1: float, x2: float, f_c: float, side: bool) -> int:
        raise NotImplementedError

    def guards(self, q: int, side: bool, contact: bool, model: ContactModel) -> list[Guard]:
        raise NotImplementedError


class Hybrid(SwitchingLaw):
    """H_c of Section IV-C: q 0 -> 1 when f_c >= gamma2, q 1 -> 0 when f_c <= gamma1."""

    name = "hybrid"

    def settle(self, q, x1, x2, f_c, side):
        if q == 0 and f_c >= self.p.gamma2:
            return 1
        if q == 1 and f_c <= self.p.gamma1:
            return 0
        return q

    def guards(self, q, side, contact, model):
        if not contact:
            return []
        kc, bc = model.k_c, model.b_c
        if q == 0:
            return [Guard(kc, bc, -self.p.gamma2, "jump", q=1)]
        return [Guard(-kc, -bc, self.p.gamma1, "jump", q=0)]


class Disc(SwitchingLaw):
    """Section III's discontinuous law: kappa_P while x1 < 0, kappa_F while x1 >= 0."""

    name = "disc"

    def initial_q(self, q0, x1, x2, f_c, side):
        return 1 if side else 0

    def settle(self, q, x1, x2, f_c, side):
        return 1 if side else 0

    def guards(self, q, side, contact, model):
        return []


class Threshold(SwitchingLaw):
    """A force threshold without hysteresis: kappa_F while f_c >= gamma2, else kappa_P."""

    name = "threshold"

    def initial_q(self, q0, x1, x2, f_c, side):
        return 1 if f_c >= self.p.gamma2 else 0

    def settle(self, q, x1, x2, f_c, side):
        return 1 if f_c >= self.p.gamma2 else 0

    def guards(self, q, side, contact, model):
        if not contact:
            return []
        kc, bc = model.k_c, model.b_c
        if q == 0:
            return [Guard(kc, bc, -self.p.gamma2, "jump", q=1)]
        return [Guard(-kc, -bc, self.p.gamma2, "jump", q=0)]


LAWS: dict[str, type[SwitchingLaw]] = {cls.name: cls for cls in (Hybrid, Disc, Threshold)}


def switching_law(name: str, p: LoopParams) -> SwitchingLaw:
    """Build a switching law by name (``hybrid``, ``disc`` or ``threshold``)."""
    try:
        return LAWS[name](p)
    except KeyError:
        raise ValueError(
            f"unknown switching law {name!r}; expected one of {sorted(LAWS)}"
        ) from None


def piece_flow(control: AffineControl, model: ContactModel, contact: bool) -> Flow:
    """The affine flow of the plant (4) under ``control`` in a contact region.

    x2' = u - f_c with u = -a1 x1 - a2 x2 + af f_c + u0 and f_c = k_c x1 + b_c x2
    in contact (0 out of it), so k = a1 + (1 - af) k_c, d = a2 + (1 - af) b_c.
    """
    if contact:
        g = 1.0 - control.af
        return Flow(control.a1 + g * model.k_c, control.a2 + g * model.b_c, control.u0)
    return Flow(control.a1, control.a2, control.u0)
