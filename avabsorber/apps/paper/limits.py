"""Beyond the paper: can the reproduced absorbers be built?  Travel and force limits, semi-active control.

The paper designs the active absorber as a linear loop with unlimited stroke
and force, and states (C10) that its absorber needs about 8 cm of stroke.
This module takes its reference car (:mod:`.data`, the designs of
:func:`.compute.figure_2`) and measures, for

- ``passive_absorber``: Den Hartog's absorber at the passive xi_opt;
- ``active_unlimited``: the LQR active absorber of the paper's weights, with
  no absorber stops and no actuator limit (the car's own bump and rebound
  stops and the unilateral tyre stay: they are the car's);
- ``active_limited``: the same design behind the paper's own 8 cm stroke
  (the layout's absorber stops at ``gap_stroke`` = 8 cm) and the layout's
  actuator (force limit ``u_max``, first-order lag ``tau_u``);
- ``budget_limited``: the LQR weights chosen so that the linear 3 sigma
  absorber travel is at most 8 cm (:func:`~avabsorber.vehicle.studies.budget.budget_design`),
  behind the same stops and actuator;
- ``clipped_optimal`` and ``skyhook``: a semi-active absorber damper, its
  damping within the layout's range [``cd_min``, ``cd_max``] (the LQR force
  clipped to what the damper can give; Karnopp's sky damper on the body with
  gain ``cd_max``, on the passive absorber),

(a) on the paper's road (class C at 25 m/s): the linear measures of the
design model exactly by the H2 route (J of eq. 12 with the paper's
active-absorber weights per unit road intensity, the ISO 2631-1 a_w, the 3
sigma absorber travel and the r.m.s. force: the semi-active designs by their
ideal two-sided linear law), and the nonlinear run
(:func:`~avabsorber.vehicle.measures.nonlinear_simulation.simulate_nonlinear`)
on one seeded ISO 8608 realisation; (b) over a sharp-edged pothole at the
same speed (the nonlinear run).  A run reads a_w and VDV, the least tyre
load, lift-off time and count, the peak absorber travel and absorber-stop
contacts, the peak control force and the time at its limit, the peak and
mean power.  Both roads share one time grid, so each control is one batched
call over both roads (the two limited LQR designs one call of two designs).

None of it is a claim of the paper: the report keeps it in its own
section, apart from C1-C13.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...vehicle.designs.design import design
from ...vehicle.measures.iso2631 import weighted_rms
from ...vehicle.measures.nonlinear_simulation import simulate_nonlinear
from ...vehicle.roads.profiles import iso8608_profile, pothole
from ...vehicle.studies.budget import budget_design
from . import data as paper
from .compute import SEED

__all__ = ["LABEL", "DESIGNS", "ROADS", "STROKE", "SIGMA", "POTHOLE", "DT", "DURATION", "RTOL", "ATOL",
           "SEMI_ACTIVE", "LimitsStudy", "limits_and_semi_active", "paper_J", "damper_power"]

LABEL = ("BEYOND THE PAPER (not one of its claims C1-C13): the absorbers under the paper's own 8 cm stroke and the "
         "layout's actuator limits, and a semi-active absorber damper, beside the passive and the unlimited active "
         "absorber, on the paper's road and over a pothole")
DESIGNS = ("passive_absorber", "active_unlimited", "active_limited", "budget_limited", "clipped_optimal", "skyhook")
ROADS = ("iso_class_C", "pothole")
STROKE = 0.08  # m: the absorber stroke of the paper's C10, the absorber stops' gap and the budget's peak
SIGMA = 3.0  # the budget's peak in r.m.s.
POTHOLE = {"depth": 0.05, "length": 1.0, "start": 0.1}  # m, m, s: sharp edges, at the paper's speed
# The nonlinear runs' grid and tolerances, chosen cheap (the reproduction runs in the tests; the integrator's
# steps end at the samples): a 1 s record (25 m of road; the pothole at 0.1 s, its transient mostly over by the end),
# samples at 250 Hz (ten a wheel-hop period, the ISO band resolved at 25 m/s), tolerances below the digits
# reported.  Over so short a record the run's a_w is a short-time value, not the stationary one.
DT, DURATION = 4e-3, 1.0
RTOL, ATOL = 1e-5, 1e-9
UNLIMITED_ELEMENTS = ("bump_stop", "rebound_stop", "kp")  # the car's stops and its tyre, no absorber stops
SEMI_ACTIVE = ("clipped_optimal", "skyhook")
UNITS = {"J": "per unit W (s^-3)", "aw": "m/s^2", "three_sigma_absorber_travel": "m", "rms_force": "N",
         "vdv": "m/s^1.75", "min_tyre_load": "N", "lift_off_time": "s", "lift_offs": "1", "max_absorber_travel": "m",
         "absorber_stop_contacts": "1", "peak_absorber_stop_force": "N", "peak_force": "N", "time_at_limit": "s",
         "peak_power": "W", "mean_power": "W", "max_damper_power": "W"}


@dataclass
class LimitsStudy:
    """The section: ``summary`` (JSON-ready), the loops, the roads and the nonlinear runs behind it.

    ``loops`` maps a call to its loop (``limited``: the two limited LQR designs, shape (2,));
    ``runs`` maps a design of :data:`DESIGNS` to ``(run, index)``: the NonlinearRun of its batched
    call and the index of the design in it (``run.output(name)[index]`` is (roads, T), roads in
    :data:`ROADS` order).
    """

    summary: dict
    loops: dict
    roads: tuple
    runs: dict = field(default_factory=dict)
    budget: object = None

    def history(self, name: str, what: str) -> np.ndarray:
        """(roads, T): an output of design ``name``, or ``"force"``/``"actuator_velocity"``/``"tyre_load"``."""
        run, i = self.runs[name]
        if what == "tyre_load":
            return run.element_force[i][..., run.elements.index("kp")]
        if what in ("force", "actuator_velocity"):
            return getattr(run, what)[i][..., 0]
        return run.output(what)[i]


def paper_J(loop, weights: dict) -> np.ndarray:
    """J of eq. (12) with the paper's ``weights`` on any absorber loop, per unit W: sum_i w_i rms_i^2."""
    w = np.asarray(loop.model.output_weights(**weights), dtype=float)
    r = loop.rms(W=1.0)
    return sum(w[..., i] * r[o] ** 2 for i, o in enumerate(loop.model.outputs))


def _roads() -> tuple:
    V = paper.ROAD["V"]
    iso = iso8608_profile(paper.ROAD["road_class"], V, DT, DURATION, rng=SEED)
    hole = pothole(POTHOLE["depth"], POTHOLE["length"], V, DT, DURATION, start=POTHOLE["start"])
    return iso, hole


def _loops(designs: dict, wp: dict, wa: dict, W: float, defaults: dict) -> tuple:
    """The designs (the two limited LQR designs batched, shape (2,)) and the budget design."""
    passive, active = designs["passive_absorber"], designs["active_absorber"]
    pa, aa = dict(passive.params), dict(active.params)
    budget = budget_design("absorber", {"absorber_stroke": STROKE}, sigma=SIGMA, W=W, **(aa | wa))
    both = {w: np.array([wa[w], budget.weights[w]]) for w in wa}
    loops = {
        "passive_absorber": passive,
        "active_unlimited": active,
        "limited": design("absorber", "lqr", **(aa | both)),
        "clipped_optimal": design("absorber", "clipped_optimal", **(aa | wa)),
        "skyhook": design("absorber", "skyhook", c_sky=float(defaults["cd_max"]), **(pa | wa)),
    }
    return loops, budget


def _linear(loop, wa: dict, W: float) -> dict:
    r = loop.rms(W=W)
    return {"J": paper_J(loop, wa), "aw": weighted_rms(loop, W, "sprung_acceleration", "Wk"),
            "three_sigma_absorber_travel": SIGMA * r["absorber_stroke"], "rms_force": r["actuator_force"]}


def _run_measures(run, i, cd: float | None) -> dict:
    """The section's measures of member i of a run, per road: {measure: (roads,) array}."""
    m = {k: np.asarray(v)[i] for k, v in run.measures().items()}
    none = np.zeros(len(ROADS))  # a measure of an element or limit the run did not have
    force = run.force[i][..., 0]
    out = {
        "aw": m["aw_sprung_acceleration"], "vdv": m["vdv_sprung_acceleration"],
        "min_tyre_load": m["min_load_kp"], "lift_off_time": m["lift_off_time_kp"], "lift_offs": m["lift_offs_kp"],
        "max_absorber_travel": m["max_absorber_stroke"],
        "absorber_stop_contacts": m.get("stop_contacts_d_stroke_bump", none) + m.get("stop_contacts_d_stroke_rebound", none),
        "peak_absorber_stop_force": np.maximum(m.get("peak_stop_force_d_stroke_bump", none),
                                               m.get("peak_stop_force_d_stroke_rebound", none)),
        "peak_force": np.abs(force).max(axis=-1),
        "time_at_limit": m.get("time_at_limit_u", none),
        "peak_power": m["peak_power_u"], "mean_power": m["mean_power_u"],
    }
    if cd is not None:  # the damper's own power, (-c_nom v + u) v: never positive for a dissipative damper
        out["max_damper_power"] = damper_power(run, i, cd).max(axis=-1)
    return out


def damper_power(run, i, cd: float) -> np.ndarray:
    """(roads, T): a semi-active absorber damper's total power (-cd v + u) v [W] at the samples of member i."""
    v = run.actuator_velocity[i][..., 0]
    return (-cd * v + run.force[i][..., 0]) * v


def limits_and_semi_active(designs: dict, W: float, *, weights: dict) -> LimitsStudy:
    """The section (module docstring) for the reproduction's ``designs`` on the paper's road intensity W.

    Parameters
    ----------
    designs : dict
        name -> ClosedLoop of the reproduction: ``passive_absorber`` and ``active_absorber`` are used.
    W : float
        Two-sided road-velocity intensity [m^2/s] of class C at 25 m/s.
    weights : dict
        ``{"passive": ..., "active": ...}``, the paper's weights.

    Returns
    -------
    LimitsStudy
    """
    from ...vehicle.models.model import load_model

    wp, wa = dict(weights["passive"]), dict(weights["active"])
    defaults = dict(load_model("absorber").nonlinear.defaults)
    loops, budget = _loops(designs, wp, wa, W, defaults)
    roads = _roads()
    calls = {  # one batched call per control: (loop, keyword arguments, {design: index})
        "passive_absorber": (loops["passive_absorber"], {}, {"passive_absorber": ()}),
        "active_unlimited": (loops["active_unlimited"], {"elements": UNLIMITED_ELEMENTS, "limits": False},
                             {"active_unlimited": ()}),
        "limited": (loops["limited"], {}, {"active_limited": (0,), "budget_limited": (1,)}),
        "clipped_optimal": (loops["clipped_optimal"], {}, {"clipped_optimal": ()}),
        "skyhook": (loops["skyhook"], {}, {"skyhook": ()}),
    }
    runs, out = {}, {}
    for loop, kwargs, members in calls.values():
        run = simulate_nonlinear(loop, list(roads), rtol=RTOL, atol=ATOL, **kwargs)
        linear = _linear(loop, wa, W)
        for name, index in members.items():
            runs[name] = (run, index)
            cd = float(loop.params["cd"]) if name in SEMI_ACTIVE else None
            measured = _run_measures(run, index, cd)
            out[name] = {
                "paper_road_linear": {k: float(np.asarray(v)[index]) for k, v in linear.items()},
                **{road: {k: float(np.asarray(v)[j]) for k, v in measured.items()} for j, road in enumerate(ROADS)},
            }
    out = {name: out[name] for name in DESIGNS}
    summary = {
        "label": LABEL, "W": float(W), "V": float(paper.ROAD["V"]), "units": UNITS,
        "settings": {"stroke": STROKE, "sigma": SIGMA, "u_max": float(defaults["u_max"]),
                     "tau_u": float(defaults["tau_u"]), "cd_min": float(defaults["cd_min"]),
                     "cd_max": float(defaults["cd_max"]), "gap_stroke": float(defaults["gap_stroke"]),
                     "c_sky": float(defaults["cd_max"]), "pothole": dict(POTHOLE), "dt": DT, "duration": DURATION,
                     "iso_seed": SEED, "rtol": RTOL, "atol": ATOL},
        "budget": budget.to_dict(),
        "designs": out,
    }
    return LimitsStudy(summary=summary, loops=loops, roads=roads, runs=runs, budget=budget)
