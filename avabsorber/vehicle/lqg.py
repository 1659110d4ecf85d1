"""Former path of the LQG design, kept for imports: :mod:`avabsorber.vehicle.designs.lqg`."""

from .deprecated import lqg_design, old_type
from .designs.lqg import NotDetectableError, sensor_matrices

__all__ = ["NotDetectableError", "lqg_design", "sensor_matrices"]


def __getattr__(name: str):
    if name in ("LQGDesign",):
        return old_type(name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
