"""Benchmark of the optimiser: the paper's absorber, (kd, cd, c) optimised for J, against its time targets.

Usage::

    python benchmarks/optimise.py                # both tables, the old driver beside ours
    python benchmarks/optimise.py --starts 4     # starts of the first table (default 1)
    python benchmarks/optimise.py --no-old       # without the old driver (its 1000 starts take ~40 s)

First table, one row per problem (passive and active absorber; time
targets: passive <= 1 s, active, an LQR design at every step, <= 3 s): ours
(``avabsorber.vehicle.optimisation``: projected BFGS vectorised across the
starts, exact gradients), its time, the J reached, the batched evaluations;
beside it, in the same run and on the same problem (same start, same
bounds, same log coordinates), the old driver (one SciPy L-BFGS-B per start,
in lockstep threads) and SciPy's gradient-free Nelder-Mead and Powell on the
same J (one design per call, ``passive_design``/``lqr_design(...).J``), their
times, the J they reach and the ratio of their time to ours.

Second table: 1, 10, 100 and 1000 starts (drawn with the same seed, so the
same starts for both drivers) of each problem: the time of each driver, the
ratio, how many starts converged and how many reached the best optimum (J
within 1e-9 relative of the least J either driver found).

The old driver is the module as it was at commit ``OLD_COMMIT``, read from
git and loaded beside the current one (it imports the same gradients); without
git or that commit its rows are left out and the script says so.  Times are
the best of three (of one for runs over 2 s), BLAS threads pinned to 1
(6x6 matrices gain nothing from threads).
"""

from __future__ import annotations

import argparse
import importlib.util
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.optimize import minimize
from threadpoolctl import threadpool_limits

from avabsorber.apps.paper import data as paper
from avabsorber.vehicle.design import lqr_design, passive_design
from avabsorber.vehicle.optimisation import optimise

ROOT = Path(__file__).resolve().parents[1]
OLD_COMMIT = "7ad7d90"  # the last commit with the lockstep L-BFGS-B driver (e5f1d9b replaced it)
VARY = ("kd", "cd", "c")
TARGETS = {"passive": 1.0, "lqr": 3.0}
COUNTS = (1, 10, 100, 1000)
SAME = 1e-9  # relative difference of J within which two optima are the same


def best(fn, repeat: int = 3) -> tuple:
    """(best wall time over ``repeat`` calls, the last result); one call when the first takes over 2 s."""
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
        if times[0] > 2.0:
            break
    return min(times), out


def old_driver():
    """``optimise`` of the module at OLD_COMMIT, or None (with the reason printed)."""
    try:
        source = subprocess.run(["git", "show", f"{OLD_COMMIT}:avabsorber/vehicle/optimisation.py"], cwd=ROOT,
                                capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError) as exc:
        print(f"(the old driver is left out: git show {OLD_COMMIT} failed: {exc})")
        return None
    path = Path(tempfile.mkdtemp()) / "old_optimisation.py"
    path.write_text(source)
    name = "avabsorber.vehicle._old_optimisation"  # inside the package: its relative imports resolve
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module.optimise


def problem(design: str) -> tuple:
    p = paper.reference_parameters()
    weights = dict(paper.WEIGHTS_PASSIVE if design == "passive" else paper.WEIGHTS_ACTIVE)
    values = {k: p[k] for k in ("ms", "mn", "md", "k", "kp", "kd", "cd")} | {"c": p["copt"]}
    return values, weights


def run(driver, design: str, starts: int) -> object:
    values, weights = problem(design)
    return driver("absorber", list(VARY), None, "J", design=design, starts=starts, **values, **weights)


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


def first_table(starts: int, old) -> None:
    print(f"{'problem':34s} {'routine':30s} {'time':>10s} {'J reached':>14s} {'evals':>7s} {'ratio':>8s}")
    for design in ("passive", "lqr"):
        name = f"absorber {design} (kd, cd, c) for J"
        t, r = best(lambda design=design: run(optimise, design, starts))
        met = "met" if t <= TARGETS[design] else "NOT met"
        J0 = r.fun[r.best]
        print(f"{name:34s} {'optimise (projected BFGS)':30s} {t * 1e3:8.1f} ms {J0:14.8g} {r.evaluations:7d} "
              f"{'':>8s}  target <= {TARGETS[design]:g} s: {met}; {r.improvement[r.best]:.3f} % below the start")
        others = [("old driver (L-BFGS-B, lockstep)", lambda design=design: run(old, design, starts), 3)] if old else []
        others += [(f"scipy {m}", lambda design=design, m=m: gradient_free(design, m), 1) for m in ("Nelder-Mead", "Powell")]
        for label, call, repeat in others:
            tb, out = best(call, repeat=repeat)
            J, nfev = (out.fun[out.best], out.evaluations) if hasattr(out, "best") else out
            print(f"{'':34s} {label:30s} {tb * 1e3:8.1f} ms {J:14.8g} {nfev:7d} {tb / t:7.1f}x"
                  f"  (J {100 * (J / J0 - 1):+.2e} % from ours)")


def second_table(old) -> None:
    print(f"\n{'problem':22s} {'starts':>6s} {'ours':>10s} {'old':>10s} {'old/ours':>9s} "
          f"{'converged ours/old':>19s} {'at the best ours/old':>21s} {'evals ours/old':>15s}")
    for design in ("passive", "lqr"):
        for n in COUNTS:
            t, r = best(lambda design=design, n=n: run(optimise, design, n))
            to, ro = best(lambda design=design, n=n: run(old, design, n)) if old else (float("nan"), None)
            least = min(r.fun.min(), ro.fun.min() if ro else np.inf)
            at = lambda res, least=least: int((np.abs(res.fun / least - 1) <= SAME).sum()) if res else -1
            conv = lambda res: int(res.converged.sum()) if res else -1
            evals = lambda res: res.evaluations if res else -1
            print(f"{'absorber ' + design:22s} {n:6d} {t * 1e3:8.1f} ms {to * 1e3:8.1f} ms {to / t:8.1f}x "
                  f"{f'{conv(r)}/{conv(ro)}':>19s} {f'{at(r)}/{at(ro)}':>21s} {f'{evals(r)}/{evals(ro)}':>15s}",
                  flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--starts", type=int, default=1, help="starts of the first table (default 1)")
    parser.add_argument("--no-old", action="store_true", help="leave the old driver out")
    args = parser.parse_args()
    old = None if args.no_old else old_driver()
    with threadpool_limits(limits=1):
        first_table(args.starts, old)
        second_table(old)


if __name__ == "__main__":
    main()
