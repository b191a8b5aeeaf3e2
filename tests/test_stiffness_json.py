"""The JSON of ``redundant-arm stiffness``, against Drake's plant and the eigen-relations.

Expected values: K = ω² (J M⁻¹ Jᵀ)⁻¹ (eqs. 11, 13) with J and M from Drake's
``CalcJacobianTranslationalVelocity`` and ``CalcMassMatrix`` at the IK
configuration, and the principal directions checked by what they must be (unit
length, mutually orthogonal, K v = k v), read back from the printed JSON.
Tolerance 1e-9 relative to the largest stiffness (K is inverted from a
well-conditioned 3×3 compliance).
"""

import json

import numpy as np
import pytest
from pydrake.multibody.tree import JacobianWrtVariable

from diagrams.cli.main import main
from diagrams.arm.kinematics import forward_kinematics, inverse_kinematics
from diagrams.arm.model import make_plant, tip_frame


def drake_stiffness(q, omega):
    plant = make_plant()
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q)
    J = plant.CalcJacobianTranslationalVelocity(
        ctx, JacobianWrtVariable.kV, tip_frame(plant), np.zeros(3), plant.world_frame(), plant.world_frame()
    )
    M = plant.CalcMassMatrix(ctx)
    return omega**2 * np.linalg.inv(J @ np.linalg.solve(M, J.T))


CASES = [
    (["--tip", "-0.8", "1.0", "0.6"], (-0.8, 1.0, 0.6), 0.0, -1, 1, 2.4),
    (["--tip", "0.6", "1.2", "-0.8", "--orbit-angle", "0.3", "--elbow", "+1", "--shoulder", "-1", "--omega", "4.8"], (0.6, 1.2, -0.8), 0.3, 1, -1, 4.8),
    (["--tip", "1.1", "-0.4", "0.9", "--orbit-angle", "-0.7", "--omega", "1.5"], (1.1, -0.4, 0.9), -0.7, -1, 1, 1.5),
]


@pytest.mark.parametrize("argv, tip, theta3, elbow, shoulder, omega", CASES)
def test_stiffness_json_is_drakes_and_its_directions_are_eigenvectors(capsys, argv, tip, theta3, elbow, shoulder, omega):
    assert main(["stiffness", *argv, "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    q = np.array(d["q_rad"])
    # the configuration: on the asked branch, θ3 as asked, tip where asked
    np.testing.assert_allclose(forward_kinematics(q), tip, atol=1e-12)
    assert q[2] == pytest.approx(theta3, abs=1e-15)
    assert np.sign(q[3]) == elbow
    np.testing.assert_allclose(q, inverse_kinematics(tip, theta3, elbow, shoulder), atol=1e-12)
    K_expected = drake_stiffness(q, omega)
    K = np.array(d["stiffness_N_per_m"])
    scale = np.abs(K_expected).max()
    np.testing.assert_allclose(K, K_expected, atol=1e-9 * scale)
    k = np.array(d["principal_stiffness_N_per_m"])
    V = np.array(d["principal_directions"])  # one direction per row, matching k
    assert V.shape == (3, 3) and k.shape == (3,)
    assert np.all(np.diff(k) > 0)
    np.testing.assert_allclose(k, np.linalg.eigvalsh(K_expected), atol=1e-9 * scale)
    np.testing.assert_allclose(np.linalg.norm(V, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(V @ V.T, np.eye(3), atol=1e-12)
    for ki, vi in zip(k, V):
        np.testing.assert_allclose(K_expected @ vi, ki * vi, atol=1e-9 * scale)
    defl = d["deflection_under_100N_m"]
    assert defl["stiffest_direction"] == pytest.approx(100.0 / k.max(), rel=1e-12)
    assert defl["most_compliant_direction"] == pytest.approx(100.0 / k.min(), rel=1e-12)
    # the deflection along the most compliant direction under 100 N along it: K⁻¹ F
    np.testing.assert_allclose(np.linalg.solve(K_expected, 100.0 * V[0]), defl["most_compliant_direction"] * V[0], atol=1e-8 * defl["most_compliant_direction"])
    assert d["omega_rad_s"] == omega and d["elbow"] == elbow and d["shoulder"] == shoulder


def test_the_stiffness_table_prints_the_principal_directions(capsys):
    """The table's rows: k, then the unit direction, as in the JSON."""
    argv = ["stiffness", "--tip", "1.1", "-0.4", "0.9", "--orbit-angle", "-0.7"]
    assert main([*argv, "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert main(argv) == 0
    out = capsys.readouterr().out
    for k, v in zip(d["principal_stiffness_N_per_m"], d["principal_directions"]):
        line = next(line for line in out.splitlines() if f"{k:27.4f}" in line)
        assert f"[{v[0]:+.4f} {v[1]:+.4f} {v[2]:+.4f}]" in line
        assert f"{100.0 / k:8.4f} m" in line


def drake_J_M(q, payload_kg=0.0):
    from diagrams.arm.model import set_payload_mass

    plant = make_plant()
    ctx = plant.CreateDefaultContext()
    set_payload_mass(plant, ctx, payload_kg)
    plant.SetPositions(ctx, q)
    J = plant.CalcJacobianTranslationalVelocity(
        ctx, JacobianWrtVariable.kV, tip_frame(plant), np.zeros(3), plant.world_frame(), plant.world_frame()
    )
    return J, plant.CalcMassMatrix(ctx)


@pytest.mark.parametrize("payload", [0.0, 100.0])
def test_stiffness_with_a_payload_uses_the_loaded_mass_matrix(payload):
    """Eq. (13) with equal poles: K = ω² (J M⁻¹ Jᵀ)⁻¹ on the loaded arm's M (Drake, payload set),
    and per-mode poles: K = (J S Kp⁻¹ Sᵀ Jᵀ)⁻¹ with S, λ from numpy's eigh of that M."""
    from diagrams.control.modal import ModalPoles
    from diagrams.control.stiffness import cartesian_stiffness

    q = np.array([0.4, 1.1, 0.3, -1.3])
    J, M = drake_J_M(q, payload)
    K = cartesian_stiffness(q, ModalPoles.equal(2.4, 1.0), payload)
    expected = 2.4**2 * np.linalg.inv(J @ np.linalg.solve(M, J.T))
    np.testing.assert_allclose(K, expected, atol=1e-9 * np.abs(expected).max())
    w = np.array([1.0, 2.0, 3.0, 4.0])
    lam, S = np.linalg.eigh(M)
    G = S @ np.diag(lam * w**2) @ S.T
    expected = np.linalg.inv(J @ np.linalg.solve(G, J.T))
    K = cartesian_stiffness(q, ModalPoles(tuple(w), (0.7,) * 4), payload)
    np.testing.assert_allclose(K, expected, atol=1e-9 * np.abs(expected).max())


@pytest.mark.parametrize("theta4, singular", [(1e-7, True), (1e-4, False)])
def test_the_singularity_threshold_is_the_documented_condition_number(theta4, singular):
    """Near full extension the compliance's smallest eigenvalue shrinks like θ4²: θ4 = 1e-7
    gives cond ≈ 1e14 (above the 1e12 bound: refused), θ4 = 1e-4 gives ≈ 1e8 (accepted)."""
    from diagrams.control.modal import ModalPoles
    from diagrams.control.stiffness import MAX_COMPLIANCE_CONDITION, cartesian_compliance, cartesian_stiffness

    q = [0.0, 0.3, 0.0, theta4]
    ev = np.linalg.eigvalsh(cartesian_compliance(q, ModalPoles.equal(2.4)))
    cond = ev[-1] / ev[0]
    assert (cond > MAX_COMPLIANCE_CONDITION) == singular
    if singular:
        with pytest.raises(ValueError, match="kinematic singularity"):
            cartesian_stiffness(q, ModalPoles.equal(2.4))
    else:
        K = cartesian_stiffness(q, ModalPoles.equal(2.4))
        J, M = drake_J_M(np.array(q))
        np.testing.assert_allclose(K, 2.4**2 * np.linalg.inv(J @ np.linalg.solve(M, J.T)), rtol=1e-6 * cond / 1e8)
