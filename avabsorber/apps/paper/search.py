"""The systematic search of the paper's readings, and bounds for the claims no reading reaches.

:func:`search` reads the paper in every way :data:`.data.READING_OPTIONS`
lists and over a grid of the three weights, in two stages:

1. *Screening* (batched): C2-C6 for every weight triple of
   ``RHO1 x RHO2 x RHO3`` under every tuning, absorber mass, conventional
   damping and comparison of J -- the LQR designs of the whole grid in a few
   sweeps over xi, the passive J formed from one sweep (J is linear in the
   weights of a passive design).  A grid point *may* hold C2 (C3) when its
   grid xi_opt lies within the tolerance plus one grid step of the printed
   value (the refined optimum lies between the grid minimum's neighbours);
   C4-C6 within the tolerance plus ``SCREEN_MARGIN``.
2. *Evaluation*: every named reading (one open point changed from the stated
   reading, or a printed number read another way) is computed in full
   (:func:`.compute.compute`, every claim C1-C13); so are the stated weights
   and the best screened weight triple of each discrete option, each under
   the options of the later open points under which most of their claims
   hold.  The later points move disjoint claims (the active suspension C11
   and C12, the time domain and the intensity C9 and C10), so their best
   options are found group by group, every combination within a group
   tried; designs and unit-intensity simulations are shared between them.

The reading under which most claims hold at once is the admissible reading
(no contradiction of another stated fact) with the most ``reproduced`` /
``holds`` statuses; ties go to the fewer changes from the stated reading,
then to the smaller distance of C2-C6 to the printed values.

:func:`c9_bound` is the quantitative reason for C9: the largest stationary
tyre-deflection reduction an active absorber of the paper's mass achieves
while it cuts the sprung-mass acceleration by the printed 21.1 %, over every
kd, cd, c and every weight of eq. (12) (which, with rho1, rho3 -> 0, is every
H2-optimal state feedback: the least tyre variance at an acceleration bound
is the LQR of a weighted sum of the two), found by the constrained optimiser
with exact gradients from many starts.

The search takes minutes: ``avabsorber readings`` runs it and writes
``readings.json``; the package ships the file it wrote
(``avabsorber/apps/paper/readings.json``), which the reproduction reads.
"""

from __future__ import annotations

import itertools
import math
import time

import numpy as np

from ...numerics.care import RiccatiError
from ...vehicle.designs.tuning import damping_from_ratio
from ...vehicle.models.model import load_model
from ...vehicle.studies.sweep import sweep
from . import data as paper
from .compute import PER_UNIT_W, absorber_designs, absorber_values, c2_c6, compute, improvement, quarter_car_values
from .judge import judge
from .readings import STATED, Reading, intensity, parameters

__all__ = ["RHO1", "RHO2", "RHO3", "XI", "SCREEN_MARGIN", "FIT_CLAIMS", "fit_distance", "screen",
           "named_readings", "score", "search", "c9_bound", "passes", "reading_row", "excess",
           "refine_weights", "SPACINGS", "road_spacing"]

RHO1 = np.logspace(1, 7, 13)  # half decades
RHO2 = np.logspace(1, 7, 13)
# rho3 = 0 is no point of the grid: the active absorber then has no stabilising LQR at any xi (the control
# cancels the sprung-mass acceleration and the cost no longer sees the absorber's modes); the named reading
# "rho3=0" shows it
RHO3 = np.logspace(-11, -1, 6)
XI = paper.XI_GRID[::4]  # step 0.02
SCREEN_MARGIN = 1.0  # percentage points of C4-C6 the refined designs may move from the grid's
FIT_CLAIMS = ("C2", "C3", "C4", "C5", "C6")
_DESIGN_DIMENSIONS = ("tuning", "absorber_mass")
# The later open points each move only their own claims, so the most claims hold under their best options
# chosen group by group: the active suspension moves C11, C12; the time domain and the intensity C9, C10.
_LATER_GROUPS = ((("active_suspension",), ("C11", "C12")), (("time_domain", "intensity"), ("C9", "C10")))
EVALUATED_PER_OPTION = 1  # best screened weight triples evaluated in full per discrete design option
REFINED_OPTIONS = 3  # the admissible discrete options of least screened distance whose weights are refined


def fit_distance(values: dict):
    """sum over C2-C6 of ((computed - printed) / fit_scale)^2; arrays broadcast."""
    return sum(((values[k] - paper.claim(k).paper) / paper.claim(k).fit_scale) ** 2 for k in FIT_CLAIMS)


def excess(values: dict):
    """sum over C2-C6 of (|computed - printed| / tolerance - 1/2)^2 beyond half the tolerance, 0 within it,
    plus the fit distance / 1e4 (which orders the points where every claim is that close).

    Half the tolerance: a refined reading lies well inside each claim's tolerance, not on its edge.
    """
    out = fit_distance(values) * 1e-4
    for k in FIT_CLAIMS:
        c = paper.claim(k)
        out = out + np.maximum(np.abs(values[k] - c.paper) / c.tolerance - 0.5, 0) ** 2
    return out


def passes(claims: dict) -> int:
    """How many claims are ``reproduced`` or ``hold``."""
    return sum(c["status"] in ("reproduced", "holds") for c in claims.values())


def _grid_J(p: dict) -> dict:
    """J per unit W over (xi, rho1, rho2, rho3) of both absorbers, the conventional car over (xi, rho1, rho2)."""
    c = damping_from_ratio(XI, p["ms"], p["k"])
    model = load_model("absorber")
    passive = sweep("absorber", control="passive", W=PER_UNIT_W, **absorber_values(p, c), rho1=1.0, rho2=1.0,
                    rho3=0.0)
    r1, r2, r3 = RHO1[None, :, None, None], RHO2[None, None, :, None], RHO3[None, None, None, :]
    w = model.output_weights(rho1=r1[..., 0], rho2=r2[..., 0], rho3=0.0)
    Jp = sum(w[..., i] * passive.rms[o][:, None, None] ** 2 for i, o in enumerate(model.outputs))
    # errors="nan": with rho3 = 0 some lightly damped designs have no stabilising LQR (a mode the cost
    # does not see on the imaginary axis); they are no optimum
    active = sweep("absorber", control="lqr", W=PER_UNIT_W, **absorber_values(p, c[:, None, None, None]),
                   rho1=r1, rho2=r2, rho3=r3, errors="nan")
    Ja = np.where(np.isfinite(active.J), active.J, np.inf)
    Ja_performance = Ja - r3 * np.nan_to_num(active.rms["actuator_force"]) ** 2
    conv = sweep("conventional", control="passive", W=PER_UNIT_W, **quarter_car_values(p, c), rho1=1.0, rho2=1.0)
    cm = load_model("conventional")
    wc = cm.output_weights(rho1=RHO1[None, :, None], rho2=RHO2[None, None, :])
    Jc_xi = sum(wc[..., i] * conv.rms[o][:, None, None] ** 2 for i, o in enumerate(cm.outputs))
    copt = sweep("conventional", control="passive", W=PER_UNIT_W, **quarter_car_values(p, p["copt"]),
                 rho1=RHO1[:, None], rho2=RHO2[None, :]).J
    return {"passive": Jp, "active": Ja, "active_performance": Ja_performance, "conventional_xi": Jc_xi,
            "conventional_copt": copt}


def screen(progress=None) -> dict:
    """Stage 1: C2-C6 on the weight grid under every discrete design option, and which may hold.

    Returns ``{options: {"C2".."C6": arrays (RHO1, RHO2, RHO3), "may_hold": count array, "distance": array}}``
    keyed by the tuple (tuning, absorber_mass, conventional, comparison).
    """
    from .compute import _check_progress

    say = _check_progress(progress)
    step = XI[1] - XI[0]
    out = {}
    for tuning, mass in itertools.product(*(tuple(o.key for o in paper.READING_OPTIONS[d])
                                            for d in _DESIGN_DIMENSIONS)):
        say(f"screening: tuning {tuning}, absorber mass {mass}")
        p = parameters(Reading(tuning=tuning, absorber_mass=mass))
        J = _grid_J(p)
        Jp, Ja = J["passive"].min(0), J["active"].min(0)
        xp, xa = XI[J["passive"].argmin(0)], XI[J["active"].argmin(0)]
        c13 = 100 * p["md"] / p["ms"]
        for conventional in ("copt", "own_optimum"):
            Jc = J["conventional_copt"] if conventional == "copt" else J["conventional_xi"].min(0)
            Jc = Jc[..., None]
            for comparison in ("whole", "performance"):
                Ja_c = Ja if comparison == "whole" else np.take_along_axis(
                    J["active_performance"], J["active"].argmin(0)[None], 0)[0]
                values = {"C2": np.broadcast_to(xp[..., None], Ja.shape), "C3": xa,
                          "C4": 100 * (1 - Ja_c / Jc), "C5": 100 * (1 - Ja_c / Jp[..., None]),
                          "C6": np.broadcast_to(100 * (1 - Jp / Jc[..., 0])[..., None], Ja.shape)}
                may = sum(np.abs(values[k] - paper.claim(k).paper) <= paper.claim(k).tolerance
                          + (step if k in ("C2", "C3") else SCREEN_MARGIN) for k in FIT_CLAIMS)
                out[(tuning, mass, conventional, comparison)] = {
                    **values, "may_hold": may, "distance": fit_distance(values), "C13": c13}
    return out


def _option_keys(dimension: str) -> tuple:
    return tuple(o.key for o in paper.READING_OPTIONS[dimension])


def named_readings() -> dict:
    """The readings of the printed text: each open point changed alone, and the printed numbers read otherwise."""
    out = {"stated": STATED}
    for dimension in paper.READING_OPTIONS:
        for key in _option_keys(dimension)[1:]:
            out[f"{dimension}={key}"] = Reading(**{dimension: key})
    # the printed weights read otherwise: an exponent one lower, the control weight in other units
    out["rho1=5e3"] = Reading(rho1=5.0e3)
    out["rho2=5e2"] = Reading(rho2=5.0e2)
    out["rho3=0"] = Reading(rho3=0.0)
    out["rho3=1e-11 (u in kN)"] = Reading(rho3=1.0e-11)
    return out


def score(reading: Reading, claims: dict) -> tuple:
    """The order of readings: admissible first, most claims holding, fewest changes, closest C2-C6."""
    values = {k: claims[k]["computed"] for k in FIT_CLAIMS}
    return (reading.admissible(), passes(claims), -len(reading.changes()), -float(fit_distance(values)))


def reading_row(name: str, reading: Reading, claims: dict, kind: str) -> dict:
    """One row of the table readings x claims."""
    return {"name": name, "kind": kind, "reading": reading.to_dict(), "describe": reading.describe(),
            "contradicts": reading.contradictions(), "artefacts": reading.artefacts(), "passes": passes(claims),
            "distance": float(fit_distance({k: claims[k]["computed"] for k in FIT_CLAIMS})),
            "claims": {k: {"computed": c["computed"], "status": c["status"]} for k, c in claims.items()}}


def _best_screened(screened: dict) -> list:
    """The weight triples evaluated in full: per discrete option, the most may-hold, then the closest."""
    out = []
    for options, s in screened.items():
        order = np.lexsort((s["distance"].ravel(), -s["may_hold"].ravel()))
        for flat in order[:EVALUATED_PER_OPTION]:
            i, j, l = np.unravel_index(int(flat), s["distance"].shape)
            tuning, mass, conventional, comparison = options
            out.append(Reading(rho1=float(RHO1[i]), rho2=float(RHO2[j]), rho3=float(RHO3[l]), tuning=tuning,
                               absorber_mass=mass, conventional=conventional, comparison=comparison))
    return out


def refine_weights(reading: Reading, maxfev: int = 150) -> tuple:
    """The weights under ``reading``'s options that bring C2-C6 within their tolerances, or closest to them.

    Nelder-Mead in log10 (rho1, rho2, rho3) on :func:`excess`, from the reading's weights (a screened grid
    point); every evaluation designs Figure 2 as :func:`.compute.compute` does.  Returns (the refined
    reading, its excess).
    """
    from scipy.optimize import minimize  # here: `avabsorber derive` imports this package's names

    def distance(z) -> float:
        r = Reading(**(reading.to_dict() | dict(zip(("rho1", "rho2", "rho3"), (float(10 ** v) for v in z)))))
        wp, wa = r.weights()
        try:
            xi_opt, J, _, _ = absorber_designs(parameters(r), wp, wa, r)
        except (RiccatiError, ValueError):
            return np.inf
        return float(excess(c2_c6(xi_opt, J, r.comparison)))

    z0 = np.log10([reading.rho1, reading.rho2, reading.rho3])
    res = minimize(distance, z0, method="Nelder-Mead",
                   options={"xatol": 1e-3, "fatol": 1e-4, "maxfev": maxfev, "initial_simplex": z0 + 0.25 * np.vstack(
                       [np.zeros(3), np.eye(3)])})
    z = res.x if res.fun <= distance(z0) else z0
    return Reading(**(reading.to_dict() | dict(zip(("rho1", "rho2", "rho3"), (float(10 ** v) for v in z))))), \
        float(min(res.fun, distance(z0)))


def _best_later_options(base: Reading, claims_of) -> Reading:
    """``base`` with, for each group of later open points, the options under which most of its claims hold.

    ``claims_of(reading)`` judges a reading.  Within a group the order is: admissible options first, most of
    the group's claims holding, fewest changes from the stated reading.
    """
    chosen = {}
    for dimensions, keys in _LATER_GROUPS:
        def rank(combo):
            reading = Reading(**(base.to_dict() | dict(zip(dimensions, combo))))
            claims = claims_of(reading)
            admissible = reading.admissible()
            held = sum(claims[k]["status"] in ("reproduced", "holds") for k in keys)
            return admissible, held, -sum(k != _option_keys(d)[0] for d, k in zip(dimensions, combo))
        best = max(itertools.product(*(_option_keys(d) for d in dimensions)), key=rank)
        chosen.update(zip(dimensions, best))
    return Reading(**(base.to_dict() | chosen))


def search(progress=None, realisations: int = 50) -> dict:
    """Both stages and the bound of C9; the JSON-ready result that ``avabsorber readings`` writes."""
    from .compute import _check_progress, _check_realisations

    realisations = _check_realisations(realisations)  # before minutes of screening
    say = _check_progress(progress)
    t0 = time.perf_counter()
    screened = screen(say)
    cache = {}
    rows, infeasible = [], []

    def evaluate(name: str, reading: Reading, kind: str) -> None:
        try:
            claims = judge(compute(realisations=realisations, reading=reading, cache=cache))
        except RiccatiError as e:  # no design of this reading exists
            infeasible.append({"name": name, "reading": reading.to_dict(), "describe": reading.describe(),
                               "error": str(e).split(";")[0]})
            return
        rows.append(reading_row(name, reading, claims, kind))

    say("evaluating the named readings")
    for name, reading in named_readings().items():
        evaluate(name, reading, "named")
    say("evaluating the best screened weights under the best later options")

    def claims_of(reading: Reading) -> dict:
        return judge(compute(realisations=realisations, reading=reading, cache=cache))

    bases = _best_screened(screened)
    say(f"refining the weights of the {REFINED_OPTIONS} admissible options closest to the printed C2-C6")
    admissible = sorted((b for b in bases if b.admissible()), key=lambda b: float(
        screened[(b.tuning, b.absorber_mass, b.conventional, b.comparison)]["distance"].min()))
    refined = [refine_weights(b)[0] for b in admissible[:REFINED_OPTIONS]]
    for base in [STATED] + refined + bases:
        try:
            reading = _best_later_options(base, claims_of)
        except RiccatiError as e:
            infeasible.append({"name": f"fit: {base.describe()}", "reading": base.to_dict(),
                               "describe": base.describe(), "error": str(e).split(";")[0]})
            continue
        evaluate(f"fit {len([r for r in rows if r['kind'] == 'fit']) + 1}", reading, "fit")
        cache.clear()  # the next base shares no design
    say("the bound of C9: constrained optimisation from many starts")
    bound = c9_bound()
    say("the bound of C9 within the paper's 8 cm of absorber travel")
    try:
        bound_travel = c9_bound(travel=True)
    except (RuntimeError, ValueError) as e:  # reported as such: the table then has no travel bound
        bound_travel = {"error": str(e)}
    admissible = [r for r in rows if Reading(**r["reading"]).admissible()]
    best = max(admissible, key=lambda r: score(Reading(**r["reading"]), r["claims"]))
    summary = {
        "screened_readings": int(sum(s["may_hold"].size for s in screened.values())),
        "screen_may_hold_max": {" ".join(k): int(s["may_hold"].max()) for k, s in screened.items()},
        "best_distance": {" ".join(k): float(s["distance"].min()) for k, s in screened.items()},
        "evaluated_readings": len(rows),
    }
    return {"grid": {"rho1": RHO1.tolist(), "rho2": RHO2.tolist(), "rho3": RHO3.tolist(),
                     "xi": [float(XI[0]), float(XI[-1]), int(XI.size)], "screen_margin": SCREEN_MARGIN,
                     "realisations": realisations},
            "best": best["name"], "rows": rows, "infeasible": infeasible, "screen": summary, "c9_bound": bound,
            "c9_bound_travel": bound_travel, "road_spacing": road_spacing(realisations),
            "seconds": time.perf_counter() - t0}


SPACINGS = (0.025, 0.25, 0.5, 1.0, 2.0)  # m: the road's sample spacing, 1 ms at 25 m/s to 2 m


def road_spacing(realisations: int = 50) -> dict:
    """C9 (record medians) and C10 of the stated designs against the spacing of the held road samples.

    How the per-metre reading's numbers move with its artefact, the spacing (1 m is
    ``time_domain=per_metre``; 0.025 m is one sample per 1 ms step).
    """
    from .compute import DT, SEED, _figures_5_6, road_steps, time_domain

    p = parameters(STATED)
    wp, wa = STATED.weights()
    _, _, _, designs = absorber_designs(p, wp, wa, STATED)
    W, V = intensity(STATED), paper.ROAD["V"]
    out = {"spacing_m": list(SPACINGS), "C9": [], "C10": []}
    for spacing in SPACINGS:
        hold = max(1, int(round(spacing / V / DT)))
        sims = time_domain(designs, W, road_steps(), realisations, SEED, hold)
        rms = {n: {o: float(v) for o, v in d.rms(W).items()} for n, d in designs.items()}
        c9, c10, _ = _figures_5_6(sims, rms, "records")
        out["C9"].append(c9)
        out["C10"].append(c10)
    return out


def c9_bound(starts: int = 12, seed: int = 2016, travel: bool = False) -> dict:
    """The largest tyre-deflection reduction of an active absorber that cuts the acceleration by 21.1 %.

    Minimises var(tyre deflection) over kd, cd, c, rho1, rho2, rho3 (md =
    ms/20) subject to rms(sprung acceleration) <= (1 - 0.211) times the
    conventional car's (c = copt), under white road velocity (the reductions
    do not depend on its intensity), with the exact gradients
    (:func:`~avabsorber.vehicle.studies.optimisation.optimise`, ``control="lqr"``).
    Without a travel limit the supremum lies where the absorber mass becomes
    a free reaction mass (kd, rho3 -> 0) of unbounded travel; ``travel=True``
    also keeps 3 sigma of the absorber stroke within the paper's own 8 cm
    (Section 5: 'the limited travel of the vibration absorber (within 8 cm)')
    on the paper's road.
    """
    from ...vehicle.designs.design import design
    from ...vehicle.studies.optimisation import optimise

    p = parameters(STATED)
    conventional = design("conventional", "passive", **quarter_car_values(p, p["copt"]), rho1=1.0, rho2=1.0)
    rms_c = {o: float(v) for o, v in conventional.rms(PER_UNIT_W).items()}
    cut = paper.C9_BOUND["acceleration_reduction"]
    limit = (1 - cut / 100) * rms_c["sprung_acceleration"]
    bounds = {k: tuple(v) for k, v in paper.C9_BOUND["bounds"].items()}
    start = absorber_values(p, p["copt"]) | dict(paper.WEIGHTS_ACTIVE)
    constraints = [f"rms:sprung_acceleration<={limit!r}"]
    stroke_limit = None
    if travel:  # 3 sigma <= 8 cm on the paper's road, per unit intensity
        stroke_limit = paper.claim("C10").paper["absorber_stroke"] / 3 / math.sqrt(intensity(STATED))
        constraints.append(f"rms:absorber_stroke<={stroke_limit!r}")
    res = optimise("absorber", list(bounds), bounds=bounds, objective="var:tyre_deflection", control="lqr",
                   starts=starts, seed=seed, W=PER_UNIT_W, constraints=constraints, **start)
    ok = np.asarray(res.feasible) & np.asarray(res.converged)
    if not ok.any():
        raise RuntimeError("c9_bound: no start converged to a feasible optimum; " + res.messages[0])
    i = int(np.argmin(np.where(ok, res.fun, np.inf)))
    x = dict(zip(list(bounds), (float(v) for v in res.x[i])))
    tyre = math.sqrt(float(res.fun[i]))
    return {"label": "the largest stationary tyre-deflection reduction of an active absorber (md = ms/20, any kd, "
                     "cd, c and weights of eq. 12) that cuts the sprung-mass acceleration by 21.1 %"
                     + (", its 3 sigma absorber travel within 8 cm on the paper's road" if travel else ""),
            "absorber_stroke_limit": stroke_limit, "absorber_stroke_rms": float(np.asarray(res.constraint_values)[i, 1]) if travel else None,
            "acceleration_reduction": cut, "conventional_rms": rms_c, "acceleration_limit": limit,
            "tyre_reduction": improvement(tyre, rms_c["tyre_deflection"]), "design": x,
            "active_bounds": dict(res.active_bounds[i]), "starts": starts,
            "converged_feasible_starts": int(ok.sum()),
            "spread_of_converged": float(np.ptp(np.sqrt(np.asarray(res.fun)[ok]))) / tyre,
            "bounds": bounds, "seed": seed}
