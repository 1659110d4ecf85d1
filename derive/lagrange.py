"""Second, independent derivation route with :mod:`sympy.physics.mechanics`.

:func:`generalised_lagrange` handles every layout: rigid bodies are
:class:`~sympy.physics.mechanics.RigidBody` objects in a frame oriented by
body-fixed rotations (pitch about y, then roll about x), their points located
in that frame, the heights of points read from their exact (nonlinear)
positions; Lagrange's equations are formed exactly and linearised about
rest afterwards.  It returns the matrices of ``M q'' + C q' + K q + Ch h' +
Kh h = Bu u`` to compare with :func:`avabsorber.derive.equations.generalised_matrices`.
Massless nodes are points with a coordinate and no particle: their rows are
their force balances (zero mass).

For point-mass layouts, :func:`lagrange_matrices` and
:func:`state_space_lagrange` go on to the paper's states:
particles on a vertical axis, the Lagrangian L = T - V with T = 1/2 q'^T M q'
(inerters add 1/2 b (za' - zb')^2), V = 1/2 sum k (za - zb)^2, dampers and
actuators as applied loads, and :class:`~sympy.physics.mechanics.LagrangesMethod`
to form the equations.  The state-space matrices then follow by writing the
absolute coordinates in the paper's states (eq. 4).  Nothing here is shared
with :mod:`.equations` but the layout, which is what makes it a check.
"""

from __future__ import annotations

import sympy as sp
from sympy.physics import mechanics as me

from .layout import Body, Damper, Inerter, Layout, Spring

__all__ = ["generalised_lagrange", "lagrange_matrices", "state_space_lagrange"]


def _lever(arm: str, P: dict) -> sp.Expr:
    if not arm:
        return sp.Integer(0)
    return -P[arm[1:]] if arm.startswith("-") else P[arm]


def generalised_lagrange(layout: Layout, equations: bool = False) -> dict:
    """``M, C, K, Ch, Kh, Bu`` of ``layout`` through Lagrange's equations, linearised at rest.

    Coordinates in the order of :func:`avabsorber.derive.equations.generalised_matrices`
    (per body: heave, pitch, roll as it has them); road elevations ``h`` in
    road order.  Symbols are created by name, so the matrices compare equal.

    With ``equations``, :class:`~sympy.physics.mechanics.LagrangesMethod`
    forms the exact nonlinear equations, which are then linearised (slow
    for the full car: seconds).  Without, the same linearisation is read
    from the energies directly: ``M``, ``K`` and ``C`` are the Hessians at
    rest of the kinetic energy T (in q'), the potential V (in q) and
    Rayleigh's dissipation function (in q'), ``Kh``, ``Ch`` their mixed
    Hessians with h and h', and ``Bu`` the actuators' virtual work.
    """
    parts = _mechanics(layout)
    q, h = parts["q"], parts["h"]
    u = [sp.Symbol(a.name) for a in parts["actuators"]]
    plain, (Q, Qd, H, Hd) = _plain_symbols(q, h)
    rest = {c: 0 for c in Q + Qd + H + Hd}
    if equations:
        method = me.LagrangesMethod(parts["T"] - parts["V"], q, forcelist=parts["loads"], frame=parts["frame"])
        method.form_lagranges_equations()
        forcing = plain(sp.Matrix(method.forcing))

        def jac(variables: list) -> sp.Matrix:
            if not variables:
                return sp.zeros(len(q), 0)
            return forcing.jacobian(sp.Matrix(variables)).xreplace(rest).applyfunc(sp.expand)

        return {"M": plain(method.mass_matrix).xreplace(rest).applyfunc(sp.expand),
                "C": -jac(Qd), "K": -jac(Q), "Ch": -jac(Hd), "Kh": -jac(H), "Bu": jac(u)}

    def hessian(f: sp.Expr, rows: list, cols: list) -> sp.Matrix:
        # Term by term, and only in the variables a term has: the energies are
        # sums of small terms, each in a few coordinates.
        out = sp.zeros(len(rows), len(cols))
        for term in sp.Add.make_args(sp.expand(f, trig=False, mul=False, multinomial=False)):
            present = term.free_symbols
            rs = [(i, r) for i, r in enumerate(rows) if r in present]
            cs = [(j, c) for j, c in enumerate(cols) if c in present]
            for i, r in rs:
                first = sp.diff(term, r)
                for j, c in cs:
                    out[i, j] += sp.diff(first, c).xreplace(rest)
        return out.applyfunc(sp.expand)

    T, V, D = plain(parts["T"]), plain(parts["V"]), plain(parts["D"])
    work = plain(sum((ui * rel for ui, rel in zip(u, parts["actuators_rel"])), sp.Integer(0)))
    return {
        "M": hessian(T, Qd, Qd), "K": hessian(V, Q, Q), "Kh": hessian(V, Q, H),
        "C": hessian(D, Qd, Qd), "Ch": hessian(D, Qd, Hd),
        "Bu": sp.Matrix(len(q), len(u), lambda i, j: sp.expand(sp.diff(work, Q[i], u[j]).xreplace(rest))),
    }


def _plain_symbols(q: list, h: list) -> tuple:
    """Plain symbols for the coordinates ``q(t)``, road elevations ``h(t)`` and their derivatives.

    Returns ``(plain, (Q, Qd, H, Hd))``: ``plain(expr)`` writes ``expr`` in the
    symbols, which are returned in the order of ``q, q', h, h'``.  The
    linearisation is the same (a Hessian or Jacobian at rest is a partial
    derivative either way), and SymPy differentiates in Symbols several times
    faster than in functions of time.  Accelerations are replaced first,
    then rates, then coordinates (a coordinate replaced inside its own
    derivative would make the derivative vanish); anything still depending on
    time is an error, not a silent zero.
    """
    t = me.dynamicsymbols._t
    functions = q + h
    steps = [{c.diff(t, 2): sp.Dummy(f"{c.func.__name__}_dd") for c in functions},
             {c.diff(t): sp.Dummy(f"{c.func.__name__}_d") for c in functions},
             {c: sp.Dummy(c.func.__name__) for c in functions}]
    rates, coords = steps[1], steps[2]

    def plain(expr):
        for step in steps:
            expr = expr.xreplace(step)
        if expr.has(t):
            raise ValueError(f"an expression still depends on time after the coordinates were replaced: {expr}")
        return expr

    return plain, ([coords[c] for c in q], [rates[c.diff(t)] for c in q],
                   [coords[c] for c in h], [rates[c.diff(t)] for c in h])


def _mechanics(layout: Layout) -> dict:
    """Coordinates, frames, points, energies and loads of ``layout`` in :mod:`sympy.physics.mechanics`."""
    t = me.dynamicsymbols._t
    P = {p: sp.Symbol(p, positive=True) for p in layout.parameters()}
    U = {a.name: sp.Symbol(a.name) for a in layout.actuators}
    road_h = {r.name: me.dynamicsymbols("h_" + r.name) for r in layout.roads}
    frame = me.ReferenceFrame("N")
    origin = me.Point("O")
    origin.set_vel(frame, 0)
    q, points, bodies = [], {}, []
    for b in layout.bodies:
        if isinstance(b, Body):
            z = me.dynamicsymbols("q_" + b.name)
            q.append(z)
            pt = origin.locatenew("P_" + b.name, z * frame.z)
            pt.set_vel(frame, sp.diff(z, t) * frame.z)
            points[b.name] = pt
            bodies.append(me.Particle("B_" + b.name, pt, P[b.mass]))
            continue
        coords = {dof: me.dynamicsymbols(f"q_{dof}_{b.name}") for dof in b.dofs}
        q += [coords[d] for d in b.dofs]
        zero = sp.Integer(0)
        body_frame = me.ReferenceFrame("F_" + b.name)
        body_frame.orient_body_fixed(frame, (coords.get("pitch", zero), coords.get("roll", zero), zero), "YXZ")
        centre = origin.locatenew("G_" + b.name, coords.get("heave", zero) * frame.z)
        centre.set_vel(frame, sp.diff(coords.get("heave", zero), t) * frame.z)
        points[b.name] = centre
        for p in b.points:
            pt = centre.locatenew(f"P_{b.name}_{p.name}", _lever(p.x, P) * body_frame.x + _lever(p.y, P) * body_frame.y)
            pt.v2pt_theory(centre, frame, body_frame)
            points[f"{b.name}.{p.name}"] = pt
        inertia = me.inertia(body_frame, P[b.roll_inertia] if "roll" in b.dofs else 0,
                             P[b.pitch_inertia] if "pitch" in b.dofs else 0, 0)
        mass = P[b.mass] if "heave" in b.dofs else sp.Integer(1)  # a fixed centre: no kinetic energy
        bodies.append(me.RigidBody("B_" + b.name, centre, body_frame, mass, (inertia, centre)))
    for n in layout.nodes:  # massless: a point with a coordinate and no particle (no kinetic energy of its own)
        z = me.dynamicsymbols("q_" + n.name)
        q.append(z)
        pt = origin.locatenew("P_" + n.name, z * frame.z)
        pt.set_vel(frame, sp.diff(z, t) * frame.z)
        points[n.name] = pt

    def height(node: str) -> sp.Expr:
        return road_h[node] if node in road_h else points[node].pos_from(origin).dot(frame.z)

    T = sum(body.kinetic_energy(frame) for body in bodies)
    V = D = sp.Integer(0)
    loads, actuators, actuators_rel = [], [], []
    for e in layout.elements:
        rel = height(e.a) - height(e.b)
        if isinstance(e, Spring):
            V += P[e.stiffness] * rel**2 / 2
            continue
        if isinstance(e, Inerter):
            T += P[e.inertance] * sp.diff(rel, t) ** 2 / 2
            continue
        if isinstance(e, Damper):
            D += P[e.damping] * sp.diff(rel, t) ** 2 / 2
            f = -P[e.damping] * sp.diff(rel, t)
        else:
            actuators.append(e)
            actuators_rel.append(rel)
            f = U[e.name]
        for node, sign in ((e.a, 1), (e.b, -1)):
            if node in points:
                loads.append((points[node], sign * f * frame.z))
    return {"q": q, "h": [road_h[r.name] for r in layout.roads], "T": T, "V": V, "D": D,
            "loads": loads, "frame": frame, "actuators": actuators, "actuators_rel": actuators_rel}


def lagrange_matrices(layout: Layout) -> tuple:
    """Return ``(M, F, K)`` of ``layout`` through Lagrange's equations.

    With ``v = (x, d, u)`` (states, road velocities, controls): the body
    accelerations satisfy ``M z'' = F v``, and the displacement-state rates
    are ``K v``.  ``M`` and ``F`` are polynomials in the parameters (no
    inverse is formed), so they compare exactly and cheaply with
    :attr:`~avabsorber.derive.equations.SymbolicModel.mass_matrix` and
    :attr:`~avabsorber.derive.equations.SymbolicModel.forcing`.
    Symbols are created by name, so they compare equal to those of
    :func:`avabsorber.derive.equations.derive_model`; the states are Dummies
    and the coordinates functions of time, so a parameter named like one of
    them (``x1``, ``t``, ``q_s``) cannot collide.
    """
    if layout.nodes:
        raise ValueError(f"layout {layout.name!r}: lagrange_matrices writes the point-mass states of "
                         "eq. (4); with massless nodes compare generalised_lagrange instead")
    if not all(isinstance(b, Body) for b in layout.bodies):
        raise ValueError(f"layout {layout.name!r}: lagrange_matrices writes the point-mass states of "
                         "eq. (4); with rigid bodies compare generalised_lagrange instead")
    bodies = layout.bodies
    nb = len(bodies)
    # LagrangesMethod needs its own time symbol; a parameter named "t" is a
    # positive Symbol, which SymPy keeps distinct from it.
    t = me.dynamicsymbols._t
    parts = _mechanics(layout)  # particles q_<body>, energies and loads, as for generalised_lagrange
    q = parts["q"]
    qd = [sp.diff(qi, t) for qi in q]
    road_h = dict(zip((r.name for r in layout.roads), parts["h"]))
    U = {a.name: sp.Symbol(a.name) for a in layout.actuators}
    index = {b.name: i for i, b in enumerate(bodies)}
    method = me.LagrangesMethod(parts["T"] - parts["V"], q, forcelist=parts["loads"], frame=parts["frame"])
    method.form_lagranges_equations()
    M = method.mass_matrix.applyfunc(sp.expand)

    # The paper's states: tree deflections and absolute velocities.
    parent = layout.parents()
    x = [sp.Dummy(f"x{i}") for i in range(1, 2 * nb + 1)]
    dist = {r.name: sp.Symbol(r.velocity) for r in layout.roads}
    h0 = {r.name: sp.Dummy("h0_" + r.name) for r in layout.roads}

    def absolute(node: str) -> sp.Expr:
        """Absolute displacement in states, plus the root road's elevation."""
        if node in road_h:
            return h0[node]
        return x[2 * index[node]] + absolute(parent[node])

    def speed(node: str) -> sp.Expr:
        return dist[node] if node in road_h else x[2 * index[node] + 1]

    subs = {qd[i]: x[2 * i + 1] for i in range(nb)}
    subs.update({sp.diff(road_h[r.name], t): dist[r.name] for r in layout.roads})
    pos_subs = {q[i]: absolute(b.name) for i, b in enumerate(bodies)}
    pos_subs.update({road_h[r.name]: h0[r.name] for r in layout.roads})
    forcing = [sp.expand(e.subs(subs).subs(pos_subs)) for e in method.forcing]
    v = sp.Matrix(x + [dist[r.name] for r in layout.roads] + [U[a.name] for a in layout.actuators])
    F = sp.Matrix(forcing).jacobian(v)
    residual = sp.expand(sp.Matrix(forcing) - F * v)
    if residual.free_symbols:
        raise ValueError(f"layout {layout.name!r}: the equations are not linear in x, d, u: {residual}")
    K = sp.Matrix([speed(b.name) - speed(parent[b.name]) for b in bodies]).jacobian(v)
    return M, F, K


def state_space_lagrange(layout: Layout, values: dict | None = None, matrices: tuple | None = None) -> tuple:
    """Return ``(A, B1, B2)`` of ``layout`` derived through Lagrange's equations.

    Without ``values``, symbolically (``M`` inverted by LU: fine for the
    small layouts of the catalogue, slow for many inerter-coupled bodies).
    With ``values`` (parameter name -> float), numerically: ``M`` and ``F``
    are evaluated and ``M G = F`` is solved with numpy, at any size.
    ``matrices`` is ``lagrange_matrices(layout)`` if the caller has formed it
    already (it is not formed again).
    """
    nb = len(layout.bodies)
    n, nd = 2 * nb, len(layout.roads)
    M, F, K = lagrange_matrices(layout) if matrices is None else _checked_matrices(layout, matrices)
    if values is None:
        G = M.LUsolve(F).applyfunc(sp.cancel)
        rows = sp.zeros(n, F.cols)
    else:
        import numpy as np

        subs = {sp.Symbol(p, positive=True): values[p] for p in layout.parameters()}
        G = np.linalg.solve(np.array(M.subs(subs), dtype=float), np.array(F.subs(subs), dtype=float))
        K = np.array(K, dtype=float)
        rows = np.zeros((n, F.cols))
    for i in range(nb):
        rows[2 * i, :] = K[i, :]
        rows[2 * i + 1, :] = G[i, :]
    return rows[:, :n], rows[:, n:n + nd], rows[:, n + nd:]


def _checked_matrices(layout: Layout, matrices) -> tuple:
    """``matrices`` if it has the form of ``lagrange_matrices(layout)``, else a ValueError saying so."""
    nb = len(layout.bodies)
    cols = 2 * nb + len(layout.roads) + len(layout.actuators)
    shapes = [getattr(m, "shape", None) for m in matrices] if isinstance(matrices, (tuple, list)) else None
    if shapes != [(nb, nb), (nb, cols), (nb, cols)]:
        raise ValueError(f"matrices must be lagrange_matrices(layout) of layout {layout.name!r}: (M, F, K) of "
                         f"shapes ({nb}, {nb}), ({nb}, {cols}), ({nb}, {cols}); got shapes {shapes}")
    return tuple(matrices)
