"""Tests of :mod:`diagrams.planning.pose_path`.

The full arm's tool-pose path: eq. (14) for the position, the geodesic for the orientation.
"""

import numpy as np
from pydrake.math import RollPitchYaw, RotationMatrix

from diagrams.arm.seven_dof import pose_kinematics as fk
from diagrams.planning.pose_path import pose_path


# --------------------------------------------------------------------------- #
# The orientation path and the joint reference
# --------------------------------------------------------------------------- #
def test_orientation_path_is_drakes_slerp_with_the_quintic_s():
    from pydrake.trajectories import PiecewiseQuaternionSlerp

    from diagrams.planning.trajectory import minimum_jerk_profile

    a, b = [1.5, 0.0, 3.14], [3.0, -0.8, 1.57]
    slerp = PiecewiseQuaternionSlerp([0.0, 1.0], [RotationMatrix(RollPitchYaw(a)), RotationMatrix(RollPitchYaw(b))])
    t = np.linspace(0.0, 10.0, 41)
    path = pose_path(t, [0, 1, 0], [1, 1, 0], a, b, 10.0)
    s, s_dot, _ = minimum_jerk_profile(t, 10.0)
    for i in range(len(t)):
        R = slerp.orientation(s[i]).rotation()
        assert fk.rotation_error_rad(path.rotation[i], R) < 1e-12
        w = slerp.angular_velocity(min(s[i], 1.0 - 1e-12)) * s_dot[i]
        np.testing.assert_allclose(path.angular_velocity[i], w, rtol=0, atol=1e-12)
    np.testing.assert_allclose(path.rotation[-1], RotationMatrix(RollPitchYaw(b)).matrix(), atol=1e-14)
