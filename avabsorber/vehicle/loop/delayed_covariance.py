"""The steady covariance of a loop on delayed roads, exact in the delays.

A white input delayed is still white, and only the cross terms between
columns see the lag (:func:`delayed_state_covariance`):

    X = sum_{i,j} W_{k_i k_j} F_ij,   F_ij = e^(A D_ij) Y_ij  (D_ij >= 0),  Y_ij e^(A^T |D_ij|)  (D_ij < 0),

with D_ij = tau_j - tau_i and A Y_ij + Y_ij A^T + b_i b_j^T = 0.  The closed
loop's measures (:mod:`.closed_loop`) read it whenever a loop has delays.
"""

from __future__ import annotations

import numpy as np

from ...numerics._checks import _array, _broadcast, _input_matrix, _square, _transpose
from ...numerics.lyapunov import state_covariance
from ...numerics.outcome import BatchOutcome
from ..roads.road import IntensityMatrix, _intensity, _refuse_ambiguous_square
from ..roads.tracks import RoadTracks, _tracks
from .h2 import _refuse_inaccurate

__all__ = ["delayed_state_covariance"]


def delayed_state_covariance(A, B1, tracks: RoadTracks, W=1.0) -> np.ndarray:
    """Steady covariance of x' = A x + sum_j b_j d_{k_j}(t - tau_j), exact in the delays, (*S', n, n).

    With D_ij = tau_j - tau_i and Y_ij the solution of
    A Y_ij + Y_ij A^T + b_i b_j^T = 0,

        X = sum_{i,j} W_{k_i k_j} F_ij,   F_ij = e^(A D_ij) Y_ij if D_ij >= 0,  Y_ij e^(A^T |D_ij|) if D_ij < 0,

    because E[d_k(t - tau_i - u) d_l(t - tau_j - v)] = W_kl delta(u - v - D_ij).
    All Y_ij come from one Lyapunov equation of the r copies of A driven by
    one noise, (I_r (x) A) Y + Y (I_r (x) A)^T + b b^T = 0, b = [b_1; ...; b_r].
    Without delays it is the usual A X + X A^T + B1 E0 W E0^T B1^T = 0.

    Parameters
    ----------
    A : array_like, shape (*S, n, n)
        Hurwitz.
    B1 : array_like, shape (*S, n, r)
    tracks : RoadTracks
        r columns.
    W : float, array_like of shape S, or IntensityMatrix (*S, q, q)
        Intensity of the q tracks [m^2/s], by the vehicle layer's rule.

    Raises
    ------
    NotStableError
        Where A is not Hurwitz, naming the batch index.
    """
    from scipy.linalg import expm

    A = _array("A", A, 2)
    n = _square("A", A)
    B1 = _input_matrix("B1", B1, n, "r")
    r = B1.shape[-1]
    tracks = _tracks(tracks, r)
    q = tracks.q
    _refuse_ambiguous_square(W, q, np.broadcast_shapes(A.shape[:-2], B1.shape[:-2], tracks.shape))
    Wm = _intensity(W, q)
    named, shape = _broadcast({"A": A, "B1": B1, "delay": tracks.delay, "W": Wm},
                              {"A": 2, "B1": 2, "delay": 1, "W": 2})
    A, B1, delay, Wm = named["A"], named["B1"], named["delay"], named["W"]
    big = np.zeros(shape + (r * n, r * n))
    for i in range(r):
        big[..., i * n:(i + 1) * n, i * n:(i + 1) * n] = A
    b = np.swapaxes(B1, -1, -2).reshape(shape + (r * n, 1))
    Y = state_covariance(big, b, 1.0).reshape(shape + (r, n, r, n))
    k = tracks.track
    X = np.zeros(shape + (n, n))
    for i in range(r):
        X += Wm[..., k[i], k[i], None, None] * Y[..., i, :, i, :]
        for j in range(i + 1, r):
            D = delay[..., j] - delay[..., i]
            Yij = Y[..., i, :, j, :]
            E = expm(A * np.abs(D)[..., None, None])
            T = np.where((D >= 0)[..., None, None], E @ Yij, Yij @ _transpose(E))
            T = Wm[..., k[i], k[j], None, None] * T
            X += T + _transpose(T)
    _refuse_inaccurate(X)
    return X


def _flat_delayed_covariance(A, B1, tracks: RoadTracks, W, errors: str) -> tuple:
    """(X, outcome) of :func:`delayed_state_covariance` over a flat batch of ``size`` members.

    A (size, n, n), B1 (size, n, r), tracks.delay (size, r), W (size,) or an
    IntensityMatrix (size, q, q).  With errors="nan", members whose A or B1
    hold NaN (a design that failed) or whose A is not Hurwitz are NaN, with
    their reason; no warning (the caller issues one).
    """
    if errors == "raise":
        X = delayed_state_covariance(A, B1, tracks, W)
        return X, BatchOutcome.none(X.shape[:-2])
    size, n = A.shape[0], A.shape[-1]
    finite = np.isfinite(A).all(axis=(-1, -2)) & np.isfinite(B1).all(axis=(-1, -2))
    reasons = {(int(i),): "A or B1 holds NaN (its design failed)" for i in np.flatnonzero(~finite)}
    growth = np.full(size, np.inf)
    growth[finite] = np.linalg.eigvals(A[finite]).real.max(axis=-1)
    for i in np.flatnonzero(finite & (growth >= 0)):
        reasons[(int(i),)] = f"the closed loop is not Hurwitz (an eigenvalue of A has real part {growth[i]:.3g} >= 0)"
    keep = np.flatnonzero(growth < 0)
    X = np.full((size, n, n), np.nan)
    pick = lambda idx: (A[idx], B1[idx], RoadTracks(tracks.track, tracks.delay[idx]),
                        IntensityMatrix(W.value[idx]) if isinstance(W, IntensityMatrix) else np.asarray(W)[idx])
    if keep.size:
        try:
            X[keep] = delayed_state_covariance(*pick(keep))
        except ValueError:  # a member the solver cannot do: find it (and any other) one by one
            for i in keep:
                try:
                    X[i] = delayed_state_covariance(*pick(np.array([i])))[0]
                except ValueError as exc:
                    reasons[(int(i),)] = str(exc)
    failed = np.zeros(size, dtype=bool)
    failed[[k[0] for k in reasons]] = True
    return X, BatchOutcome(failed, reasons)
