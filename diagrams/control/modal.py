"""Modal position control gains (eqs. 5–11), as pure functions of the mass matrix.

The design model is τ = M(θ) θ̈ (eq. 4).  With the orthonormal eigenvectors S of
M (Sᵀ M S = D = diag(λ), Sᵀ S = I), the modal coordinates η = Sᵀθ obey
D η̈ = u, u = Sᵀτ (eqs. 5–6).  Modal PD u_i = −(K_p,i η_i + K_r,i η̇_i) with
K_p,i = λ_i ω_i² and K_r,i = 2 λ_i ζ_i ω_i (eq. 7) gives mode i the poles
(ω_i, ζ_i); in joint space (eq. 9)::

    τ = −S K_p Sᵀ e − S K_r Sᵀ ė,      e = θ − θ_d.

With all poles at one place (eqs. 10–11), S K_p Sᵀ = ω² M and S K_r Sᵀ = 2ζω M:
the gains are the mass matrix times a scalar and need no eigendecomposition.

Everything here is vectorised over leading batch dimensions of ``M``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from diagrams.arm.parameters import JOINT_NAMES

__all__ = [
    "GAINS_SIZE",
    "ModalPoles",
    "gains_size",
    "equal_pole_gains",
    "gains_from_vector",
    "gains_to_vector",
    "joint_gains",
    "modal_decomposition",
    "modal_gains",
    "modal_torque",
]

#: Size of the flattened gain vector of the 4-DOF positioning arm (``gains_size(4)``):
#: the 4×8 block [S Kp Sᵀ | S Kr Sᵀ], row-major.  Code that may serve another arm
#: uses :func:`gains_size` with the model's joint count instead.
GAINS_SIZE = 32


def gains_size(n_joints: int) -> int:
    """Length 2n² of the flattened gain vector of an n-joint arm (the n×2n block [Kp | Kr]).

    Parameters
    ----------
    n_joints : int
        n ≥ 1.

    Raises
    ------
    ValueError
        If ``n_joints`` is not an integer ≥ 1.
    """
    n = int(n_joints)
    if n < 1 or n != n_joints:
        raise ValueError(f"the number of joints must be an integer >= 1, got {n_joints!r}")
    return 2 * n * n


@dataclass(frozen=True)
class ModalPoles:
    """Closed-loop pole locations, one (ω, ζ) pair per mode.

    Modes are ordered by increasing modal inertia λ (the order of
    ``numpy.linalg.eigh``).  Build with :meth:`equal` for the fast path.

    Attributes
    ----------
    omega_rad_s : tuple of float
        Natural frequencies ω_i > 0 (rad/s).
    zeta : tuple of float
        Damping ratios ζ_i > 0.
    """

    omega_rad_s: tuple
    zeta: tuple

    def __post_init__(self):
        w = tuple(float(x) for x in np.atleast_1d(self.omega_rad_s))
        z = tuple(float(x) for x in np.atleast_1d(self.zeta))
        if len(w) != len(z) or len(w) == 0:
            raise ValueError(f"need one zeta per omega, got {len(w)} omegas and {len(z)} zetas")
        for i, (wi, zi) in enumerate(zip(w, z)):
            if not (math.isfinite(wi) and wi > 0):
                raise ValueError(f"omega_rad_s[{i}] must be finite and > 0 rad/s, got {wi!r}")
            if not (math.isfinite(zi) and zi > 0):
                raise ValueError(f"zeta[{i}] must be finite and > 0, got {zi!r}")
        object.__setattr__(self, "omega_rad_s", w)
        object.__setattr__(self, "zeta", z)

    @classmethod
    def equal(cls, omega_rad_s: float, zeta: float = 1.0, n: int | None = None) -> "ModalPoles":
        """All n modes at the same (ω, ζ), eqs. (10)–(11).

        Parameters
        ----------
        omega_rad_s : float
            ω > 0 (rad/s) of every mode.
        zeta : float
            ζ > 0 of every mode.
        n : int, optional
            The arm's joint count (``plant.num_positions()``); None means the
            paper's positioning arm, ``len(diagrams.arm.parameters.JOINT_NAMES)`` (4).

        Raises
        ------
        ValueError
            An ``n`` below 1, or a pole that :class:`ModalPoles` refuses.
        """
        if n is None:

            n = len(JOINT_NAMES)
        n = int(n)
        if n < 1:
            raise ValueError(f"the number of modes must be >= 1, got {n!r}")
        return cls((omega_rad_s,) * n, (zeta,) * n)

    @property
    def is_equal(self) -> bool:
        """True when every mode has the same pole, so the fast path applies."""
        return len(set(self.omega_rad_s)) == 1 and len(set(self.zeta)) == 1

    def __len__(self) -> int:
        return len(self.omega_rad_s)

    def s_plane(self) -> np.ndarray:
        """The assigned poles −ζω ± ω√(ζ² − 1), two per mode (complex array)."""
        w = np.array(self.omega_rad_s)
        z = np.array(self.zeta)
        root = w * np.sqrt((z * z - 1).astype(complex))
        return np.concatenate([-z * w + root, -z * w - root])



def scenario_poles(scenario) -> ModalPoles:
    """The poles a scenario assigns: its ``modal_poles``, or all modes at (``omega_rad_s``, ``zeta``).

    Parameters
    ----------
    scenario : diagrams.config.scenario.Scenario
        Its ``modal_poles`` (one per mode, or none), ``omega_rad_s``, ``zeta``
        and ``num_joints`` are read.

    Returns
    -------
    ModalPoles
        One (ω, ζ) per joint of the scenario's arm.
    """
    if scenario.modal_poles:
        return ModalPoles(tuple(p.omega_rad_s for p in scenario.modal_poles), tuple(p.zeta for p in scenario.modal_poles))
    return ModalPoles.equal(scenario.omega_rad_s, scenario.zeta, n=scenario.num_joints)

def _check_mass_matrix(M) -> np.ndarray:
    M = np.asarray(M, dtype=float)
    if M.ndim < 2 or M.shape[-1] != M.shape[-2]:
        raise ValueError(f"M must be a square matrix (..., n, n), got shape {M.shape}")
    if not math.isfinite(M.sum()):  # one reduction: NaN or inf anywhere makes the sum non-finite
        raise ValueError("M must be finite")
    return M


def modal_decomposition(M):
    """Modal inertias and mode shapes: Sᵀ M S = diag(λ), Sᵀ S = I (eq. 5).

    Parameters
    ----------
    M : array_like, shape (..., n, n)
        Symmetric positive definite mass matrix.

    Returns
    -------
    lam : ndarray, shape (..., n)
        Modal inertias λ_i, increasing.
    S : ndarray, shape (..., n, n)
        Orthonormal mode shapes (columns).

    Raises
    ------
    ValueError
        If M is not positive definite.
    """
    M = _check_mass_matrix(M)
    lam, S = np.linalg.eigh(M)
    if np.any(lam <= 0):
        raise ValueError(f"M must be positive definite; smallest eigenvalue {lam.min():.3g}")
    return lam, S


def equal_pole_gains(M, omega_rad_s: float, zeta: float = 1.0):
    """Joint-space gains with every pole at (ω, ζ), eqs. (10)–(11): ω² M and 2ζω M.

    Parameters
    ----------
    M : array_like, shape (..., n, n)
    omega_rad_s : float
        ω > 0 (rad/s).
    zeta : float
        ζ > 0.

    Returns
    -------
    Kp_joint, Kr_joint : ndarray, shape (..., n, n)
        S Kp Sᵀ (Nm/rad) and S Kr Sᵀ (Nm s/rad).
    """
    # scalar checks by hand: building a ModalPoles here would cost 5x the products
    if not (math.isfinite(omega_rad_s) and omega_rad_s > 0):
        raise ValueError(f"omega_rad_s must be finite and > 0 rad/s, got {omega_rad_s!r}")
    if not (math.isfinite(zeta) and zeta > 0):
        raise ValueError(f"zeta must be finite and > 0, got {zeta!r}")
    M = _check_mass_matrix(M)
    return (omega_rad_s * omega_rad_s) * M, (2.0 * zeta * omega_rad_s) * M


def modal_gains(M, poles: ModalPoles):
    """Joint-space gains S Kp Sᵀ and S Kr Sᵀ for per-mode poles (eqs. 7–9).

    Uses the eigendecomposition of M; see :func:`joint_gains` for the dispatcher
    that takes the equal-pole fast path when it applies.

    Parameters
    ----------
    M : array_like, shape (..., n, n)
    poles : ModalPoles
        n pole pairs, assigned to modes in order of increasing modal inertia.

    Returns
    -------
    Kp_joint, Kr_joint : ndarray, shape (..., n, n)
    """
    M = _check_mass_matrix(M)
    if len(poles) != M.shape[-1]:
        raise ValueError(f"need {M.shape[-1]} modal poles for a {M.shape[-1]}x{M.shape[-1]} M, got {len(poles)}")
    lam, S = modal_decomposition(M)
    w = np.asarray(poles.omega_rad_s)
    z = np.asarray(poles.zeta)
    kp = lam * w * w  # K_p,i = λ_i ω_i²
    kr = 2.0 * lam * z * w  # K_r,i = 2 λ_i ζ_i ω_i
    St = np.swapaxes(S, -1, -2)
    return (S * kp[..., None, :]) @ St, (S * kr[..., None, :]) @ St


def joint_gains(M, poles: ModalPoles):
    """Gains for ``poles``: the eq. (11) fast path if they are all equal, else eq. (9).

    Parameters
    ----------
    M : array_like, shape (..., n, n)
        Mass matrix M(θ) (kg m²).
    poles : ModalPoles
        n pole pairs (:func:`equal_pole_gains` or :func:`modal_gains`).

    Returns
    -------
    Kp_joint, Kr_joint : ndarray, shape (..., n, n)
        S Kp Sᵀ (Nm/rad) and S Kr Sᵀ (Nm s/rad).
    """
    if poles.is_equal:
        return equal_pole_gains(M, poles.omega_rad_s[0], poles.zeta[0])
    return modal_gains(M, poles)


def gains_to_vector(Kp_joint, Kr_joint) -> np.ndarray:
    """Flatten to the layout of the gain ports: the n×2n block [Kp | Kr], row-major.

    With this layout eq. (9) is one product, τ = −G [e; ė] with G the block.

    Parameters
    ----------
    Kp_joint, Kr_joint : array_like, shape (n, n)
        S Kp Sᵀ (Nm/rad) and S Kr Sᵀ (Nm s/rad).

    Returns
    -------
    ndarray, shape (2n²,)
    """
    return np.hstack([np.asarray(Kp_joint), np.asarray(Kr_joint)]).ravel()


def gains_from_vector(g, n_joints: int | None = None):
    """Inverse of :func:`gains_to_vector`: (Kp_joint, Kr_joint), each n×n.

    Parameters
    ----------
    g : array_like, shape (2n²,)
        The flattened block [Kp | Kr].
    n_joints : int, optional
        n; by default the n with 2n² = len(g).  When given, the length must
        match it.

    Returns
    -------
    Kp_joint, Kr_joint : ndarray, shape (n, n)
        Copies, not views of ``g``.

    Raises
    ------
    ValueError
        If ``g`` is not a vector of 2n² entries.
    """
    g = np.asarray(g)
    if n_joints is None:
        size = g.shape[0] if g.ndim == 1 else -1
        n = int(round(math.sqrt(size / 2.0))) if size > 0 else 0
        if n < 1 or 2 * n * n != size:
            raise ValueError(f"gain vector must have 2n² entries for n joints (32 for 4, 98 for 7), got shape {g.shape}")
    else:
        n = int(n_joints)
        if g.shape != (gains_size(n),):
            raise ValueError(f"gain vector must have {gains_size(n)} entries for {n} joints, got shape {g.shape}")
    block = g.reshape(n, 2 * n)
    return block[:, :n].copy(), block[:, n:].copy()


def modal_torque(Kp_joint, Kr_joint, e, e_dot):
    """Eq. (9): τ = −S Kp Sᵀ e − S Kr Sᵀ ė, with the gains already in joint space.

    Works for float and for AutoDiffXd (object) arrays alike.

    Parameters
    ----------
    Kp_joint, Kr_joint : array_like, shape (n, n)
    e : array_like, shape (n,)
        Position error θ − θ_d (rad).
    e_dot : array_like, shape (n,)
        Rate error θ̇ − θ̇_d (rad/s); the desired rate is fed forward.

    Returns
    -------
    tau : ndarray, shape (n,)
        Joint torque (Nm).
    """
    return -(np.dot(Kp_joint, e) + np.dot(Kr_joint, e_dot))
