"""Tests of :mod:`diagrams.simulation.preflight`.

Preflight: how much work a scenario asks for, checked before it runs.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from diagrams.cli.main import main
from diagrams.config.scenario import ScenarioError
from diagrams.planning.task_path import resolve_task
from diagrams.simulation.preflight import check_stability, estimate_work
from diagrams.simulation.validation import load_scenario, scenario_from_yaml

from helpers import NUMERIC_TASK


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


def test_a_fine_log_period_is_refused_with_steps_too():
    """Thinning walks every multiple of log_period_s, so its bound holds without the clock as well."""
    _, steps = load_scenario("fig4", ["log_period_s=1e-6", "log_at=steps"])
    w = estimate_work(steps)
    assert w.log_samples == 20_000_002 and "log clock" not in w.binding


def test_the_work_estimate_counts_the_controller_rate():
    from diagrams.simulation.preflight import WorkLimitError, check_work, estimate_work

    _, s = load_scenario("fig4", ["controller.rate_hz=1e5"])
    assert estimate_work(s).integrator_steps >= 20 * 1e5
    with pytest.raises(WorkLimitError, match=r"controller.rate_hz = 100000 Hz"):
        check_work(s)


def test_work_bounds_count_the_whole_task(numeric_task, tmp_path, capsys):
    # exact without auto segments; a lower bound (the tip-speed rule's T) with them
    s = scenario_from_yaml(NUMERIC_TASK)
    assert s.sim_time == pytest.approx(numeric_task.sim_time_s, abs=1e-12) == pytest.approx(7.0)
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


def test_preflight_counts_the_contact_spring_from_drakes_plant():
    """√(k_w/m), m the smallest task-space inertia at the goal, from Drake's own M and J."""
    from pydrake.multibody.tree import JacobianWrtVariable

    from diagrams.arm.model import make_plant, tip_frame
    from diagrams.simulation.preflight import estimate_work

    s = scenario_from_yaml(
        "start: [0.6, 1.2, -0.7]\nduration_s: 2\nsim_time_s: 4\n"
        "wall: {point: [0.6, 1.2, -0.8], normal: [0, 0, 1], stiffness_N_m: 1.0e8}\ngoal_behind_wall_m: 0.01\n"
    )
    plant = make_plant()
    ctx = plant.CreateDefaultContext()
    from diagrams.arm.kinematics import inverse_kinematics

    plant.SetPositions(ctx, inverse_kinematics(s.goal, 0.0, -1, 1))
    M = plant.CalcMassMatrix(ctx)
    J = plant.CalcJacobianTranslationalVelocity(
        ctx, JacobianWrtVariable.kV, tip_frame(plant), np.zeros(3), plant.world_frame(), plant.world_frame()
    )
    m_min = 1.0 / np.linalg.eigvalsh(J @ np.linalg.solve(M, J.T)).max()
    w = estimate_work(s)
    assert w.fastest_pole_rad_s == pytest.approx(np.sqrt(1e8 / m_min), rel=1e-9)
    assert w.integrator_steps == int(np.ceil(4.0 * np.sqrt(1e8 / m_min) / 2.5))
    assert "stability of the explicit integrator" in w.binding


# --------------------------------------------------------------------------- #
# the dc drive's poles
# --------------------------------------------------------------------------- #
def test_the_dc_drive_armature_pole_is_minus_r_over_l():
    """With a slow current loop (2π·10 Hz = 63 rad/s) the armature pole −R/L = −2000 rad/s (hand:
    R = 2 Ω, L = 1 mH) is the fastest; L/R would be 5e-4 rad/s and leave the current loop the fastest."""
    _, s = load_scenario("fig4", ["motor.model=dc", "motor.dc.current_bandwidth_hz=10", "motor.dc.resistance_ohm=2", "motor.dc.inductance_H=1e-3"])
    w = estimate_work(s)
    assert w.fastest_pole_rad_s == pytest.approx(2.0 / 1e-3, rel=1e-12)
    assert w.integrator_steps == math.ceil(20.0 * 2000.0 / 2.5)
    # the default current loop (2π·1 kHz) is faster than R/L = 1000 rad/s
    _, d = load_scenario("fig4", ["motor.model=dc"])
    assert estimate_work(d).fastest_pole_rad_s == pytest.approx(2 * math.pi * 1000.0, rel=1e-12)


# --------------------------------------------------------------------------- #
# a contact run: the wall's sticking friction bounds the step
# --------------------------------------------------------------------------- #
def _friction_rate_by_hand(s, depth, inv_m_from_drake=True):
    """μ d n̂ᵀK n̂ / (m v_s), K = ω² (J M⁻¹ Jᵀ)⁻¹ (equal poles, eq. 13) from Drake's M and J at the goal."""
    from pydrake.multibody.tree import JacobianWrtVariable

    from diagrams.arm.kinematics import inverse_kinematics
    from diagrams.arm.model import make_plant, tip_frame

    plant = make_plant()
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, inverse_kinematics(s.goal, 0.0, -1, 1))
    M = plant.CalcMassMatrix(ctx)
    J = plant.CalcJacobianTranslationalVelocity(
        ctx, JacobianWrtVariable.kV, tip_frame(plant), np.zeros(3), plant.world_frame(), plant.world_frame()
    )
    Lam_inv = J @ np.linalg.solve(M, J.T)
    K = s.omega_rad_s**2 * np.linalg.inv(Lam_inv)
    n = np.asarray(s.wall.normal, float) / np.linalg.norm(s.wall.normal)
    N = depth * n @ K @ n
    return s.wall.friction * N * np.linalg.eigvalsh(Lam_inv).max() / s.wall.stiction_tolerance_m_s


@pytest.mark.parametrize(
    "sets,depth,d0",
    [
        (["wall.point=[-0.8,1.0,0.6]", "wall.normal=[0,0,1]"], 1.4, 0.0),  # the plane through the start
        (["wall.point=[0.6,1.2,0.2]", "wall.normal=[0,0,1]"], 1.0, 0.4),  # the goal 1 m behind it
        (["wall.point=[0.6,1.2,0.0]", "wall.normal=[0,0,1]"], 0.8, 0.6),
    ],
)
def test_a_goal_far_behind_the_wall_is_refused_before_any_work(sets, depth, d0, tmp_path, capsys):
    from diagrams.simulation.preflight import WorkLimitError, check_work, contact_friction_rate

    _, s = load_scenario("fig4", sets)
    rate, pushing = contact_friction_rate(s)
    assert rate == pytest.approx(_friction_rate_by_hand(s, depth), rel=1e-9)
    assert pushing == pytest.approx(10.0 + 10.0 * depth / (depth + d0), rel=1e-12)  # the hold, and the move past the plane
    w = estimate_work(s)
    assert w.integrator_steps == math.ceil(pushing * rate / 2.5) > 500_000
    assert "wall.friction" in w.binding and "wall.stiction_tolerance_m_s" in w.binding
    with pytest.raises(WorkLimitError, match="wall.friction"):
        check_work(s)
    assert check_work(s, allow_long=True).integrator_steps == w.integrator_steps
    out = tmp_path / "o"
    argv = ["simulate", "--scenario", "fig4", "--output", str(out), "--quiet", "--no-plots"]
    assert main(argv + [x for kv in sets for x in ("--set", kv)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "wall.friction" in err[0] and "--allow-long" in err[0] and "behind the wall" in err[0]
    assert not out.exists()


def test_the_friction_bound_is_zero_when_the_tip_need_not_push():
    from diagrams.simulation.preflight import contact_friction_rate

    _, front = load_scenario("fig4", ["wall.point=[-0.8,1.0,0.6]", "wall.normal=[1,0,0]"])  # the goal in front
    assert contact_friction_rate(front) == (0.0, 0.0)
    assert "friction" not in estimate_work(front).binding
    _, slippery = load_scenario("fig4", ["wall.point=[-0.8,1.0,0.6]", "wall.normal=[0,0,1]", "wall.friction=0"])
    assert contact_friction_rate(slippery) == (0.0, 0.0)
    _, implicit = load_scenario("fig4", ["wall.point=[-0.8,1.0,0.6]", "wall.normal=[0,0,1]", "simulator.integration_scheme=implicit_euler"])
    assert "friction" not in estimate_work(implicit).binding


def test_a_shallow_push_is_bounded_by_its_friction_and_passes():
    """goal_behind_wall_m = 0.05 (the wall 1.35 m below the start): the hand rate, and within the bound."""
    from diagrams.simulation.preflight import check_work, contact_friction_rate

    _, a = load_scenario("fig4", ["wall.point=[0.6,1.2,-0.75]", "wall.normal=[0,0,1]", "goal_behind_wall_m=0.05"])
    rate, pushing = contact_friction_rate(a)
    assert rate == pytest.approx(_friction_rate_by_hand(a, 0.05), rel=1e-9)
    assert pushing == pytest.approx(10.0 + 10.0 * 0.05 / (0.05 + 1.35), rel=1e-9)
    w = check_work(a)
    assert w.integrator_steps == math.ceil(pushing * rate / 2.5) < 500_000 and "friction" in w.binding


def test_the_friction_bound_binds_whenever_it_is_the_largest():
    """A shallow push (0.05 m) with a 1 ms step cap: the cap asks 20 000 steps, the friction ~48 000; the larger binds."""
    from diagrams.simulation.preflight import contact_friction_rate

    sets = ["wall.point=[0.6,1.2,-0.75]", "wall.normal=[0,0,1]", "goal_behind_wall_m=0.05"]
    _, s = load_scenario("fig4", sets + ["simulator.max_step_size=1e-3"])
    rate, pushing = contact_friction_rate(s)
    friction_steps = math.ceil(pushing * rate / 2.5)
    assert 20_000 < friction_steps < 200_000
    w = estimate_work(s)
    assert w.integrator_steps == friction_steps and "friction" in w.binding
    _, capped = load_scenario("fig4", sets + ["simulator.max_step_size=1e-4"])  # now the cap's 200 000 bind
    w = estimate_work(capped)
    assert w.integrator_steps == 200_000 and "max_step_size" in w.binding
