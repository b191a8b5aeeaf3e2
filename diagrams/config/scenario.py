"""Scenarios: typed YAML dataclasses describing one simulation of the paper's kind.

A scenario is loaded with ``pydrake.common.yaml.yaml_load_typed`` into
:class:`Scenario`.  Before that, the YAML is walked against the schema so that
an unknown key or a value of the wrong type is reported with its full field
path (``gain_update.period_s``); after it, :func:`validate` checks ranges and
the geometry of the path (reachable, inside the region where the chosen orbit
angle is feasible, away from singularities), naming the first bad point.

The paper's runs ship as named scenarios in ``diagrams/scenarios/*.yaml``::

    fig4         θ3 = 0, all poles at 2.4 rad/s, T = 10 s, 20 s simulated
    fig5         as fig4, with the pseudo-inverse (eq. 15) instead of θ3 = 0
    payload_T10  as fig4, with a 100 kg payload (modelled)
    fig6         100 kg payload, T = 20 s, poles at 1.2 rad/s, 40 s simulated
    pick_and_place  a task (diagrams.planning.task_path): to a pick point, carry 100 kg to a
                 place point, return; every duration auto

and one of the full 7-DOF arm (``arm: full``, :mod:`diagrams.simulation.seven_dof_diagram`)::

    full_move_and_turn  a 10 kg box moved 1.65 m and turned 1.69 rad, T = 10 s
    fig4_obstacle  the Fig. 4 path with a sphere that θ3 = 0 hits, θ3(t) planned
                 around it (redundancy.scheme planned_orbit, diagrams.planning.orbit_planning)

All of them use the branch θ4 < 0 (``elbow: -1``) with +√D (``shoulder: 1``),
ζ = 1 and gain updates every 0.25 s.
"""

# No "from __future__ import annotations": pydrake.common.yaml reads the
# dataclass field types, which that import would turn into strings.
import copy
import copyreg
import dataclasses
import functools
import math
import os
import typing
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_dump, yaml_load, yaml_load_typed
from pydrake.systems.analysis import SimulatorConfig

from diagrams.arm.parameters import MAX_PAYLOAD_KG
from diagrams.arm.kinematics import OrbitLimitError, UnreachableError, inverse_kinematics, orbit_angle_limits
from diagrams.control.modal import ModalPoles

__all__ = [
    "BoxConfig",
    "ControllerConfig",
    "FrictionConfig",
    "WallConfig",
    "CylinderConfig",
    "ElbowPlaneConfig",
    "LOG_SOURCES",
    "ObstacleConfig",
    "SphereConfig",
    "TaskSegment",
    "GainUpdateConfig",
    "DcMotorConfig",
    "MotorConfig",
    "SensorConfig",
    "ModalPole",
    "RedundancyConfig",
    "Scenario",
    "ScenarioError",
    "apply_overrides",
    "list_scenarios",
    "is_file_reference",
    "load_scenario",
    "read_scenario_source",
    "scenario_from_yaml",
    "scenario_to_yaml",
    "validate",
]

#: The integrator settings the paper's scenarios use unless told otherwise.
DEFAULT_SIMULATOR = dict(
    integration_scheme="runge_kutta3",
    max_step_size=0.05,
    accuracy=1e-6,
    use_error_control=True,
)

#: Where the logged samples come from (``Scenario.log_at``).
LOG_SOURCES = ("clock", "steps")

_INTEGRATORS = (
    "bogacki_shampine3",
    "explicit_euler",
    "implicit_euler",
    "radau1",
    "radau3",
    "runge_kutta2",
    "runge_kutta3",
    "runge_kutta5",
    "semi_explicit_euler",
    "velocity_implicit_euler",
)


class ScenarioError(ValueError):
    """A scenario field is unknown, of the wrong type or out of range."""


@dataclass
class GainUpdateConfig:
    """When the modal gains are recomputed (paper: "Reducing Control Computation")."""

    # periodic | pitch_angle | continuous
    mode: str = "periodic"
    # Update period in periodic mode (s); the paper's simulations use 0.25 s.
    period_s: float = 0.25
    # In pitch_angle mode, update once θ2 or θ4 has turned this far since the
    # last update (deg); the paper's criterion is 5°.
    threshold_deg: float = 5.0
    # In pitch_angle mode, how often the pitch angles are checked (s).
    check_period_s: float = 0.01


@dataclass
class SphereConfig:
    """A sphere obstacle."""

    # Centre in the world (m).
    center: typing.List[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Radius (m), > 0.
    radius: float = 0.1


@dataclass
class BoxConfig:
    """A box obstacle."""

    # Centre in the world (m).
    center: typing.List[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Edge lengths along the box's own x, y, z (m), each > 0.
    size: typing.List[float] = field(default_factory=lambda: [0.1, 0.1, 0.1])
    # Orientation as Drake's RollPitchYaw (rad).
    rpy: typing.List[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])


@dataclass
class CylinderConfig:
    """A cylinder obstacle, its axis along its own z."""

    # Centre in the world (m).
    center: typing.List[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Radius (m), > 0.
    radius: float = 0.1
    # Length along the axis (m), > 0.
    length: float = 0.1
    # Orientation as Drake's RollPitchYaw (rad).
    rpy: typing.List[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])


@dataclass
class ObstacleConfig:
    """One obstacle: exactly one of sphere, box or cylinder."""

    sphere: typing.Optional[SphereConfig] = None
    box: typing.Optional[BoxConfig] = None
    cylinder: typing.Optional[CylinderConfig] = None

    @property
    def shape(self):
        """(kind, config) of the one shape given."""
        for kind in ("sphere", "box", "cylinder"):
            value = getattr(self, kind)
            if value is not None:
                return kind, value
        raise ValueError("an obstacle needs one of sphere, box or cylinder")


@dataclass
class ControllerConfig:
    """How the modal controller is implemented: continuous (the paper's) or sampled."""

    # Sample rate of a digital controller (Hz): the torque is computed from the
    # state and reference sampled at this rate and held (zero-order hold); null
    # is the paper's continuous controller.
    rate_hz: typing.Optional[float] = None
    # Computation delay of the digital controller, in samples (needs rate_hz).
    delay_samples: int = 0


@dataclass
class SensorConfig:
    """What the controller and the gain updater measure (diagrams.control.sensor_model).

    The defaults are the paper's ideal sensor (the true state).  Otherwise the
    state is sampled on the controller's clock (``controller.rate_hz``), or, for
    the continuous controller, every ``sample_period_s`` and held.
    """

    # Encoder counts per joint revolution; θ is rounded to the nearest count
    # (resolution 2π / counts rad).  null: no quantisation.
    counts_per_rev: typing.Optional[int] = None
    # Standard deviation of the Gaussian noise added to the measured θ (rad).
    angle_noise_std_rad: float = 0.0
    # Standard deviation of the Gaussian noise added to the measured θ̇ (rad/s).
    rate_noise_std_rad_s: float = 0.0
    # Seed of the noise: the same seed gives the same noise.
    seed: int = 0
    # tachometer (θ̇ measured directly: true θ̇ + noise) | encoder_difference
    # (θ̇ = backward difference of the measured, quantised θ over one sample, + noise).
    rate_source: str = "tachometer"
    # Sample period (s) of the sensor when controller.rate_hz is null; with
    # rate_hz the sensor samples on the controller's clock and this is unused.
    sample_period_s: float = 0.001


@dataclass
class DcMotorConfig:
    """A geared, current-controlled DC joint motor (motor.model: dc; diagrams.control.dc_motor).

    Defaults: a frameless brushless motor of about 2 Nm peak through a 100:1
    harmonic drive, the usual build of a 200 Nm space joint (see the README).
    The same values are used on every joint.
    """

    # Armature inductance L (H).
    inductance_H: float = 1.0e-3
    # Armature resistance R (Ω).
    resistance_ohm: float = 1.0
    # Motor torque constant k_t (Nm/A), at the motor shaft.
    torque_constant_Nm_A: float = 0.2
    # Back-EMF constant k_e (V s/rad), at the motor shaft (equal to k_t in SI for an ideal motor).
    back_emf_V_s_rad: float = 0.2
    # Gear ratio N (motor turns per joint turn), >= 1.
    gear_ratio: float = 100.0
    # Rotor inertia J_m (kg m²), at the motor shaft; the joint sees N² J_m.
    rotor_inertia_kg_m2: float = 1.0e-4
    # Bandwidth of the PI current loop (Hz): its zero cancels the armature pole
    # R/L, so the torque follows the command as 1 / (1 + s / (2π f)).
    current_bandwidth_hz: float = 1000.0
    # Whether the controller's model of M includes the reflected rotor inertia N² J_m.
    model_rotor_inertia: bool = True


@dataclass
class MotorConfig:
    """The joint drives between the commanded and the applied torque."""

    # none (the paper's ideal actuator: applied = commanded) | first_order (a
    # torque lag of time constant 1 / (2π bandwidth_hz) on every joint) | dc
    # (a geared DC motor with a PI current loop, parameters in motor.dc).
    model: str = "none"
    # Bandwidth of the first_order drive (Hz).
    bandwidth_hz: float = 20.0
    # Parameters of the dc drive (used when model is dc).
    dc: DcMotorConfig = field(default_factory=DcMotorConfig)


@dataclass
class FrictionConfig:
    """Joint friction of the simulated arm, F_i = b_i θ̇_i + F_c,i tanh(θ̇_i / v_s) (diagrams.control.friction)."""

    # Viscous coefficients b (Nm·s/rad), each >= 0: one number for every joint, or one per joint.
    viscous_Nm_s_rad: typing.List[float] = field(default_factory=lambda: [0.0])
    # Coulomb levels F_c (Nm), each >= 0: one number for every joint, or one per joint.
    coulomb_Nm: typing.List[float] = field(default_factory=lambda: [0.0])
    # Smoothing velocity v_s of the Coulomb sign (rad/s), > 0.
    smoothing_velocity_rad_s: float = 1.0e-4


@dataclass
class WallConfig:
    """A wall the tip touches (diagrams.control.wall): the solid side is (x - point)·normal < 0."""

    # A point of the wall plane (m).
    point: typing.List[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Normal into free space (normalised; not zero).
    normal: typing.List[float] = field(default_factory=lambda: [0.0, 0.0, 1.0])
    # Point-contact stiffness of the wall-tip pair (N/m), > 0.
    stiffness_N_m: float = 1.0e5
    # Hunt-Crossley dissipation (s/m), >= 0.
    dissipation_s_m: float = 1.0
    # Coulomb friction coefficient (static = dynamic), >= 0.
    friction: float = 0.5
    # Stiction tolerance of the regularised friction (m/s), > 0.
    stiction_tolerance_m_s: float = 3.0e-5
    # The same as the top-level goal_behind_wall_m (give one of the two).
    goal_behind_wall_m: typing.Optional[float] = None


@dataclass
class ElbowPlaneConfig:
    """A plane for the elbow_height objective: the elbow is kept on the normal's side."""

    # A point of the plane (m).
    point: typing.List[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Its normal (any non-zero length); the elbow stays on this side.
    normal: typing.List[float] = field(default_factory=lambda: [0.0, 0.0, 1.0])


@dataclass
class RedundancyConfig:
    """How the redundant degree of freedom is resolved along the tip path."""

    # orbit_angle (θ3 held, closed form) | pseudo_inverse (resolved rate, eq. 15)
    # | planned_orbit (θ3(s) planned along the path, diagrams.planning.orbit_planning)
    # | damped_least_squares (resolved rate, damped near singularities) |
    # null_space (resolved rate plus gradient projection of `objective`);
    # see diagrams.planning.resolved_rate.
    scheme: str = "orbit_angle"
    # θ3 held by the orbit_angle scheme (rad); damped_least_squares and
    # null_space start from it.
    orbit_angle_rad: float = 0.0
    # Branch of the IK tree: sign of θ4 (+1 elbow up, -1 elbow down).  The
    # pseudo_inverse scheme starts from this branch's IK at θ3 = 0.
    elbow: int = -1
    # Branch of the IK tree: sign in front of √D (+1 or -1).
    shoulder: int = 1
    # Full arm only: wrist branch, the sign of sin θ6 (+1 or -1).
    wrist: int = 1
    # What the redundancy serves (diagrams.planning.objectives); null: the scheme's
    # default (objective_name).  planned_orbit maximises it along the path:
    # clearance | stiffness | joint_centering | elbow_height; null_space climbs
    # its gradient: joint_centering (needs joint_limits_rad) | elbow_height
    # (with arm: full, elbow_height only, and the default).
    objective: typing.Optional[str] = None
    # planned_orbit: required link–obstacle clearance (m) whenever there are
    # obstacles, whatever the objective.
    clearance_margin_m: float = 0.05
    # planned_orbit: bound on |θ̇3| (rad/s).
    max_orbit_rate_rad_s: float = 0.5
    # planned_orbit, objective stiffness: the direction n of nᵀ K n (eq. 13).
    stiffness_direction: typing.List[float] = field(default_factory=lambda: [0.0, 0.0, 1.0])
    # planned_orbit, objective elbow_height: {point, normal} (m); the elbow
    # is kept on the normal's side and its distance from the plane maximised.
    elbow_plane: typing.Optional[ElbowPlaneConfig] = None
    # damped_least_squares: λ_max, the damping at a singularity (m/rad); joint
    # rates stay below |ẋ| / (2 λ_max) there.
    dls_damping_max_m_rad: float = 0.1
    # damped_least_squares: ε, no damping where the smallest singular value of
    # the tip Jacobian is >= ε (m/rad; with arm: full, of the 6×7 pose Jacobian).
    dls_singular_threshold_m_rad: float = 0.1
    # damped_least_squares: tip-error feedback per unit path fraction, which
    # brings the tip back onto the path after a singularity (0: open loop);
    # with arm: full the pose error (position and rotation vector) is fed back.
    dls_path_gain: float = 10.0
    # null_space: the gain k of the null-space term (rad² per unit path fraction).
    null_space_gain: float = 1.0

    @property
    def objective_name(self) -> str:
        """``objective``, or when it is null the scheme's default: ``clearance``
        for planned_orbit, ``joint_centering`` for the others (null_space)."""
        if self.objective is not None:
            return self.objective
        return "clearance" if self.scheme == "planned_orbit" else "joint_centering"


@dataclass
class ModalPole:
    """One closed-loop pole pair (ω, ζ) for one mode."""

    # Natural frequency (rad/s), > 0.
    omega_rad_s: float = 2.4
    # Damping ratio, > 0.
    zeta: float = 1.0


@dataclass
class TaskSegment:
    """One move of a task (diagrams.planning.task_path): to ``goal``, then a hold of ``dwell_s``."""

    # Fields whose YAML value may be the string auto (read as null).
    AUTO_FIELDS: typing.ClassVar[tuple] = ("duration_s",)

    # Tip goal of this move (m); it starts where the previous one ended (the
    # first at the scenario's start).
    goal: typing.List[float] = field(default_factory=list)
    # Payload held during this move and its dwell (kg), in [0, 100]; it
    # attaches or detaches at the segment's start.
    payload_mass_kg: float = 0.0
    # Duration T of this move (s), or auto (also null or omitted): T and ω by
    # the paper's procedure for this move and payload (diagrams.studies.move_planning).
    duration_s: typing.Optional[float] = None
    # Hold at the goal after the move (s), >= 0.
    dwell_s: float = 0.0


def _default_simulator() -> SimulatorConfig:
    return SimulatorConfig(**DEFAULT_SIMULATOR)


def _simulator_config(fields: dict) -> SimulatorConfig:
    return SimulatorConfig(**fields)


def _reduce_simulator_config(config: SimulatorConfig):
    """Pickle a ``SimulatorConfig`` (pydrake's binding cannot) by its serialised fields.

    Registered with :mod:`copyreg`, so that a :class:`Scenario` can be sent to
    a Dask worker as an object, not only as YAML text (``Sample.scenario``,
    :mod:`diagrams.studies.sweeps`).
    """
    return _simulator_config, ({f.name: getattr(config, f.name) for f in SimulatorConfig.__fields__},)


copyreg.pickle(SimulatorConfig, _reduce_simulator_config)


@dataclass
class Scenario:
    """One point-to-point manoeuvre of the arm under modal control."""

    # Free text shown in reports.
    description: str = ""
    # Tip start x_i (m); the paper's: (-0.8, 1.0, 0.6).
    start: typing.List[float] = field(default_factory=lambda: [-0.8, 1.0, 0.6])
    # Tip goal x_f (m); the paper's: (0.6, 1.2, -0.8).
    goal: typing.List[float] = field(default_factory=lambda: [0.6, 1.2, -0.8])
    # Manoeuvre duration T of the quintic path, eq. (14) (s).
    duration_s: float = 10.0
    # Simulated time (s); null means 2 T.  Must be >= duration_s unless
    # allow_truncated_run is true.
    sim_time_s: typing.Optional[float] = None
    # Allow sim_time_s < duration_s: the run stops before the path ends, so
    # its final tip error is not a tracking result.
    allow_truncated_run: bool = False
    # Equal-pole natural frequency ω (rad/s), used when modal_poles is empty.
    omega_rad_s: float = 2.4
    # Equal-pole damping ratio ζ (the paper gives none; project choice 1).
    zeta: float = 1.0
    # Per-mode poles, in order of increasing modal inertia; empty (the
    # default) means every mode at (omega_rad_s, zeta), the eq. (11) fast path.
    modal_poles: typing.List[ModalPole] = field(default_factory=list)
    # When the gains are recomputed.
    gain_update: GainUpdateConfig = field(default_factory=GainUpdateConfig)
    # How the redundancy is resolved.
    redundancy: RedundancyConfig = field(default_factory=RedundancyConfig)
    # Obstacles, kinematic (the arm is not stopped by them): each
    # {sphere: {center, radius}}, {box: {center, size, rpy}} or
    # {cylinder: {center, radius, length, rpy}} (m, rad).  They are drawn in
    # Meshcat, and summary.json reports the arm's clearance to them.
    obstacles: typing.List[ObstacleConfig] = field(default_factory=list)
    # The controller's implementation (continuous, or sampled with a delay).
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    # The joint drives.
    motor: MotorConfig = field(default_factory=MotorConfig)
    # Joint friction in the simulated plant; null is the paper's frictionless arm.
    friction: typing.Optional[FrictionConfig] = None
    # A wall with compliant contact at the tip; null is no wall (no contact geometry).
    wall: typing.Optional[WallConfig] = None
    # Command the goal this far behind the wall (m): goal = wall.point - d n,
    # replacing 'goal'; needs a wall.
    goal_behind_wall_m: typing.Optional[float] = None
    # What the controller measures: encoder quantisation and seeded noise.
    sensor: SensorConfig = field(default_factory=SensorConfig)
    # Joint position limits: null (the paper's case) or one [lo, hi] pair (rad)
    # per joint θ1..θ4; a joint is within them when some 2π-equivalent of its
    # angle is in [lo, hi] (diagrams.arm.feasibility).  The plant carries them.
    # (builtin list[...]: pydrake's yaml cannot build Optional[typing.List].)
    joint_limits_rad: typing.Optional[list[list[float]]] = None
    # Point payload at the tip of the simulated arm (kg), in [0, 100].
    payload_mass_kg: float = 0.0
    # Whether the controller's model of M includes the payload.
    model_payload: bool = True
    # Relative error e of the controller's payload model: it models (1 + e)·m
    # for a held payload m (robustness studies), e in [-1, 1]; 0 is exact.
    controller_payload_error: float = 0.0
    # A task: moves run one after another in one simulation (diagrams.planning.task_path).
    # Empty (the default) is the single move start -> goal; with a task,
    # goal, duration_s, payload_mass_kg and sim_time_s must be left at their
    # defaults (each segment gives its own; the run lasts the task).
    task: typing.List[TaskSegment] = field(default_factory=list)
    # positioning (the paper's 4-DOF arm) | full (the 7-DOF arm with its
    # spherical wrist: start and goal are then the tool frame's position, as
    # `ik --arm full --tip`, and the payload is a rigid body at the tool frame;
    # see diagrams.simulation.seven_dof_diagram).
    arm: str = "positioning"
    # Full arm only: tool-frame orientation at start and goal, Drake
    # RollPitchYaw (rad); null means [0, 0, 0].  The path turns along the
    # geodesic between them with the s(t) of eq. (14).
    start_rpy: typing.Optional[list[float]] = None
    goal_rpy: typing.Optional[list[float]] = None
    # Full arm only: the payload's moments of inertia [Ixx, Iyy, Izz] about its
    # centre of mass, along the tool axes (kg m²); null means [0, 0, 0].
    payload_inertia_kg_m2: typing.Optional[list[float]] = None
    # Full arm only: the payload's centre of mass along the tool z axis from
    # the tool frame (m).
    payload_offset_m: float = 0.0
    # Period of the logged samples (s).
    log_period_s: float = 0.01
    # Where the logged samples come from (diagrams.simulation.diagram, "Full-resolution
    # summaries"): clock (a fixed clock of 10 ms, or a finer log_period_s, which
    # also ends an integrator step at every tick) | steps (every integrator
    # step's end, the steps chosen by error control alone: fewer steps and a
    # faster run, whose summary differs from clock's within the integrator's
    # accuracy; sweeps use it by default).
    log_at: str = "clock"
    # Integrator settings (Drake's SimulatorConfig).
    simulator: SimulatorConfig = field(default_factory=_default_simulator)

    # ------------------------------------------------------------------ #
    @property
    def sim_time(self) -> float:
        """Simulated time (s): ``sim_time_s``, or 2 T when it is null.

        With a ``task``: the task's time Σ (T_k + dwell_k), exact when no
        duration is ``auto`` and otherwise a lower bound, each ``auto`` move
        counted at the tip-speed rule's shortest T (what the work bounds of
        :mod:`diagrams.simulation.preflight` need; :func:`diagrams.planning.task_path.resolve_task`
        gives the exact time).
        """
        if self.task:
            from diagrams.planning.task_path import task_time_lower_bound_s

            return task_time_lower_bound_s(self)
        return 2.0 * self.duration_s if self.sim_time_s is None else float(self.sim_time_s)

    @property
    def poles(self) -> ModalPoles:
        """The assigned poles as :class:`~diagrams.control.modal.ModalPoles`."""
        if self.modal_poles:
            return ModalPoles(tuple(p.omega_rad_s for p in self.modal_poles), tuple(p.zeta for p in self.modal_poles))
        return ModalPoles.equal(self.omega_rad_s, self.zeta, n=self.num_joints)

    @property
    def num_joints(self) -> int:
        """n, the joint count of the scenario's arm (one modal pole pair per joint)."""
        from diagrams.arm.parameters import JOINT_NAMES
        from diagrams.arm.seven_dof.geometry import FULL_JOINT_NAMES

        return len(FULL_JOINT_NAMES) if self.arm == "full" else len(JOINT_NAMES)

    @property
    def controller_payload_mass_kg(self) -> float:
        """The payload mass in the controller's model (kg)."""
        return self.payload_mass_kg * (1.0 + self.controller_payload_error) if self.model_payload else 0.0

    def start_configuration(self) -> np.ndarray:
        """IK of the start point on the scenario's branch (θ3 = orbit angle, 0
        for the pseudo-inverse scheme, or the plan's θ3(0) for planned_orbit);
        for ``arm: full`` the full-pose IK of the start pose
        (:func:`diagrams.planning.seven_dof.pose_reference.full_start_configuration`)."""
        r = self.redundancy
        if self.arm == "full":
            from diagrams.planning.seven_dof.pose_reference import full_start_configuration

            return full_start_configuration(self)
        if r.scheme == "planned_orbit":
            theta3 = float(self.orbit_plan().theta3(0.0)[0])
        else:
            theta3 = 0.0 if r.scheme == "pseudo_inverse" else r.orbit_angle_rad
        return inverse_kinematics(self.start, theta3, r.elbow, r.shoulder)

    def orbit_plan(self):
        """The planned θ3(s) of the planned_orbit scheme (computed once; diagrams.planning.orbit_planning)."""
        from diagrams.planning.orbit_planning import plan_for_scenario

        return plan_for_scenario(self)


# --------------------------------------------------------------------------- #
# Schema walk: unknown keys and wrong types, named by their field path
# --------------------------------------------------------------------------- #
def _is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _simulator_fields() -> dict:
    return {f.name: f.type for f in SimulatorConfig.__fields__}


def _check_against(schema, data, path: str) -> dict:
    """Walk ``data`` against ``schema``; return it with numeric strings made floats."""
    if dataclasses.is_dataclass(schema):
        hints = typing.get_type_hints(schema)
        fields = {f.name: hints[f.name] for f in dataclasses.fields(schema)}
    elif schema is SimulatorConfig:
        fields = _simulator_fields()
    else:  # pragma: no cover - only called on the two kinds above
        raise TypeError(schema)
    where = f"'{path}'" if path else "the scenario"
    if not isinstance(data, dict):
        raise ScenarioError(f"{where} must be a mapping of fields, got {data!r}")
    out = {}
    auto = getattr(schema, "AUTO_FIELDS", ())
    for key, value in data.items():
        if key not in fields:
            allowed = ", ".join(fields)
            raise ScenarioError(f"unknown scenario field '{path + '.' if path else ''}{key}'; allowed: {allowed}")
        where_key = f"{path}.{key}" if path else key
        if key in auto and isinstance(value, str):
            if value.strip() == "auto":
                out[key] = None
                continue
            try:
                float(value)
            except ValueError:
                raise ScenarioError(f"scenario field '{where_key}' must be a number or auto, got {value!r}") from None
        out[key] = _check_value(fields[key], value, where_key)
    return out


#: List fields where one number means "the same for every joint".
_NUMBER_OR_LIST = ("friction.viscous_Nm_s_rad", "friction.coulomb_Nm")


def _check_value(tp, value, path: str):
    if path in _NUMBER_OR_LIST and (_is_number(value) or isinstance(value, str)):
        value = [value]
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin is typing.Union and type(None) in args:
        if value is None:
            return None
        (tp,) = [a for a in args if a is not type(None)]
        return _check_value(tp, value, path)
    if origin in (list, typing.List):
        if not isinstance(value, list):
            raise ScenarioError(f"scenario field '{path}' must be a list, got {value!r}")
        return [_check_value(args[0], item, f"{path}[{i}]") for i, item in enumerate(value)]
    if dataclasses.is_dataclass(tp) or tp is SimulatorConfig:
        return _check_against(tp, value, path)
    if tp is bool:
        if not isinstance(value, bool):
            raise ScenarioError(f"scenario field '{path}' must be true or false, got {value!r}")
    elif tp is float:
        if isinstance(value, str):
            # YAML 1.1 reads "1e-9" (no dot) as a string; accept it as the number it is.
            try:
                return float(value)
            except ValueError:
                pass
        if not _is_number(value):
            raise ScenarioError(f"scenario field '{path}' must be a number, got {value!r}")
        return float(value)
    elif tp is int:
        if not (isinstance(value, int) and not isinstance(value, bool)):
            raise ScenarioError(f"scenario field '{path}' must be an integer, got {value!r}")
    elif tp is str:
        if not isinstance(value, str):
            raise ScenarioError(f"scenario field '{path}' must be a string, got {value!r}")
    return value


# --------------------------------------------------------------------------- #
# Loading
# --------------------------------------------------------------------------- #
def _scenario_dir():
    return resources.files("diagrams.scenarios")


def list_scenarios() -> typing.List[str]:
    """Names of the scenarios shipped with the package."""
    return sorted(p.name[:-5] for p in _scenario_dir().iterdir() if p.name.endswith(".yaml"))


def is_file_reference(name_or_file: str) -> bool:
    """The one rule that tells a file from a shipped scenario's name.

    An argument that contains a path separator (``/``) or ends in ``.yaml`` or
    ``.yml`` is a file path; any other is the name of a shipped scenario.  So
    ``fig5`` is always the shipped scenario, even beside a file or folder of
    that name, and a file without a suffix is given as ``./fig5``.
    """
    text = str(name_or_file)
    seps = [os.sep] + ([os.altsep] if os.altsep else [])
    return any(sep in text for sep in seps) or text.endswith((".yaml", ".yml"))


@dataclass(frozen=True)
class ScenarioSource:
    """Where a scenario came from: a shipped name, or a file (absolute path)."""

    name: str  #: the shipped name, or the file's stem
    kind: str  #: "shipped" or "file"
    location: str  #: the shipped name, or the file's absolute path

    def describe(self) -> str:
        return f"shipped scenario {self.location!r}" if self.kind == "shipped" else f"scenario file {self.location!r}"


def _decode(data: bytes, where: str) -> str:
    if b"\x00" in data:
        raise ScenarioError(f"{where} is not a text file (it holds NUL bytes); a scenario is YAML text")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(
            f"{where} is not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start}); a scenario is YAML text"
        ) from None


def read_scenario_source(name_or_file: str) -> typing.Tuple[ScenarioSource, str]:
    """The source and YAML text of a shipped scenario or a file (see :func:`is_file_reference`)."""
    if is_file_reference(name_or_file):
        path = Path(name_or_file)
        where = f"scenario file {str(name_or_file)!r}"
        if path.is_dir():
            raise ScenarioError(f"{where} is a folder; give a .yaml file")
        if not path.is_file():
            raise ScenarioError(f"{where} does not exist")
        try:
            data = path.read_bytes()
        except OSError as exc:
            raise ScenarioError(f"{where} cannot be read ({exc.strerror or exc})") from None
        return ScenarioSource(path.stem, "file", str(path.resolve())), _decode(data, where)
    name = str(name_or_file)
    ref = _scenario_dir().joinpath(f"{name}.yaml")
    if not name or not ref.is_file():
        raise ScenarioError(
            f"unknown scenario {name!r}; shipped scenarios are {', '.join(list_scenarios())}, "
            "or give a file path (containing '/' or ending in .yaml)"
        )
    return ScenarioSource(name, "shipped", name), _decode(ref.read_bytes(), f"shipped scenario {name!r}")


def _read_yaml_text(name_or_file: str) -> typing.Tuple[str, str]:
    """(name, text) of a named scenario or a YAML file."""
    source, text = read_scenario_source(name_or_file)
    return source.name, text


def _check_yaml_structure(text: str, where: str) -> None:
    """Refuse YAML that does not parse, is not a mapping, or repeats a key."""
    import yaml  # PyYAML composes the node tree, which keeps duplicate keys visible

    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ScenarioError(f"{where}: cannot parse YAML{at}: {problem}") from None
    if root is None:
        return
    if not isinstance(root, yaml.MappingNode):
        kind = "a list" if isinstance(root, yaml.SequenceNode) else f"the value {root.value!r}"
        raise ScenarioError(f"{where} must hold a mapping of scenario fields (key: value), got {kind}")

    def walk(node, path):
        if isinstance(node, yaml.MappingNode):
            seen = {}
            for key, value in node.value:
                k = key.value if isinstance(key, yaml.ScalarNode) else str(key)
                if k in seen:
                    raise ScenarioError(
                        f"{where}: duplicate key '{path + k}' at line {key.start_mark.line + 1} "
                        f"(first at line {seen[k] + 1})"
                    )
                seen[k] = key.start_mark.line
                walk(value, f"{path}{k}.")
        elif isinstance(node, yaml.SequenceNode):
            for i, item in enumerate(node.value):
                walk(item, f"{path[:-1] if path else ''}[{i}].")

    walk(root, "")


def _parse_override(text: str):
    if "=" not in text:
        raise ScenarioError(f"override {text!r} must have the form key=value (e.g. omega_rad_s=3)")
    key, value = text.split("=", 1)
    key = key.strip()
    if not key or any(not part for part in key.split(".")):
        raise ScenarioError(f"override {text!r} has an empty field name")
    try:
        parsed = yaml_load(data=f"value: {value}")["value"] if value.strip() else None
    except Exception as exc:  # the YAML parser's own error types
        raise ScenarioError(f"override {text!r}: cannot parse value {value!r} as YAML ({exc})") from None
    return key, parsed


def apply_overrides(data: dict, overrides) -> dict:
    """Apply ``key=value`` overrides (dotted keys for nested fields) to a YAML mapping."""
    data = dict(data or {})
    for text in overrides or ():
        key, value = _parse_override(text)
        parts = key.split(".")
        node = data
        for i, part in enumerate(parts[:-1]):
            child = node.get(part)
            if child is None:
                child = {}
            elif not isinstance(child, dict):
                raise ScenarioError(f"override {text!r}: '{'.'.join(parts[: i + 1])}' is not a mapping")
            else:
                child = dict(child)
            node[part] = child
            node = child
        node[parts[-1]] = value
    return data


@functools.lru_cache(maxsize=16)
def _parsed_yaml(text: str, where: str):
    """The checked (:func:`_check_yaml_structure`) and loaded YAML mapping of ``text``.

    Cached, because a sweep resolves every sample from the same base text
    (:mod:`diagrams.studies.sweeps`), and pydrake's pure-Python YAML parser
    takes milliseconds a document; callers get a deep copy.  An error is
    raised again at every call (``lru_cache`` keeps no exceptions).
    """
    _check_yaml_structure(text, where)
    try:
        return yaml_load(data=text) if text.strip() else {}
    except Exception as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ScenarioError(f"{where}: cannot parse YAML: {first}") from None


def scenario_from_yaml(text: str, overrides=(), where: str = "the scenario YAML") -> Scenario:
    """Build and validate a :class:`Scenario` from YAML text and overrides.

    ``where`` names the text's origin in error messages.
    """
    data = copy.deepcopy(_parsed_yaml(text, where))
    data = apply_overrides(data or {}, overrides)
    data = _check_against(Scenario, data, "")
    try:
        scenario = yaml_load_typed(schema=Scenario, data=yaml_dump(data) if data else "{}")
    except (RuntimeError, ValueError) as exc:  # already walked, so this is unexpected
        raise ScenarioError(f"invalid scenario: {exc}") from None
    validate(scenario)
    return resolve_wall_goal(scenario)


def load_scenario(name_or_file: str = "fig4", overrides=()) -> typing.Tuple[str, "Scenario"]:
    """Load a named scenario (see :func:`list_scenarios`) or a YAML file.

    Parameters
    ----------
    name_or_file : str
        A shipped scenario's name, or a path to a YAML file.
    overrides : iterable of str
        ``key=value`` strings; dotted keys reach nested fields
        (``redundancy.scheme=pseudo_inverse``) and values are YAML
        (``start=[0.5,-1.2,0.3]``).

    Returns
    -------
    name, scenario
    """
    source, text = read_scenario_source(name_or_file)
    return source.name, scenario_from_yaml(text, overrides, where=source.describe())


def scenario_to_yaml(scenario: Scenario) -> str:
    """The scenario as YAML (every field, defaults included)."""
    from pydrake.common.yaml import yaml_dump_typed

    return yaml_dump_typed(scenario)


# --------------------------------------------------------------------------- #
# Validation
# --------------------------------------------------------------------------- #
def _positive(name, value, unit):
    if not (math.isfinite(value) and value > 0):
        unit = f" {unit}" if unit else ""
        raise ScenarioError(f"scenario field '{name}' must be finite and > 0{unit}, got {value!r}")


def _in_range(name, value, lo, hi, unit):
    unit = f" {unit}" if unit else ""
    if not (math.isfinite(value) and lo <= value <= hi):
        raise ScenarioError(f"scenario field '{name}' must be in [{lo:g}, {hi:g}]{unit}, got {value!r}")


def _point(name, value):
    if len(value) != 3 or not all(math.isfinite(v) for v in value):
        raise ScenarioError(f"scenario field '{name}' must be 3 finite coordinates (m), got {value!r}")


from diagrams.config.ranges import DURATION_RANGE_S, MAX_THRESHOLD_DEG, OMEGA_RANGE_RAD_S, ZETA_RANGE  # noqa: E402  (re-exported)

#: Samples along the path checked by :func:`validate`.
PATH_CHECK_SAMPLES = 2001
#: Smallest singular value of the tip Jacobian allowed along the path (m/rad).
MIN_PATH_SINGULAR_VALUE = 1e-3
#: Points whose σ from the eigenvalues of J Jᵀ is below this multiple of the bound get an SVD.
_SCREEN_MARGIN = 1.02


def wall_goal_depth_m(s: Scenario):
    """d of ``goal_behind_wall_m`` (top level or in ``wall``), or None."""
    top = s.goal_behind_wall_m
    inner = s.wall.goal_behind_wall_m if s.wall is not None else None
    if top is not None and inner is not None and top != inner:
        raise ScenarioError(
            f"scenario fields 'goal_behind_wall_m' = {top!r} and 'wall.goal_behind_wall_m' = {inner!r} disagree; give one"
        )
    return top if top is not None else inner


def resolve_wall_goal(s: Scenario) -> Scenario:
    """``s`` with ``goal`` moved to wall.point − d n̂ when ``goal_behind_wall_m`` = d is given (else ``s``).

    A copy; idempotent.  :func:`validate` checks the moved goal.
    """
    d = wall_goal_depth_m(s)
    if d is None:
        return s
    if s.wall is None:
        raise ScenarioError(f"scenario field 'goal_behind_wall_m' = {d!r} needs a 'wall' ({{point, normal}})")
    _in_range("goal_behind_wall_m", d, *GOAL_BEHIND_WALL_RANGE_M, "m")
    _check_wall(s.wall)
    from diagrams.control.wall import wall_goal

    return dataclasses.replace(s, goal=[float(v) for v in wall_goal(s.wall.point, s.wall.normal, d)])


def validate(s: Scenario) -> None:
    """Check ranges and the path's geometry; raise :class:`ScenarioError` naming the field or point."""
    arm = _check_arm(s)  # first: the arm sets the joint count that modal_poles must match
    s = resolve_wall_goal(s)
    _point("start", s.start)
    _point("goal", s.goal)
    _in_range("duration_s", s.duration_s, *DURATION_RANGE_S, "s")
    if s.sim_time_s is not None:
        _positive("sim_time_s", s.sim_time_s, "s")
        if s.sim_time_s < s.duration_s and not s.allow_truncated_run:
            raise ScenarioError(
                f"scenario field 'sim_time_s' = {s.sim_time_s:g} s is shorter than duration_s = {s.duration_s:g} s, "
                "so the run would stop before the path ends; set sim_time_s >= duration_s (or null for 2 T), "
                "or allow_truncated_run: true"
            )
    _in_range("omega_rad_s", s.omega_rad_s, *OMEGA_RANGE_RAD_S, "rad/s")
    _in_range("zeta", s.zeta, *ZETA_RANGE, "")
    n = s.num_joints
    if s.modal_poles and len(s.modal_poles) != n:
        raise ScenarioError(
            f"scenario field 'modal_poles' must list {n} poles (one per mode of the {n}-joint arm) or none, got {len(s.modal_poles)}"
        )
    for i, p in enumerate(s.modal_poles):
        _in_range(f"modal_poles[{i}].omega_rad_s", p.omega_rad_s, *OMEGA_RANGE_RAD_S, "rad/s")
        _in_range(f"modal_poles[{i}].zeta", p.zeta, *ZETA_RANGE, "")
    g = s.gain_update
    modes = ("periodic", "pitch_angle", "continuous")
    if g.mode not in modes:
        raise ScenarioError(f"scenario field 'gain_update.mode' must be one of {', '.join(modes)}; got {g.mode!r}")
    _positive("gain_update.period_s", g.period_s, "s")
    _in_range("gain_update.threshold_deg", g.threshold_deg, 1e-6, MAX_THRESHOLD_DEG, "deg")
    _positive("gain_update.check_period_s", g.check_period_s, "s")
    r = s.redundancy
    schemes = ("orbit_angle", "pseudo_inverse", "planned_orbit", "damped_least_squares", "null_space")
    if r.scheme not in schemes:
        raise ScenarioError(f"scenario field 'redundancy.scheme' must be one of {', '.join(schemes)}; got {r.scheme!r}")
    if getattr(s, "arm", "positioning") == "full":  # before the planner's own fields, which do not apply
        from diagrams.planning.seven_dof.pose_reference import check_full_scheme

        check_full_scheme(s)
    _check_planned_orbit_fields(s)
    if not math.isfinite(r.orbit_angle_rad):
        raise ScenarioError(f"scenario field 'redundancy.orbit_angle_rad' must be finite, got {r.orbit_angle_rad!r}")
    for name in ("elbow", "shoulder"):
        if getattr(r, name) not in (1, -1):
            raise ScenarioError(f"scenario field 'redundancy.{name}' must be +1 or -1, got {getattr(r, name)!r}")
    if not (math.isfinite(s.payload_mass_kg) and 0 <= s.payload_mass_kg <= MAX_PAYLOAD_KG):
        raise ScenarioError(f"scenario field 'payload_mass_kg' must be in [0, {MAX_PAYLOAD_KG:g}] kg, got {s.payload_mass_kg!r}")
    _in_range("controller_payload_error", s.controller_payload_error, -1.0, 1.0, "")
    if s.model_payload and s.controller_payload_mass_kg > MAX_PAYLOAD_KG:
        raise ScenarioError(
            f"scenario field 'controller_payload_error' = {s.controller_payload_error:g} makes the controller model "
            f"{s.controller_payload_mass_kg:g} kg for a {s.payload_mass_kg:g} kg payload; the model allows at most {MAX_PAYLOAD_KG:g} kg"
        )
    _positive("log_period_s", s.log_period_s, "s")
    if s.log_at not in LOG_SOURCES:
        raise ScenarioError(f"scenario field 'log_at' must be one of {', '.join(LOG_SOURCES)}; got {s.log_at!r}")
    sim = s.simulator
    if sim.integration_scheme not in _INTEGRATORS:
        raise ScenarioError(
            f"scenario field 'simulator.integration_scheme' must be one of {', '.join(_INTEGRATORS)}; "
            f"got {sim.integration_scheme!r}"
        )
    _positive("simulator.max_step_size", sim.max_step_size, "s")
    _positive("simulator.accuracy", sim.accuracy, "")
    if sim.start_time != 0.0:
        raise ScenarioError(f"scenario field 'simulator.start_time' must be 0 s, got {sim.start_time!r}")
    _check_resolved_rate_fields(s)
    _check_real_loop(s)
    _check_friction(s)
    if s.wall is not None:
        _check_wall(s.wall)
        _check_wall_start(s)
    _check_obstacles(s)
    if arm == "full":
        if s.task:
            raise ScenarioError("scenario field 'task' is not supported with arm: full (tasks run the positioning arm); use single moves")
        from diagrams.planning.seven_dof.pose_reference import check_full_scenario

        check_full_scenario(s)  # the full arm's fields, and its pose path
        return
    if s.task:  # each segment's path is checked instead of start -> goal
        from diagrams.planning.task_path import check_task

        check_task(s)
        return
    if r.scheme in ("damped_least_squares", "null_space"):
        _check_resolved_rate_path(s)
    else:
        _check_path(s)
    _check_joint_limits(s)


#: The values of the scenario field ``arm``.
ARMS = ("positioning", "full")


def _check_arm(s: Scenario) -> str:
    """``arm`` is known, and the full arm's fields are left unset for the positioning arm."""
    if s.arm not in ARMS:
        raise ScenarioError(f"scenario field 'arm' must be one of {', '.join(ARMS)}; got {s.arm!r}")
    if s.arm == "positioning":
        given = {
            "start_rpy": s.start_rpy is not None,
            "goal_rpy": s.goal_rpy is not None,
            "payload_inertia_kg_m2": s.payload_inertia_kg_m2 is not None,
            "payload_offset_m": s.payload_offset_m != 0.0,
            "redundancy.wrist": s.redundancy.wrist != 1,
        }
        for name, set_ in given.items():
            if set_:
                raise ScenarioError(
                    f"scenario field '{name}' applies only with arm: full (the positioning arm has no wrist; its payload is a point)"
                )
    return s.arm


#: Allowed sample rates of the digital controller (Hz).
RATE_RANGE_HZ = (0.1, 1e5)
#: Allowed computation delays (samples).
MAX_DELAY_SAMPLES = 10_000
#: Allowed drive bandwidths (Hz).
DRIVE_BANDWIDTH_RANGE_HZ = (1e-2, 1e4)
MOTOR_MODELS = ("none", "first_order", "dc")


#: Allowed depth of a goal behind the wall (m).
GOAL_BEHIND_WALL_RANGE_M = (0.0, 0.5)
#: Allowed wall contact stiffness (N/m), dissipation (s/m), friction and stiction tolerance (m/s).
WALL_STIFFNESS_RANGE_N_M = (1.0, 1e8)
WALL_DISSIPATION_RANGE_S_M = (0.0, 1e3)
WALL_FRICTION_RANGE = (0.0, 10.0)
STICTION_TOLERANCE_RANGE_M_S = (1e-8, 1.0)
#: Allowed friction smoothing velocity (rad/s).
FRICTION_SMOOTHING_RANGE_RAD_S = (1e-8, 10.0)


def _check_friction(s: Scenario) -> None:
    f = s.friction
    if f is None:
        return
    from diagrams.arm.parameters import JOINT_NAMES
    from diagrams.control.friction import per_joint

    n = len(JOINT_NAMES)  # the simulated plant's joints, in its order (diagrams.arm.model checks it)
    for name in ("viscous_Nm_s_rad", "coulomb_Nm"):
        try:
            per_joint(getattr(f, name), n, f"friction.{name}")
        except ValueError as exc:
            raise ScenarioError(str(exc)) from None
    _in_range("friction.smoothing_velocity_rad_s", f.smoothing_velocity_rad_s, *FRICTION_SMOOTHING_RANGE_RAD_S, "rad/s")


def _check_wall(w) -> None:
    _point("wall.point", w.point)
    from diagrams.control.wall import unit_normal

    try:
        unit_normal(w.normal, "wall.normal")
    except ValueError as exc:
        raise ScenarioError(str(exc)) from None
    _in_range("wall.stiffness_N_m", w.stiffness_N_m, *WALL_STIFFNESS_RANGE_N_M, "N/m")
    _in_range("wall.dissipation_s_m", w.dissipation_s_m, *WALL_DISSIPATION_RANGE_S_M, "s/m")
    _in_range("wall.friction", w.friction, *WALL_FRICTION_RANGE, "")
    _in_range("wall.stiction_tolerance_m_s", w.stiction_tolerance_m_s, *STICTION_TOLERANCE_RANGE_M_S, "m/s")
    if w.goal_behind_wall_m is not None:
        _in_range("wall.goal_behind_wall_m", w.goal_behind_wall_m, *GOAL_BEHIND_WALL_RANGE_M, "m")


def _check_wall_start(s: Scenario) -> None:
    """The start tip must be on the wall's free side: (start − point)·n̂ ≥ 0."""
    from diagrams.control.wall import unit_normal

    n = unit_normal(s.wall.normal)
    depth = -float((np.asarray(s.start, float) - np.asarray(s.wall.point, float)) @ n)
    if depth > 0:
        raise ScenarioError(
            f"scenario field 'start' {list(s.start)!r} is {depth:.6g} m inside the wall (its solid side is "
            f"(x - wall.point)·normal < 0); start on the free side, (start - point)·normal >= 0"
        )


#: Most obstacles a scenario may list.
MAX_OBSTACLES = 100


def _vector(name, value, n, positive=False, unit="m"):
    if len(value) != n or not all(math.isfinite(v) for v in value) or (positive and not all(v > 0 for v in value)):
        what = f"{n} finite{' positive' if positive else ''} numbers ({unit})"
        raise ScenarioError(f"scenario field '{name}' must be {what}, got {value!r}")


def _check_obstacles(s: Scenario) -> None:
    if len(s.obstacles) > MAX_OBSTACLES:
        raise ScenarioError(f"scenario field 'obstacles' lists {len(s.obstacles)} obstacles; at most {MAX_OBSTACLES}")
    for i, ob in enumerate(s.obstacles):
        where = f"obstacles[{i}]"
        given = [k for k in ("sphere", "box", "cylinder") if getattr(ob, k) is not None]
        if len(given) != 1:
            raise ScenarioError(
                f"scenario field '{where}' must give exactly one of sphere, box, cylinder; got {', '.join(given) or 'none'}"
            )
        kind, shape = ob.shape
        _vector(f"{where}.{kind}.center", shape.center, 3)
        if kind in ("sphere", "cylinder"):
            _positive(f"{where}.{kind}.radius", shape.radius, "m")
        if kind == "cylinder":
            _positive(f"{where}.{kind}.length", shape.length, "m")
        if kind == "box":
            _vector(f"{where}.box.size", shape.size, 3, positive=True)
        if kind in ("box", "cylinder"):
            _vector(f"{where}.{kind}.rpy", shape.rpy, 3, unit="rad")


def _check_real_loop(s: Scenario) -> None:
    c, m = s.controller, s.motor
    if c.rate_hz is not None:
        _in_range("controller.rate_hz", c.rate_hz, *RATE_RANGE_HZ, "Hz")
    if not (0 <= c.delay_samples <= MAX_DELAY_SAMPLES):
        raise ScenarioError(f"scenario field 'controller.delay_samples' must be in [0, {MAX_DELAY_SAMPLES}], got {c.delay_samples!r}")
    if c.delay_samples and c.rate_hz is None:
        raise ScenarioError(
            f"scenario field 'controller.delay_samples' = {c.delay_samples} needs controller.rate_hz (a delay is counted in samples)"
        )
    if m.model not in MOTOR_MODELS:
        raise ScenarioError(f"scenario field 'motor.model' must be one of {', '.join(MOTOR_MODELS)}; got {m.model!r}")
    _in_range("motor.bandwidth_hz", m.bandwidth_hz, *DRIVE_BANDWIDTH_RANGE_HZ, "Hz")
    from diagrams.control.dc_motor import check_dc_motor
    from diagrams.control.sensor_model import check_sensor

    try:
        check_sensor(s.sensor, "sensor")
        if m.model == "dc":
            check_dc_motor(m.dc, "motor.dc")
    except ValueError as exc:
        raise ScenarioError(str(exc)) from None


#: Allowed clearance margins (m) and orbit-rate bounds (rad/s) of planned_orbit.
CLEARANCE_MARGIN_RANGE_M = (0.0, 1.0)
ORBIT_RATE_RANGE_RAD_S = (1e-3, 100.0)


def _check_planned_orbit_fields(s: Scenario) -> None:
    """The planned_orbit fields of ``redundancy``: one line naming the bad value and its range."""
    from diagrams.planning.objectives import OBJECTIVES

    r = s.redundancy
    if r.objective_name not in OBJECTIVES:
        raise ScenarioError(f"scenario field 'redundancy.objective' must be one of {', '.join(OBJECTIVES)}; got {r.objective_name!r}")
    _in_range("redundancy.clearance_margin_m", r.clearance_margin_m, *CLEARANCE_MARGIN_RANGE_M, "m")
    _in_range("redundancy.max_orbit_rate_rad_s", r.max_orbit_rate_rad_s, *ORBIT_RATE_RANGE_RAD_S, "rad/s")

    def nonzero(name, v):
        if len(v) != 3 or not all(math.isfinite(x) for x in v) or math.sqrt(sum(x * x for x in v)) < 1e-9:
            raise ScenarioError(f"scenario field '{name}' must be 3 finite numbers, not all zero, got {v!r}")

    nonzero("redundancy.stiffness_direction", r.stiffness_direction)
    if r.elbow_plane is not None:
        _point("redundancy.elbow_plane.point", r.elbow_plane.point)
        nonzero("redundancy.elbow_plane.normal", r.elbow_plane.normal)
    if r.scheme != "planned_orbit":
        return
    needs = {
        "clearance": (not s.obstacles, "at least one entry in 'obstacles'"),
        "joint_centering": (s.joint_limits_rad is None, "'joint_limits_rad'"),
        "elbow_height": (r.elbow_plane is None, "'redundancy.elbow_plane' {point, normal}"),
    }
    missing, what = needs.get(r.objective_name, (False, ""))
    if missing:
        raise ScenarioError(f"scenario field 'redundancy.objective' = {r.objective_name} needs {what}")


def _check_planned_orbit_path(s: Scenario) -> None:
    """Plan θ3(s) once (cached); a path with no feasible plan is refused naming its first blocking point."""
    from diagrams.arm.feasibility import check_joint_limits
    from diagrams.planning.orbit_planning import OrbitPlanningError

    try:
        check_joint_limits(s.joint_limits_rad, "scenario field 'joint_limits_rad'")
    except ValueError as exc:
        raise ScenarioError(str(exc)) from None
    try:
        s.orbit_plan()
    except (OrbitPlanningError, ValueError) as exc:
        raise ScenarioError(str(exc).splitlines()[0]) from None


def _check_path(s: Scenario) -> None:
    from diagrams.arm.kinematics import tip_jacobian

    start = np.asarray(s.start, float)
    goal = np.asarray(s.goal, float)
    for name, p in (("start", start), ("goal", goal)):
        try:
            orbit_angle_limits(p)
        except UnreachableError as exc:
            raise ScenarioError(f"scenario field '{name}': {exc}") from None
    if s.redundancy.scheme == "planned_orbit":  # the plan is verified along the path (diagrams.planning.orbit_planning)
        _check_planned_orbit_path(s)
        return
    # The path is the straight segment (eq. 14); reachability of the ends
    # implies it for a ball but not for the shell |L1 − L2| > 0, so check all.
    frac = np.linspace(0.0, 1.0, PATH_CHECK_SAMPLES)
    path = start + frac[:, None] * (goal - start)
    r = s.redundancy
    theta3 = r.orbit_angle_rad if r.scheme == "orbit_angle" else 0.0
    res = inverse_kinematics(path, theta3, r.elbow, r.shoulder, errors="mask")
    if not res.valid.all():
        i = int(np.flatnonzero(~res.valid)[0])
        try:
            inverse_kinematics(path[i], theta3, r.elbow, r.shoulder)
        except (UnreachableError, OrbitLimitError) as exc:
            what = "the orbit angle is infeasible" if isinstance(exc, OrbitLimitError) else "unreachable"
            raise ScenarioError(
                f"the path leaves the region where {'θ3 = %g rad' % theta3} is feasible at "
                f"{frac[i]:.1%} of the way, tip {np.round(path[i], 6).tolist()} ({what}): {exc}"
            ) from None
    if r.scheme == "orbit_angle":
        J = tip_jacobian(res.q)[..., [0, 1, 3]]
        what = "with θ3 held"
    else:
        J = tip_jacobian(res.q)
        what = "(checked along the θ3 = 0 solution)"
    # Screen with the eigenvalues of J Jᵀ (σ², half the cost of a batched SVD), then take the
    # SVD where σ might be below the bound: eigvalsh errs by ~1e-14 here, far inside the
    # screen's 2 % margin on σ, so the points refused and the σ reported are the SVD's.
    sigma2 = np.linalg.eigvalsh(J @ np.swapaxes(J, -1, -2))[:, 0]
    near = np.flatnonzero(sigma2 < (_SCREEN_MARGIN * MIN_PATH_SINGULAR_VALUE) ** 2)
    smin = np.full(len(J), np.inf)
    if len(near):
        smin[near] = np.linalg.svd(J[near], compute_uv=False)[:, -1]
    if np.any(smin < MIN_PATH_SINGULAR_VALUE):
        i = int(np.argmax(smin < MIN_PATH_SINGULAR_VALUE))
        raise ScenarioError(
            f"the path passes a kinematic singularity at {frac[i]:.1%} of the way, tip "
            f"{np.round(path[i], 6).tolist()}: the tip Jacobian {what} has smallest singular value "
            f"{smin[i]:.2e} m/rad < {MIN_PATH_SINGULAR_VALUE:g} (fully extended, or on the shoulder roll axis)"
        )


#: Allowed λ_max and ε of the damped_least_squares scheme (m/rad).
DLS_DAMPING_RANGE_M_RAD = (1e-4, 10.0)
#: Allowed tip-error feedback of the damped_least_squares scheme (per unit path fraction).
DLS_PATH_GAIN_RANGE = (0.0, 1000.0)
#: Allowed gains k of the null_space scheme (rad² per unit path fraction).
NULL_SPACE_GAIN_RANGE = (0.0, 100.0)


def _check_resolved_rate_fields(s: Scenario) -> None:
    """The damped_least_squares and null_space fields (ranges always; the objective for null_space)."""
    from diagrams.planning.resolved_rate import OBJECTIVES

    r = s.redundancy
    _in_range("redundancy.dls_damping_max_m_rad", r.dls_damping_max_m_rad, *DLS_DAMPING_RANGE_M_RAD, "m/rad")
    _in_range("redundancy.dls_singular_threshold_m_rad", r.dls_singular_threshold_m_rad, *DLS_DAMPING_RANGE_M_RAD, "m/rad")
    _in_range("redundancy.dls_path_gain", r.dls_path_gain, *DLS_PATH_GAIN_RANGE, "per unit path fraction")
    _in_range("redundancy.null_space_gain", r.null_space_gain, *NULL_SPACE_GAIN_RANGE, "rad² per unit path fraction")
    if r.scheme != "null_space":
        return
    if r.objective_name not in OBJECTIVES:
        raise ScenarioError(
            f"scenario field 'redundancy.objective' must be one of {', '.join(OBJECTIVES)} with the null_space scheme; "
            f"got {r.objective_name!r}"
        )
    if OBJECTIVES[r.objective_name][1] and s.joint_limits_rad is None and s.arm != "full":  # full: full_reference checks
        raise ScenarioError(
            f"scenario field 'redundancy.objective' = {r.objective_name} needs joint_limits_rad (four [lo, hi] pairs, rad); got null"
        )


def _check_resolved_rate_path(s: Scenario) -> None:
    """damped_least_squares and null_space: the path reachable, the start feasible, the integrated path regular.

    The joint path is integrated here (and cached for the run,
    :func:`diagrams.planning.resolved_rate.resolved_rate_joint_path`), so its own
    configurations are checked, not an approximation: null_space refuses a
    path whose smallest singular value falls below MIN_PATH_SINGULAR_VALUE;
    damped_least_squares allows it, with a :class:`SingularPathWarning` that
    names the point and the tip's largest deviation from the path.
    """
    import warnings

    from diagrams.arm.feasibility import check_joint_limits
    from diagrams.planning.joint_paths import SingularConfigurationError
    from diagrams.planning.resolved_rate import SingularPathWarning, scenario_joint_path

    start, goal = np.asarray(s.start, float), np.asarray(s.goal, float)
    frac = np.linspace(0.0, 1.0, PATH_CHECK_SAMPLES)
    path = start + frac[:, None] * (goal - start)
    for name, p in (("start", start), ("goal", goal)):
        try:
            orbit_angle_limits(p)
        except UnreachableError as exc:
            raise ScenarioError(f"scenario field '{name}': {exc}") from None
    from diagrams.arm.kinematics import first_out_of_reach
    from diagrams.arm.parameters import NASA_ARM

    L1, L2 = NASA_ARM.L1_m, NASA_ARM.L2_m
    out = first_out_of_reach(path, L1=L1, L2=L2)
    if out is not None:
        i, reach = out
        raise ScenarioError(
            f"the path leaves the workspace at {frac[i]:.1%} of the way, tip {np.round(path[i], 6).tolist()} "
            f"(distance {reach:.9g} m from the shoulder; reachable distances are [{abs(L1 - L2):g}, {L1 + L2:g}] m)"
        )
    r = s.redundancy
    try:
        inverse_kinematics(start, r.orbit_angle_rad, r.elbow, r.shoulder)
    except OrbitLimitError as exc:
        raise ScenarioError(f"scenario field 'redundancy.orbit_angle_rad' (the {r.scheme} start): {exc}") from None
    try:
        check_joint_limits(s.joint_limits_rad, "scenario field 'joint_limits_rad'")
    except ValueError as exc:
        raise ScenarioError(str(exc)) from None
    if r.scheme == "null_space":  # refuse a singular path cheaply, before integrating (as for pseudo_inverse)
        from diagrams.arm.kinematics import tip_jacobian

        res = inverse_kinematics(path, r.orbit_angle_rad, r.elbow, r.shoulder, errors="mask")
        smin = np.where(res.valid, np.linalg.svd(tip_jacobian(res.q), compute_uv=False)[:, -1], np.inf)
        if np.any(smin < MIN_PATH_SINGULAR_VALUE):
            i = int(np.argmax(smin < MIN_PATH_SINGULAR_VALUE))
            raise ScenarioError(
                f"the path passes a kinematic singularity at {frac[i]:.1%} of the way, tip {np.round(path[i], 6).tolist()}: "
                f"the tip Jacobian (checked along the θ3 = {r.orbit_angle_rad:g} rad solution) has smallest singular value "
                f"{smin[i]:.2e} m/rad < {MIN_PATH_SINGULAR_VALUE:g} (fully extended, or folded at the shoulder)"
            )
    try:
        rr = scenario_joint_path(s)
    except SingularConfigurationError as exc:
        raise ScenarioError(f"the {r.scheme} joint path meets a kinematic singularity: {exc}") from None
    low = rr.sigma_min_m_rad < MIN_PATH_SINGULAR_VALUE
    if low.any():
        i = int(np.flatnonzero(low)[0])
        where = (
            f"at {rr.s[i]:.1%} of the way, tip {np.round(start + rr.s[i] * (goal - start), 6).tolist()}: the tip Jacobian "
            f"along the {r.scheme} joint path has smallest singular value {rr.sigma_min_m_rad[i]:.2e} m/rad < "
            f"{MIN_PATH_SINGULAR_VALUE:g}"
        )
        if r.scheme == "null_space":
            raise ScenarioError(f"the path passes a kinematic singularity {where} (fully extended or folded)")
        warnings.warn(
            SingularPathWarning(
                f"the path passes near a kinematic singularity {where}; damped least squares keeps the joint rates "
                f"bounded, and the reference tip leaves the path by up to {rr.max_tip_deviation_m:.3g} m"
            ),
            stacklevel=3,
        )


def _check_joint_limits(s: Scenario) -> None:
    """``joint_limits_rad``: 4 finite [lo, hi] pairs, and the path within them (first blocking point named)."""
    from diagrams.arm.feasibility import check_joint_limits, explain_infeasible, feasible_at, feasible_orbit_set

    try:
        limits = check_joint_limits(s.joint_limits_rad, "scenario field 'joint_limits_rad'")
    except ValueError as exc:
        raise ScenarioError(str(exc)) from None
    if limits is None:
        return
    r = s.redundancy
    if r.scheme == "planned_orbit":  # the plan keeps them (verified densely by diagrams.planning.orbit_planning)
        return
    start = np.asarray(s.start, float)
    if r.scheme == "orbit_angle":
        frac = np.linspace(0.0, 1.0, PATH_CHECK_SAMPLES)
        path = start + frac[:, None] * (np.asarray(s.goal, float) - start)
        theta3 = r.orbit_angle_rad
        where = "the path"
    else:  # a resolved-rate path, integrated offline: check it whole
        _check_resolved_rate_limits(s, limits)
        return
    ok = feasible_at(path, theta3, (r.elbow, r.shoulder), limits)
    if not ok.all():
        i = int(np.flatnonzero(~ok)[0])
        why = explain_infeasible(path[i], theta3, (r.elbow, r.shoulder), limits)
        there = feasible_orbit_set(path[i], (r.elbow, r.shoulder), limits).describe()
        raise ScenarioError(
            f"{where} violates 'joint_limits_rad' at {frac[i]:.1%} of the way, tip "
            f"{np.round(path[i], 6).tolist()}, θ3 = {theta3:g} rad: {why}; feasible orbit angles there: {there}"
        )


def _check_resolved_rate_limits(s: Scenario, limits) -> None:
    """The integrated joint path of a resolved-rate scheme within ``joint_limits_rad`` (first blocking point named)."""
    from diagrams.arm.parameters import JOINT_NAMES
    from diagrams.arm.feasibility import LIMIT_TOL_RAD
    from diagrams.planning.joint_paths import SingularConfigurationError
    from diagrams.planning.resolved_rate import scenario_joint_path
    from diagrams.monitoring.run_stats import joint_limit_violation_rad

    r = s.redundancy
    try:
        rr = scenario_joint_path(s)
    except SingularConfigurationError as exc:
        raise ScenarioError(f"the {r.scheme} joint path meets a kinematic singularity: {exc}") from None
    viol = joint_limit_violation_rad(rr.q, limits)
    bad = viol > LIMIT_TOL_RAD
    if bad.any():
        i = int(np.flatnonzero(bad.any(axis=1))[0])
        j = int(np.argmax(viol[i]))
        start, goal = np.asarray(s.start, float), np.asarray(s.goal, float)
        tip = start + rr.s[i] * (goal - start)
        what = f"the {r.scheme} start configuration (θ3 = {rr.q[0, 2]:g} rad)" if i == 0 else f"the {r.scheme} joint path"
        raise ScenarioError(
            f"{what} violates 'joint_limits_rad' at {rr.s[i]:.1%} of the way, tip "
            f"{np.round(tip, 6).tolist()}: {JOINT_NAMES[j]} = {rr.q[i, j]:.6g} rad is {viol[i, j]:.3g} rad outside "
            f"[{limits[j, 0]:g}, {limits[j, 1]:g}] rad"
            + ("; the null_space scheme with objective joint_centering may keep it inside" if r.scheme != "null_space" else
               "; raise redundancy.null_space_gain, or choose another start orbit angle")
        )
