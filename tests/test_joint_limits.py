"""Joint limits in scenarios, in the plant, and the ``orbit`` command."""

import json
import math

import numpy as np
import pytest

from diagrams.arm import kinematics as kin
from diagrams.cli.main import main
from diagrams.config.scenario import ScenarioError, load_scenario, scenario_from_yaml, scenario_to_yaml

LIMITS = [[-1.0, 1.0], [-2.0, 0.5], [-2.5, 2.9], [-3.0, 3.0]]


# --------------------------------------------------------------------------- #
# Scenario field
# --------------------------------------------------------------------------- #
def test_joint_limits_default_to_none_and_round_trip():
    assert scenario_from_yaml("").joint_limits_rad is None
    s = scenario_from_yaml("joint_limits_rad: [[-3, 3], [-3, 3], [-3.5, 3.5], [-3.1, 3.1]]")
    assert s.joint_limits_rad == [[-3.0, 3.0], [-3.0, 3.0], [-3.5, 3.5], [-3.1, 3.1]]
    again = scenario_from_yaml(scenario_to_yaml(s))
    assert again.joint_limits_rad == s.joint_limits_rad


@pytest.mark.parametrize(
    "value, match",
    [
        ("[[-3, 3], [-3, 3], [-3, 3]]", "'joint_limits_rad' must be 4 \\[lo, hi\\] pairs"),
        ("[[-3, 3], [-3, 3], [3, -3], [-3, 3]]", "'joint_limits_rad': elbow_roll limits need lo <= hi"),
        ("[[-3, 3], [-3, .inf], [-3, 3], [-3, 3]]", "'joint_limits_rad': shoulder_pitch limits must be finite"),
        ("[[-3, 3, 1], [-3, 3], [-3, 3], [-3, 3]]", "'joint_limits_rad' must be 4"),
        ("[1, 2]", "'joint_limits_rad\\[0\\]' must be a list"),
        ("[[a, 3], [-3, 3], [-3, 3], [-3, 3]]", "'joint_limits_rad\\[0\\]\\[0\\]' must be a number"),
    ],
)
def test_bad_joint_limits_name_the_field(value, match):
    with pytest.raises(ScenarioError, match=match) as exc:
        scenario_from_yaml(f"joint_limits_rad: {value}")
    assert "\n" not in str(exc.value)


def test_a_path_that_leaves_the_limits_names_the_first_blocking_point():
    """fig4 (θ3 = 0, elbow −1, shoulder +1) with θ1 ≥ 1.5: brute force finds where θ1 drops below."""
    _, s = load_scenario("fig4")
    frac = np.linspace(0, 1, 2001)
    path = np.asarray(s.start) + frac[:, None] * (np.asarray(s.goal) - np.asarray(s.start))
    q = kin.inverse_kinematics(path, 0.0, -1, 1)
    i = int(np.flatnonzero(q[:, 0] < 1.5)[0])  # θ1 is within (−π, π] here, so no 2π shift is needed
    assert 0 < i < 2000
    with pytest.raises(ScenarioError) as exc:
        load_scenario("fig4", ["joint_limits_rad=[[1.5, 3], [-9, 9], [-9, 9], [-9, 9]]"])
    msg = str(exc.value)
    assert f"{frac[i]:.1%} of the way" in msg and str(np.round(path[i], 6).tolist()) in msg
    assert "shoulder_roll" in msg and "\n" not in msg
    # the same limits, shifted by 2π, block at the same point
    with pytest.raises(ScenarioError, match=f"{frac[i]:.1%} of the way".replace(".", "\\.")):
        load_scenario("fig4", [f"joint_limits_rad=[[{1.5 + 2 * math.pi}, {3 + 2 * math.pi}], [-9, 9], [-9, 9], [-9, 9]]"])
    # limits that hold the whole path pass
    lo, hi = q.min(axis=0), q.max(axis=0)
    ok = [[float(a) - 1e-3, float(b) + 1e-3] for a, b in zip(lo, hi)]
    assert load_scenario("fig4", [f"joint_limits_rad={ok}"])[1].joint_limits_rad == ok


def test_pseudo_inverse_start_is_checked():
    q0 = kin.inverse_kinematics([-0.8, 1.0, 0.6], 0.0, -1, 1)
    bad = [[-9, 9], [float(q0[1]) + 0.1, float(q0[1]) + 1], [-9, 9], [-9, 9]]
    with pytest.raises(ScenarioError, match="pseudo_inverse start configuration.*shoulder_pitch"):
        load_scenario("fig5", [f"joint_limits_rad={bad}"])


# --------------------------------------------------------------------------- #
# The plant carries the limits
# --------------------------------------------------------------------------- #
def test_the_plant_reports_the_limits():
    from diagrams.arm.model import make_plant

    plant = make_plant(joint_limits_rad=LIMITS)
    np.testing.assert_array_equal(plant.GetPositionLowerLimits(), [lo for lo, _ in LIMITS])
    np.testing.assert_array_equal(plant.GetPositionUpperLimits(), [hi for _, hi in LIMITS])
    free = make_plant()
    assert np.all(np.isinf(free.GetPositionLowerLimits())) and np.all(np.isinf(free.GetPositionUpperLimits()))
    with pytest.raises(ValueError, match="joint_limits_rad: elbow_pitch limits need lo <= hi"):
        make_plant(joint_limits_rad=LIMITS[:3] + [[1.0, 0.0]])


def test_the_scenario_plant_carries_the_limits():
    from diagrams.simulation.diagram import build_diagram

    _, s = load_scenario("fig4")
    q = kin.inverse_kinematics(np.linspace(s.start, s.goal, 2001), 0.0, -1, 1)
    limits = [[float(a) - 0.1, float(b) + 0.1] for a, b in zip(q.min(axis=0), q.max(axis=0))]
    s.joint_limits_rad = limits
    d = build_diagram(s)
    np.testing.assert_array_equal(d.plant.GetPositionLowerLimits(), [lo for lo, _ in limits])
    np.testing.assert_array_equal(d.plant.GetPositionUpperLimits(), [hi for _, hi in limits])


# --------------------------------------------------------------------------- #
# redundant-arm orbit
# --------------------------------------------------------------------------- #
def test_orbit_json_schema_and_values(capsys):
    tip = [0.2, 0.1, 1.2]
    limit_args = [str(v) for pair in LIMITS for v in pair]
    assert main(["orbit", "--tip", *map(str, tip), "--joint-limits", *limit_args, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) >= {"tip", "branches"} and out["tip"] == tip
    assert [(b["elbow"], b["shoulder"]) for b in out["branches"]] == [tuple(b) for b in kin.BRANCHES]
    for b in out["branches"]:
        assert set(b) >= {"elbow", "shoulder", "intervals_rad"}
        assert len(b["bounds"]) == len(b["intervals_rad"])
        # brute force on a fine θ3 grid: the grid points inside the intervals are exactly the feasible ones
        th = np.linspace(-math.pi, math.pi, 4001)[1:]
        res = kin.inverse_kinematics(np.broadcast_to(tip, (len(th), 3)), th, b["elbow"], b["shoulder"], errors="mask")
        lim = np.array(LIMITS)
        inside = np.all(np.remainder(np.nan_to_num(res.q) - lim[:, 0], 2 * math.pi) <= lim[:, 1] - lim[:, 0], axis=1)
        brute = res.valid & inside
        ivs = np.array(b["intervals_rad"]).reshape(-1, 2)
        ours = ((th[:, None] >= ivs[:, 0]) & (th[:, None] <= ivs[:, 1])).any(axis=1)
        np.testing.assert_array_equal(ours, brute)
    assert out["branches"][0]["bounds"] == [["shoulder_roll upper", "shoulder_roll lower"]]


def test_orbit_without_limits_is_fig3(capsys):
    tip = [0.2, 0.1, 1.2]
    assert main(["orbit", "--tip", *map(str, tip), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    a = float(kin.orbit_angle_limits(np.array(tip)).half_width_rad)
    for b in out["branches"]:
        np.testing.assert_allclose(b["intervals_rad"], [[-math.pi, -math.pi + a], [-a, a], [math.pi - a, math.pi]], atol=1e-15)
    assert main(["orbit", "--tip", *map(str, tip)]) == 0
    text = capsys.readouterr().out
    assert "orbit limit (Fig. 3, D = 0)" in text and text.count("elbow ") == 4


@pytest.mark.parametrize(
    "argv, match",
    [
        (["--tip", "3", "0", "0"], "reachable distances are"),
        (["--tip", "0.2", "0.1", "1.2", "--joint-limits", "0", "1", "0", "1"], "needs 8 numbers"),
        (["--tip", "0.2", "0.1", "1.2", "--joint-limits", *["0", "1"] * 3, "2", "1"], "elbow_pitch limits need lo <= hi"),
        (["--tip", "0.2", "0.1", "1.2", "--joint-limits", *["0", "1"] * 3, "0", "inf"], "must be finite"),
        (["--tip", "0.2", "0.1", "1.2", "--joint-limits", *["0", "1"] * 3, "0", "x"], "must be a number"),
    ],
)
def test_orbit_bad_input_exits_2_with_one_line(capsys, argv, match):
    try:
        rc = main(["orbit", *argv])
    except SystemExit as exc:  # argparse's own type errors (non-numbers) exit 2 after its usage line
        rc = exc.code
    assert rc == 2
    err = capsys.readouterr().err
    assert match in err and "Traceback" not in err
    if not match.startswith("must be"):  # ours: exactly one line
        assert err.count("\n") == 1
