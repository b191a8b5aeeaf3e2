"""Benchmark: what the sensor and the dc drive cost, as ratios against their baselines.

Pairs, timed in one process and interleaved (baseline, case), so that a shared
machine's load falls on both alike; the ratio printed is the median of the
per-pair ratios of ``simulate()``'s ``wall_time_s``, with their spread:

* ``sensor``: Fig. 4 at 1 kHz with a 1024-count encoder and noise on θ and θ̇
  (the Python :class:`~diagrams.systems.joint_sensor.JointSensor`, one update and
  about one output evaluation per sample) against Fig. 4 at 1 kHz with the ideal
  sensor;
* ``dc``: Fig. 4 with the default dc drive (C++ ``LinearSystem``; the −ω_c and
  −R/L poles bound the explicit integrator's step) against the ideal drive;
* ``first_order_1khz``: the same against a ``first_order`` drive at 1 kHz, the
  same lag without the back-EMF and the rotor inertia.

The integrator steps of each are printed too.

Run:  python benchmarks/bench_real_loop.py [--runs 3]
"""

from __future__ import annotations

import argparse
import statistics

from diagrams.simulation.validation import load_scenario
from diagrams.simulation.run import simulate

#: name -> (baseline overrides, case overrides)
CASES = {
    "sensor": (
        ["controller.rate_hz=1000"],
        ["controller.rate_hz=1000", "sensor.counts_per_rev=1024", "sensor.angle_noise_std_rad=1e-5", "sensor.rate_noise_std_rad_s=1e-4"],
    ),
    "dc": ([], ["motor.model=dc"]),
    "first_order_1khz": (["motor.model=first_order", "motor.bandwidth_hz=1000"], ["motor.model=dc"]),
}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--case", action="append", choices=sorted(CASES))
    args = ap.parse_args(argv)
    for name in args.case or list(CASES):
        base_over, case_over = CASES[name]
        base_s, case_s = load_scenario("fig4", base_over)[1], load_scenario("fig4", case_over)[1]
        ratios, steps = [], None
        for _ in range(args.runs):
            b = simulate(base_s)
            c = simulate(case_s)
            ratios.append(c.wall_time_s / b.wall_time_s)
            steps = (b.integrator_steps, c.integrator_steps)
        print(
            f"{name:18s} case/baseline wall time: median {statistics.median(ratios):.2f} "
            f"(min {min(ratios):.2f}, max {max(ratios):.2f}, {args.runs} pairs); integrator steps {steps[1]} vs {steps[0]}"
        )


if __name__ == "__main__":
    main()
