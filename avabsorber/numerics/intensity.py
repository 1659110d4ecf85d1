"""White-noise intensities: one rule for reading ``W`` at every layer.

A white noise d of q components has the intensity W, E[d(t) d(s)^T] =
W delta(t - s).  Every function of the runtime that takes an intensity
(:func:`~avabsorber.numerics.lyapunov.state_covariance`,
:func:`~avabsorber.numerics.kalman.lqe`,
:func:`~avabsorber.numerics.discretize.discrete_covariance` and the vehicle
layer built on them) reads it by one rule:

- a number or a plain array is a *scalar* intensity per batch member, times
  the identity on the q components; its axes are batch axes;
- an :class:`IntensityMatrix` (made by :func:`intensity_matrix`) is one
  q x q matrix per batch member;
- with q > 1, a plain array whose last two axes are q x q, axes that the
  other arguments' batch does not already have, could be read either way
  (one matrix, or q^2 scalars that widen the batch): it is refused, never
  resolved silently.

So an array of shape (2, 2) is never read two ways by two functions.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._checks import _array, _at, _square

__all__ = ["IntensityMatrix", "intensity_matrix"]


def _covariance_defects(X: np.ndarray, tolerance: float) -> tuple:
    """Masks over the batch (asymmetric, not positive semidefinite) for the finite members of X.

    Judged on the correlation matrix D^-1 X D^-1, D = sqrt(diag X), so that the
    verdict does not depend on the units of the variables; ``tolerance`` bounds
    its asymmetry and how negative its eigenvalues may be (rounding).
    """
    finite = np.isfinite(X).all(axis=(-1, -2))
    X = np.where(finite[..., None, None], X, 0.0)
    d = np.diagonal(X, axis1=-2, axis2=-1)
    s = np.sqrt(np.where(d > 0, d, 1.0))
    R = X / s[..., :, None] / s[..., None, :]
    Rt = np.swapaxes(R, -1, -2)
    asymmetric = np.abs(R - Rt).max(axis=(-1, -2), initial=0.0) > tolerance
    sym = (R + Rt) / 2
    try:  # the common case at a tenth of the cost: sym + tolerance I is positive definite for every member
        np.linalg.cholesky(sym + tolerance * np.eye(X.shape[-1]))
        low = np.zeros(X.shape[:-2])
    except np.linalg.LinAlgError:
        low = np.linalg.eigvalsh(sym).min(axis=-1, initial=0.0)
    return finite & asymmetric, finite & ~asymmetric & ((d < 0).any(axis=-1) | (low < -tolerance))


@dataclass(frozen=True)
class IntensityMatrix:
    """A matrix intensity of q correlated noises, E[d(t) d(s)^T] = W delta(t - s).

    Made by :func:`intensity_matrix` (or directly: the value is checked the
    same way).  Everywhere in the runtime, numerics and vehicle layers alike,
    a plain number or array ``W`` is a *scalar* intensity per batch member
    (times the identity on the q noises); only this wrapper is read as a
    matrix, so an array of shape (2, 2) can never be read two ways.

    Attributes
    ----------
    value : ndarray, shape (*S, q, q)
        Symmetric positive semidefinite [m^2/s for road velocities], q >= 1.
    """

    value: np.ndarray

    def __post_init__(self) -> None:
        W = self.value.value if isinstance(self.value, IntensityMatrix) else self.value
        W = _array("W (intensity matrix)", W, 2)
        _square("W (intensity matrix)", W)  # q >= 1 too
        # judged like a covariance: symmetric and PSD in units-free (correlation) coordinates
        asymmetric, indefinite = _covariance_defects(W, 1e-12)
        if asymmetric.any():
            raise ValueError(f"W (intensity matrix) must be symmetric{_at(asymmetric)}")
        if indefinite.any():
            raise ValueError(f"W (intensity matrix) must be positive semidefinite (a noise intensity)"
                             f"{_at(indefinite)}; its correlation matrix has a negative eigenvalue")
        object.__setattr__(self, "value", np.array(W))

    @property
    def q(self) -> int:
        """Number of noises."""
        return self.value.shape[-1]

    @property
    def shape(self) -> tuple:
        """Batch shape S."""
        return self.value.shape[:-2]


def intensity_matrix(W) -> IntensityMatrix:
    """Mark ``W`` (shape (*S, q, q)) as a matrix intensity of q noises.

    Parameters
    ----------
    W : array_like, shape (*S, q, q), or IntensityMatrix
        Symmetric positive semidefinite two-sided intensity, one matrix per
        batch member (batch axes broadcast like the other arguments'), q >= 1.
        Symmetry and semidefiniteness are judged on the correlation matrix
        (free of the noises' units), to rounding (1e-12).

    Returns
    -------
    IntensityMatrix
        ``W`` itself if it is one already.
    """
    return W if isinstance(W, IntensityMatrix) else IntensityMatrix(W)


def _intensity(W, q: int, shape: tuple | None = None, *, name: str = "W", per_member: bool = False) -> np.ndarray:
    """The intensity W as matrices of shape (*S', q, q): the one rule of the module docstring.

    A number or a plain array is a scalar intensity per member (times the
    identity); an :class:`IntensityMatrix` is a matrix.  With ``shape``, the
    batch axes of W must broadcast to it (no widening of a fixed batch).
    ``name`` is the argument's name in messages.  With ``per_member`` a plain
    W may hold NaN, inf or negative members: the caller judges every member
    of the matrices (finite, symmetric, semidefinite) and names its batch
    indices, so that ``errors="nan"`` can fail only those.
    """
    if isinstance(W, IntensityMatrix):
        if W.q != q:
            raise ValueError(
                f"{name} (intensity matrix) must be {q} x {q} for the {q} disturbance(s) (noise inputs); "
                f"got shape {W.value.shape}"
            )
        M, batch = W.value, W.shape
    else:
        w = _array(f"{name} (noise intensity)", W, 0, finite=not per_member)
        if not per_member and np.any(w < 0):
            raise ValueError(f"{name} (noise intensity) must be finite and nonnegative; got {W!r}")
        M, batch = w[..., None, None] * np.eye(q), w.shape
    if shape is not None:
        try:
            if np.broadcast_shapes(batch, tuple(shape)) != tuple(shape):
                raise ValueError
        except ValueError:
            raise ValueError(
                f"{name} must be a scalar intensity or an array of them that broadcasts to the batch shape "
                f"{tuple(shape)} of the other arguments; got batch shape {batch} (a matrix intensity of several "
                f"noises is passed as {name}=intensity_matrix(M))"
            ) from None
        M = np.broadcast_to(M, tuple(shape) + (q, q))
    return M


def _refuse_ambiguous_square(W, q: int, batch: tuple, *, name: str = "W") -> None:
    """Refuse a plain W whose last two axes are q x q (q > 1) when nothing else gives the batch those axes.

    By the rule such a W is q^2 scalar intensities that widen the batch, but
    it reads just as well as one matrix intensity of the q noises: that
    ambiguity is refused, never resolved silently.  A W whose q x q axes the
    other values' batch (designs, grid) already has is read by the rule.
    """
    if isinstance(W, IntensityMatrix) or q < 2:
        return
    shape = np.shape(W)
    if len(shape) >= 2 and shape[-2:] == (q, q) and tuple(batch)[-2:] != (q, q):
        raise ValueError(
            f"{name} of shape {shape} is ambiguous for the {q} disturbances: its last two axes could be one "
            f"{q} x {q} matrix intensity or {q * q} scalar ones; pass {name}=intensity_matrix({name}) "
            f"(avabsorber.intensity_matrix, also road.intensity_matrix) for a matrix, or the scalar "
            f"intensities along axes that the other values span too (e.g. {name}.reshape(-1) for "
            f"{q * q} members, with the other values broadcast to that batch)"
        )


def _read_intensity(W, q: int, batch: tuple, *, name: str = "W", per_member: bool = False) -> np.ndarray:
    """The rule in one call: refuse an ambiguous square W, then read it (:func:`_intensity`).

    ``batch`` is the batch shape of the other arguments; the matrices come
    back with W's own batch axes (they broadcast against ``batch`` later).
    """
    _refuse_ambiguous_square(W, q, batch, name=name)
    return _intensity(W, q, name=name, per_member=per_member)
