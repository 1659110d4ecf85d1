"""Bad inputs of issue 11's building blocks: ISO 2631 weightings, interop, tyre load and travel limits.

Collected by tests/test_bad_inputs.py.  Nothing expensive at import time: the
designs are built on first use (and cached).
"""

from functools import lru_cache

import numpy as np
import pytest

import avabsorber as av
from avabsorber.vehicle import interop, iso2631 as iso, limits
from helpers import WEIGHTS_ACTIVE, WEIGHTS_PASSIVE, paper_absorber

W = 1e-3


@lru_cache(maxsize=None)
def passive():
    return av.passive_design("absorber", **paper_absorber(), **WEIGHTS_PASSIVE)


@lru_cache(maxsize=None)
def active():
    return av.lqr_design("absorber", **paper_absorber(), **WEIGHTS_ACTIVE)


@lru_cache(maxsize=None)
def shaped():
    return iso.frequency_shaped_lqr("absorber", **paper_absorber(), **WEIGHTS_ACTIVE)


@lru_cache(maxsize=None)
def batch():
    c = av.damping_from_ratio(np.array([0.2, 0.6]), 454.5, 27625.0)
    return av.passive_design("absorber", **paper_absorber(c), **WEIGHTS_PASSIVE)


@lru_cache(maxsize=None)
def failed():
    """Two LQR designs whose member 1 failed (NaN, with its reason), as a failing solve leaves them.

    Made to fail here rather than by a hard problem: what the solver can solve
    changes as it improves (rho3 = 0 used to fail and now solves), while what is
    tested is that a failed member is refused downstream, by name.
    """
    import dataclasses

    from avabsorber.numerics.outcome import BatchOutcome

    cl = av.lqr_design("absorber", **paper_absorber(), rho1=5e4, rho2=5e3, rho3=np.array([1e-5, 2e-5]))
    bad = np.array([False, True])
    nan = lambda M: np.where(bad.reshape((2,) + (1,) * (M.ndim - 1)), np.nan, M)  # noqa: E731
    return dataclasses.replace(cl, A=nan(cl.A), C=nan(cl.C), G=nan(cl.G), errors="nan",
                               outcome=BatchOutcome(bad, {(1,): "the Riccati equation could not be solved"}))


@lru_cache(maxsize=None)
def car(name="half_car"):
    from helpers import base_values, weights

    return av.passive_design(name, **base_values(name), **weights(name, False))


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
    # --- weightings
    pytest.param(lambda: iso.get_weighting("Wz"), ValueError, "weighting must be one of Wk, Wd, Wf", id="weighting-unknown"),
    pytest.param(lambda: iso.get_weighting(None), ValueError, "weighting must be one of.*got None", id="weighting-none"),
    pytest.param(lambda: iso.weighting_filter("wk"), ValueError, "weighting must be one of", id="weighting-case"),
    pytest.param(lambda: iso.weighting_response("Wk", -1.0), ValueError, "f .frequencies, Hz. must be nonnegative",
                 id="response-negative-f"),
    pytest.param(lambda: iso.weighting_response("Wk", np.nan), ValueError, "f .frequencies, Hz. must be finite",
                 id="response-nan-f"),
    pytest.param(lambda: iso.weighting_response("Wk", "5"), TypeError, "f .frequencies, Hz. must be a real array",
                 id="response-string-f"),
    pytest.param(lambda: iso.weighting_response("Wk", 1j), TypeError, "must be a real array; got complex",
                 id="response-complex-f"),
    # --- append_weighting
    pytest.param(lambda: iso.append_weighting(np.eye(2), np.ones((2, 1)), np.ones((1, 2)), 1), ValueError,
                 r"output must be a row index of C \(an integer in \[0, 1\)\); got 1", id="append-row-out-of-range"),
    pytest.param(lambda: iso.append_weighting(np.eye(2), np.ones((2, 1)), np.ones((1, 2)), True), ValueError,
                 "output must be a row index of C", id="append-row-bool"),
    pytest.param(lambda: iso.append_weighting(np.eye(2), np.ones((2, 1)), np.ones((1, 2)), "a"), ValueError,
                 "output must be a row index of C", id="append-row-name"),
    pytest.param(lambda: iso.append_weighting(np.eye(2), np.ones((3, 1)), np.ones((1, 2)), 0), ValueError,
                 r"B must have shape \(\.\.\., 2, q\)", id="append-B-shape"),
    pytest.param(lambda: iso.append_weighting(np.eye(2), np.ones((2, 1)), np.ones((1, 3)), 0), ValueError,
                 r"C must have shape \(\.\.\., p, 2\)", id="append-C-shape"),
    pytest.param(lambda: iso.append_weighting(np.eye(2), np.ones((2, 1)), np.ones((1, 2)), 0, D=np.ones((1, 2))),
                 ValueError, r"D must have shape \(\.\.\., 1, 1\)", id="append-D-shape"),
    pytest.param(lambda: iso.append_weighting(np.ones((2, 3)), np.ones((2, 1)), np.ones((1, 2)), 0), ValueError,
                 r"A must have shape \(\.\.\., n, n\)", id="append-A-not-square"),
    pytest.param(lambda: iso.append_weighting(np.eye(2), np.ones((2, 1)), np.ones((1, 2)), 0, weighting="W1"),
                 ValueError, "weighting must be one of", id="append-weighting-unknown"),
    # --- weight_output and weighted_rms
    pytest.param(lambda: iso.weight_output(passive(), "suspension_stroke"), ValueError,
                 r"output 'suspension_stroke' is in m, not an acceleration \(m/s\^2\)", id="weight-not-acceleration"),
    pytest.param(lambda: iso.weight_output(passive(), "nope"), KeyError, "no output 'nope'", id="weight-unknown-output"),
    pytest.param(lambda: iso.weight_output(passive(), 0), TypeError, "output must be an output name", id="weight-output-int"),
    pytest.param(lambda: iso.weight_output(passive().A, "sprung_acceleration"), TypeError,
                 "closed_loop must be a ClosedLoop", id="weight-not-closed-loop"),
    pytest.param(lambda: iso.weighted_rms(passive(), None), TypeError, r"W \(road-velocity intensity, m\^2/s\) is required",
                 id="a_w-W-missing"),
    pytest.param(lambda: iso.weighted_rms(passive(), -1.0), ValueError, "W .noise intensity. must be finite and nonnegative",
                 id="a_w-W-negative"),
    pytest.param(lambda: iso.weighted_rms(passive(), W, errors="ignore"), ValueError, 'errors must be "raise" or "nan"',
                 id="a_w-errors"),
    pytest.param(lambda: iso.weighted_rms(passive(), W, return_outcome="yes"), TypeError,
                 "return_outcome must be True or False", id="a_w-return-outcome"),
    pytest.param(lambda: iso.weighted_rms(batch(), np.ones(3) * W), ValueError,
                 r"broadcast|batch shapes do not broadcast", id="a_w-W-batch-mismatch"),
    pytest.param(lambda: iso.weighted_rms(failed(), W, errors="raise"), ValueError,
                 "weighted_rms: the design failed at batch index 1; pass errors='nan'", id="a_w-failed-design"),
    pytest.param(lambda: iso.frequency_shaped_lqr("absorber", **paper_absorber(), rho1=5e4, rho2=5e3, rho3=0.0),
                 ValueError, "R must be symmetric positive definite", id="shaped-R-zero"),
    # --- time histories
    pytest.param(lambda: iso.filter_signal(np.ones(10), 0.0), ValueError, "dt must be finite and positive",
                 id="filter-dt-zero"),
    pytest.param(lambda: iso.filter_signal(np.ones(10), 1e-3, method="euler"), ValueError,
                 'method must be "zoh".*or "bilinear"', id="filter-method"),
    pytest.param(lambda: iso.filter_signal(np.ones(10) * np.nan, 1e-3), ValueError, "signal must be finite",
                 id="filter-nan"),
    pytest.param(lambda: iso.filter_signal(3.0, 1e-3), ValueError, "signal must have at least 1 dimensions",
                 id="filter-scalar"),
    pytest.param(lambda: iso.filter_signal(np.ones((2, 0)), 1e-3), ValueError, "at least one sample",
                 id="filter-empty"),
    pytest.param(lambda: iso.filter_signal([1, None, 2], 1e-3), TypeError, "signal must be a real array",
                 id="filter-none-inside"),
    pytest.param(lambda: iso.signal_rms(np.ones(10), 1e-3, burn_in=1.0), ValueError, "burn_in must leave at least 2",
                 id="signal-rms-burn-in"),
    pytest.param(lambda: iso.signal_rms(np.ones(10), 1e-3, burn_in=-1.0), ValueError, "burn_in must be nonnegative",
                 id="signal-rms-burn-in-negative"),
    # --- frequency-shaped LQR
    pytest.param(lambda: iso.frequency_shaped_lqr("conventional", **{k: v for k, v in paper_absorber().items()
                                                                     if k in ("ms", "mn", "k", "c", "kp")},
                                                  rho1=1.0, rho2=1.0),
                 ValueError, "the model has no actuator", id="shaped-no-actuator"),
    pytest.param(lambda: iso.frequency_shaped_lqr("absorber", "absorber_stroke", **paper_absorber(), **WEIGHTS_ACTIVE),
                 ValueError, "not an acceleration", id="shaped-not-acceleration"),
    pytest.param(lambda: iso.frequency_shaped_lqr("absorber", **paper_absorber(), rho1=1.0, rho2=1.0),
                 TypeError, "missing parameter or weight 'rho3'", id="shaped-missing-weight"),
    pytest.param(lambda: iso.frequency_shaped_lqr("absorber", weighting="Wq", **paper_absorber(), **WEIGHTS_ACTIVE),
                 ValueError, "weighting must be one of", id="shaped-weighting"),
    pytest.param(lambda: shaped().J(None), TypeError, "W .road-velocity intensity, m\\^2/s. is required",
                 id="shaped-J-W-missing"),
    pytest.param(lambda: shaped().J_of_gain(np.ones((1, 5)), W), ValueError,
                 r"G must have shape \(\.\.\., 1, 6\) \(plant states\) or \(\.\.\., 1, 14\)", id="shaped-gain-shape"),
    pytest.param(lambda: shaped().J_of_gain(np.eye(1, 6, 5) * -3e3, W), av.NotStableError, "Hurwitz",
                 id="shaped-gain-unstable"),
    # --- interop
    pytest.param(lambda: interop.to_control(batch()), ValueError, r"batch of shape \(2,\) \(2 members\): pass member=",
                 id="interop-batch-no-member"),
    pytest.param(lambda: interop.to_control(batch(), member=5), IndexError, r"member 5 is out of range for the batch "
                 r"shape \(2,\)", id="interop-member-range"),
    pytest.param(lambda: interop.to_control(batch(), member=1.0), TypeError, "member must be None, 'all', an integer",
                 id="interop-member-float"),
    pytest.param(lambda: interop.to_control(batch(), member="first"), TypeError, "member must be None, 'all'",
                 id="interop-member-string"),
    pytest.param(lambda: interop.to_control(batch(), member=True), TypeError, "member must be None, 'all'",
                 id="interop-member-bool"),
    pytest.param(lambda: interop.to_control(np.eye(2)), TypeError, "system must be a model .* a ClosedLoop",
                 id="interop-not-a-system"),
    pytest.param(lambda: interop.to_control(passive(), ms=1.0), TypeError, r"parameters \(ms\) are only for a model",
                 id="interop-params-for-closed-loop"),
    pytest.param(lambda: interop.to_scipy("absorber", ms=1.0), TypeError, "missing parameter", id="interop-model-missing"),
    pytest.param(lambda: interop.to_scipy("no_such_model"), ValueError, "model must be one of", id="interop-model-unknown"),
    pytest.param(lambda: interop.to_scipy("absorber", **dict(paper_absorber(), kp=-1.0)), ValueError,
                 "kp must be finite and positive", id="interop-model-bad-value"),
    # --- static equilibrium, tyre load, travel
    pytest.param(lambda: limits.static_equilibrium("absorber", g=0.0, **paper_absorber()), ValueError,
                 "g must be finite and positive", id="static-g-zero"),
    pytest.param(lambda: limits.static_equilibrium("absorber", g="9.81", **paper_absorber()), TypeError,
                 "g must be a real number", id="static-g-string"),
    pytest.param(lambda: limits.static_equilibrium("absorber"), TypeError, "missing parameter", id="static-missing"),
    pytest.param(lambda: limits.static_equilibrium(passive(), ms=1.0), TypeError, r"parameters \(ms\) are only for a model",
                 id="static-params-for-closed-loop"),
    pytest.param(lambda: limits.static_equilibrium(None), TypeError, "model must be a catalogue name", id="static-none"),
    pytest.param(lambda: limits.static_equilibrium(failed()), ValueError, "the design failed at batch index 1",
                 id="static-failed-design"),
    pytest.param(lambda: limits.tyre_load(failed(), W), ValueError, "the design failed at batch index 1",
                 id="tyre-failed-design"),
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
                 "the closed loop has 9 states and 2 inputs, not the model's 8 and 2", id="static-extra-state"),
    pytest.param(lambda: interop.to_control(_edited(car(), _extra_state)), ValueError,
                 "the closed loop has 9 states.*their names are unknown", id="interop-extra-state"),
    pytest.param(lambda: limits.tyre_load(car(), W), KeyError, "half_car: no output 'tyre_deflection'",
                 id="tyre-car-default-name"),
    pytest.param(lambda: limits.tyre_load(car(), W, tyre=[]), TypeError,
                 "tyre must be an output name or a non-empty sequence", id="tyre-empty-list"),
    pytest.param(lambda: limits.tyre_load(car(), W, tyre=("tyre_front", 3)), TypeError,
                 "tyre must be an output name or a non-empty sequence", id="tyre-list-not-str"),
    pytest.param(lambda: limits.tyre_load(car(), W, tyre=3), TypeError, r"tyre must be an output name \(str\)",
                 id="tyre-int"),
    pytest.param(lambda: limits.tyre_outputs(car(), ms=1.0), TypeError, r"parameters \(ms\) are only for a model",
                 id="tyre-outputs-params-for-loop"),
    pytest.param(lambda: iso.weighted_rms(car(), W, "heave_acceleration", "We"), ValueError,
                 r"output 'heave_acceleration' is in m/s\^2, not an angular acceleration \(rad/s\^2\): We",
                 id="weight-we-on-heave"),
    pytest.param(lambda: iso.weighted_rms(car(), W, "pitch_acceleration", "Wk"), ValueError,
                 r"output 'pitch_acceleration' is in rad/s\^2, not an acceleration \(m/s\^2\).*rad/s\^2 with We",
                 id="weight-wk-on-pitch"),
]
