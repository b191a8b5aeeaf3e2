"""Tests of :mod:`diagrams.planning.joint_paths`.

Joint-space paths for a tip path: θ3 held fixed (closed form) or resolved rate (eq. 15).
"""

import math

import numpy as np
import pytest

from diagrams.arm.kinematics import forward_kinematics, inverse_kinematics, tip_jacobian
from diagrams.planning.joint_paths import SingularConfigurationError, branch_start_configuration, solve3, tip_jacobian_columns, orbit_angle_joint_path, orbit_angle_rates, orbit_angle_reference_point, pseudo_inverse, pseudo_inverse_rates, unwrap_to
from helpers import fk_rot  # noqa: E402  (the tip direction by hand)


START, GOAL = np.array([0.74, -0.33, -0.12]), np.array([-1.17, 1.3, 0.63])


THETA3, ELBOW, SHOULDER = 0.94, -1, -1




def wrapped(a):
    return (np.asarray(a) + math.pi) % (2 * math.pi) - math.pi


def test_joint_path_is_continuous_closed_form_and_starts_at_q_start():
    pts = START + np.linspace(0, 1, 400)[:, None] * (GOAL - START)
    q_closed = inverse_kinematics(pts, THETA3, ELBOW, SHOULDER)
    q_start = q_closed[0] + 2 * math.pi * np.array([1.0, -1.0, 0.0, 2.0])
    q = orbit_angle_joint_path(pts, THETA3, ELBOW, SHOULDER, q_start=q_start)
    np.testing.assert_allclose(q[0], q_start, atol=1e-12)
    assert np.abs(np.diff(q, axis=0)).max() < 0.1
    np.testing.assert_allclose(wrapped(q - q_closed), 0.0, atol=1e-12)
    assert np.ptp(q[:, 0]) > math.pi  # θ1 turns by more than π, without wrapping back
    q0 = orbit_angle_joint_path(pts, THETA3, ELBOW, SHOULDER)
    np.testing.assert_allclose(q0[0], q_closed[0], atol=1e-15)


def test_orbit_angle_rates_solve_the_rotation_model(rng):
    h = 1e-6
    for _ in range(20):
        q = rng.uniform(-math.pi, math.pi, 4)
        if abs(math.sin(q[3])) < 0.2 or abs(math.sin(q[1])) < 0.2:
            continue
        v = rng.normal(size=3)
        J = np.stack([(fk_rot(q + h * e) - fk_rot(q - h * e)) / (2 * h) for e in np.eye(4)], -1)
        Jr = J[:, [0, 1, 3]]
        if np.linalg.svd(Jr, compute_uv=False)[-1] < 0.05:
            continue
        for qq, vv in ((q, v), (q[None], v[None])):
            w = orbit_angle_rates(qq, vv).reshape(4)
            assert w[2] == 0.0
            np.testing.assert_allclose(J @ w, v, atol=1e-7)


def test_rates_against_numpy(rng):
    for q in rng.uniform(-np.pi, np.pi, (50, 4)):
        J = tip_jacobian(q)
        if np.linalg.svd(J, compute_uv=False)[-1] < 0.05 or np.linalg.svd(J[:, [0, 1, 3]], compute_uv=False)[-1] < 0.05:
            continue  # well-conditioned draws only: the reference below is itself a numerical solve
        v = rng.normal(size=3)
        np.testing.assert_allclose(pseudo_inverse_rates(q, v), np.linalg.pinv(J) @ v, atol=1e-10)
        np.testing.assert_allclose(pseudo_inverse(J) @ v, np.linalg.pinv(J) @ v, atol=1e-10)
        w = np.linalg.solve(J[:, [0, 1, 3]], v)
        np.testing.assert_allclose(orbit_angle_rates(q, v), [w[0], w[1], 0, w[2]], atol=1e-10)
        # batch path agrees with the scalar path
        np.testing.assert_allclose(orbit_angle_rates(q[None], v[None])[0], orbit_angle_rates(q, v), atol=1e-10)


def test_rates_raise_at_singularities():
    q_extended = np.array([0.3, 0.7, 0.2, 0.0])
    with pytest.raises(SingularConfigurationError, match="singular"):
        pseudo_inverse_rates(q_extended, [0.1, 0, 0])
    with pytest.raises(SingularConfigurationError, match="singular"):
        orbit_angle_rates(q_extended, [0.1, 0, 0])


def test_reference_point_equals_the_composed_functions(rng):
    for _ in range(50):
        q0 = rng.uniform(-np.pi, np.pi, 4)
        q0[2] = 0.0
        p = forward_kinematics(q0)
        v = rng.normal(size=3)
        near = q0 + rng.uniform(-1, 1, 4) + 2 * np.pi * rng.integers(-2, 3, 4)
        for elbow, shoulder in ((1, 1), (-1, 1), (1, -1), (-1, -1)):
            q = unwrap_to(inverse_kinematics(p, 0.0, elbow, shoulder), near)
            try:
                expected = np.concatenate([q, orbit_angle_rates(q, v)])
            except SingularConfigurationError:
                continue
            got = orbit_angle_reference_point(p, v, 0.0, elbow, shoulder, near)
            np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-9)


# --------------------------------------------------------------------------- #
# The small pieces, against numpy and hand values
# --------------------------------------------------------------------------- #
def test_unwrap_to_shifts_each_angle_by_whole_turns_to_the_nearest():
    q = np.array([0.5, -3.0, 3.0, 0.0])
    near = np.array([0.5 + 4 * math.pi + 0.1, 3.0, -3.0, -2 * math.pi - 3.0])
    out = unwrap_to(q, near)
    np.testing.assert_allclose(out, [0.5 + 4 * math.pi, -3.0 + 2 * math.pi, 3.0 - 2 * math.pi, -2 * math.pi], atol=1e-12)
    assert np.all(np.abs(out - near) <= math.pi)
    # broadcasting: one reference for a batch
    np.testing.assert_allclose(unwrap_to([[7.0], [-7.0]], 0.0), [[7.0 - 2 * math.pi], [-7.0 + 2 * math.pi]], atol=1e-12)


def test_tip_jacobian_columns_are_the_batch_jacobian(rng):
    for q in rng.uniform(-math.pi, math.pi, (30, 4)):
        cols = np.array(tip_jacobian_columns(list(q))).T
        np.testing.assert_allclose(cols, tip_jacobian(q), atol=1e-14)


def test_solve3_is_cramers_rule_and_none_when_singular(rng):
    for _ in range(30):
        A = rng.normal(size=(3, 3))
        v = rng.normal(size=3)
        w = solve3(A[:, 0], A[:, 1], A[:, 2], v)
        np.testing.assert_allclose(w, np.linalg.solve(A, v), rtol=1e-9, atol=1e-11)
    assert solve3((1, 0, 0), (0, 1, 0), (1, 1, 0), (1, 2, 3)) is None
    assert solve3((1, 0, 0), (0, 1, 0), (0, 0, 2e-9), (1, 2, 3)) == pytest.approx((1.0, 2.0, 1.5e9))


def test_batch_rates_against_numpy(rng):
    q = rng.uniform(-np.pi, np.pi, (40, 4))
    J = tip_jacobian(q)
    keep = (np.linalg.svd(J, compute_uv=False)[:, -1] > 0.05) & (np.linalg.svd(J[:, :, [0, 1, 3]], compute_uv=False)[:, -1] > 0.05)
    q, J = q[keep], J[keep]
    v = rng.normal(size=(len(q), 3))
    np.testing.assert_allclose(pseudo_inverse_rates(q, v), np.einsum("kij,kj->ki", np.linalg.pinv(J), v), atol=1e-10)
    np.testing.assert_allclose(pseudo_inverse(J), np.linalg.pinv(J), atol=1e-10)
    w = orbit_angle_rates(q, v)
    assert np.all(w[:, 2] == 0.0)
    np.testing.assert_allclose(np.einsum("kij,kj->ki", J, w), v, atol=1e-10)
    with pytest.raises(SingularConfigurationError, match="singular"):
        pseudo_inverse_rates(np.array([[0.3, 0.7, 0.2, 0.0], [0.3, 0.7, 0.2, 1.0]]), np.zeros((2, 3)))
    # nearly singular (σ_min ~ 4e-7 m/rad, below the 1e-6 bound): J Jᵀ solves, but the rates are not to be trusted
    with pytest.raises(SingularConfigurationError, match="singular"):
        pseudo_inverse_rates(np.array([[0.3, 0.7, 0.2, 1e-6], [0.3, 0.7, 0.2, 1.0]]), np.zeros((2, 3)))
    with pytest.raises(SingularConfigurationError, match="smallest singular value"):
        pseudo_inverse(tip_jacobian(np.array([0.3, 0.7, 0.2, 0.0])))


def test_branch_start_configuration_uses_theta3_zero_for_the_pseudo_inverse():
    from diagrams.simulation.validation import load_scenario

    _, s = load_scenario("fig4", ["redundancy.scheme=orbit_angle", "redundancy.orbit_angle_rad=0.3", "redundancy.elbow=1"])
    q = branch_start_configuration(s)
    np.testing.assert_allclose(q, inverse_kinematics(s.start, 0.3, 1, s.redundancy.shoulder), atol=1e-15)
    assert q[2] == pytest.approx(0.3)
    import dataclasses

    _, s = load_scenario("fig4", ["redundancy.scheme=pseudo_inverse"])
    s = dataclasses.replace(s, redundancy=dataclasses.replace(s.redundancy, orbit_angle_rad=0.7))  # an inert leftover
    q = branch_start_configuration(s)
    assert q[2] == 0.0
    np.testing.assert_allclose(forward_kinematics(q), s.start, atol=1e-12)
