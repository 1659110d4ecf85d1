"""Static sag under gravity, dynamic tyre load, lift-off and travel-limit probabilities."""

import math
from functools import lru_cache

import numpy as np
import pytest
from scipy.stats import norm

import avabsorber as av
from avabsorber.vehicle import limits
from avabsorber.vehicle.design import ClosedLoop
from helpers import TABLE_1, WEIGHTS_ACTIVE, WEIGHTS_PASSIVE, paper_absorber, random_absorbers

g = 9.81
W_ROAD = av.road.iso_intensity("C", 20.0)
EXTRA = dict(b=20.0, mw=22.0, kw=8.0e4, cw=300.0, mh=80.0, ks=8.0e4, cs=1.5e3)


def _params(model, base=None):
    base = dict(paper_absorber() if base is None else base, **EXTRA)
    return {k: base[k] for k in av.load_model(model).parameters}


def test_quarter_car_sag_matches_the_closed_form():
    p = _params("conventional")
    se = limits.static_equilibrium("conventional", **p)
    ms, mn, k, kp = p["ms"], p["mn"], p["k"], p["kp"]
    np.testing.assert_allclose(se.state, [-ms * g / k, 0, -(ms + mn) * g / kp, 0], rtol=1e-12)
    assert se.displacement["zs"] == pytest.approx(-ms * g / k - (ms + mn) * g / kp, rel=1e-12)
    assert se.deflections["tyre_deflection"] == pytest.approx(-(ms + mn) * g / kp, rel=1e-12)


def test_absorber_sag_matches_the_closed_form():
    p = _params("absorber")
    se = limits.static_equilibrium("absorber", **p)
    ms, mn, md = p["ms"], p["mn"], p["md"]
    assert se.deflections["absorber_stroke"] == pytest.approx(-md * g / p["kd"], rel=1e-12)
    assert se.deflections["suspension_stroke"] == pytest.approx(-(ms + md) * g / p["k"], rel=1e-12)
    assert se.deflections["tyre_deflection"] == pytest.approx(-(ms + mn + md) * g / p["kp"], rel=1e-12)


def _stiffness(model, p):
    """K z = F by hand from the layouts: absolute displacements z of the bodies, road at 0."""
    springs = {  # (a, b, stiffness): b None is the road
        "conventional": [("s", "n", "k"), ("n", None, "kp")],
        "inerter_suspension": [("s", "n", "k"), ("n", None, "kp")],
        "series_inerter": [("s", "n", "k"), ("n", None, "kp")],  # the inerter-damper branch carries no static load
        "absorber": [("s", "n", "k"), ("n", None, "kp"), ("d", "s", "kd")],
        "active_suspension": [("s", "n", "k"), ("n", None, "kp")],
        "wheel_absorber": [("s", "n", "k"), ("n", None, "kp"), ("w", "n", "kw")],
        "seat_absorber": [("s", "n", "k"), ("n", None, "kp"), ("d", "s", "kd"), ("h", "s", "ks")],
    }[model]
    masses = {"s": "ms", "n": "mn", "d": "md", "w": "mw", "h": "mh"}
    bodies = sorted({b for a, c, _ in springs for b in (a, c) if b is not None}, key="sndwh".index)
    K = np.zeros((len(bodies), len(bodies)))
    for a, b, name in springs:
        i = bodies.index(a)
        K[i, i] += p[name]
        if b is not None:
            j = bodies.index(b)
            K[j, j] += p[name]
            K[i, j] -= p[name]
            K[j, i] -= p[name]
    F = -g * np.array([p[masses[b]] for b in bodies])
    return tuple("z" + b for b in bodies), np.linalg.solve(K, F)


QUARTER_CARS = [m for m in av.catalogue() if "Iy" not in av.load_model(m).parameters]


@pytest.mark.parametrize("model", QUARTER_CARS)
def test_sag_of_every_body_equals_a_direct_static_solve(model):
    p = _params(model)
    se = limits.static_equilibrium(model, **p)
    bodies, z = _stiffness(model, p)
    assert tuple(se.displacement) == bodies
    np.testing.assert_allclose([se.displacement[b] for b in bodies], z, rtol=1e-11)
    # and it is an equilibrium of x' = A x - g u: A x_s = g on every velocity of a height (the node's too)
    m = av.load_model(model)
    A, _, _ = m.state_space(**p)
    velocity = np.array([d.endswith("'") for d in m.state_definitions])
    residual = A @ se.state
    np.testing.assert_allclose(residual[velocity], g, rtol=1e-11)
    np.testing.assert_allclose(residual[~velocity], 0, atol=1e-15)
    np.testing.assert_allclose(se.state[velocity], 0, atol=1e-12 * np.abs(se.state).max())


def test_a_batch_equals_its_members_and_sag_scales_with_g():
    params = random_absorbers(4, seed=8)
    se = limits.static_equilibrium("absorber", **params)
    for i in range(4):
        one = limits.static_equilibrium("absorber", **{k: v[i] for k, v in params.items()})
        np.testing.assert_allclose(se.state[i], one.state, rtol=1e-12, atol=1e-14 * np.abs(one.state).max())
    moon = limits.static_equilibrium("absorber", g=1.62, **params)
    np.testing.assert_allclose(moon.state, se.state * 1.62 / limits.G, rtol=1e-12, atol=1e-14 * np.abs(se.state).max())


@lru_cache(maxsize=None)
def _designs():
    return (av.passive_design("absorber", **paper_absorber(), **WEIGHTS_PASSIVE),
            av.lqr_design("absorber", **paper_absorber(), **WEIGHTS_ACTIVE))


def test_closed_loop_uses_its_plant_not_the_controller():
    passive, active = _designs()
    model = limits.static_equilibrium("absorber", **paper_absorber())
    for cl in (passive, active):
        np.testing.assert_allclose(limits.static_equilibrium(cl).state, model.state, rtol=1e-12)


def _in_other_units(cl, A):
    """The same design with deflections in um, velocities in mm/s and time in ms: A' = T A T^-1 / 1000.

    g keeps its number (1 mm/s per ms = 1 m/s^2) and x_s' = T x_s.
    """
    T = np.diag([1e6, 1e3] * 3)
    Ti = np.linalg.inv(T)
    return ClosedLoop(cl.model, T @ A @ Ti * 1e-3, T @ cl.B1 * 1e-3, cl.C @ Ti, cl.G, cl.output_weights), T


def test_the_no_equilibrium_verdict_does_not_depend_on_units():
    passive = _designs()[0]
    odd, T = _in_other_units(passive, passive.A)
    expected = T @ limits.static_equilibrium(passive).state
    np.testing.assert_allclose(limits.static_equilibrium(odd).state, expected, rtol=1e-10,
                               atol=1e-14 * np.abs(expected).max())
    free = passive.A.copy()
    free[3, 2] = 0.0  # no tyre spring: the car is held by nothing
    for cl in (ClosedLoop(passive.model, free, passive.B1, passive.C, passive.G, passive.output_weights),
               _in_other_units(passive, free)[0]):
        with pytest.raises(ValueError, match="no static equilibrium.*not held by springs"):
            limits.static_equilibrium(cl)
    soft = ClosedLoop(passive.model, passive.A * 1e-9, passive.B1, passive.C, passive.G, passive.output_weights)
    expected = limits.static_equilibrium(passive).state * 1e9
    np.testing.assert_allclose(limits.static_equilibrium(soft).state, expected, rtol=1e-9,
                               atol=1e-14 * np.abs(expected).max())  # a very soft car sags


def test_tyre_load_ratio_equals_kp_rms_over_the_weight():
    for cl in _designs():
        p = paper_absorber()
        tl = limits.tyre_load(cl, W_ROAD)
        rms = cl.rms(W=W_ROAD)["tyre_deflection"]
        weight = g * (p["ms"] + p["mn"] + p["md"])
        assert tl.ratio == pytest.approx(p["kp"] * rms / weight, rel=1e-12)
        assert tl.lift_off == pytest.approx(norm.sf(1 / tl.ratio), rel=1e-9)
        assert tl.lift_off == pytest.approx(norm.sf(abs(tl.static_deflection), scale=rms), rel=1e-9)
        assert 0 < tl.lift_off < 1e-6  # class C at 20 m/s: the tyre keeps contact


def test_tyre_load_of_a_batch_and_rougher_roads_lift_off_more():
    c = av.damping_from_ratio(np.array([0.1, 0.3, 1.0]), TABLE_1["ms"], TABLE_1["k"])
    cl = av.passive_design("absorber", **paper_absorber(c), **WEIGHTS_PASSIVE)
    tl = limits.tyre_load(cl, W_ROAD)
    assert tl.ratio.shape == (3,)
    for i in range(3):
        one = av.passive_design("absorber", **paper_absorber(c[i]), **WEIGHTS_PASSIVE)
        assert tl.ratio[i] == pytest.approx(limits.tyre_load(one, W_ROAD).ratio, rel=1e-10)
    rough = [limits.tyre_load(cl, W_ROAD * f) for f in (1.0, 16.0, 256.0)]
    np.testing.assert_allclose(rough[1].ratio / rough[0].ratio, 4.0, rtol=1e-9)
    assert np.all(rough[0].lift_off < rough[1].lift_off) and np.all(rough[1].lift_off < rough[2].lift_off)


def test_probabilities_against_scipy_stats():
    rms = np.array([0.01, 0.02, 0.05])
    np.testing.assert_allclose(limits.exceedance_probability(rms, 0.04), 2 * norm.sf(0.04, scale=rms), rtol=1e-12)
    r = np.array([0.05, 0.3, 1.0, 3.0])
    np.testing.assert_allclose(limits.lift_off_probability(r), norm.sf(1 / r), rtol=1e-12)
    assert limits.lift_off_probability(0.0) == 0.0 and limits.exceedance_probability(0.0, 0.1) == 0.0


def test_travel_exceedance_of_a_closed_loop():
    cl = _designs()[1]
    out = limits.travel_exceedance(cl, W_ROAD, {"suspension_stroke": 0.02, "absorber_stroke": 0.05})
    rms = cl.rms(W=W_ROAD)
    assert out["suspension_stroke"] == pytest.approx(2 * norm.sf(0.02, scale=rms["suspension_stroke"]), rel=1e-10)
    assert out["absorber_stroke"] == pytest.approx(2 * norm.sf(0.05, scale=rms["absorber_stroke"]), rel=1e-10)


# --------------------------------------------------------------------------- every model: cars, nodes, shaped roads


def _values(name):
    from helpers import base_values

    return base_values(name)


def _gravity_input(model):
    """-g on every velocity of a height (state unit m/s), nothing on angles and deflections: read from the units."""
    return np.array([-g if unit == "m/s" else 0.0 for unit in model.state_units])


@pytest.mark.parametrize("name", av.catalogue())
def test_every_model_is_at_rest_under_gravity_and_both_routes_agree(name):
    model, p = av.load_model(name), _values(name)
    se = limits.static_equilibrium(name, **p)
    A, B1, _ = model.state_space(**p)
    np.testing.assert_allclose(A @ se.state + _gravity_input(model), 0, atol=1e-9 * g)  # x' = 0 with gravity
    if model.road_cutoff:  # a level road: the shaped road's elevations stay 0
        np.testing.assert_allclose(se.state[-len(model.roads):], 0, atol=1e-15)
    T, E = model.coordinates(**p)
    q = T @ se.state
    assert tuple(se.displacement) == model.coordinate_names
    np.testing.assert_allclose([se.displacement[c] for c in model.coordinate_names], q, rtol=1e-12)
    loop = av.passive_design(name, **p, **weights_of(name)).static_equilibrium()  # T = V A^-1 from the loop
    np.testing.assert_allclose(loop.state, se.state, rtol=1e-10, atol=1e-13 * np.abs(se.state).max())
    for c, value in loop.displacement.items():
        assert value == pytest.approx(float(se.displacement[c]), rel=1e-9, abs=1e-13), c
    # the tyres: the deflections to a road, together carrying every mass
    tyres = limits.tyre_outputs(name, **p)
    assert tyres == tuple(o for o, d in zip(model.outputs, getattr(model.module, "OUTPUT_DEFINITIONS"))
                          if d.split(" - ")[-1].startswith("h"))
    stiff = {t: p["kp"] if "kp" in p else p["kt" + ("f" if model.roads[i][0] == "f" else "r")]
             for i, t in enumerate(tyres)}
    load = sum(-stiff[t] * se.deflections[t] for t in tyres)
    assert load == pytest.approx(g * _total_mass(model, p), rel=1e-10)


def _total_mass(model, p):
    """Every body's mass: one body per mass parameter on a quarter car; per corner on the cars."""
    masses = [v for k, v in p.items() if model.module.PARAMETER_KINDS[model.parameters.index(k)] == "mass"]
    if "Iy" not in p:
        return sum(masses)
    corners = 2 if "Ix" in p else 1  # left and right of each axle on the full car
    return p["ms"] + corners * sum(p.get(k, 0.0) for k in ("mnf", "mnr", "mdf", "mdr"))


def weights_of(name):
    from helpers import weights

    return weights(name, False)


def test_half_car_sag_equals_its_static_stiffness_solve_from_the_published_parameters():
    """K q = F for q = (zs, theta, znf, znr): springs at z - a theta (front) and z + b theta (rear), tyres to
    the road at 0; gravity -m g on each height, no moment about the centre of mass."""
    from avabsorber.vehicle.cars import HALF_CAR as p

    a, b, kf, kr, ktf, ktr = (p[k] for k in ("a", "b", "kf", "kr", "ktf", "ktr"))
    K = np.array([[kf + kr, -a * kf + b * kr, -kf, -kr],
                  [-a * kf + b * kr, a * a * kf + b * b * kr, a * kf, -b * kr],
                  [-kf, a * kf, kf + ktf, 0.0],
                  [-kr, -b * kr, 0.0, kr + ktr]])
    q = np.linalg.solve(K, -g * np.array([p["ms"], 0.0, p["mnf"], p["mnr"]]))
    se = limits.static_equilibrium("half_car", **p)
    np.testing.assert_allclose([se.displacement[c] for c in ("zs", "thetas", "znfront", "znrear")], q, rtol=1e-10)
    assert float(se.deflections["stroke_front"]) == pytest.approx(q[0] - a * q[1] - q[2], rel=1e-10)
    # the axle loads of a beam on two supports: the front tyre carries ms b/(a+b) and its wheel
    assert -ktf * float(se.deflections["tyre_front"]) == pytest.approx(g * (p["ms"] * b / (a + b) + p["mnf"]),
                                                                       rel=1e-10)
    assert -ktr * float(se.deflections["tyre_rear"]) == pytest.approx(g * (p["ms"] * a / (a + b) + p["mnr"]),
                                                                      rel=1e-10)


def test_full_car_corner_loads_and_no_roll_by_symmetry():
    from avabsorber.vehicle.cars import FULL_CAR as p

    se = limits.static_equilibrium("full_car", **p)
    L = p["a"] + p["b"]
    assert abs(float(se.displacement["phis"])) < 1e-12
    for t, share, wheel, kt in (("fl", p["b"], "mnf", "ktf"), ("fr", p["b"], "mnf", "ktf"),
                                ("rl", p["a"], "mnr", "ktr"), ("rr", p["a"], "mnr", "ktr")):
        assert -p[kt] * float(se.deflections["tyre_" + t]) == pytest.approx(
            g * (p["ms"] * share / L / 2 + p[wheel]), rel=1e-10), t


@lru_cache(maxsize=None)
def _half_car_loops():
    from avabsorber.vehicle import delay as dl

    p = dict(_values("half_car_absorbers"), rho0=1.0, rho1=5e4, rho2=5e3, rho3=1e-5)
    return av.lqr_design("half_car_absorbers", **p), dl.wheelbase_design("half_car_absorbers", 15.0, order=2,
                                                                          control="lqr", **p)


def test_tyre_load_of_every_tyre_of_a_half_car_and_of_its_delayed_loop():
    import scipy.linalg as sl

    plain, delayed = _half_car_loops()
    tyres = limits.tyre_outputs(plain)
    assert tyres == ("tyre_front", "tyre_rear") == limits.tyre_outputs(delayed)
    loads = limits.tyre_load(plain, 1e-3, tyre=tyres)
    X = sl.solve_continuous_lyapunov(plain.A, -1e-3 * plain.B1 @ plain.B1.T)
    static = limits.static_equilibrium("half_car_absorbers", **_values("half_car_absorbers"))
    for t in tyres:
        row = plain.C[plain.model.output_index(t)]
        rms = math.sqrt(row @ X @ row)
        assert float(loads[t].ratio) == pytest.approx(rms / abs(float(static.deflections[t])), rel=1e-8)
        assert float(loads[t].lift_off) == pytest.approx(norm.sf(1 / float(loads[t].ratio)), rel=1e-9)
    # a delayed loop: its model's static state, the r.m.s. with the exact delay (its own method)
    np.testing.assert_allclose(limits.static_equilibrium(delayed).state, static.state, rtol=1e-10,
                               atol=1e-14 * np.abs(static.state).max())
    exact = limits.tyre_load(delayed, 1e-3, tyre=tyres)
    for t in tyres:
        assert float(exact[t].ratio) == pytest.approx(float(delayed.tyre_load(1e-3, tyre=t).ratio), rel=1e-12)
        assert float(exact[t].rms_deflection) == pytest.approx(float(delayed.exact_rms(1e-3)[t]), rel=1e-12)
    front = limits.travel_exceedance(delayed, 1e-3, {"stroke_front": 0.02})["stroke_front"]
    assert float(front) == pytest.approx(math.erfc(0.02 / float(delayed.exact_rms(1e-3)["stroke_front"])
                                                   / math.sqrt(2)), rel=1e-9)


def test_closed_loop_tyre_load_defaults_to_every_tyre_of_the_model():
    """One tyre: its TyreLoad; a half car: a dict over both tyres, each equal to naming it."""
    from avabsorber.vehicle import cars

    m = av.load_model("half_car")
    cl = av.passive_design(m, **{k: cars.HALF_CAR[k] for k in m.parameters}, **{w: 1.0 for w in m.weights})
    both = cl.tyre_load(W=1e-4)
    assert set(both) == set(av.limits.tyre_outputs(cl))
    for name, load in both.items():
        assert load.ratio == pytest.approx(float(cl.tyre_load(W=1e-4, tyre=name).ratio), rel=1e-14)


def test_check_travel_warns_where_the_three_sigma_travel_exceeds_the_stops_and_returns_it():
    """The paper's LQR absorber needs ~0.1 m r.m.s. absorber travel on class C at 25 m/s: 3 sigma is far
    beyond an 8 cm stop; its suspension stroke (~1 cm r.m.s.) is well within 8 cm."""
    from helpers import paper_lqr

    loop, W = paper_lqr(), av.road_intensity(("iso", "C"), 25.0)
    rms = av.rms(loop, W)
    with pytest.warns(av.TravelLimitWarning, match=r"absorber_stroke: the 3 sigma travel 0\.3\d* m exceeds the 0\.08 m"):
        peaks = av.check_travel(loop, W, {"absorber_stroke": 0.08, "suspension_stroke": 0.08})
    assert peaks["absorber_stroke"] == pytest.approx(3 * rms["absorber_stroke"], rel=1e-12)
    assert peaks["suspension_stroke"] == pytest.approx(3 * rms["suspension_stroke"], rel=1e-12)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", av.TravelLimitWarning)  # within the stops: no warning
        av.check_travel(loop, W, {"suspension_stroke": 0.08})
        av.check_travel(loop, W, {"absorber_stroke": 0.08}, sigma=0.5)


def test_check_travel_counts_the_designs_of_a_batch_that_exceed():
    loop, W = av.design("absorber", "passive", **paper_absorber(np.array([500.0, 2801.0, 8000.0])), **WEIGHTS_PASSIVE), 1e-3
    travel = 3 * av.rms(loop, W)["suspension_stroke"]
    limit = float(np.sort(travel)[1]) * (1 - 1e-9)  # two of the three exceed it
    with pytest.warns(av.TravelLimitWarning, match="suspension_stroke: .* in 2 of 3 designs"):
        av.check_travel(loop, W, {"suspension_stroke": limit})
