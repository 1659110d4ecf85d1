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

QUARTER = dict(ms=454.5, mn=45.45, k=27625.0, kp=221000.0, c=2801.0, rho1=5e4, rho2=5e3)


def scipy_J(model, values, W=1.0):
    """J = tr(diag(w) C X C^T), A X + X A^T + B1 W B1^T = 0, by SciPy (passive design)."""
    model = av.load_model(model)
    params = {p: values[p] for p in model.parameters}
    A, B1, _ = model.state_space(**params)
    C, _ = model.output_matrices(**params)
    w = np.asarray(model.output_weights(**{k: values[k] for k in model.weights}), dtype=float)
    X = sl.solve_continuous_lyapunov(A, -W * B1 @ B1.T)
    return float(w @ np.diag(C @ X @ C.T))


@functools.lru_cache(maxsize=None)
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
])
def test_the_command_refuses_missing_values_and_bad_option_values_with_status_2(args, fragment, capsys):
    from conftest import call_main

    code, _, err = call_main("optimise", _model_file(), *args)
    err = err + capsys.readouterr().err  # argparse writes to the real stderr
    assert code == 2 and fragment in err, (code, err)
