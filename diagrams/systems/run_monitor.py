"""RunMonitor: running maxima of torque, tip error and joint rate at instants that only Python sees."""

from __future__ import annotations

from pydrake.systems.framework import BasicVector, LeafSystem

from diagrams.monitoring import run_stats


class RunMonitor(LeafSystem):
    """Holds running maxima (:mod:`diagrams.monitoring.run_stats`) folded in at instants chosen by Python.

    The summary's maxima are taken over every integrator step
    (:mod:`diagrams.simulation.diagram`, module notes): C++ per-step loggers record
    each step's end, and the GainUpdater records the torque just after each
    of its updates, where it jumps.  What neither shows is the rest of a
    change made from Python between two ``AdvanceTo`` calls, such as a task's
    payload and gain change at a segment boundary (:mod:`diagrams.planning.task_path`),
    and the final context.  :meth:`fold_final` folds such an instant into the maxima
    held here; nothing in this system runs during a step.

    Parameters
    ----------
    n_joints : int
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

    def __init__(self, n_joints: int, tip_fk):
        super().__init__()
        self._n = int(n_joints)
        self._fk = tip_fk
        self._tau = self.DeclareVectorInputPort("torque", self._n)
        self._x = self.DeclareVectorInputPort("measured_state", 2 * self._n)
        self._tip_d = self.DeclareVectorInputPort("tip_desired_state", 6)
        self._stats = self.DeclareDiscreteState(BasicVector(run_stats.initial(self._n)))
        self.DeclareStateOutputPort("stats", self._stats)

    def _folded(self, context) -> list:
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

    def fold_final(self, context) -> None:
        """Fold the current sample of ``context`` (the final one, or a boundary's) into the maxima.

        Parameters
        ----------
        context : Context
            The monitor's own context (``GetMyMutableContextFromRoot``),
            changed in place; its inputs are evaluated.

        Raises
        ------
        FloatingPointError
            A non-finite torque, state or tip error (:func:`~diagrams.monitoring.run_stats.fold`).
        """
        context.get_mutable_discrete_state(self._stats).SetFromVector(self._folded(context))

    def reset(self, context) -> None:
        """Start the maxima afresh in ``context`` (a task's next segment).

        Parameters
        ----------
        context : Context
            The monitor's own context, changed in place.
        """
        context.get_mutable_discrete_state(self._stats).SetFromVector(run_stats.initial(self._n))

    def stats(self, context) -> run_stats.RunStats:
        """The running maxima held in ``context``.

        Parameters
        ----------
        context : Context
            The monitor's own context (``GetMyContextFromRoot``).

        Returns
        -------
        RunStats
        """
        return run_stats.unpack(context.get_discrete_state(self._stats).get_value())
