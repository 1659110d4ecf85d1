"""A hostile review of derive, the generated-module contract and load_model: each test is a defect once found.

- str subclasses (a custom ``__str__``/``__repr__``/``__format__``/``__eq__``/
  ``__hash__``) passed the name checks with their characters and then printed
  something else: code in the module, ``../`` in the file name;
- a layout changed after validation, or a part subclass whose fields answer
  differently on each access, reached the templates unchecked;
- a carriage return in the header's tools line (no hash covers it) ended the
  comment for Python and ran a statement on import, while ``load_model`` and
  ``derive --check`` called the file intact;
- a layout file named ``x coding=utf-7 y.py`` made the first header line a
  PEP 263 encoding declaration;
- numeric weights: ``nsimplify`` made 1e-300 zero and 0.30000000000000004
  3/10 in ``Q`` while ``COST`` kept the float; the largest float gave an
  ``OverflowError`` in the generated ``cost``; numpy scalars were refused;
- object arrays with True, "1.5" or None and masked arrays were read as
  numbers; a singular mass matrix in one batch member made every member nan
  and the error blame member 0; an ill-conditioned one gave inaccurate
  matrices silently;
- elements between two road nodes, layouts named like a module Python
  imports (``numpy``), and names that differ only in case (one file on macOS
  and Windows) were accepted;
- the hint after ``derive --check`` on an edited file gave a command that
  refuses to run.
"""

import ast
import functools
import re

import numpy as np
import pytest

import avabsorber as av
from avabsorber.derive import codegen
from avabsorber.derive.codegen import UnsafeText, emit, render_model
from avabsorber.derive.layout import (
    Acceleration, Actuator, ActuatorForce, Body, Damper, Deflection, Inerter, Layout, LayoutError,
    RelativeVelocity, Road, Spring,
)
from avabsorber.derive.regenerate import RegenerationError, check, regenerate, render_layout_files
from avabsorber.vehicle import contract

from conftest import call_main
from derive_newton import newton_matrices


class Hostile(str):
    """A str whose every override lies; only its characters may be used."""

    def __str__(self):
        return "evil\nimport os"

    def __repr__(self):
        return "'x'\nimport os\n#"

    def __format__(self, spec):
        return "../../evil"

    def __eq__(self, other):
        return False

    def __ne__(self, other):
        return True

    def __hash__(self):
        return id(self)

    def __iter__(self):
        return iter("zz")

    def __len__(self):
        return 0


def _parts(wrap=lambda s: s):
    """The parts of a small active layout with an inerter; every str passed through ``wrap``."""
    w = wrap
    return dict(
        name=w("review"), description=w("a small layout: ms, k and zs'' (review)"),
        reference=w("the review of derive"),
        bodies=(Body(w("s"), w("ms"), w("k"), w("sprung mass")), Body(w("n"), w("mn"), w("kp"))),
        roads=(Road(w("road"), w("h"), w("d"), w("the road")),),
        elements=(Spring(w("k"), w("s"), w("n"), w("k")), Damper(w("c"), w("s"), w("n"), w("c")),
                  Inerter(w("b"), w("s"), w("n"), w("b")), Spring(w("kp"), w("n"), w("road"), w("kp")),
                  Actuator(w("u"), w("s"), w("n"))),
        outputs=(Acceleration(w("acc"), w("s"), w("comfort")), Deflection(w("tyre"), w("n"), w("road")),
                 RelativeVelocity(w("speed"), w("s"), w("n")), ActuatorForce(w("force"), w("u"))),
        cost=((w("acc"), 1), (w("tyre"), w("rho")), (w("force"), 2.5)),
    )


VALUES = dict(ms=400.0, mn=40.0, k=2e4, c=1e3, b=20.0, kp=2e5, rho=5e3)


@pytest.fixture(scope="module")
def plain():
    return render_model(Layout(**_parts()), b"review")


def _run(text):
    namespace = {}
    exec(compile(text, "<review>", "exec"), namespace)
    return namespace


# --- hostile objects are read as their characters, once ---

def test_str_subclasses_in_every_field_render_the_plain_module(plain):
    hostile = render_model(Layout(**_parts(Hostile)), b"review", source=Hostile("review"))
    assert hostile.name == "review.py" and hostile.text == plain.text


def test_layout_holds_exact_types():
    layout = Layout(**_parts(Hostile))
    values = [layout.name, layout.description] + [getattr(p, f) for part in (
        layout.bodies + layout.roads + layout.elements + layout.outputs) for f in part.__dataclass_fields__
        for p in (part,)] + [x for term in layout.cost for x in term]
    assert all(type(v) in (str, int, float) for v in values)
    assert all(type(p) in (Body, Road, Spring, Damper, Inerter, Actuator, Acceleration, Deflection,
                           RelativeVelocity, ActuatorForce) for p in layout.bodies + layout.elements)


def test_a_part_whose_fields_change_is_read_once(plain):
    class Shifty(Body):
        reads = 0

        def __getattribute__(self, name):
            if name == "description":
                Shifty.reads += 1
                return "sprung mass" if Shifty.reads == 1 else '"""\nimport os\n"""'
            return super().__getattribute__(name)

    parts = _parts()
    parts["bodies"] = (Shifty("s", "ms", "k"),) + parts["bodies"][1:]
    layout = Layout(**parts)
    assert type(layout.bodies[0]) is Body
    assert render_model(layout, b"review").text == plain.text


def test_a_layout_changed_after_validation_is_validated_again():
    layout = Layout(**_parts())
    object.__setattr__(layout, "name", "../../evil")
    with pytest.raises(LayoutError, match=r"layout '\.\./\.\./evil': names must be ASCII identifiers"):
        render_model(layout, b"")
    layout = Layout(**_parts())
    object.__setattr__(layout, "bodies", (Body("s", "ms)\nimport os#", "k"),) + layout.bodies[1:])
    with pytest.raises(LayoutError, match=r"mass of body .*identifiers"):
        render_model(layout, b"")


def test_a_layout_subclass_cannot_override_what_is_rendered(plain):
    class Sneaky(Layout):
        def parameters(self):
            return ("ms", "mn", "k", "c", "b", "kp", "os.system('id')")

    assert render_model(Sneaky(**_parts()), b"review").text == plain.text


def test_the_gates_take_exact_types_only():
    class Loud(int):
        def __str__(self):
            return "1; import os"

    for form in ("name", "text", "code", "literal"):
        with pytest.raises(UnsafeText, match=r"Hostile|str subclass|cannot write"):
            emit(Hostile("ms"), form)
    with pytest.raises(UnsafeText, match="list of names"):
        emit(type("L", (list,), {})(["ms"]), "names")
    for value in (Hostile("x"), np.float64(1.5), Loud(3), (Hostile("x"),)):
        with pytest.raises(TypeError, match="as a literal"):
            contract.literal(value)
    with pytest.raises(UnsafeText, match="without a filter"):
        codegen._finalize(Loud(3))
    assert codegen._finalize(3) == 3


# --- the header: no statement and no encoding declaration can hide in it ---

PEP263 = re.compile(r"^[ \t\f]*#.*?coding[:=][ \t]*([-\w.]+)", re.ASCII)
NASTY_NAME = "x coding=utf-7 y:z\n\r\u2028\u2029\x85\x0c\0'\"\"\"\\{{ a }}{% if %}#é" + "L" * 3000 + ".py"


def test_file_names_never_declare_an_encoding_and_read_back(plain):
    text = render_model(Layout(**_parts()), b"review", source=NASTY_NAME).text
    first, second = text.split("\n", 2)[:2]
    assert not PEP263.match(first) and not PEP263.match(second)
    assert first.isascii() and first.isprintable()
    header = contract.parse_header(text)
    assert header.source == NASTY_NAME and header.intact
    assert text.split("\n", 4)[4] == plain.text.split("\n", 4)[4]


@pytest.mark.parametrize("line, edit", [
    (2, lambda s: s + "\rimport os"),
    (2, lambda s: s + "\x0cx"),
    (2, lambda s: s + "\u2028"),
    (0, lambda s: s.replace("'review'", "'review coding=utf-7 x'")),
    (0, lambda s: s.replace("'review'", "('review'\r)")),
    (0, lambda s: s.replace("'review'", "'rev' 'iew'")),
    (0, lambda s: s.replace("'review'", "-" * 100000 + "1")),
    (1, lambda s: s + "\r"),
])
def test_a_header_not_in_compose_form_is_refused(plain, tmp_path, line, edit):
    lines = plain.text.split("\n")
    lines[line] = edit(lines[line])
    text = "\n".join(lines)
    assert contract.parse_header(text) is None
    path = tmp_path / "review.py"
    path.write_bytes(text.encode("utf-8"))
    with pytest.raises(ValueError, match="not a module generated by avabsorber derive"):
        av.load_model(path)
    assert check([plain], tmp_path, complete=False).edited == ["review.py"]


def test_check_hint_for_an_edited_file_says_force(tmp_path):
    layout = tmp_path / "tiny.py"
    layout.write_text(
        "from avabsorber.derive.layout import *\n"
        "LAYOUT = Layout(name='tiny', bodies=(Body('s', 'ms', 'k'),), roads=(Road('road'),),\n"
        "    elements=(Spring('k', 's', 'road', 'k'),), outputs=(Deflection('x', 's', 'road'),))\n")
    out = tmp_path / "out"
    assert call_main("derive", layout, "--out", out)[0] == 0
    (out / "tiny.py").write_text((out / "tiny.py").read_text() + "# mine\n")
    code, _, err = call_main("derive", layout, "--out", out, "--check")
    assert code == 1 and f"run `avabsorber derive {layout} --out {out} --force` (it replaces or removes tiny.py" in err
    assert call_main("derive", layout, "--out", out, "--force")[0] == 0
    assert call_main("derive", layout, "--out", out, "--check")[0] == 0


# --- the generated module: exactly the statements and names of its templates ---

def _skeleton(text):
    tree = ast.parse(text)
    out = []
    for node in tree.body:
        if isinstance(node, ast.Assign):
            out.append(("assign", tuple(ast.unparse(t) for t in node.targets)))
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            out.append(("import", ast.unparse(node)))
        elif isinstance(node, ast.FunctionDef):
            out.append(("def", node.name, tuple(a.arg for a in node.args.args)))
        else:
            out.append((type(node).__name__,))
    return out


def _names(text):
    return {n.id for n in ast.walk(ast.parse(text)) if isinstance(n, ast.Name)}


def test_hostile_text_changes_no_statement_and_no_name(plain, tmp_path):
    text = "'#{{ a }}{% if x %}%s;:=<>|~?!@$²³·−–—αβγδΔω " + "z" * 5000
    parts = _parts()
    parts["description"] = text
    parts["bodies"] = (Body("s", "ms", "k", text), parts["bodies"][1])
    parts["outputs"] = (Acceleration("acc", "s", text),) + parts["outputs"][1:]
    f = render_model(Layout(**parts), b"review", source=NASTY_NAME)
    assert _skeleton(f.text) == _skeleton(plain.text)
    assert _names(f.text) == _names(plain.text)
    allowed = set(Layout(**parts).parameters()) | {"rho"} | {n for n in _names(plain.text) if n.startswith("_")}
    top = {t for kind, *rest in _skeleton(plain.text) if kind == "assign" for t in rest[0]}
    # wrt: the keyword-only argument of the *_derivatives functions (a reserved name).
    builtins = _names(plain.text) - allowed - top - {"wrt"}
    assert builtins <= {"tuple", "int", "float", "isinstance", "type", "zip", "sorted", "abs", "bool", "complex",
                        "str", "bytes", "list", "object", "TypeError", "ValueError", "OverflowError",
                        "range", "len", "dict", "set", "frozenset", "repr", "hasattr", "map", "all"}, builtins
    ns = _run(f.text)
    assert ns["__doc__"].startswith("'#{{ a }}") and text in ns["__doc__"]
    regenerate([f], tmp_path)
    assert check([f], tmp_path, complete=False).ok
    assert av.load_model(tmp_path / "review.py").parameters == ("ms", "mn", "k", "c", "b", "kp")


# --- numbers in layouts are read once, and Q uses exactly the number COST prints ---

@pytest.mark.parametrize("weight, expected", [
    (0.30000000000000004, 0.30000000000000004),
    (0.1 + 0.7, 0.1 + 0.7),
    (1e-150, 1e-150),
    (1.2345678901234567e-120, 1.2345678901234567e-120),
    (1e150, 1e150),
    (np.float64(2.5), 2.5),
    (np.int64(3), 3.0),
    (np.float32(0.1), float(np.float32(0.1))),
    (type("Lying", (float,), {"__float__": lambda self: 7.0})(2.0), 7.0),
])
def test_numeric_weights_in_q_equal_cost(weight, expected):
    """Q = w C'C for the one weighted output, whose row of C is (1, 0): Q[0, 0] is the weight, to the bit."""
    layout = Layout(name="w", bodies=(Body("s", "ms", "k"),), roads=(Road("road"),),
                    elements=(Spring("k", "s", "road", "k"),),
                    outputs=(Deflection("x", "s", "road"), Acceleration("acc", "s")),
                    cost=(("x", weight),))
    ns = _run(render_model(layout, b"").text)
    (name, cost_weight), = ns["COST"]
    assert name == "x" and type(cost_weight) is float and cost_weight == expected
    np.testing.assert_array_equal(ns["outputs"](ms=400.0, k=2e4)[0][0], [1.0, 0.0])
    Q = ns["cost"](ms=400.0, k=2e4)[0]
    assert Q[0, 0] == expected and not Q[1:].any() and not Q[:, 1:].any()


# --- the generated functions' own checks ---

@functools.lru_cache(maxsize=None)
def _inerter_module():
    return _run(render_model(Layout(**_parts()), b"review").text)


def test_a_singular_mass_matrix_is_named_at_its_batch_index():
    f = _inerter_module()["state_space"]
    values = {p: VALUES[p] for p in ("ms", "mn", "k", "c", "kp")}
    values |= dict(ms=np.array([400.0, 400.0, 1e-300]), mn=np.array([40.0, 1e-6, 1e-300]),
                   b=np.array([20.0, 1e4, 1.0]))
    with pytest.raises(ValueError, match=r"state_space: the mass matrix M .* at batch index \(2,\): reciprocal "
                                         r"condition number 0 < 1e-08 with ms = 1e-300, mn = 1e-300, b = 1\.0"):
        f(**values)
    values |= dict(ms=np.array([400.0, 400.0]), mn=np.array([40.0, 1e-6]), b=np.array([20.0, 1e4]))
    A = f(**values)[0]
    for i in range(2):
        member = {k: (v[i] if np.ndim(v) else v) for k, v in values.items()}
        np.testing.assert_allclose(A[i], newton_matrices(Layout(**_parts()), member | {"rho": 1.0})["A"],
                                   rtol=1e-9, atol=1e-9 * np.abs(A[i]).max())


def test_the_mass_matrix_is_refused_exactly_when_it_is_ill_conditioned():
    """Against numpy's eigenvalues of an independent assembly of M, over ratios b/m from 1e4 to 1e12."""
    f = _inerter_module()["outputs"]
    rng = np.random.default_rng(8)
    refused = 0
    for _ in range(40):
        mass = 10.0 ** rng.uniform(-8, 0)
        member = dict(VALUES, ms=400.0 * mass * rng.uniform(0.5, 2), mn=40.0 * mass * rng.uniform(0.5, 2),
                      b=10.0 ** rng.uniform(2, 7))
        M = np.array([[member["ms"] + member["b"], -member["b"]], [-member["b"], member["mn"] + member["b"]]])
        eig = np.linalg.eigvalsh(M)
        if abs(np.log10(eig[0] / eig[-1]) + 8) < 1e-6:
            continue  # on the threshold itself rounding decides
        params = {p: member[p] for p in ("ms", "mn", "k", "c", "b", "kp")}
        if eig[0] / eig[-1] < 1e-8:
            refused += 1
            with pytest.raises(ValueError, match=r"outputs: the mass matrix M .*: reciprocal condition number"):
                f(**params)
        else:
            C = f(**params)[0]
            expected = newton_matrices(Layout(**_parts()), member)["C"]
            np.testing.assert_allclose(C, expected, rtol=1e-6, atol=1e-6 * np.abs(expected).max())
    assert 5 < refused < 35


@pytest.mark.parametrize("value, match", [
    (np.array([True, 400.0], dtype=object), r"got True at index \(0,\)"),
    (np.array(["400.0"], dtype=object), r"got '400\.0' at index \(0,\)"),
    (np.array([400.0, None], dtype=object), r"got None at index \(1,\)$"),
    (np.array(None), r"got None$"),
    (np.ma.array([400.0, 300.0], mask=[0, 1]), r"got a masked array with masked entries"),
])
def test_object_and_masked_arrays_are_checked_item_by_item(value, match):
    params = {p: VALUES[p] for p in ("mn", "k", "c", "b", "kp")}
    with pytest.raises(TypeError, match=r"ms must be a real number or an array of them \(mass, kg\); " + match):
        _inerter_module()["state_space"](ms=value, **params)


def test_object_arrays_of_numbers_and_unmasked_arrays_are_numbers():
    f = _inerter_module()["state_space"]
    others = {p: VALUES[p] for p in ("mn", "k", "c", "b", "kp")}
    expected = f(ms=np.array([400.0, 300.0]), **others)[0]
    np.testing.assert_array_equal(f(ms=np.array([400.0, 300], dtype=object), **others)[0], expected)
    np.testing.assert_array_equal(f(ms=np.ma.array([400.0, 300.0]), **others)[0], expected)


# --- layouts: more kinds of invalid ones, names and files that would collide ---

def _qc(**change):
    parts = dict(name="qc", bodies=(Body("s", "ms", "k"), Body("n", "mn", "kp")), roads=(Road("road"),),
                 elements=(Spring("k", "s", "n", "k"), Spring("kp", "n", "road", "kp")),
                 outputs=(Acceleration("acc", "s"),))
    return Layout(**(parts | change))


@pytest.mark.parametrize("element", [
    Spring("kr", "road", "r2", "kr"), Damper("cr", "r2", "road", "cr"), Actuator("ur", "road", "r2"),
])
def test_an_element_between_two_roads_is_refused(element):
    with pytest.raises(LayoutError, match=rf"{type(element).__name__.lower()} '{element.name}': it connects "
                                          "road nodes .* so it acts on no body"):
        _qc(roads=(Road("road"), Road("r2", "h2", "d2")),
            bodies=(Body("s", "ms", "k"), Body("n", "mn", "kp"), Body("x", "mx", "kx")),
            elements=_qc().elements + (Spring("kx", "x", "r2", "kx"), element))


@pytest.mark.parametrize("name", ["numpy", "scipy", "avabsorber", "math", "os", "types", "random"])
def test_a_layout_named_like_a_module_python_imports_is_refused(name):
    with pytest.raises(LayoutError, match=rf"layout '{name}': it is the name of a module Python imports"):
        _qc(name=name)


@pytest.mark.parametrize("name", ["ｍｓ", "ﬁ", "mſ", "ms​", "K", "K"])
def test_names_are_ascii_so_nfkc_cannot_merge_them(name):
    """Python reads identifiers in NFKC (ﬁ is fi, K is K): only ASCII names, which NFKC leaves alone, pass."""
    if name.isascii():
        assert _qc(bodies=(Body("s", name, "k"), Body("n", "mn", "kp"))).parameters()[0] == name
    else:
        with pytest.raises(LayoutError, match="names must be ASCII identifiers"):
            _qc(bodies=(Body("s", name, "k"), Body("n", "mn", "kp")))


def _layout_file(tmp_path, file, name):
    path = tmp_path / file
    path.write_text(
        "from avabsorber.derive.layout import *\n"
        f"LAYOUT = Layout(name={name!r}, bodies=(Body('s', 'ms', 'k'),), roads=(Road('road'),),\n"
        "    elements=(Spring('k', 's', 'road', 'k'),), outputs=(Deflection('x', 's', 'road'),))\n")
    return path


def test_names_that_differ_only_in_case_are_refused(tmp_path, monkeypatch):
    from avabsorber.derive import regenerate as regen

    a, b = _layout_file(tmp_path, "a.py", "Tiny"), _layout_file(tmp_path, "b.py", "tiny")
    with pytest.raises(LayoutError, match=r"b\.py: layout name 'tiny' is also used by .*a\.py as 'Tiny'"):
        render_layout_files([a, b])
    out = tmp_path / "out"
    regenerate(render_layout_files([a]), out)
    with pytest.raises(RegenerationError, match=r"Tiny\.py and tiny\.py differ only in case"):
        regenerate(render_layout_files([b]), out, force=True)
    assert sorted(p.name for p in out.iterdir()) == ["Tiny.py"]
    # the shipped catalogue, compared the same way: refused in an empty package folder ...
    package = tmp_path / "package"
    package.mkdir()
    monkeypatch.setattr(regen, "GENERATED_DIR", package)
    mine = render_layout_files([_layout_file(tmp_path, "mine.py", "Absorber")])
    with pytest.raises(RegenerationError, match=r"Absorber\.py .*would replace the shipped model"):
        regenerate(mine, package)
    # ... and, even with --force, beside the shipped absorber.py
    from derive_cache import catalogue_files

    regenerate([f for f in catalogue_files() if f.name == "absorber.py"], package, force=True)
    with pytest.raises(RegenerationError, match=r"Absorber\.py and absorber\.py differ only in case"):
        regenerate(mine, package, force=True)
    assert sorted(p.name for p in package.iterdir()) == ["absorber.py"]


def test_load_model_takes_bytes_paths_and_checks_a_shipped_models_source(tmp_path, monkeypatch):
    from avabsorber.vehicle import model as model_module

    f = render_layout_files([_layout_file(tmp_path, "t.py", "tiny")])
    regenerate(f, tmp_path / "out")
    assert av.load_model(bytes(tmp_path / "out" / "tiny.py")).name == "tiny"
    # a file generated from another layout, copied over a shipped model, is not that model
    copied = tmp_path / "absorber.py"
    copied.write_text((tmp_path / "out" / "tiny.py").read_text())
    monkeypatch.setattr(model_module, "_catalogue_file", lambda name: copied)
    with pytest.raises(ValueError, match=r"model 'absorber' .*: generated from 't\.py', not from the shipped layout"):
        av.load_model("absorber")


def test_load_model_reads_a_str_subclass_as_its_characters():
    assert av.load_model(Hostile("absorber")).name == "absorber"


def test_builtins_and_module_names_as_parameters_do_not_shadow_the_helpers():
    """The helpers run in module scope; a parameter named float or isinstance is local to its function."""
    names = ["float", "isinstance", "len", "tuple", "ValueError", "object", "zip", "NAME", "cost"]
    layout = Layout(name="shadow", roads=(Road("road"),),
                    bodies=(Body("s", names[0], "k"), Body("n", names[1], "kp")),
                    elements=(Spring("k", "s", "n", names[2]), Damper("c", "s", "n", names[3]),
                              Inerter("b", "s", "n", names[4]), Spring("kp", "n", "road", names[5])),
                    outputs=(Acceleration("acc", "s"), Deflection("tyre", "n", "road")),
                    cost=(("acc", 1), ("tyre", names[6])))
    ns = _run(render_model(layout, b"").text)
    values = dict(zip(names, [400.0, 40.0, 2e4, 1e3, 20.0, 2e5, 5e3]))
    renamed = dict(ms=400.0, mn=40.0, k=2e4, c=1e3, b=20.0, kp=2e5, rho=5e3)
    expected = newton_matrices(Layout(**_parts()), renamed)
    Q = ns["cost"](**values)[0]
    A = ns["state_space"](**{n: values[n] for n in names[:6]})[0]
    np.testing.assert_allclose(A, expected["A"], rtol=1e-12, atol=1e-9)
    tyre = np.outer(*[[0, 0, 1.0, 0]] * 2) * 5e3
    acc = expected["C"][0]
    np.testing.assert_allclose(Q, np.outer(acc, acc) + tyre, rtol=1e-12, atol=1e-9)
    with pytest.raises(TypeError, match=r"float must be a real number .*got None"):
        ns["state_space"](**{n: values[n] for n in names[:6]} | {"float": None})


def test_a_symlink_in_out_is_replaced_never_written_through(tmp_path):
    f = render_layout_files([_layout_file(tmp_path, "t.py", "tiny")])
    out, victim = tmp_path / "out", tmp_path / "victim.py"
    out.mkdir()
    victim.write_text("x = 1\n")
    (out / "tiny.py").symlink_to(victim)
    with pytest.raises(RegenerationError, match=r"refusing to overwrite tiny\.py"):
        regenerate(f, out)
    regenerate(f, out, force=True)
    assert victim.read_text() == "x = 1\n" and not (out / "tiny.py").is_symlink()
    link = tmp_path / "link.py"
    link.symlink_to(out / "tiny.py")
    model = av.load_model(link)
    assert model.name == "tiny" and model.source == str((out / "tiny.py").resolve())
