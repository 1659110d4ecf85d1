"""An augmented Lagrangian around the batched projected BFGS: many starts of a constrained minimisation.

Minimise f(z) subject to c_j(z) <= 0 (j = 1..C) and lo <= z <= hi, every start
a member of the batch.  Each start has its own multipliers lambda (C,) and
penalty mu; the bounds stay with the projected BFGS (``bfgs._minimise``),
the constraints enter the inner objective of Powell, Hestenes and Rockafellar,

    Phi(z) = f(z) + sum_j (max(0, lambda_j + mu c_j(z))^2 - lambda_j^2) / (2 mu),

whose gradient is g + sum_j max(0, lambda_j + mu c_j) dc_j (exact, from the
caller's exact gradients of f and c).  Each inner minimisation starts from the
previous one's point and BFGS matrix, and is solved only as tightly as the
outer progress needs (``_INEXACT``) until the last.  After each inner minimisation the
multipliers move to max(0, lambda + mu c) and, where the largest violation has
not fallen to a quarter of the previous one, mu grows tenfold (Nocedal and
Wright, Algorithm 17.4, in its bound-constrained form).  A start has converged
where its inner minimisation has (a small projected gradient of Phi) and
max_j |min(-c_j, lambda_j / mu)| <= ctol: feasible to ctol and complementary.
A start whose violation no longer falls while mu grows (``_STALLED`` rounds),
whose penalty reaches ``_MAX_PENALTY`` while still violating a constraint, or
that runs out of outer rounds violating one, is infeasible.

The caller scales f to order one at the start and each c_j to a relative
violation (v / v_max - 1), so ctol is relative and free of the units.
Used by :func:`avabsorber.vehicle.studies.optimisation.optimise`.
"""

from __future__ import annotations

import numpy as np

from .bfgs import _minimise, _projected_gradient, _verdicts

__all__: list = []

_FIRST_PENALTY = 100.0  # mu at the start: f is of order one, c a relative violation
_GROWTH = 10.0  # mu's factor where the violation did not fall enough
_SUFFICIENT_FALL = 0.25  # the violation must fall to this fraction of the previous one to keep mu
_MAX_PENALTY = 1e12  # beyond this Phi's Hessian is too ill-conditioned for BFGS: a violation left is infeasibility
_OUTER = 40  # outer rounds (multiplier updates) per start
# A violation that falls by less than this fraction in _STALLED consecutive rounds, mu growing each time,
# is the least violation the box allows (a stationary point of it): the start is infeasible.
_NO_FALL, _STALLED = 1e-6, 3
# The inner minimisations are inexact until the last (Nocedal and Wright's omega_k): their projected
# gradient tolerance is this fraction of the previous round's KKT measure, at most _LOOSEST, at least
# gtol; a start converges only from a round solved to gtol itself.
_INEXACT, _LOOSEST = 1e-2, 1e-3


def _phi(f, g, c, dc, lam, mu) -> tuple:
    """Phi and its gradient for rows of (f (K,), g (K, V), c (K, C), dc (K, C, V)) with lam (K, C), mu (K,)."""
    t = np.maximum(0.0, lam + mu[:, None] * c)
    P = f + (t**2 - lam**2).sum(-1) / (2 * mu)
    G = g + np.einsum("kc,kcv->kv", t, dc)
    return P, G


def _inner(inner, z, G0, lo, hi, omega, gtol, ftol, maxiter, P0, B) -> tuple:
    """One round's inner minimisations, every start to its own tolerance omega (at least gtol), in one
    batched run: (z, gradient of Phi, iterations, stop codes, calls); B is updated in place."""
    z, _, G, nit, stop, calls = _minimise(inner, z, G0, lo, hi, np.maximum(omega, gtol), ftol, maxiter, f0=P0, B0=B)
    return z, G, nit, stop, calls


def _kkt(c: np.ndarray, lam: np.ndarray, mu: np.ndarray) -> np.ndarray:
    """max_j |min(-c_j, lambda_j / mu)| per row: zero exactly where c <= 0, lambda >= 0, lambda c = 0."""
    return np.abs(np.minimum(-c, lam / mu[:, None])).max(-1)


def _minimise_constrained(evaluate, z0: np.ndarray, lo: np.ndarray, hi: np.ndarray, gtol: float, ftol: float,
                          maxiter: int, ctol: float, report=None) -> dict:
    """Minimise f within the box subject to c <= 0 from every row of z0, all starts at once.

    ``evaluate(i, Z)`` returns (f (K,), g (K, V), c (K, C), dc (K, C, V)) at the rows of Z for
    the starts i (one batched call of the model; NaN where the design fails).  Returns a dict of
    arrays over the starts: z, f, c, multipliers, penalty, converged, infeasible, messages (of the
    last inner minimisation), iterations (accepted inner steps in all), calls (batched
    evaluations, the one at z0 included).  ``report(done)``, optional, is told after every outer
    round how many starts are done.
    """
    N, V = z0.shape
    z = z0.copy()
    f, g, c, dc = evaluate(np.arange(N), z)
    C = c.shape[1]
    lam, mu = np.zeros((N, C)), np.full(N, _FIRST_PENALTY)
    violation, stalled = np.full(N, np.inf), np.zeros(N, dtype=int)
    B = np.full((N, V, V), np.nan)  # each start's BFGS matrix, carried from round to round (NaN: none yet)
    omega = np.full(N, _LOOSEST)  # each start's inner tolerance this round
    converged, infeasible, done = (np.zeros(N, dtype=bool) for _ in range(3))
    messages, nit, calls = [""] * N, np.zeros(N, dtype=int), 1
    for _ in range(_OUTER):
        run = np.flatnonzero(~done)
        if not run.size:
            break
        lam_r, mu_r = lam[run], mu[run]

        def inner(i, Z, lam_r=lam_r, mu_r=mu_r, run=run):
            return _phi(*evaluate(run[i], Z), lam_r[i], mu_r[i])

        P0, G0 = _phi(f[run], g[run], c[run], dc[run], lam_r, mu_r)
        Br, tight = B[run], omega[run] <= gtol
        zr, Gr, iterations, stop, inner_calls = _inner(inner, z[run], G0, lo, hi, omega[run], gtol, ftol, maxiter,
                                                       P0, Br)
        B[run] = Br
        calls += inner_calls + 1
        z[run] = zr
        f[run], g[run], c[run], dc[run] = evaluate(run, zr)  # f and c at the inner optimum (Phi's rows hold only their sum)
        nit[run] += iterations
        ok, verdicts = _verdicts(stop, _projected_gradient(zr, Gr, lo, hi), maxiter)
        for k, i in enumerate(run):
            messages[i] = verdicts[k]
        kkt = _kkt(c[run], lam_r, mu_r)
        now = np.maximum(c[run], 0.0).max(-1)
        finished = ok & tight & (kkt <= ctol) & np.isfinite(kkt)
        omega[run] = np.where(kkt <= ctol, gtol, np.clip(_INEXACT * kkt, gtol, _LOOSEST))
        converged[run[finished]] = True
        lam[run] = np.maximum(0.0, lam_r + mu_r[:, None] * c[run])
        grow = now > _SUFFICIENT_FALL * violation[run]
        mu[run] = np.where(grow, np.minimum(mu_r * _GROWTH, _MAX_PENALTY), mu_r)
        still = ~finished & (now > ctol) & (now >= (1 - _NO_FALL) * violation[run])
        stalled[run] = np.where(still, stalled[run] + 1, 0)
        violation[run] = now
        stuck = ~finished & (now > ctol) & ((mu_r >= _MAX_PENALTY) | (stalled[run] >= _STALLED))
        infeasible[run[stuck]] = True
        done[run[finished | stuck | ~np.isfinite(kkt)]] = True
        if report is not None:
            report(int(np.count_nonzero(done)))
    left = ~done & (np.maximum(c, 0.0).max(-1) > ctol)
    converged &= ~left
    infeasible |= left
    return dict(z=z, f=f, c=c, multipliers=lam, penalty=mu, converged=converged & ~infeasible,
                infeasible=infeasible, messages=tuple(messages), iterations=nit, calls=calls)
