"""Tests of :mod:`diagrams.planning.trajectory`.

The quintic minimum-jerk tip path (eq. 14) and the bandwidth rule that goes with it.
"""

import math

import numpy as np
import pytest

from diagrams.planning.trajectory import bandwidth_rule_rad_s, minimum_jerk_profile, quintic_tip_path


# --------------------------------------------------------------------------- #
# Eq. (14) for any duration, on both code paths, against the polynomial written out.
#
# s(τ) = 10τ³ − 15τ⁴ + 6τ⁵, ṡ = (30τ² − 60τ³ + 30τ⁴)/T, s̈ = (60τ − 180τ² + 120τ³)/T²,
# τ = clip(t/T, 0, 1).  Durations below 1 s matter as much as the paper's 10 s.
# Tolerance 1e-12 relative (a few roundings of a degree-5 polynomial).
# --------------------------------------------------------------------------- #
def by_hand(t, T):
    tau = min(max(t / T, 0.0), 1.0)
    return (
        10 * tau**3 - 15 * tau**4 + 6 * tau**5,
        (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / T,
        (60 * tau - 180 * tau**2 + 120 * tau**3) / T**2,
    )


@pytest.mark.parametrize("T", [0.25, 0.9, 1.0, 3.7, 10.0, 250.0])
def test_profile_is_eq14_for_any_duration_on_both_paths(T):
    ts = np.linspace(-0.2 * T, 1.3 * T, 37)
    arr = np.stack(minimum_jerk_profile(ts, T), -1)
    for k, t in enumerate(ts):
        expected = by_hand(float(t), T)
        np.testing.assert_allclose(minimum_jerk_profile(float(t), float(T)), expected, rtol=1e-12, atol=1e-15 / T**2)
        np.testing.assert_allclose(arr[k], expected, rtol=1e-12, atol=1e-15 / T**2)


def test_tip_path_moves_along_goal_minus_start():
    start, goal, T = np.array([0.2, -0.4, 1.0]), np.array([-0.6, 0.3, 0.1]), 0.8
    for t in (0.0, 0.13, 0.4, 0.8, 1.5):
        s, sd, sdd = by_hand(t, T)
        p, v, a = quintic_tip_path(t, start, goal, T)
        np.testing.assert_allclose(p, start + s * (goal - start), atol=1e-15)
        np.testing.assert_allclose(v, sd * (goal - start), atol=1e-15)
        np.testing.assert_allclose(a, sdd * (goal - start), atol=1e-14)


def test_bandwidth_rule_for_short_durations():
    assert bandwidth_rule_rad_s(0.5) == pytest.approx(2 * math.pi * 4 / 0.5, rel=1e-15)


@pytest.mark.parametrize("T", [0.0, -1.0, math.inf, math.nan])
def test_bad_duration_names_it(T):
    with pytest.raises(ValueError, match=r"duration T must be finite and > 0 s, got"):
        minimum_jerk_profile(np.array([0.5]), T)
    with pytest.raises(ValueError, match=r"duration T must be finite and > 0 s, got"):
        bandwidth_rule_rad_s(T)


START = np.array([-0.8, 1.0, 0.6])


GOAL = np.array([0.6, 1.2, -0.8])


def test_quintic_path_is_eq14():
    T = 7.0
    for t in np.linspace(0, T, 15):
        tau = t / T
        p, v, a = quintic_tip_path(t, START, GOAL, T)
        np.testing.assert_allclose(p, START + (10 * tau**3 - 15 * tau**4 + 6 * tau**5) * (GOAL - START), atol=1e-15)
        np.testing.assert_allclose(v, (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / T * (GOAL - START), atol=1e-15)
        np.testing.assert_allclose(a, (60 * tau - 180 * tau**2 + 120 * tau**3) / T**2 * (GOAL - START), atol=1e-15)
    with pytest.raises(ValueError, match=r"duration T must be finite and > 0 s"):
        quintic_tip_path(0.0, START, GOAL, 0.0)


@pytest.mark.parametrize("t", [-3.0, -1e-9, 10.0, 10.5, 1e6])
def test_path_holds_the_start_before_zero_and_the_goal_after_T_on_both_paths(t):
    T = 10.0
    for tt in (t, np.array([t, t])):  # the scalar fast path and the array path
        s, sd, sdd = minimum_jerk_profile(tt, T)
        expected = 0.0 if t < 0 else 1.0
        np.testing.assert_array_equal(s, np.broadcast_to(expected, np.shape(tt)))
        np.testing.assert_array_equal(sd, np.zeros(np.shape(tt)))
        np.testing.assert_array_equal(sdd, np.zeros(np.shape(tt)))
    p, v, a = quintic_tip_path(t, START, GOAL, T)
    np.testing.assert_array_equal(p, START if t < 0 else GOAL)  # exactly, (1 − s) x_i + s x_f
    np.testing.assert_array_equal(v, np.zeros(3))
    # the paper's T = 10 s: 2.51 rad/s
    assert bandwidth_rule_rad_s(10.0) == pytest.approx(2.513274, abs=1e-6)
