"""The checks: a parsed mapping becomes a :class:`~hybridforce.config.model.Config` or every problem.

Each value is checked against its key in :mod:`hybridforce.config.schema`,
then the keys that only make sense together; every problem is collected
(:class:`Problems`) before anything is raised, so one run reports them all,
in file order, each with its 1-based line number where known. The values
found are described here the way messages show them (:func:`describe`).
"""

from __future__ import annotations

import math
import numbers
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import yaml

from hybridforce.config.model import (
    Actuator,
    Config,
    ControllerSpec,
    Environment,
    MassFrom,
    Plant,
    Practical,
    Sensor,
    Setpoint,
)
from hybridforce.config.schema import (
    DELAY_SAMPLES_LIMIT,
    EXCLUSIVE,
    HC_OMEGA_LIMIT,
    LAW_KEYS,
    MATRIX_ENTRY,
    MATRIX_TEXT,
    RANGE_KEYS,
    SECTIONS,
    Choice,
    Key,
    ModelRef,
    Range,
)
from hybridforce.core import arm
from hybridforce.core.robot import HC_N
from hybridforce.errors import ConfigError, Problem

__all__ = [
    "Problems",
    "check_config",
    "check_number",
    "check_unknown",
    "describe",
    "hunt_crossley_omega",
    "in_file_order",
    "yaml_flow",
]

_SYMMETRY_TOL = 1e-12


def _close_matches(word: str, options) -> list[str]:
    """The closest of ``options`` to ``word`` (difflib, imported only for a misspelt key)."""
    import difflib

    return difflib.get_close_matches(word, options, n=1)


@dataclass
class Problems:
    """The problems of one input, collected with line numbers where known.

    Attributes
    ----------
    source : str
        The file (or ``<mapping>``) the problems are in.
    lines : Mapping
        Dotted key path -> its 1-based line (:func:`hybridforce.config.load.key_lines`).
    items : list of Problem
        The problems so far.
    """

    source: str
    lines: Mapping[str, int]
    items: list[Problem] = field(default_factory=list)

    def add(
        self, key: str, expected: str, found: str, hint: str = "", *, at: str | None = None
    ) -> None:
        """Record a problem at ``key`` (line looked up at ``at``, default ``key``).

        Parameters
        ----------
        key : str
            The dotted key the problem is at.
        expected, found, hint : str
            What the key should be, what it is and what to do.
        at : str, optional
            The key whose line the problem gets (default ``key``).
        """
        line = self.lines.get(key if at is None else at)
        self.items.append(Problem(self.source, key, expected, found, hint, line))


def check_config(
    data: Any, source: str, lines: Mapping[str, int], problems: list[Problem]
) -> Config:
    """Check parsed data against the schema; build the Config or raise every problem.

    Parameters
    ----------
    data : Any
        The parsed file: it should be a mapping of sections.
        Ints are taken as floats; bools are not numbers.
    source : str
        The file's name, for problems and ``Config.source``.
    lines : Mapping
        Dotted key path -> its 1-based line ({} without a file).
    problems : list of Problem
        Problems found already (keys given twice); they are reported too.

    Returns
    -------
    Config

    Raises
    ------
    ConfigError
        With every problem found, in file order.
    """
    report = Problems(source, lines, problems)
    if not isinstance(data, Mapping):
        report.add("", "a mapping with 'environment' and 'setpoint'", describe(data))
        raise ConfigError(in_file_order(report.items))

    misspelt = check_unknown(data, "", [s.name for s in SECTIONS], report)
    values: dict[str, dict[str, Any]] = {}
    raw: dict[str, Any] = {}
    given: set[str] = set()
    for section in SECTIONS:
        values[section.name] = {}
        if section.name not in data:
            if section.required:
                hint = _missing_hint("section", section.name, misspelt)
                report.add(section.name, section.expected, "nothing", hint)
            continue
        body = {} if data[section.name] is None else data[section.name]
        if not isinstance(body, Mapping):
            report.add(section.name, section.expected, describe(body))
            continue
        misspelt = check_unknown(body, section.name, [k.name for k in section.keys], report)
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
            elif isinstance(spec.kind, Choice):
                value = _check_choice(raw[path], spec.kind, path, report)
            elif isinstance(spec.kind, ModelRef):
                value = _check_model_ref(raw[path], spec.kind, path, report)
            elif path in RANGE_KEYS and isinstance(raw[path], (list, tuple)):
                value = _check_range(raw[path], spec.kind, path, report)
                if value is not None:
                    values[section.name][f"{spec.name}_range"] = value
                    value = math.sqrt(value[0] * value[1])  # the nominal surface
            else:
                value = check_number(raw[path], spec.kind, path, report)
            if value is not None:
                values[section.name][spec.name] = value

    _check_exclusive(given, report)
    f_c_d = values["setpoint"].get("f_c_d")
    f_c_max = values["setpoint"].get("f_c_max")
    if f_c_d is not None and f_c_max is not None and not f_c_max > f_c_d:
        report.add(
            "setpoint.f_c_max",
            f"a number greater than setpoint.f_c_d = {_fmt_number(f_c_d)}",
            describe(raw["setpoint.f_c_max"]),
        )

    _check_robot(values, given, raw, report)
    _resolve_mass(values, given, report)
    if not report.items:
        _check_products(values, report)
    if report.items:
        raise ConfigError(in_file_order(report.items))
    return Config(
        environment=Environment(**values["environment"]),
        setpoint=Setpoint(**values["setpoint"]),
        plant=Plant(**values["plant"]),
        sensor=Sensor(**values["sensor"]),
        actuator=Actuator(**values["actuator"]),
        practical=Practical(**values["practical"]),
        controller=ControllerSpec(
            **{k: v for k, v in values["controller"].items() if k not in LAW_KEYS},
            law_params=tuple(
                sorted((k, v) for k, v in values["controller"].items() if k in LAW_KEYS)
            ),
        ),
        source=source,
        given=frozenset(given),
    )


def in_file_order(problems: list[Problem]) -> list[Problem]:
    """Problems sorted by line (stable), those without a line last.

    Parameters
    ----------
    problems : list of Problem

    Returns
    -------
    list of Problem
    """
    return sorted(problems, key=lambda p: (p.line is None, p.line or 0))


def check_unknown(
    body: Mapping[Any, Any], prefix: str, known: list[str], report: Problems
) -> dict[str, str]:
    """Report every key of ``body`` not in ``known``, with a did-you-mean where one is close.

    Parameters
    ----------
    body : Mapping
        A section (or the whole file, with ``prefix`` "").
    prefix : str
        The section's dotted path ("" for the top level).
    known : list of str
        The admitted keys, in the order a hint lists them.
    report : Problems
        Where the problems go.

    Returns
    -------
    dict
        {known key: the unknown key that looks like it}, to name a misspelling
        when the known key is required and missing.
    """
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
        found = repr(key) if isinstance(key, str) else describe(key)
        report.add(path, where, found, hint)
    return look_alikes


def _missing_hint(what: str, path: str, look_alikes: Mapping[str, str]) -> str:
    """Hint for a missing required section or key, naming a misspelt look-alike if any."""
    hint = f"the {what} is required"
    look_alike = look_alikes.get(path.rpartition(".")[2])
    return f"{hint}; is '{look_alike}' a misspelling?" if look_alike else hint


def _check_exclusive(given: set[str], report: Problems) -> None:
    """Report each group of controller keys of which more than one is given."""
    for group, why in EXCLUSIVE:
        paths = [f"controller.{k}" for k in group if f"controller.{k}" in given]
        if len(paths) < 2:
            continue
        paths.sort(key=lambda p: report.lines.get(p, 0))
        found = [f"{p} (line {report.lines[p]})" if p in report.lines else p for p in paths]
        expected = "only one of " + ", ".join(f"controller.{k}" for k in group)
        report.add(paths[-1], expected, ", ".join(found[:-1]) + " and " + found[-1], why)


def _check_robot(
    values: dict[str, dict[str, Any]], given: set[str], raw: dict[str, Any], report: Problems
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
                report.add(p, f"no {p} with sensor.filter: {named}", describe(raw[p]))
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


def _resolve_mass(values: dict[str, dict[str, Any]], given: set[str], report: Problems) -> None:
    """``plant.mass_from`` and ``plant.mass`` exclude each other; the model's Lambda_n sets the mass."""
    ref = values["plant"].get("mass_from")
    if "plant.mass" in given and "plant.mass_from" in given:
        lines = report.lines
        found = " and ".join(
            f"{p} (line {lines[p]})" if p in lines else p for p in ("plant.mass", "plant.mass_from")
        )
        report.add(
            "plant.mass_from",
            "only one of plant.mass, plant.mass_from",
            found,
            "both set the mass",
        )
        values["plant"].pop("mass_from", None)
        return
    if ref is not None:
        values["plant"]["mass"] = ref.effective_mass / 1000.0


def _check_model_ref(value: Any, kind: ModelRef, path: str, report: Problems) -> MassFrom | None:
    """``plant.mass_from``: the model read, the site found, Lambda_n at the pose; else report it."""
    if not isinstance(value, Mapping):
        report.add(path, kind.text, describe(value))
        return None
    n_before = len(report.items)
    check_unknown(value, path, list(kind.keys), report)
    for key in kind.required:
        if key not in value:
            report.add(f"{path}.{key}", f"{path}.{key}", "nothing", "the key is required", at=path)
    if len(report.items) > n_before:
        return None
    model, site, pose = value["model"], value.get("site", "tool"), value["pose"]
    if not isinstance(model, str) or not model:
        report.add(f"{path}.model", "an MJCF file name", describe(model))
        return None
    if not isinstance(site, str) or not site:
        report.add(f"{path}.site", "a site's name", describe(site))
        return None
    if not isinstance(pose, (list, tuple)) or not pose:
        report.add(f"{path}.pose", "a list of joint angles (rad)", describe(pose))
        return None
    angles = [check_number(x, _ANGLE, f"{path}.pose[{i}]", report) for i, x in enumerate(pose)]
    if any(a is None for a in angles):
        return None
    base = os.path.dirname(os.path.abspath(report.source)) if report.source[:1] != "<" else ""
    full = os.path.abspath(os.path.join(base, model) if base else model)
    try:
        arm.require_mujoco()
    except arm.MujocoMissing:
        report.add(
            path, "MuJoCo installed (it reads the model)", "no module mujoco", arm.INSTALL_HINT
        )
        return None
    if not os.path.isfile(full):
        report.add(f"{path}.model", "an existing MJCF file", f"{model!r} (no such file: {full})")
        return None
    try:
        m = arm.load_model(full)
    except (ValueError, OSError) as exc:
        report.add(f"{path}.model", "an MJCF model MuJoCo reads", f"{model!r}: {exc}")
        return None
    if len(angles) != m.nq:
        report.add(
            f"{path}.pose",
            f"a list of {m.nq} joint angles (rad), one per coordinate of {model}",
            describe(pose),
        )
        return None
    try:
        arm.site_id(m, site)
    except KeyError as exc:
        report.add(f"{path}.site", f"a site of {model} ({exc.args[0]})", describe(site))
        return None
    lam = arm.effective_mass(m, angles, site)
    if not (math.isfinite(lam) and lam > 0.0) or not _MASS_KG.contains(lam):
        report.add(
            f"{path}.pose",
            "a pose where the site moves along the normal (finite effective mass in "
            f"[{_MASS_KG.low:g}, {_MASS_KG.high:g}] kg)",
            f"Lambda_n = {lam!r} kg",
        )
        return None
    return MassFrom(model, full, site, tuple(float(a) for a in angles), float(lam))


#: An angle of a pose (rad).
_ANGLE = Range("a number in [-1e3, 1e3] (rad)", -1e3, 1e3, low_open=False, high_open=False)
#: plant.mass's supported range, in kg.
_MASS_KG = Range("", 1e-6, 1e9, low_open=False, high_open=False)


def _check_products(values: dict[str, dict[str, Any]], report: Problems) -> None:
    """The products of keys that bound the work of a run (each key valid on its own).

    controller.delay x controller.rate is the length of the delay line, in
    samples; a Hunt-Crossley contact's frequency sqrt(k'/m) sets the RK4
    sub-steps of every sample (docs/reliability.md).
    """
    ctrl = values["controller"]
    rate, delay = ctrl.get("rate"), ctrl.get("delay")
    if rate is not None and delay is not None and delay * rate > DELAY_SAMPLES_LIMIT:
        report.add(
            "controller.delay",
            f"controller.delay x controller.rate at most {DELAY_SAMPLES_LIMIT:g} samples "
            "(the delay line holds them)",
            f"{delay:g} s x {rate:g} Hz = {delay * rate:.4g} samples",
            "lower the delay or the rate",
        )
    env = values["environment"]
    if env.get("model") == "hunt-crossley":
        omega = hunt_crossley_omega(values)
        if omega > HC_OMEGA_LIMIT:
            mass = values["plant"].get("mass", 1.0)
            key = "environment.k" if "k" in env else "environment.k_c"
            report.add(
                key,
                f"a Hunt-Crossley contact frequency sqrt(k'/plant.mass) at most "
                f"{HC_OMEGA_LIMIT:g} rad/s (the robot loop resolves it on RK4 sub-steps)",
                f"{omega:.4g} rad/s (k' = {omega * omega * mass:.4g} N/mm at the run's force "
                f"scale, plant.mass = {mass:g})",
                "a softer k or a larger plant.mass",
            )


def hunt_crossley_omega(values: Mapping[str, Mapping[str, Any]]) -> float:
    """The frequency sqrt(k'/m) (rad/s) of a Hunt-Crossley contact at the run's force scale.

    k' = n k^(1/n) F^((n-1)/n) is the stiffness of k x1^n where its force is
    F = max(3 f_c_d, f_c_max); k defaults to k_c x1_F^(1-n), x1_F = f_c_d/k_c.

    Parameters
    ----------
    values : Mapping
        The checked values, by section and key (environment, setpoint, plant).

    Returns
    -------
    float
    """
    env, setpoint = values["environment"], values["setpoint"]
    k_c, f_c_d = env["k_c"], setpoint["f_c_d"]
    n = env.get("n", HC_N)
    k = env.get("k")
    if k is None:
        k = k_c * (f_c_d / k_c) ** (1.0 - n)
    force = max(3.0 * f_c_d, setpoint.get("f_c_max") or 0.0)
    stiffness = n * math.exp(math.log(k) / n + math.log(force) * (n - 1.0) / n)
    return math.sqrt(stiffness / values["plant"].get("mass", 1.0))


def _check_range(
    value: Any, kind: Range, path: str, report: Problems
) -> tuple[float, float] | None:
    """A range [lo, hi] with lo <= hi, both in ``kind``; else report it and return None."""
    if len(value) != 2:
        report.add(
            path, f"a number or a range [lo, hi] of two numbers ({kind.text})", describe(value)
        )
        return None
    inner = Problems(report.source, report.lines, [])
    lo = check_number(value[0], kind, path, inner)
    hi = check_number(value[1], kind, path, inner)
    if inner.items:
        report.add(path, f"a range [lo, hi], each end {kind.text}", yaml_flow(list(value)))
        return None
    if not lo <= hi:
        report.add(path, "a range [lo, hi] with lo <= hi", yaml_flow(list(value)))
        return None
    return (lo, hi)


def _check_choice(value: Any, kind: Choice, path: str, report: Problems) -> str | None:
    """The value if it is one of ``kind.options``; else report it (with a did-you-mean)."""
    if isinstance(value, str) and value in kind.options:
        return value
    hint = ""
    if isinstance(value, str):
        close = _close_matches(value, kind.options)
        hint = f"did you mean {close[0]!r}?" if close else ""
    report.add(path, kind.text, describe(value), hint)
    return None


def check_number(value: Any, kind: Range, path: str, report: Problems) -> float | None:
    """The value as a float if it is a number in ``kind``; else report it and return None.

    Parameters
    ----------
    value : Any
        The value found.
    kind : Range
        Its admissible numbers.
    path : str
        Its dotted key, for the problem.
    report : Problems
        Where a problem goes.

    Returns
    -------
    float or None
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        report.add(path, kind.text, describe(value), _number_hint(value))
        return None
    try:
        x = float(value)
    except OverflowError:
        report.add(path, "a finite number", "an integer too large for a float")
        return None
    if not math.isfinite(x):
        report.add(path, "a finite number", describe(x))
        return None
    if not kind.contains(x):
        report.add(path, kind.text, describe(value))
        return None
    return x


def _check_matrix(
    value: Any, path: str, report: Problems
) -> tuple[tuple[float, float], tuple[float, float]] | None:
    """P_f as a symmetric tuple of tuples, or None after reporting what is wrong."""
    if hasattr(value, "tolist") and not isinstance(value, (str, bytes)):
        value = value.tolist()  # a numpy array passed to config_from_mapping
    if not isinstance(value, (list, tuple)):
        report.add(path, MATRIX_TEXT, describe(value))
        return None
    shape = _shape_problem(value)
    if shape:
        report.add(path, MATRIX_TEXT, shape)
        return None
    entries = [
        [
            check_number(item, MATRIX_ENTRY, f"{path}[{i}][{j}]", report)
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
            return f"{describe(row)} as row {i}"
        if len(row) != 2:
            return f"a row of {len(row)} entr{'ies' if len(row) != 1 else 'y'} (row {i})"
    return ""


def _expected(spec: Key) -> str:
    """What a key's value should be, for messages."""
    return MATRIX_TEXT if spec.kind is None else spec.kind.text


# --------------------------------------------------------------------------
# Formatting values for messages and YAML
# --------------------------------------------------------------------------


def describe(value: Any) -> str:
    """A short, repr-like description of a found value: 'abc' (a string), -2, .nan.

    Parameters
    ----------
    value : Any

    Returns
    -------
    str
    """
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
    return f"YAML reads this as text; write {yaml_flow(x)} for a number"


def _fmt_number(x: float) -> str:
    """A float in full precision without a trailing '.0': 5.0 -> '5'."""
    text = repr(float(x))
    return text[:-2] if text.endswith(".0") else text


def _key_name(key: Any) -> str:
    """A mapping key as written in YAML, for dotted paths."""
    if key is None or isinstance(key, bool):
        return "null" if key is None else str(key).lower()
    return str(key)


def yaml_flow(value: Any) -> str:
    """One value in YAML flow style, numbers as PyYAML reads them back.

    Parameters
    ----------
    value : Any
        Numpy scalars and arrays, and tuples, are written as plain numbers and lists.

    Returns
    -------
    str
    """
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
