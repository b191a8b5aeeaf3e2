"""Tasks (diagrams.planning.task_path): several moves in one diagram and one simulator.

Independent references used here: the closed-form rod model's M(θ)
(:func:`diagrams.arm.dynamics.mass_matrix`) and eq. (11) by hand (Kp = ω² M,
Kr = 2ζω M) for what the plant and the controller hold after a switch;
``diagrams.studies.move_planning.plan_move`` called directly for the auto durations; the
equivalent single-move scenario for a one-segment task; and plain numpy over
the logged arrays for the per-segment numbers and the continuity.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from diagrams.cli.main import main
from diagrams.arm.dynamics import mass_matrix
from diagrams.arm.kinematics import forward_kinematics, inverse_kinematics
from diagrams.control.modal import gains_from_vector
from diagrams.arm.model import make_plant, set_payload_mass
from diagrams.studies.move_planning import plan_move
from diagrams.config.scenario import Scenario, ScenarioError
from diagrams.simulation.validation import load_scenario, scenario_from_yaml
from diagrams.simulation.run import simulate
from diagrams.studies.tasks import run_task
from diagrams.simulation.task_run import TaskResult, simulate_task
from diagrams.planning.task_path import resolve_task, task_references

#: Three short numeric segments whose boundaries (2.5 s, 4.5 s) are on the 0.01 s log clock.
NUMERIC_TASK = """
start: [-0.8, 1.0, 0.6]
omega_rad_s: 3.0
task:
  - {goal: [-0.6, 1.1, 0.3], payload_mass_kg: 0.0, duration_s: 2.0, dwell_s: 0.5}
  - {goal: [-0.3, 1.2, 0.0], payload_mass_kg: 60.0, duration_s: 1.5, dwell_s: 0.5}
  - {goal: [-0.6, 1.1, 0.2], payload_mass_kg: 0.0, duration_s: 2.0, dwell_s: 0.5}
"""


def _run(text, overrides=(), **kw):
    return run_task(scenario_from_yaml(text, overrides), **kw)


@pytest.fixture(scope="module")
def shipped():
    _, s = load_scenario("pick_and_place")
    return s, run_task(s)


@pytest.fixture(scope="module")
def numeric():
    return _run(NUMERIC_TASK)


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


def test_payload_switches_in_the_plant_and_the_controller(numeric):
    r = numeric
    assert [sw.time_s for sw in r.switches] == pytest.approx([2.5, 4.5], abs=1e-12)
    payloads = [0.0, 60.0, 0.0]
    for sw in r.switches:
        k = sw.segment
        assert sw.plant_payload_kg == (payloads[k - 1], payloads[k])
        assert sw.controller_payload_kg == (payloads[k - 1], payloads[k])
        q = r.boundary_states[k - 1][1]
        # the effect on the dynamics: the plant's M is the rod model's with the new payload
        for M, m in zip(sw.plant_mass_matrix, sw.plant_payload_kg):
            np.testing.assert_allclose(M, mass_matrix(q, m), rtol=1e-9, atol=1e-9)
        assert not np.allclose(sw.plant_mass_matrix[0], sw.plant_mass_matrix[1], rtol=1e-3)
        # and the plant accelerates as M(θ, m_new)⁻¹ (τ − C(θ, θ̇) θ̇), with the bias term from a fresh Drake plant
        plant = make_plant()
        pc = plant.CreateDefaultContext()
        plant.SetPositions(pc, q)
        plant.SetVelocities(pc, r.boundary_states[k - 1][2])
        for acc, tau, m in zip(sw.acceleration, sw.torque, sw.plant_payload_kg):
            set_payload_mass(plant, pc, m)
            expected = np.linalg.solve(mass_matrix(q, m), tau - plant.CalcBiasTerm(pc))
            np.testing.assert_allclose(acc, expected, rtol=1e-8, atol=1e-10)
        # modelled exactly, the new gains scale with the new M (eq. 11), so the torque jumps with the payload
        # while the acceleration, −ω² e − 2ζω ė up to the velocity terms, hardly moves
        tau0, tau1 = sw.torque
        a0, a1 = sw.acceleration
        assert np.abs(tau1 - tau0).max() > 0.2 * np.abs(tau0).max()
        assert np.abs(a1 - a0).max() < 0.05 * np.abs(a0).max()
        # the gains are recomputed at the attach instant from the controller's new model (eq. 11)
        Kp, Kr = gains_from_vector(sw.gains[1])
        M = mass_matrix(q, payloads[k])
        np.testing.assert_allclose(Kp, 3.0**2 * M, rtol=0, atol=1e-9 * 9.0 * np.abs(M).max())
        np.testing.assert_allclose(Kr, 2 * 1.0 * 3.0 * M, rtol=0, atol=1e-9 * 6.0 * np.abs(M).max())
    # the 60 kg segment moves more inertia, so it needs more torque
    peaks = [max(s["max_abs_torque_Nm"]) for s in r.summary()["segments"]]
    assert peaks[1] > 2 * peaks[0]


def test_controller_payload_error_changes_the_model_not_the_plant(numeric):
    r = _run(NUMERIC_TASK, ["controller_payload_error=0.25"])
    for sw, sw0 in zip(r.switches, numeric.switches):
        k = sw.segment
        assert sw.plant_payload_kg == sw0.plant_payload_kg
        assert sw.controller_payload_kg[1] == pytest.approx(1.25 * sw0.plant_payload_kg[1], rel=1e-15)
        q = r.boundary_states[k - 1][1]
        Kp, _ = gains_from_vector(sw.gains[1])
        M = mass_matrix(q, 1.25 * sw0.plant_payload_kg[1])
        np.testing.assert_allclose(Kp, 9.0 * M, rtol=0, atol=1e-9 * 9.0 * np.abs(M).max())
    assert r.summary()["segments"][1]["controller_payload_mass_kg"] == pytest.approx(75.0)
    assert not np.allclose(r.tau, numeric.tau, atol=1e-6)  # the controller sees a different M
    # in a single move too: the controller's parameter, not the plant's
    from diagrams.arm.model import payload_mass
    from diagrams.simulation.diagram import build_diagram

    s = Scenario(payload_mass_kg=40.0, controller_payload_error=-0.5)
    arm = build_diagram(s)
    ctx = arm.create_context()
    assert payload_mass(arm.plant, arm.plant.GetMyContextFromRoot(ctx)) == 40.0
    assert arm.gain_updater.model_payload_mass(arm.gain_updater.GetMyContextFromRoot(ctx)) == pytest.approx(20.0)


def test_state_is_continuous_across_the_boundaries(numeric):
    r = numeric
    h = 0.01
    tau_max = float(np.max(r.peak_torque_Nm))
    for k, (t_b, q_b, v_b) in enumerate(r.boundary_states[:-1]):
        i = int(np.argmin(np.abs(r.t - t_b)))
        assert abs(r.t[i] - t_b) < 1e-9  # the boundary is a logged sample
        # the logged sample at the boundary is the state of the chunk's final context
        np.testing.assert_allclose(r.q[i], q_b, rtol=0, atol=1e-12)
        np.testing.assert_allclose(r.v[i], v_b, rtol=0, atol=1e-12)
        # around it: |Δv| <= h·a_max and |Δq − h v| <= h²·a_max, with a_max = |τ|max / λmin(M)
        m_max = max(seg.payload_mass_kg for seg in r.segments)
        a_max = 2.0 * tau_max / np.linalg.eigvalsh(mass_matrix(q_b, m_max))[0]
        for j in (i - 1, i + 1):
            dt = r.t[j] - r.t[i]
            assert abs(abs(dt) - h) < 1e-9
            assert np.abs(r.v[j] - r.v[i]).max() <= h * a_max
            assert np.abs(r.q[j] - r.q[i] - dt * r.v[i]).max() <= h * h * a_max
        # the reference is continuous too, and at rest there (end of a dwell)
        assert np.abs(r.q_desired[i + 1] - r.q_desired[i - 1]).max() < 1e-3
        assert np.abs(r.v_desired[i]).max() < 1e-12
    # θ3 is held at the orbit angle and the branch (θ4 < 0) kept through every segment
    assert np.abs(r.q_desired[:, 2]).max() < 1e-9
    assert np.all(r.q_desired[:, 3] < 0) and np.all(r.q[:, 3] < 0)


def test_references_are_continuous_and_each_segment_starts_where_the_last_ended():
    for scheme in ("orbit_angle", "pseudo_inverse"):
        s = scenario_from_yaml(NUMERIC_TASK, [f"redundancy.scheme={scheme}"])
        segs = resolve_task(s)
        joint, tip, ends = task_references(s, segs)
        D = joint.MakeDerivative()
        for seg, q_end in zip(segs[1:], ends[:-1]):
            t_b = seg.t_start_s
            left, right = joint.value(t_b - 1e-9).ravel(), joint.value(t_b + 1e-9).ravel()
            assert np.abs(right - left).max() < 1e-8
            np.testing.assert_allclose(joint.value(t_b).ravel(), q_end, atol=1e-12)
            assert np.abs(D.value(t_b).ravel()).max() < 1e-9
            np.testing.assert_allclose(tip.value(t_b).ravel(), seg.start, atol=1e-12)
            # each segment's end configuration puts the tip on its goal
            np.testing.assert_allclose(forward_kinematics(q_end), seg.start, atol=1e-9)
        if scheme == "pseudo_inverse":
            # eq. (15) is integrated from the previous end: θ3 has drifted, it is not IK at θ3 = 0
            q_ik0 = inverse_kinematics(segs[1].start, 0.0, -1, 1)
            assert abs(ends[0][2]) > 1e-3 and np.abs(ends[0] - q_ik0).max() > 1e-3
        else:
            assert max(abs(q[2]) for q in ends) < 1e-12


@pytest.mark.parametrize("scheme", ["orbit_angle", "pseudo_inverse"])
def test_one_segment_task_equals_the_single_move(scheme):
    common = f"start: [-0.8, 1.0, 0.6]\nredundancy: {{scheme: {scheme}}}\n"
    task = _run(common + "task: [{goal: [-0.4, 1.2, 0.1], payload_mass_kg: 40, duration_s: 3.0, dwell_s: 1.5}]\n")
    single = _run(common + "goal: [-0.4, 1.2, 0.1]\npayload_mass_kg: 40\nduration_s: 3.0\nsim_time_s: 4.5\n")
    assert task.t.shape == single.t.shape
    for name in ("t", "q", "v", "tau", "tip", "tip_desired", "q_desired", "v_desired"):
        a, b = getattr(task, name), getattr(single, name)
        scale = max(np.abs(b).max(), 1e-300)
        assert np.abs(a - b).max() <= 1e-9 * scale, name
    st, ss = task.summary(), single.summary()
    for key in ("max_abs_torque_Nm", "max_tip_error_m", "final_tip_error_m", "max_joint_rate_rad_s", "gain_updates"):
        np.testing.assert_allclose(st[key], ss[key], rtol=1e-9, atol=1e-15)
    # the one segment's numbers are the run's
    np.testing.assert_allclose(st["segments"][0]["max_abs_torque_Nm"], ss["max_abs_torque_Nm"], rtol=1e-9)


def test_per_segment_numbers_agree_with_the_logged_arrays(numeric):
    r = numeric
    segs = r.summary()["segments"]
    err = np.linalg.norm(r.tip - r.tip_desired, axis=1)
    for seg, num in zip(r.segments, segs):
        assert num["t_start_s"] == pytest.approx(seg.t_start_s) and num["duration_s"] == seg.duration_s
        assert num["t_end_s"] - num["t_start_s"] == pytest.approx(seg.duration_s + seg.dwell_s, abs=1e-12)
        mask = (r.t >= seg.t_start_s - 1e-9) & (r.t <= seg.t_end_s + 1e-9)
        logged_peak = np.abs(r.tau[mask]).max(axis=0)
        # at least the logged samples' peak, and within 2 % of it (the steps between are < 10 ms)
        assert np.all(np.asarray(num["max_abs_torque_Nm"]) >= logged_peak - 1e-12)
        assert np.all(np.asarray(num["max_abs_torque_Nm"]) <= 1.02 * logged_peak + 1e-3)
        assert num["max_tip_error_m"] >= err[mask].max() - 1e-12
        assert num["max_tip_error_m"] <= 1.02 * err[mask].max()
        j = int(np.argmin(np.abs(r.t - seg.t_end_s)))
        assert num["final_tip_error_m"] == pytest.approx(np.linalg.norm(r.tip[j] - np.asarray(seg.goal)), rel=1e-9, abs=1e-12)
    # the run's maxima are the largest of the segments' (the same instants, split at the boundaries)
    whole = r.summary()
    np.testing.assert_array_equal(np.max([n["max_abs_torque_Nm"] for n in segs], axis=0), whole["max_abs_torque_Nm"])
    assert max(n["max_tip_error_m"] for n in segs) == whole["max_tip_error_m"]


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


# --------------------------------------------------------------------------- #
BAD = [
    ("goal: [0.0, 1.0, 0.0]\ntask: [{goal: [-0.6, 1.1, 0.3]}]", "'goal' = [0.0, 1.0, 0.0] cannot be used with 'task'"),
    ("duration_s: 5\ntask: [{goal: [-0.6, 1.1, 0.3]}]", "'duration_s' = 5.0 cannot be used with 'task'"),
    ("payload_mass_kg: 5\ntask: [{goal: [-0.6, 1.1, 0.3]}]", "'payload_mass_kg' = 5.0 cannot be used with 'task'"),
    ("sim_time_s: 50\ntask: [{goal: [-0.6, 1.1, 0.3]}]", "'sim_time_s' = 50.0 cannot be used with 'task'"),
    ("task: [{goal: [-0.6, 1.1, 0.3], duration_s: fast}]", "'task[0].duration_s' must be a number or auto, got 'fast'"),
    ("task: [{goal: [-0.6, 1.1, 0.3], duration_s: -1}]", "'task[0].duration_s' must be auto or in ["),
    ("task: [{goal: [-0.6, 1.1, 0.3], dwell_s: -1}]", "'task[0].dwell_s' must be in [0, "),
    ("task: [{goal: [-0.6, 1.1, 0.3], payload_mass_kg: 150}]", "'task[0].payload_mass_kg' must be in [0, 100] kg, got 150"),
    ("task: [{goal: [-0.6, 1.1]}]", "'task[0].goal' must be 3 finite coordinates (m)"),
    ("task: [{payload_mass_kg: 1}]", "'task[0].goal' must be 3 finite coordinates (m), got []"),
    ("task: [{goal: [-0.6, 1.1, 0.3], speed: 1}]", "unknown scenario field 'task[0].speed'; allowed: goal, payload_mass_kg, duration_s, dwell_s"),
    ("task: {goal: [-0.6, 1.1, 0.3]}", "scenario field 'task' must be a list"),
    ("task: [{goal: [5.0, 0.0, 0.0], duration_s: 2}]", "task[0] (from [-0.8, 1.0, 0.6] to [5.0, 0.0, 0.0]): scenario field 'goal'"),
    ("task: [{goal: [-0.8, 1.0, 0.6]}]", "'task[0].duration_s' is auto but the segment does not move"),
    (
        "modal_poles: [{omega_rad_s: 2}, {omega_rad_s: 2}, {omega_rad_s: 3}, {omega_rad_s: 3}]\ntask: [{goal: [-0.6, 1.1, 0.3]}]",
        "'task[0].duration_s' is auto, which sets equal poles",
    ),
    ("controller_payload_error: 2\ntask: [{goal: [-0.6, 1.1, 0.3], duration_s: 2}]", "'controller_payload_error' must be in [-1, 1], got 2.0"),
    (
        "controller_payload_error: 0.5\ntask: [{goal: [-0.6, 1.1, 0.3], payload_mass_kg: 80, duration_s: 2}]",
        "makes the controller model 120 kg for the 80 kg of 'task[0].payload_mass_kg'",
    ),
    ("controller_payload_error: 0.5\npayload_mass_kg: 80", "makes the controller model 120 kg for a 80 kg payload"),
    ("task: [" + ", ".join(["{goal: [-0.6, 1.1, 0.3], duration_s: 1}"] * 51) + "]", "lists 51 segments; at most 50"),
    # a scheme a task does not run is refused, not silently replaced by another
    (
        "redundancy: {scheme: planned_orbit, objective: stiffness}\ntask: [{goal: [-0.6, 1.1, 0.3], duration_s: 2}]",
        "'redundancy.scheme' = 'planned_orbit' is not available in a task",
    ),
    (
        "arm: full\ntask: [{goal: [-0.6, 1.1, 0.3], duration_s: 2}]",
        "scenario field 'task' is not supported with arm: full",
    ),
]


@pytest.mark.parametrize("text, words", BAD)
def test_bad_task_values_are_one_line(text, words):
    with pytest.raises(ScenarioError) as info:
        scenario_from_yaml("start: [-0.8, 1.0, 0.6]\n" + text)
    msg = str(info.value)
    assert words in msg and "\n" not in msg


@pytest.mark.parametrize("text, words", [BAD[4], BAD[7], BAD[0]])
def test_cli_bad_task_exit_2(tmp_path, capsys, text, words):
    path = tmp_path / "bad.yaml"
    path.write_text("start: [-0.8, 1.0, 0.6]\n" + text + "\n")
    out = tmp_path / "out"
    assert main(["simulate", "--scenario", str(path), "--output", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert words in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not out.exists()


def test_cli_runs_a_task_and_writes_segments(tmp_path, capsys):
    import json

    path = tmp_path / "task.yaml"
    path.write_text(NUMERIC_TASK + "log_period_s: 0.1\n")
    out = tmp_path / "out"
    assert main(["simulate", "--scenario", str(path), "--output", str(out), "--plots", "none", "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert [s["payload_mass_kg"] for s in summary["segments"]] == [0.0, 60.0, 0.0]
    assert summary["sim_time_s"] == pytest.approx(7.0, abs=1e-9) and summary["task_time_s"] == pytest.approx(7.0)
    assert "task of 3 segments" in capsys.readouterr().out
    log = np.load(out / "log.npz")
    assert log["t"][-1] == pytest.approx(7.0, abs=1e-9)
    np.testing.assert_allclose(log["segment_times_s"], [[0, 2, 2.5], [2.5, 4, 4.5], [4.5, 6.5, 7]], atol=1e-12)
    assert math.isclose(summary["final_tip_error_m"], np.linalg.norm(forward_kinematics(np.array(summary["final_joint_angles_rad"])) - [-0.6, 1.1, 0.2]), rel_tol=1e-9)


def test_the_readme_task_example_loads():
    from pathlib import Path

    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    text = readme.split("## Tasks: several moves in one run")[1].split("```yaml\n")[1].split("```")[0]
    s = scenario_from_yaml(text)
    assert [seg.duration_s for seg in s.task] == [None, None, 12.5]
    assert [seg.payload_mass_kg for seg in s.task] == [0.0, 100.0, 0.0] and s.task[2].dwell_s == 2.0


def test_work_bounds_count_the_whole_task(numeric, tmp_path, capsys):
    # exact without auto segments; a lower bound (the tip-speed rule's T) with them
    s = scenario_from_yaml(NUMERIC_TASK)
    assert s.sim_time == pytest.approx(numeric.sim_time_s, abs=1e-12) == pytest.approx(7.0)
    _, shipped = load_scenario("pick_and_place")
    segs = resolve_task(shipped, plan=lambda a, b, payload_mass_kg, base: _FakePlan(1.875 * np.linalg.norm(np.subtract(b, a)) / 0.5))
    assert shipped.sim_time == pytest.approx(segs[-1].t_end_s, rel=1e-12)
    # a task of 50 long holds at a fast gain-update rate is refused before it runs (status 2)
    path = tmp_path / "long.yaml"
    path.write_text("gain_update: {period_s: 0.001}\ntask: [" + ", ".join(["{goal: [-0.6, 1.1, 0.3], duration_s: 100}"] * 50) + "]\n")
    assert main(["simulate", "--scenario", str(path), "--output", str(tmp_path / "o"), "--quiet"]) == 2
    assert "over 5000 s" in capsys.readouterr().err


class _FakePlan:
    """A stand-in for plan_move's result in the bound check (T only)."""

    def __init__(self, T):
        self.duration_s = float(T)
        self.omega_rad_s = 2 * math.pi * 4 / self.duration_s


def test_gain_updater_pole_scale_and_update_now():
    from diagrams.arm.model import make_plant
    from diagrams.control.modal import ModalPoles, equal_pole_gains, gains_to_vector
    from diagrams.systems.gain_updater import GainUpdater

    upd = GainUpdater(make_plant(), ModalPoles.equal(2.4, 1.0), model_payload_mass_kg=10.0)
    ctx = upd.CreateDefaultContext()
    q = np.array([0.1, 1.0, 0.2, -0.9])
    upd.get_input_port().FixValue(ctx, np.concatenate([q, np.zeros(4)]))
    assert upd.pole_scale(ctx) == 1.0 and upd.model_payload_mass(ctx) == 10.0
    upd.set_pole_scale(ctx, 0.5)
    upd.set_model_payload_mass(ctx, 30.0)
    expected = gains_to_vector(*equal_pole_gains(mass_matrix(q, 30.0), 1.2, 1.0))  # eq. (11) at ω = 0.5 · 2.4
    assert np.abs(upd.compute_gains(ctx, q) - expected).max() <= 1e-9 * np.abs(expected).max()
    ctx.SetTime(1.234)
    upd.update_now(ctx)
    assert upd.update_count(ctx) == 1 and upd.update_times(ctx).tolist() == [1.234]
    held = upd.GetOutputPort("gains").Eval(ctx)
    assert np.abs(held - expected).max() <= 1e-9 * np.abs(expected).max()
    with pytest.raises(ValueError, match="pole scale must be finite and > 0"):
        upd.set_pole_scale(ctx, 0.0)


def test_task_scenarios_refuse_the_single_move_diagram_paths():
    from diagrams.simulation.diagram import build_diagram

    s = scenario_from_yaml(NUMERIC_TASK)
    with pytest.raises(ValueError, match="builds its own diagram"):
        build_diagram(s)
    arm = build_diagram(Scenario())
    with pytest.raises(ValueError, match="retarget cannot take a scenario with a task"):
        arm.retarget(s)
    with pytest.raises(ValueError, match="runs on its own diagram"):
        simulate(s, diagram=arm)
    with pytest.raises(ValueError, match="runs on its own diagram"):
        simulate(s, reference="leafsystem")
