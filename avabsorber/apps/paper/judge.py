"""Each claim C1-C13 judged: the computed value beside the paper's, a status and a note.

Numeric claims are ``reproduced`` when every computed value lies within the
claim's tolerance of the printed one, else ``differs``; qualitative claims
``hold`` or ``fail`` by the thresholds of :mod:`.data`, each the reading of a
sentence of the paper.  Nothing here computes a model: the measures come
from :mod:`.compute`.
"""

from __future__ import annotations

import numpy as np

from ...vehicle.designs.tuning import damping_ratio
from . import data as paper

__all__ = ["status", "c7_holds", "c8_holds", "c11_holds", "c12_holds", "judge"]


def status(computed, key: str) -> str:
    """``reproduced`` when ``computed`` (a float or a dict like the claim's) is within tolerance.

    |computed - paper| <= tolerance, for every entry of a dict-valued claim.
    """
    c = paper.claim(key)
    if isinstance(c.paper, dict):
        ok = all(abs(computed[o] - c.paper[o]) <= c.tolerance[o] for o in c.paper)
    else:
        ok = abs(computed - c.paper) <= c.tolerance
    return "reproduced" if ok else "differs"


def c7_holds(ratios: dict) -> bool:
    """C7: every acceleration and tyre peak ratio < 1 ('outperforms'), the stroke ratio > 1."""
    c = paper.claim("C7")
    return all(v < c.threshold("outperforms") for k, v in ratios.items() if not k.startswith("stroke")) \
        and ratios["stroke_peak_ratio_to_conventional"] > c.threshold("somewhat_worse")


def c8_holds(c8: dict) -> bool:
    """C8: comfort xi < xi_opt < handling xi for both absorbers, and the passive front dominated."""
    share = paper.claim("C8").threshold("envelope_dominated_share")
    return all(c8[f"{n}_comfort_xi"] < c8[f"{n}_xi_opt"] < c8[f"{n}_handling_xi"] for n in ("passive", "active")) \
        and c8["passive_front_dominated_by_active"] >= share


def c11_holds(c11: dict) -> bool:
    """C11: ratios < 'much lower' at the body resonance, > 'no gain' at wheel hop, stroke > 'larger'."""
    c = paper.claim("C11")
    much_lower, no_gain = c.threshold("much_lower"), c.threshold("no_gain")
    return (c11["acceleration_ratio_at_body"] < much_lower and c11["tyre_ratio_at_body"] < much_lower
            and c11["acceleration_ratio_at_hop"] > no_gain and c11["tyre_ratio_at_hop"] > no_gain
            and c11["stroke_ratio_at_0_5_hz"] > c.threshold("larger"))


def c12_holds(c12: dict) -> bool:
    """C12: the peak force ratio above 'far above'."""
    return c12["peak_force_ratio"] > paper.claim("C12").threshold("far_above")


def _verdict(holds: bool) -> str:
    return "holds" if holds else "fails"


def _numeric(key: str, computed, note: str) -> dict:
    return dict(paper=paper.claim(key).paper, computed=computed, status=status(computed, key), note=note)


def _qualitative(key: str, computed, holds: bool, note: str) -> dict:
    return dict(paper=paper.claim(key).statement, computed=computed, status=_verdict(holds), note=note)


def _times(factor: float) -> str:
    return "twice" if factor == 2 else f"{factor:g} times"


def _spread(values) -> str:
    return f"5-95 %: {np.percentile(values, 5):.1f} to {np.percentile(values, 95):.1f} %"


def _figure_2_claims(r, m: dict) -> dict:
    p, J = r.parameters, r.J
    xi_conv = float(damping_ratio(p["copt"], p["ms"], p["k"]))
    step = r.xi[1] - r.xi[0]
    out = {
        "C2": _numeric("C2", m["C2"], f"minimum of J over xi in [{r.xi[0]:g}, {r.xi[-1]:g}] (grid step "
                                      f"{step:.3g}, refined); J = {J['passive_absorber']:.4g} per unit W"),
        "C3": _numeric("C3", m["C3"], f"LQR design at every xi; J = {J['active_absorber']:.4g} per unit W"),
    }
    for key, new, ref, what in (
            ("C4", "active_absorber", "conventional", f"active absorber vs conventional (c = copt, xi = {xi_conv:.3f})"),
            ("C5", "active_absorber", "passive_absorber", "active vs passive absorber, each at its xi_opt"),
            ("C6", "passive_absorber", "conventional", "passive absorber vs conventional")):
        out[key] = _numeric(key, m[key], f"{what}: J {J[new]:.4g} vs {J[ref]:.4g} per unit W")
    return out


def _c7_claim(r, m: dict) -> dict:
    rms = r.rms_road
    rms_note = ", ".join(
        f"{o} r.m.s. {rms['active_absorber'][o] / rms['conventional'][o]:.3f}x conventional"
        for o in ("sprung_acceleration", "tyre_deflection", "suspension_stroke"))
    f = r.omega / (2 * np.pi)
    return _qualitative("C7", m["C7"], c7_holds(m["C7"]),
                        f"peak gains over {f[0]:.1f}-{f[-1]:.0f} Hz (ratios < 1: the active absorber is lower); "
                        f"under white road velocity: {rms_note}")


def _time_domain_claims(r, m: dict) -> dict:
    d = r.details
    stroke, power = d["C10_stroke_max"], d["C10_power_max"]
    c9_note = "stationary std (covariance) reduction; over the seeded 250 m realisations: " + ", ".join(
        f"{o} median {np.median(v):.1f} % ({_spread(v)})" for o, v in d["C9_realisations"].items())
    c10_note = (f"median over {r.realisations} realisations of the 250 m maxima (5-95 %: stroke "
                f"{np.percentile(stroke, 5):.3f}-{np.percentile(stroke, 95):.3f} m, power "
                f"{np.percentile(power, 5):.0f}-{np.percentile(power, 95):.0f} W); stationary r.m.s. "
                f"stroke {r.rms_road['active_absorber']['absorber_stroke']:.3f} m, mean power "
                f"{d['C10_mean_power']:.2f} W")
    return {"C9": _numeric("C9", m["C9"], c9_note), "C10": _numeric("C10", m["C10"], c10_note)}


def _active_suspension_claims(m: dict) -> dict:
    t11, t12 = paper.claim("C11").thresholds, paper.claim("C12").thresholds
    return {
        "C11": _qualitative("C11", m["C11"], c11_holds(m["C11"]),
                            "gain ratios active suspension / active absorber at the conventional car's body "
                            f"resonance and wheel hop; 'much lower' read as < {t11['much_lower'].value:g}, "
                            f"'no gain' as > {t11['no_gain'].value:g}"),
        "C12": _qualitative("C12", m["C12"], c12_holds(m["C12"]),
                            f"'far above' read as a peak force gain more than {_times(t12['far_above'].value)} "
                            "the active absorber's"),
    }


def judge(r) -> dict:
    """The claims C1-C13 of a :class:`~.compute.Computation`: key -> {paper, computed, status, note}."""
    m, p = r.measures, r.parameters
    claims = {"C1": _numeric("C1", m["C1"], "sqrt(k ms / 2) sqrt((kp + 2 k) / kp) with Table 1's k, ms, kp")}
    claims.update(_figure_2_claims(r, m))
    claims["C7"] = _c7_claim(r, m)
    claims["C8"] = _qualitative("C8", m["C8"], c8_holds(m["C8"]),
                                "comfort optimum = xi of least r.m.s. acceleration, handling optimum = xi of least "
                                "r.m.s. tyre deflection; envelope: share of the passive Pareto front weakly "
                                "dominated by the active curve")
    claims.update(_time_domain_claims(r, m))
    claims.update(_active_suspension_claims(m))
    claims["C13"] = _numeric("C13", m["C13"], f"md / ms; of the quarter car's total mass (ms + mn) it is "
                                              f"{100 * p['md'] / (p['ms'] + p['mn']):.2f} %")
    return {key: claims[key] for key in paper.CLAIMS}
