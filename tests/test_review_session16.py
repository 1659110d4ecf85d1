"""Hostile review of session 16: the blocked simulation recursion, derive's fast cancel/diff/height rows,
and the passive J of the alternative readings' weight grid, each against an independent route."""

import random

import numpy as np
import pytest
import scipy.linalg as sl
import scipy.signal as ss
import sympy as sp

from avabsorber.vehicle import simulate as sm

# --- simulate_lti: both recursions against a plain loop over x[k+1] = Phi x[k] + Gamma d[k] -----------------


def _reference(A, B, C, d, dt, x0=None):
    """(y, x_end) by a Python loop per member and road, Phi and Gamma from scipy's expm of [A B; 0 0] dt."""
    A, B, C, d = (np.asarray(M, dtype=float) for M in (A, B, C, d))
    T, S, R, q = d.shape[0], d.shape[1:-2], d.shape[-2], d.shape[-1]
    n, p = A.shape[-1], C.shape[-2]
    A, B, C = np.broadcast_to(A, S + (n, n)), np.broadcast_to(B, S + (n, q)), np.broadcast_to(C, S + (p, n))
    x0 = np.zeros(S + (R, n)) if x0 is None else np.broadcast_to(np.asarray(x0, dtype=float), S + (R, n))
    y, x_end = np.zeros(S + (R, T, p)), np.zeros(S + (R, n))
    for s in np.ndindex(*S):
        M = np.zeros((n + q, n + q))
        M[:n, :n], M[:n, n:] = A[s] * dt, B[s] * dt
        E = sl.expm(M)
        for r in range(R):
            x = x0[s + (r,)].copy()
            for k in range(T):
                y[s + (r, k)] = C[s] @ x
                x = E[:n, :n] @ x + E[:n, n:] @ d[(k,) + s + (r,)]
            x_end[s + (r,)] = x
    return y, x_end


@pytest.fixture(params=["blocked", "steps"])
def recursion(request, monkeypatch):
    """Force one recursion for every size (the choice depends only on the size of the problem)."""
    monkeypatch.setattr(sm, "_BLOCKED_BELOW", 10**12 if request.param == "blocked" else 0)
    return request.param


def _close(got, want, rtol=1e-12):
    y, x = got
    assert y.shape == want[0].shape and x.shape == want[1].shape
    for a, b in zip((y, x), want):
        scale = max(np.abs(b).max(initial=0.0), 1e-300)
        assert np.abs(a - b).max(initial=0.0) <= rtol * scale


_RNG = np.random.default_rng(16)
_A3 = _RNG.standard_normal((3, 3)) - 3.5 * np.eye(3)
_B3 = _RNG.standard_normal((3, 1))
_C3 = _RNG.standard_normal((2, 3))


@pytest.mark.parametrize("T", [0, 1, 2, 3, 31])
@pytest.mark.parametrize("R", [0, 1, 2])
def test_simulate_lti_agrees_with_a_plain_loop_for_every_length_and_road_count(recursion, T, R):
    rng = np.random.default_rng(T * 10 + R)
    d, x0 = rng.standard_normal((T, R, 1)), rng.standard_normal(3)
    _close(sm.simulate_lti(_A3, _B3, _C3, d, 0.05, x0), _reference(_A3, _B3, _C3, d, 0.05, x0))


@pytest.mark.parametrize("x0_shape", [None, (3,), (4, 3), (2, 3, 4, 3), (1, 3, 4, 3)])
def test_simulate_lti_broadcasts_A_against_C_and_every_initial_state_form(recursion, x0_shape):
    rng = np.random.default_rng(7)
    A = rng.standard_normal((2, 1, 3, 3)) - 4 * np.eye(3)
    C = rng.standard_normal((1, 3, 1, 3))  # p = 1
    B = rng.standard_normal((3, 2))
    d = rng.standard_normal((11, 2, 3, 4, 2))
    x0 = None if x0_shape is None else rng.standard_normal(x0_shape)
    _close(sm.simulate_lti(A, B, C, d, 0.02, x0), _reference(A, B, C, d, 0.02, x0))


def test_simulate_lti_matches_dlsim_on_a_member_of_a_batch(recursion):
    rng = np.random.default_rng(3)
    A = rng.standard_normal((2, 3, 3)) - 4 * np.eye(3)
    d = rng.standard_normal((40, 2, 1, 1))
    y, x = sm.simulate_lti(A, _B3, _C3, d, 0.03, [1.0, -2.0, 0.5])
    Phi, Gamma, *_ = ss.cont2discrete((A[1], _B3, _C3, np.zeros((2, 1))), 0.03, method="zoh")
    _, yr, xr = ss.dlsim((Phi, Gamma, _C3, np.zeros((2, 1)), 0.03), d[:, 1, 0], x0=[1.0, -2.0, 0.5])
    assert np.allclose(y[1, 0], yr, rtol=1e-12, atol=1e-13) and np.allclose(x[1, 0], Phi @ xr[-1] + Gamma @ d[-1, 1, 0])


def test_simulate_lti_of_an_empty_batch_is_empty(recursion):
    y, x = sm.simulate_lti(np.zeros((0, 3, 3)), _B3, _C3, np.zeros((5, 0, 2, 1)), 0.01)
    assert y.shape == (0, 2, 5, 2) and x.shape == (0, 2, 3)


def test_simulate_lti_of_integer_and_float32_data_is_that_of_float64(recursion):
    rng = np.random.default_rng(5)
    d = rng.integers(-3, 4, (17, 2, 1))
    want = sm.simulate_lti([[-1.0]], [[1.0]], [[2.0]], d.astype(float), 0.1, [1.0])
    _close(sm.simulate_lti([[-1]], [[1]], [[2]], d, 0.1, [1]), want, rtol=0.0)
    f32 = np.float32
    got = sm.simulate_lti(f32([[-1]]), f32([[1]]), f32([[2]]), d.astype(f32), 0.1, f32([1]))
    _close(got, want, rtol=0.0)  # float32 values of small integers are exact: the result is float64's


def test_simulate_lti_of_a_growing_but_finite_system_is_the_loops_to_rounding(recursion):
    rng = np.random.default_rng(9)
    A, B, C = np.array([[0.5, 1.0], [0.0, 0.3]]), np.ones((2, 1)), np.eye(2)
    d = rng.standard_normal((600, 1, 1))
    _close(sm.simulate_lti(A, B, C, d, 0.1, [1.0, 1.0]), _reference(A, B, C, d, 0.1, [1.0, 1.0]), rtol=1e-11)


@pytest.mark.parametrize("dt", [1e-12, 1e3])
def test_simulate_lti_at_extreme_steps_is_the_loops(recursion, dt):
    d = np.random.default_rng(2).standard_normal((20, 1, 1))
    _close(sm.simulate_lti(_A3, _B3, _C3, d, dt, [1.0, 2.0, 3.0]), _reference(_A3, _B3, _C3, d, dt, [1.0, 2.0, 3.0]))


def test_simulate_lti_reads_fortran_strided_and_read_only_inputs_without_changing_them(recursion):
    rng = np.random.default_rng(4)
    d = rng.standard_normal((40, 3, 1))
    want = sm.simulate_lti(_A3, _B3, _C3, d[::2], 0.05, np.ones(3))
    A, d_f = np.asfortranarray(_A3), np.asfortranarray(d[::2])
    x0 = np.ones(6)[::2]
    for M in (A, d_f, x0):
        M.flags.writeable = False
    _close(sm.simulate_lti(A, _B3, _C3, d_f, 0.05, x0), want, rtol=0.0)
    _close(sm.simulate_lti(_A3, _B3, _C3, d[::2], 0.05, x0), want, rtol=0.0)
    assert np.array_equal(d_f, d[::2]) and np.array_equal(x0, np.ones(3))


def test_an_unexcited_unstable_mode_is_simulated_down_the_default_recursion():
    """Review16 finding 1 (fixed): the blocked recursion's powers of Phi overflow for a fast unstable mode
    even where the states stay finite (0 * inf was NaN, and the run was refused as an overflow); it now
    hands such a run to the step recursion.  A real overflow is still refused by name."""
    A, B, C = np.diag([10.0, -1.0]), [[0.0], [1.0]], [[0.0, 1.0]]  # mode 1 grows e^10 a step, never excited
    d = np.random.default_rng(1).standard_normal((6000, 1, 1))
    want = _reference(A, B, C, d[:60], 1.0, [0.0, 1.0])[0]
    y, _ = sm.simulate_lti(A, B, C, d, 1.0, [0.0, 1.0])  # size 1 x 2 x 3: the blocked recursion
    assert np.isfinite(y).all() and np.allclose(y[:, :60], want, rtol=1e-12)
    y, x = sm.simulate_lti([[10.0]], [[1.0]], [[1.0]], np.zeros((6000, 1, 1)), 1.0)  # zero state, zero input
    assert not y.any() and not x.any()
    with pytest.raises(ValueError, match="overflowed"):
        sm.simulate_lti([[1.0]], [[1.0]], [[1.0]], np.ones((3000, 1, 1)), 1.0)


def test_the_step_recursion_simulates_an_unexcited_unstable_mode(monkeypatch):
    """The same probe down the step recursion: what the blocked one should give."""
    monkeypatch.setattr(sm, "_BLOCKED_BELOW", 0)
    A, B, C = np.diag([10.0, -1.0]), [[0.0], [1.0]], [[0.0, 1.0]]
    d = np.random.default_rng(1).standard_normal((6000, 1, 1))
    y, _ = sm.simulate_lti(A, B, C, d, 1.0, [0.0, 1.0])
    assert np.isfinite(y).all() and np.allclose(y[:, :60], _reference(A, B, C, d[:60], 1.0, [0.0, 1.0])[0])


# --- derive: _cancel against sympy.cancel, height_row against point_height, _diff against sympy.diff ----------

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


# --- apps.paper.alternatives._weights_grid against designs evaluated one weight pair at a time ------------------


def test_weights_grid_is_C2_to_C6_of_direct_designs_at_every_weight_pair(monkeypatch):
    from avabsorber.apps.paper import alternatives
    from avabsorber.apps.paper import data as paper
    from avabsorber.apps.paper.compute import (
        PER_UNIT_W,
        absorber_values,
        quarter_car_values,
    )
    from avabsorber.vehicle.design import lqr_design, passive_design
    from avabsorber.vehicle.tuning import damping_from_ratio

    rho = np.array([2e2, 3e5])
    monkeypatch.setattr(alternatives, "RHO_GRID", rho)
    p = paper.reference_parameters()
    grid = alternatives._weights_grid(p)
    xi = paper.XI_GRID[::2]
    c = damping_from_ratio(xi, p["ms"], p["k"])
    rho3 = paper.WEIGHTS_ACTIVE["rho3"]
    for i, j in np.ndindex(2, 2):
        w = {"rho1": rho[i], "rho2": rho[j]}
        Jp = passive_design("absorber", **absorber_values(p, c), **w, rho3=0.0).J(PER_UNIT_W)
        Ja = lqr_design("absorber", **absorber_values(p, c), **w, rho3=rho3).J(PER_UNIT_W)
        Jc = passive_design("conventional", **quarter_car_values(p, p["copt"]), **w).J(PER_UNIT_W)
        assert grid["C2"][i, j] == xi[np.argmin(Jp)] and grid["C3"][i, j] == xi[np.argmin(Ja)]
        for key, value in (("C4", 1 - Ja.min() / Jc), ("C5", 1 - Ja.min() / Jp.min()), ("C6", 1 - Jp.min() / Jc)):
            assert grid[key][i, j] == pytest.approx(100 * value, rel=1e-9, abs=1e-9), key
