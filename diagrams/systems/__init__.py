"""The Drake LeafSystems of the diagram, each a thin wrapper over pure functions.

``trajectory_source``  :class:`QuinticTrajectorySource` (eq. 14)
``references``         :class:`OrbitAngleReference` (θ3 held) and
                       :class:`ResolvedRateReference` (eq. 15), and
                       :class:`PlannedOrbitReference` (θ3(s) of an orbit plan)
``gain_updater``       :class:`GainUpdater`, the zero-order hold on the modal gains
``modal_controller``   :class:`ModalController` (eq. 9), AutoDiff-capable, and
                       :func:`modal_controller_diagram`, the same from C++ primitives
``run_monitor``        :class:`RunMonitor`, running maxima at the instants only Python sees
"""

from diagrams.systems.gain_updater import GainUpdateMode, GainUpdater
from diagrams.systems.modal_controller import modal_controller_diagram
from diagrams.systems.references import OrbitAngleReference, PlannedOrbitReference, ResolvedRateReference
from diagrams.systems.run_monitor import RunMonitor
from diagrams.systems.trajectory_source import QuinticTrajectorySource

__all__ = [
    "GainUpdateMode",
    "GainUpdater",
    "ModalController",
    "ModalController_",
    "OrbitAngleReference",
    "PlannedOrbitReference",
    "QuinticTrajectorySource",
    "ResolvedRateReference",
    "RunMonitor",
    "modal_controller_diagram",
]


def __getattr__(name):
    """``ModalController`` and ``ModalController_``, defined on first use (see diagrams.systems.modal_controller)."""
    if name in ("ModalController", "ModalController_"):
        from diagrams.systems import modal_controller

        return getattr(modal_controller, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
