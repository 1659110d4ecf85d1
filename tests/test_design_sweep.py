"""Designs and sweeps: J and r.m.s. against SciPy called directly; W on the grid; per-point outcomes; Dask."""

import types
import warnings

import numpy as np
import pytest
import scipy.linalg as sl

import avabsorber as av
from avabsorber.numerics.outcome import BatchMemberWarning
from avabsorber.vehicle import road
from helpers import TABLE_1, WEIGHTS_ACTIVE, WEIGHTS_PASSIVE, paper_absorber
from helpers import CATALOGUE_SEED
from helpers import base_values
from helpers import weights
import math
import scipy.signal as ss
from helpers import KINDS, scipy_covariance

XI = np.linspace(0.05, 1.5, 9)


def direct_J(model, params, weights, active, W=1.0):
    """J = E[sum w y^2] by SciPy's Riccati and Lyapunov solvers, one design."""
    m = av.load_model(model)
    A, B1, B2 = (np.asarray(x) for x in m.state_space(**params))
    C, D = (np.asarray(x) for x in m.output_matrices(**params))
    if active:
        Q, N, R = (np.asarray(x) for x in m.cost(**params, **weights))
        P = sl.solve_continuous_are(A, B2, Q, R, s=N)
        G = np.linalg.solve(R, (P @ B2 + N).T)
        A, C = A - B2 @ G, C - D @ G
    X = sl.solve_continuous_lyapunov(A, -W * B1 @ B1.T)
    terms = dict(m.cost_terms)
    w = np.array([weights[terms[o]] if isinstance(terms.get(o), str) else terms.get(o, 0.0) for o in m.outputs])
    Y = C @ X @ C.T
    return float(w @ np.diag(Y)), np.sqrt(np.diag(Y))


@pytest.mark.parametrize("active, weights", [(False, WEIGHTS_PASSIVE), (True, WEIGHTS_ACTIVE)])
def test_sweep_matches_direct_scipy(active, weights):
    c = av.damping_from_ratio(XI, TABLE_1["ms"], TABLE_1["k"])
    res = av.sweep("absorber", active=active, W=2e-3, chunk_size=4, **paper_absorber(c), **weights)
    assert res.J.shape == (9,)
    for i in (0, 4, 8):
        J, rms = direct_J("absorber", paper_absorber(c[i]), weights, active, W=2e-3)
        assert res.J[i] == pytest.approx(J, rel=1e-9)
        assert res.rms["sprung_acceleration"][i] == pytest.approx(rms[0], rel=1e-9)
        assert res.rms["tyre_deflection"][i] == pytest.approx(rms[2], rel=1e-9)


def test_sweep_grid_shapes_and_chunking_agree():
    c = av.damping_from_ratio(XI, TABLE_1["ms"], TABLE_1["k"])[:, None]
    rho3 = np.logspace(-6, -3, 4)[None, :]
    p = paper_absorber(c)
    calls = []
    a = av.sweep("absorber", active=True, W=1.0, chunk_size=5, progress=lambda d, t: calls.append((d, t)),
                 **p, rho1=5e4, rho2=5e3, rho3=rho3)
    b = av.sweep("absorber", active=True, W=1.0, chunk_size=1000, **p, rho1=5e4, rho2=5e3, rho3=rho3)
    assert a.J.shape == (9, 4)
    # Not bit for bit: solve_care takes the Schur path for batches of at most 12 members and the
    # batched path above, so chunks of 5 and one chunk of 36 differ by rounding (2.7e-15 seen).
    np.testing.assert_allclose(a.J, b.J, rtol=1e-13, atol=0)
    assert calls[-1] == (8, 8) and len(calls) == 8


def test_sweep_on_a_local_dask_cluster():
    distributed = pytest.importorskip("dask.distributed")
    da = pytest.importorskip("dask.array")
    c = av.damping_from_ratio(XI, TABLE_1["ms"], TABLE_1["k"])
    expected = av.sweep("absorber", active=True, W=1.0, **paper_absorber(c), **WEIGHTS_ACTIVE)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        on_cluster = av.sweep("absorber", active=True, W=1.0, client=client, chunk_size=3,
                              **paper_absorber(c), **WEIGHTS_ACTIVE)
        np.testing.assert_allclose(on_cluster.J, expected.J, rtol=1e-12)
        lazy = av.sweep("absorber", active=True, W=1.0, **paper_absorber(da.from_array(c, chunks=4)), **WEIGHTS_ACTIVE)
        np.testing.assert_allclose(lazy.J.compute(), expected.J, rtol=1e-12)
        np.testing.assert_allclose(lazy.rms["tyre_deflection"].compute(), expected.rms["tyre_deflection"], rtol=1e-12)


def test_batched_weights_widen_a_passive_design():
    """J depends on the weights even where A does not: the batch must carry them."""
    rho1 = np.array([1e3, 5e4])
    design = av.passive_design("absorber", **paper_absorber(), rho1=rho1, rho2=5e3, rho3=0.0)
    assert design.shape == (2,)
    for i in range(2):
        J, _ = direct_J("absorber", paper_absorber(), dict(rho1=rho1[i], rho2=5e3, rho3=0.0), False)
        assert design.J(1.0)[i] == pytest.approx(J, rel=1e-9)


def test_w_is_a_value_of_the_grid_and_chunking_does_not_matter():
    """J is linear in W for fixed designs: a grid over W is W times the grid at W = 1, for any chunk_size."""
    c = av.damping_from_ratio(XI[:4], TABLE_1["ms"], TABLE_1["k"])
    W = np.array([1e-3, 2e-3, 5e-3])[:, None]
    base = av.sweep("absorber", active=True, W=1.0, **paper_absorber(c), **WEIGHTS_ACTIVE)
    for chunk in (1, 2, 5, 4096):
        res = av.sweep("absorber", active=True, W=W, chunk_size=chunk, **paper_absorber(c), **WEIGHTS_ACTIVE)
        assert res.J.shape == (3, 4)
        np.testing.assert_allclose(res.J, W * base.J, rtol=1e-10)
        np.testing.assert_allclose(res.rms["tyre_deflection"], np.sqrt(W) * base.rms["tyre_deflection"], rtol=1e-10)
    per_point = av.sweep("absorber", active=False, W=np.array([1.0, 2.0, 3.0, 4.0]), chunk_size=2,
                         **paper_absorber(c), **WEIGHTS_PASSIVE)
    for i in range(4):
        J, _ = direct_J("absorber", paper_absorber(c[i]), WEIGHTS_PASSIVE, False, W=i + 1.0)
        assert per_point.J[i] == pytest.approx(J, rel=1e-9)


def test_a_matrix_intensity_on_the_grid_equals_its_scalar():
    c = av.damping_from_ratio(XI[:3], TABLE_1["ms"], TABLE_1["k"])
    W = np.array([1e-3, 4e-3, 9e-3])
    scalar = av.sweep("absorber", active=True, W=W, **paper_absorber(c), **WEIGHTS_ACTIVE)
    matrix = av.sweep("absorber", active=True, W=road.intensity_matrix(W[:, None, None]), chunk_size=2,
                      **paper_absorber(c), **WEIGHTS_ACTIVE)
    np.testing.assert_allclose(matrix.J, scalar.J, rtol=1e-12)


def test_an_empty_grid_gives_an_empty_result():
    res = av.sweep("absorber", active=True, W=1.0, **paper_absorber(np.zeros((0, 3))), **WEIGHTS_ACTIVE)
    assert res.shape == (0, 3) and res.J.shape == (0, 3) and res.rms["tyre_deflection"].shape == (0, 3)
    assert res.outcome.ok


def undamped_grid():
    """Absorber designs over c x cd with c = cd = 0 at one point: its modes are undamped."""
    c = np.array([0.0, 1500.0, 2801.0])[:, None]
    cd = np.array([0.0, paper_absorber()["cd"]])[None, :]
    values = dict(paper_absorber(c), **WEIGHTS_PASSIVE)
    values["cd"] = cd
    return values


def expected_unstable(values):
    """Where A is not Hurwitz, from the eigenvalues (an independent verdict)."""
    A, _, _ = av.load_model("absorber").state_space(**{k: v for k, v in values.items() if not k.startswith("rho")})
    lam = np.linalg.eigvals(A)
    return lam.real.max(axis=-1) >= -1e-9 * np.abs(lam).max(axis=-1)


def test_a_passive_sweep_with_undamped_points_returns_the_others():
    values = undamped_grid()
    unstable = expected_unstable(values)
    assert unstable.sum() == 1 and unstable[0, 0]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = av.sweep("absorber", control="passive", W=1.0, errors="nan", chunk_size=4, **values)
    assert [w.category for w in caught] == [BatchMemberWarning]
    assert "sweep" in str(caught[0].message)
    np.testing.assert_array_equal(res.outcome.failed, unstable)
    assert list(res.outcome.reasons) == [(0, 0)]
    assert np.isnan(res.J[0, 0]) and np.isnan(res.rms["tyre_deflection"][0, 0])
    # the other points: as a sweep of those points alone, and as SciPy's
    stable = {k: np.broadcast_to(v, unstable.shape)[~unstable] for k, v in values.items()}
    alone = av.sweep("absorber", active=False, W=1.0, **stable)
    np.testing.assert_array_equal(res.J[~unstable], alone.J)
    for name in res.rms:
        np.testing.assert_array_equal(res.rms[name][~unstable], alone.rms[name])
    for n in range(alone.J.size):
        J, _ = direct_J("absorber", {k: stable[k][n] for k in paper_absorber()}, WEIGHTS_PASSIVE, False)
        assert alone.J[n] == pytest.approx(J, rel=1e-7)  # c = 0 leaves the wheel hop lightly damped


def test_a_passive_sweep_with_undamped_points_raises_naming_the_grid_index():
    with pytest.raises(av.NotStableError, match=r"sweep: failed at grid index \(0, 0\)"):
        av.sweep("absorber", active=False, W=1.0, chunk_size=4, **undamped_grid())


def test_a_closed_loop_fails_per_member_for_its_covariance():
    design = av.passive_design("absorber", errors="nan", **undamped_grid())
    assert design.outcome.ok  # nothing fails at the design itself
    with pytest.warns(BatchMemberWarning, match=r"\bJ: 1 of 6 members failed"):
        J, outcome = design.J(2e-3, return_outcome=True)
    assert outcome.indices == [(0, 0)] and np.isnan(J[0, 0]) and np.isfinite(J[~outcome.failed]).all()
    with pytest.raises(av.NotStableError, match=r"batch index \(0, 0\)"):
        design.J(2e-3, errors="raise")


def oscillator_model():
    """A mass on a spring and damper over a moving base, with an actuator of gain g.

    States z - h and z'; outputs stroke, velocity and actuator force.  No
    checks of its own: where c < 0 and g = 0 the mode is unstable and the
    actuator cannot reach it, so (A, B2) is not stabilisable and that LQR
    design fails.
    """
    mod = types.ModuleType("oscillator_model")
    mod.__dict__.update(
        NAME="oscillator", PARAMETERS=("m", "k", "c", "g"), PARAMETER_UNITS=("kg", "N/m", "N*s/m", "1"),
        WEIGHTS=("rho1", "rho3"), STATES=("x1", "x2"), STATE_DEFINITIONS=("z - h", "z'"),
        STATE_UNITS=("m", "m/s"), CONTROLS=("u",), DISTURBANCES=("d",),
        OUTPUTS=("stroke", "velocity", "actuator_force"), OUTPUT_UNITS=("m", "m/s", "N"),
        COST=(("stroke", "rho1"), ("velocity", 1.0), ("actuator_force", "rho3")), INPUTS_SHA256="0" * 64,
    )

    def state_space(m, k, c, g):
        m, k, c, g = np.broadcast_arrays(*(np.asarray(v, float) for v in (m, k, c, g)))
        A = np.zeros(m.shape + (2, 2))
        A[..., 0, 1], A[..., 1, 0], A[..., 1, 1] = 1.0, -k / m, -c / m
        B1 = np.zeros(m.shape + (2, 1))
        B1[..., 0, 0], B1[..., 1, 0] = -1.0, c / m
        B2 = np.zeros(m.shape + (2, 1))
        B2[..., 1, 0] = g / m
        return A, B1, B2

    def outputs(m, k, c, g):
        shape = np.broadcast_shapes(*(np.shape(v) for v in (m, k, c, g)))
        C = np.broadcast_to(np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]]), shape + (3, 2))
        D = np.broadcast_to(np.array([[0.0], [0.0], [1.0]]), shape + (3, 1))
        return C, D

    def cost(m, k, c, g, rho1, rho3):
        shape = np.broadcast_shapes(*(np.shape(v) for v in (m, k, c, g, rho1, rho3)))
        Q = np.zeros(shape + (2, 2))
        Q[..., 0, 0], Q[..., 1, 1] = rho1, 1.0
        return Q, np.zeros(shape + (2, 1)), np.broadcast_to(np.asarray(rho3, float), shape)[..., None, None]

    mod.state_space, mod.outputs, mod.cost = state_space, outputs, cost
    return av.load_model(mod)


def test_an_lqr_sweep_with_unstabilisable_points_returns_the_others():
    model = oscillator_model()
    values = dict(m=2.0, k=50.0, c=np.array([-1.0, 0.5, 3.0])[:, None], g=np.array([0.0, 1.0])[None, :],
                  rho1=10.0, rho3=0.1)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = av.sweep(model, control="lqr", W=1.0, errors="nan", chunk_size=4, **values)
    assert [w.category for w in caught] == [BatchMemberWarning]
    assert res.outcome.indices == [(0, 0)]
    for i, j in [(0, 1), (1, 0), (1, 1), (2, 0), (2, 1)]:
        alone = av.sweep(model, active=True, W=1.0, **dict(values, c=values["c"][i, 0], g=values["g"][0, j]))
        assert res.J[i, j] == pytest.approx(float(alone.J), rel=1e-12)
        # and against SciPy: Riccati then Lyapunov of the closed loop
        A, B1, B2 = model.module.state_space(2.0, 50.0, values["c"][i, 0], values["g"][0, j])
        Q, N, R = model.module.cost(2.0, 50.0, values["c"][i, 0], values["g"][0, j], 10.0, 0.1)
        P = sl.solve_continuous_are(A, B2, Q, R)
        G = np.linalg.solve(R, B2.T @ P)
        X = sl.solve_continuous_lyapunov(A - B2 @ G, -B1 @ B1.T)
        J = 10.0 * X[0, 0] + X[1, 1] + 0.1 * (G @ X @ G.T)[0, 0]
        assert res.J[i, j] == pytest.approx(J, rel=1e-8)
    with pytest.raises(av.RiccatiError, match=r"sweep: failed at grid index \(0, 0\)"):
        av.sweep(model, active=True, W=1.0, **values)


def test_an_lqr_design_with_errors_nan_marks_its_failed_members():
    model = oscillator_model()
    with pytest.warns(BatchMemberWarning, match=r"design: 1 of"):
        design = av.lqr_design(model, errors="nan", m=2.0, k=50.0, c=np.array([-1.0, 1.0]), g=0.0,
                               rho1=10.0, rho3=0.1)
    assert design.outcome.indices == [(0,)] and np.isnan(design.G[0]).all() and np.isfinite(design.G[1]).all()
    with pytest.raises(ValueError, match=r"the design failed at batch index 0"):
        design.J(1.0, errors="raise")
    with pytest.raises(ValueError, match=r"closed_loop: the design failed at batch index 0"):
        av.simulate_road(design, 1e-3, 1e-3, 10)
    with pytest.warns(BatchMemberWarning, match=r"\bJ: 1 of 2 members failed .* stabilisable"):
        J, outcome = design.J(1.0, return_outcome=True)  # the design's errors="nan" is the default
    assert outcome.indices == [(0,)] and np.isnan(J[0]) and np.isfinite(J[1])


def test_rtol_reaches_the_riccati_solver_of_a_design_and_of_a_sweep():
    """The Riccati error says 'a larger rtol accepts it', but lqr_design and sweep take it too."""
    values = dict(paper_absorber(), **WEIGHTS_ACTIVE)
    with pytest.raises(av.RiccatiError, match=r"could not be solved to rtol=1e-30 .* a larger rtol accepts it"):
        av.lqr_design("absorber", rtol=1e-30, **values)
    with pytest.raises(av.RiccatiError, match=r"sweep: failed at grid index .* rtol=1e-30"):
        av.sweep("absorber", active=True, W=1.0, rtol=1e-30, **values)
    loose = av.sweep("absorber", active=True, W=1.0, rtol=1e-6, **values)
    J, _ = direct_J("absorber", paper_absorber(), WEIGHTS_ACTIVE, True)
    assert loose.J == pytest.approx(J, rel=1e-9)


def test_dask_array_values_are_checked_like_the_others_and_errors_name_grid_indices():
    """With a Dask value, rho3=True, k='1' and k=None are refused by name, a W of the wrong length too
    (not a Dask chunk error), and a failing point is named by its grid index, not its index inside its block."""
    da = pytest.importorskip("dask.array")
    p = paper_absorber()
    c = da.from_array(np.array([[2801.0, 2801.0, 0.0, 1000.0]] * 2), chunks=(1, 2))
    cd = da.from_array(np.array([[p["cd"], p["cd"], 0.0, p["cd"]]] * 2), chunks=(1, 2))
    values = dict(p, c=c, cd=cd, **WEIGHTS_PASSIVE)
    for bad, error, match in [(dict(rho3=True), TypeError, r"rho3 must be a real array; got boolean"),
                              (dict(k="1"), TypeError, r"k must be a real array; got string"),
                              (dict(k=None), TypeError, r"k must be a real array; got None"),
                              (dict(W=np.ones(3)), ValueError, r"sweep values do not broadcast to one grid: .* W \(3,\)"),
                              (dict(W=True), TypeError, r"W \(noise intensity\) must be a real array")]:
        with pytest.raises(error, match=match):
            av.sweep("absorber", active=False, **dict(dict(values, W=1.0), **bad))
    lazy = av.sweep("absorber", active=False, W=1.0, **values)
    with pytest.raises(av.NotStableError, match=r"sweep: failed at grid index \([01], 2\)"):
        lazy.J.compute(scheduler="synchronous")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BatchMemberWarning)
        J = av.sweep("absorber", active=False, W=1.0, errors="nan", **values).J.compute(scheduler="synchronous")
        expected = av.sweep("absorber", active=False, W=1.0, errors="nan", **dict(values, c=c.compute(), cd=cd.compute())).J
    np.testing.assert_array_equal(J, expected)
    assert np.isnan(J[:, 2]).all() and np.isfinite(np.delete(J, 2, axis=1)).all()


# --- empty batches, failing points and chunk sizes over random grids


def test_an_empty_batch_of_designs_gives_empty_results_everywhere():
    """An empty batch (a parameter of shape (0,)) gives empty results in the designs, J, the frequency
    response and the step check of simulate_road."""
    from helpers import paper_absorber

    values = dict(paper_absorber(np.array([])), **weights("absorber", True))
    for design in (av.passive_design("absorber", **values), av.lqr_design("absorber", **values)):
        assert design.shape == (0,) and design.J(1.0).shape == (0,) and design.rms(1.0)["tyre_deflection"].shape == (0,)
        assert av.frequency_response(design.A, design.B1, design.C, omega=[1.0, 2.0]).shape == (0, 2, 6, 1)
        assert av.simulate_road(design, 1e-3, 1e-3, 5).outputs["tyre_deflection"].shape == (0, 1, 5)


def test_errors_nan_marks_exactly_the_failing_points_whatever_the_chunks():
    """Undamped points (c = cd = 0) scattered over a 4 x 5 grid with a per-column W: NaN exactly there, for
    every chunk size, the reasons keyed by grid index, and every other point equal to a sweep of it alone."""
    from helpers import paper_absorber

    rng = np.random.default_rng(CATALOGUE_SEED)
    c, cd = rng.uniform(500.0, 4000.0, (4, 5)), np.full((4, 5), paper_absorber()["cd"])
    fail = rng.random((4, 5)) < 0.3
    c[fail] = cd[fail] = 0.0
    values = dict(paper_absorber(), c=c, cd=cd, **weights("absorber", False))
    W = rng.uniform(1e-3, 2e-3, (1, 5))
    alone = av.sweep("absorber", active=False, W=np.broadcast_to(W, fail.shape)[~fail],
                     **{k: np.broadcast_to(v, fail.shape)[~fail] for k, v in values.items()})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", av.BatchMemberWarning)
        for chunk in (1, 3, 4, 7, 100):
            res = av.sweep("absorber", active=False, errors="nan", chunk_size=chunk, W=W, **values)
            np.testing.assert_array_equal(res.outcome.failed, fail)
            assert sorted(res.outcome.reasons) == [tuple(int(i) for i in row) for row in np.argwhere(fail)]
            assert np.isnan(res.J[fail]).all()
            np.testing.assert_array_equal(res.J[~fail], alone.J)
            np.testing.assert_array_equal(res.rms["tyre_deflection"][~fail], alone.rms["tyre_deflection"])


@pytest.mark.parametrize("trial", range(4))
def test_sweeps_do_not_depend_on_chunk_size_for_random_grids_and_intensities(trial):
    """Random broadcastable shapes for every parameter, weight and W (1 to 3 axes), four shipped models:
    bit-identical J and r.m.s. for chunk sizes 1, 2, 3, 7 and one chunk; J linear in W; W marked as a
    1 x 1 intensity matrix gives the same."""
    name = ["absorber", "wheel_absorber", "active_suspension", "seat_absorber"][trial]
    rng = np.random.default_rng(CATALOGUE_SEED + trial)
    shape = tuple(int(s) for s in rng.integers(1, 4, size=rng.integers(1, 4)))

    def sub():  # a random shape that broadcasts to ``shape``
        return tuple(s if rng.random() < 0.5 else 1 for s in shape)[rng.integers(0, len(shape)):]

    values = {k: v * rng.uniform(0.7, 1.3, sub()) for k, v in base_values(name).items()}
    w = dict(weights(name, True), rho3=10 ** rng.uniform(-6, -4, sub()))
    W = rng.uniform(1e-4, 1e-2, sub())
    whole = av.sweep(name, active=True, W=W, chunk_size=10**6, **values, **w)
    assert whole.J.shape == np.broadcast_shapes(*(np.shape(v) for v in [*values.values(), *w.values(), W]))
    for chunk in (1, 2, 3, 7):
        res = av.sweep(name, active=True, W=W, chunk_size=chunk, **values, **w)
        np.testing.assert_array_equal(res.J, whole.J)
        for output in res.rms:
            np.testing.assert_array_equal(res.rms[output], whole.rms[output])
    unit = av.sweep(name, active=True, W=1.0, chunk_size=5, **values, **w)
    np.testing.assert_allclose(whole.J, W * unit.J, rtol=1e-10)
    marked = av.sweep(name, active=True, W=av.intensity_matrix(W[..., None, None]), chunk_size=4, **values, **w)
    np.testing.assert_allclose(marked.J, whole.J, rtol=1e-12)


# --- every catalogue model designs, sweeps, responds and simulates as SciPy says


def intensity(q):
    """A correlated matrix intensity of q roads (for q = 1, a scalar)."""
    if q == 1:
        return 2e-3, 2e-3 * np.eye(1)
    M = 2e-3 * (0.6 * np.eye(q) + 0.4 * np.ones((q, q)))
    return av.intensity_matrix(M), M


@pytest.mark.parametrize("name, active", KINDS)
def test_every_catalogue_model_designs_sweeps_responds_and_simulates_as_scipy_says(name, active):
    model = av.load_model(name)
    values = dict(base_values(name), **weights(name, active))
    design = (av.lqr_design if active else av.passive_design)(model, **values)
    params, w = model.split_values(values)
    A, B1, B2 = model.state_space(**params)
    C, D = model.output_matrices(**params)
    if active:  # the gain of eq. (16) from SciPy's CARE with the cross term
        Q, N, R = model.cost(**values)
        P = sl.solve_continuous_are(A, B2, Q, R, s=N)
        np.testing.assert_allclose(design.G, np.linalg.solve(R, B2.T @ P + N.T), rtol=1e-6,
                                   atol=1e-9 * np.abs(design.G).max())
    Acl, Ccl = A - B2 @ design.G, C - D @ design.G
    Wd, M = intensity(len(model.disturbances))
    X = scipy_covariance(Acl, B1, M)
    Y = np.diag(Ccl @ X @ Ccl.T)
    rms = design.rms(Wd)
    for i, out in enumerate(model.outputs):
        assert rms[out] == pytest.approx(math.sqrt(max(Y[i], 0.0)), rel=1e-6, abs=1e-9 * math.sqrt(Y.max())), out
    assert design.J(Wd) == pytest.approx(float(design.output_weights @ Y), rel=1e-7)
    # a grid of two dampings: each point is its own design
    damping = next(p for p in ("c", "cf") if p in model.parameters)
    grid = dict(values, **{damping: values[damping] * np.array([0.7, 1.3])})
    swept = av.sweep(model, active=active, W=Wd, **grid)
    for j in range(2):
        one = (av.lqr_design if active else av.passive_design)(model, **dict(values, **{damping: grid[damping][j]}))
        assert swept.J[j] == pytest.approx(float(one.J(Wd)), rel=1e-9)
    # frequency responses of the closed loop to every road, by SciPy's complex solves
    omega = np.array([0.3, 6.0, 60.0])
    H = av.frequency_response(design, omega=omega)
    assert H.shape == (3, len(model.outputs), len(model.disturbances))
    for f, wf in enumerate(omega):
        expected = Ccl @ sl.solve(1j * wf * np.eye(model.n) - Acl, B1.astype(complex))
        np.testing.assert_allclose(H[f], expected, rtol=1e-9, atol=1e-12 * np.abs(expected).max())
    # simulation on the correlated roads: the ZOH recursion of scipy.signal on the very same samples
    dt = 0.02 / np.abs(np.linalg.eigvals(Acl)).max()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", av.CoarseStepWarning)
        sim = av.simulate_road(design, Wd, dt, 200, rng=3)
    d = sim.d[:, 0, :]
    _, y, _ = ss.dlsim(ss.cont2discrete((Acl, B1, Ccl, np.zeros((Ccl.shape[0], B1.shape[1]))), dt, method="zoh"), d)
    for i, out in enumerate(model.outputs):
        np.testing.assert_allclose(sim.outputs[out][0], y[:, i], rtol=1e-7, atol=1e-9 * np.abs(y).max())
