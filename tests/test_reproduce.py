"""The reproduction's computed values and verdicts against independent computations.

The oracle here builds its own matrices from the paper: eq. (7) typed with
Table 1 (``helpers.TABLE_1``), md = ms/20 and Den Hartog's eq. (17), the cost
of eq. (12) written as (zs'')^2 + rho1 x1^2 + rho2 x3^2 + rho3 u^2 with
zs'' = A[1] x + B2[1] u, and the standard active suspension (Butsuen) with
its actuator in parallel with k and c.  It solves them with SciPy directly
(solve_continuous_are, solve_continuous_lyapunov, expm for the zero-order
hold, scipy.signal.dlsim, minimize_scalar) and judges the claims with the
thresholds and tolerances of :mod:`avabsorber.apps.paper.data`.  No value is
copied from the paper or from an earlier run.
"""

import json
from fractions import Fraction

import numpy as np
import pytest
import scipy.linalg as sl
import scipy.signal as ss

from avabsorber.apps.paper import data as paper
from helpers import TABLE_1, WEIGHTS_ACTIVE, WEIGHTS_PASSIVE
from paper_oracle import ROWS, XI, absorber, car, conventional, gains, xi_opt

# One worker computes the session's reproduction for both files (pytest-xdist --dist loadgroup).
pytestmark = pytest.mark.xdist_group("reproduction")

@pytest.fixture(scope="module")
def oracle(reproduction):
    """The designs at the reproduction's xi_opt (themselves checked in test_optimal_damping_c2_c3)."""
    xp, xa = reproduction.claims["C2"]["computed"], reproduction.claims["C3"]["computed"]
    return {"conventional": conventional(WEIGHTS_PASSIVE), "passive_absorber": absorber(xp, WEIGHTS_PASSIVE, False),
            "active_absorber": absorber(xa, WEIGHTS_ACTIVE, True),
            "active_suspension": conventional(WEIGHTS_ACTIVE, active=True)}


def expected_status(key, computed):
    c = paper.claim(key)
    if isinstance(c.paper, dict):
        return "reproduced" if all(abs(computed[o] - c.paper[o]) <= c.tolerance[o] for o in c.paper) else "differs"
    return "reproduced" if abs(computed - c.paper) <= c.tolerance else "differs"


def test_c1_is_the_damping_of_the_simulated_car(reproduction):
    """copt, read back from the conventional design's A (A[1, 1] = -c/ms), satisfies 2 kp c^2 = k ms (kp + 2 k)."""
    d = reproduction.designs["conventional"]
    c = -float(d.A[1, 1]) * TABLE_1["ms"]
    assert reproduction.claims["C1"]["computed"] == pytest.approx(c, rel=1e-13)
    ms, k, kp = (Fraction(TABLE_1[key]) for key in ("ms", "k", "kp"))
    exact = k * ms * (kp + 2 * k) / (2 * kp)  # copt^2 in exact rational arithmetic
    assert float(Fraction(c) ** 2 / exact) == pytest.approx(1.0, rel=1e-13)
    assert reproduction.claims["C1"]["status"] == expected_status("C1", c)


def test_c13_is_the_mass_in_the_simulated_model(reproduction):
    """md / ms read back from the passive absorber's A (eq. 7): A[1, 4] = kd/ms, A[5, 4] = -kd/md."""
    A = reproduction.designs["passive_absorber"].A
    ratio = float(A[1, 4]) / -float(A[5, 4])
    assert -TABLE_1["k"] / float(A[1, 0]) == pytest.approx(TABLE_1["ms"], rel=1e-14)  # A[1, 0] = -k/ms
    assert reproduction.claims["C13"]["computed"] == pytest.approx(100 * ratio, rel=1e-13)
    assert reproduction.claims["C13"]["status"] == expected_status("C13", 100 * ratio)


def test_optimal_damping_c2_c3(reproduction):
    for key, weights, active in (("C2", WEIGHTS_PASSIVE, False), ("C3", WEIGHTS_ACTIVE, True)):
        expected = xi_opt(weights, active)
        assert reproduction.claims[key]["computed"] == pytest.approx(expected, abs=2e-4), key
        assert reproduction.claims[key]["status"] == expected_status(key, expected), key


def test_improvements_c4_to_c6(reproduction, oracle):
    Jc, Jp, Ja = (oracle[n][3] for n in ("conventional", "passive_absorber", "active_absorber"))
    for key, value in (("C4", 100 * (1 - Ja / Jc)), ("C5", 100 * (1 - Ja / Jp)), ("C6", 100 * (1 - Jp / Jc))):
        assert reproduction.claims[key]["computed"] == pytest.approx(value, rel=1e-7), key
        assert reproduction.claims[key]["status"] == expected_status(key, value), key
    # J per unit W of each design, as ClosedLoop.J reports it
    assert reproduction.J["conventional"] == pytest.approx(Jc, rel=1e-9)
    assert reproduction.J["active_absorber"] == pytest.approx(Ja, rel=1e-7)


def test_frequency_claim_c7(reproduction, oracle):
    omega = reproduction.omega
    peak = {n: gains(oracle[n], omega).max(axis=0) for n in ("conventional", "passive_absorber", "active_absorber")}
    a, c, p = peak["active_absorber"], peak["conventional"], peak["passive_absorber"]
    acc, stroke, tyre = ROWS["sprung_acceleration"], ROWS["suspension_stroke"], ROWS["tyre_deflection"]
    expected = {"acceleration_peak_ratio_to_conventional": a[acc] / c[acc],
                "acceleration_peak_ratio_to_passive": a[acc] / p[acc],
                "tyre_peak_ratio_to_conventional": a[tyre] / c[tyre],
                "tyre_peak_ratio_to_passive": a[tyre] / p[tyre],
                "stroke_peak_ratio_to_conventional": a[stroke] / c[stroke]}
    got = reproduction.claims["C7"]["computed"]
    assert got == pytest.approx(expected, rel=1e-6)
    t = paper.claim("C7").thresholds
    holds = all(v < t["outperforms"].value for k, v in expected.items() if not k.startswith("stroke")) \
        and expected["stroke_peak_ratio_to_conventional"] > t["somewhat_worse"].value
    assert reproduction.claims["C7"]["status"] == ("holds" if holds else "fails")


def non_dominated(x, y):
    """No other point is at most as large in both and smaller in one (O(n^2), unlike the library's sort)."""
    le = (x[None, :] <= x[:, None]) & (y[None, :] <= y[:, None])
    lt = (x[None, :] < x[:, None]) | (y[None, :] < y[:, None])
    return ~(le & lt).any(axis=1)


def test_comfort_and_handling_claim_c8(reproduction):
    """Figure 4's curves checked by SciPy at a seeded sample of xi and around every minimum; C8 judged anew."""
    got = reproduction.claims["C8"]["computed"]
    rng = np.random.default_rng(8)
    expected = {}
    curves = {}
    for name, weights, active in (("passive", WEIGHTS_PASSIVE, False), ("active", WEIGHTS_ACTIVE, True)):
        rms = reproduction.sweeps[name].rms
        acc, tyre = rms["sprung_acceleration"], rms["tyre_deflection"]
        assert reproduction.xi == pytest.approx(XI, rel=1e-15)
        near = [i + s for i in (np.argmin(acc), np.argmin(tyre)) for s in (-1, 0, 1) if 0 <= i + s < XI.size]
        for i in sorted(set(rng.choice(XI.size, 20, replace=False)) | set(near)):
            ref = absorber(XI[i], weights, active)[4]
            assert (acc[i], tyre[i]) == pytest.approx((ref[ROWS["sprung_acceleration"]], ref[ROWS["tyre_deflection"]]),
                                                      rel=1e-8), (name, XI[i])
        expected[f"{name}_comfort_xi"] = XI[np.argmin(acc)]
        expected[f"{name}_handling_xi"] = XI[np.argmin(tyre)]
        expected[f"{name}_xi_opt"] = reproduction.claims["C2" if name == "passive" else "C3"]["computed"]
        curves[name] = acc, tyre
    (pa, pt), (aa, at) = curves["passive"], curves["active"]
    front = non_dominated(pt, pa)
    dominated = ((at[None, :] <= pt[front, None]) & (aa[None, :] <= pa[front, None])).any(axis=1)
    expected["passive_front_dominated_by_active"] = dominated.mean()
    assert got == pytest.approx(expected, rel=1e-12)
    share = paper.claim("C8").threshold("envelope_dominated_share")
    holds = all(expected[f"{n}_comfort_xi"] < expected[f"{n}_xi_opt"] < expected[f"{n}_handling_xi"]
                for n in ("passive", "active")) and expected["passive_front_dominated_by_active"] >= share
    assert reproduction.claims["C8"]["status"] == ("holds" if holds else "fails")


def test_stationary_reductions_c9(reproduction, oracle):
    rms_c, rms_a = oracle["conventional"][4], oracle["active_absorber"][4]
    expected = {o: 100 * (1 - rms_a[ROWS[o]] / rms_c[ROWS[o]]) for o in ("sprung_acceleration", "tyre_deflection")}
    assert reproduction.claims["C9"]["computed"] == pytest.approx(expected, rel=1e-7)
    assert reproduction.claims["C9"]["status"] == expected_status("C9", expected)


def test_absorber_stroke_and_power_c10(reproduction, oracle):
    """Every realisation re-simulated: zero-order hold by expm, x[k+1] = Ad x[k] + Bd d[k], x[0] = 0."""
    sim = reproduction.simulation["active_absorber"]
    A, B1, C = oracle["active_absorber"][:3]
    n = A.shape[0]
    M = sl.expm(np.block([[A, B1], [np.zeros((1, n + 1))]]) * sim.dt)
    Ad, Bd = M[:n, :n], M[:n, n:]
    d = sim.d[..., 0]  # (steps, realisations): the road is an input, the same seeded samples
    x = np.zeros((d.shape[1], n))
    stroke_max = np.zeros(d.shape[1])
    power_max = np.full(d.shape[1], -np.inf)
    for k in range(d.shape[0]):
        y = x @ C.T
        stroke_max = np.maximum(stroke_max, np.abs(y[:, 3]))
        power_max = np.maximum(power_max, y[:, -1] * y[:, 4])  # P = u (x6 - x2)
        x = x @ Ad.T + d[k][:, None] * Bd[:, 0]
    expected = {"absorber_stroke": np.median(stroke_max), "power": np.median(power_max)}
    assert reproduction.claims["C10"]["computed"] == pytest.approx(expected, rel=1e-7)
    assert reproduction.claims["C10"]["status"] == expected_status("C10", expected)


def test_time_domain_matches_scipy_dlsim(reproduction):
    """Realisation 0 of Figures 5-6 re-simulated with scipy.signal on the same road samples."""
    sim = reproduction.simulation["active_absorber"]
    d = reproduction.designs["active_absorber"]
    rows = [d.model.output_index(o) for o in sim.outputs]
    Ad, Bd, Cd, Dd, _ = ss.cont2discrete((d.A, d.B1, d.C[rows], np.zeros((len(rows), 1))), sim.dt, method="zoh")
    _, y, _ = ss.dlsim((Ad, Bd, Cd, Dd, sim.dt), sim.d[:, 0, :])
    for i, o in enumerate(sim.outputs):
        np.testing.assert_allclose(sim.outputs[o][0], y[:, i], rtol=1e-8, atol=1e-12 * np.abs(y[:, i]).max())
    assert sim.t[-1] == pytest.approx(250 / 25 - sim.dt)
    # the same road drives the conventional car
    np.testing.assert_array_equal(sim.d, reproduction.simulation["conventional"].d)


def test_road_realisations_are_seeded(reproduction):
    from avabsorber.apps.paper.compute import SEED, road_steps, time_domain

    again = time_domain(reproduction.designs, reproduction.W, road_steps(), 200, SEED)
    for name, sim in again.items():
        np.testing.assert_array_equal(sim.d, reproduction.simulation[name].d)


def test_active_suspension_claim_c11(reproduction, oracle):
    t = paper.claim("C11").thresholds
    omega = reproduction.omega
    f = omega / (2 * np.pi)
    conv = gains(oracle["conventional"], omega)
    body = np.flatnonzero(f < t["body_band_hz"].value)[np.argmax(conv[f < t["body_band_hz"].value, 0])]
    hop = np.flatnonzero(f > t["hop_band_hz"].value)[np.argmax(conv[f > t["hop_band_hz"].value, 2])]
    low = np.argmin(np.abs(f - t["low_frequency_hz"].value))
    ratio = gains(oracle["active_suspension"], omega)[:, :3] / gains(oracle["active_absorber"], omega)[:, :3]
    acc, stroke, tyre = ROWS["sprung_acceleration"], ROWS["suspension_stroke"], ROWS["tyre_deflection"]
    expected = {"body_resonance_hz": f[body], "wheel_hop_hz": f[hop],
                "acceleration_ratio_at_body": ratio[body, acc], "tyre_ratio_at_body": ratio[body, tyre],
                "acceleration_ratio_at_hop": ratio[hop, acc], "tyre_ratio_at_hop": ratio[hop, tyre],
                "stroke_ratio_at_0_5_hz": ratio[low, stroke]}
    assert reproduction.claims["C11"]["computed"] == pytest.approx(expected, rel=1e-6)
    lower, no_gain = t["much_lower"].value, t["no_gain"].value
    holds = (expected["acceleration_ratio_at_body"] < lower and expected["tyre_ratio_at_body"] < lower
             and expected["acceleration_ratio_at_hop"] > no_gain and expected["tyre_ratio_at_hop"] > no_gain
             and expected["stroke_ratio_at_0_5_hz"] > t["larger"].value)
    assert reproduction.claims["C11"]["status"] == ("holds" if holds else "fails")


def test_control_force_claim_c12(reproduction, oracle):
    omega = reproduction.omega
    sus, ab = oracle["active_suspension"], oracle["active_absorber"]
    expected = {"peak_force_ratio": gains(sus, omega)[:, -1].max() / gains(ab, omega)[:, -1].max(),
                "rms_force_ratio": sus[4][-1] / ab[4][-1]}
    assert reproduction.claims["C12"]["computed"] == pytest.approx(expected, rel=1e-6)
    holds = expected["peak_force_ratio"] > paper.claim("C12").threshold("far_above")
    assert reproduction.claims["C12"]["status"] == ("holds" if holds else "fails")


def test_fewer_realisations_change_only_the_time_domain_statistics(reproduction):
    """What notebook 02 relies on: 5 roads, no alternative readings and no limits section give the same C1-C9,
    C11-C13."""
    from avabsorber.apps.paper.reproduce import reproduce

    quick = reproduce(realisations=5, alternatives=False, limits=False)
    assert quick.alternatives == {} and quick.simulation["active_absorber"].d.shape[1] == 5
    assert quick.limits is None and reproduction.limits is not None
    for key, c in reproduction.claims.items():
        if key != "C10":
            assert quick.claims[key]["computed"] == c["computed"], key
            assert quick.claims[key]["status"] == c["status"], key
    assert quick.claims["C10"]["computed"] != reproduction.claims["C10"]["computed"]


def test_claims_are_looked_up_by_key():
    assert list(paper.CLAIMS) == [f"C{i}" for i in range(1, 14)]
    assert all(paper.claim(k).key == k for k in paper.CLAIMS)
    for key in ("C7", "C8", "C11", "C12"):  # every qualitative claim is judged by named, quoted thresholds
        assert paper.claim(key).thresholds and all(t.quote for t in paper.claim(key).thresholds.values())


def test_command_writes_figures_and_report(reproduction_run, reproduction):
    from avabsorber.apps.figures import FIGURES
    from avabsorber.apps.paper.report import report_dict

    out = reproduction_run.out
    for name in FIGURES:
        assert (out / name).stat().st_size > 10_000, name
    data = json.loads((out / "report.json").read_text())
    assert set(data) >= {"claims", "parameters", "versions", "readings", "assumptions"}
    assert list(data["claims"]) == [f"C{i}" for i in range(1, 14)]
    for c in data["claims"].values():
        assert set(c) >= {"paper", "computed", "status", "note"}
    expected = json.loads(json.dumps(report_dict(reproduction)))
    assert data["claims"] == expected["claims"] and data["readings"] == expected["readings"]
    assert "C13" in (out / "report.md").read_text()
    assert "C10" in reproduction_run.stdout and f"wrote {len(FIGURES)} figures" in reproduction_run.stdout
    assert not [p for p in out.parent.iterdir() if p.name != out.name]  # no staging folder left behind


def _with_threshold(monkeypatch, key, name, value):
    """Replace one threshold of the paper's data (the judgement must read it from there)."""
    import dataclasses
    from types import MappingProxyType

    from avabsorber.apps.paper import data

    c = data.claim(key)
    t = dict(c.thresholds)
    t[name] = dataclasses.replace(t[name], value=value)
    claims = dict(data.CLAIMS)
    claims[key] = dataclasses.replace(c, thresholds=MappingProxyType(t))
    monkeypatch.setattr(data, "CLAIMS", MappingProxyType(claims))


@pytest.mark.parametrize("key, name, measure, holds_below", [  # holds_below: the verdict with the threshold above
    ("C12", "far_above", "peak_force_ratio", False),
])
def test_a_verdict_flips_when_its_threshold_in_the_data_module_crosses_the_computed_value(
        reproduction, monkeypatch, key, name, measure, holds_below):
    """No threshold is re-typed in the judgement: moving it in paper.data across the value flips the verdict."""
    from avabsorber.apps.paper import judge

    computed = reproduction.claims[key]["computed"]
    value = computed[measure]
    holds = {"C12": judge.c12_holds}[key]
    _with_threshold(monkeypatch, key, name, value * 1.001)  # the threshold above the computed value
    above = holds(computed)
    _with_threshold(monkeypatch, key, name, value * 0.999)
    below = holds(computed)
    assert above is holds_below and below is (not holds_below)


# ISO 2631-1:1997 Table A.2, weighting Wk: band limits f1, f2; a-v transition f3, f4, Q4; upward step f5, Q5, f6, Q6.
WK = dict(f1=0.4, f2=100.0, f3=12.5, f4=12.5, Q4=0.63, f5=2.37, Q5=0.91, f6=3.35, Q6=0.91)


def wk_transfer_function():
    """Wk = H_h H_l H_t H_s of ISO 2631-1 Annex A multiplied out as polynomials in s (numerator, denominator)."""
    w = {k: 2 * np.pi * v for k, v in WK.items() if k.startswith("f")}
    num = np.polymul(np.polymul([1.0, 0, 0], [w["f2"] ** 2]),  # high pass s^2, low pass w2^2
                     np.polymul(np.array([1.0, w["f3"]]) * w["f4"] ** 2 / w["f3"],  # a-v transition
                                [1.0, w["f5"] / WK["Q5"], w["f5"] ** 2]))  # upward step
    den = np.polymul(np.polymul([1.0, np.sqrt(2) * w["f1"], w["f1"] ** 2], [1.0, np.sqrt(2) * w["f2"], w["f2"] ** 2]),
                     np.polymul([1.0, w["f4"] / WK["Q4"], w["f4"] ** 2], [1.0, w["f6"] / WK["Q6"], w["f6"] ** 2]))
    return num, den


def weighted_rms_by_scipy(closed_loop, W):
    """a_w of output row 0 (the sprung acceleration): the filter from tf2ss in series, SciPy's Lyapunov solver."""
    A, B1, C = closed_loop[:3]
    Aw, Bw, Cw, Dw = ss.tf2ss(*wk_transfer_function())
    n, nw = A.shape[0], Aw.shape[0]
    Aa = np.block([[A, np.zeros((n, nw))], [Bw @ C[:1], Aw]])
    Ba = np.vstack([B1, np.zeros((nw, B1.shape[1]))])  # no road feed-through to the acceleration
    ca = np.hstack([Dw @ C[:1], Cw])
    X = sl.solve_continuous_lyapunov(Aa, -W * Ba @ Ba.T)
    return float(np.sqrt((ca @ X @ ca.T)[0, 0]))


def test_wk_transfer_function_of_the_test_has_the_standards_factor_at_one_third_octaves():
    """The test's own Wk (above) against ISO 2631-1 Table 3 (x1000) at 1, 4, 8 and 16 Hz, so the oracle is right."""
    num, den = wk_transfer_function()
    f = np.array([1.0, 4.0, 8.0, 16.0])
    gain = np.abs(np.polyval(num, 2j * np.pi * f) / np.polyval(den, 2j * np.pi * f))
    np.testing.assert_allclose(gain * 1000, [482, 967, 1036, 768], rtol=0.02)


def test_beyond_the_paper_a_w_and_tyre_load_against_scipy(reproduction, oracle):
    from scipy.stats import norm

    beyond = reproduction.beyond_the_paper
    assert beyond["label"].startswith("BEYOND THE PAPER")
    assert set(beyond["designs"]) == {"conventional", "passive_absorber", "active_absorber"}
    W = reproduction.W
    for name, m in beyond["designs"].items():
        cl = oracle[name]
        # rel 1e-6: the oracle's designs sit at the reproduction's xi_opt, typed independently (as in C4-C6)
        assert m["a_w_Wk"] == pytest.approx(weighted_rms_by_scipy(cl, W), rel=1e-6), name
        assert m["rms_sprung_acceleration"] == pytest.approx(cl[4][0] * np.sqrt(W), rel=1e-6), name
        # static tyre compression carries every mass: (ms + mn + md) g / kp (md = 0 for the conventional car)
        p = car()
        mass = p["ms"] + p["mn"] + (0.0 if name == "conventional" else p["md"])
        ratio = cl[4][2] * np.sqrt(W) / (mass * 9.81 / p["kp"])
        assert m["dynamic_tyre_load_ratio"] == pytest.approx(ratio, rel=1e-6), name
        assert m["lift_off_probability"] == pytest.approx(norm.sf(1 / ratio), rel=1e-6), name


def test_beyond_the_paper_is_a_section_of_its_own_in_the_report(reproduction_run):
    out = reproduction_run.out
    text = (out / "report.json").read_text()

    def refuse(constant):
        raise ValueError(f"non-strict JSON constant {constant}")

    data = json.loads(text, parse_constant=refuse)  # strict: no NaN, Infinity
    assert list(data["claims"]) == [f"C{i}" for i in range(1, 14)]  # nothing added to the claims
    assert not any("a_w" in json.dumps(c) for c in data["claims"].values())
    beyond = data["beyond_the_paper"]
    assert beyond["label"].startswith("BEYOND THE PAPER")
    md = (out / "report.md").read_text()
    section = md[md.index("## Beyond the paper"):]
    section = section[:section.index("\n## ", 4)]
    for name, m in beyond["designs"].items():
        assert f"| {name.replace('_', ' ')} | {m['a_w_Wk']:.3f} |" in section
    assert md.index("## Beyond the paper") > md.index("## Notes")
