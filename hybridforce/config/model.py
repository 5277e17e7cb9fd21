"""The configuration as data: frozen dataclasses, one per section of the input file.

:func:`hybridforce.config.load.load_config` builds a :class:`Config` from a
YAML file after every check (:mod:`hybridforce.config.checks`); numerics
downstream trust these values. :func:`default_config` is the paper's worked
example (Section VII).

Units are the paper's: mm, s, N; mass in N s^2/mm (1 kg = 0.001).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from hybridforce.core.robot import Robot, SensorFilter, contact_params

__all__ = [
    "Actuator",
    "Config",
    "ControllerSpec",
    "Environment",
    "MassFrom",
    "Plant",
    "Practical",
    "Sensor",
    "Setpoint",
    "default_config",
]


@dataclass(frozen=True)
class Environment:
    """The surface: Kelvin-Voigt numbers for the design, and the model the arm meets.

    Attributes
    ----------
    k_c : float
        Stiffness, N/mm, > 0, eq. (5). The design (Section V) is made for it.
        Given as a range [lo, hi], it is the range's geometric mean (the nominal
        surface) and ``k_c_range`` holds the range.
    b_c : float
        Damping, N s/mm, > 0, eq. (5); a range as for k_c.
    model : str
        The contact model of the true surface (default ``kelvin-voigt``, eq. (5)).
    k, n, alpha : float, optional
        Hunt-Crossley f = k x1^n (1 + 1.5 alpha x2): k in N/mm^n (default:
        matched to k_c, the same force at x1_F), n (default 3/2), alpha in
        s/mm (default 2e-4).
    k_c_range, b_c_range : (float, float), optional
        The box of surfaces a robust design must cover (:mod:`hybridforce.synthesis.robust`).
    """

    k_c: float
    b_c: float
    model: str | None = None
    k: float | None = None
    n: float | None = None
    alpha: float | None = None
    k_c_range: tuple[float, float] | None = None
    b_c_range: tuple[float, float] | None = None


@dataclass(frozen=True)
class MassFrom:
    """Where ``plant.mass`` came from: an arm's model at its contact pose (``plant.mass_from``).

    Attributes
    ----------
    model : str
        The MJCF file as the input file gives it.
    path : str
        The same file, absolute (a relative ``model`` is relative to the input file).
    site : str
        The tool site.
    pose : tuple of float
        The contact pose (rad).
    effective_mass : float
        Lambda_n = 1/(n^T J M^-1 J^T n) there (kg); ``plant.mass`` is it / 1000.
    """

    model: str
    path: str
    site: str
    pose: tuple[float, ...]
    effective_mass: float

    def to_mapping(self) -> dict:
        """The ``plant.mass_from`` mapping that loads back to it (the model's absolute path).

        Returns
        -------
        dict
        """
        return {"model": self.path, "site": self.site, "pose": list(self.pose)}


@dataclass(frozen=True)
class Plant:
    """The arm: its effective mass (N s^2/mm; 1 kg = 0.001). ``None``: the paper's unit mass.

    ``mass_from``, when the file gives ``plant.mass_from``, says which model and
    pose ``mass`` was read from (:class:`MassFrom`).
    """

    mass: float | None = None
    mass_from: MassFrom | None = None


@dataclass(frozen=True)
class Sensor:
    """The force sensor: a filter (low-pass by cutoff or coefficient, or moving average) and a bias (N)."""

    filter: str | None = None
    cutoff: float | None = None
    coefficient: float | None = None
    samples: float | None = None
    bias: float | None = None


@dataclass(frozen=True)
class Actuator:
    """The actuator limit u_max (N): u is saturated to [-u_max, u_max]. ``None``: no limit."""

    u_max: float | None = None


@dataclass(frozen=True)
class Practical:
    """When a design that passes is still impractical: the thresholds of its warnings.

    Attributes
    ----------
    zeta_F_min : float
        Warn below this damping ratio of the force loop.
    settling_time_max : float
        Warn when the force loop's predicted 2 % settling time exceeds this (s).
    d_cert_min : float
        Warn when the certified start distance is shorter (mm).
    x2_star_min : float
        Warn when the admissible impact velocity is slower (mm/s).
    """

    zeta_F_min: float = 0.1
    settling_time_max: float = 5.0
    d_cert_min: float = 1e-3
    x2_star_min: float = 0.01


@dataclass(frozen=True)
class Setpoint:
    """Force set-point f_c^d (N, > 0) and optional maximum force f̂_c (N, > f_c_d)."""

    f_c_d: float
    f_c_max: float | None = None
    settling_time: float | None = None


@dataclass(frozen=True)
class ControllerSpec:
    """Controller keys. ``None`` means "synthesise it" (Section V).

    Defaults come from the paper's worked example (Section VII): k_p = 2,
    k_d = 0.5, k_f = omega^2 / k_c with omega = 20 rad/s, x1_d = 2 x1_d_min,
    gamma1 at 0.86 of [gamma1_min, gamma1_max], gamma2 at the middle of
    [gamma2_min, gamma2_max].
    """

    k_p: float = 2.0
    k_d: float = 0.5
    k_f: float | None = None
    k_v: float = 0.0
    damping_min: float | None = None
    force_bandwidth: float = 20.0
    rho: float | None = None
    margin: float | None = None
    x1_d: float | None = None
    x1_d_factor: float = 2.0
    gamma1: float | None = None
    gamma1_position: float = 0.86
    gamma2: float | None = None
    gamma2_position: float = 0.5
    P_f: tuple[tuple[float, float], tuple[float, float]] | None = None
    law_params: tuple[tuple[str, float], ...] = ()
    rate: float | None = None
    delay: float | None = None
    delay_samples: float | None = None


@dataclass(frozen=True)
class Config:
    """A whole input file: environment, set-point and controller keys.

    ``source`` is the file it came from (``"<defaults>"`` for the built-in
    worked example); ``given`` lists the dotted keys the file set explicitly.
    """

    environment: Environment
    setpoint: Setpoint
    controller: ControllerSpec = field(default_factory=ControllerSpec)
    source: str = "<defaults>"
    given: frozenset[str] = frozenset()
    plant: Plant = field(default_factory=Plant)
    sensor: Sensor = field(default_factory=Sensor)
    actuator: Actuator = field(default_factory=Actuator)
    practical: Practical = field(default_factory=Practical)

    @property
    def box(self) -> tuple[tuple[float, float], tuple[float, float]] | None:
        """((k_lo, k_hi), (b_lo, b_hi)) when k_c or b_c is a range, else None."""
        env = self.environment
        if env.k_c_range is None and env.b_c_range is None:
            return None
        return (env.k_c_range or (env.k_c, env.k_c), env.b_c_range or (env.b_c, env.b_c))

    @property
    def robot(self) -> Robot:
        """The robot model of the file (:class:`~hybridforce.core.robot.Robot`); the ideal when none is given."""
        env, sen, ctl = self.environment, self.sensor, self.controller
        kind = sen.filter or (
            "lowpass"
            if sen.cutoff is not None or sen.coefficient is not None
            else "moving-average"
            if sen.samples is not None
            else "none"
        )
        filt = SensorFilter(
            kind, sen.cutoff, sen.coefficient, int(sen.samples) if sen.samples is not None else 1
        )
        model = env.model or "kelvin-voigt"
        params = contact_params(model, env.k_c, self.setpoint.f_c_d, env.k, env.n, env.alpha)
        return Robot(
            mass=1.0 if self.plant.mass is None else self.plant.mass,
            rate=ctl.rate,
            delay=0.0 if ctl.delay is None else ctl.delay,
            delay_samples=ctl.delay_samples,
            filter=filt,
            bias=0.0 if sen.bias is None else sen.bias,
            u_max=math.inf if self.actuator.u_max is None else self.actuator.u_max,
            contact=model,
            contact_params=params,
        )


def default_config() -> Config:
    """The paper's worked example (Section VII): k_c 10, b_c 0.3, f_c_d 5, k_f 40.

    Returns
    -------
    Config
        k_c 10 N/mm, b_c 0.3 N s/mm, f_c_d 5 N, every controller key synthesised.
    """
    return Config(Environment(k_c=10.0, b_c=0.3), Setpoint(f_c_d=5.0))
