"""A hostile review of the batched numerics: general claims probed on random systems, each against SciPy.

Every test here failed on the code as it was reviewed (see the commit that
added it) and passes since.
"""

import numpy as np
import pytest
import scipy.linalg as sl

from avabsorber import numerics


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


def _random_care(seed: int, n: int) -> tuple:
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n))
    B = rng.standard_normal((n, 1))
    C = rng.standard_normal((n, n))
    return A, B, C @ C.T, np.eye(1)


def test_single_input_care_at_n_28_is_at_least_as_accurate_as_scipy():
    """Random single-input CAREs at n = 28 (closed loops with eigenvector condition ~1e10).

    Newton's Lyapunov steps used to stall there (the doubling gave up or was
    inaccurate), leaving residuals of 1e-4, some above SciPy's own.
    """
    A, B, Q, R = map(np.stack, zip(*(_random_care(seed, 28) for seed in range(6))))
    N = np.zeros(B.shape)
    P, res = numerics.solve_care(A, B, Q, R, rtol=1e-2, return_residual=True)
    for i in range(A.shape[0]):
        Ps = sl.solve_continuous_are(A[i], B[i], Q[i], R[i])
        assert res[i] <= numerics.care_residual(A[i], B[i], Q[i], R[i], N[i], Ps)
        assert res[i] <= 1e-8
        G = np.linalg.solve(R[i], B[i].T @ P[i])
        assert np.linalg.eigvals(A[i] - B[i] @ G).real.max() < 0


def _hidden_axis_modes(seed: int, size: int, n: int = 6, k: int = 3) -> tuple:
    """Plants with k uncontrollable modes, a pair +-i w on the imaginary axis, which the cost may or may not see.

    No stabilising solution exists; states are rotated and rescaled (units 1e-4..1e4).
    """
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(size):
        w = rng.uniform(0.1, 3)
        A22 = -np.eye(k)
        A22[:2, :2] = [[0, w], [-w, 0]]
        A = np.block([[rng.standard_normal((n - k, n - k)), rng.standard_normal((n - k, k))],
                      [np.zeros((k, n - k)), A22]])
        B = np.vstack([rng.standard_normal((n - k, 1)), np.zeros((k, 1))])
        C = rng.standard_normal((n, n))
        C[:, n - k:] *= rng.choice([0.0, 1e-8, 1.0])
        T = np.linalg.qr(rng.standard_normal((n, n)))[0] * 10 ** rng.uniform(-4, 4, n)[:, None]
        Ti = np.linalg.inv(T)
        Q = Ti.T @ C.T @ C @ Ti
        out.append((T @ A @ Ti, T @ B, (Q + Q.T) / 2, np.eye(1) * 10 ** rng.uniform(-3, 3)))
    return tuple(map(np.stack, zip(*out)))


def test_no_accepted_solution_leaves_a_hidden_mode_on_the_imaginary_axis():
    """The SDA's E_k -> 0 was taken as proof of a stable closed loop; here it is not.

    Along an uncontrollable, unobserved axis mode the exact solutions form a
    family P + alpha P_mode; H_k grows like 2^k until rounding swamps the
    mode and E_k collapses: about a third of these came back "solved" with
    closed-loop poles on the axis and a residual of 1e-15.
    """
    A, B, Q, R = _hidden_axis_modes(seed=3, size=40)
    with pytest.warns(numerics.BatchMemberWarning):
        P, outcome = numerics.solve_care(A, B, Q, R, errors="nan", return_outcome=True)
    # None of them has a stabilising solution, so every member must be refused, and as not stabilisable.
    assert outcome.failed.all() and np.isnan(P).all()
    assert all("stabilisable" in reason for reason in outcome.reasons.values())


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


def test_empty_batches_give_empty_results():
    """A batch of shape (0,) is a batch: it used to fail inside numpy's reshape."""
    A, B, Q, R = np.zeros((0, 2, 2)), np.zeros((0, 2, 1)), np.zeros((0, 2, 2)), np.zeros((0, 1, 1))
    P, res = numerics.solve_care(A, B, Q, R, return_residual=True)
    assert P.shape == (0, 2, 2) and res.shape == (0,)
    assert numerics.lqr(A, B, Q, R).G.shape == (0, 1, 2)
    assert numerics.solve_lyapunov(A, Q).shape == (0, 2, 2)
    assert numerics.state_covariance(A, B).shape == (0, 2, 2)


def test_the_measures_check_their_arguments_and_keep_nan_for_failed_members():
    A = np.array([[0.0, 1.0], [-1.0, -0.5]])
    B, Q, R = np.array([[0.0], [1.0]]), np.eye(2), np.eye(1)
    P = numerics.solve_care(A, B, Q, R)
    both = np.stack([P, np.full((2, 2), np.nan)])
    res = numerics.care_residual(A, B, Q, R, None, both)
    assert res[0] < 1e-14 and np.isnan(res[1])
    est = numerics.care_error_estimate(A, B, Q, R, None, both)
    assert est[0] < 1e-12 and np.isnan(est[1])
    Phi = 0.5 * np.eye(2)
    X = numerics.discrete_covariance(Phi, B, 2.0, 0.1)
    np.testing.assert_allclose(X, sl.solve_discrete_lyapunov(Phi, 20.0 * B @ B.T), rtol=1e-13)


# --- The absorber LQR without a stroke weight (rho3 = 0): the cost sees the absorber stroke only through the
# rounding of Q - N R^-1 N^T, so the exact problem has a Hamiltonian eigenvalue at s = 0.  It was accepted at
# kd = Den Hartog's (a closed-loop mode at -8.8e-5, P's error estimate 0.27) and refused one float below.

def _floats_around(x: float, k: int) -> np.ndarray:
    """x and its k neighbouring floats on either side."""
    below, above = [x], [x]
    for _ in range(k):
        below.append(np.nextafter(below[-1], -np.inf))
        above.append(np.nextafter(above[-1], np.inf))
    return np.array(below[::-1] + above[1:])


@pytest.fixture(scope="module")
def stroke_unweighted():
    """(A, B2, Q, R, N) of the paper's absorber with rho3 = 0: kd at its 20 neighbouring floats each side, and
    at nearby values."""
    from helpers import paper_absorber, plant

    kd0 = paper_absorber()["kd"]
    kd = np.concatenate([_floats_around(kd0, 20), kd0 * np.array([0.5, 0.9, 0.99, 0.999, 1.001, 1.01, 1.1, 2.0])])
    A, B1, B2, Q, N, R = plant("absorber", dict(paper_absorber(), kd=kd), dict(rho1=5e4, rho2=5e3, rho3=0.0))
    return A, B2, Q, R, N


def _backward_error_of_zero_eigenpair(A, B, Q, R, N, k: int) -> float:
    """Componentwise backward error of the eigenpair (0, [e_k; 0]) of the Hamiltonian, built here from scratch.

    max_i |Ham z|_i / (E |z|)_i, E the entrywise size of the terms that form Ham (before the cancellations of
    A - B R^-1 N^T and Q - N R^-1 N^T): by Oettli and Prager, a perturbation of Ham at most that many times E,
    entry by entry, makes 0 an exact eigenvalue.  A few eps: on the imaginary axis to rounding.
    """
    Ri = np.linalg.inv(R)
    Ah, G, H = A - B @ Ri @ N.T, B @ Ri @ B.T, Q - N @ Ri @ N.T
    Ham = np.block([[Ah, -G], [-H, -Ah.T]])
    EA = abs(A) + abs(B) @ abs(Ri) @ abs(N).T
    E = np.block([[EA, abs(B) @ abs(Ri) @ abs(B).T], [abs(Q) + abs(N) @ abs(Ri) @ abs(N).T, EA.T]])
    z = np.zeros(2 * A.shape[0])
    z[k] = 1.0
    r, bound = abs(Ham @ z), E @ abs(z)
    assert (r[bound == 0] == 0).all()
    return float((r[bound > 0] / bound[bound > 0]).max())


def test_the_absorber_without_a_stroke_weight_is_refused_at_every_float_of_kd_one_by_one_and_batched(
        stroke_unweighted):
    """The verdict used to flip between neighbouring floats (accepted at kd = 1252.8344671201812, refused at
    1252.8344671201808; 29 of these 49 accepted).  Now every one is refused, with one reason, one by one
    (the Schur path first) and as one batch; and independently of the solver, each is a rounding error away
    from a problem with an eigenvalue exactly at s = 0 (the absorber stroke, state x5, unseen by the cost)."""
    from helpers import paper_absorber

    A, B, Q, R, N = stroke_unweighted
    with pytest.warns(numerics.BatchMemberWarning):
        P, outcome = numerics.solve_care(A, B, Q, R, N, errors="nan", return_outcome=True)
    assert outcome.failed.all() and np.isnan(P).all()
    (reason,) = set(outcome.reasons.values())
    assert "within rounding of it" in reason
    for i in range(A.shape[0]):
        assert _backward_error_of_zero_eigenpair(A[i], B[i], Q[i], R[i], N[i], k=4) <= 4 * np.finfo(float).eps
    for i in range(0, A.shape[0], 3):  # a refused design costs ~40 ms (the doubling runs to its limit)
        with pytest.raises(numerics.RiccatiError, match="within rounding of it"):
            numerics.solve_care(A[i], B[i], Q[i], R[i], N[i])
    import avabsorber as av

    for kd in (1252.8344671201812, 1252.8344671201808):
        with pytest.raises(av.RiccatiError, match="within rounding of it"):
            av.lqr_design("absorber", **dict(paper_absorber(), kd=kd), rho1=5e4, rho2=5e3, rho3=0.0)


def _rescaled(A, B, Q, R, N, seed: int) -> tuple:
    """The same problems with states, inputs, cost and time in other units (powers of ten, not exact):
    x = T x', u = S u', J' = c J, t = tau t'.  The stabilising P' = c T P T."""
    rng = np.random.default_rng(seed)
    b, n, m = B.shape
    t = 10 ** rng.uniform(-3, 3, (b, n))
    s = 10 ** rng.uniform(-3, 3, (b, m))
    c, tau = 10 ** rng.uniform(-3, 3, (2, b, 1, 1))
    T, S = t[:, :, None], s[:, :, None]
    Tr, Sr = t[:, None, :], s[:, None, :]
    return (tau * A * Tr / T, tau * B * Sr / T, c * tau * Q * T * Tr, c * tau * R * S * Sr, c * tau * N * T * Sr,
            c * T * Tr)


def test_the_verdict_on_slow_closed_loops_does_not_depend_on_units(stroke_unweighted):
    """Refused in any units; and absorbers with a tiny stroke weight (rho3 down to 1e-14: slow closed-loop
    modes, genuine) solved in any units, to their error estimate of the same P."""
    from helpers import plant, random_absorbers

    refused = tuple(M[::4] for M in stroke_unweighted)
    *scaled, _ = _rescaled(*refused, seed=1)
    with pytest.warns(numerics.BatchMemberWarning):
        _, outcome = numerics.solve_care(*scaled, errors="nan", return_outcome=True)
    assert outcome.failed.all() and all("within rounding of it" in r for r in outcome.reasons.values())
    rho3 = np.logspace(-14, -2, 13)
    A, B1, B, Q, N, R = plant("absorber", random_absorbers(13, seed=31), dict(rho1=5e4, rho2=5e3, rho3=rho3))
    P = numerics.solve_care(A, B, Q, R, N)
    *scaled, factor = _rescaled(A, B, Q, R, N, seed=2)
    P2 = numerics.solve_care(*scaled)
    est = numerics.care_error_estimate(A, B, Q, R, N, P)
    err = np.linalg.norm(P2 / factor - P, axis=(-1, -2)) / np.linalg.norm(P, axis=(-1, -2))
    assert (err <= 10 * est + 1e-10).all(), (err, est)


def test_genuinely_slow_absorbers_are_solved_as_scipy_or_slicot_solve_them():
    """rho3 over 1e-14..1e-2 (closed-loop modes down to ~1e-4 of the fastest): all solved, one by one and
    batched, within the error estimates of SciPy's solution (SLICOT's where SciPy refuses the reordering)."""
    from helpers import plant, random_absorbers

    rho3 = np.logspace(-14, -2, 16)
    A, B1, B, Q, N, R = plant("absorber", random_absorbers(16, seed=31), dict(rho1=5e4, rho2=5e3, rho3=rho3))
    P = numerics.solve_care(A, B, Q, R, N)
    est = numerics.care_error_estimate(A, B, Q, R, N, P)
    for i in range(16):
        try:
            ref = sl.solve_continuous_are(A[i], B[i], Q[i], R[i], s=N[i])
        except ValueError:  # "the problem is very ill-conditioned": SLICOT's sb02md on the cross-term-free form
            slycot = pytest.importorskip("slycot")
            Ri = np.linalg.inv(R[i])
            ref = slycot.sb02md(6, A[i] - B[i] @ Ri @ N[i].T, B[i] @ Ri @ B[i].T, Q[i] - N[i] @ Ri @ N[i].T, "C")[0]
        est_ref = numerics.care_error_estimate(A[i], B[i], Q[i], R[i], N[i], ref)
        err = np.linalg.norm(P[i] - ref) / np.linalg.norm(ref)
        assert err <= 10 * (est[i] + est_ref) + 1e-12, (rho3[i], err, est[i], est_ref)
        single = numerics.solve_care(A[i], B[i], Q[i], R[i], N[i])
        est_single = numerics.care_error_estimate(A[i], B[i], Q[i], R[i], N[i], single)
        err = np.linalg.norm(single - ref) / np.linalg.norm(ref)
        assert err <= 10 * (est_single + est_ref) + 1e-12, (rho3[i], err, est_single, est_ref)


def _stable_matrices(seed: int, size: int, n: int = 6) -> np.ndarray:
    """Hurwitz matrices with modes spread over up to three decades, some lightly damped, some non-normal,
    in units 0.03..30."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(size):
        mod = 10 ** rng.uniform(-rng.uniform(0, 3), 0, n // 2) * 10 ** rng.uniform(-2, 2)
        zeta = 10 ** rng.uniform(-2, 0, n // 2)
        T = np.zeros((n, n))
        for k, (w, z) in enumerate(zip(mod, zeta)):
            T[2 * k:2 * k + 2, 2 * k:2 * k + 2] = [[-z * w, w * np.sqrt(1 - z * z)], [-w * np.sqrt(1 - z * z), -z * w]]
        T += np.triu(rng.standard_normal((n, n)), 2) * rng.choice([0.0, 1.0, 10.0]) * mod.max()
        V = (np.eye(n) + 0.3 * rng.standard_normal((n, n))) * 10 ** rng.uniform(-1.5, 1.5, n)[:, None]
        out.append(V @ T @ np.linalg.inv(V))
    return np.stack(out)


def test_a_closed_loop_the_certificate_calls_quick_is_never_slow_in_any_coordinates():
    """What makes the verdicts of every path agree: the batched path asks whether a closed loop is stable to
    working precision only where its Cayley certificate did not show it quick, and a slow spectrum (the ones
    the test refuses) can never be shown quick, whatever the coordinates (norms of powers bound the spectral
    radius).  Checked on matrices with slow, fast, lightly damped and non-normal modes, against eigenvalues."""
    from avabsorber.numerics import _axis, _refine

    M = _stable_matrices(seed=4, size=400)
    ok, certified, quick = _refine._hurwitz(M)
    slow = _axis._slow(np.linalg.eigvals(M))
    assert ok.all()
    assert not (quick & slow).any()
    # the test can fail: both kinds occur, and most closed loops that are not slow are shown quick
    assert 0.2 < slow.mean() < 0.8 and (quick & ~slow).sum() >= 0.5 * (~slow).sum()


def test_ordinary_designs_skip_the_rounding_test(monkeypatch):
    """The test of the Hamiltonian (an eigendecomposition) runs only on the few members whose closed loop is slow:
    none of 40 single designs of the paper's absorber, at most a few per cent of a batch."""
    import avabsorber as av
    from avabsorber.numerics import _refine, care
    from helpers import WEIGHTS_ACTIVE, plant, random_absorbers

    calls = []
    for module in (_refine, care):
        original = module._within_rounding
        monkeypatch.setattr(module, "_within_rounding",
                            lambda *a, f=original: calls.append(a[0].shape[0]) or f(*a))
    A, B1, B, Q, N, R = plant("absorber", random_absorbers(400, seed=8), WEIGHTS_ACTIVE)
    for i in range(40):
        av.solve_care(A[i], B[i], Q[i], R[i], N[i])
    assert calls == []
    av.solve_care(A, B, Q, R, N)
    assert sum(calls) <= 0.03 * 400
