"""planned_orbit with the full 7-DOF arm (``arm: full``, issue 11 item 4: every redundancy scheme on the full arm).

The plan is the positioning arm's planner (``diagrams.planning.orbit_planning``) run along the *wrist centre's*
path, which is not straight when the tool turns; the full-pose IK at θ3(s) gives the other six joints and θ̇3 is
fed forward.  The checks are independent of that code: Drake's ``MultibodyPlant`` of the 7-DOF SDF
(``CalcRelativeTransform`` for the tool pose, the body ``elbow_roll_body`` for the elbow, the Jacobian for the
twist), the pose path of eq. (14) and the geodesic, and central differences.

Tolerances: the fit is within 1e-10 rad of the closed form, through lever arms < 7 m: 1e-9 m and rad for the pose;
the twist J θ̇ against the path's: 1e-8 (the fit's rate bound is 1e-9 rad/s or 1e-9 of the largest rate).
"""

import json

import numpy as np
import pytest

from diagrams.arm.seven_dof.drake_model import make_full_plant, tool_frame
from diagrams.arm.seven_dof import pose_kinematics as fk
from diagrams.cli.main import main
from diagrams.planning.seven_dof.pose_path import pose_path
from diagrams.planning.seven_dof.pose_reference import full_joint_reference, pose_rpys
from diagrams.planning.trajectory import minimum_jerk_profile
from diagrams.config.scenario import ScenarioError, load_scenario

PLANE_Z_M = 0.3
PLANNED = [
    "redundancy.scheme=planned_orbit",
    "redundancy.objective=elbow_height",
    f"redundancy.elbow_plane={{point: [0, 0, {PLANE_Z_M}], normal: [0, 0, 1]}}",
]


@pytest.fixture(scope="module")
def planned():
    _, s = load_scenario("full_move_and_turn", PLANNED)
    return s, s.orbit_plan(), full_joint_reference(s)


def _values(traj, t):
    return traj.vector_values(list(t)).T, traj.MakeDerivative().vector_values(list(t)).T


def test_the_reference_puts_the_tool_on_the_pose_path_with_the_planned_orbit_angle(planned, rng):
    s, plan, fit = planned
    T = s.duration_s
    t = np.sort(np.concatenate([rng.uniform(0.0, T, 400), [0.0, T]]))
    q, qd = _values(fit.trajectory, t)
    a, b = pose_rpys(s)
    path = pose_path(t, s.start, s.goal, a, b, T)
    plant = make_full_plant()
    ctx = plant.CreateDefaultContext()
    for i in range(len(t)):
        plant.SetPositions(ctx, q[i])
        X = plant.CalcRelativeTransform(ctx, plant.world_frame(), tool_frame(plant))
        assert np.linalg.norm(X.translation() - path.position[i]) < 1e-9
        assert fk.rotation_error_rad(X.rotation().matrix(), path.rotation[i]) < 1e-9
    frac, frac_dot, _ = minimum_jerk_profile(t, T)
    np.testing.assert_allclose(q[:, 2], plan.theta3(frac), atol=1e-9)  # θ3 is the plan's
    np.testing.assert_allclose(qd[:, 2], plan.dtheta3_ds(frac) * frac_dot, atol=1e-8)  # and fed forward
    # the rates move the tool along the path: J θ̇ = (ω, v) of eq. (14) and the geodesic
    J = fk.tool_jacobian(q)
    twist = np.concatenate([path.angular_velocity, path.velocity], axis=-1)
    np.testing.assert_allclose(np.einsum("kij,kj->ki", J, qd), twist, atol=1e-8)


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


def test_simulate_runs_the_full_arm_planned_orbit(planned, tmp_path, capsys):
    out = tmp_path / "run"
    rc = main(["simulate", "--scenario", "full_move_and_turn", *sum((["--set", x] for x in PLANNED), []),
               "--output", str(out), "--no-plots", "--quiet"])
    assert rc == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["arm"] == "full" and summary["final_tip_error_m"] < 1e-6 and summary["final_orientation_error_rad"] < 1e-6
    # the simulated θ3 stays with the plan's (here θ3 = −π throughout, the elbow at its highest), to the
    # arm's tracking lag in θ3 (0.074 rad measured, with a 16.6 mm tool error)
    planned_theta3 = planned[1].theta3(np.linspace(0.0, 1.0, 2001))
    lo, hi = summary["orbit_angle_range_rad"]
    assert planned_theta3.min() - 0.1 < lo <= hi < planned_theta3.max() + 0.1


@pytest.mark.parametrize(
    "sets, words",
    [
        (["redundancy.scheme=planned_orbit", "redundancy.objective=stiffness"],
         "'redundancy.objective' = stiffness is not available with arm: full and planned_orbit"),
        (["redundancy.scheme=planned_orbit", "redundancy.objective=elbow_height"], "elbow_height needs 'redundancy.elbow_plane'"),
        (["redundancy.scheme=planned_orbit", "redundancy.objective=elbow_height",
          "redundancy.elbow_plane={point: [0, 0, 5], normal: [0, 0, 1]}"], "planned_orbit:"),
    ],
)
def test_bad_full_arm_plans_are_one_line(sets, words, tmp_path, capsys):
    with pytest.raises(ScenarioError, match=None) as info:
        load_scenario("full_move_and_turn", sets)
    assert words in str(info.value) and "\n" not in str(info.value)
    rc = main(["simulate", "--scenario", "full_move_and_turn", *sum((["--set", x] for x in sets), []),
               "--output", str(tmp_path / "o"), "--no-plots", "--quiet"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1 and "Traceback" not in err and not (tmp_path / "o").exists()
