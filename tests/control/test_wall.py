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


# --------------------------------------------------------------------------- #
# conventions the docstrings state
# --------------------------------------------------------------------------- #
def test_unit_normal_normalises_and_refuses_what_is_not_a_direction():
    np.testing.assert_allclose(unit_normal([0.0, 3.0, 4.0]), [0.0, 0.6, 0.8], rtol=1e-15)
    np.testing.assert_allclose(unit_normal([0.0, 0.0, 1e-11]), [0.0, 0.0, 1.0], rtol=1e-15)  # any length > 1e-12
    assert np.linalg.norm(unit_normal([1e-11, 2e-11, -2e-11])) == pytest.approx(1.0, rel=1e-15)
    for bad, match in (([0.0, 0.0, 1e-13], "non-zero"), ([1.0, 0.0], "3 finite"), ([np.nan, 0.0, 1.0], "3 finite"), ([np.inf, 0, 0], "3 finite")):
        with pytest.raises(ValueError, match=match) as info:
            unit_normal(bad, "wall.normal")
        assert "wall.normal" in str(info.value) and "\n" not in str(info.value)


def test_wall_goal_lies_behind_the_wall_along_minus_n():
    g = wall_goal([0.6, 1.2, -0.8], [0.0, 0.0, 2.0], 0.05)
    np.testing.assert_allclose(g, [0.6, 1.2, -0.85], rtol=1e-15)
    assert (g - np.array([0.6, 1.2, -0.8])) @ np.array([0.0, 0.0, 1.0]) < 0  # on the solid side


def test_stick_force_is_n_k_n_with_off_diagonal_terms():
    """d n̂ᵀK n̂ with a full K (hand: n̂ = (0.6, 0.8, 0), K12 = 50): 0.02 (0.36·100 + 2·0.48·50 + 0.64·300)."""
    K = np.array([[100.0, 50.0, 10.0], [50.0, 300.0, 20.0], [10.0, 20.0, 500.0]])
    assert stick_force_N(K, [3.0, 4.0, 0.0], 0.02) == pytest.approx(0.02 * (36 + 48 + 192), rel=1e-14)
    assert slide_force_N(K, [3.0, 4.0, 0.0], 0.02) == pytest.approx(0.02 / (np.array([0.6, 0.8, 0]) @ np.linalg.solve(K, [0.6, 0.8, 0])), rel=1e-12)


def test_the_steady_window_is_the_last_tenth_and_its_spread_is_max_minus_min():
    t = np.linspace(0.0, 10.0, 1001)
    f = np.where(t < 1.0, 50.0, 1.0) + np.where(t >= 9.5, 0.004, 0.0)  # a big early transient, a small late step
    mean, spread, settled = steady_force(t, f)
    assert spread == pytest.approx(0.004, rel=1e-9)  # max − min over [9, 10]; the transient at t < 1 is out
    assert mean == pytest.approx(1.0 + 0.004 * 0.505, rel=1e-9)  # trapezoids: the step rises over [9.49, 9.5]
    assert settled  # 0.004 N <= max(1 % of 1.002 N, 1 mN)
    _, spread, settled = steady_force(t, f * 0.1)  # 0.4 mN spread on 0.1 N: within the 1 mN floor
    assert spread == pytest.approx(4e-4, rel=1e-9) and settled
    _, _, settled = steady_force(t, 1.0 + np.where(t >= 9.5, 0.02, 0.0))  # 20 mN on 1 N: not settled
    assert not settled
    mean, spread, _ = steady_force(t, np.where(t >= 9.0, 3.0 - 2.0 * (t - 9.0), 0.0))  # 3 -> 1 N ramp
    assert spread == pytest.approx(2.0, rel=1e-9) and mean == pytest.approx(2.0, rel=1e-9)


def test_each_geometry_gets_twice_the_wall_stiffness_so_the_pair_has_it():
    """Drake combines point stiffnesses in series, k₁k₂/(k₁ + k₂): 2k with 2k gives k (the module notes)."""
    from pydrake.geometry import ProximityProperties

    from diagrams.control.wall import _contact_properties

    w = WallConfig(stiffness_N_m=3.0e4, dissipation_s_m=0.7, friction=0.4)
    props = _contact_properties(w)
    assert isinstance(props, ProximityProperties)
    k = props.GetProperty("material", "point_contact_stiffness")
    assert k == 6.0e4 and k * k / (k + k) == pytest.approx(3.0e4, rel=1e-15)
    assert props.GetProperty("material", "hunt_crossley_dissipation") == 0.7
    mu = props.GetProperty("material", "coulomb_friction")
    assert mu.static_friction() == mu.dynamic_friction() == 0.4
