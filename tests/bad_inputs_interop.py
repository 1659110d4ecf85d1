"""Bad inputs of the python-control and SciPy export (avabsorber.vehicle.interop).

Collected by tests/test_bad_inputs.py.  Nothing expensive at import time: the
designs are built on first use (and cached).
"""

import numpy as np
import pytest

from avabsorber.vehicle import interop
from helpers import paper_absorber, paper_passive as passive, paper_passive_pair as batch

CASES = [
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
]
