"""The comparison's section "half and full cars", each number against an independent route.

Independent routes: the frequency-domain integral of |H(jw)|^2 with the exact
delay e^(-j w tau) (the test's own Gauss-Legendre panels, the plant from the
generated matrices and the LQR gain from SciPy's CARE, not the library's
designs) and the decoupled half car at dynamic index 1.
"""

import functools
import json
import tempfile
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sl
from scipy.special import sici

import avabsorber as av
from avabsorber.apps import compare
from avabsorber.vehicle import cars
from avabsorber.vehicle import delay
from conftest import call_main

# One worker runs this module and test_layouts_catalogue.py, which share the one `avabsorber compare`
# (compare_run) rather than each worker running it (pytest-xdist --dist loadgroup).
pytestmark = pytest.mark.xdist_group("compare")

V = 25.0  # the paper's speed (Section 4.2)
W = av.road.paper_intensity("C", V)


@functools.lru_cache(maxsize=None)
def compare_run():
    """``avabsorber compare`` run once in-process: (exit status, stdout, stderr, folder, its results, rc kept).

    Shared with tests/test_layouts_catalogue.py; "rc kept": the command left
    matplotlib's backend and rcParams as they were.
    """
    import matplotlib

    backend, rc = matplotlib.get_backend(), dict(matplotlib.rcParams)
    computed = []
    real = compare.compare_layouts

    def spy(*args, **kwargs):
        computed.append(real(*args, **kwargs))
        return computed[-1]

    out = Path(tempfile.mkdtemp(prefix="avabsorber-compare-")) / "results"
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(compare, "compare_layouts", spy)
        code, stdout, stderr = call_main("compare", "--out", out)
    assert code == 0 and len(computed) == 1, stderr[-3000:]
    kept = matplotlib.get_backend() == backend and dict(matplotlib.rcParams) == rc
    return code, stdout, stderr, out, computed[0], kept


@pytest.fixture(scope="module")
def rows():
    return {r.label: r for r in compare_run()[4] if isinstance(r, compare.CarResult)}


# --------------------------------------------------------------------------- the data


def test_the_recorded_cut_off_is_the_road_cut_off_at_20_m_s():
    assert cars.FULL_CAR["w0"] == cars.road_cutoff(20.0)


def test_absorbers_are_den_hartogs_rule_of_eq_17_on_each_corner():
    L = cars.FULL_CAR["a"] + cars.FULL_CAR["b"]
    for t, share, k in (("f", cars.FULL_CAR["b"], cars.FULL_CAR["kf"]), ("r", cars.FULL_CAR["a"], cars.FULL_CAR["kr"])):
        corner = cars.FULL_CAR["ms"] * share / L / 2
        md = cars.ABSORBERS[f"md{t}"]
        assert md == pytest.approx(corner / 20, rel=1e-15)
        kd, cd = av.den_hartog(corner, md, k)  # eq. 17 as the library writes it
        assert cars.ABSORBERS[f"kd{t}"] == pytest.approx(float(kd), rel=1e-12)
        assert cars.ABSORBERS[f"cd{t}"] == pytest.approx(float(cd), rel=1e-12)


# --------------------------------------------------------------------------- independent routes


def _closed_loop_by_scipy(model, values, active):
    """(A_cl, B1, C_cl) from the generated matrices; the LQR gain from SciPy's CARE on the model's cost."""
    m = av.load_model(model)
    params, weights = m.split_values(values)
    A, B1, B2 = (np.asarray(x) for x in m.state_space(**params))
    C, D = (np.asarray(x) for x in m.output_matrices(**params))
    if not active:
        return A, B1, C
    Q, N, R = (np.asarray(x) for x in m.cost(**params, **weights))
    P = sl.solve_continuous_are(A, B2, Q, R, s=N)
    G = np.linalg.solve(R, (P @ B2 + N).T)
    return A - B2 @ G, B1, C - D @ G


def _nodes(top=4000.0):
    """Gauss-Legendre nodes and weights on [0, top] rad/s: 8 per panel, panels of 0.125 rad/s below 20."""
    x, w = np.polynomial.legendre.leggauss(8)
    edges = np.concatenate([np.linspace(0.0, 20.0, 161)[:-1], np.arange(20.0, top + 4.0, 8.0)])
    a, b = edges[:-1, None], edges[1:, None]
    return ((a + b) / 2 + (b - a) / 2 * x).ravel(), ((b - a) / 2 * w).ravel()


def _variance_by_quadrature(A, B, C, delays, track, Wk, weighting=None, top=4000.0):
    """E[y_i^2] = (1/pi) int_0^inf sum_ij Wk[k_i, k_j] H_i conj(H_j) e^(-j w (tau_i - tau_j)) dw, exact delay.

    Beyond ``top`` the leading Markov term H ~ C B / (j w) is integrated in closed
    form (int cos(d w) / w^2 dw by the sine integral).  ``weighting``: a callable
    of f [Hz] (an ISO 2631 weighting) multiplying H.
    """
    om, wq = _nodes(top)
    n = A.shape[0]
    H = C @ np.linalg.solve(1j * om[:, None, None] * np.eye(n) - A, B)
    H = H * np.exp(-1j * om[:, None] * delays)[:, None, :]
    if weighting is not None:
        H = H * weighting(om / (2 * np.pi))[:, None, None]
    Wc = np.asarray(Wk)[np.ix_(track, track)]
    body = np.einsum("f,fpi,ij,fpj->p", wq, H, Wc, H.conj()).real
    if weighting is not None:  # the weighting rolls off as 1/w^2 above 100 Hz: no tail worth a term
        return body / np.pi
    M = C @ B
    d = np.abs(delays[:, None] - delays[None, :])
    F = np.cos(d * top) / top - d * (np.pi / 2 - sici(d * top)[0])
    return (body + np.einsum("pi,ij,pj->p", M, Wc * F, M)) / np.pi


def _wk(f):
    return av.vehicle.iso2631.weighting_response("Wk", f)


@pytest.mark.parametrize("label", ["half car, passive absorbers", "full car, active absorbers (LQR)",
                                   "full car, conventional"])
def test_car_rows_equal_the_frequency_domain_integral_with_the_exact_delay(rows, label):
    r = rows[label]
    m = av.load_model(r.model)
    A, B, C = _closed_loop_by_scipy(r.model, r.values, r.active)
    tau = (r.values["a"] + r.values["b"]) / V
    if r.view == "full car":  # columns fl, fr, rl, rr on tracks left, right; left and right independent
        delays, track, Wk = np.array([0, 0, tau, tau]), np.array([0, 1, 0, 1]), W * np.eye(2)
    else:
        delays, track, Wk = np.array([0.0, tau]), np.array([0, 0]), W * np.eye(1)
    var = _variance_by_quadrature(A, B, C, delays, track, Wk)
    for i, o in enumerate(m.outputs):
        assert r.rms[o] == pytest.approx(np.sqrt(var[i]), rel=1e-5, abs=1e-12), o
    w = np.asarray(m.output_weights(**m.split_values(r.values)[1]))
    assert r.J == pytest.approx(float(w @ var) / W, rel=2e-5)
    seat = m.output_index("seat_acceleration")
    aw = _variance_by_quadrature(A, B, C[seat:seat + 1], delays, track, Wk, weighting=_wk)
    assert r.a_w["seat_acceleration"] == pytest.approx(np.sqrt(aw[0]), rel=1e-5)
    # and the table reports the worse side and the row's own numbers
    row = next(t for t in compare.car_table([r]))
    tyres = [v for o, v in r.rms.items() if o.startswith("tyre_") and o[5:] in ("front", "fl", "fr")]
    assert row["rms_tyre_front"] == max(tyres) and row["aw_seat_acceleration"] == r.a_w["seat_acceleration"]


def test_car_rows_use_the_exact_routes_of_the_delayed_design(rows):
    """The section's one-covariance measures equal DelayedClosedLoop.exact_rms, exact_J and weighted_rms."""
    r = rows["full car, conventional"]
    m = av.load_model(r.model)
    params, weights = m.split_values(r.values)
    assert params["w0"] == pytest.approx(2 * np.pi * 0.01 * V, rel=1e-15)  # the road's cut-off at this speed
    loop = delay.wheelbase_design(m, V, order=2, **params, **weights)
    Wt = delay.left_right_intensity(W)
    exact = loop.exact_rms(Wt)
    assert all(r.rms[o] == pytest.approx(float(exact[o]), rel=1e-10, abs=1e-15) for o in m.outputs)
    assert r.J == pytest.approx(float(loop.exact_J(Wt)) / W, rel=1e-10)
    for o in ("heave_acceleration", "seat_acceleration"):
        assert r.a_w[o] == pytest.approx(float(loop.weighted_rms(Wt, o, "Wk")), rel=1e-9)
    # left and right are independent: with them identical the roll would vanish, here it is large
    assert r.rms["roll_acceleration"] > 0.3 * r.rms["pitch_acceleration"]
    # a symmetric car on independent tracks of equal intensity: left and right tyres alike
    assert r.rms["tyre_fl"] == pytest.approx(r.rms["tyre_fr"], rel=1e-9)


@pytest.mark.parametrize("absorbers", [False, True])
def test_quarter_car_view_is_the_half_car_at_dynamic_index_1(absorbers):
    """At Iy = ms a b the half car's rows, seat and a_w included, equal its quarter-car view's (passive)."""
    half = dict(cars.HALF_CAR, Iy=cars.HALF_CAR["ms"] * cars.HALF_CAR["a"] * cars.HALF_CAR["b"])
    if absorbers:
        half |= cars.ABSORBERS
    name = "half_car_absorbers" if absorbers else "half_car"
    m = av.load_model(name)
    weights = compare._car_weights(m, False)
    got = compare._car_row("half", name, "half car", m, "passive", half, weights, V, W)
    quarter = av.decoupled_half_car("absorber" if absorbers else "conventional")
    view = compare._car_row("view", name, compare.QUARTER_VIEW, quarter, "passive",
                            compare._quarter_view_values(absorbers), compare._car_weights(quarter, False), V, W)
    pairs = {"heave_acceleration": "heave_acceleration", "pitch_acceleration": "pitch_acceleration",
             "seat_acceleration": "seat_acceleration", "stroke_front": "front_suspension_stroke",
             "tyre_rear": "rear_tyre_deflection", "stroke_rear": "rear_suspension_stroke",
             "tyre_front": "front_tyre_deflection"}
    if absorbers:
        pairs |= {"absorber_stroke_front": "front_absorber_stroke", "absorber_stroke_rear": "rear_absorber_stroke"}
    for mine, theirs in pairs.items():
        assert got.rms[mine] == pytest.approx(view.rms[theirs], rel=1e-8), mine
    for o in ("heave_acceleration", "seat_acceleration"):
        assert got.a_w[o] == pytest.approx(view.a_w[o], rel=1e-8), o
    # the table's columns read roles, the view's (its own module) as the car's
    mine, theirs = compare.car_table([got, view])
    for key in ("rms_tyre_front", "rms_tyre_rear", "rms_stroke_front", "rms_stroke_rear", "rms_absorber_stroke"):
        assert np.isnan(mine[key]) if key == "rms_absorber_stroke" and not absorbers else \
            mine[key] == pytest.approx(theirs[key], rel=1e-8), key


def test_quarter_car_view_rows_are_the_decoupled_model_at_the_cars_corners(rows):
    r = rows[f"{compare.QUARTER_VIEW}, passive absorbers"]
    c = cars.HALF_CAR
    L = c["a"] + c["b"]
    assert r.model == "half_car_absorbers" and r.values["ms"] == c["ms"]
    assert r.values["md_front"] == pytest.approx(c["ms"] * c["b"] / L / 20, rel=1e-14)  # 5 % of the front corner
    # the real car's dynamic index is 0.92, not 1: the view misses the pitch a little, the heave hardly
    half = rows["half car, passive absorbers"]
    assert abs(r.rms["pitch_acceleration"] / half.rms["pitch_acceleration"] - 1) > 1e-3
    assert r.rms["heave_acceleration"] == pytest.approx(half.rms["heave_acceleration"], rel=5e-3)


# --------------------------------------------------------------------------- the command and its files


def test_compare_writes_the_cars_section(rows):
    code, stdout, _, out, results, _ = compare_run()
    data = json.loads((out / "compare_layouts.json").read_text(), parse_constant=lambda c: pytest.fail(c))
    labels = [r["layout"] for r in data["cars"]]
    assert labels == list(rows) and len(labels) == 9
    assert [r["layout"] for r in data["rows"]] == [r.label for r in results if isinstance(r, compare.LayoutResult)]
    half = next(r for r in data["cars"] if r["layout"] == "half car, conventional")
    assert half["rms_roll_acceleration"] is None and half["rms_force"] is None  # strict JSON: null, not NaN
    assert half["rms"] == rows["half car, conventional"].rms
    md = (out / "compare_layouts.md").read_text()
    assert "## Half and full cars" in md and "![half and full cars](compare_cars.png)" in md
    for row in data["cars"]:
        assert f"| {row['layout']} | {row['J_per_unit_W']:.5g} |" in md and f"| {row['layout']} |" in stdout
    assert (out / "compare_cars.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_car_models_without_values_are_their_rows_of_the_comparison(rows, tmp_path):
    from avabsorber.apps.values import resolve_models

    got = compare.compare_models(resolve_models(["half_car"]))
    assert [r.label for r in got] == ["half car, conventional", f"{compare.QUARTER_VIEW}, conventional"]
    for r in got:
        assert r == rows[r.label]
    # the design of a car for `avabsorber plot` is its own row's, not its quarter-car view's
    assert compare.design_values("half_car_absorbers", True) == rows["half car, active absorbers (LQR)"].values


def test_a_car_at_given_values_is_evaluated_like_the_cars(rows, tmp_path):
    """A values file with the comparison's own values gives its rows (label aside), through the command line."""
    r = rows["half car, active absorbers (LQR)"]
    values = tmp_path / "values.json"
    values.write_text(json.dumps({"half_car_absorbers": r.values}))
    code, _, stderr = call_main("compare", "half_car_absorbers", "--values", values, "--out", tmp_path / "out")
    assert code == 0, stderr
    got = json.loads((tmp_path / "out" / "compare_layouts.json").read_text())
    assert got["rows"] == [] and [c["layout"] for c in got["cars"]] == [
        "half_car_absorbers, passive at given values", "half_car_absorbers, LQR at given values"]
    lqr = got["cars"][1]
    assert lqr["rms"] == pytest.approx(r.rms, rel=1e-12) and lqr["J_per_unit_W"] == pytest.approx(r.J, rel=1e-12)
    text = (tmp_path / "out" / "compare_layouts.md").read_text()
    assert "## Half and full cars" in text and "![comparison]" not in text
