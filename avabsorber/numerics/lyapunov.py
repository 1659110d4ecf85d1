"""Batched Lyapunov equations and steady-state covariances.

Sign convention (MATLAB ``lyap``/``covar``): :func:`solve_lyapunov` solves

    A X + X A^T + Q = 0,

so the steady covariance of x' = A x + B d under white noise d of intensity W
(E[d(t) d(s)^T] = W delta(t - s)) is ``solve_lyapunov(A, B W B^T)``.  SciPy's
``solve_continuous_lyapunov(a, q)`` solves A X + X A^H = Q, the opposite sign
of the constant term: ``solve_continuous_lyapunov(A, -Q)`` is the same X.

The solver is the squared Smith iteration on the Cayley transform, written as
stacked small-matrix products so the whole batch advances together:
with p > 0, Ad = (A - pI)^-1 (A + pI) and Qd = 2p (A - pI)^-1 Q (A - pI)^-T,
X = sum_k Ad^k Qd Ad^kT, summed by doubling: X <- X + Ak X Ak^T, Ak <- Ak^2.
It converges (quadratically in the number of doublings) exactly when A is
Hurwitz, but on strongly non-normal A rounding can leave it inaccurate:
every result is measured by a units-free residual and members above 1e-12
are solved again by SciPy's Bartels-Stewart method (the better kept).  A
member that does not converge is diagnosed by its eigenvalues (similarity
invariant, so the verdict does not depend on the units of the states) and
reported by index, or returned as NaN with ``errors="nan"``.
"""

from __future__ import annotations

import numpy as np

from ._checks import (_array, _asymmetric, _batch, _broadcast, _eigen_scale, _flag, _fro, _input_matrix,
                      _nonfinite, _square, _symmetric, _at, _transpose)
from ._balance import _osborne
from ._iterate import _converge, _inv, _run_blocks
from ._parallel import _block, _check_workers, _map_chunks
from .intensity import _read_intensity
from .outcome import _check_errors, _Verdicts

__all__ = ["solve_lyapunov", "solve_discrete_lyapunov", "state_covariance", "lyapunov_residual", "NotStableError"]


class NotStableError(ValueError):
    """A is not Hurwitz for some batch members, so no steady state exists."""


_NOT_HURWITZ = ("A must be Hurwitz (every eigenvalue with negative real part) for a steady "
                "state; it is not{at}")


# Members the doubling leaves above this units-free residual are solved again by SciPy (see _polish).
_LYAP_RTOL = 1e-12


def _smith(A: np.ndarray, Q: np.ndarray | None = None, F: np.ndarray | None = None,
           max_doublings: int = 64, balance: bool = True, polish: float = 1e-12) -> tuple:
    """Doubling on the Cayley transform in balanced coordinates; returns (X, converged mask).

    The constant term is ``Q`` or, cheaper, its factor ``F`` with Q = F F^T.
    Each block of members is first balanced by a diagonal similarity of powers
    of two (``_balance._osborne``): with As = D^-1 A D, Fs = D^-1 F and
    Qs = D^-1 Q D^-1, the solution is X = D Xs D exactly.  Without it a state
    scaling such as x -> diag(10^-6 .. 10^6) x of a lightly damped absorber
    costs the doubling (and SciPy's Bartels-Stewart) most of their digits.
    ``balance=False`` is for callers that have balanced the problem already
    (the Newton steps of the CARE, in the coordinates of ``_balance``).
    Members left above the units-free residual ``polish`` are solved again by
    SciPy (``_polish``).  A Newton correction of the CARE needs fewer
    digits (it is measured and kept only where it lowers the Riccati
    residual): re-solving every non-normal closed loop above 1e-12 one by one
    was most of the time of a batch of CAREs at n = 20.
    """
    shape, n = A.shape[:-2], A.shape[-1]
    A = A.reshape((-1, n, n))
    Q = None if Q is None else Q.reshape((-1, n, n))
    F = None if F is None else F.reshape((-1, n, F.shape[-1]))
    X = np.empty_like(A)
    ok = np.zeros(A.shape[0], dtype=bool)

    def kernel(part: slice) -> None:
        d = _osborne(A[part]) if balance else np.ones(A[part].shape[:-1])
        As = A[part] * d[:, None, :] / d[:, :, None]
        Qs = None if Q is None else Q[part] / (d[:, :, None] * d[:, None, :])
        Fs = None if F is None else F[part] / d[:, :, None]
        Xs, oks = _smith_block(As, Qs, Fs, max_doublings)
        _polish(As, Qs, Fs, Xs, oks, polish)
        X[part], ok[part] = Xs * d[:, :, None] * d[:, None, :], oks

    _run_blocks(kernel, A.shape[0])
    return X.reshape(shape + (n, n)), ok.reshape(shape)


def _units_free_residual(A: np.ndarray, X: np.ndarray, Q: np.ndarray | None = None,
                         F: np.ndarray | None = None) -> np.ndarray:
    """||D Res D|| / (2 ||D A X D|| + ||D Q D||) (Frobenius), Res = A X + X A^T + Q, per member.

    D = diag(|X_ii|^-1/2) (floored at 1e-30 of the largest |X_ii|); Q or its
    factor F (Q = F F^T).  Under a change of state units x -> T x (T
    diagonal) A -> T A T^-1, X -> T X T, Q -> T Q T and D -> D T^-1, so
    every term is unchanged: the accuracy verdict does not depend on units.
    """
    diag = np.abs(np.diagonal(X, axis1=-2, axis2=-1))
    floor = np.maximum(1e-30 * diag.max(axis=-1, keepdims=True), np.finfo(float).tiny)
    d = 1.0 / np.sqrt(np.maximum(diag, floor))
    if F is not None:
        Fd = F * d[..., :, None]
        DQD = Fd @ _transpose(Fd)
    else:
        DQD = Q * d[..., :, None] * d[..., None, :]
    Y = (A * d[..., :, None]) @ (X * d[..., None, :])
    res = Y + _transpose(Y)
    res += DQD
    return _fro(res) / np.maximum(2 * _fro(Y) + _fro(DQD), np.finfo(float).tiny)


def _polish(A, Q, F, X, ok, rtol: float = _LYAP_RTOL) -> None:
    """Re-solve by Bartels-Stewart (SciPy) the converged members the doubling left inaccurate; in place.

    The Cayley-Smith doubling is accurate for near-normal A, but for strongly
    non-normal A (the powers of the Cayley transform grow by many orders of
    magnitude before they decay, as in single-input LQR closed loops) it can
    stop at a residual of 1e-5 and return a covariance that is not even
    positive semidefinite.  On well-behaved members the residual of
    ``_units_free_residual`` is 1e-16 to 1e-14; members above ``rtol``
    (by default ``_LYAP_RTOL``) are solved again, one at a time, and the
    solution with the smaller residual is kept.
    """
    idx = np.flatnonzero(ok)
    if idx.size == 0:
        return
    sub = lambda M: None if M is None else M[idx]
    with np.errstate(all="ignore"):
        res = _units_free_residual(A[idx], X[idx], sub(Q), sub(F))
    hard = idx[~(res <= rtol)]
    if hard.size == 0:
        return
    for i in hard:
        Qi = Q[i] if Q is not None else F[i] @ F[i].T
        Xi, solved = _bartels_stewart(A[i], Qi)
        if not solved:
            continue
        with np.errstate(all="ignore"):
            pair = _units_free_residual(np.stack([A[i]] * 2), np.stack([X[i], Xi]), np.stack([Qi] * 2))
        if pair[1] < pair[0]:
            X[i] = Xi


def _bartels_stewart(A: np.ndarray, Q: np.ndarray) -> tuple:
    """(X, solved): A X + X A^T + Q = 0 for one member by SciPy's Bartels-Stewart method.

    SciPy's warning about eigenvalue pairs summing to nearly zero is silenced:
    every caller measures the result and keeps it only where it is better.
    """
    import warnings

    from scipy.linalg import solve_continuous_lyapunov

    try:
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            X = solve_continuous_lyapunov(A, -Q)
    except (np.linalg.LinAlgError, ValueError):
        return np.zeros_like(Q), False
    return (X + X.T) / 2, bool(np.isfinite(X).all())


def _solve_stable(A: np.ndarray, Q: np.ndarray, polish: float = _LYAP_RTOL) -> tuple:
    """(X, solved) for stacks: the doubling, then Bartels-Stewart where it gave up on a Hurwitz A.

    The doubling gives up on some strongly non-normal Hurwitz matrices (n ~ 30,
    eigenvector condition ~1e10, as in single-input LQR closed loops); those
    few members, found by their eigenvalues, are solved by SciPy.  ``polish``
    as in ``_smith``.
    """
    shape, n = A.shape[:-2], A.shape[-1]
    A, Q = A.reshape((-1, n, n)), np.broadcast_to(Q, A.shape).reshape((-1, n, n))
    X, ok = _smith(A, Q=Q, balance=False, polish=polish)
    idx = np.flatnonzero(~ok & np.isfinite(A).all(axis=(-1, -2)) & np.isfinite(Q).all(axis=(-1, -2)))
    if idx.size:
        idx = idx[np.linalg.eigvals(A[idx]).real.max(axis=-1) < 0]
    for i in idx:
        X[i], ok[i] = _bartels_stewart(A[i], Q[i])
    return X.reshape(shape + (n, n)), ok.reshape(shape)


def _smith_block(A, Q, F, max_doublings):
    n = A.shape[-1]
    eye = np.eye(n)
    p = _eigen_scale(A)[:, None, None]
    with np.errstate(all="ignore"):
        # A - pI exactly singular: p is an eigenvalue, so A is not Hurwitz
        M, invertible = _inv(A - p * eye)
        Ak = eye + 2 * p * M
        if F is not None:
            G = M @ F
            X = 2 * p * (G @ np.ascontiguousarray(_transpose(G)))
        else:
            X = 2 * p * (M @ Q @ np.ascontiguousarray(_transpose(M)))
    X, ok = _doubling(Ak, X, max_doublings)
    return X, ok & invertible


def _doubling(Ak: np.ndarray, X: np.ndarray, max_doublings: int) -> tuple:
    """X = sum_k Ad^k X0 Ad^kT by squaring: X <- X + Ak X Ak^T, Ak <- Ak^2.

    The discrete Lyapunov equation X = Ad X Ad^T + X0 for flat (b, n, n)
    stacks; returns (X, converged).
    """
    # ||Ak||^2 < eps makes the next increment Ak X Ak^T negligible against X.
    tol = np.finfo(float).eps

    def step(state: tuple) -> tuple:
        Ak, X = state
        # a contiguous copy of Ak^T: products with a transposed view are ~2x slower
        X = X + (Ak @ X) @ np.ascontiguousarray(_transpose(Ak))
        Ak = Ak @ Ak
        size = np.einsum("bij,bij->b", Ak, Ak)
        return (Ak, X), size < tol, ~np.isfinite(size)

    X, converged = _converge(step, (Ak, X), 1, max_doublings)
    X = (X + _transpose(X)) / 2
    converged &= np.isfinite(X).all(axis=(-1, -2))
    return X, converged


def solve_discrete_lyapunov(Ad, Q) -> np.ndarray:
    """Solve X = Ad X Ad^T + Q for a batch of Schur-stable Ad (|eigenvalues| < 1).

    The same doubling as the continuous solver, without the Cayley step;
    members that do not converge (Ad not Schur-stable) raise NotStableError.
    """
    Ad = _array("Ad", Ad, 2)
    Q = _array("Q", Q, 2)
    n = _square("Ad", Ad)
    _square("Q", Q, n)
    _symmetric("Q", Q)
    named, shape = _broadcast({"Ad": Ad, "Q": Q}, {"Ad": 2, "Q": 2})
    flat = lambda M: np.ascontiguousarray(M).reshape((-1, n, n))
    X, ok = _doubling(flat(named["Ad"]), flat(named["Q"]), max_doublings=64)
    if not ok.all():
        raise NotStableError(
            "Ad must be Schur-stable (every eigenvalue inside the unit circle) for a steady "
            f"state; the doubling did not converge{_at(~ok.reshape(shape))}"
        )
    return X.reshape(shape + (n, n))


def lyapunov_residual(A, X, Q) -> np.ndarray:
    """Relative residual ||A X + X A^T + Q|| / (2 ||A|| ||X|| + ||Q||), Frobenius norms, per member.

    A, X, Q of shape (*S, n, n), batch axes broadcasting; NaN where X is NaN
    (a failed member).
    """
    A, Q = _array("A", A, 2), _array("Q", Q, 2)
    X = _array("X", X, 2, finite=False)
    n = _square("A", A)
    _square("X", X, n)
    _square("Q", Q, n)
    AX = A @ X
    R = AX + _transpose(AX) + Q
    return _fro(R) / np.maximum(2 * _fro(A) * _fro(X) + _fro(Q), np.finfo(float).tiny)


def _unstable(A: np.ndarray) -> np.ndarray:
    """True where A has an eigenvalue with real part >= 0 (LAPACK balances first)."""
    return np.linalg.eigvals(A).real.max(axis=-1) >= 0


def solve_lyapunov(A, Q, *, check: bool = True, errors: str = "raise", return_outcome: bool = False,
                   workers: int | None = None):
    """Solve A X + X A^T + Q = 0 for a batch of Hurwitz matrices A.

    Parameters
    ----------
    A : array_like, shape (*S, n, n)
        Hurwitz (all eigenvalues in the open left half-plane).
    Q : array_like, shape (*S, n, n)
        Symmetric; batch axes broadcast against A's.
    check : bool
        Check that Q is symmetric (shapes and finiteness are always checked).
    errors : {"raise", "nan"}
        ``"raise"``: a member without a solution (A not Hurwitz, non-finite
        or non-symmetric data) raises, naming the batch indices.  ``"nan"``:
        those members are NaN, the others are solved, and one
        :class:`~avabsorber.numerics.outcome.BatchMemberWarning` is issued.
    return_outcome : bool
        Also return the :class:`~avabsorber.numerics.outcome.BatchOutcome`.
    workers : int, optional
        Processes, the caller included, as in ``scipy.fft`` (negative: back
        from the number of cores).  By default one: for the small matrices
        of vehicle models a process costs more than it saves.  The results
        are the same for any number of workers.

    Returns
    -------
    X : ndarray, shape (*S, n, n)
    outcome : BatchOutcome
        Only with ``return_outcome``.

    Raises
    ------
    NotStableError
        Naming the batch indices where A is not Hurwitz.
    """
    errors = _check_errors(errors)
    check, return_outcome = _flag("check", check), _flag("return_outcome", return_outcome)
    workers = _check_workers(workers)
    A = _array("A", A, 2, finite=False)
    Q = _array("Q", Q, 2, finite=False)
    n = _square("A", A)
    _square("Q", Q, n)
    named, shape = _broadcast({"A": A, "Q": Q}, {"A": 2, "Q": 2})
    X, verdicts = _run(_LYAPUNOV, (named["A"], named["Q"]), shape, check, workers)
    outcome = verdicts.finish("solve_lyapunov", errors)
    return (X, outcome) if return_outcome else X


# Per-member failures, in the order errors="raise" reports them (codes are 1-based positions).
_UNSOLVED = ("the Lyapunov equation could not be solved: A is Hurwitz, but both the doubling and "
             "SciPy's Bartels-Stewart method failed{at}")
_LYAPUNOV = (("A must be finite; it has NaN or inf{at}", ValueError), ("Q must be finite; it has NaN or inf{at}", ValueError),
             ("Q must be symmetric{at}", ValueError), (_NOT_HURWITZ, NotStableError), (_UNSOLVED, ValueError))
_COVARIANCE = (("A must be finite; it has NaN or inf{at}", ValueError),
               ("B must be finite; it has NaN or inf{at}", ValueError),
               ("W must be finite; it has NaN or inf{at}", ValueError), ("W must be symmetric{at}", ValueError),
               ("W must be positive semidefinite (a noise intensity){at}", ValueError), (_NOT_HURWITZ, NotStableError),
               (_UNSOLVED, ValueError))


def _lyapunov_chunk(A, Q, check: bool) -> tuple:
    """One block of :func:`solve_lyapunov`: (X, code) with codes of ``_LYAPUNOV`` (0: solved)."""
    A, Q = np.ascontiguousarray(A), np.ascontiguousarray(Q)
    code = np.zeros(A.shape[0], dtype=np.int8)
    code[_nonfinite(A, 2)] = 1
    code[(code == 0) & _nonfinite(Q, 2)] = 2
    if check:
        code[(code == 0) & _asymmetric(Q)] = 3
    return _solve_members(A, code, 4, Q=Q), code


def _covariance_chunk(A, B, W) -> tuple:
    """One block of :func:`state_covariance`: (X, code) with codes of ``_COVARIANCE`` (0: solved)."""
    if B.shape[-1] == 0:
        # no noise input: B W B^T = 0 and X = 0, found (with A's stability checked) as for one silent input
        B, W = np.zeros(B.shape[:-1] + (1,)), np.zeros(W.shape[:-2] + (1, 1))
    A, B, W = np.ascontiguousarray(A), np.ascontiguousarray(B), np.ascontiguousarray(W)
    code = np.zeros(A.shape[0], dtype=np.int8)
    for k, M in enumerate((A, B, W)):
        code[(code == 0) & _nonfinite(M, 2)] = k + 1
    code[(code == 0) & _asymmetric(W)] = 4
    Wf = np.where(np.isfinite(W), W, 0.0)
    if W.shape[-1] == 1:  # one noise input: W is its own eigenvalue (no LAPACK call per member)
        vals = Wf[..., 0]
    else:
        vals, vecs = np.linalg.eigh(Wf)
    scale = np.abs(vals).max(axis=-1, initial=0.0)
    code[(code == 0) & (vals.min(axis=-1, initial=0.0) < -1e-12 * scale)] = 5
    # Factor B W B^T = F F^T so the solver starts from a low-rank term.
    root = np.sqrt(np.maximum(vals, 0.0))[..., None, :]
    F = B * root if W.shape[-1] == 1 else B @ (vecs * root)
    return _solve_members(A, code, 6, F=F), code


def _solve_members(A, code, unstable_code: int, Q=None, F=None) -> np.ndarray:
    """Solve the members with code 0 (flat block); diagnose those that fail (code set in place); NaN there."""
    X = np.full(A.shape, np.nan)
    todo = np.flatnonzero(code == 0)
    if todo.size == 0:
        return X
    As = A[todo]
    Qs, Fs = (None if M is None else M[todo] for M in (Q, F))
    Xs, ok = _smith(As, Q=Qs, F=Fs)
    axis = _on_the_axis(As, Xs, Qs, Fs, ok)
    ok &= ~axis
    if not ok.all():
        bad = np.flatnonzero(~ok)
        unstable = axis[bad] | _unstable(As[bad])
        code[todo[bad[unstable]]] = unstable_code
        # Stable but slow to converge (eigenvalues spread over many decades): solve directly.
        for i in bad[~unstable]:
            Qi = Qs[i] if Qs is not None else Fs[i] @ Fs[i].T
            Xs[i], solved = _bartels_stewart(As[i], Qi)
            if not solved:  # the code after "not Hurwitz": the equation could not be solved
                code[todo[i]] = unstable_code + 1
                Xs[i] = np.nan
        Xs[bad[unstable]] = np.nan
    X[todo] = Xs
    return X


def _on_the_axis(A, X, Q, F, ok) -> np.ndarray:
    """Members whose doubling converged although an eigenvalue of A lies on the imaginary axis to rounding.

    An undamped mode (a passive design without dampers) computes as Re(lambda) ~ -1e-16 |lambda|: the
    doubling then converges to a finite but meaningless X of size ~ ||Q|| / |Re lambda|.  Only members
    whose X is that large against ||Q|| / ||A|| are examined (a cheap first filter), then the
    eigenvalues of A balanced by a diagonal similarity (free of the states' units) decide: a real part
    within 64 n eps ||A_b|| of the axis is rounding, and the member has no steady state.
    """
    out = np.zeros(A.shape[0], dtype=bool)
    fro = lambda M: np.sqrt(np.einsum("bij,bij->b", M, M))
    size_Q = fro(Q) if Q is not None else np.einsum("bij,bij->b", F, F)
    ratio = fro(X) * fro(A) / np.maximum(size_Q, np.finfo(float).tiny)
    suspect = np.flatnonzero(ok & np.isfinite(ratio) & (ratio > 1e8))
    if suspect.size:
        from scipy.linalg import matrix_balance  # only for the few members that need it

        n = A.shape[-1]
        for i in suspect:
            Ab, _ = matrix_balance(A[i], permute=False)
            margin = -np.linalg.eigvals(Ab).real.max()
            out[i] = margin <= 64 * n * np.finfo(float).eps * np.abs(Ab).sum(axis=0).max()
    return out


def _run(kinds: tuple, arrays: tuple, shape: tuple, option, workers) -> tuple:
    """A batch block by block (``_parallel._map_chunks``); returns (X, verdicts)."""
    b, n = int(np.prod(shape)), arrays[0].shape[-1]
    X, code = np.empty((b, n, n)), np.empty(b, dtype=np.int8)
    task = _lyapunov_chunk if kinds is _LYAPUNOV else _covariance_chunk

    def inputs(part: slice) -> tuple:
        return tuple(_block(M, shape, part) for M in arrays) + ((option,) if kinds is _LYAPUNOV else ())

    def write(part: slice, out: tuple) -> None:
        X[part], code[part] = out

    # By default the caller alone: at about 6 us per 6 x 6 covariance a worker process costs more in
    # pickling than it saves (measured 0.8x at 10^4 on 2 cores); an explicit count is honoured.
    _map_chunks(task, inputs, write, b, 1 if workers is None else workers)
    verdicts = _Verdicts(shape)
    code = code.reshape(shape)
    for k in np.unique(code[code > 0]):
        template, error = kinds[k - 1]
        verdicts.add(code == k, error, template)
    return X.reshape(shape + (n, n)), verdicts


def state_covariance(A, B, W=1.0, *, errors: str = "raise", return_outcome: bool = False,
                     workers: int | None = None):
    """Steady-state covariance X of x' = A x + B d, d white with intensity W.

    Solves A X + X A^T + B W B^T = 0 (MATLAB ``lyap``/``covar`` sign), in
    coordinates where A is balanced (``_smith``), block by block.

    Parameters
    ----------
    A : array_like, shape (*S, n, n)
        Hurwitz state matrix.
    B : array_like, shape (*S, n, q)
        Noise input matrix.
    W : float, array_like of shape (*S,), or IntensityMatrix of shape (*S, q, q)
        Two-sided intensity of the white noise, E[d(t) d(s)^T] = W delta(t - s),
        read by the runtime's one rule (:mod:`avabsorber.numerics.intensity`):
        a number or a plain array is a scalar intensity per batch member
        (times the identity on the q noises; nonnegative), a matrix is
        passed as ``intensity_matrix(M)`` (symmetric positive semidefinite).
        With q > 1 a plain W whose last two axes are q x q, axes that the
        batch of A and B does not have, is refused as ambiguous.
    errors : {"raise", "nan"}
        As in :func:`solve_lyapunov`: raise naming the failing batch indices,
        or NaN for those members with one warning.
    return_outcome : bool
        Also return the :class:`~avabsorber.numerics.outcome.BatchOutcome`.
    workers : int, optional
        As in :func:`solve_lyapunov`.

    Returns
    -------
    X : ndarray, shape (*S, n, n)
    outcome : BatchOutcome
        Only with ``return_outcome``.
    """
    errors = _check_errors(errors)
    return_outcome = _flag("return_outcome", return_outcome)
    workers = _check_workers(workers)
    A = _array("A", A, 2, finite=False)
    n = _square("A", A)
    B = _input_matrix("B", B, n, "q", finite=False)
    # NaN, inf and negative members pass the reading: the chunks judge them member by member (errors="nan")
    Wm = _read_intensity(W, B.shape[-1], _batch(A, B), per_member=True)
    named, shape = _broadcast({"A": A, "B": B, "W": Wm}, {"A": 2, "B": 2, "W": 2})
    X, verdicts = _run(_COVARIANCE, (named["A"], named["B"], named["W"]), shape, None, workers)
    outcome = verdicts.finish("state_covariance", errors)
    return (X, outcome) if return_outcome else X

