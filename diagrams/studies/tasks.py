"""Tasks with planned durations: ``duration_s: auto`` decided by the paper's procedure, then one run.

A task's ``auto`` segment takes its T and ω from
:func:`~diagrams.studies.move_planning.plan_move`, which iterates eq. (16)
against verifying simulations; so planning a task is a study, and the task itself
then runs once (:func:`diagrams.simulation.run.simulate`).
"""

from __future__ import annotations

from diagrams.config.scenario import Scenario
from diagrams.planning.task_path import resolve_task
from diagrams.simulation.run import simulate
from diagrams.studies.move_planning import plan_move

__all__ = ["plan_task", "run_task"]


def plan_task(scenario: Scenario, plan=None) -> list:
    """The task's segments with every duration decided, ``auto`` ones by the paper's procedure.

    Parameters
    ----------
    scenario : Scenario
        A validated scenario with a non-empty ``task``.
    plan : callable, optional
        ``plan(start, goal, payload_mass_kg=..., base=...) -> MovePlan``; default
        :func:`~diagrams.studies.move_planning.plan_move` with its defaults.

    Returns
    -------
    list of ResolvedSegment
        As :func:`diagrams.planning.task_path.resolve_task`.
    """
    return resolve_task(scenario, plan=plan_move if plan is None else plan)


def run_task(scenario: Scenario, plan=None, **kwargs):
    """Plan a task's ``auto`` durations (:func:`plan_task`), then run it once.

    Parameters
    ----------
    scenario : Scenario
        A validated scenario; one without a task is simply run.
    plan : callable, optional
        As :func:`plan_task`.
    **kwargs
        As :func:`diagrams.simulation.run.simulate`.

    Returns
    -------
    SimulationResult
        A :class:`~diagrams.simulation.task_run.TaskResult` for a task.
    """
    if not scenario.task:
        return simulate(scenario, **kwargs)
    return simulate(scenario, segments=plan_task(scenario, plan), **kwargs)
