"""Tests of :mod:`diagrams.studies.tasks`.

Tasks with planned durations: ``duration_s: auto`` decided by the paper's procedure, then one run.
"""

from __future__ import annotations

import numpy as np
import pytest

from diagrams.arm.dynamics import mass_matrix
from diagrams.arm.kinematics import forward_kinematics
from diagrams.config.scenario import Scenario
from diagrams.control.modal import gains_from_vector
from diagrams.simulation.task_run import TaskResult
from diagrams.simulation.validation import load_scenario, scenario_from_yaml
from diagrams.studies.move_planning import plan_move
from diagrams.studies.tasks import run_task


def _run(text, overrides=(), **kw):
    return run_task(scenario_from_yaml(text, overrides), **kw)


@pytest.fixture(scope="module")
def shipped():
    _, s = load_scenario("pick_and_place")
    return s, run_task(s)


# --------------------------------------------------------------------------- #
def test_shipped_task_runs_and_its_durations_are_the_plans(shipped):
    s, r = shipped
    assert isinstance(r, TaskResult) and len(r.segments) == 3
    assert [seg.payload_mass_kg for seg in r.segments] == [0.0, 100.0, 0.0]  # pick, carry, return
    assert all(seg.auto for seg in r.segments)
    np.testing.assert_allclose(r.segments[-1].goal, s.start)  # it returns home
    total = sum(seg.duration_s + seg.dwell_s for seg in r.segments)
    assert r.sim_time_s == pytest.approx(total, abs=1e-9)
    summary = r.summary()
    assert len(summary["segments"]) == 3 and summary["task_time_s"] == pytest.approx(total, abs=1e-9)
    assert not summary["saturated"]
    # home again: the final tip error is measured against the start point, independently
    assert np.linalg.norm(forward_kinematics(r.final_q) - np.asarray(s.start)) == pytest.approx(summary["final_tip_error_m"], abs=1e-12)
    assert summary["final_tip_error_m"] < 1e-3
    # every auto duration and ω is what diagrams.studies.move_planning gives for that segment on its own
    for seg in r.segments:
        plan = plan_move(seg.start, seg.goal, payload_mass_kg=seg.payload_mass_kg, base=Scenario())
        assert seg.duration_s == pytest.approx(plan.duration_s, rel=1e-12)
        assert seg.omega_rad_s == pytest.approx(plan.omega_rad_s, rel=1e-12)
        assert summary["segments"][seg.index]["duration_auto"] is True
    # carrying 100 kg takes longer than the empty moves (eq. 16: T grows with the payload)
    assert r.segments[1].duration_s > 1.3 * max(r.segments[0].duration_s, r.segments[2].duration_s)


def test_each_auto_segment_peaks_near_the_plans_target(shipped):
    # the task's segments start from rest-ish (after a dwell), as the plan's verifying runs do
    _, r = shipped
    for seg, num in zip(r.segments, r.summary()["segments"]):
        assert max(num["max_abs_torque_Nm"]) == pytest.approx(3.0, rel=0.05)  # the 5 %


def test_auto_and_numeric_segments_mix_with_per_segment_poles():
    text = (
        "start: [-0.8, 1.0, 0.6]\nomega_rad_s: 3.0\nlog_period_s: 1.0\ntask:\n"
        "  - {goal: [-0.6, 1.1, 0.3], duration_s: 2.0}\n"
        "  - {goal: [-0.3, 1.2, 0.0], payload_mass_kg: 50, duration_s: auto, dwell_s: 0.5}\n"
    )
    r = _run(text)
    seg = r.segments[1]
    plan = plan_move(seg.start, seg.goal, payload_mass_kg=50.0, base=Scenario(omega_rad_s=3.0, log_period_s=1.0))
    assert seg.auto and seg.duration_s == pytest.approx(plan.duration_s, rel=1e-12)
    sw = r.switches[0]
    assert sw.pole_scale == (1.0, pytest.approx(plan.omega_rad_s / 3.0, rel=1e-12))
    Kp, _ = gains_from_vector(sw.gains[1])
    M = plan.omega_rad_s**2 * mass_matrix(r.boundary_states[0][1], 50.0)
    np.testing.assert_allclose(Kp, M, rtol=0, atol=1e-9 * np.abs(M).max())


def test_run_task_passes_its_options_and_the_planned_segments_to_the_run(monkeypatch):
    """A stand-in planner (T = 2 s, ω = 3 rad/s per auto move) and run: the run gets the resolved segments and the options."""
    from types import SimpleNamespace

    import diagrams.studies.tasks as tasks

    calls = []
    monkeypatch.setattr(tasks, "simulate", lambda s, **kw: calls.append((s, kw)) or "ran")
    plans = []

    def plan(start, goal, payload_mass_kg=0.0, base=None):
        plans.append((list(start), list(goal), payload_mass_kg))
        return SimpleNamespace(duration_s=2.0, omega_rad_s=3.0)

    _, s = load_scenario("pick_and_place")
    assert run_task(s, plan=plan, meshcat="M", log_gains=True) == "ran"
    (ran, kw), = calls
    assert ran is s and kw["meshcat"] == "M" and kw["log_gains"] is True
    segs = kw["segments"]
    assert [g.duration_s for g in segs] == [2.0, 2.0, 2.0] and [g.omega_rad_s for g in segs] == [3.0, 3.0, 3.0]
    assert [p[2] for p in plans] == [0.0, 100.0, 0.0] and plans[0][0] == s.start and plans[1][0] == list(s.task[0].goal)
    assert [g.t_start_s for g in segs] == [0.0, 3.0, 6.0]  # T + dwell of the ones before
    calls.clear()
    single = load_scenario("fig4")[1]
    assert run_task(single, plan=plan, meshcat="N") == "ran" and calls == [(single, {"meshcat": "N"})]
