"""Refinement of CARE solutions: Newton-Kleinman steps and SciPy for the hard members.

Newton's method on eq. (15): with K = P B + N, G = R^-1 K^T and the closed
loop Acl = A - B G, the correction dP solves the Lyapunov equation

    Acl^T dP + dP Acl + Res(P) = 0,

Res(P) = A^T P + P A - K R^-1 K^T + Q, and converges quadratically from a
stabilising P.  A step is kept only where it lowers the residual.  Members
that neither the SDA nor Newton solve go to SciPy's ``solve_continuous_are``
(the Schur method on the extended pencil), one at a time, and are refined
again.
"""

from __future__ import annotations

import numpy as np

from ._axis import _SLOW, _slow, _within_rounding
from ._checks import _eigen_scale, _fro, _transpose
from ._iterate import _inv
from .lyapunov import _solve_stable

__all__: list = []


def _rsolve(R: np.ndarray, X: np.ndarray) -> np.ndarray:
    """R^-1 X for stacks of small R; one actuator (1 x 1) is a division, not a LAPACK call each."""
    if R.shape[-1] == 1:
        return X / R
    return np.linalg.solve(R, X)


def _residual_matrix(A, B, Q, R, N, P) -> tuple:
    """(Res(P), K R^-1 K^T, P A) of eq. (15)."""
    PA = P @ A
    K = P @ B + N
    KRK = K @ _rsolve(R, _transpose(K))
    return _transpose(PA) + PA - KRK + Q, KRK, PA


def _natural_scale(A, Q, P, KRK) -> np.ndarray:
    """d_i = (|Q_ii| + 2 sum_k |A_ki| |P_ki| + (K R^-1 K^T)_ii)^-1/2, per member.

    Under x -> T x (T diagonal), u -> S u and J -> c J, D Res D is unchanged:
    measuring in these units makes the residual independent of the user's.
    A uniform factor cancels in every measure taken with d, so d is returned
    relative to the member's largest term: a member whose terms all vanish
    (Q = 0, N = 0 and P = 0, the answer when A is Hurwitz) gets d = 1, not
    1/sqrt(0) (whose products with the zero terms would be NaN).
    """
    den = np.abs(_diagonal(Q)) + 2 * np.vecdot(np.abs(A), np.abs(P), axis=-2) + np.abs(_diagonal(KRK))
    top = np.maximum.reduce(den, axis=-1, keepdims=True)
    top = np.where(top > 0, top, 1.0)
    return 1.0 / np.sqrt(np.maximum(den / top, 1e-300))


def _diagonal(M: np.ndarray) -> np.ndarray:
    """The diagonals of a stack (a strided view of a C-contiguous stack; np.diagonal costs ten times more)."""
    n = M.shape[-1]
    if M.flags.c_contiguous:
        return M.reshape(M.shape[:-2] + (n * n,))[..., :: n + 1]
    return np.diagonal(M, axis1=-2, axis2=-1)


def _dscaled(M: np.ndarray, d: np.ndarray) -> np.ndarray:
    return M * d[..., :, None] * d[..., None, :]


def _care_error_estimate(A, B, Q, R, N, P, polish: float = 1e-12) -> np.ndarray:
    """First-order estimate of the relative error of P, per batch member.

    A small residual does not imply an accurate P when the Riccati operator is
    ill-conditioned (closed-loop modes near the imaginary axis, nearly
    unobservable modes).  The error E = P_exact - P satisfies, to first order,
    the Newton equation Acl^T E + E Acl + Res(P) = 0 (Acl = A - B R^-1 K^T),
    so this returns ||D E D|| / ||D P D|| (Frobenius, D of :func:`.care.care_residual`):
    the residual amplified by the condition of the closed loop's Lyapunov
    operator.  inf where the closed loop is not stable.  ``polish``: the
    Lyapunov residual above which SciPy solves a member again (the solver's
    own test, "estimate below one", needs only the order of magnitude).
    """
    with np.errstate(all="ignore"):
        res, KRK, _ = _residual_matrix(A, B, Q, R, N, P)
        Acl = A - B @ _rsolve(R, _transpose(P @ B + N))
        E, ok = _solve_stable(_transpose(Acl), (res + _transpose(res)) / 2, polish=polish)
        d = _natural_scale(A, Q, P, KRK)
        est = _fro(_dscaled(E, d)) / np.maximum(_fro(_dscaled(P, d)), np.finfo(float).tiny)
    return np.where(ok | ~np.isfinite(P).all(axis=(-1, -2)), est, np.inf)


# Units-free Lyapunov residual above which a Newton correction is solved again by SciPy.
_STEP_RTOL = 1e-8


def _newton_step(A, B, Q, R, N, P) -> np.ndarray:
    """One Newton-Kleinman correction of P (members whose Lyapunov solve fails are kept)."""
    G = _rsolve(R, _transpose(P @ B + N))
    Acl = A - B @ G
    res, _, _ = _residual_matrix(A, B, Q, R, N, P)
    rhs = (res + _transpose(res)) / 2
    with np.errstate(all="ignore"):
        # a correction needs fewer digits than P (its error enters P times its own size): SciPy re-solves
        # only members the doubling left far off (residual above 1e-8, strongly non-normal closed loops)
        dP, ok = _solve_stable(_transpose(Acl), rhs, polish=_STEP_RTOL)
    return np.where(ok[..., None, None], P + dP, P)


# A closed loop judged Hurwitz by its eigenvalues alone counts only with an error estimate of P below this.
_KNOWN = 1e-2


def _stabilising(A, B, Q, R, N, P) -> np.ndarray:
    """True where A - B R^-1 (B^T P + N^T) is Hurwitz (:func:`_hurwitz`) and P means something.

    Two doubts, each settled only for the few members that raise it:

    - a slow closed loop (the Cayley certificate of :func:`_hurwitz` did not
      show it quick, or did not prove it at all; among those, the ones whose
      spectrum is slow, :func:`._axis._slow`) counts only if no
      eigenvalue of the Hamiltonian is within rounding of the imaginary axis
      (:func:`._axis._within_rounding`): else the problem has no stabilising
      solution to working precision, and the closed-loop mode that looks
      stable is one that rounding put an ulp to the left (the rho3 = 0
      absorber: a mode at -8.8e-5 at one float of kd, none at the next,
      whatever P's residual or error estimate).  The test is a property of
      the problem, not of P, so every path reaches the same verdict: each
      sees the slowness of the same spectrum, whatever its coordinates;
    - where the closed loop is judged Hurwitz by its eigenvalues only (a mode
      within about 1e-7 of the axis, relative to the shift), rounding can put
      a mode that is on the axis an ulp to its left.  Such members count only
      if P's own first-order error estimate (:func:`_error_estimate`) is below
      ``_KNOWN`` (P known to two digits).  This catches the SDA's false
      convergence along a hidden axis mode (P ~ 1e21): the estimate of such a
      P is of order one and, being garbage, depends on the coordinates (0.67
      in balanced ones and 2.2 in the user's for one member of the tests),
      while a genuine solution with a mode 5e-13 from the axis (CAREX 14) has 1e-4.
    """
    with np.errstate(all="ignore"):
        Acl = A - B @ _rsolve(R, _transpose(P @ B + N))
        ok, certified, quick = _hurwitz(Acl)
        asked = np.flatnonzero(ok & ~quick)
        if asked.size:
            asked = asked[_slow(np.linalg.eigvals(Acl[asked]))]
        if asked.size:
            ok[asked[_within_rounding(A[asked], B[asked], Q[asked], R[asked], N[asked])]] = False
        doubt = np.flatnonzero(ok & ~certified)
        if doubt.size:
            est = _error_estimate(A[doubt], B[doubt], Q[doubt], R[doubt], N[doubt], P[doubt])
            ok[doubt[~(est < _KNOWN)]] = False
    return ok


# An eigenvalue counts as stable only with Re < -_MARGIN |lambda| (relative to its own size, so stiff
# fast modes do not make slow ones marginal): a mode exactly on the imaginary axis computes as
# +-1e-16..1e-13 |lambda|, while CAREX 14 (d = 1e-6) has genuine closed-loop poles -d^2/2 +- i.
_MARGIN = 1e-13


def _hurwitz(M: np.ndarray, squarings: int = 24) -> tuple:
    """(Hurwitz, certified, quick): masks over the flat stack M.

    A certificate first, eigenvalues only for the members it leaves open.
    With g > 0, Re(lambda) < 0 exactly when |(lambda + g) / (lambda - g)| < 1,
    so M is Hurwitz iff the Cayley transform C = (M - gI)^-1 (M + gI) has
    spectral radius below one, and rho(C) <= ||C^k||^(1/k) in any norm:
    ||C^(2^j)||_F <= 1/2 for some j <= ``squarings`` proves it ("certified").
    Rounding cannot fake the proof: it is accepted only while cond_F(M - gI)
    and every earlier ||C^(2^i)||_F stay below 1e6, so the computed powers
    are within about 1e-3 of the exact ones.  g is the geometric mean of
    |eig(M)|.  The members left are Hurwitz when every eigenvalue has
    Re < -1e-13 |lambda| (``_MARGIN``).

    ``quick``: the same powers also prove that M is not slow
    (:func:`._axis._slow`, rho(C)^(2^s) <= 1/2 with s = ``_axis._SLOW`` - 1/2):
    ||C^(2^j)||_F <= 2^(-2^(j - s)) for some j.  A certified member that has
    not shown it yet takes a few more squarings; the ordinary ones show it
    within a few, whatever their non-normality adds to the proof.
    """
    b, n = M.shape[0], M.shape[-1]
    out = np.zeros(b, dtype=bool)
    quick = np.zeros(b, dtype=bool)
    finite = np.isfinite(M).all(axis=(-1, -2))
    live = np.flatnonzero(finite)
    if live.size == 0:
        return out, out.copy(), quick
    eye = np.eye(n)
    with np.errstate(all="ignore"):
        g = _eigen_scale(M[live])[:, None, None]
        S = M[live] - g * eye
        Si, tame = _inv(S)
        tame &= _fro(S) * _fro(Si) < 1e6
        C = Si @ (M[live] + g * eye)
        if not tame.all():
            live, C = live[tame], C[tame]
        for j in range(squarings + 1):
            if live.size == 0:
                break
            size = np.einsum("bij,bij->b", C, C)  # ||C^(2^j)||_F^2
            proved = size <= 0.25
            out[live[proved]] = True
            fast = size <= _QUICK_SIZE[j]
            # beyond _QUICK_LAST the bound would underflow: a member proved Hurwitz stays "not shown quick"
            gone = fast | ~(size < 1e12) | (proved & (j >= _QUICK_LAST))
            if gone.any():  # the stack shrinks only when a member is decided
                quick[live[fast]] = True
                keep = ~gone
                live, C = live[keep], C[keep]
                if live.size == 0:
                    break
            C = C @ C
    certified = out.copy()
    rest = np.flatnonzero(~out & finite)
    if rest.size:
        lam = np.linalg.eigvals(M[rest])
        out[rest] = (lam.real < -_MARGIN * np.abs(lam)).all(axis=-1)
    return out, certified, quick


# The bound on ||C^(2^j)||_F^2 that proves "not slow" at squaring j: 2^(-2^(j - s + 1)), and 1/4 (the proof of
# Hurwitz itself) while j <= s, with s = _SLOW - 1/2 (half a squaring's margin: the shift differs by rounding
# from the spectrum's geometric mean that _slow uses).
_QUICK_SIZE = np.exp2(-np.exp2(np.maximum(np.arange(64) - (_SLOW - 0.5), 0.0) + 1))
# the last squaring whose bound is a normal number well above underflow (so a computed size cannot reach it by
# underflowing: the powers before it would have been below their own bounds)
_QUICK_LAST = int(np.flatnonzero(_QUICK_SIZE >= 1e-290)[-1])
_QUICK_SIZE[_QUICK_LAST + 1:] = 0.0


def _cayley_certified(M: np.ndarray, g: np.ndarray, squarings: int = 24) -> np.ndarray:
    """True where the Cayley certificate of :func:`_hurwitz` proves M Hurwitz; no eigenvalue fallback.

    The same proof (||C^(2^j)||_F <= 1/2 while cond_F(M - gI) and every
    earlier ||C^(2^i)||_F stay below 1e6), for the few members of the
    small-batch path, with the shift ``g`` (shape (b,), positive) given: any
    g > 0 makes the proof valid, the caller's estimate of the geometric mean
    of |eig(M)| makes it short.  No compaction of the stack and no
    eigenvalues: a few numpy calls per squaring.  False means "not proved",
    not "unstable": the caller hands such members to the batched path,
    which decides them with :func:`_stabilising`.
    """
    b, n = M.shape[0], M.shape[-1]
    with np.errstate(all="ignore"):
        gI = g[:, None, None] * np.eye(n)
        S = M - gI
        Si, alive = _inv(S)
        alive &= _fro(S) * _fro(Si) < 1e6
        C = (Si @ (M + gI)).reshape(b, n, n)
        proved = np.zeros(b, dtype=bool)
        live = np.flatnonzero(alive)
        if live.size < b:
            C = C[live]
        for _ in range(squarings + 1):
            if live.size == 0:
                break
            size = np.vecdot(C.reshape(live.size, -1), C.reshape(live.size, -1))
            done = size <= 0.25
            open_ = ~done & (size < 1e12)
            if np.count_nonzero(open_) < live.size:  # a member decided: the stack shrinks
                proved[live[done]] = True
                live, C = live[open_], C[open_]
            C = C @ C
    return proved


def _error_estimate(A, B, Q, R, N, P) -> np.ndarray:
    return _care_error_estimate(A, B, Q, R, N, P, polish=1e-3)


def _refine(A, B, Q, R, N, P, res, target: float, residual, steps: int = 3) -> None:
    """Newton steps in place on members with res > target.

    A step is kept only where it lowers the residual and leaves the closed
    loop stable (Newton need not stay stabilising when Q is indefinite).  A
    member whose step did not halve its residual takes no further step: it
    has reached the rounding level, where Newton converges no more (at
    n = 24 a fifth of the members stop there, between 1e-13 and 1e-12).
    """
    live = np.isfinite(P).all(axis=(-1, -2))
    for _ in range(steps):
        idx = np.flatnonzero(live & ~(res <= target))
        if idx.size == 0:
            return
        with np.errstate(all="ignore"):
            Pn = _newton_step(A[idx], B[idx], Q[idx], R[idx], N[idx], P[idx])
            rn = residual(A[idx], B[idx], Q[idx], R[idx], N[idx], Pn)
        better = rn < res[idx]
        sel = idx[better]
        better[better] = _stabilising(A[sel], B[sel], Q[sel], R[sel], N[sel], Pn[better])
        live[idx] = better & (rn <= 0.5 * res[idx])
        P[idx[better]], res[idx[better]] = Pn[better], rn[better]


def _scipy(A, B, Q, R, N) -> np.ndarray:
    """SciPy's solution of one member, NaN where it finds none (the caller checks that it stabilises)."""
    from scipy.linalg import solve_continuous_are

    try:
        with np.errstate(all="ignore"):
            P = solve_continuous_are(A, B, Q, R, s=N)
    except (np.linalg.LinAlgError, ValueError):
        return np.full(A.shape, np.nan)
    return P
