"""The optimiser against the classical H2 optima (Warburton 1982) and the paper's grid.

Oracles, each independent of the optimiser:

- the closed forms of Warburton (1982) for a damped absorber on an undamped
  primary, checked here first as stationary points of the H2 norm that SymPy
  derives from the Lyapunov equation (a second derivation, not the
  generated model);
- that symbolic H2 norm against the model's numeric objective at random points;
- the paper's refined grid minimum of J over xi (C2, C3 of the reproduction).
"""

import functools
import json

import numpy as np
import pytest
from conftest import ROOT, call_main

import avabsorber as av
from avabsorber.vehicle.optimisation import optimise
import scipy.linalg as sl
from scipy.optimize import minimize_scalar

MASS_RATIOS = (0.01, 0.05, 0.2, 0.5)


@pytest.fixture(scope="session")
def classical(tmp_path_factory):
    """The two classical layouts of examples/layouts, derived by the user's command into tmp."""
    out = tmp_path_factory.mktemp("classical")
    for name in ("absorber_force", "absorber_base"):
        code, _, err = call_main("derive", ROOT / "examples" / "layouts" / f"{name}.py", "--out", out)
        assert code == 0, err
    return {name: av.load_model(out / f"{name}.py") for name in ("absorber_force", "absorber_base")}


# ----------------------------------------------------------------------- a second derivation (SymPy)


@functools.cache
def symbolic_h2():
    """H2 norms^2 of the undamped primary (M = K = 1) with an absorber (m = mu, kd = mu f^2,
    cd = 2 zeta mu f), from the Lyapunov equation solved symbolically:
    force on the primary -> its displacement; base acceleration -> relative displacement and velocity."""
    import sympy as sp

    mu, f, z = sp.symbols("mu f zeta", positive=True)
    kd, cd = mu * f**2, 2 * z * mu * f
    A = sp.Matrix([[0, 1, 0, 0], [-(1 + kd), -cd, kd, cd], [0, 0, 0, 1], [kd / mu, cd / mu, -kd / mu, -cd / mu]])

    def h2(B, C):
        X = sp.Matrix(4, 4, lambda i, j: sp.Symbol(f"x{min(i, j)}{max(i, j)}"))
        eqs = A * X + X * A.T + B * B.T
        sol = sp.solve([eqs[i, j] for i in range(4) for j in range(i, 4)], sorted(X.free_symbols, key=str))
        return sp.simplify((C * X * C.T)[0, 0].subs(sol))

    force, base = sp.Matrix([0, 1, 0, 0]), sp.Matrix([0, -1, 0, -1])
    disp, vel = sp.Matrix([[1, 0, 0, 0]]), sp.Matrix([[0, 1, 0, 0]])
    return (mu, f, z), {"force": h2(force, disp), "base": h2(base, disp), "base_velocity": h2(base, vel)}


def warburton(case, mu):
    """(f_opt, zeta_opt) of Warburton (1982), Table 1, white noise, undamped primary."""
    if case == "force":  # force on the primary, its displacement
        return np.sqrt(1 + mu / 2) / (1 + mu), np.sqrt(mu * (1 + 3 * mu / 4) / (4 * (1 + mu) * (1 + mu / 2)))
    # base acceleration, displacement of the primary relative to the base
    return np.sqrt(1 - mu / 2) / (1 + mu), np.sqrt(mu * (1 - mu / 4) / (4 * (1 + mu) * (1 - mu / 2)))


@pytest.mark.parametrize("case", ["force", "base"])
def test_warburton_formulas_are_the_stationary_points_of_the_symbolic_h2(case):
    import sympy as sp

    (mu, f, z), J = symbolic_h2()
    for value in MASS_RATIOS:
        fo, zo = warburton(case, value)
        at = {mu: value, f: fo, z: zo}
        grad = [float(sp.diff(J[case], s).subs(at)) for s in (f, z)]
        hess = np.array([[float(sp.diff(J[case], a, b).subs(at)) for b in (f, z)] for a in (f, z)])
        assert np.abs(grad).max() < 1e-9 * float(J[case].subs(at))
        assert np.linalg.eigvalsh(hess).min() > 0  # a minimum, not a saddle


def _kd_cd(mu, f, zeta):
    return mu * f**2, 2 * zeta * mu * f


def _tuning(result, mu):
    kd, cd = result.x[:, 0], result.x[:, 1]
    f = np.sqrt(kd / mu)
    return f, cd / (2 * mu * f)


NOISE = {"force": ("absorber_force", "f", "primary_displacement"),
         "base": ("absorber_base", None, "relative_displacement"),
         "base_velocity": ("absorber_base", "d", "relative_displacement")}


def _noise(case, mu):
    model, noise, output = NOISE[case]
    return model, ({"fp": -1.0, "fa": -mu} if noise is None else noise), output


@pytest.mark.parametrize("case", ["force", "base", "base_velocity"])
def test_the_models_objective_is_the_symbolic_h2(classical, case):
    (mu_s, f_s, z_s), J = symbolic_h2()
    rng = np.random.default_rng(3)
    for _ in range(4):
        mu, f, zeta = rng.uniform(0.01, 0.5), rng.uniform(0.6, 1.2), rng.uniform(0.02, 0.5)
        model, noise, output = _noise(case, mu)
        kd, cd = _kd_cd(mu, f, zeta)
        r = optimise(classical[model], ["kd", "cd"], {"kd": (kd / 2, 2 * kd), "cd": (cd / 2, 2 * cd)},
                     f"var:{output}", noise=noise, maxiter=1, M=1.0, K=1.0, m=mu, kd=kd, cd=cd)
        exact = float(J[case].subs({mu_s: mu, f_s: f, z_s: zeta}))
        assert r.fun0[0] == pytest.approx(exact, rel=1e-11)


@pytest.mark.parametrize("case", ["force", "base"])
def test_the_optimiser_finds_warburtons_optimum(classical, case):
    for mu in MASS_RATIOS:
        model, noise, output = _noise(case, mu)
        kd0, cd0 = _kd_cd(mu, 1.0, 0.1)
        result = optimise(classical[model], ["kd", "cd"], {"kd": (kd0 / 10, 10 * kd0), "cd": (cd0 / 100, 100 * cd0)},
                          f"var:{output}", noise=noise, starts=3, seed=1, M=1.0, K=1.0, m=mu, kd=kd0, cd=cd0)
        assert result.converged.all(), result.messages
        fo, zo = warburton(case, mu)
        f, zeta = _tuning(result, mu)
        np.testing.assert_allclose(f, fo, rtol=1e-6)
        np.testing.assert_allclose(zeta, zo, rtol=1e-6)
        assert (result.fun <= result.fun0 * (1 + 1e-12)).all()


def test_base_velocity_optimum_is_the_symbolic_one(classical):
    """White base velocity (the road channel) -> relative displacement: the optimum SymPy solves for."""
    import sympy as sp

    (mu_s, f_s, z_s), J = symbolic_h2()
    numer = [sp.numer(sp.together(sp.diff(J["base_velocity"], s))) for s in (f_s, z_s)]
    solution, = sp.solve(numer, [f_s, z_s], dict=True)
    for mu in (0.05, 0.3):
        kd0, cd0 = _kd_cd(mu, 1.0, 0.1)
        result = optimise(classical["absorber_base"], ["kd", "cd"], {"kd": (kd0 / 10, 10 * kd0),
                                                                     "cd": (cd0 / 100, 100 * cd0)},
                          "var:relative_displacement", noise="d", M=1.0, K=1.0, m=mu, kd=kd0, cd=cd0)
        f, zeta = _tuning(result, mu)
        assert f[0] == pytest.approx(float(solution[f_s].subs(mu_s, mu)), rel=1e-6)
        assert zeta[0] == pytest.approx(float(solution[z_s].subs(mu_s, mu)), rel=1e-6)


def test_the_optimum_does_not_depend_on_the_units_or_the_intensity(classical):
    """The same physical problem in other units (M = 500 kg, K = 2e5 N/m) and W = 1e3: same f, zeta."""
    mu = 0.1
    kd0, cd0 = _kd_cd(mu, 1.0, 0.1)
    unit = optimise(classical["absorber_force"], ["kd", "cd"], None, "var:primary_displacement", noise="f",
                    M=1.0, K=1.0, m=mu, kd=kd0, cd=cd0)
    M, K = 500.0, 2e5
    wn = np.sqrt(K / M)
    big = optimise(classical["absorber_force"], ["kd", "cd"], None, "var:primary_displacement", noise="f",
                   W=1e3, M=M, K=K, m=mu * M, kd=kd0 * K, cd=cd0 * M * wn)
    f = np.sqrt(big.x[0, 0] / (mu * M)) / wn
    zeta = big.x[0, 1] / (2 * mu * M * f * wn)
    f1, z1 = _tuning(unit, mu)
    assert f == pytest.approx(f1[0], rel=1e-7) and zeta == pytest.approx(z1[0], rel=1e-7)
    # x = (F / K) x~(wn t): the variance under white F of intensity W is W wn / K^2 times the unit one
    assert big.fun[0] == pytest.approx(1e3 * wn / K**2 * unit.fun[0], rel=1e-9)


# ----------------------------------------------------------------------- the paper's car


@pytest.fixture(scope="module")
def paper_car():
    from avabsorber.apps.paper import data as paper
    from avabsorber.apps.paper.compute import c2_c6, figure_2

    p = paper.reference_parameters()
    wp, wa = dict(paper.WEIGHTS_PASSIVE), dict(paper.WEIGHTS_ACTIVE)
    xi_opt, J, _, _ = figure_2(p, wp, wa)
    return p, wp, wa, c2_c6(xi_opt, J), J


@pytest.mark.parametrize(("design", "claim"), [("passive", "C2"), ("lqr", "C3")])
def test_the_optimal_xi_is_the_reproductions_refined_grid_minimum(paper_car, design, claim):
    from avabsorber.apps.paper import data as paper
    from avabsorber.apps.paper.compute import absorber_values

    p, wp, wa, claims, J = paper_car
    grid = paper.XI_GRID
    c_lo, c_hi = av.damping_from_ratio(np.array([grid[0], grid[-1]]), p["ms"], p["k"])
    values = absorber_values(p, 0.0)
    del values["c"]  # Den Hartog's kd, cd (eq. 17) stay; the suspension damping varies, as in Figure 2
    result = optimise("absorber", ["c"], {"c": (float(c_lo), float(c_hi))}, "J", design=design, starts=3,
                      **values, **(wp if design == "passive" else wa))
    assert result.converged.all(), result.messages
    xi = av.damping_ratio(result.x[:, 0], p["ms"], p["k"])
    step = grid[1] - grid[0]
    assert np.abs(xi - claims[claim]).max() < step / 100  # the grid's resolution, and far better
    name = "passive_absorber" if design == "passive" else "active_absorber"
    assert result.fun[result.best] <= J[name] * (1 + 1e-12)


def test_the_objective_is_the_closed_loops_J(paper_car):
    """F at the optimum is the design module's J of the same values (a second route), passive and LQR."""
    p, wp, wa, _, _ = paper_car
    values = {k: p[k] for k in ("ms", "mn", "md", "k", "kp", "kd", "cd")} | {"c": p["copt"]}
    for design, weights, build in (("passive", wp, av.passive_design), ("lqr", wa, av.lqr_design)):
        result = optimise("absorber", ["kd", "cd", "c"], None, "J", design=design, W=2.5, **values, **weights)
        assert result.converged.all(), result.messages
        assert result.fun[0] == pytest.approx(float(build("absorber", **result.values()).J(W=2.5)), rel=1e-12)
        assert result.fun0[0] == pytest.approx(float(build("absorber", **values, **weights).J(W=2.5)), rel=1e-12)
        assert result.improvement[0] == pytest.approx(100 * (1 - result.fun[0] / result.fun0[0]))


def test_the_optimum_is_a_local_minimum_that_a_gradient_free_search_cannot_improve(paper_car):
    from scipy.optimize import minimize

    p, wp, _, _, _ = paper_car
    values = {k: p[k] for k in ("ms", "mn", "md", "k", "kp", "kd", "cd")} | {"c": p["copt"]}
    result = optimise("absorber", ["kd", "cd", "c"], None, "J", **values, **wp)
    x = result.x[0]

    def J(log_x):
        theta = dict(zip(("kd", "cd", "c"), np.exp(log_x)))
        return float(av.passive_design("absorber", **(values | theta), **wp).J(W=1.0))

    nm = minimize(J, np.log(x), method="Nelder-Mead", options={"xatol": 1e-9, "fatol": 1e-12, "maxiter": 400})
    assert nm.fun >= result.fun[0] * (1 - 1e-10)
    assert np.allclose(np.exp(nm.x), x, rtol=1e-4)


def test_batched_starts_reach_what_each_start_reaches_alone(classical):
    """The batch changes nothing but rounding: each start's path is its own."""
    mu = 0.2
    kd0, cd0 = _kd_cd(mu, 1.0, 0.1)
    bounds = {"kd": (kd0 / 10, 10 * kd0), "cd": (cd0 / 100, 100 * cd0)}
    args = {"objective": "var:primary_displacement", "noise": "f", "M": 1.0, "K": 1.0, "m": mu}
    together = optimise(classical["absorber_force"], ["kd", "cd"], bounds, starts=4, seed=7, **args)
    for i in range(4):
        alone = optimise(classical["absorber_force"], ["kd", "cd"], bounds, starts=together.x0[i:i + 1], **args)
        np.testing.assert_allclose(alone.x[0], together.x[i], rtol=1e-8)
    assert together.evaluations < sum(together.iterations) + 4  # evaluations were shared


def test_result_summary_is_json_and_consistent(classical):
    mu = 0.1
    kd0, cd0 = _kd_cd(mu, 1.0, 0.1)
    result = optimise(classical["absorber_force"], ["kd", "cd"], None, {"primary_displacement": 1.0,
                                                                        "absorber_stroke": 0.5},
                      noise="f", starts=3, M=1.0, K=1.0, m=mu, kd=kd0, cd=cd0)
    data = json.loads(json.dumps(result.to_dict()))
    assert data["best"]["optimum"] == result.optimum
    assert data["objective"] == "var(primary_displacement) + 0.5 var(absorber_stroke)"
    assert data["starts"][0]["start"] == {"kd": kd0, "cd": cd0}  # the given values are the first start
    assert result.values()["m"] == mu and set(result.values()) == {"M", "K", "m", "kd", "cd"}
    # the weighted sum is the weighted variances of the design at the optimum
    loop = av.passive_design(classical["absorber_force"], **result.values())
    _, _, B2 = classical["absorber_force"].state_space(**result.values())
    Y = av.output_covariance(loop.A, B2, loop.C, W=1.0)
    i, j = (classical["absorber_force"].output_index(o) for o in ("primary_displacement", "absorber_stroke"))
    assert result.fun[result.best] == pytest.approx(Y[i, i] + 0.5 * Y[j, j], rel=1e-12)


@pytest.mark.parametrize(("case", "design", "objective"), [
    ("force", "passive", {"primary_displacement": 1.0, "absorber_stroke": 0.3}),
    ("base", "passive", "var:relative_displacement"),
    ("road", "passive", "J"),
    ("road", "lqr", "J"),
    ("road", "lqr", {"sprung_acceleration": 1.0, "tyre_deflection": 1e4}),
    ("road", "passive", "aw:sprung_acceleration"),
    ("road", "lqr", "aw:sprung_acceleration"),
])
def test_the_gradient_the_optimiser_follows_is_the_finite_difference_one(classical, case, design, objective):
    """Exact gradients (the adjoint here for actuator noise, gradient.py's for road noise) against
    central differences of the batched objective, in the optimiser's coordinates."""
    from avabsorber.apps.paper import data as paper
    from avabsorber.vehicle import optimisation as module

    if case == "road":
        p = paper.reference_parameters()
        values = {k: p[k] for k in ("ms", "mn", "md", "k", "kp", "kd", "cd")} | {"c": p["copt"]}
        problem = module._problem("absorber", ["kd", "cd", "c"], None, objective, None, design, 1.0,
                                  values | dict(paper.WEIGHTS_ACTIVE))
    else:
        mu = 0.15
        model, noise, _ = _noise(case, mu)
        problem = module._problem(classical[model], ["kd", "cd"], {"kd": (0.01, 1.0), "cd": (0.0, 0.5)},
                                  objective, noise, design, 2.0, {"M": 1.0, "K": 1.0, "m": mu})
    rng = np.random.default_rng(11)
    lo, hi = np.array(problem.z_bounds()).T
    Z = lo + (hi - lo) * rng.uniform(0.3, 0.7, size=(3, lo.size))
    F, g = module._evaluate(problem, Z)
    h = 1e-6
    for j in range(lo.size):
        e = np.zeros(lo.size)
        e[j] = h
        Fp, _ = module._evaluate(problem, Z + e)
        Fm, _ = module._evaluate(problem, Z - e)
        np.testing.assert_allclose(g[:, j], (Fp - Fm) / (2 * h), rtol=2e-6, atol=1e-9 * np.abs(F).max())


# ----------------------------------------------------------------------- the command


def test_the_command_optimises_a_user_model_and_reports_json(classical):
    mu = 0.1
    path = classical["absorber_force"].source
    code, out, err = call_main("optimise", path, "--vary", "kd", "cd", "--noise", "f", "--objective",
                               "var:primary_displacement", "--set", "M=1", "K=1", f"m={mu}", "kd=0.1", "cd=0.02",
                               "--starts", "3", "--json")
    assert code == 0, err
    data = json.loads(out)
    f = np.sqrt(data["best"]["optimum"]["kd"] / mu)
    fo, zo = warburton("force", mu)
    assert f == pytest.approx(fo, rel=1e-6)
    assert data["best"]["optimum"]["cd"] / (2 * mu * f) == pytest.approx(zo, rel=1e-6)
    assert len(data["starts"]) == 3 and data["starts"][0]["start"] == {"kd": 0.1, "cd": 0.02}


def test_the_command_on_a_shipped_model_starts_from_its_comparison_design():
    from avabsorber.apps.compare import design_values

    code, out, err = call_main("optimise", "absorber", "--vary", "c", "--bounds", "c=500:20000")
    assert code == 0, err
    start = design_values("absorber", False)["c"]
    assert f"{start:14.6g}" in out and "% lower" in out and "1 converged" in out


@pytest.mark.parametrize(("args", "fragment"), [
    (["--vary", "kx"], "--vary: 'kx' not a parameter of absorber"),
    (["--vary", "kd", "--objective", "var:foo"], "--objective: 'foo' not an output"),
    (["--vary", "kd", "--noise", "wind"], "--noise: 'wind' not an input channel"),
    (["--vary", "kd", "--set", "kd=abc"], "argument --set: must be NAME=NUMBER"),
    (["--vary", "kd", "--bounds", "kd=1"], "argument --bounds: must be NAME=LOW:HIGH"),
    (["--vary", "kd", "--starts", "0"], "argument --starts: must be a positive integer"),
    (["--vary", "kd", "--seed", "-1"], "argument --seed: must be a nonnegative integer"),
    (["--vary", "kd", "--intensity", "-1"], "argument --intensity: must be a positive noise intensity"),
])
def test_the_command_refuses_bad_usage_with_status_2(args, fragment, capsys):
    code, _, err = call_main("optimise", "absorber", *args)
    err = err + capsys.readouterr().err  # argparse writes to the real stderr
    assert code == 2 and fragment in err


# ----------------------------------------------------------------------- Den Hartog against H2-optimal


def test_den_hartog_against_the_h2_optimal_absorber_in_the_report(paper_car):
    from avabsorber.apps.paper.beyond import h2_optimal_absorber
    from avabsorber.apps.paper.report import _h2_markdown

    p, wp, _, claims, J = paper_car
    h2 = h2_optimal_absorber(p, wp, claims["C2"])
    dh, opt = h2["den_hartog"], h2["h2_optimal"]
    assert dh["J"] == pytest.approx(J["passive_absorber"], rel=1e-12)  # the reproduction's Den Hartog J at C2
    for d in (dh, opt):  # each J is the design module's J of its values (a second route)
        values = {k: p[k] for k in ("ms", "mn", "md", "k", "kp")} | {k: d[k] for k in ("kd", "cd", "c")}
        assert d["J"] == pytest.approx(float(av.passive_design("absorber", **values, **wp).J(W=1.0)), rel=1e-12)
    assert h2["converged"] and opt["J"] < dh["J"]
    assert h2["improvement_percent"] == pytest.approx(100 * (1 - opt["J"] / dh["J"]))
    # Den Hartog's tuning ratio is 1 / (1 + mu) (eq. 17)
    assert dh["tuning_ratio"] == pytest.approx(1 / (1 + p["md"] / p["ms"]), rel=1e-12)
    text = "\n".join(_h2_markdown(h2))
    assert "beyond the paper" in text and "BEYOND THE PAPER" in text and f"{h2['improvement_percent']:.3f} %" in text


# ----------------------------------------------------------------------- the driver (projected BFGS across starts)


def _paper_values(design="passive"):
    from avabsorber.apps.paper import data as paper

    p = paper.reference_parameters()
    weights = paper.WEIGHTS_PASSIVE if design == "passive" else paper.WEIGHTS_ACTIVE
    return {k: p[k] for k in ("ms", "mn", "md", "k", "kp", "kd", "cd")} | {"c": p["copt"]} | dict(weights)


def test_many_starts_reach_what_each_start_reaches_alone_or_in_other_batches():
    """200 starts of the paper's passive absorber (kd, cd, c), which has optima at the bounds as well as
    inside: each start's path is its own, so 10 of them alone, and the rest split in two other batches in
    reverse order, reach the same points, values and verdicts as in one batch of 200."""
    values = _paper_values()
    run = lambda starts: optimise("absorber", ["kd", "cd", "c"], None, "J", starts=starts, **values)
    together = run(200)
    assert together.converged.all(), set(together.messages)
    assert len(np.unique(np.round(together.fun / together.fun.min(), 6))) > 1  # several optima: a real test
    alone = np.random.default_rng(5).choice(200, size=10, replace=False)
    rest = np.setdiff1d(np.arange(200), alone)[::-1]
    for part in [[i] for i in alone] + [rest[:63], rest[63:]]:
        r = run(together.x0[part])
        np.testing.assert_allclose(r.x, together.x[part], rtol=1e-7)
        np.testing.assert_allclose(r.fun, together.fun[part], rtol=1e-10)
        assert (r.converged == together.converged[part]).all()
    # one batched evaluation per round for every start: far fewer than the starts' own evaluations
    assert together.evaluations <= 2 * together.iterations.max() + 2


def _scipy_variance(model, values, output, noise_column):
    """An output's variance under unit white noise through one column of [B1 B2], by SciPy's Lyapunov."""
    import scipy.linalg as sl

    params = {p: values[p] for p in model.parameters}
    A, B1, B2 = model.state_space(**params)
    C, _ = model.output_matrices(**params)
    B = np.hstack([B1, B2])[:, [noise_column]]
    X = sl.solve_continuous_lyapunov(A, -B @ B.T)
    c = C[model.output_index(output)]
    return float(c @ X @ c)


def test_starts_at_a_bound_reach_the_bounded_optimum(classical):
    """Warburton's force problem with kd bounded below its optimum: the optimum is kd at its bound and the
    cd that SciPy's Brent search finds on SciPy's variance there.  Starts at that bound, at corners and
    inside all reach it, kd exactly at the bound, and its gradient there points out of the box."""
    from scipy.optimize import minimize_scalar

    from avabsorber.vehicle import optimisation as module

    mu = 0.2
    model = classical["absorber_force"]
    fo, zo = warburton("force", mu)
    kd_opt, cd_opt = _kd_cd(mu, fo, zo)
    (kd_lo, kd_hi), (cd_lo, cd_hi) = (kd_opt / 10, 0.8 * kd_opt), (cd_opt / 100, 100 * cd_opt)
    fixed = {"M": 1.0, "K": 1.0, "m": mu}
    column = (model.disturbances + model.controls).index("f")
    var = lambda cd: _scipy_variance(model, fixed | {"kd": kd_hi, "cd": cd}, "primary_displacement", column)
    cd_star = minimize_scalar(var, bounds=(cd_lo, cd_hi), method="bounded", options={"xatol": 1e-12}).x
    starts = [[kd_hi, cd_lo], [kd_hi, cd_opt], [kd_hi, cd_hi], [kd_lo, cd_lo], [kd_lo, cd_hi], [0.5 * kd_hi, cd_opt]]
    r = optimise(model, ["kd", "cd"], {"kd": (kd_lo, kd_hi), "cd": (cd_lo, cd_hi)}, "var:primary_displacement",
                 noise="f", starts=starts, **fixed)
    assert r.converged.all(), r.messages
    assert (r.x[:, 0] == kd_hi).all()
    np.testing.assert_allclose(r.x[:, 1], cd_star, rtol=1e-6)
    np.testing.assert_allclose(r.fun, var(cd_star), rtol=1e-10)
    problem = module._problem(model, ["kd", "cd"], {"kd": (kd_lo, kd_hi), "cd": (cd_lo, cd_hi)},
                              "var:primary_displacement", "f", "passive", 1.0, fixed)
    _, g = module._evaluate(problem, problem.to_z(r.x))
    assert (g[:, 0] < 0).all()  # F still falls beyond the bound: a bounded optimum, not a stationary point


def _shipped_values(name):
    """The parameters of the paper's absorber car or of the half car (with its absorbers)."""
    from avabsorber.vehicle import cars

    pool = dict(cars.HALF_CAR, **cars.ABSORBERS) if name.startswith("half_car") else _paper_values()
    return {p: pool[p] for p in av.load_model(name).parameters}


def test_a_parameter_the_objective_does_not_depend_on_stays_where_it_starts():
    """The half car's driver position ld enters the seat's acceleration only: for heave and front tyre
    deflection its gradient is exactly zero, so it stays at each start while cf, kf reach the optimum
    that SciPy's Nelder-Mead finds on SciPy's variances without it."""
    import scipy.linalg as sl
    from scipy.optimize import minimize

    values = _shipped_values("half_car")
    objective = {"heave_acceleration": 1.0, "tyre_front": 1e4}
    r = optimise("half_car", ["cf", "kf", "ld"], None, objective, starts=4, seed=2, **values)
    assert r.converged.all(), r.messages
    np.testing.assert_array_equal(r.x[:, 2], r.x0[:, 2])
    assert len(np.unique(r.x0[:, 2])) == 4
    model = av.load_model("half_car")
    rows = [model.output_index(o) for o in objective]

    def F(log_x):
        params = values | dict(zip(("cf", "kf"), np.exp(log_x)))
        A, B1, _ = model.state_space(**params)
        C, _ = model.output_matrices(**params)
        Y = C @ sl.solve_continuous_lyapunov(A, -B1 @ B1.T) @ C.T
        return float(sum(w * Y[i, i] for w, i in zip(objective.values(), rows)))

    nm = minimize(F, np.log(r.x[0, :2] * 1.1), method="Nelder-Mead", options={"xatol": 1e-10, "fatol": 1e-12})
    np.testing.assert_allclose(r.x[:, :2], np.exp(nm.x)[None, :].repeat(4, 0), rtol=1e-5)
    assert r.fun.max() <= nm.fun * (1 + 1e-10)


def test_the_iteration_limit_is_reported_not_converged(classical):
    mu = 0.2
    kd0, cd0 = _kd_cd(mu, 1.0, 0.1)
    args = {"objective": "var:primary_displacement", "noise": "f", "starts": 3, "seed": 1, "M": 1.0, "K": 1.0,
            "m": mu, "kd": kd0, "cd": cd0}
    short = optimise(classical["absorber_force"], ["kd", "cd"], None, maxiter=2, **args)
    assert not short.converged.any() and (short.iterations == 2).all()
    assert all("maxiter = 2 was reached" in m for m in short.messages)
    assert (short.fun < short.fun0).all()  # it did move
    full = optimise(classical["absorber_force"], ["kd", "cd"], None, **args)
    assert full.converged.all() and (full.iterations > 2).all()


def _drive(fun, z0, lo, hi, **options):
    """The driver on a batched synthetic problem fun(i, Z) -> (F, dF/dz), normalised as optimise does."""
    from avabsorber.vehicle import optimisation as module

    options = {"gtol": 1e-10, "ftol": 1e-15, "maxiter": 500} | options
    F0, G0 = fun(np.arange(len(z0)), z0)
    z, _, g, nit, stop, _ = module._minimise(lambda i, Z: (fun(i, Z)[0] / F0[i], fun(i, Z)[1] / F0[i, None]),
                                                 z0, G0 / F0[:, None], lo, hi, **options)
    converged, messages = module._verdicts(stop, module._projected_gradient(z, g, lo, hi), options["maxiter"])
    return z, converged, messages, nit


@pytest.mark.parametrize("V", [1, 3, 6])
def test_the_driver_solves_bounded_least_squares_as_scipys_lsq_linear(V):
    """40 random problems at once, one per start, F = |A z - b|^2 / 2 + 1 within random boxes (some
    bounds active at the solution, some not): the unique minimiser is SciPy's bounded least squares."""
    from scipy.optimize import lsq_linear

    rng = np.random.default_rng(V)
    N = 40
    A = rng.normal(size=(N, V + 3, V)) * rng.uniform(0.3, 3.0, size=(N, 1, V))  # differently scaled columns
    b = rng.normal(size=(N, V + 3)) * 3
    lo = rng.uniform(-2, 0, size=V)
    hi = lo + rng.uniform(0.5, 3, size=V)
    fun = lambda i, Z: (0.5 * ((np.einsum("kij,kj->ki", A[i], Z) - b[i]) ** 2).sum(-1) + 1,
                        np.einsum("kij,ki->kj", A[i], np.einsum("kij,kj->ki", A[i], Z) - b[i]))
    z0 = lo + (hi - lo) * rng.random((N, V))
    z, converged, messages, _ = _drive(fun, z0, lo, hi)
    assert converged.all(), set(messages)
    exact = np.array([lsq_linear(A[k], b[k], bounds=(lo, hi), method="bvls", tol=1e-14).x for k in range(N)])
    np.testing.assert_allclose(z, exact, atol=1e-8)
    at_bound = np.isclose(exact, lo) | np.isclose(exact, hi)
    assert at_bound.any() and not at_bound.all()  # the solutions have bounded and free coordinates


def _rosenbrock(decimals=None, noise=0.0, f_noise=0.0):
    """Rosenbrock's F + 1 (rounded to ``decimals``, with a relative deterministic error ``f_noise``), its
    gradient exact or with a deterministic error ``noise``."""
    def fun(i, Z):
        x, y = Z[:, 0], Z[:, 1]
        hashed = np.modf(np.sin(12.9898e6 * x + 78.233e6 * y) * 43758.5453)[0]  # "random" in (-1, 1)
        F = (1 + (1 - x) ** 2 + 100 * (y - x**2) ** 2) * (1 + f_noise * hashed)
        g = np.stack([-2 * (1 - x) - 400 * x * (y - x**2), 200 * (y - x**2)], axis=-1)
        return (F if decimals is None else np.round(F, decimals)), g + noise * np.sin(1e7 * Z)
    return fun


@pytest.mark.parametrize(("high", "optimum"), [((2.0, 3.0), (1.0, 1.0)), ((0.5, 3.0), (0.5, 0.25))])
def test_the_driver_finds_rosenbrocks_minimum_in_a_box(high, optimum):
    """A curved valley, nonconvex away from it, from 50 starts: (1, 1) inside the box, and (0.5, 0.25)
    when the box ends at x = 0.5 (F's derivative in x is -1 there, pointing out)."""
    lo, hi = np.array([-2.0, -1.0]), np.array(high)
    z0 = lo + (hi - lo) * np.random.default_rng(0).random((50, 2))
    z, converged, messages, _ = _drive(_rosenbrock(), z0, lo, hi)
    assert converged.all(), set(messages)
    np.testing.assert_allclose(z, np.broadcast_to(optimum, z.shape), atol=1e-7)


def test_a_rounded_objective_does_not_stall_the_search_but_a_wrong_gradient_does_and_is_not_convergence():
    """Rosenbrock's F rounded to 1e-13 (as a Lyapunov solution's J is) or even 1e-6, or with an error of
    1e-9 of itself (as the full car's J with 21 parameters varied has): where F changes by no more than its
    noise, the exact gradients judge the steps, and every start reaches gtol.  With gradients 1e-3 wrong
    the searches stall away from the minimum, and no start that stalls is called converged."""
    lo, hi = np.array([-2.0, -1.0]), np.array([2.0, 3.0])
    z0 = lo + (hi - lo) * np.random.default_rng(1).random((20, 2))
    for fun in (_rosenbrock(13), _rosenbrock(6), _rosenbrock(f_noise=1e-9)):
        z, converged, messages, _ = _drive(fun, z0, lo, hi)
        assert converged.all() and all("<= gtol" in m for m in messages), messages
        np.testing.assert_allclose(z, 1.0, atol=1e-8)
    z, converged, messages, _ = _drive(_rosenbrock(6, noise=1e-3), z0, lo, hi)
    far = np.abs(z - 1).max(-1) > 1e-5
    assert far.any() and not converged[far].any(), messages
    assert all("not a stationary point" in m or "maxiter" in m for m, f in zip(messages, far) if f)


@pytest.mark.parametrize(("model", "design", "objective", "V"), [
    ("absorber", "lqr", {"sprung_acceleration": 1.0, "tyre_deflection": 1e4}, 4),
    ("absorber", "passive", "J", 1),
    ("half_car_absorbers", "passive", {"heave_acceleration": 1.0, "stroke_front": 1.0, "tyre_rear": 1.0}, 4),
])
def test_the_memory_estimate_that_limits_the_starts_bounds_an_evaluations_peak(model, design, objective, V):
    """tracemalloc's peak of one batched evaluation of 256 designs is below the estimate per design that
    refuses too many starts (the costliest paths: variances of several outputs, of an LQR loop)."""
    import tracemalloc

    from avabsorber.vehicle import optimisation as module

    m = av.load_model(model)
    weights = {"rho0": 1.0, "rho1": 5e4, "rho2": 5e3, "rho3": 1e-5}
    values = _shipped_values(model) | {w: v for w, v in weights.items() if w in m.weights}
    vary = [p for p in m.parameters if module._kinds(m)[p] in ("stiffness", "damping")][:V]
    problem = module._problem(model, vary, None, objective, None, design, 1.0, values)
    lo, hi = np.array(problem.z_bounds()).T
    Z = lo + (hi - lo) * np.random.default_rng(0).uniform(0.3, 0.7, (256, V))
    module._evaluate(problem, Z[:2])  # imports and caches outside the measurement
    tracemalloc.start()
    try:
        module._evaluate(problem, Z)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak <= 256 * module._design_bytes(problem), (peak / 256, module._design_bytes(problem))
    assert module._max_starts(problem) * module._design_bytes(problem) <= module._MEMORY_BUDGET


# --- bounds that reach an undamped design, the command's usage errors, the bounded optimum, against SciPy's Brent search


QUARTER = {"ms": 454.5, "mn": 45.45, "k": 27625.0, "kp": 221000.0, "c": 2801.0, "rho1": 5e4, "rho2": 5e3}


def scipy_J(model, values, W=1.0):
    """J = tr(diag(w) C X C^T), A X + X A^T + B1 W B1^T = 0, by SciPy (passive design)."""
    model = av.load_model(model)
    params = {p: values[p] for p in model.parameters}
    A, B1, _ = model.state_space(**params)
    C, _ = model.output_matrices(**params)
    w = np.asarray(model.output_weights(**{k: values[k] for k in model.weights}), dtype=float)
    X = sl.solve_continuous_lyapunov(A, -W * B1 @ B1.T)
    return float(w @ np.diag(C @ X @ C.T))


@functools.cache
def quarter_car_optimal_c() -> float:
    """The least-J suspension damping of the quarter car, by SciPy's bounded Brent search on scipy_J."""
    J = lambda c: scipy_J("conventional", QUARTER | {"c": c})
    return float(minimize_scalar(J, bounds=(100.0, 3e4), method="bounded", options={"xatol": 1e-6}).x)


def test_no_start_reports_convergence_where_it_is_not_at_the_optimum_when_a_step_reaches_an_undamped_bound():
    """c in [0, 3e4]: at c = 0 the quarter car is undamped (J infinite).  A start above the optimum
    steps to that bound first; the optimiser used to stop there with scipy's "relative reduction"
    flag and report the start itself as converged."""
    starts = [[500.0], [2801.0], [6000.0], [12000.0], [29000.0]]
    r = optimise("conventional", ["c"], {"c": (0.0, 3e4)}, "J", starts=starts, **QUARTER)
    c_star = quarter_car_optimal_c()
    assert np.isfinite(r.fun).all()
    for i in np.flatnonzero(r.converged):  # whatever is called converged is the optimum
        assert r.x[i, 0] == pytest.approx(c_star, rel=1e-5), (i, r.messages[i])
    assert r.converged.all(), r.messages  # and the infeasible trial point is backtracked from


def _model_file():
    """A generated file given by path (no comparison design: its values come from --set or --values)."""
    from pathlib import Path

    import avabsorber.generated

    return Path(avabsorber.generated.__file__).parent / "conventional.py"


@pytest.mark.parametrize(("args", "fragment"), [
    # a model file without values: plot says so with status 2; optimise said "missing parameter" with 1
    (["--vary", "c"], "missing values of conventional: 'ms', 'mn', 'k', 'kp' (give them with --set NAME=VALUE"),
    (["--vary", "c", "--set", "ms=400", "mn=40", "k=2e4", "kp=2e5"],
     "objective J needs the weights of conventional: 'rho1', 'rho2'"),
    # bounds that are empty: a refusal of the option's value, as --starts 0 is
    (["--vary", "c", "--bounds", "c=2000:1000"], "argument --bounds: must be NAME=LOW:HIGH with LOW < HIGH"),
    # numpy's "expected non-negative integer", status 1
    (["--vary", "c", "--seed", "-1"], "argument --seed: must be a nonnegative integer"),
    # a start outside the given bounds: the options contradict each other
    (["--vary", "c", "--set", "ms=400", "mn=40", "k=2e4", "kp=2e5", "rho1=1", "rho2=1", "c=5000",
      "--bounds", "c=100:1000"], "--bounds c=100:1000 does not contain its start c = 5000"),
])
def test_the_command_refuses_missing_values_and_bad_option_values_with_status_2(args, fragment, capsys):
    from conftest import call_main

    code, _, err = call_main("optimise", _model_file(), *args)
    err = err + capsys.readouterr().err  # argparse writes to the real stderr
    assert code == 2 and fragment in err, (code, err)


@pytest.mark.parametrize("lo, hi", [(100.0, 1000.0), (1000.0, 4000.0), (2000.0, 2e4), (6000.0, 3e4)])
def test_the_optimum_within_bounds_is_scipys_bounded_minimum_or_the_nearest_bound(lo, hi):
    """The least J of the quarter car over c in [lo, hi]: c* (SciPy's Brent on SciPy's J) clipped to the bounds,
    from starts at both bounds and inside, every one converged there."""
    c_star = quarter_car_optimal_c()
    r = optimise("conventional", ["c"], {"c": (lo, hi)}, "J", starts=[[lo], [np.sqrt(lo * hi)], [hi]], **QUARTER)
    assert r.converged.all(), r.messages
    np.testing.assert_allclose(r.x[:, 0], np.clip(c_star, lo, hi), rtol=1e-6)
    np.testing.assert_allclose(r.fun, [scipy_J("conventional", QUARTER | {"c": c}) for c in r.x[:, 0]], rtol=1e-10)


def test_an_optimum_outside_the_default_bounds_is_reported_on_its_bound(classical, capsys):
    """Warburton's cd (force on the primary, mu = 0.1) is below the default bounds cd0 / 10 .. 10 cd0 when
    the start cd0 is 30 times it: the start converges on the lower bound of cd, and the result, its
    message, the summary and the CLI's table say so; kd stays interior."""
    from avabsorber.apps.cli import _print_optimum

    mu = 0.1
    fo, zo = warburton("force", mu)
    kd_opt, cd_opt = _kd_cd(mu, fo, zo)
    model, noise, output = _noise("force", mu)
    result = optimise(classical[model], ["kd", "cd"], None, f"var:{output}", noise=noise, starts=1, seed=1,
                      M=1.0, K=1.0, m=mu, kd=kd_opt, cd=30 * cd_opt)
    low = result.bounds["cd"][0]
    assert low == pytest.approx(3 * cd_opt) and cd_opt < low
    assert result.x[0, 1] == pytest.approx(low, rel=1e-12)
    assert result.active_bounds == ({"cd": "lower"},)
    assert "optimum on the lower bound of cd, not an interior optimum" in result.messages[0]
    assert result.to_dict()["best"]["active_bounds"] == {"cd": "lower"}
    _print_optimum(result)
    out = capsys.readouterr().out
    assert "on the lower bound" in out and "not an interior optimum" in out
    # an interior optimum has none
    inner = optimise(classical[model], ["kd", "cd"], None, f"var:{output}", noise=noise, starts=1, seed=1,
                     M=1.0, K=1.0, m=mu, kd=kd_opt, cd=cd_opt)
    assert inner.active_bounds == ({},) and "bound" not in inner.messages[0]


def test_a_travel_constraint_under_a_white_force_holds_where_scipys_lyapunov_reaches_its_bound(classical):
    """The force-excited absorber (noise through the actuator column, the adjoint route of the optimiser),
    cd varied: the unconstrained optimum's travel is cut by a fifth, more damping is the only way, so the
    constrained optimum is the cd where SciPy's Lyapunov variance of the stroke equals the bound."""
    from scipy.optimize import brentq

    model, mu = classical["absorber_force"], 0.1
    values = {"M": 1.0, "K": 1.0, "m": mu, "kd": mu * 0.9**2, "cd": 0.05}
    column = (model.disturbances + model.controls).index("f")
    common = dict(noise="f", W=1.0, **{k: v for k, v in values.items() if k != "cd"})
    free = optimise(model, ["cd"], {"cd": (1e-3, 1.0)}, "var:primary_displacement", cd=0.05, **common)
    stroke = lambda cd: _scipy_variance(model, values | {"cd": cd}, "absorber_stroke", column) ** 0.5
    bound = 0.8 * stroke(free.x[0, 0])
    root = brentq(lambda cd: stroke(cd) - bound, free.x[0, 0], 1.0, xtol=1e-15, rtol=1e-14)
    held = optimise(model, ["cd"], {"cd": (1e-3, 1.0)}, "var:primary_displacement", cd=0.05,
                    constraints=[("rms:absorber_stroke", "<=", bound)], **common)
    assert held.x[0, 0] == pytest.approx(root, rel=1e-6) and held.converged[0]
    assert held.active_constraints[0] == (held.constraints[0],) and held.constraint_values[0, 0] == pytest.approx(bound)
    assert held.fun[0] > free.fun[0]


def test_a_numerically_singular_quasi_newton_block_marks_its_row_for_a_reset():
    """A free block of B that rounding made singular gives NaN steps in its row only (the driver then resets
    that row's B to the scaled identity); the other rows keep their exact Newton steps."""
    from avabsorber.numerics.bfgs import _newton_steps

    M = np.stack([2 * np.eye(2), np.ones((2, 2)), np.array([[4.0, 1.0], [1.0, 3.0]])])
    g = np.array([[1.0, 2.0], [3.0, 4.0], [1.0, -1.0]])
    d = _newton_steps(M, g)
    assert np.isnan(d[1]).all()
    np.testing.assert_allclose(d[[0, 2]], -np.linalg.solve(M[[0, 2]], g[[0, 2], :, None])[..., 0], rtol=1e-14)


def test_a_held_coordinate_with_a_zero_curvature_resets_its_start_instead_of_stepping_to_nan():
    """A coordinate held at its bound moves by -g_j / B_jj: with B_jj = 0 (rounding in the update) the step of
    that start alone is reset to the scaled identity's, finite, and the other start keeps its step."""
    from avabsorber.numerics import bfgs

    z = np.array([[0.0, 0.5], [0.3, 0.5]])
    g = np.array([[1.0, 0.2], [0.1, 0.2]])  # start 0 pushes out of the box through its lower bound z_0 = 0
    B = np.stack([np.array([[0.0, 0.0], [0.0, 2.0]]), np.array([[2.0, 0.0], [0.0, 2.0]])])
    run = bfgs._Run(z=z, f=np.ones(2), g=g, B=B.copy(), fresh=np.zeros(2, bool), d=np.zeros((2, 2)),
                    slope=np.zeros(2), held=np.zeros((2, 2), bool), alpha=np.ones(2), trials=np.zeros(2, int),
                    flat=np.zeros(2, int), nit=np.zeros(2, int), stop=np.zeros(2, int))
    lo, hi = np.zeros(2), np.ones(2)
    bfgs._directions(run, np.arange(2), lo, hi)
    assert not np.isfinite(run.d[0]).all() and np.isfinite(run.d[1]).all()
    kept = run.d[1].copy()
    bfgs._descent_directions(run, np.arange(2), lo, hi)
    assert np.isfinite(run.d).all() and run.fresh[0] and not run.fresh[1]
    np.testing.assert_array_equal(run.d[1], kept)


def test_a_warm_start_whose_first_step_is_not_finite_resets_and_still_minimises(monkeypatch):
    """_minimise from an outer loop's previous B0: where its first quasi-Newton step is not finite (a B0 that
    rounding made singular, here the step itself made NaN) the start resets to the scaled identity instead of
    stepping to NaN, and reaches the minimum of a convex quadratic."""
    from avabsorber.numerics import bfgs

    solve = bfgs._newton_steps
    calls = []

    def first_step_singular(M, g):
        calls.append(1)
        d = solve(M, g)
        return np.full_like(d, np.nan) if len(calls) == 1 else d

    monkeypatch.setattr(bfgs, "_newton_steps", first_step_singular)

    H = np.array([[3.0, 1.0], [1.0, 2.0]])
    x_min = np.array([0.3, 0.6])

    def evaluate(i, Z):
        if not np.isfinite(Z).all():  # as a model refuses a non-finite parameter
            raise ValueError(f"non-finite trial point {Z}")
        r = Z - x_min
        return 0.5 * np.einsum("ni,ij,nj->n", r, H, r) + 1.0, r @ H

    z0 = np.array([[0.9, 0.1]])
    f0, g0 = evaluate(None, z0)
    B0 = np.array([[[2.0, 0.5], [0.5, 1.0]]])  # positive definite: taken as the warm start
    z, f, g, nit, stop, calls = bfgs._minimise(evaluate, z0, g0, np.zeros(2), np.ones(2), 1e-12, 0.0, 200,
                                              f0=f0, B0=B0)
    np.testing.assert_allclose(z[0], x_min, atol=1e-8)
