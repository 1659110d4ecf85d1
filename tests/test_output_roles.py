"""Output roles: declared or inferred in the layout, generated as OUTPUT_ROLES, read by the runtime and the
comparison (a user's outputs named acc, stroke and tyre get every column), never by output names."""

import importlib
import json
import types

import numpy as np
import pytest
import scipy.linalg as sl

import avabsorber as av
from avabsorber.derive.layout import (
    Acceleration, Actuator, ActuatorForce, AngularAcceleration, Body, Damper, Deflection, Layout, LayoutError,
    RelativeVelocity, Road, Spring,
)
from avabsorber.vehicle import contract
from conftest import call_main

USER_LAYOUT = '''
from avabsorber.derive.layout import Acceleration, Actuator, ActuatorForce, Body, Damper, Deflection, Layout, Road, Spring

LAYOUT = Layout(
    name="user_qc",
    bodies=(Body("s", "ms", "k"), Body("n", "mn", "kp")),
    roads=(Road("road"),),
    elements=(Spring("k", "s", "n", "k"), Damper("c", "s", "n", "c"), Spring("kp", "n", "road", "kp"),
              Actuator("u", "s", "n")),
    outputs=(Acceleration("acc", "s"), Deflection("stroke", "s", "n"), Deflection("tyre", "n", "road"),
             ActuatorForce("force", "u")),
    cost=(("acc", 1), ("stroke", "rho1"), ("tyre", "rho2"), ("force", "rho3")),
)
'''
VALUES = dict(ms=454.5, mn=45.45, k=27625.0, c=2801.0, kp=221000.0, rho1=5e4, rho2=5e3, rho3=1e-5)


def _quarter(outputs):
    return Layout(name="qc", bodies=(Body("s", "ms", "k"), Body("n", "mn", "kp")), roads=(Road("road"),),
                  elements=(Spring("k", "s", "n", "k"), Damper("c", "s", "n", "c"), Spring("kp", "n", "road", "kp"),
                            Actuator("u", "s", "n")),
                  outputs=outputs)


def test_roles_are_inferred_where_the_layout_says_and_given_roles_override():
    layout = _quarter((Acceleration("a1", "s"), Deflection("d1", "s", "n"), Deflection("d2", "road", "n"),
                       ActuatorForce("f", "u"), RelativeVelocity("v", "s", "n"),
                       Acceleration("wheel", "n", role="none"), Deflection("rattle", "n", "s", role="comfort")))
    assert layout.output_roles() == {"a1": "comfort", "d1": "travel", "d2": "road_holding", "f": "control_effort",
                                     "v": "none", "wheel": "none", "rattle": "comfort"}


@pytest.mark.parametrize("role", ["tyre", "Comfort", 1, None])
def test_unknown_role_is_refused_naming_the_vocabulary(role):
    with pytest.raises(LayoutError, match=r"output 'a1': role must be '' \(inferred\) or one of comfort, "
                       r"road_holding, travel, control_effort, none; got"):
        _quarter((Acceleration("a1", "s", role=role),))


def test_generated_roles_are_the_layouts_and_the_model_answers_by_role():
    for layout in _catalogue():
        model = av.load_model(layout.name)
        assert model.output_roles == layout.output_roles(), layout.name
    half = av.load_model("half_car")
    assert half.outputs_with_role("road_holding") == ("tyre_front", "tyre_rear")
    assert half.outputs_with_role("comfort")[:2] == ("heave_acceleration", "pitch_acceleration")  # given role=
    assert av.load_model("conventional").outputs_with_role("control_effort") == ()
    with pytest.raises(ValueError, match=r"role must be one of comfort, road_holding, travel, control_effort, "
                       r"none; got 'tyre'"):
        half.outputs_with_role("tyre")


def _catalogue() -> list:
    from avabsorber.derive.regenerate import CATALOGUE

    return [importlib.import_module(f"avabsorber.derive.layouts.{name}").LAYOUT for name in CATALOGUE]


def _without_roles(name: str) -> types.ModuleType:
    """A shipped module as one generated before OUTPUT_ROLES existed (everything else as generated)."""
    module = importlib.import_module(f"avabsorber.generated.{name}")
    old = types.ModuleType(module.__name__)
    old.__dict__.update({k: v for k, v in vars(module).items() if k != "OUTPUT_ROLES"})
    return old


@pytest.mark.parametrize("name", ["seat_absorber", "half_car_absorbers", "full_car"])
def test_a_module_generated_before_roles_infers_the_layouts_rule_at_load(name):
    """The load-time rule reads units and definitions; it agrees with the layout's wherever the layout inferred."""
    layout = next(lay for lay in _catalogue() if lay.name == name)
    inferred = av.vehicle.model.Model(_without_roles(name)).output_roles
    given = {o.name for o in layout.outputs if o.role}
    expected = {o: r for o, r in layout.output_roles().items() if o not in given}
    assert {o: r for o, r in inferred.items() if o not in given} == expected
    assert all(inferred[o] == "none" for o in given)  # an angular acceleration's comfort role is the layout's word


def test_a_module_with_bad_roles_is_refused():
    bad = _without_roles("conventional")
    bad.OUTPUT_ROLES = ("comfort", "travel")
    with pytest.raises(contract.ContractError, match=r"conventional: OUTPUT_ROLES must be one role .* per output \(3\)"):
        av.vehicle.model.Model(bad)


@pytest.fixture(scope="module")
def user_compare(tmp_path_factory):
    """``avabsorber derive`` of a user layout (outputs acc, stroke, tyre, force), then ``compare --values``;
    the figures' matplotlib objects are kept as they are saved."""
    from matplotlib.figure import Figure

    folder = tmp_path_factory.mktemp("user-roles")
    (folder / "user_qc.py").write_text(USER_LAYOUT)
    code, _, err = call_main("derive", folder / "user_qc.py", "--out", folder / "models")
    assert code == 0, err
    (folder / "values.json").write_text(json.dumps({"user_qc": VALUES}))
    saved = {}
    real = Figure.savefig

    def keep(fig, path, *args, **kwargs):
        saved[str(path).rsplit("/", 1)[-1]] = fig
        return real(fig, path, *args, **kwargs)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(Figure, "savefig", keep)
        code, out, err = call_main("compare", folder / "models" / "user_qc.py", "--values", folder / "values.json",
                                   "--out", folder / "results")
    assert code == 0, err
    rows = json.loads((folder / "results" / "compare_layouts.json").read_text())
    return folder, rows, saved, out


def _rows_of(data):
    return [r for r in data["rows"] if r["model"] == "user_qc"]


def test_user_outputs_named_by_the_user_fill_every_column_of_compare(user_compare):
    """acc, a_w, tyre, stroke and force of the passive and the LQR design; each r.m.s. against SciPy's Lyapunov
    solution of the closed loop built here (the gain from SciPy's CARE, not the library's)."""
    folder, data, _, out = user_compare
    rows = _rows_of(data)
    assert [r["layout"].rsplit(", ", 1)[1] for r in rows] == ["passive at given values", "LQR at given values"]
    for key in ("rms_acceleration", "aw_sprung_acceleration", "rms_tyre_deflection", "rms_suspension_stroke",
                "rms_force", "J_per_unit_W"):
        assert all(isinstance(r[key], float) and np.isfinite(r[key]) for r in rows), key
    assert rows[1]["rms_force"] > 0 and rows[0]["rms_force"] == 0.0  # passive: the actuator is idle
    model = av.load_model(folder / "models" / "user_qc.py")
    params, weights = model.split_values(VALUES)
    A, B1, B2 = (np.asarray(m, dtype=float) for m in model.state_space(**params))
    C, D = (np.asarray(m, dtype=float) for m in model.output_matrices(**params))
    Q, N, R = (np.asarray(m, dtype=float) for m in model.cost(**params, **weights))
    P = sl.solve_continuous_are(A, B2, Q, R, s=N)
    G = -np.linalg.solve(R, B2.T @ P + N.T)
    W = av.road.paper_intensity("C", 25.0)
    for row, K in ((rows[0], np.zeros_like(G)), (rows[1], G)):
        Acl, Ccl = A + B2 @ K, C + D @ K
        X = sl.solve_continuous_lyapunov(Acl, -W * B1 @ B1.T)
        rms = dict(zip(model.outputs, np.sqrt(np.diag(Ccl @ X @ Ccl.T))))
        assert row["rms_acceleration"] == pytest.approx(rms["acc"], rel=1e-7)
        assert row["rms_tyre_deflection"] == pytest.approx(rms["tyre"], rel=1e-7)
        assert row["rms_suspension_stroke"] == pytest.approx(rms["stroke"], rel=1e-7)
        assert row["rms_force"] == pytest.approx(rms["force"], rel=1e-7, abs=1e-12)
    lines = [line for line in (folder / "results" / "compare_layouts.md").read_text().splitlines() if "|" in line]
    header = [h.strip() for h in lines[0].strip("|").split("|")]
    for line in lines[2:4]:
        cells = dict(zip(header, (c.strip() for c in line.strip("|").split("|"))))
        for heading in ("acc m/s^2", "a_w Wk m/s^2", "tyre mm", "stroke mm", "force N"):
            float(cells[heading])  # a number, not "-"


def test_user_layout_is_drawn_on_the_comparison_figure(user_compare):
    """The PNG's axes hold the two designs as marker lines at (tyre mm, acc); compare_cars.png is one message."""
    _, data, saved, _ = user_compare
    rows = _rows_of(data)
    ax = saved["compare_layouts.png"].axes[0]
    points = {(round(float(x), 9), round(float(y), 9)) for line in ax.get_lines()
              for x, y in zip(line.get_xdata(), line.get_ydata())}
    expected = {(round(r["rms_tyre_deflection"] * 1e3, 9), round(r["rms_acceleration"], 9)) for r in rows}
    assert expected <= points and len(ax.get_lines()) == 2
    assert not any("not shown" in t.get_text() for t in ax.texts)
    cars = saved["compare_cars.png"]
    assert cars.axes == [] and [t.get_text() for t in cars.texts] == [
        "no half or full car in this comparison (see compare_layouts.png)"]
