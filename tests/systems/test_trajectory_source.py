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
