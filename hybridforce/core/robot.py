"""The robot around the paper's loop: mass, a sampled and delayed controller, a sensor, an actuator.

The paper's closed loop H_cl is an idealisation: a unit mass, a controller in
continuous time, a perfect force sensor, unlimited actuation and linear
Kelvin-Voigt contact. :class:`Robot` holds the numbers of a real arm that
depart from it; its defaults are the ideal, and with them every command gives
exactly the paper's loop.

* ``mass`` m (N s^2/mm; 1 kg = 0.001): the plant is m x1'' = u - f_c.
* ``rate`` (Hz) and ``delay`` (s): the controller samples at ``rate``, decides
  on the sampled values, holds u (zero-order hold) and applies it ``delay``
  after the sample. ``rate = None`` is the continuous controller.
* ``filter`` (:class:`SensorFilter`) and ``bias`` (N): the force the law and
  kappa_F see is the filtered value of f_c + bias (+ noise), at the samples.
* ``u_max`` (N): the actuator saturates u to [-u_max, u_max].
* ``contact`` and ``contact_params``: the surface the arm really meets; the
  design is made for Kelvin-Voigt (k_c, b_c), the robot may meet, e.g.,
  Hunt-Crossley contact (:mod:`hybridforce.core.contact`).

Units are the paper's: mm, s, N.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from hybridforce.core.contact import contact_model

__all__ = ["FILTERS", "HC_ALPHA", "HC_N", "Robot", "SensorFilter", "contact_params"]

#: Hunt-Crossley defaults: n = 3/2 and alpha = 0.2 s/m = 2e-4 s/mm (RigidBodyDynamics.jl).
HC_N = 1.5
HC_ALPHA = 2e-4


def contact_params(
    name: str,
    k_c: float,
    f_c_d: float,
    k: float | None = None,
    n: float | None = None,
    alpha: float | None = None,
) -> tuple[tuple[str, float], ...]:
    """The parameters of a contact model, defaults filled in.

    Hunt-Crossley f = k x1^n (1 + 1.5 alpha x2): n defaults to 3/2 and alpha
    to 2e-4 s/mm (0.2 s/m, RigidBodyDynamics.jl's default, in mm). k defaults
    to the Kelvin-Voigt match k = k_c x1_F^(1 - n), x1_F = f_c_d / k_c: the
    same spring force at the force loop's equilibrium.

    Parameters
    ----------
    name : str
        Contact model name.
    k_c, f_c_d : float
        Nominal stiffness (N/mm) and desired force (N).
    k, n, alpha : float, optional
        Hunt-Crossley parameters given explicitly.

    Returns
    -------
    tuple of (str, float)
        () for the Kelvin-Voigt models; (("k", k), ("n", n), ("alpha", alpha)).
    """
    if name != "hunt-crossley":
        return ()
    n = HC_N if n is None else n
    if k is None:
        k = k_c * (f_c_d / k_c) ** (1.0 - n)
    return (
        ("k", float(k)),
        ("n", float(n)),
        ("alpha", HC_ALPHA if alpha is None else float(alpha)),
    )


#: Sensor filter kinds: none, a first-order low-pass (cutoff or coefficient), a moving average.
FILTERS = ("none", "lowpass", "moving-average")


@dataclass(frozen=True)
class SensorFilter:
    """The filter on the measured force, applied at the controller's samples.

    Attributes
    ----------
    kind : {"none", "lowpass", "moving-average"}
        The filter.
    cutoff : float, optional
        Low-pass cutoff frequency f_0 (Hz). Discretised exactly for a
        zero-order-held input: coefficient a = 1 - exp(-2 pi f_0 / rate).
    coefficient : float, optional
        Low-pass coefficient a in (0, 1] as ROS 2's ``exponentialSmoothing``
        writes it: y_k = a x_k + (1 - a) y_(k-1) (a = 1 is no filter).
    samples : int
        Moving-average length N: y_k is the mean of the last N measurements.

    The filter starts settled on the first measurement (as a sensor that has
    been reading since before t = 0).
    """

    kind: str = "none"
    cutoff: float | None = None
    coefficient: float | None = None
    samples: int = 1

    def alpha(self, rate: float) -> float:
        """The low-pass coefficient a at ``rate`` Hz (1 for no filter).

        Parameters
        ----------
        rate : float
            Controller rate (Hz).

        Returns
        -------
        float
            a in (0, 1].
        """
        if self.kind != "lowpass":
            return 1.0
        if self.coefficient is not None:
            return self.coefficient
        return -math.expm1(-2.0 * math.pi * float(self.cutoff) / rate)

    @property
    def ideal(self) -> bool:
        """Whether the filter passes the measurement unchanged."""
        if self.kind == "lowpass":
            return self.coefficient == 1.0
        return self.kind == "none" or self.samples == 1

    def to_dict(self, rate: float | None = None) -> dict:
        """The JSON form (``robot.filter``), with the coefficient at ``rate`` when known.

        Parameters
        ----------
        rate : float, optional
            Controller rate (Hz).

        Returns
        -------
        dict
        """
        out: dict = {"kind": self.kind}
        if self.kind == "lowpass":
            out["cutoff"] = self.cutoff
            out["coefficient"] = self.coefficient if rate is None else self.alpha(rate)
        elif self.kind == "moving-average":
            out["samples"] = self.samples
        return out

    def describe(self, rate: float | None) -> str:
        """One line for tables.

        Parameters
        ----------
        rate : float, optional
            Controller rate (Hz).

        Returns
        -------
        str
        """
        if self.kind == "lowpass":
            if self.cutoff is not None:
                return f"low-pass {self.cutoff:g} Hz"
            return f"low-pass a = {self.coefficient:g}"
        if self.kind == "moving-average":
            return f"moving average of {self.samples} samples"
        return "none"


@dataclass(frozen=True)
class Robot:
    """Mass, controller timing, sensor, actuator and true surface of one arm.

    Attributes
    ----------
    mass : float
        Effective mass m (N s^2/mm; 1 kg = 0.001). 1 is the paper's plant.
    rate : float, optional
        Controller rate (Hz); ``None`` for a continuous-time controller.
    delay : float
        Delay (s) from a sample to the moment its u is applied.
    delay_samples : float, optional
        The delay in samples, when given that way (it then scales with rate).
    filter : SensorFilter
        Filter on the measured force.
    bias : float
        Force-sensor bias (N), added to f_c before the filter.
    u_max : float
        Actuator limit (N); ``inf`` for none.
    contact : str
        Contact model of the true surface (:data:`hybridforce.core.contact.CONTACT_MODELS`).
    contact_params : tuple of (str, float)
        Its parameters (Hunt-Crossley: k, n, alpha), by name.
    """

    mass: float = 1.0
    rate: float | None = None
    delay: float = 0.0
    delay_samples: float | None = None
    filter: SensorFilter = field(default_factory=SensorFilter)
    bias: float = 0.0
    u_max: float = math.inf
    contact: str = "kelvin-voigt"
    contact_params: tuple[tuple[str, float], ...] = ()

    @property
    def sampled(self) -> bool:
        """Whether the controller is sampled (a rate is given)."""
        return self.rate is not None

    @property
    def ideal(self) -> bool:
        """Whether this is the paper's loop: unit mass, continuous, ideal sensor and actuator."""
        return (
            self.mass == 1.0
            and self.rate is None
            and self.filter.ideal
            and self.bias == 0.0
            and math.isinf(self.u_max)
            and self.contact == "kelvin-voigt"
        )

    def delay_at(self, rate: float) -> float:
        """The delay (s) at ``rate`` Hz: samples given scale with the rate, seconds do not.

        Parameters
        ----------
        rate : float
            Controller rate (Hz).

        Returns
        -------
        float
            Delay (s).
        """
        if self.delay_samples is not None:
            return self.delay_samples / rate
        return self.delay

    def at_rate(self, rate: float) -> Robot:
        """The same robot with its controller at ``rate`` Hz (delay in samples scales).

        Parameters
        ----------
        rate : float
            Controller rate (Hz).

        Returns
        -------
        Robot
        """
        return replace(self, rate=float(rate))

    def with_contact(self, name: str, k_c: float, f_c_d: float, **given: float) -> Robot:
        """The same robot on another contact model, its parameters completed by :func:`contact_params`.

        Parameters
        ----------
        name : str
            Contact model name.
        k_c, f_c_d : float
            The nominal stiffness (N/mm) and desired force (N), for defaults.
        **given : float
            Parameters given explicitly (Hunt-Crossley: k, n, alpha).

        Returns
        -------
        Robot
        """
        return replace(self, contact=name, contact_params=contact_params(name, k_c, f_c_d, **given))

    def contact_model(self, k_c: float, b_c: float):
        """The true surface as a :class:`~hybridforce.core.contact.ContactModel`.

        Parameters
        ----------
        k_c, b_c : float
            The nominal Kelvin-Voigt numbers (N/mm, N s/mm).

        Returns
        -------
        ContactModel
        """

        return contact_model(self.contact, k_c, b_c, **dict(self.contact_params))

    def to_dict(self) -> dict:
        """The JSON form ``robot.{mass, rate, delay, filter, bias, u_max, contact}``.

        Returns
        -------
        dict
        """
        rate = self.rate
        return {
            "mass": self.mass,
            "rate": rate,
            "delay": self.delay_at(rate) if rate is not None else self.delay,
            "delay_samples": (
                self.delay_samples
                if self.delay_samples is not None
                else (self.delay * rate if rate is not None else None)
            ),
            "filter": self.filter.to_dict(rate),
            "bias": self.bias,
            "u_max": None if math.isinf(self.u_max) else self.u_max,
            "contact": {"model": self.contact, **dict(self.contact_params)},
        }
