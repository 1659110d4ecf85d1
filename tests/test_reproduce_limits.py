"""The reproduction's section on stroke and force limits and semi-active absorbers, against independent routes.

J and a_w of the linear design model against the loops' own J and the H2 a_w recomputed here from the
loop's matrices with the ISO 2631-1 Wk filter (SciPy's Lyapunov solver); the budget design's 3 sigma travel
against its budget; the nonlinear runs against the physics they must obey (a semi-active damper never adds
energy, a saturated command never exceeds u_max, the tyre never pulls, no absorber stop reached by a design
without them); the report's section against the computed study.  Uses the suite's one reproduction.
"""

import json

import numpy as np
import pytest
import scipy.linalg as sl

import avabsorber as av
from avabsorber.apps.paper import limits as L

pytestmark = pytest.mark.xdist_group("reproduction")


@pytest.fixture(scope="module")
def study(reproduction):
    return reproduction.limits


def test_the_section_is_labelled_beyond_the_paper_and_covers_every_design_and_road(study, reproduction_run):
    s = study.summary
    assert s["label"].startswith("BEYOND THE PAPER (not one of its claims C1-C13)")
    assert list(s["designs"]) == list(L.DESIGNS)
    for d in s["designs"].values():
        assert set(d) == {"paper_road_linear", *L.ROADS}
        assert all(np.isfinite(v) for part in d.values() for v in part.values())
    data = json.loads((reproduction_run.out / "report.json").read_text())
    assert data["limits_and_semi_active"] == json.loads(json.dumps(s))
    text = (reproduction_run.out / "report.md").read_text()
    assert "## Stroke and force limits, semi-active absorbers (beyond the paper" in text
    assert text.index("## Stroke and force limits") > text.index("## Beyond the paper")


def _h2_aw(loop, W):
    """a_w by hand: the Wk filter of ISO 2631-1 (tests/test_reproduce.py's polynomials) in series with the
    sprung-mass acceleration row, the augmented Lyapunov equation solved by SciPy."""
    from test_reproduce import wk_transfer_function
    import scipy.signal as ss

    num, den = wk_transfer_function()
    Af, Bf, Cf, Df = ss.tf2ss(num, den)
    A, B1 = np.asarray(loop.A), np.asarray(loop.B1)
    c = np.asarray(loop.C)[loop.output_index("sprung_acceleration")]
    n, nf = A.shape[0], Af.shape[0]
    Aa = np.block([[A, np.zeros((n, nf))], [Bf @ c[None, :], Af]])
    Ba = np.vstack([B1, np.zeros((nf, B1.shape[1]))])
    Ca = np.hstack([Df[0, 0] * c, Cf[0]])
    X = sl.solve_continuous_lyapunov(Aa, -W * Ba @ Ba.T)
    return float(np.sqrt(Ca @ X @ Ca))


def test_linear_J_and_aw_agree_with_the_loops_and_an_h2_computation_by_hand(study, reproduction):
    s, W = study.summary["designs"], reproduction.W
    wa = dict(reproduction.weights["active"])
    active = reproduction.designs["active_absorber"]
    # J with the paper's weights: the loop's own J for the loops designed with them
    assert s["active_unlimited"]["paper_road_linear"]["J"] == pytest.approx(float(active.J(W=1.0)), rel=1e-10)
    assert s["clipped_optimal"]["paper_road_linear"]["J"] == pytest.approx(float(active.J(W=1.0)), rel=1e-10)
    assert s["passive_absorber"]["paper_road_linear"]["J"] == pytest.approx(reproduction.J["passive_absorber"],
                                                                           rel=1e-10)
    sky = av.design("absorber", "skyhook", c_sky=study.summary["settings"]["c_sky"],
                    **(dict(reproduction.designs["passive_absorber"].params) | wa))
    assert s["skyhook"]["paper_road_linear"]["J"] == pytest.approx(float(sky.J(W=1.0)), rel=1e-10)
    # the budget design's J of the given weights, from the budget study (under the road's W)
    assert s["budget_limited"]["paper_road_linear"]["J"] * W == pytest.approx(study.budget.J, rel=1e-10)
    for name, loop in (("active_unlimited", active), ("passive_absorber", reproduction.designs["passive_absorber"]),
                       ("skyhook", sky), ("budget_limited", study.budget.loop)):
        assert s[name]["paper_road_linear"]["aw"] == pytest.approx(_h2_aw(loop, W), rel=1e-7), name


def test_the_budget_design_meets_three_sigma_within_the_stroke_and_costs_J(study, reproduction):
    lin = study.summary["designs"]["budget_limited"]["paper_road_linear"]
    assert lin["three_sigma_absorber_travel"] <= L.STROKE * (1 + 1e-6)
    r = study.budget.loop.rms(W=reproduction.W)["absorber_stroke"]  # an independent evaluation of the budget
    assert 3 * float(r) <= L.STROKE * (1 + 1e-6)
    unlimited = study.summary["designs"]["active_unlimited"]["paper_road_linear"]
    assert unlimited["three_sigma_absorber_travel"] > L.STROKE  # the paper's LQR does not fit its own stroke
    assert lin["J"] >= unlimited["J"]  # the LQR is the least J: the budget can only cost
    # the batched limited LQR designs are the paper's and the budget's gains
    loop = study.loops["limited"]
    np.testing.assert_allclose(loop.G[0], reproduction.designs["active_absorber"].G, rtol=1e-10)
    np.testing.assert_allclose(loop.G[1], study.budget.loop.G, rtol=1e-10)


def test_the_semi_active_dampers_never_add_energy(study):
    for name in L.SEMI_ACTIVE:
        run, i = study.runs[name]
        cd = float(study.loops[name].params["cd"])
        v = run.actuator_velocity[i][..., 0]
        total = -cd * v + run.force[i][..., 0]  # the damper's force: its nominal part and the controlled part
        assert (total * v <= 1e-9 * np.abs(v).max() * np.abs(total).max()).all(), name
        np.testing.assert_allclose(L.damper_power(run, i, cd), total * v)


def test_the_limited_actuators_force_never_exceeds_u_max_and_the_tyre_never_pulls(study):
    u_max = study.summary["settings"]["u_max"]
    for name in ("active_limited", "budget_limited"):
        run, i = study.runs[name]
        assert np.abs(run.force[i]).max() <= u_max * (1 + 1e-12), name
    for name in L.DESIGNS:
        assert (study.history(name, "tyre_load") >= 0).all(), name
    # over the pothole the paper's LQR commands more than the limit (located events): the limit is felt
    assert study.summary["designs"]["active_limited"]["pothole"]["time_at_limit"] > 0
    run, i = study.runs["active_unlimited"]
    assert not any(e.startswith("d_stroke") for e in run.elements) and not run.limits


def test_over_the_pothole_every_design_lifts_off_and_the_measures_match_the_histories(study):
    k = L.ROADS.index("pothole")
    t = study.roads[k].t
    for name in L.DESIGNS:
        m = study.summary["designs"][name]["pothole"]
        load = study.history(name, "tyre_load")[k]
        assert m["min_tyre_load"] == pytest.approx(load.min(), abs=1e-9)
        assert m["lift_offs"] >= 1 and 0 < m["lift_off_time"] <= (load <= 0).sum() * (t[1] - t[0]) + 2 * (t[1] - t[0])
        assert m["max_absorber_travel"] == pytest.approx(np.abs(study.history(name, "absorber_stroke")[k]).max())
