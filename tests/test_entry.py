"""The console script's entry point (diagrams._entry): a Ctrl-C while the command line is imported.

Timing a real SIGINT into a ~45 ms window is not reproducible, so the interrupt is made
deterministic: a meta-path finder raises it when ``diagrams.cli`` is imported, in a fresh
interpreter.  Expected: the command line's one line, status 130 (128 + signum for SIGTERM and
SIGHUP), no traceback.

Each child starts with the default action for SIGINT, SIGTERM and SIGHUP (``preexec_fn``): a
test run started as a background job (``( pytest & )``) inherits an ignored SIGINT, which the
program is right to keep ignored, and the signal these tests send would never arrive.
"""

from __future__ import annotations

import signal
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
                if {how!r}.startswith("sig"):
                    os.kill(os.getpid(), getattr(signal, {how!r}.upper()))  # delivered at the next bytecode: inside this import
                    for _ in range(10**6):
                        pass
                raise {exc}
            return None

    sys.meta_path.insert(0, Interrupt())
    from diagrams._entry import run
    run()
    """
)


def _default_signals():
    """In the child, before exec: the default action for the signals the tests send."""
    for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(s, signal.SIG_DFL)


def _run(how, exc, ignore=None):
    def preexec():
        _default_signals()
        if ignore is not None:
            signal.signal(ignore, signal.SIG_IGN)

    return subprocess.run(
        [sys.executable, "-c", _FINDER.format(how=how, exc=exc)], capture_output=True, text=True, timeout=60, preexec_fn=preexec
    )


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


@pytest.mark.parametrize("how, status, name", [("sigterm", 143, "SIGTERM"), ("sighup", 129, "SIGHUP")])
def test_sigterm_and_sighup_while_the_command_line_is_imported_are_handled_as_ctrl_c(how, status, name):
    p = _run(how, "RuntimeError('not reached')")
    assert p.returncode == status, p.stderr
    assert p.stderr == f"redundant-arm: terminated ({name}); nothing was written\n"
    assert p.stdout == ""


def test_an_ignored_signal_stays_ignored_while_the_command_line_is_imported():
    """SIGHUP ignored (nohup): the import goes on, and the finder's own error is what ends it."""
    p = _run("sighup", "RuntimeError('the import went on')", ignore=signal.SIGHUP)
    assert p.returncode == 1 and "RuntimeError: the import went on" in p.stderr, p.stderr
    p = _run("sigint", "RuntimeError('the import went on')", ignore=signal.SIGINT)
    assert p.returncode == 1 and "RuntimeError: the import went on" in p.stderr, p.stderr
