"""Bad layouts give errors that name the element; names cannot inject code."""

import jinja2
import pytest
import sympy as sp

from avabsorber.derive import codegen
from avabsorber.derive.equations import derive_model
from avabsorber.derive.layout import (
    Acceleration, Actuator, Body, Damper, Deflection, Inerter, Layout, LayoutError, Road, Spring,
)



def quarter_car(**change):
    parts = dict(
        name="qc",
        bodies=(Body("s", "ms", "k"), Body("n", "mn", "kp")),
        roads=(Road("road"),),
        elements=(Spring("k", "s", "n", "k"), Damper("c", "s", "n", "c"), Spring("kp", "n", "road", "kp")),
        outputs=(Acceleration("acc", "s"), Deflection("tyre", "n", "road")),
        cost=(("acc", 1), ("tyre", "rho2")),
    )
    parts.update(change)
    return Layout(**parts)


def test_quarter_car_is_valid():
    assert quarter_car().parameters() == ("ms", "mn", "k", "c", "kp")


@pytest.mark.parametrize(
    "change, match",
    [
        ({"elements": (Spring("k", "s", "wheel", "k"), Spring("kp", "n", "road", "kp"))},
         r"spring 'k': unknown node 'wheel'"),
        ({"bodies": (Body("s", "ms", "k"), Body("s", "mn", "kp"))}, r"body 's': duplicate name"),
        ({"elements": (Spring("k", "s", "n", "k"), Spring("k", "n", "road", "kp"))},
         r"spring 'k': duplicate name"),
        ({"bodies": (Body("s", "ms", "k"), Body("n", "k", "kp"))},
         r"'k': duplicate name, already used by mass of body 'n'"),
        ({"name": "my-model"}, r"layout 'my-model': names must be ASCII identifiers"),
        ({"name": "class"}, r"'class' is a Python keyword"),
        ({"bodies": (Body("s", "ms", "k"), Body("n", "mn)\nimport os#", "kp"))},
         r"mass of body 'mn\)\\nimport os#'.*identifiers"),
        ({"bodies": (Body("s", "ms", "k"), Body("n", "", "kp"))}, r"body 'n': it has no mass symbol"),
        ({"bodies": (Body("s", "ms", "k"), Body("n", "mn", "kp", description='x"""; import os'))},
         r"body 'n': description may not contain"),
        ({"bodies": (Body("s", "ms", "k"), Body("n", "mn", "c"))}, r"body 'n': it hangs from element 'c'|no path"),
        ({"bodies": (Body("s", "ms", "k"), Body("n", "mn", "shock"))}, r"body 'n': hangs_from names unknown element 'shock'"),
        ({"bodies": (Body("s", "ms", "k"), Body("n", "_mn", "kp"))}, r"'_mn' starts with '_', which is reserved for generated code"),
        ({"cost": (("acc", 1), ("tyre", "_rho"))}, r"weight '_rho'.*identifiers|reserved"),
        ({"cost": (("acc", float("inf")),)}, r"cost term 'acc': weight must be .*finite positive number, got inf"),
        ({"cost": (("acc", float("nan")),)}, r"cost term 'acc': weight must be .*got nan"),
        ({"cost": (("acc", 10**400),)}, r"cost term 'acc': weight must be"),
        ({"cost": (("acc", True),)}, r"cost term 'acc': weight must be"),
        ({"outputs": (), "cost": ()}, r"layout 'qc': it has no outputs"),
        ({"outputs": (Acceleration("acc", "road"),)}, r"output 'acc': 'road' is not a body"),
        ({"cost": (("speed", 1),)}, r"cost term 'speed': not an output"),
        ({"cost": (("acc", -1.0),)}, r"cost term 'acc': weight must be"),
        ({"elements": (Spring("k", "s", "n", "k"), Damper("c", "s", "n", "k"), Spring("kp", "n", "road", "kp"))},
         r"damper 'c': symbol 'k' is already a stiffness"),
        ({"elements": (Spring("k", "s", "n", "k"), Spring("kp", "n", "road", "kp"), Inerter("b", "n", "road", "b"))},
         r"inerter 'b': an inerter on a road node"),
        ({"roads": (Road("road"), Road("road2", "h2", "d2"))}, r"road 'road2': no spring or damper attaches to it"),
        ({"elements": (Spring("k", "s", "n", "k"), Spring("kp", "n", "road", "kp"), Actuator("u", "s", "s"))},
         r"actuator 'u': both ends are node 's'"),
    ],
)
def test_bad_layouts_name_the_element(change, match):
    with pytest.raises(LayoutError, match=match):
        quarter_car(**change)


def test_body_loop_has_no_path_to_the_road():
    with pytest.raises(LayoutError, match=r"no path to a road node"):
        Layout(
            name="loop",
            bodies=(Body("a", "ma", "k1"), Body("b", "mb", "k2")),
            roads=(Road("road"),),
            elements=(Spring("k1", "a", "b", "k1"), Spring("k2", "b", "a", "k2"), Spring("k3", "a", "road", "k3")),
            outputs=(),
        )


def test_body_hanging_from_an_actuator_is_refused():
    with pytest.raises(LayoutError, match=r"body 'n': it hangs from actuator 'u'"):
        quarter_car(
            bodies=(Body("s", "ms", "k"), Body("n", "mn", "u")),
            elements=(Spring("k", "s", "n", "k"), Spring("kp", "n", "road", "kp"), Actuator("u", "n", "road")),
        )


def test_element_between_two_roads_trees_is_refused():
    layout = Layout(
        name="two_wheels",
        bodies=(Body("a", "ma", "ka"), Body("b", "mb", "kb")),
        roads=(Road("front", "h1", "d1"), Road("rear", "h2", "d2")),
        elements=(Spring("ka", "a", "front", "ka"), Spring("kb", "b", "rear", "kb"), Spring("kab", "a", "b", "kab")),
        outputs=(Acceleration("acc", "a"),),
    )
    with pytest.raises(LayoutError, match=r"springs \['kab'\]: their deflections depend on road elevations.*"
                       r"give the layout road_cutoff="):
        derive_model(layout)


def test_element_between_two_roads_trees_is_derived_with_shaped_roads():
    """The same layout with a road cut-off: the road elevations are states, h' = -w0 h + d."""
    layout = Layout(
        name="two_wheels",
        bodies=(Body("a", "ma", "ka"), Body("b", "mb", "kb")),
        roads=(Road("front", "h1", "d1"), Road("rear", "h2", "d2")),
        elements=(Spring("ka", "a", "front", "ka"), Spring("kb", "b", "rear", "kb"), Spring("kab", "a", "b", "kab")),
        outputs=(Acceleration("acc", "a"),),
        road_cutoff="w0",
    )
    model = derive_model(layout)
    assert model.state_definitions[-2:] == ("h1", "h2")
    w0, kab, ma = (sp.Symbol(n, positive=True) for n in ("w0", "kab", "ma"))
    assert model.A[4, 4] == -w0 and model.B1[4, 0] == 1 and model.B1[0, 0] == -1
    # zb - za = x3 - x1 + h2 - h1: the coupling spring pulls a with kab*(h2 - h1).
    assert sp.simplify(model.A[1, 5] - kab / ma) == 0 and sp.simplify(model.A[1, 4] + kab / ma) == 0


def test_output_with_road_velocity_feedthrough_is_refused():
    layout = quarter_car(
        elements=(Spring("k", "s", "n", "k"), Spring("kp", "n", "road", "kp"), Damper("ct", "n", "road", "ct")),
        outputs=(Acceleration("wheel_acc", "n"),), cost=(),
    )
    with pytest.raises(LayoutError, match=r"output 'wheel_acc': it depends directly on the road velocity"):
        derive_model(layout)


def test_templates_are_strict():
    env = codegen._environment()
    assert env.undefined is jinja2.StrictUndefined
    with pytest.raises(jinja2.UndefinedError):
        env.get_template("model.py.j2").render(name=codegen.emit("x", "name"))


def test_templates_refuse_text_that_skipped_the_filters():
    env = codegen._environment()
    with pytest.raises(codegen.UnsafeText, match="without a filter"):
        env.from_string("{{ value }}").render(value="raw")
    assert env.from_string("{{ value|text }} {{ n }}").render(value="ok", n=3) == "ok 3"


def test_layout_file_errors_name_the_file_and_write_nothing(tmp_path, capsys):
    from test_user_layout import derive_cli

    def run_cli(*args):
        return derive_cli(capsys, *args)

    bad = tmp_path / "broken.py"
    bad.write_text("from avabsorber.derive.layout import *\nLAYOUT = Layout(name='x',\n")
    out = tmp_path / "out"
    res = run_cli("derive", bad, "--out", out)
    assert res.returncode == 2
    assert "broken.py" in res.stderr and "syntax error" in res.stderr
    assert not out.exists()

    unsafe = tmp_path / "unsafe.py"
    unsafe.write_text(
        "from avabsorber.derive.layout import *\n"
        "LAYOUT = Layout(name='ok', bodies=(Body('s', 'ms; import os', 'k'),), roads=(Road('road'),),\n"
        "    elements=(Spring('k', 's', 'road', 'k'),), outputs=())\n"
    )
    res = run_cli("derive", unsafe, "--out", out)
    assert res.returncode == 2
    assert "unsafe.py" in res.stderr and "mass of body 'ms; import os'" in res.stderr
    assert not out.exists()


# --- more kinds of invalid layouts: elements between roads, module names, names NFKC would merge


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
