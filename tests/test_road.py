"""Road input: ISO 8608, the paper's Table 2, and their relation."""

import math

import numpy as np
import pytest

from avabsorber.vehicle import road
import avabsorber as av

# Reina and Delle Rose (2016), Table 2 (Gr x 1e-7, m^2 cycle/m) and Section 4.2.
PAPER_TABLE_2 = {"A": 4, "B": 16, "C": 64, "D": 256, "E": 1024, "F": 4096, "G": 16384}


def test_tables_are_the_published_values():
    assert road.PAPER_GR == pytest.approx({k: v * 1e-7 for k, v in PAPER_TABLE_2.items()})
    assert road.ISO_GD["C"] == pytest.approx(256e-6)
    assert road.N0 == 0.1


def test_iso_intensity_from_the_slope_spectrum():
    """W from first principles: the one-sided slope PSD (2 pi n0)^2 Gd(n0) [per cycle/m]
    becomes V (2 pi n0)^2 Gd(n0) per Hz for d = V dh/dx; two-sided W is half of it."""
    V = 25.0
    one_sided = V * (2 * math.pi * 0.1) ** 2 * 256e-6
    assert road.iso_intensity("C", V) == pytest.approx(one_sided / 2, rel=1e-14)


@pytest.mark.parametrize("cls", list("ABCDEFG"))
def test_paper_is_iso_over_40_and_its_intensity_ratio(cls):
    assert road.PAPER_GR[cls] == pytest.approx(road.ISO_GD[cls] / 40, rel=1e-12)
    assert road.paper_to_iso_ratio(cls) == pytest.approx(1 / (0.4 * math.pi), rel=1e-12)
    assert road.paper_intensity(cls, 25.0) == pytest.approx(2 * math.pi * road.PAPER_GR[cls] * 25.0)


def test_white_noise_is_seeded_and_has_variance_w_over_dt():
    a = road.white_noise(2e-3, 1e-3, 200_000, rng=7)
    b = road.white_noise(2e-3, 1e-3, 200_000, rng=7)
    np.testing.assert_array_equal(a, b)
    var = a.var()
    se = 2.0 * np.sqrt(2 / a.size)  # s.e. of a sample variance, in units of W/dt; 2 sigma x2
    assert abs(var / 2.0 - 1) < 2 * se


def test_correlated_white_noise_has_the_intensity_matrix_over_dt():
    M = np.array([[2.0, 0.6], [0.6, 0.5]])
    dt = 1e-2
    d = road.white_noise(road.intensity_matrix(M), dt, 100_000, shape=(2,), rng=11)
    cov = d.T @ d / d.shape[0]
    # s.e. of a sample covariance entry: sqrt((S_ii S_jj + S_ij^2) / N), S = M / dt; 5 s.e. allowed
    S = M / dt
    se = np.sqrt((np.outer(np.diag(S), np.diag(S)) + S**2) / d.shape[0])
    assert (np.abs(cov - S) < 5 * se).all()


def test_scalar_intensities_broadcast_over_the_sample_shape():
    a = road.white_noise(1.0, 1e-3, 50, shape=(3, 2), rng=5)
    b = road.white_noise(np.array([1.0, 4.0, 9.0])[:, None], 1e-3, 50, shape=(3, 2), rng=5)
    np.testing.assert_allclose(b, a * np.array([1.0, 2.0, 3.0])[:, None], rtol=1e-12)


# --- intensity matrices in other units


def test_an_intensity_matrix_in_other_units_is_accepted_and_a_direct_one_is_checked():
    """IntensityMatrix(...) built directly is checked as intensity_matrix is (a list is read, an indefinite
    matrix refused), and the PSD test is made in units-free coordinates, not relative to the largest entry."""
    M = np.array([[2.0, 0.7], [0.7, 1.0]])
    D = np.diag([1e-6, 1e6])  # the second disturbance in other units
    W = av.intensity_matrix(D @ M @ D)
    np.testing.assert_array_equal(W.value, D @ M @ D)
    assert av.road.IntensityMatrix([[1.0, 0.0], [0.0, 2.0]]).q == 2
    with pytest.raises(ValueError, match=r"positive semidefinite"):
        av.road.IntensityMatrix(D @ np.array([[1.0, 1.0 + 1e-6], [1.0 + 1e-6, 1.0]]) @ D)
