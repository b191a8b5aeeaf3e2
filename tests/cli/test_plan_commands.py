"""Tests of :mod:`diagrams.cli.plan_commands`.

The ``redundant-arm plan`` subcommand: T and ω of one move by the paper's procedure.
"""

from __future__ import annotations

import json
import math

import pytest

from diagrams.cli.main import main
from diagrams.simulation.run import simulate
from diagrams.simulation.validation import scenario_from_yaml


def _plan_cli(capsys, *extra):
    rc = main(["plan", "--start", "-0.8", "1.0", "0.6", "--goal", "-0.4", "1.1", "0.2", *extra])
    return rc, capsys.readouterr()


def test_cli_plan_json(capsys):
    rc, out = _plan_cli(capsys, "--payload", "20", "--torque-fraction", "0.1", "--json")
    assert rc == 0, out.err
    d = json.loads(out.out)
    for key in (
        "duration_s",
        "omega_rad_s",
        "peak_torque_Nm",
        "binding_rule",
        "iterations",
        "predicted_peak_torque_Nm",
        "target_peak_torque_Nm",
        "average_tip_speed_m_s",
        "tolerance",
        "history",
    ):
        assert key in d
    assert d["iterations"] == len(d["history"])
    assert d["target_peak_torque_Nm"] == pytest.approx(20.0)
    assert d["distance_m"] == pytest.approx(math.sqrt(0.16 + 0.01 + 0.16))
    assert d["average_tip_speed_m_s"] == pytest.approx(d["distance_m"] / d["duration_s"])
    assert d["history"][-1]["peak_torque_Nm"] == d["peak_torque_Nm"]
    # checked the way acceptance does: simulate the answer
    text = f"start: [-0.8, 1.0, 0.6]\ngoal: [-0.4, 1.1, 0.2]\nduration_s: {d['duration_s']!r}\nomega_rad_s: {d['omega_rad_s']!r}\npayload_mass_kg: 20\n"
    peak = max(simulate(scenario_from_yaml(text)).summary()["max_abs_torque_Nm"])
    if d["binding_rule"] == "torque_fraction":
        assert peak == pytest.approx(20.0, rel=0.05)
    else:
        assert peak < 20.0


@pytest.mark.parametrize(
    "extra, words",
    [
        (["--torque-fraction", "0"], "torque fraction"),
        (["--torque-fraction", "2"], "--torque-fraction"),
        (["--payload", "-5"], "--payload"),
        (["--payload", "101"], "--payload"),
        (["--tip-speed", "nan"], "--tip-speed"),
    ],
)
def test_cli_plan_bad_numbers_exit_2(capsys, extra, words):
    rc, out = _plan_cli(capsys, *extra)
    assert rc == 2
    assert out.out == ""
    lines = out.err.strip().splitlines()
    assert len(lines) == 1 and words in lines[0] and "Traceback" not in out.err


@pytest.mark.parametrize(
    "goal, words",
    [
        (["-0.8", "1.0", "0.6"], "coincide"),
        (["2.5", "0", "0"], "reachable distances"),
    ],
)
def test_cli_plan_bad_moves_exit_2(capsys, goal, words):
    rc = main(["plan", "--start", "-0.8", "1.0", "0.6", "--goal", *goal])
    out = capsys.readouterr()
    assert rc == 2
    lines = out.err.strip().splitlines()
    assert len(lines) == 1 and words in lines[0]
