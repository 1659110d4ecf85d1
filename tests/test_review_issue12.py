"""Hostile review of issue 12: gradients, the optimiser, the generated derivatives, the Pareto front.

Every check here uses a route of its own: SciPy's Lyapunov and Riccati
solvers on the model's matrices, differenced centrally, and SciPy's scalar
minimiser on that J, never the gradient or design code under review.
"""

import functools

import numpy as np
import pytest
import scipy.linalg as sl
from scipy.optimize import minimize_scalar

import avabsorber as av
from avabsorber.vehicle.optimisation import optimise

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


# ----------------------------------------------------------------------- the command's usage errors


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


# ----------------------------------------------------------------------- gradients by SciPy's solvers


def _scipy_measures(model, values, Wm, design, sensors=None):
    """(J, variances) of the passive, LQR or LQG loop, from SciPy's CARE and Lyapunov solvers on the
    model's matrices (for LQG the z = (x, e) loop of the Kalman filter of ``sensors``)."""
    params = {p: values[p] for p in model.parameters}
    A, B1, B2 = model.state_space(**params)
    C, D = model.output_matrices(**params)
    w = np.asarray(model.output_weights(**{k: values[k] for k in model.weights}), dtype=float)
    if design == "passive":
        Az, Bz, Nz, Cz = A, B1, Wm, C
    else:
        Q, N, R = model.cost(**values)
        P = sl.solve_continuous_are(A, B2, Q, R, s=N)
        K = np.linalg.solve(R, B2.T @ P + N.T)
        Az, Bz, Nz, Cz = A - B2 @ K, B1, Wm, C - D @ K
    if design == "lqg":
        n = model.n
        Cm = np.array([C[model.output_index(s)] for s in sensors])
        V = np.diag(list(sensors.values()))
        Pf = sl.solve_continuous_are(A.T, Cm.T, B1 @ Wm @ B1.T, V)
        L = Pf @ Cm.T @ np.linalg.inv(V)
        Az = np.block([[A - B2 @ K, B2 @ K], [np.zeros((n, n)), A - L @ Cm]])
        Bz = np.block([[B1, np.zeros((n, len(V)))], [B1, -L]])
        Nz, Cz = sl.block_diag(Wm, V), np.hstack([C - D @ K, D @ K])
    X = sl.solve_continuous_lyapunov(Az, -Bz @ Nz @ Bz.T)
    y = np.diag(Cz @ X @ Cz.T)
    return float(w @ y), y


@pytest.mark.parametrize("design", ["passive", "lqr", "lqg"])
def test_gradients_of_a_two_road_car_under_correlated_roads_match_scipys_central_differences(design):
    """half_car_absorbers under a full 2 x 2 road intensity (correlated front and rear), every parameter and
    weight: J_gradient and variance_gradient against central differences of _scipy_measures."""
    from test_review_vehicle import base_values

    from avabsorber.vehicle.gradient import J_gradient, variance_gradient
    from avabsorber.vehicle.road import intensity_matrix

    name = "half_car_absorbers"
    model = av.load_model(name)
    values = dict(base_values(name), rho0=1.0, rho1=5e4, rho2=5e3, rho3=1e-5)
    Wm = 1e-3 * np.array([[1.0, 0.6], [0.6, 0.9]])
    sensors = {"heave_acceleration": 1e-3, "stroke_front": 1e-6, "stroke_rear": 1e-6} if design == "lqg" else None
    J, dJ = J_gradient(model, W=intensity_matrix(Wm), design=design, sensors=sensors, **values)
    v, dv = variance_gradient(model, W=intensity_matrix(Wm), design=design, sensors=sensors, **values)
    J0, v0 = _scipy_measures(model, values, Wm, design, sensors)
    assert J == pytest.approx(J0, rel=1e-10)
    floor = 1e-12 * v0.max()  # a passive loop's actuator force is identically zero
    np.testing.assert_allclose(v, v0, rtol=1e-9, atol=floor)
    for k, name in enumerate(model.parameters + model.weights):
        h = 1e-5 * values[name]
        (Jp, vp), (Jm, vm) = (_scipy_measures(model, values | {name: values[name] + s}, Wm, design, sensors)
                              for s in (h, -h))
        assert abs(dJ[k] - (Jp - Jm) / (2 * h)) * values[name] < 1e-6 * J0, name
        err = np.abs(dv[k] - (vp - vm) / (2 * h)) * values[name] / np.maximum(v0, floor)
        assert err.max() < 1e-5, (name, err.max())
