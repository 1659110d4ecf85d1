"""The generated nonlinear model: Lur'e matrices, element laws, rhs and its Jacobian.

Independent routes: the linear model (the nonlinear one linearised at the static equilibrium is it),
the actuators' B2 columns and the deflection and velocity outputs' C rows (an element's force pair and
its deflection are an actuator's and an output's), hand closed forms of the laws, central differences
and the static sag under gravity written out by hand.
"""

import dataclasses
import types

import numpy as np
import pytest

import avabsorber as av
from avabsorber.derive.codegen import render_model
from avabsorber.derive.layout import AsymmetricDamper, Layout
from avabsorber.derive.layouts import absorber
from avabsorber.vehicle.measures.limits import G, static_deflections
from avabsorber.vehicle.models.model import Model
from avabsorber.vehicle.models.nonlinear import NonlinearElements
from helpers import base_values

CATALOGUE = av.catalogue()


def _state(model, rng, scale, batch=()):
    """Random states, controls and road velocities of ``model``."""
    return (rng.normal(size=batch + (model.n,)) * scale, rng.normal(size=batch + (model.m,)) * 500.0,
            rng.normal(size=batch + (len(model.disturbances),)) * 0.3)


@pytest.fixture(scope="module")
def asymmetric(tmp_path_factory):
    """The shipped absorber with an asymmetric suspension damper (c the mean of c_c and c_r), rendered."""
    fields = {f.name: getattr(absorber.LAYOUT, f.name) for f in dataclasses.fields(Layout)}
    fields["name"] = "absorber_asymmetric"
    fields["limits"] = absorber.LAYOUT.limits + (AsymmetricDamper("c", compression="c_c", rebound="c_r"),)
    fields["defaults"] = dict(absorber.LAYOUT.defaults, c_c=1801.0, c_r=3801.0)
    layout = Layout(**fields)
    first = render_model(layout, b"asymmetric")
    path = tmp_path_factory.mktemp("nonlinear") / first.name
    path.write_text(first.text)
    return av.load_model(path), first, layout


@pytest.mark.parametrize("name", CATALOGUE)
def test_linearised_at_the_static_equilibrium_it_is_the_linear_model(name):
    model = av.load_model(name)
    p = base_values(name)
    es = static_deflections(model, **p)
    x, u, d = np.zeros(model.n), np.zeros(model.m), np.zeros(len(model.disturbances))
    assert model.nonlinear.J > 0 and np.all(es[[k == "contact" for k in model.nonlinear.kinds]] < 0)
    assert np.array_equal(model.rhs(x, u, d, es, **p), np.zeros(model.n))
    A, B1, B2 = model.state_space(**p)
    dx, du, dd = model.rhs_jacobian(x, u, d, es, **p)
    assert np.array_equal(dx, A) and np.array_equal(du, B2) and np.array_equal(dd, B1)


def test_asymmetric_damper_linearised_is_its_equivalent_linear_damper(asymmetric):
    model, _, _ = asymmetric
    p = base_values("absorber") | {"c": 2801.0}  # (c_c + c_r)/2
    es = static_deflections(model, **p)
    dx, du, dd = model.rhs_jacobian(np.zeros(6), np.zeros(1), np.zeros(1), es, **p)
    A, B1, B2 = model.state_space(**p)
    assert np.abs(dx - A).max() <= 1e-15 * np.abs(A).max() and np.array_equal(dd, B1)


def test_rhs_is_the_linear_model_plus_the_element_forces_with_contacts_engaged(asymmetric):
    model, _, _ = asymmetric
    p = base_values("absorber")
    es = static_deflections(model, **p)
    x, u, d = _state(model, np.random.default_rng(3), 0.15, (64,))
    A, B1, B2 = model.state_space(**p)
    Bf, _, Ce, Cv, Dv = model.nonlinear_matrices(**p)
    e, v = x @ Ce.T, x @ Cv.T + d @ Dv.T
    phi = model.element_forces(e, v, es, **p)[0]
    engaged = phi != 0
    assert engaged[:, list(model.nonlinear.kinds).index("contact")].any()  # some tyres lifted off
    assert engaged[:, list(model.nonlinear.names).index("bump_stop")].any()
    expected = x @ A.T + d @ B1.T + u @ B2.T + phi @ Bf.T
    np.testing.assert_allclose(model.rhs(x, u, d, es, **p), expected, rtol=1e-13, atol=1e-12)


def test_rhs_jacobian_matches_central_differences_away_from_the_switching_surfaces(asymmetric):
    model, _, _ = asymmetric
    p = base_values("absorber")
    es = static_deflections(model, **p)
    Bf, _, Ce, Cv, Dv = model.nonlinear_matrices(**p)
    x, u, d = _state(model, np.random.default_rng(5), 0.12, (40,))
    far = np.abs(model.element_events(x @ Ce.T, x @ Cv.T + d @ Dv.T, es, **p)).min(axis=-1) > 1e-3
    x, u, d = x[far], u[far], d[far]  # too close to a switching surface for the differences
    assert len(x) >= 10
    jacobians = model.rhs_jacobian(x, u, d, es, **p)
    for which, J in enumerate(jacobians):
        args = [x[:, None, :], u[:, None, :], d[:, None, :]]
        size = args[which].shape[-1]
        steps = 1e-6 * np.maximum(1.0, np.abs(args[which])) * np.eye(size)  # (K, size, size): one step per column
        plus, minus = list(args), list(args)
        plus[which], minus[which] = args[which] + steps, args[which] - steps
        fd = (model.rhs(*plus, es, **p) - model.rhs(*minus, es, **p)) / (2 * np.diagonal(steps, axis1=-2, axis2=-1))[..., None]
        np.testing.assert_allclose(J, np.swapaxes(fd, -1, -2), rtol=1e-6, atol=1e-6 * np.abs(J).max())


def test_element_laws_are_the_closed_forms(asymmetric):
    model, _, _ = asymmetric
    p = base_values("absorber")
    nl = model.nonlinear
    values = nl.defaults
    es = static_deflections(model, **p)
    J = nl.J
    at = {name: j for j, name in enumerate(nl.names)}
    pen = np.linspace(0.0, 0.05, 11)
    e = np.zeros((pen.size, J))
    e[:, at["bump_stop"]] = -values["gap_bump"] - pen
    e[:, at["rebound_stop"]] = values["gap_rebound"] + pen
    phi, de, _ = model.element_forces(e, np.zeros((pen.size, J)), es, **p)
    k, k3 = values["k_bump"], values["k3_bump"]
    np.testing.assert_allclose(phi[:, at["bump_stop"]], k * pen + k3 * pen**3, rtol=1e-14)
    np.testing.assert_allclose(phi[:, at["rebound_stop"]], -values["k_rebound"] * pen, rtol=1e-14)
    np.testing.assert_allclose(de[1:, at["bump_stop"]], -(k + 3 * k3 * pen[1:] ** 2), rtol=1e-14)
    # the tyre: its total force on the wheel -kp (e_static + e) + phi is never negative (it pushes only)
    tyre = at["kp"]
    e = np.zeros((401, J))
    e[:, tyre] = np.linspace(-0.1, 0.1, 401)
    phi = model.element_forces(e, np.zeros_like(e), es, **p)[0][:, tyre]
    total = -p["kp"] * (es[tyre] + e[:, tyre]) + phi
    assert (total >= 0).all()
    np.testing.assert_allclose(total, np.maximum(-p["kp"] * (es[tyre] + e[:, tyre]), 0), atol=1e-9)
    # the asymmetric damper: total slopes -c_r in rebound, -c_c in compression
    damper = at["c"]
    v = np.zeros((2, J))
    v[:, damper] = (0.3, -0.3)
    phi, _, dv = model.element_forces(np.zeros((2, J)), v, es, **p)
    np.testing.assert_allclose(-p["c"] + dv[:, damper], (-values["c_r"], -values["c_c"]), rtol=1e-14)
    np.testing.assert_allclose(-p["c"] * v[:, damper] + phi[:, damper], (-values["c_r"] * 0.3, values["c_c"] * 0.3))


def test_element_matrices_are_an_actuators_columns_and_the_outputs_rows():
    for name, pairs in (("absorber", {"d_stroke_bump": ("u", "absorber_stroke", "actuator_velocity"),
                                      "bump_stop": (None, "suspension_stroke", None),
                                      "kp": (None, "tyre_deflection", None)}),
                        ("active_suspension", {"rebound_stop": ("u", "suspension_stroke", "actuator_velocity")}),
                        ("full_car_absorbers", {"dfl_stroke_rebound": ("ufl", "absorber_stroke_fl",
                                                                       "actuator_velocity_fl"),
                                                "bump_rr": (None, "stroke_rr", None),
                                                "ktfr": (None, "tyre_fr", None)})):
        model = av.load_model(name)
        p = base_values(name)
        _, _, B2 = model.state_space(**p)
        C, D = model.output_matrices(**p)
        Bf, Df, Ce, Cv, Dv = model.nonlinear_matrices(**p)
        A = model.state_space(**p)[0]
        for element, (actuator, deflection, rate) in pairs.items():
            j = model.nonlinear.names.index(element)
            np.testing.assert_array_equal(Ce[j], C[model.output_index(deflection)])
            if actuator is not None:
                np.testing.assert_array_equal(Bf[:, j], B2[:, model.controls.index(actuator)])
                forces = [i for i, unit in enumerate(model.output_units) if unit == "N"]  # u itself, not phi
                np.testing.assert_array_equal(np.delete(Df[:, j], forces), np.delete(D[:, model.controls.index(actuator)], forces))
                assert not Df[forces, j].any()
                np.testing.assert_array_equal(Cv[j], C[model.output_index(rate)])
                assert not Dv[j].any()
        # an element's rate is the rate of its deflection: Cv x + Dv d = Ce (A x + B1 d)
        B1 = model.state_space(**p)[1]
        np.testing.assert_allclose(Cv, Ce @ A, atol=1e-12 * np.abs(Ce @ A).max())
        np.testing.assert_allclose(Dv, Ce @ B1, atol=1e-12)


def test_tyre_and_suspension_sag_under_gravity_are_the_hand_formulas():
    p = base_values("absorber")
    model = av.load_model("absorber")
    es = static_deflections(model, **p)
    at = model.nonlinear.names.index
    np.testing.assert_allclose(es[at("kp")], -G * (p["ms"] + p["mn"] + p["md"]) / p["kp"], rtol=1e-12)
    np.testing.assert_allclose(es[at("bump_stop")], -G * (p["ms"] + p["md"]) / p["k"], rtol=1e-12)
    np.testing.assert_allclose(es[at("d_stroke_bump")], -G * p["md"] / p["kd"], rtol=1e-12)


def test_batches_broadcast_states_against_parameters():
    model = av.load_model("absorber")
    p = base_values("absorber")
    batch = {k: v * np.array([1.0, 1.1, 0.9]) for k, v in p.items()}
    es = static_deflections(model, **batch)
    assert es.shape == (3, model.nonlinear.J)
    x, u, d = _state(model, np.random.default_rng(9), 0.1, (5, 1))
    f = model.rhs(x, u, d, es, **batch)
    assert f.shape == (5, 3, model.n)
    for i in range(3):
        one = {k: v[i] for k, v in batch.items()}
        np.testing.assert_allclose(f[:, i], model.rhs(x[:, 0], u[:, 0], d[:, 0], es[i], **one), rtol=1e-14)
    assert [a.shape for a in model.rhs_jacobian(x, u, d, es, **batch)] == [(5, 3, 6, 6), (5, 3, 6, 1), (5, 3, 6, 1)]


def test_missing_nonlinear_parameters_take_the_documented_defaults():
    model = av.load_model("absorber")
    p = base_values("absorber")
    es = static_deflections(model, **p)
    e = np.full(model.nonlinear.J, -0.2)
    stiffer = model.element_forces(e, 0 * e, es, **p, k_bump=5e5)[0]
    default = model.element_forces(e, 0 * e, es, **p)[0]
    explicit = model.element_forces(e, 0 * e, es, **p, **model.nonlinear.defaults)[0]
    assert np.array_equal(default, explicit) and stiffer[0] > default[0]
    assert model.nonlinear.defaults["gap_bump"] == 0.08 and model.nonlinear.semi_active == (("u", "cd", "cd_min", "cd_max"),)


def test_a_module_generated_before_the_nonlinear_model_has_no_elements():
    shipped = av.load_model("absorber").module
    module = types.ModuleType("old_absorber")
    for name in dir(shipped):
        if name not in av.vehicle.models.contract.NONLINEAR:
            setattr(module, name, getattr(shipped, name))
    model = Model(module)
    assert model.nonlinear == NonlinearElements() and model.nonlinear.J == 0
    with pytest.raises(AttributeError, match="generated before rhs"):
        model.rhs(np.zeros(6), np.zeros(1), np.zeros(1), np.zeros(0), **base_values("absorber"))


def test_rendering_a_layout_with_limits_is_deterministic(asymmetric):
    _, first, layout = asymmetric
    assert render_model(layout, b"asymmetric").text == first.text


def test_bound_element_laws_without_members_or_derivatives_are_the_element_functions(asymmetric):
    # members=None is every design of the batch in order, derivatives=False phi alone: both the same
    # numbers as the checked element_forces / element_events, per design and in the laws' own order
    model, _, _ = asymmetric
    rng = np.random.default_rng(7)
    p = base_values("absorber")
    nl = model.nonlinear
    S = 6
    values = {k: np.full(S, v) for k, v in p.items()} | dict(nl.defaults)
    values["gap_bump"] = np.linspace(0.02, 0.08, S)
    values["c_c"] = np.linspace(1000.0, 2500.0, S)
    forces, events = model.element_laws(**values)
    es = np.tile(static_deflections(model, **p), (S, 1))
    e, v = rng.normal(size=(S, nl.J)) * 0.06, rng.normal(size=(S, nl.J)) * 0.5
    phi, de, dv = model.element_forces(e, v, es, **values)
    lone = forces(e, v, es, None, False)
    assert lone[1] is None and lone[2] is None
    np.testing.assert_allclose(lone[0], phi, rtol=1e-14, atol=1e-9)
    for got, want in zip(forces(e, v, es, np.arange(S)), (phi, de, dv)):
        np.testing.assert_allclose(got, want, rtol=1e-14, atol=1e-9)
    back = np.arange(S)[::-1].copy()  # rows of other designs: the members' parameters are gathered
    np.testing.assert_allclose(forces(e[back], v[back], es[back], back, False)[0], phi[back], rtol=1e-14, atol=1e-9)
    np.testing.assert_allclose(events(e, v, es, None), model.element_events(e, v, es, **values), rtol=1e-14)
    np.testing.assert_allclose(events(e[back], v[back], es[back], back), model.element_events(e, v, es, **values)[back],
                               rtol=1e-14)
