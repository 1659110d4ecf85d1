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

Preview and LQG on delayed roads (``delay._preview``, ``lqg._lqg``).  Their gains are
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
from typing import NamedTuple

import numpy as np

from ...numerics._checks import _array, _at, _broadcast, _output_matrix
from ...numerics.outcome import BatchOutcome, _check_errors, _warn
from ..loop.h2 import _covariance, _weights, _widen
from ..models.model import Model, load_model
from ..roads.road import IntensityMatrix, _intensity
from ..loop.closed_loop import CONTROLS, _deprecated
from ..designs.semi_active import _law_arguments
from ..roads.tracks import RoadTracks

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


from .delayed_derivative import _delayed_measure
from .loop_derivatives import _Loop, _T, _all_rows, _delayed_route, _loop, _lyap, _merge_failed, _own, _pair, _quiet, _weighted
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


def _start(model, wrt, control, design, sensors, errors, W, where: str, route: dict, values: dict) -> tuple:
    errors = _check_errors(errors)
    model = load_model(model)
    names = _wrt(model, wrt, where)
    control = _control(control, design, sensors, where)
    route["law"] = _law_arguments(control, values)  # a semi-active law's keywords leave the model's values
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
    control : one of CONTROLS
        The design (:func:`~.design.design`'s vocabulary): u = 0, the LQR, the
        LQG of ``sensors`` (its filter designed for this W), the
        frequency-shaped LQR (``weighting``, ``output``), the preview LQR
        (on delayed roads, with ``order``) or a semi-active law (its
        keywords ``c_sky``, ``actuator``, ... among the values, as
        :func:`~.design.design` takes them).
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
    model, names, control, errors = _start(model, wrt, control, design, sensors, errors, W, where, route, values)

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
    model, names, control, errors = _start(model, wrt, control, design, sensors, errors, W, where, route, values)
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
    model, names, control, errors = _start(model, wrt, control, design, sensors, errors, W, where, route, values)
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


