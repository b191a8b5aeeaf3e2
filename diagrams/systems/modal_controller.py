"""ModalController: the joint torque of eq. (9) from held gains, AutoDiff-capable."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector_, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from diagrams.modal import GAINS_SIZE


@TemplateSystem.define("ModalController_")
def ModalController_(T):
    class Impl(LeafSystem_[T]):
        """τ = −S Kp Sᵀ (θ − θ_d) − S Kr Sᵀ (θ̇ − θ̇_d)  (eq. 9).

        The joint-space gains S Kp Sᵀ and S Kr Sᵀ come in on the ``gains`` port
        (from a :class:`~diagrams.systems.GainUpdater`) as the row-major 4×8
        block G = [S Kp Sᵀ | S Kr Sᵀ] (:func:`diagrams.modal.gains_to_vector`),
        so that τ = −G [θ − θ_d; θ̇ − θ̇_d].  With equal poles they are ω² M and 2ζω M,
        which is eq. (11).  The desired rate is fed forward (project choice);
        there is no acceleration feedforward and V, F are not compensated.

        Input ports
        -----------
        measured_state (8)  [θ, θ̇] from the plant
        desired_state (8)   [θ_d, θ̇_d]
        gains (32)

        Output ports
        ------------
        torque (4)  Nm

        Supports double, AutoDiffXd and Expression scalars, so a diagram holding
        it can be linearised with Drake's ``Linearize``.
        """

        def _construct(self, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._x = self.DeclareVectorInputPort("measured_state", 8)
            self._xd = self.DeclareVectorInputPort("desired_state", 8)
            self._g = self.DeclareVectorInputPort("gains", GAINS_SIZE)
            self.DeclareVectorOutputPort(
                "torque",
                BasicVector_[T](4),
                self._calc_torque,
                prerequisites_of_calc={self._x.ticket(), self._xd.ticket(), self._g.ticket()},
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, converter=converter)

        def _calc_torque(self, context, output):
            e = self._x.Eval(context) - self._xd.Eval(context)
            G = self._g.Eval(context).reshape(4, 8)
            output.SetFromVector(-np.dot(G, e))

    return Impl


#: The double-valued ModalController.
ModalController = ModalController_[None]
