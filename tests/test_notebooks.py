"""Every notebook in ``notebooks/``: committed with its outputs cleared, and executed without error.

The notebooks are executed with nbclient in a fresh ``python3`` kernel (this
interpreter: jupyter_client substitutes ``sys.executable`` for the kernelspec's
``python``), with ``REDUNDANT_ARM_NOTEBOOK_TEST=1`` in the environment.  Each
notebook reads that variable into its ``running_as_notebook`` flag and takes
its short path: smaller sweeps, simulations cut short, no Meshcat, no widgets.
A cell that raises fails the test with the cell's traceback; each notebook's
final cell asserts the numbers its text states.

The parametrisation is over ``notebooks/*.ipynb``, so a new notebook is covered
as soon as it is added.

To clear a notebook's outputs before committing::

    python tests/test_notebooks.py --clear notebooks/NAME.ipynb
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

NOTEBOOK_DIR = Path(__file__).resolve().parents[1] / "notebooks"
NOTEBOOKS = sorted(NOTEBOOK_DIR.glob("*.ipynb"))
#: The environment variable that puts a notebook on its short path.
SHORT_PATH_ENV = "REDUNDANT_ARM_NOTEBOOK_TEST"
#: Per-cell limit (s).  The short paths take seconds; this only stops a hang.
CELL_TIMEOUT_S = 120
#: Kernel start-up limit (s).
STARTUP_TIMEOUT_S = 120

_ids = [p.name for p in NOTEBOOKS]


def _clear_command(path: Path) -> str:
    return f"python tests/test_notebooks.py --clear notebooks/{path.name}"


def _read(path: Path):
    import nbformat

    return nbformat.read(path, as_version=4)


def test_there_are_notebooks():
    assert NOTEBOOKS, f"no notebooks found in {NOTEBOOK_DIR}"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=_ids)
def test_committed_with_outputs_cleared(path):
    nb = _read(path)
    dirty = [
        i
        for i, cell in enumerate(nb.cells)
        if cell.cell_type == "code" and (cell.get("outputs") or cell.get("execution_count") is not None)
    ]
    assert not dirty, (
        f"{path.name}: code cells {dirty} have outputs or an execution count; notebooks are committed with "
        f"outputs cleared. Clear them with `{_clear_command(path)}` (or, in Jupyter, "
        f"Edit > Clear Outputs of All Cells, then save)."
    )
    assert "widgets" not in nb.metadata, (
        f"{path.name}: the notebook metadata holds saved widget state; clear it with `{_clear_command(path)}`"
    )


@pytest.mark.parametrize("path", NOTEBOOKS, ids=_ids)
def test_final_cell_asserts(path):
    # Each notebook ends by asserting, in code, the numbers its text states.
    code = [cell.source for cell in _read(path).cells if cell.cell_type == "code" and cell.source.strip()]
    assert code, f"{path.name} has no code cells"
    assert "assert " in code[-1], f"{path.name}: the last code cell must assert the key numbers the text states"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=_ids)
def test_notebook_executes(path, monkeypatch, tmp_path):
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError, CellTimeoutError

    nb = _read(path)
    # The kernel inherits this process's environment.
    monkeypatch.setenv(SHORT_PATH_ENV, "1")
    monkeypatch.setenv("MPLBACKEND", "module://matplotlib_inline.backend_inline")
    # Keep IPython's and Jupyter's per-user state out of the home directory.
    monkeypatch.setenv("IPYTHONDIR", str(tmp_path / "ipython"))
    client = NotebookClient(
        nb,
        timeout=CELL_TIMEOUT_S,
        startup_timeout=STARTUP_TIMEOUT_S,
        kernel_name="python3",
        allow_errors=False,
        resources={"metadata": {"path": str(NOTEBOOK_DIR)}},  # run from notebooks/, like Jupyter
    )
    try:
        client.execute()
    except (CellExecutionError, CellTimeoutError) as exc:
        pytest.fail(f"{path.name} failed under {SHORT_PATH_ENV}=1:\n{exc}", pytrace=False)
    # Every code cell ran (nothing skipped by an early exit).
    unexecuted = [i for i, c in enumerate(nb.cells) if c.cell_type == "code" and c.source.strip() and c.execution_count is None]
    assert not unexecuted, f"{path.name}: cells {unexecuted} did not run"


# --------------------------------------------------------------------------- #
# python tests/test_notebooks.py --clear notebooks/NAME.ipynb [...]
# --------------------------------------------------------------------------- #
def clear_outputs(path: Path) -> None:
    """Clear every code cell's outputs and execution count, and saved widget state, in place."""
    import nbformat

    nb = _read(path)
    for cell in nb.cells:
        if cell.cell_type == "code":
            cell.outputs = []
            cell.execution_count = None
    nb.metadata.pop("widgets", None)
    nbformat.write(nb, path)


if __name__ == "__main__":
    args = sys.argv[1:]
    if not args or args[0] != "--clear" or len(args) < 2:
        sys.exit("usage: python tests/test_notebooks.py --clear NOTEBOOK.ipynb [...]")
    for name in args[1:]:
        clear_outputs(Path(name))
        print(f"cleared {name}")
