"""Zero-order-hold discretisation of batched linear systems.

Over a step dt with the input held constant,

    x[k+1] = Phi x[k] + Gamma d[k],   [Phi Gamma; 0 I] = expm([A B; 0 0] dt),

and the steady covariance of that recursion under samples of variance W/dt
solves the discrete Lyapunov equation X = Phi X Phi^T + Gamma (W/dt) Gamma^T.
"""

from __future__ import annotations

import numpy as np

from ._checks import _array, _batch, _broadcast, _input_matrix, _real_option, _square, _transpose
from .intensity import _read_intensity
from .lyapunov import solve_discrete_lyapunov

__all__ = ["discretize", "foh_discretize", "discrete_covariance"]


def _checked(A, B, dt) -> tuple:
    """A (*S, n, n), B (*S, n, q) and the step dt, checked and broadcast: (A, B, dt, S)."""
    A = _array("A", A, 2)
    n = _square("A", A)
    B = _input_matrix("B", B, n, "q")
    dt = _real_option("dt", dt)
    named, shape = _broadcast({"A": A, "B": B}, {"A": 2, "B": 2})
    return named["A"], named["B"], dt, shape


def discretize(A, B, dt: float) -> tuple:
    """Zero-order-hold discretisation (Phi, Gamma) of x' = A x + B d, batched."""
    A, B, dt, shape = _checked(A, B, dt)
    n, q = B.shape[-2:]
    M = np.zeros(shape + (n + q, n + q))
    M[..., :n, :n] = A * dt
    M[..., :n, n:] = B * dt
    from scipy.linalg import expm  # scipy.linalg costs 0.15 s to import: only when used

    E = expm(M)
    return E[..., :n, :n], E[..., :n, n:]


def discrete_covariance(Phi, Gamma, W, dt) -> np.ndarray:
    """Steady covariance of x[k+1] = Phi x[k] + Gamma d[k], var d[k] = W/dt, batched.

    Solves X = Phi X Phi^T + Gamma (W/dt) Gamma^T.

    Parameters
    ----------
    Phi : array_like, shape (*S, n, n)
        Schur-stable (|eigenvalues| < 1).
    Gamma : array_like, shape (*S, n, q)
    W : float, array_like of shape (*S,), or IntensityMatrix of shape (*S, q, q)
        Two-sided intensity of the q white noises, read by the runtime's one
        rule (:mod:`avabsorber.numerics.intensity`): a number or a plain array
        is a nonnegative scalar intensity per batch member, the same for all
        q noises; a matrix is passed as ``intensity_matrix(M)``.  With q > 1
        a plain W whose last two axes are q x q (axes the batch of Phi and
        Gamma does not have) is refused as ambiguous.
    dt : float
        The step (positive).

    Returns
    -------
    ndarray, shape (*S, n, n)
    """
    Phi = _array("Phi", Phi, 2)
    n = _square("Phi", Phi)
    Gamma = _input_matrix("Gamma", Gamma, n, "q", of="Phi")
    Wm = _read_intensity(W, Gamma.shape[-1], _batch(Phi, Gamma))
    dt = _real_option("dt", dt)
    return solve_discrete_lyapunov(Phi, Gamma @ (Wm / dt) @ _transpose(Gamma))


def foh_discretize(A, B, dt: float) -> tuple:
    """First-order-hold discretisation (Phi, Gamma1, Gamma2) of x' = A x + B d, batched.

    expm([[A dt, B dt, 0], [0, 0, I], [0, 0, 0]]) = [[Phi, Gamma1, Gamma2], [0, I, I], [0, 0, I]];
    with d linear over the step, x[k+1] = Phi x[k] + (Gamma1 - Gamma2) d[k] + Gamma2 d[k+1].
    """
    from scipy.linalg import expm

    A, B, dt, shape = _checked(A, B, dt)
    n, q = B.shape[-2:]
    M = np.zeros(shape + (n + 2 * q, n + 2 * q))
    M[..., :n, :n] = A * dt
    M[..., :n, n:n + q] = B * dt
    M[..., n:n + q, n + q:] = np.eye(q)
    E = expm(M)
    return E[..., :n, :n], E[..., :n, n:n + q], E[..., :n, n + q:]
