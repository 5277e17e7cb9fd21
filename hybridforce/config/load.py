"""Configuration: the only module that reads YAML.

A file becomes frozen dataclasses here, and every input check happens here,
once, where the input enters. Numerics downstream trust these values.

Units are the paper's: mm, s, N; mass in N s^2/mm (1 kg = 0.001).
"""

from __future__ import annotations

import math
import numbers
import os
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import yaml

from hybridforce.core.laws import LAWS
from hybridforce.core.robot import FILTERS, Robot, SensorFilter, contact_params
from hybridforce.errors import ConfigError, Problem

__all__ = [
    "SUPPORTED_RANGES",
    "SWEEP_RANGES",
    "Actuator",
    "Config",
    "ControllerSpec",
    "Environment",
    "Plant",
    "Sensor",
    "Setpoint",
    "SweepFile",
    "config_from_mapping",
    "config_to_mapping",
    "default_config",
    "dump_config_yaml",
    "load_config",
    "load_sweep_config",
]


def _close_matches(word: str, options) -> list[str]:
    """The closest of ``options`` to ``word`` (difflib, imported only for a misspelt key)."""
    import difflib

    return difflib.get_close_matches(word, options, n=1)


#: Contact models a file may name (hybridforce.core.contact.CONTACT_MODELS; hunt-crossley is non-affine).
CONTACT_NAMES = ("kelvin-voigt", "unilateral", "hunt-crossley")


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
class Plant:
    """The arm: its effective mass (N s^2/mm; 1 kg = 0.001). ``None``: the paper's unit mass."""

    mass: float | None = None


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
class Setpoint:
    """Force set-point f_c^d (N, > 0) and optional maximum force f̂_c (N, > f_c_d)."""

    f_c_d: float
    f_c_max: float | None = None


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


# --------------------------------------------------------------------------
# Schema: every key of the input file, what it admits and what it means.
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class _Range:
    """An interval of admissible finite numbers and its name in messages."""

    text: str
    low: float = -math.inf
    high: float = math.inf
    low_open: bool = True
    high_open: bool = True
    integer: bool = False

    def contains(self, x: float) -> bool:
        """Whether the finite number ``x`` lies in the interval."""
        above = x > self.low if self.low_open else x >= self.low
        below = x < self.high if self.high_open else x <= self.high
        return above and below and (not self.integer or x == int(x))


@dataclass(frozen=True)
class _Choice:
    """One of a fixed set of names."""

    options: tuple[str, ...]

    @property
    def text(self) -> str:
        return "one of " + ", ".join(self.options)


_NUMBER = _Range("a number")
_POSITIVE = _Range("a positive number", low=0.0)
_OPEN_UNIT = _Range("a number in (0, 1)", low=0.0, high=1.0)
_HALF_OPEN_UNIT = _Range("a number in [0, 1)", low=0.0, high=1.0, low_open=False)
_CLOSED_UNIT = _Range("a number in [0, 1]", low=0.0, high=1.0, low_open=False, high_open=False)


def _span(low: float, high: float) -> _Range:
    """A supported closed interval [low, high] of a physical key (README, "supported range")."""
    return _Range(f"a number in [{low:g}, {high:g}]", low, high, low_open=False, high_open=False)


# Supported ranges. They keep every product the synthesis and the closed-form
# flow form (k_f k_c, k_p x1_d, (k_d + b_c)^2, ...) far from overflow and
# underflow, and wide enough for foam to steel in mm, s, N.
_STIFFNESS = _span(1e-4, 1e7)  # N/mm: k_c
_DAMPING = _span(1e-6, 1e4)  # N s/mm: b_c
_FORCE = _span(1e-6, 1e6)  # N: f_c_d, f_c_max
_GAIN_P = _span(1e-6, 1e8)  # N/mm: k_p
_GAIN_D = _span(1e-6, 1e6)  # N s/mm: k_d
_GAIN_F = _span(1e-9, 1e9)  # k_f
_BANDWIDTH = _span(1e-3, 1e5)  # rad/s
_POSITION = _span(1e-9, 1e4)  # mm: x1_d
_FACTOR = _span(1e-3, 1e3)  # x1_d_factor
_THRESHOLD = _span(-1e6, 1e6)  # N: gamma1, gamma2
_MATRIX_ENTRY = _span(-1e12, 1e12)  # P_f entries
_MATRIX_TEXT = "a symmetric 2x2 matrix [[a, c], [c, b]]"
_MASS = _span(1e-9, 1e6)  # N s^2/mm (1 kg = 0.001)
_RATE = _span(1.0, 1e7)  # Hz
_DELAY = _span(0.0, 10.0)  # s
_DELAY_SAMPLES = _span(0.0, 1e4)
_CUTOFF = _span(1e-3, 1e7)  # Hz
_COEFFICIENT = _Range("a number in (0, 1]", low=0.0, high=1.0, high_open=False)
_SAMPLES = _Range(
    "an integer in [1, 100000]", 1.0, 1e5, low_open=False, high_open=False, integer=True
)
_BIAS = _span(-1e6, 1e6)  # N
_U_MAX = _span(1e-6, 1e9)  # N
_HC_K = _span(1e-6, 1e9)  # N/mm^n
_HC_N = _span(1.0, 3.0)
_HC_ALPHA = _span(0.0, 1.0)  # s/mm


@dataclass(frozen=True)
class _Key:
    """One key of a section: its admissible values (``None``: the 2x2 P_f) and its doc."""

    name: str
    kind: _Range | None
    doc: str
    required: bool = False


@dataclass(frozen=True)
class _Section:
    """One top-level section of the file and its keys, in the dataclass's field order."""

    name: str
    keys: tuple[_Key, ...]
    required: bool

    @property
    def expected(self) -> str:
        """What the section should be, for messages."""
        required = [k.name for k in self.keys if k.required]
        if not required:
            return "a mapping (every key optional)"
        return "a mapping with " + " and ".join(required)


_SECTIONS: tuple[_Section, ...] = (
    _Section(
        "environment",
        (
            _Key("k_c", _STIFFNESS, "N/mm, contact stiffness, eq. (5)", required=True),
            _Key("b_c", _DAMPING, "N s/mm, contact damping, eq. (5)", required=True),
            _Key("model", _Choice(CONTACT_NAMES), "true surface's contact model (robot)"),
            _Key("k", _HC_K, "N/mm^n, Hunt-Crossley stiffness (default: matched at x1_F)"),
            _Key("n", _HC_N, "Hunt-Crossley exponent (default 1.5)"),
            _Key("alpha", _HC_ALPHA, "s/mm, Hunt-Crossley restitution factor (default 2e-4)"),
        ),
        required=True,
    ),
    _Section(
        "setpoint",
        (
            _Key("f_c_d", _FORCE, "N, desired contact force", required=True),
            _Key("f_c_max", _FORCE, "N, maximum contact force, > f_c_d"),
        ),
        required=True,
    ),
    _Section(
        "controller",
        (
            _Key("k_p", _GAIN_P, "N/mm, position-loop stiffness gain, eq. (6)"),
            _Key("k_d", _GAIN_D, "N s/mm, position-loop damping gain, eq. (6)"),
            _Key("k_f", _GAIN_F, "force-loop gain, eq. (7)"),
            _Key("force_bandwidth", _BANDWIDTH, "rad/s, omega in k_f = omega^2 / k_c"),
            _Key("rho", _OPEN_UNIT, "p2/p1 of P_f, Lemma 5.1"),
            _Key("margin", _HALF_OPEN_UNIT, "P_f such that x2* = (1 - margin) x2*_sup"),
            _Key("x1_d", _POSITION, "mm, position set-point, item c)"),
            _Key("x1_d_factor", _FACTOR, "x1_d = x1_d_factor * x1_d_min, item c)"),
            _Key("gamma1", _THRESHOLD, "N, force -> position threshold, items a)-b)"),
            _Key(
                "gamma1_position",
                _CLOSED_UNIT,
                "gamma1 at this fraction of [gamma1_min, gamma1_max]",
            ),
            _Key("gamma2", _THRESHOLD, "N, position -> force threshold, items d)-e)"),
            _Key(
                "gamma2_position",
                _CLOSED_UNIT,
                "gamma2 at this fraction of [gamma2_min, gamma2_max]",
            ),
            _Key("P_f", None, "Lyapunov matrix [[a, c], [c, b]] of Lemma 5.1"),
            # the switching laws' own keys (hybridforce.core.laws), from the registry
            *(
                _Key(p.name, _span(p.low, p.high), f"{p.unit}, {p.doc} ({law.name} law)")
                for law in LAWS.values()
                for p in law.params
            ),
            _Key("rate", _RATE, "Hz, sampled controller rate (robot; none: continuous)"),
            _Key("delay", _DELAY, "s, from a sample to applying its u (robot)"),
            _Key("delay_samples", _DELAY_SAMPLES, "the delay in samples (robot)"),
        ),
        required=False,
    ),
    _Section("plant", (_Key("mass", _MASS, "N s^2/mm, effective mass (1 kg = 0.001)"),), False),
    _Section(
        "sensor",
        (
            _Key("filter", _Choice(FILTERS), "force filter at the samples"),
            _Key("cutoff", _CUTOFF, "Hz, low-pass cutoff"),
            _Key("coefficient", _COEFFICIENT, "low-pass coefficient, as ROS 2 writes it"),
            _Key("samples", _SAMPLES, "moving-average length"),
            _Key("bias", _BIAS, "N, force-sensor bias"),
        ),
        False,
    ),
    _Section("actuator", (_Key("u_max", _U_MAX, "N, actuator limit |u| <= u_max"),), False),
)
#: Controller keys of the robot model; they go to Config.robot, not to the synthesis.
_ROBOT_CONTROLLER_KEYS = ("rate", "delay", "delay_samples")
#: Controller keys that belong to a switching law; they go to ControllerSpec.law_params.
_LAW_KEYS = frozenset(p.name for law in LAWS.values() for p in law.params)

#: Supported range of every numeric key of the input file, by dotted key (README, "supported").
SUPPORTED_RANGES: dict[str, tuple[float, float]] = {
    f"{section.name}.{key.name}": (key.kind.low, key.kind.high)
    for section in _SECTIONS
    for key in section.keys
    if isinstance(key.kind, _Range)
}
SUPPORTED_RANGES["controller.P_f[i][j]"] = (_MATRIX_ENTRY.low, _MATRIX_ENTRY.high)

# (key given explicitly, the default-valued key it overrides, what both set)
_OVERRIDES: tuple[tuple[str, str, str], ...] = (
    ("k_f", "force_bandwidth", "both set the force gain k_f"),
    ("x1_d", "x1_d_factor", "both set x1_d"),
    ("gamma1", "gamma1_position", "both set gamma1"),
    ("gamma2", "gamma2_position", "both set gamma2"),
)
# Groups of controller keys of which a file may give at most one, and why.
_EXCLUSIVE: tuple[tuple[tuple[str, ...], str], ...] = (
    *(((key, fallback), why) for key, fallback, why in _OVERRIDES),
    (("rho", "margin", "P_f"), "each one chooses P_f"),
    (("delay", "delay_samples"), "both set the delay"),
)
_SYMMETRY_TOL = 1e-12
_HEADER = (
    "hybridforce configuration (Carloni et al., hybrid position/force control).",
    "Units: mm, s, N; mass N s^2/mm. Controller keys left out are synthesised (Section V).",
)


# --------------------------------------------------------------------------
# Public API
# --------------------------------------------------------------------------


def load_config(path: str | os.PathLike[str] | None) -> Config:
    """Read and check a YAML input file.

    Every problem in the file is collected before anything is raised, so one
    run reports them all, each with its 1-based line number where known.

    Parameters
    ----------
    path : str, os.PathLike or None
        The YAML file. ``None`` gives :func:`default_config`, the paper's worked
        example (Section VII).

    Returns
    -------
    Config
        The checked configuration; ``source`` is ``path`` as given and
        ``given`` holds the dotted keys the file set.

    Raises
    ------
    ConfigError
        If the file is missing, unreadable, not UTF-8, not valid YAML or has any
        bad key or value; ``ConfigError.problems`` lists every one of them.

    See Also
    --------
    config_from_mapping : the same checks on an already-parsed mapping.

    Examples
    --------
    >>> cfg = load_config("configs/paper_example.yaml")  # doctest: +SKIP
    >>> cfg.environment.k_c  # doctest: +SKIP
    10.0
    """
    if path is None:
        return default_config()
    source = os.fsdecode(path)
    node, data = _parse_yaml(_read_text(source), source)
    if node is None:
        raise ConfigError(
            Problem(source, "", "a mapping with 'environment' and 'setpoint'", "an empty file")
        )
    problems: list[Problem] = []
    lines = _key_lines(node, source, problems)
    return _check(data, source, lines, problems)


def config_from_mapping(data: Mapping[str, Any], source: str = "<mapping>") -> Config:
    """Check an already-parsed mapping and build a :class:`Config` from it.

    Applies exactly the checks of :func:`load_config`; problems carry no line
    numbers.

    Parameters
    ----------
    data : Mapping
        ``{"environment": {...}, "setpoint": {...}, "controller": {...}}``, the
        shape of the YAML file. Ints are taken as floats; bools are not numbers.
    source : str, optional
        Name used in problems and stored as ``Config.source``.

    Returns
    -------
    Config

    Raises
    ------
    ConfigError
        With every problem found.
    """
    return _check(data, source, {}, [])


def config_to_mapping(cfg: Config, *, only_given: bool = False) -> dict[str, dict[str, Any]]:
    """The inverse of :func:`config_from_mapping`: a plain, YAML-ready mapping.

    Keys whose value is ``None`` are left out, and so is a default-valued key
    that an explicit one overrides (``force_bandwidth`` when ``k_f`` is set,
    ``x1_d_factor`` when ``x1_d`` is, ``gamma1_position``/``gamma2_position``
    when ``gamma1``/``gamma2`` are), so the mapping of a valid config loads
    back to the same values.

    Parameters
    ----------
    cfg : Config
        The configuration to write out.
    only_given : bool, optional
        Keep only the required keys and those in ``cfg.given``, i.e. what the
        file said rather than every default.

    Returns
    -------
    dict
        ``{section: {key: value}}`` with floats, and ``P_f`` as a list of two
        lists. The ``controller`` section is left out when it is empty.
    """
    overridden = {
        fallback for key, fallback, _ in _OVERRIDES if getattr(cfg.controller, key) is not None
    }
    out: dict[str, dict[str, Any]] = {}
    for section in _SECTIONS:
        values = getattr(cfg, section.name)
        body: dict[str, Any] = {}
        for spec in section.keys:
            value = (
                dict(cfg.controller.law_params).get(spec.name)
                if section.name == "controller" and spec.name in _LAW_KEYS
                else getattr(values, spec.name)
            )
            path = f"{section.name}.{spec.name}"
            if path in _RANGE_KEYS and getattr(values, f"{spec.name}_range") is not None:
                value = list(
                    getattr(values, f"{spec.name}_range")
                )  # a box: the range, not its mean
            if value is None or (section.name == "controller" and spec.name in overridden):
                continue
            if only_given and not spec.required and path not in cfg.given:
                continue
            body[spec.name] = [list(row) for row in value] if spec.kind is None else value
        if body or section.required:
            out[section.name] = body
    return out


def dump_config_yaml(cfg_mapping: Mapping[str, Any], header: tuple[str, ...] = _HEADER) -> str:
    """YAML text for a config mapping, with a comment header and unit comments.

    Parameters
    ----------
    cfg_mapping : Mapping
        Typically the output of :func:`config_to_mapping`. Numpy scalars and
        arrays, and tuples, are written as plain numbers and lists.
    header : tuple of str, optional
        Comment lines written first (without the ``#``).

    Returns
    -------
    str
        Text that :func:`load_config` reads back to the same values (floats are
        written with ``repr`` precision).
    """
    docs = {(s.name, k.name): k.doc for s in _SECTIONS for k in s.keys}
    out = [f"# {line}".rstrip() for line in header]
    for section, body in cfg_mapping.items():
        if not isinstance(body, Mapping):
            out.append(f"{section}: {_yaml_flow(body)}")
            continue
        out.append(f"{section}:" + ("" if body else " {}"))
        entries = [
            (f"  {key}: {_yaml_flow(value)}", docs.get((section, key)))
            for key, value in body.items()
        ]
        width = min(max((len(e) for e, _ in entries), default=0), 28)
        out += [f"{entry:<{width}}  # {doc}" if doc else entry for entry, doc in entries]
    return "\n".join(out) + "\n"


# --------------------------------------------------------------------------
# Reading and parsing
# --------------------------------------------------------------------------


MAX_YAML_BYTES = 1 << 20
"""Largest input file read (1 MiB); at most this many bytes plus one are ever read."""
MAX_YAML_NODES = 10_000
"""Most YAML nodes (scalars, lists, mappings) a file may hold, an alias counting at every use."""
_NODES_TEXT = f"at most {MAX_YAML_NODES} YAML values (an alias counts at every use)"


def _read_text(source: str) -> str:
    """The file's text, or a ConfigError saying why it cannot be had.

    At most :data:`MAX_YAML_BYTES` + 1 bytes are read, so a device such as
    ``/dev/zero`` is refused at once; a FIFO without a writer reads as empty.
    """
    if source == "":
        raise ConfigError(Problem("''", "", "a YAML file name", "an empty string"))
    try:
        raw = _read_capped(source, MAX_YAML_BYTES)
    except (FileNotFoundError, NotADirectoryError) as exc:
        raise ConfigError(Problem(source, "", "an existing YAML file", "no such file")) from exc
    except IsADirectoryError as exc:
        raise ConfigError(Problem(source, "", "a YAML file", "a directory")) from exc
    except OSError as exc:
        if Path(source).is_dir():  # Windows reports a directory as PermissionError
            raise ConfigError(Problem(source, "", "a YAML file", "a directory")) from exc
        reason = exc.strerror or type(exc).__name__
        raise ConfigError(
            Problem(source, "", "a readable YAML file", f"a file that cannot be read ({reason})")
        ) from exc
    if len(raw) > MAX_YAML_BYTES:
        raise ConfigError(
            Problem(
                source,
                "",
                f"a YAML file of at most {MAX_YAML_BYTES // (1 << 20)} MiB",
                f"a larger file (more than {MAX_YAML_BYTES} bytes)",
            )
        )
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        found = f"byte 0x{raw[exc.start]:02x}, which is not UTF-8"
        raise ConfigError(Problem(source, "", "a UTF-8 text file", found, line=line)) from exc


def _read_capped(source: str, cap: int) -> bytes:
    """At most ``cap + 1`` bytes of ``source``; a FIFO is opened without waiting for a writer."""
    flags = os.O_RDONLY | getattr(os, "O_BINARY", 0) | getattr(os, "O_NONBLOCK", 0)
    fd = os.open(source, flags)
    try:
        if hasattr(os, "O_NONBLOCK"):
            os.set_blocking(fd, True)
        chunks: list[bytes] = []
        size = 0
        while size <= cap:
            chunk = os.read(fd, min(cap + 1 - size, 1 << 16))
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
        return b"".join(chunks)
    finally:
        os.close(fd)


class _NodeLimit(Exception):
    """The document holds more YAML nodes than :data:`MAX_YAML_NODES`, or an alias to itself."""

    def __init__(self, expected: str, found: str, mark: yaml.Mark):
        super().__init__(found)
        self.expected = expected
        self.found = found
        self.mark = mark


class _BoundedLoader(yaml.SafeLoader):
    """A SafeLoader that stops composing past :data:`MAX_YAML_NODES` nodes.

    A scalar that PyYAML recognises but cannot build (a timestamp 2001-13-01,
    ``!!int abc``) becomes a ConstructorError with its line.
    """

    def __init__(self, stream: str):
        super().__init__(stream)
        self.composed = 0

    def compose_node(self, parent, index):  # noqa: D102 (PyYAML's hook)
        self.composed += 1
        if self.composed > MAX_YAML_NODES:
            raise _NodeLimit(
                _NODES_TEXT, f"more than {MAX_YAML_NODES}", self.peek_event().start_mark
            )
        return super().compose_node(parent, index)

    def construct_object(self, node, deep=False):  # noqa: D102 (PyYAML's hook)
        try:
            return super().construct_object(node, deep=deep)
        except (ValueError, TypeError, OverflowError) as exc:
            value = node.value if isinstance(node, yaml.ScalarNode) else node.tag
            shown = value if len(value) <= 40 else value[:37] + "..."
            raise yaml.constructor.ConstructorError(
                None, None, f"{shown!r}, which cannot be read ({exc})", node.start_mark
            ) from exc


def _check_expansion(root: yaml.Node) -> None:
    """Count the nodes of ``root`` with every alias expanded; refuse past the limit or a cycle.

    The walk stops at :data:`MAX_YAML_NODES` visits, so an alias bomb (nine
    levels of nine aliases) costs no more than a file of that many nodes, and
    nothing is constructed before it passes.
    """

    def children(node: yaml.Node):
        if isinstance(node, yaml.MappingNode):
            for key, value in node.value:
                yield key
                yield value
        elif isinstance(node, yaml.SequenceNode):
            yield from node.value

    count = 1
    on_path = {id(root)}
    stack = [(root, children(root))]
    while stack:
        node, todo = stack[-1]
        child = next(todo, None)
        if child is None:
            stack.pop()
            on_path.discard(id(node))
            continue
        if id(child) in on_path:
            raise _NodeLimit(
                "YAML without recursive aliases",
                "an alias used inside the node it names",
                node.start_mark,  # the alias's parent: an alias keeps no position of its own
            )
        count += 1
        if count > MAX_YAML_NODES:
            found = f"more than {MAX_YAML_NODES} once aliases are expanded"
            raise _NodeLimit(_NODES_TEXT, found, child.start_mark)
        if isinstance(child, (yaml.MappingNode, yaml.SequenceNode)):
            on_path.add(id(child))
            stack.append((child, children(child)))


def _parse_yaml(text: str, source: str) -> tuple[yaml.Node | None, Any]:
    """Compose the YAML node tree (for line numbers), bound it, and construct the data from it."""
    loader = None
    try:
        loader = _BoundedLoader(text)  # the reader checks for unprintable characters here
        node = loader.get_single_node()
        if node is not None:
            _check_expansion(node)
        data = loader.construct_document(node) if node is not None else None
    except _NodeLimit as exc:
        line = exc.mark.line + 1
        raise ConfigError(Problem(source, "", exc.expected, exc.found, line=line)) from None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark is not None else None
        hint = exc.context or ""
        if hint and exc.context_mark is not None and exc.context_mark.line + 1 != line:
            hint += f" on line {exc.context_mark.line + 1}"
        found = (
            (exc.problem or str(exc).splitlines()[0]).removeprefix("but ").removeprefix("found ")
        )
        if "'\\t'" in found:
            hint = "YAML indents with spaces, never tabs"
        raise ConfigError(Problem(source, "", "valid YAML", found, hint, line)) from exc
    except yaml.reader.ReaderError as exc:
        line = text[: exc.position].count("\n") + 1
        column = exc.position - (text.rfind("\n", 0, exc.position) + 1) + 1
        code = exc.character if isinstance(exc.character, int) else ord(exc.character)
        found = f"the unprintable character #x{code:04x} at column {column}"
        raise ConfigError(Problem(source, "", "valid YAML", found, exc.reason, line)) from exc
    except yaml.YAMLError as exc:
        raise ConfigError(Problem(source, "", "valid YAML", str(exc).splitlines()[0])) from exc
    except RecursionError as exc:
        raise ConfigError(Problem(source, "", "valid YAML", "nesting too deep to read")) from exc
    except (ValueError, TypeError, OverflowError) as exc:
        found = f"a value that cannot be read ({exc})"
        raise ConfigError(Problem(source, "", "valid YAML", found)) from exc
    finally:
        if loader is not None:
            loader.dispose()
    return node, data


def _key_lines(root: yaml.Node, source: str, problems: list[Problem]) -> dict[str, int]:
    """Map each dotted key path to its 1-based line; report keys given twice."""
    lines: dict[str, int] = {}

    def walk(node: yaml.Node, prefix: str, on_path: frozenset[int]) -> None:
        if id(node) in on_path:  # a recursive alias
            return
        on_path = on_path | {id(node)}
        if isinstance(node, yaml.MappingNode):
            for key_node, value_node in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge" or not isinstance(
                    key_node, yaml.ScalarNode
                ):
                    continue
                path = f"{prefix}.{key_node.value}" if prefix else key_node.value
                line = key_node.start_mark.line + 1
                if path in lines:
                    for stale in [p for p in lines if p.startswith((f"{path}.", f"{path}["))]:
                        del lines[stale]  # the last one wins: report its own keys only
                    problems.append(
                        Problem(
                            source,
                            path,
                            "each key at most once",
                            f"'{key_node.value}' again",
                            f"first given on line {lines[path]}; the last one would win",
                            line,
                        )
                    )
                lines[path] = line
                walk(value_node, path, on_path)
        elif isinstance(node, yaml.SequenceNode):
            for i, item in enumerate(node.value):
                lines.setdefault(f"{prefix}[{i}]", item.start_mark.line + 1)
                walk(item, f"{prefix}[{i}]", on_path)

    lines[""] = root.start_mark.line + 1
    walk(root, "", frozenset())
    return lines


# --------------------------------------------------------------------------
# Checking
# --------------------------------------------------------------------------


@dataclass
class _Problems:
    """The problems of one input, collected with line numbers where known."""

    source: str
    lines: Mapping[str, int]
    items: list[Problem] = field(default_factory=list)

    def add(
        self, key: str, expected: str, found: str, hint: str = "", *, at: str | None = None
    ) -> None:
        """Record a problem at ``key`` (line looked up at ``at``, default ``key``)."""
        line = self.lines.get(key if at is None else at)
        self.items.append(Problem(self.source, key, expected, found, hint, line))


def _check(data: Any, source: str, lines: Mapping[str, int], problems: list[Problem]) -> Config:
    """Check parsed data against the schema; build the Config or raise every problem."""
    report = _Problems(source, lines, problems)
    if not isinstance(data, Mapping):
        report.add("", "a mapping with 'environment' and 'setpoint'", _describe(data))
        raise ConfigError(_in_file_order(report.items))

    misspelt = _check_unknown(data, "", [s.name for s in _SECTIONS], report)
    values: dict[str, dict[str, Any]] = {}
    raw: dict[str, Any] = {}
    given: set[str] = set()
    for section in _SECTIONS:
        values[section.name] = {}
        if section.name not in data:
            if section.required:
                hint = _missing_hint("section", section.name, misspelt)
                report.add(section.name, section.expected, "nothing", hint)
            continue
        body = {} if data[section.name] is None else data[section.name]
        if not isinstance(body, Mapping):
            report.add(section.name, section.expected, _describe(body))
            continue
        misspelt = _check_unknown(body, section.name, [k.name for k in section.keys], report)
        for spec in section.keys:
            path = f"{section.name}.{spec.name}"
            if spec.name not in body:
                if spec.required:
                    hint = _missing_hint("key", path, misspelt)
                    report.add(path, _expected(spec), "nothing", hint, at=section.name)
                continue
            given.add(path)
            raw[path] = body[spec.name]
            if spec.kind is None:
                value = _check_matrix(raw[path], path, report)
            elif isinstance(spec.kind, _Choice):
                value = _check_choice(raw[path], spec.kind, path, report)
            elif path in _RANGE_KEYS and isinstance(raw[path], (list, tuple)):
                value = _check_range(raw[path], spec.kind, path, report)
                if value is not None:
                    values[section.name][f"{spec.name}_range"] = value
                    value = math.sqrt(value[0] * value[1])  # the nominal surface
            else:
                value = _check_number(raw[path], spec.kind, path, report)
            if value is not None:
                values[section.name][spec.name] = value

    _check_exclusive(given, report)
    f_c_d = values["setpoint"].get("f_c_d")
    f_c_max = values["setpoint"].get("f_c_max")
    if f_c_d is not None and f_c_max is not None and not f_c_max > f_c_d:
        report.add(
            "setpoint.f_c_max",
            f"a number greater than setpoint.f_c_d = {_fmt_number(f_c_d)}",
            _describe(raw["setpoint.f_c_max"]),
        )

    _check_robot(values, given, raw, report)
    if report.items:
        raise ConfigError(_in_file_order(report.items))
    return Config(
        environment=Environment(**values["environment"]),
        setpoint=Setpoint(**values["setpoint"]),
        plant=Plant(**values["plant"]),
        sensor=Sensor(**values["sensor"]),
        actuator=Actuator(**values["actuator"]),
        controller=ControllerSpec(
            **{k: v for k, v in values["controller"].items() if k not in _LAW_KEYS},
            law_params=tuple(
                sorted((k, v) for k, v in values["controller"].items() if k in _LAW_KEYS)
            ),
        ),
        source=source,
        given=frozenset(given),
    )


def _in_file_order(problems: list[Problem]) -> list[Problem]:
    """Problems sorted by line (stable), those without a line last."""
    return sorted(problems, key=lambda p: (p.line is None, p.line or 0))


def _check_unknown(
    body: Mapping[Any, Any], prefix: str, known: list[str], report: _Problems
) -> dict[str, str]:
    """Report every key of ``body`` not in ``known``; return {known key: its look-alike}."""
    where = f"a key of {prefix}" if prefix else "a section name"
    look_alikes: dict[str, str] = {}
    for key in body:
        if isinstance(key, str) and key in known:
            continue
        name = _key_name(key)
        path = f"{prefix}.{name}" if prefix else name
        by_case = [k for k in known if k.lower() == name.lower()]
        close = by_case or _close_matches(name, known)
        if close:
            look_alikes.setdefault(close[0], name)
            hint = f"did you mean '{close[0]}'?"
        else:
            hint = ("the keys are " if prefix else "the sections are ") + ", ".join(known)
        found = repr(key) if isinstance(key, str) else _describe(key)
        report.add(path, where, found, hint)
    return look_alikes


def _missing_hint(what: str, path: str, look_alikes: Mapping[str, str]) -> str:
    """Hint for a missing required section or key, naming a misspelt look-alike if any."""
    hint = f"the {what} is required"
    look_alike = look_alikes.get(path.rpartition(".")[2])
    return f"{hint}; is '{look_alike}' a misspelling?" if look_alike else hint


def _check_exclusive(given: set[str], report: _Problems) -> None:
    """Report each group of controller keys of which more than one is given."""
    for group, why in _EXCLUSIVE:
        paths = [f"controller.{k}" for k in group if f"controller.{k}" in given]
        if len(paths) < 2:
            continue
        paths.sort(key=lambda p: report.lines.get(p, 0))
        found = [f"{p} (line {report.lines[p]})" if p in report.lines else p for p in paths]
        expected = "only one of " + ", ".join(f"controller.{k}" for k in group)
        report.add(paths[-1], expected, ", ".join(found[:-1]) + " and " + found[-1], why)


def _check_robot(
    values: dict[str, dict[str, Any]], given: set[str], raw: dict[str, Any], report: _Problems
) -> None:
    """The robot keys that only make sense together (a filter needs a rate, ...)."""
    sensor = values["sensor"]
    kinds = {
        "lowpass": ("sensor.cutoff", "sensor.coefficient"),
        "moving-average": ("sensor.samples",),
    }
    named = sensor.get("filter")
    params = [p for ks in kinds.values() for p in ks if p in given]
    if named is not None:
        own = kinds.get(named, ())
        for p in params:
            if p not in own:
                report.add(p, f"no {p} with sensor.filter: {named}", _describe(raw[p]))
        if named != "none" and not any(p in given for p in own):
            report.add(
                "sensor.filter",
                f"sensor.filter: {named} with " + " or ".join(own),
                f"sensor.filter: {named} alone",
            )
    else:
        used = [k for k, ks in kinds.items() if any(p in given for p in ks)]
        if len(used) > 1:
            report.add(params[-1], "the keys of one filter", ", ".join(params))
    if "sensor.cutoff" in given and "sensor.coefficient" in given:
        report.add("sensor.coefficient", "only one of sensor.cutoff, sensor.coefficient", "both")
    if "controller.rate" not in given:
        for p in ("controller.delay", "controller.delay_samples", "sensor.bias", *params):
            section, key = p.split(".")
            if p in given and key in values[section]:  # an invalid value is reported already
                report.add(
                    p,
                    "controller.rate as well (it models the sampled controller)",
                    "no controller.rate",
                    "set controller.rate in Hz",
                )
        if named not in (None, "none"):
            report.add("sensor.filter", "controller.rate as well", "no controller.rate")
    model = values["environment"].get("model")
    if "environment.model" in given and model is None:
        return  # a misspelt model is reported already
    if model != "hunt-crossley":
        for key in ("k", "n", "alpha"):
            p = f"environment.{key}"
            if p in given:
                report.add(
                    p,
                    "environment.model: hunt-crossley with it",
                    f"model {model or 'kelvin-voigt'}",
                )


#: Keys that accept a range [lo, hi] as well as a number (a box of surfaces, robust design).
_RANGE_KEYS = frozenset({"environment.k_c", "environment.b_c"})


def _check_range(
    value: Any, kind: _Range, path: str, report: _Problems
) -> tuple[float, float] | None:
    """A range [lo, hi] with lo <= hi, both in ``kind``; else report it and return None."""
    if len(value) != 2:
        report.add(
            path, f"a number or a range [lo, hi] of two numbers ({kind.text})", _describe(value)
        )
        return None
    inner = _Problems(report.source, report.lines, [])
    lo = _check_number(value[0], kind, path, inner)
    hi = _check_number(value[1], kind, path, inner)
    if inner.items:
        report.add(path, f"a range [lo, hi], each end {kind.text}", _yaml_flow(list(value)))
        return None
    if not lo <= hi:
        report.add(path, "a range [lo, hi] with lo <= hi", _yaml_flow(list(value)))
        return None
    return (lo, hi)


def _check_choice(value: Any, kind: _Choice, path: str, report: _Problems) -> str | None:
    """The value if it is one of ``kind.options``; else report it (with a did-you-mean)."""
    if isinstance(value, str) and value in kind.options:
        return value
    hint = ""
    if isinstance(value, str):
        close = _close_matches(value, kind.options)
        hint = f"did you mean {close[0]!r}?" if close else ""
    report.add(path, kind.text, _describe(value), hint)
    return None


def _check_number(value: Any, kind: _Range, path: str, report: _Problems) -> float | None:
    """The value as a float if it is a number in ``kind``; else report it and return None."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        report.add(path, kind.text, _describe(value), _number_hint(value))
        return None
    try:
        x = float(value)
    except OverflowError:
        report.add(path, "a finite number", "an integer too large for a float")
        return None
    if not math.isfinite(x):
        report.add(path, "a finite number", _describe(x))
        return None
    if not kind.contains(x):
        report.add(path, kind.text, _describe(value))
        return None
    return x


def _check_matrix(
    value: Any, path: str, report: _Problems
) -> tuple[tuple[float, float], tuple[float, float]] | None:
    """P_f as a symmetric tuple of tuples, or None after reporting what is wrong."""
    if hasattr(value, "tolist") and not isinstance(value, (str, bytes)):
        value = value.tolist()  # a numpy array passed to config_from_mapping
    if not isinstance(value, (list, tuple)):
        report.add(path, _MATRIX_TEXT, _describe(value))
        return None
    shape = _shape_problem(value)
    if shape:
        report.add(path, _MATRIX_TEXT, shape)
        return None
    entries = [
        [
            _check_number(item, _MATRIX_ENTRY, f"{path}[{i}][{j}]", report)
            for j, item in enumerate(row)
        ]
        for i, row in enumerate(value)
    ]
    if any(x is None for row in entries for x in row):
        return None
    (a, c_upper), (c_lower, b) = entries
    scale = max(1.0, abs(a), abs(b), abs(c_upper), abs(c_lower))
    if abs(c_upper - c_lower) > _SYMMETRY_TOL * scale:
        found = f"P_f[0][1] = {_fmt_number(c_upper)} but P_f[1][0] = {_fmt_number(c_lower)}"
        report.add(path, "a symmetric matrix", found)
        return None
    c = (
        c_upper if c_upper == c_lower else c_upper + 0.5 * (c_lower - c_upper)
    )  # exact when equal; no overflow
    return ((a, c), (c, b))


def _shape_problem(value: list[Any] | tuple[Any, ...]) -> str:
    """Why ``value`` is not two rows of two entries ("" if it is)."""
    if len(value) != 2:
        return f"a list of {len(value)} row{'s' if len(value) != 1 else ''}"
    for i, row in enumerate(value):
        if not isinstance(row, (list, tuple)):
            return f"{_describe(row)} as row {i}"
        if len(row) != 2:
            return f"a row of {len(row)} entr{'ies' if len(row) != 1 else 'y'} (row {i})"
    return ""


def _expected(spec: _Key) -> str:
    """What a key's value should be, for messages."""
    return _MATRIX_TEXT if spec.kind is None else spec.kind.text


# --------------------------------------------------------------------------
# Formatting values for messages and YAML
# --------------------------------------------------------------------------


def _describe(value: Any) -> str:
    """A short, repr-like description of a found value: 'abc' (a string), -2, .nan."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return f"{str(value).lower()} (a boolean)"
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        x = float(value)
        if math.isnan(x):
            return ".nan"
        if math.isinf(x):
            return ".inf" if x > 0 else "-.inf"
        return repr(x)
    if isinstance(value, str):
        shown = value if len(value) <= 40 else value[:37] + "..."
        return f"{shown!r} (a string)"
    if isinstance(value, Mapping):
        return "a mapping"
    if isinstance(value, (list, tuple)):
        return f"a list of {len(value)} item{'s' if len(value) != 1 else ''}"
    return f"{str(value)[:40]!r} (a {type(value).__name__})"


def _number_hint(value: Any) -> str:
    """For a string that reads as a number (YAML 1.1 takes 1e3 as text), how to write it."""
    if not isinstance(value, str):
        return ""
    try:
        x = float(value.strip())
    except ValueError:
        return ""
    if not math.isfinite(x):
        return ""
    return f"YAML reads this as text; write {_yaml_flow(x)} for a number"


def _fmt_number(x: float) -> str:
    """A float in full precision without a trailing '.0': 5.0 -> '5'."""
    text = repr(float(x))
    return text[:-2] if text.endswith(".0") else text


def _key_name(key: Any) -> str:
    """A mapping key as written in YAML, for dotted paths."""
    if key is None or isinstance(key, bool):
        return "null" if key is None else str(key).lower()
    return str(key)


def _yaml_flow(value: Any) -> str:
    """One value in YAML flow style, numbers as PyYAML reads them back."""
    text = yaml.safe_dump(_plain(value), default_flow_style=True, width=math.inf)
    return text.removesuffix("...\n").strip()


def _plain(value: Any) -> Any:
    """Numpy scalars and arrays, and tuples, as the plain types safe_dump writes."""
    if hasattr(value, "tolist") and not isinstance(value, (str, bytes)):
        value = value.tolist()
    if isinstance(value, (list, tuple)):
        return [_plain(item) for item in value]
    if isinstance(value, Mapping):
        return {key: _plain(item) for key, item in value.items()}
    return value


# --------------------------------------------------------------------------
# Sweep files (hforce sweep CONFIG): one 'sweep' section
# --------------------------------------------------------------------------

_SWEEP_NUMBERS: tuple[tuple[str, _Range, str], ...] = (
    ("b_c", _DAMPING, "N s/mm, contact damping of every row"),
    ("f_c_d", _FORCE, "N, desired force of every row"),
    ("k_p", _GAIN_P, "position gain of every row"),
    ("k_d", _GAIN_D, "position damping gain of every row"),
    ("force_bandwidth", _BANDWIDTH, "rad/s, k_f = omega^2/k_c for rows without a paper k_f"),
    ("search_range", _span(1e-6, 1e4), "mm, farthest start tried by the frontier search"),
    ("t_max", _span(1e-6, 1e4), "s, length of each frontier run"),
)
_SWEEP_CHOICES = {"contact": ("kelvin-voigt", "unilateral"), "bounce": ("x1", "force")}
#: Supported range of every number of a sweep file (and of the sweep options), by key.
SWEEP_RANGES: dict[str, tuple[float, float]] = {
    key: (kind.low, kind.high) for key, kind, _doc in _SWEEP_NUMBERS
}


@dataclass(frozen=True)
class SweepFile:
    """A sweep file's ``sweep`` section (every key optional; None: not given).

    Attributes
    ----------
    k_c : tuple of float, str or None
        The stiffnesses (N/mm), or a range ``"A..B"``.
    points : int or None
        With a range, this many log-spaced values instead of the 1-2-5 series.
    b_c, f_c_d, k_p, k_d, force_bandwidth, search_range, t_max : float or None
        The row parameters and the frontier search (units as in README).
    contact, bounce : str or None
        Contact model and bounce definition of the frontier runs.
    """

    k_c: tuple[float, ...] | str | None = None
    points: int | None = None
    b_c: float | None = None
    f_c_d: float | None = None
    k_p: float | None = None
    k_d: float | None = None
    force_bandwidth: float | None = None
    search_range: float | None = None
    t_max: float | None = None
    contact: str | None = None
    bounce: str | None = None

    def __getitem__(self, key: str):
        """``spec["k_c"]``: a given key's value (KeyError when not given)."""
        value = getattr(self, key)
        if value is None:
            raise KeyError(key)
        return list(value) if isinstance(value, tuple) else value

    def override(self, **given) -> SweepFile:
        """The file with the given non-None values (command-line options) in place of its own.

        Parameters
        ----------
        **given
            Field values; None leaves the file's value.

        Returns
        -------
        SweepFile
        """
        return replace(self, **{k: v for k, v in given.items() if v is not None})

    def options(self) -> dict[str, Any]:
        """The keys of ``hybridforce.studies.sweep.SweepOptions`` that are set, as a dict.

        Returns
        -------
        dict
        """
        keys = (
            "b_c",
            "f_c_d",
            "k_p",
            "k_d",
            "force_bandwidth",
            "search_range",
            "t_max",
            "contact",
            "bounce",
        )
        return {k: getattr(self, k) for k in keys if getattr(self, k) is not None}


def load_sweep_config(path: str | os.PathLike[str]) -> SweepFile:
    """Read a sweep file: ``sweep: {k_c: [..] or "A..B", points, b_c, f_c_d, ...}``.

    Parameters
    ----------
    path : str or os.PathLike
        The YAML file.

    Returns
    -------
    SweepFile
        The keys given, numbers as floats, ``k_c`` as a tuple of floats or a
        range string, ``points`` as an int.

    Raises
    ------
    ConfigError
        With every problem found.
    """
    source = os.fsdecode(path)
    node, data = _parse_yaml(_read_text(source), source)
    if node is None:
        raise ConfigError(Problem(source, "", "a mapping with a 'sweep' section", "an empty file"))
    problems: list[Problem] = []
    lines = _key_lines(node, source, problems)
    report = _Problems(source, lines, problems)
    if not isinstance(data, Mapping) or not isinstance(data.get("sweep"), Mapping):
        found = (
            _describe(data.get("sweep"))
            if isinstance(data, Mapping) and "sweep" in data
            else "no 'sweep' section"
        )
        report.add(
            "sweep" if isinstance(data, Mapping) and "sweep" in data else "",
            "a mapping with a 'sweep' section",
            found,
        )
        if isinstance(data, Mapping):
            _check_unknown(data, "", ["sweep"], report)
        raise ConfigError(_in_file_order(report.items))
    _check_unknown(data, "", ["sweep"], report)
    body = data["sweep"]
    known = ["k_c", "points", *[k for k, _, _ in _SWEEP_NUMBERS], *_SWEEP_CHOICES]
    _check_unknown(body, "sweep", known, report)
    out: dict[str, Any] = {}
    for key, kind, _doc in _SWEEP_NUMBERS:
        if key in body:
            v = _check_number(body[key], kind, f"sweep.{key}", report)
            if v is not None:
                out[key] = v
    for key, choices in _SWEEP_CHOICES.items():
        if key in body:
            if body[key] in choices:
                out[key] = body[key]
            else:
                report.add(f"sweep.{key}", "one of " + ", ".join(choices), _describe(body[key]))
    if "points" in body:
        v = body["points"]
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            report.add("sweep.points", "a whole number >= 1", _describe(v))
        else:
            out["points"] = v
    if "k_c" in body:
        v = body["k_c"]
        if isinstance(v, str) and ".." in v:
            out["k_c"] = v
        elif isinstance(v, list) and v:
            ks = [_check_number(x, _STIFFNESS, f"sweep.k_c[{i}]", report) for i, x in enumerate(v)]
            if all(k is not None for k in ks):
                out["k_c"] = ks
        else:
            report.add("sweep.k_c", "a list of positive numbers or a range 'A..B'", _describe(v))
    if report.items:
        raise ConfigError(_in_file_order(report.items))
    if isinstance(out.get("k_c"), list):
        out["k_c"] = tuple(out["k_c"])
    return SweepFile(**out)
