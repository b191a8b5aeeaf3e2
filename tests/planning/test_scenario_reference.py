"""Tests of :mod:`diagrams.planning.scenario_reference`.

A scenario's references: its start configuration, joint reference and tip reference.
"""

import dataclasses
import math

import numpy as np
import pytest
from pydrake.common.yaml import yaml_dump, yaml_load
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from diagrams.arm.kinematics import inverse_kinematics
from diagrams.config.scenario import Scenario, ScenarioError
from diagrams.planning.joint_paths import orbit_angle_joint_path, orbit_angle_rates
from diagrams.planning.scenario_reference import joint_reference, start_configuration, tip_reference
from diagrams.planning.trajectory import quintic_tip_path
from diagrams.simulation.diagram import build_diagram
from diagrams.simulation.validation import load_scenario, scenario_from_yaml
from diagrams.systems.references import ResolvedRateReference
from diagrams.systems.trajectory_source import QuinticTrajectorySource


TOL_RAD = 1e-9  # the bound, on values (rad) and rates (rad/s)


ORBIT_SCENARIOS = {
    "fig4": "",
    # another start and goal, crossing the workspace the other way
    "unequal_path": "start: [0.96, -0.4, 0.35]\ngoal: [-0.94, 0.54, -0.006]\nduration_s: 7.0\n",
    # another orbit angle on the paper's path
    "orbit_angle_0.3": "redundancy: {scheme: orbit_angle, orbit_angle_rad: 0.3, elbow: -1, shoulder: 1}\n",
    # the other elbow and shoulder branch
    "other_branch": "start: [0.5, -1.0, 0.6]\ngoal: [-0.3, -1.2, -0.7]\n"
    "redundancy: {scheme: orbit_angle, orbit_angle_rad: 0.0, elbow: 1, shoulder: -1}\n",
    # θ1 turns by more than π
    "joint_beyond_pi": "start: [-0.0624, 0.6983, -0.1417]\ngoal: [-0.756, -1.493, 0.327]\nduration_s: 12.0\n"
    "redundancy: {scheme: orbit_angle, orbit_angle_rad: 1.2, elbow: -1, shoulder: -1}\n",
    # θ1 passes ±π, where atan2 wraps, so the unwrap matters
    "across_the_wrap": "start: [-1.2, 0.6, -0.3]\ngoal: [-0.9, -0.7, 0.4]\n"
    "redundancy: {scheme: orbit_angle, orbit_angle_rad: 0.0, elbow: 1, shoulder: 1}\n",
}


FIG4 = """
start: [-0.8, 1.0, 0.6]
goal: [0.6, 1.2, -0.8]
duration_s: 10.0
sim_time_s: 20.0
omega_rad_s: 2.4
zeta: 1.0
gain_update: {mode: periodic, period_s: 0.25}
redundancy: {scheme: orbit_angle, orbit_angle_rad: 0.0, elbow: -1, shoulder: 1}
"""


def _scenario(extra: str):
    """Fig. 4 with the top-level fields of ``extra`` (YAML) replaced."""
    data = yaml_load(data=FIG4)
    data.update(yaml_load(data=extra) if extra.strip() else {})
    return scenario_from_yaml(yaml_dump(data))


def _values(traj, t):
    return traj.vector_values(list(t)).T, traj.MakeDerivative().vector_values(list(t)).T


@pytest.mark.parametrize("name", sorted(ORBIT_SCENARIOS))
def test_orbit_angle_reference_matches_the_closed_form(name, rng):
    s = _scenario(ORBIT_SCENARIOS[name])
    T = s.duration_s
    fit = joint_reference(s)
    t = np.sort(np.concatenate([rng.uniform(0.0, T, 20000), [0.0, T]]))
    p, v, _ = quintic_tip_path(t, s.start, s.goal, T)
    r = s.redundancy
    q_exp = orbit_angle_joint_path(p, r.orbit_angle_rad, r.elbow, r.shoulder, q_start=start_configuration(s))
    qd_exp = orbit_angle_rates(q_exp, v)
    q, qd = _values(fit.trajectory, t)
    np.testing.assert_array_less(np.abs(q - q_exp).max(), TOL_RAD)
    # rates: 1e-9 rad/s, or 1e-9 of the largest rate where that is larger (fit_cubic_hermite, Notes)
    rate_bound = max(TOL_RAD, 1e-9 * np.abs(qd_exp).max())
    assert fit.rate_tolerance_rad_s <= rate_bound * 1.001 and not fit.rate_floor_reached
    np.testing.assert_array_less(np.abs(qd - qd_exp).max(), rate_bound)
    np.testing.assert_allclose(q[:, 2], r.orbit_angle_rad, atol=1e-12)  # θ3 held
    # the cases are what they claim
    if name == "joint_beyond_pi":
        assert np.ptp(q_exp[:, 0]) > math.pi
    if name == "across_the_wrap":
        assert np.ptp(inverse_kinematics(p, r.orbit_angle_rad, r.elbow, r.shoulder)[:, 0]) > 1.9 * math.pi
        assert np.abs(np.diff(q[:, 0])).max() < 0.01  # while the reference stays continuous


@pytest.mark.parametrize("name", ["fig4", "across_the_wrap"])
def test_reference_holds_the_goal_after_T(name):
    """Through the C++ TrajectorySource, as the diagram sees it: θ_d = IK(goal), θ̇_d = 0 for t > T."""
    s = _scenario(ORBIT_SCENARIOS[name])
    arm = build_diagram(s)
    ctx = arm.diagram.CreateDefaultContext()
    r = s.redundancy
    path = quintic_tip_path(np.linspace(0, s.duration_s, 4001), s.start, s.goal, s.duration_s)[0]
    q_goal = orbit_angle_joint_path(path, r.orbit_angle_rad, r.elbow, r.shoulder, q_start=start_configuration(s))[-1]
    for t in (s.duration_s + 1e-6, 1.5 * s.duration_s, 2 * s.duration_s, 5 * s.duration_s):
        ctx.SetTime(t)
        xd = arm.desired_state_port.Eval(arm.reference.GetMyContextFromRoot(ctx))
        np.testing.assert_allclose(xd[:4], q_goal, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(xd[4:], 0.0)
        tip = arm.tip_state_port.Eval(arm.source.GetMyContextFromRoot(ctx))
        np.testing.assert_allclose(tip[:3], s.goal, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(tip[3:], 0.0)


def test_tip_reference_is_eq14(rng):
    s = _scenario(ORBIT_SCENARIOS["unequal_path"])
    traj = tip_reference(s)
    t = rng.uniform(0, s.duration_s, 2000)
    p, v, _ = quintic_tip_path(t, s.start, s.goal, s.duration_s)
    pt, vt = _values(traj, t)
    np.testing.assert_allclose(pt, p, rtol=0, atol=1e-13)
    np.testing.assert_allclose(vt, v, rtol=0, atol=1e-13)


def _rk5_resolved_rate(s, h=0.01):
    """θ_d, θ̇_d of eq. (15) by Drake's RK5 (accuracy 1e-12) on the LeafSystem path, sampled every h."""
    b = DiagramBuilder()
    src = b.AddSystem(QuinticTrajectorySource(s.start, s.goal, s.duration_s))
    ref = b.AddSystem(ResolvedRateReference(start_configuration(s)))
    b.Connect(src.GetOutputPort("tip_state"), ref.GetInputPort("tip_state"))
    log = LogVectorOutput(ref.GetOutputPort("desired_state"), b, h)
    diagram = b.Build()
    ctx = diagram.CreateDefaultContext()
    sim = Simulator(diagram, ctx)
    ApplySimulatorConfig(SimulatorConfig(integration_scheme="runge_kutta5", accuracy=1e-12, max_step_size=h), sim)
    sim.AdvanceTo(s.duration_s + 1.0)
    data = log.FindLog(ctx)
    return data.sample_times(), data.data().T


@pytest.mark.parametrize(
    "extra",
    [
        "redundancy: {scheme: pseudo_inverse}\n",
        "start: [0.5, -1.0, 0.6]\ngoal: [-0.3, -1.2, -0.7]\nduration_s: 6.0\n"
        "redundancy: {scheme: pseudo_inverse, elbow: 1, shoulder: -1}\n",
    ],
    ids=["fig5", "other_path_and_branch"],
)
def test_pseudo_inverse_reference_matches_a_tight_rk5_integration(extra):
    s = _scenario(extra)
    t, x = _rk5_resolved_rate(s)
    q, qd = _values(joint_reference(s).trajectory, t)
    np.testing.assert_array_less(np.abs(q - x[:, :4]).max(), TOL_RAD)
    np.testing.assert_array_less(np.abs(qd - x[:, 4:]).max(), TOL_RAD)
    # held after T (exactly 0 through the TrajectorySource, which zeroes derivatives beyond T)
    assert np.abs(x[-1, 4:]).max() == 0.0 and np.abs(qd[t > s.duration_s]).max() < 1e-15


@pytest.mark.parametrize("tol", [0.0, -1.0, float("nan"), 1e-16])
def test_bad_tolerance_raises(tol):
    with pytest.raises(ValueError, match="tolerance"):
        joint_reference(_scenario(""), tol_rad=tol)


def test_start_configuration_is_on_the_scenario_branch():
    from diagrams.arm.kinematics import branch_of, forward_kinematics

    _, s = load_scenario("fig4")
    q = start_configuration(s)
    np.testing.assert_allclose(forward_kinematics(q), s.start, atol=1e-12)
    assert branch_of(q) == (-1, 1) and q[2] == 0.0 and math.isfinite(q.sum())
    assert isinstance(s, Scenario)


def test_pseudo_inverse_starts_from_theta3_zero():
    """The pseudo-inverse scheme starts at the IK with θ3 = 0 whatever orbit_angle_rad says (so a file may not set it)."""
    with pytest.raises(ScenarioError, match=r"'redundancy.orbit_angle_rad' = 0.3 has no effect with redundancy.scheme: pseudo_inverse"):
        load_scenario("fig5", ["redundancy.orbit_angle_rad=0.3"])
    _, s = load_scenario("fig5")
    s = dataclasses.replace(s, redundancy=dataclasses.replace(s.redundancy, orbit_angle_rad=0.3))
    assert start_configuration(s)[2] == 0.0
    _, s = load_scenario("fig4", ["redundancy.orbit_angle_rad=0.3"])
    assert start_configuration(s)[2] == 0.3


def test_planned_orbit_starts_at_the_plans_theta3():
    """planned_orbit: the start configuration is the IK of the start at the plan's θ3(0) (here far from 0)."""
    from diagrams.arm.kinematics import forward_kinematics
    from diagrams.planning.orbit_planning import plan_for_scenario

    _, s = load_scenario("fig4_obstacle")
    theta3 = float(plan_for_scenario(s).theta3(0.0)[0])
    q = start_configuration(s)
    assert abs(theta3) > 1.0  # the obstacle pushes the elbow round
    np.testing.assert_allclose(q, inverse_kinematics(s.start, theta3, -1, 1), atol=1e-12)
    np.testing.assert_allclose(forward_kinematics(q), s.start, atol=1e-12)


def test_joint_reference_uses_each_tolerance_for_its_own_bound():
    _, s = load_scenario("fig4")
    fit = joint_reference(s, tol_rad=1e-8, tol_rad_s=1e-5)
    assert fit.rate_tolerance_rad_s == 1e-5  # the rate bound asked (above 1e-9 of the largest rate)
    assert fit.max_error_rad <= 0.5e-8 and fit.max_rate_error_rad_s <= 0.5e-5
