"""The command line: the main job's files, and one-line errors for bad input."""

import json
import subprocess
import sys

import numpy as np
import pytest

from diagrams.cli.main import main

SUMMARY_KEYS = {
    "max_abs_torque_Nm",
    "max_tip_error_m",
    "final_tip_error_m",
    "final_joint_angles_rad",
    "max_joint_rate_rad_s",
    "saturated",
    "max_torque_rate_Nm_s",
    "min_clearance_m",
    "steady_contact_force_N",
    "max_contact_force_N",
    "contact_force_settled",
    "max_joint_limit_violation_rad",
    "orbit_angle_range_rad",
    "max_reference_tip_deviation_m",
    "integrator_steps",
    "gain_updates",
    "sim_time_s",
    "wall_time_s",
}
PROVENANCE_KEYS = {"scenario", "scenario_source", "overrides", "versions", "command_line", "finished_utc"}


def test_simulate_writes_summary_log_and_plots(tmp_path, capsys):
    rc = main(["simulate", "--set", "sim_time_s=2", "--allow-truncated", "--plots", "all", "--output", str(tmp_path), "--quiet"])
    assert rc == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert set(summary) == SUMMARY_KEYS | PROVENANCE_KEYS
    assert len(summary["max_abs_torque_Nm"]) == 4 and len(summary["final_joint_angles_rad"]) == 4
    assert summary["gain_updates"] == 9  # t = 0, 0.25, ..., 2.0
    assert summary["sim_time_s"] == 2.0
    log = np.load(tmp_path / "log.npz")
    assert set(log.files) == {"t", "q", "v", "tau", "tau_applied", "tip", "tip_desired", "q_desired", "v_desired", "gain_update_times"}
    assert log["q"].shape == (len(log["t"]), 4) and log["tip"].shape == (len(log["t"]), 3)
    # the summary is at full resolution: every logged sample is within it
    assert np.all(np.abs(log["tau"]).max(axis=0) <= np.array(summary["max_abs_torque_Nm"]) + 1e-12)
    for png in ("overview.png", "tip.png", "torques.png", "joints.png"):
        data = (tmp_path / png).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    out = capsys.readouterr().out
    assert "peak |torque| (Nm)" in out and "gain updates" in out


def test_simulate_prints_progress(tmp_path, capsys):
    assert main(["simulate", "--set", "duration_s=1", "--no-plots", "--output", str(tmp_path)]) == 0
    err = capsys.readouterr().err
    assert "simulating ...   0.0%" in err and "simulating ... 100.0%  (t =    2.000 s)" in err


@pytest.mark.parametrize(
    "args, match",
    [
        (["simulate", "--set", "omega_rad_s=-1"], "'omega_rad_s' must be in [0.001, 1000] rad/s"),
        (["simulate", "--scenario", "nope"], "unknown scenario 'nope'"),
        (["simulate", "--set", "bogus=1"], "unknown scenario field 'bogus'"),
        (["ik", "--tip", "3", "0", "0"], "reachable distances are"),
    ],
)
def test_bad_input_exits_2_with_one_line(args, match, capsys, tmp_path):
    rc = main(args + (["--output", str(tmp_path)] if args[0] == "simulate" else []))
    assert rc == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and match in err and "Traceback" not in err


def test_the_installed_command_runs(tmp_path):
    """The console script itself, as a user runs it (exit status and stderr)."""
    exe = [sys.executable, "-m", "diagrams.cli"]
    ok = subprocess.run(exe + ["ik", "--json"], capture_output=True, text=True)
    assert ok.returncode == 0
    assert len(json.loads(ok.stdout)["solutions"]) == 4
    bad = subprocess.run(exe + ["simulate", "--set", "zeta=0", "--output", str(tmp_path)], capture_output=True, text=True)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "zeta" in bad.stderr


def test_ik_table(capsys):
    assert main(["ik", "--tip", "0.3", "0.2", "1.0", "--orbit-angle", "0.2"]) == 0
    out = capsys.readouterr().out
    assert "feasible orbit angles are [-0.411981, 0.411981]" in out
    assert out.count("e-1") >= 4  # four FK errors at round-off level
