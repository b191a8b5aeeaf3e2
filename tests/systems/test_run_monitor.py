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
