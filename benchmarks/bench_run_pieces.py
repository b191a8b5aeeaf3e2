"""Benchmark: where one sweep run's time goes, in this process, piece by piece.

A sweep run (``diagrams.studies.sweeps.run_sample``) on a reused diagram is:
load the scenario (skipped when the worker is handed ``Sample.scenario``),
validate it (skipped likewise), fit the joint reference, swap it into the
``TrajectorySource`` systems (``UpdateTrajectory``), simulate on the diagram's reused context (``AdvanceTo``,
with the gain updates in Python, each also recording the torque just after it,
and the RunMonitor folding only the final context), summarise.  This
times each piece on ``random_goals`` samples (Fig. 4's controller between
random start and goal points, T = 10 s, 20 s simulated, ``log_at: steps``),
and the whole ``run_sample`` both ways, interleaved, as a ratio.

The Python callbacks inside ``AdvanceTo`` are timed by wrapping the
GainUpdater's update handler and the RunMonitor's fold on the class before the
diagram is built (the wrapper's own cost, about 1 µs a call, is included).

Run:  python benchmarks/bench_run_pieces.py [--runs 30] [--seed 3] [--set KEY=VALUE ...]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=30, help="random_goals samples (default 30)")
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE",
        help="override a field of every run (the sweep spec's set:), e.g. simulator.max_step_size=0.25; repeatable",
    )
    args = ap.parse_args()
    if args.runs < 3:
        ap.error(f"--runs must be >= 3, got {args.runs}")

    from pydrake.common.yaml import yaml_load_typed

    from diagrams.studies import sweeps as batch
    from diagrams.planning.scenario_reference import joint_reference
    from diagrams.config.scenario import Scenario
    from diagrams.simulation.validation import validate
    from diagrams.simulation.run import simulate
    from diagrams.systems import gain_updater, run_monitor

    spent = {"gain updates (Python)": 0.0, "RunMonitor folds (Python)": 0.0}

    def timed(cls, name, key):
        inner = getattr(cls, name)

        def wrapper(self, *a):
            t = time.perf_counter()
            try:
                return inner(self, *a)
            finally:
                spent[key] += time.perf_counter() - t

        setattr(cls, name, wrapper)

    timed(gain_updater.GainUpdater, "_update", "gain updates (Python)")
    timed(run_monitor.RunMonitor, "_folded", "RunMonitor folds (Python)")

    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} at start")
    spec = batch.load_spec("random_goals")
    spec.random.n = args.runs + 10
    spec.random.seed = args.seed
    spec.set = [*spec.set, *args.set]
    try:
        samples = [s for s in batch.expand(spec) if s.valid][: args.runs]
    except batch.SweepError as exc:
        ap.error(str(exc))
    if len(samples) < 3:
        ap.error(f"only {len(samples)} valid samples with --set {' '.join(args.set) or '(none)'}; need at least 3")
    if args.set:
        print(f"every run with --set {' --set '.join(args.set)}")
    arm, _ = batch._diagram_for(samples[0].scenario)  # built once, then retargeted
    pieces = {k: [] for k in ("load YAML", "validate", "fit reference", "retarget (fit + UpdateTrajectory)", "simulate", "AdvanceTo", *spent, "segments")}
    whole = {"run_sample(yaml)": [], "run_sample(scenario object)": []}
    for i, s in enumerate(samples):
        t0 = time.perf_counter()
        sc = yaml_load_typed(schema=Scenario, data=s.scenario_yaml)
        t1 = time.perf_counter()
        validate(sc)
        t2 = time.perf_counter()
        fit = joint_reference(sc)  # timed alone; retarget fits it again
        t3 = time.perf_counter()
        arm.retarget(sc, validated=True)  # the fit and both UpdateTrajectory calls
        t4 = time.perf_counter()
        for k in spent:
            spent[k] = 0.0
        result = simulate(sc, diagram=arm, reuse_context=True)  # as run_sample runs it
        result.summary()
        t5 = time.perf_counter()
        inside = dict(spent)  # before run_sample, whose runs add to it
        a = (s.scenario_yaml, s.run_id, s.index, s.inputs, s.overrides)
        rows = {"run_sample(yaml)": batch.run_sample(*a), "run_sample(scenario object)": batch.run_sample(*a, s.scenario)}
        if i == 0:  # warm-up
            continue
        for k, v in zip(("load YAML", "validate", "fit reference", "retarget (fit + UpdateTrajectory)", "simulate"), (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4)):
            pieces[k].append(v)
        pieces["AdvanceTo"].append(result.wall_time_s)
        for k, v in inside.items():
            pieces[k].append(v)
        pieces["segments"].append(fit.trajectory.get_number_of_segments())
        for k, row in rows.items():
            assert row["status"] == "ok", row["error"]
            whole[k].append(row["run_wall_time_s"])
    n = len(pieces["simulate"])
    print(f"{n} random_goals runs (after one warm-up), medians:")
    for k, v in pieces.items():
        if k == "segments":
            print(f"  {'joint reference segments':<36} {statistics.median(v):8.0f}")
        else:
            print(f"  {k:<36} {1e3 * statistics.median(v):8.1f} ms" + ("   (inside simulate)" if k in spent or k == "AdvanceTo" else ""))
    y, o = statistics.median(whole["run_sample(yaml)"]), statistics.median(whole["run_sample(scenario object)"])
    print(f"  {'run_sample, from the YAML':<36} {1e3 * y:8.1f} ms")
    print(f"  {'run_sample, given Sample.scenario':<36} {1e3 * o:8.1f} ms   ratio {o / y:.2f}x")
    if args.set:
        _compare_with_shipped(spec, samples, args.set)


#: Summary numbers compared by --set: the maxima over the run and the final tip error.
_COMPARED = ("max_abs_torque_Nm", "max_tip_error_m", "max_joint_rate_rad_s", "final_tip_error_m")


def _compare_with_shipped(spec, samples, sets):
    """How far the summaries with ``sets`` are from the same runs with the shipped settings."""
    import copy
    import json

    import numpy as np

    from diagrams.studies import sweeps as batch
    from diagrams.simulation.run import simulate

    shipped = copy.deepcopy(spec)
    shipped.set = [x for x in spec.set if x not in sets]
    by_draw = {json.dumps(s.overrides): s for s in batch.expand(shipped) if s.valid}  # the same random start and goal
    worst = {k: 0.0 for k in _COMPARED}
    steps = []
    for s in samples:
        base = by_draw.get(json.dumps(s.overrides))
        if base is None:
            continue
        a, b = simulate(base.scenario), simulate(s.scenario)
        sa, sb = a.summary(), b.summary()
        for k in _COMPARED:
            va, vb = np.atleast_1d(np.asarray(sa[k], float)), np.atleast_1d(np.asarray(sb[k], float))
            if k == "final_tip_error_m":  # near zero: absolute
                worst[k] = max(worst[k], float(np.abs(vb - va).max()))
            else:
                worst[k] = max(worst[k], float((np.abs(vb - va) / np.maximum(np.abs(va), 1e-300)).max()))
        steps.append(b.integrator_steps / a.integrator_steps)
    if not steps:
        print("against the shipped settings: none of these draws is valid there, nothing to compare")
        return
    print(f"against the shipped settings, the same {len(steps)} runs: integrator steps {statistics.median(steps):.2f}x (median)")
    for k in _COMPARED:
        print(f"  largest {'absolute' if k == 'final_tip_error_m' else 'relative'} difference of {k:<22} {worst[k]:.2g}")


if __name__ == "__main__":
    main()
