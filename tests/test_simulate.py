"""Time simulation: exact discretisation, statistics against covariances, power, the step criterion."""

import warnings

import numpy as np
import pytest
import scipy.signal as ss

import avabsorber as av
from avabsorber.vehicle import simulate
from helpers import WEIGHTS_ACTIVE, paper_absorber
import scipy.linalg as sl
from helpers import CATALOGUE_SEED
from helpers import KINDS
from helpers import base_values
from helpers import catalogue_designs
from helpers import weights
from avabsorber.vehicle import simulate as sm
from avabsorber.numerics import recursion as lti_rec

SEED = 2016


@pytest.fixture(scope="module")
def active():
    return av.lqr_design("absorber", **paper_absorber(), **WEIGHTS_ACTIVE)


def test_discretize_matches_scipy_cont2discrete(active):
    dt = 2e-3
    Phi, Gamma = av.discretize(active.A, active.B1, dt)
    Ad, Bd, *_ = ss.cont2discrete((active.A, active.B1, np.eye(6), np.zeros((6, 1))), dt, method="zoh")
    np.testing.assert_allclose(Phi, Ad, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(Gamma, Bd, rtol=1e-12, atol=1e-15)


def test_simulate_matches_scipy_dlsim(active):
    dt = 1e-3
    rng = np.random.default_rng(SEED)
    d = rng.standard_normal((300, 1, 1))
    y, _ = av.simulate_lti(active.A, active.B1, active.C, d, dt)
    Ad, Bd, *_ = ss.cont2discrete((active.A, active.B1, active.C, np.zeros((6, 1))), dt, method="zoh")
    _, expected, _ = ss.dlsim((Ad, Bd, active.C, np.zeros((active.C.shape[0], 1)), dt), d[:, 0, :])
    np.testing.assert_allclose(y[0], expected, rtol=1e-10, atol=1e-14)


def test_steady_rms_agrees_with_covariance(active):
    """Sampled r.m.s. over realisations vs the discrete covariance, within 4 standard errors."""
    W, dt, steps, R = 2e-3, 1.5e-3, 5000, 400
    sim = av.simulate_road(active, W, dt, steps, realisations=R,
                           outputs=("sprung_acceleration", "tyre_deflection", "actuator_force"), rng=SEED)
    Phi, Gamma = av.discretize(active.A, active.B1, dt)
    Xd = av.discrete_covariance(Phi, Gamma, W, dt)
    Xc = active.state_covariance(W)
    burn = 2.0
    for name, y in sim.outputs.items():
        c = active.output_row(name)
        var_d = c @ Xd @ c
        per_realisation = (y[..., sim.t >= burn] ** 2).mean(axis=-1)  # (R,)
        se = per_realisation.std(ddof=1) / np.sqrt(R)
        assert abs(per_realisation.mean() - var_d) < 4 * se, name
        # the sampled-noise recursion approaches the continuous covariance as dt -> 0;
        # its bias is about (w dt)^2 / 12 for the fastest mode w (72.5 rad/s: 0.1 % here),
        # bounded with a factor 2 of margin
        fastest = np.abs(np.linalg.eigvals(active.A)).max()
        assert abs(var_d / (c @ Xc @ c) - 1) < (fastest * dt) ** 2 / 6, name


def test_power_is_force_times_the_actuator_velocity_from_the_states(active):
    """P = u (zd' - zs') with u = -G x and the velocities x6 - x2 taken from the simulated states."""
    W, dt, steps, R = 1e-3, 1e-3, 400, 3
    sim = av.simulate_road(active, W, dt, steps, realisations=R, rng=SEED)
    P = av.actuator_power(sim.outputs["actuator_force"], sim.outputs["actuator_velocity"])
    x, _ = av.simulate_lti(active.A, active.B1, np.eye(6), sim.d, dt)  # the same road, states out
    u = -x @ active.G.T  # (R, T, 1)
    expected = u[..., 0] * (x[..., 5] - x[..., 1])
    np.testing.assert_allclose(P, expected, rtol=1e-9, atol=1e-12 * np.abs(expected).max())
    assert P.shape == (R, steps)


def test_mean_power_matches_the_covariance_cross_term(active):
    """E[u v] = c_u X c_v^T of the sampled recursion, within 4 standard errors over realisations."""
    W, dt, steps, R = 2e-3, 1.5e-3, 3000, 200
    sim = av.simulate_road(active, W, dt, steps, realisations=R, outputs=("actuator_force", "actuator_velocity"),
                           rng=SEED + 1)
    P = av.actuator_power(sim.outputs["actuator_force"], sim.outputs["actuator_velocity"])[..., sim.t >= 2.0]
    Phi, Gamma = av.discretize(active.A, active.B1, dt)
    X = av.discrete_covariance(Phi, Gamma, W, dt)
    expected = active.output_row("actuator_force") @ X @ active.output_row("actuator_velocity")
    per_road = P.mean(axis=-1)
    assert abs(per_road.mean() - expected) < 4 * per_road.std(ddof=1) / np.sqrt(R)


def test_batched_designs_get_independent_roads():
    c = av.damping_from_ratio(np.array([0.2, 0.6]), 454.5, 27625.0)
    design = av.lqr_design("absorber", **paper_absorber(c), **WEIGHTS_ACTIVE)
    sim = av.simulate_road(design, 1e-3, 1e-3, 500, realisations=3, rng=SEED)
    assert sim.outputs["actuator_force"].shape == (2, 3, 500)
    assert not np.allclose(sim.d[:, 0], sim.d[:, 1])


def test_per_design_intensities_scale_the_same_road():
    c = av.damping_from_ratio(np.array([0.2, 0.6]), 454.5, 27625.0)
    design = av.lqr_design("absorber", **paper_absorber(c), **WEIGHTS_ACTIVE)
    one = av.simulate_road(design, 1e-3, 1e-3, 200, rng=SEED)
    two = av.simulate_road(design, np.array([1e-3, 4e-3]), 1e-3, 200, rng=SEED)
    np.testing.assert_allclose(two.d[:, 0], one.d[:, 0], rtol=1e-12)
    np.testing.assert_allclose(two.d[:, 1], 2 * one.d[:, 1], rtol=1e-12)


def test_a_coarse_step_warns_and_a_too_coarse_one_is_refused(active):
    """The paper's step passes silently; 5x and 20x coarser steps warn; 0.5 s and 5 s are refused."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        av.simulate_road(active, 1e-3, 1e-3, 10)
    with pytest.warns(simulate.CoarseStepWarning, match=r"resolves the fast modes coarsely: .* actuator_force"):
        av.simulate_road(active, 1e-3, 5e-3, 10)
    for dt in (2e-2, 0.5, 5.0):
        with pytest.raises(ValueError, match=r"too coarse: the sampled road changes the variance of .* more than 10%"):
            av.simulate_road(active, 1e-3, dt, 10)


def test_an_undamped_design_is_judged_by_its_fastest_mode():
    """Without a continuous steady state the rule falls back to h = max|eig(A)| dt and the bound h^2/2."""
    design = av.passive_design("absorber", **dict(paper_absorber(c=0.0), cd=0.0), rho1=5e4, rho2=5e3, rho3=0.0)
    fastest = np.abs(np.linalg.eigvals(design.A)).max()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        av.simulate_road(design, 1e-3, 0.99 * simulate.WARN_STEP / fastest, 10)
    with pytest.warns(simulate.CoarseStepWarning, match=r"without a steady state \(not Hurwitz\)"):
        av.simulate_road(design, 1e-3, 0.99 * simulate.MAX_STEP / fastest, 10)
    with pytest.raises(ValueError, match=r"too coarse: max\|eig\(A\)\| dt = .*\(not Hurwitz\)"):
        av.simulate_road(design, 1e-3, 1.01 * simulate.MAX_STEP / fastest, 10)


def test_a_matrix_intensity_of_one_disturbance_is_its_scalar(active):
    scalar = av.simulate_road(active, 2e-3, 1e-3, 300, realisations=2, rng=SEED)
    matrix = av.simulate_road(active, av.road.intensity_matrix([[2e-3]]), 1e-3, 300, realisations=2, rng=SEED)
    np.testing.assert_allclose(matrix.d, scalar.d, rtol=1e-12)
    np.testing.assert_allclose(matrix.outputs["tyre_deflection"], scalar.outputs["tyre_deflection"], rtol=1e-10)


@pytest.mark.parametrize("R, chunk", [(1, 2**22), (3, 997), (24, 2**22), (3, 50)])
def test_blocked_and_stepwise_recursions_match_scipy_dlsim_across_chunks(R, chunk, monkeypatch):
    """simulate_lti against scipy's dlsim for every design and realisation of a batch of 2, from a nonzero
    x0, over 1237 steps (not a multiple of any block): few realisations take the blocked recursion, many
    (R = 24) the step-by-step one (its first, a middle and its last realisation compared); small chunks
    split the time axis (997 states: several chunks whose lengths are not multiples of the blocks; 50:
    chunks of one step and a block of one)."""
    monkeypatch.setattr(lti_rec, "_CHUNK_ELEMENTS", chunk)
    ran = set()

    def spy(name):
        real = getattr(lti_rec, name)
        return lambda *args: ran.add(name) or real(*args)

    for name in ("_steps", "_blocked"):
        monkeypatch.setattr(lti_rec, name, spy(name))
    designs = [av.lqr_design("absorber", **paper_absorber(c), **WEIGHTS_ACTIVE) for c in (900.0, 2500.0)]
    A = np.stack([d.A for d in designs])
    B, C = np.stack([d.B1 for d in designs]), np.stack([d.C for d in designs])
    rng = np.random.default_rng(SEED)
    T, dt = 1237, 2e-3
    d = rng.standard_normal((T, 2, R, 1))
    x0 = rng.standard_normal((2, R, 6)) * 1e-2
    y, x_end = av.simulate_lti(A, B, C, d, dt, x0=x0)
    assert y.shape == (2, R, T, C.shape[1]) and x_end.shape == (2, R, 6)
    assert ran == ({"_steps"} if R == 24 else {"_blocked"})
    for s in range(2):
        Ad, Bd, *_ = ss.cont2discrete((A[s], B[s], C[s], np.zeros((C.shape[1], 1))), dt, method="zoh")
        for r in sorted({0, R // 2, R - 1}):
            _, expected, states = ss.dlsim((Ad, Bd, np.eye(6), np.zeros((6, 1)), dt), d[:, s, r], x0=x0[s, r])
            scale = np.abs(states).max()
            np.testing.assert_allclose(y[s, r], states @ C[s].T, rtol=0, atol=1e-12 * scale * np.abs(C[s]).max())
            np.testing.assert_allclose(x_end[s, r], Ad @ states[-1] + Bd @ d[-1, s, r], rtol=0, atol=1e-12 * scale)


# --- the step rule, units, overflow and long runs, over every shipped model, against SciPy


def scipy_variance_error(design, dt, W=None):
    """max over members and outputs of |var_d / var_c - 1|, by SciPy: ZOH discretisation, both Lyapunov equations."""
    worst = 0.0
    for i in np.ndindex(design.shape):
        A, B, C = design.A[i], design.B1[i], design.C[i]
        M = np.eye(B.shape[1]) if W is None else W
        Ad, Bd, *_ = ss.cont2discrete((A, B, C, np.zeros((C.shape[0], B.shape[1]))), dt, method="zoh")
        Xd = sl.solve_discrete_lyapunov(Ad, Bd @ M @ Bd.T / dt)
        Xc = sl.solve_continuous_lyapunov(A, -B @ M @ B.T)
        vc, vd = np.diag(C @ Xc @ C.T), np.diag(C @ Xd @ C.T)
        seen = vc > 1e-12 * (np.abs(C) @ np.sqrt(np.diag(Xc))) ** 2  # outputs identically zero aside
        worst = max(worst, float(np.abs(vd[seen] / vc[seen] - 1).max()))
    return worst


def step_verdict(design, dt, W=1.0):
    """'ok', 'warn' or 'refused' for simulate_road at this dt."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            av.simulate_road(design, W, dt, 1)
        except ValueError as exc:
            assert "too coarse" in str(exc)
            return "refused"
    coarse = [w for w in caught if issubclass(w.category, av.CoarseStepWarning)]
    return "warn" if coarse else "ok"


def expected_verdict(error):
    return "refused" if error > simulate.MAX_ERROR else "warn" if error > simulate.WARN_ERROR else "ok"


@pytest.mark.parametrize("name, active", KINDS)
def test_the_step_rule_follows_the_variance_error_scipy_computes_for_every_shipped_model(name, active):
    """A rule h = max|eig(A)| dt with the bound h^2/2 would let an active wheel absorber lose 1.2 %
    silently and 11 % with a warning only.  The rule: silent below 1 %, a warning to 10 %, refused above, by
    SciPy's count, at steps chosen to give errors of about 0.3 %, 3 % and 30 %."""
    design = catalogue_designs(name, active)
    fastest = np.abs(np.linalg.eigvals(design.A)).max()
    dt0 = 0.05 / fastest
    e0 = scipy_variance_error(design, dt0)
    for target in (3e-3, 3e-2, 0.3):
        dt = dt0 * np.sqrt(target / e0)  # the error grows about as dt^2
        error = scipy_variance_error(design, dt)
        assert target / 3 < error < target * 3  # far from both thresholds
        assert step_verdict(design, dt) == expected_verdict(error), (name, active, dt, error)


def test_the_active_wheel_absorber_that_broke_the_old_rule_now_warns_and_is_refused():
    """At h just below 0.141 (the h^2/2 rule: silent) the actuator force's variance is 1.2 % low;
    at h just below 0.447 (that rule: a warning) it is 11 % low."""
    values = dict(ms=1077.48, mn=42.519, mw=27.889, k=62805.9, c=9657.85, kp=579058.0, kw=157174.0, cw=1282.2)
    design = av.lqr_design("wheel_absorber", **values, rho1=388.9, rho2=559.5, rho3=3.578e-4)
    fastest = np.abs(np.linalg.eigvals(design.A)).max()
    for h in (0.99 * simulate.WARN_STEP, 0.99 * simulate.MAX_STEP):
        error = scipy_variance_error(design, h / fastest)
        assert error > (simulate.WARN_ERROR if h < simulate.WARN_STEP else simulate.MAX_ERROR)
        assert step_verdict(design, h / fastest) == expected_verdict(error)


def rescaled(design, T, sigma):
    """The same closed loop in other units: states x' = T x, time t' = t / sigma (so W' = W / sigma)."""
    Ti = np.linalg.inv(T)
    return av.ClosedLoop(design.model, sigma * T @ design.A @ Ti, sigma * T @ design.B1, design.C @ Ti,
                         design.G @ Ti, design.output_weights)


@pytest.mark.parametrize("active", [False, True])
def test_step_verdicts_do_not_depend_on_the_units_of_states_and_time(active):
    one = av.lqr_design if active else av.passive_design
    from helpers import paper_absorber

    design = one("absorber", **paper_absorber(), **weights("absorber", active))
    undamped = av.passive_design("absorber", **dict(paper_absorber(0.0), cd=0.0), **weights("absorber", False))
    T = np.diag(10.0 ** np.array([-4.0, 3.0, 0.0, 5.0, -2.0, 1.0]))
    for d in (design, undamped):
        fastest = np.abs(np.linalg.eigvals(d.A)).max()
        seen = set()
        for h in (0.05, 0.3, 1.0, 2.0):
            dt = h / fastest
            seen.add(verdict := step_verdict(d, dt))
            for sigma in (1e-3, 1.0, 1e3):
                assert step_verdict(rescaled(d, T, sigma), dt / sigma, 1.0 / sigma) == verdict, (h, sigma)
        assert seen == {"ok", "warn", "refused"}  # every verdict was put to the test


def test_actuator_power_is_a_writable_array_of_the_broadcast_shape():
    P = av.actuator_power(np.arange(3.0)[:, None], np.ones(4))
    assert P.shape == (3, 4) and P.flags.writeable
    P[0, 0] = 1.0


def test_a_stable_simulation_is_untouched_by_the_overflow_check():
    """simulate_lti refuses a run that overflowed (an unstable A); a decaying one is returned as before."""
    A, B, C = -np.eye(2), np.ones((2, 1)), np.eye(2)
    y, x = av.simulate_lti(A, B, C, np.ones((2000, 1, 1)), 1e-2)
    np.testing.assert_allclose(y[0, -1], 1 - np.exp(-19.99), rtol=1e-9)  # x' = -x + 1 from 0


@pytest.mark.parametrize("name, active", KINDS)
def test_long_simulations_agree_with_the_stationary_variances_of_every_shipped_model(name, active):
    """Mean square of every output over 32 roads, after 5 time constants of the slowest mode, against
    c X c^T of the continuous covariance: within 4 standard errors over the roads plus the 1 % the step
    rule lets through silently (the step gives far less; no CoarseStepWarning may be issued)."""
    design = (av.lqr_design if active else av.passive_design)(name, **base_values(name), **weights(name, active))
    lam = np.linalg.eigvals(design.A)
    dt, burn = 0.05 / np.abs(lam).max(), 5 / np.abs(lam.real).min()
    with warnings.catch_warnings():
        warnings.simplefilter("error", av.CoarseStepWarning)
        sim = av.simulate_road(design, 2e-3, dt, int(burn / dt) + 3000, realisations=32, rng=CATALOGUE_SEED)
    X = design.state_covariance(2e-3)
    for j, output in enumerate(design.outputs):
        c = design.C[j]
        variance = c @ X @ c
        if variance <= 1e-12 * (np.abs(c) @ np.sqrt(np.diag(X))) ** 2:
            continue  # identically zero (the force of a passive design)
        per_road = (sim.outputs[output][..., sim.t >= burn] ** 2).mean(axis=-1)
        se = per_road.std(ddof=1) / np.sqrt(per_road.size)
        assert abs(per_road.mean() - variance) < 4 * se + simulate.WARN_ERROR * variance, output


# --- simulate_lti: both recursions against a plain loop over x[k+1] = Phi x[k] + Gamma d[k]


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
    monkeypatch.setattr(lti_rec, "_BLOCKED_BELOW", 10**12 if request.param == "blocked" else 0)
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
    """The blocked recursion's powers of Phi overflow for a fast unstable mode even where the states
    stay finite (0 * inf would be NaN, and the run refused as an overflow); it hands such a run to the
    step recursion.  A real overflow is still refused by name."""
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
    """The same case down the step recursion: what the blocked one should give."""
    monkeypatch.setattr(lti_rec, "_BLOCKED_BELOW", 0)
    A, B, C = np.diag([10.0, -1.0]), [[0.0], [1.0]], [[0.0, 1.0]]
    d = np.random.default_rng(1).standard_normal((6000, 1, 1))
    y, _ = sm.simulate_lti(A, B, C, d, 1.0, [0.0, 1.0])
    assert np.isfinite(y).all() and np.allclose(y[:, :60], _reference(A, B, C, d[:60], 1.0, [0.0, 1.0])[0])
