"""Tests of :mod:`diagrams.simulation.run`: one scenario run once, a single move or a task.

``simulate`` only dispatches: stubs stand in for ``simulate_move`` and ``simulate_task``
(recording what they were given), so these tests check the dispatch, the arguments passed
on and the refusals without running a simulation; one real run checks the wiring end to end.
"""

from __future__ import annotations

import dataclasses

import pytest

import diagrams.simulation.run as run
from diagrams.config.scenario import Scenario
from diagrams.simulation.validation import scenario_from_yaml

TASK = """
start: [-0.8, 1.0, 0.6]
task:
  - {goal: [-0.6, 1.1, 0.3], duration_s: 1.0, dwell_s: 0.2}
"""


@pytest.fixture
def calls(monkeypatch):
    seen = []
    monkeypatch.setattr(run, "simulate_move", lambda scenario, **kw: seen.append(("move", scenario, kw)) or "move-result")
    monkeypatch.setattr(run, "simulate_task", lambda scenario, **kw: seen.append(("task", scenario, kw)) or "task-result")
    return seen


def test_a_single_move_goes_to_simulate_move_with_every_argument(calls):
    s = Scenario()
    marker = object()
    out = run.simulate(
        s, progress=print, meshcat=None, chunks=7, diagram=marker, log_gains=True, progress_interval_s=2.5,
        reference="leafsystem", controller="leafsystem", boundaries=((1.0, print),), reuse_context=True,
    )
    assert out == "move-result" and len(calls) == 1
    kind, scenario, kw = calls[0]
    assert kind == "move" and scenario == s
    assert kw == dict(
        progress=print, meshcat=None, chunks=7, diagram=marker, log_gains=True, progress_interval_s=2.5,
        reference="leafsystem", controller="leafsystem", boundaries=((1.0, print),), reuse_context=True,
    )


def test_a_task_goes_to_simulate_task_with_its_arguments_and_segments(calls):
    s = scenario_from_yaml(TASK)
    segs = ["a", "b"]
    out = run.simulate(s, progress=print, chunks=3, log_gains=True, progress_interval_s=0.5, controller="leafsystem", segments=segs)
    assert out == "task-result"
    kind, scenario, kw = calls[0]
    assert kind == "task" and scenario == s
    assert kw == dict(progress=print, meshcat=None, chunks=3, log_gains=True, progress_interval_s=0.5, controller="leafsystem", segments=segs)


@pytest.mark.parametrize(
    "kwargs",
    [dict(diagram=object()), dict(reference="leafsystem"), dict(boundaries=((1.0, print),)), dict(reuse_context=True)],
    ids=["diagram", "reference", "boundaries", "reuse_context"],
)
def test_a_task_refuses_the_single_move_options(calls, kwargs):
    with pytest.raises(ValueError, match="a scenario with a task runs on its own diagram"):
        run.simulate(scenario_from_yaml(TASK), **kwargs)
    assert calls == []


def test_segments_without_a_task_are_refused(calls):
    with pytest.raises(ValueError, match="segments are a task's"):
        run.simulate(Scenario(), segments=[])
    assert calls == []


def test_the_wall_goal_is_resolved_before_dispatch(calls, monkeypatch):
    """simulate passes on resolve_wall_goal(scenario), not the scenario as given."""
    resolved = dataclasses.replace(Scenario(), duration_s=4.0)
    monkeypatch.setattr(run, "resolve_wall_goal", lambda s: resolved)
    run.simulate(Scenario())
    assert calls[0][1] is resolved


def test_a_short_real_run_returns_the_move_result():
    from diagrams.simulation.diagram import SimulationResult

    s = scenario_from_yaml("duration_s: 0.5\nsim_time_s: 0.5\nstart: [-0.8, 1.0, 0.6]\ngoal: [-0.7, 1.05, 0.5]\n")
    r = run.simulate(s, chunks=1)
    assert isinstance(r, SimulationResult) and r.t[-1] == pytest.approx(0.5, abs=1e-9)
