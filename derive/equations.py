"""Equations of motion, state-space form, outputs and cost of a layout.

Generalised coordinates q: the heave z of each point-mass body and the
heave, pitch and roll of each rigid body (those it has), in layout order.
The height of every node (a body, a point of a rigid body, a road) is linear
in q and the road elevations h, ``z_P = J_P q + R_P h`` (points: small-angle
kinematics of :mod:`.kinematics`), so every element's deflection is
``e = J_e q + R_e h`` with ``J_e = J_a - J_b``.  Virtual work gives

    M q'' + C q' + K q + Ch h' + Kh h = Bu u,

with ``M = diag(masses, inertias) + sum b J_e' J_e`` (inerters),
``K = sum k J_e' J_e``, ``Kh = sum k J_e' R_e`` (springs), ``C``, ``Ch`` likewise
(dampers) and a column ``J_e'`` of ``Bu`` per actuator (+u on end a); for the
paper's model these are eqs. (1)-(3) (Reina and Delle Rose 2016).

States (generalising eq. 4)
---------------------------
Per body, in layout order: the deflections of the d elements it hangs from
(end on the body minus the far end), then its d generalised velocities.
The deflections ``delta = H q + R_H h`` determine q: bodies are solved in
hanging order, ``q_B = E_B^-1 (delta_B - ...)`` with ``E_B`` the d x d block of
the body's own coordinates (structured elimination, never a symbolic inverse
of the whole H), so ``q = T x + E h``.  For the paper's model this is
exactly eq. (4) and gives eqs. (5)-(7), x' = A x + B1 d + B2 u with d = h'.

Road elevations as states
-------------------------
A spring whose deflection at ``delta = 0`` still depends on h (``J_e E + R_e``
nonzero: the fourth corner of a full car, a spring between the wheels of two
roads) makes the forces depend on road elevations, not only on their
velocities; under white road velocity its deflection has no stationary
variance.  Such a layout must name a ``road_cutoff`` w0: every road
elevation h is then a state (after the bodies' states) of the first-order
shaped road

    h' = -w0 h + d,

d white noise of intensity W.  Its elevation spectrum W / (w^2 + w0^2)
follows ISO 8608's class spectra (waviness 2, ``G(n) ~ n^-2``: road velocity
white at a constant speed V) above the cut-off and stays finite below it;
``w0 = 2 pi V n0`` with a cut-off wavenumber n0 (e.g. 0.01 cycle/m) makes
the elevation variance finite.  Without it such a layout is refused with
an error that says to add ``road_cutoff``.

The performance outputs y = C x + D u (eq. 8) and the cost expansion
Q = C^T W C, N = C^T W D, R = D^T W D (eqs. 12-14) follow.

Massless nodes
--------------
A :class:`~.layout.Node` is a coordinate without mass: its row of the
equations is its force balance.  They are solved in three levels (the roles
of :meth:`~.layout.Layout.node_roles`), each from the one before:

1. positions: springs-only nodes, ``K_SS z_S = -(K_S. q + Kh_S h) + Bu_S u``
   (series springs combine);
2. velocities: damper nodes without inerter,
   ``C_VV z_V' = -(C_V. q' + K_V. q + Ch_V h' + Kh_V h) + Bu_V u`` (series
   dampers combine; with a spring too, the Maxwell top mount, its position is
   a state whose rate this gives);
3. accelerations: the bodies and the inerter nodes together,
   ``M_XX q_X'' = F_X``, as bodies coupled by inerters (a node's inertance is
   its inerters').

``K_SS`` and ``C_VV`` are small grounded Laplacians (the layout refuses
groups that reach nothing outside them), solved symbolically by
adjugate and determinant; ``M_XX`` by placeholders as any coupled mass
matrix.  A node's position is a state only when a spring attaches to it
and it is no springs-only node, its velocity only when an inerter and a
spring or damper attach: no state that no force depends on.  Node states
follow the bodies' (position, then velocity, per node in layout order);
``COORDINATES`` lists the bodies' coordinates and the nodes' with a
position state.

This is the route used for code generation; :mod:`avabsorber.derive.lagrange`
is an independent second route used to verify it.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import sympy as sp
from sympy.polys.rings import sring

from .kinematics import height_row
from .layout import (
    Acceleration, Actuator, AngularAcceleration, Body, Damper, Deflection, Inerter, Layout, LayoutError,
    Node, RelativeVelocity, RigidBody, Spring, OUTPUT_UNITS, owner,
)

__all__ = ["SymbolicModel", "derive_model", "equations_of_motion", "generalised_matrices", "TIME"]

# Key of the time symbol in the symbol table.  Layout names never start with
# "_", so no parameter can take this key (a parameter may be named "t").
TIME = "_t"


def _symbols(layout: Layout) -> dict:
    """One SymPy symbol per layout name; physical parameters are positive.

    Internal symbols never equal a layout symbol: the time is ``_t`` (layout
    names cannot start with ``_``; one symbol for every call, so equations of
    separate calls compare), states and accelerations are :class:`sympy.Dummy`
    objects.  A parameter named ``t`` or ``x1`` is therefore just a parameter.
    """
    table = {p: sp.Symbol(p, positive=True) for p in layout.parameters()}
    table.update({w: sp.Symbol(w, nonnegative=True) for w in layout.weights()})
    t = sp.Symbol(TIME, real=True)
    for name in _coordinate_names(layout):
        table[name] = sp.Function(name)(t)
    for r in layout.roads:
        table[r.elevation] = sp.Function(r.elevation)(t)
    for a in layout.actuators:
        table[a.name] = sp.Symbol(a.name)
    table[TIME] = t
    return table


def _coordinates(layout: Layout) -> list:
    """``[(body, dof, coordinate name, inertia symbol name)]`` in layout order, then the nodes (no inertia: "")."""
    out = []
    for b in layout.bodies:
        if isinstance(b, Body):
            out.append((b.name, "heave", "z" + b.name, b.mass))
        else:
            for dof, name in zip(b.dofs, b.coordinates()):
                out.append((b.name, dof, name, b.inertia(dof)))
    out += [(n.name, "heave", "z" + n.name, "") for n in layout.nodes]
    return out


def _coordinate_names(layout: Layout) -> list:
    return [c[2] for c in _coordinates(layout)]


def _lever(arm: str, s: dict) -> sp.Expr:
    if not arm:
        return sp.Integer(0)
    return -s[arm[1:]] if arm.startswith("-") else s[arm]


class _Heights:
    """Rows ``(J, R)`` of node heights ``z = J q + R h``, and their names in docstrings."""

    def __init__(self, layout: Layout, s: dict) -> None:
        self.layout = layout
        coords = _coordinates(layout)
        self.nq, self.nr = len(coords), len(layout.roads)
        self.index = {(body, dof): i for i, (body, dof, _, _) in enumerate(coords)}
        self.bodies = {b.name: b for b in layout.bodies + layout.nodes}
        self.roads = {r.name: i for i, r in enumerate(layout.roads)}
        self.elevation = {r.name: r.elevation for r in layout.roads}
        self.s = s

    def rows(self, node: str) -> tuple:
        J, R = sp.zeros(1, self.nq), sp.zeros(1, self.nr)
        if node in self.roads:
            R[0, self.roads[node]] = 1
            return J, R
        body = self.bodies[owner(node)]
        if isinstance(body, (Body, Node)):
            J[0, self.index[(body.name, "heave")]] = 1
            return J, R
        x = y = sp.Integer(0)
        if "." in node:
            p = body.point(node.split(".", 1)[1])
            x, y = _lever(p.x, self.s), _lever(p.y, self.s)
        dummies = {dof: sp.Dummy(dof) for dof in body.dofs}
        for dof, coef in height_row(dummies, x, y).items():
            J[0, self.index[(body.name, dof)]] = coef
        return J, R

    def name(self, node: str) -> str:
        if node in self.roads:
            return self.elevation[node]
        body = self.bodies[owner(node)]
        if "." in node:
            return f"z({node})"
        return "z" + body.name


def generalised_matrices(layout: Layout, s: dict | None = None) -> dict:
    """``M, C, K, Ch, Kh, Bu`` of ``M q'' + C q' + K q + Ch h' + Kh h = Bu u`` (module docstring)."""
    s = _symbols(layout) if s is None else s
    z = _Heights(layout, s)
    nq, nr = z.nq, z.nr
    M = sp.diag(*[s[c[3]] if c[3] else 0 for c in _coordinates(layout)]) if nq else sp.zeros(0, 0)
    out = {"M": M, "C": sp.zeros(nq, nq), "K": sp.zeros(nq, nq), "Ch": sp.zeros(nq, nr),
           "Kh": sp.zeros(nq, nr), "Bu": sp.zeros(nq, len(layout.actuators))}
    actuators = [a.name for a in layout.actuators]
    for e in layout.elements:
        Ja, Ra = z.rows(e.a)
        Jb, Rb = z.rows(e.b)
        J, R = Ja - Jb, Ra - Rb
        if isinstance(e, Actuator):
            out["Bu"][:, actuators.index(e.name)] = J.T
            continue
        if isinstance(e, Inerter):
            out["M"] += s[e.inertance] * J.T * J
            continue
        coef, key = (s[e.stiffness], "K") if isinstance(e, Spring) else (s[e.damping], "C")
        out[key] += coef * J.T * J
        out[key + "h"] += coef * J.T * R
    return {k: v.applyfunc(sp.expand) for k, v in out.items()}


def equations_of_motion(layout: Layout) -> tuple:
    """Equations of motion in generalised coordinates (absolute heights for point masses), eqs. (1)-(3).

    Returns
    -------
    eoms : list of sympy.Expr
        One residual per generalised coordinate,
        ``(M q'' + C q' + K q + Ch h' + Kh h - Bu u)_i``, which equals zero
        along motions; for the paper's model its eqs. (1)-(3).
    symbols : dict
        The symbol table (parameters, coordinates ``z<body>(t)`` etc., road
        elevations, controls, and the time under the key :data:`TIME`).
    """
    eoms, s, _ = _equations(layout)
    return eoms, s


def _equations(layout: Layout) -> tuple:
    """(eoms, symbols, generalised matrices): :func:`equations_of_motion` and the matrices it is made of."""
    s = _symbols(layout)
    t = s[TIME]
    g = generalised_matrices(layout, s)
    q = sp.Matrix([s[n] for n in _coordinate_names(layout)])
    h = sp.Matrix([s[r.elevation] for r in layout.roads])
    u = sp.Matrix([s[a.name] for a in layout.actuators])
    residual = (g["M"] * q.diff(t, 2) + g["C"] * q.diff(t) + g["K"] * q + g["Ch"] * h.diff(t)
                + g["Kh"] * h)
    if u.rows:
        residual -= g["Bu"] * u
    return list(residual), s, g


@dataclass(frozen=True)
class SymbolicModel:
    """The derived model of one layout, all entries SymPy expressions.

    Attributes follow the paper: ``A, B1, B2`` of eq. (7); ``C, D`` of the named
    outputs (eq. 8); ``Q, N, R`` of eq. (14).  ``T, E`` map the states to the
    generalised coordinates, ``q = T x + E h`` (``E`` is zero when the road
    elevations are states); ``generalised`` holds ``M, C, K, Ch, Kh, Bu``.

    The generalised accelerations are ``q'' = G v`` with ``v = (x, d, u)`` and
    ``G = M^-1 F``, ``M`` the mass matrix (masses, inertias plus inerters) and
    ``F`` the force matrix.  When ``M`` is diagonal (no inerter, the paper's
    case) ``solved`` is true and ``accelerations`` holds ``G`` exactly, so
    every matrix is in closed form.  Otherwise ``accelerations`` holds
    placeholder symbols ``_g<i>_<j>`` for the entries of ``G``: the matrices
    are exact in terms of them, and the generated code computes them by
    solving ``M G = F`` numerically (a symbolic inverse of ``M`` costs time
    that explodes with the number of bodies coupled by inerters).
    :meth:`evaluate` does the same numerically for any parameter values.
    """

    layout: Layout
    parameters: tuple  # sympy symbols, in layout order
    weights: tuple
    states: tuple  # Dummy symbols for x1..xn (never equal to a layout symbol)
    state_names: tuple  # "x1", ..., "xn"
    state_definitions: tuple  # e.g. "zs - zn"
    state_units: tuple
    disturbances: tuple  # road velocity symbols
    disturbance_definitions: tuple
    controls: tuple
    outputs: tuple  # output names
    output_units: tuple
    output_definitions: tuple
    coordinates: tuple  # generalised coordinate names
    coordinate_units: tuple
    road_states: bool
    eoms: tuple
    generalised: dict
    mass_matrix: sp.Matrix  # M, nq x nq
    forcing: sp.Matrix  # F, nq x (n + nd + m)
    accelerations: sp.Matrix  # G, exact if solved, else placeholders
    solved: bool
    A: sp.Matrix
    B1: sp.Matrix
    B2: sp.Matrix
    C: sp.Matrix
    D: sp.Matrix
    Q: sp.Matrix
    N: sp.Matrix
    R: sp.Matrix
    T: sp.Matrix
    E: sp.Matrix
    numeric_cost: bool = False  # Q, N, R formed numerically as C' W C (see derive_model)
    weight_vector: sp.Matrix = None  # the diagonal of W
    node_states: tuple = ()  # per massless node: (name, NodeRole, its state names)
    D1: sp.Matrix = None  # outputs' columns in the road velocities d (zero but for road_velocity_outputs)

    def placeholders(self) -> tuple:
        """``((symbol, i, j), ...)`` of the entries of G the matrices refer to."""
        if self.solved:
            return ()
        out = []
        for i in range(self.accelerations.rows):
            for j in range(self.accelerations.cols):
                g = self.accelerations[i, j]
                if g != 0:
                    out.append((g, i, j))
        return tuple(out)

    def evaluate(self, values: dict, keys: tuple = ("A", "B1", "B2", "C", "D", "Q", "N", "R")) -> dict:
        """Matrices ``keys`` as float arrays for parameter and weight ``values`` (scalars).

        M and F are evaluated by substitution and ``M G = F`` is solved with
        numpy; an independent route to the generated code's numbers.
        """
        import numpy as np

        subs = {s: values[str(s)] for s in self.parameters + self.weights if str(s) in values}
        if not self.solved:
            M = np.array(self.mass_matrix.subs(subs).evalf(), dtype=float)
            F = np.array(self.forcing.subs(subs).evalf(), dtype=float)
            G = np.linalg.solve(M, F)
            subs.update({g: G[i, j] for g, i, j in self.placeholders()})
        out = {}
        numeric = {"Q", "N", "R"} & set(keys) if self.numeric_cost else set()
        if numeric:
            keys = tuple(k for k in keys if k not in numeric) + tuple(k for k in ("C", "D") if k not in keys)
        for key in keys + (("weight_vector",) if numeric else ()):
            m = getattr(self, key)
            f = sp.lambdify([list(subs)], m, modules="numpy") if m.shape[0] * m.shape[1] else None
            out[key] = (np.array(f(list(subs.values())), dtype=float).reshape(m.shape) if f
                        else np.zeros(m.shape))
        if numeric:  # Q = C' W C etc. with W the diagonal of the weights (as the generated code)
            W = np.diag(out.pop("weight_vector")[:, 0])
            out.update(Q=out["C"].T @ W @ out["C"], N=out["C"].T @ W @ out["D"], R=out["D"].T @ W @ out["D"])
        return out


class _Hanging:
    """The deflection states of each body and the solution ``q = Tq delta + Th h``."""

    def __init__(self, layout: Layout, z: _Heights) -> None:
        self.rows = {}  # body or positioned node -> [(element, J, R, definition)]
        hanging = layout.hanging()
        for b in hanging:
            rows = []
            for name in layout.hangs_from(b):
                e = layout.element(name)
                here, there = (e.a, e.b) if owner(e.a) == b.name else (e.b, e.a)
                Jh, Rh = z.rows(here)
                Jt, Rt = z.rows(there)
                rows.append((e, Jh - Jt, Rh - Rt, f"{z.name(here)} - {z.name(there)}"))
            self.rows[b.name] = rows
        nd = sum(len(r) for r in self.rows.values())
        self.delta = {}  # body -> indices into the deflection vector
        k = 0
        for b in hanging:
            self.delta[b.name] = list(range(k, k + len(self.rows[b.name])))
            k += len(self.rows[b.name])
        self.Tq = sp.zeros(z.nq, nd)
        self.Th = sp.zeros(z.nq, z.nr)
        done: set = set()
        parents = layout.parent_nodes()

        def solve(body: str) -> None:
            if body in done:
                return
            for p in parents[body]:
                if p in self.rows:
                    solve(p)
            self._solve(layout, z, body)
            done.add(body)

        for b in hanging:
            solve(b.name)

    def _solve(self, layout: Layout, z: _Heights, body: str) -> None:
        own = [i for (name, _), i in z.index.items() if name == body]
        rows = self.rows[body]
        E = sp.Matrix([[J[0, j] for j in own] for _, J, _, _ in rows])
        det = sp.expand(E.det())
        if det == 0:
            raise LayoutError(
                f"body {body!r}: the elements it hangs from ({', '.join(e.name for e, *_ in rows)}) "
                "do not fix its degrees of freedom (attach them at points that pitch and roll move "
                "differently; a spring and a damper in parallel between the same points fix one: "
                "hang the body from one element per leg)")
        inverse = (E.adjugate() / det).applyfunc(sp.expand)
        rhs_T = sp.zeros(len(own), self.Tq.cols)
        rhs_H = sp.zeros(len(own), self.Th.cols)
        for k, (_, J, R, _) in enumerate(rows):
            rhs_T[k, self.delta[body][k]] = 1
            rhs_H[k, :] = -R
            for j in range(z.nq):
                if j not in own and J[0, j] != 0:
                    rhs_T[k, :] -= J[0, j] * self.Tq[j, :]
                    rhs_H[k, :] -= J[0, j] * self.Th[j, :]
        for k, j in enumerate(own):
            self.Tq[j, :] = _clean(inverse[k, :] * rhs_T)
            self.Th[j, :] = _clean(inverse[k, :] * rhs_H)


def derive_model(layout: Layout, road_velocity_outputs: frozenset = frozenset()) -> SymbolicModel:
    """Derive state space, outputs and cost of ``layout`` (eqs. 1-14; module docstring).

    An output that depends on the white road velocity d is refused, except
    those named in ``road_velocity_outputs``, whose columns in d are ``D1``
    (the rates of the nonlinear elements, :mod:`~avabsorber.derive.nonlinear`).
    """
    eoms, s, g = _equations(layout)
    z = _Heights(layout, s)
    nq, nr, m = z.nq, z.nr, len(layout.actuators)
    hanging = _Hanging(layout, z)
    shaped = bool(layout.road_cutoff)

    # State layout: per body its deflections then its velocities; then the nodes' (position,
    # velocity, those that are states); then road elevations.
    coords = _coordinates(layout)
    roles = layout.node_roles()
    state_definitions, state_units, delta_at, velocity_at = [], [], {}, {}
    owned = {}  # part -> its state indices
    for b in layout.bodies + layout.nodes:
        owned[b.name] = len(state_definitions)
        for k, (e, _, _, definition) in zip(hanging.delta.get(b.name, ()), hanging.rows.get(b.name, ())):
            delta_at[k] = len(state_definitions)
            state_definitions.append(definition)
            state_units.append("m")
        for i, (body, dof, name, _) in enumerate(coords):
            if body == b.name and (b.name not in roles or roles[b.name].velocity):
                velocity_at[i] = len(state_definitions)
                state_definitions.append(name + "'")
                state_units.append("m/s" if dof == "heave" else "rad/s")
        owned[b.name] = tuple(f"x{i + 1}" for i in range(owned[b.name], len(state_definitions)))
    road_at = {}
    if shaped:
        for i, r in enumerate(layout.roads):
            road_at[i] = len(state_definitions)
            state_definitions.append(r.elevation)
            state_units.append("m")
    n = len(state_definitions)
    nw = n + nr + m
    x = tuple(sp.Dummy(f"x{i}") for i in range(1, n + 1))
    dist = tuple(sp.Symbol(r.velocity) for r in layout.roads)
    u = tuple(s[a.name] for a in layout.actuators)
    w0 = s[layout.road_cutoff] if shaped else None

    # q, v, h, h' and u as rows over w = (x, d, u).
    Qw, Vw = sp.zeros(nq, nw), sp.zeros(nq, nw)
    Hw, Hdw, Uw = sp.zeros(nr, nw), sp.zeros(nr, nw), sp.zeros(m, nw)
    for k, col in delta_at.items():
        Qw[:, col] = hanging.Tq[:, k]
    for i, col in velocity_at.items():
        Vw[i, col] = 1
    for i in range(nr):
        Hdw[i, n + i] = 1
        if shaped:
            Hw[i, road_at[i]] = 1
            Hdw[i, road_at[i]] = -w0
            Qw[:, road_at[i]] = hanging.Th[:, i]
    for j in range(m):
        Uw[j, n + nr + j] = 1
    E = sp.zeros(nq, nr) if shaped else hanging.Th
    level = {i: roles[c[0]].level for i, c in enumerate(coords) if c[0] in roles}
    if level:  # the massless nodes' balances, level by level (module docstring)
        Qw, E, Vw = _node_levels(g, level, Qw, E, Vw, Hw, Hdw, Uw, shaped)

    if not shaped:
        _refuse_elevations(layout, z, E, g)
    F = (-g["K"] * Qw - g["Kh"] * Hw - g["C"] * Vw - g["Ch"] * Hdw + g["Bu"] * Uw).applyfunc(sp.expand)
    X = [i for i in range(nq) if level.get(i, "inerter") == "inerter"]  # bodies and inerter nodes
    M = g["M"].extract(X, X) if level else g["M"]
    F = F.extract(X, list(range(nw))) if level else F
    G, solved = _accelerations(M, F)
    G_all = sp.zeros(nq, nw)
    for k, i in enumerate(X):
        G_all[i, :] = G[k, :]

    rates = [None] * n
    for b in layout.hanging():
        for k, (_, J, R, _) in zip(hanging.delta[b.name], hanging.rows[b.name]):
            rates[delta_at[k]] = J * Vw + R * Hdw
    for i, col in velocity_at.items():
        rates[col] = G_all[i, :]
    for i, col in road_at.items():
        rates[col] = -w0 * Hw[i, :] + sp.Matrix([[1 if j == n + i else 0 for j in range(nw)]])
    rates = sp.Matrix.vstack(*rates) if n else sp.zeros(0, nw)
    A = _clean(rates[:, :n])
    B1 = _clean(rates[:, n:n + nr])
    B2 = _clean(rates[:, n + nr:])

    rows, units, definitions = [], [], []
    for o in layout.outputs:
        row, definition = _output_row(layout, o, z, hanging, G_all, Qw, Vw, Hw, Hdw, Uw, E, shaped)
        row = _clean(row)
        if o.name not in road_velocity_outputs and any(row[0, n + i] != 0 for i in range(nr)):
            _refuse_feedthrough(layout, o)
        rows.append(row)
        units.append(OUTPUT_UNITS[type(o)])
        definitions.append(definition)
    Y = sp.Matrix.vstack(*rows)
    C = _clean(Y[:, :n])
    D = _clean(Y[:, n + nr:])
    D1 = _clean(Y[:, n:n + nr])

    out_names = [o.name for o in layout.outputs]
    W = sp.zeros(len(rows), len(rows))
    for name, wt in layout.cost:
        i = out_names.index(name)
        W[i, i] = s[wt] if isinstance(wt, str) else _exact_weight(wt)
    # Q, N, R in closed form (eq. 14) for point-mass layouts (the paper's
    # included).  With rigid bodies the products of C's entries (lever arms,
    # several inertias, rational functions where the warp enters) cost more
    # to canonicalise than the whole rest of the derivation, so the generated
    # cost function forms C' W C numerically from the printed C, D and
    # weights (exact to rounding).
    numeric_cost = any(isinstance(b, RigidBody) for b in layout.bodies)
    clean = (lambda m: m) if numeric_cost else _clean
    Q = clean(C.T * W * C)
    N = clean(C.T * W * D)
    R = clean(D.T * W * D)

    # Coordinates q = T x + E h: the bodies' and the nodes' with a position state.
    shown = [i for i, c in enumerate(coords) if c[0] not in roles or roles[c[0]].position]
    disturbance_definitions = tuple(
        f"{r.elevation}' + {layout.road_cutoff}*{r.elevation}" if shaped else f"{r.elevation}'"
        for r in layout.roads)
    return SymbolicModel(
        layout=layout,
        parameters=tuple(s[p] for p in layout.parameters()),
        weights=tuple(s[w] for w in layout.weights()),
        states=x,
        state_names=tuple(f"x{i}" for i in range(1, n + 1)),
        state_definitions=tuple(state_definitions),
        state_units=tuple(state_units),
        disturbances=dist,
        disturbance_definitions=disturbance_definitions,
        controls=u,
        outputs=tuple(out_names),
        output_units=tuple(units),
        output_definitions=tuple(definitions),
        coordinates=tuple(coords[i][2] for i in shown),
        coordinate_units=tuple("m" if coords[i][1] == "heave" else "rad" for i in shown),
        road_states=shaped,
        eoms=tuple(eoms),
        generalised=g,
        mass_matrix=M,
        forcing=F,
        accelerations=G,
        solved=solved,
        A=A, B1=B1, B2=B2, C=C, D=D, Q=Q, N=N, R=R,
        T=_clean(Qw.extract(shown, list(range(n)))), E=_clean(E.extract(shown, list(range(nr)))),
        numeric_cost=numeric_cost,
        weight_vector=sp.Matrix([W[i, i] for i in range(W.rows)]),
        node_states=tuple((nd.name, roles[nd.name], owned[nd.name]) for nd in layout.nodes),
        D1=D1,
    )


def _refuse_feedthrough(layout: Layout, o: object) -> None:
    """Refuse an output that contains the white road velocity, naming the dampers that carry it."""
    roads = {r.name for r in layout.roads}
    dampers = [e.name for e in layout.elements
               if isinstance(e, Damper) and (owner(e.a) in roads or owner(e.b) in roads)]
    why = (f": dampers {dampers} connect straight to a road, so their force c*(h' - z') carries the road "
           "velocity h' into every acceleration it causes (with or without road_cutoff, h' contains the "
           "white noise d); measure a deflection or relative velocity instead, or put a wheel (a mass on a "
           "tyre spring) between those dampers and the road" if dampers else "")
    raise LayoutError(
        f"output {o.name!r}: it depends directly on the road velocity, so its "
        f"variance under white-noise road velocity would be infinite{why}"
    )


def _refuse_elevations(layout: Layout, z: _Heights, Th: sp.Matrix, g: dict) -> None:
    """Without road states, no spring may be deflected by a road elevation alone (``q = ... + Th h``)."""
    if _is_zero(g["K"] * Th + g["Kh"]):
        return
    bad = []
    for e in layout.elements:
        if isinstance(e, Spring):
            (Ja, Ra), (Jb, Rb) = z.rows(e.a), z.rows(e.b)
            if not _is_zero((Ja - Jb) * Th + Ra - Rb):
                bad.append(e.name)
    raise LayoutError(
        f"springs {bad}: their deflections depend on road elevations (they connect nodes that hang "
        "from different road nodes, as the fourth corner of a full car), so the road elevations must "
        f"be states: give the layout road_cutoff='w0' (any free symbol name) to model each road as a "
        "first-order shaped road h' = -w0*h + d (ISO 8608 above the cut-off w0 in rad/s)"
    )


def _node_levels(g: dict, level: dict, Qw, E, Vw, Hw, Hdw, Uw, shaped: bool) -> tuple:
    """Positions of springs-only nodes, then velocities of damper nodes (module docstring, levels 1-2).

    Returns ``Qw, E, Vw`` with those nodes' rows filled in; ``E`` is the
    positions' part in the road elevations when they are no states.
    """
    K, C = g["K"], g["C"]
    Qw, E, Vw = Qw.copy(), E.copy(), Vw.copy()
    nq = K.rows
    S = [i for i in range(nq) if level.get(i) == "spring"]
    if S:
        others = [i for i in range(nq) if i not in S]
        K_SS, K_SO = K.extract(S, S), K.extract(S, others)
        rhs = -(K_SO * Qw.extract(others, list(range(Qw.cols))) + g["Kh"].extract(S, list(range(Hw.rows))) * Hw)
        rhs += g["Bu"].extract(S, list(range(Uw.rows))) * Uw
        _set_rows(Qw, S, _solve_small(K_SS, rhs))
        if not shaped:
            rhs_h = -(K_SO * E.extract(others, list(range(E.cols))) + g["Kh"].extract(S, list(range(E.cols))))
            _set_rows(E, S, _solve_small(K_SS, rhs_h))
    V = [i for i in range(nq) if level.get(i) == "damper"]
    if V:
        others = [i for i in range(nq) if i not in V]
        rows = lambda m: m.extract(V, list(range(m.cols)))  # noqa: E731
        rhs = -(C.extract(V, others) * Vw.extract(others, list(range(Vw.cols))) + rows(K) * Qw
                + rows(g["Kh"]) * Hw + rows(g["Ch"]) * Hdw) + rows(g["Bu"]) * Uw
        _set_rows(Vw, V, _solve_small(C.extract(V, V), rhs))
    return Qw, E, Vw


def _solve_small(A: sp.Matrix, rhs: sp.Matrix) -> sp.Matrix:
    """``A^-1 rhs`` for the small grounded Laplacian ``A`` of a node level, by adjugate and determinant."""
    det = sp.expand(A.det())
    if det == 0:  # the layout refuses ungrounded groups; this is a guard, not a user error
        raise LayoutError("massless nodes: their balance is singular")
    return _clean(A.adjugate() * rhs / det)


def _set_rows(target: sp.Matrix, rows: list, values: sp.Matrix) -> None:
    for k, i in enumerate(rows):
        target[i, :] = values[k, :]


def _output_row(layout, o, z, hanging, G, Qw, Vw, Hw, Hdw, Uw, E, shaped) -> tuple:
    """The output's row over w = (x, d, u) and its definition text."""
    if isinstance(o, Acceleration):
        J, _ = z.rows(o.body)
        return (J * G).applyfunc(sp.expand), f"{z.name(o.body)}''"
    if isinstance(o, AngularAcceleration):
        i = z.index[(o.body, o.axis)]
        name = [c[2] for c in _coordinates(layout)][i]
        return G[i, :].applyfunc(sp.expand), f"{name}''"
    if isinstance(o, Deflection):
        (Ja, Ra), (Jb, Rb) = z.rows(o.a), z.rows(o.b)
        if not shaped and not _is_zero((Ja - Jb) * E + Ra - Rb):
            raise LayoutError(
                f"output {o.name!r}: nodes {o.a!r} and {o.b!r} hang from different "
                "road nodes, so their relative displacement is not a function of the states "
                "(give the layout a road_cutoff to make the road elevations states)"
            )
        row = (Ja - Jb) * Qw + (Ra - Rb) * Hw
        return row.applyfunc(sp.expand), f"{z.name(o.a)} - {z.name(o.b)}"
    if isinstance(o, RelativeVelocity):
        (Ja, Ra), (Jb, Rb) = z.rows(o.a), z.rows(o.b)
        row = (Ja - Jb) * Vw + (Ra - Rb) * Hdw
        return row.applyfunc(sp.expand), f"{z.name(o.a)}' - {z.name(o.b)}'"
    j = [a.name for a in layout.actuators].index(o.actuator)
    return Uw[j, :], o.actuator


def _exact_weight(w: int | float) -> sp.Rational:
    """A numeric weight as the exact rational of the number the module's ``COST`` prints.

    ``repr`` of a float is the shortest decimal that reads back as that float,
    so ``Rational(repr(w))`` evaluates (an exact integer quotient) to ``w``
    itself: ``Q`` and ``COST`` agree to the last bit.  ``nsimplify`` did not:
    it made 1e-300 zero and 0.30000000000000004 into 3/10.
    """
    if isinstance(w, int):
        return sp.Integer(w)
    return sp.Rational(repr(float(w)))


def _accelerations(M: sp.Matrix, F: sp.Matrix) -> tuple:
    """``(G, solved)``: ``G = M^-1 F`` exactly when M is diagonal, else placeholders.

    A placeholder ``_g<i>_<j>`` stands for entry (i, j) of ``M^-1 F``; it is
    zero only when column j of F vanishes on the inerter-coupled group of
    coordinate i (M is block diagonal over those groups).
    """
    nb = M.rows
    if M.is_diagonal():
        return sp.Matrix(nb, F.cols, lambda i, j: sp.expand(F[i, j] / M[i, i])), True
    group = list(range(nb))  # union-find over the nonzero pattern of M

    def find(i: int) -> int:
        while group[i] != i:
            i = group[i]
        return i

    for i in range(nb):
        for j in range(i + 1, nb):
            if M[i, j] != 0 or M[j, i] != 0:
                group[find(i)] = find(j)
    G = sp.zeros(nb, F.cols)
    for i in range(nb):
        members = [k for k in range(nb) if find(k) == find(i)]
        for j in range(F.cols):
            if any(F[k, j] != 0 for k in members):
                G[i, j] = sp.Symbol(f"_g{i}_{j}", real=True)
    return G, False


def _clean(m: sp.Matrix) -> sp.Matrix:
    """Put every entry in a canonical form, so printing is deterministic and zeros are zero.

    ``expand`` then ``factor_terms``: linear in the number of terms, unlike
    ``cancel`` on large rational expressions.  Point-mass layouts give sums
    of monomials in the parameters (powers may be negative), whose expanded
    form is canonical.  Rigid bodies add denominators that are sums (the
    determinants of their small hanging blocks, e.g. ``a + b``); only such
    an entry is brought over one denominator by ``cancel`` (small
    polynomials), so ``a/(a + b) + b/(a + b)`` becomes 1 and an entry that is
    identically zero is 0.
    """
    return m.applyfunc(_canonical)


def _monomial_denominators(e: sp.Expr) -> bool:
    """Whether no denominator of ``e`` is a sum (no ``(a + b)**-1``)."""
    return not any(isinstance(a, sp.Pow) and a.exp.is_negative and a.base.is_Add
                   for a in sp.preorder_traversal(e))


@functools.lru_cache(maxsize=8192)
def _canonical(e: sp.Expr) -> sp.Expr:
    # cached: a derivation cleans each entry at several stages (the rows of T, A and C, Q), so most
    # calls meet an entry already cleaned (the catalogue: 2242 calls, 432 distinct entries)
    e = sp.expand(e)
    if not _monomial_denominators(e):
        return _cancel(e)  # expanded numerator over expanded denominator: canonical
    return sp.factor_terms(e)


def _cancel(e: sp.Expr) -> sp.Expr:
    """``sp.cancel(e)`` of an expanded sum, computed in SymPy's sparse polynomial ring.

    The terms' numerators and denominators are converted together (one ring,
    generators sorted as ``cancel`` sorts them), brought over the lcm of the
    distinct denominators (derive's entries have one or two), and reduced by
    one gcd: what ``cancel`` does, without its ``factor_terms`` and ``Poly``
    conversions of the whole sum (full car: 0.23 s against 1.33 s; the result
    is the same expression, tested).  Anything but a rational function with
    rational coefficients (floats, functions) goes to ``cancel``.
    """
    if not (all(a.is_Symbol or a.is_Rational for a in e.atoms()) and e.is_rational_function()):
        return sp.cancel(e)
    pairs = [t.as_numer_denom() for t in (e.args if e.is_Add else (e,))]
    ring, polys = sring([x for pair in pairs for x in pair])
    numerators, denominators = polys[0::2], polys[1::2]
    distinct = list(dict.fromkeys(denominators))
    common = distinct[0]
    for d in distinct[1:]:
        common = common.lcm(d)
    numerator = ring.zero
    for n, d in zip(numerators, denominators):
        numerator += n * common.exquo(d)
    p, q = numerator.cancel(common)
    return p.as_expr() / q.as_expr()


def _is_zero(m: sp.Matrix) -> bool:
    return all(_canonical(e) == 0 for e in m)
