"""The runtime's three layers depend one way: apps -> vehicle -> numerics -> numpy/scipy.

Checked from the imports of every source file (static, function-local imports
included), and from what ``import avabsorber`` loads (dynamic): the
applications load only when used.  The symbolic side (``derive/``, installed
as ``avabsorber.derive``) may read the runtime's vehicle and numerics layers
but never the applications.  Inside each layer the module import graph has no
circle: a circle held apart by function-local imports is a circle all the same.
"""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "avabsorber"
# Source folder -> the package it is installed as (pyproject.toml's package-dir).
FOLDERS = {PACKAGE: "avabsorber", ROOT / "derive": "avabsorber.derive"}
# What each layer may import from inside the project.
ALLOWED = {
    "numerics": {"numerics"},
    "vehicle": {"numerics", "vehicle", "generated"},
    "apps": {"numerics", "vehicle", "apps", "generated", "top"},
    "derive": {"numerics", "vehicle", "generated", "derive", "top"},
}
SOURCES = sorted(p for p in PACKAGE.rglob("*.py"))
DERIVE_SOURCES = sorted((ROOT / "derive").rglob("*.py"))
LAYER_NAMES = ("numerics", "vehicle", "apps", "generated", "derive")


def _module(path: Path) -> str:
    """The dotted name ``path`` is imported as (``derive/layout.py``: ``avabsorber.derive.layout``)."""
    for folder, package in FOLDERS.items():
        if folder in path.parents:
            parts = path.relative_to(folder).with_suffix("").parts
            parts = parts[:-1] if parts[-1] == "__init__" else parts
            return ".".join((package,) + parts)
    raise ValueError(f"{path} is in no source folder")


def _layer(path: Path) -> str:
    name = _module(path).split(".")
    return name[1] if len(name) > 1 and name[1] in LAYER_NAMES else "top"


def _imported(path: Path) -> list:
    """(line, dotted name) of everything ``path`` imports, module level or inside functions.

    Relative imports are resolved against the package ``path`` is installed
    in; ``from X import a`` names ``X.a`` (a submodule, or a name of ``X``:
    :func:`_graph` tells them apart).
    """
    module = _module(path)
    return _imports_in(path.read_text(encoding="utf-8"), module if path.name == "__init__.py"
                       else module.rpartition(".")[0], str(path))


def _imports_in(source: str, package: str, where: str = "<source>") -> list:
    """(line, dotted name) of the imports in ``source``, a module of ``package`` (see :func:`_imported`)."""
    tree = ast.parse(source, where)
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                origin = ".".join(base + ([node.module] if node.module else []))
            else:
                origin = node.module or ""
            out += [(node.lineno, f"{origin}.{a.name}") for a in node.names]
    return out


def _project_imports(path: Path) -> list:
    """(line, layer) of every import of the project's own packages in ``path``."""
    out = []
    for line, name in _imported(path):
        parts = name.split(".")
        if parts[0] != "avabsorber":
            continue
        out.append((line, parts[1] if len(parts) > 1 and parts[1] in LAYER_NAMES else "top"))
    return out


@pytest.mark.parametrize("path", [p for p in SOURCES + DERIVE_SOURCES if _layer(p) in ALLOWED],
                         ids=lambda p: str(p.relative_to(ROOT)))
def test_layers_import_one_way(path):
    layer = _layer(path)
    for line, target in _project_imports(path):
        assert target in ALLOWED[layer], (
            f"{path.relative_to(ROOT)}:{line}: the {layer} layer imports from avabsorber.{target}")


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_every_module_declares_all(path):
    if path.name == "__main__.py":
        return
    tree = ast.parse(path.read_text(encoding="utf-8"))
    names = {t.id for node in tree.body if isinstance(node, (ast.Assign, ast.AnnAssign))
             for t in (node.targets if isinstance(node, ast.Assign) else [node.target])
             if isinstance(t, ast.Name)}
    assert "__all__" in names, f"{path.relative_to(ROOT)} has no __all__"


def test_import_avabsorber_loads_no_application():
    """Nor the heavy libraries the applications and the solvers' rarer paths need (scipy.linalg: 0.2 s)."""
    code = ("import sys, avabsorber\n"
            "bad = sorted(m for m in sys.modules if m.startswith('avabsorber.apps') or m == 'scipy.optimize'"
            " or m == 'matplotlib' or m == 'scipy.linalg' or m == 'sympy')\n"
            "print(bad)\nsys.exit(1 if bad else 0)")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr


def test_the_applications_modules_load_their_heavy_libraries_when_used():
    """``avabsorber derive`` imports every module of the applications (to read the names their entry
    points take beside a model's values): importing them loads no scipy.optimize, matplotlib or
    scipy.linalg (scipy.optimize alone cost the command 0.35 s)."""
    code = ("import importlib, pkgutil, sys, avabsorber.apps as apps\n"
            "for m in pkgutil.walk_packages(apps.__path__, 'avabsorber.apps.'):\n"
            "    importlib.import_module(m.name)\n"
            "bad = sorted(m for m in ('scipy.optimize', 'matplotlib', 'scipy.linalg', 'scipy.signal') if m in sys.modules)\n"
            "print(bad)\nsys.exit(1 if bad else 0)")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr


def test_public_names_are_reexported():
    import avabsorber as av
    import avabsorber.numerics as numerics
    import avabsorber.vehicle as vehicle

    for package in (numerics, vehicle):
        missing = [n for n in package.__all__ if not hasattr(av, n)]
        assert not missing, f"avabsorber does not re-export {missing} of {package.__name__}"
    assert set(av.__all__) <= set(dir(av))


def _graph(layer: str) -> dict:
    """``{module: {imported module: line}}`` of the layer's modules, among themselves.

    ``from X import a`` is an edge to ``X.a`` when that is a module of the
    layer, else to ``X`` (a name defined in ``X``).  Importing a module also
    runs its packages' ``__init__``; that is not counted as an edge.
    """
    paths = {_module(p): p for p in SOURCES + DERIVE_SOURCES if _layer(p) == layer}
    graph = {}
    for name, path in paths.items():
        edges: dict = {}
        for line, target in _imported(path):
            for candidate in (target, target.rpartition(".")[0]):
                if candidate in paths:
                    if candidate != name:
                        edges.setdefault(candidate, line)
                    break
        graph[name] = edges
    return graph


def _components(graph: dict) -> list:
    """The strongly connected components of ``graph`` with more than one module, each sorted (Tarjan)."""
    index: dict = {}
    low: dict = {}
    stack: list = []
    on_stack: set = set()
    found = []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            members = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                members.append(w)
                if w == v:
                    break
            if len(members) > 1:
                found.append(sorted(members))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(found)


def _circle(graph: dict, members: list) -> list:
    """A shortest circle through the first of ``members``, as ``[m0, m1, ..., m0]`` (breadth first)."""
    start, inside = members[0], set(members)
    parent = {start: None}
    todo = [start]
    while todo:
        v = todo.pop(0)
        for w in sorted(graph[v]):
            if w == start:
                path = [v]
                while parent[path[-1]] is not None:
                    path.append(parent[path[-1]])
                return path[::-1] + [start]
            if w in inside and w not in parent:
                parent[w] = v
                todo.append(w)
    raise AssertionError(f"{members} is not a circle")


def _describe_circles(layer: str) -> str:
    graph = _graph(layer)
    lines = []
    for members in _components(graph):
        circle = _circle(graph, members)
        steps = ", ".join(f"{a.rpartition('.')[2]} imports {b.rpartition('.')[2]} (line {graph[a][b]})"
                          for a, b in zip(circle, circle[1:]))
        short = [m.rpartition(".")[2] for m in members]
        lines.append(f"{len(members)} modules import each other ({', '.join(short)}): e.g. {steps}")
    return "; ".join(lines)


@pytest.mark.parametrize("layer", [
    "numerics",
    "vehicle",
    "apps",
    "derive",
])
def test_no_import_circle_inside_a_layer(layer):
    circles = _describe_circles(layer)
    assert not circles, f"the {layer} layer has import circles: {circles}"


def test_the_circle_check_finds_a_circle_through_function_local_imports():
    graph = {"p.a": {"p.b": 1}, "p.b": {"p.c": 2}, "p.c": {"p.a": 30}, "p.d": {"p.a": 4}}
    assert _components(graph) == [["p.a", "p.b", "p.c"]]
    assert _circle(graph, ["p.a", "p.b", "p.c"]) == ["p.a", "p.b", "p.c", "p.a"]
    # function-local imports count, resolved like module-level ones
    source = "import numpy\n\n\ndef f():\n    from .b import g\n    from .. import top\n    return g\n"
    assert _imports_in(source, "p.q") == [(1, "numpy"), (5, "p.q.b.g"), (6, "p.top")]


def test_the_members_warnings_are_held_back_in_one_place():
    """Suppressing the members' BatchMemberWarning so that the caller warns once is written once
    (``numerics.outcome._quiet_members``); every other module uses it."""
    idiom = 'simplefilter("ignore", BatchMemberWarning)'
    holders = [str(p.relative_to(ROOT)) for p in SOURCES if idiom in p.read_text(encoding="utf-8")]
    assert holders == ["avabsorber/numerics/outcome.py"], holders
