"""Sweep files (``hforce sweep CONFIG``): one ``sweep`` section, every key optional.

The keys and their ranges are :data:`hybridforce.config.schema.SWEEP_SECTION`;
the file is read as an input file is (:func:`hybridforce.config.load.read_yaml`),
and its problems are reported the same way.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

from hybridforce.config.checks import (
    Problems,
    check_number,
    check_unknown,
    describe,
    in_file_order,
)
from hybridforce.config.load import key_lines, read_yaml
from hybridforce.config.schema import (
    SWEEP_CHOICES,
    SWEEP_K_C,
    SWEEP_NUMBERS,
    SWEEP_POINTS,
    SWEEP_ROWS,
    SWEEP_SECTION,
)
from hybridforce.errors import ConfigError, Problem

__all__ = ["SweepFile", "load_sweep_config"]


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
        The row parameters and the frontier search (units as in docs/configuration.md).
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


def load_sweep_config(path: str | os.PathLike[str], raw: bytes | None = None) -> SweepFile:
    """Read a sweep file: ``sweep: {k_c: [..] or "A..B", points, b_c, f_c_d, ...}``.

    Parameters
    ----------
    path : str or os.PathLike
        The YAML file.
    raw : bytes, optional
        Its bytes, already read (:func:`hybridforce.config.load.read_bytes`):
        parsed instead of reading ``path`` again.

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
    node, data = read_yaml(source, raw)
    if node is None:
        raise ConfigError(Problem(source, "", "a mapping with a 'sweep' section", "an empty file"))
    problems: list[Problem] = []
    lines = key_lines(node, source, problems)
    report = Problems(source, lines, problems)
    if not isinstance(data, Mapping) or not isinstance(data.get("sweep"), Mapping):
        found = (
            describe(data.get("sweep"))
            if isinstance(data, Mapping) and "sweep" in data
            else "no 'sweep' section"
        )
        report.add(
            "sweep" if isinstance(data, Mapping) and "sweep" in data else "",
            "a mapping with a 'sweep' section",
            found,
        )
        if isinstance(data, Mapping):
            check_unknown(data, "", ["sweep"], report)
        raise ConfigError(in_file_order(report.items))
    check_unknown(data, "", ["sweep"], report)
    body = data["sweep"]
    check_unknown(body, "sweep", [k.name for k in SWEEP_SECTION.keys], report)
    out: dict[str, Any] = {}
    for spec in SWEEP_NUMBERS:
        if spec.name in body:
            v = check_number(body[spec.name], spec.kind, f"sweep.{spec.name}", report)
            if v is not None:
                out[spec.name] = v
    for spec in SWEEP_CHOICES:
        if spec.name in body:
            if body[spec.name] in spec.kind.options:
                out[spec.name] = body[spec.name]
            else:
                report.add(f"sweep.{spec.name}", spec.kind.text, describe(body[spec.name]))
    if "points" in body:
        v = body["points"]
        if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= SWEEP_ROWS:
            report.add("sweep.points", SWEEP_POINTS.kind.text, describe(v))
        else:
            out["points"] = v
    if "k_c" in body:
        v = body["k_c"]
        if isinstance(v, str) and ".." in v:
            out["k_c"] = v
        elif isinstance(v, list) and len(v) > SWEEP_ROWS:
            report.add(
                "sweep.k_c",
                f"a list of at most {SWEEP_ROWS} stiffnesses (a row is a design and its "
                "frontier searches)",
                describe(v),
            )
        elif isinstance(v, list) and v:
            ks = [
                check_number(x, SWEEP_K_C.kind, f"sweep.k_c[{i}]", report) for i, x in enumerate(v)
            ]
            if all(k is not None for k in ks):
                out["k_c"] = ks
        else:
            report.add("sweep.k_c", "a list of positive numbers or a range 'A..B'", describe(v))
    if report.items:
        raise ConfigError(in_file_order(report.items))
    if isinstance(out.get("k_c"), list):
        out["k_c"] = tuple(out["k_c"])
    return SweepFile(**out)
