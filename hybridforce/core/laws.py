"""Switching laws: which controller is on, when it changes, and how that looks.

A switching law owns the logic variable q of H_cl (Section IV):

* its modes and the controller of each mode, :meth:`SwitchingLaw.controller`
  (kappa_P, eq. (6), and kappa_F, eq. (7), for every law here);
* its guards, the events located on the flow, :meth:`SwitchingLaw.guards`, and
  its jump map, :meth:`SwitchingLaw.settle`, applied where a state *arrives*
  (at the start, after a contact event), so an arrival inside a jump set jumps
  at once;
* a vectorised :meth:`SwitchingLaw.decide` on sampled measurements, for the
  sampled loop (:mod:`hybridforce.studies.noise`);
* its own configuration keys (:attr:`SwitchingLaw.params`), its help text, its
  plot style, and the force floor of its certified invariant set.

The registry :data:`LAWS` names them; the command line's choices, the help
text, the plot styles and every study's list of laws come from it. Adding a
law is one class here, registered in :data:`LAWS`, with its tests.

References
----------
R. Carloni, R. G. Sanfelice, A. R. Teel, C. Melchiorri, "A Hybrid Control
Strategy for Robust Contact Detection and Force Regulation", Sections III-IV.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from hybridforce.core.model import AffineControl, Guard, LoopParams, kappa_F, kappa_P

if TYPE_CHECKING:
    from hybridforce.core.contact import ContactModel

__all__ = [
    "LAWS",
    "Disc",
    "Hybrid",
    "LawParam",
    "PositionHysteresis",
    "SwitchingLaw",
    "Threshold",
    "law_names",
    "law_parameters",
    "switching_law",
]


@dataclass(frozen=True)
class LawParam:
    """A configuration key of a law (``controller.<name>`` in YAML).

    Attributes
    ----------
    name : str
        The key, e.g. ``phi1``.
    unit : str
        Its unit, for messages and docs.
    low, high : float
        Its supported range (closed).
    doc : str
        What it means, and its default when left out.
    """

    name: str
    unit: str
    low: float
    high: float
    doc: str


class SwitchingLaw:
    """Interface of a switching law: which controller (q) is on.

    ``settle`` is the jump map applied when a state *arrives* somewhere (at the
    start, or after a contact event): it returns the new q, so an arrival
    inside the jump set D jumps at once. ``guards`` are the law's own events,
    located on the flow; their effect is applied as located, never re-tested
    a hair short of the guard.
    """

    name: ClassVar[str]
    #: One line for ``--help``.
    summary: ClassVar[str] = ""
    #: The law in a sentence ("Section III's disc. law").
    noun: ClassVar[str] = ""
    #: Legend text and colour of the law's curves.
    label: ClassVar[str] = ""
    colour: ClassVar[str] = "#333333"
    #: Which of gamma1 (1) and gamma2 (2) the law switches on (plots draw only those).
    thresholds: ClassVar[frozenset[int]] = frozenset()
    #: The modes q and the controller each selects.
    modes: ClassVar[tuple[int, ...]] = (0, 1)
    #: The law's own configuration keys.
    params: ClassVar[tuple[LawParam, ...]] = ()

    def __init__(self, p: LoopParams):
        self.p = p

    def controller(self, q: int) -> AffineControl:
        """The controller of mode q: kappa_P (eq. (6)) for q = 0, kappa_F (eq. (7)) for q = 1.

        Parameters
        ----------
        q : int
            The mode.

        Returns
        -------
        AffineControl
        """
        return kappa_P(self.p) if q == 0 else kappa_F(self.p)

    def controllers(self) -> dict[int, AffineControl]:
        """The controller of every mode, by q.

        Returns
        -------
        dict of int to AffineControl
        """
        return {q: self.controller(q) for q in self.modes}

    def force_floor(self) -> float | None:
        """The force below which the law leaves force control inside x1 >= 0, or None.

        A sub-level set of V_F inside x1 >= 0 on which f_c stays above this
        floor is invariant in force control (Lemma 5.1); runs may stop there.
        None: the law has no such set (it can leave force control there).
        """
        return None

    def initial_q(self, q0: int, x1: float, x2: float, f_c: float, side: bool) -> int:
        """The mode at the start: the jump map applied to (x0, q0)."""
        return self.settle(q0, x1, x2, f_c, side)

    def settle(self, q: int, x1: float, x2: float, f_c: float, side: bool) -> int:
        """The jump map at a state that has just arrived (the new q)."""
        raise NotImplementedError

    def guards(self, q: int, side: bool, contact: bool, model: ContactModel) -> list[Guard]:
        """The law's events to watch in mode q on the region (side, contact)."""
        raise NotImplementedError

    def design_checks(self) -> list[tuple[str, bool, float | None, str, str]]:
        """Conditions the law's own keys must meet, as (name, passed, value, bound, detail).

        Returns
        -------
        list of tuple
            Empty for a law without keys of its own.
        """
        return []

    def limits(self) -> list[tuple[str, str, float]]:
        """Bounds a run must respect for the law to work, as (name, metric, bound).

        ``metric`` names a :class:`~hybridforce.simulation.results.Metrics` field whose
        maximum over a study must stay below ``bound`` (``hforce verify``).

        Returns
        -------
        list of tuple
        """
        return []

    def decision_levels(self, q: int) -> tuple[tuple[str, float], ...] | None:
        """The comparisons :meth:`decide` makes in mode q, as (variable, level) pairs.

        ``variable`` is ``"x1"``, ``"x2"`` or ``"f"`` (the measured values
        :meth:`decide` is given). The contract: from mode q, two measurements
        on the same side of every level (none of them exactly on one) give
        the same new mode. The sampled loop uses it to prove that a
        converging run can no longer switch (``tests/test_laws.py`` checks
        the contract on random measurements). ``None``, the default, means
        "not declared": nothing is skipped for such a law.

        Parameters
        ----------
        q : int
            The mode before the sample.

        Returns
        -------
        tuple of (str, float), or None
        """
        return None

    def param_values(self) -> dict[str, float]:
        """The law's own parameters as it runs with them, defaults resolved (e.g. phi1, phi2).

        Returns
        -------
        dict of str to float
            Empty for a law with no parameters of its own.
        """
        return {lp.name: float(getattr(self, lp.name)) for lp in self.params}

    def levels(self) -> tuple[float, float]:
        """The two levels of the jump map that :meth:`settle_many` compares against.

        Returns
        -------
        tuple of float
            (gamma1, gamma2) (N) by default; a law on another variable gives its own.
        """
        return self.p.gamma1, self.p.gamma2

    def settle_many(self, q, x1, x2, f_c, side, levels):
        """:meth:`settle` for arrays of lanes, with the margin of each decision.

        The batched engine (:mod:`hybridforce.simulation.batch`) calls it; a
        decision whose margin is within rounding of its scale is rerun on the
        scalar engine, so the margin must be the signed distance of the
        compared value to the level the decision turned on.

        Parameters
        ----------
        q : int array
            The modes before the jump map.
        x1, x2 : float arrays
            Position (mm) and velocity (mm/s).
        f_c : float array
            Contact force (N).
        side : bool array
            x1 >= 0.
        levels : tuple of (float or array)
            :meth:`levels`, per lane when a batch stacks several loops.

        Returns
        -------
        tuple of arrays
            (new q, margin, scale).
        """
        raise NotImplementedError

    def decide(self, q: np.ndarray, x1: np.ndarray, x2: np.ndarray, f_c: np.ndarray) -> np.ndarray:
        """The new modes from sampled measurements (arrays of one shape).

        Parameters
        ----------
        q : int array
            The modes before the sample.
        x1, x2 : float arrays
            Measured position (mm) and velocity (mm/s).
        f_c : float array
            Measured contact force (N).

        Returns
        -------
        int array
            The modes after the sample.
        """
        raise NotImplementedError


def _force_guard(model: ContactModel, level: float, upward: bool, q: int) -> Guard:
    """The event f_c = level, reached from below (``upward``) or from above.

    The model builds it (:meth:`~hybridforce.core.contact.ContactModel.level_guard`):
    the line s (k_c x1 + b_c x2 - level) for an affine model, a curve on the
    model's own force otherwise.
    """
    s = 1.0 if upward else -1.0
    return model.level_guard(0.0, 0.0, -s * level, s, "jump", q=q)


class Hybrid(SwitchingLaw):
    """H_c of Section IV-C: q 0 -> 1 when f_c >= gamma2, q 1 -> 0 when f_c <= gamma1."""

    name = "hybrid"
    summary = "H_c with hysteresis on the measured force (gamma1 < gamma2)"
    noun = "the hybrid law H_c"
    label = r"hybrid law $\mathcal{H}_c$"
    colour = "#d1342b"
    thresholds = frozenset({1, 2})

    def force_floor(self):
        return self.p.gamma1

    def settle(self, q, x1, x2, f_c, side):
        if q == 0 and f_c >= self.p.gamma2:
            return 1
        if q == 1 and f_c <= self.p.gamma1:
            return 0
        return q

    def guards(self, q, side, contact, model):
        if not contact:
            return []
        if q == 0:
            return [_force_guard(model, self.p.gamma2, True, 1)]
        return [_force_guard(model, self.p.gamma1, False, 0)]

    def decision_levels(self, q):
        return (("f", self.p.gamma2),) if q == 0 else (("f", self.p.gamma1),)

    def decide(self, q, x1, x2, f_c):
        up = (q == 0) & (f_c >= self.p.gamma2)
        down = (q == 1) & (f_c <= self.p.gamma1)
        return np.where(up, 1, np.where(down, 0, q))

    def settle_many(self, q, x1, x2, f_c, side, levels):
        g1, g2 = levels
        up = (q == 0) & (f_c >= g2)
        down = (q == 1) & (f_c <= g1)
        margin = np.where(q == 0, f_c - g2, f_c - g1)
        scale = np.abs(f_c) + np.where(q == 0, np.abs(g2), np.abs(g1))
        return np.where(up, 1, np.where(down, 0, q)), margin, scale


class Disc(SwitchingLaw):
    """Section III's discontinuous law: kappa_P while x1 < 0, kappa_F while x1 >= 0."""

    name = "disc"
    summary = "Section III's position switch: kappa_F while x1 >= 0, no memory"
    noun = "Section III's disc. law"
    label = "discontinuous law (Sec. III)"
    colour = "#e08a00"

    def force_floor(self):
        return 0.0

    def initial_q(self, q0, x1, x2, f_c, side):
        return 1 if side else 0

    def settle(self, q, x1, x2, f_c, side):
        return 1 if side else 0

    def guards(self, q, side, contact, model):
        return []

    def decision_levels(self, q):
        return (("x1", 0.0),)

    def decide(self, q, x1, x2, f_c):
        return (x1 >= 0.0).astype(int)

    def settle_many(self, q, x1, x2, f_c, side, levels):
        return side.astype(int), np.ones_like(x1), np.zeros_like(x1)


class Threshold(SwitchingLaw):
    """A force threshold without hysteresis: kappa_F while f_c >= gamma2, else kappa_P."""

    name = "threshold"
    summary = "a force threshold without hysteresis: kappa_F while f_c >= gamma2"
    noun = "the threshold law"
    label = "force threshold without hysteresis"
    colour = "#6a6a6a"
    thresholds = frozenset({2})

    def initial_q(self, q0, x1, x2, f_c, side):
        return 1 if f_c >= self.p.gamma2 else 0

    def settle(self, q, x1, x2, f_c, side):
        return 1 if f_c >= self.p.gamma2 else 0

    def guards(self, q, side, contact, model):
        if not contact:
            return []
        if q == 0:
            return [_force_guard(model, self.p.gamma2, True, 1)]
        return [_force_guard(model, self.p.gamma2, False, 0)]

    def decision_levels(self, q):
        return (("f", self.p.gamma2),)

    def decide(self, q, x1, x2, f_c):
        return (f_c >= self.p.gamma2).astype(int)

    def settle_many(self, q, x1, x2, f_c, side, levels):
        g2 = levels[1]
        return (f_c >= g2).astype(int), f_c - g2, np.abs(f_c) + np.abs(g2)


class PositionHysteresis(SwitchingLaw):
    """Hysteresis on the measured position (the experimental follow-up's law).

    From kappa_P it switches to kappa_F when |x1| <= phi1; from kappa_F it
    returns to kappa_P when |x1| >= phi2, with 0 < phi1 < phi2 (Spott, De
    Priester, Sanfelice, "An Experimentally Validated Hybrid Control Strategy
    for Robust Contact Detection and Force Regulation"). The follow-up's
    phi1 = 0.05 mm and phi2 = 0.2 mm were chosen for x1_F = 0.1 mm, so the
    defaults scale with the design: phi1 = x1_F/2 and phi2 = 3 x1_F. It
    switches in free air, before the surface, so it hits harder than disc.
    """

    name = "position-hysteresis"
    summary = "hysteresis on the measured position: kappa_F once |x1| <= phi1, kappa_P again at |x1| >= phi2"
    noun = "the position-hysteresis law"
    label = r"position hysteresis ($\varphi_1$, $\varphi_2$)"
    colour = "#2a9d4b"
    params = (
        LawParam("phi1", "mm", 1e-9, 1e4, "switch to kappa_F when |x1| <= phi1; default x1_F/2"),
        LawParam("phi2", "mm", 1e-9, 1e4, "back to kappa_P when |x1| >= phi2; default 3 x1_F"),
    )

    @property
    def phi1(self) -> float:
        return self.p.param("phi1", 0.5 * self.p.x1_F)

    @property
    def phi2(self) -> float:
        return self.p.param("phi2", 3.0 * self.p.x1_F)

    def settle(self, q, x1, x2, f_c, side):
        if q == 0 and abs(x1) <= self.phi1:
            return 1
        if q == 1 and abs(x1) >= self.phi2:
            return 0
        return q

    def guards(self, q, side, contact, model):
        if q == 0:  # entering [-phi1, phi1] from either side
            return [
                Guard(1.0, 0.0, self.phi1, "jump", q=1),
                Guard(-1.0, 0.0, self.phi1, "jump", q=1),
            ]
        return [Guard(1.0, 0.0, -self.phi2, "jump", q=0), Guard(-1.0, 0.0, -self.phi2, "jump", q=0)]

    def decision_levels(self, q):
        phi = self.phi1 if q == 0 else self.phi2
        return (("x1", -phi), ("x1", phi))

    def decide(self, q, x1, x2, f_c):
        up = (q == 0) & (np.abs(x1) <= self.phi1)
        down = (q == 1) & (np.abs(x1) >= self.phi2)
        return np.where(up, 1, np.where(down, 0, q))

    def levels(self):
        return self.phi1, self.phi2

    def settle_many(self, q, x1, x2, f_c, side, levels):
        phi1, phi2 = levels
        ax = np.abs(x1)
        up = (q == 0) & (ax <= phi1)
        down = (q == 1) & (ax >= phi2)
        margin = np.where(q == 0, ax - phi1, ax - phi2)
        scale = ax + np.where(q == 0, phi1, phi2)
        return np.where(up, 1, np.where(down, 0, q)), margin, scale

    def design_checks(self):
        phi1, phi2, x1_F = self.phi1, self.phi2, self.p.x1_F
        return [
            (
                "position hysteresis: 0 < phi1 < phi2",
                0.0 < phi1 < phi2,
                phi1,
                f"< phi2 = {phi2:.6g}",
                "mm",
            ),
            (
                "position hysteresis: x1_F < phi2",
                x1_F < phi2,
                x1_F,
                f"< phi2 = {phi2:.6g}",
                "the set-point must lie inside the band that keeps kappa_F on",
            ),
        ]

    def limits(self):
        return [("position hysteresis: peak penetration < phi2", "peak_penetration", self.phi2)]


#: The switching laws, by name.
LAWS: dict[str, type[SwitchingLaw]] = {
    cls.name: cls for cls in (Hybrid, Disc, Threshold, PositionHysteresis)
}


def law_names() -> tuple[str, ...]:
    """The registered law names, in registry order.

    Returns
    -------
    tuple of str
    """
    return tuple(LAWS)


def law_parameters(p: LoopParams, laws) -> dict[str, float]:
    """Every parameter the laws ``laws`` (names) run with on the loop ``p``, merged.

    Parameters
    ----------
    p : LoopParams
        The loop.
    laws : iterable of str
        Registered law names.

    Returns
    -------
    dict of str to float
        What a study's JSON reports under ``controller`` beside the gains.
    """
    out: dict[str, float] = {}
    for name in laws:
        out.update(switching_law(name, p).param_values())
    return out


def switching_law(name: str, p: LoopParams) -> SwitchingLaw:
    """Build a switching law by name.

    Parameters
    ----------
    name : str
        A key of :data:`LAWS`.
    p : LoopParams
        The loop, with the law's own parameters in ``p.extra``.

    Returns
    -------
    SwitchingLaw

    Raises
    ------
    ValueError
        For an unknown name.
    """
    try:
        return LAWS[name](p)
    except KeyError:
        raise ValueError(f"unknown switching law {name!r}; expected one of {list(LAWS)}") from None
