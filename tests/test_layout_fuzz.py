"""Random layouts: valid ones derive, agree with Lagrange and a numeric Newton assembly; invalid ones are refused.

Hypothesis draws layouts of 1 to 6 bodies on 1 or 2 roads with springs,
dampers, inerters (also across branches, the case that once hung the
derivation), actuators, up to two two-terminal networks through massless
nodes (inerter-damper, Maxwell, series springs, dampers or inerters, a mount
spring in series with an inerter and a damper) and one or several outputs.
Layouts with nodes are checked instead against the Lagrange route's
generalised matrices and against Newton's law in the frequency domain
(tests/derive_newton.py: one force balance per node, no states chosen).  Each valid layout must
derive (a watchdog alarm fails the test if one takes more than 10 s), its
mass and force matrices must equal the Lagrange route's exactly, and the
rendered module's matrices must equal an independent numpy assembly
(tests/derive_newton.py) at random parameters.  Each invalid layout (one
defect drawn from a list) must be refused with a LayoutError.  The runs are
derandomized, so CI sees the same examples every time.
"""

import contextlib
import signal

import numpy as np
import pytest
import sympy as sp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from avabsorber.derive.codegen import render_model
from avabsorber.derive.equations import derive_model
from avabsorber.derive.lagrange import generalised_lagrange, lagrange_matrices, state_space_lagrange
from avabsorber.derive.layout import (
    Acceleration, Actuator, ActuatorForce, Body, Damper, Deflection, Inerter, Layout, LayoutError, Node,
    RelativeVelocity, Road, Spring,
)

from derive_newton import descriptor_response, newton_matrices

FUZZ = settings(max_examples=14, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
FUZZ_INVALID = settings(FUZZ, max_examples=40)
SECONDS_PER_LAYOUT = 10


@st.composite
def layout_parts(draw):
    """The parts of a random valid layout, as a dict of Layout keyword arguments."""
    nb = draw(st.integers(1, 6))
    nr = draw(st.integers(1, min(2, nb)))
    roads = [Road(f"r{j}", f"h{j}", f"d{j}") for j in range(nr)]
    root, bodies, elements = {f"r{j}": f"r{j}" for j in range(nr)}, [], []
    for i in range(nb):
        parent = f"r{i}" if i < nr else draw(
            st.sampled_from([f"r{j}" for j in range(nr)] + [f"b{k}" for k in range(i)]))
        root[f"b{i}"] = root[parent]
        # a body hangs from a spring, or (from another body) from a damper
        if parent.startswith("b") and draw(st.booleans()):
            elements.append(Damper(f"h{i}x", f"b{i}", parent, f"c{i}"))
        else:
            elements.append(Spring(f"h{i}x", f"b{i}", parent, f"k{i}"))
        bodies.append(Body(f"b{i}", f"m{i}", f"h{i}x"))
    names = [b.name for b in bodies]
    same_root = [(a, b) for a in names for b in names + [r.name for r in roads]
                 if a != b and root[a] == root[b]]
    between_bodies = [(a, b) for a, b in same_root if b in names]
    for k in range(draw(st.integers(0, 5))):
        kind = draw(st.sampled_from(["spring", "damper", "inerter", "inerter", "actuator"]))
        pool = same_root if kind in ("spring", "actuator") else between_bodies
        if not pool:
            continue
        a, b = draw(st.sampled_from(pool))
        elements.append({"spring": lambda: Spring(f"e{k}", a, b, f"ke{k}"),
                         "damper": lambda: Damper(f"e{k}", a, b, f"ce{k}"),
                         "inerter": lambda: Inerter(f"e{k}", a, b, f"be{k}"),
                         "actuator": lambda: Actuator(f"e{k}", a, b)}[kind]())
    nodes, node_outputs = _networks(draw, same_root, between_bodies, elements, names)
    actuators = [e.name for e in elements if isinstance(e, Actuator)]
    candidates = [Acceleration(f"acc_{b}", b) for b in names] + node_outputs
    candidates += [Deflection(f"def_{a}_{b}", a, b) for a, b in same_root]
    candidates += [RelativeVelocity(f"vel_{a}_{b}", a, b) for a, b in between_bodies]
    candidates += [ActuatorForce(f"force_{u}", u) for u in actuators]
    outputs = draw(st.lists(st.sampled_from(candidates), min_size=1, max_size=4,
                            unique_by=lambda o: o.name))
    cost = []
    for j, o in enumerate(outputs):
        w = draw(st.sampled_from([None, 1, 2.5, f"w{j}"]))
        if w is not None:
            cost.append((o.name, w))
    return dict(name="fuzz", bodies=tuple(bodies), roads=tuple(roads), elements=tuple(elements),
                outputs=tuple(outputs), cost=tuple(cost), nodes=tuple(nodes))


# Two-terminal networks a - node - b: (elements from a to t and t to b, position state, velocity).
_NETWORKS = {
    "inerter_damper": (lambda j, a, t, b: (Inerter(f"n{j}b", a, t, f"bn{j}"), Damper(f"n{j}c", t, b, f"cn{j}")),
                       False, True),
    "maxwell": (lambda j, a, t, b: (Spring(f"n{j}k", a, t, f"kn{j}"), Damper(f"n{j}c", t, b, f"cn{j}")),
                True, True),
    "springs": (lambda j, a, t, b: (Spring(f"n{j}k", a, t, f"kn{j}"), Spring(f"n{j}q", t, b, f"qn{j}")),
                False, False),
    "dampers": (lambda j, a, t, b: (Damper(f"n{j}c", a, t, f"cn{j}"), Damper(f"n{j}d", t, b, f"dn{j}")),
                False, True),
    "inerters": (lambda j, a, t, b: (Inerter(f"n{j}b", a, t, f"bn{j}"), Inerter(f"n{j}e", t, b, f"en{j}")),
                 False, False),
    "mount": (lambda j, a, t, b: (Spring(f"n{j}k", a, t, f"kn{j}"), Inerter(f"n{j}b", t, b, f"bn{j}"),
                                  Damper(f"n{j}c", t, b, f"cn{j}")), True, True),
}
_INERTER_AT_B = ("inerters", "mount")
# A damper at the road end with no spring in the path (dampers in series, or an inerter then a
# damper) passes the road velocity straight to the body's force: its acceleration would have an
# infinite variance and is refused, so, like a single damper, these go between bodies.
_BETWEEN_BODIES = _INERTER_AT_B + ("dampers", "inerter_damper")


def _networks(draw, same_root, between_bodies, elements, names):
    """Up to two networks through massless nodes, appended to ``elements``; their nodes and outputs."""
    nodes, outputs = [], []
    for j in range(draw(st.integers(0, 2))):
        kind = draw(st.sampled_from(sorted(_NETWORKS)))
        pool = between_bodies if kind in _BETWEEN_BODIES else same_root
        if not pool:
            continue
        a, b = draw(st.sampled_from(pool))
        make, position, velocity = _NETWORKS[kind]
        t = f"t{j}"
        elements.extend(make(j, a, t, b))
        nodes.append(Node(t, hangs_from=f"n{j}k" if position else ""))
        if kind != "dampers" and kind != "inerter_damper" and kind != "inerters":
            outputs.append(Deflection(f"def_{t}", t, b))
        if velocity and b in names:  # to a road the node's velocity would carry the road velocity
            outputs.append(RelativeVelocity(f"vel_{t}", t, b))
    return nodes, outputs


def _alarm(signum, frame):
    raise TimeoutError(f"a layout took more than {SECONDS_PER_LAYOUT} s to derive")


@contextlib.contextmanager
def watchdog():
    """Fail a derivation that hangs: SIGALRM after SECONDS_PER_LAYOUT (not a timing assertion)."""
    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(SECONDS_PER_LAYOUT)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def _values(layout, seed):
    rng = np.random.default_rng(seed)
    scale = {"mass": 50.0, "stiffness": 2e4, "damping": 500.0, "inertance": 20.0}
    kinds = layout.parameter_kinds()
    values = {p: scale[kinds[p]] * rng.uniform(0.5, 2.0) for p in layout.parameters()}
    values.update({w: rng.uniform(0.5, 2.0) for w in layout.weights()})
    return values


def _render(layout):
    """``render_model(layout)``'s text and the model it derived (caught on its way to the template:
    one derivation, not a second one beside the render's)."""
    from avabsorber.derive import codegen

    models = []

    def spy(value):
        model = derive_model(value)
        if value == layout:  # not the probe layouts of the first reserved_names()
            models.append(model)
        return model

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(codegen, "derive_model", spy)
        text = render_model(layout, b"fuzz").text
    (model,) = models
    return text, model


@FUZZ
@given(parts=layout_parts(), seed=st.integers(0, 2**32 - 1))
def test_random_valid_layouts_derive_and_agree(parts, seed):
    layout = Layout(**parts)
    if layout.nodes:
        return _check_nodes_layout(layout, seed)
    with watchdog():
        text, model = _render(layout)
        matrices = lagrange_matrices(layout)
    M, F, _ = matrices
    assert (M - model.mass_matrix).applyfunc(sp.expand) == sp.zeros(*M.shape)
    assert (F - model.forcing).applyfunc(sp.expand) == sp.zeros(*F.shape)
    namespace = {}
    exec(compile(text, "<fuzz>", "exec"), namespace)
    values = _values(layout, seed)
    params = {p: values[p] for p in layout.parameters()}
    got = dict(zip(("A", "B1", "B2"), namespace["state_space"](**params)))
    got.update(zip(("C", "D"), namespace["outputs"](**params)))
    got.update(zip(("Q", "N", "R"), namespace["cost"](**values)))
    expected = newton_matrices(layout, values)
    for key, value in got.items():
        scale = np.abs(expected[key]).max(initial=1.0)
        np.testing.assert_allclose(value, expected[key], rtol=1e-9, atol=1e-11 * scale, err_msg=key)
    A_lagrange, B1_lagrange, _ = state_space_lagrange(layout, params, matrices)
    np.testing.assert_allclose(A_lagrange, expected["A"], rtol=1e-9, atol=1e-11 * np.abs(expected["A"]).max())
    np.testing.assert_allclose(B1_lagrange, expected["B1"], rtol=1e-9, atol=1e-11)


def _check_nodes_layout(layout, seed):
    """Generalised matrices equal Lagrange's; the module's response equals Newton's law with node balances."""
    with watchdog():
        text, model = _render(layout)
        ours, theirs = model.generalised, generalised_lagrange(layout)
    for key in ours:
        assert (ours[key] - theirs[key]).applyfunc(sp.expand) == sp.zeros(*ours[key].shape), key
    namespace = {}
    exec(compile(text, "<fuzz>", "exec"), namespace)
    values = _values(layout, seed)
    params = {p: values[p] for p in layout.parameters()}
    A, B1, B2 = namespace["state_space"](**params)
    C, D = namespace["outputs"](**params)
    s = 1j * np.array([0.7, 7.0, 70.0])
    B = np.hstack([B1, B2])
    DD = np.hstack([np.zeros((C.shape[0], B1.shape[1])), D])
    got = np.array([C @ np.linalg.solve(sk * np.eye(A.shape[0]) - A, B) + DD for sk in s])
    expected = descriptor_response(layout, values, s)
    scale = np.abs(expected).max(axis=(0, 2), keepdims=True) + 1e-300
    np.testing.assert_allclose(got / scale, expected / scale, rtol=0, atol=1e-9)
    roles = layout.node_roles()
    assert A.shape[0] == 2 * len(layout.bodies) + sum(r.position + r.velocity for r in roles.values())


def _replace(items, index, **change):
    items = list(items)
    old = items[index]
    items[index] = type(old)(**{**old.__dict__, **change})
    return tuple(items)


def _loop(p):
    bodies = p["bodies"] + (Body("la", "mla", "kl1"), Body("lb", "mlb", "kl2"))
    elements = p["elements"] + (Spring("kl1", "la", "lb", "kl1"), Spring("kl2", "lb", "la", "kl2"),
                                Spring("kl3", "la", p["roads"][0].name, "kl3"))
    return {**p, "bodies": bodies, "elements": elements}


def _across_roads(p):
    roads = p["roads"] + (Road("rx", "hx", "dx"),)
    bodies = p["bodies"] + (Body("bx", "mbx", "kx"),)
    elements = p["elements"] + (Spring("kx", "bx", "rx", "kx"), Spring("kxy", "bx", "b0", "kxy"))
    return {**p, "roads": roads, "bodies": bodies, "elements": elements}


def _hang_from_inerter(p):
    bodies = p["bodies"] + (Body("bi", "mbi", "ei"),)
    elements = p["elements"] + (Inerter("ei", "bi", "b0", "bei"),)
    return {**p, "bodies": bodies, "elements": elements}


def _between_roads(p):
    roads = p["roads"] + (Road("rx", "hx", "dx"), Road("ry", "hy", "dy"))
    bodies = p["bodies"] + (Body("bx", "mbx", "kx"), Body("by", "mby", "ky"))
    elements = p["elements"] + (Spring("kx", "bx", "rx", "kx"), Spring("ky", "by", "ry", "ky"),
                                Damper("cxy", "rx", "ry", "cxy"))
    return {**p, "roads": roads, "bodies": bodies, "elements": elements}


def _hang_from_actuator(p):
    bodies = p["bodies"] + (Body("ba", "mba", "ua"),)
    elements = p["elements"] + (Actuator("ua", "ba", "b0"),)
    return {**p, "bodies": bodies, "elements": elements}


def _with_node(p, elements, node=None, outputs=None, bodies=()):
    """``p`` with a massless node ``tz`` (or ``node``) and ``elements``; optionally other outputs or extra bodies."""
    out = {**p, "nodes": p.get("nodes", ()) + ((node or Node("tz")),), "elements": p["elements"] + elements,
           "bodies": p["bodies"] + bodies}
    if outputs is not None:
        out.update(outputs=outputs, cost=())
    return out


def _road(p):
    return p["roads"][0].name


# Massless nodes: refused kinds (layout.py's docstring says what is valid).
NODE_DEFECTS = {
    "dangling node": lambda p: _with_node(p, (Spring("ez1", "b0", "tz", "kz1"),)),
    "node with actuators only": lambda p: _with_node(p, (Actuator("ez1", "b0", "tz"), Actuator("ez2", "tz", _road(p)))),
    "damper-only nodes joined to no part outside": lambda p: _with_node(
        _with_node(p, (Damper("ez1", "tz", "tz2", "cz1"), Damper("ez2", "tz2", "tz", "cz2"))),
        (), node=Node("tz2")),
    "inerter nodes joined to no body": lambda p: _with_node(
        _with_node(p, (Inerter("ez1", "tz", "tz2", "bz1"), Damper("ez2", "tz", "b0", "cz2"),
                       Damper("ez3", "tz2", "b0", "cz3"))), (), node=Node("tz2")),
    "node position without hangs_from": lambda p: _with_node(
        p, (Spring("ez1", "b0", "tz", "kz1"), Damper("ez2", "tz", _road(p), "cz2"))),
    "hangs_from on a node without position": lambda p: _with_node(
        p, (Damper("ez1", "b0", "tz", "cz1"), Damper("ez2", "tz", _road(p), "cz2")), node=Node("tz", "ez1")),
    "node hangs from its inerter": lambda p: _with_node(
        p, (Spring("ez1", "b0", "tz", "kz1"), Inerter("ez2", "tz", "b0", "bz2")), node=Node("tz", "ez2")),
    "body hangs from an eliminated node": lambda p: _with_node(
        p, (Spring("ez1", "bz", "tz", "kz1"), Spring("ez2", "tz", "b0", "kz2")),
        bodies=(Body("bz", "mz", "ez1"),)),
    "deflection at a node without position": lambda p: _with_node(
        p, (Damper("ez1", "b0", "tz", "cz1"), Damper("ez2", "tz", _road(p), "cz2")),
        outputs=(Deflection("dz", "tz", "b0"),)),
    "velocity at an eliminated node": lambda p: _with_node(
        p, (Spring("ez1", "b0", "tz", "kz1"), Spring("ez2", "tz", _road(p), "kz2")),
        outputs=(RelativeVelocity("vz", "tz", "b0"),)),
    "node named like a body": lambda p: _with_node(
        p, (Spring("ez1", "b0", _road(p), "kz1"), Spring("ez2", "b0", _road(p), "kz2")), node=Node("b0")),
    "inerter from a node to a road": lambda p: _with_node(
        p, (Damper("ez1", "b0", "tz", "cz1"), Inerter("ez2", "tz", _road(p), "bz2"))),
}

DEFECTS = {
    "unknown node": lambda p: {**p, "elements": _replace(p["elements"], 0, b="nowhere")},
    "duplicate element": lambda p: {**p, "elements": p["elements"] + (Spring(p["elements"][0].name, "b0", p["roads"][0].name, "kdup"),)},
    "duplicate symbol": lambda p: {**p, "bodies": p["bodies"] + (Body("bz", "kz", "kz"),),
                                   "elements": p["elements"] + (Spring("kz", "bz", "b0", "kz"),)},
    "bad identifier": lambda p: {**p, "bodies": _replace(p["bodies"], 0, mass="m-0")},
    "leading digit": lambda p: {**p, "bodies": _replace(p["bodies"], 0, mass="0m")},
    "newline in name": lambda p: {**p, "bodies": _replace(p["bodies"], 0, mass="m0\nimport os")},
    "keyword": lambda p: {**p, "bodies": _replace(p["bodies"], 0, mass="lambda")},
    "private name": lambda p: {**p, "bodies": _replace(p["bodies"], 0, mass="_m0")},
    "private weight": lambda p: {**p, "cost": ((p["outputs"][0].name, "_w"),)},
    "loop": _loop,
    "infinite weight": lambda p: {**p, "cost": ((p["outputs"][0].name, float("inf")),)},
    "nan weight": lambda p: {**p, "cost": ((p["outputs"][0].name, float("nan")),)},
    "huge int weight": lambda p: {**p, "cost": ((p["outputs"][0].name, 10**400),)},
    "bool weight": lambda p: {**p, "cost": ((p["outputs"][0].name, True),)},
    "negative weight": lambda p: {**p, "cost": ((p["outputs"][0].name, -1.0),)},
    "hangs from inerter": _hang_from_inerter,
    "no outputs": lambda p: {**p, "outputs": (), "cost": ()},
    "across road trees": _across_roads,
    "quote in description": lambda p: {**p, "bodies": _replace(p["bodies"], 0, description='a"""b')},
    "newline in description": lambda p: {**p, "description": "one\ntwo"},
    "unknown hangs_from": lambda p: {**p, "bodies": _replace(p["bodies"], 0, hangs_from="nothing")},
    "unknown output body": lambda p: {**p, "outputs": (Acceleration("acc_x", "nobody"),), "cost": ()},
    "inerter on road": lambda p: {**p, "elements": p["elements"] + (Inerter("eroad", "b0", p["roads"][0].name, "broad"),)},
    "duplicate cost term": lambda p: {**p, "cost": ((p["outputs"][0].name, 1), (p["outputs"][0].name, 1))},
    "unused road": lambda p: {**p, "roads": p["roads"] + (Road("rfree", "hfree", "dfree"),)},
    # elements between roads, module names, names that differ in case only
    "element between roads": _between_roads,
    "hangs from actuator": _hang_from_actuator,
    "self-loop": lambda p: {**p, "elements": p["elements"] + (Spring("eloop", "b0", "b0", "kloop"),)},
    "zero bodies": lambda p: {**p, "bodies": ()},
    "duplicate element across kinds": lambda p: {**p, "elements": p["elements"] + (Damper(p["elements"][0].name, "b0", p["roads"][0].name, "cdup"),)},
    "weight named like a parameter": lambda p: {**p, "cost": ((p["outputs"][0].name, p["bodies"][0].mass),)},
    "weight named like a road velocity": lambda p: {**p, "cost": ((p["outputs"][0].name, p["roads"][0].velocity),)},
    "force of a missing actuator": lambda p: {**p, "outputs": (ActuatorForce("f_x", "nothing"),), "cost": ()},
    "deflection to an unknown node": lambda p: {**p, "outputs": (Deflection("dx", "b0", "nowhere"),), "cost": ()},
    "weight out of range": lambda p: {**p, "cost": ((p["outputs"][0].name, 1e-300),)},
    "layout named like a module": lambda p: {**p, "name": "numpy"},
    "non-ASCII name": lambda p: {**p, "bodies": _replace(p["bodies"], 0, mass="m\u03b20")},
    "body named twice": lambda p: {**p, "bodies": p["bodies"] + (Body("b0", "mtwice", p["elements"][0].name),)},
    **NODE_DEFECTS,
}


@FUZZ_INVALID
@given(parts=layout_parts(), defect=st.sampled_from(sorted(DEFECTS)))
def test_random_invalid_layouts_are_refused(parts, defect):
    broken = DEFECTS[defect](parts)
    with pytest.raises(LayoutError):
        render_model(Layout(**broken), b"fuzz")


FIXED = dict(
    name="fixed", roads=(Road("r0", "h0", "d0"),),
    bodies=(Body("b0", "m0", "h0x"), Body("b1", "m1", "h1x"), Body("b2", "m2", "h2x")),
    elements=(Spring("h0x", "b0", "r0", "k0"), Spring("h1x", "b1", "b0", "k1"), Damper("h2x", "b2", "b1", "c2"),
              Inerter("e0", "b2", "b0", "be0"), Actuator("e1", "b1", "b0")),
    outputs=(Acceleration("acc_b0", "b0"), Deflection("def_b1_b0", "b1", "b0"), ActuatorForce("force_e1", "e1")),
    cost=(("acc_b0", 1), ("def_b1_b0", "w1"), ("force_e1", 2.5)),
)


def test_the_fixed_layout_is_valid():
    render_model(Layout(**FIXED), b"fixed")


@pytest.mark.parametrize("defect", sorted(DEFECTS))
def test_every_defect_kind_is_refused_on_a_fixed_layout(defect):
    """Each kind at least once on a valid layout, whatever the random draws above sample."""
    with pytest.raises(LayoutError):
        render_model(Layout(**DEFECTS[defect](FIXED)), b"fixed")


def test_three_inerters_across_bodies_derive_quickly():
    """The layout that once ran for minutes in sympy.cancel (an inerter from b2 to b0)."""
    layout = Layout(
        name="three_inerters",
        bodies=(Body("b0", "m0", "k0"), Body("b1", "m1", "k1"), Body("b2", "m2", "k2")),
        roads=(Road("road"),),
        elements=(Spring("k0", "b0", "road", "k0"), Spring("k1", "b1", "b0", "k1"),
                  Spring("k2", "b2", "b1", "k2"), Damper("c1", "b1", "b0", "c1"),
                  Inerter("i1", "b1", "b0", "i1"), Inerter("i2", "b2", "b1", "i2"),
                  Inerter("i3", "b2", "b0", "i3"), Actuator("u", "b2", "b0")),
        outputs=(Acceleration("acc", "b0"), Deflection("tyre", "b0", "road"), ActuatorForce("f", "u")),
        cost=(("acc", 1), ("tyre", "rho"), ("f", "r")),
    )
    with watchdog():
        text = render_model(layout, b"three").text
    namespace = {}
    exec(compile(text, "<three>", "exec"), namespace)
    values = _values(layout, 7)
    params = {p: values[p] for p in layout.parameters()}
    expected = newton_matrices(layout, values)
    np.testing.assert_allclose(namespace["state_space"](**params)[0], expected["A"], rtol=1e-10, atol=1e-9)
    np.testing.assert_allclose(namespace["cost"](**values)[0], expected["Q"], rtol=1e-10, atol=1e-9)
