"""Several road inputs with the runtime's functions: intensity matrices, tracks, designs at a speed.

The reference is the half car at dynamic index 1 (two generated quarter cars
side by side, :func:`decoupled_half_car`): its answers are those of the
generated quarter-car models, an independent route; intensities are checked
against SciPy's Lyapunov solver.
"""

from functools import lru_cache

import numpy as np
import pytest
from scipy.linalg import solve_continuous_lyapunov

import avabsorber as av
from avabsorber.vehicle import delay as dl
from avabsorber.vehicle.decoupled import decoupled_half_car
from test_delay import A_CG, B_CG, L, active, half_car_values, passive, quarter
import scipy.linalg as sl
from helpers import two_road_model

PASSIVE_W = dict(rho1=5e4, rho2=5e3)
ACTIVE_W = dict(rho1=5e4, rho2=5e3, rho3=1e-5)


@lru_cache(maxsize=None)
def quarter_J(model, end, weights):
    return av.passive_design(model, **quarter(end), **dict(weights)).J(1.0) if model == "conventional" else \
        av.lqr_design(model, **quarter(end), **dict(weights)).J(1.0)


def test_j_of_two_roads_is_the_sum_of_the_two_generated_quarter_cars_for_independent_roads():
    for closed, model, weights in ((passive(), "conventional", PASSIVE_W), (active(), "active_suspension", ACTIVE_W)):
        W = np.array([0.4, 1.0, 2.5])
        expected = W * (quarter_J(model, "front", tuple(weights.items())) + quarter_J(model, "rear", tuple(weights.items())))
        np.testing.assert_allclose([closed.J(w) for w in W], expected, rtol=1e-9)


def test_a_correlated_intensity_matrix_is_scipys_lyapunov_solution():
    cl = passive()
    M = np.array([[1.0, 0.7], [0.7, 0.6]])
    X = solve_continuous_lyapunov(cl.A, -cl.B1 @ M @ cl.B1.T)
    expected = np.einsum("i,ii->", cl.output_weights, cl.C @ X @ cl.C.T)
    assert cl.J(av.intensity_matrix(M)) == pytest.approx(expected, rel=1e-9)
    # and the exact-delay covariance with zero delay and two tracks is the same thing
    tracks = dl.road_tracks((0, 1), [0.0, 0.0])
    np.testing.assert_allclose(dl.delayed_state_covariance(cl.A, cl.B1, tracks, av.intensity_matrix(M)), X,
                               rtol=1e-9, atol=1e-12 * np.abs(X).max())


def test_sweep_of_the_half_car_is_the_sum_of_the_quarter_car_sweeps():
    c = np.linspace(800.0, 4000.0, 5)
    values = dict(half_car_values(**ACTIVE_W), c_front=c)
    swept = av.sweep(decoupled_half_car("active_suspension"), active=True, W=1.0, **values)
    share = {"front": B_CG, "rear": A_CG}
    qs = {end: av.sweep("active_suspension", active=True, W=1.0, **dict(quarter(end), c=c if end == "front" else quarter(end)["c"]),
                        **ACTIVE_W) for end in share}
    np.testing.assert_allclose(swept.J, qs["front"].J + qs["rear"].J, rtol=1e-9)
    np.testing.assert_allclose(swept.rms["front_sprung_acceleration"], qs["front"].rms["sprung_acceleration"], rtol=1e-9)


def test_model_tracks_reads_the_road_positions():
    model = decoupled_half_car("conventional")
    t = dl.model_tracks(model, np.array([10.0, 25.0]), **half_car_values())
    np.testing.assert_allclose(t.delay, [[0.0, L / 10.0], [0.0, L / 25.0]])
    assert t.track == (0, 0)
    ref = dl.wheelbase(np.array([10.0, 25.0]), L, rear=(False, True))
    np.testing.assert_allclose(t.delay, ref.delay)


@pytest.mark.parametrize("control", ["passive", "lqr", "preview"])
def test_wheelbase_design_is_the_design_with_its_tracks(control):
    """The deprecated wheelbase_design is design(..., speed=V): the same exact loop as with the tracks given."""
    model = decoupled_half_car("active_suspension")
    values = half_car_values(**ACTIVE_W)
    with pytest.warns(DeprecationWarning, match="design"):
        d = dl.wheelbase_design(model, 15.0, order=5, control=control, **values)
    assert isinstance(d, av.ClosedLoop) and d.delayed and d.control == control
    assert d.A.shape[-1] == (8 + 5 if control == "preview" else 8)  # Pade states only in a preview controller
    tracks = dl.wheelbase(15.0, L, rear=(False, True))
    ref = av.design(model, control, tracks=tracks, order=5 if control == "preview" else None, **values)
    np.testing.assert_allclose(d.J(0.5), ref.J(0.5), rtol=1e-12)
    np.testing.assert_allclose(d.rms(0.5)["pitch_acceleration"], ref.rms(0.5)["pitch_acceleration"], rtol=1e-12)


def test_delayed_loop_works_with_the_generic_tools():
    """A delayed loop's (A, B1, C) are its road columns: frequency_response of them tied by e^(-jw tau) is the
    loop's; output_rms of them with the columns as independent roads is not the loop's (the tie matters)."""
    d = av.design(decoupled_half_car("conventional"), tracks=dl.wheelbase(15.0, L, rear=(False, True)),
                  **half_car_values(rho1=5e4, rho2=5e3))
    w = np.array([0.5, 5.0, 20.0])
    H_columns = av.frequency_response(d.A, d.B1, d.C, omega=w)
    H = d.frequency_response(w)
    tie = np.stack([np.ones(3), np.exp(-1j * w * L / 15.0)], axis=-1)[:, :, None]
    np.testing.assert_allclose(H, H_columns @ tie, rtol=1e-12, atol=1e-14 * np.abs(H).max())
    independent = av.output_rms(d.A, d.B1, d.C, W=0.3)
    assert abs(independent[d.output_index("pitch_acceleration")] / d.rms(0.3)["pitch_acceleration"] - 1) > 1e-3
    sim = av.simulate_road(d, 0.3, 1e-3, 20, rng=1)
    assert sim.outputs["pitch_acceleration"].shape == (1, 20)


def test_left_right_tracks_of_four_contacts_reduce_to_one_track_when_identical():
    """Two decoupled half cars side by side (left, right): with identical tracks the covariance of the
    four contacts is that of one track driving all four (roll not excited)."""
    cl = passive()
    A = np.kron(np.eye(2), cl.A)
    B = np.zeros((16, 4))
    B[:8, :2], B[8:, 2:] = cl.B1, cl.B1  # columns: left front, left rear, right front, right rear
    tau = L / 15.0
    four = dl.road_tracks((0, 0, 1, 1), [0.0, tau, 0.0, tau])
    one = dl.road_tracks((0, 0, 0, 0), [0.0, tau, 0.0, tau])
    X2 = dl.delayed_state_covariance(A, B, four, dl.left_right_intensity(0.8, 1.0))
    X1 = dl.delayed_state_covariance(A, B, one, 0.8)
    np.testing.assert_allclose(X2, X1, rtol=1e-9, atol=1e-12 * np.abs(X1).max())
    # independent tracks: left and right states uncorrelated
    X0 = dl.delayed_state_covariance(A, B, four, dl.left_right_intensity(0.8, 0.0))
    np.testing.assert_allclose(X0[:8, 8:], 0.0, atol=1e-12 * np.abs(X0).max())
    np.testing.assert_allclose(X0[:8, :8], dl.delayed_state_covariance(cl.A, cl.B1, dl.road_tracks((0, 0), [0, tau]), 0.8),
                               rtol=1e-9)


_GENERATED = {"half_car", "full_car"} <= set(av.catalogue())
needs_cars = pytest.mark.skipif(not _GENERATED, reason="the generated half and full cars have not landed")


def _car_data():
    from avabsorber.vehicle import cars as data

    return data


@needs_cars
def test_generated_half_car_at_dynamic_index_one_has_the_exact_delayed_rms_of_two_quarter_cars():
    car = dict(_car_data().HALF_CAR)
    car["Iy"] = car["ms"] * car["a"] * car["b"]
    half = dl.wheelbase_design("half_car", np.array([8.0, 25.0]), order=4, **car, rho0=1.0, rho1=5e4, rho2=5e3)
    quarters = dict(ms=car["ms"], a=car["a"], b=car["b"], rho1=5e4, rho2=5e3)
    for end, t in (("front", "f"), ("rear", "r")):
        quarters |= {f"mn_{end}": car["mn" + t], f"k_{end}": car["k" + t], f"c_{end}": car["c" + t],
                     f"kp_{end}": car["kt" + t]}
    ref = dl.wheelbase_design(decoupled_half_car("conventional"), np.array([8.0, 25.0]), order=4, **quarters)
    a, b = half.exact_rms(0.7), ref.exact_rms(0.7)
    for mine, theirs in (("heave_acceleration", "heave_acceleration"), ("pitch_acceleration", "pitch_acceleration"),
                         ("stroke_front", "front_suspension_stroke"), ("tyre_rear", "rear_tyre_deflection")):
        np.testing.assert_allclose(a[mine], b[theirs], rtol=1e-9)
    np.testing.assert_allclose(half.tracks.delay, ref.tracks.delay, rtol=1e-15)


@needs_cars
def test_generated_full_car_ties_left_and_right_tracks_and_its_pade_covariance_converges_to_the_exact_one():
    values = dict(_car_data().FULL_CAR, rho0=1.0, rho1=5e4, rho2=5e3)
    tracks = dl.model_tracks("full_car", 20.0, **values)
    L_car = values["a"] + values["b"]
    assert tracks.track == (0, 1, 0, 1)
    np.testing.assert_allclose(tracks.delay, [0.0, 0.0, L_car / 20.0, L_car / 20.0], rtol=1e-15)
    loop = av.design("full_car", speed=20.0, **values)
    W = dl.left_right_intensity(1.0, 0.5)
    exact = loop.rms(W)
    names = ("heave_acceleration", "pitch_acceleration", "roll_acceleration")
    rows = [loop.output_index(n) for n in names]
    errors = []
    for p in (2, 6, 12):  # the Pade model of the delay, as a synthesis would use it
        A, B = dl.pade_augment(loop.A, loop.B1, loop.tracks, p)
        C = np.concatenate([loop.C, np.zeros((loop.C.shape[0], A.shape[0] - loop.A.shape[0]))], axis=-1)
        rms = av.output_rms(A, B, C, W=W)
        errors.append(max(abs(rms[r] / exact[n] - 1) for r, n in zip(rows, names)))
    assert errors[0] > errors[1] > errors[2] and errors[2] < 1e-6


# --- an ambiguous square intensity for two disturbances


@pytest.mark.parametrize("active", [False, True])
def test_the_intensity_rule_for_two_disturbances_is_enforced_everywhere(active):
    """sweep(W=M) with M of shape (2, 2) for a model of two disturbances could be read as a 2 x 2 grid
    of scalar intensities (J [[0.5, 0], [0, 0.5]]).  An ambiguous square W is refused by every entry
    point; intensity_matrix(M) is one matrix, checked against SciPy; scalars along the grid's axes stay."""
    model = two_road_model()
    values = dict(m=10.0, k=1000.0, c=20.0, rho=1e-4)
    M = np.array([[2.0, 0.7], [0.7, 1.0]])
    design = (av.lqr_design if active else av.passive_design)(model, **values)
    X = sl.solve_continuous_lyapunov(design.A, -design.B1 @ M @ design.B1.T)
    J = float(design.output_weights @ np.diag(design.C @ X @ design.C.T))
    for refused in (lambda: av.sweep(model, active=active, W=M, **values),
                    lambda: design.J(M),
                    lambda: av.h2_cost(design.A, design.B1, design.C, design.output_weights, M),
                    lambda: av.simulate_road(design, M, 1e-3, 10)):
        with pytest.raises(ValueError, match=r"ambiguous|broadcasts to the batch shape \(\) .*intensity_matrix"):
            refused()
    marked = av.intensity_matrix(M)
    assert av.sweep(model, active=active, W=marked, **values).J == pytest.approx(J, rel=1e-10)
    assert design.J(marked) == pytest.approx(J, rel=1e-10)
    grid = dict(values, c=np.array([[20.0, 30.0], [40.0, 50.0]]))  # the parameters span the W axes too
    scalars = av.sweep(model, active=active, W=M, **grid)
    for i in np.ndindex(2, 2):
        one = av.sweep(model, active=active, W=float(M[i]), **dict(values, c=grid["c"][i]))
        assert scalars.J[i] == pytest.approx(float(one.J), rel=1e-12)
