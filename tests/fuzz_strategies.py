"""The fuzz harness of ``tests/cli/test_fuzz.py``: an in-process CLI runner and hypothesis strategies.

:func:`run_cli` runs ``diagrams.cli.main.main(argv)`` in a scratch working
directory with stdout and stderr captured, Python's own warning display (as
the real program shows warnings, not pytest's recorder), a watchdog that
stops a run that hangs (wall time) or whose memory grows without bound, and a
snapshot of every file under the scratch root before and after, so that
"nothing written" is checked.  :func:`violations` states the property every
run must have (issue 24, "Beyond the cases"):

* exit 2 (bad input) or 3 (diverged): exactly one line on stderr, no
  traceback, and no file created, changed or removed;
* exit 0: no traceback and no raw Python warning on stderr;
* no other status, no exception escaping ``main``, no hang, no runaway memory.

The strategies draw argv for every subcommand from the parser itself
(:func:`diagrams.cli.parser.build_parser`), so a new option is fuzzed without
a change here, and scenario changes from the :class:`~diagrams.config.scenario.Scenario`
dataclasses' type hints, with valid values near the defaults, values of the
wrong type (lists for scalars, mappings for lists, strings for numbers),
extreme floats and odd strings.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import gc
import io
import json
import math
import os
import re
import signal
import threading
import time
import traceback
import typing
import warnings
from pathlib import Path

from hypothesis import strategies as st

#: A run that has used this much CPU time (s, this process's, every thread) is a hang.  The
#: work bounds that test_fuzz patches (FUZZ_MAX_STEPS) make every run that passes the
#: preflight seconds long; a run beyond this bound escaped the preflight.  CPU time, not
#: wall time, so that a loaded machine (a parallel test run) does not make a slow run a hang.
HANG_S = float(os.environ.get("FUZZ_HANG_S", "40"))
#: A run still going after this much wall time (s) is a hang even if it waits without CPU.
HANG_WALL_S = float(os.environ.get("FUZZ_HANG_WALL_S", "900"))
#: A run whose resident memory grows by more than this (bytes) is stopped as unbounded.
MEMORY_GROWTH_B = int(float(os.environ.get("FUZZ_MEMORY_GROWTH_GB", "1.5")) * 2**30)

# --------------------------------------------------------------------------- #
# Values
# --------------------------------------------------------------------------- #
#: Floats at the edges of IEEE-754, and the integers beyond any range.
EXTREME_NUMBERS = (
    math.nan, math.inf, -math.inf, -0.0, 0.0, 1e308, -1e308, 5e-324, -5e-324, 1.7976931348623157e308,
    2**63, -(2**63), 10**30, -(10**30), 10**400, 1e-300, -1, 0, 1,
)  # fmt: skip
#: The same as command-line words, and the float spellings ``float()`` takes or refuses.
EXTREME_WORDS = (
    "nan", "-nan", "NaN", "inf", "-inf", "Infinity", "-0.0", "0", "1e308", "-1e308", "1e309", "5e-324", "-5e-324",
    "1e-400", "9" * 400, "-" + "9" * 400, "0x10", "1_000", "\u0661", " 1 ", "1e", "", "+1", "1.", ".5", "-.5",
)  # fmt: skip
#: Odd strings: empty, long, unicode, NUL bytes, newlines, paths.
ODD_STRINGS = (
    "", " ", "x" * 5000, "a" * 300, "é∂😀", "a\x00b", "\x00", "line\nnext", "\t", ".", "..", "../..", "./", "~",
    "-", "--", "--help", "null", "true", "[1, 2", "{a: 1}", "'", '"', "%s%n", "\\", "C:\\x", "ø/" * 50, "x/" * 2000,
)  # fmt: skip
#: Values of the wrong kind for any field.
WRONG_TYPES = ([], [1, 2, 3], [[1.0]], {}, {"a": 1}, {"x": [1]}, "abc", "1.0", True, False, None, [None], [{}])


def odd_strings():
    """Odd strings, and short random text (unicode, control characters)."""
    return st.one_of(st.sampled_from(ODD_STRINGS), st.text(max_size=12))


def extreme_numbers():
    """Floats and integers at and beyond the edges, and any float hypothesis draws."""
    return st.one_of(st.sampled_from(EXTREME_NUMBERS), st.floats(allow_nan=True, allow_infinity=True), st.integers())


def wrong_types():
    """Values of the wrong kind, including nested ones."""
    return st.one_of(
        st.sampled_from(WRONG_TYPES),
        st.recursive(
            st.one_of(st.none(), st.booleans(), st.integers(-5, 5), st.floats(-10, 10), st.text(max_size=4)),
            lambda inner: st.one_of(st.lists(inner, max_size=4), st.dictionaries(st.text("abxyz_", max_size=5), inner, max_size=3)),
            max_leaves=8,
        ),
    )


def yaml_flow(value) -> str:
    """``value`` as one line of YAML flow text (what ``--set key=VALUE`` parses)."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if math.isnan(value):
            return ".nan"
        if math.isinf(value):
            return ".inf" if value > 0 else "-.inf"
        return repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return json.dumps(value)  # a double-quoted YAML scalar, escapes included
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(yaml_flow(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{json.dumps(str(k))}: {yaml_flow(v)}" for k, v in value.items()) + "}"
    raise TypeError(value)


def yaml_block(data: dict) -> str:
    """A mapping as YAML text, one ``key: flow`` line per top-level field."""
    return "".join(f"{json.dumps(str(k))}: {yaml_flow(v)}\n" for k, v in data.items())


# --------------------------------------------------------------------------- #
# The scenario schema, from its dataclasses
# --------------------------------------------------------------------------- #
#: The values the validation accepts for the string fields (others are refused).
ENUMS = {
    "gain_update.mode": ("periodic", "pitch_angle", "continuous"),
    "redundancy.scheme": ("orbit_angle", "pseudo_inverse", "planned_orbit", "damped_least_squares", "null_space"),
    "redundancy.objective": ("joint_centering", "elbow_height", "clearance", "stiffness"),
    "motor.model": ("none", "first_order", "dc"),
    "sensor.rate_source": ("tachometer", "encoder_difference"),
    "arm": ("positioning", "full"),
    "log_at": ("clock", "steps"),
    "simulator.integration_scheme": (
        "bogacki_shampine3", "explicit_euler", "implicit_euler", "radau1", "radau3", "runge_kutta2", "runge_kutta3",
        "runge_kutta5", "semi_explicit_euler", "velocity_implicit_euler",
    ),
}  # fmt: skip


def scenario_fields() -> list:
    """``[(dotted path, type, default), ...]`` of every scalar, list and nested field of ``Scenario``."""
    from diagrams.config.scenario import Scenario, simulator_fields
    from pydrake.systems.analysis import SimulatorConfig

    out = []

    def walk(cls, prefix, instance):
        if cls is SimulatorConfig:
            for name, tp in simulator_fields().items():
                out.append((prefix + name, tp, getattr(instance, name)))
            return
        hints = typing.get_type_hints(cls)
        for f in dataclasses.fields(cls):
            tp, default = hints[f.name], getattr(instance, f.name)
            path = prefix + f.name
            inner = _unoptional(tp)
            out.append((path, tp, default))
            if dataclasses.is_dataclass(inner) or inner is SimulatorConfig:
                walk(inner, path + ".", default if default is not None else inner())

    walk(Scenario, "", Scenario())
    return out


def _unoptional(tp):
    if typing.get_origin(tp) is typing.Union:
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1:
            return args[0]
    return tp


def valid_value(path, tp, default, depth=0):
    """A value of the field's own type, mostly near its default (so that some runs start)."""
    from pydrake.systems.analysis import SimulatorConfig

    inner = _unoptional(tp)
    origin = typing.get_origin(inner)
    if path in ENUMS:
        return st.sampled_from(ENUMS[path])
    if inner is bool:
        return st.booleans()
    if inner is int:
        near = [default] if isinstance(default, int) and not isinstance(default, bool) else [0]
        return st.one_of(st.sampled_from(near + [-1, 1, 0, 2, 3]), st.integers(-3, 100))
    if inner is float:
        d = float(default) if isinstance(default, (int, float)) and not isinstance(default, bool) else 1.0
        scale = st.floats(0.5, 2.0).map(lambda k: d * k if d else k - 0.5)
        return st.one_of(scale, st.sampled_from([0.0, 0.01, 0.1, 1.0, 10.0, -1.0]), st.floats(-100, 100))
    if inner is str:
        return st.sampled_from(["", "x", "none", "auto", "fig4"])
    if origin in (list, typing.List):
        (item,) = typing.get_args(inner)
        if dataclasses.is_dataclass(item):
            if depth > 1:
                return st.just([])
            return st.lists(dataclass_mapping(item, path + "[0].", depth + 1), max_size=3)
        if item is float:
            base = default if isinstance(default, list) and default else [0.0, 0.0, 0.0]
            return st.one_of(
                st.just(list(base)),
                st.lists(st.floats(-2, 2), min_size=len(base), max_size=len(base)),
                st.lists(st.floats(-2, 2), max_size=5),
            )
        if typing.get_origin(item) in (list, typing.List):  # joint_limits_rad
            return st.lists(st.lists(st.floats(-4, 4), min_size=2, max_size=2), min_size=0, max_size=8)
        return st.lists(st.integers(-3, 3), max_size=4)
    if dataclasses.is_dataclass(inner) or inner is SimulatorConfig:
        return dataclass_mapping(inner, path + ".", depth + 1)
    return st.none()


def dataclass_mapping(cls, prefix, depth=0):
    """A mapping of some of ``cls``'s fields, each a valid, wrong or extreme value."""
    from diagrams.config.scenario import simulator_fields
    from pydrake.systems.analysis import SimulatorConfig

    if cls is SimulatorConfig:
        items = [(n, tp, getattr(SimulatorConfig(), n)) for n, tp in simulator_fields().items()]
    else:
        hints = typing.get_type_hints(cls)
        inst = cls()
        items = [(f.name, hints[f.name], getattr(inst, f.name)) for f in dataclasses.fields(cls)]
    choices = st.sampled_from(items)

    @st.composite
    def build(draw):
        out = {}
        for _ in range(draw(st.integers(0, min(4, len(items))))):
            name, tp, default = draw(choices)
            out[name] = draw(field_value(prefix + name, tp, default, depth))
        return out

    return build()


def field_value(path, tp, default, depth=0):
    """A value for the field at ``path``: valid (half the time), extreme, odd or of the wrong kind."""
    return st.one_of(
        valid_value(path, tp, default, depth),
        valid_value(path, tp, default, depth),
        extreme_numbers(),
        odd_strings(),
        wrong_types(),
    )


# --------------------------------------------------------------------------- #
# Running the command line in this process
# --------------------------------------------------------------------------- #
class _Stopped(BaseException):
    """Raised in the main thread by the watchdog (a BaseException: ``main``'s handlers let it through)."""


@dataclasses.dataclass
class Outcome:
    """What one in-process run of the command line did."""

    argv: list
    status: object  #: the exit status, or None if an exception escaped main
    out: str
    err: str
    error: str = ""  #: the escaped exception's last traceback line
    tb: str = ""
    stopped: str = ""  #: "hang" or "memory" when the watchdog stopped it
    elapsed_s: float = 0.0
    cpu_s: float = 0.0
    written: tuple = ()  #: paths created, changed or removed under the scratch root
    after: frozenset = frozenset()  #: the paths under the scratch root after the run
    allowed: tuple = ()  #: the folders an exit-0 run may write in (:func:`allowed_folders`)

    def stderr_lines(self) -> list:
        """The non-empty lines of stderr, split at newlines only (as a terminal and ``wc -l`` count them:
        a NEL, U+0085, that an echoed argument holds is not a line break there)."""
        return [line for line in self.err.split("\n") if line.strip()]


def snapshot(root: Path) -> dict:
    """``{relative path: (size, mtime_ns)}`` of every file under ``root``, ``(-1, 0)`` of every folder."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for name in dirnames + filenames:
            p = os.path.join(dirpath, name)
            try:
                st_ = os.lstat(p)
            except OSError:
                continue
            # a folder by its existence only: making and removing a file in it changes its mtime, not its contents
            out[os.path.relpath(p, root)] = (st_.st_size, st_.st_mtime_ns) if name in filenames else (-1, 0)
    return out


def _rss_b() -> int:
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except OSError:  # pragma: no cover - not Linux
        return 0


def _show_warning(message, category, filename, lineno, file=None, line=None):
    import sys

    # as Python's own display does, to the stderr of the moment (the captured one here)
    (file or sys.stderr).write(warnings.formatwarning(message, category, filename, lineno, line))


def run_cli(argv, root: Path, cwd: Path) -> Outcome:
    """Run ``main(argv)`` in ``cwd``; see the module docstring.

    Parameters
    ----------
    argv : list of str
        The arguments after the program's name.
    root : Path
        The scratch root, snapshotted before and after (``cwd`` is inside it).
    cwd : Path
        The working directory of the run.

    Returns
    -------
    Outcome
    """
    from diagrams.cli.main import main

    before = snapshot(root)
    out, err = io.StringIO(), io.StringIO()
    outcome = Outcome(list(argv), None, "", "")
    done = threading.Event()
    main_id = threading.main_thread().ident
    base_rss = _rss_b()
    t0, cpu0 = time.monotonic(), time.process_time()

    def watch():
        while not done.wait(0.1):
            why = ""
            if time.process_time() - cpu0 > HANG_S or time.monotonic() - t0 > HANG_WALL_S:
                why = "hang"
            elif _rss_b() - base_rss > MEMORY_GROWTH_B:
                why = "memory"
            if why:
                outcome.stopped = outcome.stopped or why
                signal.pthread_kill(main_id, signal.SIGUSR1)
                done.wait(1.0)  # again, in case the first one was swallowed

    def stop(signum, frame):
        raise _Stopped(outcome.stopped)

    previous = signal.signal(signal.SIGUSR1, stop)
    old_cwd = os.getcwd()
    watcher = threading.Thread(target=watch, daemon=True)
    try:
        os.chdir(cwd)
        with warnings.catch_warnings():
            # the interpreter's own filters, not pytest's (-W error::DeprecationWarning, recording)
            warnings.resetwarnings()
            warnings.simplefilter("default")
            for cat in (DeprecationWarning, PendingDeprecationWarning, ImportWarning, ResourceWarning):
                warnings.simplefilter("ignore", cat)
            warnings.showwarning = _show_warning
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                watcher.start()
                try:
                    outcome.status = main(list(argv))
                except SystemExit as exc:
                    outcome.status = exc.code
                except _Stopped:
                    outcome.status = None
                    outcome.stopped = outcome.stopped or "hang"
                except BaseException as exc:  # noqa: BLE001 - anything escaping main is what is looked for
                    outcome.error = traceback.format_exception_only(type(exc), exc)[-1].strip()
                    outcome.tb = traceback.format_exc()
    finally:
        done.set()
        if watcher.is_alive():
            watcher.join()
        signal.signal(signal.SIGUSR1, previous)
        os.chdir(old_cwd)
        gc.collect()  # here, in the main thread: Drake's Meshcat may not be destroyed in another
        outcome.elapsed_s = time.monotonic() - t0
        outcome.cpu_s = time.process_time() - cpu0
    outcome.out, outcome.err = out.getvalue(), err.getvalue()
    after = snapshot(root)
    outcome.written = tuple(sorted(k for k in set(before) | set(after) if before.get(k) != after.get(k)))
    outcome.after = frozenset(after)
    outcome.allowed = allowed_folders(argv, root, cwd)
    return outcome


#: The names of temporary files and folders (``.NAME.tmp-*``, ``*.tmp``, ``*.partial``).
_TEMPORARY = re.compile(r"\.tmp\b|\.partial\b")


def _under(path, folder):
    return folder in ("", ".") or path == folder or path.startswith(folder.rstrip("/") + "/")


def allowed_folders(argv, root: Path, cwd: Path) -> tuple:
    """Where a run of ``argv`` may write, relative to ``root``: the working folder, and the
    parent folders of its ``--output`` and ``--html`` (an output is swapped in beside itself)."""
    out = [os.path.relpath(cwd, root)]
    for i, a in enumerate(argv):
        for flag in ("--output", "--html"):
            value = a[len(flag) + 1 :] if a.startswith(flag + "=") else (argv[i + 1] if a == flag and i + 1 < len(argv) else None)
            if value is not None:
                try:
                    parent = Path(os.path.normpath(cwd / value)).parent
                    rel = os.path.relpath(parent, root)
                except (ValueError, OSError):
                    continue
                if not rel.startswith(".."):
                    out.append(rel)
    return tuple(out)


#: numpy's reprs in a message meant for a user (``np.float64(nan)``, ``array([...])``).
_RAW_REPR = re.compile(r"\bnp\.\w+\(|\barray\(\[")
_RAW_WARNING = re.compile(r"^\S.*:\d+: \w*Warning: ", re.M)


def violations(o: Outcome) -> list:
    """The ways ``o`` breaks the property of the module docstring (empty: it holds)."""
    bad = []
    lines = o.stderr_lines()
    if o.stopped:
        bad.append(f"{o.stopped}: stopped after {o.cpu_s:.0f} s of CPU ({o.elapsed_s:.0f} s)")
        return bad
    if o.error:
        bad.append(f"traceback: {o.error}")
        return bad
    if "Traceback (most recent call last)" in o.err:
        bad.append("a traceback on stderr")
    if o.status in (2, 3):
        if len(lines) != 1:
            bad.append(f"exit {o.status} with {len(lines)} stderr lines, not one")
        if o.written:
            bad.append(f"exit {o.status} but wrote {list(o.written)[:5]}")
        if lines and not lines[-1].startswith("redundant-arm"):
            bad.append(f"exit {o.status} with a last line that does not name the program")
        if lines and _RAW_REPR.search(lines[-1]):
            bad.append(f"exit {o.status} with a numpy repr in its message")
    elif o.status == 1 and o.argv[:1] == ["sweep"]:  # documented: a sweep in which nothing valid ran
        if len(lines) != 1 or "nothing valid ran" not in lines[-1]:
            bad.append(f"sweep exit 1 without the one 'nothing valid ran' line ({len(lines)} stderr lines)")
    elif o.status == 0:
        if _RAW_WARNING.search(o.err):
            bad.append("a raw Python warning on stderr")
        outside = [p for p in o.written if not any(_under(p, a) for a in o.allowed)]
        if outside:
            bad.append(f"exit 0 but wrote outside the working folder and the outputs' folders: {outside[:3]}")
    else:
        bad.append(f"exit status {o.status!r}")
    left = [p for p in o.written if _TEMPORARY.search(os.path.basename(p)) and p in o.after]
    if left:
        bad.append(f"left temporary files: {left[:3]}")
    return bad


def describe(o: Outcome) -> str:
    """A failure report: the argv, the status, stderr's last lines and the violations."""
    tail = "\n".join(o.err.splitlines()[-4:])
    return (
        f"argv={o.argv!r}\nstatus={o.status!r} elapsed={o.elapsed_s:.1f}s\nviolations={violations(o)}\n"
        f"stderr tail:\n{tail}\n{o.tb[-3000:]}"
    )


# --------------------------------------------------------------------------- #
# Every subcommand's options, from the parser
# --------------------------------------------------------------------------- #
@dataclasses.dataclass
class Option:
    """One option (or positional) of a subcommand, as the parser declares it."""

    flags: tuple  #: () for a positional
    dest: str
    nargs: object
    choices: object
    kind: str  #: "flag", "float", "int", "sign", "str", "choice"
    required: bool


def subcommand_options() -> dict:
    """``{subcommand: [Option, ...]}`` from :func:`diagrams.cli.parser.build_parser`."""
    from diagrams.cli.parser import build_parser

    parser = build_parser()
    (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    out = {}
    for name, p in sub.choices.items():
        opts = []
        for a in p._actions:
            if isinstance(a, argparse._HelpAction):
                continue
            if isinstance(a, (argparse._StoreTrueAction, argparse._StoreConstAction, argparse._StoreFalseAction)):
                kind = "flag"
            elif a.choices:
                kind = "choice"
            elif a.type is None or a.type is str:
                kind = "str"
            elif a.type is int or getattr(a.type, "__name__", "") == "positive_int":
                kind = "int"
            elif getattr(a.type, "__name__", "") == "sign":
                kind = "sign"
            else:
                kind = "float"
            opts.append(Option(tuple(a.option_strings), a.dest, a.nargs, a.choices, kind, bool(a.required or not a.option_strings)))
        out[name] = opts
    return out
