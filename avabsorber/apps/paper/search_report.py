"""The search of the readings as a report: ``readings.json``, ``readings.md`` and the claim table.

The shipped ``readings.json`` (written by ``avabsorber readings``) is what
the reproduction reads: :func:`cached_readings` loads it, :func:`table`
renders rows of readings x claims C1-C13 (each cell the computed value and
its status), and :func:`quantitative_reasons` derives, from the rows and the
bound of C9, why each claim that no reading reproduces is out of reach.
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path

from ..strict_json import dumps, plain
from . import data as paper

__all__ = ["CACHE", "cached_readings", "write_readings", "table", "quantitative_reasons", "cell",
           "ordered_rows", "readings_markdown"]

CACHE = "readings.json"  # in the package avabsorber.apps.paper


def cached_readings() -> dict:
    """The search result shipped with the package (``avabsorber readings`` made it)."""
    text = resources.files("avabsorber.apps.paper").joinpath(CACHE).read_text(encoding="utf-8")
    return _indexed(json.loads(text))


def _indexed(data: dict) -> dict:
    data["rows_by_name"] = {r["name"]: r for r in data["rows"]}
    return data


def _value(value) -> str:
    if isinstance(value, dict):
        short = {"sprung_acceleration": "acc", "tyre_deflection": "tyre", "absorber_stroke": "x5", "power": "P"}
        return ", ".join(f"{short[k]} {v:.3g}" for k, v in value.items() if k in short)
    if isinstance(value, float):
        return f"{value:.3g}"
    return str(value)


def cell(claim: dict, key: str) -> str:
    """One cell: the computed value (numeric claims) and a mark of its status."""
    mark = "✓" if claim["status"] in ("reproduced", "holds") else "✗"
    if paper.claim(key).paper is None:
        return f"{mark} {claim['status']}"
    return f"{mark} {_value(claim['computed'])}"


def ordered_rows(data: dict, stated: dict | None = None, best: dict | None = None, fits: int = 8) -> list:
    """The stated reading first, the best next, the named readings, then the best fitted readings."""
    if isinstance(fits, bool) or not isinstance(fits, int) or fits < 0:
        raise ValueError(f"fits must be a nonnegative integer (fitted rows shown); got {fits!r}")
    rows = data["rows_by_name"]
    head = [stated or rows["stated"], best or rows[data["best"]]]
    if head[1]["name"] == head[0]["name"]:  # the stated reading is itself the best
        head = head[:1]
    shown = {r["name"] for r in head}
    named = [r for r in data["rows"] if r["kind"] == "named" and r["name"] not in shown]
    fitted = sorted((r for r in data["rows"] if r["kind"] == "fit" and r["name"] not in shown),
                    key=lambda r: (bool(r["contradicts"]), -r["passes"], r["distance"]))[:fits]
    return head + named + fitted


def table(rows: list) -> list:
    """Markdown lines: readings x claims C1-C13."""
    keys = list(paper.CLAIMS)
    out = ["| reading | admissible | holds | " + " | ".join(keys) + " |", "|---|---|---|" + "---|" * len(keys)]
    for r in rows:
        why = r["contradicts"] + r.get("artefacts", [])
        admissible = "yes" if not why else "no: " + "; ".join(c.split(":")[0] for c in why)
        cells = " | ".join(cell(r["claims"][k], k) for k in keys)
        name = r["name"] if r["kind"] != "fit" else f"fit: {r['describe']}"
        out.append(f"| {name} | {admissible} | {r['passes']} | {cells} |")
    return out


def _c10_ratio(rows: list) -> dict:
    """P_peak / x5_peak^2 [W/m^2], free of the road intensity (x5 scales as sqrt(W), P as W)."""
    c = paper.claim("C10")
    printed = c.paper["power"] / c.paper["absorber_stroke"] ** 2
    lo = (c.paper["power"] - c.tolerance["power"]) / (c.paper["absorber_stroke"] + c.tolerance["absorber_stroke"]) ** 2
    hi = (c.paper["power"] + c.tolerance["power"]) / (c.paper["absorber_stroke"] - c.tolerance["absorber_stroke"]) ** 2
    ratios = {r["name"]: r["claims"]["C10"]["computed"]["power"] / r["claims"]["C10"]["computed"]["absorber_stroke"] ** 2
              for r in rows}
    inside = sorted(n for n, v in ratios.items() if lo <= v <= hi)
    return {"printed": printed, "range": [lo, hi], "smallest": min(ratios.values()), "largest": max(ratios.values()),
            "readings_inside": inside}


def quantitative_reasons(data: dict) -> dict:
    """For every claim no evaluated reading reproduces: the number that says why."""
    rows = data["rows"]
    never = [k for k in paper.CLAIMS if not any(r["claims"][k]["status"] in ("reproduced", "holds") for r in rows)]
    out = {"never_reproduced": never}
    b = data["c9_bound"]
    c9 = paper.claim("C9")
    out["C9"] = (f"no active absorber of the paper's mass cuts the tyre deflection by more than "
                 f"{b['tyre_reduction']:.1f} % while it cuts the sprung-mass acceleration by {b['acceleration_reduction']:g} % "
                 f"(stationary, white road velocity; constrained optimisation over kd, cd, c, rho1-rho3 from "
                 f"{b['starts']} starts, {b['converged_feasible_starts']} converged and feasible); the paper "
                 f"prints {c9.paper['tyre_deflection']:g} %")
    t = data.get("c9_bound_travel")
    if t and "error" in t:
        out["C9_travel"] = f"within the paper's own 8 cm of absorber travel the optimiser failed: {t['error']}"
    elif t:
        out["C9_travel"] = (f"within the paper's own 8 cm of absorber travel (3 sigma on its road) the largest is "
                            f"{t['tyre_reduction']:.2f} % ({t['converged_feasible_starts']} of {t['starts']} starts "
                            "converged and feasible); without a travel limit the supremum above is reached only as "
                            "kd and rho3 -> 0, the absorber a free reaction mass of unbounded travel")
    ratio = _c10_ratio(rows)
    out["C10_ratio"] = ratio
    out["C10"] = (f"peak power over squared peak stroke, which no intensity convention changes: printed "
                  f"{ratio['printed']:.0f} W/m^2 (within the tolerances {ratio['range'][0]:.0f}-{ratio['range'][1]:.0f}); "
                  f"the evaluated readings give {ratio['smallest']:.0f}-{ratio['largest']:.0f} W/m^2, "
                  + (f"inside the range only for {', '.join(ratio['readings_inside'])}"
                     if ratio["readings_inside"] else "never inside the range"))
    # Section 4.1's three percentages agree with each other; Section 5 restates one of them otherwise
    implied = 100 * (1 - (1 - paper.claim("C4").paper / 100) / (1 - paper.claim("C6").paper / 100))
    out["consistency"] = (f"C4 and C6 imply C5 = 100 (1 - 0.80 / 0.93) = {implied:.1f} % (printed about "
                          f"{paper.claim('C5').paper:g} %: consistent); Section 5 says the active absorber improves "
                          "'about 7% and 20% with respect to passive counterparts and conventional suspensions', "
                          "which contradicts Section 4.1's 15 % over the passive absorber (7 % is Section 4.1's "
                          "passive-over-conventional figure)")
    return out


def readings_markdown(data: dict, rows: list | None = None) -> list:
    """The search as markdown lines: the dimensions with their justifications, the table, the reasons."""
    out = ["## The paper's readings, searched systematically", "",
           f"{data['screen']['screened_readings']} readings screened (every tuning, absorber mass, conventional "
           f"damping and comparison of J on a grid of {len(data['grid']['rho1'])} x {len(data['grid']['rho2'])} x "
           f"{len(data['grid']['rho3'])} weights rho1, rho2, rho3), "
           f"{data['screen']['evaluated_readings']} evaluated in full on every claim "
           f"({data['grid']['realisations']} seeded roads; `avabsorber readings`, {data['seconds']:.0f} s). "
           "Each open point and how it is read:", ""]
    for dimension, options in paper.READING_OPTIONS.items():
        for o in options:
            flag = f" **Rejected**: contradicts {o.contradicts}." if o.contradicts else ""
            out.append(f"- `{dimension}={o.key}`: {o.label}. Why: {o.justification}.{flag}")
    out += ["", "Cells: ✓ reproduced / holds, ✗ differs / fails, under the tolerances of "
            "`avabsorber/apps/paper/data.py`. The stated reading comes first, the admissible reading under which "
            "most claims hold next.", ""]
    out += table(rows or ordered_rows(data)) + [""]
    reasons = quantitative_reasons(data)
    out += ["### Why the rest is out of reach", "",
            f"Claims no evaluated reading reproduces: {', '.join(reasons['never_reproduced']) or 'none'}.", ""]
    out += [f"- **C9**: {reasons['C9']}" + (f"; {reasons['C9_travel']}." if "C9_travel" in reasons else "."),
            f"- **C10**: {reasons['C10']}.",
            f"- **The paper's own statements**: {reasons['consistency']}.", ""]
    spacing = data.get("road_spacing")
    if spacing:
        out += ["The time domain read with one road sample per metre (`time_domain=per_metre`) hangs on that "
                "spacing, a numerical artefact, and is never the headline. How C9 and C10 of the stated designs move "
                f"with the spacing of the held road samples (medians over {data['grid']['realisations']} seeded "
                "250 m records):", "",
                "| road sample spacing [m] | C9 acc [%] | C9 tyre [%] | C10 stroke [m] | C10 power [W] |",
                "|---|---|---|---|---|"]
        for s, c9, c10 in zip(spacing["spacing_m"], spacing["C9"], spacing["C10"]):
            out.append(f"| {s:g} | {c9['sprung_acceleration']:.1f} | {c9['tyre_deflection']:.1f} | "
                       f"{c10['absorber_stroke']:.3f} | {c10['power']:.0f} |")
        out.append("")
    return out


def write_readings(result: dict, out: Path) -> dict:
    """Write ``readings.json`` and ``readings.md`` of a :func:`.search.search` result into ``out``."""
    data = plain(result)
    out = Path(out)
    (out / "readings.json").write_text(dumps(data), encoding="utf-8")
    data = _indexed(data)
    lines = ["# Reina and Delle Rose (2016): the search of its readings", ""] + readings_markdown(data)
    (out / "readings.md").write_text("\n".join(lines), encoding="utf-8")
    return data
