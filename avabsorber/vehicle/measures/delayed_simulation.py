"""Time simulation on delayed roads, exact in the delays.

The sampled road of every column is shifted by its exact delay, each step
split where the delayed zero-order-hold sample changes
(:func:`simulate_delayed_lti`); :func:`~avabsorber.vehicle.measures.simulate.simulate_road`
and :func:`~avabsorber.vehicle.measures.transient.simulate_profile` use it for
every loop with delays.
"""

from __future__ import annotations

import numpy as np

from ...numerics._checks import _array, _broadcast, _input_matrix, _output_matrix, _real_option, _square
from ...numerics._progress import _progress
from ...numerics.recursion import lti_recursion
from ..roads.tracks import RoadTracks, _tracks

__all__ = ["simulate_delayed_lti"]


def _held_input(A: np.ndarray, b: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Gamma(h) b = int_0^h e^(A s) ds b per member (h of the batch shape, may be 0)."""
    from scipy.linalg import expm

    n, c = A.shape[-1], b.shape[-1]
    M = np.zeros(A.shape[:-2] + (n + c, n + c))
    M[..., :n, :n] = A
    M[..., :n, n:] = b
    return expm(M * h[..., None, None])[..., :n, n:]


def _delayed_steps(A: np.ndarray, B: np.ndarray, delay: np.ndarray, dt: float) -> tuple:
    """(Phi, Gamma_early, Gamma_late, m) of one step with every column's ZOH road delayed exactly.

    Column j is late by tau_j = (m_j + f_j) dt (0 <= f_j < 1): over step k its
    input is sample k - m_j - 1 for the first f_j dt and sample k - m_j for the
    rest, so

        x[k+1] = Phi x[k] + sum_j (Ge_j d[k - m_j - 1] + Gl_j d[k - m_j]),
        Ge_j = e^(A (1 - f_j) dt) Gamma(f_j dt) b_j,   Gl_j = Gamma((1 - f_j) dt) b_j.
    """
    from scipy.linalg import expm

    steps = delay / dt
    m = np.floor(steps + 1e-9)  # a delay on the grid up to rounding is on the grid
    f = np.clip(steps - m, 0.0, 1.0)
    f = np.where(f < 1e-9, 0.0, f)
    Phi = expm(A * dt)
    r = B.shape[-1]
    Ge, Gl = np.empty(B.shape), np.empty(B.shape)
    for j in range(r):
        b = B[..., :, j:j + 1]
        fj = f[..., j]
        Ge[..., :, j] = (expm(A * ((1 - fj) * dt)[..., None, None]) @ _held_input(A, b, fj * dt))[..., 0]
        Gl[..., :, j] = _held_input(A, b, (1 - fj) * dt)[..., 0]
    return Phi, Ge, Gl, m.astype(int)


def simulate_delayed_lti(A, B, C, d, tracks: RoadTracks, dt: float, progress=None) -> np.ndarray:
    """Outputs y[k] = C x[k] of x' = A x + sum_j b_j d_{k_j}(t - tau_j) for held samples d, exactly.

    d(t) is held over each step (zero-order hold) and zero before t = 0; the
    delayed input of column j is that held signal shifted by tau_j exactly
    (see ``_delayed_steps``), x(0) = 0.  With no delay it is
    :func:`~avabsorber.vehicle.simulate.simulate_lti` of B E0 (E0 the tie).

    Parameters
    ----------
    A : array_like, shape (*S, n, n)
    B : array_like, shape (*S, n, r)
    C : array_like, shape (*S, p, n)
    d : array_like, shape (T, *S', R, q)
        Track samples, S' the broadcast batch shape of A, B, C and the delays.
    tracks : RoadTracks
        r columns, q tracks.
    dt : float
        Step [s], finite and positive.
    progress : None, bool or callable(done, total)
        A progress bar of the steps, as :func:`~avabsorber.vehicle.simulate.simulate_lti`'s.

    Returns
    -------
    y : ndarray, shape (*S', R, T, p)
        Outputs at t = 0, dt, ..., (T-1) dt.
    """
    dt = _real_option("dt", dt)
    A = _array("A", A, 2)
    n = _square("A", A)
    B = _input_matrix("B", B, n, "r")
    tracks = _tracks(tracks, B.shape[-1])
    C = _output_matrix("C", C, n)
    named, shape = _broadcast({"A": A, "B": B, "C": C, "delay": tracks.delay},
                              {"A": 2, "B": 2, "C": 2, "delay": 1})
    A, B, C, delay = (np.ascontiguousarray(named[k]) for k in ("A", "B", "C", "delay"))
    d = _array("d", d, 2)
    if d.ndim != len(shape) + 3 or d.shape[1:-2] != shape or d.shape[-1] != tracks.q:
        raise ValueError(f"d must have shape (T, {', '.join(map(str, shape)) + ', ' if shape else ''}R, "
                         f"{tracks.q}) for the {tracks.q} track(s); got {d.shape}")
    T, R, r = d.shape[0], d.shape[-2], tracks.r
    Phi, Ge, Gl, m = _delayed_steps(A, B, delay, dt)
    # column j over step k: samples k - m_j - 1 (early part) and k - m_j (late part); zero before t = 0
    k = np.arange(T).reshape((T,) + (1,) * len(shape))
    u = np.zeros((T,) + shape + (R, 2 * r))
    for j, track in enumerate(tracks.track):
        for col, idx in ((2 * j, k - m[..., j] - 1), (2 * j + 1, k - m[..., j])):
            idx = np.broadcast_to(idx, (T,) + shape)
            taken = np.take_along_axis(d[..., track], np.maximum(idx, 0)[..., None], axis=0)
            u[..., col] = np.where((idx >= 0)[..., None], taken, 0.0)
    G = np.stack([Ge, Gl], axis=-1).reshape(shape + (n, 2 * r))
    with _progress(progress, T, "simulate", "step") as bar:
        y, _ = lti_recursion(Phi, G, C, u, report=bar.to)
    return np.moveaxis(y, 0, -2)
