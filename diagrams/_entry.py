"""The ``redundant-arm`` console script's entry point.

It exists for the first ~45 ms of a run: ``from diagrams.cli import run``
imports the command line (numpy among it), and a Ctrl-C in that time used to
end in Python's own KeyboardInterrupt traceback, because the command line's
handling (:func:`diagrams.cli.main`) was not running yet.  Here a Ctrl-C
during that import gives the command line's one line and exit status 130.  A
SIGINT that lands while a C extension initialises can come out as an
ImportError instead, so an ImportError after a Ctrl-C counts as the interrupt
too (as in :class:`diagrams.cli.main._SigintSeen`).  What comes before this module runs,
the interpreter's start-up and the import of this module (the first ~30 ms here), is not covered.
"""

from __future__ import annotations

import signal
import sys

#: As diagrams.cli.main.EXIT_INTERRUPTED (not imported: that import is what this guards).
_EXIT_INTERRUPTED = 130


def run() -> None:
    """Import :mod:`diagrams.cli` under a Ctrl-C guard, then run :func:`diagrams.cli.main.run`."""
    seen = []

    def interrupted(signum, frame):
        seen.append(signum)
        raise KeyboardInterrupt

    guard = signal.getsignal(signal.SIGINT) is signal.default_int_handler
    if guard:
        signal.signal(signal.SIGINT, interrupted)
    try:
        from diagrams.cli.main import run as cli_run
    except KeyboardInterrupt:
        _leave()
    except ImportError:
        if not seen:
            raise
        _leave()
    finally:
        if guard:
            signal.signal(signal.SIGINT, signal.default_int_handler)
    cli_run()


def _leave() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the status is decided: a second Ctrl-C changes nothing
    sys.stderr.write("redundant-arm: interrupted; nothing was written\n")
    sys.stderr.flush()
    raise SystemExit(_EXIT_INTERRUPTED)
