"""Bad inputs of the derive area: layouts, the generated functions, load_model, the contract, emit.

Cheap at import: models and modules are built inside the lambdas.
"""

import functools
import importlib

import pytest

__all__ = ["CASES"]

_PAPER = dict(ms=454.5, mn=45.45, md=22.7, k=27625.0, c=2000.0, kp=221000.0, kd=1.3e3, cd=90.0)


def _gen(name="absorber"):
    return importlib.import_module(f"avabsorber.generated.{name}")


def _ss(**change):
    return _gen().state_space(**(_PAPER | change))


def _qc(**change):
    from avabsorber.derive.layout import Acceleration, Body, Damper, Deflection, Layout, Road, Spring

    parts = dict(
        name="qc", bodies=(Body("s", "ms", "k"), Body("n", "mn", "kp")), roads=(Road("road"),),
        elements=(Spring("k", "s", "n", "k"), Damper("c", "s", "n", "c"), Spring("kp", "n", "road", "kp")),
        outputs=(Acceleration("acc", "s"), Deflection("tyre", "n", "road")),
        cost=(("acc", 1), ("tyre", "rho2")),
    )
    return Layout(**(parts | change))


def _layout_classes():
    from avabsorber.derive import layout

    return layout






def _rigid(body=None, roads=None, cutoff="", extra_outputs=(), derive=False):
    """A half car whose body, roads or outputs a case changes; derived when ``derive``."""
    from avabsorber.derive.equations import derive_model
    from avabsorber.derive.layout import (
        Acceleration, Body, Damper, Layout, Point, RigidBody, Road, Spring,
    )

    body = body or RigidBody("s", "ms", ("kf", "kr"), pitch_inertia="Iy",
                             points=(Point("f", x="a"), Point("r", x="-b")))
    layout = Layout(
        name="hc", bodies=(body, Body("nf", "mn", "tf"), Body("nr", "mn", "tr")),
        roads=roads or (Road("front", "hf", "df"), Road("rear", "hr", "dr")),
        elements=(Spring("kf", "s.f", "nf", "k"), Damper("cf", "s.f", "nf", "c"), Spring("kr", "s.r", "nr", "k"),
                  Spring("tf", "nf", "front", "kt"), Spring("tr", "nr", "rear", "kt")),
        outputs=(Acceleration("acc", "s"),) + tuple(extra_outputs), road_cutoff=cutoff,
    )
    return derive_model(layout) if derive else layout


def _rb(**change):
    from avabsorber.derive.layout import Point, RigidBody

    parts = dict(name="s", mass="ms", hangs_from=("kf", "kr"), pitch_inertia="Iy",
                 points=(Point("f", x="a"), Point("r", x="-b")))
    return RigidBody(**(parts | change))


def _classes():
    from avabsorber.derive import layout

    return layout


def _net(*elements, node=None, outputs=(), bodies=()):
    """The quarter car with a massless node ``t`` (or ``node``) and ``elements``, plus outputs or bodies."""
    L = _classes()
    base = _qc()
    return L.Layout(**{**{f: getattr(base, f) for f in ("name", "roads", "cost")},
                       "bodies": base.bodies + tuple(bodies), "nodes": (node or L.Node("t"),),
                       "elements": base.elements + tuple(elements), "outputs": base.outputs + tuple(outputs)})


def _series_inerter(**change):
    values = dict(ms=454.5, mn=45.45, k=27625.0, b=50.0, c=2801.0, kp=221000.0) | change
    return _gen("series_inerter").state_space(**values)


def _emit(value, form):
    from avabsorber.derive.codegen import emit

    return emit(value, form)


def _load(model):
    import avabsorber as av

    return av.load_model(model)


def _literal(value):
    from avabsorber.vehicle.contract import literal

    return literal(value)


def _compose(**change):
    from avabsorber.vehicle.contract import compose

    args = dict(source="x", inputs="0" * 64, tools={"sympy": "1"}, body="") | change
    return compose(**args)


def _weights(**change):
    from avabsorber.vehicle.contract import output_weights

    args = dict(cost_terms=(("a", 1.0), ("b", "w")), outputs=("a", "b"), weights={"w": 1.0}) | change
    return output_weights(**args)


def _inerter_hanging():
    L = _layout_classes()
    return _qc(bodies=(L.Body("s", "ms", "b"), L.Body("n", "mn", "kp")),
               elements=(L.Inerter("b", "s", "n", "b"), L.Spring("kp", "n", "road", "kp")))


def _loop():
    L = _layout_classes()
    return L.Layout(name="loop", bodies=(L.Body("a", "ma", "k1"), L.Body("b", "mb", "k2")),
                    roads=(L.Road("road"),),
                    elements=(L.Spring("k1", "a", "b", "k1"), L.Spring("k2", "b", "a", "k2"),
                              L.Spring("k3", "a", "road", "k3")),
                    outputs=(L.Acceleration("acc", "a"),))


def _hostile_str():
    class Hostile(str):
        def __str__(self):
            return "x\nimport os"

        def __repr__(self):
            return "'x'\nimport os"

    return Hostile


def _two_roads(element):
    L = _layout_classes()
    return _qc(roads=(L.Road("road"), L.Road("r2", "h2", "d2")),
               bodies=(L.Body("s", "ms", "k"), L.Body("n", "mn", "kp"), L.Body("x", "mx", "kx")),
               elements=_qc().elements + (L.Spring("kx", "x", "r2", "kx"), element))


def _inerter_ss(**change):
    values = dict(ms=400.0, mn=40.0, k=2e4, c=1e3, b=10.0, kp=2e5) | change
    return _gen("inerter_suspension").state_space(**values)


def _mutated():
    layout = _qc()
    object.__setattr__(layout, "name", "../evil")
    return _derive(layout)


def _header_edit(line, edit):
    """load_model of the shipped conventional module with one header line edited, in a temporary folder."""
    import tempfile
    from pathlib import Path

    import avabsorber as av

    lines = (Path(_gen("conventional").__file__).read_text()).split("\n")
    lines[line] = edit(lines[line])
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "conventional.py"
        path.write_bytes("\n".join(lines).encode())
        return av.load_model(path)


def _layout_files(*names):
    """render_layout_files of one small layout file per name, in a temporary folder."""
    import tempfile
    from pathlib import Path

    from avabsorber.derive.regenerate import render_layout_files

    with tempfile.TemporaryDirectory() as tmp:
        paths = []
        for i, name in enumerate(names):
            path = Path(tmp) / f"l{i}.py"
            path.write_text("from avabsorber.derive.layout import *\n"
                            f"LAYOUT = Layout(name={name!r}, bodies=(Body('s', 'ms', 'k'),), roads=(Road('road'),),"
                            " elements=(Spring('k', 's', 'road', 'k'),), outputs=(Deflection('x', 's', 'road'),))\n")
            paths.append(path)
        return render_layout_files(paths)


def _write_beside(existing, new):
    """regenerate a layout named ``new`` into a folder holding the module of ``existing``."""
    import tempfile
    from pathlib import Path

    from avabsorber.derive.regenerate import regenerate

    with tempfile.TemporaryDirectory() as tmp:
        regenerate(_layout_files(existing), Path(tmp))
        return regenerate(_layout_files(new), Path(tmp), force=True)


def _derive(layout):
    from avabsorber.derive.codegen import render_model

    return render_model(layout, b"")


# LayoutError and ContractError are ValueError subclasses, UnsafeText a LayoutError:
# the table names ValueError so that nothing is imported here; the message pins the case.
def _qc_with_weight(name):
    """The quarter car with its tyre weight named ``name``."""
    return _qc(cost=(("acc", 1), ("tyre", name)))


CASES = [
    # A value named like an argument of the runtime's entry points could never be passed
    # (sweep(model, W=...) takes W itself); the names come from their signatures.
    pytest.param(lambda: _derive(_qc_with_weight("W")), ValueError, r"'W' \(an argument of avabsorber\.",
                 id="derive-weight-named-W"),
    pytest.param(lambda: _derive(_qc_with_weight("errors")), ValueError, r"'errors' \(an argument of avabsorber\.",
                 id="derive-weight-named-errors"),
    pytest.param(lambda: _derive(_qc_with_weight("model")), ValueError, r"'model' \(an argument of avabsorber\.",
                 id="derive-weight-named-model"),
    # The applications' entry points too (pareto_front(model, ..., weights, **values)).
    pytest.param(lambda: _derive(_qc_with_weight("weights")), ValueError,
                 r"'weights' \(an argument of avabsorber\.(apps\.pareto\.pareto_front|vehicle\.design)\)",
                 id="derive-weight-named-weights"),
    pytest.param(lambda: _derive(_qc_with_weight("vary")), ValueError,
                 r"'vary' \(an argument of avabsorber\.vehicle\.", id="derive-weight-named-vary"),
    # layouts
    pytest.param(lambda: _qc(cost=(("acc", float("inf")),)), ValueError, r"cost term 'acc': weight must be .*finite", id="derive-weight-inf"),
    pytest.param(lambda: _qc(cost=(("acc", float("nan")),)), ValueError, r"cost term 'acc': weight must be", id="derive-weight-nan"),
    pytest.param(lambda: _qc(cost=(("acc", 10**400),)), ValueError, r"cost term 'acc': weight must be", id="derive-weight-huge-int"),
    pytest.param(lambda: _qc(cost=(("acc", True),)), ValueError, r"cost term 'acc': weight must be", id="derive-weight-bool"),
    pytest.param(lambda: _qc(cost=(("acc", 0),)), ValueError, r"cost term 'acc': weight must be", id="derive-weight-zero"),
    pytest.param(lambda: _qc(cost=(("acc", "_w"),)), ValueError, r"weight '_w'.*reserved|weight '_w'.*identifiers", id="derive-weight-private"),
    pytest.param(lambda: _qc(outputs=(), cost=()), ValueError, r"layout 'qc': it has no outputs", id="derive-no-outputs"),
    pytest.param(lambda: _qc(name="a\nb"), ValueError, r"layout 'a\\nb': names must be ASCII identifiers", id="derive-name-newline"),
    pytest.param(lambda: _qc(name="lambda"), ValueError, r"Python keyword", id="derive-name-keyword"),
    pytest.param(lambda: _qc(description="one\ntwo"), ValueError, r"description may not contain \['\\n'\]", id="derive-description-newline"),
    pytest.param(lambda: _qc(description='say "hi"'), ValueError, r"description may not contain", id="derive-description-quote"),
    pytest.param(lambda: _qc(description="back\\slash"), ValueError, r"description may not contain", id="derive-description-backslash"),
    pytest.param(lambda: _qc(description="nul\0"), ValueError, r"description may not contain", id="derive-description-nul"),
    pytest.param(lambda: _qc(bodies="s"), ValueError, r"bodies must be a tuple, got str", id="derive-bodies-type"),
    pytest.param(_inerter_hanging, ValueError, r"body 's': it hangs from inerter 'b'", id="derive-hangs-from-inerter"),
    pytest.param(_loop, ValueError, r"body 'a': no path to a road node \(loop a -> b -> a\)", id="derive-loop"),
    pytest.param(lambda: _qc(elements=(_layout_classes().Spring("k", "s", "moon", "k"),)), ValueError, r"spring 'k': unknown node 'moon'", id="derive-unknown-node"),
    pytest.param(lambda: _qc(bodies=(_layout_classes().Body("s", "ms", "k"), _layout_classes().Body("n", "mn", "k"))), ValueError, r"more than one body hangs from the same element", id="derive-shared-hang"),
    # generated functions
    pytest.param(lambda: _ss(ms=None), TypeError, r"ms must be a real number .*got None$", id="derive-gen-none"),
    pytest.param(lambda: _ss(ms=[454.5, None]), TypeError, r"ms must be .*got None at index \(1,\)", id="derive-gen-none-in-list"),
    pytest.param(lambda: _ss(ms=True), TypeError, r"ms must be .*got bool True", id="derive-gen-bool"),
    pytest.param(lambda: _ss(ms=(454.5, False)), TypeError, r"got False at index \(1,\)", id="derive-gen-bool-in-tuple"),
    pytest.param(lambda: _ss(ms=454.5 + 0j), TypeError, r"ms must be .*got complex", id="derive-gen-complex"),
    pytest.param(lambda: _ss(k=[1.0, 2.0j]), TypeError, r"k must be .*got 2j at index \(1,\)", id="derive-gen-complex-in-list"),
    pytest.param(lambda: _ss(ms=1e-320), ValueError, r"A is not finite: ms = 1e-320 is out of range \(mass, kg\)", id="derive-gen-subnormal-mass"),
    pytest.param(lambda: _gen().cost(**_PAPER, rho1=1.0, rho2=1.0, rho3=1e308 * 10), ValueError, r"rho3 must be finite", id="derive-gen-weight-inf"),
    pytest.param(lambda: _gen().cost(**(_PAPER | {"k": 1e200}), rho1=1.0, rho2=1.0, rho3=1.0), ValueError, r"cost: Q is not finite: k = 1e\+200", id="derive-gen-overflow-cost"),
    pytest.param(lambda: _ss(ms=10**400), ValueError, r"ms must be finite", id="derive-gen-huge-int"),
    pytest.param(lambda: _ss(ms=-1.0), ValueError, r"ms must be finite and positive \(mass, kg\); got -1\.0", id="derive-gen-negative"),
    pytest.param(lambda: _ss(c=float("nan")), ValueError, r"c must be finite and nonnegative", id="derive-gen-nan"),
    pytest.param(lambda: _ss(ms="heavy"), TypeError, r"ms must be a real number .*got str 'heavy'", id="derive-gen-string"),
    pytest.param(lambda: _gen("inerter_suspension").cost(ms=400.0, mn=40.0, k=2e4, c=1e3, b=10.0, kp=1e300, rho1=1.0, rho2=1.0), ValueError, r"Q is not finite: kp = 1e\+300", id="derive-gen-inerter-overflow"),
    # load_model
    pytest.param(lambda: _load(None), TypeError, r"model must be a catalogue name .*got None", id="derive-load-none"),
    pytest.param(lambda: _load(123), TypeError, r"model must be .*got int 123", id="derive-load-int"),
    pytest.param(lambda: _load("no_such_model"), ValueError, r"model must be one of conventional.*'no_such_model' \(no such file\)", id="derive-load-unknown"),
    pytest.param(lambda: _load("/"), ValueError, r"model must be one of .*'/' \(a folder\)", id="derive-load-folder"),
    pytest.param(lambda: _load(__file__), ValueError, r"bad_inputs_derive\.py': not a module generated by avabsorber derive", id="derive-load-not-generated"),
    # the contract and the one escaping gate
    pytest.param(lambda: _literal(float("inf")), ValueError, r"cannot write the non-finite number inf", id="derive-literal-inf"),
    pytest.param(lambda: _literal(None), TypeError, r"cannot write NoneType None as a literal", id="derive-literal-none"),
    pytest.param(lambda: _compose(inputs="xyz"), ValueError, r"inputs must be 64 lowercase hex digits, got 'xyz'", id="derive-compose-hash"),
    pytest.param(lambda: _compose(source=3), TypeError, r"source must be a str, got int", id="derive-compose-source"),
    pytest.param(lambda: _weights(cost_terms=(("zz", 1.0),)), ValueError, r"COST names outputs \['zz'\]", id="derive-weights-unknown-output"),
    pytest.param(lambda: _weights(weights={}), KeyError, r"missing weight 'w' \(of output 'b'\)", id="derive-weights-missing"),
    pytest.param(lambda: _emit("a\nb", "name"), ValueError, r"cannot be printed as name", id="derive-emit-name-newline"),
    pytest.param(lambda: _emit('x"""', "text"), ValueError, r"cannot be printed as text", id="derive-emit-text-quote"),
    pytest.param(lambda: _emit("a; import os", "code"), ValueError, r"cannot be printed as code", id="derive-emit-code-semicolon"),
    pytest.param(lambda: _emit(3, "text"), ValueError, r"expected a str to print as text, got int", id="derive-emit-not-str"),
    pytest.param(lambda: _emit("x", "html"), ValueError, r"as_ must be literal, name, names, text or code; got 'html'", id="derive-emit-form"),
    # hostile str subclasses, extreme weights, names and files that would collide, object arrays, headers
    pytest.param(lambda: _emit(_hostile_str()("ms"), "name"), ValueError, r"expected a str to print as name, got Hostile 'ms'", id="derive-emit-str-subclass"),
    pytest.param(lambda: _emit(_hostile_str()("ms"), "literal"), ValueError, r"cannot write Hostile 'ms' as a literal", id="derive-literal-str-subclass"),
    pytest.param(lambda: _literal(__import__("numpy").float64(1.5)), TypeError, r"cannot write float64 np\.float64\(1\.5\) as a literal", id="derive-literal-numpy"),
    pytest.param(lambda: _compose(source=_hostile_str()("x")), TypeError, r"source must be a str, got Hostile", id="derive-compose-subclass"),
    pytest.param(lambda: _qc(cost=(("acc", 1e-300),)), ValueError, r"cost term 'acc': weight must be .*got 1e-300 \(numbers from 1e-150 to 1e\+150\)", id="derive-weight-tiny"),
    pytest.param(lambda: _qc(cost=(("acc", 1.7976931348623157e308),)), ValueError, r"cost term 'acc': weight must be .*got 1\.79", id="derive-weight-max-float"),
    pytest.param(lambda: _qc(cost=(("acc", __import__("numpy").bool_(True)),)), ValueError, r"cost term 'acc': weight must be", id="derive-weight-numpy-bool"),
    pytest.param(lambda: _qc(cost=(("acc", __import__("decimal").Decimal("2")),)), ValueError, r"cost term 'acc': weight must be", id="derive-weight-decimal"),
    pytest.param(lambda: _qc(cost=(("acc", "1.5"),)), ValueError, r"weight '1\.5' \(cost term 'acc'\): names must be ASCII identifiers", id="derive-weight-numeric-str"),
    pytest.param(lambda: _qc(cost=(("acc", 1, 2),)), ValueError, r"cost terms are \(output, weight\), got \('acc', 1, 2\)", id="derive-cost-triple"),
    pytest.param(lambda: _two_roads(_layout_classes().Spring("kr", "road", "r2", "kr")), ValueError, r"spring 'kr': it connects road nodes 'road' and 'r2', so it acts on no body", id="derive-spring-roads"),
    pytest.param(lambda: _two_roads(_layout_classes().Actuator("ur", "r2", "road")), ValueError, r"actuator 'ur': it connects road nodes", id="derive-actuator-roads"),
    pytest.param(lambda: _qc(name="numpy"), ValueError, r"layout 'numpy': it is the name of a module Python imports", id="derive-name-numpy"),
    pytest.param(lambda: _qc(name="math"), ValueError, r"layout 'math': it is the name of a module", id="derive-name-stdlib"),
    pytest.param(lambda: _qc(bodies=(_layout_classes().Body("s", "ｍｓ", "k"), _layout_classes().Body("n", "mn", "kp"))), ValueError, r"names must be ASCII identifiers", id="derive-name-fullwidth"),
    pytest.param(lambda: _qc(bodies=(_layout_classes().Body("s", "match", "k"), _layout_classes().Body("n", "mn", "kp"))), ValueError, r"'match' is a Python keyword", id="derive-name-soft-keyword"),
    pytest.param(lambda: _qc(bodies=(_layout_classes().Body("s", "__class__", "k"), _layout_classes().Body("n", "mn", "kp"))), ValueError, r"'__class__'", id="derive-name-dunder"),
    pytest.param(lambda: _derive({"name": "qc"}), TypeError, r"layout must be a Layout, got dict", id="derive-render-not-layout"),
    pytest.param(_mutated, ValueError, r"layout '\.\./evil': names must be ASCII identifiers", id="derive-render-mutated"),
    pytest.param(lambda: _ss(ms=__import__("numpy").array([True, 454.5], dtype=object)), TypeError, r"ms must be .*got True at index \(0,\)", id="derive-gen-object-bool"),
    pytest.param(lambda: _ss(ms=__import__("numpy").array(["454.5"], dtype=object)), TypeError, r"ms must be .*got '454\.5' at index \(0,\)", id="derive-gen-object-str"),
    pytest.param(lambda: _ss(ms=__import__("numpy").array([None], dtype=object)), TypeError, r"ms must be .*got None at index \(0,\)", id="derive-gen-object-none"),
    pytest.param(lambda: _ss(ms=__import__("numpy").ma.array([454.5, 1.0], mask=[0, 1])), TypeError, r"ms must be .*masked array with masked entries", id="derive-gen-masked"),
    pytest.param(lambda: _inerter_ss(ms=[400.0, 1e-300], mn=[40.0, 1e-300], b=1.0), ValueError, r"state_space: the mass matrix M .* at batch index \(1,\).* ms = 1e-300, mn = 1e-300, b = 1\.0", id="derive-gen-singular-M"),
    pytest.param(lambda: _inerter_ss(ms=1e-6, mn=1e-6, b=1e4), ValueError, r"state_space: the mass matrix M .*reciprocal condition number 5e-11 < 1e-08", id="derive-gen-ill-conditioned-M"),
    pytest.param(lambda: _header_edit(2, lambda s: s + "\rimport os"), ValueError, r"not a module generated by avabsorber derive", id="derive-load-cr-in-tools"),
    pytest.param(lambda: _header_edit(0, lambda s: s.replace("'conventional'", "'conventional coding=latin-1'")), ValueError, r"not a module generated by avabsorber derive", id="derive-load-coding-line"),
    pytest.param(lambda: _header_edit(0, lambda s: s.replace("'conventional'", "-" * 100000 + "1")), ValueError, r"not a module generated by avabsorber derive", id="derive-load-deep-literal"),
    pytest.param(lambda: _load(b"/no/such/model.py"), ValueError, r"model must be one of .*'/no/such/model\.py' \(no such file\)", id="derive-load-bytes"),
    pytest.param(lambda: _layout_files("Tiny", "tiny"), ValueError, r"layout name 'tiny' is also used by .* as 'Tiny'", id="derive-case-in-one-run"),
    pytest.param(lambda: _write_beside("Tiny", "tiny"), RuntimeError, r"Tiny\.py and tiny\.py differ only in case", id="derive-case-beside"),

    pytest.param(lambda: _rigid(_rb(dofs=("pitch", "heave"))), ValueError, r"body 's': dofs must be a nonempty subset of .* in that order", id="derive-rigid-dof-order"),
    pytest.param(lambda: _rigid(_rb(dofs=("heave", "yaw"))), ValueError, r"body 's': dofs must be a nonempty subset", id="derive-rigid-dof-unknown"),
    pytest.param(lambda: _rigid(_rb(pitch_inertia="")), ValueError, r"body 's': it has pitch but no pitch_inertia symbol", id="derive-rigid-no-inertia"),
    pytest.param(lambda: _rigid(_rb(hangs_from=("kf",))), ValueError, r"body 's': hangs_from must name one element per degree of freedom \(2 for heave, pitch\)", id="derive-rigid-too-few-hangers"),
    pytest.param(lambda: _rigid(_rb(hangs_from=("kf", "kf"))), ValueError, r"body 's': it hangs from element 'kf' twice", id="derive-rigid-same-hanger"),
    pytest.param(lambda: _rigid(_rb(points=(_classes().Point("f", x="a"), _classes().Point("r", x="a"))), derive=True), ValueError, r"body 's': the elements it hangs from \(kf, kr\) do not fix its degrees of freedom", id="derive-rigid-singular-hanging"),
    pytest.param(lambda: _rigid(_rb(points=(_classes().Point("f", x="a+b"), _classes().Point("r", x="-b")))), ValueError, r"point s\.f: lever arm x must be '', a length symbol or '-' and one, got 'a\+b'", id="derive-rigid-lever-expression"),
    pytest.param(lambda: _rigid(_rb(points=(_classes().Point("f", x=1.0), _classes().Point("r", x="-b")))), ValueError, r"point s\.f: lever arm x must be a str", id="derive-rigid-lever-number"),
    pytest.param(lambda: _rigid(_rb(points=(_classes().Point("f", x="a"), _classes().Point("f", x="-b")))), ValueError, r"point s\.f: duplicate name", id="derive-rigid-duplicate-point"),
    pytest.param(lambda: _rigid(_rb(points=(_classes().Point("f", x="k"), _classes().Point("r", x="-b")))), ValueError, r"'k': duplicate name, already used by length of point s\.f", id="derive-rigid-lever-is-stiffness"),
    pytest.param(lambda: _rigid(_rb(points=(_classes().Point("f", x="a"),))), ValueError, r"unknown node 's\.r' at end 'a'", id="derive-rigid-unknown-point"),
    pytest.param(lambda: _rigid(roads=(_classes().Road("front", "hf", "df", position="L"), _classes().Road("rear", "hr", "dr"))), ValueError, r"road 'front': position must be '', or a longitudinal length symbol of the layout's points \(their x: a, b\)", id="derive-rigid-road-position"),
    pytest.param(lambda: _rigid(_rb(points=(_classes().Point("f", x="a", y="w"), _classes().Point("r", x="-b", y="-w"))), roads=(_classes().Road("front", "hf", "df", position="w"), _classes().Road("rear", "hr", "dr"))), ValueError, r"road 'front': position 'w' is a lateral lever arm \(a point's y\).*wheelbase delay.*give a longitudinal arm \(a, b\)", id="derive-rigid-road-position-lateral"),
    pytest.param(lambda: _rigid(_rb(hangs_from=("kf", "cf")), derive=True), ValueError, r"body 's': the elements it hangs from \(kf, cf\) do not fix its degrees of freedom.*one element per leg", id="derive-rigid-parallel-hangers"),
    pytest.param(lambda: _rigid(extra_outputs=(_classes().AngularAcceleration("roll", "s", "roll"),)), ValueError, r"output 'roll': 's' must be a rigid body with the degree of freedom 'roll'", id="derive-rigid-angular-output-dof"),
    pytest.param(lambda: _rigid(extra_outputs=(_classes().Acceleration("acc2", "s.nowhere"),)), ValueError, r"output 'acc2': 's\.nowhere' is not a body or a point of one", id="derive-rigid-output-point"),
    pytest.param(lambda: _rigid(extra_outputs=(_classes().Deflection("between", "nf", "nr"),), derive=True), ValueError, r"output 'between': nodes 'nf' and 'nr' hang from different road nodes.*road_cutoff", id="derive-rigid-deflection-across-roads"),
    pytest.param(lambda: _rigid(cutoff="k"), ValueError, r"road cut-off frequency: 'k': duplicate name", id="derive-rigid-cutoff-duplicate"),
    pytest.param(lambda: _rigid(cutoff=2.0), ValueError, r"road_cutoff must be '' or a symbol name, got 2\.0", id="derive-rigid-cutoff-number"),
    pytest.param(lambda: __import__("avabsorber.derive.equations", fromlist=["x"]).derive_model(_two_roads(_classes().Spring("ksx", "s", "x", "ksx"))), ValueError, r"springs \['ksx'\]: their deflections depend on road elevations.*give the layout road_cutoff='w0'", id="derive-warp-says-what-to-do"),
    # massless nodes: what layout.py's docstring refuses, each with its reason
    pytest.param(lambda: _net(_classes().Spring("e1", "s", "t", "k1")), ValueError, r"node 't': it is dangling \(spring 'e1' attached\).*attach at least two", id="derive-node-dangling"),
    pytest.param(lambda: _net(), ValueError, r"node 't': it is dangling \(no element attached\)", id="derive-node-unconnected"),
    pytest.param(lambda: _net(_classes().Actuator("u1", "s", "t"), _classes().Actuator("u2", "t", "n")), ValueError, r"node 't': only actuators attach to it", id="derive-node-actuators-only"),
    pytest.param(lambda: _net(_classes().Damper("e1", "t", "t2", "c1"), _classes().Damper("e2", "t2", "t", "c2")), ValueError, r"unknown node 't2'", id="derive-node-unknown-node"),
    pytest.param(lambda: _net(_classes().Spring("e1", "s", "t", "k1"), _classes().Damper("e2", "t", "n", "c2")), ValueError, r"node 't': its position is a state \(a spring and a damper attach\).*hangs_from= one of \['e1', 'e2'\]", id="derive-node-needs-hangs-from"),
    pytest.param(lambda: _net(_classes().Damper("e1", "s", "t", "c1"), _classes().Damper("e2", "t", "n", "c2"), node=_classes().Node("t", "e1")), ValueError, r"node 't': it has no position state \(no spring: only its velocity enters.*drop hangs_from='e1'", id="derive-node-hangs-from-without-position"),
    pytest.param(lambda: _net(_classes().Spring("e1", "s", "t", "k1"), _classes().Spring("e2", "t", "n", "k2"), node=_classes().Node("t", "e1")), ValueError, r"node 't': it has no position state \(springs only: it is eliminated\)", id="derive-node-springs-only-hangs"),
    pytest.param(lambda: _net(_classes().Spring("e1", "s", "t", "k1"), _classes().Inerter("e2", "t", "n", "b2"), node=_classes().Node("t", "e2")), ValueError, r"node 't': it hangs from inerter 'e2'; a node hangs from a spring or a damper", id="derive-node-hangs-from-inerter"),
    pytest.param(lambda: _net(_classes().Spring("e1", "s", "t", "k1"), _classes().Damper("e2", "t", "n", "c2"), node=_classes().Node("t", "kp")), ValueError, r"node 't': element 'kp' it hangs from connects 'n' and 'road', not this node", id="derive-node-hangs-from-foreign"),
    pytest.param(lambda: _net(_classes().Spring("e1", "s", "t", "k1"), _classes().Damper("e2", "t", "n", "c2"), node=_classes().Node("t", 3)), ValueError, r"node 't': hangs_from must be a str \(.. or an element name\), got 3", id="derive-node-hangs-from-type"),
    pytest.param(lambda: _net(_classes().Spring("e1", "x", "t", "k1"), _classes().Spring("e2", "t", "n", "k2"), bodies=(_classes().Body("x", "mx", "e1"),)), ValueError, r"body 'x': it hangs from spring 'e1', whose far end 't' is a massless node without a position state", id="derive-body-on-eliminated-node"),
    pytest.param(lambda: _net(_classes().Damper("e1", "s", "t", "c1"), _classes().Damper("e2", "t", "n", "c2"), outputs=(_classes().Deflection("dt", "t", "n"),)), ValueError, r"output 'dt': massless node 't' has no position", id="derive-node-deflection-without-position"),
    pytest.param(lambda: _net(_classes().Spring("e1", "s", "t", "k1"), _classes().Spring("e2", "t", "n", "k2"), outputs=(_classes().RelativeVelocity("vt", "t", "n"),)), ValueError, r"output 'vt': massless node 't' has no velocity state \(springs only", id="derive-node-velocity-eliminated"),
    pytest.param(lambda: _net(_classes().Inerter("e1", "s", "t", "b1"), _classes().Inerter("e2", "t", "n", "b2"), outputs=(_classes().RelativeVelocity("vt", "t", "n"),)), ValueError, r"output 'vt': massless node 't' has no velocity state \(inerters only", id="derive-node-velocity-inerters-only"),
    pytest.param(lambda: _net(_classes().Damper("e1", "s", "t", "c1"), _classes().Inerter("e2", "t", "road", "b2")), ValueError, r"inerter 'e2': an inerter on a road node", id="derive-node-inerter-to-road"),
    pytest.param(lambda: _net(_classes().Spring("e1", "s", "n", "k1"), _classes().Spring("e2", "s", "n", "k2"), node=_classes().Node("s")), ValueError, r"node 's': duplicate name, already used by body 's'", id="derive-node-named-like-body"),
    pytest.param(lambda: _net(_classes().Spring("e1", "s", "t", "k1"), _classes().Spring("e2", "t", "n", "k2"), node=_classes().Node("t", description='a"b')), ValueError, r"node 't': description may not contain", id="derive-node-quote"),
    pytest.param(lambda: _net(_classes().Spring("e1", "s", "t", "k1"), _classes().Spring("e2", "t", "n", "k2"), node=_classes().Node("_t")), ValueError, r"node '_t': '_t' starts with '_', which is reserved for generated code", id="derive-node-private-name"),
    pytest.param(lambda: _classes().Layout(**{**{f: getattr(_qc(), f) for f in ("name", "bodies", "roads", "elements", "outputs")}, "nodes": ("t",)}), ValueError, r"nodes must be Node, got 't'", id="derive-node-not-a-node"),
    pytest.param(lambda: _classes().Layout(**{**{f: getattr(_qc(), f) for f in ("name", "bodies", "roads", "elements", "outputs")}, "nodes": 3}), ValueError, r"nodes must be a tuple, got int", id="derive-nodes-not-a-tuple"),
    pytest.param(lambda: _series_inerter(b=0.0), ValueError, r"b must be finite and positive \(inertance, kg\); got 0.0", id="derive-gen-series-inerter-zero-b"),
    pytest.param(lambda: _series_inerter(b=1e12), ValueError, r"state_space: the mass matrix M .* is singular or too ill-conditioned.*b = 1000000000000\.0; expected inertances less than about 1e8 times the masses", id="derive-gen-series-inerter-huge-b"),
]


# --- the second derivation route's helpers (derive/lagrange.py)


@functools.lru_cache(maxsize=None)
def _absorber():
    from avabsorber.derive.layouts.absorber import LAYOUT

    return LAYOUT


def _ssl(matrices):
    from avabsorber.derive.lagrange import state_space_lagrange

    return state_space_lagrange(_absorber(), matrices=matrices)


def _of(name):
    from avabsorber.derive.lagrange import lagrange_matrices
    from derive_cache import layout

    return lagrange_matrices(layout(name))


CASES += [
    pytest.param(lambda: _ssl(_of("conventional")), ValueError,
                 r"matrices must be lagrange_matrices\(layout\) of layout 'absorber'.*got shapes \[\(2, 2\)",
                 id="lagrange-matrices-of-another-layout"),
    pytest.param(lambda: _ssl(_of("absorber")[:2]), ValueError, r"\(M, F, K\) of shapes \(3, 3\)",
                 id="lagrange-matrices-missing-K"),
    pytest.param(lambda: _ssl("MFK"), ValueError, r"got shapes None", id="lagrange-matrices-not-a-tuple"),
]


def _limited(limits=None, defaults=None, extra=(), drop=()):
    """The shipped absorber layout with its limits (and defaults) changed."""
    import dataclasses

    from avabsorber.derive.layout import Layout
    from avabsorber.derive.layouts import absorber

    base = absorber.LAYOUT
    fields = {f.name: getattr(base, f.name) for f in dataclasses.fields(Layout)}
    limits = base.limits if limits is None else limits
    defaults = base.defaults if defaults is None else defaults
    fields["limits"] = limits + tuple(extra) if isinstance(limits, tuple) else limits
    fields["defaults"] = {k: v for k, v in defaults.items() if k not in drop} if isinstance(defaults, dict) else defaults
    return Layout(**fields)


def _render_limited(**change):
    from avabsorber.derive.codegen import render_model

    return render_model(_limited(**change), b"limited")


def _parts():
    from avabsorber.derive import layout

    return layout


def _with(**values):
    from avabsorber.derive.layouts import absorber

    return absorber.LAYOUT.defaults | values


def _static():
    import numpy as np

    from avabsorber.vehicle.measures.limits import static_deflections

    return np.asarray(static_deflections("absorber", **_PAPER))


def _rhs(x=None, u=None, d=None, e_static=None):
    import numpy as np

    model = _gen()
    return model.rhs(np.zeros(6) if x is None else x, np.zeros(1) if u is None else u,
                     np.zeros(1) if d is None else d, _static() if e_static is None else e_static,
                     **_PAPER, **model.NONLINEAR_DEFAULTS)


CASES += [
    pytest.param(lambda: _limited(extra=(_parts().Stop("s2", "s", "wheel", "gap_bump", "k_bump"),)), ValueError,
                 r"stop 's2': unknown node 'wheel' at end 'b'", id="layout-stop-unknown-node"),
    pytest.param(lambda: _limited(extra=(_parts().Stop("s2", "s", "n", "gap_bump", "k_bump", side="up"),)),
                 ValueError, r"stop 's2': side must be 'bump' or 'rebound', got 'up'", id="layout-stop-side"),
    pytest.param(lambda: _limited(extra=(_parts().Stop("k", "s", "n", "gap_bump", "k_bump"),)), ValueError,
                 r"stop 'k': duplicate name, already used by spring 'k'", id="layout-stop-named-as-an-element"),
    pytest.param(lambda: _limited(extra=(_parts().Stop("s2", "s", "n", "k", "k_bump"),)), ValueError,
                 r"gap of stop 's2'.*'k': duplicate name, already used by stiffness of spring 'k'",
                 id="layout-stop-gap-is-a-parameter"),
    pytest.param(lambda: _limited(extra=(_parts().Stop("s2", "s", "n", "k_bump", "gap_bump"),)), ValueError,
                 r"gap of stop 's2'.*'k_bump': duplicate name", id="layout-stop-symbol-of-another-kind"),
    pytest.param(lambda: _limited(extra=(_parts().Contact("c"),)), ValueError,
                 r"contact of spring 'c': 'c' must name a spring of the layout \(k, kd, kp\), but it is a damper",
                 id="layout-contact-of-a-damper"),
    pytest.param(lambda: _limited(extra=(_parts().Contact("kp"),)), ValueError,
                 r"contact of spring 'kp': 'kp' already has a Contact", id="layout-contact-twice"),
    pytest.param(lambda: _limited(extra=(_parts().AsymmetricDamper("kd", "cc", "cr"),), defaults=_with(cc=1.0, cr=2.0)),
                 ValueError, r"asymmetric damper of damper 'kd': 'kd' must name a damper of the layout \(c, cd\)",
                 id="layout-asymmetric-damper-of-a-spring"),
    pytest.param(lambda: _limited(extra=(_parts().ActuatorLimit("v", "u_max"),)), ValueError,
                 r"actuator limit of actuator 'v': 'v' must name a actuator of the layout \(u\), but it is no element",
                 id="layout-actuator-limit-unknown"),
    pytest.param(lambda: _limited(extra=(_parts().SemiActive("u", "c", "cd_min", "cd_max"),)), ValueError,
                 r"semi-active damper of actuator 'u': damper 'c' \(s - n\) is not in parallel with it \(d - s\)",
                 id="layout-semi-active-not-in-parallel"),
    pytest.param(lambda: _limited(extra=("stop",)), ValueError, r"limits must be Stop, Contact.*got 'stop'",
                 id="layout-limits-not-a-part"),
    pytest.param(lambda: _limited(limits=3), ValueError, r"limits must be a tuple, got int", id="layout-limits-not-a-tuple"),
    pytest.param(lambda: _limited(drop=("gap_bump",)), ValueError, r"defaults gives no value for 'gap_bump'",
                 id="layout-default-missing"),
    pytest.param(lambda: _limited(defaults=_with(gap_bump=-0.08)), ValueError,
                 r"default 'gap_bump': it must be a finite positive number \(length, m\).*got -0.08",
                 id="layout-default-negative"),
    pytest.param(lambda: _limited(defaults=_with(k3_bump=float("nan"))), ValueError,
                 r"default 'k3_bump': it must be a finite nonnegative number", id="layout-default-nan"),
    pytest.param(lambda: _limited(defaults=_with(u_max=True)), ValueError, r"default 'u_max'.*got True",
                 id="layout-default-bool"),
    pytest.param(lambda: _limited(defaults=_with(ms=454.5)), ValueError,
                 r"defaults has 'ms', which is no symbol of its limits", id="layout-default-unknown-symbol"),
    pytest.param(lambda: _limited(defaults=_with(cd_min=500.0)), ValueError,
                 r"semi-active damper of actuator 'u': default cd_min = 500.0 exceeds default cd_max = 340.0",
                 id="layout-default-c-min-above-c-max"),
    pytest.param(lambda: _limited(defaults=[("gap_bump", 0.08)]), ValueError,
                 r"defaults must be a dict of symbol: number, got list", id="layout-defaults-not-a-dict"),
    pytest.param(lambda: _render_limited(extra=(_parts().Stop("s2", "s", "n", "gap_bump", "k_bump", progression="W"),),
                                         defaults=_with(W=1.0)), ValueError, r"'W' \(an argument of", id="derive-nonlinear-symbol-is-a-runtime-keyword"),
    pytest.param(lambda: _rhs(x=[0.0] * 5), ValueError, r"rhs: x must have shape \(\.\.\., 6\) \(states", id="generated-rhs-x-shape"),
    pytest.param(lambda: _rhs(e_static=[0.0, 0.0]), ValueError, r"rhs: e_static must have shape \(\.\.\., 5\)",
                 id="generated-rhs-e-static-shape"),
    pytest.param(lambda: _rhs(u=[float("nan")]), ValueError, r"rhs: u must be finite \(controls, N\); got nan",
                 id="generated-rhs-u-nan"),
    pytest.param(lambda: _rhs(d=[None]), TypeError, r"d must be a real number or an array of them",
                 id="generated-rhs-d-none"),
    pytest.param(lambda: _rhs(x=__import__("numpy").zeros((3, 6)), e_static=__import__("numpy").zeros((2, 5))),
                 ValueError, r"rhs: the arguments do not broadcast", id="generated-rhs-shapes-do-not-broadcast"),
    pytest.param(lambda: _gen().element_forces([0.0] * 5, [0.0] * 5, [0.0] * 5, **_PAPER,
                                               **(_gen().NONLINEAR_DEFAULTS | {"k_bump": -1.0})),
                 ValueError, r"k_bump must be finite and positive \(stiffness, N/m\); got -1.0",
                 id="generated-element-forces-negative-stiffness"),
    pytest.param(lambda: __import__("avabsorber").load_model("absorber").element_forces(
        [0.0] * 5, [0.0] * 5, [0.0] * 5, **_PAPER, gap=0.1), TypeError, r"unknown parameter 'gap'",
                 id="model-element-forces-unknown-value"),
]


def _across_wheels():
    """A stop between the two wheels of the half car (no road states): refused, naming the stop."""
    import dataclasses

    from avabsorber.derive.equations import derive_model
    from avabsorber.derive.layout import Layout, Stop
    from avabsorber.derive.nonlinear import derive_nonlinear
    from derive_cache import layout

    base = layout("half_car")
    fields = {f.name: getattr(base, f.name) for f in dataclasses.fields(Layout)}
    fields["limits"] = base.limits + (Stop("across", "nfront", "nrear", "gap_bump", "k_bump"),)
    changed = Layout(**fields)
    return derive_nonlinear(changed, derive_model(changed))


CASES += [
    pytest.param(_across_wheels, ValueError, r"nonlinear element 'across': nodes 'nfront' and 'nrear' hang from "
                 r"different road nodes", id="derive-nonlinear-stop-across-two-roads"),
]
