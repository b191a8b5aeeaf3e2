"""RunMonitor: running maxima of torque, tip error and joint rate just after each gain update."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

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

    counts_updates : bool, optional
        Declare an ``update_count`` input (the GainUpdater's count of updates)
        and fold only at the ticks where it changed.  Elsewhere the gains did
        not jump, the torque is continuous, and the tick is a step end that the
        per-step loggers record anyway, so skipping it loses nothing; in
        ``pitch_angle`` mode most 10 ms checks update nothing, and a fold costs
        a full Python evaluation.

    Input ports
    -----------
    torque (n)         commanded joint torque (Nm)
    measured_state (2n)  [θ, θ̇]
    tip_desired_state (6)  [x_d (m); ẋ_d (m/s)]; only x_d is used
    update_count (1)   only with ``counts_updates``: the gain updates so far

    Output ports
    ------------
    stats (2n + 1)     the running maxima (state output)
    """

    def __init__(self, n_joints: int, tip_fk, update_period_s: float | None = None, counts_updates: bool = False):
        super().__init__()
        self._n = int(n_joints)
        self._fk = tip_fk
        self._tau = self.DeclareVectorInputPort("torque", self._n)
        self._x = self.DeclareVectorInputPort("measured_state", 2 * self._n)
        self._tip_d = self.DeclareVectorInputPort("tip_desired_state", 6)
        self._stats = self.DeclareDiscreteState(BasicVector(run_stats.initial(self._n)))
        self._count = self.DeclareVectorInputPort("update_count", 1) if counts_updates else None
        if counts_updates:
            self._folded_at = self.DeclareDiscreteState(1)  # the update count at the last fold
        self.DeclareStateOutputPort("stats", self._stats)
        if update_period_s is not None:
            self.DeclarePeriodicDiscreteUpdateEvent(update_period_s, update_period_s, self._after_update)
        if self._count is not None:
            # the count after the updater's own initialisation update (Drake applies
            # unrestricted updates before discrete ones, at initialisation too)
            self.DeclareInitializationDiscreteUpdateEvent(self._start_count)

    def _start_count(self, context, discrete_state):
        discrete_state.get_mutable_vector(self._folded_at).SetAtIndex(0, self._count.Eval(context)[0])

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
        if self._count is not None:
            count = self._count.Eval(context)[0]
            if count == context.get_discrete_state(self._folded_at).GetAtIndex(0):
                return EventStatus.DidNothing()  # no jump at this tick: its value is a logged step end
            discrete_state.get_mutable_vector(self._folded_at).SetAtIndex(0, count)
        discrete_state.get_mutable_vector(self._stats).SetFromVector(self._folded(context))
        return EventStatus.Succeeded()

    def fold_final(self, context) -> None:
        """Fold the current (final) sample of ``context`` into the maxima."""
        context.get_mutable_discrete_state(self._stats).SetFromVector(self._folded(context))

    def stats(self, context) -> run_stats.RunStats:
        """The running maxima held in ``context``."""
        return run_stats.unpack(context.get_discrete_state(self._stats).get_value())
