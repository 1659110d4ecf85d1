"""Every design kind x every measure of the one ClosedLoop type, each checked against an independent route.

Designs: every entry of ``CONTROLS`` on the quarter car with the absorber (one road) and on the half car
with absorbers, its front and rear contacts tied by the wheelbase delay (speed chosen so the delay is a
whole number of simulation steps).  Independent routes: SciPy's Lyapunov solver on the loop's matrices
(no delay), quadrature over frequency of C (jw - A)^-1 B1 e^(-jw tau) written here (delay), the ISO
weighting's defining magnitude, python-control and scipy.signal.dlsim / lsim with the road shifted here.
"""

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.signal as sig

import avabsorber as av
from avabsorber.vehicle import cars
from avabsorber.vehicle.closed_loop import CONTROLS, GRADIENTS, MEASURES

P = dict(ms=454.5, mn=45.45, md=22.725, k=27625.0, c=2801.0, kp=221000.0, kd=1272.3, cd=95.2,
         rho1=5e4, rho2=5e3, rho3=1e-5)
HALF = dict(cars.HALF_CAR, **cars.ABSORBERS, rho0=1e3, rho1=5e4, rho2=5e3, rho3=1e-5)
DT = 2e-3
SPEED = (HALF["a"] + HALF["b"]) / (100 * DT)  # the rear contact sees the front road 100 steps later
W = 1e-4

SENSORS_Q = {"sprung_acceleration": 1e-6, "suspension_stroke": 1e-10}
SENSORS_H = {"heave_acceleration": 1e-6, "stroke_front": 1e-10, "stroke_rear": 1e-10}
# the semi-active laws' gains [N s/m] (on every actuator of the model, each beside its parallel damper)
LAWS = {"skyhook": dict(c_sky=300.0), "groundhook": dict(c_ground=300.0),
        "hybrid": dict(c_sky=300.0, c_ground=200.0, alpha=0.6), "clipped_optimal": {}}


def _options(case: str, control: str) -> tuple:
    """(model, values, options) of a case's design: its road, Pade order and sensors."""
    sensors = {"sensors": SENSORS_Q if case == "quarter" else SENSORS_H} if control == "lqg" else {}
    sensors.update(LAWS.get(control, {}))
    if case == "quarter":
        return "absorber", P, sensors
    order = 4 if control in ("preview", "lqg") else None
    return "half_car_absorbers", HALF, dict(speed=SPEED, order=order, **sensors)


def _design(case: str, control: str, **change):
    if case == "quarter" and control == "preview":
        return None  # one road contact: nothing to preview
    model, values, options = _options(case, control)
    extra = {"W": W} if control == "lqg" else {}  # the filter is designed for the road's W
    return av.design(model, control, **options, **extra, **(values | change))


CASES = [(case, control) for case in ("quarter", "half") for control in CONTROLS
         if not (case == "quarter" and control == "preview")]


@pytest.fixture(scope="module")
def loops():
    return {key: _design(*key) for key in CASES}


def _exact_variance(loop, rows):
    """diag(C X C^T) by quadrature over frequency, with e^(-jw tau) written out and the sensor noise added."""
    # fine enough for the wheelbase delay's ripple (period 2 pi / tau = 31 rad/s) and the wheel-hop modes
    w = np.unique(np.concatenate([np.linspace(0, 150, 6001), np.logspace(np.log10(150), 6, 3001)]))
    A, B1, C = (np.asarray(M) for M in (loop.A, loop.B1, loop.C[rows]))
    n = A.shape[0]
    track = np.array(loop.tracks.track)
    tau = np.asarray(loop.tracks.delay)
    q = loop.tracks.q
    total = np.zeros(len(rows))
    H = np.linalg.solve(1j * w[:, None, None] * np.eye(n) - A, np.broadcast_to(B1, (w.size,) + B1.shape))
    H = C @ H  # (F, p, r)
    E = np.zeros((w.size, B1.shape[1], q), dtype=complex)
    E[:, np.arange(B1.shape[1]), track] = np.exp(-1j * w[:, None] * tau)
    Hq = H @ E
    S = np.einsum("fpk,fpk->fp", Hq, Hq.conj()).real * W
    if loop.B_noise is not None:
        Hn = C @ np.linalg.solve(1j * w[:, None, None] * np.eye(n) - A,
                                 np.broadcast_to(loop.B_noise, (w.size,) + loop.B_noise.shape))
        S += np.einsum("fpk,kl,fpl->fp", Hn, loop.V_noise, Hn.conj()).real
    # two-sided: (1/2 pi) int_-inf^inf = (1/pi) int_0^inf
    return np.trapezoid(S, w, axis=0) / np.pi


@pytest.mark.parametrize("key", CASES, ids=lambda k: "-".join(k))
def test_rms_and_J_of_every_design_match_an_independent_covariance(loops, key):
    loop = loops[key]
    assert isinstance(loop, av.ClosedLoop) and loop.control == key[1]
    rms = av.rms(loop, W)
    names = list(loop.outputs)
    if not loop.delayed:
        Bn = np.zeros((loop.A.shape[0], 0)) if loop.B_noise is None else loop.B_noise
        Vn = np.zeros((0, 0)) if loop.B_noise is None else loop.V_noise
        B1 = loop.B1 @ loop.tracks.combination()
        X = sla.solve_continuous_lyapunov(loop.A, -(W * B1 @ B1.T + Bn @ Vn @ Bn.T))
        var = np.diag(loop.C @ X @ loop.C.T)
        np.testing.assert_allclose(av.state_covariance(loop, W), X, rtol=1e-8, atol=1e-12 * np.abs(X).max())
        np.testing.assert_allclose([rms[n] ** 2 for n in names], var, rtol=1e-8, atol=1e-14)
        np.testing.assert_allclose(av.J(loop, W), loop.output_weights @ var, rtol=1e-8)
    else:
        rows = [loop.output_index(n) for n in ("heave_acceleration", "stroke_front", "tyre_rear")]
        var = _exact_variance(loop, rows)
        np.testing.assert_allclose([rms[names[i]] ** 2 for i in rows], var, rtol=2e-3)
        Y = av.output_covariance(loop, W)
        np.testing.assert_allclose(av.J(loop, W), loop.output_weights @ np.diag(Y), rtol=1e-12)


@pytest.mark.parametrize("key", CASES, ids=lambda k: "-".join(k))
def test_weighted_rms_of_every_design_matches_quadrature_of_the_weighting(loops, key):
    loop = loops[key]
    acc = "sprung_acceleration" if key[0] == "quarter" else "heave_acceleration"
    a_w = av.weighted_rms(loop, W, acc, "Wk")
    row = loop.output_index(acc)
    f = np.unique(np.concatenate([np.linspace(0, 25, 5001), np.logspace(np.log10(25), 3, 1001)]))
    w = 2 * np.pi * f
    n = loop.A.shape[0]
    H = loop.C[row] @ np.linalg.solve(1j * w[:, None, None] * np.eye(n) - loop.A,
                                      np.broadcast_to(loop.B1, (w.size,) + loop.B1.shape))
    E = np.zeros((w.size, loop.B1.shape[1], loop.tracks.q), dtype=complex)
    E[:, np.arange(loop.B1.shape[1]), list(loop.tracks.track)] = np.exp(-1j * w[:, None] * loop.tracks.delay)
    S = W * np.sum(np.abs(np.einsum("fr,frq->fq", H, E)) ** 2, axis=-1)
    if loop.B_noise is not None:
        Hn = loop.C[row] @ np.linalg.solve(1j * w[:, None, None] * np.eye(n) - loop.A,
                                           np.broadcast_to(loop.B_noise, (w.size,) + loop.B_noise.shape))
        S += np.einsum("fk,kl,fl->f", Hn, loop.V_noise, Hn.conj()).real
    S *= np.abs(av.weighting_response("Wk", f)) ** 2
    np.testing.assert_allclose(a_w ** 2, np.trapezoid(S, w) / np.pi, rtol=3e-3)


@pytest.mark.parametrize("key", CASES, ids=lambda k: "-".join(k))
def test_frequency_response_of_every_design_has_the_exact_delay(loops, key):
    loop = loops[key]
    omega = np.array([0.3, 7.0, 60.0])
    H = av.frequency_response(loop, omega=omega)
    n = loop.A.shape[0]
    direct = loop.C @ np.linalg.solve(1j * omega[:, None, None] * np.eye(n) - loop.A,
                                      np.broadcast_to(loop.B1, (3,) + loop.B1.shape))
    E = np.zeros((3, loop.B1.shape[1], loop.tracks.q), dtype=complex)
    E[:, np.arange(loop.B1.shape[1]), list(loop.tracks.track)] = np.exp(-1j * omega[:, None] * loop.tracks.delay)
    np.testing.assert_allclose(H, direct @ E, rtol=1e-10, atol=1e-14)
    if not loop.delayed:  # python-control on the exported system
        control = pytest.importorskip("control")
        sys = av.to_control(loop)
        fr = control.frequency_response(sys, omega)
        resp = np.moveaxis(np.asarray(fr.fresp), -1, 0)  # (F, p, inputs)
        np.testing.assert_allclose(resp[..., :loop.B1.shape[1]], H, rtol=1e-8, atol=1e-12)


@pytest.mark.parametrize("key", CASES, ids=lambda k: "-".join(k))
def test_export_names_every_state_input_and_output(loops, key):
    loop = loops[key]
    ss = av.to_scipy(loop)
    B = loop.B1 if loop.B_noise is None else np.hstack([loop.B1, loop.B_noise])
    np.testing.assert_array_equal(ss.A, loop.A)
    np.testing.assert_array_equal(ss.B, B)
    names = av.interop.signal_names(loop)
    assert len(names["states"]) == loop.A.shape[0] and len(names["inputs"]) == B.shape[1]
    assert names["outputs"] == loop.outputs


@pytest.mark.parametrize("key", CASES, ids=lambda k: "-".join(k))
def test_tyre_load_travel_and_static_equilibrium_of_every_design(loops, key):
    loop = loops[key]
    model_values = P if key[0] == "quarter" else HALF
    plant = av.load_model(loop.model)
    params, _ = plant.split_values(model_values)
    own = av.static_equilibrium(plant, **params)
    static = av.static_equilibrium(loop)
    for name, value in own.deflections.items():
        np.testing.assert_allclose(static.deflections[name], value, rtol=1e-12)
    loads = av.tyre_load(loop, W)
    loads = loads if isinstance(loads, dict) else {"tyre_deflection": loads}
    rms = av.rms(loop, W)
    for tyre, load in loads.items():
        np.testing.assert_allclose(load.rms_deflection, rms[tyre], rtol=1e-12)
        np.testing.assert_allclose(load.ratio, rms[tyre] / abs(own.deflections[tyre]), rtol=1e-12)
    travel = "suspension_stroke" if key[0] == "quarter" else "stroke_front"
    p = av.travel_exceedance(loop, W, {travel: 0.01})[travel]
    from scipy.stats import norm

    np.testing.assert_allclose(p, 2 * norm.sf(0.01 / rms[travel]), rtol=1e-10)
    with pytest.warns(av.TravelLimitWarning, match=travel):  # a stop gap below 3 sigma warns on every design
        peak = av.check_travel(loop, W, {travel: 2.9 * rms[travel]})[travel]
    np.testing.assert_allclose(peak, 3 * rms[travel], rtol=1e-12)


@pytest.mark.parametrize("key", CASES, ids=lambda k: "-".join(k))
def test_road_simulation_of_every_design_is_the_shifted_road_through_dlsim(loops, key):
    """The outputs are the exact discretisation of the loop fed each track shifted by its delay (whole steps
    here) and the sensor noises: dlsim of the zero-order hold of every input column, from the sampled road's
    start (max delay + dt before t = 0 on delayed roads)."""
    from avabsorber.vehicle.road import IntensityMatrix, white_noise

    loop = loops[key]
    steps, names = 400, list(loop.outputs[:2])
    sim = av.simulate_road(loop, W, DT, steps, outputs=names, rng=7)
    if loop.B_noise is None and not loop.delayed:
        d = np.asarray(sim.d)[:, 0, :]  # every input sample the simulation drew, t >= 0
        pre, B, cols = 0, loop.B1, d @ loop.tracks.combination().T
    else:  # the road before t = 0 and the sensor noises are not returned: draw them again, as the run did
        B, tracks, full = loop._inputs(W)
        pre = int(np.floor(np.max(loop.tracks.delay) / DT + 1e-9)) + 1 if loop.delayed else 0
        d = white_noise(IntensityMatrix(full[None, :, :]), DT, pre + steps, (1, tracks.q), 7)[:, 0, :]
        np.testing.assert_array_equal(d[pre:, :loop.tracks.q], np.asarray(sim.d)[:, 0, :])
        cols = np.zeros((d.shape[0], B.shape[1]))
        for j, (k, tau) in enumerate(zip(tracks.track, np.atleast_1d(tracks.delay))):
            m = int(round(tau / DT))
            cols[m:, j] = d[: d.shape[0] - m, k]
    rows = [loop.output_index(n) for n in names]
    Ad, Bd, Cd, Dd, _ = sig.cont2discrete((loop.A, B, loop.C[rows], np.zeros((2, B.shape[1]))), DT)
    _, y, _ = sig.dlsim((Ad, Bd, Cd, Dd, DT), cols)
    for i, name in enumerate(names):
        ref = y[pre:, i]
        np.testing.assert_allclose(sim.outputs[name][0], ref, rtol=1e-8, atol=1e-10 * np.abs(ref).max())


def _lsim_first_output(loop, bump) -> tuple:
    """(name, samples) of the loop's first output over ``bump`` by scipy's lsim, each column fed the
    track late by its own delay (shifted here, a whole number of steps)."""
    _, d = bump.track(bump.tracks[0])
    t = np.arange(d.size) * DT
    cols = np.zeros((t.size, loop.B1.shape[1]))
    for j, (k, tau) in enumerate(zip(loop.tracks.track, np.atleast_1d(loop.tracks.delay))):
        m = int(round(tau / DT))
        cols[m:, j] = d[: t.size - m]
    name = loop.outputs[0]
    row = loop.output_index(name)
    _, y, _ = sig.lsim((loop.A, loop.B1, loop.C[row:row + 1], np.zeros((1, loop.B1.shape[1]))), cols, t)
    return name, y


@pytest.mark.parametrize("key", CASES, ids=lambda k: "-".join(k))
def test_profile_simulation_of_every_design_matches_lsim_with_the_road_shifted_here(loops, key):
    loop = loops[key]
    bump = av.profiles.bump(0.05, 0.5, SPEED, DT, 1.2)
    assert loop.tracks.q == len(bump.tracks) == 1  # the half car's contacts are one track, the rear one late
    run = av.simulate_profile(loop, bump, hold="foh")
    name, y = _lsim_first_output(loop, bump)
    np.testing.assert_allclose(run.outputs[name], y, rtol=1e-7, atol=1e-9 * np.abs(y).max())


@pytest.mark.parametrize("key", CASES, ids=lambda k: "-".join(k))
def test_nonlinear_simulation_of_every_design_with_its_elements_off_is_lsim(loops, key):
    # every controller's states run with the plant, the rear contact fed the front road late
    loop = loops[key]
    bump = av.profiles.bump(0.05, 0.5, SPEED, DT, 0.24)
    run = av.simulate_nonlinear(loop, bump, elements=False, limits=False, rtol=1e-10, atol=1e-13)
    name, y = _lsim_first_output(loop, bump)
    np.testing.assert_allclose(run.outputs[name], y, rtol=1e-6, atol=1e-7 * np.abs(y).max())


@pytest.mark.parametrize("key", CASES, ids=lambda k: "-".join(k))
def test_gradients_of_every_design_match_central_differences_of_its_measures(key):
    """J_gradient, variance_gradient (one output) and weighted_variance_gradient by a stiffness, a damping and
    a weight (on the half car a lever arm too: it moves the wheelbase delay) along a random log-direction,
    against central differences of J, rms and weighted_rms of design(...) at the same road, order and sensors.
    The delayed preview and LQG gains come from a Pade plant (order 2 here, to keep it cheap): J is not
    stationary in them, so this checks their Riccati sensitivities too."""
    case, control = key
    model, values, options = _options(case, control)
    if options.get("order"):
        options["order"] = 2
    wrt = ["k", "cd", "rho1"] if case == "quarter" else ["a", "kf", "cdr", "rho1"]
    acc, out = ("sprung_acceleration", "tyre_deflection") if case == "quarter" else ("heave_acceleration",
                                                                                       "stroke_front")
    common = dict(W=W, control=control, **options, **values)
    exact = [av.J_gradient(model, wrt, **common), av.variance_gradient(model, wrt, outputs=out, **common),
             av.weighted_variance_gradient(model, wrt, output=acc, **common)]
    u = np.random.default_rng(7).standard_normal(len(wrt))
    h = 1e-5
    extra = {"W": W} if control == "lqg" else {}

    def measures(t):
        loop = av.design(model, control, **options, **extra,
                         **(values | {n: values[n] * np.exp(t * u[k]) for k, n in enumerate(wrt)}))
        Y = np.diag(av.output_covariance(loop, W))
        return np.array([loop.output_weights @ Y, Y[loop.output_index(out)],
                         av.weighted_rms(loop, W, acc, "Wk") ** 2])

    up, down = measures(h), measures(-h)
    scale = np.array([values[n] for n in wrt]) * u
    for (value, gradient), f_up, f_down, what in zip(exact, up, down, ("J", out, "a_w^2")):
        value, gradient = np.ravel(value)[0], np.reshape(gradient, (len(wrt), -1))[:, 0]
        assert value == pytest.approx((f_up + f_down) / 2, rel=1e-8), what  # the same loop, to O(h^2)
        assert gradient @ scale == pytest.approx((f_up - f_down) / (2 * h), rel=1e-6, abs=1e-9 * value), what


# which test above checks each measure on every design
CHECKED = {
    "state_covariance": test_rms_and_J_of_every_design_match_an_independent_covariance,
    "output_covariance": test_rms_and_J_of_every_design_match_an_independent_covariance,
    "rms": test_rms_and_J_of_every_design_match_an_independent_covariance,
    "J": test_rms_and_J_of_every_design_match_an_independent_covariance,
    "weighted_rms": test_weighted_rms_of_every_design_matches_quadrature_of_the_weighting,
    "tyre_load": test_tyre_load_travel_and_static_equilibrium_of_every_design,
    "travel_exceedance": test_tyre_load_travel_and_static_equilibrium_of_every_design,
    "check_travel": test_tyre_load_travel_and_static_equilibrium_of_every_design,
    "static_equilibrium": test_tyre_load_travel_and_static_equilibrium_of_every_design,
    "frequency_response": test_frequency_response_of_every_design_has_the_exact_delay,
    "simulate_road": test_road_simulation_of_every_design_is_the_shifted_road_through_dlsim,
    "simulate_profile": test_profile_simulation_of_every_design_matches_lsim_with_the_road_shifted_here,
    "simulate_nonlinear": test_nonlinear_simulation_of_every_design_with_its_elements_off_is_lsim,
    "to_control": test_frequency_response_of_every_design_has_the_exact_delay,
    "to_scipy": test_export_names_every_state_input_and_output,
}
GRADIENTS_CHECKED = dict.fromkeys(GRADIENTS, test_gradients_of_every_design_match_central_differences_of_its_measures)


def test_every_control_and_every_measure_is_in_the_table():
    # a new design kind must come with its row in this table, a new measure with its check
    assert {c for _, c in CASES} == set(CONTROLS)
    assert set(CHECKED) == set(MEASURES)
    for name in MEASURES:  # each is a public function of the package taking the loop first
        assert callable(getattr(av, name)), name
    # every gradient is checked on every design by its test above, which calls it
    import inspect

    assert set(GRADIENTS_CHECKED) == set(GRADIENTS)
    for name in GRADIENTS:
        assert callable(getattr(av, name)), name
        assert f"av.{name}(" in inspect.getsource(GRADIENTS_CHECKED[name]), name


def test_design_time_weights_give_the_generated_cost_when_they_repeat_the_models():
    base = av.design("absorber", "lqr", **P)
    w = dict(zip(base.model.outputs, base.output_weights))
    again = av.design("absorber", "lqr", weights={k: v for k, v in w.items() if v > 0}, **P)
    np.testing.assert_allclose(again.G, base.G, rtol=1e-9)
    stiffer = av.design("absorber", "lqr", weights={"absorber_stroke": 1e5}, **P)
    assert av.rms(stiffer, W)["absorber_stroke"] < av.rms(base, W)["absorber_stroke"]
    # the numeric Q, N, R of C, D and w against the generated eq. (14)
    m = base.model
    params, weights = m.split_values(P)
    Q, N, R = m.cost(**params, **weights)
    C, D = m.output_matrices(**params)
    wv = m.output_weights(**weights)
    np.testing.assert_allclose(C.T @ np.diag(wv) @ C, Q, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(D.T @ np.diag(wv) @ D, R, rtol=1e-12)


def test_a_passive_design_needs_no_weights_for_rms_and_says_so_for_J():
    values = {k: v for k, v in P.items() if not k.startswith("rho")}
    loop = av.design("absorber", **values)
    assert np.isfinite(av.rms(loop, W)["sprung_acceleration"])
    with pytest.raises(ValueError, match="without the cost weights"):
        av.J(loop, W)


def test_bad_design_requests_are_refused_by_name():
    with pytest.raises(ValueError, match="control must be one of"):
        av.design("absorber", "sky_hook", **P)
    with pytest.raises(TypeError, match="needs order="):
        av.design("half_car_absorbers", "preview", speed=SPEED, **HALF)
    with pytest.raises(TypeError, match="order= is the Pade order"):
        av.design("absorber", "lqr", order=3, **P)
    with pytest.raises(ValueError, match="nothing to preview"):
        av.design("half_car_absorbers", "preview", order=2, **HALF)
    with pytest.raises(TypeError, match="needs sensors="):
        av.design("absorber", "lqg", **P)
    with pytest.raises(KeyError, match="no output 'stroke'"):
        av.design("absorber", "lqr", weights={"stroke": 1.0}, **P)
    with pytest.raises(ValueError, match="must be nonnegative"):
        av.design("absorber", "lqr", weights={"absorber_stroke": -1.0}, **P)


def test_old_names_warn_and_give_the_same_loop():
    with pytest.warns(DeprecationWarning, match="use design"):
        old = av.lqr_design("absorber", **P)
    np.testing.assert_array_equal(old.A, av.design("absorber", "lqr", **P).A)
    lqg = av.design("absorber", "lqg", sensors=SENSORS_Q, W=W, **P)
    with pytest.warns(DeprecationWarning, match="controller.K"):
        assert lqg.K is lqg.controller.K
    with pytest.warns(DeprecationWarning, match="ClosedLoop"):
        assert av.vehicle.LQGDesign is av.ClosedLoop


@pytest.mark.parametrize("key", CASES, ids=lambda k: "-".join(k))
def test_every_loop_pickles_and_copies_to_the_same_measures(loops, key):
    """Loops travel to workers: a pickled loop loads its model again by name and answers the same J."""
    import copy
    import pickle

    loop = loops[key]
    for other in (pickle.loads(pickle.dumps(loop)), copy.deepcopy(loop)):
        assert other.model.name == loop.model.name and other.control == loop.control
        np.testing.assert_allclose(av.J(other, W), av.J(loop, W), rtol=1e-12)
    assert loop == loop and loop != copy.deepcopy(loop)  # identity, as for any mutable-array holder
    hash(loop)


def test_a_batch_with_a_failed_member_answers_nan_there_in_every_measure():
    """errors="nan": an undamped member (c = cd = 0) is NaN in every covariance measure, with one warning each,
    and the other member keeps its value; its static equilibrium is the plant's."""
    from avabsorber.numerics.outcome import BatchMemberWarning

    values = dict(P, c=np.array([P["c"], 0.0]), cd=np.array([P["cd"], 0.0]))
    loop = av.design("absorber", errors="nan", **values)
    one = av.design("absorber", **P)
    with pytest.warns(BatchMemberWarning):
        r = av.rms(loop, W)["sprung_acceleration"]
    assert np.isnan(r[1]) and r[0] == pytest.approx(av.rms(one, W)["sprung_acceleration"], rel=1e-12)
    with pytest.warns(BatchMemberWarning):
        assert np.isnan(av.J(loop, W)[1]) and np.isnan(av.weighted_rms(loop, W)[1])
    with pytest.warns(BatchMemberWarning):
        load = av.tyre_load(loop, W)
    assert np.isnan(load.lift_off[1]) and np.isfinite(load.lift_off[0])
    with pytest.warns(BatchMemberWarning):
        p = av.travel_exceedance(loop, W, {"suspension_stroke": 0.05})["suspension_stroke"]
    assert np.isnan(p[1]) and np.isfinite(p[0])
    own = av.static_equilibrium(one).state  # no damper carries a static load: the same sag
    np.testing.assert_allclose(av.static_equilibrium(loop).state[1], own, rtol=1e-12, atol=1e-12 * np.abs(own).max())


def test_arguments_that_a_control_does_not_use_and_negligible_delays_are_refused():
    with pytest.raises(TypeError, match="output= and weighting= are for control='shaped'"):
        av.design("absorber", "lqr", weighting="Wd", **P)
    with pytest.raises(ValueError, match="does not broadcast with the parameters"):
        av.design("absorber", "lqr", weights={"absorber_stroke": np.ones(3)}, **dict(P, c=np.array([2e3, 3e3])))
    with pytest.raises(ValueError, match="shorter than 1e-4 of the plant's fastest time scale"):
        av.design("half_car_absorbers", "preview", speed=1e9, order=4, **HALF)
