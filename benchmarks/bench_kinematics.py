"""Benchmark: closed-form IK (Fig. 2) against Drake's numerical InverseKinematics.

Prints, from one run on this machine:
  * vectorised IK throughput (solutions/s, batch of 10⁶, median of repeats),
    and its ratio to a straightforward numpy transcription (the baseline),
  * single-point IK latency (µs, median),
  * Drake's ``InverseKinematics`` + SNOPT/IPOPT on a subset of the same targets
    (time per solve and success rate, same θ3 = 0 constraint),
  * the ratio between them, and the round-trip error max |FK(IK(p)) − p|.

Run:  python benchmarks/bench_kinematics.py [--batch 1000000] [--drake-targets 200]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from diagrams.arm.kinematics import forward_kinematics, inverse_kinematics


def _median_time(fn, repeats):
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


def naive_ik(p, theta3=0.0, elbow=-1, shoulder=1, L1=1.0, L2=1.0):
    """Baseline: a straightforward numpy transcription of the Fig. 2 tree
    (atan2 differences, then sin/cos of θ2), with no input checks."""
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    r2 = x * x + y * y + z * z
    c4 = np.clip((r2 - L1**2 - L2**2) / (2 * L1 * L2), -1, 1)
    t4 = elbow * np.arccos(c4)
    s4 = np.sin(t4)
    c3, s3 = np.cos(theta3), np.sin(theta3)
    A = L1 + L2 * c4
    B = L2 * s3 * s4
    C = L2 * c3 * s4
    D = np.maximum(A * A + C * C - z * z, 0.0)
    t2 = np.arctan2(A, C) - np.arctan2(z, shoulder * np.sqrt(D))
    P = A * np.sin(t2) + C * np.cos(t2)
    t1 = np.arctan2(P * y - B * x, P * x + B * y)
    return np.stack([t1, t2, np.broadcast_to(theta3, t1.shape), t4], -1)


def reachable_targets(n, rng):
    """Tip positions from random configurations with θ3 = 0 (so θ3 = 0 is feasible)."""
    q = rng.uniform(-np.pi, np.pi, (n, 4))
    q[:, 2] = 0.0
    return forward_kinematics(q), q


def drake_ik(targets, rng, timeout_each_s=2.0):
    from pydrake.multibody.inverse_kinematics import InverseKinematics
    from pydrake.solvers import Solve

    from diagrams.arm.model import make_plant, tip_frame

    plant = make_plant()
    ctx = plant.CreateDefaultContext()
    frame = tip_frame(plant)
    times, ok, errs = [], 0, []
    for p in targets:
        t0 = time.perf_counter()
        ik = InverseKinematics(plant, ctx)
        ik.AddPositionConstraint(frame, np.zeros(3), plant.world_frame(), p, p)
        q = ik.q()
        prog = ik.get_mutable_prog()
        prog.AddBoundingBoxConstraint(0.0, 0.0, q[2])  # θ3 = 0, as for the closed form
        prog.SetInitialGuess(q, rng.uniform(-np.pi, np.pi, 4))
        result = Solve(prog)
        times.append(time.perf_counter() - t0)
        if result.is_success():
            qs = result.GetSolution(q)
            err = np.linalg.norm(forward_kinematics(qs) - p)
            errs.append(err)
            ok += err < 1e-6
    return float(np.median(times)), ok / len(targets), (max(errs) if errs else float("nan"))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--batch", type=int, default=1_000_000)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--drake-targets", type=int, default=200)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(0)

    p, _ = reachable_targets(args.batch, rng)
    inverse_kinematics(p[:1000], 0.0, -1, 1)  # warm up
    t_batch = _median_time(lambda: inverse_kinematics(p, 0.0, -1, 1), args.repeats)
    t_naive = _median_time(lambda: naive_ik(p), args.repeats)
    q = inverse_kinematics(p, 0.0, -1, 1)
    roundtrip = float(np.abs(forward_kinematics(q) - p).max())

    single = p[:2000]
    for s in single[:100]:
        inverse_kinematics(s, 0.0, -1, 1)
    t0 = time.perf_counter()
    lat = []
    for s in single:
        t1 = time.perf_counter()
        inverse_kinematics(s, 0.0, -1, 1)
        lat.append(time.perf_counter() - t1)
    t_single = float(np.median(lat))
    del t0

    t_drake, success, drake_err = drake_ik(p[: args.drake_targets], rng)

    rate = args.batch / t_batch
    print(f"{'measure':48s} {'value':>14s}  target")
    print(f"{'closed-form IK, batch of %d' % args.batch:48s} {rate:14.3e}  >= 5e6 solutions/s")
    print(f"{'baseline: naive numpy transcription, same batch':48s} {args.batch / t_naive:14.3e}  solutions/s")
    print(f"{'ratio closed form / baseline (throughput)':48s} {t_naive / t_batch:14.2f} x")
    print(f"{'closed-form IK, one point (median)':48s} {t_single * 1e6:11.2f} µs  <= 10 µs")
    print(f"{'round trip max |FK(IK(p)) - p|':48s} {roundtrip:14.2e}  <= 1e-10 m")
    print(f"{'Drake InverseKinematics, per solve (median)':48s} {t_drake * 1e3:11.2f} ms")
    print(f"{'Drake InverseKinematics, success rate':48s} {success:14.1%}  (|error| < 1e-6 m, random start)")
    print(f"{'Drake InverseKinematics, worst error on success':48s} {drake_err:14.2e} m")
    print(f"{'ratio Drake / closed form, one point':48s} {t_drake / t_single:14.0f} x")
    print(f"{'ratio Drake / closed form, batched per point':48s} {t_drake * rate:14.0f} x")


if __name__ == "__main__":
    main()
