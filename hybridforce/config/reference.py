"""The configuration reference, docs/configuration.md, generated from the schema.

Every key's row (dotted name, unit, default, admissible values, meaning) is
read from :mod:`hybridforce.config.schema`, and each default the schema does
not state from the dataclasses of :mod:`hybridforce.config.model`; the prose
around the tables is kept here. Regenerate the file with::

    python -m hybridforce.config.reference > docs/configuration.md

tests/test_config_reference.py fails when the file is not what this prints.
"""

from __future__ import annotations

import dataclasses
import math
import sys

from hybridforce.config.model import (
    Actuator,
    ControllerSpec,
    Environment,
    Plant,
    Sensor,
    Setpoint,
)
from hybridforce.config.schema import (
    EXCLUSIVE,
    MATRIX_ENTRY,
    RANGE_KEYS,
    SECTIONS,
    SWEEP_K_C,
    SWEEP_SECTION,
    Choice,
    Key,
    ModelRef,
    Range,
    Section,
)

__all__ = ["COMMAND", "reference_markdown"]

#: The command that regenerates docs/configuration.md.
COMMAND = "python -m hybridforce.config.reference > docs/configuration.md"

_PREAMBLE = """\
# Configuration reference

<!-- Generated from hybridforce/config/schema.py by
     python -m hybridforce.config.reference > docs/configuration.md
     Edit the schema (or the prose in hybridforce/config/reference.py), not this file. -->

An input file is YAML: a mapping of sections, each a mapping of keys. Two
sections are required, `environment` (the surface) and `setpoint` (the
force); `controller` holds the controller's keys, and `plant`, `sensor` and
`actuator` describe the robot around the paper's loop (docs/robot.md). Every
key of those four sections is optional: leave them all out and every command
runs the paper's loop. An unknown section or key is bad input.

Units are the paper's: mm, s, N, and mass in N s²/mm (1 kg = 0.001 N s²/mm,
since an acceleration in mm/s² times the mass is a force in N; the paper's
plant is the unit mass 1, the default). Minimal file:

```yaml
environment:
  k_c: 10.0   # N/mm, stiffness
  b_c: 0.3    # N s/mm, damping
setpoint:
  f_c_d: 5.0  # N, desired contact force
```

YAML reads `1e-3` as text (PyYAML wants a dot): write `0.001` or `1.0e-3`;
the tool says so when it happens.

The "admissible" column is the supported range, enforced when the file is
read (`hybridforce.config.SUPPORTED_RANGES`): a value outside it is bad input
(exit 2), so no product of gains (k_f k_c, k_p x1_d, (k_d + b_c)², …) can
overflow or underflow in the synthesis or the closed-form flow. Values you
give are verified, never clamped or replaced: a `gamma1` above γ1_max, or a
`P_f` that is not a Lyapunov matrix for k_f, is an infeasible design (exit 1),
not an input error.
"""

_BOX = """\
## A box of surfaces

`environment.k_c` and `environment.b_c` may each be a range `[lo, hi]`
(lo ≤ hi) instead of a number, e.g. `k_c: [5.0, 50.0]`. The file then
describes a box of surfaces, and the nominal surface is the range's geometric
mean √(lo · hi). `hforce design` synthesises one controller (k_p, k_d, k_f,
x1_d, γ1, γ2) for every surface of the box, each surface keeping a P_f of
eq. (10) of its own, and checks it on an N × N geometric grid of surfaces,
corners included; k_f is m ω²/k_c at the nominal surface unless given. The
other commands take the box's nominal surface and say so.
"""

_BAD_INPUT = """\
## Bad input

Bad input (missing file, empty file, not a mapping, YAML syntax error, unknown
or missing key, wrong type, NaN/inf, a value outside its range, f_c_d ≥
f_c_max, conflicting keys) exits 2 with one line per problem, naming the file,
the line, the key, what was expected and what was found, and a "did you mean"
for a misspelt key. Every problem of a file is reported at once. A file is
read only up to 1 MiB and 10000 YAML values (an alias counts at every use).
"""

_TOGETHER_TAIL = """\
- The keys that model the sampled controller need `controller.rate`:
  `controller.delay`, `controller.delay_samples`, `sensor.filter` (other than
  `none`), `sensor.cutoff`, `sensor.coefficient`, `sensor.samples` and
  `sensor.bias`. `plant.mass`, `actuator.u_max` and `environment.model` also
  work on the continuous controller.
- `sensor.filter: lowpass` takes `sensor.cutoff` or `sensor.coefficient`,
  `sensor.filter: moving-average` takes `sensor.samples`; the keys of one
  filter only.
- `environment.k`, `environment.n` and `environment.alpha` need
  `environment.model: hunt-crossley`.
- `setpoint.f_c_max` must be greater than `setpoint.f_c_d`.
"""

#: The dataclass of each section, whose field defaults the reference states.
_DATACLASSES = {
    "environment": Environment,
    "setpoint": Setpoint,
    "controller": ControllerSpec,
    "plant": Plant,
    "sensor": Sensor,
    "actuator": Actuator,
}


def _number(x: float) -> str:
    """A number as the reference writes it: 1e-4, 1e7, 0.5, -1e6, 2e-4."""
    if x != 0 and (abs(x) >= 1e3 or abs(x) <= 1e-3):
        mantissa, _, exponent = f"{x:e}".partition("e")
        return f"{mantissa.rstrip('0').rstrip('.')}e{int(exponent)}"
    return f"{x:g}"


def _admissible(kind: Range | Choice | ModelRef | None) -> str:
    """A key's admissible values, for the reference."""
    if kind is None:
        return "symmetric 2×2 `[[a, c], [c, b]]`, entries in " + _admissible(MATRIX_ENTRY)
    if isinstance(kind, Choice):
        return ", ".join(f"`{option}`" for option in kind.options)
    if isinstance(kind, ModelRef):
        return "mapping with " + ", ".join(f"`{k}`" for k in kind.keys)
    if not (math.isfinite(kind.low) and math.isfinite(kind.high)):
        return kind.text
    interval = (
        ("(" if kind.low_open else "[")
        + f"{_number(kind.low)}, {_number(kind.high)}"
        + (")" if kind.high_open else "]")
    )
    return f"integer in {interval}" if kind.integer else interval


def _default(section: Section, key: Key) -> str:
    """A key's default, for the reference: the schema's text, else the dataclass's."""
    if key.required:
        return "required"
    if isinstance(key.default, float):
        return _number(key.default)
    if key.default:
        return key.default
    fields = {f.name: f for f in dataclasses.fields(_DATACLASSES[section.name])}
    value = fields[key.name].default if key.name in fields else None
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        raise ValueError(f"{section.name}.{key.name}: the schema gives no default text")
    return _number(value)


def _cell(text: str) -> str:
    """Text for a Markdown table cell."""
    return text.replace("|", "\\|")


def _table(section: Section, defaults) -> list[str]:
    """The Markdown table of one section's keys."""
    out = [
        "| key | unit | default | admissible | meaning |",
        "|---|---|---|---|---|",
    ]
    for key in section.keys:
        path = f"{section.name}.{key.name}"
        admissible = _admissible(key.kind)
        if path in RANGE_KEYS:
            admissible += ", or a range `[lo, hi]`"
        if key is SWEEP_K_C:
            admissible = f'a list, each in {admissible}, or `"A..B"`'
        meaning = key.meaning or key.doc.removeprefix(f"{key.unit}, " if key.unit else "")
        cells = (f"`{path}`", key.unit or "–", defaults(section, key), admissible, meaning)
        out.append("| " + " | ".join(_cell(c) for c in cells) + " |")
    return out


def reference_markdown() -> str:
    """docs/configuration.md: the preamble and, for every section, a table of its keys.

    Each key's row gives its dotted name, unit, default, admissible range or
    choices and meaning, read from :data:`hybridforce.config.schema.SECTIONS`
    and :data:`~hybridforce.config.schema.SWEEP_SECTION`.

    Returns
    -------
    str
        Markdown text, ending in a newline.
    """
    out = [_PREAMBLE]
    for section in SECTIONS:
        status = "required" if section.required else "optional"
        out += [f"## `{section.name}` ({status})", "", section.doc, ""]
        out += [*_table(section, _default), ""]
    out += ["## Keys that go together", ""]
    for group, why in EXCLUSIVE:
        names = ", ".join(f"`controller.{k}`" for k in group)
        out.append(f"- At most one of {names}: {why}.")
    out += [_TOGETHER_TAIL, _BOX, _BAD_INPUT]
    out += ["## Sweep files", "", SWEEP_SECTION.doc, ""]
    out += [*_table(SWEEP_SECTION, lambda _section, key: str(key.default)), ""]
    return "\n".join(out).rstrip("\n") + "\n"


if __name__ == "__main__":
    sys.stdout.write(reference_markdown())
