"""The full 7-DOF arm: SDF, pose FK, 6×7 Jacobian and closed-form full-pose IK.

Independent references: Drake's ``RollPitchYaw``, the ``MultibodyPlant`` loaded
from ``redundant_arm_7dof.sdf`` (``CalcRelativeTransform`` world → tool and
``CalcJacobianSpatialVelocity``) and Drake's numerical ``InverseKinematics``.

Tolerances: FK against the plant to 1e-12 (both are exact double-precision
products of seven rotations), the Jacobian to 1e-10 (the issue's bound), IK
poses to 1e-9 m and 1e-9 rad (the issue's bound; the measured worst case over
10⁵ poses is about 1e-15).  The 10⁵-pose IK check uses the numpy FK, itself
held to the plant at 1e-12 by ``test_fk_matches_the_plant``, plus a few
thousand poses straight through the plant; ``test_ik_1e5_poses_through_drake``
(slow, about 10 s) sends every solution of all 10⁵ poses through the plant.
"""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.multibody.tree import JacobianWrtVariable

from diagrams.arm.seven_dof import pose_kinematics as fk
from diagrams.arm.seven_dof.drake_model import tool_frame
from diagrams.arm.kinematics import BRANCHES, IKStatus, OrbitLimitError, UnreachableError
from diagrams.arm.kinematics import branch_of as kin_branch_of
from diagrams.arm.kinematics import forward_kinematics as kin_forward
from diagrams.arm.kinematics import orbit_angle_limits as kin_orbit_angle_limits

POS_TOL_M = 1e-9
ROT_TOL_RAD = 1e-9


def drake_poses(plant, ctx, q):
    """Tool pose of each row of q (..., 7) through the plant: (..., 3) and (..., 3, 3)."""
    q = np.asarray(q)
    flat = q.reshape(-1, q.shape[-1])
    frame = tool_frame(plant)
    p = np.empty((len(flat), 3))
    R = np.empty((len(flat), 3, 3))
    for i, qi in enumerate(flat):
        plant.SetPositions(ctx, qi)
        X = plant.CalcRelativeTransform(ctx, plant.world_frame(), frame)
        p[i] = X.translation()
        R[i] = X.rotation().matrix()
    return p.reshape(q.shape[:-1] + (3,)), R.reshape(q.shape[:-1] + (3, 3))


def random_poses(rng, n):
    """Reachable tool poses: FK of random configurations, with their θ3 as orbit angle."""
    q = rng.uniform(-np.pi, np.pi, (n, 7))
    pose = fk.forward_kinematics(q)
    return q, pose.position, pose.rotation


# --------------------------------------------------------------------------- #
# Conventions of the docstrings, against hand values
# --------------------------------------------------------------------------- #
def _hand_rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _hand_ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def test_branch_of_maps_sin_theta6_zero_to_wrist_plus_one():
    """The docstring: ``wrist`` is the sign of sin θ6, with 0 mapped to +1 (and kin.branch_of: zero maps to +1)."""
    q = np.array([0.3, 0.8, -0.5, 1.2, 0.4, 0.0, -2.5])
    assert fk.branch_of(q) == fk.FullBranch(1, 1, 1)
    q[5] = -0.0
    assert fk.branch_of(q).wrist == 1
    q[5] = -1e-300  # sin θ6 < 0, however small
    assert fk.branch_of(q).wrist == -1
    q[5] = -2.0
    assert fk.branch_of(q).wrist == -1
    q[5] = 2.0
    assert fk.branch_of(q).wrist == 1
    batch = np.tile(q, (4, 1))
    batch[:, 5] = [0.0, -0.5, 0.5, -0.0]
    batch[:, 3] = [0.0, -0.5, 0.5, 1.0]
    b = fk.branch_of(batch)
    np.testing.assert_array_equal(b.wrist, [1, -1, 1, 1])
    np.testing.assert_array_equal(b.elbow, [1, -1, 1, 1])  # θ4 = 0 maps to elbow +1
    assert isinstance(fk.branch_of(q).wrist, int)
    # the positioning arm's labels, zero mapped to +1: θ4 = 0 and P = 0 (θ2 = 0, θ4 = 0: tip on the z axis)
    assert kin_branch_of([0.0, 0.0, 0.0, 0.0]) == (1, 1)
    assert kin_branch_of([0.0, 0.0, 0.0, -0.3]).elbow == -1
    full = fk.branch_of([0.7, 0.0, 0.2, 0.0, 0.0, 0.0, 0.0])
    assert (full.elbow, full.shoulder, full.wrist) == (1, 1, 1)


def test_wrist_centre_steps_back_along_the_z_column_of_R():
    # Rx(90°): its z column is (0, −1, 0), its z row (0, 1, 0)
    R = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
    np.testing.assert_allclose(fk.wrist_centre([0.5, 1.0, 0.4], R, 0.25), [0.5, 1.25, 0.4], atol=1e-15)
    R2 = fk.rpy_to_rotation([0.3, -0.2, 1.0])
    p = np.array([[0.5, 1.0, 0.4], [0.1, -0.2, 0.3]])
    w = fk.wrist_centre(p, np.stack([R, R2]), 0.2)
    np.testing.assert_allclose(w[1], p[1] - 0.2 * np.array([R2[0, 2], R2[1, 2], R2[2, 2]]), atol=1e-15)
    np.testing.assert_allclose(fk.wrist_centre(p[0], R, 0.0), p[0], atol=0)
    with pytest.raises(ValueError, match="tool_length_m"):
        fk.wrist_centre(p[0], R, -0.01)
    # the IK places the positioning tip at that wrist centre
    q = fk.inverse_kinematics([0.5, 1.0, 0.4], R, 0.2, tool_length_m=0.25)
    np.testing.assert_allclose(kin_forward(q[:4]), [0.5, 1.25, 0.4], atol=1e-12)
    qb = fk.inverse_kinematics(np.array([[0.5, 1.0, 0.4]]), R[None], 0.2, tool_length_m=0.25)
    np.testing.assert_allclose(kin_forward(qb[0, :4]), [0.5, 1.25, 0.4], atol=1e-12)


def test_orbit_angle_limits_are_those_of_the_wrist_centre():
    R = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
    p = [0.1, -0.3, 1.0]
    lim = fk.orbit_angle_limits(p, R, tool_length_m=0.2)
    ref = kin_orbit_angle_limits([0.1, -0.1, 1.0])
    assert lim.full_circle == ref.full_circle
    np.testing.assert_allclose(lim.half_width_rad, ref.half_width_rad, atol=0)
    assert fk.orbit_angle_limits(p, R, tool_length_m=0.2).half_width_rad != kin_orbit_angle_limits(p).half_width_rad


def test_wrist_angles_of_a_hand_built_zyz_on_both_branches():
    a, b, c = 0.7, 1.1, -2.0
    R = _hand_rz(a) @ _hand_ry(b) @ _hand_rz(c)
    np.testing.assert_allclose(fk.wrist_angles(R, 1), [a, b, c], atol=1e-14)
    np.testing.assert_allclose(fk.wrist_angles(R, -1), [a - np.pi, -b, c + np.pi], atol=1e-14)
    np.testing.assert_allclose(fk.wrist_angles(np.stack([R, R]), np.array([1, -1])), [[a, b, c], [a - np.pi, -b, c + np.pi]], atol=1e-14)
    # θ6 in (π/2, π) and θ5, θ7 with sin and cos of both signs
    a, b, c = -2.5, 2.8, 0.4
    R = _hand_rz(a) @ _hand_ry(b) @ _hand_rz(c)
    np.testing.assert_allclose(fk.wrist_angles(R), [a, b, c], atol=1e-13)
    # singular: θ5 = 0, θ6 = 0 or π, θ7 the whole roll
    np.testing.assert_allclose(fk.wrist_angles(_hand_rz(0.9)), [0.0, 0.0, 0.9], atol=1e-15)
    np.testing.assert_allclose(fk.wrist_angles(_hand_rz(0.3) @ _hand_ry(np.pi) @ _hand_rz(1.0), -1), [0.0, np.pi, 0.7], atol=1e-12)
    with pytest.raises(ValueError, match="wrist"):
        fk.wrist_angles(np.eye(3), 0)


def test_rotation_check_tolerance_and_the_pose_fk_by_hand():
    R = fk.rpy_to_rotation([0.3, -0.2, 1.0])
    p = [0.5, 1.0, 0.4]
    fk.inverse_kinematics(p, R + 1e-11)  # within the 1e-9 check
    fk.inverse_kinematics(np.array([p]), (R + 1e-11)[None])
    for bad in (R * (1 + 1e-6), R @ np.diag([1.0, 1.0, -1.0])):
        with pytest.raises(ValueError, match="must be a rotation matrix"):
            fk.inverse_kinematics(p, bad)
        with pytest.raises(ValueError, match="must be a rotation matrix"):
            fk.solutions_array(np.array([p, p]), np.stack([R, bad]))
    # FK by hand: R_07 = Rz Ry Rz Ry Rz Ry Rz, p = p_tip + tool · R_07 ẑ
    q = np.array([0.3, 0.8, -0.5, 1.2, 0.4, 0.9, -2.5])
    R07 = np.eye(3)
    for i, qi in enumerate(q):
        R07 = R07 @ (_hand_rz(qi) if i % 2 == 0 else _hand_ry(qi))
    pose = fk.forward_kinematics(q, tool_length_m=0.3)
    np.testing.assert_allclose(pose.rotation, R07, atol=1e-14)
    np.testing.assert_allclose(pose.position, kin_forward(q[:4]) + 0.3 * R07[:, 2], atol=1e-14)
    with pytest.raises(ValueError, match="finite"):
        fk.as_joints([0, 0, 0, 0, 0, np.inf, 0])


# --------------------------------------------------------------------------- #
# Rotation conventions, FK and Jacobian against Drake
# --------------------------------------------------------------------------- #
def test_rpy_matches_drake(rng):
    rpys = np.concatenate(
        [rng.uniform(-np.pi, np.pi, (500, 3)), [[0.3, np.pi / 2, -1.0], [1.0, -np.pi / 2, 2.0], [0, 0, 0]]]
    )
    R = fk.rpy_to_rotation(rpys)
    for rpy, Ri in zip(rpys, R):
        np.testing.assert_allclose(Ri, RollPitchYaw(*rpy).ToRotationMatrix().matrix(), atol=1e-15)


def test_rotation_error_matches_drake_angle_axis(rng):
    for _ in range(100):
        Ra = RotationMatrix(RollPitchYaw(*rng.uniform(-3, 3, 3)))
        Rb = RotationMatrix(RollPitchYaw(*rng.uniform(-3, 3, 3)))
        expected = (Ra.inverse() @ Rb).ToAngleAxis().angle()
        assert abs(fk.rotation_error_rad(Ra.matrix(), Rb.matrix()) - expected) < 1e-12
    small = RotationMatrix(RollPitchYaw(1e-11, 0, 0)).matrix()
    assert abs(fk.rotation_error_rad(np.eye(3), small) - 1e-11) < 1e-20


def test_fk_matches_the_plant(full_plant, fctx, rng):
    q = np.concatenate([rng.uniform(-np.pi, np.pi, (300, 7)), rng.uniform(-20, 20, (20, 7))])
    pose = fk.forward_kinematics(q)
    p, R = drake_poses(full_plant, fctx, q)
    np.testing.assert_allclose(pose.position, p, atol=1e-12)
    np.testing.assert_allclose(pose.rotation, R, atol=1e-12)


def test_jacobian_matches_the_plant(full_plant, fctx, rng):
    frame, world = tool_frame(full_plant), full_plant.world_frame()
    q = rng.uniform(-np.pi, np.pi, (300, 7))
    J = fk.tool_jacobian(q)
    assert J.shape == (300, 6, 7)
    for qi, Ji in zip(q, J):
        full_plant.SetPositions(fctx, qi)
        Jd = full_plant.CalcJacobianSpatialVelocity(fctx, JacobianWrtVariable.kV, frame, np.zeros(3), world, world)
        np.testing.assert_allclose(Ji, Jd, atol=1e-10)


def test_scalar_and_batch_forms_agree(rng):
    q = rng.uniform(-np.pi, np.pi, (5, 7))
    pose = fk.forward_kinematics(q)
    J = fk.tool_jacobian(q)
    for i in range(5):
        np.testing.assert_array_equal(fk.forward_kinematics(q[i]).position, pose.position[i])
        np.testing.assert_array_equal(fk.tool_jacobian(list(q[i])), J[i])
        qi = fk.inverse_kinematics(pose.position[i], pose.rotation[i], q[i, 2], -1, 1, -1)
        qb = fk.inverse_kinematics(pose.position, pose.rotation, q[:, 2], -1, 1, -1)[i]
        np.testing.assert_allclose(qi, qb, atol=1e-15)


# --------------------------------------------------------------------------- #
# Inverse kinematics
# --------------------------------------------------------------------------- #
def test_ik_1e5_poses_every_solution_matches(full_plant, fctx):
    """10⁵ random reachable poses × 8 solutions, by the numpy FK (held to the plant at 1e-12),
    and 2000 poses × 8 solutions straight through Drake's plant."""
    rng = np.random.default_rng(11)
    q, p, R = random_poses(rng, 100_000)
    sols = fk.solutions_array(p, R, q[:, 2])
    assert sols.shape == (100_000, 8, 7) and np.all(np.isfinite(sols))
    assert np.all(sols <= np.pi) and np.all(sols > -np.pi)
    pose = fk.forward_kinematics(sols)
    assert np.abs(pose.position - p[:, None]).max() <= POS_TOL_M
    assert fk.rotation_error_rad(pose.rotation, R[:, None]).max() <= ROT_TOL_RAD
    # the generating configuration is one of the eight
    diff = np.abs(fk.wrap_angle(sols - q[:, None, :]))
    diff = np.minimum(diff, 2 * np.pi - diff).max(axis=-1).min(axis=-1)
    assert np.median(diff) < 1e-12 and diff.max() < 1e-6
    pd, Rd = drake_poses(full_plant, fctx, sols[:2000])
    assert np.abs(pd - p[:2000, None]).max() <= POS_TOL_M
    assert fk.rotation_error_rad(Rd, R[:2000, None]).max() <= ROT_TOL_RAD


@pytest.mark.slow
def test_ik_1e5_poses_through_drake(full_plant, fctx):
    """Every solution of 10⁵ random reachable poses, its pose computed by Drake's plant (about 10 s)."""
    rng = np.random.default_rng(12)
    q, p, R = random_poses(rng, 100_000)
    sols = fk.solutions_array(p, R, q[:, 2])
    pd, Rd = drake_poses(full_plant, fctx, sols)
    assert np.abs(pd - p[:, None]).max() <= POS_TOL_M
    assert fk.rotation_error_rad(Rd, R[:, None]).max() <= ROT_TOL_RAD


def test_eight_distinct_solutions_with_their_labels(rng):
    q, p, R = random_poses(rng, 500)
    sols = fk.solutions_array(p, R, q[:, 2])
    for i in range(8):
        for j in range(i + 1, 8):
            d = np.abs(fk.wrap_angle(sols[:, i] - sols[:, j])).max(axis=-1)
            assert d.min() > 1e-6
    # θ3 is the orbit angle on every branch, and each solution carries its branch's labels
    np.testing.assert_array_equal(sols[..., 2], np.broadcast_to(q[:, 2:3], (500, 8)))
    for i, b in enumerate(fk.FULL_BRANCHES):
        lab = fk.branch_of(sols[:, i])
        assert np.all(lab.elbow == b.elbow) and np.all(lab.shoulder == b.shoulder) and np.all(lab.wrist == b.wrist)
    assert len(set(fk.FULL_BRANCHES)) == 8
    # dict form matches the stacked form
    d = fk.all_solutions(p[0], R[0], q[0, 2])
    assert list(d) == list(fk.FULL_BRANCHES)
    np.testing.assert_allclose(np.stack(list(d.values())), sols[0], atol=1e-14)  # plain-float path


def test_wrist_branches_are_related_by_the_flip(rng):
    """(θ5, θ6, θ7) → (θ5 + π, −θ6, θ7 + π) gives the same rotation: a hand derivation."""
    q, p, R = random_poses(rng, 200)
    sols = fk.solutions_array(p, R, q[:, 2])
    plus, minus = sols[:, 0::2], sols[:, 1::2]
    np.testing.assert_array_equal(plus[..., :4], minus[..., :4])
    flip = plus[..., 4:] + np.array([np.pi, 0, np.pi])
    flip[..., 1] *= -1
    np.testing.assert_allclose(np.abs(fk.wrap_angle(flip - minus[..., 4:])), 0, atol=1e-12)


@pytest.mark.parametrize("theta6", [0.0, np.pi, 1e-14, -1e-14, np.pi - 1e-14])
def test_wrist_singularity_has_a_defined_answer(theta6, full_plant, fctx, rng):
    """θ6 = 0 or π on the generating positioning branch: θ5 = 0, θ6 exactly 0 or π, and θ7
    takes the whole roll (θ5 + θ7, or θ7 − θ5 at π: Rz(a) Ry(π) Rz(c) = Ry(π) Rz(c − a));
    the two wrist branches coincide.  Every solution's pose is exact by Drake's plant."""
    for _ in range(10):
        q = rng.uniform(-np.pi, np.pi, 7)
        q[5] = theta6
        pose = fk.forward_kinematics(q)
        sols = fk.solutions_array(pose.position, pose.rotation, q[2])
        assert np.all(np.isfinite(sols))
        b = kin_branch_of(q[:4])
        k = 2 * BRANCHES.index(b)
        singular = sols[k : k + 2]
        np.testing.assert_allclose(fk.wrap_angle(singular[:, :4] - q[:4]), 0, atol=1e-9)
        np.testing.assert_array_equal(singular[:, 4], 0.0)
        np.testing.assert_array_equal(singular[:, 5], 0.0 if abs(theta6) < 1 else np.pi)
        np.testing.assert_array_equal(singular[0], singular[1])
        roll = q[4] + q[6] if abs(theta6) < 1 else q[6] - q[4]
        assert abs(fk.wrap_angle(singular[0, 6] - roll)) < 1e-9
        pd, Rd = drake_poses(full_plant, fctx, sols)
        assert np.abs(pd - pose.position).max() <= POS_TOL_M
        assert fk.rotation_error_rad(Rd, pose.rotation).max() <= ROT_TOL_RAD


def test_near_singular_wrist_keeps_the_pose(rng):
    for eps in (1e-6, 1e-9, 1e-11, 2e-12):
        q = rng.uniform(-np.pi, np.pi, (200, 7))
        q[:, 5] = eps
        pose = fk.forward_kinematics(q)
        sols = fk.solutions_array(pose.position, pose.rotation, q[:, 2])
        back = fk.forward_kinematics(sols)
        assert np.abs(back.position - pose.position[:, None]).max() <= POS_TOL_M
        assert fk.rotation_error_rad(back.rotation, pose.rotation[:, None]).max() <= ROT_TOL_RAD


def test_orbit_angle_is_wrapped():
    R = fk.rpy_to_rotation([0.2, 0.1, -0.4])
    p = [0.6, 0.9, 0.5]
    for a, wrapped in ((7.0, 7.0 - 2 * np.pi), (np.pi, np.pi), (-np.pi, np.pi), (-7.0, -7.0 + 2 * np.pi), (0.3, 0.3)):
        q = fk.inverse_kinematics(p, R, a)
        assert abs(q[2] - wrapped) < 1e-15 and -np.pi < q[2] <= np.pi
        pose = fk.forward_kinematics(q)
        assert np.abs(pose.position - p).max() < POS_TOL_M
    assert fk.inverse_kinematics(p, R, 0.3)[2] == 0.3  # exact inside (−π, π]


def test_wrap_angle_range_and_congruence(rng):
    up = np.nextafter(np.pi, 10)
    a = np.concatenate(
        [[np.pi, -np.pi, up, -up, up + 4e-16, 3 * np.pi, -3 * np.pi, 1e6, -1e6, 0.0], rng.uniform(-50, 50, 1000)]
    )
    w = fk.wrap_angle(a)
    assert np.all(w > -np.pi) and np.all(w <= np.pi)
    k = (a - w) / (2 * np.pi)  # an integer number of turns
    np.testing.assert_allclose(k, np.round(k), atol=1e-9)
    inside = rng.uniform(-np.pi, np.pi, 100)
    np.testing.assert_array_equal(fk.wrap_angle(inside), inside)
    assert fk.wrap_angle(-np.pi) == np.pi


def test_agrees_with_drake_inverse_kinematics(full_plant, rng):
    """Drake's numerical IK (position + orientation constraints, θ3 fixed, SNOPT with 1e-12
    tolerances), started 0.05 rad from one of our eight solutions, converges to that solution
    wherever it converges.

    Tolerance 1e-4 rad: Drake's orientation constraint with θ_bound = 0 is
    (tr(R_targetᵀ R) − 1)/2 ≥ 1, whose gradient vanishes at the solution, so the
    solver meets it only to about the square root of its feasibility tolerance
    (measured: 2e-6 to 2e-5 rad in joint space).  Our solution's pose, by the plant,
    is never further from the target than Drake's own answer.
    """
    from pydrake.multibody.inverse_kinematics import InverseKinematics
    from pydrake.solvers import SnoptSolver, Solve, SolverOptions

    frame, world = tool_frame(full_plant), full_plant.world_frame()
    options = SolverOptions()
    for name in ("Major feasibility tolerance", "Major optimality tolerance"):
        options.SetOption(SnoptSolver().solver_id(), name, 1e-12)
    q, p, R = random_poses(rng, 24)
    converged = 0
    for i in range(len(q)):
        sols = fk.solutions_array(p[i], R[i], q[i, 2])
        k = i % 8
        ik = InverseKinematics(full_plant)
        ik.AddPositionConstraint(frame, np.zeros(3), world, p[i], p[i])
        ik.AddOrientationConstraint(world, RotationMatrix(R[i]), frame, RotationMatrix(), 0.0)
        prog = ik.get_mutable_prog()
        prog.AddBoundingBoxConstraint(q[i, 2], q[i, 2], ik.q()[2])
        prog.SetInitialGuess(ik.q(), sols[k] + rng.uniform(-0.05, 0.05, 7))
        result = Solve(prog, solver_options=options)
        if not result.is_success():
            continue
        converged += 1
        qd = result.GetSolution(ik.q())
        dist = np.abs(fk.wrap_angle(qd - sols)).max(axis=-1)
        assert int(np.argmin(dist)) == k
        assert dist[k] < 1e-4
        (pd, pk), (Rd, Rk) = drake_poses(full_plant, full_plant.CreateDefaultContext(), np.stack([qd, sols[k]]))
        assert np.linalg.norm(pk - p[i]) <= max(np.linalg.norm(pd - p[i]), POS_TOL_M)
        assert fk.rotation_error_rad(Rk, R[i]) <= max(fk.rotation_error_rad(Rd, R[i]), ROT_TOL_RAD)
    assert converged >= 18


def test_nearest_solution_follows_a_path():
    """A smooth joint path's poses, followed pose by pose, give back that path (no branch jumps)."""
    t = np.linspace(0, 1, 400)[:, None]
    q0 = np.array([0.3, 0.8, -0.5, 1.2, 0.4, 0.9, -2.5])
    q1 = np.array([2.9, -0.4, 0.7, -1.6, -2.8, 2.2, 3.5])  # crosses ±π in θ1, θ5, θ7
    path = q0 + (q1 - q0) * (3 * t**2 - 2 * t**3)
    pose = fk.forward_kinematics(path)
    q = path[0].copy()
    out = []
    for i in range(len(t)):
        q = fk.nearest_solution(pose.position[i], pose.rotation[i], path[i, 2], q)
        out.append(q)
    out = np.array(out)
    np.testing.assert_allclose(out, path, atol=1e-9)
    # batch form: each pose against the previous path point
    qb = fk.nearest_solution(pose.position[1:], pose.rotation[1:], path[1:, 2], path[:-1])
    np.testing.assert_allclose(qb, path[1:], atol=1e-9)


def test_unreachable_and_infeasible_targets_raise_one_line():
    R = np.eye(3)
    with pytest.raises(UnreachableError, match=r"wrist centre \[3.0, 0.0, -0.2\] is at distance 3.0066") as e:
        fk.inverse_kinematics([3.0, 0.0, 0.0], R)
    assert "\n" not in str(e.value)
    # wrist centre (0.1, 0, 1.0) lies inside the spheres: θ3 = π/2 is infeasible there
    with pytest.raises(OrbitLimitError, match=r"orbit angle 1.57079633 rad is infeasible at wrist centre") as e:
        fk.inverse_kinematics([0.1, 0.0, 1.2], R, np.pi / 2)
    assert "feasible orbit angles are" in str(e.value)
    with pytest.raises(UnreachableError, match=r"point 1 of a batch of shape \(2,\)"):
        fk.solutions_array([[0.5, 0.5, 0.5], [3.0, 0.0, 0.0]], np.eye(3))
    with pytest.raises(ValueError, match="must be a rotation matrix"):
        fk.inverse_kinematics([0.5, 0.5, 0.5], np.diag([1.0, 1.0, 1.1]))
    with pytest.raises(ValueError, match="must be a rotation matrix"):
        fk.inverse_kinematics([0.5, 0.5, 0.5], np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(ValueError, match="must be finite"):
        fk.inverse_kinematics([0.5, np.nan, 0.5], R)
    with pytest.raises(ValueError, match="wrist must be"):
        fk.inverse_kinematics([0.5, 0.5, 0.5], R, wrist=0)
    with pytest.raises(ValueError, match="shape"):
        fk.forward_kinematics(np.zeros(4))
    with pytest.raises(ValueError, match="tool_length_m"):
        fk.forward_kinematics(np.zeros(7), tool_length_m=-0.1)


def test_mask_mode_marks_points_and_never_returns_nan_for_good_ones():
    p = np.array([[0.5, 0.5, 0.5], [3.0, 0.0, 0.0], [0.1, 0.0, 1.2], [np.inf, 0, 0]])
    theta3 = np.array([0.0, 0.0, np.pi / 2, 0.0])
    res = fk.solutions_array(p, np.eye(3), theta3, errors="mask")
    assert res.status.tolist() == [IKStatus.OK, IKStatus.UNREACHABLE, IKStatus.ORBIT_LIMIT, IKStatus.NON_FINITE]
    assert np.all(np.isfinite(res.q[0])) and np.all(np.isnan(res.q[1:]))
    one = fk.inverse_kinematics(p, np.eye(3), theta3, errors="mask")
    np.testing.assert_array_equal(one.status, res.status)
    np.testing.assert_array_equal(one.q[0], res.q[0, 0])


def test_other_tool_lengths_and_links(rng):
    q = rng.uniform(-np.pi, np.pi, (1000, 7))
    for lt, L1, L2 in ((0.0, 1.0, 1.0), (0.35, 0.7, 1.3)):
        pose = fk.forward_kinematics(q, tool_length_m=lt, L1=L1, L2=L2)
        sols = fk.solutions_array(pose.position, pose.rotation, q[:, 2], tool_length_m=lt, L1=L1, L2=L2)
        back = fk.forward_kinematics(sols, tool_length_m=lt, L1=L1, L2=L2)
        assert np.abs(back.position - pose.position[:, None]).max() <= POS_TOL_M
        assert fk.rotation_error_rad(back.rotation, pose.rotation[:, None]).max() <= ROT_TOL_RAD


special_angles = st.one_of(
    st.floats(-math.pi, math.pi, allow_nan=False),
    st.sampled_from([0.0, math.pi, -math.pi, math.pi / 2, -math.pi / 2, 1e-13, -1e-13, math.pi - 1e-13]),
)


@given(st.tuples(*[special_angles] * 7).map(np.array))
def test_every_solution_is_exact_including_special_configurations(q):
    """Any configuration, singular ones included (extended or folded arm, wrist centre on the
    z axis, θ6 = 0 or π): all eight solutions are finite, wrapped and reproduce the pose
    (measured worst case over 2·10⁵ such configurations: 2e-13 m, 9e-13 rad).

    Known limitation of the positioning tree (``diagrams.arm.kinematics``), not of the wrist: a
    configuration whose θ3 lies exactly on the boundary of the feasible orbit set next to
    full extension (e.g. θ1 = θ2 = 0, θ3 = −π/2, small θ4) can be reported infeasible at its
    own wrist centre, because the boundary is ill-conditioned there.  Such a point must be
    reported as ORBIT_LIMIT (never a wrong answer) and lie within 1e-3 rad of the boundary.
    """
    pose = fk.forward_kinematics(q)
    res = fk.solutions_array(pose.position, pose.rotation, q[2], errors="mask")
    if res.status != IKStatus.OK:
        assert res.status == IKStatus.ORBIT_LIMIT
        lim = fk.orbit_angle_limits(pose.position, pose.rotation)
        d = abs((q[2] + 0.5 * np.pi) % np.pi - 0.5 * np.pi)
        assert not lim.full_circle and abs(d - lim.half_width_rad) < 1e-3
        return
    sols = res.q
    assert np.all(np.isfinite(sols)) and np.all(sols <= np.pi) and np.all(sols > -np.pi)
    back = fk.forward_kinematics(sols)
    assert np.abs(back.position - pose.position).max() <= POS_TOL_M
    assert fk.rotation_error_rad(back.rotation, pose.rotation).max() <= ROT_TOL_RAD
