"""Beyond the paper: ISO 2631-1 comfort and road holding of the reproduced designs.

The paper judges comfort by the unweighted r.m.s. of the sprung-mass
acceleration.  A ride engineer judges it by the ISO 2631-1 frequency-weighted
r.m.s. a_w (weighting Wk, vertical whole-body vibration) and checks road
holding by the dynamic tyre load.  This module measures both for the
conventional car, the passive and the active absorber of the reproduction, on
the paper's road (W = 2 pi Gr V, class C, 25 m/s).  None of it is a claim of
the paper: the report keeps it in its own section, apart from C1-C13.

- a_w: exactly, by the H2 route on the closed loop with the Wk filter in
  series with the sprung-mass acceleration (:func:`~avabsorber.vehicle.iso2631.weighted_rms`):
  a_w^2 = c_w X c_w^T, A_a X + X A_a^T + B_a W B_a^T = 0;
- dynamic tyre load ratio r = kp rms(x3) / F_static = rms(x3) / |x3,static|
  with x3,static = -(ms + mn + md) g / kp (:func:`~avabsorber.vehicle.limits.tyre_load`);
- lift-off probability, the Gaussian fraction of time with negative tyre
  load, P = erfc(1 / (sqrt2 r)) / 2;
- Den Hartog against H2-optimal (:func:`h2_optimal_absorber`): the paper
  tunes the absorber by Den Hartog's equal peaks (eq. 17), an optimum for a
  harmonic force on an undamped primary, then scans xi.  Under the random
  road the J-optimal passive absorber is another one: (kd, cd, c) minimising
  J of eq. (12) together (:func:`~avabsorber.vehicle.optimisation.optimise`,
  exact gradients), beside Den Hartog's kd, cd at the paper's xi_opt, with
  the improvement in J.
"""

from __future__ import annotations

import numpy as np

from ...vehicle.measures.iso2631 import weighted_rms
from ...vehicle.measures.limits import tyre_load
from ...vehicle.studies.optimisation import optimise
from ...vehicle.designs.tuning import damping_from_ratio, damping_ratio

__all__ = ["DESIGNS", "WEIGHTING", "LABEL", "H2_LABEL", "H2_STARTS", "beyond_the_paper", "h2_optimal_absorber"]

# The designs measured (names of Reproduction.designs) and the weighting used.
DESIGNS = ("conventional", "passive_absorber", "active_absorber")
WEIGHTING = "Wk"
LABEL = ("BEYOND THE PAPER (not one of its claims C1-C13): ISO 2631-1 Wk-weighted r.m.s. acceleration a_w, "
         "dynamic tyre load ratio and Gaussian lift-off probability, on the paper's road")


H2_LABEL = ("BEYOND THE PAPER (not one of its claims C1-C13): the passive absorber with kd, cd and c chosen together "
            "to minimise J (eq. 12, per unit road intensity), against the paper's Den Hartog kd, cd (eq. 17) at its "
            "least-J xi")
H2_STARTS = 4  # Den Hartog's design at xi_opt and three seeded points within a decade of it


def _absorber_summary(p: dict, kd: float, cd: float, c: float, J: float) -> dict:
    """A design's parameters with the ratios an absorber designer reads: xi, the tuning ratio
    f = sqrt(kd/md) / sqrt(k/ms) and the absorber's damping ratio cd / (2 sqrt(kd md))."""
    return {"kd": float(kd), "cd": float(cd), "c": float(c), "xi": float(damping_ratio(c, p["ms"], p["k"])),
            "tuning_ratio": float(np.sqrt(kd / p["md"]) / np.sqrt(p["k"] / p["ms"])),
            "absorber_damping_ratio": float(cd / (2 * np.sqrt(kd * p["md"]))), "J": float(J)}


def h2_optimal_absorber(parameters: dict, weights: dict, xi_opt: float, W: float = 1.0) -> dict:
    """Den Hartog's passive absorber at ``xi_opt`` against the one whose (kd, cd, c) minimise J.

    Parameters
    ----------
    parameters : dict
        The reference parameters (:func:`.data.reference_parameters`: kd, cd of eq. 17).
    weights : dict
        rho1, rho2, rho3 of the passive absorber's J.
    xi_opt : float
        The least-J damping ratio of Den Hartog's absorber (C2).
    W : float
        Road intensity J is computed for (the claims use J per unit W).

    Returns
    -------
    dict
        ``{"label", "den_hartog", "h2_optimal", "improvement_percent", "converged", "starts"}``; each
        design ``{kd, cd, c, xi, tuning_ratio, absorber_damping_ratio, J}``.
    """
    p = parameters
    c = float(damping_from_ratio(xi_opt, p["ms"], p["k"]))
    values = {k: p[k] for k in ("ms", "mn", "md", "k", "kp", "kd", "cd")} | {"c": c}
    result = optimise("absorber", ["kd", "cd", "c"], None, "J", control="passive", starts=H2_STARTS, W=W,
                      **values, **weights)
    b, x = result.best, result.optimum
    return {
        "label": H2_LABEL,
        "den_hartog": _absorber_summary(p, p["kd"], p["cd"], c, result.fun0[0]),
        "h2_optimal": _absorber_summary(p, x["kd"], x["cd"], x["c"], result.fun[b]),
        "improvement_percent": float(100 * (1 - result.fun[b] / result.fun0[0])),
        "converged": bool(result.converged[b]),
        "starts": int(len(result.fun)),
    }


def _measures(closed_loop, W: float) -> dict:
    tyre = tyre_load(closed_loop, W)
    return {
        "a_w_Wk": float(weighted_rms(closed_loop, W, "sprung_acceleration", WEIGHTING)),
        "rms_sprung_acceleration": float(closed_loop.rms(W=W)["sprung_acceleration"]),
        "dynamic_tyre_load_ratio": float(tyre.ratio),
        "lift_off_probability": float(tyre.lift_off),
    }


def beyond_the_paper(designs: dict, W: float, *, parameters: dict | None = None, weights: dict | None = None,
                     xi_opt: float | None = None) -> dict:
    """The labelled section: ``{"label", "W", "units", "designs": {name: measures}}``, and with
    ``parameters``, ``weights`` (the passive absorber's) and ``xi_opt`` (C2) also
    ``"h2_optimal_absorber"`` (:func:`h2_optimal_absorber`, J per unit W).

    Parameters
    ----------
    designs : dict
        name -> ClosedLoop; :data:`DESIGNS` are measured.
    W : float
        Two-sided road-velocity intensity [m^2/s] (the paper's).
    """
    out = {
        "label": LABEL,
        "W": float(W),
        "units": {"a_w_Wk": "m/s^2", "rms_sprung_acceleration": "m/s^2", "dynamic_tyre_load_ratio": "1",
                  "lift_off_probability": "1 (fraction of time)"},
        "designs": {name: _measures(designs[name], W) for name in DESIGNS},
    }
    if parameters is not None:
        out["h2_optimal_absorber"] = h2_optimal_absorber(parameters, weights, xi_opt)
    return out
