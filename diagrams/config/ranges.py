"""Allowed ranges of the user's inputs that several modules check.

Kept in a module of its own, with no heavy imports, so that the command line
can validate its arguments without loading Drake.
"""

#: Allowed range of every pole's natural frequency ω (rad/s).  The paper's
#: poles are 1.2 and 2.4 rad/s; 1000 rad/s is far past any drive bandwidth.
OMEGA_RANGE_RAD_S = (1e-3, 1e3)
#: Allowed range of every pole's damping ratio ζ.
ZETA_RANGE = (1e-3, 1e2)
#: Allowed range of the path duration T (s).
DURATION_RANGE_S = (1e-3, 1e5)
#: Largest pitch-angle threshold for gain updates (deg).
MAX_THRESHOLD_DEG = 180.0
