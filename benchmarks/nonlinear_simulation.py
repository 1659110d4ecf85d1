"""Benchmark of the batched nonlinear simulation (``simulate_nonlinear``) against a loop of SciPy's ``solve_ivp``.

Usage::

    python benchmarks/nonlinear_simulation.py                 # 1000 designs, loops timed on 20 and scaled
    python benchmarks/nonlinear_simulation.py --designs 200 --loop 10

The problem: the shipped ``absorber`` model (the quarter car with an active
absorber, the paper's Table 1 values), LQR with the paper's weights, the
absorber damping cd varied from 0.5 to 2 times the paper's across the batch
(so every design has its own gain G); the layout's limits with their shipped
defaults except the absorber's stroke stops at 5 cm (``values={"gap_stroke":
0.05}``, so that they are met): bump and rebound stops, the tyre that lifts
off, the actuator's 1500 N limit and 10 ms lag; over a 5 cm x 0.5 m cosine
bump at 10 m/s (road samples every 1 ms, 2 s): every design lifts off and
hits a stroke stop.

The baseline, one design per ``solve_ivp`` call: a right-hand side written by
hand in plain floats from the layout (not the generated code): states
x1 = zs - zn, x2 = zs', x3 = zn - h, x4 = zn', x5 = zd - zs, x6 = zd' (from
the static equilibrium) and the actuator's force F; u_c = -G x, F' =
(clip(u_c, +-u_max) - F) / tau; the road velocity linear between its
samples, as ours; its switching surfaces (the two suspension stops, lift-off,
the two stroke stops, the force limit) as ``events``.  It is checked against
the generated ``rhs`` at random states before anything is timed.

Accuracy: a reference per design by SciPy's DOP853 at rtol 1e-12, restarted
at every road sample on the bump (where the road velocity kinks) and at every
switching surface (terminal events).  The error of a run is the largest over
the states of max |x - reference| / max |reference| (each state relative to
its peak: they are in m, m/s and N).  Ours runs at its defaults (rtol 1e-8);
every SciPy method (RK45, DOP853, LSODA, Radau, ``t_eval`` on the road's grid,
restarted at the kinks and surfaces as the reference: without the restarts none
comes near) at the loosest rtol in 1e-6 .. 1e-11 (atol = rtol times each
state's scale) whose error is no more than ours plus the reference's own floor
(its difference from Radau at rtol 1e-12; a method exactly as accurate as ours
may differ from the reference by that much): its best setting at matching
accuracy.
The loops are timed once, on ``--loop`` designs spread over the batch, and
scaled to ``--designs``; the fastest is the baseline.  Ours: the best of
``--repeat`` runs.  BLAS threads pinned to 1.
"""

from __future__ import annotations

import argparse
import math
import os
import time

import numpy as np
from scipy.integrate import solve_ivp
from threadpoolctl import threadpool_limits

import avabsorber as av
from avabsorber.apps.paper.data import WEIGHTS_ACTIVE, reference_parameters
from avabsorber.vehicle.measures.limits import G as GRAVITY
from avabsorber.vehicle.measures.limits import static_equilibrium
from avabsorber.vehicle.roads import profiles
from run import best  # benchmarks/run.py: the best wall time of a few calls

VALUES = {"gap_stroke": 0.05}
ROAD = dict(height=0.05, length=0.5, V=10.0, dt=1e-3, duration=2.0, start=0.2)
# the states' scales (m, m/s, m, m/s, m, m/s, N) for SciPy's atol = rtol * scale
SCALE = np.array([0.05, 1.0, 0.05, 1.0, 0.05, 1.0, 1000.0])


def _designs(count: int):
    p = reference_parameters()
    p["c"] = p.pop("copt")
    p["cd"] = np.linspace(0.5, 2.0, count) * p["cd"]
    return av.design("absorber", "lqr", **p, **WEIGHTS_ACTIVE)


def ours(loop, road):
    return loop.simulate_nonlinear(road, values=VALUES)


def _scalar(loop, road, i: int):
    """Design i in plain floats: (fun, events), the quarter car with absorber written from its layout."""
    p = {k: float(np.broadcast_to(v, loop.shape)[i]) for k, v in loop.params.items()}
    nl = dict(loop.model.nonlinear.defaults) | VALUES
    ms, mn, md, k, c, kp, kd, cd = (p[n] for n in ("ms", "mn", "md", "k", "c", "kp", "kd", "cd"))
    gb, kb, k3, gr, kr = nl["gap_bump"], nl["k_bump"], nl["k3_bump"], nl["gap_rebound"], nl["k_rebound"]
    gs, ks, umax, tau = nl["gap_stroke"], nl["k_stroke"], nl["u_max"], nl["tau_u"]
    s0 = (ms + mn + md) * GRAVITY / kp  # the tyre's static compression
    g1, g2, g3, g4, g5, g6 = (float(x) for x in loop.G[i, 0])
    vel = road.track(road.tracks[0])[1].tolist()
    dt, last = road.dt, len(vel) - 2

    def fun(t, y):
        x1, x2, x3, x4, x5, x6, F = y
        f = t / dt
        j = min(max(int(math.floor(f)), 0), last)
        w = min(max(f - j, 0.0), 1.0)
        hd = vel[j] + w * (vel[j + 1] - vel[j])
        susp = -k * x1 - c * (x2 - x4)  # on s, -susp on n
        pb = -x1 - gb
        if pb > 0:
            susp += kb * pb + k3 * pb ** 3
        pr = x1 - gr
        if pr > 0:
            susp -= kr * pr
        tyre = kp * max(s0 - x3, 0.0) - kp * s0  # on n, from its static load
        ab = -kd * x5 - cd * (x6 - x2) + F  # on d, -ab on s
        if -x5 - gs > 0:
            ab += ks * (-x5 - gs)
        if x5 - gs > 0:
            ab -= ks * (x5 - gs)
        uc = -(g1 * x1 + g2 * x2 + g3 * x3 + g4 * x4 + g5 * x5 + g6 * x6)
        return [x2 - x4, (susp - ab) / ms, x4 - hd, (tyre - susp) / mn, x6 - x2, ab / md,
                (min(max(uc, -umax), umax) - F) / tau]

    events = [lambda t, y: -y[0] - gb, lambda t, y: y[0] - gr, lambda t, y: y[2] - s0,
              lambda t, y: -y[4] - gs, lambda t, y: y[4] - gs,
              lambda t, y: abs(g1 * y[0] + g2 * y[1] + g3 * y[2] + g4 * y[3] + g5 * y[4] + g6 * y[5]) - umax]
    return fun, events


def _check_rhs(loop, road, rng) -> float:
    """Largest relative difference of the hand-written right-hand side from the generated ``rhs``."""
    model = loop.model
    es = np.einsum("...ji,...i->...j", model.nonlinear_matrices(**loop.params)[2],
                   static_equilibrium(loop, GRAVITY).state)
    values = dict(model.nonlinear.defaults) | VALUES
    worst = 0.0
    for i in (0, loop.shape[0] - 1):
        fun, _ = _scalar(loop, road, i)
        p = {k: np.broadcast_to(v, loop.shape)[i] for k, v in loop.params.items()}
        for _ in range(20):
            x = rng.normal(size=6) * SCALE[:6] * rng.choice([0.5, 3.0])
            F = rng.normal() * 500
            t = rng.uniform(0.2, 0.25)
            hd = fun(t, np.r_[x, F])  # the road velocity at t from our x3' = x4 - h'
            d = x[3] - hd[2]
            ref = model.rhs(x, np.array([F]), np.array([d]), es[i], **p, **values)
            worst = max(worst, float(np.max(np.abs(np.array(hd[:6]) - ref) / (np.abs(ref) + 1e-9))))
    return worst


def piecewise(loop, road, i: int, method: str, rtol: float, atol: float | None = None) -> np.ndarray:
    """Design i by ``solve_ivp``, restarted at the road's kinks and at every switching surface.

    Each call runs to the next road sample on the bump (where the road velocity kinks) or to the first
    switching surface it meets (a terminal event), and the next starts there, a 1e-10 s Euler step past
    the surface (so that the crossed event does not stop it again at once): every step on one side of
    every kink, as a careful user would integrate a piecewise-smooth system.  Without the restarts no
    method reaches ours' accuracy (the kinks inside steps; see the module docstring).
    """
    fun, events = _scalar(loop, road, i)
    for e in events:
        e.terminal = True
    t = road.t
    vel = road.track(road.tracks[0])[1]
    kinks = t[1:-1][np.abs(np.diff(vel, 2)) > 0]
    breaks = np.unique(np.r_[t[0], kinks, t[-1]])
    atol = rtol * SCALE if atol is None else atol * SCALE
    out = np.full((t.size, 7), np.nan)
    x, a = np.zeros(7), t[0]
    for b in breaks[1:]:
        while a < b:
            on = (t >= a) & (t <= b)
            sol = solve_ivp(fun, (a, b), x, method=method, rtol=rtol, atol=atol, events=events, t_eval=t[on])
            if sol.status == -1:
                return np.full((t.size, 7), np.inf)  # failed: never accurate enough
            idx = np.flatnonzero(on)[:sol.t.size]  # the grid points reached (all of them without an event)
            out[idx] = sol.y.T
            if sol.status == 1:  # stopped at a surface: restart just past it
                k = next(j for j, te in enumerate(sol.t_events) if te.size)
                te, x = float(sol.t_events[k][-1]), sol.y_events[k][-1]
                step = min(1e-10, b - te)
                x, a = x + step * np.asarray(fun(te, x)), te + step
            else:
                x, a = sol.y[:, -1], b  # t_eval ends at b (a grid point)
    return out


def reference(loop, road, i: int) -> np.ndarray:
    """DOP853 at rtol 1e-12 (atol 1e-15 of each state's scale), restarted at kinks and surfaces."""
    return piecewise(loop, road, i, "DOP853", 1e-12, 1e-15)


def _error(xs: np.ndarray, ref: np.ndarray) -> float:
    """max over states of max |x - ref| / max |ref| (designs, samples)."""
    peak = np.abs(ref).max(axis=(0, 1))
    return float((np.abs(xs - ref).max(axis=(0, 1)) / peak).max())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--designs", type=int, default=1000)
    parser.add_argument("--loop", type=int, default=20, help="designs the SciPy loops are timed on (then scaled)")
    parser.add_argument("--repeat", type=int, default=2)
    args = parser.parse_args()
    import scipy

    print(f"numpy {np.__version__}, scipy {scipy.__version__}, {os.cpu_count()} cores, "
          f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}; BLAS pinned to 1 thread")
    road = profiles.bump(ROAD["height"], ROAD["length"], ROAD["V"], ROAD["dt"], ROAD["duration"],
                         start=ROAD["start"])
    loop = _designs(args.designs)
    check = np.linspace(0, args.designs - 1, args.loop).astype(int)  # the loop's designs, spread over the batch
    worst = _check_rhs(loop, road, np.random.default_rng(20160121))
    print(f"hand-written right-hand side against the generated rhs: largest relative difference {worst:.1e}")
    if worst > 1e-9:
        raise SystemExit("the hand-written right-hand side is not the model's: no comparison")
    with threadpool_limits(limits=1):
        run = ours(loop, road)
        t_ours = best(lambda: ours(loop, road), args.repeat)
        mine = np.concatenate([run.state, run.force], axis=-1)  # (designs, T, 7): the states and F
        ref = np.array([reference(loop, road, i) for i in check])
        # a second reference by another method: how far the reference itself can be trusted
        floor = _error(np.array([piecewise(loop, road, i, "Radau", 1e-12, 1e-15) for i in check]), ref)
        err_ours = _error(mine[check], ref)
        # |x - ref| <= |x - truth| + |truth - ref|: a method as accurate as ours may show ours' error plus the
        # reference's own; no comparison against this reference can tell such a method from ours
        target = err_ours + floor
        print(f"reference: DOP853 rtol 1e-12, piecewise; Radau rtol 1e-12 differs from it by {floor:.2e} (its "
              f"floor); a method matches ours when its error is at most ours plus the floor, {target:.2e}")
        m = run.measures()
        lifted = int((m["lift_offs_kp"] > 0).sum())
        stopped = int(sum((m[f"stop_contacts_{s}"] > 0) for s in ("d_stroke_bump", "d_stroke_rebound")).astype(bool).sum())
        print(f"ours: simulate_nonlinear, {args.designs} designs x {road.t.size} samples, rtol 1e-8: {t_ours:.3f} s; "
              f"{lifted} designs lift off, {stopped} hit a stroke stop; steps per design "
              f"{run.steps.min()}..{run.steps.max()}; error against the reference {err_ours:.2e} (on {check.size} "
              "designs)")
        rows = []
        for method in ("RK45", "DOP853", "LSODA", "Radau"):
            chosen = None
            for rtol in (1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11):
                t0 = time.perf_counter()
                xs = np.array([piecewise(loop, road, i, method, rtol) for i in check])
                t_loop = time.perf_counter() - t0
                err = _error(xs, ref)
                scaled = t_loop * args.designs / check.size
                if err <= target:
                    chosen = rtol
                    break
                if rows and scaled > min(rows)[0]:
                    print(f"{method:7s}: at rtol {rtol:g} already slower ({scaled:.2f} s) than the fastest at "
                          f"matching accuracy ({min(rows)[0]:.2f} s) and not yet as accurate; not pursued")
                    break
            if chosen is None:
                if not (rows and scaled > min(rows)[0]):
                    print(f"{method:7s}: no rtol down to 1e-11 reaches ours' accuracy (at 1e-11: error {err:.2e}, "
                          f"{scaled:.2f} s)")
                continue
            diff = _error(xs, mine[check])
            rows.append((scaled, method, chosen, err, diff))
            print(f"{method:7s} loop at rtol {chosen:g} (matching accuracy): {scaled:8.2f} s for {args.designs} "
                  f"(timed on {check.size}, scaled); error {err:.2e}; max |x - ours| / peak {diff:.2e}; "
                  f"ratio {scaled / t_ours:7.1f}x")
        t_ours = min(t_ours, best(lambda: ours(loop, road), args.repeat))
        print(f"ours, timed again after the loops: best {t_ours:.3f} s")
    if not rows:
        print("no SciPy method reached ours' accuracy: no baseline")
        return
    for scaled, method, chosen, err, diff in sorted(rows):
        print(f"  {method:7s} rtol {chosen:g}: {scaled:8.2f} s, ratio {scaled / t_ours:7.1f}x against ours' best")
    scaled, method, chosen, err, diff = min(rows)
    print(f"baseline (the fastest at matching accuracy): solve_ivp {method} rtol {chosen:g}, {scaled:.2f} s; "
          f"ours {t_ours:.3f} s: ratio {scaled / t_ours:.1f}x (target >= 50x); max |ours - baseline| / peak "
          f"{diff:.2e}")


if __name__ == "__main__":
    main()
