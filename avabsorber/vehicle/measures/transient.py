"""Transient simulation of a closed loop on a road profile or event, and transient measures.

The closed loop x' = A x + B1 d, y = C x (:class:`~avabsorber.vehicle.design.ClosedLoop`,
of any design, LQG included) is driven by
the road velocity samples d_k = h'(t_k) of a
:class:`~avabsorber.vehicle.profiles.RoadInput`, discretised exactly for the
hold chosen:

- ``"foh"`` (first-order hold, the default): d linear between samples, exact
  for piecewise-linear d,

      x[k+1] = Phi x[k] + (Gamma1 - Gamma2) d[k] + Gamma2 d[k+1],

  with expm([[A dt, B dt, 0], [0, 0, I], [0, 0, 0]]) = [[Phi, Gamma1, Gamma2], [0, I, I], [0, 0, I]],
  Gamma1 = int_0^dt e^(A s) ds B, Gamma2 = int_0^dt e^(A (dt - s)) (s / dt) ds B;
- ``"zoh"`` (zero-order hold): d held over each step, exact for piecewise-
  constant d: x[k+1] = Phi x[k] + Gamma1 d[k]
  (:func:`~avabsorber.numerics.discretize.discretize`).

Outputs are exact at the samples; their peaks between samples are not seen
(for content at frequency w, a peak is under-read by at most
1 - cos(w dt / 2), about (w dt)^2 / 8): a step with
max|eig(A)| dt > 0.283 (a bound above 1 %) warns with
:class:`~avabsorber.vehicle.simulate.CoarseStepWarning`.

Measures (over the samples, shape S of the designs):

- peak |y| (:func:`peak`), e.g. the peak sprung-mass acceleration and the
  maximum suspension and absorber strokes;
- vibration dose value (ISO 2631-1 eq. 8) VDV = (int a(t)^4 dt)^(1/4)
  (:func:`vdv`, trapezoidal rule) of the raw acceleration, or of the
  frequency-weighted one when ``weighting`` (an ISO 2631-1 weighting's name,
  or a callable) is given or the signal passed is already weighted;
- minimum tyre load F = F_static - k_t (zn - h) (:func:`min_tyre_load`): the
  states are deflections from static equilibrium, so a tyre spring of
  stiffness k_t carries F_static minus k_t times the tyre deflection output;
  F_static is the weight on the wheel (:func:`static_load` for a model with
  one road contact).  F < 0 means the wheel leaves the road (the linear model
  does not, so a negative minimum flags lift-off).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ...numerics._checks import _array, _at, _real_option
from ...numerics.discretize import discretize, foh_discretize
from ...numerics.recursion import lti_recursion
from .limits import G as GRAVITY  # the one gravity of the library
from ..roads.profiles import RoadInput
from .simulate import CoarseStepWarning

__all__ = ["Transient", "PEAK_STEP", "GRAVITY", "simulate_profile", "simulate_samples", "peak", "vdv",
           "min_tyre_load", "static_load"]

PEAK_STEP = 2 * math.sqrt(2 * 0.01)  # (w dt)^2 / 8 = 1 % at w dt = 0.283: above it, sampled peaks may be 1 % low


@dataclass(frozen=True)
class Transient:
    """A simulation of designs over one road.

    Attributes
    ----------
    t : ndarray, shape (T,)
    outputs : dict
        {name: ndarray of shape (*S, T)}.
    road : RoadInput
    hold : {"foh", "zoh"}
    tracks : tuple of str
        The road track driving each of the loop's tracks.
    roles : dict
        {output: role} of the outputs kept (comfort, road_holding, travel, ...):
        where the measures' defaults come from.
    """

    t: np.ndarray
    outputs: dict
    road: RoadInput
    hold: str
    tracks: tuple
    roles: dict = field(default_factory=dict)

    def _with_role(self, role: str, what: str) -> tuple:
        names = tuple(n for n in self.outputs if self.roles.get(n) == role)
        if not names:
            raise ValueError(f"this simulation kept no {role} output ({what}); name one")
        return names

    @property
    def dt(self) -> float:
        return self.road.dt

    def output(self, name: str) -> np.ndarray:
        """The samples of output ``name``, shape (*S, T)."""
        if name not in self.outputs:
            raise KeyError(f"no output {name!r} in this simulation; it has {', '.join(self.outputs)}")
        return self.outputs[name]

    def peak(self, name: str) -> np.ndarray:
        """max_k |y_k| of output ``name``, shape S."""
        return peak(self.output(name))

    def vdv(self, name: str | None = None, weighting: str | Callable | None = None) -> np.ndarray:
        """Vibration dose value of output ``name`` (the first comfort output by default; see :func:`vdv`)."""
        name = self._with_role("comfort", "an acceleration")[0] if name is None else name
        return vdv(self.output(name), self.dt, weighting=weighting)

    def min_tyre_load(self, static_load, tyre_stiffness, deflection: str | None = None) -> np.ndarray:
        """min_k (F_static - k_t deflection_k) [N], shape S (see :func:`min_tyre_load`); the tyre by role."""
        deflection = self._with_role("road_holding", "a tyre deflection")[0] if deflection is None else deflection
        return min_tyre_load(self.output(deflection), static_load, tyre_stiffness)

    def measures(self, static_load=None, tyre_stiffness=None, *, acceleration: str | None = None,
                 strokes: tuple | None = None, deflection: str | None = None,
                 weighting: str | Callable | None = None) -> dict:
        """The transient measures of the outputs present, {measure: array of shape S}.

        ``peak_<acceleration>``, ``vdv_<acceleration>``, ``max_<stroke>`` for
        each stroke present and, with ``static_load`` and ``tyre_stiffness``,
        ``min_tyre_load``.  By default the acceleration is the first comfort
        output, the strokes the travel outputs and the deflection the first
        road-holding output (the layout's roles).
        """
        out = {}
        if acceleration is None:
            comfort = [n for n in self.outputs if self.roles.get(n) == "comfort"]
            acceleration = comfort[0] if comfort else None
        if strokes is None:
            strokes = tuple(n for n in self.outputs if self.roles.get(n) == "travel")
        if deflection is None and static_load is not None:
            deflection = self._with_role("road_holding", "a tyre deflection")[0]
        if acceleration in self.outputs:
            out[f"peak_{acceleration}"] = self.peak(acceleration)
            out[f"vdv_{acceleration}"] = self.vdv(acceleration, weighting)
        for name in strokes:
            if name in self.outputs:
                out[f"max_{name}"] = self.peak(name)
        if (static_load is None) != (tyre_stiffness is None):
            raise TypeError("give static_load and tyre_stiffness together (for the minimum tyre load), or neither")
        if static_load is not None:
            out["min_tyre_load"] = self.min_tyre_load(static_load, tyre_stiffness, deflection)
        return out


def peak(signal) -> np.ndarray:
    """max |y| over the last axis (time), shape signal.shape[:-1]."""
    y = _array("signal", signal, 1)
    if y.shape[-1] == 0:
        raise ValueError("signal must have at least one sample")
    return np.abs(y).max(axis=-1)


def vdv(signal, dt: float, *, weighting: str | Callable | None = None) -> np.ndarray:
    """Vibration dose value VDV = (int_0^T a(t)^4 dt)^(1/4) [m/s^1.75] (ISO 2631-1, eq. 8).

    Integrated by the trapezoidal rule over the samples (last axis).  ISO
    2631-1 defines it on the frequency-weighted acceleration a_w: pass the
    weighted signal, or ``weighting``: the name of a weighting (``"Wk"``,
    ``"Wd"`` ..., filtered by :func:`avabsorber.vehicle.iso2631.filter_signal`
    from rest, zero-order hold) or a callable ``weighting(signal, dt)`` that
    returns it (same shape); without either, this is the VDV of the raw
    signal.

    Parameters
    ----------
    signal : array_like, shape (..., T)
        Acceleration samples at step dt [m/s^2], T >= 2.
    dt : float
        Step [s].
    weighting : str or callable, optional
    """
    dt = _real_option("dt", dt)
    a = _array("signal", signal, 1)
    if isinstance(weighting, str):  # an ISO 2631-1 weighting by name: its analogue filter on the samples
        from .iso2631 import filter_signal

        name = weighting
        weighting = lambda x, h: filter_signal(x, h, name)  # noqa: E731 (names the weighting's errors)
    if weighting is not None:
        if not callable(weighting):
            raise TypeError(f"weighting must be the name of an ISO 2631-1 weighting (e.g. 'Wk') or a callable "
                            f"weighting(signal, dt) -> weighted signal; got {type(weighting).__name__}")
        weighted = _array("weighting(signal, dt) (the weighted signal)", weighting(a, dt), 1)
        if weighted.shape != a.shape:
            raise ValueError(f"weighting(signal, dt) must return the signal's shape {a.shape}; got {weighted.shape}")
        a = weighted
    if a.shape[-1] < 2:
        raise ValueError(f"signal must have at least 2 samples in time (last axis); got shape {a.shape}")
    a4 = a**4
    integral = dt * (a4.sum(axis=-1) - (a4[..., 0] + a4[..., -1]) / 2)
    return integral ** 0.25


def min_tyre_load(deflection, static_load, tyre_stiffness) -> np.ndarray:
    """min over time of the tyre load F = F_static - k_t (zn - h) [N], shape deflection.shape[:-1].

    Parameters
    ----------
    deflection : array_like, shape (..., T)
        Tyre deflection zn - h [m] from static equilibrium (the models'
        ``tyre_deflection`` output; positive = the tyre extends).
    static_load : float or array_like
        F_static [N], the weight the tyre carries at rest (positive), e.g.
        :func:`static_load`; broadcasts against the batch.
    tyre_stiffness : float or array_like
        k_t [N/m], positive (the model's tyre spring, ``kp`` in the paper).
    """
    x = _array("deflection", deflection, 1)
    F = _array("static_load (N)", static_load, 0)
    k = _array("tyre_stiffness (N/m)", tyre_stiffness, 0)
    if not (F > 0).all():
        raise ValueError(f"static_load (N) must be positive (the weight on the tyre); got {static_load!r}")
    if not (k > 0).all():
        raise ValueError(f"tyre_stiffness (N/m) must be positive; got {tyre_stiffness!r}")
    try:
        return F - k * x.max(axis=-1)
    except ValueError:
        raise ValueError(f"static_load {F.shape} and tyre_stiffness {k.shape} must broadcast against the "
                         f"designs' batch {x.shape[:-1]}") from None


def static_load(model, g: float = GRAVITY, **params) -> np.ndarray:
    """Weight on the road contact of a model with one road input, F = g sum(masses) [N].

    Every body of a layout hangs, through its chain of elements, from a road
    node; with one road node the tyre carries all of them.  The masses are
    the parameters of kind ``"mass"``, one per body (two states each); any
    other structure is refused.  (:func:`~avabsorber.vehicle.limits.static_equilibrium`
    gives the same load as -k_t times the static tyre deflection, by solving
    the equilibrium of every body; the tests check one against the other.)
    """
    from ..models.model import load_model

    model = load_model(model)
    g = _real_option("g (m/s^2)", g)
    if len(model.disturbances) != 1:
        raise ValueError(f"{model.name}: static_load needs a model with one road contact; it has "
                         f"{len(model.disturbances)} ({', '.join(model.disturbances)}): pass the load of each wheel")
    kinds = tuple(getattr(model.module, "PARAMETER_KINDS", ()))
    masses = [p for p, kind in zip(model.parameters, kinds) if kind == "mass"]
    if len(kinds) != len(model.parameters) or 2 * len(masses) != model.n:
        raise ValueError(f"{model.name}: cannot tell the mass of every body (mass parameters {masses}, "
                         f"{model.n} states); pass static_load explicitly")
    model.state_space(**params)  # checks the parameters by name and value
    values = [np.asarray(params[p], dtype=float) for p in masses]
    return g * sum(values)


def _closed_loop(system):
    """``system`` if it is a ClosedLoop whose every member succeeded."""
    from ..loop.closed_loop import ClosedLoop

    loop = system
    if not isinstance(loop, ClosedLoop):
        raise TypeError(f"closed_loop must be a ClosedLoop (from design); got {type(system).__name__}")
    if not loop.outcome.ok:
        raise ValueError(f"closed_loop: the design failed{_at(loop.outcome.failed)}; simulate the members that "
                         "succeeded")
    return loop


def _check_road_speed(loop, road: RoadInput) -> None:
    """Refuse a road made at another speed than the one a loop's wheelbase delays are for."""
    if loop.delayed and loop.speed is not None:
        speed = np.asarray(loop.speed, dtype=float)
        if np.any(np.abs(road.speed - speed) > 1e-9 * speed):
            raise ValueError(f"road: made at {road.speed:g} m/s, but the loop's wheelbase delays are for "
                             f"{float(np.max(speed)):g} m/s; make the road at the loop's speed (or design at the "
                             "road's)")


def _tracks(road: RoadInput, disturbances: tuple, tracks) -> tuple:
    q = len(disturbances)
    if tracks is None:
        if len(road.tracks) != q:
            raise ValueError(f"tracks: the road has {len(road.tracks)} tracks ({', '.join(road.tracks)}) and the "
                             f"model {q} road input(s) ({', '.join(disturbances)}); choose one track per input, "
                             f"e.g. tracks={road.tracks[:q]!r}")
        return road.tracks
    names = (tracks,) if isinstance(tracks, str) else tuple(tracks)
    if len(names) != q:
        raise ValueError(f"tracks must name {q} road track(s), one per model input ({', '.join(disturbances)}); "
                         f"got {names!r}")
    for name in names:
        if name not in road.tracks:
            raise ValueError(f"tracks: no track {name!r} in this road; it has {', '.join(road.tracks)}")
    return names


def _output_names(loop, outputs) -> tuple:
    if outputs is None:
        return tuple(loop.outputs)
    names = (outputs,) if isinstance(outputs, str) else tuple(outputs)
    if not names or not all(isinstance(n, str) for n in names):
        raise TypeError(f"outputs must be a non-empty sequence of output names (str); got {outputs!r}")
    for n in names:
        loop.model.output_index(n)  # names the unknown one
    return names


def _warn_coarse(A: np.ndarray, dt: float) -> None:
    h = np.abs(np.linalg.eigvals(A.reshape((-1,) + A.shape[-2:]))).max() * dt
    if h > PEAK_STEP:
        warnings.warn(CoarseStepWarning(
            f"dt = {dt:g} s is coarse for the fastest mode (max|eig(A)| dt = {h:.3g} > {PEAK_STEP:.3g}): the "
            f"outputs are exact at the samples, but a peak between them may be read up to {1 - math.cos(h / 2):.1%} "
            f"low; dt <= {PEAK_STEP / h * dt:.3g} s keeps it below 1 %"), stacklevel=3)


def simulate_profile(closed_loop, road: RoadInput, *, hold: str = "foh", outputs=None, tracks=None,
                     x0=None) -> Transient:
    """Simulate designs over a road profile or event (exact for the hold chosen; see the module).

    Parameters
    ----------
    closed_loop : ClosedLoop
        Batch shape S; every member must be a design that succeeded.  An
        LQG loop is simulated with noise-free sensors; a loop whose road
        contacts are tied by the wheelbase delay feeds each contact its
        track delayed exactly (``hold="zoh"`` for any delay, ``"foh"`` for
        delays that are whole steps).
    road : RoadInput
        From :mod:`avabsorber.vehicle.profiles`; its step dt is the simulation's.
    hold : {"foh", "zoh"}
        How the velocity samples are joined: linearly (exact for
        piecewise-linear d) or held (exact for piecewise-constant d).
    outputs : str or sequence of str, optional
        Output names to keep (all by default).
    tracks : str or sequence of str, optional
        The road track of the profile for each of the loop's tracks (its
        road inputs, or for a wheelbase loop each track named by its front
        contact); by default the road's tracks, when there are as many.
    x0 : array_like, shape (n,) or (*S, n), optional
        Initial state (zero: at rest in static equilibrium).

    Returns
    -------
    Transient
        Outputs of shape (*S, T) and the measures.
    """
    loop = _closed_loop(closed_loop)
    if not isinstance(road, RoadInput):
        raise TypeError(f"road must be a RoadInput (from avabsorber.vehicle.profiles); got {type(road).__name__}")
    if hold not in ("foh", "zoh"):
        raise ValueError(f'hold must be "foh" or "zoh"; got {hold!r}')
    _check_road_speed(loop, road)
    names = _output_names(loop, outputs)
    chosen = _tracks(road, _loop_track_names(loop), tracks)
    d = np.stack([road.track(name)[1] for name in chosen], axis=-1)  # (T, q)
    rows = [loop.output_index(n) for n in names]
    A, C = loop.A, loop.C[..., rows, :]
    shape, n = loop.shape, A.shape[-1]
    _warn_coarse(A, road.dt)
    if not loop.delayed:  # the columns' tie to the tracks, E0, without delay
        B = loop.B1 @ loop.tracks.combination()
        x = np.zeros(shape + (n,)) if x0 is None else _initial(x0, shape + (n,))
        y = _simulate(A, B, C, d, road.dt, hold, x)
    else:
        y = _simulate_delayed(loop, C, d, road.dt, hold, x0)
    roles = getattr(loop.model, "output_roles", {})
    return Transient(road.t, {name: y[..., i, :] for i, name in enumerate(names)}, road, hold, chosen,
                     {name: roles.get(name, "none") for name in names})


def _loop_track_names(loop) -> tuple:
    """The loop's q road tracks by name: its road columns, or each track by its front contact."""
    if loop.tracks.track == tuple(range(loop.tracks.r)):
        return tuple(loop.road_names)
    from ..roads.tracks import _track_names

    return _track_names(loop.model, loop.tracks) if loop.tracks.r == len(loop.model.disturbances) else tuple(
        f"track{k + 1}" for k in range(loop.tracks.q))


def _simulate_delayed(loop, C, d: np.ndarray, dt: float, hold: str, x0) -> np.ndarray:
    """(*S, p, T): every road column fed its track's samples delayed by its own tau, exactly.

    With ``hold="zoh"`` any delay is exact (each step splits where the
    delayed held sample changes, :func:`~avabsorber.vehicle.delay.simulate_delayed_lti`);
    with ``"foh"`` a delay is exact when it is a whole number of steps (the
    shifted piecewise-linear road is then piecewise linear on the same grid);
    another delay is refused rather than approximated.
    """
    from .delayed_simulation import simulate_delayed_lti

    if x0 is not None:
        raise ValueError("x0: a loop with delayed road contacts starts at rest (the delayed road before t = 0 is "
                         "zero); leave x0 out")
    shape, tracks = loop.shape, loop.tracks
    delay = np.broadcast_to(tracks.delay, shape + (tracks.r,))
    if hold == "zoh":
        dd = np.broadcast_to(d.reshape((d.shape[0],) + (1,) * len(shape) + (1, d.shape[-1])),
                             (d.shape[0],) + shape + (1, d.shape[-1]))
        y = simulate_delayed_lti(loop.A, loop.B1, C, dd, tracks, dt)  # (*S, 1, T, p)
        return np.swapaxes(y[..., 0, :, :], -1, -2)
    steps = delay / dt
    m = np.rint(steps)
    if np.any(np.abs(steps - m) > 1e-9 * np.maximum(1.0, steps)):
        worst = float(delay.flat[np.argmax(np.abs(steps - m))])
        raise ValueError(f"hold='foh': the delay {worst:g} s is not a whole number of steps dt = {dt:g} s, so the "
                         "shifted road is not piecewise linear on the grid; use hold='zoh' (exact for any "
                         "delay) or a dt that divides the delays")
    T = d.shape[0]
    k = np.arange(T).reshape((T,) + (1,) * len(shape))
    cols = np.zeros((T,) + shape + (tracks.r,))
    for j, track in enumerate(tracks.track):
        idx = k - m[..., j].astype(int)
        cols[..., j] = np.where(idx >= 0, d[np.maximum(idx, 0), track], 0.0)
    x = np.zeros(shape + (loop.A.shape[-1],))
    return _simulate(loop.A, loop.B1, C, cols, dt, hold, x)


def simulate_samples(A, B, C, d, dt: float, *, hold: str = "foh", x0=None) -> np.ndarray:
    """Outputs y_k = C x_k of x' = A x + B d for input samples d_k joined by ``hold`` (exact; see the module).

    Parameters
    ----------
    A : array_like, shape (*S, n, n)
    B : array_like, shape (*S, n, q)
    C : array_like, shape (*S, p, n)
    d : array_like, shape (T, q)
        Input samples at t_k = k dt, shared by the designs (T >= 2).
    dt : float
        Step [s].
    hold : {"foh", "zoh"}
    x0 : array_like, shape (n,) or (*S, n), optional
        Initial state (zero by default).

    Returns
    -------
    ndarray, shape (*S, p, T)
    """
    if hold not in ("foh", "zoh"):
        raise ValueError(f'hold must be "foh" or "zoh"; got {hold!r}')
    dt = _real_option("dt", dt)
    A = _array("A", A, 2)
    n = A.shape[-1]
    if A.shape[-2] != n:
        raise ValueError(f"A must have shape (..., n, n); got {A.shape}")
    B = _array("B", B, 2)
    C = _array("C", C, 2)
    if B.shape[-2] != n or C.shape[-1] != n:
        raise ValueError(f"B must be (..., {n}, q) and C (..., p, {n}) to match A; got B {B.shape} and C {C.shape}")
    d = _array("d", d, 2)
    if d.ndim != 2 or d.shape[-1] != B.shape[-1] or d.shape[0] < 2:
        raise ValueError(f"d must have shape (T, {B.shape[-1]}) with T >= 2 samples; got {d.shape}")
    try:
        shape = np.broadcast_shapes(A.shape[:-2], B.shape[:-2], C.shape[:-2])
    except ValueError:
        raise ValueError(f"batch shapes do not broadcast: A {A.shape}, B {B.shape}, C {C.shape}") from None
    x = np.zeros(shape + (n,)) if x0 is None else _initial(x0, shape + (n,))
    return _simulate(A, B, C, d, dt, hold, x)


def _simulate(A, B, C, d, dt: float, hold: str, x: np.ndarray) -> np.ndarray:
    """y (*S, p, T) of the held samples d (T, c) shared by every member, or (T, *S, c) a member's own."""
    if hold == "zoh":
        Phi, G = discretize(A, B, dt)
        u = d[:-1]
    else:  # x[k+1] = Phi x[k] + (G1 - G2) d[k] + G2 d[k+1]: one input of the two samples
        Phi, G1, G2 = foh_discretize(A, B, dt)
        G, u = np.concatenate([G1 - G2, G2], axis=-1), np.concatenate([d[:-1], d[1:]], axis=-1)
    shape = np.broadcast_shapes(Phi.shape[:-2], G.shape[:-2], x.shape[:-1], C.shape[:-2],
                                d.shape[1:-1] if d.ndim > 2 else ())
    wide = lambda M: np.broadcast_to(M, shape + M.shape[-2:])
    # one realisation a member (R = 1); the T - 1 steps between the samples, then the last state's output
    u = (u.reshape(u.shape[:1] + (1,) * len(shape) + u.shape[-1:]) if d.ndim == 2 else u)[..., None, :]
    y, x_end = lti_recursion(wide(Phi), wide(G), wide(C), u, np.broadcast_to(x, shape + x.shape[-1:])[..., None, :])
    y = np.concatenate([y, (x_end @ np.swapaxes(wide(C), -1, -2))[None]], axis=0)  # (T, *S, 1, p)
    return np.moveaxis(y[..., 0, :], 0, -1)


def _initial(x0, shape: tuple) -> np.ndarray:
    x0 = _array("x0", x0, 1)
    try:
        return np.array(np.broadcast_to(x0, shape))
    except ValueError:
        raise ValueError(f"x0 must have shape (n,) or (*S, n) broadcasting to {shape} (n = {shape[-1]} states); "
                         f"got {x0.shape}") from None
