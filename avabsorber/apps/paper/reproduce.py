"""Reproduce Section 4 of Reina and Delle Rose (2016) with its stated parameters.

:func:`reproduce` runs the three steps and gathers what the figures and the
report need into a :class:`Reproduction`:

1. :func:`.compute.compute`: the designs, responses, simulations and each
   claim's measures, with the paper's stated parameters (:mod:`.data`);
2. :func:`.judge.judge`: each claim C1-C13 with the computed value, a status
   and a note;
3. the readings of the paper (:mod:`.readings`, :mod:`.search`): the
   shipped result of the systematic search (``readings.json``, made by
   ``avabsorber readings``) and, computed afresh, the admissible reading under
   which most claims hold at once, beside the stated-parameter result, never
   in its place;
4. :func:`.beyond.beyond_the_paper`: what the paper does not report (ISO
   2631-1 weighted comfort a_w, dynamic tyre load, lift-off), in its own
   labelled section, never mixed with the claims;
5. :func:`.limits.limits_and_semi_active`: the absorbers behind the paper's
   own 8 cm stroke and a force limit, and semi-active absorbers (nonlinear
   runs on the paper's road and over a pothole), also labelled beyond the paper.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ...numerics._progress import _steps
from .beyond import beyond_the_paper
from .compute import DT, REALISATIONS, SEED, Computation, compute
from .judge import judge
from .limits import LimitsStudy, limits_and_semi_active
from .readings import Reading
from .search import passes, reading_row
from .search_report import cached_readings

__all__ = ["Reproduction", "reproduce"]


@dataclass
class Reproduction:
    """Everything the figures and the report need."""

    parameters: dict
    weights: dict
    W: float
    xi: np.ndarray
    sweeps: dict  # "passive"/"active" -> SweepResult over the xi grid
    xi_opt: dict
    J: dict
    designs: dict  # name -> ClosedLoop
    omega: np.ndarray
    responses: dict  # name -> {output: complex array (F,)}
    simulation: dict  # name -> Simulation (the seeded road realisations; the figures show the first)
    statistics: dict
    claims: dict
    alternatives: dict
    assumptions: list
    beyond_the_paper: dict = field(default_factory=dict)  # labelled, not claims (see .beyond)
    limits: LimitsStudy | None = None  # labelled, not claims (see .limits): stroke, force limits, semi-active
    timings: dict = field(default_factory=dict)


def _assumptions(r: Computation) -> list:
    return [
        "road velocity d = h' is white noise of two-sided intensity W = 2 pi Gr V "
        f"= {r.W:.4g} m^2/s (Table 2, class C, V = 25 m/s); J is reported per unit intensity",
        "the conventional suspension's J uses the same rho1, rho2 and c = copt",
        "frequency responses are per unit road velocity h' (the model's disturbance d, eqs. 5-7), "
        "so |H|^2 W integrates to the variances behind J and the r.m.s. values",
        f"time domain: zero initial state, zero-order-hold white noise, dt = {DT:g} s, "
        f"{r.steps} steps (250 m at 25 m/s); figures show realisation 0 of {r.realisations} seeded "
        f"realisations (seed {SEED}), shared by all designs",
        "standard active suspension (Figures 7-9): the reference quarter car (c = copt) with an actuator "
        "in parallel with k and c, LQR for the active absorber's cost and weights (eq. 12, "
        "rho3 = 1e-5); the paper leaves its passive damping open",
    ]


def _live_row(row: dict, claims: dict) -> dict:
    """A shipped row's reading judged in this run (its kind kept: named or fit)."""
    return reading_row(row["name"], Reading(**row["reading"]), claims, row["kind"])


def _readings(r: Computation, claims: dict, realisations: int) -> dict:
    """The shipped search, with the stated and the best reading's rows computed in this run."""
    data = cached_readings()
    best = data["rows_by_name"][data["best"]]
    best_claims = judge(compute(realisations=realisations, reading=Reading(**best["reading"])))
    return {"search": data, "stated": _live_row(data["rows_by_name"]["stated"], claims),
            "best": _live_row(best, best_claims), "best_passes": passes(best_claims),
            "stated_passes": passes(claims), "realisations": realisations}


def reproduce(progress=None, realisations: int = REALISATIONS, alternatives: bool = True,
              limits: bool = True) -> Reproduction:
    """Run Section 4 of the paper; ``progress(message)`` is told of each step.

    Parameters
    ----------
    progress : None, bool or callable(message)
        A progress bar of the steps on standard error: None (default) at a
        terminal or in a notebook once the run has taken a second, nothing
        otherwise; True or False force it on or off; a callable is called
        with a message before each step instead.
    realisations : int
        Seeded 250 m road realisations behind C9's spread and C10's medians
        (also in the alternative readings).  The default, 200, is what
        ``avabsorber reproduce`` reports; fewer give the same designs, responses
        and stationary values, and noisier C10 medians.
    alternatives : bool
        Also give the readings of the paper: the shipped search result and
        the best reading computed afresh (about 2 s).  Without them
        ``Reproduction.alternatives`` is empty; the claims are the same.
    limits : bool
        Also compute the stroke, force-limit and semi-active section
        (:mod:`~avabsorber.apps.paper.limits`, nonlinear simulations: about 10 s).  Without it
        ``Reproduction.limits`` is None and figure 10 is not drawn.
    """
    if not isinstance(alternatives, bool):
        raise TypeError(f"alternatives must be True or False; got {alternatives!r}")
    if not isinstance(limits, bool):
        raise TypeError(f"limits must be True or False; got {limits!r}")
    bar = _steps(progress, "reproduce")
    say = bar.step
    t0 = time.perf_counter()
    r = compute(progress=say, realisations=realisations)
    claims = judge(r)
    timings = dict(r.timings)
    readings = {}
    if alternatives:
        say("the readings of the paper: the best reading computed afresh beside the shipped search")
        t3 = time.perf_counter()
        readings = _readings(r, claims, realisations)
        timings["readings"] = time.perf_counter() - t3
    say("beyond the paper: ISO 2631-1 a_w, tyre load, the H2-optimal passive absorber")
    beyond = beyond_the_paper(r.designs, r.W, parameters=r.parameters, weights=r.weights["passive"],
                              xi_opt=r.xi_opt["passive"])
    study = None
    if limits:
        say("beyond the paper: the 8 cm stroke, the force limit and semi-active absorbers (nonlinear runs)")
        t4 = time.perf_counter()
        study = limits_and_semi_active(r.designs, r.W, weights=r.weights)
        timings["limits and semi-active"] = time.perf_counter() - t4
    timings["total"] = time.perf_counter() - t0
    bar.close()
    return Reproduction(
        parameters=r.parameters, weights=r.weights, W=r.W, xi=r.xi, sweeps=r.sweeps, xi_opt=r.xi_opt, J=r.J,
        designs=r.designs, omega=r.omega, responses=r.responses, simulation=r.simulation,
        statistics={"rms_on_the_road": r.rms_road, "peak_gain_per_unit_road_velocity": r.peak}, claims=claims,
        alternatives=readings, assumptions=_assumptions(r), beyond_the_paper=beyond, limits=study,
        timings=timings,
    )
