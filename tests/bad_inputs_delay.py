"""Bad inputs of the wheelbase delay and several roads (avabsorber.vehicle.delay, .decoupled).

Collected by tests/test_bad_inputs.py.  Nothing expensive at import time: the
designs are built on first use (and cached).
"""

from functools import lru_cache

import numpy as np
import pytest

import avabsorber as av
from avabsorber.numerics.lyapunov import NotStableError
from avabsorber.vehicle import delay as dl


@lru_cache(maxsize=None)
def half():
    from test_delay import passive

    return passive()


@lru_cache(maxsize=None)
def delayed():
    return dl.delayed_closed_loop(half(), tracks(), 3)


def tracks():
    return dl.wheelbase(15.0, 2.6, rear=(False, True))


def values():
    from test_delay import half_car_values

    return half_car_values(rho1=5e4, rho2=5e3)


def model():
    from avabsorber.vehicle.decoupled import decoupled_half_car

    return decoupled_half_car("conventional")


_UNSTABLE = np.array([[0.1, 1.0], [-1.0, 0.1]])

CASES = [
    # tracks
    pytest.param(lambda: dl.road_tracks("01", [0, 0]), TypeError, "track must be a sequence", id="tracks-str"),
    pytest.param(lambda: dl.road_tracks(3, [0]), TypeError, "track must be a sequence", id="tracks-int"),
    pytest.param(lambda: dl.road_tracks((0, -1), [0, 0]), ValueError, "nonnegative integers", id="tracks-negative"),
    pytest.param(lambda: dl.road_tracks((0, True), [0, 0]), ValueError, "nonnegative integers", id="tracks-bool"),
    pytest.param(lambda: dl.road_tracks((), []), ValueError, "non-empty", id="tracks-empty"),
    pytest.param(lambda: dl.road_tracks((0, 2), [0, 0]), ValueError, "no column is on track 1", id="tracks-gap"),
    pytest.param(lambda: dl.road_tracks((0, 0), [0, 0, 1]), ValueError, r"shape \(\.\.\., 2\)", id="delay-length"),
    pytest.param(lambda: dl.road_tracks((0, 0), [0, -0.1]), ValueError, "delay must be nonnegative",
                 id="delay-negative"),
    pytest.param(lambda: dl.road_tracks((0, 0), [0, np.nan]), ValueError, "delay .* must be finite", id="delay-nan"),
    pytest.param(lambda: dl.road_tracks((0, 0), None), TypeError, "delay .* got None", id="delay-none"),
    pytest.param(lambda: dl.road_tracks((0, 0), [0, 1j]), TypeError, "complex", id="delay-complex"),
    pytest.param(lambda: dl.wheelbase(0.0, 2.6, rear=(False, True)), ValueError, "V .* positive", id="wheelbase-V"),
    pytest.param(lambda: dl.wheelbase(10.0, -1.0, rear=(False, True)), ValueError, "L .* positive",
                 id="wheelbase-L"),
    pytest.param(lambda: dl.wheelbase(10.0, 2.6, rear="rear"), TypeError, "rear must be a non-empty sequence",
                 id="wheelbase-rear-str"),
    pytest.param(lambda: dl.wheelbase(10.0, 2.6, rear=(0, 1)), TypeError, "rear must hold bools",
                 id="wheelbase-rear-int"),
    pytest.param(lambda: dl.wheelbase([10.0, 20.0], [1.0, 2.0, 3.0], rear=(False, True)), ValueError,
                 "must broadcast", id="wheelbase-broadcast"),
    pytest.param(lambda: dl.left_right_intensity(1.0, 1.5), ValueError, r"correlation must lie in \[-1, 1\]",
                 id="left-right-correlation"),
    pytest.param(lambda: dl.left_right_intensity(-1.0, 0.0), ValueError, "W .* nonnegative", id="left-right-W"),
    # Pade
    pytest.param(lambda: dl.pade(0.0, 3), ValueError, "tau .* positive", id="pade-tau-zero"),
    pytest.param(lambda: dl.pade(0.1, 0), ValueError, "order .* positive integer", id="pade-order-zero"),
    pytest.param(lambda: dl.pade(0.1, 17), ValueError, "at most 16", id="pade-order-large"),
    pytest.param(lambda: dl.pade(0.1, 2.0), ValueError, "order .* integer", id="pade-order-float"),
    pytest.param(lambda: dl.pade(0.1, True), ValueError, "order .* integer", id="pade-order-bool"),
    pytest.param(lambda: dl.pade_error([-1.0], 0.1, 2), ValueError, "omega must be .* nonnegative",
                 id="pade-error-omega"),
    pytest.param(lambda: dl.pade_augment(np.eye(2) * -1, np.ones((2, 2)),
                                         dl.road_tracks((0, 0), [[0, 0.1], [0, 0.0]]), 2),
                 ValueError, "column 1 is delayed in some members and not in others", id="augment-mixed-zero"),
    pytest.param(lambda: dl.pade_augment(-np.eye(2), np.ones((2, 3)), tracks(), 2), ValueError,
                 "tie the 3 disturbance column", id="augment-columns"),
    pytest.param(lambda: dl.pade_augment(-np.eye(2), np.ones((2, 2)), (0, 0), 2), TypeError,
                 "tracks must be a RoadTracks", id="augment-tracks-type"),
    pytest.param(lambda: dl.pade_augment(-np.eye(2), np.ones((3, 2)), tracks(), 2), ValueError,
                 r"B1 must have shape \(\.\.\., 2, r\)", id="augment-B1-rows"),
    # exact responses
    pytest.param(lambda: dl.tie_response(None, [1.0], tracks()), TypeError, "H must be .* got None",
                 id="tie-H-none"),
    pytest.param(lambda: dl.tie_response(np.ones((3, 1, 2)), [1.0, 2.0], tracks()), ValueError,
                 "F = 2 frequencies", id="tie-H-frequencies"),
    pytest.param(lambda: dl.tie_response(np.full((1, 1, 2), np.nan), [1.0], tracks()), ValueError,
                 "H must be finite", id="tie-H-nan"),
    pytest.param(lambda: dl.tie_response(np.array([[["a", "b"]]]), [1.0], tracks()), TypeError,
                 "real or complex array", id="tie-H-str"),
    pytest.param(lambda: dl.delayed_frequency_response(delayed(), [1.0], tracks()), TypeError,
                 "has its own delayed tracks", id="response-two-tracks"),
    pytest.param(lambda: dl.delayed_frequency_response("half car", [1.0], tracks()), TypeError,
                 "closed_loop must be a ClosedLoop", id="response-not-a-loop"),
    # exact covariance
    pytest.param(lambda: dl.delayed_state_covariance(_UNSTABLE, np.ones((2, 2)), dl.road_tracks((0, 0), [0, 0.1])),
                 NotStableError, "A must be Hurwitz", id="covariance-unstable"),
    pytest.param(lambda: dl.delayed_state_covariance(-np.eye(2), np.ones((2, 2)), dl.road_tracks((0, 1), [0, 0.1]),
                                                     np.eye(2)),
                 ValueError, "ambiguous", id="covariance-ambiguous-W"),
    pytest.param(lambda: dl.delayed_state_covariance(-np.eye(2), np.ones((2, 2)), tracks(), av.intensity_matrix(np.eye(2))),
                 ValueError, "must be 1 x 1", id="covariance-W-size"),
    pytest.param(lambda: dl.delayed_state_covariance(-np.eye(2), np.ones((2, 2)), tracks(), -1.0), ValueError,
                 "nonnegative", id="covariance-W-negative"),
    # closed loops and designs
    pytest.param(lambda: dl.delayed_closed_loop(delayed(), tracks(), 3), TypeError,
                 "closed_loop must be a passive or LQR ClosedLoop without delay", id="delayed-of-delayed"),
    pytest.param(lambda: dl.preview_lqr_design(model(), tracks(), 3, **values()), ValueError,
                 "no actuator", id="preview-passive-model"),
    pytest.param(lambda: dl.wheelbase_design(model(), 15.0, order=3, control="hinf", **values()), ValueError,
                 "control must be one of 'passive', 'lqr', 'lqg', 'shaped', 'preview', 'skyhook', 'groundhook', 'hybrid', 'clipped_optimal'; got 'hinf'", id="wheelbase-design-control"),
    pytest.param(lambda: dl.wheelbase_design(model(), 15.0, order=3, L=2.6, **values()), TypeError,
                 "give both L and rear", id="wheelbase-design-L-only"),
    pytest.param(lambda: dl.model_tracks("conventional", 15.0), ValueError,
                 "does not record where its road contacts are", id="model-tracks-no-positions"),
    pytest.param(lambda: dl.model_tracks(model(), 15.0, a=1.2), TypeError, "missing parameter 'b'",
                 id="model-tracks-lever-arm"),
    pytest.param(lambda: dl.model_tracks(model(), 15.0, a=1.2, b=-1.0), ValueError, "b .* positive",
                 id="model-tracks-negative-arm"),
    # simulation
    pytest.param(lambda: dl.simulate_delayed_road(delayed(), 1.0, -1e-3, 10), ValueError, "dt must be finite and positive",
                 id="simulate-dt"),
    pytest.param(lambda: dl.simulate_delayed_road(delayed(), 1.0, 1e-3, 0), ValueError, "steps must be a positive",
                 id="simulate-steps"),
    pytest.param(lambda: dl.simulate_delayed_road(delayed(), 1.0, 1e-3, 10, outputs="roll"), KeyError,
                 "no output 'roll'", id="simulate-output"),
    pytest.param(lambda: dl.simulate_delayed_road(delayed(), av.intensity_matrix(np.eye(2)), 1e-3, 10), ValueError,
                 "must be 1 x 1", id="simulate-W-size"),
    pytest.param(lambda: dl.simulate_delayed_road(delayed(), 1.0, 0.05, 10), ValueError, "too coarse",
                 id="simulate-coarse"),
    pytest.param(lambda: dl.simulate_delayed_lti(-np.eye(2), np.ones((2, 2)), np.eye(2), np.zeros((5, 1, 2)), tracks(), 0.01),
                 ValueError, r"d must have shape \(T, R, 1\)", id="simulate-lti-d"),
    # the decoupled half car
    pytest.param(lambda: __import__("avabsorber.vehicle.decoupled", fromlist=["x"]).decoupled_half_car(model()),
                 ValueError, "quarter must be a quarter-car model with parameter 'ms' and output 'sprung_acceleration'",
                 id="decoupled-not-a-quarter-car"),
    # a design at a speed, and sweeps over speed
    pytest.param(lambda: at_speed().rms(road=("iso", "C"), V=20.0), ValueError,
                 r"rms: V = 20.0 is not the speed of this design \(.*15.0.* m/s\), which fixes its wheelbase delay",
                 id="wiring-delayed-other-speed"),
    pytest.param(lambda: at_speed().exact_rms(), TypeError, r"rms: the road intensity is required",
                 id="wiring-delayed-exact-rms-no-W"),
    pytest.param(lambda: at_speed().exact_J(), TypeError, r"J: the road intensity is required",
                 id="wiring-delayed-exact-J-no-W"),
    pytest.param(lambda: at_speed().exact_state_covariance(), TypeError,
                 r"state_covariance: the road intensity is required", id="wiring-delayed-exact-X-no-W"),
    pytest.param(lambda: delayed().rms(road=("iso", "C")), TypeError, r"V \(vehicle speed, m/s\) is required with road",
                 id="wiring-delayed-no-speed-known"),
    pytest.param(lambda: at_speed().weighted_rms(1e-3, output="front_tyre_deflection"), ValueError,
                 r"output 'front_tyre_deflection' is in m, not an acceleration", id="wiring-delayed-weighted-not-acc"),
    pytest.param(lambda: at_speed().tyre_load(1e-3, tyre="pitch_acceleration"), ValueError,
                 r"tyre must be a length output \(m\)", id="wiring-delayed-tyre-not-length"),
    pytest.param(lambda: at_speed().travel_exceedance(1e-3, {}), TypeError, r"limits must be a non-empty dict",
                 id="wiring-delayed-travel-empty"),
    pytest.param(lambda: at_speed().travel_exceedance(1e-3, {"pitch_acceleration": 1.0}), ValueError,
                 r"limits: output 'pitch_acceleration' is in rad/s\^2, not a travel \(m\)", id="wiring-delayed-travel-unit"),
    pytest.param(lambda: at_speed().travel_exceedance(1e-3, {"front_suspension_stroke": -0.1}), ValueError,
                 r"limit must be positive", id="wiring-delayed-travel-negative"),
    pytest.param(lambda: av.sweep(model(), active=False, W=1e-3, V=np.array([10.0, -1.0]), **values()), ValueError,
                 r"V \(vehicle speed, m/s\) must be finite and positive", id="wiring-sweep-delayed-V-negative"),
    pytest.param(lambda: av.sweep(model(), active=False, W=1e-3, V=np.ones(3), **dict(values(), a=np.ones(2))),
                 ValueError, r"sweep values do not broadcast to one grid", id="wiring-sweep-delayed-V-shape"),
    pytest.param(lambda: av.sweep(model(), active=False, W=av.intensity_matrix(np.eye(2)), V=10.0, **values()),
                 ValueError, r"W \(intensity matrix\) must be 1 x 1 for the 1 disturbance", id="wiring-sweep-delayed-W-tracks"),
    pytest.param(lambda: av.sweep(active_model(), active=True, W=1e-3, V=10.0, control="preview", **active_values()),
                 TypeError, r"control='preview' needs order=", id="wiring-sweep-preview-no-order"),
    pytest.param(lambda: av.sweep(active_model(), active=True, W=1e-3, V=10.0, control="preview", order=99,
                                  **active_values()),
                 ValueError, r"order \(of the Pade approximant\) must be at most 16", id="wiring-sweep-preview-order-big"),
    pytest.param(lambda: av.sweep(model(), active=False, W=1e-3, V=10.0, errors="raise",
                                  **dict(values(), c_front=np.array([1000.0, 0.0]))),
                 NotStableError, r"sweep: failed at grid index 1: .*Hurwitz", id="wiring-sweep-delayed-undamped"),
]


@lru_cache(maxsize=None)
def at_speed():
    return dl.wheelbase_design(model(), 15.0, order=2, **values())


def active_model():
    from avabsorber.vehicle.decoupled import decoupled_half_car

    return decoupled_half_car("active_suspension")


def active_values():
    from test_delay import half_car_values

    return half_car_values(rho1=5e4, rho2=5e3, rho3=1e-5)
