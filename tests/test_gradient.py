"""Exact gradients of J, output variances, a_w^2 and the LQG measures (avabsorber.vehicle.gradient).

Every gradient is checked against central differences of the ordinary
design functions (passive_design, lqr_design, lqg_design and their J, rms,
weighted_rms), for every shipped model, passive and LQR, on random designs:
along a random direction per member (two design calls check the whole
gradient of each member), and entry by entry for the paper's absorber.  The
two routes of the variances (one adjoint per output, one forward solve per
parameter) are compared, and one member is checked against SciPy's own
Lyapunov and Riccati solvers.
"""

import warnings
from functools import cache

import numpy as np
import pytest
import scipy.linalg as sl
from helpers import base_values

import avabsorber as av
from avabsorber.vehicle import gradient as gr
from avabsorber.vehicle.lqg import lqg_design

SEED = 1212
H = 1e-4  # step in log-parameter space of the central differences
MEMBERS = 3
KINDS = [(name, design) for name in av.catalogue() for design in ("passive", "lqr")
         if design == "passive" or av.load_model(name).m > 0]
SENSORS = {"sprung_acceleration": 1e-3, "suspension_stroke": 1e-6}


def positive_weights(name):
    w = {"rho0": 1.0, "rho1": 5e4, "rho2": 5e3, "rho3": 1e-5}
    return {k: w[k] for k in av.load_model(name).weights}


@cache
def case(name, seed=SEED):
    """Random values (parameters and weights, all positive) of MEMBERS designs, and a random direction each."""
    rng = np.random.default_rng(seed)
    model = av.load_model(name)
    base = dict(base_values(name), **positive_weights(name))
    values = {k: v * rng.uniform(0.8, 1.25, MEMBERS) for k, v in base.items()}
    direction = rng.standard_normal((MEMBERS, len(model.parameters) + len(model.weights)))
    return values, direction


def moved(values, names, direction, t):
    """theta_k exp(t u_k) for every name."""
    return {k: v * np.exp(t * direction[:, names.index(k)]) if k in names else v for k, v in values.items()}


def directional(f, values, names, direction):
    """Central difference of f along log-parameter directions, per member."""
    return (f(moved(values, names, direction, H)) - f(moved(values, names, direction, -H))) / (2 * H)


def along(gradient, values, names, direction):
    """sum_k dF/dtheta_k theta_k u_k: the exact directional derivative (gradient of shape (S, P, ...))."""
    scale = np.stack([values[k] for k in names], axis=-1) * direction
    return np.einsum("sk...,sk->s...", gradient, scale)


def make(design):
    return lambda name, **values: av.design(name, design, **values)


def J_of(name, design):
    return lambda v: make(design)(name, **v).J(W=1.0)


def variances_of(name, design):
    return lambda v: np.stack(list(make(design)(name, **v).rms(W=1.0).values()), axis=-1) ** 2


def names_of(name):
    model = av.load_model(name)
    return model.parameters + model.weights


def relative(exact, numeric, value):
    return np.abs(exact - numeric) / np.abs(value)


@pytest.mark.parametrize("name, design", KINDS)
def test_J_gradient_matches_central_differences_of_the_designs_J_for_every_shipped_model(name, design):
    values, u = case(name)
    names = names_of(name)
    J, dJ = gr.J_gradient(name, W=1.0, control=design, **values)
    assert dJ.shape == (MEMBERS, len(names))
    np.testing.assert_allclose(J, J_of(name, design)(values), rtol=1e-12)
    err = relative(along(dJ, values, names, u), directional(J_of(name, design), values, names, u), J)
    assert err.max() < 1e-6, err


@pytest.mark.parametrize("name, design", KINDS)
def test_variance_gradients_match_central_differences_of_the_designs_rms_for_every_shipped_model(name, design):
    values, u = case(name)
    names = names_of(name)
    v, dv = gr.variance_gradient(name, W=1.0, control=design, **values)
    p = len(av.load_model(name).outputs)
    assert v.shape == (MEMBERS, p) and dv.shape == (MEMBERS, len(names), p)
    np.testing.assert_allclose(v, variances_of(name, design)(values), rtol=1e-11, atol=0)
    numeric = directional(variances_of(name, design), values, names, u)
    floor = 1e-12 * v.max(axis=-1, keepdims=True)  # an output identically zero (a passive loop's force)
    err = np.abs(along(dv, values, names, u) - numeric) / np.maximum(v, floor)
    assert err.max() < 1e-5, err


ACCELERATION = {name: next(o for o, u in zip(av.load_model(name).outputs, av.load_model(name).output_units)
                           if u == "m/s^2") for name in av.catalogue()}


@pytest.mark.parametrize("name, design", KINDS)
def test_weighted_variance_gradient_matches_central_differences_of_weighted_rms_for_every_shipped_model(name, design):
    values, u = case(name)
    names = names_of(name)
    output = ACCELERATION[name]
    a2, da2 = gr.weighted_variance_gradient(name, W=1.0, control=design, output=output, **values)
    f = lambda v: make(design)(name, **v).weighted_rms(W=1.0, output=output) ** 2
    np.testing.assert_allclose(a2, f(values), rtol=1e-11)
    err = relative(along(da2, values, names, u), directional(f, values, names, u), a2)
    assert err.max() < 1e-6, err


@pytest.mark.parametrize("design", ["passive", "lqr"])
def test_every_entry_of_the_absorbers_gradients_matches_its_own_central_difference(design):
    """The directional checks cannot tell which entry is wrong; here each parameter and weight alone."""
    values, _ = case("absorber")
    names = names_of("absorber")
    J, dJ = gr.J_gradient("absorber", W=1.0, control=design, **values)
    v, dv = gr.variance_gradient("absorber", W=1.0, control=design, **values)
    for k, name in enumerate(names):
        e = np.zeros((MEMBERS, len(names)))
        e[:, k] = 1.0
        num = directional(J_of("absorber", design), values, names, e) / values[name]
        assert (relative(dJ[:, k], num, J / values[name]) < 1e-6).all(), name
        numv = directional(variances_of("absorber", design), values, names, e) / values[name][:, None]
        floor = 1e-12 * v.max(axis=-1, keepdims=True)
        assert (np.abs(dv[:, k] - numv) * values[name][:, None] / np.maximum(v, floor) < 1e-5).all(), name


def test_the_derivative_of_J_by_a_weight_is_the_variance_it_weighs():
    """J = sum_i w_i var_i with the passive loop independent of w: dJ/drho = var of rho's output (closed form)."""
    values, _ = case("absorber")
    model = av.load_model("absorber")
    _, dJ = gr.J_gradient("absorber", model.weights, W=1.0, **values)
    v, _ = gr.variance_gradient("absorber", ["k"], W=1.0, **values)
    terms = dict(model.cost_terms)
    for k, weight in enumerate(model.weights):
        (output,) = [o for o in model.outputs if terms.get(o) == weight]
        np.testing.assert_allclose(dJ[:, k], v[:, model.output_index(output)], rtol=1e-12)


@pytest.mark.parametrize("design", ["passive", "lqr"])
def test_the_adjoint_and_the_forward_routes_of_the_variances_agree(design):
    """One Lyapunov solve per output (p <= P) against one per parameter (P < p): two derivations."""
    values, _ = case("seat_absorber")
    names = names_of("seat_absorber")
    _, adjoint = gr.variance_gradient("seat_absorber", W=1.0, control=design, **values)  # 8 outputs < 14 names
    for k in (0, 5, len(names) - 1):
        _, forward = gr.variance_gradient("seat_absorber", [names[k]], W=1.0, control=design, **values)
        np.testing.assert_allclose(forward[:, 0], adjoint[:, k], rtol=1e-9, atol=1e-12 * np.abs(adjoint).max())


def _scipy_J(name, design, values):
    """J of one member by SciPy alone: Lyapunov (passive) or the CARE's P (J = W tr(B1^T P B1))."""
    model = av.load_model(name)
    params, weights = model.split_values(values)
    A, B1, B2 = model.state_space(**params)
    C, _ = model.output_matrices(**params)
    w = model.output_weights(**weights)
    if design == "passive":
        X = sl.solve_continuous_lyapunov(A, -B1 @ B1.T)
        return float(np.einsum("i,ij,jk,ik->", w, C, X, C))
    Q, N, R = model.cost(**params, **weights)
    P = sl.solve_continuous_are(A, B2, Q, R, s=N)
    return float(np.trace(B1.T @ P @ B1))


@pytest.mark.parametrize("design", ["passive", "lqr"])
def test_J_gradient_of_one_member_agrees_with_central_differences_of_scipys_solvers(design):
    values, _ = case("wheel_absorber")
    one = {k: float(v[0]) for k, v in values.items()}
    names = names_of("wheel_absorber")
    J, dJ = gr.J_gradient("wheel_absorber", W=1.0, control=design, **one)
    assert np.shape(J) == () and dJ.shape == (len(names),)
    np.testing.assert_allclose(J, _scipy_J("wheel_absorber", design, one), rtol=1e-9)
    for k, name in enumerate(names):
        h = H * one[name]
        num = (_scipy_J("wheel_absorber", design, {**one, name: one[name] + h})
               - _scipy_J("wheel_absorber", design, {**one, name: one[name] - h})) / (2 * h)
        assert abs(dJ[k] - num) * one[name] < 1e-6 * J, name


@cache
def lqg_case():
    values, u = case("absorber")
    return values, u, names_of("absorber")


def test_lqg_J_gradient_matches_central_differences_of_the_lqg_designs_J():
    """Stationary in both gains: the explicit derivative of the z-loop is the whole of it."""
    values, u, names = lqg_case()
    J, dJ = gr.J_gradient("absorber", W=1.0, control="lqg", sensors=SENSORS, **values)
    f = lambda v: lqg_design("absorber", SENSORS, 1.0, **v).J(1.0)
    np.testing.assert_allclose(J, f(values), rtol=1e-11)
    assert (relative(along(dJ, values, names, u), directional(f, values, names, u), J) < 1e-6).all()


def test_lqg_variance_gradients_match_central_differences_of_the_lqg_designs_rms():
    """Not stationary: both gains' derivatives (regulator and filter) enter."""
    values, u, names = lqg_case()
    v, dv = gr.variance_gradient("absorber", W=1.0, control="lqg", sensors=SENSORS, **values)
    f = lambda x: np.stack(list(lqg_design("absorber", SENSORS, 1.0, **x).rms(1.0).values()), axis=-1) ** 2
    np.testing.assert_allclose(v, f(values), rtol=1e-11)
    err = np.abs(along(dv, values, names, u) - directional(f, values, names, u)) / v
    assert err.max() < 1e-5, err


def _lqg_weighted(values):
    """a_w^2 of the LQG loop under road and sensor noise, built by hand with append_weighting."""
    from avabsorber.numerics import intensity_matrix, state_covariance
    from avabsorber.vehicle.iso2631 import append_weighting

    d = lqg_design("absorber", SENSORS, 1.0, **values)
    loop = d.closed_loop
    B = np.concatenate([loop.B1, d.B_noise], axis=-1)
    A, Ba, Ca, _ = append_weighting(loop.A, B, loop.C, 0, "Wk")
    noise = np.zeros(B.shape[:-2] + (B.shape[-1],) * 2)
    noise[..., :1, :1], noise[..., 1:, 1:] = 1.0, d.V
    X = state_covariance(A, Ba, intensity_matrix(noise))
    return np.einsum("...i,...ij,...j->...", Ca[..., -1, :], X, Ca[..., -1, :])


def test_lqg_weighted_variance_gradient_matches_a_loop_built_by_hand():
    values, u, names = lqg_case()
    a2, da2 = gr.weighted_variance_gradient("absorber", W=1.0, control="lqg", sensors=SENSORS, **values)
    np.testing.assert_allclose(a2, _lqg_weighted(values), rtol=1e-11)
    assert (relative(along(da2, values, names, u), directional(_lqg_weighted, values, names, u), a2) < 1e-6).all()


def test_a_batch_is_its_members_one_by_one_with_weights_and_W_batched_too():
    values, _ = case("absorber")
    grid = {k: v[:, None] for k, v in values.items()}
    grid["rho1"] = np.array([1e3, 5e4])  # the weights widen the batch to (3, 2)
    W = np.array([[0.5], [1.0], [2.0]])
    J, dJ = gr.J_gradient("absorber", ["k", "rho1", "c"], W=W, control="lqr", **grid)
    v, dv = gr.variance_gradient("absorber", ["rho1", "kd"], W=W, control="lqr", outputs=["tyre_deflection"], **grid)
    assert J.shape == (3, 2) and dJ.shape == (3, 2, 3) and v.shape == (3, 2, 1) and dv.shape == (3, 2, 2, 1)
    for i, j in np.ndindex(3, 2):
        one = {k: float(np.broadcast_to(x, (3, 2))[i, j]) for k, x in grid.items()}
        Ji, dJi = gr.J_gradient("absorber", ["k", "rho1", "c"], W=float(W[i, 0]), control="lqr", **one)
        vi, dvi = gr.variance_gradient("absorber", ["rho1", "kd"], W=float(W[i, 0]), control="lqr",
                                       outputs=["tyre_deflection"], **one)
        np.testing.assert_allclose([J[i, j], *dJ[i, j]], [Ji, *dJi], rtol=1e-10)
        np.testing.assert_allclose(v[i, j], vi, rtol=1e-12)
        np.testing.assert_allclose(dv[i, j], dvi, rtol=1e-9, atol=1e-12 * np.abs(dvi).max())
    # a matrix intensity of one disturbance is the scalar one
    Jm, dJm = gr.J_gradient("absorber", ["k"], W=av.vehicle.road.intensity_matrix(np.full((1, 1), 2.0)),
                            control="lqr", **{k: float(x[0]) for k, x in values.items()})
    J2, dJ2 = gr.J_gradient("absorber", ["k"], W=2.0, control="lqr", **{k: float(x[0]) for k, x in values.items()})
    np.testing.assert_allclose([Jm, *dJm], [J2, *dJ2], rtol=1e-12)


def _with_an_undamped_member():
    values, _ = case("absorber")
    values = {k: v.copy() for k, v in values.items()}
    values["c"][1], values["cd"][1] = 0.0, 0.0  # no damper at all: undamped modes, no steady state
    return values


def test_errors_nan_gives_nan_for_the_unstable_member_and_the_others_unchanged():
    values = _with_an_undamped_member()
    with pytest.warns(av.BatchMemberWarning, match="J_gradient: 1 of 3 members failed"):
        J, dJ = gr.J_gradient("absorber", W=1.0, errors="nan", **values)
    assert np.isnan(J[1]) and np.isnan(dJ[1]).all()
    keep = [0, 2]
    J0, dJ0 = gr.J_gradient("absorber", W=1.0, **{k: v[keep] for k, v in values.items()})
    np.testing.assert_allclose(J[keep], J0, rtol=1e-13)
    np.testing.assert_allclose(dJ[keep], dJ0, rtol=1e-12)
    with pytest.raises(ValueError, match="Hurwitz.*batch index 1"):
        gr.variance_gradient("absorber", W=1.0, **values)


def test_large_batches_run_in_blocks_with_the_same_numbers_and_whole_batch_indices(monkeypatch):
    values = _with_an_undamped_member()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", av.BatchMemberWarning)
        whole = gr.variance_gradient("absorber", W=1.0, control="passive", errors="nan", **values)
        monkeypatch.setattr(gr, "_BLOCK_BYTES", 1)  # one member per block
        blocks = gr.variance_gradient("absorber", W=1.0, control="passive", errors="nan", **values)
    np.testing.assert_array_equal(whole.value, blocks.value)
    np.testing.assert_allclose(blocks.gradient, whole.gradient, rtol=1e-12, equal_nan=True)
    with pytest.raises(ValueError, match="batch index 1"):
        gr.J_gradient("absorber", W=1.0, **values)
    lqr = gr.J_gradient("absorber", ["k", "rho3"], W=1.0, control="lqr", **case("absorber")[0])
    monkeypatch.setattr(gr, "_BLOCK_BYTES", 10**9)
    np.testing.assert_allclose(gr.J_gradient("absorber", ["k", "rho3"], W=1.0, control="lqr",
                                             **case("absorber")[0]).gradient, lqr.gradient, rtol=1e-12)


@pytest.mark.parametrize("name, design", [("absorber", "lqr"), ("half_car_absorbers", "lqr"), ("absorber", "lqg")])
def test_J_is_stationary_in_the_gains_the_total_derivative_equals_the_explicit_one(name, design):
    """J = sum_i w_i v_i: from the variances' gradients (the gains moving, dK and dL included) it must be
    the J gradient with the gains held fixed, which is the claim that J is stationary in them."""
    values, _ = case(name)
    model = av.load_model(name)
    sensors = SENSORS if design == "lqg" else None
    J, dJ = gr.J_gradient(name, W=1.0, control=design, sensors=sensors, **values)
    v, dv = gr.variance_gradient(name, W=1.0, control=design, sensors=sensors, **values)
    w = model.output_weights(**model.split_values(values)[1])
    dw = np.array([[1.0 if dict(model.cost_terms).get(o) == k else 0.0 for o in model.outputs]
                   for k in model.parameters + model.weights])
    total = np.einsum("skp,sp->sk", dv, w) + v @ dw.T
    np.testing.assert_allclose(np.einsum("sp,sp->s", w, v), J, rtol=1e-10)
    np.testing.assert_allclose(total, dJ, rtol=1e-7, atol=1e-9 * np.abs(dJ).max())


def _synthetic(theta):
    """A stable loop whose A, B, C and weights all depend on two parameters (no shipped model's B1 moves)."""
    a, b = theta
    A = np.array([[-a, 1.0, 0.0], [-2.0 * b, -0.3, a], [0.0, -1.0, -b - a]])
    B = np.array([[1.0, a], [b * b, 0.0], [0.5, a * b]])
    C = np.array([[a, 0.0, 1.0], [0.0, b, -a]])
    w = np.array([2.0 + a, 1.0])
    dA = np.array([[[-1.0, 0, 0], [0, 0, 1.0], [0, 0, -1.0]], [[0, 0, 0], [-2.0, 0, 0], [0, 0, -1.0]]])
    dB = np.array([[[0, 1.0], [0, 0], [0, b]], [[0, 0], [2 * b, 0], [0, a]]])
    dC = np.array([[[1.0, 0, 0], [0, 0, -1.0]], [[0, 0, 0], [0, 1.0, 0]]])
    dw = np.array([[1.0, 0.0], [0.0, 0.0]])
    return A, B, C, w, dA, dB, dC, dw


def test_the_J_formula_and_the_variances_with_a_moving_input_matrix_match_scipy_central_differences():
    """eq. (2)'s tr(L dB N B^T) term and the variances' dB term, which no shipped model exercises (B1 constant)."""
    theta = np.array([0.7, 1.3])
    N = np.array([[1.5, 0.2], [0.2, 0.4]])
    A, B, C, w, dA, dB, dC, dw = _synthetic(theta)
    loop = gr._Loop(A, B, N, C, w, dA, dB, dC, dw, av.BatchOutcome.none(()))
    S = sl.solve_continuous_lyapunov(A, -B @ N @ B.T)
    J, dJ, _ = gr._J(loop, S, "raise")
    _, dv, _ = gr._variances(A, B, C, dA, dB, dC, N, S, "raise")
    _, dv_forward, _ = gr._variances(A, B, C[:1], dA, dB, dC[:, :1], N, S, "raise")  # p = 1 < P = 2

    def scipy_measures(t):
        A, B, C, w, *_ = _synthetic(t)
        X = sl.solve_continuous_lyapunov(A, -B @ N @ B.T)
        var = np.diag(C @ X @ C.T)
        return np.concatenate([[w @ var], var])

    h = 1e-6
    num = np.stack([(scipy_measures(theta + h * e) - scipy_measures(theta - h * e)) / (2 * h) for e in np.eye(2)])
    np.testing.assert_allclose(J, scipy_measures(theta)[0], rtol=1e-12)
    np.testing.assert_allclose(dJ, num[:, 0], rtol=1e-7)
    np.testing.assert_allclose(dv, num[:, 1:], rtol=1e-7)
    np.testing.assert_allclose(dv_forward[:, 0], num[:, 1], rtol=1e-7)


def _random_loop(rng, batch=(4,), n=5, q=2, p=3, P=3):
    """A random stable loop with random derivatives of A, B1, C along P parameters (affine in theta)."""
    A0 = rng.normal(size=batch + (n, n)) - 3 * n ** 0.5 * np.eye(n)
    B0, C0 = rng.normal(size=batch + (n, q)), rng.normal(size=batch + (p, n))
    dA, dB, dC = (rng.normal(size=batch + (P,) + M.shape[-2:]) for M in (A0, B0, C0))
    return A0, B0, C0, dA, dB, dC


def test_h2_cost_gradient_matches_central_differences_of_scipys_lyapunov_solver():
    """The matrix-level eq. (2), against J = tr(diag(w) C S C^T) by scipy.linalg, moved along each parameter."""
    rng = np.random.default_rng(SEED)
    A, B, C, dA, dB, dC = _random_loop(rng)
    w, W = rng.uniform(0.5, 2.0, 3), 0.7
    g = gr.h2_cost_gradient(A, B, C, w, dA, dB, dC, W)

    def J(A, B, C):
        S = sl.solve_continuous_lyapunov(A, -W * B @ B.T)
        return float(np.trace(np.diag(w) @ C @ S @ C.T))

    h = 1e-6
    for i in range(A.shape[0]):
        assert np.isclose(g.value[i], J(A[i], B[i], C[i]), rtol=1e-10)
        for k in range(dA.shape[1]):
            up = J(A[i] + h * dA[i, k], B[i] + h * dB[i, k], C[i] + h * dC[i, k])
            down = J(A[i] - h * dA[i, k], B[i] - h * dB[i, k], C[i] - h * dC[i, k])
            assert np.isclose(g.gradient[i, k], (up - down) / (2 * h), rtol=1e-6, atol=1e-9 * abs(up))


def test_h2_cost_gradient_is_J_gradient_for_the_models_own_matrices():
    """The passive J_gradient of the paper's absorber equals the matrix-level one fed its matrices (weights fixed)."""
    model = av.load_model("absorber")
    values, _ = case("absorber")
    params = {p: values[p] for p in model.parameters}
    A, B1, _ = model.state_space(**params)
    C, _ = model.output_matrices(**params)
    dA, dB1, _ = model.state_space_derivatives(**params)
    dC, _ = model.output_derivatives(**params)
    w = model.output_weights(**{k: values[k] for k in model.weights})
    ours = gr.h2_cost_gradient(A, B1, C, w, dA, dB1, dC, 2.0)
    theirs = gr.J_gradient(model, model.parameters, W=2.0, **values)
    np.testing.assert_allclose(ours.value, theirs.value, rtol=1e-12)
    np.testing.assert_allclose(ours.gradient, theirs.gradient, rtol=1e-9, atol=1e-12 * np.abs(theirs.gradient).max())


def test_h2_cost_gradient_errors_nan_marks_the_unstable_member():
    rng = np.random.default_rng(SEED)
    A, B, C, dA, dB, dC = _random_loop(rng)
    A = A.copy()
    A[1] = -A[1]  # unstable
    with pytest.warns(av.BatchMemberWarning):
        g = gr.h2_cost_gradient(A, B, C, np.ones(3), dA, dB, dC, 1.0, errors="nan")
    assert np.isnan(g.value[1]) and np.isnan(g.gradient[1]).all()
    assert np.isfinite(np.delete(g.value, 1)).all() and np.isfinite(np.delete(g.gradient, 1, axis=0)).all()


# --- a two-road car under correlated roads, against central differences of SciPy's solvers


def _scipy_measures(model, values, Wm, design, sensors=None):
    """(J, variances) of the passive, LQR or LQG loop, from SciPy's CARE and Lyapunov solvers on the
    model's matrices (for LQG the z = (x, e) loop of the Kalman filter of ``sensors``)."""
    params = {p: values[p] for p in model.parameters}
    A, B1, B2 = model.state_space(**params)
    C, D = model.output_matrices(**params)
    w = np.asarray(model.output_weights(**{k: values[k] for k in model.weights}), dtype=float)
    if design == "passive":
        Az, Bz, Nz, Cz = A, B1, Wm, C
    else:
        Q, N, R = model.cost(**values)
        P = sl.solve_continuous_are(A, B2, Q, R, s=N)
        K = np.linalg.solve(R, B2.T @ P + N.T)
        Az, Bz, Nz, Cz = A - B2 @ K, B1, Wm, C - D @ K
    if design == "lqg":
        n = model.n
        Cm = np.array([C[model.output_index(s)] for s in sensors])
        V = np.diag(list(sensors.values()))
        Pf = sl.solve_continuous_are(A.T, Cm.T, B1 @ Wm @ B1.T, V)
        L = Pf @ Cm.T @ np.linalg.inv(V)
        Az = np.block([[A - B2 @ K, B2 @ K], [np.zeros((n, n)), A - L @ Cm]])
        Bz = np.block([[B1, np.zeros((n, len(V)))], [B1, -L]])
        Nz, Cz = sl.block_diag(Wm, V), np.hstack([C - D @ K, D @ K])
    X = sl.solve_continuous_lyapunov(Az, -Bz @ Nz @ Bz.T)
    y = np.diag(Cz @ X @ Cz.T)
    return float(w @ y), y


@pytest.mark.parametrize("design", ["passive", "lqr", "lqg"])
def test_gradients_of_a_two_road_car_under_correlated_roads_match_scipys_central_differences(design):
    """half_car_absorbers under a full 2 x 2 road intensity (correlated front and rear), every parameter and
    weight: J_gradient and variance_gradient against central differences of _scipy_measures."""

    from avabsorber.vehicle.gradient import J_gradient, variance_gradient
    from avabsorber.vehicle.road import intensity_matrix

    name = "half_car_absorbers"
    model = av.load_model(name)
    values = dict(base_values(name), rho0=1.0, rho1=5e4, rho2=5e3, rho3=1e-5)
    Wm = 1e-3 * np.array([[1.0, 0.6], [0.6, 0.9]])
    sensors = {"heave_acceleration": 1e-3, "stroke_front": 1e-6, "stroke_rear": 1e-6} if design == "lqg" else None
    J, dJ = J_gradient(model, W=intensity_matrix(Wm), control=design, sensors=sensors, **values)
    v, dv = variance_gradient(model, W=intensity_matrix(Wm), control=design, sensors=sensors, **values)
    J0, v0 = _scipy_measures(model, values, Wm, design, sensors)
    assert J == pytest.approx(J0, rel=1e-10)
    floor = 1e-12 * v0.max()  # a passive loop's actuator force is identically zero
    np.testing.assert_allclose(v, v0, rtol=1e-9, atol=floor)
    for k, name in enumerate(model.parameters + model.weights):
        h = 1e-5 * values[name]
        (Jp, vp), (Jm, vm) = (_scipy_measures(model, values | {name: values[name] + s}, Wm, design, sensors)
                              for s in (h, -h))
        assert abs(dJ[k] - (Jp - Jm) / (2 * h)) * values[name] < 1e-6 * J0, name
        err = np.abs(dv[k] - (vp - vm) / (2 * h)) * values[name] / np.maximum(v0, floor)
        assert err.max() < 1e-5, (name, err.max())


# ------------------------------------------------------------------ frequency-shaped and delayed loops

ACTIVE_WEIGHTS = dict(rho0=1.0, rho1=5e4, rho2=5e3, rho3=1e-5)


@cache
def two_road(name):
    """The paper-like values of a two-road car with weights, and a random log-direction over every name."""
    model = av.load_model(name)
    values = dict(base_values(name), **{k: ACTIVE_WEIGHTS[k] for k in model.weights})
    direction = np.random.default_rng(SEED).standard_normal((1, len(model.parameters) + len(model.weights)))
    return values, direction


def measures(name, control, **route):
    """J, the variances and a_w^2 of av.design(...) (the public route), each a function of the values."""
    options = dict(route, W=1.0) if control == "lqg" else route  # the filter designed for the road's W
    loop = lambda v: av.design(name, control, **options, **v)  # noqa: E731
    return (lambda v: loop(v).J(W=1.0),
            lambda v: np.stack(list(loop(v).rms(W=1.0).values()), axis=-1) ** 2,
            lambda v: loop(v).weighted_rms(W=1.0, output=ACCELERATION[name], weighting="Wk") ** 2)


DELAYED = [("half_car", "passive", "speed"), ("half_car_absorbers", "lqr", "speed"),
           ("half_car_absorbers", "shaped", "tracks"), ("half_car_absorbers", "preview", "speed"),
           ("half_car_absorbers", "lqg", "speed")]  # delayed LQG on fixed tracks: the lever-arm test below
DELAYED_SENSORS = {"heave_acceleration": 1e-4, "stroke_front": 1e-8, "stroke_rear": 1e-8}


def route_of(name, kind, control="passive"):
    """The delayed road (speed= or fixed tracks=) with the synthesis options of the control (Pade order 2)."""
    extra = {"preview": dict(order=2), "lqg": dict(order=2, sensors=DELAYED_SENSORS)}.get(control, {})
    if kind == "speed":
        return {"speed": 20.0, **extra}
    values = two_road(name)[0]
    return {"tracks": av.vehicle.tracks.wheelbase(20.0, values["a"] + values["b"], rear=(False, True)), **extra}


def test_shaped_gradients_match_central_differences_of_the_shaped_designs_J_rms_and_a_w_entry_by_entry():
    """absorber, control="shaped": every entry of J_gradient, variance_gradient (the weighted output
    included) and weighted_variance_gradient against central differences of design(..., "shaped")."""
    name = "absorber"
    values = dict(paper_absorber_values(), **positive_weights(name))
    names = names_of(name)
    fJ, fv, fa = measures(name, "shaped")
    J, dJ = gr.J_gradient(name, W=1.0, control="shaped", **values)
    v, dv = gr.variance_gradient(name, W=1.0, control="shaped", **values)
    a2, da2 = gr.weighted_variance_gradient(name, W=1.0, control="shaped", **values)
    assert J == pytest.approx(fJ(values), rel=1e-12)
    np.testing.assert_allclose(v, fv(values)[:-1], rtol=1e-12, atol=1e-14 * v.max())
    assert a2 == pytest.approx(fa(values), rel=1e-12)
    # the shaped loop's own weighted output is a_w (same weighting, same acceleration)
    v_w, dv_w = gr.variance_gradient(name, W=1.0, control="shaped", outputs="sprung_acceleration_Wk", **values)
    np.testing.assert_allclose([v_w[0], *dv_w[:, 0]], [a2, *da2], rtol=1e-9)
    for k, n in enumerate(names):
        h = 1e-5 * values[n]
        up, down = values | {n: values[n] + h}, values | {n: values[n] - h}
        assert abs(dJ[k] - (fJ(up) - fJ(down)) / (2 * h)) * values[n] < 1e-7 * J, n
        fd = (fv(up) - fv(down))[:-1] / (2 * h)
        floor = 1e-9 * v.max()
        assert (np.abs(dv[k] - fd) * values[n] <= 1e-6 * np.maximum(v, floor)).all(), n
        assert abs(da2[k] - (fa(up) - fa(down)) / (2 * h)) * values[n] < 1e-6 * a2, n


def paper_absorber_values():
    from helpers import paper_absorber

    return paper_absorber()


def _scipy_shaped_J(values):
    """J of the frequency-shaped LQR of the absorber with SciPy directly: the plant with the Wk filter in series
    with the sprung acceleration, solve_continuous_are for its gain, solve_continuous_lyapunov for the loop."""
    from avabsorber.vehicle.iso2631 import weighting_filter

    model = av.load_model("absorber")
    params = {p: values[p] for p in model.parameters}
    A, B1, B2 = (np.asarray(M) for M in model.state_space(**params))
    C, D = (np.asarray(M) for M in model.output_matrices(**params))
    w = np.asarray(model.output_weights(**{k: values[k] for k in model.weights}), dtype=float)
    row = model.output_index("sprung_acceleration")
    Aw, Bw, Cw, _ = weighting_filter("Wk")
    n, nw = A.shape[0], Aw.shape[0]
    Aa = np.block([[A, np.zeros((n, nw))], [Bw @ C[row:row + 1], Aw]])
    B1a, B2a = np.vstack([B1, np.zeros((nw, B1.shape[1]))]), np.vstack([B2, Bw @ D[row:row + 1]])
    Cz = np.block([[C, np.zeros((len(C), nw))], [np.zeros((1, n)), Cw]])
    Dz = np.vstack([D, np.zeros((1, D.shape[1]))])
    wz = np.append(w, w[row])
    wz[row] = 0.0
    Q, N, R = Cz.T @ (wz[:, None] * Cz), Cz.T @ (wz[:, None] * Dz), Dz.T @ (wz[:, None] * Dz)
    P = sl.solve_continuous_are(Aa, B2a, Q, R, s=N)
    K = np.linalg.solve(R, B2a.T @ P + N.T)
    X = sl.solve_continuous_lyapunov(Aa - B2a @ K, -B1a @ B1a.T)
    Ccl = Cz - Dz @ K
    return float(wz @ np.diag(Ccl @ X @ Ccl.T))


def test_shaped_J_gradient_matches_central_differences_of_scipys_riccati_and_lyapunov_solvers():
    name = "absorber"
    values = dict(paper_absorber_values(), **positive_weights(name))
    J, dJ = gr.J_gradient(name, W=1.0, control="shaped", **values)
    assert J == pytest.approx(_scipy_shaped_J(values), rel=1e-9)
    for k, n in enumerate(names_of(name)):
        h = 1e-3 * values[n]  # SciPy's Riccati residual (~1e-11 of J) rules out smaller steps
        fd = (_scipy_shaped_J(values | {n: values[n] + h}) - _scipy_shaped_J(values | {n: values[n] - h})) / (2 * h)
        assert abs(dJ[k] - fd) * values[n] < 2e-6 * J, n


@pytest.mark.parametrize("name, control, kind", DELAYED)
def test_delayed_gradients_match_central_differences_of_the_delayed_designs_measures(name, control, kind):
    """On the wheelbase delay (speed=: the delays move with a and b; tracks=: fixed delays), the whole gradient
    of J, the variances and a_w^2 along a random log-direction against design(..., speed= or tracks=).  The
    preview and delayed LQG gains come from the Pade plant (its blocks move with tau), J is not stationary in
    them, so this checks the gains' Riccati sensitivities too."""
    values, direction = two_road(name)
    names = names_of(name)
    route = route_of(name, kind, control)
    fJ, fv, fa = measures(name, control, **route)
    one = {k: np.array([x]) for k, x in values.items()}
    J, dJ = gr.J_gradient(name, W=1.0, control=control, **route, **one)
    v, dv = gr.variance_gradient(name, W=1.0, control=control, **route, **one)
    a2, da2 = gr.weighted_variance_gradient(name, W=1.0, control=control, output=ACCELERATION[name], **route, **one)
    np.testing.assert_allclose(J, fJ(one), rtol=1e-12)
    p = len(av.load_model(name).outputs)
    np.testing.assert_allclose(v, fv(one)[..., :p], rtol=1e-11, atol=1e-14 * v.max())
    np.testing.assert_allclose(a2, fa(one), rtol=1e-11)
    assert along(dJ, one, names, direction) == pytest.approx(directional(fJ, one, names, direction), rel=1e-6)
    fd = directional(fv, one, names, direction)[..., :p]
    np.testing.assert_allclose(along(dv, one, names, direction), fd, rtol=1e-5, atol=1e-7 * np.abs(fd).max())
    assert along(da2, one, names, direction) == pytest.approx(directional(fa, one, names, direction), rel=1e-5)


def _scipy_delayed(values, control):
    """J and variances of half_car_absorbers at 20 m/s by a second route: the gain from SciPy's Riccati
    solver, the delay tau = (a + b) / V of wheelbase() and delayed_state_covariance of that loop."""
    from avabsorber.vehicle.delay import delayed_state_covariance
    from avabsorber.vehicle.tracks import wheelbase

    model = av.load_model("half_car_absorbers")
    params = {p: values[p] for p in model.parameters}
    A, B1, B2 = (np.asarray(M) for M in model.state_space(**params))
    C, D = (np.asarray(M) for M in model.output_matrices(**params))
    w = np.asarray(model.output_weights(**{k: values[k] for k in model.weights}), dtype=float)
    K = np.zeros((B2.shape[1], A.shape[0]))
    if control == "lqr":
        Q, N, R = (np.asarray(M) for M in model.cost(**values))
        K = np.linalg.solve(R, B2.T @ sl.solve_continuous_are(A, B2, Q, R, s=N) + N.T)
    X = delayed_state_covariance(A - B2 @ K, B1, wheelbase(20.0, values["a"] + values["b"], rear=(False, True)), 1.0)
    y = np.diag((C - D @ K) @ X @ (C - D @ K).T)
    return float(w @ y), y


@pytest.mark.parametrize("control", ["passive", "lqr"])
def test_delayed_gradients_by_speed_match_central_differences_of_scipy_and_the_closed_form_covariance(control):
    """Every entry, the lever arms a and b included (they move the delay): J_gradient and variance_gradient
    with speed= against central differences of _scipy_delayed."""
    name = "half_car_absorbers"
    values = two_road(name)[0]
    J, dJ = gr.J_gradient(name, W=1.0, control=control, speed=20.0, **values)
    v, dv = gr.variance_gradient(name, W=1.0, control=control, speed=20.0, **values)
    J0, v0 = _scipy_delayed(values, control)
    assert J == pytest.approx(J0, rel=1e-9)
    floor = 1e-12 * v0.max()
    np.testing.assert_allclose(v, v0, rtol=1e-9, atol=floor)
    for k, n in enumerate(names_of(name)):
        h = 1e-5 * values[n]
        (Jp, vp), (Jm, vm) = (_scipy_delayed(values | {n: values[n] + s}, control) for s in (h, -h))
        assert abs(dJ[k] - (Jp - Jm) / (2 * h)) * values[n] < 1e-6 * J0, n
        err = np.abs(dv[k] - (vp - vm) / (2 * h)) * values[n] / np.maximum(v0, 1e-9 * v0.max())
        assert err.max() < 1e-5, (n, err.max())
    # the delay moves with the lever arms: with the delay held fixed the gradient by a differs
    fixed = av.vehicle.tracks.wheelbase(20.0, values["a"] + values["b"], rear=(False, True))
    _, dJ_fixed = gr.J_gradient(name, ["a"], W=1.0, control=control, tracks=fixed, **values)
    assert abs(dJ_fixed[0] - dJ[names_of(name).index("a")]) > 1e-4 * abs(dJ[names_of(name).index("a")])


def test_design_is_the_deprecated_name_of_control_and_gives_the_same_gradient():
    values = dict(paper_absorber_values(), **positive_weights("absorber"))
    new = gr.J_gradient("absorber", ["k"], W=1.0, control="lqr", **values)
    with pytest.warns(DeprecationWarning, match=r"J_gradient\(design=...\) is deprecated; use J_gradient\(control=...\)"):
        old = gr.J_gradient("absorber", ["k"], W=1.0, design="lqr", **values)
    np.testing.assert_array_equal(old.gradient, new.gradient)


@pytest.mark.parametrize("control", ["preview", "lqg"])
def test_pade_synthesised_gradients_by_a_lever_arm_see_the_delay_move(control):
    """With speed= the delay (a + b) / V moves with a, inside the Pade synthesis and the exact covariance; with
    the same delay given as fixed tracks= it does not: d J / d a of each against its own central difference,
    and the two differ."""
    name = "half_car_absorbers"
    values = two_road(name)[0]
    h = 1e-5 * values["a"]
    dJ = {}
    for kind in ("speed", "tracks"):
        route = route_of(name, kind, control)
        fJ = measures(name, control, **route)[0]
        J, dJ[kind] = gr.J_gradient(name, ["a"], W=1.0, control=control, **route, **values)
        fd = (fJ(values | {"a": values["a"] + h}) - fJ(values | {"a": values["a"] - h})) / (2 * h)
        assert dJ[kind][0] == pytest.approx(fd, rel=1e-6, abs=1e-8 * J / values["a"]), kind
    assert abs(dJ["speed"][0] - dJ["tracks"][0]) > 1e-3 * abs(dJ["speed"][0])


def test_lqg_gradients_with_a_body_point_sensor_follow_its_lever_arm():
    """The sensor 's.front' measures z'' - a theta'': its row moves with A's rows and with a itself; the
    variance gradient by a and ms against central differences of the LQG design's rms."""
    name = "half_car_absorbers"
    values = two_road(name)[0]
    sensors = {"s.front": 1e-4, "stroke_front": 1e-8, "stroke_rear": 1e-8}
    wrt = ["a", "ms"]
    v, dv = gr.variance_gradient(name, wrt, W=1.0, outputs="heave_acceleration", control="lqg", sensors=sensors,
                                 **values)
    f = lambda vals: av.design(name, "lqg", sensors=sensors, W=1.0, **vals).rms(W=1.0)["heave_acceleration"] ** 2  # noqa: E731
    assert v[0] == pytest.approx(f(values), rel=1e-10)
    for k, n in enumerate(wrt):
        h = 1e-5 * values[n]
        fd = (f(values | {n: values[n] + h}) - f(values | {n: values[n] - h})) / (2 * h)
        assert dv[k, 0] == pytest.approx(fd, rel=1e-6), n
