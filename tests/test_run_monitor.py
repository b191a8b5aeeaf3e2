"""The RunMonitor folds only at the ticks where the gains were updated.

Elsewhere the held gains did not jump, so the torque is continuous there and
the tick is a step end that the C++ per-step loggers record: a fold adds
nothing.  Checked against a monitor that folds at every tick (the behaviour
before the skip), on the pitch_angle mode, where most 10 ms checks update
nothing: the same summary to the last bit, with one fold per update.
"""

from __future__ import annotations

import pytest
from pydrake.systems.framework import EventStatus

import diagrams.simulation as simulation
from diagrams.scenario import load_scenario
from diagrams.systems import RunMonitor


class _Counting(RunMonitor):
    folds = 0

    def _folded(self, context):
        type(self).folds += 1
        return super()._folded(context)


class _AlwaysFold(_Counting):
    folds = 0

    def _after_update(self, context, discrete_state):
        discrete_state.get_mutable_vector(self._stats).SetFromVector(self._folded(context))
        return EventStatus.Succeeded()


@pytest.mark.parametrize("mode", ["pitch_angle", "periodic"])
def test_folding_only_at_updates_changes_no_summary_number(mode, monkeypatch):
    _, s = load_scenario("fig4", [f"gain_update.mode={mode}", "duration_s=4", "sim_time_s=6"])
    summaries = {}
    for cls in (_Counting, _AlwaysFold):
        monkeypatch.setattr(simulation, "RunMonitor", cls)
        cls.folds = 0
        result = simulation.simulate(s)
        summaries[cls] = result.summary()
        summaries[cls].pop("wall_time_s")
    assert summaries[_Counting] == summaries[_AlwaysFold]
    updates = summaries[_Counting]["gain_updates"]  # including the one at initialisation
    ticks = round(s.sim_time / (s.gain_update.check_period_s if mode == "pitch_angle" else s.gain_update.period_s))
    # one fold per update after the initial one, plus the final context's
    assert _Counting.folds == (updates - 1) + 1
    assert _AlwaysFold.folds == ticks + 1
    if mode == "pitch_angle":
        assert _AlwaysFold.folds > 20 * _Counting.folds
