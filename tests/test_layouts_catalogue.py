"""The layouts beyond the paper: derived, usable by the runtime, cross-checked."""

import numpy as np
import pytest
import scipy.linalg as sl

import avabsorber as av
from avabsorber.apps.compare import OUTPUT_FILES, table
from avabsorber.apps.paper.data import reference_parameters
from conftest import call_main
from test_compare_cars import compare_run

pytestmark = pytest.mark.xdist_group("compare")  # with test_compare_cars.py: its compare_run, once

P = reference_parameters()
W = av.road.paper_intensity("C", 25.0)
BASE = {"ms": P["ms"], "mn": P["mn"], "k": P["k"], "kp": P["kp"], "c": P["copt"]}
VALUES = {
    "wheel_absorber": BASE | {"mw": 22.7, "kw": 2.0e4, "cw": 300.0},
    "seat_absorber": BASE | {"ms": P["ms"] - 20.0, "md": P["md"], "kd": P["kd"], "cd": P["cd"],
                             "mh": 20.0, "ks": 12633.0, "cs": 301.0},
    "inerter_suspension": BASE | {"b": 40.0},
}
WEIGHTS = {"rho1": 5e4, "rho2": 5e3, "rho3": 1e-5}


def _compare_values(model, xi):
    """The passive comparison's parameters of ``model`` at damping ratio ``xi`` (its inputs, not results)."""
    from avabsorber.apps.compare import _designs

    values = next(v for _, name, active, _, v, _ in _designs(P) if name == model and not active)
    return values | {"c": float(av.damping_from_ratio(xi, P["ms"], P["k"]))}


def weights_for(model):
    return {w: WEIGHTS[w] for w in av.load_model(model).weights}


@pytest.mark.parametrize("name", sorted(VALUES))
def test_rms_matches_scipy_directly(name):
    m = av.load_model(name)
    values = VALUES[name]
    design = av.passive_design(m, **values, **weights_for(name))
    A, B1, _ = (np.asarray(x) for x in m.state_space(**values))
    C, _ = (np.asarray(x) for x in m.output_matrices(**values))
    X = sl.solve_continuous_lyapunov(A, -W * B1 @ B1.T)
    expected = np.sqrt(np.diag(C @ X @ C.T))
    got = design.rms(W)
    for i, o in enumerate(m.outputs):
        assert got[o] == pytest.approx(expected[i], rel=1e-9, abs=1e-15), o
    H = av.frequency_response(design.A, design.B1, design.C, omega=[2 * np.pi * 1.3])
    direct = C @ np.linalg.solve(2j * np.pi * 1.3 * np.eye(A.shape[0]) - A, B1)
    np.testing.assert_allclose(H[0], direct, rtol=1e-10)


@pytest.mark.parametrize("name", ["wheel_absorber", "seat_absorber"])
def test_lqr_where_there_is_an_actuator(name):
    m = av.load_model(name)
    values = VALUES[name]
    design = av.lqr_design(m, **values, **WEIGHTS)
    A, B1, B2 = (np.asarray(x) for x in m.state_space(**values))
    Q, N, R = (np.asarray(x) for x in m.cost(**values, **WEIGHTS))
    P_ = sl.solve_continuous_are(A, B2, Q, R, s=N)
    np.testing.assert_allclose(design.lqr.P, P_, rtol=1e-8, atol=1e-10 * np.abs(P_).max())
    assert design.lqr.poles.real.max() < 0
    assert design.J(W) <= av.passive_design(m, **values, **WEIGHTS).J(W)


def test_zero_inertance_is_the_conventional_car():
    inerter = av.load_model("inerter_suspension").state_space(**(BASE | {"b": 0.0}))
    conventional = av.load_model("conventional").state_space(**BASE)
    for a, b in zip(inerter, conventional):
        np.testing.assert_allclose(a, b, rtol=1e-15)


def test_inerter_force_is_b_times_relative_acceleration():
    """Momentum check: (ms zs'' + mn zn'') is the tyre force alone, whatever b."""
    m = av.load_model("inerter_suspension")
    A, B1, _ = (np.asarray(x) for x in m.state_space(**(BASE | {"b": 60.0})))
    x = np.random.default_rng(1).standard_normal(4)
    acc_s, acc_n = (A @ x)[1], (A @ x)[3]
    assert BASE["ms"] * acc_s + BASE["mn"] * acc_n == pytest.approx(-BASE["kp"] * x[2], rel=1e-12)
    # and the inerter stiffens the relative motion: b (zs'' - zn'') balances the spring and damper
    rel = acc_s - acc_n
    f_inerter = -(BASE["ms"] * acc_s + BASE["k"] * x[0] + BASE["c"] * (x[1] - x[3]))
    assert f_inerter == pytest.approx(60.0 * rel, rel=1e-12)


def test_seat_output_is_driver_acceleration():
    m = av.load_model("seat_absorber")
    values = VALUES["seat_absorber"]
    A, _, _ = (np.asarray(x) for x in m.state_space(**values))
    C, D = (np.asarray(x) for x in m.output_matrices(**values))
    i = m.output_index("driver_acceleration")
    j = 2 * [b for b in ("s", "n", "d", "h")].index("h") + 1  # the driver's velocity state
    np.testing.assert_allclose(C[i], A[j], rtol=1e-15)


def test_compare_on_equal_terms(comparison):
    from avabsorber.apps.compare import LayoutResult

    results = [r for r in comparison if isinstance(r, LayoutResult)]  # the cars: tests/test_compare_cars.py
    assert results and all(isinstance(r, LayoutResult) for r in comparison[:len(results)])
    rows = {r["model"] + ("/active" if res.active else ""): r for r, res in zip(table(results), results)}
    assert rows["absorber"]["added_mass_kg"] == rows["wheel_absorber"]["added_mass_kg"] == pytest.approx(P["ms"] / 20)
    # J over xi of the passive layouts, recomputed with SciPy's Lyapunov solver on each
    # model's matrices, equals the comparison's curve, so its xi_opt is the true grid minimum
    from scipy.linalg import solve_continuous_lyapunov

    for res in results:
        if res.active or res.model == "inerter_suspension":
            continue
        m = av.load_model(res.model)
        values = dict(res.extra)
        i = int(np.argmin(np.abs(res.xi - res.xi_opt)))
        for j in sorted({0, max(i - 1, 0), i, min(i + 1, res.xi.size - 1), res.xi.size - 1}):
            params = _compare_values(res.model, res.xi[j]) | values
            params = {k: params[k] for k in m.parameters}
            A, B1, _ = (np.asarray(x) for x in m.state_space(**params))
            C, D = (np.asarray(x) for x in m.output_matrices(**params))
            X = solve_continuous_lyapunov(A, -B1 @ B1.T)
            w = np.asarray(m.output_weights(**{k: WEIGHTS[k] for k in m.weights}))
            assert res.J[j] == pytest.approx(float(np.trace(np.diag(w) @ C @ X @ C.T)), rel=1e-9)
        assert res.J[i] == pytest.approx(res.J.min(), rel=1e-12)
    # an LQR design is never worse in J than the same layout passive
    assert rows["absorber/active"]["J_per_unit_W"] <= rows["absorber"]["J_per_unit_W"]
    assert rows["wheel_absorber/active"]["J_per_unit_W"] <= rows["wheel_absorber"]["J_per_unit_W"]


def test_compare_command():
    import json

    code, stdout, stderr, out, _, rc_kept = compare_run()  # shared with tests/test_compare_cars.py
    assert code == 0, stderr[-2000:]
    # the figures were drawn without touching the user's matplotlib: same backend, same rcParams
    assert rc_kept
    for name in OUTPUT_FILES:
        assert (out / name).stat().st_size > 500
    assert "wheel absorber, active" in stdout
    rows = json.loads((out / "compare_layouts.json").read_text())["rows"]
    table_md = (out / "compare_layouts.md").read_text()
    for row in rows:  # every layout's row is in the markdown with its J
        assert f"| {row['layout']} |" in table_md and f"{row['J_per_unit_W']:.4g}" in table_md


def _strict_json(path):
    import json

    def refuse(constant):
        raise ValueError(f"{path.name} is not strict JSON: {constant}")

    return json.loads(path.read_text(), parse_constant=refuse)


def _aw_by_scipy(A, B1, c_row, W):
    """a_w with the test's own Wk transfer function (ISO 2631-1 Annex A) through scipy.signal.tf2ss in series.

    SciPy's Lyapunov solver on the augmented system; this realisation is good to ~1e-7 relative (the
    frequency-domain integral of |H Wk|^2 agrees with the library to 1e-10 on the seat model, where
    python-control's norm(., 2) is 2e-6 off).
    """
    from test_reproduce import weighted_rms_by_scipy

    return weighted_rms_by_scipy((A, B1, c_row[None, :]), W)


@pytest.fixture(scope="module")
def comparison():
    return compare_run()[4]  # the results of the one `avabsorber compare` of both test files


def test_compare_reports_a_w_of_every_layout_checked_by_scipy(comparison):
    """Passive rows (u = 0: the model's own A, B1, C) at their J-optimal values, a_w of each acceleration output."""
    rows = table(comparison)
    assert len(rows) == sum(1 for r in comparison if hasattr(r, "xi"))  # the quarter-car layouts, in order
    for res, row in zip(comparison, rows):
        m = av.load_model(res.model)
        params, _ = m.split_values(res.values)
        assert row["aw_sprung_acceleration"] == res.a_w["sprung_acceleration"]
        if res.active:
            continue
        A, B1, _ = (np.asarray(x) for x in m.state_space(**params))
        C, _ = (np.asarray(x) for x in m.output_matrices(**params))
        for output in ("sprung_acceleration", "driver_acceleration"):
            if output in m.outputs:
                expected = _aw_by_scipy(A, B1, C[m.output_index(output)], W)
                assert row[f"aw_{output}"] == pytest.approx(expected, rel=1e-6), (res.label, output)
        # the values of the row are the J-optimal design of the sweep
        assert res.values["c"] == pytest.approx(float(av.damping_from_ratio(res.xi_opt, P["ms"], P["k"])), rel=1e-12)
    assert all(r["aw_sprung_acceleration"] < r["rms_acceleration"] for r in rows)  # Wk < 1 away from 4-12 Hz
    seat = [r for r in rows if r["model"] == "seat_absorber"]
    assert seat and all(np.isfinite(r["aw_driver_acceleration"]) for r in seat)
    assert all(np.isnan(r["aw_driver_acceleration"]) for r in rows if r["model"] != "seat_absorber")


def test_compare_of_chosen_shipped_models_is_their_rows_of_the_full_comparison(comparison):
    from avabsorber.apps.compare import compare_models
    from avabsorber.apps.values import resolve_models

    chosen = compare_models(resolve_models(["wheel_absorber", "conventional"]))
    full = {(r["model"], r["layout"]): r for r in table(comparison)}
    got = table(chosen)
    assert [r["model"] for r in got] == ["wheel_absorber", "wheel_absorber", "conventional"]
    for row in got:
        expected = full[(row["model"], row["layout"])]
        assert row.keys() == expected.keys()
        assert all(row[k] == expected[k] or (row[k] != row[k] and expected[k] != expected[k]) for k in row)


@pytest.fixture
def user_files(tmp_path):
    """A generated file copied out of the catalogue as a user's model, and a values file for it and 'absorber'."""
    import json
    import shutil

    car = tmp_path / "my_car.py"
    shutil.copy(av.load_model("conventional").module.__file__, car)
    mine = {"ms": 400.0, "mn": 40.0, "k": 25000.0, "c": 2500.0, "kp": 200000.0, "rho1": 5e4, "rho2": 5e3}
    absorber = {k: float(P[k]) for k in ("ms", "mn", "md", "k", "kp", "kd", "cd")} | {"c": 2500.0} | WEIGHTS
    values = tmp_path / "values.json"
    values.write_text(json.dumps({"my_car.py": mine, "absorber": absorber}))
    return car, values, mine, absorber


def test_compare_command_on_user_model_files_with_values(tmp_path, user_files):
    from scipy.linalg import solve_continuous_are, solve_continuous_lyapunov

    car, values, mine, absorber = user_files
    out = tmp_path / "out"
    code, stdout, stderr = call_main("compare", car, "absorber", "conventional", "--values", values, "--out", out)
    assert code == 0, stderr
    assert stdout.splitlines()[0].startswith("| layout | added kg | xi_opt | J / W | acc m/s^2")  # the header row
    assert stdout.splitlines()[1].startswith("|---|")
    rows = _strict_json(out / "compare_layouts.json")["rows"]
    assert [r["layout"] for r in rows] == [f"{car}, passive at given values", "absorber, passive at given values",
                                           "absorber, LQR at given values", "conventional"]
    assert rows[0]["xi_opt"] is None and rows[0]["added_mass_kg"] is None and rows[0]["rms_force"] is None
    # my_car at its values, passive: J and a_w from the model's matrices by SciPy
    m = av.load_model(car)
    A, B1, _ = (np.asarray(x) for x in m.state_space(**{k: mine[k] for k in m.parameters}))
    C, _ = (np.asarray(x) for x in m.output_matrices(**{k: mine[k] for k in m.parameters}))
    X = solve_continuous_lyapunov(A, -B1 @ B1.T)
    w = np.asarray(m.output_weights(rho1=mine["rho1"], rho2=mine["rho2"]))
    assert rows[0]["J_per_unit_W"] == pytest.approx(float(np.trace(np.diag(w) @ C @ X @ C.T)), rel=1e-9)
    assert rows[0]["rms_tyre_deflection"] == pytest.approx(float(np.sqrt(W * X[2, 2])), rel=1e-9)
    assert rows[0]["aw_sprung_acceleration"] == pytest.approx(_aw_by_scipy(A, B1, C[0], W), rel=1e-6)
    # the absorber at the given values, LQR: the gain from SciPy's CARE on the model's (Q, N, R)
    a = av.load_model("absorber")
    params, weights = a.split_values(absorber)
    A, B1, B2 = (np.asarray(x) for x in a.state_space(**params))
    Q, N, R = (np.asarray(x) for x in a.cost(**absorber))
    P_ = solve_continuous_are(A, B2, Q, R, s=N)
    G = np.linalg.solve(R, (P_ @ B2 + N).T)
    C, D = (np.asarray(x) for x in a.output_matrices(**params))
    Acl, Ccl = A - B2 @ G, C - D @ G
    X = solve_continuous_lyapunov(Acl, -B1 @ B1.T)
    assert rows[2]["rms_force"] == pytest.approx(float(np.sqrt(W * (G @ X @ G.T)[0, 0])), rel=1e-7)
    assert rows[2]["aw_sprung_acceleration"] == pytest.approx(_aw_by_scipy(Acl, B1, Ccl[0], W), rel=1e-6)
    assert "a_w Wk" in (out / "compare_layouts.md").read_text()


def test_compare_json_writes_null_where_a_layout_has_no_output():
    out = compare_run()[3]
    text = (out / "compare_layouts.json").read_text()
    assert "NaN" not in text and "Infinity" not in text
    rows = _strict_json(out / "compare_layouts.json")["rows"]
    conventional = next(r for r in rows if r["model"] == "conventional")
    assert conventional["rms_driver_acceleration"] is None and conventional["rms_force"] is None
