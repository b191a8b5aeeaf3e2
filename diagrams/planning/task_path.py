"""Tasks: several moves run one after another in ONE diagram and ONE simulator.

A scenario's ``task`` lists segments (:class:`~diagrams.config.scenario.TaskSegment`):
each moves the tip on the quintic path (eq. 14) from where the previous one
ended (the first from the scenario's ``start``) to its ``goal`` in
``duration_s``, then holds there for ``dwell_s``, with ``payload_mass_kg``
held throughout.  ``duration_s: auto`` (or null) asks for the paper's
procedure (:func:`diagrams.studies.move_planning.plan_move`) for that segment's distance and
payload: its T and its pole frequency ω (the 4/T Hz rule).

Rules
-----
Single-move fields
    With a task, ``goal``, ``duration_s``, ``payload_mass_kg`` and
    ``sim_time_s`` must be left at their defaults (refused in one line
    otherwise): each segment gives its own, and the run lasts the task,
    Σ (T_k + dwell_k).  Everything else (branch, redundancy scheme, gain
    updates, ζ, integrator, obstacles, joint limits, controller, drive) applies
    to every segment.
Poles
    A segment with a numeric ``duration_s`` uses the scenario's poles; an
    ``auto`` segment uses the equal poles at its plan's ω, which needs equal
    poles (``modal_poles`` empty).  The GainUpdater's pole scale parameter is
    set at each boundary.
Payload and gains at a boundary
    At the start of each segment after the first (an ``AdvanceTo`` stop), the
    payload mass is set in the simulated plant's context
    (:func:`diagrams.arm.model.set_payload_mass`) and in the controller's model
    (the GainUpdater's payload parameter, (1 + e)·m with e the scenario's
    ``controller_payload_error``, or 0 with ``model_payload: false``), and the
    gains are recomputed at that instant (``GainUpdater.update_now``): the
    paper models the payload in M "from its time of attachment", so the
    controller does not run on the old model until the next periodic update.
Continuity
    The joint reference is one piecewise-polynomial trajectory: each segment's quintic Hermite fit
    (:func:`diagrams.planning.reference_trajectory.fit_hermite`) from the previous
    segment's end configuration, shifted in time, with constant pieces for the
    dwells.  For ``orbit_angle`` the closed form keeps θ3 and the branch, and
    its samples are unwrapped to the previous end; ``pseudo_inverse``
    integrates eq. (15) from the previous end configuration (not from IK at
    θ3 = 0).  The tip reference is the quintics shifted likewise.  The plant
    state is never reset: the simulator just resumes.
Per-segment numbers
    At the same full resolution as a run's summary: over every integrator
    step's end within [t_start, t_end] of the segment, the instant just after
    its attach (the boundary, with the new gains) and just after each of its
    gain updates (the RunMonitor, restarted at each boundary): peak |τ| per
    joint and the largest tip error |x − x_d|; and the final tip error
    |x(t_end) − goal| from the state at the segment's last instant.  The
    whole-task numbers are the largest of the segments'.
Planning an ``auto`` segment
    :func:`~diagrams.studies.move_planning.plan_move` with its defaults (3 Nm, 0.5 m/s,
    2 % tolerance) on the scenario as base, with the payload modelled exactly
    (``controller_payload_error`` is a robustness study of the planned task,
    not part of the plan).  The plan's verifying simulation starts from the
    segment's start point at rest on the scenario's branch; for
    ``pseudo_inverse`` its θ3 starts at 0, which the task's segment (started
    from the previous end) need not.

References
----------
Eqs. (14)–(16) and "Path Planning in the Presence of a Tip Payload";
``../shared/paper/EQUATIONS.md``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.trajectories import PiecewisePolynomial

from diagrams.monitoring import run_stats
from diagrams.arm.parameters import MAX_PAYLOAD_KG
from diagrams.arm.kinematics import forward_kinematics
from diagrams.config.ranges import DURATION_RANGE_S
from diagrams.config.scenario import Scenario, ScenarioError, validate
from diagrams.simulation.diagram import TORQUE_AFTER_UPDATE, SimulationResult

__all__ = [
    "MAX_SEGMENTS",
    "BoundarySwitch",
    "ResolvedSegment",
    "TaskResult",
    "check_task",
    "resolve_task",
    "segment_scenario",
    "segment_stats",
    "simulate_task",
    "task_references",
    "task_time_lower_bound_s",
]

#: Most segments a task may list.
MAX_SEGMENTS = 50
#: Longest dwell (s).
MAX_DWELL_S = DURATION_RANGE_S[1]
#: The single-move fields a task scenario must leave at their defaults.
_SINGLE_MOVE_FIELDS = ("goal", "duration_s", "payload_mass_kg", "sim_time_s")


@dataclass
class ResolvedSegment:
    """One segment with its duration and poles decided (planned if ``auto``)."""

    index: int
    start: list  #: m
    goal: list  #: m
    duration_s: float  #: T of the move
    auto: bool  #: T and ω came from the plan
    omega_rad_s: float | None  #: equal-pole ω of an auto segment; None: the scenario's poles
    payload_mass_kg: float
    controller_payload_mass_kg: float
    dwell_s: float
    t_start_s: float = 0.0
    plan: object = None  #: the :class:`~diagrams.studies.move_planning.MovePlan` of an auto segment

    @property
    def t_move_end_s(self) -> float:
        return self.t_start_s + self.duration_s

    @property
    def t_end_s(self) -> float:
        return self.t_start_s + self.duration_s + self.dwell_s

    @property
    def distance_m(self) -> float:
        return float(np.linalg.norm(np.subtract(self.goal, self.start)))


# --------------------------------------------------------------------------- #
# Validation
# --------------------------------------------------------------------------- #
def segment_scenario(scenario: Scenario, start, goal, duration_s: float, payload_mass_kg: float, omega_rad_s=None) -> Scenario:
    """The single-move scenario of one segment (no task, 2 T simulated)."""
    changes = dict(
        task=[],
        start=[float(x) for x in start],
        goal=[float(x) for x in goal],
        duration_s=float(duration_s),
        payload_mass_kg=float(payload_mass_kg),
        sim_time_s=None,
        allow_truncated_run=False,
    )
    if omega_rad_s is not None:
        changes.update(omega_rad_s=float(omega_rad_s), modal_poles=[])
    return dataclasses.replace(scenario, **changes)


#: The redundancy schemes a task runs (each segment continues from the last one's end).
TASK_SCHEMES = ("orbit_angle", "pseudo_inverse")


def check_task(s: Scenario) -> None:
    """Check a task scenario's segments; raise :class:`ScenarioError` naming the field, in one line.

    Called by :func:`diagrams.config.scenario.validate` when ``task`` is not empty.
    Each segment's path is checked as a single move (reachable, feasible at
    the orbit angle, away from singularities, within joint limits).
    """
    n = len(s.task)
    if n > MAX_SEGMENTS:
        raise ScenarioError(f"scenario field 'task' lists {n} segments; at most {MAX_SEGMENTS}")
    defaults = Scenario()
    for name in _SINGLE_MOVE_FIELDS:
        if getattr(s, name) != getattr(defaults, name):
            raise ScenarioError(
                f"scenario field '{name}' = {getattr(s, name)!r} cannot be used with 'task' (each segment gives its own "
                f"goal, duration_s and payload_mass_kg, and the run lasts the task); leave it at its default {getattr(defaults, name)!r}"
            )
    if s.redundancy.scheme not in TASK_SCHEMES:
        raise ScenarioError(
            f"scenario field 'redundancy.scheme' = {s.redundancy.scheme!r} is not available in a task; "
            f"a task runs {' or '.join(TASK_SCHEMES)}"
        )
    start = list(s.start)
    for i, seg in enumerate(s.task):
        where = f"task[{i}]"
        if len(seg.goal) != 3 or not all(math.isfinite(v) for v in seg.goal):
            raise ScenarioError(f"scenario field '{where}.goal' must be 3 finite coordinates (m), got {list(seg.goal)!r}")
        if not (math.isfinite(seg.payload_mass_kg) and 0 <= seg.payload_mass_kg <= MAX_PAYLOAD_KG):
            raise ScenarioError(
                f"scenario field '{where}.payload_mass_kg' must be in [0, {MAX_PAYLOAD_KG:g}] kg, got {seg.payload_mass_kg!r}"
            )
        lo, hi = DURATION_RANGE_S
        if seg.duration_s is not None and not (math.isfinite(seg.duration_s) and lo <= seg.duration_s <= hi):
            raise ScenarioError(f"scenario field '{where}.duration_s' must be auto or in [{lo:g}, {hi:g}] s, got {seg.duration_s!r}")
        if not (math.isfinite(seg.dwell_s) and 0 <= seg.dwell_s <= MAX_DWELL_S):
            raise ScenarioError(f"scenario field '{where}.dwell_s' must be in [0, {MAX_DWELL_S:g}] s, got {seg.dwell_s!r}")
        if s.model_payload and seg.payload_mass_kg * (1.0 + s.controller_payload_error) > MAX_PAYLOAD_KG:
            raise ScenarioError(
                f"scenario field 'controller_payload_error' = {s.controller_payload_error:g} makes the controller model "
                f"{seg.payload_mass_kg * (1.0 + s.controller_payload_error):g} kg for the {seg.payload_mass_kg:g} kg of "
                f"'{where}.payload_mass_kg'; the model allows at most {MAX_PAYLOAD_KG:g} kg"
            )
        if seg.duration_s is None:
            if s.modal_poles:
                raise ScenarioError(
                    f"scenario field '{where}.duration_s' is auto, which sets equal poles at the plan's ω, but 'modal_poles' "
                    "lists per-mode poles; give a numeric duration_s or leave modal_poles empty"
                )
            d = float(np.linalg.norm(np.subtract(seg.goal, start)))
            if d < 1e-9:
                raise ScenarioError(
                    f"scenario field '{where}.duration_s' is auto but the segment does not move (goal {list(seg.goal)} is where "
                    f"it starts, {d:.3g} m); give a numeric duration_s for a hold"
                )
        T = defaults.duration_s if seg.duration_s is None else seg.duration_s
        try:
            validate(segment_scenario(s, start, seg.goal, T, seg.payload_mass_kg))
        except ScenarioError as exc:
            raise ScenarioError(f"{where} (from {start} to {list(seg.goal)}): {exc}") from None
        start = list(seg.goal)


def task_time_lower_bound_s(s: Scenario) -> float:
    """Σ (T_k + dwell_k) of a task, each ``auto`` T at its tip-speed bound 1.875 d / 0.5 m/s (s).

    Exact without ``auto`` segments; otherwise a lower bound of the planned
    task's time (:func:`diagrams.studies.move_planning.plan_move` never goes below it).
    """
    from diagrams.studies.move_planning import DEFAULT_TIP_SPEED_M_S, PEAK_SPEED_FACTOR

    total, start = 0.0, np.asarray(s.start, float)
    for seg in s.task:
        goal = np.asarray(seg.goal, float) if len(seg.goal) == 3 else start
        if seg.duration_s is None:
            d = float(np.linalg.norm(goal - start))
            total += max(PEAK_SPEED_FACTOR * d / DEFAULT_TIP_SPEED_M_S, DURATION_RANGE_S[0])
        else:
            total += float(seg.duration_s)
        total += float(seg.dwell_s)
        start = goal
    return total


# --------------------------------------------------------------------------- #
# Planning and references
# --------------------------------------------------------------------------- #
def resolve_task(scenario: Scenario, plan=None) -> list:
    """The task's segments with every duration decided and their times on the task's clock.

    Parameters
    ----------
    scenario : Scenario
        A validated scenario with a non-empty ``task``.
    plan : callable, optional
        ``plan(start, goal, payload_mass_kg=..., base=...) -> MovePlan``;
        default :func:`diagrams.studies.move_planning.plan_move` (with its defaults).

    Returns
    -------
    list of ResolvedSegment
    """
    if plan is None:
        from diagrams.studies.move_planning import plan_move as plan
    if not scenario.task:
        raise ValueError("the scenario has no task")
    e = scenario.controller_payload_error
    out = []
    start, t = list(scenario.start), 0.0
    for i, seg in enumerate(scenario.task):
        m = float(seg.payload_mass_kg)
        m_ctrl = m * (1.0 + e) if scenario.model_payload else 0.0
        if seg.duration_s is None:
            base = dataclasses.replace(segment_scenario(scenario, start, seg.goal, scenario.duration_s, m), controller_payload_error=0.0, model_payload=True)
            try:
                p = plan(start, list(seg.goal), payload_mass_kg=m, base=base)
            except ValueError as exc:
                raise ValueError(f"task[{i}].duration_s: auto: {exc}") from None
            r = ResolvedSegment(i, start, list(seg.goal), float(p.duration_s), True, float(p.omega_rad_s), m, m_ctrl, float(seg.dwell_s), t, p)
        else:
            r = ResolvedSegment(i, start, list(seg.goal), float(seg.duration_s), False, None, m, m_ctrl, float(seg.dwell_s), t)
        out.append(r)
        t = r.t_end_s
        start = list(seg.goal)
    return out


def _segment_fit(scenario: Scenario, seg: ResolvedSegment, q_from):
    from diagrams.planning.reference_trajectory import (
        DEFAULT_RATE_TOLERANCE_RAD_S,
        DEFAULT_TOLERANCE_RAD,
        fit_hermite,
        orbit_angle_sampler,
        pseudo_inverse_sampler,
    )

    r = scenario.redundancy
    T = seg.duration_s
    if r.scheme == "orbit_angle":
        sample = orbit_angle_sampler(seg.start, seg.goal, T, r.orbit_angle_rad, r.elbow, r.shoulder, q_from)
    elif r.scheme == "pseudo_inverse":
        sample = pseudo_inverse_sampler(seg.start, seg.goal, T, q_from, DEFAULT_TOLERANCE_RAD)
    else:  # check_task refuses the others
        raise ValueError(f"a task runs {' or '.join(TASK_SCHEMES)}, got redundancy.scheme {r.scheme!r}")
    try:
        return fit_hermite(sample, 0.0, T, DEFAULT_TOLERANCE_RAD, DEFAULT_RATE_TOLERANCE_RAD_S, rate_relative=True)
    except (RuntimeError, FloatingPointError) as exc:
        raise ValueError(f"task[{seg.index}]: the joint reference cannot be fitted ({str(exc).splitlines()[0]})") from None


def task_references(scenario: Scenario, segments: list, q_start=None):
    """The whole task's joint and tip references, each one ``PiecewisePolynomial``.

    Parameters
    ----------
    scenario : Scenario
    segments : list of ResolvedSegment
        From :func:`resolve_task`.
    q_start : array_like, optional
        The first segment's start configuration; default the scenario's.

    Returns
    -------
    joint : PiecewisePolynomial
        [θ_d] (n rows) on [0, Σ (T_k + dwell_k)]; serve with
        ``output_derivative_order=1`` for [θ_d; θ̇_d].
    tip : PiecewisePolynomial
        [x_d] (3 rows), the quintics of eq. (14) shifted in time, held in the dwells.
    ends : list of ndarray
        The desired configuration at the end of each segment, from which the next starts.
    """
    from diagrams.planning.trajectory import quintic_tip_path

    q_from = np.asarray(scenario.start_configuration() if q_start is None else q_start, float)
    joint = tip = None
    ends = []
    for seg in segments:
        fit = _segment_fit(scenario, seg, q_from)
        T = seg.duration_s
        jt = fit.trajectory
        ts = np.linspace(0.0, T, 6)
        p, _, _ = quintic_tip_path(ts, seg.start, seg.goal, T)
        tt = PiecewisePolynomial.LagrangeInterpolatingPolynomial(ts.tolist(), p.T)
        if joint is None:
            joint, tip = jt, tt
        else:
            jt.shiftRight(joint.end_time())
            tt.shiftRight(tip.end_time())
            joint.ConcatenateInTime(jt)
            tip.ConcatenateInTime(tt)
        q_from = np.asarray(joint.value(joint.end_time())).ravel()
        ends.append(q_from.copy())
        if seg.dwell_s > 0:
            t0 = joint.end_time()
            n = len(q_from)
            hold = np.column_stack([q_from, q_from])
            joint.ConcatenateInTime(PiecewisePolynomial.CubicHermite([t0, t0 + seg.dwell_s], hold, np.zeros((n, 2))))
            g = np.asarray(seg.goal, float)
            tip.ConcatenateInTime(PiecewisePolynomial.ZeroOrderHold([t0, t0 + seg.dwell_s], np.column_stack([g, g])))
    return joint, tip, ends


# --------------------------------------------------------------------------- #
# Per-segment numbers
# --------------------------------------------------------------------------- #
def segment_stats(t, q, tau, tip_desired, segments, final_q, extra=None) -> list:
    """Per-segment peak |τ| per joint, largest tip error and final tip error.

    Parameters
    ----------
    t : ndarray (k,)
        Sample times (s), increasing.
    q, tau : ndarray (k, n)
        Joint angles (rad) and commanded torques (Nm) at those times.
    tip_desired : ndarray (k, 3)
        x_d (m).
    segments : list of ResolvedSegment
    final_q : list of ndarray (n,)
        The joint angles at each segment's last instant.
    extra : list of run_stats.RunStats, optional
        Per segment, maxima over instants that are not samples (the
        :class:`~diagrams.systems.run_monitor.RunMonitor`'s, just after gain updates),
        folded in.

    Returns
    -------
    list of dict
        ``max_abs_torque_Nm`` (n), ``max_tip_error_m``, ``final_tip_error_m``
        per segment; a sample at a boundary counts for both segments.
    """
    t = np.asarray(t, float)
    tau = np.asarray(tau, float)
    err = np.linalg.norm(forward_kinematics(np.asarray(q, float)) - np.asarray(tip_desired, float), axis=1)
    out = []
    for k, seg in enumerate(segments):
        eps = 1e-9 * max(1.0, seg.t_end_s)
        mask = (t >= seg.t_start_s - eps) & (t <= seg.t_end_s + eps)
        peaks = np.abs(tau[mask]).max(axis=0) if mask.any() else np.zeros(tau.shape[1])
        worst = float(err[mask].max()) if mask.any() else 0.0
        if extra is not None and extra[k] is not None:
            peaks = np.maximum(peaks, extra[k].max_abs_torque_Nm)
            worst = max(worst, float(extra[k].max_tip_error_m))
        final_err = float(np.linalg.norm(forward_kinematics(np.asarray(final_q[k], float)) - np.asarray(seg.goal, float)))
        out.append({"max_abs_torque_Nm": peaks.tolist(), "max_tip_error_m": worst, "final_tip_error_m": final_err})
    return out


@dataclass
class BoundarySwitch:
    """What changed at one segment boundary, read from the contexts just before and just after."""

    time_s: float
    segment: int  #: the segment that starts here
    plant_payload_kg: tuple  #: (before, after), from the simulated plant's context
    controller_payload_kg: tuple  #: (before, after), the GainUpdater's parameter
    pole_scale: tuple  #: (before, after), the GainUpdater's parameter
    plant_mass_matrix: tuple  #: (before, after) M(θ) of the simulated plant at the boundary state
    gains: tuple  #: (before, after) the held gain vector
    torque: tuple  #: (before, after) the commanded torque (Nm)
    acceleration: tuple  #: (before, after) θ̈ of the simulated plant (rad/s²), its time derivatives


@dataclass
class TaskResult(SimulationResult):
    """A task's run: a :class:`~diagrams.simulation.diagram.SimulationResult` over the whole task, and its segments."""

    segments: list = field(default_factory=list)  #: ResolvedSegment
    segment_numbers: list = field(default_factory=list)  #: dicts of :func:`segment_stats` at full resolution
    #: (t, q, v) of the plant at the end of each chunk (each segment's last instant), from the context
    boundary_states: list = field(default_factory=list)
    #: per boundary (each segment start after the first): a :class:`BoundarySwitch`
    switches: list = field(default_factory=list)

    @property
    def boundary_times_s(self) -> list:
        """Start times of the segments after the first (s)."""
        return [s.t_start_s for s in self.segments[1:]]

    def segments_summary(self) -> list:
        out = []
        for seg, num in zip(self.segments, self.segment_numbers):
            rec = {
                "index": seg.index,
                "start_m": list(seg.start),
                "goal_m": list(seg.goal),
                "t_start_s": seg.t_start_s,
                "t_move_end_s": seg.t_move_end_s,
                "t_end_s": seg.t_end_s,
                "duration_s": seg.duration_s,
                "duration_auto": seg.auto,
                "dwell_s": seg.dwell_s,
                "distance_m": seg.distance_m,
                "omega_rad_s": seg.omega_rad_s,
                "payload_mass_kg": seg.payload_mass_kg,
                "controller_payload_mass_kg": seg.controller_payload_mass_kg,
                **num,
            }
            if seg.plan is not None:
                rec["plan"] = {
                    "binding_rule": seg.plan.binding_rule,
                    "iterations": seg.plan.iterations,
                    "peak_torque_Nm": seg.plan.peak_torque_Nm,
                    "target_peak_torque_Nm": seg.plan.target_peak_torque_Nm,
                }
            out.append(rec)
        return out

    def save_npz(self, path) -> None:
        """The logged samples (:meth:`SimulationResult.save_npz`) and ``segment_times_s``: (start, move end, end) per segment."""
        import io

        buf = io.BytesIO()
        super().save_npz(buf)
        buf.seek(0)
        with np.load(buf) as data:
            arrays = dict(data)
        arrays["segment_times_s"] = np.array([[s.t_start_s, s.t_move_end_s, s.t_end_s] for s in self.segments]).reshape(-1, 3)
        np.savez(path, **arrays)

    def summary(self) -> dict:
        out = super().summary()
        out["task_time_s"] = self.segments[-1].t_end_s if self.segments else 0.0
        out["segments"] = self.segments_summary()
        return out


def simulate_task(
    scenario: Scenario,
    progress=None,
    meshcat=None,
    chunks: int = 20,
    log_gains: bool = False,
    progress_interval_s: float = 1.0,
    controller: str = "primitives",
    segments: list | None = None,
) -> TaskResult:
    """Run a task scenario in one diagram and one simulator (see the module notes).

    Parameters
    ----------
    scenario : Scenario
        With a non-empty ``task``.
    progress, meshcat, chunks, log_gains, progress_interval_s, controller
        As :func:`diagrams.simulation.diagram.simulate`.
    segments : list of ResolvedSegment, optional
        Already resolved (:func:`resolve_task`); planned here otherwise.

    Returns
    -------
    TaskResult
    """
    from diagrams.arm.model import payload_mass, set_payload_mass
    from diagrams.simulation.diagram import build_diagram, simulate

    validate(scenario)
    if not scenario.task:
        raise ValueError("simulate_task needs a scenario with a task")
    segs = resolve_task(scenario) if segments is None else segments
    first = segs[0]
    total = segs[-1].t_end_s
    base = dataclasses.replace(
        segment_scenario(scenario, first.start, first.goal, first.duration_s, first.payload_mass_kg, first.omega_rad_s),
        sim_time_s=total,
    )
    arm = build_diagram(base, meshcat=meshcat, log_gains=log_gains, reference="trajectory", controller=controller)
    if arm.reference_path != "trajectory":
        raise ValueError("task[0]: the joint reference cannot be fitted as a trajectory")
    joint, tip, _ends = task_references(scenario, segs, arm.q_start)
    arm.set_trajectories(joint, tip)
    arm.reference_fit = None
    omega0 = first.omega_rad_s if first.omega_rad_s is not None else None

    plant, updater, monitor = arm.plant, arm.gain_updater, arm.monitor
    n = plant.num_positions()
    states, switches, snapshots, captured = [], [], [], {}
    # The torque just after each gain update, recorded by the updater (diagrams.simulation.diagram.TORQUE_AFTER_UPDATE):
    # split at the boundaries by update index; a boundary's own update (update_now) starts the next segment.
    after_log = arm.step_loggers.get(TORQUE_AFTER_UPDATE)
    splits = []

    def record(context):
        pc = plant.GetMyContextFromRoot(context)
        x = plant.GetPositionsAndVelocities(pc)
        states.append((context.get_time(), x[:n].copy(), x[n:].copy()))
        captured["context"] = context

    def read(context):
        pc = plant.GetMyContextFromRoot(context)
        uc = updater.GetMyContextFromRoot(context)
        return (
            payload_mass(plant, pc),
            updater.model_payload_mass(uc),
            updater.pole_scale(uc),
            plant.CalcMassMatrix(pc),
            np.array(updater.GetOutputPort("gains").Eval(uc)),
            np.array(arm.controller.GetOutputPort("torque").Eval(arm.controller.GetMyContextFromRoot(context))),
            plant.EvalTimeDerivatives(pc).get_vector().CopyToVector()[n:],
        )

    def switch_to(seg):
        def action(context):
            record(context)
            before = read(context)
            if monitor is not None:  # the monitor's maxima so far are the ending segment's; start afresh
                mc = monitor.GetMyMutableContextFromRoot(context)
                snapshots.append(monitor.stats(mc))
                monitor.reset(mc)
            if after_log is not None:
                splits.append(updater.update_count(updater.GetMyContextFromRoot(context)))
            set_payload_mass(plant, plant.GetMyMutableContextFromRoot(context), seg.payload_mass_kg)
            uc = updater.GetMyMutableContextFromRoot(context)
            updater.set_model_payload_mass(uc, seg.controller_payload_mass_kg)
            if seg.omega_rad_s is None:
                scale = 1.0 if omega0 is None else scenario.omega_rad_s / omega0
            else:
                scale = seg.omega_rad_s / (omega0 if omega0 is not None else scenario.omega_rad_s)
            updater.set_pole_scale(uc, scale)
            updater.update_now(uc)
            if monitor is not None:
                monitor.fold_final(monitor.GetMyMutableContextFromRoot(context))
            after = read(context)
            switches.append(BoundarySwitch(context.get_time(), seg.index, *zip(before, after)))

        return action

    boundaries = [(seg.t_start_s, switch_to(seg)) for seg in segs[1:]] + [(total, record)]
    result = simulate(
        base, progress=progress, meshcat=meshcat, chunks=chunks, diagram=arm, progress_interval_s=progress_interval_s,
        boundaries=boundaries,
    )
    context = captured["context"]
    logs = {name: logger.FindLog(context) for name, logger in arm.step_loggers.items()}
    ts = logs["state"].sample_times()
    x = logs["state"].data().T
    finals = [s[1] for s in states]
    finals[-1] = result.final_q  # after the pending events at the end (none change the state)
    if monitor is not None:
        snapshots.append(monitor.stats(monitor.GetMyContextFromRoot(context)))
    if after_log is not None and snapshots:  # each segment's torques just after its gain updates
        after = after_log.FindLog(context).data().T
        for k, (lo, hi) in enumerate(zip([0] + splits, splits + [len(after)])):
            snapshots[k] = run_stats.with_torques(snapshots[k], after[lo:hi])
    numbers = segment_stats(
        ts, x[:, :n], logs["torque"].data().T, logs["tip_desired"].data().T[:, :3], segs, finals, snapshots or None
    )
    fields_ = {f.name: getattr(result, f.name) for f in dataclasses.fields(SimulationResult)}
    for snap in snapshots[:-1]:  # the monitor was restarted at each boundary: fold the earlier segments back in
        fields_["stats"] = run_stats.combine(fields_["stats"], snap)
    fields_["goal"] = np.asarray(segs[-1].goal, float)
    return TaskResult(**fields_, segments=segs, segment_numbers=numbers, boundary_states=states, switches=switches)
