"""Tests of :mod:`diagrams.arm.seven_dof.rigid_payload`.

The full arm's payload: a rigid body held at the tool frame.
"""

import numpy as np

from diagrams.arm.seven_dof import pose_kinematics as fk
from diagrams.arm.seven_dof.drake_model import make_full_plant
from diagrams.arm.seven_dof.rigid_payload import payload_parameters, set_rigid_payload
from diagrams.control.modal import ModalPoles
from diagrams.systems.gain_updater import GainUpdater


N = 7


EQUAL = ModalPoles.equal(2.4, 0.7, n=N)


PAYLOAD = payload_parameters(25.0, [0.6, 0.5, 0.3], 0.12)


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
