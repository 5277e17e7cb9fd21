"""Reading a contact log (CSV) for ``hforce identify``: columns, units, the normal, every check.

The log is an input file, and ``config`` is the layer that reads input files
(docs/architecture.md), so the reading lives here, beside the YAML reader;
the fitting (:mod:`hybridforce.studies.identify`) receives a checked, frozen
:class:`ContactLog` and never sees text. A bad log is a
:class:`~hybridforce.errors.ConfigError` with one :class:`~hybridforce.errors.Problem`
naming the file and the line: no header or a missing column; text, NaN or
inf in a number; time not increasing; a clipped force (a saturated sensor:
many samples at the log's largest force).

The columns are ``t`` (s), ``x`` (position along the normal, positive
towards the surface; where the surface is, is unknown), ``f`` (measured
normal force, N) and optionally ``v`` (velocity along the normal). The
header row names them; ``columns`` maps each role to a header name
(``{"x": "z", "f": "fz"}``). ``units="si"`` reads m and m/s (converted to mm
and mm/s); ``normal=-1`` flips x and v (a log whose axis points away from
the surface).
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from hybridforce.errors import ConfigError, Problem

__all__ = ["CLIP_FRACTION", "MAX_LOG_BYTES", "ROLES", "ContactLog", "parse_columns", "read_log"]

#: The columns of a log: time, position, force, and (optional) velocity.
ROLES = ("t", "x", "f", "v")
#: Largest log read (64 MiB).
MAX_LOG_BYTES = 64 << 20
#: A force is clipped when at least this fraction of the samples (and at least 5) sit at its maximum.
CLIP_FRACTION = 0.01


@dataclass(frozen=True)
class ContactLog:
    """A checked contact log, in mm, mm/s, N, s, x positive towards the surface.

    Attributes
    ----------
    source : str
        The file's name.
    t, x, f : ndarray
        Time (s, increasing), position (mm) and force (N).
    v : ndarray or None
        Velocity (mm/s) when the log has it.
    lines : ndarray
        The 1-based line of each sample in the file.
    scale : float
        mm per unit of the log's position (1 for ``mm``, 1000 for ``si``).
    normal : int
        +1, or -1 when the log's x was flipped.
    """

    source: str
    t: np.ndarray
    x: np.ndarray
    f: np.ndarray
    v: np.ndarray | None
    lines: np.ndarray
    scale: float = 1.0
    normal: int = 1

    def __len__(self) -> int:
        return len(self.t)

    def to_log_units(self, x_mm: float) -> float:
        """A position (mm, towards the surface) in the log's own units and sign.

        Parameters
        ----------
        x_mm : float
            Position in mm along the inward normal.

        Returns
        -------
        float
            The same position as the log's x column would record it.
        """
        return self.normal * x_mm / self.scale


def parse_columns(text: str | None) -> dict[str, str]:
    """``t=time,x=z,f=fz,v=vz`` as a mapping role -> header name (roles left out keep their name).

    Parameters
    ----------
    text : str or None
        The ``--columns`` value.

    Returns
    -------
    dict
        Role (``t``, ``x``, ``f``, ``v``) to the header name in the file.

    Raises
    ------
    ConfigError
        For an entry that is not ROLE=NAME, or an unknown or repeated role.
    """
    out = {r: r for r in ROLES}
    if not text:
        return out
    seen = set()
    for part in text.split(","):
        role, sep, name = (s.strip() for s in part.partition("="))
        if not sep or role not in ROLES or not name or role in seen:
            raise ConfigError(
                Problem(
                    "--columns",
                    "",
                    "ROLE=NAME entries with ROLE one of t, x, f, v, each once",
                    repr(part),
                )  # fmt: skip
            )
        seen.add(role)
        out[role] = name
    return out


def _fail(source: str, line: int | None, key: str, expected: str, found: str):
    return ConfigError(Problem(source, key, expected, found, line=line))


def read_log(
    source: str,
    columns: Mapping[str, str] | None = None,
    units: str = "mm",
    normal: int = 1,
) -> ContactLog:
    """Read and check a contact log.

    Parameters
    ----------
    source : str
        The CSV file (a header row, then one sample a row).
    columns : Mapping, optional
        Role -> header name (:func:`parse_columns`); default the roles' own names.
    units : str
        ``mm`` (mm, mm/s, N) or ``si`` (m, m/s, N).
    normal : int
        +1, or -1 to flip x and v.

    Returns
    -------
    ContactLog

    Raises
    ------
    ConfigError
        One problem, naming the file and the line.
    """
    names = dict(columns or {r: r for r in ROLES})
    try:
        with open(source, "rb") as fh:
            raw = fh.read(MAX_LOG_BYTES + 1)
    except (FileNotFoundError, NotADirectoryError):
        raise _fail(source, None, "", "an existing CSV file", "no such file") from None
    except IsADirectoryError:
        raise _fail(source, None, "", "a CSV file", "a directory") from None
    except OSError as e:
        raise _fail(source, None, "", "a readable CSV file", e.strerror or str(e)) from None
    if len(raw) > MAX_LOG_BYTES:
        raise _fail(source, None, "", "a log of at most 64 MiB", "a larger file")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        line = raw[: e.start].count(b"\n") + 1
        raise _fail(source, line, "", "a UTF-8 text file", f"byte 0x{raw[e.start]:02x}") from None
    rows = csv.reader(io.StringIO(text))
    header, header_line = None, 0
    for row in rows:
        header_line = rows.line_num
        if any(c.strip() for c in row):
            header = [c.strip() for c in row]
            break
    if header is None:
        raise _fail(source, 1, "", "a header row naming the columns t, x, f", "an empty file")
    index = {}
    for role in ROLES:
        name = names.get(role, role)
        if name in header:
            index[role] = header.index(name)
        elif role != "v":
            found = (
                "a row of numbers (no header)"
                if _is_number(header[0])
                else f"the columns {', '.join(header)}"
            )
            raise _fail(
                source, header_line, "", f"a header row with a column {name!r} ({role})", found
            )
    data: dict[str, list[float]] = {r: [] for r in index}
    lines: list[int] = []
    for row in rows:
        line = rows.line_num
        if not any(c.strip() for c in row):
            continue
        for role, i in index.items():
            cell = row[i].strip() if i < len(row) else ""
            try:
                value = float(cell)
            except ValueError:
                found = repr(cell) if cell else "an empty cell"
                raise _fail(source, line, names.get(role, role), "a number", found) from None
            if not math.isfinite(value):
                raise _fail(source, line, names.get(role, role), "a finite number", cell)
            data[role].append(value)
        lines.append(line)
    if len(lines) < 2:
        raise _fail(source, header_line, "", "samples after the header", f"{len(lines)} sample(s)")
    t = np.asarray(data["t"])
    steps = np.diff(t)
    bad = np.flatnonzero(steps <= 0)
    if bad.size:
        i = bad[0] + 1
        raise _fail(
            source, lines[i], names.get("t", "t"), f"a time after {t[i - 1]!r} (increasing)",
            repr(t[i]),
        )  # fmt: skip
    scale = 1000.0 if units == "si" else 1.0
    x = normal * scale * np.asarray(data["x"])
    v = normal * scale * np.asarray(data["v"]) if "v" in data else None
    f = np.asarray(data["f"])
    line_arr = np.asarray(lines)
    top = f.max()
    at_top = np.flatnonzero(f == top)
    if at_top.size >= max(5, CLIP_FRACTION * f.size) and np.ptp(f) > 0:
        raise _fail(
            source, int(line_arr[at_top[0]]), names.get("f", "f"),
            "a force that is not clipped",
            f"{at_top.size} samples at its maximum {top!r} from this line (a saturated sensor)",
        )  # fmt: skip
    return ContactLog(source, t, x, f, v, line_arr, scale, normal)


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True
