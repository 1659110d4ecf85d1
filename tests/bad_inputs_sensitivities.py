"""Bad inputs of the generated derivative functions and their Model wrappers.

Cheap at import: models are loaded inside the lambdas.
"""

import types

import numpy as np
import pytest

__all__ = ["CASES"]

_PAPER = dict(ms=454.5, mn=45.45, md=22.7, k=27625.0, c=2000.0, kp=221000.0, kd=1.3e3, cd=90.0)
_WEIGHTS = dict(rho1=5e4, rho2=5e3, rho3=1e-5)


def _model(name="absorber"):
    import avabsorber as av

    return av.load_model(name)


def _ss(wrt=None, **change):
    return _model().state_space_derivatives(wrt=wrt, **(_PAPER | change))


def _without_derivatives():
    import avabsorber as av

    source = _model().module
    module = types.ModuleType("old_absorber")
    for name in dir(source):
        if not name.endswith("_derivatives"):
            setattr(module, name, getattr(source, name))
    return av.Model(module)


CASES = [
    pytest.param(lambda: _ss(wrt=["ms", "mass"]), ValueError, r"wrt must be a sequence of names from ms, mn.*"
                 r"got 'mass', which is not one of them", id="wrt-unknown"),
    pytest.param(lambda: _ss(wrt=["kd", "cd", "kd"]), ValueError, r"each once; got 'kd' more than once",
                 id="wrt-duplicate"),
    pytest.param(lambda: _ss(wrt=["kd", 3]), TypeError, r"got the item 3 of type int", id="wrt-item-int"),
    pytest.param(lambda: _ss(wrt=[None]), TypeError, r"got the item None of type NoneType", id="wrt-item-none"),
    pytest.param(lambda: _ss(wrt=2), TypeError, r"wrt must be a sequence of names.*got int 2", id="wrt-number"),
    pytest.param(lambda: _ss(wrt={"kd", "cd"}), TypeError, r"got set", id="wrt-unordered-set"),
    pytest.param(lambda: _ss(wrt=b"kd"), TypeError, r"got bytes", id="wrt-bytes"),
    pytest.param(lambda: _ss(wrt={"kd": 1}), TypeError, r"got dict", id="wrt-dict"),
    pytest.param(lambda: _ss(wrt=["rho1"]), ValueError, r"state_space_derivatives: wrt .*got 'rho1', which is not one",
                 id="wrt-weight-in-state-space"),
    pytest.param(lambda: _model().cost_derivatives(wrt=["rho4"], **_PAPER, **_WEIGHTS), ValueError,
                 r"cost_derivatives: wrt must be a sequence of names from ms, .*rho3; got 'rho4'", id="wrt-cost-unknown"),
    pytest.param(lambda: _ss(ms=-1.0), ValueError, r"ms must be finite and positive \(mass, kg\); got -1.0",
                 id="negative-mass"),
    pytest.param(lambda: _ss(ms=1e-320), ValueError, r"state_space_derivatives: dA is not finite: ms = 1e-320",
                 id="tiny-mass-overflows"),
    pytest.param(lambda: _ss(kd=np.array([1e3, np.nan])), ValueError, r"kd must be finite and positive.*index \(1,\)",
                 id="nan-in-batch"),
    pytest.param(lambda: _ss(cd=1j), TypeError, r"cd must be a real number", id="complex-value"),
    pytest.param(lambda: _ss(c=np.ones(3), cd=np.ones(2)), ValueError, r"do not broadcast to one batch shape",
                 id="shapes-do-not-broadcast"),
    pytest.param(lambda: _model().state_space_derivatives(**_PAPER, mass=1.0), TypeError,
                 r"absorber: unknown parameter 'mass'; expected ms, mn", id="model-unknown-parameter"),
    pytest.param(lambda: _model().cost_derivatives(**_PAPER), TypeError,
                 r"absorber: missing parameter or weight 'rho1', 'rho2', 'rho3'", id="model-missing-weights"),
    pytest.param(lambda: _model("series_inerter").output_derivatives(
        ms=400.0, mn=40.0, k=2e4, b=4e10, c=1e3, kp=2e5), ValueError, r"mass matrix M .* ill-conditioned",
        id="ill-conditioned-mass-matrix"),
    pytest.param(lambda: _without_derivatives().state_space_derivatives(**_PAPER), AttributeError,
                 r"absorber: generated before state_space_derivatives\(\) existed; regenerate it",
                 id="module-without-derivatives"),
]
