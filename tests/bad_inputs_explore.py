"""Bad inputs of the interactive explorer (AREA=apps), as data for tests/test_bad_inputs.py.

Every argument is checked before anything is computed, so the cases that
build an explorer cost no design; the cases of ``update`` share one explorer
of the paper's absorber, made on first use.
"""

from functools import lru_cache

import pytest

from helpers import TABLE_1


def _explorer(*args, **kwargs):
    from avabsorber.apps.explore import Explorer

    return Explorer(*args, **kwargs)


@lru_cache(maxsize=None)
def _shared():
    return _explorer(points=5, frequencies=[1.0])


def _update(**changes):
    return _shared().update(**changes)


_CONVENTIONAL = dict(ms=TABLE_1["ms"], mn=TABLE_1["mn"], k=TABLE_1["k"], c=2801.0, kp=TABLE_1["kp"], rho1=5e4, rho2=5e3)
_INF = float("inf")

CASES = [
    pytest.param(lambda: _explorer(sliders=["kx"]), ValueError, r"sliders: 'kx' is no value of absorber; the sliders can be ms, mn",
                 id="explore-slider-unknown"),
    pytest.param(lambda: _explorer(sliders=["c"]), ValueError, r"sliders: 'c' .*xi stands for c",
                 id="explore-slider-c-with-xi"),
    pytest.param(lambda: _explorer(sliders="kd"), TypeError, r"sliders must be a sequence of names",
                 id="explore-sliders-str"),
    pytest.param(lambda: _explorer(sliders=[]), ValueError, r"sliders: give at least one", id="explore-sliders-empty"),
    pytest.param(lambda: _explorer(sliders={"kd": (1.0, _INF)}), ValueError,
                 r"sliders\['kd'\] must be a range \(low, high\) of finite numbers", id="explore-range-inf"),
    pytest.param(lambda: _explorer(sliders={"kd": (float("nan"), 10.0)}), ValueError,
                 r"sliders\['kd'\] must be a range .*finite", id="explore-range-nan"),
    pytest.param(lambda: _explorer(sliders={"kd": (0.0, 2000.0)}), ValueError,
                 r"sliders\['kd'\] must be a range \(low, high\) with 0 < low < high .*positive physical",
                 id="explore-range-zero-low"),
    pytest.param(lambda: _explorer(sliders={"V": (-5.0, 30.0)}), ValueError, r"sliders\['V'\] .*0 < low < high",
                 id="explore-range-negative-speed"),
    pytest.param(lambda: _explorer(sliders={"kd": (3000.0, 500.0)}), ValueError, r"sliders\['kd'\] .*0 < low < high",
                 id="explore-range-reversed"),
    pytest.param(lambda: _explorer(sliders={"kd": 5.0}), TypeError, r"sliders\['kd'\] must be a range \(low, high\)",
                 id="explore-range-not-a-pair"),
    pytest.param(lambda: _explorer(sliders={"kd": (1.0, 10.0)}), ValueError,
                 r"sliders\['kd'\]: the start value must lie in the slider's range \[1, 10\]; got 1252",
                 id="explore-range-misses-start"),
    pytest.param(lambda: _explorer(rho3=0.0), ValueError, r"sliders\['rho3'\]: its value is 0.0.*give a range",
                 id="explore-default-range-of-zero"),
    pytest.param(lambda: _explorer(control="pid"), ValueError, r"control must be one of the explorer's kinds",
                 id="explore-control-unknown"),
    pytest.param(lambda: _explorer(controls=["lqr", "pid"]), ValueError, r"controls: 'pid' is no design kind",
                 id="explore-controls-unknown"),
    pytest.param(lambda: _explorer(controls="lqr"), TypeError, r"controls must be a sequence", id="explore-controls-str"),
    pytest.param(lambda: _explorer(controls={"lqg": {"sensors": {"sprung_acceleration": 1e-6}, "W": 1.0}}), TypeError,
                 r"controls\['lqg'\]: W is the road intensity of the state", id="explore-controls-lqg-W"),
    pytest.param(lambda: _explorer(controls={"lqr": 3}), TypeError, r"controls\['lqr'\] must be a mapping",
                 id="explore-controls-options-not-mapping"),
    pytest.param(lambda: _explorer("conventional", controls=["lqr"], **_CONVENTIONAL), ValueError,
                 r"controls: conventional has no actuator", id="explore-controls-no-actuator"),
    pytest.param(lambda: _explorer(axis="ms"), ValueError, r"axis must be one of the sliders kd, cd, xi",
                 id="explore-axis-not-a-slider"),
    pytest.param(lambda: _explorer(points=1), ValueError, r"points must be an integer from 2", id="explore-points-1"),
    pytest.param(lambda: _explorer(points=True), ValueError, r"points must be an integer", id="explore-points-bool"),
    pytest.param(lambda: _explorer(outputs=["acc"]), KeyError, r"absorber: no output 'acc'", id="explore-output-unknown"),
    pytest.param(lambda: _explorer(frequencies=[1.0, -2.0]), ValueError, r"frequencies must be .*finite positive",
                 id="explore-frequencies-negative"),
    pytest.param(lambda: _explorer(road=("iso", "Z")), ValueError, r"road_class must be one of", id="explore-road-class"),
    pytest.param(lambda: _explorer(road=("mine", "C")), ValueError, r"road: the source must be one of iso, paper",
                 id="explore-road-source"),
    pytest.param(lambda: _explorer(road="C"), TypeError, r"road must be a tuple \(source, class\)",
                 id="explore-road-not-a-tuple"),
    pytest.param(lambda: _explorer(c=2000.0, xi=0.3), TypeError, r"give c or xi", id="explore-c-and-xi"),
    pytest.param(lambda: _explorer(V=-1.0), ValueError, r"explore: V must be finite and positive", id="explore-speed"),
    pytest.param(lambda: _explorer(kd=float("nan")), ValueError, r"explore: kd must be finite", id="explore-value-nan"),
    pytest.param(lambda: _explorer(kd="1e3"), TypeError, r"explore: kd must be a real number; got str",
                 id="explore-value-str"),
    pytest.param(lambda: _explorer(kd=-1.0), ValueError, r"explore: kd must be finite and nonnegative",
                 id="explore-value-negative"),
    pytest.param(lambda: _explorer(kx=1.0), TypeError, r"absorber: unknown parameter or weight 'kx'",
                 id="explore-value-unknown"),
    pytest.param(lambda: _explorer("conventional"), TypeError, r"conventional: missing parameter or weight 'ms'",
                 id="explore-values-missing"),
    pytest.param(lambda: _explorer("half_car", xi=0.3), TypeError,
                 r"xi stands for the suspension damper c of a model with parameters c, ms and k; half_car has",
                 id="explore-xi-without-c"),
    pytest.param(lambda: _update(kx=1.0), KeyError, r"'kx' is no slider or selector of this explorer",
                 id="explore-update-unknown"),
    pytest.param(lambda: _update(kd=1e9), ValueError, r"explore: kd must lie in the slider's range", 
                 id="explore-update-out-of-range"),
    pytest.param(lambda: _update(kd=float("inf")), ValueError, r"explore: kd must be finite",
                 id="explore-update-inf"),
    pytest.param(lambda: _update(control="pid"), ValueError, r"control must be one of", id="explore-update-control"),
    pytest.param(lambda: _update(road_class="Z"), ValueError, r"road_class must be one of",
                 id="explore-update-road-class"),
]
