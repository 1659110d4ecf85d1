"""LQG: the LQR design of a model fed by a Kalman filter of chosen sensors.

The plant (paper eqs. 5-8) x' = A x + B1 d + B2 u, with the road velocity d
as process noise (two-sided intensity W, the road's), and sensors

    y_m = C_m x + D_m u + v,   E[v v^T] = V delta (diagonal: independent sensors),

where the rows of (C_m, D_m) are named outputs of the model (an
accelerometer measures C x + D u: the known D_m u is subtracted from the
innovation, so it neither helps nor hurts) or named states (row e_j, D = 0).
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

import warnings
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from ..numerics._checks import _array, _at, _flag, _real_option
from ..numerics.kalman import KalmanResult, NotDetectableError, lqe
from ..numerics.lyapunov import state_covariance
from ..numerics.outcome import BatchMemberWarning, BatchOutcome, _check_errors, _warn
from ..numerics.riccati import LQRResult
from .design import ClosedLoop, lqr_design
from .h2 import _widen
from .model import Model, load_model
from .road import IntensityMatrix, _intensity

__all__ = ["LQGDesign", "NotDetectableError", "lqg_design", "sensor_matrices"]


def sensor_matrices(model: Model, sensors, **params) -> tuple:
    """(C_m, D_m) of the named sensors, shapes (*S, p, n) and (*S, p, m).

    A sensor is a named output of the model (its row of C and D) or a named
    state (the row e_j of the identity, D = 0).
    """
    model = load_model(model)
    names = _sensor_names(model, sensors)
    C, D = model.output_matrices(**params)
    shape = C.shape[:-2]
    rows_C, rows_D = [], []
    for name in names:
        if name in model.outputs:
            i = model.output_index(name)
            rows_C.append(C[..., i, :])
            rows_D.append(D[..., i, :])
        else:
            rows_C.append(np.broadcast_to(np.eye(model.n)[model.states.index(name)], shape + (model.n,)))
            rows_D.append(np.zeros(shape + (model.m,)))
    return np.stack(rows_C, axis=-2), np.stack(rows_D, axis=-2)


def _sensor_names(model: Model, sensors) -> tuple:
    names = tuple(sensors) if not isinstance(sensors, str) else None
    if not names or not all(isinstance(n, str) for n in names):
        raise TypeError(f"sensors must name at least one output or state of {model.name} "
                        f"(a mapping name -> noise intensity); got {sensors!r}")
    known = model.outputs + model.states
    for name in names:
        if name not in known:
            raise ValueError(f"sensors: {model.name} has no output or state {name!r}; outputs are "
                             f"{', '.join(model.outputs)}; states are {', '.join(model.states)}")
    if len(set(names)) != len(names):
        raise ValueError(f"sensors must name each output or state once; got {names}")
    return names


def _noise_intensities(sensors: Mapping) -> np.ndarray:
    """V = diag(intensities), shape (*S_v, p, p); every intensity finite and positive."""
    values = []
    for name, value in sensors.items():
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


@dataclass(frozen=True)
class LQGDesign:
    """An LQG design of a model: the LQR gain on a Kalman estimate of the state from sensors.

    Attributes
    ----------
    model : Model
    sensors : tuple of str
        The measured outputs (or states), in the order of the rows of C_m.
    closed_loop : ClosedLoop
        The 2n-state loop in z = (x, e) driven by the road only (B1 of
        shape (*S, 2n, q)); its outputs are the model's.  Its ``rms``/``J``
        leave the sensor noise out: use :meth:`rms` and :meth:`J` here.
    B_noise : ndarray, shape (*S, 2n, p)
        How the sensor noise enters the closed loop, [[0], [-L]].
    V : ndarray, shape (*S, p, p)
        Sensor-noise intensity (diagonal) [unit^2 s].
    W : ndarray, shape (*S, q, q)
        The road intensity the filter was designed for [m^2/s].
    C_m, D_m : ndarray, shapes (*S, p, n), (*S, p, m)
        The sensors' rows.
    lqr : LQRResult
    kalman : KalmanResult
    outcome : BatchOutcome
        The members that failed (LQR or filter), NaN in every matrix.
    errors : {"raise", "nan"}
        The default for :meth:`state_covariance`, :meth:`rms`, :meth:`J`.
    """

    model: Model
    sensors: tuple
    closed_loop: ClosedLoop
    B_noise: np.ndarray
    V: np.ndarray
    W: np.ndarray
    C_m: np.ndarray
    D_m: np.ndarray
    lqr: LQRResult
    kalman: KalmanResult
    outcome: BatchOutcome
    errors: str = "raise"

    @property
    def shape(self) -> tuple:
        return self.closed_loop.shape

    @property
    def outputs(self) -> tuple:
        return self.model.outputs

    @property
    def K(self) -> np.ndarray:
        """The LQR gain, u = -K x_hat, shape (*S, m, n)."""
        return self.lqr.G

    @property
    def L(self) -> np.ndarray:
        """The Kalman gain, shape (*S, n, p)."""
        return self.kalman.L

    def controller(self) -> tuple:
        """(A_k, B_k, C_k, D_k) of the controller from y_m to u, state x_hat.

        x_hat' = (A - B2 K - L (C_m - D_m K)) x_hat + L y_m,   u = -K x_hat:
        the known D_m u is taken out of the measurement.
        """
        A, B2, K, L = self.lqr.A, self.lqr.B, self.K, self.L
        Ak = A - B2 @ K - L @ (self.C_m - self.D_m @ K)
        return Ak, L, -K, np.zeros(K.shape[:-1] + (L.shape[-1],))

    def _errors(self, errors, where: str) -> str:
        errors = self.errors if errors is None else _check_errors(errors)
        if errors == "raise" and not self.outcome.ok:
            first = self.outcome.indices[0]
            raise ValueError(f"{where}: the design failed{_at(self.outcome.failed)} "
                             f"(first: {self.outcome.reasons.get(first, 'failed')}); pass errors='nan' for NaN there")
        return errors

    def _covariance(self, W, errors: str) -> tuple:
        q = self.closed_loop.B1.shape[-1]
        Wm = self.W if W is None else np.broadcast_to(_intensity(W, q, self.shape), self.W.shape)
        B = np.concatenate([self.closed_loop.B1, self.B_noise], axis=-1)
        p = self.V.shape[-1]
        noise = np.zeros(self.shape + (q + p, q + p))
        noise[..., :q, :q], noise[..., q:, q:] = Wm, self.V
        ok = ~np.asarray(self.outcome.failed)
        X = np.full(self.shape + B.shape[-2:-1] * 2, np.nan)
        outcome = self.outcome
        if ok.any():
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", BatchMemberWarning)
                X[ok], sub = state_covariance(self.closed_loop.A[ok], B[ok], IntensityMatrix(noise[ok]), errors="nan",
                                              return_outcome=True)
            if not sub.ok:
                failed = np.zeros(self.shape, dtype=bool)
                failed[ok] = sub.failed
                reasons = {tuple(int(i) for i in idx): "the closed loop is not stable (its covariance failed)"
                           for idx in np.argwhere(failed)}
                outcome = outcome.merge(BatchOutcome(failed, reasons))
                if errors == "raise":
                    raise ValueError(f"the LQG closed loop has no steady state{_at(failed)}")
        return X, outcome

    def state_covariance(self, W=None, *, errors: str | None = None, return_outcome: bool = False):
        """Covariance of z = (x, e) under the road and the sensor noise, shape (*S, 2n, 2n).

        Solves A_z X + X A_z^T + B_d W B_d^T + B_v V B_v^T = 0.  ``W`` is the
        road intensity (the vehicle layer's rule: a scalar per member or
        ``road.intensity_matrix``); by default the one the filter was designed for.
        """
        return_outcome = _flag("return_outcome", return_outcome)
        errors = self._errors(errors, "LQGDesign.state_covariance")
        X, outcome = self._covariance(W, errors)
        return self._finish("LQGDesign.state_covariance", X, outcome, errors, return_outcome)

    def rms(self, W=None, *, errors: str | None = None, return_outcome: bool = False):
        """r.m.s. of every named output under the road (W) and the sensor noise, {name: shape S}."""
        return_outcome = _flag("return_outcome", return_outcome)
        errors = self._errors(errors, "LQGDesign.rms")
        X, outcome = self._covariance(W, errors)
        C = self.closed_loop.C
        var = np.einsum("...pi,...ij,...pj->...p", C, X, C)
        values = np.sqrt(np.maximum(var, 0.0))
        out = {name: values[..., i] for i, name in enumerate(self.outputs)}
        return self._finish("LQGDesign.rms", out, outcome, errors, return_outcome)

    def J(self, W=None, *, errors: str | None = None, return_outcome: bool = False):
        """J of eq. (12), trace(diag(w) C_z X C_z^T), under the road (W) and the sensor noise, shape S."""
        return_outcome = _flag("return_outcome", return_outcome)
        errors = self._errors(errors, "LQGDesign.J")
        X, outcome = self._covariance(W, errors)
        C = self.closed_loop.C
        J = np.einsum("...p,...pi,...ij,...pj->...", self.closed_loop.output_weights, C, X, C)
        return self._finish("LQGDesign.J", J, outcome, errors, return_outcome)

    @staticmethod
    def _finish(where: str, value, outcome: BatchOutcome, errors: str, return_outcome: bool):
        if errors == "nan":
            _warn(where, outcome, stacklevel=4)
        return (value, outcome) if return_outcome else value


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


def lqg_design(model, sensors: Mapping, W, *, errors: str = "raise", rtol: float = 1e-10, **values) -> LQGDesign:
    """LQG design: the model's LQR gain (eqs. 12-16) on a Kalman filter of ``sensors``.

    Parameters
    ----------
    model : str, path or Model
        A model with at least one actuator.
    sensors : mapping {name: intensity}
        The measured outputs (e.g. ``"sprung_acceleration"``,
        ``"suspension_stroke"``, ``"absorber_stroke"``) or states (``"x2"``),
        each with the two-sided intensity of its white noise [unit^2 s]
        (finite, positive; a number or an array broadcasting to the batch).
        Noises of different sensors are independent.
    W : float, array_like or IntensityMatrix
        Two-sided intensity of the road velocity [m^2/s] (the process noise
        of the filter, and the default road of :meth:`LQGDesign.rms`), e.g.
        :func:`avabsorber.vehicle.road.iso_intensity`; the vehicle layer's
        rule (a plain array is a scalar per member).
    errors : {"raise", "nan"}
        ``"raise"``: a member whose LQR or filter fails raises, naming its
        batch index (a plant not detectable from the sensors names the mode
        it cannot see: its eigenvalue and the states it lives in);
        ``"nan"``: NaN for it, ``outcome`` says why, one warning.
    rtol : float
        Accepted relative residual of both Riccati equations.
    **values
        Every parameter and weight of the model; they broadcast to S.

    Returns
    -------
    LQGDesign
    """
    errors = _check_errors(errors)
    rtol = _real_option("rtol", rtol)
    model = load_model(model)
    if model.m == 0:
        raise ValueError(f"{model.name}: the model has no actuator (CONTROLS is empty); LQG needs one")
    if not isinstance(sensors, Mapping):
        raise TypeError(f"sensors must be a mapping {{output or state name: noise intensity}}; "
                        f"got {type(sensors).__name__}")
    names = _sensor_names(model, sensors)
    V = _noise_intensities(sensors)
    params, _ = model.split_values(values)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BatchMemberWarning)
        full = lqr_design(model, errors=errors, rtol=rtol, **values)
    A, B1, _ = model.state_space(**params)
    C, D = model.output_matrices(**params)
    C_m, D_m = sensor_matrices(model, names, **params)
    _refuse_blind_sensors(names, C_m)
    q = B1.shape[-1]
    Wm = _intensity(W, q)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BatchMemberWarning)
        kalman = lqe(A, B1, C_m, IntensityMatrix(Wm), IntensityMatrix(V), rtol=rtol, errors=errors,
                     state_names=_state_labels(model))
    return _assemble(model, names, full, kalman, (C, D, C_m, D_m), errors)


def _assemble(model, names, full: ClosedLoop, kalman: KalmanResult, rows: tuple, errors) -> LQGDesign:
    """The closed loop in z = (x, e), broadcast over the batches of the LQR and the filter."""
    shape = np.broadcast_shapes(full.shape, kalman.L.shape[:-2])
    wide = lambda M: np.ascontiguousarray(np.broadcast_to(M, shape + M.shape[-2:]))
    A, B2, K = wide(full.lqr.A), wide(full.lqr.B), wide(full.lqr.G)
    L, B1, Ae = wide(kalman.L), wide(full.B1), wide(kalman.A_est)
    C, D, C_m, D_m = (wide(M) for M in rows)
    n = A.shape[-1]
    Az = np.zeros(shape + (2 * n, 2 * n))
    Az[..., :n, :n], Az[..., :n, n:], Az[..., n:, n:] = A - B2 @ K, B2 @ K, Ae
    Bd = np.concatenate([B1, B1], axis=-2)
    Bv = np.concatenate([np.zeros(L.shape), -L], axis=-2)
    Cz = np.concatenate([C - D @ K, D @ K], axis=-1)
    Gz = np.concatenate([K, -K], axis=-1)
    outcome = BatchOutcome.none(shape)
    for part in (full.outcome, kalman.outcome):
        outcome = outcome.merge(_widen(part, shape))
    w = np.broadcast_to(full.output_weights, shape + full.output_weights.shape[-1:])
    # z = (x, e): the plant's states, then the estimation errors e = x - x_hat
    loop = ClosedLoop(model, Az, Bd, Cz, Gz, w, full.lqr, outcome, errors,
                      state_names=tuple(model.states) + tuple(f"e_{s}" for s in model.states))
    if errors == "nan":
        _warn("lqg_design", outcome, stacklevel=4)
    return LQGDesign(model, names, loop, Bv, wide(kalman.V), wide(kalman.W), C_m, D_m,
                     full.lqr, kalman, outcome, errors)
