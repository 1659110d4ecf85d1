"""Cost of the exact gradients (avabsorber.vehicle.gradient) relative to the measure itself.

Usage::

    python benchmarks/gradient.py                 # batches 1 and 10^4
    python benchmarks/gradient.py --batches 1 100

The target: the gradient of J with respect to ALL parameters and
weights at once costs at most 3x J itself.  Each row times, in the same run,
J alone as a user computes it (``passive_design`` / ``lqr_design`` then
``ClosedLoop.J(W=...)``) and ``J_gradient`` (J and its gradient, every
parameter and weight), on the paper's absorber and on the full car with
absorbers, passive and LQR, and prints the ratio gradient / J.  Rows for the
variances of every output (``rms(W=...)`` against ``variance_gradient``,
which for LQR also differentiates the gain) follow; they have no
target.  BLAS/OpenMP threads are pinned to 1 (threadpoolctl) for every
measurement, as ``run.py`` does for small matrices; times are the best of a
few repeats, on this machine, now.
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np
from run import SEED, _pinned, best

import avabsorber as av
from avabsorber.vehicle import cars
from avabsorber.vehicle import gradient as gr

WEIGHTS = {"rho0": 1.0, "rho1": 5e4, "rho2": 5e3, "rho3": 1e-5}


def base(name: str) -> dict:
    """Nominal values: Table 1 with Den Hartog's absorber (absorber), the cars' record (full car)."""
    model = av.load_model(name)
    if name == "absorber":
        ms, k = 454.5, 27625.0
        kd, cd = (float(x) for x in av.den_hartog(ms, ms / 20, k))
        pool = dict(ms=ms, mn=45.45, md=ms / 20, k=k, c=2801.0, kp=221000.0, kd=kd, cd=cd)
    else:
        pool = dict(cars.FULL_CAR, **cars.ABSORBERS)
    pool.update(WEIGHTS)
    return {p: pool[p] for p in model.parameters + model.weights}


def values(name: str, size: int) -> dict:
    """Random designs around the nominal one: every value x U(0.8, 1.25); a single design at size 1."""
    rng = np.random.default_rng(SEED)
    nominal = base(name)
    if size == 1:
        return nominal
    return {k: v * rng.uniform(0.8, 1.25, size) for k, v in nominal.items()}


def measure(name: str, design: str, size: int, measures: tuple) -> None:
    make = av.lqr_design if design == "lqr" else av.passive_design
    v = values(name, size)
    repeat = 5 if size <= 100 else 2
    if "J" in measures:
        _row(name, design, size, v, repeat, "J", lambda: make(name, **v).J(W=1.0),
             lambda: gr.J_gradient(name, W=1.0, control=design, **v), target=3)
    if "variances" in measures:
        _row(name, design, size, v, repeat, "variances", lambda: make(name, **v).rms(W=1.0),
             lambda: gr.variance_gradient(name, W=1.0, control=design, **v), target=None)


def _row(name, design, size, v, repeat, measure, alone, gradient, target) -> None:
    """One row: the measure alone (``alone``) and with its gradient by every name, and their ratio."""
    t, t_grad = best(alone, repeat), best(gradient, repeat)
    verdict = "(no target)" if target is None else \
        f"target <= {target}x: {'met' if t_grad <= target * t else 'NOT met'}"
    print(f"{name:20s} {design:8s} {size:>7} {len(v):>3} {measure:9s} {t * 1e3:10.2f} ms {t_grad * 1e3:10.2f} ms "
          f"{t_grad / t:7.2f}x  {verdict}", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--batches", type=int, nargs="+", default=[1, 10_000])
    parser.add_argument("--models", nargs="+", default=["absorber", "full_car_absorbers"])
    parser.add_argument("--measures", nargs="+", choices=["J", "variances"], default=["J", "variances"])
    args = parser.parse_args()
    import scipy

    print(f"python {sys.version.split()[0]}, numpy {np.__version__}, scipy {scipy.__version__}, "
          f"{os.cpu_count()} cores; BLAS threads pinned to 1")
    print(f"{'model':20s} {'design':8s} {'batch':>7} {'P':>3} {'measure':9s} {'measure':>13} {'+ gradient':>13} "
          f"{'ratio':>8}")
    with _pinned():
        for name in args.models:
            for design in ("passive", "lqr"):
                for size in args.batches:
                    measure(name, design, size, tuple(args.measures))


if __name__ == "__main__":
    main()
