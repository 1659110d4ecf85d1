"""The closed loop's methods that alias the measures (``loop.weighted_rms(W)``, ``loop.to_control()``, ...).

The room of the closed loop (:mod:`avabsorber.vehicle.loop`) sits below the
measures: the measures read a :class:`~avabsorber.vehicle.loop.closed_loop.ClosedLoop`,
so the loop cannot import them.  Its methods that are thin aliases of a measure
are therefore written here, beside the measures, and attached to the class when
the measures' package loads (``avabsorber.vehicle`` loads it: every loop has
them).  The loop's own measures (covariance, r.m.s., J) stay methods of the class.
"""

from __future__ import annotations

from .frequency import frequency_response
from .interop import to_control, to_scipy
from .iso2631 import weighted_rms
from .limits import G, check_travel, static_equilibrium, travel_exceedance, tyre_load
from .simulate import simulate_road
from .transient import simulate_profile
from .nonlinear_simulation import simulate_nonlinear
from ..loop.closed_loop import ClosedLoop

__all__: list = []


def _weighted_rms(self, W=None, output: str | None = None, weighting=None, *, road=None, V=None,
                 errors: str | None = None, return_outcome: bool = False):
    """:func:`~avabsorber.vehicle.iso2631.weighted_rms` of this loop (ISO 2631-1 a_w)."""
    W = self._intensity_of(W, road, V, "weighted_rms")
    return weighted_rms(self, W, output, weighting, errors=errors, return_outcome=return_outcome)


def _frequency_response(self, omega, *, inputs: str = "road"):
    """:func:`~avabsorber.vehicle.frequency.frequency_response` of this loop."""
    return frequency_response(self, omega=omega, inputs=inputs)


def _to_control(self, member=None):
    """:func:`~avabsorber.vehicle.interop.to_control` of this loop."""
    return to_control(self, member=member)


def _to_scipy(self, member=None):
    """:func:`~avabsorber.vehicle.interop.to_scipy` of this loop."""
    return to_scipy(self, member=member)


def _static_equilibrium(self, g: float | None = None):
    """:func:`~avabsorber.vehicle.limits.static_equilibrium` of this loop's plant."""
    return static_equilibrium(self, G if g is None else g)


def _tyre_load(self, W=None, *, tyre=None, road=None, V=None, g: float | None = None):
    """:func:`~avabsorber.vehicle.limits.tyre_load` of this loop (every tyre by default)."""
    return tyre_load(self, self._intensity_of(W, road, V, "tyre_load"), tyre=tyre, g=G if g is None else g)


def _travel_exceedance(self, W=None, limits: dict | None = None, *, road=None, V=None) -> dict:
    """:func:`~avabsorber.vehicle.limits.travel_exceedance` of this loop."""
    return travel_exceedance(self, self._intensity_of(W, road, V, "travel_exceedance"), limits)


def _check_travel(self, W=None, limits: dict | None = None, sigma: float = 3.0, *, road=None, V=None) -> dict:
    """:func:`~avabsorber.vehicle.limits.check_travel` of this loop (the layout's stop gaps by default)."""
    return check_travel(self, self._intensity_of(W, road, V, "check_travel"), limits, sigma)


def _simulate_road(self, W, dt: float, steps: int, realisations: int = 1, outputs=None, rng=None):
    """:func:`~avabsorber.vehicle.simulate.simulate_road` of this loop."""
    return simulate_road(self, W, dt, steps, realisations, outputs, rng)


def _simulate_profile(self, road, **options):
    """:func:`~avabsorber.vehicle.transient.simulate_profile` of this loop."""
    return simulate_profile(self, road, **options)


def _simulate_nonlinear(self, road, **options):
    """:func:`~avabsorber.vehicle.measures.nonlinear_simulation.simulate_nonlinear` of this loop."""
    return simulate_nonlinear(self, road, **options)


def _attach() -> None:
    for name in ("weighted_rms", "frequency_response", "to_control", "to_scipy", "static_equilibrium", "tyre_load", "travel_exceedance", "check_travel", "simulate_road", "simulate_profile",
                 "simulate_nonlinear"):
        method = globals()[f"_{name}"]
        method.__name__ = method.__qualname__ = name
        method.__qualname__ = f"ClosedLoop.{name}"
        setattr(ClosedLoop, name, method)


_attach()
