"""Reference model of the NASA 7-DOF redundant arm with modal position control.

The package is in layers; a module imports only from the layers below its own
(checked by ``lint-imports``, the contracts in ``pyproject.toml``):

``cli``, ``apps``   the ``redundant-arm`` command line; teleoperation in Meshcat
``plots``           figures of runs and sweeps (matplotlib)
``studies``         anything that runs several simulations: eq. (16) scaling, ``plan_move``, tasks' auto durations, wall pushes, tip-force responses, sweeps
``simulation``      one diagram built and run once: ``simulate``, validation, preflight work bounds
``systems``         the Drake LeafSystems, thin wrappers over the functions below
``planning``        paths and references: eq. (14), the IK paths, resolved rates, orbit plans, tasks' segments
``control``, ``monitoring``  modal gains, poles, stiffness, margins, drives, sensors; running statistics and logs
``arm``             the arm: parameters, kinematics, feasibility, clearance, the Drake models (``arm.seven_dof``: the 7-DOF arm)
``outputs``         atomic output folders and files, provenance
``config``          the scenario schema, its loading and every allowed range
"""

__version__ = "0.1.0"
