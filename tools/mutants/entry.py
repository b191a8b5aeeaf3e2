# Mutants of diagrams/_entry.py (the console script's import guard); own tests: tests/test_entry.py.
CATALOGUE = [
    M("_entry.py", "_EXIT_INTERRUPTED = 130", "_EXIT_INTERRUPTED = 1", "wrong exit status for Ctrl-C"),
    M("_entry.py", "        status = 128 + signum", "        status = 128", "signal number left out of the status"),
    M("_entry.py", "    guarded = [(signum, default) for signum, default in _GUARDED if signal.getsignal(signum) is default]", "    guarded = list(_GUARDED)", "an ignored signal is guarded (no longer ignored)"),
    M("_entry.py", "    except ImportError:\n        if not seen:\n            raise\n        _leave(seen)", "    except ImportError:\n        _leave(seen)", "every import error called an interrupt"),
    M("_entry.py", "    signum = seen[0] if seen else signal.SIGINT", "    signum = signal.SIGINT", "SIGTERM reported as Ctrl-C"),
    M("_entry.py", '        sys.stderr.write("redundant-arm: interrupted; nothing was written\\n")', '        sys.stderr.write("redundant-arm: interrupted; nothing was written\\n" * 2)', "two lines, not one"),
]
