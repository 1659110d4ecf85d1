"""python-control and SciPy export: names, frequency response and H2 norm after the round trip."""

import math
from functools import lru_cache

import numpy as np
import pytest

import avabsorber as av
from avabsorber.vehicle import interop, iso2631
from helpers import TABLE_1, paper_absorber

control = pytest.importorskip("control")

OMEGA = np.logspace(-1, 2.5, 60)
W_ROAD = av.road.iso_intensity("C", 20.0)


def _params(model):
    """Paper-like parameters for any catalogue model (the cars' from the derivation's recorded data)."""
    from helpers import base_values

    return base_values(model)


def _weights(model):
    m = av.load_model(model)
    return {k: v for k, v in dict(rho0=1.0, rho1=5.0e4, rho2=5.0e3, rho3=1.0e-5).items() if k in m.weights}


@lru_cache(maxsize=None)
def _design(model, active):
    make = av.lqr_design if active else av.passive_design
    return make(model, **_params(model), **_weights(model))


CASES = [(m, a) for m in av.catalogue() for a in (False, True) if a is False or av.load_model(m).m > 0]


@pytest.mark.parametrize(("model", "active"), CASES)
def test_round_trip_keeps_frequency_response_and_h2_norm(model, active):
    cl = _design(model, active)
    sys = interop.to_control(cl)
    assert list(sys.state_labels) == list(cl.model.states)
    assert list(sys.input_labels) == list(cl.model.disturbances)
    assert list(sys.output_labels) == list(cl.outputs)
    H = av.frequency_response(cl.A, cl.B1, cl.C, omega=OMEGA)
    Hc = np.moveaxis(sys(1j * OMEGA), -1, 0)  # python-control evaluates at s = j omega, frequency last
    np.testing.assert_allclose(Hc, H, rtol=1e-9, atol=1e-12 * np.abs(H).max())
    # H2: J = W || diag(sqrt w) G ||_2^2 (unit intensity); python-control's norm against ClosedLoop.J
    w = np.sqrt(cl.output_weights)
    weighted = control.ss(sys.A, sys.B, w[:, None] * sys.C, sys.D)
    assert control.norm(weighted, 2) ** 2 * W_ROAD == pytest.approx(float(cl.J(W=W_ROAD)), rel=1e-7)
    # SciPy: the same matrices, and J from SciPy's Lyapunov solver on them
    from scipy.linalg import solve_continuous_lyapunov

    ss = interop.to_scipy(cl)
    for M, N in zip((ss.A, ss.B, ss.C, ss.D), (cl.A, cl.B1, cl.C, np.zeros((len(cl.outputs), cl.B1.shape[-1])))):
        np.testing.assert_array_equal(M, N)
    X = solve_continuous_lyapunov(ss.A, -W_ROAD * ss.B @ ss.B.T)
    J = np.einsum("i,ij,jk,ik->", cl.output_weights, ss.C, X, ss.C)
    assert J == pytest.approx(float(cl.J(W=W_ROAD)), rel=1e-7)


@pytest.mark.parametrize("model", av.catalogue())
def test_open_loop_model_exports_road_and_control_inputs(model):
    m = av.load_model(model)
    sys = interop.to_control(model, **_params(model))
    assert list(sys.input_labels) == list(m.disturbances) + list(m.controls)
    A, B1, B2 = m.state_space(**_params(model))
    C, D = m.output_matrices(**_params(model))
    B = np.concatenate([B1, B2], axis=-1)
    Dfull = np.concatenate([np.zeros((C.shape[0], B1.shape[1])), D], axis=-1)
    H = av.frequency_response(A, B, C, Dfull, omega=OMEGA)
    np.testing.assert_allclose(np.moveaxis(sys(1j * OMEGA), -1, 0), H, rtol=1e-9, atol=1e-12 * np.abs(H).max())
    if m.m:  # the actuator's direct feedthrough to the acceleration is kept
        assert np.any(sys.D[:, len(m.disturbances):] != 0)


def test_a_batch_needs_a_member_or_all():
    c = av.damping_from_ratio(np.array([0.2, 0.5, 0.9]), TABLE_1["ms"], TABLE_1["k"])
    cl = av.passive_design("absorber", **paper_absorber(c), rho1=5e4, rho2=5e3, rho3=0.0)
    with pytest.raises(ValueError, match=r"batch of shape \(3,\).*member="):
        interop.to_control(cl)
    systems = interop.to_control(cl, member="all")
    assert len(systems) == 3
    one = interop.to_scipy(cl, member=1)
    np.testing.assert_array_equal(one.A, cl.A[1])
    np.testing.assert_array_equal(systems[2].A, cl.A[2])
    J = cl.J(W=W_ROAD)
    for i, s in enumerate(systems):
        scaled = control.ss(s.A, s.B, np.sqrt(cl.output_weights[i])[:, None] * s.C, s.D)
        assert control.norm(scaled, 2) ** 2 * W_ROAD == pytest.approx(float(J[i]), rel=1e-7)


def test_weighted_and_shaped_designs_export_with_their_names():
    cl = _design("absorber", True)
    ws = iso2631.weight_output(cl, "sprung_acceleration", "Wk")
    sys = interop.to_control(ws)
    assert list(sys.output_labels)[-1] == "sprung_acceleration_Wk"
    assert list(sys.state_labels)[-1] == "Wk_8"
    a_w = float(iso2631.weighted_rms(cl, W_ROAD))
    assert control.norm(sys[len(ws.outputs) - 1, 0], 2) * np.sqrt(W_ROAD) == pytest.approx(a_w, rel=1e-7)
    sd = iso2631.frequency_shaped_lqr("absorber", **paper_absorber(), rho1=5e4, rho2=5e3, rho3=1e-5)
    shaped = interop.to_control(sd)
    assert shaped.nstates == 14 and list(shaped.input_labels) == ["d"]


def test_a_failed_member_is_refused_by_name():
    from helpers import failed_lqr_pair

    cl = failed_lqr_pair()
    assert not cl.outcome.ok
    with pytest.raises(ValueError, match=r"member \(1,\) of the design failed"):
        interop.to_control(cl, member=1)
    assert interop.to_control(cl, member=0).nstates == 6


def test_missing_python_control_is_a_clear_error(monkeypatch):
    import builtins

    real = builtins.__import__

    def no_control(name, *args, **kwargs):
        if name == "control":
            raise ImportError("No module named 'control'")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_control)
    with pytest.raises(ImportError, match="python-control.*pip install control"):
        interop.to_control(_design("conventional", False))
    assert interop.to_scipy(_design("conventional", False)).A.shape == (4, 4)  # SciPy still works


# --------------------------------------------------------------------------- every model: ISO 2631 a_w, delayed loops


def _accelerations(model):
    """(output, weighting): every acceleration with Wk, every angular one with We (ISO 2631-1 rotational)."""
    pick = {"m/s^2": "Wk", "rad/s^2": "We"}
    return [(o, pick[u]) for o, u in zip(model.outputs, model.output_units) if u in pick]


@pytest.mark.parametrize(("model", "active"), CASES)
def test_weighted_rms_of_every_acceleration_equals_python_controls_h2_of_the_filter_in_series(model, active):
    cl = _design(model, active)
    sys = interop.to_control(cl)
    for output, weighting in _accelerations(cl.model):
        filt = control.ss(*iso2631.weighting_filter(weighting))
        series = control.series(sys[cl.model.output_index(output), :], filt)  # filter after the output
        expected = math.sqrt(W_ROAD) * control.norm(series, 2)  # unit intensity on every road
        assert float(cl.weighted_rms(W_ROAD, output, weighting)) == pytest.approx(expected, rel=1e-7), output


@lru_cache(maxsize=None)
def _delayed():
    from avabsorber.vehicle import delay as dl
    from helpers import base_values

    return dl.wheelbase_design("half_car_absorbers", 15.0, order=2, control="lqr", **base_values("half_car_absorbers"),
                               rho0=1.0, rho1=5e4, rho2=5e3, rho3=1e-5)


def test_a_delayed_loop_exports_every_road_contact_by_name_exactly():
    """The export holds the plant's states and one input per road contact (a state space cannot hold the
    delay); tying its columns by e^(-jw tau) gives the loop's exact response to its track."""
    loop = _delayed()
    n = loop.model.n
    for sys in (interop.to_control(loop), loop.to_control()):
        assert list(sys.state_labels) == list(loop.model.states)
        assert list(sys.input_labels) == ["dfront", "drear"] and list(sys.output_labels) == list(loop.outputs)
    assert loop.A.shape[-1] == n
    sys = interop.to_control(loop)
    tie = np.stack([np.exp(-1j * OMEGA * t) for t in np.atleast_1d(loop.tracks.delay)], axis=-1)[:, :, None]
    H = np.moveaxis(sys(1j * OMEGA), -1, 0) @ tie
    np.testing.assert_allclose(H, loop.frequency_response(OMEGA), rtol=1e-9, atol=1e-12 * np.abs(H).max())
    # the weighted loop names the same states, then the filter's, and the contacts
    ws = iso2631.weight_output(loop, "heave_acceleration", "Wk")
    assert ws.state_names == tuple(loop.model.states) + tuple(f"Wk_{i}" for i in range(1, 9))
    assert ws.road_names == ("dfront", "drear") and ws.A.shape[-1] == len(ws.state_names)
    wsys = interop.to_control(ws)
    assert list(wsys.state_labels) == list(ws.state_names)


def test_an_lqg_loop_exports_with_its_estimation_errors_named():
    """The LQG loop's state is (x, e = x - x_hat): both halves are named, and the export keeps the response."""

    p = dict(ms=454.5, mn=45.45, md=22.725, k=27625.0, c=2801.0, kp=221000.0, kd=1272.3, cd=95.2)
    lqg = av.lqg_design("absorber", {"sprung_acceleration": 1e-6, "suspension_stroke": 1e-10}, 1e-4, **p,
                        rho1=5e4, rho2=5e3, rho3=1e-5)
    sys = av.to_control(lqg.closed_loop)
    model = av.load_model("absorber")
    assert list(sys.state_labels) == list(model.states) + [f"e_{s}" for s in model.states]
    w = np.array([3.0, 30.0])
    H = av.frequency_response(lqg.closed_loop.A, lqg.closed_loop.B1, lqg.closed_loop.C, omega=w)[..., 0]
    np.testing.assert_allclose(np.asarray(sys(1j * w))[:, 0, :].T, H, rtol=1e-10)
