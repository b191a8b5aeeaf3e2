"""Teleoperation in Meshcat: sliders for the tip (and tool orientation), the orbit angle and the branch.

A thin loop over one pure function.  :func:`teleop_step` turns a slider
reading into a configuration with the closed-form IK (the Fig. 2 tree of
:mod:`diagrams.arm.kinematics` for the positioning arm, the full-pose IK of
:mod:`diagrams.arm.seven_dof.pose_kinematics` for the 7-DOF arm):

* a requested orbit angle θ3 outside the feasible set at the wrist centre
  (Fig. 3, :func:`diagrams.arm.kinematics.orbit_angle_limits`) is clamped to the
  nearest feasible one, and the result says so (``clamped``, with the requested
  and the used angle);
* the branch is either chosen (each label +1 or −1) or left free (0, "auto"):
  among the solutions whose labels match the fixed ones, the one nearest the
  previous configuration (after 2π shifts per joint, as
  :func:`diagrams.arm.kinematics.nearest_solution`) is returned, so that the arm
  moves continuously as the sliders move;
* an unreachable target does not raise: the last valid configuration is
  returned with ``reachable=False`` and the reason;
* the elbow's self-motion circle (Section 3 of ``notebooks/01_kinematics``) is
  returned as the elbow positions along the feasible orbit angles, one arc per
  feasible interval, about the wrist centre.

:class:`Teleop` owns a Meshcat, a plant + SceneGraph + MeshcatVisualizer
diagram of the chosen arm, and the sliders; :meth:`Teleop.step` reads the
sliders, calls :func:`teleop_step`, sets the plant's positions and publishes,
and draws the circle and the markers (``/teleop/...``).  :meth:`Teleop.run`
polls at about 30 Hz until the Stop button is clicked or the time is up.

Meshcat paths
-------------
``/teleop/target``
    A small sphere at the requested tip (the tool frame for the full arm).
``/teleop/self_motion/arc0``, ``arc1``
    The self-motion circle: green, or orange while the orbit angle is clamped.
``/teleop/clamped``
    A red halo (translucent sphere) at the elbow, visible only while the orbit angle is clamped.
``/teleop/unreachable``
    A translucent red sphere at the requested tip, visible only while the
    target is out of reach (the arm then stays at its last valid pose).
"""

from __future__ import annotations

import math
import time
from typing import NamedTuple

import numpy as np

from diagrams.arm.seven_dof import pose_kinematics as fk
from diagrams.arm import kinematics as kin
from diagrams.arm.parameters import JOINT_NAMES, NASA_ARM
from diagrams.arm.seven_dof.geometry import FULL_JOINT_NAMES, TOOL_LENGTH_M
from diagrams.arm.model import add_arm_with_scene_graph
from diagrams.arm.seven_dof.drake_model import add_full_arm_with_scene_graph

__all__ = [
    "ARMS",
    "BRANCH_SLIDERS",
    "ORBIT_SLIDER",
    "RPY_SLIDERS",
    "STOP_BUTTON",
    "TIP_SLIDERS",
    "Teleop",
    "TeleopPose",
    "clamp_orbit_angle",
    "self_motion_arcs",
    "teleop_step",
]

ARMS = ("positioning", "full")
TIP_SLIDERS = ("tip x (m)", "tip y (m)", "tip z (m)")
RPY_SLIDERS = ("roll (rad)", "pitch (rad)", "yaw (rad)")
ORBIT_SLIDER = "orbit angle (rad)"
#: Branch sliders: -1, +1, or 0 for "auto" (the nearest to the previous pose).
BRANCH_SLIDERS = ("elbow branch", "shoulder branch", "wrist branch")
STOP_BUTTON = "Stop"
#: Polling rate of :meth:`Teleop.run` (Hz).
POLL_RATE_HZ = 30.0
#: Points per self-motion arc.
CIRCLE_POINTS = 73

_L1, _L2 = NASA_ARM.L1_m, NASA_ARM.L2_m
_TWO_PI = 2.0 * math.pi


class TeleopPose(NamedTuple):
    """The outcome of one :func:`teleop_step`.

    Attributes
    ----------
    q : ndarray, shape (n,)
        Joint angles (rad), n = 4 (positioning) or 7 (full).  The last valid
        configuration when the target is unreachable.
    reachable : bool
        False when the target is out of reach; ``q`` is then ``q_prev``.
    clamped : bool
        True when the requested orbit angle was infeasible and was clamped.
    requested_orbit_angle_rad, orbit_angle_rad : float
        The requested θ3, and the θ3 used (equal unless clamped; θ3 of ``q``
        when unreachable).
    branch : tuple of int
        The labels of ``q``: (elbow, shoulder) or (elbow, shoulder, wrist).
    wrist_centre_m : ndarray, shape (3,)
        The positioning arm's tip (the wrist centre) of ``q``.
    circle_orbit_angles_rad : tuple of ndarray
        One array of θ3 per feasible interval (one for a complete orbit, two otherwise).
    circle_q : tuple of ndarray, each (k, 4)
        The positioning joints θ1..θ4 along each arc, on the branch of ``q``.
    circle_m : tuple of ndarray, each (k, 3)
        The elbow positions along each arc (m).
    message : str
        Empty, or why the pose is not the requested one.
    """

    q: np.ndarray
    reachable: bool
    clamped: bool
    requested_orbit_angle_rad: float
    orbit_angle_rad: float
    branch: tuple
    wrist_centre_m: np.ndarray
    circle_orbit_angles_rad: tuple
    circle_q: tuple
    circle_m: tuple
    message: str


# --------------------------------------------------------------------------- #
# Pure functions
# --------------------------------------------------------------------------- #
def _wrap(a: float) -> float:
    w = math.remainder(a, _TWO_PI)
    return math.pi if w == -math.pi else w


def clamp_orbit_angle(limits: kin.OrbitLimits, orbit_angle: float) -> tuple[float, bool]:
    """The feasible orbit angle nearest ``orbit_angle`` (on the circle), and whether it moved.

    The feasible set (Fig. 3) is ``|θ3| ≤ α`` or ``|θ3 − π| ≤ α`` (mod 2π);
    an infeasible angle goes to the nearer edge of the nearer interval.  The
    result is in the same turn as the request (it differs from it by less than π/2).

    Parameters
    ----------
    limits : diagrams.arm.kinematics.OrbitLimits
        For a single point.
    orbit_angle : float
        Requested θ3 (rad).
    """
    a = float(orbit_angle)
    if bool(limits.contains(a)):
        return a, False
    w = _wrap(a)
    centre = math.pi * round(w / math.pi)  # −π, 0 or π: the centre of the nearer interval
    alpha = float(limits.half_width_rad)
    used = centre + math.copysign(alpha, w - centre)
    return a + (used - w), True


def self_motion_arcs(wrist_centre, elbow: int, shoulder: int, n: int = CIRCLE_POINTS, *, L1: float = _L1, L2: float = _L2):
    """The elbow's self-motion circle at a wrist centre: one arc per feasible orbit interval.

    Parameters
    ----------
    wrist_centre : array_like, shape (3,)
        A reachable tip of the positioning arm (m).
    elbow, shoulder : {+1, -1}
        The positioning branch that traces the arcs.
    n : int
        Points per arc (≥ 2).
    L1, L2 : float
        Link lengths (m); default: the NASA arm's.

    Returns
    -------
    angles, q, elbow_m : tuple of ndarray
        Per arc: θ3 (k,), θ1..θ4 (k, 4) and the elbow positions (k, 3) (m).
        Every elbow point is at L1 from the shoulder and L2 from the wrist centre.
    """
    if int(n) < 2:
        raise ValueError(f"points per arc must be >= 2, got {n!r}")
    w = np.asarray(wrist_centre, dtype=float)
    limits = kin.orbit_angle_limits(w, L1=L1, L2=L2)
    intervals = limits.intervals()
    if len(intervals) == 1:
        intervals = [(-math.pi, math.pi)]  # the closed circle
    angles, qs, elbows = [], [], []
    for lo, hi in intervals:
        t = np.linspace(lo, hi, int(n))
        res = kin.inverse_kinematics(np.broadcast_to(w, (t.size, 3)), t, elbow, shoulder, L1=L1, L2=L2, errors="mask")
        ok = res.valid  # the edges are feasible to rounding; drop any point that is not
        t, q = t[ok], res.q[ok]
        angles.append(t)
        qs.append(q)
        elbows.append(kin.elbow_position(q, L1=L1))
    return tuple(angles), tuple(qs), tuple(elbows)


def _check_arm(arm: str) -> str:
    if arm not in ARMS:
        raise ValueError(f"arm must be one of {', '.join(ARMS)}, got {arm!r}")
    return arm


def _branch_constraint(branch, n_labels: int) -> tuple:
    if isinstance(branch, str):
        if branch != "auto":
            raise ValueError(f"branch must be 'auto' or {n_labels} values in {{-1, 0, +1}}, got {branch!r}")
        return (0,) * n_labels
    try:
        values = tuple(branch)
    except TypeError:
        values = (branch,)
    if len(values) != n_labels or any(v not in (-1, 0, 1) for v in values):
        raise ValueError(f"branch must be 'auto' or {n_labels} values in {{-1, 0, +1}} (0: auto), got {branch!r}")
    return tuple(int(v) for v in values)


def teleop_step(
    arm: str,
    tip,
    rpy,
    orbit_angle: float,
    branch="auto",
    q_prev=None,
    *,
    n_circle: int = CIRCLE_POINTS,
    tool_length_m: float = TOOL_LENGTH_M,
) -> TeleopPose:
    """One teleoperation update: closed-form IK with orbit clamping and branch continuity.

    Parameters
    ----------
    arm : {"positioning", "full"}
        The 4-DOF positioning arm (``tip`` is the wrist centre, eq. 1) or the
        7-DOF arm (``tip`` is the tool frame, oriented by ``rpy``).
    tip : array_like, shape (3,)
        Target position (m).
    rpy : array_like, shape (3,), or None
        Tool orientation as Drake's ``RollPitchYaw`` (rad); full arm only
        (ignored for the positioning arm; None means 0 0 0).
    orbit_angle : float
        Requested θ3 (rad); clamped to the nearest feasible one (Fig. 3).
    branch : "auto" or sequence of {-1, 0, +1}
        (elbow, shoulder) or (elbow, shoulder, wrist); 0 leaves a label free.
        Free labels are chosen so that q is nearest ``q_prev``.
    q_prev : array_like, shape (n,), or None
        The previous configuration: the reference for continuity (each
        candidate is shifted by 2π per joint toward it) and the pose kept when
        the target is unreachable.
    n_circle : int
        Points per self-motion arc.
    tool_length_m : float
        Full arm only: wrist centre to tool frame (m).

    Returns
    -------
    TeleopPose

    Raises
    ------
    ValueError
        For a bad argument (unknown arm or branch, non-finite target), or an
        unreachable target with no ``q_prev`` to fall back on.
    """
    _check_arm(arm)
    full = arm == "full"
    n_joints = len(FULL_JOINT_NAMES) if full else len(JOINT_NAMES)
    labels = _branch_constraint(branch, 3 if full else 2)
    p = np.asarray(tip, dtype=float)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise ValueError(f"tip must be 3 finite numbers (m), got {tip!r}")
    theta3 = float(orbit_angle)
    if not math.isfinite(theta3):
        raise ValueError(f"orbit angle must be finite, got {orbit_angle!r}")
    if q_prev is not None:
        q_prev = np.asarray(q_prev, dtype=float)
        if q_prev.shape != (n_joints,) or not np.all(np.isfinite(q_prev)):
            raise ValueError(f"q_prev must be {n_joints} finite joint angles (rad), got {q_prev!r}")
    if full:
        R = fk.rpy_to_rotation(np.zeros(3) if rpy is None else rpy)
        w = fk.wrist_centre(p, R, tool_length_m)
    else:
        w = p
    try:
        limits = kin.orbit_angle_limits(w)
    except kin.UnreachableError as exc:
        if q_prev is None:
            raise
        text = str(exc)
        if full:
            text = text.replace("tip position", "wrist centre", 1)
        label = fk.branch_of(fk.wrap_angle(q_prev)) if full else kin.branch_of(fk.wrap_angle(q_prev))
        return _pose_of(q_prev, label, False, False, theta3, float(q_prev[2]), n_circle, text)

    used, clamped = clamp_orbit_angle(limits, theta3)
    if full:
        solutions = fk.all_solutions(p, R, used, tool_length_m=tool_length_m)
    else:
        solutions = kin.all_solutions(w, used)
    candidates = [(b, q) for b, q in solutions.items() if all(c == 0 or c == v for c, v in zip(labels, b))]
    if q_prev is None:
        label, q = candidates[0]
    else:
        best = math.inf
        for b, qb in candidates:
            qs = qb + _TWO_PI * np.round((q_prev - qb) / _TWO_PI)
            d = float(np.sum((qs - q_prev) ** 2))
            if d < best:
                best, q, label = d, qs, b
    message = ""
    if clamped:
        message = f"orbit angle {theta3:.6g} rad is infeasible here ({limits.describe()}); using {used:.6g} rad"
    return _pose_of(q, label, True, clamped, theta3, used, n_circle, message)


def _pose_of(q, label, reachable, clamped, requested, used, n_circle, message) -> TeleopPose:
    """Assemble a TeleopPose; ``label`` is the branch of ``q`` (its angles may be shifted by 2π)."""
    q = np.array(q, dtype=float)
    b = label
    w = kin.forward_kinematics(q[: len(JOINT_NAMES)])
    angles, qs, elbows = self_motion_arcs(w, b.elbow, b.shoulder, n_circle)
    return TeleopPose(
        q=q,
        reachable=bool(reachable),
        clamped=bool(clamped),
        requested_orbit_angle_rad=float(requested),
        orbit_angle_rad=float(used),
        branch=tuple(int(x) for x in b),
        wrist_centre_m=w,
        circle_orbit_angles_rad=angles,
        circle_q=qs,
        circle_m=elbows,
        message=message,
    )


# --------------------------------------------------------------------------- #
# The Meshcat loop
# --------------------------------------------------------------------------- #
_GREEN = (0.1, 0.7, 0.2, 1.0)
_ORANGE = (1.0, 0.55, 0.0, 1.0)
_RED_HALO = (0.9, 0.1, 0.1, 0.6)
_RED_TRANSLUCENT = (0.9, 0.1, 0.1, 0.35)
_GREY = (0.3, 0.3, 0.3, 1.0)

#: Starting targets: the start of the paper's path (Figs. 4-6), on its branch.
_START_TIP = (-0.8, 1.0, 0.6)
_START_BRANCH = {"positioning": (-1, 1), "full": (-1, 1, 1)}


class Teleop:
    """Sliders in Meshcat that drive the arm through :func:`teleop_step`.

    Parameters
    ----------
    arm : {"positioning", "full"}
        The 4-DOF SDF (``redundant_arm.sdf``) or the 7-DOF one.
    meshcat : pydrake.geometry.Meshcat, optional
        Default: a new Meshcat server (its URL is :attr:`web_url`).
    tip, rpy, orbit_angle : optional
        The sliders' starting values (default: the start of the paper's path,
        tool orientation 0 0 0, θ3 = 0).

    Attributes
    ----------
    pose : TeleopPose
        The latest pose shown.
    plant, diagram, context
        The Drake model (a plant with its SceneGraph and a MeshcatVisualizer).
    """

    def __init__(self, arm: str = "positioning", meshcat=None, *, tip=None, rpy=None, orbit_angle: float = 0.0):
        from pydrake.geometry import Meshcat
        from pydrake.systems.framework import DiagramBuilder
        from pydrake.geometry import MeshcatVisualizer

        self.arm = _check_arm(arm)
        full = arm == "full"
        self.meshcat = Meshcat() if meshcat is None else meshcat
        builder = DiagramBuilder()
        if full:

            self.plant, scene_graph = add_full_arm_with_scene_graph(builder)
        else:

            self.plant, scene_graph = add_arm_with_scene_graph(builder)
        self.visualizer = MeshcatVisualizer.AddToBuilder(builder, scene_graph, self.meshcat)
        self.diagram = builder.Build()
        self.context = self.diagram.CreateDefaultContext()
        self._plant_context = self.plant.GetMyMutableContextFromRoot(self.context)
        self.n_joints = self.plant.num_positions()

        tip = np.array(_START_TIP if tip is None else tip, dtype=float)
        rpy = np.zeros(3) if rpy is None else np.asarray(rpy, dtype=float)
        reach = _L1 + _L2 + (TOOL_LENGTH_M if full else 0.0)
        self.slider_names = list(TIP_SLIDERS) + (list(RPY_SLIDERS) if full else []) + [ORBIT_SLIDER]
        self.branch_slider_names = list(BRANCH_SLIDERS[: 3 if full else 2])
        for name, value in zip(TIP_SLIDERS, tip):
            self.meshcat.AddSlider(name, -reach, reach, 0.01, float(value))
        if full:
            for name, value in zip(RPY_SLIDERS, rpy):
                self.meshcat.AddSlider(name, -math.pi, math.pi, 0.01, float(value))
        self.meshcat.AddSlider(ORBIT_SLIDER, -math.pi, math.pi, 0.01, float(orbit_angle))
        for name in self.branch_slider_names:
            self.meshcat.AddSlider(name, -1.0, 1.0, 1.0, 0.0)  # 0: auto

        start = teleop_step(arm, tip, rpy, orbit_angle, _START_BRANCH[arm], None)
        self.pose = start
        self._last_inputs = None
        self._n_arcs = 0
        self._draw_static_markers()
        self.step()

    # ----------------------------------------------------------------- #
    @property
    def web_url(self) -> str:
        """The Meshcat URL to open in a browser."""
        return self.meshcat.web_url()

    def read_sliders(self) -> dict:
        """The sliders' values: tip (m), rpy (rad, full arm), orbit angle (rad) and branch labels."""
        get = self.meshcat.GetSliderValue
        tip = np.array([get(n) for n in TIP_SLIDERS])
        rpy = np.array([get(n) for n in RPY_SLIDERS]) if self.arm == "full" else None
        branch = tuple(int(round(get(n))) for n in self.branch_slider_names)
        return {"tip": tip, "rpy": rpy, "orbit_angle": get(ORBIT_SLIDER), "branch": branch}

    def step(self) -> TeleopPose:
        """Read the sliders, solve, and (if anything changed) move the arm and redraw; returns the pose."""
        s = self.read_sliders()
        key = (tuple(s["tip"]), None if s["rpy"] is None else tuple(s["rpy"]), s["orbit_angle"], s["branch"])
        if key == self._last_inputs:
            return self.pose
        self._last_inputs = key
        pose = teleop_step(self.arm, s["tip"], s["rpy"], s["orbit_angle"], s["branch"], self.pose.q)
        self.pose = pose
        self.plant.SetPositions(self._plant_context, pose.q)
        self.diagram.ForcedPublish(self.context)
        self._draw(pose, s["tip"])
        return pose

    def run(self, duration_s: float | None = None, rate_hz: float = POLL_RATE_HZ, report=None) -> str:
        """Poll the sliders until Stop is clicked or ``duration_s`` has passed.

        Parameters
        ----------
        duration_s : float, optional
            Stop after this long (s); default: only on Stop or Ctrl-C.
        rate_hz : float
            Polling rate (Hz).
        report : callable, optional
            Called with the :class:`TeleopPose` at the first step and whenever
            its status (reachable, clamped) changes, e.g. to print it.

        Returns
        -------
        str
            ``"stopped"`` or ``"timeout"``.

        Raises
        ------
        ValueError
            A negative or non-finite ``duration_s``, or a ``rate_hz`` that is not
            finite and > 0.
        KeyboardInterrupt
            Ctrl-C is passed on to the caller after the Stop button is removed.
        """
        if duration_s is not None and not (math.isfinite(duration_s) and duration_s >= 0):
            raise ValueError(f"duration must be finite and >= 0 s, got {duration_s!r}")
        if not (math.isfinite(rate_hz) and rate_hz > 0):
            raise ValueError(f"rate must be finite and > 0 Hz, got {rate_hz!r}")
        self.meshcat.AddButton(STOP_BUTTON)  # (re)sets its click count to 0
        period = 1.0 / rate_hz
        t0 = time.monotonic()
        status = None
        try:
            while True:
                if self.meshcat.GetButtonClicks(STOP_BUTTON) > 0:
                    return "stopped"
                if duration_s is not None and time.monotonic() - t0 >= duration_s:
                    return "timeout"
                pose = self.step()
                if report is not None and (pose.reachable, pose.clamped) != status:
                    status = (pose.reachable, pose.clamped)
                    report(pose)
                time.sleep(period)
        finally:
            self.meshcat.DeleteButton(STOP_BUTTON)

    def close(self) -> None:
        """Remove the sliders and the markers (the Meshcat server stays up while referenced)."""
        for name in self.slider_names + self.branch_slider_names:
            self.meshcat.DeleteSlider(name)
        self.meshcat.Delete("/teleop")

    # ----------------------------------------------------------------- #
    def _draw_static_markers(self) -> None:
        from pydrake.geometry import Rgba, Sphere

        self.meshcat.SetObject("/teleop/target", Sphere(0.03), Rgba(*_GREY))
        self.meshcat.SetObject("/teleop/clamped", Sphere(0.12), Rgba(*_RED_HALO))  # larger than the elbow joint
        self.meshcat.SetObject("/teleop/unreachable", Sphere(0.09), Rgba(*_RED_TRANSLUCENT))

    def _draw(self, pose: TeleopPose, tip) -> None:
        from pydrake.geometry import Rgba
        from pydrake.math import RigidTransform

        mc = self.meshcat
        if len(pose.circle_m) != self._n_arcs:
            mc.Delete("/teleop/self_motion")
            self._n_arcs = len(pose.circle_m)
        colour = Rgba(*(_ORANGE if pose.clamped else _GREEN))
        for i, pts in enumerate(pose.circle_m):
            if len(pts) >= 2:
                mc.SetLine(f"/teleop/self_motion/arc{i}", np.asfortranarray(pts.T), 3.0, colour)
        mc.SetTransform("/teleop/target", RigidTransform(np.asarray(tip, dtype=float)))
        mc.SetTransform("/teleop/unreachable", RigidTransform(np.asarray(tip, dtype=float)))
        mc.SetProperty("/teleop/unreachable", "visible", not pose.reachable)
        mc.SetTransform("/teleop/clamped", RigidTransform(kin.elbow_position(pose.q[: len(JOINT_NAMES)])))
        mc.SetProperty("/teleop/clamped", "visible", pose.clamped)
