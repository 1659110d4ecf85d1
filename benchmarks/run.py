"""Benchmarks of avabsorber against baselines measured in the same run.

Usage::

    python benchmarks/run.py            # every section
    python benchmarks/run.py codegen    # one section (codegen, riccati, lyapunov, simulate)

Each section prints rows of: routine, batch size, time, the baseline's time,
and the ratio baseline / ours.  Times are the best of a few repeats, on this
machine, now; the README quotes a run of this script.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SEED = 20160121
ROWS: list = []


def best(fn, repeat: int = 3) -> float:
    """Best wall time of ``fn()`` over ``repeat`` calls, in seconds."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def row(section, routine, batch, ours, baseline=None, baseline_name="", extra=""):
    ROWS.append((section, routine, batch, ours, baseline, baseline_name, extra))
    ratio = f"{baseline / ours:9.1f}x" if baseline else "         "
    base = f"{baseline * 1e3:10.1f} ms ({baseline_name})" if baseline else ""
    print(f"{section:9s} {routine:38s} {batch:>8} {ours * 1e3:10.2f} ms {ratio} {base} {extra}", flush=True)


def absorber_parameters(size: int, rng: np.random.Generator) -> dict:
    """Random physically valid absorber designs around Table 1 of the paper."""
    ms = 454.5
    md = ms / 20
    return dict(
        ms=np.full(size, ms), mn=np.full(size, 45.45), md=np.full(size, md),
        k=rng.uniform(0.7, 1.3, size) * 27625.0,
        c=rng.uniform(0.05, 1.5, size) * 2 * np.sqrt(ms * 27625.0),
        kp=np.full(size, 221000.0),
        kd=rng.uniform(0.7, 1.3, size) * 27625.0 * ms * md / (ms + md) ** 2,
        cd=rng.uniform(0.5, 2.0, size) * 90.0,
    )


def section_codegen(args) -> None:
    # 1. `avabsorber derive --check` from a cold interpreter, SymPy import included.
    cmd = [sys.executable, "-m", "avabsorber", "derive", "--check"]

    def run_check():
        res = subprocess.run(cmd, capture_output=True, text=True)
        if res.returncode:
            raise SystemExit(f"derive --check failed:\n{res.stdout[-2000:]}{res.stderr}")

    t = best(run_check, repeat=3)
    row("codegen", "avabsorber derive --check (wall)", "catalogue", t, extra="target <= 3000 ms")

    # 2. generated state_space + cost vs a Python loop over sympy.lambdify.
    import sympy as sp

    from avabsorber.derive.equations import derive_model
    from avabsorber.derive.layouts import absorber as layout_module
    from avabsorber.generated import absorber

    size = args.size_codegen
    rng = np.random.default_rng(SEED)
    p = absorber_parameters(size, rng)
    w = dict(rho1=5e4, rho2=5e3, rho3=1e-5)

    def ours():
        absorber.state_space(**p)
        absorber.cost(**p, **w)

    t_ours = best(ours)
    model = derive_model(layout_module.LAYOUT)
    args_syms = list(model.parameters) + list(model.weights)
    fns = [sp.lambdify(args_syms, getattr(model, k), "numpy") for k in ("A", "B1", "B2", "Q", "N", "R")]
    keys = list(absorber.PARAMETERS)
    loop_n = min(size, args.loop_limit)
    cols = [p[k] for k in keys]

    def loop():
        for i in range(loop_n):
            values = [c[i] for c in cols] + [w["rho1"], w["rho2"], w["rho3"]]
            for f in fns:
                f(*values)

    t_loop = best(loop, repeat=1) * size / loop_n
    note = "" if loop_n == size else f"(loop timed on {loop_n}, scaled)"
    row("codegen", "absorber.state_space + cost", size, t_ours, t_loop, "lambdify loop",
        f"target >= 100x {note}")


SECTIONS = {"codegen": section_codegen}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("sections", nargs="*", choices=[*SECTIONS, []], default=[])
    parser.add_argument("--size-codegen", type=int, default=100_000)
    parser.add_argument("--loop-limit", type=int, default=100_000,
                        help="largest number of designs a slow baseline loop runs before scaling")
    args = parser.parse_args()
    import scipy

    print(f"python {sys.version.split()[0]}, numpy {np.__version__}, scipy {scipy.__version__}, "
          f"{os.cpu_count()} cores")
    print(f"{'section':9s} {'routine':38s} {'batch':>8} {'time':>13} {'ratio':>10} baseline")
    for name in args.sections or SECTIONS:
        SECTIONS[name](args)


if __name__ == "__main__":
    main()
