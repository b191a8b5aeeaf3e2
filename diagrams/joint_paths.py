"""Joint-space paths for a tip path: θ3 held fixed (closed form) or resolved rate (eq. 15).

Pure functions of arrays, used by the reference LeafSystems and by the scenario
checks.  Paper: "Path Planning for a Redundant Manipulator".
"""

from __future__ import annotations

import math

import numpy as np

from diagrams.kinematics import inverse_kinematics, tip_jacobian

__all__ = [
    "SingularConfigurationError",
    "orbit_angle_joint_path",
    "orbit_angle_rates",
    "pseudo_inverse",
    "pseudo_inverse_rates",
    "unwrap_to",
]

_TWO_PI = 2.0 * math.pi
#: Smallest allowed singular value of the (reduced) tip Jacobian (m/rad).
MIN_SINGULAR_VALUE = 1e-6


class SingularConfigurationError(ValueError):
    """The tip Jacobian is (numerically) singular, so joint rates are unbounded."""


def unwrap_to(q, q_near):
    """Shift every angle of ``q`` by the multiple of 2π that brings it nearest ``q_near``."""
    q = np.asarray(q, dtype=float)
    return q + _TWO_PI * np.round((np.asarray(q_near, dtype=float) - q) / _TWO_PI)


def _reduced_jacobian(q):
    """Columns θ1, θ2, θ4 of the tip Jacobian (θ3 held fixed)."""
    J = tip_jacobian(q)
    return J[..., [0, 1, 3]]


def orbit_angle_rates(q, tip_velocity):
    """Joint rates that move the tip at ``tip_velocity`` with θ̇3 = 0.

    Solves [J₁ J₂ J₄] (θ̇1, θ̇2, θ̇4) = ẋ, the rate form of the closed-form IK with
    the orbit angle held.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Configuration (rad).
    tip_velocity : array_like, shape (..., 3)
        ẋ (m/s).

    Returns
    -------
    q_dot : ndarray, shape (..., 4)
        rad/s, with q_dot[..., 2] = 0.

    Raises
    ------
    SingularConfigurationError
        Where the reduced Jacobian's smallest singular value is below 1e-6 m/rad
        (fully extended, or the tip on the shoulder roll axis).
    """
    Jr = _reduced_jacobian(q)
    v = np.asarray(tip_velocity, dtype=float)
    sv = np.linalg.svd(Jr, compute_uv=False)
    if np.any(sv[..., -1] < MIN_SINGULAR_VALUE):
        raise SingularConfigurationError(
            f"the tip Jacobian with θ3 fixed is singular at q = {np.asarray(q).tolist()} "
            f"(smallest singular value {sv[..., -1].min():.3g} m/rad < {MIN_SINGULAR_VALUE:g})"
        )
    w = np.linalg.solve(Jr, v[..., None])[..., 0]
    out = np.zeros(w.shape[:-1] + (4,))
    out[..., [0, 1, 3]] = w
    return out


def pseudo_inverse(J):
    """J⁺ = Jᵀ (J Jᵀ)⁻¹ for a full-row-rank 3×4 Jacobian (eq. 15).

    Raises
    ------
    SingularConfigurationError
        If the smallest singular value of J is below 1e-6 m/rad.
    """
    J = np.asarray(J, dtype=float)
    JJt = J @ np.swapaxes(J, -1, -2)
    sv = np.linalg.svd(J, compute_uv=False)
    if np.any(sv[..., -1] < MIN_SINGULAR_VALUE):
        raise SingularConfigurationError(
            f"the tip Jacobian is singular (smallest singular value {sv[..., -1].min():.3g} m/rad): "
            "the pseudo-inverse rates are unbounded (eq. 15)"
        )
    return np.swapaxes(J, -1, -2) @ np.linalg.inv(JJt)


def pseudo_inverse_rates(q, tip_velocity):
    """Minimum-norm joint rates θ̇ = J⁺(θ) ẋ (eq. 15).

    Parameters
    ----------
    q : array_like, shape (..., 4)
    tip_velocity : array_like, shape (..., 3)

    Returns
    -------
    q_dot : ndarray, shape (..., 4)
    """
    J = tip_jacobian(q)
    JJt = J @ np.swapaxes(J, -1, -2)
    v = np.asarray(tip_velocity, dtype=float)
    try:
        lam = np.linalg.solve(JJt, v[..., None])
    except np.linalg.LinAlgError:
        lam = None
    if lam is None or not np.all(np.isfinite(lam)) or np.any(np.linalg.eigvalsh(JJt)[..., 0] < MIN_SINGULAR_VALUE**2):
        raise SingularConfigurationError(
            f"the tip Jacobian is singular at q = {np.asarray(q).tolist()}: "
            "the pseudo-inverse rates are unbounded (eq. 15)"
        )
    return (np.swapaxes(J, -1, -2) @ lam)[..., 0]


def orbit_angle_joint_path(points, orbit_angle: float, elbow: int, shoulder: int, q_start=None):
    """A continuous joint path through tip ``points`` with θ3 fixed, on one branch.

    Parameters
    ----------
    points : array_like, shape (k, 3)
        Tip positions along a path, closely enough spaced that no joint moves by
        π or more between neighbours.
    orbit_angle : float
        θ3 (rad).
    elbow, shoulder : {+1, -1}
        The branch (see :mod:`diagrams.kinematics`).
    q_start : array_like, shape (4,), optional
        Unwrap the first point to the 2π offsets nearest this configuration.

    Returns
    -------
    q : ndarray, shape (k, 4)
        Continuous in every joint (no 2π jumps).
    """
    q = inverse_kinematics(points, orbit_angle, elbow, shoulder)
    if q_start is not None:
        q[0] = unwrap_to(q[0], q_start)
    return np.unwrap(q, axis=0) if len(q) > 1 else q
