"""Peak memory of the batched solvers: the result plus a bounded amount per block, whatever the batch size."""

import tracemalloc

import numpy as np
import pytest

import avabsorber as av
from helpers import WEIGHTS_ACTIVE, paper_absorber, plant, random_absorbers


@pytest.fixture(scope="module")
def plants():
    A, B1, B2, Q, N, R = plant("absorber", random_absorbers(16384, seed=3), WEIGHTS_ACTIVE)
    return A, B1, B2, Q, N, R


def _peak(call) -> tuple:
    tracemalloc.start()
    try:
        out = call()
        return tracemalloc.get_traced_memory()[1], out
    finally:
        tracemalloc.stop()


SOLVERS = {
    "solve_care": (lambda A, B1, B2, Q, N, R: av.solve_care(A, B2, Q, R, N, workers=1), lambda out: out.nbytes),
    "lqr": (lambda A, B1, B2, Q, N, R: av.lqr(A, B2, Q, R, N, workers=1),
            lambda out: out.P.nbytes + out.G.nbytes + out.residual.nbytes),
    "state_covariance": (lambda A, B1, B2, Q, N, R: av.state_covariance(A, B1, workers=1), lambda out: out.nbytes),
}


@pytest.mark.parametrize("name", SOLVERS)
def test_peak_memory_is_within_three_results_and_does_not_grow_with_the_batch(plants, name):
    call, size = SOLVERS[name]
    small = tuple(M[:4096] for M in plants)
    peak_small, out_small = _peak(lambda: call(*small))
    peak, out = _peak(lambda: call(*plants))
    assert peak <= 3 * size(out), (peak, size(out))
    # four times the batch: the result grows four times, the working memory beyond it not at all
    extra_small, extra = peak_small - size(out_small), peak - size(out)
    assert extra <= 1.25 * extra_small, (extra, extra_small)


# A single design's peak, whatever the solver: its 2n x 2n Hamiltonian alone is four times P, so "3x the
# result" cannot hold literally at batch 1; what does hold is a small constant (17 kB measured for n = 6).
_SINGLE = 64 * 1024


@pytest.mark.parametrize("name", SOLVERS)
def test_small_batches_need_at_most_one_blocks_working_memory_beyond_three_results(plants, name):
    """At 1, 10 and 100 members (the Schur path and the first block of the doubling) the peak is at most
    three results plus the working memory a full block (1024 members) needs beyond its result: fixed
    overheads do not make small batches cost more than a block; one design stays below 64 kB."""
    call, size = SOLVERS[name]
    block = tuple(M[:1024] for M in plants)
    peak_block, out_block = _peak(lambda: call(*block))
    allowance = peak_block - size(out_block)
    for b in (1, 10, 100):
        peak, out = _peak(lambda: call(*(M[:b] for M in plants)))
        assert peak <= 3 * size(out) + allowance, (b, peak, size(out), allowance)
    peak, _ = _peak(lambda: call(*(M[0] for M in plants)))
    assert peak <= _SINGLE, peak


def test_a_sweeps_memory_beyond_its_result_does_not_grow_with_the_grid():
    """sweep evaluates chunk_size designs at a time: a grid four times larger costs no more working memory.

    Its result (J and a few r.m.s. per grid point) is far smaller than one design's matrices, so the bound
    is the chunk's working memory, not a multiple of the result."""
    p = paper_absorber()

    def run(points):
        values = dict(p, kd=p["kd"] * np.linspace(0.7, 1.3, points))
        return av.sweep("absorber", active=False, W=1e-3, chunk_size=1024, **values, **WEIGHTS_ACTIVE)

    run(8)  # imports and model load outside the measurement
    sizes = {}
    for points in (4096, 16384):
        peak, out = _peak(lambda: run(points))
        sizes[points] = peak - (out.J.nbytes + sum(v.nbytes for v in out.rms.values()))
    assert sizes[16384] <= 1.25 * sizes[4096], sizes
