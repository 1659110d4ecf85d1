"""Expensive derive results, computed once per test run and shared by its workers.

The catalogue is rendered once (:func:`catalogue_files`) and each shipped
layout derived once (:func:`derived`), whichever test (and whichever
pytest-xdist worker) asks first; the render derives through :func:`derived`,
so a layout is derived once for both.  The first process to ask computes
under a file lock and leaves the result (pickled) in the run's folder
(``conftest.py`` makes one per run and removes it at the end, so concurrent
runs never share or delete each other's files); the others read it.
"""

import functools
import importlib
import os

__all__ = ["catalogue_files", "derived", "layout"]

# Set by conftest.pytest_configure in the controller, inherited by its workers.
CACHE_ENV = "AVABSORBER_TESTS_CACHE"


def layout(name):
    """The shipped layout ``name``."""
    return importlib.import_module(f"avabsorber.derive.layouts.{name}").LAYOUT


def _shared(key, compute):
    """``compute()``, or the result another process of this run already computed for ``key``."""
    import fcntl
    import pickle
    from pathlib import Path

    folder = os.environ.get(CACHE_ENV)
    if not folder:  # not run under this suite's conftest: nothing to share
        return compute()
    path = Path(folder) / f"{key}.pickle"
    with open(path.with_suffix(".lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if path.exists():
            value = pickle.loads(path.read_bytes())
            _after_dummies_of(value)
            return value
        value = compute()
        partial = path.with_suffix(".partial")
        partial.write_bytes(pickle.dumps(value))
        partial.replace(path)
        return value


def _after_dummies_of(value):
    """Let this process's new SymPy Dummies be numbered after the unpickled ones.

    A Dummy is equal to another of the same name and index; the indices of an
    unpickled model come from the process that derived it (its random base plus
    its count), so a Dummy made here later could otherwise be equal to one of
    its states.
    """
    import sympy as sp

    models = value if isinstance(value, tuple) else (value,)
    indices = [d.dummy_index for m in models if hasattr(m, "A") for d in _dummies(m)]
    if indices:
        sp.Dummy._count = max(sp.Dummy._count, max(indices) + 1 - sp.Dummy._base_dummy_index)


def _dummies(model):
    import sympy as sp

    found = set(model.states)
    for key in ("A", "B1", "B2", "C", "D", "Q", "N", "R"):
        found |= getattr(model, key).atoms(sp.Dummy)
    return [d for d in found if isinstance(d, sp.Dummy)]


@functools.lru_cache(maxsize=None)
def derived(name):
    """``derive_model`` of the shipped layout ``name`` (derived once per run)."""
    from avabsorber.derive.equations import derive_model

    return _shared(f"derived-{name}", lambda: derive_model(layout(name)))


@functools.lru_cache(maxsize=None)
def catalogue_files():
    """``render_catalogue()``, as a tuple: rendered once per run, whichever worker asks first."""
    return _shared("catalogue", _render_catalogue)


def _render_catalogue():
    """``render_catalogue()``, each shipped layout derived by :func:`derived`.

    The renderer derives the validated copy of each layout it is given; a copy
    equal to a shipped layout gets that layout's :func:`derived` model (the same
    function of the same value), any other layout is derived as usual.
    """
    from avabsorber.derive import codegen
    from avabsorber.derive.layouts import CATALOGUE
    from avabsorber.derive.regenerate import render_catalogue

    real = codegen.derive_model

    def shared(value):
        for name in CATALOGUE:
            if value == layout(name):
                return derived(name)
        return real(value)

    codegen.derive_model = shared
    try:
        return tuple(render_catalogue())
    finally:
        codegen.derive_model = real
