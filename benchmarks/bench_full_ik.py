"""Benchmark: closed-form full-pose IK of the 7-DOF arm against Drake's numerical InverseKinematics.

Prints, from one run on this machine:
  * batch throughput of ``solutions_array`` (all eight solutions per pose;
    solutions/s, median of repeats) and of ``inverse_kinematics`` (one branch),
  * single-pose latency (µs, median) for one branch and for all eight,
  * Drake's ``InverseKinematics`` (position constraint + orientation constraint
    on the tool frame, θ3 fixed to the same orbit angle, default solver and
    tolerances) on a subset of the same poses, from a random start: time per
    solve, the solver's success rate, and how often the answer's tool pose (by
    the plant) is within 1e-6 m and 1e-6 rad of the target -- Drake's
    orientation constraint with a zero bound is met only to about the square
    root of the solver tolerance, so this is far below the success rate,
  * the ratios between them, and the closed form's worst pose error (numpy FK).

Run:  python benchmarks/bench_full_ik.py [--batch 100000] [--drake-targets 100]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from diagrams.arm.seven_dof import pose_kinematics as fk


def _median_time(fn, repeats):
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


def reachable_poses(n, rng):
    """Tool poses from random configurations; their θ3 is a feasible orbit angle."""
    q = rng.uniform(-np.pi, np.pi, (n, 7))
    pose = fk.forward_kinematics(q)
    return pose.position, pose.rotation, q[:, 2]


def drake_ik(p, R, theta3, rng):
    from pydrake.math import RotationMatrix
    from pydrake.multibody.inverse_kinematics import InverseKinematics
    from pydrake.solvers import Solve

    from diagrams.arm.seven_dof.drake_model import make_full_plant, tool_frame

    plant = make_full_plant()
    ctx = plant.CreateDefaultContext()
    frame, world = tool_frame(plant), plant.world_frame()
    times, ok, solved, solver = [], 0, 0, "?"
    for pi, Ri, ti in zip(p, R, theta3):
        t0 = time.perf_counter()
        ik = InverseKinematics(plant)
        ik.AddPositionConstraint(frame, np.zeros(3), world, pi, pi)
        ik.AddOrientationConstraint(world, RotationMatrix(Ri), frame, RotationMatrix(), 0.0)
        prog = ik.get_mutable_prog()
        prog.AddBoundingBoxConstraint(ti, ti, ik.q()[2])  # θ3 = orbit angle, as for the closed form
        prog.SetInitialGuess(ik.q(), rng.uniform(-np.pi, np.pi, 7))
        result = Solve(prog)
        times.append(time.perf_counter() - t0)
        solver = result.get_solver_id().name()
        if result.is_success():
            solved += 1
            plant.SetPositions(ctx, result.GetSolution(ik.q()))
            X = plant.CalcRelativeTransform(ctx, world, frame)
            e_p = np.linalg.norm(X.translation() - pi)
            e_r = float(fk.rotation_error_rad(X.rotation().matrix(), Ri))
            ok += (e_p < 1e-6) and (e_r < 1e-6)
    return float(np.median(times)), solved / len(p), ok / len(p), solver


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--batch", type=int, default=100_000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--drake-targets", type=int, default=100)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(0)

    p, R, theta3 = reachable_poses(args.batch, rng)
    fk.solutions_array(p[:1000], R[:1000], theta3[:1000])  # warm up
    t_all = _median_time(lambda: fk.solutions_array(p, R, theta3), args.repeats)
    t_one = _median_time(lambda: fk.inverse_kinematics(p, R, theta3, -1, 1, 1), args.repeats)
    sols = fk.solutions_array(p, R, theta3)
    back = fk.forward_kinematics(sols)
    err_p = float(np.abs(back.position - p[:, None]).max())
    err_r = float(fk.rotation_error_rad(back.rotation, R[:, None]).max())

    def latency(fn, n=500):
        for i in range(50):
            fn(i)
        lat = []
        for i in range(n):
            t1 = time.perf_counter()
            fn(i)
            lat.append(time.perf_counter() - t1)
        return float(np.median(lat))

    lat_one = latency(lambda i: fk.inverse_kinematics(p[i], R[i], float(theta3[i]), -1, 1, 1))
    lat_all = latency(lambda i: fk.solutions_array(p[i], R[i], float(theta3[i])))

    n_d = args.drake_targets
    t_drake, solved, success, solver = drake_ik(p[:n_d], R[:n_d], theta3[:n_d], rng)

    rate_all = 8 * args.batch / t_all
    rate_one = args.batch / t_one
    print(f"{'measure':56s} {'value':>14s}")
    print(f"{'closed form, all 8 branches, batch of %d poses' % args.batch:56s} {rate_all:14.3e}  solutions/s")
    print(f"{'closed form, one branch, same batch':56s} {rate_one:14.3e}  solutions/s")
    print(f"{'closed form, one pose, one branch (median)':56s} {lat_one * 1e6:11.1f} µs")
    print(f"{'closed form, one pose, all 8 branches (median)':56s} {lat_all * 1e6:11.1f} µs")
    print(f"{'closed form, worst position error (numpy FK)':56s} {err_p:14.2e} m")
    print(f"{'closed form, worst rotation error (numpy FK)':56s} {err_r:14.2e} rad")
    print(f"{'Drake InverseKinematics (%s), per solve (median)' % solver:56s} {t_drake * 1e3:11.2f} ms")
    print(f"{'Drake InverseKinematics, solver success (random start)':56s} {solved:14.1%}")
    print(f"{'Drake InverseKinematics, pose within 1e-6 m and 1e-6 rad':56s} {success:14.1%}  (by the plant)")
    print(f"{'ratio Drake / closed form, one pose one branch':56s} {t_drake / lat_one:14.0f} x")
    print(f"{'ratio Drake / closed form, batched, per solution':56s} {t_drake * rate_all:14.0f} x")


if __name__ == "__main__":
    main()
