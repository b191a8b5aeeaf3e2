"""Tests of :mod:`diagrams.arm.seven_dof.geometry`: the wrist's names, indices and inertias.

Independent values: the textbook solid-sphere and solid-cylinder inertias written
out by hand, and the full arm's SDF as Drake's parser reads it.
"""

from __future__ import annotations

import numpy as np
import pytest

from diagrams.arm.parameters import JOINT_NAMES
from diagrams.arm.seven_dof.geometry import FULL_ARM_WRIST, FULL_JOINT_NAMES, TOOL_LENGTH_M, WRIST_JOINTS, WristParameters


def test_joint_names_and_wrist_indices():
    assert FULL_JOINT_NAMES == ("shoulder_roll", "shoulder_pitch", "elbow_roll", "elbow_pitch", "wrist_roll", "wrist_pitch", "tool_roll")
    assert FULL_JOINT_NAMES[:4] == JOINT_NAMES
    assert WRIST_JOINTS == (4, 5, 6)
    assert [FULL_JOINT_NAMES[i] for i in WRIST_JOINTS] == ["wrist_roll", "wrist_pitch", "tool_roll"]


def test_defaults():
    w = FULL_ARM_WRIST
    assert TOOL_LENGTH_M == 0.2 and w.tool_length_m == TOOL_LENGTH_M
    assert (w.roll_mass_kg, w.pitch_mass_kg, w.hand_mass_kg) == (2.0, 2.0, 3.0)
    assert (w.housing_radius_m, w.hand_radius_m) == (0.06, 0.04)


def test_housing_inertia_is_two_fifths_m_r_squared():
    w = WristParameters(housing_radius_m=0.1)
    assert w.housing_inertia(5.0) == pytest.approx(2.0 / 5.0 * 5.0 * 0.01, rel=1e-15)
    assert FULL_ARM_WRIST.housing_inertia(2.0) == pytest.approx(0.4 * 2.0 * 0.0036, rel=1e-15)


def test_hand_inertia_is_a_solid_cylinder_about_its_com():
    w = WristParameters(tool_length_m=0.3, hand_mass_kg=6.0, hand_radius_m=0.05)
    ixx, iyy, izz = w.hand_inertia_about_com()
    # m (3 r² + L²) / 12 transverse, m r² / 2 about the axis
    assert ixx == pytest.approx(6.0 * (3 * 0.0025 + 0.09) / 12.0, rel=1e-15)
    assert iyy == ixx
    assert izz == pytest.approx(0.5 * 6.0 * 0.0025, rel=1e-15)


def test_the_sdf_carries_these_numbers():
    from diagrams.arm.seven_dof.drake_model import make_full_plant

    plant = make_full_plant()
    ctx = plant.CreateDefaultContext()
    w = FULL_ARM_WRIST
    assert [plant.GetJointByName(n).position_start() for n in FULL_JOINT_NAMES] == list(range(7))
    from pydrake.multibody.tree import BodyIndex

    masses = {plant.get_body(BodyIndex(i)).name(): plant.get_body(BodyIndex(i)).get_mass(ctx) for i in range(plant.num_bodies())}
    assert sorted(m for m in masses.values() if 0 < m < 10) == sorted([w.roll_mass_kg, w.pitch_mass_kg, w.hand_mass_kg])
    q = np.zeros(plant.num_positions())
    plant.SetPositions(ctx, q)
    from diagrams.arm.seven_dof.drake_model import tool_frame

    X = plant.CalcRelativeTransform(ctx, plant.world_frame(), tool_frame(plant))
    np.testing.assert_allclose(X.translation(), [0.0, 0.0, 2.0 + w.tool_length_m], atol=1e-12)
