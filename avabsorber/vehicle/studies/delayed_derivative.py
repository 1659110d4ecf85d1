"""The derivative of the exact delayed covariance (the closed form of the wheelbase delay).

X = sum_{i,j} W_{k_i k_j} F_ij with F_ij = e^(A D_ij) Y_ij (D_ij >= 0), Y_ij e^(A^T |D_ij|) otherwise and
A Y_ij + Y_ij A^T + b_i b_j^T = 0 (:func:`~avabsorber.vehicle.loop.delayed_covariance.delayed_state_covariance`):
dY from the Lyapunov equation of the copies of A, d e^(A D) by the block-triangular exponential, the delays'
own derivatives (speed and lever arms) included.  Used by :mod:`.gradient`.
"""

from __future__ import annotations


import numpy as np

from ...numerics._checks import _at
from ...numerics.outcome import BatchOutcome
from ..models.model import Model
from ..roads.road import _intensity
from ..roads.tracks import RoadTracks
from .loop_derivatives import _Loop, _T, _all_rows, _delay_derivatives, _lyap, _merge_failed, _own, _weighted

__all__: list = []


# ------------------------------------------------------------------------------------------- delayed roads


def _block_diagonal(M: np.ndarray, r: int) -> np.ndarray:
    """blkdiag(M, ..., M), r copies, over the batch axes."""
    n = M.shape[-1]
    big = np.zeros(M.shape[:-2] + (r * n, r * n))
    for i in range(r):
        big[..., i * n:(i + 1) * n, i * n:(i + 1) * n] = M
    return big


def _delayed_covariance_derivative(A, B, dA, dB, tracks: RoadTracks, ddelay, Wm, outcome: BatchOutcome,
                                   errors: str) -> tuple:
    """(X, dX, outcome) of the covariance exact in the delays (:func:`~.delay.delayed_state_covariance`).

    X = sum_ij W_{k_i k_j} F_ij with F_ij = e^(A D_ij) Y_ij (D_ij >= 0) or
    Y_ij e^(A^T |D_ij|), D_ij = tau_j - tau_i and A Y_ij + Y_ij A^T + b_i b_j^T = 0.
    Columns with the same delay (and the same delay derivative) in every member
    share their D_ij, so they are summed first: group g has B_g = sum_{j in g} b_j e_{k_j}^T,
    and Y_gh solves A Y_gh + Y_gh A^T + B_g W B_h^T = 0 (a loop's undelayed inputs, its
    front road, a filter's input and the sensor noise, are one group).
    dY from the Lyapunov equation of the G copies of A (one per parameter):
    (I (x) A) dY + dY (I (x) A)^T + dA_G Y + Y dA_G^T + dB_s W B_s^T + B_s W dB_s^T = 0;
    d e^(M) along dM = dA |D| + A d|D| is the Frechet derivative, the
    upper-right block of expm([[M, dM], [0, M]]) (batched over members and
    parameters).  A failed or non-Hurwitz member is NaN (or raises, naming it).
    """
    from scipy.linalg import expm

    shape, N, r, P = A.shape[:-2], A.shape[-1], B.shape[-1], dA.shape[-3]
    finite = np.isfinite(A).all(axis=(-1, -2)) & np.isfinite(B).all(axis=(-1, -2)) & ~np.asarray(outcome.failed)
    growth = np.full(shape, np.inf)
    growth[finite] = np.linalg.eigvals(A[finite]).real.max(axis=-1)
    bad = growth >= 0
    if bad.any():
        reasons = {tuple(int(i) for i in idx): "the closed loop is not Hurwitz (an eigenvalue of A has real part "
                   f"{growth[tuple(idx)]:.3g} >= 0)" for idx in np.argwhere(bad & finite)}
        if errors == "raise" and reasons:
            first = next(iter(reasons.values()))
            raise ValueError(f"the closed loop is not Hurwitz{_at(bad & finite)} ({first})")
        outcome = outcome.merge(BatchOutcome(bad & finite, reasons))
        safe = lambda M, fill: np.where(bad.reshape(shape + (1,) * (M.ndim - len(shape))), fill, M)
        A = safe(A, -np.eye(N))
        B, dA, dB = safe(B, 0.0), safe(dA, 0.0), safe(dB, 0.0)
    delay = np.broadcast_to(tracks.delay, shape + (r,))
    Wm = np.broadcast_to(Wm, shape + Wm.shape[-2:])
    groups = []  # column indices of equal delay and delay derivative throughout
    for j in range(r):
        for g in groups:
            if (delay[..., j] == delay[..., g[0]]).all() and (ddelay[..., j] == ddelay[..., g[0]]).all():
                g.append(j)
                break
        else:
            groups.append([j])
    G, q = len(groups), Wm.shape[-1]
    E = np.zeros((r, G * q))  # column j of B into block g(j), track k_j
    for g, cols in enumerate(groups):
        for j in cols:
            E[j, g * q + tracks.track[j]] = 1.0
    Bs = (B @ E).reshape(shape + (N, G, q))
    Bs = np.moveaxis(Bs, -2, -3).reshape(shape + (G * N, q))  # [B_1; ...; B_G]
    dBs = np.moveaxis((dB @ E).reshape(shape + (P, N, G, q)), -2, -3).reshape(shape + (P, G * N, q))
    big = _block_diagonal(A, G)
    WB = Wm @ _T(Bs)
    Y, failed = _lyap(big, Bs @ WB, errors)
    M = _block_diagonal(dA, G) @ Y[..., None, :, :] + dBs @ WB[..., None, :, :]
    dY, failed_d = _lyap(big[..., None, :, :], M + _T(M), errors)
    Y = Y.reshape(shape + (G, N, G, N))
    dY = dY.reshape(shape + (P, G, N, G, N))
    first = [cols[0] for cols in groups]
    X, dX = np.zeros(shape + (N, N)), np.zeros(shape + (P, N, N))
    for i in range(G):
        X += Y[..., i, :, i, :]
        dX += dY[..., :, i, :, i, :]
        for j in range(i + 1, G):
            Yij, dYij = Y[..., i, :, j, :], dY[..., :, i, :, j, :]
            D = delay[..., first[j]] - delay[..., first[i]]
            dD = ddelay[..., first[j]] - ddelay[..., first[i]]
            if not (D != 0).any() and not (dD != 0).any():
                F, dF = Yij, dYij
            else:
                ahead = D >= 0
                size = np.abs(D)[..., None, None]
                dsize = np.where(ahead[..., None], dD, -dD)[..., None, None]
                Mx = A * size
                block = np.zeros(shape + (P, 2 * N, 2 * N))
                block[..., :N, :N] = block[..., N:, N:] = Mx[..., None, :, :]
                block[..., :N, N:] = dA * size[..., None, :, :] + A[..., None, :, :] * dsize
                Eb = expm(block)
                Ex, dE = Eb[..., 0, :N, :N], Eb[..., :N, N:]
                Ee = Ex[..., None, :, :]
                F = np.where(ahead[..., None, None], Ex @ Yij, Yij @ _T(Ex))
                dF = np.where(ahead[..., None, None, None], dE @ Yij[..., None, :, :] + Ee @ dYij,
                              dYij @ _T(Ee) + Yij[..., None, :, :] @ _T(dE))
            X += F + _T(F)
            dX += dF + _T(dF)
    for f, why in ((failed, "the delayed covariance's Lyapunov equation could not be solved"),
                   (failed_d, "its sensitivity equation could not be solved")):
        outcome = _merge_failed(outcome, f, why)
    return X, dX, outcome


def _delayed_measure(loop: _Loop, names: tuple, W, route: dict, model: Model, values: dict, errors: str,
                     rows=None, weighted=None) -> tuple:
    """(y, dy, outcome): the variances of the rows (all by default) of the delayed loop and their gradients.

    ``weighted`` (row, Aw, Bw, Cw) puts the weighting filter in series first:
    then y is a_w^2, shape (*S, 1).  dy has all P rows, shape (*S, P, p).
    """
    S = loop.A.shape[:-2]
    tracks = loop.tracks
    r = len(model.disturbances)  # the road's columns; further ones (a filter's input, sensor noise) are undelayed
    ddelay = _delay_derivatives(model, names, route, values, S, r)[..., _own(loop), :]
    if tracks.r > r:
        ddelay = np.concatenate([ddelay, np.zeros(ddelay.shape[:-1] + (tracks.r - r,))], axis=-1)
    A, B, C, dA, dB, dC = loop.A, loop.B, loop.C, loop.dA, loop.dB, loop.dC
    if weighted is not None:
        A, B, C, dA, dB = _weighted(loop, *weighted)
        dC = np.zeros(dA.shape[:-2] + C.shape[-2:])
    elif rows is not None:
        C, dC = C[..., rows, :], dC[..., rows, :]
    v = 0 if loop.noise is None else loop.noise.shape[-1]
    Wm = np.broadcast_to(_intensity(W, tracks.q - v, S), S + (tracks.q - v,) * 2)
    if v:
        Wm = np.block([[Wm, np.zeros(S + (tracks.q - v, v))], [np.zeros(S + (v, tracks.q - v)), loop.noise]])
    X, dX, outcome = _delayed_covariance_derivative(A, B, dA, dB, tracks, ddelay, Wm, loop.outcome, errors)
    CX = C @ X
    y = np.einsum("...ij,...ij->...i", CX, C)
    dy = 2 * np.einsum("...kij,...ij->...ki", dC, CX) + np.einsum("...ia,...kab,...ib->...ki", C, dX, C)
    return y, _all_rows(loop, dy), outcome
