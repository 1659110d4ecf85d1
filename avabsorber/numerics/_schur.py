"""The small-batch CARE path: the ordered real Schur form of the balanced Hamiltonian (Laub 1979).

For a few members the doubling of :mod:`._sda` is all Python overhead (about
25 numpy calls per doubling step), while one LAPACK Schur factorisation of
the 2n x 2n Hamiltonian costs about 25 us.  With the cross term removed
(Ah = A - B R^-1 N^T, G = B R^-1 B^T, H = Q - N R^-1 N^T, eq. 15)

    Ham = [[Ah, -G], [-H, -Ah^T]],   Ham U = U T,

where the real Schur form T is ordered so that its leading n x n block holds
the n eigenvalues with negative real part; the stable invariant subspace is
spanned by [U11; U21] and the stabilising solution is P = U21 U11^-1.

The factorisation runs in balanced coordinates: D = sqrt(s1 / s2) from the
scale-only balancing s = (s1, s2) of |Ham| (diagonal ignored; LAPACK's
``gebal``, powers of two), the symplectic scaling of :mod:`._balance`, so the
Hamiltonian is T^-1 Ham T with T = diag(D, D^-1) and Ps = D P D.  Nothing
here decides whether a member is solved: the caller measures the residual,
certifies the closed loop (:func:`._refine._cayley_certified`) and judges
its stable spectrum (:func:`._axis._slow`), and sends every member it cannot
accept to the batched path.
"""

from __future__ import annotations

import functools

import numpy as np

__all__: list = []


@functools.lru_cache(maxsize=1)
def _lapack() -> tuple:
    """(gees, trsen, gebal, gesv) for float64, fetched on first use: importing scipy.linalg costs
    about 0.2 s, which ``import avabsorber`` must not pay."""
    from scipy.linalg import lapack

    return lapack.get_lapack_funcs(("gees", "trsen", "gebal", "gesv"), (np.zeros(1),))


def _no_sort(re: float, im: float) -> int:  # gees needs a callback even when it does not sort
    return 0


def _schur_care(Ah: np.ndarray, G: np.ndarray, H: np.ndarray) -> tuple:
    """(P, d, g, ok, lam) for flat (b, n, n) stacks of the cross-term-free problem, member by member.

    ``P`` is in the given coordinates, ``d`` (shape (b, n)) the balancing D of
    each member, ``g`` the geometric mean of the moduli of the n stable
    eigenvalues (those of the closed loop: the Cayley shift of its
    certificate), ``ok`` False where the Schur form does not split into n
    stable and n unstable eigenvalues or U11 is singular (P is NaN there),
    ``lam`` (shape (b, n), complex) the stable eigenvalues (NaN where not ok).
    """
    b, n = Ah.shape[0], Ah.shape[-1]
    Ham = np.empty((b, 2 * n, 2 * n))
    Ham[:, :n, :n] = Ah
    np.negative(G, out=Ham[:, :n, n:])
    np.negative(H, out=Ham[:, n:, :n])
    np.negative(np.swapaxes(Ah, -1, -2), out=Ham[:, n:, n:])
    M = np.abs(Ham)
    M.reshape(b, -1)[:, :: 2 * n + 1] = 0.0  # the balancing ignores the diagonal
    P = np.full((b, n, n), np.nan)
    d = np.ones((b, n))
    logs = np.zeros(b)
    ok = np.zeros(b, dtype=bool)
    lam = np.full((b, n), np.nan, dtype=complex)
    finite = np.isfinite(M.sum(axis=(-1, -2)))  # overflow in G or H: left to the batched path
    for i in range(b):
        if finite[i]:
            P[i], d[i], logs[i], ok[i], lam[i] = _one(Ham[i], M[i], n)
    return P, d, np.exp(logs), ok, lam


def _one(Ham: np.ndarray, M: np.ndarray, n: int) -> tuple:
    """(P, d, mean log |stable eigenvalue|, ok, stable eigenvalues) of one member (see :func:`_schur_care`)."""
    _GEES, _TRSEN, _GEBAL, _GESV = _lapack()
    log = np.log2(_GEBAL(M, scale=1, permute=0)[3])
    d = np.exp2(np.round((log[:n] - log[n:]) * 0.5))
    t = np.concatenate((1.0 / d, d))
    # T^-1 Ham T with T = diag(D, D^-1), factorised in place
    T, _, wr, wi, U, _, info = _GEES(_no_sort, Ham * np.divide.outer(t, t), sort_t=0, overwrite_a=1)
    select = wr < 0
    if info != 0 or np.count_nonzero(select) != n:
        return np.nan, d, 0.0, False, np.nan
    if not select[:n].all():  # reorder: the stable eigenvalues first
        T, U, wr, wi, _, _, _, info = _TRSEN(select.astype(np.int32), T, U, job="N", overwrite_t=1,
                                             overwrite_q=1)
        if info != 0:
            return np.nan, d, 0.0, False, np.nan
    # P = U21 U11^-1, as the solution X of U11^T X = U21^T (X = P^T = P)
    _, _, X, info = _GESV(U[:n, :n].T, U[n:, :n].T, overwrite_a=1, overwrite_b=1)
    if info != 0:
        return np.nan, d, 0.0, False, np.nan
    Ps = (X + X.T) * 0.5
    stable = wr[:n] + 1j * wi[:n]
    return Ps / np.multiply.outer(d, d), d, np.add.reduce(np.log(np.abs(stable))) / n, True, stable
