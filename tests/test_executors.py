"""The executors (no Dask needed): chunks, order, progress, and the seeds of a split noise cell.

Dask itself is tested against a real cluster in ``tests/test_dask.py``.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from hybridforce.config.model import default_config
from hybridforce.simulation.sampled_batch import SAMPLED_LAWS, run_sampled
from hybridforce.studies.executors import Pool, Serial, chunk_ranges, make_executor
from hybridforce.studies.noise import CHUNK_RUNS, cell_chunks, noise_study, summarise
from hybridforce.synthesis.design import design


@given(
    n=st.integers(0, 100_000),
    cost=st.floats(0.0, 10.0, allow_nan=False),
    target=st.floats(1e-3, 10.0),
    max_tasks=st.integers(1, 50_000),
)
def test_chunks_cover_the_items_in_order_nearly_equal(n, cost, target, max_tasks):
    parts = chunk_ranges(n, cost, target=target, max_tasks=max_tasks)
    assert [i for a, b in parts for i in range(a, b)] == list(range(n))
    assert len(parts) <= max(1, max_tasks) if n else parts == []
    sizes = [b - a for a, b in parts]
    assert all(s >= 1 for s in sizes)
    assert not sizes or max(sizes) - min(sizes) <= 1


@given(n=st.integers(1, 10_000), cost=st.floats(1e-6, 1.0))
def test_a_chunk_costs_about_the_target(n, cost):
    """No chunk is much dearer than the target, unless one item alone is (or n is small)."""
    parts = chunk_ranges(n, cost, target=0.2)
    biggest = max(b - a for a, b in parts)
    assert biggest * cost <= max(0.2, cost) * 2 + 1e-12


def _square_all(chunk):
    return [x * x for x in chunk]


@pytest.mark.parametrize("ex", [Serial(), Pool(2)], ids=["serial", "pool"])
def test_results_in_chunk_order_and_progress_in_items(ex):
    chunks = [list(range(i, i + k)) for i, k in ((0, 3), (3, 1), (4, 5), (9, 2))]
    seen = []
    with ex:
        out = ex.map(_square_all, chunks, lambda d, t: seen.append((d, t)), [3, 1, 5, 2])
    assert out == [_square_all(c) for c in chunks]
    assert [t for _, t in seen] == [11] * 4
    assert sorted(d for d, _ in seen)[-1] == 11 and len(seen) == 4


def test_sizes_must_match_the_chunks():
    with pytest.raises(ValueError, match="sizes: expected 2 values, found 1"):
        Serial().map(_square_all, [[1], [2]], None, [1])


def test_pool_refuses_a_bad_worker_count():
    with pytest.raises(ValueError, match="workers: expected a whole number >= 1, found 0"):
        Pool(0)


def test_make_executor_without_a_scheduler():
    assert isinstance(make_executor(1), Serial)
    assert isinstance(make_executor(3), Pool) and make_executor(3).workers == 3
    assert isinstance(make_executor(1, ""), Serial)


@given(runs=st.integers(1, 20 * CHUNK_RUNS))
def test_a_noise_cell_splits_by_its_runs_only(runs):
    parts = cell_chunks(runs)
    assert parts[0][0] == 0 and parts[-1][1] == runs
    assert all(b - a <= CHUNK_RUNS for a, b in parts)
    assert len(parts) == -(-runs // CHUNK_RUNS)


def test_a_split_cell_is_its_chunks_seeded_by_spawn():
    """Cell (hybrid, sigma index 1) of 2500 runs: chunk c uses SeedSequence([seed, 0, 1]).spawn(3)[c]."""
    p = design(default_config()).loop_params()
    kw = dict(t_max=0.05, rate=1000.0, sigma_x=0.0)
    runs, seed = 2500, 7
    (got,) = [r for r in noise_study(p, [0.0, 1.0], ["hybrid"], runs=runs, seed=seed, **kw)
              if r.sigma == 1.0]  # fmt: skip
    kids = np.random.SeedSequence([seed, 0, 1]).spawn(3)
    parts = [
        run_sampled(p, (-1.0, 0.0), 0, runs=b - a, sigma=1.0, seed=k, t_max=0.05, rate=1000.0)
        for (a, b), k in zip(cell_chunks(runs), kids)
    ]
    joined = {
        f: np.concatenate([getattr(r, f) for r in parts])
        for f in ("bounces", "switches", "peak_force", "err_mean", "err_sd", "impact_velocity")
    }
    want = summarise("hybrid", 1.0, 0.0, parts[0], None)
    assert got.runs == runs
    assert got.switches_mean == float(np.mean(joined["switches"]))
    assert got.peak_force_max == float(np.max(joined["peak_force"]))
    assert got.force_error_mean == float(np.mean(joined["err_mean"]))
    assert want.runs == cell_chunks(runs)[0][1]  # the first chunk alone is not the cell


def test_a_cell_of_at_most_chunk_runs_keeps_its_seed():
    """Up to CHUNK_RUNS runs, one chunk seeded by SeedSequence([seed, law, sigma]) as before."""
    p = design(default_config()).loop_params()
    (got,) = noise_study(p, [0.5], ["threshold"], runs=CHUNK_RUNS, seed=3, t_max=0.05)
    r = run_sampled(p, (-1.0, 0.0), 0, law="threshold", runs=CHUNK_RUNS, sigma=0.5, seed=3,
                    key=(SAMPLED_LAWS.index("threshold"), 0), t_max=0.05)  # fmt: skip
    assert got == summarise("threshold", 0.5, 0.0, r, None)
