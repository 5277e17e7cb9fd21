"""The options and arguments the commands share, each declared once, and the checks of their values.

An option that is the same in every command is an ``Annotated`` type (its
default is the parameter's: ``json_: Json = False``); one whose help or
default differs from command to command is a factory that returns the
``typer.Option`` (``t_max: float = t_max(10.0, "...")``). Values are checked
where they enter: the callbacks and parsers below turn a bad value into
typer's usage error (exit 2); :func:`in_range` and :func:`check_noise` check
values the body reads, with the same message style.
"""

from __future__ import annotations

import math
import os
import re
from enum import Enum
from pathlib import Path
from typing import Annotated

import typer

from hybridforce.cli.budget import JOBS_LIMIT, RATE_LIMIT, T_MAX_LIMIT, X_LIMIT
from hybridforce.cli.console import fail, num
from hybridforce.core.contact import CONTACT_MODELS
from hybridforce.core.laws import LAWS

__all__ = [
    "CONTACT_HELP",
    "DEFAULT_MAX_MEMORY",
    "LAW_HELP",
    "SURFACE_HELP",
    "BasinLaw",
    "Config",
    "Contact",
    "Json",
    "Law",
    "MaxMemory",
    "Scheduler",
    "check_noise",
    "check_rate",
    "check_t_max",
    "contact",
    "csv",
    "in_path",
    "in_range",
    "input_file",
    "jobs",
    "law",
    "markdown",
    "method",
    "non_negative",
    "out_path",
    "output",
    "parse_memory",
    "parse_x0",
    "plot",
    "q0",
    "rate",
    "seed",
    "parse_surface",
    "sigma_x",
    "surface",
    "t_max",
    "whole",
    "x0",
]

# Choices come from the registries: a law or a contact model added there appears here.
Law = Enum("Law", {name: name for name in LAWS}, type=str)
Contact = Enum("Contact", {name: name for name in CONTACT_MODELS}, type=str)
BasinLaw = Enum("BasinLaw", {**{name: name for name in LAWS}, "both": "both"}, type=str)
LAW_HELP = "; ".join(f"{name}: {cls.summary}" for name, cls in LAWS.items())
CONTACT_HELP = "; ".join(f"{name}: {cls.summary}" for name, cls in CONTACT_MODELS.items())


# ---------------------------------------------------------------------------
# checks of values: callbacks and parsers (a bad value is typer's usage error, exit 2)


def _finite(v: float) -> bool:
    return v == v and abs(v) != float("inf")


def check_t_max(value: float) -> float:
    """--t-max: a positive time of at most T_MAX_LIMIT seconds."""
    if not (_finite(value) and 0 < value <= T_MAX_LIMIT):
        raise typer.BadParameter(
            f"expected a positive time of at most {num(T_MAX_LIMIT)} s, found {num(value)}"
        )
    return value


def check_rate(value: float | None) -> float | None:
    """--rate: a positive rate of at most RATE_LIMIT Hz (None: not given)."""
    if value is not None and not (_finite(value) and 0 < value <= RATE_LIMIT):
        raise typer.BadParameter(
            f"expected a positive rate of at most {num(RATE_LIMIT)} Hz, found {num(value)}"
        )
    return value


def whole(low: int, high: int | None = None):
    """A callback for an integer option in [low, high] (or >= low)."""

    def check(value: int) -> int:
        if value < low or (high is not None and value > high):
            expected = f"in [{low}, {high}]" if high is not None else f">= {low}"
            raise typer.BadParameter(f"expected a whole number {expected}, found {value}")
        return value

    return check


def non_negative(value: float | None) -> float | None:
    """A finite number >= 0 (None: not given)."""
    if value is not None and not (_finite(value) and value >= 0):
        raise typer.BadParameter(f"expected a finite number >= 0, found {num(value)}")
    return value


_SIZE_UNITS = {"": 1, "b": 1, "k": 1 << 10, "m": 1 << 20, "g": 1 << 30, "t": 1 << 40}


def parse_memory(value: str | int) -> int:
    """``--max-memory``: 2GiB, 512M, 4e9 (bytes); K, M, G, T are powers of 1024."""
    if isinstance(value, int):
        return value
    m = re.fullmatch(r"\s*(\d+(?:\.\d*)?(?:[eE][+-]?\d+)?)\s*([kKmMgGtT]?)(?:i?[bB])?\s*", value)
    size = float(m[1]) * _SIZE_UNITS[m[2].lower()] if m else math.nan
    if not (_finite(size) and size >= 1 << 20):
        raise typer.BadParameter(
            f"expected a size of at least 1 MiB such as 2GiB, 512M or 4e9 (bytes), found {value!r}"
        )
    return int(size)


def parse_x0(value: str | None) -> tuple[float, float] | None:
    """--x0 X1,X2: two finite numbers of at most X_LIMIT (mm, mm/s)."""
    if value is None:
        return None
    parts = value.split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        x = (float(parts[0]), float(parts[1]))
    except ValueError:
        raise typer.BadParameter(
            f"expected two numbers X1,X2 (mm, mm/s), found {value!r}"
        ) from None
    if not all(map(_finite, x)):
        raise typer.BadParameter(f"expected finite numbers, found {value!r}")
    if not all(abs(v) <= X_LIMIT for v in x):
        raise typer.BadParameter(
            f"expected |X1| and |X2| of at most {num(X_LIMIT)} (mm, mm/s), found {value!r}"
        )
    return x


def parse_surface(value: str | None) -> str | tuple[float, float] | None:
    """--surface K_C,B_C or worst: two positive finite numbers (N/mm, N s/mm), or ``worst``.

    A bad value is exit 2 and one line naming the option (the body calls this
    first, as :func:`in_range`).
    """
    if value is None or value == "worst":
        return value
    parts = value.split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        s = (float(parts[0]), float(parts[1]))
    except ValueError:
        raise fail(
            "hforce: error: --surface: expected 'worst' or two numbers K_C,B_C (N/mm, N s/mm), "
            f"found {value!r}"
        ) from None
    if not all(map(_finite, s)):
        raise fail(f"hforce: error: --surface: expected finite numbers K_C,B_C, found {value!r}")
    if not all(v > 0 for v in s):
        raise fail(f"hforce: error: --surface: expected positive numbers K_C,B_C, found {value!r}")
    return s


def _path(value: str) -> Path:
    """A file name from the command line; an empty one is refused (Path('') would be '.')."""
    if value == "":
        raise typer.BadParameter("expected a file name, found an empty string")
    return Path(value)


def in_path(value: str) -> Path:
    """An input file name; ``-`` is stdin (``generate | hforce design -``)."""
    return Path("/dev/stdin") if value == "-" else _path(value)


def out_path(value: str) -> Path:
    """An output file name; ``-`` is stdout, with stdout's rules (:func:`files.check_outputs`)."""
    if value == "-":
        return Path("/dev/stdout")
    if value.endswith("/") or value.endswith(os.sep):  # a directory was meant: say so
        raise typer.BadParameter(
            f"expected a file name, found {value!r}, a directory (ends in '/')"
        )
    return _path(value)


# checks of values the body reads (exit 2, one line naming the option)


def in_range(value: float, bounds: tuple[float, float], flag: str, unit: str = "") -> float:
    """``value`` if it lies in the closed interval ``bounds``; else exit 2 naming ``flag``."""
    low, high = bounds
    if not (_finite(value) and low <= value <= high):
        raise fail(
            f"hforce: error: {flag}: expected a number in [{num(low)}, {num(high)}]{unit}, "
            f"found {num(value)}"
        )
    return value


def check_noise(sigmas, sigma_x, rate, runs) -> None:
    """--sigma, --sigma-x, --rate and --runs of a noisy sampled run (simulate, noise)."""
    for s in sigmas:
        if not (_finite(s) and s >= 0):
            raise fail(f"hforce: error: --sigma: expected numbers >= 0, found {s}")
    if not (_finite(sigma_x) and sigma_x >= 0):
        raise fail(f"hforce: error: --sigma-x: expected a number >= 0, found {sigma_x}")
    if not (_finite(rate) and rate > 0):
        raise fail(f"hforce: error: --rate: expected a positive rate in Hz, found {rate}")
    if runs < 1:
        raise fail(f"hforce: error: --runs: expected a whole number >= 1, found {runs}")


# ---------------------------------------------------------------------------
# the same in every command: Annotated types


Config = Annotated[
    Path | None,
    typer.Argument(
        help="YAML file (environment, or a design from 'hforce design -o'); - reads stdin. Default: the paper's worked example.",
        show_default=False,
        parser=in_path,
        metavar="CONFIG",
    ),
]
Json = Annotated[
    bool, typer.Option("--json", help="Print one JSON document on stdout, and nothing else.")
]
Scheduler = Annotated[
    str | None,
    typer.Option(
        "--scheduler",
        envvar="HFORCE_SCHEDULER",
        help="Run the chunks on Dask distributed: a scheduler ADDRESS (tcp://host:8786), or "
        "'local' for a LocalCluster of --jobs workers (default: one per core). Needs "
        "pip install 'hybridforce[dask]'. The result does not depend on it.",
        show_default=False,
        metavar="ADDRESS",
    ),
]
# the default of MaxMemory: ``max_memory: MaxMemory = DEFAULT_MAX_MEMORY``
DEFAULT_MAX_MEMORY = "2GiB"
MaxMemory = Annotated[
    int,
    typer.Option(
        "--max-memory",
        help="Refuse up front a request whose estimated memory exceeds this (2GiB, 512M, 4e9 bytes).",
        parser=parse_memory,
        metavar="SIZE",
    ),
]


# ---------------------------------------------------------------------------
# the same option, its help (or default) the command's own: factories


def jobs(what: str = ""):
    """--jobs/-j (``what``: what runs in parallel)."""
    detail = f" ({what})" if what else ""
    return typer.Option(
        1,
        "--jobs",
        "-j",
        callback=whole(1, JOBS_LIMIT),
        help=f"Worker processes{detail}; the result does not depend on it.",
    )


def _file(default, *flags: str, help: str, **kw):
    return typer.Option(default, *flags, help=help, parser=out_path, metavar="FILE", **kw)


def output(help: str, required: bool = False):
    """-o/--output FILE; ``-`` is stdout. Required, or absent by default."""
    if required:
        return _file(..., "-o", "--output", help=help)
    return _file(None, "-o", "--output", help=help, show_default=False)


def csv(help: str):
    """--csv FILE."""
    return _file(None, "--csv", help=help, show_default=False)


def plot(help: str):
    """--plot FILE (a .png, checked by :func:`files.check_outputs`)."""
    return _file(None, "--plot", help=help, show_default=False)


def markdown(help: str):
    """--markdown FILE."""
    return _file(None, "--markdown", help=help, show_default=False)


def input_file(flag: str, help: str, metavar: str = "FILE"):
    """An input file option (``-`` is stdin), absent by default."""
    return typer.Option(None, flag, help=help, show_default=False, parser=in_path, metavar=metavar)


def t_max(default: float, help: str):
    """--t-max (s), at most T_MAX_LIMIT."""
    return typer.Option(default, "--t-max", help=help, callback=check_t_max)


def rate(help: str, default: float | None = None):
    """--rate (Hz), at most RATE_LIMIT; with no default, None when not given."""
    if default is None:
        return typer.Option(None, "--rate", help=help, callback=check_rate, show_default=False)
    return typer.Option(default, "--rate", help=help, callback=check_rate)


def x0(help: str):
    """--x0 X1,X2, None when not given."""
    return typer.Option(None, "--x0", help=help, callback=parse_x0, show_default=False)


def q0(help: str):
    """--q0, 0 or 1."""
    return typer.Option(0, "--q0", callback=whole(0, 1), help=help)


def seed(help: str):
    """--seed, >= 0."""
    return typer.Option(0, "--seed", callback=whole(0), help=help)


def sigma_x(help: str):
    """--sigma-x (mm), the position-noise sd."""
    return typer.Option(0.0, "--sigma-x", help=help)


def law(help: str = LAW_HELP + ".", default: Enum | None = None):
    """--law, one of :data:`Law` (``default``: hybrid; a :data:`BasinLaw` for basin)."""
    return typer.Option(Law("hybrid") if default is None else default, "--law", help=help)


def contact(help: str):
    """--contact, one of :data:`Contact`, None when not given."""
    return typer.Option(None, "--contact", help=help, show_default=False)


#: The help of --surface, the same in every command that takes it.
SURFACE_HELP = (
    "Run the file's controller on another surface: K_C,B_C (N/mm, N s/mm), or 'worst', a box's "
    "worst surface (the smallest margin over its grid's design checks). A surface outside the "
    "box (or, for a one-surface file, not the file's) runs with a warning that the certificate "
    "does not cover it; 'worst' needs a box.  [default: the file's (nominal) surface]"
)


def surface(help: str = SURFACE_HELP):
    """--surface K_C,B_C or worst, None when not given; the body checks it (:func:`parse_surface`)."""
    return typer.Option(None, "--surface", help=help, show_default=False, metavar="K_C,B_C|worst")


def method(help: str):
    """--method (the command's own choices), None when not given."""
    return typer.Option(None, "--method", help=help, show_default=False)
