"""``hforce verify --engine mujoco``: the design's runs in MuJoCo beside hforce's sampled loop.

Each case runs twice, from the same start at the same rate:

* in MuJoCo (:func:`~hybridforce.simulation.mujoco_loop.run_mujoco`), the
  exported controller on MuJoCo's own contact;
* in hforce's sampled loop (:func:`~hybridforce.simulation.robot_loop.run_robot`)
  with the ``unilateral`` contact, since MuJoCo's contact cannot pull.

They agree when the bounce verdicts and the switch counts are equal and the
impact velocity, the peak force and the final force are within
:data:`TOLERANCE` (relative; the final force relative to the larger of
itself and f_c^d, so a run that ends off the surface compares at 0 N).

Units are the paper's: mm, s, N.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hybridforce.simulation.mujoco_loop import CONTACTS, run_mujoco
from hybridforce.simulation.robot_loop import RobotRun, run_robot
from hybridforce.studies.export_check import DEFAULT_RATE, replay_cases
from hybridforce.synthesis.design import Design

__all__ = ["EngineCase", "EngineCheck", "TOLERANCE", "compare_engines", "run_pair"]

#: The agreement asked of MuJoCo and the sampled loop (relative).
TOLERANCE = 0.01


def _rel(a: float | None, b: float | None, scale: float = 0.0) -> float:
    """|a - b| / max(|b|, scale); 0 when both are None, inf when one is."""
    if a is None and b is None:
        return 0.0
    if a is None or b is None:
        return math.inf
    den = max(abs(b), scale)
    return abs(a - b) / den if den > 0 else (0.0 if a == b else math.inf)


@dataclass(frozen=True)
class EngineCase:
    """One start in both engines.

    Attributes
    ----------
    name : str
        What the case is (``start -0.5 d_cert``, ``impact 0.9 x2*``, ...).
    x0 : (float, float)
        Start (mm, mm/s).
    q0 : int
        Initial mode.
    t_max : float
        Length (s).
    sampled, mujoco : dict
        Each engine's bounced, jumps, impact_velocity, peak_force,
        final_force and settling_time.
    differences : dict
        Relative differences of impact_velocity, peak_force and final_force.
    agree : bool
        Same verdicts and switch counts, and every difference within :data:`TOLERANCE`.
    """

    name: str
    x0: tuple[float, float]
    q0: int
    t_max: float
    sampled: dict
    mujoco: dict
    differences: dict
    agree: bool

    def to_dict(self) -> dict:
        """The case as JSON.

        Returns
        -------
        dict
        """
        return {
            "name": self.name, "x0": list(self.x0), "q0": self.q0, "t_max": self.t_max,
            "sampled": self.sampled, "mujoco": self.mujoco, "differences": self.differences,
            "agree": self.agree,
        }  # fmt: skip


@dataclass(frozen=True)
class EngineCheck:
    """The agreement of MuJoCo with the sampled loop over a design's cases.

    Attributes
    ----------
    engine : str
        ``mujoco``.
    rate : float
        The control rate (Hz).
    calibration : dict
        MuJoCo's contact and step (:meth:`~hybridforce.simulation.mujoco_loop.Calibration.to_dict`).
    cases : tuple of EngineCase
    tolerance : float
        :data:`TOLERANCE`.
    """

    engine: str
    rate: float
    calibration: dict
    cases: tuple[EngineCase, ...]
    tolerance: float = TOLERANCE

    @property
    def agree(self) -> bool:
        """Every case agrees."""
        return all(c.agree for c in self.cases)

    @property
    def certified_bounce(self) -> bool:
        """A certified start or impact bounced in MuJoCo."""
        return any(
            c.mujoco["bounced"] for c in self.cases if c.name.startswith(("start", "impact"))
        )

    @property
    def ok(self) -> bool:
        """The engines agree and no certified case bounced in MuJoCo."""
        return self.agree and not self.certified_bounce

    def to_dict(self) -> dict:
        """The check as the JSON's ``engine`` object.

        Returns
        -------
        dict
        """
        return {
            "name": self.engine, "against": "sampled, contact unilateral", "rate": self.rate,
            "tolerance": self.tolerance, "calibration": self.calibration,
            "cases": [c.to_dict() for c in self.cases], "agree": self.agree,
            "certified_bounce": self.certified_bounce, "ok": self.ok,
        }  # fmt: skip


def _before(x0: tuple[float, float], rate: float) -> tuple[float, float]:
    """An impact on the surface, (0, v), moved v h / 2 before it (half a sample).

    MuJoCo's contact is open at x1 = 0 (no force exactly there) where hforce's
    contact set x1 >= 0 is closed (force b_c v): started before the surface,
    each engine meets it in its own way, many physics steps after MuJoCo's
    first (whose velocity is the start's, not a half step's).
    """
    if x0[0] == 0.0 and x0[1] > 0.0:
        return (-x0[1] / rate / 2.0, float(x0[1]))
    return (float(x0[0]), float(x0[1]))


def _metrics(r: RobotRun) -> dict:
    return {
        "bounced": r.bounced, "jumps": r.jumps, "impact_velocity": r.impact_velocity,
        "peak_force": r.peak_force, "final_force": r.final_force,
        "settling_time": r.settling_time,
    }  # fmt: skip


def run_pair(
    d: Design,
    controller,
    x0: tuple[float, float],
    q0: int = 0,
    t_max: float = 5.0,
    *,
    law: str = "hybrid",
    rate: float | None = None,
    timestep: float | None = None,
):
    """One start in MuJoCo and in the sampled loop (unilateral contact).

    Parameters
    ----------
    d : Design
        The design (its robot: mass, delay, bias; its surface).
    controller : callable
        ``controller(design, law, rate)`` -> a fresh controller for MuJoCo.
    x0 : (float, float)
        Start (mm, mm/s).
    q0 : int
        Initial mode.
    t_max : float
        Length (s).
    law : str
        The switching law.
    rate : float, optional
        Control rate (Hz); default the design's, else 1000.
    timestep : float, optional
        MuJoCo's step (s); default the calibrated one.

    Returns
    -------
    (RobotRun, RobotRun, Calibration)
        MuJoCo's run, the sampled loop's, and MuJoCo's calibration.
    """
    rate = float(rate if rate is not None else (d.robot.rate or DEFAULT_RATE))
    robot = d.robot.at_rate(rate).with_contact("unilateral", d.k_c, d.f_c_d)
    p = d.loop_params()
    mj, cal = run_mujoco(
        p, robot, x0, q0, controller(d, law, rate), law=law, t_max=t_max, timestep=timestep
    )
    s = run_robot(p, robot, x0, q0, law=law, t_max=t_max, fast=False)
    return mj, s, cal


def compare_engines(
    d: Design,
    controller,
    cases=None,
    *,
    law: str = "hybrid",
    rate: float | None = None,
    progress=None,
) -> EngineCheck:
    """Run a design's cases in MuJoCo and in the sampled loop, and compare them.

    Parameters
    ----------
    d : Design
        The design.
    controller : callable
        ``controller(design, law, rate)`` -> a fresh controller (the Python export).
    cases : list of (str, (float, float), int, float), optional
        (name, x0, q0, t_max); default the export check's cases
        (:func:`~hybridforce.studies.export_check.replay_cases`: the certified
        starts 0.1, 0.5, 0.9 d_cert, impacts at 0.5 and 0.9 x2*, two starts in
        force control), each at most 5 s. An impact on the surface, (0, v),
        starts v h / 2 before it, in both engines (MuJoCo's contact is open at
        x1 = 0, hforce's closed).
    law : str
        The switching law.
    rate : float, optional
        Control rate (Hz); default the design's, else 1000.
    progress : callable, optional
        ``progress(done, total)`` in cases.

    Returns
    -------
    EngineCheck

    Raises
    ------
    ValueError
        On a contact model MuJoCo's linear contact does not represent.
    """
    if d.robot.contact not in CONTACTS:
        raise ValueError(
            f"--engine mujoco: expected contact {' or '.join(CONTACTS)} (MuJoCo's contact is a "
            f"linear spring-damper), found {d.robot.contact}"
        )
    rate_used = float(rate if rate is not None else (d.robot.rate or DEFAULT_RATE))
    if cases is None:
        cases = [(n, x0, q0, min(t, 5.0)) for n, x0, q0, t in replay_cases(d)]
    cases = [(n, _before(x0, rate_used), q0, t) for n, x0, q0, t in cases]
    out = []
    cal = None
    for i, (name, x0, q0, t_max) in enumerate(cases):
        mj, s, cal = run_pair(d, controller, x0, q0, t_max, law=law, rate=rate)
        a, b = _metrics(mj), _metrics(s)
        diff = {
            "impact_velocity": _rel(mj.impact_velocity, s.impact_velocity),
            "peak_force": _rel(mj.peak_force, s.peak_force, 1e-12),
            "final_force": _rel(mj.final_force, s.final_force, d.f_c_d),
        }
        agree = (
            a["bounced"] == b["bounced"]
            and a["jumps"] == b["jumps"]
            and all(v <= TOLERANCE for v in diff.values())
        )
        out.append(EngineCase(name, (float(x0[0]), float(x0[1])), int(q0), float(t_max), b, a,
                              diff, agree))  # fmt: skip
        if progress is not None:
            progress(i + 1, len(cases))
    return EngineCheck("mujoco", rate_used, cal.to_dict() if cal else {}, tuple(out))
