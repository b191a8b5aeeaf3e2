"""Tests of :mod:`diagrams.planning.objectives`.

Objective functions H(q) of the redundancy: what a choice of the orbit angle is good for.
"""

from __future__ import annotations

import math

import numpy as np
import pytest


TWO_PI = 2.0 * math.pi


def test_objective_values_by_hand():
    from diagrams.planning.objectives import objective_value

    lim = [[-1.0, 1.0], [-1.0, 1.0], [-1.0, 1.0], [-4.0, 4.0]]  # the last is wider than 2π: no limit
    q = np.array([[0.0, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], [1.5, 0.5, 0.0, 0.0], [0.0, 0.0, TWO_PI + 0.5, 3.0]])
    got = objective_value("joint_centering", q, joint_limits_rad=lim)
    # worst normalised distance + 0.05 × mean: centred; on a limit; 0.5 rad outside; 2π-equivalent inside
    expected = [1.0 + 0.05, 0.0 + 0.05 * 2 / 3, -0.5 + 0.05 * (-0.5 + 0.5 + 1) / 3, 0.5 + 0.05 * (1 + 1 + 0.5) / 3]
    assert np.allclose(got, expected, atol=1e-12)
    # elbow at L1 (1, 0, 0) rotated: θ2 = π/2 puts it on +x; plane through (0.25, 0, 0) with normal (2, 0, 0)
    h = objective_value("elbow_height", [[0.0, math.pi / 2, 0.3, -1.0]], plane_point=[0.25, 0, 0], plane_normal=[2, 0, 0])
    assert np.allclose(h, [0.75], atol=1e-12)
    with pytest.raises(ValueError, match="objective must be one of"):
        objective_value("bogus", q)
