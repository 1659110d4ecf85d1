"""Alternative readings of the paper: what might explain the claims the stated parameters miss.

Each reading is labelled ``ALTERNATIVE READING`` and sits beside the
stated-parameter result, never in its place:

- ``best_fit_weights``: the (rho1, rho2) on a log grid whose C2-C6 come
  closest to the printed values, the distance counting each claim in units of
  its :attr:`~.data.Claim.fit_scale`;
- ``rho1_5e3``: the printed rho1 = 5.0e4 with its exponent one lower;
- ``iso_road``: the ISO 8608 road intensity instead of the paper's 2 pi Gr V.
"""

from __future__ import annotations

import numpy as np

from ...vehicle import road
from ...vehicle.models.model import load_model
from ...vehicle.measures.simulate import simulate_road
from ...vehicle.studies.sweep import sweep
from ...vehicle.designs.tuning import damping_from_ratio
from . import data as paper
from .compute import (
    DT, OMEGA, PER_UNIT_W, SEED, absorber_values, c2_c6, c7_ratios, figure_2, frequency_responses, peak_gains,
    peaks, quarter_car_values, reductions,
)
from .judge import c7_holds

__all__ = ["RHO_GRID", "FIT_CLAIMS", "fit_distance", "claims_under_weights", "alternatives"]

# Alternative-reading search over the weights of the stroke and the tyre deflection.
RHO_GRID = np.logspace(2, 6, 17)
# The claims the best-fit weights are fitted to.
FIT_CLAIMS = ("C2", "C3", "C4", "C5", "C6")


def fit_distance(values: dict):
    """sum over C2-C6 of ((computed - printed) / fit_scale)^2; arrays broadcast."""
    return sum(((values[k] - paper.claim(k).paper) / paper.claim(k).fit_scale) ** 2 for k in FIT_CLAIMS)


def claims_under_weights(p: dict, rho1: float, rho2: float, W: float, steps: int,
                         realisations: int) -> dict:
    """C2-C7, C9 and C10 for other weights (rho3 as stated)."""
    wp = {"rho1": rho1, "rho2": rho2, "rho3": 0.0}
    wa = {"rho1": rho1, "rho2": rho2, "rho3": paper.WEIGHTS_ACTIVE["rho3"]}
    xi_opt, J, _, designs = figure_2(p, wp, wa)
    conv, act = designs["conventional"], designs["active_absorber"]
    three = {k: designs[k] for k in ("conventional", "passive_absorber", "active_absorber")}
    c7 = c7_ratios(peak_gains(frequency_responses(three, OMEGA)))
    ra, rc = act.rms(W), conv.rms(W)
    sim = simulate_road(act, W, DT, steps, realisations=realisations,
                        outputs=("absorber_stroke", "actuator_force", "actuator_velocity"), rng=SEED)
    stroke_max, power_max, _ = peaks(sim)
    return {
        "rho1": rho1, "rho2": rho2, "rho3": wa["rho3"],
        **c2_c6(xi_opt, J),
        "C7": "holds" if c7_holds(c7) else "fails", "C7_ratios": c7,
        "C9": reductions(ra, rc),
        "C10": {"absorber_stroke": float(np.median(stroke_max)), "power": float(np.median(power_max))},
    }


def _weights_grid(p: dict) -> dict:
    """C2-C6 at every (rho1, rho2) of RHO_GRID x RHO_GRID, on every other point of the xi grid.

    A passive design does not depend on the weights, so its J on the grid is
    sum_o w_o(rho1, rho2) rms_o^2 of one sweep over xi (eq. 12); the LQR
    designs are swept over the whole grid.
    """
    xi = paper.XI_GRID[::2]
    c = damping_from_ratio(xi, p["ms"], p["k"])[:, None, None]
    r1, r2 = RHO_GRID[None, :, None], RHO_GRID[None, None, :]
    rho3 = paper.WEIGHTS_ACTIVE["rho3"]
    passive = sweep("absorber", control="passive", W=PER_UNIT_W, **absorber_values(p, c[:, 0, 0]), rho1=1.0, rho2=1.0,
                    rho3=0.0)
    model = load_model("absorber")
    w = model.output_weights(rho1=r1, rho2=r2, rho3=0.0)  # (1, 17, 17, p)
    Jp = sum(w[..., i] * passive.rms[o][:, None, None] ** 2 for i, o in enumerate(model.outputs))
    Ja = sweep("absorber", control="lqr", W=PER_UNIT_W, **absorber_values(p, c), rho1=r1, rho2=r2, rho3=rho3).J
    Jc = sweep("conventional", control="passive", W=PER_UNIT_W, **quarter_car_values(p, p["copt"]),
               rho1=RHO_GRID[:, None],
               rho2=RHO_GRID[None, :]).J
    Jpm, Jam = Jp.min(0), Ja.min(0)
    return {"C2": xi[Jp.argmin(0)], "C3": xi[Ja.argmin(0)], "C4": 100 * (1 - Jam / Jc),
            "C5": 100 * (1 - Jam / Jpm), "C6": 100 * (1 - Jpm / Jc)}


def alternatives(r, claims: dict) -> dict:
    """The labelled readings of a :class:`~.compute.Computation` ``r`` whose claims are ``claims``."""
    p, W, steps, n = r.parameters, r.W, r.steps, r.realisations
    out = {}
    # 1. Which (rho1, rho2) reproduce Figure 2 and Section 4.1 (C2-C6)?
    score = fit_distance(_weights_grid(p))
    i, j = np.unravel_index(int(np.argmin(score)), score.shape)
    out["best_fit_weights"] = {
        "label": "ALTERNATIVE READING: the (rho1, rho2) on a log grid 1e2-1e6 (rho3 = 1e-5) whose C2-C6 "
                 "come closest to the printed values",
        "score_at_stated_weights": float(fit_distance({k: claims[k]["computed"] for k in FIT_CLAIMS})),
        "score": float(score[i, j]),
        **claims_under_weights(p, float(RHO_GRID[i]), float(RHO_GRID[j]), W, steps, n),
    }
    # 2. The stated weights with rho1's exponent one lower: 5.0e3 instead of 5.0e4.
    out["rho1_5e3"] = {
        "label": "ALTERNATIVE READING: rho1 = 5.0e3 (the printed 5.0e4 with its exponent one lower), "
                 "rho2 and rho3 as stated",
        **claims_under_weights(p, 5.0e3, paper.WEIGHTS_ACTIVE["rho2"], W, steps, n),
    }
    # 3. The ISO 8608 intensity of class C instead of the paper's W = 2 pi Gr V (C10 scales with W).
    W_iso = float(road.iso_intensity(paper.ROAD["road_class"], paper.ROAD["V"]))
    ratio = W_iso / W
    out["iso_road"] = {
        "label": "ALTERNATIVE READING: the ISO 8608 class C intensity W = 2 pi^2 n0^2 Gd(n0) V "
                 f"= {W_iso:.4g} m^2/s ({ratio:.3f} x the paper's)",
        "W": W_iso,
        "C10": {"absorber_stroke": claims["C10"]["computed"]["absorber_stroke"] * float(np.sqrt(ratio)),
                "power": claims["C10"]["computed"]["power"] * ratio},
        "note": "stroke scales with sqrt(W), power with W; C2-C9 do not depend on W",
    }
    return out
