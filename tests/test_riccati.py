"""Batched CARE/LQR against SciPy and SLICOT; accuracy, units, per-member outcomes and errors."""


import control
import numpy as np
import pytest
import scipy.linalg as sl
from hypothesis import given, settings, strategies as st

import avabsorber as av
from avabsorber import numerics
from avabsorber.numerics import _refine, care
from helpers import WEIGHTS_ACTIVE, paper_absorber, plant, random_absorbers, random_active_suspensions


def scipy_care(A, B, Q, R, N):
    return np.array([
        sl.solve_continuous_are(A[i], B[i], Q[i], R[i], e=np.eye(A.shape[-1]), s=N[i])
        for i in range(A.shape[0])
    ])


@pytest.mark.parametrize("model, make", [("absorber", random_absorbers),
                                         ("active_suspension", random_active_suspensions)])
def test_gain_matches_scipy_and_slicot(model, make):
    """Two independent oracles: SciPy's Schur method, and SLICOT's sb02md through python-control.

    Without slycot python-control's lqr only calls SciPy (one oracle, not
    two), so that half is skipped when slycot is missing.
    """
    rng = np.random.default_rng(7)
    params = make(40, seed=11)
    weights = dict(rho1=10 ** rng.uniform(3, 5, 40), rho2=10 ** rng.uniform(2, 4, 40),
                   rho3=10 ** rng.uniform(-7, -2, 40))
    A, B1, B2, Q, N, R = plant(model, params, weights)
    result = av.lqr(A, B2, Q, R, N)
    P_scipy = scipy_care(A, B2, Q, R, N)
    np.testing.assert_allclose(result.P, P_scipy, rtol=1e-8, atol=1e-8 * np.abs(P_scipy).max())
    pytest.importorskip("slycot")
    for i in range(0, 40, 8):
        K, S, E = control.lqr(A[i], B2[i], Q[i], R[i], N[i], method="slycot")
        np.testing.assert_allclose(result.G[i], K, rtol=1e-7)
        # same spectrum: compare characteristic polynomials (order-free)
        np.testing.assert_allclose(np.poly(result.poles[i]).real, np.poly(E).real, rtol=1e-7)


def test_accuracy_over_the_papers_range():
    """xi in [0.05, 1.5] x rho3 in [1e-7, 1e-2]: residual <= 1e-10, P within 1e-8 of SciPy."""
    xi = np.linspace(0.05, 1.5, 25)[:, None]
    rho3 = np.logspace(-7, -2, 20)[None, :]
    base = paper_absorber()
    base["c"] = av.damping_from_ratio(xi, base["ms"], base["k"])
    for model, params in (("absorber", base),
                          ("active_suspension", {k: base[k] for k in ("ms", "mn", "k", "c", "kp")})):
        A, B1, B2, Q, N, R = plant(model, params, dict(rho1=5e4, rho2=5e3, rho3=rho3))
        P, res = av.solve_care(A, B2, Q, R, N, return_residual=True)
        assert P.shape == (25, 20) + A.shape[-2:]
        assert res.max() <= 1e-10
        flat = lambda M: np.broadcast_to(M, P.shape[:-2] + M.shape[-2:]).reshape((-1,) + M.shape[-2:])
        Ps = scipy_care(*map(flat, (A, B2, Q, R, N)))
        err = np.linalg.norm(flat(P) - Ps, axis=(1, 2)) / np.linalg.norm(Ps, axis=(1, 2))
        assert err.max() <= 1e-8
        # residual of an independent formula, evaluated here
        Pf, Af, Bf, Qf, Rf, Nf = map(flat, (P, A, B2, Q, R, N))
        K = Pf @ Bf + Nf
        full = np.transpose(Af, (0, 2, 1)) @ Pf + Pf @ Af - K @ np.linalg.solve(Rf, np.transpose(K, (0, 2, 1))) + Qf
        assert (np.abs(full).max(axis=(1, 2)) / np.abs(Qf).max(axis=(1, 2))).max() < 1e-9


def test_scalar_system_closed_form():
    """x' = a x + b u, J = q x^2 + r u^2: P = r (a + sqrt(a^2 + b^2 q / r)) / b^2."""
    a, b, q, r = 0.7, 2.0, 3.0, 0.5
    P = av.solve_care([[a]], [[b]], [[q]], [[r]])
    assert P.shape == (1, 1)
    assert P[0, 0] == pytest.approx(r * (a + np.sqrt(a * a + b * b * q / r)) / b**2, rel=1e-13)


def test_unstable_plant_is_stabilised():
    A = np.array([[0.0, 1.0], [2.0, -0.1]])
    B = np.array([[0.0], [1.0]])
    res = av.lqr(A, B, np.eye(2), np.eye(1))
    assert res.poles.real.max() < 0
    np.testing.assert_allclose(res.P, sl.solve_continuous_are(A, B, np.eye(2), np.eye(1)), rtol=1e-10)


def test_lqr_cost_equals_trace_of_P():
    """Second route for J: W trace(B1' P B1) = J from the closed-loop covariance."""
    params = random_absorbers(30, seed=3)
    design = av.lqr_design("absorber", **params, **WEIGHTS_ACTIVE)
    A, B1, B2, Q, N, R = plant("absorber", params, WEIGHTS_ACTIVE)
    W = 2.5e-3
    J_trace = W * np.einsum("bij,bjk,bki->b", np.transpose(B1, (0, 2, 1)), design.lqr.P, B1)
    np.testing.assert_allclose(design.J(W), J_trace, rtol=1e-9)


def test_fallback_path_solves_members_the_fast_path_misses(monkeypatch):
    params = random_absorbers(12, seed=5)
    A, B1, B2, Q, N, R = plant("absorber", params, WEIGHTS_ACTIVE)
    original = care._sda

    def failing(Ah, G, H, **kw):
        P, ok = original(Ah, G, H, **kw)
        ok[[2, 7] if ok.size == 12 else slice(None)] = False  # the balanced retry fails too
        return P, ok

    monkeypatch.setattr(care, "_sda", failing)
    P, res = av.solve_care(A, B2, Q, R, N, return_residual=True)
    np.testing.assert_allclose(P, scipy_care(A, B2, Q, R, N), rtol=1e-9, atol=1e-9 * np.abs(P).max())
    assert res.max() < 1e-10


def test_newton_step_refines_a_perturbed_solution():
    params = random_absorbers(8, seed=9)
    A, B1, B2, Q, N, R = plant("absorber", params, WEIGHTS_ACTIVE)
    P = av.solve_care(A, B2, Q, R, N)
    rough = P * (1 + 1e-6 * np.random.default_rng(0).standard_normal(P.shape))
    rough = (rough + np.transpose(rough, (0, 2, 1))) / 2
    before = av.care_residual(A, B2, Q, R, N, rough)
    after = av.care_residual(A, B2, Q, R, N, _refine._newton_step(A, B2, Q, R, N, rough))
    assert (after < 1e-3 * before).all()


@settings(max_examples=25, deadline=None)
@given(xi=st.floats(0.05, 1.5), rho3=st.floats(1e-7, 1e-2), scale=st.floats(0.7, 1.3),
       rho1=st.floats(1e2, 1e5), rho2=st.floats(1e1, 1e4))
def test_properties_stable_and_no_worse_than_passive(xi, rho3, scale, rho1, rho2):
    params = paper_absorber()
    params["k"] *= scale
    params["c"] = av.damping_from_ratio(xi, params["ms"], params["k"])
    weights = dict(rho1=rho1, rho2=rho2, rho3=rho3)
    active = av.lqr_design("absorber", **params, **weights)
    passive = av.passive_design("absorber", **params, **weights)
    assert active.lqr.poles.real.max() < 0
    assert active.J(1.0) <= passive.J(1.0) * (1 + 1e-9)  # J is linear in W: any intensity
    X = active.state_covariance(1.0)
    np.testing.assert_allclose(X, X.T, rtol=0, atol=1e-14 * np.abs(X).max())
    assert np.linalg.eigvalsh(X).min() >= -1e-12 * np.abs(X).max()


GOOD = dict(A=np.array([[0.0, 1.0], [-1.0, -0.5]]), B=np.array([[0.0], [1.0]]),
            Q=np.eye(2), R=np.eye(1), N=np.zeros((2, 1)))


def bad(**change):
    args = {k: v.copy() for k, v in GOOD.items()}
    args.update(change)
    return args


@pytest.mark.parametrize(
    "args, error, match",
    [
        (bad(A=np.ones((2, 3))), ValueError, r"A must have shape \(\.\.\., n, n\); got \(2, 3\)"),
        (bad(A=np.ones(2)), ValueError, r"A must have at least 2 dimensions"),
        (bad(B=np.ones((3, 1))), ValueError, r"B must have shape \(\.\.\., 2, m\)"),
        (bad(B=np.zeros((2, 0)), R=np.zeros((0, 0)), N=np.zeros((2, 0))), ValueError, r"B has no columns"),
        (bad(Q=np.eye(3)), ValueError, r"Q must have shape \(\.\.\., 2, 2\)"),
        (bad(R=np.eye(2)), ValueError, r"R must have shape \(\.\.\., 1, 1\)"),
        (bad(N=np.zeros((2, 2))), ValueError, r"N must have shape \(\.\.\., 2, 1\)"),
        (bad(A=np.array([[np.nan, 1.0], [-1.0, -0.5]])), ValueError, r"A must be finite"),
        (bad(Q=np.array([[np.inf, 0], [0, 1.0]])), ValueError, r"Q must be finite"),
        (bad(R=np.array([[0.0]])), ValueError, r"R must be symmetric positive definite"),
        (bad(R=np.array([[-1.0]])), ValueError, r"R must be symmetric positive definite"),
        (bad(Q=np.array([[1.0, 2.0], [0.0, 1.0]])), ValueError, r"Q must be symmetric"),
        (bad(A=np.array([[1.0, 0.0], [0.0, -1.0]]), B=np.array([[0.0], [1.0]])),
         av.NotStabilisableError, r"\(A, B\) must be stabilisable"),
        (bad(A=np.array([[0.0, 1.0], [-1.0, 0.0]]), Q=np.zeros((2, 2)), B=np.array([[0.0], [1.0]])),
         av.RiccatiError, r"no stabilising solution"),
        (bad(A=np.stack([GOOD["A"]] * 3), Q=np.stack([np.eye(2)] * 4)), ValueError, r"batch shapes do not broadcast"),
        (bad(A="not a matrix"), TypeError, r"A must be a real array"),
        (bad(A=np.eye(2) * 1j), TypeError, r"A must be a real array; got complex data"),
        (bad(B=None), TypeError, r"B must be a real array; got None"),
    ],
)
def test_bad_inputs_name_the_argument(args, error, match):
    with pytest.raises(error, match=match):
        av.solve_care(**args)


def test_batch_errors_name_the_indices():
    A = np.stack([GOOD["A"]] * 5)
    R = np.stack([np.eye(1)] * 5)
    R[3] = -1.0
    with pytest.raises(ValueError, match=r"R must be symmetric positive definite; it is not at batch index 3"):
        av.solve_care(A, GOOD["B"], GOOD["Q"], R)
    A2 = A.copy()
    A2[[1, 4]] = np.array([[1.0, 0.0], [0.0, -1.0]])
    with pytest.raises(av.NotStabilisableError, match=r"at batch indices 1, 4"):
        av.solve_care(A2, GOOD["B"], GOOD["Q"], GOOD["R"])


def test_threads_give_the_same_answer(monkeypatch):
    params = random_absorbers(1500, seed=8)
    A, B1, B2, Q, N, R = plant("absorber", params, WEIGHTS_ACTIVE)
    one = av.solve_care(A, B2, Q, R, N)
    X1 = av.state_covariance(A, B1)
    monkeypatch.setenv("AVABSORBER_THREADS", "2")
    np.testing.assert_array_equal(av.solve_care(A, B2, Q, R, N), one)
    np.testing.assert_array_equal(av.state_covariance(A, B1), X1)
    monkeypatch.setenv("AVABSORBER_THREADS", "two")
    with pytest.raises(ValueError, match="AVABSORBER_THREADS must be a positive integer; got 'two'"):
        av.solve_care(A, B2, Q, R, N)


# ---------------------------------------------------------------- units, outcomes, diagnoses

def paper_plant(**change):
    params = {**paper_absorber(), **change}
    return plant("absorber", params, WEIGHTS_ACTIVE)


def rescaled(A, B, Q, R, N, t, s, c):
    """The same problem with x -> T x, u -> S u (T, S diagonal) and J -> c J."""
    T = np.diag(t)
    Ti, Si = np.diag(1 / t), np.diag(1 / s)
    return T @ A @ Ti, T @ B @ Si, c * Ti @ Q @ Ti, c * Si @ R @ Si, c * Ti @ N @ Si


@pytest.mark.parametrize("c_zero", [False, True])
def test_units_change_neither_verdict_nor_solution(c_zero):
    """x -> T x with T spanning 1e-4..1e4, u -> s u, J -> c J: P' = c T^-T P T^-1, same residual.

    With c = cd = 0 the absorber has undamped modes (still controllable): it
    used to be refused in newtons and solved in decanewtons.
    """
    A, B1, B2, Q, N, R = paper_plant(**({"c": 0.0, "cd": 0.0} if c_zero else {}))
    P0, r0 = av.solve_care(A, B2, Q, R, N, return_residual=True)
    np.testing.assert_allclose(P0, sl.solve_continuous_are(A, B2, Q, R, s=N), rtol=1e-7, atol=1e-9 * np.abs(P0).max())
    rng = np.random.default_rng(3)
    for t, s, c in [(np.logspace(-4, 4, 6), np.array([10.0]), 1.0),
                    (rng.permutation(np.logspace(-3, 3, 6)), np.array([1e-3]), 1e-6),
                    (10 ** rng.uniform(-4, 4, 6), np.array([7.3]), 1e5)]:
        A2, B2s, Q2, R2, N2 = rescaled(A, B2, Q, R, N, t, s, c)
        P, r = av.solve_care(A2, B2s, Q2, R2, N2, return_residual=True)
        back = np.diag(t) @ P @ np.diag(t) / c  # P = c^-1 T^T P' T
        np.testing.assert_allclose(back, P0, rtol=1e-7, atol=1e-9 * np.abs(P0).max())
        assert r <= 1e-10
        # the residual of one solution is the same number in every unit system
        assert av.care_residual(A2, B2s, Q2, R2, N2, c * np.diag(1 / t) @ P0 @ np.diag(1 / t)) == \
            pytest.approx(av.care_residual(A, B2, Q, R, N, P0), rel=1e-3, abs=1e-15)


def test_a_stiff_absorber_is_not_called_unstabilisable_and_is_solved_in_balanced_coordinates():
    """md = 1e-12: A is Hurwitz (so stabilisable); the old PBH test called it not stabilisable.

    The balanced path solves it to the default rtol (SciPy's residual is about 1e-4); with the
    Hamiltonian balanced the wrong way round (D = sqrt(s2 / s1)) it stopped at 3e-8.
    """
    A, B1, B2, Q, N, R = paper_plant(md=1e-12)
    assert np.linalg.eigvals(A).real.max() < 0
    P, res = av.solve_care(A, B2, Q, R, N, return_residual=True)
    Ps = sl.solve_continuous_are(A, B2, Q, R, s=N)
    assert res <= min(1e-12, av.care_residual(A, B2, Q, R, N, Ps))  # at least SciPy's accuracy
    assert av.care_error_estimate(A, B2, Q, R, N, P) < 1e-10
    G = np.linalg.solve(R, B2.T @ P + N.T)
    assert np.linalg.eigvals(A - B2 @ G).real.max() < 0


def test_tiny_R_is_diagnosed_as_a_cost_scale_problem_naming_R():
    A, B1, B2, Q, N, R = paper_plant()
    with pytest.raises(av.RiccatiError, match=r"R is numerically zero relative to the state cost.*out of range"):
        av.solve_care(A, B2, Q, np.array([[1e-300]]))


def test_singular_R_is_diagnosed():
    A, B, Q, R, _ = __import__("test_care_benchmarks").ex8(d=0.0)  # R = [[1, 1], [1, 1]] is singular
    R = R + np.diag([2.0**-52, 0.0])  # positive definite by one ulp: condition number about 1.8e16
    assert np.linalg.eigvalsh(R).min() > 0
    with pytest.raises(ValueError, match=r"R is numerically singular"):
        av.solve_care(A, B, Q, R)


def _spread(n, rng, unstable=(), near_axis=False, nonnormal=1.0):
    """A = V diag-blocks V^-1 with moduli spread over decades; a chosen set of modes unstable."""
    w = 10 ** np.linspace(-2, 2, n // 2)
    blocks = []
    for k, om in enumerate(w):
        re = (1e-6 if near_axis and k == 0 else 0.3) * om
        re = re if k in unstable else -re
        blocks.append(np.array([[re, om], [-om, re]]))
    J = sl.block_diag(*blocks)
    V = np.eye(n) + nonnormal * np.triu(rng.standard_normal((n, n)), 1) / np.sqrt(n)
    return V @ J @ np.linalg.inv(V), V


@pytest.mark.parametrize("n", [6, 12, 24])
def test_stabilisability_verdicts_on_spread_near_axis_and_nonnormal_plants(n):
    """Solved when stabilisable (including uncontrollable stable modes), refused when an unstable mode is uncontrollable.

    Spectra spread over four decades, a mode 1e-6 of its size from the axis,
    non-normal eigenvectors.  The old Routh-Hurwitz certificate passed a few
    unstable 8x8 matrices in 500 as Hurwitz.
    """
    rng = np.random.default_rng(n)
    for near_axis in (False, True):
        A, V = _spread(n, rng, unstable=(1,), near_axis=near_axis, nonnormal=3.0)
        Vi = np.linalg.inv(V)
        b_all = V @ rng.standard_normal((n, 1))            # reaches every mode
        b_miss = V @ np.r_[rng.standard_normal(2), np.zeros(2), rng.standard_normal(n - 4)][:, None]
        Q = np.eye(n)
        P = av.solve_care(A, b_all, Q, np.eye(1), rtol=1e-8)
        Ps = sl.solve_continuous_are(A, b_all, Q, np.eye(1))
        assert np.linalg.norm(P - Ps) <= 1e-6 * np.linalg.norm(Ps)
        with pytest.raises(av.NotStabilisableError, match=r"\(A, B\) must be stabilisable"):
            av.solve_care(A, b_miss, Q, np.eye(1))  # mode pair 1 (unstable) is not reached
        A_stable, _ = _spread(n, rng, unstable=(), near_axis=near_axis, nonnormal=3.0)
        b = np.linalg.inv(Vi) @ np.r_[rng.standard_normal(2), np.zeros(2), rng.standard_normal(n - 4)][:, None]
        P = av.solve_care(A_stable, b, Q, np.eye(1), rtol=1e-8)  # uncontrollable but stable: stabilisable
        assert np.linalg.eigvals(A_stable - b @ b.T @ P).real.max() < 0


def test_errors_nan_solves_the_others_and_names_the_failed():
    params = random_absorbers(6, seed=2)
    A, B1, B2, Q, N, R = plant("absorber", params, WEIGHTS_ACTIVE)
    A, R = A.copy(), R.copy()
    A[1] = np.diag([1.0, 2, 3, 4, 5, 6])     # unstable, and B2 reaches only part of it
    B2 = B2.copy()
    B2[1] = np.eye(6)[:, :1]
    R[4] = -1.0                              # not positive definite
    A[5, 0, 0] = np.nan
    with pytest.warns(numerics.BatchMemberWarning, match=r"3 of 6 members failed") as record:
        P, res, outcome = av.solve_care(A, B2, Q, R, N, errors="nan", return_residual=True, return_outcome=True)
    assert record[0].message.outcome.indices == [(1,), (4,), (5,)]
    assert outcome.indices == [(1,), (4,), (5,)]
    assert "stabilisable" in outcome.reasons[(1,)] and "positive definite" in outcome.reasons[(4,)]
    assert "finite" in outcome.reasons[(5,)]
    assert np.isnan(P[[1, 4, 5]]).all() and np.isnan(res[[1, 4, 5]]).all()
    good = [0, 2, 3]
    np.testing.assert_allclose(P[good], scipy_care(A[good], B2[good], Q[good], R[good], N[good]), rtol=1e-8,
                               atol=1e-8 * np.abs(P[good]).max())
    with pytest.warns(numerics.BatchMemberWarning):
        result = av.lqr(A, B2, Q, R, N, errors="nan")
    assert result.outcome.indices == [(1,), (4,), (5,)]
    assert np.isnan(result.G[[1, 4, 5]]).all() and np.isfinite(result.G[good]).all()
    # errors="raise": the input problems are named first, then the others are counted
    with pytest.raises(ValueError, match=r"R must be symmetric positive definite; it is not at batch index 4 "
                                         r"\(smallest eigenvalue -1\) \(and 1 other member failed"):
        av.solve_care(A[:5], B2[:5], Q[:5], R[:5], N[:5])
    with pytest.raises(av.NotStabilisableError, match=r"must be stabilisable; it is not at batch index 1:"):
        av.solve_care(A[:3], B2[:3], Q[:3], R[:3], N[:3])
    with pytest.raises(ValueError, match=r'errors must be "raise" or "nan"; got \'ignore\''):
        av.lqr(A, B2, Q, R, N, errors="ignore")


def test_lqr_result_outcome_defaults_to_all_ok_and_error_estimate_bounds_the_error():
    A, B1, B2, Q, N, R = plant("absorber", random_absorbers(5, seed=1), WEIGHTS_ACTIVE)
    result = av.lqr(A, B2, Q, R, N)
    assert result.outcome.ok and result.outcome.failed.shape == (5,)
    err = np.linalg.norm(result.P - scipy_care(A, B2, Q, R, N), axis=(1, 2)) / np.linalg.norm(result.P, axis=(1, 2))
    assert (result.error_estimate < 1e-9).all() and (err < 1e-8).all()
    assert (result.stability_margin > 0).all()
    np.testing.assert_allclose(result.stability_margin, -np.linalg.eigvals(result.A_cl).real.max(axis=-1))


def test_lqr_refuses_a_negative_cost_but_solve_care_accepts_indefinite_q():
    A, B = GOOD["A"], GOOD["B"]
    Q = np.diag([1.0, -0.1])
    P = av.solve_care(A, B, Q, np.eye(1))
    np.testing.assert_allclose(P, sl.solve_continuous_are(A, B, Q, np.eye(1)), rtol=1e-10)
    with pytest.raises(ValueError, match=r"Q - N R\^-1 N\^T must be positive semidefinite"):
        av.lqr(A, B, Q, np.eye(1))
    with pytest.raises(ValueError, match=r"Q - N R\^-1 N\^T must be positive semidefinite"):
        av.lqr(A, B, np.eye(2), np.eye(1), np.array([[2.0], [0.0]]))
    # the PSD verdict does not depend on the units: a tiny weight on a state in small units is still PSD
    t = np.array([1.0, 1e-4])
    av.lqr(np.diag(t) @ A @ np.diag(1 / t), np.diag(t) @ B, np.diag(1 / t) @ np.diag([1.0, 1e-12]) @ np.diag(1 / t),
           np.eye(1))


def test_one_singular_member_does_not_make_the_block_retry_one_by_one(monkeypatch):
    """A member whose Cayley shift is an eigenvalue (A = I) is retried alone, the other 1023 are not."""
    A, B1, B2, Q, N, R = plant("absorber", random_absorbers(1024, seed=6), WEIGHTS_ACTIVE)
    A, B2 = A.copy(), B2.copy()
    A[100], B2[100] = np.eye(6), np.eye(6)[:, :1]
    from avabsorber.numerics import _sda

    sizes = []
    original = _sda._sda_block
    monkeypatch.setattr(_sda, "_sda_block", lambda A, *a, **k: sizes.append(A.shape[0]) or original(A, *a, **k))
    with pytest.warns(numerics.BatchMemberWarning):
        P, outcome = av.solve_care(A, B2, Q, R, N, errors="nan", return_outcome=True)
    assert outcome.indices == [(100,)]
    assert sizes[0] == 1024 and max(sizes[1:]) == 1
    assert np.isfinite(np.delete(P, 100, axis=0)).all()


@pytest.mark.parametrize("seed, m", [(0, 2), (1, 3), (2, 4)])
def test_multi_input_care_matches_scipy(seed, m):
    rng = np.random.default_rng(seed)
    n = 7
    A = rng.standard_normal((8, n, n))
    B = rng.standard_normal((8, n, m))
    F = rng.standard_normal((8, n, n))
    Q = F @ np.transpose(F, (0, 2, 1)) / n
    G = rng.standard_normal((8, m, m))
    R = G @ np.transpose(G, (0, 2, 1)) + 0.1 * np.eye(m)
    Q = Q + np.eye(n)
    N = 0.05 * rng.standard_normal((8, n, m))  # small enough that Q - N R^-1 N^T stays positive
    result = av.lqr(A, B, Q, R, N)
    Ps = scipy_care(A, B, Q, R, N)
    np.testing.assert_allclose(result.P, Ps, rtol=1e-8, atol=1e-9 * np.abs(Ps).max())
    assert (result.poles.real < 0).all()


def test_quarter_car_with_two_actuators_matches_scipy():
    """Quarter car (states zs - zu, zs', zu - zr, zu') with a force between the masses and one at the wheel."""
    ms, mu, k, c, kt = 454.5, 45.45, 27625.0, 2801.0, 221000.0
    A = np.array([[0, 1, 0, -1], [-k / ms, -c / ms, 0, c / ms], [0, 0, 0, 1], [k / mu, c / mu, -kt / mu, -c / mu]])
    B = np.array([[0, 0], [1 / ms, 0], [0, 0], [-1 / mu, 1 / mu]])
    Q = np.diag([1e4, 1.0, 1e5, 1.0])
    R = np.diag([1e-5, 1e-6])
    result = av.lqr(A, B, Q, R)
    np.testing.assert_allclose(result.P, sl.solve_continuous_are(A, B, Q, R), rtol=1e-9)
    np.testing.assert_allclose(result.G, np.linalg.solve(R, B.T @ result.P), rtol=1e-12)


def test_option_values_are_checked():
    args = (GOOD["A"], GOOD["B"], GOOD["Q"], GOOD["R"])
    with pytest.raises(TypeError, match=r"rtol must be a real number; got str 'x'"):
        av.solve_care(*args, rtol="x")
    with pytest.raises(ValueError, match=r"rtol must be finite and positive; got -1.0"):
        av.solve_care(*args, rtol=-1.0)
    with pytest.raises(TypeError, match=r"return_residual must be True or False; got str 'yes'"):
        av.solve_care(*args, return_residual="yes")


@pytest.fixture(scope="module")
def varied_absorbers():
    """40 absorber designs with weights over the paper's decades: (A, B2, Q, R, N)."""
    rng = np.random.default_rng(17)
    weights = dict(rho1=10 ** rng.uniform(2, 5, 40), rho2=10 ** rng.uniform(1, 4, 40),
                   rho3=10 ** rng.uniform(-7, -2, 40))
    A, B1, B2, Q, N, R = plant("absorber", random_absorbers(40, seed=23), weights)
    return A, B2, Q, R, N


def test_a_single_design_is_solved_in_schur_form_as_accurately_as_the_batched_path(varied_absorbers, monkeypatch):
    """A call without batch axes: the ordered Schur form, no batched doubling, the same answers.

    One design at a time (as a user's single design) against the same designs
    as one batch (the doubling) and against SciPy; the ordinary designs never
    need the batched path (that is what makes a single design cheap), and
    lqr's gain comes from the same P.  A batch, even of one member, takes the
    doubling: a member's result never depends on how a caller splits a batch.
    """
    A, B, Q, R, N = varied_absorbers
    batched, res_batched = av.solve_care(A, B, Q, R, N, return_residual=True)
    calls = []
    original = care._solve_flat
    monkeypatch.setattr(care, "_solve_flat", lambda *a: calls.append(a[0].shape[0]) or original(*a))
    single = [av.solve_care(A[i], B[i], Q[i], R[i], N[i], return_residual=True) for i in range(40)]
    P, res = np.stack([s[0] for s in single]), np.array([s[1] for s in single])
    gains = np.stack([av.lqr(A[i], B[i], Q[i], R[i], N[i]).G for i in range(0, 40, 8)])
    assert calls == []
    assert res.max() <= 1e-13 and res_batched.max() <= 1e-12
    np.testing.assert_allclose(P, batched, rtol=1e-9, atol=1e-10 * np.abs(batched).max())
    np.testing.assert_allclose(P, scipy_care(A, B, Q, R, N), rtol=1e-8, atol=1e-9 * np.abs(P).max())
    T = lambda M: np.transpose(M, (0, 2, 1))
    np.testing.assert_allclose(gains, np.linalg.solve(R[::8], T(B[::8]) @ batched[::8] + T(N[::8])), rtol=1e-8)
    np.testing.assert_array_equal(av.solve_care(A[:1], B[:1], Q[:1], R[:1], N[:1])[0], batched[0])
    assert calls == [1]


def test_the_single_design_path_hands_what_it_cannot_prove_to_the_batched_path(varied_absorbers, monkeypatch):
    """Nothing is accepted on the Schur form's word: a design without a proved Hurwitz closed loop, or
    whose Schur form does not split, is solved and diagnosed by the batched path (same P)."""
    A, B, Q, R, N = (M[3] for M in varied_absorbers)
    expected = av.solve_care(A, B, Q, R, N)
    monkeypatch.setattr(care, "_cayley_certified", lambda M, g: np.zeros(M.shape[0], dtype=bool))
    np.testing.assert_allclose(av.solve_care(A, B, Q, R, N), expected, rtol=1e-9)
    monkeypatch.undo()
    original = care._schur_care

    def no_split(Ah, G, H):
        P, d, g, ok, lam = original(Ah, G, H)
        return np.full_like(P, np.nan), d, g, np.zeros_like(ok), np.full_like(lam, np.nan)

    monkeypatch.setattr(care, "_schur_care", no_split)
    np.testing.assert_allclose(av.solve_care(A, B, Q, R, N), expected, rtol=1e-9)


def test_single_designs_and_batches_give_the_same_verdicts_on_failing_members():
    """The cases of test_errors_nan_solves_the_others_and_names_the_failed and hidden axis modes (no
    stabilising solution, in units 1e-4..1e4): one by one (Schur form first) and as one batch (doubling)."""
    params = random_absorbers(4, seed=2)
    A, B1, B2, Q, N, R = plant("absorber", params, WEIGHTS_ACTIVE)
    A, B2, R = A.copy(), B2.copy(), R.copy()
    A[1], B2[1] = np.diag([1.0, 2, 3, 4, 5, 6]), np.eye(6)[:, :1]  # an unstable mode the input misses
    R[2] = -1.0
    Ah, Bh, Qh, Rh = _hidden_axis_modes(seed=3, size=4)
    batch = tuple(np.concatenate([a, b]) for a, b in ((A, Ah), (B2, Bh), (Q, Qh), (R, Rh), (N, np.zeros(Bh.shape))))
    with pytest.warns(numerics.BatchMemberWarning):
        P, outcome = av.solve_care(*batch, errors="nan", return_outcome=True)
    assert outcome.indices == [(1,), (2,), (4,), (5,), (6,), (7,)]
    for i in range(8):
        member = tuple(M[i] for M in batch)
        if (i,) in outcome.reasons:
            with pytest.warns(numerics.BatchMemberWarning):
                Pi, oi = av.solve_care(*member, errors="nan", return_outcome=True)
            assert oi.reasons == {(): outcome.reasons[(i,)]} and np.isnan(Pi).all()
        else:
            np.testing.assert_allclose(av.solve_care(*member), P[i], rtol=1e-9)


# --- hard CAREs on random systems: accuracy, hidden axis modes, empty batches, units, slow closed loops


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


# The absorber LQR without a stroke weight (rho3 = 0): the cost sees the absorber stroke only through the
# rounding of Q - N R^-1 N^T, so the exact problem has a Hamiltonian eigenvalue at s = 0, and the design
# must be refused at Den Hartog's kd and at every float next to it.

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


def _zero_cost_plant():
    """A Hurwitz, non-normal and controllable; Q = 0, N = 0."""
    A = np.array([[-1.0, 2.0, 0.0], [0.0, -2.0, 1.0], [0.0, 0.0, -3.0]])
    B = np.array([[0.0], [1.0], [1.0]])
    return A, B, np.zeros((3, 3)), np.eye(1)


def test_zero_state_cost_with_a_hurwitz_plant_gives_the_zero_solution():
    """Q = 0, N = 0, A Hurwitz: P = 0 solves eq. (15) and A - B R^-1 B^T 0 = A is stable, so it is the answer."""
    A, B, Q, R = _zero_cost_plant()
    Ps = sl.solve_continuous_are(A, B, Q, R)
    assert np.abs(Ps).max() < 1e-12  # SciPy agrees with the closed form
    P, res = av.solve_care(A, B, Q, R, return_residual=True)  # the single-design (Schur) path
    np.testing.assert_array_equal(P, np.zeros((3, 3)))
    assert res == 0.0
    Pb, resb = av.solve_care(np.stack([A, 2 * A]), B, Q, R, np.zeros((3, 1)), return_residual=True)
    np.testing.assert_array_equal(Pb, np.zeros((2, 3, 3)))
    np.testing.assert_array_equal(resb, 0.0)
    # an unstable plant with the same zero cost: P mirrors the unstable mode (SciPy directly)
    Au = A + np.diag([0.0, 0.0, 4.0])
    np.testing.assert_allclose(av.solve_care(Au, B, Q, R), sl.solve_continuous_are(Au, B, Q, R),
                               rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("s", [1e20, 1e-20])
def test_verdict_and_solution_do_not_change_with_time_state_or_input_units_of_1e20(s):
    """A fixed stabilisable plant (one unstable mode) in time units s (A, B -> s A, s B: P -> P / s),
    state units T = diag(s, 1, 1/s) and input units S = diag(s, 1): the same P (transformed) as SciPy on
    the unscaled problem, single design and batch alike."""
    A = np.array([[0.0, 1.0, 0.0], [2.0, -1.0, 1.0], [0.0, 0.0, 0.5]])
    B = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    Q, R = np.eye(3), np.eye(2)
    P0 = sl.solve_continuous_are(A, B, Q, R)
    T, Ti = np.diag([s, 1.0, 1 / s]), np.diag([1 / s, 1.0, s])
    Si = np.diag([1 / s, 1.0])
    cases = [((s * A, s * B, Q, R), P0 / s),
             ((T @ A @ Ti, T @ B, Ti @ Q @ Ti, R), Ti @ P0 @ Ti),
             ((A, B @ Si, Q, Si @ R @ Si), P0)]
    for (A2, B2, Q2, R2), expected in cases:
        for P in (av.solve_care(A2, B2, Q2, R2), av.solve_care(A2[None], B2, Q2, R2)[0]):
            np.testing.assert_allclose(P, expected, rtol=1e-8, atol=1e-10 * np.abs(expected).max())


@pytest.mark.parametrize("s", [1e20, 1e-20])
def test_the_stabilisability_test_does_not_depend_on_the_size_of_a_against_b(s):
    """PBH rank of [A - lambda I, B] is that of [(A - lambda I) / a, B / b]: A in other time units (s A)
    or B in other input units (B / s) stays stabilisable, and an uncontrollable unstable mode stays not."""
    from avabsorber.numerics._stabilisability import _stabilisable
    A = np.array([[0.0, 1.0, 0.0], [2.0, -1.0, 1.0], [0.0, 0.0, 0.5]])
    B = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    assert _stabilisable(np.stack([A, s * A, A]), np.stack([B, B, B / s])).all()
    Au = np.diag([1.0, -1.0, -2.0])  # mode 1 unstable, B does not reach it
    Bu = np.array([[0.0], [1.0], [1.0]])
    assert not _stabilisable(np.stack([Au, s * Au]), np.stack([Bu, Bu / s])).any()
    # the solver does not call s A "not stabilisable" (the solution itself is ill-conditioned at s = 1e20)
    try:
        av.solve_care(s * A, B, np.eye(3), np.eye(2))
    except av.NotStabilisableError as error:
        pytest.fail(f"called not stabilisable: {error}")
    except av.RiccatiError:
        pass


def test_an_r_with_widely_spread_eigenvalues_is_named_as_the_cause_or_solved_at_a_larger_rtol():
    """R = diag(1, 1e-14): the message names R's spread (not an imaginary-axis eigenvalue); at rtol = 1e-6 the
    solution agrees with SciPy, whose own residual is above the default rtol too."""
    rng = np.random.default_rng(1)
    A, B = rng.standard_normal((4, 4)), rng.standard_normal((4, 2))
    Q, R = np.eye(4), np.diag([1.0, 1e-14])
    Ps = sl.solve_continuous_are(A, B, Q, R)
    assert av.care_residual(A, B, Q, R, None, Ps) > 1e-10
    for batch in (False, True):
        with pytest.raises(av.RiccatiError, match=r"R is near-singular relative to its own scale "
                                                  r"\(its eigenvalues span a ratio of 1\.0e\+14\)"):
            av.solve_care(A[None] if batch else A, B, Q, R)
    P = av.solve_care(A, B, Q, R, rtol=1e-6)
    np.testing.assert_allclose(P, Ps, rtol=1e-6, atol=1e-8 * np.abs(Ps).max())
