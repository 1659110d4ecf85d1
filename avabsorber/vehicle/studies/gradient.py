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

__all__ = ["DESIGNS", "Gradient", "J_gradient", "h2_cost_gradient", "variance_gradient", "weighted_variance_gradient"]

DESIGNS = ("passive", "lqr", "lqg")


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


def _design(design, sensors, where: str) -> str:
    if not (isinstance(design, str) and design in DESIGNS):
        raise ValueError(f'{where}: design must be one of {", ".join(map(repr, DESIGNS))}; got {design!r}')
    if design == "lqg" and not isinstance(sensors, Mapping):
        raise TypeError(f"{where}: design='lqg' needs sensors, a mapping {{output or state name: noise "
                        f"intensity}}; got {type(sensors).__name__}")
    if design != "lqg" and sensors is not None:
        raise TypeError(f"{where}: sensors are only used with design='lqg'; got design={design!r}")
    return design


def _outputs(model: Model, outputs, where: str) -> tuple:
    """Row indices of the named outputs (all by default)."""
    if outputs is None:
        return tuple(range(len(model.outputs)))
    names = _sequence(outputs, model.outputs, f"{where}: outputs must be a sequence of output names of "
                                              f"{model.name} ({', '.join(model.outputs)})")
    return tuple(model.output_index(n) for n in names)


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
    ``adjoint`` is L of eq. (2) when known without a solve (P of an LQR loop).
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


def _passive_loop(model, names, W, errors, values) -> _Loop:
    cl = _loop_of(model, "passive", errors=errors, **values)
    dA, dB1, _, dC, _, own, dw = _batch(model, names, values, cl.shape)
    Nz = _intensity(W, cl.B1.shape[-1], cl.shape)
    return _Loop(cl.A, cl.B1, Nz, cl.C, cl.output_weights, dA, dB1, dC, np.broadcast_to(dw, cl.shape + dw.shape),
                 cl.outcome, own)


def _lqr_loop(model, names, W, errors, rtol, values, fixed: bool) -> _Loop:
    cl = _loop_of(model, "lqr", errors=errors, rtol=rtol, **values) if errors == "raise" else \
        _quiet(_loop_of, model, "lqr", errors=errors, rtol=rtol, **values)
    S = cl.shape
    dA, dB1, dB2, dC, dD, own, dw = _batch(model, names, values, S, every=not fixed)
    dw = np.broadcast_to(dw, S + dw.shape)
    params, _ = model.split_values(values)
    D = np.broadcast_to(model.output_matrices(**params)[1], S + (len(model.outputs), model.m))
    K, B2, P = cl.G, np.broadcast_to(cl.lqr.B, S + cl.lqr.B.shape[-2:]), cl.lqr.P
    Nz = _intensity(W, cl.B1.shape[-1], S)
    Ke = K[..., None, :, :]
    dA_cl, dC_cl = dA - dB2 @ Ke, dC - dD @ Ke
    if fixed:
        return _Loop(cl.A, cl.B1, Nz, cl.C, cl.output_weights, dA_cl, dB1, dC_cl, dw, cl.outcome, own, adjoint=P)
    R = np.broadcast_to(cl.lqr.R, S + (model.m, model.m))
    dK, failed = _gain_derivative(cl.A, B2, D, cl.C, cl.output_weights, R, P, K, dA, dB2, dC, dD, dw, errors)
    outcome = _merge_failed(cl.outcome, failed, "the gain's sensitivity equation could not be solved")
    return _Loop(cl.A, cl.B1, Nz, cl.C, cl.output_weights, dA_cl - B2[..., None, :, :] @ dK, dB1,
                 dC_cl - D[..., None, :, :] @ dK, dw, outcome, own)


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
    rows = [model.output_index(s) if s in model.outputs else None for s in design.sensors]
    P = dC.shape[-3]
    dC_m = np.stack([dC[..., r, :] if r is not None else np.zeros(S + (P, n)) for r in rows], axis=-2)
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
        dL, failed = _filter_gain_derivative(loop, dA, dB1, dC_m, errors)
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


def _filter_gain_derivative(loop, dA, dB1, dC_m, errors) -> tuple:
    """(dL, failed) of the Kalman gain: the derivative of the filter Riccati equation (module docstring)."""
    design = loop.controller
    L, Pf, C_m = design.L, design.kalman.P, design.C_m
    Ae = design.kalman.A_est
    B1 = loop.B1[..., : loop.model.n, :]
    F = (dA - L[..., None, :, :] @ dC_m) @ Pf[..., None, :, :]
    G = dB1 @ (design.kalman.W @ _T(B1))[..., None, :, :]
    dPf, failed = _lyap(Ae[..., None, :, :], F + _T(F) + G + _T(G), errors)
    Vinv = np.linalg.inv(loop.V_noise)[..., None, :, :]
    dL = (dPf @ _T(C_m)[..., None, :, :] + Pf[..., None, :, :] @ _T(dC_m)) @ Vinv
    return dL, failed


def _loop(model, names, W, design, sensors, errors, rtol, values, fixed: bool) -> _Loop:
    if design == "passive":
        return _passive_loop(model, names, W, errors, values)
    if design == "lqr":
        return _lqr_loop(model, names, W, errors, rtol, values, fixed)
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


def _start(model, wrt, design, sensors, errors, W, where: str) -> tuple:
    errors = _check_errors(errors)
    model = load_model(model)
    names = _wrt(model, wrt, where)
    design = _design(design, sensors, where)
    if W is None:
        raise TypeError(f"{where}: W (road-velocity intensity, m^2/s) is required: the measures scale with W; "
                        "e.g. road.iso_intensity('C', V)")
    return model, names, design, errors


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


def _blocks(measure, model: Model, names: tuple, W, design: str, sensors, errors: str, values: dict,
            where: str) -> tuple:
    """(value, gradient, outcome) of ``measure`` over the batch, in blocks of members when it is large.

    The sensitivities hold P n x n matrices per member (1.5 GB for the full car
    with absorbers, 28 names, 10^4 members): a large batch is split into blocks
    of flat members, each computed with ``errors="nan"`` (its failures then
    reported with their indices in the whole batch).  The values are checked
    once before any block, so a bad value is refused by name as without blocks.
    """
    model.split_values(values)
    S = _batch_shape(model, values, sensors if design == "lqg" else None, where)
    size = int(np.prod(S, dtype=int))
    factor = 4 if design == "lqg" else 1  # the z-loop has 2n states
    block = max(1, _BLOCK_BYTES // (8 * factor * len(names) * max(model.n, 1) ** 2))
    if size <= block:
        return measure(W, sensors, errors, values)
    model.cost(**values)  # refuses a bad value by name, before any block
    q = len(model.disturbances)
    try:
        Wm = _intensity(W, q, S)
    except ValueError:
        if design != "lqg":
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


def J_gradient(model, wrt=None, *, W, design: str = "passive", sensors: Mapping | None = None,
               errors: str = "raise", rtol: float = 1e-10, **values) -> Gradient:
    """J of eq. (12) under white road velocity and its gradient by ``wrt``, batched.

    J = tr(diag(w) C S C^T) with S of eq. (1) (:meth:`ClosedLoop.J`;
    :meth:`LQGDesign.J` for ``design="lqg"``), and dJ by eq. (2) of the module
    docstring: one adjoint Lyapunov solve for a passive design, none for LQR
    (the gain is stationary, its P is the adjoint), one for LQG (both gains
    stationary).

    Parameters
    ----------
    model : str, path or Model
    wrt : sequence of str, optional
        Parameters and weights to differentiate by (default all parameters, then
        all weights); a single name is one.
    W : float, array_like broadcasting to S, or IntensityMatrix
        Two-sided road-velocity intensity [m^2/s] (required).
    design : {"passive", "lqr", "lqg"}
        :func:`~.design.passive_design`, :func:`~.design.lqr_design` or
        :func:`~.lqg.lqg_design` (its filter designed for this W).
    sensors : mapping, optional
        For ``design="lqg"``: {output or state name: noise intensity}.
    errors : {"raise", "nan"}
        A member that fails (not stable, no LQR solution) raises naming its
        index, or is NaN in both results with one warning.
    rtol : float
        Riccati residual accepted (LQR, LQG).
    **values
        Every parameter and weight of the model; they broadcast to S.

    Returns
    -------
    Gradient
        ``value`` J of shape S, ``gradient`` of shape (*S, P).
    """
    where = "J_gradient"
    model, names, design, errors = _start(model, wrt, design, sensors, errors, W, where)

    def measure(W, sensors, errors, values):
        loop = _loop(model, names, W, design, sensors, errors, rtol, values, fixed=True)
        S, outcome = _covariance_of(loop, errors)
        J, dJ, failed = _J(loop, S, errors)
        return J, dJ, _merge_failed(outcome, failed, "the adjoint Lyapunov equation could not be solved")

    return _finish(where, *_blocks(measure, model, names, W, design, sensors, errors, values, where), errors)


def variance_gradient(model, wrt=None, *, W, outputs=None, design: str = "passive",
                      sensors: Mapping | None = None, errors: str = "raise", rtol: float = 1e-10,
                      **values) -> Gradient:
    """Variances of outputs (``ClosedLoop.rms(W=...)**2``) and their gradients by ``wrt``, batched.

    v_i = c_i S c_i^T with S of eq. (1) and dv_i = 2 dc_i S c_i^T + tr(L_i M)
    (module docstring): one Lyapunov solve per output or per parameter,
    whichever is fewer.  For LQR and LQG the gains move with the parameters
    (dK from the derivative of eq. 15, dL from that of the filter's): one more
    Lyapunov solve per parameter for each gain.

    Parameters
    ----------
    outputs : sequence of str, optional
        Output names (a single name is one output); default all of the model's.

    The others are those of :func:`J_gradient`.

    Returns
    -------
    Gradient
        ``value`` of shape (*S, p) (p outputs, in the order given),
        ``gradient`` of shape (*S, P, p).
    """
    where = "variance_gradient"
    model, names, design, errors = _start(model, wrt, design, sensors, errors, W, where)
    rows = list(_outputs(model, outputs, where))

    def measure(W, sensors, errors, values):
        loop = _loop(model, names, W, design, sensors, errors, rtol, values, fixed=False)
        S, outcome = _covariance_of(loop, errors)
        v, dv, failed = _variances(loop.A, loop.B, loop.C[..., rows, :], loop.dA, loop.dB,
                                   loop.dC[..., rows, :], loop.Nz, S, errors)
        dv = _all_rows(loop, dv)
        return v, dv, _merge_failed(outcome, failed, "an output's sensitivity equation could not be solved")

    return _finish(where, *_blocks(measure, model, names, W, design, sensors, errors, values, where), errors)


def weighted_variance_gradient(model, wrt=None, *, W, output: str = "sprung_acceleration", weighting="Wk",
                               design: str = "passive", sensors: Mapping | None = None, errors: str = "raise",
                               rtol: float = 1e-10, **values) -> Gradient:
    """ISO 2631-1 weighted variance a_w^2 (``weighted_rms(...)**2``) and its gradient by ``wrt``.

    The loop with the filter (Aw, Bw, Cw) in series with ``output``
    (:func:`~.iso2631.weight_output`) has the block derivatives
    dA_a = [[dA, 0], [Bw dc, 0]], dB_a = [dB; 0], dc_w = 0 (the filter does not
    move), with the loop's total derivatives (gains' included); then as
    :func:`variance_gradient`.  d a_w = d(a_w^2) / (2 a_w).  For
    ``design="lqg"`` a_w^2 is under the road and the sensor noise.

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
    model, names, design, errors = _start(model, wrt, design, sensors, errors, W, where)
    wt = get_weighting(weighting)
    row = _acceleration_row(model, output, wt)
    Aw, Bw, Cw, _ = weighting_filter(wt)

    def measure(W, sensors, errors, values):
        loop = _loop(model, names, W, design, sensors, errors, rtol, values, fixed=False)
        A, B, C, dA, dB = _weighted(loop, row, Aw, Bw, Cw)
        S, outcome = _covariance_of(_Loop(A, B, loop.Nz, C, None, None, None, None, None, loop.outcome), errors)
        v, dv, failed = _variances(A, B, C, dA, dB, np.zeros(dA.shape[:-2] + C.shape[-2:]), loop.Nz, S, errors)
        dv = _all_rows(loop, dv)
        outcome = _merge_failed(outcome, failed, "the weighted output's sensitivity equation could not be solved")
        return v[..., 0], dv[..., 0], outcome

    return _finish(where, *_blocks(measure, model, names, W, design, sensors, errors, values, where), errors)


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
