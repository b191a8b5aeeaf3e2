"""Benchmark: the whole ``redundant-arm simulate`` process, as a user runs it.

Times, interleaved in rounds so that a shared machine's load falls on all alike:

* ``baseline``: ``python -c "import pydrake.systems.framework"``, the floor of
  any process that uses Drake;
* ``simulate --no-plots``: the Fig. 4 run, summary.json and log.npz;
* ``simulate``: the same with overview.png (the default);
* the two again with ``--set log_at=steps`` (samples at the integrator's step
  ends, no 10 ms clock ending a step; the summary moves within the
  integrator's accuracy).

Each is a fresh process (``python -m diagrams.cli``) writing into a temporary
folder.  The medians are printed with their ratios to the baseline timed in
the same run (issue 9's targets: ≤ 1.0 s without plots and ≤ 1.5 s with them,
reported as ratios to that baseline).

Run:  python benchmarks/bench_cli.py [--rounds 7] [--scenario fig4]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _time(cmd, cwd) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, cwd=cwd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--scenario", default="fig4")
    args = ap.parse_args(argv)
    if args.rounds < 1:
        ap.error(f"--rounds must be >= 1, got {args.rounds}")
    py = sys.executable
    with tempfile.TemporaryDirectory() as tmp:
        cases = {
            "baseline (import pydrake.systems.framework)": [py, "-c", "import pydrake.systems.framework"],
            "simulate --no-plots": [py, "-m", "diagrams.cli", "simulate", "--scenario", args.scenario, "--quiet", "--no-plots", "--output", str(Path(tmp) / "a")],
            "simulate (overview.png)": [py, "-m", "diagrams.cli", "simulate", "--scenario", args.scenario, "--quiet", "--output", str(Path(tmp) / "b")],
            "simulate --no-plots --set log_at=steps": [
                py, "-m", "diagrams.cli", "simulate", "--scenario", args.scenario, "--quiet", "--no-plots", "--set", "log_at=steps", "--output", str(Path(tmp) / "c"),
            ],
            "simulate --set log_at=steps (overview.png)": [
                py, "-m", "diagrams.cli", "simulate", "--scenario", args.scenario, "--quiet", "--set", "log_at=steps", "--output", str(Path(tmp) / "d"),
            ],
        }
        for cmd in cases.values():  # warm the file cache
            _time(cmd, tmp)
        times = {name: [] for name in cases}
        for r in range(args.rounds):
            for name, cmd in cases.items():
                times[name].append(_time(cmd, tmp))
            print(f"round {r + 1}/{args.rounds} done", file=sys.stderr, flush=True)
    base = statistics.median(times[next(iter(cases))])
    print(f"{'process':48s} {'median (s)':>10s} {'min–max (s)':>14s} {'/ baseline':>10s}")
    for name, ts in times.items():
        m = statistics.median(ts)
        print(f"{name:48s} {m:10.3f} {min(ts):6.3f}–{max(ts):6.3f} {m / base:10.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
