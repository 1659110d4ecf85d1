"""The API reference's pages, written from the packages' ``__all__`` at every build.

Every public module (no component starting with ``_``) of :mod:`avabsorber`
(with :mod:`avabsorber.derive` and :mod:`avabsorber.generated`) gets a page:
its docstring, then every name of its ``__all__``.  A name is described once,
on the page of the module that defines it (``obj.__module__``, when that module
lists it; else the most specific public module that does); every other module
that lists it links there.  So no public name can be left out, and none is
described twice.  :func:`aliases` maps each public path (``avabsorber.design``,
``avabsorber.vehicle.design``) to the described one, so that references
through any of them resolve (``conf.py`` reads it in ``missing-reference``).
"""

from __future__ import annotations

import importlib
import functools
import importlib.util
import inspect
import re
import sys
import pkgutil
import types
import warnings
from pathlib import Path

__all__ = ["PACKAGES", "public_modules", "aliases", "write_pages", "literal_notation"]

PACKAGES = ("avabsorber", "avabsorber.derive", "avabsorber.generated")
# The package pages of the index, in order, and their headings.
_SECTIONS = (
    ("avabsorber", "The package ``avabsorber``"),
    ("avabsorber.numerics", "Numerics"),
    ("avabsorber.vehicle", "Vehicle"),
    ("avabsorber.apps", "Applications"),
    ("avabsorber.derive", "The symbolic side"),
    ("avabsorber.generated", "Generated models"),
)
_NOT_MODULES = {"__main__"}
# The plain-text notations of the docstrings (help() shows them as written) that reST would read as
# markup: a batch shape ``(*S, n, n)`` (an emphasis start) and an absolute value ``|H|`` (a substitution).
_SHAPE = re.compile(r"\([^()\n]*\*[A-Za-z_][^()\n]*(?:\([^()\n]*\)[^()\n]*)*\)")
_BARS = re.compile(r"(?<![`\w|])\|(?=[^\s|])([^|\n`]*?[^\s|])\|(?:_\w+)?(?:\^[\w.]+)?(?![`\w|])")
_LITERAL = re.compile(r"(``.*?``|:[a-z:]+:`[^`]*`|`[^`]*`)")
_LONG_VALUE = 240  # characters: a longer value is left to the docstring


def public_modules(packages: tuple = PACKAGES) -> list:
    """The public modules' names in ``packages``, each package before its modules, in dotted order."""
    names = []
    for pkg in packages:
        module = importlib.import_module(pkg)
        names.append(pkg)
        for info in pkgutil.walk_packages(module.__path__, pkg + "."):
            parts = info.name.split(".")
            if any(p.startswith("_") for p in parts) or parts[-1] in _NOT_MODULES:
                continue
            names.append(info.name)
    return sorted(set(names), key=lambda n: n.split("."))


def _names(module: types.ModuleType) -> list:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # names kept for one release warn when read
        return [(n, _attribute(module, n)) for n in getattr(module, "__all__", ())]


def _attribute(module: types.ModuleType, name: str) -> object:
    """``module.name``; a submodule listed in ``__all__`` but not imported by its package is imported."""
    try:
        return getattr(module, name)
    except AttributeError:
        return importlib.import_module(f"{module.__name__}.{name}")


def _kind(obj: object) -> str:
    if isinstance(obj, types.ModuleType):
        return "module"
    if inspect.isclass(obj):
        return "exception" if issubclass(obj, BaseException) else "class"
    if callable(obj) and (inspect.isfunction(obj) or inspect.isbuiltin(obj) or hasattr(obj, "__wrapped__")):
        return "function"
    return "data"


def _key(name: str, obj: object) -> tuple:
    # data (numbers, strings) may be one object under unrelated names: key it by its name too
    return ("data", name, id(obj)) if _kind(obj) == "data" else ("object", id(obj))


@functools.lru_cache(maxsize=None)
def _source(module: str) -> str:
    spec = importlib.util.find_spec(module)
    if spec is None or not spec.origin or not spec.origin.endswith(".py"):
        return ""
    return Path(spec.origin).read_text(encoding="utf-8")


def _assigns(module: str, name: str) -> bool:
    """Whether a module's source assigns ``name`` at its top level (where a constant is defined)."""
    return re.search(rf"^{re.escape(name)}\s*(?::[^=\n]*)?=(?!=)", _source(module), re.M) is not None


def _homes(modules: list) -> dict:
    """``key -> "module.name"``: where each public object (not a module) is described."""
    listed: dict = {}
    objects: dict = {}
    for m in modules:
        for name, obj in _names(importlib.import_module(m)):
            if _kind(obj) != "module":
                listed.setdefault(_key(name, obj), []).append((m, name))
                objects[_key(name, obj)] = obj
    homes = {}
    for key, places in listed.items():
        obj = objects[key]
        if key[0] == "data":  # a module that assigns the constant itself describes it (every generated model)
            own = [p for p in places if _assigns(*p)]
            for m, name in own:
                homes[(m, name)] = f"{m}.{name}"
        else:
            own = [p for p in places if p[0] == getattr(obj, "__module__", None) and p[1] == obj.__name__]
        m, name = own[0] if own else max(places, key=lambda p: (p[0].count("."), p[0]))
        homes[key] = f"{m}.{name}"
    return homes


def _home(homes: dict, m: str, name: str, obj: object) -> str:
    return homes.get((m, name)) or homes[_key(name, obj)]


def aliases(modules: list) -> dict:
    """Every public path of a described object (``avabsorber.design``) -> the path it is described at.

    The former module paths that :mod:`avabsorber.vehicle` registers (``avabsorber.vehicle.design``) map
    to the modules they are.
    """
    homes = _homes(modules)
    out = {name: module.__name__ for name, module in list(sys.modules.items())
           if name.startswith("avabsorber.") and isinstance(module, types.ModuleType) and module.__name__ != name}
    for m in modules:
        module = importlib.import_module(m)
        for name, obj in _names(module):
            if _kind(obj) == "module":
                out[f"{m}.{name}"] = obj.__name__
            elif _home(homes, m, name, obj) != f"{m}.{name}":
                out[f"{m}.{name}"] = _home(homes, m, name, obj)
    return out


def _attribute_docs(module: str) -> set:
    """The names of a module that carry a documentation comment (``#:``) or string."""
    from sphinx.pycode import ModuleAnalyzer

    try:
        return {name for (space, name) in ModuleAnalyzer.for_module(module).find_attr_docs() if not space}
    except Exception:  # a module without source (none ships so): nothing documented
        return set()


def literal_notation(line: str) -> str:
    """``line`` with its batch shapes ``(*S, ...)`` and absolute values ``|...|`` outside literals made literals."""
    pieces = _LITERAL.split(line)
    for i in range(0, len(pieces), 2):  # the even pieces are outside any literal or role
        piece = _SHAPE.sub(lambda m: f"``{m.group(0)}``", pieces[i])
        pieces[i] = _BARS.sub(lambda m: f"``{m.group(0)}``", piece)
    return "".join(pieces)


_ROLE = re.compile(r"(:[a-z]+:`)(~?)([A-Za-z_][\w.]*)`")


def _summary(obj: object) -> str:
    """The first paragraph of ``obj``'s docstring, its references qualified by the module that holds ``obj``."""
    doc = inspect.getdoc(obj) if not isinstance(obj, (str, int, float, tuple, dict, frozenset, list)) else None
    text = literal_notation((doc or "").strip().split("\n\n")[0].replace("\n", " "))
    module = sys.modules.get(getattr(obj, "__module__", "") or "")

    def qualify(m: re.Match) -> str:
        role, tilde, target = m.groups()
        if module is None or target.startswith("avabsorber") or not hasattr(module, target.split(".")[0]):
            return m.group(0)
        return f"{role}~{module.__name__}.{target}`"

    return _ROLE.sub(qualify, text)


def _role(kind: str) -> str:
    return {"module": "mod", "class": "class", "exception": "exc", "function": "func"}.get(kind, "data")


def _title(text: str) -> str:
    return f"{text}\n{'=' * len(text)}\n"


def _module_page(m: str, homes: dict) -> str:
    module = importlib.import_module(m)
    lines = [_title(f"``{m}``"), f".. automodule:: {m}\n   :no-members:\n"]
    names = _names(module)
    if not hasattr(module, "__all__"):
        lines.append("This module declares no ``__all__``: it has no public names of its own.\n")
        return "\n".join(lines)
    if not names:
        return "\n".join(lines)
    here = [(n, o) for n, o in names if _kind(o) != "module" and _home(homes, m, n, o) == f"{m}.{n}"]
    described = [(n, o) for n, o in here if _kind(o) != "data"]
    data = [(n, o) for n, o in here if _kind(o) == "data"]
    elsewhere = [(n, o) for n, o in names if (n, o) not in here]
    if described:
        lines.append(".. rubric:: Defined here\n\n.. autosummary::\n   :nosignatures:\n")
        lines += [f"   {n}" for n, _ in described]
        lines.append("")
    if data:
        lines.append(".. rubric:: Data\n")
        documented = _attribute_docs(m)
    for n, o in data:
        value = [] if len(repr(o)) > _LONG_VALUE else [f"   :value: {repr(o)}"]
        if n in documented:
            lines += [f".. autodata:: {m}.{n}", *(["   :no-value:"] if not value else []), ""]
        else:
            lines += [f".. py:data:: {n}", *value, ""]
    if elsewhere:
        lines.append(".. rubric:: Also available here\n")
        for n, o in elsewhere:
            kind = _kind(o)
            target = o.__name__ if kind == "module" else _home(homes, m, n, o)
            summary = _summary(o)
            lines.append(f"- :py:{_role(kind)}:`{n} <{target}>`" + (f": {summary}" if summary else ""))
        lines.append("")
    for n, o in described:
        kind = _kind(o)
        directive = {"class": "autoclass", "exception": "autoexception", "function": "autofunction"}[kind]
        options = ["   :members:", "   :undoc-members:", "   :show-inheritance:"] if kind in ("class", "exception") else []
        lines += [f".. {directive}:: {m}.{n}", *options, ""]
    return "\n".join(lines)


def _section(module: str) -> str:
    """The index section a module belongs to: the longest section package that holds it."""
    return max((p for p, _ in _SECTIONS if module == p or module.startswith(p + ".")), key=len)


def write_pages(folder: Path, packages: tuple = PACKAGES) -> list:
    """Write ``index.rst`` and one page per public module into ``folder``; return the modules.

    Files whose text did not change are left as they are, so that Sphinx rebuilds only what changed.
    """
    folder.mkdir(parents=True, exist_ok=True)
    modules = public_modules(packages)
    homes = _homes(modules)
    pages = {f"{m}.rst": _module_page(m, homes) for m in modules}
    index = [_title("API reference"),
             "Every public name of every public module, from the modules' ``__all__``.  Each name is "
             "described on the page of the module that defines it; the pages of the modules that "
             "re-export it (the package ``avabsorber`` first) link there.\n"]
    for pkg, heading in _SECTIONS:
        members = [m for m in modules if _section(m) == pkg]
        index += [f".. toctree::\n   :caption: {heading}\n   :maxdepth: 1\n"] + [f"   {m}" for m in members] + [""]
    pages["index.rst"] = "\n".join(index)
    for name, text in pages.items():
        path = folder / name
        if not path.exists() or path.read_text(encoding="utf-8") != text:
            path.write_text(text, encoding="utf-8")
    for stale in folder.glob("*.rst"):
        if stale.name not in pages:
            stale.unlink()
    return modules
