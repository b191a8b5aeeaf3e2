"""Tests of :mod:`diagrams.planning.objectives`.

Objective functions H(q) of the redundancy: what a choice of the orbit angle is good for.
"""

from __future__ import annotations

import math

import numpy as np
import pytest


TWO_PI = 2.0 * math.pi


def test_objective_values_by_hand():
    from diagrams.planning.objectives import objective_value

    lim = [[-1.0, 1.0], [-1.0, 1.0], [-1.0, 1.0], [-4.0, 4.0]]  # the last is wider than 2π: no limit
    q = np.array([[0.0, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], [1.5, 0.5, 0.0, 0.0], [0.0, 0.0, TWO_PI + 0.5, 3.0]])
    got = objective_value("joint_centering", q, joint_limits_rad=lim)
    # worst normalised distance + 0.05 × mean: centred; on a limit; 0.5 rad outside; 2π-equivalent inside
    expected = [1.0 + 0.05, 0.0 + 0.05 * 2 / 3, -0.5 + 0.05 * (-0.5 + 0.5 + 1) / 3, 0.5 + 0.05 * (1 + 1 + 0.5) / 3]
    assert np.allclose(got, expected, atol=1e-12)
    # elbow at L1 (1, 0, 0) rotated: θ2 = π/2 puts it on +x; plane through (0.25, 0, 0) with normal (2, 0, 0)
    h = objective_value("elbow_height", [[0.0, math.pi / 2, 0.3, -1.0]], plane_point=[0.25, 0, 0], plane_normal=[2, 0, 0])
    assert np.allclose(h, [0.75], atol=1e-12)
    with pytest.raises(ValueError, match="objective must be one of"):
        objective_value("bogus", q)


def test_joint_centering_below_the_lower_limit_and_with_no_limited_joint():
    from diagrams.planning.objectives import joint_centering_objective

    lim = [[-1.0, 1.0], [-9.0, 9.0], [0.0, 0.5], [-9.0, 9.0]]
    # joint 0 0.3 rad below lo (nearer lo than hi across the circle); joint 2 at a quarter of its width
    got = joint_centering_objective([-1.3, 0.0, 0.125, 0.0], lim)
    assert got == pytest.approx(-0.3 + 0.05 * (-0.3 + 0.5) / 2, abs=1e-12)
    assert joint_centering_objective(np.zeros((2, 4)), [[-9, 9]] * 4) == pytest.approx([1.05, 1.05])
    # a range of exactly 2π is no limit either
    assert joint_centering_objective([3.0, 0.0, 0.125, 0.0], [[-math.pi, math.pi], [-9, 9], [0.0, 0.5], [-9, 9]]) == pytest.approx(0.5 + 0.05 * 0.5)
    for bad in ([[-1, 1]] * 3, [[1, -1]] * 4, [[0, math.nan]] * 4):
        with pytest.raises(ValueError, match="joint limits must be 4 finite"):
            joint_centering_objective(np.zeros(4), bad)


def test_stiffness_objective_is_n_k_n_of_eq13_by_hand(rng):
    from diagrams.arm.dynamics import mass_matrix
    from diagrams.arm.kinematics import tip_jacobian
    from diagrams.control.modal import ModalPoles
    from diagrams.planning.objectives import objective_value, stiffness_objective

    w = 2.4
    gains = ModalPoles.equal(w, 0.7, n=4)
    q = rng.uniform(-3, 3, (5, 4))
    q[:, 3] = np.sign(q[:, 3]) * rng.uniform(0.5, 2.5, 5)
    n = np.array([1.0, -2.0, 2.0]) / 3.0
    for m in (0.0, 40.0):
        J = tip_jacobian(q)
        # equal poles: Kp = ω² M, so K = (J Kp⁻¹ Jᵀ)⁻¹ = ω² (J M⁻¹ Jᵀ)⁻¹
        K = w**2 * np.linalg.inv(J @ np.linalg.solve(mass_matrix(q, m), np.swapaxes(J, -1, -2)))
        expected = np.einsum("i,kij,j->k", n, K, n)
        np.testing.assert_allclose(stiffness_objective(q, 3 * n, gains, m), expected, rtol=1e-8)
        np.testing.assert_allclose(objective_value("stiffness", q, direction=n, gains=gains, payload_mass_kg=m), expected, rtol=1e-8)
    # a singular pose (fully extended) is no goal: 0
    assert stiffness_objective(np.zeros(4), [0, 0, 1], gains) == 0.0
    with pytest.raises(ValueError, match="stiffness direction must be 3 finite numbers, not all zero"):
        stiffness_objective(q, [0, 0, 0], gains)


def test_clearance_objective_keeps_the_batch_shape():
    from diagrams.arm.clearance import ClearanceModel
    from diagrams.config.scenario import ObstacleConfig, SphereConfig
    from diagrams.planning.objectives import objective_value

    model = ClearanceModel([ObstacleConfig(sphere=SphereConfig([0.5, 0.0, 1.5], 0.1))])
    q = np.zeros((2, 3, 4))
    q[1, 2, 0] = 1.0
    h = objective_value("clearance", q, model=model)
    assert h.shape == (2, 3)
    np.testing.assert_allclose(h[0, 0], model.clearance(np.zeros(4)), atol=0)
    np.testing.assert_allclose(h[1, 2], model.clearance(q[1, 2]), atol=0)
    assert h[0, 0] == pytest.approx(0.5 - 0.05 - 0.1, abs=1e-9)


def test_elbow_height_and_unit_vector_refusals():
    from diagrams.planning.objectives import OBJECTIVE_UNITS, OBJECTIVES, elbow_height_objective, unit_vector

    assert set(OBJECTIVE_UNITS) == set(OBJECTIVES)
    np.testing.assert_allclose(unit_vector([0, 3, 4], "n"), [0, 0.6, 0.8], atol=1e-15)
    for bad in ([0, 0, 1e-13], [0, 0], [math.nan, 0, 1]):
        with pytest.raises(ValueError, match="n must be 3 finite numbers"):
            unit_vector(bad, "n")
    with pytest.raises(ValueError, match="elbow plane point must be 3 finite"):
        elbow_height_objective(np.zeros(4), [0, 0], [0, 0, 1])
    with pytest.raises(ValueError, match="q must be finite"):
        elbow_height_objective([0, math.inf, 0, 0], [0, 0, 0], [0, 0, 1])
    # θ = 0: the elbow at (0, 0, 1); below a plane at z = 1.5 with its normal up
    assert elbow_height_objective(np.zeros(4), [0, 0, 1.5], [0, 0, 7]) == pytest.approx(-0.5, abs=1e-15)
