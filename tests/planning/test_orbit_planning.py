"""Tests of :mod:`diagrams.planning.orbit_planning`.

Planning the orbit angle θ3 along the tip path: the ``planned_orbit`` redundancy scheme.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from diagrams.arm.clearance import ClearanceModel
from diagrams.arm.kinematics import inverse_kinematics
from diagrams.arm.seven_dof.drake_model import make_full_plant
from diagrams.config.scenario import ScenarioError
from diagrams.control.modal import scenario_poles
from diagrams.control.stiffness import compliance_dcgain
from diagrams.planning.orbit_planning import MAX_SPEED_FACTOR, plan_for_scenario, planned_orbit_joint_state
from diagrams.planning.pose_reference import full_joint_reference
from diagrams.planning.scenario_reference import joint_reference
from diagrams.planning.trajectory import minimum_jerk_profile, quintic_tip_path
from diagrams.simulation.run import simulate
from diagrams.simulation.validation import load_scenario

from helpers import PLANE_Z_M


# --------------------------------------------------------------------------- #
# The planned_orbit scheme: θ3(s) planned along the path (diagrams.planning.orbit_planning).
#
# Every check is against something computed independently of the planner:
# the SceneGraph clearance of the *simulated* motion, python-control's DC gain of
# the closed loop (``compliance_dcgain``) for the stiffness, the joint angles
# compared with the limits by hand, the elbow position from Drake's
# ``MultibodyPlant``, brute-force scans over θ3, and the closed-form IK at the
# plan's θ3(t) for the reference.
# --------------------------------------------------------------------------- #
NO_OBSTACLES = ["obstacles=[]"]
#: The same path, θ3 held at 0, no obstacles: for the path geometry alone.
PATH_ONLY = ["obstacles=[]", "redundancy.scheme=orbit_angle"]
TWO_PI = 2.0 * math.pi


def _scenario(*overrides):
    return load_scenario("fig4_obstacle", list(overrides))[1]


def _path(s, frac):
    return np.asarray(s.start) + np.asarray(frac)[:, None] * (np.asarray(s.goal) - np.asarray(s.start))


# --------------------------------------------------------------------------- #
# Obstacles: θ3 = 0 collides, the plan keeps the margin in the simulated motion
# --------------------------------------------------------------------------- #
def test_shipped_obstacle_scenario_collides_at_theta3_zero_and_is_avoided_when_planned():
    held = simulate(_scenario("redundancy.scheme=orbit_angle")).summary()
    planned_s = _scenario()
    planned = simulate(planned_s).summary()
    margin = planned_s.redundancy.clearance_margin_m
    assert held["min_clearance_m"] < 0.0  # θ3 = 0 passes through the sphere (measured: -0.19 m)
    assert planned["min_clearance_m"] >= margin  # measured: 0.58 m
    # the plan itself was verified against the same margin
    assert plan_for_scenario(planned_s).min_clearance_m >= margin


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_random_obstacles_planned_or_refused(seed):
    """Seeded random spheres and boxes near the θ3 = 0 arm: either a plan whose dense
    reference keeps the margin (measured again with a fresh SceneGraph model at the
    fitted reference's own samples), or a one-line refusal naming a point."""
    rng = np.random.default_rng(seed)
    base = _scenario(*PATH_ONLY)
    frac = rng.uniform(0.2, 0.8, size=2)
    q0 = inverse_kinematics(_path(base, frac), 0.0, -1, 1)
    from diagrams.arm.kinematics import elbow_position

    centres = 0.5 * (elbow_position(q0) + _path(base, frac) * rng.uniform(0.3, 0.7))
    obstacles = [
        f"{{sphere: {{center: {np.round(centres[0], 4).tolist()}, radius: {rng.uniform(0.08, 0.2):.3f}}}}}",
        f"{{box: {{center: {np.round(centres[1], 4).tolist()}, size: {np.round(rng.uniform(0.1, 0.3, 3), 3).tolist()}, "
        f"rpy: {np.round(rng.uniform(-1, 1, 3), 3).tolist()}}}}}",
    ]
    try:
        s = _scenario(f"obstacles=[{', '.join(obstacles)}]")
    except ScenarioError as exc:
        msg = str(exc)
        assert "\n" not in msg and "% of the way, tip [" in msg
        return
    fit = joint_reference(s)
    t = np.linspace(0.0, s.duration_s, 801)
    q = fit.trajectory.vector_values(t).T
    clearance = ClearanceModel(s.obstacles).clearances(q)
    assert clearance.min() >= s.redundancy.clearance_margin_m - 1e-6


def test_random_obstacle_simulated_clearance_keeps_margin():
    """One random sphere right on the θ3 = 0 elbow path, simulated end to end."""
    rng = np.random.default_rng(7)
    base = _scenario(*PATH_ONLY)
    frac = rng.uniform(0.3, 0.7)
    from diagrams.arm.kinematics import elbow_position

    c = elbow_position(inverse_kinematics(_path(base, [frac])[0], 0.0, -1, 1))
    s = _scenario(f"obstacles=[{{sphere: {{center: {np.round(c, 4).tolist()}, radius: {rng.uniform(0.1, 0.2):.3f}}}}}]")
    held = simulate(_scenario(f"obstacles=[{{sphere: {{center: {np.round(c, 4).tolist()}, radius: 0.1}}}}]", "redundancy.scheme=orbit_angle"))
    assert held.summary()["min_clearance_m"] < 0.0
    assert simulate(s).summary()["min_clearance_m"] >= s.redundancy.clearance_margin_m


# --------------------------------------------------------------------------- #
# Objectives
# --------------------------------------------------------------------------- #
def test_stiffness_objective_raises_directional_stiffness_over_theta3_zero():
    """nᵀKn along x, with K⁻¹ from python-control's DC gain of the closed loop
    (diagrams.control.stiffness.compliance_dcgain), not from the planner's eq. 13."""
    s = _scenario(*NO_OBSTACLES, "redundancy.objective=stiffness", "redundancy.stiffness_direction=[2, 0, 0]")
    plan = plan_for_scenario(s)
    frac = np.linspace(0.0, 1.0, 21)
    p = _path(s, frac)
    n = np.array([1.0, 0.0, 0.0])

    def k(theta3):
        q = inverse_kinematics(p, theta3, -1, 1)
        return np.array([n @ np.linalg.inv(compliance_dcgain(qi, scenario_poles(s))) @ n for qi in q])

    planned, held = k(plan.theta3(frac)), k(np.zeros_like(frac))
    factor = planned.mean() / held.mean()
    assert factor > 2.5  # measured 2.86 (173 N/m against 60 N/m, mean along the path)
    # the rate bound keeps θ3 from the pointwise best at the goal; the start, where θ3 is free, is stiffer
    assert planned[0] > 2.0 * held[0]


def _within_limits(q, limits):
    lo, hi = limits[:, 0], limits[:, 1]
    a = lo + np.mod(q - lo, TWO_PI)
    return (a <= hi + 1e-9) | (np.abs(a - lo - TWO_PI) < 1e-9)


#: Limits that cut the feasible set at the goal (shoulder_roll) and leave the start free.
LIMITS = [[0.5, 3.5], [0.3, 2.8], [-1.5, 1.5], [-3.0, -0.2]]


def test_joint_centering_stays_within_limits_and_near_the_pointwise_best():
    s = _scenario(*NO_OBSTACLES, "redundancy.objective=joint_centering", f"joint_limits_rad={LIMITS}")
    plan = plan_for_scenario(s)
    limits = np.array(LIMITS)
    frac = np.linspace(0.0, 1.0, 41)
    p = _path(s, frac)
    q = inverse_kinematics(p, plan.theta3(frac), -1, 1)
    assert _within_limits(q, limits).all()

    def margin(qs):  # the normalised distance from the nearest limit, written out again
        lo, hi = limits[:, 0], limits[:, 1]
        a = lo + np.mod(qs - lo, TWO_PI)
        d = np.where(a <= hi, np.minimum(a - lo, hi - a), -np.minimum(a - hi, lo + TWO_PI - a)) / (0.5 * (hi - lo))
        return d.min(axis=-1)

    grid = np.linspace(-math.pi, math.pi, 721)
    res = inverse_kinematics(np.repeat(p[:, None], len(grid), 1), grid[None], -1, 1, errors="mask")
    best = np.where(res.valid, margin(np.nan_to_num(res.q)), -np.inf).max(axis=1)
    got = margin(q)
    # the rate bound may keep it off the pointwise best; on average it is close
    assert got.mean() >= best.mean() - 0.05
    assert got.min() > 0.0


def test_elbow_height_keeps_the_elbow_above_the_plane_by_drake_plant():
    from diagrams.arm.model import make_plant

    s = _scenario(*NO_OBSTACLES, "redundancy.objective=elbow_height", "redundancy.elbow_plane={point: [0, 0, -0.5], normal: [0, 0, 1]}")
    plan = plan_for_scenario(s)
    plant = make_plant()
    ctx = plant.CreateDefaultContext()
    body = plant.GetBodyByName("link2")
    frac = np.linspace(0.0, 1.0, 41)

    def elbow_z(theta3):
        out = []
        for qi in inverse_kinematics(_path(s, frac), theta3, -1, 1):
            plant.SetPositions(ctx, qi)
            out.append(plant.EvalBodyPoseInWorld(ctx, body).translation()[2])
        return np.array(out)

    planned = elbow_z(plan.theta3(frac))
    held = elbow_z(np.zeros_like(frac))
    assert planned.min() > -0.5  # on the normal's side everywhere
    assert held.min() < -0.5  # θ3 = 0 drops the elbow below the plane (measured -0.95 m)
    assert planned.mean() > held.mean() + 0.3


# --------------------------------------------------------------------------- #
# The reference: closed form at θ3(t), rate bound, rest at the ends
# --------------------------------------------------------------------------- #
def test_reference_matches_closed_form_at_planned_theta3_and_respects_the_rate_bound():
    s = _scenario("redundancy.max_orbit_rate_rad_s=0.2", "redundancy.objective=clearance")
    plan = plan_for_scenario(s)
    T = s.duration_s
    fit = joint_reference(s)
    t = np.linspace(0.0, T, 1001)
    q_fit = fit.trajectory.vector_values(t).T
    qd_fit = fit.trajectory.derivative(1).vector_values(t).T
    p, v, _ = quintic_tip_path(t, s.start, s.goal, T)
    sfrac, _, _ = minimum_jerk_profile(t, T)
    q_cf = inverse_kinematics(p, plan.theta3(sfrac), -1, 1)
    diff = np.mod(q_fit - q_cf + math.pi, TWO_PI) - math.pi
    assert np.abs(diff).max() < 1e-9
    # rates: central differences of the closed form (independent of the reduced-Jacobian solve)
    h = 1e-5
    tm = t[1:-1]
    qp = inverse_kinematics(quintic_tip_path(tm + h, s.start, s.goal, T)[0], plan.theta3(minimum_jerk_profile(tm + h, T)[0]), -1, 1)
    qm = inverse_kinematics(quintic_tip_path(tm - h, s.start, s.goal, T)[0], plan.theta3(minimum_jerk_profile(tm - h, T)[0]), -1, 1)
    fd = (np.mod(qp - qm + math.pi, TWO_PI) - math.pi) / (2 * h)
    assert np.abs(qd_fit[1:-1] - fd).max() < 1e-6
    # |θ̇3| within the bound, on a grid finer than the plan's knots; at rest at both ends
    t_dense = np.linspace(0.0, T, 20001)
    rate = np.abs(fit.trajectory.derivative(1).vector_values(t_dense)[2])
    assert rate.max() <= 0.2 * (1 + 1e-6)
    assert np.abs(qd_fit[0]).max() < 1e-12 and np.abs(qd_fit[-1]).max() < 1e-9
    assert abs(plan.max_orbit_rate_rad_s - np.abs(plan.dtheta3_ds(np.linspace(0, 1, 20001))).max() * MAX_SPEED_FACTOR / T) < 1e-3


def test_joint_state_feeds_theta3_rate_forward():
    """ẋ = J θ̇ with θ̇3 = θ3'(s) ṡ: the tip velocity is reproduced by the full Jacobian."""
    from diagrams.arm.kinematics import tip_jacobian

    s = _scenario()
    plan = plan_for_scenario(s)
    t = np.linspace(0.5, 9.5, 7)
    p, v, _ = quintic_tip_path(t, s.start, s.goal, s.duration_s)
    sf, sd, _ = minimum_jerk_profile(t, s.duration_s)
    q, qd = planned_orbit_joint_state(p, v, sf, sd, plan, -1, 1)
    assert np.allclose(qd[:, 2], plan.dtheta3_ds(sf) * sd, atol=1e-15)
    assert np.allclose(np.einsum("kij,kj->ki", tip_jacobian(q), qd), v, atol=1e-12)


# --------------------------------------------------------------------------- #
# Refusals and bad input
# --------------------------------------------------------------------------- #
def test_start_with_empty_feasible_set_is_refused():
    # θ4 at the start is fixed by |p| (≈ -1.36 rad on this branch): a limit excluding it empties the set
    limits = [[-math.pi, math.pi], [-math.pi, math.pi], [-math.pi, math.pi], [-1.0, 0.0]]
    with pytest.raises(ScenarioError) as exc:
        _scenario(*NO_OBSTACLES, "redundancy.objective=joint_centering", f"joint_limits_rad={limits}")
    msg = str(exc.value)
    assert "\n" not in msg and "the start has no feasible orbit angle" in msg and "0.0% of the way" in msg


def test_blocked_path_names_the_first_blocking_point():
    """A sphere around the path itself: every θ3 collides once the tip capsule is within
    the margin, which first happens where |x(s) − c| = r + capsule radius + margin."""
    base = _scenario(*PATH_ONLY)
    c = _path(base, [0.6])[0]
    r = 0.08
    with pytest.raises(ScenarioError) as exc:
        _scenario(f"obstacles=[{{sphere: {{center: {np.round(c, 6).tolist()}, radius: {r}}}}}]")
    msg = str(exc.value)
    assert "\n" not in msg and "no orbit angle θ3(t) gets past" in msg
    frac = float(msg.split("gets past ")[1].split("%")[0]) / 100
    length = np.linalg.norm(np.asarray(base.goal) - np.asarray(base.start))
    expected = 0.6 - (r + 0.05 + 0.05) / length
    assert expected - 0.05 <= frac <= expected + 0.011
    tip = np.array(eval(msg.split("tip ")[1].split("]")[0] + "]"))
    assert np.allclose(tip, _path(base, [frac])[0], atol=1e-5)
    # brute force at the named tip: no θ3 of 720 keeps the margin (to the planner's 3° interpolation)
    grid = np.linspace(-math.pi, math.pi, 720, endpoint=False)
    model = ClearanceModel(_scenario(f"obstacles=[{{sphere: {{center: {np.round(c, 6).tolist()}, radius: {r}}}}}]",
                                     "redundancy.scheme=orbit_angle").obstacles)
    best = model.clearances(inverse_kinematics(np.repeat(tip[None], len(grid), 0), grid, -1, 1)).max()
    assert best < 0.05 + 0.005


@pytest.mark.parametrize("overrides", [[], ["duration_s=5"], ["duration_s=4", "omega_rad_s=4"]])
def test_tracking_allowance_predicts_the_simulated_tip_lag(overrides):
    """The clearance buffer's lag estimate, max |ẍ_d| / ω², against the simulated largest tip error."""
    from diagrams.planning.orbit_planning import tracking_allowance_m

    s = load_scenario("fig4", overrides)[1]
    simulated = simulate(s).summary()["max_tip_error_m"]
    predicted = tracking_allowance_m(s) / 1.5
    assert abs(predicted / simulated - 1) < 0.05  # measured 1.7 %, 3.1 %, 0.4 %


def _values(traj, t):
    return traj.vector_values(list(t)).T, traj.MakeDerivative().vector_values(list(t)).T


def test_the_plan_keeps_the_elbow_above_its_plane_in_drake_and_moves_it_within_the_rate_bound(planned):
    s, plan, fit = planned
    T = s.duration_s
    t = np.linspace(0.0, T, 2001)
    q, qd = _values(fit.trajectory, t)
    plant = make_full_plant()
    ctx = plant.CreateDefaultContext()
    elbow = plant.GetBodyByName("elbow_roll_body")
    z = []
    for qi in q[::20]:
        plant.SetPositions(ctx, qi)
        z.append(elbow.EvalPoseInWorld(ctx).translation()[2])
    assert min(z) > PLANE_Z_M  # the constraint, in Drake's model
    # with θ3 = 0 held the elbow drops below the plane somewhere: the plan is doing something
    _, held = load_scenario("full_move_and_turn")
    qh, _ = _values(full_joint_reference(held).trajectory, t[::20])
    zh = []
    for qi in qh:
        plant.SetPositions(ctx, qi)
        zh.append(elbow.EvalPoseInWorld(ctx).translation()[2])
    assert min(zh) < PLANE_Z_M
    # |θ̇3| within the bound, and at rest at both ends
    assert np.abs(qd[:, 2]).max() <= s.redundancy.max_orbit_rate_rad_s + 1e-9
    assert np.abs(qd[0]).max() < 1e-12 and np.abs(qd[-1]).max() < 1e-12
