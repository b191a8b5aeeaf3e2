"""The Drake LeafSystems of the diagram, each a thin wrapper over public, tested functions.

``trajectory_source``  :class:`~diagrams.systems.trajectory_source.QuinticTrajectorySource` (eq. 14)
``references``         the joint references: θ3 held, eq. (15) resolved rates, a planned θ3(s)
``gain_updater``       :class:`~diagrams.systems.gain_updater.GainUpdater`, the zero-order hold on the modal gains
``modal_controller``   the modal controller of eq. (9), as a LeafSystem and from C++ primitives
``run_monitor``        running maxima at the instants only Python sees
``joint_sensor``       the sampled encoder and tachometer
"""
