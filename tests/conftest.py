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
