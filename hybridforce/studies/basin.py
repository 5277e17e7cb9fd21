"""Grids of initial states: where does H_cl reach the set-point without bouncing?

:func:`basin` simulates the closed loop (exact, closed form) from every point
of a grid of initial states (x1, x2) with a fixed q0 (:class:`Grid`: N x N,
or with columns of its own on the contact side x1 >= 0), and sets the
outcome against the certified estimates of the design. The exact runs go
through the batched engine (:mod:`hybridforce.simulation.batch`), blocks of grid rows
at once, verdict by verdict equal to the scalar engine (:func:`_row`, kept as
the reference; the robot's sampled loop still runs a row at a time):

* q0 = 0, hybrid law: K0, the starts x1 < 0 whose position-controlled free
  flight (kappa_P, no contact) reaches the surface x1 = 0 at an impact
  velocity in [0, x2*], together with the surface points (0, x2), 0 <= x2 <= x2*
  (Remark 5.2, Theorem 6.3). Along the x1 axis this is [-d_cert, 0), with
  d_cert from :func:`~hybridforce.synthesis.certify.certified_distance`.
* q0 = 1, either law: L_VF(r_max) = {x : V_F(x) <= r_max} (Lemma 5.1, method.md §3).
* q0 = 0, disc. law: no certified set (Section III's law has none). K0 of
  H_c is still computed, for comparison only.

A certificate is used only when the design passes every check; otherwise the
certified set is empty and :attr:`BasinResult.certificate` says why.

A run is *converged* when it ended inside a certified invariant set (the early
stop of :func:`~hybridforce.studies.frontier.stop_for`, termination ``settled``) or,
at t_max, q = 1 and the state is within ``tol`` (relative to x1_F) of the
equilibrium (x1_F, 0): |x1 - x1_F| <= tol x1_F and |x2| <= tol x1_F (per s).

References
----------
R. Carloni, R. G. Sanfelice, A. R. Teel, C. Melchiorri, "A Hybrid Control
Strategy for Robust Contact Detection and Force Regulation", Remark 5.2 and
Theorem 6.3.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from hybridforce.core.laws import law_parameters, switching_law
from hybridforce.simulation.batch import run_batch
from hybridforce.simulation.driver import verdict
from hybridforce.simulation.results import Termination
from hybridforce.simulation.sampled_batch import run_sampled
from hybridforce.studies.executors import chunk_ranges, using
from hybridforce.studies.frontier import stop_for
from hybridforce.studies.robotcheck import steady_force
from hybridforce.synthesis.certify import (
    certified_distance,
    in_K0,
    in_K0_array,
    in_level_set,
    in_level_set_array,
)

__all__ = [
    "BLOCK",
    "CSV_COLUMNS",
    "LAWS",
    "RANGE_LIMIT",
    "BasinResult",
    "Grid",
    "basin",
    "basin_doc",
    "basins",
    "certificate_valid",
    "default_grid",
    "parse_range",
]

#: Estimated costs (s), for chunk sizes only: one exact start; per sample of a sampled row,
#: its fixed part and its part per start (measured on the 2-core project machine).
_BATCH_START_COST = 3e-6  # one start of a block on the batched engine
_SAMPLE_COST = 70e-6
_SAMPLED_COST = 1e-6


#: The pair that ``--law both`` compares (Section III against H_c); any registered law runs.
LAWS = ("hybrid", "disc")


@dataclass(frozen=True)
class Grid:
    """A grid of starts: x1 in [x1[0], x1[1]] (mm), x2 in [x2[0], x2[1]] (mm/s), both ends included.

    With ``n_contact`` = 0 it is N x N, evenly spaced. With ``n_contact`` = M
    >= 2 and a range A < 0 < B, the contact side gets a resolution of its own:
    x1 has N evenly spaced columns on [A, 0) and M on [0, B] (the surface
    x1 = 0 included), N + M in all; x2 keeps its N rows. ``n_contact`` has no
    effect on a range that does not cross the surface.
    """

    x1: tuple[float, float]
    x2: tuple[float, float]
    n: int
    n_contact: int = 0

    def __post_init__(self):
        for name, (a, b) in (("x1", self.x1), ("x2", self.x2)):
            if not (math.isfinite(a) and math.isfinite(b)) or not a < b:
                raise ValueError(
                    f"{name}: expected a range A..B with finite A < B, found {a:g}..{b:g}"
                )
        if int(self.n) != self.n or self.n < 2:
            raise ValueError(f"n: expected a whole number >= 2, found {self.n}")
        m = self.n_contact
        if int(m) != m or m < 0 or m == 1:
            raise ValueError(f"n_contact: expected 0 or a whole number >= 2, found {m}")

    @property
    def split(self) -> bool:
        """Whether the contact side x1 >= 0 has its own columns (``n_contact`` > 0 and A < 0 < B)."""
        return self.n_contact > 0 and self.x1[0] < 0.0 < self.x1[1]

    @property
    def columns(self) -> int:
        """Number of x1 values: N, or N + M when split."""
        return self.n + self.n_contact if self.split else self.n

    def axes(self) -> tuple[np.ndarray, np.ndarray]:
        """The grid values (x1 (columns,), x2 (n,)); split, the free side then the contact side."""
        x2 = np.linspace(*self.x2, self.n)
        if not self.split:
            return np.linspace(*self.x1, self.n), x2
        free = np.linspace(self.x1[0], 0.0, self.n, endpoint=False)
        return np.concatenate([free, np.linspace(0.0, self.x1[1], self.n_contact)]), x2

    def describe(self) -> str:
        """The grid's shape in words: ``50 x 50 grid``, or ``50 rows x (50 + 50) columns (x1 < 0 | x1 >= 0)``."""
        if not self.split:
            return f"{self.n} x {self.n} grid"
        return f"{self.n} rows x ({self.n} + {self.n_contact}) columns (x1 < 0 | x1 >= 0)"

    def to_dict(self) -> dict:
        return {
            "x1": list(self.x1),
            "x2": list(self.x2),
            "n": self.n,
            "n_contact": self.n_contact if self.split else 0,
        }


RANGE_LIMIT = 1e6
"""Largest |A|, |B| of a grid range (mm, mm/s): the supported range of a start."""


def parse_range(text: str, what: str, limit: float = RANGE_LIMIT) -> tuple[float, float]:
    """'A..B' -> (A, B) with finite A < B inside [-limit, limit]; ValueError naming ``what`` otherwise.

    Parameters
    ----------
    text : str
        The range, ``A..B`` (e.g. ``-5..1``).
    what : str
        The option's name, to begin each error message (e.g. ``--x1``).
    limit : float
        Largest |A| and |B| accepted (mm or mm/s).

    Returns
    -------
    (float, float)
        A and B.

    Raises
    ------
    ValueError
        When ``text`` is not two numbers joined by ``..``, a bound is not
        finite, A >= B, or the range leaves [-limit, limit].
    """
    parts = text.split("..")
    try:
        if len(parts) != 2:
            raise ValueError
        a, b = float(parts[0]), float(parts[1])
    except ValueError:
        raise ValueError(f"{what}: expected a range A..B (e.g. -5..1), found {text!r}") from None
    if not (math.isfinite(a) and math.isfinite(b)):
        raise ValueError(f"{what}: expected finite numbers, found {text!r}")
    if not a < b:
        raise ValueError(f"{what}: expected A < B, found {text!r}")
    if not (abs(a) <= limit and abs(b) <= limit):
        bound = f"{limit:g}".replace("e+0", "e").replace("e+", "e")
        raise ValueError(f"{what}: expected a range inside [-{bound}, {bound}], found {text!r}")
    return a, b


def certificate_valid(design) -> bool:
    """True when the design's certified sets can be trusted: every check passes.

    Parameters
    ----------
    design : Design
        The design.

    Returns
    -------
    bool
        True when ``design.ok`` and r_max and x2* are both finite and positive.
    """
    return (
        bool(design.ok)
        and math.isfinite(design.r_max)
        and design.r_max > 0
        and math.isfinite(design.x2_star)
        and design.x2_star > 0
    )


def default_grid(design, q0: int = 0, n: int = 50, n_contact: int = 0) -> Grid:
    """x1 in [-2 d_cert, 2 x1_F], x2 in [-2 x2*, 2 x2*] (widened to hold L_VF(r_max) for q0 = 1).

    ``n`` points per axis; ``n_contact`` > 0 gives the contact side x1 >= 0
    columns of its own (:class:`Grid`).

    Parameters
    ----------
    design : Design
        The design: d_cert is the certified distance of its free flight at
        x2*. Where x2* is not a positive number 5 mm/s stands in for it, and
        where d_cert is not a positive number, max(1, x1_d) mm.
    q0 : int
        The initial mode of the grid's runs; for 1 the x2 range is widened
        to 1.2 times the half-height of L_VF(r_max) when that is larger.
    n : int
        Points per axis (N), >= 2.
    n_contact : int
        Columns on the contact side (M): 0, or >= 2.

    Returns
    -------
    Grid
        The grid.
    """
    x2s = design.x2_star if math.isfinite(design.x2_star) and design.x2_star > 0 else 5.0
    try:
        dc = certified_distance(design.loop_params(), x2s).distance
    except (ValueError, ArithmeticError):
        dc = math.nan
    if not (math.isfinite(dc) and dc > 0):
        dc = max(1.0, design.x1_d)
    x2_hi = 2.0 * x2s
    if q0 == 1 and math.isfinite(design.r_max) and design.r_max > 0:
        P = design.P_f
        det = float(P[0, 0] * P[1, 1] - P[0, 1] ** 2)
        if det > 0:
            x2_hi = max(x2_hi, 1.2 * math.sqrt(design.r_max * P[0, 0] / det))
    return Grid((-2.0 * dc, 2.0 * design.x1_F), (-x2_hi, x2_hi), n, n_contact)


@dataclass(frozen=True)
class _Job:
    """Everything one worker needs for one grid row (picklable)."""

    params: object
    law: str
    q0: int
    x1: tuple[float, ...]
    x2: float  # the row's x2; a block (below) holds several rows
    t_max: float
    j_max: int
    tol: float
    stop: object
    x1_F: float
    x2_star: float
    P: np.ndarray
    r_max: float
    certify: str  # "K0", "L_VF", or ""
    reference: str  # the set computed for comparison only, or ""
    robot: object = None  # a Robot with a rate: the row runs on the sampled loop, vectorised
    x1_target: float = math.nan  # where a sampled run settles (the biased steady force / k_c)
    rows: tuple[float, ...] = ()  # x2 of every row of a block: run together on the batched engine


#: Starts per block of rows on the batched exact engine (numpy arrays of this size stay in cache).
BLOCK = 16384


def _block(job: _Job) -> list[tuple[list[bool], list[int], list[bool], list[bool], list[bool]]]:
    """Simulate a block of grid rows at once on the batched exact engine (:mod:`hybridforce.simulation.batch`).

    Every start of the block advances together; the outcome is, start by
    start, that of :func:`_row` (the scalar engine), which it falls back on
    for any start the batch cannot decide (``batch.run_batch``).
    """
    p = job.params
    xs = np.asarray(job.x1, dtype=float)
    ys = np.asarray(job.rows, dtype=float)
    X1 = np.tile(xs, ys.size)
    X2 = np.repeat(ys, xs.size)
    r = run_batch(
        p, np.column_stack([X1, X2]), job.q0, law=job.law, t_max=job.t_max, j_max=job.j_max,
        stop=job.stop,
    )  # fmt: skip
    term = r.termination
    fx1, fx2 = r.final_x[:, 0], r.final_x[:, 1]
    settled = term == Termination.SETTLED.code
    at_end = term == Termination.T_MAX.code
    conv = settled | (
        at_end
        & (r.final_q == 1)
        & (np.abs(fx1 - job.x1_F) <= job.tol * job.x1_F)
        & (np.abs(fx2) <= job.tol * job.x1_F)
    )
    sets = {}
    for name in {job.certify, job.reference} - {""}:
        if name == "K0":
            sets[name] = in_K0_array(p, job.x2_star, X1, X2)
        else:
            sets[name] = in_level_set_array(job.P, job.x1_F, job.r_max, X1, X2)
    none = np.zeros(X1.size, dtype=bool)
    cert, ref = sets.get(job.certify, none), sets.get(job.reference, none)
    n = xs.size
    out = []
    for k in range(ys.size):
        sl = slice(k * n, (k + 1) * n)
        out.append(
            (
                r.bounced[sl].tolist(), r.jumps[sl].tolist(), conv[sl].tolist(),
                cert[sl].tolist(), ref[sl].tolist(),
            )
        )  # fmt: skip
    return out


def _row(job: _Job) -> tuple[list[bool], list[int], list[bool], list[bool], list[bool]]:
    """Simulate one grid row: (bounced, jumps, converged, certified, reference set)."""
    b, j, c, cert, ref = [], [], [], [], []
    p = job.params
    if job.robot is not None:
        return _row_sampled(job)
    for x1 in job.x1:
        run = verdict(
            p,
            (float(x1), float(job.x2)),
            job.q0,
            law=job.law,
            t_max=job.t_max,
            j_max=job.j_max,
            stop=job.stop,
        )
        term, (fx1, fx2) = run.termination, run.final_state
        conv = term == "settled" or (
            term == "t_max"
            and run.final_q == 1
            and abs(fx1 - job.x1_F) <= job.tol * job.x1_F
            and abs(fx2) <= job.tol * job.x1_F
        )
        b.append(run.bounced)
        j.append(int(run.jumps))
        c.append(bool(conv))
        inside = _inside(job, x1)
        cert.append(inside[0])
        ref.append(inside[1])
    return b, j, c, cert, ref


def _inside(job: _Job, x1: float) -> tuple[bool, bool]:
    """Whether the start (x1, job.x2) lies in the certified set and in the reference set."""
    sets = {}
    for name in {job.certify, job.reference} - {""}:
        if name == "K0":
            sets[name] = in_K0(job.params, job.x2_star, x1, job.x2)
        else:
            sets[name] = bool(in_level_set(job.P, job.x1_F, job.r_max, x1, job.x2))
    return sets.get(job.certify, False), sets.get(job.reference, False)


def _rows(jobs: list[_Job]) -> list:
    """One chunk of grid rows (a task of the executor): blocks of rows on the batched exact
    engine, or sampled rows one at a time."""
    out = []
    for j in jobs:
        out.extend(_block(j) if j.rows else [_row(j)])
    return out


def _row_sampled(job: _Job) -> tuple[list[bool], list[int], list[bool], list[bool], list[bool]]:
    """One grid row on the robot's sampled loop, every start of the row advancing together."""

    p = job.params
    x0 = np.column_stack([np.asarray(job.x1, dtype=float), np.full(len(job.x1), job.x2)])
    r = run_sampled(
        p, x0, job.q0, law=job.law, runs=len(job.x1), t_max=job.t_max, rate=job.robot.rate,
        robot=job.robot,
    )  # fmt: skip
    fx1, fx2 = r.final_x[:, 0], r.final_x[:, 1]
    tgt = job.x1_target
    conv = (
        (r.final_q == 1)
        & (np.abs(fx1 - tgt) <= job.tol * job.x1_F)
        & (np.abs(fx2) <= job.tol * job.x1_F)
    )
    inside = [_inside(job, x1) for x1 in job.x1]
    cert, ref = [a for a, _ in inside], [b for _, b in inside]
    bounced = (r.bounces > 0).tolist()
    return bounced, r.switches.astype(int).tolist(), (conv & ~r.diverged).tolist(), cert, ref


@dataclass(frozen=True, eq=False)
class BasinResult:
    """Outcome of every grid point for one law; arrays have shape (n, columns), rows x2, columns x1.

    ``certificate`` names the certified set used (``K0``, ``L_VF(r_max)``) or
    says why there is none; ``reference`` is a set drawn for comparison only
    (K0 of H_c, for the disc. law with q0 = 0), with mask ``reference_mask``.
    """

    law: str
    q0: int
    grid: Grid
    x1: np.ndarray
    x2: np.ndarray
    bounced: np.ndarray
    jumps: np.ndarray
    converged: np.ndarray
    certified: np.ndarray
    certificate: str
    reference: str
    reference_mask: np.ndarray
    t_max: float
    tol: float
    #: How the starts ran: "exact" (the continuous loop) or "sampled at R Hz" (the robot's loop).
    method: str = "exact"

    @property
    def no_bounce_fraction(self) -> float:
        return float(np.mean(~self.bounced))

    @property
    def success_fraction(self) -> float:
        """Share of starts that reach the set-point without bouncing."""
        return float(np.mean(~self.bounced & self.converged))

    @property
    def converged_fraction(self) -> float:
        return float(np.mean(self.converged))

    @property
    def certified_fraction(self) -> float:
        return float(np.mean(self.certified))

    @property
    def certified_bounced(self) -> int:
        """Certified starts that bounced: a defect of the design or of the code."""
        return int(np.sum(self.certified & self.bounced))

    @property
    def certified_not_converged(self) -> int:
        """Certified starts that did not reach the set-point: also a defect."""
        return int(np.sum(self.certified & ~self.converged))

    @property
    def defect(self) -> bool:
        return self.certified_bounced > 0 or self.certified_not_converged > 0

    def defect_points(self, limit: int = 5) -> list[tuple[float, float]]:
        """Up to ``limit`` certified starts (x1, x2) that bounced or did not converge."""
        iy, ix = np.nonzero(self.certified & (self.bounced | ~self.converged))
        return [(float(self.x1[i]), float(self.x2[k])) for k, i in list(zip(iy, ix))[:limit]]

    def summary(self) -> dict:
        return {
            "law": self.law,
            "no_bounce_fraction": self.no_bounce_fraction,
            "success_fraction": self.success_fraction,
            "converged_fraction": self.converged_fraction,
            "certified_fraction": self.certified_fraction,
            "certified_set": self.certificate,
            "certified_points": int(np.sum(self.certified)),
            "certified_bounced": self.certified_bounced,
            "certified_not_converged": self.certified_not_converged,
            "defect": self.defect,
            "defect_points": [list(x) for x in self.defect_points()],
        }

    def csv_rows(self):
        """(x1, x2, bounced, jumps, converged, certified, law) for every grid point, x2 outer."""
        for k, x2 in enumerate(self.x2):
            for i, x1 in enumerate(self.x1):
                yield (
                    float(x1),
                    float(x2),
                    int(self.bounced[k, i]),
                    int(self.jumps[k, i]),
                    int(self.converged[k, i]),
                    int(self.certified[k, i]),
                    self.law,
                )


CSV_COLUMNS = ("x1", "x2", "bounced", "jumps", "converged", "certified", "law")


def basin(
    design,
    grid: Grid,
    law: str = "hybrid",
    q0: int = 0,
    *,
    t_max: float = 20.0,
    j_max: int = 1000,
    tol: float = 1e-3,
    jobs: int = 1,
    progress: Callable[[int, int], None] | None = None,
    robot=None,
    executor=None,
) -> BasinResult:
    """Simulate H_cl from every point of ``grid`` and classify the outcome.

    Parameters
    ----------
    design : Design
        The controller (:func:`~hybridforce.synthesis.design.design`).
    grid : Grid
        Initial states x1 (mm), x2 (mm/s).
    law : {"hybrid", "disc"}
    q0 : {0, 1}
        Initial logic state of every run.
    t_max : float
        Final time of each run (s); runs stop earlier inside a certified invariant set.
    j_max : int
        Jump limit (a run that reaches it is not converged).
    tol : float
        Convergence tolerance, relative to x1_F.
    jobs : int
        Worker processes (chunks of grid rows in parallel); the result does not depend on it.
    progress : callable, optional
        progress(done_rows, total_rows), as chunks of rows complete.
    robot : Robot, optional
        With a rate: run every start on the robot's sampled loop (noise-free,
        its filter, bias, delay, actuator limit and mass; Kelvin-Voigt
        contact), a grid row at a time, vectorised. A run converges to the
        steady force of the biased sensor. The certified sets stay those of
        the design (the ideal loop).
    executor : Executor, optional
        Where the chunks of rows run (:mod:`hybridforce.studies.executors`); wins over ``jobs``.

    Returns
    -------
    BasinResult
    """
    sw = switching_law(law, design.loop_params())  # any registered law; ValueError names the rest
    if q0 not in (0, 1):
        raise ValueError(f"q0: expected 0 or 1, found {q0}")
    valid = certificate_valid(design)
    if q0 == 1:
        # L_VF(r_max) is certified only for a law that stays in force control inside it
        ok = valid and sw.force_floor() is not None
        certify, ref = ("L_VF", "") if ok else ("", "L_VF" if valid else "")
    elif law == "hybrid":
        certify, ref = ("K0", "") if valid else ("", "")
    else:
        certify, ref = "", ("K0" if valid else "")
    if not valid:
        failed = [c.name for c in design.checks if not c.passed]
        certificate = (
            "none: the design fails its checks (" + ", ".join(failed) + ")"
            if failed
            else "none: r_max or x2* is not positive"
        )
    elif certify == "K0":
        certificate = "K0: free flight (kappa_P) reaches x1 = 0 at impact velocity in [0, x2*]"
    elif certify == "L_VF":
        certificate = "L_VF(r_max): V_F(x) <= r_max"
    elif q0 == 1:
        certificate = (
            f"none: {sw.noun} can leave force control inside L_VF(r_max) (shown for comparison)"
        )
    else:
        certificate = (
            f"none: {sw.noun} has no certified set for q0 = 0 (K0 of H_c shown for comparison)"
        )
    reference = {"K0": "K0 of H_c (comparison only)", "L_VF": "L_VF(r_max) (comparison only)"}.get(
        ref, ""
    )
    stop = stop_for(design, law) if valid else None
    x1_target = design.x1_F
    if robot is not None and robot.rate is not None:
        if robot.contact != "kelvin-voigt":
            raise ValueError(
                f"the sampled basin supports kelvin-voigt contact only, not {robot.contact!r}"
            )

        x1_target = steady_force(design, robot) / design.k_c
    else:
        robot = None
    xs, ys = grid.axes()
    p = design.loop_params()
    base = dict(
        params=p, law=law, q0=q0, x1=tuple(float(v) for v in xs), t_max=t_max, j_max=j_max, tol=tol, stop=stop,
        x1_F=design.x1_F, x2_star=design.x2_star, P=np.asarray(design.P_f, dtype=float), r_max=design.r_max,
        certify=certify, reference=ref, robot=robot, x1_target=x1_target,
    )  # fmt: skip
    if robot is None:
        # the batched exact engine: blocks of rows (at most BLOCK starts) inside each chunk
        per_row = len(xs) * _BATCH_START_COST
        per = max(1, BLOCK // len(xs))
        parts = chunk_ranges(len(ys), per_row)
        work = [
            [
                _Job(
                    x2=float(ys[i]), rows=tuple(float(y) for y in ys[i : min(i + per, hi)]), **base
                )
                for i in range(lo, hi, per)
            ]
            for lo, hi in parts
        ]
    else:  # a row advances together: a fixed cost per sample, and one per start
        per_row = t_max * robot.rate * (_SAMPLE_COST + len(xs) * _SAMPLED_COST)
        parts = chunk_ranges(len(ys), per_row)
        work = [[_Job(x2=float(ys[i]), **base) for i in range(lo, hi)] for lo, hi in parts]
    with using(executor, jobs) as ex:
        chunks = ex.map(_rows, work, progress, [hi - lo for lo, hi in parts])
    rows = [r for chunk in chunks for r in chunk]
    arr = lambda i, dt: np.array([r[i] for r in rows], dtype=dt)  # noqa: E731
    return BasinResult(
        law=law, q0=q0, grid=grid, x1=xs, x2=ys, bounced=arr(0, bool), jumps=arr(1, int), converged=arr(2, bool),
        certified=arr(3, bool), certificate=certificate, reference=reference, reference_mask=arr(4, bool), t_max=t_max, tol=tol,
        method="exact" if robot is None or robot.rate is None else f"sampled at {robot.rate:g} Hz",
    )  # fmt: skip


def basins(design, grid: Grid, laws: Sequence[str], q0: int = 0, **kw) -> list[BasinResult]:
    """:func:`basin` for each law in ``laws``.

    Parameters
    ----------
    design : Design
        The controller.
    grid : Grid
        Initial states x1 (mm), x2 (mm/s).
    laws : sequence of str
        The switching laws, one basin each.
    q0 : int
        Initial logic state of every run, 0 or 1.
    **kw
        Keyword arguments of :func:`basin` (t_max, j_max, tol, jobs,
        progress, robot, executor).

    Returns
    -------
    list of BasinResult
        One per law, in the order of ``laws``.
    """
    return [basin(design, grid, law, q0, **kw) for law in laws]


def basin_doc(design, results: Sequence[BasinResult]) -> dict:
    """The JSON document of ``hforce basin``.

    The top level describes the whole run: with one law, that law's numbers;
    with both (``law`` is then ``"both"``), fractions over every run of every
    law, counts summed over the laws and ``certified_set`` naming each law's
    set. ``by_law`` has each law's own numbers.

    Parameters
    ----------
    design : Design
        The design the basins were computed for (its source, controller and
        law parameters go into the document).
    results : sequence of BasinResult
        The basins, one per law, on the same grid, q0, t_max and tol (the
        first one's are reported); at least one.

    Returns
    -------
    dict
        The document: source, controller, grid, q0, t_max, converged_tol,
        law (one law's name, ``"both"`` for hybrid and disc, else the names
        joined by commas), the no-bounce, success and certified fractions,
        certified_set, certified_bounced, certified_not_converged, defect, by_law.
    """
    first = results[0]
    summaries = [r.summary() for r in results]
    runs = [r.bounced.size for r in results]

    def share(key: str) -> float:
        return sum(s[key] * n for s, n in zip(summaries, runs)) / sum(runs)

    if len(results) == 1:
        law, certified_set = first.law, summaries[0]["certified_set"]
    else:
        law = "both" if {r.law for r in results} == set(LAWS) else ",".join(r.law for r in results)
        certified_set = "; ".join(f"{s['law']}: {s['certified_set']}" for s in summaries)
    return {
        "source": design.source,
        "controller": {
            **design.controller_dict(),
            **law_parameters(design.loop_params(), [r.law for r in results]),
        },
        "grid": first.grid.to_dict(),
        "q0": first.q0,
        "t_max": first.t_max,
        "converged_tol": first.tol,
        "law": law,
        "no_bounce_fraction": share("no_bounce_fraction"),
        "success_fraction": share("success_fraction"),
        "certified_fraction": share("certified_fraction"),
        "certified_set": certified_set,
        "certified_bounced": sum(s["certified_bounced"] for s in summaries),
        "certified_not_converged": sum(s["certified_not_converged"] for s in summaries),
        "defect": any(r.defect for r in results),
        "by_law": {r.law: s for r, s in zip(results, summaries)},
    }
