"""Closed-form mass matrix of the rod model (pure numpy, no Drake).

The design model of the paper is τ = M(θ) θ̈ (eq. 4).  This module computes
M(θ) for the uniform-rod arm of :mod:`diagrams.arm.parameters`, with an optional point
payload at the tip, vectorised over configurations.  It is an independent check
of the Drake plant (the tests compare the two) and it feeds the batched
workspace sweeps, where one Drake call per configuration would dominate.
"""

from __future__ import annotations

import numpy as np

from diagrams.arm.parameters import NASA_ARM, ArmParameters
from diagrams.arm.kinematics import as_joints, tip_jacobian

__all__ = ["mass_matrix"]


def _rod_terms(Jv, Jw, axis, mass, transverse, axial):
    """Jvᵀ m Jv + Jωᵀ I Jω for a rod with world axis ``axis`` (unit)."""
    M = mass * np.einsum("...ki,...kj->...ij", Jv, Jv)
    # I = It (1 − u uᵀ) + Ia u uᵀ  ⇒  ωᵀ I ω' = It ω·ω' + (Ia − It)(u·ω)(u·ω')
    M += transverse * np.einsum("...ki,...kj->...ij", Jw, Jw)
    uw = np.einsum("...k,...ki->...i", axis, Jw)
    M += (axial - transverse) * uw[..., :, None] * uw[..., None, :]
    return M


def mass_matrix(q, payload_mass_kg: float = 0.0, arm: ArmParameters = NASA_ARM) -> np.ndarray:
    """The joint-space mass matrix M(θ) of the rod model.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Joint angles θ1..θ4 (rad).
    payload_mass_kg : float
        Point mass at the tip (kg), ≥ 0.
    arm : ArmParameters
        Link lengths, masses and rod inertias.

    Returns
    -------
    M : ndarray, shape (..., 4, 4)
        Symmetric positive definite (kg m²).

    Notes
    -----
    M = Σ_links (Jv,cᵀ m Jv,c + Jωᵀ I Jω) + m_payload Jᵀ J, where Jv,c is the
    Jacobian of the link's centre of mass (mid-length), Jω its angular-velocity
    Jacobian (the world joint axes ẑ, Rz(θ1)ŷ, link 1's axis u1 and
    Rz(θ1)Ry(θ2)Rz(θ3)ŷ), I the rod inertia about the centre of mass and J the
    tip Jacobian of :func:`diagrams.arm.kinematics.tip_jacobian`.
    """
    q = as_joints(q)
    if not (np.isfinite(payload_mass_kg) and payload_mass_kg >= 0):
        raise ValueError(f"payload_mass_kg must be finite and >= 0, got {payload_mass_kg!r}")
    L1, L2 = arm.L1_m, arm.L2_m
    c1, c2, c3, c4 = np.moveaxis(np.cos(q), -1, 0)
    s1, s2, s3, s4 = np.moveaxis(np.sin(q), -1, 0)
    zero = np.zeros_like(c1)
    one = np.ones_like(c1)
    a1 = np.stack([zero, zero, one], -1)
    a2 = np.stack([-s1, c1, zero], -1)
    u1 = np.stack([c1 * s2, s1 * s2, c2], -1)
    a4 = np.stack([-c1 * c2 * s3 - s1 * c3, -s1 * c2 * s3 + c1 * c3, s2 * s3], -1)
    # link 2's axis: Rz(θ1) Ry(θ2) Rz(θ3) Ry(θ4) ẑ
    v = np.stack([c3 * s4, s3 * s4, c4], -1)  # Rz(θ3) Ry(θ4) ẑ
    vx = c2 * v[..., 0] + s2 * v[..., 2]
    vz = -s2 * v[..., 0] + c2 * v[..., 2]
    u2 = np.stack([c1 * vx - s1 * v[..., 1], s1 * vx + c1 * v[..., 1], vz], -1)
    elbow = L1 * u1

    # Link 1: moved by θ1, θ2 only.
    c_1 = 0.5 * L1 * u1
    Jv1 = np.stack([np.cross(a1, c_1), np.cross(a2, c_1), 0 * c_1, 0 * c_1], -1)
    Jw1 = np.stack([a1, a2, 0 * a1, 0 * a1], -1)
    M = _rod_terms(Jv1, Jw1, u1, arm.m1_kg, arm.transverse_inertia(1), arm.axial_inertia(1))

    # Link 2: moved by all four.
    c_2 = elbow + 0.5 * L2 * u2
    r = c_2 - elbow
    Jv2 = np.stack([np.cross(a1, c_2), np.cross(a2, c_2), np.cross(u1, r), np.cross(a4, r)], -1)
    Jw2 = np.stack([a1, a2, u1, a4], -1)
    M += _rod_terms(Jv2, Jw2, u2, arm.m2_kg, arm.transverse_inertia(2), arm.axial_inertia(2))

    if payload_mass_kg:
        J = tip_jacobian(q, L1, L2)
        M += payload_mass_kg * np.einsum("...ki,...kj->...ij", J, J)
    return M
