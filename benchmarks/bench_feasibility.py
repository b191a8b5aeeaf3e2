"""Benchmark: exact feasible orbit-angle intervals against a brute-force θ3 sampler.

Prints, from one run on this machine, the time per tip (µs) of
  * ``feasible_orbit_sets`` on a batch of tips (one branch), with and without
    joint limits, and of the single-tip ``feasible_orbit_set``;
  * the baseline: brute force, the public IK at M orbit angles per tip plus a
    direct joint-limit check (which only resolves the ends to 2π/M rad, where
    the intervals are exact to ~1e-16 rad);
and the ratio baseline / intervals, both timed in this run.

Run:  python benchmarks/bench_feasibility.py [--tips 10000] [--samples 2000]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from diagrams.arm.feasibility import feasible_orbit_set, feasible_orbit_sets
from diagrams.arm.kinematics import inverse_kinematics

#: Limits of a typical arm: ±170° on the rolls, ±120° on the pitches (rad).
LIMITS = np.radians([[-170.0, 170.0], [-120.0, 120.0], [-170.0, 170.0], [-120.0, 120.0]])


def _median_time(fn, repeats):
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


def brute_force(P, limits, samples, elbow=-1, shoulder=1, chunk=500):
    """Feasibility of θ3 on a uniform grid of ``samples`` per tip (the baseline)."""
    th = np.linspace(-np.pi, np.pi, samples, endpoint=False)
    out = []
    for i in range(0, len(P), chunk):
        res = inverse_kinematics(P[i : i + chunk, None, :], th, elbow, shoulder, errors="mask")
        ok = res.valid
        if limits is not None:
            w = limits[:, 1] - limits[:, 0]
            ok &= np.all(np.remainder(np.nan_to_num(res.q) - limits[:, 0], 2 * np.pi) <= w, axis=-1)
        out.append(ok)
    return np.concatenate(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tips", type=int, default=10_000)
    ap.add_argument("--samples", type=int, default=2000, help="θ3 samples per tip for the brute force")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    d = rng.normal(size=(args.tips, 3))
    P = d / np.linalg.norm(d, axis=1)[:, None] * (rng.uniform(0, 8, args.tips) ** (1 / 3))[:, None]
    n = args.tips
    print(f"{n} random reachable tips, branch elbow -1 / shoulder +1; brute force at {args.samples} θ3 per tip")
    empty = np.diff(feasible_orbit_sets(P, (-1, 1), LIMITS).offsets) == 0
    print(f"  limits ±170° (rolls), ±120° (pitches): the feasible set is empty at {empty.mean():.0%} of the tips")
    for name, lim in (("no limits", None), ("joint limits", LIMITS)):
        t_exact = _median_time(lambda: feasible_orbit_sets(P, (-1, 1), lim), args.repeats) / n
        t_brute = _median_time(lambda: brute_force(P, lim, args.samples), max(1, args.repeats // 2)) / n
        print(
            f"  {name:12s}  intervals {t_exact * 1e6:8.1f} µs/tip   brute force {t_brute * 1e6:9.1f} µs/tip   "
            f"ratio brute/intervals {t_brute / t_exact:7.1f}"
        )
    m = min(n, 300)
    t_single = _median_time(lambda: [feasible_orbit_set(p, (-1, 1), LIMITS) for p in P[:m]], args.repeats) / m
    t_brute1 = _median_time(lambda: [brute_force(p[None], LIMITS, args.samples) for p in P[:m]], 1) / m
    print(
        f"  single tip, limits: feasible_orbit_set {t_single * 1e6:8.1f} µs   brute force one tip {t_brute1 * 1e6:9.1f} µs   "
        f"ratio {t_brute1 / t_single:6.1f}"
    )


if __name__ == "__main__":
    main()
