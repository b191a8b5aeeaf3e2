"""The wall (``wall``, ``goal_behind_wall_m``; diagrams.control.wall): the tip pushed d = 1 cm
behind walls of several normals, against eqs. (12)–(13).

K is the Cartesian stiffness of eq. (13) (diagrams.control.stiffness, an independent
closed form) at the settled configuration with the controller's poles (the
held gains there).  Stuck (friction 2, tip driven along −n̂ from the wall
plane onto the goal's foot): F = d n̂ᵀK n̂.  Sliding (frictionless):
F = d / (n̂ᵀK⁻¹n̂).  5 %: the linear eq. 12 at d = 1 cm is good to about 2 %
here (K changes by ~2 % over the 1 cm push); the wall's compliance 1/k_w
adds 0.1 %, and a sticking tip creeps about 0.5 % at v_s = 1e-5 m/s.
"""

import dataclasses

import numpy as np
import pytest

from diagrams.config.scenario import WallConfig
from diagrams.simulation.validation import load_scenario
from diagrams.simulation.diagram import build_diagram
from diagrams.simulation.run import simulate
from diagrams.control.wall import slide_force_N, steady_force, stick_force_N, unit_normal, wall_goal


def test_predictions_by_hand():
    K = np.diag([100.0, 200.0, 400.0])
    n = np.array([0.0, 3.0, 4.0])  # n̂ = (0, 0.6, 0.8)
    assert stick_force_N(K, n, 0.01) == pytest.approx(0.01 * (0.36 * 200 + 0.64 * 400), rel=1e-14)
    assert slide_force_N(K, n, 0.01) == pytest.approx(0.01 / (0.36 / 200 + 0.64 / 400), rel=1e-14)
    assert slide_force_N(K, n, 0.01, 1e5) == pytest.approx(0.01 / (0.36 / 200 + 0.64 / 400 + 1e-5), rel=1e-14)
    np.testing.assert_allclose(wall_goal([1, 2, 3], n, 0.5), [1, 2 - 0.3, 3 - 0.4], rtol=1e-15)
    with pytest.raises(ValueError, match="non-zero"):
        unit_normal([0, 0, 0])
    t = np.linspace(0, 10, 101)
    mean, spread, settled = steady_force(t, np.where(t >= 9, 2.0, 0.0))
    assert (mean, spread, settled) == (2.0, 0.0, True)
    # uneven samples weigh by the time they cover: 0 N over 0.1 s, then a ramp 0 -> 3 N over 0.9 s
    mean, spread, settled = steady_force([0.0, 9.0, 9.1, 10.0], [5.0, 0.0, 0.0, 3.0])
    assert mean == pytest.approx(0.9 * 1.5 / 1.0, rel=1e-12) and spread == 3.0 and not settled


def test_no_wall_no_geometry_and_an_untouched_wall_changes_nothing():
    _, s = load_scenario("fig4")
    arm = build_diagram(s)
    from pydrake.geometry import Role

    inspector = arm.scene_graph.model_inspector()
    assert inspector.NumGeometriesWithRole(Role.kProximity) == 0
    assert arm.diagram.HasSubsystemNamed("joint_friction") is False
    base = simulate(s).summary()
    for key in ("steady_contact_force_N", "max_contact_force_N", "contact_force_settled"):
        assert base[key] is None
    # a wall the arm never reaches: the run is the same to the last bit
    far = simulate(dataclasses.replace(s, wall=WallConfig(point=[0.0, 0.0, 3.0], normal=[0.0, 0.0, -1.0]))).summary()
    assert far["steady_contact_force_N"] == 0.0 and far["max_contact_force_N"] == 0.0
    for key in ("max_abs_torque_Nm", "max_tip_error_m", "final_joint_angles_rad", "final_tip_error_m", "integrator_steps"):
        assert far[key] == base[key], key
