"""Benchmark: one teleoperation update against Drake's numerical IK and the 30 Hz polling budget.

For each arm, at the same random reachable targets (made by forward kinematics
of random configurations, orbit angles requested at random so that some are
clamped), times:

* ``teleop_step`` (closed-form IK, orbit clamp, branch choice, self-motion arcs);
* the baseline, in the same run: Drake's ``InverseKinematics`` (position, and
  for the full arm orientation, constraints) solved by SNOPT/IPOPT from the
  previous configuration, which is what a teleop loop without a closed form
  would call;
* ``Teleop.step()`` with a slider changed each time (the update plus the
  Meshcat publish and the drawing).

Prints the median time per call and the ratios baseline / teleop_step and
Teleop.step / (1/30 s).

Run:  python benchmarks/bench_teleop.py [--targets 200]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.solvers import Solve

from diagrams.arm.seven_dof.drake_model import make_full_plant, tool_frame
from diagrams.arm.model import make_plant, tip_frame
from diagrams.apps.teleoperation import POLL_RATE_HZ, TIP_SLIDERS, Teleop, teleop_step


def _targets(plant, frame, n, rng):
    ctx = plant.CreateDefaultContext()
    out = []
    for q in rng.uniform(-np.pi, np.pi, size=(n, plant.num_positions())):
        plant.SetPositions(ctx, q)
        X = plant.CalcRelativeTransform(ctx, plant.world_frame(), frame)
        out.append((X.translation(), RollPitchYaw(X.rotation()).vector(), X.rotation()))
    return out


def _median_call_s(fn, items):
    times = []
    for item in items:
        t = time.perf_counter()
        fn(item)
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--targets", type=int, default=200)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    budget_s = 1.0 / POLL_RATE_HZ
    for arm, plant in (("positioning", make_plant()), ("full", make_full_plant())):
        frame = tip_frame(plant) if arm == "positioning" else tool_frame(plant)
        targets = _targets(plant, frame, args.targets, rng)
        orbit = rng.uniform(-np.pi, np.pi, len(targets))
        q_prev = np.zeros(plant.num_positions())
        items = list(zip(targets, orbit))

        ours = _median_call_s(lambda it: teleop_step(arm, it[0][0], it[0][1] if arm == "full" else None, it[1], "auto", q_prev), items)

        def drake_ik(it, plant=plant, frame=frame, arm=arm):
            (p, _, R), _ = it
            ik = InverseKinematics(plant)
            ik.AddPositionConstraint(frame, np.zeros(3), plant.world_frame(), p - 1e-9, p + 1e-9)
            if arm == "full":
                ik.AddOrientationConstraint(plant.world_frame(), R, frame, RotationMatrix(), 1e-9)
            ik.prog().SetInitialGuess(ik.q(), q_prev)
            Solve(ik.prog())

        baseline = _median_call_s(drake_ik, items[: max(20, len(items) // 4)])

        tp = Teleop(arm)
        xs = np.linspace(-0.5, 0.5, 60)

        def slider_step(x, tp=tp):
            tp.meshcat.SetSliderValue(TIP_SLIDERS[0], float(x))
            tp.step()

        step = _median_call_s(slider_step, xs)
        tp.close()
        print(
            f"{arm:12s} teleop_step {ours * 1e6:8.1f} us | Drake InverseKinematics {baseline * 1e6:9.1f} us "
            f"(ratio {baseline / ours:6.1f}x) | Teleop.step with publish {step * 1e3:6.2f} ms "
            f"= {step / budget_s:.3f} of the {budget_s * 1e3:.1f} ms poll period"
        )


if __name__ == "__main__":
    main()
