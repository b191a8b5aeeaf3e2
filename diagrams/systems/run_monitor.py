"""RunMonitor: running maxima of torque, tip error and joint rate just after each gain update."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from diagrams.analysis import run_stats


class RunMonitor(LeafSystem):
    """Folds the instants just after each gain update into running maxima (:mod:`diagrams.analysis.run_stats`).

    The torque is continuous except where the held gains jump, so its supremum
    over a run is the largest of the one-sided values at every step.  The ends
    of the steps (at an update, the value with the old gains) are logged by C++
    per-step loggers; what no step end shows is the value with the *new*
    gains at the update instant.  A periodic discrete update at the gain
    updater's ticks samples exactly that: Drake applies the updater's
    unrestricted update before discrete updates at the same instant.  Only
    these ticks call Python.  :meth:`fold_final` folds in the final context.

    Parameters
    ----------
    n_joints : int
    update_period_s : float, optional
        Period of the instants where the inputs may jump (the GainUpdater's
        ticks, with offset equal to the period, as it declares them).
    tip_fk : callable(q: list of float) -> sequence of 3 floats
        Tip position from joint angles (for the positioning arm the closed form
        of eq. 1, :func:`diagrams.arm.kinematics.forward_kinematics_point`).

    Input ports
    -----------
    torque (n)         commanded joint torque (Nm)
    measured_state (2n)  [θ, θ̇]
    tip_desired_state (6)  [x_d (m); ẋ_d (m/s)]; only x_d is used

    Output ports
    ------------
    stats (2n + 1)     the running maxima (state output)
    """

    def __init__(self, n_joints: int, tip_fk, update_period_s: float | None = None):
        super().__init__()
        self._n = int(n_joints)
        self._fk = tip_fk
        self._tau = self.DeclareVectorInputPort("torque", self._n)
        self._x = self.DeclareVectorInputPort("measured_state", 2 * self._n)
        self._tip_d = self.DeclareVectorInputPort("tip_desired_state", 6)
        self._stats = self.DeclareDiscreteState(BasicVector(run_stats.initial(self._n)))
        self.DeclareStateOutputPort("stats", self._stats)
        if update_period_s is not None:
            self.DeclarePeriodicDiscreteUpdateEvent(update_period_s, update_period_s, self._after_update)

    def _folded(self, context) -> np.ndarray:
        x = self._x.Eval(context).tolist()
        q, v = x[: self._n], x[self._n :]
        return run_stats.fold(
            context.get_discrete_state(self._stats).get_value().tolist(),
            self._tau.Eval(context).tolist(),
            q,
            v,
            self._fk(q),
            self._tip_d.Eval(context).tolist()[:3],
        )

    def _after_update(self, context, discrete_state):
        discrete_state.get_mutable_vector(self._stats).SetFromVector(self._folded(context))

    def fold_final(self, context) -> None:
        """Fold the current (final) sample of ``context`` into the maxima."""
        context.get_mutable_discrete_state(self._stats).SetFromVector(self._folded(context))

    def stats(self, context) -> run_stats.RunStats:
        """The running maxima held in ``context``."""
        return run_stats.unpack(context.get_discrete_state(self._stats).get_value())
