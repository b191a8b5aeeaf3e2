"""TipContactForce: the contact force on the tip, from the plant's contact results (:mod:`diagrams.control.wall`)."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import ContactResults
from pydrake.systems.framework import LeafSystem

from diagrams.control.wall import unit_normal

__all__ = ["TipContactForce", "tip_contact_force"]


def tip_contact_force(contact_results, tip_body_index) -> np.ndarray:
    """Sum of the contact forces on the tip body (N, world frame).

    Parameters
    ----------
    contact_results : pydrake.multibody.plant.ContactResults
        The plant's point-pair contacts.
    tip_body_index : BodyIndex
        The tip's body; a pair's force counts with the sign that makes it the
        force on this body.

    Returns
    -------
    ndarray, shape (3,)
    """
    f = np.zeros(3)
    for i in range(contact_results.num_point_pair_contacts()):
        info = contact_results.point_pair_contact_info(i)
        if info.bodyB_index() == tip_body_index:
            f += info.contact_force()
        elif info.bodyA_index() == tip_body_index:
            f -= info.contact_force()
    return f


class TipContactForce(LeafSystem):
    """Reads the plant's ``ContactResults`` and outputs the contact force on the tip.

    Input ``contact_results`` (abstract ``ContactResults``); outputs
    ``force`` (3, N, world frame, summed over the tip's contacts: the force
    the wall exerts on the tip) and ``normal_force`` (1, N, its component
    along the wall's unit normal, ≥ 0 when pushing).

    Parameters
    ----------
    plant : MultibodyPlant
        The simulated plant, with a ``tip`` frame.
    normal : array_like, shape (3,)
        The wall's normal, into free space (normalised here).

    Raises
    ------
    ValueError
        A normal that is not 3 finite numbers, or zero.
    """

    def __init__(self, plant, normal):
        super().__init__()

        self._n = unit_normal(normal)
        self._tip_body = plant.GetFrameByName("tip").body().index()
        self.DeclareAbstractInputPort("contact_results", AbstractValue.Make(ContactResults()))
        self.DeclareVectorOutputPort("force", 3, self._calc_force)
        self.DeclareVectorOutputPort("normal_force", 1, self._calc_normal)

    def _force(self, context):
        return tip_contact_force(self.get_input_port(0).Eval(context), self._tip_body)

    def _calc_force(self, context, output):
        output.SetFromVector(self._force(context))

    def _calc_normal(self, context, output):
        output.SetAtIndex(0, float(self._force(context) @ self._n))
