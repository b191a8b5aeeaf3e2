"""Sweep subcommands of ``redundant-arm``: ``sweep`` and ``sweep-plot``.

:func:`register` adds them to the main parser's subparsers::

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

from diagrams.cli.arguments import positive_int

__all__ = ["cmd_sweep", "cmd_sweep_plot", "register"]


class _Terminated(KeyboardInterrupt):
    """SIGTERM, handled like Ctrl-C."""


def _on_sigterm(signum, frame):
    raise _Terminated()


def cmd_sweep(args) -> int:
    from diagrams.studies.sweeps import load_spec, run_sweep

    if args.scheduler and args.workers is not None:
        raise ValueError("give --workers (embedded LocalCluster) or --scheduler (an existing cluster), not both")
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
        from diagrams.studies.sweeps import RESULTS_FILE, load_results

        try:
            n = load_results(args.output).num_rows
        except ValueError:
            n = 0
        what = "terminated" if isinstance(exc, _Terminated) else "interrupted"
        print(
            f"redundant-arm sweep: {what}; {Path(args.output) / RESULTS_FILE} holds the {n} finished run(s); "
            "continue with --resume",
            file=sys.stderr,
        )
        return 143 if isinstance(exc, _Terminated) else 130
    finally:
        signal.signal(signal.SIGTERM, previous)
    counts = ", ".join(f"{report.counts.get(k, 0)} {k}" for k in ("ok", "failed", "invalid"))
    print(
        f"sweep: {report.samples} sample(s), {report.unique} distinct run(s): ran {report.ran}, "
        f"skipped {report.skipped} already done; table {counts}; {report.wall_time_s:.1f} s"
    )
    print(f"wrote {report.output / 'results.parquet'}")
    if report.kept_other_versions:
        from diagrams.studies.sweeps import software_versions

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

    matplotlib.use("Agg")
    from diagrams.plots.sweep_plots import save_sweep_plots

    for path in save_sweep_plots(out, value=value, heatmap=heatmap, scatter=scatter, color=color):
        print(f"wrote {path}")


def cmd_sweep_plot(args) -> int:
    _plot(Path(args.dir), args.value, args.heatmap, args.scatter, args.color)
    return 0


def register(subparsers) -> None:
    """Add the ``sweep`` and ``sweep-plot`` subcommands.

    Parameters
    ----------
    subparsers
        The object returned by ``ArgumentParser.add_subparsers``.
    """
    sw = subparsers.add_parser("sweep", help="run many scenarios from a sweep spec on Dask; write DIR/results.parquet")
    sw.add_argument("spec", help="sweep spec YAML (see the README's section on sweeps)")
    sw.add_argument("--output", required=True, help="output directory (results.parquet, parts/, spec.yaml)")
    sw.add_argument("--workers", type=positive_int, help="worker processes of the embedded LocalCluster (default 2; at most 2 per core)")
    sw.add_argument("--scheduler", metavar="ADDRESS", help="use an existing Dask scheduler, e.g. tcp://HOST:8786")
    sw.add_argument("--resume", action="store_true", help="continue the sweep in --output, skipping runs already done")
    sw.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a base-scenario field; repeatable")
    sw.add_argument("--quiet", action="store_true", help="no progress bar")
    sw.add_argument("--plot", action="store_true", help="also write the sweep-plot figures at the end")
    sw.set_defaults(func=cmd_sweep)

    sp = subparsers.add_parser("sweep-plot", help="plots of a finished sweep: a heatmap over two fields and a scatter")
    sp.add_argument("dir", help="a sweep's output directory")
    sp.add_argument("--value", help="summary quantity to plot (default max_tip_error_m)")
    sp.add_argument("--heatmap", nargs=2, metavar=("X", "Y"), help="input columns of the heatmap (default: the first two varying)")
    sp.add_argument("--scatter", metavar="X", help="input column of the scatter (default: the first varying)")
    sp.add_argument("--color", metavar="C", help="colour the scatter by this column")
    sp.set_defaults(func=cmd_sweep_plot)
