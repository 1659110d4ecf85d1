"""The nonlinear model of a layout: Lur'e matrices and element laws of its ``limits``.

The linear model's states are deviations from the static equilibrium under
gravity.  The nonlinear model adds J force pairs, one per nonlinear element
(:meth:`~.layout.Layout.nonlinear_elements`: stops, unilateral tyres,
asymmetric dampers), each ``+phi`` on its node a and ``-phi`` on b, phi the
correction to the linear model's force::

    x' = A x + B1 d + B2 u + Bf phi(e, v)        y = C x + D u + Df phi
    e  = Ce x                                    (deflection za - zb from its static value)
    v  = Cv x + Dv d                             (its rate za' - zb')
    v_u = Ca x + Da d                            (each actuator's rate across its ends)

Nothing here is derived twice: the layout is derived once more with an
actuator at each element's two nodes (so its force pair enters exactly as an
actuator's does: ``Bf`` and ``Df`` are the new columns of B2 and D) and a
deflection and a relative-velocity output across it (``Ce``, ``Cv`` and
``Dv`` are their rows), by :func:`~.equations.derive_model`.  What outputs
refuse is refused for an element too: a deflection that road elevations
alone change (without road states), and a deflection or rate that the
controls or the element forces enter directly (a massless node's balance:
an algebraic loop).

The element laws are SymPy expressions in the element's ``e``, ``v`` and
static deflection ``e_static``, with their derivatives (``Piecewise``, one
branch per side of the switching surface) and switching functions (zero on
the surface); the code generator prints them.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .equations import SymbolicModel, derive_model
from .layout import (
    Actuator, ActuatorLimit, AsymmetricDamper, Deflection, Layout, LayoutError, RelativeVelocity, SemiActive,
)

__all__ = ["NonlinearModel", "derive_nonlinear", "element_law"]


@dataclass(frozen=True)
class NonlinearModel:
    """The nonlinear part of a layout's model (module docstring).

    ``augmented`` is the layout's model derived with the elements' force pairs
    as extra controls; its M and F are what the matrices' placeholders of
    ``G = M^-1 F`` refer to (inerters).  ``laws`` holds per element
    ``(phi, dphi_de, dphi_dv, event)``; ``e``, ``v``, ``e_static`` are the
    symbols they are written in.
    """

    names: tuple
    kinds: tuple
    ends: tuple
    parameters: tuple  # symbol names of the limits (NONLINEAR_PARAMETERS)
    parameter_kinds: tuple
    defaults: dict
    actuator_limits: tuple  # (actuator, force, time constant, rate) symbol names, "" = none
    semi_active: tuple  # (actuator, damper, c_min, c_max)
    semi_active_damping: tuple  # the damping symbol of each semi-active damper (c_nom)
    augmented: SymbolicModel
    Bf: sp.Matrix
    Df: sp.Matrix
    Ce: sp.Matrix
    Cv: sp.Matrix
    Dv: sp.Matrix
    Ca: sp.Matrix
    Da: sp.Matrix
    e: tuple
    v: tuple
    e_static: tuple
    laws: tuple


def _unique(base: str, taken: set) -> str:
    """``base``, or ``base`` with ``x`` appended until no name of the layout is it."""
    name = base
    while name in taken:
        name += "x"
    taken.add(name)
    return name


def _taken(layout: Layout) -> set:
    """Every name and symbol of ``layout`` (so that the probe names chosen clash with none)."""
    names = {p.name for group in (layout.bodies, layout.roads, layout.nodes, layout.elements, layout.outputs)
             for p in group}
    names |= set(layout.parameters()) | set(layout.weights()) | set(layout.nonlinear_parameters())
    names |= {r.elevation for r in layout.roads} | {r.velocity for r in layout.roads}
    names |= {"z" + p.name for p in layout.bodies + layout.nodes}
    names |= {c for b in layout.bodies for c in getattr(b, "coordinates", lambda: ())()}
    return names


def derive_nonlinear(layout: Layout, model: SymbolicModel) -> NonlinearModel:
    """The Lur'e matrices and element laws of ``layout`` (whose linear model is ``model``).

    Raises
    ------
    LayoutError
        Naming the element whose deflection or rate is no function of the
        states alone (see the module docstring).
    """
    elements = layout.nonlinear_elements()
    taken = _taken(layout)
    forces, deflections, rates, rename = [], [], [], {}
    for name, _, a, b, _ in elements:
        f = _unique(f"force_{name}", taken)
        e = _unique(f"deflection_{name}", taken)
        v = _unique(f"rate_{name}", taken)
        forces.append(Actuator(f, a, b))
        deflections.append(Deflection(e, a, b))
        rates.append(RelativeVelocity(v, a, b))
        rename.update({f: name, e: name, v: name})
    # each actuator's rate across its ends: its power is u times it, and a semi-active damper's law needs it
    actuators = [part for part in layout.elements if isinstance(part, Actuator)]
    actuator_rates = [RelativeVelocity(_unique(f"rate_{a.name}", taken), a.a, a.b) for a in actuators]
    augmented_layout = Layout(
        name=layout.name, bodies=layout.bodies, roads=layout.roads,
        elements=layout.elements + tuple(forces),
        outputs=layout.outputs + tuple(deflections) + tuple(rates) + tuple(actuator_rates),
        road_cutoff=layout.road_cutoff, nodes=layout.nodes)  # no cost: its Q, N, R are not needed
    if not elements and not actuators:  # nothing to add: the linear model is its own augmented model
        augmented = model
    else:
        try:
            augmented = derive_model(augmented_layout,
                                     road_velocity_outputs=frozenset(o.name for o in rates + actuator_rates))
        except LayoutError as exc:
            raise LayoutError(_renamed(str(exc), rename)) from None
    n, m, p, J = len(model.states), len(model.controls), len(model.outputs), len(elements)
    if augmented.A != model.A or augmented.B1 != model.B1:  # a guard: extra controls change no dynamics
        raise LayoutError(f"layout {layout.name!r}: its nonlinear elements changed the linear model")
    Ce, Cv, Ca = augmented.C[p:p + J, :], augmented.C[p + J:p + 2 * J, :], augmented.C[p + 2 * J:, :]
    if any(x != 0 for x in augmented.D[p + 2 * J:, :]):
        raise LayoutError(f"layout {layout.name!r}: an actuator's rate depends directly on the controls (a "
                          "massless node between its ends); its power and a semi-active law need it from the states")
    for rows, what in ((slice(p, p + J), "deflection"), (slice(p + J, p + 2 * J), "rate")):
        D = augmented.D[rows, :]
        for j in range(J):
            if any(x != 0 for x in D[j, :]):
                raise LayoutError(
                    f"nonlinear element {elements[j][0]!r}: its {what} depends directly on the controls or "
                    "the element forces (a massless node between its ends), an algebraic loop; put it "
                    "across the node's elements' other ends")
    e = tuple(sp.Symbol(f"_e{j}", real=True) for j in range(J))
    v = tuple(sp.Symbol(f"_v{j}", real=True) for j in range(J))
    es = tuple(sp.Symbol(f"_s{j}", real=True) for j in range(J))
    laws = tuple(element_law(layout, part, e[j], v[j], es[j]) for j, (*_, part) in enumerate(elements))
    kinds = layout.nonlinear_parameter_kinds()
    return NonlinearModel(
        names=tuple(x[0] for x in elements), kinds=tuple(x[1] for x in elements),
        ends=tuple((x[2], x[3]) for x in elements),
        parameters=tuple(kinds), parameter_kinds=tuple(kinds.values()),
        defaults={s: layout.defaults[s] for s in kinds},
        actuator_limits=tuple((x.actuator, x.force, x.time_constant, x.rate)
                              for x in layout.limits if isinstance(x, ActuatorLimit)),
        semi_active=tuple((x.actuator, x.damper, x.c_min, x.c_max)
                          for x in layout.limits if isinstance(x, SemiActive)),
        semi_active_damping=tuple(layout.element(x.damper).damping
                                  for x in layout.limits if isinstance(x, SemiActive)),
        augmented=augmented,
        Bf=augmented.B2[:, m:], Df=augmented.D[:p, m:], Ce=Ce, Cv=Cv, Dv=augmented.D1[p + J:p + 2 * J, :],
        Ca=Ca, Da=augmented.D1[p + 2 * J:, :],
        e=e, v=v, e_static=es, laws=laws,
    )


def _renamed(message: str, rename: dict) -> str:
    """``message`` with the probe outputs and actuators named as the elements they stand for."""
    for probe, name in sorted(rename.items(), key=lambda kv: -len(kv[0])):
        message = message.replace(repr(probe), f"nonlinear element {name!r}")
    return message


def element_law(layout: Layout, part: object, e: sp.Symbol, v: sp.Symbol, e_static: sp.Symbol) -> tuple:
    """``(phi, dphi_de, dphi_dv, event)`` of one nonlinear element (the laws of :mod:`.layout`).

    ``phi`` is the correction to the linear model's force on the element's
    end a; ``event`` the switching function, zero on its switching surface
    and positive where the element's extra term acts (a stop touches, a tyre
    is lifted off, a damper extends).  On the surface the derivatives are the
    mean of the two one-sided ones: for an asymmetric damper whose linear
    ``c`` is its equivalent ``(c_c + c_r)/2``, ``dphi/dv = 0`` at ``v = 0``, so
    the nonlinear model linearised at the static equilibrium is the linear
    model exactly.
    """
    positive = lambda name: sp.Symbol(name, positive=True)  # noqa: E731  (as derive's symbol table)
    if isinstance(part, AsymmetricDamper):
        c = positive(layout.element(part.damper).damping)
        cc, cr = positive(part.compression), positive(part.rebound)
        event, on, off = v, -(cr - c) * v, -(cc - c) * v
    elif hasattr(part, "gap"):  # a Stop
        k, gap = positive(part.stiffness), positive(part.gap)
        k3 = positive(part.progression) if part.progression else sp.S.Zero
        event = -gap - e if part.side == "bump" else e - gap
        sign = 1 if part.side == "bump" else -1
        on, off = sign * (k * event + k3 * event ** 3), sp.S.Zero
    else:  # a Contact: the spring lifts off where e_static + e > 0
        k = positive(layout.element(part.spring).stiffness)
        event = e_static + e
        on, off = k * event, sp.S.Zero
    phi = sp.Piecewise((on, event > 0), (off, True))

    def derivative(s: sp.Symbol) -> sp.Expr:
        d_on, d_off = sp.diff(on, s), sp.diff(off, s)
        if d_on == d_off:
            return d_on
        return sp.Piecewise((d_on, event > 0), (d_off, event < 0), ((d_on + d_off) / 2, True))

    return phi, derivative(e), derivative(v), event
