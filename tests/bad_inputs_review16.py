"""Bad inputs of the session-16 review (simulate_lti's blocked and step recursions): each refused by name.

Collected by tests/test_bad_inputs.py.  Nothing expensive at import time: every
case builds its arrays inside its lambda.  Each probe is run down both
recursions (the blocked one and the step-by-step one), since the choice
between them depends only on the problem's size.
"""

import numpy as np
import pytest


def _lti(A=((-1.0,),), B=((1.0,),), C=((1.0,),), d=None, dt=0.1, x0=None):
    """simulate_lti down the blocked recursion, then down the step recursion (both must refuse)."""
    from avabsorber.vehicle import simulate as sm

    d = np.ones((5, 1, 1)) if d is None else d
    saved = sm._BLOCKED_BELOW
    try:
        for below in (10**12, 0):  # everything blocked, then everything step by step
            sm._BLOCKED_BELOW = below
            sm.simulate_lti(A, B, C, d, dt, x0)
    finally:
        sm._BLOCKED_BELOW = saved


CASES = [
    pytest.param(lambda: _lti(A=np.array([[-1 + 0j]])), TypeError, r"A must be a real array; got complex",
                 id="review16-lti-complex-A"),
    pytest.param(lambda: _lti(d=np.ones((5, 1, 1)) + 0j), TypeError, r"d must be a real array; got complex",
                 id="review16-lti-complex-d"),
    pytest.param(lambda: _lti(x0=[1j]), TypeError, r"x0 must be a real array; got complex",
                 id="review16-lti-complex-x0"),
    pytest.param(lambda: _lti(d=np.ones((5, 1, 1), bool)), TypeError, r"d must be a real array; got boolean",
                 id="review16-lti-bool-d"),
    pytest.param(lambda: _lti(d=np.full((5, 1, 1), np.nan)), ValueError, r"d must be finite",
                 id="review16-lti-nan-d"),
    pytest.param(lambda: _lti(x0=[np.inf]), ValueError, r"x0 must be finite", id="review16-lti-inf-x0"),
    pytest.param(lambda: _lti(dt=0.0), ValueError, r"dt must be finite and positive; got 0\.0",
                 id="review16-lti-dt-zero"),
    pytest.param(lambda: _lti(dt=np.array(0.1)), TypeError, r"dt must be a real number",
                 id="review16-lti-dt-array"),
    pytest.param(lambda: _lti(d=np.ones((5, 1))), ValueError, r"d must have shape \(T, R, 1\); got \(5, 1\)",
                 id="review16-lti-d-without-R"),
    pytest.param(lambda: _lti(d=np.ones((5, 1, 2))), ValueError, r"d must have shape \(T, R, 1\); got \(5, 1, 2\)",
                 id="review16-lti-d-wrong-q"),
    pytest.param(lambda: _lti(A=np.full((2, 1, 1), -1.0), d=np.ones((5, 3, 1, 1))), ValueError,
                 r"d's design axes \(3,\) must equal the systems' batch shape \(2,\)", id="review16-lti-d-batch"),
    pytest.param(lambda: _lti(x0=[1.0, 2.0]), ValueError, r"x0 must have shape \(n,\), \(R, n\) or \(\*S, R, n\)",
                 id="review16-lti-x0-shape"),
    pytest.param(lambda: _lti(A=np.full((2, 1, 1), -1.0), C=np.ones((3, 1, 1)), d=np.ones((5, 2, 1, 1))),
                 ValueError, r"batch shapes do not broadcast: A \(2, 1, 1\), C \(3, 1, 1\)",
                 id="review16-lti-AC-batch"),
    pytest.param(lambda: _lti(B=((1.0,), (2.0,))), ValueError, r"B must have shape \(\.\.\., 1, q\)",
                 id="review16-lti-B-rows"),
    # an unstable system driven for long enough: refused by name down both recursions, never inf/NaN returned
    pytest.param(lambda: _lti(A=((1.0,),), d=np.ones((3000, 1, 1)), dt=1.0), ValueError,
                 r"the simulation overflowed: the states grow beyond floating-point range",
                 id="review16-lti-overflow"),
    pytest.param(lambda: _lti(A=np.array([[[-1.0]], [[1.0]]]), d=np.ones((3000, 2, 1, 1)), dt=1.0), ValueError,
                 r"the simulation overflowed at batch index 1:", id="review16-lti-overflow-names-member"),
]
