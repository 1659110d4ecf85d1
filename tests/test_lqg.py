"""Kalman filter (numerics.kalman) and LQG designs (vehicle.lqg): against python-control, SciPy and closed forms."""

import warnings
from functools import lru_cache

import re

from dataclasses import replace

import numpy as np
import pytest
import scipy.linalg as sl

import avabsorber as av
from avabsorber.numerics import intensity_matrix
from avabsorber.numerics.kalman import NotDetectableError, lqe, undetectable_modes
from avabsorber.numerics.outcome import BatchMemberWarning
from avabsorber.vehicle.lqg import lqg_design
from helpers import WEIGHTS_ACTIVE, paper_absorber, random_absorbers

control = pytest.importorskip("control")

W_ROAD = float(av.road.iso_intensity("C", 20.0))
SENSORS = {"sprung_acceleration": 1e-4, "suspension_stroke": 1e-9}


def _values(**changes):
    return dict(paper_absorber(), **WEIGHTS_ACTIVE, **changes)


@lru_cache(maxsize=None)
def _paper_lqg():
    return lqg_design("absorber", SENSORS, W_ROAD, **_values())


@lru_cache(maxsize=None)
def _paper_lqr():
    return av.lqr_design("absorber", **_values())


def _plant(params):
    m = av.load_model("absorber")
    A, B1, B2 = m.state_space(**params)
    C, D = m.output_matrices(**params)
    return m, A, B1, B2, C, D


def _sensor_rows(m, C, D, names):
    rows = [m.output_index(n) for n in names]
    return C[..., rows, :], D[..., rows, :]


def _undetectable_values():
    """The undamped absorber tuned so that the sprung mass is a node of one mode: kd/md = (kp + k)/mn.

    In that mode k (zn - zs) + kd (zd - zs) = 0 with zs = 0, so the sprung-mass
    accelerometer reads nothing; it lives in every state but zs'.
    """
    v = _values(c=0.0, cd=0.0)
    v["kd"] = v["md"] * (v["kp"] + v["k"]) / v["mn"]
    return v


def _hidden_frequency(v) -> str:
    """The unseen mode's frequency in closed form, w^2 = (kp + k)/mn = kd/md, as the error prints it."""
    return re.escape(f"{np.sqrt((v['kp'] + v['k']) / v['mn']):.4g}j")


# --- numerics.kalman.lqe --------------------------------------------------------------------------


def test_lqe_matches_python_control_and_the_dual_care_of_scipy_over_a_batch():
    params = random_absorbers(4, seed=11)
    m, A, B1, B2, C, D = _plant(params)
    Cm, _ = _sensor_rows(m, C, D, ("sprung_acceleration", "suspension_stroke", "absorber_stroke"))
    V = np.diag([1e-3, 1e-8, 1e-7])
    W = np.array([[W_ROAD]])
    k = lqe(A, B1, Cm, W_ROAD, intensity_matrix(V))
    assert k.L.shape == (4, 6, 3) and k.P.shape == (4, 6, 6)
    for i in range(4):
        L, P, E = control.lqe(A[i], B1[i], Cm[i], W, V)
        Ps = sl.solve_continuous_are(A[i].T, Cm[i].T, B1[i] @ W @ B1[i].T, V)
        np.testing.assert_allclose(k.P[i], Ps, rtol=1e-8, atol=1e-10 * np.abs(Ps).max())
        np.testing.assert_allclose(k.P[i], P, rtol=1e-8, atol=1e-10 * np.abs(P).max())
        np.testing.assert_allclose(k.L[i], L, rtol=1e-7, atol=1e-9 * np.abs(L).max())
        # python-control returns the poles in single precision (complex64)
        np.testing.assert_allclose(np.sort_complex(k.poles[i]), np.sort_complex(E), rtol=1e-6)
    assert (k.residual < 1e-12).all() and k.outcome.ok


def test_lqe_reads_w_and_v_as_scalars_per_member_or_intensity_matrices():
    """W and V follow the one intensity rule: a number, an array of per-member numbers (times the identity)
    and intensity_matrix give the filter Riccati solution of SciPy with those matrices."""
    rng = np.random.default_rng(9)
    n, q, p = 4, 2, 2
    M = rng.standard_normal((3, n, n))
    A = M - (np.abs(np.linalg.eigvals(M)).max(axis=-1) + 0.2)[:, None, None] * np.eye(n)
    G, C = rng.standard_normal((n, q)), rng.standard_normal((p, n))
    Wm, Vm = np.array([[2.0, 0.4], [0.4, 0.3]]), np.array([[1e-2, 2e-3], [2e-3, 5e-3]])
    w, v = np.array([0.5, 1.0, 3.0]), np.array([1e-3, 1e-2, 1e-1])
    cases = [(0.5, 1e-2, lambda i: (0.5 * np.eye(q), 1e-2 * np.eye(p))),
             (w, v, lambda i: (w[i] * np.eye(q), v[i] * np.eye(p))),
             (intensity_matrix(Wm), intensity_matrix(Vm), lambda i: (Wm, Vm))]
    for W, V, matrices in cases:
        k = lqe(A, G, C, W, V)
        for i in range(3):
            Wi, Vi = matrices(i)
            Ps = sl.solve_continuous_are(A[i].T, C.T, G @ Wi @ G.T, Vi)
            np.testing.assert_allclose(k.P[i], Ps, rtol=1e-9, atol=1e-12 * np.abs(Ps).max())
            np.testing.assert_allclose(k.L[i], Ps @ C.T @ np.linalg.inv(Vi), rtol=1e-8)


def test_lqe_with_a_cross_intensity_matches_scipy_and_python_control_on_the_decorrelated_problem():
    rng = np.random.default_rng(5)
    n, q, p = 4, 2, 2
    A = rng.standard_normal((n, n)) - 3 * np.eye(n)
    A[0, 0] = 0.5  # unstable, seen by the sensors
    G = rng.standard_normal((n, q))
    C = rng.standard_normal((p, n))
    M = rng.standard_normal((q + p, q + p))
    J = M @ M.T  # a joint intensity [[W, S], [S^T, V]], positive definite
    W, S, V = J[:q, :q], J[:q, q:], J[q:, q:]
    k = lqe(A, G, C, intensity_matrix(W), intensity_matrix(V), S)
    Ps = sl.solve_continuous_are(A.T, C.T, G @ W @ G.T, V, s=G @ S)
    np.testing.assert_allclose(k.P, Ps, rtol=1e-9, atol=1e-12)
    # python-control has no cross term: the equivalent uncorrelated problem A - G S V^-1 C, W - S V^-1 S^T
    Vi = np.linalg.inv(V)
    Wd = W - S @ Vi @ S.T
    Lc, Pc, _ = control.lqe(A - G @ S @ Vi @ C, G, C, (Wd + Wd.T) / 2, V)
    np.testing.assert_allclose(k.P, Pc, rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(k.L, (Pc @ C.T + G @ S) @ Vi, rtol=1e-8, atol=1e-12)
    assert np.linalg.eigvals(k.A_est).real.max() < 0


def test_lqe_error_covariance_solves_the_error_lyapunov_equation():
    """P is the covariance of e = x - x_hat: (A - LC) P + P (A - LC)^T + G W G^T + L V L^T = 0 (S = 0)."""
    params = random_absorbers(3, seed=2)
    m, A, B1, B2, C, D = _plant(params)
    Cm, _ = _sensor_rows(m, C, D, ("sprung_acceleration", "absorber_stroke"))
    V = np.diag([1e-2, 1e-6])
    k = lqe(A, B1, Cm, 2.0, intensity_matrix(V))
    for i in range(3):
        Ae = A[i] - k.L[i] @ Cm[i]
        X = sl.solve_continuous_lyapunov(Ae, -(2.0 * B1[i] @ B1[i].T + k.L[i] @ V @ k.L[i].T))
        np.testing.assert_allclose(k.P[i], X, rtol=1e-8, atol=1e-10 * np.abs(X).max())


def test_lqe_broadcasts_its_batch_axes_like_lqr():
    params = random_absorbers(3, seed=8)
    m, A, B1, B2, C, D = _plant(params)
    Cm, _ = _sensor_rows(m, C, D, ("sprung_acceleration", "suspension_stroke"))
    V = np.array([np.diag([1e-3, 1e-8]), np.diag([1e-1, 1e-6])])[:, None]  # (2, 1, 2, 2) against A's (3,)
    k = lqe(A, B1, Cm, 1.0, intensity_matrix(V))
    assert k.L.shape == (2, 3, 6, 2)
    for a in range(2):
        for b in range(3):
            one = lqe(A[b], B1[b], Cm[b], 1.0, intensity_matrix(V[a, 0]))
            np.testing.assert_allclose(k.L[a, b], one.L, rtol=1e-12, atol=0)


def test_lqe_does_not_depend_on_the_units_of_states_and_sensors():
    """x -> T x, y -> Sy y: P -> T P T, L -> T L Sy^-1; the same verdict for a detectable and an undetectable plant."""
    m, A, B1, B2, C, D = _plant(paper_absorber())
    Cm, _ = _sensor_rows(m, C, D, ("sprung_acceleration", "suspension_stroke"))
    V = np.diag([1e-4, 1e-9])
    T = np.diag([1e3, 1.0, 1e-3, 1e2, 1e6, 1e-2])
    Sy = np.diag([1e-2, 1e4])
    base = lqe(A, B1, Cm, 1.0, intensity_matrix(V))
    Ti = np.linalg.inv(T)
    scaled = lqe(T @ A @ Ti, T @ B1, Sy @ Cm @ Ti, 1.0, intensity_matrix(Sy @ V @ Sy))
    np.testing.assert_allclose(scaled.P, T @ base.P @ T, rtol=1e-8, atol=1e-12 * np.abs(T @ base.P @ T).max())
    np.testing.assert_allclose(scaled.L, T @ base.L @ np.linalg.inv(Sy), rtol=1e-7,
                               atol=1e-10 * np.abs(T @ base.L @ np.linalg.inv(Sy)).max())
    _, A0, B10, _, C0, D0 = _plant({k: v for k, v in _undetectable_values().items() if k in paper_absorber()})
    acc = C0[[0]]
    for Tk in (np.eye(6), T):
        Tki = np.linalg.inv(Tk)
        with pytest.raises(NotDetectableError, match=_hidden_frequency(_undetectable_values())):
            lqe(Tk @ A0 @ Tki, Tk @ B10, 1e-5 * acc @ Tki, 1.0, 1.0)


def test_undetectable_mode_is_named_by_eigenvalue_and_states():
    A = np.diag([-1.0, 0.5, -2.0])
    A[0, 2] = 1.0
    C = np.array([[1.0, 0.0, 1.0]])
    with pytest.raises(NotDetectableError, match=r"eigenvalue 0\.5 .*lives in b(?!,)"):
        lqe(A, np.eye(3), C, 1.0, 1.0, state_names=("a", "b", "c"))
    modes = undetectable_modes(A, C)
    assert len(modes) == 1 and modes[0][0] == pytest.approx(0.5)
    np.testing.assert_allclose(modes[0][1], [0.0, 1.0, 0.0], atol=1e-12)
    # a stable mode the sensor cannot see is fine (the filter leaves it alone); a seen unstable mode too
    assert undetectable_modes(np.diag([-1.0, 0.5]), np.array([[0.0, 1.0]])) == []
    lqe(np.diag([-1.0, 0.5]), np.eye(2), np.array([[0.0, 1.0]]), 1.0, 1.0)


def test_lqe_errors_nan_fails_only_the_undetectable_member():
    A = np.stack([np.diag([0.5, -1.0]), np.diag([-0.5, -1.0])])  # member 0: unstable mode in state 0, unseen
    C = np.array([[0.0, 1.0]])
    with pytest.warns(BatchMemberWarning, match="detectable"):
        k = lqe(A, np.eye(2), C, 1.0, 1.0, errors="nan")
    assert k.outcome.indices == [(0,)] and np.isnan(k.L[0]).all() and np.isfinite(k.L[1]).all()
    with pytest.raises(NotDetectableError, match="at batch index 0"):
        lqe(A, np.eye(2), C, 1.0, 1.0)


# --- vehicle.lqg ----------------------------------------------------------------------------------


def test_lqg_gains_are_python_control_lqr_and_lqe():
    g = _paper_lqg()
    m, A, B1, B2, C, D = _plant(paper_absorber())
    Q, N, R = m.cost(**_values())
    K, _, _ = control.lqr(A, B2, Q, R, N)
    Cm, Dm = _sensor_rows(m, C, D, tuple(SENSORS))
    L, _, _ = control.lqe(A, B1, Cm, np.array([[W_ROAD]]), np.diag(list(SENSORS.values())))
    np.testing.assert_allclose(g.K, K, rtol=1e-8)
    np.testing.assert_allclose(g.L, L, rtol=1e-7, atol=1e-9 * np.abs(L).max())
    np.testing.assert_array_equal(g.D_m, Dm)
    assert np.abs(Dm).max() > 0  # the accelerometer reads the control force: D u is in play


def _python_control_loop(g, params, sensors):
    """The LQG loop assembled by python-control: plant with D u in the measurement, estimator, noise sums."""
    m, A, B1, B2, C, D = _plant(params)
    names, p = list(m.outputs), len(sensors)
    Cm, Dm = _sensor_rows(m, C, D, tuple(sensors))
    ym, y, v = ([f"{s}{i}" for i in range(p)] for s in ("ym", "y", "v"))
    plant = control.ss(A, np.hstack([B1, B2]), np.vstack([C, Cm]),
                       np.vstack([np.hstack([np.zeros((len(names), 1)), D]), np.hstack([np.zeros((p, 1)), Dm])]),
                       inputs=["d", "u"], outputs=names + ym, name="plant")
    sums = [control.summing_junction(inputs=[ym[i], v[i]], output=y[i], name=f"sum{i}") for i in range(p)]
    # the estimator as the textbook writes it: x_hat' = A x_hat + B2 u + L (y - Cm x_hat - Dm u), u = -K x_hat
    est = control.ss(A - g.L @ Cm, np.hstack([g.L, B2 - g.L @ Dm]), -g.K, np.zeros((1, p + 1)),
                     inputs=y + ["u"], outputs=["u"], name="estimator")
    loop = control.interconnect([plant, est] + sums, inplist=["d"] + v, outlist=names)
    noise = sl.block_diag(np.array([[W_ROAD]]), np.diag(list(sensors.values())))
    X = sl.solve_continuous_lyapunov(loop.A, -loop.B @ noise @ loop.B.T)
    return dict(zip(names, np.sqrt(np.diag(loop.C @ X @ loop.C.T))))


def test_lqg_rms_matches_the_loop_python_control_assembles():
    g = _paper_lqg()
    reference = _python_control_loop(g, paper_absorber(), SENSORS)
    mine = g.rms(W_ROAD)
    for name, value in reference.items():
        assert float(mine[name]) == pytest.approx(value, rel=1e-9), name
    # the controller realisation (used by users to implement it) is the same system
    Ak, Bk, Ck, Dk = g.controller()
    m, A, B1, B2, C, D = _plant(paper_absorber())
    Cm, Dm = g.C_m, g.D_m
    # y_m = Cm x + Dm u + v with u = Ck x_hat
    Acl = np.block([[A, B2 @ Ck], [Bk @ Cm, Ak + Bk @ Dm @ Ck]])
    Bcl = np.block([[B1, np.zeros((6, 2))], [np.zeros((6, 1)), Bk]])
    Ccl = np.hstack([C, D @ Ck])
    X = sl.solve_continuous_lyapunov(Acl, -Bcl @ sl.block_diag([[W_ROAD]], np.diag(list(SENSORS.values()))) @ Bcl.T)
    np.testing.assert_allclose(np.sqrt(np.diag(Ccl @ X @ Ccl.T)), [reference[n] for n in g.outputs], rtol=1e-8)


def test_ignoring_the_accelerometer_feedthrough_would_change_the_result():
    """The test above can fail: an estimator that forgets D u differs by more than 1 % on the force."""
    g = _paper_lqg()
    m, A, B1, B2, C, D = _plant(paper_absorber())
    Cm, Dm = g.C_m, g.D_m
    # the filter forgets D u: x_hat' = A x_hat + B2 u + L (y_m - Cm x_hat), with y_m = Cm x + Dm u + v, u = -K x_hat
    Ak = A - B2 @ g.K - g.L @ Cm - g.L @ Dm @ g.K
    Acl = np.block([[A, -B2 @ g.K], [g.L @ Cm, Ak]])
    Bcl = np.block([[B1, np.zeros((6, 2))], [np.zeros((6, 1)), g.L]])
    Ccl = np.hstack([C, -D @ g.K])
    assert np.linalg.eigvals(Acl).real.max() < 0  # stable, so its r.m.s. can be compared
    X = sl.solve_continuous_lyapunov(Acl, -Bcl @ sl.block_diag([[W_ROAD]], np.diag(list(SENSORS.values()))) @ Bcl.T)
    wrong = np.sqrt(np.diag(Ccl @ X @ Ccl.T))
    right = np.array([g.rms(W_ROAD)[n] for n in g.outputs], dtype=float)
    assert np.abs(wrong / right - 1).max() > 0.01


def test_lqg_cost_is_the_closed_form_of_the_two_riccati_solutions_over_a_batch():
    """J = trace(P_c B1 W B1^T) + trace(P_f K^T R K) (separation), for random designs and two road classes."""
    params = random_absorbers(3, seed=4)
    W = av.road.iso_intensity("B", 10.0) * np.array([1.0, 4.0])[:, None]
    g = lqg_design("absorber", SENSORS, W, **params, **WEIGHTS_ACTIVE)
    assert g.shape == (2, 3)
    m, A, B1, B2, C, D = _plant(params)
    Q, N, R = m.cost(**params, **WEIGHTS_ACTIVE)
    Pc, Pf, K = g.lqr.P, g.kalman.P, g.K
    expected = (W * np.trace(Pc @ B1 @ np.swapaxes(B1, -1, -2), axis1=-2, axis2=-1)
                + np.trace(Pf @ np.swapaxes(K, -1, -2) @ R @ K, axis1=-2, axis2=-1))
    np.testing.assert_allclose(g.J(W), expected, rtol=1e-9)
    # and each member is the design made on its own
    one = lqg_design("absorber", SENSORS, float(W[1, 0]), **{k: v[2] for k, v in params.items()}, **WEIGHTS_ACTIVE)
    assert float(one.J(float(W[1, 0]))) == pytest.approx(float(g.J(W)[1, 2]), rel=1e-10)


def test_lqg_poles_are_the_lqr_poles_and_the_filter_poles():
    g = _paper_lqg()
    poles = np.sort_complex(np.linalg.eigvals(g.closed_loop.A))
    expected = np.sort_complex(np.concatenate([g.lqr.poles, g.kalman.poles]))
    np.testing.assert_allclose(poles, expected, rtol=1e-8)


def test_lqg_cost_tends_to_the_lqr_cost_as_full_state_sensor_noise_vanishes():
    """Sensors on every state with noise eps sigma_j^2 [1 s]: J_LQG - J_LQR = trace(P_f K^T R K) ~ sqrt(eps)."""
    lqr = _paper_lqr()
    J_lqr = float(lqr.J(W_ROAD))
    sd = np.sqrt(np.diag(lqr.state_covariance(W_ROAD)))
    model = av.load_model("absorber")
    eps = 10.0 ** -np.arange(4, 16, 2)
    gaps = []
    for e in eps:
        g = lqg_design("absorber", {s: e * sd[j] ** 2 for j, s in enumerate(model.states)}, W_ROAD, **_values())
        gaps.append(float(g.J(W_ROAD)) / J_lqr - 1)
    gaps = np.array(gaps)
    assert (gaps > 0).all() and (np.diff(gaps) < 0).all()
    # two decades of noise: a tenth of the gap, once the filter is fast (the sqrt law)
    np.testing.assert_allclose(gaps[2:] / gaps[1:-1], 0.1, rtol=0.05)
    assert gaps[-1] < 1e-7


def test_lqg_rms_splits_into_the_road_part_and_the_sensor_noise_part():
    """X(W) = X_road(W) + X_noise: the variance added by doubling the road is the road loop's variance."""
    g = _paper_lqg()
    base, double = g.rms(W_ROAD), g.rms(2 * W_ROAD)
    road = replace(g, B_noise=None, V_noise=None, noise_names=()).rms(W_ROAD)  # the loop without sensor noise
    for name in g.outputs:
        assert float(double[name]) ** 2 - float(base[name]) ** 2 == pytest.approx(float(road[name]) ** 2, rel=1e-8)


def test_lqg_refuses_a_plant_its_sensors_cannot_see_and_names_the_mode():
    v = _undetectable_values()
    with pytest.raises(NotDetectableError,
                       match=r"eigenvalue 0 \+/- " + _hidden_frequency(v) + r".*lives in x1 \(zs - zn\), x3 \(zn - h\), x4 \(zn'\), "
                             r"x5 \(zd - zs\), x6 \(zd'\):"):
        lqg_design("absorber", {"sprung_acceleration": 1e-4}, W_ROAD, **v)
    # a stroke sensor sees it: the same plant is accepted
    g = lqg_design("absorber", {"sprung_acceleration": 1e-4, "suspension_stroke": 1e-9}, W_ROAD, **v)
    assert np.linalg.eigvals(g.closed_loop.A).real.max() < 0


def test_lqg_errors_nan_returns_the_detectable_members():
    v = _undetectable_values()
    v["c"] = np.array([0.0, 2801.0])
    with pytest.warns(BatchMemberWarning, match="detectable"):
        g = lqg_design("absorber", {"sprung_acceleration": 1e-4}, W_ROAD, errors="nan", **v)
    assert g.outcome.indices == [(0,)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BatchMemberWarning)
        J = g.J(W_ROAD)
    assert np.isnan(J[0]) and np.isfinite(J[1])
    with pytest.raises(ValueError, match="the design failed at batch index 0"):
        g.J(errors="raise")


# --- sensors as combinations of outputs and states


def test_a_combination_sensor_is_the_sum_of_its_rows_and_a_body_point_needs_no_re_derivation():
    """The seat accelerometer of the half car written as heave - ld pitch (a point at x moves z - x theta,
    the layouts' convention) equals the derived seat output:
    the same rows, the same filter and the same LQG loop as the sensor named by its output."""
    from avabsorber.vehicle import cars

    values = dict(cars.HALF_CAR, **cars.ABSORBERS, rho0=1e3, rho1=5e4, rho2=5e3, rho3=1e-5)
    model = av.load_model("half_car_absorbers")
    params, _ = model.split_values(values)
    combo = {"heave_acceleration": 1.0, "pitch_acceleration": -cars.HALF_CAR["ld"]}
    C_m, D_m = av.sensor_matrices(model, {"seat_acc": (combo, 1e-6)}, **params)
    C, D = model.output_matrices(**params)
    i = model.output_index("seat_acceleration")
    np.testing.assert_allclose(C_m[0], C[i], rtol=1e-12, atol=1e-12 * np.abs(C[i]).max())
    np.testing.assert_allclose(D_m[0], D[i], rtol=1e-12, atol=1e-15)
    W = 1e-4
    mine = av.design(model, "lqg", sensors={"seat_acc": (combo, 1e-6), "stroke_front": 1e-10,
                                            "stroke_rear": 1e-10}, W=W, **values)
    named = av.design(model, "lqg", sensors={"seat_acceleration": 1e-6, "stroke_front": 1e-10,
                                             "stroke_rear": 1e-10}, W=W, **values)
    np.testing.assert_allclose(mine.controller.L, named.controller.L, rtol=1e-8, atol=1e-12)
    assert mine.controller.sensors[0] == "seat_acc"
    np.testing.assert_allclose(av.J(mine, W), av.J(named, W), rtol=1e-9)


def test_bad_combination_sensors_are_refused_by_name():
    values = _values()
    with pytest.raises(ValueError, match="no output, state or body point 'heave'"):
        av.design("absorber", "lqg", sensors={"acc": ({"heave": 1.0}, 1e-6)}, W=W_ROAD, **values)
    with pytest.raises(ValueError, match="named like an output or state"):
        av.design("absorber", "lqg", sensors={"x1": ({"x2": 1.0}, 1e-6)}, W=W_ROAD, **values)
    with pytest.raises(ValueError, match="must name at least one"):
        av.design("absorber", "lqg", sensors={"acc": ({}, 1e-6)}, W=W_ROAD, **values)


def test_a_sensor_at_a_named_body_point_is_the_derived_acceleration_there():
    """"s.seat" by its name: d/dt of the point's velocity (z - x theta + y phi)' from A and B2 equals the
    seat acceleration output that derive differentiated symbolically; every corner of the full car is one."""
    from avabsorber.vehicle import cars

    model = av.load_model("half_car_absorbers")
    params = dict(cars.HALF_CAR, **cars.ABSORBERS)
    C_m, D_m = av.sensor_matrices(model, {"s.seat": 1e-6}, **params)
    C, D = model.output_matrices(**params)
    i = model.output_index("seat_acceleration")
    np.testing.assert_allclose(C_m[0], C[i], rtol=1e-12, atol=1e-12 * np.abs(C[i]).max())
    np.testing.assert_allclose(D_m[0], D[i], rtol=1e-12, atol=1e-15)
    full = av.load_model("full_car_absorbers")
    corners = [p for p in full.body_points if p.startswith("s.")]
    assert len(corners) >= 4
    from helpers import base_values

    values = dict(base_values("full_car_absorbers"), rho0=1e3, rho1=5e4, rho2=5e3, rho3=1e-5)
    loop = av.design(full, "lqg", sensors={p: 1e-6 for p in corners[:4]}, W=1e-4, **values)
    assert loop.controller.sensors == tuple(corners[:4]) and np.isfinite(av.J(loop, 1e-4))

