"""Benchmark: planning the orbit angle (``planned_orbit``) against simulating the run it plans.

Times, interleaved in rounds so that a shared machine's load falls on all alike,
in one process after a warm-up (imports, the first ClearanceModel):

* ``baseline``: ``simulate`` of ``fig4_obstacle`` with θ3 held at 0 (the same
  path and obstacle, no planning): the run a plan is added to;
* ``plan (clearance)``: :func:`diagrams.planning.orbit_planning.plan_for_scenario` of
  ``fig4_obstacle`` with its cache cleared;
* ``plan (stiffness)``: the same with ``objective: stiffness`` and no obstacles;
* ``plan (blocked)``: a sphere on the path, refused (three buffers tried).

The medians are printed with their ratios to the baseline timed in the same run.

Run:  python benchmarks/bench_orbit_plan.py [--rounds 5]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args(argv)
    if args.rounds < 1:
        ap.error(f"--rounds must be >= 1, got {args.rounds}")

    from diagrams.planning import orbit_planning
    from diagrams.config.scenario import ScenarioError
    from diagrams.simulation.validation import load_scenario
    from diagrams.simulation.run import simulate

    held = load_scenario("fig4_obstacle", ["redundancy.scheme=orbit_angle"])[1]
    clearance = load_scenario("fig4_obstacle")[1]
    stiffness = load_scenario("fig4_obstacle", ["obstacles=[]", "redundancy.objective=stiffness"])[1]
    blocked_overrides = ["obstacles=[{sphere: {center: [0.04, 1.12, -0.24], radius: 0.08}}]"]

    def plan(s):
        orbit_planning._PLAN_CACHE.clear()
        orbit_planning.plan_for_scenario(s)

    def refuse():
        orbit_planning._PLAN_CACHE.clear()
        try:
            load_scenario("fig4_obstacle", blocked_overrides)
        except ScenarioError:
            return
        raise RuntimeError("the blocked case was not refused")

    cases = {
        "baseline: simulate fig4_obstacle, θ3 = 0": lambda: simulate(held),
        "plan (clearance, fig4_obstacle)": lambda: plan(clearance),
        "plan (stiffness, no obstacles)": lambda: plan(stiffness),
        "plan (blocked path, refused)": refuse,
    }
    for fn in cases.values():  # warm-up
        fn()
    times = {name: [] for name in cases}
    for r in range(args.rounds):
        for name, fn in cases.items():
            t0 = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - t0)
        print(f"round {r + 1}/{args.rounds} done", file=sys.stderr, flush=True)
    base = statistics.median(times[next(iter(cases))])
    print(f"{'case':45s} {'median (s)':>10s} {'min–max (s)':>14s} {'/ baseline':>10s}")
    for name, ts in times.items():
        m = statistics.median(ts)
        print(f"{name:45s} {m:10.3f} {min(ts):6.3f}–{max(ts):6.3f} {m / base:10.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
