"""The torque just after each gain update is recorded by the GainUpdater, and the summary is unchanged by it.

The held gains jump at an update, so the torque does too, and no integrator
step ends just after the jump.  The GainUpdater evaluates its controller with
the new gains in the update itself and records that value
(diagrams.simulation.arm_diagram.TORQUE_AFTER_UPDATE); an earlier version sampled it with a
C++ ZeroOrderHold at the updater's ticks, and before that a Python RunMonitor
event folded it in at every tick.  Checked against that Python fold (re-created
here: a discrete update at each tick, which Drake runs after the unrestricted
gain update of the same instant), in both held modes and on both arms: the
same summary, while the RunMonitor itself runs only for the final context.
"""

from __future__ import annotations

import numpy as np
import pytest

import diagrams.simulation.diagram as simulation
import diagrams.simulation.arm_diagram as arm_diagram
from diagrams.simulation.validation import load_scenario
from diagrams.systems.run_monitor import RunMonitor
from diagrams.systems.gain_updater import update_ticks


class _Counting(RunMonitor):
    folds = 0

    def _folded(self, context):
        type(self).folds += 1
        return super()._folded(context)


def _folding_at_ticks(period_s, offset_s):
    """A RunMonitor that also folds every quantity at each of the updater's ticks, in Python."""

    class FoldsAtTicks(_Counting):
        folds = 0

        def __init__(self, n_joints, tip_fk):
            super().__init__(n_joints, tip_fk)
            self.DeclarePeriodicDiscreteUpdateEvent(period_s, offset_s, self._tick)

        def _tick(self, context, discrete_state):
            discrete_state.get_mutable_vector(self._stats).SetFromVector(self._folded(context))

    return FoldsAtTicks


@pytest.mark.parametrize(
    "name, overrides",
    [
        ("fig4", ["gain_update.mode=pitch_angle", "duration_s=4", "sim_time_s=6"]),
        ("fig4", ["gain_update.mode=periodic", "duration_s=4", "sim_time_s=6"]),
        ("fig4", ["gain_update.period_s=0.5", "duration_s=2", "log_at=steps"]),
        ("full_move_and_turn", ["duration_s=2", "sim_time_s=3"]),
    ],
)
def test_the_recorded_torque_after_each_update_gives_the_python_folds_summary(name, overrides, monkeypatch):
    _, s = load_scenario(name, overrides)
    g = s.gain_update
    period, offset = update_ticks(g.mode, g.period_s, g.check_period_s)
    summaries, folds = {}, {}
    for label, cls in (("recorded", _Counting), ("python", _folding_at_ticks(period, offset))):
        monkeypatch.setattr(arm_diagram, "RunMonitor", cls)
        cls.folds = 0
        summaries[label] = simulation.simulate_move(s).summary()
        summaries[label].pop("wall_time_s")
        folds[label] = cls.folds
    a, b = summaries["recorded"], summaries["python"]
    assert a.keys() == b.keys()
    for key in a:
        if isinstance(a[key], float) or (isinstance(a[key], list) and a[key] and isinstance(a[key][0], float)):
            # the Python fold's tip error is math.dist, the logs' np.linalg.norm: equal to rounding
            np.testing.assert_allclose(a[key], b[key], rtol=1e-15, atol=0, err_msg=key)
        else:
            assert a[key] == b[key], key
    assert a["max_abs_torque_Nm"] == b["max_abs_torque_Nm"]  # the updater's record is the value the Python fold saw
    assert folds["recorded"] == 1  # the final context only: no Python call during the run
    assert folds["python"] == round((s.sim_time - offset) / period) + 1 + 1  # the ticks in [offset, end], and the final context


def test_the_sample_after_an_update_is_what_sets_the_peak():
    """With the updater's records left out, the peak drops: they carry the one-sided values."""
    _, s = load_scenario("fig4", ["duration_s=2", "gain_update.period_s=0.5"])
    arm = simulation.build_diagram(s)
    with_hold = simulation.simulate_move(s, diagram=arm).summary()["max_abs_torque_Nm"]
    del arm.step_loggers[simulation.TORQUE_AFTER_UPDATE]
    without = simulation.simulate_move(s, diagram=arm).summary()["max_abs_torque_Nm"]
    assert all(a >= b for a, b in zip(with_hold, without))
    assert max(a / b for a, b in zip(with_hold, without)) > 1 + 1e-3


# --------------------------------------------------------------------------- #
# The RunMonitor on its own: ports, the layout of its maxima, fold_final and reset
# --------------------------------------------------------------------------- #
def _monitor():
    from diagrams.arm.kinematics import forward_kinematics_point

    mon = RunMonitor(4, lambda q: forward_kinematics_point(q))
    ctx = mon.CreateDefaultContext()
    return mon, ctx


def _fix(mon, ctx, tau, q, v, tip_d):
    mon.GetInputPort("torque").FixValue(ctx, tau)
    mon.GetInputPort("measured_state").FixValue(ctx, np.concatenate([q, v]))
    mon.GetInputPort("tip_desired_state").FixValue(ctx, np.concatenate([tip_d, [7.0, 7.0, 7.0]]))


def test_run_monitor_ports_and_initial_maxima():
    mon, ctx = _monitor()
    ins = {mon.get_input_port(i).get_name(): mon.get_input_port(i).size() for i in range(mon.num_input_ports())}
    assert ins == {"torque": 4, "measured_state": 8, "tip_desired_state": 6}
    assert mon.GetOutputPort("stats").size() == 9  # 2n + 1
    st = mon.stats(ctx)
    assert st.max_abs_torque_Nm.tolist() == [0.0] * 4 and st.max_tip_error_m == 0.0 and st.max_abs_joint_rate_rad_s.tolist() == [0.0] * 4


def test_fold_final_takes_absolute_maxima_per_joint_and_the_tip_error_from_the_state_and_x_d():
    """Two folds: |τ| and |θ̇| per joint keep the larger of the two samples; the tip error is
    |FK(θ) − x_d| (eq. 1 by hand), x_d the first three entries of tip_desired_state (the
    velocity, set to 7, is not used); reset starts afresh.  Exact up to 1e-12 m."""
    from diagrams.arm.parameters import NASA_ARM

    L1_M, L2_M = NASA_ARM.L1_m, NASA_ARM.L2_m
    mon, ctx = _monitor()
    q = np.array([0.0, 0.0, 0.0, 0.0])  # straight up: the tip at (0, 0, L1 + L2)
    _fix(mon, ctx, [-3.0, 1.0, 0.5, -0.25], q, [0.1, -0.2, 0.3, -0.4], [0.0, 0.0, L1_M + L2_M - 0.25])
    mon.fold_final(ctx)
    q2 = np.array([0.0, 0.5 * np.pi, 0.0, 0.0])  # shoulder pitch 90°: the arm along x
    _fix(mon, ctx, [1.0, -2.0, 0.25, 0.5], q2, [-0.05, 0.6, -0.1, 0.2], [L1_M + L2_M, 0.0, 0.0])
    mon.fold_final(ctx)
    st = mon.stats(ctx)
    np.testing.assert_array_equal(st.max_abs_torque_Nm, [3.0, 2.0, 0.5, 0.5])
    np.testing.assert_array_equal(st.max_abs_joint_rate_rad_s, [0.1, 0.6, 0.3, 0.4])
    assert abs(st.max_tip_error_m - 0.25) < 1e-12
    np.testing.assert_allclose(mon.GetOutputPort("stats").Eval(ctx), [3.0, 2.0, 0.5, 0.5, st.max_tip_error_m, 0.1, 0.6, 0.3, 0.4], rtol=0, atol=0)
    mon.reset(ctx)
    assert mon.stats(ctx).max_abs_torque_Nm.tolist() == [0.0] * 4 and mon.stats(ctx).max_tip_error_m == 0.0
