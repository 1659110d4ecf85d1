"""Road profiles (ISO 8608) and single events: PSDs by Welch's estimate, closed forms, delays and consistency."""

import math

import numpy as np
import pytest
import scipy.signal as ss

import avabsorber as av
from avabsorber.vehicle import profiles as pr

# Welch with a Hann window and 50 % overlap: var(G_hat)/G^2 = (1 + 2 rho^2)/K, rho = 0.167 (Welch 1967)
_HANN_VARIANCE = 1 + 2 * 0.167**2
_HANN_BINS = 1.5  # equivalent noise bandwidth of the Hann window, in bins: neighbours are correlated


def _welch_check(signal, dt, target, f_lo, f_hi, nperseg=8192):
    """Welch's estimate of ``signal`` against ``target(f)`` over [f_lo, f_hi]: every bin and the band mean.

    Tolerances from the number K of averages: 5 sigma per bin, sigma = sqrt(1.056 / K);
    5 sigma / sqrt(independent bins) for the mean of the ratio over the band.
    """
    f, G = ss.welch(signal, fs=1 / dt, nperseg=nperseg)
    K = 2 * (signal.size // nperseg) - 1
    sigma = math.sqrt(_HANN_VARIANCE / K)
    band = (f >= f_lo) & (f <= f_hi)
    ratio = G[band] / target(f[band])
    assert band.sum() > 100
    assert np.abs(ratio - 1).max() < 5 * sigma, (np.abs(ratio - 1).max(), sigma)
    assert abs(ratio.mean() - 1) < 5 * sigma / math.sqrt(band.sum() / _HANN_BINS)
    return ratio


@pytest.mark.parametrize(("road_class", "V", "dt", "waviness", "seed"),
                         [("C", 20.0, 0.005, 2.0, 1), ("A", 5.0, 0.02, 3.0, 2), ("F", 30.0, 0.004, 1.5, 3)])
def test_iso8608_profile_reproduces_its_psd_by_welch(road_class, V, dt, waviness, seed):
    """Elevation: Gd(f/V)/V; velocity: (2 pi f)^2 Gd(f/V)/V, from 2 n_min V (Welch resolution) to 0.9 n_max V."""
    road = pr.iso8608_profile(road_class, V, dt, 80_000.0 / V, waviness=waviness, rng=seed)
    temporal = lambda f: pr.iso8608_psd(f / V, road_class, waviness) / V
    lo, hi = pr.ISO8608_BAND
    _welch_check(road.elevation[:, 0], dt, temporal, 2 * lo * V, 0.9 * hi * V)
    _welch_check(road.velocity[:, 0], dt, lambda f: (2 * np.pi * f) ** 2 * temporal(f), 2 * lo * V, 0.9 * hi * V)


def test_iso8608_psd_is_the_standard_law_and_its_velocity_the_white_intensity_of_road():
    n = np.array([0.011, 0.1, 1.0, 2.83])
    np.testing.assert_allclose(pr.iso8608_psd(n, "D"), 1024e-6 * (n / 0.1) ** -2.0, rtol=1e-15)
    np.testing.assert_allclose(pr.iso8608_psd(n, "D", 2.5, Gd=2e-4), 2e-4 * (n / 0.1) ** -2.5, rtol=1e-15)
    # w = 2: the velocity PSD is flat, one-sided (2 pi n0)^2 Gd(n0) V = 2 W with W of road.iso_intensity
    V = 15.0
    f = np.array([1.0, 10.0, 30.0])
    one_sided = (2 * np.pi * f) ** 2 * pr.iso8608_psd(f / V, "B") / V
    np.testing.assert_allclose(one_sided, 2 * av.road.iso_intensity("B", V), rtol=1e-12)


def test_iso8608_band_carries_the_integral_of_the_psd():
    """Sum of a_k^2 / 2 over the lines = int Gd dn over the band (closed form), seen in the record's variance."""
    V, dt = 10.0, 0.02
    road = pr.iso8608_profile("C", V, dt, 20_000.0, band=(0.1, 2.0), rng=4)
    w, gd, n0 = 2.0, 256e-6, 0.1
    exact = gd * n0**w * (0.1 ** (1 - w) - 2.0 ** (1 - w)) / (w - 1)
    # 200 km of road, 20 000 periods of the longest wave: the record's variance is within a few % of it
    assert road.elevation[:, 0].var() == pytest.approx(exact, rel=0.03)


def test_iso8608_velocity_is_the_derivative_of_the_elevation():
    road = pr.iso8608_profile("D", 1.0, 1e-3, 100.0, band=(0.05, 2.0), rng=7)
    h, d = road.elevation[:, 0], road.velocity[:, 0]
    # central differences: error (w dt)^2 / 6 = 2.6e-5 of the fastest content at 2 cycle/m and 1 m/s
    fd = (h[2:] - h[:-2]) / (2 * road.dt)
    assert np.abs(fd - d[1:-1]).max() < 1e-4 * np.abs(d).max()


def test_iso8608_rear_tracks_are_the_front_delayed_and_left_right_independent():
    V, dt, wheelbase = 20.0, 0.005, 2.5  # wheelbase / V = 25 steps
    road = pr.iso8608_profile("C", V, dt, 2000.0, wheelbase=wheelbase, left_right=True, rng=3)
    assert road.tracks == ("front_left", "front_right", "rear_left", "rear_right")
    for side in ("left", "right"):
        front, rear = road.track(f"front_{side}"), road.track(f"rear_{side}")
        for f, r in zip(front, rear):
            np.testing.assert_allclose(r[25:], f[:-25], atol=1e-14 * np.abs(f).max())
    # independent tracks: magnitude-squared coherence at the level of its bias 1/K for independent signals
    nperseg = 4096
    f, coh = ss.coherence(road.elevation[:, 0], road.elevation[:, 1], fs=1 / dt, nperseg=nperseg)
    K = 2 * (road.t.size // nperseg) - 1
    band = (f > 0.5) & (f < 50)
    assert coh[band].mean() < 3 / K
    same = pr.iso8608_profile("C", V, dt, 10.0, rng=3)
    assert not np.allclose(pr.iso8608_profile("C", V, dt, 10.0, rng=4).elevation, same.elevation)
    np.testing.assert_array_equal(pr.iso8608_profile("C", V, dt, 10.0, rng=3).elevation, same.elevation)


def test_iso8608_time_grid_and_shapes():
    road = pr.iso8608_profile("B", 10.0, 0.01, 1.0, rng=0)
    np.testing.assert_allclose(road.t, np.arange(101) * 0.01)
    assert road.elevation.shape == road.velocity.shape == (101, 1) and road.tracks == ("front",)
    assert road.speed == 10.0 and road.dt == 0.01


# --- single events ----------------------------------------------------------------------------------


# factory(dt), and the times where the closed form changes piece (h'' jumps there: central differences are
# first order across them)
EVENTS = {
    "bump": (lambda dt: pr.bump(0.08, 0.6, 10.0, dt, 0.3, start=0.05, wheelbase=0.5), (0.05, 0.11)),
    "step_smooth": (lambda dt: pr.step(0.05, 10.0, dt, 0.3, length=0.2, start=0.05, wheelbase=0.5), (0.05, 0.07)),
    "pothole_smooth": (lambda dt: pr.pothole(0.04, 0.8, 10.0, dt, 0.3, edge=0.1, start=0.05, wheelbase=0.5),
                       (0.05, 0.06, 0.12, 0.13)),
    "sweep_log": (lambda dt: pr.sine_sweep(0.01, 0.2, 2.0, 10.0, dt, 2.0, start=0.05, wheelbase=0.5), (0.05,)),
    "sweep_linear": (lambda dt: pr.sine_sweep(0.01, 0.5, 1.5, 10.0, dt, 2.0, method="linear", wheelbase=0.5),
                     (0.0,)),
}


@pytest.mark.parametrize("name", sorted(EVENTS))
def test_smooth_event_velocity_is_the_derivative_of_its_elevation_and_rear_is_delayed(name):
    factory, pieces = EVENTS[name]
    dt = 1e-3
    road = factory(dt)
    assert road.tracks == ("front", "rear")
    # the same closed form on a grid 20 times finer: central differences, error (w dt_f)^2 / 6 < 1e-4 of
    # max |d| here, away from the joints of the pieces
    fine = factory(dt / 20)
    h, d, t = fine.elevation, fine.velocity, fine.t[1:-1]
    fd = (h[2:] - h[:-2]) / (2 * fine.dt)
    for j, delay in enumerate((0.0, 0.05)):  # the rear: wheelbase / V = 0.05 s later
        joint = np.zeros(t.shape, dtype=bool)
        for t0 in pieces:
            joint |= np.abs(t - t0 - delay) <= 1.5 * fine.dt
        assert joint.sum() <= 3 * len(pieces)
        assert np.abs(fd[~joint, j] - d[1:-1][~joint, j]).max() < 1e-3 * np.abs(d[:, j]).max()
    np.testing.assert_allclose(fine.elevation[::20], road.elevation, atol=1e-15)  # samples of one function
    steps = 50  # wheelbase / V = 0.05 s = 50 steps
    np.testing.assert_allclose(road.elevation[steps:, 1], road.elevation[:-steps, 0], atol=1e-15)
    np.testing.assert_allclose(road.velocity[steps:, 1], road.velocity[:-steps, 0], atol=1e-12)


def test_bump_is_the_cosine_bump():
    H, L, V, dt, start = 0.08, 0.6, 10.0, 1e-3, 0.05
    road = pr.bump(H, L, V, dt, 0.3, start=start)
    t = road.t
    x = V * (t - start)
    expected = np.where((x >= 0) & (x <= L), H / 2 * (1 - np.cos(2 * np.pi * x / L)), 0.0)
    np.testing.assert_allclose(road.elevation[:, 0], expected, atol=1e-15)
    k = int(round((start + L / (2 * V)) / dt))
    assert road.elevation[k, 0] == pytest.approx(H, rel=1e-12) and road.elevation[:, 0].max() == road.elevation[k, 0]
    # the steepest slope, pi H / L, at a quarter of the bump
    assert np.abs(road.velocity[:, 0]).max() == pytest.approx(V * np.pi * H / L, rel=1e-4)


def test_ideal_step_and_pothole_are_velocity_pulses_exact_under_a_held_input():
    H, V, dt = 0.05, 10.0, 1e-3
    road = pr.step(H, V, dt, 0.1, start=0.0205)
    k = 20  # 0.0205 s lies in [t_20, t_21)
    d, h = road.velocity[:, 0], road.elevation[:, 0]
    assert d[k] == pytest.approx(H / dt) and np.count_nonzero(d) == 1
    # held over each step, the velocity integrates exactly to the elevation samples
    np.testing.assert_allclose(np.concatenate([[0.0], np.cumsum(d[:-1]) * dt]), h, atol=1e-15)
    assert h[k] == 0.0 and h[k + 1] == H
    hole = pr.pothole(0.04, 0.5, V, dt, 0.2, start=0.01)
    h = hole.elevation[:, 0]
    assert h.min() == pytest.approx(-0.04) and h[-1] == pytest.approx(0.0, abs=1e-15)
    down = np.flatnonzero(h < -0.02)
    assert down.size * dt == pytest.approx(0.5 / V, abs=1.5 * dt)  # length / V below the road
    np.testing.assert_allclose(np.concatenate([[0.0], np.cumsum(hole.velocity[:-1, 0]) * dt]), h, atol=1e-15)


def test_smooth_step_and_pothole_reach_their_levels():
    s = pr.step(-0.03, 5.0, 1e-3, 0.2, length=0.1, start=0.01)
    h = s.elevation[:, 0]
    assert h[0] == 0.0 and h[-1] == pytest.approx(-0.03) and (np.diff(h) <= 1e-18).all()
    p = pr.pothole(0.05, 1.0, 5.0, 1e-3, 0.4, edge=0.2, start=0.01)
    h = p.elevation[:, 0]
    assert h.min() == pytest.approx(-0.05) and h[0] == 0.0 and h[-1] == pytest.approx(0.0, abs=1e-15)
    # the flat bottom lasts (length - 2 edge) / V
    flat = np.flatnonzero(np.isclose(h, -0.05, rtol=0, atol=1e-12))
    assert (flat.size - 1) * 1e-3 == pytest.approx(0.6 / 5.0, abs=2e-3)


def test_sine_sweep_frequency_goes_from_start_to_end():
    """At a zero of h (sin phi = 0) |d| = 2 pi n(x) V a: the local spatial frequency, closed form."""
    a, n1, n2, V, dt = 0.01, 0.2, 2.0, 10.0, 1e-4
    for method in ("log", "linear"):
        road = pr.sine_sweep(a, n1, n2, V, dt, 3.0, method=method)
        h, d = road.elevation[:, 0], road.velocity[:, 0]
        n_local = np.abs(d) / (2 * np.pi * V * a)
        zeros = np.flatnonzero(np.sign(h[1:]) != np.sign(h[:-1]))
        x = V * road.t[zeros]
        X = V * road.t[-1]
        expected = n1 * (n2 / n1) ** (x / X) if method == "log" else n1 + (n2 - n1) * x / X
        np.testing.assert_allclose(n_local[zeros], expected, rtol=2e-3)
        assert n_local[0] == pytest.approx(n1) and n_local[zeros[-1]] == pytest.approx(n2, rel=0.02)
    # a constant frequency is a plain sine
    road = pr.sine_sweep(a, 0.5, 0.5, V, 1e-3, 1.0)
    np.testing.assert_allclose(road.elevation[:, 0], a * np.sin(2 * np.pi * 0.5 * V * road.t), atol=1e-15)


_BEYOND_BUDGET = {
    "iso8608 dt typo": lambda: pr.iso8608_profile("C", 25.0, 1e-9, 1.0),
    "iso8608 duration": lambda: pr.iso8608_profile("C", 25.0, 1e-3, 1e6),
    "iso8608 band[0]": lambda: pr.iso8608_profile("C", 25.0, 1e-3, 1.0, band=(1e-9, 2.83)),
    "bump": lambda: pr.bump(0.05, 0.5, 10.0, 1e-9, 1.0),
    "pothole": lambda: pr.pothole(0.05, 0.5, 10.0, 1e-3, 1e6),
    "step": lambda: pr.step(0.05, 10.0, 1e-9, 1.0),
    "sine sweep": lambda: pr.sine_sweep(0.01, 0.1, 2.0, 10.0, 1e-3, 1e7),
}


@pytest.mark.parametrize("build", list(_BEYOND_BUDGET.values()), ids=list(_BEYOND_BUDGET))
def test_a_record_beyond_the_memory_budget_is_refused_before_allocating(build):
    with pytest.raises(ValueError, match=r"(duration / dt|band\[0\]) = .* gives \d.* samples, about [\d.e+]+ GiB "
                                         r"of working arrays, more than the memory budget of 1 GiB"):
        build()


def test_the_profiles_memory_estimate_bounds_the_measured_peak_and_uses_the_shared_budget(monkeypatch):
    """The widest builder (four ISO 8608 tracks) stays within its estimate; the budget is the runtime's one."""
    import tracemalloc

    from avabsorber.numerics import _checks

    samples = 200_000
    tracemalloc.start()
    pr.iso8608_profile("C", 25.0, 1e-3, samples * 1e-3, wheelbase=2.5, left_right=True, rng=0)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak <= 8 * pr._DOUBLES_PER_SAMPLE * samples
    monkeypatch.setattr(_checks, "_MEMORY_BUDGET", 8 * pr._DOUBLES_PER_SAMPLE * samples)
    pr.bump(0.05, 0.5, 10.0, 1e-3, (samples - 2) * 1e-3)  # just within
    with pytest.raises(ValueError, match=r"memory budget of 0.035\d* GiB"):
        pr.bump(0.05, 0.5, 10.0, 1e-3, (samples + 2) * 1e-3)
