"""The tip's response to a constant force: eq. (12) checked by simulation of the held loop.

A force F is applied at the tip of the arm held at q by the modal controller
(:func:`diagrams.simulation.held_pose.add_held_setpoint_loop`); the settled
deflection is compared with the linearised Δx = K⁻¹F of the Cartesian stiffness
(:func:`diagrams.control.stiffness.cartesian_stiffness`, eq. 13).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource, LogVectorOutput

from diagrams.arm.dynamics import mass_matrix
from diagrams.arm.kinematics import forward_kinematics
from diagrams.arm.model import tip_frame
from diagrams.control.modal import ModalPoles, gains_to_vector
from diagrams.control.poles import as_joint_gains, check_configuration, check_payload_mass, set_at_rest
from diagrams.control.stiffness import cartesian_stiffness
from diagrams.simulation.held_pose import add_held_setpoint_loop

__all__ = ["TipForceResponse", "tip_force_response"]


@dataclass
class TipForceResponse:
    """The tip's response to a constant force at a held set-point.

    Attributes
    ----------
    t : ndarray, (k,)
        s.
    deflection_m : ndarray, (k, 3)
        FK(q(t)) − FK(q0).
    predicted_m : ndarray, (3,)
        K⁻¹ F from eq. (13).
    force_N : ndarray, (3,)
        Applied to the tip, world frame.
    tolerance : float
        Relative error defining "settled".
    settling_time_s : float
        The first time after which |Δx(t) − K⁻¹F| ≤ tolerance · |K⁻¹F| holds
        for every later sample (inf if it never does).
    final_relative_error : float
        |Δx(t_end) − K⁻¹F| / |K⁻¹F|.
    """

    t: np.ndarray
    deflection_m: np.ndarray
    predicted_m: np.ndarray
    force_N: np.ndarray
    tolerance: float
    settling_time_s: float
    final_relative_error: float


def tip_force_response(
    q,
    force_N,
    poles: ModalPoles | None = None,
    sim_time_s: float = 10.0,
    payload_mass_kg: float = 0.0,
    tolerance: float = 1e-3,
    accuracy: float = 1e-11,
    log_period_s: float = 0.01,
) -> TipForceResponse:
    """Simulate a constant tip force on the arm held at q with gains frozen at q.

    The diagram: the continuous plant starting at rest at q, the
    ModalController with the set-point [q, 0] and the gains (eq. 9 or 11 at q)
    from ``ConstantVectorSource``, and a constant ``ExternallyAppliedSpatialForce``
    at the tip frame on the plant's ``applied_spatial_force`` input.

    Parameters
    ----------
    q : array_like, shape (4,)
        Set-point (rad), away from singularities.
    force_N : array_like, shape (3,)
        Force applied to the tip (N), world frame.  Keep it small: the
        stiffness is the linearisation of the steady state.  The equilibrium
        G Δθ = J(q0 + Δθ)ᵀ F and the deflection FK(q0 + Δθ) − FK(q0) differ
        from their linear forms by terms of order |Δθ|² (relative error of
        order |Δθ|), so a 1e-3 relative check needs |Δθ| well under 1e-3 rad.
    poles : ModalPoles, optional
        Default: all at ω = 2.4 rad/s, ζ = 1.
    sim_time_s : float
        Simulated time (s).
    payload_mass_kg : float
        Payload of the plant and of the controller's model (kg).
    tolerance : float
        Relative error that counts as settled.
    accuracy : float
        Integrator accuracy (runge_kutta5 with error control); it must be far
        below ``tolerance`` times the deflection.
    log_period_s : float

    Returns
    -------
    TipForceResponse
    """


    q = check_configuration(q)
    poles = ModalPoles.equal(2.4, 1.0) if poles is None else poles
    F = np.asarray(force_N, dtype=float)
    if F.shape != (3,) or not np.all(np.isfinite(F)):
        raise ValueError(f"force_N must be 3 finite components (N), got {F.tolist()}")
    for name, v in (("sim_time_s", sim_time_s), ("tolerance", tolerance), ("accuracy", accuracy), ("log_period_s", log_period_s)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be finite and > 0, got {v!r}")
    payload_mass_kg = check_payload_mass(payload_mass_kg)
    K = cartesian_stiffness(q, poles, payload_mass_kg)
    predicted = np.linalg.solve(K, F)
    if not np.any(F):
        raise ValueError("force_N must not be zero: the relative error is undefined")

    builder = DiagramBuilder()
    g = gains_to_vector(*as_joint_gains(poles, mass_matrix(q, payload_mass_kg)))
    plant, _ = add_held_setpoint_loop(builder, q, g)
    frame = tip_frame(plant)
    push = ExternallyAppliedSpatialForce()
    push.body_index = frame.body().index()
    push.p_BoBq_B = frame.GetFixedPoseInBodyFrame().translation()
    push.F_Bq_W = SpatialForce(np.zeros(3), F)
    source = builder.AddNamedSystem("tip_force", ConstantValueSource(AbstractValue.Make([push])))
    builder.Connect(source.get_output_port(), plant.get_applied_spatial_force_input_port())
    logger = LogVectorOutput(plant.get_state_output_port(), builder, log_period_s)
    diagram = builder.Build()

    context = diagram.CreateDefaultContext()
    set_at_rest(plant, context, q, payload_mass_kg)
    simulator = Simulator(diagram, context)
    ApplySimulatorConfig(
        SimulatorConfig(integration_scheme="runge_kutta5", max_step_size=0.05, accuracy=accuracy, use_error_control=True),
        simulator,
    )
    simulator.AdvanceTo(sim_time_s)
    log = logger.FindLog(context)
    t = log.sample_times()
    qs = log.data()[:4].T
    deflection = forward_kinematics(qs) - forward_kinematics(q)
    err = np.linalg.norm(deflection - predicted, axis=1) / np.linalg.norm(predicted)
    outside = np.flatnonzero(err > tolerance)
    if outside.size == 0:
        settle = float(t[0])
    elif outside[-1] == len(t) - 1:
        settle = math.inf
    else:
        settle = float(t[outside[-1] + 1])
    return TipForceResponse(t, deflection, predicted, F, float(tolerance), settle, float(err[-1]))


# --------------------------------------------------------------------------- #
# Ellipsoids along the paper's path
# --------------------------------------------------------------------------- #
