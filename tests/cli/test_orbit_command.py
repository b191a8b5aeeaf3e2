"""Tests of :mod:`diagrams.cli.orbit_command`.

The ``orbit`` subcommand of ``redundant-arm``: the feasible orbit angles at a tip.
"""

import json
import math

import numpy as np
import pytest

from diagrams.arm import kinematics as kin
from diagrams.cli.main import main


LIMITS = [[-1.0, 1.0], [-2.0, 0.5], [-2.5, 2.9], [-3.0, 3.0]]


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


@pytest.mark.parametrize(
    "tip, line",
    [
        (["1e308", "0", "0"], "--tip 1e+308 0 0 is at distance 1e+308 m from the shoulder; reachable distances are [0, 2] m"),
        (["0", "0", "2.0000000001"], "--tip 0 0 2.0000000001 is at distance 2.0000000001 m from the shoulder; reachable distances are [0, 2] m"),
    ],
)
def test_orbit_refuses_a_tip_out_of_reach_in_one_line_with_its_exact_distance(capsys, tip, line):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("always")
        assert main(["orbit", "--tip", *tip]) == 2
    assert capsys.readouterr().err == f"redundant-arm orbit: error: {line}\n"


def test_orbit_json_tip_is_the_given_tip(capsys):
    assert main(["orbit", "--tip", "0", "0", "2", "--json"]) == 0  # on the outer shell: reachable
    assert json.loads(capsys.readouterr().out)["tip"] == [0.0, 0.0, 2.0]


def test_orbit_text_prints_each_interval_with_its_lower_and_upper_reasons(capsys):
    """The table is the JSON: each interval's line names its lower end's reason, then its upper end's."""
    tip = ["0.2", "0.1", "1.2"]
    limit_args = [str(v) for pair in LIMITS for v in pair]
    assert main(["orbit", "--tip", *tip, "--joint-limits", *limit_args, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["joint_limits_rad"] == LIMITS
    assert main(["orbit", "--tip", *tip, "--joint-limits", *limit_args]) == 0
    text = capsys.readouterr().out
    text_of = {"orbit limit": "orbit limit (Fig. 3, D = 0)", "wrap": "±π cut (continues across)"}
    lines = 0
    for b in out["branches"]:
        for (lo, hi), (rl, rh) in zip(b["intervals_rad"], b["bounds"]):
            line = f"    [{lo:+.9f}, {hi:+.9f}] rad   lower end: {text_of.get(rl, rl)};  upper end: {text_of.get(rh, rh)}"
            assert line in text.splitlines(), line
            lines += 1
    assert lines >= 1 and any(rl != rh for b in out["branches"] for rl, rh in b["bounds"])  # the order can be seen


@pytest.mark.parametrize("count", [7, 9, 16])
def test_orbit_refuses_a_wrong_count_of_joint_limits(capsys, count):
    assert main(["orbit", "--tip", "0.2", "0.1", "1.2", "--joint-limits", *(["0.5"] * count)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "--joint-limits needs 8 numbers" in err[0] and f"got {count}" in err[0]


def test_orbit_without_limits_says_so(capsys):
    assert main(["orbit", "--tip", "0.2", "0.1", "1.2", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["joint_limits_rad"] is None
