"""Verify any design: every check of Section V, plus simulation evidence for Remark 5.2.

:func:`verify` takes any configuration: a design from ``hforce design -o``, a
gain set from a colleague, the paper's printed example. Keys given are checked
as given; absent keys are synthesised as :func:`~hybridforce.synthesis.design.design`
does. The design's own checks include Remark 5.2 on every impact (0, v),
0 <= v <= x2* (:func:`~hybridforce.synthesis.certify.impact_scan`, the one
implementation that both commands call), so ``design`` and ``verify`` report
the same verdict and the same numbers for it. To those checks it adds two by
exact simulation (kappa_P/kappa_F, Kelvin-Voigt contact, no early stop, to
t_max):

the impacts (0, v), 0 <= v <= x2*, and the certified starts (-d, 0) of K0, as
:mod:`hybridforce.studies.evidence` runs them (on the batched engine, the same
byte for byte as running ``simulate`` run by run). A design too broken for the
evidence to mean anything (P_f not positive definite, r_max or x2* not
positive and finite) gets these checks failed with a detail saying why;
:func:`verify` never raises on a bad design. A box of surfaces is
:func:`hybridforce.studies.verify_box.verify_box`'s.

References
----------
R. Carloni, R. G. Sanfelice, A. R. Teel, C. Melchiorri, "A Hybrid Control
Strategy for Robust Contact Detection and Force Regulation", Section V
(Lemma 5.1, items a)-e), Remark 5.2) and Theorem 6.3.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hybridforce.config.model import Config
from hybridforce.core.laws import law_parameters
from hybridforce.studies.evidence import CHECK_IMPACT, CHECK_K0, blocked, impact_checks, k0_check
from hybridforce.synthesis.checks import CHECK_SWITCH, Check
from hybridforce.synthesis.design import Design, design

__all__ = ["CHECK_IMPACT", "CHECK_K0", "CHECK_SWITCH", "VerifyReport", "verify"]
from hybridforce.core.laws import switching_law
from hybridforce.studies.robotcheck import check_work, rate_min, robot_cases, robot_evidence

CONTROLLER_KEYS = ("k_p", "k_d", "k_f", "P_f", "x1_d", "gamma1", "gamma2")


@dataclass(frozen=True, eq=False)
class VerifyReport:
    """The verdict on one design: the design's checks, then the simulation checks.

    ``evidence`` holds the numbers behind the simulation checks (sample counts,
    ranges, worst cases) for the JSON output.
    """

    design: Design
    checks: tuple[Check, ...]
    evidence: dict = field(default_factory=dict)
    law: str = "hybrid"
    rate_min: object = None  # hybridforce.studies.robotcheck.RateMin, or None

    @property
    def ok(self) -> bool:
        return all(c.passed for c in self.checks)

    @property
    def given(self) -> tuple[str, ...]:
        return self.design.given

    @property
    def synthesised(self) -> tuple[str, ...]:
        return self.design.synthesised

    def to_dict(self) -> dict:
        d = self.design
        return {
            "source": d.source,
            "law": self.law,
            "environment": {"k_c": d.k_c, "b_c": d.b_c},
            "setpoint": {"f_c_d": d.f_c_d, "f_c_max": d.f_c_max},
            "controller": {
                **d.controller_dict(),
                "P_f": d.P_f.tolist(),
                **law_parameters(d.loop_params(), [self.law]),
            },
            "given": list(d.given),
            "synthesised": list(d.synthesised),
            "bounds": {"x1_F": d.x1_F, "x2_star": d.x2_star, "r_max": d.r_max},
            "robot": d.robot.to_dict(),
            "rate_min": None if self.rate_min is None else self.rate_min.to_dict(),
            "checks": [c.to_dict() for c in self.checks],
            "dynamics": None if d.dynamics is None else d.dynamics.to_dict(),
            "warnings": [w.to_dict() for w in d.warnings],
            "ok": self.ok,
            "evidence": self.evidence,
        }


def verify(
    cfg: Config,
    *,
    impacts: int = 201,
    starts: int = 101,
    t_max: float = 20.0,
    tol: float = 1e-3,
    law: str = "hybrid",
    robot_runs: int = 11,
    with_rate_min: bool = False,
    progress=None,
    executor=None,
) -> VerifyReport:
    """Check a design, given or synthesised, and add simulation evidence for Remark 5.2.

    Parameters
    ----------
    cfg : Config
        Any configuration; absent controller keys are synthesised (Section V).
    impacts : int
        Impact velocities sampled in [0, x2*] (both ends included).
    starts : int
        Starts (-d, 0) sampled in K0 along the x1 axis, d = d_cert k/starts.
    t_max : float
        Length of each run (s).
    tol : float
        Force-convergence tolerance, relative to f_c_d, at t_max.
    law : str
        The switching law simulated (:data:`hybridforce.core.laws.LAWS`). Only H_c
        must switch inside L_VF(r_max); every law must land without bouncing,
        regulate f_c and respect its own limits (e.g. peak penetration < phi2).
    robot_runs : int
        Starts and impacts (each) tried on the robot's loop, when the file
        describes a robot (:func:`hybridforce.studies.robotcheck.robot_evidence`).
    with_rate_min : bool
        Also find rate_min (:func:`hybridforce.studies.robotcheck.rate_min`); ``hforce
        verify`` always does.
    progress : callable, optional
        ``progress(stage, done, total)`` for the impacts, the starts, the
        robot runs and rate_min.
    executor : Executor, optional
        Where the chunks of evidence runs go (:mod:`hybridforce.studies.executors`;
        default: this process). rate_min, a bisection, runs here.

    Returns
    -------
    VerifyReport
    """
    d = design(cfg)
    switching_law(law, d.loop_params())  # an unknown law is a ValueError before any work
    checks = list(d.checks)
    evidence: dict = {}
    why = blocked(d)
    if why is None and not d.robot.ideal:  # refused up front, before any run
        cases = robot_cases(d, robot_runs, robot_runs)
        if cases:
            check_work(d, d.robot, cases, "the robot checks")
    if why is not None:
        checks += [Check(name, False, None, "simulation", why) for name in (CHECK_IMPACT, CHECK_K0)]
        evidence["not_computed"] = why
    else:
        try:
            tick = (lambda i, n: progress("impacts", i, n)) if progress else None
            c, ev = impact_checks(d, impacts, t_max, tol, law, executor, tick)
            checks += c
            evidence.update(ev)
        except (ValueError, ArithmeticError, np.linalg.LinAlgError) as e:
            checks.append(
                Check(
                    CHECK_IMPACT,
                    False,
                    None,
                    "simulation",
                    f"not computed: the simulation failed ({e})",
                )
            )
        try:
            tick = (lambda i, n: progress("starts", i, n)) if progress else None
            c, ev = k0_check(d, starts, t_max, tol, law, executor, tick)
            checks += c
            evidence.update(ev)
        except (ValueError, ArithmeticError, np.linalg.LinAlgError) as e:
            checks.append(
                Check(
                    CHECK_K0,
                    False,
                    None,
                    "simulation",
                    f"not computed: the simulation failed ({e})",
                )
            )
    if why is None and not d.robot.ideal:
        tick = (lambda i, n: progress("robot", i, n)) if progress else None
        c, ev = robot_evidence(d, law=law, n=robot_runs, progress=tick, executor=executor)
        checks += c
        evidence["robot"] = ev
    rmin = None
    if why is None and with_rate_min:
        tick = (lambda i, n: progress("rate_min", i, n)) if progress else None
        rmin = rate_min(d, law=law, progress=tick)
    return VerifyReport(d, tuple(checks), evidence, law, rmin)
