"""Bad inputs of the Kalman filter (avabsorber.numerics.kalman) and the LQG designs (avabsorber.vehicle.lqg).

Collected by tests/test_bad_inputs.py.  Nothing expensive at import time: designs are built on first use
(and cached).
"""

from functools import lru_cache

import numpy as np
import pytest

from avabsorber.numerics import intensity_matrix  # cheap: numerics is loaded by helpers already
from avabsorber.numerics.kalman import NotDetectableError
from helpers import WEIGHTS_ACTIVE, failed_lqg_design as _failed_lqg, paper_absorber


def _kalman():
    from avabsorber.numerics import kalman

    return kalman


def _lqg():
    from avabsorber.vehicle import lqg

    return lqg


@lru_cache(maxsize=None)
def _lqg_design():
    return _lqg().lqg_design("absorber", {"sprung_acceleration": 1e-4, "suspension_stroke": 1e-9}, 1e-3,
                             **paper_absorber(), **WEIGHTS_ACTIVE)


# a stable 2-state plant with one sensor, for the filter
_A = np.array([[-1.0, 1.0], [0.0, -2.0]])
_G = np.eye(2)
_C = np.array([[1.0, 0.0]])
_W = 1.0  # a scalar intensity on each of the 2 process noises
_V = 1.0


def lqe(**changes):
    args = dict(A=_A, G=_G, C=_C, W=_W, V=_V)
    args.update(changes)
    return lambda: _kalman().lqe(**args)


def lqg(sensors=None, W=1e-3, **changes):
    values = dict(paper_absorber(), **WEIGHTS_ACTIVE)
    values.update(changes)
    sensors = {"sprung_acceleration": 1e-4} if sensors is None else sensors
    return lambda: _lqg().lqg_design("absorber", sensors, W, **values)


CASES = [
    # --- numerics.kalman.lqe ---
    pytest.param(lqe(A=None), TypeError, "A must be a real array; got None", id="lqe-A-none"),
    pytest.param(lqe(A=np.ones((2, 3))), ValueError, r"A must have shape \(\.\.\., n, n\)", id="lqe-A-not-square"),
    pytest.param(lqe(A=_A + 0j), TypeError, "A must be a real array; got complex", id="lqe-A-complex"),
    pytest.param(lqe(A=np.array([[np.nan, 0.0], [0.0, -1.0]])), ValueError, "A must be finite", id="lqe-A-nan"),
    pytest.param(lqe(G=np.ones((3, 1))), ValueError, r"G must have shape \(\.\.\., 2, q\)", id="lqe-G-rows"),
    pytest.param(lqe(C=np.ones((1, 3))), ValueError, r"C must have shape \(\.\.\., p, 2\)", id="lqe-C-cols"),
    pytest.param(lqe(C=np.ones((0, 2))), ValueError, "p >= 1 sensors", id="lqe-C-no-sensor"),
    pytest.param(lqe(W=intensity_matrix(np.eye(3))), ValueError, r"W \(intensity matrix\) must be 2 x 2 for the 2 disturbance",
                 id="lqe-W-shape"),
    pytest.param(lqe(V=intensity_matrix(np.eye(2))), ValueError, r"V \(intensity matrix\) must be 1 x 1 for the 1 disturbance",
                 id="lqe-V-shape"),
    pytest.param(lqe(S=np.ones((1, 1))), ValueError, r"S must have shape \(\.\.\., 2, 1\)", id="lqe-S-shape"),
    pytest.param(lqe(W=np.eye(2)), ValueError,
                 r"W of shape \(2, 2\) is ambiguous for the 2 disturbances: .*pass W=intensity_matrix\(W\) .*"
                 r"or the scalar intensities along axes", id="lqe-W-square-ambiguous"),
    pytest.param(lqe(A=np.stack([_A] * 3), W=np.stack([np.eye(2)] * 3)), ValueError,
                 r"W of shape \(3, 2, 2\) is ambiguous", id="lqe-W-stacked-squares-ambiguous"),
    pytest.param(lqe(C=np.eye(2), V=np.eye(2)), ValueError,
                 r"V of shape \(2, 2\) is ambiguous for the 2 disturbances: .*pass V=intensity_matrix\(V\)",
                 id="lqe-V-square-ambiguous"),
    pytest.param(lambda: intensity_matrix(np.array([[1.0, 0.5], [0.0, 1.0]])), ValueError,
                 r"W \(intensity matrix\) must be symmetric", id="lqe-W-asymmetric"),
    pytest.param(lqe(W=np.nan), ValueError, "W must be finite; it has NaN or inf", id="lqe-W-nan"),
    pytest.param(lqe(V=0.0), ValueError, "V .sensor noise intensity. must be positive definite", id="lqe-V-zero"),
    pytest.param(lqe(V=-1.0), ValueError, "must be positive definite", id="lqe-V-negative"),
    pytest.param(lqe(C=np.eye(2), V=intensity_matrix(np.ones((2, 2)))), ValueError, "positive definite",
                 id="lqe-V-singular"),
    pytest.param(lqe(W=-1.0), ValueError, "joint noise intensity .* must be positive semidefinite",
                 id="lqe-W-negative"),
    pytest.param(lqe(W=1e-6, S=np.array([[1.0], [0.0]])), ValueError, "the cross intensity S is larger",
                 id="lqe-S-too-large"),
    pytest.param(lqe(A=np.stack([_A, _A]), V=np.ones(3)), ValueError, "batch shapes do not broadcast",
                 id="lqe-batch"),
    pytest.param(lambda: _kalman().lqe(_A, _G, _C, _W, _V, rtol=-1.0), ValueError,
                 "rtol must be finite and positive", id="lqe-rtol"),
    pytest.param(lambda: _kalman().lqe(_A, _G, _C, _W, _V, errors="ignore"), ValueError,
                 'errors must be "raise" or "nan"', id="lqe-errors"),
    pytest.param(lambda: _kalman().lqe(_A, _G, _C, _W, _V, state_names=("a",)), ValueError,
                 "state_names must name the 2 states of A; got 1", id="lqe-state-names"),
    pytest.param(lqe(A=np.diag([0.5, -1.0]), C=np.array([[0.0, 1.0]])), NotDetectableError,
                 r"must be detectable: the sensors cannot see the mode at eigenvalue 0\.5", id="lqe-undetectable"),
    pytest.param(lqe(A=np.array([[0.0, 1.0], [-4.0, 0.0]]), C=np.array([[0.0, 0.0]])), NotDetectableError,
                 r"eigenvalue 0 \+/- 2j", id="lqe-undamped-blind"),
    pytest.param(lambda: _kalman().undetectable_modes(_A, np.ones((1, 3))), ValueError,
                 "A must be .n, n. and C .p, n. with n = 2", id="undetectable-modes-shapes"),
    # --- vehicle.lqg.lqg_design ---
    pytest.param(lambda: _lqg().lqg_design("conventional", {"suspension_stroke": 1e-9}, 1e-3, ms=1.0, mn=1.0,
                                           k=1.0, c=1.0, kp=1.0, rho1=0.0, rho2=0.0), ValueError,
                 "conventional: the model has no actuator", id="lqg-no-actuator"),
    pytest.param(lqg(sensors=["sprung_acceleration"]), TypeError, "sensors must be a mapping", id="lqg-sensors-list"),
    pytest.param(lqg(sensors={}), TypeError, "sensors must name at least one output or state", id="lqg-sensors-empty"),
    pytest.param(lqg(sensors={"sprung_accel": 1e-4}), ValueError, "absorber has no output, state or body point 'sprung_accel'",
                 id="lqg-sensor-unknown"),
    pytest.param(lqg(sensors={1: 1e-4}), TypeError, "sensors must name", id="lqg-sensor-not-str"),
    pytest.param(lqg(sensors={"sprung_acceleration": 0.0}), ValueError,
                 r"sensors\['sprung_acceleration'\] .* must be positive", id="lqg-noise-zero"),
    pytest.param(lqg(sensors={"sprung_acceleration": -1e-4}), ValueError, "must be positive", id="lqg-noise-negative"),
    pytest.param(lqg(sensors={"sprung_acceleration": np.nan}), ValueError, "must be finite", id="lqg-noise-nan"),
    pytest.param(lqg(sensors={"sprung_acceleration": None}), TypeError, "must be a real array; got None",
                 id="lqg-noise-none"),
    pytest.param(lqg(sensors={"sprung_acceleration": "1e-4"}), TypeError, "must be a real array; got string",
                 id="lqg-noise-string"),
    pytest.param(lqg(sensors={"sprung_acceleration": [1e-4, 1e-3], "x1": [1e-9, 1e-9, 1e-9]}), ValueError,
                 "the noise intensities do not broadcast", id="lqg-noise-broadcast"),
    pytest.param(lqg(sensors={"actuator_force": 1.0}), ValueError,
                 "'actuator_force' sees no state .* measures only the known control u", id="lqg-blind-sensor"),
    pytest.param(lqg(W=-1.0), ValueError, r"W \(noise intensity\) must be finite and nonnegative", id="lqg-W-negative"),
    pytest.param(lqg(W=None), TypeError, r"control='lqg' needs sensors= .* and W=", id="lqg-W-none"),
    pytest.param(lambda: _lqg().lqg_design("absorber", {"x1": 1e-9}, __import__("avabsorber").intensity_matrix(
        np.eye(2)), **paper_absorber(), **WEIGHTS_ACTIVE), ValueError, "must be 1 x 1 for the 1 disturbance",
                 id="lqg-W-matrix-size"),
    pytest.param(lambda: _lqg().lqg_design("absorber", {"x1": 1e-9}, 1e-3, **paper_absorber()), TypeError,
                 "absorber's cost needs its weights", id="lqg-missing-weights"),
    pytest.param(lqg(errors="skip"), ValueError, 'errors must be "raise" or "nan"', id="lqg-errors"),
    pytest.param(lambda: _lqg().lqg_design("absorber", {"x1": 1e-9}, 1e-3, rtol=0.0, **paper_absorber(),
                                           **WEIGHTS_ACTIVE), ValueError, "rtol must be finite and positive",
                 id="lqg-rtol"),
    pytest.param(lambda: _lqg_design().rms(W=-1.0), ValueError, "must be finite and nonnegative", id="lqg-rms-W"),
    pytest.param(lambda: _lqg_design().rms(W=np.ones(3)), ValueError, "broadcasts to the batch shape",
                 id="lqg-rms-W-batch"),
    pytest.param(lambda: _lqg_design().J(errors="x"), ValueError, 'errors must be "raise" or "nan"',
                 id="lqg-J-errors"),
    pytest.param(lambda: _lqg_design().state_covariance(return_outcome="yes"), TypeError,
                 "return_outcome must be True or False", id="lqg-return-outcome"),
    pytest.param(lambda: _failed_lqg().rms(errors="raise"), ValueError, r"rms: the design failed at batch "
                 r"index \(0, 0\)|rms: the design failed at batch index 0", id="lqg-failed-member-rms"),
]
