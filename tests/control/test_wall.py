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
from pydrake.systems.analysis import SimulatorConfig

from diagrams.cli.main import main
from diagrams.arm.kinematics import forward_kinematics
from diagrams.config.scenario import ScenarioError, WallConfig
from diagrams.simulation.validation import load_scenario, scenario_from_yaml
from diagrams.simulation.diagram import build_diagram
from diagrams.simulation.run import simulate
from diagrams.control.wall import slide_force_N, steady_force, stick_force_N, unit_normal, wall_goal
from diagrams.studies.wall_push import wall_push_study

POINT = (0.6, 1.2, -0.8)
IMPLICIT = SimulatorConfig(integration_scheme="implicit_euler", max_step_size=0.05, accuracy=1e-6, use_error_control=True)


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


@pytest.mark.parametrize("normal", [(0.0, 0.0, 1.0), (-0.5, 0.7, 0.1)])
def test_frictionless_wall_tip_slides_force_is_d_over_compliance(normal):
    (push,) = wall_push_study([normal], point=POINT, friction=0.0, approach_m=0.0, duration_s=2.0, settle_s=4.0)
    assert push.settled
    assert push.simulated_N == pytest.approx(push.slide_N, rel=0.05)
    # it is the slide case, not the stick one: they differ by more than the tolerance here
    assert abs(push.stick_N - push.slide_N) > 0.05 * push.slide_N
    # frictionless: the force on the tip is along n̂
    r = push.result
    f = r.contact_force_N[-1]
    assert np.linalg.norm(f - (f @ push.normal) * push.normal) < 1e-9 * np.linalg.norm(f)
    # the wall's series compliance 1/k_w is 0.1-0.3 % of the force here
    assert 0 < 1 - push.slide_series_N / push.slide_N < 5e-3
    # the penetration: f_n = k_w δ at rest, δ the tip point's depth behind the plane
    depth = -(forward_kinematics(r.final_q) - np.asarray(POINT)) @ push.normal
    assert r.contact_normal_force_N[-1] == pytest.approx(1e5 * depth, rel=2e-3)
    assert r.summary()["steady_contact_force_N"] == pytest.approx(push.simulated_N, rel=1e-12)
    assert r.summary()["max_contact_force_N"] >= push.simulated_N


@pytest.mark.parametrize("normal", [(1.0, 0.0, 0.0), (0.3, -0.5, 0.8)])
def test_sticking_wall_force_is_d_nKn(normal):
    (push,) = wall_push_study(
        [normal],
        point=POINT,
        friction=2.0,
        stiction_tolerance_m_s=1e-5,
        approach_m=0.0,
        duration_s=1.5,
        settle_s=3.0,
        simulator=IMPLICIT,
    )
    assert push.settled
    assert push.simulated_N == pytest.approx(push.stick_N, rel=0.05)
    f = push.result.contact_force_N[-1]
    tangential = np.linalg.norm(f - (f @ push.normal) * push.normal)
    assert tangential > 0.1 * push.simulated_N  # friction holds a real tangential force ...
    assert tangential < 2.0 * push.simulated_N  # ... within the friction cone μ = 2
    # the tip stayed at the goal's foot, within 0.2 mm of tangential creep
    tip = forward_kinematics(push.result.final_q)
    assert np.linalg.norm(tip - np.asarray(POINT) - ((tip - np.asarray(POINT)) @ push.normal) * push.normal) < 2e-4


def test_goal_behind_wall_moves_the_goal_and_both_spellings_agree():
    text = "start: [0.7, 1.2, -0.8]\nwall: {point: [0.6, 1.2, -0.8], normal: [2, 0, 0]}\n"
    a = scenario_from_yaml(text + "goal_behind_wall_m: 0.02\n")
    b = scenario_from_yaml(text.replace("normal: [2, 0, 0]", "normal: [2, 0, 0], goal_behind_wall_m: 0.02"))
    np.testing.assert_allclose(a.goal, [0.58, 1.2, -0.8], rtol=0, atol=1e-15)
    assert a.goal == b.goal
    with pytest.raises(ScenarioError, match="disagree"):
        scenario_from_yaml(text.replace("normal: [2, 0, 0]", "normal: [2, 0, 0], goal_behind_wall_m: 0.03") + "goal_behind_wall_m: 0.02\n")


@pytest.mark.parametrize(
    "overrides, word",
    [
        (["wall={point: [0.6, 1.2, -0.8], normal: [0, 0, 0]}"], "wall.normal"),
        (["wall={point: [0.6, 1.2, -0.8], normal: [1, 0, 0], stiffness_N_m: -5}"], "wall.stiffness_N_m"),
        (["wall={point: [0.6, 1.2, -0.8], normal: [1, 0, 0], friction: -0.1}"], "wall.friction"),
        (["wall={point: [0.6, 1.2, -0.8], normal: [1, 0, 0], dissipation_s_m: .inf}"], "wall.dissipation_s_m"),
        (["wall={point: [0.6, 1.2], normal: [1, 0, 0]}"], "wall.point"),
        (["goal_behind_wall_m=0.01"], "needs a 'wall'"),
        (["wall={point: [0.6, 1.2, -0.8], normal: [1, 0, 0]}", "goal_behind_wall_m=-0.01"], "goal_behind_wall_m"),
        # the start (-0.8, 1, 0.6) is behind a wall facing -x through x = 0
        (["wall={point: [0.0, 0.0, 0.0], normal: [1, 0, 0]}"], "inside the wall"),
        # a goal 0.4 m behind a wall through a far point is out of reach
        (["wall={point: [1.3, 1.2, -0.8], normal: [-1, 0, 0]}", "goal_behind_wall_m=0.4"], "goal"),
    ],
)
def test_bad_wall_is_one_line_and_exit_2(overrides, word, tmp_path, capsys):
    args = ["simulate", "--scenario", "fig4", "--output", str(tmp_path / "o"), "--quiet"]
    for o in overrides:
        args += ["--set", o]
    rc = main(args)
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert len(err.splitlines()) == 1 and word in err and "Traceback" not in err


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


def test_cli_writes_the_contact_force(tmp_path, capsys):
    path = tmp_path / "wall.yaml"
    path.write_text(
        "start: [0.6, 1.2, -0.78]\nduration_s: 1.5\nsim_time_s: 5\n"
        "wall: {point: [0.6, 1.2, -0.8], normal: [0, 0, 1], friction: 0.0}\ngoal_behind_wall_m: 0.01\n"
    )
    out = tmp_path / "out"
    assert main(["simulate", "--scenario", str(path), "--output", str(out), "--quiet"]) == 0
    import json

    summary = json.loads((out / "summary.json").read_text())
    log = np.load(out / "log.npz")
    assert log["contact_force_N"].shape == (len(log["t"]), 3)
    np.testing.assert_allclose(log["contact_normal_force_N"], log["contact_force_N"][:, 2], rtol=0, atol=1e-15)  # n̂ = z
    # the steady force is the time average of the logged normal force over the last 10 % of the run
    # (still ringing here by ±1.5 %: the contact spring is lightly damped, so not 'settled')
    t, f = log["t"], log["contact_normal_force_N"]
    window = t >= t[-1] - 0.1 * (t[-1] - t[0])
    expected = np.trapezoid(f[window], t[window]) / (t[window][-1] - t[window][0])
    assert summary["steady_contact_force_N"] == pytest.approx(expected, rel=1e-12)
    assert f[window].min() <= summary["steady_contact_force_N"] <= f[window].max()
    assert summary["contact_force_settled"] is bool(np.ptp(f[window]) <= max(0.01 * expected, 1e-3))
    assert summary["max_contact_force_N"] >= summary["steady_contact_force_N"] > 0.1
    assert (out / "contact.png").is_file()


def test_preflight_counts_the_contact_spring_from_drakes_plant():
    """√(k_w/m), m the smallest task-space inertia at the goal, from Drake's own M and J."""
    from pydrake.multibody.tree import JacobianWrtVariable

    from diagrams.arm.model import make_plant, tip_frame
    from diagrams.simulation.preflight import estimate_work

    s = scenario_from_yaml(
        "start: [0.6, 1.2, -0.7]\nduration_s: 2\nsim_time_s: 4\n"
        "wall: {point: [0.6, 1.2, -0.8], normal: [0, 0, 1], stiffness_N_m: 1.0e8}\ngoal_behind_wall_m: 0.01\n"
    )
    plant = make_plant()
    ctx = plant.CreateDefaultContext()
    from diagrams.arm.kinematics import inverse_kinematics

    plant.SetPositions(ctx, inverse_kinematics(s.goal, 0.0, -1, 1))
    M = plant.CalcMassMatrix(ctx)
    J = plant.CalcJacobianTranslationalVelocity(
        ctx, JacobianWrtVariable.kV, tip_frame(plant), np.zeros(3), plant.world_frame(), plant.world_frame()
    )
    m_min = 1.0 / np.linalg.eigvalsh(J @ np.linalg.solve(M, J.T)).max()
    w = estimate_work(s)
    assert w.fastest_pole_rad_s == pytest.approx(np.sqrt(1e8 / m_min), rel=1e-9)
    assert w.integrator_steps == int(np.ceil(4.0 * np.sqrt(1e8 / m_min) / 2.5))
    assert "stability of the explicit integrator" in w.binding
