"""The state-feedback loop of a plant and the assembly every design shares.

``_assemble`` widens a design's matrices to one batch shape and makes the
:class:`~avabsorber.vehicle.loop.closed_loop.ClosedLoop`; ``_lqr`` is the
batched LQR of eqs. (15)-(16) under the loop's errors rule; the passive and LQR
loops come from ``_state_feedback``.  The other designs (LQG, shaped,
preview) build on these in their modules; :func:`~.design.design` chooses.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np


from ...numerics._checks import _positive
from ...numerics.outcome import BatchOutcome, _quiet_members
from ...numerics.riccati import lqr
from ..loop.closed_loop import CONTROLS, ClosedLoop, Controller
from ..loop.h2 import _widen
from ..models.plant import Plant
from ..roads.tracks import RoadTracks, _tracks, independent_tracks, model_tracks

__all__: list = []


def _control(control) -> str:
    if not isinstance(control, str) or control not in CONTROLS:
        raise ValueError(f"control must be one of {', '.join(map(repr, CONTROLS))}; got {control!r}")
    return control


def _wide(shape: tuple, M) -> np.ndarray:
    return np.ascontiguousarray(np.broadcast_to(M, shape + np.shape(M)[-2:]))


def _lqr(A, B2, Q, N, R, errors: str, rtol: float):
    """The batched LQR of eq. (15)-(16) with the loop's errors rule (one warning, from the caller)."""
    if errors == "raise":
        result = lqr(A, B2, Q, R, N, rtol=rtol)
    else:
        with _quiet_members():
            result = lqr(A, B2, Q, R, N, rtol=rtol, errors="nan")
    outcome = getattr(result, "outcome", None) or BatchOutcome.none(result.G.shape[:-2])
    return result, outcome


def _state_feedback(p: Plant, control: str, tracks: RoadTracks, errors: str, rtol: float, speed) -> ClosedLoop:
    """The passive or LQR loop of the plant (the gain ignores any delay: it feeds back x only)."""
    A, B1, B2, C, D = p.matrices
    if control == "passive":
        w = p.w
        shape = np.broadcast_shapes(A.shape[:-2], () if w is None else w.shape[:-1], tracks.shape)
        G, result, outcome = np.zeros(shape + (p.model.m, p.model.n)), None, BatchOutcome.none(shape)
        A_cl, C_cl = _wide(shape, A), _wide(shape, C)
    else:
        Q, N, R = p.cost("lqr")
        result, outcome = _lqr(A, B2, Q, N, R, errors, rtol)
        shape = np.broadcast_shapes(result.G.shape[:-2], tracks.shape)
        G = _wide(shape, result.G)
        A_cl, C_cl = _wide(shape, result.A_cl), _wide(shape, C) - _wide(shape, D) @ G
    return _assemble(p, A_cl, _wide(shape, B1), C_cl, G, Controller(control, lqr=result), outcome, errors,
                     tracks, speed)


def _assemble(p: Plant, A, B1, C, G, controller: Controller, outcome: BatchOutcome, errors: str,
              tracks: RoadTracks, speed, **names) -> ClosedLoop:
    """The loop, every array widened to one batch shape (the designs', the weights' and the delays')."""
    w = p.w
    shape = np.broadcast_shapes(A.shape[:-2], () if w is None else w.shape[:-1], tracks.shape)
    A, B1, C, G = (_wide(shape, M) for M in (A, B1, C, G))
    for key in ("B_noise", "V_noise"):
        if names.get(key) is not None:
            names[key] = _wide(shape, names[key])
    if w is not None:
        w = np.broadcast_to(w, shape + w.shape[-1:])
    tracks = RoadTracks._checked(tracks.track, np.broadcast_to(tracks.delay, shape + (tracks.r,)))
    if np.shape(outcome.failed) != shape:
        outcome = _widen(outcome, shape)
    return ClosedLoop(p.model, A, B1, C, G, w, controller.lqr, outcome, errors, tracks=tracks,
                      controller=controller, speed=speed, plant=p.matrices, params=dict(p.params), **names)


def _road_tracks(model, tracks, speed, values: Mapping):
    """(tracks, speed): given, from the model's road positions at ``speed``, or each column its own road."""
    r = len(model.disturbances)
    if tracks is not None and speed is not None:
        raise TypeError("design: give tracks= or speed= (the delays from the model's road positions), not both")
    if speed is not None:
        return model_tracks(model, speed, **values), _positive("speed (vehicle speed, m/s)", speed)
    if tracks is None:
        return independent_tracks(r), None
    return _tracks(tracks, r), None
