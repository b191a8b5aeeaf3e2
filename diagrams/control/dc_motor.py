"""A geared DC joint motor with a PI current loop (``motor.model: dc``).

Each joint is driven through a gear of ratio N by a motor of armature
inductance L, resistance R, torque constant k_t and back-EMF constant k_e.
The drive turns the commanded joint torque τ* into a current command
i* = τ* / (N k_t), and a PI current loop sets the armature voltage::

    V     = K_p (i* − i) + K_i ∫ (i* − i) dt
    L di/dt = V − R i − k_e N θ̇            (the motor turns at N θ̇)
    τ     = N k_t i                          (joint torque; the plant clamps it to 200 Nm)

The loop's zero is put on the armature pole, K_p = L ω_c, K_i = R ω_c with
ω_c = 2π ``current_bandwidth_hz`` (:func:`current_loop_gains`), so that

    τ(s) = ω_c / (s + ω_c) τ*(s)  −  N² k_t k_e s / ((L s + R)(s + ω_c)) · s θ(s)

(:func:`torque_transfer_functions`): the command is followed with a first-order
lag of bandwidth ``current_bandwidth_hz`` -- the same as ``first_order`` at
that bandwidth, so :mod:`diagrams.control.loop_margins` models a dc drive with
``drive_bandwidth_hz = current_bandwidth_hz`` -- and the back-EMF adds a torque
that vanishes at rest and in steady motion (the integrator rejects it) and acts
like an extra inertia N² k_t k_e / (R ω_c) at low frequency (0.064 kg m² with
the defaults, against 7 to 66 kg m² of arm inertia).  There is no voltage or
current limit.

Rotor inertia
-------------
The rotor's inertia J_m turns N times faster than the joint, so the joint sees
N² J_m added to the diagonal of its mass matrix.  It is given to the plant
as Drake's reflected inertia: :func:`set_reflected_inertia` sets every joint
actuator's ``default_rotor_inertia`` (J_m) and ``default_gear_ratio`` (N),
which ``MultibodyPlant`` adds as N² J_m to M(θ) (and so to its dynamics).  With
``model_rotor_inertia: true`` (default) the controller's model has it too, so
the modal decoupling of eqs. 5-11 stays exact.

Defaults
--------
A 200 Nm space joint is usually a frameless brushless motor of a few Nm into
a harmonic drive of ratio 50-160 (e.g. the joints of the SSRMS and of
Canadarm-class arms).  Taking N = 100 sets the motor's peak torque to 2 Nm, met
with k_t = 0.2 Nm/A at 10 A; catalogue frameless motors of that size
(Kollmorgen KBM-25, Moog DB-series) have R ≈ 1 Ω, L ≈ 1 mH (electrical time
constant 1 ms) and J_m ≈ 1e-4 kg m² (reflected: 1 kg m²).  k_e = k_t in SI
units for an ideal motor.  Current loops of such drives are closed at 1-5 kHz
of sampling, with 0.5-2 kHz of bandwidth; 1 kHz is taken.

All of it is one ``LinearSystem`` (C++) per diagram, fed by a ``Multiplexer``
of [τ*; θ; θ̇]; nothing calls Python during a run.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "add_dc_drive",
    "check_dc_motor",
    "current_loop_gains",
    "dc_drive_matrices",
    "reflected_inertia_kg_m2",
    "set_reflected_inertia",
    "torque_transfer_functions",
]

#: Allowed ranges of the dc drive's parameters: (lo, hi, unit, lo is open).
DC_RANGES = {
    "inductance_H": (1e-6, 1.0, "H", False),
    "resistance_ohm": (1e-3, 100.0, "Ω", False),
    "torque_constant_Nm_A": (1e-3, 10.0, "Nm/A", False),
    "back_emf_V_s_rad": (0.0, 10.0, "V s/rad", False),
    "gear_ratio": (1.0, 1e4, "", False),
    "rotor_inertia_kg_m2": (0.0, 1.0, "kg m²", False),
    "current_bandwidth_hz": (1.0, 1e5, "Hz", False),
}


def check_dc_motor(config, where: str = "motor.dc") -> None:
    """Raise a one-line ValueError naming the first out-of-range parameter of ``config``.

    Parameters
    ----------
    config : diagrams.config.scenario.DcMotorConfig
        The drive's parameters (``motor.dc``).
    where : str
        The scenario key the message names the fields under.

    Raises
    ------
    ValueError
        A parameter outside its range in :data:`DC_RANGES`.
    """
    for name, (lo, hi, unit, _) in DC_RANGES.items():
        value = getattr(config, name)
        unit = f" {unit}" if unit else ""
        if not (math.isfinite(value) and lo <= value <= hi):
            raise ValueError(f"scenario field '{where}.{name}' must be in [{lo:g}, {hi:g}]{unit}, got {value!r}")


def current_loop_gains(config) -> tuple[float, float]:
    """(K_p in V/A, K_i in V/(A s)) of the PI current loop: L ω_c and R ω_c, ω_c = 2π f_c.

    The zero K_i / K_p = R / L cancels the armature pole, leaving the
    current's closed loop ω_c / (s + ω_c).

    Parameters
    ----------
    config : diagrams.config.scenario.DcMotorConfig
        The drive's parameters (``motor.dc``).
    """
    wc = 2.0 * math.pi * config.current_bandwidth_hz
    return config.inductance_H * wc, config.resistance_ohm * wc


def reflected_inertia_kg_m2(config) -> float:
    """The rotor inertia seen at the joint: N² J_m (kg m²).

    Parameters
    ----------
    config : diagrams.config.scenario.DcMotorConfig
        The drive's parameters (``motor.dc``).
    """
    return config.gear_ratio**2 * config.rotor_inertia_kg_m2


def dc_drive_matrices(config, n_joints: int):
    """(A, B, C, D) of the drives of ``n_joints`` joints.

    State [i (n, A); z (n, A s) = ∫ (i* − i) dt], input [τ* (n, Nm); θ (n); θ̇ (n)]
    (the plant's state), output the joint torque τ = N k_t i (n, Nm).

    Parameters
    ----------
    config : diagrams.config.scenario.DcMotorConfig
        The drive's parameters (``motor.dc``).
    n_joints : int
        n, the number of joints; every joint gets the same drive.

    Returns
    -------
    A, B, C, D : ndarray
        Shapes (2n, 2n), (2n, 3n), (n, 2n) and (n, 3n).
    """
    n = int(n_joints)
    L, R, kt, ke, N = (config.inductance_H, config.resistance_ohm, config.torque_constant_Nm_A, config.back_emf_V_s_rad, config.gear_ratio)
    kp, ki = current_loop_gains(config)
    I, Z = np.eye(n), np.zeros((n, n))
    # L di/dt = kp (τ*/(N kt) − i) + ki z − R i − ke N θ̇ ;  dz/dt = τ*/(N kt) − i
    A = np.block([[-(kp + R) / L * I, ki / L * I], [-I, Z]])
    B = np.block([[kp / (L * N * kt) * I, Z, -ke * N / L * I], [I / (N * kt), Z, Z]])
    C = np.hstack([N * kt * I, Z])
    D = np.zeros((n, 3 * n))
    return A, B, C, D


def torque_transfer_functions(config):
    """Python-control transfer functions of one joint's drive: (τ/τ*, τ/θ̇).

    Built from the loop's parts, not from the simplified form: the armature
    P(s) = 1 / (L s + R), the PI C(s) = K_p + K_i / s, so that
    i = C P / (1 + C P) · i* − k_e N P / (1 + C P) · θ̇, and τ = N k_t i.

    Parameters
    ----------
    config : diagrams.config.scenario.DcMotorConfig
        The drive's parameters (``motor.dc``).

    Returns
    -------
    command, back_emf : control.TransferFunction
        τ/τ* and τ/θ̇ (Nm per rad/s), each reduced with ``minreal``.
    """
    import control as ct

    L, R, kt, ke, N = (config.inductance_H, config.resistance_ohm, config.torque_constant_Nm_A, config.back_emf_V_s_rad, config.gear_ratio)
    kp, ki = current_loop_gains(config)
    P = ct.tf([1.0], [L, R])
    Cpi = ct.tf([kp, ki], [1.0, 0.0])
    command = ct.minreal(ct.feedback(Cpi * P, 1), verbose=False)  # i / i*; × N kt / (N kt) = τ / τ*
    back_emf = ct.minreal(-N * kt * ke * N * ct.feedback(P, Cpi), verbose=False)  # τ / θ̇
    return command, back_emf


def set_reflected_inertia(plant, config) -> None:
    """Give every joint actuator of ``plant`` the rotor inertia J_m and gear ratio N (default parameters).

    ``MultibodyPlant`` adds N² J_m to the diagonal of M(θ) for contexts
    created afterwards.

    Parameters
    ----------
    plant : MultibodyPlant
        Its joint actuators are changed in place.
    config : diagrams.config.scenario.DcMotorConfig
        The drive's parameters (``motor.dc``).
    """
    from pydrake.multibody.tree import JointActuatorIndex

    for i in range(plant.num_actuators()):
        actuator = plant.get_joint_actuator(JointActuatorIndex(i))
        actuator.set_default_rotor_inertia(float(config.rotor_inertia_kg_m2))
        actuator.set_default_gear_ratio(float(config.gear_ratio))


def add_dc_drive(builder, config, torque_port, state_port, n_joints: int):
    """Add the dc drives between ``torque_port`` (τ*) and the returned joint-torque port.

    Parameters
    ----------
    builder : DiagramBuilder
        Receives a ``Multiplexer`` (``dc_drive_inputs``) and the drives'
        ``LinearSystem`` (``dc_drives``).
    config : diagrams.config.scenario.DcMotorConfig
        The drive's parameters (``motor.dc``).
    torque_port : OutputPort
        The commanded joint torques τ* (Nm), size n.
    state_port : OutputPort
        The plant's [θ; θ̇] (the back-EMF reads θ̇), size 2n.
    n_joints : int
        n, the number of joints.

    Returns
    -------
    OutputPort
        The joint torques τ (Nm) to apply to the plant.
    """
    from pydrake.systems.primitives import LinearSystem, Multiplexer

    n = int(n_joints)
    mux = builder.AddNamedSystem("dc_drive_inputs", Multiplexer([n, 2 * n]))
    builder.Connect(torque_port, mux.get_input_port(0))
    builder.Connect(state_port, mux.get_input_port(1))
    drive = builder.AddNamedSystem("dc_drives", LinearSystem(*dc_drive_matrices(config, n)))
    builder.Connect(mux.get_output_port(), drive.get_input_port())
    return drive.get_output_port()
