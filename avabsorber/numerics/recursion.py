"""The recursion of a discretised linear system, x[k+1] = Phi x[k] + G u[k], y[k] = C x[k], batched.

One implementation for every simulation of the runtime (sampled roads, exactly
delayed roads, profiles and events): the caller discretises (ZOH, FOH, or the
split steps of an exact delay) and :func:`lti_recursion` runs it, in chunks of
the time axis, down one of two equivalent recursions chosen by the size of a
step: the plain one step by step, or, when a step is small enough that the
interpreter's overhead dominates, the blocked one (the same sums regrouped so
that Python loops over about 3 sqrt(T) steps; measured crossover below).  An
overflow (an unstable system) is refused by name, never returned as inf.
"""

from __future__ import annotations

import math

import numpy as np

from ._checks import _at, _transpose

__all__ = ["lti_recursion"]


def lti_recursion(Phi, G, C, u, x=None, report=None) -> tuple:
    """(y, x_end) of x[k+1] = Phi x[k] + G u[k], y[k] = C x[k] over the T samples of u.

    Parameters
    ----------
    Phi : ndarray, shape (*S, n, n)
    G : ndarray, shape (*S, n, c)
    C : ndarray, shape (*S, p, n)
    u : ndarray, shape (T, *S, R, c)
        Inputs (broadcasting to that shape: shared by designs or realisations).
    x : ndarray, shape (*S, R, n), optional
        Initial state; zero if omitted.
    report : callable, optional
        ``report(steps done)`` after each chunk of the time axis (a progress bar's).

    Returns
    -------
    y : ndarray, shape (T, *S, R, p)
        Outputs at steps 0 .. T-1 (y[k] from x[k], before u[k] acts).
    x_end : ndarray, shape (*S, R, n)
        The state after the last step.

    Raises
    ------
    ValueError
        If the states overflow (the system has unstable modes), naming the batch indices.
    """
    shape, n = Phi.shape[:-2], Phi.shape[-1]
    T, R, p = u.shape[0], u.shape[-2], C.shape[-2]
    x = np.zeros(shape + (R, n)) if x is None else x
    PhiT = np.ascontiguousarray(_transpose(Phi))
    GT = np.ascontiguousarray(_transpose(G))
    CT = np.ascontiguousarray(_transpose(C))
    y = np.empty((T,) + shape + (R, p))
    size = int(np.prod(shape, dtype=int)) * R
    block = max(1, min(T, _CHUNK_ELEMENTS // max(1, size * n)))
    recursion = _blocked if size * n * (n + p) < _BLOCKED_BELOW else _steps
    with np.errstate(over="ignore", invalid="ignore"):  # overflow is refused by name below
        for start in range(0, T, block):
            stop = min(T, start + block)
            drive = np.broadcast_to(u[start:stop] @ GT, (stop - start,) + shape + (R, n))
            y[start:stop], x = recursion(PhiT, drive, CT, x)
            if report is not None:
                report(stop)
    if not (np.isfinite(y).all() and np.isfinite(x).all()):
        finite_y = np.isfinite(np.moveaxis(y, 0, -1)).reshape(shape + (-1,)).all(axis=-1)
        bad = ~(finite_y & np.isfinite(x).reshape(shape + (-1,)).all(axis=-1))
        raise ValueError(f"the simulation overflowed{_at(bad)}: the states grow beyond floating-point range "
                         "(A has unstable modes); simulate fewer steps or a stable system")
    return y, x


# The time axis is taken in chunks of at most this many states (memory: a few chunks, whatever T).
# 2 MiB of states, so that a chunk's arrays stay in the processor's cache: measured on this machine
# (4 MiB of L2 a core), 1.4-2x faster than chunks of 32 MiB (benchmarks/run.py simulate).
_CHUNK_ELEMENTS = 2**18
# A step of the plain recursion costs the interpreter a few microseconds whatever its size. Below this
# many multiply-adds a step (designs x realisations x n (n + p)) that overhead dominates, and the
# blocked recursion (Python loops over about 3 sqrt(b) of the b steps, three times the arithmetic)
# is faster: measured on this 2-core machine, one BLAS thread, 13x at 72 (one road), 2.6-3x at 300-600,
# 1.25x at 2300, 1.0x at 3500, 0.9x at 4600 (benchmarks/run.py simulate).
_BLOCKED_BELOW = 3072


def _steps(PhiT: np.ndarray, drive: np.ndarray, CT: np.ndarray, x: np.ndarray) -> tuple:
    """(y, x_end) of x[k+1] = x[k] Phi' + drive[k], y[k] = x[k] C', step by step (shapes as :func:`_blocked`)."""
    xs = np.empty(drive.shape)
    for k in range(drive.shape[0]):
        xs[k] = x
        x = x @ PhiT + drive[k]
    return xs @ CT, x


def _blocked(PhiT: np.ndarray, drive: np.ndarray, CT: np.ndarray, x: np.ndarray) -> tuple:
    """(y, x_end) of x[k+1] = x[k] Phi' + drive[k], y[k] = x[k] C', from x[0] = x, over the b steps of ``drive``.

    In blocks of L steps (about sqrt(b)), so that Python loops over about
    2 L + b/L steps instead of b: the forced response z of every block from a
    zero state runs for all blocks at once (one matrix product a step and
    design), the block starts s follow from s[j+1] = s[j] (Phi^L)' + z[j, L],
    and x[jL + i] = s[j] (Phi^i)' + z[j, i].  The same sums as the step-by-step
    recursion, grouped differently (agreement to rounding is tested).  L is
    kept below b R / n, so the powers of Phi never take more memory than the
    block's states.  Shapes: PhiT (*S, n, n), drive (b, *S, R, n), CT (*S, n, p),
    x (*S, R, n).
    """
    b, n, p, R = drive.shape[0], PhiT.shape[-1], CT.shape[-1], x.shape[-2]
    S = PhiT.shape[:-2]
    L = max(1, min(math.isqrt(b), b * R // n))
    nb = -(-b // L)
    # (*S, L, nb R, n): step i of every block as one matrix of rows (block, realisation)
    blocks = np.zeros((nb * L,) + drive.shape[1:])
    blocks[:b] = drive
    blocks = np.moveaxis(blocks.reshape((nb, L) + drive.shape[1:]), (0, 1), (-3, -4)).reshape(S + (L, nb * R, n))
    z = np.empty(S + (L, nb * R, n))  # the blocks' forced responses: z[..., i, :, :] after i steps
    z[..., 0, :, :] = 0.0
    powers = np.empty(S + (L + 1, n, n))  # (Phi^i)'
    powers[..., 0, :, :] = np.eye(n)
    for i in range(L):
        if i + 1 < L:
            np.matmul(z[..., i, :, :], PhiT, out=z[..., i + 1, :, :])
            z[..., i + 1, :, :] += blocks[..., i, :, :]
        np.matmul(powers[..., i, :, :], PhiT, out=powers[..., i + 1, :, :])
    if not np.isfinite(powers).all():
        # a fast unstable mode: Phi^i overflows even where the states stay finite (an unexcited
        # mode, a zero state), and inf * 0 would refuse a valid run; the plain recursion decides
        return _steps(PhiT, drive, CT, x)
    ends = z[..., L - 1, :, :] @ PhiT + blocks[..., L - 1, :, :]
    blocks = None  # its memory, before the states are formed
    starts = np.empty(S + (nb * R, n))
    for j in range(nb):
        rows = slice(j * R, (j + 1) * R)
        starts[..., rows, :] = x
        x = x @ powers[..., L, :, :] + ends[..., rows, :]
    last = b - (nb - 1) * L  # steps in the last block
    x = starts[..., -R:, :] @ powers[..., last, :, :] + (z[..., last, -R:, :] if last < L else ends[..., -R:, :])
    for i in range(L):  # the states: z[j, i] + s[j] (Phi^i)'
        z[..., i, :, :] += starts @ powers[..., i, :, :]
    y = z.reshape(S + (L * nb * R, n)) @ CT  # (*S, L nb R, p)
    y = np.moveaxis(y.reshape(S + (L, nb, R, p)), (-4, -3), (1, 0))  # (nb, L, *S, R, p)
    return y.reshape((nb * L,) + S + (R, p))[:b], x
