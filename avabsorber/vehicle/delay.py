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

Pade route (finite states, inside the synthesis of a controller only): each
delayed column gets a (p, p) Pade approximant of e^(-s tau) as p extra states
(:func:`pade`, :func:`pade_augment`), so the q track velocities drive an
augmented plant of n + p * (number of delayed columns) states.  The preview
LQR (``design(model, "preview", ...)``, :func:`_preview`) and an LQG filter on
delayed roads are designed on it; their loops are then evaluated with the
exact delay like every other.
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
from .measures.frequency import frequency_response
from .loop.h2 import _refuse_inaccurate, _rms, _widen
from .models.model import load_model
from .roads.road import IntensityMatrix, _count, _given_intensity, _intensity, _refuse_ambiguous_square, white_noise
from .roads.tracks import RoadTracks, _positive, _tracks, left_right_intensity, model_tracks, road_tracks, wheelbase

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
    "delayed_closed_loop",
    "preview_lqr_design",
    "simulate_delayed_lti",
    "simulate_delayed_road",
]

MAX_ORDER = 16  # Pade orders above this gain nothing in double precision (its coefficients span 1e-30)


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
    from .measures.frequency import _frequencies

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
    from .measures.frequency import _frequencies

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


def delayed_frequency_response(closed_loop, omega, tracks: RoadTracks | None = None) -> np.ndarray:
    """Response of a closed loop's outputs to each road track, with the exact delay, (*S', F, p, q).

    H_q(jw) = C (jw I - A)^-1 B1 E(jw) (see :func:`tie_response`).  A
    :class:`~avabsorber.vehicle.closed_loop.ClosedLoop` brings its tracks;
    ``tracks`` re-ties the road columns of a loop that has none delayed.
    """
    from .loop.closed_loop import ClosedLoop

    if not isinstance(closed_loop, ClosedLoop):
        raise TypeError(f"closed_loop must be a ClosedLoop (from design); got {type(closed_loop).__name__}")
    if tracks is not None:
        if closed_loop.delayed:
            raise TypeError("the closed loop has its own delayed tracks; do not pass tracks")
        tracks = _tracks(tracks, closed_loop.B1.shape[-1])
    else:
        tracks = closed_loop.tracks
    return tie_response(frequency_response(closed_loop.A, closed_loop.B1, closed_loop.C, omega=omega), omega, tracks)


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



# --------------------------------------------------------------------------- closed loops on delayed roads


def _augmented_names(model, tracks: RoadTracks, order: int) -> tuple:
    """The states of :func:`pade_augment`: the model's, then ``pade_<column>_<k>`` per delayed column."""
    extra = [f"pade_{model.disturbances[j]}_{k + 1}" for j in tracks.delayed_columns() for k in range(order)]
    return tuple(model.states) + tuple(extra)


def _preview(p, tracks: RoadTracks, order: int, errors: str, rtol: float, speed):
    """The wheelbase preview LQR: the LQR of the plant augmented by the Pade states of the delay.

    The plant [x; xi] of :func:`pade_augment` with B2_aug = [B2; 0],
    Q_aug = blkdiag(Q, 0), N_aug = [N; 0]; u = -G_aug [x; xi] with G_aug of
    eq. (16) for it.  The Pade states are driven by the tracks' velocity at
    the front, so this controller needs the front road measured (it
    previews what the rear wheels will meet); its J under the Pade model is
    at most that of the plain LQR, which ignores the delay.  In the loop the
    plant sees the exactly delayed road and the controller keeps its Pade
    states as an internal filter of the undelayed front track
    (:func:`_preview_exact`): every measure is exact in the delay.
    """
    from .loop.closed_loop import Controller
    from .designs.design import _assemble, _lqr

    order = _order(order)
    model = p.model
    A, B1, B2, C, D = p.matrices
    Q, N, R = p.cost("preview")
    Aa, Ba = pade_augment(A, B1, tracks, order)
    n = A.shape[-1]
    # batched weights widen the batch too (Q, N, R)
    shape = np.broadcast_shapes(Aa.shape[:-2], Q.shape[:-2], N.shape[:-2], R.shape[:-2])
    extra = Aa.shape[-1] - n
    rows = lambda M: np.concatenate([np.broadcast_to(M, shape + M.shape[-2:]),
                                     np.zeros(shape + (extra, M.shape[-1]))], axis=-2)
    cols = lambda M: np.concatenate([np.broadcast_to(M, shape + M.shape[-2:]),
                                     np.zeros(shape + (M.shape[-2], extra))], axis=-1)
    design, outcome = _lqr(Aa, rows(B2), cols(rows(Q)), rows(N), np.broadcast_to(R, shape + R.shape[-2:]),
                           errors, rtol)
    shape = design.G.shape[:-2]
    Ccl = cols(C) - np.broadcast_to(D, shape + D.shape[-2:]) @ design.G
    Aa, Ba = (np.broadcast_to(M, shape + M.shape[-2:]) for M in (Aa, Ba))
    A_e, B_e, C_e, tracks_e = _preview_exact(design.A_cl, Aa, np.broadcast_to(B1, shape + B1.shape[-2:]), Ba, Ccl,
                                             tracks, n)
    names = _augmented_names(model, tracks, order)
    fronts = tuple(f"{t}_preview" for t in _track_names(model, tracks))
    return _assemble(p, A_e, B_e, C_e, design.G, Controller("preview", lqr=design, order=order), outcome, errors,
                     tracks_e, speed, state_names=names, road_names=tuple(model.disturbances) + fronts)


# --------------------------------------------------------------------------- names kept for one release


def wheelbase_design(model, V, *, order: int, control: str = "passive", L=None, rear=None, track=None,
                     errors: str = "raise", rtol: float = 1e-10, **values):
    """Deprecated: ``design(model, control, speed=V, order=..., **values)`` (or ``tracks=wheelbase(V, L, rear)``).

    Every measure of the loop uses the exact delay; ``order`` is used only
    inside the synthesis of a preview controller.
    """
    from .loop.closed_loop import _deprecated
    from .designs.design import design

    _deprecated("wheelbase_design(model, V, ...)", "design(model, control, speed=V, ...)")
    if (L is None) != (rear is None):
        raise TypeError("give both L and rear (a model without ROAD_POSITIONS), or neither")
    _order(order)
    options = dict(errors=errors, rtol=rtol, order=order if control == "preview" else None)
    if L is None:
        loop = design(model, control, speed=V, **options, **values)
        return loop
    from dataclasses import replace

    loop = design(model, control, tracks=wheelbase(V, L, rear, track), **options, **values)
    return replace(loop, speed=_positive("V (vehicle speed, m/s)", V))


def preview_lqr_design(model, tracks: RoadTracks, order: int, *, errors: str = "raise", rtol: float = 1e-10,
                       **values):
    """Deprecated: ``design(model, "preview", tracks=tracks, order=order, **values)``."""
    from .loop.closed_loop import _deprecated
    from .designs.design import design

    _deprecated("preview_lqr_design(model, tracks, order, ...)", 'design(model, "preview", tracks=..., order=...)')
    return design(model, "preview", tracks=tracks, order=order, errors=errors, rtol=rtol, **values)


def delayed_closed_loop(closed_loop, tracks: RoadTracks, order: int = None):
    """Deprecated: the loop with its road columns tied to ``tracks`` (``design(..., tracks=tracks)``).

    The loop's gain is its own (it feeds back the plant's states only); the
    result's measures use the exact delay.  ``order`` is ignored.
    """
    from .loop.closed_loop import _deprecated

    _deprecated("delayed_closed_loop(loop, tracks, order)", "design(model, control, tracks=tracks, ...)")
    return _retie(closed_loop, tracks)


def _retie(closed_loop, tracks: RoadTracks):
    """A passive or LQR loop with its road columns tied to ``tracks`` (its gain sees the plant only)."""
    from dataclasses import replace

    from .loop.closed_loop import ClosedLoop
    from .loop.h2 import _widen

    if not isinstance(closed_loop, ClosedLoop) or closed_loop.delayed or closed_loop.control not in ("passive", "lqr"):
        raise TypeError(f"closed_loop must be a passive or LQR ClosedLoop without delay; got {closed_loop!r:.80}")
    tracks = _tracks(tracks, closed_loop.B1.shape[-1])
    shape = np.broadcast_shapes(closed_loop.shape, tracks.shape)
    wide = lambda M: None if M is None else np.ascontiguousarray(np.broadcast_to(M, shape + M.shape[-2:]))
    w = closed_loop.output_weights
    return replace(closed_loop, A=wide(closed_loop.A), B1=wide(closed_loop.B1), C=wide(closed_loop.C),
                   G=wide(closed_loop.G), output_weights=None if w is None else np.broadcast_to(w, shape + w.shape[-1:]),
                   outcome=_widen(closed_loop.outcome, shape),
                   tracks=RoadTracks(tracks.track, np.broadcast_to(tracks.delay, shape + (tracks.r,))))


def __getattr__(name: str):
    if name == "DelayedClosedLoop":
        from .loop.closed_loop import ClosedLoop, _deprecated

        _deprecated("DelayedClosedLoop", "ClosedLoop (every design returns one; loop.delayed says it has delays)")
        return ClosedLoop
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _track_names(model, tracks: RoadTracks) -> tuple:
    """Each track named by the disturbance of its least delayed column (its front contact)."""
    delay = tracks.delay.reshape(-1, tracks.r).max(axis=0)
    names = []
    for k in range(tracks.q):
        cols = [j for j, t in enumerate(tracks.track) if t == k]
        names.append(model.disturbances[min(cols, key=lambda j: delay[j])])
    return tuple(names)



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
    """Deprecated: ``simulate_road(loop, W, ...)`` (every loop is simulated with its exact delays).

    ``tracks`` re-ties the road columns of a loop that has none delayed.
    """
    from .loop.closed_loop import _deprecated
    from .measures.simulate import simulate_road

    _deprecated("simulate_delayed_road", "simulate_road (exact in the delay for every loop)")
    if tracks is not None:
        closed_loop = _retie(closed_loop, tracks)
    return simulate_road(closed_loop, W, dt, steps, realisations, outputs, rng)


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
