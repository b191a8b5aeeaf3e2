"""The full 7-DOF arm under modal control (``arm: full``, issue 11 item 4).

Every number here is checked against something computed independently of the
code under test:

* the poles of the 7-DOF loop: Drake's ``Linearize`` of the plant (closed in
  python-control) and of the whole plant + ModalController diagram (gains held),
  against the assigned poles;
* the reference: Drake's plant (``CalcRelativeTransform``,
  ``CalcJacobianSpatialVelocity``) at the fitted joint reference, against the
  tool-pose path, whose orientation is checked against Drake's own
  ``PiecewiseQuaternionSlerp``;
* the rigid payload: the change in the plant's and the controller's M(q)
  against m J_cᵀ J_c + J_ωᵀ R I_c Rᵀ J_ω written out from the closed-form Jacobian;
* the shipped scenario: Drake's FK of the logged states, and fixed bounds.

Tolerances
----------
Poles: the closed loop is A = [[0, I], [−M⁻¹Kp, −M⁻¹Kr]] with M⁻¹Kp = S diag(ω²) Sᵀ
in exact arithmetic; Drake's B = M⁻¹ carries a relative rounding of about
ε κ(M), and κ(M) of the full arm reaches ~1e4 (the hand's 0.002 kg m² against
the links' 80 kg m²), so ζ ≠ 1 poles (no Jordan blocks) are located to about
ε κ(M) ω ≈ 1e-11; the tests allow 1e-7.
Reference pose: the fit is within 5e-11 rad of the closed form per joint; the
lever arms add up to < 7 m, so the tool position is within 4e-10 m and the
orientation within 4e-10 rad: the issue's 1e-9.
"""

import math

import control
import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, InputPortSelection, OutputPortSelection
from pydrake.systems.primitives import ConstantVectorSource, Linearize

from diagrams.arm.seven_dof import pose_kinematics as fk
from diagrams.cli.main import main
from diagrams.arm.seven_dof.drake_model import make_full_plant, tool_frame
from diagrams.planning.pose_path import pose_path
from diagrams.arm.seven_dof.rigid_payload import payload_parameters, set_rigid_payload
from diagrams.planning.pose_reference import full_joint_reference, pose_rpys
from diagrams.control.modal import ModalPoles, gains_to_vector, joint_gains
from diagrams.config.scenario import ScenarioError
from diagrams.simulation.validation import load_scenario, scenario_from_yaml, validate
from diagrams.simulation.diagram import build_diagram
from diagrams.simulation.run import simulate
from diagrams.systems.gain_updater import GainUpdater
from diagrams.systems.modal_controller import ModalController
from diagrams.control.modal import scenario_poles

N = 7
EQUAL = ModalPoles.equal(2.4, 0.7, n=N)
# distinct imaginary parts, so sorting pairs computed and assigned poles
DISTINCT = ModalPoles((0.9, 1.3, 1.8, 2.4, 3.1, 3.9, 4.7), (0.45, 0.5, 0.6, 0.7, 0.75, 0.8, 0.85))
PAYLOAD = payload_parameters(25.0, [0.6, 0.5, 0.3], 0.12)

POSES = """
arm: full
start: [0.7, 0.9, 0.5]
goal: [-0.6, 1.1, -0.5]
start_rpy: [1.5, 0.0, 3.14]
goal_rpy: [3.0, -0.8, 1.57]
duration_s: 10.0
"""
BASE = POSES + "redundancy: {orbit_angle_rad: 0.3, elbow: -1, shoulder: 1, wrist: 1}\n"


def sorted_poles(p):
    p = np.asarray(p)
    return p[np.lexsort((p.real, p.imag))]


def random_configurations(rng, k):
    """Away from the positioning singularities (|θ4| ≥ 0.3) and the wrist's (|sin θ6| ≥ 0.3)."""
    q = rng.uniform(-np.pi, np.pi, (k, N))
    q[:, 3] = np.sign(q[:, 3]) * rng.uniform(0.3, np.pi - 0.3, k)
    q[:, 5] = np.sign(q[:, 5]) * rng.uniform(0.3, np.pi - 0.3, k)
    return q


_PLANT = []


def plant_at(q, payload=PAYLOAD):
    """One shared 7-DOF plant (parsing the SDF takes 0.1 s), a fresh context per call."""
    if not _PLANT:
        _PLANT.append(make_full_plant())
    plant = _PLANT[0]
    ctx = plant.CreateDefaultContext()
    set_rigid_payload(plant, ctx, payload)
    plant.SetPositions(ctx, q)
    return plant, ctx


def held_gains(q, poles, payload=PAYLOAD):
    """The GainUpdater's gains at q, from its own (separate) controller plant."""
    upd = GainUpdater(make_full_plant(), poles, mode="continuous", model_payload=payload, apply_payload=set_rigid_payload)
    ctx = upd.CreateDefaultContext()
    upd.GetInputPort("measured_state").FixValue(ctx, np.concatenate([q, np.zeros(N)]))
    return upd.GetOutputPort("gains").Eval(ctx)


# --------------------------------------------------------------------------- #
# Poles of the 7-DOF loop
# --------------------------------------------------------------------------- #
@pytest.mark.parametrize("poles", [EQUAL, DISTINCT], ids=["equal", "per-mode"])
def test_linearised_plant_closed_in_python_control_has_the_assigned_poles(rng, poles):
    for q in random_configurations(rng, 4):
        plant, ctx = plant_at(q)
        u = plant.get_actuation_input_port()
        u.FixValue(ctx, np.zeros(N))
        lin = Linearize(plant, ctx, input_port_index=u.get_index(), output_port_index=plant.get_state_output_port().get_index())
        g = held_gains(q, poles).reshape(N, 2 * N)
        loop = control.feedback(control.ss(lin.A(), lin.B(), lin.C(), lin.D()), g, sign=-1)
        p = loop.poles()
        assert len(p) == 2 * N
        np.testing.assert_allclose(sorted_poles(p), sorted_poles(poles.s_plane()), rtol=0, atol=1e-7)


@pytest.mark.parametrize("poles", [EQUAL, DISTINCT], ids=["equal", "per-mode"])
def test_linearised_closed_loop_diagram_has_the_assigned_poles(rng, poles):
    """Plant + ModalController(7) linearised whole by Drake (the controller converts to AutoDiff), gains held."""
    for q in random_configurations(rng, 3):
        builder = DiagramBuilder()
        plant = builder.AddNamedSystem("plant", make_full_plant())
        ctrl = builder.AddSystem(ModalController(N))
        desired = builder.AddSystem(ConstantVectorSource(np.concatenate([q, np.zeros(N)])))
        gains = builder.AddSystem(ConstantVectorSource(held_gains(q, poles)))
        builder.Connect(plant.get_state_output_port(), ctrl.GetInputPort("measured_state"))
        builder.Connect(desired.get_output_port(), ctrl.GetInputPort("desired_state"))
        builder.Connect(gains.get_output_port(), ctrl.GetInputPort("gains"))
        builder.Connect(ctrl.GetOutputPort("torque"), plant.get_actuation_input_port())
        builder.ExportOutput(plant.get_state_output_port(), "state")
        diagram = builder.Build()
        ctx = diagram.CreateDefaultContext()
        pc = plant.GetMyMutableContextFromRoot(ctx)
        set_rigid_payload(plant, pc, PAYLOAD)
        plant.SetPositions(pc, q)
        lin = Linearize(diagram, ctx, InputPortSelection.kNoInput, OutputPortSelection.kUseFirstOutputIfItExists)
        p = control.ss(lin.A(), np.zeros((2 * N, 0)), lin.C(), np.zeros((2 * N, 0))).poles()
        np.testing.assert_allclose(sorted_poles(p), sorted_poles(poles.s_plane()), rtol=0, atol=1e-7)


def test_payload_left_out_of_the_model_slows_the_poles(rng):
    """M_plant ⪰ M_model: no mode comes out faster than assigned (the Payload section, on 7 joints)."""
    q = random_configurations(rng, 1)[0]
    plant, ctx = plant_at(q)
    u = plant.get_actuation_input_port()
    u.FixValue(ctx, np.zeros(N))
    lin = Linearize(plant, ctx, input_port_index=u.get_index(), output_port_index=plant.get_state_output_port().get_index())
    g = held_gains(q, EQUAL, payload=np.zeros(5)).reshape(N, 2 * N)
    p = control.feedback(control.ss(lin.A(), lin.B(), lin.C(), lin.D()), g, sign=-1).poles()
    assert np.all(np.abs(p) <= 2.4 * (1 + 1e-9))
    assert np.abs(p).min() < 0.99 * 2.4


# --------------------------------------------------------------------------- #
# The rigid payload in the plant's and the controller's mass matrix
# --------------------------------------------------------------------------- #
def test_rigid_payload_inertia_is_in_both_mass_matrices(rng):
    """ΔM = m J_cᵀ J_c + J_ωᵀ R I_c Rᵀ J_ω, J from the closed-form 6×7 tool Jacobian, shifted to the centre."""
    m, Ixx, Iyy, Izz, d = PAYLOAD
    upd = GainUpdater(make_full_plant(), EQUAL, mode="continuous", model_payload=PAYLOAD, apply_payload=set_rigid_payload)
    upd_ctx = upd.CreateDefaultContext()
    for q in random_configurations(rng, 5):
        J = fk.tool_jacobian(q)
        pose = fk.forward_kinematics(q)
        R = pose.rotation
        Jw, Jv = J[:3], J[3:]
        r = d * R[:, 2]  # tool origin → payload centre, in the world
        Jc = Jv + np.cross(Jw.T, r).T  # v_c = v + ω × r, column by column
        I_world = R @ np.diag([Ixx, Iyy, Izz]) @ R.T
        expected = m * Jc.T @ Jc + Jw.T @ I_world @ Jw
        plant, ctx = plant_at(q)
        bare, bctx = plant_at(q, payload=np.zeros(5))
        dM_plant = plant.CalcMassMatrix(ctx) - bare.CalcMassMatrix(bctx)
        dM_model = upd.mass_matrix(upd_ctx, q) - bare.CalcMassMatrix(bctx)
        scale = np.abs(expected).max()
        np.testing.assert_allclose(dM_plant, expected, rtol=0, atol=1e-12 * max(scale, 1.0))
        np.testing.assert_allclose(dM_model, expected, rtol=0, atol=1e-12 * max(scale, 1.0))
    # the payload body is at the tool frame: Drake's inertia about the tool origin has the shifted moments
    plant, ctx = plant_at(np.zeros(N))
    I_tool = plant.GetBodyByName("payload").CalcSpatialInertiaInBodyFrame(ctx).CalcRotationalInertia().CopyToFullMatrix3()
    np.testing.assert_allclose(np.diag(I_tool), [Ixx + m * d * d, Iyy + m * d * d, Izz], rtol=1e-14)


# --------------------------------------------------------------------------- #
# The orientation path and the joint reference
# --------------------------------------------------------------------------- #
def test_orientation_path_is_drakes_slerp_with_the_quintic_s():
    from pydrake.trajectories import PiecewiseQuaternionSlerp

    from diagrams.planning.trajectory import minimum_jerk_profile

    a, b = [1.5, 0.0, 3.14], [3.0, -0.8, 1.57]
    slerp = PiecewiseQuaternionSlerp([0.0, 1.0], [RotationMatrix(RollPitchYaw(a)), RotationMatrix(RollPitchYaw(b))])
    t = np.linspace(0.0, 10.0, 41)
    path = pose_path(t, [0, 1, 0], [1, 1, 0], a, b, 10.0)
    s, s_dot, _ = minimum_jerk_profile(t, 10.0)
    for i in range(len(t)):
        R = slerp.orientation(s[i]).rotation()
        assert fk.rotation_error_rad(path.rotation[i], R) < 1e-12
        w = slerp.angular_velocity(min(s[i], 1.0 - 1e-12)) * s_dot[i]
        np.testing.assert_allclose(path.angular_velocity[i], w, rtol=0, atol=1e-12)
    np.testing.assert_allclose(path.rotation[-1], RotationMatrix(RollPitchYaw(b)).matrix(), atol=1e-14)


@pytest.mark.parametrize("scheme", ["orbit_angle", "pseudo_inverse"])
def test_reference_matches_the_pose_path_by_drakes_fk(scheme):
    s = scenario_from_yaml(POSES + f"redundancy: {{scheme: {scheme}, orbit_angle_rad: 0.3, elbow: -1, shoulder: 1, wrist: 1}}\n")
    fit = full_joint_reference(s)
    t = np.linspace(0.0, 10.0, 201)
    a, b = pose_rpys(s)
    path = pose_path(t, s.start, s.goal, a, b, 10.0)
    plant = make_full_plant()
    ctx = plant.CreateDefaultContext()
    tool, world = tool_frame(plant), plant.world_frame()
    pos_err = rot_err = twist_err = 0.0
    for i, ti in enumerate(t):
        q, qd = fit.trajectory.value(ti).ravel(), fit.trajectory.EvalDerivative(ti, 1).ravel()
        plant.SetPositions(ctx, q)
        X = plant.CalcRelativeTransform(ctx, world, tool)
        pos_err = max(pos_err, np.linalg.norm(X.translation() - path.position[i]))
        rot_err = max(rot_err, float(fk.rotation_error_rad(X.rotation().matrix(), path.rotation[i])))
        J = plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, tool, [0, 0, 0], world, world)
        twist_err = max(twist_err, np.abs(J @ qd - np.concatenate([path.angular_velocity[i], path.velocity[i]])).max())
        if scheme == "orbit_angle":
            assert q[2] == pytest.approx(0.3, abs=1e-10)
            # continuity by nearest_solution: the reference is the IK solution nearest itself
            np.testing.assert_allclose(fk.nearest_solution(path.position[i], path.rotation[i], 0.3, q), q, atol=1e-9)
        else:  # J⁺: the rate is the least-norm one, in the row space of J
            null = np.linalg.svd(J)[2][-1]
            assert abs(null @ qd) < 1e-8
    assert pos_err < 1e-9 and rot_err < 1e-9, (pos_err, rot_err)
    assert twist_err < 1e-8


# --------------------------------------------------------------------------- #
# The shipped scenario runs and tracks
# --------------------------------------------------------------------------- #
def test_shipped_full_scenario_runs_and_tracks():
    """full_move_and_turn: tool within 25 mm and 40 mrad of the path at every step; at the goal to 1e-6 at 2 T.

    Measured (Drake 1.51): 16.2 mm, 20.0 mrad, final errors ~1e-11; peak torque 3.9 Nm."""
    name, s = load_scenario("full_move_and_turn")
    assert s.arm == "full" and s.num_joints == N
    r = simulate(s)
    summary = r.summary()
    assert r.q.shape[1] == N and r.tau.shape[1] == N
    assert summary["max_tip_error_m"] < 0.025
    assert summary["max_orientation_error_rad"] < 0.040
    assert summary["final_tip_error_m"] < 1e-6 and summary["final_orientation_error_rad"] < 1e-6
    assert not summary["saturated"]
    assert summary["gain_updates"] == 81  # t = 0, 0.25, ..., 20 s
    # Drake's FK at the final state, against the goal pose
    plant = make_full_plant()
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, r.final_q)
    X = plant.CalcRelativeTransform(ctx, plant.world_frame(), tool_frame(plant))
    goal = RigidTransform(RollPitchYaw(s.goal_rpy), s.goal)
    assert np.linalg.norm(X.translation() - goal.translation()) == pytest.approx(summary["final_tip_error_m"], abs=1e-12)
    angle = float(fk.rotation_error_rad(X.rotation().matrix(), goal.rotation().matrix()))
    assert angle == pytest.approx(summary["final_orientation_error_rad"], abs=1e-12)
    # the summary's maxima are at least those of Drake's FK at the logged samples
    a, b = pose_rpys(s)
    path = pose_path(r.t, s.start, s.goal, a, b, s.duration_s)
    sampled = []
    for i in range(0, len(r.t), 25):
        plant.SetPositions(ctx, r.q[i])
        X = plant.CalcRelativeTransform(ctx, plant.world_frame(), tool_frame(plant))
        sampled.append(float(fk.rotation_error_rad(X.rotation().matrix(), path.rotation[i])))
        assert np.linalg.norm(X.translation() - r.tip_desired[i]) <= summary["max_tip_error_m"] + 1e-12
    assert max(sampled) <= summary["max_orientation_error_rad"] + 1e-12
    assert max(sampled) > 0.5 * summary["max_orientation_error_rad"]  # and the step maxima are not inflated
    # plots for 7 joints: every joint has its named curve
    from diagrams.plots.figures import plot_overview

    fig = plot_overview(r, title=name)
    labels = fig.axes[1].get_legend_handles_labels()[1]
    assert labels[4:] == ["θ5 wrist roll", "θ6 wrist pitch", "θ7 tool roll"] and "tool position" in fig.axes[0].get_title()
    import matplotlib.pyplot as plt

    plt.close(fig)


def test_per_mode_poles_and_the_pseudo_inverse_run_on_the_full_arm():
    s = scenario_from_yaml(
        POSES
        + "redundancy: {scheme: pseudo_inverse, elbow: -1, shoulder: 1, wrist: 1}\n"
        + "modal_poles: [" + ", ".join(f"{{omega_rad_s: {w}, zeta: 1.0}}" for w in (2.0, 2.2, 2.4, 2.6, 2.8, 3.0, 3.2)) + "]\n"
        + "sim_time_s: 12.0\n"
    )
    assert scenario_poles(s) == ModalPoles((2.0, 2.2, 2.4, 2.6, 2.8, 3.0, 3.2), (1.0,) * 7)
    r = simulate(s)
    summary = r.summary()
    assert summary["max_tip_error_m"] < 0.03 and summary["max_orientation_error_rad"] < 0.05
    assert summary["final_tip_error_m"] < 1e-3


def test_retarget_a_full_arm_diagram():
    s = scenario_from_yaml(BASE + "sim_time_s: 10.0\n")
    arm = build_diagram(s)
    other = scenario_from_yaml(BASE.replace("goal: [-0.6, 1.1, -0.5]", "goal: [-0.5, 1.2, -0.4]") + "sim_time_s: 10.0\n")
    arm.retarget(other)
    a = simulate(other, diagram=arm).summary()
    b = simulate(other).summary()
    np.testing.assert_allclose(a["final_joint_angles_rad"], b["final_joint_angles_rad"], rtol=1e-9, atol=1e-12)
    with pytest.raises(ValueError, match="retarget cannot change 'arm'"):
        arm.retarget(load_scenario("fig4")[1])


def test_paper_scenario_is_still_the_4dof_arm():
    _, s = load_scenario("fig4")
    arm = build_diagram(s)
    assert arm.plant.num_positions() == 4 and arm.gain_updater.GetOutputPort("gains").size() == 32
    assert arm.gain_updater.pitch_joints == (1, 3)
    assert "max_orientation_error_rad" not in simulate(s).summary()


# --------------------------------------------------------------------------- #
# Bad full-arm fields: one line, exit 2
# --------------------------------------------------------------------------- #
SIM = ["simulate", "--quiet", "--no-plots", "--scenario", "full_move_and_turn"]
BAD = [
    (["--set", "arm=scara"], "'arm' must be one of positioning, full; got 'scara'"),
    (["--set", "start_rpy=[1, 2]"], "'start_rpy' must be 3 finite angles"),
    (["--set", "goal_rpy=[0, .nan, 0]"], "'goal_rpy' must be 3 finite angles"),
    (["--set", "start_rpy=[0,0,0]", "--set", "goal_rpy=[3.14159265,0,0]"], "within 0.001 rad of a half turn"),
    (["--set", "payload_inertia_kg_m2=[1, 0, 0]"], "is not that of a rigid body"),
    (["--set", "payload_inertia_kg_m2=[1, 1]"], "'payload_inertia_kg_m2': payload inertia must be 3 moments"),
    (["--set", "payload_inertia_kg_m2=[-1, 1, 1]"], "in [0, 50] kg m², got [-1.0, 1.0, 1.0]"),
    (["--set", "payload_mass_kg=0"], "needs a mass > 0 kg"),
    (["--set", "payload_offset_m=5"], "'payload_offset_m': payload offset must be in [-0.5, 1] m"),
    (["--set", "redundancy.wrist=0"], "'redundancy.wrist' must be +1 or -1, got 0"),
    (["--set", "modal_poles=[{omega_rad_s: 1},{omega_rad_s: 1},{omega_rad_s: 1},{omega_rad_s: 1}]"], "'modal_poles' must list 7 poles"),
    (["--set", "goal=[3, 0, 0]"], "the tool path leaves the region"),
    (
        ["--set", "start=[0.0, 0.3, 1.95]", "--set", "start_rpy=[0, 0, 0]", "--set", "redundancy.orbit_angle_rad=2.5"],
        "θ3 = 2.5 rad is feasible at 0.0% of the way",
    ),
    (["--set", "goal_rpy=[1.5, 0.0, 3.14]", "--set", "start_rpy=[0, 0, 0]", "--set", "start=[0, 0.9, 1.2]"], "wrist singularity"),
    (["--set", "joint_limits_rad=[[-1,1],[-1,1],[-1,1],[-1,1],[-1,1],[-1,1],[-1,1]]"], "'joint_limits_rad' is not available with arm: full"),
    (["--set", "obstacles=[{sphere: {center: [0,0,3], radius: 0.1}}]"], "'obstacles' is not available with arm: full"),
    (["--set", "arm=positioning"], "'start_rpy' applies only with arm: full"),
]


@pytest.mark.parametrize("extra, expected", BAD, ids=[" ".join(e)[:50] for e, _ in BAD])
def test_bad_full_arm_fields_are_one_line_exit_2(extra, expected, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    rc = main(SIM + extra + ["--output", str(tmp_path / "out")])
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert rc == 2, err
    assert len(lines) == 1, lines
    assert expected in lines[0], lines[0]
    assert "Traceback" not in err
    assert not (tmp_path / "out").exists()


def test_the_positioning_arm_refuses_full_arm_fields():
    base = "start: [-0.8, 1.0, 0.6]\ngoal: [0.6, 1.2, -0.8]\n"
    for extra, field in [
        ("goal_rpy: [0, 0, 1]\n", "goal_rpy"),
        ("payload_inertia_kg_m2: [1, 1, 1]\n", "payload_inertia_kg_m2"),
        ("payload_offset_m: 0.1\n", "payload_offset_m"),
        ("redundancy: {wrist: -1}\n", "redundancy.wrist"),
    ]:
        with pytest.raises(ScenarioError, match=rf"'{field}' applies only with arm: full"):
            validate(scenario_from_yaml(base + extra))


def test_a_pseudo_inverse_path_through_the_wrist_singularity_is_named():
    """The J⁺ path is checked after integration (validate sees only the θ3 = 0 solution)."""
    from diagrams.planning.pose_reference import _check_resolved_path

    q0 = np.array([0.3, -0.7, 0.4, -1.1, 0.5, 0.9, -0.2])

    def through_zero(s):  # θ6 goes from 0.9 rad through 0 at s = 0.6
        q = np.repeat(q0[:, None], len(s), axis=1)
        q[5] = 0.9 * (1 - s / 0.6)
        return q

    with pytest.raises(ValueError, match=r"meets the wrist singularity \(θ6 = .*at 5\d\.\d% of the way"):
        _check_resolved_path(through_zero, None)
    _check_resolved_path(lambda s: np.repeat(q0[:, None], len(s), axis=1), None)  # a bent wrist passes


def test_both_controllers_agree_on_the_full_arm():
    """The C++-primitives eq. (9) and the Python ModalController(7) give the same run (rounding only)."""
    s = scenario_from_yaml(BASE + "sim_time_s: 3.0\nallow_truncated_run: true\n")
    a = simulate(s, controller="primitives").summary()
    b = simulate(s, controller="leafsystem").summary()
    np.testing.assert_allclose(a["final_joint_angles_rad"], b["final_joint_angles_rad"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(a["max_abs_torque_Nm"], b["max_abs_torque_Nm"], rtol=1e-7)
    with pytest.raises(ValueError, match="reference must be 'trajectory' with arm: full"):
        build_diagram(s, reference="leafsystem")


def test_the_hand_folded_into_the_arm_is_refused_and_named():
    """Start orientation with the tool pointing back along link 2: SceneGraph finds the fingers inside link 2."""
    from diagrams.planning.pose_reference import first_self_collision

    with pytest.raises(ScenarioError, match=r"collide with itself at 0\.0% of the way.*finger_minus_x_collision and link2_collision overlap"):
        scenario_from_yaml(BASE.replace("start_rpy: [1.5, 0.0, 3.14]", "start_rpy: [3.0, 0.2, 0.0]"))
    # independently: a wrist bent by 175° puts the hand into link 2, a straight wrist does not
    q = np.array([[0.3, -0.7, 0.4, -1.1, 0.0, 0.0, 0.0], [0.3, -0.7, 0.4, -1.1, 0.0, np.radians(175), 0.0]])
    hit = first_self_collision(q)
    assert hit is not None and hit[0] == 1 and "link2_collision" in hit[1]


def test_simulate_cli_writes_the_full_arm_summary_and_plots(tmp_path, capsys):
    """`redundant-arm simulate --scenario full_move_and_turn`: summary.json has the orientation errors,
    log.npz has 7 joints, and the printed table names θ1..θ7."""
    import json

    out = tmp_path / "out"
    assert main(["simulate", "--quiet", "--scenario", "full_move_and_turn", "--output", str(out), "--plots", "overview"]) == 0
    printed = capsys.readouterr().out
    assert "θ1..θ7" in printed and "max orientation error (mrad)" in printed
    summary = json.loads((out / "summary.json").read_text())
    assert summary["arm"] == "full" and len(summary["max_abs_torque_Nm"]) == N
    assert 0 < summary["max_orientation_error_rad"] < 0.04 and summary["final_orientation_error_rad"] < 1e-6
    log = np.load(out / "log.npz")
    assert log["q"].shape[1] == N and log["tip"].shape[1] == 3
    # the logged tool positions are Drake's FK of the logged joints
    plant, ctx = plant_at(log["q"][-1])
    X = plant.CalcRelativeTransform(ctx, plant.world_frame(), tool_frame(plant))
    np.testing.assert_allclose(log["tip"][-1], X.translation(), atol=1e-12)
    assert (out / "overview.png").stat().st_size > 10_000
