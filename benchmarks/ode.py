"""Benchmark of the batched integrator (``avabsorber.numerics.integrate``) against a loop of SciPy's ``solve_ivp``.

Usage::

    python benchmarks/ode.py                      # 1000 members, loops timed on 20 and scaled
    python benchmarks/ode.py --members 200 --loop 10

The problem, standalone (no generated model): 1000 quarter cars with a dynamic
absorber on the sprung mass, 6 states (three displacements from the static
equilibrium and their rates): sprung 300 kg, unsprung 40 kg, absorber 15 kg;
suspension k = 20 kN/m and c = 1.5 kN s/m (each member's drawn +-30 %), tyre
kp = 200 kN/m that only pushes (lift-off when its static compression is
spent), a bump stop of 200 kN/m at 5 cm of suspension compression; over a
(1 - cos) bump of 4 to 10 cm height (drawn per member) and 0.05 s (0.5 m at
10 m/s), 2 s, output every 5 ms.  The bump's start and end are grid points;
the tyre contact and the stop are events (two switching functions).

Accuracy: a reference per member by SciPy's DOP853 at rtol 1e-12 (the span
split at the bump's kinks); ours runs at rtol 1e-8 and every SciPy method
(RK45, DOP853, LSODA, Radau, with the same two events, ``t_eval`` on the
grid and ``max_step`` the grid spacing, a right-hand side in plain floats) at
the loosest rtol in 1e-7 .. 1e-11 whose largest state error against the
reference on the loop's members is no more than ours (its best setting at
matching accuracy); the row at ours' rtol is printed too.  The loops are
timed once, on ``--loop`` members spread over the batch, and scaled to
``--members``; the fastest is the baseline.  Ours: the best of ``--repeat``
runs.  BLAS threads pinned to 1.
"""

from __future__ import annotations

import argparse
import math
import os
import time

import numpy as np
from scipy.integrate import solve_ivp
from threadpoolctl import threadpool_limits

from avabsorber.numerics import integrate
from run import best  # benchmarks/run.py: the best wall time of a few calls

SEED = 20160121
MS, MU, MD = 300.0, 40.0, 15.0
KP, KB, GAP = 200e3, 200e3, 0.05
KD, CD = 1000.0, 60.0
S0 = (MS + MU + MD) * 9.81 / KP  # static tyre compression
T_BUMP, DURATION = 0.05, 0.05
GRID = np.linspace(0.0, 2.0, 401)
T0, T1 = GRID[20], GRID[30]  # the bump from 0.1 s to 0.15 s, on grid points


def _problem(M: int, seed: int = SEED) -> dict:
    rng = np.random.default_rng(seed)
    return dict(k=20e3 * rng.uniform(0.7, 1.3, M), c=1.5e3 * rng.uniform(0.7, 1.3, M), H=rng.uniform(0.04, 0.10, M))


def _road(t: np.ndarray, H: np.ndarray) -> np.ndarray:
    """The (1 - cos) bump under each member at its own time (the cosine only where a member is on it)."""
    zr = np.zeros(t.shape)
    on = (t > T0) & (t < T1)
    if on.any():
        zr[on] = 0.5 * H[on] * (1.0 - np.cos((2 * np.pi / (T1 - T0)) * (t[on] - T0)))
    return zr


def _forces(t, x, k, c, H):
    """x' of a stack of members (x: zs, zu, zd and their rates, from the static equilibrium)."""
    zs, zu, zd, vs, vu, vd = np.ascontiguousarray(x.T)  # rows: faster arithmetic than strided columns
    zr = _road(t, H)
    dz = zs - zu
    suspension = k * dz + c * (vs - vu)  # pulls s down, u up
    absorber = KD * (zd - zs) + CD * (vd - vs)  # pulls d down, s up
    # the tyre pushes with kp (s0 - (zu - zr)) - kp s0 from the static load, nothing once it lifts off
    tyre = KP * np.maximum(S0 - (zu - zr), 0.0) - KP * S0
    stop = KB * np.maximum(-GAP - dz, 0.0)  # pushes s up, u down
    out = np.empty((6, x.shape[0]))
    out[:3] = x.T[3:]
    np.multiply(absorber - suspension + stop, 1 / MS, out=out[3])
    np.multiply(suspension + tyre - stop, 1 / MU, out=out[4])
    np.multiply(absorber, -1 / MD, out=out[5])
    return out.T


def _switches(t, x, H):
    """The tyre's compression (lift-off where it falls through 0) and the stop's clearance."""
    return np.stack([S0 - (x[:, 1] - _road(t, H)), x[:, 0] - x[:, 1] + GAP], axis=1)


def ours(prob: dict, rtol: float):
    k, c, H = prob["k"], prob["c"], prob["H"]
    M = H.size

    # members is arange(M) until the active set is compacted: no gather then
    def f(t, x, m):
        return _forces(t, x, k, c, H) if m.size == M else _forces(t, x, k[m], c[m], H[m])

    def g(t, x, m):
        return _switches(t, x, H if m.size == M else H[m])

    return integrate(f, GRID, np.zeros((M, 6)), events=g, rtol=rtol, atol=rtol * 1e-3)


def _scalar(prob: dict, i: int):
    """One member in plain floats (the fastest right-hand side for a one-member solve_ivp call)."""
    k, c, H = (float(prob[key][i]) for key in ("k", "c", "H"))
    w = 2 * math.pi / (T1 - T0)

    def road(t):
        return 0.5 * H * (1.0 - math.cos(w * (t - T0))) if T0 < t < T1 else 0.0

    def fun(t, y):
        zs, zu, zd, vs, vu, vd = y
        zr = road(t)
        suspension = k * (zs - zu) + c * (vs - vu)
        absorber = KD * (zd - zs) + CD * (vd - vs)
        tyre = KP * max(S0 - (zu - zr), 0.0) - KP * S0
        stop = KB * max(-GAP - (zs - zu), 0.0)
        return np.array([vs, vu, vd, (absorber - suspension + stop) / MS, (suspension + tyre - stop) / MU,
                         -absorber / MD])

    evs = [lambda t, y: S0 - (y[1] - road(t)), lambda t, y: y[0] - y[1] + GAP]
    return fun, evs


def scipy_member(prob: dict, i: int, method: str, rtol: float) -> np.ndarray:
    fun, evs = _scalar(prob, i)
    # max_step: the grid spacing, as ours (which never steps over a grid point); without it Radau and
    # LSODA, starting at rest, step over the whole bump
    sol = solve_ivp(fun, (GRID[0], GRID[-1]), np.zeros(6), method=method, t_eval=GRID, events=evs,
                    rtol=rtol, atol=rtol * 1e-3, max_step=GRID[1] - GRID[0])
    if sol.status != 0:
        return np.full((GRID.size, 6), np.inf)  # failed: never accurate enough
    return sol.y.T


def reference(prob: dict, i: int) -> np.ndarray:
    """DOP853 at rtol 1e-12, restarted at the bump's start and end (where the road kinks)."""
    fun, _ = _scalar(prob, i)
    out, x = [], np.zeros(6)
    for a, b in ((GRID[0], T0), (T0, T1), (T1, GRID[-1])):
        on = (GRID >= a) & (GRID < b) if b < GRID[-1] else (GRID >= a)
        sol = solve_ivp(fun, (a, b), x, method="DOP853", rtol=1e-12, atol=1e-15, dense_output=True)
        out.append(sol.sol(GRID[on]).T)
        x = sol.y[:, -1]
    return np.concatenate(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--members", type=int, default=1000)
    parser.add_argument("--loop", type=int, default=20, help="members the SciPy loops are timed on (then scaled)")
    parser.add_argument("--rtol", type=float, default=1e-8, help="ours")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    import scipy

    print(f"numpy {np.__version__}, scipy {scipy.__version__}, {os.cpu_count()} cores, "
          f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}; BLAS pinned to 1 thread")
    prob = _problem(args.members)
    check = np.linspace(0, args.members - 1, args.loop).astype(int)  # the loop's members, spread over the batch
    with threadpool_limits(limits=1):
        res = ours(prob, args.rtol)
        t_ours = best(lambda: ours(prob, args.rtol), args.repeat)
        ref = np.array([reference(prob, i) for i in check])
        err_ours = float(np.abs(res.x[check] - ref).max())
        lifted = np.unique(res.event_member[res.event_index == 0]).size
        stopped = np.unique(res.event_member[res.event_index == 1]).size
        print(f"ours: integrate, {args.members} members x {GRID.size} grid points, rtol {args.rtol:g}: "
              f"{t_ours:.3f} s; {res.event_time.size} events ({lifted} members lift off, {stopped} reach the "
              f"stop); steps per member {res.steps.min()}..{res.steps.max()}, rejected {res.rejected.sum()}; "
              f"max |x - reference| {err_ours:.2e} (on {check.size} members)")
        rows = []
        for method in ("RK45", "DOP853", "LSODA", "Radau"):
            chosen = None
            for rtol in (1e-7, 1e-8, 1e-9, 1e-10, 1e-11):
                t0 = time.perf_counter()
                xs = np.array([scipy_member(prob, i, method, rtol) for i in check])
                t_loop = time.perf_counter() - t0
                err = float(np.abs(xs - ref).max())
                scaled = t_loop * args.members / check.size
                if rtol == args.rtol:
                    print(f"{method:7s} loop at rtol {rtol:g} (ours' rtol): {scaled:8.2f} s for {args.members} "
                          f"(timed on {check.size}, scaled); max |x - reference| {err:.2e}; "
                          f"ratio {scaled / t_ours:7.1f}x")
                if err <= err_ours:
                    chosen = rtol
                    break
                if rows and scaled > min(rows)[0]:
                    # a tighter rtol only costs more: this method cannot be the fastest at matching accuracy
                    print(f"{method:7s}: at rtol {rtol:g} already slower ({scaled:.2f} s) than the fastest at "
                          f"matching accuracy ({min(rows)[0]:.2f} s) and not yet as accurate; not pursued")
                    break
            if chosen is None:
                if rows and scaled > min(rows)[0]:
                    continue
                print(f"{method:7s}: no rtol down to 1e-11 reaches ours' accuracy (at 1e-11: max |x - reference| "
                      f"{err:.2e}, {scaled:.2f} s)")
                continue
            diff = float(np.abs(xs - res.x[check]).max())
            rows.append((scaled, method, chosen, err, diff))
            print(f"{method:7s} loop at rtol {chosen:g} (matching accuracy): {scaled:8.2f} s for {args.members} "
                  f"(timed on {check.size}, scaled); max |x - reference| {err:.2e}; max |x - ours| {diff:.2e}; "
                  f"ratio {scaled / t_ours:7.1f}x")
        # ours again after the loops (the better of the two): a change of load moves both sides alike
        t_ours = min(t_ours, best(lambda: ours(prob, args.rtol), args.repeat))
        print(f"ours, timed again after the loops: best {t_ours:.3f} s")
    if not rows:
        print("no SciPy method reached ours' accuracy: no baseline")
        return
    for scaled, method, chosen, err, diff in sorted(rows):
        print(f"  {method:7s} rtol {chosen:g}: {scaled:8.2f} s, ratio {scaled / t_ours:7.1f}x against ours' best")
    scaled, method, chosen, err, diff = min(rows)
    print(f"baseline (the fastest at matching accuracy): solve_ivp {method} rtol {chosen:g}, {scaled:.2f} s; "
          f"ours {t_ours:.3f} s: ratio {scaled / t_ours:.1f}x (target >= 50x); max |ours - baseline| {diff:.2e}")


if __name__ == "__main__":
    main()
