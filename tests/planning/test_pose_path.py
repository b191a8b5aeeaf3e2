"""Tests of :mod:`diagrams.planning.pose_path`.

The full arm's tool-pose path: eq. (14) for the position, the geodesic for the orientation.
"""

import math

import numpy as np
import pytest
from pydrake.math import RollPitchYaw, RotationMatrix

from diagrams.arm.seven_dof import pose_kinematics as fk
from diagrams.planning import pose_path as pp
from diagrams.planning.pose_path import pose_path
from diagrams.planning.trajectory import minimum_jerk_profile, quintic_tip_path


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


# --------------------------------------------------------------------------- #
# The pieces: geodesic, Rodrigues, the times of fractions, the scenario helpers
# --------------------------------------------------------------------------- #
def test_geodesic_axis_and_angle_against_drake_angle_axis():
    a, b = [0.3, -0.2, 1.0], [1.1, 0.4, -0.5]
    R0, k, phi = pp.geodesic(a, b)
    aa = (RotationMatrix(RollPitchYaw(a)).inverse() @ RotationMatrix(RollPitchYaw(b))).ToAngleAxis()
    np.testing.assert_allclose(R0, RotationMatrix(RollPitchYaw(a)).matrix(), atol=1e-15)
    assert phi == pytest.approx(aa.angle(), abs=1e-12)
    np.testing.assert_allclose(k, aa.axis(), atol=1e-12)
    R0, k, phi = pp.geodesic(a, a)
    assert phi == 0.0 and k.tolist() == [0.0, 0.0, 1.0]
    # a turn of π − 2e-3 is allowed, π − 0.5e-3 refused in one line naming both
    pp.geodesic([0, 0, 0], [0, 0, math.pi - 2e-3])
    with pytest.raises(ValueError, match=r"within 0.001 rad of a half turn") as e:
        pp.geodesic([0, 0, 0], [0, 0, math.pi - 0.5e-3])
    assert "start_rpy [0.0, 0.0, 0.0]" in str(e.value) and "\n" not in str(e.value)


def test_rotation_about_is_rodrigues_by_hand():
    R = pp.rotation_about(np.array([0.0, 0.0, 1.0]), 0.3)
    c, s = math.cos(0.3), math.sin(0.3)
    np.testing.assert_allclose(R, [[c, -s, 0], [s, c, 0], [0, 0, 1]], atol=1e-15)
    k = np.array([1.0, 2.0, -2.0]) / 3.0
    Rs = pp.rotation_about(k, np.array([0.0, 0.7, -1.2]))
    assert Rs.shape == (3, 3, 3)
    np.testing.assert_allclose(Rs[0], np.eye(3), atol=0)
    for ang, Ri in zip([0.7, -1.2], Rs[1:]):
        aa = RotationMatrix(Ri).ToAngleAxis()
        np.testing.assert_allclose(aa.angle() * aa.axis(), ang * k, atol=1e-12)
        np.testing.assert_allclose(Ri @ k, k, atol=1e-15)


def test_pose_path_position_and_angular_velocity_by_hand():
    a, b, T = [0.3, -0.2, 1.0], [1.1, 0.4, -0.5], 4.0
    t = np.array([-1.0, 0.0, 1.3, 2.0, 4.0, 5.0])
    path = pp.pose_path(t, [0, 1, 0], [1, 1, 0.5], a, b, T)
    p, v, _ = quintic_tip_path(t, [0, 1, 0], [1, 1, 0.5], T)
    np.testing.assert_allclose(path.position, p, atol=0)
    np.testing.assert_allclose(path.velocity, v, atol=0)
    R0, k, phi = pp.geodesic(a, b)
    _, s_dot, _ = minimum_jerk_profile(t, T)
    np.testing.assert_allclose(path.angular_velocity, s_dot[:, None] * phi * (R0 @ k)[None, :], atol=1e-15)
    np.testing.assert_allclose(path.rotation[0], R0, atol=1e-15)  # held before t = 0
    np.testing.assert_allclose(path.rotation[-1], RotationMatrix(RollPitchYaw(b)).matrix(), atol=1e-14)  # and after T
    # ω is the derivative of R: (R(t + h) − R(t − h)) / 2h = [ω]× R
    h = 1e-6
    Rp, Rm = pp.pose_path([1.3 + h, 1.3 - h], [0, 1, 0], [1, 1, 0.5], a, b, T).rotation
    W = (Rp - Rm) / (2 * h) @ path.rotation[2].T
    np.testing.assert_allclose([W[2, 1], W[0, 2], W[1, 0]], path.angular_velocity[2], atol=1e-7)


def test_times_of_fractions_invert_the_time_scaling():
    T = 3.0
    frac = np.array([0.0, 0.1, 0.5, 0.93, 1.0])
    t = pp.times_of_fractions(frac, T)
    np.testing.assert_allclose(minimum_jerk_profile(t, T)[0], frac, atol=1e-14)
    assert t[2] == pytest.approx(1.5, abs=1e-12)
    assert t[0] == pytest.approx(0.0, abs=1e-12)
    # s is flat at the ends (1 − s ~ 10 (1 − τ)³), so t is found only to where s rounds to 1
    assert t[-1] == pytest.approx(T, abs=1e-5)


def test_scenario_helpers_read_the_scenario():
    from types import SimpleNamespace

    s = SimpleNamespace(start=[0.5, 1.0, 0.4], goal=[0.2, 1.2, 0.6], start_rpy=None, goal_rpy=[0.1, 0.2, 0.3], duration_s=4.0)
    assert pp.pose_rpys(s) == ([0.0, 0.0, 0.0], [0.1, 0.2, 0.3])
    s2 = SimpleNamespace(**{**vars(s), "start_rpy": [0.3, 0.0, 0.0], "goal_rpy": None})
    assert pp.pose_rpys(s2) == ([0.3, 0.0, 0.0], [0.0, 0.0, 0.0])
    path = pp.scenario_pose_path(s, np.array([2.0]))
    direct = pp.pose_path(np.array([2.0]), s.start, s.goal, [0, 0, 0], [0.1, 0.2, 0.3], 4.0)
    np.testing.assert_allclose(path.rotation, direct.rotation, atol=0)
    w = pp.wrist_centre_at_fractions(s, np.array([0.0, 0.5, 1.0]))
    R1 = RotationMatrix(RollPitchYaw([0.1, 0.2, 0.3])).matrix()
    np.testing.assert_allclose(w[0], np.array(s.start) - 0.2 * np.array([0, 0, 1.0]), atol=1e-12)
    np.testing.assert_allclose(w[2], np.array(s.goal) - 0.2 * R1[:, 2], atol=1e-12)
    mid = pp.pose_path(pp.times_of_fractions(np.array([0.5]), 4.0), s.start, s.goal, [0, 0, 0], [0.1, 0.2, 0.3], 4.0)
    np.testing.assert_allclose(w[1], mid.position[0] - 0.2 * mid.rotation[0][:, 2], atol=1e-12)
