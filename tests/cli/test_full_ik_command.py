"""Tests of :mod:`diagrams.cli.full_ik_command`.

``redundant-arm ik --arm full``: the eight closed-form full-pose IK solutions.
"""

import json

import numpy as np
import pytest
from pydrake.math import RollPitchYaw

from diagrams.arm.seven_dof import pose_kinematics as fk
from diagrams.arm.seven_dof.drake_model import tool_frame
from diagrams.cli.main import main


POS_TOL_M = 1e-9


ROT_TOL_RAD = 1e-9


# --------------------------------------------------------------------------- #
# CLI
# --------------------------------------------------------------------------- #
def test_cli_full_json(full_plant, fctx, capsys):
    tip, rpy = [0.5, 1.0, 0.4], [0.3, -0.2, 1.0]
    rc = main(["ik", "--arm", "full", "--tip", *map(str, tip), "--rpy", *map(str, rpy), "--orbit-angle", "0.2", "--json"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    sols = out["solutions"]
    assert len(sols) == 8
    assert {(s["elbow"], s["shoulder"], s["wrist"]) for s in sols} == {tuple(b) for b in fk.FULL_BRANCHES}
    R = RollPitchYaw(*rpy).ToRotationMatrix().matrix()
    for s in sols:
        assert set(s) == {"elbow", "shoulder", "wrist", "q_rad", "position_error_m", "rotation_error_rad"}
        assert len(s["q_rad"]) == 7 and s["q_rad"][2] == 0.2
        assert 0 <= s["position_error_m"] <= POS_TOL_M and 0 <= s["rotation_error_rad"] <= ROT_TOL_RAD
        full_plant.SetPositions(fctx, s["q_rad"])
        X = full_plant.CalcRelativeTransform(fctx, full_plant.world_frame(), tool_frame(full_plant))
        assert np.linalg.norm(X.translation() - tip) <= POS_TOL_M
        assert fk.rotation_error_rad(X.rotation().matrix(), R) <= ROT_TOL_RAD


def test_cli_full_table(capsys):
    assert main(["ik", "--arm", "full", "--tip", "0.5", "1.0", "0.4"]) == 0
    out = capsys.readouterr().out
    assert "θ7" in out and "|ΔR| (rad)" in out and len(out.strip().splitlines()) == 3 + 8


@pytest.mark.parametrize(
    "args, match",
    [
        (["ik", "--rpy", "0", "0", "1"], "--rpy 0 0 1 needs --arm full"),
        (["ik", "--arm", "positioning", "--rpy", "0", "0", "1"], "needs --arm full"),
        (["ik", "--arm", "full", "--tip", "3", "0", "0"], r"wrist centre \[3.0, 0.0, -0.2\] is at distance"),
        (["ik", "--arm", "full", "--tip", "0.1", "0", "1.2", "--orbit-angle", "1.5707963"], "is infeasible at wrist centre"),
    ],
)
def test_cli_full_errors_exit_2_with_one_line(args, match, capsys):
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert re_search(match, err)


def re_search(pattern, text):
    import re

    return re.search(pattern, text) is not None


def test_a_tip_far_out_of_reach_is_refused_before_its_squares_overflow(capsys):
    import warnings

    from diagrams.cli.full_ik_command import FAR_M

    with warnings.catch_warnings():
        warnings.simplefilter("always")
        assert main(["ik", "--arm", "full", "--tip", "1e308", "1e308", "1e308"]) == 2
    assert capsys.readouterr().err == (
        "redundant-arm ik: error: --tip 1e+308 1e+308 1e+308 is at distance 1.7320508075688772e+308 m from the shoulder; "
        "the full arm's tool frame reaches at most 2.2 m\n"
    )
    assert FAR_M == 1e6
    assert main(["ik", "--arm", "full", "--tip", "1000001", "0", "0"]) == 2
    assert "the full arm's tool frame reaches at most 2.2 m" in capsys.readouterr().err
    assert main(["ik", "--arm", "full", "--tip", "999999", "0", "0"]) == 2  # below the bound: the wrist centre's own refusal
    assert "wrist centre [999999.0, 0.0, -0.2] is at distance" in capsys.readouterr().err


def test_drake_pose_errors_measure_the_offset_from_the_target():
    """A known pose error: the target moved 0.1 m along x and turned 0.3 rad about the tool's z."""
    from diagrams.arm.seven_dof.drake_model import make_full_plant
    from diagrams.cli.full_ik_command import drake_pose_errors

    q = np.array([0.3, -0.5, 0.2, 1.1, -0.4, 0.6, 0.1])
    plant = make_full_plant()
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q)
    X = plant.CalcRelativeTransform(ctx, plant.world_frame(), tool_frame(plant))
    c, s = np.cos(0.3), np.sin(0.3)
    Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    p_target = X.translation() + np.array([0.1, 0.0, 0.0])
    ((dp, dr),) = drake_pose_errors([q], p_target, X.rotation().matrix() @ Rz)
    assert dp == pytest.approx(0.1, abs=1e-12) and dr == pytest.approx(0.3, abs=1e-12)
    ((dp0, dr0),) = drake_pose_errors([q], X.translation(), X.rotation().matrix())
    assert dp0 < 1e-15 and dr0 < 1e-12
