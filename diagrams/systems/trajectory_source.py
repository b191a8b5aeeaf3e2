"""QuinticTrajectorySource: the minimum-jerk tip path of eq. (14) as a Drake source."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from diagrams.planning.trajectory import minimum_jerk_profile


class QuinticTrajectorySource(LeafSystem):
    """Outputs the desired tip position, velocity and acceleration of eq. (14).

    The path runs from ``start`` at t = 0 to ``goal`` at t = T and holds the goal
    afterwards.  Every output depends on time only.

    Parameters
    ----------
    start, goal : array_like, shape (3,)
        x_i and x_f (m).
    duration_s : float
        T (s), finite and > 0.

    Raises
    ------
    ValueError
        Ends that are not 3-vectors, or a bad T.

    Output ports
    ------------
    position (3)      m
    velocity (3)      m/s
    acceleration (3)  m/s²
    tip_state (6)     [position; velocity], the layout of Drake's
                      ``TrajectorySource(..., output_derivative_order=1)``,
                      so either source can drive the references
    """

    def __init__(self, start, goal, duration_s: float):
        super().__init__()
        self._start = np.asarray(start, dtype=float).copy()
        if self._start.shape != (3,) or np.shape(goal) != (3,):  # before Δ: ends of other shapes do not broadcast
            raise ValueError(f"start and goal must be 3-vectors, got {np.shape(start)} and {np.shape(goal)}")
        self._delta = np.asarray(goal, dtype=float) - self._start
        minimum_jerk_profile(0.0, duration_s)  # validates T
        self._T = float(duration_s)
        self._goal = np.asarray(goal, dtype=float).copy()
        self._start_list = self._start.tolist()  # plain floats for the hot path
        self._goal_list = self._goal.tolist()
        self._delta_list = self._delta.tolist()
        t = {self.time_ticket()}
        self.DeclareVectorOutputPort("position", BasicVector(3), self._calc_position, prerequisites_of_calc=t)
        self.DeclareVectorOutputPort("velocity", BasicVector(3), self._calc_velocity, prerequisites_of_calc=t)
        self.DeclareVectorOutputPort("acceleration", BasicVector(3), self._calc_acceleration, prerequisites_of_calc=t)
        self.DeclareVectorOutputPort("tip_state", BasicVector(6), self._calc_tip_state, prerequisites_of_calc=t)

    @property
    def duration_s(self) -> float:
        """T (s)."""
        return self._T

    def _calc_position(self, context, output):
        s, _, _ = minimum_jerk_profile(context.get_time(), self._T)
        # (1 − s)·start + s·goal is exact at both ends (start + s·Δ is not at s = 1).
        output.SetFromVector((1.0 - s) * self._start + s * self._goal)

    def _calc_velocity(self, context, output):
        _, s_dot, _ = minimum_jerk_profile(context.get_time(), self._T)
        output.SetFromVector(s_dot * self._delta)

    def _calc_tip_state(self, context, output):
        s, s_dot, _ = minimum_jerk_profile(context.get_time(), self._T)
        (x0, y0, z0), (x1, y1, z1), (dx, dy, dz) = self._start_list, self._goal_list, self._delta_list
        r = 1.0 - s
        output.SetFromVector(np.array([r * x0 + s * x1, r * y0 + s * y1, r * z0 + s * z1, s_dot * dx, s_dot * dy, s_dot * dz]))

    def _calc_acceleration(self, context, output):
        _, _, s_ddot = minimum_jerk_profile(context.get_time(), self._T)
        output.SetFromVector(s_ddot * self._delta)
