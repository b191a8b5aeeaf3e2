"""``log_at``: samples on the 10 ms clock, or at the integrator's own step ends.

With ``log_at: steps`` no clock ends a step, so the integrator's error control
alone chooses the steps.  The independent checks: the same run on the clock
(another step sequence of the same error-controlled integration, so the two
agree within the integrator's accuracy, not to rounding), Drake's own
per-step loggers, and the step counts the simulator reports.
"""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from diagrams.simulation.preflight import check_stability, estimate_work
from diagrams.config.scenario import ScenarioError
from diagrams.simulation.validation import load_scenario
from diagrams.simulation.diagram import build_diagram
from diagrams.simulation.run import simulate
from diagrams.studies.tasks import run_task
from diagrams.simulation.arm_diagram import sample_period_s


@pytest.fixture(scope="module")
def fig4_both():
    out = {}
    for log_at in ("clock", "steps"):
        _, s = load_scenario("fig4", [f"log_at={log_at}"])
        arm = build_diagram(s)
        out[log_at] = (arm, simulate(s, diagram=arm))
    return out


def test_steps_take_fewer_steps_and_agree_with_the_clock_within_the_integrator_accuracy(fig4_both):
    clock, steps = fig4_both["clock"][1], fig4_both["steps"][1]
    # The 10 ms clock ends 2000 steps of the 20 s run by itself; error control
    # alone needs fewer than half as many on Fig. 4 (measured 740 against 2002).
    assert clock.integrator_steps >= 2000
    assert steps.integrator_steps < 0.5 * clock.integrator_steps
    a, b = clock.summary(), steps.summary()
    # accuracy 1e-6 per step: the peaks and errors agree to well under 1e-4
    # relative (measured 1.4e-5 on the torque peaks, 7e-6 on the tip error)
    np.testing.assert_allclose(b["max_abs_torque_Nm"], a["max_abs_torque_Nm"], rtol=1e-4)
    np.testing.assert_allclose(b["max_tip_error_m"], a["max_tip_error_m"], rtol=1e-4)
    np.testing.assert_allclose(b["max_joint_rate_rad_s"], a["max_joint_rate_rad_s"], rtol=1e-4)
    np.testing.assert_allclose(b["final_joint_angles_rad"], a["final_joint_angles_rad"], atol=1e-9)
    assert b["gain_updates"] == a["gain_updates"] == 81  # at t = 0 and every 0.25 s to 20 s


def test_step_samples_are_the_step_ends_and_end_at_the_final_instant(fig4_both):
    arm, r = fig4_both["steps"]
    assert sample_period_s(arm.scenario) is None
    assert r.t[0] == 0.0 and r.t[-1] == pytest.approx(20.0, abs=1e-12)
    assert np.all(np.diff(r.t) > 0)
    # the clock's ticks are not among them (a 10 ms grid would be)
    assert np.count_nonzero(np.isclose(np.mod(r.t + 1e-9, 0.01), 0.0, atol=1e-6)) < 0.5 * len(r.t)
    # every sample is a step end seen by Drake's per-step logger (the same values)
    ctx = arm.create_context()
    sim = Simulator(arm.diagram, ctx)
    ApplySimulatorConfig(arm.scenario.simulator, sim)
    sim.Initialize()
    sim.AdvanceTo(arm.scenario.sim_time)
    assert len(r.t) >= 0.9 * sim.get_num_steps_taken()  # log_period_s = 10 ms keeps nearly every step
    log = arm.step_loggers["torque"].FindLog(ctx)
    idx = np.searchsorted(log.sample_times(), r.t)
    np.testing.assert_array_equal(log.sample_times()[idx], r.t)
    np.testing.assert_allclose(log.data().T[idx], r.tau, rtol=0, atol=1e-12)


def test_a_coarser_log_period_thins_the_step_samples_and_changes_no_summary():
    _, fine = load_scenario("fig5", ["log_at=steps"])
    _, coarse = load_scenario("fig5", ["log_at=steps", "log_period_s=1.0"])
    a, b = simulate(fine), simulate(coarse)
    assert len(b.t) == 21  # 0, 1, ..., 20 s
    # each kept sample is the step end nearest a whole second (steps are at most 0.05 s)
    assert np.all(np.abs(b.t - np.round(b.t)) <= 0.025 + 1e-12)
    assert set(b.t.tolist()) <= set(a.t.tolist())
    sa, sb = a.summary(), b.summary()
    for key in ("max_abs_torque_Nm", "max_tip_error_m", "final_joint_angles_rad", "integrator_steps", "gain_updates"):
        assert sa[key] == sb[key], key


def test_log_at_is_validated_in_one_line():
    with pytest.raises(ScenarioError, match=r"'log_at' must be one of clock, steps; got 'step'"):
        load_scenario("fig4", ["log_at=step"])


def test_retarget_refuses_another_log_at(fig4_both):
    arm = fig4_both["steps"][0]
    _, other = load_scenario("fig4", ["log_at=clock"])
    with pytest.raises(ValueError, match="cannot change 'log_at'"):
        arm.retarget(other)


def test_preflight_has_no_log_clock_with_steps():
    _, clock = load_scenario("fig4", ["simulator.max_step_size=1.0"])
    _, steps = load_scenario("fig4", ["simulator.max_step_size=1.0", "log_at=steps"])
    assert "log clock" in estimate_work(clock).binding
    assert "log clock" not in estimate_work(steps).binding
    # fixed steps: without the clock the step is the 0.05 s cap.  RK2's
    # R(z) = 1 + z + z²/2 exceeds 1 in magnitude for real z < -2; at ω = 45 rad/s,
    # ζ = 1 (a double pole at -45) h λ = -2.25, |R| = 1.28; on the 10 ms clock
    # h λ = -0.45, |R| = 0.65.
    fixed = ["simulator.use_error_control=false", "simulator.integration_scheme=runge_kutta2", "omega_rad_s=45"]
    _, fixed_clock = load_scenario("fig4", fixed)
    check_stability(fixed_clock)
    with pytest.raises(ScenarioError, match="fixed steps of 0.05 s is unstable"):
        _, fixed_steps = load_scenario("fig4", fixed + ["log_at=steps"])
        check_stability(fixed_steps)


@pytest.mark.parametrize("name", ["full_move_and_turn", "pick_and_place"])
def test_the_full_arm_and_a_task_log_at_steps_too(name):
    runs = {}
    for log_at in ("clock", "steps"):
        _, s = load_scenario(name, [f"log_at={log_at}"])
        runs[log_at] = run_task(s)  # plans a task's auto durations first
    clock, steps = runs["clock"], runs["steps"]
    assert steps.integrator_steps < 0.5 * clock.integrator_steps
    # (a task's `auto` durations come from planning runs of their own, so its
    # length moves with log_at too, within the same accuracy)
    assert np.all(np.diff(steps.t) > 0) and steps.t[-1] == pytest.approx(steps.sim_time_s, abs=1e-12)
    assert steps.sim_time_s == pytest.approx(clock.sim_time_s, rel=1e-5)
    a, b = clock.summary(), steps.summary()
    np.testing.assert_allclose(b["max_abs_torque_Nm"], a["max_abs_torque_Nm"], rtol=1e-4)
    np.testing.assert_allclose(b["max_tip_error_m"], a["max_tip_error_m"], rtol=1e-4)


def test_a_fine_log_period_is_refused_with_steps_too():
    """Thinning walks every multiple of log_period_s, so its bound holds without the clock as well."""
    _, steps = load_scenario("fig4", ["log_period_s=1e-6", "log_at=steps"])
    w = estimate_work(steps)
    assert w.log_samples == 20_000_002 and "log clock" not in w.binding
