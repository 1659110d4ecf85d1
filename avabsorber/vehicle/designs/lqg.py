"""LQG: the LQR design of a model fed by a Kalman filter of chosen sensors.

The plant (paper eqs. 5-8) x' = A x + B1 d + B2 u, with the road velocity d
as process noise (two-sided intensity W, the road's), and sensors

    y_m = C_m x + D_m u + v,   E[v v^T] = V delta (diagonal: independent sensors),

where the rows of (C_m, D_m) are named outputs of the model (an
accelerometer measures C x + D u: the known D_m u is subtracted from the
innovation, so it neither helps nor hurts), named states (row e_j, D = 0),
or linear combinations of them, ``{"corner_acc": ({"heave_acceleration": 1.0,
"pitch_acceleration": -1.2, "roll_acceleration": 0.75}, 1e-6)}`` for a point
1.2 m ahead of the centre of mass and 0.75 m to its left: the accelerometer at
a point (x, y) of a rigid body measures z'' - x theta'' + y phi'' (the layouts'
convention: a positive pitch lowers the front, a positive roll raises the
left), so a sensor anywhere on a body needs no re-derivation; a named point of
the layout (``"s.fl"``, the model's ``body_points``) is such a sensor by name.
The road does not enter any output directly, so process and sensor noise are
uncorrelated (S = 0).  The controller is

    x_hat' = A x_hat + B2 u + L (y_m - C_m x_hat - D_m u),   u = -K x_hat,

with K the LQR gain of the model's cost (eqs. 12-16,
:func:`~avabsorber.vehicle.design.lqr_design`) and L the Kalman gain
(:func:`~avabsorber.numerics.kalman.lqe`, the dual Riccati equation
A P + P A^T - P C_m^T V^-1 C_m P + B1 W B1^T = 0).  In the coordinates
z = (x, e), e = x - x_hat, the closed loop is block triangular
(separation principle):

    z' = [[A - B2 K, B2 K], [0, A - L C_m]] z + [[B1], [B1]] d + [[0], [-L]] v,
    y  = [C - D K, D K] z            (every named output of the model, u included).

Its steady covariance solves A_z X + X A_z^T + B_d W B_d^T + B_v V B_v^T = 0,
and the cost J of eq. (12) is trace(diag(w) C_z X C_z^T); in closed form
(the second route of the tests) J = trace(P_c B1 W B1^T) + trace(P_f K^T R K)
with P_c, P_f the LQR and filter Riccati solutions.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np

from ...numerics._checks import _array, _at
from ...numerics.kalman import NotDetectableError, lqe
from ...numerics.outcome import BatchOutcome, _quiet_members
from ..loop.h2 import _widen
from ..loop.closed_loop import ClosedLoop, Controller
from ..models.model import Model, load_model
from ..models.plant import Plant
from ..roads.road import IntensityMatrix, _intensity
from ..roads.tracks import RoadTracks
from .pade import _augmented_names, _refuse_negligible_delay, pade_augment
from .state_feedback import _assemble

__all__ = ["NotDetectableError", "sensor_matrices"]


def sensor_matrices(model: Model, sensors, *, forces: tuple | None = None, **params) -> tuple:
    """(C_m, D_m) of the sensors, shapes (*S, p, n) and (*S, p, m).

    A sensor is a named output of the model (its row of C and D), a named
    state (the row e_j of the identity, D = 0), a named point of a rigid body
    (``"s.fl"``: the vertical acceleration there, d/dt of (z - x theta + y
    phi)' from the rows of A and B2 of the body's velocity states), or, in a
    mapping, a new name with ``(combination, intensity)``: the sum of
    coefficient x row over a mapping {output, state or point: coefficient}
    (coefficients may be arrays that broadcast with the batch).

    With ``forces=(B_f, D_f)``, the state-rate columns and output feedthrough
    of further force inputs (the nonlinear elements' forces), a third matrix
    D_f,m (*S, p, J) is returned: how those forces reach each sensor (an
    output's row of D_f, nothing for a state, a point's acceleration from the
    rows of B_f of the body's velocity states).
    """
    model = load_model(model)
    combos = _combinations(model, sensors)
    C, D = model.output_matrices(**params)
    shape = C.shape[:-2]
    plant = None

    def row(name):
        nonlocal plant
        if name in model.outputs:
            i = model.output_index(name)
            return C[..., i, :], D[..., i, :], Df[..., i, :]
        if name in model.states:
            return (np.broadcast_to(np.eye(model.n)[model.states.index(name)], shape + (model.n,)),
                    np.zeros(shape + (model.m,)), np.zeros(Df.shape[:-2] + Df.shape[-1:]))
        if plant is None:
            A, _, B2 = model.state_space(**params)
            plant = A, B2
        A, B2 = plant
        c, d, f = 0.0, 0.0, 0.0
        for coordinate, sign, arm in model.body_points[name]:
            v = model.state_definitions.index(coordinate + "'")  # the coordinate's velocity state
            k = np.asarray(sign * (np.asarray(params[arm], dtype=float) if arm else 1.0))[..., None]
            c, d, f = c + k * A[..., v, :], d + k * B2[..., v, :], f + k * Bf[..., v, :]
        return c, d, f

    Bf, Df = (np.zeros((model.n, 0)), np.zeros((len(model.outputs), 0))) if forces is None else forces
    rows = ([], [], [])
    for combination in combos.values():
        parts = (0.0, 0.0, 0.0)
        for name, k in combination.items():
            parts = tuple(acc + k[..., None] * r for acc, r in zip(parts, row(name)))
        for acc, part in zip(rows, parts):
            acc.append(part)
    wide = np.broadcast_shapes(*(np.shape(r)[:-1] for group in rows for r in group))
    stacked = tuple(np.stack([np.broadcast_to(r, wide + np.shape(r)[-1:]) for r in group], axis=-2)
                    for group in rows)
    return stacked if forces is not None else stacked[:2]


def _sensor_names(model: Model, sensors) -> tuple:
    return tuple(_combinations(model, sensors))


def _combinations(model: Model, sensors) -> dict:
    """{sensor name: {output or state: coefficient array}}: a named output or state is itself with 1."""
    names = tuple(sensors) if not isinstance(sensors, str) else None
    if not names or not all(isinstance(n, str) for n in names):
        raise TypeError(f"sensors must name at least one output or state of {model.name} "
                        f"(a mapping name -> noise intensity); got {sensors!r:.80}")
    if len(set(names)) != len(names):
        raise ValueError(f"sensors must name each output or state once; got {names}")
    known = model.outputs + model.states + tuple(model.body_points)
    out = {}
    for name in names:
        value = sensors[name] if isinstance(sensors, Mapping) else None
        if isinstance(value, tuple) and len(value) == 2 and isinstance(value[0], Mapping):
            if name in known:
                raise ValueError(f"sensors: the combination {name!r} is named like an output or state of "
                                 f"{model.name}; give it a name of its own")
            combination = value[0]
            if not combination:
                raise ValueError(f"sensors[{name!r}]: the combination must name at least one output or state")
        else:
            combination = {name: 1.0}
        rows = {}
        for part, k in combination.items():
            if not isinstance(part, str) or part not in known:
                points = f"; body points are {', '.join(model.body_points)}" if model.body_points else ""
                raise ValueError(f"sensors: {model.name} has no output, state or body point {part!r}; outputs are "
                                 f"{', '.join(model.outputs)}; states are {', '.join(model.states)}{points}")
            rows[part] = _array(f"sensors[{name!r}] coefficient of {part!r}", k, 0)
        out[name] = rows
    return out


def _noise_intensities(sensors: Mapping) -> np.ndarray:
    """V = diag(intensities), shape (*S_v, p, p); every intensity finite and positive."""
    values = []
    for name, value in sensors.items():
        if isinstance(value, tuple) and len(value) == 2 and isinstance(value[0], Mapping):
            value = value[1]  # (combination, intensity)
        v = _array(f"sensors[{name!r}] (sensor noise intensity)", value, 0)
        if not (v > 0).all():
            raise ValueError(f"sensors[{name!r}] (sensor noise intensity, two-sided, [unit^2 s]) must be "
                             f"positive: a noise-free sensor makes the filter singular; got {value!r}")
        values.append(v)
    try:
        shape = np.broadcast_shapes(*(v.shape for v in values))
    except ValueError:
        given = ", ".join(f"{n!r} {v.shape}" for n, v in zip(sensors, values))
        raise ValueError(f"sensors: the noise intensities do not broadcast to one batch shape: {given}") from None
    diag = np.stack([np.broadcast_to(v, shape) for v in values], axis=-1)
    return diag[..., :, None] * np.eye(diag.shape[-1])


def _state_labels(model: Model) -> tuple:
    if len(model.state_definitions) == model.n:
        return tuple(f"{s} ({d})" for s, d in zip(model.states, model.state_definitions))
    return model.states


def _refuse_blind_sensors(names: tuple, C_m: np.ndarray) -> None:
    """A sensor whose row of C is zero measures only the known u: no information, refused by name."""
    blind = ~(np.abs(C_m) > 0).any(axis=-1)  # (*S, p)
    for j, name in enumerate(names):
        if blind[..., j].any():
            raise ValueError(f"sensors: {name!r} sees no state (its row of C is zero{_at(blind[..., j])}: it "
                             "measures only the known control u) and carries no information for the filter")


def _lqg(p: Plant, sensors, W, tracks: RoadTracks, order, errors: str, rtol: float, speed) -> ClosedLoop:
    """The LQG loop of the plant; on delayed roads, of its Pade-augmented plant (the filter knows the delay).

    The synthesis model is the plant with, for each delayed column, p Pade
    states of its delay (:func:`~avabsorber.vehicle.delay.pade_augment`;
    none without delay): A_a, B_a (from the q tracks), B2_a = [B2; 0],
    C_m,a = [C_m, 0], Q_a = blkdiag(Q, 0), N_a = [N; 0].  K_a is its LQR gain
    and L its Kalman gain for the tracks' intensity W.  The loop itself is the
    true plant, driven by the exactly delayed road, with the estimator:

        x'     = A x - B2 K_a x_hat + B1 d(t - tau),
        x_hat' = L C_m x + (A_a - B2_a K_a - L C_m,a) x_hat + L v,

    in z = (x, x_hat), or z = (x, e), e = x - x_hat, without delay (the
    block-triangular form of the separation principle).
    """
    from ...numerics.riccati import lqr

    if not isinstance(sensors, Mapping):
        raise TypeError(f"sensors must be a mapping {{output or state name: noise intensity}}; "
                        f"got {type(sensors).__name__}")
    model = p.model
    names = _sensor_names(model, sensors)
    V = _noise_intensities(sensors)
    A, B1, B2, C, D = p.matrices
    C_m, D_m = sensor_matrices(model, sensors, **p.params)
    _refuse_blind_sensors(names, C_m)
    Q, N, R = p.cost("lqg")
    q, n = tracks.q, model.n
    Wm = _intensity(W, q)
    delayed = bool((tracks.delay > 0).any())
    if delayed:
        _refuse_negligible_delay(A, tracks, "design (lqg)")
        Aa, Ba = pade_augment(A, B1, tracks, order)
        labels = _augmented_names(model, tracks, order)
    else:
        Aa, Ba, labels = A, B1 @ tracks.combination(), _state_labels(model)
    na = Aa.shape[-1]
    shape = np.broadcast_shapes(Aa.shape[:-2], Q.shape[:-2], N.shape[:-2], R.shape[:-2], C_m.shape[:-2])
    pad_rows = lambda M: np.concatenate([np.broadcast_to(M, shape + M.shape[-2:]),
                                         np.zeros(shape + (na - n, M.shape[-1]))], axis=-2)
    pad_cols = lambda M: np.concatenate([np.broadcast_to(M, shape + M.shape[-2:]),
                                         np.zeros(shape + (M.shape[-2], na - n))], axis=-1)
    with _quiet_members():
        gain = lqr(Aa, pad_rows(B2), pad_cols(pad_rows(Q)), np.broadcast_to(R, shape + R.shape[-2:]), pad_rows(N),
                   rtol=rtol, errors=errors)
        kalman = lqe(Aa, Ba, pad_cols(C_m), IntensityMatrix(Wm), IntensityMatrix(V), rtol=rtol, errors=errors,
                     state_names=labels)
    shape = np.broadcast_shapes(gain.G.shape[:-2], kalman.L.shape[:-2], tracks.shape)
    wide = lambda M: np.ascontiguousarray(np.broadcast_to(M, shape + np.shape(M)[-2:]))
    K, L, Ae = wide(gain.G), wide(kalman.L), wide(kalman.A_est)
    A, B1, B2, C, D, Cm = (wide(M) for M in (A, B1, B2, C, D, C_m))
    Az = np.zeros(shape + (n + na, n + na))
    Az[..., :n, :n], Az[..., :n, n:] = A, -B2 @ K
    Az[..., n:, :n], Az[..., n:, n:] = L @ Cm, Ae - wide(pad_rows(B2)) @ K
    Bd = np.concatenate([B1, np.zeros(shape + (na, B1.shape[-1]))], axis=-2)
    Bv = np.concatenate([np.zeros(shape + (n, L.shape[-1])), L], axis=-2)
    Cz = np.concatenate([C, -D @ K], axis=-1)
    Gz = np.concatenate([np.zeros(K.shape[:-1] + (n,)), K], axis=-1)
    if delayed:
        states = tuple(model.states) + tuple(f"xhat_{s}" for s in model.states) + tuple(
            f"xhat_{s}" for s in labels[n:])
    else:  # z = (x, e) with e = x - x_hat: T = [[I, 0], [I, -I]] is its own inverse
        T = np.block([[np.eye(n), np.zeros((n, n))], [np.eye(n), -np.eye(n)]])
        Az, Bd, Bv, Cz, Gz = T @ Az @ T, T @ Bd, T @ Bv, Cz @ T, Gz @ T
        states = tuple(model.states) + tuple(f"e_{s}" for s in model.states)
    outcome = BatchOutcome.none(shape)
    for part in (gain.outcome, kalman.outcome):
        if part is not None:
            outcome = outcome.merge(_widen(part, shape))
    controller = Controller("lqg", lqr=gain, kalman=kalman, sensors=names, sensor_spec=dict(sensors), C_m=Cm,
                            D_m=wide(D_m),
                            order=order if delayed else None)
    return _assemble(p, Az, Bd, Cz, Gz, controller, outcome, errors, tracks, speed, state_names=states,
                     B_noise=Bv, V_noise=wide(kalman.V), noise_names=tuple(f"noise_{s}" for s in names))


