"""Passive networks through massless nodes: the force equals the mechanical admittance.

A body s of mass ms whose only connection is a two-terminal network to the
unsprung mass n feels the force ``F = Y(s) (v_n - v_s)``, so
``Y = -ms * zs'' / (zs' - zn')`` is read from any frequency response of the
generated model.  The closed form combines a spring ``k/s``, a damper ``c``
and an inerter ``b s`` like admittances: parallel ones add, series ones
combine as ``1/(1/Y1 + 1/Y2)``.  Each network is written with massless nodes
(``Node``), rendered, executed, and its admittance compared over four
decades of frequency; the number of states is the order the network needs
(a node state only where a force depends on it) and no mode sits at zero.
"""

import functools

import numpy as np
import pytest

from avabsorber.derive.codegen import render_model
from avabsorber.derive.layout import (
    Acceleration, Body, Damper, Deflection, Inerter, Layout, Node, RelativeVelocity, Road, Spring,
)

OMEGA = np.geomspace(0.3, 3000.0, 9)
VALUES = dict(ms=454.5, mn=45.45, kp=221000.0, k=27625.0, k1=3.0e4, k2=8.0e4, km=1.5e5, c=2801.0,
              c1=1500.0, c2=4000.0, b=120.0, b1=60.0, b2=200.0)


def spring(k):
    return lambda s: k / s


def damper(c):
    return lambda s: c + 0 * s


def inerter(b):
    return lambda s: b * s


def parallel(*ys):
    return lambda s: sum(y(s) for y in ys)


def series(*ys):
    return lambda s: 1.0 / sum(1.0 / y(s) for y in ys)


V = VALUES
# name: (elements between s and n, nodes, the element s hangs from, admittance, states)
NETWORKS = {
    # Smith and Wang (2004): a spring in parallel with an inerter in series with a damper
    "inerter_damper": ((Spring("k", "s", "n", "k"), Inerter("b", "s", "t", "b"), Damper("c", "t", "n", "c")),
                       (Node("t"),), "k",
                       parallel(spring(V["k"]), series(inerter(V["b"]), damper(V["c"]))), 5),
    # Maxwell top mount: the damper in series with a mount spring (first-order node)
    "maxwell": ((Spring("k", "s", "n", "k"), Spring("km", "s", "t", "km"), Damper("c", "t", "n", "c")),
                (Node("t", hangs_from="km"),), "k",
                parallel(spring(V["k"]), series(spring(V["km"]), damper(V["c"]))), 5),
    # series springs: the node is eliminated
    "series_springs": ((Damper("c", "s", "n", "c"), Spring("k1", "s", "t", "k1"), Spring("k2", "t", "n", "k2")),
                       (Node("t"),), "c",
                       parallel(damper(V["c"]), series(spring(V["k1"]), spring(V["k2"]))), 4),
    # series dampers: the node's velocity is algebraic, no state
    "series_dampers": ((Spring("k", "s", "n", "k"), Damper("c1", "s", "t", "c1"), Damper("c2", "t", "n", "c2")),
                       (Node("t"),), "k",
                       parallel(spring(V["k"]), series(damper(V["c1"]), damper(V["c2"]))), 4),
    # series inerters: a node with inertance and no state
    "series_inerters": ((Spring("k", "s", "n", "k"), Damper("c", "s", "n", "c"), Inerter("b1", "s", "t", "b1"),
                         Inerter("b2", "t", "n", "b2")), (Node("t"),), "k",
                        parallel(spring(V["k"]), damper(V["c"]), series(inerter(V["b1"]), inerter(V["b2"]))), 4),
    # a mount spring in series with an inerter and a damper in parallel (position and velocity)
    "mount_inerter_damper": ((Spring("k", "s", "n", "k"), Spring("km", "s", "t", "km"), Inerter("b", "t", "n", "b"),
                              Damper("c", "t", "n", "c")), (Node("t", hangs_from="km"),), "k",
                             parallel(spring(V["k"]), series(spring(V["km"]),
                                                             parallel(inerter(V["b"]), damper(V["c"])))), 6),
    # two nodes: inerter, damper and spring in series (t1 velocity, t2 position)
    "inerter_damper_spring": ((Spring("k", "s", "n", "k"), Inerter("b", "s", "t1", "b"), Damper("c", "t1", "t2", "c"),
                               Spring("k2", "t2", "n", "k2")), (Node("t1"), Node("t2", hangs_from="k2")), "k",
                              parallel(spring(V["k"]), series(inerter(V["b"]), damper(V["c"]), spring(V["k2"]))), 6),
}


def network_layout(name):
    elements, nodes, hang, _, _ = NETWORKS[name]
    return Layout(
        name=name, bodies=(Body("s", "ms", hang), Body("n", "mn", "kp")), roads=(Road("road"),), nodes=nodes,
        elements=elements + (Spring("kp", "n", "road", "kp"),),
        outputs=(Acceleration("acc", "s"), RelativeVelocity("rv", "s", "n"), Deflection("tyre", "n", "road")),
    )


@functools.lru_cache(maxsize=None)
def module(name):
    namespace = {}
    exec(compile(render_model(network_layout(name), b"network").text, f"<{name}>", "exec"), namespace)
    return namespace


def response(A, B, C, omega):
    eye = np.eye(A.shape[0])
    return np.array([C @ np.linalg.solve(1j * w * eye - A, B) for w in omega])


@pytest.mark.parametrize("name", sorted(NETWORKS))
def test_network_force_is_its_admittance(name):
    ns = module(name)
    values = {p: VALUES[p] for p in ns["PARAMETERS"]}
    A, B1, _ = ns["state_space"](**values)
    C, _ = ns["outputs"](**values)
    H = response(A, B1, C, OMEGA)[:, :, 0]
    measured = -VALUES["ms"] * H[:, 0] / H[:, 1]
    expected = NETWORKS[name][3](1j * OMEGA)
    np.testing.assert_allclose(measured, expected, rtol=1e-9)
    assert A.shape[0] == NETWORKS[name][4]
    eig = np.linalg.eigvals(A)
    assert eig.real.max() < 0 and np.abs(eig).min() > 1e-6 * np.abs(eig).max()  # no mode at zero


def minimal(A, B, C):
    """PBH: no mode of A uncontrollable from B or unobservable in C (after a diagonal scaling)."""
    # states in m and m/s differ by the frequencies involved: scale by a diagonal similarity first
    T = np.diag(1.0 / np.sqrt(np.abs(A).max(axis=1) + np.abs(A).max(axis=0)))
    A, B, C = np.linalg.solve(T, A @ T), np.linalg.solve(T, B), C @ T
    n = A.shape[0]
    for lam in np.linalg.eigvals(A):
        ctrb = np.linalg.svd(np.hstack([A - lam * np.eye(n), B]), compute_uv=False)
        obsv = np.linalg.svd(np.vstack([A - lam * np.eye(n), C]), compute_uv=False)
        if not (ctrb[-1] > 1e-8 * ctrb[0] and obsv[-1] > 1e-8 * obsv[0]):
            return False
    return True


@pytest.mark.parametrize("name", sorted(NETWORKS))
def test_network_realisation_is_minimal(name):
    ns = module(name)
    values = {p: VALUES[p] for p in ns["PARAMETERS"]}
    A, B1, _ = ns["state_space"](**values)
    C, _ = ns["outputs"](**values)
    assert minimal(A, B1, C)


def test_the_old_tiny_body_workaround_is_not_minimal():
    """The tiny-body workaround (a 1 g body for the node, hung from the damper) leaves a mode at zero."""
    layout = Layout(
        name="tiny", bodies=(Body("s", "ms", "k"), Body("n", "mn", "kp"), Body("t", "mt", "c")),
        roads=(Road("road"),),
        elements=(Spring("k", "s", "n", "k"), Inerter("b", "s", "t", "b"), Damper("c", "t", "n", "c"),
                  Spring("kp", "n", "road", "kp")),
        outputs=(Acceleration("acc", "s"), RelativeVelocity("rv", "s", "n"), Deflection("tyre", "n", "road")),
    )
    ns = {}
    exec(compile(render_model(layout, b"tiny").text, "<tiny>", "exec"), ns)
    values = {p: VALUES.get(p, 1e-3) for p in ns["PARAMETERS"]}
    A, B1, _ = ns["state_space"](**values)
    C, _ = ns["outputs"](**values)
    assert np.abs(np.linalg.eigvals(A)).min() < 1e-9 and not minimal(A, B1, C)


def test_shipped_series_inerter_force_is_its_admittance():
    """The catalogue's series_inerter: Y = k/s + b c s / (b s + c) from its stroke (zs - zn) response."""
    import avabsorber as av

    m = av.load_model("series_inerter")
    values = dict(ms=454.5, mn=45.45, k=27625.0, b=150.0, c=2801.0, kp=221000.0)
    A, B1, _ = (np.asarray(x) for x in m.state_space(**values))
    C, _ = (np.asarray(x) for x in m.output_matrices(**values))
    H = response(A, B1, C, OMEGA)[:, :, 0]
    acc, stroke = H[:, m.outputs.index("sprung_acceleration")], H[:, m.outputs.index("suspension_stroke")]
    s = 1j * OMEGA
    measured = -values["ms"] * acc / (s * stroke)
    expected = values["k"] / s + values["b"] * values["c"] * s / (values["b"] * s + values["c"])
    np.testing.assert_allclose(measured, expected, rtol=1e-9)
    assert m.state_definitions[-1] == "zt'" and A.shape == (5, 5)


def test_series_inerter_with_a_huge_inertance_is_the_conventional_car():
    """b -> infinity: the inerter locks and the branch is the damper c alone."""
    import avabsorber as av

    base = dict(ms=454.5, mn=45.45, k=27625.0, c=2801.0, kp=221000.0)
    A, B1, _ = (np.asarray(x) for x in av.load_model("series_inerter").state_space(**base, b=1e7))
    C, _ = (np.asarray(x) for x in av.load_model("series_inerter").output_matrices(**base, b=1e7))
    A0, B10, _ = (np.asarray(x) for x in av.load_model("conventional").state_space(**base))
    C0, _ = (np.asarray(x) for x in av.load_model("conventional").output_matrices(**base))
    np.testing.assert_allclose(response(A, B1, C, OMEGA), response(A0, B10, C0, OMEGA), rtol=1e-3, atol=1e-12)


def test_the_admittance_check_can_fail():
    """A wrong closed form (the series branch taken in parallel) is told apart at every frequency."""
    ns = module("inerter_damper")
    values = {p: VALUES[p] for p in ns["PARAMETERS"]}
    A, B1, _ = ns["state_space"](**values)
    C, _ = ns["outputs"](**values)
    H = response(A, B1, C, OMEGA)[:, :, 0]
    wrong = parallel(spring(V["k"]), inerter(V["b"]), damper(V["c"]))(1j * OMEGA)
    assert np.all(np.abs(-VALUES["ms"] * H[:, 0] / H[:, 1] - wrong) > 1e-3 * np.abs(wrong))


def test_a_node_without_inertance_refuses_a_zero_damping():
    """c = 0 at the Maxwell node would divide by zero: its damper is a positive parameter."""
    ns = module("maxwell")
    values = {p: VALUES[p] for p in ns["PARAMETERS"]} | {"c": 0.0}
    with pytest.raises(ValueError, match=r"c must be finite and positive \(damping, N\*s/m\); got 0.0"):
        ns["state_space"](**values)
