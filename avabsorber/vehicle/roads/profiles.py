"""Road profiles (ISO 8608) and single events as elevation and velocity samples in time.

Every road here is a :class:`RoadInput`: the elevation h [m] and its
velocity d = h' [m/s] (the models' disturbance, paper eq. 5) sampled at
t_k = k dt for a vehicle at constant speed V, x = V t, one column per track.
Velocities are exact derivatives of the elevation (analytic, not finite
differences), except at an ideal step (see :func:`step`).

ISO 8608 profiles (:func:`iso8608_profile`)
    Spatial one-sided PSD Gd(n) = Gd(n0) (n/n0)^-w, n0 = 0.1 cycle/m, with
    Gd(n0) of the class (``road.ISO_GD``: A-H) and waviness w (2 in the
    standard).  Method: a sum of cosines with deterministic amplitudes and
    random phases on the spatial-frequency grid n_k = k / Lx (Lx the length
    of the generated road, at least V x duration and 1/n_min),

        h(x) = sum_k sqrt(2 Gd(n_k) dn) cos(2 pi n_k x + phi_k),
        phi_k uniform on [0, 2 pi),  n_min <= n_k <= n_max,

    evaluated exactly at the samples by one inverse FFT.  Each band
    [n, n + dn] carries the variance Gd(n) dn of the target exactly; the
    default band is ISO 8608's 0.011 to 2.83 cycle/m (wavelengths 0.35 m to
    91 m).  At speed V the temporal PSD is Gd(f / V) / V (f = n V).
    Left and right tracks are independent (independent phases: no coherence
    model); a rear track is its front track delayed by the wheelbase / V,
    evaluated exactly (the phase of each cosine shifted by 2 pi n_k wheelbase).

Single events (:func:`bump`, :func:`pothole`, :func:`step`, :func:`sine_sweep`)
    Closed-form shapes in distance x from the event's start, at the vehicle's
    speed; optionally a rear track delayed by the wheelbase.  A smooth
    feature must be resolved by at least 8 samples (``MIN_SAMPLES``), or it
    is refused with the step that would resolve it.

Memory
    A record must fit the runtime's memory budget (1 GiB, ``_MEMORY_BUDGET``
    of ``avabsorber.numerics._checks``) at ``_DOUBLES_PER_SAMPLE`` float64
    working values a sample (of the time grid, or of the ISO 8608 spatial
    grid when that is longer): a mistyped dt or duration is refused, naming
    them, before anything is allocated.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...numerics import _checks
from ...numerics._checks import _real_option
from .road import ISO_GD, N0, _generator, _lookup

__all__ = ["RoadInput", "ISO8608_BAND", "MIN_SAMPLES", "iso8608_psd", "iso8608_profile", "bump", "pothole",
           "step", "sine_sweep"]

ISO8608_BAND = (0.011, 2.83)  # cycle/m: the band over which ISO 8608 classifies roads
MIN_SAMPLES = 8  # samples needed over a smooth feature (a bump, an edge, one period of a sweep)
# The peak of the float64 working arrays a sample needs, an upper estimate: measured with tracemalloc on
# 1e6 samples, 23.3 for an ISO 8608 profile of four tracks (per grid point: the phases, each track's
# coefficients, two inverse transforms, the stacked elevation and velocity), 11.1 for an event with a
# rear track.
_DOUBLES_PER_SAMPLE = 24


@dataclass(frozen=True)
class RoadInput:
    """Road elevation and velocity sampled in time for a vehicle at speed V.

    Attributes
    ----------
    t : ndarray, shape (T,)
        Times t_k = k dt [s].
    elevation : ndarray, shape (T, k)
        h [m], one column per track.
    velocity : ndarray, shape (T, k)
        d = h' [m/s] at the same samples (the models' disturbance).
    tracks : tuple of str
        Names of the k tracks (``"front"``, ``"rear"``, ``"front_left"`` ...).
    speed : float
        V [m/s].
    dt : float
        Step [s].
    description : str
        What the road is, for reports.
    """

    t: np.ndarray
    elevation: np.ndarray
    velocity: np.ndarray
    tracks: tuple
    speed: float
    dt: float
    description: str = ""

    def track(self, name: str) -> tuple:
        """(elevation, velocity) of track ``name``, each of shape (T,)."""
        if name not in self.tracks:
            raise KeyError(f"no track {name!r} in this road; it has {', '.join(self.tracks)}")
        j = self.tracks.index(name)
        return self.elevation[:, j], self.velocity[:, j]


def _grid(V, dt, duration) -> tuple:
    V = _real_option("V (vehicle speed, m/s)", V)
    dt = _real_option("dt", dt)
    duration = _real_option("duration", duration)
    if duration < dt:
        raise ValueError(f"duration must be at least one step dt = {dt:g} s; got {duration:g} s")
    _within_budget(f"duration / dt = {duration:g} s / {dt:g} s", duration / dt + 1,
                   "check dt and duration (a longer step or a shorter record)")
    T = int(math.floor(duration / dt * (1 + 1e-12))) + 1
    return V, dt, duration, np.arange(T) * dt


def _within_budget(what: str, samples: float, fix: str) -> None:
    """Refuse ``samples`` samples (set by ``what``) whose working arrays would exceed the memory budget."""
    nbytes = 8.0 * _DOUBLES_PER_SAMPLE * samples
    if nbytes > _checks._MEMORY_BUDGET:
        raise ValueError(f"{what} gives {samples:.4g} samples, about {nbytes / 2**30:.3g} GiB of working arrays, "
                         f"more than the memory budget of {_checks._MEMORY_BUDGET / 2**30:g} GiB; {fix}")


def _wheelbase(wheelbase) -> float | None:
    return None if wheelbase is None else _real_option("wheelbase (m)", wheelbase)


def iso8608_psd(n, road_class: str = "C", waviness: float = 2.0, Gd: float | None = None) -> np.ndarray:
    """ISO 8608 one-sided spatial PSD Gd(n) = Gd(n0) (n/n0)^-w [m^3], n in cycle/m.

    Parameters
    ----------
    n : array_like
        Spatial frequencies [cycle/m], positive.
    road_class : str
        "A" to "H" (Gd(n0) of ``road.ISO_GD``, the class's geometric mean).
    waviness : float
        w, positive (2 in the standard).
    Gd : float, optional
        Gd(n0) [m^3] instead of the class's.
    """
    gd = _lookup(ISO_GD, road_class, "ISO 8608")
    gd = gd if Gd is None else _real_option("Gd", Gd)
    w = _real_option("waviness", waviness)
    n = np.asarray(n, dtype=float)
    if not (np.isfinite(n).all() and (n > 0).all()):
        raise ValueError("n (spatial frequency, cycle/m) must be finite and positive")
    return gd * (n / N0) ** (-w)


def _band(band) -> tuple:
    try:
        lo, hi = band
    except (TypeError, ValueError):
        raise TypeError(f"band must be (n_min, n_max) in cycle/m; got {band!r}") from None
    lo, hi = _real_option("band[0] (n_min, cycle/m)", lo), _real_option("band[1] (n_max, cycle/m)", hi)
    if not lo < hi:
        raise ValueError(f"band must have n_min < n_max; got {band!r}")
    return lo, hi


def iso8608_profile(road_class: str, V: float, dt: float, duration: float, *, waviness: float = 2.0,
                    Gd: float | None = None, band=ISO8608_BAND, wheelbase: float | None = None,
                    left_right: bool = False, rng=None) -> RoadInput:
    """A random road of ISO 8608 class ``road_class`` driven at speed V (see the module docstring).

    Parameters
    ----------
    road_class : str
        "A" to "H".
    V : float
        Speed [m/s], positive.
    dt : float
        Time step [s]; the spatial step is V dt, whose Nyquist frequency
        1 / (2 V dt) must be above the band.
    duration : float
        Length of the record [s]; samples at t = 0, dt, ... <= duration.
    waviness : float
        w of Gd(n) = Gd(n0) (n/n0)^-w.
    Gd : float, optional
        Gd(n0) [m^3] instead of the class's geometric mean.
    band : (float, float)
        Spatial frequencies [cycle/m] the profile contains.
    wheelbase : float, optional
        Adds rear tracks, the front ones delayed by wheelbase / V.
    left_right : bool
        Two independent tracks (left, right) instead of one.
    rng : numpy Generator or seed

    Returns
    -------
    RoadInput
        Tracks ``("front",)``, ``("front", "rear")``, ``("front_left",
        "front_right")`` or ``("front_left", "front_right", "rear_left", "rear_right")``.
    """
    from scipy import fft

    V, dt, duration, t = _grid(V, dt, duration)
    lo, hi = _band(band)
    wb = _wheelbase(wheelbase)
    if not isinstance(left_right, (bool, np.bool_)):
        raise TypeError(f"left_right must be True or False; got {left_right!r}")
    generator = _generator(rng)
    dx = V * dt
    if hi > 1 / (2 * dx):
        raise ValueError(f"band[1] = {hi:g} cycle/m is above the spatial Nyquist frequency 1/(2 V dt) = "
                         f"{1 / (2 * dx):.4g} cycle/m at V = {V:g} m/s and dt = {dt:g} s; use dt <= "
                         f"{1 / (2 * hi * V):.3g} s or a lower band[1]")
    if 1.0 / lo > V * duration + dx:  # the longest wavelength, not the record, sets the grid
        _within_budget(f"band[0] = {lo:g} cycle/m (a road of 1/band[0] = {1 / lo:.4g} m) at V dt = {dx:g} m",
                       1.0 / (lo * dx), "raise band[0] (ISO 8608 starts at 0.011 cycle/m) or dt")
    nx = fft.next_fast_len(int(math.ceil(max(V * duration + dx, 1.0 / lo) / dx)) + 1, real=True)
    dn = 1.0 / (nx * dx)
    k = np.arange(nx // 2 + 1)
    n = k * dn
    inside = (n >= lo) & (n <= hi) & (k > 0) & (k < nx / 2)
    if inside.sum() < 2:
        raise ValueError(f"band {band!r} holds fewer than 2 spatial frequencies of the grid dn = {dn:.3g} cycle/m")
    amplitude = np.zeros(n.shape)
    amplitude[inside] = np.sqrt(2 * iso8608_psd(n[inside], road_class, waviness, Gd) * dn)
    sides = ("left", "right") if left_right else (None,)
    # irfft: x_j = (2/N) Re sum_k c_k e^(2 pi i k j / N), so c_k = (N/2) a_k e^(i phi_k)
    coeffs = {side: amplitude * np.exp(2j * np.pi * generator.uniform(size=n.shape)) * (nx / 2) for side in sides}
    names, h, d = [], [], []
    for axle, shift in (("front", 0.0), ("rear", wb)):
        for side in sides if shift is not None else ():
            c = coeffs[side] * np.exp(-2j * np.pi * n * shift)
            names.append(axle if side is None else f"{axle}_{side}")
            h.append(fft.irfft(c, nx)[: t.size])
            d.append(fft.irfft(2j * np.pi * n * V * c, nx)[: t.size])
    description = (f"ISO 8608 class {road_class.upper()} (w = {waviness:g}) at {V:g} m/s, band {lo:g}-{hi:g} "
                   "cycle/m")
    return RoadInput(t, np.stack(h, axis=-1), np.stack(d, axis=-1), tuple(names), V, dt, description)


def _event(t, V, dt, start, wheelbase, smooth, jumps, description) -> RoadInput:
    """Sample an event: ``smooth(x) -> (h, dh/dx)`` plus ideal ``jumps`` [(x, height)], at x = V (t - start).

    An ideal jump at time tau becomes the velocity pulse height/dt held over
    the step [t_k, t_k + dt) that contains tau; the elevation samples follow
    from it (the jump is complete at t_{k+1}).
    """
    start = _real_option("start (s)", start, positive=False)
    if start < 0:
        raise ValueError(f"start (s) must be nonnegative; got {start:g}")
    if start > t[-1]:
        raise ValueError(f"start = {start:g} s is after the end of the record ({t[-1]:g} s): nothing would happen")
    names, h, d = [], [], []
    for axle, delay in (("front", 0.0), ("rear", None if wheelbase is None else wheelbase / V)):
        if delay is None:
            continue
        x = V * (t - start - delay)
        hk, slope = smooth(x)
        vk = V * slope
        for where, height in jumps:
            k = int(math.floor((start + delay + where / V) / dt * (1 + 1e-12)))
            if k < t.size:
                vk[k] += height / dt
                hk[k + 1:] += height
        names.append(axle)
        h.append(hk)
        d.append(vk)
    return RoadInput(t, np.stack(h, axis=-1), np.stack(d, axis=-1), tuple(names), V, dt, description)


def _resolved(what: str, span: float, V: float, dt: float) -> None:
    """Refuse a feature of length ``span`` [m] that fewer than MIN_SAMPLES samples resolve at speed V."""
    samples = span / (V * dt)
    if samples < MIN_SAMPLES:
        raise ValueError(f"{what} lasts {span / V:.3g} s at {V:g} m/s: only {samples:.3g} steps of dt = {dt:g} s; "
                         f"at least {MIN_SAMPLES} are needed: use dt <= {span / (MIN_SAMPLES * V):.3g} s")


def _nonzero(name: str, value) -> float:
    value = _real_option(name, value, positive=False)
    if value == 0:
        raise ValueError(f"{name} must be nonzero; got 0")
    return value


def bump(height: float, length: float, V: float, dt: float, duration: float, *, start: float = 0.0,
         wheelbase: float | None = None) -> RoadInput:
    """A cosine bump, h(x) = height/2 (1 - cos(2 pi x / length)) for 0 <= x <= length, 0 elsewhere.

    Parameters
    ----------
    height : float
        Peak elevation [m], nonzero (negative: a dip).
    length : float
        Length along the road [m], positive.
    V, dt, duration : float
        Speed [m/s], step [s] and record length [s].
    start : float
        Time [s] at which the front wheel reaches the bump.
    wheelbase : float, optional
        Adds the rear track (the bump wheelbase / V later).
    """
    height = _nonzero("height (m)", height)
    length = _real_option("length (m)", length)
    V, dt, duration, t = _grid(V, dt, duration)
    _resolved("the bump", length, V, dt)

    def smooth(x):
        on = (x >= 0) & (x <= length)
        arg = 2 * np.pi * x / length
        return (np.where(on, height / 2 * (1 - np.cos(arg)), 0.0),
                np.where(on, height / 2 * (2 * np.pi / length) * np.sin(arg), 0.0))

    return _event(t, V, dt, start, _wheelbase(wheelbase), smooth, [],
                  f"cosine bump {height:g} m x {length:g} m at {V:g} m/s")


def _edge(x, at: float, rise: float, height: float) -> tuple:
    """A half-cosine change of elevation by ``height`` over [at, at + rise] (rise > 0)."""
    s = np.clip((x - at) / rise, 0.0, 1.0)
    on = (x >= at) & (x <= at + rise)
    return height / 2 * (1 - np.cos(np.pi * s)), np.where(on, height / 2 * np.pi / rise * np.sin(np.pi * s), 0.0)


def step(height: float, V: float, dt: float, duration: float, *, length: float = 0.0, start: float = 0.0,
         wheelbase: float | None = None) -> RoadInput:
    """A step of the road by ``height``: half-cosine over ``length`` metres, or ideal (length 0).

    h(x) = height/2 (1 - cos(pi x / length)) for 0 <= x <= length, height beyond.
    An ideal step is the velocity pulse height/dt held over the one step that
    contains it (its integral is the step; exact with a zero-order hold).

    Parameters
    ----------
    height : float
        Change of elevation [m], nonzero (negative: a step down).
    V, dt, duration : float
        Speed [m/s], step [s] and record length [s].
    length : float
        Length of the transition [m], nonnegative.
    start, wheelbase
        As in :func:`bump`.
    """
    height = _nonzero("height (m)", height)
    length = _real_option("length (m)", length, positive=False)
    if length < 0:
        raise ValueError(f"length (m) must be nonnegative; got {length:g}")
    V, dt, duration, t = _grid(V, dt, duration)
    if length > 0:
        _resolved("the step's transition", length, V, dt)
        smooth, jumps = (lambda x: _edge(x, 0.0, length, height)), []
    else:
        smooth, jumps = (lambda x: (np.zeros(x.shape), np.zeros(x.shape))), [(0.0, height)]
    what = "ideal" if length == 0 else f"over {length:g} m"
    return _event(t, V, dt, start, _wheelbase(wheelbase), smooth, jumps,
                  f"step {height:g} m ({what}) at {V:g} m/s")


def pothole(depth: float, length: float, V: float, dt: float, duration: float, *, edge: float = 0.0,
            start: float = 0.0, wheelbase: float | None = None) -> RoadInput:
    """A pothole of ``depth`` and ``length`` with half-cosine edges of ``edge`` metres (0: sharp edges).

    The road drops by ``depth`` over [0, edge], stays down and climbs back
    over [length - edge, length].  Sharp edges are ideal steps (see :func:`step`).

    Parameters
    ----------
    depth : float
        Depth [m], positive.
    length : float
        Length along the road [m], positive, at least 2 edge.
    V, dt, duration : float
        Speed [m/s], step [s] and record length [s].
    edge : float
        Length of each edge [m], nonnegative.
    start, wheelbase
        As in :func:`bump`.
    """
    depth = _real_option("depth (m)", depth)
    length = _real_option("length (m)", length)
    edge = _real_option("edge (m)", edge, positive=False)
    if edge < 0 or 2 * edge > length:
        raise ValueError(f"edge (m) must be between 0 and length/2 = {length / 2:g}; got {edge:g}")
    V, dt, duration, t = _grid(V, dt, duration)
    if edge > 0:
        _resolved("a pothole edge", edge, V, dt)

        def smooth(x):
            down, d1 = _edge(x, 0.0, edge, -depth)
            up, d2 = _edge(x, length - edge, edge, depth)
            return down + up, d1 + d2

        jumps = []
    else:
        _resolved("the pothole", length, V, dt)
        smooth, jumps = (lambda x: (np.zeros(x.shape), np.zeros(x.shape))), [(0.0, -depth), (length, depth)]
    return _event(t, V, dt, start, _wheelbase(wheelbase), smooth, jumps,
                  f"pothole {depth:g} m deep, {length:g} m long (edges {edge:g} m) at {V:g} m/s")


def sine_sweep(amplitude: float, n_start: float, n_end: float, V: float, dt: float, duration: float, *,
               method: str = "log", start: float = 0.0, wheelbase: float | None = None) -> RoadInput:
    """A sinusoidal road whose spatial frequency sweeps from n_start to n_end [cycle/m].

    h(x) = amplitude sin(phi(x)) for x >= 0 (0 before), phi(0) = 0, phi' = 2 pi n(x),
    over the distance X = V (t_end - start) to the end of the record:

    - ``"linear"``: n(x) = n_start + (n_end - n_start) x / X,
      phi = 2 pi (n_start x + (n_end - n_start) x^2 / (2 X));
    - ``"log"``: n(x) = n_start r^(x/X), r = n_end / n_start,
      phi = 2 pi n_start X (r^(x/X) - 1) / ln r.

    At speed V the temporal frequency is f = n V.

    Parameters
    ----------
    amplitude : float
        [m], nonzero.
    n_start, n_end : float
        Spatial frequencies [cycle/m], positive.
    V, dt, duration : float
        Speed [m/s], step [s] and record length [s].
    method : {"log", "linear"}
    start, wheelbase
        As in :func:`bump`.
    """
    amplitude = _nonzero("amplitude (m)", amplitude)
    n1, n2 = _real_option("n_start (cycle/m)", n_start), _real_option("n_end (cycle/m)", n_end)
    if method not in ("log", "linear"):
        raise ValueError(f'method must be "log" or "linear"; got {method!r}')
    if method == "log" and n1 == n2:
        method = "linear"  # a constant frequency: both forms agree, and log divides by ln 1 = 0
    V, dt, duration, t = _grid(V, dt, duration)
    start_checked = _real_option("start (s)", start, positive=False)
    X = V * (t[-1] - start_checked)
    if X <= 0:
        raise ValueError(f"start = {start_checked:g} s leaves no road to sweep before the end ({t[-1]:g} s)")
    _resolved("one period of the sweep", 1.0 / max(n1, n2), V, dt)

    def smooth(x):
        on = x >= 0
        xs = np.where(on, x, 0.0)
        if method == "linear":
            n = n1 + (n2 - n1) * xs / X
            phi = 2 * np.pi * (n1 * xs + (n2 - n1) * xs**2 / (2 * X))
        else:
            r = n2 / n1
            n = n1 * r ** (xs / X)
            phi = 2 * np.pi * n1 * X * (r ** (xs / X) - 1) / math.log(r)
        return (np.where(on, amplitude * np.sin(phi), 0.0),
                np.where(on, amplitude * np.cos(phi) * 2 * np.pi * n, 0.0))

    return _event(t, V, dt, start, _wheelbase(wheelbase), smooth, [],
                  f"{method} sine sweep {amplitude:g} m, {n1:g} to {n2:g} cycle/m at {V:g} m/s")
