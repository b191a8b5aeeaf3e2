"""The closed-form mass matrix for arms other than the paper's, against an independent model.

The Drake plant (tests/arm/test_model.py) has the paper's L1 = L2 and m1 = m2, so
a swapped length or mass cannot show there.  Here M(θ) is rebuilt from first
principles with rotation matrices:

    M = Σ_links m Jcᵀ Jc + Jωᵀ (R diag(It, It, Ia) Rᵀ) Jω  (+ m_payload Jtipᵀ Jtip),

with Jc the central-difference Jacobian of each centre of mass (mid-link), Jω
the angular-velocity Jacobian read from (R(θ + h eᵢ) − R(θ − h eᵢ)) Rᵀ / 2h,
and It = m L²/12, Ia = m r²/2 written out.  Step h = 1e-6 rad: truncation
~1e-12, rounding ~1e-10 relative; tolerance 1e-8 relative to the largest entry.
"""

import math

import numpy as np
import pytest

from diagrams.arm.parameters import ArmParameters
from diagrams.arm.dynamics import mass_matrix

ARMS = [
    ArmParameters(L1_m=1.3, L2_m=0.7, m1_kg=25.0, m2_kg=35.0, radius_m=0.05),
    ArmParameters(L1_m=0.6, L2_m=1.4, m1_kg=40.0, m2_kg=12.0, radius_m=0.12),
]
Z = np.array([0.0, 0.0, 1.0])


def Rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def Ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def frames(q, arm):
    """(R1, c1, R2, c2, tip): link orientations (rod along the local z), COMs and the tip."""
    R1 = Rz(q[0]) @ Ry(q[1])
    R2 = R1 @ Rz(q[2]) @ Ry(q[3])
    elbow = R1 @ (arm.L1_m * Z)
    return R1, R1 @ (0.5 * arm.L1_m * Z), R2, elbow + R2 @ (0.5 * arm.L2_m * Z), elbow + R2 @ (arm.L2_m * Z)


def M_first_principles(q, arm, payload_kg=0.0, h=1e-6):
    q = np.asarray(q, float)
    plus = [frames(q + h * e, arm) for e in np.eye(4)]
    minus = [frames(q - h * e, arm) for e in np.eye(4)]
    R1, _, R2, _, _ = frames(q, arm)
    M = np.zeros((4, 4))
    for k, (R, m, L) in enumerate(((R1, arm.m1_kg, arm.L1_m), (R2, arm.m2_kg, arm.L2_m))):
        Jc = np.stack([(p[1 + 2 * k] - n[1 + 2 * k]) / (2 * h) for p, n in zip(plus, minus)], -1)
        cols = []
        for p, n in zip(plus, minus):
            W = (p[2 * k] - n[2 * k]) / (2 * h) @ R.T  # skew(ω) per unit joint rate
            cols.append([W[2, 1], W[0, 2], W[1, 0]])
        Jw = np.array(cols).T
        It, Ia = m * L * L / 12.0, 0.5 * m * arm.radius_m**2
        I_world = R @ np.diag([It, It, Ia]) @ R.T
        M += m * Jc.T @ Jc + Jw.T @ I_world @ Jw
    Jt = np.stack([(p[4] - n[4]) / (2 * h) for p, n in zip(plus, minus)], -1)
    return M + payload_kg * Jt.T @ Jt


@pytest.mark.parametrize("arm", ARMS, ids=["long-short", "short-long"])
@pytest.mark.parametrize("payload", [0.0, 45.0])
def test_mass_matrix_of_other_arms_is_the_first_principles_one(rng, arm, payload):
    for q in rng.uniform(-math.pi, math.pi, (6, 4)):
        expected = M_first_principles(q, arm, payload)
        got = mass_matrix(q, payload, arm)
        np.testing.assert_allclose(got, expected, atol=1e-8 * np.abs(expected).max())
        np.testing.assert_allclose(got, got.T, atol=0)


def test_the_first_principles_model_is_the_papers_arm_at_zero():
    """Sanity of the reference itself, by hand: straight up, θ = 0, L = 1, m = 30, r = 0.05.

    The roll axis is the rods' axis: M11 = Ia1 + Ia2 = 2 · 30 · 0.05²/2 = 0.075.  The
    shoulder pitch moves both rods about their far end: M22 = 30/3 + (30/12 + 30 · 1.5²) = 80.
    """
    M = M_first_principles(np.zeros(4), ArmParameters())
    assert M[0, 0] == pytest.approx(0.075, rel=1e-8)
    assert M[1, 1] == pytest.approx(10.0 + 2.5 + 67.5, rel=1e-8)
    np.testing.assert_allclose(M, mass_matrix(np.zeros(4)), atol=1e-8 * 80)


def test_negative_payload_is_refused():
    with pytest.raises(ValueError, match="payload_mass_kg must be finite and >= 0"):
        mass_matrix(np.zeros(4), -1.0)


@pytest.mark.parametrize("m", [math.nan, math.inf])
def test_a_non_finite_payload_is_refused(m):
    with pytest.raises(ValueError, match="payload_mass_kg must be finite and >= 0"):
        mass_matrix(np.zeros(4), m)


def test_mass_matrix_is_symmetric_batched_and_the_payload_adds_m_jt_j(rng):
    from diagrams.arm.kinematics import tip_jacobian

    q = rng.uniform(-math.pi, math.pi, (3, 2, 4))
    M0 = mass_matrix(q)
    assert M0.shape == (3, 2, 4, 4)
    np.testing.assert_allclose(M0, np.swapaxes(M0, -1, -2), atol=1e-12)
    assert np.all(np.linalg.eigvalsh(M0) > 0)
    J = tip_jacobian(q)
    np.testing.assert_allclose(mass_matrix(q, 7.5) - M0, 7.5 * np.swapaxes(J, -1, -2) @ J, atol=1e-12)
    np.testing.assert_allclose(mass_matrix(q[1, 0]), M0[1, 0], atol=1e-14)
