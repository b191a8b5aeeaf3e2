"""The closed-loop diagram of a scenario, and running it.

::

    QuinticTrajectorySource ──tip_state [x_d; ẋ_d]──▶ reference ──desired_state──┐
                                                (OrbitAngleReference or       │
                                                 ResolvedRateReference)       ▼
    plant (MultibodyPlant, continuous) ──state──▶ GainUpdater ──gains──▶ ModalController
          ▲                               └──────────────────────────────▶     │
          └────────────────────────────── actuation ◀──── torque ─────────────┘

The GainUpdater evaluates M(θ) on its own plant (the controller's model), whose
payload mass is set independently of the simulated plant's.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from diagrams.arm import EFFORT_LIMIT_NM
from diagrams.kinematics import forward_kinematics
from diagrams.model import add_arm_with_scene_graph, make_plant, set_payload_mass
from diagrams.scenario import Scenario, validate
from diagrams.systems import (
    GainUpdater,
    ModalController,
    OrbitAngleReference,
    QuinticTrajectorySource,
    ResolvedRateReference,
)

__all__ = ["ArmDiagram", "SimulationResult", "build_diagram", "simulate"]


@dataclass
class ArmDiagram:
    """A built diagram and handles to its parts."""

    diagram: object
    plant: object
    scene_graph: object
    controller_plant: object
    source: QuinticTrajectorySource
    reference: object
    gain_updater: GainUpdater
    controller: object
    loggers: dict
    scenario: Scenario
    q_start: np.ndarray

    def create_context(self):
        """A root context with the scenario's initial state and payload set."""
        context = self.diagram.CreateDefaultContext()
        self.set_initial_conditions(context)
        return context

    def set_initial_conditions(self, context) -> None:
        plant_context = self.plant.GetMyMutableContextFromRoot(context)
        self.plant.SetPositions(plant_context, self.q_start)
        self.plant.SetVelocities(plant_context, np.zeros(4))
        set_payload_mass(self.plant, plant_context, self.scenario.payload_mass_kg)
        upd_context = self.gain_updater.GetMyMutableContextFromRoot(context)
        self.gain_updater.set_model_payload_mass(upd_context, self.scenario.controller_payload_mass_kg)


def build_diagram(scenario: Scenario, meshcat=None, log_gains: bool = False) -> ArmDiagram:
    """Build the closed-loop diagram of ``scenario``.

    Parameters
    ----------
    scenario : Scenario
        Validated again here.
    meshcat : pydrake.geometry.Meshcat, optional
        If given, the arm is drawn in it.
    log_gains : bool
        Also log the held gain vector (32 values per sample).
    """
    validate(scenario)
    builder = DiagramBuilder()
    plant, scene_graph = add_arm_with_scene_graph(builder, time_step=0.0, joint_limits_rad=scenario.joint_limits_rad)
    plant.set_name("plant")
    controller_plant = make_plant()  # the controller's own model, not in the diagram

    source = builder.AddNamedSystem(
        "quintic_source", QuinticTrajectorySource(scenario.start, scenario.goal, scenario.duration_s)
    )
    q_start = scenario.start_configuration()
    r = scenario.redundancy
    if r.scheme == "orbit_angle":
        reference = builder.AddNamedSystem(
            "orbit_angle_reference", OrbitAngleReference(q_start, r.orbit_angle_rad, r.elbow, r.shoulder)
        )
    else:
        reference = builder.AddNamedSystem("resolved_rate_reference", ResolvedRateReference(q_start))
    builder.Connect(source.GetOutputPort("tip_state"), reference.GetInputPort("tip_state"))

    g = scenario.gain_update
    updater = builder.AddNamedSystem(
        "gain_updater",
        GainUpdater(
            controller_plant,
            scenario.poles,
            mode=g.mode,
            period_s=g.period_s,
            threshold_deg=g.threshold_deg,
            check_period_s=g.check_period_s,
            model_payload_mass_kg=scenario.controller_payload_mass_kg,
        ),
    )
    controller = builder.AddNamedSystem("modal_controller", ModalController())
    builder.Connect(plant.get_state_output_port(), updater.GetInputPort("measured_state"))
    builder.Connect(plant.get_state_output_port(), controller.GetInputPort("measured_state"))
    builder.Connect(reference.GetOutputPort("desired_state"), controller.GetInputPort("desired_state"))
    builder.Connect(updater.GetOutputPort("gains"), controller.GetInputPort("gains"))
    builder.Connect(controller.GetOutputPort("torque"), plant.get_actuation_input_port())

    period = scenario.log_period_s
    loggers = {
        "state": LogVectorOutput(plant.get_state_output_port(), builder, period),
        "torque": LogVectorOutput(controller.GetOutputPort("torque"), builder, period),
        "tip_desired": LogVectorOutput(source.GetOutputPort("tip_state"), builder, period),
        "desired_state": LogVectorOutput(reference.GetOutputPort("desired_state"), builder, period),
    }
    if log_gains:
        loggers["gains"] = LogVectorOutput(updater.GetOutputPort("gains"), builder, period)
    for name, logger in loggers.items():
        logger.set_name(f"log_{name}")

    if meshcat is not None:
        from pydrake.geometry import MeshcatVisualizer

        MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat)

    diagram = builder.Build()
    diagram.set_name("redundant_arm_modal_control")
    return ArmDiagram(
        diagram, plant, scene_graph, controller_plant, source, reference, updater, controller, loggers, scenario, q_start
    )


@dataclass
class SimulationResult:
    """Logged signals of one run (samples every ``log_period_s``)."""

    t: np.ndarray  #: (k,) s
    q: np.ndarray  #: (k, 4) rad
    v: np.ndarray  #: (k, 4) rad/s
    tau: np.ndarray  #: (k, 4) Nm, commanded (= applied below the 200 Nm limit; no motor dynamics)
    tip: np.ndarray  #: (k, 3) m, FK of q
    tip_desired: np.ndarray  #: (k, 3) m
    q_desired: np.ndarray  #: (k, 4) rad
    v_desired: np.ndarray  #: (k, 4) rad/s
    gain_update_times: np.ndarray  #: s; empty in continuous mode
    gain_updates: int  #: updates (continuous mode: derivative evaluations, see summary())
    sim_time_s: float
    wall_time_s: float
    goal: np.ndarray = field(default_factory=lambda: np.zeros(3))
    integrator_steps: int = 0
    gains: np.ndarray | None = None  #: (k, 32) held gains, if logged (see diagrams.modal.gains_from_vector)

    @property
    def saturated(self) -> bool:
        """True if a commanded torque exceeded the 200 Nm effort limit, where the
        plant applies the saturated value instead (see :mod:`diagrams.model`)."""
        return bool(np.abs(self.tau).max() > EFFORT_LIMIT_NM)

    def summary(self) -> dict:
        """The ``summary.json`` record."""
        err = np.linalg.norm(self.tip - self.tip_desired, axis=1)
        return {
            "max_abs_torque_Nm": np.abs(self.tau).max(axis=0).tolist(),
            "max_tip_error_m": float(err.max()),
            "final_tip_error_m": float(np.linalg.norm(self.tip[-1] - self.goal)),
            "final_joint_angles_rad": self.q[-1].tolist(),
            "gain_updates": int(self.gain_updates),
            "sim_time_s": float(self.sim_time_s),
            "wall_time_s": float(self.wall_time_s),
        }

    def save_npz(self, path) -> None:
        np.savez(
            path,
            t=self.t,
            q=self.q,
            v=self.v,
            tau=self.tau,
            tip=self.tip,
            tip_desired=self.tip_desired,
            q_desired=self.q_desired,
            v_desired=self.v_desired,
            gain_update_times=self.gain_update_times,
        )


def simulate(
    scenario: Scenario,
    progress=None,
    meshcat=None,
    chunks: int = 20,
    diagram: ArmDiagram | None = None,
    log_gains: bool = False,
):
    """Run ``scenario`` and return its :class:`SimulationResult`.

    Parameters
    ----------
    scenario : Scenario
    progress : callable(fraction: float, sim_time_s: float), optional
        Called ``chunks`` times as the simulation advances (no per-step cost).
    meshcat : Meshcat, optional
        Draw the arm; the run is recorded for replay.
    chunks : int
        Number of progress reports.
    diagram : ArmDiagram, optional
        A diagram already built for this scenario.
    log_gains : bool
        Log the held gains into ``SimulationResult.gains`` (ignored if
        ``diagram`` is given; build it with ``log_gains=True`` instead).
    """
    arm = diagram or build_diagram(scenario, meshcat=meshcat, log_gains=log_gains)
    context = arm.create_context()
    simulator = Simulator(arm.diagram, context)
    ApplySimulatorConfig(scenario.simulator, simulator)
    visualizer = None
    if meshcat is not None:
        from pydrake.geometry import MeshcatVisualizer

        for sys in arm.diagram.GetSystems():
            if isinstance(sys, MeshcatVisualizer):
                visualizer = sys
        if visualizer is not None:
            visualizer.StartRecording(set_transforms_while_recording=True)

    t_end = scenario.sim_time
    wall0 = time.perf_counter()
    simulator.Initialize()
    chunks = max(1, int(chunks))
    for k in range(1, chunks + 1):
        simulator.AdvanceTo(t_end * k / chunks)
        if progress is not None:
            progress(k / chunks, context.get_time())
    # Handle the events due exactly at t_end (a gain update at a multiple of the
    # period), so that the count includes every update at t <= t_end.
    simulator.AdvancePendingEvents()
    wall = time.perf_counter() - wall0
    if visualizer is not None:
        visualizer.StopRecording()
        visualizer.PublishRecording()

    logs = {name: logger.FindLog(context) for name, logger in arm.loggers.items()}
    t = logs["state"].sample_times()
    x = logs["state"].data().T
    q, v = x[:, :4], x[:, 4:]
    xd = logs["desired_state"].data().T
    upd_ctx = arm.gain_updater.GetMyContextFromRoot(context)
    if arm.gain_updater.mode.value == "continuous":
        times = np.zeros(0)
        count = simulator.get_integrator().get_num_derivative_evaluations()
    else:
        times = arm.gain_updater.update_times(upd_ctx)
        count = arm.gain_updater.update_count(upd_ctx)
    result = SimulationResult(
        t=t,
        q=q,
        v=v,
        tau=logs["torque"].data().T,
        tip=forward_kinematics(q),
        tip_desired=logs["tip_desired"].data()[:3].T,
        q_desired=xd[:, :4],
        v_desired=xd[:, 4:],
        gain_update_times=times,
        gain_updates=int(count),
        sim_time_s=float(context.get_time()),
        wall_time_s=wall,
        goal=np.asarray(scenario.goal, float),
        integrator_steps=simulator.get_num_steps_taken(),
        gains=logs["gains"].data().T if "gains" in logs else None,
    )
    if not (np.all(np.isfinite(result.q)) and np.all(np.isfinite(result.tau))):
        raise FloatingPointError("the simulation produced non-finite states or torques")
    if not math.isclose(result.sim_time_s, t_end, rel_tol=0, abs_tol=1e-9):
        raise RuntimeError(f"simulation stopped at {result.sim_time_s} s, expected {t_end} s")
    return result
