"""Declarative description of a lumped vertical vehicle model.

A layout is pure data: bodies, two-node elements (springs, dampers, inerters,
actuators), road contact nodes, named performance outputs and the weighted
cost built from them.  Every body hangs from a parent node (a body or a road)
through one of its elements; the displacement state of the body is the
deflection of that element (child minus parent) and its velocity state is its
absolute velocity, bodies in layout order.  For the paper's model this is
exactly the state vector of Reina and Delle Rose (2016), eq. (4).

Layout names become Python identifiers in generated code, so every name is
checked here: a layout can never inject code into a generated module.  Names
may not start with ``_``: the generated code keeps every name of its own
``_``-prefixed, so no layout name can shadow one (the code generator also
refuses a layout symbol that equals a name the templates use, a set it derives
from the templates themselves; see :mod:`avabsorber.vehicle.contract`).

Rigid bodies (:class:`RigidBody`) have heave, pitch and roll (any subset),
named attachment :class:`Point` s at lever arms that are parameters, and hang
from one element per degree of freedom; elements and outputs refer to a
point as ``"body.point"`` (a rigid body's own name is its centre of mass).
Several roads are several disturbance channels.  Where a spring's
deflection depends on the elevation difference of two roads (the warp of a
full car), the layout names a cut-off ``road_cutoff`` and every road
elevation becomes a state of a first-order shaped road (see
:mod:`avabsorber.derive.equations`).

Massless nodes (:class:`Node`, in the layout's ``nodes``) join elements
without inertia (a top mount, the midpoint of an inerter in series with a
damper).  Their force balance decides their states, by what attaches:

- an inerter: the node's acceleration is solved with the bodies'
  (inertance); its velocity ``z<node>'`` is a state when a damper or a
  spring attaches too, its position when a spring does (inerters only:
  series inerters combine, no state);
- dampers and no inerter: its velocity follows algebraically from the
  dampers' force balance (series dampers combine); its position is a state
  when a spring attaches too (a spring in series with a damper, the Maxwell
  top mount: one first-order state);
- springs only: its position follows algebraically (series springs
  combine); it is eliminated.

So no state is one that no force depends on (no artificial zero mode).  A
node whose position is a state names the spring or damper it hangs from
(``hangs_from``), whose deflection (node minus far end) is that state; the
other nodes name none.  Refused: a node to which fewer than two elements
attach or only actuators (dangling: its balance would fix an element's force
to zero); nodes joined only to each other by springs (dampers, inerters)
where their own kind solves them, so that their common motion is free
(e.g. a node among dampers only to other damper-only nodes, or nodes
joined by inerters to no body: a singular, degenerate algebraic loop).
Dampers of a node without inertance and inerters at a node are positive
parameters (at zero the node's balance would divide by zero).

Every output has a role (:data:`OUTPUT_ROLES`: comfort, road_holding,
travel, control_effort or none), given as ``role=`` or inferred by
:meth:`Layout.output_roles`; the runtime's defaults (tables, a_w, tyre
load, comparisons) read roles, never output names.

Validation runs part by part (``_validate`` calls one short check per
part); the tree of bodies is the one :meth:`Layout.parents` answers.

A :class:`Layout` holds plain values only.  Before validating, it copies every
part into its exact class (a subclass of :class:`Body` with properties that
answer differently on each access is read once), every ``str`` into an exact
``str`` of its characters (a ``str`` subclass's ``__str__``, ``__repr__``,
``__format__``, ``__eq__`` and ``__hash__`` are never used: they could show the
validator one text and the code generator another) and every numeric weight
into an exact ``int`` or ``float`` (numpy scalars are accepted as numbers).
"""

from __future__ import annotations

import dataclasses
import keyword
import math
import numbers
import re
import sys
from dataclasses import dataclass
from typing import Union

from avabsorber.vehicle.contract import ROLES
from avabsorber.vehicle.generated_support import HUGE, TINY

__all__ = [
    "LayoutError",
    "SAFE_TEXT",
    "WEIGHT_RANGE",
    "Body",
    "Node",
    "NodeRole",
    "RigidBody",
    "Point",
    "DOFS",
    "Road",
    "Spring",
    "Damper",
    "Inerter",
    "Actuator",
    "Acceleration",
    "Deflection",
    "RelativeVelocity",
    "ActuatorForce",
    "AngularAcceleration",
    "Stop",
    "Contact",
    "AsymmetricDamper",
    "ActuatorLimit",
    "SemiActive",
    "STOP_SIDES",
    "OUTPUT_ROLES",
    "Layout",
    "owner",
]


class LayoutError(ValueError):
    """A layout that cannot describe a model; the message names the element."""


_IDENTIFIER = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")
# A layout's name becomes a file <name>.py: named like a module that Python,
# numpy or the runtime import, it would shadow that module wherever its folder
# is on sys.path (a layout named "numpy" breaks "import numpy" there).
_MODULE_NAMES = frozenset(sys.stdlib_module_names) | {"numpy", "scipy", "avabsorber"}
# Numeric weights: magnitudes whose squares and products stay finite floats
# (the generated functions' own range of parameter magnitudes).
WEIGHT_RANGE = (TINY, HUGE)
# Free text lands in docstrings and comments; keep it to one printable line
# without quotes or backslashes so it cannot close a string literal.
SAFE_TEXT = re.compile(r"[A-Za-z0-9 _.,;:()+\-*/=<>'^%&\[\]{}|~?!@#$²³·−–—αβγδεζηθλμνξπρστφψωΔ]*\Z")


def _check_name(kind: str, name: object, where: str = "") -> str:
    """Return ``name`` if it is a safe identifier, else raise naming it."""
    label = f"{kind} {name!r}" + (f" ({where})" if where else "")
    if not isinstance(name, str):
        raise LayoutError(f"{label}: a name must be a str, got {type(name).__name__}")
    if name.startswith("_"):  # before the pattern, which would refuse it with a vaguer message
        raise LayoutError(f"{label}: {name!r} starts with '_', which is reserved for generated code")
    if not _IDENTIFIER.match(name):
        raise LayoutError(
            f"{label}: names must be ASCII identifiers (a letter, then letters, "
            "digits or underscores)"
        )
    if keyword.iskeyword(name) or keyword.issoftkeyword(name):
        raise LayoutError(f"{label}: {name!r} is a Python keyword")
    return name


def _plain(value: object) -> object:
    """``value`` as plain data: a ``str`` (or subclass) becomes an exact ``str`` of its characters.

    ``str.__str__`` copies the characters without calling anything the
    subclass overrides.  Other values are returned as they are (the checks
    refuse what is not a ``str`` where a name or text is expected).
    """
    return str.__str__(value) if isinstance(value, str) else value


def _plain_weight(value: object) -> object:
    """A weight as an exact ``str``, ``int`` or ``float``; anything else unchanged (refused later).

    Integers (also numpy's) stay exact up to 2**53 and become floats beyond;
    other real numbers (numpy floats, fractions) become floats, read once.
    """
    if isinstance(value, str):
        return str.__str__(value)
    if isinstance(value, bool):
        return value
    try:
        if isinstance(value, numbers.Integral):
            number = int(value)
            return number if abs(number) <= 2**53 else float(number)
        if isinstance(value, numbers.Real):
            return float(value)
    except (OverflowError, TypeError, ValueError):
        return value
    return value


def _part(part: object, classes: tuple) -> object:
    """A copy of ``part`` in its exact layout class with plain field values, or ``part`` if it is none."""
    cls = next((c for c in classes if isinstance(part, c)), None)
    if cls is None:
        return part
    return cls(**{f.name: _plain(getattr(part, f.name)) for f in dataclasses.fields(cls)})


def _cost_term(term: object) -> object:
    """A cost term as an exact ``(str, weight)`` tuple, or ``term`` if it is no tuple."""
    if not isinstance(term, tuple):
        return term
    items = tuple(term)
    if len(items) != 2:
        return items
    return (_plain(items[0]), _plain_weight(items[1]))


def _check_text(kind: str, name: str, text: object) -> str:
    if not isinstance(text, str):
        raise LayoutError(f"{kind} {name!r}: description must be a str, got {type(text).__name__}")
    if not SAFE_TEXT.match(text):
        bad = sorted({ch for ch in text if not SAFE_TEXT.match(ch)})
        raise LayoutError(
            f"{kind} {name!r}: description may not contain {bad!r} "
            "(one line of text, no quotes or backslashes)"
        )
    return text


@dataclass(frozen=True)
class Body:
    """A rigid body moving vertically.

    Parameters
    ----------
    name : str
        Node name; the body's coordinate is ``z<name>`` (``"s"`` gives ``zs``).
    mass : str
        Symbol of its mass (kg), e.g. ``"ms"``.
    hangs_from : str
        Name of the element that connects it to its parent node.
    description : str
        One line of text for docstrings.
    """

    name: str
    mass: str
    hangs_from: str
    description: str = ""


@dataclass(frozen=True)
class Node:
    """A massless node between elements; its coordinate is ``z<name>`` (m).

    Parameters
    ----------
    name : str
        Node name, referred to by elements (and outputs) as bodies are.
    hangs_from : str
        The spring or damper attached to it whose deflection (node minus far
        end) is its position state: required exactly when its position is a
        state (a spring and a damper or an inerter attach), ``""`` otherwise.
    description : str
        One line of text for docstrings.
    """

    name: str
    hangs_from: str = ""
    description: str = ""


@dataclass(frozen=True)
class NodeRole:
    """What a massless node's force balance makes of it (see the module docstring).

    ``level`` is ``"inerter"`` (its acceleration is solved with the bodies'),
    ``"damper"`` (its velocity is algebraic) or ``"spring"`` (its position is
    algebraic); ``position`` and ``velocity`` say which are states.
    """

    level: str
    position: bool
    velocity: bool


# Degrees of freedom of a rigid body, in state order, and their coordinate prefixes.
DOFS = ("heave", "pitch", "roll")
_DOF_PREFIX = {"heave": "z", "pitch": "theta", "roll": "phi"}
_LEVER = re.compile(r"(-?)([A-Za-z][A-Za-z0-9_]*)\Z")


@dataclass(frozen=True)
class Point:
    """A named attachment point of a :class:`RigidBody`.

    Parameters
    ----------
    name : str
        Referred to as ``"<body>.<name>"`` by elements and outputs.
    x, y : str
        Lever arms from the centre of mass: ``x`` forward, ``y`` to the left
        (metres), each ``""`` (zero), a length symbol (``"a"``) or a negated
        one (``"-b"``).  Length symbols are positive parameters.
    description : str
        One line of text for docstrings.
    """

    name: str
    x: str = ""
    y: str = ""
    description: str = ""


@dataclass(frozen=True)
class RigidBody:
    """A rigid body with heave, pitch and roll (any subset, in that order).

    Small angles: the height of a point at lever arms (x, y) is derived in
    :mod:`avabsorber.derive.kinematics` from the rotation matrices
    (``z - x*theta + y*phi``: a positive pitch lowers the front, a positive
    roll raises the left side).  Principal axes at the centre of mass, so its
    inertia is ``diag(mass, pitch_inertia, roll_inertia)``.

    Parameters
    ----------
    name : str
        Body name; its coordinates are ``z<name>``, ``theta<name>``, ``phi<name>``.
    mass : str
        Mass symbol (kg); needed with heave.
    hangs_from : tuple of str
        One element per degree of freedom (a body with d degrees of freedom
        hangs from d elements); their deflections are its displacement states.
    dofs : tuple of str
        A nonempty subset of ``("heave", "pitch", "roll")``, in that order.
    pitch_inertia, roll_inertia : str
        Moments of inertia (kg*m^2) about the lateral and longitudinal axes
        through the centre of mass; needed with pitch and roll.
    points : tuple of Point
        Named attachment points.
    description : str
        One line of text for docstrings.
    """

    name: str
    mass: str
    hangs_from: tuple
    dofs: tuple = ("heave", "pitch")
    pitch_inertia: str = ""
    roll_inertia: str = ""
    points: tuple = ()
    description: str = ""

    def inertia(self, dof: str) -> str:
        """The symbol of the inertia of ``dof`` (mass, pitch or roll inertia)."""
        return {"heave": self.mass, "pitch": self.pitch_inertia, "roll": self.roll_inertia}[dof]

    def coordinates(self) -> tuple:
        """Names of its generalised coordinates, e.g. ``("zs", "thetas")``."""
        return tuple(_DOF_PREFIX[d] + self.name for d in self.dofs)

    def point(self, name: str) -> Point:
        for p in self.points:
            if p.name == name:
                return p
        raise KeyError(name)


@dataclass(frozen=True)
class Road:
    """A road contact node with elevation ``h``; each road is its own disturbance channel ``d``.

    Without a road cut-off ``d = h'`` (white noise in the paper); with the
    layout's ``road_cutoff`` w0, ``h' = -w0*h + d`` and ``h`` is a state.
    ``position`` is the contact's lever arm along the vehicle (``"a"``,
    ``"-b"`` or ``""``, a longitudinal length symbol of the layout's points,
    one of their ``x``), from which the runtime computes the wheelbase delay
    of each road; a lateral arm (a ``y`` only) is refused, since it would
    become a delay.
    """

    name: str
    elevation: str = "h"
    velocity: str = "d"
    description: str = "road elevation at the contact point"
    position: str = ""


@dataclass(frozen=True)
class Spring:
    """Linear spring between nodes ``a`` and ``b``: force ``-k (za - zb)`` on ``a``."""

    name: str
    a: str
    b: str
    stiffness: str


@dataclass(frozen=True)
class Damper:
    """Viscous damper between ``a`` and ``b``: force ``-c (za' - zb')`` on ``a``."""

    name: str
    a: str
    b: str
    damping: str


@dataclass(frozen=True)
class Inerter:
    """Inerter between ``a`` and ``b``: force ``-b (za'' - zb'')`` on ``a``."""

    name: str
    a: str
    b: str
    inertance: str


@dataclass(frozen=True)
class Actuator:
    """Force actuator with control input ``name``: ``+u`` on ``a``, ``-u`` on ``b``."""

    name: str
    a: str
    b: str


@dataclass(frozen=True)
class Acceleration:
    """Output: absolute vertical acceleration of ``body`` or of a point ``"body.point"`` (m/s^2)."""

    name: str
    body: str
    description: str = ""
    role: str = ""


@dataclass(frozen=True)
class Deflection:
    """Output: relative displacement ``za - zb`` (m); ends are nodes or ``"body.point"``."""

    name: str
    a: str
    b: str
    description: str = ""
    role: str = ""


@dataclass(frozen=True)
class RelativeVelocity:
    """Output: relative velocity ``za' - zb'`` (m/s)."""

    name: str
    a: str
    b: str
    description: str = ""
    role: str = ""


@dataclass(frozen=True)
class ActuatorForce:
    """Output: force of ``actuator`` (N)."""

    name: str
    actuator: str
    description: str = ""
    role: str = ""


@dataclass(frozen=True)
class AngularAcceleration:
    """Output: pitch or roll acceleration (``axis``) of a rigid ``body`` (rad/s^2)."""

    name: str
    body: str
    axis: str = "pitch"
    description: str = ""
    role: str = ""


@dataclass(frozen=True)
class Stop:
    """A bump or rebound stop between nodes ``a`` and ``b``: a force pair ``+phi`` on ``a``, ``-phi`` on ``b``.

    The gap is measured from the static equilibrium (the design ride height);
    ``e`` is the deflection ``za - zb`` from its static value.  A bump stop
    touches when ``e < -gap``, penetration ``p = -gap - e`` and
    ``phi = +(k p + k3 p^3)``; a rebound stop when ``e > gap``, ``p = e - gap``
    and ``phi = -(k p + k3 p^3)``.  Its switching surface is ``p = 0``.

    Parameters
    ----------
    name : str
        Element name (a nonlinear element: one column of ``Bf``).
    a, b : str
        Nodes (bodies, points ``"body.point"``, roads, massless nodes with a position).
    gap : str
        Symbol of the gap [m], positive.
    stiffness : str
        Symbol of the contact stiffness k [N/m], positive.
    side : {"bump", "rebound"}
        Which way it stops the deflection.
    progression : str
        Symbol of the cubic stiffness k3 [N/m^3], nonnegative, or ``""`` (none).
    """

    name: str
    a: str
    b: str
    gap: str
    stiffness: str
    side: str = "bump"
    progression: str = ""


@dataclass(frozen=True)
class Contact:
    """The named :class:`Spring` pushes only (a tyre: it lifts off).

    With ``e_static`` its static deflection (negative: compressed) and ``e`` the
    deviation, the spring carries ``-k (e_static + e)`` while
    ``e_static + e < 0`` and nothing otherwise, so the correction to the
    linear spring is ``phi = k max(e_static + e, 0)`` on its end ``a``.
    Switching surface ``e_static + e = 0``.
    """

    spring: str


@dataclass(frozen=True)
class AsymmetricDamper:
    """The named :class:`Damper` with rebound damping ``c_r`` (``v > 0``) and compression ``c_c`` (``v < 0``).

    The linear model keeps the damper's ``damping`` c, the equivalent linear
    damper (for a sinusoid, describing function: ``c = (c_c + c_r)/2``); the
    correction is ``phi = -(c_r - c) v`` for ``v > 0`` and ``-(c_c - c) v`` for
    ``v < 0``, ``v = za' - zb'``.  Switching surface ``v = 0``.

    Parameters
    ----------
    damper : str
        The damper element.
    compression, rebound : str
        Symbols of c_c and c_r [N*s/m], nonnegative.
    """

    damper: str
    compression: str
    rebound: str


@dataclass(frozen=True)
class ActuatorLimit:
    """Limits of the named actuator, applied to its control input by the runtime simulation (not in phi).

    Parameters
    ----------
    actuator : str
        The actuator element.
    force : str
        Symbol of the force limit F_max [N]: ``|F| <= F_max``.
    time_constant : str
        Symbol of the lag tau [s] of ``F' = (u_cmd - F)/tau``, or ``""`` (none).
    rate : str
        Symbol of the rate limit r [N/s]: ``|F'| <= r``, or ``""`` (none).
    """

    actuator: str
    force: str
    time_constant: str = ""
    rate: str = ""


@dataclass(frozen=True)
class SemiActive:
    """The named actuator and the damper in parallel with it (same two nodes) as one semi-active damper.

    Total force on the common end ``a`` of the actuator
    ``F = -c_nom v + u`` (c_nom the damper's ``damping``, ``v`` the actuator's
    ``za' - zb'``), constrained to ``F = -c v`` with ``c`` in
    ``[c_min, c_max]`` (dissipative only), i.e. ``u`` between
    ``(c_nom - c_max) v`` and ``(c_nom - c_min) v``; ``u = 0`` is the passive
    damper.

    Parameters
    ----------
    actuator, damper : str
        The actuator and the damper element.
    c_min, c_max : str
        Symbols of the damping range [N*s/m], nonnegative.
    """

    actuator: str
    damper: str
    c_min: str
    c_max: str


# The sides a Stop can take.
STOP_SIDES = ("bump", "rebound")


# What an output is for, so that defaults (r.m.s. tables, a_w, tyre load, comparisons, plots) come from
# roles, not names.  Every output element takes ``role=`` one of these; "" infers it (Layout.output_roles).
# The vocabulary is the runtime's, which reads the roles back from the generated OUTPUT_ROLES.
OUTPUT_ROLES = ROLES

Element = Union[Spring, Damper, Inerter, Actuator]
Output = Union[Acceleration, Deflection, RelativeVelocity, ActuatorForce, AngularAcceleration]

_COEFFICIENT = {Spring: "stiffness", Damper: "damping", Inerter: "inertance"}
PARAMETER_KINDS = {
    "mass": ("kg", "positive"),
    "stiffness": ("N/m", "positive"),
    "damping": ("N*s/m", "nonnegative"),
    "inertance": ("kg", "nonnegative"),
    "inertia": ("kg*m^2", "positive"),
    "length": ("m", "positive"),
    "frequency": ("rad/s", "positive"),
    # kinds of the nonlinear elements' parameters only (NONLINEAR_PARAMETERS)
    "progression": ("N/m^3", "nonnegative"),
    "force": ("N", "positive"),
    "time": ("s", "positive"),
    "rate": ("N/s", "positive"),
}
OUTPUT_UNITS = {
    Acceleration: "m/s^2",
    Deflection: "m",
    RelativeVelocity: "m/s",
    ActuatorForce: "N",
    AngularAcceleration: "rad/s^2",
}


@dataclass(frozen=True)
class Layout:
    """A complete model description.

    Parameters
    ----------
    name : str
        Model name; it becomes the generated module's name.
    bodies, roads, elements, outputs : tuple
        The parts, in order.  Bodies' order fixes the state order.
    cost : tuple of (output name, weight)
        The integrand of the cost, eq. (12): ``sum(weight * output**2)``; a
        weight is a symbol name (e.g. ``"rho1"``) or the number 1.
    description, reference : str
        One line each, copied into docstrings.
    road_cutoff : str
        Symbol of the road cut-off w0 (rad/s), or ``""``.  Given, every road
        elevation is a state of the first-order shaped road ``h' = -w0 h + d``
        (needed where a spring's deflection depends on the elevation
        difference of two roads, as the warp of a full car's fourth corner).
    nodes : tuple of Node
        Massless nodes; their states follow the bodies', in this order.
    limits : tuple
        Nonlinear elements and limits: :class:`Stop`, :class:`Contact`,
        :class:`AsymmetricDamper`, :class:`ActuatorLimit`, :class:`SemiActive`.
        Their symbols are not parameters of the linear model
        (:meth:`nonlinear_parameters`).
    defaults : dict
        Numeric default value of every symbol of ``limits`` (``{"gap_bump": 0.08}``),
        written into the generated module as its documented defaults.
    """

    name: str
    bodies: tuple
    roads: tuple
    elements: tuple
    outputs: tuple
    cost: tuple = ()
    description: str = ""
    reference: str = ""
    road_cutoff: str = ""
    nodes: tuple = ()
    limits: tuple = ()
    defaults: dict = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        for attr in ("name", "description", "reference", "road_cutoff"):
            object.__setattr__(self, attr, _plain(getattr(self, attr)))
        if not isinstance(self.defaults, dict):
            raise LayoutError(f"layout {self.name!r}: defaults must be a dict of symbol: number, "
                              f"got {type(self.defaults).__name__}")
        object.__setattr__(self, "defaults", {_plain(k): _plain_weight(v) for k, v in dict(self.defaults).items()})
        for attr in ("bodies", "roads", "elements", "outputs", "cost", "nodes", "limits"):
            value = getattr(self, attr)
            if not isinstance(value, (tuple, list)):
                raise LayoutError(
                    f"layout {self.name!r}: {attr} must be a tuple, got {type(value).__name__}"
                )
            object.__setattr__(self, attr, tuple(_PLAIN[attr](v) for v in tuple(value)))
        _validate(self)

    def copy(self) -> "Layout":
        """A new, validated :class:`Layout` (the exact class) with the same fields.

        The code generator renders only such a copy, so a layout changed
        after it was validated (``object.__setattr__``) or a subclass that
        overrides its methods cannot reach a generated file unchecked.
        """
        return Layout(**{f.name: getattr(self, f.name) for f in dataclasses.fields(Layout)})

    # Convenience views used by the derivation.
    @property
    def actuators(self) -> tuple:
        return tuple(e for e in self.elements if isinstance(e, Actuator))

    def element(self, name: str) -> Element:
        for e in self.elements:
            if e.name == name:
                return e
        raise KeyError(name)

    def hangs_from(self, body: object) -> tuple:
        """The elements ``body`` (or a node with a position state) hangs from, one per degree of freedom."""
        return (body.hangs_from,) if isinstance(body, (Body, Node)) else tuple(body.hangs_from)

    def hanging(self) -> tuple:
        """The parts whose positions the deflection states fix: bodies, then nodes with a position state."""
        roles = self.node_roles()
        return tuple(self.bodies) + tuple(n for n in self.nodes if roles[n.name].position)

    def node_roles(self) -> dict:
        """Node name -> its :class:`NodeRole`, from the elements that attach to it."""
        out = {}
        for n in self.nodes:
            kinds = {type(e) for e in self.elements if n.name in (owner(e.a), owner(e.b))}
            spring, damper, inerter = Spring in kinds, Damper in kinds, Inerter in kinds
            level = "inerter" if inerter else "damper" if damper else "spring"
            out[n.name] = NodeRole(level, position=spring and level != "spring",
                                   velocity=inerter and (spring or damper))
        return out

    def positive_coefficients(self) -> frozenset:
        """Coefficients a node's balance divides by: its dampers (no inerter there) and its inerters."""
        roles = self.node_roles()
        out = set()
        for e in self.elements:
            for end in (owner(e.a), owner(e.b)):
                role = roles.get(end)
                if role and ((role.level == "damper" and isinstance(e, Damper))
                             or (role.level == "inerter" and isinstance(e, Inerter))):
                    out.add(_coefficient(e))
        return frozenset(out)

    def parent_nodes(self) -> dict:
        """Body (or positioned node) name -> the nodes at the far ends of the elements it hangs from."""
        out = {}
        for b in self.hanging():
            far = []
            for name in self.hangs_from(b):
                e = self.element(name)
                other = e.b if owner(e.a) == b.name else e.a
                if owner(other) not in far:
                    far.append(owner(other))
            out[b.name] = tuple(far)
        return out

    def parents(self) -> dict:
        """The tree of point-mass layouts: body name -> the node it hangs from.

        For a body that hangs from several nodes (a rigid body), its first one.
        """
        return {b: far[0] for b, far in self.parent_nodes().items()}

    def roots(self, node: str) -> frozenset:
        """The road nodes that ``node`` hangs from, through any path (a road is its own)."""
        parents = self.parent_nodes()
        node = owner(node)
        seen, stack, roads = set(), [node], set()
        while stack:
            n = stack.pop()
            if n in seen:
                continue
            seen.add(n)
            if n in parents:
                stack.extend(parents[n])
            else:
                roads.add(n)
        return frozenset(roads)

    def parameters(self) -> tuple:
        """Parameter symbols in order: inertias by body, lever arms, element coefficients, road cut-off."""
        return tuple(self.parameter_kinds())

    def parameter_kinds(self) -> dict:
        """Parameter symbol -> kind (mass, inertia, length, stiffness, ...), in parameter order."""
        kinds: dict = {}
        for b in self.bodies:
            if isinstance(b, Body):
                kinds.setdefault(b.mass, "mass")
                continue
            for dof in b.dofs:
                kinds.setdefault(b.inertia(dof), "mass" if dof == "heave" else "inertia")
        for b in self.bodies:
            for p in getattr(b, "points", ()):
                for arm in (p.x, p.y):
                    if arm:
                        kinds.setdefault(arm.lstrip("-"), "length")
        for e in self.elements:
            attr = _COEFFICIENT.get(type(e))
            if attr:
                kinds.setdefault(getattr(e, attr), attr)
        if self.road_cutoff:
            kinds.setdefault(self.road_cutoff, "frequency")
        return kinds

    def output_roles(self) -> dict:
        """Output name -> its role (one of :data:`OUTPUT_ROLES`): the given ``role=``, else inferred.

        Inferred where the layout says it unambiguously: a vertical
        acceleration of a body (or a point of one) is comfort; a deflection
        between a body and a road is the tyre's, road holding; a deflection
        between two bodies (or nodes) is travel; an actuator force is control
        effort.  Angular accelerations and relative velocities get ``"none"``
        (give ``role=`` to count them).
        """
        roads = {r.name for r in self.roads}
        out = {}
        for o in self.outputs:
            if o.role:
                out[o.name] = o.role
            elif isinstance(o, Acceleration):
                out[o.name] = "comfort"
            elif isinstance(o, ActuatorForce):
                out[o.name] = "control_effort"
            elif isinstance(o, Deflection):
                out[o.name] = "road_holding" if {owner(o.a), owner(o.b)} & roads else "travel"
            else:
                out[o.name] = "none"
        return out

    def nonlinear_elements(self) -> tuple:
        """``((name, kind, a, b, part), ...)``: the force pairs of ``limits`` in phi order.

        ``kind`` is ``"stop"``, ``"contact"`` (named as its spring) or
        ``"damper"`` (an asymmetric damper, named as its damper);
        :class:`ActuatorLimit` and :class:`SemiActive` act on the controls, not in phi.
        """
        out = []
        for part in self.limits:
            if isinstance(part, Stop):
                out.append((part.name, "stop", part.a, part.b, part))
            elif isinstance(part, (Contact, AsymmetricDamper)):
                e = self.element(part.spring if isinstance(part, Contact) else part.damper)
                out.append((e.name, "contact" if isinstance(part, Contact) else "damper", e.a, e.b, part))
        return tuple(out)

    def nonlinear_parameter_kinds(self) -> dict:
        """Symbol of ``limits`` -> its kind (``PARAMETER_KINDS``), in order of first use."""
        kinds: dict = {}
        for part in self.limits:
            for attr, kind in _LIMIT_SYMBOLS[type(part)]:
                sym = getattr(part, attr)
                if sym:
                    kinds.setdefault(sym, kind)
        return kinds

    def nonlinear_parameters(self) -> tuple:
        """The symbols of ``limits`` (NONLINEAR_PARAMETERS), in order of first use."""
        return tuple(self.nonlinear_parameter_kinds())

    def weights(self) -> tuple:
        """Weight symbols of the cost, in order of first use."""
        out: list = []
        for _, w in self.cost:
            if isinstance(w, str) and w not in out:
                out.append(w)
        return tuple(out)


def _coefficient(e: Element) -> str:
    return getattr(e, _COEFFICIENT[type(e)])


def owner(node: str) -> str:
    """The body (or road) a node reference belongs to: ``"s.front"`` -> ``"s"``."""
    return node.split(".", 1)[0]


def _rigid_body(part: object) -> object:
    """A copy of a :class:`RigidBody` with plain fields and its points in the exact class."""
    fields = {f.name: _plain(getattr(part, f.name)) for f in dataclasses.fields(RigidBody)}
    for attr in ("hangs_from", "dofs", "points"):
        value = fields[attr]
        if isinstance(value, (tuple, list)):
            items = tuple(value)
            fields[attr] = tuple(_part(v, (Point,)) for v in items) if attr == "points" else tuple(
                _plain(v) for v in items)
    return RigidBody(**fields)


def _body(part: object) -> object:
    if isinstance(part, RigidBody):
        return _rigid_body(part)
    return _part(part, _BODIES)


_BODIES = (Body,)
_ROADS = (Road,)
_NODES = (Node,)
_ELEMENTS = (Spring, Damper, Inerter, Actuator)
_OUTPUTS = (Acceleration, Deflection, RelativeVelocity, ActuatorForce, AngularAcceleration)
_LIMITS = (Stop, Contact, AsymmetricDamper, ActuatorLimit, SemiActive)
# The symbol fields of each kind of limit and their kinds (PARAMETER_KINDS); "" in a field = none.
_LIMIT_SYMBOLS = {
    Stop: (("gap", "length"), ("stiffness", "stiffness"), ("progression", "progression")),
    Contact: (),
    AsymmetricDamper: (("compression", "damping"), ("rebound", "damping")),
    ActuatorLimit: (("force", "force"), ("time_constant", "time"), ("rate", "rate")),
    SemiActive: (("c_min", "damping"), ("c_max", "damping")),
}
# Fields that may be "" (the part has no such term).
_OPTIONAL = {"progression", "time_constant", "rate"}
_PLAIN = {
    "bodies": _body,
    "roads": lambda v: _part(v, _ROADS),
    "elements": lambda v: _part(v, _ELEMENTS),
    "outputs": lambda v: _part(v, _OUTPUTS),
    "cost": _cost_term,
    "nodes": lambda v: _part(v, _NODES),
    "limits": lambda v: _part(v, _LIMITS),
}


class _Names:
    """Separate namespaces: nodes, elements, outputs, and the symbols that become code."""

    def __init__(self) -> None:
        self.spaces: dict = {"node": {}, "element": {}, "output": {}, "symbol": {}}

    def claim(self, name: str, what: str, space: str = "symbol") -> None:
        taken = self.spaces[space]
        if name in taken:
            raise LayoutError(f"{what} {name!r}: duplicate name, already used by {taken[name]}")
        taken[name] = f"{what} {name!r}"

    def share(self, name: str, kind: str, what: str) -> None:
        """Claim a parameter that several parts may share when it is of the same ``kind``.

        Bodies may share a mass or an inertia symbol (the four wheels of a
        symmetric car), as elements share coefficients; a symbol of one kind
        used as another is refused.
        """
        kinds = self.spaces.setdefault("kind", {})
        if kinds.get(name) == kind:
            return
        self.claim(name, what)
        kinds[name] = kind


def _validate(layout: Layout) -> None:
    """Check every part of ``layout``; raise a LayoutError naming the first bad one."""
    names = _Names()
    _check_header(layout)
    nodes = _check_bodies(layout, names)
    nodes.update(_check_roads(layout, names, nodes))
    nodes.update(_check_nodes(layout, names))
    _check_elements(layout, names, nodes)
    _check_massless(layout)
    _check_tree(layout)
    _check_outputs(layout, names, nodes)
    _check_cost(layout, names)
    _check_cutoff(layout, names)
    _check_limits(layout, names, nodes)
    _check_defaults(layout)


def _check_header(layout: Layout) -> None:
    _check_name("layout", layout.name)
    if layout.name in _MODULE_NAMES:
        raise LayoutError(
            f"layout {layout.name!r}: it is the name of a module Python imports; the generated "
            f"{layout.name}.py would shadow it wherever its folder is on sys.path (rename the layout)"
        )
    _check_text("layout", layout.name, layout.description)
    _check_text("layout", layout.name, layout.reference)
    if not layout.bodies:
        raise LayoutError(f"layout {layout.name!r}: it has no bodies")
    if not layout.roads:
        raise LayoutError(f"layout {layout.name!r}: it has no road node")


def _check_bodies(layout: Layout, names: _Names) -> dict:
    """Bodies and their points; returns node reference -> part (``"s.front"`` -> its Point)."""
    nodes = {}
    lengths: set = set()
    for b in layout.bodies:
        if isinstance(b, RigidBody):
            nodes.update(_check_rigid_body(b, names, lengths))
            continue
        if not isinstance(b, Body):
            raise LayoutError(f"layout {layout.name!r}: bodies must be Body or RigidBody, got {b!r}")
        _check_name("body", b.name)
        _check_text("body", b.name, b.description)
        if not isinstance(b.mass, str) or not b.mass:
            raise LayoutError(f"body {b.name!r}: it has no mass symbol")
        _check_name("mass of body", b.mass, f"body {b.name!r}")
        names.claim(b.name, "body", "node")
        names.claim("z" + b.name, f"coordinate of body {b.name!r}:")
        names.share(b.mass, "mass", f"mass of body {b.name!r}:")
        nodes[b.name] = b
    return nodes


def _check_rigid_body(b: RigidBody, names: _Names, lengths: set) -> dict:
    _check_name("body", b.name)
    _check_text("body", b.name, b.description)
    names.claim(b.name, "body", "node")
    if not isinstance(b.dofs, tuple) or not b.dofs or any(d not in DOFS for d in b.dofs) or \
            tuple(d for d in DOFS if d in b.dofs) != b.dofs:
        raise LayoutError(
            f"body {b.name!r}: dofs must be a nonempty subset of {DOFS} in that order, got {b.dofs!r}")
    for dof in b.dofs:
        attr = {"heave": "mass", "pitch": "pitch_inertia", "roll": "roll_inertia"}[dof]
        sym = getattr(b, attr)
        if not isinstance(sym, str) or not sym:
            raise LayoutError(f"body {b.name!r}: it has {dof} but no {attr} symbol")
        _check_name(f"{attr} of body", sym, f"body {b.name!r}")
        names.share(sym, "mass" if attr == "mass" else "inertia", f"{attr} of body {b.name!r}:")
    for coordinate in b.coordinates():
        names.claim(coordinate, f"coordinate of body {b.name!r}:")
    if not isinstance(b.hangs_from, tuple) or len(b.hangs_from) != len(b.dofs):
        raise LayoutError(
            f"body {b.name!r}: hangs_from must name one element per degree of freedom "
            f"({len(b.dofs)} for {', '.join(b.dofs)}), got {b.hangs_from!r}")
    if not isinstance(b.points, tuple):
        raise LayoutError(f"body {b.name!r}: points must be a tuple of Point, got {b.points!r}")
    nodes = {b.name: b}
    seen: set = set()
    for p in b.points:
        if not isinstance(p, Point):
            raise LayoutError(f"body {b.name!r}: points must be Point, got {p!r}")
        _check_name("point", p.name, f"body {b.name!r}")
        _check_text("point", p.name, p.description)
        if p.name in seen:
            raise LayoutError(f"point {b.name}.{p.name}: duplicate name")
        seen.add(p.name)
        for axis, arm in (("x", p.x), ("y", p.y)):
            _check_lever(b, p, axis, arm, names, lengths)
        nodes[f"{b.name}.{p.name}"] = p
    return nodes


def _check_lever(b: RigidBody, p: Point, axis: str, arm: object, names: _Names, lengths: set) -> None:
    where = f"point {b.name}.{p.name}"
    if not isinstance(arm, str):
        raise LayoutError(f"{where}: lever arm {axis} must be a str ('', 'a' or '-a'), got {arm!r}")
    if not arm:
        return
    match = _LEVER.match(arm)
    if not match:
        raise LayoutError(f"{where}: lever arm {axis} must be '', a length symbol or '-' and one, got {arm!r}")
    sym = match.group(2)
    _check_name(f"lever arm {axis} of point", sym, where)
    if sym not in lengths:
        names.claim(sym, f"length of {where}:")
        lengths.add(sym)


def _check_roads(layout: Layout, names: _Names, body_nodes: dict) -> dict:
    nodes = {}
    for r in layout.roads:
        if not isinstance(r, Road):
            raise LayoutError(f"layout {layout.name!r}: roads must be Road, got {r!r}")
        _check_name("road", r.name)
        _check_name("elevation of road", r.elevation, f"road {r.name!r}")
        _check_name("velocity of road", r.velocity, f"road {r.name!r}")
        _check_text("road", r.name, r.description)
        names.claim(r.name, "road", "node")
        names.claim(r.elevation, f"elevation of road {r.name!r}:")
        names.claim(r.velocity, f"velocity of road {r.name!r}:")
        if not isinstance(r.position, str):
            raise LayoutError(f"road {r.name!r}: position must be a str, got {r.position!r}")
        if r.position:
            _check_road_position(r, body_nodes)
        nodes[r.name] = r
    return nodes


def _check_road_position(r: Road, body_nodes: dict) -> None:
    """A road position is a longitudinal lever arm (a points' ``x``), never a lateral one.

    The runtime turns positions into wheelbase delays (``(x_max - x) / V``,
    :func:`avabsorber.vehicle.delay.model_tracks`); a lateral arm ``y`` taken
    as a position would become a delay between a left and a right wheel.
    """
    arms = [(axis, arm.lstrip("-")) for b in body_nodes.values() for p in getattr(b, "points", ())
            for axis, arm in (("x", p.x), ("y", p.y)) if arm]
    longitudinal = {sym for axis, sym in arms if axis == "x"}
    match = _LEVER.match(r.position)
    if match and match.group(2) not in longitudinal and (("y", match.group(2)) in arms):
        raise LayoutError(
            f"road {r.name!r}: position {r.position!r} is a lateral lever arm (a point's y); position is "
            "where the contact lies along the vehicle, from which the wheelbase delay is computed: give "
            f"a longitudinal arm ({', '.join(sorted(longitudinal)) or 'none'}) or ''")
    if not match or match.group(2) not in longitudinal:
        raise LayoutError(
            f"road {r.name!r}: position must be '', or a longitudinal length symbol of the layout's points "
            f"(their x: {', '.join(sorted(longitudinal)) or 'none'}) with an optional '-', got {r.position!r}")


def _check_nodes(layout: Layout, names: _Names) -> dict:
    nodes = {}
    for n in layout.nodes:
        if not isinstance(n, Node):
            raise LayoutError(f"layout {layout.name!r}: nodes must be Node, got {n!r}")
        _check_name("node", n.name)
        _check_text("node", n.name, n.description)
        if not isinstance(n.hangs_from, str):
            raise LayoutError(f"node {n.name!r}: hangs_from must be a str ('' or an element name), "
                              f"got {n.hangs_from!r}")
        names.claim(n.name, "node", "node")
        names.claim("z" + n.name, f"coordinate of node {n.name!r}:")
        nodes[n.name] = n
    return nodes


def _check_massless(layout: Layout) -> None:
    """Each massless node: not dangling, ``hangs_from`` exactly when its position is a state, solvable."""
    roles = layout.node_roles()
    for n in layout.nodes:
        attached = [e for e in layout.elements if n.name in (owner(e.a), owner(e.b))]
        if len(attached) >= 2 and all(isinstance(e, Actuator) for e in attached):
            raise LayoutError(
                f"node {n.name!r}: only actuators attach to it; its force balance would force their "
                "forces to cancel: attach a spring, damper or inerter")
        if len(attached) < 2:
            found = ", ".join(f"{type(e).__name__.lower()} {e.name!r}" for e in attached) or "no element"
            raise LayoutError(
                f"node {n.name!r}: it is dangling ({found} attached); a massless node carries force "
                "between elements: attach at least two, a spring, damper or inerter among them")
        role = roles[n.name]
        candidates = [e.name for e in attached if isinstance(e, (Spring, Damper))]
        if role.position and not n.hangs_from:
            raise LayoutError(
                f"node {n.name!r}: its position is a state (a spring and a {role.level} attach), so it "
                f"must name the element it hangs from: hangs_from= one of {candidates}")
        if not role.position and n.hangs_from:
            why = {"spring": "springs only: it is eliminated",
                   "damper": "no spring: only its velocity enters, through the dampers",
                   "inerter": "no spring: its position enters no force"}[role.level]
            raise LayoutError(
                f"node {n.name!r}: it has no position state ({why}), so it hangs from nothing; "
                f"drop hangs_from={n.hangs_from!r}")
    for level, kind in (("spring", Spring), ("damper", Damper), ("inerter", Inerter)):
        _check_grounded(layout, roles, level, kind)


def _check_grounded(layout: Layout, roles: dict, level: str, kind: type) -> None:
    """Nodes solved by ``kind``'s balance must reach, through ``kind``, a part outside their group.

    Otherwise the group's common motion is free (a singular balance: for
    inerters, no body's mass carries the nodes' acceleration).
    """
    group = {n for n, r in roles.items() if r.level == level}
    links = [(owner(e.a), owner(e.b)) for e in layout.elements if isinstance(e, kind)]
    bodies = {b.name for b in layout.bodies}
    seen: set = set()
    for start in sorted(group):
        if start in seen:
            continue
        component, stack = set(), [start]
        while stack:
            node = stack.pop()
            if node in component:
                continue
            component.add(node)
            stack += [b if a == node else a for a, b in links if node in (a, b) and (b if a == node else a) in group]
        seen |= component
        outside = {b if a in component else a for a, b in links if (a in component) != (b in component)}
        if level == "inerter":
            outside &= bodies
        if not outside:
            what = {"spring": "springs", "damper": "dampers", "inerter": "inerters"}[level]
            to = "a body" if level == "inerter" else "a body, a road or another kind of node"
            raise LayoutError(
                f"nodes {sorted(component)}: their {what} join them to nothing outside them, so their "
                f"common motion is free (a degenerate algebraic loop); connect one of them through "
                f"a {level} to {to}")


def _check_elements(layout: Layout, names: _Names, nodes: dict) -> None:
    coefficient_kind: dict = {}
    for e in layout.elements:
        if not isinstance(e, (Spring, Damper, Inerter, Actuator)):
            raise LayoutError(f"layout {layout.name!r}: unknown element {e!r}")
        kind = type(e).__name__.lower()
        _check_name(kind, e.name)
        names.claim(e.name, kind, "element")
        if isinstance(e, Actuator):
            names.claim(e.name, f"control of actuator {e.name!r}:")
        _check_ends(kind, e, nodes)
        attr = _COEFFICIENT.get(type(e))
        if attr:
            sym = getattr(e, attr)
            _check_name(f"{attr} of {kind}", sym, f"{kind} {e.name!r}")
            if sym not in coefficient_kind:
                names.claim(sym, f"{attr} of {kind} {e.name!r}:")
                coefficient_kind[sym] = attr
            elif coefficient_kind[sym] != attr:
                raise LayoutError(f"{kind} {e.name!r}: symbol {sym!r} is already a {coefficient_kind[sym]}")


def _check_ends(kind: str, e: Element, nodes: dict) -> None:
    for end in ("a", "b"):
        node = getattr(e, end)
        if not isinstance(node, str) or node not in nodes:
            raise LayoutError(
                f"{kind} {e.name!r}: unknown node {node!r} at end {end!r} (nodes are {sorted(nodes)})"
            )
    if owner(e.a) == owner(e.b):
        raise LayoutError(f"{kind} {e.name!r}: both ends are node {owner(e.a)!r}")
    if isinstance(nodes[e.a], Road) and isinstance(nodes[e.b], Road):
        raise LayoutError(
            f"{kind} {e.name!r}: it connects road nodes {e.a!r} and {e.b!r}, so it acts on no body"
        )
    if isinstance(e, Inerter) and (isinstance(nodes[e.a], Road) or isinstance(nodes[e.b], Road)):
        raise LayoutError(
            f"inerter {e.name!r}: an inerter on a road node would make the road "
            "acceleration an input; connect it between bodies"
        )


def _check_tree(layout: Layout) -> None:
    """Each body (and positioned node) hangs from springs or dampers attached to it; no loops; every road moves something."""
    elements = {e.name: e for e in layout.elements}
    hanging = layout.hanging()
    fixed = {b.name for b in hanging} | {r.name for r in layout.roads}
    used: set = set()
    for b in hanging:
        kind = "node" if isinstance(b, Node) else "body"
        for name in layout.hangs_from(b):
            e = elements.get(name) if isinstance(name, str) else None
            if e is None:
                raise LayoutError(f"{kind} {b.name!r}: hangs_from names unknown element {name!r}")
            if isinstance(e, (Actuator, Inerter)):
                raise LayoutError(
                    f"{kind} {b.name!r}: it hangs from {type(e).__name__.lower()} {e.name!r}; a {kind} "
                    "hangs from a spring or a damper, whose deflection is its displacement state"
                )
            if b.name not in (owner(e.a), owner(e.b)):
                raise LayoutError(
                    f"{kind} {b.name!r}: element {e.name!r} it hangs from connects "
                    f"{e.a!r} and {e.b!r}, not this {kind}"
                )
            far = owner(e.b) if owner(e.a) == b.name else owner(e.a)
            if far not in fixed:
                raise LayoutError(
                    f"{kind} {b.name!r}: it hangs from {type(e).__name__.lower()} {e.name!r}, whose far "
                    f"end {far!r} is a massless node without a position state; hang it from an element "
                    "to a body, a road or a node with a position state")
            if name in used:
                shared = [c.name for c in hanging if name in layout.hangs_from(c)]
                raise LayoutError(f"bodies {shared}: more than one body hangs from the same element"
                                  if len(shared) > 1 else
                                  f"{kind} {b.name!r}: it hangs from element {name!r} twice")
            used.add(name)
    parents = layout.parent_nodes()
    for b in hanging:
        _check_no_loop(b.name, parents, [b.name])
    # A road need not be a root of the hanging tree: a one-degree-of-freedom body (pitch only) on
    # two roads hangs from one of them, the other acts through its element alone (its elevation
    # then enters the forces, which equations.py refuses without a road cut-off, naming it).
    attached = {owner(end) for e in layout.elements if isinstance(e, (Spring, Damper)) for end in (e.a, e.b)}
    for r in layout.roads:
        if r.name not in attached:
            raise LayoutError(f"road {r.name!r}: no spring or damper attaches to it, so it moves nothing; "
                              "connect a spring or damper to it or drop it")


def _check_no_loop(node: str, parents: dict, path: list) -> None:
    for nxt in parents.get(node, ()):
        if nxt in path:
            raise LayoutError(
                f"body {path[0]!r}: no path to a road node (loop {' -> '.join(path + [nxt])})"
            )
        _check_no_loop(nxt, parents, path + [nxt])


def _check_outputs(layout: Layout, names: _Names, nodes: dict) -> None:
    if not layout.outputs:
        # Decided: refused, not supported; a model without outputs has no cost.
        raise LayoutError(f"layout {layout.name!r}: it has no outputs; name at least one")
    bodies = {b.name for b in layout.bodies}
    actuators = {e.name for e in layout.actuators}
    for o in layout.outputs:
        if not isinstance(o, _OUTPUTS):
            raise LayoutError(f"layout {layout.name!r}: unknown output {o!r}")
        _check_name(f"output {type(o).__name__}", o.name)
        _check_text("output", o.name, o.description)
        if not isinstance(o.role, str) or (o.role and o.role not in OUTPUT_ROLES):
            raise LayoutError(f"output {o.name!r}: role must be '' (inferred) or one of "
                              f"{', '.join(OUTPUT_ROLES)}; got {o.role!r}")
        names.claim(o.name, "output", "output")
        if isinstance(o, Acceleration):
            if not isinstance(o.body, str) or o.body not in nodes or owner(o.body) not in bodies:
                raise LayoutError(f"output {o.name!r}: {o.body!r} is not a body or a point of one")
        elif isinstance(o, AngularAcceleration):
            body = nodes.get(o.body) if isinstance(o.body, str) else None
            if not isinstance(body, RigidBody) or o.axis not in ("pitch", "roll") or o.axis not in body.dofs:
                raise LayoutError(
                    f"output {o.name!r}: {o.body!r} must be a rigid body with the degree of freedom "
                    f"{o.axis!r} ('pitch' or 'roll')")
        elif isinstance(o, ActuatorForce):
            if o.actuator not in actuators:
                raise LayoutError(f"output {o.name!r}: {o.actuator!r} is not an actuator")
        else:
            for end in (o.a, o.b):
                if not isinstance(end, str) or end not in nodes:
                    raise LayoutError(f"output {o.name!r}: unknown node {end!r}")
                _check_node_output(layout, o, end)
            if o.a == o.b:
                raise LayoutError(f"output {o.name!r}: both ends are node {o.a!r}")


def _check_node_output(layout: Layout, o: object, end: str) -> None:
    """A deflection needs the node's position, a relative velocity its velocity (module docstring)."""
    role = layout.node_roles().get(end)
    if role is None:
        return
    if isinstance(o, Deflection) and not (role.position or role.level == "spring"):
        raise LayoutError(
            f"output {o.name!r}: massless node {end!r} has no position (no spring attaches to it, "
            "so its position enters no force and is no state); measure a deflection across its elements' other ends")
    if isinstance(o, RelativeVelocity) and not (role.velocity or role.level == "damper"):
        raise LayoutError(
            f"output {o.name!r}: massless node {end!r} has no velocity state ("
            + ("springs only: it is eliminated" if role.level == "spring" else "inerters only: series inerters combine")
            + "); measure a relative velocity across its elements' other ends")


def _check_cost(layout: Layout, names: _Names) -> None:
    symbols = names.spaces["symbol"]
    outputs = {o.name for o in layout.outputs}
    seen: set = set()
    for term in layout.cost:
        if not (isinstance(term, tuple) and len(term) == 2):
            raise LayoutError(f"layout {layout.name!r}: cost terms are (output, weight), got {term!r}")
        out, w = term
        if not isinstance(out, str) or out not in outputs:
            raise LayoutError(f"cost term {out!r}: not an output of the layout")
        if out in seen:
            raise LayoutError(f"cost term {out!r}: duplicate")
        seen.add(out)
        if isinstance(w, str):
            _check_name("weight", w, f"cost term {out!r}")
            if w in symbols and not symbols[w].startswith("weight"):
                raise LayoutError(f"weight {w!r}: duplicate name, already used by {symbols[w]}")
            symbols.setdefault(w, f"weight {w!r}")
        elif not _in_weight_range(w):
            low, high = WEIGHT_RANGE
            raise LayoutError(
                f"cost term {out!r}: weight must be a symbol name or a finite positive number, "
                f"got {w!r} (numbers from {low:g} to {high:g})"
            )


def _check_cutoff(layout: Layout, names: _Names) -> None:
    if not isinstance(layout.road_cutoff, str):
        raise LayoutError(
            f"layout {layout.name!r}: road_cutoff must be '' or a symbol name, got {layout.road_cutoff!r}")
    if layout.road_cutoff:
        _check_name("road cut-off", layout.road_cutoff, f"layout {layout.name!r}")
        names.claim(layout.road_cutoff, "road cut-off frequency:")


def _in_weight_range(w: object) -> bool:
    """Whether ``w`` (after :func:`_plain_weight`) is an int or float within :data:`WEIGHT_RANGE`."""
    if type(w) not in (int, float):
        return False
    try:
        value = float(w)
    except OverflowError:  # an int beyond the float range
        return False
    return math.isfinite(value) and WEIGHT_RANGE[0] <= value <= WEIGHT_RANGE[1]


def _check_limits(layout: Layout, names: _Names, nodes: dict) -> None:
    """Each part of ``limits``: its names, the elements it refers to and its symbols."""
    elements = {e.name: e for e in layout.elements}
    seen: dict = {}  # (kind of part, element) -> the part, so that no element is limited twice
    for part in layout.limits:
        if not isinstance(part, _LIMITS):
            raise LayoutError(f"layout {layout.name!r}: limits must be Stop, Contact, AsymmetricDamper, "
                              f"ActuatorLimit or SemiActive, got {part!r:.80}")
        label = _limit_label(part)
        if isinstance(part, Stop):
            _check_stop(layout, part, names, nodes)
        elif isinstance(part, Contact):
            _check_refers(label, "spring", part.spring, elements, Spring)
        elif isinstance(part, AsymmetricDamper):
            _check_refers(label, "damper", part.damper, elements, Damper)
        elif isinstance(part, ActuatorLimit):
            _check_refers(label, "actuator", part.actuator, elements, Actuator)
        else:
            _check_semi_active(label, part, elements)
        key = (type(part), getattr(part, "spring", "") or getattr(part, "damper", "")
               or getattr(part, "actuator", "") or part.name)
        if key in seen:
            raise LayoutError(f"{label}: {key[1]!r} already has a {type(part).__name__}; give one per element")
        seen[key] = part
        for attr, kind in _LIMIT_SYMBOLS[type(part)]:
            sym = getattr(part, attr)
            if attr in _OPTIONAL and sym == "":
                continue
            _check_name(f"{attr} of", sym, label)
            names.share(sym, "nonlinear " + kind, f"{attr} of {label}:")


def _limit_label(part: object) -> str:
    """How messages name a part of ``limits``: ``stop 'bump'``, ``contact of spring 'kp'``, ..."""
    if isinstance(part, Stop):
        return f"stop {part.name!r}"
    target = {Contact: "spring", AsymmetricDamper: "damper", ActuatorLimit: "actuator",
              SemiActive: "actuator"}[type(part)]
    kind = {Contact: "contact", AsymmetricDamper: "asymmetric damper", ActuatorLimit: "actuator limit",
            SemiActive: "semi-active damper"}[type(part)]
    return f"{kind} of {target} {getattr(part, target)!r}"


def _check_refers(label: str, kind: str, name: object, elements: dict, cls: type) -> None:
    e = elements.get(name) if isinstance(name, str) else None
    if not isinstance(e, cls):
        found = f"a {type(e).__name__.lower()}" if e is not None else "no element"
        known = sorted(n for n, x in elements.items() if isinstance(x, cls))
        raise LayoutError(f"{label}: {name!r} must name a {kind} of the layout ({', '.join(known) or 'none'}), "
                          f"but it is {found}")


def _check_stop(layout: Layout, stop: Stop, names: _Names, nodes: dict) -> None:
    _check_name("stop", stop.name)
    names.claim(stop.name, "stop", "element")
    _check_ends("stop", stop, nodes)
    if stop.side not in STOP_SIDES:
        raise LayoutError(f"stop {stop.name!r}: side must be 'bump' or 'rebound', got {stop.side!r:.40}")
    roles = layout.node_roles()
    for end in (stop.a, stop.b):
        role = roles.get(owner(end))
        if role is not None and not (role.position or role.level == "spring"):
            raise LayoutError(
                f"stop {stop.name!r}: massless node {end!r} has no position (no spring attaches to it), "
                "so its deflection is no function of the states; put the stop across its elements' other ends")


def _check_semi_active(label: str, part: SemiActive, elements: dict) -> None:
    _check_refers(label, "actuator", part.actuator, elements, Actuator)
    _check_refers(label, "damper", part.damper, elements, Damper)
    u, c = elements[part.actuator], elements[part.damper]
    if {u.a, u.b} != {c.a, c.b}:
        raise LayoutError(f"{label}: damper {c.name!r} ({c.a} - {c.b}) is not in parallel with it "
                          f"({u.a} - {u.b}); a semi-active damper is an actuator and a damper between "
                          "the same two nodes")


def _check_defaults(layout: Layout) -> None:
    """A finite default in its kind's range for every symbol of ``limits``, and for nothing else."""
    kinds = layout.nonlinear_parameter_kinds()
    for sym, value in layout.defaults.items():
        if sym not in kinds:
            raise LayoutError(f"layout {layout.name!r}: defaults has {sym!r:.40}, which is no symbol of its "
                              f"limits ({', '.join(kinds) or 'none'})")
        unit, rule = PARAMETER_KINDS[kinds[sym]]
        number = float(value) if type(value) in (int, float) else math.nan
        ok = math.isfinite(number) and (number > 0 if rule == "positive" else number >= 0) and number <= HUGE
        if not ok:
            raise LayoutError(f"default {sym!r}: it must be a finite {rule} number ({kinds[sym]}, {unit}) "
                              f"of at most {HUGE:g}, got {value!r:.40}")
    missing = [s for s in kinds if s not in layout.defaults]
    if missing:
        raise LayoutError(f"layout {layout.name!r}: defaults gives no value for {', '.join(map(repr, missing))}; "
                          "every symbol of its limits needs a documented default")
    for part in layout.limits:
        if isinstance(part, SemiActive) and layout.defaults[part.c_min] > layout.defaults[part.c_max]:
            raise LayoutError(f"{_limit_label(part)}: default {part.c_min} = {layout.defaults[part.c_min]!r} "
                              f"exceeds default {part.c_max} = {layout.defaults[part.c_max]!r}")
