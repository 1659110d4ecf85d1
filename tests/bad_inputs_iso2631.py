"""Bad inputs of the ISO 2631-1 weightings, weighted r.m.s., time-history filters and frequency-shaped LQR.

Collected by tests/test_bad_inputs.py.  Nothing expensive at import time: the
designs are built on first use (and cached).
"""

from functools import lru_cache

import numpy as np
import pytest

import avabsorber as av
from avabsorber.vehicle import iso2631 as iso
from helpers import WEIGHTS_ACTIVE, paper_absorber
from helpers import car_design as car, failed_lqr_pair as failed, paper_passive as passive
from helpers import paper_passive_pair as batch

W = 1e-3


@lru_cache(maxsize=None)
def shaped():
    return iso.frequency_shaped_lqr("absorber", **paper_absorber(), **WEIGHTS_ACTIVE)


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
                 TypeError, "missing weight\\(s\\) rho3", id="shaped-missing-weight"),
    pytest.param(lambda: iso.frequency_shaped_lqr("absorber", weighting="Wq", **paper_absorber(), **WEIGHTS_ACTIVE),
                 ValueError, "weighting must be one of", id="shaped-weighting"),
    pytest.param(lambda: shaped().J(None), TypeError, "J: the road intensity is required",
                 id="shaped-J-W-missing"),
    pytest.param(lambda: shaped().J_of_gain(np.ones((1, 5)), W), ValueError,
                 r"G must have shape \(\.\.\., 1, 6\) \(plant states\) or \(\.\.\., 1, 14\)", id="shaped-gain-shape"),
    pytest.param(lambda: shaped().J_of_gain(np.eye(1, 6, 5) * -3e3, W), av.NotStableError, "Hurwitz",
                 id="shaped-gain-unstable"),
    # --- outputs of a car: Wk on heave, We on pitch
    pytest.param(lambda: iso.weighted_rms(car(), W, "heave_acceleration", "We"), ValueError,
                 r"output 'heave_acceleration' is in m/s\^2, not an angular acceleration \(rad/s\^2\): We",
                 id="weight-we-on-heave"),
    pytest.param(lambda: iso.weighted_rms(car(), W, "pitch_acceleration", "Wk"), ValueError,
                 r"output 'pitch_acceleration' is in rad/s\^2, not an acceleration \(m/s\^2\).*rad/s\^2 with We",
                 id="weight-wk-on-pitch"),
]
