"""A batched projected BFGS: many starts of a bound-constrained minimisation at once.

Each start is one member of the batch (one row of z); the objective is
evaluated for every member still running in one call, ``evaluate(i, Z) ->
(F, g)`` for the members ``i`` at their trial points ``Z`` (so a caller can
solve all their Lyapunov and Riccati equations in one batched solve).  The
method is Bertsekas' projected quasi-Newton method on the box lo <= z <= hi:
coordinates held at a bound that the gradient pushes out of the box move by
the gradient only, the rest by the BFGS step; Armijo backtracking along the
projected path; a reset of B when the step is no longer a descent direction.
Stops are coded per member and judged by ``_verdicts`` (converged, or why
not).  Used by :func:`avabsorber.vehicle.studies.optimisation.optimise`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__: list = []

# A line search that can no longer decrease F where the projected gradient (of F / F(start), in the
# optimiser's coordinates) is below this has converged to the rounding level of F, not failed.
_ROUNDING_GRADIENT = 1e-7
# A stop by ftol's relative reduction of F is convergence only where that projected gradient is below
# this (a step that met an undamped or unstable trial point can be short anywhere).
_STATIONARY_GRADIENT = 1e-5
_SUFFICIENT = 1e-4  # Armijo's sigma: the fraction of the predicted decrease a step must achieve
# Bertsekas' epsilon: a coordinate within this (in z, a log or a fraction of the upper bound) of a
# bound that its gradient pushes out of the box is held, moved by the gradient only, so that the
# projected quasi-Newton step is a descent direction.
_ACTIVE_MARGIN = 1e-3
# |F_t - F| / |F| within which a change of F is its rounding (the Lyapunov and Riccati solutions are
# accurate to ~1e-13 relative): Armijo's test on F says nothing below it, and steps that change F by
# no more than it count towards _FLAT_STEPS.
_ROUNDING_F = 1e-11
# |F_t - F| / |F| within which F may be noise (measured ~3e-10 for the full car with absorbers and 21
# parameters varied): a step may there be judged by the gradients, the trapezoid of the chord.
_NOISE_F = 1e-8
_ANGLE = 1e-8  # the least cosine between the quasi-Newton step and -g (free coordinates) before B is reset
_MAX_STEP = 1.0  # the longest first trial step of a line search in z (a factor e of a log-varied parameter)
_TRIALS = 30  # rejected trials of one line search (steps down to ~1e-10 of the first) before it fails
_FLAT_STEPS = 10  # consecutive steps that change F by its rounding only: no progress left to measure


@dataclass
class _Run:
    """The state of every start (arrays over the N starts; row k is start k's own method)."""

    z: np.ndarray  # (N, V) the current point
    f: np.ndarray  # (N,) F / F(start) there
    g: np.ndarray  # (N, V) its gradient in z
    B: np.ndarray  # (N, V, V) the BFGS approximation of the Hessian of F / F(start)
    fresh: np.ndarray  # (N,) bool: B is still the scaled identity (no update since its last reset)
    d: np.ndarray  # (N, V) the search direction
    slope: np.ndarray  # (N,) g . d over the free coordinates (< 0)
    held: np.ndarray  # (N, V) bool: coordinates at (within epsilon of) a bound that the gradient pushes out
    alpha: np.ndarray  # (N,) the step of the next trial
    trials: np.ndarray  # (N,) int: rejected trials of the current line search
    flat: np.ndarray  # (N,) int: consecutive steps accepted at F's rounding level
    nit: np.ndarray  # (N,) int: accepted steps
    stop: np.ndarray  # (N,) int: 0 while running, else why it stopped (_GTOL ...)


_RUNNING, _GTOL, _FTOL, _LINE_SEARCH, _FLAT, _MAXITER = range(6)


def _projected_gradient(z: np.ndarray, g: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """max_i |P(z - g)_i - z_i| per row, P the projection on the box (L-BFGS-B's measure, its pgtol)."""
    return np.abs(np.clip(z - g, lo, hi) - z).max(axis=-1)


def _directions(run: _Run, i: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> None:
    """New search directions of the starts ``i`` (Bertsekas 1982, projected Newton with BFGS's B).

    Coordinates within eps = min(margin, |P(z - g) - z|) of a bound whose
    gradient pushes out of the box are held: they move by -g_j / B_jj, cut
    at the bound; the free ones by the quasi-Newton step d_F = -B_FF^-1 g_F
    (B_FF a principal block of a positive definite B, so g_F . d_F < 0).
    """
    if not i.size:
        return
    z, g, B = run.z[i], run.g[i], run.B[i]
    eps = np.minimum(_ACTIVE_MARGIN, np.abs(np.clip(z - g, lo, hi) - z).max(axis=-1, keepdims=True))
    held = ((z <= lo + eps) & (g > 0)) | ((z >= hi - eps) & (g < 0))
    free = ~held
    diag = np.diagonal(B, axis1=-2, axis2=-1)
    M = np.where(free[:, :, None] & free[:, None, :], B, 0.0) + np.eye(z.shape[1]) * (held * diag)[:, None, :]
    d = _newton_steps(M, g)
    run.d[i], run.held[i] = d, held
    run.slope[i] = np.where(free, g * d, 0.0).sum(axis=-1)
    # The first trial moves no free coordinate by more than _MAX_STEP: where F is not convex (a
    # direction of negative curvature), BFGS's positive definite B is nearly singular there and
    # its step, projected on the box, would land in a far corner.  (A held coordinate moves at
    # most eps, to its bound.)
    longest = np.abs(np.where(free, d, 0.0)).max(axis=-1)
    run.alpha[i] = np.minimum(1.0, _MAX_STEP / np.where(longest > 0, longest, 1.0))
    run.trials[i] = 0


def _newton_steps(M: np.ndarray, g: np.ndarray) -> np.ndarray:
    """-M^-1 g per row; NaN in the rows whose M is numerically singular (their B is then reset)."""
    try:
        return -np.linalg.solve(M, g[..., None])[..., 0]
    except np.linalg.LinAlgError:  # rounding made a free block of B singular in some rows
        singular = ~(np.linalg.cond(M) < 1 / np.finfo(float).eps)
        d = -np.linalg.solve(np.where(singular[:, None, None], np.eye(M.shape[-1]), M), g[..., None])[..., 0]
        d[singular] = np.nan
        return d


def _reset(run: _Run, i: np.ndarray) -> None:
    """B of the starts ``i`` back to |g| I: a first step of length one in z along -g."""
    if not i.size:
        return
    norm = np.linalg.norm(run.g[i], axis=-1)
    run.B[i] = np.eye(run.z.shape[1]) * np.where(norm > 0, norm, 1.0)[:, None, None]
    run.fresh[i] = True


def _bfgs_update(B: np.ndarray, s: np.ndarray, y: np.ndarray, fresh: np.ndarray) -> np.ndarray:
    """Powell's damped BFGS update of B (K, V, V) by the steps s and gradient changes y (K, V).

    A fresh B (the scaled identity) is first rescaled to (y.y / s.y) I (Nocedal and Wright eq. 6.20).
    Where s.y < 0.2 s.B.s (a bound cut the step, or negative curvature), y becomes
    r = t y + (1 - t) B s with t = 0.8 s.B.s / (s.B.s - s.y), so that s.r = 0.2 s.B.s > 0 and
    B stays positive definite.  Rows with a negligible step keep their B.
    """
    sy = (s * y).sum(-1)
    rescale = fresh & (sy > 0)
    scale = np.where(rescale, (y * y).sum(-1) / np.where(rescale, sy, 1.0), 1.0)
    B = np.where(rescale[:, None, None], np.eye(B.shape[-1]) * scale[:, None, None], B)
    Bs = (B @ s[..., None])[..., 0]
    sBs = (s * Bs).sum(-1)
    ok = sBs > 1e-300
    damp = sy < 0.2 * sBs
    t = np.where(damp, 0.8 * sBs / np.where(damp & ok, sBs - sy, 1.0), 1.0)
    r = t[:, None] * y + (1 - t[:, None]) * Bs
    sr = (s * r).sum(-1)
    ok &= sr > 0
    sBs, sr = np.where(ok, sBs, 1.0), np.where(ok, sr, 1.0)
    new = B - Bs[:, :, None] * Bs[:, None, :] / sBs[:, None, None] + r[:, :, None] * r[:, None, :] / sr[:, None, None]
    ok &= np.isfinite(new).all(axis=(-2, -1))
    return np.where(ok[:, None, None], new, B)


def _accepted(run: _Run, i, zt, ft, gt) -> tuple:
    """(accepted, by Armijo, predicted decrease, feasible, moved) of the trials zt of the starts ``i``.

    ft, gt are F / F(start) and its gradient at the trials.

    Armijo along the projected path (Bertsekas' form): F_t <= F + sigma (alpha g_F . d_F + g_H . s_H),
    s = z_t - z.  Where |F_t - F| is within F's noise (_NOISE_F), the decrease may instead be the
    trapezoid (g + g_t) . s / 2 of the chord, which the exact gradients give far more accurately
    (Hager and Zhang's approximate Wolfe condition): so a start near its optimum keeps
    converging instead of stalling at the rounding of F.  A trial where the design fails
    (F or its gradient not finite) is rejected: the line search backtracks from it.
    """
    s = zt - run.z[i]
    f = run.f[i]
    pred = run.alpha[i] * run.slope[i] + np.where(run.held[i], run.g[i] * s, 0.0).sum(-1)
    ok = np.isfinite(ft) & np.isfinite(gt).all(-1)
    with np.errstate(invalid="ignore"):
        change = np.abs(ft - f)
        # At the rounding level F + sigma pred can round to F itself: Armijo's test says nothing there.
        armijo = ok & (change > _ROUNDING_F * np.abs(f)) & (ft <= f + _SUFFICIENT * pred)
        chord = (change <= _NOISE_F * np.abs(f)) & (0.5 * ((run.g[i] + gt) * s).sum(-1) <= _SUFFICIENT * pred)
    moved = (s != 0).any(-1)
    return armijo | (ok & chord & moved), armijo, pred, ok, moved


def _backtrack(run: _Run, i, ft, pred, ok) -> None:
    """The next trial steps of rejected starts: the minimum of the quadratic through F, its slope and
    F_t, kept within [0.1, 0.5] of the step; half the step where the design failed."""
    alpha, f = run.alpha[i], run.f[i]
    with np.errstate(invalid="ignore", divide="ignore"):
        quad = -pred * alpha / (2 * (ft - f - pred))
    quad = np.where(ok & np.isfinite(quad), np.clip(quad, 0.1 * alpha, 0.5 * alpha), 0.5 * alpha)
    run.alpha[i] = quad
    run.trials[i] += 1


def _minimise(evaluate, z0: np.ndarray, g0: np.ndarray, lo: np.ndarray, hi: np.ndarray, gtol: float,
              ftol: float, maxiter: int, f0: np.ndarray | None = None, B0: np.ndarray | None = None,
              report=None) -> tuple:
    """Minimise F / F(start) from every row of z0 within lo <= z <= hi, all starts at once.

    ``gtol`` is a number or one per start.  ``evaluate(i, Z)`` returns F / F(start) and its gradient at
    the rows of Z for the starts i
    (one batched call of the model); F / F(start) is 1 at z0 (or ``f0``, an objective already
    scaled to order one, such as an augmented Lagrangian), whose gradients are g0.  Each
    start has its own point, BFGS matrix, line search and verdict; each round evaluates one
    trial of every still-running start in one call.  Returns (z, f, g, iterations, stop codes,
    calls).  ``B0`` (N, V, V), optional: the starts' Hessian approximations from an earlier run of a
    nearby objective (an outer loop's previous round), used instead of the scaled identity and
    overwritten with the final ones.  ``report(stopped)``, optional, is told after every round how
    many starts have stopped.
    """
    N, V = z0.shape
    gtol = np.broadcast_to(np.asarray(gtol, dtype=float), (N,))  # one per start (an outer loop's own tolerances)
    f = np.ones(N) if f0 is None else np.array(f0, dtype=float)
    run = _Run(z=z0.copy(), f=f, g=np.array(g0, dtype=float), B=np.empty((N, V, V)),
               fresh=np.ones(N, dtype=bool), d=np.zeros((N, V)), slope=np.zeros(N), held=np.zeros((N, V), bool),
               alpha=np.ones(N), trials=np.zeros(N, dtype=int), flat=np.zeros(N, dtype=int),
               nit=np.zeros(N, dtype=int), stop=np.zeros(N, dtype=int))
    everyone = np.arange(N)
    _reset(run, everyone)
    if B0 is not None:
        warm = np.isfinite(B0).all(axis=(-2, -1)) & (np.linalg.eigvalsh(np.where(np.isfinite(B0), B0, 0.0)) > 0).all(-1)
        run.B[warm], run.fresh[warm] = B0[warm], False
    run.stop[_projected_gradient(run.z, run.g, lo, hi) <= gtol] = _GTOL
    _descent_directions(run, everyone, lo, hi)  # a warm B0 may be singular by now
    calls = 0
    while (i := np.flatnonzero(run.stop == _RUNNING)).size:
        zt = np.clip(run.z[i] + run.alpha[i, None] * run.d[i], lo, hi)
        ft, gt = evaluate(i, zt)
        calls += 1
        accept, armijo, pred, ok, moved = _accepted(run, i, zt, ft, gt)
        _advance(run, i[accept], zt[accept], ft[accept], gt[accept], armijo[accept], lo, hi, gtol[i[accept]], ftol,
                 maxiter)
        reject = ~accept
        _backtrack(run, i[reject], ft[reject], pred[reject], ok[reject])
        _give_up(run, i[reject], moved[reject], lo, hi)
        if report is not None:
            report(int(np.count_nonzero(run.stop != _RUNNING)))
    if B0 is not None:
        B0[...] = run.B
    return run.z, run.f, run.g, run.nit, run.stop, calls


def _advance(run: _Run, i, zt, ft, gt, armijo, lo, hi, gtol, ftol, maxiter) -> None:
    """Move the starts ``i`` to their accepted trials, update B, judge convergence, set new directions."""
    s, y, f = zt - run.z[i], gt - run.g[i], run.f[i]
    run.B[i] = _bfgs_update(run.B[i], s, y, run.fresh[i])
    run.fresh[i] = False
    run.z[i], run.f[i], run.g[i] = zt, ft, gt
    run.nit[i] += 1
    run.flat[i] = np.where(np.abs(ft - f) <= _ROUNDING_F * np.abs(f), run.flat[i] + 1, 0)
    pg = _projected_gradient(zt, gt, lo, hi)
    small = (f - ft) <= ftol * np.maximum(np.maximum(np.abs(f), np.abs(ft)), 1.0)
    stop = np.select([pg <= gtol, armijo & small & (pg <= _STATIONARY_GRADIENT), run.flat[i] >= _FLAT_STEPS,
                      run.nit[i] >= maxiter], [_GTOL, _FTOL, _FLAT, _MAXITER], _RUNNING)
    run.stop[i] = stop
    _descent_directions(run, i[stop == _RUNNING], lo, hi)


def _descent_directions(run: _Run, going: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> None:
    """:func:`_directions` from each start's B, and from the scaled identity where B gives none.

    B too ill-conditioned to give a descent direction along a nonzero free gradient (the cosine of
    the angle between d_F and -g_F below _ANGLE), or singular (a non-finite step, held coordinates
    included): that start begins again from the scaled identity.
    """
    _directions(run, going, lo, hi)
    free_g = np.where(run.held[going], 0.0, run.g[going])
    free_d = np.where(run.held[going], 0.0, run.d[going])
    with np.errstate(invalid="ignore"):
        scale = np.linalg.norm(free_g, axis=-1) * np.linalg.norm(free_d, axis=-1)
        broken = going[(~(run.slope[going] < -_ANGLE * scale) & (scale > 0)) | ~np.isfinite(run.d[going]).all(-1)]
    _reset(run, broken)
    _directions(run, broken, lo, hi)


def _give_up(run: _Run, i, moved, lo, hi) -> None:
    """Line searches that ran out of trials (or whose trial no longer moves z at all): from a BFGS
    matrix, start again along -g; from -g, stop."""
    out = i[(run.trials[i] > _TRIALS) | ~moved]
    tired = run.fresh[out]
    run.stop[out[tired]] = _LINE_SEARCH
    again = out[~tired]
    _reset(run, again)
    _directions(run, again, lo, hi)


def _verdicts(stop: np.ndarray, pg: np.ndarray, maxiter: int) -> tuple:
    """(converged, message) per start from why it stopped and its projected gradient pg of F / F(start).

    Convergence needs a small projected gradient: gtol's test, or the relative reduction of F below
    ftol where pg <= 1e-5; a line search that cannot decrease F (or steps that no longer change F)
    are convergence only where pg is at its rounding level (<= 1e-7), never at a stall elsewhere.
    """
    converged, messages = [], []
    for code, norm in zip(stop, pg):
        at = f"the projected gradient of F / F(start) is {norm:.1e}"
        rounding = norm <= _ROUNDING_GRADIENT
        converged.append(bool(code in (_GTOL, _FTOL) or (code in (_LINE_SEARCH, _FLAT) and rounding)))
        messages.append({
            _GTOL: f"CONVERGENCE: {at} <= gtol",
            _FTOL: f"CONVERGENCE: the relative reduction of F <= ftol and {at}",
            _LINE_SEARCH: ("CONVERGENCE: the line search cannot decrease F further; " if rounding else
                           "STOP: the line search cannot decrease F, but ") + at
                          + (", its rounding level" if rounding else ": not a stationary point"),
            _FLAT: ("CONVERGENCE: F no longer changes above its rounding level; " if rounding else
                    "STOP: F no longer changes above its rounding level, but ") + at
                   + ("" if rounding else ": not a stationary point"),
            _MAXITER: f"STOP: the iteration limit maxiter = {maxiter} was reached; {at}",
        }[int(code)])
    return np.array(converged, dtype=bool), tuple(messages)
