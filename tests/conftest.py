import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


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
