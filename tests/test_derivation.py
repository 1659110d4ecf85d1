"""The derivation against the paper's printed equations and a second route.

Reina and Delle Rose (2016): eqs. (1)-(3) (equations of motion), (7) (A, B1,
B2) and (14) (Q, N, R); the printed forms are in avabsorber.derive.paper.
"""

import numpy as np
import pytest
import sympy as sp

from avabsorber.derive import paper
from avabsorber.derive.equations import equations_of_motion
from avabsorber.derive.lagrange import generalised_lagrange, lagrange_matrices, state_space_lagrange
from avabsorber.derive.layout import Body, Layout, Road, Spring, Acceleration
from avabsorber.derive.layouts import CATALOGUE

from derive_cache import derived, layout
import random


@pytest.fixture(scope="module")
def absorber():
    model = derived("absorber")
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


POINT_MASS = [n for n in CATALOGUE if all(isinstance(b, Body) for b in layout(n).bodies) and not layout(n).nodes]
# Massless nodes have no state of eq. (4) per coordinate: their state space is checked against
# Newton's law in the frequency domain (below), their generalised matrices against Lagrange (above).
NODES = [n for n in CATALOGUE if layout(n).nodes]
# Every layout, the largest (full_car_absorbers, about 4 s of its second route) included.
LAGRANGE = list(CATALOGUE)


@pytest.mark.parametrize("name", LAGRANGE)
def test_generalised_matrices_agree_with_lagrange(name):
    """M, C, K, Ch, Kh, Bu of virtual work on linearised kinematics equal the Hessians of the exact
    energies (sympy.physics.mechanics frames, nonlinear point heights) at rest."""
    model = derived(name)
    theirs = generalised_lagrange(layout(name))
    for key, ours in model.generalised.items():
        assert is_zero(ours - theirs[key]), key


def test_lagrange_equations_and_energy_hessians_agree():
    """Both linearisations of the second route: LagrangesMethod's exact equations and the Hessians."""
    a = generalised_lagrange(layout("half_car_absorbers"), equations=True)
    b = generalised_lagrange(layout("half_car_absorbers"))
    for key in a:
        assert is_zero(a[key] - b[key]), key


@pytest.mark.parametrize("name", POINT_MASS)
def test_lagrange_route_agrees(name):
    """Mass and force matrices exactly; A, B1, B2 exactly when M is diagonal, else numerically."""
    model = derived(name)
    matrices = lagrange_matrices(layout(name))
    M, F, _ = matrices
    assert is_zero(model.mass_matrix - M) and is_zero(model.forcing - F)
    if model.solved:
        A, B1, B2 = state_space_lagrange(layout(name), matrices=matrices)
        assert is_zero(model.A - A) and is_zero(model.B1 - B1) and is_zero(model.B2 - B2)
    rng = np.random.default_rng(4)
    values = {p: rng.uniform(1.0, 100.0) for p in layout(name).parameters() + layout(name).weights()}
    expected = model.evaluate(values)
    for key, value in zip(("A", "B1", "B2"), state_space_lagrange(layout(name), values, matrices)):
        np.testing.assert_allclose(value, expected[key], rtol=1e-12, atol=1e-12, err_msg=key)


def test_inerter_model_solves_for_the_accelerations_numerically():
    """A non-diagonal mass matrix is not inverted symbolically: the entries of G are placeholders."""
    model = derived("inerter_suspension")
    assert not model.solved and not model.mass_matrix.is_diagonal()
    assert {str(g) for g, _, _ in model.placeholders()} <= {str(s) for s in model.A.free_symbols}
    assert derived("absorber").solved and derived("absorber").placeholders() == ()


def test_internal_symbols_do_not_collide_with_parameters():
    """Parameters named like the time and the states are parameters, not the internal symbols."""
    layout_ = Layout(
        name="clash", bodies=(Body("s", "t", "x1"), Body("n", "x2", "q_s")), roads=(Road("road"),),
        elements=(Spring("x1", "s", "n", "x1"), Spring("q_s", "n", "road", "q_s")),
        outputs=(Acceleration("acc", "s"),),
    )
    from avabsorber.derive.equations import derive_model

    model = derive_model(layout_)
    t, x1 = sp.Symbol("t", positive=True), sp.Symbol("x1", positive=True)
    assert model.A[1, 0] == -x1 / t
    A, _, _ = state_space_lagrange(layout_)
    assert is_zero(model.A - A)


@pytest.mark.parametrize("name", POINT_MASS)
def test_cost_is_weighted_outputs(name):
    """Q, N, R reproduce the integrand of eq. (12) for any x and u (closed forms: point-mass layouts;
    rigid-body models form them numerically, checked in test_codegen)."""
    model = derived(name)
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
    model = derived("active_suspension")
    ms, mn = model.parameters[:2]
    assert model.B2 == sp.Matrix([0, 1 / ms, 0, -1 / mn])


@pytest.mark.parametrize("name", NODES)
def test_massless_node_models_respond_as_newtons_law_in_the_frequency_domain(name):
    """C (sI - A)^-1 B + D of the shipped module equals the solve of (M s^2 + C s + K) z = ...
    with one force balance per node (tests/derive_newton.py), at random parameters; its
    poles are stable (no artificial zero mode)."""
    import importlib

    from derive_newton import descriptor_response

    module = importlib.import_module(f"avabsorber.generated.{name}")
    rng = np.random.default_rng(11)
    scale = {"ms": 450.0, "mn": 45.0, "k": 2.8e4, "kp": 2.2e5, "c": 2.8e3, "b": 50.0}
    values = {p: scale.get(p, 1e3) * rng.uniform(0.5, 2.0) for p in module.PARAMETERS}
    A, B1, B2 = module.state_space(**values)
    C, D = module.outputs(**values)
    s = 1j * np.array([0.5, 4.0, 40.0, 400.0])
    B = np.hstack([B1, B2])
    DD = np.hstack([np.zeros((C.shape[0], B1.shape[1])), D])
    ours = np.array([C @ np.linalg.solve(sk * np.eye(A.shape[0]) - A, B) + DD for sk in s])
    theirs = descriptor_response(layout(name), values, s)
    np.testing.assert_allclose(ours, theirs, rtol=1e-10, atol=1e-12 * np.abs(theirs).max())
    assert np.linalg.eigvals(A).real.max() < 0


def _random_rational(rng, symbols):
    """A seeded sum of monomials over sums of monomials (negative powers too), as derive builds."""
    def monomial():
        c = sp.Rational(int(rng.integers(-5, 6)) or 1, int(rng.integers(1, 4)))
        return c * sp.Mul(*(s ** int(rng.integers(-1, 3)) for s in rng.choice(symbols, 2)))

    def poly(terms):
        return sp.Add(*(monomial() for _ in range(terms)))
    return sp.expand(sum(poly(2) / poly(2) for _ in range(int(rng.integers(1, 3)))))


def test_fast_cancel_is_sympys_cancel_exactly():
    """derive's ``_cancel`` (in the sparse polynomial ring) returns what ``sp.cancel`` returns,
    form included (the generated code is printed from it), for random rational functions;
    with a float or a function in it, it is ``sp.cancel`` itself."""
    from avabsorber.derive.equations import _cancel

    rng = np.random.default_rng(7)
    symbols = sp.symbols("a b kf kr ms Iy", positive=True)
    for _ in range(20):
        e = _random_rational(rng, symbols)
        assert _cancel(e) == sp.cancel(e)
    a, b = symbols[:2]
    # a/(a+b) + b/(a+b): the sum-denominator case derive meets in rigid bodies, to 1
    assert _cancel(sp.expand(a / (a + b) + b / (a + b))) == 1
    for e in (0.5 * a / (a + b) + b / (a + b), sp.sin(a) / (a + b) + b / (a + b)):
        assert _cancel(e) == sp.cancel(e)


# --- symbolic helpers: _cancel, height_row and codegen._diff against SymPy's cancel and diff


_a, _b, _c, _k = sp.symbols("a b c k", positive=True)
_x, _y = sp.symbols("x y")


_SYMBOLS = [_a, _b, _c, _k, _x, _y]


def _poly(rng, terms=3, degree=2):
    out = sp.Integer(0)
    for _ in range(terms):
        monomial = sp.Mul(*[rng.choice(_SYMBOLS) for _ in range(rng.randint(0, degree))])
        out += sp.Rational(rng.randint(-9, 9), rng.randint(1, 5)) * monomial
    return sp.expand(out)


def _rational_sums(count, seed):
    rng = random.Random(seed)
    for _ in range(count):
        dens = [_poly(rng) or sp.Integer(1) for _ in range(rng.randint(1, 3))]
        yield sp.Add(*[_poly(rng) / rng.choice(dens) * rng.choice([1, _a, 1 / _b, sp.Rational(-3, 7)])
                       for _ in range(rng.randint(1, 4))])


_SPECIAL = [sp.Integer(0), sp.Integer(5), sp.Rational(-3, 4), -_a / _b, 1 / (_a + _b) - 1 / (_a + _b),
            (_a**2 - _b**2) / (_a - _b), _x / (_x * _y + _x), 1 / (1 / _a + _b) + _c, _a**-3 + _b / (_a**2 + 1),
            3 / (_a + _b) ** 2 + 1 / (_a + _b), sp.Rational(1, 3) / (_a - _b) + sp.Rational(1, 3) / (_b - _a),
            # the fallback: floats, irrationals, I, functions
            sp.Float(0.5) * _a / (_a + _b), sp.sqrt(2) * _a / (_a + _b) + 1 / _b, sp.pi / (_a + _b) + _a,
            sp.I * _a / (_a + _b) + 1, sp.sin(_a) / (_a + _b) + 1, _a ** sp.Rational(1, 2) / (_a + 1)]


def test_cancel_is_sympys_cancel_exactly():
    from avabsorber.derive.equations import _cancel

    for e in list(_rational_sums(8, 16)) + _SPECIAL:
        assert _cancel(e) == sp.cancel(e), e


_ARMS = [(_a, _b), (-_a, _b / 2), (_a + _b, -_c), (sp.Rational(3, 2), sp.Integer(0)), (_y, _x)]


def test_height_row_is_the_derivative_of_point_height_whatever_was_asked_before():
    from avabsorber.derive.kinematics import height_row, point_height

    for dofs in [("heave",), ("pitch", "heave"), ("heave", "pitch", "roll"), ("roll", "pitch")]:
        coordinates = {d: sp.Symbol(f"q_{d}") for d in dofs}
        for x, y in _ARMS + _ARMS[::-1]:  # the same dofs at other arms before and after: the cache must not leak
            row = height_row(coordinates, x, y)
            height = point_height(coordinates, x, y)
            assert row == {d: sp.expand(sp.diff(height, q)) for d, q in coordinates.items()}, (dofs, x, y)


def _random_expression(rng, depth=0):
    r = rng.random()
    if depth > 2 or r < 0.3:
        return rng.choice(_SYMBOLS[:5] + [sp.Rational(rng.randint(-5, 5), rng.randint(1, 3))])
    if r < 0.55:
        return sp.Add(*[_random_expression(rng, depth + 1) for _ in range(rng.randint(2, 3))])
    if r < 0.8:
        return sp.Mul(*[_random_expression(rng, depth + 1) for _ in range(rng.randint(2, 4))])
    return sp.Pow(_random_expression(rng, depth + 1), rng.choice([2, 3, -1, -2, sp.Rational(1, 2), sp.Rational(-3, 2)]))


_DIFF_RNG = random.Random(3)


_DIFF_CASES = [_random_expression(_DIFF_RNG) for _ in range(24)] + [
    (_a + _x) ** _x, 2**_x, sp.sin(_x) * _a, sp.exp(_x * _a) / (_x + 1), (_a + _b * _x) ** sp.pi, _x**_a,
    _x * _c / ((_x + _a) * (_x + _b) ** 2), sp.sqrt(2) * _x**2, sp.Float(0.5) * _x / (_x + 1), sp.Abs(_x) * _a]


def _same_function(f, g) -> bool:
    """f == g: exactly where cancel can tell (rational functions), else at three points of positive symbols."""
    gap = sp.expand(f - g)
    if gap == 0 or sp.cancel(gap) == 0:
        return True
    rng = random.Random(1)
    for _ in range(3):
        point = {s: sp.Rational(rng.randint(1, 40), 7) for s in _SYMBOLS}
        scale = abs(complex(sp.N(f.subs(point), 30))) + abs(complex(sp.N(g.subs(point), 30))) + 1e-300
        if abs(complex(sp.N(gap.subs(point), 30))) > 1e-20 * scale:
            return False
    return True


def test_codegen_diff_is_sympys_diff():
    from avabsorber.derive.codegen import _diff

    for e in _DIFF_CASES:
        for s in (_x, _a):
            assert _same_function(_diff(e, s, e.free_symbols), sp.diff(e, s)), (e, s)
    assert _diff(_a * _b, _x, {_a, _b}) == 0 and _diff(_x, _x, {_x}) == 1
