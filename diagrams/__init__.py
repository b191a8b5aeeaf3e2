"""Reference model of the NASA 7-DOF redundant arm with modal position control.

The package is organised one concept per module:

``arm``            physical parameters of the arm (the paper's numbers and the
                   project's uniform-rod inertia choice)
``kinematics``     eq. (1) forward kinematics, analytic Jacobian, the Fig. 2 inverse
                   kinematics tree and the Fig. 3 orbit-angle limits (pure numpy)
``dynamics``       closed-form mass matrix of the rod model (pure numpy)
``model``          the Drake ``MultibodyPlant`` of the arm, loaded from ``sdf/``

Later modules add the modal gains, the trajectory, the LeafSystems, the diagram,
the analyses and the command line.
"""

__version__ = "0.1.0"
