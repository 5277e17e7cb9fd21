"""Tests of hybridforce.studies.noise and ``hforce noise``: the sampled, noisy loop (Theorem 6.4, Fig. 9).

Seeds fix every noise sample, so the statistical checks here are exact,
repeatable computations, not chances. With no noise, the sampled loop must
converge to the exact continuous simulation as the controller rate rises.
With noise, hysteresis (the hybrid law) must switch markedly less often than
a memoryless force threshold.
"""

from __future__ import annotations

import functools
import json

import numpy as np
import pytest
from typer.testing import CliRunner

from hybridforce import design, load_config, simulate
from hybridforce.cli.app import app
from hybridforce.simulation.sampled_batch import SampledRuns, run_sampled
from hybridforce.studies.noise import noise_study

runner = CliRunner()


@functools.cache
def worked():
    """The paper's worked example (Section VII): k_c 10 N/mm, k_f 40, from load_config(None)."""
    d = design(load_config(None))
    assert d.ok
    return d


def arrays(r: SampledRuns) -> dict:
    return {k: v for k, v in r.__dict__.items() if isinstance(v, np.ndarray)}


# ---------------------------------------------------------------------------
# seeds


def test_same_seed_same_result_other_seed_different():
    p = worked().loop_params()
    kw = dict(law="hybrid", runs=16, t_max=2.0, sigma=1.0, sigma_x=0.001, trace=2)
    a, b = run_sampled(p, (-1.0, 0.0), seed=7, **kw), run_sampled(p, (-1.0, 0.0), seed=7, **kw)
    for k, v in arrays(a).items():
        assert np.array_equal(v, arrays(b)[k], equal_nan=True), k
    c = run_sampled(p, (-1.0, 0.0), seed=8, **kw)
    assert not np.array_equal(a.final_x, c.final_x)
    assert not np.array_equal(a.switches, c.switches)
    assert not np.array_equal(a.trace_f, c.trace_f)


def test_study_cells_have_independent_seeds():
    """Two sigma cells of one study do not reuse the same noise (key = (law, sigma) index)."""
    p = worked().loop_params()
    res = noise_study(p, [1.0, 1.0], ["hybrid"], runs=20, t_max=2.0, seed=3)
    assert (
        res[0].switches_mean != res[1].switches_mean
        or res[0].force_error_sd != res[1].force_error_sd
    )


# ---------------------------------------------------------------------------
# no noise


@pytest.mark.parametrize("rate", [250.0, 1000.0])
def test_sigma_zero_hybrid_switches_once(rate):
    """sigma = 0, from (-1, 0), q0 = 0: one switch to force control, no bounce (the k_c = 10 design)."""
    p = worked().loop_params()
    r = run_sampled(p, (-1.0, 0.0), 0, law="hybrid", runs=1, t_max=10.0, rate=rate, sigma=0.0)
    assert r.switches[0] == 1
    assert r.final_q[0] == 1
    assert r.bounces[0] == 0


def test_sigma_zero_converges_to_the_continuous_loop():
    """Zero-order hold at rising rates: final state, impact velocity, peak force, switch time -> exact.

    The run stops at t = 1 s, mid-transient (contact at 0.68 s, switch at
    0.73 s, settling at 1.24 s), so the final state is a sensitive check.
    Errors are O(1/rate); the switch time is quantised to the sample period,
    so its error is at most one period. Observed max-norm final-state errors:
    1.9e-2, 7.2e-3, 5.0e-4, 2.8e-4 mm (mm/s) at 250, 1000, 4000, 16000 Hz.
    """
    p = worked().loop_params()
    T = 1.0
    ex = simulate(p, (-1.0, 0.0), 0, t_max=T)
    t_jump = next(e.t for e in ex.events if e.kind == "jump")
    rates = [250.0, 1000.0, 4000.0, 16000.0]
    err = {"final": [], "impact": [], "peak": []}
    for rate in rates:
        s = run_sampled(p, (-1.0, 0.0), 0, law="hybrid", runs=1, t_max=T, rate=rate, trace=1)
        assert s.switches[0] == 1
        t_switch = s.trace_t[np.argmax(s.trace_q[0] == 1)]
        assert abs(t_switch - t_jump) <= 1.0 / rate
        err["final"].append(float(np.max(np.abs(s.final_x[0] - np.array(ex.metrics.final_state)))))
        err["impact"].append(abs(float(s.impact_velocity[0]) - ex.metrics.impact_velocity))
        err["peak"].append(abs(float(s.peak_force[0]) - ex.metrics.peak_force))
    for name, e in err.items():
        assert all(b < a for a, b in zip(e, e[1:])), (name, e)
        assert e[-1] < e[0] / 20, (name, e)
    assert err["final"][-1] < 1e-3
    assert err["impact"][-1] < 1e-4 * ex.metrics.impact_velocity
    assert err["peak"][-1] < 1e-3 * ex.metrics.peak_force


# ---------------------------------------------------------------------------
# what hysteresis buys


def test_hybrid_switches_far_less_than_threshold():
    """sigma = 1 N, 200 runs of 10 s at 1 kHz, seed 0: threshold switches > 2x as often as hybrid.

    Why the margin cannot be flaky: with a fixed seed the noise, and so the
    two means, are fixed numbers (numpy's SeedSequence and PCG64 streams do
    not depend on the machine or on the platform). Observed (numpy 2.4):
    hybrid mean 27.99 (sd 4.9 over runs, standard error 0.35), threshold mean
    72.07 (sd 9.6, standard error 0.68): ratio 2.57, and threshold exceeds
    twice hybrid by 16 switches, about 16 combined standard errors, so even
    a different noise stream (another seed, a numpy that changed its normal
    sampler) would not bring it near the 2x line; over seeds 0-5 the ratio
    stayed within 2.55-2.61. Hysteresis is why: in contact near f_c_d = 5 N,
    the hybrid law leaves force control only when the measured force drops
    below gamma1 = 0.61 N (4.4 sigma), the threshold law already below
    gamma2 = 1.98 N (3 sigma). Measured with the same seed, from (x1_F, 0),
    q0 = 1: 0.18 switches per 10 s run against 29.0. Most hybrid switches
    happen in free flight, before contact (27.7 in the first 0.6 s).
    """
    p = worked().loop_params()
    kw = dict(runs=200, t_max=10.0, rate=1000.0, sigma=1.0, seed=0)
    hyb = run_sampled(p, (-1.0, 0.0), 0, law="hybrid", **kw)
    thr = run_sampled(p, (-1.0, 0.0), 0, law="threshold", **kw)
    assert thr.switches.mean() > 2.0 * hyb.switches.mean()
    assert hyb.switches.mean() >= 1.0  # each run switches at least into force control
    assert not hyb.bounces.any()


# ---------------------------------------------------------------------------
# the command line


def test_noise_jobs_do_not_change_the_result():
    """``hforce noise --runs 20 --sigma 0,1 --json``: --jobs 1 and --jobs 2 give identical JSON.

    Runs of 3 s instead of the default 10 s keep the test short; the seeding
    (by cell key, not by worker) is the same for any t_max.
    """
    args = ["noise", "--runs", "20", "--sigma", "0,1", "--t-max", "3", "--json"]
    one = runner.invoke(app, args + ["--jobs", "1"], catch_exceptions=False)
    two = runner.invoke(app, args + ["--jobs", "2"], catch_exceptions=False)
    assert one.exit_code == two.exit_code == 0, (one.stderr, two.stderr)
    a, b = json.loads(one.stdout), json.loads(two.stdout)
    assert a == b
    cells = [(r["law"], r["sigma"]) for r in a["results"]]
    assert cells == [(law, s) for law in ("hybrid", "threshold", "disc") for s in (0.0, 1.0)]
    keys = {
        "law",
        "sigma",
        "runs",
        "bounce_rate",
        "switches_mean",
        "switches_max",
        "peak_force_max",
    }
    assert all(keys <= set(r) for r in a["results"])
    hyb0 = a["results"][0]
    assert hyb0["switches_mean"] == 1.0 and hyb0["switches_max"] == 1


@pytest.mark.parametrize(
    "args,option",
    [
        (["--sigma=-1"], "--sigma"),
        (["--sigma", "0,-0.5"], "--sigma"),
        (["--sigma", "abc"], "--sigma"),
        (["--rate", "0"], "--rate"),
        (["--rate", "-5"], "--rate"),
        (["--runs", "0"], "--runs"),
        (["--law", "sideways"], "--law"),
        (["--sigma-x=-1"], "--sigma-x"),
    ],
)
def test_noise_bad_values_exit_2(args, option):
    r = runner.invoke(
        app, ["noise", "--t-max", "0.1", "--runs", "2", *args], catch_exceptions=False
    )
    assert r.exit_code == 2, r.stdout
    assert option in r.stderr
    assert r.stdout == ""
