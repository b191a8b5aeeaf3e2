"""The console script's entry point (diagrams._entry): a Ctrl-C while the command line is imported.

Timing a real SIGINT into a ~45 ms window is not reproducible, so the interrupt is made
deterministic: a meta-path finder raises it when ``diagrams.cli`` is imported, in a fresh
interpreter.  Expected: the command line's one line, status 130, no traceback.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

_FINDER = textwrap.dedent(
    """
    import os, signal, sys

    class Interrupt:
        def find_spec(self, name, path=None, target=None):
            if name == "diagrams.cli":
                if {how!r} == "sigint":
                    os.kill(os.getpid(), signal.SIGINT)  # delivered at the next bytecode: inside this import
                    for _ in range(10**6):
                        pass
                raise {exc}
            return None

    sys.meta_path.insert(0, Interrupt())
    from diagrams._entry import run
    run()
    """
)


def _run(how, exc):
    return subprocess.run([sys.executable, "-c", _FINDER.format(how=how, exc=exc)], capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize("how, exc", [("raise", "KeyboardInterrupt"), ("sigint", "RuntimeError('not reached')"), ("sigint", "ImportError('pydrake: initialization failed')")])
def test_a_ctrl_c_while_the_command_line_is_imported_gives_one_line_and_130(how, exc):
    p = _run(how, exc)
    assert p.returncode == 130, p.stderr
    assert p.stderr == "redundant-arm: interrupted; nothing was written\n"
    assert p.stdout == ""


def test_an_import_error_without_a_ctrl_c_is_not_called_an_interrupt():
    p = _run("raise", "ImportError('a broken install')")
    assert p.returncode == 1
    assert "ImportError: a broken install" in p.stderr and "Traceback" in p.stderr


def test_the_console_script_runs_the_entry_point():
    from importlib.metadata import entry_points

    (ep,) = [e for e in entry_points(group="console_scripts") if e.name == "redundant-arm"]
    assert ep.value == "diagrams._entry:run"
    p = subprocess.run([sys.executable, "-c", "from diagrams._entry import run; run()", "--help"], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0 and "usage: redundant-arm" in p.stdout, p.stderr
