"""Generated modules: freshness, determinism, headers, edits, and the API."""

import ast
import functools
import importlib
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import avabsorber as av
from avabsorber.derive import codegen
from avabsorber.derive.codegen import UnsafeText, emit, render_model
from avabsorber.derive.layout import (
    Acceleration, Actuator, ActuatorForce, Body, Damper, Deflection, Inerter, Layout, LayoutError,
    RelativeVelocity, Road, Spring,
)
from avabsorber.derive.layouts import CATALOGUE
from avabsorber.derive.regenerate import GENERATED_DIR, RegenerationError, check, regenerate, render_layout_files
from avabsorber.vehicle import contract
from avabsorber.vehicle.contract import parse_header

from conftest import call_main
from derive_cache import catalogue_files, derived, layout
from derive_newton import newton_matrices

RNG_SEED = 20160121


def render_catalogue():
    return catalogue_files()


def generated(name):
    return importlib.import_module(f"avabsorber.generated.{name}")


def test_generated_folder_is_up_to_date():
    """generated/ equals a fresh render of the catalogue (the session's one render; the command
    itself, `avabsorber derive --check`, runs on an installed wheel in test_packaging)."""
    report = check(list(catalogue_files()), GENERATED_DIR, complete=True)
    assert report.ok, report.diff[-3000:]


@pytest.fixture
def derive_cli(monkeypatch, capsys):
    """``avabsorber derive ...`` in this process, on the catalogue rendered once per session."""
    from avabsorber.apps.cli import main
    from avabsorber.derive import regenerate as regen

    files = list(catalogue_files())  # rendered (once) before the patch
    monkeypatch.setattr(regen, "render_catalogue", lambda: list(files))

    def run(*args):
        code = main([str(a) for a in args])
        out, err = capsys.readouterr()
        return subprocess.CompletedProcess(args, code, out, err)

    return run


def test_check_fails_with_a_diff_on_a_hand_edit(tmp_path, derive_cli):
    run_cli = derive_cli
    out = tmp_path / "gen"
    regenerate(render_catalogue(), out, complete=True)
    target = out / "absorber.py"
    text = target.read_text()
    assert "_A[1, 0] = -_x0*k" in text
    target.write_text(text.replace("_A[1, 0] = -_x0*k", "_A[1, 0] = -2*_x0*k"))
    res = run_cli("derive", "--check", "--out", out)
    assert res.returncode == 1
    assert "-2*_x0*k" in res.stdout and res.stdout.startswith("---")
    assert "edited:" in res.stderr


def test_regenerate_refuses_to_overwrite_hand_edits(tmp_path, derive_cli):
    run_cli = derive_cli
    out = tmp_path / "gen"
    files = render_catalogue()
    regenerate(files, out, complete=True)
    target = out / "conventional.py"
    edited = target.read_text() + "\n# my note\n"
    target.write_text(edited)
    with pytest.raises(RegenerationError, match=r"refusing to overwrite conventional\.py"):
        regenerate(files, out, complete=True)
    assert target.read_text() == edited
    res = run_cli("derive", "--out", out)
    assert res.returncode == 1 and "--force" in res.stderr
    assert target.read_text() == edited
    res = run_cli("derive", "--out", out, "--force")
    assert res.returncode == 0, res.stderr
    assert target.read_text() == (GENERATED_DIR / "conventional.py").read_text()


def test_regenerate_refuses_files_it_did_not_write(tmp_path):
    out = tmp_path / "gen"
    out.mkdir()
    (out / "absorber.py").write_text("x = 1\n")
    with pytest.raises(RegenerationError, match="not generated"):
        regenerate(render_catalogue(), out, complete=True)
    assert (out / "absorber.py").read_text() == "x = 1\n"


def test_stale_file_is_reported(tmp_path):
    out = tmp_path / "gen"
    files = render_catalogue()
    regenerate(files, out, complete=True)
    (out / "old_model.py").write_text((out / "absorber.py").read_text())
    report = check(files, out, complete=True)
    assert report.extra == ["old_model.py"] and not report.ok
    with pytest.raises(RegenerationError, match=r"refusing to remove old_model\.py"):
        regenerate(files, out, complete=True)
    assert (out / "old_model.py").exists()
    regenerate(files, out, complete=True, force=True)
    assert not (out / "old_model.py").exists()


def test_output_is_identical_under_different_hash_seeds():
    """The session's render (in a test process, hash randomisation on) is the committed files byte for
    byte; test_packaging's installed ``derive --check`` renders the whole catalogue again without hash
    randomisation (PYTHONHASHSEED=0) and finds the same files."""
    assert sys.flags.hash_randomization
    files = catalogue_files()
    assert sorted(f.name for f in files) == sorted(p.name for p in GENERATED_DIR.glob("*.py"))
    for f in files:
        assert f.text.encode() == (GENERATED_DIR / f.name).read_bytes(), f.name


@pytest.mark.parametrize("name", CATALOGUE)
def test_header_records_hashes(name):
    text = (GENERATED_DIR / f"{name}.py").read_text()
    assert text.startswith(f"# Code generated by avabsorber.derive from {name!r}. DO NOT EDIT.\n")
    header = parse_header(text)
    assert header.intact and header.source == name
    assert header.inputs == generated(name).INPUTS_SHA256
    assert "sympy " in header.tools and "jinja2 " in header.tools


def test_inputs_hash_changes_with_the_layout():
    mod = importlib.import_module("avabsorber.derive.layouts.absorber")
    src = open(mod.__file__, "rb").read()
    a = render_model(mod.LAYOUT, src)
    b = render_model(mod.LAYOUT, src + b"\n# changed\n")
    assert parse_header(a.text).inputs != parse_header(b.text).inputs


def _random_parameters(module, shape, rng):
    return {p: rng.uniform(0.5, 2.0, size=shape) * _scale(p) for p in module.PARAMETERS}


def _scale(p):
    return {"ms": 400.0, "mn": 40.0, "md": 20.0, "k": 3e4, "c": 2e3, "kp": 2e5, "kd": 1.5e3,
            "cd": 100.0, "rho1": 5e4, "rho2": 5e3, "rho3": 1e-5}.get(p, 1.0)


@pytest.mark.parametrize("name", CATALOGUE)
def test_generated_functions_match_the_symbolic_matrices(name):
    """Second evaluation route: SymPy substitution of the derived matrices."""
    module = generated(name)
    model = derived(name)
    rng = np.random.default_rng(RNG_SEED)
    values = _random_parameters(module, (), rng)
    weights = {w: rng.uniform(0.5, 2.0) * _scale(w) for w in module.WEIGHTS}
    expected = model.evaluate({**values, **weights})
    got = dict(zip(("A", "B1", "B2"), module.state_space(**values)))
    got.update(zip(("C", "D"), module.outputs(**values)))
    got.update(zip(("Q", "N", "R"), module.cost(**values, **weights)))
    for key, value in got.items():
        np.testing.assert_allclose(value, expected[key], rtol=1e-13, atol=0, err_msg=key)


def test_batch_first_shapes_and_broadcasting():
    m = generated("absorber")
    rng = np.random.default_rng(RNG_SEED)
    values = _random_parameters(m, (), rng)
    values["c"] = np.linspace(500.0, 3000.0, 7)[:, None]
    values["kd"] = np.linspace(1e3, 2e3, 3)
    A, B1, B2 = m.state_space(**values)
    assert A.shape == (7, 3, 6, 6) and B1.shape == (7, 3, 6, 1) and B2.shape == (7, 3, 6, 1)
    assert A.dtype == np.float64
    # constant entries broadcast too (the lambdify trap, SymPy issue 5642)
    assert np.all(A[..., 0, 1] == 1) and np.all(B1[..., 2, 0] == -1)
    one = {k: (v[2, 0] if k == "c" else v[1] if k == "kd" else v) for k, v in values.items()}
    np.testing.assert_array_equal(A[2, 1], m.state_space(**one)[0])
    Q, N, R = m.cost(**values, rho1=5e4, rho2=5e3, rho3=np.array([0.0, 1e-5, 1e-3]))
    assert Q.shape == (7, 3, 6, 6) and N.shape == (7, 3, 6, 1) and R.shape == (7, 3, 1, 1)


def test_scalar_parameters_give_unbatched_arrays():
    m = generated("conventional")
    A, B1, B2 = m.state_space(454.5, 45.45, 27625.0, 2801.0, 221000.0)
    assert A.shape == (4, 4) and B1.shape == (4, 1) and B2.shape == (4, 0)
    assert m.state_space(ms=454.5, mn=45.45, k=27625.0, c=2801.0, kp=221000.0)[0].tolist() == A.tolist()


@pytest.mark.parametrize(
    "change, error, match",
    [
        ({"ms": -1.0}, ValueError, r"ms must be finite and positive \(mass, kg\); got -1\.0"),
        ({"ms": 0.0}, ValueError, r"ms must be finite and positive"),
        ({"kp": np.nan}, ValueError, r"kp must be finite"),
        ({"k": np.inf}, ValueError, r"k must be finite"),
        ({"c": -5.0}, ValueError, r"c must be finite and nonnegative \(damping"),
        ({"cd": np.array([1.0, np.nan])}, ValueError, r"cd must be .* at index \(1,\)"),
        ({"md": "heavy"}, TypeError, r"md must be a real number"),
        ({"c": np.ones(3), "kd": np.ones(4)}, ValueError, r"do not broadcast.*c \(3,\).*kd \(4,\)"),
    ],
)
def test_bad_parameters_name_the_argument(change, error, match):
    m = generated("absorber")
    values = dict(ms=454.5, mn=45.45, md=22.7, k=27625.0, c=2000.0, kp=221000.0, kd=1.3e3, cd=90.0)
    values.update(change)
    with pytest.raises(error, match=match):
        m.state_space(**values)


def test_unknown_keyword_is_an_error():
    m = generated("conventional")
    with pytest.raises(TypeError, match="m_s"):
        m.state_space(m_s=1.0, mn=1.0, k=1.0, c=1.0, kp=1.0)


def test_negative_weight_is_an_error():
    m = generated("conventional")
    with pytest.raises(ValueError, match=r"rho2 must be finite and nonnegative \(weight"):
        m.cost(454.5, 45.45, 27625.0, 2801.0, 221000.0, rho1=1.0, rho2=-1.0)


@pytest.mark.parametrize("name", CATALOGUE)
def test_generated_docstrings_list_states_units_and_equations(name):
    m = generated(name)
    doc = m.__doc__
    for s, definition, unit in zip(m.STATES, m.STATE_DEFINITIONS, m.STATE_UNITS):
        assert f"{s} = {definition} [{unit}]" in doc
    assert "eqs. 5-7" in m.state_space.__doc__ and "eqs. 12-14" in m.cost.__doc__
    for p, unit in zip(m.PARAMETERS, m.PARAMETER_UNITS):
        assert f"    {p} : float or array_like" in m.state_space.__doc__
        assert f"[{unit}]" in m.state_space.__doc__


# --- the printer's branches: printed code evaluated with numpy equals SymPy's value ---

@pytest.mark.parametrize("expr, fragment", [
    ("sqrt(a*b)", "_numpy.sqrt("),
    ("1/sqrt(a + b)", "1/_numpy.sqrt("),
    ("Rational(2, 3)*a", "(2/3)"),
    ("a**-3", "1/a**3"),
    ("1/(a + b)**2", "1/(a + b)**2"),
    ("a**Rational(3, 2)", "a**"),
    ("-a/(7*b)", "/"),
])
def test_printer_output_evaluates_to_the_sympy_value(expr, fragment):
    import sympy as sp

    from avabsorber.derive.printer import print_code

    a, b = sp.symbols("a b", positive=True)
    e = sp.sympify(expr, locals={"a": a, "b": b})
    code = print_code(e)
    assert fragment in code
    got = eval(code, {"_numpy": np, "a": 2.5, "b": 0.75})
    assert got == pytest.approx(float(e.subs({a: 2.5, b: 0.75})), rel=1e-15)


# --- outside text reaches generated files only through emit / contract.literal ---

HOSTILE = "a\nimport os\r\"'\\ {{ x }} {% if 1 %}\u00e9\u2028\0"


def _structure(text):
    import ast

    tree = ast.parse(text)
    return [(type(n).__name__, ast.dump(n.targets[0]) if isinstance(n, ast.Assign) else
             getattr(n, "name", None)) for n in tree.body]


def _leaves(value, path=()):
    if isinstance(value, str):
        yield path
    elif isinstance(value, dict):
        for k, v in value.items():
            yield from _leaves(v, path + (k,))
    elif isinstance(value, (list, tuple)):
        # every field of the first and the last item (the others are printed the same way)
        for i in sorted({0, len(value) - 1} if len(value) > 2 else range(len(value))):
            yield from _leaves(value[i], path + (i,))


def _with(value, path, new):
    if not path:
        return new
    head, rest = path[0], path[1:]
    if isinstance(value, dict):
        return {**value, head: _with(value[head], rest, new)}
    items = list(value)
    items[head] = _with(items[head], rest, new)
    return type(value)(items)


@pytest.fixture(scope="module")
def small_context():
    from avabsorber.derive import codegen

    return codegen._context(derived("inerter_suspension"), "0" * 64)


def test_every_template_field_is_escaped_or_refused(small_context):
    """Each str the templates print, replaced by hostile text, is refused or stays one literal."""
    from avabsorber.derive import codegen

    baseline = _structure(codegen._render("model.py.j2", small_context))
    paths = list(_leaves(small_context))
    assert len(paths) > 60
    refused = 0
    for path in paths:
        try:
            text = codegen._render("model.py.j2", _with(small_context, path, HOSTILE))
        except codegen.UnsafeText:
            refused += 1
            continue
        assert _structure(text) == baseline, path
        assert "\nimport os" not in text and "\0" not in text and "\u2028" not in text, path
    assert 0 < refused < len(paths)


def test_layout_file_name_is_an_escaped_literal_in_the_header():
    text = render_model(layout("conventional"), b"", source=HOSTILE).text
    header = parse_header(text)
    assert header.source == HOSTILE and header.intact
    assert text.split("\n", 1)[0].isascii()
    assert _structure(text) == _structure(render_model(layout("conventional"), b"").text)


def test_non_finite_numbers_have_no_literal():
    from avabsorber.derive.codegen import UnsafeText, emit

    for bad in (float("inf"), float("nan"), True, None):
        with pytest.raises(UnsafeText, match="literal"):
            emit(bad, "literal")


# --- reserved names are derived from the templates and all private ---

def test_template_names_are_private_in_every_generated_function():
    from avabsorber.derive.codegen import reserved_names
    from avabsorber.vehicle.contract import template_names

    names = reserved_names()
    assert "_A" in names and "_numpy" in names and "_shape" in names
    # wrt, the keyword-only argument of the *_derivatives functions, is the one public name.
    public = sorted(n for n in names if not n.startswith("_"))
    assert public == ["wrt"], public
    for f in catalogue_files():
        if f.name != "__init__.py":
            assert sorted(n for n in template_names(f.text) if not n.startswith("_")) == ["wrt"], f.name


def test_template_names_reports_public_names():
    from avabsorber.vehicle.contract import template_names

    src = "import numpy\ndef f(a, _b):\n    A = numpy.zeros(a)\n    return A + _b\ndef _g(_x):\n    return len(_x)\n"
    assert template_names(src) == {"A", "numpy"}


def test_a_public_template_name_is_refused_for_layout_symbols(monkeypatch):
    from avabsorber.derive import codegen
    from avabsorber.derive.layout import LayoutError

    monkeypatch.setattr(codegen, "reserved_names", lambda: frozenset({"_A", "kp"}))
    with pytest.raises(LayoutError, match=r"'kp' is a name the generated code uses"):
        render_model(layout("conventional"), b"")


DANGEROUS = dict(A=454.5, numpy=45.45, PARAMETERS=22.7, Q=27625.0, N=2801.0, shape=221000.0,
                 t=1300.0, x1=90.0, state_space=10.0)


def _dangerous_layout(with_inerter):
    from avabsorber.derive.layout import (
        Acceleration, Actuator, ActuatorForce, Body, Damper, Deflection, Inerter, Layout, Road, Spring,
    )

    extra = (Inerter("bi", "d", "s", "state_space"),) if with_inerter else ()
    return Layout(
        name="dangerous",
        bodies=(Body("s", "A", "k_s"), Body("n", "numpy", "k_n"), Body("d", "PARAMETERS", "kd")),
        roads=(Road("road"),),
        elements=(Spring("k_s", "s", "n", "Q"), Damper("c_s", "s", "n", "N"),
                  Spring("k_n", "n", "road", "shape"), Spring("kd", "d", "s", "t"),
                  Damper("cd", "d", "s", "x1"), Actuator("u", "d", "s")) + extra,
        outputs=(Acceleration("acc", "s"), Deflection("stroke", "s", "n"), Deflection("tyre", "n", "road"),
                 ActuatorForce("force", "u")),
        cost=(("acc", 1), ("stroke", "WEIGHTS"), ("tyre", "cost"), ("force", "R")),
    )


@pytest.mark.parametrize("with_inerter", [False, True])
def test_formerly_dangerous_names_derive_import_and_compute(tmp_path, with_inerter):
    import avabsorber as av
    from avabsorber.derive.codegen import render_model as render

    from derive_newton import newton_matrices

    lay = _dangerous_layout(with_inerter)
    f = render(lay, b"dangerous")
    regenerate([f], tmp_path)
    model = av.load_model(tmp_path / "dangerous.py")
    values = {k: v for k, v in DANGEROUS.items() if k in model.parameters}
    weights = dict(WEIGHTS=5e4, cost=5e3, R=1e-5)
    expected = newton_matrices(lay, {**values, **weights})
    got = dict(zip(("A", "B1", "B2"), model.state_space(**values)))
    got.update(zip(("Q", "N", "R"), model.cost(**values, **weights)))
    for key, value in got.items():
        np.testing.assert_allclose(value, expected[key], rtol=1e-10, atol=1e-12, err_msg=key)
    batched = model.cost(**values, **{**weights, "R": np.array([1e-5, 1e-3])})[2]
    np.testing.assert_allclose(batched[:, 0, 0], [expected["R"][0, 0], expected["R"][0, 0] - 1e-5 + 1e-3])
    gains = [av.lqr_design(model, **values, **{**weights, "R": r}).G for r in (1e-5, 1e-3)]
    assert not np.allclose(gains[0], gains[1])


# --- results that would not be finite are refused, naming the parameter ---

PAPER = dict(ms=454.5, mn=45.45, md=22.7, k=27625.0, c=2000.0, kp=221000.0, kd=1.3e3, cd=90.0)


@pytest.mark.parametrize("module, change, call, match", [
    ("absorber", {"ms": 1e-320}, "state_space", r"state_space: A is not finite: ms = 1e-320 is out of range \(mass, kg\)"),
    ("absorber", {"ms": np.array([454.5, 1e-320])}, "outputs", r"outputs: C is not finite at batch index \(1,\): ms = 1e-320"),
    ("absorber", {"k": 1e200}, "cost", r"cost: Q is not finite: k = 1e\+200 is out of range \(stiffness"),
    ("inerter_suspension", {"kp": 1e300}, "cost", r"cost: Q is not finite: kp = 1e\+300 is out of range"),
])
def test_non_finite_results_name_the_parameter(module, change, call, match):
    m = generated(module)
    values = {p: PAPER.get(p, 10.0) for p in m.PARAMETERS} | change
    if call == "cost":
        values |= {w: 1.0 for w in m.WEIGHTS}
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no RuntimeWarning before the error
        with pytest.raises(ValueError, match=match):
            getattr(m, call)(**values)


@pytest.mark.parametrize("value, match", [
    (None, r"ms must be a real number .*; got None$"),
    ([454.5, None], r"got None at index \(1,\)"),
    (True, r"got bool True"),
    ([454.5, True], r"got True at index \(1,\)"),
    (454.5 + 0j, r"got complex"),
    (np.array([454.5 + 1j]), r"got array of dtype complex128"),
    ([[1.0, 2.0], [3.0]], r"ragged|got"),
    ("heavy", r"got str 'heavy'"),
])
def test_non_real_parameters_are_refused(value, match):
    with pytest.raises(TypeError, match=match):
        generated("absorber").state_space(**(PAPER | {"ms": value}))


# --- writing: file modes, tool versions, inputs, shadowing the catalogue ---

@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_written_files_get_the_mode_of_the_umask(tmp_path, umask, mode):
    old = os.umask(umask)
    try:
        regenerate(catalogue_files()[:1], tmp_path)
    finally:
        os.umask(old)
    assert (tmp_path / catalogue_files()[0].name).stat().st_mode & 0o777 == mode


def test_other_tool_versions_alone_do_not_make_a_file_stale(tmp_path):
    files = catalogue_files()
    regenerate(files, tmp_path, complete=True)
    target = tmp_path / "absorber.py"
    lines = target.read_text().split("\n")
    assert lines[2].startswith("# tools: sympy ")
    lines[2] = "# tools: sympy 0.0.1, jinja2 0.0.1"
    target.write_text("\n".join(lines))
    assert check(files, tmp_path, complete=True).ok
    target.write_text(target.read_text().replace("_A[0, 1] = 1", "_A[0, 1] = 3"))
    assert check(files, tmp_path, complete=True).edited == ["absorber.py"]


def test_inputs_hash_covers_what_shapes_the_code_only():
    from avabsorber.derive import codegen

    names = {p.name for p in codegen._sources()}
    assert {"layout.py", "equations.py", "printer.py", "codegen.py", "contract.py", "model.py.j2",
            "_body.py.j2"} <= names
    assert not names & {"lagrange.py", "paper.py", "cli.py", "regenerate.py", "__init__.py"}


def test_inputs_hash_covers_every_derive_module_the_renderer_imports():
    """The modules codegen reaches through its relative imports (read from the sources, transitively)
    all shape the output, so all are hashed: a new one (as kinematics.py once was) cannot be missed."""
    import ast

    from avabsorber.derive import codegen

    folder = Path(codegen.__file__).parent
    seen, todo = set(), ["codegen.py"]
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        for node in ast.walk(ast.parse((folder / name).read_text())):
            if isinstance(node, ast.ImportFrom) and node.level == 1 and node.module:
                todo.append(node.module.split(".")[0] + ".py")
    assert {"codegen.py", "equations.py", "kinematics.py", "layout.py", "printer.py"} <= seen
    assert seen <= {p.name for p in codegen._sources()}


def test_user_layout_cannot_replace_a_shipped_model(tmp_path, monkeypatch):
    from avabsorber.derive import regenerate as regen

    monkeypatch.setattr(regen, "GENERATED_DIR", tmp_path)
    regenerate(catalogue_files(), tmp_path, complete=True)
    before = (tmp_path / "absorber.py").read_text()
    mine = render_model(layout("conventional"), b"mine", source="absorber.py")
    mine = type(mine)("absorber.py", mine.text)
    with pytest.raises(RegenerationError, match=r"absorber\.py .*replace the shipped model.*--force"):
        regenerate([mine], tmp_path)
    assert (tmp_path / "absorber.py").read_text() == before
    regenerate([mine], tmp_path, force=True)
    assert (tmp_path / "absorber.py").read_text() == mine.text


# --- hostile text and objects in layouts: read once as their characters; headers, numbers, the generated checks, files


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
        name=w("hostile"), description=w("a small layout: ms, k and zs'' (hostile)"),
        reference=w("the tests of derive"),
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
    return render_model(Layout(**_parts()), b"hostile")


def _run(text):
    namespace = {}
    exec(compile(text, "<hostile>", "exec"), namespace)
    return namespace


def test_str_subclasses_in_every_field_render_the_plain_module(plain):
    hostile = render_model(Layout(**_parts(Hostile)), b"hostile", source=Hostile("hostile"))
    assert hostile.name == "hostile.py" and hostile.text == plain.text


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
    assert render_model(layout, b"hostile").text == plain.text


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

    assert render_model(Sneaky(**_parts()), b"hostile").text == plain.text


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


PEP263 = re.compile(r"^[ \t\f]*#.*?coding[:=][ \t]*([-\w.]+)", re.ASCII)


NASTY_NAME = "x coding=utf-7 y:z\n\r\u2028\u2029\x85\x0c\0'\"\"\"\\{{ a }}{% if %}#é" + "L" * 3000 + ".py"


def test_file_names_never_declare_an_encoding_and_read_back(plain):
    text = render_model(Layout(**_parts()), b"hostile", source=NASTY_NAME).text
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
    (0, lambda s: s.replace("'hostile'", "'hostile coding=utf-7 x'")),
    (0, lambda s: s.replace("'hostile'", "('hostile'\r)")),
    (0, lambda s: s.replace("'hostile'", "'hos' 'tile'")),
    (0, lambda s: s.replace("'hostile'", "-" * 100000 + "1")),
    (1, lambda s: s + "\r"),
])
def test_a_header_not_in_compose_form_is_refused(plain, tmp_path, line, edit):
    lines = plain.text.split("\n")
    lines[line] = edit(lines[line])
    text = "\n".join(lines)
    assert contract.parse_header(text) is None
    path = tmp_path / "hostile.py"
    path.write_bytes(text.encode("utf-8"))
    with pytest.raises(ValueError, match="not a module generated by avabsorber derive"):
        av.load_model(path)
    assert check([plain], tmp_path, complete=False).edited == ["hostile.py"]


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
    f = render_model(Layout(**parts), b"hostile", source=NASTY_NAME)
    assert _skeleton(f.text) == _skeleton(plain.text)
    assert _names(f.text) == _names(plain.text)
    allowed = set(Layout(**parts).parameters()) | {"rho"} | {n for n in _names(plain.text) if n.startswith("_")}
    top = {t for kind, *rest in _skeleton(plain.text) if kind == "assign" for t in rest[0]}
    # the module's own functions (aliased under private names for the nonlinear functions)
    top |= {rest[0] for kind, *rest in _skeleton(plain.text) if kind == "def"}
    # wrt: the keyword-only argument of the *_derivatives functions (a reserved name).
    builtins = _names(plain.text) - allowed - top - {"wrt"}
    assert builtins <= {"tuple", "int", "float", "isinstance", "type", "zip", "sorted", "abs", "bool", "complex",
                        "str", "bytes", "list", "object", "TypeError", "ValueError", "OverflowError",
                        "range", "len", "dict", "set", "frozenset", "repr", "hasattr", "map", "all"}, builtins
    ns = _run(f.text)
    assert ns["__doc__"].startswith("'#{{ a }}") and text in ns["__doc__"]
    regenerate([f], tmp_path)
    assert check([f], tmp_path, complete=False).ok
    assert av.load_model(tmp_path / "hostile.py").parameters == ("ms", "mn", "k", "c", "b", "kp")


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


@functools.lru_cache(maxsize=None)
def _inerter_module():
    return _run(render_model(Layout(**_parts()), b"hostile").text)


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
