"""The vehicle layer: generated models, designs and the measures of ride, in six rooms.

Each room imports only from the rooms above it (and :mod:`avabsorber.numerics`),
so the layer has no import circle (``tests/test_architecture.py`` checks it,
function-local imports included):

1. :mod:`.models`: the generated models and what they are made of:
   :mod:`~.models.model` (loading the modules ``avabsorber derive`` writes),
   :mod:`~.models.contract` (their header, hashes and required names),
   :mod:`~.models.generated_support` (the runtime helpers they import),
   :mod:`~.models.cars` (the published half and full car parameters, as data),
   :mod:`~.models.plant` (a model's matrices and cost at given values);
2. :mod:`.roads`: what the road gives: :mod:`~.roads.road` (ISO 8608 and the
   paper's Table 2, white-noise road velocity, the one rule for intensities W),
   :mod:`~.roads.profiles` (ISO 8608 profiles and single events),
   :mod:`~.roads.tracks` (road tracks and the wheelbase delay);
3. :mod:`.loop`: :mod:`~.loop.closed_loop`, the one type every design returns
   and every measure reads, with its own covariance measures (state and output
   covariance, r.m.s., J) on :mod:`~.loop.h2` (H2 cost and covariance of
   state-space matrices) and :mod:`~.loop.delayed_covariance` (exact in the delays);
4. :mod:`.measures`: what is measured on a loop: :mod:`~.measures.frequency`
   (responses, exact e^(-j w tau) of the delays), :mod:`~.measures.iso2631`
   (weightings Wk, Wd, Wf, ..., a_w), :mod:`~.measures.limits` (static sag, tyre
   load and lift-off, travel), :mod:`~.measures.simulate` (time simulation on the
   road, the step rule), :mod:`~.measures.delayed_simulation` (exact in the delays),
   :mod:`~.measures.transient` (profiles and events: peak, VDV, tyre load),
   :mod:`~.measures.interop` (python-control and scipy.signal).  The loop's
   methods that alias these measures (``loop.weighted_rms(W)``, ``loop.to_control()``,
   ...) are attached to the class by :mod:`~.measures.loop_methods` when this room
   loads: the loop cannot import the measures that read it;
5. :mod:`.designs`: :mod:`~.designs.design` (the one entry point, ``design(model,
   control)``), :mod:`~.designs.state_feedback` (passive and LQR, the assembly every
   design shares), :mod:`~.designs.lqg` (Kalman filter from sensors),
   :mod:`~.designs.shaped` (frequency-shaped LQR), :mod:`~.designs.preview`
   (wheelbase preview LQR) on :mod:`~.designs.pade` (Pade states of the delay),
   :mod:`~.designs.tuning` (c_opt, Den Hartog), :mod:`~.designs.decoupled` (the
   half car at dynamic index 1 from two quarter cars);
6. :mod:`.studies`: many designs at once: :mod:`~.studies.sweep` (parameter
   grids), :mod:`~.studies.gradient` (exact gradients of J and the variances),
   :mod:`~.studies.optimisation` (``optimise``, on :mod:`avabsorber.numerics.bfgs` and, with
   constraints, :mod:`avabsorber.numerics.augmented`), :mod:`~.studies.budget` (the LQR weights
   that meet a k-sigma travel or force budget).

:mod:`.deprecated` holds the names kept for one release (each warns and names
its replacement); it reads every room and no room reads it.  The former module
paths (``avabsorber.vehicle.model``, ``.h2``, ``.sweep``, ...) still import: they
are the rooms' modules themselves (registered below), and ``.delay``, ``.lqg``
and ``.iso2631``, whose concepts now live in several rooms, are thin modules
that re-export them.

It builds on :mod:`avabsorber.numerics` and the generated models; the
applications (:mod:`avabsorber.apps`) build on it, never the other way round.
"""

import importlib as _importlib
import sys as _sys

# The modules' former paths (``avabsorber.vehicle.model``, ``.h2``, ``.sweep``, ...), kept for imports:
# each is the room's module itself (one object, so patching either patches both), registered before
# anything else loads because the generated models import ``avabsorber.vehicle.generated_support``.
_FORMER_PATHS = {
    "generated_support": "models.generated_support",
    "contract": "models.contract",
    "model": "models.model",
    "cars": "models.cars",
    "plant": "models.plant",
    "road": "roads.road",
    "tracks": "roads.tracks",
    "profiles": "roads.profiles",
    "h2": "loop.h2",
    "closed_loop": "loop.closed_loop",
    "frequency": "measures.frequency",
    "interop": "measures.interop",
    "limits": "measures.limits",
    "simulate": "measures.simulate",
    "transient": "measures.transient",
    "design": "designs.design",
    "tuning": "designs.tuning",
    "decoupled": "designs.decoupled",
    "gradient": "studies.gradient",
    "sweep": "studies.sweep",
    "optimisation": "studies.optimisation",
}
for _old, _new in _FORMER_PATHS.items():
    _module = _importlib.import_module(f"{__name__}.{_new}")
    _sys.modules[f"{__name__}.{_old}"] = _module
    globals()[_old] = _module
del _old, _new, _module

from . import delay, deprecated, iso2631, lqg
from .designs.decoupled import decoupled_half_car
from .loop.closed_loop import CONTROLS, GRADIENTS, MEASURES, ClosedLoop, Controller, J, J_of_gain, output_covariance, rms, state_covariance
from .deprecated import frequency_shaped_lqr, lqg_design, wheelbase_design
from .designs.design import design, lqr_design, passive_design
from .models.plant import Plant, plant
from .roads.tracks import RoadTracks, left_right_intensity, model_tracks, road_tracks, wheelbase
from .measures.frequency import frequency_response, road_displacement_response
from .loop.h2 import h2_cost, output_rms
from .measures.interop import to_control, to_scipy
from .measures.iso2631 import (
    WEIGHTINGS, Weighting, append_weighting, filter_signal,
    get_weighting, signal_rms, weight_output, weighted_rms, weighting_filter, weighting_response,
)
from .designs.lqg import sensor_matrices
from .roads.profiles import RoadInput, iso8608_profile
from .measures.transient import Transient, simulate_profile
from .measures.nonlinear_simulation import SEMI_ACTIVE_CONTROLS, NonlinearRun, simulate_nonlinear
from .models.nonlinear import NonlinearElements
from .models.actuator_forces import actuator_rate, saturate, semi_active_force
from .measures.limits import (
    StaticEquilibrium, TravelLimitWarning, TyreLoad, check_travel, exceedance_probability, lift_off_probability,
    static_equilibrium, travel_exceedance, tyre_load,
)
from .studies.gradient import Gradient, J_gradient, h2_cost_gradient, variance_gradient, weighted_variance_gradient
from .models.model import Model, catalogue, load_model
from .studies.optimisation import Constraint, OptimisationResult, optimise
from .studies.budget import BudgetDesign, budget_design
from .roads.road import ROAD_SOURCES, IntensityMatrix, intensity_matrix, road_intensity
from .measures.simulate import CoarseStepWarning, Simulation, actuator_power, simulate_lti, simulate_road
from .studies.sweep import SweepResult, sweep
from .designs.tuning import absorber_mass, c_opt, damping_from_ratio, damping_ratio, den_hartog

__all__ = [
    "CONTROLS", "GRADIENTS", "MEASURES", "ClosedLoop", "Controller", "J", "J_of_gain", "Plant", "design", "plant", "rms", "state_covariance",
    "model_tracks", "road_tracks", "closed_loop", "tracks",
    "ClosedLoop", "CoarseStepWarning", "IntensityMatrix", "Model", "Simulation", "SweepResult",
    "absorber_mass", "actuator_power", "c_opt", "catalogue", "damping_from_ratio", "damping_ratio",
    "den_hartog", "frequency_response", "h2_cost", "intensity_matrix", "load_model", "lqr_design",
    "output_covariance", "output_rms", "passive_design", "road", "road_displacement_response",
    "simulate_lti", "simulate_road", "sweep", "tuning",
    "interop", "iso2631", "limits", "to_control", "to_scipy",
    "WEIGHTINGS", "Weighting", "append_weighting", "filter_signal",
    "frequency_shaped_lqr", "get_weighting", "signal_rms", "weight_output", "weighted_rms", "weighting_filter",
    "weighting_response",
    "StaticEquilibrium", "TyreLoad", "exceedance_probability", "lift_off_probability", "static_equilibrium",
    "travel_exceedance", "tyre_load", "TravelLimitWarning", "check_travel",
    "profiles", "transient", "lqg_design", "sensor_matrices", "RoadInput", "iso8608_profile",
    "Transient", "simulate_profile", "NonlinearRun", "simulate_nonlinear", "SEMI_ACTIVE_CONTROLS",
    "NonlinearElements", "actuator_rate", "saturate", "semi_active_force",
    "delay", "decoupled_half_car", "RoadTracks", "left_right_intensity", "wheelbase",
    "wheelbase_design", "ROAD_SOURCES", "road_intensity", "cars",
    "Gradient", "J_gradient", "h2_cost_gradient", "variance_gradient", "weighted_variance_gradient", "OptimisationResult", "optimise", "Constraint",
    "BudgetDesign", "budget_design",
]


def __getattr__(name: str):
    if name in deprecated.OLD_TYPES:  # names kept for one release: each warns and names its replacement
        return deprecated.old_type(name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
