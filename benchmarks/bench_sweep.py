"""Benchmark: sweeps on Dask (``diagrams.studies.sweeps``) against runs in a serial loop.

Three measurements, each with a baseline timed in the same run:

1. **Per-run cost inside a sweep, after the first run.**  A 1-worker
   ``LocalCluster`` runs ``--per-run`` Fig. 4-class runs (``random_goals``:
   Fig. 4's controller, T = 10 s, 20 s simulated, random start and goal with
   complete orbit capability).  Reported: the median of the worker's
   ``run_wall_time_s`` without each worker's first run, and the throughput
   cost (time between the first and the last finished run / (runs − 1)).
   Baseline: the same scenarios in a serial in-process loop of load, build
   and ``simulate`` with ``log_at: clock``, as one ``simulate`` runs them
   (the issue's "0.46 s median per run"); the sweep's runs use
   ``log_at: steps`` (``SWEEP_LOG_AT``).
2. **``--runs`` random start/goal runs on 2 workers** (default 1,000): the
   wall time of ``run_sweep`` from start to the consolidated table, cluster
   start-up and validation included.
3. **2 workers against 1 worker** on the same ``--ratio-runs`` runs (cluster
   start-up excluded: both clusters are warmed up with one run first).

Targets (issue 9): (1) ≤ 0.1 s, (2) ≤ 2 min, (3) ≥ 1.7× on an idle machine.

Run:  python benchmarks/bench_sweep.py [--runs 1000] [--per-run 20] [--ratio-runs 60] [--baseline-runs 8] [--set KEY=VALUE ...]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path


def _cluster(n):
    """The sweep's own embedded cluster (diagrams.studies.sweeps.local_cluster), with n workers."""
    from distributed import Client

    from diagrams.studies.sweeps import local_cluster

    cluster = local_cluster(n)
    return Client(cluster), cluster


def _spec(n, seed, sets=()):
    """``random_goals`` with ``n`` samples drawn from ``seed``, and the ``--set`` overrides in its ``set:``."""
    from diagrams.studies.sweeps import load_spec

    spec = load_spec("random_goals")
    spec.random.n = n
    spec.random.seed = seed
    spec.set = [*spec.set, *sets]
    return spec


def _warm(client):
    """Import the package and run one short simulation on every worker."""
    from diagrams.studies.sweeps import run_sample
    from diagrams.simulation.validation import load_scenario
    from diagrams.config.scenario import scenario_to_yaml

    _, s = load_scenario("fig4", ["duration_s=0.05"])  # 0.1 s simulated
    y = scenario_to_yaml(s)
    workers = list(client.scheduler_info()["workers"])
    futures = [client.submit(run_sample, y, "warm", 0, {}, [], workers=[w], pure=False) for w in workers]
    client.gather(futures)


def _finish_times(table):
    """worker -> run_wall_time_s of its ok runs, in sample order (a 1-worker cluster runs them in that order)."""
    rows = [r for r in table.to_pylist() if r["status"] == "ok"]
    by_worker = {}
    for r in rows:
        by_worker.setdefault(r["worker"], []).append(r["run_wall_time_s"])
    return by_worker


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=1000, help="random start/goal runs on 2 workers (default 1000)")
    ap.add_argument("--per-run", type=int, default=20, help="runs for the per-run cost on 1 worker (default 20)")
    ap.add_argument("--ratio-runs", type=int, default=60, help="runs timed on 1 and on 2 workers (default 60)")
    ap.add_argument("--baseline-runs", type=int, default=8, help="runs of the serial in-process baseline (default 8)")
    ap.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE",
        help="override a field of every run (the sweep spec's set:), e.g. simulator.max_step_size=0.25; repeatable. "
        "The issue's targets are for the shipped settings, without --set",
    )
    args = ap.parse_args()
    for name in ("runs", "per_run", "ratio_runs", "baseline_runs"):
        if getattr(args, name) < 2:
            ap.error(f"--{name.replace('_', '-')} must be >= 2, got {getattr(args, name)}")

    from diagrams.studies.sweeps import SweepError, expand, run_sweep
    from diagrams.simulation.validation import scenario_from_yaml
    from diagrams.simulation.run import simulate

    try:
        samples = [s for s in expand(_spec(max(args.baseline_runs, args.per_run) + 5, seed=101, sets=args.set)) if s.valid]
    except SweepError as exc:
        ap.error(str(exc))
    if len(samples) < max(args.baseline_runs, 2):
        ap.error(f"only {len(samples)} valid samples with --set {' '.join(args.set) or '(none)'}; the runs cannot be measured")
    tmp = Path(tempfile.mkdtemp(prefix="bench_sweep_"))
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} at start (shared machine: ratios are what to read)")
    if args.set:
        print(f"every run with --set {' --set '.join(args.set)} (not the shipped settings the targets are for)")

    # Baseline: serial in-process loop (load the resolved YAML, build, simulate).
    base = []
    for s in samples[: args.baseline_runs]:
        t0 = time.perf_counter()
        simulate(scenario_from_yaml(s.scenario_yaml, ["log_at=clock"]))
        base.append(time.perf_counter() - t0)
    serial = statistics.median(base)
    print(
        f"baseline  serial in-process loop, load+build+simulate, log_at: clock (one run as `simulate` does it): "
        f"{serial:.3f} s median per run ({len(base)} runs)"
    )
    log_at = {scenario_from_yaml(s.scenario_yaml).log_at for s in samples}
    print(f"          the sweep's runs have log_at: {', '.join(sorted(log_at))} (diagrams.studies.sweeps.SWEEP_LOG_AT)")
    # The floor: Drake's C++ InverseDynamicsController on the same runs, same plant,
    # integrator and per-step loggers, AdvanceTo alone (benchmarks/bench_diagram.py).
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from bench_diagram import CppIdc

    floor = []
    for s in samples[: args.baseline_runs]:
        idc = CppIdc(scenario_from_yaml(s.scenario_yaml))
        floor.append(idc.run()[0])
    floor_s = statistics.median(floor)
    print(f"floor     Drake's C++ InverseDynamicsController, the same runs (log_at: steps), AdvanceTo alone: {floor_s:.3f} s median")

    # 1. Per-run cost inside a sweep after the first run (1 worker).
    client, cluster = _cluster(1)
    try:
        t0 = time.perf_counter()
        rep = run_sweep(_spec(args.per_run, seed=101, sets=args.set), tmp / "per_run", client=client)
        wall = time.perf_counter() - t0
    finally:
        client.close()
        cluster.close()
    per_worker = _finish_times(rep.table)
    after_first = [t for times in per_worker.values() for t in times[1:]]
    inside = statistics.median(after_first)
    n_ok = sum(len(v) for v in per_worker.values())
    print(
        f"[1] per-run cost in a sweep after the first run: {inside:.3f} s median on the worker "
        f"({len(after_first)} runs; target <= 0.1 s), ratio to the serial baseline {inside / serial:.2f}x, "
        f"to the C++ floor {inside / floor_s:.2f}x; "
        f"whole sweep {wall:.1f} s for {n_ok} ok runs, {rep.counts}"
    )
    reused = sum(bool(r["reused_diagram"]) for r in rep.table.to_pylist() if r["status"] == "ok")
    print(f"    diagrams reused: {reused} of {n_ok} (0 until ArmDiagram.retarget exists: every run rebuilds)")

    # 3. 2 workers against 1 worker, warmed clusters.
    times = {}
    for n in (1, 2):
        client, cluster = _cluster(n)
        try:
            _warm(client)
            t0 = time.perf_counter()
            run_sweep(_spec(args.ratio_runs, seed=202, sets=args.set), tmp / f"ratio_{n}", client=client)
            times[n] = time.perf_counter() - t0
        finally:
            client.close()
            cluster.close()
    print(
        f"[3] {args.ratio_runs} runs: 1 worker {times[1]:.1f} s, 2 workers {times[2]:.1f} s, "
        f"speed-up {times[1] / times[2]:.2f}x (target >= 1.7x on an idle machine)"
    )

    # 2. --runs random start/goal runs on 2 workers, everything included.
    t0 = time.perf_counter()
    rep = run_sweep(_spec(args.runs, seed=1, sets=args.set), tmp / "big", workers=2)
    big = time.perf_counter() - t0
    print(
        f"[2] {args.runs} random start/goal runs on 2 workers: {big:.1f} s = {big / 60:.2f} min "
        f"(target <= 2 min), {rep.counts}; {big / args.runs:.3f} s per run, "
        f"{serial * args.runs / big:.2f}x the serial loop's throughput"
    )
    print(f"load average {os.getloadavg()[0]:.2f} at the end; results in {tmp}")


if __name__ == "__main__":
    main()
