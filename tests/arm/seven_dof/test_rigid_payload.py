"""Tests of :mod:`diagrams.arm.seven_dof.rigid_payload`.

The full arm's payload: a rigid body held at the tool frame.
"""

import math

import numpy as np
import pytest

from diagrams.arm.seven_dof import pose_kinematics as fk
from diagrams.arm.seven_dof.drake_model import make_full_plant
from diagrams.arm.seven_dof.rigid_payload import (
    MAX_PAYLOAD_INERTIA_KG_M2,
    PAYLOAD_OFFSET_RANGE_M,
    check_payload,
    payload_parameters,
    payload_spatial_inertia,
    set_rigid_payload,
)
from diagrams.control.modal import ModalPoles
from diagrams.systems.gain_updater import GainUpdater


N = 7


EQUAL = ModalPoles.equal(2.4, 0.7, n=N)


from helpers import PAYLOAD, plant_at  # noqa: E402  (the 7-DOF plant with a 25 kg rigid payload, shared)


def random_configurations(rng, k):
    """Away from the positioning singularities (|θ4| ≥ 0.3) and the wrist's (|sin θ6| ≥ 0.3)."""
    q = rng.uniform(-np.pi, np.pi, (k, N))
    q[:, 3] = np.sign(q[:, 3]) * rng.uniform(0.3, np.pi - 0.3, k)
    q[:, 5] = np.sign(q[:, 5]) * rng.uniform(0.3, np.pi - 0.3, k)
    return q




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
# check_payload, payload_parameters, payload_spatial_inertia: each rule at its boundary
# --------------------------------------------------------------------------- #
@pytest.mark.parametrize("m, I, d", [
    (0.0, [0, 0, 0], 0.0), (100.0, [0, 0, 0], 0.0), (1.0, [50.0, 50.0, 50.0], 0.0),
    (1.0, [1.0, 2.0, 3.0], 0.0),  # Ixx + Iyy = Izz: a flat plate, allowed
    (1.0, [1.0, 2.0, 3.0 + 1e-12], 0.0),  # ... and one rounded up by an ulp or so
    (1.0, [0, 0, 0], -0.5), (1.0, [0, 0, 0], 1.0), (1.0, [0, 0, 0.0], 0.0),
])
def test_valid_payloads_pass(m, I, d):
    check_payload(m, I, d)
    np.testing.assert_array_equal(payload_parameters(m, I, d), [m, *I, d])


@pytest.mark.parametrize("m, I, d, match", [
    (-1e-9, [0, 0, 0], 0.0, r"tool mass must be in \[0, 100\] kg, got -1e-09"),
    (100.001, [0, 0, 0], 0.0, r"tool mass must be in \[0, 100\] kg"),
    (math.nan, [0, 0, 0], 0.0, r"tool mass must be in"),
    (1.0, [0, 0], 0.0, r"tool inertia must be 3 moments \[Ixx, Iyy, Izz\] in \[0, 50\] kg m²"),
    (1.0, [0, 0, 0, 0], 0.0, r"tool inertia must be 3 moments"),
    (1.0, [0, -1e-9, 0], 0.0, r"tool inertia must be 3 moments"),
    (1.0, [0, 0, 50.001], 0.0, r"tool inertia must be 3 moments"),
    (1.0, [0, math.inf, 0], 0.0, r"tool inertia must be 3 moments"),
    (1.0, [0, "1", 0], 0.0, r"tool inertia must be 3 moments"),
    (1.0, [1.0, 2.0, 3.001], 0.0, r"is not that of a rigid body"),
    (1.0, [3.001, 1.0, 2.0], 0.0, r"is not that of a rigid body"),
    (1.0, [1.0, 3.001, 2.0], 0.0, r"is not that of a rigid body"),
    (0.0, [0.0, 1e-9, 1e-9], 0.0, r"needs a mass > 0 kg \(the mass is 0\)"),
    (1.0, [0, 0, 0], -0.5001, r"tool offset must be in \[-0.5, 1\] m along the tool axis"),
    (1.0, [0, 0, 0], 1.0001, r"tool offset must be in"),
    (1.0, [0, 0, 0], math.nan, r"tool offset must be in"),
])
def test_invalid_payloads_are_refused_in_one_line(m, I, d, match):
    with pytest.raises(ValueError, match=match) as e:
        check_payload(m, I, d, where="tool")
    assert "\n" not in str(e.value)


def test_limits_and_defaults():
    assert MAX_PAYLOAD_INERTIA_KG_M2 == 50.0 and PAYLOAD_OFFSET_RANGE_M == (-0.5, 1.0)
    np.testing.assert_array_equal(payload_parameters(3.0), [3.0, 0.0, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="payload mass must be in"):
        payload_parameters(-1.0)


def test_spatial_inertia_is_the_central_inertia_shifted_to_the_tool_frame():
    m, Ixx, Iyy, Izz, d = 4.0, 0.2, 0.3, 0.4, 0.25
    M = payload_spatial_inertia([m, Ixx, Iyy, Izz, d])
    assert M.get_mass() == m
    np.testing.assert_allclose(M.get_com(), [0.0, 0.0, d], atol=0)
    # parallel axes by hand: about the tool origin, Ixx + m d², Iyy + m d², Izz
    I = M.CalcRotationalInertia().CopyToFullMatrix3()
    np.testing.assert_allclose(I, np.diag([Ixx + m * d * d, Iyy + m * d * d, Izz]), atol=1e-15)
    Z = payload_spatial_inertia([0.0, 0.0, 0.0, 0.0, 0.3])
    assert Z.get_mass() == 0.0 and np.all(Z.CalcRotationalInertia().CopyToFullMatrix3() == 0.0)
    plant, ctx = plant_at(np.zeros(N), payload=np.array([m, Ixx, Iyy, Izz, d]))
    assert plant.GetBodyByName("payload").get_mass(ctx) == m
