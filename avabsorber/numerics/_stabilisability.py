"""Why a CARE member has no (accurate) stabilising solution: the diagnosis.

Run only on members the solvers failed on, in the balanced coordinates of
:mod:`._balance` (so the verdicts do not depend on the units of states,
inputs or cost).  In order:

1. the cost scale is out of range: the cheap-control ratio
   rho = ||G|| ||H|| / ||A||^2 (G = B R^-1 B^T, H = Q - N R^-1 N^T) exceeds
   1/eps^2, so the slow closed-loop modes (of size ||A||) are below the
   rounding of the fast ones (of size sqrt(||G|| ||H||)): R is numerically
   zero relative to the state cost;
2. R is numerically singular: its condition number (with a unit diagonal)
   exceeds 1/eps;
3. a stabilising solution was found but not to the tolerance (its
   residual is finite): the problem is ill-conditioned, unless its
   Hamiltonian has an eigenvalue within rounding of the imaginary axis (5.);
4. (A, B) is not stabilisable: PBH, rank [A - lambda I, B] < n at an
   eigenvalue with Re lambda >= 0, decided by the smallest singular value
   against 1e-9 times the largest;
5. the Hamiltonian has eigenvalues on the imaginary axis, relative to
   their own size or indistinguishable from zero, or within rounding of it
   (:func:`._axis._within_rounding`: for an LQR cost, a mode on the
   imaginary axis that the cost does not see, or sees only through
   rounding errors);
6. otherwise no stabilising solution was found ("none").
"""

from __future__ import annotations

import numpy as np

from ._axis import _within_rounding
from ._checks import _fro

__all__: list = []

_EPS = np.finfo(float).eps


def _stabilisable(A: np.ndarray, B: np.ndarray, rtol: float = 1e-9) -> np.ndarray:
    """PBH test: rank [A - lambda I, B] = n at every eigenvalue with Re >= 0.

    Decided on the given (balanced) coordinates by the smallest singular value
    of [(A - lambda I) / a, B / b] against ``rtol`` times the largest, with a
    the size of A (Frobenius norm, or |lambda| if larger) and b_k the norm of
    input column k.  Dividing the blocks by their own sizes keeps the rank and
    makes the decision the same when A is measured in other time units or an
    input in other units (A -> s A, B -> B S): unscaled, A = 1e20 A0 with B of
    order one had every singular value of the B block below 1e-9 of the
    largest and was called "not stabilisable".
    """
    n = A.shape[-1]
    lam = np.linalg.eigvals(A)
    ok = np.ones(A.shape[:-2], dtype=bool)
    size = _fro(A)
    cols = np.linalg.norm(B, axis=-2)
    Bs = B / np.where(cols > 0, cols, 1.0)[..., None, :]
    for j in range(n):
        # relative to the mode's own size: a stiff fast mode must not make slow stable ones "marginal"
        unstable = lam[..., j].real >= -1e-12 * np.abs(lam[..., j])
        if not unstable.any():
            continue
        mu = lam[unstable, j]
        a = np.maximum(np.maximum(size[unstable], np.abs(mu)), np.finfo(float).tiny)[:, None, None]
        M = np.concatenate(
            [(A[unstable].astype(complex) - mu[:, None, None] * np.eye(n)) / a,
             Bs[unstable].astype(complex)], axis=-1)
        s = np.linalg.svd(M, compute_uv=False)
        rank_ok = s[..., -1] > rtol * s[..., 0]
        sub = ok[unstable]
        ok[unstable] = sub & rank_ok
    return ok


def _cheap_control_ratio(A, G, H) -> np.ndarray:
    with np.errstate(all="ignore"):
        return _fro(G) * _fro(H) / np.maximum(_fro(A), np.finfo(float).tiny) ** 2


def _imaginary_axis(A, G, H) -> np.ndarray:
    """True where the Hamiltonian [[A, -G], [-H, -A^T]] has an eigenvalue on the imaginary axis.

    |Re lambda| <= 1e-8 |lambda| (relative to the eigenvalue's own size, so
    that stiff fast modes do not put the slow ones "on the axis"), or
    |lambda| within rounding of zero (1e3 eps ||Ham||).
    """
    Ham = np.block([[A, -G], [-H, -np.swapaxes(A, -1, -2)]])
    lam = np.linalg.eigvals(Ham)
    zero = 1e3 * _EPS * np.abs(Ham).max(axis=(-1, -2))[..., None]
    return ((np.abs(lam.real) <= 1e-8 * np.abs(lam)) | (np.abs(lam) <= zero)).any(axis=-1)


def _diagnose(A, B, Q, R, N, Ah, G, H, res) -> list:
    """One (category, detail) per failed member (flat, balanced stacks; ``res`` their residuals).

    Categories: "scale", "R", "accuracy", "stabilisable", "axis", "none".
    """
    return [_diagnose_one(A[i], B[i], Q[i], R[i], N[i], Ah[i], G[i], H[i], res[i]) for i in range(A.shape[0])]


def _diagnose_one(A, B, Q, R, N, Ah, G, H, res) -> tuple:
    finite = np.isfinite(G).all() and np.isfinite(H).all() and np.isfinite(Ah).all()
    rho = _cheap_control_ratio(Ah, G, H) if finite else np.inf
    if not np.isfinite(rho) or rho > 1 / _EPS**2:
        return "scale", rho
    w = np.linalg.eigvalsh(R)
    cond = w.max() / w.min() if w.min() > 0 else np.inf
    if cond > 1 / _EPS:
        return "R", cond
    rounding = _within_rounding(A[None], B[None], Q[None], R[None], N[None])[0]
    if np.isfinite(res):  # a stabilising solution, short of the tolerance, unless rounding decides stability
        return ("axis", None) if rounding else ("accuracy", res)
    if not _stabilisable(A[None], B[None])[0]:
        return "stabilisable", None
    if rounding or _imaginary_axis(Ah[None], G[None], H[None])[0]:
        return "axis", None
    return "none", None
