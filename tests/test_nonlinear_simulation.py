"""The nonlinear simulation of closed loops: stops, lift-off, actuator limits and semi-active dampers.

Independent routes: the linear simulation (exact discretisation) where no element engages; SciPy's
``solve_ivp`` (Radau, restarted at every road sample and every switching event) on the quarter car with
an absorber written out by hand in total forces, with gravity explicit and each element's own law
(stops, a tyre that only pushes, a saturated lagging actuator, a semi-active damper's quadrants); the
energy balance of the same hand model (work of the road = energy stored + dissipated); the batch against
its members run alone.
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import avabsorber as av
from avabsorber.apps.paper.compute import absorber_values
from avabsorber.apps.paper.data import WEIGHTS_ACTIVE, reference_parameters
from avabsorber.vehicle.roads import profiles

G = av.limits.G
P = absorber_values(reference_parameters(), reference_parameters()["copt"])
DEFAULTS = av.load_model("absorber").nonlinear.defaults
# A 5 cm x 0.5 m bump at 10 m/s lifts the wheel off; small gaps bring the suspension and absorber stops in.
ROAD = profiles.bump(0.05, 0.5, 10.0, 2e-3, 0.5, start=0.05)
SMALL_ROAD = profiles.bump(0.002, 0.5, 10.0, 2e-3, 0.5, start=0.05)
TIGHT = {"gap_bump": 0.02, "gap_stroke": 0.03}
# the same grid: a pothole (half-cosine edges) and a 5 cm step (a half-cosine rise over 0.2 m) beside the bump
EVENTS = {"bump": ROAD, "pothole": profiles.pothole(0.05, 0.6, 10.0, 2e-3, 0.5, edge=0.2, start=0.05),
          "step": profiles.step(0.05, 10.0, 2e-3, 0.5, length=0.2, start=0.05)}


def _hand_model(p: dict, nl: dict, K=None, semi=False, limited=False):
    """(f, events, n) of the quarter car with absorber in total forces (states as the model's, plus the
    actuator force when it lags); u = -K x, saturated and lagged, or clipped to the damper's quadrants."""
    ms, mn, md, k, c, kp, kd, cd = (p[s] for s in ("ms", "mn", "md", "k", "c", "kp", "kd", "cd"))
    e1s, e3s, e5s = -(ms + md) * G / k, -(ms + mn + md) * G / kp, -md * G / kd  # static deflections
    gb, kb, k3b, gr, kr = nl["gap_bump"], nl["k_bump"], nl["k3_bump"], nl["gap_rebound"], nl["k_rebound"]
    gs, ks, umax, tau = nl["gap_stroke"], nl["k_stroke"], nl["u_max"], nl["tau_u"]
    lag = K is not None and limited and not semi

    def parts(x):
        x1, x2, x3, x4, x5, x6 = x[:6]
        pb, pr, pab, par = -gb - x1, x1 - gr, -gs - x5, x5 - gs
        stop_sn = (kb * pb + k3b * pb ** 3 if pb > 0 else 0.0) - (kr * pr if pr > 0 else 0.0)  # on s
        stop_ds = (ks * pab if pab > 0 else 0.0) - (ks * par if par > 0 else 0.0)  # on d
        tyre = kp * max(-(x3 + e3s), 0.0)
        u_c = 0.0 if K is None else -float(K[0] @ x[:6])
        return pb, pr, pab, par, stop_sn, stop_ds, tyre, u_c

    def force(x, u_c):
        if K is None:
            return 0.0
        if semi:  # the damper's total force -cd v + u within [-c_max v, -c_min v]
            v = x[5] - x[1]
            lo, hi = sorted((-nl["cd_max"] * v, -nl["cd_min"] * v))
            return min(max(-cd * v + u_c, lo), hi) + cd * v
        if lag:
            return x[6]
        return min(max(u_c, -umax), umax) if limited else u_c

    def f(t, x, d):
        x1, x2, x3, x4, x5, x6 = x[:6]
        *_, stop_sn, stop_ds, tyre, u_c = parts(x)
        u = force(x, u_c)
        Fk, Fc, Fkd, Fcd = -k * (x1 + e1s), -c * (x2 - x4), -kd * (x5 + e5s), -cd * (x6 - x2)
        dx = [x2 - x4, (Fk + Fc - Fkd - Fcd + stop_sn - stop_ds - u) / ms - G, x4 - d,
              (-Fk - Fc + tyre - stop_sn) / mn - G, x6 - x2, (Fkd + Fcd + stop_ds + u) / md - G]
        if lag:
            dx.append((min(max(u_c, -umax), umax) - x[6]) / tau)
        return np.array(dx)

    def events(x):
        pb, pr, pab, par, *_, u_c = parts(x)
        g = [pb, pr, x[2] + e3s, pab, par]
        if K is not None and limited and not semi:
            g.append(abs(u_c) - umax)
        # a semi-active damper's clip is continuous in the states: LSODA's error control takes its kinks
        return g

    return f, events, 6 + lag


def _solve_ivp(p, nl, road, K=None, semi=False, limited=False):
    """States on the road's samples by LSODA (a stiff method), restarted at every switching event, never
    stepping over more than one road sample (the road velocity is linear between them); returns
    (x (T, n), [(event, time)])."""
    f, events, n = _hand_model(p, nl, K, semi, limited)
    t, dsamp = road.t, road.velocity[:, 0]
    rhs = lambda s, y: f(s, y, np.interp(s, t, dsamp))  # noqa: E731
    x, a = np.zeros(n), t[0]
    out, log = [x.copy()], []
    while a < t[-1]:
        fns = []
        for i in range(len(events(x))):
            fn = lambda s, y, i=i: events(y)[i]  # noqa: E731
            fn.terminal = True
            fns.append(fn)
        grid = t[(t > a) & (t <= t[-1])]
        sol = solve_ivp(rhs, (a, t[-1]), x, method="LSODA", rtol=1e-11, atol=1e-13, events=fns, t_eval=grid,
                        max_step=road.dt, first_step=road.dt / 100, dense_output=True)
        assert sol.status >= 0, sol.message
        if len(sol.t):  # the samples passed before the event, if any
            out.extend(np.asarray(sol.y).T)
        if sol.status != 1:
            break
        # an event: restart just past it (1e-10 s, on its new side; the step's interpolant there is
        # exact to its square), the samples already passed kept
        i = next(i for i, te in enumerate(sol.t_events) if len(te))
        log.append((i, sol.t_events[i][0]))
        a = sol.t_events[i][0] + 1e-10
        x = sol.sol(a)
    return np.array(out), log


@pytest.fixture(scope="module")
def loops():
    return {"passive": av.design("absorber", "passive", **P),
            "lqr": av.design("absorber", "lqr", **P, **WEIGHTS_ACTIVE),
            "clipped_optimal": av.design("absorber", "clipped_optimal", **P, **WEIGHTS_ACTIVE)}


def _states(run) -> np.ndarray:
    return run.state[..., :6]


@pytest.mark.parametrize("control", ["passive", "lqr"])
def test_no_element_engaged_the_run_is_the_linear_simulation(loops, control):
    loop = loops[control]
    run = loop.simulate_nonlinear(SMALL_ROAD, limits=False, rtol=1e-11, atol=1e-14)  # an ideal actuator
    linear = loop.simulate_profile(SMALL_ROAD)
    assert not any(len(times) for _, times, _ in run.events.values())
    for name, y in linear.outputs.items():
        assert np.max(np.abs(run.outputs[name] - y)) <= 1e-10 * np.max(np.abs(y)), name


def test_lqg_and_shaped_loops_without_events_are_their_linear_simulations():
    # the controller states (an estimator, a weighting filter) run with the plant
    for loop in (av.design("absorber", "lqg", sensors={"sprung_acceleration": 1e-4, "suspension_stroke": 1e-8},
                           W=1e-3, **P, **WEIGHTS_ACTIVE),
                 av.design("absorber", "shaped", **P, **WEIGHTS_ACTIVE)):
        run = loop.simulate_nonlinear(SMALL_ROAD, limits=False, rtol=1e-11, atol=1e-14)
        linear = loop.simulate_profile(SMALL_ROAD)
        for name, y in linear.outputs.items():
            assert np.max(np.abs(run.outputs[name] - y)) <= 1e-9 * np.max(np.abs(y)), (loop.control, name)


def test_bump_pothole_and_step_of_a_passive_design_equal_solve_ivp(loops):
    names = list(EVENTS)
    run = loops["passive"].simulate_nonlinear([EVENTS[n] for n in names], values=TIGHT, rtol=1e-10, atol=1e-13)
    nl = dict(DEFAULTS, **TIGHT)
    for k, name in enumerate(names):
        x, log = _solve_ivp(P, nl, EVENTS[name], None)
        scale = np.max(np.abs(x), axis=0)
        assert np.max(np.abs(run.state[k] - x) / scale) <= 1e-6, name
        for i, element in enumerate(run.elements):  # every located crossing, at solve_ivp's time
            members, times, _ = run.events[element]
            hand = np.array([te for j, te in log if j == i])
            assert np.allclose(np.sort(times[members[:, 0] == k]), hand, atol=1e-6, rtol=0), (name, element)
        assert len(log) > 0 and (run.measures()["lift_offs_kp"][k] >= 1 or name == "step"), name


@pytest.mark.parametrize("case", ["lqr_limited", "clipped_optimal"])
def test_events_with_lift_off_and_stop_contact_equal_solve_ivp(loops, case):
    control = case.split("_limited")[0]
    loop = loops[control]
    nl = dict(DEFAULTS, **TIGHT)
    if case == "lqr_limited":
        nl["u_max"] = 300.0  # well inside the commanded force, so the limit and the lag act
    run = loop.simulate_nonlinear(ROAD, values=TIGHT | ({"u_max": 300.0} if case == "lqr_limited" else {}),
                                  rtol=1e-10, atol=1e-13)
    K = None if control == "passive" else loop.G
    x, log = _solve_ivp(P, nl, ROAD, K, semi=control == "clipped_optimal", limited=case == "lqr_limited")
    ours = run.state
    scale = np.max(np.abs(x[:, :6]), axis=0)
    assert np.max(np.abs(ours - x[:, :6]) / scale) <= 1e-6
    if x.shape[1] > 6:  # the lagging actuator's force
        assert np.max(np.abs(run.force[:, 0] - x[:, 6])) <= 1e-6 * np.max(np.abs(x[:, 6]))
    # the wheel left the road and the stops were touched, in both routes
    m = run.measures()
    assert m["lift_offs_kp"] >= 1 and m["stop_contacts_bump_stop"] + m["stop_contacts_d_stroke_bump"] + \
        m["stop_contacts_d_stroke_rebound"] >= 1
    names = ["bump_stop", "rebound_stop", "kp", "d_stroke_bump", "d_stroke_rebound"]
    for i, name in enumerate(names):
        hand = np.array([te for j, te in log if j == i])
        assert np.allclose(np.sort(run.events[name][1]), hand, atol=1e-6, rtol=0), name
    if case == "lqr_limited":
        assert np.max(np.abs(run.force)) <= 300.0 * (1 + 1e-12)
        assert m["time_at_limit_u"] > 0


def _energy_closure(loop, dt: float) -> tuple:
    """(largest |road work - stored - dissipated| [J], largest |road work| [J], lift-offs) of a passive run
    over a bump sampled every ``dt``, the integrals by the trapezoid on the samples."""
    road = profiles.bump(0.05, 0.5, 10.0, dt, 0.4, start=0.05)
    run = loop.simulate_nonlinear(road, values=TIGHT, rtol=1e-11, atol=1e-13)
    x = run.state
    ms, mn, md, k, c, kp, kd, cd = (P[s] for s in ("ms", "mn", "md", "k", "c", "kp", "kd", "cd"))
    nl = dict(DEFAULTS, **TIGHT)
    e1s, e3s, e5s = -(ms + md) * G / k, -(ms + mn + md) * G / kp, -md * G / kd
    h = road.elevation[:, 0]
    zn = x[:, 2] + h
    zs, zd = x[:, 0] + zn, x[:, 4] + x[:, 0] + zn
    pb = np.maximum(-nl["gap_bump"] - x[:, 0], 0)
    pr = np.maximum(x[:, 0] - nl["gap_rebound"], 0)
    pa = np.maximum(-nl["gap_stroke"] - x[:, 4], 0) + np.maximum(x[:, 4] - nl["gap_stroke"], 0)
    stored = (0.5 * (ms * x[:, 1] ** 2 + mn * x[:, 3] ** 2 + md * x[:, 5] ** 2)
              + 0.5 * k * (x[:, 0] + e1s) ** 2 + 0.5 * kp * np.minimum(x[:, 2] + e3s, 0) ** 2
              + 0.5 * kd * (x[:, 4] + e5s) ** 2
              + 0.5 * nl["k_bump"] * pb ** 2 + 0.25 * nl["k3_bump"] * pb ** 4 + 0.5 * nl["k_rebound"] * pr ** 2
              + 0.5 * nl["k_stroke"] * pa ** 2 + G * (ms * zs + mn * zn + md * zd))
    tyre = run.element_force[:, run.elements.index("kp")]
    trapezoid = lambda y: np.concatenate([[0.0], np.cumsum((y[1:] + y[:-1]) / 2) * road.dt])  # noqa: E731
    road_work = trapezoid(tyre * road.velocity[:, 0])
    dissipated = trapezoid(c * (x[:, 1] - x[:, 3]) ** 2 + cd * (x[:, 5] - x[:, 1]) ** 2)
    gap = np.max(np.abs(road_work - (stored - stored[0]) - dissipated))
    return gap, np.max(np.abs(road_work)), run.measures()["lift_offs_kp"]


def test_energy_balance_of_a_passive_run_closes(loops):
    # work of the road = stored energy (kinetic, springs, stops, gravity) + dissipated; what is left is
    # the trapezoid's error on the samples (the run is exact to 1e-11): second order, so halving dt
    # divides it by about 4
    fine, work, lift_offs = _energy_closure(loops["passive"], 2.5e-4)
    coarse, _, _ = _energy_closure(loops["passive"], 5e-4)
    assert lift_offs >= 1
    assert fine <= 2e-4 * work and coarse / fine >= 3.0


def test_a_semi_active_damper_never_adds_energy(loops):
    run = loops["clipped_optimal"].simulate_nonlinear(ROAD)
    v = run.actuator_velocity[..., 0]
    total = -P["cd"] * v + run.force[..., 0]  # the damper's total force on the absorber mass
    scale = np.max(np.abs(total * v))
    assert np.all(total * v <= 1e-12 * scale)
    assert np.all(np.abs(total) <= DEFAULTS["cd_max"] * np.abs(v) * (1 + 1e-12) + 1e-9)
    assert np.all(np.abs(total) >= DEFAULTS["cd_min"] * np.abs(v) * (1 - 1e-12) - 1e-9)
    assert run.measures()["time_at_limit_u"] > 0  # the LQR asks for forces the damper cannot give


def test_a_batch_equals_its_members_run_alone():
    p = dict(P, cd=P["cd"] * np.array([0.7, 1.0, 1.4]))
    loop = av.design("absorber", "lqr", **p, **WEIGHTS_ACTIVE)
    both = loop.simulate_nonlinear([ROAD, SMALL_ROAD], values=TIGHT)
    assert both.state.shape[:2] == (3, 2)
    for i in range(3):
        one = av.design("absorber", "lqr", **dict(P, cd=p["cd"][i]), **WEIGHTS_ACTIVE).simulate_nonlinear(
            SMALL_ROAD, values=TIGHT)
        assert np.allclose(both.state[i, 1], one.state, rtol=0, atol=1e-12 * np.max(np.abs(one.state)))
        assert np.array_equal(both.measures()["lift_offs_kp"][i, 1], one.measures()["lift_offs_kp"])


def test_elements_left_out_are_the_linear_plant(loops):
    loop = loops["passive"]
    run = loop.simulate_nonlinear(ROAD, elements=False, rtol=1e-11, atol=1e-14)
    linear = loop.simulate_profile(ROAD)
    y = linear.outputs["tyre_deflection"]
    assert np.max(np.abs(run.outputs["tyre_deflection"] - y)) <= 1e-10 * np.max(np.abs(y))
    only = loop.simulate_nonlinear(ROAD, elements=("kp",))
    assert only.elements == ("kp",) and only.measures()["lift_offs_kp"] >= 1


@pytest.mark.parametrize("kwargs, error, match", [
    ({"values": {"gap_bumpp": 0.1}}, KeyError, "no nonlinear parameter 'gap_bumpp'"),
    ({"values": {"gap_bump": np.inf}}, ValueError, r"values\['gap_bump'\] must be finite"),
    ({"values": {"gap_bump": [0.1, 0.2]}}, ValueError, "does not broadcast"),
    ({"values": [("gap_bump", 0.1)]}, TypeError, "values must be a mapping"),
    ({"elements": ("tyre",)}, ValueError, "no nonlinear element 'tyre'"),
    ({"limits": "no"}, TypeError, "limits must be True"),
])
def test_bad_options_are_refused_by_name(loops, kwargs, error, match):
    with pytest.raises(error, match=match):
        loops["passive"].simulate_nonlinear(ROAD, **kwargs)


def test_bad_roads_are_refused(loops):
    with pytest.raises(TypeError, match="road must be a RoadInput"):
        loops["passive"].simulate_nonlinear(np.zeros(10))
    other = profiles.bump(0.05, 0.5, 10.0, 1e-3, 0.5)
    with pytest.raises(ValueError, match="share their time grid"):
        loops["passive"].simulate_nonlinear([ROAD, other])


def test_stop_gaps_are_the_layouts_and_limit_the_travel_checks(loops):
    gaps = av.limits.stop_gaps("absorber")
    assert gaps == {"suspension_stroke": min(DEFAULTS["gap_bump"], DEFAULTS["gap_rebound"]),
                    "absorber_stroke": DEFAULTS["gap_stroke"]}
    assert av.limits.stop_gaps("absorber", gap_stroke=0.05)["absorber_stroke"] == 0.05
    W = av.road.iso_intensity("C", 25.0)
    with pytest.warns(av.TravelLimitWarning, match="absorber_stroke: the 3 sigma travel"):
        peaks = loops["lqr"].check_travel(W)
    rms = loops["lqr"].rms(W)["absorber_stroke"]
    assert np.isclose(peaks["absorber_stroke"], 3 * rms)
    p = loops["lqr"].travel_exceedance(W)["absorber_stroke"]
    assert np.isclose(p, av.exceedance_probability(rms, gaps["absorber_stroke"]))


def test_a_half_car_on_two_independent_tracks_is_its_linear_simulation():
    from avabsorber.vehicle import cars

    half = dict(cars.HALF_CAR, **cars.ABSORBERS)
    loop = av.design("half_car_absorbers", "passive", **half)
    road = profiles.bump(0.001, 0.5, 14.0, 2e-3, 0.3, start=0.02, wheelbase=half["a"] + half["b"])
    run, linear = loop.simulate_nonlinear(road, rtol=1e-10, atol=1e-13), loop.simulate_profile(road)
    for name, y in linear.outputs.items():
        assert np.max(np.abs(run.outputs[name] - y)) <= 1e-8 * max(np.max(np.abs(y)), 1e-300), name


def test_no_lag_and_refusals_of_speed_range_and_start(loops):
    small = SMALL_ROAD
    lqr = loops["lqr"]
    # a time constant of 0 is no lag: with the force limit far away the run is the linear one
    run = lqr.simulate_nonlinear(small, values={"tau_u": 0.0}, rtol=1e-11, atol=1e-14)
    y = lqr.simulate_profile(small).outputs["sprung_acceleration"]
    assert np.max(np.abs(run.outputs["sprung_acceleration"] - y)) <= 1e-9 * np.max(np.abs(y))
    with pytest.raises(ValueError, match="time constant must be nonnegative"):
        lqr.simulate_nonlinear(small, values={"tau_u": -1.0})
    with pytest.raises(ValueError, match="needs 0 <= cd_min <= cd_max"):
        loops["clipped_optimal"].simulate_nonlinear(small, values={"cd_min": 300.0, "cd_max": 20.0})
    with pytest.raises(ValueError, match="x0 must give the loop's 6 states"):
        lqr.simulate_nonlinear(small, x0=np.zeros(7))
    from avabsorber.vehicle import cars

    half = dict(cars.HALF_CAR, **cars.ABSORBERS)
    delayed = av.design("half_car_absorbers", "passive", speed=14.0, **half)
    faster = profiles.bump(0.01, 0.5, 28.0, 2e-3, 0.3)
    for simulate in (delayed.simulate_nonlinear, delayed.simulate_profile):
        with pytest.raises(ValueError, match="wheelbase delays are for 14 m/s"):
            simulate(faster)
    with pytest.raises(KeyError, match="no nonlinear parameter 'gap_nope'"):
        av.limits.stop_gaps("absorber", gap_nope=0.1)
