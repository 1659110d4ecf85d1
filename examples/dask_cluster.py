"""A sweep, a many-start optimisation and a Pareto front on one Dask cluster, end to end.

Run it with ``python examples/dask_cluster.py`` (``pip install -e ".[dask]"``
first).  It starts a LocalCluster of worker *processes* on this machine; for
a real cluster, replace ``LocalCluster(...)`` by the scheduler's address,
``Client("tcp://scheduler:8786")``, with avabsorber installed on every worker
(the workers load the models by name or path themselves).

The ``if __name__ == "__main__":`` guard below is needed: worker processes are
started by importing this file again (the "spawn" start method), and without
the guard each of them would start a cluster of its own.  A notebook or a
client of a remote scheduler needs no guard.

What travels to the workers is small: a sweep scatters its grid's definition
(the values before broadcasting) once and sends each task the bounds of its
chunk; ``optimise`` sends each task the problem's definition and its group of
starts; ``pareto_front`` one weighting per task.  Each result equals the one
computed without a client, bit for bit (for ``optimise``: with the same
``chunk_size``; by default a client spreads the starts over its worker
threads).

Dask's nanny sets ``MALLOC_TRIM_THRESHOLD_=65536`` in its workers' environment,
which makes the batched solvers' temporaries cost page faults in every chunk
(``benchmarks/dask_sweep.py``); the cluster below is started without it.
"""

import time

import dask
import numpy as np
from dask.distributed import Client, LocalCluster

import avabsorber as av
from avabsorber.apps.pareto import pareto_front

PARAMETERS = dict(ms=454.5, mn=45.45, md=22.725, k=27625.0, c=2801.0, kp=221000.0, kd=1272.3, cd=95.2)
WEIGHTS = dict(rho1=5e4, rho2=5e3, rho3=1e-5)


def main() -> None:
    W = av.road_intensity(("iso", "C"), 25.0)
    xi = np.linspace(0.05, 1.5, 200)[:, None]
    rho3 = np.logspace(-7, -3, 50)[None, :]
    grid = dict(PARAMETERS, c=av.damping_from_ratio(xi, PARAMETERS["ms"], PARAMETERS["k"]))
    environ = {k: v for k, v in dask.config.get("distributed.nanny.pre-spawn-environ").items()
               if k != "MALLOC_TRIM_THRESHOLD_"}
    with dask.config.set({"distributed.nanny.pre-spawn-environ": environ}), \
            LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=":0") as cluster, \
            Client(cluster) as client:
        t0 = time.perf_counter()
        sweep = av.sweep("absorber", control="lqr", W=W, client=client, chunk_size=2000,
                         **grid, rho1=WEIGHTS["rho1"], rho2=WEIGHTS["rho2"], rho3=rho3)
        i, j = np.unravel_index(np.argmin(sweep.J), sweep.J.shape)
        print(f"sweep of {sweep.J.size} LQR designs: least J {sweep.J[i, j]:.4g} at xi = {xi[i, 0]:.3f}, "
              f"rho3 = {rho3[0, j]:.2g} ({time.perf_counter() - t0:.1f} s)")

        t0 = time.perf_counter()
        best = av.optimise("absorber", ["kd", "cd", "c"], None, "J", starts=200, client=client, W=W,
                           **PARAMETERS, **WEIGHTS)
        b = best.best
        print(f"optimise from {len(best.fun)} starts: J {best.fun[b]:.4g} at "
              + ", ".join(f"{k} = {v:.4g}" for k, v in zip(best.vary, best.x[b]))
              + f"; {int(best.converged.sum())} converged ({time.perf_counter() - t0:.1f} s)")

        t0 = time.perf_counter()
        front = pareto_front("absorber", W=W, client=client, **PARAMETERS)
        print(f"Pareto front: {int(front.front.sum())} of {len(front.front)} weightings non-dominated "
              f"({time.perf_counter() - t0:.1f} s)")


if __name__ == "__main__":  # worker processes import this file again: only the parent runs the study
    main()
