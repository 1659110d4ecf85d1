"""Passive and LQR designs of a model, as batched closed loops.

:func:`passive_design` keeps u = 0 (the passive absorber, or a conventional
suspension); :func:`lqr_design` closes the loop with the LQR gain of the
model's cost (paper eqs. 12-16).  Both return a :class:`ClosedLoop` whose
outputs are the model's named outputs, the control force included
(y = (C - D G) x), ready for r.m.s., H2 cost, frequency response and time
simulation.

Intensity rule: the closed loop's ``W`` is a number or an array that
broadcasts to its batch shape S (a scalar intensity per design, times the
identity on the q disturbances); a matrix intensity of several disturbances
is passed as ``W=road.intensity_matrix(M)`` (shape (*S, q, q)), so an array of
shape (2, 2) is never read two ways.  The intensity is always required (r.m.s.
values scale with sqrt(W); there is no default of W = 1): ``rms(W=...)``, or
``rms(road=("iso", "C"), V=25.0)`` for ISO 8608's class C at 25 m/s, or
``road=("paper", "C")`` for the paper's Table 2 (20 % less variance for the
same letter; :func:`~avabsorber.vehicle.road.road_intensity`).

Beyond J and r.m.s., a closed loop offers thin wrappers of the ride measures
(each imports its module when called, so that this one stays light):
:meth:`ClosedLoop.weighted_rms` (ISO 2631-1 a_w), :meth:`ClosedLoop.to_control`
and :meth:`ClosedLoop.to_scipy` (export), :meth:`ClosedLoop.static_equilibrium`
(sag under gravity), :meth:`ClosedLoop.tyre_load` and
:meth:`ClosedLoop.travel_exceedance` (road holding and travel limits).

Per-member outcomes: ``errors="raise"`` (the default) raises naming the batch
indices of the designs that fail; ``errors="nan"`` returns NaN for them, their
indices and reasons in :attr:`ClosedLoop.outcome` (and in the outcome of
``J``/``rms``/``state_covariance``), with one
:class:`~avabsorber.numerics.outcome.BatchMemberWarning` per call.  An LQR
design fails where (A, B2) is not stabilisable or the Riccati equation has no
stabilising solution; any design fails for covariance, r.m.s. and J where its
closed-loop A is not Hurwitz (a passive design with undamped modes).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ..numerics._checks import _at, _flag
from ..numerics.outcome import BatchMemberWarning, BatchOutcome, _check_errors, _warn
from ..numerics.riccati import LQRResult, lqr
from .h2 import _cost, _covariance, _given_covariance, _rms, _widen
from .model import Model, load_model
from .road import IntensityMatrix, _given_intensity, _intensity

__all__ = ["ClosedLoop", "passive_design", "lqr_design"]


@dataclass(frozen=True)
class ClosedLoop:
    """x' = A x + B1 d, y = C x, for a batch of designs of one model.

    Attributes
    ----------
    model : Model
    A : ndarray, shape (*S, n, n)
        Closed-loop state matrix (A - B2 G, or A when passive).
    B1 : ndarray, shape (*S, n, q)
        Road-velocity input matrix.
    C : ndarray, shape (*S, p, n)
        Rows of ``outputs`` (C - D G).
    G : ndarray, shape (*S, m, n)
        Feedback gain, u = -G x (zeros when passive).
    output_weights : ndarray, shape (*S, p)
        Weight of each output in the cost J (eq. 12).
    lqr : LQRResult or None
        The LQR solution for active designs.
    outcome : BatchOutcome
        The designs that failed (NaN in A, C and G), shape S.
    errors : {"raise", "nan"}
        The default of ``errors`` for :meth:`state_covariance`, :meth:`rms`, :meth:`J`.
    state_names : tuple of str, optional
        Names of the states of A, when A has more than the model's (an LQG
        loop's estimation errors); the model's states otherwise.
    """

    model: Model
    A: np.ndarray
    B1: np.ndarray
    C: np.ndarray
    G: np.ndarray
    output_weights: np.ndarray
    lqr: LQRResult | None = None
    outcome: BatchOutcome | None = None
    errors: str = "raise"
    state_names: tuple | None = None

    def __post_init__(self) -> None:
        _check_errors(self.errors)
        if self.outcome is None:
            object.__setattr__(self, "outcome", BatchOutcome.none(self.shape))
        names = self.model.states if self.state_names is None else tuple(self.state_names)
        if self.state_names is not None and len(names) != self.A.shape[-1]:
            raise ValueError(f"state_names must name the {self.A.shape[-1]} states of A; got {len(names)}")
        object.__setattr__(self, "state_names", names if len(names) == self.A.shape[-1] else None)

    @property
    def outputs(self) -> tuple:
        return self.model.outputs

    @property
    def shape(self) -> tuple:
        return self.A.shape[:-2]

    def output_row(self, name: str) -> np.ndarray:
        """The closed-loop row of output ``name``, shape (*S, n)."""
        return self.C[..., self.model.output_index(name), :]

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
        """The intensity the caller gave (W, or road and V); required, never a default."""
        return _given_intensity(W, road, V, where)

    def _state_covariance(self, W, errors: str) -> tuple:
        Wm = _intensity(W, self.B1.shape[-1], self.shape)
        X, outcome = _covariance(self.A, self.B1, IntensityMatrix(Wm), errors)
        return X, self.outcome.merge(outcome)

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

    def state_covariance(self, W=None, *, road=None, V=None, errors: str | None = None,
                         return_outcome: bool = False):
        """State covariance X under white road velocity of intensity W [m^2/s], shape (*S, n, n).

        Solves A X + X A^T + B1 W B1^T = 0.  The intensity is required:
        ``W`` (the module's intensity rule), or ``road=("iso", "C")`` /
        ``("paper", "C")`` with the speed ``V`` [m/s]
        (:func:`~avabsorber.vehicle.road.road_intensity`).  ``errors``
        defaults to the design's.  With ``return_outcome``, returns ``(X, outcome)``.
        """
        return_outcome = _flag("return_outcome", return_outcome)
        errors = self._errors(errors, "state_covariance")
        X, outcome = self._state_covariance(self._intensity_of(W, road, V, "state_covariance"), errors)
        return self._finish("ClosedLoop.state_covariance", X, outcome, errors, return_outcome)

    def rms(self, W=None, X=None, *, road=None, V=None, errors: str | None = None, return_outcome: bool = False):
        """r.m.s. of every named output, {name: array of shape S}.

        sqrt(diag(C X C^T)) for the state covariance X under the road
        intensity (required: ``W``, or ``road`` and ``V`` as in
        :meth:`state_covariance`), or for ``X`` if given (then no intensity).
        """
        return_outcome = _flag("return_outcome", return_outcome)
        errors = self._errors(errors, "rms")
        X, outcome = self._covariance_or_given(W, X, road, V, errors, "rms")
        values = _rms(self.C @ X @ np.swapaxes(self.C, -1, -2))
        out = {name: values[..., i] for i, name in enumerate(self.outputs)}
        return self._finish("ClosedLoop.rms", out, outcome, errors, return_outcome)

    def J(self, W=None, X=None, *, road=None, V=None, errors: str | None = None, return_outcome: bool = False):
        """J of eq. (12), trace(diag(w) C X C^T), under white road velocity, shape S.

        The intensity (``W``, or ``road`` and ``V``) or ``X`` as in :meth:`rms`.
        """
        return_outcome = _flag("return_outcome", return_outcome)
        errors = self._errors(errors, "J")
        X, outcome = self._covariance_or_given(W, X, road, V, errors, "J")
        J = _cost(self.output_weights, self.C @ X @ np.swapaxes(self.C, -1, -2))
        return self._finish("ClosedLoop.J", J, outcome, errors, return_outcome)

    # ----------------------------------------------------------------- ride measures, thin wrappers

    def weighted_rms(self, W=None, output: str = "sprung_acceleration", weighting="Wk", *, road=None, V=None,
                     errors: str | None = None, return_outcome: bool = False):
        """ISO 2631-1 weighted r.m.s. a_w of an acceleration output [m/s^2], shape S.

        :func:`~avabsorber.vehicle.iso2631.weighted_rms` of this loop: the
        H2 of the loop with the weighting filter in series.  The intensity
        is required (``W``, or ``road`` and ``V``).
        """
        from .iso2631 import weighted_rms

        W = self._intensity_of(W, road, V, "weighted_rms")
        return weighted_rms(self, W, output, weighting, errors=errors, return_outcome=return_outcome)

    def to_control(self, member=None):
        """This loop as ``control.StateSpace`` (:func:`~avabsorber.vehicle.interop.to_control`):
        x' = A x + B1 d, y = C x, with state, input and output names."""
        from .interop import to_control

        return to_control(self, member=member)

    def to_scipy(self, member=None):
        """This loop as ``scipy.signal.StateSpace`` (:func:`~avabsorber.vehicle.interop.to_scipy`)."""
        from .interop import to_scipy

        return to_scipy(self, member=member)

    def static_equilibrium(self, g: float | None = None):
        """Static sag of every body under gravity g [m/s^2] (the library's ``limits.G`` by default),
        actuators off (:func:`~avabsorber.vehicle.limits.static_equilibrium`)."""
        from .limits import G, static_equilibrium

        return static_equilibrium(self, G if g is None else g)

    def tyre_load(self, W=None, *, tyre=None, road=None, V=None, g: float | None = None):
        """Dynamic tyre load relative to the static load and the Gaussian probability of lift-off
        (:func:`~avabsorber.vehicle.limits.tyre_load`); the intensity is required.

        ``tyre`` names the tyre-deflection output (or a sequence of them); by
        default the model's one tyre, or every tyre of a half or full car
        (:func:`~avabsorber.vehicle.limits.tyre_outputs`), as a dict.
        """
        from .limits import G, tyre_load, tyre_outputs

        W = self._intensity_of(W, road, V, "tyre_load")
        if tyre is None:
            tyres = tyre_outputs(self)
            tyre = tyres[0] if len(tyres) == 1 else tyres
        return tyre_load(self, W, tyre=tyre, g=G if g is None else g)

    def travel_exceedance(self, W=None, limits: dict | None = None, *, road=None, V=None) -> dict:
        """P(|travel| > limit) of each output in ``limits`` ({output: limit [m]})
        (:func:`~avabsorber.vehicle.limits.travel_exceedance`); the intensity is required."""
        from .limits import travel_exceedance

        W = self._intensity_of(W, road, V, "travel_exceedance")
        return travel_exceedance(self, W, limits)

    @staticmethod
    def _finish(where: str, value, outcome: BatchOutcome, errors: str, return_outcome: bool):
        if errors == "nan":
            _warn(where, outcome, stacklevel=4)
        return (value, outcome) if return_outcome else value


def _broadcast_all(shape: tuple, *arrays) -> list:
    return [np.ascontiguousarray(np.broadcast_to(M, shape + M.shape[-2:])) for M in arrays]


def passive_design(model, *, errors: str = "raise", **values) -> ClosedLoop:
    """The model with u = 0, for parameters and weights given by keyword.

    Parameters
    ----------
    model : str, path or Model
    errors : {"raise", "nan"}
        Nothing fails at the design itself; this is the default of the closed
        loop's ``state_covariance``, ``rms`` and ``J``, which fail where A is
        not Hurwitz (undamped modes).
    **values
        Every parameter and weight of the model (weights are needed for J);
        they broadcast (numpy rules) to the batch shape S.
    """
    errors = _check_errors(errors)
    model = load_model(model)
    params, weights = model.split_values(values)
    A, B1, B2 = model.state_space(**params)
    C, D = model.output_matrices(**params)
    model.cost(**params, **weights)  # checks the weights' values
    w = model.output_weights(**weights)
    # batched weights widen the batch too: J differs across them even though A does not
    shape = np.broadcast_shapes(A.shape[:-2], w.shape[:-1])
    A, B1, C = _broadcast_all(shape, A, B1, C)
    G = np.zeros(shape + (model.m, model.n))
    return ClosedLoop(model, A, B1, C, G, np.broadcast_to(w, shape + w.shape[-1:]), errors=errors)


def lqr_design(model, *, errors: str = "raise", rtol: float = 1e-10, **values) -> ClosedLoop:
    """LQR design of the model's actuators for its cost (eqs. 12-16).

    u = -G x with G = R^-1 (B2^T P + N^T) and P the stabilising solution of
    eq. (15) for the model's (Q, N, R) of eq. (14).

    Parameters
    ----------
    model : str, path or Model
        A model with at least one actuator.
    errors : {"raise", "nan"}
        ``"raise"``: a member without a stabilising solution raises naming its
        batch index; ``"nan"``: its G, A, C are NaN, ``outcome`` says why,
        and one warning is issued.  Also the default of the closed loop's
        ``state_covariance``, ``rms`` and ``J``.
    rtol : float
        Relative residual of eq. (15) accepted from the Riccati solver
        (:func:`~avabsorber.numerics.lqr`); an ill-conditioned design it
        cannot meet raises a ``RiccatiError`` that says so.
    **values
        Every parameter and weight of the model; they broadcast to S.
    """
    errors = _check_errors(errors)
    model = load_model(model)
    if model.m == 0:
        raise ValueError(f"{model.name}: the model has no actuator (CONTROLS is empty); use passive_design")
    params, weights = model.split_values(values)
    A, B1, B2 = model.state_space(**params)
    C, D = model.output_matrices(**params)
    Q, N, R = model.cost(**params, **weights)
    if errors == "raise":
        design = lqr(A, B2, Q, R, N, rtol=rtol)
    else:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", BatchMemberWarning)
            design = lqr(A, B2, Q, R, N, rtol=rtol, errors="nan")
    shape = design.G.shape[:-2]
    outcome = getattr(design, "outcome", None) or BatchOutcome.none(shape)
    C, D, B1 = _broadcast_all(shape, C, D, B1)
    w = model.output_weights(**weights)
    closed = ClosedLoop(model, design.A_cl, B1, C - D @ design.G, design.G,
                        np.broadcast_to(w, shape + w.shape[-1:]), design, outcome, errors)
    if errors == "nan":
        _warn("lqr_design", outcome)
    return closed
