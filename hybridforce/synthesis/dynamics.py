"""The two loops' dynamics in closed form, and when a design that passes is still impractical.

κ_P in free air closes ``m x1'' + k_d x1' + k_p x1 = k_p x1_d``; κ_F in contact
closes ``m x1'' + (k_f b_c + k_v) x1' + k_f k_c x1 = k_f f_c^d``. Each is a
second-order loop with a natural frequency ω = √(k/m), a damping ratio
ζ = d/(2 √(k m)) and a predicted 2 % settling time from its slowest mode
(:func:`second_order`). A design can pass every check of Section V and still be
a controller nobody would put on an arm: a force loop that rings for half a
minute, a certified start a few nanometres from the surface.
:func:`practical_warnings` names each such property with its value and the
threshold it crossed (``config.practical``, every threshold stated and
changeable).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = [
    "SETTLE_BAND",
    "Dynamics",
    "LoopDynamics",
    "PracticalWarning",
    "dynamics_of",
    "practical_warnings",
    "second_order",
]

#: The settling band, as the simulated settling time's: |f_c - f_c^d| <= 2 % of f_c^d.
SETTLE_BAND = 0.02


@dataclass(frozen=True)
class LoopDynamics:
    """One second-order loop m x'' + d x' + k x = const.

    Attributes
    ----------
    omega : float
        Natural frequency √(k/m) (rad/s).
    zeta : float
        Damping ratio d/(2 √(k m)).
    settling_time : float or None
        Predicted time (s) for the slowest mode's envelope to fall to 2 % of
        its start; None when the loop does not decay (ζ ≤ 0).
    """

    omega: float
    zeta: float
    settling_time: float | None

    def to_dict(self) -> dict:
        """The JSON form ``{omega, zeta, settling_time}``."""
        return {"omega": self.omega, "zeta": self.zeta, "settling_time": self.settling_time}


def second_order(k: float, d: float, m: float) -> LoopDynamics:
    """ω, ζ and the predicted 2 % settling time of m x'' + d x' + k x = const.

    Underdamped (ζ < 1) the envelope of the response is e^{-ζωt}/√(1 - ζ²),
    so it reaches 2 % at t = -ln(0.02 √(1 - ζ²))/(ζω). Critically or
    overdamped the slowest pole is σ = ω (ζ - √(ζ² - 1)) and the time is
    -ln(0.02)/σ. It is the linear loop's prediction; the hybrid run's own
    settling time (``Metrics.settling_time``) is measured on the run.

    Parameters
    ----------
    k : float
        Stiffness of the loop (N/mm), > 0.
    d : float
        Damping of the loop (N s/mm).
    m : float
        Mass (N s^2/mm).

    Returns
    -------
    LoopDynamics
    """
    omega = math.sqrt(k / m)
    zeta = d / (2.0 * math.sqrt(k * m))
    if not zeta > 0.0:
        return LoopDynamics(omega, zeta, None)
    if zeta < 1.0:
        t = -math.log(SETTLE_BAND * math.sqrt(1.0 - zeta * zeta)) / (zeta * omega)
    else:
        sigma = omega * (zeta - math.sqrt(zeta * zeta - 1.0))
        t = -math.log(SETTLE_BAND) / sigma
    return LoopDynamics(omega, zeta, t)


@dataclass(frozen=True)
class Dynamics:
    """The design's two loops: κ_P in free air and κ_F in contact.

    Attributes
    ----------
    position : LoopDynamics
        m x1'' + k_d x1' + k_p x1 = k_p x1_d.
    force : LoopDynamics
        m x1'' + (k_f b_c + k_v) x1' + k_f k_c x1 = k_f f_c^d.
    """

    position: LoopDynamics
    force: LoopDynamics

    def to_dict(self) -> dict:
        """The JSON form ``{position, force}``."""
        return {"position": self.position.to_dict(), "force": self.force.to_dict()}


def dynamics_of(
    k_p: float, k_d: float, k_f: float, k_v: float, k_c: float, b_c: float, m: float
) -> Dynamics:
    """The two loops of a design.

    Parameters
    ----------
    k_p, k_d : float
        κ_P's gains (N/mm, N s/mm).
    k_f : float
        κ_F's force gain.
    k_v : float
        κ_F's injected damping (N s/mm).
    k_c, b_c : float
        The surface (N/mm, N s/mm).
    m : float
        Mass (N s^2/mm).

    Returns
    -------
    Dynamics
    """
    return Dynamics(
        position=second_order(k_p, k_d, m),
        force=second_order(k_f * k_c, k_f * b_c + k_v, m),
    )


@dataclass(frozen=True)
class PracticalWarning:
    """A design that passes but is impractical in one respect.

    Attributes
    ----------
    name : str
        What is impractical.
    value : float
        Its value (in the unit of ``limit``).
    limit : str
        The threshold it crossed, with the key that sets it.
    detail : str
        Why it matters and what to change.
    """

    name: str
    value: float
    limit: str
    detail: str

    def to_dict(self) -> dict:
        """The JSON form ``{name, value, limit, detail}``."""
        return {"name": self.name, "value": self.value, "limit": self.limit, "detail": self.detail}


#: The paper's gains, for its unit mass of 1 N s^2/mm (1000 kg).
PAPER_K_P, PAPER_K_D = 2.0, 0.5


def _g(x: float) -> str:
    return f"{x:.3g}"


def practical_warnings(
    dyn: Dynamics, d_cert: float, x2_star: float, k_p: float, k_d: float, mass: float, limits
) -> list[PracticalWarning]:
    """Every way a passing design is impractical, against the thresholds ``limits``.

    Parameters
    ----------
    dyn : Dynamics
        The design's loops.
    d_cert : float
        Certified start distance (mm; inf when every start from rest is certified).
    x2_star : float
        Admissible impact velocity (mm/s).
    k_p, k_d : float
        κ_P's gains, to recognise the paper's unit-mass gains on another mass.
    mass : float
        Mass (N s^2/mm).
    limits : Practical
        The thresholds (``config.practical``).

    Returns
    -------
    list of PracticalWarning
    """
    out = []
    f = dyn.force
    if f.zeta < limits.zeta_F_min * (1.0 - 1e-9):  # a design made for the limit meets it
        out.append(
            PracticalWarning(
                "force loop lightly damped", f.zeta, f"zeta_F >= {_g(limits.zeta_F_min)} "
                "(practical.zeta_F_min)",
                f"the force rings: zeta_F = {_g(f.zeta)} at omega_F = {_g(f.omega)} rad/s; "
                "inject damping with controller.k_v, or raise k_f",
            )
        )  # fmt: skip
    if f.settling_time is None or f.settling_time > limits.settling_time_max:
        t = math.inf if f.settling_time is None else f.settling_time
        out.append(
            PracticalWarning(
                "force settles slowly", t, f"<= {_g(limits.settling_time_max)} s "
                "(practical.settling_time_max)",
                f"the force loop's predicted 2 % settling time is {_g(t)} s; "
                "controller.k_v damps it without moving the set-point",
            )
        )  # fmt: skip
    if d_cert < limits.d_cert_min:
        out.append(
            PracticalWarning(
                "certified start too close", d_cert, f">= {_g(limits.d_cert_min)} mm "
                "(practical.d_cert_min)",
                f"the arm must start within {_g(d_cert)} mm of the surface, at rest, for the "
                "certificate to hold: slow kappa_P down (smaller k_p) or allow a faster impact",
            )
        )  # fmt: skip
    if x2_star < limits.x2_star_min:
        out.append(
            PracticalWarning(
                "certified impact too slow", x2_star, f">= {_g(limits.x2_star_min)} mm/s "
                "(practical.x2_star_min)",
                f"only impacts slower than {_g(x2_star)} mm/s are certified: a real approach "
                "will be faster; a softer surface or a larger k_f raises x2*",
            )
        )  # fmt: skip
    if mass != 1.0 and k_p == PAPER_K_P and k_d == PAPER_K_D:
        out.append(
            PracticalWarning(
                "unit-mass gains on another mass", mass, "plant.mass = 1 for k_p 2, k_d 0.5",
                f"k_p 2 and k_d 0.5 are the paper's gains for its unit mass of 1 N s^2/mm "
                f"(1000 kg); on m = {_g(mass)} they give omega_P = {_g(dyn.position.omega)} "
                f"rad/s and zeta_P = {_g(dyn.position.zeta)}",
            )
        )  # fmt: skip
    return out
