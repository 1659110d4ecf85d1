"""The derivative of every design's closed loop with respect to the model's parameters.

For each control (passive, LQR, LQG, frequency-shaped, preview; on one road or
on delayed roads) a ``_Loop``: the loop's matrices and their derivatives
dA, dB, dC along a parameter axis, the gains' derivatives (the Riccati
sensitivities of the LQR and of the Kalman filter, on the Pade-augmented plant
where the synthesis uses one) folded in.  The measures of
:mod:`.gradient` read them; the derivation is in that module's docstring.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...numerics.lyapunov import solve_lyapunov
from ...numerics.outcome import BatchOutcome, _quiet_members
from ..designs.design import design as _loop_of
from ..models.model import Model
from ..roads.road import _intensity
from ..roads.tracks import RoadTracks, _trivial

__all__: list = []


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


def _law_loop(model, names, W, control, errors, values, route) -> _Loop:
    """A skyhook, groundhook or hybrid loop: A - B2 G, C - D G with the law's gain G(p) and its derivative.

    The law's gain is not optimal for any cost, so nothing is stationary: the total derivatives
    dA - dB2 G - B2 dG and dC - dD G - D dG (dG of ``semi_active._law_gain_derivative``).
    """
    from ..designs.semi_active import _law_gain_derivative

    law = route.get("law", {})
    cl = _loop_of(model, control, errors=errors, **_road(route), **law, **values)
    S = cl.shape
    dA, dB1, dB2, dC, dD, own, dw = _batch(model, names, values, S)
    params, _ = model.split_values(values)
    wanted = tuple(names[i] for i in own)
    dG = _law_gain_derivative(model, control, law, cl.controller.semi_active, params, wanted, S)
    A, B1, B2 = model.state_space(**params)
    D = model.output_matrices(**params)[1]
    B2e, De, Ge = (np.broadcast_to(M, S + M.shape[-2:])[..., None, :, :] for M in (B2, D, cl.G))
    return _Loop(cl.A, cl.B1, _intensity_of(W, cl, S), cl.C, cl.output_weights, dA - dB2 @ Ge - B2e @ dG, dB1,
                 dC - dD @ Ge - De @ dG, np.broadcast_to(dw, S + dw.shape), cl.outcome, own, tracks=cl.tracks)


def _shaped_derivatives(cl, dA, dB1, dB2, dC, dD, dw, D) -> tuple:
    """The derivatives of the plant with the weighting filter in series (the filter does not move).

    With A_a = [[A, 0], [Bw c, Aw]], B1_a = [B1; 0], B2_a = [B2; Bw d],
    C_z = [[C, 0], [Dw c, Cw]], D_z = [D; Dw d] (``iso2631._shaped``):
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
    options = dict(errors=errors, rtol=rtol, **_road(route), **route.get("law", {}))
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
    dC, dD, dAa, dBa, dB2a, dCa) with the augmented ones of ``_augment_derivatives`` and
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
    """The preview loop (``delay._preview_exact``) and its total derivatives.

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
    """The LQG loop on delayed roads (``lqg._lqg``) and its total derivatives, in z = (x, x_hat).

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
    if control in ("skyhook", "groundhook", "hybrid"):
        return _law_loop(model, names, W, control, errors, values, route)
    if control in ("lqr", "shaped", "clipped_optimal"):
        return _lqr_loop(model, names, W, errors, rtol, values, fixed, control, route)
    if control == "preview":
        return _preview_loop(model, names, W, errors, rtol, values, route)
    if _delayed_route(route):
        return _lqg_delayed_loop(model, names, W, sensors, errors, rtol, values, route)
    return _lqg_loop(model, names, W, sensors, errors, rtol, values, fixed)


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
