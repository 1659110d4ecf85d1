"""Semi-active laws: the damper's force laws, the linear loops and the published qualitative results.

Independent routes: the loop's A against A - B2 G written here from the plant matrices and the law; the
clipped force against the damper's quadrants; LQR's J as the lower bound over state feedback (Hrovat 1997);
Karnopp et al. (1974) on the transmissibilities of the quarter car with an actuator beside its damper.
"""

import numpy as np
import pytest

import avabsorber as av
from avabsorber.vehicle.designs.semi_active import actuator_rate, saturate, semi_active_force

Q = dict(ms=454.5, mn=45.45, k=27625.0, c=2801.0, kp=221000.0, rho1=5e4, rho2=5e3, rho3=1e-5)
P = dict(ms=454.5, mn=45.45, md=22.725, k=27625.0, c=2801.0, kp=221000.0, kd=1272.3, cd=95.2,
         rho1=5e4, rho2=5e3, rho3=1e-5)
ROAD = dict(road=("iso", "C"), V=25.0)
F = np.linspace(0.2, 25.0, 2000)


def _peaks(loop):
    """(sprung-mass transmissibility peak below 4 Hz |zs/h|, tyre-deflection peak above 6 Hz |(zn-h)/h|)."""
    w = 2 * np.pi * F
    H = av.frequency_response(loop, omega=w)[..., 0]  # per road velocity h' = jw h
    T = np.abs(H[:, loop.output_index("sprung_acceleration")]) / w
    tyre = np.abs(H[:, loop.output_index("tyre_deflection")]) * w
    return T[F < 4].max(), tyre[F > 6].max()


def test_the_clipped_force_never_leaves_the_dampers_quadrants_and_adds_no_energy():
    rng = np.random.default_rng(3)
    n = 20000
    u = rng.normal(0, 2000, n)
    v = rng.normal(0, 0.5, n) * (rng.random(n) > 0.05)  # some at rest
    c_nom = rng.uniform(0, 3000, n)
    c_min = rng.uniform(0, 500, n)
    c_max = c_min + rng.uniform(0, 5000, n)
    out = semi_active_force(u, v, c_nom, c_min, c_max)
    total = -c_nom * v + out
    assert (total * v <= 1e-12).all()  # dissipative: never adds energy
    assert (np.abs(total) >= c_min * np.abs(v) * (1 - 1e-12) - 1e-9).all()
    assert (np.abs(total) <= c_max * np.abs(v) * (1 + 1e-12) + 1e-9).all()
    assert (total[v == 0] == 0).all()
    # a command the damper can give is given unchanged (the law is the identity on its set)
    c = c_min + rng.random(n) * (c_max - c_min)
    inside = -c * v + c_nom * v
    np.testing.assert_allclose(semi_active_force(inside, v, c_nom, c_min, c_max), inside, rtol=1e-12, atol=1e-9)
    # and the nearest one otherwise: a request outside lands on the bound it crossed
    far = semi_active_force(np.full(n, 1e9) * np.sign(v), v, c_nom, c_min, c_max)
    np.testing.assert_allclose((-c_nom * v + far)[v != 0], (-c_min * v)[v != 0], rtol=1e-9, atol=1e-6)


def test_saturation_and_the_actuator_lag():
    np.testing.assert_array_equal(saturate([-5.0, 0.5, 7.0], 2.0), [-2.0, 0.5, 2.0])
    np.testing.assert_array_equal(saturate([3.0], np.inf), [3.0])
    assert actuator_rate(0.0, 10.0, 0.01) == pytest.approx(1000.0)
    assert actuator_rate(0.0, 10.0, 0.01, rate=200.0) == pytest.approx(200.0)
    with pytest.raises(ValueError, match="c_max must be at least c_min"):
        semi_active_force(1.0, 1.0, 1.0, 5.0, 2.0)
    with pytest.raises(ValueError, match="c_min .* must be finite and nonnegative"):
        semi_active_force(1.0, 1.0, 1.0, -1.0, 2.0)
    with pytest.raises(ValueError, match="F_max must be positive"):
        saturate(1.0, 0.0)
    with pytest.raises(ValueError, match="tau .* must be finite and positive"):
        actuator_rate(0.0, 1.0, 0.0)


def _by_hand(model, values, G_row):
    m = av.load_model(model)
    params, _ = m.split_values(values)
    A, B1, B2 = m.state_space(**params)
    return A - B2 @ G_row[None, :]


def test_skyhook_and_groundhook_loops_are_the_plant_with_the_law_written_here():
    # active_suspension: +u on s, -u on n beside c; x = (zs - zn, zs', zn - h, zn')
    sky = av.design("active_suspension", "skyhook", c_sky=1500.0, **Q)
    # F on s = -c v - 1500 zs' and u = F + c v: u = -1500 zs'
    np.testing.assert_allclose(sky.A, _by_hand("active_suspension", Q, np.array([0, 1500.0, 0, 0])), rtol=1e-12)
    pure = av.design("active_suspension", "skyhook", c_sky=1500.0, c_passive=0.0, **Q)
    np.testing.assert_allclose(pure.A, _by_hand("active_suspension", Q,
                                                np.array([0, 1500.0 - Q["c"], 0, Q["c"]])), rtol=1e-12)
    ground = av.design("active_suspension", "groundhook", c_ground=800.0, **Q)  # -800 zn' on n: u = +800 zn'
    np.testing.assert_allclose(ground.A, _by_hand("active_suspension", Q, np.array([0, 0, 0, -800.0])), rtol=1e-12)
    # absorber: +u on d, -u on s beside cd; skyhook's force on s is -c_sky zs', so u = +c_sky zs'
    ab = av.design("absorber", "skyhook", c_sky=300.0, **P)
    np.testing.assert_allclose(ab.A, _by_hand("absorber", P, np.array([0, -300.0, 0, 0, 0, 0])), rtol=1e-12)
    assert ab.controller.semi_active[0].damper == "cd" and ab.controller.semi_active[0].target == ("zs",)
    # with no sky gain the skyhook is the passive design exactly
    np.testing.assert_array_equal(av.design("absorber", "skyhook", c_sky=0.0, **P).A, av.design("absorber", **P).A)
    # clipped-optimal is the LQR gain, marked semi-active
    co, lqr = av.design("absorber", "clipped_optimal", **P), av.design("absorber", "lqr", **P)
    np.testing.assert_array_equal(co.G, lqr.G)
    assert co.controller.semi_active[0].actuator == "u" and lqr.controller.semi_active == ()


def test_karnopp_skyhook_lowers_the_body_resonance_at_the_price_of_wheel_hop_and_groundhook_the_reverse():
    """Karnopp, Crosby and Harwood (1974): the sky damper lowers the sprung-mass resonance peak and the
    acceleration r.m.s. against the passive suspension, with more wheel hop; the ground damper reverses it;
    Ahmadian's hybrid moves monotonically between them with alpha."""
    passive = av.design("active_suspension", **Q)
    T0, tyre0 = _peaks(passive)
    acc0 = av.rms(passive, **ROAD)["sprung_acceleration"]
    alphas = (1.0, 0.75, 0.5, 0.25, 0.0)
    loops = [av.design("active_suspension", "hybrid", alpha=a, c_sky=Q["c"], c_ground=Q["c"], **Q) for a in alphas]
    peaks = np.array([_peaks(loop) for loop in loops])
    acc = np.array([av.rms(loop, **ROAD)["sprung_acceleration"] for loop in loops])
    sky, ground = peaks[0], peaks[-1]
    assert sky[0] < T0 and acc[0] < acc0 and sky[1] > tyre0  # comfort up, wheel hop up
    assert ground[0] > T0 and acc[-1] > acc0 and ground[1] < tyre0  # comfort down, tyre load near wheel hop better
    assert (np.diff(peaks[:, 0]) > 0).all() and (np.diff(peaks[:, 1]) < 0).all() and (np.diff(acc) > 0).all()
    np.testing.assert_allclose(loops[0].A, av.design("active_suspension", "skyhook", c_sky=Q["c"], **Q).A,
                               rtol=1e-12)


def test_lqr_is_a_lower_bound_on_J_over_the_semi_active_laws_at_the_same_weights():
    """Hrovat (1997): the fully active LQR bounds every state feedback's J from below (computed here)."""
    for model, values, g in (("active_suspension", Q, 2000.0), ("absorber", P, 300.0)):
        J_lqr = av.J(av.design(model, "lqr", **values), **ROAD)
        for control, kw in (("skyhook", dict(c_sky=g)), ("groundhook", dict(c_ground=g)),
                            ("hybrid", dict(c_sky=g, c_ground=g, alpha=np.array([0.2, 0.8])))):
            J = av.J(av.design(model, control, **kw, **values), **ROAD)
            assert (J_lqr <= J).all(), (model, control)
        assert J_lqr <= av.J(av.design(model, **values), **ROAD)


def test_skyhook_through_the_absorber_damper_lowers_the_sprung_acceleration_rms():
    passive, sky = av.design("absorber", **P), av.design("absorber", "skyhook", c_sky=300.0, **P)
    assert av.rms(sky, **ROAD)["sprung_acceleration"] < av.rms(passive, **ROAD)["sprung_acceleration"]


def test_bad_semi_active_requests_are_refused_by_name():
    with pytest.raises(ValueError, match="actuator must name controls of absorber"):
        av.design("absorber", "skyhook", actuator="v", c_sky=1.0, **P)
    with pytest.raises(ValueError, match="c_sky .* must be finite and nonnegative"):
        av.design("absorber", "skyhook", c_sky=-1.0, **P)
    with pytest.raises(ValueError, match=r"alpha must lie in \[0, 1\]"):
        av.design("absorber", "hybrid", c_sky=1.0, c_ground=1.0, alpha=1.5, **P)
    with pytest.raises(TypeError, match="needs c_sky="):
        av.design("absorber", "skyhook", **P)
    with pytest.raises(TypeError, match="does not use c_ground="):
        av.design("absorber", "skyhook", c_sky=1.0, c_ground=1.0, **P)
    with pytest.raises(TypeError, match="are for the semi-active controls"):
        av.design("absorber", "lqr", c_sky=1.0, **P)
    with pytest.raises(ValueError, match="damper 'c' is not in parallel with actuator 'u'"):
        av.design("absorber", "skyhook", damper="c", c_sky=1.0, **P)
    with pytest.raises(ValueError, match="target 'zn' of actuator 'u' must be one of its ends"):
        av.design("absorber", "skyhook", target="zn", c_sky=1.0, **P)
    with pytest.raises(ValueError, match="must be a damping parameter"):
        av.design("absorber", "clipped_optimal", damper="kd", **P)
