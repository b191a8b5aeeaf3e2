"""Tests of :mod:`diagrams.arm.model`.

The Drake model of the arm: a ``MultibodyPlant`` loaded from the shipped SDF.
"""

import math

import numpy as np
import pytest
from pydrake.multibody.tree import JacobianWrtVariable

from diagrams.arm.dynamics import mass_matrix
from diagrams.arm.kinematics import forward_kinematics, tip_jacobian
from diagrams.arm.model import make_plant, payload_mass, sdf_path, set_payload_mass, tip_frame
from diagrams.arm.parameters import EFFORT_LIMIT_NM, JOINT_NAMES, NASA_ARM


# --------------------------------------------------------------------------- #
# The Drake plant from the SDF against the closed form (and hand calculations).
#
# FK is compared with the plant's tip-frame pose to 1e-12 m and the Jacobian with
# ``CalcJacobianTranslationalVelocity`` to 1e-12: both are exact computations in
# double precision, so any larger difference would be a modelling error.
# --------------------------------------------------------------------------- #
@pytest.fixture
def ctx(plant):
    return plant.CreateDefaultContext()


def test_sdf_is_package_data():
    path = sdf_path()
    assert path.name == "redundant_arm.sdf" and path.is_file()
    assert (path.parent / "package.xml").is_file()


def test_structure(plant):
    assert plant.num_positions() == 4 and plant.num_velocities() == 4 and plant.num_actuators() == 4
    assert plant.time_step() == 0.0
    np.testing.assert_array_equal(plant.gravity_field().gravity_vector(), [0, 0, 0])
    for i, name in enumerate(JOINT_NAMES):
        j = plant.GetJointByName(name)
        assert j.position_start() == i
        assert math.isinf(j.position_lower_limits()[0]) and math.isinf(j.position_upper_limits()[0])
    for a in plant.GetJointActuatorIndices():
        assert plant.get_joint_actuator(a).effort_limit() == EFFORT_LIMIT_NM


def test_link_inertias_match_the_rod_model(plant, ctx):
    for k, name in ((1, "link1"), (2, "link2")):
        body = plant.GetBodyByName(name)
        M = body.CalcSpatialInertiaInBodyFrame(ctx)
        assert M.get_mass() == 30.0
        np.testing.assert_allclose(M.get_com(), [0, 0, 0.5])
        I = M.CalcRotationalInertia().ShiftToCenterOfMass(30.0, M.get_com()).CopyToFullMatrix3()
        np.testing.assert_allclose(I, np.diag([2.5, 2.5, 0.0375]), atol=1e-12)
        assert math.isclose(NASA_ARM.transverse_inertia(k), I[0, 0], rel_tol=1e-15)
        assert math.isclose(NASA_ARM.axial_inertia(k), I[2, 2], rel_tol=1e-15)


def test_fk_matches_the_plant_tip_frame(plant, ctx, rng):
    for q in rng.uniform(-np.pi, np.pi, (200, 4)):
        plant.SetPositions(ctx, q)
        p_drake = tip_frame(plant).CalcPoseInWorld(ctx).translation()
        np.testing.assert_allclose(forward_kinematics(q), p_drake, atol=1e-12)


def test_jacobian_matches_the_plant(plant, ctx, rng):
    frame = tip_frame(plant)
    for q in rng.uniform(-np.pi, np.pi, (200, 4)):
        plant.SetPositions(ctx, q)
        J = plant.CalcJacobianTranslationalVelocity(
            ctx, JacobianWrtVariable.kV, frame, np.zeros(3), plant.world_frame(), plant.world_frame()
        )
        np.testing.assert_allclose(tip_jacobian(q), J, atol=1e-12)


def test_mass_matrix_by_hand_at_zero(plant, ctx):
    """Arm straight up: M worked out by hand from the rod model.

    M11 = 2 × 0.0375 (axial); M22 = (2.5 + 30·0.5²) + (2.5 + 30·1.5²) = 80;
    M33 = 0.0375; M44 = 2.5 + 30·0.5² = 10; M13 = 0.0375 (coincident roll axes);
    M24 = 2.5 + 30·(1.5·0.5) = 25 (coincident-direction pitch axes).
    """
    expected = np.array([[0.075, 0, 0.0375, 0], [0, 80, 0, 25], [0.0375, 0, 0.0375, 0], [0, 25, 0, 10]])
    plant.SetPositions(ctx, np.zeros(4))
    np.testing.assert_allclose(plant.CalcMassMatrix(ctx), expected, atol=1e-12)


def test_mass_matrix_by_hand_bent(plant, ctx):
    """θ4 = 90°: link 2 horizontal along +x, its COM at (0.5, 0, 1).

    M11 = 0.0375 + (2.5 + 30·0.5²) = 10.0375;  M22 = 10 + (2.5 + 30·(0.5² + 1²)) = 50;
    M33 = M44 = 2.5 + 30·0.5² = 10;  M13 = 10 (parallel roll axes, lever 0.5 m);
    M24 = 2.5 + 30·(1, 0, −0.5)·(0, 0, −0.5) = 10; all other couplings vanish.
    """
    expected = np.array([[10.0375, 0, 10, 0], [0, 50, 0, 10], [10, 0, 10, 0], [0, 10, 0, 10]])
    plant.SetPositions(ctx, [0, 0, 0, np.pi / 2])
    np.testing.assert_allclose(plant.CalcMassMatrix(ctx), expected, atol=1e-12)


def test_mass_matrix_closed_form_matches_plant_with_payload(plant, ctx, rng):
    for m in (0.0, 37.0, 100.0):
        set_payload_mass(plant, ctx, m)
        assert payload_mass(plant, ctx) == m
        for q in rng.uniform(-np.pi, np.pi, (50, 4)):
            plant.SetPositions(ctx, q)
            M = plant.CalcMassMatrix(ctx)
            np.testing.assert_allclose(M, M.T, atol=0)
            assert np.linalg.eigvalsh(M).min() > 0
            np.testing.assert_allclose(mass_matrix(q, m), M, atol=1e-11)


def test_payload_adds_a_point_mass_at_the_tip(plant, ctx):
    plant.SetPositions(ctx, np.zeros(4))
    M0 = plant.CalcMassMatrix(ctx)
    set_payload_mass(plant, ctx, 100.0)
    M1 = plant.CalcMassMatrix(ctx)
    J = tip_jacobian(np.zeros(4))
    np.testing.assert_allclose(M1 - M0, 100.0 * J.T @ J, atol=1e-10)
    # the default context is unaffected: the mass is per context
    assert payload_mass(plant, plant.CreateDefaultContext()) == 0.0


@pytest.mark.parametrize("m", [-1.0, 100.5, math.nan])
def test_payload_mass_out_of_range(plant, ctx, m):
    with pytest.raises(ValueError, match=r"payload mass must be in \[0, 100\] kg"):
        set_payload_mass(plant, ctx, m)


def test_no_gravity_no_torque_no_motion(plant):
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, [0.3, 1.0, -0.4, 0.8])
    plant.get_actuation_input_port().FixValue(ctx, np.zeros(4))
    np.testing.assert_array_equal(plant.EvalTimeDerivatives(ctx).CopyToVector(), np.zeros(8))


def test_the_plant_saturates_actuation_at_the_effort_limit(plant):
    """Drake (1.51) clamps a continuous plant's actuation to the joints' effort
    limits, so the SDF's 200 Nm limits are enforced by the plant itself."""
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, [0.1, 1.0, 0.2, -0.9])
    M = plant.CalcMassMatrix(ctx)
    for tau in ([150.0, -20.0, 0.0, 5.0], [250.0, -300.0, 199.0, -201.0]):
        plant.get_actuation_input_port().FixValue(ctx, np.array(tau))
        applied = M @ plant.EvalTimeDerivatives(ctx).CopyToVector()[4:]  # v = 0: no Coriolis term
        np.testing.assert_allclose(applied, np.clip(tau, -EFFORT_LIMIT_NM, EFFORT_LIMIT_NM), atol=1e-10)


def test_gravity_can_be_switched_on():
    p = make_plant(gravity=True)
    np.testing.assert_allclose(p.gravity_field().gravity_vector(), [0, 0, -9.81])


LIMITS = [[-1.0, 1.0], [-2.0, 0.5], [-2.5, 2.9], [-3.0, 3.0]]


# --------------------------------------------------------------------------- #
# The plant carries the limits
# --------------------------------------------------------------------------- #
def test_the_plant_reports_the_limits():
    from diagrams.arm.model import make_plant

    plant = make_plant(joint_limits_rad=LIMITS)
    np.testing.assert_array_equal(plant.GetPositionLowerLimits(), [lo for lo, _ in LIMITS])
    np.testing.assert_array_equal(plant.GetPositionUpperLimits(), [hi for _, hi in LIMITS])
    free = make_plant()
    assert np.all(np.isinf(free.GetPositionLowerLimits())) and np.all(np.isinf(free.GetPositionUpperLimits()))
    with pytest.raises(ValueError, match="joint_limits_rad: elbow_pitch limits need lo <= hi"):
        make_plant(joint_limits_rad=LIMITS[:3] + [[1.0, 0.0]])


# --------------------------------------------------------------------------- #
# Builders: time step, SceneGraph wiring, the hook before Finalize
# --------------------------------------------------------------------------- #
@pytest.mark.parametrize("dt", [-0.001, math.nan, math.inf])
def test_a_bad_time_step_is_refused(dt):
    from pydrake.systems.framework import DiagramBuilder

    from diagrams.arm.model import add_arm_with_scene_graph

    with pytest.raises(ValueError, match="time_step must be finite and >= 0 s"):
        make_plant(time_step=dt)
    with pytest.raises(ValueError, match="time_step must be finite and >= 0 s"):
        add_arm_with_scene_graph(DiagramBuilder(), time_step=dt)


def test_make_plant_keeps_its_time_step():
    assert make_plant(time_step=0.002).time_step() == 0.002


@pytest.mark.parametrize("connect", [True, False])
def test_add_arm_with_scene_graph_wires_or_not_and_calls_the_hook(connect):
    from pydrake.systems.framework import DiagramBuilder

    from diagrams.arm.model import add_arm_with_scene_graph

    builder = DiagramBuilder()
    seen = []

    def hook(p):
        seen.append((p.is_finalized(), p.num_joints()))

    plant, sg = add_arm_with_scene_graph(builder, time_step=0.001, gravity=True, joint_limits_rad=LIMITS, before_finalize=hook, connect_geometry=connect)
    assert len(seen) == 1 and seen[0][0] is False and seen[0][1] >= 4
    assert plant.is_finalized() and plant.time_step() == 0.001
    np.testing.assert_allclose(plant.gravity_field().gravity_vector(), [0, 0, -9.81])
    np.testing.assert_array_equal(plant.GetPositionLowerLimits(), [lo for lo, _ in LIMITS])
    assert plant.get_name() == "plant" and sg.get_name() == "scene_graph"
    assert plant.geometry_source_is_registered()
    assert sg.model_inspector().num_geometries() > 0  # the SDF's visuals, registered either way
    diagram = builder.Build()
    wires = {(a.get_name(), b.get_name()) for (a, _), (b, _) in diagram.connection_map().items()}
    # the poses to the SceneGraph and its query object back to the plant, or neither
    assert wires == ({("scene_graph", "plant"), ("plant", "scene_graph")} if connect else set())


def test_tip_frame_is_the_wrist_centre(plant, ctx):
    plant.SetPositions(ctx, np.zeros(4))
    X = plant.CalcRelativeTransform(ctx, plant.world_frame(), tip_frame(plant))
    np.testing.assert_allclose(X.translation(), [0.0, 0.0, 2.0], atol=1e-12)
    assert tip_frame(plant).name() == "tip"


def test_sdf_path_refuses_a_missing_model():
    with pytest.raises(FileNotFoundError, match="nosuch.sdf is missing from diagrams.sdf"):
        sdf_path("nosuch.sdf")
    with pytest.raises(FileNotFoundError, match="missing from diagrams.sdf"):
        sdf_path("")  # the package folder itself is no model
    assert sdf_path("redundant_arm_7dof.sdf").is_file()
