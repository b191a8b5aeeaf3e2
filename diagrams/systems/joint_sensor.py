"""JointSensor: encoder quantisation and seeded noise on the measured state (diagrams.control.sensor_model)."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from diagrams.control.sensor_model import _measure, _Prepared, _quantize, sample_index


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
        self._p = _Prepared.of(config, self._n)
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
        return self._h

    def _write(self, context, discrete_state, x, previous_q):
        n = self._n
        s = np.empty(3 * n + 1)
        s[:n] = _quantize(x[:n], self._p.delta)
        if self._hold:  # the held measurement; a sampled controller reads the output directly
            s[n : 3 * n] = _measure(x, previous_q, self._p, sample_index(context.get_time(), self._h), self._h)
        else:
            s[n : 3 * n] = 0.0
        s[-1] = 1.0
        discrete_state.get_mutable_vector(self._s).SetFromVector(s)

    def _sample(self, context, discrete_state):
        self._write(context, discrete_state, self._x.Eval(context), context.get_discrete_state(self._s).get_value()[: self._n])

    def _initialize(self, context, discrete_state):
        x = self._x.Eval(context)
        self._write(context, discrete_state, x, _quantize(x[: self._n], self._p.delta))

    def _calc(self, context, output):
        s = context.get_discrete_state(self._s).get_value()
        n = self._n
        if self._hold and s[-1] == 1.0:
            output.SetFromVector(s[n : 3 * n])
            return
        x = self._x.Eval(context)
        k = sample_index(context.get_time(), self._h)
        previous = s[:n] if s[-1] == 1.0 else _quantize(x[:n], self._p.delta)
        output.SetFromVector(_measure(x, previous, self._p, k, self._h))
