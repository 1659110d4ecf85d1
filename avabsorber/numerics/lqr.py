"""LQR design on the batched Riccati solver (paper eqs. 13-16).

Minimises J = int x'Qx + 2x'Nu + u'Ru dt with u = -G x,
G = R^-1 (B^T P + N^T) (eq. 16), the MATLAB and python-control convention;
P is the stabilising solution of eq. (15) (:func:`~.care.solve_care`).  The
cost must be nonnegative: Q - N R^-1 N^T positive semidefinite, decided in
units-free coordinates (the congruence D (Q - N R^-1 N^T) D with D making the
diagonal of D Q D one keeps the sign of every eigenvalue; ``care._cost_low``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ._refine import _care_error_estimate
from .care import _options, _run, _validate
from .outcome import BatchOutcome

__all__ = ["LQRResult", "lqr"]


@dataclass(frozen=True)
class LQRResult:
    """An LQR design: u = -G x.

    Attributes
    ----------
    G : ndarray, shape (*S, m, n)
        Feedback gain of eq. (16); NaN for failed members (``errors="nan"``).
    P : ndarray, shape (*S, n, n)
        Stabilising solution of eq. (15); NaN for failed members.
    A, B : ndarray
        The plant, kept to form the closed loop.
    residual : ndarray, shape S
        Relative residual of eq. (15) (:func:`~.care.care_residual`).
    outcome : BatchOutcome
        Which members failed and why (all ok unless ``errors="nan"``).
    Q, R, N : ndarray or None
        The cost, kept for :attr:`error_estimate`.
    """

    G: np.ndarray
    P: np.ndarray
    A: np.ndarray
    B: np.ndarray
    residual: np.ndarray
    outcome: BatchOutcome | None = None
    Q: np.ndarray | None = field(default=None, repr=False)
    R: np.ndarray | None = field(default=None, repr=False)
    N: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if self.outcome is None:
            object.__setattr__(self, "outcome", BatchOutcome.none(np.shape(self.residual)))

    @property
    def K(self) -> np.ndarray:
        """Alias of :attr:`G` (python-control's name)."""
        return self.G

    @property
    def A_cl(self) -> np.ndarray:
        """Closed-loop state matrix A - B G."""
        return self.A - self.B @ self.G

    @cached_property
    def poles(self) -> np.ndarray:
        """Closed-loop eigenvalues, shape (*S, n), computed on first use (NaN for failed members)."""
        Acl = self.A_cl
        ok = np.isfinite(Acl).all(axis=(-1, -2))
        out = np.full(Acl.shape[:-1], np.nan, dtype=complex)
        out[ok] = np.linalg.eigvals(Acl[ok])
        return out

    @cached_property
    def stability_margin(self) -> np.ndarray:
        """-max Re(poles), shape S (1/time): how far the closed loop is from the imaginary axis.

        A margin small against the size of the poles means an ill-conditioned
        design (P sensitive to the data; see :attr:`error_estimate`).
        """
        return -self.poles.real.max(axis=-1)

    @cached_property
    def error_estimate(self) -> np.ndarray:
        """First-order relative error of P, shape S (:func:`~.care.care_error_estimate`)."""
        if self.Q is None:
            raise ValueError("error_estimate needs the cost: this LQRResult was built without Q, R, N")
        return _care_error_estimate(self.A, self.B, self.Q, self.R, self.N, self.P)


def lqr(A, B, Q, R, N=None, *, rtol: float = 1e-10, errors: str = "raise",
        workers: int | None = None) -> LQRResult:
    """LQR design minimising J = int x'Qx + 2x'Nu + u'Ru dt (paper eqs. 13-16).

    Parameters are those of :func:`~.care.solve_care` (``workers`` included),
    with Q - N R^-1 N^T positive semidefinite.  ``errors="nan"`` returns NaN
    ``G`` and ``P`` for the failing members, lists them in ``outcome`` and
    issues one :class:`~avabsorber.numerics.outcome.BatchMemberWarning`.

    Returns
    -------
    LQRResult
        ``G`` (u = -G x, eq. 16), ``P``, the residual, the outcome and, on
        demand, the closed-loop ``poles``, ``stability_margin`` and
        ``error_estimate``.  ``A``, ``B``, ``Q``, ``R``, ``N`` are the
        inputs broadcast to the batch shape (read-only views, not copies).
    """
    rtol, errors, workers = _options(rtol, errors, workers)
    (A, B, Q, R, N), shape = _validate(A, B, Q, R, N)
    P, res, G, verdicts = _run(A, B, Q, R, N, shape, rtol, True, workers)
    outcome = verdicts.finish("lqr", errors)
    n, m = B.shape[-2:]
    return LQRResult(G=G.reshape(shape + (m, n)), P=P.reshape(shape + (n, n)), A=A, B=B,
                     residual=res.reshape(shape), outcome=outcome, Q=Q, R=R, N=N)
