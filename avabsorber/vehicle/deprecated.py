"""Names kept for one release: each warns with a :class:`DeprecatedNameWarning` naming its replacement.

The former entry points of the designs (``lqg_design``, ``frequency_shaped_lqr``,
``wheelbase_design``, ``preview_lqr_design``, ``delayed_closed_loop``) and of the
delayed simulation (``simulate_delayed_road``), and the former result types
(``LQGDesign``, ``DelayedClosedLoop``, ``ShapedDesign``, ``WeightedSystem``: all
are :class:`~avabsorber.vehicle.loop.closed_loop.ClosedLoop` now).  This module
reads every room and no room reads it; the former module paths
(:mod:`avabsorber.vehicle.delay`, ``.lqg``, ``.iso2631``) re-export from here.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Mapping

import numpy as np

from ..numerics._checks import _positive
from .designs.design import design
from .designs.pade import _order
from .loop.closed_loop import ClosedLoop, DeprecatedNameWarning, _deprecated
from .loop.h2 import _widen
from .measures.simulate import simulate_road
from .roads.tracks import RoadTracks, _tracks, wheelbase

__all__ = ["DeprecatedNameWarning", "lqg_design", "frequency_shaped_lqr", "wheelbase_design", "preview_lqr_design",
           "delayed_closed_loop", "simulate_delayed_road"]

# former type name -> what replaces it
OLD_TYPES = {
    "LQGDesign": "ClosedLoop (every design returns one)",
    "DelayedClosedLoop": "ClosedLoop (every design returns one; loop.delayed says it has delays)",
    "ShapedDesign": "ClosedLoop (every design, weighted or shaped, is one)",
    "WeightedSystem": "ClosedLoop (every design, weighted or shaped, is one)",
}


def old_type(name: str, stacklevel: int = 4):
    """The class a former type name stands for (:class:`ClosedLoop`), with its warning."""
    _deprecated(name, OLD_TYPES[name], stacklevel=stacklevel)
    return ClosedLoop


def lqg_design(model, sensors: Mapping, W, *, errors: str = "raise", rtol: float = 1e-10, **values) -> ClosedLoop:
    """Deprecated: ``design(model, "lqg", sensors=sensors, W=W, **values)``."""
    _deprecated("lqg_design(model, sensors, W, ...)", 'design(model, "lqg", sensors=..., W=..., ...)')
    return design(model, "lqg", sensors=sensors, W=W, errors=errors, rtol=rtol, **values)


def frequency_shaped_lqr(model, output: str | None = None, weighting="Wk", *,
                         rtol: float = 1e-10, **values):
    """Deprecated: ``design(model, "shaped", output=output, weighting=weighting, **values)``."""
    _deprecated("frequency_shaped_lqr(model, ...)", 'design(model, "shaped", output=..., weighting=...)')
    return design(model, "shaped", output=output, weighting=weighting, rtol=rtol, **values)


def wheelbase_design(model, V, *, order: int, control: str = "passive", L=None, rear=None, track=None,
                     errors: str = "raise", rtol: float = 1e-10, **values):
    """Deprecated: ``design(model, control, speed=V, order=..., **values)`` (or ``tracks=wheelbase(V, L, rear)``).

    Every measure of the loop uses the exact delay; ``order`` is used only
    inside the synthesis of a preview controller.
    """
    _deprecated("wheelbase_design(model, V, ...)", "design(model, control, speed=V, ...)")
    if (L is None) != (rear is None):
        raise TypeError("give both L and rear (a model without ROAD_POSITIONS), or neither")
    _order(order)
    options = dict(errors=errors, rtol=rtol, order=order if control == "preview" else None)
    if L is None:
        loop = design(model, control, speed=V, **options, **values)
        return loop
    loop = design(model, control, tracks=wheelbase(V, L, rear, track), **options, **values)
    return replace(loop, speed=_positive("V (vehicle speed, m/s)", V))


def preview_lqr_design(model, tracks: RoadTracks, order: int, *, errors: str = "raise", rtol: float = 1e-10,
                       **values):
    """Deprecated: ``design(model, "preview", tracks=tracks, order=order, **values)``."""
    _deprecated("preview_lqr_design(model, tracks, order, ...)", 'design(model, "preview", tracks=..., order=...)')
    return design(model, "preview", tracks=tracks, order=order, errors=errors, rtol=rtol, **values)


def delayed_closed_loop(closed_loop, tracks: RoadTracks, order: int = None):
    """Deprecated: the loop with its road columns tied to ``tracks`` (``design(..., tracks=tracks)``).

    The loop's gain is its own (it feeds back the plant's states only); the
    result's measures use the exact delay.  ``order`` is ignored.
    """
    _deprecated("delayed_closed_loop(loop, tracks, order)", "design(model, control, tracks=tracks, ...)")
    return _retie(closed_loop, tracks)


def _retie(closed_loop, tracks: RoadTracks):
    """A passive or LQR loop with its road columns tied to ``tracks`` (its gain sees the plant only)."""
    if not isinstance(closed_loop, ClosedLoop) or closed_loop.delayed or closed_loop.control not in ("passive", "lqr"):
        raise TypeError(f"closed_loop must be a passive or LQR ClosedLoop without delay; got {closed_loop!r:.80}")
    tracks = _tracks(tracks, closed_loop.B1.shape[-1])
    shape = np.broadcast_shapes(closed_loop.shape, tracks.shape)
    wide = lambda M: None if M is None else np.ascontiguousarray(np.broadcast_to(M, shape + M.shape[-2:]))
    w = closed_loop.output_weights
    return replace(closed_loop, A=wide(closed_loop.A), B1=wide(closed_loop.B1), C=wide(closed_loop.C),
                   G=wide(closed_loop.G), output_weights=None if w is None else np.broadcast_to(w, shape + w.shape[-1:]),
                   outcome=_widen(closed_loop.outcome, shape),
                   tracks=RoadTracks(tracks.track, np.broadcast_to(tracks.delay, shape + (tracks.r,))))


def simulate_delayed_road(closed_loop, W, dt: float, steps: int, realisations: int = 1, outputs=None,
                          rng=None, tracks: RoadTracks | None = None):
    """Deprecated: ``simulate_road(loop, W, ...)`` (every loop is simulated with its exact delays).

    ``tracks`` re-ties the road columns of a loop that has none delayed.
    """
    _deprecated("simulate_delayed_road", "simulate_road (exact in the delay for every loop)")
    if tracks is not None:
        closed_loop = _retie(closed_loop, tracks)
    return simulate_road(closed_loop, W, dt, steps, realisations, outputs, rng)
