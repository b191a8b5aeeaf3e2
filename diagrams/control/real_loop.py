"""The realistic loop between the controller and the joints: sampling, delay and drives.

The paper's loop is continuous and its actuators ideal; it names what that
leaves out ("the control must be implemented on actuator/drive subsystems
which contain their own dynamics"; time delays).  :func:`add_actuation_chain`
puts, between the commanded torque and the plant's actuation input, in order:

1. **a digital controller** (``controller.rate_hz``): a ``ZeroOrderHold``
   samples the commanded torque, which is computed from the current state,
   reference and held gains, so this is a controller that samples its inputs
   at k/rate and holds its output until the next sample;
2. **a computation delay** (``controller.delay_samples`` = d > 0): the hold
   is then a ``DiscreteTimeDelay`` of d samples, which samples at k/rate and
   outputs what it sampled d samples before (zero before the first d);
3. **a drive** (``motor.model: first_order``): a ``FirstOrderLowPassFilter``
   of time constant 1/(2π ``motor.bandwidth_hz``) on every joint, the torque
   lag of a current-controlled motor.
   Or (``motor.model: dc``) a geared DC motor with a PI current loop and its
   back-EMF (:mod:`diagrams.control.dc_motor`, a ``LinearSystem`` fed the plant's state).

The 200 Nm saturation acts on the drive's output: the plant clamps its
actuation input to the joints' effort limits (see :mod:`diagrams.arm.model`).
All three are Drake's C++ primitives; nothing here calls Python during a run.
The defaults add nothing, so the paper's runs are unchanged.
"""

from __future__ import annotations

import math
from diagrams.control.dc_motor import add_dc_drive

__all__ = ["add_actuation_chain", "drive_time_constant_s", "gain_update_torque_steps", "sample_period_s_of"]


def drive_time_constant_s(bandwidth_hz: float) -> float:
    """Time constant (s) of a first-order drive of bandwidth ``bandwidth_hz``: 1/(2π f).

    Parameters
    ----------
    bandwidth_hz : float
        f (Hz), finite and > 0.

    Raises
    ------
    ValueError
        A bandwidth that is not finite and > 0.
    """
    if not (math.isfinite(bandwidth_hz) and bandwidth_hz > 0):
        raise ValueError(f"drive bandwidth must be finite and > 0 Hz, got {bandwidth_hz!r}")
    return 1.0 / (2.0 * math.pi * bandwidth_hz)


def sample_period_s_of(rate_hz: float) -> float:
    """Sample period (s) of a controller running at ``rate_hz``.

    Parameters
    ----------
    rate_hz : float
        The controller's rate (Hz), finite and > 0.

    Raises
    ------
    ValueError
        A rate that is not finite and > 0.
    """
    if not (math.isfinite(rate_hz) and rate_hz > 0):
        raise ValueError(f"controller rate must be finite and > 0 Hz, got {rate_hz!r}")
    return 1.0 / rate_hz


def add_actuation_chain(builder, scenario, commanded_port, n_joints: int, state_port=None):
    """Add the sampler, delay and drive of ``scenario`` after ``commanded_port``.

    Parameters
    ----------
    builder : DiagramBuilder
        Receives the systems (``controller_sampler``, ``joint_drives`` or the
        dc drive's).
    scenario : diagrams.config.scenario.Scenario
        Its ``controller`` (``rate_hz``, ``delay_samples``) and ``motor``
        (``model``, ``bandwidth_hz``, ``dc``) are read.
    commanded_port : OutputPort
        The controller's commanded torque (Nm), size ``n_joints``.
    n_joints : int
        The number of joints.
    state_port : OutputPort, optional
        The plant's [θ; θ̇]; needed by the dc drive's back-EMF.

    Returns
    -------
    port
        The output port to connect to the plant's actuation input (the
        ``commanded_port`` itself when the scenario asks for none of them).

    Raises
    ------
    ValueError
        A dc drive without ``state_port``, or a rate or bandwidth that is not
        finite and > 0.
    """
    from pydrake.systems.primitives import DiscreteTimeDelay, FirstOrderLowPassFilter, ZeroOrderHold

    port = commanded_port
    c, m = scenario.controller, scenario.motor
    if c.rate_hz is not None:
        h = sample_period_s_of(c.rate_hz)
        if c.delay_samples > 0:
            # samples and holds by itself; after a ZOH it would add a sample of delay,
            # since both update at the same instants from the values before them
            sampler = DiscreteTimeDelay(h, int(c.delay_samples), n_joints)
        else:
            sampler = ZeroOrderHold(h, n_joints)
        sampler = builder.AddNamedSystem("controller_sampler", sampler)
        builder.Connect(port, sampler.get_input_port())
        port = sampler.get_output_port()
    if m.model == "first_order":
        drive = builder.AddNamedSystem("joint_drives", FirstOrderLowPassFilter(drive_time_constant_s(m.bandwidth_hz), n_joints))
        builder.Connect(port, drive.get_input_port())
        port = drive.get_output_port()
    elif m.model == "dc":

        if state_port is None:
            raise ValueError("the dc drive needs the plant's state port (its back-EMF reads θ̇)")
        port = add_dc_drive(builder, m.dc, port, state_port, n_joints)
    return port


def gain_update_torque_steps(result, window_s: float = 0.01):
    """The change of the applied torque across each gain update (Nm), per update.

    For each update instant t_k after the first, |τ_applied(t_k + window) −
    τ_applied(t_k)| is read from the logged samples (the left value at t_k is
    the sample at t_k, logged before the update acts).  Without a drive this
    is the jump of eq. (9) when the held gains change (plus ``window`` of
    smooth drift); a drive smooths the jump over its time constant, which is
    what the paper expects ("the dynamics of the joint motor will smooth these
    jumps").

    Parameters
    ----------
    result : SimulationResult
        A run with its ``t``, ``tau_applied`` and ``gain_update_times``.
    window_s : float
        How long after each update the second sample is read (s).

    Returns
    -------
    ndarray, shape (k, n)
        One row per update after the first that falls on a logged sample and
        whose window ends inside the log.
    """
    import numpy as np

    t = np.asarray(result.t)
    tau = np.asarray(result.tau_applied)
    steps = []
    for tk in np.asarray(result.gain_update_times)[1:]:
        i = int(np.searchsorted(t, tk - 1e-9))
        j = int(np.searchsorted(t, tk + window_s - 1e-9))
        if i < len(t) and j < len(t) and abs(t[i] - tk) < 1e-9:
            steps.append(np.abs(tau[j] - tau[i]))
    return np.array(steps).reshape(-1, tau.shape[1])
