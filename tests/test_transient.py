"""Transient simulation on profiles and events, and its measures: closed forms, SciPy's lsim and solve_ivp."""

import math
import warnings
from functools import lru_cache

import numpy as np
import pytest
import scipy.linalg as sl
import scipy.signal as ss
from scipy.integrate import solve_ivp

import avabsorber as av
from avabsorber.vehicle import profiles as pr
from avabsorber.vehicle import transient as tr
from avabsorber.vehicle.simulate import CoarseStepWarning
from helpers import TABLE_1, WEIGHTS_ACTIVE, WEIGHTS_PASSIVE, paper_absorber

# a 1-DOF body on a spring and a damper to the road: m z'' = -k (z - h) - c (z' - h'); x = (z - h, z')
M1, K1 = 1.0, (2 * np.pi * 1.5) ** 2
C1 = 2 * 0.3 * math.sqrt(K1 * M1)
A1 = np.array([[0.0, 1.0], [-K1 / M1, -C1 / M1]])
B1_1 = np.array([[-1.0], [C1 / M1]])


@lru_cache(maxsize=None)
def _active():
    return av.lqr_design("absorber", **paper_absorber(), **WEIGHTS_ACTIVE)


@lru_cache(maxsize=None)
def _passive_batch():
    c = av.damping_from_ratio(np.array([0.2, 0.6, 1.0]), TABLE_1["ms"], TABLE_1["k"])
    return av.passive_design("absorber", **paper_absorber(c), **WEIGHTS_PASSIVE)


def _sdof_free(s, z0, v0):
    """Free damped vibration from z(0) = z0, z'(0) = v0: (z, z')."""
    sig = C1 / (2 * M1)
    wd = math.sqrt(K1 / M1 - sig**2)
    b1, b2 = z0, (v0 + sig * z0) / wd
    e = np.exp(-sig * s)
    z = e * (b1 * np.cos(wd * s) + b2 * np.sin(wd * s))
    v = e * ((-sig * b1 + wd * b2) * np.cos(wd * s) + (-sig * b2 - wd * b1) * np.sin(wd * s))
    return z, v


def _sdof_bump(t, H, L, V, t0):
    """Closed form of z and z' over the cosine bump h = H/2 (1 - cos(Omega s)), s = t - t0 in [0, 2 pi / Omega]."""
    Om = 2 * np.pi * V / L
    tau = L / V
    Z = -(H / 2) * (K1 + 1j * C1 * Om) / (K1 - M1 * Om**2 + 1j * C1 * Om)  # harmonic part of the particular
    zp = lambda s: H / 2 + (Z * np.exp(1j * Om * s)).real
    vp = lambda s: (1j * Om * Z * np.exp(1j * Om * s)).real
    s = t - t0
    zh, vh = _sdof_free(np.clip(s, 0.0, tau), -zp(0.0), -vp(0.0))  # homogeneous: at rest at s = 0
    z_on, v_on = zp(np.clip(s, 0.0, tau)) + zh, vp(np.clip(s, 0.0, tau)) + vh
    z_end, v_end = zp(tau) + _sdof_free(tau, -zp(0.0), -vp(0.0))[0], vp(tau) + _sdof_free(tau, -zp(0.0), -vp(0.0))[1]
    z_off, v_off = _sdof_free(np.maximum(s - tau, 0.0), z_end, v_end)
    z = np.where(s < 0, 0.0, np.where(s <= tau, z_on, z_off))
    v = np.where(s < 0, 0.0, np.where(s <= tau, v_on, v_off))
    return z, v


def _sdof_error(dt, hold):
    H, L, V, t0 = 0.05, 1.0, 5.0, 0.1
    road = pr.bump(H, L, V, dt, 1.5, start=t0)
    y = tr.simulate_samples(A1, B1_1, np.eye(2), road.velocity, dt, hold=hold)
    z, v = _sdof_bump(road.t, H, L, V, t0)
    return max(np.abs(y[0] + road.elevation[:, 0] - z).max() / np.abs(z).max(),
               np.abs(y[1] - v).max() / np.abs(v).max())


def test_one_dof_over_a_cosine_bump_matches_its_closed_form_to_second_order():
    e1, e2 = _sdof_error(1e-3, "foh"), _sdof_error(5e-4, "foh")
    assert e1 < 1e-4
    assert 3.5 < e1 / e2 < 4.5  # first-order hold of a smooth input: error O(dt^2)
    z1, z2 = _sdof_error(1e-3, "zoh"), _sdof_error(5e-4, "zoh")
    assert 1.8 < z1 / z2 < 2.2 and z1 > 10 * e1  # held samples: O(dt), so FOH is the default


def test_one_dof_over_an_ideal_step_matches_its_closed_form():
    """z = H [1 - e^-st (cos wd t + s/wd sin wd t)] + (c H / m) e^-st sin(wd t) / wd, the pulse centred on dt/2."""
    H, V = 0.03, 10.0
    sig = C1 / (2 * M1)
    wd = math.sqrt(K1 / M1 - sig**2)
    errors = []
    for dt in (1e-3, 5e-4):
        road = pr.step(H, V, dt, 1.0, start=0.1)
        k = int(np.flatnonzero(road.velocity[:, 0])[0])
        y = tr.simulate_samples(A1, B1_1, np.eye(2), road.velocity, dt, hold="zoh")
        z = y[0] + road.elevation[:, 0]
        s = road.t - (road.t[k] + dt / 2)
        after = road.t >= road.t[k] + dt
        e = np.exp(-sig * s[after])
        exact = (H * (1 - e * (np.cos(wd * s[after]) + sig / wd * np.sin(wd * s[after])))
                 + C1 * H / M1 * e * np.sin(wd * s[after]) / wd)
        assert (z[: k + 1] == 0).all()
        errors.append(np.abs(z[after] - exact).max() / H)
    assert errors[0] < 1e-4 and 3.5 < errors[0] / errors[1] < 4.5


@pytest.mark.parametrize("hold", ["foh", "zoh"])
def test_simulate_profile_agrees_with_scipy_lsim_for_a_batch_and_an_active_design(hold):
    road = pr.iso8608_profile("D", 15.0, 1e-3, 1.5, rng=9)
    for loop in (_passive_batch(), _active()):
        sim = tr.simulate_profile(loop, road, hold=hold)
        A = loop.A.reshape((-1,) + loop.A.shape[-2:])
        B = loop.B1.reshape((-1,) + loop.B1.shape[-2:])
        C = loop.C.reshape((-1,) + loop.C.shape[-2:])
        for i in range(A.shape[0]):
            system = ss.StateSpace(A[i], B[i], C[i], np.zeros((C.shape[1], 1)))
            _, y, _ = ss.lsim(system, road.velocity[:, 0], road.t, interp=hold == "foh")
            for j, name in enumerate(loop.outputs):
                got = sim.outputs[name].reshape(-1, road.t.size)[i]
                np.testing.assert_allclose(got, y[:, j], rtol=0, atol=1e-10 * np.abs(y[:, j]).max())
                assert sim.peak(name).reshape(-1)[i] == pytest.approx(np.abs(y[:, j]).max(), rel=1e-10)


def _solve_ivp_states(A, B, d_of_t, t):
    """States at the samples by an adaptive Runge-Kutta, restarted on every step (rtol 1e-12)."""
    x = np.zeros(A.shape[0])
    out = [x]
    for k in range(t.size - 1):
        sol = solve_ivp(lambda s, x: A @ x + B @ d_of_t(k, s), (t[k], t[k + 1]), x, method="DOP853",
                        rtol=1e-12, atol=1e-15)
        x = sol.y[:, -1]
        out.append(x)
    return np.array(out).T


def test_held_and_linear_inputs_are_simulated_exactly():
    """ZOH is exact for piecewise-constant d, FOH for piecewise-linear d (against solve_ivp)."""
    loop = av.passive_design("conventional", ms=454.5, mn=45.45, k=27625.0, c=1800.0, kp=221000.0,
                             rho1=0.0, rho2=0.0)
    A, B = loop.A, loop.B1
    dt = 0.01
    t = np.arange(25) * dt
    d = np.random.default_rng(3).standard_normal((25, 1))
    held = tr.simulate_samples(A, B, np.eye(4), d, dt, hold="zoh")
    ref = _solve_ivp_states(A, B, lambda k, s: d[k], t)
    np.testing.assert_allclose(held, ref, rtol=0, atol=1e-9 * np.abs(ref).max())
    linear = tr.simulate_samples(A, B, np.eye(4), d, dt, hold="foh")
    ref = _solve_ivp_states(A, B, lambda k, s: d[k] + (d[k + 1] - d[k]) * (s - t[k]) / dt, t)
    np.testing.assert_allclose(linear, ref, rtol=0, atol=1e-9 * np.abs(ref).max())


def test_free_response_from_an_initial_state_is_the_matrix_exponential():
    loop = _active()
    road = pr.bump(1e-9, 1.0, 10.0, 1e-3, 0.2, start=0.2)  # no road to speak of before t = 0.2 s
    x0 = np.array([0.01, 0.0, -0.002, 0.0, 0.005, 0.1])
    sim = tr.simulate_profile(loop, road, x0=x0, outputs="suspension_stroke")
    expected = np.array([(sl.expm(loop.A * t) @ x0)[0] for t in road.t[:150:10]])
    np.testing.assert_allclose(sim.outputs["suspension_stroke"][:150:10], expected, rtol=1e-9, atol=1e-14)


def test_vdv_of_a_sine_is_its_closed_form():
    """VDV of a sin(w t) over whole periods: (int a^4 sin^4 dt)^(1/4) = a (3 T / 8)^(1/4)."""
    a, f, dt, T = 2.5, 3.0, 1e-3, 4.0
    t = np.arange(int(round(T / dt)) + 1) * dt
    s = a * np.sin(2 * np.pi * f * t)
    assert tr.vdv(s, dt) == pytest.approx(a * (3 * T / 8) ** 0.25, rel=1e-12)
    assert tr.vdv(np.full(t.size, a), dt) == pytest.approx(a * T**0.25, rel=1e-12)
    # a weighting is applied first: doubling the signal doubles the VDV
    assert tr.vdv(s, dt, weighting=lambda x, h: 2 * x) == pytest.approx(2 * a * (3 * T / 8) ** 0.25, rel=1e-12)
    batch = np.stack([s, 2 * s])
    np.testing.assert_allclose(tr.vdv(batch, dt), [1, 2] * np.array(a * (3 * T / 8) ** 0.25), rtol=1e-12)


def test_vdv_with_an_iso_weighting_by_name_is_that_of_the_weighted_sine():
    """Wk by name = filter_signal(., "Wk"); for a 5 Hz sine about |Wk(5 Hz)| times the raw VDV (filter start-up)."""
    from functools import partial

    from avabsorber.vehicle.iso2631 import filter_signal, weighting_response

    a, f, dt, T = 1.0, 5.0, 1e-3, 10.0
    t = np.arange(int(round(T / dt)) + 1) * dt
    s = a * np.sin(2 * np.pi * f * t)
    weighted = tr.vdv(s, dt, weighting="Wk")
    assert weighted == tr.vdv(s, dt, weighting=partial(filter_signal, weighting="Wk"))
    assert weighted == pytest.approx(abs(weighting_response("Wk", f)) * a * (3 * T / 8) ** 0.25, rel=0.01)


def test_static_load_is_the_weight_of_every_body_and_the_static_tyre_force():
    """g times the masses; the same as -k_t x_t,s of the equilibrium of every body (limits.static_equilibrium)."""
    from avabsorber.vehicle.limits import static_equilibrium

    g = tr.GRAVITY
    p = paper_absorber()
    assert tr.static_load("absorber", **p) == pytest.approx(g * (p["ms"] + p["mn"] + p["md"]), rel=1e-15)
    seat = dict(p, mh=75.0, ks=3.0e4, cs=800.0)
    inerter = dict(ms=454.5, mn=45.45, k=27625.0, c=2801.0, b=50.0, kp=221000.0)  # an inertance weighs nothing
    assert tr.static_load("inerter_suspension", **inerter) == pytest.approx(g * (454.5 + 45.45), rel=1e-15)
    for name, values in (("absorber", p), ("seat_absorber", seat), ("inerter_suspension", inerter)):
        tyre = static_equilibrium(name, **values).deflections["tyre_deflection"]
        assert tr.static_load(name, **values) == pytest.approx(-values["kp"] * tyre, rel=1e-12), name


@pytest.mark.parametrize("which", ["passive", "active"])
def test_tyre_load_is_the_sum_of_the_bodies_inertial_forces(which):
    """The tyre is the only external force: k_t (h - zn) = ms zs'' + mn zn'' + md zd'' (actuator forces cancel)."""
    loop = _passive_batch() if which == "passive" else _active()
    p = paper_absorber()
    road = pr.pothole(0.04, 0.6, 12.0, 5e-4, 0.6, edge=0.05, start=0.05)
    sim = tr.simulate_profile(loop, road)
    A = loop.A.reshape((-1, 6, 6))
    B = loop.B1.reshape((-1, 6, 1))
    x = tr.simulate_samples(A, B, np.eye(6), road.velocity, road.dt)  # (members, 6, T)
    xdot = np.einsum("bij,bjt->bit", A, x) + B * road.velocity[:, 0]
    masses = np.array([p["ms"], p["mn"], p["md"]])
    inertial = np.einsum("i,bit->bt", masses, xdot[:, [1, 3, 5]])
    static = tr.static_load("absorber", **p)
    got = sim.min_tyre_load(static, p["kp"]).reshape(-1)
    np.testing.assert_allclose(got, static + inertial.min(axis=-1), rtol=1e-9)
    measures = sim.measures(static, p["kp"])
    assert set(measures) == {"peak_sprung_acceleration", "vdv_sprung_acceleration", "max_suspension_stroke",
                             "max_absorber_stroke", "min_tyre_load"}
    np.testing.assert_allclose(measures["max_absorber_stroke"].reshape(-1), np.abs(x[:, 4]).max(axis=-1), rtol=1e-12)


def test_an_lqg_design_is_simulated_on_its_road_loop():
    from avabsorber.vehicle.lqg import lqg_design

    g = lqg_design("absorber", {"sprung_acceleration": 1e-4, "suspension_stroke": 1e-9},
                   av.road.iso_intensity("C", 10.0), **paper_absorber(), **WEIGHTS_ACTIVE)
    road = pr.bump(0.05, 0.5, 10.0, 2e-4, 0.5, start=0.05)
    sim = tr.simulate_profile(g, road, outputs=("sprung_acceleration", "actuator_force"))
    loop = g.closed_loop
    system = ss.StateSpace(loop.A, loop.B1, loop.C, np.zeros((loop.C.shape[0], 1)))
    _, y, _ = ss.lsim(system, road.velocity[:, 0], road.t, interp=True)
    np.testing.assert_allclose(sim.outputs["actuator_force"], y[:, 4], rtol=0, atol=1e-9 * np.abs(y[:, 4]).max())
    assert set(sim.outputs) == {"sprung_acceleration", "actuator_force"}


def test_tracks_choose_the_road_of_each_input_and_a_coarse_step_warns():
    road = pr.iso8608_profile("C", 20.0, 1e-3, 0.5, wheelbase=2.5, left_right=True, rng=1)
    loop = _active()
    sim = tr.simulate_profile(loop, road, tracks="rear_right", outputs="suspension_stroke")
    alone = tr.simulate_samples(loop.A, loop.B1, loop.output_row("suspension_stroke")[None], road.velocity[:, [3]],
                                road.dt)
    np.testing.assert_allclose(sim.outputs["suspension_stroke"], alone[0], rtol=1e-14, atol=0)
    assert sim.tracks == ("rear_right",)
    coarse = pr.bump(0.05, 1.0, 10.0, 0.0125, 1.0, start=0.1)
    with pytest.warns(CoarseStepWarning, match="peak between them"):
        tr.simulate_profile(loop, coarse)
    with warnings.catch_warnings():
        warnings.simplefilter("error", CoarseStepWarning)
        tr.simulate_profile(loop, pr.bump(0.05, 1.0, 10.0, 1e-3, 0.3, start=0.1))


def test_the_transient_measures_default_to_the_outputs_roles():
    """A half car's measures name its own outputs: the comfort acceleration, every travel, the tyre by role."""
    from avabsorber.vehicle import cars

    values = dict(cars.HALF_CAR, rho0=1e3, rho1=5e4, rho2=5e3)
    loop = av.design("half_car", speed=10.0, **values)  # the rear wheel meets the bump 0.28 s later
    run = av.simulate_profile(loop, av.profiles.bump(0.05, 0.5, 10.0, 1e-3, 0.6), hold="zoh")
    m = run.measures(static_load=3000.0, tyre_stiffness=values["ktf"])
    travel = [o for o in loop.outputs if loop.model.output_roles[o] == "travel"]
    assert set(m) == {"peak_heave_acceleration", "vdv_heave_acceleration", "min_tyre_load"} | {f"max_{o}" for o in travel}
    np.testing.assert_allclose(m["peak_heave_acceleration"], np.abs(run.outputs["heave_acceleration"]).max())
    tyre = loop.model.outputs_with_role("road_holding")[0]
    np.testing.assert_allclose(m["min_tyre_load"], (3000.0 - values["ktf"] * run.outputs[tyre]).min())
