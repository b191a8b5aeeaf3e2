"""Modal position control and its loop: the mass-matrix decomposition, gains, poles, stiffness, payload, and the realistic loop (sampling, sensor, drives, friction, a wall) (paper: eqs. 4-13, 16)."""
