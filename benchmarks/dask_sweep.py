"""The overhead of Dask over plain numpy for a large sweep on one machine.

Usage::

    python benchmarks/dask_sweep.py                    # 10^5 LQR designs of the paper's absorber
    python benchmarks/dask_sweep.py --points 20000 --control passive

One sweep of ``--points`` designs (the damping ratio and the absorber's
stiffness varied, full-size arrays: the worst case for what travels to the
workers), each once:

- plain numpy in this process (``sweep(...)``);
- a LocalCluster of processes (``--workers`` workers of one thread each),
  ``sweep(..., client=client)``, the cluster started before the clock, with
  Dask's defaults;
- the same without the ``MALLOC_TRIM_THRESHOLD_=65536`` that Dask's nanny
  sets in its workers' environment by default
  (``distributed.nanny.pre-spawn-environ``): it makes glibc hand every freed
  block above 64 kB back to the system, and the batched solvers' temporaries
  are such blocks, so each chunk pays page faults for them (measured: a
  chunk of 4096 passive designs 0.37-0.48 s in such a worker, 0.23-0.26 s
  without the variable, 0.16-0.18 s in the calling process);
- a LocalCluster of threads in this process (one worker, ``--workers``
  threads).

Printed: each time, its ratio to numpy, whether the results are equal bit
for bit, and whether Dask warned of a large graph.  BLAS threads are pinned
to 1 in the workers and here.  Times are of one run each (a sweep of 10^5
LQR designs takes seconds); on a machine shared with other work they vary
by some tens of percent.
"""

from __future__ import annotations

import argparse
import os
import time
import warnings

for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")  # inherited by the cluster's worker processes

import numpy as np


def _values(points: int) -> dict:
    """The paper's absorber and weights, the damping ratio and the absorber's stiffness varied together."""
    import avabsorber as av
    from avabsorber.apps.paper import data as paper
    from avabsorber.apps.paper.compute import absorber_values

    p = paper.reference_parameters()
    values = absorber_values(p, av.damping_from_ratio(np.linspace(0.05, 1.5, points), p["ms"], p["k"]))
    values["kd"] = values["kd"] * np.linspace(0.8, 1.2, points)
    return values | dict(paper.WEIGHTS_ACTIVE)


def _timed(run) -> tuple:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        t0 = time.perf_counter()
        result = run()
        elapsed = time.perf_counter() - t0
    large = any("large graph" in str(w.message) for w in caught)
    return elapsed, result, large


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--points", type=int, default=100_000)
    parser.add_argument("--control", choices=("passive", "lqr"), default="lqr")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--chunk-size", type=int, default=4096)
    args = parser.parse_args()

    import avabsorber as av
    from dask.distributed import Client, LocalCluster
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)
    values = _values(args.points)
    sweep = lambda **extra: av.sweep("absorber", control=args.control, W=1.0, chunk_size=args.chunk_size,
                                     progress=False, **values, **extra)
    sweep_small = lambda **extra: av.sweep("absorber", control=args.control, W=1.0, chunk_size=8,
                                           progress=False, **{k: (v[:64] if np.ndim(v) else v)
                                                              for k, v in values.items()}, **extra)
    sweep_small()  # imports and the model's first load outside the clock
    base, expected, _ = _timed(sweep)
    rows = [("numpy (this process)", base, True, False)]
    import dask

    processes = dict(n_workers=args.workers, threads_per_worker=1, processes=True)
    untrimmed = {k: v for k, v in dask.config.get("distributed.nanny.pre-spawn-environ").items()
                 if k != "MALLOC_TRIM_THRESHOLD_"}
    engines = ((f"Dask, {args.workers} processes x 1 thread", processes, {}),
               (f"  the same, no MALLOC_TRIM_THRESHOLD_", processes,
                {"distributed.nanny.pre-spawn-environ": untrimmed}),
               (f"Dask, 1 process x {args.workers} threads",
                dict(n_workers=1, threads_per_worker=args.workers, processes=False), {}))
    for label, options, config in engines:
        with dask.config.set(config), LocalCluster(dashboard_address=":0", **options) as cluster, \
                Client(cluster) as client:
            sweep_small(client=client)  # the workers' imports and model loads outside the clock
            elapsed, result, large = _timed(lambda: sweep(client=client))
        same = np.array_equal(result.J, expected.J) and all(
            np.array_equal(result.rms[o], expected.rms[o]) for o in expected.rms)
        rows.append((label, elapsed, same, large))
    print(f"sweep of {args.points} {args.control} designs of the paper's absorber, chunks of {args.chunk_size}")
    print(f"{'engine':36s} {'time [s]':>9s} {'/ numpy':>8s}  equal  large-graph warning")
    for label, elapsed, same, large in rows:
        print(f"{label:36s} {elapsed:9.2f} {elapsed / base:8.2f}  {'yes' if same else 'NO':5s}  "
              f"{'YES' if large else 'no'}")


if __name__ == "__main__":  # the process pool's workers import this file: run only in the parent
    main()
