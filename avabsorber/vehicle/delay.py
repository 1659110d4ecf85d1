"""Several road inputs tied by the wheelbase delay: exact and Pade routes.

A model with several road contacts has one disturbance column per contact
(B1 of shape (*S, n, r)).  The contacts are driven by q <= r independent road
*tracks* (left and right, say): column j sees the velocity of track k_j late
by tau_j,

    x' = A x + sum_j b_j d_{k_j}(t - tau_j),        E[d(t) d(s)^T] = W delta(t - s),

with W the q x q intensity of the tracks.  The rear wheels of a car see the
front road tau = L / V later (wheelbase L, speed V): :func:`wheelbase`, or
:func:`model_tracks` from a generated model's ``ROAD_POSITIONS``.
:class:`RoadTracks` holds the k_j and tau_j; :func:`left_right_intensity`
the intensity of a left and a right track, independent or correlated.
:func:`wheelbase_design` gives a model's passive, LQR or preview design at a
speed, ready for J, r.m.s., frequency responses and simulation.

Exact routes (no approximation of the delay):

- frequency responses use e^(-j w tau_j): the response to track k is
  H_k(jw) = sum_{j: k_j = k} H_j(jw) e^(-j w tau_j) (:func:`tie_response`,
  :func:`delayed_frequency_response`);
- the state covariance has a closed form, because a white input delayed is
  still white and only the cross terms between columns see the lag
  (:func:`delayed_state_covariance`):

      X = sum_{i,j} W_{k_i k_j} F_ij,   F_ij = e^(A D_ij) Y_ij  (D_ij >= 0),  Y_ij e^(A^T |D_ij|)  (D_ij < 0),

  with D_ij = tau_j - tau_i and A Y_ij + Y_ij A^T + b_i b_j^T = 0;
- the time simulation shifts the sampled road of every column by its exact
  delay, splitting each step where the delayed zero-order-hold sample changes
  (:func:`simulate_delayed_lti`, :func:`simulate_delayed_road`).

Pade route (finite states, for everything that needs a state-space model:
H2 cost and r.m.s. of the usual tools, LQR): each delayed column gets a
(p, p) Pade approximant of e^(-s tau) as p extra states
(:func:`pade`, :func:`pade_augment`), so the q track velocities drive an
augmented system of n + p * (number of delayed columns) states.
:func:`delayed_closed_loop` returns it as a :class:`DelayedClosedLoop`, a
:class:`~avabsorber.vehicle.design.ClosedLoop` whose ``J``, ``rms`` and
``state_covariance`` use the Pade states and whose ``exact_*`` methods,
``frequency_response`` and ``simulate`` use the exact delay.
:func:`preview_lqr_design` designs the LQR of the augmented plant: its gain
feeds back the Pade states, i.e. the front road (wheelbase preview).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np

from ..numerics._checks import _array, _at, _broadcast, _output_matrix, _input_matrix, _real_option, _square, _transpose
from ..numerics.lqr import lqr
from ..numerics.lyapunov import state_covariance
from ..numerics.outcome import BatchMemberWarning, BatchOutcome, _check_errors, _warn
from .design import ClosedLoop
from .frequency import frequency_response
from .h2 import _refuse_inaccurate, _rms, _widen
from .model import load_model
from .road import IntensityMatrix, _count, _given_intensity, _intensity, _refuse_ambiguous_square, white_noise

__all__ = [
    "MAX_ORDER",
    "RoadTracks",
    "road_tracks",
    "wheelbase",
    "model_tracks",
    "wheelbase_design",
    "left_right_intensity",
    "pade",
    "pade_error",
    "pade_augment",
    "tie_response",
    "delayed_frequency_response",
    "delayed_state_covariance",
    "DelayedClosedLoop",
    "delayed_closed_loop",
    "preview_lqr_design",
    "simulate_delayed_lti",
    "simulate_delayed_road",
]

MAX_ORDER = 16  # Pade orders above this gain nothing in double precision (its coefficients span 1e-30)


# --------------------------------------------------------------------------- tracks and delays


@dataclass(frozen=True)
class RoadTracks:
    """Which road track drives each disturbance column of a model, and how late.

    Attributes
    ----------
    track : tuple of int, length r
        ``track[j]`` = k_j, the track (0 .. q-1) whose velocity drives column j
        of B1; every track drives at least one column.
    delay : ndarray, shape (*S, r)
        tau_j [s], finite and nonnegative: column j sees its track tau_j late.
        Batch axes broadcast like the designs'.
    """

    track: tuple
    delay: np.ndarray

    def __post_init__(self) -> None:
        track = self.track
        if isinstance(track, (str, bytes)) or not hasattr(track, "__len__"):
            raise TypeError(f"track must be a sequence of track indices (int), one per disturbance column; "
                            f"got {type(track).__name__} {track!r:.60}")
        track = tuple(track)
        if not track or not all(isinstance(k, (int, np.integer)) and not isinstance(k, (bool, np.bool_))
                                and k >= 0 for k in track):
            raise ValueError(f"track must be a non-empty sequence of nonnegative integers (the track of "
                             f"each disturbance column); got {track!r:.80}")
        track = tuple(int(k) for k in track)
        unused = sorted(set(range(max(track) + 1)) - set(track))
        if unused:
            raise ValueError(f"track must use every track 0 .. {max(track)} (number them from 0); "
                             f"no column is on track {', '.join(map(str, unused))}: got {track}")
        delay = _array("delay (seconds per disturbance column)", self.delay, 1)
        if delay.shape[-1] != len(track):
            raise ValueError(f"delay must have shape (..., {len(track)}): one delay per column of track "
                             f"{track}; got shape {delay.shape}")
        if (delay < 0).any():
            bad = (delay < 0).any(axis=-1)
            raise ValueError(f"delay must be nonnegative [s] (a column cannot see its road early); "
                             f"got {delay.min():g}{_at(bad)}")
        object.__setattr__(self, "track", track)
        object.__setattr__(self, "delay", np.array(delay))

    @property
    def r(self) -> int:
        """Number of disturbance columns."""
        return len(self.track)

    @property
    def q(self) -> int:
        """Number of independent tracks."""
        return max(self.track) + 1

    @property
    def shape(self) -> tuple:
        """Batch shape of the delays."""
        return self.delay.shape[:-1]

    def combination(self) -> np.ndarray:
        """E0 of shape (r, q), E0[j, k] = 1 where column j is on track k (the tie without delay)."""
        E = np.zeros((self.r, self.q))
        E[np.arange(self.r), self.track] = 1.0
        return E

    def delayed_columns(self) -> tuple:
        """Indices of the columns whose delay is positive for some member."""
        return tuple(int(j) for j in np.flatnonzero((self.delay > 0).reshape(-1, self.r).any(axis=0)))


def road_tracks(track, delay) -> RoadTracks:
    """The tie of r disturbance columns to q tracks; see :class:`RoadTracks`.

    Parameters
    ----------
    track : sequence of int, length r
        Track of each column (0 .. q-1).
    delay : array_like, shape (*S, r)
        Delay of each column [s], nonnegative.
    """
    return RoadTracks(track, delay)


def wheelbase(V, L, rear, track=None) -> RoadTracks:
    """Front and rear contacts tied by the wheelbase delay tau = L / V.

    Parameters
    ----------
    V : float or array_like, shape S
        Speed [m/s], finite and positive.
    L : float or array_like, shape S
        Wheelbase [m], finite and positive (broadcasts with V).
    rear : sequence of bool, length r
        True for the columns of B1 that are rear contacts: they see their
        track tau later than the front ones.
    track : sequence of int, length r, optional
        Track of each column: all on track 0 by default (a half car); for a
        full car with columns (front left, front right, rear left, rear
        right), ``track=(0, 1, 0, 1)``.

    Returns
    -------
    RoadTracks
        delay[..., j] = tau for the rear columns, 0 for the front ones.

    Examples
    --------
    >>> wheelbase(20.0, 2.5, rear=(False, True)).delay
    array([0.   , 0.125])
    """
    V = _positive("V (vehicle speed, m/s)", V)
    L = _positive("L (wheelbase, m)", L)
    if isinstance(rear, (str, bytes)) or not hasattr(rear, "__len__") or not len(rear):
        raise TypeError(f"rear must be a non-empty sequence of bools (True for a rear contact), one per "
                        f"disturbance column; got {rear!r:.60}")
    if not all(isinstance(b, (bool, np.bool_)) for b in rear):
        raise TypeError(f"rear must hold bools (True for a rear contact); got {tuple(rear)!r:.80}")
    rear = np.array(rear, dtype=float)
    track = (0,) * rear.size if track is None else track
    try:
        tau = L / V
    except ValueError:
        raise ValueError(f"V {V.shape} and L {L.shape} must broadcast to one shape") from None
    return RoadTracks(track, tau[..., None] * rear)


def model_tracks(model, V, track=None, **values) -> RoadTracks:
    """The wheelbase delays of a model from its road contacts' positions, at speed V.

    A generated model records the lever arm of each road contact along the
    vehicle in ``ROAD_POSITIONS`` (``"a"`` ahead of the centre of mass,
    ``"-b"`` behind it).  The foremost contacts see the road first; contact j
    sees it tau_j = (x_max - x_j) / V later.

    Parameters
    ----------
    model : str, path or Model
        A model whose module has ``ROAD_POSITIONS``, one per disturbance.
    V : float or array_like, shape S
        Speed [m/s], finite and positive.
    track : sequence of int, optional
        Track of each contact.  By default the i-th contact at each position
        (in the model's order: left before right) is on track i, which
        needs the same number of contacts at every position.
    **values
        The model's parameters (at least the lever arms the positions name;
        others are ignored).

    Returns
    -------
    RoadTracks
    """
    model = load_model(model)
    positions = getattr(model.module, "ROAD_POSITIONS", None)
    if positions is None or len(positions) != len(model.disturbances) or not all(positions):
        raise ValueError(f"{model.name}: the model does not record where its road contacts are (ROAD_POSITIONS "
                         f"{positions!r} for disturbances {', '.join(model.disturbances)}); use "
                         "wheelbase(V, L, rear=...) instead")
    V = _positive("V (vehicle speed, m/s)", V)
    x = []
    for pos in positions:
        sign, name = (-1.0, pos[1:]) if pos.startswith("-") else (1.0, pos)
        if name not in values:
            raise TypeError(f"{model.name}: missing parameter {name!r} (the lever arm of a road contact)")
        x.append(sign * _positive(f"{name} (lever arm of a road contact, m)", values[name]))
    try:
        x = np.stack(np.broadcast_arrays(*x), axis=-1)
        delay = (x.max(axis=-1, keepdims=True) - x) / V[..., None]
    except ValueError:
        raise ValueError(f"V {V.shape} and the lever arms must broadcast to one shape") from None
    if track is None:
        by_position: dict = {}
        track = tuple(by_position.setdefault(p, []).append(j) or len(by_position[p]) - 1
                      for j, p in enumerate(positions))
        counts = {len(v) for v in by_position.values()}
        if len(counts) > 1:
            raise ValueError(f"{model.name}: the contacts at the positions {positions} are not the same number "
                             "at each position; give track= (the track of each contact)")
    return RoadTracks(track, delay)


def wheelbase_design(model, V, *, order: int, control: str = "passive", L=None, rear=None, track=None,
                     errors: str = "raise", rtol: float = 1e-10, **values) -> DelayedClosedLoop:
    """A design of a model of several road contacts at speed V, ready for J, r.m.s., responses and simulation.

    The contacts are tied by the wheelbase delay: from the model's recorded
    positions (:func:`model_tracks`), or from ``L`` and ``rear``
    (:func:`wheelbase`).  The result is a :class:`DelayedClosedLoop` with
    Pade states of order ``order`` (its ``J``, ``rms``, ``state_covariance``
    and (A, B1, C)) and the exact delay (``exact_J``, ``exact_rms``,
    ``frequency_response``, ``simulate``); W is the intensity of its tracks.

    Parameters
    ----------
    model : str, path or Model
    V : float or array_like
        Speed [m/s].
    order : int
        Pade order p (1 to :data:`MAX_ORDER`).
    control : {"passive", "lqr", "preview"}
        u = 0; the model's LQR (its gain ignores the delay); or the LQR of
        the Pade-augmented plant (:func:`preview_lqr_design`).
    L, rear, track
        The wheelbase [m] and which columns are rear contacts, for a model
        without ``ROAD_POSITIONS``; ``track`` as in :func:`wheelbase`.
    errors, rtol
        As in :func:`~avabsorber.vehicle.design.lqr_design`.
    **values
        Every parameter and weight of the model.
    """
    from .design import lqr_design, passive_design

    if control not in ("passive", "lqr", "preview"):
        raise ValueError(f"control must be 'passive', 'lqr' or 'preview'; got {control!r}")
    model = load_model(model)
    if (L is None) != (rear is None):
        raise TypeError("give both L and rear (a model without ROAD_POSITIONS), or neither")
    tracks = model_tracks(model, V, track, **values) if L is None else wheelbase(V, L, rear, track)
    if control == "preview":
        loop = preview_lqr_design(model, tracks, order, errors=errors, rtol=rtol, **values)
    else:
        design = (passive_design(model, errors=errors, **values) if control == "passive"
                  else lqr_design(model, errors=errors, rtol=rtol, **values))
        loop = delayed_closed_loop(design, tracks, order)
    # the speed is kept: a road class then gives the intensity at the speed that fixed the delay
    return replace(loop, V=_positive("V (vehicle speed, m/s)", V))


def _positive(name: str, value) -> np.ndarray:
    a = _array(name, value, 0)
    if (a <= 0).any():
        raise ValueError(f"{name} must be finite and positive; got {a.min():g}")
    return a


def left_right_intensity(W, correlation=0.0) -> IntensityMatrix:
    """Intensity of a left and a right track: W [[1, rho], [rho, 1]].

    Parameters
    ----------
    W : float or array_like, shape S
        Two-sided intensity of each track's velocity [m^2/s], nonnegative
        (e.g. :func:`~avabsorber.vehicle.road.iso_intensity`).
    correlation : float or array_like, shape S
        rho in [-1, 1]: 0 for independent tracks, 1 for identical ones.

    Returns
    -------
    IntensityMatrix, shape (*S, 2, 2)
    """
    w = _array("W (noise intensity)", W, 0)
    if (w < 0).any():
        raise ValueError(f"W (noise intensity) must be finite and nonnegative; got {w.min():g}")
    rho = _array("correlation", correlation, 0)
    if (np.abs(rho) > 1).any():
        raise ValueError(f"correlation must lie in [-1, 1]; got {rho.flat[np.argmax(np.abs(rho))]:g}")
    try:
        w, rho = np.broadcast_arrays(w, rho)
    except ValueError:
        raise ValueError(f"W {w.shape} and correlation {rho.shape} must broadcast to one shape") from None
    M = np.empty(w.shape + (2, 2))
    M[..., 0, 0] = M[..., 1, 1] = w
    M[..., 0, 1] = M[..., 1, 0] = w * rho
    return IntensityMatrix(M)


def _tracks(tracks, r: int) -> RoadTracks:
    if not isinstance(tracks, RoadTracks):
        raise TypeError(f"tracks must be a RoadTracks (from wheelbase or road_tracks); got "
                        f"{type(tracks).__name__}")
    if tracks.r != r:
        raise ValueError(f"tracks must tie the {r} disturbance column(s) of the system; it ties {tracks.r} "
                         f"(track {tracks.track})")
    return tracks


# --------------------------------------------------------------------------- Pade


def _order(order) -> int:
    order = _count("order (of the Pade approximant)", order)
    if order > MAX_ORDER:
        raise ValueError(f"order (of the Pade approximant) must be at most {MAX_ORDER}; got {order}")
    return order


def _pade_coefficients(p: int) -> np.ndarray:
    """c_k = (2p - k)! p! / ((2p)! k! (p - k)!), k = 0 .. p: D(s) = sum c_k s^k for tau = 1."""
    f = math.factorial
    return np.array([f(2 * p - k) * f(p) / (f(2 * p) * f(k) * f(p - k)) for k in range(p + 1)])


def _section(poles: np.ndarray) -> tuple:
    """Balanced realisation of the all-pass (-1)^d prod (s + l) / (s - l) over d = 1 or 2 poles l (Re l < 0).

    One real pole -a: (a - s) / (a + s) = -1 + 2a / (s + a), i.e. A = -a,
    B = C = sqrt(2a), D = -1.  A complex pair -alpha +- j beta:
    1 - 4 alpha s / (s^2 + 2 alpha s + w0^2), realised in companion form and
    balanced by the square roots of its (2 x 2, well conditioned) Gramians.
    """
    from scipy.linalg import cholesky, solve_continuous_lyapunov, svd

    if poles.size == 1:
        a = -poles[0].real
        g = math.sqrt(2 * a)
        return np.array([[-a]]), np.array([[g]]), np.array([[g]]), np.array([[-1.0]])
    alpha, w0 = -poles[0].real, abs(poles[0])
    A = np.array([[0.0, 1.0], [-w0 ** 2, -2 * alpha]])
    B = np.array([[0.0], [1.0]])
    C = np.array([[0.0, -4 * alpha]])
    Lc = cholesky(solve_continuous_lyapunov(A, -B @ B.T), lower=True)
    Lo = cholesky(solve_continuous_lyapunov(A.T, -C.T @ C), lower=True)
    U, s, Vt = svd(Lo.T @ Lc)
    T, Ti = np.diag(s ** -0.5) @ U.T @ Lo.T, Lc @ Vt.T @ np.diag(s ** -0.5)
    return T @ A @ Ti, T @ B, C @ Ti, np.array([[1.0]])


@lru_cache(maxsize=None)
def _balanced_unit_pade(p: int) -> tuple:
    """A balanced realisation (A, B, C, D) of the (p, p) Pade approximant of e^(-s) (tau = 1).

    P(s) = N(s) / D(s) with N(s) = D(-s) is the all-pass
    (-1)^p prod_i (s + l_i) / (s - l_i) over the roots l_i of D: a cascade of
    first- and second-order all-pass sections, each balanced (its Gramians
    the identity).  A cascade of balanced all-pass systems is balanced (every
    Hankel singular value of an all-pass is 1), so the realisation is as well
    conditioned as it can be, at any order (the companion form's Gramians are
    not positive definite in double precision beyond p = 9).
    """
    roots = np.roots(_pade_coefficients(p)[::-1])
    real = np.sort(roots[np.abs(roots.imag) <= 1e-12 * np.abs(roots)].real)
    pairs = roots[roots.imag > 1e-12 * np.abs(roots)]
    pairs = pairs[np.argsort(pairs.real)]
    A, B, C, D = np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.eye(1)
    for poles in [np.array([x + 0j]) for x in real] + [np.array([z, z.conjugate()]) for z in pairs]:
        a, b, c, dd = _section(poles)
        k, j = A.shape[0], a.shape[0]
        # series connection: the section is driven by the output so far
        A = np.block([[A, np.zeros((k, j))], [b @ C, a]])
        B = np.vstack([B, b @ D])
        C = np.hstack([dd @ C, c])
        D = dd @ D
    out = (A, B, C, D)
    for M in out:
        M.setflags(write=False)
    return out


def pade(tau, order: int) -> tuple:
    """State-space realisation of the (p, p) Pade approximant of e^(-s tau), batched over tau.

    P(s) = N(s tau) / D(s tau),  D(x) = sum_{k=0}^p c_k x^k,  N(x) = D(-x),
    c_k = (2p - k)! p! / ((2p)! k! (p - k)!),

    an all-pass (|P(jw)| = 1) whose phase matches -w tau to order (w tau)^(2p+1).
    Realised as (A_1 / tau, B_1 / sqrt(tau), C_1 / sqrt(tau), D_1) from a
    balanced realisation of the tau = 1 approximant.

    Parameters
    ----------
    tau : float or array_like, shape S
        Delay [s], finite and positive.
    order : int
        p, from 1 to :data:`MAX_ORDER`.

    Returns
    -------
    A : ndarray, shape (*S, p, p)
    B : ndarray, shape (*S, p, 1)
    C : ndarray, shape (*S, 1, p)
    D : ndarray, shape (*S, 1, 1)
        (-1)^p.
    """
    p = _order(order)
    tau = _positive("tau (delay, s)", tau)
    A1, B1, C1, D1 = _balanced_unit_pade(p)
    t = tau[..., None, None]
    return A1 / t, B1 / np.sqrt(t), C1 / np.sqrt(t), np.broadcast_to(D1, tau.shape + (1, 1)).copy()


def pade_error(omega, tau, order: int) -> np.ndarray:
    """|P(jw) - e^(-j w tau)| of the (p, p) Pade approximant, evaluated from its polynomials.

    Both are of modulus one, so the error is 2 |sin(e/2)| with e the phase
    error: it never exceeds 2, and for small x = w tau it is
    (p!)^2 / ((2p)! (2p + 1)!) x^(2p+1) to leading order (the first term
    of e^(-x) that the approximant misses).

    Parameters
    ----------
    omega : array_like, shape (F,)
        Angular frequencies [rad/s], nonnegative.
    tau : float or array_like, shape S
        Delay [s], finite and positive.
    order : int
        p, from 1 to :data:`MAX_ORDER`.

    Returns
    -------
    ndarray, shape (*S, F)
    """
    from .frequency import _frequencies

    p = _order(order)
    w = _frequencies(omega)
    tau = _positive("tau (delay, s)", tau)
    x = 1j * tau[..., None] * w
    c = _pade_coefficients(p)
    D = np.polyval(c[::-1], x)
    N = np.polyval(c[::-1], -x)
    return np.abs(N / D - np.exp(-x))


def pade_augment(A, B1, tracks: RoadTracks, order: int) -> tuple:
    """The system driven by the q track velocities, each delayed column through p Pade states.

    For column j on track k with tau_j > 0 (any member), states xi_j of the
    Pade realisation (A_p, B_p, C_p, D_p) of e^(-s tau_j):

        x'    = A x + sum_{j undelayed} b_j d_k + sum_{j delayed} b_j (C_p xi_j + D_p d_k),
        xi_j' = A_p xi_j + B_p d_k,

    so that A_aug = [[A, b_j C_p ...], [0, blkdiag(A_p)]] and B_aug (n + p r_d, q).

    Parameters
    ----------
    A : array_like, shape (*S, n, n)
    B1 : array_like, shape (*S, n, r)
    tracks : RoadTracks
        r columns; a delayed column must have a positive delay in every member
        (a zero delay needs no Pade states: give that column delay 0 throughout).
    order : int
        p, from 1 to :data:`MAX_ORDER`.

    Returns
    -------
    A_aug : ndarray, shape (*S', N, N)
    B_aug : ndarray, shape (*S', N, q)
        N = n + p * (number of delayed columns); S' broadcasts S and the
        delays' batch.
    """
    p = _order(order)
    A = _array("A", A, 2)
    n = _square("A", A)
    B1 = _input_matrix("B1", B1, n, "r")
    tracks = _tracks(tracks, B1.shape[-1])
    named, shape = _broadcast({"A": A, "B1": B1, "delay": tracks.delay}, {"A": 2, "B1": 2, "delay": 1})
    A, B1, delay = named["A"], named["B1"], named["delay"]
    delayed = tracks.delayed_columns()
    for j in delayed:
        zero = delay[..., j] == 0
        if zero.any():
            raise ValueError(
                f"tracks: column {j} is delayed in some members and not in others{_at(zero)}; its Pade states "
                "need a positive delay everywhere (split the batch, or give a small positive delay)")
    N = n + p * len(delayed)
    A_aug = np.zeros(shape + (N, N))
    B_aug = np.zeros(shape + (N, tracks.q))
    A_aug[..., :n, :n] = A
    for j, k in enumerate(tracks.track):
        if j not in delayed:
            B_aug[..., :n, k] += B1[..., :, j]
    for i, j in enumerate(delayed):
        k, s = tracks.track[j], slice(n + i * p, n + (i + 1) * p)
        Ap, Bp, Cp, Dp = pade(delay[..., j], p)
        b = B1[..., :, j:j + 1]
        A_aug[..., :n, s] = b @ Cp
        A_aug[..., s, s] = Ap
        B_aug[..., :n, k] += (b @ Dp)[..., 0]
        B_aug[..., s, k] = Bp[..., 0]
    return A_aug, B_aug


# --------------------------------------------------------------------------- exact frequency response


def _tie_matrix(w: np.ndarray, tracks: RoadTracks) -> np.ndarray:
    """E(jw) of shape (*S, F, r, q): E[j, k] = e^(-j w tau_j) where column j is on track k."""
    phase = np.exp(-1j * tracks.delay[..., None, :] * w[:, None])  # (*S, F, r)
    return phase[..., None] * tracks.combination()


def tie_response(H, omega, tracks: RoadTracks) -> np.ndarray:
    """The response to each track from the response to each column: H_q(jw) = H(jw) E(jw).

    E[j, k] = e^(-j w tau_j) where column j is on track k, 0 elsewhere (the
    exact delay).

    Parameters
    ----------
    H : array_like of complex, shape (*S, F, p, r)
        Responses to the r disturbance columns (:func:`frequency_response` of
        A, B1, C).
    omega : array_like, shape (F,)
        Its angular frequencies [rad/s].
    tracks : RoadTracks
        r columns.

    Returns
    -------
    ndarray of complex, shape (*S', F, p, q)
    """
    from .frequency import _frequencies

    w = _frequencies(omega)
    if H is None:
        raise TypeError("H must be a real or complex array of shape (*S, F, p, r); got None")
    H = np.asarray(H)
    if H.dtype.kind not in "iufc":
        raise TypeError(f"H must be a real or complex array; got dtype {H.dtype}")
    if H.ndim < 3 or H.shape[-3] != w.size:
        raise ValueError(f"H must have shape (*S, F, p, r) with F = {w.size} frequencies (len(omega)); "
                         f"got {H.shape}")
    if not np.isfinite(H).all():
        raise ValueError("H must be finite; it has NaN or inf")
    tracks = _tracks(tracks, H.shape[-1])
    E = _tie_matrix(w, tracks)
    try:
        return H @ E
    except ValueError:
        raise ValueError(f"batch shapes do not broadcast: H {H.shape[:-3]}, tracks' delay {tracks.shape}") from None


def delayed_frequency_response(closed_loop: ClosedLoop, omega, tracks: RoadTracks | None = None) -> np.ndarray:
    """Response of a closed loop's outputs to each road track, with the exact delay, (*S', F, p, q).

    H_q(jw) = C (jw I - A)^-1 B1 E(jw) (see :func:`tie_response`).

    Parameters
    ----------
    closed_loop : ClosedLoop or DelayedClosedLoop
        With r disturbance columns; a :class:`DelayedClosedLoop` brings its tracks.
    omega : array_like, shape (F,)
        Angular frequencies [rad/s].
    tracks : RoadTracks, optional
        Required for a plain :class:`ClosedLoop`; not allowed for a
        :class:`DelayedClosedLoop` (it has its own).
    """
    A, B, C, tracks = _exact_system(closed_loop, tracks)
    return tie_response(frequency_response(A, B, C, omega=omega), omega, tracks)


# --------------------------------------------------------------------------- exact covariance


def delayed_state_covariance(A, B1, tracks: RoadTracks, W=1.0) -> np.ndarray:
    """Steady covariance of x' = A x + sum_j b_j d_{k_j}(t - tau_j), exact in the delays, (*S', n, n).

    With D_ij = tau_j - tau_i and Y_ij the solution of
    A Y_ij + Y_ij A^T + b_i b_j^T = 0,

        X = sum_{i,j} W_{k_i k_j} F_ij,   F_ij = e^(A D_ij) Y_ij if D_ij >= 0,  Y_ij e^(A^T |D_ij|) if D_ij < 0,

    because E[d_k(t - tau_i - u) d_l(t - tau_j - v)] = W_kl delta(u - v - D_ij).
    All Y_ij come from one Lyapunov equation of the r copies of A driven by
    one noise, (I_r (x) A) Y + Y (I_r (x) A)^T + b b^T = 0, b = [b_1; ...; b_r].
    Without delays it is the usual A X + X A^T + B1 E0 W E0^T B1^T = 0.

    Parameters
    ----------
    A : array_like, shape (*S, n, n)
        Hurwitz.
    B1 : array_like, shape (*S, n, r)
    tracks : RoadTracks
        r columns.
    W : float, array_like of shape S, or IntensityMatrix (*S, q, q)
        Intensity of the q tracks [m^2/s], by the vehicle layer's rule.

    Raises
    ------
    NotStableError
        Where A is not Hurwitz, naming the batch index.
    """
    from scipy.linalg import expm

    A = _array("A", A, 2)
    n = _square("A", A)
    B1 = _input_matrix("B1", B1, n, "r")
    r = B1.shape[-1]
    tracks = _tracks(tracks, r)
    q = tracks.q
    _refuse_ambiguous_square(W, q, np.broadcast_shapes(A.shape[:-2], B1.shape[:-2], tracks.shape))
    Wm = _intensity(W, q)
    named, shape = _broadcast({"A": A, "B1": B1, "delay": tracks.delay, "W": Wm},
                              {"A": 2, "B1": 2, "delay": 1, "W": 2})
    A, B1, delay, Wm = named["A"], named["B1"], named["delay"], named["W"]
    big = np.zeros(shape + (r * n, r * n))
    for i in range(r):
        big[..., i * n:(i + 1) * n, i * n:(i + 1) * n] = A
    b = np.swapaxes(B1, -1, -2).reshape(shape + (r * n, 1))
    Y = state_covariance(big, b, 1.0).reshape(shape + (r, n, r, n))
    k = tracks.track
    X = np.zeros(shape + (n, n))
    for i in range(r):
        X += Wm[..., k[i], k[i], None, None] * Y[..., i, :, i, :]
        for j in range(i + 1, r):
            D = delay[..., j] - delay[..., i]
            Yij = Y[..., i, :, j, :]
            E = expm(A * np.abs(D)[..., None, None])
            T = np.where((D >= 0)[..., None, None], E @ Yij, Yij @ _transpose(E))
            T = Wm[..., k[i], k[j], None, None] * T
            X += T + _transpose(T)
    _refuse_inaccurate(X)
    return X


def _flat_delayed_covariance(A, B1, tracks: RoadTracks, W, errors: str) -> tuple:
    """(X, outcome) of :func:`delayed_state_covariance` over a flat batch of ``size`` members.

    A (size, n, n), B1 (size, n, r), tracks.delay (size, r), W (size,) or an
    IntensityMatrix (size, q, q).  With errors="nan", members whose A or B1
    hold NaN (a design that failed) or whose A is not Hurwitz are NaN, with
    their reason; no warning (the caller issues one).
    """
    if errors == "raise":
        X = delayed_state_covariance(A, B1, tracks, W)
        return X, BatchOutcome.none(X.shape[:-2])
    size, n = A.shape[0], A.shape[-1]
    finite = np.isfinite(A).all(axis=(-1, -2)) & np.isfinite(B1).all(axis=(-1, -2))
    reasons = {(int(i),): "A or B1 holds NaN (its design failed)" for i in np.flatnonzero(~finite)}
    growth = np.full(size, np.inf)
    growth[finite] = np.linalg.eigvals(A[finite]).real.max(axis=-1)
    for i in np.flatnonzero(finite & (growth >= 0)):
        reasons[(int(i),)] = f"the closed loop is not Hurwitz (an eigenvalue of A has real part {growth[i]:.3g} >= 0)"
    keep = np.flatnonzero(growth < 0)
    X = np.full((size, n, n), np.nan)
    pick = lambda idx: (A[idx], B1[idx], RoadTracks(tracks.track, tracks.delay[idx]),
                        IntensityMatrix(W.value[idx]) if isinstance(W, IntensityMatrix) else np.asarray(W)[idx])
    if keep.size:
        try:
            X[keep] = delayed_state_covariance(*pick(keep))
        except ValueError:  # a member the solver cannot do: find it (and any other) one by one
            for i in keep:
                try:
                    X[i] = delayed_state_covariance(*pick(np.array([i])))[0]
                except ValueError as exc:
                    reasons[(int(i),)] = str(exc)
    failed = np.zeros(size, dtype=bool)
    failed[[k[0] for k in reasons]] = True
    return X, BatchOutcome(failed, reasons)


# --------------------------------------------------------------------------- closed loops


@dataclass(frozen=True)
class DelayedClosedLoop(ClosedLoop):
    """A closed loop driven by q road tracks through the Pade states of its delayed columns.

    A, B1 (q columns), C and G act on the augmented state [x; xi] of
    :func:`pade_augment`, so the inherited :meth:`~ClosedLoop.J`,
    :meth:`~ClosedLoop.rms` and :meth:`~ClosedLoop.state_covariance`, and any
    tool taking (A, B1, C), see the Pade approximation of order ``order``;
    their W is the q x q intensity of the tracks.  The ``exact_*`` methods,
    :meth:`frequency_response` and :meth:`simulate` use the exact delay.

    Attributes
    ----------
    tracks : RoadTracks
        The tie of the model's disturbance columns to the tracks.
    order : int
        Pade order p.
    exact : tuple
        (A_e, B_e, C_e, tracks_e): the same loop with its delayed inputs as
        columns (no Pade states of the road), for the exact routes.
    V : ndarray or None
        The speed [m/s] of a :func:`wheelbase_design` (None when unknown):
        ``road=("iso", "C")`` then takes the intensity at that speed.

    Every intensity is required (``W``, or ``road`` and ``V``).  The ride
    measures :meth:`weighted_rms`, :meth:`tyre_load` and
    :meth:`travel_exceedance` use the exact delay; :meth:`to_control` and
    :meth:`to_scipy` export the Pade-augmented loop with its Pade states named.
    """

    tracks: RoadTracks | None = None
    order: int = 0
    exact: tuple = ()
    V: object = None

    def _intensity_of(self, W, road, V, where: str):
        """As a ClosedLoop's, except that ``road`` takes this design's speed when V is omitted.

        A road at another speed than the design's would give the intensity
        of one speed and the delay of another: refused.
        """
        if road is not None and self.V is not None:
            if V is None:
                V = self.V
            elif not np.allclose(np.asarray(V, dtype=float), self.V, rtol=1e-12, atol=0.0):
                own = float(self.V) if np.ndim(self.V) == 0 else np.array2string(np.asarray(self.V))
                raise ValueError(f"{where}: V = {V!r} is not the speed of this design ({own} m/s), which "
                                 "fixes its wheelbase delay; design at that speed (wheelbase_design) instead")
        return _given_intensity(W, road, V, where)

    def exact_state_covariance(self, W=None, *, road=None, V=None) -> np.ndarray:
        """State covariance of the exact routes' state (:func:`delayed_state_covariance`).

        The intensity of the tracks is required: ``W``, or ``road`` (and ``V``,
        by default the design's speed) as in :meth:`ClosedLoop.state_covariance`.
        """
        A, B, _, tracks = self.exact
        return delayed_state_covariance(A, B, tracks, self._intensity_of(W, road, V, "exact_state_covariance"))

    def _exact_Y(self, W, road, V, where: str) -> np.ndarray:
        self._errors("raise", where)
        C = self.exact[2]
        A, B, _, tracks = self.exact
        X = delayed_state_covariance(A, B, tracks, self._intensity_of(W, road, V, where))
        return C @ X @ _transpose(C)

    def exact_rms(self, W=None, *, road=None, V=None) -> dict:
        """r.m.s. of every output with the exact delay, {name: array of shape S}; the intensity is required."""
        values = _rms(self._exact_Y(W, road, V, "exact_rms"))
        return {name: values[..., i] for i, name in enumerate(self.outputs)}

    def exact_J(self, W=None, *, road=None, V=None) -> np.ndarray:
        """J of eq. (12) with the exact delay, trace(diag(w) C X C^T), shape S; the intensity is required."""
        return np.einsum("...i,...ii->...", self.output_weights, self._exact_Y(W, road, V, "exact_J"))

    def frequency_response(self, omega) -> np.ndarray:
        """Response of the outputs to each track with the exact delay, (*S, F, p, q)."""
        return delayed_frequency_response(self, omega)

    def simulate(self, W, dt: float, steps: int, realisations: int = 1, outputs=None, rng=None):
        """Time simulation with the exact delay (:func:`simulate_delayed_road`)."""
        return simulate_delayed_road(self, W, dt, steps, realisations, outputs, rng)

    # ----------------------------------------------------------------- ride measures, with the exact delay

    def weighted_rms(self, W=None, output: str = "sprung_acceleration", weighting="Wk", *, road=None, V=None,
                     errors: str | None = None, return_outcome: bool = False):
        """ISO 2631-1 a_w of an acceleration output with the exact delay, shape S.

        The weighting filter is appended to the exact routes' system
        (:func:`~avabsorber.vehicle.iso2631.append_weighting`) and its
        covariance solved exactly in the delays (:func:`delayed_state_covariance`);
        no Pade states, no sampling.  A failed design raises (``errors``
        is accepted for the signature of :meth:`ClosedLoop.weighted_rms`).
        """
        from .iso2631 import _acceleration_row, append_weighting, get_weighting

        W = self._intensity_of(W, road, V, "weighted_rms")
        self._errors(errors, "weighted_rms")
        wt = get_weighting(weighting)
        row = _acceleration_row(self.model, output, wt)
        A, B, C, tracks = self.exact
        Aw, Bw, Cw, _ = append_weighting(A, B, C, row, wt)
        X = delayed_state_covariance(Aw, Bw, tracks, W)
        c = Cw[..., -1:, :]
        a_w = _rms(c @ X @ _transpose(c))[..., 0]
        return (a_w, self.outcome) if return_outcome else a_w

    def _plant_loop(self) -> ClosedLoop:
        """The model's own states (no Pade or filter states): plant A, output rows on x only."""
        n = self.model.n
        A = self.lqr.A[..., :n, :n] if self.lqr is not None else self.exact[0][..., :n, :n]
        C = self.exact[2][..., :n]
        return ClosedLoop(self.model, np.asarray(A), self.exact[1][..., :n, :], C, self.G[..., :n],
                          self.output_weights, None, self.outcome, self.errors)

    def static_equilibrium(self, g: float | None = None):
        """Static sag of the model's bodies under gravity (the plant's, actuators off; no road states)."""
        return self._plant_loop().static_equilibrium(g)

    def _named(self):
        """This loop's Pade-augmented (A, B1, C) with names for every state and track (for interop)."""
        model, n = self.model, self.model.n
        delayed = self.tracks.delayed_columns()
        extra = [f"pade_{model.disturbances[j]}_{k + 1}" for j in delayed for k in range(self.order)]
        states = tuple(model.states) + tuple(extra)
        if len(states) != self.A.shape[-1]:  # not the layout of pade_augment: number them
            states = tuple(model.states) + tuple(f"xi{k + 1}" for k in range(self.A.shape[-1] - n))
        return _Named(self.A, self.B1, self.C, states, _track_names(model, self.tracks), tuple(self.outputs),
                      self.outcome, model)

    def to_control(self, member=None):
        """The Pade-augmented loop as ``control.StateSpace``: states x then the Pade states
        ``pade_<column>_<k>``, inputs the tracks (named by their front contact), the model's outputs."""
        from .interop import to_control

        return to_control(self._named(), member=member)

    def to_scipy(self, member=None):
        """The Pade-augmented loop as ``scipy.signal.StateSpace``."""
        from .interop import to_scipy

        return to_scipy(self._named(), member=member)


@dataclass(frozen=True)
class _Named:
    """A system with names, in the form :mod:`~avabsorber.vehicle.interop` converts (not a ClosedLoop)."""

    A: np.ndarray
    B1: np.ndarray
    C: np.ndarray
    states: tuple
    inputs: tuple
    outputs: tuple
    outcome: BatchOutcome
    model: object


def _track_names(model, tracks: RoadTracks) -> tuple:
    """Each track named by the disturbance of its least delayed column (its front contact)."""
    delay = tracks.delay.reshape(-1, tracks.r).max(axis=0)
    names = []
    for k in range(tracks.q):
        cols = [j for j, t in enumerate(tracks.track) if t == k]
        names.append(model.disturbances[min(cols, key=lambda j: delay[j])])
    return tuple(names)


def _exact_system(closed_loop, tracks) -> tuple:
    """(A, B, C, tracks) of a closed loop for the exact routes."""
    if isinstance(closed_loop, DelayedClosedLoop):
        if tracks is not None:
            raise TypeError("a DelayedClosedLoop has its own tracks; do not pass tracks")
        return closed_loop.exact
    if not isinstance(closed_loop, ClosedLoop):
        raise TypeError(f"closed_loop must be a ClosedLoop (from passive_design or lqr_design) or a "
                        f"DelayedClosedLoop; got {type(closed_loop).__name__}")
    if tracks is None:
        raise TypeError("tracks is required for a ClosedLoop: the tie of its disturbance columns "
                        "(from wheelbase or road_tracks)")
    return closed_loop.A, closed_loop.B1, closed_loop.C, _tracks(tracks, closed_loop.B1.shape[-1])


def _widen_to(closed_loop: ClosedLoop, shape: tuple) -> tuple:
    w = np.broadcast_to(closed_loop.output_weights, shape + closed_loop.output_weights.shape[-1:])
    return w, _widen(closed_loop.outcome, shape)


def delayed_closed_loop(closed_loop: ClosedLoop, tracks: RoadTracks, order: int) -> DelayedClosedLoop:
    """A closed loop of several road contacts, driven by its tracks through Pade states of the delay.

    The gain is the closed loop's own (u = -G x does not see the Pade
    states); the augmented (A, B1, C) is that of :func:`pade_augment`, with
    C padded by zeros.

    Parameters
    ----------
    closed_loop : ClosedLoop
        From :func:`~avabsorber.vehicle.design.passive_design` or
        :func:`~avabsorber.vehicle.design.lqr_design`, with r disturbance columns.
    tracks : RoadTracks
        r columns, e.g. ``wheelbase(V, L, rear=(False, True))``.
    order : int
        Pade order p (1 to :data:`MAX_ORDER`).

    Returns
    -------
    DelayedClosedLoop
        Batch shape S' (the closed loop's and the delays' broadcast).
    """
    if not isinstance(closed_loop, ClosedLoop) or isinstance(closed_loop, DelayedClosedLoop):
        raise TypeError(f"closed_loop must be a ClosedLoop (from passive_design or lqr_design); got "
                        f"{type(closed_loop).__name__}")
    tracks = _tracks(tracks, closed_loop.B1.shape[-1])
    order = _order(order)
    A, B = pade_augment(closed_loop.A, closed_loop.B1, tracks, order)
    shape, extra = A.shape[:-2], A.shape[-1] - closed_loop.A.shape[-1]
    pad = lambda M: np.concatenate([np.broadcast_to(M, shape + M.shape[-2:]),
                                    np.zeros(shape + (M.shape[-2], extra))], axis=-1)
    w, outcome = _widen_to(closed_loop, shape)
    exact = (closed_loop.A, closed_loop.B1, closed_loop.C, tracks)
    return DelayedClosedLoop(closed_loop.model, A, B, pad(closed_loop.C), pad(closed_loop.G), w,
                             closed_loop.lqr, outcome, closed_loop.errors, tracks=tracks, order=order, exact=exact)


def preview_lqr_design(model, tracks: RoadTracks, order: int, *, errors: str = "raise", rtol: float = 1e-10,
                       **values) -> DelayedClosedLoop:
    """LQR of the plant augmented by the Pade states of the delay: wheelbase preview.

    The plant [x; xi] of :func:`pade_augment` with B2_aug = [B2; 0],
    Q_aug = blkdiag(Q, 0), N_aug = [N; 0]; u = -G_aug [x; xi] with G_aug of
    eq. (16) for it.  The Pade states are driven by the tracks' velocity at
    the front, so this controller needs the front road measured (it
    previews what the rear wheels will meet); its J under the Pade model is
    at most that of :func:`~avabsorber.vehicle.design.lqr_design`, which
    ignores the delay.

    Under the exact delay the controller keeps its Pade states as an
    internal filter of the front road: the ``exact_*`` methods evaluate the
    plant with the true delay and that filter.

    Parameters
    ----------
    model : str, path or Model
        With at least one actuator and r disturbance columns.
    tracks : RoadTracks
        r columns.
    order : int
        Pade order p.
    errors, rtol
        As in :func:`~avabsorber.vehicle.design.lqr_design`.
    **values
        Every parameter and weight of the model.
    """
    errors = _check_errors(errors)
    model = load_model(model)
    if model.m == 0:
        raise ValueError(f"{model.name}: the model has no actuator (CONTROLS is empty); use delayed_closed_loop "
                         "of a passive_design")
    order = _order(order)
    params, weights = model.split_values(values)
    A, B1, B2 = model.state_space(**params)
    C, D = model.output_matrices(**params)
    Q, N, R = model.cost(**params, **weights)
    tracks = _tracks(tracks, B1.shape[-1])
    Aa, Ba = pade_augment(A, B1, tracks, order)
    n = A.shape[-1]
    # batched weights widen the batch too (Q, N, R), as in lqr_design
    shape = np.broadcast_shapes(Aa.shape[:-2], Q.shape[:-2], N.shape[:-2], R.shape[:-2])
    extra = Aa.shape[-1] - n
    rows = lambda M: np.concatenate([np.broadcast_to(M, shape + M.shape[-2:]),
                                     np.zeros(shape + (extra, M.shape[-1]))], axis=-2)
    cols = lambda M: np.concatenate([np.broadcast_to(M, shape + M.shape[-2:]),
                                     np.zeros(shape + (M.shape[-2], extra))], axis=-1)
    Qa, Na, B2a = cols(rows(Q)), rows(N), rows(B2)
    if errors == "raise":
        design = lqr(Aa, B2a, Qa, np.broadcast_to(R, shape + R.shape[-2:]), Na, rtol=rtol)
    else:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", BatchMemberWarning)
            design = lqr(Aa, B2a, Qa, np.broadcast_to(R, shape + R.shape[-2:]), Na, rtol=rtol, errors="nan")
    shape = design.G.shape[:-2]
    outcome = getattr(design, "outcome", None) or BatchOutcome.none(shape)
    Ccl = cols(C) - np.broadcast_to(D, shape + D.shape[-2:]) @ design.G
    w = model.output_weights(**weights)
    w = np.broadcast_to(w, shape + w.shape[-1:])
    Aa, Ba = (np.broadcast_to(M, shape + M.shape[-2:]) for M in (Aa, Ba))
    exact = _preview_exact(design.A_cl, Aa, np.broadcast_to(B1, shape + B1.shape[-2:]), Ba, Ccl, tracks, n)
    closed = DelayedClosedLoop(model, design.A_cl, np.ascontiguousarray(Ba), Ccl, design.G, w,
                               design, outcome, errors, tracks=tracks, order=order, exact=exact)
    if errors == "nan":
        _warn("preview_lqr_design", outcome)
    return closed


def _preview_exact(A_cl, A_aug, B1, B_aug, C, tracks: RoadTracks, n: int) -> tuple:
    """The preview loop with the true delay: the plant's Pade coupling b_j C_p removed, the Pade
    states kept as the controller's filter of the undelayed track (extra undelayed columns)."""
    A = np.array(A_cl)
    A[..., :n, n:] -= A_aug[..., :n, n:]  # the plant sees the true delayed road, not its Pade model
    filt = np.array(B_aug)
    filt[..., :n, :] = 0.0  # the filter's input: the undelayed track velocity into xi
    plant = np.concatenate([B1, np.zeros(B1.shape[:-2] + (A.shape[-1] - n, B1.shape[-1]))], axis=-2)
    B = np.concatenate([plant, filt], axis=-1)
    track = tracks.track + tuple(range(tracks.q))
    delay = np.concatenate([np.broadcast_to(tracks.delay, A.shape[:-2] + (tracks.r,)),
                            np.zeros(A.shape[:-2] + (tracks.q,))], axis=-1)
    return A, B, C, RoadTracks(track, delay)


# --------------------------------------------------------------------------- exact time simulation


def _held_input(A: np.ndarray, b: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Gamma(h) b = int_0^h e^(A s) ds b per member (h of the batch shape, may be 0)."""
    from scipy.linalg import expm

    n, c = A.shape[-1], b.shape[-1]
    M = np.zeros(A.shape[:-2] + (n + c, n + c))
    M[..., :n, :n] = A
    M[..., :n, n:] = b
    return expm(M * h[..., None, None])[..., :n, n:]


def _delayed_steps(A: np.ndarray, B: np.ndarray, delay: np.ndarray, dt: float) -> tuple:
    """(Phi, Gamma_early, Gamma_late, m) of one step with every column's ZOH road delayed exactly.

    Column j is late by tau_j = (m_j + f_j) dt (0 <= f_j < 1): over step k its
    input is sample k - m_j - 1 for the first f_j dt and sample k - m_j for the
    rest, so

        x[k+1] = Phi x[k] + sum_j (Ge_j d[k - m_j - 1] + Gl_j d[k - m_j]),
        Ge_j = e^(A (1 - f_j) dt) Gamma(f_j dt) b_j,   Gl_j = Gamma((1 - f_j) dt) b_j.
    """
    from scipy.linalg import expm

    steps = delay / dt
    m = np.floor(steps + 1e-9)  # a delay on the grid up to rounding is on the grid
    f = np.clip(steps - m, 0.0, 1.0)
    f = np.where(f < 1e-9, 0.0, f)
    Phi = expm(A * dt)
    r = B.shape[-1]
    Ge, Gl = np.empty(B.shape), np.empty(B.shape)
    for j in range(r):
        b = B[..., :, j:j + 1]
        fj = f[..., j]
        Ge[..., :, j] = (expm(A * ((1 - fj) * dt)[..., None, None]) @ _held_input(A, b, fj * dt))[..., 0]
        Gl[..., :, j] = _held_input(A, b, (1 - fj) * dt)[..., 0]
    return Phi, Ge, Gl, m.astype(int)


def simulate_delayed_lti(A, B, C, d, tracks: RoadTracks, dt: float) -> np.ndarray:
    """Outputs y[k] = C x[k] of x' = A x + sum_j b_j d_{k_j}(t - tau_j) for held samples d, exactly.

    d(t) is held over each step (zero-order hold) and zero before t = 0; the
    delayed input of column j is that held signal shifted by tau_j exactly
    (see :func:`_delayed_steps`), x(0) = 0.  With no delay it is
    :func:`~avabsorber.vehicle.simulate.simulate_lti` of B E0 (E0 the tie).

    Parameters
    ----------
    A : array_like, shape (*S, n, n)
    B : array_like, shape (*S, n, r)
    C : array_like, shape (*S, p, n)
    d : array_like, shape (T, *S', R, q)
        Track samples, S' the broadcast batch shape of A, B, C and the delays.
    tracks : RoadTracks
        r columns, q tracks.
    dt : float
        Step [s], finite and positive.

    Returns
    -------
    y : ndarray, shape (*S', R, T, p)
        Outputs at t = 0, dt, ..., (T-1) dt.
    """
    dt = _real_option("dt", dt)
    A = _array("A", A, 2)
    n = _square("A", A)
    B = _input_matrix("B", B, n, "r")
    tracks = _tracks(tracks, B.shape[-1])
    C = _output_matrix("C", C, n)
    named, shape = _broadcast({"A": A, "B": B, "C": C, "delay": tracks.delay},
                              {"A": 2, "B": 2, "C": 2, "delay": 1})
    A, B, C, delay = (np.ascontiguousarray(named[k]) for k in ("A", "B", "C", "delay"))
    d = _array("d", d, 2)
    if d.ndim != len(shape) + 3 or d.shape[1:-2] != shape or d.shape[-1] != tracks.q:
        raise ValueError(f"d must have shape (T, {', '.join(map(str, shape)) + ', ' if shape else ''}R, "
                         f"{tracks.q}) for the {tracks.q} track(s); got {d.shape}")
    T, R, r = d.shape[0], d.shape[-2], tracks.r
    Phi, Ge, Gl, m = _delayed_steps(A, B, delay, dt)
    # column j over step k: samples k - m_j - 1 (early part) and k - m_j (late part); zero before t = 0
    k = np.arange(T).reshape((T,) + (1,) * len(shape))
    u = np.zeros((T,) + shape + (R, 2 * r))
    for j, track in enumerate(tracks.track):
        for col, idx in ((2 * j, k - m[..., j] - 1), (2 * j + 1, k - m[..., j])):
            idx = np.broadcast_to(idx, (T,) + shape)
            taken = np.take_along_axis(d[..., track], np.maximum(idx, 0)[..., None], axis=0)
            u[..., col] = np.where((idx >= 0)[..., None], taken, 0.0)
    G = np.stack([Ge, Gl], axis=-1).reshape(shape + (n, 2 * r))
    return _recurse(Phi, G, C, u)


def simulate_delayed_road(closed_loop, W, dt: float, steps: int, realisations: int = 1, outputs=None,
                          rng=None, tracks: RoadTracks | None = None):
    """Simulate a closed loop of several road contacts with the exact delay of every contact.

    The q tracks' velocities are sampled and held over each step (white
    noise of intensity W, variance W/dt per sample, as
    :func:`~avabsorber.vehicle.simulate.simulate_road`); column j receives
    its track's held road shifted by tau_j exactly (:func:`simulate_delayed_lti`),
    so the result is exact for the held road.  The road and the simulation
    start max(tau) + dt before t = 0, so that at t = 0 the rear contacts are
    already on road the front ones drove over.  The step is judged as by
    :func:`~avabsorber.vehicle.simulate.simulate_road` (variance error of the
    kept outputs, the columns taken as independent inputs).

    Parameters
    ----------
    closed_loop : ClosedLoop or DelayedClosedLoop
        Every member a design that succeeded.  A :class:`DelayedClosedLoop`
        brings its tracks (and a preview controller's Pade filter).
    W : float, array_like of shape broadcasting to S, or IntensityMatrix (*S, q, q)
        Intensity of the q track velocities [m^2/s].
    dt : float
        Step [s], finite and positive.
    steps : int
        Number of steps T kept.
    realisations : int
        Road realisations R per design.
    outputs : str or sequence of str, optional
        Output names to keep (all by default).
    rng : numpy Generator or seed
    tracks : RoadTracks, optional
        Required for a plain :class:`ClosedLoop`.

    Returns
    -------
    Simulation
        Outputs of shape (*S, R, T) at t = 0 .. (T - 1) dt; ``d`` holds the q
        tracks' samples over those times, shape (T, *S, R, q).
    """
    from .simulate import Simulation, _check_step, _request

    A, B, C, tracks = _exact_system(closed_loop, tracks)
    dt, steps, realisations, names, rows = _request(closed_loop, dt, steps, realisations, outputs)
    named, shape = _broadcast({"A": A, "B": B, "C": C, "delay": tracks.delay}, {"A": 2, "B": 2, "C": 2, "delay": 1})
    A, B, C = named["A"], named["B"], named["C"][..., rows, :]
    q, r = tracks.q, tracks.r
    Wm = _intensity(W, q, shape)
    _check_step(A, B, C, np.broadcast_to(np.eye(r), shape + (r, r)), dt, names)
    pre = int(np.floor(tracks.delay.max(initial=0.0) / dt + 1e-9)) + 1
    if isinstance(W, IntensityMatrix):
        noise_W = IntensityMatrix(Wm[..., None, :, :])
    else:
        noise_W = Wm[..., :1, 0][..., None, :]
    d = white_noise(noise_W, dt, pre + steps, shape + (realisations, q), rng)  # from t = -pre dt
    delays = RoadTracks(tracks.track, np.broadcast_to(tracks.delay, shape + (r,)))
    y = simulate_delayed_lti(A, B, C, d, delays, dt)[..., pre:, :]
    return Simulation(np.arange(steps) * dt, {n: y[..., i] for i, n in enumerate(names)}, d[pre:],
                      float(W) if np.ndim(W) == 0 and not isinstance(W, IntensityMatrix) else W, dt)


def _recurse(Phi: np.ndarray, G: np.ndarray, C: np.ndarray, u: np.ndarray) -> np.ndarray:
    """y[k] = C x[k], x[k+1] = Phi x[k] + G u[k], x[0] = 0; u (T, *S, R, c) -> y (*S, R, T, p)."""
    T, shape, R, n = u.shape[0], Phi.shape[:-2], u.shape[-2], Phi.shape[-1]
    PhiT, CT = np.ascontiguousarray(_transpose(Phi)), np.ascontiguousarray(_transpose(C))
    drive = u @ np.ascontiguousarray(_transpose(G))  # (T, *S, R, n): batch (T, *S) against (*S)
    x = np.zeros(shape + (R, n))
    xs = np.empty((T,) + shape + (R, n))
    with np.errstate(over="ignore", invalid="ignore"):  # overflow is refused by name below
        for i in range(T):
            xs[i] = x
            x = x @ PhiT + drive[i]
    y = xs @ CT
    if not np.isfinite(y).all():
        raise ValueError("the simulation overflowed: the states grow beyond floating-point range "
                         "(A has unstable modes); simulate fewer steps or a stable system")
    return np.moveaxis(y, 0, -2)
