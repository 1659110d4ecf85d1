"""Generated modules: freshness, determinism, headers, edits, and the API."""

import importlib
import os
import subprocess
import sys

import numpy as np
import pytest

from avabsorber.derive.codegen import render_model
from avabsorber.derive.layouts import CATALOGUE
from avabsorber.derive.regenerate import GENERATED_DIR, RegenerationError, check, regenerate
from avabsorber.vehicle.contract import parse_header

from derive_cache import catalogue_files, derived, layout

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


def test_output_is_identical_under_different_hash_seeds(tmp_path):
    """A process without hash randomisation (PYTHONHASHSEED=0) renders the same bytes as this one
    (randomised) and as the committed files; a point-mass, an inerter and a rigid-body layout
    (the whole catalogue's render is checked by the up-to-date test)."""
    names = ("absorber", "inerter_suspension", "half_car", "half_car_absorbers")
    code = (
        "import sys; from pathlib import Path\n"
        "from avabsorber.derive.codegen import render_model\n"
        "from avabsorber.derive.regenerate import render_catalogue\n"
        "import avabsorber.derive.regenerate as r\n"
        f"r.CATALOGUE = {names!r}\n"
        "for f in render_catalogue(): (Path(sys.argv[1]) / f.name).write_text(f.text)\n"
    )
    out = tmp_path / "seed0"
    out.mkdir()
    env = dict(os.environ, PYTHONHASHSEED="0")
    subprocess.run([sys.executable, "-c", code, out], check=True, env=env)
    here = {f.name: f.text.encode() for f in catalogue_files()}
    assert sys.flags.hash_randomization
    for name in names:
        fresh = (out / f"{name}.py").read_bytes()
        assert fresh == here[f"{name}.py"] == (GENERATED_DIR / f"{name}.py").read_bytes(), name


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
        scale = np.abs(expected[key]).max(initial=1e-300)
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
