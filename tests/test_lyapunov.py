"""Batched Lyapunov and covariance against SciPy; sign convention; errors."""

import numpy as np
import pytest
import scipy.linalg as sl
from hypothesis import given, settings, strategies as st

import avabsorber as av
from avabsorber.numerics import lyapunov
from helpers import WEIGHTS_PASSIVE, plant, random_absorbers
from avabsorber import numerics


def test_covariance_matches_scipy_with_its_opposite_sign():
    params = random_absorbers(64, seed=21)
    A, B1, *_ = plant("absorber", params, WEIGHTS_PASSIVE)
    W = 3.2e-4
    X = av.state_covariance(A, B1, W)
    for i in range(0, 64, 7):
        # scipy solves A X + X A^T = Q: our A X + X A^T + B W B^T = 0 is Q = -B W B^T
        expected = sl.solve_continuous_lyapunov(A[i], -W * B1[i] @ B1[i].T)
        np.testing.assert_allclose(X[i], expected, rtol=1e-9, atol=1e-12 * np.abs(expected).max())
    assert av.lyapunov_residual(A, X, W * B1 @ np.transpose(B1, (0, 2, 1))).max() < 1e-12


def test_solve_lyapunov_general_q_and_broadcasting():
    rng = np.random.default_rng(4)
    A = np.stack([-np.eye(3) * (i + 1) + 0.3 * rng.standard_normal((3, 3)) for i in range(4)])
    M = rng.standard_normal((3, 3))
    Q = M @ M.T
    X = av.solve_lyapunov(A, Q)  # one Q for every A
    for i in range(4):
        np.testing.assert_allclose(A[i] @ X[i] + X[i] @ A[i].T + Q, 0, atol=1e-12 * np.abs(Q).max())


def test_scalar_closed_form():
    # x' = -a x + b d: X = b^2 W / (2 a)
    X = av.state_covariance([[-2.0]], [[3.0]], W=0.5)
    assert X[0, 0] == pytest.approx(9 * 0.5 / 4, rel=1e-14)


def test_matrix_intensity():
    A = np.array([[-1.0, 0.2], [0.0, -3.0]])
    B = np.eye(2)
    W = np.array([[2.0, 0.5], [0.5, 1.0]])
    X = av.state_covariance(A, B, av.intensity_matrix(W))
    np.testing.assert_allclose(X, sl.solve_continuous_lyapunov(A, -W), rtol=1e-12)


def _two_input_batch():
    """Three stable 3-state members driven by two noises, and a correlated 2 x 2 intensity."""
    rng = np.random.default_rng(31)
    M = rng.standard_normal((3, 3, 3))
    A = M - (np.abs(np.linalg.eigvals(M)).max(axis=-1) + 0.5)[:, None, None] * np.eye(3)
    B = rng.standard_normal((3, 2))
    return A, B, np.array([[2.0, 0.6], [0.6, 0.5]])


def test_intensity_as_a_scalar_per_member_scalars_or_a_matrix_gives_scipys_covariance():
    """The one rule: a number and an array of per-member numbers scale the identity, intensity_matrix is
    the matrix; each is SciPy's Bartels-Stewart solution with that B W B^T."""
    A, B, M = _two_input_batch()
    w = np.array([0.3, 1.0, 4.0])
    cases = [(0.7, [0.7 * np.eye(2)] * 3), (w, [wi * np.eye(2) for wi in w]), (av.intensity_matrix(M), [M] * 3),
             (av.intensity_matrix(np.stack([M, 2 * M, M / 3])), [M, 2 * M, M / 3])]
    for W, per_member in cases:
        X = numerics.state_covariance(A, B, W)
        assert X.shape == (3, 3, 3)
        for i, Wi in enumerate(per_member):
            expected = sl.solve_continuous_lyapunov(A[i], -B @ Wi @ B.T)
            np.testing.assert_allclose(X[i], expected, rtol=1e-10, atol=1e-13 * np.abs(expected).max())


def test_a_bare_square_intensity_is_refused_unless_the_batch_already_has_its_axes():
    """A plain (2, 2) W for two noises reads as one matrix or four scalars: refused, naming both spellings.
    Where A's batch is (2, 2) already, the same array is per-member scalars, as the rule says."""
    A, B, M = _two_input_batch()
    for W in (M, np.stack([M] * 3)):
        with pytest.raises(ValueError, match=r"W of shape \(.*2, 2\) is ambiguous for the 2 disturbances: .*"
                                             r"pass W=intensity_matrix\(W\) .*W\.reshape\(-1\)"):
            numerics.state_covariance(A, B, W)
    grid = np.stack([A[:2], A[1:]])  # batch (2, 2)
    X = numerics.state_covariance(grid, B, M)
    for i in range(2):
        for j in range(2):
            expected = sl.solve_continuous_lyapunov(grid[i, j], -M[i, j] * B @ B.T)
            np.testing.assert_allclose(X[i, j], expected, rtol=1e-10, atol=1e-13 * np.abs(expected).max())


def test_discrete_covariance_reads_the_intensity_by_the_same_rule():
    A, B, M = _two_input_batch()
    dt = 0.05
    Phi, Gamma = numerics.discretize(A, np.broadcast_to(B, (3, 3, 2)), dt)
    w = np.array([0.3, 1.0, 4.0])
    for W, per_member in [(0.7, [0.7 * np.eye(2)] * 3), (w, [wi * np.eye(2) for wi in w]),
                          (av.intensity_matrix(M), [M] * 3)]:
        X = numerics.discrete_covariance(Phi, Gamma, W, dt)
        for i, Wi in enumerate(per_member):
            expected = sl.solve_discrete_lyapunov(Phi[i], Gamma[i] @ Wi @ Gamma[i].T / dt)
            np.testing.assert_allclose(X[i], expected, rtol=1e-9, atol=1e-12 * np.abs(expected).max())
    with pytest.raises(ValueError, match=r"W of shape \(2, 2\) is ambiguous .*W=intensity_matrix\(W\)"):
        numerics.discrete_covariance(Phi, Gamma, M, dt)


@pytest.mark.parametrize("scale", [1e-12, 1e12])
def test_covariance_scales_exactly_with_the_intensity(scale):
    """X is linear in W: W -> s W gives s X to rounding, for a scalar and a matrix intensity alike, with no
    member judged indefinite or failed at either end of the range."""
    A, B, M = _two_input_batch()
    for W, scaled in [(0.7, 0.7 * scale), (av.intensity_matrix(M), av.intensity_matrix(scale * M))]:
        X = numerics.state_covariance(A, B, W)
        np.testing.assert_allclose(numerics.state_covariance(A, B, scaled), scale * X, rtol=1e-13, atol=0)


def test_slow_members_fall_back_to_scipy(monkeypatch):
    params = random_absorbers(6, seed=2)
    A, B1, *_ = plant("absorber", params, WEIGHTS_PASSIVE)
    X = av.state_covariance(A, B1)
    monkeypatch.setattr(lyapunov, "_smith", lambda A, Q=None, F=None: (np.zeros(A.shape), np.zeros(A.shape[:-2], bool)))
    np.testing.assert_allclose(av.state_covariance(A, B1), X, rtol=1e-9, atol=1e-15)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(1, 7))
def test_covariance_is_symmetric_psd(seed, n):
    rng = np.random.default_rng(seed)
    M = rng.standard_normal((n, n))
    A = M - (np.abs(np.linalg.eigvals(M)).max() + 0.1) * np.eye(n)
    B = rng.standard_normal((n, 2))
    X = av.state_covariance(A, B)
    np.testing.assert_array_equal(X, X.T)
    assert np.linalg.eigvalsh(X).min() >= -1e-12 * max(1.0, np.abs(X).max())
    np.testing.assert_allclose(X, sl.solve_continuous_lyapunov(A, -B @ B.T), rtol=1e-7, atol=1e-10 * np.abs(X).max())


@pytest.mark.parametrize(
    "call, error, match",
    [
        (lambda: av.state_covariance(np.array([[1.0, 0], [0, -1.0]]), np.ones((2, 1))), av.NotStableError,
         r"A must be Hurwitz"),
        (lambda: av.state_covariance(np.stack([-np.eye(2), np.eye(2), -np.eye(2)]), np.ones((2, 1))),
         av.NotStableError, r"not at batch index 1"),
        (lambda: av.state_covariance(-np.eye(2), np.ones((3, 1))), ValueError, r"B must have shape \(\.\.\., 2, q\)"),
        (lambda: av.state_covariance(-np.eye(2), np.ones((2, 1)), W=-1.0), ValueError, r"W must be positive semidefinite"),
        (lambda: av.state_covariance(-np.eye(2), np.ones((2, 1)), W=np.nan), ValueError, r"W must be finite"),
        (lambda: av.state_covariance(np.full((2, 2), np.inf), np.ones((2, 1))), ValueError, r"A must be finite"),
        (lambda: av.solve_lyapunov(-np.eye(2), np.array([[1.0, 1.0], [0.0, 1.0]])), ValueError, r"Q must be symmetric"),
        (lambda: av.solve_lyapunov(-np.eye(2), np.eye(3)), ValueError, r"Q must have shape \(\.\.\., 2, 2\)"),
    ],
)
def test_bad_inputs(call, error, match):
    with pytest.raises(error, match=match):
        call()


def test_discrete_lyapunov_matches_scipy_over_a_batch():
    rng = np.random.default_rng(31)
    M = rng.standard_normal((20, 4, 4))
    Ad = 0.95 * M / np.abs(np.linalg.eigvals(M)).max(axis=-1)[:, None, None]
    F = rng.standard_normal((20, 4, 2))
    Q = F @ np.transpose(F, (0, 2, 1))
    X = av.solve_discrete_lyapunov(Ad, Q)
    for i in range(0, 20, 3):
        np.testing.assert_allclose(X[i], sl.solve_discrete_lyapunov(Ad[i], Q[i]), rtol=1e-9,
                                   atol=1e-12 * np.abs(X[i]).max())
    with pytest.raises(av.NotStableError, match=r"Ad must be Schur-stable.*at batch index 0"):
        av.solve_discrete_lyapunov(np.stack([1.1 * np.eye(2), 0.5 * np.eye(2)]), np.eye(2))


def test_errors_nan_returns_the_stable_members():
    from avabsorber import numerics

    params = random_absorbers(5, seed=8)
    A, B1, *_ = plant("absorber", params, WEIGHTS_PASSIVE)
    A = A.copy()
    A[2] = -A[2]                       # unstable
    A[4, 0, 1] = np.inf
    with pytest.warns(numerics.BatchMemberWarning, match=r"2 of 5 members failed"):
        X, outcome = av.state_covariance(A, B1, 2e-3, errors="nan", return_outcome=True)
    assert outcome.indices == [(2,), (4,)]
    assert "Hurwitz" in outcome.reasons[(2,)] and "finite" in outcome.reasons[(4,)]
    assert np.isnan(X[[2, 4]]).all()
    for i in (0, 1, 3):
        np.testing.assert_allclose(X[i], sl.solve_continuous_lyapunov(A[i], -2e-3 * B1[i] @ B1[i].T), rtol=1e-9,
                                   atol=1e-12 * np.abs(X[i]).max())
    Q = B1 @ np.transpose(B1, (0, 2, 1))
    with pytest.warns(numerics.BatchMemberWarning):
        Xq, out = av.solve_lyapunov(A, Q, errors="nan", return_outcome=True)
    assert out.indices == [(2,), (4,)]
    np.testing.assert_allclose(Xq[[0, 1, 3]], X[[0, 1, 3]] / 2e-3, rtol=1e-9)
    with pytest.raises(av.NotStableError, match=r"A must be Hurwitz.*at batch index 2"):
        av.state_covariance(A[:4], B1[:4])


@pytest.fixture(scope="module")
def lightly_damped_absorber():
    """The paper's absorber with c = 1e-3 N s/m and cd = 0 (stable, very lightly damped), in SI units."""
    from helpers import paper_absorber

    return av.passive_design("absorber", **dict(paper_absorber(1e-3), cd=0.0), **WEIGHTS_PASSIVE)


def _cost(d, C, X):
    return d.output_weights @ np.diagonal(C @ X @ np.swapaxes(C, -1, -2), axis1=-2, axis2=-1).T


def test_covariance_cost_does_not_depend_on_extreme_state_units(lightly_damped_absorber):
    """J of x -> T x, T diagonal over 10^-6..10^6 (an unbalanced solve gives 1.85e10 for 1.41e10), within 1e-8
    of SciPy's Bartels-Stewart in the SI coordinates (already balanced); the scalings solved as one batch."""
    d = lightly_damped_absorber
    J_ref = float(_cost(d, d.C, sl.solve_continuous_lyapunov(d.A, -d.B1 @ d.B1.T)))
    rng = np.random.default_rng(13)
    base = 6 * np.linspace(-1, 1, 6)
    exponents = [base, base[::-1], rng.permutation(base)] + [rng.uniform(-6, 6, 6) for _ in range(5)]
    t = 10.0 ** np.array(exponents)                          # (8, 6)
    A = d.A * t[:, :, None] / t[:, None, :]                  # T A T^-1
    B, C = d.B1 * t[:, :, None], d.C / t[:, None, :]
    X = av.state_covariance(A, B)
    J = np.array([float(_cost(d, C[i], X[i])) for i in range(len(t))])
    np.testing.assert_allclose(J, J_ref, rtol=1e-8)
    # and one member alone gives the same as within the batch
    np.testing.assert_array_equal(av.state_covariance(A[0], B[0]), X[0])


# --- covariance and Lyapunov equations of hard members, against SciPy


def _non_normal(seed: int, n: int) -> tuple:
    """A Hurwitz A = U T U^T, T triangular with entries ~30 above a diagonal in [-10, -0.1]; noise F."""
    rng = np.random.default_rng(seed)
    T = np.triu(rng.standard_normal((n, n)) * 30, 1)
    T[np.diag_indices(n)] = -10 ** rng.uniform(-1, 1, n)
    U, _ = np.linalg.qr(rng.standard_normal((n, n)))
    return U @ T @ U.T, rng.standard_normal((n, 2))


def test_covariance_of_strongly_non_normal_matrices_is_as_accurate_as_scipy():
    """The doubling alone stopped at residuals up to 1e-4 here (and a covariance that was not PSD)."""
    A, F = map(np.stack, zip(*(_non_normal(seed, 6) for seed in range(12))))
    X = numerics.state_covariance(A, F)
    W = F @ np.swapaxes(F, -1, -2)
    ours = numerics.lyapunov_residual(A, X, W)
    for i in range(A.shape[0]):
        Xs = sl.solve_continuous_lyapunov(A[i], -W[i])
        assert ours[i] <= 10 * numerics.lyapunov_residual(A[i], Xs, W[i]) + 1e-15
        w = np.linalg.eigvalsh(X[i])
        assert w[0] >= -1e-12 * w[-1]


def test_a_lyapunov_equation_that_neither_method_solves_is_a_failure_not_a_zero(monkeypatch):
    """A Hurwitz member on which the doubling gives up and SciPy's fallback fails too is reported
    (raised, or NaN with its reason), never returned as a solved X."""
    from avabsorber.numerics import lyapunov

    A = np.stack([-np.eye(2), np.array([[-1.0, 5.0], [0.0, -2.0]])])
    smith = lyapunov._smith

    def gives_up_on_member_1(A_, **kw):
        X, ok = smith(A_, **kw)
        return X, ok & (np.arange(ok.size) != 1)

    monkeypatch.setattr(lyapunov, "_smith", gives_up_on_member_1)
    monkeypatch.setattr(lyapunov, "_bartels_stewart", lambda A_, Q_: (np.zeros_like(Q_), False))
    with pytest.raises(ValueError, match=r"could not be solved.* at batch index 1"):
        numerics.solve_lyapunov(A, np.eye(2))
    with pytest.warns(numerics.BatchMemberWarning):
        X, outcome = numerics.solve_lyapunov(A, np.eye(2), errors="nan", return_outcome=True)
    assert outcome.indices == [(1,)] and np.isnan(X[1]).all()
    np.testing.assert_allclose(X[0], np.eye(2) / 2, rtol=1e-12)


def test_a_noise_input_matrix_without_columns_gives_zero_covariance_for_single_designs_and_batches():
    """B of shape (n, 0): B W B^T = 0, so X = 0 (SciPy's Lyapunov solver on a zero right-hand side agrees);
    A must still be Hurwitz for a steady state."""
    A = np.array([[-1.0, 2.0], [0.0, -3.0]])
    np.testing.assert_array_equal(sl.solve_continuous_lyapunov(A, np.zeros((2, 2))), np.zeros((2, 2)))
    np.testing.assert_array_equal(av.state_covariance(A, np.zeros((2, 0))), np.zeros((2, 2)))
    for B, W in [(np.zeros((2, 0)), np.ones(3)), (np.zeros((3, 2, 0)), 1.0)]:
        X = av.state_covariance(np.stack([A, 2 * A, A]), B, W)
        assert X.shape == (3, 2, 2)
        np.testing.assert_array_equal(X, 0.0)
    with pytest.raises(av.NotStableError, match="A must be Hurwitz"):
        av.state_covariance(-A, np.zeros((2, 0)))


# --- modes on the imaginary axis to rounding


def test_an_undamped_mode_has_no_covariance_even_when_rounding_puts_it_left_of_the_axis():
    """A mass on a spring with a zero damper computes as Re(lambda) ~ -1e-16 |lambda|; the doubling then
    converges to X ~ 1e14 of nothing.  Refused (one by one and in a batch, in any time and state units);
    a damping of 1e-9 of critical is a steady state, its closed form diag(1 / (4 zeta w^3), 1 / (4 zeta w))."""
    def oscillator(zeta, w=74.0, units=1.0, time=1.0):
        A = np.array([[0.0, 1.0], [-w ** 2, -2 * zeta * w]]) * time
        T = np.diag([units, 1.0])
        return T @ A @ np.linalg.inv(T), T @ np.array([[0.0], [1.0]])

    for units, time in ((1.0, 1.0), (1e6, 1.0), (1.0, 1e-4)):
        A, B = oscillator(0.0, units=units, time=time)
        A = A + np.array([[0.0, 0.0], [0.0, -1e-16]])  # the rounding a derivation leaves
        with pytest.raises(av.NotStableError, match="Hurwitz"):
            av.state_covariance(A, B, 1.0)
        X, outcome = av.state_covariance(np.stack([A, oscillator(0.1)[0]]), np.stack([B, B]), 1.0, errors="nan",
                                         return_outcome=True)
        assert outcome.indices == [(0,)] and np.isnan(X[0]).all() and np.isfinite(X[1]).all()
    A, B = oscillator(1e-9)
    X = av.state_covariance(A, B, 1.0)
    exact = np.diag([1 / (4e-9 * 74.0 ** 3), 1 / (4e-9 * 74.0)])
    np.testing.assert_allclose(X, exact, rtol=1e-6, atol=1e-9 * exact.max())
