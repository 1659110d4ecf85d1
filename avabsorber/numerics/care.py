"""Batched continuous-time algebraic Riccati equations (CARE).

Solves (paper eq. 15)

    A^T P + P A - (P B + N) R^-1 (B^T P + N^T) + Q = 0

for the stabilising P (A - B R^-1 (B^T P + N^T) Hurwitz), for stacks of
small problems.  As SciPy's ``solve_continuous_are``, Q need only be
symmetric (indefinite Q is allowed) and R symmetric positive definite; the
LQR conditions (Q - N R^-1 N^T positive semidefinite) belong to
:func:`~avabsorber.numerics.lqr.lqr`.

Method for a single design (arguments without batch axes; ``_solve_small``):
the ordered Schur form of the balanced Hamiltonian (``_schur``), kept when
its units-free residual is small and its closed loop is proved Hurwitz; else,
and for every batch, per member and all members together:

1. the structure-preserving doubling algorithm (``_sda``) on the
   given coordinates (inputs equilibrated);
2. the residual (:func:`care_residual`, itself units-free: the verdict
   "solved" does not depend on the units of states, inputs or cost);
   members above 1e-13 get Newton steps (``_refine``);
3. members still above ``rtol`` (or where the SDA failed) are solved again
   in balanced coordinates (``_balance``: states, inputs and cost
   rescaled by powers of two, so what follows is the same in any units):
   SDA, Newton, then SciPy and Newton again;
4. members left above ``rtol`` are diagnosed (``_stabilisability``) and
   raise (``errors="raise"``) or come back as NaN (``errors="nan"``).
   There is no check before solving; every solution kept has a closed loop
   proved Hurwitz (``_refine._hurwitz``): the SDA's E_k -> 0 alone is
   not a certificate in floating point (see ``_drop_unstabilising``).
   A slow closed loop (``_axis._slow``) is kept only if no eigenvalue of
   the Hamiltonian is within rounding of the imaginary axis
   (``_axis._within_rounding``): else the problem has no stabilising
   solution to working precision, and whether a solver finds a "stable" one
   changes from one float of the data to the next (the absorber LQR without
   a stroke weight, rho3 = 0, whose cost sees the absorber stroke only
   through rounding errors).
"""

from __future__ import annotations

import numpy as np

from ._axis import _slow, _within_rounding
from ._balance import _input_scaling, _scale, _state_scaling, _unscale_P
from ._checks import (_array, _asymmetric, _broadcast, _flag, _fro, _input_matrix, _nonfinite,
                      _real_option, _square, _transpose)
from ._refine import (_care_error_estimate, _cayley_certified, _natural_scale, _refine, _rsolve, _scipy,
                      _stabilising)
from ._schur import _schur_care
from ._sda import _sda
from ._stabilisability import _diagnose
from ._parallel import _block, _check_workers, _map_chunks
from .outcome import _check_errors, _Verdicts

__all__ = ["RiccatiError", "NotStabilisableError", "solve_care", "care_residual", "care_error_estimate"]


class RiccatiError(ValueError):
    """No stabilising solution, or one that could not be found accurately."""


class NotStabilisableError(RiccatiError):
    """(A, B) is not stabilisable for some batch members."""


# Residual below which a solution is not refined further (a few ulps of the scaled terms).
_TARGET = 1e-13
# Members left above this (or above rtol) after the fast path are solved again in balanced
# coordinates and by SciPy, keeping the best: at least SciPy's accuracy.
_GOOD = 1e-12
# A single design (arguments without batch axes) is solved in Schur form first (_solve_small): one Schur
# factorisation costs less than the batched doubling's Python overhead (absorber, 250 us against 505 us).
# Batched calls always take the doubling, even with few members (per member 158 / 111 / 85 us in Schur form
# against 270 / 162 / 97 us at 2 / 4 / 8 members): then a member's result never depends on how a caller
# (a sweep's chunks, workers) splits its batch, bit for bit.
# Newton steps at most for the members of the balanced path (strongly non-normal closed loops, where
# the Lyapunov corrections are inexact and each step gains less than its quadratic rate).
_HARD_STEPS = 8


def care_residual(A, B, Q, R, N, P) -> np.ndarray:
    """Relative residual of eq. (15), per batch member (see ``_care_residual``).

    A, B, Q, R, N (N may be None) and P as in :func:`solve_care`, batch axes
    broadcasting; shape and type errors are named.  NaN where P is NaN (a
    member that ``errors="nan"`` failed).
    """
    return _care_residual(*_measured(A, B, Q, R, N, P))


def _measured(A, B, Q, R, N, P) -> tuple:
    """The arguments of the public measures, checked (types, shapes, finite data) and broadcast."""
    A = _array("A", A, 2)
    n = _square("A", A)
    B = _input_matrix("B", B, n, "m")
    m = B.shape[-1]
    Q, R = _array("Q", Q, 2), _array("R", R, 2)
    _square("Q", Q, n)
    _square("R", R, m)
    N = np.zeros(B.shape) if N is None else _array("N", N, 2)
    if N.shape[-2:] != (n, m):
        raise ValueError(f"N must have shape (..., {n}, {m}) to match A and B; got {N.shape}")
    P = _array("P", P, 2, finite=False)
    _square("P", P, n)
    named, _ = _broadcast(dict(A=A, B=B, Q=Q, R=R, N=N, P=P), dict.fromkeys("ABQRNP", 2))
    return tuple(named[k] for k in "ABQRNP")


def _care_residual(A, B, Q, R, N, P) -> np.ndarray:
    """Relative residual of eq. (15) in units-free coordinates, per batch member.

    With Res = A^T P + P A - K R^-1 K^T + Q, K = P B + N, and the diagonal
    D = diag(d) of ``_refine._natural_scale`` (each state measured by the size of
    its own terms),

        ||D Res D|| / (||D Q D|| + 2 ||D A^T P D|| + ||D K R^-1 K^T D||)

    in the Frobenius norm.  It does not change when states, inputs or the cost
    are rescaled by diagonal matrices, so neither does any verdict taken on it.
    The four norms are taken together, from one stack (a few numpy calls
    whatever the batch: this measure is most of the small-batch path's cost).
    """
    with np.errstate(all="ignore"):
        terms = _residual_terms(A, B, Q, R, N, P)
        res, Qb, PA, KRK = terms
        d = _natural_scale(A, Qb, P, KRK)
        terms *= d[..., :, None] * d[..., None, :]
        flat = terms.reshape(terms.shape[:-2] + (terms.shape[-1] ** 2,))
        r, q, pa, krk = np.sqrt(np.vecdot(flat, flat))
        return r / np.maximum(q + 2 * pa + krk, np.finfo(float).tiny)


def _residual_terms(A, B, Q, R, N, P) -> np.ndarray:
    """One stack (4, *batch, n, n) of Res(P), Q, P A and K R^-1 K^T (eq. 15): the terms the residual weighs."""
    PB = P @ B
    terms = np.empty((4,) + np.broadcast_shapes(PB.shape[:-2], A.shape[:-2], Q.shape[:-2]) + A.shape[-2:])
    res, Qb, PA, KRK = terms
    Qb[...] = Q
    np.matmul(P, A, out=PA)
    K = np.add(PB, N, out=PB)
    np.matmul(K, _rsolve(R, _transpose(K)), out=KRK)
    np.add(_transpose(PA), PA, out=res)
    res -= KRK
    res += Q
    return terms


def care_error_estimate(A, B, Q, R, N, P) -> np.ndarray:
    """First-order estimate of the relative error of P, per batch member (see ``_refine._care_error_estimate``).

    Arguments as in :func:`care_residual`; inf where the closed loop is not
    stable, NaN where P is NaN.
    """
    return _care_error_estimate(*_measured(A, B, Q, R, N, P))


def _validate(A, B, Q, R, N) -> tuple:
    """Shapes and types (always raised); returns the broadcast arrays (views) and the batch shape."""
    A = _array("A", A, 2, finite=False)
    n = _square("A", A)
    B = _input_matrix("B", B, n, "m", finite=False)
    m = B.shape[-1]
    if m == 0:
        raise ValueError(f"B has no columns (shape {B.shape}): the model has no control input to design")
    Q = _array("Q", Q, 2, finite=False)
    _square("Q", Q, n)
    R = _array("R", R, 2, finite=False)
    _square("R", R, m)
    N = np.zeros(B.shape[-2:]) if N is None else _array("N", N, 2, finite=False)
    if N.shape[-2:] != (n, m):
        raise ValueError(f"N must have shape (..., {n}, {m}) to match A and B; got {N.shape}")
    given = {"A": A, "B": B, "Q": Q, "R": R, "N": N}
    named, shape = _broadcast(given, dict.fromkeys(given, 2))
    return tuple(named[k] for k in "ABQRN"), shape


# What can go wrong with a member, in the order errors="raise" reports it: (error type, message
# template with {at} for the batch indices and {detail} for the worst detail, which detail is worst).
_KINDS = (
    (ValueError, "A must be finite; it has NaN or inf{at}", None),
    (ValueError, "B must be finite; it has NaN or inf{at}", None),
    (ValueError, "Q must be finite; it has NaN or inf{at}", None),
    (ValueError, "R must be finite; it has NaN or inf{at}", None),
    (ValueError, "N must be finite; it has NaN or inf{at}", None),
    (ValueError, "Q must be symmetric{at}", None),
    (ValueError, "R must be symmetric{at}", None),
    (ValueError, "R must be symmetric positive definite; it is not{at} (smallest eigenvalue {detail:.3g})", min),
    (ValueError, "Q - N R^-1 N^T must be positive semidefinite (the cost must be nonnegative); it is not{at} "
                 "(smallest eigenvalue {detail:.3g} in units-free coordinates)", min),
    (RiccatiError,
     "R is numerically zero relative to the state cost{at}: the cheap-control ratio ||B R^-1 B^T|| "
     "||Q - N R^-1 N^T|| / ||A||^2 is {detail:.1e} in balanced units, beyond the "
     f"{1 / np.finfo(float).eps ** 2:.0e} that double precision resolves; the cost scaling is out of range "
     "(weight the inputs more)", max),
    (RiccatiError, "R is numerically singular{at} (condition number {detail:.1e} with a unit diagonal, above "
                   "1/eps): the cost must weight every input direction", max),
    (NotStabilisableError,
     "(A, B) must be stabilisable; it is not{at}: an unstable mode cannot be moved by the actuator", None),
    (RiccatiError, "no stabilising solution of the Riccati equation{at}: its Hamiltonian has an eigenvalue on the "
                   "imaginary axis, or within rounding of it (with an LQR cost: (Q - N R^-1 N^T, A - B R^-1 N^T) "
                   "has an undetectable mode there, such as a state the cost sees only through rounding errors; "
                   "weight it)", None),
    (RiccatiError, "the Riccati equation could not be solved to rtol={rtol:g}{at} (relative residual {detail:.1e} "
                   "after Newton refinement and SciPy's solver): the problem is ill-conditioned; a larger rtol "
                   "accepts it", max),
    (RiccatiError, "no stabilising solution of the Riccati equation was found{at}: neither the doubling "
                   "algorithm nor SciPy's Schur method converged to one", None),
    (RiccatiError, "the Riccati equation could not be solved to rtol={rtol:g}{at}: R is near-singular relative "
                   "to its own scale (its eigenvalues span a ratio of {detail:.1e}), so B R^-1 B^T is dominated by "
                   "the cheapest input direction and the rest of the problem is lost in its rounding; weight the "
                   "inputs more evenly, or a larger rtol accepts it", max),
)
# codes (1-based positions in _KINDS) of the checks before solving and of the diagnoses after
_FINITE, _QSYM, _RSYM, _RPD, _COST = 1, 6, 7, 8, 9
_DIAGNOSES = dict(zip(("scale", "R", "stabilisable", "axis", "accuracy", "none", "R spread"), range(10, 17)))


def _verdicts(code: np.ndarray, detail: np.ndarray, shape: tuple, rtol: float) -> _Verdicts:
    """Per-member codes (0: solved) and details as verdicts, kind by kind in the order of ``_KINDS``.

    Messages are built here, from the whole batch: they do not depend on how it was split.
    """
    verdicts = _Verdicts(shape)
    code = code.reshape(shape)
    for k in np.unique(code[code > 0]):
        error, template, worst = _KINDS[k - 1]
        mask = code == k
        value = float(worst(detail.reshape(shape)[mask])) if worst is not None else np.nan
        verdicts.add(mask, error, template.format(at="{at}", detail=value, rtol=rtol))
    return verdicts


def _checked(A, B, Q, R, N, lqr: bool) -> tuple:
    """(code, detail) of the value checks of one block: finite, Q and R symmetric, R > 0, and for an LQR cost
    Q - N R^-1 N^T >= 0.  A member keeps its first failure and is not checked further."""
    b = A.shape[0]
    code = np.zeros(b, dtype=np.int8)
    detail = np.full(b, np.nan)
    if not _plainly_valid(A, B, Q, R, N):  # a member fails or is symmetric only to a tolerance: member by member
        for k, M in enumerate((A, B, Q, R, N)):
            code[(code == 0) & _nonfinite(M, 2)] = _FINITE + k
        code[(code == 0) & _asymmetric(Q)] = _QSYM
        code[(code == 0) & _asymmetric(R)] = _RSYM
    live = np.flatnonzero(code == 0)
    if live.size:
        Rl = R if live.size == b else R[live]
        smallest = Rl[:, 0, 0] if Rl.shape[-1] == 1 else np.linalg.eigvalsh(Rl)[:, 0]
        bad = ~(smallest > 0)
        code[live[bad]], detail[live[bad]] = _RPD, smallest[bad]
    if lqr:
        live = np.flatnonzero(code == 0)
        if live.size:
            low = _cost_low(Q[live], R[live], N[live])
            bad = np.isfinite(low)
            code[live[bad]], detail[live[bad]] = _COST, low[bad]
    return code, detail


def _plainly_valid(A, B, Q, R, N) -> bool:
    """Every member finite, with Q and R exactly symmetric: then no member fails these checks.

    One test of the whole block (a handful of numpy calls, not a few per check
    and member); when it fails, ``_checked`` runs the per-member checks,
    so the verdicts are the same either way.
    """
    return (all(np.isfinite(M).all() for M in (A, B, Q, R, N))
            and bool((Q == _transpose(Q)).all()) and bool((R == _transpose(R)).all()))


def _cost_low(Q, R, N) -> np.ndarray:
    """Where Q - N R^-1 N^T is not positive semidefinite (to 1e-10, units-free): its smallest eigenvalue; else inf.

    The congruence D (Q - N R^-1 N^T) D with D making the diagonal of D Q D one
    keeps the sign of every eigenvalue; a batched Cholesky of the shifted
    matrix certifies the block, eigenvalues only when it fails.
    """
    H = Q - N @ _rsolve(R, _transpose(N))
    H = (H + _transpose(H)) / 2
    diag = np.abs(np.diagonal(Q, axis1=-2, axis2=-1))
    d = np.where(diag > 0, 1.0 / np.sqrt(np.where(diag > 0, diag, 1.0)), 1.0)
    Hs = H * d[:, :, None] * d[:, None, :]
    tol = 1e-10 * np.maximum(_fro(Hs), np.finfo(float).tiny)
    out = np.full(H.shape[0], np.inf)
    try:
        np.linalg.cholesky(Hs + tol[:, None, None] * np.eye(H.shape[-1]))
        return out
    except np.linalg.LinAlgError:
        pass
    low = np.linalg.eigvalsh(Hs)[:, 0]
    bad = low < -tol
    out[bad] = low[bad]
    return out


def _care_chunk(A, B, Q, R, N, rtol: float, lqr: bool, small: bool = False) -> tuple:
    """One block of a batch, start to end: (P, residual, code, detail, G or None).

    Checks values, solves the members that pass and diagnoses those it
    cannot solve (codes of ``_KINDS``); NaN where a member failed.  A
    module-level function of arrays only, so worker processes can run it.
    ``small``: the call is a single design (no batch axes), first solved by
    ``_solve_small``.
    """
    b, n, m = B.shape
    A, B, Q, R, N = (np.ascontiguousarray(M) for M in (A, B, Q, R, N))
    code, detail = _checked(A, B, Q, R, N, lqr)
    P = np.full((b, n, n), np.nan)
    res = np.full(b, np.nan)
    idx = np.flatnonzero(code == 0)
    if idx.size:
        sub = (A, B, Q, R, N) if idx.size == b else (A[idx], B[idx], Q[idx], R[idx], N[idx])
        Pm, rm, codes, details = (_solve_small if small else _solve_flat)(*sub, rtol)
        code[idx], detail[idx] = codes, details
        _blame_spread_R(R, code, detail)
        keep = codes == 0
        P[idx[keep]], res[idx[keep]] = Pm[keep], rm[keep]
    G = None
    if lqr:
        with np.errstate(invalid="ignore"):
            G = _rsolve(R, _transpose(P @ B + N))
    return P, res, code, detail, G


# Ratio of R's largest to smallest eigenvalue above which a member that could not be solved accurately (or whose
# stability rounding decides) is blamed on R.  Taken on the user's R: the solver works with inputs scaled to a
# unit diagonal of R, where R = diag(1, 1e-14) is the identity, but the spread is what makes B R^-1 B^T one
# input direction's and lets the others drown in its rounding.
_R_SPREAD = 1e10


def _blame_spread_R(R, code, detail) -> None:
    """Re-code the "accuracy" and "axis" failures whose R spreads its eigenvalues beyond ``_R_SPREAD``; in place."""
    idx = np.flatnonzero((code == _DIAGNOSES["accuracy"]) | (code == _DIAGNOSES["axis"]))
    if idx.size == 0 or R.shape[-1] == 1:
        return
    w = np.linalg.eigvalsh(R[idx])
    with np.errstate(all="ignore"):
        spread = w[:, -1] / w[:, 0]
    hit = spread > _R_SPREAD
    code[idx[hit]], detail[idx[hit]] = _DIAGNOSES["R spread"], spread[hit]


def _run(A, B, Q, R, N, shape: tuple, rtol: float, lqr: bool, workers) -> tuple:
    """The batch block by block (``_parallel._map_chunks``): (P, res, G or None, verdicts), flat."""
    b = int(np.prod(shape))
    n, m = B.shape[-2:]
    P, res = np.empty((b, n, n)), np.empty(b)
    code, detail = np.empty(b, dtype=np.int8), np.empty(b)
    G = np.empty((b, m, n)) if lqr else None
    named = (A, B, Q, R, N)

    # the path is chosen from the call, never per chunk: the same results for any number of workers
    small = shape == ()

    def inputs(part: slice) -> tuple:
        return tuple(_block(M, shape, part) for M in named) + (rtol, lqr, small)

    def write(part: slice, out: tuple) -> None:
        P[part], res[part], code[part], detail[part] = out[:4]
        if lqr:
            G[part] = out[4]

    _map_chunks(_care_chunk, inputs, write, b, workers)
    return P, res, G, _verdicts(code, detail, shape, rtol)


def _options(rtol, errors, workers=None, **flags) -> tuple:
    errors = _check_errors(errors)
    rtol = _real_option("rtol", rtol)
    return (rtol, errors, _check_workers(workers)) + tuple(_flag(k, v) for k, v in flags.items())


def solve_care(A, B, Q, R, N=None, *, rtol: float = 1e-10, errors: str = "raise",
               return_residual: bool = False, return_outcome: bool = False, workers: int | None = None):
    """Stabilising solution P of eq. (15) for a batch of systems.

    Parameters
    ----------
    A : array_like, shape (*S, n, n)
    B : array_like, shape (*S, n, m)
    Q : array_like, shape (*S, n, n)
        Symmetric (it may be indefinite, as in SciPy).
    R : array_like, shape (*S, m, m)
        Symmetric positive definite.
    N : array_like, shape (*S, n, m), optional
        Cross weight (SciPy's ``s``); zero if omitted.
    rtol : float
        Largest accepted relative residual (see :func:`care_residual`).
    errors : {"raise", "nan"}
        ``"raise"``: members without an accurate stabilising solution raise,
        naming their batch indices.  ``"nan"``: those members are NaN (P and
        residual), the others are solved, and one
        :class:`~avabsorber.numerics.outcome.BatchMemberWarning` is issued.
        Shape and type errors raise either way.
    return_residual : bool
        Also return the residual of every member.
    return_outcome : bool
        Also return the :class:`~avabsorber.numerics.outcome.BatchOutcome`
        (which members failed, and why).
    workers : int, optional
        Processes to use, the caller included, as in ``scipy.fft``: a
        negative value counts back from the number of cores (-1: all).  A
        process pool imports the caller's main module, so a script that asks
        for processes needs the ``if __name__ == "__main__":`` guard.  By
        default (None) every core is used for batches of at least 4096
        members, through threads, which any program can use; else one.
        The results are the same for any number or kind of workers.

    Returns
    -------
    P : ndarray, shape (*S, n, n)
    residual : ndarray, shape S
        Only with ``return_residual``.
    outcome : BatchOutcome
        Only with ``return_outcome``; last.

    Raises
    ------
    ValueError
        Bad shapes, non-finite entries, Q or R not symmetric, R not positive
        definite, naming the argument and batch indices.
    NotStabilisableError
        (A, B) not stabilisable, naming the batch indices.
    RiccatiError
        No accurate stabilising solution for another reason (a Hamiltonian
        eigenvalue on the imaginary axis, R numerically singular or zero
        relative to the state cost, an ill-conditioned member above
        ``rtol``), naming the batch indices.

    Notes
    -----
    A small residual does not imply an accurate P on ill-conditioned
    problems; :func:`care_error_estimate` estimates the error of P.  The
    batch is checked, solved and measured block by block, so the memory
    used beyond the result stays bounded whatever the batch size.
    """
    rtol, errors, workers, return_residual, return_outcome = _options(
        rtol, errors, workers, return_residual=return_residual, return_outcome=return_outcome)
    (A, B, Q, R, N), shape = _validate(A, B, Q, R, N)
    P, res, _, verdicts = _run(A, B, Q, R, N, shape, rtol, False, workers)
    outcome = verdicts.finish("solve_care", errors)
    n = A.shape[-1]
    P, res = P.reshape(shape + (n, n)), res.reshape(shape)
    out = (P,) + ((res,) if return_residual else ()) + ((outcome,) if return_outcome else ())
    return out[0] if len(out) == 1 else out


def _hamiltonian(A, B, Q, R, N) -> tuple:
    """Cross term removed: A - B R^-1 N^T, G = B R^-1 B^T, H = Q - N R^-1 N^T (symmetrised)."""
    Ri_NT = _rsolve(R, _transpose(N))
    G = B @ _rsolve(R, _transpose(B))
    H = Q - N @ Ri_NT
    return A - B @ Ri_NT, (G + _transpose(G)) / 2, (H + _transpose(H)) / 2


def _solve_flat(A, B, Q, R, N, rtol) -> tuple:
    """(P, residual, code, detail) for flat stacks; code 0 where solved, else a diagnosis of ``_KINDS``.

    The fast path runs the SDA in the user's state coordinates; members it
    leaves above ``rtol`` (the verdict is units-free: :func:`care_residual`)
    are solved again in balanced coordinates, where every later decision is
    taken.
    """
    b, n, m = B.shape
    code, detail = np.zeros(b, dtype=np.int8), np.full(b, np.nan)
    with np.errstate(all="ignore"):
        A, B, Q, R, N = _scale(A, B, Q, R, N, np.ones((b, n)), _input_scaling(R))
        P, ok = _sda(*_hamiltonian(A, B, Q, R, N))
        res = np.full(b, np.inf)
        res[ok] = _care_residual(A[ok], B[ok], Q[ok], R[ok], N[ok], P[ok])
    _drop_unstabilising(A, B, Q, R, N, P, res)
    _refine(A, B, Q, R, N, P, res, _TARGET, _care_residual)
    hard = np.flatnonzero(~(res <= min(rtol, _GOOD)))
    if hard.size:
        P[hard], res[hard], code[hard], detail[hard] = _solve_balanced(
            A[hard], B[hard], Q[hard], R[hard], N[hard], P[hard], res[hard], rtol)
    return P, res, code, detail


def _solve_small(A, B, Q, R, N, rtol) -> tuple:
    """(P, residual, code, detail) as ``_solve_flat``, for a single design (written for a few members).

    The ordered Schur form of the balanced Hamiltonian (``_schur``), one
    member at a time.  A member is kept when its units-free residual is at
    most min(rtol, 1e-12) (Newton steps, ``_refine._refine``, above
    1e-13, as on the batched path) and its closed loop is proved Hurwitz in
    the balanced coordinates (``_refine._cayley_certified``) and, if it
    is slow (``_axis._slow`` of the Schur form's stable eigenvalues),
    stable to working precision (``_axis._within_rounding``: the test
    of the batched path, ``_refine._stabilising``); every other member
    is solved by ``_solve_flat``, which also diagnoses it.
    """
    b, n, m = B.shape
    with np.errstate(all="ignore"):
        Ah, G, H = _hamiltonian(A, B, Q, R, N)
        P, d, g, ok, lam = _schur_care(Ah, G, H)
        # a slow closed loop counts only if stable to working precision (as on the batched path, _stabilising)
        slow = np.flatnonzero(ok & _slow(lam))
        if slow.size:
            ok[slow[_within_rounding(A[slow], B[slow], Q[slow], R[slow], N[slow])]] = False
        res = np.full(b, np.inf)
        good = np.zeros(b, dtype=bool)
        idx = np.flatnonzero(ok)
        if idx.size:
            sub = (A, B, Q, R, N) if idx.size == b else (A[idx], B[idx], Q[idx], R[idx], N[idx])
            Pi, di, gi = (P, d, g) if idx.size == b else (P[idx], d[idx], g[idx])
            res[idx] = _care_residual(*sub, Pi)
            # the closed loop in the balanced coordinates, D^-1 Acl D
            Acl = sub[0] - sub[1] @ _rsolve(sub[3], _transpose(Pi @ sub[1] + sub[4]))
            good[idx] = _cayley_certified(Acl * (di[:, None, :] / di[:, :, None]), gi)
    refine = np.flatnonzero(good & ~(res <= _TARGET))
    if refine.size:
        Pr, rr = P[refine], res[refine]
        _refine(A[refine], B[refine], Q[refine], R[refine], N[refine], Pr, rr, _TARGET, _care_residual)
        P[refine], res[refine] = Pr, rr
    code, detail = np.zeros(b, dtype=np.int8), np.full(b, np.nan)
    rest = np.flatnonzero(~(good & (res <= min(rtol, _GOOD))))
    if rest.size:
        P[rest], res[rest], code[rest], detail[rest] = _solve_flat(A[rest], B[rest], Q[rest], R[rest], N[rest], rtol)
    return P, res, code, detail


def _drop_unstabilising(A, B, Q, R, N, P, res) -> None:
    """res = inf (no candidate) where a finite-residual P does not stabilise the closed loop; in place.

    The SDA's own test (E_k -> 0) is not a certificate in floating point: on
    a mode on the imaginary axis that the input cannot move and the cost does
    not see, the exact solutions form a family P + alpha P_mode (none
    stabilising); H_k grows like 2^k along it until rounding swamps the mode,
    E_k then collapses and a P with a tiny residual comes out.  Every
    candidate is therefore checked (``_refine._hurwitz``, a cheap
    certificate with eigenvalues as the fallback).
    """
    idx = np.flatnonzero(np.isfinite(res))
    if idx.size:
        res[idx[~_stabilising(A[idx], B[idx], Q[idx], R[idx], N[idx], P[idx])]] = np.inf


def _solve_balanced(A, B, Q, R, N, P0, res0, rtol) -> tuple:
    """The hard members: balanced SDA, Newton, SciPy, Newton; then the diagnosis of the rest.

    ``P0`` and ``res0`` are the fast path's candidates; the best solution of each member is kept.
    """
    b, n, m = B.shape
    with np.errstate(all="ignore"):
        d = _state_scaling(*_hamiltonian(A, B, Q, R, N))
        A, B, Q, R, N = _scale(A, B, Q, R, N, d, np.ones((b, m)))
        Ah, G, H = _hamiltonian(A, B, Q, R, N)
        P, ok = _sda(Ah, G, H)
        res = np.full(b, np.inf)
        res[ok] = _care_residual(A[ok], B[ok], Q[ok], R[ok], N[ok], P[ok])
    _drop_unstabilising(A, B, Q, R, N, P, res)
    with np.errstate(all="ignore"):
        earlier = res0 < res
        P[earlier], res[earlier] = (P0 * d[:, :, None] * d[:, None, :])[earlier], res0[earlier]
    # the few hard members may take more Newton steps (each must still halve the residual)
    _refine(A, B, Q, R, N, P, res, _TARGET, _care_residual, steps=_HARD_STEPS)
    _try_scipy(A, B, Q, R, N, P, res, np.flatnonzero(~(res <= min(rtol, _GOOD))))
    bad = ~(res <= rtol)
    # a candidate counts as "found but inaccurate" only with a stable closed loop
    candidate = np.where(bad & np.isfinite(res), res, np.inf)
    idx = np.flatnonzero(np.isfinite(candidate))
    candidate[idx[~_stabilising(A[idx], B[idx], Q[idx], R[idx], N[idx], P[idx])]] = np.inf
    code, detail = _failures(bad, A, B, Q, R, N, Ah, G, H, candidate)
    return _unscale_P(P, d), res, code, detail


def _try_scipy(A, B, Q, R, N, P, res, idx) -> None:
    """SciPy's solution for members ``idx`` where it is better, then Newton steps; in place.

    SciPy solves one member at a time; its candidates are measured,
    certified and refined together (per member, that bookkeeping cost more
    than SciPy's own solve).
    """
    if idx.size == 0:
        return
    Ps = np.full((idx.size,) + P.shape[1:], np.nan)
    for k, i in enumerate(idx):
        Ps[k] = _scipy(A[i], B[i], Q[i], R[i], N[i])
    sub = tuple(M[idx] for M in (A, B, Q, R, N))
    with np.errstate(all="ignore"):
        rs = _care_residual(*sub, Ps)
    better = rs < res[idx]  # NaN (SciPy found nothing) is never better
    sel = np.flatnonzero(better)
    better[sel] = _stabilising(*(M[sel] for M in sub), Ps[sel])
    P[idx[better]], res[idx[better]] = Ps[better], rs[better]
    Pi, ri = P[idx], res[idx]
    _refine(*sub, Pi, ri, _TARGET, _care_residual, steps=_HARD_STEPS)
    P[idx], res[idx] = Pi, ri


def _failures(bad, A, B, Q, R, N, Ah, G, H, res) -> tuple:
    """Diagnose the members in ``bad``: (code, detail) per member (code 0 where not bad)."""
    code, detail = np.zeros(bad.shape, dtype=np.int8), np.full(bad.shape, np.nan)
    idx = np.flatnonzero(bad)
    diagnoses = _diagnose(A[idx], B[idx], Q[idx], R[idx], N[idx], Ah[idx], G[idx], H[idx], res[idx])
    for i, (category, value) in zip(idx, diagnoses):
        code[i] = _DIAGNOSES[category]
        detail[i] = np.nan if value is None else value
    return code, detail
