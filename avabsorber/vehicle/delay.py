"""Former path of the wheelbase-delay module, kept for imports: it re-exports from the rooms.

Several road contacts tied by the wheelbase delay now live where each concept
belongs: the tracks in :mod:`avabsorber.vehicle.roads.tracks`; the exact
covariance in :mod:`avabsorber.vehicle.loop.delayed_covariance`; the exact
frequency response in :mod:`avabsorber.vehicle.measures.frequency`; the exact
simulation in :mod:`avabsorber.vehicle.measures.delayed_simulation`; the Pade
approximants and the augmented plant in :mod:`avabsorber.vehicle.designs.pade`;
the preview design in :mod:`avabsorber.vehicle.designs.preview`; the names kept
for one release in :mod:`avabsorber.vehicle.deprecated`.
"""

from .deprecated import (delayed_closed_loop, old_type, preview_lqr_design, simulate_delayed_road,
                         wheelbase_design)
from .designs.pade import MAX_ORDER, pade, pade_augment, pade_error
from .loop.delayed_covariance import delayed_state_covariance
from .measures.delayed_simulation import simulate_delayed_lti
from .measures.frequency import delayed_frequency_response, tie_response
from .roads.tracks import RoadTracks, left_right_intensity, model_tracks, road_tracks, wheelbase

__all__ = [
    "MAX_ORDER", "RoadTracks", "road_tracks", "wheelbase", "model_tracks", "wheelbase_design",
    "left_right_intensity", "pade", "pade_error", "pade_augment", "tie_response", "delayed_frequency_response",
    "delayed_state_covariance", "delayed_closed_loop", "preview_lqr_design", "simulate_delayed_lti",
    "simulate_delayed_road",
]


def __getattr__(name: str):
    if name in ("DelayedClosedLoop",):
        return old_type(name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
