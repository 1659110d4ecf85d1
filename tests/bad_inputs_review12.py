"""Bad inputs found by the review of issue 12 (gradients, optimiser, Pareto): each refused by name.

Collected by tests/test_bad_inputs.py.  Nothing expensive at import time.
"""

from functools import cache

import numpy as np
import pytest


@cache
def _values():
    from helpers import WEIGHTS_ACTIVE, paper_absorber

    return dict(paper_absorber(), **WEIGHTS_ACTIVE)


def _J(design="passive", sensors=None, **change):
    from avabsorber.vehicle.gradient import J_gradient

    return J_gradient("absorber", W=1.0, design=design, sensors=sensors, **(_values() | change))


def _var(**change):
    from avabsorber.vehicle.gradient import variance_gradient

    return variance_gradient("absorber", W=1.0, **(_values() | change))


CASES = [
    # numpy's "shape mismatch ... arg 3 with shape (2, 2) and arg 4 with shape (3,)" named no value
    pytest.param(lambda: _J(k=np.full((2, 2), 2e4), c=np.full(3, 2801.0)), ValueError,
                 r"do not broadcast to one batch shape: .*k \(2, 2\), c \(3,\)", id="review12-gradient-values-broadcast"),
    pytest.param(lambda: _var(k=np.full((2, 2), 2e4), c=np.full(3, 2801.0)), ValueError,
                 r"do not broadcast to one batch shape: .*k \(2, 2\), c \(3,\)", id="review12-variance-values-broadcast"),
    # numpy's "setting an array element with a sequence ... inhomogeneous shape" named no value
    pytest.param(lambda: _J(k=[2e4, [2e4, 3e4]]), TypeError, r"k must be a real number or an array of them",
                 id="review12-gradient-ragged-value"),
    pytest.param(lambda: _J(design="lqg", sensors={"sprung_acceleration": np.full(4, 1e-3)}, k=np.full(3, 2e4)),
                 ValueError, r"J_gradient: the sensor noise intensities must broadcast to the values' batch shape "
                 r"\(3,\); got sensors\['sprung_acceleration'\] \(4,\)", id="review12-gradient-sensors-broadcast"),
]


def _optimise(**kwargs):
    from avabsorber.vehicle.optimisation import optimise

    return optimise("conventional", ["c"], None, "J", maxiter=1, ms=454.5, mn=45.45, k=27625.0, kp=221000.0,
                    c=2801.0, rho1=5e4, rho2=5e3, **kwargs)


CASES += [
    # numpy's "SeedSequence expects int or sequence of ints" and "expected non-negative integer"
    pytest.param(lambda: _optimise(starts=3, seed="x"), TypeError, r"seed must be a nonnegative integer or None; got 'x'",
                 id="review12-optimise-seed-str"),
    pytest.param(lambda: _optimise(starts=3, seed=-1), ValueError, r"seed must be a nonnegative integer or None; got -1",
                 id="review12-optimise-seed-negative"),
    pytest.param(lambda: _optimise(starts=3, seed=1.5), TypeError, r"seed must be a nonnegative integer or None; got 1.5",
                 id="review12-optimise-seed-float"),
]


def _pareto(**kwargs):
    from helpers import paper_absorber

    from avabsorber.apps.pareto import pareto_front

    return pareto_front("absorber", **({"W": 1.0} | kwargs), **paper_absorber())


def _nondominated(points):
    from avabsorber.apps.pareto import nondominated

    return nondominated(points)


CASES += [
    # numpy's "could not convert string to float: 'abc'"
    pytest.param(lambda: _pareto(weights="abc"), ValueError, r"weights must be nonnegative and finite, of shape \(M, 3\)",
                 id="review12-pareto-weights-str"),
    # a str was read as its characters: "absorber: no output 's'"
    pytest.param(lambda: _pareto(outputs="sprung_acceleration"), TypeError,
                 r"outputs must be a sequence of at least two output names of absorber; got str", id="review12-pareto-outputs-str"),
    # the docstring promised an IntensityMatrix; optimise's "W must be a finite real number" came after the
    # reference designs were built
    pytest.param(lambda: _pareto(W=None), TypeError, r"pareto_front: W \(road-velocity intensity, m\^2/s\) is required",
                 id="review12-pareto-W-none"),
    # a NaN row was "on the front"; a 1-D array raised numpy's IndexError
    pytest.param(lambda: _nondominated(np.array([[1.0, 2.0], [np.nan, 1.0]])), ValueError,
                 r"points must be a finite array of shape \(M, k\); got NaN or inf in row 1", id="review12-nondominated-nan"),
    pytest.param(lambda: _nondominated(np.array([1.0, 2.0])), ValueError,
                 r"points must be a finite array of shape \(M, k\); got shape \(2,\)", id="review12-nondominated-1d"),
]
