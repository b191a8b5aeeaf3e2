"""Tests of :mod:`diagrams.arm.parameters`: the paper's numbers and the rod inertias.

Independent values: the paper's table (two 1 m, 30 kg links, 200 Nm joints,
100 kg payloads) and the textbook rod inertias m L²/12 and m r²/2 written out.
"""

from __future__ import annotations

import pytest

from diagrams.arm.parameters import EFFORT_LIMIT_NM, JOINT_NAMES, MAX_PAYLOAD_KG, NASA_ARM, PITCH_JOINTS, ArmParameters


def test_the_papers_numbers():
    assert (NASA_ARM.L1_m, NASA_ARM.L2_m, NASA_ARM.m1_kg, NASA_ARM.m2_kg, NASA_ARM.radius_m) == (1.0, 1.0, 30.0, 30.0, 0.05)
    assert EFFORT_LIMIT_NM == 200.0 and MAX_PAYLOAD_KG == 100.0
    assert JOINT_NAMES == ("shoulder_roll", "shoulder_pitch", "elbow_roll", "elbow_pitch")
    assert PITCH_JOINTS == (1, 3) and [JOINT_NAMES[i] for i in PITCH_JOINTS] == ["shoulder_pitch", "elbow_pitch"]


def test_rod_inertias_by_link():
    arm = ArmParameters(L1_m=0.8, L2_m=1.5, m1_kg=12.0, m2_kg=20.0, radius_m=0.1)
    assert arm.transverse_inertia(1) == pytest.approx(12.0 * 0.64 / 12.0, rel=1e-15)
    assert arm.transverse_inertia(2) == pytest.approx(20.0 * 2.25 / 12.0, rel=1e-15)
    assert arm.axial_inertia(1) == pytest.approx(0.5 * 12.0 * 0.01, rel=1e-15)
    assert arm.axial_inertia(2) == pytest.approx(0.5 * 20.0 * 0.01, rel=1e-15)
    assert NASA_ARM.transverse_inertia(1) == pytest.approx(2.5, rel=1e-15)
    assert NASA_ARM.axial_inertia(2) == pytest.approx(0.0375, rel=1e-15)


@pytest.mark.parametrize("link", [0, 3, "1", None])
def test_other_links_are_refused(link):
    with pytest.raises(ValueError, match=r"link must be 1 or 2, got"):
        NASA_ARM.transverse_inertia(link)
    with pytest.raises(ValueError, match=r"link must be 1 or 2, got"):
        NASA_ARM.axial_inertia(link)
