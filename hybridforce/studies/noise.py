"""The noise study: Theorem 6.4 and Fig. 9, many sampled noisy runs per (law, sigma) cell.

Each cell runs ``runs`` noisy sampled loops of :mod:`hybridforce.simulation.sampled_batch`
together (the force noise sigma in N, the position noise sigma_x in mm) and
summarises bounces, switches, false detections, fast impacts and the force
error (:class:`NoiseResult`). Noise comes from
``numpy.random.default_rng(SeedSequence([seed, *key]))``, so a result depends
only on the seed and the cell's key, never on the machine or on ``jobs``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from hybridforce.core.model import LoopParams
from hybridforce.simulation.exact import run_exact
from hybridforce.simulation.robot_loop import simulate_robot
from hybridforce.simulation.sampled_batch import (
    SAMPLED_LAWS,
    SampledRuns,
    run_sampled,
    sampled_result,
)
from hybridforce.studies.executors import chunk_ranges, using

__all__ = [
    "CHUNK_RUNS",
    "NoiseResult",
    "cell_chunks",
    "noise_study",
    "noise_traces",
    "summarise",
    "traced_sigmas",
]


@dataclass(frozen=True)
class NoiseResult:
    """One (law, sigma) cell of a Monte Carlo study (forces in N).

    ``diverged_rate`` is the share of runs whose state became non-finite; their
    force statistics are NaN (null in JSON). ``impact_velocity_mean`` and
    ``impact_velocity_max`` are over the runs that reached the surface from
    x1 < 0 (mm/s; null when none did): a law that switches in free air hits
    harder.

    ``false_detection_runs`` counts the runs that switched to force control
    (q = 1) at least once while the true x1 < 0, before the surface or after
    leaving it; ``false_detections_mean`` is the mean number of such switches
    per run. ``impacts_above_x2_star`` counts the runs whose first impact
    velocity exceeded the design's x2* (None when no x2* was given): their
    landing is not certified.
    """

    law: str
    sigma: float
    sigma_x: float
    runs: int
    bounce_rate: float
    switches_mean: float
    switches_max: int
    force_error_mean: float
    force_error_sd: float
    peak_force_max: float
    exceed_rate: float | None
    diverged_rate: float = 0.0
    impact_velocity_mean: float | None = None
    impact_velocity_max: float | None = None
    false_detection_runs: int = 0
    false_detections_mean: float = 0.0
    impacts_above_x2_star: int | None = None

    @property
    def failed(self) -> bool:
        """The hybrid law bounced or diverged in this cell (the other laws are the comparison)."""
        return self.law == "hybrid" and (self.bounce_rate > 0 or self.diverged_rate > 0)

    def to_dict(self) -> dict:
        return dict(self.__dict__)


def summarise(
    law: str,
    sigma: float,
    sigma_x: float,
    r: SampledRuns,
    f_c_max: float | None,
    x2_star: float | None = None,
) -> NoiseResult:
    """Reduce the runs of one cell to its reported statistics (``x2_star``: the design's, mm/s).

    Parameters
    ----------
    law : str
        The cell's switching law.
    sigma, sigma_x : float
        The cell's force (N) and position (mm) noise levels.
    r : SampledRuns
        The cell's runs (all its chunks joined).
    f_c_max : float or None
        Force limit (N): ``exceed_rate`` is the share of runs whose peak force
        exceeds it; None leaves it None.
    x2_star : float, optional
        The design's certified impact velocity (mm/s): ``impacts_above_x2_star``
        counts the runs whose impact was faster; None (or not finite) leaves it None.

    Returns
    -------
    NoiseResult
        Rates and means over the cell's runs; ``force_error_mean`` and
        ``force_error_sd`` are the means over the runs of each run's error
        mean and sd over its last second (N).
    """
    n = len(r.bounces)
    fast = None
    if x2_star is not None and math.isfinite(x2_star):
        fast = int(np.sum(r.impact_velocity > x2_star))  # NaN (no impact) compares False
    return NoiseResult(
        law=law, sigma=sigma, sigma_x=sigma_x, runs=n, bounce_rate=float(np.mean(r.bounces > 0)),
        switches_mean=float(np.mean(r.switches)), switches_max=int(np.max(r.switches)),
        force_error_mean=float(np.mean(r.err_mean)), force_error_sd=float(np.mean(r.err_sd)),
        peak_force_max=float(np.max(r.peak_force)),
        exceed_rate=None if f_c_max is None else float(np.mean(r.peak_force > f_c_max)),
        diverged_rate=float(np.mean(r.diverged)),
        impact_velocity_mean=_finite_stat(np.mean, r.impact_velocity),
        impact_velocity_max=_finite_stat(np.max, r.impact_velocity),
        false_detection_runs=int(np.sum(r.free_air_switches > 0)),
        false_detections_mean=float(np.mean(r.free_air_switches)), impacts_above_x2_star=fast,
    )  # fmt: skip


def _finite_stat(stat, values: np.ndarray) -> float | None:
    """``stat`` over the finite entries, or None when there are none."""
    v = values[np.isfinite(values)]
    return float(stat(v)) if v.size else None


#: Most runs in one chunk of a noise cell. The vectorised loop pays a fixed cost per sample
#: (about 70 us) besides about 0.7 us per run and sample, so a chunk of this many runs
#: spends under 10 % on it, and lasts 0.1 s or more from 150 samples on. A cell of at
#: most this many runs is one chunk, seeded by SeedSequence([seed, law, sigma]); a larger
#: cell is cut into nearly equal chunks, chunk c seeded by that sequence's spawn(count)[c].
#: The chunks depend only on --runs: the result is the same on any executor.
CHUNK_RUNS = 1000


def cell_chunks(runs: int) -> list[tuple[int, int]]:
    """The (start, stop) runs of each chunk of one cell of ``runs`` runs (see :data:`CHUNK_RUNS`).

    Parameters
    ----------
    runs : int
        The cell's runs.

    Returns
    -------
    list of (int, int)
        Contiguous ranges covering ``range(runs)`` in order, each of at most
        :data:`CHUNK_RUNS` runs (the sizes differ by at most one); one range
        when ``runs`` <= :data:`CHUNK_RUNS`, none when ``runs`` is 0.
    """
    return chunk_ranges(runs, 1.0, target=float(CHUNK_RUNS))


def _cell(args) -> SampledRuns:
    """One chunk of one (law, sigma) cell: its runs, without traces (a task of the executor)."""
    p, x0, q0, law, sigma, sigma_x, runs, t_max, rate, seed, robot = args
    return run_sampled(
        p, x0, q0, law=law, runs=runs, t_max=t_max, rate=rate, sigma=sigma, sigma_x=sigma_x,
        seed=seed, robot=robot,
    )  # fmt: skip


def _join(parts: list[SampledRuns]) -> SampledRuns:
    """The runs of a cell's chunks, in chunk order, as one SampledRuns (traces of the first)."""
    if len(parts) == 1:
        return parts[0]
    per_run = (
        "bounces", "switches", "free_air_switches", "peak_force", "err_mean", "err_sd", "impact_velocity", "min_force",
        "final_x", "final_q", "diverged", "reached_j_max",
    )  # fmt: skip
    return replace(parts[0], **{k: np.concatenate([getattr(r, k) for r in parts]) for k in per_run})


def noise_study(
    p: LoopParams,
    sigmas,
    laws=("hybrid", "threshold", "disc"),
    *,
    runs: int = 100,
    x0=(-1.0, 0.0),
    q0: int = 0,
    sigma_x: float = 0.0,
    seed: int = 0,
    t_max: float = 10.0,
    rate: float = 1000.0,
    f_c_max: float | None = None,
    jobs: int = 1,
    progress=None,
    robot=None,
    executor=None,
    x2_star: float | None = None,
) -> list[NoiseResult]:
    """Monte Carlo over (law, sigma): every cell's runs advance together, in chunks.

    The noise of cell (law i, sigma j) is seeded by (seed, i, j), with i and j
    the indices in the *canonical* orders of ``SAMPLED_LAWS`` and ``sigmas``;
    a cell of more than :data:`CHUNK_RUNS` runs is cut into chunks, each
    seeded by a child of that sequence (``SeedSequence.spawn``), which run
    apart (across workers too). So results do not depend on ``jobs`` or the
    executor. ``robot`` adds the robot's sensor bias and filter, actuator
    limit and delay (:func:`run_sampled`). ``progress(done, total)`` counts
    runs; ``executor`` (:mod:`hybridforce.studies.executors`) wins over ``jobs``.
    ``x2_star`` (the design's certified impact velocity, mm/s) makes each cell
    count its impacts above it.

    Parameters
    ----------
    p : LoopParams
        The loop (a design's :meth:`~hybridforce.synthesis.design.Design.loop_params`).
    sigmas : sequence of float
        Force noise levels (N), one cell per law and level.
    laws : sequence of str
        Switching laws of :data:`~hybridforce.simulation.sampled_batch.SAMPLED_LAWS`.
    runs : int
        Runs per cell.
    x0 : (float, float)
        Initial state of every run (mm, mm/s).
    q0 : int
        Initial mode.
    sigma_x : float
        Position noise (mm), the same in every cell.
    seed : int
        Base seed of every cell's noise.
    t_max : float
        Run length (s).
    rate : float
        Controller rate (Hz).
    f_c_max : float or None
        Force limit (N) for each cell's ``exceed_rate``.
    jobs : int
        Local worker processes, when no ``executor`` is given.
    progress : callable, optional
        Called as ``progress(done, total)``, in runs, as chunks complete.
    robot : Robot, optional
        The robot's sensor, filter, actuator limit and delay (:func:`run_sampled`).
    executor : Executor, optional
        Where the chunks run (:mod:`hybridforce.studies.executors`); wins over ``jobs``.
    x2_star : float, optional
        The design's certified impact velocity (mm/s).

    Returns
    -------
    list of NoiseResult
        One per cell, laws outermost, each law's sigmas in the order given.
    """
    chunks, owner, sizes = [], [], []
    parts = cell_chunks(runs)
    cells = [(law, j, float(s)) for law in laws for j, s in enumerate(sigmas)]
    for c, (law, j, s) in enumerate(cells):
        seq = np.random.SeedSequence([int(seed), SAMPLED_LAWS.index(law), j])
        seqs = [seq] if len(parts) == 1 else seq.spawn(len(parts))
        for (a, b), sq in zip(parts, seqs):
            chunks.append((p, tuple(x0), q0, law, s, sigma_x, b - a, t_max, rate, sq, robot))
            owner.append(c)
            sizes.append(b - a)
    with using(executor, jobs) as ex:
        done = ex.map(_cell, chunks, progress, sizes)
    out: list[NoiseResult] = []
    for c, (law, _j, s) in enumerate(cells):
        r = _join([d for d, o in zip(done, owner) if o == c])
        out.append(summarise(law, s, sigma_x, r, f_c_max, x2_star))
    return out


def traced_sigmas(sigmas, sigma_x: float) -> list[float]:
    """The force-noise sds a noise figure draws a run of: every noisy one.

    Each sigma > 0, and sigma = 0 too when there is position noise (sigma_x > 0:
    that run is noisy as well); the noise-free run is drawn besides.

    Parameters
    ----------
    sigmas : sequence of float
        The study's force-noise sds (N).
    sigma_x : float
        Its position-noise sd (mm).

    Returns
    -------
    list of float
    """
    return [float(s) for s in sigmas if s > 0 or sigma_x > 0]


def noise_traces(
    p: LoopParams,
    sigmas,
    x0,
    q0: int,
    t_max: float,
    rate: float,
    sigma_x: float,
    seed: int,
    robot=None,
):
    """The runs a noise figure draws: one hybrid run per noisy sigma (:func:`traced_sigmas`), and the noise-free run.

    The loop is the study's: the paper's loop sampled at ``rate`` and the
    exact noise-free run, or with ``robot`` the robot's loop (its mass,
    sensor, filter, delay and actuator, at ``rate``), with and without noise.

    Parameters
    ----------
    p : LoopParams
        The loop.
    sigmas : sequence of float
        Force noise levels (N); zero is left out of the traces unless sigma_x > 0.
    x0 : (float, float)
        Initial state.
    q0 : int
        Initial mode.
    t_max, rate, sigma_x : float
        Run length (s), controller rate (Hz), position noise (mm).
    seed : int
        Noise seed.
    robot : Robot, optional
        The robot of the study (:func:`noise_study`'s ``robot``).

    Returns
    -------
    (list of SimulationResult, SimulationResult)
        The noisy traces and the noise-free run.
    """

    if robot is not None:
        rb = robot.at_rate(rate)
        run = lambda s, sx: simulate_robot(  # noqa: E731
            p, rb, x0, q0, law="hybrid", t_max=t_max, sigma=s, sigma_x=sx, seed=seed,
        )  # fmt: skip
        return [run(s, sigma_x) for s in traced_sigmas(sigmas, sigma_x)], run(0.0, 0.0)

    traces = [
        sampled_result(p, x0, q0, "hybrid", t_max, rate, s, sigma_x, seed)
        for s in traced_sigmas(sigmas, sigma_x)
    ]
    return traces, run_exact(p, x0, q0, t_max=t_max)
