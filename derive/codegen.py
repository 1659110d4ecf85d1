"""Render derived models into numpy modules from jinja2 template files.

The templates live in ``templates/`` beside this file and run in a strict
environment (:class:`jinja2.StrictUndefined`): a missing variable is an error,
not an empty string.  Expressions go through common-subexpression elimination
and :class:`~.printer.BatchPrinter`.  The header (source, hashes, tool
versions) is written by :func:`avabsorber.vehicle.contract.compose`; its
format and the meaning of each hash are documented there.

Outside text
------------
Everything a template prints goes through :func:`emit`, as one of

- ``literal``: a Python literal, written by
  :func:`avabsorber.vehicle.contract.literal` (ASCII, escaped: evaluates back
  to the value; also how the header writes the layout's file name);
- ``name`` / ``names``: identifiers (``ms``, or ``ms, mn, k``);
- ``text``: one line of docstring text from the safe set of
  :data:`~.layout.SAFE_TEXT` (no quote, backslash, newline or NUL);
- ``code``: a printed expression, assignment target or temporary.

The environment's ``finalize`` hook refuses any ``str`` that did not come out
of :func:`emit` (integers, the matrix sizes, pass), so a template cannot print
raw text by mistake.  Refusals are :class:`UnsafeText`, a ``LayoutError``.

:func:`emit` takes exact ``str`` (and exact ``int``, ``float``, ``tuple``,
``list`` for literals) only: a subclass could pass the check with its
characters and print something else through its ``__str__`` or
``__repr__``.  :class:`~.layout.Layout` hands out plain values, and
:func:`render_model` renders a fresh :meth:`~.layout.Layout.copy`, so a
layout changed after validation is validated again.  The file name is
``emit(name, "name") + ".py"``.

Reserved names
--------------
Inside the generated functions every template name starts with ``_``.
:func:`reserved_names` renders two probe layouts and asks
:func:`avabsorber.vehicle.contract.template_names` which names the templates
use there; :func:`render_model` refuses a layout parameter or weight in that
set, so the set is derived from the templates, not kept by hand.

Runtime helpers
---------------
A generated module prints its matrices and imports the checks of its
arguments, the refusal of non-finite results and the solve for ``G`` from
:mod:`avabsorber.vehicle.generated_support`; it records the helpers' version
as ``SUPPORT_API``, which :func:`inputs_hash` covers and
:func:`avabsorber.vehicle.contract.check_support` checks before a module is
imported.

Mass matrix
-----------
When inerters make the mass matrix non-diagonal, the model's matrices refer to
placeholder entries of ``G = M^-1 F`` (see
:class:`~.equations.SymbolicModel`); each function that needs them builds
``_M`` and ``_F`` and solves for ``_G`` numerically before the entries.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import keyword
import re
import sys
import textwrap
from dataclasses import dataclass
from pathlib import Path

import jinja2
import sympy as sp

from avabsorber.vehicle import contract, generated_support

from .equations import SymbolicModel, derive_model
from .layout import PARAMETER_KINDS, SAFE_TEXT, Layout, LayoutError
from .nonlinear import NonlinearModel, derive_nonlinear
from .printer import BatchPrinter

__all__ = [
    "GeneratedFile",
    "TEMPLATE_DIR",
    "TOOLS",
    "UnsafeText",
    "emit",
    "render_model",
    "render_package_index",
    "inputs_hash",
    "reserved_names",
    "load_layout_file",
]

TEMPLATE_DIR = Path(__file__).parent / "templates"
_DERIVE_DIR = Path(__file__).parent
# The derive modules whose code shapes a generated file (lagrange.py, paper.py,
# cli.py and regenerate.py only check, document or drive, so they are not inputs).
_SHAPING_MODULES = ("layout.py", "equations.py", "kinematics.py", "nonlinear.py", "printer.py", "codegen.py")
TOOLS = {"sympy": sp.__version__, "jinja2": jinja2.__version__}
# The packages whose entry points take a model's values as **values beside their own
# arguments (``contract.runtime_keywords``): the vehicle layer and the applications.
_RUNTIME_PACKAGES = ("avabsorber.vehicle", "avabsorber.apps")

_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_CODE = re.compile(r"[A-Za-z0-9_ .,()*/+\-\[\]]*\Z")


class UnsafeText(LayoutError):
    """A value that cannot be printed safely in the requested form."""


class _Safe(str):
    """A str that came out of :func:`emit`."""


@dataclass(frozen=True)
class GeneratedFile:
    """A rendered file: its name in the output folder and its full text."""

    name: str
    text: str


def emit(value: object, as_: str) -> str:
    """The one gate from values to template output (see the module docstring).

    Parameters
    ----------
    value : object
        The value to print.
    as_ : {"literal", "name", "names", "text", "code"}
        The form to print it in.

    Raises
    ------
    UnsafeText
        ``value`` is not of that form (e.g. a name with a newline, text with
        a quote, a non-finite number as a literal).
    """
    if as_ == "literal":
        try:
            return _Safe(contract.literal(value))
        except (TypeError, ValueError) as exc:
            raise UnsafeText(str(exc)) from None
    if as_ == "names":
        if type(value) not in (list, tuple):
            raise UnsafeText(f"expected a list of names, got {type(value).__name__}")
        return _Safe(", ".join(emit(v, "name") for v in value))
    if type(value) is not str:
        # Not even a str subclass: its __str__ could differ from the characters checked.
        raise UnsafeText(f"expected a str to print as {as_}, got {type(value).__name__} "
                         f"{str.__repr__(value) if isinstance(value, str) else _describe(value)}")
    if as_ == "name":
        ok = bool(_IDENTIFIER.match(value)) and not keyword.iskeyword(value)
    elif as_ == "text":
        ok = bool(SAFE_TEXT.match(value))
    elif as_ == "code":
        ok = bool(_CODE.match(value))
    else:
        raise ValueError(f"as_ must be literal, name, names, text or code; got {as_!r}")
    if not ok:
        raise UnsafeText(f"{value!r:.80} cannot be printed as {as_}")
    return _Safe(value)


def _describe(value: object) -> str:
    """At most 60 characters of ``repr(value)``, or its type if that fails."""
    try:
        return f"{repr(value):.60}"
    except Exception:  # a hostile __repr__ must not hide the refusal
        return f"<{type(value).__name__}>"


def _finalize(value: object) -> object:
    """Refuse template output that did not pass :func:`emit` (exact ints excepted)."""
    if type(value) is _Safe or type(value) is int:
        return value
    raise UnsafeText(
        f"template printed {type(value).__name__} {_describe(value)} without a filter "
        "(literal, name, names, text or code)"
    )


@functools.lru_cache(maxsize=1)
def _environment() -> jinja2.Environment:
    """The template environment (built once: templates compile on first use)."""
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(TEMPLATE_DIR)),
        undefined=jinja2.StrictUndefined,
        autoescape=False,
        keep_trailing_newline=True,
        trim_blocks=True,
        lstrip_blocks=True,
        finalize=_finalize,
    )
    for form in ("literal", "name", "names", "text", "code"):
        env.filters[form] = functools.partial(_filter, as_=form)
    return env


def _filter(value: object, as_: str) -> str:
    """:func:`emit` as a template filter; an undefined variable stays a jinja2 UndefinedError."""
    if isinstance(value, jinja2.Undefined):
        value._fail_with_undefined_error()
    return emit(value, as_)


def _sources() -> list:
    """The files that determine a generated module, in a fixed order."""
    files = sorted(TEMPLATE_DIR.glob("*.j2"))
    files += [_DERIVE_DIR / name for name in _SHAPING_MODULES]
    files.append(Path(contract.__file__))
    return files


def inputs_hash(layout_source: bytes) -> str:
    """SHA-256 of the layout source, the templates, the derive modules that shape the code
    and the version of the runtime helpers the code imports (``generated_support.SUPPORT_API``)."""
    h = hashlib.sha256()
    h.update(b"layout\0" + layout_source + b"\0")
    h.update(b"support-api\0" + str(generated_support.SUPPORT_API).encode() + b"\0")
    for path in _sources():
        h.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def _assignments(name: str, matrix: sp.Matrix) -> list:
    """(target, entry) pairs of the nonzero entries, row-major."""
    return [(f"{name}[{i}, {j}]", e) for (i, j), e in sorted(matrix.todok().items())]


def _cse_block(matrices: list, printer: BatchPrinter, prefix: str) -> dict:
    """CSE over all entries of ``matrices`` [(name, Matrix)], printed."""
    targets = []
    for name, m in matrices:
        targets += _assignments(name, m)
    exprs = [e for _, e in targets]
    replacements, reduced = sp.cse(
        exprs, symbols=sp.numbered_symbols(prefix), order="canonical", list=True
    )
    return {
        "temporaries": [(printer.doprint(s), printer.doprint(e)) for s, e in replacements],
        "allocations": [(name, m.rows, m.cols) for name, m in matrices],
        "assignments": [(t, printer.doprint(e)) for (t, _), e in zip(targets, reduced)],
    }


def _function_body(model: SymbolicModel, matrices: list, printer: BatchPrinter, function: str,
                   names: str) -> dict:
    """The printed body of ``function``, with the solve for G if it needs it.

    ``names`` is the expression of the function's parameter names
    (``_PARAMETERS`` or ``_PARAMETERS + _WEIGHTS``), which the solve uses to
    name the masses and inertances of an ill-conditioned mass matrix.
    """
    body = _cse_block([(f"_{name}", m) for name, m in matrices], printer, "_x")
    body["function"], body["names"] = function, names
    free = set().union(*(m.free_symbols for _, m in matrices))
    used = [(g, i, j) for g, i, j in model.placeholders() if g in free]
    body["solve"] = None
    if used:
        body["solve"] = _solve_prelude(model, printer, used)
    return body


def _solve_prelude(model: SymbolicModel, printer: BatchPrinter, used: list) -> dict:
    """The printed M and F, and the unpacking of the entries ``used`` of G = M^-1 F, for the template."""
    return {
        "prelude": _cse_block([("_M", model.mass_matrix), ("_F", model.forcing)], printer, "_y"),
        "unpack": [(printer.doprint(g), i, j) for g, i, j in used],
        "sizes": (model.mass_matrix.rows, model.forcing.cols),
    }


def _derivative_placeholders(model: SymbolicModel) -> dict:
    """``{g: dg}``: a symbol ``_dg<i>_<j>`` for the derivative of each placeholder of G."""
    return {g: sp.Symbol(f"_d{str(g)[1:]}", real=True) for g, _, _ in model.placeholders()}


def _diff(e: sp.Expr, s: sp.Symbol, free: set) -> sp.Expr:
    """d e / d s by the sum, product and power rules, ``free`` being the symbols of ``e``.

    The entries are sums of monomials in the parameters (negative powers too),
    rigid bodies add sums raised to numeric powers (their denominators); for
    these the rules build the result directly, where SymPy's general ``diff``
    (a Derivative object per term) cost most of a render.  Anything else (a
    function, a symbolic exponent) is left to ``diff``.
    """
    if s not in free:
        return sp.S.Zero
    if e == s:
        return sp.S.One
    if e.is_Add or e.is_Mul:
        parts = []
        for k, a in enumerate(e.args):
            d = _diff(a, s, a.free_symbols)
            if d != 0:
                parts.append(d if e.is_Add else sp.Mul(*e.args[:k], d, *e.args[k + 1:]))
        return sp.Add(*parts)
    if e.is_Pow and e.exp.is_number:
        return e.exp * e.base ** (e.exp - 1) * _diff(e.base, s, free)
    return sp.diff(e, s)


def _printed_cse(targets: list, printer: BatchPrinter, prefix: str) -> tuple:
    """(temporaries, assignments) of ``[(target, expression)]`` after one CSE, printed."""
    replacements, reduced = sp.cse([e for _, e in targets], symbols=sp.numbered_symbols(prefix),
                                   order="canonical", list=True)
    return ([(printer.doprint(v), printer.doprint(e)) for v, e in replacements],
            [(t, printer.doprint(e)) for (t, _), e in zip(targets, reduced)])


def _derivative_body(model: SymbolicModel, matrices: list, printer: BatchPrinter, function: str,
                     names: str, wrt: list, numeric_cost: bool = False) -> dict:
    """The printed body of ``function``, the derivatives of ``matrices`` with respect to ``wrt``.

    The results ``_d<name>`` have a leading parameter axis P (the names asked
    for).  Each symbol of ``wrt`` whose derivative is not identically zero has a
    block of its own (its own common-subexpression elimination), run only when
    asked for: the explicit derivative of the entries, and of M and F.

    Where the matrices refer to the placeholders g of G = M^-1 F, the chain
    rule adds sum_g (d entry / d g) dg: the derivatives dG = M^-1 (dF - dM G) of
    every asked parameter are solved at once (numerically, as the base
    functions solve for G), and the chain term, the same expression for every
    parameter, is printed once and evaluated over the whole P axis.  With
    ``numeric_cost`` the matrices are C, D and the weight vector w, and the
    template forms dQ = dC' W C + C' W dC + C' dW C (and N, R alike) over P.
    """
    dg = _derivative_placeholders(model)
    free = set().union(*(m.free_symbols for _, m in matrices))
    uses_g = bool(free & dg.keys())
    body = {"function": function, "names": names, "numeric_cost": numeric_cost, "solve": None, "chain": None,
            "allocations": [(f"_d{name}", m.rows, m.cols) for name, m in matrices], "blocks": []}
    if numeric_cost:
        body["base"] = _cse_block([(f"_{name}", m) for name, m in matrices], printer, "_x")
    if uses_g:
        body["solve"] = _solve_prelude(model, printer, model.placeholders())
        targets = []
        for name, m in matrices:
            d = m.applyfunc(lambda e: sp.Add(*(_diff(e, g, e.free_symbols) * dg[g]
                                               for g in sorted(e.free_symbols & dg.keys(), key=str))))
            targets += [((f"_d{name}", i, j), d[i, j]) for i in range(d.rows) for j in range(d.cols) if d[i, j] != 0]
        # targets (name, i, j): the template writes name[:, i, j], the whole axis P
        temporaries, assignments = _printed_cse(targets, printer, "_v")
        body["chain"] = {"unpack": [(printer.doprint(dg[g]), i, j) for g, i, j in model.placeholders()],
                         "temporaries": temporaries, "assignments": assignments}
    # the nonzero entries and their symbols, once: each parameter's block differentiates those it is in
    entries = [(f"_d{name}", m) for name, m in matrices]
    if uses_g:
        entries += [("_dM", model.mass_matrix), ("_dF", model.forcing)]
    entries = [(f"{name}[_i, {i}, {j}]", e, e.free_symbols)
               for name, m in entries for (i, j), e in sorted(m.todok().items())]
    for p in wrt:
        targets = [(target, d) for target, e, free in entries if (d := _diff(e, p, free)) != 0]
        if targets:
            temporaries, assignments = _printed_cse(targets, printer, "_x")
            body["blocks"].append({"parameter": str(p), "temporaries": temporaries, "assignments": assignments})
    return body


def _weight_unit(reference: str, unit: str) -> str:
    table = {
        ("m/s^2", "m"): "1/s^4",
        ("m/s^2", "m/s"): "1/s^2",
        ("m/s^2", "N"): "1/kg^2",
        ("m/s^2", "m/s^2"): "1",
    }
    return table.get((reference, unit), f"({reference})^2/({unit})^2")


def _parameter_info(layout: Layout, params: list) -> list:
    kinds = layout.parameter_kinds()
    positive = layout.positive_coefficients()
    body_of = {}
    for b in layout.bodies:
        for attr in ("mass", "pitch_inertia", "roll_inertia"):
            body_of.setdefault(getattr(b, attr, ""), (attr.replace("_", " "), b))
    info = []
    for p in params:
        unit, rule = PARAMETER_KINDS[kinds[p]]
        rule = "positive" if p in positive else rule  # a massless node's balance divides by it
        if p in body_of:
            attr, b = body_of[p]
            what = f"{attr} of body {b.name}" + (f" ({b.description})" if b.description else "")
        elif kinds[p] == "length":
            what = "lever arm (length) of " + ", ".join(_points_using(layout, p))
        elif kinds[p] == "frequency":
            what = "road cut-off frequency w0 of the shaped roads h' = -w0*h + d"
        else:
            what = _element_text(layout, p)
        info.append({"name": p, "kind": kinds[p], "unit": unit, "rule": rule, "what": what})
    return info


def _nonlinear_parameter_info(layout: Layout, nl: NonlinearModel) -> list:
    """Name, kind, unit, rule, what and default of each parameter of the layout's limits."""
    what: dict = {}
    for part in layout.limits:
        label = type(part).__name__
        target = getattr(part, "name", "") or getattr(part, "spring", "") or getattr(part, "damper", "") \
            or getattr(part, "actuator", "")
        if label == "SemiActive":
            target = f"{part.actuator} with damper {part.damper}"
        for attr in ("gap", "stiffness", "progression", "compression", "rebound", "force", "time_constant",
                     "rate", "c_min", "c_max"):
            sym = getattr(part, attr, "")
            if sym:
                what.setdefault(sym, f"{attr.replace('_', ' ')} of {label} {target}")
    info = []
    for name, kind in zip(nl.parameters, nl.parameter_kinds):
        unit, rule = PARAMETER_KINDS[kind]
        info.append({"name": name, "kind": kind, "unit": unit, "rule": rule, "what": what[name],
                     "default": float(nl.defaults[name])})
    return info


def _laws(nl: NonlinearModel, printer: BatchPrinter, names: list) -> dict:
    """The element laws: phi, dphi/de, dphi/dv of each element after one CSE, the events after another.

    Also phi alone after its own CSE (a simulation's right-hand side needs no derivatives), and for each
    of the three the parameters it uses as (name, position in ``names``), so that a bound law gathers
    only those per member.
    """
    J = len(nl.laws)
    forces = _printed_cse([(k, law[k]) for k in range(3) for law in nl.laws], printer, "_w")
    phi_only = _printed_cse([(0, law[0]) for law in nl.laws], printer, "_w")
    events = _printed_cse([(3, law[3]) for law in nl.laws], printer, "_w")
    printed = [e for _, e in forces[1]]

    def used(expressions) -> dict:
        free = {str(s) for e in expressions for s in sp.sympify(e).free_symbols}
        at = [(name, i) for i, name in enumerate(names) if name in free]
        return {"names": [name for name, _ in at], "all": ", ".join(f"_flat[{i}]" for _, i in at),
                "some": ", ".join(f"_flat[{i}][_members]" for _, i in at)}

    return {"temporaries": forces[0], "phi": printed[:J], "de": printed[J:2 * J], "dv": printed[2 * J:],
            "phi_temporaries": phi_only[0], "phi_only": [e for _, e in phi_only[1]],
            "event_temporaries": events[0], "events": [e for _, e in events[1]],
            "force_parameters": used(law[k] for law in nl.laws for k in range(3)),
            "phi_parameters": used(law[0] for law in nl.laws),
            "event_parameters": used(law[3] for law in nl.laws)}


def _nonlinear_context(model: SymbolicModel, printer: BatchPrinter) -> dict:
    layout = model.layout
    nl = derive_nonlinear(layout, model)
    info = _nonlinear_parameter_info(layout, nl)
    J = len(nl.names)
    return {
        "J": J,
        "nonlinear_names": list(nl.names),
        "nonlinear_kinds": list(nl.kinds),
        "nonlinear_ends": [tuple(e) for e in nl.ends],
        "nl_names": list(nl.parameters),
        "nl_kinds": list(nl.parameter_kinds),
        "nl_units": [p["unit"] for p in info],
        "nl_parameters": info,
        "actuator_limits": list(nl.actuator_limits),
        "semi_active": list(nl.semi_active),
        "semi_active_damping": list(nl.semi_active_damping),
        "nonlinear_matrices_body": _function_body(
            nl.augmented, [("Bf", nl.Bf), ("Df", nl.Df), ("Ce", nl.Ce), ("Cv", nl.Cv), ("Dv", nl.Dv)], printer,
            "nonlinear_matrices", "_PARAMETERS"),
        "actuator_rates_body": _function_body(nl.augmented, [("Ca", nl.Ca), ("Da", nl.Da)], printer,
                                              "actuator_rates", "_PARAMETERS"),
        "law_unpack": [(str(s), array, j) for array, symbols in (("_e", nl.e), ("_v", nl.v), ("_e_static", nl.e_static))
                       for j, s in enumerate(symbols)],
        "laws": _laws(nl, printer, [str(p) for p in model.parameters] + list(nl.parameters)),
    }


def _context(model: SymbolicModel, inputs: str) -> dict:
    layout = model.layout
    printer = BatchPrinter()
    params = [str(p) for p in model.parameters]
    param_info = _parameter_info(layout, params)
    units = dict(zip(model.outputs, model.output_units))
    reference_unit = next((units[o] for o, w in layout.cost if not isinstance(w, str)), "cost")
    weights = [{"name": w, "output": o, "unit": _weight_unit(reference_unit, units[o])}
               for o, w in layout.cost if isinstance(w, str)]
    description = layout.description or f"model {layout.name}"
    reference = "Derived from its layout by avabsorber.derive" + (
        f"; see {layout.reference}." if layout.reference else ".")
    return {
        "title": description[:1].upper() + description[1:],
        "reference_lines": textwrap.wrap(reference, 76),
        "inputs_hash": inputs,
        "support_api": generated_support.SUPPORT_API,
        "name": layout.name,
        "parameters": param_info,
        "parameter_names": params,
        "parameter_kinds": [p["kind"] for p in param_info],
        "parameter_units": [p["unit"] for p in param_info],
        "weights": weights,
        "weight_names": [str(w) for w in model.weights],
        "state_names": list(model.state_names),
        "state_definitions": list(model.state_definitions),
        "state_units": list(model.state_units),
        "states": list(zip(model.state_names, model.state_definitions, model.state_units)),
        "controls": [str(u) for u in model.controls],
        "control_info": [(a.name, a.a, a.b) for a in layout.actuators],
        "disturbances": [str(d) for d in model.disturbances],
        "disturbance_info": [(r.velocity, definition, r.name)
                             for r, definition in zip(layout.roads, model.disturbance_definitions)],
        "road_states": model.road_states,
        "nodes": [_node_text(model, *entry) for entry in model.node_states],
        "road_cutoff": layout.road_cutoff,
        "road_names": [r.name for r in layout.roads],
        "road_positions": [r.position for r in layout.roads],
        "coordinate_names": list(model.coordinates),
        "coordinate_units": list(model.coordinate_units),
        "coordinate_info": list(zip(model.coordinates, model.coordinate_units)),
        "nq": len(model.coordinates),
        "output_names": list(model.outputs),
        "output_definitions": list(model.output_definitions),
        "output_units": list(model.output_units),
        "output_roles": [layout.output_roles()[o] for o in model.outputs],
        "body_points": _body_points(layout),
        "outputs": list(zip(model.outputs, model.output_definitions, model.output_units,
                            [o.description for o in layout.outputs])),
        "cost": [(o, w if isinstance(w, str) else float(w)) for o, w in layout.cost],
        "n": len(model.states),
        "m": len(model.controls),
        "p": len(model.outputs),
        "nd": len(model.disturbances),
        "solve_needed": not model.solved,
        "state_space_body": _function_body(
            model, [("A", model.A), ("B1", model.B1), ("B2", model.B2)], printer, "state_space",
            "_PARAMETERS"),
        "outputs_body": _function_body(
            model, [("C", model.C), ("D", model.D)], printer, "outputs", "_PARAMETERS"),
        "coordinates_body": _function_body(
            model, [("T", model.T), ("E", model.E)], printer, "coordinates", "_PARAMETERS"),
        "numeric_cost": model.numeric_cost,
        "cost_body": _function_body(
            model, [("C", model.C), ("D", model.D), ("w", model.weight_vector)] if model.numeric_cost
            else [("Q", model.Q), ("N", model.N), ("R", model.R)], printer, "cost",
            "_PARAMETERS + _WEIGHTS"),
        "state_space_derivatives_body": _derivative_body(
            model, [("A", model.A), ("B1", model.B1), ("B2", model.B2)], printer,
            "state_space_derivatives", "_PARAMETERS", model.parameters),
        "outputs_derivatives_body": _derivative_body(
            model, [("C", model.C), ("D", model.D)], printer, "outputs_derivatives", "_PARAMETERS",
            model.parameters),
        "cost_derivatives_body": _derivative_body(
            model, [("C", model.C), ("D", model.D), ("w", model.weight_vector)] if model.numeric_cost
            else [("Q", model.Q), ("N", model.N), ("R", model.R)], printer, "cost_derivatives",
            "_PARAMETERS + _WEIGHTS", model.parameters + model.weights, model.numeric_cost),
        **_nonlinear_context(model, printer),
    }


def _node_text(model: SymbolicModel, name: str, role: object, states: tuple) -> tuple:
    """``(node, lines)``: what the node's force balance makes of it and its states, as docstring lines."""
    index = {s: i for i, s in enumerate(model.state_names)}
    listed = "; ".join(f"{s} = {model.state_definitions[index[s]]} [{model.state_units[index[s]]}]"
                       for s in states)
    what = {
        "inerter": "an inerter attaches: its acceleration is solved with the bodies' (its inertance "
                   "is its inerters')",
        "damper": "dampers and no inerter: its velocity follows from the dampers' force balance",
        "spring": "springs only: its position follows from the springs' force balance",
    }[role.level]
    if states:
        held = f"states {listed}" if len(states) > 1 else f"state {listed}"
    else:
        held = {"inerter": "no state (inerters only: series inerters combine)",
                "damper": "no state (no spring: its position enters no force)",
                "spring": "no state (eliminated: series springs combine)"}[role.level]
    return name, textwrap.wrap(f"{what}; {held}.", 74, initial_indent=f"z{name}: ", subsequent_indent="    ")


def _body_points(layout: Layout) -> list:
    """``[("s.fl", (("zs", 1, ""), ("thetas", -1, "a"), ("phis", 1, "wf"))), ...]``: each named point's height
    as a sum of sign * lever arm (1 where empty) * coordinate, ``z - x theta + y phi`` (kinematics)."""
    out = []
    for b in layout.bodies:
        dofs = getattr(b, "dofs", ())
        for p in getattr(b, "points", ()):
            terms = []
            for dof, coordinate in zip(dofs, b.coordinates()):
                arm, sign = {"heave": ("", 1), "pitch": (p.x, -1), "roll": (p.y, 1)}[dof]
                if dof != "heave" and not arm:
                    continue  # a point on the axis: the angle does not move it
                if arm.startswith("-"):
                    arm, sign = arm[1:], -sign
                terms.append((coordinate, sign, arm))
            out.append((f"{b.name}.{p.name}", tuple(terms)))
    return out


def _points_using(layout: Layout, symbol: str) -> list:
    """``["s.front (x)", ...]``: the points whose lever arm is ``symbol``."""
    return [f"{b.name}.{p.name} ({axis})" for b in layout.bodies for p in getattr(b, "points", ())
            for axis, arm in (("x", p.x), ("y", p.y)) if arm.lstrip("-") == symbol]


def _element_text(layout: Layout, symbol: str) -> str:
    for e in layout.elements:
        for attr in ("stiffness", "damping", "inertance"):
            if getattr(e, attr, None) == symbol:
                return f"{attr} of {type(e).__name__.lower()} {e.name} between {e.a} and {e.b}"
    return symbol


def _render(template: str, context: dict) -> str:
    return _environment().get_template(template).render(**context)


@functools.lru_cache(maxsize=1)
def _runtime_keywords() -> dict:
    """:func:`contract.runtime_keywords` of the runtime packages, read once a process (signatures are fixed)."""
    return contract.runtime_keywords(_RUNTIME_PACKAGES)


def _check_reserved(layout: Layout) -> None:
    """Refuse a parameter or weight that the templates use as a name in the functions,
    or that a runtime entry point takes beside the model's values (``W``, ``errors``, ...)."""
    symbols = layout.parameters() + layout.weights() + layout.nonlinear_parameters()
    clash = [s for s in symbols if s in reserved_names()]
    if clash:
        raise LayoutError(
            f"layout {layout.name!r}: {', '.join(map(repr, clash))} "
            "is a name the generated code uses; rename it"
        )
    keywords = _runtime_keywords()
    clash = [s for s in symbols if s in keywords]
    if clash:
        raise LayoutError(
            f"layout {layout.name!r}: {', '.join(f'{s!r} (an argument of {keywords[s]})' for s in clash)} "
            "is a name the runtime takes beside the model's values, so a value of that name could "
            "never be passed; rename it"
        )


def render_model(layout: Layout, layout_source: bytes, source: str | None = None) -> GeneratedFile:
    """Derive ``layout`` and render its module.

    Parameters
    ----------
    layout : Layout
        The model description.
    layout_source : bytes
        The text of the file that defines it (hashed into the header).
    source : str, optional
        How the header names the layout (e.g. its file name; any text: it is
        written as an escaped literal); defaults to the layout's name.

    The layout rendered is ``layout.copy()``: validated again, in the exact
    classes, whatever was done to ``layout`` after it was built.
    """
    if not isinstance(layout, Layout):
        raise TypeError(f"layout must be a Layout, got {type(layout).__name__}")
    layout = layout.copy()
    if isinstance(source, str):
        source = str.__str__(source)  # its characters, not a subclass's __repr__
    _check_reserved(layout)
    model = derive_model(layout)
    inputs = inputs_hash(layout_source)
    body = _render("model.py.j2", _context(model, inputs))
    name = emit(layout.name, "name") + ".py"
    return GeneratedFile(name, contract.compose(layout.name if source is None else source, inputs, TOOLS, body))


def render_package_index(names: list, layout_sources: list) -> GeneratedFile:
    """Render ``__init__.py`` of the generated package, listing ``names``."""
    inputs = inputs_hash(b"\0".join(layout_sources))
    body = _render("package_init.py.j2", {"models": list(names)})
    return GeneratedFile("__init__.py", contract.compose("the catalogue", inputs, TOOLS, body))


@functools.lru_cache(maxsize=1)
def reserved_names() -> frozenset:
    """Names the templates bind or read inside the generated functions.

    Derived by rendering two probe layouts (with and without an inerter, so
    both function shapes are seen) and reading their functions with
    :func:`avabsorber.vehicle.contract.template_names`.
    """
    names: set = set()
    for probe in _probe_layouts():
        text = _render("model.py.j2", _context(derive_model(probe), "0" * 64))
        names |= contract.template_names(text)
    return frozenset(names)


def _probe_layouts() -> tuple:
    from .layout import (
        Acceleration, Actuator, ActuatorForce, ActuatorLimit, AsymmetricDamper, Body, Contact, Damper,
        Deflection, Inerter, RelativeVelocity, Road, SemiActive, Spring, Stop,
    )

    def probe(with_inerter: bool) -> Layout:
        extra = (Inerter("probe_b", "probe_a", "probe_c", "probe_qb"),) if with_inerter else ()
        return Layout(
            name="probe",
            bodies=(Body("probe_a", "probe_qma", "probe_k1"), Body("probe_c", "probe_qmc", "probe_k2")),
            roads=(Road("probe_road", "probe_h", "probe_d"),),
            elements=(
                Spring("probe_k1", "probe_a", "probe_road", "probe_qk1"),
                Damper("probe_c1", "probe_c", "probe_a", "probe_qc1"),
                Spring("probe_k2", "probe_c", "probe_a", "probe_qk2"),
                Actuator("probe_u", "probe_c", "probe_a"),
            ) + extra,
            outputs=(
                Acceleration("probe_acc", "probe_a"),
                Deflection("probe_stroke", "probe_c", "probe_a"),
                RelativeVelocity("probe_speed", "probe_c", "probe_a"),
                ActuatorForce("probe_force", "probe_u"),
            ),
            cost=(("probe_acc", 1), ("probe_stroke", "probe_qw1"), ("probe_force", "probe_qw2")),
            limits=(Stop("probe_stop", "probe_c", "probe_a", "probe_qg", "probe_qks", progression="probe_qk3"),
                    Stop("probe_rebound", "probe_c", "probe_a", "probe_qg", "probe_qks", side="rebound"),
                    Contact("probe_k1"), AsymmetricDamper("probe_c1", "probe_qcc", "probe_qcr"),
                    ActuatorLimit("probe_u", "probe_qf", "probe_qt", "probe_qr"),
                    SemiActive("probe_u", "probe_c1", "probe_qcmin", "probe_qcmax")),
            defaults={"probe_qg": 1.0, "probe_qks": 1.0, "probe_qk3": 1.0, "probe_qcc": 1.0, "probe_qcr": 1.0,
                      "probe_qf": 1.0, "probe_qt": 1.0, "probe_qr": 1.0, "probe_qcmin": 1.0, "probe_qcmax": 1.0},
        )

    return probe(False), probe(True)


def load_layout_file(path: str | Path) -> tuple:
    """Execute a layout file and return ``(LAYOUT, source bytes)``.

    Any exception while the file runs, ``SystemExit`` and
    ``KeyboardInterrupt`` included, becomes a :class:`LayoutError` that names
    the file: a layout that calls ``sys.exit(0)`` must not make ``derive``
    succeed having done nothing.
    """
    path = Path(path)
    if not path.is_file():
        raise LayoutError(f"{path}: no such layout file")
    try:
        source = path.read_bytes()
    except OSError as exc:
        raise LayoutError(f"{path}: cannot read it ({exc.strerror or exc})") from None
    try:
        code = compile(source, str(path), "exec")
    except SyntaxError as exc:
        raise LayoutError(f"{path}:{exc.lineno}: syntax error: {exc.msg}") from None
    except ValueError as exc:  # e.g. NUL bytes
        raise LayoutError(f"{path}: not Python source: {exc}") from None
    module_name = f"_avabsorber_layout_{hashlib.sha256(str(path.resolve()).encode()).hexdigest()[:16]}"
    spec = importlib.util.spec_from_loader(module_name, loader=None, origin=str(path))
    module = importlib.util.module_from_spec(spec)
    module.__file__ = str(path)
    try:
        exec(code, module.__dict__)
    except LayoutError as exc:
        raise LayoutError(f"{path}: {exc}") from None
    except SystemExit as exc:
        raise LayoutError(f"{path}: it called exit ({exc.code!r}) while being loaded") from None
    except KeyboardInterrupt:
        raise LayoutError(f"{path}: interrupted while being loaded") from None
    except BaseException as exc:  # the user's file failed: say where
        raise LayoutError(f"{path}: {type(exc).__name__}: {exc}") from None
    finally:
        sys.modules.pop(module_name, None)
    layout = module.__dict__.get("LAYOUT")
    if not isinstance(layout, Layout):
        raise LayoutError(f"{path}: it must define LAYOUT = Layout(...), found {type(layout).__name__}")
    return layout, source
