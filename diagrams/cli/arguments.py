"""What the ``redundant-arm`` subcommands share: argument types, errors, exit statuses.

The parser (:mod:`diagrams.cli.parser`) and every command module
(``diagrams.cli.*_command``) use these.  This module imports only the
standard library, so that the whole parser can be built before pydrake,
numpy or matplotlib is imported (``simulate`` starts its plot worker even
before that, :mod:`diagrams.plots.plot_worker`).

Exit statuses
-------------
:data:`EXIT_OK` (0)
    success (also when stdout is a closed pipe, as in ``... | head``)
:data:`EXIT_BAD_INPUT` (2)
    bad input, refused before any work: one line on stderr naming the value
    and the allowed range, no traceback, no file written
:data:`EXIT_DIVERGED` (3)
    the simulation diverged: one line saying when, with a hint; no file written
:data:`EXIT_INTERRUPTED` (130)
    interrupted (SIGINT, Ctrl-C): one line; no partial file
:data:`EXIT_TERMINATED` (143)
    ``sweep`` stopped by SIGTERM (its finished runs are kept)
"""

from __future__ import annotations

import argparse
import math
import re

__all__ = [
    "EXIT_BAD_INPUT",
    "EXIT_DIVERGED",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "EXIT_TERMINATED",
    "ArgumentParser",
    "CliError",
    "UsageError",
    "finite",
    "one_line",
    "positive_int",
    "sign",
    "wrap_angle",
    "wrap_intervals",
]

#: Success.
EXIT_OK = 0
#: Bad input, refused before any work (one line on stderr).
EXIT_BAD_INPUT = 2
#: The simulation diverged (one line with a hint).
EXIT_DIVERGED = 3
#: Interrupted by SIGINT (Ctrl-C), 128 + 2.
EXIT_INTERRUPTED = 130
#: Stopped by SIGTERM (``sweep``), 128 + 15.
EXIT_TERMINATED = 143


class CliError(Exception):
    """A bad argument: reported in one line, exit status :data:`EXIT_BAD_INPUT`."""


class UsageError(Exception):
    """argparse's own complaint (unknown option, missing value, bad type, ...).

    :class:`ArgumentParser` raises it instead of printing its usage and
    exiting; its text is the one line to print, ``"PROG: error: MESSAGE"``.
    """


class ArgumentParser(argparse.ArgumentParser):
    """argparse with one-line errors and every float spelling accepted as a value.

    Stock argparse takes ``-1e-3`` for an option (only ``-1`` and ``-.5`` look
    like negative numbers to it) and prints its usage before an error; here any
    negative number (``-1e-3``, ``-inf``, ``-nan`` too) is a value, and an error
    raises :class:`UsageError` with one line.  Subparsers made by
    ``add_subparsers().add_parser`` are of this class too.

    Parameters
    ----------
    *args, **kwargs
        As ``argparse.ArgumentParser``.
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-(inf|infinity|nan)$", re.I)

    def error(self, message):
        """Raise :class:`UsageError` (``"PROG: error: MESSAGE"``) instead of exiting.

        Parameters
        ----------
        message : str
            argparse's complaint, raised as one line instead of printed with the usage.
        """
        raise UsageError(f"{self.prog}: error: {message}")


def finite(name, lo=None, hi=None, unit="", lo_open=False):
    """An argparse type: a finite float, optionally within [lo, hi] (or (lo, hi] with ``lo_open``).

    Parameters
    ----------
    name : str
        What the value is, as the error messages name it (``"--wait"``,
        ``"tip coordinate"``).
    lo, hi : float, optional
        The closed range allowed; give both or neither.
    unit : str, optional
        Unit named after the range in the error message (``"s"``).
    lo_open : bool, optional
        Refuse ``lo`` itself: the range is (lo, hi], and the message says so.

    Returns
    -------
    callable
        ``parse(text) -> float``, raising ``argparse.ArgumentTypeError`` with
        one line that names ``name``, the text given and, out of range, the
        range: ``"--wait must be in [0, 86400] s, got '-1'"``.
    """
    unit = f" {unit}" if unit else ""

    def parse(text):
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{name} must be finite, got {text!r}")
        if (lo is not None and (value <= lo if lo_open else value < lo)) or (hi is not None and value > hi):
            raise argparse.ArgumentTypeError(f"{name} must be in {'(' if lo_open else '['}{lo:g}, {hi:g}]{unit}, got {text!r}")
        return value

    return parse


def sign(text):
    """An argparse type: a branch sign, ``+1``, ``1`` or ``-1``.

    Parameters
    ----------
    text : str

    Returns
    -------
    int
        +1 or -1.

    Raises
    ------
    argparse.ArgumentTypeError
        For any other text, ``"must be +1 or -1, got '0'"``.
    """
    if text not in ("+1", "1", "-1"):
        raise argparse.ArgumentTypeError(f"must be +1 or -1, got {text!r}")
    return int(text)


def positive_int(text):
    """An argparse type: an integer >= 1 (``sweep --workers``).

    Parameters
    ----------
    text : str

    Returns
    -------
    int

    Raises
    ------
    argparse.ArgumentTypeError
        For a non-integer or a value below 1, ``"must be an integer >= 1, got '0'"``.
    """
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text!r}")
    return value


def wrap_angle(angle: float) -> float:
    """An angle wrapped to (−π, π].

    Parameters
    ----------
    angle : float
        Radians.

    Returns
    -------
    float
        ``angle`` plus a whole number of turns, in (−π, π]: −π becomes π.
    """
    a = math.remainder(float(angle), 2.0 * math.pi)
    return math.pi if a == -math.pi else a


def wrap_intervals(intervals) -> list:
    """Feasible orbit-angle intervals re-expressed inside (−π, π].

    Parameters
    ----------
    intervals : iterable of (float, float)
        Closed intervals ``(lo, hi)`` of orbit angle (rad), ``lo <= hi``, in
        any turn (as ``OrbitLimits.intervals()`` gives them).

    Returns
    -------
    list of [float, float]
        Sorted; each end wrapped by :func:`wrap_angle`, an interval that then
        crosses ±π split in two there, and ``[[-π, π]]`` alone if any interval
        spans a whole turn.
    """
    out = []
    for lo, hi in intervals:
        if hi - lo >= 2.0 * math.pi - 1e-15:
            return [[-math.pi, math.pi]]
        a, b = wrap_angle(lo), wrap_angle(hi)
        if a <= b:
            out.append([a, b])
        else:  # crosses ±π
            out.extend([[a, math.pi], [-math.pi, b]])
    return sorted(out)


def one_line(exc) -> str:
    """An exception's message as one line, for ``PROG: error: ...``.

    Parameters
    ----------
    exc : BaseException or str

    Returns
    -------
    str
        Its text with every run of whitespace (newlines too) made one space;
        the exception's class name if that is empty.
    """
    text = " ".join(str(exc).split())
    return text or type(exc).__name__
