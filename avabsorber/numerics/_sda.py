"""The structure-preserving doubling algorithm (SDA) for stacks of small CAREs.

Chu, Fan and Lin (2005), on the Cayley transform of the Hamiltonian of

    A^T P + P A - P G P + H = 0     (G = B R^-1 B^T, cross term removed)

with a shift gamma > 0:

    A_g = A - gamma I,  W = A_g + G A_g^-T H,
    E0 = I + 2 gamma W^-1,  G0 = 2 gamma A_g^-1 G W^-T,  H0 = 2 gamma W^-T H A_g^-1,
    E' = E (I + G H)^-1 E,  G' = G + E (I + G H)^-1 G E^T,  H' = H + E^T H (I + G H)^-1 E,

and H_k -> P quadratically.  E_k -> 0 certifies that the closed loop is stable
(E_k is the 2^k-th power of the Cayley transform of A - G P).  A member whose
shift or (I + G H) is singular, or that does not converge, is retried alone
with other shifts (only those members: one bad member does not cost its block).
"""

from __future__ import annotations

import numpy as np

from ._checks import _eigen_scale, _transpose
from ._iterate import _converge, _inv, _run_blocks

__all__: list = []

# Shifts tried in turn, as multiples of the geometric mean of |eig(A)|, for members that failed.
_FACTORS = (1.0, 1.618, 0.618, 4.0, 0.25)


def _sda(A, G, H, max_iter: int = 60, tol: float = 1e-15) -> tuple:
    """SDA on flat (b, n, n) arrays; returns (P, converged)."""
    P = np.full_like(A, np.nan)
    ok = np.zeros(A.shape[0], dtype=bool)

    def kernel(part: slice) -> None:
        P[part], ok[part] = _sda_block(A[part], G[part], H[part], max_iter, tol)

    _run_blocks(kernel, A.shape[0])
    for factor in _FACTORS[1:]:
        retry = np.flatnonzero(~ok)
        if retry.size == 0:
            break
        P[retry], ok[retry] = _sda_block(A[retry], G[retry], H[retry], max_iter, tol, factor)
    return P, ok


def _sda_block(A, G, H, max_iter, tol, factor: float = 1.0) -> tuple:
    n = A.shape[-1]
    eye = np.eye(n)
    gamma = factor * _eigen_scale(A)[:, None, None]
    with np.errstate(all="ignore"):
        Ag = A - gamma * eye
        Agi, ok1 = _inv(Ag)
        W = Ag + G @ _transpose(Agi) @ H
        Wi, ok2 = _inv(W)
        E = eye + 2 * gamma * Wi
        Gk = 2 * gamma * (Agi @ G @ _transpose(Wi))
        Hk = 2 * gamma * (_transpose(Wi) @ H @ Agi)
        Gk = (Gk + _transpose(Gk)) / 2
        Hk = (Hk + _transpose(Hk)) / 2
    start = ok1 & ok2
    Gk[~start] = np.nan  # members with a singular shift leave at the first step

    def step(state: tuple) -> tuple:
        E, Gk, Hk = state
        # (I + G H)^-1 by an explicit inverse: for stacks of small matrices
        # LAPACK's inverse plus two products is about 3x cheaper than solve.
        Ti, invertible = _inv(eye + Gk @ Hk)
        TE = Ti @ E
        ET = np.ascontiguousarray(_transpose(E))
        dH = ET @ (Hk @ TE)
        Gk = Gk + (E @ (Ti @ Gk)) @ ET
        Hk = Hk + dH
        E = E @ TE
        change = np.einsum("bij,bij->b", dH, dH)
        size = np.einsum("bij,bij->b", Hk, Hk)
        # H_k settling gives P; E_k -> 0 (a stable closed loop) says it will not move again.  The
        # convergence is quadratic: once this step's increment is below sqrt(tol) and ||E_(k+1)||^2
        # below tol, the next increment (of size ||E_(k+1)||^2) is below tol, and is not computed.
        done = (change <= tol * size) & (np.einsum("bij,bij->b", E, E) < tol) & invertible
        return (E, Gk, Hk), done, ~np.isfinite(change) | ~invertible

    P, converged = _converge(step, (E, Gk, Hk), 2, max_iter)
    P = (P + _transpose(P)) / 2
    converged &= np.isfinite(P).all(axis=(-1, -2))
    return P, converged
