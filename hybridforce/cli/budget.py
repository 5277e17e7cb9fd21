"""What a request may cost: supported ranges, sample and memory budgets, the executor of --jobs.

Every limit is checked up front, before any work starts (docs/reliability.md):
a request past one exits 2 with a message naming the option to change.
"""

from __future__ import annotations

from hybridforce.cli.console import fail, num

__all__ = [
    "BASIN_CSV_PER_POINT",
    "BASIN_PER_POINT",
    "BASIN_PLOT_PER_POINT",
    "PLOT_FIXED",
    "CSV_PER_SAMPLE",
    "JOBS_LIMIT",
    "J_MAX_LIMIT",
    "NOISE_PER_CELL",
    "NOISE_PER_KEPT_RUN",
    "NOISE_PER_RUN",
    "PER_WORKER",
    "PLOT_PER_SAMPLE",
    "RATE_LIMIT",
    "ROBOT_PER_ENTRY",
    "SAMPLED_PER_SAMPLE",
    "SAMPLES_LIMIT",
    "SCHEDULER_TIMEOUT_ENV",
    "SWEEP_PER_ROW",
    "SWEEP_PLOT_PER_ROW",
    "SWEEP_SAMPLES_LIMIT",
    "T_MAX_IVP_LIMIT",
    "T_MAX_LIMIT",
    "VERIFY_PER_RUN",
    "WAIT_LIMIT",
    "WORKER_TIMEOUT_ENV",
    "X_LIMIT",
    "Budget",
    "bytes_text",
    "check_jobs",
    "executor",
    "samples",
    "seconds_from_env",
    "workers",
]

# ---------------------------------------------------------------------------
# supported ranges of the options, and resource limits (docs/reliability.md)

X_LIMIT = 1e6  # mm and mm/s: |x1|, |x2| of a start or a basin range
T_MAX_LIMIT = 1e4  # s: any --t-max
T_MAX_IVP_LIMIT = 1e3  # s: --method ivp costs about 7 ms of solve_ivp per simulated second
RATE_LIMIT = 1e6  # Hz: --rate
SAMPLES_LIMIT = 10_000_000  # samples per sampled run, t_max * rate (about 10 min of one run)
SWEEP_SAMPLES_LIMIT = 100_000  # samples per sampled frontier run (a Table I row: about a minute)
MUJOCO_STEPS_LIMIT = 50_000_000  # MuJoCo physics steps of one run (2-5 us each: a few minutes)
J_MAX_LIMIT = 100_000  # --j-max; the exact simulator's work and memory grow with it
JOBS_LIMIT = 256  # --jobs

# Memory estimates (bytes), measured with some margin on the 2-core project machine.
NOISE_PER_RUN = 400  # state arrays of one run of a chunk of a cell, while the chunk runs
NOISE_PER_KEPT_RUN = 128  # one run's outcome, kept until its cell is summarised
NOISE_PER_CELL = 4096  # one (law, sigma) result
SAMPLED_PER_SAMPLE = 120  # one sample of a kept trace (a dense output: --csv, --plot)
CSV_PER_SAMPLE = (
    170  # one CSV row, as text and while it is built (with a kept trace: 284 B measured)
)
PLOT_PER_SAMPLE = 120  # one plotted sample
BASIN_PER_POINT = 60  # one grid point's outcome (54-63 B measured at 7.2e5 and 2e6 runs)
BASIN_CSV_PER_POINT = 95  # its row of --csv, as written (88-100 B measured)
BASIN_PLOT_PER_POINT = 65  # its share of the --plot figure's arrays
PLOT_FIXED = 40 << 20  # matplotlib and one figure, whatever the size of the study
VERIFY_PER_RUN = 256  # one sampled impact or start, worst case (every run listed as failing)
SWEEP_PER_ROW = 64 << 10  # one Table I row
SWEEP_PLOT_PER_ROW = 8 << 20  # one Fig. 8 trajectory with dense output, drawn
PER_WORKER = 64 << 20  # one worker process of --jobs
ROBOT_PER_ENTRY = 40  # one entry of the robot's moving average or delay line (a float in a deque)


def bytes_text(n: float) -> str:
    """1.5 GiB, 300 MiB, 7.3 TiB."""
    for unit, size in (("TiB", 1 << 40), ("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n:.0f} B"


class Budget:
    """The memory a request needs, estimated up front from its sizes, against --max-memory."""

    def __init__(self, limit: int):
        self.limit = limit
        self.items: list[tuple[float, str]] = []

    def add(self, nbytes: float, what: str) -> None:
        """Count ``nbytes`` for ``what`` (the options that ask for them, as the message names them)."""
        self.items.append((float(nbytes), what))

    def check(self) -> None:
        """Exit 2 naming the largest item when the total exceeds the limit."""
        total = sum(n for n, _ in self.items)
        if total > self.limit:
            what = max(self.items)[1]
            raise fail(
                f"hforce: error: {what} needs about {bytes_text(total)}; the limit is "
                f"{bytes_text(self.limit)} (raise it with --max-memory, or ask for less)"
            )


def samples(
    t_max: float, rate: float, limit: int = SAMPLES_LIMIT, run: str = "run", t_flag: str = "--t-max"
) -> int:
    """Samples of one sampled run, refused past ``limit`` (a bound on its time)."""
    steps = round(t_max * rate)
    if steps > limit:
        raise fail(
            f"hforce: error: {t_flag} {num(t_max)} at --rate {num(rate)}: expected at most "
            f"{limit} samples per {run}, found {steps} (lower --t-max or --rate)"
        )
    return steps + 1


# ---------------------------------------------------------------------------
# --jobs and --scheduler


def check_jobs(jobs: int, scheduler: str | None) -> None:
    """--jobs N > 1 goes with no scheduler or ``local``, never with an address."""
    scheduler = (scheduler or "").strip()
    if scheduler and scheduler != "local" and jobs > 1:
        raise fail(
            f"hforce: error: --jobs: expected 1 with --scheduler {scheduler} (the cluster's "
            f"workers run the chunks), found {jobs}"
        )


def workers(jobs: int, tasks: int, scheduler: str | None = None) -> int:
    """The worker processes actually started: never more than there are tasks."""
    check_jobs(jobs, scheduler)
    return max(1, min(jobs, tasks))


#: The environment variables of the waits of --scheduler (seconds), and their defaults.
SCHEDULER_TIMEOUT_ENV = "HFORCE_SCHEDULER_TIMEOUT"
WORKER_TIMEOUT_ENV = "HFORCE_WORKER_TIMEOUT"
WAIT_LIMIT = 86_400.0  # s: a day, the longest wait either may ask for


def seconds_from_env(name: str) -> float | None:
    """The seconds an environment variable sets (None when unset or empty); bad: exit 2."""
    import math
    import os

    text = os.environ.get(name, "").strip()
    if not text:
        return None
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and 0 < value <= WAIT_LIMIT):
        raise fail(
            f"hforce: error: {name}: expected a number of seconds in (0, {num(WAIT_LIMIT)}], "
            f"found {text!r}"
        )
    return value


def executor(jobs: int, scheduler: str | None):
    """The executor of --jobs and --scheduler (a context manager); ClusterError when Dask fails.

    With a scheduler, HFORCE_SCHEDULER_TIMEOUT and HFORCE_WORKER_TIMEOUT set
    its waits (docs/cluster.md).
    """
    from hybridforce.studies.executors import make_executor

    check_jobs(jobs, scheduler)
    scheduler = (scheduler or "").strip() or None
    if scheduler is None:
        return make_executor(jobs)
    return make_executor(
        jobs, scheduler, timeout=seconds_from_env(SCHEDULER_TIMEOUT_ENV),
        worker_timeout=seconds_from_env(WORKER_TIMEOUT_ENV),
    )  # fmt: skip
