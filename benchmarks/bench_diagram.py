"""Benchmark: our modal-control diagram against Drake's C++ InverseDynamicsController.

The same Fig. 4 manoeuvre is built a second way: Drake's C++
``InverseDynamicsController`` (computed torque, kp = ω², kd = 2ζω, no integral
term) on the same plant, fed the same joint reference through a C++
``TrajectorySource`` (a cubic Hermite spline through θ_d, θ̇_d sampled every
10 ms from the closed-form reference).  Both use the scenario's integrator
settings and the same 10 ms loggers.  Prints the wall-time ratio (ours / C++),
median of ``--runs`` runs each, and the tracking error of each.

Run:  python benchmarks/bench_diagram.py [--runs 5] [--scenario fig4]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.controllers import InverseDynamicsController
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from diagrams.joint_paths import orbit_angle_joint_path, orbit_angle_rates
from diagrams.kinematics import forward_kinematics
from diagrams.model import add_arm_with_scene_graph, make_plant
from diagrams.scenario import load_scenario
from diagrams.simulation import build_diagram, simulate
from diagrams.trajectory import quintic_tip_path


def joint_reference(scenario, dt=0.01):
    """θ_d(t), θ̇_d(t) of the orbit-angle scheme as a C++ PiecewisePolynomial."""
    r = scenario.redundancy
    t = np.arange(0.0, scenario.sim_time + dt / 2, dt)
    p, v, _ = quintic_tip_path(t, scenario.start, scenario.goal, scenario.duration_s)
    q = orbit_angle_joint_path(p, r.orbit_angle_rad, r.elbow, r.shoulder, q_start=scenario.start_configuration())
    qd = orbit_angle_rates(q, v)
    return PiecewisePolynomial.CubicHermite(t, q.T, qd.T)


def build_cpp(scenario, traj):
    builder = DiagramBuilder()
    plant, _ = add_arm_with_scene_graph(builder, time_step=0.0)
    w, z = scenario.omega_rad_s, scenario.zeta
    idc = builder.AddSystem(
        InverseDynamicsController(make_plant(), kp=[w * w] * 4, ki=[0.0] * 4, kd=[2 * z * w] * 4, has_reference_acceleration=False)
    )
    src = builder.AddSystem(TrajectorySource(traj, output_derivative_order=1))
    builder.Connect(plant.get_state_output_port(), idc.get_input_port_estimated_state())
    builder.Connect(src.get_output_port(), idc.get_input_port_desired_state())
    builder.Connect(idc.get_output_port_control(), plant.get_actuation_input_port())
    log_x = LogVectorOutput(plant.get_state_output_port(), builder, scenario.log_period_s)
    LogVectorOutput(idc.get_output_port_control(), builder, scenario.log_period_s)
    return builder.Build(), plant, log_x


def run_cpp(scenario, traj):
    diagram, plant, log_x = build_cpp(scenario, traj)
    context = diagram.CreateDefaultContext()
    plant.SetPositions(plant.GetMyMutableContextFromRoot(context), scenario.start_configuration())
    sim = Simulator(diagram, context)
    ApplySimulatorConfig(scenario.simulator, sim)
    t0 = time.perf_counter()
    sim.Initialize()
    sim.AdvanceTo(scenario.sim_time)
    wall = time.perf_counter() - t0
    log = log_x.FindLog(context)
    q = log.data()[:4].T
    tip = forward_kinematics(q)
    tip_d, _, _ = quintic_tip_path(log.sample_times(), scenario.start, scenario.goal, scenario.duration_s)
    return wall, float(np.linalg.norm(tip - tip_d, axis=1).max()), sim.get_num_steps_taken()


def run_ours(scenario):
    arm = build_diagram(scenario)
    res = simulate(scenario, diagram=arm, chunks=1)
    return res.wall_time_s, float(np.linalg.norm(res.tip - res.tip_desired, axis=1).max()), res.integrator_steps


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--scenario", default="fig4")
    ap.add_argument("--set", action="append", default=[])
    args = ap.parse_args(argv)
    _, scenario = load_scenario(args.scenario, args.set)
    if scenario.redundancy.scheme != "orbit_angle":
        raise SystemExit("the C++ comparison uses the orbit-angle reference; pick an orbit_angle scenario")
    traj = joint_reference(scenario)
    ours, cpp = [], []
    for _ in range(args.runs):  # interleaved, so that machine load affects both alike
        ours.append(run_ours(scenario))
        cpp.append(run_cpp(scenario, traj))
    t_ours = statistics.median(r[0] for r in ours)
    t_cpp = statistics.median(r[0] for r in cpp)
    print(f"scenario {args.scenario}, {scenario.sim_time:g} s simulated, {args.runs} runs each, "
          f"{scenario.simulator.integration_scheme} accuracy {scenario.simulator.accuracy:g}")
    print(f"{'diagram':44s} {'wall (s)':>9s} {'steps':>7s} {'max tip error (mm)':>19s}")
    print(f"{'ours: Python modal controller + ZOH gains':44s} {t_ours:9.3f} {ours[0][2]:7d} {ours[0][1] * 1e3:19.2f}")
    print(f"{'C++ InverseDynamicsController + TrajectorySource':44s} {t_cpp:9.3f} {cpp[0][2]:7d} {cpp[0][1] * 1e3:19.2f}")
    print(f"{'ratio ours / C++ (median wall time)':44s} {t_ours / t_cpp:9.2f}  (target <= 2)")


if __name__ == "__main__":
    main()
