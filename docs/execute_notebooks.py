"""Run the notebooks of ``notebooks/`` and store each, with its outputs, in ``docs/notebooks/``.

The notebooks are kept in git without outputs; the documentation shows them with
the outputs this script stored, not re-executed at every build.  ``docs/conf.py``
refuses to build when a stored copy's cells differ from its notebook's (or one is
missing), naming this command:

    .venv/bin/python docs/execute_notebooks.py            # every notebook
    .venv/bin/python docs/execute_notebooks.py 04 06      # the ones whose names start so

Each notebook runs in a fresh kernel in an empty temporary folder (as a user
would run it), with the inline backend, so that its figures are stored as PNG.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

import nbformat

ROOT = Path(__file__).resolve().parents[1]
SOURCE = ROOT / "notebooks"
STORED = Path(__file__).resolve().parent / "notebooks"


def execute(path: Path) -> Path:
    """Execute ``path`` in a fresh kernel and write it with its outputs to ``STORED``; return the copy's path."""
    from nbclient import NotebookClient

    nb = nbformat.read(path, as_version=4)
    with tempfile.TemporaryDirectory() as folder:
        os.environ["MPLBACKEND"] = "module://matplotlib_inline.backend_inline"
        NotebookClient(nb, timeout=900, kernel_name="python3", resources={"metadata": {"path": folder}}).execute()
    STORED.mkdir(exist_ok=True)
    out = STORED / path.name
    nbformat.write(nb, out)
    return out


def main(argv: list) -> int:
    paths = sorted(SOURCE.glob("*.ipynb"))
    if argv:
        paths = [p for p in paths if any(p.name.startswith(a) for a in argv)]
        if not paths:
            print(f"execute_notebooks: no notebook in {SOURCE} starts with {' or '.join(argv)}", file=sys.stderr)
            return 2
    for p in paths:
        t = time.perf_counter()
        out = execute(p)
        print(f"{p.name}: {time.perf_counter() - t:.1f} s -> {out.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
