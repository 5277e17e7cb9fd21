"""``hforce tune``: choose the gains of a file's environment and robot by a seeded search.

The search varies eight numbers, each over a fixed range (log-spaced where it
is a rate or a ratio): kappa_P's natural frequency and damping ratio (hence
k_p = m omega_P^2 and k_d = 2 zeta_P m omega_P), the force loop's bandwidth
omega_F (hence k_f = m omega_F^2 / k_c), its damping ratio zeta_F (hence
k_v = max(0, 2 zeta_F sqrt(k_f k_c m) - k_f b_c)), the x1_d factor, the
threshold positions gamma1_position and gamma2_position, and the margin of
x2* below its supremum (hence rho). Each candidate goes through
:func:`~hybridforce.synthesis.design.design`; the cheap checks come first, the
simulation only for a candidate that passes them:

1. every design check passes (``Design.ok``: Section V, Remark 5.2, f_c_max);
2. zeta_F >= damping_min;
3. from rest at the certified start (0.9 d_cert, or 10 x1_d where K0 is
   unbounded) the arm does not bounce and 3. the force settles (+-2 % of
   f_c^d, the time counted from the start, approach included) within the
   settling limit, on the file's robot's sampled loop when it gives a rate
   (:func:`~hybridforce.simulation.robot_loop.run_robot`), else on the exact
   loop;
4. with a robot rate, rate_min <= rate / 2
   (:func:`~hybridforce.studies.robotcheck.rate_min`, slow: only for the
   final candidates and the Pareto points);
5. the design file passes ``verify`` (:func:`~hybridforce.studies.verify.verify`,
   on the final candidates).

The search: the file's own design (clipped into the ranges), a seeded Latin
hypercube of about 40 % of the budget, then pattern search (each coordinate
up and down by a step that halves when no move helps) around the three best
points until the budget of evaluations is spent. Evaluations are cached on
their point. Nothing depends on the clock: a seed gives one answer.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from hybridforce.config.load import config_from_mapping
from hybridforce.config.model import Config
from hybridforce.simulation.driver import simulate
from hybridforce.simulation.robot_loop import run_robot
from hybridforce.studies.robotcheck import rate_min, robot_evidence
from hybridforce.studies.verify import verify
from hybridforce.synthesis.design import Design, design

__all__ = [
    "CONSTRAINTS",
    "DEFAULT_BUDGET",
    "DEFAULT_DAMPING_MIN",
    "DEFAULT_SETTLING_TIME",
    "OBJECTIVES",
    "PARAMETERS",
    "Candidate",
    "TuneResult",
    "objective_value",
    "settling_run",
    "tune",
]

#: What ``tune`` can maximise: d_cert, x2*, or minus the simulated settling time.
OBJECTIVES = {
    "distance": "the certified start distance d_cert (mm)",
    "impact": "the admissible impact velocity x2* (mm/s)",
    "settling": "the force's settling time from the certified start (s)",
}
#: The default evaluation budget of the search.
DEFAULT_BUDGET = 800
#: The default settling limit (s) and least damping ratio of the force loop.
DEFAULT_SETTLING_TIME = 1.0
DEFAULT_DAMPING_MIN = 0.5

#: The constraints, in the order they are checked (a candidate stops at the first it fails).
CONSTRAINTS = ("design checks", "damping", "no bounce", "settling time", "rate_min", "verify")

#: The searched parameters: (name, low, high, log-spaced); the frequencies' ranges are
#: adjusted to the settling limit and the robot's rate by :func:`_ranges`.
PARAMETERS = (
    ("omega_P", 0.5, 2000.0, True),  # rad/s, kappa_P's natural frequency
    ("zeta_P", 0.2, 3.0, True),  # kappa_P's damping ratio
    ("omega_F", 1.0, 2000.0, True),  # rad/s, force bandwidth
    ("zeta_F", 0.5, 1.5, False),  # the force loop's damping ratio (through k_v)
    ("x1_d_factor", 1.02, 50.0, True),
    ("gamma1_position", 0.05, 0.98, False),
    ("gamma2_position", 0.02, 0.98, False),
    ("margin", 1e-3, 0.95, True),  # x2* = (1 - margin) x2*_sup, hence rho
)


@dataclass(frozen=True, eq=False)
class Candidate:
    """One evaluated point of the search.

    Attributes
    ----------
    point : dict
        The searched parameters (:data:`PARAMETERS`) by name.
    gains : dict
        The controller keys it gives: k_p, k_d, force_bandwidth, k_v, x1_d_factor,
        gamma1_position, gamma2_position, margin.
    stage : int
        How many of :data:`CONSTRAINTS` it passes, in order (6: all).
    failed : str or None
        The first constraint it fails.
    detail : str
        Why it fails (the failing check's name, the bounce, the settling time).
    design : Design or None
        Its design (None when the design raised).
    zeta_F : float
        The force loop's damping ratio.
    settling_time : float or None
        Simulated force settling time from the certified start (s); None: not
        simulated, or it did not settle.
    bounced : bool or None
        Whether that run bounced (None: not simulated).
    rate_min : float or None
        rate_min (Hz), when computed.
    rate_min_done : bool
        Whether rate_min was computed.
    """

    point: dict
    gains: dict
    stage: int
    failed: str | None
    detail: str = ""
    design: Design | None = None
    zeta_F: float = math.nan
    settling_time: float | None = None
    bounced: bool | None = None
    rate_min: float | None = None
    rate_min_done: bool = False

    @property
    def d_cert(self) -> float:
        """The certified start distance (mm; inf when K0 is unbounded, nan without one)."""
        d = self.design
        if d is None or d.certified is None:
            return math.nan
        return math.inf if d.certified.unbounded else d.certified.distance

    @property
    def x2_star(self) -> float:
        """The admissible impact velocity (mm/s)."""
        return math.nan if self.design is None else self.design.x2_star

    def summary(self) -> dict:
        """The JSON form: gains, zeta_F, settling time, d_cert, x2*, rate_min, stage, failed."""
        return {
            "gains": dict(self.gains),
            "zeta_F": self.zeta_F,
            "settling_time": self.settling_time,
            "d_cert": self.d_cert,
            "x2_star": self.x2_star,
            "rate_min": self.rate_min,
            "failed": self.failed,
            "detail": self.detail,
        }


@dataclass(frozen=True, eq=False)
class TuneResult:
    """What :func:`tune` found.

    Attributes
    ----------
    objective : str
        A key of :data:`OBJECTIVES`.
    baseline : Candidate
        The file as it is, through :func:`design` and the same constraints.
    tuned : Candidate or None
        The best candidate passing every constraint; None when none does.
    best : Candidate
        The candidate that got furthest (the tuned one when there is one).
    constraints : dict
        The limits: settling_time (s), damping_min, rate_max (Hz or None).
    evaluations : int
        Designs evaluated by the search.
    pareto : list of Candidate
        The feasible candidates no other beats on both the objective and the
        settling time (for ``settling``: on settling time and d_cert), best first.
    binding : str or None
        When nothing is feasible: the constraint that binds, with the best value reached.
    seed, budget : int
        The search's seed and evaluation budget.
    """

    objective: str
    baseline: Candidate
    tuned: Candidate | None
    best: Candidate
    constraints: dict
    evaluations: int
    pareto: list = field(default_factory=list)
    binding: str | None = None
    seed: int = 0
    budget: int = DEFAULT_BUDGET

    @property
    def ok(self) -> bool:
        """A candidate passes every constraint."""
        return self.tuned is not None

    @property
    def value(self) -> float:
        """The objective of the tuned design (of the best candidate when none is feasible)."""
        return objective_value(self.tuned or self.best, self.objective)

    @property
    def baseline_value(self) -> float:
        """The objective of the file as it is."""
        return objective_value(self.baseline, self.objective)

    def to_dict(self) -> dict:
        """The JSON's ``tune``: objective, value, baseline_value, constraints, evaluations, pareto."""
        return {
            "objective": self.objective,
            "value": self.value,
            "baseline_value": self.baseline_value,
            "constraints": dict(self.constraints),
            "evaluations": self.evaluations,
            "pareto": [
                {**c.summary(), "value": objective_value(c, self.objective)} for c in self.pareto
            ],
            "ok": self.ok,
            "binding": self.binding,
            "seed": self.seed,
            "budget": self.budget,
            "baseline": self.baseline.summary(),
            "tuned": None if self.tuned is None else self.tuned.summary(),
        }


def objective_value(c: Candidate, objective: str) -> float:
    """The objective of a candidate, in its own unit (the settling objective: seconds).

    Parameters
    ----------
    c : Candidate
        An evaluated candidate.
    objective : str
        A key of :data:`OBJECTIVES`.

    Returns
    -------
    float
        d_cert (mm), x2* (mm/s) or the settling time (s; inf when it did not settle).
    """
    if objective == "distance":
        return c.d_cert
    if objective == "impact":
        return c.x2_star
    return math.inf if c.settling_time is None else c.settling_time


def _score(c: Candidate, objective: str) -> tuple:
    """Larger is better: the objective, then the others (d_cert is often unbounded)."""

    def up(v):
        return v if v == v else -math.inf

    ts = -objective_value(c, "settling")
    if objective == "distance":
        return (up(c.d_cert), up(c.x2_star), ts)
    if objective == "impact":
        return (up(c.x2_star), up(c.d_cert), ts)
    return (ts, up(c.d_cert), up(c.x2_star))


def _rank(c: Candidate, objective: str) -> tuple:
    """The search's order: further through the constraints, then nearer the next one, then
    the objective (larger is better)."""
    if c.stage >= 3:  # simulated: the settling time, then the objective
        over = 0.0 if c.stage >= 4 else -(c.settling_time if c.settling_time else 1e300)
        return (c.stage, over, _score(c, objective))
    if c.stage == 2 and c.settling_time is not None:
        return (c.stage, 0.0, -c.settling_time)
    fails = 0 if c.design is None else sum(not ch.passed for ch in c.design.checks)
    return (c.stage, -float(fails), c.zeta_F if c.zeta_F == c.zeta_F else -math.inf)


def _ranges(cfg: Config, settling: float, damping_min: float) -> list[tuple]:
    """:data:`PARAMETERS` adjusted: frequencies to the settling limit and the robot's rate."""
    out = []
    rate = cfg.robot.rate
    top = 2000.0 if rate is None else min(2000.0, 2.0 * math.pi * rate / 6.0)
    for name, lo, hi, log in PARAMETERS:
        if name in ("omega_P", "omega_F"):
            lo, hi = min(lo, 0.5 / settling), top
        if name == "zeta_F":
            lo, hi = damping_min, max(hi, 1.5 * damping_min)
        out.append((name, lo, max(hi, lo * 1.0001), log))
    return out


def _to_unit(ranges, point: dict) -> np.ndarray:
    u = []
    for name, lo, hi, log in ranges:
        v = min(max(point[name], lo), hi)
        u.append(math.log(v / lo) / math.log(hi / lo) if log else (v - lo) / (hi - lo))
    return np.clip(np.array(u), 0.0, 1.0)


def _from_unit(ranges, u: np.ndarray) -> dict:
    out = {}
    for (name, lo, hi, log), x in zip(ranges, u, strict=True):
        out[name] = float(lo * (hi / lo) ** x) if log else float(lo + (hi - lo) * x)
    return out


def _gains(point: dict, k_c: float, b_c: float, m: float) -> dict:
    """The controller keys of a point of the search."""
    w_p, w_f = point["omega_P"], point["omega_F"]
    k_p = m * w_p * w_p
    k_d = 2.0 * point["zeta_P"] * m * w_p
    k_f = m * w_f * w_f / k_c
    k_v = max(0.0, 2.0 * point["zeta_F"] * math.sqrt(k_f * k_c * m) - k_f * b_c)
    return {
        "k_p": k_p,
        "k_d": k_d,
        "force_bandwidth": w_f,
        "k_v": k_v,
        "x1_d_factor": point["x1_d_factor"],
        "gamma1_position": point["gamma1_position"],
        "gamma2_position": point["gamma2_position"],
        "margin": point["margin"],
    }


def _config_with(cfg: Config, gains: dict) -> Config:
    """``cfg`` with the controller keys of ``gains`` (every other synthesised key left free)."""
    ctl = replace(
        cfg.controller,
        k_f=None, x1_d=None, gamma1=None, gamma2=None, rho=None, P_f=None, **gains,
    )  # fmt: skip
    keys = {"controller.k_p", "controller.k_d", "controller.k_v"}
    return replace(cfg, controller=ctl, given=frozenset(cfg.given | keys))


def settling_run(d: Design, t_max: float) -> tuple[float | None, bool]:
    """The force's settling time from rest at the certified start, and whether the arm bounced.

    The start is (-0.9 d_cert, 0), or (-10 x1_d, 0) where K0 is unbounded; the
    run is the robot's sampled loop when the design's robot has a rate, else
    the exact loop (on the robot's contact model).

    Parameters
    ----------
    d : Design
        A design with a certified set.
    t_max : float
        Length of the run (s).

    Returns
    -------
    (float or None, bool)
        The time (s, from the start) after which the true force stays within
        2 % of f_c^d, None when it does not settle in the run; and the bounce.
    """
    cert = d.certified
    dist = 10.0 * d.x1_d if cert.unbounded else 0.9 * cert.distance
    p = d.loop_params()
    robot = d.robot
    if robot.rate is not None:
        r = run_robot(
            p, robot, (-dist, 0.0), 0, t_max=t_max, record=False, f_c_max=d.f_c_max,
            stop_on_bounce=True,
        )  # fmt: skip
        return r.settling_time, r.bounced
    res = simulate(
        p, (-dist, 0.0), 0, contact=robot.contact_model(d.k_c, d.b_c), t_max=t_max, dense=False,
        f_c_max=d.f_c_max,
    )  # fmt: skip
    return res.metrics.settling_time, res.metrics.bounced


def _evaluate(cfg, point, gains, limits, d: Design | None = None, full: bool = False) -> Candidate:
    """Design, damping and the settling run of one candidate (rate_min and verify: later)."""
    settling, damping_min = limits["settling_time"], limits["damping_min"]
    if d is None:
        try:
            d = design(_config_with(cfg, gains))
        except (ArithmeticError, ValueError) as e:
            return Candidate(point, gains, 0, CONSTRAINTS[0], f"the design failed: {e}")
    zeta = d.dynamics.force.zeta if d.dynamics is not None else math.nan
    c = Candidate(point, gains, 0, CONSTRAINTS[0], design=d, zeta_F=zeta)
    if not d.ok or d.certified is None:
        bad = [ch.name for ch in d.checks if not ch.passed] or ["no certified start"]
        return replace(c, detail=f"fails: {bad[0]}" + (f" (+{len(bad) - 1})" if bad[1:] else ""))
    if not zeta >= damping_min:
        c = replace(c, stage=1, failed=CONSTRAINTS[1], detail=f"zeta_F = {zeta:.3g}")
        if not full:
            return c
        try:  # the baseline: its settling is shown all the same
            t, bounced = settling_run(d, settling + 1.5)
        except (ArithmeticError, ValueError):
            return c
        return replace(c, settling_time=None if bounced else t, bounced=bounced)
    try:
        t, bounced = settling_run(d, settling + 1.5)
    except (ArithmeticError, ValueError) as e:
        return replace(c, stage=2, failed=CONSTRAINTS[2], detail=f"the run failed: {e}")
    c = replace(c, stage=2, failed=CONSTRAINTS[2], settling_time=t, bounced=bounced)
    if bounced:
        return replace(c, detail="bounces from the certified start", settling_time=None)
    if t is None or t > settling:
        shown = "does not settle" if t is None else f"settles in {t:.3g} s"
        return replace(c, stage=3, failed=CONSTRAINTS[3], detail=shown)
    rate_max = limits["rate_max"]
    if rate_max is None:
        return replace(c, stage=5, failed=CONSTRAINTS[5])
    c = replace(c, stage=4, failed=CONSTRAINTS[4])
    # rate_min's own test at rate / 2 (3 starts and 3 impacts): rate_min itself is for finalists
    checks, _ = robot_evidence(d, d.robot.at_rate(rate_max), n=3)
    bad = [ch.name for ch in checks[:2] if not ch.passed]
    if bad:
        return replace(c, stage=3, failed=CONSTRAINTS[4], detail=f"at {rate_max:g} Hz: {bad[0]}")
    return c


def _robot_point(d: Design) -> dict:
    """The searched parameters of a design (the file's own: the search's first point)."""
    m, k_c = d.mass, d.k_c
    w_p = math.sqrt(d.k_p / m)
    sup = d.x2_star_sup
    margin = 1.0 - d.x2_star / sup if sup and math.isfinite(sup) and sup > 0 else 0.1
    x1d_min = d.x1_d_min
    factor = d.x1_d / x1d_min if x1d_min and math.isfinite(x1d_min) and x1d_min > 0 else 2.0
    g1 = (d.gamma1 - d.gamma1_min) / (d.gamma1_max - d.gamma1_min) if d.gamma1_max else 0.86
    g2 = (d.gamma2 - d.gamma2_min) / (d.gamma2_max_switch - d.gamma2_min)
    return {
        "omega_P": w_p,
        "zeta_P": d.k_d / (2.0 * m * w_p),
        "omega_F": math.sqrt(d.k_f * k_c / m),
        "zeta_F": d.dynamics.force.zeta if d.dynamics is not None else 0.5,
        "x1_d_factor": factor,
        "gamma1_position": g1 if g1 == g1 else 0.86,
        "gamma2_position": g2 if g2 == g2 else 0.5,
        "margin": margin if margin == margin else 0.1,
    }


def _lhs(rng: np.random.Generator, n: int, dim: int) -> np.ndarray:
    """A Latin hypercube of n points in [0, 1]^dim."""
    cut = (np.arange(n)[:, None] + rng.random((n, dim))) / n
    for j in range(dim):
        cut[:, j] = cut[rng.permutation(n), j]
    return cut


def _pareto(feasible: list, objective: str) -> list:
    """The candidates no other beats on both the objective and the settling time (or d_cert)."""

    def axes(c):
        first = _score(c, objective)[0]
        if objective == "settling":
            return (first, c.d_cert if c.d_cert == c.d_cert else -math.inf)
        return (first, -c.settling_time)

    pts = sorted(feasible, key=lambda c: axes(c), reverse=True)
    front, best_second = [], -math.inf
    for c in pts:
        second = axes(c)[1]
        if second > best_second:
            front.append(c)
            best_second = second
    return front


def _thin(front: list, most: int) -> list:
    """At most ``most`` points of a front, evenly spread, its ends included."""
    if len(front) <= most:
        return list(front)
    idx = sorted({round(i * (len(front) - 1) / (most - 1)) for i in range(most)})
    return [front[i] for i in idx]


def tune(
    cfg: Config,
    *,
    objective: str = "distance",
    settling_time: float = DEFAULT_SETTLING_TIME,
    damping_min: float = DEFAULT_DAMPING_MIN,
    seed: int = 0,
    budget: int = DEFAULT_BUDGET,
    finalists: int = 6,
    pareto_points: int = 6,
    progress=None,
) -> TuneResult:
    """Choose the controller gains of a file's environment and robot (module docstring).

    Parameters
    ----------
    cfg : Config
        One surface (no box), with or without a robot.
    objective : str
        A key of :data:`OBJECTIVES`.
    settling_time : float
        The longest force settling time allowed (s), from the certified start.
    damping_min : float
        The least damping ratio zeta_F of the force loop.
    seed : int
        Seed of the Latin hypercube: one seed, one answer.
    budget : int
        Designs evaluated by the search (at least 10).
    finalists : int
        At most this many of the best candidates get rate_min and verify, best first.
    pareto_points : int
        At most this many Pareto points get rate_min (with a robot rate).
    progress : callable, optional
        ``progress(stage, done, total)``, stage ``"search"`` then ``"finalists"``.

    Returns
    -------
    TuneResult
    """
    if objective not in OBJECTIVES:
        raise ValueError(f"unknown objective {objective!r}; expected one of {list(OBJECTIVES)}")
    step = progress or (lambda stage, i, n: None)
    budget = max(int(budget), 10)
    rate = cfg.robot.rate
    limits = {
        "settling_time": settling_time,
        "damping_min": damping_min,
        "rate_max": None if rate is None else rate / 2.0,
    }
    ranges = _ranges(cfg, settling_time, damping_min)
    m, k_c, b_c = cfg.robot.mass, cfg.environment.k_c, cfg.environment.b_c

    base_d = design(cfg)
    base_point = _robot_point(base_d)
    baseline = _evaluate(cfg, base_point, _file_gains(base_d), limits, d=base_d, full=True)

    cache: dict[tuple, Candidate] = {}
    done = 0

    def evaluate(u: np.ndarray) -> Candidate:
        nonlocal done
        u = np.clip(u, 0.0, 1.0)
        key = tuple(np.round(u, 9))
        if key not in cache:
            point = _from_unit(ranges, u)
            cache[key] = _evaluate(cfg, point, _gains(point, k_c, b_c, m), limits)
            done += 1
            step("search", min(done, budget), budget)
        return cache[key]

    units: dict[int, np.ndarray] = {}
    rank = lambda c: _rank(c, objective)  # noqa: E731
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 23]))
    start = [_to_unit(ranges, base_point)]
    for u in start + list(_lhs(rng, max(int(0.4 * budget), 8), len(ranges))):
        units[id(evaluate(u))] = u
    # pattern search around the three best points
    steps = {}
    while done < budget:
        ordered = sorted(cache.values(), key=rank, reverse=True)
        moved = False
        for c in ordered[:3]:
            u0 = units[id(c)]
            key = tuple(np.round(u0, 9))
            h = steps.get(key, 0.1)
            if h < 1e-3:
                continue
            best, best_u = c, u0
            for j in range(len(ranges)):
                for sign in (1.0, -1.0):
                    if done >= budget:
                        break
                    u = u0.copy()
                    u[j] = min(max(u[j] + sign * h, 0.0), 1.0)
                    t = evaluate(u)
                    units.setdefault(id(t), np.clip(u, 0.0, 1.0))
                    if rank(t) > rank(best):
                        best, best_u = t, units[id(t)]
            if best is not c:
                steps[tuple(np.round(best_u, 9))] = h  # keep the step where it worked
                moved = True
            steps[key] = h / 2.0
            if done >= budget:
                break
        if not moved and all(
            steps.get(tuple(np.round(units[id(c)], 9)), 0.1) < 1e-3 for c in ordered[:3]
        ):
            # every best point is converged: a fresh random point keeps the budget working
            u = rng.random(len(ranges))
            units.setdefault(id(evaluate(u)), u)
    step("search", budget, budget)

    evaluated = list(cache.values())
    feasible = sorted(
        [c for c in evaluated if c.stage >= 4], key=lambda c: _score(c, objective), reverse=True
    )
    pareto = _pareto(feasible, objective)
    shown = _thin(pareto, pareto_points)
    todo = feasible[:finalists]
    total = len(todo) + (len(shown) if rate is not None else 0)
    k = 0
    rates: dict[int, float | None] = {}

    def rmin(c: Candidate) -> float | None:
        if id(c) not in rates:
            rates[id(c)] = rate_min(c.design).rate
        return rates[id(c)]

    tuned = None
    best = max(evaluated + [baseline], key=rank)
    too_slow: list[Candidate] = []  # finalists whose rate_min is above the limit
    for c in todo:
        k += 1
        step("finalists", k, total)
        if rate is not None:
            r = rmin(c)
            if r is None or r > limits["rate_max"]:
                too_slow.append(replace(c, rate_min=r, rate_min_done=True, detail=_rate_text(r)))
                continue
            c = replace(c, stage=5, failed=CONSTRAINTS[5], rate_min=r, rate_min_done=True)
        if _verifies(c.design):
            tuned = replace(c, stage=6, failed=None, detail="")
            break
        best = replace(c, stage=5, failed=CONSTRAINTS[5], detail="verify fails")
    if tuned is None and too_slow and best.stage <= 4:
        best = min(too_slow, key=lambda c: math.inf if c.rate_min is None else c.rate_min)
    if rate is not None:
        pts = []
        for c in shown:
            k += 1
            step("finalists", min(k, total), total)
            pts.append(replace(c, rate_min=rmin(c), rate_min_done=True))
        shown = pts
    baseline = _finish_baseline(baseline, base_d, limits)
    if tuned is not None:
        best = tuned
    binding = None if tuned is not None else _binding(best, evaluated, limits, objective)
    return TuneResult(
        objective, baseline, tuned, best, limits, done, shown, binding, int(seed), budget
    )


def _finish_baseline(c: Candidate, d: Design, limits: dict) -> Candidate:
    """The baseline through rate_min (with a robot) and verify, when it gets that far."""
    if not d.robot.ideal and d.certified is not None:
        c = replace(c, rate_min=rate_min(d).rate, rate_min_done=True)
    if c.stage == 4:
        r, top = c.rate_min, limits["rate_max"]
        if r is None or r > top:
            return replace(c, detail=_rate_text(r))
        c = replace(c, stage=5, failed=CONSTRAINTS[5])
    if c.stage == 5:
        ok = _verifies(d)
        c = replace(c, stage=6 if ok else 5, failed=None if ok else CONSTRAINTS[5])
    return c


def _rate_text(r: float | None) -> str:
    return "no rate up to the search's top works" if r is None else f"rate_min = {r:.4g} Hz"


def _verifies(d: Design) -> bool:
    """The design, written as a file (every controller key explicit), passes ``verify``."""
    cfg = config_from_mapping(d.to_config_mapping(), source="<tuned>")
    return verify(cfg).ok


def _file_gains(d: Design) -> dict:
    return {
        "k_p": d.k_p,
        "k_d": d.k_d,
        "k_f": d.k_f,
        "k_v": d.k_v,
        "x1_d": d.x1_d,
        "gamma1": d.gamma1,
        "gamma2": d.gamma2,
        "rho": d.rho,
    }


def _binding(best: Candidate, evaluated: list, limits: dict, objective: str) -> str:
    """The constraint that binds, named with the best value any candidate reached on it."""
    name = best.failed or CONSTRAINTS[0]
    if name == CONSTRAINTS[0]:
        fewest = min(
            (sum(not ch.passed for ch in c.design.checks) for c in evaluated if c.design),
            default=None,
        )
        return (
            f"design checks: no candidate passes every check of Section V; the fewest failing "
            f"were {fewest} ({best.detail})"
        )
    if name == CONSTRAINTS[1]:
        z = max((c.zeta_F for c in evaluated if c.stage >= 1), default=math.nan)
        return f"damping: zeta_F >= {limits['damping_min']:g}; the largest reached {z:.3g}"
    if name == CONSTRAINTS[2]:
        return "no bounce: every candidate that passes the design bounces from its certified start"
    if name == CONSTRAINTS[3]:
        ts = min(
            (c.settling_time for c in evaluated if c.stage >= 3 and c.settling_time), default=None
        )
        reached = (
            "none settled within the run" if ts is None else f"the shortest reached {ts:.4g} s"
        )
        return f"settling time <= {limits['settling_time']:g} s: {reached}"
    if name == CONSTRAINTS[4]:
        r = best.rate_min
        if not best.rate_min_done:
            reached = f"every candidate that settles fails on the loop at that rate ({best.detail})"
        elif r is None:
            reached = "no rate up to the search's top worked"
        else:
            reached = f"the lowest reached {r:.4g} Hz"
        return f"rate_min <= {limits['rate_max']:g} Hz (half the robot's rate): {reached}"
    return "verify: no finalist passes verify"
