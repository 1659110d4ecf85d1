"""Pade approximants of the wheelbase delay and the plant augmented by them.

Finite states, used inside the synthesis of a controller only (the preview LQR
and an LQG filter on delayed roads): each delayed column gets a (p, p) Pade
approximant of e^(-s tau) as p extra states (:func:`pade`, :func:`pade_augment`),
so the q track velocities drive an augmented plant of n + p * (number of
delayed columns) states.  The loops designed on it are evaluated with the
exact delay like every other (:mod:`avabsorber.vehicle.loop.delayed_covariance`).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from ...numerics._checks import _array, _at, _broadcast, _count, _input_matrix, _positive, _square
from ..measures.frequency import _frequencies
from ..roads.tracks import RoadTracks, _tracks

__all__ = ["MAX_ORDER", "pade", "pade_error", "pade_augment"]

MAX_ORDER = 16  # Pade orders above this gain nothing in double precision (its coefficients span 1e-30)


def _order(order) -> int:
    order = _count("order (of the Pade approximant)", order)
    if order > MAX_ORDER:
        raise ValueError(f"order (of the Pade approximant) must be at most {MAX_ORDER}; got {order}")
    return order


def _pade_coefficients(p: int) -> np.ndarray:
    """c_k = (2p - k)! p! / ((2p)! k! (p - k)!), k = 0 .. p: D(s) = sum c_k s^k for tau = 1."""
    f = math.factorial
    return np.array([f(2 * p - k) * f(p) / (f(2 * p) * f(k) * f(p - k)) for k in range(p + 1)])


def _section(poles: np.ndarray) -> tuple:
    """Balanced realisation of the all-pass (-1)^d prod (s + l) / (s - l) over d = 1 or 2 poles l (Re l < 0).

    One real pole -a: (a - s) / (a + s) = -1 + 2a / (s + a), i.e. A = -a,
    B = C = sqrt(2a), D = -1.  A complex pair -alpha +- j beta:
    1 - 4 alpha s / (s^2 + 2 alpha s + w0^2), realised in companion form and
    balanced by the square roots of its (2 x 2, well conditioned) Gramians.
    """
    from scipy.linalg import cholesky, solve_continuous_lyapunov, svd

    if poles.size == 1:
        a = -poles[0].real
        g = math.sqrt(2 * a)
        return np.array([[-a]]), np.array([[g]]), np.array([[g]]), np.array([[-1.0]])
    alpha, w0 = -poles[0].real, abs(poles[0])
    A = np.array([[0.0, 1.0], [-w0 ** 2, -2 * alpha]])
    B = np.array([[0.0], [1.0]])
    C = np.array([[0.0, -4 * alpha]])
    Lc = cholesky(solve_continuous_lyapunov(A, -B @ B.T), lower=True)
    Lo = cholesky(solve_continuous_lyapunov(A.T, -C.T @ C), lower=True)
    U, s, Vt = svd(Lo.T @ Lc)
    T, Ti = np.diag(s ** -0.5) @ U.T @ Lo.T, Lc @ Vt.T @ np.diag(s ** -0.5)
    return T @ A @ Ti, T @ B, C @ Ti, np.array([[1.0]])


@lru_cache(maxsize=None)
def _balanced_unit_pade(p: int) -> tuple:
    """A balanced realisation (A, B, C, D) of the (p, p) Pade approximant of e^(-s) (tau = 1).

    P(s) = N(s) / D(s) with N(s) = D(-s) is the all-pass
    (-1)^p prod_i (s + l_i) / (s - l_i) over the roots l_i of D: a cascade of
    first- and second-order all-pass sections, each balanced (its Gramians
    the identity).  A cascade of balanced all-pass systems is balanced (every
    Hankel singular value of an all-pass is 1), so the realisation is as well
    conditioned as it can be, at any order (the companion form's Gramians are
    not positive definite in double precision beyond p = 9).
    """
    roots = np.roots(_pade_coefficients(p)[::-1])
    real = np.sort(roots[np.abs(roots.imag) <= 1e-12 * np.abs(roots)].real)
    pairs = roots[roots.imag > 1e-12 * np.abs(roots)]
    pairs = pairs[np.argsort(pairs.real)]
    A, B, C, D = np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.eye(1)
    for poles in [np.array([x + 0j]) for x in real] + [np.array([z, z.conjugate()]) for z in pairs]:
        a, b, c, dd = _section(poles)
        k, j = A.shape[0], a.shape[0]
        # series connection: the section is driven by the output so far
        A = np.block([[A, np.zeros((k, j))], [b @ C, a]])
        B = np.vstack([B, b @ D])
        C = np.hstack([dd @ C, c])
        D = dd @ D
    out = (A, B, C, D)
    for M in out:
        M.setflags(write=False)
    return out


def pade(tau, order: int) -> tuple:
    """State-space realisation of the (p, p) Pade approximant of e^(-s tau), batched over tau.

    P(s) = N(s tau) / D(s tau),  D(x) = sum_{k=0}^p c_k x^k,  N(x) = D(-x),
    c_k = (2p - k)! p! / ((2p)! k! (p - k)!),

    an all-pass (|P(jw)| = 1) whose phase matches -w tau to order (w tau)^(2p+1).
    Realised as (A_1 / tau, B_1 / sqrt(tau), C_1 / sqrt(tau), D_1) from a
    balanced realisation of the tau = 1 approximant.

    Parameters
    ----------
    tau : float or array_like, shape S
        Delay [s], finite and positive.
    order : int
        p, from 1 to :data:`MAX_ORDER`.

    Returns
    -------
    A : ndarray, shape (*S, p, p)
    B : ndarray, shape (*S, p, 1)
    C : ndarray, shape (*S, 1, p)
    D : ndarray, shape (*S, 1, 1)
        (-1)^p.
    """
    p = _order(order)
    tau = _positive("tau (delay, s)", tau)
    A1, B1, C1, D1 = _balanced_unit_pade(p)
    t = tau[..., None, None]
    return A1 / t, B1 / np.sqrt(t), C1 / np.sqrt(t), np.broadcast_to(D1, tau.shape + (1, 1)).copy()


def pade_error(omega, tau, order: int) -> np.ndarray:
    """|P(jw) - e^(-j w tau)| of the (p, p) Pade approximant, evaluated from its polynomials.

    Both are of modulus one, so the error is 2 |sin(e/2)| with e the phase
    error: it never exceeds 2, and for small x = w tau it is
    (p!)^2 / ((2p)! (2p + 1)!) x^(2p+1) to leading order (the first term
    of e^(-x) that the approximant misses).

    Parameters
    ----------
    omega : array_like, shape (F,)
        Angular frequencies [rad/s], nonnegative.
    tau : float or array_like, shape S
        Delay [s], finite and positive.
    order : int
        p, from 1 to :data:`MAX_ORDER`.

    Returns
    -------
    ndarray, shape (*S, F)
    """
    p = _order(order)
    w = _frequencies(omega)
    tau = _positive("tau (delay, s)", tau)
    x = 1j * tau[..., None] * w
    c = _pade_coefficients(p)
    D = np.polyval(c[::-1], x)
    N = np.polyval(c[::-1], -x)
    return np.abs(N / D - np.exp(-x))


def pade_augment(A, B1, tracks: RoadTracks, order: int) -> tuple:
    """The system driven by the q track velocities, each delayed column through p Pade states.

    For column j on track k with tau_j > 0 (any member), states xi_j of the
    Pade realisation (A_p, B_p, C_p, D_p) of e^(-s tau_j):

        x'    = A x + sum_{j undelayed} b_j d_k + sum_{j delayed} b_j (C_p xi_j + D_p d_k),
        xi_j' = A_p xi_j + B_p d_k,

    so that A_aug = [[A, b_j C_p ...], [0, blkdiag(A_p)]] and B_aug (n + p r_d, q).

    Parameters
    ----------
    A : array_like, shape (*S, n, n)
    B1 : array_like, shape (*S, n, r)
    tracks : RoadTracks
        r columns; a delayed column must have a positive delay in every member
        (a zero delay needs no Pade states: give that column delay 0 throughout).
    order : int
        p, from 1 to :data:`MAX_ORDER`.

    Returns
    -------
    A_aug : ndarray, shape (*S', N, N)
    B_aug : ndarray, shape (*S', N, q)
        N = n + p * (number of delayed columns); S' broadcasts S and the
        delays' batch.
    """
    p = _order(order)
    A = _array("A", A, 2)
    n = _square("A", A)
    B1 = _input_matrix("B1", B1, n, "r")
    tracks = _tracks(tracks, B1.shape[-1])
    named, shape = _broadcast({"A": A, "B1": B1, "delay": tracks.delay}, {"A": 2, "B1": 2, "delay": 1})
    A, B1, delay = named["A"], named["B1"], named["delay"]
    delayed = tracks.delayed_columns()
    for j in delayed:
        zero = delay[..., j] == 0
        if zero.any():
            raise ValueError(
                f"tracks: column {j} is delayed in some members and not in others{_at(zero)}; its Pade states "
                "need a positive delay everywhere (split the batch, or give a small positive delay)")
    N = n + p * len(delayed)
    A_aug = np.zeros(shape + (N, N))
    B_aug = np.zeros(shape + (N, tracks.q))
    A_aug[..., :n, :n] = A
    for j, k in enumerate(tracks.track):
        if j not in delayed:
            B_aug[..., :n, k] += B1[..., :, j]
    for i, j in enumerate(delayed):
        k, s = tracks.track[j], slice(n + i * p, n + (i + 1) * p)
        Ap, Bp, Cp, Dp = pade(delay[..., j], p)
        b = B1[..., :, j:j + 1]
        A_aug[..., :n, s] = b @ Cp
        A_aug[..., s, s] = Ap
        B_aug[..., :n, k] += (b @ Dp)[..., 0]
        B_aug[..., s, k] = Bp[..., 0]
    return A_aug, B_aug


def _refuse_negligible_delay(A, tracks: RoadTracks, where: str) -> None:
    """A delay far shorter than the plant's fastest mode has Pade states far faster than the plant: the
    synthesis on them is ill-conditioned and gains nothing over ignoring the delay.  Refused by name."""
    delays = np.asarray(tracks.delay)[..., list(tracks.delayed_columns())]
    fastest = np.abs(np.linalg.eigvals(np.asarray(A).reshape((-1,) + np.shape(A)[-2:]))).max()
    shortest = float(delays[delays > 0].min(initial=np.inf))
    if shortest * fastest < 1e-4:
        raise ValueError(f"{where}: the delay {shortest:.3g} s is shorter than 1e-4 of the plant's fastest time "
                         f"scale (1/{fastest:.3g} s): its Pade states would make the synthesis ill-conditioned and "
                         "change nothing; design without the delay in the controller (control='lqr', or 'lqg' "
                         "without speed=/tracks=), whose measures still use the exact delay")


def _augmented_names(model, tracks: RoadTracks, order: int) -> tuple:
    """The states of :func:`pade_augment`: the model's, then ``pade_<column>_<k>`` per delayed column."""
    extra = [f"pade_{model.disturbances[j]}_{k + 1}" for j in tracks.delayed_columns() for k in range(order)]
    return tuple(model.states) + tuple(extra)
