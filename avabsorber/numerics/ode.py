"""Batched explicit integration of many initial-value problems at once, with events.

:func:`integrate` advances M independent members x_i' = f(t, x_i) of one
state size n together, each with its own adaptive step, by the
Dormand-Prince 5(4) pair (FSAL, local extrapolation, Shampine's 4th-order
dense output; the coefficients of SciPy's ``RK45``), the step size chosen by
Hairer's PI controller (``DOPRI5``: beta = 0.04, safety 0.9, factors in
[0.2, 10]).  Every stage of every member still running is one call of f on a
stack of states: f(t, x, members) with t of shape (M_a,) (every member has
its own time), x of shape (M_a, n) and ``members`` the indices (M_a,) being
evaluated, so that f can pick per-member parameters (``members`` is increasing,
and it is ``arange(M)`` until the members still running are compacted, so f
may skip the gather then).  A member is computed bit for bit as it would be
alone.

Output is on a common time grid: the grid points are forced step ends (no
step crosses one, so an input that jumps or kinks at a grid point is never
stepped across), and with ``segments=True`` f is told which grid interval a
stage belongs to, so a piecewise input takes its value on the interval
being integrated even at its closed ends.

Events: the sign changes of event functions g(t, x, members) -> (M_a, E)
are found step by step, located on the dense output by the Illinois method
to ``event_tol`` in time, and the step is cut there: the member takes a
fresh step from the start of the step to the event (every stage on the old
side of the switching surface, where f is smooth) and restarts at the event
with a fresh stage.  A crossing is a change from the last nonzero sign to
the opposite one: a function that touches zero and returns (grazing) is not
recorded, one that starts at zero is counted from its first nonzero sign, of
several crossings in one step the first is taken (the others follow from the
restart).  Two crossings of one function inside one step are not seen (as
in every step-wise detector); ``max_step`` bounds the step where that matters.

Error bound: the local error of each step (the embedded 4th-order estimate,
of the 5th-order solution kept) is within ``atol + rtol * |x|`` in the rms
norm over the states; the global error is that times a stability factor of
the problem (tested against closed forms and SciPy at rtol 1e-12).  Event
times are the roots of the dense output to ``event_tol``; the dense output
is 4th-order accurate, so they are as accurate as the solution.

Optional quadrature: integrals of an integrand q(t, x, members) -> (M_a, Q)
along the solution, computed with the stages of each accepted step (the
5th-order weights; not part of the error control).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from ._checks import _MEMORY_BUDGET, _array, _count, _flag, _real_option
from .outcome import BatchOutcome, _check_errors, _Verdicts

__all__ = ["integrate", "OdeResult"]

# Dormand-Prince 5(4): nodes, stage coefficients, 5th-order weights, error weights (b5 - b4) and the
# dense-output matrix (Shampine), as in scipy.integrate.RK45.
_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0])
_A = [
    np.array([]),
    np.array([1 / 5]),
    np.array([3 / 40, 9 / 40]),
    np.array([44 / 45, -56 / 15, 32 / 9]),
    np.array([19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729]),
    np.array([9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656]),
]
_B = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
# the same, shaped (s, 1, 1) to weight the stage array K (7, M, n) directly
_A3 = [a[:, None, None] for a in _A]
_B3 = _B[:, None, None]
_E = np.array([-71 / 57600, 0.0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])
_E3 = _E[:, None, None]
_P = np.array([
    [1.0, -2.8535800653862835, 3.0717434641059005, -1.1270175653862835],
    [0.0, 0.0, 0.0, 0.0],
    [0.0, 4.023133379230305, -6.249321565289, 2.675424484351598],
    [0.0, -3.7324019615885042, 10.068970589843675, -5.685526961588504],
    [0.0, 2.5548038301849423, -6.399112377351017, 3.5219323679207912],
    [0.0, -1.3744241142186024, 3.272657752246729, -1.7672812570757455],
    [0.0, 1.3824689317781436, -3.764937863556287, 2.382468931778144],
])

# Hairer's DOPRI5 controller: h_new = h / fac, fac = err^(1/5 - 0.75 beta) / err_old^beta / safety.
_BETA = 0.04
_EXPO = 0.2 - 0.75 * _BETA
_SAFETY = 0.9
_FAC_MIN, _FAC_MAX = 0.2, 10.0  # smallest and largest ratio h_new / h
_ILLINOIS_ITERATIONS = 200  # never reached: the bracket shrinks superlinearly, bisection after 40


@dataclass(frozen=True)
class OdeResult:
    """The solution of :func:`integrate` on the grid, the event log and per-member counts.

    Attributes
    ----------
    t : ndarray, shape (T,)
        The output grid.
    x : ndarray, shape (M, T, n)
        The states of every member at every grid point (NaN after a member failed).
    integrals : ndarray, shape (M, T, Q), or None
        The integrals of the quadrature integrand from ``t[0]`` to each grid point (None without one).
    event_member, event_index : ndarray of int, shape (K,)
        The member and the event function (column of g) of each crossing, sorted by member, then time.
    event_time : ndarray, shape (K,)
        When it crossed (the restart point, on the new side, within ``event_tol`` of the root).
    event_direction : ndarray of int8, shape (K,)
        +1 where g went from negative to positive, -1 the other way.
    event_x : ndarray, shape (K, n)
        The state at each crossing.
    steps, rejected : ndarray of int, shape (M,)
        Accepted steps (including the steps cut at events) and rejected steps of each member.
    outcome : BatchOutcome
        Which members failed (step-size underflow, ``max_steps``) and why.
    """

    t: np.ndarray
    x: np.ndarray
    integrals: np.ndarray | None
    event_member: np.ndarray
    event_index: np.ndarray
    event_time: np.ndarray
    event_direction: np.ndarray
    event_x: np.ndarray
    steps: np.ndarray
    rejected: np.ndarray
    outcome: BatchOutcome

    @property
    def success(self) -> np.ndarray:
        """True for the members that reached ``t[-1]``, shape (M,)."""
        return ~self.outcome.failed

    def events_of(self, member: int, index: int | None = None) -> tuple:
        """(times, directions) of the crossings of one member (of one event function if ``index``)."""
        keep = self.event_member == member
        if index is not None:
            keep &= self.event_index == index
        return self.event_time[keep], self.event_direction[keep]


def _grid(t: object) -> np.ndarray:
    t = _array("t", t, 1)
    if t.ndim != 1 or t.size < 2:
        raise ValueError(f"t must be a 1-D grid of at least two times; got shape {t.shape}")
    if not np.all(np.diff(t) > 0):
        i = int(np.argmax(np.diff(t) <= 0))
        raise ValueError(f"t must be strictly increasing; t[{i + 1}] = {t[i + 1]!r} follows t[{i}] = {t[i]!r}")
    return t


def _checked(name: str, value: object, M: int, width: int | None, what: str) -> np.ndarray:
    """The output of a user function on M members as a finite float array (M, width); a named error otherwise."""
    try:
        out = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must return a real array {what}; got {type(value).__name__}") from None
    if out.ndim != 2 or out.shape[0] != M or (width is not None and out.shape[1] != width):
        want = f"({M}, {width})" if width is not None else f"({M}, E)"
        raise ValueError(f"{name} must return an array of shape {want} {what}; got shape {out.shape}")
    return out


def _norm(err: np.ndarray, x: np.ndarray, x_new: np.ndarray, atol: np.ndarray, rtol: float) -> np.ndarray:
    """Hairer's error norm: rms over the states of err / (atol + rtol max(|x|, |x_new|)); inf if not finite."""
    scale = np.maximum(np.abs(x), np.abs(x_new))
    scale *= rtol
    scale += atol
    np.maximum(scale, 1e-300, out=scale)  # atol = 0 on a state that is zero: an error of 0 there is no error
    r = err / scale
    r *= r
    n = r.shape[1]
    if n <= 16:  # numpy's reduction over a short last axis costs more than adding the columns
        total = r[:, 0].copy()
        for j in range(1, n):
            total += r[:, j]
    else:
        total = r.sum(axis=1)
    e = np.sqrt(total / n)
    e[~np.isfinite(e)] = np.inf
    return e


class _Problem:
    """The user's functions bound to the grid: stage evaluations with or without the grid interval."""

    def __init__(self, f, g, q, segments: bool, n: int) -> None:
        self.f, self.g, self.q, self.segments, self.n = f, g, q, segments, n

    def _call(self, fn, t, x, members, seg):
        return fn(t, x, members, seg) if self.segments else fn(t, x, members)

    def rhs(self, t, x, members, seg) -> np.ndarray:
        return np.asarray(self._call(self.f, t, x, members, seg), dtype=np.float64)

    def events(self, t, x, members, seg) -> np.ndarray:
        return np.asarray(self._call(self.g, t, x, members, seg), dtype=np.float64)

    def integrand(self, t, x, members, seg) -> np.ndarray:
        return np.asarray(self._call(self.q, t, x, members, seg), dtype=np.float64)


def _combine(coefficients: np.ndarray, K: np.ndarray) -> np.ndarray:
    """sum_s coefficients[s] K[s] for the first len(coefficients) stages, the same for every element.

    Not a BLAS product: a matrix-vector kernel rounds the rows at the end of a block differently from
    the rest, so a member's result would depend on its place in the batch; a reduction over the
    leading axis adds the stages in order for every element, so each member is computed bit for bit
    as it would be alone.
    """
    return np.multiply(coefficients, K[:coefficients.shape[0]]).sum(axis=0)


def _dp_step(prob: _Problem, tc, x, k1, hs, t_end, members, seg, K, quad: bool):
    """One Dormand-Prince step of sizes ``hs`` from (tc, x) with first stage k1, into the stage array K.

    ``t_end`` is tc + hs, given so that a step forced to a grid point ends on it exactly.  Returns
    (x_new, err, integral increment or None); K[6] is f(t_end, x_new) (the next step's first stage).
    """
    K[0] = k1
    hcol = hs[:, None]
    qsum = None
    if quad:
        qsum = _B[0] * prob.integrand(tc, x, members, seg)
    for s in range(1, 6):
        y = x + hcol * _combine(_A3[s], K)
        ts = t_end if s == 5 else tc + _C[s] * hs
        K[s] = prob.rhs(ts, y, members, seg)
        if quad and _B[s]:
            qsum += _B[s] * prob.integrand(ts, y, members, seg)
    x_new = x + hcol * _combine(_B3, K)
    K[6] = prob.rhs(t_end, x_new, members, seg)
    err = hcol * _combine(_E3, K)
    return x_new, err, (hcol * qsum if quad else None)


def _dense(x, hs, KP, theta):
    """The dense output at fractions ``theta`` of the step: x + h K^T P [theta, theta^2, theta^3, theta^4]."""
    th = theta[:, None]
    return x + hs[:, None] * th * (KP[:, 0] + th * (KP[:, 1] + th * (KP[:, 2] + th * KP[:, 3])))


def _locate(prob: _Problem, tc, x, hs, K, sign, f0, f1, pm, pe, members, seg, event_tol):
    """First roots in time of the crossing pairs (member pm, event pe), on the dense output.

    ``sign`` (per pair) is the last nonzero sign before the step; the bracket in theta is [0, 1] with
    sign*g >= 0 at 0 (``f0``, taken as such) and < 0 at 1 (``f1``: the end of the step, where the dense
    output is the step's solution).  Returns theta of the crossed end of each bracket.
    """
    Kp = K[:, pm]
    KP = np.stack([_combine(_P[:, j, None, None], Kp) for j in range(4)], axis=1)
    xp, hp, tp = x[pm], hs[pm], tc[pm]
    mp, sp = members[pm], seg[pm]
    P = pm.size
    lo, hi = np.zeros(P), np.ones(P)
    flo, fhi = np.maximum(f0, 0.0), f1.copy()
    hi[f0 <= 0.0] = 0.0  # on the surface (or past it) at the start: the crossing is the start
    side = np.zeros(P, dtype=np.int8)  # which end moved last: -1 lo, +1 hi (Illinois halves the other)
    todo = np.flatnonzero((hi - lo) * hp > event_tol)
    it = 0
    while todo.size and it < _ILLINOIS_ITERATIONS:
        a, b, fa, fb = lo[todo], hi[todo], flo[todo], fhi[todo]
        with np.errstate(divide="ignore", invalid="ignore"):
            th = b - fb * (b - a) / (fb - fa)
        bad = ~((th > a) & (th < b)) | (it >= 40)
        th[bad] = 0.5 * (a[bad] + b[bad])
        gv = prob.events(tp[todo] + th * hp[todo], _dense(xp[todo], hp[todo], KP[todo], th), mp[todo], sp[todo])
        fv = sign[todo] * gv[np.arange(todo.size), pe[todo]]
        crossed = fv <= 0.0  # an exact zero is on the surface: the root, taken as crossed
        exact = fv == 0.0
        ti = todo[crossed]
        hi[ti], fhi[ti] = th[crossed], fv[crossed]
        flo[ti[side[ti] == 1]] *= 0.5
        side[ti] = 1
        tl = todo[~crossed]
        lo[tl], flo[tl] = th[~crossed], fv[~crossed]
        fhi[tl[side[tl] == -1]] *= 0.5
        side[tl] = -1
        lo[todo[exact]] = hi[todo[exact]]
        todo = todo[(hi[todo] - lo[todo]) * hp[todo] > event_tol]
        it += 1
    return hi


def integrate(f: Callable, t, x0, *, events: Callable | None = None, quadrature: Callable | None = None,
              rtol: float = 1e-8, atol=1e-10, event_tol: float | None = None, first_step: float | None = None,
              max_step: float = np.inf, max_steps: int = 100_000, segments: bool = False,
              errors: str = "raise", report: Callable | None = None) -> OdeResult:
    """Integrate x' = f(t, x) for a batch of members at once, output on a common grid, with events.

    Parameters
    ----------
    f : callable
        ``f(t, x, members)`` -> x', shape (M_a, n), for t of shape (M_a,), x of shape (M_a, n) and
        ``members`` (M_a,) the indices (into x0) of the members evaluated; ``f(t, x, members, segment)``
        with ``segments=True``.
    t : array_like, shape (T,)
        Output grid, strictly increasing, T >= 2; every member runs from t[0] to t[-1] and no step
        crosses a grid point.
    x0 : array_like, shape (M, n)
        Initial states of the M members, finite.
    events : callable, optional
        ``g(t, x, members)`` -> (M_a, E): the switching functions, each crossing of zero logged.
    quadrature : callable, optional
        ``q(t, x, members)`` -> (M_a, Q): integrands, integrated along every member's solution.
    rtol : float
        Relative tolerance of the local error, in [1e-14, 0.1].
    atol : float or array_like, shape (n,)
        Absolute tolerance of the local error (in the units of each state), nonnegative.
    event_tol : float, optional
        Width in time of the bracket an event is located to; default 1e-12 (t[-1] - t[0]).
    first_step : float, optional
        Initial step; default Hairer's estimate per member.
    max_step : float
        Largest step (a bound where an event function could cross twice in one step).
    max_steps : int
        Largest number of step attempts (accepted and rejected) per member.
    segments : bool
        Pass ``segment`` (M_a,) to f, events and quadrature: the index j of the grid interval
        [t[j], t[j+1]] the evaluation belongs to, so that an input discontinuous at a grid point is
        taken from the interval being integrated at both of its ends.
    errors : {"raise", "nan"}
        A member that fails (step size underflow, ``max_steps``) raises, or is NaN from there on.
    report : callable, optional
        ``report(samples)``: told, as the run goes on, how many grid points every member has
        reached (a progress bar's; T at the end).

    Returns
    -------
    OdeResult
        States on the grid (M, T, n), integrals (M, T, Q), the event log, step counts, outcome.

    Raises
    ------
    ValueError, TypeError
        Bad input, naming the argument; a user function returning the wrong shape.
    RuntimeError
        A member failed, with ``errors="raise"``.
    """
    if not callable(f):
        raise TypeError(f"f must be callable f(t, x, members); got {type(f).__name__}")
    for name, fn in (("events", events), ("quadrature", quadrature)):
        if fn is not None and not callable(fn):
            raise TypeError(f"{name} must be callable {name[0]}(t, x, members) or None; got {type(fn).__name__}")
    errors = _check_errors(errors)
    segments = _flag("segments", segments)
    tg = _grid(t)
    x0 = _array("x0", x0, 2)
    if x0.ndim != 2 or x0.shape[0] < 1 or x0.shape[1] < 1:
        raise ValueError(f"x0 must have shape (M, n) with M >= 1 members and n >= 1 states; got {x0.shape}")
    M, n = x0.shape
    rtol = _real_option("rtol", rtol)
    if not 1e-14 <= rtol <= 0.1:
        raise ValueError(f"rtol must be in [1e-14, 0.1]; got {rtol!r}")
    atol_a = _array("atol", atol, 0)
    if atol_a.ndim > 1 or (atol_a.ndim == 1 and atol_a.shape[0] != n) or (atol_a < 0).any():
        raise ValueError(f"atol must be a nonnegative number or an array of shape ({n},); got {atol!r}")
    atol_a = np.broadcast_to(atol_a, (n,))
    span = float(tg[-1] - tg[0])
    event_tol = 1e-12 * span if event_tol is None else _real_option("event_tol", event_tol)
    unbounded = isinstance(max_step, (int, float, np.floating)) and max_step == np.inf
    max_step = np.inf if unbounded else _real_option("max_step", max_step)
    max_steps = _count("max_steps", max_steps)
    if first_step is not None:
        first_step = _real_option("first_step", first_step)

    prob = _Problem(f, events, quadrature, segments, n)
    T = tg.size
    members = np.arange(M)
    seg = np.zeros(M, dtype=np.intp)
    tc = np.full(M, tg[0])
    x = x0.copy()
    k1 = _checked("f", prob.rhs(tc, x, members, seg), M, n, f"(M_a, n) = ({M}, {n}) for x of shape {x.shape}")
    if not np.isfinite(k1).all():
        bad = ~np.isfinite(k1).all(axis=1)
        raise ValueError(f"f must be finite at t[0], x0; it is not for members {np.flatnonzero(bad)[:8].tolist()}")
    E = 0
    if events is not None:
        g0 = _checked("events", prob.events(tc, x, members, seg), M, None, f"(M_a, E) for x of shape {x.shape}")
        E = g0.shape[1]
    nq = 0
    if quadrature is not None:
        q0 = _checked("quadrature", prob.integrand(tc, x, members, seg), M, None, f"(M_a, Q) for x of shape {x.shape}")
        nq = q0.shape[1]

    nbytes = 8 * M * T * (n + nq)
    if nbytes > _MEMORY_BUDGET:
        raise ValueError(f"the output of {M} members x {T} grid points x {n + nq} values would take "
                         f"{nbytes / 2**30:.1f} GiB, more than the memory budget of {_MEMORY_BUDGET / 2**30:g} GiB; "
                         "pass a coarser grid t or fewer members in x0")
    X = np.full((M, T, n), np.nan)
    X[:, 0] = x0
    Xflat = X.reshape(M * T, n)
    Qout = np.full((M, T, nq), np.nan) if nq else None
    if nq:
        Qout[:, 0] = 0.0
        Qflat = Qout.reshape(M * T, nq)
    steps = np.zeros(M, dtype=np.int64)
    rejected = np.zeros(M, dtype=np.int64)
    verdicts = _Verdicts((M,))
    log = []  # (members, event indices, times, directions, states) per batch of crossings

    # the first step (Hairer's estimate), capped by the first grid interval and max_step
    if first_step is None:
        scale = np.maximum(atol_a + rtol * np.abs(x), 1e-300)
        d0 = np.sqrt(np.mean(np.square(x / scale), axis=1))
        d1 = np.sqrt(np.mean(np.square(k1 / scale), axis=1))
        h0 = np.where((d0 < 1e-5) | (d1 < 1e-5), 1e-6 * span, 0.01 * d0 / np.where(d1 > 0, d1, 1.0))
        h0 = np.minimum(h0, tg[1] - tg[0])
        k2 = prob.rhs(tc + h0, x + h0[:, None] * k1, members, seg)
        d2 = np.sqrt(np.mean(np.square((k2 - k1) / scale), axis=1)) / h0
        dm = np.maximum(d1, d2)
        with np.errstate(divide="ignore", invalid="ignore"):
            h1 = np.where(dm <= 1e-15, np.maximum(1e-6 * span, h0 * 1e-3), (0.01 / dm) ** 0.2)
        h1[~np.isfinite(h1)] = 1e-6 * span
        h = np.minimum(100 * h0, h1)
        h[~(h > 0)] = 1e-6 * span  # a zero tolerance scale (atol = 0 on a zero state) leaves no estimate
    else:
        h = np.full(M, first_step)
    h = np.minimum(h, max_step)

    # the active set: compact arrays of the members still running; a step makes new arrays and puts
    # back the few members whose step was rejected (masked copies cost more than the arithmetic)
    act = members.copy()
    nxt = np.ones(M, dtype=np.intp)  # index of the next grid point of each member
    facold = np.full(M, 1e-4)
    last_rej = np.zeros(M, dtype=bool)
    qacc = np.zeros((M, nq))
    nstep = np.zeros(M, dtype=np.int64)
    nrej = np.zeros(M, dtype=np.int64)
    if E:
        g_a = g0.copy()
        s_prev = np.sign(g0)  # the last nonzero sign of each event function (0: none yet)
    live = np.ones(M, dtype=bool)
    K = np.empty((7, M, n))
    tiny_step = 16 * np.finfo(float).eps * np.maximum(np.abs(tg[:-1]), np.abs(tg[1:]))

    while True:
        Ma = act.size
        seg = nxt - 1
        tgt = tg[nxt]
        rem = tgt - tc
        forced = h >= rem
        hs = np.minimum(h, rem)
        t_end = np.where(forced, tgt, tc + hs)
        x_new, err, dq = _dp_step(prob, tc, x, k1, hs, t_end, act, seg, K, nq > 0)
        en = _norm(err, x, x_new, atol_a, rtol)
        ok = (en <= 1.0) & live

        # controller (Hairer's DOPRI5), every member at once
        fac11 = np.maximum(en, 1e-300) ** _EXPO
        fac = np.minimum(np.maximum(fac11 / facold ** _BETA / _SAFETY, 1 / _FAC_MAX), 1 / _FAC_MIN)
        h_acc = hs / fac
        np.minimum(h_acc, hs, out=h_acc, where=last_rej)
        # a step cut short by a grid point does not shrink the steps after it
        np.maximum(h_acc, h, out=h_acc, where=forced & (hs < h))
        h_new = np.where(ok, h_acc, hs / np.minimum(1 / _FAC_MIN, fac11 / _SAFETY))
        np.minimum(h_new, max_step, out=h_new)
        np.copyto(facold, np.maximum(en, 1e-4), where=ok)
        last_rej = ~ok
        nstep += ok
        nrej += ~ok & live

        cut = None
        if E:
            # events: sign changes over the accepted steps (evaluated on every member: no copies)
            g_b = prob.events(t_end, x_new, act, seg)
            cross = g_b * s_prev < 0
            cross &= ok[:, None]
            pairs = np.flatnonzero(cross)
            if pairs.size:
                cut = np.zeros(Ma, dtype=bool)
                pm, pe = np.divmod(pairs, E)  # compact index of each crossing pair's member, its event
                sign = s_prev[pm, pe]
                theta = _locate(prob, tc, x, hs, K, sign, sign * g_a[pm, pe], sign * g_b[pm, pe], pm, pe,
                                act, seg, event_tol)
                # the first crossing of each member
                order = np.lexsort((theta, pm))
                pm, pe, theta = pm[order], pe[order], theta[order]
                first = np.r_[True, pm[1:] != pm[:-1]]
                em, ee, eth = pm[first], pe[first], theta[first]
                cut[em] = True
                ev_t = np.where(eth >= 1.0, t_end[em], tc[em] + eth * hs[em])
                hcut = ev_t - tc[em]
                moved = hcut > event_tol
                ev_t = np.where(moved, ev_t, tc[em])
                # a fresh step from the start to the event: every stage on the old side of the surface
                xe, ke = x[em], k1[em]
                if moved.any():
                    mv = em[moved]
                    Ke = np.empty((7, mv.size, n))
                    xm, _, dqm = _dp_step(prob, tc[mv], x[mv], k1[mv], hcut[moved], ev_t[moved], act[mv],
                                          seg[mv], Ke, nq > 0)
                    xe[moved], ke[moved] = xm, Ke[6]
                    if nq:
                        qacc[mv] += dqm
                direction = -s_prev[em, ee]
                log.append((act[em], ee, ev_t, direction.astype(np.int8), xe.copy()))
                # the member restarts at the event (or, cut at its start, retries from there)
                x[em], k1[em], tc[em] = xe, ke, ev_t
                ge = prob.events(ev_t, xe, act[em], seg[em])
                s_prev[em] = np.where(ge != 0, np.sign(ge), s_prev[em])
                s_prev[em, ee] = direction
                g_a[em] = ge
                h_new[em] = np.minimum(h_new[em], h[em])
                nstep[em[~moved]] -= 1  # a cut of zero length is no step
                plain = ok & ~cut
            else:
                plain = ok
            stay = np.flatnonzero(~plain)
            g_b[stay] = g_a[stay]
            g_a = g_b
            # the cut members' signs were set at their events (the crossed one forced to its new side)
            s_prev = np.where(plain[:, None] & (g_a != 0), np.sign(g_a), s_prev)

        # advance the members whose step stands as taken: the new arrays, the few others put back
        adv = ok if cut is None else ok & ~cut
        stay = np.flatnonzero(~adv)
        x_new[stay] = x[stay]
        x = x_new
        k_new = K[6].copy()
        k_new[stay] = k1[stay]
        k1 = k_new
        tc = np.where(adv, t_end, tc)
        if nq:
            dq[stay] = 0.0
            qacc += dq
        # grid arrivals: the plain forced steps, and event cuts that ended on the grid point
        arrived = adv & forced
        if cut is not None:
            arrived |= cut & (tc == tgt)
        arrived = np.flatnonzero(arrived)
        if arrived.size:
            am, j = act[arrived], nxt[arrived]
            rows = am * T + j  # rows of the flat (M T, n) view: one index array, cheaper than two
            Xflat[rows] = x[arrived]
            if nq:
                Qflat[rows] = qacc[arrived]
            j += 1
            done = j >= T
            live[arrived[done]] = False
            j[done] = T - 1  # keeps the index valid; the member no longer steps
            nxt[arrived] = j
            if segments:
                fresh = arrived[~done]
                if fresh.size:
                    k1[fresh] = prob.rhs(tc[fresh], x[fresh], act[fresh], nxt[fresh] - 1)
        h = h_new
        if report is not None and arrived.size:
            report(int(nxt[live].min()) if live.any() else T)

        # failures: step-size underflow and too many attempts
        tiny = live & (h < tiny_step[nxt - 1])
        over = live & (nstep + nrej >= max_steps)
        for mask, why in ((tiny, "the step size fell below the resolution of t"),
                          (over, f"max_steps = {max_steps} step attempts were not enough")):
            if mask.any():
                for i in np.flatnonzero(mask):
                    because = " (f or the state was not finite there)" if mask is tiny and en[i] == np.inf else ""
                    verdicts.add(members == act[i], RuntimeError,
                                 f"integrate: {why} at t = {tc[i]:.6g}{because}{{at}}")
                live &= ~mask
                if errors == "raise":
                    verdicts.raise_first()

        # compact the active set when it has shrunk by a quarter (copies cost more than idle members)
        nlive = int(np.count_nonzero(live))
        if nlive < 0.75 * Ma:
            steps[act], rejected[act] = nstep, nrej
            if nlive == 0:
                break
            keep = np.flatnonzero(live)
            act, tc, x, k1, h, nxt = act[keep], tc[keep], x[keep], k1[keep], h[keep], nxt[keep]
            facold, last_rej, qacc, live = facold[keep], last_rej[keep], qacc[keep], live[keep]
            nstep, nrej = nstep[keep], nrej[keep]
            if E:
                g_a, s_prev = g_a[keep], s_prev[keep]
            K = np.empty((7, keep.size, n))
        else:
            h[~live] = 0.0  # idle members take steps of zero length at their end time

    if report is not None:
        report(T)
    outcome = verdicts.finish("integrate", errors)
    if log:
        em, ee, et, ed, ex = (np.concatenate(a) for a in zip(*log))
        order = np.lexsort((et, em))
        em, ee, et, ed, ex = em[order], ee[order], et[order], ed[order], ex[order]
    else:
        em = ee = np.zeros(0, dtype=np.intp)
        et, ed, ex = np.zeros(0), np.zeros(0, dtype=np.int8), np.zeros((0, n))
    return OdeResult(t=tg, x=X, integrals=Qout, event_member=em, event_index=ee, event_time=et,
                     event_direction=ed, event_x=ex, steps=steps, rejected=rejected, outcome=outcome)
