"""Benchmark harness: exact against ivp simulation, the Table I sweep, noise, basin.

Run from the repository root::

    python benchmarks/run.py            # full, a few minutes
    python benchmarks/run.py --quick    # under a minute
    python benchmarks/run.py --startup  # start-up only, about 15 s
    python benchmarks/run.py --json     # one JSON document on stdout

Everything runs in one process, and the same process first times a fixed
reference workload (small numpy operations and a scalar Python loop, the two
kinds of work this package does). Every figure is also given in units of
that reference (``*_ref``, figure / reference seconds), so that numbers from
different machines can be compared. Short items are timed best-of-k with
``time.perf_counter``. Progress goes to stderr, results to stdout.

Start-up is the exception: it is the wall time of a fresh interpreter, so it
is measured in subprocesses (median of 5 runs of each command, the commands
taking turns after one untimed warm-up round) and given as a ratio to the
start-up of ``python -c "import numpy, yaml, typer, rich"``, the libraries
every command needs (goal: at most 1.5x). ``python benchmarks/run.py
--startup`` runs only that part.

Keys of the JSON document: ``reference``, ``startup.{baseline_s, version_s,
design_s, design_file_s, version_ratio, design_ratio, design_file_ratio}``, ``simulate.{exact_per_run_s,
ivp_per_run_s, speedup}``, ``sweep.{exact_s, ivp_s, speedup, ivp_subset}``,
``noise.{runs, per_study_s, per_run_ms}``, ``basin.{grid, seconds}``,
``dask.{trajectories, one_process_s, local_cluster_s, speedup, pool_speedup,
small_overhead_ratio, cli_overhead_ratio}`` (with ``--dask``, the default
when Dask is installed: basin on a 1000 x 1000 grid, 1e6 starts, 400 x 400
with ``--quick``, on a 2-worker LocalCluster against this process and
``--jobs 2``; a 50 x 50
basin on the running cluster and through the CLI against ``--jobs 1``).
``mujoco.{t_max, cases}`` (with ``--mujoco``, the default when MuJoCo is
installed): per design (the worked example, robot_foam, robot_steel) one run
from (-1, 0) with ``--method mujoco``'s loop against the sampled loop on the
same case (``mujoco_s``, ``sampled_s``, ``sampled_scalar_s``, ``ratio``,
``steps_per_sample``, ``us_per_step``).
``calls.{mean_per_run, worked_example, seconds_per_run}``: Python function
calls per single run (cProfile) of ``simulate`` (dense output and metrics,
metrics without dense output, neither) and ``verdict`` on the simulate
workload, before (the package at ``CALLS_BEFORE``, loaded from git into the
same process) and after, with the wall time per run of both.
``batch.{basin, basin_800, sweep, per_piece}``: the batched exact engine
(hybridforce/batch.py) against the scalar engine in the same run: basin per
start (the same grid through ``basin._row``, the scalar reference, and
through ``basin.basin``, batched), the 800 x 800 grid, the sweep per row
(``analysis.frontier`` on the scalar engine, search by search, against
``analysis.frontiers``, every scan of the table at once on the batched
engine, both refining by aimed runs; identical frontiers; against the
bisection at ``CALLS_BEFORE``, overlapping brackets), and the cost per piece per
trajectory beside its physical limit (the closed-form evaluations per piece
the engine performed, times the cost of one evaluation per array element).
"""

from __future__ import annotations

import argparse
import atexit
import functools
import importlib
import importlib.util
import io
import json
import math
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np

from hybridforce import paper
from hybridforce.config.model import Config, ControllerSpec, Environment, Setpoint
from hybridforce.simulation.driver import simulate
from hybridforce.studies.frontier import bounce_runs, bounced, frontier, stop_for
from hybridforce.studies.sweep import SweepOptions, row_specs, sweep
from hybridforce.synthesis.certify import certified_distance
from hybridforce.synthesis.design import design

T_MAX = 10.0
REPO = Path(__file__).resolve().parents[1]


def log(msg: str) -> None:
    sys.stderr.write(msg + "\n")
    sys.stderr.flush()


def best_of(k: int, fn) -> tuple[float, object]:
    """Smallest wall time (s) of k calls of fn(), and the last result."""
    best, out = math.inf, None
    for _ in range(k):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def reference_workload() -> float:
    """A fixed workload (a checksum is returned so nothing is optimised away)."""
    rng = np.random.default_rng(12345)
    a = rng.standard_normal(500)
    s = 0.0
    for _ in range(16000):  # small-array numpy, as in the vectorised noise loop
        b = np.where(a > 0.0, np.exp(-a), np.cos(a))
        s += float(b.sum())
    x = 0.0
    for i in range(800_000):  # scalar Python and math, as in the exact simulator
        x = 0.999 * x + math.sin(i * 1e-3)
    return s + x


def make_design(k_c: float, k_f: float):
    return design(
        Config(Environment(k_c, 0.3), Setpoint(5.0), ControllerSpec(k_p=2.0, k_d=0.5, k_f=k_f))
    )


def ref_units(seconds: float, ref: float) -> float:
    return seconds / ref


# ---------------------------------------------------------------------------
# (0) start-up: fresh interpreters, as ratios to importing the libraries alone

STARTUP_GOAL = 1.5
STARTUP_RUNS = 5
STARTUP_COMMANDS = {
    # name: (argv after the interpreter, what it is)
    "baseline": (
        ["-c", "import numpy, yaml, typer, rich"],
        'python -c "import numpy, yaml, typer, rich"',
    ),
    "version": (["-m", "hybridforce", "--version"], "python -m hybridforce --version"),
    "design": (["-m", "hybridforce", "design"], "python -m hybridforce design"),
    "design_file": (
        ["-m", "hybridforce", "design", "configs/paper_example.yaml"],
        "python -m hybridforce design configs/paper_example.yaml",
    ),
    # not a goal: the floor design had while it imported scipy.optimize (before roots.py)
    "baseline_scipy": (
        ["-c", "import numpy, yaml, typer, rich, scipy.optimize"],
        'python -c "import numpy, yaml, typer, rich, scipy.optimize"',
    ),
}


def startup_times(commands: dict, runs: int) -> dict[str, tuple[list[float], int]]:
    """Wall times (s) of ``runs`` fresh ``python <args>`` per command, and its last exit code.

    The commands take turns (one run of each per round, after one untimed
    warm-up round for bytecode and page caches), so that a change in the
    machine's load during the measurement falls on all of them alike.
    Bytecode is cached, as after an ordinary install, in a temporary
    ``PYTHONPYCACHEPREFIX`` (the checkout is not written to): with
    ``PYTHONDONTWRITEBYTECODE`` set, every run would compile this package
    from source while the libraries of the baseline load compiled.
    """
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    with tempfile.TemporaryDirectory(prefix="hforce-pycache-") as cache:
        env["PYTHONPYCACHEPREFIX"] = cache
        return _take_turns(commands, runs, env)


def _take_turns(commands: dict, runs: int, env: dict) -> dict[str, tuple[list[float], int]]:
    def run(args: list[str]) -> tuple[float, int]:
        t0 = time.perf_counter()
        proc = subprocess.run(
            [sys.executable, *args],
            cwd=REPO,
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            timeout=120,
        )
        return time.perf_counter() - t0, proc.returncode

    out: dict[str, tuple[list[float], int]] = {}
    for name, (args, _) in commands.items():
        out[name] = ([], run(args)[1])
    for _ in range(runs):
        for name, (args, _) in commands.items():
            t, rc = run(args)
            out[name] = (out[name][0] + [t], rc)
    return out


def bench_startup(ref: float, quick: bool) -> dict:
    out: dict = {
        "runs": STARTUP_RUNS,
        "statistic": "median",
        "goal_ratio": STARTUP_GOAL,
        "bytecode": "cached (a temporary PYTHONPYCACHEPREFIX, written by a warm-up round)",
    }
    commands = {}
    for name, (times, rc) in startup_times(STARTUP_COMMANDS, STARTUP_RUNS).items():
        what = STARTUP_COMMANDS[name][1]
        med = statistics.median(times)
        commands[name] = {
            "command": what, "median_s": med, "min_s": min(times), "times_s": times, "exit_code": rc
        }  # fmt: skip
        out[f"{name}_s"] = med
        log(f"  {what}: median of {STARTUP_RUNS}: {med:.3f} s, min {min(times):.3f} s (exit {rc})")
    base, base_min = out["baseline_s"], commands["baseline"]["min_s"]
    for name in ("version", "design", "design_file", "baseline_scipy"):
        out[f"{name}_ratio"] = out[f"{name}_s"] / base
        # less sensitive to other load on the machine than the ratio of medians
        commands[name]["ratio_of_min"] = commands[name]["min_s"] / base_min
    goals = ("version", "design", "design_file")
    out["meets_goal"] = {n: out[f"{n}_ratio"] <= STARTUP_GOAL for n in goals}
    out["commands"] = commands
    out["in_reference_units"] = {n: ref_units(out[f"{n}_s"], ref) for n in STARTUP_COMMANDS}
    return out


# ---------------------------------------------------------------------------
# (1) simulate: exact against ivp on the same runs


def bench_simulate(ref: float, quick: bool) -> dict:
    # The worked example (k_c 10, k_f 40) and Table I's k_c 100 (k_f 4) and 500 (k_f 0.8).
    designs = {10.0: 40.0, 100.0: 4.0, 500.0: 0.8}
    starts = [((-1.0, 0.0), 0), ((-3.0, 0.0), 0), ((-0.5, 5.0), 0), ((0.2, 0.0), 0)]
    cases = []
    for k_c, k_f in designs.items():
        p = make_design(k_c, k_f).loop_params()
        for x0, q0 in starts:
            for law in ("hybrid", "disc"):
                cases.append((p, x0, q0, law))
    n = len(cases)

    def run_all(method):
        out = [simulate(p, x0, q0, law=law, t_max=T_MAX, method=method) for p, x0, q0, law in cases]
        for r in out:
            r.metrics  # noqa: B018  # built on first access: inside the timing, as hforce simulate reads them
        return out

    run_all("exact")  # warm-up (imports, caches)
    k_exact, k_ivp = (3, 1) if quick else (7, 3)
    te, ex = best_of(k_exact, lambda: run_all("exact"))
    log(f"  simulate exact: {n} runs, best of {k_exact}: {te:.3f} s")
    ti, iv = best_of(k_ivp, lambda: run_all("ivp"))
    log(f"  simulate ivp:   {n} runs, best of {k_ivp}: {ti:.3f} s")
    agree = sum(
        a.metrics.bounced == b.metrics.bounced and a.metrics.jumps == b.metrics.jumps
        for a, b in zip(ex, iv)
    )
    per_e, per_i = te / n, ti / n
    return {
        "runs": n,
        "t_max": T_MAX,
        "set": "designs k_c = 10 (k_f 40), 100 (k_f 4), 500 (k_f 0.8); starts (-1,0), (-3,0), (-0.5,5), (0.2,0), q0 = 0; laws hybrid, disc; dense output on, metrics read",
        "repeats": {"exact": k_exact, "ivp": k_ivp},
        "exact_per_run_s": per_e,
        "ivp_per_run_s": per_i,
        "speedup": per_i / per_e,
        "verdicts_agree": f"{agree}/{n}",
        "in_reference_units": {
            "exact_per_run": ref_units(per_e, ref),
            "ivp_per_run": ref_units(per_i, ref),
        },
    }


# ---------------------------------------------------------------------------
# mujoco: the MuJoCo method against the sampled loop, on the same case


def bench_mujoco(ref: float, quick: bool) -> dict:
    """One run of 2 s (5 s in full mode) from (-1, 0), in MuJoCo and in the sampled loop."""
    from hybridforce.config.load import load_config
    from hybridforce.output.export import exported_python
    from hybridforce.simulation.mujoco_loop import run_mujoco
    from hybridforce.simulation.robot_loop import run_robot
    from hybridforce.studies.run import file_design

    t_max = 2.0 if quick else 5.0
    out = {"t_max": t_max, "cases": {}}
    for name in (None, "configs/robot_foam.yaml", "configs/robot_steel.yaml"):
        d = file_design(load_config(None if name is None else str(REPO / name))).design
        robot = d.robot.at_rate(d.robot.rate or 1000.0).with_contact("unilateral", d.k_c, d.f_c_d)
        p = d.loop_params()
        run_mujoco(p, robot, (-1.0, 0.0), 0, exported_python(d), t_max=0.05)  # warm-up

        def mujoco_run(p=p, robot=robot, d=d):
            return run_mujoco(p, robot, (-1.0, 0.0), 0, exported_python(d), t_max=t_max)

        def sampled_run(fast, p=p, robot=robot):
            return run_robot(p, robot, (-1.0, 0.0), 0, t_max=t_max, fast=fast)

        tm, (mj, cal) = best_of(1 if quick else 3, mujoco_run)
        ts, s = best_of(3, lambda: sampled_run(True))
        tn, _ = best_of(3, lambda: sampled_run(False))
        steps = cal.steps_per_sample * round(t_max * robot.rate)
        key = name or "worked example"
        out["cases"][key] = {
            "mujoco_s": tm, "sampled_s": ts, "sampled_scalar_s": tn,
            "ratio": tm / ts, "ratio_scalar": tm / tn, "steps_per_sample": cal.steps_per_sample,
            "us_per_step": 1e6 * tm / steps, "peak_force_rel_diff": abs(mj.peak_force - s.peak_force)
            / s.peak_force, "in_reference_units": {"mujoco": ref_units(tm, ref)},
        }  # fmt: skip
        log(f"  mujoco {key}: {tm:.3f} s against sampled {ts * 1e3:.2f} ms ({tm / ts:.0f}x)")
    return out


# ---------------------------------------------------------------------------
# (1b) calls: Python function calls per single run, now and at the session's start

#: The revision the call counts are compared with (issue 14: "the Python calls per run halved").
CALLS_BEFORE = "3d62423"


@functools.cache
def package_at(rev: str, name: str):
    """``hybridforce`` as it was at git revision ``rev``, imported as the package ``name``.

    ``git archive`` of the package into a temporary directory (removed at
    exit), its absolute imports renamed. Returns the package module, or None
    when git or the revision is not available (a tarball, a shallow clone).
    """
    try:
        data = subprocess.run(
            ["git", "-C", str(REPO), "archive", rev, "hybridforce"],
            capture_output=True,
            check=True,
            timeout=60,
        ).stdout
    except (OSError, subprocess.SubprocessError):
        return None
    tmp = Path(tempfile.mkdtemp(prefix="hforce-before-"))
    atexit.register(shutil.rmtree, tmp, True)
    with tarfile.open(fileobj=io.BytesIO(data)) as tf:
        tf.extractall(tmp, filter="data")
    pkg = tmp / name
    (tmp / "hybridforce").rename(pkg)
    for f in pkg.glob("*.py"):
        text = f.read_text(encoding="utf-8")
        text = text.replace("from hybridforce.", f"from {name}.")
        f.write_text(text.replace("import hybridforce.", f"import {name}."), encoding="utf-8")
    sys.path.insert(0, str(tmp))
    try:
        return importlib.import_module(name)
    finally:
        sys.path.remove(str(tmp))  # the package is imported: its own modules resolve through it


def _close(a, b, rel: float = 1e-9) -> bool:
    """Equal, floats to ``rel`` (or 1e-12 absolute), through dicts and lists."""
    if isinstance(a, dict):
        return (
            isinstance(b, dict) and a.keys() == b.keys() and all(_close(a[k], b[k], rel) for k in a)
        )
    if isinstance(a, (list, tuple)):
        return (
            isinstance(b, (list, tuple))
            and len(a) == len(b)
            and all(_close(x, y, rel) for x, y in zip(a, b))
        )
    if isinstance(a, float) and isinstance(b, float):
        return (
            a == b
            or abs(a - b) <= max(rel * max(abs(a), abs(b)), 1e-12)
            or (math.isnan(a) and math.isnan(b))
        )
    return a == b


def python_calls(fn) -> int:
    """Function calls cProfile records while fn() runs (Python and builtin), fn itself excluded.

    The garbage collector is off meanwhile: a collection would run finalizers
    and weakref callbacks of other objects inside the count, by the luck of
    the process's allocation history. The calls are summed over the
    profiler's own entries, one per function: ``pstats`` keys functions by
    (file, line, name), under which every dataclass's generated
    ``<string>:2(__init__)`` is one key, and keeps only one of them.
    """
    import cProfile
    import gc

    pr = cProfile.Profile()
    gc.collect()
    gc.disable()
    try:
        pr.runcall(fn)
    finally:
        gc.enable()
    return sum(e.callcount for e in pr.getstats()) - 1


def bench_calls(ref: float, quick: bool) -> dict:
    """Python function calls per run on the simulate workload, against the code at CALLS_BEFORE.

    The workload of :func:`bench_simulate` (k_c 10/100/500, 4 starts, laws
    hybrid and disc, 10 s, exact method). Each variant is called once
    untimed (first-call caches), then counted once with cProfile (counts
    are deterministic): ``simulate`` with dense output and its metrics read
    (what ``hforce simulate`` prints), without dense output, without dense
    output and its metrics never read, and ``verdict``. "Before" is the
    package at CALLS_BEFORE, loaded from git into this process; its metrics
    are eager, so its last two simulate variants cost the same. The
    worked example (k_c 10, (-1, 0), hybrid) is also given alone.
    """
    import dataclasses

    now = importlib.import_module(
        "hybridforce.simulation.driver"
    )  # the module (the package's name is the function)

    designs = {10.0: 40.0, 100.0: 4.0, 500.0: 0.8}
    starts = [((-1.0, 0.0), 0), ((-3.0, 0.0), 0), ((-0.5, 5.0), 0), ((0.2, 0.0), 0)]
    cases = [
        (make_design(k_c, k_f).loop_params(), x0, q0, law)
        for k_c, k_f in designs.items()
        for x0, q0 in starts
        for law in ("hybrid", "disc")
    ]
    old_pkg = package_at(CALLS_BEFORE, "hybridforce_" + CALLS_BEFORE)
    versions = {"after": (now, lambda p: p)}
    if old_pkg is not None:
        old = importlib.import_module(old_pkg.__name__ + ".simulate")
        lp = importlib.import_module(old_pkg.__name__ + ".model").LoopParams

        known = {f.name for f in dataclasses.fields(lp)}  # CALLS_BEFORE has no k_v

        def convert(p):
            return lp(
                **{f.name: getattr(p, f.name) for f in dataclasses.fields(p) if f.name in known}
            )

        versions["before"] = (old, convert)

    def variants(S, p, x0, q0, law):
        kw = dict(law=law, t_max=T_MAX)
        return {
            "simulate_dense_metrics": lambda: S.simulate(p, x0, q0, **kw).metrics,
            "simulate_metrics": lambda: S.simulate(p, x0, q0, dense=False, **kw).metrics,
            "simulate_no_metrics": lambda: S.simulate(p, x0, q0, dense=False, **kw),
            "verdict": lambda: S.verdict(p, x0, q0, **kw),
        }

    counts: dict[str, dict[str, list[int]]] = {}
    same = close = 0
    for p, x0, q0, law in cases:
        got = {}
        for which, (S, conv) in versions.items():
            for name, fn in variants(S, conv(p), x0, q0, law).items():
                fn()  # untimed: first-call caches
                counts.setdefault(name, {}).setdefault(which, []).append(python_calls(fn))
            got[which] = S.simulate(conv(p), x0, q0, law=law, t_max=T_MAX).metrics.to_dict()
        same += "before" not in got or got["before"] == got["after"]
        close += "before" not in got or _close(got["before"], got["after"])
    # wall time per run beside the counts: best of k, the two versions taking turns
    k = 3 if quick else 7
    timed: dict[str, dict[str, float]] = {"simulate_dense_metrics": {}, "verdict": {}}
    for _ in range(k):
        for which, (S, conv) in versions.items():
            runs = [(conv(p), x0, q0, law) for p, x0, q0, law in cases]
            for name in timed:
                t0 = time.perf_counter()
                if name == "verdict":
                    for p, x0, q0, law in runs:
                        S.verdict(p, x0, q0, law=law, t_max=T_MAX)
                else:
                    for p, x0, q0, law in runs:
                        S.simulate(p, x0, q0, law=law, t_max=T_MAX).metrics  # noqa: B018
                dt = (time.perf_counter() - t0) / len(runs)
                timed[name][which] = min(timed[name].get(which, math.inf), dt)
    out: dict = {
        "what": "Python function calls per run that cProfile records (Python and builtin, summed over its entries, the call itself excluded)",
        "set": "the simulate workload: k_c 10/100/500, starts (-1,0), (-3,0), (-0.5,5), (0.2,0), q0 = 0, laws hybrid and disc, 10 s, exact",
        "runs": len(cases),
        "before": CALLS_BEFORE if old_pkg is not None else None,
        "results_identical": f"{same}/{len(cases)}" if old_pkg is not None else None,
        "results_equal_to_1e-9": f"{close}/{len(cases)}" if old_pkg is not None else None,
        "mean_per_run": {},
        "worked_example": {},
    }
    for name, by in counts.items():
        row, one = {}, {}
        for which in ("before", "after"):
            if which in by:
                row[which] = statistics.fmean(by[which])
                one[which] = by[which][0]
        if "before" in row:
            row["ratio"] = row["after"] / row["before"]
            one["ratio"] = one["after"] / one["before"]
        out["mean_per_run"][name], out["worked_example"][name] = row, one
    out["seconds_per_run"] = {
        name: {**t, **({"speedup": t["before"] / t["after"]} if "before" in t else {})}
        for name, t in timed.items()
    }
    out["repeats"] = k
    we = out["worked_example"]["simulate_dense_metrics"]
    out["goal"] = (
        "simulate with dense output and metrics, worked example: at most half the calls of before"
    )
    out["meets_goal"] = we["ratio"] <= 0.5 if "ratio" in we else None
    for name, row in out["mean_per_run"].items():
        before = f"{row['before']:.0f} -> " if "before" in row else ""
        one = out["worked_example"][name]
        log(
            f"  calls {name}: {before}{row['after']:.0f} per run"
            + (f" (worked example {one['before']} -> {one['after']})" if "before" in one else "")
        )
    for name, t in out["seconds_per_run"].items():
        before = f"{1e6 * t['before']:.0f} -> " if "before" in t else ""
        log(f"  time {name}: {before}{1e6 * t['after']:.0f} us per run, best of {k}")
    return out


def calls_report(c: dict | None) -> list[str]:
    """The text lines of the ``calls`` section (none when it did not run)."""
    if not c:
        return []
    before = c["before"]
    lines = [
        f"calls per run ({c['runs']} runs, cProfile{', against ' + before if before else ''}; "
        f"results identical {c['results_identical']}, equal to 1e-9 {c.get('results_equal_to_1e-9')}):"
    ]
    for name, row in c["mean_per_run"].items():
        one = c["worked_example"][name]
        was = f"{row['before']:.0f} -> " if "before" in row else ""
        ratio = f" ({row['ratio']:.2f}x)" if "ratio" in row else ""
        we = f"{one['before']} -> {one['after']}" if "before" in one else f"{one['after']}"
        lines.append(f"   {name:<24} {was}{row['after']:.0f}{ratio}; worked example {we}")
    for name, t in c["seconds_per_run"].items():
        was = f"{1e6 * t['before']:.0f} -> " if "before" in t else ""
        sp = f" ({t['speedup']:.2f}x)" if "speedup" in t else ""
        lines.append(f"   time {name:<19} {was}{1e6 * t['after']:.0f} us per run{sp}")
    return lines


def bench_sampled(ref: float, quick: bool) -> dict:
    """A 10 s run of the robot's sampled loop at 1 kHz against the exact continuous run.

    The worked example from (-1, 0): the paper's loop sampled at 1 kHz (no
    filter, no delay), and the same with a 30 Hz low-pass and one sample of
    delay. Goal (issue 11): at most 5x the exact continuous run. Each is
    timed two ways, best of k: ``warm``, the run as a study repeats it (the
    per-piece maps of ``sampled._MEMO`` already built by an earlier run of
    the same design), and ``cold``, the first run of a design (the memo
    cleared before every call). The exact and sampled calls take turns.
    """
    from hybridforce.core.robot import Robot, SensorFilter
    from hybridforce.simulation import robot_block as sampled
    from hybridforce.simulation.robot_loop import run_robot

    p = make_design(10.0, 40.0).loop_params()
    x0 = (-1.0, 0.0)
    simulate(p, x0, t_max=10.0)  # warm-up
    k = 10 if quick else 30
    robots = {
        "ideal": Robot(rate=1000.0),
        "filter_delay": Robot(
            rate=1000.0, filter=SensorFilter("lowpass", cutoff=30.0), delay_samples=1.0
        ),
    }
    best = {"exact": math.inf}
    for name in robots:
        best[name] = best[name + "_cold"] = math.inf
    for _ in range(k):
        t0 = time.perf_counter()
        simulate(p, x0, t_max=10.0, dense=False).metrics  # noqa: B018 (built on first access; a robot run builds its own)
        best["exact"] = min(best["exact"], time.perf_counter() - t0)
        for name, robot in robots.items():
            sampled._MEMO.clear()
            t0 = time.perf_counter()
            r = run_robot(p, robot, x0, record=False)
            best[name + "_cold"] = min(best[name + "_cold"], time.perf_counter() - t0)
            t0 = time.perf_counter()
            run_robot(p, robot, x0, record=False)
            best[name] = min(best[name], time.perf_counter() - t0)
            best[name + "_skipped"] = r.skipped
    te = best["exact"]
    out = {"exact_s": te, "goal_ratio": 5.0, "set": "worked example from (-1, 0), 10 s, 1 kHz"}
    for name in robots:
        out[f"{name}_s"], out[f"{name}_cold_s"] = best[name], best[name + "_cold"]
        out[f"{name}_ratio"] = best[name] / te
        out[f"{name}_cold_ratio"] = best[name + "_cold"] / te
        out[f"{name}_skipped_samples"] = best[name + "_skipped"]
        log(
            f"  sampled {name}: {best[name] * 1e3:.2f} ms warm, {best[name + '_cold'] * 1e3:.2f} ms cold; "
            f"exact {te * 1e3:.3f} ms; ratios {out[f'{name}_ratio']:.1f} and {out[f'{name}_cold_ratio']:.1f}"
        )
    out["meets_goal"] = all(out[f"{n}_ratio"] <= 5.0 for n in robots)
    out["meets_goal_cold"] = all(out[f"{n}_cold_ratio"] <= 5.0 for n in robots)
    out["in_reference_units"] = {
        "exact": ref_units(te, ref),
        "ideal": ref_units(out["ideal_s"], ref),
    }
    return out


# ---------------------------------------------------------------------------
# (2) sweep: Table I with exact; its frontier runs replayed with ivp


class _Recorder:
    def __init__(self, fn):
        self.fn, self.calls = fn, []

    def __call__(self, d):
        self.calls.append(d)
        return self.fn(d)


def frontier_runs(opts: SweepOptions) -> list[tuple]:
    """Every (design, law, distance) that the default sweep's frontier searches simulate.

    Rebuilt here with the same functions as sweep.compute_row, recording each
    start the search asks about, so the ivp replay runs exactly the same starts.
    """
    out = []
    for spec in row_specs([r.k_c for r in paper.TABLE_I], opts):
        d = make_design(spec.k_c, spec.k_f)
        p = d.loop_params()
        dc = certified_distance(p, d.x2_star).distance
        for law in ("hybrid", "disc"):
            stop = stop_for(d, law)

            def test(dist, p=p, law=law, stop=stop):
                r = simulate(
                    p,
                    (-dist, 0.0),
                    0,
                    law=law,
                    contact=opts.contact,
                    t_max=opts.t_max,
                    dense=False,
                    stop=stop,
                )
                return bounced(r, opts.bounce)

            rec = _Recorder(test)
            aimed = _Recorder(bounce_runs(d, law, opts.contact, opts.t_max))
            frontier(rec, dc, opts.search_range, run_at=aimed)
            out += [(spec.k_c, p, law, stop, dist) for dist in rec.calls + aimed.calls]
    return out


def bench_sweep(ref: float, quick: bool) -> dict:
    opts = SweepOptions()
    k_cs = [r.k_c for r in paper.TABLE_I]
    k = 1 if quick else 3
    sweep(k_cs[:1], opts)  # warm-up
    ts, rows = best_of(k, lambda: sweep(k_cs, opts))
    total_runs = sum(r.runs for r in rows)
    log(f"  sweep exact: {len(rows)} rows, {total_runs} frontier runs, best of {k}: {ts:.3f} s")

    runs = frontier_runs(opts)
    if len(runs) != total_runs:
        log(f"  warning: replay has {len(runs)} runs, the sweep reported {total_runs}")
    target = 24 if quick else 240
    stride = max(1, len(runs) // target)
    subset = runs[::stride]

    def replay(method):
        return [
            bounced(
                simulate(
                    p,
                    (-dist, 0.0),
                    0,
                    law=law,
                    t_max=opts.t_max,
                    dense=False,
                    stop=stop,
                    method=method,
                ),
                opts.bounce,
            )
            for _, p, law, stop, dist in subset
        ]

    te, ve = best_of(1 if quick else 3, lambda: replay("exact"))
    ti, vi = best_of(1, lambda: replay("ivp"))
    speedup = ti / te
    full_ivp = stride == 1
    log(
        f"  sweep frontier runs, subset {len(subset)}/{len(runs)}: exact {te:.3f} s, ivp {ti:.3f} s"
    )
    return {
        "rows": k_cs,
        "exact_s": ts,
        "frontier_runs": total_runs,
        "repeats": k,
        "ivp_s": ts * speedup,
        "ivp_s_is_estimate": not full_ivp,
        "speedup": speedup,
        "ivp_subset": {
            "what": (
                "the full ivp sweep is too slow to run here; every "
                f"{stride}th frontier run of the exact sweep (all rows, both laws) was replayed "
                "with method exact and method ivp on identical starts; speedup = ivp/exact on that "
                "subset, and ivp_s = exact_s * speedup is an estimate"
            )
            if not full_ivp
            else "all frontier runs replayed",
            "runs": len(subset),
            "of_runs": len(runs),
            "exact_s": te,
            "ivp_s": ti,
            "verdicts_agree": f"{sum(a == b for a, b in zip(ve, vi))}/{len(subset)}",
            "disagreements": [
                {"k_c": kc, "law": law, "start": -dist, "exact_bounced": a, "ivp_bounced": b}
                for (kc, _, law, _, dist), a, b in zip(subset, ve, vi)
                if a != b
            ],
            "verdict_note": (
                "starts just beyond a frontier re-cross x1 = 0 by a shallow dip; both methods must see it "
                "(reference.py checks each guard's turning points inside every solver step)"
            ),
        },
        "in_reference_units": {
            "exact": ref_units(ts, ref),
            "ivp_estimate": ref_units(ts * speedup, ref),
        },
    }


# ---------------------------------------------------------------------------
# (3) noise: one (law, sigma) cell of 1000 runs


def bench_noise(ref: float, quick: bool) -> dict:
    from hybridforce.studies.noise import noise_study

    p = make_design(10.0, 40.0).loop_params()
    runs, law, sigma, rate = 1000, "hybrid", 1.0, 1000.0
    k = 1 if quick else 2
    t, res = best_of(
        k, lambda: noise_study(p, [sigma], [law], runs=runs, t_max=T_MAX, rate=rate, seed=0)
    )
    log(f"  noise: {runs} runs x {T_MAX:g} s at {rate:g} Hz, best of {k}: {t:.3f} s")
    return {
        "runs": runs,
        "law": law,
        "sigma": sigma,
        "t_max": T_MAX,
        "rate": rate,
        "repeats": k,
        "per_study_s": t,
        "per_run_ms": 1e3 * t / runs,
        "switches_mean": res[0].switches_mean,
        "in_reference_units": {"per_study": ref_units(t, ref)},
    }


# ---------------------------------------------------------------------------
# (4) basin: a 200 x 200 grid, if hybridforce.studies.basin exists


def bench_basin(ref: float, quick: bool) -> dict:
    if importlib.util.find_spec("hybridforce.studies.basin") is None:
        return {"skipped": "hybridforce.studies.basin does not exist yet"}
    try:
        from hybridforce.studies import basin as B

        d = make_design(10.0, 40.0)
        n = 200
        grid = B.default_grid(d, 0, n=n)
        k = 1 if quick else 2
        t, res = best_of(k, lambda: B.basin(d, grid, "hybrid", 0))
    except Exception as e:  # the module is being written concurrently; report, do not crash
        return {"skipped": f"hybridforce.studies.basin failed: {type(e).__name__}: {e}"}
    log(f"  basin: {n}x{n} grid, best of {k}: {t:.3f} s")
    return {
        "grid": f"{n}x{n}",
        "points": n * n,
        "law": "hybrid",
        "q0": 0,
        "design": "worked example (k_c 10, k_f 40), default grid",
        "repeats": k,
        "seconds": t,
        "per_point_ms": 1e3 * t / (n * n),
        "in_reference_units": {"seconds": ref_units(t, ref)},
    }


# ---------------------------------------------------------------------------
# (5) dask: a 2-worker LocalCluster against one process (#14 part 2)


def _busy(n: int) -> int:
    """A pure-Python loop (picklable): the calibration of what two processes can get."""
    s = 0
    for i in range(n):
        s += i
    return s


def bench_dask(ref: float, quick: bool) -> dict:
    """basin on a 1000 x 1000 grid (1e6 starts; quick: 400 x 400) on a 2-worker LocalCluster,
    against this process and against a 2-process pool (--jobs 2), taking turns (best of 2;
    quick: 1); a small study (50 x 50) on the running cluster and through the CLI against
    --jobs 1. On a shared machine the pool's figure says what two processes could get at
    the time."""
    if importlib.util.find_spec("distributed") is None:
        return {"skipped": "Dask is not installed (pip install 'hybridforce[dask]')"}
    from hybridforce.studies import basin as B
    from hybridforce.studies.executors import Dask, Pool, Serial

    d = make_design(10.0, 40.0)
    n_big, n_small = (400, 50) if quick else (1000, 50)  # 1.6e5 and 1e6 starts (batched engine)
    big, small = B.default_grid(d, 0, n=n_big), B.default_grid(d, 0, n=n_small)
    t0 = time.perf_counter()
    cluster = Dask("local", workers=2)
    start_s = time.perf_counter() - t0
    pool = Pool(2)
    best = {"one": math.inf, "dask": math.inf, "pool": math.inf}
    results = {}
    try:
        cluster.map(abs, [1, 2])  # warm: the workers import hybridforce on their first task
        pool.map(abs, [1, 2])
        t_small_dask, a = best_of(3, lambda: B.basin(d, small, executor=cluster))
        t_small_one, b = best_of(3, lambda: B.basin(d, small, executor=Serial()))
        assert np.array_equal(a.bounced, b.bounced) and np.array_equal(a.jumps, b.jumps)
        executors = {"one": Serial(), "dask": cluster, "pool": pool}
        order = ["one", "dask", "pool"] if quick else ["one", "dask", "pool", "pool", "dask", "one"]
        for name in order:
            t, results[name] = best_of(1, lambda ex=executors[name]: B.basin(d, big, executor=ex))
            best[name] = min(best[name], t)
        # what two processes could get at the time: 8 equal busy loops, 1 process against the pool
        t_busy_one, _ = best_of(1, lambda: Serial().map(_busy, [2_000_000] * 8))
        t_busy_pool, _ = best_of(1, lambda: pool.map(_busy, [2_000_000] * 8))
    finally:
        cluster.close()
        pool.close()
    for name in ("dask", "pool"):
        assert np.array_equal(results[name].bounced, results["one"].bounced)
        assert np.array_equal(results[name].converged, results["one"].converged)
    t_big_one, t_big_dask, t_big_pool = best["one"], best["dask"], best["pool"]
    cli = ["-m", "hybridforce", "basin", "--grid", str(n_small), "--json"]
    env = {**os.environ, "PYTHONPATH": str(REPO)}

    def wall(*extra: str) -> float:
        t = time.perf_counter()
        subprocess.run(
            [sys.executable, *cli, *extra], env=env, cwd=REPO, capture_output=True, check=False
        )
        return time.perf_counter() - t

    wall("--jobs", "1")  # warm the file cache
    cli_one = statistics.median(wall("--jobs", "1") for _ in range(3))
    cli_dask = statistics.median(wall("--scheduler", "local", "--jobs", "2") for _ in range(3))
    starts = n_big * n_big
    log(
        f"  dask: basin {n_big}x{n_big}: 1 process {t_big_one:.2f} s, 2-worker LocalCluster "
        f"{t_big_dask:.2f} s ({t_big_one / t_big_dask:.2f}x), --jobs 2 {t_big_pool:.2f} s; {n_small}x{n_small}: "
        f"{t_small_dask / t_small_one:.2f}x of 1 process; CLI {cli_dask / cli_one:.2f}x"
    )
    return {
        "study": f"basin {n_big}x{n_big} (worked example, hybrid, q0 0)",
        "trajectories": starts,
        "one_process_s": t_big_one,
        "local_cluster_s": t_big_dask,
        "speedup": t_big_one / t_big_dask,
        "pool_2_s": t_big_pool,
        "pool_speedup": t_big_one / t_big_pool,
        "two_process_capacity": t_busy_one / t_busy_pool,
        "repeats": 1 if quick else 2,
        "us_per_trajectory_one_process": 1e6 * t_big_one / starts,
        "cluster_start_s": start_s,
        "small_study": f"basin {n_small}x{n_small}",
        "small_one_process_s": t_small_one,
        "small_local_cluster_s": t_small_dask,
        "small_overhead_ratio": t_small_dask / t_small_one,
        "cli_jobs_1_s": cli_one,
        "cli_scheduler_local_s": cli_dask,
        "cli_overhead_ratio": cli_dask / cli_one,
        "in_reference_units": {"one_process": ref_units(t_big_one, ref)},
    }


# ---------------------------------------------------------------------------
# (6) batch: the batched exact engine against the scalar one, in the same run


def _closed_form_ns() -> float:
    """ns per array element of one closed-form evaluation (exp, cos, sin, g = g_inf + C P + S Q)."""
    n = 1_000_000
    rng = np.random.default_rng(0)
    t, P, Q = rng.uniform(0, 2, n), rng.normal(size=n), rng.normal(size=n)

    def once():
        e = np.exp(-0.4 * t)
        return 0.3 + e * np.cos(3.4 * t) * P + e * np.sin(3.4 * t) / 3.4 * Q

    dt, _ = best_of(3, once)
    return 1e9 * dt / n


def _searches(specs, opts: SweepOptions, pkg=None) -> list:
    """(design, law, scale) of every frontier search of the rows ``specs``, by the package ``pkg`` (today's)."""
    from importlib import import_module

    if pkg is None:  # today's layout
        C = import_module("hybridforce.config.model")
        D = import_module("hybridforce.synthesis.design")
        cert = import_module("hybridforce.synthesis.certify")

        def distance(p, x2):
            return cert.certified_distance(p, x2).distance
    else:  # the flat layout of CALLS_BEFORE
        A, C, D = (import_module(f"{pkg.__name__}.{m}") for m in ("analysis", "config", "design"))
        distance = A.certified_distance
    out = []
    for spec in specs:
        dd = D.design(
            C.Config(
                C.Environment(spec.k_c, 0.3), C.Setpoint(5.0),
                C.ControllerSpec(k_p=2.0, k_d=0.5, k_f=spec.k_f),
            )
        )  # fmt: skip
        dc = distance(dd.loop_params(), dd.x2_star)
        scale = dc if math.isfinite(dc) else opts.search_range
        out += [(dd, law, scale) for law in ("hybrid", "disc")]
    return out


def _sweep_rows(k_cs, quick: bool, old, k: int) -> dict:
    """The frontier searches of the rows k_cs: the scalar search, the batched one, and CALLS_BEFORE's, in turns."""
    from hybridforce.studies.frontier import bounce_test, frontiers

    opts = SweepOptions()
    specs = row_specs(list(k_cs), opts)
    searches = _searches(specs, opts)

    def scalar_frontiers():
        return [
            frontier(
                bounce_test(dd, law, opts.contact, opts.t_max, opts.bounce), sc, opts.search_range,
                run_at=bounce_runs(dd, law, opts.contact, opts.t_max),
            )
            for dd, law, sc in searches
        ]  # fmt: skip

    def batched_frontiers():
        return frontiers(searches, opts.contact, opts.t_max, opts.search_range)

    old_frontiers = None
    # the scalar searches of the engine at CALLS_BEFORE (issue 14's "today's engine")
    if old is not None:
        from importlib import import_module

        oa = import_module(f"{old.__name__}.analysis")
        old_searches = _searches(specs, opts, old)

        def old_frontiers():
            return [
                oa.frontier(
                    oa.bounce_test(dd, law, opts.contact, opts.t_max, opts.bounce),
                    sc,
                    opts.search_range,
                )
                for dd, law, sc in old_searches
            ]

    want = [(f.clean, f.first_bounce, f.runs) for f in scalar_frontiers()]
    same = want == [(f.clean, f.first_bounce, f.runs) for f in batched_frontiers()]

    def overlap(o, n) -> bool:
        """The bisection's bracket at CALLS_BEFORE and today's aimed one: the same scan, overlapping brackets."""
        if o.first_bounce is None or n[1] is None:
            return o.first_bounce is None and n[1] is None and o.clean == n[0]
        return n[0] < o.first_bounce and o.clean < n[1]

    agree = None
    if old_frontiers is not None:
        agree = all(overlap(o, n) for o, n in zip(old_frontiers(), want))
    t_s = t_b = t_o = math.inf
    for _ in range(k):  # in turns, so that a change of load falls on all
        t_s = min(t_s, best_of(1, scalar_frontiers)[0])
        t_b = min(t_b, best_of(1, batched_frontiers)[0])
        if old_frontiers is not None:
            t_o = min(t_o, best_of(1, old_frontiers)[0])
    per = 1e3 / len(specs)
    log(
        f"  {len(specs)} rows: {per * t_s:.2f} ms/row scalar, {per * t_b:.2f} ms/row batched "
        f"({t_s / t_b:.2f}x); scalar at {CALLS_BEFORE} {per * t_o:.2f} ms/row ({t_o / t_b:.2f}x); "
        f"frontiers identical: {same}; brackets agree with {CALLS_BEFORE}'s: {agree}"
    )
    return {
        "rows": len(specs),
        "scalar_per_row_ms": per * t_s,
        "batch_per_row_ms": per * t_b,
        "speedup": t_s / t_b,
        "before": CALLS_BEFORE,
        "scalar_before_per_row_ms": per * t_o if math.isfinite(t_o) else None,
        "speedup_against_before": t_o / t_b if math.isfinite(t_o) else None,
        "goal": ">= 10x",
        "frontiers_identical": same,
        "brackets_agree_with_before": agree,
    }


def bench_sweep_rows(quick: bool) -> dict:
    """The sweep per row (issue 14): Table I's 8 rows, and 64 rows k_c 1..1000 (``--kc 1..1000 --points 64``).

    Per row, the fixed cost of a batch weighs on 8 rows and hardly on 64.
    """
    old = package_at(CALLS_BEFORE, "hybridforce_" + CALLS_BEFORE)
    out = _sweep_rows([r.k_c for r in paper.TABLE_I], quick, old, 3 if quick else 7)
    long = [float(v) for v in np.geomspace(1.0, 1000.0, 16 if quick else 64)]
    out["long"] = _sweep_rows(long, quick, old, 2 if quick else 3)
    out["long"]["k_c"] = f"geomspace(1, 1000, {len(long)})"
    return out


def bench_batch(ref: float, quick: bool) -> dict:
    from hybridforce.simulation import batch as BT
    from hybridforce.studies import basin as B

    d = make_design(10.0, 40.0)
    n = 100 if quick else 200
    grid = B.default_grid(d, 0, n=n)
    xs, ys = grid.axes()
    stop = stop_for(d, "hybrid")
    job = dict(
        params=d.loop_params(), law="hybrid", q0=0, x1=tuple(float(v) for v in xs), t_max=20.0,
        j_max=1000, tol=1e-3, stop=stop, x1_F=d.x1_F, x2_star=d.x2_star,
        P=np.asarray(d.P_f, dtype=float), r_max=d.r_max, certify="K0", reference="",
    )  # fmt: skip
    rows = ys[:: max(1, n // 40)]  # the scalar reference on a subset of rows (it is slow)
    ts, scalar_rows = best_of(1, lambda: [B._row(B._Job(x2=float(y), **job)) for y in rows])
    scalar_per_start = ts / (len(rows) * n)
    k = 1 if quick else 3
    tb, res = best_of(k, lambda: B.basin(d, grid, "hybrid", 0))
    batch_per_start = tb / (n * n)
    pick = [int(np.nonzero(ys == y)[0][0]) for y in rows]
    agree = all(
        res.bounced[i].tolist() == r[0] and res.jumps[i].tolist() == r[1] and res.converged[i].tolist() == r[2]
        for i, r in zip(pick, scalar_rows)
    )  # fmt: skip
    log(
        f"  batch basin {n}x{n}: {1e6 * batch_per_start:.2f} us/start; scalar {1e6 * scalar_per_start:.1f} us/start "
        f"({len(rows)} rows): {scalar_per_start / batch_per_start:.1f}x"
    )
    out = {
        "basin": {
            "grid": f"{n}x{n}",
            "scalar_rows": len(rows),
            "scalar_per_start_us": 1e6 * scalar_per_start,
            "batch_per_start_us": 1e6 * batch_per_start,
            "speedup": scalar_per_start / batch_per_start,
            "goal": ">= 10x",
            "rows_agree": agree,
        }
    }
    if not quick:
        g8 = B.default_grid(d, 0, n=800)
        t8, _ = best_of(1, lambda: B.basin(d, g8, "hybrid", 0))
        log(f"  batch basin 800x800: {t8:.2f} s")
        out["basin_800"] = {"seconds": t8, "per_start_us": 1e6 * t8 / 640_000}
    # pieces and closed-form evaluations per piece (counted on one untimed run)
    X = np.column_stack([np.tile(xs, n), np.repeat(ys, n)])
    counted = {"elements": 0}
    from hybridforce.core import closed_form_arrays as CFA

    orig = CFA._cs

    def counting(f, t):
        counted["elements"] += np.size(t)
        return orig(f, t)

    CFA._cs = counting
    try:
        r = BT.run_batch(d.loop_params(), X, 0, law="hybrid", t_max=20.0, stop=stop)
    finally:
        CFA._cs = orig
    tr, _ = best_of(
        k, lambda: BT.run_batch(d.loop_params(), X, 0, law="hybrid", t_max=20.0, stop=stop)
    )
    pieces = int(r.pieces.sum())
    evals = counted["elements"] / pieces
    ns = _closed_form_ns()
    out["per_piece"] = {
        "pieces": pieces,
        "pieces_per_trajectory": pieces / len(X),
        "achieved_us_per_piece": 1e6 * tr / pieces,
        "closed_form_ns_per_element": ns,
        "evaluations_per_piece": evals,
        "limit_us_per_piece": evals * ns / 1e3,
        "scalar_lanes": int(r.scalar.sum()),
    }
    log(
        f"  batch per piece: {1e6 * tr / pieces:.2f} us achieved; limit {evals * ns / 1e3:.2f} us "
        f"({evals:.1f} closed-form evaluations per piece x {ns:.0f} ns)"
    )
    out["sweep"] = bench_sweep_rows(quick)
    out["verify"] = _bench_verify(quick)
    out["in_reference_units"] = {"basin_batch_per_start": ref_units(batch_per_start, ref)}
    return out


def _bench_verify(quick: bool) -> dict:
    """verify's evidence and a robust verify: run by run (the reference path) against batched, in turns.

    The evidence is the worked example's (201 impacts and 101 starts, as
    ``hforce verify``); the robust verify is ``hforce verify`` on a box
    (5 x 5 grid and 10 random surfaces, 201 + 101 runs each), in process.
    """
    from hybridforce.config.load import config_from_mapping
    from hybridforce.studies import evidence as V
    from hybridforce.studies.verify_box import verify_box

    d = make_design(10.0, 40.0)

    def evidence(reference: bool) -> str:
        a = V.impact_checks(d, 201, 20.0, 1e-3, reference=reference)
        b = V.k0_check(d, 101, 20.0, 1e-3, reference=reference)
        return json.dumps([[c.to_dict() for c in a[0] + b[0]], a[1], b[1]])

    box = config_from_mapping(
        {"environment": {"k_c": [5.0, 50.0], "b_c": [0.2, 0.4]}, "setpoint": {"f_c_d": 5.0}}
    )
    n_box = 3 if quick else 5
    spec = V._spec

    def robust(reference: bool) -> str:
        V._spec = (lambda *a: None) if reference else spec
        try:
            return json.dumps(
                verify_box(box, n=n_box, impacts=201, starts=101).to_dict()
            )  # the CLI's
        finally:
            V._spec = spec

    k = 1 if quick else 3
    t = {"evidence": [math.inf, math.inf], "box": [math.inf, math.inf]}
    same = {}
    for _ in range(k):  # alternate the two paths, best of k each
        for name, fn in (("evidence", evidence), ("box", robust)):
            outs = []
            for i, reference in enumerate((True, False)):
                dt, o = best_of(1, lambda fn=fn, reference=reference: fn(reference))
                t[name][i] = min(t[name][i], dt)
                outs.append(o)
            same[name] = outs[0] == outs[1]
    out = {
        "evidence": {
            "runs": 302, "reference_s": t["evidence"][0], "batched_s": t["evidence"][1],
            "speedup": t["evidence"][0] / t["evidence"][1], "identical_json": same["evidence"],
        },
        "box": {
            "surfaces": n_box * n_box + 10, "reference_s": t["box"][0], "batched_s": t["box"][1],
            "speedup": t["box"][0] / t["box"][1], "identical_json": same["box"],
        },
    }  # fmt: skip
    log(
        f"  batch verify: evidence (201 impacts + 101 starts) {1e3 * t['evidence'][0]:.1f} ms run by run, "
        f"{1e3 * t['evidence'][1]:.1f} ms batched; box ({n_box}x{n_box} + 10 surfaces) {t['box'][0]:.2f} s "
        f"against {t['box'][1]:.2f} s; identical JSON {same['evidence'] and same['box']}"
    )
    return out


# ---------------------------------------------------------------------------


def machine() -> dict:
    try:
        load = os.getloadavg()[0]
    except OSError:
        load = None
    return {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "platform": platform.platform(),
        "cpus": os.cpu_count(),
        "loadavg_1min_at_start": load,
    }


def startup_report(u: dict) -> list[str]:
    def row(name: str) -> str:
        c = u["commands"][name]
        ratio = "" if name == "baseline" else f"  {u[f'{name}_ratio']:.2f}x"
        goal = ""
        if name in u["meets_goal"]:
            goal = "  meets the goal" if u["meets_goal"][name] else "  over the goal"
        rc = "" if c["exit_code"] == 0 else f"  (exit {c['exit_code']})"
        low = f"  (min {c['min_s']:.3f} s" + (
            ")" if name == "baseline" else f", {c['ratio_of_min']:.2f}x)"
        )
        return f"   {c['command']:<62} {c['median_s']:.3f} s{ratio}{goal}{low}{rc}"

    return [
        f"start-up (median of {u['runs']} fresh interpreters; ratio to the first line, goal <= {u['goal_ratio']:g}x):",
        *(row(name) for name in STARTUP_COMMANDS),
    ]


def sweep_rows_report(sw: dict) -> str:
    """The sweep-per-row lines of the text report."""

    def line(w: dict, what: str) -> str:
        before = w["speedup_against_before"]
        return (
            f"sweep per row, {what}: scalar {w['scalar_per_row_ms']:.2f} ms, batched {w['batch_per_row_ms']:.2f} ms "
            f"({w['speedup']:.2f}x); at {w['before']} {w['scalar_before_per_row_ms'] or math.nan:.2f} ms: "
            f"{before or math.nan:.2f}x (goal {w['goal']}); frontiers identical {w['frontiers_identical']}, "
            f"brackets agree with {w['before']}'s {w['brackets_agree_with_before']}"
        )

    return line(sw, f"Table I ({sw['rows']} rows)") + "\n" + line(sw["long"], sw["long"]["k_c"])


def text_report(doc: dict) -> str:
    r = doc["reference"]["seconds"]
    lines = [
        f"hybridforce benchmarks ({doc['mode']}), python {doc['machine']['python']}, numpy {doc['machine']['numpy']}, "
        f"{doc['machine']['cpus']} cpus, load {doc['machine']['loadavg_1min_at_start']}",
        f"reference workload: {r:.4f} s  (figures in [] are in units of it)",
        "",
        *startup_report(doc["startup"]),
    ]
    if "simulate" not in doc:  # --startup
        lines.append(f"total wall time {doc['total_s']:.1f} s")
        return "\n".join(lines)
    s, w, n, b = doc["simulate"], doc["sweep"], doc["noise"], doc["basin"]
    lines += [
        f"simulate ({s['runs']} runs of {s['t_max']:g} s): exact {1e3 * s['exact_per_run_s']:.3f} ms/run "
        f"[{s['in_reference_units']['exact_per_run']:.4f}], ivp {1e3 * s['ivp_per_run_s']:.1f} ms/run "
        f"[{s['in_reference_units']['ivp_per_run']:.3f}], speedup {s['speedup']:.0f}x, verdicts agree {s['verdicts_agree']}",
        *calls_report(doc.get("calls")),
        f"sweep (Table I, {len(w['rows'])} rows, {w['frontier_runs']} frontier runs): exact {w['exact_s']:.3f} s "
        f"[{w['in_reference_units']['exact']:.2f}]; ivp {'~' if w['ivp_s_is_estimate'] else ''}{w['ivp_s']:.0f} s, speedup {w['speedup']:.0f}x",
        f"   ivp subset: {w['ivp_subset']['runs']}/{w['ivp_subset']['of_runs']} runs, exact {w['ivp_subset']['exact_s']:.3f} s, "
        f"ivp {w['ivp_subset']['ivp_s']:.2f} s, verdicts agree {w['ivp_subset']['verdicts_agree']}",
        f"   ({w['ivp_subset']['what']})",
        *(
            f"   disagreement: k_c {x['k_c']:g}, {x['law']}, start {x['start']:.6g} mm: exact bounced={x['exact_bounced']}, ivp bounced={x['ivp_bounced']}"
            for x in w["ivp_subset"]["disagreements"]
        ),
        f"sampled ({doc['sampled']['set']}): ideal {1e3 * doc['sampled']['ideal_s']:.2f} ms "
        f"(cold {1e3 * doc['sampled']['ideal_cold_s']:.2f}), "
        f"30 Hz filter + 1 sample delay {1e3 * doc['sampled']['filter_delay_s']:.2f} ms "
        f"(cold {1e3 * doc['sampled']['filter_delay_cold_s']:.2f}); exact continuous "
        f"{1e3 * doc['sampled']['exact_s']:.3f} ms; ratios {doc['sampled']['ideal_ratio']:.1f}x and "
        f"{doc['sampled']['filter_delay_ratio']:.1f}x warm, {doc['sampled']['ideal_cold_ratio']:.1f}x and "
        f"{doc['sampled']['filter_delay_cold_ratio']:.1f}x cold (goal <= 5x: "
        f"{'met' if doc['sampled']['meets_goal'] else 'NOT met'} warm, "
        f"{'met' if doc['sampled']['meets_goal_cold'] else 'NOT met'} cold)",
        f"noise ({n['runs']} runs x {n['t_max']:g} s at {n['rate']:g} Hz, law {n['law']}, sigma {n['sigma']:g} N): "
        f"{n['per_study_s']:.3f} s [{n['in_reference_units']['per_study']:.2f}], {n['per_run_ms']:.2f} ms/run",
    ]
    if "skipped" in b:
        lines.append(f"basin: skipped ({b['skipped']})")
    else:
        lines.append(
            f"basin ({b['grid']}): {b['seconds']:.3f} s [{b['in_reference_units']['seconds']:.2f}], {b['per_point_ms']:.3f} ms/point"
        )
    k = doc.get("dask", {"skipped": "not asked for (--dask)"})
    if "skipped" in k:
        lines.append(f"dask: skipped ({k['skipped']})")
    else:
        lines += [
            f"dask ({k['study']}, {k['trajectories']:.3g} trajectories): 1 process {k['one_process_s']:.2f} s "
            f"({k['us_per_trajectory_one_process']:.1f} us/trajectory), 2-worker LocalCluster {k['local_cluster_s']:.2f} s: "
            f"{k['speedup']:.2f}x (cluster start {k['cluster_start_s']:.1f} s, not counted); --jobs 2 {k['pool_2_s']:.2f} s: {k['pool_speedup']:.2f}x; "
            f"a pure-Python loop got {k['two_process_capacity']:.2f}x from 2 processes at the time",
            f"   small study ({k['small_study']}): on the running cluster {k['small_overhead_ratio']:.2f}x the time of 1 process; "
            f"CLI wall time --scheduler local {k['cli_scheduler_local_s']:.2f} s against --jobs 1 {k['cli_jobs_1_s']:.2f} s: "
            f"{k['cli_overhead_ratio']:.2f}x",
        ]
    if "batch" in doc:
        bb = doc["batch"]
        b0, pp, sw = bb["basin"], bb["per_piece"], bb["sweep"]
        lines += [
            f"batch: basin {b0['grid']} {b0['batch_per_start_us']:.2f} us/start against scalar {b0['scalar_per_start_us']:.1f} "
            f"({b0['speedup']:.1f}x, goal {b0['goal']}, rows agree {b0['rows_agree']})"
            + (f"; 800x800 {bb['basin_800']['seconds']:.2f} s" if "basin_800" in bb else ""),
            f"   per piece per trajectory: {pp['achieved_us_per_piece']:.2f} us achieved, physical limit "
            f"{pp['limit_us_per_piece']:.2f} us ({pp['evaluations_per_piece']:.1f} closed-form evaluations per piece x "
            f"{pp['closed_form_ns_per_element']:.0f} ns); {pp['pieces_per_trajectory']:.2f} pieces per trajectory",
            *("   " + line for line in sweep_rows_report(sw).splitlines()),
        ]
        if "verify" in bb:
            ve, vb = bb["verify"]["evidence"], bb["verify"]["box"]
            lines.append(
                f"   verify evidence ({ve['runs']} runs): {1e3 * ve['reference_s']:.1f} ms run by run, "
                f"{1e3 * ve['batched_s']:.1f} ms batched ({ve['speedup']:.2f}x); robust verify ({vb['surfaces']} surfaces): "
                f"{vb['reference_s']:.2f} s against {vb['batched_s']:.2f} s ({vb['speedup']:.2f}x); "
                f"identical JSON {ve['identical_json'] and vb['identical_json']}"
            )
    for key, c in doc.get("mujoco", {}).get("cases", {}).items():
        lines.append(
            f"mujoco {key} ({doc['mujoco']['t_max']:g} s from (-1, 0)): {c['mujoco_s']:.3f} s, "
            f"{c['ratio']:.0f}x the sampled loop ({1e3 * c['sampled_s']:.2f} ms; "
            f"{c['ratio_scalar']:.0f}x its scalar path), {c['steps_per_sample']} steps per sample "
            f"at {c['us_per_step']:.2f} us a step; peak force within {100 * c['peak_force_rel_diff']:.2g} %"
        )
    lines.append(f"total wall time {doc['total_s']:.1f} s")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument(
        "--quick",
        action="store_true",
        help="fewer repeats and a smaller ivp subset: under a minute",
    )
    ap.add_argument(
        "--startup", action="store_true", help="only the start-up measurement (about 15 s)"
    )
    ap.add_argument(
        "--sweep-rows",
        action="store_true",
        help="only the sweep per row against CALLS_BEFORE (Table I and 64 rows; about a minute)",
    )
    ap.add_argument("--json", action="store_true", help="print one JSON document on stdout")
    ap.add_argument(
        "--dask",
        action=argparse.BooleanOptionalAction,
        default=importlib.util.find_spec("distributed") is not None,
        help="the Dask section: a 2-worker LocalCluster against 1 process (default: when Dask is installed)",
    )
    ap.add_argument(
        "--mujoco",
        action=argparse.BooleanOptionalAction,
        default=importlib.util.find_spec("mujoco") is not None,
        help="the MuJoCo section: --method mujoco against the sampled loop (default: when MuJoCo "
        "is installed)",
    )
    args = ap.parse_args(argv)
    t_all = time.perf_counter()
    log("reference workload ...")
    reference_workload()
    ref, _ = best_of(3 if args.quick or args.startup else 5, reference_workload)
    log(f"  reference: {ref:.4f} s")
    mode = "startup" if args.startup else "quick" if args.quick else "full"
    doc = {"mode": mode, "machine": machine()}
    doc["reference"] = {
        "seconds": ref,
        "workload": "16000 x np.where/exp/cos/sum on 500 floats, then 800000 scalar Python steps with math.sin; best of k",
    }
    if args.sweep_rows:
        log("sweep per row ...")
        doc["sweep_rows"] = bench_sweep_rows(args.quick)
        doc["total_s"] = time.perf_counter() - t_all
        text = json.dumps(doc, indent=2) if args.json else sweep_rows_report(doc["sweep_rows"])
        sys.stdout.write(text + "\n")
        return 0
    log("start-up ...")
    doc["startup"] = bench_startup(ref, args.quick)
    if not args.startup:
        log("simulate ...")
        doc["simulate"] = bench_simulate(ref, args.quick)
        log("calls ...")
        doc["calls"] = bench_calls(ref, args.quick)
        log("sampled ...")
        doc["sampled"] = bench_sampled(ref, args.quick)
        log("sweep ...")
        doc["sweep"] = bench_sweep(ref, args.quick)
        log("noise ...")
        doc["noise"] = bench_noise(ref, args.quick)
        log("basin ...")
        doc["basin"] = bench_basin(ref, args.quick)
        log("batch ...")
        doc["batch"] = bench_batch(ref, args.quick)
        if args.mujoco:
            log("mujoco ...")
            doc["mujoco"] = bench_mujoco(ref, args.quick)
        if args.dask:
            log("dask ...")
            doc["dask"] = bench_dask(ref, args.quick)
    doc["total_s"] = time.perf_counter() - t_all
    if args.json:
        sys.stdout.write(json.dumps(doc, indent=2) + "\n")
    else:
        sys.stdout.write(text_report(doc) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
