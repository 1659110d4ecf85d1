"""The closed loop: the one type every design returns and every measure reads.

Every design of a model (:func:`~avabsorber.vehicle.design.design`: passive,
LQR, LQG from named sensors, frequency-shaped LQR, wheelbase preview LQR), on
a one-road model or on several road contacts tied by the wheelbase delay, is a
:class:`ClosedLoop`

    z' = A z + sum_j b_j d_{k_j}(t - tau_j) + B_noise v,      y = C z,

with z the loop's named states (the plant's, then a weighting filter's, a
preview controller's Pade filter of the front road, or an estimator's), d the
velocities of q road *tracks* (:class:`~avabsorber.vehicle.tracks.RoadTracks`:
column j of B1 is track k_j, tau_j late, exactly; two-sided intensity W,
q x q) and v the sensor noises of an LQG design (intensity ``V_noise``,
independent of the road).  The rows of C are the named outputs, the control
force included (y = (C - D G) x for state feedback).

The measures (:func:`state_covariance`, :func:`output_covariance`,
:func:`rms`, :func:`J` here; ISO 2631 a_w, tyre load, travel, static
equilibrium, frequency response, road and profile simulation and export in
their modules) read this one form and use the delays exactly: the covariance
by the closed form of :func:`~avabsorber.vehicle.delay.delayed_state_covariance`,
responses with e^(-j w tau), simulations with the exactly shifted road.  Pade
states appear only inside the synthesis of a controller that needs finite
states (preview LQR, an LQG filter that knows the rear road is the front one
delayed); the loop records the order used there (``controller.order``).

Intensity rule: W is a number or an array broadcasting to the batch shape S
(a scalar intensity per design, times the identity on the q tracks), or
``road.intensity_matrix(M)`` (shape (*S, q, q)); it is always required (``W=``,
or ``road=("iso", "C"), V=25.0``; a wheelbase design knows its speed).

Per-member outcomes: ``errors="raise"`` raises naming the batch indices of
failed designs; ``errors="nan"`` gives NaN there, with the reasons in the
outcome and one :class:`~avabsorber.numerics.outcome.BatchMemberWarning`.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from ...numerics._checks import _array, _at, _flag
from ...numerics.outcome import BatchOutcome, _check_errors, _warn
from .delayed_covariance import _flat_delayed_covariance
from .h2 import _cost, _covariance, _given_covariance, _rms, _widen, h2_cost
from ..models.model import Model
from ..roads.road import IntensityMatrix, _given_intensity, _intensity
from ..roads.tracks import RoadTracks, _trivial, independent_tracks

__all__ = ["CONTROLS", "GRADIENTS", "MEASURES", "Controller", "ClosedLoop", "state_covariance", "output_covariance", "rms", "J", "J_of_gain"]

# The controls whose force a semi-active damper gives (the designs' laws; the nonlinear simulation clips them)
SEMI_ACTIVE_LAWS = ("skyhook", "groundhook", "hybrid", "clipped_optimal")
CONTROLS = ("passive", "lqr", "lqg", "shaped", "preview") + SEMI_ACTIVE_LAWS

# Every measure a closed loop answers, each one public function of (loop, ...) that works on every
# loop of every control: the tests hold one check per entry and fail when one is added without it.
MEASURES = ("state_covariance", "output_covariance", "rms", "J", "weighted_rms", "tyre_load", "travel_exceedance",
            "check_travel", "static_equilibrium", "frequency_response", "simulate_road", "simulate_profile",
            "simulate_nonlinear", "to_control", "to_scipy")
# The exact gradients of the measures (avabsorber.vehicle.gradient), each a public function of
# (model, wrt, control=..., W=..., ...) for every control on every road: the tests hold one check per entry.
GRADIENTS = ("J_gradient", "variance_gradient", "weighted_variance_gradient")


class DeprecatedNameWarning(DeprecationWarning):
    """A name kept for one release; the message names its replacement."""


def _deprecated(old: str, new: str, stacklevel: int = 3) -> None:
    warnings.warn(DeprecatedNameWarning(f"{old} is deprecated; use {new}"), stacklevel=stacklevel)


def _control_or_old(where: str, control, old: str, old_value, default: str = "passive"):
    """``control``, or the value of its deprecated name ``old`` (with a warning); ``default`` without either."""
    if old_value is not None:
        if control is not None:
            raise TypeError(f"{where}: give control= only ({old}= is its deprecated name); got control={control!r} "
                            f"and {old}={old_value!r}")
        _deprecated(f"{where}({old}=...)", f"{where}(control=...)", stacklevel=5)
        return old_value
    return default if control is None else control


@dataclass(frozen=True, eq=False)
class Controller:
    """How a closed loop's controller was made.

    Attributes
    ----------
    control : one of CONTROLS
    lqr : LQRResult or None
        The state-feedback design (of the plant, of the plant with the
        weighting filter, or of the Pade-augmented plant).
    kalman : KalmanResult or None
        The LQG filter.
    sensors : tuple of str
        The LQG sensors, in the order of the rows of ``C_m``, and
        ``sensor_spec`` the mapping they were given as (with any combinations).
    C_m, D_m : ndarray or None
        The sensors' rows, y_m = C_m x + D_m u + v.
    order : int or None
        The Pade order used inside the synthesis (preview, or LQG on delayed
        roads); None when no Pade state was needed.
    weighting : Weighting or None
        The ISO 2631-1 weighting of a frequency-shaped design, and ``output``
        the acceleration it weights.
    semi_active : tuple of SemiActiveDamper
        The actuators of a semi-active law, each with its parallel damper,
        ends and target (:mod:`~avabsorber.vehicle.designs.semi_active`): the
        nonlinear simulation clips their force to the damper's set.
    law : dict or None
        The gains of a skyhook, groundhook or hybrid law (c_sky, c_ground,
        alpha), as arrays.
    """

    control: str
    lqr: object = None
    kalman: object = None
    sensors: tuple = ()
    sensor_spec: dict = field(default_factory=dict, repr=False)
    C_m: np.ndarray | None = field(default=None, repr=False)
    D_m: np.ndarray | None = field(default=None, repr=False)
    order: int | None = None
    weighting: object = None
    output: str | None = None
    semi_active: tuple = ()
    law: dict | None = None

    @property
    def K(self) -> np.ndarray | None:
        """The state-feedback gain of the synthesis, u = -K x (or -K x_hat), shape (*S, m, n_s)."""
        return None if self.lqr is None else self.lqr.G

    @property
    def L(self) -> np.ndarray | None:
        """The Kalman gain of an LQG design, shape (*S, n_s, p)."""
        return None if self.kalman is None else self.kalman.L

    def state_space(self) -> tuple:
        """(A_k, B_k, C_k, D_k) of an LQG controller from the sensors y_m to u, state x_hat.

        x_hat' = (A - B2 K - L (C_m - D_m K)) x_hat + L y_m,  u = -K x_hat:
        the known D_m u is taken out of the measurement.
        """
        if self.kalman is None:
            raise ValueError(f"a {self.control} design has no dynamic controller from sensors (only LQG has)")
        A, B2, K, L = self.lqr.A, self.lqr.B, self.K, self.L
        Ak = A - B2 @ K - L @ (self.C_m - self.D_m @ K)
        return Ak, L, -K, np.zeros(K.shape[:-1] + (L.shape[-1],))

    def __call__(self) -> tuple:
        _deprecated("LQGDesign.controller()", "loop.controller.state_space()")
        return self.state_space()


@dataclass(frozen=True, eq=False)
class ClosedLoop:
    """z' = A z + B1 d(t - tau) + B_noise v, y = C z, for a batch of designs of one model.

    Attributes
    ----------
    model : Model
    A : ndarray, shape (*S, N, N)
        Closed-loop state matrix.
    B1 : ndarray, shape (*S, N, r)
        The road-velocity columns (one per road contact; a preview loop has
        one more per track: its filter's undelayed input), tied to the tracks
        by ``tracks``.
    C : ndarray, shape (*S, p, N)
        Rows of the named outputs.
    G : ndarray, shape (*S, m, N)
        u = -G z (zeros when passive); an LQG loop's u = -K x_hat.
    output_weights : ndarray, shape (*S, p), or None
        Weight of each output in J (eq. 12); None when the design was given
        no cost weights (a passive design for r.m.s. only): J then refuses.
    lqr : LQRResult or None
        The state-feedback design (also ``controller.lqr``).
    outcome : BatchOutcome
        The members that failed (NaN in A, C and G), shape S.
    errors : {"raise", "nan"}
        The default of ``errors`` for the measures.
    state_names : tuple of str
        The N states.
    output_names : tuple of str
        The p outputs (the model's; a weighted loop's extra row last).
    tracks : RoadTracks
        The tie of the r columns of B1 to the q tracks, with their delays;
        by default every column its own track, none delayed.
    road_names : tuple of str
        The r columns of B1 (the model's disturbances).
    B_noise : ndarray, shape (*S, N, v), or None
        How the sensor noises enter (LQG), and ``V_noise`` (*S, v, v) their
        intensity [unit^2 s], ``noise_names`` their names.
    controller : Controller
        How the loop was made.
    speed : ndarray or None
        The speed [m/s] that fixed the delays of a wheelbase design:
        ``road=("iso", "C")`` then needs no V.
    plant : tuple or None
        (A, B1, B2, C, D) of the model at the design's parameters (static
        equilibrium, sensors, other gains).
    params : dict or None
        The model's parameters the design was made at, as given (the
        nonlinear simulation evaluates the model's nonlinear elements there).
    """

    model: Model
    A: np.ndarray
    B1: np.ndarray
    C: np.ndarray
    G: np.ndarray
    output_weights: np.ndarray | None
    lqr: object = None
    outcome: BatchOutcome | None = None
    errors: str = "raise"
    state_names: tuple | None = None
    output_names: tuple | None = None
    tracks: RoadTracks | None = None
    road_names: tuple | None = None
    B_noise: np.ndarray | None = field(default=None, repr=False)
    V_noise: np.ndarray | None = field(default=None, repr=False)
    noise_names: tuple = ()
    controller: Controller | None = None
    speed: np.ndarray | None = None
    plant: tuple | None = field(default=None, repr=False)
    params: dict | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        _check_errors(self.errors)
        N, r = self.A.shape[-1], self.B1.shape[-1]
        fits = {"A": (self.A.shape[-2], N), "B1": (self.B1.shape[-2], N), "C": (self.C.shape[-1], N),
                "G": (self.G.shape[-1], N)}
        if self.B_noise is not None:
            fits["B_noise"] = (self.B_noise.shape[-2], N)
        wrong = [f"{k} has {got}" for k, (got, want) in fits.items() if got != want]
        if wrong:
            raise ValueError(f"a closed loop's matrices must all act on its N = {N} states (A is (..., {N}, {N})); "
                             f"{', '.join(wrong)}")
        if self.outcome is None:
            object.__setattr__(self, "outcome", BatchOutcome.none(self.shape))
        names = self.state_names
        if names is None:
            names = self.model.states if N == self.model.n else tuple(f"z{i + 1}" for i in range(N))
        if len(names) != N:
            raise ValueError(f"state_names must name the {N} states of A; got {len(names)}")
        object.__setattr__(self, "state_names", tuple(names))
        outputs = self.model.outputs if self.output_names is None else tuple(self.output_names)
        if len(outputs) != self.C.shape[-2]:
            raise ValueError(f"output_names must name the {self.C.shape[-2]} rows of C; got {len(outputs)}")
        object.__setattr__(self, "output_names", tuple(outputs))
        tracks = independent_tracks(r) if self.tracks is None else self.tracks
        if not isinstance(tracks, RoadTracks) or tracks.r != r:
            raise ValueError(f"tracks must be a RoadTracks of the {r} road column(s) of B1; got {tracks!r:.80}")
        object.__setattr__(self, "tracks", tracks)
        roads = self.road_names
        if roads is None:
            roads = self.model.disturbances if r == len(self.model.disturbances) else tuple(
                f"d{j + 1}" for j in range(r))
        if len(roads) != r:
            raise ValueError(f"road_names must name the {r} columns of B1; got {len(roads)}")
        object.__setattr__(self, "road_names", tuple(roads))
        if (self.B_noise is None) != (self.V_noise is None):
            raise ValueError("B_noise and V_noise go together (the sensor noises and their intensity)")
        if self.B_noise is not None and len(self.noise_names) != self.B_noise.shape[-1]:
            raise ValueError(f"noise_names must name the {self.B_noise.shape[-1]} noise inputs")
        if self.controller is None:
            object.__setattr__(self, "controller", Controller("lqr" if self.lqr is not None else "passive",
                                                              lqr=self.lqr))

    # ------------------------------------------------------------------ what the loop is

    @property
    def shape(self) -> tuple:
        return self.A.shape[:-2]

    @property
    def outputs(self) -> tuple:
        return self.output_names

    @property
    def control(self) -> str:
        """The design kind: "passive", "lqr", "lqg", "shaped" or "preview"."""
        return self.controller.control

    @property
    def delayed(self) -> bool:
        """True when some road column sees its track late (the wheelbase delay)."""
        return bool((self.tracks.delay > 0).any())

    @property
    def noise_inputs(self) -> int:
        return 0 if self.B_noise is None else self.B_noise.shape[-1]

    def output_row(self, name: str) -> np.ndarray:
        """The closed-loop row of output ``name``, shape (*S, N)."""
        return self.C[..., self.output_index(name), :]

    def output_index(self, name: str) -> int:
        """Row of output ``name`` in C."""
        if not isinstance(name, str):
            raise TypeError(f"output must be an output name (str); got {type(name).__name__} {name!r:.40}")
        try:
            return self.output_names.index(name)
        except ValueError:
            raise KeyError(f"{self.model.name}: no output {name!r}; outputs are {', '.join(self.output_names)}") \
                from None

    def __repr__(self) -> str:
        delay = ", wheelbase delay" if self.delayed else ""
        noise = f", {self.noise_inputs} sensor noise(s)" if self.noise_inputs else ""
        return (f"ClosedLoop({self.model.name!r}, control={self.control!r}, shape={self.shape}, "
                f"{self.A.shape[-1]} states, {self.tracks.q} track(s){delay}{noise})")

    # ------------------------------------------------------------------ internals shared by the measures

    def _errors(self, errors, where: str) -> str:
        errors = self.errors if errors is None else _check_errors(errors)
        if errors == "raise" and not self.outcome.ok:
            first = self.outcome.indices[0]
            raise ValueError(
                f"{where}: the design failed{_at(self.outcome.failed)} "
                f"(first: {self.outcome.reasons.get(first, 'failed')}); pass errors='nan' for NaN there"
            )
        return errors

    def _intensity_of(self, W, road, V, where: str):
        """The intensity the caller gave (W, or road and V); a wheelbase design lends its speed to ``road``.

        A road at another speed than the design's would give the intensity
        of one speed and the delay of another: refused.
        """
        if road is not None and self.speed is not None:
            if V is None:
                V = self.speed
            elif not np.allclose(np.asarray(V, dtype=float), self.speed, rtol=1e-12, atol=0.0):
                own = float(self.speed) if np.ndim(self.speed) == 0 else np.array2string(np.asarray(self.speed))
                raise ValueError(f"{where}: V = {V!r} is not the speed of this design ({own} m/s), which "
                                 "fixes its wheelbase delay; design at that speed instead")
        return _given_intensity(W, road, V, where)

    def _inputs(self, W) -> tuple:
        """(B, tracks, Wm) with the sensor noises as further undelayed tracks of intensity V_noise.

        B (*S, N, r + v), Wm (*S, q + v, q + v) = blkdiag(W, V_noise): every
        input of the loop under one intensity, for covariance and simulation.
        """
        q = self.tracks.q
        Wm = np.broadcast_to(_intensity(W, q, self.shape), self.shape + (q, q))
        if self.B_noise is None:
            return self.B1, self.tracks, Wm
        v = self.noise_inputs
        full = np.zeros(self.shape + (q + v, q + v))
        full[..., :q, :q] = Wm
        full[..., q:, q:] = self.V_noise
        delay = np.concatenate([np.broadcast_to(self.tracks.delay, self.shape + (self.tracks.r,)),
                                np.zeros(self.shape + (v,))], axis=-1)
        tracks = RoadTracks(self.tracks.track + tuple(range(q, q + v)), delay)
        B = np.concatenate([np.broadcast_to(self.B1, self.shape + self.B1.shape[-2:]),
                            np.broadcast_to(self.B_noise, self.shape + self.B_noise.shape[-2:])], axis=-1)
        return B, tracks, full

    def _state_covariance(self, W, errors: str) -> tuple:
        B, tracks, Wm = self._inputs(W)
        if not (tracks.delay > 0).any():  # no delay: one Lyapunov equation of B E0 W E0^T B^T
            E0 = tracks.combination()
            Beff = B if _trivial(tracks) else B @ E0
            X, outcome = _covariance(self.A, Beff, IntensityMatrix(Wm), errors)
        else:
            X, outcome = _delayed_covariance(self.A, B, tracks, Wm, errors)
        return X, self.outcome.merge(_widen(outcome, self.shape))

    def _covariance_or_given(self, W, X, road, V, errors: str, where: str) -> tuple:
        if X is None:
            return self._state_covariance(self._intensity_of(W, road, V, where), errors)
        if W is not None or road is not None or V is not None:
            raise TypeError(f"{where}: give W or X, not both (nor road and V with X): the covariance X already "
                            "includes the intensity")
        X, outcome = _given_covariance(X, errors)
        try:
            fits = X.shape[-1] == self.A.shape[-1] and np.broadcast_shapes(X.shape[:-2], self.shape) == self.shape
        except ValueError:
            fits = False
        if not fits:
            raise ValueError(f"X must have shape {self.shape + self.A.shape[-2:]} (the designs' covariance); "
                             f"got {X.shape}")
        return X, self.outcome.merge(_widen(outcome, self.shape))

    # ------------------------------------------------------------------ thin aliases of its own measures
    # (the aliases of the other measures are attached by avabsorber.vehicle.measures.loop_methods)

    def state_covariance(self, W=None, *, road=None, V=None, errors: str | None = None,
                         return_outcome: bool = False):
        """:func:`state_covariance` of this loop."""
        return _state_covariance_of(self, W, road=road, V=V, errors=errors, return_outcome=return_outcome)

    def output_covariance(self, W=None, X=None, *, road=None, V=None, errors: str | None = None,
                          return_outcome: bool = False):
        """:func:`output_covariance` of this loop."""
        return _output_covariance_of(self, W, X, road=road, V=V, errors=errors, return_outcome=return_outcome)

    def rms(self, W=None, X=None, *, road=None, V=None, errors: str | None = None, return_outcome: bool = False):
        """:func:`rms` of this loop."""
        return rms(self, W, X, road=road, V=V, errors=errors, return_outcome=return_outcome)

    def J(self, W=None, X=None, *, road=None, V=None, errors: str | None = None, return_outcome: bool = False):
        """:func:`J` of this loop."""
        return J(self, W, X, road=road, V=V, errors=errors, return_outcome=return_outcome)

    def J_of_gain(self, G, W=None, *, road=None, V=None, errors: str = "raise") -> np.ndarray:
        """:func:`J_of_gain` of this loop."""
        return J_of_gain(self, G, self._intensity_of(W, road, V, "J_of_gain"), errors=errors)

    # ------------------------------------------------------------------ names kept for one release

    def __getattr__(self, name: str):
        if name.startswith("__") or name not in _OLD_ATTRIBUTES:
            raise AttributeError(f"'ClosedLoop' object has no attribute {name!r}")
        new, get = _OLD_ATTRIBUTES[name]
        _deprecated(f"ClosedLoop.{name}", new)
        return get(self)


def _exact_rms(loop):
    return lambda W=None, *, road=None, V=None: rms(loop, W, road=road, V=V)


def _exact_J(loop):
    return lambda W=None, *, road=None, V=None: J(loop, W, road=road, V=V)


def _exact_X(loop):
    return lambda W=None, *, road=None, V=None: state_covariance(loop, W, road=road, V=V)


def _simulate(loop):
    return lambda W, dt, steps, realisations=1, outputs=None, rng=None: loop.simulate_road(
        W, dt, steps, realisations, outputs, rng)


# old name -> (replacement, getter): the attributes of the former LQGDesign, DelayedClosedLoop, ShapedDesign
_OLD_ATTRIBUTES = {
    "closed_loop": ("the loop itself (an LQG design is a ClosedLoop)", lambda s: s),
    "K": ("loop.controller.K", lambda s: s.controller.K),
    "L": ("loop.controller.L", lambda s: s.controller.L),
    "kalman": ("loop.controller.kalman", lambda s: s.controller.kalman),
    "sensors": ("loop.controller.sensors", lambda s: s.controller.sensors),
    "C_m": ("loop.controller.C_m", lambda s: s.controller.C_m),
    "D_m": ("loop.controller.D_m", lambda s: s.controller.D_m),
    "order": ("loop.controller.order", lambda s: s.controller.order),
    "weighting": ("loop.controller.weighting", lambda s: s.controller.weighting),
    "output": ("loop.controller.output", lambda s: s.controller.output),
    "states": ("loop.state_names", lambda s: s.state_names),
    "inputs": ("loop.road_names and loop.noise_names", lambda s: s.road_names + s.noise_names),
    "B": ("loop.B1 (and loop.B_noise)", lambda s: s.B1 if s.B_noise is None else np.concatenate([s.B1, s.B_noise], -1)),
    "V": ("loop.V_noise (sensor noise) or loop.speed", lambda s: s.V_noise if s.B_noise is not None else s.speed),
    "exact_rms": ("rms (every measure uses the exact delay)", _exact_rms),
    "exact_J": ("J (every measure uses the exact delay)", _exact_J),
    "exact_state_covariance": ("state_covariance (exact in the delay)", _exact_X),
    "simulate": ("simulate_road(loop, ...)", _simulate),
}


# --------------------------------------------------------------------------- covariance with the exact delay


def _delayed_covariance(A, B, tracks: RoadTracks, Wm: np.ndarray, errors: str) -> tuple:
    """(X, outcome) exact in the delays over any batch shape (flattened for the per-member solver)."""
    shape = np.broadcast_shapes(A.shape[:-2], B.shape[:-2], tracks.shape, Wm.shape[:-2])
    size = int(np.prod(shape, dtype=int))
    n, r, q = A.shape[-1], B.shape[-1], Wm.shape[-1]
    flat = lambda M, core: np.ascontiguousarray(np.broadcast_to(M, shape + core)).reshape((size,) + core)
    flat_tracks = RoadTracks(tracks.track, flat(tracks.delay, (r,)))
    if size == 0:
        return np.zeros(shape + (n, n)), BatchOutcome.none(shape)
    X, outcome = _flat_delayed_covariance(flat(A, (n, n)), flat(B, (n, r)), flat_tracks,
                                          IntensityMatrix(flat(Wm, (q, q))), errors)
    failed = np.asarray(outcome.failed).reshape(shape)
    reasons = {tuple(int(i) for i in np.unravel_index(k[0], shape)): why for k, why in outcome.reasons.items()}
    return X.reshape(shape + (n, n)), BatchOutcome(failed, reasons)


# --------------------------------------------------------------------------- the measures


def _loop(value, where: str) -> ClosedLoop:
    if not isinstance(value, ClosedLoop):
        raise TypeError(f"{where}: closed_loop must be a ClosedLoop (from design); got {type(value).__name__}")
    return value


def _finish(where: str, value, outcome: BatchOutcome, errors: str, return_outcome: bool):
    if errors == "nan":
        _warn(where, outcome, stacklevel=4)
    return (value, outcome) if return_outcome else value


def state_covariance(closed_loop, *args, **kwargs):
    """Steady state covariance of a closed loop under its road tracks and sensor noises, shape (*S, N, N).

    ``state_covariance(loop, W=None, *, road=None, V=None, errors=None, return_outcome=False)``.
    Without delays it solves A X + X A^T + B1 E0 W E0^T B1^T + B_n V_n B_n^T = 0
    (E0 the tie of the columns to the tracks); with the wheelbase delay the
    road part is exact in the delays
    (:func:`~avabsorber.vehicle.delay.delayed_state_covariance`).
    ``state_covariance(A, B, W)`` of matrices is
    :func:`avabsorber.numerics.state_covariance` (one name, one function).

    Parameters
    ----------
    closed_loop : ClosedLoop
    W : float, array_like or IntensityMatrix
        Two-sided intensity of the q road tracks [m^2/s] (required, or
        ``road=("iso", "C")`` with the speed ``V`` [m/s]).
    errors : {"raise", "nan"}, optional
        The loop's own by default.
    return_outcome : bool
        Also return the :class:`~avabsorber.numerics.outcome.BatchOutcome`.
    """
    if not isinstance(closed_loop, ClosedLoop):
        from ...numerics.lyapunov import state_covariance as of_matrices

        return of_matrices(closed_loop, *args, **kwargs)
    return _state_covariance_of(closed_loop, *args, **kwargs)


def _state_covariance_of(loop: ClosedLoop, W=None, *, road=None, V=None, errors: str | None = None,
                         return_outcome: bool = False):
    return_outcome = _flag("return_outcome", return_outcome)
    errors = loop._errors(errors, "state_covariance")
    X, outcome = loop._state_covariance(loop._intensity_of(W, road, V, "state_covariance"), errors)
    return _finish("state_covariance", X, outcome, errors, return_outcome)


def output_covariance(closed_loop, *args, **kwargs):
    """Covariance of the named outputs, C X C^T, shape (*S, p, p).

    ``output_covariance(loop, W=None, X=None, *, road=None, V=None, errors=None, return_outcome=False)``:
    the intensity as in :func:`state_covariance`, or the state covariance
    ``X`` (then no intensity).  ``output_covariance(A, B1, C, W, X)`` of
    matrices is :func:`avabsorber.vehicle.h2.output_covariance`.
    """
    if not isinstance(closed_loop, ClosedLoop):
        from .h2 import output_covariance as of_matrices

        return of_matrices(closed_loop, *args, **kwargs)
    return _output_covariance_of(closed_loop, *args, **kwargs)


def _output_covariance_of(loop: ClosedLoop, W=None, X=None, *, road=None, V=None, errors: str | None = None,
                          return_outcome: bool = False):
    return_outcome = _flag("return_outcome", return_outcome)
    errors = loop._errors(errors, "output_covariance")
    X, outcome = loop._covariance_or_given(W, X, road, V, errors, "output_covariance")
    Y = loop.C @ X @ np.swapaxes(loop.C, -1, -2)
    return _finish("output_covariance", Y, outcome, errors, return_outcome)


def rms(closed_loop: ClosedLoop, W=None, X=None, *, road=None, V=None, errors: str | None = None,
        return_outcome: bool = False) -> dict:
    """r.m.s. of every named output, {name: array of shape S}: sqrt(diag(C X C^T)).

    The intensity (``W``, or ``road`` and ``V``) or ``X`` as in
    :func:`output_covariance`.
    """
    loop = _loop(closed_loop, "rms")
    return_outcome = _flag("return_outcome", return_outcome)
    errors = loop._errors(errors, "rms")
    X, outcome = loop._covariance_or_given(W, X, road, V, errors, "rms")
    values = _rms(loop.C @ X @ np.swapaxes(loop.C, -1, -2))
    out = {name: values[..., i] for i, name in enumerate(loop.outputs)}
    return _finish("rms", out, outcome, errors, return_outcome)


def J(closed_loop: ClosedLoop, W=None, X=None, *, road=None, V=None, errors: str | None = None,
      return_outcome: bool = False) -> np.ndarray:
    """The cost J of eq. (12), trace(diag(w) C X C^T), shape S.

    The intensity or ``X`` as in :func:`rms`.  A design made without cost
    weights has no J (refused, naming them).
    """
    loop = _loop(closed_loop, "J")
    return_outcome = _flag("return_outcome", return_outcome)
    if loop.output_weights is None:
        raise ValueError(f"J: this {loop.control} design of {loop.model.name} was made without the cost weights "
                         f"({', '.join(loop.model.weights) or 'weights='}): J needs them; give them to design")
    errors = loop._errors(errors, "J")
    X, outcome = loop._covariance_or_given(W, X, road, V, errors, "J")
    value = _cost(loop.output_weights, loop.C @ X @ np.swapaxes(loop.C, -1, -2))
    return _finish("J", value, outcome, errors, return_outcome)


def J_of_gain(closed_loop: ClosedLoop, G, W, *, errors: str = "raise") -> np.ndarray:
    """The cost a state-feedback loop's synthesis minimises, of another gain u = -G z, shape S.

    For an LQR or frequency-shaped loop: the synthesis plant (the model's, or
    with the weighting filter in series) closed by G instead of the loop's
    own gain, under the same outputs and weights, J of eq. (12).  A gain on
    the plant's states alone, shape (*S, m, n), acts with zeros on the
    filter's states.  ``errors="nan"`` gives NaN where A - B2 G is not Hurwitz.
    """
    loop = _loop(closed_loop, "J_of_gain")
    if loop.control not in ("lqr", "shaped") or loop.delayed or loop.lqr is None:
        raise ValueError(f"J_of_gain: a {loop.control} loop{' with delays' if loop.delayed else ''} has no "
                         "state-feedback synthesis plant of its own states (lqr and shaped loops without delay do)")
    if W is None:
        raise TypeError("J_of_gain: W (road-velocity intensity, m^2/s) is required; e.g. road.iso_intensity('C', V)")
    G = _array("G", G, 2)
    m, N = loop.G.shape[-2:]
    n = loop.model.n
    if G.shape[-2] != m or G.shape[-1] not in (n, N):
        raise ValueError(f"G must have shape (..., {m}, {n}) (plant states) or (..., {m}, {N}) (the loop's "
                         f"states); got {G.shape}")
    if G.shape[-1] == n:
        G = np.concatenate([G, np.zeros(G.shape[:-1] + (N - n,))], axis=-1)
    D = np.asarray(loop.plant[4])
    D_open = np.concatenate([np.broadcast_to(D, loop.shape + D.shape[-2:]),
                             np.zeros(loop.shape + (loop.C.shape[-2] - D.shape[-2], m))], axis=-2)
    C_open = loop.C + D_open @ loop.G  # the rows before feedback: C_cl = C_open - D_open G
    A = loop.lqr.A - loop.lqr.B @ G
    return h2_cost(A, loop.B1, C_open - D_open @ G, loop.output_weights, W=W, errors=errors)
