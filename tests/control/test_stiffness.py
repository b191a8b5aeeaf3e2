"""Tests of :mod:`diagrams.control.stiffness`.

Cartesian (tip-space) stiffness of the modal position controller, eqs. (12)–(13).
"""

import numpy as np
import pytest
from pydrake.multibody.tree import JacobianWrtVariable

from diagrams.arm.dynamics import mass_matrix
from diagrams.arm.kinematics import inverse_kinematics, tip_jacobian
from diagrams.arm.model import make_plant, tip_frame
from diagrams.control.modal import ModalPoles, joint_gains, modal_decomposition
from diagrams.control.stiffness import PAPER_PATH, cartesian_compliance, cartesian_stiffness, compliance_dcgain, deflection_range, plot_stiffness_ellipsoids, stiffness_ellipsoid, workspace_deflection
from diagrams.control.workspace_poles import nominal_configuration, workspace_configurations
from diagrams.studies.tip_force import tip_force_response


# --------------------------------------------------------------------------- #
# Cartesian stiffness, eq. (13): closed forms, python-control's DC gain, and a simulation.
#
# Sign convention (diagrams.control.stiffness): F is the force applied TO the tip; the
# tip settles at Δx = K⁻¹ F.
# --------------------------------------------------------------------------- #
EQUAL = ModalPoles.equal(2.4, 1.0)
DISTINCT = ModalPoles((1.3, 2.4, 3.1, 4.7), (0.45, 0.7, 0.6, 0.85))


def random_configurations(rng, n):
    """Away from the singular shells: |θ4| in [0.3, π − 0.3]."""
    q = rng.uniform(-np.pi, np.pi, (n, 4))
    q[:, 3] = np.sign(q[:, 3]) * rng.uniform(0.3, np.pi - 0.3, n)
    return q


def test_equal_poles_give_omega_squared_times_task_space_inertia(rng):
    """K = ω² (J M⁻¹ Jᵀ)⁻¹ (eq. 13 with eq. 11); both sides are a few solves of
    well-conditioned 3×3/4×4 systems, so 1e-10 relative."""
    q = random_configurations(rng, 50)
    K = cartesian_stiffness(q, EQUAL)
    J = tip_jacobian(q)
    Lam = np.linalg.inv(J @ np.linalg.solve(mass_matrix(q), np.swapaxes(J, -1, -2)))
    np.testing.assert_allclose(K, 2.4**2 * Lam, rtol=1e-10, atol=1e-10 * np.abs(K).max())


def test_distinct_poles_use_s_kp_inverse_s_transpose(rng):
    """Eq. (13) written out with the modes: K = (J S diag(1/(λ_i ω_i²)) Sᵀ Jᵀ)⁻¹."""
    for q in random_configurations(rng, 10):
        lam, S = modal_decomposition(mass_matrix(q))
        Kp_inv = S @ np.diag(1.0 / (lam * np.array(DISTINCT.omega_rad_s) ** 2)) @ S.T
        J = tip_jacobian(q)
        expected = np.linalg.inv(J @ Kp_inv @ J.T)
        np.testing.assert_allclose(cartesian_stiffness(q, DISTINCT), expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())


def test_gain_forms_agree(rng):
    """ModalPoles, the (Kp, Kr) pair and the 32-vector give the same K; Kr does not enter."""
    from diagrams.control.modal import gains_to_vector

    q = random_configurations(rng, 1)[0]
    Kp, Kr = joint_gains(mass_matrix(q), DISTINCT)
    K = cartesian_stiffness(q, DISTINCT)
    np.testing.assert_allclose(cartesian_stiffness(q, (Kp, Kr)), K, rtol=1e-12)
    np.testing.assert_allclose(cartesian_stiffness(q, gains_to_vector(Kp, 5 * Kr)), K, rtol=1e-12)


@pytest.mark.parametrize("poles", [EQUAL, DISTINCT], ids=["equal", "distinct"])
def test_python_control_dc_gain_is_the_compliance(rng, poles):
    """control.dcgain of the Drake-linearised closed loop, force in through Jᵀ and J Δq out,
    is K⁻¹.  dcgain solves A_cl x = B (cond(A_cl) ≲ 1e4 here), so 1e-9 relative."""
    for q in random_configurations(rng, 4):
        C_pc = compliance_dcgain(q, poles)
        C = cartesian_compliance(q, poles)
        np.testing.assert_allclose(C_pc, C, rtol=0, atol=1e-9 * np.abs(C).max())
        np.testing.assert_allclose(C_pc @ cartesian_stiffness(q, poles), np.eye(3), atol=1e-9)


def test_ellipsoid_is_the_eigendecomposition(rng):
    K = cartesian_stiffness(random_configurations(rng, 5), EQUAL)
    k, V = stiffness_ellipsoid(K)
    assert np.all(k > 0) and np.all(np.diff(k, axis=-1) >= 0)
    np.testing.assert_allclose(K @ V, V * k[..., None, :], atol=1e-10 * np.abs(K).max())
    np.testing.assert_allclose(np.swapaxes(V, -1, -2) @ V, np.broadcast_to(np.eye(3), V.shape), atol=1e-12)
    lo, hi = deflection_range(random_configurations(rng, 5), EQUAL, 100.0)
    assert np.all(lo <= hi)


def test_singular_configuration_raises_naming_q():
    with pytest.raises(ValueError, match=r"q = \[0\.0, 0\.3, 0\.0, 0\.0\] rad is at a kinematic singularity"):
        cartesian_stiffness([0.0, 0.3, 0.0, 0.0], EQUAL)  # fully extended
    C = cartesian_compliance([0.0, 0.3, 0.0, 0.0], EQUAL)  # finite, rank 2
    assert np.all(np.isfinite(C)) and np.linalg.matrix_rank(C, tol=1e-12) == 2


def test_bad_input():
    with pytest.raises(ValueError, match=r"K must be \(\.\.\., 3, 3\)"):
        stiffness_ellipsoid(np.eye(4))
    with pytest.raises(ValueError, match="force_N must be finite and >= 0 N, got -1"):
        deflection_range([0.0, 1.0, 0.0, -1.0], EQUAL, -1.0)
    with pytest.raises(ValueError, match=r"q must be 4 joint angles"):
        compliance_dcgain([0.0, 1.0, 0.0], EQUAL)
    with pytest.raises(ValueError, match=r"force_N must be 3 finite components"):
        tip_force_response(nominal_configuration(), [1.0, 0.0])


# --------------------------------------------------------------------------- #
# The paper's 100 N requirement
# --------------------------------------------------------------------------- #
def test_hundred_newtons_at_2_4_rad_s_over_the_workspace():
    """Deflections are F over the principal stiffnesses; in the most compliant
    direction 100 N deflects the (linearised) tip by well over a metre everywhere."""
    _, q = workspace_configurations(40)
    w = workspace_deflection(q, 2.4, 100.0)
    k, _ = stiffness_ellipsoid(cartesian_stiffness(q[::500], EQUAL))
    np.testing.assert_allclose(w["max_m"][::500], 100.0 / k[:, 0], rtol=1e-10)
    np.testing.assert_allclose(w["min_m"][::500], 100.0 / k[:, -1], rtol=1e-10)
    assert w["configurations"] == len(q)
    assert w["summary"]["most_compliant_direction_m"]["min"] > 1.5
    # ω² scaling: doubling ω quarters every deflection
    w2 = workspace_deflection(q[::500], 4.8, 100.0)
    np.testing.assert_allclose(w2["max_m"], w["max_m"][::500] / 4, rtol=1e-10)


def test_ellipsoid_plot_along_the_paper_path(tmp_path):
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    fig = plot_stiffness_ellipsoids(n=5, path=tmp_path / "ellipsoids.png")
    ax = fig.axes[0]
    assert sum(isinstance(c, Poly3DCollection) for c in ax.collections) == 5
    assert (tmp_path / "ellipsoids.png").stat().st_size > 10_000
    q = inverse_kinematics(np.array(PAPER_PATH), 0.0, -1, 1)
    assert np.all(np.isfinite(cartesian_stiffness(q, EQUAL)))


# --------------------------------------------------------------------------- #
# The JSON of ``redundant-arm stiffness``, against Drake's plant and the eigen-relations.
#
# Expected values: K = ω² (J M⁻¹ Jᵀ)⁻¹ (eqs. 11, 13) with J and M from Drake's
# ``CalcJacobianTranslationalVelocity`` and ``CalcMassMatrix`` at the IK
# configuration, and the principal directions checked by what they must be (unit
# length, mutually orthogonal, K v = k v), read back from the printed JSON.
# Tolerance 1e-9 relative to the largest stiffness (K is inverted from a
# well-conditioned 3×3 compliance).
# --------------------------------------------------------------------------- #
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
