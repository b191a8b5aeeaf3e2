"""Tests of :mod:`diagrams.arm.seven_dof.drake_model`.

The Drake model of the full 7-DOF arm, loaded from ``redundant_arm_7dof.sdf``.
"""

import math

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import DiagramBuilder

from diagrams.arm.model import make_plant, tip_frame
from diagrams.arm.parameters import EFFORT_LIMIT_NM, JOINT_NAMES
from diagrams.arm.seven_dof import drake_model as dm
from diagrams.arm.seven_dof.drake_model import full_joint_names, full_sdf_path, tool_frame
from diagrams.arm.seven_dof.geometry import FULL_ARM_WRIST, FULL_JOINT_NAMES, TOOL_LENGTH_M


# --------------------------------------------------------------------------- #
# The model
# --------------------------------------------------------------------------- #
def test_sdf_is_package_data_beside_the_4dof_one():
    path = full_sdf_path()
    assert path.name == "redundant_arm_7dof.sdf" and path.is_file()
    assert (path.parent / "redundant_arm.sdf").is_file() and (path.parent / "package.xml").is_file()


def test_structure(full_plant):
    plant = full_plant
    assert plant.num_positions() == plant.num_velocities() == plant.num_actuators() == 7
    revolute = [plant.get_joint(j) for j in plant.GetJointIndices() if plant.get_joint(j).type_name() == "revolute"]
    assert len(revolute) == 7
    assert full_joint_names(plant) == FULL_JOINT_NAMES
    assert FULL_JOINT_NAMES[:4] == JOINT_NAMES
    for i, name in enumerate(FULL_JOINT_NAMES):
        j = plant.GetJointByName(name)
        assert j.position_start() == i
        assert math.isinf(j.position_lower_limits()[0]) and math.isinf(j.position_upper_limits()[0])
    for a in plant.GetJointActuatorIndices():
        assert plant.get_joint_actuator(a).effort_limit() == EFFORT_LIMIT_NM
    np.testing.assert_array_equal(plant.gravity_field().gravity_vector(), [0, 0, 0])


def test_tool_frame_is_tool_length_along_the_last_axis(full_plant, fctx, rng):
    tip, tool = tip_frame(full_plant), tool_frame(full_plant)
    for q in rng.uniform(-np.pi, np.pi, (20, 7)):
        full_plant.SetPositions(fctx, q)
        X_tip_tool = full_plant.CalcRelativeTransform(fctx, tip, tool)
        X_W_tool = full_plant.CalcRelativeTransform(fctx, full_plant.world_frame(), tool)
        # the tool is tool_length along its own z axis from the wrist centre
        p_tip = full_plant.CalcRelativeTransform(fctx, full_plant.world_frame(), tip).translation()
        np.testing.assert_allclose(X_W_tool.translation() - p_tip, TOOL_LENGTH_M * X_W_tool.rotation().matrix()[:, 2], atol=1e-14)
        assert abs(np.linalg.norm(X_tip_tool.translation()) - TOOL_LENGTH_M) < 1e-14
    full_plant.SetPositions(fctx, np.zeros(7))
    np.testing.assert_allclose(tool.CalcPoseInWorld(fctx).translation(), [0, 0, 2 + TOOL_LENGTH_M], atol=1e-15)
    np.testing.assert_allclose(tool.CalcPoseInWorld(fctx).rotation().matrix(), np.eye(3), atol=1e-15)


def test_positioning_part_is_the_4dof_arm(full_plant, fctx, rng):
    """The wrist centre and the links' inertias are those of the paper's 4-DOF model."""
    plant4 = make_plant()
    ctx4 = plant4.CreateDefaultContext()
    for q in rng.uniform(-np.pi, np.pi, (20, 7)):
        full_plant.SetPositions(fctx, q)
        plant4.SetPositions(ctx4, q[:4])
        np.testing.assert_allclose(
            tip_frame(full_plant).CalcPoseInWorld(fctx).GetAsMatrix4(),
            tip_frame(plant4).CalcPoseInWorld(ctx4).GetAsMatrix4(),
            atol=1e-15,
        )
    for name in ("link1", "link2", "shoulder_roll_body", "elbow_roll_body"):
        M7 = full_plant.GetBodyByName(name).CalcSpatialInertiaInBodyFrame(fctx)
        M4 = plant4.GetBodyByName(name).CalcSpatialInertiaInBodyFrame(ctx4)
        np.testing.assert_array_equal(M7.CopyToFullMatrix6(), M4.CopyToFullMatrix6())


def test_wrist_inertias_match_the_documented_model(full_plant, fctx):
    w = FULL_ARM_WRIST
    for name, m in (("wrist_roll_link", w.roll_mass_kg), ("wrist_pitch_link", w.pitch_mass_kg)):
        M = full_plant.GetBodyByName(name).CalcSpatialInertiaInBodyFrame(fctx)
        assert M.get_mass() == m
        np.testing.assert_array_equal(M.get_com(), [0, 0, 0])
        np.testing.assert_allclose(M.CalcRotationalInertia().CopyToFullMatrix3(), w.housing_inertia(m) * np.eye(3), rtol=1e-15)
    M = full_plant.GetBodyByName("hand").CalcSpatialInertiaInBodyFrame(fctx)
    assert M.get_mass() == w.hand_mass_kg
    np.testing.assert_allclose(M.get_com(), [0, 0, w.tool_length_m / 2], rtol=1e-15)
    I = M.CalcRotationalInertia().ShiftToCenterOfMass(M.get_mass(), M.get_com()).CopyToFullMatrix3()
    np.testing.assert_allclose(I, np.diag(w.hand_inertia_about_com()), rtol=1e-12, atol=1e-15)
    # hand-worked numbers: 3 kg cylinder r = 0.04 m, L = 0.2 m; 2 kg sphere r = 0.06 m
    np.testing.assert_allclose(w.hand_inertia_about_com(), (0.0112, 0.0112, 0.0024), rtol=1e-12)
    assert math.isclose(w.housing_inertia(2.0), 0.00288, rel_tol=1e-12)
    # the payload body is welded at the tool frame and massless by default
    payload = full_plant.GetBodyByName("payload")
    assert payload.default_mass() == 0.0
    full_plant.SetPositions(fctx, np.array([0.3, -1, 0.4, 1.2, 0.5, -0.7, 2.0]))
    X = full_plant.CalcRelativeTransform(fctx, tool_frame(full_plant), payload.body_frame())
    np.testing.assert_allclose(X.GetAsMatrix4(), np.eye(4), atol=1e-15)


def test_mass_matrix_is_positive_definite(full_plant, fctx, rng):
    for q in rng.uniform(-np.pi, np.pi, (20, 7)):
        full_plant.SetPositions(fctx, q)
        assert np.linalg.eigvalsh(full_plant.CalcMassMatrix(fctx)).min() > 1e-4


def test_default_configuration_has_no_contact():
    """Collision geometry must not touch at q = 0 or at a bent pose (no spurious contact forces)."""
    from pydrake.systems.framework import DiagramBuilder

    from diagrams.arm.seven_dof.drake_model import add_full_arm_with_scene_graph

    builder = DiagramBuilder()
    plant, sg = add_full_arm_with_scene_graph(builder)
    diagram = builder.Build()
    ctx = diagram.CreateDefaultContext()
    pctx = plant.GetMyMutableContextFromRoot(ctx)
    sgctx = sg.GetMyContextFromRoot(ctx)
    assert sg.model_inspector().num_geometries() > 0
    for q in (np.zeros(7), np.array([0.3, 1.2, -0.4, 1.9, 0.7, 1.5, -0.3]), np.array([0, 0, 0, 0, 0, np.pi / 2, 0])):
        plant.SetPositions(pctx, q)
        query = sg.get_query_output_port().Eval(sgctx)
        assert query.ComputePointPairPenetration() == []
    # a real self-collision is seen: link 2 folded back onto link 1
    plant.SetPositions(pctx, np.array([0, 0, 0, np.pi - 0.05, 0, 0, 0]))
    pairs = sg.get_query_output_port().Eval(sgctx).ComputePointPairPenetration()
    inspector = sg.model_inspector()
    names = {frozenset(plant.GetBodyFromFrameId(inspector.GetFrameId(g)).name() for g in (c.id_A, c.id_B)) for c in pairs}
    assert frozenset({"link1", "link2"}) in names


# --------------------------------------------------------------------------- #
# Builders and the joint-order check
# --------------------------------------------------------------------------- #
@pytest.mark.parametrize("dt", [-1e-3, math.nan, math.inf])
def test_a_bad_time_step_is_refused(dt):
    with pytest.raises(ValueError, match="time_step must be finite and >= 0 s"):
        dm.make_full_plant(time_step=dt)
    with pytest.raises(ValueError, match="time_step must be finite and >= 0 s"):
        dm.add_full_arm_with_scene_graph(DiagramBuilder(), time_step=dt)


def test_builders_keep_time_step_and_gravity():
    p = dm.make_full_plant(time_step=0.002, gravity=True)
    assert p.time_step() == 0.002 and p.num_positions() == 7
    np.testing.assert_allclose(p.gravity_field().gravity_vector(), [0, 0, -9.81])
    assert dm.make_full_plant().time_step() == 0.0
    plant, sg = dm.add_full_arm_with_scene_graph(DiagramBuilder(), time_step=0.001)
    assert plant.is_finalized() and plant.time_step() == 0.001 and plant.num_positions() == 7
    np.testing.assert_array_equal(plant.gravity_field().gravity_vector(), [0, 0, 0])
    assert plant.geometry_source_is_registered() and sg.model_inspector().num_geometries() > 0
    assert full_joint_names(plant) == FULL_JOINT_NAMES
    assert tool_frame(plant).name() == "tool"


def test_the_joint_order_check_refuses_the_4dof_arm_and_a_second_arm():
    from diagrams.arm.model import add_arm

    four = MultibodyPlant(0.0)
    add_arm(four)
    four.Finalize()
    with pytest.raises(RuntimeError, match="expected .* followed by a three-joint wrist"):
        dm._check_full_joint_order(four)
    both = MultibodyPlant(0.0)
    arm = dm.add_full_arm(both)
    from pydrake.multibody.tree import PrismaticJoint, SpatialInertia

    slider = both.AddRigidBody("slider", arm, SpatialInertia.SolidSphereWithMass(1.0, 0.1))
    both.AddJoint(PrismaticJoint("slide", both.world_frame(), slider.body_frame(), [1.0, 0.0, 0.0]))
    both.Finalize()
    with pytest.raises(RuntimeError, match=r"joint slide \(prismatic\) is at position 7, expected a revolute joint at 7"):
        dm._check_full_joint_order(both)
    dm._check_full_joint_order(dm.make_full_plant())  # the full arm alone passes
