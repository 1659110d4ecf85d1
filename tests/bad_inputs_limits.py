"""Bad inputs of the static equilibrium, tyre load and travel limits (avabsorber.vehicle.limits).

Also the structure checks every model's loop passes first (cars, shaped roads, hand-made loops), which
the export shares.  Collected by tests/test_bad_inputs.py.  Nothing expensive at import time: the
designs are built on first use (and cached).
"""

import dataclasses
import numpy as np
import pytest

from avabsorber.vehicle import interop, limits
from helpers import car_design as car, failed_lqr_pair as failed, paper_absorber
from helpers import paper_lqr as active, paper_passive as passive

W = 1e-3


def _edited(cl, edit):
    """The loop with its A (and B1) changed by ``edit`` (a test of the structure checks)."""
    from avabsorber.vehicle.design import ClosedLoop

    A, B1 = edit(cl.A.copy(), cl.B1.copy())
    return ClosedLoop(cl.model, A, B1, cl.C, cl.G, cl.output_weights)


def _free_front_wheel(A, B1):
    A[5, 4] = 0.0  # the front tyre spring gone: the wheel (and the car) held by nothing there
    return A, B1


def _loose_road(A, B1):
    A[-1, 0] = 1.0  # a road elevation that feels the car: not a shaped road
    return A, B1


def _mixed_units(A, B1):
    T = np.ones(A.shape[-1])
    T[2] = 1e3  # the body's heave velocity in mm/s, the wheels' in m/s
    return T[:, None] * A / T[None, :], T[:, None] * B1


def _extra_state(A, B1):
    n = A.shape[-1]
    big = -np.eye(n + 1)
    big[:n, :n] = A
    return big, np.vstack([B1, np.zeros((1, B1.shape[-1]))])


CASES = [
    # --- static equilibrium, tyre load, travel
    pytest.param(lambda: limits.static_equilibrium("absorber", g=0.0, **paper_absorber()), ValueError,
                 "g must be finite and positive", id="static-g-zero"),
    pytest.param(lambda: limits.static_equilibrium("absorber", g="9.81", **paper_absorber()), TypeError,
                 "g must be a real number", id="static-g-string"),
    pytest.param(lambda: limits.static_equilibrium("absorber"), TypeError, "missing parameter", id="static-missing"),
    pytest.param(lambda: limits.static_equilibrium(passive(), ms=1.0), TypeError, r"parameters \(ms\) are only for a model",
                 id="static-params-for-closed-loop"),
    pytest.param(lambda: limits.static_equilibrium(None), TypeError, "model must be a catalogue name", id="static-none"),
    pytest.param(lambda: limits.tyre_load(dataclasses.replace(failed(), errors="raise"), W), ValueError,
                 "the design failed at batch index 1", id="tyre-failed-design"),
    pytest.param(lambda: limits.tyre_load(passive(), None), TypeError, r"W \(road-velocity intensity", id="tyre-W-missing"),
    pytest.param(lambda: limits.tyre_load(passive(), W, tyre="sprung_acceleration"), ValueError,
                 r"tyre must be a length output \(m\)", id="tyre-not-a-length"),
    pytest.param(lambda: limits.tyre_load(passive(), W, tyre="wheel"), KeyError, "no output 'wheel'", id="tyre-unknown"),
    pytest.param(lambda: limits.tyre_load(passive().A, W), TypeError, "closed_loop must be a ClosedLoop", id="tyre-not-cl"),
    pytest.param(lambda: limits.tyre_load(passive(), W, g=-9.81), ValueError, "g must be finite and positive",
                 id="tyre-g-negative"),
    pytest.param(lambda: limits.lift_off_probability(-0.1), ValueError, "ratio .* must be nonnegative",
                 id="lift-off-negative"),
    pytest.param(lambda: limits.lift_off_probability(np.nan), ValueError, "must be finite", id="lift-off-nan"),
    pytest.param(lambda: limits.exceedance_probability(0.01, 0.0), ValueError, "limit must be positive",
                 id="exceedance-limit-zero"),
    pytest.param(lambda: limits.exceedance_probability(-0.01, 0.1), ValueError, "rms must be nonnegative",
                 id="exceedance-rms-negative"),
    pytest.param(lambda: limits.exceedance_probability(np.ones(2), np.ones(3)), ValueError,
                 r"rms \(2,\) and limit \(3,\) must broadcast", id="exceedance-shapes"),
    pytest.param(lambda: limits.travel_exceedance(active(), W, {"suspension_stroke": -0.1}), ValueError,
                 "limit must be positive", id="travel-limit-negative"),
    pytest.param(lambda: limits.travel_exceedance(active(), W, {"actuator_force": 100.0}), ValueError,
                 r"output 'actuator_force' is in N, not a travel \(m\)", id="travel-not-a-length"),
    pytest.param(lambda: limits.travel_exceedance(active(), W, {}), TypeError, "limits must be a non-empty dict",
                 id="travel-empty"),
    pytest.param(lambda: limits.travel_exceedance(active(), W, [("suspension_stroke", 0.1)]), TypeError,
                 "limits must be a non-empty dict", id="travel-list"),
    pytest.param(lambda: limits.travel_exceedance(active(), W, {"stroke": 0.1}), KeyError, "no output 'stroke'",
                 id="travel-unknown"),
    pytest.param(lambda: limits.travel_exceedance(active(), None, {"suspension_stroke": 0.1}), TypeError,
                 r"W \(road-velocity intensity", id="travel-W-missing"),
    # --- any model: cars, shaped roads, delayed and hand-made loops
    pytest.param(lambda: limits.static_equilibrium(_edited(car(), _free_front_wheel)), ValueError,
                 "half_car: no static equilibrium: a body is not held by springs", id="static-car-free-wheel"),
    pytest.param(lambda: limits.static_equilibrium(_edited(car("full_car"), _loose_road)), ValueError,
                 r"full_car: with a shaped road \('w0'\) its last 4 states must be the road elevations",
                 id="static-shaped-road-broken"),
    pytest.param(lambda: limits.static_equilibrium(_edited(car(), _mixed_units)), ValueError,
                 "a uniform translation of the vehicle moves its states by .* not by 1 or 0.*not all in one unit",
                 id="static-velocity-units-mixed"),
    pytest.param(lambda: limits.static_equilibrium(_edited(car(), _extra_state)), ValueError,
                 "must all act on its N = 9 states .* C has 8", id="static-extra-state"),
    pytest.param(lambda: interop.to_control(_edited(car(), _extra_state)), ValueError,
                 "must all act on its N = 9 states .* C has 8", id="interop-extra-state"),
    pytest.param(lambda: limits.tyre_load(car(), W, tyre="tyre_deflection"), KeyError,
                 "half_car: no output 'tyre_deflection'", id="tyre-car-unknown-name"),
    pytest.param(lambda: limits.tyre_load(car(), W, tyre=[]), TypeError,
                 "tyre must be an output name or a non-empty sequence", id="tyre-empty-list"),
    pytest.param(lambda: limits.tyre_load(car(), W, tyre=("tyre_front", 3)), TypeError,
                 "tyre must be an output name or a non-empty sequence", id="tyre-list-not-str"),
    pytest.param(lambda: limits.tyre_load(car(), W, tyre=3), TypeError, r"tyre must be an output name \(str\)",
                 id="tyre-int"),
    pytest.param(lambda: limits.tyre_outputs(car(), ms=1.0), TypeError, r"parameters \(ms\) are only for a model",
                 id="tyre-outputs-params-for-loop"),
]

CASES += [
    pytest.param(lambda: limits.check_travel(active(), W, {"sprung_acceleration": 0.08}), ValueError,
                 "limits: output 'sprung_acceleration' is in m/s\\^2, not a travel", id="check-travel-not-a-travel"),
    pytest.param(lambda: limits.check_travel(active(), W, {"absorber_stroke": -0.08}), ValueError,
                 r"limits\['absorber_stroke'\] must be a positive travel", id="check-travel-negative-limit"),
    pytest.param(lambda: limits.check_travel(active(), W, {}), TypeError, "limits must be a non-empty dict",
                 id="check-travel-empty"),
    pytest.param(lambda: limits.check_travel(active(), W, {"absorber_stroke": 0.08}, sigma=0), ValueError,
                 r"sigma \(the travel in r.m.s.\) must be finite and positive", id="check-travel-sigma"),
    pytest.param(lambda: limits.check_travel(active(), None, {"absorber_stroke": 0.08}), TypeError,
                 "W .* is required", id="check-travel-no-W"),
]
