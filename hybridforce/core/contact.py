"""Contact models: the force a surface exerts, its regions, and the guards between them.

A contact model says which states are in contact and what force the surface
exerts there. Each model gives

* its force, :meth:`ContactModel.force` (the law in the contact region,
  :meth:`ContactModel.active_force`, and a vectorised
  :meth:`ContactModel.force_array` for the sampled loop);
* its regions (``side``: x1 >= 0; ``contact``: the force law is active) and the
  guards that separate them, :meth:`ContactModel.guards`;
* :meth:`ContactModel.level_guard`: the event ``n . x + o + c f_c(x) >= 0``,
  through which the switching laws watch force thresholds (f_c = gamma) and
  the event loop watches the actuator limit (kappa(x, f_c) = +-u_max). For an
  affine model it is a line; otherwise a :class:`ForceGuard` on the model's
  own force;
* :attr:`ContactModel.is_affine`: whether the force is affine in the state on
  each region, so the exact method (closed form) applies. A model that is not
  affine is routed to a general method (``ivp``).

The models: ``kelvin-voigt`` (eq. (5), it can pull), ``unilateral`` (eq. (5)
clamped at 0) and ``hunt-crossley`` (:class:`HuntCrossley`, Hunt and Crossley
1975 as Marhefka and Orin 1999 use it: f_c = max(0, k x1^n (1 + 1.5 alpha x2)),
a damping that vanishes at the surface and a restitution coefficient
e ~ 1 - alpha v falling with the impact velocity v; it is not affine, so it
runs on ``ivp``). Its regions are still bounded by lines: contact while
x1 >= 0 and 1 + 1.5 alpha x2 >= 0, the release at x2 = -1/(1.5 alpha) (the
arm retreats faster than the surface recovers); only its force thresholds
are curves.

The registry :data:`CONTACT_MODELS` names them; :func:`contact_model` builds
one, passing a model's own parameters (Hunt-Crossley: ``k``, ``n``,
``alpha``) through. Adding a model is one class here and one registry entry.

Units are the paper's: mm, s, N.

References
----------
K. H. Hunt, F. R. E. Crossley, "Coefficient of restitution interpreted as
damping in vibroimpact", J. Appl. Mech. 42 (1975). D. W. Marhefka, D. E. Orin,
"A compliant contact model with nonlinear damping for simulation of robotic
systems", IEEE Trans. SMC-A 29 (1999).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from hybridforce.core.model import AffineControl, Flow, Guard

__all__ = [
    "CONTACT_MODELS",
    "ContactModel",
    "ForceGuard",
    "HuntCrossley",
    "KelvinVoigt",
    "Unilateral",
    "contact_model",
    "matched_k",
    "piece_flow",
    "saturated_flow",
]


class ContactModel:
    """Interface of a contact model: the force, and the region guards.

    The simulator tracks two flags: ``side`` (x1 >= 0) and ``contact`` (the
    contact force law is active). Both change only at located events.
    """

    name: ClassVar[str]
    #: The force is affine in (x1, x2) on each region: the closed-form method applies.
    is_affine: ClassVar[bool] = True
    #: One line for ``--help``.
    summary: ClassVar[str] = ""

    def __init__(self, k_c: float, b_c: float):
        self.k_c = k_c
        self.b_c = b_c

    def kv(self, x1: float, x2: float) -> float:
        """Kelvin-Voigt force k_c x1 + b_c x2 (N), eq. (5), without the region test."""
        return self.k_c * x1 + self.b_c * x2

    def active_force(self, x1, x2):
        """The force law of the contact region (N), scalars or numpy arrays: k_c x1 + b_c x2 here.

        Parameters
        ----------
        x1, x2 : float or ndarray
            Position (mm) and velocity (mm/s), in the contact region.

        Returns
        -------
        float or ndarray
            f_c.
        """
        return self.kv(x1, x2)

    def force_gradient(self, x1: float, x2: float) -> tuple[float, float]:
        """(df_c/dx1, df_c/dx2) of :meth:`active_force` at a state: (k_c, b_c) here.

        Parameters
        ----------
        x1, x2 : float
            A state in the contact region.

        Returns
        -------
        (float, float)
            The gradient of f_c.
        """
        return self.k_c, self.b_c

    def force(self, x1: float, x2: float, contact: bool) -> float:
        """Contact force f_c (N) in the given region."""
        return self.active_force(x1, x2) if contact else 0.0

    def level_guard(self, n1: float, n2: float, o: float, c: float, kind: str, **fields) -> Guard:
        """The event n1 x1 + n2 x2 + o + c f_c(x) >= 0 in the contact region.

        A force threshold f_c = gamma (reached from below) is ``(0, 0, -gamma, 1)``;
        the actuator limit kappa = u_max of an affine controller is another.
        For an affine model f_c = k_c x1 + b_c x2 and the guard is a line.

        Parameters
        ----------
        n1, n2, o : float
            The affine part.
        c : float
            The coefficient of f_c.
        kind : str
            The guard's kind (:class:`~hybridforce.core.model.Guard`).
        **fields
            The guard's other fields (``q``, ``sat``, ``contact``, ``side``).

        Returns
        -------
        Guard
        """
        return Guard(n1 + c * self.k_c, n2 + c * self.b_c, o, kind, **fields)

    def measured_force(self, x1: float, x2: float) -> float:
        """f_c by the model's own definition at a point (no region flags)."""
        raise NotImplementedError

    def force_array(self, x1: np.ndarray, x2: np.ndarray, side: np.ndarray) -> np.ndarray:
        """f_c (N) for arrays of states, ``side`` the region flag x1 >= 0 (the sampled loop)."""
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
    summary = "eq. (5): f_c = k_c x1 + b_c x2 while x1 >= 0 (it can pull)"

    def measured_force(self, x1: float, x2: float) -> float:
        return self.kv(x1, x2) if x1 >= 0.0 else 0.0

    def force_array(self, x1, x2, side):
        return np.where(side, self.k_c * x1 + self.b_c * x2, 0.0)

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
    summary = "eq. (5) clamped at 0: the surface pushes, never pulls"

    def measured_force(self, x1: float, x2: float) -> float:
        return max(0.0, self.kv(x1, x2)) if x1 >= 0.0 else 0.0

    def force_array(self, x1, x2, side):
        return np.where(side, np.maximum(self.k_c * x1 + self.b_c * x2, 0.0), 0.0)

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


@dataclass(frozen=True)
class ForceGuard(Guard):
    """The event n1 x1 + n2 x2 + o + c f_c(x) >= 0 on a model whose force is not affine.

    Not a line: ``value`` and ``gradient`` evaluate the model's own force, so a
    general method (``ivp``) locates it on its dense output; the closed form
    cannot. Built by :meth:`ContactModel.level_guard`.

    Attributes
    ----------
    c : float
        The coefficient of f_c.
    model : ContactModel
        The contact model whose :meth:`~ContactModel.active_force` is f_c.
    """

    c: float = 0.0
    model: ContactModel | None = field(default=None, compare=False)

    linear: ClassVar[bool] = False

    def value(self, x1: float, x2: float) -> float:
        """g(x) = n . x + o + c f_c(x)."""
        return self.n1 * x1 + self.n2 * x2 + self.o + self.c * self.model.active_force(x1, x2)

    def gradient(self, x1: float, x2: float) -> tuple[float, float]:
        """(dg/dx1, dg/dx2) = n + c grad f_c."""
        f1, f2 = self.model.force_gradient(x1, x2)
        return self.n1 + self.c * f1, self.n2 + self.c * f2

    def reverse_of(self, other: Guard | None) -> bool:
        """True when ``other`` is the same curve watched from the other side."""
        return (
            isinstance(other, ForceGuard)
            and other.model is self.model
            and self.c == -other.c
            and self.n1 == -other.n1
            and self.n2 == -other.n2
            and self.o == -other.o
        )


def matched_k(k_c: float, x1_F: float, n: float) -> float:
    """The Hunt-Crossley stiffness k with the spring force of Kelvin-Voigt k_c at x1_F.

    k x1_F^n = k_c x1_F, so k = k_c x1_F^(1 - n): the same static force, hence
    the same set-point position x1_F = f_c_d / k_c.

    Parameters
    ----------
    k_c : float
        Kelvin-Voigt stiffness (N/mm).
    x1_F : float
        The matching position (mm), f_c_d / k_c.
    n : float
        The Hunt-Crossley exponent.

    Returns
    -------
    float
        k (N/mm^n).
    """
    return k_c * x1_F ** (1.0 - n)


class HuntCrossley(ContactModel):
    """Hunt-Crossley contact: f_c = k x1^n + lam x1^n x2 with lam = 1.5 alpha k, clamped at 0.

    f_c = max(0, k x1^n (1 + 1.5 alpha x2)) while x1 >= 0 (Marhefka and Orin
    1999: the surface never pulls). The damping vanishes at x1 = 0, so the
    force is continuous at impact, and a free impact at velocity v leaves
    with e ~ 1 - alpha v (for small alpha v, whatever n).

    In contact while x1 >= 0 and 1 + 1.5 alpha x2 >= 0: the release inside
    x1 > 0 is the *line* x2 = -1/(1.5 alpha), so the region guards are lines;
    force thresholds are curves (:class:`ForceGuard`). Not affine: the
    ``ivp`` method runs it.

    Parameters
    ----------
    k_c, b_c : float
        The Kelvin-Voigt numbers of the loop (N/mm, N s/mm): kept for the
        nominal piece flows (step sizes), not used in the force.
    k : float
        Stiffness (N/mm^n); required (:func:`matched_k` gives the k with the
        Kelvin-Voigt spring force at x1_F, :meth:`matched` builds that model).
    n : float
        Exponent, >= 1 (3/2: Hertz).
    alpha : float
        Restitution factor (s/mm), >= 0; 2e-4 s/mm = 0.2 s/m
        (RigidBodyDynamics.jl's default).
    """

    name = "hunt-crossley"
    is_affine = False
    summary = "Hunt-Crossley: f_c = max(0, k x1^n (1 + 1.5 alpha x2)); not affine (ivp)"

    def __init__(
        self, k_c: float, b_c: float, k: float | None = None, n: float = 1.5, alpha: float = 2e-4
    ):
        super().__init__(k_c, b_c)
        if k is None:
            raise ValueError(
                "hunt-crossley needs its stiffness k (N/mm^n): pass k, or build "
                "HuntCrossley.matched(k_c, b_c, x1_F) for the k matched to k_c at x1_F"
            )
        k, n, alpha = float(k), float(n), float(alpha)
        if not (math.isfinite(k) and k > 0.0):
            raise ValueError(f"hunt-crossley: k must be finite and > 0, got {k!r}")
        if not (math.isfinite(n) and n >= 1.0):
            raise ValueError(f"hunt-crossley: n must be finite and >= 1, got {n!r}")
        if not (math.isfinite(alpha) and alpha >= 0.0):
            raise ValueError(f"hunt-crossley: alpha must be finite and >= 0, got {alpha!r}")
        self.k, self.n, self.alpha = k, n, alpha
        self.beta = 1.5 * alpha  # lam / k (s/mm)

    @classmethod
    def matched(
        cls, k_c: float, b_c: float, x1_F: float, n: float = 1.5, alpha: float = 2e-4
    ) -> HuntCrossley:
        """The model with k = :func:`matched_k` (k_c, x1_F, n): Kelvin-Voigt's spring force at x1_F.

        Parameters
        ----------
        k_c, b_c : float
            Kelvin-Voigt stiffness (N/mm) and damping (N s/mm).
        x1_F : float
            The matching position (mm), f_c_d / k_c.
        n, alpha : float
            Exponent and restitution factor (s/mm).

        Returns
        -------
        HuntCrossley
        """
        return cls(k_c, b_c, matched_k(k_c, x1_F, n), n, alpha)

    @property
    def lam(self) -> float:
        """The damping coefficient lam = 1.5 alpha k (N s/mm^(n+1))."""
        return self.beta * self.k

    def restitution(self, v: float) -> float:
        """The first-order coefficient of restitution 1 - alpha v of a free impact at v (mm/s)."""
        return 1.0 - self.alpha * v

    def active_force(self, x1, x2):
        if np.ndim(x1) == 0 and np.ndim(x2) == 0:
            f = self.k * max(float(x1), 0.0) ** self.n * (1.0 + self.beta * float(x2))
            return max(0.0, f)
        x1, x2 = np.asarray(x1, dtype=float), np.asarray(x2, dtype=float)
        return np.maximum(0.0, self.k * np.maximum(x1, 0.0) ** self.n * (1.0 + self.beta * x2))

    def force_gradient(self, x1, x2):
        xp, h = max(float(x1), 0.0), 1.0 + self.beta * float(x2)
        if h < 0.0:
            return 0.0, 0.0
        kx = self.k * xp ** (self.n - 1.0)
        return self.n * kx * h, kx * xp * self.beta

    def measured_force(self, x1: float, x2: float) -> float:
        return self.active_force(float(x1), float(x2)) if x1 >= 0.0 else 0.0

    def force_array(self, x1, x2, side):
        return np.where(side, self.active_force(x1, x2), 0.0)

    def classify(self, x1, x2, accel_in_contact):
        side = _side_of(x1, x2, accel_in_contact)
        if not side:
            return False, False
        h = 1.0 + self.beta * x2
        if h != 0.0:
            return True, h > 0.0
        return True, accel_in_contact >= 0.0  # on the release line: contact if x2 grows

    def guards(self, side, contact):
        b = self.beta
        if not side:
            return [Guard(1.0, 0.0, 0.0, "contact", contact=True, side=True)]
        if contact:
            return [
                Guard(-1.0, 0.0, 0.0, "release", contact=False, side=False),
                Guard(0.0, -b, -1.0, "release", contact=False, side=True),
            ]
        return [
            Guard(0.0, b, 1.0, "contact", contact=True, side=True),
            Guard(-1.0, 0.0, 0.0, "side", contact=False, side=False),
        ]

    def level_guard(self, n1, n2, o, c, kind, **fields):
        if c == 0.0:
            return Guard(n1, n2, o, kind, **fields)
        return ForceGuard(n1, n2, o, kind, **fields, c=c, model=self)


# ---------------------------------------------------------------------------
# The affine pieces of the plant under a contact model


def piece_flow(
    control: AffineControl, model: ContactModel, contact: bool, mass: float = 1.0
) -> Flow:
    """The affine flow of the plant m x2' = u - f_c under ``control`` in a contact region.

    With u = -a1 x1 - a2 x2 + af f_c + u0 and f_c = k_c x1 + b_c x2 in contact
    (0 out of it), m x2' = -k' x1 - d' x2 + u0 with k' = a1 + (1 - af) k_c,
    d' = a2 + (1 - af) b_c; the flow is the unit-mass one with k = k'/m,
    d = d'/m, u = u0/m (m = 1 is the paper's plant (4), and dividing by 1 is exact).

    Parameters
    ----------
    control : AffineControl
        The controller on the piece (its a1, a2, af, u0).
    model : ContactModel
        The contact model (its k_c, b_c; nominal for a model that is not affine).
    contact : bool
        The contact region: True adds f_c = k_c x1 + b_c x2, False takes f_c = 0.
    mass : float
        The plant's mass m (N s^2/mm).

    Returns
    -------
    Flow
        The piece's flow, Flow(k, d, u) as above.
    """
    if contact:
        g = 1.0 - control.af
        k, d = control.a1 + g * model.k_c, control.a2 + g * model.b_c
    else:
        k, d = control.a1, control.a2
    if mass == 1.0:
        return Flow(k, d, control.u0)
    return Flow(k / mass, d / mass, control.u0 / mass)


def saturated_flow(u: float, model: ContactModel, contact: bool, mass: float = 1.0) -> Flow:
    """The affine flow of m x2' = u - f_c with the actuator held at its limit u = +-u_max.

    In contact m x2' = -k_c x1 - b_c x2 + u, out of it m x2' = u (constant
    acceleration, k = d = 0): both closed form.

    Parameters
    ----------
    u : float
        The saturated input, +u_max or -u_max (N).
    model : ContactModel
        The contact model (its k_c, b_c; nominal for a model that is not affine).
    contact : bool
        The contact region.
    mass : float
        The plant's mass m (N s^2/mm).

    Returns
    -------
    Flow
        The piece's flow.
    """
    k, d = (model.k_c, model.b_c) if contact else (0.0, 0.0)
    if mass == 1.0:
        return Flow(k, d, u)
    return Flow(k / mass, d / mass, u / mass)


CONTACT_MODELS: dict[str, type[ContactModel]] = {
    KelvinVoigt.name: KelvinVoigt,
    Unilateral.name: Unilateral,
    HuntCrossley.name: HuntCrossley,
}


def contact_model(name: str, k_c: float, b_c: float, **params) -> ContactModel:
    """Build a contact model by name.

    Parameters
    ----------
    name : str
        A key of :data:`CONTACT_MODELS` (``kelvin-voigt``, ``unilateral``,
        ``hunt-crossley``).
    k_c, b_c : float
        Stiffness (N/mm) and damping (N s/mm).
    **params
        The model's own parameters (``hunt-crossley``: ``k``, required, and
        ``n``, ``alpha``).

    Returns
    -------
    ContactModel

    Raises
    ------
    ValueError
        For an unknown name, a parameter the model does not take, or a value
        out of its range.
    """
    try:
        cls = CONTACT_MODELS[name]
    except KeyError:
        raise ValueError(
            f"unknown contact model {name!r}; expected one of {sorted(CONTACT_MODELS)}"
        ) from None
    if params and cls.__init__ is ContactModel.__init__:
        raise ValueError(f"contact model {name!r} takes no parameters, got {sorted(params)}")
    try:
        return cls(k_c, b_c, **params)
    except TypeError as e:
        raise ValueError(f"contact model {name!r}: {e}") from None
