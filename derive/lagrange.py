"""Second, independent derivation route with :mod:`sympy.physics.mechanics`.

Particles on a vertical axis, the Lagrangian L = T - V with T = 1/2 q'^T M q'
(inerters add 1/2 b (za' - zb')^2), V = 1/2 sum k (za - zb)^2, dampers and
actuators as applied loads, and :class:`~sympy.physics.mechanics.LagrangesMethod`
to form the equations.  The state-space matrices then follow by writing the
absolute coordinates in the paper's states (eq. 4).  Nothing here is shared
with :mod:`.equations` but the layout, which is what makes it a check.
"""

from __future__ import annotations

import sympy as sp
from sympy.physics import mechanics as me

from .layout import Actuator, Damper, Inerter, Layout, Spring

__all__ = ["state_space_lagrange"]


def state_space_lagrange(layout: Layout) -> tuple:
    """Return ``(A, B1, B2)`` of ``layout`` derived through Lagrange's equations.

    Symbols are created by name, so they compare equal to those of
    :func:`avabsorber.derive.equations.derive_model`.
    """
    bodies = layout.bodies
    nb = len(bodies)
    q = me.dynamicsymbols(" ".join("q_" + b.name for b in bodies))
    q = [q] if nb == 1 else list(q)
    qd = [me.dynamicsymbols("q_" + b.name, 1) for b in bodies]
    t = me.dynamicsymbols._t
    road_h = {r.name: me.dynamicsymbols("h_" + r.name) for r in layout.roads}
    P = {p: sp.Symbol(p, positive=True) for p in layout.parameters()}
    U = {a.name: sp.Symbol(a.name) for a in layout.actuators}

    frame = me.ReferenceFrame("N")
    origin = me.Point("O")
    origin.set_vel(frame, 0)
    points, particles = {}, []
    for i, b in enumerate(bodies):
        pt = origin.locatenew("P_" + b.name, q[i] * frame.z)
        pt.set_vel(frame, qd[i] * frame.z)
        points[b.name] = pt
        particles.append(me.Particle("B_" + b.name, pt, P[b.mass]))

    def pos(node: str) -> sp.Expr:
        return road_h[node] if node in road_h else q[[b.name for b in bodies].index(node)]

    T = sum(p.kinetic_energy(frame) for p in particles)
    V = sp.Integer(0)
    loads = []
    for e in layout.elements:
        rel = pos(e.a) - pos(e.b)
        if isinstance(e, Spring):
            V += P[e.stiffness] * rel**2 / 2
            continue
        if isinstance(e, Inerter):
            T += P[e.inertance] * sp.diff(rel, t) ** 2 / 2
            continue
        if isinstance(e, Damper):
            f = -P[e.damping] * sp.diff(rel, t)
        else:  # an actuator
            f = U[e.name]
        for node, sign in ((e.a, 1), (e.b, -1)):
            if node in points:
                loads.append((points[node], sign * f * frame.z))
    method = me.LagrangesMethod(T - V, q, forcelist=loads, frame=frame)
    method.form_lagranges_equations()
    qdd = method.mass_matrix.LUsolve(method.forcing)

    # The paper's states: tree deflections and absolute velocities.
    parent = layout.parents()
    x = sp.symbols(f"x1:{2 * nb + 1}")
    dist = {r.name: sp.Symbol(r.velocity) for r in layout.roads}
    h0 = {r.name: sp.Symbol("h0_" + r.name) for r in layout.roads}

    def absolute(node: str) -> sp.Expr:
        """Absolute displacement in states, plus the root road's elevation."""
        if node in road_h:
            return h0[node]
        i = [b.name for b in bodies].index(node)
        return x[2 * i] + absolute(parent[node])

    def speed(node: str) -> sp.Expr:
        if node in road_h:
            return dist[node]
        return x[2 * [b.name for b in bodies].index(node) + 1]

    subs = {}
    for i, b in enumerate(bodies):
        subs[qd[i]] = x[2 * i + 1]
    for r in layout.roads:
        subs[sp.diff(road_h[r.name], t)] = dist[r.name]
    pos_subs = {q[i]: absolute(b.name) for i, b in enumerate(bodies)}
    pos_subs.update({road_h[r.name]: h0[r.name] for r in layout.roads})
    acc = [sp.expand(e.subs(subs).subs(pos_subs)) for e in qdd]
    f = []
    for i, b in enumerate(bodies):
        f.append(speed(b.name) - speed(parent[b.name]))
        f.append(acc[i])
    f = sp.Matrix(f)
    u = [U[a.name] for a in layout.actuators]
    d = [dist[r.name] for r in layout.roads]
    A = sp.simplify(f.jacobian(sp.Matrix(x)))
    B1 = sp.simplify(f.jacobian(sp.Matrix(d)))
    B2 = sp.simplify(f.jacobian(sp.Matrix(u))) if u else sp.zeros(2 * nb, 0)
    residual = f - A * sp.Matrix(x) - B1 * sp.Matrix(d)
    if u:
        residual -= B2 * sp.Matrix(u)
    residual = sp.simplify(residual)
    if residual != sp.zeros(2 * nb, 1):
        raise ValueError(f"layout {layout.name!r}: the equations are not linear in x, d, u: {residual}")
    return A, B1, B2
