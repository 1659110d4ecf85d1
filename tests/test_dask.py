"""Sweeps, many-start optimisations and Pareto fronts on one Dask client: the results of the plain numpy
path bit for bit, and task graphs that carry no arrays (no "Sending large graph" warning)."""

import warnings

import numpy as np
import pytest

import avabsorber as av
from avabsorber.apps.pareto import pareto_front
from helpers import TABLE_1, WEIGHTS_ACTIVE, WEIGHTS_PASSIVE, paper_absorber

distributed = pytest.importorskip("dask.distributed")
dask = pytest.importorskip("dask")

# Far below the grids' own size (3000 points x 11 values = 264 kB): a graph that carried the chunks'
# arrays would cross it, one that carries their bounds stays well under.
THRESHOLD = "50kB"


@pytest.fixture(scope="module")
def client():
    """A cluster of threads in this process: cheap to start, and the same code path as processes."""
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=":0") \
            as cluster, distributed.Client(cluster) as c:
        yield c


def _no_large_graph(run):
    """``run()`` with the large-graph threshold lowered; fail on the warning, return the result."""
    with dask.config.set({"distributed.admin.large-graph-warning-threshold": THRESHOLD}), \
            warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = run()
    large = [w for w in caught if "large graph" in str(w.message)]
    assert not large, str(large[0].message)
    return result


def test_a_large_sweep_on_a_client_equals_the_numpy_path_and_sends_no_arrays_in_its_graph(client):
    xi = np.linspace(0.05, 1.5, 3000)  # full-size arrays, not a broadcast grid
    values = dict(paper_absorber(av.damping_from_ratio(xi, TABLE_1["ms"], TABLE_1["k"])), **WEIGHTS_PASSIVE)
    values["kd"] = values["kd"] * np.linspace(0.8, 1.2, xi.size)
    plain = av.sweep("absorber", control="passive", W=2e-3, chunk_size=500, **values)
    on_client = _no_large_graph(lambda: av.sweep("absorber", control="passive", W=2e-3, chunk_size=500,
                                                 client=client, **values))
    assert np.array_equal(on_client.J, plain.J)
    assert all(np.array_equal(on_client.rms[o], plain.rms[o]) for o in plain.rms)


def test_a_grid_sweep_of_lqr_designs_and_intensities_on_a_client_equals_the_numpy_path(client):
    c = av.damping_from_ratio(np.linspace(0.1, 1.2, 7), TABLE_1["ms"], TABLE_1["k"])[:, None]
    W = np.array([1e-3, 2e-3, 5e-3])[None, :]
    plain = av.sweep("absorber", control="lqr", W=W, chunk_size=4, **paper_absorber(c), **WEIGHTS_ACTIVE)
    on_client = av.sweep("absorber", control="lqr", W=W, chunk_size=4, client=client, **paper_absorber(c),
                         **WEIGHTS_ACTIVE)
    assert on_client.J.shape == (7, 3) and np.array_equal(on_client.J, plain.J)


def test_a_failing_point_on_a_client_is_named_by_its_grid_index(client):
    c = np.array([0.0, 1500.0, 2801.0])[:, None]
    values = dict(paper_absorber(c), **WEIGHTS_PASSIVE)
    values["cd"] = np.array([0.0, paper_absorber()["cd"]])[None, :]
    with pytest.raises(av.NotStableError, match=r"sweep: failed at grid index \(0, 0\)"):
        av.sweep("absorber", control="passive", W=1.0, chunk_size=4, client=client, **values)


def test_many_starts_on_a_client_equal_the_same_groups_without_one(client):
    args = ("absorber", ["kd", "cd"], None, "J")
    values = dict(**paper_absorber(), **WEIGHTS_PASSIVE)
    plain = av.optimise(*args, starts=5, chunk_size=2, **values)
    on_client = _no_large_graph(lambda: av.optimise(*args, starts=5, chunk_size=2, client=client, **values))
    for name in ("x0", "x", "fun0", "fun", "converged", "iterations"):
        assert np.array_equal(getattr(on_client, name), getattr(plain, name)), name
    assert on_client.messages == plain.messages and on_client.evaluations == plain.evaluations
    # by default a client spreads the starts over its worker threads: groups of 3 and 2 here
    spread = av.optimise(*args, starts=5, client=client, **values)
    assert np.array_equal(spread.x, av.optimise(*args, starts=5, chunk_size=3, **values).x)


def test_a_pareto_front_on_a_client_equals_the_numpy_path(client):
    from avabsorber.apps.paper import data as paper

    p = paper.reference_parameters()
    values = {k: p[k] for k in ("ms", "mn", "md", "k", "kp", "kd", "cd")} | {"c": p["copt"]}
    weights = np.array([[0.6, 0.2, 0.2], [0.2, 0.2, 0.6]])
    plain = pareto_front("absorber", weights=weights, W=2.0, **values)
    on_client = _no_large_graph(lambda: pareto_front("absorber", weights=weights, W=2.0, client=client, **values))
    for name in ("rms", "parameters", "front", "converged"):
        assert np.array_equal(getattr(on_client, name), getattr(plain, name)), name


@pytest.mark.parametrize("call", [
    lambda: av.optimise("absorber", ["kd"], None, "J", client="localhost:8786", **paper_absorber(),
                        **WEIGHTS_PASSIVE),
    lambda: pareto_front("absorber", W=1.0, client=object(), **paper_absorber()),
])
def test_a_client_that_is_not_a_dask_client_is_refused_by_name(call):
    with pytest.raises(TypeError, match=r"client must be a dask.distributed.Client \(with map and scatter"):
        call()


@pytest.mark.parametrize("chunk_size, match", [(0, r"chunk_size must be a positive integer; got 0"),
                                               (True, r"chunk_size must be a positive integer; got True"),
                                               (2.5, r"chunk_size must be a positive integer; got 2.5")])
def test_groups_of_starts_must_be_a_positive_whole_number(chunk_size, match):
    with pytest.raises(ValueError, match=match):
        av.optimise("absorber", ["kd"], None, "J", starts=2, chunk_size=chunk_size, **paper_absorber(),
                    **WEIGHTS_PASSIVE)
