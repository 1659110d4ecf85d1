"""Bad inputs of the exact gradients (avabsorber.vehicle.gradient).

Collected by tests/test_bad_inputs.py.  Nothing expensive at import time: the
values are built on first use.
"""

from functools import cache

import numpy as np
import pytest
from helpers import WEIGHTS_ACTIVE, paper_absorber

from avabsorber.vehicle import gradient as gr


@cache
def values():
    return dict(paper_absorber(), **WEIGHTS_ACTIVE)


@cache
def two_road(name="half_car_absorbers"):
    from helpers import base_values

    from avabsorber import load_model

    weights = dict(rho0=1.0, **WEIGHTS_ACTIVE)
    return dict(base_values(name), **{k: weights[k] for k in load_model(name).weights})


def J(*args, **kwargs):
    return gr.J_gradient("absorber", *args, **{"W": 1.0, **values(), **kwargs})


def var(*args, **kwargs):
    return gr.variance_gradient("absorber", *args, **{"W": 1.0, **values(), **kwargs})


def weighted(**kwargs):
    return gr.weighted_variance_gradient("absorber", **{"W": 1.0, **values(), **kwargs})


CASES = [
    pytest.param(lambda: J(["k", "kq"]), ValueError, r"wrt must be .*names of absorber.*'kq', not among them",
                 id="gradient-wrt-unknown"),
    pytest.param(lambda: J(["k", "c", "k"]), ValueError, r"each once; got 'k' more than once",
                 id="gradient-wrt-duplicate"),
    pytest.param(lambda: J([]), ValueError, r"wrt must be a sequence .*; got none", id="gradient-wrt-empty"),
    pytest.param(lambda: J(3), TypeError, r"wrt must be a sequence .*; got int 3", id="gradient-wrt-number"),
    pytest.param(lambda: J({"k": 1}), TypeError, r"wrt must be a sequence .*; got dict", id="gradient-wrt-dict"),
    pytest.param(lambda: J(["k", 2]), TypeError, r"got the item 2 of type int", id="gradient-wrt-item-type"),
    pytest.param(lambda: J(control="hinf"), ValueError,
                 r"J_gradient: control must be one of 'passive', 'lqr', 'lqg', 'shaped', 'preview', 'skyhook', 'groundhook', 'hybrid', 'clipped_optimal'; got 'hinf'",
                 id="gradient-control-unknown"),
    pytest.param(lambda: J(control="lqr", design="lqr"), TypeError,
                 r"J_gradient: give control= only \(design= is its deprecated name\); got control='lqr' and design=",
                 id="gradient-control-and-design"),
    pytest.param(lambda: J(control="lqg"), TypeError, r"control='lqg' needs sensors", id="gradient-lqg-no-sensors"),
    pytest.param(lambda: J(sensors={"sprung_acceleration": 1e-3}), TypeError,
                 r"sensors are only used with control='lqg'", id="gradient-sensors-without-lqg"),
    pytest.param(lambda: J(control="preview", order=2), ValueError,
                 r"control='preview' needs delayed road contacts \(speed= or tracks= with a positive delay\)",
                 id="gradient-preview-without-delay"),
    pytest.param(lambda: gr.J_gradient("half_car_absorbers", W=1.0, control="preview", speed=20.0, **two_road()),
                 TypeError, r"control='preview' on delayed roads needs order=", id="gradient-preview-without-order"),
    pytest.param(lambda: gr.J_gradient("half_car_absorbers", W=1.0, control="lqg", speed=20.0,
                                       sensors={"heave_acceleration": 1e-3}, **two_road()), TypeError,
                 r"control='lqg' on delayed roads needs order=", id="gradient-lqg-delayed-without-order"),
    pytest.param(lambda: J(control="lqr", order=2), TypeError,
                 r"order= is the Pade order of a synthesis that needs one .*control='lqr'", id="gradient-order-unused"),
    pytest.param(lambda: gr.variance_gradient("half_car", W=1.0, speed=20.0, tracks=gr.RoadTracks((0, 0), [0.0, 0.1]),
                                              **two_road("half_car")), TypeError,
                 r"variance_gradient: give tracks= or speed=", id="gradient-tracks-and-speed"),
    pytest.param(lambda: gr.J_gradient("absorber", W=1.0, speed=20.0, **values()), ValueError,
                 r"absorber: the model does not record where its road contacts are", id="gradient-speed-one-road"),
    pytest.param(lambda: gr.variance_gradient("half_car_absorbers", W=1.0, control="lqr", speed=-1.0, **two_road()),
                 ValueError, r"V \(vehicle speed, m/s\) must be finite and positive; got -1", id="gradient-speed-negative"),
    pytest.param(lambda: J(W=None), TypeError, r"J_gradient: W \(road-velocity intensity, m\^2/s\) is required",
                 id="gradient-W-missing"),
    pytest.param(lambda: J(W=-1.0), ValueError, r"W \(noise intensity\) must be finite and nonnegative",
                 id="gradient-W-negative"),
    pytest.param(lambda: J(W=np.ones(3)), ValueError, r"W must be a scalar intensity .* broadcasts to the batch",
                 id="gradient-W-wrong-batch"),
    pytest.param(lambda: J(errors="ignore"), ValueError, r'errors must be "raise" or "nan"; got .ignore.',
                 id="gradient-errors-unknown"),
    pytest.param(lambda: J(k=-1.0), ValueError, r"\bk must be", id="gradient-negative-stiffness"),
    pytest.param(lambda: gr.J_gradient("absorber", W=1.0, **paper_absorber()), TypeError,
                 r"missing parameter or weight 'rho1', 'rho2', 'rho3'", id="gradient-weights-missing"),
    pytest.param(lambda: J(c=0.0, cd=0.0), ValueError, r"Hurwitz", id="gradient-undamped-passive"),
    pytest.param(lambda: J(c=np.array([2801.0, 0.0]), cd=np.array([90.0, 0.0])), ValueError,
                 r"Hurwitz.* at batch index 1", id="gradient-undamped-member-named"),
    pytest.param(lambda: gr.J_gradient("conventional", W=1.0, control="lqr", ms=454.5, mn=45.45, k=27625.0,
                                       c=2801.0, kp=221000.0, rho1=5e4, rho2=5e3), ValueError,
                 r"no actuator", id="gradient-lqr-without-actuator"),
    pytest.param(lambda: var(outputs=["sprung_acceleration", "ride"]), ValueError,
                 r"outputs must be a sequence of output names of absorber .*'ride', not among them",
                 id="gradient-outputs-unknown"),
    pytest.param(lambda: var(outputs=["tyre_deflection", "tyre_deflection"]), ValueError,
                 r"outputs .* each once; got 'tyre_deflection' more than once", id="gradient-outputs-duplicate"),
    pytest.param(lambda: var(outputs=[]), ValueError, r"outputs must be .*; got none", id="gradient-outputs-empty"),
    pytest.param(lambda: weighted(output="tyre_deflection"), ValueError,
                 r"output 'tyre_deflection' is in m, not an acceleration", id="gradient-weighted-not-acceleration"),
    pytest.param(lambda: weighted(weighting="Wz"), ValueError, r"weighting must be one of Wk, .*got 'Wz'",
                 id="gradient-weighting-unknown"),
    pytest.param(lambda: J(control="lqg", sensors={"sprung_acceleration": 0.0}), ValueError,
                 r"sensors\['sprung_acceleration'\] .* must be positive", id="gradient-lqg-noise-free-sensor"),
]


def _loop(**change):
    rng = np.random.default_rng(0)
    n, q, p, P = 3, 1, 2, 2
    parts = dict(A=-np.eye(n) + 0.1 * rng.normal(size=(n, n)), B1=rng.normal(size=(n, q)), C=rng.normal(size=(p, n)),
                 weights=np.ones(p), dA=np.zeros((P, n, n)), dB1=np.zeros((P, n, q)), dC=np.zeros((P, p, n)), W=1.0)
    parts.update(change)
    return gr.h2_cost_gradient(**parts)


CASES += [
    pytest.param(lambda: _loop(W=None), TypeError, r"h2_cost_gradient: W \(the noise intensity\) is required",
                 id="h2-gradient-no-W"),
    pytest.param(lambda: _loop(dA=np.zeros((2, 3, 4))), ValueError,
                 r"dA must have shape \(\.\.\., P, 3, 3\).*got \(2, 3, 4\)", id="h2-gradient-dA-shape"),
    pytest.param(lambda: _loop(dB1=np.zeros((3, 3, 1))), ValueError,
                 r"dB1 must have shape \(\.\.\., 2, 3, 1\).*got \(3, 3, 1\)", id="h2-gradient-P-differs"),
    pytest.param(lambda: _loop(dC=np.zeros((2, 2))), ValueError, r"dC must have at least 3 dimensions",
                 id="h2-gradient-dC-2d"),
    pytest.param(lambda: _loop(C=np.zeros((2, 4))), ValueError, r"C must have shape \(\.\.\., p, 3\)",
                 id="h2-gradient-C-columns"),
    pytest.param(lambda: _loop(weights=-np.ones(2)), ValueError, r"weights must be nonnegative",
                 id="h2-gradient-negative-weights"),
    pytest.param(lambda: _loop(dA=np.full((2, 3, 3), np.nan)), ValueError, r"dA must be finite",
                 id="h2-gradient-nan-derivative"),
    pytest.param(lambda: _loop(A=np.eye(3)), ValueError, r"A must be Hurwitz \(every eigenvalue with negative real part\)",
                 id="h2-gradient-unstable"),
    pytest.param(lambda: _loop(A=np.stack([-np.eye(3)] * 3), dA=np.zeros((4, 2, 3, 3))), ValueError,
                 r"batch shapes do not broadcast",
                 id="h2-gradient-batch-mismatch"),
]


# --- values that do not broadcast, ragged values, sensor noise of another batch shape


CASES += [
    # numpy's "shape mismatch ... arg 3 with shape (2, 2) and arg 4 with shape (3,)" named no value
    pytest.param(lambda: J(k=np.full((2, 2), 2e4), c=np.full(3, 2801.0)), ValueError,
                 r"do not broadcast to one batch shape: .*k \(2, 2\), c \(3,\)", id="gradient-values-broadcast"),
    pytest.param(lambda: var(k=np.full((2, 2), 2e4), c=np.full(3, 2801.0)), ValueError,
                 r"do not broadcast to one batch shape: .*k \(2, 2\), c \(3,\)", id="variance-values-broadcast"),
    # numpy's "setting an array element with a sequence ... inhomogeneous shape" named no value
    pytest.param(lambda: J(k=[2e4, [2e4, 3e4]]), TypeError, r"k must be a real number or an array of them",
                 id="gradient-ragged-value"),
    pytest.param(lambda: J(control="lqg", sensors={"sprung_acceleration": np.full(4, 1e-3)}, k=np.full(3, 2e4)),
                 ValueError, r"J_gradient: the sensor noise intensities must broadcast to the values' batch shape "
                 r"\(3,\); got sensors\['sprung_acceleration'\] \(4,\)", id="gradient-sensors-broadcast"),
]
