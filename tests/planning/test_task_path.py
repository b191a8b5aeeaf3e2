"""Tests of :mod:`diagrams.planning.task_path`.

Tasks: the segments of several moves and their references, for ONE diagram and ONE simulator.
"""

from __future__ import annotations

import numpy as np

from diagrams.arm.kinematics import forward_kinematics, inverse_kinematics
from diagrams.planning.task_path import resolve_task, task_references
from diagrams.simulation.validation import scenario_from_yaml


#: Three short numeric segments whose boundaries (2.5 s, 4.5 s) are on the 0.01 s log clock.
NUMERIC_TASK = """
start: [-0.8, 1.0, 0.6]
omega_rad_s: 3.0
task:
  - {goal: [-0.6, 1.1, 0.3], payload_mass_kg: 0.0, duration_s: 2.0, dwell_s: 0.5}
  - {goal: [-0.3, 1.2, 0.0], payload_mass_kg: 60.0, duration_s: 1.5, dwell_s: 0.5}
  - {goal: [-0.6, 1.1, 0.2], payload_mass_kg: 0.0, duration_s: 2.0, dwell_s: 0.5}
"""


def test_references_are_continuous_and_each_segment_starts_where_the_last_ended():
    for scheme in ("orbit_angle", "pseudo_inverse"):
        s = scenario_from_yaml(NUMERIC_TASK, [f"redundancy.scheme={scheme}"])
        segs = resolve_task(s)
        joint, tip, ends = task_references(s, segs)
        D = joint.MakeDerivative()
        for seg, q_end in zip(segs[1:], ends[:-1]):
            t_b = seg.t_start_s
            left, right = joint.value(t_b - 1e-9).ravel(), joint.value(t_b + 1e-9).ravel()
            assert np.abs(right - left).max() < 1e-8
            np.testing.assert_allclose(joint.value(t_b).ravel(), q_end, atol=1e-12)
            assert np.abs(D.value(t_b).ravel()).max() < 1e-9
            np.testing.assert_allclose(tip.value(t_b).ravel(), seg.start, atol=1e-12)
            # each segment's end configuration puts the tip on its goal
            np.testing.assert_allclose(forward_kinematics(q_end), seg.start, atol=1e-9)
        if scheme == "pseudo_inverse":
            # eq. (15) is integrated from the previous end: θ3 has drifted, it is not IK at θ3 = 0
            q_ik0 = inverse_kinematics(segs[1].start, 0.0, -1, 1)
            assert abs(ends[0][2]) > 1e-3 and np.abs(ends[0] - q_ik0).max() > 1e-3
        else:
            assert max(abs(q[2]) for q in ends) < 1e-12
