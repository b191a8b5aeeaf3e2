"""Sweep subcommands of ``redundant-arm``: ``sweep`` and ``sweep-plot``.

Their options are in :mod:`diagrams.cli.parser`::

    redundant-arm sweep SPEC.yaml --output DIR [--workers N | --scheduler tcp://HOST:8786]
                        [--resume] [--set KEY=VALUE ...] [--quiet] [--plot]
    redundant-arm sweep-plot DIR [--value NAME] [--heatmap X Y] [--scatter X] [--color C]

``sweep`` runs the spec (see :mod:`diagrams.studies.sweeps` and the README's "Sweeps: thousands of runs on Dask") and
writes ``DIR/results.parquet``.  Ctrl-C (SIGINT) or SIGTERM stops it, leaves
the table of every finished run, prints one line and exits with 130 (143 for
SIGTERM); ``--resume`` continues it.  A bad spec, a locked or non-empty
``DIR``, a ``DIR`` that is a file or cannot be made, more ``--workers`` than
the local cluster takes (2 per core) or an unreachable scheduler is a
one-line error with exit status 2.
"""

from __future__ import annotations

import signal
import sys
from pathlib import Path

from diagrams.cli.arguments import EXIT_INTERRUPTED, EXIT_TERMINATED, Terminated, exit_status
from diagrams.outputs.output_dir import check_output_path
from diagrams.plots.sweep_plots import save_sweep_plots
from diagrams.studies.sweeps import RESULTS_FILE, load_results, load_spec, run_sweep, software_versions

__all__ = ["cmd_sweep", "cmd_sweep_plot", "run"]


def run(args) -> int:
    """Run ``sweep`` or ``sweep-plot``, whichever ``args.command`` names.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (:func:`diagrams.cli.parser.build_parser`).

    Returns
    -------
    int
        The exit status: 0, or 130 (SIGINT) / 143 (SIGTERM) for a stopped sweep.
    """
    return {"sweep": cmd_sweep, "sweep-plot": cmd_sweep_plot}[args.command](args)


class _Terminated(KeyboardInterrupt):
    """SIGTERM, handled like Ctrl-C."""


def _on_sigterm(signum, frame):
    raise _Terminated()


def cmd_sweep(args) -> int:
    """Run the sweep spec into ``--output`` and print what it did.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (:func:`diagrams.cli.parser.build_parser`).

    Returns
    -------
    int
        The exit status (:mod:`diagrams.cli.arguments`).
    """
    if args.scheduler and args.workers is not None:
        raise ValueError("give --workers (embedded LocalCluster) or --scheduler (an existing cluster), not both")
    check_output_path(args.output, "--output", reserve=64, whole=False)  # "", the root, a name too long: before any work
    spec = load_spec(args.spec)
    spec.set = list(spec.set) + list(args.set)
    previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        report = run_sweep(
            spec,
            args.output,
            workers=args.workers or 2,
            scheduler=args.scheduler,
            resume=args.resume,
            quiet=args.quiet,
        )
    except KeyboardInterrupt as exc:
        try:
            n = load_results(args.output).num_rows
        except ValueError:
            n = 0
        what = "terminated" if isinstance(exc, _Terminated) else exc.what if isinstance(exc, Terminated) else "interrupted"  # SIGHUP: main's handler
        print(
            f"redundant-arm sweep: {what}; {Path(args.output) / RESULTS_FILE} holds the {n} finished run(s); "
            "continue with --resume",
            file=sys.stderr,
        )
        return EXIT_TERMINATED if isinstance(exc, _Terminated) else exit_status(exc)
    finally:
        signal.signal(signal.SIGTERM, previous)
    counts = ", ".join(f"{report.counts.get(k, 0)} {k}" for k in ("ok", "failed", "invalid"))
    print(
        f"sweep: {report.samples} sample(s), {report.unique} distinct run(s): ran {report.ran}, "
        f"skipped {report.skipped} already done; table {counts}; {report.wall_time_s:.1f} s"
    )
    print(f"wrote {report.output / 'results.parquet'}")
    if report.kept_other_versions:
        made = "; ".join(f"{n} by {v}" for v, n in report.kept_other_versions.items())
        print(
            f"redundant-arm sweep: note: {sum(report.kept_other_versions.values())} row(s) kept from before were made by other "
            f"software ({made}), not by {software_versions()}; their 'versions' column says so; sweep into a new --output to rerun them",
            file=sys.stderr,
        )
    if args.plot:
        _plot(report.output, None, None, None, None)
    return 0


def _plot(out, value, heatmap, scatter, color) -> None:
    import matplotlib

    matplotlib.use("Agg")  # before save_sweep_plots imports pyplot; files only
    for path in save_sweep_plots(out, value=value, heatmap=heatmap, scatter=scatter, color=color):
        print(f"wrote {path}")


def cmd_sweep_plot(args) -> int:
    """Write the figures of a finished sweep in ``args.dir``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (:func:`diagrams.cli.parser.build_parser`).

    Returns
    -------
    int
        The exit status (:mod:`diagrams.cli.arguments`).
    """
    _plot(Path(args.dir), args.value, args.heatmap, args.scatter, args.color)
    return 0
