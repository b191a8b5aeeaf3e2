"""Joint friction F(θ, θ̇) of the simulated arm: viscous and smoothed Coulomb.

The paper's dynamics M θ̈ + C θ̇ + F(θ, θ̇) = τ carry a friction term F that
its simulations leave out.  A scenario's ``friction`` puts one in the
simulated plant, per joint i::

    F_i(θ̇) = b_i θ̇_i + F_c,i tanh(θ̇_i / v_s)

with the viscous coefficient b_i (Nm·s/rad), the Coulomb level F_c,i (Nm) and
the smoothing velocity v_s (rad/s) of the sign: |tanh(θ̇/v_s) − sign θ̇| <
0.1 % once |θ̇| > 4 v_s.  :class:`JointFriction` outputs −F on the plant's
``applied_generalized_force`` input, not on its actuation input, so the
200 Nm clamp still acts on the drive's output alone.  The controller does not
model friction.

What a Coulomb term does to the steady state
--------------------------------------------
At rest the plant balances the controller's torque (eq. 9, with the held
gains G = S Kp Sᵀ, G = ω² M for equal poles, eq. 11) against friction:
G (θ_d − θ) = F(θ̇ → 0).  A joint that stalls while still moving towards its
set-point from one side stops where the controller's torque has fallen to the
friction level, so the steady error is e = θ_d − θ = G⁻¹ τ_f with τ_f,i =
F_c,i sign(θ̇_i) on the stalled joints: the friction torque "divided by" the
joint-space position gain G (not by a diagonal Kp: G couples the joints, so a
friction torque on one joint leaves an error on all of them).  With the
smoothed sign the stall is not exact: the joint creeps on at about
v_s atanh(|(G e)_i| / F_c,i), so v_s sets how long the stall lasts.

Stiffness: near θ̇ = 0 the smoothed term is a damper of F_c/v_s; an explicit
error-controlled integrator then takes steps of about 2.5 m / (F_c/v_s),
with m the joint's inertia, while a joint is stalled.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import LeafSystem

__all__ = ["DEFAULT_SMOOTHING_VELOCITY_RAD_S", "JointFriction", "add_joint_friction", "friction_torque", "per_joint"]

#: Default smoothing velocity v_s of the Coulomb sign (rad/s).
DEFAULT_SMOOTHING_VELOCITY_RAD_S = 1.0e-4


def per_joint(values, n: int, name: str) -> np.ndarray:
    """One value for every joint (a number or a 1-list) or ``n`` values, each finite and ≥ 0.

    Parameters
    ----------
    values : float or array_like
        One value, or one per joint.
    n : int
        The number of joints.
    name : str
        The scenario field, for the message.

    Returns
    -------
    ndarray, shape (n,)

    Raises
    ------
    ValueError
        Neither one nor ``n`` values, or a value that is not finite and ≥ 0.
    """
    v = np.atleast_1d(np.asarray(values, dtype=float)).ravel()
    if v.size == 1:
        v = np.full(n, float(v[0]))
    if v.size != n or not np.all(np.isfinite(v)) or np.any(v < 0):
        raise ValueError(
            f"scenario field '{name}' must be one number or {n} numbers (one per joint), each finite and >= 0, "
            f"got {np.ravel(values).tolist()!r}"
        )
    return v


def friction_torque(v, viscous_Nm_s_rad, coulomb_Nm, smoothing_velocity_rad_s: float) -> np.ndarray:
    """F(θ̇) = b θ̇ + F_c tanh(θ̇ / v_s), per joint (Nm): the torque friction takes from the joints.

    Parameters
    ----------
    v : array_like, shape (..., n)
        Joint rates θ̇ (rad/s).
    viscous_Nm_s_rad, coulomb_Nm : array_like, shape (n,)
        b and F_c per joint.
    smoothing_velocity_rad_s : float
        v_s > 0.
    """
    if not (math.isfinite(smoothing_velocity_rad_s) and smoothing_velocity_rad_s > 0):
        raise ValueError(f"friction smoothing velocity must be finite and > 0 rad/s, got {smoothing_velocity_rad_s!r}")
    v = np.asarray(v, float)
    return np.asarray(viscous_Nm_s_rad, float) * v + np.asarray(coulomb_Nm, float) * np.tanh(v / smoothing_velocity_rad_s)


class JointFriction(LeafSystem):
    """−F(θ̇) of :func:`friction_torque` as generalized forces.

    Input ``state`` [θ; θ̇] (2n, the plant's state); output
    ``generalized_force`` (n, Nm), for the plant's
    ``applied_generalized_force`` input.

    Parameters
    ----------
    viscous_Nm_s_rad, coulomb_Nm : array_like, shape (n,)
        b (Nm·s/rad) and F_c (Nm) per joint; n is their length.
    smoothing_velocity_rad_s : float
        v_s > 0 (rad/s), default :data:`DEFAULT_SMOOTHING_VELOCITY_RAD_S`.

    Raises
    ------
    ValueError
        A ``smoothing_velocity_rad_s`` that is not finite and > 0.
    """

    def __init__(self, viscous_Nm_s_rad, coulomb_Nm, smoothing_velocity_rad_s: float = DEFAULT_SMOOTHING_VELOCITY_RAD_S):
        super().__init__()
        self._b = np.asarray(viscous_Nm_s_rad, float).copy()
        self._fc = np.asarray(coulomb_Nm, float).copy()
        self._vs = float(smoothing_velocity_rad_s)
        friction_torque(np.zeros_like(self._b), self._b, self._fc, self._vs)  # checks v_s
        n = self._b.size
        self._n = n
        self.DeclareVectorInputPort("state", 2 * n)
        self.DeclareVectorOutputPort("generalized_force", n, self._calc, prerequisites_of_calc={self.all_input_ports_ticket()})

    def _calc(self, context, output):
        v = self.get_input_port(0).Eval(context)[self._n :]
        output.SetFromVector(-friction_torque(v, self._b, self._fc, self._vs))


def add_joint_friction(builder, plant, config) -> JointFriction:
    """Add a :class:`JointFriction` of ``config`` (a :class:`~diagrams.config.scenario.FrictionConfig`)
    between ``plant``'s state output and its ``applied_generalized_force`` input.

    Parameters
    ----------
    builder : DiagramBuilder
        Receives the system, named ``joint_friction``.
    plant : MultibodyPlant
        The simulated plant; its number of velocities is the number of joints.
    config : diagrams.config.scenario.FrictionConfig
        b and F_c (one value or one per joint) and v_s.

    Returns
    -------
    JointFriction

    Raises
    ------
    ValueError
        As for :func:`per_joint` and :class:`JointFriction`.
    """
    n = plant.num_velocities()
    friction = builder.AddNamedSystem(
        "joint_friction",
        JointFriction(
            per_joint(config.viscous_Nm_s_rad, n, "friction.viscous_Nm_s_rad"),
            per_joint(config.coulomb_Nm, n, "friction.coulomb_Nm"),
            config.smoothing_velocity_rad_s,
        ),
    )
    builder.Connect(plant.get_state_output_port(), friction.get_input_port(0))
    builder.Connect(friction.get_output_port(0), plant.get_applied_generalized_force_input_port())
    return friction
