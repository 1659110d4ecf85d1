"""The computation of Section 4 with the paper's stated parameters.

:func:`compute` follows the paper's procedure: the reference quarter car of
Table 1 with c = copt; absorbers with md = ms/20 tuned by eq. (17); for each
absorber the suspension damping ratio xi that minimises its J (eq. 12,
Figure 2); the frequency responses of Figures 3 and 8-9; the r.m.s. values
over xi of Figure 4; the time domain of Figures 5-6 under white road velocity
(class C, 25 m/s, 250 m, W = 2 pi Gr V); and the standard active suspension of
Figures 7-9.  It measures what each claim C1-C13 speaks of; judging the
measures against the paper is :mod:`.judge`'s work.
"""

from __future__ import annotations

import math
import operator
import time
from dataclasses import dataclass, field

import numpy as np

from ...vehicle.designs.design import design as _loop_of
from ...vehicle.measures.frequency import frequency_response
from ...vehicle.measures.simulate import Simulation, simulate_lti, simulate_road
from ...vehicle.roads.road import white_noise
from ...vehicle.studies.sweep import sweep
from ...vehicle.designs.tuning import damping_from_ratio
from . import data as paper
from .readings import DT, STATED, Reading, intensity, parameters, road_hold

__all__ = ["Computation", "compute", "PER_UNIT_W", "SEED", "OMEGA", "DT", "REALISATIONS", "absorber_values",
           "quarter_car_values", "optimal_xi", "absorber_designs", "improvement", "figure_2", "c2_c6", "frequency_responses", "peak_gains",
           "c7_ratios", "reductions", "peaks", "pareto", "dominated_fraction", "time_domain", "road_steps"]

# J is linear in the road intensity W; the claims compare J per unit W (Section 4.1).
PER_UNIT_W = 1.0

SEED = 20160121
OMEGA = 2 * np.pi * np.logspace(-1, 2, 600)  # 0.1 to 100 Hz
REALISATIONS = 200  # road realisations for the statistics of C9 and C10


def absorber_values(p: dict, c) -> dict:
    """The absorber model's parameters: the reference car with suspension damping ``c``."""
    return {key: p[key] for key in ("ms", "mn", "md", "k", "kp", "kd", "cd")} | {"c": c}


def quarter_car_values(p: dict, c) -> dict:
    """The quarter car's parameters (no absorber) with suspension damping ``c``."""
    return {key: p[key] for key in ("ms", "mn", "k", "kp")} | {"c": c}


def road_steps() -> int:
    """Steps of DT over the paper's road segment: length / V / DT."""
    return int(round(paper.ROAD["length"] / paper.ROAD["V"] / DT))


def _least_J(J_of, grid: np.ndarray, J_grid: np.ndarray) -> tuple:
    """The grid minimum of J refined by a bounded scalar search between its neighbours: (x, J(x))."""
    from scipy.optimize import minimize_scalar  # here: `avabsorber derive` imports this module (its names)

    i = int(np.argmin(J_grid))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
    best = minimize_scalar(J_of, bounds=(lo, hi), method="bounded", options={"xatol": 1e-6})
    return float(best.x), float(best.fun)


def optimal_xi(p: dict, weights: dict, active: bool, grid=paper.XI_GRID, model: str = "absorber") -> tuple:
    """xi minimising J (eq. 12): the grid minimum refined by a bounded scalar search.

    ``model`` is "absorber" or "conventional" (the quarter car without the
    absorber, passive).  Returns ``(xi_opt, J(xi_opt), sweep over the grid)``.
    """
    values = absorber_values if model == "absorber" else quarter_car_values
    control = "lqr" if active else "passive"
    # errors="nan": with rho3 = 0 a lightly damped design may have no stabilising LQR; it is no optimum
    res = sweep(model, control=control, W=PER_UNIT_W, **values(p, damping_from_ratio(grid, p["ms"], p["k"])),
                **_model_weights(model, weights), errors="nan")

    def J(xi: float) -> float:
        cl = _loop_of(model, control, **values(p, damping_from_ratio(xi, p["ms"], p["k"])),
                      **_model_weights(model, weights))
        return float(cl.J(W=PER_UNIT_W))

    xi, Jmin = _least_J(J, grid, np.where(np.isfinite(res.J), res.J, np.inf))
    return xi, Jmin, res


def _model_weights(model: str, weights: dict) -> dict:
    """The weights a model takes: the quarter car without an actuator has no rho3."""
    return weights if model != "conventional" else {k: weights[k] for k in ("rho1", "rho2")}


def improvement(J_new, J_ref) -> float:
    """Percent improvement of J: 100 (1 - J_new / J_ref)."""
    return float(100 * (1 - J_new / J_ref))


def frequency_responses(designs: dict, omega: np.ndarray) -> dict:
    """name -> {output: H(j omega)} per unit road velocity h'."""
    out = {}
    for name, d in designs.items():
        H = frequency_response(d.A, d.B1, d.C, omega=omega)[..., 0]  # (F, p), per unit h'
        out[name] = {o: H[:, i] for i, o in enumerate(d.outputs)}
    return out


def peak_gains(responses: dict) -> dict:
    """name -> {output: max |H|} over the frequency grid."""
    return {n: {o: float(np.abs(h).max()) for o, h in r.items()} for n, r in responses.items()}


def c7_ratios(peak: dict) -> dict:
    """C7: the active absorber's peak gains over the conventional car's and the passive absorber's."""
    a, c, p = peak["active_absorber"], peak["conventional"], peak["passive_absorber"]
    return {
        "acceleration_peak_ratio_to_conventional": a["sprung_acceleration"] / c["sprung_acceleration"],
        "acceleration_peak_ratio_to_passive": a["sprung_acceleration"] / p["sprung_acceleration"],
        "tyre_peak_ratio_to_conventional": a["tyre_deflection"] / c["tyre_deflection"],
        "tyre_peak_ratio_to_passive": a["tyre_deflection"] / p["tyre_deflection"],
        "stroke_peak_ratio_to_conventional": a["suspension_stroke"] / c["suspension_stroke"],
    }


def reductions(active: dict, conventional: dict) -> dict:
    """C9's percent reductions of the r.m.s. acceleration and tyre deflection."""
    return {o: float(100 * (1 - active[o] / conventional[o])) for o in ("sprung_acceleration", "tyre_deflection")}


def peaks(sim) -> tuple:
    """C10: per realisation, the largest |absorber stroke| and power P = u (x6 - x2); and P(t)."""
    P = sim.outputs["actuator_force"] * sim.outputs["actuator_velocity"]
    return np.abs(sim.outputs["absorber_stroke"]).max(axis=-1), P.max(axis=-1), P


def pareto(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Mask of the points not dominated in (x, y), both to be minimised."""
    order = np.argsort(x)
    keep = np.zeros(x.size, dtype=bool)
    best = np.inf
    for i in order:
        if y[i] < best:
            keep[i] = True
            best = y[i]
    return keep


def dominated_fraction(px, py, ax, ay) -> float:
    """Share of the points (px, py) that some point of (ax, ay) weakly dominates."""
    dom = (ax[None, :] <= px[:, None]) & (ay[None, :] <= py[:, None])
    return float(dom.any(axis=1).mean())


def time_domain(designs: dict, W: float, steps: int, realisations: int, seed: int, hold: int = 1) -> dict:
    """Seeded road realisations at steps of DT; the same seed gives every design the same roads.

    ``hold > 1`` holds each road sample over ``hold`` steps (a road known at
    coarser spacing, e.g. one sample per metre): the loop is still advanced
    exactly at DT (:func:`~avabsorber.vehicle.measures.simulate.simulate_lti`),
    but the road lacks the content above 1/(2 hold DT), an artefact that
    :func:`~avabsorber.vehicle.measures.simulate.simulate_road` refuses for white
    noise and this reading asks for on purpose.
    """
    keep = ("sprung_acceleration", "tyre_deflection")
    extra = ("absorber_stroke", "actuator_force", "actuator_velocity")
    sims = {}
    if hold > 1:
        rng = np.random.default_rng(seed)
        samples = white_noise(W, hold * DT, -(-steps // hold), (realisations, 1), rng)
        d = np.repeat(samples, hold, axis=0)[:steps]
    for name in ("conventional", "active_absorber"):
        outs = keep + (extra if name == "active_absorber" else ())
        loop = designs[name]
        if hold == 1:
            sims[name] = simulate_road(loop, W, DT, steps, realisations=realisations, outputs=outs, rng=seed)
            continue
        rows = [loop.outputs.index(o) for o in outs]
        y, _ = simulate_lti(loop.A, loop.B1, loop.C[rows], d, DT)
        sims[name] = Simulation(np.arange(steps) * DT, {o: y[..., i] for i, o in enumerate(outs)}, d, W, DT)
    return sims


@dataclass
class Computation:
    """What the stated parameters give: designs, responses, simulations and each claim's measures.

    ``measures`` maps a claim key to the value(s) it is judged on; ``details``
    holds what the notes quote beside them (J values, percentiles, ...).
    """

    parameters: dict
    weights: dict
    W: float
    steps: int
    hold: int
    reading: Reading
    realisations: int
    xi: np.ndarray
    sweeps: dict
    xi_opt: dict
    J: dict
    designs: dict
    omega: np.ndarray
    responses: dict
    simulation: dict
    rms_road: dict
    peak: dict
    measures: dict
    details: dict
    timings: dict = field(default_factory=dict)


def _active_suspension(p: dict, wa: dict, kind: str):
    """The standard active suspension of Figures 7-9 (c = copt) under the reading ``kind``."""
    values = quarter_car_values(p, p["copt"])
    if kind == "absorber_weights":
        return _loop_of("active_suspension", "lqr", **values, **wa)
    if kind == "own_cost":
        return _loop_of("active_suspension", "lqr", **values, **(wa | {"rho3": 0.0}))
    # skyhook: the sky damper c_sky of least J, from a log grid refined by a scalar search in log c_sky
    grid = np.linspace(1.0, 5.0, 41)  # log10 c_sky [N s/m]
    J_grid = _loop_of("active_suspension", "skyhook", **values, **wa, c_sky=10 ** grid).J(W=PER_UNIT_W)

    def J(x: float) -> float:
        return float(_loop_of("active_suspension", "skyhook", **values, **wa, c_sky=10 ** x).J(W=PER_UNIT_W))

    x, _ = _least_J(J, grid, np.where(np.isfinite(J_grid), J_grid, np.inf))
    return _loop_of("active_suspension", "skyhook", **values, **wa, c_sky=10 ** x)


def figure_2(p: dict, wp: dict, wa: dict, reading: Reading = STATED) -> tuple:
    """The designs of Figure 2 for the weights ``wp`` (passive) and ``wa`` (active).

    Returns ``(xi_opt, J, sweeps, designs)``: each absorber's least-J damping
    ratio (and the conventional car's), J per unit W of the conventional car
    and both absorbers (``"active_absorber_performance"``: without the
    control term rho3 E[u^2]), the xi sweeps, and the closed loops (the
    conventional car at copt or, under the reading, at its own least J, both
    absorbers at their xi_opt, the active suspension).
    """
    xi_opt, J, sweeps, designs = absorber_designs(p, wp, wa, reading)
    return xi_opt, J, sweeps, designs | {"active_suspension": _active_suspension(p, wa, reading.active_suspension)}


def absorber_designs(p: dict, wp: dict, wa: dict, reading: Reading) -> tuple:
    """:func:`figure_2` without the active suspension (what C2-C6 need)."""
    xp, Jp, sp = optimal_xi(p, wp, active=False)
    xa, Ja, sa = optimal_xi(p, wa, active=True)
    xc, Jc, _ = optimal_xi(p, wp, active=False, model="conventional")
    c_conv = p["copt"] if reading.conventional == "copt" else float(damping_from_ratio(xc, p["ms"], p["k"]))
    conventional = _loop_of("conventional", "passive", **quarter_car_values(p, c_conv), rho1=wp["rho1"],
                            rho2=wp["rho2"])
    active = _loop_of("absorber", "lqr", **absorber_values(p, damping_from_ratio(xa, p["ms"], p["k"])), **wa)
    designs = {
        "conventional": conventional,
        "passive_absorber": _loop_of("absorber", "passive", **absorber_values(
            p, damping_from_ratio(xp, p["ms"], p["k"])), **wp),
        "active_absorber": active,
    }
    control_term = wa["rho3"] * float(active.rms(PER_UNIT_W)["actuator_force"]) ** 2
    J = {"conventional": float(conventional.J(W=PER_UNIT_W)), "passive_absorber": Jp, "active_absorber": Ja,
         "active_absorber_performance": Ja - control_term}
    return {"passive": xp, "active": xa, "conventional": xc}, J, {"passive": sp, "active": sa}, designs


def c2_c6(xi_opt: dict, J: dict, comparison: str = "whole") -> dict:
    """C2, C3 (the least-J damping ratios) and C4-C6 (the improvements in J) of Figure 2's designs.

    ``comparison="performance"`` compares the active absorber's J without its control term.
    """
    Ja = J["active_absorber"] if comparison == "whole" else J["active_absorber_performance"]
    return {"C2": xi_opt["passive"], "C3": xi_opt["active"],
            "C4": improvement(Ja, J["conventional"]),
            "C5": improvement(Ja, J["passive_absorber"]),
            "C6": improvement(J["passive_absorber"], J["conventional"])}


def _figure_4(sweeps: dict, xi_opt: dict, xi: np.ndarray) -> dict:
    """C8: the xi of least r.m.s. acceleration and tyre deflection, and the envelopes' dominance."""
    c8, fronts = {}, {}
    for name in ("passive", "active"):
        s = sweeps[name]
        acc, tyre = s.rms["sprung_acceleration"], s.rms["tyre_deflection"]
        c8[f"{name}_comfort_xi"] = float(xi[np.argmin(acc)])
        c8[f"{name}_handling_xi"] = float(xi[np.argmin(tyre)])
        c8[f"{name}_xi_opt"] = xi_opt[name]
        fronts[name] = pareto(tyre, acc)
    sp, sa = sweeps["passive"], sweeps["active"]
    c8["passive_front_dominated_by_active"] = dominated_fraction(
        sp.rms["tyre_deflection"][fronts["passive"]], sp.rms["sprung_acceleration"][fronts["passive"]],
        sa.rms["tyre_deflection"], sa.rms["sprung_acceleration"])
    return c8


def _figures_5_6(simulation: dict, rms_road: dict, statistic: str = "stationary") -> tuple:
    """C9 (stationary, or the median over the records, with the records' spread) and C10 (median maxima)."""
    conv_sim, act_sim = simulation["conventional"], simulation["active_absorber"]
    std_red = {o: 100 * (1 - act_sim.outputs[o].std(axis=-1) / conv_sim.outputs[o].std(axis=-1))
               for o in ("sprung_acceleration", "tyre_deflection")}
    if statistic == "stationary":
        stationary = reductions(rms_road["active_absorber"], rms_road["conventional"])
    else:
        stationary = {o: float(np.median(v)) for o, v in std_red.items()}
    stroke_max, power_max, P = peaks(act_sim)
    c10 = {"absorber_stroke": float(np.median(stroke_max)), "power": float(np.median(power_max))}
    details = {"C9_realisations": std_red, "C10_stroke_max": stroke_max, "C10_power_max": power_max,
               "C10_mean_power": float(P.mean())}
    return stationary, c10, details


def _figures_7_9(responses: dict, peak: dict, rms_road: dict, omega: np.ndarray) -> tuple:
    """C11: gain ratios active suspension / active absorber at three frequencies; C12: force ratios."""
    c11_claim = paper.claim("C11")
    f = omega / (2 * np.pi)
    conventional = responses["conventional"]
    body = int(np.argmax(np.abs(conventional["sprung_acceleration"]) * (f < c11_claim.threshold("body_band_hz"))))
    hop = int(np.argmax(np.abs(conventional["tyre_deflection"]) * (f > c11_claim.threshold("hop_band_hz"))))
    low = int(np.argmin(np.abs(f - c11_claim.threshold("low_frequency_hz"))))

    def ratio(output: str, i: int) -> float:
        return float(np.abs(responses["active_suspension"][output][i])) \
            / float(np.abs(responses["active_absorber"][output][i]))

    c11 = {
        "body_resonance_hz": float(f[body]),
        "wheel_hop_hz": float(f[hop]),
        "acceleration_ratio_at_body": ratio("sprung_acceleration", body),
        "tyre_ratio_at_body": ratio("tyre_deflection", body),
        "acceleration_ratio_at_hop": ratio("sprung_acceleration", hop),
        "tyre_ratio_at_hop": ratio("tyre_deflection", hop),
        "stroke_ratio_at_0_5_hz": ratio("suspension_stroke", low),
    }
    # numpy division: an active absorber that applies no force (rho3 -> inf) gives an infinite ratio
    c12 = {"peak_force_ratio": float(np.divide(peak["active_suspension"]["actuator_force"],
                                               peak["active_absorber"]["actuator_force"])),
           "rms_force_ratio": float(np.divide(rms_road["active_suspension"]["actuator_force"],
                                              rms_road["active_absorber"]["actuator_force"]))}
    return c11, c12


def _scaled(sim: Simulation, W: float) -> Simulation:
    """A unit-intensity simulation at intensity W: the same roads, every signal times sqrt(W)."""
    r = math.sqrt(W / PER_UNIT_W)
    return Simulation(sim.t, {o: y * r for o, y in sim.outputs.items()}, sim.d * r, W, sim.dt)


MAX_REALISATIONS = 2000  # each a 250 m road of 10^4 steps and 8 signals: 2000 of them hold about 1.3 GB


def _check_realisations(realisations) -> int:
    try:
        n = operator.index(realisations)
    except TypeError:
        n = None
    if n is None or isinstance(realisations, bool) or not 1 <= n <= MAX_REALISATIONS:
        raise ValueError(f"realisations must be a positive integer (number of seeded roads) of at most "
                         f"{MAX_REALISATIONS}; got {realisations!r}")
    return n


def _check_progress(progress):
    """A ``progress(message)`` callable or None."""
    if progress is not None and not callable(progress):
        raise TypeError(f"progress must be None or a callable(message); got {progress!r}")
    return progress or (lambda message: None)


def _cached(cache, key, make):
    if cache is None:
        return make()
    if key not in cache:
        cache[key] = make()
    return cache[key]


def compute(progress=None, realisations: int = REALISATIONS, reading: Reading = STATED,
            cache: dict | None = None) -> Computation:
    """Run Section 4 under ``reading`` (by default the stated one); ``progress(message)`` is told of each step.

    ``realisations`` is the number of seeded 250 m roads behind C9's spread and
    C10's medians (the paper shows one; 200 by default).  ``cache``, a dict
    kept by the caller, shares the designs and the (unit-intensity) road
    simulations between readings that differ only in what does not change
    them: the search over readings passes one.
    """
    realisations = _check_realisations(realisations)
    if not isinstance(reading, Reading):
        raise TypeError(f"reading must be an avabsorber.apps.paper.readings.Reading; got {type(reading).__name__}")
    say = _check_progress(progress)
    timings = {}
    t0 = time.perf_counter()
    p = parameters(reading)
    wp, wa = reading.weights()
    W, hold = intensity(reading), road_hold(reading)
    steps = road_steps()
    xi = paper.XI_GRID
    say("C1: copt of Table 1")
    measures = {"C1": p["copt"]}

    say("Figure 2: J(xi) of the passive and the active absorber")
    o = reading.options()
    key = (reading.rho1, reading.rho2, reading.rho3, o["mapping"], o["tuning"], o["absorber_mass"],
           o["conventional"])
    xi_opt, J, sweeps, designs = _cached(cache, ("absorbers",) + key, lambda: absorber_designs(p, wp, wa, reading))
    designs = designs | {"active_suspension": _cached(
        cache, ("active suspension", o["active_suspension"]) + key,
        lambda: _active_suspension(p, wa, o["active_suspension"]))}
    measures.update(c2_c6(xi_opt, J, reading.comparison))
    timings["figure 2"] = time.perf_counter() - t0

    say("Figure 3: frequency responses")
    t1 = time.perf_counter()
    responses = frequency_responses(designs, OMEGA)
    peak = peak_gains(responses)
    rms_road = {n: {o: float(v) for o, v in d.rms(W).items()} for n, d in designs.items()}
    measures["C7"] = c7_ratios(peak)
    timings["figure 3"] = time.perf_counter() - t1

    say("Figure 4: r.m.s. acceleration vs tyre deflection over xi")
    measures["C8"] = _figure_4(sweeps, xi_opt, xi)

    say(f"Figures 5-6: time domain, {realisations} roads x {steps} steps")
    t2 = time.perf_counter()
    if cache is None:
        simulation = time_domain(designs, W, steps, realisations, SEED, hold)
    else:  # readings that differ only in W share one unit-intensity simulation
        unit = _cached(cache, ("roads", hold, realisations) + key,
                       lambda: time_domain(designs, PER_UNIT_W, steps, realisations, SEED, hold))
        simulation = {n: _scaled(sim, W) for n, sim in unit.items()}
    measures["C9"], measures["C10"], details = _figures_5_6(simulation, rms_road, reading.time_domain)
    timings["figures 5-6"] = time.perf_counter() - t2

    say("Figures 7-9: standard active suspension")
    measures["C11"], measures["C12"] = _figures_7_9(responses, peak, rms_road, OMEGA)
    measures["C13"] = 100 * p["md"] / p["ms"]
    return Computation(
        parameters=p, weights={"passive": wp, "active": wa}, W=W, steps=steps, hold=hold, reading=reading,
        realisations=realisations,
        xi=xi, sweeps=sweeps, xi_opt=xi_opt, J=J, designs=designs, omega=OMEGA, responses=responses,
        simulation=simulation, rms_road=rms_road, peak=peak, measures=measures, details=details,
        timings=timings,
    )
