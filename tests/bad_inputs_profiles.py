"""Bad inputs of the road profiles and events (avabsorber.vehicle.profiles) and the transient response to them.

Collected by tests/test_bad_inputs.py.  Nothing expensive at import time: designs and roads are built on
first use (and cached).
"""

from functools import lru_cache

import numpy as np
import pytest

from helpers import failed_lqg_design as _failed_lqg, paper_absorber, paper_lqr as _active


def _pr():
    from avabsorber.vehicle import profiles

    return profiles


def _tr():
    from avabsorber.vehicle import transient

    return transient


@lru_cache(maxsize=None)
def _bump():
    return _pr().bump(0.05, 1.0, 10.0, 1e-3, 0.3, start=0.05)


@lru_cache(maxsize=None)
def _four_tracks():
    return _pr().iso8608_profile("C", 20.0, 1e-3, 0.2, wheelbase=2.5, left_right=True, rng=1)


@lru_cache(maxsize=None)
def _transient():
    return _tr().simulate_profile(_active(), _bump())


def profile(**changes):
    args = dict(road_class="C", V=20.0, dt=1e-3, duration=1.0)
    args.update(changes)
    return lambda: _pr().iso8608_profile(**args)


def event(name, *args, **kwargs):
    return lambda: getattr(_pr(), name)(*args, **kwargs)




CASES = [
    # --- vehicle.profiles ---
    pytest.param(profile(road_class="Z"), ValueError, "road_class must be one of A, B", id="profile-class"),
    pytest.param(profile(road_class=None), ValueError, "road_class must be one of", id="profile-class-none"),
    pytest.param(profile(V=0.0), ValueError, r"V \(vehicle speed, m/s\) must be finite and positive", id="profile-V0"),
    pytest.param(profile(V=np.nan), ValueError, "V .vehicle speed, m/s. must be finite", id="profile-V-nan"),
    pytest.param(profile(V=True), TypeError, "V .vehicle speed, m/s. must be a real number", id="profile-V-bool"),
    pytest.param(profile(V=None), TypeError, "must be a real number; got None", id="profile-V-none"),
    pytest.param(profile(dt=0.0), ValueError, "dt must be finite and positive", id="profile-dt"),
    pytest.param(profile(duration=1e-4), ValueError, "duration must be at least one step", id="profile-duration"),
    pytest.param(profile(dt=0.01), ValueError, "above the spatial Nyquist frequency .* use dt <=",
                 id="profile-nyquist"),
    pytest.param(profile(band=(2.0, 1.0)), ValueError, "band must have n_min < n_max", id="profile-band-order"),
    pytest.param(profile(band=0.5), TypeError, r"band must be \(n_min, n_max\)", id="profile-band-type"),
    pytest.param(profile(band=(-1.0, 1.0)), ValueError, r"band\[0\] \(n_min, cycle/m\) must be finite and positive",
                 id="profile-band-negative"),
    pytest.param(profile(band=(1.0, 1.0001)), ValueError, "fewer than 2 spatial frequencies",
                 id="profile-band-narrow"),
    pytest.param(profile(waviness=0.0), ValueError, "waviness must be finite and positive", id="profile-waviness"),
    pytest.param(profile(Gd=-1e-6), ValueError, "Gd must be finite and positive", id="profile-Gd"),
    pytest.param(profile(wheelbase=-2.5), ValueError, r"wheelbase \(m\) must be finite and positive",
                 id="profile-wheelbase"),
    pytest.param(profile(left_right="yes"), TypeError, "left_right must be True or False", id="profile-left-right"),
    pytest.param(profile(rng=True), TypeError, "rng must be a numpy Generator", id="profile-rng"),
    pytest.param(lambda: _pr().iso8608_psd([-0.1, 0.2]), ValueError, "n .spatial frequency, cycle/m. must be finite "
                 "and positive", id="psd-n"),
    pytest.param(lambda: _pr().iso8608_psd(0.1, "I"), ValueError, "road_class must be one of", id="psd-class"),
    pytest.param(event("bump", 0.0, 1.0, 10.0, 1e-3, 1.0), ValueError, r"height \(m\) must be nonzero",
                 id="bump-height-zero"),
    pytest.param(event("bump", 0.05, -1.0, 10.0, 1e-3, 1.0), ValueError, r"length \(m\) must be finite and positive",
                 id="bump-length"),
    pytest.param(event("bump", 0.05, 0.05, 10.0, 1e-3, 1.0), ValueError,
                 "the bump lasts .* at least 8 are needed: use dt <= 0.000625", id="bump-unresolved"),
    pytest.param(event("bump", 0.05, 1.0, 10.0, 1e-3, 1.0, start=-0.1), ValueError,
                 r"start \(s\) must be nonnegative", id="bump-start-negative"),
    pytest.param(event("bump", 0.05, 1.0, 10.0, 1e-3, 1.0, start=2.0), ValueError, "after the end of the record",
                 id="bump-start-late"),
    pytest.param(event("bump", 0.05, 1.0, 10.0, 1e-3, 1.0, wheelbase=0.0), ValueError,
                 r"wheelbase \(m\) must be finite and positive", id="bump-wheelbase"),
    pytest.param(event("step", 0.05, 10.0, 1e-3, 1.0, length=-0.1), ValueError, r"length \(m\) must be nonnegative",
                 id="step-length"),
    pytest.param(event("step", np.inf, 10.0, 1e-3, 1.0), ValueError, r"height \(m\) must be finite", id="step-inf"),
    pytest.param(event("step", 0.05, 10.0, 1e-3, 1.0, length=0.02), ValueError,
                 "the step's transition lasts", id="step-unresolved"),
    pytest.param(event("pothole", -0.05, 1.0, 10.0, 1e-3, 1.0), ValueError, r"depth \(m\) must be finite and positive",
                 id="pothole-depth"),
    pytest.param(event("pothole", 0.05, 1.0, 10.0, 1e-3, 1.0, edge=0.6), ValueError,
                 r"edge \(m\) must be between 0 and length/2 = 0.5", id="pothole-edge"),
    pytest.param(event("pothole", 0.05, 0.05, 10.0, 1e-3, 1.0), ValueError, "the pothole lasts",
                 id="pothole-unresolved"),
    pytest.param(event("pothole", 0.05, 1.0, 10.0, 1e-3, 1.0, edge=0.05), ValueError, "a pothole edge lasts",
                 id="pothole-edge-unresolved"),
    pytest.param(event("sine_sweep", 0.01, 0.1, 1.0, 10.0, 1e-3, 1.0, method="cubic"), ValueError,
                 'method must be "log" or "linear"', id="sweep-method"),
    pytest.param(event("sine_sweep", 0.01, 0.0, 1.0, 10.0, 1e-3, 1.0), ValueError,
                 r"n_start \(cycle/m\) must be finite and positive", id="sweep-n-start"),
    pytest.param(event("sine_sweep", 0.0, 0.1, 1.0, 10.0, 1e-3, 1.0), ValueError, "amplitude .m. must be nonzero",
                 id="sweep-amplitude"),
    pytest.param(event("sine_sweep", 0.01, 0.1, 20.0, 10.0, 1e-3, 1.0), ValueError, "one period of the sweep lasts",
                 id="sweep-unresolved"),
    pytest.param(event("sine_sweep", 0.01, 0.1, 1.0, 10.0, 1e-3, 1.0, start=1.0), ValueError,
                 "leaves no road to sweep", id="sweep-no-road"),
    pytest.param(lambda: _bump().track("rear"), KeyError, "no track 'rear' in this road; it has front",
                 id="road-track-unknown"),
    # --- vehicle.transient ---
    pytest.param(lambda: _tr().simulate_profile("absorber", _bump()), TypeError,
                 "closed_loop must be a ClosedLoop \\(from design\\); got str", id="transient-loop-type"),
    pytest.param(lambda: _tr().simulate_profile(_active(), np.zeros((10, 1))), TypeError,
                 "road must be a RoadInput", id="transient-road-type"),
    pytest.param(lambda: _tr().simulate_profile(_active(), _bump(), hold="linear"), ValueError,
                 'hold must be "foh" or "zoh"', id="transient-hold"),
    pytest.param(lambda: _tr().simulate_profile(_active(), _bump(), outputs="roll"), KeyError,
                 "absorber: no output 'roll'", id="transient-output-unknown"),
    pytest.param(lambda: _tr().simulate_profile(_active(), _bump(), outputs=[]), TypeError,
                 "outputs must be a non-empty sequence", id="transient-outputs-empty"),
    pytest.param(lambda: _tr().simulate_profile(_active(), _four_tracks()), ValueError,
                 "the road has 4 tracks .* choose one track per input", id="transient-tracks-needed"),
    pytest.param(lambda: _tr().simulate_profile(_active(), _four_tracks(), tracks="left"), ValueError,
                 "no track 'left' in this road", id="transient-track-unknown"),
    pytest.param(lambda: _tr().simulate_profile(_active(), _four_tracks(), tracks=("front_left", "rear_left")),
                 ValueError, "tracks must name 1 road track", id="transient-tracks-count"),
    pytest.param(lambda: _tr().simulate_profile(_active(), _bump(), x0=np.zeros(5)), ValueError,
                 r"x0 must have shape \(n,\) or \(\*S, n\)", id="transient-x0"),
    pytest.param(lambda: _tr().simulate_profile(_failed_lqg(), _bump()), ValueError,
                 "the design failed at batch index", id="transient-failed-design"),
    pytest.param(lambda: _tr().simulate_samples(np.eye(2), np.ones((2, 1)), np.eye(2), np.zeros((5, 2)), 0.01),
                 ValueError, r"d must have shape \(T, 1\)", id="samples-d-shape"),
    pytest.param(lambda: _tr().simulate_samples(np.eye(2), np.ones((3, 1)), np.eye(2), np.zeros((5, 1)), 0.01),
                 ValueError, r"B must be \(\.\.\., 2, q\)", id="samples-B-rows"),
    pytest.param(lambda: _tr().simulate_samples(np.ones((2, 3)), np.ones((2, 1)), np.eye(2), np.zeros((5, 1)), 0.01),
                 ValueError, r"A must have shape \(\.\.\., n, n\)", id="samples-A-square"),
    pytest.param(lambda: _tr().simulate_samples(-np.eye(2), np.ones((2, 1)), np.eye(2), np.zeros((5, 1)), 0.01,
                                                hold=None), ValueError, 'hold must be "foh" or "zoh"',
                 id="samples-hold"),
    pytest.param(lambda: _tr().simulate_samples(np.eye(1) * 50.0, np.ones((1, 1)), np.eye(1), np.ones((20000, 1)),
                                                0.1), ValueError, "the simulation overflowed", id="samples-overflow"),
    pytest.param(lambda: _tr().vdv(np.ones(10), 0.0), ValueError, "dt must be finite and positive", id="vdv-dt"),
    pytest.param(lambda: _tr().vdv(np.ones(1), 0.01), ValueError, "at least 2 samples", id="vdv-short"),
    pytest.param(lambda: _tr().vdv(np.ones(10) + 0j, 0.01), TypeError, "signal must be a real array", id="vdv-complex"),
    pytest.param(lambda: _tr().vdv(np.array([1.0, np.nan]), 0.01), ValueError, "signal must be finite", id="vdv-nan"),
    pytest.param(lambda: _tr().vdv(np.ones(10), 0.01, weighting=3.0), TypeError,
                 "weighting must be the name of an ISO 2631-1 weighting .* or a callable", id="vdv-weighting-type"),
    pytest.param(lambda: _tr().vdv(np.ones(10), 0.01, weighting="Wz"), ValueError, "Wz",
                 id="vdv-weighting-unknown"),
    pytest.param(lambda: _tr().vdv(np.ones(10), 0.01, weighting=lambda s, dt: s[:-1]), ValueError,
                 r"weighting\(signal, dt\) must return the signal's shape", id="vdv-weighting-shape"),
    pytest.param(lambda: _tr().peak(np.ones(0)), ValueError, "signal must have at least one sample", id="peak-empty"),
    pytest.param(lambda: _tr().min_tyre_load(np.ones(10), -4000.0, 2e5), ValueError,
                 r"static_load \(N\) must be positive", id="tyre-static-negative"),
    pytest.param(lambda: _tr().min_tyre_load(np.ones(10), 4000.0, 0.0), ValueError,
                 r"tyre_stiffness \(N/m\) must be positive", id="tyre-stiffness-zero"),
    pytest.param(lambda: _tr().min_tyre_load(np.ones((3, 10)), np.ones(2) * 4000.0, 2e5), ValueError,
                 "must broadcast against the designs' batch", id="tyre-broadcast"),
    pytest.param(lambda: _tr().static_load("absorber", g=-9.81, **paper_absorber()), ValueError,
                 r"g \(m/s\^2\) must be finite and positive", id="static-load-g"),
    pytest.param(lambda: _tr().static_load("absorber", ms=400.0), TypeError, "missing parameter",
                 id="static-load-missing"),
    pytest.param(lambda: _tr().static_load("absorber", **dict(paper_absorber(), ms=-1.0)), ValueError,
                 "ms must be finite and positive", id="static-load-negative-mass"),
    pytest.param(lambda: _transient().output("roll"), KeyError, "no output 'roll' in this simulation",
                 id="transient-result-output"),
    pytest.param(lambda: _transient().measures(static_load=4000.0), TypeError,
                 "give static_load and tyre_stiffness together", id="transient-measures-pair"),
    pytest.param(lambda: _tr().foh_discretize(-np.eye(2), np.ones((2, 1)), 0.0), ValueError,
                 "dt must be finite and positive", id="foh-dt"),
]
