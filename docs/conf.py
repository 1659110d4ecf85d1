"""Sphinx configuration of the avabsorber documentation.

Build (from the repository's root, after ``pip install -e ".[docs]"``)::

    .venv/bin/python -m sphinx -W --keep-going -b html docs docs/_build/html

Warnings are errors.  The guides are MyST notebooks executed at every build
(``mystnb: execution_mode: force`` in their front matter), so their code cannot
drift from the library; the notebooks of ``notebooks/`` are shown with the
outputs stored in ``docs/notebooks/`` by ``docs/execute_notebooks.py`` (not
re-executed here), and the build refuses a stored copy whose cells differ from
its notebook's.  The API reference is written from the packages' ``__all__``
(:mod:`apigen`) at every build.
"""

from __future__ import annotations

import sys
from pathlib import Path

import nbformat

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

import apigen  # noqa: E402

import avabsorber  # noqa: E402

project = "avabsorber"
author = "the avabsorber authors"
copyright = "2026, the avabsorber authors"
release = version = avabsorber.__version__

extensions = [
    "myst_nb",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx-mathjax-offline",  # MathJax from the site itself: the equations render offline
    "numpydoc",
]
exclude_patterns = ["_build", "README.md", "**.ipynb_checkpoints", "jupyter_execute"]
html_theme = "furo"
html_title = "avabsorber"
html_static_path: list = []

# MyST: $...$ and $$...$$ math, ::: fences; the guides run in a kernel, the stored notebooks never do.
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3
nb_execution_mode = "off"
nb_execution_raise_on_error = True
nb_execution_timeout = 300
nb_execution_show_tb = True
nb_merge_streams = True

# The API: signatures with their type hints; numpydoc renders the sections, autosummary the tables.
autodoc_default_options = {"member-order": "bysource"}
autodoc_typehints = "signature"
autodoc_preserve_defaults = True
autosummary_generate = False
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

# Every reference into avabsorber must resolve.  Names outside it (numpy, scipy, the standard library)
# have no inventory on an offline machine, so they stay plain text.
nitpicky = True
_EXTERNAL = ("numpy", "np", "scipy", "matplotlib", "control", "dask", "distributed", "sympy", "jinja2", "typing",
             "collections", "pathlib", "os", "argparse", "dataclasses", "enum", "numbers", "types", "warnings",
             "concurrent", "threading", "json", "io", "abc", "re", "subprocess", "importlib", "functools", "builtins",
             "tqdm", "datetime", "contextlib", "math", "logging", "tempfile", "shutil", "inspect", "ast", "hashlib",
             "str", "dict", "list", "tuple", "set", "frozenset", "int", "float", "bytes", "object")
nitpick_ignore_regex = [
    (r"py:.*", rf"({'|'.join(_EXTERNAL)})(\..*)?"),
    (r"py:.*", r"(ArrayLike|NDArray|ndarray|Path|Figure|Axes|Callable|Iterable|Mapping|Sequence|Any|Optional|Union"
               r"|Literal|StateSpace|TransferFunction|StateSpaceContinuous|Client|Future|array_like|None|Ellipsis)"),
]


def _builtin_names() -> set:
    import builtins

    return set(dir(builtins))


nitpick_ignore = [(role, name) for role in ("py:class", "py:obj", "py:exc", "py:func", "py:data")
                  for name in sorted(_builtin_names())]


def _check_stored_notebooks() -> None:
    """Refuse to build with a stored notebook that is missing or whose cells differ from its source."""
    stale = []
    for source in sorted((ROOT / "notebooks").glob("*.ipynb")):
        stored = HERE / "notebooks" / source.name
        if not stored.exists():
            stale.append(f"{stored.relative_to(ROOT)} is missing")
            continue
        a, b = nbformat.read(source, as_version=4), nbformat.read(stored, as_version=4)
        if [(c.cell_type, c.source) for c in a.cells] != [(c.cell_type, c.source) for c in b.cells]:
            stale.append(f"{stored.relative_to(ROOT)} differs from {source.relative_to(ROOT)}")
    extra = {p.name for p in (HERE / "notebooks").glob("*.ipynb")} - {p.name for p in (ROOT / "notebooks").glob("*.ipynb")}
    stale += [f"docs/notebooks/{name} has no notebook in notebooks/" for name in sorted(extra)]
    if stale:
        raise RuntimeError("the stored notebooks are not current (" + "; ".join(stale)
                           + "): run .venv/bin/python docs/execute_notebooks.py")


_check_stored_notebooks()
_MODULES = apigen.write_pages(HERE / "api")
_ALIASES = apigen.aliases(_MODULES)


def _rewrite(target: str) -> str | None:
    """``target`` through the aliases (a re-exported path, a former module path) to where it is described."""
    parts = target.split(".")
    for cut in range(len(parts), 0, -1):
        head = ".".join(parts[:cut])
        # ``avabsorber.vehicle.design`` is a function and, imported, a former module path: followed by more
        # parts (``avabsorber.vehicle.design.ClosedLoop``) it is the module
        module = sys.modules.get(head)
        if cut < len(parts) and module is not None and module.__name__ != head:
            return ".".join([module.__name__, *parts[cut:]])
        if head in _ALIASES:
            return ".".join([_ALIASES[head], *parts[cut:]])
    return _through_namespace(parts)


def _through_namespace(parts: list) -> str | None:
    """A name that a module imported (``h2.BatchOutcome``): the path its object is defined at, if documented."""
    for cut in range(len(parts) - 1, 0, -1):
        module = sys.modules.get(".".join(parts[:cut]))
        if module is None:
            continue
        obj = getattr(module, parts[cut], None)
        home = getattr(obj, "__module__", None)
        name = getattr(obj, "__qualname__", None)
        if home and name and f"{home}.{name}" != ".".join(parts[:cut + 1]) and "<" not in name:
            return ".".join([home, name, *parts[cut + 1:]])
        return None
    return None


def _resolve_alias(app, env, node, contnode):
    """Resolve a reference through a re-exported path (``avabsorber.design``) to where the name is described."""
    if node.get("refdomain") != "py":
        return None
    target = node.get("reftarget", "")
    module = node.get("py:module") or ""
    domain = env.get_domain("py")
    # a relative target (``.lqg.lqg_design``, ``BatchOutcome``) is tried from the current module up
    scopes = [".".join(module.split(".")[:i]) for i in range(module.count(".") + 1, 0, -1)] if module else []
    sep = "" if target.startswith(".") else "."
    candidates = ([] if target.startswith(".") else [target]) + [f"{scope}{sep}{target}" for scope in scopes
                                                                 if not target.startswith("avabsorber")]
    for candidate in candidates:
        for _ in range(4):  # a former path can lead to a module's import, which leads to the home
            found = domain.resolve_xref(env, node["refdoc"], app.builder, node["reftype"], candidate, node.copy(),
                                        contnode)
            if found is not None:
                return found
            candidate = _rewrite(candidate)
            if candidate is None:
                break
            found = domain.resolve_xref(env, node["refdoc"], app.builder, node["reftype"], candidate, node.copy(),
                                        contnode)
            if found is not None:
                return found
    return None


def _notation(app, what, name, obj, options, lines):
    """Render the docstrings' plain-text batch shapes and absolute values as literals (:func:`apigen.literal_notation`)."""
    lines[:] = [apigen.literal_notation(line) for line in lines]


def setup(app):
    app.connect("missing-reference", _resolve_alias)
    # before numpydoc (priority 500) reads the sections, so that a type line's shape is a literal too
    app.connect("autodoc-process-docstring", _notation, priority=400)
