"""Does the design work on the robot? Certified starts on the robot's loop, and the lowest rate.

The design (Section V) certifies the idealised loop: mass m, Kelvin-Voigt
contact, a continuous controller, exact measurements, unlimited actuation.
:func:`robot_evidence` runs the same certified starts on the robot's loop
(:mod:`hybridforce.simulation.robot_loop` when a rate is given, the continuous methods
otherwise): every start (-d, 0) of K0 along the x1 axis and every impact
(0, v) with v <= x2*. It reports whether any bounces, whether the force
settles (to :func:`steady_force`, which a sensor bias moves off f_c_d), how far the peak force goes above f_c_max, and the
worst case with its start.

:func:`rate_min` finds, by bisection on log(rate), the lowest controller rate
at which none of those starts bounces and the force still settles, with the
rest of the robot as given (a delay given in samples keeps its samples, one
in seconds its seconds; a filter given by cutoff keeps its cutoff, one given
by coefficient its coefficient). Its tolerance is relative: the answer r
passes and r / (1 + tol) fails (or r is the bottom of the search range).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from hybridforce.core.robot import Robot
from hybridforce.errors import ConfigError, Problem
from hybridforce.simulation.driver import simulate
from hybridforce.simulation.robot_block import MAX_BLOCK_STATE
from hybridforce.simulation.robot_loop import force_scale, run_robot
from hybridforce.simulation.robot_plant import Plant
from hybridforce.studies.executors import chunk_ranges, using
from hybridforce.synthesis.certify import free_flight, impact, slowest_rate
from hybridforce.synthesis.checks import Check, slack_below
from hybridforce.synthesis.design import Design

__all__ = [
    "CHECK_ROBOT_BOUNCE",
    "CHECK_ROBOT_PEAK",
    "CHECK_ROBOT_SETTLE",
    "RATE_TOL",
    "WORK_LIMIT",
    "RateMin",
    "RobotCase",
    "RobotDesign",
    "design_on_robot",
    "rate_min",
    "robot_cases",
    "robot_evidence",
    "check_work",
    "robot_work",
    "steady_force",
]

CHECK_ROBOT_BOUNCE = "robot: certified starts and impacts do not bounce"
CHECK_ROBOT_SETTLE = "robot: the force settles"
CHECK_ROBOT_PEAK = "robot: peak force <= f_c_max"
#: Relative tolerance of rate_min.
RATE_TOL = 0.02
#: Search range of rate_min (Hz).
RATE_RANGE = (1.0, 1e5)
#: rate_min looks upwards to this multiple of the robot's rate (or of 1 kHz) for a passing rate.
UP_TO = 16.0
#: The most work one request's robot runs may cost, in units of one sample of the robot
#: loop's fast path (about 0.15 us on the project machine: about a minute in all).
WORK_LIMIT = 4e8
#: One sample on the scalar path (no fast path: a moving average over more than 33
#: samples, a long delay line, a non-affine contact), in those units (measured: about 11 us).
_SCALAR_UNITS = 75.0
#: One RK4 sub-step of a non-affine contact, in those units (measured: about 8 us).
_RK4_UNITS = 50.0
#: One radian of a non-affine contact's oscillation on solve_ivp (continuous controller).
_IVP_UNITS = 2000.0
#: One continuous run on an affine contact (closed form: its length does not count).
_EXACT_UNITS = 1e4
#: Rates rate_min tries, for its estimate (the bisection's steps at about the starting rate).
_RATE_MIN_TRIES = 6
#: A decaying force error counts as settling only once it is within this fraction of f_c_d.
CLOSING_BAND = 0.1
#: The force has settled when it stays within this fraction of f_c_d over the last second.
SETTLE_BAND = 0.02


@dataclass(frozen=True)
class RobotCase:
    """One start run on the robot's loop, and what happened (units mm, mm/s, N, s)."""

    kind: str  # "start" (-d, 0) or "impact" (0, v)
    at: float  # d (mm) or v (mm/s)
    x0: tuple[float, float]
    t_max: float
    bounced: bool
    bounces: int
    jumps: int
    settled: bool
    final_force: float
    peak_force: float
    impact_velocity: float | None

    def to_dict(self) -> dict:
        return dict(self.__dict__, x0=list(self.x0))


def robot_cases(
    d: Design, n_starts: int = 11, n_impacts: int = 11
) -> list[tuple[str, float, tuple, float]]:
    """The certified starts the robot is tried from: (kind, d or v, x0, run length).

    Parameters
    ----------
    d : Design
        A design with a certified set.
    n_starts, n_impacts : int
        How many starts (-d, 0), 0 < d <= d_cert, and impacts (0, v), 0 < v <= x2*.

    Returns
    -------
    list of (str, float, (float, float), float)
        Each run's kind, parameter, start and length (s): its arrival and
        switch, then long enough for the force loop to settle.
    """
    p = replace(d.loop_params(), u_max=math.inf)
    loop = slowest_rate(p.k_f * p.k_c / p.mass, (p.k_f * p.b_c + p.k_v) / p.mass)
    settle = min(20.0, max(2.0, 8.0 / loop)) + 2.0
    out = []
    cert = d.certified
    if cert is not None and n_starts > 0:
        reach = 10.0 * max(p.x1_d, d.x1_F) if cert.unbounded else cert.distance
        for dist in reach * np.arange(1, n_starts + 1) / n_starts:
            hit = free_flight(p, float(dist))
            t = settle + (0.0 if hit is None else hit[0] + _switch_time(d, hit[1]))
            out.append(("start", float(dist), (-float(dist), 0.0), t))
    if math.isfinite(d.x2_star) and d.x2_star > 0:
        for v in d.x2_star * np.arange(1, n_impacts + 1) / n_impacts:
            out.append(("impact", float(v), (0.0, float(v)), settle + _switch_time(d, float(v))))
    return out


def _switch_time(d: Design, v: float) -> float:
    t = impact(replace(d.loop_params(), u_max=math.inf), d.P_f, d.r_max, v).t_switch
    return t if math.isfinite(t) else 0.0


def steady_force(d: Design, robot: Robot) -> float:
    """The force kappa_F holds with a biased sensor: f_c_d + bias (1 - k_f) / k_f (N).

    kappa_F = f_m + k_f (f_c_d - f_m) on f_m = f_c + bias balances u = f_c
    there: the unit feed-through of f_m passes the bias on, and only k_f
    pushes back. A filter (DC gain 1) and a delay do not move it.

    Parameters
    ----------
    d : Design
        The design (k_f, f_c_d).
    robot : Robot
        The robot (bias).

    Returns
    -------
    float
    """
    return d.f_c_d + robot.bias * (1.0 - d.k_f) / d.k_f


def _steady(d, robot, term, q, t, f, final, qs=None) -> bool:
    """Settles: 1 s at the steady force in force control, or, at t_max, a decaying error there.

    At t_max (a lightly damped force loop may not reach the band in the run)
    the run must have been in force control and in contact for its last 2 s,
    with the largest |f_c - f_ss| of the last second within the band, or
    decaying (below 0.95 of that of the second before) and already within
    10 % of f_c_d: a force still far off is not settling, however it trends.
    """
    if term == "settled":
        return True
    if term != "t_max" or q != 1 or not len(t) or t[-1] - t[0] < 1.99:
        return False
    recent = t >= t[-1] - 2.0
    if (f[recent] <= 0.0).any() or (qs is not None and (qs[recent] != 1).any()):
        return False
    err = np.abs(f - steady_force(d, robot))
    band = SETTLE_BAND * d.f_c_d
    last = float(err[t >= t[-1] - 1.0].max())
    before = float(err[recent & (t < t[-1] - 1.0)].max())
    return last <= band or (last < 0.95 * before and last <= CLOSING_BAND * d.f_c_d)


def _run(d: Design, robot: Robot, law: str, case, quick: bool = False) -> RobotCase:
    """One certified start on the robot's loop: sampled with a rate, continuous without."""
    kind, at, x0, t_max = case
    p = d.loop_params()
    if robot.rate is not None:
        # stop once settled (1 s at the steady force in force control); quick: at a bounce too
        target = (steady_force(d, robot), SETTLE_BAND * d.f_c_d, 1.0)
        r = run_robot(
            p, robot, x0, 0, law=law, t_max=t_max, f_c_max=d.f_c_max, record=True,
            stop_settled=target, stop_on_bounce=quick, record_from=t_max - 2.5,
        )  # fmt: skip
        steady = _steady(d, robot, r.termination, r.final_q, r.t, r.f_true, r.final_force, r.q)
        bounced, bounces, jumps, final, peak, impact = (
            r.bounced, r.bounces, r.jumps, r.final_force, r.peak_force, r.impact_velocity,
        )  # fmt: skip
    else:
        res = simulate(p, x0, 0, law=law, contact=robot.contact_model(d.k_c, d.b_c), t_max=t_max,
                       f_c_max=d.f_c_max)  # fmt: skip
        m, a = res.metrics, res.arc
        steady = _steady(
            d, robot, m.termination, m.final_q, a.dense_t, a.dense_f_c, m.final_force, a.dense_q
        )
        bounced, bounces, jumps, final, peak, impact = (
            m.bounced, m.bounces, m.jumps, m.final_force, m.peak_force, m.impact_velocity,
        )  # fmt: skip
    return RobotCase(kind, at, x0, t_max, bounced, bounces, jumps, steady, final, peak, impact)


def robot_work(d: Design, robot: Robot, cases, noisy: bool = False) -> float:
    """The work of running ``cases`` on ``robot``, in units of one fast-path sample.

    A sampled run costs its samples (rate x length), each of them its RK4
    sub-steps on a non-affine contact; a continuous run on an affine contact
    is closed form, one on a non-affine contact costs solve_ivp's steps, in
    proportion to the radians of the contact's oscillation it lasts.

    Parameters
    ----------
    d : Design
        The design (its surface and force scale).
    robot : Robot
        The robot the cases run on.
    cases : list
        :func:`robot_cases`' runs.
    noisy : bool
        The runs draw measurement noise (the fast path does not take them).

    Returns
    -------
    float
    """
    length = sum(case[3] for case in cases)
    model = robot.contact_model(d.k_c, d.b_c)
    plant = None
    if not model.is_affine:
        plant = Plant(model, robot.mass, force_scale(d.loop_params(), d.f_c_max))
    if robot.rate is None:
        return len(cases) * _EXACT_UNITS if plant is None else length * plant.k_rate * _IVP_UNITS
    rate = robot.rate
    f = robot.filter
    nf = 0 if f.ideal else {"lowpass": 1, "moving-average": f.samples - 1}.get(f.kind, 0)
    line = robot.delay_at(rate) * rate
    state = 2 + nf + math.floor(line + 1e-9) + (line % 1.0 > 1e-9)
    fast = plant is None and nf <= 32 and state <= MAX_BLOCK_STATE and not noisy
    per = 1.0 if fast else _SCALAR_UNITS
    if plant is not None:
        per += _RK4_UNITS * plant.substeps(1.0 / rate)
    return length * rate * per


def check_work(
    d: Design, robot: Robot, cases, what: str, tries: int = 1, noisy: bool = False
) -> None:
    """Refuse, before any run, robot runs whose :func:`robot_work` exceeds :data:`WORK_LIMIT`.

    Parameters
    ----------
    d : Design
        The design.
    robot : Robot
        The robot the cases run on.
    cases : list
        :func:`robot_cases`' runs.
    what : str
        What runs them, for the message ("the robot checks", "rate_min").
    tries : int
        How many times they run (a box's surfaces, rate_min's rates).
    noisy : bool
        The runs draw measurement noise (:func:`robot_work`).

    Raises
    ------
    ConfigError
        One problem naming the keys whose product is the work.
    """
    work = tries * robot_work(d, robot, cases, noisy)
    if work <= WORK_LIMIT:
        return
    longest = max(case[3] for case in cases)
    nonaffine = not robot.contact_model(d.k_c, d.b_c).is_affine
    at = f"{robot.rate:g} Hz" if robot.rate is not None else "a continuous controller"
    keys = ["controller.rate" if robot.rate is not None else "plant.mass"]
    if nonaffine:
        keys.append("environment.model")
    if longest > 60.0:
        keys.append("the runs' length (controller.k_p, k_d, plant.mass)")
    found = (
        f"{tries} x {len(cases)} runs of up to {longest:.3g} s at {at}"
        + (" on RK4 sub-steps" if nonaffine else "")
        + f" = {work:.3g} units"
    )
    hint = (
        (
            "the certified starts land slowly: raise k_p or lower k_d or the mass; "
            if longest > 60.0
            else ""
        )
        + ("lower controller.rate" if d.robot.rate is not None else "rate_min starts from 1000 Hz")
        + ("; hforce design --no-rate-min skips it" if what == "rate_min" else "")
        + ("; or a shorter --t-max, a lower --rate" if what == "simulate" else "")
    )
    raise ConfigError(
        Problem(
            d.source,
            " x ".join(keys),
            f"{what} within {WORK_LIMIT:.3g} units of work (one unit: a sample of the robot "
            "loop; docs/reliability.md)",
            found,
            hint,
        )
    )


def _passes(d: Design, robot: Robot, law: str, cases) -> bool:
    """No bounce and a settled force from every case (stops at the first failure)."""
    for case in cases:
        rc = _run(d, robot, law, case, quick=True)
        if rc.bounced or not rc.settled:
            return False
    return True


#: Estimated cost (s) of one robot run, for chunk sizes only: per sample, or one continuous run.
_SAMPLE_COST = 4e-6
_CONTINUOUS_COST = 2e-3


def _runs(args) -> list[RobotCase]:
    """One chunk of robot runs (a task of the executor)."""
    d, robot, law, cases = args
    return [_run(d, robot, law, case) for case in cases]


def robot_evidence(
    d: Design,
    robot: Robot | None = None,
    *,
    law: str = "hybrid",
    n: int = 11,
    progress=None,
    executor=None,
) -> tuple[list[Check], dict]:
    """The robot checks: certified starts and impacts on the robot's loop.

    Parameters
    ----------
    d : Design
        The design (its ``robot`` is used when ``robot`` is None).
    robot : Robot, optional
        The robot model.
    law : str
        The switching law.
    n : int
        Starts and impacts tried, each.
    progress : callable, optional
        ``progress(done, total)``, as chunks of runs complete.
    executor : Executor, optional
        Where the chunks of runs go (:mod:`hybridforce.studies.executors`; default: this process).

    Returns
    -------
    (list of Check, dict)
        Checks (bounce, settle, and peak <= f_c_max when set) and the JSON evidence.
    """
    robot = d.robot if robot is None else robot
    cases = robot_cases(d, n, n)
    if cases:
        check_work(d, robot, cases, "the robot checks")
    longest = max((case[3] for case in cases), default=0.0)
    cost = _CONTINUOUS_COST if robot.rate is None else _SAMPLE_COST * longest * robot.rate
    parts = chunk_ranges(len(cases), cost)
    with using(executor) as ex:
        done = ex.map(
            _runs,
            [(d, robot, law, cases[a:b]) for a, b in parts],
            progress,
            [b - a for a, b in parts],
        )
    runs = [r for chunk in done for r in chunk]
    where = (
        "sampled at " + f"{robot.rate:g} Hz" if robot.rate is not None else "continuous controller"
    )
    tried = f"{len(runs)} certified starts and impacts on the robot's loop ({where}, {robot.contact} contact)"
    bounced = [r for r in runs if r.bounced]
    unsettled = [r for r in runs if not r.settled]
    worst = max(runs, key=lambda r: (r.bounces, not r.settled, r.peak_force), default=None)
    checks = [
        Check(CHECK_ROBOT_BOUNCE, not bounced, float(len(bounced)), f"0 of {len(runs)} bounce",
              f"{tried}: " + (f"{len(bounced)} bounce (first from {_at(bounced[0])})" if bounced else "none bounces"),
              margin=-len(bounced) / len(runs) if bounced else None),
        Check(CHECK_ROBOT_SETTLE, not unsettled, float(len(unsettled)), f"0 of {len(runs)} unsettled",
              f"{tried}: " + (f"{len(unsettled)} do not settle (first from {_at(unsettled[0])})" if unsettled
                              else f"all settle; final force {_g(min(r.final_force for r in runs))}..{_g(max(r.final_force for r in runs))} N for f_c_d = {_g(d.f_c_d)} N"),
              margin=-len(unsettled) / len(runs) if unsettled else None),
    ]  # fmt: skip
    peak = max((r.peak_force for r in runs), default=0.0)
    if d.f_c_max is not None:
        over = peak - d.f_c_max
        checks.append(Check(CHECK_ROBOT_PEAK, over <= 0.0, peak, f"<= {_g(d.f_c_max)}",
                            f"{tried}: peak {_g(peak)} N, {_g(abs(over))} N {'above' if over > 0 else 'below'} f_c_max",
                            margin=slack_below(peak, d.f_c_max) if math.isfinite(peak) else None))  # fmt: skip
    evidence = {
        "robot": robot.to_dict(),
        "runs": len(runs),
        "bounced": len(bounced),
        "unsettled": len(unsettled),
        "peak_force": peak,
        "peak_above_f_c_max": None if d.f_c_max is None else peak - d.f_c_max,
        "final_force": [
            min((r.final_force for r in runs), default=math.nan),
            max((r.final_force for r in runs), default=math.nan),
        ],  # fmt: skip
        "worst": None if worst is None else worst.to_dict(),
    }
    return checks, evidence


@dataclass(frozen=True)
class RateMin:
    """The lowest controller rate that works, by bisection.

    Attributes
    ----------
    rate : float or None
        rate_min (Hz): it passes, and ``rate / (1 + tol)`` fails; None when
        nothing up to the top of the search range passes.
    tol : float
        Relative tolerance.
    low, high : float
        The search range (Hz).
    runs : int
        Starts tried at each rate.
    at_bottom : bool
        The bottom of the range passes: rate_min is at most ``low``.
    """

    rate: float | None
    tol: float
    low: float
    high: float
    runs: int
    at_bottom: bool = False

    def to_dict(self) -> dict:
        return {"rate": self.rate, "tol": self.tol, "range": [self.low, self.high],
                "runs": self.runs, "at_bottom": self.at_bottom}  # fmt: skip


def rate_min(
    d: Design,
    robot: Robot | None = None,
    *,
    law: str = "hybrid",
    n: int = 3,
    tol: float = RATE_TOL,
    low: float = RATE_RANGE[0],
    high: float = RATE_RANGE[1],
    progress=None,
) -> RateMin:
    """The lowest controller rate at which no certified start bounces and the force settles.

    Parameters
    ----------
    d : Design
        The design.
    robot : Robot, optional
        The rest of the robot model (default: the design's); its rate is varied.
    law : str
        The switching law.
    n : int
        Starts (-d, 0) and impacts (0, v) tried at each rate, each (spread to
        d_cert and x2*, both ends of K0 included).
    tol : float
        Relative tolerance of the answer.
    low, high : float
        Search range (Hz); upwards it stops at 16x the robot's rate (1 kHz
        without one): a robot that fails there is reported with rate None.
    progress : callable, optional
        ``progress(done, total)`` over the bisection steps.

    Returns
    -------
    RateMin
    """
    robot = d.robot if robot is None else robot
    cases = robot_cases(d, n, n)
    if d.certified is None or not cases:
        return RateMin(None, tol, low, high, len(cases))
    start = robot.rate if robot.rate is not None and low <= robot.rate <= high else 1000.0
    check_work(d, robot.at_rate(start), cases, "rate_min", _RATE_MIN_TRIES)
    ok = lambda r: _passes(d, robot.at_rate(r), law, cases)  # noqa: E731
    steps = int(math.ceil(math.log2(math.log(high / low) / math.log1p(tol)))) + 8
    done = 0

    def tick():
        nonlocal done
        done += 1
        if progress:
            progress(min(done, steps), steps)

    # a passing rate: the robot's own (1 kHz without one), then upwards by 4x, to 16x
    hi = robot.rate if robot.rate is not None and low <= robot.rate <= high else 1000.0
    high = min(high, UP_TO * hi)
    while not ok(hi):
        tick()
        if hi >= high:
            return RateMin(None, tol, low, high, len(cases))
        hi = min(high, hi * 4.0)
    tick()
    lo = hi / 4.0
    while lo > low and ok(lo):
        tick()
        hi, lo = lo, max(low, lo / 4.0)
    tick()
    if lo <= low and ok(low):
        return RateMin(low, tol, low, high, len(cases), at_bottom=True)
    # invariant: hi passes, lo fails
    while hi / lo > 1.0 + tol:
        mid = math.sqrt(hi * lo)
        if ok(mid):
            hi = mid
        else:
            lo = mid
        tick()
    if progress:
        progress(steps, steps)
    return RateMin(hi, tol, low, high, len(cases))


def _at(r: RobotCase) -> str:
    return f"d = {_g(r.at)} mm" if r.kind == "start" else f"the impact v = {_g(r.at)} mm/s"


def _g(x: float) -> str:
    return f"{x:.4g}"


@dataclass(frozen=True, eq=False)
class RobotDesign:
    """A design checked on the robot it names: what ``hforce design`` reports.

    Attributes
    ----------
    design : Design
        The design, with the robot's checks appended to its own (a design that
        passes must work on the robot it names: the same checks as ``verify``).
    rate_min : RateMin or None
        The lowest controller rate that works, when it was searched.
    evidence : dict or None
        The robot checks' runs, when the robot is not ideal.
    """

    design: Design
    rate_min: RateMin | None = None
    evidence: dict | None = None

    @property
    def ok(self) -> bool:
        """Every check passes, the robot's included: ``hforce design`` exits 0."""
        return self.design.ok


def design_on_robot(d: Design, *, find_rate_min: bool | None = None, progress=None) -> RobotDesign:
    """Check a design on its robot: the robot evidence and rate_min, as ``hforce design`` does.

    Parameters
    ----------
    d : Design
        The Section V design.
    find_rate_min : bool, optional
        Search rate_min; default: when the robot is not ideal. Nothing is run
        for a design with no certified start.
    progress : callable, optional
        ``progress(stage, done, total)``, stage ``"rate_min"`` or ``"robot"``.

    Returns
    -------
    RobotDesign
    """
    want = find_rate_min if find_rate_min is not None else not d.robot.ideal
    if not want or d.certified is None:
        return RobotDesign(d)
    step = progress or (lambda stage, i, n: None)
    if not d.robot.ideal:  # both refused up front, before either runs
        cases = robot_cases(d, 11, 11)
        if cases:
            check_work(d, d.robot, cases, "the robot checks")
    rmin = rate_min(d, progress=lambda i, n: step("rate_min", i, n))
    if d.robot.ideal:
        return RobotDesign(d, rmin)
    extra, evidence = robot_evidence(d, progress=lambda i, n: step("robot", i, n))
    return RobotDesign(replace(d, checks=d.checks + tuple(extra)), rmin, evidence)
