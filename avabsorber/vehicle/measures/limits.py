"""Static sag under gravity, dynamic tyre load and the probabilities of lift-off and of travel limits.

Static equilibrium of any model
-------------------------------
The generated models leave gravity out of their equations of motion (their
states are deviations from the static equilibrium).  Gravity is a force
-m g on every body's heave coordinate and no moment: the layouts measure a
rigid body's heave at its centre of mass and its pitch and roll about it
(lever arms from the centre of mass, :mod:`avabsorber.derive.kinematics`;
mass matrix diag(masses, inertias) plus inerters, ``derive/equations.py``),
and a massless node carries no weight.  The input that this force makes in
the state equation is derived from the model itself, by the equivalence of
gravity with a uniform upward acceleration g of the ground (Einstein's
elevator): in a frame rising with every road at constant acceleration g the
equations of the model hold with gravity added, and the states change only
by a uniform translation.  Let u be the state of the whole vehicle and its
roads moving up together at unit speed, nothing deformed (velocity states of
heights 1, of angles 0, every deflection 0).  It solves

    A u + B1 1 = r                                              (1)

with r the rates of the road-elevation states (1 on each, 0 elsewhere; r = 0
when the road velocity is the input, h' = d, as in the paper's eq. 4; the
shaped roads h' = -w0 h + d of the full car have their elevations as states,
``ROAD_CUTOFF``).  Gravity adds x' = A x + B1 d + B2 u - g u: every velocity
of a height, a massless inerter node's included, gains -g; a pitch or roll
velocity gains nothing.  u is normalised so that its largest entry is 1
(the velocities' unit per time unit is then that of g) and every entry is
checked to be 1 or 0.  On a level road (d = 0, road elevations 0) with the
actuators off (the plant's A; a controller acts on deviations from this
state), the static state solves

    A x_s = g u.                                                (2)

For the paper's quarter car this is the old ``K x_def = g 1`` of the
velocity rows: with the absorber, x5 = zd - zs = -md g/kd, x1 = zs - zn =
-(ms + md) g/k, x3 = zn - h = -(ms + mn + md) g/kp (negative: compressed,
z upwards).  A body held by no spring (A singular) has no static
equilibrium and is refused; singularity is judged on A equilibrated by rows
and columns (Ruiz), so the verdict does not depend on the units of the
states or of time.  The static generalised coordinates are q_s = T x_s
(``coordinates()``, road elevations 0): heights [m] and angles [rad].

Tyre load and travel limits
---------------------------
A tyre is a spring kt between a wheel and a road, so its force is
F = -kt (zn - h) (compression positive): static load F_s = -kt x_t,s (= g
times every mass the tyre carries, by the equilibrium), dynamic load
-kt x_t,dyn, and the road-holding ratio

    r = kt rms(x_t) / F_s = rms(x_t) / |x_t,s|

in which kt cancels: it follows from the tyre deflection's r.m.s. and its
static value alone.  The tyres of a model are its length outputs whose rate
the road velocity enters directly (C B1 != 0: a deflection to a road;
:func:`tyre_outputs`).  The tyre lifts off when the total load is negative,
x_t,dyn > |x_t,s|; for the stationary zero-mean Gaussian response to white
road velocity the probability (the fraction of time) is

    P(lift-off) = P(N(0, 1) > 1/r) = erfc(1 / (sqrt2 r)) / 2.

A travel y (suspension or absorber stroke about its static position)
exceeds a symmetric limit L (bump and rebound stops at +-L) with probability

    P(|y| > L) = erfc(L / (sqrt2 rms(y))).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...numerics._balance import _equilibrate
from ...numerics._checks import _array, _at, _real_option

__all__ = [
    "G", "StaticEquilibrium", "static_equilibrium", "static_deflections", "tyre_outputs", "TyreLoad", "tyre_load",
    "lift_off_probability", "exceedance_probability", "travel_exceedance", "TravelLimitWarning", "check_travel",
    "stop_gaps",
]

G = 9.81  # m/s^2, standard gravity as used throughout

_COND_LIMIT = 1e12  # condition of the equilibrated A above which a body is taken as not held by springs
_UNIT_TOL = 1e-8  # entries of the normalised translation u within this of 1 or 0 are taken as 1 or 0


@dataclass(frozen=True)
class StaticEquilibrium:
    """The static state of a model under gravity (actuators off, level road).

    Attributes
    ----------
    state : ndarray, shape (*S, n)
        x_s of eq. (2): the static deflection of every element, zero
        velocities (and zero road elevations) [m, m/s, rad/s].
    states : tuple of str
        The state names (``model.states``).
    displacement : dict
        {coordinate: ndarray of shape S}: the static generalised coordinates
        q_s = T x_s with the road at 0 (``model.coordinate_names``: heights
        [m], the sag, negative downwards; pitch and roll [rad]).
    deflections : dict
        {output: ndarray of shape S}: the static value of every length
        output (unit m) of the model, e.g. ``"tyre_deflection"``.
    g : float
        The gravity used [m/s^2].
    """

    state: np.ndarray
    states: tuple
    displacement: dict
    deflections: dict
    g: float


def _road_rates(model, A: np.ndarray, B1: np.ndarray) -> np.ndarray:
    """r of eq. (1): 1 on each road-elevation state (the last ones of a shaped road), else 0."""
    n, k = A.shape[-1], B1.shape[-1]
    r = np.zeros(n)
    if not model.road_cutoff:
        return r
    rows = np.arange(n - k, n)
    off = np.array(A[..., rows, :])
    off[..., np.arange(k), rows] = 0.0
    if k > n or np.any(off != 0) or np.any(B1[..., rows, :] != np.eye(k)):
        raise ValueError(f"{model.name}: with a shaped road ({model.road_cutoff!r}) its last {k} states must be "
                         f"the road elevations, h' = -{model.road_cutoff} h + d; they are not")
    r[rows] = 1.0
    return r


def _translation(model, A: np.ndarray, B1: np.ndarray) -> np.ndarray:
    """u of eq. (1), shape (*S, n): 1 on every velocity of a height, 0 elsewhere (module docstring)."""
    u = np.linalg.solve(A, (_road_rates(model, A, B1) - B1.sum(axis=-1))[..., None])[..., 0]
    u = u / np.abs(u).max(axis=-1, keepdims=True)
    one, zero = np.abs(u - 1) <= _UNIT_TOL, np.abs(u) <= _UNIT_TOL
    if not (one | zero).all():
        bad = ~(one | zero).all(axis=-1)
        first = u[tuple(np.argwhere(bad)[0])] if bad.ndim else u
        shown = np.array2string(first, precision=3, max_line_width=10**6)
        raise ValueError(f"{model.name}: a uniform translation of the vehicle moves its states by {shown}, not by "
                         f"1 or 0{_at(bad)}: its velocity states are not all in one unit, or B1 is not the "
                         "road-velocity input")
    return one.astype(float)


def _check_held(model, A: np.ndarray) -> None:
    cond = np.linalg.cond(_equilibrate(A))  # units of the states and of time removed
    bad = ~(cond < _COND_LIMIT)
    if bad.any():
        raise ValueError(f"{model.name}: no static equilibrium{_at(bad)}: a body is not held by springs "
                         f"(A is singular, condition {float(np.max(cond)):.3g} after scaling)")


def _velocity_rows(model) -> tuple:
    """{coordinate: the state that is its rate} for the coordinates with one (``STATE_DEFINITIONS``)."""
    defs = tuple(model.state_definitions)
    return {c: defs.index(c + "'") for c in model.coordinate_names if c + "'" in defs}


def _plant(system, params: dict) -> tuple:
    """(model, open-loop A, B1, C of the outputs with u = 0, coordinates T or None) of a model or a loop."""
    from ..loop.closed_loop import ClosedLoop
    from ..models.model import load_model

    if isinstance(system, ClosedLoop):
        if params:
            raise TypeError(f"parameters ({', '.join(sorted(params))}) are only for a model; "
                            "a ClosedLoop already has its matrices")
        model = system.model
        if system.plant is not None:  # the plant does not depend on whether the controller's design succeeded  # the model's own states, actuators off: no filter, Pade or estimator states
            A, B1, _, C, _ = (np.asarray(M) for M in system.plant)
            return model, A, B1, C, None
        if not system.outcome.ok:
            raise ValueError(f"closed_loop: the design failed{_at(system.outcome.failed)}; "
                             "its static state is that of its model: use static_equilibrium(model, **params)")
        A = np.asarray(system.lqr.A if system.lqr is not None else system.A)
        B1, C = np.asarray(system.B1), np.asarray(system.C)
        if A.shape[-1] != model.n or B1.shape[-2:] != (model.n, len(model.disturbances)):
            raise ValueError(f"{model.name}: the closed loop has {A.shape[-1]} states and {B1.shape[-1]} "
                             f"inputs, not the model's {model.n} and {len(model.disturbances)}; its static "
                             "state is that of its model: use static_equilibrium(model, **params)")
        # rows of C: C - D G; a length output has D = 0 (a function of the states; checked on the model route)
        return model, A, B1, C, None
    model = load_model(system)
    A, B1, _ = model.state_space(**params)
    C, D = model.output_matrices(**params)
    lengths = [i for i, u in enumerate(model.output_units) if u == "m"]
    if lengths and np.any(D[..., lengths, :] != 0):
        raise ValueError(f"{model.name}: a length output depends on the controls; its static value is undefined")
    T = model.coordinates(**params)[0] if hasattr(model.module, "coordinates") else None
    return model, A, B1, C, T


def static_equilibrium(system, g: float = G, **params) -> StaticEquilibrium:
    """Static state of any model under gravity, actuators off, eqs. (1)-(2) of the module docstring.

    Parameters
    ----------
    system : str, path, Model or ClosedLoop
        A model with its parameters (``**params``), or a closed loop (its
        plant's open-loop A is used: the static state does not depend on
        the controller, which acts on deviations from it; a
        :class:`~avabsorber.vehicle.loop.closed_loop.ClosedLoop` with delays gives its
        model's states, without the Pade states of the road).
    g : float
        Gravity [m/s^2] (the velocity states' unit per time unit), finite
        and positive.
    **params
        The model's parameters (weights are ignored), broadcasting to S.

    Returns
    -------
    StaticEquilibrium
        For a closed loop, the coordinates follow from T = V A^-1 (q' = V x
        picks each coordinate's velocity state; q' = T x' = T A x): those
        without a velocity state of their own (a Maxwell node's position) are
        given for a model with its parameters only.
    """
    g = _real_option("g", g)
    model, A, B1, C, T = _plant(system, params)
    _check_held(model, A)
    u = _translation(model, A, B1)
    state = np.linalg.solve(A, g * u[..., None])[..., 0]
    if T is not None:
        q = np.einsum("...ci,...i->...c", T, np.broadcast_to(state, T.shape[:-2] + (model.n,)))
        displacement = {c: q[..., i] for i, c in enumerate(model.coordinate_names)}
    else:  # q_s = T x_s = V A^-1 x_s
        z = np.linalg.solve(A, state[..., None])[..., 0]
        displacement = {c: z[..., i] for c, i in _velocity_rows(model).items()}
    lengths = [i for i, unit in enumerate(model.output_units) if unit == "m"]
    y = np.einsum("...pi,...i->...p", C[..., lengths, :], np.broadcast_to(state, C.shape[:-2] + (model.n,)))
    return StaticEquilibrium(
        state=state, states=tuple(model.states), displacement=displacement,
        deflections={model.outputs[j]: y[..., k] for k, j in enumerate(lengths)}, g=g)


def static_deflections(model, g: float = G, **params) -> np.ndarray:
    """Static deflection under gravity of each nonlinear element of ``model``, shape (*S, J) [m].

    ``e_static = Ce x_s``: the elements' deflection rows (``nonlinear_matrices``) at the static state
    x_s of :func:`static_equilibrium` (negative: compressed; a tyre carries its static load
    ``-kp e_static``).  The argument ``e_static`` of the model's ``element_forces`` and ``rhs``.

    Parameters
    ----------
    model : str, path or Model
        The model, with its parameters ``**params`` (weights and nonlinear parameters are ignored).
    g : float
        Gravity [m/s^2], finite and positive.
    """
    from ..models.model import load_model

    model = load_model(model)
    ignored = set(model.weights) | set(model.nonlinear.parameters)
    params = {k: v for k, v in params.items() if k not in ignored}
    state = static_equilibrium(model, g, **params).state
    Ce = model.nonlinear_matrices(**params)[2]
    return np.einsum("...ji,...i->...j", Ce, np.broadcast_to(state, Ce.shape[:-2] + (model.n,)))


def tyre_outputs(system, **params) -> tuple:
    """The tyre deflections of a model or closed loop: its outputs of role ``road_holding``, in their order."""
    from ..loop.closed_loop import ClosedLoop
    from ..models.model import load_model

    if isinstance(system, ClosedLoop):
        if params:
            raise TypeError(f"parameters ({', '.join(sorted(params))}) are only for a model; "
                            "a ClosedLoop already has its matrices")
        return system.model.outputs_with_role("road_holding")
    return load_model(system).outputs_with_role("road_holding")


def _ratio(name: str, value) -> np.ndarray:
    r = _array(name, value, 0)
    if (r < 0).any():
        raise ValueError(f"{name} must be nonnegative; got smallest {float(r.min())!r}")
    return r


def lift_off_probability(ratio) -> np.ndarray:
    """P(lift-off) = erfc(1/(sqrt2 r))/2 for the ratio r = rms(dynamic load)/static load (Gaussian).

    Parameters
    ----------
    ratio : array_like
        Nonnegative road-holding ratios r (e.g. :attr:`TyreLoad.ratio`).
    """
    from scipy.special import erfc

    r = _ratio("ratio (rms dynamic tyre load / static load)", ratio)
    with np.errstate(divide="ignore"):
        return 0.5 * erfc(1.0 / (math.sqrt(2.0) * r))


def exceedance_probability(rms, limit) -> np.ndarray:
    """P(|y| > L) = erfc(L/(sqrt2 rms)) for a zero-mean Gaussian y of r.m.s. ``rms`` (two-sided).

    Parameters
    ----------
    rms : array_like
        Nonnegative r.m.s. values (the stationary r.m.s. of a travel) [m].
    limit : array_like
        Positive limits L (the travel to the stops, each way) [m]; broadcasts against ``rms``.
    """
    from scipy.special import erfc

    s = _ratio("rms", rms)
    L = _array("limit", limit, 0)
    if (L <= 0).any():
        raise ValueError(f"limit must be positive (the travel to the stops, each way); got smallest {float(L.min())!r}")
    try:
        np.broadcast_shapes(s.shape, L.shape)
    except ValueError:
        raise ValueError(f"rms {s.shape} and limit {L.shape} must broadcast to one shape") from None
    with np.errstate(divide="ignore"):
        return erfc(L / (math.sqrt(2.0) * s))


@dataclass(frozen=True)
class TyreLoad:
    """Road holding of a batch of designs.

    Attributes
    ----------
    ratio : ndarray, shape S
        kp rms(x_t) / static load = rms(x_t) / |x_t,s|.
    lift_off : ndarray, shape S
        Gaussian probability (fraction of time) that the tyre leaves the road.
    rms_deflection, static_deflection : ndarray, shape S
        rms(x_t) and x_t,s [m].
    """

    ratio: np.ndarray
    lift_off: np.ndarray
    rms_deflection: np.ndarray
    static_deflection: np.ndarray


def _closed(closed_loop):
    from ..loop.closed_loop import ClosedLoop

    if not isinstance(closed_loop, ClosedLoop):
        raise TypeError(f"closed_loop must be a ClosedLoop (from design); "
                        f"got {type(closed_loop).__name__}")
    return closed_loop


def _required_W(W) -> None:
    if W is None:
        raise TypeError("W (road-velocity intensity, m^2/s) is required: r.m.s. values scale with sqrt(W); "
                        "e.g. road.iso_intensity('C', V)")


def tyre_load(closed_loop, W, *, tyre=None, g: float = G):
    """Dynamic tyre load relative to the static load, and the probability of lift-off.

    Parameters
    ----------
    closed_loop : ClosedLoop
        Any closed loop (one with delays, ``loop.delayed``,
        takes its r.m.s. with the exact delay).
    W : float, array_like or IntensityMatrix
        Road-velocity intensity [m^2/s] (required).
    tyre : str or sequence of str, optional
        The output that is the tyre deflection (a length output, 'zn - h'),
        or several of them; by default every tyre of the model
        (:func:`tyre_outputs`): one :class:`TyreLoad`, or a dict for a half
        or full car.
    g : float
        Gravity [m/s^2].

    Returns
    -------
    TyreLoad, or {tyre: TyreLoad} for a sequence of tyres
    """
    cl = _closed(closed_loop)
    _required_W(W)
    if tyre is None:  # every tyre of the model: one TyreLoad for one tyre, a dict for several
        tyres = tyre_outputs(cl)
        if not tyres:
            raise ValueError(f"{cl.model.name} has no tyre-deflection output (a length output to a road); "
                             "name one with tyre=")
        tyre = tyres[0] if len(tyres) == 1 else tyres
    if isinstance(tyre, (list, tuple)):
        if not tyre or not all(isinstance(t, str) for t in tyre):
            raise TypeError(f"tyre must be an output name or a non-empty sequence of them; got {tyre!r:.80}")
        return {t: tyre_load(cl, W, tyre=t, g=g) for t in tyre}
    if not isinstance(tyre, str):
        raise TypeError(f"tyre must be an output name (str) or a sequence of them; got {type(tyre).__name__}")
    cl.model.output_index(tyre)  # names an unknown output
    static = static_equilibrium(cl, g)
    if tyre not in static.deflections:
        raise ValueError(f"tyre must be a length output (m) of {cl.model.name}, the tyre deflection; "
                         f"{tyre!r} is in {cl.model.output_units[cl.model.output_index(tyre)]}")
    xs = static.deflections[tyre]
    if np.any(xs == 0):
        raise ValueError(f"output {tyre!r} carries no static load (its static deflection is 0): it is not the tyre")
    rms = _stationary_rms(cl, W)[tyre]
    ratio = rms / np.abs(xs)
    failed = np.isnan(ratio)  # members of an errors="nan" loop that failed (their rms is NaN, warned once)
    lift = np.where(failed, np.nan, lift_off_probability(np.where(failed, 0.0, ratio)))
    return TyreLoad(ratio, lift, rms, np.broadcast_to(xs, np.shape(rms)))


def _limits_or_stops(cl, limits: dict | None) -> dict:
    """``limits`` checked, or the layout's stop gaps (refused where it has none across a travel)."""
    if limits is None:
        limits = stop_gaps(cl.model)
        if not limits:
            raise ValueError(f"{cl.model.name}: its layout has no stops across a travel output; give limits=")
    _travel_limits(cl, limits)
    return limits


def travel_exceedance(closed_loop, W, limits: dict | None = None) -> dict:
    """P(|travel| > limit) for each output in ``limits`` ({output: limit [m]}), {output: array of shape S}.

    Travels are about the static position (the r.m.s. of the stationary
    response), the limits symmetric (module docstring); by default the
    layout's stop gaps (:func:`stop_gaps`).
    """
    cl = _closed(closed_loop)
    _required_W(W)
    limits = _limits_or_stops(cl, limits)
    rms = _stationary_rms(cl, W)
    # NaN where a member of an errors="nan" loop failed (its rms is NaN, warned once)
    return {name: np.where(np.isnan(rms[name]), np.nan, exceedance_probability(np.nan_to_num(rms[name]), limit))
            for name, limit in limits.items()}


def _travel_limits(cl, limits) -> None:
    """Refuse anything but a non-empty {travel output (m): limit}, by name."""
    if not isinstance(limits, dict) or not limits:
        raise TypeError(f"limits must be a non-empty dict {{output name: limit in m}}; got {limits!r:.80}")
    for name in limits:
        if not isinstance(name, str):
            raise TypeError(f"limits keys must be output names (str); got {name!r}")
        row = cl.model.output_index(name)
        if cl.model.output_units and cl.model.output_units[row] != "m":
            raise ValueError(f"limits: output {name!r} is in {cl.model.output_units[row]}, not a travel (m)")


class TravelLimitWarning(UserWarning):
    """A design's k-sigma travel exceeds the travel its stops allow (:func:`check_travel`)."""


def stop_gaps(model, **params) -> dict:
    """{travel output: the gap to its nearer stop [m]} of a model whose layout has stops across its travels.

    A travel output za - zb (``OUTPUT_DEFINITIONS``) is limited by the stops between a and b (either
    order), at the smaller of their gaps (bump or rebound, from the static position; the layout's
    defaults, or ``params``).  A stop's switching function is its penetration, -gap at rest, so the gap
    is read from the generated law itself.
    """
    from ..models.model import load_model

    model = load_model(model)
    info = model.nonlinear
    if not info.J:
        return {}
    unknown = sorted(set(params) - set(info.parameters))
    if unknown:
        raise KeyError(f"stop_gaps: {model.name} has no nonlinear parameter {', '.join(map(repr, unknown))}; "
                       f"its nonlinear parameters are {', '.join(info.parameters)}")
    rest = np.zeros(info.J)
    values = {p: 1.0 for p in model.parameters} | dict(info.defaults) | params  # a stop's gap needs no mass
    at_rest = model.element_events(rest, rest, rest, **values)
    definitions = dict(zip(model.outputs, model.module.OUTPUT_DEFINITIONS))
    gaps = {}
    for name in model.outputs_with_role("travel"):
        for j, (kind, (a, b)) in enumerate(zip(info.kinds, info.ends)):
            if kind == "stop" and definitions[name] in (f"z{a} - z{b}", f"z{b} - z{a}"):
                gaps[name] = min(gaps.get(name, np.inf), float(-at_rest[j]))
    return gaps


def check_travel(closed_loop, W, limits: dict | None = None, sigma: float = 3.0) -> dict:
    """Warn where a design's ``sigma`` r.m.s. travel exceeds the travel allowed; {output: sigma rms, shape S}.

    A Gaussian travel of r.m.s. s passes sigma s a fraction erfc(sigma / sqrt2)
    of the time (0.27 % at 3 sigma): a design whose 3 sigma travel exceeds the
    gap to its stops is on them too often for the linear model to hold.

    Parameters
    ----------
    closed_loop : ClosedLoop
    W : float, array_like or IntensityMatrix
        Road-velocity intensity [m^2/s] (required).
    limits : dict, optional
        {travel output: the travel allowed each way [m]} (positive); by default
        the layout's stop gaps (:func:`stop_gaps`).
    sigma : float
        The peak in r.m.s. (3 by default).

    Returns
    -------
    dict
        {output: sigma * rms}, each of the loop's batch shape.

    Warns
    -----
    TravelLimitWarning
        Once per output whose sigma r.m.s. travel exceeds its limit in any member,
        naming the output, the travel, the limit and how many members exceed it.
    """
    import warnings

    cl = _closed(closed_loop)
    _required_W(W)
    limits = _limits_or_stops(cl, limits)
    for name, limit in limits.items():
        L = _array(f"limits[{name!r}]", limit, 0)
        if (L <= 0).any():
            raise ValueError(f"limits[{name!r}] must be a positive travel (each way, m); got {limit!r}")
    sigma = _real_option("sigma (the travel in r.m.s.)", sigma)
    rms = _stationary_rms(cl, W)
    peaks = {name: sigma * np.asarray(rms[name]) for name in limits}
    for name, limit in limits.items():
        over = peaks[name] > np.asarray(limit, dtype=float)
        if over.any():
            worst = float(np.nanmax(peaks[name]))
            which = "" if over.ndim == 0 else f" in {int(over.sum())} of {over.size} designs"
            warnings.warn(f"{name}: the {sigma:g} sigma travel {worst:.4g} m exceeds the {float(np.max(limit)):.4g} m "
                          f"allowed{which} (the stops would be reached more often than the linear model allows)",
                          TravelLimitWarning, stacklevel=2)
    return peaks


def _stationary_rms(cl, W) -> dict:
    """The r.m.s. of every output (exact in any wheelbase delay, with any sensor noise)."""
    from ..loop.closed_loop import rms

    return rms(cl, W)
