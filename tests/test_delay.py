"""The wheelbase delay: Pade states, exact frequency responses, exact covariance and exact simulation.

Every result is checked against an independent route: python-control's Pade
polynomials, direct complex solves with e^(-j w tau) applied here, the
frequency-domain integral of the response (SciPy quadrature), SciPy's
Sylvester solver for the cross-covariance of two decoupled quarter cars, the
generated quarter-car models themselves (the half car at dynamic index 1 is
two of them), and a simulation on a step fine enough that the delay falls on
its grid.
"""

import math
from functools import lru_cache

import numpy as np
import pytest
from scipy.integrate import quad, quad_vec
from scipy.linalg import expm, solve_continuous_lyapunov, solve_sylvester

import avabsorber as av
from avabsorber.vehicle import delay as dl
from avabsorber.vehicle.decoupled import decoupled_half_car
from helpers import TABLE_1
import scipy.linalg as sl
from helpers import WEIGHTS_ACTIVE
from helpers import base_values
from helpers import weights
from helpers import scipy_covariance

# A half car of the paper's quarter-car values at dynamic index 1: body 2 ms, CG a, b from the axles.
MS, A_CG, B_CG = 2 * TABLE_1["ms"], 1.2, 1.4
L = A_CG + B_CG
ENDS = dict(mn=TABLE_1["mn"], k=TABLE_1["k"], c=TABLE_1["copt"], kp=TABLE_1["kp"])
V = 15.0
TAU = L / V


def half_car_values(**weights):
    values = dict(ms=MS, a=A_CG, b=B_CG, **{f"{k}_{e}": v for k, v in ENDS.items() for e in ("front", "rear")})
    return dict(values, **weights)


def quarter(end):
    """The generated quarter car of one end: sprung mass ms b / L (front) or ms a / L (rear)."""
    share = B_CG if end == "front" else A_CG
    return dict(ENDS, ms=MS * share / L)


@lru_cache(maxsize=None)
def passive():
    return av.passive_design(decoupled_half_car("conventional"), **half_car_values(rho1=5e4, rho2=5e3))


@lru_cache(maxsize=None)
def active():
    return av.lqr_design(decoupled_half_car("active_suspension"), **half_car_values(rho1=5e4, rho2=5e3, rho3=1e-5))


def tracks():
    return dl.wheelbase(V, L, rear=(False, True))


def pade_loop(loop, order):
    """(A, B, C) of a delayed loop with p Pade states per delayed column, driven by its tracks.

    Not a measure of the library (every measure of a loop is exact in the delay): the finite model the
    synthesis of a preview controller or a delay-aware filter uses, whose r.m.s. converges to the exact one.
    """
    A, B = dl.pade_augment(loop.A, loop.B1, loop.tracks, order)
    C = np.concatenate([loop.C, np.zeros(loop.C.shape[:-1] + (A.shape[-1] - loop.A.shape[-1],))], axis=-1)
    return A, B, C


def pade_variances(loop, order, W=1.0):
    A, B, C = pade_loop(loop, order)
    X = av.numerics.state_covariance(A, B, W)
    return np.einsum("...pi,...ij,...pj->...p", C, X, C)


def row(closed_loop, name):
    return closed_loop.model.output_index(name)


# --------------------------------------------------------------------------- Pade


@pytest.mark.parametrize("order", [1, 2, 3, 5, 8, 12, 16])
def test_pade_realisation_is_python_controls_approximant_balanced_and_all_pass(order):
    tau = np.array([0.05, 0.17, 1.3])
    A, B, C, D = dl.pade(tau, order)
    w = np.array([0.0, 0.7, 3.0, 20.0, 150.0])
    H = (C[:, None] @ np.linalg.solve(1j * w[:, None, None] * np.eye(order) - A[:, None], B[:, None].astype(complex))
         + D[:, None])[..., 0, 0]
    for i, t in enumerate(tau):
        num, den = __import__("control").pade(float(t), order)
        expected = np.polyval(num, 1j * w) / np.polyval(den, 1j * w)
        np.testing.assert_allclose(H[i], expected, rtol=1e-9, atol=1e-12)
        # balanced: both Gramians are the identity (every Hankel singular value of an all-pass is 1)
        np.testing.assert_allclose(solve_continuous_lyapunov(A[i], -B[i] @ B[i].T), np.eye(order), atol=1e-9)
        np.testing.assert_allclose(solve_continuous_lyapunov(A[i].T, -C[i].T @ C[i]), np.eye(order), atol=1e-9)
    np.testing.assert_allclose(np.abs(H), 1.0, rtol=1e-10)
    np.testing.assert_allclose(dl.pade_error(w, tau, order), np.abs(H - np.exp(-1j * tau[:, None] * w)), atol=1e-9)


@pytest.mark.parametrize("order", [1, 2, 3, 4])
def test_pade_error_has_the_leading_term_of_the_missed_series(order):
    """e^(-x) - R_pp(x) = (p!)^2 / ((2p)! (2p+1)!) x^(2p+1) + O(x^(2p+2))."""
    f = math.factorial
    c = f(order) ** 2 / (f(2 * order) * f(2 * order + 1))
    x = (np.array([1e-9, 1e-8]) / c) ** (1 / (2 * order + 1))  # small, yet far above rounding
    lead = c * x ** (2 * order + 1)
    np.testing.assert_allclose(dl.pade_error(x, 1.0, order), lead, rtol=0.05)
    assert (dl.pade_error(np.linspace(0, 400, 50), 1.0, order) <= 2 + 1e-12).all()


def test_pade_augment_makes_the_rear_column_see_the_pade_of_the_front_road():
    """(A_aug, B_aug, [C 0]) equals C (jwI - A)^-1 (b_f + b_r P(jw)) at every frequency, by direct solves."""
    cl = passive()
    order = 4
    Aa, Ba = dl.pade_augment(cl.A, cl.B1, tracks(), order)
    assert Aa.shape == (8 + order,) * 2 and Ba.shape == (8 + order, 1)
    w = np.array([0.5, 6.0, 60.0])
    Ca = np.hstack([cl.C, np.zeros((cl.C.shape[0], order))])
    H = av.frequency_response(Aa, Ba, Ca, omega=w)[..., 0]
    num, den = __import__("control").pade(TAU, order)
    P = np.polyval(num, 1j * w) / np.polyval(den, 1j * w)
    Hc = av.frequency_response(cl.A, cl.B1, cl.C, omega=w)
    np.testing.assert_allclose(H, Hc[..., 0] + Hc[..., 1] * P[:, None], rtol=1e-10, atol=1e-14)


# --------------------------------------------------------------------------- exact frequency response


def test_exact_response_is_the_two_generated_quarter_cars_with_the_rear_one_late():
    """Decoupling: front rows answer the front quarter car; rear rows the rear one times e^(-j w tau)."""
    cl = passive()
    w = np.linspace(0.0, 120.0, 41)
    H = dl.delayed_frequency_response(cl, w, tracks())[..., 0]  # (F, p)
    qc = av.load_model("conventional")
    for end, lag in (("front", 1.0), ("rear", np.exp(-1j * w * TAU))):
        d = av.passive_design(qc, **quarter(end), rho1=5e4, rho2=5e3)
        Hq = av.frequency_response(d.A, d.B1, d.C, omega=w)[..., 0]
        for i, name in enumerate(qc.outputs):
            np.testing.assert_allclose(H[:, row(cl, f"{end}_{name}")], Hq[:, i] * lag, rtol=1e-10, atol=1e-12)
    # heave and pitch: (b zf'' + a zr'') / L and (zf'' - zr'') / L of the two
    f, r = H[:, row(cl, "front_sprung_acceleration")], H[:, row(cl, "rear_sprung_acceleration")]
    np.testing.assert_allclose(H[:, row(cl, "heave_acceleration")], (B_CG * f + A_CG * r) / L, rtol=1e-12)
    np.testing.assert_allclose(H[:, row(cl, "pitch_acceleration")], (f - r) / L, rtol=1e-12)


def test_tie_response_sums_columns_of_a_track_with_their_delays():
    rng = np.random.default_rng(4)
    H = rng.standard_normal((3, 7, 2, 4)) + 1j * rng.standard_normal((3, 7, 2, 4))
    w = np.linspace(0.0, 30.0, 7)
    delay = rng.uniform(0, 0.3, (3, 4))
    out = dl.tie_response(H, w, dl.road_tracks((0, 1, 0, 1), delay))
    lag = np.exp(-1j * w[None, :, None, None] * delay[:, None, None, :])
    expected = np.stack([(H * lag)[..., [0, 2]].sum(-1), (H * lag)[..., [1, 3]].sum(-1)], axis=-1)
    np.testing.assert_allclose(out, expected, rtol=1e-13)


# --------------------------------------------------------------------------- exact covariance


def test_exact_pitch_variance_is_the_sylvester_cross_covariance_of_two_quarter_cars():
    """Var(pitch) L^2 = Var f + Var r - 2 Cov(f, r), Cov = W c_f e^(A_f tau) X_fr c_r^T,
    A_f X_fr + X_fr A_r^T + b_f b_r^T = 0 (SciPy), for several speeds at once."""
    cl = passive()
    speeds = np.array([5.0, 15.0, 40.0])
    W = 0.3
    rms = dl.delayed_closed_loop(cl, dl.wheelbase(speeds, L, rear=(False, True)), 6).exact_rms(W)
    qc = av.load_model("conventional")
    parts = []
    for end in ("front", "rear"):
        d = av.passive_design(qc, **quarter(end), rho1=5e4, rho2=5e3)
        parts.append((d.A, d.B1, d.output_row("sprung_acceleration")))
    (Af, bf, cf), (Ar, br, cr) = parts
    var = [c @ solve_continuous_lyapunov(a, -W * b @ b.T) @ c for a, b, c in parts]
    Xfr = solve_sylvester(Af, Ar.T, -bf @ br.T)
    for i, v in enumerate(speeds):
        cov = W * cf @ expm(Af * L / v) @ Xfr @ cr
        expected = math.sqrt(var[0] + var[1] - 2 * cov) / L
        assert rms["pitch_acceleration"][i] == pytest.approx(expected, rel=1e-9)
    # the cost is the sum of two quarter cars: the delay does not change it
    np.testing.assert_allclose(dl.delayed_closed_loop(cl, dl.wheelbase(speeds, L, rear=(False, True)), 6).exact_J(W),
                               cl.J(W), rtol=1e-9)


def _frequency_integral(A, B, C, tracks, W):
    """(1/pi) int_0^inf Re(H W H^*) dw with H = C (jwI - A)^-1 B E(jw), E with e^(-j w tau) (SciPy quadrature)."""
    E0 = tracks.combination()

    def integrand(w):
        H = C @ np.linalg.solve(1j * w * np.eye(A.shape[0]) - A, B.astype(complex))
        Hq = H @ (np.exp(-1j * w * tracks.delay)[:, None] * E0)
        return (Hq @ W @ Hq.conj().T).real / math.pi

    return quad_vec(integrand, 0.0, np.inf, epsrel=1e-10, epsabs=0.0, limit=4000)[0]


def _scalar_integral(A, B, c, tracks):
    """The same for one output on one track, by scalar quadrature (cheaper)."""
    lag = np.exp(-1j * tracks.delay)

    def integrand(w):
        H = c @ np.linalg.solve(1j * w * np.eye(A.shape[0]) - A, B.astype(complex))
        return abs(H @ lag ** w) ** 2 / math.pi

    return quad(integrand, 0.0, np.inf, epsrel=1e-9, limit=2000)[0]


def test_exact_covariance_is_the_frequency_integral_for_coupled_systems_and_correlated_tracks():
    """A random Hurwitz A (coupled), 4 columns on 2 correlated tracks, 4 different delays."""
    rng = np.random.default_rng(11)
    n, r = 5, 4
    A = rng.standard_normal((n, n)) - 3.0 * np.eye(n)
    assert np.linalg.eigvals(A).real.max() < 0
    B = rng.standard_normal((n, r))
    C = rng.standard_normal((2, n))
    C -= C @ B @ np.linalg.pinv(B)  # C B = 0: the integrand decays as w^-4
    tracks = dl.road_tracks((0, 1, 0, 1), [0.0, 0.05, 0.4, 0.31])
    W = np.array([[1.3, 0.6], [0.6, 0.8]])
    X = dl.delayed_state_covariance(A, B, tracks, av.intensity_matrix(W))
    np.testing.assert_allclose(C @ X @ C.T, _frequency_integral(A, B, C, tracks, W), rtol=1e-8, atol=1e-12)
    # without delays it is the plain Lyapunov solution with B E0 W E0^T B^T (SciPy)
    E0 = tracks.combination()
    plain = dl.delayed_state_covariance(A, B, dl.road_tracks(tracks.track, np.zeros(r)), av.intensity_matrix(W))
    np.testing.assert_allclose(plain, solve_continuous_lyapunov(A, -B @ E0 @ W @ E0.T @ B.T), rtol=1e-10)


def test_exact_covariance_is_batched_over_designs_delays_and_intensities():
    rng = np.random.default_rng(2)
    A = rng.standard_normal((3, 1, 4, 4)) - 3.5 * np.eye(4)
    B = rng.standard_normal((3, 1, 4, 2))
    delay = np.stack([np.zeros(5), np.linspace(0.0, 0.5, 5)], axis=-1)  # (5, 2)
    W = np.linspace(0.5, 2.0, 5)
    X = dl.delayed_state_covariance(A, B, dl.road_tracks((0, 0), delay), W)
    assert X.shape == (3, 5, 4, 4)
    for i in range(3):
        for j in range(5):
            one = dl.delayed_state_covariance(A[i, 0], B[i, 0], dl.road_tracks((0, 0), delay[j]), W[j])
            np.testing.assert_allclose(X[i, j], one, rtol=1e-12, atol=1e-15)


# --------------------------------------------------------------------------- Pade H2 against the exact integral


def _pitch_bounds(orders):
    """|Var_p - Var| <= (2 W / pi) int |H_f| |H_r| eps_p(w) dw for one output on one track (W = 1), with
    eps_p = |P(jw) - e^(-j w tau)| from python-control's polynomials; H_f, H_r by an eigendecomposition
    on a grid up to 2000 rad/s (trapezoid), and beyond it eps_p <= 2 and |H_f| |H_r| <= g(Om) Om^2 / w^2."""
    import control

    cl = passive()
    lam, vecs = np.linalg.eig(cl.A)
    cv, bv = cl.output_row("pitch_acceleration") @ vecs, np.linalg.solve(vecs, cl.B1)
    w = np.linspace(0.0, 2000.0, 200001)
    H = np.einsum("i,fi,ij->fj", cv, 1 / (1j * w[:, None] - lam), bv)
    g = 2 / math.pi * np.abs(H[:, 0]) * np.abs(H[:, 1])
    tail = 2 * g[-1] * w[-1] * 1.01  # int_Om^inf 2 g(Om) Om^2 / w^2 dw, 1 % for the tail's shape
    out = []
    for order in orders:
        num, den = control.pade(TAU, order)
        eps = np.abs(np.polyval(num, 1j * w) / np.polyval(den, 1j * w) - np.exp(-1j * w * TAU))
        out.append(np.trapezoid(g * eps, w) + tail)
    return out


def test_pade_h2_converges_to_the_exact_frequency_integral_within_its_bound():
    """The Pade variance of the pitch acceleration against (1/pi) int |H_f + H_r e^(-j w tau)|^2 dw.

    Stated bounds: |Var_p - Var| <= (2/pi) int |H_f| |H_r| |P_p(jw) - e^(-j w tau)| dw (rigorous, but
    loose: |H_f| |H_r| falls only as w^-2 while the phase error reaches 2), which falls with the order;
    and, measured at tau = 0.173 s (2.6 m at 15 m/s), the relative error is below 1e-3 from p = 8 and
    below 1e-6 from p = 12.  The loop's own r.m.s. is the exact one.
    """
    cl = passive()
    exact = _scalar_integral(cl.A, cl.B1, cl.output_row("pitch_acceleration"), tracks())
    loop = av.design(decoupled_half_car("conventional"), tracks=tracks(), **half_car_values(rho1=5e4, rho2=5e3))
    assert loop.rms(1.0)["pitch_acceleration"] ** 2 == pytest.approx(exact, rel=1e-7)
    orders = (1, 2, 5, 8, 12)
    bounds = _pitch_bounds(orders)
    row = loop.output_index("pitch_acceleration")
    errors = [abs(pade_variances(loop, p)[row] - exact) for p in orders]
    for e, b in zip(errors, bounds):
        assert e <= b
    assert all(b2 < b1 for b1, b2 in zip(bounds, bounds[1:]))
    assert errors[3] < 1e-3 * exact and errors[4] < 1e-6 * exact
    assert errors[0] > 0.1 * exact  # the first order is visibly off: the test can tell

# --------------------------------------------------------------------------- exact time simulation


@pytest.mark.parametrize("tau_steps", [0.0, 3.0, 2.3, 0.45])
def test_delayed_simulation_is_exact_for_the_held_road(tau_steps):
    """Against simulate_lti on a step dt/10 where the delay falls on the grid, the road upsampled (held)."""
    cl = passive()
    dt, M, T = 2e-3, 10, 120
    lag = int(round(tau_steps * M))
    tracks = dl.road_tracks((0, 0), [0.0, lag * dt / M])
    d = np.random.default_rng(5).standard_normal((T, 2, 1))  # 2 realisations
    y = dl.simulate_delayed_lti(cl.A, cl.B1, cl.C, d, tracks, dt)
    fine = np.repeat(d[..., 0], M, axis=0)  # (T M, R)
    u = np.zeros(fine.shape + (2,))
    u[..., 0] = fine
    u[lag:, :, 1] = fine[:fine.shape[0] - lag]
    yf, _ = av.simulate_lti(cl.A, cl.B1, cl.C, u, dt / M)
    np.testing.assert_allclose(y, yf[:, ::M], rtol=0, atol=1e-11 * np.abs(yf).max())


def test_delayed_road_simulation_matches_the_exact_variances():
    """Long runs: the sample variance of heave and pitch within 5 standard errors (+1 % step rule) of exact."""
    cl = passive()
    sim = dl.simulate_delayed_road(cl, 0.5, 2e-3, 15000, realisations=8, rng=7, tracks=tracks(),
                                   outputs=("heave_acceleration", "pitch_acceleration"))
    exact = dl.delayed_closed_loop(cl, tracks(), 4).exact_rms(0.5)
    for name in ("heave_acceleration", "pitch_acceleration"):
        v = sim.std(name, burn_in=2.0) ** 2  # (R,)
        se = v.std(ddof=1) / math.sqrt(v.size)
        assert abs(v.mean() - exact[name] ** 2) <= 5 * se + 0.01 * exact[name] ** 2
    # the rear road is the front road tau later, on the sampled grid (d holds the track itself)
    assert sim.d.shape == (15000, 8, 1)


def test_delayed_closed_loop_simulate_agrees_with_the_function():
    cl = passive()
    dcl = dl.delayed_closed_loop(cl, tracks(), 4)
    a = dcl.simulate(1.0, 2e-3, 50, rng=3)
    b = dl.simulate_delayed_road(cl, 1.0, 2e-3, 50, rng=3, tracks=tracks())
    for name in cl.outputs:
        np.testing.assert_array_equal(a.outputs[name], b.outputs[name])


# --------------------------------------------------------------------------- LQR with the Pade states


def test_standard_lqr_of_the_decoupled_half_car_is_two_quarter_car_lqrs():
    cl = active()
    qc = av.load_model("active_suspension")
    G = np.zeros_like(cl.G)
    for i, end in enumerate(("front", "rear")):
        G[i, 4 * i:4 * i + 4] = av.lqr_design(qc, **quarter(end), rho1=5e4, rho2=5e3, rho3=1e-5).G[0]
    np.testing.assert_allclose(cl.G, G, rtol=1e-8, atol=1e-10 * np.abs(G).max())


@lru_cache(maxsize=None)
def preview(order):
    return dl.preview_lqr_design(decoupled_half_car("active_suspension"), tracks(), order,
                                 **half_car_values(rho1=5e4, rho2=5e3, rho3=1e-5))


def test_preview_lqr_is_optimal_for_the_pade_plant_and_its_cost_is_the_riccati_trace():
    order = 6
    pre = preview(order)
    design = pre.controller.lqr
    _, Ba = dl.pade_augment(active().A, active().B1, tracks(), order)  # the tracks into the Pade plant
    n = active().model.n
    # the Pade plant's closed loop: its cost by Lyapunov and, second route, trace(B^T P B)
    C_cl = np.concatenate([pre.plant[3], np.zeros((pre.plant[3].shape[0], Ba.shape[0] - n))], axis=-1) \
        - pre.plant[4] @ design.G
    J = float(av.h2_cost(design.A_cl, Ba, C_cl, pre.output_weights, W=1.0))
    assert J == pytest.approx(np.trace(Ba.T @ design.P @ Ba), rel=1e-8)
    # previewing the rear road can only help: strictly below the LQR that ignores the delay (its Pade cost)
    plain = av.design(decoupled_half_car("active_suspension"), "lqr", tracks=tracks(),
                      **half_car_values(rho1=5e4, rho2=5e3, rho3=1e-5))
    assert J < float(plain.output_weights @ pade_variances(plain, order)) * (1 - 1e-3)
    # the plain LQR's gain does not see the Pade states; the preview gain does
    assert plain.G.shape[-1] == n and np.abs(design.G[:, n:]).max() > 0

def test_preview_lqr_under_the_exact_delay_approaches_its_pade_cost():
    """The preview gain is optimal for the Pade road; under the true delay its filter of the front road is
    wrong above w tau ~ p, so the exact cost exceeds the Pade one by a gap that falls slowly with p
    (0.6 % at p = 8, 0.2 % at p = 16 here), always below the LQR that ignores the delay."""
    orders = (4, 8, 16)
    pade_J = [float(np.trace(b.T @ preview(p).controller.lqr.P @ b))
              for p, b in ((p, dl.pade_augment(active().A, active().B1, tracks(), p)[1]) for p in orders)]
    exact_J = [preview(p).J(1.0) for p in orders]
    plain = av.design(decoupled_half_car("active_suspension"), "lqr", tracks=tracks(),
                      **half_car_values(rho1=5e4, rho2=5e3, rho3=1e-5)).J(1.0)
    assert plain == pytest.approx(active().J(1.0), rel=1e-9)  # the cost of two quarter cars: no delay in it
    assert all(e < plain * 0.99 for e in exact_J)
    gaps = [e / p - 1 for e, p in zip(exact_J, pade_J)]
    assert all(g > 0 for g in gaps) and gaps[0] > gaps[1] > gaps[2] and gaps[2] < 3e-3
    assert exact_J[0] > exact_J[1] > exact_J[2]
    assert pade_J[2] == pytest.approx(pade_J[1], rel=1e-5)  # the Pade cost itself has converged

# --------------------------------------------------------------------------- tracks and intensities


def test_wheelbase_and_left_right_intensity():
    t = dl.wheelbase(np.array([10.0, 20.0]), 2.5, rear=(False, False, True, True), track=(0, 1, 0, 1))
    np.testing.assert_allclose(t.delay, [[0, 0, 0.25, 0.25], [0, 0, 0.125, 0.125]])
    assert (t.q, t.r, t.shape) == (2, 4, (2,))
    np.testing.assert_array_equal(t.combination(), [[1, 0], [0, 1], [1, 0], [0, 1]])
    W = dl.left_right_intensity(np.array([1.0, 2.0]), 0.5)
    np.testing.assert_allclose(W.value, [[[1, 0.5], [0.5, 1]], [[2, 1], [1, 2]]])


def test_identical_left_and_right_tracks_are_one_track():
    """Correlation 1 between two tracks gives the covariance of one track driving both columns."""
    rng = np.random.default_rng(8)
    A = rng.standard_normal((4, 4)) - 3.0 * np.eye(4)
    B = rng.standard_normal((4, 4))
    delay = [0.0, 0.0, 0.2, 0.2]
    two = dl.delayed_state_covariance(A, B, dl.road_tracks((0, 1, 0, 1), delay), dl.left_right_intensity(0.7, 1.0))
    one = dl.delayed_state_covariance(A, B, dl.road_tracks((0, 0, 0, 0), delay), 0.7)
    np.testing.assert_allclose(two, one, rtol=1e-10, atol=1e-14)


def test_batches_of_weights_and_speeds_equal_their_members_one_by_one():
    model = decoupled_half_car("active_suspension")
    rho3 = np.array([1e-5, 1e-3])[:, None]
    speeds = np.array([8.0, 20.0, 35.0])
    t = dl.wheelbase(speeds, L, rear=(False, True))
    pre = dl.preview_lqr_design(model, t, 3, **half_car_values(rho1=5e4, rho2=5e3, rho3=rho3))
    plain = dl.delayed_closed_loop(av.lqr_design(model, **half_car_values(rho1=5e4, rho2=5e3, rho3=rho3)), t, 3)
    assert pre.shape == plain.shape == (2, 3)
    for i in range(2):
        for j in range(3):
            one = dl.wheelbase(speeds[j], L, rear=(False, True))
            values = half_car_values(rho1=5e4, rho2=5e3, rho3=float(rho3[i, 0]))
            p1 = dl.preview_lqr_design(model, one, 3, **values)
            d1 = dl.delayed_closed_loop(av.lqr_design(model, **values), one, 3)
            assert pre.J(1.0)[i, j] == pytest.approx(p1.J(1.0), rel=1e-9)
            assert pre.exact_J(1.0)[i, j] == pytest.approx(p1.exact_J(1.0), rel=1e-9)
            assert plain.exact_rms(1.0)["pitch_acceleration"][i, j] == pytest.approx(
                d1.exact_rms(1.0)["pitch_acceleration"], rel=1e-9)


def test_a_delayed_loop_reads_tyres_and_weightings_as_a_plain_loop_does():
    """tyre_load defaults to every tyre (as ClosedLoop), its r.m.s. with the exact delay; weighted_rms
    takes the rotational weighting We on pitch, as ClosedLoop does, and tends to the Pade loop's value."""
    import avabsorber as av
    from avabsorber.vehicle import cars

    m = av.load_model("half_car")
    values = {k: cars.HALF_CAR[k] for k in m.parameters} | {w: 1.0 for w in m.weights}
    exact = av.wheelbase_design(m, 20.0, order=12, **values)
    W = 1e-3
    loads = exact.tyre_load(W)
    static = exact.static_equilibrium()
    assert set(loads) == set(av.limits.tyre_outputs(exact))
    for tyre, load in loads.items():
        assert float(load.ratio) == pytest.approx(float(exact.exact_rms(W)[tyre] / abs(static.deflections[tyre])),
                                                  rel=1e-12)
    pitch = float(exact.weighted_rms(W, "pitch_acceleration", "We"))
    pade = float(av.ClosedLoop.weighted_rms(exact, W, "pitch_acceleration", "We"))
    assert pitch == pytest.approx(pade, rel=1e-4)


# --- the exact delay in sweeps over speed, simulations, responses and ride measures


V_GRID = np.array([8.0, 25.0])


def response_integral(A, B, C, delay, track, W, top=3e3):
    """Variance of every output, (1/pi) int_0^inf diag(H W H^*) dw, H = C (jw - A)^-1 B E(jw),
    E[j, k] = e^(-j w tau_j) where column j is on track k: SciPy quadrature of the test's own response
    (A diagonalised once).  Each output is integrated relative to its variance without the delay (a
    scale only, from SciPy's Lyapunov solver), so that small outputs keep their accuracy; the part
    above ``top`` rad/s, oscillating, is integrated apart."""
    E0 = np.zeros((B.shape[1], max(track) + 1))
    E0[np.arange(B.shape[1]), track] = 1.0
    lam, vec = np.linalg.eig(A)
    CV, VB = C @ vec, np.linalg.solve(vec, B.astype(complex))
    scale = np.maximum(np.diag(C @ scipy_covariance(A, B @ E0, W) @ C.T), 1e-300)

    def integrand(w):
        H = (CV / (1j * w - lam)) @ VB @ (np.exp(-1j * w * delay)[:, None] * E0)
        return np.real(np.einsum("pk,kl,pl->p", H, W, H.conj())) / math.pi / scale

    head = quad_vec(integrand, 0.0, top, epsabs=2e-9, epsrel=0.0, limit=2000)[0]
    tail = quad_vec(integrand, top, np.inf, epsabs=5e-9, epsrel=0.0, limit=400)[0]
    return (head + tail) * scale


def delays(model, values, V):
    """tau_j = (x_max - x_j) / V from the model's ROAD_POSITIONS ('a' ahead, '-b' behind)."""
    x = np.array([-values[p[1:]] if p.startswith("-") else values[p] for p in model.road_positions])
    return (x.max() - x) / V


DELAYED = [name for name in av.catalogue() if len(set(av.load_model(name).road_positions)) > 1]


@pytest.mark.parametrize("name", DELAYED)
def test_sweep_over_speed_is_exact_in_the_wheelbase_delay_for_every_model_with_road_positions(name):
    model = av.load_model(name)
    values = dict(base_values(name), **weights(name, model.m > 0))
    q = 2 if "Ix" in model.parameters else 1  # left and right tracks of the full car
    W = av.intensity_matrix(np.eye(1) * 1e-3) if q == 1 else dl.left_right_intensity(1e-3, 0.4)
    res = av.sweep(model, active=model.m > 0, W=W, V=V_GRID, **values)
    assert res.delayed and res.J.shape == (2,)
    design = (av.lqr_design if model.m else av.passive_design)(model, **values)
    track = (0, 1, 0, 1) if q == 2 else (0, 0)
    V = V_GRID[0]
    var = response_integral(design.A, design.B1, design.C, delays(model, values, V), track, W.value)
    for i, out in enumerate(model.outputs):
        assert res.rms[out][0] == pytest.approx(math.sqrt(var[i]), rel=5e-5), out
    assert res.J[0] == pytest.approx(float(design.output_weights @ var), rel=5e-5)
    # the speed matters (the rear sees the front road later), and equals wheelbase_design's exact route
    loop = dl.wheelbase_design(model, V_GRID[1], order=2, control="lqr" if model.m else "passive", **values)
    assert res.J[1] == pytest.approx(float(loop.exact_J(W)), rel=1e-9)
    assert abs(res.J[1] / res.J[0] - 1) > 1e-3


def test_a_preview_sweep_is_the_preview_design_under_the_exact_delay():
    name = "half_car_absorbers"
    values = dict(base_values(name), **weights(name, True))
    res = av.sweep(name, active=True, W=1e-3, V=V_GRID, control="preview", order=3, **values)
    plain = av.sweep(name, active=True, W=1e-3, V=V_GRID, **values)
    assert res.control == "preview" and (res.J < plain.J).all()  # previewing the front road helps
    loop = av.design(name, "preview", speed=V_GRID[0], order=3, **values)
    A, B, C, tracks = loop.A, loop.B1, loop.C, loop.tracks
    var = response_integral(A, B, C, tracks.delay, tracks.track, np.eye(1) * 1e-3)
    assert res.J[0] == pytest.approx(float(loop.output_weights @ var), rel=5e-5)


def test_the_decoupled_half_car_swept_over_speed_is_two_quarter_cars_at_its_ends():
    """At dynamic index 1 each end sees only its own road: its outputs do not depend on the speed and
    equal the generated quarter car's; heave and pitch do."""

    values = half_car_values(rho1=5e4, rho2=5e3, rho3=1e-5)
    res = av.sweep(decoupled_half_car("active_suspension"), active=True, W=2e-3, V=V_GRID, **values)
    for end in ("front", "rear"):
        q = av.lqr_design("active_suspension", **quarter(end), **WEIGHTS_ACTIVE).rms(2e-3)
        for out, value in q.items():
            np.testing.assert_allclose(res.rms[f"{end}_{out}"], float(value), rtol=1e-9)
    assert abs(res.rms["pitch_acceleration"][1] / res.rms["pitch_acceleration"][0] - 1) > 1e-3


def test_simulate_road_and_frequency_response_of_a_delayed_loop_use_the_exact_delay():

    values = half_car_values(rho1=5e4, rho2=5e3)
    loop = av.design(decoupled_half_car("conventional"), speed=15.0, **values)
    sim = av.simulate_road(loop, 1e-3, 1e-3, 300, rng=5)
    with pytest.warns(DeprecationWarning, match="simulate_road"):
        same = dl.simulate_delayed_road(loop, 1e-3, 1e-3, 300, rng=5)
    for name in loop.outputs:
        np.testing.assert_array_equal(sim.outputs[name], same.outputs[name])
    w = np.array([0.5, 7.0, 40.0])
    A, B, C, tracks = loop.A, loop.B1, loop.C, loop.tracks
    H = av.frequency_response(loop, omega=w)
    for f, wf in enumerate(w):
        expected = C @ sl.solve(1j * wf * np.eye(A.shape[0]) - A, B.astype(complex)) @ np.exp(-1j * wf * tracks.delay)
        np.testing.assert_allclose(H[f, :, 0], expected, rtol=1e-10, atol=1e-14 * np.abs(expected).max())
    # the ride measures of a delayed loop are exact in the delay too
    exact = loop.rms(1e-3)
    assert float(loop.travel_exceedance(1e-3, {"front_suspension_stroke": 0.02})["front_suspension_stroke"]) == \
        pytest.approx(math.erfc(0.02 / float(exact["front_suspension_stroke"]) / math.sqrt(2)), rel=1e-9)
    assert loop.rms(road=("iso", "C"))["pitch_acceleration"] == pytest.approx(
        float(loop.rms(av.road.iso_intensity("C", 15.0))["pitch_acceleration"]), rel=1e-12)  # the design's speed


def test_the_ride_measures_of_a_delayed_loop_are_exact_in_the_delay():
    """a_w with the exact delay is the limit of the Pade models' a_w (the weighting on the augmented loop);
    the tyre load is the exact r.m.s. over the closed-form static deflection of the front tyre."""
    from avabsorber.vehicle import iso2631

    values = half_car_values(rho1=5e4, rho2=5e3, rho3=1e-5)
    model = decoupled_half_car("active_suspension")
    exact = av.design(model, "lqr", speed=15.0, **values)
    a_w = float(exact.weighted_rms(1e-3, output="heave_acceleration"))
    row = exact.output_index("heave_acceleration")
    gaps = []
    for p in (3, 6, 12):
        A, B, C = pade_loop(exact, p)
        Aw, Bw, Cw, _ = iso2631.append_weighting(A, B, C, row, "Wk")
        X = av.numerics.state_covariance(Aw, Bw, 1e-3)
        gaps.append(abs(np.sqrt(Cw[-1] @ X @ Cw[-1]) / a_w - 1))
    assert gaps[2] < gaps[0] and gaps[2] < 1e-5
    static = -(MS * B_CG / (A_CG + B_CG) + ENDS["mn"]) * 9.81 / ENDS["kp"]
    load = exact.tyre_load(1e-3, tyre="front_tyre_deflection")
    assert float(load.static_deflection) == pytest.approx(static, rel=1e-10)
    assert float(load.ratio) == pytest.approx(float(exact.rms(1e-3)["front_tyre_deflection"]) / abs(static),
                                              rel=1e-12)
    # the export is exact per contact: the rear column is the front track late by the loop's delay
    sys = exact.to_scipy()
    assert sys.A.shape == (model.n, model.n) and sys.B.shape == (model.n, 2)
    np.testing.assert_allclose(exact.tracks.delay, [0.0, L / 15.0], rtol=1e-15)
