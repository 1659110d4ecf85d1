"""Exact gradients of the design measures with respect to parameters and weights.

Batched, for P parameters (or weights) at once, from the partial derivatives
the derivation generates (``Model.state_space_derivatives``,
``Model.output_derivatives``): no finite differences anywhere.

Notation.  A closed loop x' = A x + B d, y = C x, d white of intensity N
(the road's W, and for LQG the sensors' V too), has the steady covariance

    A S + S A^T + B N B^T = 0                                     (1)

and the measures y_i's variance  v_i = c_i S c_i^T  and J = tr(diag(w) C S C^T)
(eq. 12 under white road velocity; :meth:`ClosedLoop.J`).  ``d`` is the
derivative by one parameter theta_k (the axis P of every result).

Variances (forward and adjoint routes, the same numbers).  Differentiating (1),
dS solves  A dS + dS A^T + M = 0  with  M = dA S + S dA^T + dB N B^T + B N dB^T,
so  dv_i = 2 dc_i S c_i^T + c_i dS c_i^T.  With the adjoint L_i of output i,
A^T L_i + L_i A + c_i^T c_i = 0, the second term is tr(L_i M): one Lyapunov
solve per output instead of one per parameter (the cheaper of the two is used).

J, one adjoint.  With Q_c = C^T diag(w) C and A^T L + L A + Q_c = 0,

    dJ = 2 tr(diag(w) dC S C^T) + sum_i dw_i (C S C^T)_ii
         + 2 tr(L dA S) + 2 tr(L dB N B^T)                          (2)

(S, L, N symmetric).  For a passive design (u = 0) A, B, C are the model's.

LQR (eqs. 12-16).  With Q, N, R = C^T W C, C^T W D, D^T W D (eq. 14),
K = R^-1 (B2^T P + N^T) and P of eq. (15), J = tr(B1^T P B1 W) and P is the
adjoint L of the closed loop A - B2 K, C - D K (its Lyapunov form
(A - B2 K)^T P + P (A - B2 K) + (C - D K)^T W (C - D K) = 0).  J is
stationary in the gain: for every stabilising K the closed-loop P_K >= P,
with equality at the optimum, so dJ/dK = 0 at K for any road intensity.
Hence only the explicit dependence enters: (2) with the gain held fixed,

    dA -> dA - dB2 K,   dC -> dC - dD K,   L -> P

(one Lyapunov solve, for S; none for the adjoint).  Written with the cost
matrices it is dJ = tr(dQ_cl S) + 2 tr(P (dA - dB2 K) S) + 2 tr(P dB1 W B1^T)
with dQ_cl = dQ - dN K - K^T dN^T + K^T dR K, which the C, D form above is.

The variances of an LQR loop are not stationary in K: they need dK.
Differentiating eq. (15) (the terms in dK cancel, eq. 16 being its
stationarity), dP solves the closed-loop Lyapunov equation

    A_cl^T dP + dP A_cl + dA_cl^T P + P dA_cl + dQ_cl = 0,   A_cl = A - B2 K,

(one per parameter, the parameter axis a batch axis), dA_cl = dA - dB2 K,
and  dK = R^-1 (dB2^T P + B2^T dP + dN^T - dR K), where
dN^T - dR K = dD^T W C_cl + D^T W dC_cl + D^T dW C_cl (C_cl = C - D K,
dC_cl = dC - dD K).  The loop's total derivatives are then
dA - dB2 K - B2 dK and dC - dD K - D dK.

ISO 2631-1 weighted variance a_w^2 (:func:`~.iso2631.weighted_rms`): the filter
(Aw, Bw, Cw) does not depend on the parameters, so the augmented loop's
derivatives are block-structured: dA_a = [[dA, 0], [Bw dc, 0]], dB_a = [dB; 0],
dc_w = 0, with dA, dB, dc the loop's total derivatives (dK included).

LQG (:func:`~.lqg.lqg_design`; z = (x, e), sensors C_m, noises W, V).  Its J
(road and sensor noise, with the filter designed for the same W) is
J = tr(P_c B1 W B1^T) + tr(P_f K^T R K) and is stationary in both gains:
J = tr(P_c B1 W B1^T) + E |K e|_R^2 for any estimator gain L (the LQR square
completion), and the error covariance is smallest at the Kalman gain; with L
at the Kalman gain the estimate and the error are orthogonal, so the K-part is
stationary too.  So (2) applies to the z-loop with both gains fixed:
dA_z = [[dA - dB2 K, dB2 K], [0, dA - L dC_m]], dB_z = [[dB1, 0], [dB1, 0]],
dC_z = [dC - dD K, dD K], L_z the z-loop's adjoint (one more solve).  Its
variances need dK (above) and dL: differentiating the filter Riccati
equation, A_e dP_f + dP_f A_e^T + (dA - L dC_m) P_f + P_f (dA - L dC_m)^T
+ dB1 W B1^T + B1 W dB1^T = 0 with A_e = A - L C_m, and
dL = (dP_f C_m^T + P_f dC_m^T) V^-1.

Preview and LQG on delayed roads (:func:`~.delay._preview`, :func:`~.lqg._lqg`).  Their gains are
designed on the Pade plant of the delay (:func:`~.delay.pade_augment`): A_a = [[A, b_j C_p], [0, A_p]],
B_a from the q tracks, B2_a = [B2; 0], C_a = [C, 0] (Q_a = blkdiag(Q, 0), N_a = [N; 0]), C_m,a =
[C_m, 0]; the Pade blocks of column j are (A_1 / tau_j, B_1 / sqrt(tau_j), C_1 / sqrt(tau_j), D_1), so
dA_p = -A_p dtau/tau, dB_p = -B_p dtau/(2 tau), dC_p = -C_p dtau/(2 tau) (dtau from the lever arms
with ``speed=``, zero with ``tracks=``).  The gain's derivative is that of eq. (15) for the augmented
problem (above, with A_a, B2_a, C_a), the filter's that of its Riccati equation with A_a, B_a, C_m,a.
The loops are evaluated with the exact delay, in which the gains are not optimal, so J is not
stationary in them: the total derivatives (dK_a, dL included) go forward through the delayed
covariance.  The preview loop is [[A - B2 K_x, -B2 K_xi], [0, A_p]] with the road columns B1 and the
filter's input B_p (the undelayed front track, extra columns); the delayed LQG loop, in z = (x, x_hat),
[[A, -B2 K_a], [L C_m, A_a - L C_m,a - B2_a K_a]] with [B1; 0] (delayed) and the sensor noise [0; L]
(undelayed, intensity V).

Names in ``wrt`` are parameters or weights of the model (default: all of
``model.parameters`` then ``model.weights``); a weight moves J (through w) and,
for LQR and LQG, the gain K.  Results are (value, gradient) pairs
(:class:`Gradient`), the gradient's axis P in the order of ``wrt``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ...numerics._checks import _array, _at, _broadcast, _output_matrix
from ...numerics.lyapunov import solve_lyapunov
from ...numerics.outcome import BatchOutcome, _check_errors, _quiet_members, _warn
from ..designs.design import design as _loop_of
from ..loop.h2 import _covariance, _weights, _widen
from ..models.model import Model, load_model
from ..roads.road import IntensityMatrix, _intensity
from ..loop.closed_loop import CONTROLS, _deprecated
from ..roads.tracks import RoadTracks, _trivial

__all__ = ["DESIGNS", "Gradient", "J_gradient", "h2_cost_gradient", "variance_gradient", "weighted_variance_gradient"]

DESIGNS = CONTROLS  # the name before control= (every design's vocabulary)


class Gradient(NamedTuple):
    """A measure and its gradient: ``value, gradient = J_gradient(...)``.

    Attributes
    ----------
    value : ndarray
        The measure, shape S (J, a_w^2) or (*S, p) (variances).
    gradient : ndarray
        Its partial derivatives, shape (*S, P) or (*S, P, p): axis P in the order of ``wrt``.
    """

    value: np.ndarray
    gradient: np.ndarray


# ------------------------------------------------------------------------------------------- checks


def _sequence(value, allowed: tuple, expected: str) -> tuple:
    """``value`` as a tuple of names from ``allowed``: a str is one name; each name once, at least one."""
    if isinstance(value, str):
        value = (value,)
    if isinstance(value, (bytes, Mapping, set, frozenset)) or not hasattr(value, "__iter__"):
        raise TypeError(f"{expected}; got {type(value).__name__} {value!r:.60}")
    names = tuple(value)
    if not names:
        raise ValueError(f"{expected}; got none")
    for name in names:
        if not isinstance(name, str):
            raise TypeError(f"{expected}; got the item {name!r:.40} of type {type(name).__name__}")
    unknown = [n for n in names if n not in allowed]
    if unknown:
        raise ValueError(f"{expected}; got {', '.join(map(repr, unknown))}, not among them")
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ValueError(f"{expected}, each once; got {', '.join(map(repr, twice))} more than once")
    return names


def _wrt(model: Model, wrt, where: str) -> tuple:
    """The names to differentiate by, checked: known, each once, at least one."""
    allowed = model.parameters + model.weights
    if wrt is None:
        return allowed
    return _sequence(wrt, allowed, f"{where}: wrt must be a sequence of parameter or weight names of "
                                   f"{model.name} ({', '.join(allowed)})")


def _control(control, design, sensors, where: str) -> str:
    """The control, from ``control=`` or its deprecated name ``design=`` (with a warning), checked."""
    if design is not None:
        if control is not None:
            raise TypeError(f"{where}: give control= only (design= is its deprecated name); got control="
                            f"{control!r} and design={design!r}")
        _deprecated(f"{where}(design=...)", f"{where}(control=...)", stacklevel=5)
        control = design
    if control is None:
        control = "passive"
    if not (isinstance(control, str) and control in CONTROLS):
        raise ValueError(f'{where}: control must be one of {", ".join(map(repr, CONTROLS))}; got {control!r}')
    if control == "lqg" and not isinstance(sensors, Mapping):
        raise TypeError(f"{where}: control='lqg' needs sensors, a mapping {{output or state name: noise "
                        f"intensity}}; got {type(sensors).__name__}")
    if control != "lqg" and sensors is not None:
        raise TypeError(f"{where}: sensors are only used with control='lqg'; got control={control!r}")
    return control


def _shaped_output(model: Model, control: str, weighting, output) -> str | None:
    """The name of a shaped loop's weighted output (its last row), or None for other controls."""
    if control != "shaped":
        return None
    from ..measures.iso2631 import _default_acceleration, get_weighting

    return f"{output or _default_acceleration(model)}_{get_weighting(weighting).name}"


def _outputs(model: Model, outputs, where: str, extra: str | None = None) -> tuple:
    """Row indices of the named outputs (all of the model's by default); ``extra`` is one more, last."""
    if outputs is None:
        return tuple(range(len(model.outputs)))
    allowed = model.outputs + ((extra,) if extra else ())
    names = _sequence(outputs, allowed, f"{where}: outputs must be a sequence of output names of "
                                        f"{model.name} ({', '.join(allowed)})")
    return tuple(allowed.index(n) for n in names)


# ------------------------------------------------------------------------------------------- helpers


def _T(M: np.ndarray) -> np.ndarray:
    return np.swapaxes(M, -1, -2)


def _pair(dM: np.ndarray, X: np.ndarray) -> np.ndarray:
    """sum_ij dM[..., k, i, j] X[..., i, j], shape (*S, P): the trace tr(dM X^T) per parameter."""
    S, (P, r, c) = dM.shape[:-3], dM.shape[-3:]
    flat = np.ascontiguousarray(np.broadcast_to(X, S + (r, c))).reshape(S + (r * c, 1))
    return (dM.reshape(S + (P, r * c)) @ flat)[..., 0]


def _quiet(solve, *args, **kwargs):
    with _quiet_members():
        return solve(*args, **kwargs)


def _lyap(A: np.ndarray, Q: np.ndarray, errors: str) -> tuple:
    """(X, failed mask over the leading batch axes of A) of A X + X A^T + Q = 0 (sensitivity equations).

    Q is symmetrised first: it is symmetric in exact arithmetic, and the
    solver's symmetry check is not the place to judge rounding of a product.
    """
    Q = (Q + _T(Q)) / 2
    if errors == "raise":
        return solve_lyapunov(A, Q, check=False), None
    X, outcome = _quiet(solve_lyapunov, A, Q, check=False, errors="nan", return_outcome=True)
    return X, np.asarray(outcome.failed)


@dataclass
class _Loop:
    """A closed loop x' = A x + B d (intensity Nz), y = C x, with its derivatives by the P names.

    dA, dB, dC have shapes (*S, P', ., .): the rows ``own`` of the P names (the
    parameters, when the weights move nothing but w; all P when they move a
    gain); dw has all P rows, shape (*S, P, p).  They hold the gains fixed (J's
    explicit derivative) or include the gains' derivatives, as the builder was asked.
    ``adjoint`` is L of eq. (2) when known without a solve (P of an LQR loop).  On delayed roads
    (Nz None) ``tracks`` ties the columns of B, ``noise`` the intensity of the undelayed columns
    after the road's q tracks (an LQG loop's sensor noise), blkdiag(W, noise) the whole intensity.
    """

    A: np.ndarray
    B: np.ndarray
    Nz: np.ndarray
    C: np.ndarray
    w: np.ndarray
    dA: np.ndarray
    dB: np.ndarray
    dC: np.ndarray
    dw: np.ndarray
    outcome: BatchOutcome
    own: np.ndarray | None = None
    adjoint: np.ndarray | None = None
    tracks: object = None
    noise: np.ndarray | None = None  # on delayed roads: the intensity of the inputs after the road's (sensors)


# ------------------------------------------------------------------------------------------- derivatives


def _model_derivatives(model: Model, names: tuple, params: dict, shape: tuple, every: bool) -> tuple:
    """(dA, dB1, dB2, dC, dD, own): shapes (*S, P', ., .) for the rows ``own`` of ``names``.

    The rows of the parameters only (P' of them), or with ``every`` all P rows,
    zero for the weights (a copy: only where a weight moves a gain).
    """
    own = [i for i, n in enumerate(names) if n in model.parameters]
    wanted = [names[i] for i in own]
    P = len(names)
    if wanted:
        parts = model.state_space_derivatives(wrt=wanted, **params) + model.output_derivatives(wrt=wanted, **params)
    else:  # weights only: the plant does not move
        A, B1, B2 = model.state_space(**params)
        C, D = model.output_matrices(**params)
        parts = tuple(np.zeros(M.shape[:-2] + (0,) + M.shape[-2:]) for M in (A, B1, B2, C, D))
    out = []
    for d in parts:
        if len(own) == P or not every:
            out.append(np.broadcast_to(d, shape + d.shape[-3:]))
            continue
        full = np.zeros(shape + (P,) + d.shape[-2:])
        full[..., own, :, :] = d
        out.append(full)
    return tuple(out) + (np.arange(P) if every else np.array(own, dtype=int),)


def _weight_derivatives(model: Model, names: tuple) -> np.ndarray:
    """dw[k, i] = d w_i / d names[k], shape (P, p): w_i is the weight named in COST (or a constant)."""
    terms = dict(model.cost_terms)
    return np.array([[1.0 if terms.get(out) == name else 0.0 for out in model.outputs] for name in names])


def _batch(model: Model, names: tuple, values: dict, shape: tuple, every: bool = False) -> tuple:
    params, _ = model.split_values(values)
    return _model_derivatives(model, names, params, shape, every) + (_weight_derivatives(model, names),)


def _gain_derivative(A_cl, B2, D, C_cl, w, R, P, K, dA, dB2, dC, dD, dw, errors) -> tuple:
    """(dK, failed) of the LQR gain: the derivative of eq. (15) (see the module docstring)."""
    dA_cl = dA - dB2 @ K[..., None, :, :]
    dC_cl = dC - dD @ K[..., None, :, :]
    wC = w[..., :, None] * C_cl
    Pe = P[..., None, :, :]
    sym = _T(dA_cl) @ Pe
    dQ_cl = _T(dC_cl) @ wC[..., None, :, :]
    dQ_cl = dQ_cl + _T(dQ_cl) + _T(C_cl)[..., None, :, :] @ (dw[..., :, None] * C_cl[..., None, :, :])
    dP, failed = _lyap(_T(A_cl)[..., None, :, :], sym + _T(sym) + dQ_cl, errors)
    rhs = (_T(dB2) @ Pe + _T(B2)[..., None, :, :] @ dP + _T(dD) @ wC[..., None, :, :]
           + _T(D)[..., None, :, :] @ (w[..., None, :, None] * dC_cl)
           + _T(D)[..., None, :, :] @ (dw[..., :, None] * C_cl[..., None, :, :]))
    dK = np.linalg.solve(R[..., None, :, :], rhs)
    return dK, failed


def _road(route: dict) -> dict:
    """The design's road options (tracks= or speed=) of ``route``."""
    return {k: route[k] for k in ("tracks", "speed") if route.get(k) is not None}


def _delayed_route(route: dict) -> bool:
    return bool(_road(route))


def _intensity_of(W, cl, S) -> np.ndarray | None:
    """The road columns' intensity of eq. (1), r x r; None on the delayed route (which ties the tracks itself)."""
    return None if cl.delayed or not _trivial(cl.tracks) else _intensity(W, cl.B1.shape[-1], S)


def _passive_loop(model, names, W, errors, values, route) -> _Loop:
    cl = _loop_of(model, "passive", errors=errors, **_road(route), **values)
    dA, dB1, _, dC, _, own, dw = _batch(model, names, values, cl.shape)
    return _Loop(cl.A, cl.B1, _intensity_of(W, cl, cl.shape), cl.C, cl.output_weights, dA, dB1, dC,
                 np.broadcast_to(dw, cl.shape + dw.shape), cl.outcome, own, tracks=cl.tracks)


def _shaped_derivatives(cl, dA, dB1, dB2, dC, dD, dw, D) -> tuple:
    """The derivatives of the plant with the weighting filter in series (the filter does not move).

    With A_a = [[A, 0], [Bw c, Aw]], B1_a = [B1; 0], B2_a = [B2; Bw d],
    C_z = [[C, 0], [Dw c, Cw]], D_z = [D; Dw d] (:func:`~.iso2631._shaped`):
    dA_a = [[dA, 0], [Bw dc, 0]], dB1_a = [dB1; 0], dB2_a = [dB2; Bw dd],
    dC_z = [[dC, 0], [Dw dc, 0]], dD_z = [dD; Dw dd]; and the weights w_z (the
    raw acceleration's weight moved to the weighted row) move as w does.
    """
    from ..measures.iso2631 import _acceleration_row, weighting_filter

    wt = cl.controller.weighting
    row = _acceleration_row(cl.model, cl.controller.output, wt)
    Aw, Bw, Cw, Dw = weighting_filter(wt)
    n, nw, q = dA.shape[-1], Aw.shape[0], dB1.shape[-1]
    lead = dA.shape[:-2]
    dc, dd = dC[..., row:row + 1, :], dD[..., row:row + 1, :]
    dAa = np.zeros(lead + (n + nw, n + nw))
    dAa[..., :n, :n], dAa[..., n:, :n] = dA, Bw @ dc
    dB1a = np.concatenate([dB1, np.zeros(lead + (nw, q))], axis=-2)
    dB2a = np.concatenate([dB2, Bw @ dd], axis=-2)
    dCz = np.concatenate([np.concatenate([dC, np.zeros(dC.shape[:-1] + (nw,))], axis=-1),
                          np.concatenate([Dw @ dc, np.zeros(dc.shape[:-1] + (nw,))], axis=-1)], axis=-2)
    dDz = np.concatenate([dD, Dw @ dd], axis=-2)
    dwz = np.concatenate([dw, dw[..., row:row + 1]], axis=-1)
    dwz[..., row] = 0.0  # the weighted acceleration replaces the raw one
    Dz = np.concatenate([D, Dw @ D[..., row:row + 1, :]], axis=-2)
    return dAa, dB1a, dB2a, dCz, dDz, dwz, Dz


def _lqr_loop(model, names, W, errors, rtol, values, fixed: bool, control: str = "lqr", route=None) -> _Loop:
    """An LQR or frequency-shaped loop (the LQR of the plant, or of the plant with the weighting filter)."""
    route = route or {}
    options = dict(errors=errors, rtol=rtol, **_road(route))
    if control == "shaped":
        options.update(weighting=route.get("weighting", "Wk"), output=route.get("output"))
    cl = _loop_of(model, control, **options, **values) if errors == "raise" else \
        _quiet(_loop_of, model, control, **options, **values)
    S = cl.shape
    dA, dB1, dB2, dC, dD, own, dw = _batch(model, names, values, S, every=not fixed)
    dw = np.broadcast_to(dw, S + dw.shape)
    params, _ = model.split_values(values)
    D = np.broadcast_to(model.output_matrices(**params)[1], S + (len(model.outputs), model.m))
    if control == "shaped":
        dA, dB1, dB2, dC, dD, dw, D = _shaped_derivatives(cl, dA, dB1, dB2, dC, dD, dw, D)
    wide = lambda M: np.broadcast_to(M, S + M.shape[-2:])
    K, B2, P = cl.G, wide(cl.lqr.B), wide(cl.lqr.P)
    Nz = _intensity_of(W, cl, S)
    Ke = K[..., None, :, :]
    dA_cl, dC_cl = dA - dB2 @ Ke, dC - dD @ Ke
    if fixed:
        return _Loop(cl.A, cl.B1, Nz, cl.C, cl.output_weights, dA_cl, dB1, dC_cl, dw, cl.outcome, own, adjoint=P,
                     tracks=cl.tracks)
    R = wide(cl.lqr.R)
    dK, failed = _gain_derivative(cl.A, B2, D, cl.C, cl.output_weights, R, P, K, dA, dB2, dC, dD, dw, errors)
    outcome = _merge_failed(cl.outcome, failed, "the gain's sensitivity equation could not be solved")
    return _Loop(cl.A, cl.B1, Nz, cl.C, cl.output_weights, dA_cl - B2[..., None, :, :] @ dK, dB1,
                 dC_cl - D[..., None, :, :] @ dK, dw, outcome, own, tracks=cl.tracks)


def _merge_failed(outcome: BatchOutcome, failed, why: str) -> BatchOutcome:
    if failed is None:
        return outcome
    mask = np.asarray(failed).reshape(outcome.failed.shape + (-1,)).any(axis=-1) & ~np.asarray(outcome.failed)
    reasons = {tuple(int(i) for i in row): why for row in np.argwhere(mask)}
    return outcome.merge(BatchOutcome(mask, reasons))


def _lqg_loop(model, names, W, sensors, errors, rtol, values, fixed: bool) -> _Loop:
    options = dict(sensors=sensors, W=W, errors=errors, rtol=rtol)
    loop = _loop_of(model, "lqg", **options, **values) if errors == "raise" else \
        _quiet(_loop_of, model, "lqg", **options, **values)
    design = loop.controller
    S, n = loop.shape, model.n
    dA, dB1, dB2, dC, dD, own, dw = _batch(model, names, values, S, every=not fixed)
    dw = np.broadcast_to(dw, S + dw.shape)
    dC_m = _sensor_derivatives(model, sensors, dA, dC, tuple(names[i] for i in own), values, S)
    wide = lambda M: np.broadcast_to(M, S + M.shape[-2:])
    K, B2, L, C_m, V = design.K, wide(design.lqr.B), design.L, design.C_m, loop.V_noise
    params, _ = model.split_values(values)
    D = wide(model.output_matrices(**params)[1])
    Ke, Le = K[..., None, :, :], L[..., None, :, :]
    q, p = loop.B1.shape[-1], V.shape[-1]
    Nz = np.zeros(S + (q + p, q + p))
    Nz[..., :q, :q], Nz[..., q:, q:] = design.kalman.W, V
    B = np.concatenate([loop.B1, loop.B_noise], axis=-1)
    dK = np.zeros(dB2.shape[:-2] + K.shape[-2:])
    dL = np.zeros(dA.shape[:-2] + L.shape[-2:])
    outcome = loop.outcome
    if not fixed:
        A_cl = design.lqr.A - B2 @ K
        C_cl = loop.C[..., :n]  # the plant part of the z-loop's outputs: C - D K
        R = wide(design.lqr.R)
        dK, failed = _gain_derivative(A_cl, B2, D, C_cl, loop.output_weights, R, design.lqr.P, K,
                                      dA, dB2, dC, dD, dw, errors)
        outcome = _merge_failed(outcome, failed, "the regulator gain's sensitivity equation could not be solved")
        dL, failed = _filter_gain_derivative(design.kalman, L, C_m, loop.B1[..., :n, :], loop.V_noise,
                                             dA, dB1, dC_m, errors)
        outcome = _merge_failed(outcome, failed, "the filter gain's sensitivity equation could not be solved")
    dAz = np.zeros(dA.shape[:-2] + (2 * n, 2 * n))
    B2e = B2[..., None, :, :]
    dAz[..., :n, :n] = dA - dB2 @ Ke - B2e @ dK
    dAz[..., :n, n:] = dB2 @ Ke + B2e @ dK
    dAz[..., n:, n:] = dA - Le @ dC_m - dL @ C_m[..., None, :, :]
    dBz = np.zeros(dA.shape[:-2] + B.shape[-2:])
    dBz[..., :n, :q], dBz[..., n:, :q], dBz[..., n:, q:] = dB1, dB1, -dL
    De = D[..., None, :, :]
    dCz = np.concatenate([dC - dD @ Ke - De @ dK, dD @ Ke + De @ dK], axis=-1)
    return _Loop(loop.A, B, Nz, loop.C, loop.output_weights, dAz, dBz, dCz, dw, outcome, own)


def _sensor_derivatives(model: Model, sensors, dA: np.ndarray, dC: np.ndarray, rows: tuple, values: dict,
                        shape: tuple) -> np.ndarray:
    """dC_m of the sensors, shape (*S, P', p_m, n), by the names ``rows`` (the rows of dA, dC).

    A sensor's row is a combination of outputs (their rows move with the parameters), states (fixed
    rows) and body points: the point's row sum_c k_c A[v_c] (:func:`~.lqg.sensor_matrices`,
    k_c = sign or sign x lever arm) moves as sum_c (k_c dA[v_c] + dk_c A[v_c]), dk_c = sign by its arm.
    """
    from ..designs.lqg import _combinations

    P, n = dC.shape[-3], dC.shape[-1]
    params, _ = model.split_values(values)
    A = None

    def row(part):
        nonlocal A
        if part in model.outputs:
            return dC[..., model.output_index(part), :]
        if part in model.states:
            return np.zeros(shape + (P, n))
        if A is None:
            A = np.broadcast_to(model.state_space(**params)[0], shape + (n, n))
        d = np.zeros(shape + (P, n))
        for coordinate, sign, arm in model.body_points[part]:
            v = model.state_definitions.index(coordinate + "'")  # the coordinate's velocity state
            k = sign * (np.asarray(params[arm], dtype=float) if arm else 1.0)
            d = d + np.asarray(k)[..., None, None] * dA[..., v, :]
            dk = np.array([sign if name == arm else 0.0 for name in rows])
            d = d + dk[:, None] * A[..., None, v, :]
        return d

    return np.stack([sum((k[..., None, None] * row(part) for part, k in combo.items()), np.zeros(shape + (P, n)))
                     for combo in _combinations(model, sensors).values()], axis=-2)


def _filter_gain_derivative(kalman, L, C_m, B, V, dA, dB, dC_m, errors) -> tuple:
    """(dL, failed) of the Kalman gain: the derivative of the filter Riccati equation (module docstring).

    ``B`` is the process-noise input of the filter's model (intensity ``kalman.W``), ``dA``, ``dB``,
    ``dC_m`` the derivatives of that model (the Pade-augmented plant's on delayed roads).
    """
    Pf, Ae = kalman.P, kalman.A_est
    F = (dA - L[..., None, :, :] @ dC_m) @ Pf[..., None, :, :]
    G = dB @ (kalman.W @ _T(B))[..., None, :, :]
    dPf, failed = _lyap(Ae[..., None, :, :], F + _T(F) + G + _T(G), errors)
    Vinv = np.linalg.inv(V)[..., None, :, :]
    dL = (dPf @ _T(C_m)[..., None, :, :] + Pf[..., None, :, :] @ _T(dC_m)) @ Vinv
    return dL, failed


# ------------------------------------------------------------------------- controllers on the Pade plant


def _augment_derivatives(B1, dA, dB1, tracks: RoadTracks, order, dtau) -> tuple:
    """(dA_a, dB_a) of :func:`~.delay.pade_augment`'s plant, shapes (*S, P, N, N) and (*S, P, N, q).

    Its Pade blocks of column j are (A_1 / tau_j, B_1 / sqrt(tau_j), C_1 / sqrt(tau_j), D_1), so
    dA_p = -A_p dtau / tau, dB_p = -B_p dtau / (2 tau), dC_p = -C_p dtau / (2 tau); the coupling
    b_j C_p moves as db_j C_p + b_j dC_p, the feedthrough b_j D_p as db_j D_p.  ``dtau`` (*S, P, r)
    is zero for fixed delays (``tracks=``).  Without delayed columns it is (dA, dB1 E0).
    """
    from ..designs.pade import pade

    shape, P, n = dA.shape[:-3], dA.shape[-3], dA.shape[-1]
    delayed = tracks.delayed_columns()
    p = order if delayed else 0
    N = n + p * len(delayed)
    dAa = np.zeros(shape + (P, N, N))
    dBa = np.zeros(shape + (P, N, tracks.q))
    dAa[..., :n, :n] = dA
    delay = np.broadcast_to(tracks.delay, shape + (tracks.r,))
    for j, k in enumerate(tracks.track):
        if j not in delayed:
            dBa[..., :n, k] += dB1[..., :, j]
    for i, j in enumerate(delayed):
        k, s = tracks.track[j], slice(n + i * p, n + (i + 1) * p)
        Ap, Bp, Cp, Dp = (M[..., None, :, :] for M in pade(delay[..., j], p))
        rate = (dtau[..., j] / delay[..., j, None])[..., None, None]  # dtau / tau, (*S, P, 1, 1)
        b, db = B1[..., None, :, j:j + 1], dB1[..., :, j:j + 1]
        dAa[..., :n, s] = db @ Cp - b @ Cp * (rate / 2)
        dAa[..., s, s] = -Ap * rate
        dBa[..., :n, k] += (db @ Dp)[..., 0]
        dBa[..., s, k] = (-Bp * (rate / 2))[..., 0]
    return dAa, dBa


def _pad_columns(M: np.ndarray, N: int) -> np.ndarray:
    """[M, 0] with N columns in all (the augmented plant's outputs do not see the Pade states)."""
    return np.concatenate([M, np.zeros(M.shape[:-1] + (N - M.shape[-1],))], axis=-1)


def _pad_rows(M: np.ndarray, N: int) -> np.ndarray:
    """[M; 0] with N rows in all (the control does not drive the Pade states)."""
    return np.concatenate([M, np.zeros(M.shape[:-2] + (N - M.shape[-2], M.shape[-1]))], axis=-2)


def _augmented_plant(model, names, values, route, cl, tracks: RoadTracks) -> tuple:
    """The Pade-augmented synthesis plant's matrices and derivatives (every name's row).

    Returns (plant, d, dw, own, D): plant = (A, B1, B2, C, D) of the model, widened; d = (dA, dB1, dB2,
    dC, dD, dAa, dBa, dB2a, dCa) with the augmented ones of :func:`_augment_derivatives` and
    dB2_a = [dB2; 0], dC_a = [dC, 0] (Q_a = blkdiag(Q, 0), N_a = [N; 0]).
    """
    S = cl.shape
    dA, dB1, dB2, dC, dD, own, dw = _batch(model, names, values, S, every=True)
    dw = np.broadcast_to(dw, S + dw.shape)
    wide = lambda M: np.broadcast_to(M, S + M.shape[-2:])
    plant = tuple(wide(M) for M in cl.plant)
    dtau = _delay_derivatives(model, names, route, values, S, tracks.r)
    dAa, dBa = _augment_derivatives(plant[1], dA, dB1, tracks, cl.controller.order, dtau)
    N = dAa.shape[-1]
    return plant, (dA, dB1, dB2, dC, dD, dAa, dBa, _pad_rows(dB2, N), _pad_columns(dC, N)), dw, own


def _augmented_gain(gain, plant, d, dw, w, errors) -> tuple:
    """(K_a, dK_a, failed): the LQR gain of the augmented plant and its derivative (eq. 15 differentiated)."""
    A, B1, B2, C, D = plant
    dA, dB1, dB2, dC, dD, dAa, dBa, dB2a, dCa = d
    S = A.shape[:-2]
    K = np.broadcast_to(gain.G, S + gain.G.shape[-2:])
    N = K.shape[-1]
    B2a = _pad_rows(B2, N)
    wide = lambda M: np.broadcast_to(M, S + M.shape[-2:])
    dK, failed = _gain_derivative(wide(gain.A) - B2a @ K, B2a, D, _pad_columns(C, N) - D @ K, w, wide(gain.R),
                                  wide(gain.P), K, dAa, dB2a, dCa, dD, dw, errors)
    return K, dK, failed


def _preview_loop(model, names, W, errors, rtol, values, route) -> _Loop:
    """The preview loop (:func:`~.delay._preview_exact`) and its total derivatives.

    Its gain K_a = [K_x, K_xi] is the LQR of the Pade plant; the exact loop is
    [[A - B2 K_x, -B2 K_xi], [0, A_p]] with the plant's road columns B1 (delayed) and the Pade filter's
    input B_p (the undelayed front track, extra columns), outputs [C, 0] - D K_a.  So
    dA_e = dA_a - dB2_a K_a - B2_a dK_a without the Pade coupling's dA_a[:n, n:], dB_e = blkdiag(dB1, dB_p),
    dC_e = dC_a - dD K_a - D dK_a.
    """
    options = dict(errors=errors, rtol=rtol, order=route.get("order"), **_road(route))
    cl = _loop_of(model, "preview", **options, **values) if errors == "raise" else \
        _quiet(_loop_of, model, "preview", **options, **values)
    r = len(model.disturbances)
    tracks = RoadTracks(cl.tracks.track[:r], cl.tracks.delay[..., :r])
    plant, d, dw, own = _augmented_plant(model, names, values, route, cl, tracks)
    A, B1, B2, C, D = plant
    dA, dB1, dB2, dC, dD, dAa, dBa, dB2a, dCa = d
    K, dK, failed = _augmented_gain(cl.lqr, plant, d, dw, cl.output_weights, errors)
    outcome = _merge_failed(cl.outcome, failed, "the gain's sensitivity equation could not be solved")
    n, N = A.shape[-1], K.shape[-1]
    Ke, B2a = K[..., None, :, :], _pad_rows(B2, N)[..., None, :, :]
    dAe = dAa - dB2a @ Ke - B2a @ dK
    dAe[..., :n, n:] -= dAa[..., :n, n:]  # the plant sees the true delayed road, not its Pade model
    dBe = np.zeros(dAe.shape[:-1] + (cl.B1.shape[-1],))
    dBe[..., :n, :r], dBe[..., n:, r:] = dB1, dBa[..., n:, :]
    dCe = dCa - dD @ Ke - D[..., None, :, :] @ dK
    return _Loop(cl.A, cl.B1, None, cl.C, cl.output_weights, dAe, dBe, dCe, dw, outcome, own, tracks=cl.tracks)


def _lqg_delayed_loop(model, names, W, sensors, errors, rtol, values, route) -> _Loop:
    """The LQG loop on delayed roads (:func:`~.lqg._lqg`) and its total derivatives, in z = (x, x_hat).

    K_a and L are the LQR and Kalman gains of the Pade plant (A_a, B_a, B2_a, C_m,a = [C_m, 0]); the loop
    A_z = [[A, -B2 K_a], [L C_m, A_a - L C_m,a - B2_a K_a]], inputs [B1; 0] (the delayed road) and
    [0; L] (the sensor noise, undelayed), outputs [C, -D K_a].  Its derivative holds dK_a (the
    augmented Riccati sensitivity) and dL (the augmented filter's).
    """
    options = dict(sensors=sensors, W=W, errors=errors, rtol=rtol, order=route.get("order"), **_road(route))
    cl = _loop_of(model, "lqg", **options, **values) if errors == "raise" else \
        _quiet(_loop_of, model, "lqg", **options, **values)
    S, design = cl.shape, cl.controller
    plant, d, dw, own = _augmented_plant(model, names, values, route, cl, cl.tracks)
    A, B1, B2, C, D = plant
    dA, dB1, dB2, dC, dD, dAa, dBa, dB2a, dCa = d
    K, dK, failed = _augmented_gain(design.lqr, plant, d, dw, cl.output_weights, errors)
    outcome = _merge_failed(cl.outcome, failed, "the regulator gain's sensitivity equation could not be solved")
    kalman = design.kalman
    wide = lambda M: np.broadcast_to(M, S + M.shape[-2:])
    n, N = A.shape[-1], K.shape[-1]
    L, C_m, V = wide(kalman.L), design.C_m, cl.V_noise
    Cma, dC_m = _pad_columns(C_m, N), _sensor_derivatives(model, sensors, dA, dC, names, values, S)
    dCma = _pad_columns(dC_m, N)
    dL, failed = _filter_gain_derivative(kalman, L, Cma, wide(kalman.G), V, dAa, dBa, dCma, errors)
    outcome = _merge_failed(outcome, failed, "the filter gain's sensitivity equation could not be solved")
    B2a = _pad_rows(B2, N)
    Az = np.zeros(S + (n + N, n + N))
    Az[..., :n, :n], Az[..., :n, n:] = A, -B2 @ K
    Az[..., n:, :n], Az[..., n:, n:] = L @ C_m, wide(kalman.A) - L @ Cma - B2a @ K
    r, v = B1.shape[-1], L.shape[-1]
    B = np.zeros(S + (n + N, r + v))
    B[..., :n, :r], B[..., n:, r:] = B1, L
    Cz = np.concatenate([C, -D @ K], axis=-1)
    Ke, Le = K[..., None, :, :], L[..., None, :, :]
    dAz = np.zeros(dA.shape[:-3] + (dA.shape[-3], n + N, n + N))
    dAz[..., :n, :n] = dA
    dAz[..., :n, n:] = -dB2 @ Ke - B2[..., None, :, :] @ dK
    dAz[..., n:, :n] = dL @ C_m[..., None, :, :] + Le @ dC_m
    dAz[..., n:, n:] = (dAa - dL @ Cma[..., None, :, :] - Le @ dCma - dB2a @ Ke - B2a[..., None, :, :] @ dK)
    dB = np.zeros(dAz.shape[:-1] + (r + v,))
    dB[..., :n, :r], dB[..., n:, r:] = dB1, dL
    dCz = np.concatenate([dC, -dD @ Ke - D[..., None, :, :] @ dK], axis=-1)
    q = cl.tracks.q
    tracks = RoadTracks(cl.tracks.track + tuple(range(q, q + v)),
                        np.concatenate([cl.tracks.delay, np.zeros(S + (v,))], axis=-1))
    return _Loop(Az, B, None, Cz, cl.output_weights, dAz, dB, dCz, dw, outcome, own, tracks=tracks, noise=V)


def _loop(model, names, W, control, sensors, errors, rtol, values, fixed: bool, route=None) -> _Loop:
    """The loop of ``control`` with its derivatives; on the delayed route always the total ones (gains' included)."""
    route = route or {}
    fixed = fixed and not _delayed_route(route)  # a delayed loop's J is not stationary in a delay-blind gain
    if control == "passive":
        return _passive_loop(model, names, W, errors, values, route)
    if control in ("lqr", "shaped"):
        return _lqr_loop(model, names, W, errors, rtol, values, fixed, control, route)
    if control == "preview":
        return _preview_loop(model, names, W, errors, rtol, values, route)
    if _delayed_route(route):
        return _lqg_delayed_loop(model, names, W, sensors, errors, rtol, values, route)
    return _lqg_loop(model, names, W, sensors, errors, rtol, values, fixed)


# ------------------------------------------------------------------------------------------- measures


def _covariance_of(loop: _Loop, errors: str) -> tuple:
    """(S, outcome) of eq. (1), as the closed loops compute it (checked positive semidefinite)."""
    S, outcome = _covariance(loop.A, loop.B, IntensityMatrix(loop.Nz), errors)
    return S, loop.outcome.merge(_widen(outcome, loop.outcome.failed.shape))


def _forcing(loop: _Loop, S: np.ndarray) -> np.ndarray:
    """M_k = dA S + S dA^T + dB N B^T + B N dB^T, shape (*S, P, n, n)."""
    T = loop.dA @ S[..., None, :, :] + loop.dB @ (loop.Nz @ _T(loop.B))[..., None, :, :]
    return T + _T(T)


def _variances(A, B, C, dA, dB, dC, Nz, S, errors) -> tuple:
    """(v, dv, failed): v_i = c_i S c_i^T, shape (*S, p), and dv of shape (*S, P, p)."""
    CS = C @ S
    v = np.einsum("...ij,...ij->...i", CS, C)
    loop = _Loop(A, B, Nz, C, None, dA, dB, dC, None, None)
    M = _forcing(loop, S)
    dv = 2 * np.einsum("...kij,...ij->...ki", dC, CS)
    p, P = C.shape[-2], dA.shape[-3]
    if p <= P:  # one adjoint per output: A^T L_i + L_i A + c_i^T c_i = 0
        Lo, failed = _lyap(_T(A)[..., None, :, :], C[..., :, :, None] * C[..., :, None, :], errors)
        dv = dv + np.einsum("...kab,...iab->...ki", M, Lo)
    else:  # one forward solve per parameter: A dS + dS A^T + M = 0
        dS, failed = _lyap(A[..., None, :, :], M, errors)
        dv = dv + np.einsum("...ia,...kab,...ib->...ki", C, dS, C)
    return v, dv, failed


# ------------------------------------------------------------------------------------------- delayed roads


def _delay_derivatives(model: Model, names: tuple, route: dict, values: dict, shape: tuple, r: int) -> np.ndarray:
    """d tau_j / d names[k], shape (*S, P, r): tau_j = (x_max - x_j) / V from the road positions at ``speed``.

    x_j = +a or -b (``ROAD_POSITIONS``), so dx_j / d theta_k is +-1 for the
    lever arm it names; x_max is the foremost contact's (its own lever arm).
    Delays given as ``tracks=`` are numbers: they do not move (zero).
    """
    P = len(names)
    if route.get("speed") is None:
        return np.zeros(shape + (P, r))
    V = np.asarray(route["speed"], dtype=float)
    x, dx = [], []
    for pos in model.module.ROAD_POSITIONS:
        sign, arm = (-1.0, pos[1:]) if pos.startswith("-") else (1.0, pos)
        x.append(sign * np.asarray(values[arm], dtype=float))
        dx.append([sign if n == arm else 0.0 for n in names])
    x = np.stack(np.broadcast_arrays(*x), axis=-1)
    dx = np.array(dx).T  # (P, r)
    front = np.moveaxis(dx[:, np.argmax(x, axis=-1)], 0, -1)  # (*S', P): d x_max
    dtau = (front[..., :, None] - dx) / V[..., None, None]
    return np.broadcast_to(dtau, shape + (P, r))


def _block_diagonal(M: np.ndarray, r: int) -> np.ndarray:
    """blkdiag(M, ..., M), r copies, over the batch axes."""
    n = M.shape[-1]
    big = np.zeros(M.shape[:-2] + (r * n, r * n))
    for i in range(r):
        big[..., i * n:(i + 1) * n, i * n:(i + 1) * n] = M
    return big


def _delayed_covariance_derivative(A, B, dA, dB, tracks: RoadTracks, ddelay, Wm, outcome: BatchOutcome,
                                   errors: str) -> tuple:
    """(X, dX, outcome) of the covariance exact in the delays (:func:`~.delay.delayed_state_covariance`).

    X = sum_ij W_{k_i k_j} F_ij with F_ij = e^(A D_ij) Y_ij (D_ij >= 0) or
    Y_ij e^(A^T |D_ij|), D_ij = tau_j - tau_i and A Y_ij + Y_ij A^T + b_i b_j^T = 0.
    Columns with the same delay (and the same delay derivative) in every member
    share their D_ij, so they are summed first: group g has B_g = sum_{j in g} b_j e_{k_j}^T,
    and Y_gh solves A Y_gh + Y_gh A^T + B_g W B_h^T = 0 (a loop's undelayed inputs, its
    front road, a filter's input and the sensor noise, are one group).
    dY from the Lyapunov equation of the G copies of A (one per parameter):
    (I (x) A) dY + dY (I (x) A)^T + dA_G Y + Y dA_G^T + dB_s W B_s^T + B_s W dB_s^T = 0;
    d e^(M) along dM = dA |D| + A d|D| is the Frechet derivative, the
    upper-right block of expm([[M, dM], [0, M]]) (batched over members and
    parameters).  A failed or non-Hurwitz member is NaN (or raises, naming it).
    """
    from scipy.linalg import expm

    shape, N, r, P = A.shape[:-2], A.shape[-1], B.shape[-1], dA.shape[-3]
    finite = np.isfinite(A).all(axis=(-1, -2)) & np.isfinite(B).all(axis=(-1, -2)) & ~np.asarray(outcome.failed)
    growth = np.full(shape, np.inf)
    growth[finite] = np.linalg.eigvals(A[finite]).real.max(axis=-1)
    bad = growth >= 0
    if bad.any():
        reasons = {tuple(int(i) for i in idx): "the closed loop is not Hurwitz (an eigenvalue of A has real part "
                   f"{growth[tuple(idx)]:.3g} >= 0)" for idx in np.argwhere(bad & finite)}
        if errors == "raise" and reasons:
            first = next(iter(reasons.values()))
            raise ValueError(f"the closed loop is not Hurwitz{_at(bad & finite)} ({first})")
        outcome = outcome.merge(BatchOutcome(bad & finite, reasons))
        safe = lambda M, fill: np.where(bad.reshape(shape + (1,) * (M.ndim - len(shape))), fill, M)
        A = safe(A, -np.eye(N))
        B, dA, dB = safe(B, 0.0), safe(dA, 0.0), safe(dB, 0.0)
    delay = np.broadcast_to(tracks.delay, shape + (r,))
    Wm = np.broadcast_to(Wm, shape + Wm.shape[-2:])
    groups = []  # column indices of equal delay and delay derivative throughout
    for j in range(r):
        for g in groups:
            if (delay[..., j] == delay[..., g[0]]).all() and (ddelay[..., j] == ddelay[..., g[0]]).all():
                g.append(j)
                break
        else:
            groups.append([j])
    G, q = len(groups), Wm.shape[-1]
    E = np.zeros((r, G * q))  # column j of B into block g(j), track k_j
    for g, cols in enumerate(groups):
        for j in cols:
            E[j, g * q + tracks.track[j]] = 1.0
    Bs = (B @ E).reshape(shape + (N, G, q))
    Bs = np.moveaxis(Bs, -2, -3).reshape(shape + (G * N, q))  # [B_1; ...; B_G]
    dBs = np.moveaxis((dB @ E).reshape(shape + (P, N, G, q)), -2, -3).reshape(shape + (P, G * N, q))
    big = _block_diagonal(A, G)
    WB = Wm @ _T(Bs)
    Y, failed = _lyap(big, Bs @ WB, errors)
    M = _block_diagonal(dA, G) @ Y[..., None, :, :] + dBs @ WB[..., None, :, :]
    dY, failed_d = _lyap(big[..., None, :, :], M + _T(M), errors)
    Y = Y.reshape(shape + (G, N, G, N))
    dY = dY.reshape(shape + (P, G, N, G, N))
    first = [cols[0] for cols in groups]
    X, dX = np.zeros(shape + (N, N)), np.zeros(shape + (P, N, N))
    for i in range(G):
        X += Y[..., i, :, i, :]
        dX += dY[..., :, i, :, i, :]
        for j in range(i + 1, G):
            Yij, dYij = Y[..., i, :, j, :], dY[..., :, i, :, j, :]
            D = delay[..., first[j]] - delay[..., first[i]]
            dD = ddelay[..., first[j]] - ddelay[..., first[i]]
            if not (D != 0).any() and not (dD != 0).any():
                F, dF = Yij, dYij
            else:
                ahead = D >= 0
                size = np.abs(D)[..., None, None]
                dsize = np.where(ahead[..., None], dD, -dD)[..., None, None]
                Mx = A * size
                block = np.zeros(shape + (P, 2 * N, 2 * N))
                block[..., :N, :N] = block[..., N:, N:] = Mx[..., None, :, :]
                block[..., :N, N:] = dA * size[..., None, :, :] + A[..., None, :, :] * dsize
                Eb = expm(block)
                Ex, dE = Eb[..., 0, :N, :N], Eb[..., :N, N:]
                Ee = Ex[..., None, :, :]
                F = np.where(ahead[..., None, None], Ex @ Yij, Yij @ _T(Ex))
                dF = np.where(ahead[..., None, None, None], dE @ Yij[..., None, :, :] + Ee @ dYij,
                              dYij @ _T(Ee) + Yij[..., None, :, :] @ _T(dE))
            X += F + _T(F)
            dX += dF + _T(dF)
    for f, why in ((failed, "the delayed covariance's Lyapunov equation could not be solved"),
                   (failed_d, "its sensitivity equation could not be solved")):
        outcome = _merge_failed(outcome, f, why)
    return X, dX, outcome


def _delayed_measure(loop: _Loop, names: tuple, W, route: dict, model: Model, values: dict, errors: str,
                     rows=None, weighted=None) -> tuple:
    """(y, dy, outcome): the variances of the rows (all by default) of the delayed loop and their gradients.

    ``weighted`` (row, Aw, Bw, Cw) puts the weighting filter in series first:
    then y is a_w^2, shape (*S, 1).  dy has all P rows, shape (*S, P, p).
    """
    S = loop.A.shape[:-2]
    tracks = loop.tracks
    r = len(model.disturbances)  # the road's columns; further ones (a filter's input, sensor noise) are undelayed
    ddelay = _delay_derivatives(model, names, route, values, S, r)[..., _own(loop), :]
    if tracks.r > r:
        ddelay = np.concatenate([ddelay, np.zeros(ddelay.shape[:-1] + (tracks.r - r,))], axis=-1)
    A, B, C, dA, dB, dC = loop.A, loop.B, loop.C, loop.dA, loop.dB, loop.dC
    if weighted is not None:
        A, B, C, dA, dB = _weighted(loop, *weighted)
        dC = np.zeros(dA.shape[:-2] + C.shape[-2:])
    elif rows is not None:
        C, dC = C[..., rows, :], dC[..., rows, :]
    v = 0 if loop.noise is None else loop.noise.shape[-1]
    Wm = np.broadcast_to(_intensity(W, tracks.q - v, S), S + (tracks.q - v,) * 2)
    if v:
        Wm = np.block([[Wm, np.zeros(S + (tracks.q - v, v))], [np.zeros(S + (v, tracks.q - v)), loop.noise]])
    X, dX, outcome = _delayed_covariance_derivative(A, B, dA, dB, tracks, ddelay, Wm, loop.outcome, errors)
    CX = C @ X
    y = np.einsum("...ij,...ij->...i", CX, C)
    dy = 2 * np.einsum("...kij,...ij->...ki", dC, CX) + np.einsum("...ia,...kab,...ib->...ki", C, dX, C)
    return y, _all_rows(loop, dy), outcome


def _own(loop: _Loop):
    return slice(None) if loop.own is None else loop.own


def _all_rows(loop: _Loop, d: np.ndarray) -> np.ndarray:
    """d of the rows ``own`` (axis -2 of (*S, P', p)) with zero rows for the others, shape (*S, P, p)."""
    P = loop.dw.shape[-2]
    if d.shape[-2] == P:
        return d
    full = np.zeros(d.shape[:-2] + (P, d.shape[-1]))
    full[..., loop.own, :] = d
    return full


def _J(loop: _Loop, S: np.ndarray, errors: str) -> tuple:
    """(J, dJ, failed) of eq. (2) for the loop's covariance S; the adjoint solved unless the loop has it."""
    C, w = loop.C, loop.w
    CS = C @ S
    y = np.einsum("...ij,...ij->...i", CS, C)
    J = np.einsum("...i,...i->...", w, y)
    L, failed = (loop.adjoint, None) if loop.adjoint is not None else \
        _lyap(_T(loop.A), _T(C) @ (w[..., :, None] * C), errors)
    dJ = np.einsum("...ki,...i->...k", loop.dw, y)
    dJ[..., _own(loop)] += 2 * (_pair(loop.dC, w[..., :, None] * CS) + _pair(loop.dA, L @ S)
                              + _pair(loop.dB, L @ loop.B @ loop.Nz))
    return J, dJ, failed


def _finish(where: str, value, gradient, outcome: BatchOutcome, errors: str) -> Gradient:
    bad = np.asarray(outcome.failed)
    if bad.any():
        if errors == "raise":
            first = outcome.indices[0]
            raise ValueError(f"{where}: the design failed{_at(bad)} (first: {outcome.reasons.get(first, 'failed')})")
        value = np.where(bad.reshape(bad.shape + (1,) * (value.ndim - bad.ndim)), np.nan, value)
        gradient = np.where(bad.reshape(bad.shape + (1,) * (gradient.ndim - bad.ndim)), np.nan, gradient)
        _warn(where, outcome, stacklevel=4)
    return Gradient(value, gradient)


def _start(model, wrt, control, design, sensors, errors, W, where: str, route: dict) -> tuple:
    errors = _check_errors(errors)
    model = load_model(model)
    names = _wrt(model, wrt, where)
    control = _control(control, design, sensors, where)
    if W is None:
        raise TypeError(f"{where}: W (road-velocity intensity, m^2/s) is required: the measures scale with W; "
                        "e.g. road.iso_intensity('C', V)")
    if route.get("tracks") is not None and route.get("speed") is not None:
        raise TypeError(f"{where}: give tracks= or speed= (the delays from the model's road positions), not both")
    if route.get("order") is not None and not (control == "preview" or (control == "lqg" and _delayed_route(route))):
        # the design on delayed roads refuses it itself; without them the gradient would ignore it silently
        raise TypeError(f"{where}: order= is the Pade order of a synthesis that needs one ('preview', or 'lqg' on "
                        f"delayed roads); control={control!r} uses the exact delay and no Pade states")
    return model, names, control, errors


def _run(measure, model, names, W, control, sensors, errors, values, where, route) -> tuple:
    """The measure over the batch: in blocks (:func:`_blocks`) without delay, at once on the delayed route
    (whose tracks and speed may carry their own batch axes)."""
    if _delayed_route(route):
        return measure(W, sensors, errors, values)
    return _blocks(measure, model, names, W, control, sensors, errors, values, where)


def _shape_text(value) -> str:
    try:
        return str(np.shape(value))
    except ValueError:  # a ragged sequence
        return "(ragged)"


def _batch_shape(model: Model, values: dict, sensors, where: str) -> tuple:
    """The batch shape S the values (and the sensors' intensities) broadcast to, or an error naming them.

    A value that is ragged or does not broadcast is refused by the generated
    module, which names it (numpy's own message names only argument numbers).
    """
    try:
        S = np.broadcast_shapes(*(np.shape(v) for v in values.values()))
    except ValueError:
        model.cost(**values)  # raises naming the value
        raise
    if sensors is None:
        return S
    try:
        return np.broadcast_shapes(S, *(np.shape(v) for v in sensors.values()))
    except ValueError:
        got = ", ".join(f"sensors[{k!r}] {_shape_text(v)}" for k, v in sensors.items())
        raise ValueError(f"{where}: the sensor noise intensities must broadcast to the values' batch shape {S}; "
                         f"got {got}") from None


# One (block, P, n, n) array of a block stays below this; a few of them live at once.
_BLOCK_BYTES = 64 * 2**20


def _blocks(measure, model: Model, names: tuple, W, control: str, sensors, errors: str, values: dict,
            where: str) -> tuple:
    """(value, gradient, outcome) of ``measure`` over the batch, in blocks of members when it is large.

    The sensitivities hold P n x n matrices per member (1.5 GB for the full car
    with absorbers, 28 names, 10^4 members): a large batch is split into blocks
    of flat members, each computed with ``errors="nan"`` (its failures then
    reported with their indices in the whole batch).  The values are checked
    once before any block, so a bad value is refused by name as without blocks.
    """
    model.split_values(values)
    S = _batch_shape(model, values, sensors if control == "lqg" else None, where)
    size = int(np.prod(S, dtype=int))
    factor = 4 if control in ("lqg", "shaped") else 1  # the z-loop has 2n states, a shaped one n + 8
    block = max(1, _BLOCK_BYTES // (8 * factor * len(names) * max(model.n, 1) ** 2))
    if size <= block:
        return measure(W, sensors, errors, values)
    model.cost(**values)  # refuses a bad value by name, before any block
    q = len(model.disturbances)
    try:
        Wm = _intensity(W, q, S)
    except ValueError:
        if control != "lqg":
            raise
        S = np.broadcast_shapes(S, _intensity(W, q).shape[:-2])
        Wm = _intensity(W, q, S)
    size = int(np.prod(S, dtype=int))
    flat = lambda v: np.broadcast_to(np.asarray(v, dtype=float), S).reshape(-1)
    values = {k: flat(v) for k, v in values.items()}
    sensors = None if sensors is None else {k: flat(v) for k, v in sensors.items()}
    Wm = np.broadcast_to(Wm, S + (q, q)).reshape((-1, q, q))
    parts = []
    for start in range(0, size, block):
        part = slice(start, min(start + block, size))
        sub = {k: v[part] for k, v in values.items()}
        sen = None if sensors is None else {k: v[part] for k, v in sensors.items()}
        parts.append(_quiet(measure, IntensityMatrix(Wm[part]), sen, "nan", sub))
    value = np.concatenate([p[0] for p in parts]).reshape(S + parts[0][0].shape[1:])
    gradient = np.concatenate([p[1] for p in parts]).reshape(S + parts[0][1].shape[1:])
    failed = np.concatenate([np.asarray(p[2].failed) for p in parts])
    reasons = {}
    for start, p in zip(range(0, size, block), parts):
        for (i,), why in p[2].reasons.items():
            reasons[tuple(int(j) for j in np.unravel_index(start + i, S))] = why
    return value, gradient, BatchOutcome(failed.reshape(S), reasons)


def _sensitivity(name: str, d, P: int | None, rows: int, cols: int, finite: bool) -> np.ndarray:
    """A derivative of shape (*S, P, rows, cols), checked; P taken from the first one."""
    d = _array(name, d, 3, finite=finite)
    if d.shape[-2:] != (rows, cols) or (P is not None and d.shape[-3] != P):
        want = f"(..., {'P' if P is None else P}, {rows}, {cols})"
        raise ValueError(f"{name} must have shape {want} (one {rows} x {cols} derivative per parameter); "
                         f"got {d.shape}")
    return d


def h2_cost_gradient(A, B1, C, weights, dA, dB1, dC, W, *, errors: str = "raise") -> Gradient:
    """J = tr(diag(w) C S C^T) (:func:`~.h2.h2_cost`) and its gradient by eq. (2), from matrices.

    The matrix-level form of :func:`J_gradient` for any loop x' = A x + B1 d,
    y = C x with d white of intensity W (e.g. noise through an actuator column
    instead of the road): one covariance and one adjoint Lyapunov solve,

        dJ_k = 2 tr(diag(w) dC_k S C^T) + 2 tr(L dA_k S) + 2 tr(L dB1_k W B1^T),

    with A S + S A^T + B1 W B1^T = 0 and A^T L + L A + C^T diag(w) C = 0 (the
    weights are held fixed; differentiate by a weight with :func:`J_gradient`).

    Parameters
    ----------
    A, B1, C : array_like, shapes (*S, n, n), (*S, n, q), (*S, p, n)
        A stable loop (as :func:`~.h2.h2_cost` takes it).
    weights : array_like, shape (*S, p) or (p,)
        Nonnegative weight of each output.
    dA, dB1, dC : array_like, shapes (*S, P, n, n), (*S, P, n, q), (*S, P, p, n)
        Their derivatives by P parameters.
    W : float, array_like broadcasting to S, or IntensityMatrix
        Intensity of d (required: J scales with it).
    errors : {"raise", "nan"}
        A member whose A is not Hurwitz raises naming its index, or is NaN in
        both results with one warning.

    Returns
    -------
    Gradient
        ``value`` J of shape S, ``gradient`` of shape (*S, P).
    """
    where = "h2_cost_gradient"
    errors = _check_errors(errors)
    if W is None:
        raise TypeError(f"{where}: W (the noise intensity) is required: J scales with it")
    S, outcome = _covariance(A, B1, W, errors)
    n, q = S.shape[-1], np.shape(B1)[-1]
    finite = errors == "raise"  # with "nan", failed members may hold NaN
    C = _output_matrix("C", C, n, finite=finite)
    p = C.shape[-2]
    w = _weights(weights, p)
    dA = _sensitivity("dA", dA, None, n, n, finite)
    P = dA.shape[-3]
    dB1, dC = _sensitivity("dB1", dB1, P, n, q, finite), _sensitivity("dC", dC, P, p, n, finite)
    named, shape = _broadcast({"A": np.asarray(A, dtype=float), "B1": np.asarray(B1, dtype=float), "C": C,
                               "weights": w, "S": S, "dA": dA, "dB1": dB1, "dC": dC},
                              {"A": 2, "B1": 2, "C": 2, "weights": 1, "S": 2, "dA": 3, "dB1": 3, "dC": 3})
    Nz = _intensity(W, q, shape)
    loop = _Loop(named["A"], named["B1"], Nz, named["C"], named["weights"], named["dA"], named["dB1"],
                 named["dC"], np.zeros(shape + (P, p)), _widen(outcome, shape))
    J, dJ, failed = _J(loop, named["S"], errors)
    outcome = _merge_failed(loop.outcome, failed, "the adjoint Lyapunov equation could not be solved")
    return _finish(where, J, dJ, outcome, errors)


_COMMON_PARAMETERS = """
    control : {"passive", "lqr", "lqg", "shaped", "preview"}
        The design (:func:`~.design.design`'s vocabulary): u = 0, the LQR, the
        LQG of ``sensors`` (its filter designed for this W), the
        frequency-shaped LQR (``weighting``, ``output``) or the preview LQR
        (on delayed roads, with ``order``).
    design : str, optional
        Deprecated name of ``control`` (warns).
    sensors : mapping, optional
        For ``control="lqg"``: {output or state name: noise intensity}.
    speed : float or array_like, optional
        Speed [m/s]: the loop on the model's road contacts tied by the
        wheelbase delay (``design(..., speed=)``), exactly in the delay;
        the delays tau_j = (x_max - x_j) / V move with the lever arms a, b,
        whose derivatives include d tau / d a, d tau / d b.
    tracks : RoadTracks, optional
        The road tracks with given delays (fixed numbers: they do not move).
    order : int, optional
        The Pade order of the delay inside the synthesis of ``"preview"`` and
        of ``"lqg"`` on delayed roads (as :func:`~.design.design` takes it);
        the measures and their gradients use the exact delay.
    errors : {"raise", "nan"}
        A member that fails (not stable, no LQR solution) raises naming its
        index, or is NaN in both results with one warning.
    rtol : float
        Riccati residual accepted (LQR, LQG, shaped).
    **values
        Every parameter and weight of the model; they broadcast to S.
"""


def J_gradient(model, wrt=None, *, W, control: str | None = None, design: str | None = None,
               sensors: Mapping | None = None, speed=None, tracks: RoadTracks | None = None,
               order: int | None = None, weighting="Wk", output: str | None = None, errors: str = "raise",
               rtol: float = 1e-10, **values) -> Gradient:
    """J of eq. (12) under white road velocity and its gradient by ``wrt``, batched.

    J = tr(diag(w) C S C^T) with S of eq. (1) (:meth:`ClosedLoop.J` of
    ``design(model, control, ...)``), and dJ by eq. (2) of the module
    docstring: one adjoint Lyapunov solve for a passive design, none for LQR
    and shaped (the gain is stationary, its P is the adjoint), one for LQG
    (both gains stationary).  On delayed roads J is not stationary in a gain
    that ignores the delay, nor in one designed on the Pade model of it
    (preview, LQG): the total derivative (dK, dL included), forward through
    the delayed covariance (module docstring).

    Parameters
    ----------
    model : str, path or Model
    wrt : sequence of str, optional
        Parameters and weights to differentiate by (default all parameters, then
        all weights); a single name is one.
    W : float, array_like broadcasting to S, or IntensityMatrix
        Two-sided road-velocity intensity [m^2/s] (required); of the q tracks
        on delayed roads.
    weighting, output : for ``control="shaped"``
        The ISO 2631-1 weighting and the acceleration it weights, as
        :func:`~.design.design` takes them.
    {common}
    Returns
    -------
    Gradient
        ``value`` J of shape S, ``gradient`` of shape (*S, P).
    """
    where = "J_gradient"
    route = dict(tracks=tracks, speed=speed, order=order, weighting=weighting, output=output)
    model, names, control, errors = _start(model, wrt, control, design, sensors, errors, W, where, route)

    def measure(W, sensors, errors, values):
        loop = _loop(model, names, W, control, sensors, errors, rtol, values, fixed=True, route=route)
        if loop.Nz is None:
            y, dy, outcome = _delayed_measure(loop, names, W, route, model, values, errors)
            J = np.einsum("...i,...i->...", loop.w, y)
            return J, np.einsum("...ki,...i->...k", loop.dw, y) + np.einsum("...i,...ki->...k", loop.w, dy), outcome
        S, outcome = _covariance_of(loop, errors)
        J, dJ, failed = _J(loop, S, errors)
        return J, dJ, _merge_failed(outcome, failed, "the adjoint Lyapunov equation could not be solved")

    return _finish(where, *_run(measure, model, names, W, control, sensors, errors, values, where, route), errors)


J_gradient.__doc__ = J_gradient.__doc__.replace("{common}", _COMMON_PARAMETERS.strip("\n").lstrip() + "\n")


def variance_gradient(model, wrt=None, *, W, outputs=None, control: str | None = None, design: str | None = None,
                      sensors: Mapping | None = None, speed=None, tracks: RoadTracks | None = None,
                      order: int | None = None, weighting="Wk", output: str | None = None,
                      errors: str = "raise", rtol: float = 1e-10, **values) -> Gradient:
    """Variances of outputs (``ClosedLoop.rms(W=...)**2``) and their gradients by ``wrt``, batched.

    v_i = c_i S c_i^T with S of eq. (1) and dv_i = 2 dc_i S c_i^T + tr(L_i M)
    (module docstring): one Lyapunov solve per output or per parameter,
    whichever is fewer.  For LQR, shaped and LQG the gains move with the
    parameters (dK from the derivative of eq. 15, dL from that of the
    filter's): one more Lyapunov solve per parameter for each gain.  On
    delayed roads, dS forward through the delayed covariance.

    Parameters
    ----------
    outputs : sequence of str, optional
        Output names of the loop (a single name is one output); default all
        of the model's (a shaped loop's weighted output, ``"<output>_Wk"``,
        may be named too).

    The others are those of :func:`J_gradient`.

    Returns
    -------
    Gradient
        ``value`` of shape (*S, p) (p outputs, in the order given),
        ``gradient`` of shape (*S, P, p).
    """
    where = "variance_gradient"
    route = dict(tracks=tracks, speed=speed, order=order, weighting=weighting, output=output)
    model, names, control, errors = _start(model, wrt, control, design, sensors, errors, W, where, route)
    rows = list(_outputs(model, outputs, where, _shaped_output(model, control, weighting, output)))

    def measure(W, sensors, errors, values):
        loop = _loop(model, names, W, control, sensors, errors, rtol, values, fixed=False, route=route)
        if loop.Nz is None:
            return _delayed_measure(loop, names, W, route, model, values, errors, rows=rows)
        S, outcome = _covariance_of(loop, errors)
        v, dv, failed = _variances(loop.A, loop.B, loop.C[..., rows, :], loop.dA, loop.dB,
                                   loop.dC[..., rows, :], loop.Nz, S, errors)
        dv = _all_rows(loop, dv)
        return v, dv, _merge_failed(outcome, failed, "an output's sensitivity equation could not be solved")

    return _finish(where, *_run(measure, model, names, W, control, sensors, errors, values, where, route), errors)


def weighted_variance_gradient(model, wrt=None, *, W, output: str = "sprung_acceleration", weighting="Wk",
                               control: str | None = None, design: str | None = None,
                               sensors: Mapping | None = None, speed=None, tracks: RoadTracks | None = None,
                               order: int | None = None,
                               errors: str = "raise", rtol: float = 1e-10, **values) -> Gradient:
    """ISO 2631-1 weighted variance a_w^2 (``weighted_rms(...)**2``) and its gradient by ``wrt``.

    The loop with the filter (Aw, Bw, Cw) in series with ``output``
    (:func:`~.iso2631.weight_output`) has the block derivatives
    dA_a = [[dA, 0], [Bw dc, 0]], dB_a = [dB; 0], dc_w = 0 (the filter does not
    move), with the loop's total derivatives (gains' included); then as
    :func:`variance_gradient`.  d a_w = d(a_w^2) / (2 a_w).  For
    ``control="lqg"`` a_w^2 is under the road and the sensor noise; a
    ``"shaped"`` design weighs the same ``output`` with the same ``weighting``.

    Parameters
    ----------
    output : str
        An acceleration output (m/s^2; rad/s^2 with ``We``).
    weighting : str or Weighting
        ``"Wk"`` (default), ``"Wd"``, ``"Wf"``, ...

    The others are those of :func:`J_gradient`.

    Returns
    -------
    Gradient
        ``value`` a_w^2 of shape S, ``gradient`` of shape (*S, P).
    """
    from ..measures.iso2631 import _acceleration_row, get_weighting, weighting_filter

    where = "weighted_variance_gradient"
    route = dict(tracks=tracks, speed=speed, order=order, weighting=weighting, output=output)
    model, names, control, errors = _start(model, wrt, control, design, sensors, errors, W, where, route)
    wt = get_weighting(weighting)
    row = _acceleration_row(model, output, wt)
    Aw, Bw, Cw, _ = weighting_filter(wt)

    def measure(W, sensors, errors, values):
        loop = _loop(model, names, W, control, sensors, errors, rtol, values, fixed=False, route=route)
        if loop.Nz is None:
            v, dv, outcome = _delayed_measure(loop, names, W, route, model, values, errors,
                                              weighted=(row, Aw, Bw, Cw))
            return v[..., 0], dv[..., 0], outcome
        A, B, C, dA, dB = _weighted(loop, row, Aw, Bw, Cw)
        S, outcome = _covariance_of(_Loop(A, B, loop.Nz, C, None, None, None, None, None, loop.outcome), errors)
        v, dv, failed = _variances(A, B, C, dA, dB, np.zeros(dA.shape[:-2] + C.shape[-2:]), loop.Nz, S, errors)
        dv = _all_rows(loop, dv)
        outcome = _merge_failed(outcome, failed, "the weighted output's sensitivity equation could not be solved")
        return v[..., 0], dv[..., 0], outcome

    return _finish(where, *_run(measure, model, names, W, control, sensors, errors, values, where, route), errors)


def _weighted(loop: _Loop, row: int, Aw, Bw, Cw) -> tuple:
    """(A_a, B_a, c_w, dA_a, dB_a): the loop with the filter in series with output ``row`` (Dw = 0).

    A_a = [[A, 0], [Bw c, Aw]], B_a = [B; 0], c_w = [0, Cw] (:func:`~.iso2631.append_weighting`
    for a loop without feedthrough); the filter does not move, so dA_a = [[dA, 0], [Bw dc, 0]],
    dB_a = [dB; 0] and dc_w = 0.
    """
    n, nw = loop.A.shape[-1], Aw.shape[0]
    shape, P, q = loop.A.shape[:-2], loop.dA.shape[-3], loop.B.shape[-1]
    A = np.zeros(shape + (n + nw, n + nw))
    A[..., :n, :n], A[..., n:, :n], A[..., n:, n:] = loop.A, Bw @ loop.C[..., row:row + 1, :], Aw
    B = np.concatenate([loop.B, np.zeros(shape + (nw, q))], axis=-2)
    C = np.zeros(shape + (1, n + nw))
    C[..., 0, n:] = Cw[0]
    dA = np.zeros(shape + (P, n + nw, n + nw))
    dA[..., :n, :n], dA[..., n:, :n] = loop.dA, Bw @ loop.dC[..., row:row + 1, :]
    dB = np.concatenate([loop.dB, np.zeros(shape + (P, nw, q))], axis=-2)
    return A, B, C, dA, dB
