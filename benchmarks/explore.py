"""Benchmark of the interactive explorer: the median time of one update of the paper's absorber.

Usage::

    python benchmarks/explore.py              # 15 updates per design kind (default)
    python benchmarks/explore.py --updates 40

An update is what follows one slider move: :meth:`Explorer.update`, which
includes the checks of the new value, the batched design of every point of
the xi grid (61 points by default, one call) with its state covariance, J
and r.m.s. of every output, and the one design at the current values with
its covariance, J, r.m.s., ISO 2631-1 a_w and frequency responses (200
frequencies).  Its target is 100 ms.  Beside it, the redraw of the widget
app (:class:`ExplorerFigure`'s line data set and rescaled, then the figure
rendered to the PNG the image widget shows); a browser adds the transfer
and the decoding of that image.

Each design kind of the explorer's selector is timed on the same sequence of
slider moves (rho1, kd, xi and V in turn, each to a new value), after one
update that warms the caches; BLAS threads pinned to 1 (6x6 matrices gain
nothing from threads).  The machine's load average is printed with the
times: on a shared 2-core machine the times scale with it.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
from threadpoolctl import threadpool_limits

from avabsorber.apps.explore import Explorer, ExplorerFigure

MOVES = (("rho1", (2e4, 8e4)), ("kd", (900.0, 1600.0)), ("xi", (0.3, 0.7)), ("V", (15.0, 35.0)))


def moves(count: int):
    """``count`` slider moves cycling through MOVES, each to the other end of its pair."""
    for i in range(count):
        name, (a, b) = MOVES[i % len(MOVES)]
        yield name, a if (i // len(MOVES)) % 2 == 0 else b


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--updates", type=int, default=15, help="slider moves timed per design kind")
    args = parser.parse_args(argv)
    explorer = Explorer()
    figure = ExplorerFigure(explorer)
    print(f"paper's absorber, {explorer.points} xi points, {explorer.frequency.size} frequencies, "
          f"{args.updates} updates per kind; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print(f"{'kind':<10} {'update median':>14} {'update max':>11} {'update CPU':>11} {'redraw median':>14}   "
          "target 100 ms (update)")
    with threadpool_limits(limits=1):
        for kind in explorer.controls:
            explorer.update(control=kind)  # warms the caches of this kind
            updates, cpu, redraws = [], [], []
            for name, value in moves(args.updates):
                t0, c0 = time.perf_counter(), time.process_time()
                data = explorer.update(**{name: value})
                t1, c1 = time.perf_counter(), time.process_time()
                figure.update(data)
                figure.png()
                t2 = time.perf_counter()
                updates.append(t1 - t0)
                cpu.append(c1 - c0)
                redraws.append(t2 - t1)
            u, c, r = (1e3 * np.array(x) for x in (updates, cpu, redraws))
            verdict = "met" if np.median(u) <= 100 else "NOT met"
            print(f"{kind:<10} {np.median(u):11.1f} ms {u.max():8.1f} ms {np.median(c):8.1f} ms {np.median(r):11.1f} ms"
                  f"   {verdict}")
    print(f"load average afterwards {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
