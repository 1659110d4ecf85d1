"""workers=: the same results for any number of worker processes; named errors for bad counts."""

import numpy as np
import pytest

import avabsorber as av
from avabsorber.numerics import _parallel
from helpers import WEIGHTS_ACTIVE, plant, random_absorbers


@pytest.fixture(scope="module")
def batch():
    """3000 absorber designs (three blocks), a few of them broken so that every outcome path is crossed."""
    A, B1, B2, Q, N, R = plant("absorber", random_absorbers(3000, seed=5), WEIGHTS_ACTIVE)
    A, Q, R = A.copy(), Q.copy(), R.copy()
    A[7, 0, 0] = np.nan          # not finite
    R[1500] = -R[1500]           # R not positive definite
    A[2999] = -A[2999]           # the open loop unstable: still stabilisable, and no steady covariance
    return A, B1, B2, Q, N, R


@pytest.mark.parametrize("workers", [2, 3, -1])
def test_riccati_lqr_and_covariance_are_identical_for_any_number_of_workers(batch, workers):
    A, B1, B2, Q, N, R = batch
    with pytest.warns(av.BatchMemberWarning):
        one = av.lqr(A, B2, Q, R, N, errors="nan", workers=1)
    with pytest.warns(av.BatchMemberWarning):
        many = av.lqr(A, B2, Q, R, N, errors="nan", workers=workers)
    np.testing.assert_array_equal(many.P, one.P)
    np.testing.assert_array_equal(many.G, one.G)
    np.testing.assert_array_equal(many.residual, one.residual)
    assert many.outcome.indices == one.outcome.indices == [(7,), (1500,)]
    assert many.outcome.reasons == one.outcome.reasons
    with pytest.warns(av.BatchMemberWarning):
        X1, o1 = av.state_covariance(A, B1, errors="nan", return_outcome=True, workers=1)
    with pytest.warns(av.BatchMemberWarning):
        Xw, ow = av.state_covariance(A, B1, errors="nan", return_outcome=True, workers=workers)
    np.testing.assert_array_equal(Xw, X1)
    assert ow.indices == o1.indices and (2999,) in o1.indices and (7,) in o1.indices


def test_members_without_a_stabilising_solution_to_working_precision_are_the_same_for_any_split():
    """Absorbers without a stroke weight (rho3 = 0, every 97th member, across the blocks) are refused by the
    rounding test of slow closed loops; which members, why, and every other P, bit for bit, for 1 and 2 workers."""
    size = 2500
    rho3 = np.where(np.arange(size) % 97 == 0, 0.0, WEIGHTS_ACTIVE["rho3"])
    A, B1, B2, Q, N, R = plant("absorber", random_absorbers(size, seed=11), dict(WEIGHTS_ACTIVE, rho3=rho3))
    results = []
    for workers in (1, 2):
        with pytest.warns(av.BatchMemberWarning):
            results.append(av.solve_care(A, B2, Q, R, N, errors="nan", return_outcome=True, workers=workers))
    (P1, o1), (P2, o2) = results
    np.testing.assert_array_equal(P1, P2)
    assert o1.reasons == o2.reasons and o1.indices == [(i,) for i in range(0, size, 97)]
    assert all("within rounding of it" in r for r in o1.reasons.values())


def test_the_raised_error_does_not_depend_on_the_split(batch):
    A, B1, B2, Q, N, R = batch
    messages = []
    for workers in (1, 2):
        with pytest.raises(ValueError) as info:
            av.solve_care(A, B2, Q, R, N, workers=workers)
        messages.append(str(info.value))
    assert messages[0] == messages[1]
    assert "A must be finite" in messages[0] and "index 7" in messages[0] and "1 other member" in messages[0]


def test_a_broadcast_cost_is_solved_block_by_block_like_a_full_one(batch):
    A, B1, B2, Q, N, R = batch
    A, B2 = A[8:1400], B2[8:1400]
    P = av.solve_care(A, B2, Q[0], R[0], N[0], workers=1)  # one cost for all, never expanded
    full = av.solve_care(A, B2, np.repeat(Q[:1], len(A), 0), np.repeat(R[:1], len(A), 0),
                         np.repeat(N[:1], len(A), 0), workers=2)
    np.testing.assert_array_equal(P, full)


def test_default_workers_use_every_core_only_for_large_batches():
    assert _parallel._count(None, 10) == 1
    assert _parallel._count(None, _parallel._PARALLEL_MIN) == _parallel._cores()
    assert _parallel._count(4, 2 * _parallel._BLOCK) == 2  # no more workers than blocks


@pytest.mark.parametrize("workers, error, match", [
    (0, ValueError, r"workers must be a nonzero integer.*got 0"),
    (-1000, ValueError, r"workers must be a nonzero integer.*got -1000"),
    (1.5, TypeError, r"workers must be an integer or None; got float 1.5"),
    ("2", TypeError, r"workers must be an integer or None; got str '2'"),
    (True, TypeError, r"workers must be an integer or None; got bool True"),
])
def test_bad_worker_counts_are_named(workers, error, match):
    with pytest.raises(error, match=match):
        av.solve_care(-np.eye(2), np.ones((2, 1)), np.eye(2), np.eye(1), workers=workers)
    with pytest.raises(error, match=match):
        av.state_covariance(-np.eye(2), np.ones((2, 1)), workers=workers)


def test_the_default_workers_serve_a_script_without_a_main_guard(tmp_path):
    """workers=None on a large batch uses both cores through threads: a plain script runs as written
    (a process pool would re-import it and break) and gets the caller-only result bit for bit."""
    import subprocess
    import sys

    script = tmp_path / "plain.py"
    script.write_text(
        "import numpy as np, avabsorber as av\n"
        "rng = np.random.default_rng(3)\n"
        "A = np.array([[0., 1.], [-1., -1.]]) + 0.1 * rng.standard_normal((8192, 2, 2))\n"
        "B = np.tile(np.array([[0.], [1.]]), (8192, 1, 1))\n"
        "P = av.solve_care(A, B, np.eye(2), np.eye(1))\n"
        "print(int(np.array_equal(P, av.solve_care(A, B, np.eye(2), np.eye(1), workers=1))))\n")
    res = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr[-2000:]
    assert res.stdout.strip() == "1"


def test_process_pools_are_shut_down_at_exit_without_leaked_semaphores(tmp_path):
    """workers=2, then workers=3 (the pool replaced), then a call whose member fails while chunks are in
    flight: the interpreter exits with no resource-tracker warning, and the results equal workers=1's."""
    import subprocess
    import sys

    script = tmp_path / "pools.py"
    script.write_text(
        "import numpy as np, avabsorber as av\n"
        "if __name__ == '__main__':\n"
        "    rng = np.random.default_rng(3)\n"
        "    A = np.array([[0., 1.], [-1., -1.]]) + 0.1 * rng.standard_normal((4500, 2, 2))\n"
        "    B = np.array([[0.], [1.]])\n"
        "    P = av.solve_care(A, B, np.eye(2), np.eye(1), workers=1)\n"
        "    same = [np.array_equal(P, av.solve_care(A, B, np.eye(2), np.eye(1), workers=w)) for w in (2, 3)]\n"
        "    A[4000] = np.nan\n"
        "    try:\n"
        "        av.solve_care(A, B, np.eye(2), np.eye(1), workers=2)\n"
        "    except ValueError:\n"
        "        pass\n"
        "    print(int(all(same)))\n")
    res = subprocess.run([sys.executable, "-W", "always", str(script)], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr[-2000:]
    assert res.stdout.strip() == "1"
    assert "leaked" not in res.stderr and "resource_tracker" not in res.stderr, res.stderr[-2000:]
