"""Tests of :mod:`diagrams.systems.trajectory_source`.

QuinticTrajectorySource: the minimum-jerk tip path of eq. (14) as a Drake source.
"""

import numpy as np

from diagrams.planning.trajectory import quintic_tip_path
from diagrams.systems.trajectory_source import QuinticTrajectorySource


START = np.array([-0.8, 1.0, 0.6])


GOAL = np.array([0.6, 1.2, -0.8])


def _port_sizes(system):
    ins = {system.get_input_port(i).get_name(): system.get_input_port(i).size() for i in range(system.num_input_ports())}
    outs = {system.get_output_port(i).get_name(): system.get_output_port(i).size() for i in range(system.num_output_ports())}
    return ins, outs


# --------------------------------------------------------------------------- #
# QuinticTrajectorySource
# --------------------------------------------------------------------------- #
def test_quintic_source_structure_and_outputs():
    src = QuinticTrajectorySource(START, GOAL, 10.0)
    ins, outs = _port_sizes(src)
    assert ins == {} and outs == {"position": 3, "velocity": 3, "acceleration": 3, "tip_state": 6}
    ctx = src.CreateDefaultContext()
    assert ctx.num_continuous_states() == 0 and ctx.num_discrete_state_groups() == 0
    for t in (0.0, 1.3, 5.0, 9.99, 10.0, 15.0):
        ctx.SetTime(t)
        p, v, a = quintic_tip_path(t, START, GOAL, 10.0)
        np.testing.assert_allclose(src.GetOutputPort("position").Eval(ctx), p, atol=1e-15)
        np.testing.assert_allclose(src.GetOutputPort("velocity").Eval(ctx), v, atol=1e-15)
        np.testing.assert_allclose(src.GetOutputPort("acceleration").Eval(ctx), a, atol=1e-15)
        np.testing.assert_allclose(src.GetOutputPort("tip_state").Eval(ctx), np.concatenate([p, v]), atol=1e-15)
    ctx.SetTime(12.0)
    np.testing.assert_array_equal(src.GetOutputPort("position").Eval(ctx), GOAL)  # holds the goal after T
    np.testing.assert_array_equal(src.GetOutputPort("velocity").Eval(ctx), np.zeros(3))


def _minimum_jerk(t, T):
    """s, ṡ, s̈ of 10τ³ − 15τ⁴ + 6τ⁵ by hand, τ = t/T clipped to [0, 1]."""
    tau = min(max(t / T, 0.0), 1.0)
    inside = 0.0 < t / T < 1.0
    s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    sd = (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / T if inside else 0.0
    sdd = (60 * tau - 180 * tau**2 + 120 * tau**3) / T**2 if inside else 0.0
    return s, sd, sdd


def test_each_axis_follows_its_own_component_of_goal_minus_start():
    """Against the hand quintic: position (1 − s) start + s goal, velocity ṡ (goal − start),
    acceleration s̈ (goal − start), per axis (x, y, z distinct); tip_state = [position; velocity].
    1e-12 m (the same polynomial evaluated in another order)."""
    start, goal, T = np.array([0.1, -0.7, 0.9]), np.array([0.4, 0.5, -0.3]), 2.5
    src = QuinticTrajectorySource(start, goal, T)
    assert src.duration_s == T
    ctx = src.CreateDefaultContext()
    for t in (0.0, 0.3, 1.0, 1.25, 2.1, 2.5, 3.0):
        ctx.SetTime(t)
        s, sd, sdd = _minimum_jerk(t, T)
        p, v, a = (1 - s) * start + s * goal, sd * (goal - start), sdd * (goal - start)
        np.testing.assert_allclose(src.GetOutputPort("position").Eval(ctx), p, rtol=0, atol=1e-12)
        np.testing.assert_allclose(src.GetOutputPort("velocity").Eval(ctx), v, rtol=0, atol=1e-12)
        np.testing.assert_allclose(src.GetOutputPort("acceleration").Eval(ctx), a, rtol=0, atol=1e-12)
        np.testing.assert_allclose(src.GetOutputPort("tip_state").Eval(ctx), np.concatenate([p, v]), rtol=0, atol=1e-12)
    ctx.SetTime(T)
    np.testing.assert_array_equal(src.GetOutputPort("tip_state").Eval(ctx)[:3], goal)  # exact at the end
    ctx.SetTime(0.0)
    np.testing.assert_array_equal(src.GetOutputPort("tip_state").Eval(ctx)[:3], start)


def test_bad_ends_and_durations_are_refused():
    import math

    import pytest

    with pytest.raises(ValueError, match="3-vectors"):
        QuinticTrajectorySource([0.0, 1.0], GOAL, 1.0)
    with pytest.raises(ValueError, match="3-vectors"):
        QuinticTrajectorySource(START, [0.0, 1.0, 2.0, 3.0], 1.0)
    for T in (0.0, -1.0, math.inf, math.nan):
        with pytest.raises(ValueError):
            QuinticTrajectorySource(START, GOAL, T)


def test_the_source_keeps_its_own_copy_of_the_ends():
    start, goal = START.copy(), GOAL.copy()
    src = QuinticTrajectorySource(start, goal, 1.0)
    start[:] = 9.0
    goal[:] = 9.0
    ctx = src.CreateDefaultContext()
    np.testing.assert_array_equal(src.GetOutputPort("position").Eval(ctx), START)
    ctx.SetTime(1.0)
    np.testing.assert_array_equal(src.GetOutputPort("position").Eval(ctx), GOAL)
