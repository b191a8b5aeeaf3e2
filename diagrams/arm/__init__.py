"""The arm: its parameters, Drake models, closed-form kinematics, feasible orbit angles and clearance (paper: Figs. 1-3, eqs. 1-3)."""
