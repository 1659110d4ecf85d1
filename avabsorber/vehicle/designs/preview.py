"""The wheelbase preview LQR: the LQR of the plant augmented by the Pade states of the delay."""

from __future__ import annotations

import numpy as np

from ..loop.closed_loop import Controller
from ..roads.tracks import RoadTracks, _track_names
from .pade import _augmented_names, _order, _refuse_negligible_delay, pade_augment
from .state_feedback import _assemble, _lqr

__all__: list = []


def _preview(p, tracks: RoadTracks, order: int, errors: str, rtol: float, speed):
    """The wheelbase preview LQR: the LQR of the plant augmented by the Pade states of the delay.

    The plant [x; xi] of :func:`pade_augment` with B2_aug = [B2; 0],
    Q_aug = blkdiag(Q, 0), N_aug = [N; 0]; u = -G_aug [x; xi] with G_aug of
    eq. (16) for it.  The Pade states are driven by the tracks' velocity at
    the front, so this controller needs the front road measured (it
    previews what the rear wheels will meet); its J under the Pade model is
    at most that of the plain LQR, which ignores the delay.  In the loop the
    plant sees the exactly delayed road and the controller keeps its Pade
    states as an internal filter of the undelayed front track
    (:func:`_preview_exact`): every measure is exact in the delay.
    """
    order = _order(order)
    model = p.model
    A, B1, B2, C, D = p.matrices
    Q, N, R = p.cost("preview")
    _refuse_negligible_delay(A, tracks, "design (preview)")
    Aa, Ba = pade_augment(A, B1, tracks, order)
    n = A.shape[-1]
    # batched weights widen the batch too (Q, N, R)
    shape = np.broadcast_shapes(Aa.shape[:-2], Q.shape[:-2], N.shape[:-2], R.shape[:-2])
    extra = Aa.shape[-1] - n
    rows = lambda M: np.concatenate([np.broadcast_to(M, shape + M.shape[-2:]),
                                     np.zeros(shape + (extra, M.shape[-1]))], axis=-2)
    cols = lambda M: np.concatenate([np.broadcast_to(M, shape + M.shape[-2:]),
                                     np.zeros(shape + (M.shape[-2], extra))], axis=-1)
    design, outcome = _lqr(Aa, rows(B2), cols(rows(Q)), rows(N), np.broadcast_to(R, shape + R.shape[-2:]),
                           errors, rtol)
    shape = design.G.shape[:-2]
    Ccl = cols(C) - np.broadcast_to(D, shape + D.shape[-2:]) @ design.G
    Aa, Ba = (np.broadcast_to(M, shape + M.shape[-2:]) for M in (Aa, Ba))
    A_e, B_e, C_e, tracks_e = _preview_exact(design.A_cl, Aa, np.broadcast_to(B1, shape + B1.shape[-2:]), Ba, Ccl,
                                             tracks, n)
    names = _augmented_names(model, tracks, order)
    fronts = tuple(f"{t}_preview" for t in _track_names(model, tracks))
    return _assemble(p, A_e, B_e, C_e, design.G, Controller("preview", lqr=design, order=order), outcome, errors,
                     tracks_e, speed, state_names=names, road_names=tuple(model.disturbances) + fronts)


def _preview_exact(A_cl, A_aug, B1, B_aug, C, tracks: RoadTracks, n: int) -> tuple:
    """The preview loop with the true delay: the plant's Pade coupling b_j C_p removed, the Pade
    states kept as the controller's filter of the undelayed track (extra undelayed columns)."""
    A = np.array(A_cl)
    A[..., :n, n:] -= A_aug[..., :n, n:]  # the plant sees the true delayed road, not its Pade model
    filt = np.array(B_aug)
    filt[..., :n, :] = 0.0  # the filter's input: the undelayed track velocity into xi
    plant = np.concatenate([B1, np.zeros(B1.shape[:-2] + (A.shape[-1] - n, B1.shape[-1]))], axis=-2)
    B = np.concatenate([plant, filt], axis=-1)
    track = tracks.track + tuple(range(tracks.q))
    delay = np.concatenate([np.broadcast_to(tracks.delay, A.shape[:-2] + (tracks.r,)),
                            np.zeros(A.shape[:-2] + (tracks.q,))], axis=-1)
    return A, B, C, RoadTracks(track, delay)
