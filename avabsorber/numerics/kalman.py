"""Batched Kalman filter (linear quadratic estimator) by the dual Riccati equation.

For x' = A x + B u + G w, y = C x + D u + v, with white noises of two-sided
intensities E[w w^T] = W, E[v v^T] = V (positive definite) and cross
intensity E[w v^T] = S, the stationary filter

    x_hat' = A x_hat + B u + L (y - C x_hat - D u)

(u is known, so C x + D u is measured with no loss: the known D u is taken
out of the innovation and does not enter the equations below) has the gain

    L = (P C^T + G S) V^-1,

with P the stabilising solution (A - L C Hurwitz) of the filter Riccati
equation

    A P + P A^T - (P C^T + G S) V^-1 (C P + S^T G^T) + G W G^T = 0.

It is the LQR equation (paper eq. 15) of the dual problem
A -> A^T, B -> C^T, Q -> G W G^T, R -> V, N -> G S, solved by
:func:`~avabsorber.numerics.care.solve_care`; L is the transpose of that
problem's gain.  P is the steady covariance of the estimation error
e = x - x_hat.

Conditions, checked per member before solving, in units-free coordinates:

- the joint intensity [[W, S], [S^T, V]] is symmetric positive semidefinite
  and V positive definite (judged on their correlation matrices, so the
  verdict does not depend on the units of the noises);
- (C, A) is detectable: every mode with Re(lambda) >= 0 (relative to its
  own size) is seen by the sensors (PBH: rank [A - lambda I; C] = n).  A
  mode that is not is refused, naming its eigenvalue and the states it lives
  in.  The rank is decided in balanced coordinates (a diagonal similarity
  of A, powers of two) with every row of C scaled to unit length and
  A - lambda I divided by its norm: free of the units of states, outputs and
  time.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ._balance import _osborne
from ._checks import _array, _batch, _broadcast, _input_matrix, _nonfinite, _real_option, _square, _transpose
from .care import RiccatiError, solve_care
from .intensity import _read_intensity
from .outcome import BatchOutcome, _Verdicts, _check_errors, _quiet_members

__all__ = ["KalmanResult", "NotDetectableError", "lqe", "undetectable_modes"]

# A mode is "critical" (must be seen) when Re(lambda) >= -_CRITICAL |lambda|: undamped modes
# computed with rounding (Re of order eps |lambda|) count, lightly damped real modes do not.
_CRITICAL = 1e-8
# rank [A - lambda I; C] < n when the smallest singular value is below this, relative (see module).
_RANK_RTOL = 1e-8
# A state "carries" an unseen mode when its share of the mode shape is above this (balanced coordinates).
_SHARE = 1e-6
_PSD_TOL = 1e-10  # rounding allowed on the correlation matrices of the intensities


class NotDetectableError(RiccatiError):
    """(C, A) is not detectable: a mode that does not decay by itself is invisible to the sensors."""


@dataclass(frozen=True)
class KalmanResult:
    """A stationary Kalman filter: x_hat' = A x_hat + B u + L (y - C x_hat - D u).

    Attributes
    ----------
    L : ndarray, shape (*S, n, p)
        Filter gain (P C^T + G S) V^-1; NaN for failed members.
    P : ndarray, shape (*S, n, n)
        Steady covariance of the estimation error (the filter Riccati solution); NaN for failed members.
    A, C : ndarray
        The plant, kept to form the error dynamics A - L C.
    residual : ndarray, shape S
        Relative residual of the dual Riccati equation (:func:`~.care.care_residual`).
    outcome : BatchOutcome
        Which members failed and why.
    G, W, V, S : ndarray
        The noise model, as broadcast.
    """

    L: np.ndarray
    P: np.ndarray
    A: np.ndarray
    C: np.ndarray
    residual: np.ndarray
    outcome: BatchOutcome | None = None
    G: np.ndarray | None = field(default=None, repr=False)
    W: np.ndarray | None = field(default=None, repr=False)
    V: np.ndarray | None = field(default=None, repr=False)
    S: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if self.outcome is None:
            object.__setattr__(self, "outcome", BatchOutcome.none(np.shape(self.residual)))

    @property
    def A_est(self) -> np.ndarray:
        """Estimation-error dynamics A - L C (e' = (A - L C) e + G w - L v)."""
        return self.A - self.L @ self.C

    @cached_property
    def poles(self) -> np.ndarray:
        """Eigenvalues of A - L C, shape (*S, n) (NaN for failed members)."""
        Ae = self.A_est
        ok = np.isfinite(Ae).all(axis=(-1, -2))
        out = np.full(Ae.shape[:-1], np.nan, dtype=complex)
        out[ok] = np.linalg.eigvals(Ae[ok])
        return out


def _describe_states(weights: np.ndarray, names) -> str:
    """The states where the mode shape has a share above _SHARE, by name (or index)."""
    share = weights / max(weights.max(), np.finfo(float).tiny)
    idx = [int(j) for j in np.flatnonzero(share > _SHARE)]
    label = (lambda j: str(names[j])) if names is not None else (lambda j: f"state {j}")
    return ", ".join(label(j) for j in idx)


def _unseen_modes_one(A: np.ndarray, C: np.ndarray) -> list:
    """(eigenvalue, share of every state) of the critical modes of one member that C does not see."""
    n = A.shape[-1]
    lam = np.linalg.eigvals(A)
    size = np.abs(A).max()
    critical = (lam.real >= -_CRITICAL * np.abs(lam)) | (np.abs(lam) <= 1e3 * np.finfo(float).eps * size)
    if not critical.any():
        return []
    t = _osborne(A[None])[0]  # A_b = diag(t)^-1 A diag(t), powers of two
    Ab = A / t[:, None] * t[None, :]
    Cb = C * t[None, :]
    norms = np.sqrt((Cb**2).sum(axis=-1))
    Cb = Cb[norms > 0] / norms[norms > 0, None]  # a row of zeros (a sensor of u only) sees nothing
    scale = max(np.linalg.norm(Ab, 2), np.finfo(float).tiny)
    out: list = []
    for value in lam[critical & (lam.imag >= 0)]:  # one of each conjugate pair
        if any(abs(value - seen) <= 1e-6 * max(abs(value), scale * 1e-6) for seen, _ in out):
            continue  # a repeated eigenvalue: its whole null space is taken below at once
        M = np.concatenate([(Ab - value * np.eye(n)) / scale, Cb.astype(complex)], axis=0)
        _, s, vh = np.linalg.svd(M)
        null = s <= _RANK_RTOL * max(s[0], 1.0)
        if null.any():
            out.append((complex(value), np.abs(vh[null]).max(axis=0)))
    return out


def undetectable_modes(A, C) -> list:
    """The modes of (C, A) that do not decay by themselves and that C does not see.

    Parameters
    ----------
    A : array_like, shape (n, n)
    C : array_like, shape (p, n)

    Returns
    -------
    list of (complex, ndarray)
        For every such mode (one of each complex pair): its eigenvalue lambda
        (Re lambda >= -1e-8 |lambda|) and the share of each state in its shape
        (|z_j| / max |z|, in balanced coordinates, shape (n,)).  Empty when
        (C, A) is detectable.
    """
    A = _array("A", A, 2)
    n = _square("A", A)
    C = _array("C", C, 2)
    if A.ndim != 2 or C.ndim != 2 or C.shape[-1] != n:
        raise ValueError(f"A must be (n, n) and C (p, n) with n = {n}; got A {A.shape} and C {C.shape}")
    return [(lam, share / max(share.max(), np.finfo(float).tiny)) for lam, share in _unseen_modes_one(A, C)]


def _correlation(M: np.ndarray) -> np.ndarray:
    """D^-1 M D^-1 with D = sqrt(|diag M|) (1 where the diagonal is zero): free of the variables' units."""
    d = np.abs(np.diagonal(M, axis1=-2, axis2=-1))
    s = np.where(d > 0, np.sqrt(np.where(d > 0, d, 1.0)), 1.0)
    return M / s[..., :, None] / s[..., None, :]


def _asymmetric(M: np.ndarray) -> np.ndarray:
    R = _correlation(M)
    return np.abs(R - _transpose(R)).max(axis=(-1, -2), initial=0.0) > _PSD_TOL


def _validate(A, G, C, W, V, S) -> tuple:
    """Shapes and types (raised); the broadcast flat stacks, the batch shape and the verdicts so far."""
    A = _array("A", A, 2, finite=False)
    n = _square("A", A)
    G = _input_matrix("G", G, n, "q", finite=False)
    q = G.shape[-1]
    C = _array("C", C, 2, finite=False)
    if C.shape[-1] != n or C.shape[-2] == 0:
        raise ValueError(f"C must have shape (..., p, {n}) with p >= 1 sensors, to match the {n} states of A; "
                         f"got {C.shape}")
    p = C.shape[-2]
    S = np.zeros(G.shape[:-2] + (q, p)) if S is None else _array("S", S, 2, finite=False)
    if S.shape[-2:] != (q, p):
        raise ValueError(f"S must have shape (..., {q}, {p}): the cross intensity E[w v^T] of the {q} process "
                         f"and {p} sensor noises; got {S.shape}")
    # the intensities by the one rule; NaN, inf and negative members are judged per member below
    batch = _batch(A, G, C, S)
    W = _read_intensity(W, q, batch, per_member=True)
    V = _read_intensity(V, p, batch, name="V", per_member=True)
    given = {"A": A, "G": G, "C": C, "W": W, "V": V, "S": S}
    named, shape = _broadcast(given, dict.fromkeys(given, 2))
    verdicts = _Verdicts(shape)
    for name, value in given.items():
        verdicts.add(_nonfinite(value, 2), ValueError, f"{name} must be finite; it has NaN or inf{{at}}")
    flat = {k: np.ascontiguousarray(v).reshape((-1,) + v.shape[-2:]) for k, v in named.items()}
    return flat, shape, verdicts


def _check_intensities(flat: dict, verdicts: _Verdicts) -> None:
    """W, V symmetric; V positive definite; [[W, S], [S^T, V]] positive semidefinite (correlation coordinates)."""
    shape = verdicts.shape
    W, V, S = flat["W"], flat["V"], flat["S"]
    ok = np.isfinite(W).all(axis=(-1, -2)) & np.isfinite(V).all(axis=(-1, -2)) & np.isfinite(S).all(axis=(-1, -2))
    zero = lambda M: np.where(ok[:, None, None], M, 0.0)
    W, V, S = zero(W), zero(V), zero(S)
    verdicts.add(_asymmetric(W).reshape(shape), ValueError, "W (process noise intensity) must be symmetric{at}")
    verdicts.add(_asymmetric(V).reshape(shape), ValueError, "V (sensor noise intensity) must be symmetric{at}")
    Vs = (V + _transpose(V)) / 2
    low_V = np.linalg.eigvalsh(_correlation(Vs))[:, 0]
    no_noise = (np.diagonal(Vs, axis1=-2, axis2=-1) <= 0).any(axis=-1)
    verdicts.add(((low_V <= 0) | no_noise).reshape(shape), ValueError,
                 "V (sensor noise intensity) must be positive definite: every sensor needs noise of its own "
                 "(a noise-free sensor makes the filter singular){at}")
    J = np.block([[(W + _transpose(W)) / 2, S], [_transpose(S), Vs]])
    low = np.linalg.eigvalsh(_correlation(J))[:, 0]
    verdicts.add((low < -_PSD_TOL).reshape(shape), ValueError,
                 "the joint noise intensity [[W, S], [S^T, V]] must be positive semidefinite (a covariance); it "
                 "is not{at}: the cross intensity S is larger than W and V allow")


def _check_detectable(flat: dict, verdicts: _Verdicts, state_names) -> None:
    """Refuse, member by member, the critical modes the sensors do not see (named by eigenvalue and states)."""
    A, C = flat["A"], flat["C"]
    todo = np.flatnonzero(~verdicts.failed.reshape(-1))
    if not todo.size:
        return
    lam = np.linalg.eigvals(A[todo])
    size = np.abs(A[todo]).max(axis=(-1, -2))[:, None]
    critical = ((lam.real >= -_CRITICAL * np.abs(lam)) | (np.abs(lam) <= 1e3 * np.finfo(float).eps * size)).any(-1)
    for i in todo[critical]:
        unseen = _unseen_modes_one(A[i], C[i])
        if not unseen:
            continue
        lam_i, share = unseen[0]
        mask = np.zeros(verdicts.failed.size, dtype=bool)
        mask[i] = True
        re = 0.0 if abs(lam_i.real) <= 1e-10 * abs(lam_i) else lam_i.real  # an undamped mode: Re is rounding
        value = f"{re:.4g}" if lam_i.imag == 0 else f"{re:.4g} +/- {abs(lam_i.imag):.4g}j"
        more = f" ({len(unseen) - 1} more such mode{'s' if len(unseen) > 2 else ''})" if len(unseen) > 1 else ""
        states = _describe_states(share, state_names).replace("{", "{{").replace("}", "}}")
        template = ("(C, A) must be detectable: the sensors cannot see the mode at eigenvalue "
                    f"{value} (it does not decay by itself){{at}}; it lives in {states}{more}: "
                    "measure an output that involves it")
        verdicts.add(mask.reshape(verdicts.shape), NotDetectableError, template)


_DUAL = ("the filter Riccati equation A P + P A^T - (P C^T + G S) V^-1 (C P + S^T G^T) + G W G^T = 0, "
         "solved as the dual LQR problem (A -> A^T, B -> C^T, Q -> G W G^T, R -> V, N -> G S)")


def _solve(flat: dict, verdicts: _Verdicts, rtol: float) -> tuple:
    """P and the residual of the members left (NaN elsewhere); failures of the dual CARE recorded."""

    A, G, C, W, V, S = (flat[k] for k in "AGCWVS")
    b, n = A.shape[0], A.shape[-1]
    P = np.full((b, n, n), np.nan)
    res = np.full(b, np.nan)
    todo = np.flatnonzero(~verdicts.failed.reshape(-1))
    if not todo.size:
        return P, res
    Gt = _transpose(G[todo])
    Q = G[todo] @ ((W[todo] + _transpose(W[todo])) / 2) @ Gt
    with _quiet_members():
        Pt, rt, outcome = solve_care(_transpose(A[todo]), _transpose(C[todo]), (Q + _transpose(Q)) / 2,
                                     (V[todo] + _transpose(V[todo])) / 2, G[todo] @ S[todo], rtol=rtol,
                                     errors="nan", return_residual=True, return_outcome=True)
    P[todo], res[todo] = Pt, rt
    by_reason: dict = {}
    for key, why in outcome.reasons.items():
        by_reason.setdefault(why, []).append(todo[key[0]])
    for why, rows in by_reason.items():
        mask = np.zeros(b, dtype=bool)
        mask[rows] = True
        text = why.replace("{", "{{").replace("}", "}}")
        verdicts.add(mask.reshape(verdicts.shape), RiccatiError, f"{_DUAL}{{at}}: {text}")
    return P, res


def lqe(A, G, C, W, V, S=None, *, rtol: float = 1e-10, errors: str = "raise",
        state_names=None) -> KalmanResult:
    """Stationary Kalman filter gain L for a batch of plants (python-control's and MATLAB's ``lqe``).

    Parameters
    ----------
    A : array_like, shape (*S, n, n)
    G : array_like, shape (*S, n, q)
        Process-noise input matrix (x' = A x + B u + G w).
    C : array_like, shape (*S, p, n)
        Sensors (y = C x + D u + v, p >= 1); D u is known and plays no part.
    W : float, array_like of shape (*S,), or IntensityMatrix of shape (*S, q, q)
        Two-sided intensity of w, read by the runtime's one rule
        (:mod:`avabsorber.numerics.intensity`): a number or a plain array is
        a scalar intensity per batch member times the identity on the q
        noises, a matrix is passed as ``intensity_matrix(M)`` (symmetric
        positive semidefinite).  With q > 1 a plain W whose last two axes
        are q x q (axes the batch of A, G, C and S does not have) is refused
        as ambiguous.
    V : float, array_like of shape (*S,), or IntensityMatrix of shape (*S, p, p)
        Two-sided intensity of the sensor noise v, by the same rule (a scalar
        per member is the same intensity on every sensor); positive definite.
    S : array_like, shape (*S, q, p), optional
        Cross intensity E[w v^T] (zero if omitted).
    rtol : float
        Largest accepted relative residual of the dual Riccati equation.
    errors : {"raise", "nan"}
        ``"raise"``: a member without a stabilising filter raises naming its
        batch index; ``"nan"``: its L and P are NaN, ``outcome`` says why and
        one :class:`~avabsorber.numerics.outcome.BatchMemberWarning` is issued.
    state_names : sequence of str, optional
        Names of the n states for the messages (indices otherwise).

    Returns
    -------
    KalmanResult
        ``L``, ``P`` (the error covariance), the residual and the outcome.

    Raises
    ------
    ValueError
        Bad shapes or types; non-finite data; W, V not symmetric; V not
        positive definite; the joint intensity not positive semidefinite.
    NotDetectableError
        A mode with Re(lambda) >= 0 that C does not see, named by its
        eigenvalue and the states it lives in.
    RiccatiError
        No accurate stabilising solution of the dual Riccati equation for
        another reason (its message is the dual LQR problem's).
    """
    errors = _check_errors(errors)
    rtol = _real_option("rtol", rtol)
    flat, shape, verdicts = _validate(A, G, C, W, V, S)
    n = flat["A"].shape[-1]
    if state_names is not None:
        state_names = tuple(state_names)
        if len(state_names) != n:
            raise ValueError(f"state_names must name the {n} states of A; got {len(state_names)} names")
    _check_intensities(flat, verdicts)
    _check_detectable(flat, verdicts, state_names)
    P, res = _solve(flat, verdicts, rtol)
    outcome = verdicts.finish("lqe", errors)
    C, G, V, Sx = flat["C"], flat["G"], flat["V"], flat["S"]
    with np.errstate(invalid="ignore"):
        L = _transpose(np.linalg.solve(np.where(outcome.failed.reshape(-1)[:, None, None], np.eye(V.shape[-1]), V),
                                       C @ P + _transpose(G @ Sx)))
    L[outcome.failed.reshape(-1)] = np.nan
    full = lambda M: M.reshape(shape + M.shape[-2:])
    return KalmanResult(L=full(L), P=full(P), A=full(flat["A"]), C=full(C), residual=res.reshape(shape),
                        outcome=outcome, G=full(G), W=full(flat["W"]), V=full(V), S=full(Sx))
