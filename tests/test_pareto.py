"""Pareto fronts of comfort, road holding and travel (avabsorber.apps.pareto)."""

import math
import sys

import numpy as np
import pytest

import avabsorber as av
from avabsorber.apps.pareto import OUTPUTS, nondominated, pareto_figure, pareto_front, weight_grid, write_pareto_figure

WEIGHTS = np.array([[0.6, 0.2, 0.2], [0.2, 0.6, 0.2], [0.2, 0.2, 0.6], [1 / 3, 1 / 3, 1 / 3]])


@pytest.fixture(scope="module")
def values():
    from avabsorber.apps.paper import data as paper

    p = paper.reference_parameters()
    return {k: p[k] for k in ("ms", "mn", "md", "k", "kp", "kd", "cd")} | {"c": p["copt"]}


@pytest.fixture(scope="module")
def front(values):
    return pareto_front("absorber", weights=WEIGHTS, W=2.0, **values)


def test_every_point_is_optimal_for_its_own_weighting_among_all_points(front):
    """F_i(theta_i) <= F_i(theta_j): point i minimises its weighting, so no other point's design beats it there."""
    F = (front.weights / front.reference_rms**2) @ (front.rms**2).T  # F[i, j] = F_i(theta_j)
    assert front.converged.all()
    assert (np.diag(F)[:, None] <= F * (1 + 1e-9)).all()
    assert (np.diag(F) < front.weights.sum(axis=1) * (1 - 1e-3)).all()  # each improves on the reference (F = 1)


def test_the_rms_values_are_the_designs_own(front, values):
    for i in range(len(front.weights)):
        design = av.passive_design("absorber", **(values | dict(zip(front.vary, front.parameters[i]))),
                                   rho1=0.0, rho2=0.0, rho3=0.0)
        rms = design.rms(W=2.0)
        np.testing.assert_allclose(front.rms[i], [rms[o] for o in OUTPUTS], rtol=1e-10)
    reference = av.passive_design("absorber", **values, rho1=0.0, rho2=0.0, rho3=0.0).rms(W=2.0)
    np.testing.assert_allclose(front.reference_rms, [reference[o] for o in OUTPUTS], rtol=1e-10)


def test_nondominated_is_the_brute_force_definition():
    rng = np.random.default_rng(5)
    P = rng.integers(0, 5, size=(40, 3)).astype(float)  # ties included
    expected = [not any((P[j] <= P[i]).all() and (P[j] < P[i]).any() for j in range(len(P))) for i in range(len(P))]
    np.testing.assert_array_equal(nondominated(P), expected)


@pytest.mark.parametrize(("k", "divisions", "interior"), [(3, 4, True), (3, 4, False), (2, 5, True), (4, 2, False)])
def test_weight_grid_is_the_simplex_lattice(k, divisions, interior):
    w = weight_grid(k, divisions, interior=interior)
    n = divisions + (k if interior else 0)
    expected = math.comb(n - 1, k - 1) if interior else math.comb(n + k - 1, k - 1)
    assert w.shape == (expected, k) and np.allclose(w.sum(axis=1), 1)
    assert (w > 0).all() if interior else (w == 0).any()
    assert len({tuple(r) for r in w}) == len(w)


def test_the_figure_is_a_matplotlib_figure_outside_pyplot(front, tmp_path):
    before = sys.modules.get("matplotlib.pyplot")
    fig = pareto_figure(front)
    assert type(fig).__name__ == "Figure" and len(fig.axes) == 3  # two panels and the colour bar
    path = write_pareto_figure(front, tmp_path / "pareto.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    if before is None:
        assert "matplotlib.pyplot" not in sys.modules or not sys.modules["matplotlib.pyplot"].get_fignums()


@pytest.mark.parametrize(("kwargs", "error", "match"), [
    ({"outputs": ("sprung_acceleration",)}, ValueError, "at least two distinct outputs"),
    ({"outputs": ("sprung_acceleration", "wheel")}, KeyError, "no output 'wheel'"),
    ({"weights": [[1.0, -1.0, 0.5]]}, ValueError, "weights must be nonnegative"),
    ({"weights": [[0.0, 0.0, 0.0]]}, ValueError, "each row with a positive weight"),
])
def test_bad_requests_are_refused_by_name(values, kwargs, error, match):
    with pytest.raises(error, match=match):
        pareto_front("absorber", **kwargs, W=1.0, **values)


def test_the_intensity_is_required_because_the_rms_values_scale_with_it(values):
    with pytest.raises(TypeError, match="required keyword-only argument: 'W'"):
        pareto_front("absorber", weights=[[1.0, 1.0, 1.0]], **values)
