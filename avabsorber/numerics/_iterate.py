"""Batched fixed-point iterations whose members leave the working set as they converge.

Both doubling solvers (the Smith iteration of :mod:`.lyapunov` and the SDA of
:mod:`._sda`) advance a stack of small matrices together; a few slow members
must not make the whole stack pay, so finished and broken members are dropped
from the working set, but only when that shrinks it noticeably (compaction
copies every array of the state).
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from ._parallel import _blockwise

try:  # the ufunc behind np.linalg.inv (see _inv)
    from numpy.linalg._umath_linalg import inv as _INV
except ImportError:  # pragma: no cover
    _INV = None

__all__: list = []


def _inv(M: np.ndarray) -> tuple:
    """Inverses of a stack, and a mask of the members that could be inverted.

    The members that cannot be inverted (exactly singular in LU, or not
    finite) are replaced by the identity and reported, so the others need
    not be solved again one by one.  numpy's own inverse ufunc is called
    directly where it exists: ``np.linalg.inv`` computes exactly the same
    numbers but costs 8 us of Python per call (its error-state bookkeeping),
    more than the inversion of a 6 x 6 stack of a few members, and refuses
    the whole stack when one member is singular.
    """
    if _INV is None:  # pragma: no cover - numpy without the private ufunc
        return _inv_checked(M)
    with np.errstate(all="ignore"):
        out = _INV(M, signature="d->d")
    ok = np.isfinite(out).all(axis=(-1, -2))
    if not ok.all():
        out[~ok] = np.eye(M.shape[-1])
    return out, ok


def _inv_checked(M: np.ndarray) -> tuple:
    """:func:`_inv` by ``np.linalg.inv``: the whole stack, else the members one by one."""
    try:
        out = np.linalg.inv(M)
        ok = np.isfinite(out).all(axis=(-1, -2))
    except np.linalg.LinAlgError:
        out, ok = np.empty_like(M), np.ones(M.shape[:-2], dtype=bool)
        for i in np.ndindex(M.shape[:-2]):
            try:
                out[i] = np.linalg.inv(M[i])
            except np.linalg.LinAlgError:
                ok[i] = False
        ok &= np.isfinite(out).all(axis=(-1, -2))
    out[~ok] = np.eye(M.shape[-1])
    return out, ok


def _converge(step: Callable, state: tuple, result: int, max_iter: int) -> tuple:
    """Iterate ``state = step(state)`` on flat (b, ...) stacks until every member is done.

    ``step(state)`` returns ``(state, done, broken)``, masks over the members of
    the current working set.  Returns ``(out, converged)``: ``state[result]``
    of every member at the iteration where it was done, and a mask of the
    members that got there (broken ones and those still running after
    ``max_iter`` steps are not converged; their ``out`` is uninitialised).
    """
    b = state[0].shape[0]
    out = np.empty_like(state[result])
    converged = np.zeros(b, dtype=bool)
    active = np.arange(b)
    # A member's result is its state at the first iteration it is done, whatever else shares its
    # stack: results do not depend on how a batch is split into blocks, chunks or workers.
    recorded = np.zeros(b, dtype=bool)
    with np.errstate(all="ignore"):
        for _ in range(max_iter):
            state, done, broken = step(state)
            new = done & ~recorded
            if new.any():
                out[active[new]] = state[result][new]
                converged[active[new]] = True
                recorded |= new
            elif not broken.any():
                continue  # nothing finished: no bookkeeping (most iterations)
            finished = recorded | broken
            count = int(np.count_nonzero(finished))
            if count == active.size:
                break
            if count * 4 >= active.size:
                keep = ~finished
                active, recorded = active[keep], recorded[keep]
                state = tuple(s[keep] for s in state)
    return out, converged


def _run_blocks(kernel: Callable, size: int) -> None:
    """``kernel(slice)`` over cache-sized blocks of a batch of ``size`` members."""
    _blockwise(kernel, size)
