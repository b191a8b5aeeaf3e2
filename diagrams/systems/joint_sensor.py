"""JointSensor: encoder quantisation and seeded noise on the measured state (diagrams.control.sensor_model)."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from diagrams.control.sensor_model import PreparedSensor, measure_prepared, quantize, sample_index, sensor_is_ideal, sensor_period_s


class JointSensor(LeafSystem):
    """The measured state [θ_m; θ̇_m] of :func:`diagrams.control.sensor_model.measure`, sampled every ``period_s``.

    A periodic discrete update at k h (offset 0), and an initialization
    update at t = 0, keep the quantised angle of the last sample (for
    ``rate_source: encoder_difference``) and, with ``hold``, the last measurement.

    ``hold=False`` (under a sampled controller, whose zero-order hold samples
    at the same instants): the output is the measurement of the current input
    with the noise of the current sample, so at t_k it is exactly the k-th
    measurement, with no sample of delay added.  ``hold=True`` (under the
    continuous controller): the output is the k-th measurement held over
    [t_k, t_{k+1}).  Before the initialization update (when the gain updater
    reads its first M(θ)) both give the measurement of the input at t = 0.

    Parameters
    ----------
    config : SensorConfig
    period_s : float
        The sample period h (s).
    n_joints : int
    hold : bool

    Input ports
    -----------
    state (2n)            the plant's true [θ; θ̇]

    Output ports
    ------------
    measured_state (2n)   what the controller and the gain updater see
    """

    def __init__(self, config, period_s: float, n_joints: int, hold: bool = False):
        super().__init__()
        self._h = float(period_s)
        self._n = int(n_joints)
        self._p = PreparedSensor.of(config, self._n)
        self._hold = bool(hold)
        n = self._n
        self._x = self.DeclareVectorInputPort("state", 2 * n)
        # [q(θ) of the last sample (n); the last measurement (2n); initialised flag]
        self._s = self.DeclareDiscreteState(BasicVector(np.zeros(3 * n + 1)))
        self.DeclarePeriodicDiscreteUpdateEvent(self._h, 0.0, self._sample)
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)
        self.DeclareVectorOutputPort(
            "measured_state",
            2 * n,
            self._calc,
            prerequisites_of_calc={self.time_ticket(), self._x.ticket(), self.xd_ticket()},
        )

    @property
    def period_s(self) -> float:
        """The sample period h (s)."""
        return self._h

    def _write(self, context, discrete_state, x, previous_q):
        n = self._n
        s = np.empty(3 * n + 1)
        s[:n] = quantize(x[:n], self._p.delta)
        if self._hold:  # the held measurement; a sampled controller reads the output directly
            s[n : 3 * n] = measure_prepared(x, previous_q, self._p, sample_index(context.get_time(), self._h), self._h)
        else:
            s[n : 3 * n] = 0.0
        s[-1] = 1.0
        discrete_state.get_mutable_vector(self._s).SetFromVector(s)

    def _sample(self, context, discrete_state):
        self._write(context, discrete_state, self._x.Eval(context), context.get_discrete_state(self._s).get_value()[: self._n])

    def _initialize(self, context, discrete_state):
        x = self._x.Eval(context)
        self._write(context, discrete_state, x, quantize(x[: self._n], self._p.delta))

    def _calc(self, context, output):
        s = context.get_discrete_state(self._s).get_value()
        n = self._n
        if self._hold and s[-1] == 1.0:
            output.SetFromVector(s[n : 3 * n])
            return
        x = self._x.Eval(context)
        k = sample_index(context.get_time(), self._h)
        previous = s[:n] if s[-1] == 1.0 else quantize(x[:n], self._p.delta)
        output.SetFromVector(measure_prepared(x, previous, self._p, k, self._h))


def add_sensor(builder, scenario, state_port, n_joints: int):
    """Add the scenario's sensor after the plant's ``state_port``; return the measured-state port.

    An ideal sensor (the default) adds nothing and returns ``state_port``.
    With a continuous controller the sensor holds its measurement over its
    period (see the module notes and :class:`~diagrams.systems.joint_sensor.JointSensor`).

    Parameters
    ----------
    builder : DiagramBuilder
        Receives the sensor, named ``joint_sensor``.
    scenario : diagrams.config.scenario.Scenario
        Its ``sensor`` and ``controller.rate_hz`` are read; the period is
        :func:`~diagrams.control.sensor_model.sensor_period_s`.
    state_port : OutputPort
        The plant's true [θ; θ̇] (2n).
    n_joints : int
        n.

    Returns
    -------
    OutputPort
        The measured [θ_m; θ̇_m] (2n).
    """
    if sensor_is_ideal(scenario.sensor):
        return state_port
    h = sensor_period_s(scenario)
    hold = scenario.controller.rate_hz is None
    sensor = builder.AddNamedSystem("joint_sensor", JointSensor(scenario.sensor, h, n_joints, hold=hold))
    builder.Connect(state_port, sensor.get_input_port())
    return sensor.get_output_port()
