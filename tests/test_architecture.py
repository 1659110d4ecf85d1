"""The runtime's three layers depend one way: apps -> vehicle -> numerics -> numpy/scipy.

Checked from the imports of every source file (static), and from what
``import avabsorber`` loads (dynamic): the applications load only when used.
"""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "avabsorber"
# What each layer may import from inside the project.
ALLOWED = {
    "numerics": {"numerics"},
    "vehicle": {"numerics", "vehicle", "generated"},
    "apps": {"numerics", "vehicle", "apps", "generated", "top"},
}
SOURCES = sorted(p for p in PACKAGE.rglob("*.py"))


def _layer(path: Path) -> str:
    parts = path.relative_to(PACKAGE).parts
    return parts[0] if len(parts) > 1 else "top"


def _project_imports(path: Path) -> list:
    """(line, layer) of every import of the project's own packages in ``path``."""
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    package = path.relative_to(ROOT).with_suffix("").parts[:-1]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = list(package[: len(package) - node.level + 1])
                targets = [".".join(base + ([node.module] if node.module else []))]
                if node.module is None:
                    targets = [".".join(base + [a.name]) for a in node.names]
            else:
                targets = [node.module or ""]
        else:
            continue
        for name in targets:
            parts = name.split(".")
            if parts[0] != "avabsorber":
                continue
            out.append((node.lineno, parts[1] if len(parts) > 1 and parts[1] in
                        ("numerics", "vehicle", "apps", "generated", "derive") else "top"))
    return out


@pytest.mark.parametrize("path", [p for p in SOURCES if _layer(p) in ALLOWED],
                         ids=lambda p: str(p.relative_to(PACKAGE)))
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
