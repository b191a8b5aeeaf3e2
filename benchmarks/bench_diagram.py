"""Benchmark: our modal-control diagram against Drake's C++ InverseDynamicsController.

Each case is built a second way: Drake's C++ ``InverseDynamicsController``
(computed torque, kp = ω², kd = 2ζω, no integral term) on the same plant, fed
the same joint reference through a C++ ``TrajectorySource`` (our own
:func:`diagrams.planning.scenario_reference.joint_reference`), with the scenario's
integrator settings and the same loggers during the run: the state and the
torque, in C++, on the 10 ms clock, or, for ``fig4_steps`` (``log_at: steps``),
at every step's end with no clock on either side.  Neither side logs the
references during the run: ours reads them from their trajectories afterwards
(``diagrams.monitoring.trajectory_log.TrajectoryLog``, outside the timed span),
and the C++ side reads the tip path so, for its tracking error.  Ours is timed as ``simulate()`` reports it
(``wall_time_s``: Initialize to the end), the C++ diagram over the same span.

The runs are interleaved in pairs (ours, C++) in one process, so that the load
of a shared machine falls on both alike; the ratio printed is the median of
the per-pair ratios, with their spread (min–max).  ``before`` is the readable
path, the one that was the only path before issue 9: the Python reference
LeafSystems and the Python ModalController (``reference="leafsystem",
controller="leafsystem"``; the GainUpdater is today's in both).

Also printed, from one extra untimed run of each: the integrator steps, and
the Python evaluations per simulated second -- every call that Drake makes into
a method of our LeafSystems (an output Calc, a derivative, an update event),
counted with ``sys.setprofile``.

Run:  python benchmarks/bench_diagram.py [--runs 5] [--case fig4 --case pseudo_inverse --case pitch_angle --case fig4_steps]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.controllers import InverseDynamicsController
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, TrajectorySource

import diagrams.systems
from diagrams.monitoring.trajectory_log import TrajectoryLog
from diagrams.arm.kinematics import forward_kinematics
from diagrams.arm.model import add_arm_with_scene_graph, make_plant
from diagrams.planning.scenario_reference import joint_reference, tip_reference
from diagrams.simulation.validation import load_scenario
from diagrams.simulation.diagram import build_diagram
from diagrams.simulation.run import simulate
from diagrams.simulation.arm_diagram import sample_period_s
from diagrams.planning.scenario_reference import start_configuration

#: name -> (scenario, overrides, target ratio)
CASES = {
    "fig4": ("fig4", [], 1.0),
    "pseudo_inverse": ("fig4", ["redundancy.scheme=pseudo_inverse"], 1.2),
    "pitch_angle": ("fig4", ["gain_update.mode=pitch_angle"], 1.2),
    # no log clock on either side: the step ends are the samples (what a sweep runs)
    "fig4_steps": ("fig4", ["log_at=steps"], 1.0),
}

_SYSTEMS_DIR = str(Path(diagrams.systems.__file__).resolve().parent)


class CppIdc:
    """Drake's InverseDynamicsController fed by a TrajectorySource, built once."""

    def __init__(self, scenario):
        builder = DiagramBuilder()
        plant, _ = add_arm_with_scene_graph(builder, time_step=0.0)
        w, z = scenario.omega_rad_s, scenario.zeta
        idc = builder.AddSystem(
            InverseDynamicsController(make_plant(), kp=[w * w] * 4, ki=[0.0] * 4, kd=[2 * z * w] * 4, has_reference_acceleration=False)
        )
        tip_traj = tip_reference(scenario)
        src = builder.AddSystem(TrajectorySource(joint_reference(scenario).trajectory, output_derivative_order=1))
        tip = builder.AddSystem(TrajectorySource(tip_traj, output_derivative_order=1))
        builder.Connect(plant.get_state_output_port(), idc.get_input_port_estimated_state())
        builder.Connect(src.get_output_port(), idc.get_input_port_desired_state())
        builder.Connect(idc.get_output_port_control(), plant.get_actuation_input_port())
        period = sample_period_s(scenario)  # None with log_at: steps: per-step loggers, no clock, like ours
        log = (lambda port: LogVectorOutput(port, builder)) if period is None else (lambda port: LogVectorOutput(port, builder, period))
        self.log_x = log(plant.get_state_output_port())
        log(idc.get_output_port_control())
        # the tip path is a function of time: read after the run at the state's samples, as ours is
        self.log_tip = TrajectoryLog(self.log_x, tip_traj)
        self.diagram, self.plant, self.scenario = builder.Build(), plant, scenario

    def run(self):
        s = self.scenario
        context = self.diagram.CreateDefaultContext()
        self.plant.SetPositions(self.plant.GetMyMutableContextFromRoot(context), start_configuration(s))
        sim = Simulator(self.diagram, context)
        ApplySimulatorConfig(s.simulator, sim)
        t0 = time.perf_counter()
        sim.Initialize()
        sim.AdvanceTo(s.sim_time)
        wall = time.perf_counter() - t0
        q = self.log_x.FindLog(context).data()[:4].T
        tip_d = self.log_tip.FindLog(context).data()[:3].T
        err = float(np.linalg.norm(forward_kinematics(q) - tip_d, axis=1).max())
        return wall, err, sim.get_num_steps_taken()


class Ours:
    """Our diagram (``build_diagram``), built once, run by ``simulate``."""

    def __init__(self, scenario, **paths):
        self.scenario, self.arm = scenario, build_diagram(scenario, **paths)

    def run(self):
        res = simulate(self.scenario, diagram=self.arm, chunks=1)
        return res.wall_time_s, res.summary()["max_tip_error_m"], res.integrator_steps


def python_evaluations(runner) -> int:
    """Calls from Drake into methods defined in ``diagrams/systems`` during one run."""
    count = 0

    def profile(frame, event, arg):
        nonlocal count
        if event == "call" and frame.f_code.co_filename.startswith(_SYSTEMS_DIR):
            caller = frame.f_back
            if caller is None or not caller.f_code.co_filename.startswith(_SYSTEMS_DIR):
                count += 1

    sys.setprofile(profile)
    try:
        runner.run()
    finally:
        sys.setprofile(None)
    return count


def bench_case(name, runs):
    scenario_name, overrides, target = CASES[name]
    _, s = load_scenario(scenario_name, overrides)
    contestants = {
        "ours": Ours(s),
        "before": Ours(s, reference="leafsystem", controller="leafsystem"),
        "C++ IDC": CppIdc(s),
    }
    for runner in contestants.values():  # warm-up (first-call costs)
        runner.run()
    walls = {k: [] for k in contestants}
    results = {}
    for _ in range(runs):  # interleaved, so that machine load affects all alike
        for key, runner in contestants.items():
            results[key] = runner.run()
            walls[key].append(results[key][0])
    evals = {k: python_evaluations(r) for k, r in contestants.items()}
    ratios = {k: [a / b for a, b in zip(walls[k], walls["C++ IDC"])] for k in ("ours", "before")}

    print(f"\n== {name}: {scenario_name} {' '.join(overrides)}  ({s.sim_time:g} s simulated, "
          f"{s.simulator.integration_scheme} accuracy {s.simulator.accuracy:g}, {runs} pairs)")
    print(f"{'diagram':10s} {'median wall (s)':>15s} {'steps':>6s} {'Python evals/sim s':>19s} "
          f"{'max tip err (mm)':>17s} {'ratio to C++ (median, min-max)':>32s}")
    for key in contestants:
        wall, err, steps = results[key]
        ratio = ""
        if key in ratios:
            r = ratios[key]
            ratio = f"{statistics.median(r):6.2f}x ({min(r):.2f}-{max(r):.2f})"
        print(f"{key:10s} {statistics.median(walls[key]):15.3f} {steps:6d} {evals[key] / s.sim_time:19.1f} "
              f"{err * 1e3:17.3f} {ratio:>32s}")
    print(f"target: ours <= {target:.1f}x the C++ IDC" + (" (moonshot 0.7x)" if name == "fig4" else ""))
    return statistics.median(ratios["ours"])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=5, help="pairs per case (>= 5 for the reported median)")
    ap.add_argument("--case", action="append", choices=sorted(CASES), help="default: all")
    args = ap.parse_args(argv)
    if args.runs < 1:
        raise SystemExit(f"--runs must be >= 1, got {args.runs}")
    for name in args.case or list(CASES):
        bench_case(name, args.runs)


if __name__ == "__main__":
    main()
