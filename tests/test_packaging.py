"""The wheel holds one top-level package, and the installed copy works."""

import os
import subprocess
import sys
import zipfile

import pytest

from conftest import ROOT

# Both tests on one worker: they share the wheel, built once (pytest-xdist --dist loadgroup).
pytestmark = pytest.mark.xdist_group("wheel")


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    """The wheel, built by the backend of pyproject's [build-system], which the test extra installs
    (no isolated build environment: pip would install the same backend into one on every run)."""
    out = tmp_path_factory.mktemp("wheel")
    res = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(out), str(ROOT)],
        capture_output=True, text=True, timeout=600,
    )
    assert res.returncode == 0, res.stderr[-3000:]
    (path,) = out.glob("avabsorber-*.whl")
    return path


def test_the_test_extra_installs_the_build_backend():
    """What the wheel fixture builds with is what [build-system] asks for (a changed requirement there
    must change the test extra too)."""
    import tomllib

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert set(project["build-system"]["requires"]) <= set(project["project"]["optional-dependencies"]["test"])


def test_wheel_has_only_the_namespaced_packages(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    top = {n.split("/")[0] for n in names if not n.split("/")[0].endswith(".dist-info")}
    assert top == {"avabsorber"}
    for needed in (
        "avabsorber/generated/absorber.py",
        "avabsorber/derive/templates/model.py.j2",
        "avabsorber/derive/layouts/absorber.py",
        "avabsorber/derive/equations.py",
    ):
        assert needed in names


def test_installed_wheel_imports_and_checks_without_hash_randomisation(wheel, tmp_path):
    """The installed copy imports from where it was installed, and its ``avabsorber derive --check``
    passes in a process without hash randomisation (PYTHONHASHSEED=0).

    That check renders the whole catalogue afresh from the installed derive, layouts and templates,
    with set and dict orders other than those of the test processes (randomised), and compares it
    with the installed generated files, which are the committed ones byte for byte. With
    test_codegen's byte comparison of the session's (randomised) render with the committed files,
    this is the test that the generated output does not depend on the hash seed.
    """
    from avabsorber.derive.regenerate import GENERATED_DIR

    target = tmp_path / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(target), str(wheel)],
        check=True, capture_output=True, timeout=600,
    )
    installed = target / "avabsorber" / "generated"
    committed = {p.name: p.read_bytes() for p in GENERATED_DIR.glob("*.py")}
    assert {p.name: p.read_bytes() for p in installed.glob("*.py")} == committed
    assert sys.flags.hash_randomization  # so the test processes' orders differ from the check's
    env = dict(os.environ, PYTHONPATH=str(target), PYTHONHASHSEED="0")
    code = (
        "import sys, avabsorber, avabsorber.generated.absorber as m\n"
        "assert m.__file__.startswith(%r), m.__file__\n"
        "assert not sys.flags.hash_randomization\n"
        "from avabsorber.apps.cli import main\n"
        "raise SystemExit(main(['derive', '--check']))\n" % str(target)
    )
    res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, cwd=tmp_path)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    assert "up to date" in res.stdout and str(installed) in res.stdout
