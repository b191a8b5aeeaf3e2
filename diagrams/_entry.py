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
``_SigintSeen``).  SIGTERM and SIGHUP in that time are handled the same way,
with exit status 128 + the signal's number; a signal that is ignored (SIGINT
in a background job, SIGHUP under ``nohup``) stays ignored.  What comes before this module runs, the interpreter's
start-up and the import of this module (the first ~30 ms here), is not covered.
"""

from __future__ import annotations

import signal
import sys

#: As diagrams.cli.arguments.EXIT_INTERRUPTED (not imported: importing diagrams.cli is what this guards).
_EXIT_INTERRUPTED = 130
#: The signals guarded, each with the handler that means "not set by anyone" (SIGHUP where the platform has it).
_GUARDED = tuple(
    (getattr(signal, name), signal.default_int_handler if name == "SIGINT" else signal.SIG_DFL)
    for name in ("SIGINT", "SIGTERM", "SIGHUP")
    if hasattr(signal, name)
)


def run() -> None:
    """Import :mod:`diagrams.cli` under a Ctrl-C (and SIGTERM, SIGHUP) guard, then run :func:`diagrams.cli.main.run`."""
    seen = []

    def interrupted(signum, frame):
        seen.append(signum)
        raise KeyboardInterrupt

    guarded = [(signum, default) for signum, default in _GUARDED if signal.getsignal(signum) is default]
    for signum, _ in guarded:
        signal.signal(signum, interrupted)
    try:
        from diagrams.cli.main import run as cli_run  # here, not at the top: under the Ctrl-C guard
    except KeyboardInterrupt:
        _leave(seen)
    except ImportError:
        if not seen:
            raise
        _leave(seen)
    finally:
        for signum, default in guarded:
            signal.signal(signum, default)
    cli_run()


def _leave(seen) -> None:
    for signum, _ in _GUARDED:
        signal.signal(signum, signal.SIG_IGN)  # the status is decided: a second signal changes nothing
    signum = seen[0] if seen else signal.SIGINT
    if signum == signal.SIGINT:
        sys.stderr.write("redundant-arm: interrupted; nothing was written\n")
        status = _EXIT_INTERRUPTED
    else:
        sys.stderr.write(f"redundant-arm: terminated ({signal.Signals(signum).name}); nothing was written\n")
        status = 128 + signum
    sys.stderr.flush()
    raise SystemExit(status)
