"""The ``redundant-arm`` console script's entry point.

It exists for the first milliseconds of a run: ``from diagrams.cli.main import
run`` imports the command line (its parser and the light modules it needs;
each command's heavy modules come later, inside :func:`diagrams.cli.main.main`),
and a Ctrl-C in that time used to end in Python's own KeyboardInterrupt
traceback, because the command line's handling (:func:`diagrams.cli.main.main`)
was not running yet.  Here a Ctrl-C during that import gives the command line's
one line and exit status 130.  A SIGINT that lands while a C extension
initialises can come out as an ImportError instead, so an ImportError after a
Ctrl-C counts as the interrupt too (as in ``diagrams.cli.main``'s
``_SigintSeen``).  What comes before this module runs, the interpreter's
start-up and the import of this module (the first ~30 ms here), is not covered.
"""

from __future__ import annotations

import signal
import sys

#: As diagrams.cli.arguments.EXIT_INTERRUPTED (not imported: importing diagrams.cli is what this guards).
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
        from diagrams.cli.main import run as cli_run  # here, not at the top: under the Ctrl-C guard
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
