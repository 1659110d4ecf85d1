"""The claim-by-claim report of a reproduction: ``report.json``, ``report.md``, a table.

``report.json`` has the form ``{"claims": {"C1": {"paper", "computed", "status",
"note"}, ...}, "parameters": {...}, "versions": {...}}`` plus the labelled
``alternatives``, the ``assumptions`` and, in a section of its own that is
no claim of the paper, ``beyond_the_paper`` (ISO 2631-1 a_w, tyre load; see
:mod:`.beyond`) and ``limits_and_semi_active`` (stroke and force limits,
semi-active absorbers, nonlinear runs; see :mod:`~avabsorber.apps.paper.limits`); numbers are plain floats in each claim's own units.  The
file is strict JSON (:mod:`avabsorber.apps.strict_json`): a non-finite number
is ``null``.
"""

from __future__ import annotations

import platform
from pathlib import Path

from ..strict_json import dumps, plain
from . import data as paper
from .search_report import ordered_rows, readings_markdown

__all__ = ["report_dict", "write_report", "summary_table"]


def _versions() -> dict:
    import numpy
    import scipy

    from ... import __version__

    out = {"avabsorber": __version__, "python": platform.python_version(), "numpy": numpy.__version__,
           "scipy": scipy.__version__}
    try:
        import matplotlib

        out["matplotlib"] = matplotlib.__version__
    except ImportError:  # figures are optional for the report itself
        pass
    return out


def report_dict(r) -> dict:
    """The JSON-ready report of a :class:`~.reproduce.Reproduction` (the form in the module docstring)."""
    claims = {}
    for claim in paper.CLAIMS.values():
        c = r.claims[claim.key]
        claims[claim.key] = {"claim": claim.statement, "where": claim.where, "unit": claim.unit,
                             "paper": c["paper"], "computed": c["computed"], "status": c["status"],
                             "note": c["note"]}
    parameters = dict(r.parameters)
    parameters.update({"weights_passive": r.weights["passive"], "weights_active": r.weights["active"],
                       "W": r.W, "road": dict(paper.ROAD), "xi_grid": [float(r.xi[0]), float(r.xi[-1]), int(r.xi.size)]})
    readings = {}
    if r.alternatives:
        a = r.alternatives
        readings = {"stated": a["stated"], "best": a["best"], "stated_passes": a["stated_passes"],
                    "best_passes": a["best_passes"], "realisations": a["realisations"],
                    "search": {k: v for k, v in a["search"].items() if k != "rows_by_name"}}
    return plain({"source": paper.CITATION, "claims": claims, "parameters": parameters,
                  "readings": readings, "assumptions": r.assumptions,
                  "beyond_the_paper": r.beyond_the_paper,
                  "limits_and_semi_active": r.limits.summary if r.limits is not None else {}, "timings_s": r.timings, "versions": _versions()})


def _fmt(value) -> str:
    if isinstance(value, dict):
        return "; ".join(f"{k} {_fmt(v)}" for k, v in value.items())
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


_SHORT = {"sprung_acceleration": "acc", "tyre_deflection": "tyre", "absorber_stroke": "stroke [m]",
          "power": "P [W]"}


def _brief(value) -> str:
    if isinstance(value, dict):
        return ", ".join(f"{_SHORT.get(k, k)} {_fmt(v)}" for k, v in value.items())
    return _fmt(value)


def summary_table(data: dict) -> str:
    """A fixed-width table of the claims for the terminal: the stated result, and the best reading beside it."""
    best = data.get("readings", {}).get("best")
    head = f"{'claim':5s}  {'status':10s}  {'paper':>24s}  {'stated parameters':>28s}"
    lines = [head + (f"  {'best reading':>26s}" if best else "")]
    for key, c in data["claims"].items():
        qualitative = isinstance(c["paper"], str)
        paper_value = "(qualitative)" if qualitative else _brief(c["paper"])
        computed = "fails" if qualitative and c["status"] == "fails" else "holds" if qualitative else _brief(c["computed"])
        line = f"{key:5s}  {c['status']:10s}  {paper_value:>24s}  {computed:>28s}"
        if best:
            b = best["claims"][key]
            mark = "✓" if b["status"] in ("reproduced", "holds") else "✗"
            line += f"  {mark + ' ' + (b['status'] if qualitative else _brief(b['computed'])):>26s}"
        lines.append(line)
    if best:
        lines += ["", f"best reading ({data['readings']['best_passes']} of {len(data['claims'])} hold, stated "
                      f"{data['readings']['stated_passes']}): {best['name']} ({best['describe']}); ✓ reproduced "
                      "or holds, ✗ differs or fails"]
    return "\n".join(lines)


def _markdown(data: dict, figures: list) -> str:
    out = ["# Reproduction of Reina and Delle Rose (2016)", "",
           f"Source: {data['source']}.", "",
           "Computed with the paper's stated parameters (Table 1, eq. 17, md = ms/20, the weights of "
           "Section 4.1, class C road at 25 m/s over 250 m) by `avabsorber reproduce`. "
           "Statuses: `reproduced` / `differs` for numbers (within the tolerance fixed in "
           "`avabsorber/apps/paper/data.py` before computing), `holds` / `fails` for qualitative claims.", "",
           "| claim | where | paper | computed | status |", "|---|---|---|---|---|"]
    for key, c in data["claims"].items():
        paper_value = c["claim"] if isinstance(c["paper"], str) else _fmt(c["paper"])
        out.append(f"| {key} | {c['where']} | {paper_value} | {_fmt(c['computed'])} | **{c['status']}** |")
    out += ["", "## Notes", ""]
    for key, c in data["claims"].items():
        out.append(f"- **{key}** ({c['claim']}): {c['note']}")
    out += [""]
    if data["readings"]:
        rd = data["readings"]
        search = dict(rd["search"], rows_by_name={r["name"]: r for r in rd["search"]["rows"]})
        out += readings_markdown(search, ordered_rows(search, stated=rd["stated"], best=rd["best"]))
        out += [f"The first two rows are computed in this run ({rd['realisations']} seeded roads behind C9's "
                "records and C10); the others come from the shipped search (`avabsorber/apps/paper/readings.json`, "
                f"`avabsorber readings`, {rd['search']['grid']['realisations']} roads).", ""]
    out += _beyond_markdown(data["beyond_the_paper"])
    out += _limits_markdown(data.get("limits_and_semi_active"))
    out += ["## Assumptions the paper leaves open", ""] + [f"- {a}" for a in data["assumptions"]]
    out += ["", "## Figures", ""] + [f"![{Path(p).stem}]({Path(p).name})" for p in figures]
    out += ["", "## Versions", "", "- " + ", ".join(f"{k} {v}" for k, v in data["versions"].items()), ""]
    return "\n".join(out)


_BEYOND_COLUMNS = (("a_w_Wk", "a_w (Wk) [m/s²]", "{:.3f}"),
                   ("rms_sprung_acceleration", "r.m.s. acceleration, unweighted [m/s²]", "{:.3f}"),
                   ("dynamic_tyre_load_ratio", "dynamic tyre load / static load", "{:.4f}"),
                   ("lift_off_probability", "P(lift-off)", "{:.3g}"))


def _beyond_markdown(beyond: dict) -> list:
    """The section beyond the paper, kept apart from the claims (empty if not computed)."""
    if not beyond:
        return []
    out = ["## Beyond the paper (not claims of the paper)", "", beyond["label"] +
           f" (W = {beyond['W']:.4g} m²/s). a_w is exact (H2 of the closed loop with the ISO 2631-1 Wk filter "
           "in series with the sprung-mass acceleration); the tyre load ratio is r.m.s. dynamic load over static "
           "load; P(lift-off) = erfc(1/(√2 r))/2 for the Gaussian stationary response.", "",
           "| design | " + " | ".join(h for _, h, _ in _BEYOND_COLUMNS) + " |",
           "|---|" + "---|" * len(_BEYOND_COLUMNS)]
    for name, m in beyond["designs"].items():
        cells = ["-" if m[k] is None else f.format(m[k]) for k, _, f in _BEYOND_COLUMNS]
        out.append(f"| {name.replace('_', ' ')} | " + " | ".join(cells) + " |")
    return out + [""] + _h2_markdown(beyond.get("h2_optimal_absorber"))


def _h2_markdown(h2: dict | None) -> list:
    """Den Hartog's passive absorber against the H2-optimal one (empty if not computed)."""
    if not h2:
        return []
    rows = [("Den Hartog (eq. 17) at the least-J xi", h2["den_hartog"]), ("H2-optimal (kd, cd, c)", h2["h2_optimal"])]
    out = ["### Den Hartog against H2-optimal (beyond the paper)", "", h2["label"] +
           f"; J per unit road intensity; the optimum is the best of {h2['starts']} projected-BFGS starts "
           f"({'converged' if h2['converged'] else 'NOT converged'}).", "",
           "| absorber | kd [N/m] | cd [N s/m] | c [N s/m] | xi | tuning ratio | absorber damping ratio | J |",
           "|---|---|---|---|---|---|---|---|"]
    for name, d in rows:
        out.append(f"| {name} | {d['kd']:.5g} | {d['cd']:.5g} | {d['c']:.5g} | {d['xi']:.4f} | "
                   f"{d['tuning_ratio']:.4f} | {d['absorber_damping_ratio']:.4f} | {d['J']:.6g} |")
    return out + ["", f"J improvement of the H2-optimal absorber over Den Hartog's: {h2['improvement_percent']:.3f} %.",
                  ""]


_LINEAR_COLUMNS = (("J", "J [per unit W]", "{:.5g}"), ("aw", "a_w (Wk) [m/s²]", "{:.3f}"),
                   ("three_sigma_absorber_travel", "3σ absorber travel [cm]", "{:.1f}", 100),
                   ("rms_force", "r.m.s. force [N]", "{:.0f}"))
_RUN_COLUMNS = (("aw", "a_w [m/s²]", "{:.3f}"), ("vdv", "VDV [m/s^1.75]", "{:.2f}"),
                ("min_tyre_load", "min tyre load [N]", "{:.0f}"), ("lift_off_time", "lift-off [ms]", "{:.1f}", 1e3),
                ("lift_offs", "lift-offs", "{:.0f}"), ("max_absorber_travel", "peak travel [cm]", "{:.1f}", 100),
                ("absorber_stop_contacts", "stop contacts", "{:.0f}"),
                ("peak_absorber_stop_force", "peak stop force [N]", "{:.0f}"),
                ("peak_force", "peak force [N]", "{:.0f}"), ("time_at_limit", "time at limit [ms]", "{:.1f}", 1e3),
                ("peak_power", "peak power [W]", "{:.1f}"), ("mean_power", "mean power [W]", "{:.2f}"))


def _table(designs: dict, key: str, columns: tuple) -> list:
    out = ["| design | " + " | ".join(c[1] for c in columns) + " |", "|---|" + "---|" * len(columns)]
    for name, d in designs.items():
        cells = []
        for c in columns:
            value = d[key].get(c[0])
            cells.append("-" if value is None else c[2].format(value * (c[3] if len(c) > 3 else 1)))
        out.append(f"| {name.replace('_', ' ')} | " + " | ".join(cells) + " |")
    return out + [""]


def _limits_markdown(limits: dict | None) -> list:
    """The stroke, force-limit and semi-active section, kept apart from the claims (empty if not computed)."""
    if not limits:
        return []
    s, b = limits["settings"], limits["budget"]
    out = ["## Stroke and force limits, semi-active absorbers (beyond the paper, not claims of the paper)", "",
           limits["label"] + ".", "",
           f"Designs: the passive and the LQR active absorber of the reproduction; the active absorber with no "
           f"absorber stops and no actuator limit (*unlimited*), behind absorber stops at {100 * s['gap_stroke']:g} cm "
           f"and an actuator of force limit {s['u_max']:g} N with a {1e3 * s['tau_u']:g} ms lag (*limited*); the LQR "
           f"weights chosen so that {s['sigma']:g}σ absorber travel ≤ {100 * s['stroke']:g} cm on the paper's road "
           f"(*budget*: rho1 {b['weights']['rho1']:.4g}, rho2 {b['weights']['rho2']:.4g}, rho3 "
           f"{b['weights']['rho3']:.4g}; J +{b['J_cost_percent']:.2f} %, a_w +{b['aw_cost_percent']:.2f} % over the "
           f"paper's LQR; {b['message']}), limited likewise; a semi-active absorber damper with damping in "
           f"[{s['cd_min']:g}, {s['cd_max']:g}] N s/m, the LQR force clipped to it (*clipped optimal*) and Karnopp's "
           f"sky damper of gain {s['c_sky']:g} N s/m on the passive absorber (*skyhook*). Every design keeps the "
           "car's bump and rebound stops and the unilateral tyre.", "",
           f"### On the paper's road, linear design model (exact, H2; class C, {limits['V']:g} m/s)", "",
           "J of eq. (12) with the paper's active-absorber weights per unit road intensity; the semi-active "
           "designs by their ideal two-sided linear law (clipped optimal is then the LQR).", ""]
    out += _table(limits["designs"], "paper_road_linear", _LINEAR_COLUMNS)
    for road, title in (("iso_class_C", f"Nonlinear run on an ISO 8608 class C realisation (seed {s['iso_seed']})"),
                        ("pothole", f"Nonlinear run over a pothole ({100 * s['pothole']['depth']:g} cm deep, "
                                    f"{s['pothole']['length']:g} m long, sharp edges)")):
        out += [f"### {title}", "",
                f"{s['duration']:g} s at {limits['V']:g} m/s sampled every {1e3 * s['dt']:g} ms (a_w of so short a "
                "record is a short-time value); force and power are the actuator's u and u v (of a semi-active "
                "damper: its controllable part beside cd); time at limit is the time the controller's command "
                "lay beyond the force limit (saturated; behind the lag the applied force may stay below it) or, "
                "for a semi-active damper, outside what the damper can give (clipped).", ""]
        out += _table(limits["designs"], road, _RUN_COLUMNS)
    semi = {n: d["iso_class_C"]["max_damper_power"] for n, d in limits["designs"].items()
            if "max_damper_power" in d["iso_class_C"]}
    if semi:
        out += ["Largest power of the semi-active damper (-cd v + u) v over both runs [W], never positive for a "
                "dissipative damper: " + ", ".join(
                    f"{n.replace('_', ' ')} {max(v, limits['designs'][n]['pothole']['max_damper_power']):.3g}"
                    for n, v in semi.items()) + ".", ""]
    return out


def write_report(r, out: Path, figures: list) -> dict:
    """Write ``report.json`` and ``report.md`` into ``out``; returns the report dict."""
    data = report_dict(r)
    out = Path(out)
    (out / "report.json").write_text(dumps(data), encoding="utf-8")
    (out / "report.md").write_text(_markdown(data, figures), encoding="utf-8")
    return data
