"""Contact models: the force a surface exerts, its regions, and the guards between them.

A contact model says which states are in contact and what force the surface
exerts there. Each model gives

* its force, :meth:`ContactModel.force` (and a vectorised :meth:`ContactModel.force_array`
  for the sampled loop);
* its regions (``side``: x1 >= 0; ``contact``: the force law is active) and the
  guards that separate them, :meth:`ContactModel.guards`;
* :attr:`ContactModel.is_affine`: whether the force is affine in the state on
  each region, so the exact method (closed form) applies. A model that is not
  affine is routed to a general method (``ivp``).

The registry :data:`CONTACT_MODELS` names them; :func:`contact_model` builds one.
Adding a model is one class here and one registry entry.

Units are the paper's: mm, s, N.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from .model import Guard

__all__ = ["CONTACT_MODELS", "ContactModel", "KelvinVoigt", "Unilateral", "contact_model"]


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

    def force(self, x1: float, x2: float, contact: bool) -> float:
        """Contact force f_c (N) in the given region."""
        return self.kv(x1, x2) if contact else 0.0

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


CONTACT_MODELS: dict[str, type[ContactModel]] = {
    KelvinVoigt.name: KelvinVoigt,
    Unilateral.name: Unilateral,
}


def contact_model(name: str, k_c: float, b_c: float) -> ContactModel:
    """Build a contact model by name.

    Parameters
    ----------
    name : str
        A key of :data:`CONTACT_MODELS` (``kelvin-voigt``, ``unilateral``).
    k_c, b_c : float
        Stiffness (N/mm) and damping (N s/mm).

    Returns
    -------
    ContactModel

    Raises
    ------
    ValueError
        For an unknown name.
    """
    try:
        return CONTACT_MODELS[name](k_c, b_c)
    except KeyError:
        raise ValueError(
            f"unknown contact model {name!r}; expected one of {sorted(CONTACT_MODELS)}"
        ) from None
