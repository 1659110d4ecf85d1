"""Frequency responses against direct evaluation and scipy.signal."""

import numpy as np
import pytest
import scipy.signal as ss

import avabsorber as av
from helpers import WEIGHTS_ACTIVE, paper_absorber
from helpers import KINDS
from helpers import catalogue_designs


def test_matches_direct_evaluation_over_a_batch():
    c = av.damping_from_ratio(np.array([0.1, 0.3, 0.9]), 454.5, 27625.0)
    design = av.lqr_design("absorber", **paper_absorber(c), **WEIGHTS_ACTIVE)
    w = np.logspace(-1, 3, 50)
    H = av.frequency_response(design.A, design.B1, design.C, omega=w)
    assert H.shape == (3, 50, len(design.outputs), 1)
    for i in range(3):
        for f in (0, 17, 49):
            direct = design.C[i] @ np.linalg.inv(1j * w[f] * np.eye(6) - design.A[i]) @ design.B1[i]
            np.testing.assert_allclose(H[i, f], direct, rtol=1e-10)


@pytest.mark.filterwarnings("ignore::scipy.signal.BadCoefficients")
def test_matches_scipy_signal_for_one_output():
    design = av.passive_design("conventional", ms=454.5, mn=45.45, k=27625.0, c=2801.0, kp=221000.0,
                               rho1=5e4, rho2=5e3)
    w = np.logspace(0, 2.5, 40)
    row = design.model.output_index("tyre_deflection")
    H = av.frequency_response(design.A, design.B1, design.C[row:row + 1], omega=w)[:, 0, 0]
    _, expected = ss.freqresp(ss.StateSpace(design.A, design.B1, design.C[row:row + 1], np.zeros((1, 1))), w)
    np.testing.assert_allclose(H, expected, rtol=1e-10)


def test_feedthrough_and_displacement_input():
    A, B, C, D = -np.eye(1), np.ones((1, 1)), np.ones((1, 1)), 2 * np.ones((1, 1))
    w = np.array([0.0, 1.0])
    H = av.frequency_response(A, B, C, D, omega=w)
    np.testing.assert_allclose(H[:, 0, 0], 1 / (1j * w + 1) + 2)
    Hh = av.road_displacement_response(H, w)
    np.testing.assert_allclose(Hh[:, 0, 0], 1j * w * (1 / (1j * w + 1) + 2))


def test_a_pole_on_the_imaginary_axis_is_named_and_other_frequencies_are_finite():
    """The undamped oscillator x'' = -4 x has poles at +-2j: H is finite at every other frequency."""
    A = np.array([[0.0, 1.0], [-4.0, 0.0]])
    B, C = np.array([[0.0], [1.0]]), np.array([[1.0, 0.0]])
    w = np.array([0.0, 1.0, 3.0])
    H = av.frequency_response(A, B, C, omega=w)[:, 0, 0]
    np.testing.assert_allclose(H, 1 / (4 - w**2), rtol=1e-12)  # x / F for a unit mass on a spring of 4
    with pytest.raises(ValueError, match=r"pole on the imaginary axis at omega = 2 rad/s \(s = j2\)"):
        av.frequency_response(A, B, C, omega=[1.0, 2.0])


def test_displacement_response_of_a_batch():
    c = av.damping_from_ratio(np.array([0.1, 0.5]), 454.5, 27625.0)
    design = av.lqr_design("absorber", **paper_absorber(c), **WEIGHTS_ACTIVE)
    w = np.linspace(0.0, 100.0, 7)
    H = av.frequency_response(design.A, design.B1, design.C, omega=w)
    Hh = av.road_displacement_response(H, w)
    assert Hh.shape == H.shape == (2, 7, 6, 1)
    for i in range(2):
        for f in (1, 6):
            direct = design.C[i] @ np.linalg.solve(1j * w[f] * np.eye(6) - design.A[i], design.B1[i])
            np.testing.assert_allclose(Hh[i, f], 1j * w[f] * direct, rtol=1e-10)


def test_blocks_over_frequencies_give_the_same_response_and_name_the_right_pole(monkeypatch):
    """Memory is bounded over frequencies too: one design at 10^6 frequencies is solved in blocks of
    frequencies, not as one (F, n, n) stack, with the same result and the same pole error."""
    from avabsorber.vehicle import frequency

    A = np.array([[0.0, 1.0], [-4.0, -0.5]])
    B, C = np.array([[0.0], [1.0]]), np.eye(2)
    w = np.linspace(0.0, 5.0, 11)
    whole = av.frequency_response(np.stack([A, 2 * A]), B, C, omega=w)
    monkeypatch.setattr(frequency, "_MAX_ELEMENTS", 3 * 4)  # three frequencies of one 2 x 2 design at a time
    np.testing.assert_array_equal(av.frequency_response(np.stack([A, 2 * A]), B, C, omega=w), whole)
    undamped = np.array([[0.0, 1.0], [-4.0, 0.0]])
    with pytest.raises(ValueError, match=r"pole on the imaginary axis at omega = 2 rad/s .* at batch index 1"):
        av.frequency_response(np.stack([A, undamped]), B, C, omega=w)


# --- every shipped model against python-control


@pytest.mark.parametrize("name, active", KINDS)
def test_frequency_response_of_every_shipped_model_matches_python_control(name, active):
    control = pytest.importorskip("control")
    design = catalogue_designs(name, active)
    w = np.logspace(-1, 3, 40)
    H = av.frequency_response(design.A, design.B1, design.C, omega=w)
    q = len(design.model.disturbances)
    assert H.shape == design.shape + (40, len(design.outputs), q)
    for i in np.ndindex(design.shape):
        system = control.ss(design.A[i], design.B1[i], design.C[i], np.zeros((design.C.shape[-2], q)))
        expected = system(1j * w)  # (p, q, F)
        scale = np.maximum(np.abs(expected).max(axis=-1, keepdims=True), 1e-300)  # per output
        np.testing.assert_allclose(np.moveaxis(H[i], 0, -1) / scale, expected / scale, atol=1e-10)


def test_omega_is_keyword_only_and_the_positional_call_is_refused():
    """frequency_response(A, B, C, w) would read w as D: refused with the keyword spelled out, and five
    positional arguments are refused by the signature; with omega= the closed form 1 / (jw + 1)."""
    A, B, C = np.array([[-1.0]]), np.array([[1.0]]), np.array([[1.0]])
    w = np.array([0.5])
    with pytest.raises(TypeError, match=r"takes omega only by keyword: frequency_response\(A, B, C, omega=w\)"):
        av.frequency_response(A, B, C, w)
    with pytest.raises(TypeError, match="positional"):
        av.frequency_response(A, B, C, None, w)
    np.testing.assert_allclose(av.frequency_response(A, B, C, omega=w)[:, 0, 0], 1 / (1j * w + 1), rtol=1e-14)
