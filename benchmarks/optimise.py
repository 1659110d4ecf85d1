"""Benchmark of the optimiser: the paper's absorber, (kd, cd, c) optimised for J (issue 12's figures).

Usage::

    python benchmarks/optimise.py           # passive and active absorber
    python benchmarks/optimise.py --starts 4

Rows: the problem, ours (``avabsorber.vehicle.optimisation``: L-BFGS-B with exact
gradients, the starts batched), its time, the J reached, evaluations; beside
it, in the same run and on the same problem (same start, same bounds, same
log coordinates), scipy's gradient-free Nelder-Mead and Powell on the same J
(one design per call, ``passive_design``/``lqr_design(...).J``), their times,
the J they reach and the ratio of times.  Targets (issue 12): passive <= 1 s,
active (an LQR design at every step) <= 3 s.  Times are the best of three,
BLAS threads pinned to 1 (6x6 matrices gain nothing from threads).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.optimize import minimize
from threadpoolctl import threadpool_limits

from avabsorber.apps.paper import data as paper
from avabsorber.vehicle.design import lqr_design, passive_design
from avabsorber.vehicle.optimisation import optimise

VARY = ("kd", "cd", "c")
TARGETS = {"passive": 1.0, "lqr": 3.0}


def best(fn, repeat: int = 3) -> tuple:
    """(best wall time over ``repeat`` calls, the last result)."""
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def problem(design: str) -> tuple:
    p = paper.reference_parameters()
    weights = dict(paper.WEIGHTS_PASSIVE if design == "passive" else paper.WEIGHTS_ACTIVE)
    values = {k: p[k] for k in ("ms", "mn", "md", "k", "kp", "kd", "cd")} | {"c": p["copt"]}
    return values, weights


def ours(design: str, starts: int) -> object:
    values, weights = problem(design)
    return optimise("absorber", list(VARY), None, "J", design=design, starts=starts, **values, **weights)


def gradient_free(design: str, method: str) -> tuple:
    """scipy's ``method`` on J in log coordinates from the same start within the same bounds."""
    values, weights = problem(design)
    build = passive_design if design == "passive" else lqr_design
    x0 = np.log([values[n] for n in VARY])
    bounds = [(v - np.log(10), v + np.log(10)) for v in x0]  # the optimiser's default: value/10 .. value*10

    def J(z):
        return float(build("absorber", **(values | dict(zip(VARY, np.exp(z)))), **weights).J(W=1.0))

    res = minimize(J, x0, method=method, bounds=bounds,
                   options={"xatol": 1e-8, "fatol": 1e-10, "maxfev": 4000} if method == "Nelder-Mead"
                   else {"xtol": 1e-8, "ftol": 1e-12, "maxfev": 4000})
    return res.fun, res.nfev


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--starts", type=int, default=1, help="starts of our optimiser (default 1)")
    args = parser.parse_args()
    print(f"{'problem':34s} {'routine':26s} {'time':>10s} {'J reached':>14s} {'evals':>7s} {'ratio':>8s}")
    with threadpool_limits(limits=1):
        for design in ("passive", "lqr"):
            name = f"absorber {design} (kd, cd, c) for J"
            t, r = best(lambda design=design: ours(design, args.starts))
            met = "met" if t <= TARGETS[design] else "NOT met"
            print(f"{name:34s} {'optimise (L-BFGS-B, exact)':26s} {t * 1e3:8.1f} ms {r.fun[r.best]:14.8g} "
                  f"{r.evaluations:7d} {'':>8s}  target <= {TARGETS[design]:g} s: {met}; "
                  f"{r.improvement[r.best]:.3f} % below the start")
            for method in ("Nelder-Mead", "Powell"):
                tb, (J, nfev) = best(lambda design=design, method=method: gradient_free(design, method), repeat=1)
                print(f"{'':34s} {'scipy ' + method:26s} {tb * 1e3:8.1f} ms {J:14.8g} {nfev:7d} {tb / t:7.1f}x"
                      f"  (J {100 * (J / r.fun[r.best] - 1):+.2e} % from ours)")


if __name__ == "__main__":
    main()
