"""What ``hforce export`` bakes into a controller, and its ``--check``: the export against the loop.

:func:`exported_controller` collects the numbers of a design that a
controller on the robot needs (gains, thresholds, the law's own
parameters with their defaults resolved, the force filter at the rate, the
actuator limit) as an :class:`Exported`; :mod:`hybridforce.output.export`
formats it as Python, C or a ROS 2 parameters file.

:func:`check_export` replays: each run of hforce's sampled loop
(:func:`~hybridforce.simulation.robot_loop.run_robot`, ``record=True``,
``fast=False``, no noise) records at every sample the position x1, the
velocity x2 and the true force f_c; the exported controller is fed, sample
by sample, (f_c + bias, x1, x2) (the force as the sensor reads it before the
filter) and its u is compared with the loop's recorded u. The delay and the
bias stay in the plant: the controller is given neither.

Units are the paper's: mm, s, N.
"""

from __future__ import annotations

import hashlib
import math
import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass, field

from hybridforce import __version__
from hybridforce.core.laws import LAWS, switching_law
from hybridforce.simulation.robot_loop import run_robot
from hybridforce.studies.robotcheck import robot_cases
from hybridforce.synthesis.design import Design

__all__ = [
    "DEFAULT_RATE",
    "ExportCheck",
    "ExportRun",
    "Exported",
    "LANGS",
    "UNITS",
    "c_compiler",
    "check_export",
    "exported_controller",
    "replay_cases",
]

#: The export's languages.
LANGS = ("python", "c", "ros2")
#: The units the exported controller takes: the design's (mm, mm/s, N) or SI (m, m/s, N).
UNITS = ("mm", "si")
#: The rate (Hz) of a design without ``controller.rate``, as ``hforce simulate`` uses.
DEFAULT_RATE = 1000.0


@dataclass(frozen=True)
class Exported:
    """The numbers an exported controller runs with (the design's units: mm, s, N).

    Attributes
    ----------
    law : str
        The switching law (a key of :data:`~hybridforce.core.laws.LAWS`).
    rate : float
        Controller rate (Hz); one call of ``step`` is one sample.
    units : str
        ``mm`` or ``si``: what ``step`` takes (it converts SI to mm inside).
    k_p, k_d, k_f, k_v, x1_d, f_c_d, gamma1, gamma2 : float
        kappa_P, kappa_F and the thresholds, as the design gives them.
    law_params : tuple of (str, float)
        The law's own parameters, defaults resolved (position-hysteresis: phi1, phi2).
    u_max : float
        Actuator limit (N); ``inf`` for none.
    filter : str
        The force filter as the loop applies it: ``none``, ``lowpass`` or
        ``moving-average`` (a filter that passes the value unchanged is ``none``).
    coefficient : float
        Low-pass coefficient a at ``rate`` (1 when not low-pass).
    cutoff : float or None
        Low-pass cutoff (Hz), when the design gives one (for the record).
    samples : int
        Moving-average length (1 when not a moving average).
    version, sha256, source : str
        The hforce version, the design file's SHA-256 and its name.
    mass, delay, bias : float
        The robot's, for the docs only: the controller is given none of them.
    """

    law: str
    rate: float
    units: str
    k_p: float
    k_d: float
    k_f: float
    k_v: float
    x1_d: float
    f_c_d: float
    gamma1: float
    gamma2: float
    law_params: tuple[tuple[str, float], ...]
    u_max: float
    filter: str
    coefficient: float
    cutoff: float | None
    samples: int
    version: str
    sha256: str
    source: str
    mass: float = 1.0
    delay: float = 0.0
    bias: float = 0.0


def _sha256(path) -> str:
    if path is None:
        return "none (the built-in defaults)"
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 16), b""):
            h.update(chunk)
    return h.hexdigest()


def exported_controller(
    d: Design, law: str = "hybrid", units: str = "mm", path=None, rate: float | None = None
) -> Exported:
    """The numbers of design ``d`` a controller on the robot runs with.

    Parameters
    ----------
    d : Design
        The design (its robot gives the rate, filter and u_max).
    law : str
        The switching law.
    units : str
        ``mm`` or ``si``.
    path : path-like, optional
        The design file, for its SHA-256.
    rate : float, optional
        The controller's rate (Hz); default the design's ``controller.rate``,
        else :data:`DEFAULT_RATE`. The filter's coefficient is taken at it.

    Returns
    -------
    Exported

    Raises
    ------
    ValueError
        For an unknown law or units.
    """
    if law not in LAWS:
        raise ValueError(f"unknown switching law {law!r}; expected one of {list(LAWS)}")
    if units not in UNITS:
        raise ValueError(f"unknown units {units!r}; expected one of {list(UNITS)}")
    robot = d.robot
    if rate is None:
        rate = robot.rate if robot.rate is not None else DEFAULT_RATE
    rate = float(rate)
    p = d.loop_params()
    f = robot.filter
    kind = "none" if f.ideal else f.kind
    return Exported(
        law=law, rate=rate, units=units, k_p=p.k_p, k_d=p.k_d, k_f=p.k_f, k_v=p.k_v, x1_d=p.x1_d,
        f_c_d=p.f_c_d, gamma1=p.gamma1, gamma2=p.gamma2,
        law_params=tuple(switching_law(law, p).param_values().items()),
        u_max=float(robot.u_max), filter=kind,
        coefficient=float(f.alpha(rate)) if kind == "lowpass" else 1.0,
        cutoff=f.cutoff if kind == "lowpass" else None,
        samples=int(f.samples) if kind == "moving-average" else 1,
        version=__version__, sha256=_sha256(path), source=str(d.source),
        mass=float(robot.mass), delay=float(robot.delay_at(rate)), bias=float(robot.bias),
    )  # fmt: skip


@dataclass(frozen=True)
class ExportRun:
    """One replayed run: its start, length, samples compared, largest difference, verdict."""

    name: str
    x0: tuple[float, float]
    q0: int
    t_max: float
    samples: int
    switches: int
    max_rel_diff: float
    ok: bool

    def to_dict(self) -> dict:
        """The JSON form (docs/json.md, ``export --check``)."""
        return {
            "name": self.name,
            "x0": list(self.x0),
            "q0": self.q0,
            "t_max": self.t_max,
            "samples": self.samples,
            "switches": self.switches,
            "max_rel_diff": self.max_rel_diff,
            "ok": self.ok,
        }


@dataclass(frozen=True)
class ExportCheck:
    """``export --check``: the exported controller against the sampled loop, every run."""

    lang: str
    method: str
    tolerance: float
    runs: tuple[ExportRun, ...] = field(default_factory=tuple)
    skipped: str | None = None

    @property
    def max_rel_diff(self) -> float:
        """The largest relative difference of u over every run (0 when none ran)."""
        return max((r.max_rel_diff for r in self.runs), default=0.0)

    @property
    def ok(self) -> bool:
        """Whether every run agrees to the tolerance (False when the check could not run)."""
        return self.skipped is None and bool(self.runs) and all(r.ok for r in self.runs)

    def to_dict(self) -> dict:
        """``{lang, method, tolerance, max_rel_diff, runs, skipped, ok}`` (docs/json.md)."""
        return {
            "lang": self.lang,
            "method": self.method,
            "tolerance": self.tolerance,
            "max_rel_diff": self.max_rel_diff,
            "runs": [r.to_dict() for r in self.runs],
            "skipped": self.skipped,
            "ok": self.ok,
        }


def replay_cases(d: Design) -> list[tuple[str, tuple[float, float], int, float]]:
    """The runs ``--check`` replays: (name, x0, q0, t_max).

    The certified starts (-0.1, -0.5, -0.9 d_cert, 0) from rest and the
    impact (0, 0.5 x2*), each as long as ``hforce verify`` runs it on the
    robot (at most 30 s), and a few others: an impact at 0.9 x2*, a start at
    rest at x1_F in force control, and a start in free air (-x1_F, 0) in
    force control (it must switch back).

    Parameters
    ----------
    d : Design
        The design.

    Returns
    -------
    list of (str, (float, float), int, float)
    """
    cases = robot_cases(d, n_starts=10, n_impacts=10)
    starts = [c for c in cases if c[0] == "start"]
    impacts = [c for c in cases if c[0] == "impact"]
    out = []
    for i, frac in ((0, "0.1"), (4, "0.5"), (8, "0.9")):
        if len(starts) > i:
            kind, at, x0, t = starts[i]
            out.append((f"start -{frac} d_cert", x0, 0, min(t, 30.0)))
    for i, frac in ((4, "0.5"), (8, "0.9")):
        if len(impacts) > i:
            kind, at, x0, t = impacts[i]
            out.append((f"impact {frac} x2*", x0, 0, min(t, 30.0)))
    x1_F = d.x1_F
    out.append(("rest at x1_F in force control", (x1_F, 0.0), 1, 3.0))
    out.append(("free air at -x1_F in force control", (-x1_F, 0.0), 1, 3.0))
    return out


def c_compiler() -> str | None:
    """The system's C compiler (``cc``, ``gcc`` or ``clang`` on PATH), or None.

    Returns
    -------
    str or None
    """
    for name in ("cc", "gcc", "clang"):
        found = shutil.which(name)
        if found:
            return found
    return None


_C_MAIN = """#include <stdio.h>
#include "hforce_controller.h"
int main(void) {
    hforce_controller c;
    double f, x1, x2;
    int q0;
    while (scanf("%d", &q0) == 1) {
        hforce_controller_init(&c);
        hforce_controller_reset(&c, q0);
        while (scanf("%lf %lf %lf", &f, &x1, &x2) == 3) {
            printf("%.17g %d\\n", hforce_controller_step(&c, f, x1, x2),
                   hforce_controller_mode(&c));
        }
        printf("end\\n");
        scanf("%*s");
    }
    return 0;
}
"""


def _c_runner(source: str):
    """Compile the C export with a tiny main reading (f, x1, x2) lines; a function per run."""
    cc = c_compiler()
    if cc is None:
        return None, "no C compiler (cc, gcc, clang) on PATH"
    tmp = tempfile.mkdtemp(prefix="hforce-export-")
    with open(os.path.join(tmp, "hforce_controller.h"), "w") as f:
        f.write(source)
    with open(os.path.join(tmp, "main.c"), "w") as f:
        f.write(_C_MAIN)
    exe = os.path.join(tmp, "replay")
    cmd = [cc, "-std=c99", "-O2", "-ffp-contract=off", "-Wall", "-o", exe, "main.c", "-lm"]
    r = subprocess.run(cmd, cwd=tmp, capture_output=True, text=True)
    if r.returncode != 0:
        shutil.rmtree(tmp, ignore_errors=True)
        raise RuntimeError(f"the C export does not compile: {r.stderr.strip()}")

    def run(q0, rows):
        lines = [str(int(q0))] + [f"{fm!r} {a!r} {b!r}" for fm, a, b in rows] + ["end"]
        out = subprocess.run(
            [exe], input="\n".join(lines) + "\n", capture_output=True, text=True, check=True
        ).stdout.split("\n")
        return [float(s.split()[0]) for s in out if s and s != "end"]

    return (run, tmp), None


def _python_runner(source: str, parameters: str | None):
    """The Python export in-process; with ``parameters``, loaded by ``from_parameters``."""
    ns: dict = {"__name__": "hforce_controller"}
    exec(compile(source, "hforce_controller.py", "exec"), ns)
    cls = ns["HybridForceController"]
    made = cls
    if parameters is not None:
        with tempfile.NamedTemporaryFile("w", suffix=".yaml", delete=False) as f:
            f.write(parameters)
        try:
            loaded = cls.from_parameters(f.name)
        finally:
            os.unlink(f.name)
        made = lambda: cls(**loaded.parameters)  # noqa: E731

    def run(q0, rows):
        c = made()
        c.reset(q0)
        return [c.step(fm, a, b) for fm, a, b in rows]

    return run


def check_export(
    d: Design,
    source: str,
    lang: str,
    units: str = "mm",
    law: str = "hybrid",
    cases=None,
    parameters: str | None = None,
) -> ExportCheck:
    """Replay the sampled loop's runs through an exported controller and compare its u.

    Parameters
    ----------
    d : Design
        The design the export was made from.
    source : str
        The exported controller (Python source, or the C header).
    lang : str
        ``python``, ``c`` or ``ros2`` (a ROS 2 parameters file is checked
        through the Python export loaded by ``from_parameters``: ``source``
        is that Python, ``parameters`` the file's text).
    units : str
        The units of the export: with ``si`` the positions and velocities are
        fed in m and m/s.
    law : str
        The switching law the export runs.
    cases : list, optional
        (name, x0, q0, t_max) runs; default :func:`replay_cases`.
    parameters : str, optional
        With ``lang="ros2"``: the parameters file.

    Returns
    -------
    ExportCheck
        ``skipped`` says why when there is no C compiler.
    """
    tol = 1e-12
    method = (
        "replay: the sampled loop's (f_c + bias, x1, x2) at every sample fed to the export, "
        "its u compared with RobotRun.u"
    )
    tmp = None
    if lang == "c":
        got, why = _c_runner(source)
        if got is None:
            return ExportCheck(lang, method, tol, (), skipped=why)
        run, tmp = got
    else:
        run = _python_runner(source, parameters if lang == "ros2" else None)
    p = d.loop_params()
    robot = d.robot if d.robot.rate is not None else d.robot.at_rate(DEFAULT_RATE)
    scale = 1e-3 if units == "si" else 1.0
    runs = []
    try:
        for name, x0, q0, t_max in cases if cases is not None else replay_cases(d):
            r = run_robot(p, robot, x0, q0, law=law, t_max=t_max, record=True, fast=False)
            m = len(r.t) - (1 if r.termination in ("t_max", "settled") else 0)
            rows = [
                (
                    float(r.f_true[k]) + robot.bias,
                    float(r.x[k, 0]) * scale,
                    float(r.x[k, 1]) * scale,
                )
                for k in range(m)
            ]
            u = run(q0, rows)
            worst = 0.0
            for a, b in zip(u, r.u[:m].tolist()):
                if a != b:
                    worst = max(worst, abs(a - b) / max(abs(b), 1e-300))
            if len(u) != m:
                worst = math.inf
            runs.append(
                ExportRun(name, (float(x0[0]), float(x0[1])), int(q0), float(t_max), m, r.jumps,
                          worst, worst <= tol)
            )  # fmt: skip
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    return ExportCheck(lang, method, tol, tuple(runs))
