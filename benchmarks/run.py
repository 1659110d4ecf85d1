"""Benchmarks of avabsorber against baselines measured in the same run.

Usage::

    python benchmarks/run.py            # every section
    python benchmarks/run.py codegen    # one section (codegen, riccati, lyapunov, scaling, simulate)

Each section prints rows of: routine, batch size, time, the ratio baseline /
ours and the baseline's time.  Times are the best of a few repeats, on this
machine, now; the README quotes a run of this script.  In the riccati,
lyapunov, scaling and cars sections ours and the baselines are timed in
alternating rounds (best of k each, calls repeated to about 2 ms per sample),
so a change of load on a shared machine moves both sides of a ratio alike;
the header prints the load average and the BLAS thread setting.

Baselines are loops of one solve per design.  Each runs at its best setting,
BLAS/OpenMP threads pinned to 1 (threadpoolctl: for 6x6 matrices threads only
add overhead), and the row also gives its ratio with the default threads.
The strongest baseline a user could pick is SLICOT (slycot's sb02md/sb03md);
python-control's ``lqr`` is called with ``method="slycot"`` (its default
when slycot is installed); without slycot the script stops and says so.
SciPy is called as a user would (no ``e=I``).  Ours
runs with its defaults (``workers=None``: every core from 4096 members, else
the caller alone) and, on a second row, with ``workers=1``.  Loops over
more than ``--loop-limit`` designs are timed on that many and scaled.
Needs the ``bench`` extra: ``pip install -e ".[test,bench]"``.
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
    ratio = f"{baseline / ours:9.2f}x" if baseline else "          "
    base = f"{baseline * 1e3:10.3f} ms ({baseline_name})" if baseline else ""
    print(f"{section:9s} {routine:38s} {batch:>8} {ours * 1e3:10.3f} ms {ratio} {base} {extra}", flush=True)


def _command(*args: str) -> None:
    """Run ``avabsorber ARGS`` in a fresh interpreter; stop the benchmark if it fails."""
    res = subprocess.run([sys.executable, "-m", "avabsorber", *args], capture_output=True, text=True)
    if res.returncode:
        raise SystemExit(f"avabsorber {' '.join(args)} failed:\n{res.stdout[-2000:]}{res.stderr[-2000:]}")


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
    t = best(lambda: _command("derive", "--check"), repeat=3)
    row("codegen", "avabsorber derive --check (wall)", "catalogue", t, extra="12 layouts; target <= 8000 ms")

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


def _absorber_plants(size: int, seed: int = SEED) -> tuple:
    from avabsorber.generated import absorber

    rng = np.random.default_rng(seed)
    p = absorber_parameters(size, rng)
    rho3 = 10 ** rng.uniform(-7, -2, size)
    A, B1, B2 = absorber.state_space(**p)
    Q, N, R = absorber.cost(**p, rho1=5e4, rho2=5e3, rho3=rho3)
    return tuple(np.ascontiguousarray(x) for x in (A, B1, B2, Q, N, R))


def _rel_err(X, ref) -> float:
    """Largest ||X - ref|| / ||ref|| (Frobenius) over a stack."""
    return float((np.linalg.norm(X - ref, axis=(1, 2)) / np.linalg.norm(ref, axis=(1, 2))).max())


def _pinned():
    """BLAS/OpenMP threads pinned to 1: the best setting of a loop over 6x6 problems."""
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=1)


def _calibrated(fn, target: float = 2e-3):
    """``fn`` repeated often enough that one sample takes about ``target`` seconds; returns (sample, calls)."""
    t0 = time.perf_counter()
    fn()
    calls = max(1, int(target / max(time.perf_counter() - t0, 1e-7)))

    def sample() -> float:
        fn()  # untimed: the switch from the previous sample (thread settings, caches) is not charged to this one
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        return (time.perf_counter() - t0) / calls

    return sample


def _interleaved(ours: dict, baselines: dict, size: int, limit: int, repeat: int = 5) -> tuple:
    """Best-of-``repeat`` times per call, ours and baselines alternating round by round.

    ``ours``: {name: fn()} for the whole batch, at the default threads.
    ``baselines``: {name: fn(i)} for one member; each is timed on a loop over
    min(size, limit) members (scaled to ``size``) with BLAS/OpenMP pinned to
    one thread, in the same rounds as ours, so a change of machine load moves
    both sides of a ratio alike; then, in rounds of their own, at the default
    threads (secondary figures).  Returns
    ({name: ours time}, {name: (pinned, default)}).
    """
    from threadpoolctl import threadpool_limits

    n = min(size, limit)
    scale = size / n
    loops = {name: (lambda fn=fn: [fn(i) for i in range(n)]) for name, fn in baselines.items()}
    with threadpool_limits(limits=1):
        samples = {("pinned", k): _calibrated(fn) for k, fn in loops.items()}
    samples |= {("ours", k): _calibrated(fn) for k, fn in ours.items()}
    samples |= {("default", k): _calibrated(fn) for k, fn in loops.items()}
    times = dict.fromkeys(samples, np.inf)
    # ours and the pinned baselines alternate; the default-thread baselines run afterwards: their BLAS
    # threads keep spinning for a while after a call and would slow whatever is timed next
    for phase in (("ours", "pinned"), ("default",)):
        for _ in range(repeat):
            for key, sample in samples.items():
                if key[0] not in phase:
                    continue
                if key[0] == "pinned":
                    with threadpool_limits(limits=1):
                        t = sample()
                else:
                    t = sample()
                times[key] = min(times[key], t)
    return ({k: times[("ours", k)] for k in ours},
            {k: (times[("pinned", k)] * scale, times[("default", k)] * scale) for k in baselines})


def _report_baselines(section: str, routine: str, size: int, ours: float, baselines: dict, extra: str) -> None:
    """One row per baseline at its best (pinned) setting; the default-threads ratio beside it."""
    for name, (pinned, default) in baselines.items():
        row(section, routine, size, ours, pinned, f"{name}, 1 BLAS thread",
            f"default threads {default / ours:.1f}x ({default * 1e3:.2f} ms); {extra}")


def _slycot_care(A, B, Q, R, N):
    """SLICOT sb02md on the cross-term-free form (A - B R^-1 N^T, Q - N R^-1 N^T, B R^-1 B^T)."""
    from slycot import sb02md

    Rinv = np.linalg.inv(R)
    Ah = A - B @ Rinv @ N.T
    return sb02md(A.shape[0], Ah, B @ Rinv @ B.T, Q - N @ Rinv @ N.T, "C")[0]


def section_riccati(args) -> None:
    import control
    import scipy.linalg as sl

    import avabsorber as av

    from control.exception import slycot_check

    if not slycot_check():
        raise SystemExit("benchmarks: slycot is not installed, so the strongest baseline (SLICOT) and "
                         "control.lqr's SLICOT backend are missing: pip install -e '.[bench]'")
    for size in args.riccati_batches:
        A, B1, B2, Q, N, R = _absorber_plants(size)
        P, res = av.solve_care(A, B2, Q, R, N, return_residual=True)
        check = range(0, size, max(1, size // 100))
        Ps = np.array([sl.solve_continuous_are(A[i], B2[i], Q[i], R[i], s=N[i]) for i in check])
        Pslicot = np.array([_slycot_care(A[i], B2[i], Q[i], R[i], N[i]) for i in check])
        err = _rel_err(P[list(check)], Ps)
        err_slicot = _rel_err(Pslicot, Ps)
        # batch 1: one design without batch axes, as a user passes it (the Schur path); a batch of one
        # member takes the doubling like any batch
        mine = (A[0], B2[0], Q[0], R[0], N[0]) if size == 1 else (A, B2, Q, R, N)
        ours, baselines = _interleaved({
            "default": lambda: av.solve_care(*mine),
            "one": lambda: av.solve_care(*mine, workers=1),
            "lqr": lambda: av.lqr(*mine),
        }, {
            "slycot sb02md loop (SLICOT)": lambda i: _slycot_care(A[i], B2[i], Q[i], R[i], N[i]),
            "scipy solve_continuous_are loop": lambda i: sl.solve_continuous_are(A[i], B2[i], Q[i], R[i], s=N[i]),
            "control.lqr loop (backend: slycot)": lambda i: control.lqr(A[i], B2[i], Q[i], R[i], N[i], method="slycot"),
        }, size, args.loop_limit, repeat=7 if size <= 100 else 3)
        path = "Schur, one design" if size == 1 else "SDA"
        row("riccati", f"solve_care ({path}), workers=1", size, ours["one"], ours["default"],
            "ours with default workers", "ratio: default workers / one worker")
        _report_baselines("riccati", f"solve_care ({path})", size, ours["default"], baselines,
                          f"max residual {res.max():.1e}, max |P - P_scipy|/|P| {err:.1e} "
                          f"(slycot vs scipy {err_slicot:.1e})")
        _report_baselines("riccati", f"lqr, P and G ({path})", size, ours["lqr"],
                          {k: v for k, v in baselines.items() if k.startswith("control")}, "")


def section_lyapunov(args) -> None:
    import scipy.linalg as sl
    from slycot import sb03md57

    import avabsorber as av

    size = args.size_lyapunov
    A, B1, *_ = _absorber_plants(size)
    X = av.state_covariance(A, B1)
    BBt = B1 @ np.transpose(B1, (0, 2, 1))
    res = av.lyapunov_residual(A, X, BBt)
    # sb03md solves op(A)^T X + X op(A) = scale C; trana="T" gives A X + X A^T = -B B^T
    # It returns (A, U, X, scale, sep, ferr, w); the check below compares X on a few members.
    ours, baselines = _interleaved({
        "default": lambda: av.state_covariance(A, B1),
        "one": lambda: av.state_covariance(A, B1, workers=1),
    }, {
        "slycot sb03md loop (SLICOT)": lambda i: sb03md57(A[i].copy(), C=-BBt[i], dico="C", trana="T")[2],
        "scipy solve_continuous_lyapunov loop": lambda i: sl.solve_continuous_lyapunov(A[i], -BBt[i]),
    }, size, args.loop_limit, repeat=3)
    t_ours = ours["default"]
    row("lyapunov", "state_covariance, workers=1", size, ours["one"], t_ours, "ours with default workers",
        "ratio: default workers / one worker")
    Xs = np.array([sb03md57(A[i].copy(), C=-BBt[i], dico="C", trana="T")[2] for i in range(0, size, 997)])
    err = _rel_err(X[::997], Xs)
    _report_baselines("lyapunov", "state_covariance (Smith doubling)", size, t_ours, baselines,
                      f"target >= 20x scipy; max residual {res.max():.1e}, max |X - X_slicot|/|X| {err:.1e}")


def _random_stabilisable(n: int, size: int, seed: int = SEED) -> tuple:
    """Random (A, B, Q, R) with n states, two inputs, Q = C^T C of rank n/2 (stabilisable and detectable a.s.)."""
    rng = np.random.default_rng(seed + n)
    A = rng.standard_normal((size, n, n)) / np.sqrt(n)
    B = rng.standard_normal((size, n, 2))
    C = rng.standard_normal((size, max(1, n // 2), n))
    return A, B, np.transpose(C, (0, 2, 1)) @ C, np.broadcast_to(np.eye(2), (size, 2, 2)).copy()


def section_scaling(args) -> None:
    """solve_care against SciPy and SLICOT loops as the state size grows (target: >= 3x SciPy at n <= 24)."""
    import scipy.linalg as sl

    import avabsorber as av

    size = args.size_scaling
    for n in args.scaling_n:
        A, B, Q, R = _random_stabilisable(n, size)
        N = np.zeros(B.shape)
        P, res = av.solve_care(A, B, Q, R, return_residual=True)
        check = range(0, size, max(1, size // 20))
        Ps = np.array([sl.solve_continuous_are(A[i], B[i], Q[i], R[i]) for i in check])
        err = _rel_err(P[list(check)], Ps)
        ours, baselines = _interleaved({
            "default": lambda: av.solve_care(A, B, Q, R),
            "one": lambda: av.solve_care(A, B, Q, R, workers=1),
        }, {
            "slycot sb02md loop (SLICOT)": lambda i: _slycot_care(A[i], B[i], Q[i], R[i], N[i]),
            "scipy solve_continuous_are loop": lambda i: sl.solve_continuous_are(A[i], B[i], Q[i], R[i]),
        }, size, min(args.loop_limit, 200), repeat=3)
        _report_baselines("scaling", f"solve_care n={n}", size, ours["default"], baselines,
                          f"workers=1 {ours['one'] * 1e3:.0f} ms; target >= 3x scipy (n <= 24); max residual "
                          f"{res.max():.1e}, max |P - P_scipy|/|P| {err:.1e}")


def section_import(args) -> None:
    import os
    import tempfile

    def cold(code: str, env=None) -> float:
        times = []
        for _ in range(5):
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-c", code], check=True, env=env)
            times.append(time.perf_counter() - t0)
        return min(times)

    bare = cold("pass")
    t = cold("import avabsorber")
    # With PYTHONDONTWRITEBYTECODE=1 no cache is written, but one already in the tree is still read.
    stale = any(ROOT.glob("avabsorber/**/__pycache__/*.pyc"))
    setting = "with the bytecode caches" if not sys.flags.dont_write_bytecode else (
        "PYTHONDONTWRITEBYTECODE=1, reading caches already in the tree" if stale else
        "compiled on every import: PYTHONDONTWRITEBYTECODE=1")
    row("import", f"import avabsorber (wall, cold interpreter, {setting})", "-", t,
        extra=f"target <= 200 ms; a bare interpreter takes {bare * 1e3:.0f} ms")
    if sys.flags.dont_write_bytecode:
        # What an installed package does (pip writes the caches): a fresh cache folder, filled once.
        with tempfile.TemporaryDirectory() as cache:
            env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
            env["PYTHONPYCACHEPREFIX"] = cache
            subprocess.run([sys.executable, "-c", "import avabsorber"], check=True, env=env)
            row("import", "import avabsorber (wall, cold interpreter, with the bytecode caches)", "-",
                cold("import avabsorber", env), extra="target <= 200 ms; caches in a fresh folder, filled once first")


def section_simulate(args) -> None:
    import avabsorber as av

    sys.path.insert(0, str(ROOT / "tests"))
    from helpers import WEIGHTS_ACTIVE, paper_absorber

    design = av.lqr_design("absorber", **paper_absorber(), **WEIGHTS_ACTIVE)
    R, T = args.realisations, args.steps
    W = av.road.paper_intensity("C", 25.0)

    def run():
        av.simulate_road(design, W, 1e-3, T, realisations=R,
                         outputs=("sprung_acceleration", "tyre_deflection"), rng=SEED)

    t = best(run, repeat=2)
    row("simulate", f"simulate_road {R} roads x {T} steps", R * T, t, extra="target <= 1000 ms")

    # Few roads, many steps: the blocked recursion against the step-by-step one (the same code with the
    # threshold at 0) and scipy.signal.dlsim of the discretised system, one road at a time (a user's
    # route), all with one BLAS thread.
    import scipy.signal as ss
    from threadpoolctl import threadpool_limits

    from avabsorber.numerics import recursion

    Phi, Gamma = av.discretize(design.A, design.B1, 1e-3)
    D = np.zeros((design.C.shape[0], 1))
    for roads, steps in ((1, 100_000), (4, 100_000), (32, 20_000)):
        d = np.random.default_rng(SEED).standard_normal((steps, roads, 1))
        threshold = recursion._BLOCKED_BELOW
        times = {"ours": [], "stepwise": []}
        with threadpool_limits(limits=1):
            for _ in range(5):  # alternating rounds, so a change of load moves both alike
                for name, setting in (("ours", threshold), ("stepwise", 0)):
                    recursion._BLOCKED_BELOW = setting
                    try:
                        times[name].append(best(lambda: av.simulate_lti(design.A, design.B1, design.C, d, 1e-3), 1))
                    finally:
                        recursion._BLOCKED_BELOW = threshold
            dlsim = best(lambda: [ss.dlsim((Phi, Gamma, design.C, D, 1e-3), d[:, r]) for r in range(roads)], repeat=2)
        ours, stepwise = min(times["ours"]), min(times["stepwise"])
        label = f"simulate_lti {roads} road{'s' * (roads > 1)} x {steps} steps"
        row("simulate", label, roads * steps, ours, stepwise, "step by step, 1 thread")
        row("simulate", label, roads * steps, ours, dlsim, "scipy dlsim per road, 1 thread")


def section_reproduce(args) -> None:
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        t = best(lambda: _command("reproduce", "--out", tmp, "--force"), repeat=2)
    row("reproduce", "avabsorber reproduce (wall)", "paper", t, extra="target <= 15000 ms")


def section_cars(args) -> None:
    """Derivation of the largest layout, and batched LQR on the full car with absorbers."""
    import scipy.linalg as sl

    import avabsorber as av
    from avabsorber.vehicle import cars as data

    code = ("from avabsorber.derive.codegen import render_model\n"
            "from avabsorber.derive.layouts import full_car_absorbers as m\n"
            "render_model(m.LAYOUT, b'x')")

    def render() -> None:
        subprocess.run([sys.executable, "-c", code], check=True)

    row("cars", "derive full_car_absorbers (wall, cold)", "1 layout", best(render, repeat=2),
        extra="11 DOF, 26 states; target <= 10000 ms (SymPy import included)")
    chain = (
        "from avabsorber.derive.layout import Acceleration, Body, Damper, Deflection, Inerter, Layout, Road, Spring\n"
        "from avabsorber.derive.codegen import render_model\n"
        "bodies, elements = [], []\n"
        "for i in range(12):\n"
        "    parent = 'road' if i == 0 else f'b{i - 1}'\n"
        "    bodies.append(Body(f'b{i}', f'm{i}', f'k{i}'))\n"
        "    elements += [Spring(f'k{i}', f'b{i}', parent, f'k{i}'), Damper(f'c{i}', f'b{i}', parent, f'c{i}')]\n"
        "    if i >= 2:\n"
        "        elements.append(Inerter(f'i{i}', f'b{i}', f'b{i - 2}', f'b{i}x'))\n"
        "render_model(Layout(name='chain12', bodies=tuple(bodies), roads=(Road('road'),), elements=tuple(elements),\n"
        "    outputs=(Acceleration('top', 'b11'), Deflection('tyre', 'b0', 'road')),\n"
        "    cost=(('top', 1), ('tyre', 'rho'))), b'x')")
    row("cars", "derive a 12-body chain, inerters b_i-b_(i-2) (wall)", "1 layout",
        best(lambda: subprocess.run([sys.executable, "-c", chain], check=True), repeat=2),
        extra="12 DOF, coupled mass matrix; target <= 10000 ms")
    model = av.load_model("full_car_absorbers")
    rng = np.random.default_rng(SEED)
    size = args.size_cars
    values = {k: v for k, v in (data.FULL_CAR | data.ABSORBERS).items() if k in model.parameters}
    values |= {k: values[k] * rng.uniform(0.7, 1.3, size) for k in ("kf", "kr", "cf", "cr", "cdf", "cdr")}
    weights = {"rho0": 1.0, "rho1": 5e4, "rho2": 5e3, "rho3": 1e-5}
    A, B1, B2 = (np.ascontiguousarray(x) for x in model.state_space(**values))
    Q, N, R = (np.ascontiguousarray(x) for x in model.cost(**values, **weights))
    design = av.lqr(A, B2, Q, R, N)
    check = range(0, size, max(1, size // 20))
    Ps = np.array([sl.solve_continuous_are(A[i], B2[i], Q[i], R[i], s=N[i]) for i in check])
    err = _rel_err(design.P[list(check)], Ps)
    ours, baselines = _interleaved({"lqr": lambda: av.lqr(A, B2, Q, R, N)}, {
        "slycot sb02md loop (SLICOT)": lambda i: _slycot_care(A[i], B2[i], Q[i], R[i], N[i]),
        "scipy solve_continuous_are loop": lambda i: sl.solve_continuous_are(A[i], B2[i], Q[i], R[i], s=N[i]),
    }, size, min(args.loop_limit, 500), repeat=2)
    t_ours = ours["lqr"]
    _report_baselines("cars", f"lqr full_car_absorbers (n={A.shape[-1]}, m={B2.shape[-1]})", size, t_ours,
                      baselines, f"target >= 3x scipy; max |P - P_scipy|/|P| {err:.1e}")


SECTIONS = {"import": section_import, "codegen": section_codegen, "reproduce": section_reproduce, "cars": section_cars, "riccati": section_riccati,
            "lyapunov": section_lyapunov, "simulate": section_simulate, "scaling": section_scaling}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("sections", nargs="*", default=[], help=f"any of {', '.join(SECTIONS)}")
    parser.add_argument("--size-codegen", type=int, default=100_000)
    parser.add_argument("--riccati-batches", type=int, nargs="+", default=[1, 8, 100, 10_000])
    parser.add_argument("--size-lyapunov", type=int, default=10_000)
    parser.add_argument("--size-scaling", type=int, default=1000)
    parser.add_argument("--size-cars", type=int, default=10_000)
    parser.add_argument("--scaling-n", type=int, nargs="+", default=[4, 6, 8, 12, 16, 20, 24, 30])
    parser.add_argument("--realisations", type=int, default=1000)
    parser.add_argument("--steps", type=int, default=10_000)
    parser.add_argument("--loop-limit", type=int, default=2000,
                        help="largest number of designs a slow baseline loop runs before scaling")
    args = parser.parse_args()
    import scipy

    from threadpoolctl import threadpool_info

    print(f"python {sys.version.split()[0]}, numpy {np.__version__}, scipy {scipy.__version__}, "
          f"{os.cpu_count()} cores, load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    blas = ", ".join(f"{i['internal_api']} {i['num_threads']} threads" for i in threadpool_info())
    print(f"BLAS/OpenMP at the default setting: {blas or 'none found'}; baselines run pinned to 1 thread, alternating "
          "with ours, best of k each (at the default threads in rounds of their own, afterwards)")
    print(f"{'section':9s} {'routine':38s} {'batch':>8} {'time':>13} {'ratio':>10} baseline")
    for name in args.sections or SECTIONS:
        if name not in SECTIONS:
            parser.error(f"unknown section {name!r}; choose from {', '.join(SECTIONS)}")
        SECTIONS[name](args)


if __name__ == "__main__":
    main()
