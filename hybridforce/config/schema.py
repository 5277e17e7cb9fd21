"""The schema: every key of an input file and of a sweep file, what it admits and what it means.

This table is the single description of the keys. The checks
(:mod:`hybridforce.config.checks`) read their admissible values from it, the
writer (:func:`hybridforce.config.load.dump_config_yaml`) its unit comments,
and :mod:`hybridforce.config.reference` the key tables of
``docs/configuration.md``.

Units are the paper's: mm, s, N; mass in N s^2/mm (1 kg = 0.001).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hybridforce.core.contact import CONTACT_MODELS
from hybridforce.core.laws import LAWS
from hybridforce.core.robot import FILTERS, HC_ALPHA, HC_N

__all__ = [
    "CONTACT_NAMES",
    "EXCLUSIVE",
    "LAW_KEYS",
    "MATRIX_ENTRY",
    "MATRIX_TEXT",
    "OVERRIDES",
    "RANGE_KEYS",
    "SECTIONS",
    "SUPPORTED_RANGES",
    "DELAY_SAMPLES_LIMIT",
    "HC_OMEGA_LIMIT",
    "SWEEP_CHOICES",
    "SWEEP_K_C",
    "SWEEP_NUMBERS",
    "SWEEP_POINTS",
    "SWEEP_RANGES",
    "SWEEP_ROWS",
    "SWEEP_SECTION",
    "Choice",
    "Key",
    "ModelRef",
    "Range",
    "Section",
]

#: Contact models a file may name, in registry order (:data:`hybridforce.core.contact.CONTACT_MODELS`).
CONTACT_NAMES: tuple[str, ...] = tuple(CONTACT_MODELS)


# --------------------------------------------------------------------------
# Kinds of value
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class Range:
    """An interval of admissible finite numbers and its name in messages.

    Attributes
    ----------
    text : str
        How messages name it ("a number in [0.0001, 1e+07]").
    low, high : float
        Its ends.
    low_open, high_open : bool
        Whether each end is left out.
    integer : bool
        Whether only whole numbers are admitted.
    """

    text: str
    low: float = -math.inf
    high: float = math.inf
    low_open: bool = True
    high_open: bool = True
    integer: bool = False

    def contains(self, x: float) -> bool:
        """Whether the finite number ``x`` lies in the interval.

        Parameters
        ----------
        x : float
            A finite number.

        Returns
        -------
        bool
        """
        above = x > self.low if self.low_open else x >= self.low
        below = x < self.high if self.high_open else x <= self.high
        return above and below and (not self.integer or x == int(x))


@dataclass(frozen=True)
class Choice:
    """One of a fixed set of names (``options``, in the order messages list them)."""

    options: tuple[str, ...]

    @property
    def text(self) -> str:
        """How messages name it: "one of a, b, c"."""
        return "one of " + ", ".join(self.options)


@dataclass(frozen=True)
class ModelRef:
    """A mapping naming an arm's model, a site and a pose: ``plant.mass_from``.

    Attributes
    ----------
    keys : tuple of str
        Its keys, in the order messages list them.
    required : tuple of str
        The keys it must give.
    """

    keys: tuple[str, ...] = ("model", "site", "pose")
    required: tuple[str, ...] = ("model", "pose")

    @property
    def text(self) -> str:
        """How messages name it."""
        return "a mapping {model: MJCF file, site: name, pose: [angles in rad]}"


_OPEN_UNIT = Range("a number in (0, 1)", low=0.0, high=1.0)
_HALF_OPEN_UNIT = Range("a number in [0, 1)", low=0.0, high=1.0, low_open=False)
_CLOSED_UNIT = Range("a number in [0, 1]", low=0.0, high=1.0, low_open=False, high_open=False)


def _span(low: float, high: float) -> Range:
    """A supported closed interval [low, high] of a physical key."""
    return Range(f"a number in [{low:g}, {high:g}]", low, high, low_open=False, high_open=False)


# Supported ranges. They keep every product the synthesis and the closed-form
# flow form (k_f k_c, k_p x1_d, (k_d + b_c)^2, ...) far from overflow and
# underflow, and wide enough for foam to steel in mm, s, N.
_STIFFNESS = _span(1e-4, 1e7)  # N/mm: k_c
_DAMPING = _span(1e-6, 1e4)  # N s/mm: b_c
_FORCE = _span(1e-6, 1e6)  # N: f_c_d, f_c_max
_GAIN_P = _span(1e-6, 1e8)  # N/mm: k_p
_GAIN_D = _span(1e-6, 1e6)  # N s/mm: k_d
_KV = _span(0.0, 1e6)  # N s/mm: k_v, 0 allowed (the paper's kappa_F)
_SETTLING = _span(1e-6, 1e6)  # s: settling-time limits
_CLOSED_UNIT_DAMPING = _span(0.0, 10.0)  # damping ratios
_POSITION_SMALL = _span(0.0, 1e6)  # mm or mm/s: warning floors
_GAIN_F = _span(1e-9, 1e9)  # k_f
_BANDWIDTH = _span(1e-3, 1e5)  # rad/s
_POSITION = _span(1e-9, 1e4)  # mm: x1_d
_FACTOR = _span(1e-3, 1e3)  # x1_d_factor
_THRESHOLD = _span(-1e6, 1e6)  # N: gamma1, gamma2
#: The admissible entries of P_f.
MATRIX_ENTRY = _span(-1e12, 1e12)
#: What P_f should be, for messages.
MATRIX_TEXT = "a symmetric 2x2 matrix [[a, c], [c, b]]"
_MASS = _span(1e-9, 1e6)  # N s^2/mm (1 kg = 0.001)
_RATE = _span(1.0, 1e6)  # Hz: as --rate; rate x run length bounds the work (docs/reliability.md)
_DELAY = _span(0.0, 10.0)  # s
#: The most samples a delay may span: controller.delay x controller.rate (or delay_samples).
DELAY_SAMPLES_LIMIT = 1e4
_DELAY_SAMPLES = _span(0.0, DELAY_SAMPLES_LIMIT)
#: The fastest Hunt-Crossley contact (rad/s): sqrt(k' / m), k' its stiffness at the run's
#: force scale; the robot loop integrates it on RK4 sub-steps, whose work grows with it.
HC_OMEGA_LIMIT = 1e5
_CUTOFF = _span(1e-3, 1e7)  # Hz
_COEFFICIENT = Range("a number in (0, 1]", low=0.0, high=1.0, high_open=False)
_SAMPLES = Range(
    "an integer in [1, 100000]", 1.0, 1e5, low_open=False, high_open=False, integer=True
)
_BIAS = _span(-1e6, 1e6)  # N
_U_MAX = _span(1e-6, 1e9)  # N
_HC_K = _span(1e-6, 1e9)  # N/mm^n
_HC_N = _span(1.0, 3.0)
_HC_ALPHA = _span(0.0, 1.0)  # s/mm


# --------------------------------------------------------------------------
# Keys and sections
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class Key:
    """One key of a section.

    Attributes
    ----------
    name : str
        The key as written in the file.
    kind : Range, Choice, ModelRef or None
        Its admissible values; ``None`` is the 2x2 matrix P_f.
    doc : str
        The comment :func:`~hybridforce.config.load.dump_config_yaml` writes after it.
    required : bool
        Whether the file must give it.
    unit : str
        Its unit ("" for a pure number or a name).
    default : str or float
        Its default as docs/configuration.md states it, when the dataclass's own
        default (None) does not say it; "" takes the dataclass's default.
    meaning : str
        What it means, for docs/configuration.md (Markdown).
    """

    name: str
    kind: Range | Choice | ModelRef | None
    doc: str
    required: bool = False
    unit: str = ""
    default: str | float = ""
    meaning: str = ""


@dataclass(frozen=True)
class Section:
    """One top-level section of the file and its keys, in the dataclass's field order.

    Attributes
    ----------
    name : str
        The section as written in the file.
    keys : tuple of Key
        Its keys.
    required : bool
        Whether the file must give it.
    doc : str
        What it describes, for docs/configuration.md.
    """

    name: str
    keys: tuple[Key, ...]
    required: bool
    doc: str = ""

    @property
    def expected(self) -> str:
        """What the section should be, for messages."""
        required = [k.name for k in self.keys if k.required]
        if not required:
            return "a mapping (every key optional)"
        return "a mapping with " + " and ".join(required)


def _law_key(law, p) -> Key:
    """The key of a switching law's parameter (:class:`hybridforce.core.laws.LawParam`)."""
    what, _, default = p.doc.partition("; default ")
    return Key(
        p.name,
        _span(p.low, p.high),
        f"{p.unit}, {p.doc} ({law.name} law)",
        unit=p.unit,
        default=default,
        meaning=f"`{law.name}` law only: {what}",
    )


_CONTACTS = "; ".join(f"`{name}` — {cls.summary}" for name, cls in CONTACT_MODELS.items())

SECTIONS: tuple[Section, ...] = (
    Section(
        "environment",
        (
            Key(
                "k_c",
                _STIFFNESS,
                "N/mm, contact stiffness, eq. (5)",
                required=True,
                unit="N/mm",
                meaning="contact stiffness, eq. (5); the design (Section V) is made for it. "
                "A range makes `hforce design` a robust design over the box (below)",
            ),
            Key(
                "b_c",
                _DAMPING,
                "N s/mm, contact damping, eq. (5)",
                required=True,
                unit="N s/mm",
                meaning="contact damping, eq. (5); a range as for k_c. With the mass m, "
                "b_c / (2 √(k_c m)) is the contact's damping ratio",
            ),
            Key(
                "model",
                Choice(CONTACT_NAMES),
                "true surface's contact model (robot)",
                default="`kelvin-voigt`",
                meaning="the surface the arm really meets (the design is made for eq. (5)): "
                + _CONTACTS,
            ),
            Key(
                "k",
                _HC_K,
                "N/mm^n, Hunt-Crossley stiffness (default: matched at x1_F)",
                unit="N/mm^n",
                default="k_c x1_F^(1−n), x1_F = f_c_d / k_c",
                meaning="Hunt–Crossley stiffness; the default gives eq. (5)'s force at x1_F; "
                "needs `model: hunt-crossley`. The contact's frequency √(k′/m), k′ = n k^(1/n) "
                "F^((n−1)/n) its stiffness at F = max(3 f_c_d, f_c_max), must be at most 1e5 "
                "rad/s: the robot loop resolves it on RK4 sub-steps",
            ),
            Key(
                "n",
                _HC_N,
                "Hunt-Crossley exponent (default 1.5)",
                default=HC_N,
                meaning="Hunt–Crossley exponent; needs `model: hunt-crossley`",
            ),
            Key(
                "alpha",
                _HC_ALPHA,
                "s/mm, Hunt-Crossley restitution factor (default 2e-4)",
                unit="s/mm",
                default=HC_ALPHA,
                meaning="Hunt–Crossley restitution factor: f_c = max(0, k x1ⁿ (1 + 1.5 α x2)), "
                "λ = 1.5 α k, restitution e ≈ 1 − α v (Marhefka and Orin); the default is "
                "RigidBodyDynamics.jl's 0.2 s/m; needs `model: hunt-crossley`",
            ),
        ),
        required=True,
        doc="The surface: the Kelvin–Voigt numbers the design is made for, and the contact "
        "model the arm really meets.",
    ),
    Section(
        "setpoint",
        (
            Key(
                "f_c_d",
                _FORCE,
                "N, desired contact force",
                required=True,
                unit="N",
                meaning="desired contact force f_c^d",
            ),
            Key(
                "f_c_max",
                _FORCE,
                "N, maximum contact force, > f_c_d",
                unit="N",
                default="unset (no limit)",
                meaning="maximum allowed force f̂_c, greater than f_c_d: the design fails when "
                "the peak force over the certified impacts exceeds it; reported by simulate",
            ),
            Key(
                "settling_time",
                _SETTLING,
                "s, the force loop must settle (2 %) within this, a hard check",
                unit="s",
                default="unset (a warning past practical.settling_time_max)",
                meaning="a hard check: the force loop's predicted 2 % settling time must not "
                "exceed it, or the design fails (exit 1)",
            ),
        ),
        required=True,
        doc="The force to regulate.",
    ),
    Section(
        "controller",
        (
            Key(
                "k_p",
                _GAIN_P,
                "N/mm, position-loop stiffness gain, eq. (6)",
                unit="N/mm",
                meaning="position gain, eq. (6) (Section VII)",
            ),
            Key(
                "k_d",
                _GAIN_D,
                "N s/mm, position-loop damping gain, eq. (6)",
                unit="N s/mm",
                meaning="position damping gain, eq. (6)",
            ),
            Key(
                "k_f",
                _GAIN_F,
                "force-loop gain, eq. (7)",
                default="m ω²/k_c (m = plant.mass)",
                meaning="force gain, eq. (7)",
            ),
            Key(
                "k_v",
                _KV,
                "N s/mm, velocity damping injected into kappa_F",
                unit="N s/mm",
                default="0 (the paper's kappa_F)",
                meaning="damping injection: κ_F = f_c + k_f (f_c_d − f_c) − k_v x2, so that "
                "ζ_F = (k_f b_c + k_v)/(2 √(k_f k_c m)); the set-point is unchanged",
            ),
            Key(
                "damping_min",
                _CLOSED_UNIT_DAMPING,
                "the force loop's damping ratio zeta_F must be at least this, a hard check",
                default="unset (a warning below practical.zeta_F_min)",
                meaning="a hard check: ζ_F = (k_f b_c + k_v)/(2 √(k_f k_c m)) must be at least "
                "this, or the design fails (exit 1)",
            ),
            Key(
                "force_bandwidth",
                _BANDWIDTH,
                "rad/s, omega in k_f = omega^2 / k_c",
                unit="rad/s",
                meaning="ω in k_f = m ω²/k_c: the force loop's natural frequency",
            ),
            Key(
                "rho",
                _OPEN_UNIT,
                "p2/p1 of P_f, Lemma 5.1",
                default="maximises λ_min(Q_f)/λ_max(P_f)",
                meaning="p2/p1 of P_f, eq. (10)",
            ),
            Key(
                "margin",
                _HALF_OPEN_UNIT,
                "P_f such that x2* = (1 - margin) x2*_sup",
                default="unset",
                meaning="choose ρ so that x2* = (1 − margin)·x2*_sup",
            ),
            Key(
                "x1_d",
                _POSITION,
                "mm, position set-point, item c)",
                unit="mm",
                default="`x1_d_factor`·x1_d_min (smaller where Remark 5.2 needs it)",
                meaning="position set-point, item c)",
            ),
            Key(
                "x1_d_factor",
                _FACTOR,
                "x1_d = x1_d_factor * x1_d_min, item c)",
                meaning="x1_d = x1_d_factor · x1_d_min, item c)",
            ),
            Key(
                "gamma1",
                _THRESHOLD,
                "N, force -> position threshold, items a)-b)",
                unit="N",
                default="at `gamma1_position` of [γ1_min, γ1_max]",
                meaning="lower threshold γ1 (force → position control), items a)–b)",
            ),
            Key(
                "gamma1_position",
                _CLOSED_UNIT,
                "gamma1 at this fraction of [gamma1_min, gamma1_max]",
                meaning="γ1 at this fraction of [γ1_min, γ1_max]",
            ),
            Key(
                "gamma2",
                _THRESHOLD,
                "N, position -> force threshold, items d)-e)",
                unit="N",
                default="at `gamma2_position` of [γ2_min, min(γ2_max, γ2_max_switch)]",
                meaning="upper threshold γ2 (position → force control), items d)–e)",
            ),
            Key(
                "gamma2_position",
                _CLOSED_UNIT,
                "gamma2 at this fraction of [gamma2_min, gamma2_max]",
                meaning="γ2 at this fraction of [γ2_min, min(γ2_max, γ2_max_switch)]",
            ),
            Key(
                "P_f",
                None,
                "Lyapunov matrix [[a, c], [c, b]] of Lemma 5.1",
                default="synthesised, eq. (10)",
                meaning="a hand-made Lyapunov matrix of Lemma 5.1 instead of eq. (10)",
            ),
            # the switching laws' own keys (hybridforce.core.laws), from the registry
            *(_law_key(law, p) for law in LAWS.values() for p in law.params),
            Key(
                "rate",
                _RATE,
                "Hz, sampled controller rate (robot; none: continuous)",
                unit="Hz",
                default="unset (continuous)",
                meaning="the controller samples at this rate and holds u between samples "
                "(zero-order hold); `hforce simulate` then runs the sampled loop. At most 1e6 Hz "
                "(as `--rate`): the robot's checks step through every sample, so their work is "
                "the rate times the runs' length, refused up front past a budget "
                "(docs/reliability.md)",
            ),
            Key(
                "delay",
                _DELAY,
                "s, from a sample to applying its u (robot)",
                unit="s",
                default="0",
                meaning="from a sample to applying its u (kept in seconds when rate_min varies "
                "the rate); needs `rate`; delay × rate at most 1e4 samples (the delay line "
                "holds that many commands)",
            ),
            Key(
                "delay_samples",
                _DELAY_SAMPLES,
                "the delay in samples (robot)",
                unit="samples",
                default="0",
                meaning="the delay in samples (kept in samples when the rate varies); needs `rate`",
            ),
        ),
        required=False,
        doc="The controller of Section IV. A key left out is synthesised (Section V) or takes "
        "the default of the paper's worked example (Section VII); a key given is verified, "
        "never replaced.",
    ),
    Section(
        "plant",
        (
            Key(
                "mass",
                _MASS,
                "N s^2/mm, effective mass (1 kg = 0.001)",
                unit="N s²/mm",
                default="1 (the paper's)",
                meaning="effective mass m along the contact normal: m ẍ1 = u − f_c; "
                "2 kg = 0.002 (docs/method.md §10); not with `mass_from`",
            ),
            Key(
                "mass_from",
                ModelRef(),
                "the mass from an arm's model: {model, site, pose}",
                default="unset",
                meaning="`{model: arm.xml, site: tool, pose: [q1, q2, ...]}`: `mass` becomes "
                "Λ_n/1000, the effective mass Λ_n = 1/(nᵀ J M⁻¹ Jᵀ n) of the site along the "
                "table normal n = (0, 0, −1) at the pose (rad), read from the MuJoCo model "
                "(`model`: an MJCF file, relative to the input file; `site` default `tool`). "
                "Needs MuJoCo (`pip install 'hybridforce[mujoco]'`); not with `mass` "
                "(docs/mujoco.md)",
            ),
        ),
        False,
        doc="The arm.",
    ),
    Section(
        "sensor",
        (
            Key(
                "filter",
                Choice(FILTERS),
                "force filter at the samples",
                default="inferred: `lowpass` with cutoff or coefficient, `moving-average` "
                "with samples, else `none`",
                meaning="the filter on the measured force, at the samples; "
                "other than `none` it needs `controller.rate`",
            ),
            Key(
                "cutoff",
                _CUTOFF,
                "Hz, low-pass cutoff",
                unit="Hz",
                default="unset",
                meaning="low-pass by cutoff f0: y = a x + (1 − a) y_prev with "
                "a = 1 − exp(−2π f0/rate); needs `controller.rate`",
            ),
            Key(
                "coefficient",
                _COEFFICIENT,
                "low-pass coefficient, as ROS 2 writes it",
                default="unset",
                meaning="low-pass by coefficient a, as ROS 2's `admittance_controller` writes "
                "it: y = a x + (1 − a) y_prev; a = 1 is no filter; not with `cutoff`; "
                "needs `controller.rate`",
            ),
            Key(
                "samples",
                _SAMPLES,
                "moving-average length",
                unit="samples",
                default="unset",
                meaning="moving average of the last N readings; needs `controller.rate`",
            ),
            Key(
                "bias",
                _BIAS,
                "N, force-sensor bias",
                unit="N",
                default="0",
                meaning="added to f_c before the filter; needs `controller.rate`. It moves the "
                "steady force to f_c_d + bias (1 − k_f)/k_f (docs/robot.md)",
            ),
        ),
        False,
        doc="The force sensor, read at the controller's samples.",
    ),
    Section(
        "actuator",
        (
            Key(
                "u_max",
                _U_MAX,
                "N, actuator limit |u| <= u_max",
                unit="N",
                default="unset (no limit)",
                meaning="u is saturated to [−u_max, u_max]; exact in continuous time (the "
                "limits are guards, the saturated pieces are affine), applied at the samples "
                "in the sampled loop",
            ),
        ),
        False,
        doc="The actuator.",
    ),
    Section(
        "practical",
        (
            Key(
                "zeta_F_min",
                _CLOSED_UNIT_DAMPING,
                "warn when the force loop's damping ratio is below this",
                default="0.1",
                meaning="a design that passes but whose force loop is damped less than this is "
                "reported with a warning (exit 0)",
            ),
            Key(
                "settling_time_max",
                _SETTLING,
                "s, warn when the force loop's predicted settling time exceeds this",
                unit="s",
                default="5",
                meaning="warn when the force loop's predicted 2 % settling time is longer",
            ),
            Key(
                "d_cert_min",
                _POSITION_SMALL,
                "mm, warn when the certified start distance is below this",
                unit="mm",
                default="0.001 (1 µm)",
                meaning="warn when d_cert, how far from the surface the arm may start from rest "
                "and still land, is shorter",
            ),
            Key(
                "x2_star_min",
                _POSITION_SMALL,
                "mm/s, warn when the admissible impact velocity is below this",
                unit="mm/s",
                default="0.01",
                meaning="warn when x2*, the fastest certified impact, is slower",
            ),
        ),
        False,
        doc="When a design that passes is still impractical: each threshold raises a warning "
        "(WARN rows in the table, `warnings` in the JSON), never a failure.",
    ),
)
#: Controller keys that belong to a switching law; they go to ControllerSpec.law_params.
LAW_KEYS = frozenset(p.name for law in LAWS.values() for p in law.params)
#: Keys that accept a range [lo, hi] as well as a number (a box of surfaces, robust design).
RANGE_KEYS = frozenset({"environment.k_c", "environment.b_c"})

#: Supported range of every numeric key of the input file, by dotted key (docs/configuration.md).
SUPPORTED_RANGES: dict[str, tuple[float, float]] = {
    f"{section.name}.{key.name}": (key.kind.low, key.kind.high)
    for section in SECTIONS
    for key in section.keys
    if isinstance(key.kind, Range)
}
SUPPORTED_RANGES["controller.P_f[i][j]"] = (MATRIX_ENTRY.low, MATRIX_ENTRY.high)

#: (key given explicitly, the default-valued key it overrides, what both set)
OVERRIDES: tuple[tuple[str, str, str], ...] = (
    ("k_f", "force_bandwidth", "both set the force gain k_f"),
    ("x1_d", "x1_d_factor", "both set x1_d"),
    ("gamma1", "gamma1_position", "both set gamma1"),
    ("gamma2", "gamma2_position", "both set gamma2"),
)
#: Groups of controller keys of which a file may give at most one, and why.
EXCLUSIVE: tuple[tuple[tuple[str, ...], str], ...] = (
    *(((key, fallback), why) for key, fallback, why in OVERRIDES),
    (("rho", "margin", "P_f"), "each one chooses P_f"),
    (("delay", "delay_samples"), "both set the delay"),
)


# --------------------------------------------------------------------------
# Sweep files (hforce sweep CONFIG): one 'sweep' section
# --------------------------------------------------------------------------

#: The most rows a sweep may have: ``points``, or the entries of a k_c list.
SWEEP_ROWS = 1000
#: The rows' stiffnesses: a list of numbers, each in this range, or a range "A..B".
SWEEP_K_C = Key(
    "k_c",
    _STIFFNESS,
    "N/mm, the rows' stiffnesses",
    unit="N/mm",
    default="Table I's rows",
    meaning=f'the rows\' stiffnesses: a list of at most {SWEEP_ROWS}, or a range `"A..B"` (the '
    "1-2-5 series in it, or `points` log-spaced values)",
)
#: With a range of k_c, this many log-spaced values.
SWEEP_POINTS = Key(
    "points",
    Range(
        f"an integer in [1, {SWEEP_ROWS}]",
        1.0,
        float(SWEEP_ROWS),
        low_open=False,
        high_open=False,
        integer=True,
    ),
    "the number of log-spaced k_c in a range",
    default="the 1-2-5 series",
    meaning=f"with a range of k_c, this many log-spaced values (at most {SWEEP_ROWS}: a row "
    "is a design and its frontier searches)",
)
#: The numbers of every row of a sweep.
SWEEP_NUMBERS: tuple[Key, ...] = (
    Key("b_c", _DAMPING, "N s/mm, contact damping of every row", unit="N s/mm", default="0.3"),
    Key("f_c_d", _FORCE, "N, desired force of every row", unit="N", default="5"),
    Key("k_p", _GAIN_P, "position gain of every row", unit="N/mm", default="2"),
    Key("k_d", _GAIN_D, "position damping gain of every row", unit="N s/mm", default="0.5"),
    Key(
        "force_bandwidth",
        _BANDWIDTH,
        "rad/s, k_f = omega^2/k_c for rows without a paper k_f",
        unit="rad/s",
        default="20",
    ),
    Key(
        "search_range",
        _span(1e-6, 1e4),
        "mm, farthest start tried by the frontier search",
        unit="mm",
        default="100",
    ),
    Key("t_max", _span(1e-6, 1e4), "s, length of each frontier run", unit="s", default="10"),
)
#: The names of a sweep file's frontier runs.
SWEEP_CHOICES: tuple[Key, ...] = (
    Key(
        "contact",
        Choice(("kelvin-voigt", "unilateral")),
        "contact model of the frontier runs",
        default="`kelvin-voigt`",
    ),
    Key(
        "bounce",
        Choice(("x1", "force")),
        "what counts as a bounce in the frontier runs",
        default="`x1`",
        meaning="what counts as a bounce in the frontier runs: the arm leaving the surface "
        "(`x1`) or the force dropping to 0 (`force`)",
    ),
)
#: A sweep file's one section, every key optional.
SWEEP_SECTION = Section(
    "sweep",
    (SWEEP_K_C, SWEEP_POINTS, *SWEEP_NUMBERS, *SWEEP_CHOICES),
    True,
    doc="`hforce sweep CONFIG` (Table I) reads one section, `sweep`; every key is optional, "
    "and an option given on the command line wins over the file.",
)
#: Supported range of every number of a sweep file (and of the sweep options), by key.
SWEEP_RANGES: dict[str, tuple[float, float]] = {
    key.name: (key.kind.low, key.kind.high) for key in SWEEP_NUMBERS
}
