"""Run batched kernels block by block, on the caller and on worker processes.

Two levels:

- :func:`_blockwise`: a kernel over cache-sized blocks of one stack (a 6 x 6
  float64 block of 1024 members is 288 kB; within a block the stacked
  products run at about twice the speed they reach on a whole large batch).
  ``AVABSORBER_THREADS`` runs blocks on that many threads (default 1).
- :func:`_map_chunks`: a whole pipeline (check, transform, solve, measure)
  over chunks of a batch, so memory stays bounded by a chunk whatever the
  batch size, with ``workers`` in the style of ``scipy.fft``: the caller
  takes chunks from the front and ``workers - 1`` processes from the back.
  Processes, not threads: on the 2-core machine this project is measured on,
  two threads run a batched CARE 1.25x faster than one (the Python between
  numpy calls holds the GIL), two processes 1.7x.  Every member's result
  depends only on that member, so it is the same for any number of workers.
"""

from __future__ import annotations

import atexit
import multiprocessing
import numbers
import os
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from typing import Callable

import numpy as np

__all__: list = []

_POOL: ThreadPoolExecutor | None = None
_PROCESSES: ProcessPoolExecutor | None = None
_IN_WORKER = False

_BLOCK = 1024
# Batches below this many members run in the caller by default: a process costs about 1 ms of
# pickling and messages per chunk (and its first start, once, about 0.3 s).
_PARALLEL_MIN = 4096


def _threads() -> int:
    value = os.environ.get("AVABSORBER_THREADS", "")
    if value:
        try:
            n = int(value)
        except ValueError:
            raise ValueError(f"AVABSORBER_THREADS must be a positive integer; got {value!r}") from None
        if n < 1:
            raise ValueError(f"AVABSORBER_THREADS must be a positive integer; got {value!r}")
        return n
    return 1


def _blockwise(kernel, size: int, block: int = _BLOCK) -> None:
    """Call ``kernel(slice)`` for consecutive blocks covering range(size)."""
    global _POOL
    parts = [slice(s, min(size, s + block)) for s in range(0, size, block)]
    threads = min(_threads(), len(parts))
    if threads <= 1:
        for part in parts:
            kernel(part)
        return
    if _POOL is None or _POOL._max_workers < threads:
        _POOL = ThreadPoolExecutor(max_workers=threads, thread_name_prefix="avabsorber")
    for future in [_POOL.submit(kernel, part) for part in parts]:
        future.result()


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def _check_workers(workers: object) -> int | None:
    """``workers`` as scipy.fft takes it: None (default), a positive count, or negative from the core count."""
    if workers is None:
        return None
    if isinstance(workers, (bool,)) or not isinstance(workers, numbers.Integral):
        raise TypeError(f"workers must be an integer or None; got {type(workers).__name__} {workers!r}")
    workers = int(workers)
    cores = _cores()
    count = workers if workers > 0 else cores + 1 + workers
    if workers == 0 or count < 1:
        raise ValueError(f"workers must be a nonzero integer, negative counting back from the {cores} cores "
                         f"(-1: all); got {workers}")
    return count


def _count(workers: int | None, size: int) -> int:
    """How many workers a batch of ``size`` members gets (the caller counts as one)."""
    if _IN_WORKER:  # inside one of our workers: never nest pools
        return 1
    if workers is None:  # by default not inside another multiprocessing child either (its pool owns the cores)
        return _cores() if size >= _PARALLEL_MIN and multiprocessing.parent_process() is None else 1
    return max(1, min(workers, -(-size // _BLOCK)))


def _mark_worker() -> None:
    global _IN_WORKER
    _IN_WORKER = True


def _processes(count: int) -> ProcessPoolExecutor:
    """A persistent pool of ``count`` processes (forkserver where available: no fork of a threaded caller)."""
    global _PROCESSES
    if _PROCESSES is None or _PROCESSES._max_workers < count:
        if _PROCESSES is not None:
            # joined, not abandoned: a pool left running holds its queues' semaphores until the
            # interpreter exits, which the resource tracker then reports as leaked
            _PROCESSES.shutdown(wait=True, cancel_futures=True)
        methods = multiprocessing.get_all_start_methods()
        context = multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
        if "forkserver" in methods:
            context.set_forkserver_preload(["avabsorber.numerics"])
        _PROCESSES = ProcessPoolExecutor(max_workers=count, mp_context=context, initializer=_mark_worker)
    return _PROCESSES


_CHUNK_THREADS: ThreadPoolExecutor | None = None


@atexit.register
def _shutdown() -> None:
    """Join the pools at interpreter exit, the process pool first (its workers and queues released in order)."""
    global _PROCESSES, _CHUNK_THREADS, _POOL
    for pool in (_PROCESSES, _CHUNK_THREADS, _POOL):
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
    _PROCESSES = _CHUNK_THREADS = _POOL = None


def _threads_pool(count: int) -> ThreadPoolExecutor:
    """A persistent pool of ``count`` threads, the default helpers (safe in any program).

    Its own pool, not :func:`_blockwise`'s: a chunk that runs its blocks on
    threads must never wait for a thread of the pool it occupies.
    """
    global _CHUNK_THREADS
    if _CHUNK_THREADS is None or _CHUNK_THREADS._max_workers < count:
        _CHUNK_THREADS = ThreadPoolExecutor(max_workers=count, thread_name_prefix="avabsorber-chunks")
    return _CHUNK_THREADS


def _map_chunks(task: Callable, inputs: Callable, write: Callable, size: int, workers: int | None,
                chunk: int = _BLOCK) -> None:
    """``write(part, task(*inputs(part)))`` for chunks ``part`` (slices) covering range(size).

    With one worker everything runs in the caller, chunk after chunk (memory:
    one chunk of temporaries).  With more, ``workers - 1`` processes take
    chunks of up to 16 blocks from the back of the batch, at most one each in
    flight, while the caller works through blocks from the front.  ``task``
    must be a module-level function (it is pickled by name).
    """
    count = _count(workers, size)
    if count <= 1:
        for start in range(0, size, chunk):
            part = slice(start, min(size, start + chunk))
            write(part, task(*inputs(part)))
        return
    pool = _processes(count - 1) if workers is not None else _threads_pool(count - 1)
    share = -(-size // (2 * count))  # each process about two chunks: the load evens out
    big = min(16 * chunk, max(chunk, -(-share // chunk) * chunk))
    front, back = 0, size
    inflight: dict = {}
    try:
        _feed(task, inputs, write, pool, count, chunk, big, front, back, inflight)
    finally:  # an error in a chunk (or an interrupt): nothing of this call is left queued in the pool
        for future in inflight:
            future.cancel()


def _feed(task, inputs, write, pool, count, chunk, big, front, back, inflight) -> None:
    """The loop of :func:`_map_chunks`: the caller works from the front while the pool takes chunks from the back."""
    while front < back or inflight:
        while front < back and len(inflight) < count - 1:
            part = slice(max(front, back - big), back)
            back = part.start
            inflight[pool.submit(task, *inputs(part))] = part
        if front < back:
            part = slice(front, min(back, front + chunk))
            front = part.stop
            write(part, task(*inputs(part)))
        else:
            future = next(iter(inflight))
            write(inflight.pop(future), future.result())
        for future in [f for f in inflight if f.done()]:
            write(inflight.pop(future), future.result())


def _block(M: np.ndarray, shape: tuple, part: slice) -> np.ndarray:
    """Members ``part`` (flat C-order indices) of a broadcast (*shape, r, c) array, as a contiguous stack.

    Only the block is copied: a broadcast view (a Q shared by the batch) is
    never expanded to the whole batch.
    """
    core = M.shape[len(shape):]
    if M.flags.c_contiguous:
        # the member count given, not -1: a member of size zero (B of shape (n, 0)) leaves -1 undetermined
        return M.reshape((int(np.prod(shape, dtype=np.int64)),) + core)[part]
    if not shape:
        return np.ascontiguousarray(M)[None][part]
    idx = np.unravel_index(np.arange(part.start, part.stop), shape)
    return np.ascontiguousarray(M[idx])


def _check_client(client: object) -> None:
    """Refuse a ``client=`` that is not a Dask client (anything with ``map`` and ``scatter``), by name."""
    if client is not None and not (callable(getattr(client, "map", None))
                                   and callable(getattr(client, "scatter", None))):
        raise TypeError(f"client must be a dask.distributed.Client (with map and scatter methods); "
                        f"got {type(client).__name__}")
