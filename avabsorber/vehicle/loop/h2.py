"""H2 cost and r.m.s. values of closed loops under white-noise road velocity.

For x' = A x + B1 d with d white of intensity W and outputs y = C x, the
steady covariance X solves A X + X A^T + B1 W B1^T = 0 and

    E[y y^T] = C X C^T,    rms(y_i) = sqrt((C X C^T)_ii),
    J = E[sum_i w_i y_i^2] = trace(diag(w) C X C^T),

the paper's J of eq. (12) for white-noise d (its H2 reading, Section 3).  For
an LQR design the same J is W trace(B1^T P B1) with P of eq. (15), a second
route used by the tests.

The intensity ``W`` follows the runtime's one rule (:mod:`avabsorber.numerics.intensity`,
re-exported as :func:`avabsorber.vehicle.road.intensity_matrix`): a number or a plain array
is a scalar intensity per batch member, times the identity on the q
disturbances; a matrix intensity is passed as ``road.intensity_matrix(M)``.
With q > 1 disturbances a plain W whose last two axes are q x q, axes that
A and B1 do not have, is refused as ambiguous (one matrix or q^2 scalars?).

Per-member outcomes: with ``errors="raise"`` (the default) a member whose A
is not Hurwitz raises, naming its batch index; with ``errors="nan"`` its
results are NaN, one :class:`~avabsorber.numerics.outcome.BatchMemberWarning`
says which and why, and ``return_outcome=True`` also returns the
:class:`~avabsorber.numerics.outcome.BatchOutcome`.  With ``errors="nan"``,
members whose A, B1 or X hold NaN (a design that failed) fail too.

Covariances are checked, never trusted: a given X must be symmetric positive
semidefinite, and a solved one that is not (the Lyapunov solve lost it: A
nearly not Hurwitz, or badly scaled) fails, so that no variance or J comes
out negative.  Both are judged on the correlation matrix D^-1 X D^-1
(D = sqrt(diag X)), free of the states' units.
"""

from __future__ import annotations


import numpy as np

from ...numerics._checks import _array, _at, _broadcast, _flag, _input_matrix, _nonfinite, _square, _transpose
from ...numerics.lyapunov import state_covariance
from ...numerics.outcome import BatchOutcome, _check_errors, _quiet_members, _warn
from ..roads.road import IntensityMatrix, _intensity, _not_covariance as _not_psd, _refuse_ambiguous_square

__all__ = ["output_covariance", "output_rms", "h2_cost"]


def _nan_members(name: str, value, core: int, errors: str) -> tuple:
    """``value`` checked like ``_array``, except that with errors="nan" it may
    hold NaN members (designs that failed); returns (array, failed mask)."""
    a = _array(name, value, core, finite=errors == "raise")
    bad = _nonfinite(a, core)
    if np.isinf(a).any():
        raise ValueError(f"{name} must not hold inf{_at(np.isinf(a).reshape(bad.shape + (-1,)).any(axis=-1))}")
    return a, bad


def _scatter(sub: BatchOutcome, positions: np.ndarray, shape: tuple) -> BatchOutcome:
    """An outcome of the flat members ``positions`` of a batch, re-indexed in ``shape``."""
    failed = np.zeros(int(np.prod(shape, dtype=int)), dtype=bool)
    failed[positions[np.asarray(sub.failed).reshape(-1)]] = True
    reasons = {}
    for key, why in sub.reasons.items():
        j = int(np.ravel_multi_index(key, np.shape(sub.failed))) if key else 0
        reasons[tuple(int(i) for i in np.unravel_index(positions[j], shape))] = why
    return BatchOutcome(failed.reshape(shape), reasons)


def _failed(mask: np.ndarray, why: str) -> BatchOutcome:
    return BatchOutcome(mask, {tuple(int(i) for i in row): why for row in np.argwhere(mask)})


_PSD_TOLERANCE = 1e-8  # on the correlation matrix of a covariance (the rounding of a solve is far below)


def _not_covariance(X: np.ndarray) -> np.ndarray:
    return _not_psd(X, _PSD_TOLERANCE)


def _covariance(A, B1, W, errors: str) -> tuple:
    """(X, outcome) of the state covariance; no warning (the public caller issues one).

    ``W`` is any intensity accepted by the vehicle layer; its batch axes
    broadcast against those of A and B1.
    """
    errors = _check_errors(errors)
    A, bad_A = _nan_members("A", A, 2, errors)
    n = _square("A", A)
    B1, bad_B = _nan_members("B1", B1, 2, errors)
    _input_matrix("B1", np.broadcast_to(0.0, B1.shape), n)  # its shape (NaN members are allowed here)
    _refuse_ambiguous_square(W, B1.shape[-1], np.broadcast_shapes(A.shape[:-2], B1.shape[:-2]))
    Wm = _intensity(W, B1.shape[-1])
    named, shape = _broadcast({"A": A, "B1": B1, "W": Wm}, {"A": 2, "B1": 2, "W": 2})
    if errors == "raise":
        X = state_covariance(named["A"], named["B1"], IntensityMatrix(named["W"]))
        _refuse_inaccurate(X)
        return X, BatchOutcome.none(shape)
    bad = np.broadcast_to(bad_A, shape) | np.broadcast_to(bad_B, shape)
    flat = {k: v.reshape((-1,) + v.shape[-2:]) for k, v in named.items()}
    keep = np.flatnonzero(~bad.reshape(-1))
    X = np.full((bad.size, n, n), np.nan)
    outcome = _failed(bad, "A or B1 holds NaN (its design failed)")
    if keep.size:
        with _quiet_members():
            X[keep], sub = state_covariance(flat["A"][keep], flat["B1"][keep], IntensityMatrix(flat["W"][keep]),
                                            errors="nan", return_outcome=True)
        outcome = outcome.merge(_scatter(sub, keep, shape))
    X = X.reshape(shape + (n, n))
    inaccurate = _not_covariance(X)
    X[inaccurate] = np.nan
    return X, outcome.merge(_failed(inaccurate, _INACCURATE))


_INACCURATE = ("the computed covariance is not positive semidefinite: the Lyapunov solve is inaccurate "
               "(A nearly not Hurwitz, or badly scaled)")


def _refuse_inaccurate(X: np.ndarray) -> None:
    """A solved covariance that is not a covariance is an error, never a negative variance."""
    bad = _not_covariance(X)
    if bad.any():
        raise ValueError(f"{_INACCURATE}{_at(bad)}")


def _given_covariance(X, errors: str) -> tuple:
    """A covariance passed in: (X, outcome), NaN members allowed with errors="nan".

    X must be symmetric positive semidefinite (a covariance): anything else
    would give negative variances and J (or r.m.s. clipped to 0).
    """
    X, bad = _nan_members("X", X, 2, errors)
    _square("X", X)
    wrong = _not_covariance(X)
    if wrong.any():
        raise ValueError(f"X must be a covariance (symmetric positive semidefinite){_at(wrong)}; it is not")
    return X, _failed(bad, "X holds NaN (its design failed)")


def _output_covariance(A, B1, C, W, X, errors: str) -> tuple:
    """(C X C^T, outcome), all inputs checked."""
    errors = _check_errors(errors)
    C, bad_C = _nan_members("C", C, 2, errors)
    given = X is not None
    if X is None:
        X, outcome = _covariance(A, B1, 1.0 if W is None else W, errors)
    else:
        if W is not None:
            raise TypeError("give W or X, not both: the covariance X already includes the intensity")
        X, outcome = _given_covariance(X, errors)
    n = X.shape[-1]
    if C.shape[-1] != n:
        raise ValueError(f"C must have shape (..., p, {n}) to match the {n} states; got {C.shape}")
    label = "X" if given else "the covariance of A, B1 and W"  # name what the user passed
    named, shape = _broadcast({"C": C, label: X}, {"C": 2, label: 2})
    Y = named["C"] @ named[label] @ _transpose(named["C"])
    outcome = _widen(outcome, shape).merge(_failed(np.broadcast_to(bad_C, shape), "C holds NaN (its design failed)"))
    return Y, outcome


def _widen(outcome: BatchOutcome, shape: tuple) -> BatchOutcome:
    """The outcome of a batch broadcast to ``shape`` (its reasons repeated)."""
    failed = np.asarray(outcome.failed)
    if failed.shape == shape:
        return outcome
    wide = np.broadcast_to(failed, shape)
    lead = len(shape) - failed.ndim
    reasons = {}
    for row in np.argwhere(wide):
        src = tuple(0 if d == 1 else int(i) for i, d in zip(row[lead:], failed.shape))
        reasons[tuple(int(i) for i in row)] = outcome.reasons.get(src, "failed")
    return BatchOutcome(np.array(wide), reasons)


def _finish(where: str, value, outcome: BatchOutcome, errors: str, return_outcome: bool):
    if errors == "nan":
        _warn(where, outcome, stacklevel=4)
    return (value, outcome) if return_outcome else value


def output_covariance(A, B1, C, W=None, X=None, *, errors: str = "raise", return_outcome: bool = False):
    """E[y y^T] = C X C^T of y = C x, shape (*S, p, p).

    Parameters
    ----------
    A : array_like, shape (*S, n, n)
        Closed-loop (Hurwitz) state matrix.
    B1 : array_like, shape (*S, n, q)
        Road-velocity input matrix.
    C : array_like, shape (*S, p, n)
        Output matrix (rows for u included as -G, see :mod:`avabsorber.vehicle.design`).
    W : float, array_like of shape (*S,), or IntensityMatrix, optional
        Two-sided intensity of the road velocity [m^2/s]; 1 by default.
        A plain array is a scalar intensity per member (see the module docstring).
    X : array_like, shape (*S, n, n), optional
        The state covariance, if already known (then A, B1 are not used and W
        must not be given: X already includes it); symmetric positive
        semidefinite.
    errors : {"raise", "nan"}
        What a member whose A is not Hurwitz does (see the module docstring).
    return_outcome : bool
        Also return the :class:`BatchOutcome`.

    Returns
    -------
    Y : ndarray, shape (*S, p, p)
    outcome : BatchOutcome
        Only with ``return_outcome``.
    """
    return_outcome = _flag("return_outcome", return_outcome)
    Y, outcome = _output_covariance(A, B1, C, W, X, errors)
    return _finish("output_covariance", Y, outcome, errors, return_outcome)


def _rms(Y: np.ndarray) -> np.ndarray:
    # rounding can leave a tiny negative variance for an output that is exactly zero
    return np.sqrt(np.maximum(np.diagonal(Y, axis1=-2, axis2=-1), 0.0))


def output_rms(A, B1, C, W=None, X=None, *, errors: str = "raise", return_outcome: bool = False):
    """r.m.s. of each output, sqrt(diag(C X C^T)), shape (*S, p).

    Parameters are those of :func:`output_covariance`.
    """
    return_outcome = _flag("return_outcome", return_outcome)
    Y, outcome = _output_covariance(A, B1, C, W, X, errors)
    return _finish("output_rms", _rms(Y), outcome, errors, return_outcome)


def _weights(weights, p: int) -> np.ndarray:
    w = _array("weights", weights, 1)
    if w.shape[-1] != p:
        raise ValueError(
            f"weights must have shape (..., {p}): one weight per output of C ({p} rows); got shape {w.shape}"
        )
    if (w < 0).any():
        raise ValueError("weights must be nonnegative")
    return w


def _cost(w: np.ndarray, Y: np.ndarray) -> np.ndarray:
    try:
        np.broadcast_shapes(w.shape[:-1], Y.shape[:-2])
    except ValueError:
        raise ValueError(
            f"batch shapes do not broadcast: weights {w.shape}, outputs' covariance {Y.shape}"
        ) from None
    return np.einsum("...i,...ii->...", w, Y)


def h2_cost(A, B1, C, weights, W=None, X=None, *, errors: str = "raise", return_outcome: bool = False):
    """J = E[sum_i w_i y_i^2] = trace(diag(w) C X C^T) (eq. 12 under white d).

    Parameters
    ----------
    weights : array_like, shape (*S, p) or (p,)
        Nonnegative weight of each output (row of C).

    The other parameters are those of :func:`output_covariance`.

    Returns
    -------
    J : ndarray, shape S
    outcome : BatchOutcome
        Only with ``return_outcome``.
    """
    return_outcome = _flag("return_outcome", return_outcome)
    C, _ = _nan_members("C", C, 2, _check_errors(errors))  # first: its p rows name the weights' length
    w = _weights(weights, C.shape[-2])
    Y, outcome = _output_covariance(A, B1, C, W, X, errors)
    J = _cost(w, Y)
    return _finish("h2_cost", J, _widen(outcome, J.shape), errors, return_outcome)
