"""The interactive explorer: a widget's change recomputes, and the figure and table show direct computations.

One explorer app of the paper's absorber is shared by the module (a redraw
costs a PNG render); each test sets the widgets it relies on and computes the
same numbers without the explorer (``av.design`` with c = 2 xi sqrt(ms k),
SciPy's solve at each frequency, closed forms in the road intensity).
"""

import math
import sys

import numpy as np
import pytest
import scipy.linalg

import avabsorber as av
from avabsorber.apps.paper import data as paper

pytest.importorskip("ipywidgets")

from avabsorber.apps.explore import Explorer, explore, table_rows  # noqa: E402


@pytest.fixture(scope="module")
def app():
    return explore()


def _direct(app, control=None, **grid):
    """The explorer's state as av.design keywords (c from xi by its closed form), the loop and W."""
    state = app.explorer.state
    values = dict(state.values) | grid
    V = values.pop("V")
    xi = values.pop("xi")
    values["c"] = 2 * np.asarray(xi) * math.sqrt(values["ms"] * values["k"])
    W = av.road_intensity(("iso", state.road_class), V)
    return av.design("absorber", control or state.control, **values), W


def _set(app, **values):
    for name, value in values.items():
        app.widgets[name].value = value


def test_the_paper_absorber_is_the_default_start():
    p = paper.reference_parameters()
    e = Explorer.__new__(Explorer)  # only the values: no computation
    e.model, e.uses_xi = av.load_model("absorber"), True
    start = e._values({})
    assert start["kd"] == p["kd"] and start["cd"] == p["cd"] and start["V"] == paper.ROAD["V"]
    assert start["xi"] == pytest.approx(p["copt"] / (2 * math.sqrt(p["ms"] * p["k"])), rel=1e-12)
    assert {k: start[k] for k in paper.WEIGHTS_ACTIVE} == dict(paper.WEIGHTS_ACTIVE)


def test_moving_a_weight_redraws_J_against_xi_as_direct_designs(app):
    _set(app, control="lqr", road_class="C", rho1=5e4)
    before = app.figure.lines["J"].get_ydata().copy()
    _set(app, rho1=1.2e4)
    after = app.figure.lines["J"].get_ydata()
    assert not np.allclose(before, after, rtol=1e-3)
    loop, W = _direct(app, xi=app.explorer.grid)
    np.testing.assert_allclose(after, loop.J(W=W), rtol=1e-10)
    np.testing.assert_array_equal(app.figure.lines["J"].get_xdata(), np.linspace(0.05, 1.5, 61))


def test_the_frequency_responses_follow_kd_and_equal_scipy(app):
    _set(app, control="lqr", kd=900.0)
    loop, _ = _direct(app)
    f = app.figure.lines["H:sprung_acceleration"].get_xdata()
    w = 2 * np.pi * f
    i = loop.output_index("sprung_acceleration")
    n = loop.A.shape[-1]
    H = np.array([loop.C[i] @ scipy.linalg.solve(1j * wk * np.eye(n) - loop.A, loop.B1[:, 0]) for wk in w])  # per m/s
    np.testing.assert_allclose(app.figure.lines["H:sprung_acceleration"].get_ydata(), np.abs(1j * w * H), rtol=1e-8)
    start = app.figure.lines["H_start:sprung_acceleration"].get_ydata()
    assert not np.allclose(start, app.figure.lines["H:sprung_acceleration"].get_ydata(), rtol=1e-3)


def test_the_table_and_the_current_points_follow_the_damping_ratio(app):
    _set(app, control="lqr", xi=0.3)
    loop, W = _direct(app)
    data = app.explorer.data
    rms = av.rms(loop, W)
    for name in loop.outputs:
        assert data.rms[name] == pytest.approx(float(rms[name]), rel=1e-10)
    assert data.a_w == pytest.approx(float(av.weighted_rms(loop, W)), rel=1e-10)
    J = float(av.J(loop, W))
    assert app.figure.lines["J_current"].get_xydata().tolist() == [[0.3, pytest.approx(J, rel=1e-10)]]
    x, y = app.figure.lines["P_current"].get_xydata()[0]
    assert (x, y) == (pytest.approx(float(rms["tyre_deflection"])), pytest.approx(float(rms["sprung_acceleration"])))
    assert f"{J:.4g}" in app.table.value and f"{float(rms['absorber_stroke']):.4g}" in app.table.value
    rows = {row[0]: row for row in table_rows(data, app.explorer.start, {})}
    assert rows["J (eq. 12)"][4] == pytest.approx(100 * (J / app.explorer.start.J - 1))


def test_the_design_selector_switches_the_kind(app):
    _set(app, control="passive")
    loop, W = _direct(app, "passive", xi=app.explorer.grid)
    np.testing.assert_allclose(app.figure.lines["J"].get_ydata(), loop.J(W=W), rtol=1e-10)
    assert "passive" in app.figure.axes[0].get_title()


def test_J_scales_with_the_road_intensity_of_the_class_and_the_speed(app):
    # J is linear in W, W in Gd(n0) and in V (one road, no delay), and the LQR gain is free of W:
    # ISO class D has four times class C's Gd(n0)
    e = app.explorer
    C = e.update(control="lqr", road_class="C", V=20.0)
    D = e.update(road_class="D")
    np.testing.assert_allclose(D.J_grid, 4 * C.J_grid, rtol=1e-9)
    assert D.W == pytest.approx(4 * C.W) and D.W == pytest.approx(float(av.road_intensity(("iso", "D"), 20.0)))
    fast = e.update(V=40.0)
    np.testing.assert_allclose(fast.J_grid, 2 * D.J_grid, rtol=1e-9)
    e.update(road_class="C", V=25.0)


def test_the_trade_off_marks_exactly_the_undominated_sweep_points(app):
    data = app.explorer.update(control="passive")
    a, t = data.rms_grid["sprung_acceleration"], data.rms_grid["tyre_deflection"]
    beaten = [bool(((a <= a[i]) & (t <= t[i]) & ((a < a[i]) | (t < t[i]))).any()) for i in range(a.size)]
    np.testing.assert_array_equal(data.front, ~np.array(beaten))
    assert 0 < data.front.sum() < a.size
    assert data.best == data.grid[np.argmin(data.J_grid)]


def test_a_model_without_the_paper_values_sweeps_like_av_sweep():
    values = dict(ms=454.5, mn=45.45, k=27625.0, c=2801.0, kp=221000.0, rho1=5e4, rho2=5e3)
    e = Explorer("conventional", points=11, frequencies=[1.0, 10.0], **values)
    assert tuple(e.sliders) == ("xi", "rho1", "rho2", "V") and tuple(e.controls) == ("passive",)
    c = 2 * e.grid * math.sqrt(values["ms"] * values["k"])
    ref = av.sweep("conventional", control="passive", road=("iso", "C"), V=25.0, **(values | {"c": c}))
    np.testing.assert_allclose(e.data.J_grid, ref.J, rtol=1e-10)
    W = av.road_intensity(("iso", "C"), 25.0)
    assert e.data.J == pytest.approx(float(av.design("conventional", "passive", **values).J(W=W)), rel=1e-10)


def test_without_ipywidgets_explore_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "ipywidgets", None)
    with pytest.raises(ImportError, match=r"ipywidgets.*avabsorber\[explore\]"):
        explore()


def test_explore_is_a_lazy_name_of_the_package():
    assert av.explore is explore and "explore" in av.__all__


def test_a_half_car_swept_over_speed_is_exact_in_the_wheelbase_delay_like_av_sweep():
    from avabsorber.vehicle.models import cars

    model = av.load_model("half_car")
    values = {k: cars.HALF_CAR[k] for k in model.parameters} | dict(rho0=1e4, rho1=5e4, rho2=5e3)
    e = Explorer("half_car", sliders={"V": (10.0, 30.0), "cf": None}, axis="V", points=3, frequencies=[1.0],
                 **values)
    assert e.delayed and tuple(e.controls) == ("passive",)
    ref = av.sweep("half_car", control="passive", road=("iso", "C"), V=e.grid, **values)
    np.testing.assert_allclose(e.data.J_grid, ref.J, rtol=1e-10)
    here = av.design("half_car", "passive", speed=25.0, **values)
    assert e.data.J == pytest.approx(float(av.J(here, road=("iso", "C"))), rel=1e-10)


def test_a_design_that_fails_at_the_state_is_reported_not_raised():
    # skyhook on the absorber's actuator leaves the low-damping loops unstable: no steady state there
    e = Explorer(control="passive", controls={"passive": {}, "skyhook": {"c_sky": 2000.0}}, points=5,
                 frequencies=[1.0])
    data = e.update(control="skyhook")
    assert "Hurwitz" in data.failed and math.isnan(data.J) and math.isnan(data.a_w)
    values = dict(e.state.values)
    c = 2 * e.grid * math.sqrt(values["ms"] * values["k"])
    W = av.road_intensity(("iso", "C"), values.pop("V"))
    values.pop("xi")
    loop = av.design("absorber", "skyhook", c_sky=2000.0, errors="nan", **(values | {"c": c}))
    with pytest.warns(av.BatchMemberWarning):
        np.testing.assert_allclose(data.J_grid, loop.J(W=W, errors="nan"), rtol=1e-10)
    assert np.isnan(data.J_grid).any() and not np.isnan(data.J_grid).all()
    assert e.update(control="passive").failed == ""
