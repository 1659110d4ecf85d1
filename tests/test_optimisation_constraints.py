"""Design under limits: optimise with constraints and the a_w objective, the budget design, the travel check.

Oracles, each independent of the augmented Lagrangian:

- SciPy's SLSQP on the same problem, called directly with the same exact
  gradients (:func:`J_gradient`, :func:`variance_gradient`,
  :func:`weighted_variance_gradient`), to 1e-6 relative in the parameters;
- one varied weight with the constraint active: the optimum is where the
  constraint equals its bound (brentq on the r.m.s. of the LQR design);
- an inactive constraint leaves the unconstrained optimum where it was;
- the a_w objective against the closed loop's own ``weighted_rms``.
"""

import functools
import json
import math
import warnings

import numpy as np
import pytest
from scipy.optimize import brentq, minimize

import avabsorber as av
from avabsorber.vehicle.optimisation import Constraint, optimise
from conftest import call_main

BUDGET = 0.08  # the paper's peak absorber stroke (C10) [m], stated as 3 sigma
ROAD = dict(road=("iso", "C"), V=25.0)


@functools.cache
def _paper(control="lqr"):
    from avabsorber.apps.paper import data as paper

    p = paper.reference_parameters()
    weights = paper.WEIGHTS_ACTIVE if control == "lqr" else paper.WEIGHTS_PASSIVE
    return {k: p[k] for k in ("ms", "mn", "md", "k", "kp", "kd", "cd")} | {"c": p["copt"]} | dict(weights)


@functools.cache
def _W():
    return float(av.road_intensity(*ROAD.values()))


def _rms(values, control="lqr"):
    return av.rms(av.design("absorber", control, **values), _W())


def _slsqp(vary, constraints, control, bounds):
    """SLSQP on log(theta) with the exact gradients of J / J(start) and of 1 - v / v_max (each constraint's
    variance; a_w^2 for an a_w one), each computed once per point."""
    values, W = _paper(control), _W()
    x0 = np.log([values[n] for n in vary])

    @functools.lru_cache(maxsize=4)
    def at(key):
        z = np.frombuffer(key)
        v = values | dict(zip(vary, np.exp(z)))
        J = av.J_gradient("absorber", vary, W=W, control=control, **v)
        out = [(float(J.value), np.asarray(J.gradient) * np.exp(z))]
        for kind, output, bound in constraints:
            if kind == "aw":
                g = av.weighted_variance_gradient("absorber", vary, W=W, output=output, control=control, **v)
                var, dvar = float(g.value), np.asarray(g.gradient)
            else:
                g = av.variance_gradient("absorber", vary, W=W, outputs=[output], control=control, **v)
                var, dvar = float(g.value[0]), np.asarray(g.gradient)[:, 0]
            out.append((1 - var / bound**2, -dvar * np.exp(z) / bound**2))
        return out

    J0 = at(x0.tobytes())[0][0]
    cons = [{"type": "ineq", "fun": lambda z, j=j: at(z.tobytes())[j][0], "jac": lambda z, j=j: at(z.tobytes())[j][1]}
            for j in range(1, len(constraints) + 1)]
    res = minimize(lambda z: at(z.tobytes())[0][0] / J0, x0, jac=lambda z: at(z.tobytes())[0][1] / J0,
                   method="SLSQP", bounds=[(math.log(bounds[n][0]), math.log(bounds[n][1])) for n in vary],
                   constraints=cons, options={"ftol": 1e-14, "maxiter": 500})
    assert res.success, res.message
    return np.exp(res.x)


def test_the_constrained_optimum_is_scipys_slsqp_optimum_with_the_same_gradients():
    """J of the passive absorber over kd, cd and c with its travel and a_w both held below their optimum's."""
    vary, control = ("kd", "cd", "c"), "passive"
    constraints = [("rms", "absorber_stroke", 0.02), ("aw", "sprung_acceleration", 1.25)]
    values = _paper(control)
    bounds = {n: (values[n] / 10, values[n] * 10) for n in vary}
    expected = _slsqp(vary, constraints, control, bounds)
    result = optimise("absorber", list(vary), bounds, "J", control=control, W=_W(),
                      constraints=[(f"{k}:{o}", "<=", b) for k, o, b in constraints], **values)
    assert result.converged[0] and result.feasible[0], result.messages[0]
    np.testing.assert_allclose(result.x[0], expected, rtol=1e-6)
    loop = av.design("absorber", control, **result.values())
    measured = [loop.rms(_W())["absorber_stroke"], loop.weighted_rms(_W(), "sprung_acceleration")]
    np.testing.assert_allclose(result.constraint_values[0], measured, rtol=1e-10)
    np.testing.assert_allclose(measured, [b for _, _, b in constraints], rtol=1e-8)  # both on their bounds
    assert result.active_constraints[0] == result.constraints == ("rms(absorber_stroke) <= 0.02",
                                                                  "a_w(sprung_acceleration) <= 1.25")
    assert result.messages[0].startswith("CONVERGENCE on constraint rms(absorber_stroke) <= 0.02 and "
                                         "a_w(sprung_acceleration) <= 1.25")
    assert result.on_bound[0] and (result.multipliers[0] > 0).all()  # both bind: each moved the optimum


def test_one_varied_weight_with_the_travel_constraint_active_stops_where_the_travel_equals_its_bound():
    """J of the paper's weights is least at the paper's rho3 (the LQR is optimal for its own weights),
    and the travel falls as rho3 grows: the constrained optimum is the rho3 where 3 sigma = 8 cm."""
    values, bound = _paper(), BUDGET / 3
    root = brentq(lambda r3: _rms(values | {"rho3": r3})["absorber_stroke"] - bound, values["rho3"], 1.0, xtol=1e-16,
                  rtol=1e-14)
    result = _budget_rho3().result  # optimise with Constraint("rms:absorber_stroke", 0.08 / 3), rho3 in 1e-8 .. 10
    assert result.x[0, 0] == pytest.approx(root, rel=1e-6)
    assert result.constraint_values[0, 0] == pytest.approx(bound, rel=1e-8)
    assert result.active_constraints[0] == ("rms(absorber_stroke) <= 0.0266667",)
    assert result.messages[0].startswith("CONVERGENCE on constraint rms(absorber_stroke) <= 0.0266667")
    # KKT: dJ/drho3 + lambda d(v / v_max)/drho3 = 0 at the optimum, from the exact gradients there (J of the
    # paper's weights: the output weights as an objective of the loop of the chosen rho3)
    at = values | {"rho3": float(result.x[0, 0])}
    w = av.load_model("absorber").output_weights(**{k: values[k] for k in ("rho1", "rho2", "rho3")})
    outputs = av.load_model("absorber").outputs
    g = av.variance_gradient("absorber", ["rho3"], W=_W(), control="lqr", **at)
    dJ = float(np.asarray(g.gradient)[0] @ np.asarray(w, dtype=float))
    dv = float(np.asarray(g.gradient)[0, outputs.index("absorber_stroke")])
    assert result.multipliers[0, 0] == pytest.approx(-dJ / (dv / bound**2), rel=1e-5)
    assert result.multipliers[0, 0] > 0
    # J there is the J of the paper's weights on the loop of the chosen rho3
    loop = av.design("absorber", "lqr", **(values | {"rho3": float(result.x[0, 0])}))
    J = sum(w * loop.rms(_W())[o] ** 2 for o, w in zip(loop.model.outputs, loop.model.output_weights(
        **{k: values[k] for k in ("rho1", "rho2", "rho3")})))
    assert result.fun[0] == pytest.approx(J, rel=1e-10)


def test_an_inactive_constraint_leaves_the_unconstrained_optimum_where_it_was():
    values = _paper("passive")
    vary = ["kd", "cd", "c"]
    free = optimise("absorber", vary, None, "J", W=_W(), **values)
    travel = _rms(values | free.optimum, "passive")["absorber_stroke"]
    bound = 2 * travel
    held = optimise("absorber", vary, None, "J", W=_W(), constraints=[Constraint("rms:absorber_stroke", bound)], **values)
    np.testing.assert_allclose(held.x, free.x, rtol=1e-8)
    assert held.converged[0] and held.feasible[0] and held.active_constraints == ((),)
    assert held.messages[0].endswith("no constraint active")
    assert held.multipliers[0, 0] == 0 and held.constraint_values[0, 0] == pytest.approx(travel, rel=1e-10)


def test_an_exceedance_constraint_is_its_equivalent_rms_bound():
    """P(|y| > L) <= p is rms <= L / (sqrt 2 erfcinv(p)): the optimum is where that r.m.s. is reached, P at the
    bound exactly, from every start of a batch."""
    from scipy.special import erfcinv

    values, L, p = _paper(), 0.08, 0.003
    bound = L / (math.sqrt(2) * erfcinv(p))
    root = brentq(lambda r3: _rms(values | {"rho3": r3})["absorber_stroke"] - bound, values["rho3"], 1.0, xtol=1e-16,
                  rtol=1e-14)
    by_p = optimise("absorber", ["rho3"], {"rho3": (1e-6, 10.0)}, "J", constraints=[f"exceed:absorber_stroke:{L}<={p}"],
                    control="lqr", W=_W(), starts=3, **values)
    # every start of the batch (the paper's rho3, infeasible, and two drawn) has its own multipliers and reaches it
    assert by_p.converged.all() and by_p.feasible.all()
    np.testing.assert_allclose(by_p.x[:, 0], root, rtol=1e-6)
    np.testing.assert_allclose(by_p.multipliers[:, 0], by_p.multipliers[0, 0], rtol=1e-4)  # in F's own unit
    assert by_p.multipliers[0, 0] > 0
    assert by_p.constraint_values[0, 0] == pytest.approx(p, rel=1e-7)
    travel = _rms(values | by_p.optimum)["absorber_stroke"]
    assert av.exceedance_probability(travel, L) == pytest.approx(p, rel=1e-7)
    assert by_p.active_constraints[0] == ("P(|absorber_stroke| > 0.08) <= 0.003",)


def test_the_aw_objective_is_the_loops_weighted_rms_at_the_optimum():
    values = _paper()
    result = optimise("absorber", ["kd", "cd"], None, "aw:sprung_acceleration", control="lqr", W=_W(), **values)
    loop = av.design("absorber", "lqr", **result.values())
    assert result.objective == "a_w(sprung_acceleration, Wk)"
    assert result.fun[0] == pytest.approx(float(loop.weighted_rms(**ROAD)), rel=1e-12)
    assert result.fun0[0] == pytest.approx(float(av.design("absorber", "lqr", **values).weighted_rms(**ROAD)),
                                           rel=1e-12)
    assert result.fun[0] < result.fun0[0]


def test_an_impossible_constraint_is_reported_infeasible_not_converged():
    """The absorber's travel cannot fall to 1 mm with kd and cd within a decade of the paper's."""
    values = _paper("passive")
    result = optimise("absorber", ["kd", "cd"], None, "J", W=_W(), constraints=["rms:absorber_stroke<=0.001"],
                      maxiter=50, **values)
    assert not result.feasible[0] and not result.converged[0]
    assert result.messages[0].startswith("INFEASIBLE: rms(absorber_stroke) <= 0.001 is not met")
    assert result.constraint_values[0, 0] > 0.001
    assert result.violated_constraints == (("rms(absorber_stroke) <= 0.001",),) and result.active_constraints == ((),)


# ----------------------------------------------------------------------- the budget design


@functools.cache
def _budget_rho3():
    return av.budget_design("absorber", {"absorber_stroke": BUDGET}, vary=("rho3",), **ROAD, **_paper())


def test_the_budget_design_meets_the_paper_stroke_that_its_lqr_weights_exceed():
    """The paper's weights give about 0.1 m r.m.s. absorber travel (3 sigma 0.3 m against the 8 cm the paper
    claims); the budget design's 3 sigma travel is the 8 cm, on its bound, and what that costs is J's rise."""
    b, values = _budget_rho3(), _paper()
    assert 3 * b.rms_unconstrained["absorber_stroke"] > 3 * BUDGET  # the unconstrained LQR violates the budget
    assert 3 * b.rms["absorber_stroke"] == pytest.approx(BUDGET, rel=1e-6)
    assert 3 * b.rms["absorber_stroke"] <= BUDGET * (1 + 1e-6)
    assert b.active == ("rms(absorber_stroke) <= 0.0266667",)
    # the returned loop is the LQR of the chosen weights, measured independently
    loop = av.design("absorber", "lqr", **(values | b.weights))
    assert loop.rms(**ROAD)["absorber_stroke"] == pytest.approx(b.rms["absorber_stroke"], rel=1e-12)
    assert b.loop.rms(**ROAD)["absorber_stroke"] == pytest.approx(b.rms["absorber_stroke"], rel=1e-12)
    assert b.aw == pytest.approx(float(loop.weighted_rms(**ROAD)), rel=1e-12)
    free = av.design("absorber", "lqr", **values)
    assert b.J_unconstrained == pytest.approx(float(free.J(**ROAD)), rel=1e-10)  # the J of the paper's weights
    assert b.aw_unconstrained == pytest.approx(float(free.weighted_rms(**ROAD)), rel=1e-12)
    assert b.J == pytest.approx(b.result.fun[0], rel=1e-10)
    assert b.J_cost > 0  # the LQR is optimal for its own weights: any other gain costs J
    assert b.J_cost == pytest.approx(100 * (b.J / b.J_unconstrained - 1))
    with warnings.catch_warnings():
        warnings.simplefilter("error", av.TravelLimitWarning)  # within the stops now
        av.check_travel(b.loop, _W(), {"absorber_stroke": BUDGET * (1 + 1e-6)})
    with pytest.warns(av.TravelLimitWarning, match="absorber_stroke: the 3 sigma travel"):
        av.check_travel(b.unconstrained, _W(), {"absorber_stroke": BUDGET})


def test_a_budget_the_lqr_already_meets_leaves_the_given_weights_at_no_cost():
    b = av.budget_design("absorber", {"absorber_stroke": 0.5}, vary=("rho3",), **ROAD, **_paper())
    assert b.weights["rho3"] == pytest.approx(_paper()["rho3"], rel=1e-9)
    assert b.active == () and abs(b.J_cost) < 1e-9 and abs(b.aw_cost) < 1e-9


def test_a_budget_no_weight_within_its_bounds_can_meet_is_refused_as_infeasible():
    """rho3 alone cannot bring the travel below the passive absorber's (~26 mm r.m.s.)."""
    with pytest.raises(ValueError, match=r"budget_design: the budget .* cannot be met by the weights rho3 within their "
                                         r"bounds: INFEASIBLE: rms\(absorber_stroke\) <= 0.0233333 is not met"):
        av.budget_design("absorber", {"absorber_stroke": 0.07}, vary=("rho3",), **ROAD, **_paper())


# ----------------------------------------------------------------------- the command


def _command_values():
    values = _paper()
    return [f"{k}={values[k]!r}" for k in values]


def _absorber_file():
    """The shipped absorber by its file: the command then starts from --set alone (not the comparison's design)."""
    return av.load_model("absorber").source


def test_the_command_takes_constraints_and_reports_the_active_one_as_the_library_does():
    bound = BUDGET / 3
    code, out, err = call_main("optimise", _absorber_file(), "--vary", "rho3", "--control", "lqr", "--intensity",
                               repr(_W()), "--bounds", f"rho3={_paper()['rho3'] / 1e3!r}:{_paper()['rho3'] * 1e6!r}",
                               "--constraint", f"rms:absorber_stroke<={bound!r}", "--json", "--set", *_command_values())
    assert code == 0, err
    data = json.loads(out)["best"]
    expected = _budget_rho3().result  # the same problem through the library
    assert data["optimum"]["rho3"] == pytest.approx(expected.x[0, 0], rel=1e-12)
    assert data["feasible"] and data["active_constraints"] == ["rms(absorber_stroke) <= 0.0266667"]
    assert data["constraint_values"]["rms(absorber_stroke) <= 0.0266667"] == pytest.approx(bound, rel=1e-8)
    assert data["message"].startswith("CONVERGENCE on constraint rms(absorber_stroke) <= 0.0266667")


def test_the_command_minimises_a_w_and_says_when_a_constraint_cannot_be_met():
    code, out, err = call_main("optimise", _absorber_file(), "--vary", "c", "--objective", "aw:sprung_acceleration",
                               "--intensity", repr(_W()), "--set", *_command_values())
    assert code == 0, err
    c = float(out.split("\nc ")[1].split()[1])
    loop = av.design("absorber", "passive", **(_paper() | {"c": c}))
    assert f"{float(loop.weighted_rms(_W())):14.6g}".strip() in out  # the printed optimum is the loop's a_w
    code, out, err = call_main("optimise", _absorber_file(), "--vary", "kd", "cd", "--intensity", repr(_W()),
                               "--constraint", "rms:absorber_stroke<=0.001", "--set", *_command_values())
    assert code == 1 and "constraint   rms(absorber_stroke) <= 0.001: 0.0" in out and "(violated)" in out
    assert "the best start did not converge: INFEASIBLE: rms(absorber_stroke) <= 0.001 is not met" in err


@pytest.mark.parametrize(("args", "fragment"), [
    (["--constraint", "rms:absorber_stroke>=0.1"], "argument --constraint: must be rms:OUTPUT<=BOUND"),
    (["--constraint", "peak:absorber_stroke<=0.1"], "argument --constraint: must be rms:OUTPUT<=BOUND"),
    (["--constraint", "rms:absorber_stroke<=abc"], "argument --constraint: must be rms:OUTPUT<=BOUND"),
    (["--constraint", "rms:wheel<=0.1"], "--constraint: 'wheel' not an output of absorber"),
    (["--objective", "aw:seat"], "--objective: 'seat' not an output of absorber"),
    (["--vary", "rho3"], "--vary: 'rho3' is a weight of absorber's cost: weights vary with --control lqr"),
])
def test_the_command_refuses_bad_constraints_with_status_2(args, fragment, capsys):
    code, _, err = call_main("optimise", "absorber", *(["--vary", "c"] if args[0] != "--vary" else []), *args)
    err = err + capsys.readouterr().err  # argparse writes to the real stderr
    assert code == 2 and fragment in err
