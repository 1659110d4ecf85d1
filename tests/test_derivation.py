"""The derivation against the paper's printed equations and a second route.

Reina and Delle Rose (2016): eqs. (1)-(3) (equations of motion), (7) (A, B1,
B2) and (14) (Q, N, R); the printed forms are in avabsorber.derive.paper.
"""

import importlib

import pytest
import sympy as sp

from avabsorber.derive import paper
from avabsorber.derive.equations import derive_model, equations_of_motion
from avabsorber.derive.lagrange import state_space_lagrange
from avabsorber.derive.layouts import CATALOGUE


def layout(name):
    return importlib.import_module(f"avabsorber.derive.layouts.{name}").LAYOUT


@pytest.fixture(scope="module")
def absorber():
    model = derive_model(layout("absorber"))
    _, symbols = equations_of_motion(layout("absorber"))
    symbols = dict(symbols)
    symbols.update({str(s): s for s in model.parameters + model.weights + model.controls})
    return model, symbols


def is_zero(m):
    return sp.simplify(m) == sp.zeros(*m.shape)


def test_equations_of_motion_are_eqs_1_to_3(absorber):
    model, symbols = absorber
    printed = paper.printed("eoms", symbols)
    assert len(printed) == len(model.eoms) == 3
    for ours, theirs in zip(model.eoms, printed):
        assert sp.simplify(ours - theirs) == 0


@pytest.mark.parametrize("key", ["A", "B1", "B2"])
def test_state_space_is_eq_7(absorber, key):
    model, symbols = absorber
    assert is_zero(getattr(model, key) - paper.printed(key, symbols))


@pytest.mark.parametrize("key", ["Q", "N", "R"])
def test_cost_expansion_is_eq_14(absorber, key):
    model, symbols = absorber
    assert is_zero(getattr(model, key) - paper.printed(key, symbols))


def test_state_vector_is_eq_4(absorber):
    model, _ = absorber
    assert model.state_definitions == ("zs - zn", "zs'", "zn - h", "zn'", "zd - zs", "zd'")


def test_printed_matrix_that_differs_is_caught(absorber):
    """The comparison can fail: a transcription with one sign flipped differs."""
    model, symbols = absorber
    wrong = paper.printed("A", symbols)
    wrong[1, 4] = -wrong[1, 4]
    assert not is_zero(model.A - wrong)


@pytest.mark.parametrize("name", CATALOGUE)
def test_lagrange_route_agrees(name):
    model = derive_model(layout(name))
    A, B1, B2 = state_space_lagrange(layout(name))
    assert is_zero(model.A - A)
    assert is_zero(model.B1 - B1)
    assert is_zero(model.B2 - B2)


@pytest.mark.parametrize("name", CATALOGUE)
def test_cost_is_weighted_outputs(name):
    """Q, N, R reproduce the integrand of eq. (12) for any x and u."""
    model = derive_model(layout(name))
    x = sp.Matrix(model.states)
    u = sp.Matrix(model.controls)
    y = model.C * x + (model.D * u if model.controls else sp.zeros(len(model.outputs), 1))
    weights = dict(layout(name).cost)
    integrand = 0
    for i, o in enumerate(model.outputs):
        if o in weights:
            w = weights[o]
            integrand += (sp.Symbol(w, nonnegative=True) if isinstance(w, str) else w) * y[i] ** 2
    quad = (x.T * model.Q * x)[0]
    if model.controls:
        quad += 2 * (x.T * model.N * u)[0] + (u.T * model.R * u)[0]
    assert sp.cancel(sp.together(quad - integrand)) == 0


def test_active_suspension_actuator_acts_between_bodies():
    model = derive_model(layout("active_suspension"))
    ms, mn = model.parameters[:2]
    assert model.B2 == sp.Matrix([0, 1 / ms, 0, -1 / mn])
