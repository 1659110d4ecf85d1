"""Units-free coordinates: the one home of the runtime's diagonal scalings.

- :func:`_osborne`: a balancing similarity D^-1 A D (powers of two), for the
  Lyapunov solver and for naming the states of a mode (Kalman);
- :func:`_equilibrate`: a two-sided equilibration D1 A D2 (Ruiz), for a rank
  verdict free of the units of states and time (static equilibrium);
- the Riccati problem's scalings below (:func:`_input_scaling`,
  :func:`_state_scaling`, :func:`_scale`, :func:`_unscale_P`).

For the Riccati problem:

A user may give states, inputs and the cost in any units: x -> T x, u -> S u
and J -> c J with diagonal T and S change A, B, Q, R, N (and P -> T^-T P T^-1 / ...)
but not the problem.  Every decision of the solver (convergence, residual
tolerance, rank) is taken in coordinates that undo such scalings:

- inputs: u = E us with E = diag(2^round(-log2(R_kk) / 2)), so Rs = E R E has a
  unit diagonal (Cholesky and solves with Rs are then insensitive to the
  input units, van der Sluis);
- states and cost: x = D xs with D diagonal, chosen by Osborne's balancing of
  the Hamiltonian [[A, G], [H, A^T]] (absolute values, diagonal ignored) and
  made symplectic as in SciPy's ``solve_continuous_are`` (after Benner 1997):
  D = sqrt(s1 / s2) from the balancing factors s1 (first n rows) and s2
  (balanced = S^-1 Ham S, S = diag(s1, s2)): in the scaled coordinates the
  Hamiltonian is T^-1 Ham T with T = diag(D, D^-1), so D stands for s1 and
  D^-1 for s2, and their geometric mean is sqrt(s1 / s2).  A uniform D is a
  change of cost scale, so the cost units are covered too.

Powers of two make the scaling exact in floating point.  In the scaled
coordinates As = D^-1 A D, Bs = D^-1 B E, Qs = D Q D, Rs = E R E, Ns = D N E
and Ps = D P D.
"""

from __future__ import annotations

import numpy as np

__all__: list = []


def _pow2(x: np.ndarray) -> np.ndarray:
    """Nearest power of two (1 where x is 0, inf or NaN)."""
    with np.errstate(all="ignore"):
        e = np.round(np.log2(x))
    return np.exp2(np.where(np.isfinite(e), e, 0.0))


def _input_scaling(R: np.ndarray) -> np.ndarray:
    """E (as a vector, shape (b, m)) giving E R E a diagonal within [1/2, 2]."""
    diag = np.diagonal(R, axis1=-2, axis2=-1)
    with np.errstate(all="ignore"):
        return _pow2(1.0 / np.sqrt(np.abs(diag)))


def _state_scaling(A: np.ndarray, G: np.ndarray, H: np.ndarray, sweeps: int = 6) -> np.ndarray:
    """D (as a vector, shape (b, n)): symplectic Osborne balancing of the Hamiltonian."""
    b, n = A.shape[0], A.shape[-1]
    M = np.empty((b, 2 * n, 2 * n))
    M[:, :n, :n] = np.abs(A)
    M[:, :n, n:] = np.abs(G)
    M[:, n:, :n] = np.abs(H)
    M[:, n:, n:] = np.abs(np.swapaxes(A, -1, -2))
    idx = np.arange(2 * n)
    M[:, idx, idx] = 0.0
    logs = np.zeros((b, 2 * n))
    for _ in range(sweeps):
        moved = False
        for i in range(2 * n):
            col = M[:, :, i].sum(axis=1)
            row = M[:, i, :].sum(axis=1)
            with np.errstate(all="ignore"):
                f = _pow2(np.sqrt(row / col))
            f = np.where((row > 0) & (col > 0), f, 1.0)
            if (f != 1.0).any():
                moved = True
                M[:, :, i] *= f[:, None]
                M[:, i, :] /= f[:, None]
                logs[:, i] += np.log2(f)
        if not moved:
            break
    return np.exp2(np.round((logs[:, :n] - logs[:, n:]) / 2))


def _scale(A, B, Q, R, N, d, e) -> tuple:
    """The problem in the scaled coordinates x = D xs, u = E us."""
    return (A * d[:, None, :] / d[:, :, None],
            B * e[:, None, :] / d[:, :, None],
            Q * d[:, :, None] * d[:, None, :],
            R * e[:, :, None] * e[:, None, :],
            N * d[:, :, None] * e[:, None, :])


def _unscale_P(Ps: np.ndarray, d: np.ndarray) -> np.ndarray:
    """P = D^-1 Ps D^-1."""
    return Ps / (d[:, :, None] * d[:, None, :])


def _osborne(A: np.ndarray, sweeps: int = 12) -> np.ndarray:
    """d (shape (b, n)) balancing A: D^-1 A D with D = diag(d), powers of two (Osborne 1960).

    Parlett and Reinsch's variant, as LAPACK's ``gebal`` without permutations:
    sweep over the states, scaling state i by the power of two nearest to
    sqrt(r_i / c_i) (r_i, c_i: off-diagonal absolute row and column sums of
    the current matrix), until a sweep moves nothing.  A diagonal similarity
    does not change the problem; it makes rounding errors of the solvers
    small relative to every state's own scale, and since D^-1 (T A T^-1) D
    for diagonal T is balanced by the same rule, the result hardly depends
    on the units of the states.  The sweep runs on a batch-last copy (contiguous
    rows and columns of every member).
    """
    b, n = A.shape[0], A.shape[-1]
    M = np.abs(np.moveaxis(A, 0, -1))  # (n, n, b), a copy
    idx = np.arange(n)
    M[idx, idx] = 0.0
    logs = np.zeros((n, b), dtype=np.int32)
    with np.errstate(all="ignore"):
        for _ in range(sweeps):
            moved = False
            for i in range(n):
                # r / c = m 2^k with m in [1/2, 1): the power of two nearest sqrt(r / c) is 2^(k // 2), and
                # frexp gives k = 0 for 0, inf and NaN (an empty row or column, or NaN data: the state stays)
                f = np.frexp(M[i].sum(axis=0) / M[:, i].sum(axis=0))[1] >> 1
                if np.count_nonzero(f):
                    moved = True
                    logs[i] += f
                    e = np.ldexp(1.0, f)
                    M[:, i] *= e
                    M[i] /= e
            if not moved:
                break
    return np.ldexp(1.0, logs.T)


def _equilibrate(A: np.ndarray, sweeps: int = 8) -> np.ndarray:
    """D1 A D2 with diagonal D1, D2 taking every row and column towards unit max |entry| (Ruiz).

    Not a similarity: its condition number is that of A with the units of
    the states and of time removed, so a rank verdict taken on it does not
    depend on them.
    """
    S = A.copy()
    for _ in range(sweeps):
        S = S / np.sqrt(np.maximum(np.abs(S).max(axis=-1, keepdims=True), np.finfo(float).tiny))
        S = S / np.sqrt(np.maximum(np.abs(S).max(axis=-2, keepdims=True), np.finfo(float).tiny))
    return S
