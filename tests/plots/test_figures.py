"""Tests of :mod:`diagrams.plots.figures`: Plots in the layout of the paper's Figs. 4–6."""

from __future__ import annotations

import numpy as np

from diagrams.planning.trajectory import quintic_tip_path
from diagrams.simulation.validation import load_scenario


NO_OBSTACLES = ["obstacles=[]"]


def _scenario(*overrides):
    return load_scenario("fig4_obstacle", list(overrides))[1]


#: Limits that cut the feasible set at the goal (shoulder_roll) and leave the start free.
LIMITS = [[0.5, 3.5], [0.3, 2.8], [-1.5, 1.5], [-3.0, -0.2]]


# --------------------------------------------------------------------------- #
# Plots
# --------------------------------------------------------------------------- #
def test_feasible_band_is_feasible_at_cell_by_cell():
    from diagrams.arm.feasibility import feasible_at
    from diagrams.plots.figures import feasible_band

    s = _scenario(*NO_OBSTACLES, "redundancy.objective=joint_centering", f"joint_limits_rad={LIMITS}")
    t = np.linspace(0.0, s.duration_s, 13)
    mask, grid = feasible_band(s, t, 91)
    p = quintic_tip_path(t, s.start, s.goal, s.duration_s)[0]
    brute = feasible_at(np.broadcast_to(p[None], (len(grid), len(t), 3)), grid[:, None], (-1, 1), LIMITS)
    assert np.array_equal(mask, brute)
    assert 0 < mask.mean() < 1  # the limits cut the band
