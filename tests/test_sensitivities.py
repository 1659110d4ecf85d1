"""The generated partial derivatives of A, B1, B2, C, D, Q, N, R.

Two independent routes for every catalogue model at random valid
parameters: the complex step of the generated base functions (the same
printed code run on complex input, exact to rounding: Squire and Trapp 1998)
and central finite differences of them; and closed forms where they exist
(d Q / d rho_i = c_i' c_i).
"""

from functools import lru_cache

import numpy as np
import pytest

import avabsorber as av
from helpers import base_values

SEED = 12
FUNCTIONS = (("state_space", "state_space_derivatives"), ("outputs", "outputs_derivatives"),
             ("cost", "cost_derivatives"))


@lru_cache(maxsize=None)
def _values(name, shape=(3,)):
    """Base values x U(0.7, 1.4), weights U(0.5, 2) times a scale, as a batch of ``shape``."""
    rng = np.random.default_rng(SEED)
    model = av.load_model(name)
    values = {p: v * rng.uniform(0.7, 1.4, shape) for p, v in base_values(name).items()}
    values.update({w: rng.uniform(0.5, 2.0, shape) * 10.0 ** rng.integers(-5, 5) for w in model.weights})
    return model, values


def _names(model, function):
    return model.parameters + (model.weights if function == "cost" else ())


def _arguments(model, function, values):
    return {n: values[n] for n in _names(model, function)}


class _ComplexNumpy:
    """numpy, but buffers are complex: the generated code evaluated at complex points."""

    def __getattr__(self, name):
        return getattr(np, name)

    @staticmethod
    def zeros(shape):
        return np.zeros(shape, dtype=complex)


def _complex_step(model, function, values, monkeypatch, h=1e-30):
    """d M / d p for every matrix M of ``function`` by the complex step, stacked (*S, P, rows, cols)."""
    module = model.module
    args = _arguments(model, function, values)
    with monkeypatch.context() as m:
        # The public check refuses complex input (rightly); the printed arithmetic is analytic.
        m.setattr(module, "_batch", lambda rules, names, given: (
            [np.asarray(v, dtype=complex) for v in given], np.broadcast_shapes(*(np.shape(v) for v in given))))
        m.setattr(module, "_numpy", _ComplexNumpy())
        columns = []
        for p in _names(model, function):
            step = h * np.abs(args[p])
            columns.append([r.imag / step[..., None, None]
                            for r in getattr(module, function)(**{**args, p: args[p] + 1j * step})])
    return [np.stack([c[i] for c in columns], axis=-3) for i in range(len(columns[0]))]


def _central(model, function, values, rel=1e-6):
    module = model.module
    args = _arguments(model, function, values)
    columns = []
    for p in _names(model, function):
        step = rel * np.abs(args[p])
        up = getattr(module, function)(**{**args, p: args[p] + step})
        down = getattr(module, function)(**{**args, p: args[p] - step})
        columns.append([(a - b) / (2 * step[..., None, None]) for a, b in zip(up, down)])
    return [np.stack([c[i] for c in columns], axis=-3) for i in range(len(columns[0]))]


def _relative(model, function, values, got, expected):
    """Largest error of p_k * dM/dp_k, relative to the largest entry of M: units-free, per matrix M."""
    args = _arguments(model, function, values)
    scales = np.stack([np.asarray(args[n]) for n in _names(model, function)], axis=-1)[..., None, None]
    worst = 0.0
    for g, e, M in zip(got, expected, getattr(model.module, function)(**args)):
        size = np.abs(M).max(axis=(-2, -1), initial=0.0)[..., None, None, None]
        error = np.abs(scales * (g - e)) / np.where(size > 0, size, 1.0)
        worst = max(worst, float(error.max(initial=0.0)))
    return worst


@pytest.mark.parametrize("function,derivative", FUNCTIONS)
@pytest.mark.parametrize("name", av.catalogue())
def test_derivatives_equal_the_complex_step_of_the_generated_functions(name, function, derivative,
                                                                       monkeypatch):
    model, values = _values(name)
    got = getattr(model.module, derivative)(**_arguments(model, function, values))
    expected = _complex_step(model, function, values, monkeypatch)
    P = len(_names(model, function))
    assert all(g.shape == e.shape and g.shape[:2] == (3, P) for g, e in zip(got, expected))
    assert _relative(model, function, values, got, expected) < 1e-13


@pytest.mark.parametrize("name", ["absorber", "series_inerter", "half_car_absorbers", "full_car"])
def test_derivatives_agree_with_central_differences(name):
    """A second, cruder route (no complex arithmetic): truncation error ~ (1e-6)^2, rounding ~ 1e-10."""
    model, values = _values(name)
    for function, derivative in FUNCTIONS:
        got = getattr(model.module, derivative)(**_arguments(model, function, values))
        assert _relative(model, function, values, got, _central(model, function, values)) < 1e-8, function


@pytest.mark.parametrize("name", ["absorber", "inerter_suspension", "full_car_absorbers"])
def test_weight_derivatives_are_the_outer_products_of_the_outputs_rows(name):
    """J = sum_i rho_i y_i^2 with y = C x + D u: d Q / d rho_i = c_i' c_i, d N = c_i' d_i, d R = d_i' d_i."""
    model, values = _values(name)
    params = {p: values[p] for p in model.parameters}
    C, D = model.output_matrices(**params)
    dQ, dN, dR = model.cost_derivatives(wrt=model.weights, **params,
                                        **{w: values[w] for w in model.weights})
    terms = dict(model.cost_terms)
    for k, w in enumerate(model.weights):
        rows = [model.output_index(o) for o, term in terms.items() if term == w]
        c, d = C[..., rows, :], D[..., rows, :]
        np.testing.assert_allclose(dQ[:, k], np.swapaxes(c, -1, -2) @ c, rtol=1e-13, atol=1e-300)
        np.testing.assert_allclose(dN[:, k], np.swapaxes(c, -1, -2) @ d, rtol=1e-13, atol=1e-300)
        np.testing.assert_allclose(dR[:, k], np.swapaxes(d, -1, -2) @ d, rtol=1e-13, atol=1e-300)


@pytest.mark.parametrize("name", ["absorber", "series_inerter", "full_car_absorbers"])
def test_a_subset_in_any_order_is_those_slices_of_the_full_result(name):
    model, values = _values(name)
    params = {p: values[p] for p in model.parameters}
    full = model.state_space_derivatives(**params)
    rng = np.random.default_rng(SEED)
    wrt = tuple(rng.permutation(model.parameters)[:3])
    part = model.state_space_derivatives(wrt=list(wrt), **params)
    for f, s in zip(full, part):
        np.testing.assert_array_equal(s, f[:, [model.parameters.index(p) for p in wrt]])
    one = model.output_derivatives(wrt=wrt[0], **params)
    assert all(d.shape[1] == 1 for d in one)
    empty = model.cost_derivatives(wrt=(), **params, **{w: values[w] for w in model.weights})
    assert all(d.shape[1] == 0 for d in empty)


def test_derivatives_broadcast_like_the_base_functions():
    model, values = _values("absorber", shape=())
    args = dict(values)
    args["c"] = np.linspace(500.0, 3000.0, 4)[:, None]
    args["kd"] = np.linspace(1e3, 2e3, 3)
    params = {p: args[p] for p in model.parameters}
    dA, dB1, dB2 = model.state_space_derivatives(**params)
    P = len(model.parameters)
    assert dA.shape == (4, 3, P, 6, 6) and dB1.shape == (4, 3, P, 6, 1) and dB2.shape == (4, 3, P, 6, 1)
    member = {p: (v[2, 0] if p == "c" else v[1] if p == "kd" else v) for p, v in params.items()}
    np.testing.assert_array_equal(dA[2, 1], model.state_space_derivatives(**member)[0])
    scalar = model.state_space_derivatives(**{p: float(v) for p, v in member.items()})
    assert scalar[0].shape == (P, 6, 6)


def test_a_layout_parameter_named_wrt_is_refused():
    from avabsorber.derive.codegen import render_model
    from avabsorber.derive.layout import Acceleration, Body, Damper, Layout, LayoutError, Road, Spring

    layout = Layout(name="q", bodies=(Body("s", "wrt", "k"),), roads=(Road("road"),),
                    elements=(Spring("k", "s", "road", "k"), Damper("c", "s", "road", "c")),
                    outputs=(Acceleration("acc", "s"),), cost=(("acc", 1),))
    with pytest.raises(LayoutError, match="'wrt' is a name the generated code uses"):
        render_model(layout, b"")


@pytest.fixture(scope="module")
def coupled_chain(tmp_path_factory):
    """A 4-body chain with inerters b_i - b_(i-2): M couples the bodies, so G = M^-1 F is solved numerically."""
    from avabsorber.derive.codegen import render_model
    from avabsorber.derive.layout import Acceleration, Body, Damper, Deflection, Inerter, Layout, Road, Spring

    bodies, elements = [], []
    for i in range(4):
        parent = "road" if i == 0 else f"b{i - 1}"
        bodies.append(Body(f"b{i}", f"m{i}", f"k{i}"))
        elements += [Spring(f"k{i}", f"b{i}", parent, f"k{i}"), Damper(f"c{i}", f"b{i}", parent, f"c{i}")]
        if i >= 2:
            elements.append(Inerter(f"i{i}", f"b{i}", f"b{i - 2}", f"b{i}x"))
    layout = Layout(name="chain4", bodies=tuple(bodies), roads=(Road("road"),), elements=tuple(elements),
                    outputs=(Acceleration("top", "b3"), Deflection("tyre", "b0", "road")),
                    cost=(("top", 1), ("tyre", "rho")))
    f = render_model(layout, b"chain4")
    path = tmp_path_factory.mktemp("chain") / f.name
    path.write_text(f.text)
    model = av.load_model(path)
    assert "_derivative_solve" in f.text  # the chain rule through M G = F is what is tested
    rng = np.random.default_rng(SEED)
    values = {p: rng.uniform(0.5, 2.0, (3,)) * (1e3 if p.startswith("k") else 50.0 if p.startswith("c") else 20.0)
              for p in model.parameters}
    values["rho"] = rng.uniform(0.5, 2.0, (3,))
    return model, values


@pytest.mark.parametrize("function,derivative", FUNCTIONS)
def test_derivatives_of_bodies_coupled_by_inerters_equal_the_complex_step(coupled_chain, function, derivative,
                                                                           monkeypatch):
    model, values = coupled_chain
    got = getattr(model.module, derivative)(**_arguments(model, function, values))
    assert _relative(model, function, values, got, _complex_step(model, function, values, monkeypatch)) < 1e-13
    part = getattr(model.module, derivative)(**_arguments(model, function, values), wrt=["b3x", "m0"])
    names = _names(model, function)
    for g, s in zip(got, part):
        np.testing.assert_array_equal(s, g[:, [names.index("b3x"), names.index("m0")]])
