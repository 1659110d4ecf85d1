import contextlib
import io
import os
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

ROOT = Path(__file__).resolve().parents[1]


def pytest_configure(config):
    """One BLAS thread per test process: the suite runs on both cores as two pytest-xdist
    workers (pyproject's addopts), and the small matrices here gain nothing from BLAS threads.
    Set before numpy loads where possible (the environment), and limited again if it has.

    The controller (or the only process) also makes the run's folder for the results its
    workers share (tests/derive_cache.py); the workers inherit its path in the environment."""
    for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(name, "1")
    from threadpoolctl import threadpool_limits

    config._avabsorber_blas = threadpool_limits(limits=1)
    if not hasattr(config, "workerinput"):  # the controller (or the only process): the run's shared folder
        import tempfile

        from derive_cache import CACHE_ENV

        config._avabsorber_cache = tempfile.mkdtemp(prefix="avabsorber-tests-")
        os.environ[CACHE_ENV] = config._avabsorber_cache  # its workers inherit it


def pytest_unconfigure(config):
    """The controller removes the folder its workers shared (derive_cache): its own run's only."""
    folder = getattr(config, "_avabsorber_cache", None)
    if folder:
        import shutil

        shutil.rmtree(folder, ignore_errors=True)


# The suite's longest pieces, handed out first and longest first (CPU seconds measured on the
# 2-core machine, in a comment): pyproject runs pytest-xdist with --dist loadgroup and
# --no-loadscope-reorder, so work goes to the two workers in collection order, and with these at
# the front the short tests fill in at the end and neither worker waits long for the other. A
# group (xdist_group) is one piece, placed where its first test is. Only the order changes: a
# test not listed, or listed by a name that no longer exists, runs in its place as before.
FIRST = (
    "tests/test_codegen.py::test_generated_folder_is_up_to_date",  # the catalogue render, 6 s, shared
    "tests/test_packaging.py::",  # group "wheel": build, install, derive --check of the copy, 11 s
    "tests/test_notebooks.py::test_notebook_executes_and_shows_its_figures",  # group "notebooks", 10 s
    "tests/test_cli.py::",  # group "reproduction" (with test_reproduce*.py), 17 s: 9 s the nonlinear runs
    "tests/test_layout_fuzz.py::test_random_valid_layouts_derive_and_agree",  # 6 s
    "tests/test_design_sweep.py::test_sweep_on_a_local_dask_cluster",  # 3 s
    "tests/test_user_layout.py::test_readme_example_runs",  # 3 s
    "tests/test_codegen.py::test_every_template_field_is_escaped_or_refused",  # 2 s
    "tests/test_readme.py::test_the_ride_example_runs_and_prints_finite_numbers",  # 2 s
    "tests/test_simulate.py::test_long_simulations_agree_with_the_stationary_variances_of_every_shipped_model[series_inerter",
)


def pytest_collection_modifyitems(config, items):
    """The pieces of :data:`FIRST` first, in its order; every other test keeps its place (stable sort).

    Each worker collects, and they must agree: the order depends on the node ids only.
    """
    def rank(item):
        return next((i for i, prefix in enumerate(FIRST) if item.nodeid.startswith(prefix)), len(FIRST))

    items[:] = sorted(items, key=rank)


def pytest_collection_finish(session):
    """Move what the imports and the collection made out of the cyclic collector's reach (``gc.freeze``).

    Each test process holds SymPy, SciPy and every test module: the collector's full passes re-scanned
    all of it, 5.5 s of the two workers' CPU in a run, 3.3 s after the freeze.  It changes when the
    collector runs, not what any test computes.
    """
    import gc

    gc.collect()
    gc.freeze()


@pytest.fixture
def root() -> Path:
    return ROOT


def run_cli(*args, env=None, cwd=None):
    """Run the installed command line in a fresh interpreter."""
    import subprocess

    return subprocess.run(
        [sys.executable, "-m", "avabsorber", *map(str, args)],
        capture_output=True, text=True, env=env, cwd=cwd, timeout=300,
    )


def call_main(*args):
    """Run ``avabsorber.apps.cli.main`` in-process: (exit status, stdout, stderr)."""
    from avabsorber.apps.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main([str(a) for a in args])
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="session")
def reproduction_run(tmp_path_factory):
    """The suite's one reproduction: ``avabsorber reproduce --out DIR`` run in-process.

    Returns its exit status, stdout, stderr, the results folder and the
    :class:`Reproduction` the command computed (caught on its way to the report).
    """
    from avabsorber.apps.paper import reproduce as module

    computed = []
    real = module.reproduce

    def spy(*args, **kwargs):
        computed.append(real(*args, **kwargs))
        return computed[-1]

    out = tmp_path_factory.mktemp("reproduce") / "results"
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(module, "reproduce", spy)
        code, stdout, stderr = call_main("reproduce", "--out", out)
    assert code == 0 and len(computed) == 1, stderr[-3000:]
    return SimpleNamespace(code=code, stdout=stdout, stderr=stderr, out=out, result=computed[0])


@pytest.fixture(scope="session")
def reproduction(reproduction_run):
    """The :class:`~avabsorber.apps.paper.reproduce.Reproduction` of the stated parameters (shared)."""
    return reproduction_run.result
