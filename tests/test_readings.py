"""The readings of the paper: each row of the shipped search recomputed from the paper's equations with SciPy
directly (paper_oracle), the choice of the best reading, the live rows of the reproduction against the shipped
ones, and the bound of C9 against a second route (a grid and SciPy's SLSQP from its best points)."""

import numpy as np
import pytest
from scipy.optimize import minimize

from avabsorber.apps.paper import data as paper
from avabsorber.apps.paper.readings import Reading
from avabsorber.apps.paper.search import passes, score
from avabsorber.apps.paper.search_report import cached_readings, quantitative_reasons
from paper_oracle import absorber, absorber_plant, car, conventional, conventional_plant, design, gains, least, xi_opt

# The live rows come from the session's one reproduction (pytest-xdist --dist loadgroup).
pytestmark = pytest.mark.xdist_group("reproduction")

SPRUNG = dict(paper.reference_parameters())


@pytest.fixture(scope="module")
def search():
    return cached_readings()


def expected_status(key, computed):
    c = paper.claim(key)
    if isinstance(c.paper, dict):
        return "reproduced" if all(abs(computed[o] - c.paper[o]) <= c.tolerance[o] for o in c.paper) else "differs"
    return "reproduced" if abs(computed - c.paper) <= c.tolerance else "differs"


_ORACLE = {}


def oracle(reading: dict) -> dict:
    """C2-C6, C9 (stationary) and C13 of a reading, from eq. (7), (12) and (17) typed anew and SciPy."""
    r = Reading(**reading)
    key = (r.rho1, r.rho2, r.rho3, r.mapping, r.tuning, r.absorber_mass, r.conventional)
    if key not in _ORACLE:
        wp, wa = r.weights()
        kw = {"tuning": r.tuning, "absorber_mass": r.absorber_mass}
        xp, xa = xi_opt(wp, False, **kw), xi_opt(wa, True, **kw)
        passive, active = absorber(xp, wp, False, **kw), absorber(xa, wa, True, **kw)
        c = None
        if r.conventional == "own_optimum":
            ms, k = SPRUNG["ms"], SPRUNG["k"]
            c = 2 * least(lambda x: conventional(wp, c=2 * x * np.sqrt(ms * k))[3]) * np.sqrt(ms * k)
        conv = conventional(wp, c=c)
        p = car(**kw)
        _ORACLE[key] = dict(xp=xp, xa=xa, Jp=passive[3], Ja=active[3], Ja_performance=active[5], Jc=conv[3],
                            rms_a=active[4], rms_c=conv[4], C13=100 * p["md"] / p["ms"])
    o = _ORACLE[key]
    Ja = o["Ja"] if r.comparison == "whole" else o["Ja_performance"]
    out = {"C2": o["xp"], "C3": o["xa"], "C4": 100 * (1 - Ja / o["Jc"]), "C5": 100 * (1 - Ja / o["Jp"]),
           "C6": 100 * (1 - o["Jp"] / o["Jc"]), "C13": o["C13"]}
    if r.time_domain == "stationary":
        out["C9"] = {name: 100 * (1 - o["rms_a"][i] / o["rms_c"][i])
                     for name, i in (("sprung_acceleration", 0), ("tyre_deflection", 2))}
    return out


def checked_rows(search):
    """The named readings, the best, and a seeded sample of the fitted ones."""
    rows = [r for r in search["rows"] if r["kind"] == "named" or r["name"] == search["best"]]
    fits = [r for r in search["rows"] if r["kind"] == "fit" and r["name"] != search["best"]]
    rng = np.random.default_rng(20)
    return rows + [fits[i] for i in rng.choice(len(fits), min(3, len(fits)), replace=False)]


def test_every_checked_row_of_the_search_is_its_reading_recomputed_with_scipy(search):
    for row in checked_rows(search):
        expected = oracle(row["reading"])
        got = row["claims"]
        for key, value in expected.items():
            tol = dict(abs=3e-4) if key in ("C2", "C3") else dict(rel=1e-5, abs=1e-5)
            assert got[key]["computed"] == pytest.approx(value, **tol), (row["name"], key)
            assert got[key]["status"] == expected_status(key, value), (row["name"], key)


def test_the_best_reading_is_the_admissible_row_under_which_most_claims_hold(search):
    best = search["rows_by_name"][search["best"]]
    assert not best["contradicts"] and not best["artefacts"] and Reading(**best["reading"]).admissible()
    for row in search["rows"]:
        assert row["passes"] == passes(row["claims"])
        if Reading(**row["reading"]).admissible():
            assert score(Reading(**row["reading"]), row["claims"]) <= score(Reading(**best["reading"]), best["claims"])
    stated = search["rows_by_name"]["stated"]
    assert Reading(**stated["reading"]) == Reading() and best["passes"] >= stated["passes"]


def test_rows_of_readings_that_contradict_a_stated_fact_name_it(search):
    for row in search["rows"]:
        reading = Reading(**row["reading"])
        assert row["contradicts"] == reading.contradictions() and row["artefacts"] == reading.artefacts()
        for dimension, key in reading.options().items():
            if paper.option(dimension, key).contradicts:
                assert any(c.startswith(f"{dimension} = {key}: contradicts") for c in row["contradicts"])


def _same_claims(live, shipped, keys):
    for key in keys:
        assert live[key]["status"] == shipped[key]["status"], key
        assert live[key]["computed"] == pytest.approx(shipped[key]["computed"], rel=1e-6, abs=1e-9), key


def test_the_reproductions_live_rows_equal_the_shipped_search(reproduction, search):
    """The stated and the best reading computed afresh agree with the shipped file (so it is not stale);
    the time-domain medians depend on the number of roads and are left out unless stationary."""
    readings = reproduction.alternatives
    for live, shipped in ((readings["stated"], search["rows_by_name"]["stated"]),
                          (readings["best"], search["rows_by_name"][search["best"]])):
        assert live["reading"] == shipped["reading"]
        keys = [k for k in paper.CLAIMS if k not in ("C9", "C10")]
        if live["reading"]["time_domain"] == "stationary":
            keys.append("C9")
        _same_claims(live["claims"], shipped["claims"], keys)
    assert readings["stated"]["claims"] == {k: {"computed": c["computed"], "status": c["status"]}
                                            for k, c in reproduction.claims.items()}


def test_rho3_zero_has_no_stabilising_active_absorber(search):
    """The named reading rho3 = 0 is infeasible: what SciPy's Riccati solver returns there does not stabilise
    the loop either (a closed-loop eigenvalue on the imaginary axis, within rounding, at every xi tried)."""
    import scipy.linalg as sl

    names = {r["name"] for r in search["infeasible"]}
    assert "rho3=0" in names
    for xi in (0.1, 0.3, 0.7, 1.2):
        A, B1, B2, C = absorber_plant(car(xi))
        a, b = A[1][:, None], B2[1, 0]
        Q = a @ a.T + np.diag([5e4, 0, 5e3, 0, 0, 0])
        try:
            P = sl.solve_continuous_are(A, B2, Q, np.array([[b * b]]), s=a * b)
        except (np.linalg.LinAlgError, ValueError):
            continue  # no solution at all
        G = (P @ B2 + a * b).T / (b * b)
        eig = np.linalg.eigvals(A - B2 @ G)
        assert eig.real.max() > -1e-6 * np.abs(eig).max(), xi


def _bound_design(x):
    """The absorber plant of the bound's family: md = ms/20, kd, cd, c and the weights free."""
    p = car() | {"kd": x["kd"], "cd": x["cd"], "c": x["c"]}
    return design(absorber_plant, p, {k: x[k] for k in ("rho1", "rho2", "rho3")}, True)


@pytest.mark.parametrize("key", ["c9_bound", "c9_bound_travel"])
def test_the_c9_bound_is_a_feasible_design_whose_reduction_scipy_recomputes(search, key):
    """Without a travel limit the bound's design sits where kd, rho3 -> 0 (the absorber a free reaction mass
    of r.m.s. travel ~1e6 m per unit intensity): its covariance is so ill-conditioned that two Riccati and
    Lyapunov routes agree there to 1e-4 on the acceleration and 0.05 percentage points on the reduction,
    which are the tolerances there (the report gives that bound to two digits); within the 8 cm, 1e-6."""
    b = search[key]
    rel = 1e-4 if key == "c9_bound" else 1e-6
    points = 0.05 if key == "c9_bound" else 1e-6
    conv = design(conventional_plant, car(), {"rho1": 1.0, "rho2": 1.0}, False)[4]
    limit = (1 - paper.C9_BOUND["acceleration_reduction"] / 100) * conv[0]
    assert b["acceleration_limit"] == pytest.approx(limit, rel=1e-9)
    rms = _bound_design(b["design"])[4]
    assert rms[0] <= limit * (1 + rel)
    assert b["tyre_reduction"] == pytest.approx(100 * (1 - rms[2] / conv[2]), abs=points)
    if b["absorber_stroke_limit"] is not None:
        W = 2 * np.pi * 64e-7 * 25.0  # Section 4.2: sigma_d = 2 pi Gr V, class C, 25 m/s
        assert b["absorber_stroke_limit"] == pytest.approx(0.08 / 3 / np.sqrt(W), rel=1e-12)
        assert rms[3] <= b["absorber_stroke_limit"] * (1 + rel)
    assert b["tyre_reduction"] < paper.claim("C9").paper["tyre_deflection"]
    assert "C9" in quantitative_reasons(search)["never_reproduced"]


def test_the_c9_bound_holds_against_a_grid_and_local_searches_from_its_best_points(search):
    """Second route: the library's batched sweep over a grid of the family, then SciPy's SLSQP (finite
    differences, SciPy's own Riccati solver) from the two best feasible grid points.  Nothing beats the
    bound; the best local search comes within a percentage point of it."""
    from avabsorber.vehicle.studies.sweep import sweep

    b = search["c9_bound"]
    names = ("kd", "cd", "c", "rho1", "rho2", "rho3")
    lo = np.array([b["bounds"][n][0] for n in names], dtype=float)
    hi = np.array([b["bounds"][n][1] for n in names], dtype=float)
    axes = [np.geomspace(max(lo[i], 1e-3 * hi[i]), hi[i], 3) if names[i] != "rho3" else np.geomspace(lo[i], hi[i], 5)
            for i in range(6)]
    grid = np.meshgrid(*axes, indexing="ij")
    p = car()
    values = {k: p[k] for k in ("ms", "mn", "md", "k", "kp")}
    res = sweep("absorber", control="lqr", W=1.0, **values, **dict(zip(names, grid)), errors="nan")
    conv = design(conventional_plant, car(), {"rho1": 1.0, "rho2": 1.0}, False)[4]
    limit = b["acceleration_limit"]
    acc, tyre = res.rms["sprung_acceleration"], res.rms["tyre_deflection"]
    feasible = np.isfinite(tyre) & (acc <= limit)
    reduction = np.where(feasible, 100 * (1 - tyre / conv[2]), -np.inf)
    assert reduction.max() <= b["tyre_reduction"] + 1e-6
    # local searches in log coordinates (cd linear: its bound is 0)
    def unpack(z):
        x = dict(zip(names, np.exp(z)))
        x["cd"] = z[1]
        return x

    def objective(z):
        try:
            return _bound_design(unpack(z))[4][2] / conv[2]
        except (np.linalg.LinAlgError, ValueError):
            return 10.0

    def margin(z):
        try:
            return 1 - _bound_design(unpack(z))[4][0] / limit
        except (np.linalg.LinAlgError, ValueError):
            return -1.0

    zlo, zhi = np.log(np.where(lo > 0, lo, 1.0)), np.log(hi)
    zlo[1], zhi[1] = lo[1], hi[1]
    best = -np.inf
    for flat in np.argsort(-reduction, axis=None)[:2]:
        x0 = np.array([g.ravel()[flat] for g in grid])
        z0 = np.log(x0)
        z0[1] = x0[1]
        out = minimize(objective, z0, method="SLSQP", bounds=list(zip(zlo, zhi)),
                       constraints=[{"type": "ineq", "fun": margin}], options={"maxiter": 200, "ftol": 1e-10})
        if margin(out.x) >= -1e-6:
            r = 100 * (1 - objective(out.x))
            assert r <= b["tyre_reduction"] + 0.05
            best = max(best, r)
    assert best >= b["tyre_reduction"] - 1.0


def test_a_reading_names_its_bad_fields():
    with pytest.raises(ValueError, match=r"Reading: rho1 must be a finite positive number; got -1"):
        Reading(rho1=-1)
    with pytest.raises(ValueError, match=r"Reading: rho3 must be a finite nonnegative number; got nan"):
        Reading(rho3=float("nan"))
    with pytest.raises(KeyError, match=r"tuning must be one of eq17, sqrt3_over_2, warburton; got 'den_hartog'"):
        Reading(tuning="den_hartog")
    from avabsorber.apps.paper.compute import compute

    with pytest.raises(TypeError, match=r"reading must be an avabsorber.apps.paper.readings.Reading; got str"):
        compute(reading="stated")


def test_the_swapped_mapping_puts_rho1_on_the_tyre():
    passive, active = Reading(mapping="swapped").weights()
    w = paper.WEIGHTS_ACTIVE
    assert passive == {"rho1": w["rho2"], "rho2": w["rho1"], "rho3": 0.0} and active["rho3"] == w["rho3"]


def test_the_readings_command_writes_its_table_and_refuses_to_overwrite(tmp_path, monkeypatch):
    """The command end to end on a search cut down to two named readings, a one-point weight grid and no
    fitted bases (the full search takes minutes); the bound is its own test above."""
    from avabsorber.apps.paper import search as S
    from conftest import call_main

    named = S.named_readings()
    monkeypatch.setattr(S, "named_readings", lambda: {k: named[k] for k in ("stated", "rho3=0")})
    for name, value in (("RHO1", [5e4]), ("RHO2", [5e3]), ("RHO3", [1e-5])):
        monkeypatch.setattr(S, name, np.array(value))
    monkeypatch.setattr(S, "_best_screened", lambda screened: [])
    monkeypatch.setattr(S, "c9_bound", lambda travel=False: {"tyre_reduction": 1.0, "acceleration_reduction": 21.1,
                                                             "starts": 1, "converged_feasible_starts": 1})
    code, out, err = call_main("readings", "--out", tmp_path, "--realisations", "2")
    assert code == 0, err
    md = (tmp_path / "readings.md").read_text()
    assert "| reading | admissible | holds | C1 |" in md and "rho3=0" not in md.split("| reading |")[1].split("###")[0]
    import json

    data = json.loads((tmp_path / "readings.json").read_text())
    assert [r["name"] for r in data["infeasible"]] == ["rho3=0"]
    assert data["rows"][0]["name"] == "stated" and data["best"] in {r["name"] for r in data["rows"]}
    code, _, err = call_main("readings", "--out", tmp_path, "--realisations", "2")
    assert code != 0 and "--force" in err


def test_the_best_readings_frequency_claims_are_its_designs_solved_by_scipy(search):
    """C7, C11 and C12 of the best reading from the oracle's closed loops at its xi_opt: Figure 3's peak gains,
    the gain ratios of Figure 8 at the conventional car's body resonance, wheel hop and 0.5 Hz, and Figure 9's
    force peaks, with the active suspension of the reading (its own cost: rho3 = 0, or the absorber's weights)."""
    from avabsorber.apps.paper.compute import OMEGA

    row = search["rows_by_name"][search["best"]]
    r = Reading(**row["reading"])
    assert r.active_suspension in ("own_cost", "absorber_weights") and r.conventional == "copt"
    wp, wa = r.weights()
    kw = {"tuning": r.tuning, "absorber_mass": r.absorber_mass}
    got = row["claims"]
    xp, xa = got["C2"]["computed"], got["C3"]["computed"]
    conv, passive, active = conventional(wp), absorber(xp, wp, False, **kw), absorber(xa, wa, True, **kw)
    suspension = conventional(wa | {"rho3": 0.0} if r.active_suspension == "own_cost" else wa, active=True)
    g = {n: gains(d, OMEGA) for n, d in (("c", conv), ("p", passive), ("a", active), ("s", suspension))}
    peak = {n: v.max(axis=0) for n, v in g.items()}
    expected = {"acceleration_peak_ratio_to_conventional": peak["a"][0] / peak["c"][0],
                "acceleration_peak_ratio_to_passive": peak["a"][0] / peak["p"][0],
                "tyre_peak_ratio_to_conventional": peak["a"][2] / peak["c"][2],
                "tyre_peak_ratio_to_passive": peak["a"][2] / peak["p"][2],
                "stroke_peak_ratio_to_conventional": peak["a"][1] / peak["c"][1]}
    assert got["C7"]["computed"] == pytest.approx(expected, rel=1e-5)
    t = paper.claim("C11").thresholds
    f = OMEGA / (2 * np.pi)
    body = np.flatnonzero(f < t["body_band_hz"].value)[np.argmax(g["c"][f < t["body_band_hz"].value, 0])]
    hop = np.flatnonzero(f > t["hop_band_hz"].value)[np.argmax(g["c"][f > t["hop_band_hz"].value, 2])]
    low = np.argmin(np.abs(f - t["low_frequency_hz"].value))
    ratio = g["s"][:, :3] / g["a"][:, :3]
    c11 = got["C11"]["computed"]
    assert (c11["acceleration_ratio_at_body"], c11["tyre_ratio_at_body"], c11["acceleration_ratio_at_hop"],
            c11["tyre_ratio_at_hop"], c11["stroke_ratio_at_0_5_hz"]) == pytest.approx(
        (ratio[body, 0], ratio[body, 2], ratio[hop, 0], ratio[hop, 2], ratio[low, 1]), rel=1e-5)
    assert got["C12"]["computed"]["peak_force_ratio"] == pytest.approx(
        g["s"][:, -1].max() / g["a"][:, -1].max(), rel=1e-5)
    t7 = paper.claim("C7").thresholds
    c7 = all(v < t7["outperforms"].value for k, v in expected.items() if not k.startswith("stroke")) \
        and expected["stroke_peak_ratio_to_conventional"] > t7["somewhat_worse"].value
    c11_holds = (ratio[body, 0] < t["much_lower"].value and ratio[body, 2] < t["much_lower"].value
                 and ratio[hop, 0] > t["no_gain"].value and ratio[hop, 2] > t["no_gain"].value
                 and ratio[low, 1] > t["larger"].value)
    c12 = g["s"][:, -1].max() / g["a"][:, -1].max() > paper.claim("C12").threshold("far_above")
    for key, holds in (("C7", c7), ("C11", c11_holds), ("C12", c12)):
        assert got[key]["status"] == ("holds" if holds else "fails"), key


def test_a_reading_takes_numpy_numbers_and_reads_minus_zero_as_zero():
    r = Reading(rho1=np.int64(3), rho2=np.float32(2.0), rho3=-0.0)
    assert (r.rho1, r.rho2, r.rho3) == (3.0, 2.0, 0.0) and str(r.rho3) == "0.0"


def test_the_table_shows_a_stated_reading_that_is_also_the_best_once(search):
    from avabsorber.apps.paper.search_report import ordered_rows

    stated = search["rows_by_name"]["stated"]
    rows = ordered_rows(search, best=stated)
    assert [r["name"] for r in rows].count("stated") == 1
    with pytest.raises(ValueError, match=r"fits must be a nonnegative integer \(fitted rows shown\); got -1"):
        ordered_rows(search, fits=-1)


def test_the_live_best_row_keeps_its_kind_and_the_report_says_how_many_roads(reproduction):
    readings = reproduction.alternatives
    shipped = readings["search"]["rows_by_name"][readings["search"]["best"]]
    assert readings["best"]["kind"] == shipped["kind"] and readings["stated"]["kind"] == "named"
    assert readings["realisations"] == reproduction.simulation["active_absorber"].d.shape[1]
