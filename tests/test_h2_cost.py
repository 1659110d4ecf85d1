"""H2 cost and r.m.s.: closed forms, SciPy's Lyapunov solver, python-control's H2 norm."""

import warnings

import numpy as np
import pytest
import scipy.linalg as sl

import avabsorber as av
from avabsorber.numerics.outcome import BatchMemberWarning
from avabsorber.vehicle import road
from helpers import WEIGHTS_ACTIVE, WEIGHTS_PASSIVE, paper_absorber
from helpers import catalogue_designs
from helpers import weights
import math
from functools import lru_cache
from helpers import scipy_covariance

SEED = 8


def one_dof(m, k, c):
    """Mass m on spring k and damper c to a base of white velocity d.

    States z = x - h (stroke), v = x' (absolute velocity):
    z' = v - d, v' = (-k z - c (v - d)) / m.
    """
    m, k, c = np.broadcast_arrays(*(np.asarray(a, float) for a in (m, k, c)))
    A = np.zeros(m.shape + (2, 2))
    A[..., 0, 1] = 1
    A[..., 1, 0] = -k / m
    A[..., 1, 1] = -c / m
    B = np.zeros(m.shape + (2, 1))
    B[..., 0, 0] = -1
    B[..., 1, 0] = c / m
    return A, B


def test_one_dof_base_excitation_matches_its_closed_form():
    """E[z^2] = W m / (2 c), E[v^2] = W (c^2 + k m) / (2 c m), E[z v] = -W / 2 (Lyapunov by hand)."""
    rng = np.random.default_rng(SEED)
    m, k, c, W = (rng.uniform(lo, hi, 50) for lo, hi in ((1, 500), (1e2, 1e5), (1, 5e3), (1e-4, 1e-1)))
    A, B = one_dof(m, k, c)
    Y = av.output_covariance(A, B, np.eye(2), W)
    np.testing.assert_allclose(Y[:, 0, 0], W * m / (2 * c), rtol=1e-10)
    np.testing.assert_allclose(Y[:, 1, 1], W * (c**2 + k * m) / (2 * c * m), rtol=1e-10)
    np.testing.assert_allclose(Y[:, 0, 1], -W / 2, rtol=1e-10)
    rms = av.output_rms(A, B, np.eye(2), W)
    np.testing.assert_allclose(rms[:, 0], np.sqrt(W * m / (2 * c)), rtol=1e-10)
    J = av.h2_cost(A, B, np.eye(2), np.array([3.0, 0.5]), W)
    np.testing.assert_allclose(J, 3 * W * m / (2 * c) + 0.5 * W * (c**2 + k * m) / (2 * c * m), rtol=1e-10)


@pytest.fixture(scope="module")
def designs():
    c = av.damping_from_ratio(np.array([0.1, 0.4, 1.2]), 454.5, 27625.0)
    return {
        "passive": av.passive_design("absorber", **paper_absorber(c), **WEIGHTS_PASSIVE),
        "active": av.lqr_design("absorber", **paper_absorber(c), **WEIGHTS_ACTIVE),
    }


@pytest.mark.parametrize("kind", ["passive", "active"])
def test_closed_loops_match_scipy_lyapunov(designs, kind):
    d = designs[kind]
    W = 2.3e-3
    J = d.J(W)
    rms = d.rms(W)
    for i in range(3):
        X = sl.solve_continuous_lyapunov(d.A[i], -W * d.B1[i] @ d.B1[i].T)
        Y = d.C[i] @ X @ d.C[i].T
        assert J[i] == pytest.approx(float(d.output_weights[i] @ np.diag(Y)), rel=1e-9)
        for j, name in enumerate(d.outputs):
            assert rms[name][i] == pytest.approx(np.sqrt(Y[j, j]), rel=1e-9, abs=1e-300)


def test_lqr_cost_is_w_trace_b1_p_b1(designs):
    """For an LQR design J = W trace(B1^T P B1), P of eq. (15) from SciPy's Riccati solver."""
    d = designs["active"]
    m = d.model
    c = av.damping_from_ratio(np.array([0.1, 0.4, 1.2]), 454.5, 27625.0)
    W = 1.7e-3
    for i in range(3):
        p = paper_absorber(c[i])
        A, B1, B2 = m.state_space(**p)
        Q, N, R = m.cost(**p, **WEIGHTS_ACTIVE)
        P = sl.solve_continuous_are(A, B2, Q, R, s=N)
        assert d.J(W)[i] == pytest.approx(W * np.trace(B1.T @ P @ B1), rel=1e-8)


def test_h2_cost_is_python_controls_h2_norm_squared(designs):
    control = pytest.importorskip("control")
    d = designs["passive"]
    for i in range(3):
        Cw = np.sqrt(d.output_weights[i])[:, None] * d.C[i]
        sys = control.ss(d.A[i], d.B1[i], Cw, np.zeros((Cw.shape[0], 1)))
        assert d.J(1.0)[i] == pytest.approx(control.norm(sys, p=2) ** 2, rel=1e-8)


def test_cost_scales_with_the_intensity_and_per_member_intensities_broadcast(designs):
    d = designs["active"]
    W = np.array([1e-3, 2e-3, 5e-3])
    np.testing.assert_allclose(d.J(W), W * d.J(1.0), rtol=1e-12)
    np.testing.assert_allclose(av.h2_cost(d.A, d.B1, d.C, d.output_weights, W), W * d.J(1.0), rtol=1e-12)


def two_disturbances():
    """A 3-state system with two disturbance inputs, stable."""
    A = np.array([[-1.0, 0.5, 0.0], [-0.5, -2.0, 0.3], [0.0, 0.2, -3.0]])
    B = np.array([[1.0, 0.0], [0.5, 1.0], [0.0, 2.0]])
    return A, B, np.eye(3)


def test_a_matrix_intensity_must_be_marked_and_then_is_read_as_one():
    A, B, C = two_disturbances()
    M = np.array([[2.0, 0.7], [0.7, 1.0]])
    Y = av.output_covariance(A, B, C, road.intensity_matrix(M))
    expected = sl.solve_continuous_lyapunov(A, -B @ M @ B.T)
    np.testing.assert_allclose(Y, expected, rtol=1e-10)
    # a plain (2, 2) array could be that matrix or four scalar intensities: refused, never read
    # silently as four scalars (a batch of four systems)
    with pytest.raises(ValueError, match=r"W of shape \(2, 2\) is ambiguous for the 2 disturbances.*intensity_matrix"):
        av.output_covariance(A, B, C, M)
    # along batch axes the systems span too, the same array is four scalar intensities, one per system
    A4 = np.broadcast_to(A, (2, 2, 3, 3))
    Y4 = av.output_covariance(A4, B, C, M)
    base = sl.solve_continuous_lyapunov(A, -B @ B.T)
    np.testing.assert_allclose(Y4, M[..., None, None] * base, rtol=1e-10, atol=1e-14)


def test_a_closed_loop_refuses_a_square_intensity_it_cannot_broadcast(designs):
    d = designs["passive"]
    with pytest.raises(ValueError, match=r"W must be a scalar intensity .* broadcasts to the batch shape \(3,\).*intensity_matrix"):
        d.J(np.ones((2, 2)))


def test_given_covariance_is_used_and_w_with_it_is_refused(designs):
    d = designs["passive"]
    X = d.state_covariance(3e-3)
    np.testing.assert_allclose(d.J(X=X), d.J(3e-3), rtol=1e-12)
    with pytest.raises(TypeError, match=r"give W or X, not both"):
        d.J(3e-3, X)
    with pytest.raises(TypeError, match=r"give W or X, not both"):
        av.output_rms(d.A, d.B1, d.C, 1.0, X)


def test_unstable_members_raise_or_are_nan_with_one_warning():
    A, B = one_dof([1.0, 1.0, 1.0], [4.0, 4.0, 4.0], [1.0, 0.0, 2.0])  # member 1 is undamped
    with pytest.raises(av.NotStableError, match=r"batch index 1"):
        av.h2_cost(A, B, np.eye(2), [1.0, 1.0], 1.0)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        J, outcome = av.h2_cost(A, B, np.eye(2), [1.0, 1.0], 1.0, errors="nan", return_outcome=True)
    assert [w.category for w in caught] == [BatchMemberWarning]
    assert np.isnan(J[1]) and outcome.indices == [(1,)]
    alone = av.h2_cost(A[[0, 2]], B[[0, 2]], np.eye(2), [1.0, 1.0], 1.0)
    np.testing.assert_array_equal(J[[0, 2]], alone)


def test_weights_and_outputs_must_match():
    A, B = one_dof(1.0, 4.0, 1.0)
    with pytest.raises(ValueError, match=r"weights must have shape \(\.\.\., 2\): one weight per output"):
        av.h2_cost(A, B, np.eye(2), [1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match=r"C must have shape \(\.\.\., p, 2\) to match the 2 states"):
        av.output_rms(A, B, np.ones((1, 3)))


# --- the covariance and the cost in other units of states and time


def test_a_given_covariance_in_other_state_units_is_accepted_and_gives_the_same_cost():
    """The covariance check (symmetric, positive semidefinite) is made in units-free coordinates."""
    d = catalogue_designs("absorber", True)
    X = d.state_covariance(2e-3)
    T = np.diag(10.0 ** np.array([-6.0, 4.0, 0.0, 6.0, -3.0, 2.0]))
    Ti = np.linalg.inv(T)
    J = av.h2_cost(d.A, d.B1, d.C @ Ti, d.output_weights, X=T @ X @ T.T)
    np.testing.assert_allclose(J, d.J(X=X), rtol=1e-9)
    np.testing.assert_allclose(J, d.J(2e-3), rtol=1e-9)


def test_a_covariance_the_solver_cannot_get_right_is_refused_never_a_negative_cost():
    """A lightly damped absorber (c = 0, cd = 1e-3) written in badly scaled state and time units
    can give J = -5.3e10 from a Lyapunov solve that loses positive semidefiniteness (SciPy's does).  That
    member is refused, or NaN with errors='nan', and the others are kept."""
    from helpers import paper_absorber

    d = av.passive_design("absorber", **dict(paper_absorber(0.0), cd=1e-3), rho1=5e4, rho2=5e3, rho3=0.0)
    T, sigma = np.diag(10.0 ** (6 * np.linspace(-1, 1, 6))), 1e-3
    Ti = np.linalg.inv(T)
    A, B, C = sigma * T @ d.A @ Ti, sigma * T @ d.B1, d.C @ Ti
    try:
        J = av.h2_cost(A, B, C, d.output_weights, W=1.0 / sigma)
    except ValueError as exc:
        assert "not positive semidefinite" in str(exc)
    else:
        assert J > 0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", av.BatchMemberWarning)
        J, outcome = av.h2_cost(np.stack([A, d.A]), np.stack([B, d.B1]), np.stack([C, d.C]), d.output_weights,
                                W=np.array([1.0 / sigma, 1.0]), errors="nan", return_outcome=True)
    assert not (J < 0).any()
    np.testing.assert_allclose(J[1], d.J(1.0), rtol=1e-12)
    assert np.isnan(J[0]) == bool(outcome.failed[0])


def test_the_stable_verdict_and_the_cost_do_not_depend_on_the_units_of_states_and_time():
    """J of a lightly damped absorber (c = 1e-3 N s/m, cd = 0: stable) and the refusal of an undamped one
    (c = cd = 0), with states rescaled over 10^+-3 and time in ms, s or ks."""
    from helpers import paper_absorber

    T = np.diag(10.0 ** np.array([-3.0, 2.0, 0.0, 3.0, -1.0, 1.0]))
    Ti = np.linalg.inv(T)
    for c, stable in ((1e-3, True), (0.0, False)):
        d = av.passive_design("absorber", **dict(paper_absorber(c), cd=0.0), **weights("absorber", False))
        if stable:  # and in SI units, SciPy's
            X = sl.solve_continuous_lyapunov(d.A, -d.B1 @ d.B1.T)
            assert d.J(1.0) == pytest.approx(float(d.output_weights @ np.diag(d.C @ X @ d.C.T)), rel=1e-6)
        for sigma in (1e-3, 1.0, 1e3):
            A, B, C = sigma * T @ d.A @ Ti, sigma * T @ d.B1, d.C @ Ti
            if stable:
                J = av.h2_cost(A, B, C, d.output_weights, W=1.0 / sigma)
                assert J == pytest.approx(d.J(1.0), rel=1e-6), sigma
            else:
                with pytest.raises(av.NotStableError, match=r"Hurwitz"):
                    av.h2_cost(A, B, C, d.output_weights, W=1.0 / sigma)


# --- the closed loop's ride measures: the road intensity is required, road classes, wrapper methods


@lru_cache(maxsize=None)
def absorber(active=True):
    make = av.lqr_design if active else av.passive_design
    return make("absorber", **paper_absorber(), **(WEIGHTS_ACTIVE if active else dict(rho1=5e4, rho2=5e3, rho3=0.0)))


@pytest.mark.parametrize("call", ["rms", "J", "state_covariance", "weighted_rms", "tyre_load"])
def test_every_measure_of_a_closed_loop_requires_the_road_intensity(call):
    with pytest.raises(TypeError, match=rf"{call}: the road intensity is required: W=.*road=\('iso', 'C'\)"):
        getattr(absorber(), call)()


def test_a_road_class_gives_the_iso_or_the_papers_intensity_by_their_closed_forms():
    """ISO 8608: W = 2 pi^2 n0^2 Gd(n0) V, Gd(n0) of class C = 256e-6 m^3; paper: W = 2 pi Gr V, Gr = 64e-7."""
    d, V = absorber(), 25.0
    iso, paper = 2 * math.pi**2 * 0.1**2 * 256e-6 * V, 2 * math.pi * 64e-7 * V
    X = scipy_covariance(d.A, d.B1, np.eye(1))
    for road, W in ((("iso", "C"), iso), (("paper", "c"), paper), (["ISO", "C"], iso)):
        rms = d.rms(road=road, V=V)
        for i, name in enumerate(d.outputs):
            assert rms[name] == pytest.approx(math.sqrt(W * d.C[i] @ X @ d.C[i]), rel=1e-9)
        assert d.J(road=road, V=V) == pytest.approx(W * np.trace(np.diag(d.output_weights) @ d.C @ X @ d.C.T),
                                                    rel=1e-9)
        np.testing.assert_allclose(d.state_covariance(road=road, V=V), W * X, rtol=1e-8, atol=1e-14 * W)
    swept = av.sweep("absorber", active=True, road=("paper", "C"), V=np.array([10.0, V]), **paper_absorber(),
                     **WEIGHTS_ACTIVE)
    assert swept.J[1] == pytest.approx(float(d.J(paper)), rel=1e-9)
    assert swept.J[0] == pytest.approx(float(d.J(paper)) * 10.0 / V, rel=1e-9)  # W is proportional to V


def test_the_wrappers_equal_their_modules_and_closed_forms():
    from avabsorber.vehicle import interop, iso2631, limits

    d, W = absorber(), av.road.iso_intensity("D", 20.0)
    assert d.weighted_rms(W) == iso2631.weighted_rms(d, W)
    assert d.weighted_rms(road=("iso", "D"), V=20.0) == pytest.approx(float(iso2631.weighted_rms(d, W)), rel=1e-12)
    # static sag: the tyre carries every mass, x_t = -(ms + mn + md) g / kp (limits' module docstring)
    p = paper_absorber()
    tyre_static = -(p["ms"] + p["mn"] + p["md"]) * 9.81 / p["kp"]
    assert float(d.static_equilibrium().deflections["tyre_deflection"]) == pytest.approx(tyre_static, rel=1e-10)
    load = d.tyre_load(W)
    rms_tyre = math.sqrt(W * d.C[2] @ scipy_covariance(d.A, d.B1, np.eye(1)) @ d.C[2])
    assert float(load.ratio) == pytest.approx(rms_tyre / abs(tyre_static), rel=1e-9)
    assert float(load.lift_off) == pytest.approx(0.5 * math.erfc(abs(tyre_static) / rms_tyre / math.sqrt(2)),
                                                 rel=1e-9)
    assert float(load.ratio) == pytest.approx(float(limits.tyre_load(d, W).ratio), rel=1e-12)
    stroke = float(d.rms(W)["suspension_stroke"])
    P = d.travel_exceedance(W, {"suspension_stroke": 0.03})["suspension_stroke"]
    assert float(P) == pytest.approx(math.erfc(0.03 / stroke / math.sqrt(2)), rel=1e-9)
    exported = d.to_scipy()
    X = scipy_covariance(exported.A, exported.B, np.eye(1))
    assert float(d.J(1.0)) == pytest.approx(np.trace(np.diag(d.output_weights) @ exported.C @ X @ exported.C.T),
                                            rel=1e-9)
    control = pytest.importorskip("control")
    sys = d.to_control()
    assert isinstance(sys, control.StateSpace) and list(sys.output_labels) == list(d.outputs)
    np.testing.assert_allclose(sys.A, interop.state_space(d).A)
