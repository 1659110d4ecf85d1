"""The batched Dormand-Prince integrator with events (numerics.ode) against closed forms and SciPy.

References: the matrix exponential (linear systems, piecewise-constant inputs), SciPy's ``solve_ivp``
(DOP853, rtol 1e-12) restarted at every contact with the dynamics of the other side, the energy of a
conservative system.  Accuracy claims: at rtol 1e-10 the grid states agree to 1e-9 and the event
times to 1e-8.
"""

from functools import lru_cache

import numpy as np
import pytest
import scipy.linalg as sl
from scipy.integrate import solve_ivp

from avabsorber.numerics import OdeResult, integrate

# A mass on a spring (k) and a damper (c), hitting a one-sided stop (stiffness 100 k) at x = -GAP.
GAP = 0.3
STIFF = 100.0
K = np.array([1.0, 1.3, 0.8, 2.0, 1.1])
C = np.array([0.02, 0.05, 0.0, 0.1, 0.03])
X0 = np.array([[1.0, 0.0], [0.8, 0.5], [1.2, -0.3], [0.0, 1.5], [0.5, 0.5]])
GRID = np.linspace(0.0, 12.0, 25)


def _oscillator(t, x, members):
    k, c = K[members], C[members]
    p = np.maximum(-GAP - x[:, 0], 0.0)  # stop penetration
    return np.stack([x[:, 1], -k * x[:, 0] - c * x[:, 1] + STIFF * k * p], axis=1)


def _gap(t, x, members):
    return (x[:, 0] + GAP)[:, None]


@lru_cache(maxsize=None)
def _batched() -> OdeResult:
    return integrate(_oscillator, GRID, X0, events=_gap, rtol=1e-10, atol=1e-12)


def _scipy_pieces(i: int):
    """Member i by solve_ivp DOP853 at rtol 1e-12, one solve per side of the stop, restarted at each contact."""
    k, c = K[i], C[i]
    free = lambda t, x: [x[1], -k * x[0] - c * x[1]]
    stop = lambda t, x: [x[1], -k * x[0] - c * x[1] - STIFF * k * (x[0] + GAP)]
    t0, x = GRID[0], X0[i].copy()
    inside = x[0] + GAP < 0
    times, states = [], np.full((GRID.size, 2), np.nan)
    while t0 < GRID[-1]:
        ev = lambda t, x: x[0] + GAP
        ev.terminal, ev.direction = True, (1.0 if inside else -1.0)
        sol = solve_ivp(stop if inside else free, (t0, GRID[-1]), x, method="DOP853", rtol=1e-12, atol=1e-14,
                        events=ev, dense_output=True)
        t1 = sol.t[-1]
        on = (GRID >= t0) & (GRID <= t1)
        if on.any():
            states[on] = sol.sol(GRID[on]).T
        if sol.status == 1:
            times.append(sol.t_events[0][0])
            x = sol.y_events[0][0]
            inside = not inside
        t0 = t1
    return np.array(times), states


def test_a_linear_system_equals_the_matrix_exponential():
    # two coupled damped oscillators, three members with different stiffnesses, to 1e-9
    ks = np.array([1.0, 4.0, 9.0])
    As = np.array([[[0, 0, 1, 0], [0, 0, 0, 1], [-2 * k, k, -0.1, 0.05], [k, -k, 0.05, -0.2]] for k in ks])
    x0 = np.array([[1.0, 0.0, 0.0, 0.5], [0.0, 1.0, -1.0, 0.0], [0.3, -0.2, 0.1, 0.4]])
    t = np.linspace(0.0, 5.0, 11)
    res = integrate(lambda t, x, m: np.einsum("mij,mj->mi", As[m], x), t, x0, rtol=1e-10, atol=1e-12)
    exact = np.array([[sl.expm(As[i] * ti) @ x0[i] for ti in t] for i in range(3)])
    assert res.x.shape == (3, t.size, 4)
    assert np.abs(res.x - exact).max() < 1e-9
    assert res.success.all() and (res.steps > 0).all()
    assert res.integrals is None and res.event_time.size == 0


def test_contact_events_and_states_equal_solve_ivp_restarted_at_each_contact():
    res = _batched()
    for i in range(len(K)):
        times, states = _scipy_pieces(i)
        got, direction = res.events_of(i, 0)
        assert got.size == times.size and times.size >= 2, (i, got, times)
        assert np.abs(got - times).max() < 1e-8
        # into the stop (g falls), out again (g rises), alternately
        start = -1 if X0[i, 0] + GAP > 0 else 1
        assert np.array_equal(direction, start * (-1) ** np.arange(times.size))
        assert np.abs(res.x[i] - states).max() < 1e-8
    # the logged state is on the switching surface
    assert np.abs(res.event_x[:, 0] + GAP).max() < 1e-9


def test_piecewise_constant_input_at_grid_points_is_integrated_exactly():
    # x' = A x + b u_j on [t_j, t_j+1): the jumps sit at the grid points, each interval's value is its own
    rng = np.random.default_rng(7)
    A = np.array([[0.0, 1.0], [-3.0, -0.4]])
    b = np.array([0.0, 1.0])
    t = np.sort(rng.uniform(0, 4, 15))
    t = np.r_[0.0, t, 4.0]
    u = rng.standard_normal((2, t.size - 1)) * 5
    f = lambda tt, x, m, seg: x @ A.T + u[m, seg][:, None] * b
    res = integrate(f, t, np.zeros((2, 2)), rtol=1e-10, atol=1e-12, segments=True)
    Phi_list = [sl.expm(A * dt) for dt in np.diff(t)]
    for i in range(2):
        x = np.zeros(2)
        for j, Phi in enumerate(Phi_list):
            # x_{j+1} = Phi x_j + A^-1 (Phi - I) b u_j
            x = Phi @ x + np.linalg.solve(A, (Phi - np.eye(2)) @ b) * u[i, j]
            assert np.abs(res.x[i, j + 1] - x).max() < 1e-9


def test_a_batch_equals_each_member_alone():
    res = _batched()
    for i in (0, 3):
        alone = integrate(lambda t, x, m, i=i: _oscillator(t, x, m + i), GRID, X0[i:i + 1], events=_gap,
                          rtol=1e-10, atol=1e-12)
        # bitwise: every member is computed element by element, as alone
        assert np.array_equal(alone.x[0], res.x[i])
        assert alone.steps[0] == res.steps[i] and alone.rejected[0] == res.rejected[i]
        assert np.array_equal(alone.event_time, res.events_of(i)[0])


def test_energy_of_a_forced_conservative_system_with_a_stop_closes():
    # undamped mass on a spring and the stop, pushed by F(t): the work of F = kinetic + potential energy gained
    k = np.array([1.0, 2.5])
    force = lambda t: 0.7 * np.sin(1.3 * t)

    def f(t, x, m):
        p = np.maximum(-GAP - x[:, 0], 0.0)
        return np.stack([x[:, 1], -k[m] * x[:, 0] + STIFF * k[m] * p + force(t)], axis=1)

    def energy(x, m):
        p = np.maximum(-GAP - x[..., 0], 0.0)
        return 0.5 * x[..., 1] ** 2 + 0.5 * k[m] * x[..., 0] ** 2 + 0.5 * STIFF * k[m] * p ** 2

    x0 = np.array([[0.5, 0.0], [0.0, 1.0]])
    t = np.linspace(0.0, 10.0, 21)
    res = integrate(f, t, x0, events=_gap, quadrature=lambda t, x, m: (force(t) * x[:, 1])[:, None],
                    rtol=1e-10, atol=1e-12)
    assert res.event_time.size >= 2  # the stop is reached
    gained = energy(res.x, np.arange(2)[:, None]) - energy(x0, np.arange(2))[:, None]
    assert res.integrals.shape == (2, t.size, 1)
    assert np.abs(res.integrals[..., 0] - gained).max() < 1e-9


def _log(g, t=(0.0, 1.0, 2.0, 4.0), f=None, **kw):
    f = f or (lambda t, x, m: np.zeros_like(x))
    return integrate(f, np.asarray(t), np.zeros((1, 1)), events=g, **kw)


def test_grazing_and_a_double_root_record_no_crossing():
    # -(t - 1.5)^2 touches zero without changing sign; at t = 1 (a grid point, a step end) too
    for centre in (1.5, 1.0):
        res = _log(lambda t, x, m, c=centre: (-(t - c) ** 2)[:, None])
        assert res.event_time.size == 0
    # (t - 1.5)^2 (t - 3): only the simple root is a crossing
    res = _log(lambda t, x, m: ((t - 1.5) ** 2 * (t - 3.0))[:, None])
    assert res.event_time.size == 1 and abs(res.event_time[0] - 3.0) < 1e-10
    assert res.event_direction[0] == 1


def test_a_triple_root_and_a_start_on_the_surface():
    # (t - 2.5)^3 crosses through a triple root; sin(pi t) starts at zero (no crossing there) and crosses at
    # 1, 2, 3 (max_step: two crossings of one function in one step are not seen)
    g = lambda t, x, m: np.stack([(t - 2.5) ** 3, np.sin(np.pi * t)], axis=1)
    res = _log(g, t=(0.0, 3.7), max_step=0.5)
    t0, d0 = res.events_of(0, 0)
    assert t0.size == 1 and abs(t0[0] - 2.5) < 1e-9 and d0[0] == 1
    t1, d1 = res.events_of(0, 1)
    assert np.abs(t1 - [1.0, 2.0, 3.0]).max() < 1e-10
    assert list(d1) == [-1, 1, -1]


def test_a_crossing_at_a_grid_point_is_recorded_once_there():
    res = _log(lambda t, x, m: (t - 1.0)[:, None])
    assert res.event_time.tolist() == [1.0] and res.event_direction.tolist() == [1]


def test_several_crossings_in_one_step_are_taken_in_order():
    # x' = 0: the steps grow large, and both roots fall in one of them
    g = lambda t, x, m: np.stack([t - 3.0000001, 3.0 - t, t - 0.5], axis=1)
    res = _log(g, t=(0.0, 4.0))
    assert res.event_index.tolist() == [2, 1, 0]
    assert np.abs(res.event_time - [0.5, 3.0, 3.0000001]).max() < 1e-11
    assert res.event_direction.tolist() == [1, -1, 1]


def test_a_zero_absolute_tolerance_on_a_zero_state_is_no_error():
    # the second state stays exactly zero; with atol = 0 its scale is zero, and its error too
    res = integrate(lambda t, x, m: np.stack([-x[:, 0], 0 * x[:, 1]], axis=1), [0.0, 1.0], [[1.0, 0.0]],
                    atol=0.0, rtol=1e-10)
    assert abs(res.x[0, -1, 0] - np.exp(-1.0)) < 1e-9 and res.x[0, -1, 1] == 0.0


def test_the_step_never_crosses_a_grid_point_even_for_a_large_step():
    # an input that kinks at a grid point: x' = |t - 1|, x(2) = 1 exactly (piecewise quadratic, DP5 exact)
    res = integrate(lambda t, x, m: np.abs(t - 1.0)[:, None], [0.0, 1.0, 2.0], np.zeros((1, 1)))
    assert np.abs(res.x[0, :, 0] - [0.0, 0.5, 1.0]).max() < 1e-14


def test_a_member_that_cannot_proceed_fails_by_name_or_is_nan():
    # x' = x^2 from x = 1 blows up at t = 1
    f = lambda t, x, m: x ** 2 * (m == 1)[:, None]
    x0 = np.ones((2, 1))
    with pytest.raises(RuntimeError, match=r"integrate: .* at batch index 1"):
        integrate(f, [0.0, 2.0], x0)
    with pytest.warns(RuntimeWarning, match="1 of 2 members failed"):
        res = integrate(f, [0.0, 0.5, 2.0], x0, errors="nan", max_steps=2000)
    assert res.success.tolist() == [True, False]
    assert np.isnan(res.x[1, -1]).all() and res.x[1, 1, 0] == pytest.approx(2.0, rel=1e-7)
    assert np.array_equal(res.x[0, :, 0], [1.0, 1.0, 1.0])


@pytest.mark.parametrize("kwargs, error, match", [
    (dict(x0=np.zeros(2)), ValueError, "x0 must have at least 2 dimensions"),
    (dict(x0=np.zeros((1, 2, 1))), ValueError, r"x0 must have shape \(M, n\)"),
    (dict(x0=[[np.nan, 0.0]]), ValueError, "x0 must be finite"),
    (dict(t=[0.0, 1.0, 1.0]), ValueError, r"t must be strictly increasing; t\[2\]"),
    (dict(t=[0.0]), ValueError, "t must be a 1-D grid of at least two times"),
    (dict(rtol=1.0), ValueError, r"rtol must be in \[1e-14, 0.1\]; got 1.0"),
    (dict(rtol=0.0), ValueError, "rtol must be finite and positive"),
    (dict(atol=[1e-9, 1e-9, 1e-9]), ValueError, r"atol must be a nonnegative number or an array of shape \(2,\)"),
    (dict(atol=-1.0), ValueError, "atol must be a nonnegative"),
    (dict(event_tol=0.0), ValueError, "event_tol must be finite and positive"),
    (dict(max_steps=0), ValueError, "max_steps must be a positive integer"),
    (dict(f=lambda t, x, m: x[:, :1]), ValueError, r"f must return an array of shape \(1, 2\)"),
    (dict(f="x"), TypeError, "f must be callable"),
    (dict(events=lambda t, x, m: x[:, 0]), ValueError, r"events must return an array of shape \(1, E\)"),
    (dict(quadrature=3), TypeError, "quadrature must be callable"),
    (dict(errors="ignore"), ValueError, 'errors must be "raise" or "nan"'),
    (dict(segments="yes"), TypeError, "segments must be True or False"),
    (dict(t=np.linspace(0, 1, 10**6), x0=np.zeros((200, 2))), ValueError, "more than the memory budget"),
])
def test_bad_input_is_refused_by_name(kwargs, error, match):
    args = dict(f=lambda t, x, m: x, t=[0.0, 1.0], x0=[[1.0, 0.0]]) | kwargs
    with pytest.raises(error, match=match):
        integrate(args.pop("f"), args.pop("t"), args.pop("x0"), **args)
