"""Bad inputs of the optimiser (avabsorber.vehicle.optimisation) and its command: each refused by name."""

import functools

import pytest


@functools.cache
def _values():
    from avabsorber.apps.paper import data as paper

    p = paper.reference_parameters()
    return {k: p[k] for k in ("ms", "mn", "md", "k", "kp", "kd", "cd")} | {"c": p["copt"]} \
        | dict(paper.WEIGHTS_ACTIVE)


def _opt(vary=("kd", "cd"), bounds=None, objective="J", **kwargs):
    from avabsorber.vehicle.optimisation import optimise

    values = _values() | kwargs.pop("values", {})
    for name in kwargs.pop("drop", ()):
        values.pop(name)
    kwargs.setdefault("maxiter", 2)
    return optimise("absorber", vary if isinstance(vary, str) else list(vary), bounds, objective, **kwargs,
                    **values)


def _rows(n, value):
    import numpy as np

    return np.full((n, 2), value)


def _cli(*args):
    from avabsorber.apps.cli import main

    code = main(["optimise", *args])
    if code != 0:
        raise SystemExit(code)


CASES = [
    pytest.param(lambda: _opt(vary=("kx",)), ValueError, "vary: 'kx' is not a parameter of absorber", id="opt-unknown-vary"),
    pytest.param(lambda: _opt(vary=("rho1",)), ValueError, "a weight: the optimiser varies parameters", id="opt-vary-weight"),
    pytest.param(lambda: _opt(vary="kd"), TypeError, "vary must be a nonempty list", id="opt-vary-str"),
    pytest.param(lambda: _opt(vary=()), TypeError, "vary must be a nonempty list", id="opt-vary-empty"),
    pytest.param(lambda: _opt(vary=("kd", "kd")), ValueError, "names a parameter twice", id="opt-vary-twice"),
    pytest.param(lambda: _opt(bounds={"kd": (0.0, 1e4)}), ValueError, r"bounds\['kd'\] must be positive \(kd is a stiffness\)",
                 id="opt-bounds-zero-stiffness"),
    pytest.param(lambda: _opt(bounds={"cd": (-1.0, 10.0)}), ValueError, r"bounds\['cd'\] must be nonnegative", id="opt-bounds-negative-damping"),
    pytest.param(lambda: _opt(bounds={"kd": (2e3, 1e3)}), ValueError, "must have low < high", id="opt-bounds-empty"),
    pytest.param(lambda: _opt(bounds={"kd": (1.0, 10.0)}), ValueError, r"kd = .* \(start 0\) is outside its bounds", id="opt-start-outside"),
    pytest.param(lambda: _opt(bounds={"c": (1.0, 10.0)}), ValueError, "'c' not varied", id="opt-bounds-not-varied"),
    pytest.param(lambda: _opt(bounds={"kd": 5.0}), TypeError, r"bounds\['kd'\] must be a pair", id="opt-bounds-not-pair"),
    pytest.param(lambda: _opt(bounds={"kd": (1.0, float("nan"))}), TypeError, "must be a finite real number", id="opt-bounds-nan"),
    pytest.param(lambda: _opt(values={"cd": 0.0}), ValueError, "give bounds for 'cd'", id="opt-no-default-bounds"),
    pytest.param(lambda: _opt(objective="comfort"), ValueError, "objective must be 'J', 'var:<output>'", id="opt-objective-unknown"),
    pytest.param(lambda: _opt(objective="var:wheel_travel"), ValueError, "'wheel_travel' is not an output of absorber",
                 id="opt-objective-output"),
    pytest.param(lambda: _opt(objective={"tyre_deflection": -1.0}), ValueError, "must be a nonnegative weight", id="opt-objective-negative"),
    pytest.param(lambda: _opt(objective={"tyre_deflection": 0.0}), ValueError, "at least one weight must be positive", id="opt-objective-zero"),
    pytest.param(lambda: _opt(drop=("rho1",)), TypeError, "objective 'J' needs the weights.*'rho1'", id="opt-J-no-weights"),
    pytest.param(lambda: _opt(control="lqr", objective="var:tyre_deflection", drop=("rho3",)), TypeError,
                 "design='lqr' needs the weights", id="opt-lqr-no-weights"),
    pytest.param(lambda: _opt(control="hinf"), ValueError, "control must be one of passive, lqr", id="opt-design"),
    pytest.param(lambda: _opt(control="lqr", design="lqr"), TypeError,
                 r"optimise: give control= only \(design= is its deprecated name\)", id="opt-control-and-design"),
    pytest.param(lambda: _opt(noise="wind"), ValueError, "'wind' is not an input channel of absorber", id="opt-noise-unknown"),
    pytest.param(lambda: _opt(noise="u", control="lqr"), ValueError, "needs design='passive'", id="opt-noise-force-lqr"),
    pytest.param(lambda: _opt(noise={"u": 0.0}), ValueError, "at least one coefficient must be nonzero", id="opt-noise-zero"),
    pytest.param(lambda: _opt(noise="u", objective="var:actuator_force"), ValueError, "variance is infinite",
                 id="opt-noise-feedthrough"),
    pytest.param(lambda: _opt(W=0.0), ValueError, "W .* must be positive", id="opt-W-zero"),
    pytest.param(lambda: _opt(starts=0), ValueError, "starts must be a positive number", id="opt-starts-zero"),
    pytest.param(lambda: _opt(starts=[[1.0, 2.0, 3.0]]), ValueError, r"starts must be finite, of shape \(N, 2\)", id="opt-starts-shape"),
    pytest.param(lambda: _opt(starts="many"), TypeError, "starts must be None, a number of starts or an array", id="opt-starts-type"),
    pytest.param(lambda: _opt(drop=("kd",), bounds={"kd": (100.0, 1e4)}), ValueError, "give the start of 'kd'", id="opt-no-start"),
    # 10**7 starts ran for more than 10 minutes; refused before any is drawn
    pytest.param(lambda: _opt(starts=10**7), ValueError,
                 r"starts: 10000000 starts are more than the \d+ that one batched evaluation of absorber varying 2 "
                 r"parameters holds in 1 GiB \(about \d+ GiB needed\); give at most \d+ starts", id="opt-starts-too-many"),
    pytest.param(lambda: _opt(starts=_rows(10**5, 1e3)), ValueError,
                 r"starts: 100000 starts are more than the \d+", id="opt-starts-array-too-many"),
    pytest.param(lambda: _opt(drop=("ms",)), TypeError, "missing parameter 'ms'", id="opt-missing-parameter"),
    pytest.param(lambda: _opt(values={"mass": 1.0}), TypeError, "unknown parameter or weight 'mass'", id="opt-unknown-value"),
    pytest.param(lambda: _opt(values={"ms": "heavy"}), TypeError, "ms must be a finite real number", id="opt-value-str"),
    pytest.param(lambda: _opt(gtol=-1.0), ValueError, "gtol must be positive", id="opt-gtol"),
    pytest.param(lambda: _opt(maxiter=0), ValueError, "maxiter must be a positive integer", id="opt-maxiter"),
    pytest.param(lambda: _opt(vary=("c",), bounds={"c": (0.0, 10.0)}, values={"c": 0.0, "cd": 0.0},
                              objective="var:tyre_deflection", starts=1),
                 ValueError, "not finite and positive at any start", id="opt-undamped-start"),
]


# --- the seed of the starts


def _optimise(**kwargs):
    from avabsorber.vehicle.optimisation import optimise

    return optimise("conventional", ["c"], None, "J", maxiter=1, ms=454.5, mn=45.45, k=27625.0, kp=221000.0,
                    c=2801.0, rho1=5e4, rho2=5e3, **kwargs)


CASES += [
    # numpy's "SeedSequence expects int or sequence of ints" and "expected non-negative integer"
    pytest.param(lambda: _optimise(starts=3, seed="x"), TypeError, r"seed must be a nonnegative integer or None; got 'x'",
                 id="optimise-seed-str"),
    pytest.param(lambda: _optimise(starts=3, seed=-1), ValueError, r"seed must be a nonnegative integer or None; got -1",
                 id="optimise-seed-negative"),
    pytest.param(lambda: _optimise(starts=3, seed=1.5), TypeError, r"seed must be a nonnegative integer or None; got 1.5",
                 id="optimise-seed-float"),
]

CASES += [
    pytest.param(lambda: _opt(constraints=["rms:wheel_travel<=0.1"]), ValueError,
                 r"constraints\[0\]: 'wheel_travel' is not an output of absorber", id="opt-constraint-unknown-output"),
    pytest.param(lambda: _opt(constraints=[("aw:absorber_stroke", "<=", 0.5)]), ValueError,
                 r"constraints\[0\]: a_w needs an acceleration output: output 'absorber_stroke' is in m",
                 id="opt-constraint-aw-not-acceleration"),
    pytest.param(lambda: _opt(constraints=[("rms:absorber_stroke", "<=", -0.1)]), ValueError,
                 r"constraints\[0\]: the bound of rms:absorber_stroke must be positive", id="opt-constraint-negative-bound"),
    pytest.param(lambda: _opt(constraints=[("rms:absorber_stroke", ">=", 0.1)]), ValueError,
                 r"constraints\[0\]: the operator must be '<='", id="opt-constraint-operator"),
    pytest.param(lambda: _opt(constraints=["rms:absorber_stroke>=0.1"]), ValueError,
                 r"constraints\[0\] must read 'MEASURE<=BOUND'", id="opt-constraint-string-operator"),
    pytest.param(lambda: _opt(constraints=["peak:absorber_stroke<=0.1"]), ValueError,
                 r"constraints\[0\]: the measure must be 'rms:<output>'", id="opt-constraint-unknown-measure"),
    pytest.param(lambda: _opt(constraints=["exceed:absorber_stroke<=0.01"]), ValueError,
                 r"constraints\[0\]: an exceedance is 'exceed:<output>:<L>' with a positive travel L",
                 id="opt-constraint-exceed-no-limit"),
    pytest.param(lambda: _opt(constraints=["exceed:absorber_stroke:0.08<=1.5"]), ValueError,
                 r"constraints\[0\]: the bound of exceed:absorber_stroke:0.08 is a probability, in \(0, 1\)",
                 id="opt-constraint-exceed-bound"),
    pytest.param(lambda: _opt(constraints=["aw:sprung_acceleration:Wx<=0.5"]), ValueError,
                 r"constraints\[0\]: weighting must be one of", id="opt-constraint-aw-weighting"),
    pytest.param(lambda: _opt(constraints="rms:absorber_stroke<=0.1"), TypeError,
                 "constraints must be a sequence of constraints", id="opt-constraints-str"),
    pytest.param(lambda: _opt(constraints=[0.1]), TypeError, r"constraints\[0\] must be a Constraint",
                 id="opt-constraint-number"),
    pytest.param(lambda: _opt(constraints=["rms:absorber_stroke<=0.1", ("rms:absorber_stroke", "<=", 0.1)]),
                 ValueError, r"constraints: rms\(absorber_stroke\) <= 0.1 given more than once", id="opt-constraint-twice"),
    pytest.param(lambda: _opt(constraints=[("rms:absorber_stroke", "<=", float("nan"))]), TypeError,
                 r"constraints\[0\] \(the bound of rms:absorber_stroke\) must be a finite real number",
                 id="opt-constraint-nan-bound"),
    pytest.param(lambda: _opt(objective="aw:tyre_deflection"), ValueError,
                 "objective: a_w needs an acceleration output: output 'tyre_deflection' is in m", id="opt-objective-aw-length"),
    pytest.param(lambda: _opt(objective="aw:seat"), ValueError, "objective: 'seat' is not an output of absorber",
                 id="opt-objective-aw-unknown"),
    pytest.param(lambda: _opt(objective="aw:sprung_acceleration", noise="u"), ValueError,
                 "a_w .* needs noise through the road, not through an actuator", id="opt-objective-aw-actuator-noise"),
    pytest.param(lambda: _opt(constraints=["rms:absorber_stroke<=0.1"], ctol=0.0), ValueError, "ctol must be positive",
                 id="opt-ctol-zero"),
    pytest.param(lambda: _opt(vary=("kd", "rho3")), ValueError, "with control='lqr'", id="opt-vary-weight-passive"),
]


def _budget(budget=None, **kwargs):
    import avabsorber as av

    values = _values() | kwargs.pop("values", {})
    kwargs.setdefault("road", ("iso", "C"))
    kwargs.setdefault("V", 25.0)
    return av.budget_design("absorber", {"absorber_stroke": 0.08} if budget is None else budget, **kwargs, **values)


CASES += [
    pytest.param(lambda: _budget({"wheel_travel": 0.08}), ValueError, "budget: 'wheel_travel' is not an output of absorber",
                 id="budget-unknown-output"),
    pytest.param(lambda: _budget({"absorber_stroke": -0.08}), ValueError,
                 r"budget\['absorber_stroke'\] must be a positive peak", id="budget-negative"),
    pytest.param(lambda: _budget({}), TypeError, "budget must be a non-empty mapping", id="budget-empty"),
    pytest.param(lambda: _budget(sigma=-3), ValueError, "sigma must be a positive number of r.m.s.", id="budget-sigma"),
    pytest.param(lambda: _budget(vary=("kd",)), ValueError, "vary: 'kd' not a weight of absorber's cost",
                 id="budget-vary-parameter"),
    pytest.param(lambda: _budget(objective="var:tyre_deflection"), ValueError, "objective must be 'J'",
                 id="budget-objective"),
    pytest.param(lambda: _budget(road=None, V=None), TypeError, "budget_design: the road intensity is required",
                 id="budget-no-road"),
    pytest.param(lambda: _budget(values={"rho3": 0.0}), ValueError, "bounds: give bounds for 'rho3'",
                 id="budget-zero-weight"),
]
