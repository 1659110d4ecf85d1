"""Every notebook runs from top to bottom in a live kernel and shows its figures; outputs are stripped in git.

The kernel runs with the inline backend a Jupyter user has
(``MPLBACKEND=module://matplotlib_inline.backend_inline``), so a library call
that switched matplotlib's backend (or kept figures from pyplot) would leave a
plotting cell without its ``image/png`` output.

The notebooks share one kernel, one after the other (a kernel start and the
imports cost about a second of CPU per notebook): before each, the kernel's
namespace is emptied (``%reset -f``, checked with ``%who_ls``), pyplot's figures
are closed, the backend is checked to be the inline one still, and the working
folder is a new empty one. What a notebook can still inherit is the modules an
earlier one imported; that every module imports on its own in a fresh
interpreter is checked by test_architecture and test_layering.
"""

from pathlib import Path

import nbformat
import pytest

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.ipynb"))
# A cell that shows a figure: pyplot's show() or an IPython image display.
PLOTTING = ("plt.show()", "display(Image(")
INLINE = "module://matplotlib_inline.backend_inline"


def test_the_notebooks_exist():
    assert [p.name for p in NOTEBOOKS] == [
        "01_derivation.ipynb", "02_reproduce_the_paper.ipynb", "03_change_the_layout.ipynb",
        "04_half_and_full_car.ipynb", "05_lqg_from_sensors.ipynb", "06_gradients_and_optimisation.ipynb",
        "07_limits_and_semi_active.ipynb", "08_explore.ipynb"]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_outputs_are_stripped(path):
    nb = nbformat.read(path, as_version=4)
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None, f"{path.name} has outputs"


@pytest.fixture(scope="module")
def kernel(tmp_path_factory):
    """One live kernel (nbclient) with the inline backend, for every notebook of this module."""
    from nbclient import NotebookClient

    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MPLBACKEND", INLINE)
        client = NotebookClient(nbformat.v4.new_notebook(), timeout=600, kernel_name="python3", shutdown_kernel="immediate",
                                resources={"metadata": {"path": str(tmp_path_factory.mktemp("kernel"))}})
        with client.setup_kernel():
            yield client


def _run(client, source):
    """Run ``source`` in the kernel outside any notebook; return the cell with its outputs."""
    cell = nbformat.v4.new_code_cell(source)
    client.nb = nbformat.v4.new_notebook(cells=[cell])
    client.execute_cell(cell, 0)
    return cell


def _text(cell):
    return "".join(o.get("text", "") + o.get("data", {}).get("text/plain", "") for o in cell.outputs)


def _clean_slate(client, folder):
    """Close pyplot's figures, move to ``folder`` and empty the namespace (checked)."""
    _run(client, (
        "import os as _os, sys as _sys\n"
        f"_os.chdir({str(folder)!r})\n"
        "if 'matplotlib.pyplot' in _sys.modules:\n"
        "    _sys.modules['matplotlib.pyplot'].close('all')\n"
        "del _os, _sys\n"
        "%reset -f\n"
    ))
    state = _text(_run(client, "import os\nprint(os.getcwd(), os.listdir())\ndel os\n%who_ls"))
    assert state.split() == [str(folder), "[]", "[]"], state


# One worker runs them all, in one kernel (pytest-xdist --dist loadgroup).
@pytest.mark.xdist_group("notebooks")
@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_executes_and_shows_its_figures(path, tmp_path, kernel):
    before = _text(_run(kernel, "import sys\nif 'matplotlib' in sys.modules:\n"
                                "    import matplotlib; print(matplotlib.get_backend())\ndel sys"))
    assert before.strip() in ("", INLINE), before  # an earlier notebook did not switch the backend
    _clean_slate(kernel, tmp_path)
    nb = nbformat.read(path, as_version=4)
    kernel.nb = nb
    for index, cell in enumerate(nb.cells):
        kernel.execute_cell(cell, index)  # raises CellExecutionError at the first error
    code = [c for c in nb.cells if c.cell_type == "code"]
    errors = [o for c in code for o in c.outputs if o.output_type == "error"]
    assert not errors
    for i, cell in enumerate(code):
        if any(marker in cell.source for marker in PLOTTING):
            images = [o for o in cell.outputs if "image/png" in o.get("data", {})]
            assert images, f"{path.name}: code cell {i} plots but shows no image"
