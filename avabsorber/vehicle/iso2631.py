"""Former path of the ISO 2631-1 module, kept for imports: it re-exports from the rooms.

The weightings and weighted measures are :mod:`avabsorber.vehicle.measures.iso2631`;
the frequency-shaped LQR is :mod:`avabsorber.vehicle.designs.shaped`
(``design(model, "shaped", ...)``).
"""

from .deprecated import frequency_shaped_lqr, old_type
from .measures.iso2631 import (  # noqa: F401  (_discrete_filter: read by the tests through this path)
    Weighting, WEIGHTINGS, get_weighting, weighting_response, weighting_filter, append_weighting, weight_output, weighted_rms, filter_signal, signal_rms, _discrete_filter,
)

__all__ = ["Weighting", "WEIGHTINGS", "get_weighting", "weighting_response", "weighting_filter", "append_weighting", "weight_output", "weighted_rms", "filter_signal", "signal_rms", "frequency_shaped_lqr"]


def __getattr__(name: str):
    if name in ("ShapedDesign", "WeightedSystem"):
        return old_type(name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
