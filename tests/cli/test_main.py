"""Tests of :mod:`diagrams.cli.main`: The ``redundant-arm`` command line."""

import base64
import contextlib
import io
import json
import math
import os
import re
import signal
import subprocess
import sys
import threading
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

from diagrams.arm.kinematics import forward_kinematics, inverse_kinematics
from diagrams.arm.seven_dof.drake_model import make_full_plant, tool_frame
from diagrams.arm.seven_dof.rigid_payload import payload_parameters, set_rigid_payload
from diagrams.cli.main import main
from diagrams.planning.pose_reference import full_resolved_rate_path
from diagrams.planning.joint_paths import SingularPathWarning
from diagrams.plots import plot_worker
from diagrams.simulation.validation import load_scenario, scenario_from_yaml

from helpers import CHROMIUM, GUI_BAR_ROWS, WINDOW, arm_masks, needs_chromium
import diagrams.cli.simulate_command as simulate_command


# --------------------------------------------------------------------------- #
# The command line: the main job's files, and one-line errors for bad input.
# --------------------------------------------------------------------------- #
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
    assert set(summary) == SUMMARY_KEYS | PROVENANCE_KEYS | {"warnings"}
    assert summary["warnings"] == []  # a clean run: nothing to warn about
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


# --------------------------------------------------------------------------- #
# Bad input over every subcommand and the YAML loader: one line, exit 2, nothing written.
#
# Each case is run through ``diagrams.cli.main`` in a fresh working folder, and
# asserts the contract of the README's "Exit statuses": status 2, exactly one
# line on stderr, which names the offending value, no traceback, and no file or
# folder created.  A few cases are also run as a real process (the console
# script) to check the same from outside.
# --------------------------------------------------------------------------- #
# --------------------------------------------------------------------------- #
# The table: (argv, text that the one stderr line must contain)
# --------------------------------------------------------------------------- #
SIM = ["simulate", "--quiet", "--no-plots"]


CASES = [
    # --- argparse, every subcommand ------------------------------------------
    (["frobnicate"], "invalid choice: 'frobnicate'"),
    ([], "the following arguments are required: command"),
    (["ik", "--tip", "1", "1"], "argument --tip: expected 3 arguments"),
    (["ik", "--tip", "1", "1", "x"], "tip coordinate must be a number, got 'x'"),
    (["ik", "--tip", "1", "1", "nan"], "tip coordinate must be finite, got 'nan'"),
    (["ik", "--tip", "inf", "0", "0"], "tip coordinate must be finite, got 'inf'"),
    (["ik", "--tip", "-inf", "0", "0"], "tip coordinate must be finite, got '-inf'"),
    (["ik", "--orbit-angle", "abc"], "orbit angle must be a number, got 'abc'"),
    (["ik", "--orbit-angle"], "argument --orbit-angle: expected one argument"),
    (["ik", "--bogus"], "unrecognized arguments: --bogus"),
    (["ik", "--tip", "3", "0", "0"], "reachable distances are [0, 2] m"),
    (["ik", "--tip", "0", "0", "2.0000001"], "reachable distances are [0, 2] m"),
    (["ik", "--tip", "0", "0", "1.2", "--orbit-angle", "0.5"], "orbit angle 0.5 rad is infeasible at tip [0.0, 0.0, 1.2]"),
    (["ik", "--tip", "0.3", "0.2", "1.0", "--orbit-angle", "-1e-0"], "orbit angle -1 rad is infeasible"),
    (["poles"], "the following arguments are required: --q"),
    (["poles", "--q", "0", "1", "0"], "argument --q: expected 4 arguments"),
    (["poles", "--q", "0", "1", "0", "1", "--omega", "-1e-3"], "--omega must be in [0.001, 1000] rad/s, got -0.001"),
    (["poles", "--q", "0", "1", "0", "1", "--omega", "1e300"], "--omega must be in [0.001, 1000] rad/s, got 1e+300"),
    (["poles", "--q", "0", "1", "0", "1", "--zeta", "0"], "--zeta must be in [0.001, 100], got 0"),
    (["poles", "--q", "0", "1", "0", "1", "--zeta", "1e5"], "--zeta must be in [0.001, 100], got 100000"),
    (["poles", "--q", "0", "1", "0", "nan"], "joint angle must be finite, got 'nan'"),
    (["poles", "--q", "0", "1", "0", "1", "--modal-poles", "1", "1"], "--modal-poles needs 8 numbers"),
    (["poles", "--q", "0", "1", "0", "1", "--modal-poles", "1", "1", "2", "1", "3", "1", "4", "-2e-1"], "--modal-poles ζ4 must be in"),
    (["poles", "--q", "0", "1", "0", "1", "--modal-poles", "1", "1", "2", "1", "3e3", "1", "4", "1"], "--modal-poles ω3 must be in"),
    (["poles", "--q", "0", "1", "0", "1", "--omega", "2", "--modal-poles", "1", "1", "2", "1", "3", "1", "4", "1"], "not both"),
    (["stiffness"], "the following arguments are required: --tip"),
    (["stiffness", "--tip", "3", "0", "0"], "reachable distances are"),
    (["stiffness", "--tip", "0.5", "0.5", "0.5", "--omega", "0"], "--omega must be in [0.001, 1000] rad/s, got 0"),
    (["stiffness", "--tip", "0.5", "0.5", "0.5", "--elbow", "2"], "must be +1 or -1, got '2'"),
    (["stiffness", "--tip", "0.5", "0.5", "0.5", "--shoulder", "0"], "must be +1 or -1, got '0'"),
    (["stiffness", "--tip", "0", "0", "1.2", "--orbit-angle", "1"], "orbit angle 1 rad is infeasible"),
    (["payload-scaling"], "the following arguments are required: --payload"),
    (["payload-scaling", "--payload", "0"], "payload mass must be in (0, 100] kg, got 0.0"),
    (["payload-scaling", "--payload", "-5e1"], "payload mass must be in (0, 100] kg, got -50.0"),
    (["payload-scaling", "--payload", "150"], "payload mass must be in (0, 100] kg, got 150.0"),
    (["payload-scaling", "--payload", "nan"], "payload must be finite, got 'nan'"),
    (["payload-scaling", "--payload", "10", "--scenario", "nope"], "unknown scenario 'nope'"),
    (["payload-scaling", "--payload", "10", "--scenario", "{inputs}/same_point.yaml"], "nothing to scale against"),
    (["orbit"], "the following arguments are required: --tip"),
    (["orbit", "--tip", "3", "0", "0"], "reachable distances are [0, 2] m"),
    (["orbit", "--tip", "0.3", "0.2", "nan"], "tip coordinate must be finite, got 'nan'"),
    (["orbit", "--tip", "0.3", "0.2", "1.0", "--joint-limits", "1", "2", "3"], "--joint-limits needs 8 numbers"),
    (["orbit", "--tip", "0.3", "0.2", "1.0", "--joint-limits", "-1", "1", "-1", "1", "-1", "1", "2", "1"], "elbow_pitch limits need lo <= hi, got [2, 1]"),
    (["orbit", "--tip", "0.3", "0.2", "1.0", "--joint-limits", "-1e-1", "1", "-1", "1", "-1", "1", "-inf", "1"], "joint limit must be finite, got '-inf'"),
    (["margins", "--omega", "0"], "--omega must be in [0.001, 1000] rad/s, got 0"),
    (["margins", "--delay-s", "-1"], "--delay-s must be in [0, 10] s, got '-1'"),
    (["margins", "--rate-hz", "0"], "--rate-hz must be in [0.01, 1e+06] Hz, got '0'"),
    (["margins", "--drive-bandwidth-hz", "1e9"], "--drive-bandwidth-hz must be in [0.001, 1e+06] Hz, got '1e9'"),
    (["margins", "--pade-order", "20"], "--pade-order must be in [1, 10], got '20'"),
    (["plan", "--start", "0", "0", "0"], "the following arguments are required: --goal"),
    (["plan", "--start", "-0.8", "1", "0.6", "--goal", "-0.8", "1", "0.6"], "coincide (distance 0 m < 1e-9 m)"),
    (["plan", "--start", "-0.8", "1", "0.6", "--goal", "3", "0", "0"], "'goal': tip position [3.0, 0.0, 0.0] is at distance 3 m"),
    (["plan", "--start", "-0.8", "1", "0.6", "--goal", "0.6", "1.2", "-0.8", "--torque-fraction", "2"], "--torque-fraction must be in [0, 1] of 200 Nm, got '2'"),
    (["plan", "--start", "-0.8", "1", "0.6", "--goal", "0.6", "1.2", "-0.8", "--payload", "-5"], "--payload must be in [0, 100] kg, got '-5'"),
    (["teleop", "--arm", "wrist"], "invalid choice: 'wrist'"),
    (["teleop", "--duration", "-1"], "--duration must be in [0, 86400] s, got '-1'"),
    (["sweep", "{inputs}/missing.yaml", "--output", "{inputs}/sw"], "missing.yaml' does not exist"),
    (["sweep", "bandwidth_rule", "--output", "{inputs}/sw", "--workers", "0"], "must be an integer >= 1, got '0'"),
    (["sweep-plot", "{inputs}/nothing"], "no sweep results in"),
    (["ik", "--arm", "full", "--tip", "5", "0", "0", "--rpy", "0", "0", "0"], "wrist centre [5.0, 0.0, -0.2] is at distance"),
    (["ik", "--rpy", "0", "0", "0"], "--rpy 0 0 0 needs --arm full"),
    (["ik", "--arm", "full", "--rpy", "0", "nan", "0"], "rpy angle must be finite, got 'nan'"),
    # --- simulate: options ---------------------------------------------------
    (SIM + ["--scenario", "nope"], "unknown scenario 'nope'; shipped scenarios are fig4"),
    (SIM + ["--scenario", "fig4.yaml"], "scenario file 'fig4.yaml' does not exist"),
    (SIM + ["--scenario", "./fig5"], "scenario file './fig5' is a folder; give a .yaml file"),
    (SIM + ["--scenario", "./fig6"], "scenario file './fig6' does not exist"),
    (SIM + ["--output", "{inputs}/a_file"], "exists and is not a folder"),
    (SIM + ["--output", "{inputs}/a_file/sub"], "is a file, not a folder"),
    (SIM + ["--html", "{inputs}"], "is a folder; give a file path"),
    (SIM + ["--html", "{inputs}/a_file/replay.html"], "is a file, not a folder"),
    (SIM + ["--wait", "5"], "--wait needs --meshcat"),
    (SIM + ["--meshcat", "--wait", "-1"], "--wait must be in [0, 86400] s, got '-1'"),
    (SIM + ["--plots", "some"], "argument --plots: invalid choice: 'some'"),
    (SIM + ["--set"], "argument --set: expected one argument"),
    (SIM + ["--set", "omega_rad_s"], "override 'omega_rad_s' must have the form key=value"),
    (SIM + ["--set", "=3"], "override '=3' has an empty field name"),
    (SIM + ["--set", "gain_update..mode=periodic"], "has an empty field name"),
    (SIM + ["--set", "start=[1, 2"], "cannot parse value"),
    # --- simulate: scenario fields ------------------------------------------
    (SIM + ["--set", "bogus=1"], "unknown scenario field 'bogus'"),
    (SIM + ["--set", "gain_update.mod=1"], "unknown scenario field 'gain_update.mod'"),
    (SIM + ["--set", "simulator.acuracy=1"], "unknown scenario field 'simulator.acuracy'"),
    (SIM + ["--set", "omega_rad_s=-1"], "'omega_rad_s' must be in [0.001, 1000] rad/s, got -1.0"),
    (SIM + ["--set", "omega_rad_s=1e6"], "'omega_rad_s' must be in [0.001, 1000] rad/s, got 1000000.0"),
    (SIM + ["--set", "omega_rad_s=.nan"], "'omega_rad_s' must be in [0.001, 1000] rad/s, got nan"),
    (SIM + ["--set", "omega_rad_s=abc"], "'omega_rad_s' must be a number, got 'abc'"),
    (SIM + ["--set", "zeta=0"], "'zeta' must be in [0.001, 100], got 0.0"),
    (SIM + ["--set", "zeta=1e9"], "'zeta' must be in [0.001, 100], got 1000000000.0"),
    (SIM + ["--set", "duration_s=0"], "'duration_s' must be in [0.001, 100000] s, got 0.0"),
    (SIM + ["--set", "duration_s=-10"], "'duration_s' must be in [0.001, 100000] s, got -10.0"),
    (SIM + ["--set", "duration_s=.inf"], "'duration_s' must be in [0.001, 100000] s, got inf"),
    (SIM + ["--set", "sim_time_s=-2"], "'sim_time_s' must be finite and > 0 s"),
    (SIM + ["--set", "sim_time_s=5"], "'sim_time_s' = 5 s is shorter than duration_s = 10 s"),
    (SIM + ["--set", "duration_s=30", "--set", "sim_time_s=20"], "'sim_time_s' = 20 s is shorter than duration_s = 30 s"),
    (SIM + ["--set", "start=[1,2]"], "'start' must be 3 finite coordinates (m), got [1.0, 2.0]"),
    (SIM + ["--set", "start=hello"], "'start' must be a list, got 'hello'"),
    (SIM + ["--set", "start=[3,0,0]"], "'start': tip position [3.0, 0.0, 0.0] is at distance 3 m"),
    (SIM + ["--set", "goal=[0,0,0.0]"], "the path passes a kinematic singularity at 100.0% of the way"),
    (SIM + ["--set", "goal=[0.0,0.0,2.0]"], "kinematic singularity"),
    (SIM + ["--set", "payload_mass_kg=120"], "'payload_mass_kg' must be in [0, 100] kg, got 120.0"),
    (SIM + ["--set", "payload_mass_kg=-1"], "'payload_mass_kg' must be in [0, 100] kg, got -1.0"),
    (SIM + ["--set", "model_payload=3"], "'model_payload' must be true or false, got 3"),
    (SIM + ["--set", "gain_update=3"], "'gain_update' must be a mapping of fields, got 3"),
    (SIM + ["--set", "gain_update.mode=sometimes"], "'gain_update.mode' must be one of periodic, pitch_angle, continuous"),
    (SIM + ["--set", "gain_update.period_s=0"], "'gain_update.period_s' must be finite and > 0 s"),
    (SIM + ["--set", "gain_update.period_s=1e-6"], "above the bound of 5e+05; change that, or pass --allow-long"),
    (SIM + ["--set", "gain_update.threshold_deg=-5"], "'gain_update.threshold_deg' must be in [1e-06, 180] deg"),
    (SIM + ["--set", "gain_update.threshold_deg=400"], "'gain_update.threshold_deg' must be in [1e-06, 180] deg, got 400.0"),
    (SIM + ["--set", "gain_update.check_period_s=0"], "'gain_update.check_period_s' must be finite and > 0 s"),
    (SIM + ["--set", "redundancy.scheme=magic"], "'redundancy.scheme' must be one of orbit_angle, pseudo_inverse"),
    (SIM + ["--set", "redundancy.elbow=0"], "'redundancy.elbow' must be +1 or -1, got 0"),
    (SIM + ["--set", "redundancy.shoulder=2"], "'redundancy.shoulder' must be +1 or -1, got 2"),
    (SIM + ["--set", "redundancy.orbit_angle_rad=.inf"], "'redundancy.orbit_angle_rad' must be finite"),
    (SIM + ["--set", "start=[0.3,0.2,1.0]", "--set", "redundancy.orbit_angle_rad=1.5"], "the path leaves the region where θ3 = 1.5 rad is feasible at 0.0% of the way"),
    (SIM + ["--set", "modal_poles=[{omega_rad_s: 1}]"], "'modal_poles' must list 4 poles"),
    (SIM + ["--set", "modal_poles=[{omega_rad_s: 1},{omega_rad_s: 1},{omega_rad_s: 1},{omega_rad_s: -1}]"], "'modal_poles[3].omega_rad_s' must be in"),
    (SIM + ["--set", "modal_poles=[{omega_rad_s: 1},{omega_rad_s: 1},{omega_rad_s: 1},{zeta: 0}]"], "'modal_poles[3].zeta' must be in"),
    (SIM + ["--set", "log_period_s=0"], "'log_period_s' must be finite and > 0 s"),
    (SIM + ["--set", "log_period_s=1e-6"], "(set by the log clock of 1e-06 s), above the bound"),
    (SIM + ["--set", "log_at=step"], "'log_at' must be one of clock, steps; got 'step'"),
    (SIM + ["--set", "log_at=1"], "scenario field 'log_at' must be a string, got 1"),
    (SIM + ["--set", "simulator.integration_scheme=rk9"], "'simulator.integration_scheme' must be one of"),
    (SIM + ["--set", "simulator.max_step_size=0"], "'simulator.max_step_size' must be finite and > 0 s"),
    (SIM + ["--set", "simulator.max_step_size=1e-6"], "(set by simulator.max_step_size = 1e-06 s), above the bound"),
    (SIM + ["--set", "simulator.accuracy=-1"], "'simulator.accuracy' must be finite and > 0"),
    (SIM + ["--set", "simulator.start_time=1"], "'simulator.start_time' must be 0 s, got 1.0"),
    (
        SIM + ["--set", "simulator.integration_scheme=explicit_euler", "--set", "simulator.use_error_control=false", "--set", "omega_rad_s=1000"],
        "explicit_euler with fixed steps of 0.01 s is unstable at the closed-loop pole -1000",
    ),
    (
        SIM + ["--set", "simulator.integration_scheme=explicit_euler", "--set", "simulator.use_error_control=false", "--set", "zeta=0.001"],
        "explicit_euler with fixed steps of 0.01 s is unstable at the closed-loop pole -0.0024+2.4j",
    ),
    (SIM + ["--set", "description=[1]"], "'description' must be a string, got [1]"),
    (SIM + ["--set", "controller.rate_hz=0"], "'controller.rate_hz' must be in [0.1, 100000] Hz, got 0.0"),
    (SIM + ["--set", "controller.delay_samples=2"], "'controller.delay_samples' = 2 needs controller.rate_hz"),
    (SIM + ["--set", "controller.rate_hz=100", "--set", "controller.delay_samples=-1"], "'controller.delay_samples' must be in [0, 10000], got -1"),
    (SIM + ["--set", "controller.rate_hz=1e5"], "(set by controller.rate_hz = 100000 Hz), above the bound"),
    (SIM + ["--set", "motor.model=servo"], "'motor.model' must be one of none, first_order, dc; got 'servo'"),
    (SIM + ["--set", "motor.model=dc", "--set", "motor.dc.gear_ratio=0"], "'motor.dc.gear_ratio' must be in [1, 10000], got 0.0"),
    (SIM + ["--set", "sensor.counts_per_rev=2"], "'sensor.counts_per_rev' must be null or an integer in [4, 2147483648], got 2"),
    (SIM + ["--set", "motor.model=first_order", "--set", "motor.bandwidth_hz=0"], "'motor.bandwidth_hz' must be in [0.01, 10000] Hz, got 0.0"),
    (SIM + ["--set", "obstacles=[{sphere: {center: [0,1], radius: 0.2}}]"], "'obstacles[0].sphere.center' must be 3 finite numbers (m)"),
    (SIM + ["--set", "obstacles=[{}]"], "'obstacles[0]' must give exactly one of sphere, box, cylinder; got none"),
    (SIM + ["--set", "obstacles=[{sphere: {radius: -1}}]"], "'obstacles[0].sphere.radius' must be finite and > 0 m, got -1.0"),
    (SIM + ["--set", "obstacles=[{sphere: {}, box: {}}]"], "got sphere, box"),
    (SIM + ["--set", "obstacles=[{cone: {}}]"], "unknown scenario field 'obstacles[0].cone'; allowed: sphere, box, cylinder"),
    (SIM + ["--set", "obstacles=[{box: {size: [1,0,1]}}]"], "'obstacles[0].box.size' must be 3 finite positive numbers (m)"),
    (SIM + ["--set", "obstacles=[{cylinder: {length: .nan}}]"], "'obstacles[0].cylinder.length' must be finite and > 0 m"),
    (SIM + ["--set", "obstacles=[{box: {rpy: [0, 0]}}]"], "'obstacles[0].box.rpy' must be 3 finite numbers (rad)"),
    (SIM + ["--set", "obstacles=3"], "'obstacles' must be a list, got 3"),
    (SIM + ["--set", "joint_limits_rad=[[0,1]]"], "'joint_limits_rad' must be 4 [lo, hi] pairs (rad)"),
    (SIM + ["--set", "joint_limits_rad=[[-1,1],[-1,1],[-1,1],[-1,1]]"], "the path violates 'joint_limits_rad' at 0.0% of the way"),
    (SIM + ["--set", "allow_truncated_run=maybe"], "'allow_truncated_run' must be true or false, got 'maybe'"),
    # --- the YAML loader ------------------------------------------------------
    (SIM + ["--scenario", "{inputs}/list.yaml"], "must hold a mapping of scenario fields (key: value), got a list"),
    (SIM + ["--scenario", "{inputs}/scalar.yaml"], "must hold a mapping of scenario fields (key: value), got the value '42'"),
    (SIM + ["--scenario", "{inputs}/duplicate.yaml"], "duplicate key 'omega_rad_s' at line 2 (first at line 1)"),
    (SIM + ["--scenario", "{inputs}/nested_duplicate.yaml"], "duplicate key 'gain_update.period_s' at line 3"),
    (SIM + ["--scenario", "{inputs}/binary.yaml"], "binary.yaml' is not a text file"),
    (SIM + ["--scenario", "{inputs}/latin1.yaml"], "latin1.yaml' is not UTF-8 text (byte 0xe9 at offset 16)"),
    (SIM + ["--scenario", "{inputs}/broken.yaml"], "broken.yaml': cannot parse YAML at line 2"),
    (SIM + ["--scenario", "{inputs}/tabs.yaml"], "tabs.yaml': cannot parse YAML"),
    (SIM + ["--scenario", "{inputs}/unknown_field.yaml"], "unknown scenario field 'omega'"),
    (SIM + ["--scenario", "{inputs}/wrong_type.yaml"], "'duration_s' must be a number, got [10]"),
    (SIM + ["--scenario", "{inputs}/folder.yaml"], "folder.yaml' is a folder; give a .yaml file"),
    (SIM + ["--scenario", "{inputs}/missing.yaml"], "missing.yaml' does not exist"),
    (SIM + ["--scenario", "{inputs}/gain_update_list.yaml"], "'gain_update' must be a mapping of fields"),
]


INPUT_FILES = {
    "list.yaml": b"- 1\n- 2\n",
    "scalar.yaml": b"42\n",
    "duplicate.yaml": b"omega_rad_s: 2\nomega_rad_s: 3\n",
    "nested_duplicate.yaml": b"gain_update:\n  period_s: 0.25\n  period_s: 0.5\n",
    "binary.yaml": bytes(range(256)),
    "latin1.yaml": "description: caf\u00e9\n".encode("latin-1"),
    "broken.yaml": b"start: [1, 2\ngoal: [0, 0, 1]\n",
    "tabs.yaml": b"gain_update:\n\tmode: periodic\n",
    "unknown_field.yaml": b"omega: 2.4\n",
    "wrong_type.yaml": b"duration_s: [10]\n",
    "gain_update_list.yaml": b"gain_update: [1, 2]\n",
    "same_point.yaml": b"start: [0.6, 1.2, -0.8]\ngoal: [0.6, 1.2, -0.8]\n",
    "a_file": b"not a folder\n",
}


@pytest.fixture(scope="module")
def inputs(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("inputs")
    for name, data in INPUT_FILES.items():
        (d / name).write_bytes(data)
    (d / "folder.yaml").mkdir()
    return d


def _tree(root: Path) -> set:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


def test_the_table_is_large_and_covers_every_subcommand():
    assert len(CASES) >= 80
    commands = {argv[0] for argv, _ in CASES if argv}
    assert {"ik", "orbit", "poles", "stiffness", "payload-scaling", "simulate", "margins", "plan", "teleop", "sweep", "sweep-plot"} <= commands


@pytest.mark.parametrize("argv, expected", CASES, ids=[" ".join(a)[:60] for a, _ in CASES])
def test_bad_input(argv, expected, inputs, tmp_path, monkeypatch, capsys):
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    (work / "fig5").mkdir()  # a folder named like a shipped scenario must not shadow it
    before_inputs = _tree(inputs)
    argv = [a.replace("{inputs}", str(inputs)) for a in argv]
    if argv and argv[0] == "simulate" and "--output" not in argv:
        argv += ["--output", str(work / "out")]
    rc = main(argv)
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert rc == 2, f"exit status {rc}; stderr: {captured.err!r}"
    assert len(lines) == 1, f"expected one line on stderr, got {lines!r}"
    assert expected in lines[0], f"{expected!r} not in {lines[0]!r}"
    assert "Traceback" not in captured.err
    assert _tree(work) == {"fig5"}, f"files written: {_tree(work)}"
    assert _tree(inputs) == before_inputs


@pytest.mark.parametrize(
    "argv",
    [
        ["ik", "--orbit-angle", "-1e-3"],
        ["ik", "--tip", "-8e-1", "1", "0.6"],
        ["ik", "--tip", "-.8", "1E0", "6e-1", "--orbit-angle", "-0.0"],
        ["stiffness", "--tip", "-8e-1", "1", "0.6", "--orbit-angle", "-1E-2"],
        ["poles", "--q", "-1e-1", "1", "-2e-1", "-1", "--omega", "2.4e0"],
    ],
)
def test_every_float_spelling_is_a_value(argv, capsys):
    """argparse alone refuses '-1e-3' as 'expected one argument'."""
    assert main(argv) == 0, capsys.readouterr().err


def test_orbit_angles_are_wrapped_in_every_output(capsys):
    import json
    import math

    assert main(["ik", "--tip", "0.3", "0.2", "1.0", "--orbit-angle", str(0.2 + 4 * math.pi), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["orbit_angle_rad"] == pytest.approx(0.2, abs=1e-12)
    for sol in out["solutions"]:
        assert all(-math.pi < a <= math.pi for a in sol["q_rad"])
        assert sol["fk_error_m"] < 1e-12
    for lo, hi in out["feasible_orbit_intervals_rad"]:
        assert -math.pi <= lo <= hi <= math.pi


def test_the_boundary_is_inclusive_on_the_z_axis(capsys):
    """Only θ3 = 0 and π are feasible on the z axis; both are accepted, π as the float nearest it."""
    import json
    import math

    for angle in ("0", repr(math.pi), repr(-math.pi)):
        assert main(["ik", "--tip", "0", "0", "1.2", "--orbit-angle", angle, "--json"]) == 0
        out = json.loads(capsys.readouterr().out)
        assert abs(out["orbit_angle_rad"]) in (0.0, math.pi)
        assert all(s["fk_error_m"] < 1e-12 for s in out["solutions"])


def test_the_console_script_reports_in_one_line(tmp_path, inputs):
    """The same contract seen from outside: a real process, its stderr and status."""
    exe = [sys.executable, "-m", "diagrams.cli"]
    for argv, expected in [
        (["simulate", "--set", "zeta=0", "--output", str(tmp_path / "o")], "'zeta' must be in"),
        (["simulate", "--scenario", str(inputs / "list.yaml"), "--output", str(tmp_path / "o")], "got a list"),
        (["ik", "--tip", "1", "1"], "expected 3 arguments"),
    ]:
        proc = subprocess.run(exe + argv, capture_output=True, text=True, cwd=tmp_path, timeout=120)
        assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and expected in proc.stderr, proc.stderr
        assert "Traceback" not in proc.stderr
    assert not (tmp_path / "o").exists()


def test_a_closed_pipe_exits_quietly(tmp_path):
    """``simulate | head -2``: no BrokenPipeError, status 0, and the files are complete."""
    cmd = f"{sys.executable} -m diagrams.cli simulate --set duration_s=1 --no-plots --output {tmp_path / 'o'} | head -1"
    proc = subprocess.run(["bash", "-o", "pipefail", "-c", cmd], capture_output=True, text=True, timeout=120)
    assert "Traceback" not in proc.stderr and "BrokenPipe" not in proc.stderr, proc.stderr
    assert proc.returncode == 0
    assert proc.stdout.count("\n") == 1
    assert (tmp_path / "o" / "summary.json").is_file() and (tmp_path / "o" / "log.npz").is_file()


def test_divergence_is_one_line_with_its_own_status_and_writes_nothing(tmp_path, monkeypatch, capsys):
    """A fault injected into the gains (NaN from the 3rd update on) must be reported as a
    divergence at that update's time, t = 0.5 s, with status 3 and no files."""
    import numpy as np

    import diagrams.systems.gain_updater as gu

    real = gu.GainUpdater._gains_in  # every gain computation of a context goes through it
    calls = []

    def faulty(self, context, q):
        calls.append(1)
        g = real(self, context, q)
        return g * np.nan if len(calls) >= 3 else g

    monkeypatch.setattr(gu.GainUpdater, "_gains_in", faulty)
    out = tmp_path / "out"
    rc = main(["simulate", "--quiet", "--no-plots", "--output", str(out)])
    err = capsys.readouterr().err.splitlines()
    assert rc == 3
    assert len(err) == 1 and "simulation diverged at t = 0.5 s" in err[0] and "Hint:" in err[0], err
    assert not out.exists() and not any(p.name.startswith(".out.tmp") for p in tmp_path.iterdir())


# --------------------------------------------------------------------------- #
# The numbers the ``ik`` and ``poles`` subcommands print, against hand derivations and Drake.
#
# * ``ik``: the feasible orbit interval at p = (0.3, 0.2, 1.0) m by hand (L1 = L2 = 1):
#   r² = 1.13, cos θ4 = (1.13 − 2)/2 = −0.435, so |sin θ3| ≤ ρ/|s4| with
#   ρ = √0.13; every solution has θ3 as asked and reaches p (rotation matrices);
#   the table prints the JSON's angles in degrees to its 3 decimals.
# * ``poles``: the modal inertias are the eigenvalues of Drake's M(q), and the
#   closed-loop poles are −ζω ± ω√(ζ² − 1) of each mode, written out (1e-8).
# --------------------------------------------------------------------------- #
TIP = (0.3, 0.2, 1.0)


def Rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def Ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def fk_rot(q):
    z = np.array([0.0, 0.0, 1.0])
    return Rz(q[0]) @ Ry(q[1]) @ (z + Rz(q[2]) @ Ry(q[3]) @ z)


@pytest.mark.parametrize("theta3", [0.2, -0.35, math.pi - 0.1])
def test_ik_json_by_hand(capsys, theta3):
    assert main(["ik", "--tip", *map(str, TIP), "--orbit-angle", repr(theta3), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    alpha = math.asin(math.sqrt(0.13) / math.sqrt(1 - 0.435**2))
    assert d["complete_orbit"] is False
    # |θ3| ≤ α or |θ3 − π| ≤ α, reported inside (−π, π]: the second interval is split at ±π
    np.testing.assert_allclose(
        d["feasible_orbit_intervals_rad"], [(-math.pi, -math.pi + alpha), (-alpha, alpha), (math.pi - alpha, math.pi)], atol=1e-12
    )
    assert {(s["elbow"], s["shoulder"]) for s in d["solutions"]} == {(1, 1), (1, -1), (-1, 1), (-1, -1)}
    for s in d["solutions"]:
        q = np.array(s["q_rad"])
        assert q[2] == pytest.approx(theta3, abs=1e-15)
        assert np.sign(q[3]) == s["elbow"]
        assert abs(q[3]) == pytest.approx(math.acos(-0.435), abs=1e-12)
        np.testing.assert_allclose(fk_rot(q), TIP, atol=1e-12)
        assert s["fk_error_m"] < 1e-12


def test_ik_table_prints_the_json_in_degrees(capsys):
    argv = ["ik", "--tip", *map(str, TIP), "--orbit-angle", "0.2"]
    assert main([*argv, "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert main(argv) == 0
    out = capsys.readouterr().out
    for s in d["solutions"]:
        text = f"{s['elbow']:+5d} {s['shoulder']:+8d}   " + " ".join(f"{x:8.3f}" for x in np.degrees(s["q_rad"]))
        assert text in out


def test_ik_infeasible_orbit_angle_is_refused(capsys):
    assert main(["ik", "--tip", *map(str, TIP), "--orbit-angle", "1.0"]) == 2
    err = capsys.readouterr().err
    assert "orbit angle 1 rad is infeasible" in err and len(err.strip().splitlines()) == 1


def test_cli_positioning_default_is_unchanged(capsys):
    assert main(["ik", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert len(out["solutions"]) == 4
    assert set(out["solutions"][0]) == {"elbow", "shoulder", "q_rad", "fk_error_m"}
    assert main(["ik", "--arm", "positioning", "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == out


@pytest.mark.parametrize(
    "args, match",
    [(["ik", "--arm", "wrist"], "invalid choice: 'wrist'"), (["ik", "--arm", "full", "--rpy", "0", "nan", "0"], "rpy angle must be finite, got 'nan'")],
)
def test_cli_bad_arm_or_rpy_is_an_argparse_error(args, match, capsys):
    assert main(args) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and match in err[0]


POSES = """
arm: full
start: [0.7, 0.9, 0.5]
goal: [-0.6, 1.1, -0.5]
start_rpy: [1.5, 0.0, 3.14]
goal_rpy: [3.0, -0.8, 1.57]
duration_s: 10.0
"""


BRANCH = "orbit_angle_rad: 0.3, elbow: -1, shoulder: 1, wrist: 1"


#: Tool along the radius, passing 1 cm inside the stretched arm sideways: θ6 ≈ 0.03 rad.
GRAZE = """
arm: full
start: [2.19, -0.2, 0.0]
goal: [2.19, 0.2, 0.0]
start_rpy: [0.0, 1.5707963267948966, -0.09106]
goal_rpy: [0.0, 1.5707963267948966, 0.09106]
duration_s: 10.0
"""


def _scenario(text, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SingularPathWarning)
        return scenario_from_yaml(text, **kw)


# --------------------------------------------------------------------------- #
# The CLI: a run of each scheme, and bad values
# --------------------------------------------------------------------------- #
@pytest.mark.parametrize("scheme", ["damped_least_squares", "null_space"])
def test_simulate_cli_runs_each_scheme_on_the_full_arm(scheme, tmp_path):
    out = tmp_path / "out"
    rc = main(["simulate", "--quiet", "--no-plots", "--scenario", "full_move_and_turn", "--set", f"redundancy.scheme={scheme}",
               "--output", str(out)])
    assert rc == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["arm"] == "full" and summary["scenario"]["redundancy"]["scheme"] == scheme
    assert len(summary["final_joint_angles_rad"]) == 7
    # the run ends at the goal pose (the reference does, and the loop settles in the extra 10 s)
    assert summary["final_tip_error_m"] < 1e-6 and summary["final_orientation_error_rad"] < 1e-6
    assert summary["max_reference_tip_deviation_m"] < 1e-9 and summary["max_reference_orientation_deviation_rad"] < 1e-9
    s = _scenario(POSES + f"redundancy: {{scheme: {scheme}, {BRANCH}}}\n")
    assert summary["final_joint_angles_rad"] == pytest.approx(full_resolved_rate_path(s).q[-1].tolist(), abs=1e-6)


def test_the_cli_prints_the_singularity_warning_once_on_the_full_arm(tmp_path, capsys):
    path = tmp_path / "graze.yaml"
    path.write_text(GRAZE + "redundancy: {scheme: damped_least_squares}\n")
    rc = main(["simulate", "--quiet", "--no-plots", "--scenario", str(path), "--output", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 0
    assert err.count("warning:") == 1 and "near the wrist singularity" in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert 1e-3 < summary["max_reference_tip_deviation_m"] < 0.02


N = 7


PAYLOAD = payload_parameters(25.0, [0.6, 0.5, 0.3], 0.12)


_PLANT = []


def plant_at(q, payload=PAYLOAD):
    """One shared 7-DOF plant (parsing the SDF takes 0.1 s), a fresh context per call."""
    if not _PLANT:
        _PLANT.append(make_full_plant())
    plant = _PLANT[0]
    ctx = plant.CreateDefaultContext()
    set_rigid_payload(plant, ctx, payload)
    plant.SetPositions(ctx, q)
    return plant, ctx


def test_simulate_cli_writes_the_full_arm_summary_and_plots(tmp_path, capsys):
    """`redundant-arm simulate --scenario full_move_and_turn`: summary.json has the orientation errors,
    log.npz has 7 joints, and the printed table names θ1..θ7."""
    import json

    out = tmp_path / "out"
    assert main(["simulate", "--quiet", "--scenario", "full_move_and_turn", "--output", str(out), "--plots", "overview"]) == 0
    printed = capsys.readouterr().out
    assert "θ1..θ7" in printed and "max orientation error (mrad)" in printed
    summary = json.loads((out / "summary.json").read_text())
    assert summary["arm"] == "full" and len(summary["max_abs_torque_Nm"]) == N
    assert 0 < summary["max_orientation_error_rad"] < 0.04 and summary["final_orientation_error_rad"] < 1e-6
    log = np.load(out / "log.npz")
    assert log["q"].shape[1] == N and log["tip"].shape[1] == 3
    # the logged tool positions are Drake's FK of the logged joints
    plant, ctx = plant_at(log["q"][-1])
    X = plant.CalcRelativeTransform(ctx, plant.world_frame(), tool_frame(plant))
    np.testing.assert_allclose(log["tip"][-1], X.translation(), atol=1e-12)
    assert (out / "overview.png").stat().st_size > 10_000


# --------------------------------------------------------------------------- #
# One ``simulate`` run read back from the files a user reads: log.npz, summary.json, the table.
#
# The fig4 run is made once through ``diagrams.cli.main``.  Expected values are
# independent of the code that wrote the files:
#
# * the logged velocities v are the time derivative of the logged angles q
#   (second-order central differences of the 10 ms samples; truncation
#   h² |q⃛|/6 ≈ 1e-7 rad/s, integrator error ~1e-6: tolerance 1e-4 rad/s,
#   away from the gain updates, where q̈ jumps), and
#   the arm is at rest at the end (|v| < 1e-5 rad/s after 2T with ω T = 24);
# * the desired tip is eq. (14) written out; the desired rates are the
#   derivative of the desired angles;
# * summary.json agrees with the log: the peaks are at least the logged ones
#   and (10 ms samples of a smooth signal) within 1 % of them, the final values
#   are those of the last sample, and the gain updates are ⌊t_end/0.25⌋ + 1;
# * every number printed in the table is summary.json's, to the printed digits.
# --------------------------------------------------------------------------- #
@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """fig4 through the CLI: (summary.json, log.npz, stdout)."""
    out = tmp_path_factory.mktemp("fig4")
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["simulate", "--output", str(out), "--quiet"])
    assert rc == 0
    summary = json.loads((out / "summary.json").read_text())
    log = dict(np.load(out / "log.npz"))
    return summary, log, buf.getvalue()


def test_logged_velocity_is_the_derivative_of_the_logged_angles(run):
    _, log, _ = run
    t, q, v = log["t"], log["q"], log["v"]
    assert np.abs(v).max() > 0.05  # the arm does move (rad/s)
    dq = np.gradient(q, t, axis=0, edge_order=2)
    # the acceleration jumps where the held gains change (every 0.25 s): skip the samples next to an update
    updates = log["gain_update_times"]
    keep = np.min(np.abs(t[:, None] - updates[None, :]), axis=1) > 0.015
    keep[[0, -1]] = False
    assert keep.sum() > 0.8 * len(t)
    np.testing.assert_allclose(v[keep], dq[keep], atol=1e-4)


def test_the_arm_is_at_rest_at_the_end(run):
    _, log, _ = run
    assert np.abs(log["v"][-1]).max() < 1e-5
    assert np.abs(log["v_desired"][-1]).max() == 0.0  # the path holds the goal after T


def test_desired_rates_are_the_derivative_of_the_desired_angles(run):
    _, log, _ = run
    t = log["t"]
    dqd = np.gradient(log["q_desired"], t, axis=0, edge_order=2)
    # the reference is smooth except at t = T (the quintic's jerk jumps); skip two samples there
    keep = np.abs(t - 10.0) > 0.025
    keep[[0, -1]] = False
    np.testing.assert_allclose(log["v_desired"][keep], dqd[keep], atol=1e-4)


def test_desired_tip_is_eq14(run):
    _, log, _ = run
    _, s = load_scenario("fig4")
    t = log["t"]
    tau = np.clip(t / s.duration_s, 0, 1)[:, None]
    shape = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    expected = np.array(s.start) + shape * (np.array(s.goal) - np.array(s.start))
    np.testing.assert_allclose(log["tip_desired"], expected, atol=1e-12)
    np.testing.assert_allclose(log["tip"], forward_kinematics(log["q"]), atol=1e-12)


def test_summary_agrees_with_the_log(run):
    summary, log, _ = run
    _, s = load_scenario("fig4")
    logged_peak = np.abs(log["tau"]).max(axis=0)
    peak = np.array(summary["max_abs_torque_Nm"])
    assert np.all(peak >= logged_peak - 1e-12) and np.all(peak <= logged_peak * 1.01 + 1e-12)
    err = np.linalg.norm(log["tip"] - log["tip_desired"], axis=1).max()
    assert err - 1e-12 <= summary["max_tip_error_m"] <= 1.01 * err + 1e-12
    np.testing.assert_allclose(summary["final_joint_angles_rad"], log["q"][-1], atol=1e-9)
    final_err = np.linalg.norm(forward_kinematics(np.array(summary["final_joint_angles_rad"])) - np.array(s.goal))
    assert summary["final_tip_error_m"] == pytest.approx(final_err, rel=1e-6, abs=1e-12)
    assert summary["final_tip_error_m"] < 1e-4
    # the arm ends where the IK of the goal puts it (θ3 = 0, the fig4 branch)
    q_goal = inverse_kinematics(s.goal, 0.0, -1, 1)
    d = (np.array(summary["final_joint_angles_rad"]) - q_goal + math.pi) % (2 * math.pi) - math.pi
    assert np.abs(d).max() < 1e-3
    assert summary["sim_time_s"] == pytest.approx(s.sim_time, abs=1e-9)
    assert summary["gain_updates"] == math.floor(s.sim_time / s.gain_update.period_s + 1e-9) + 1
    np.testing.assert_allclose(log["gain_update_times"], np.arange(summary["gain_updates"]) * 0.25, atol=1e-9)


def test_the_printed_table_is_summary_json(run):
    summary, _, out = run
    lines = out.splitlines()

    def row(label):
        (line,) = [line for line in lines if label in line]
        return [float(x) for x in re.findall(r"[-+]?\d+(?:\.\d+)?", line[line.index(label) + len(label):])]

    np.testing.assert_allclose(row("peak |torque| (Nm), θ1..θ4"), summary["max_abs_torque_Nm"], atol=0.0005 + 1e-12)
    np.testing.assert_allclose(row("final joint angles (deg), θ1..θ4"), np.degrees(summary["final_joint_angles_rad"]), atol=0.005 + 1e-12)
    assert row("max tip tracking error (mm)")[0] == pytest.approx(summary["max_tip_error_m"] * 1e3, abs=0.005 + 1e-12)
    assert row("final tip error (mm)")[0] == pytest.approx(summary["final_tip_error_m"] * 1e3, abs=0.00005 + 1e-12)
    assert row("gain updates")[0] == summary["gain_updates"]
    sim, wall = row("simulated / wall time (s)")[:2]
    assert sim == pytest.approx(summary["sim_time_s"], abs=0.005)


# --------------------------------------------------------------------------- #
# The ``--html`` replay of ``redundant-arm simulate``, opened in a real headless Chromium.
#
# The run is a short manoeuvre (T = 2 s, so that the arm crosses the whole path in
# the replay).  The checks:
#
# * the HTML is self-contained: no external script or stylesheet, every literal
#   ``fetch`` is a ``data:`` URL, and the embedded Meshcat commands hold the arm's
#   geometry and a recorded animation;
# * Chromium, with name resolution blocked (so nothing can come from the network),
#   draws it on a three.js WebGL canvas: the screenshot is not blank, has many
#   colours, and shows the SDF's link 2 blue, joint orange and payload red;
# * the replay plays: the payload is drawn in a different place early and late.
#
# Skipped, with the reason, when no Chromium is installed (Debian: ``apt-get
# install chromium``; or point ``REDUNDANT_ARM_CHROMIUM`` at a binary).
# --------------------------------------------------------------------------- #
#: Virtual time before the screenshots (ms): early (the replay has just started)
#: and late (the replay of the 2.5 s run has finished and is clamped at its end).
EARLY_MS, LATE_MS = 200, 6000


CHROMIUM_TIMEOUT_S = 120


# --------------------------------------------------------------------------- #
# Fixtures
# --------------------------------------------------------------------------- #
@pytest.fixture(scope="module")
def replay(tmp_path_factory) -> Path:
    """Run ``redundant-arm simulate --html`` in a subprocess and return the HTML file."""
    out = tmp_path_factory.mktemp("replay")
    html = out / "replay.html"
    script = Path(sys.executable).with_name("redundant-arm")
    cmd = [str(script)] if script.is_file() else [sys.executable, "-m", "diagrams.cli"]
    cmd += [
        "simulate",
        "--set", "duration_s=2",
        "--set", "sim_time_s=2.5",
        "--output", str(out / "run"),
        "--html", str(html),
        "--quiet",
    ]  # fmt: skip
    proc = subprocess.run(cmd, cwd=out, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    assert html.is_file(), f"{html} was not written; stdout:\n{proc.stdout}"
    return html


def _chromium(args, user_data_dir: Path) -> subprocess.CompletedProcess:
    cmd = [
        CHROMIUM,
        "--headless",
        "--no-sandbox",
        "--use-gl=angle",
        "--use-angle=swiftshader",
        "--enable-unsafe-swiftshader",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--no-first-run",
        "--host-resolver-rules=MAP * ~NOTFOUND",  # offline: no host name resolves
        f"--user-data-dir={user_data_dir}",
        f"--window-size={WINDOW[0]},{WINDOW[1]}",
        *args,
    ]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=CHROMIUM_TIMEOUT_S)


def _screenshot(html: Path, png: Path, budget_ms: int) -> np.ndarray:
    proc = _chromium([f"--screenshot={png}", f"--virtual-time-budget={budget_ms}", html.as_uri()], png.parent / f"profile-{budget_ms}")
    assert png.is_file(), f"Chromium wrote no screenshot ({proc.returncode}):\n{proc.stderr[-3000:]}"
    import matplotlib.image as mpimg

    rgb = mpimg.imread(png)[..., :3]  # float in [0, 1]
    assert rgb.shape[:2] == (WINDOW[1], WINDOW[0]), rgb.shape
    return rgb[GUI_BAR_ROWS:]


@pytest.fixture(scope="module")
def screenshots(replay, tmp_path_factory):
    """Early and late screenshots: name -> (rgb array without the GUI bar, PNG path)."""
    if CHROMIUM is None:
        pytest.skip("no Chromium")
    d = tmp_path_factory.mktemp("chromium")
    return {
        "early": (_screenshot(replay, d / "early.png", EARLY_MS), d / "early.png"),
        "late": (_screenshot(replay, d / "late.png", LATE_MS), d / "late.png"),
    }


# --------------------------------------------------------------------------- #
# Pixel classes: the arm's materials in sdf/redundant_arm.sdf, by hue
# (shading changes brightness, not hue; Meshcat's background and grid are grey)
# --------------------------------------------------------------------------- #
#: Least pixel count of each class in a 1024x744 view.  Measured with Drake
#: 1.51.1's default Meshcat camera: about 650-1400 blue, 560-640 orange and
#: 50-140 red; Meshcat's own axis triad adds well under 100 blue or orange.
MIN_PIXELS = {"link2 blue": 250, "joint orange": 150, "payload red": 20}


# --------------------------------------------------------------------------- #
# The HTML file itself
# --------------------------------------------------------------------------- #
def _embedded_commands(text: str) -> list[bytes]:
    return [base64.b64decode(b) for b in re.findall(r'fetch\(\s*"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"', text)]


def test_replay_html_is_self_contained(replay):
    text = replay.read_text()
    assert "<html" in text.lower()
    external_scripts = re.findall(r"<script\b[^>]*\bsrc\s*=", text, flags=re.IGNORECASE)
    assert not external_scripts, f"the replay loads external scripts: {external_scripts}"
    links = re.findall(r"<link\b[^>]*\bhref\s*=\s*[\"']?https?:[^>]*>", text, flags=re.IGNORECASE)
    assert not links, f"the replay links network resources: {links}"
    assert not re.search(r"\bimport\b[^;\n]*[\"']https?://", text), "the replay imports a module from the network"
    fetched = re.findall(r"fetch\(\s*[\"'`]([^\"'`]{0,40})", text)
    assert fetched, "no embedded Meshcat commands found"
    assert all(f.startswith("data:") for f in fetched), f"literal fetches that are not data: URLs: {[f for f in fetched if not f.startswith('data:')]}"


def test_replay_embeds_the_arm_and_its_animation(replay):
    commands = _embedded_commands(replay.read_text())
    objects = b"".join(c for c in commands if b"set_object" in c)
    for visual in (b"link1_visual", b"link2_visual", b"payload_visual", b"elbow_visual", b"shoulder_visual"):
        assert visual in objects, f"the replay has no geometry for {visual.decode()}"
    animations = [c for c in commands if b"set_animation" in c]
    assert len(animations) == 1, (
        "the replay holds no recorded animation (the run must be recorded with "
        "MeshcatVisualizer.StartRecording() and published with PublishRecording())"
    )
    assert b"redundant_arm/link2" in animations[0]


# --------------------------------------------------------------------------- #
# In the browser
# --------------------------------------------------------------------------- #
@needs_chromium
def test_replay_draws_a_webgl_canvas(replay, tmp_path):
    proc = _chromium(["--dump-dom", f"--virtual-time-budget={EARLY_MS}", replay.as_uri()], tmp_path / "profile")
    canvases = re.findall(r"<canvas\b[^>]*>", proc.stdout)
    three = [c for c in canvases if "three.js" in c]
    assert three, f"no three.js canvas in the rendered page (canvases: {canvases}); stderr:\n{proc.stderr[-2000:]}"
    width = int(re.search(r'width="(\d+)"', three[0]).group(1))
    height = int(re.search(r'height="(\d+)"', three[0]).group(1))
    assert width >= 0.5 * WINDOW[0] and height >= 0.5 * WINDOW[1] - GUI_BAR_ROWS, (width, height)


@needs_chromium
def test_replay_renders_the_arm_in_headless_chromium(screenshots):
    for when, (rgb, png) in screenshots.items():
        grey = rgb @ np.array([0.299, 0.587, 0.114]) * 255.0
        # not blank: a blank page (WebGL unavailable) is uniformly white, std 0
        assert grey.std() > 10.0, f"{when} ({png}): the screenshot is nearly uniform (luminance std {grey.std():.2f})"
        distinct = len(np.unique((rgb * 255).astype(np.uint8).reshape(-1, 3) // 8, axis=0))
        assert distinct > 100, f"{when} ({png}): only {distinct} distinct colours (5 bits per channel)"
        counts = {name: int(m.sum()) for name, m in arm_masks(rgb).items()}
        for name, least in MIN_PIXELS.items():
            assert counts[name] >= least, f"{when} ({png}): too few {name} pixels: {counts} (need {MIN_PIXELS})"


@needs_chromium
def test_replay_plays_the_recorded_motion(screenshots):
    # The manoeuvre moves the tip 2 m; the payload (at the tip) must be drawn elsewhere at the end.
    centres = {}
    for when, (rgb, _) in screenshots.items():
        ys, xs = np.nonzero(arm_masks(rgb)["payload red"])
        centres[when] = np.array([xs.mean(), ys.mean()])
    moved = float(np.linalg.norm(centres["late"] - centres["early"]))
    assert moved > 50.0, f"the payload moved only {moved:.1f} px between {EARLY_MS} ms and {LATE_MS} ms: {centres}"


def test_simulate_writes_the_redundancy_plot(tmp_path, capsys):
    import json

    out = tmp_path / "run"
    assert main(["simulate", "--scenario", "fig4_obstacle", "--quiet", "--output", str(out), "--set", "sim_time_s=10"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["min_clearance_m"] >= 0.05
    assert (out / "redundancy.png").stat().st_size > 10_000 and (out / "overview.png").exists()


CLI = [sys.executable, "-u", "-m", "diagrams.cli"]


def _listing(folder: Path) -> dict:
    return {p.name: p.read_bytes() for p in folder.iterdir()}


def _start(args, cwd):
    return subprocess.Popen(CLI + args, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for_line(stream, needle, timeout_s=120.0):
    """Read ``stream`` until a line contains ``needle``; return the lines read."""
    lines = []
    box = {}

    def read():
        for line in stream:
            lines.append(line)
            if needle in line:
                box["found"] = True
                return

    t = threading.Thread(target=read, daemon=True)
    t.start()
    t.join(timeout_s)
    assert box.get("found"), f"{needle!r} not seen in {lines!r}"
    return lines


def _first_run(tmp_path) -> Path:
    """A complete short run into tmp_path/out; return the folder."""
    out = tmp_path / "out"
    proc = subprocess.run(CLI + ["simulate", "--set", "duration_s=1", "--quiet", "--output", str(out)], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return out


def _assert_one_complete_run(folder: Path, *needles):
    names = {p.name for p in folder.iterdir()}
    assert {"summary.json", "log.npz", "overview.png"} == names, names
    summary = json.loads((folder / "summary.json").read_text())
    log = np.load(folder / "log.npz")
    assert log["t"][-1] == pytest.approx(summary["sim_time_s"], abs=1e-9)
    png = (folder / "overview.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and png.rstrip(b"\x00")[-8:] == b"IEND\xaeB`\x82"
    line = " ".join(summary["command_line"])
    for needle in needles:
        assert needle in line, (needle, line)
    return summary


def _no_temporaries(parent: Path):
    left = [p.name for p in parent.iterdir() if ".tmp-" in p.name or ".old-" in p.name]
    assert not left, left


@pytest.mark.slow
def test_sigint_during_the_run_leaves_the_previous_results(tmp_path):
    out = _first_run(tmp_path)
    before = _listing(out)
    proc = _start(["simulate", "--set", "duration_s=80", "--output", str(out)], tmp_path)
    _wait_for_line(proc.stderr, "simulating ...  ")  # the first progress line after 0 %
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert err.strip().splitlines()[-1] == "redundant-arm simulate: interrupted; nothing was written"
    assert "Traceback" not in err
    assert _listing(out) == before
    _no_temporaries(tmp_path)


def _children(pid: int) -> list:
    """Process ids whose parent is ``pid`` (Linux /proc)."""
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.parent.name))
    return out


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc to see the plot worker start")
def test_sigint_during_the_imports_is_an_interrupt_not_an_import_error(tmp_path):
    """A Ctrl-C while pydrake's C extensions initialise comes out of the import as an
    ImportError ("initialization failed", "cannot import name ..."), which printed a
    traceback and exit status 1.  Sent at instants spread over the imports that
    follow main()'s start (seen as its plot worker appearing), every run must say it
    was interrupted in one line, with status 130, or have finished; nothing written
    either way."""
    outcomes = []
    for k, delay in enumerate((0.0, 0.1, 0.2, 0.3, 0.4, 0.5)):
        out = tmp_path / f"o{k}"
        proc = subprocess.Popen(CLI + ["simulate", "--quiet", "--output", str(out)], cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        t0 = time.monotonic()
        while not _children(proc.pid) and proc.poll() is None and time.monotonic() - t0 < 30:
            time.sleep(0.005)
        time.sleep(delay)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
        assert "Traceback" not in err and "Error" not in err, (delay, err)
        if proc.returncode == 0:
            outcomes.append("finished")
            continue
        assert proc.returncode == 130, (delay, proc.returncode, err)
        assert len(err.strip().splitlines()) == 1 and err.strip().endswith("interrupted; nothing was written"), err
        assert not out.exists()
        outcomes.append("interrupted")
    assert "interrupted" in outcomes


def test_an_import_error_without_an_interrupt_is_not_called_one(monkeypatch):
    """The ImportError rule above applies only after a SIGINT: a real one still raises."""
    import diagrams.cli.main as cli

    def broken(args, worker):
        raise ImportError("no module named 'something_missing'")

    monkeypatch.setattr(simulate_command, "_simulate", broken)
    with pytest.raises(ImportError, match="something_missing"):
        cli.main(["simulate", "--no-plots"])


def test_an_import_error_after_a_sigint_is_the_interrupt(monkeypatch, capsys):
    """What pydrake's module initialisation does with a KeyboardInterrupt, re-enacted in-process."""
    import diagrams.cli.main as cli

    def interrupted_import(args, worker):
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(5)
        except KeyboardInterrupt:
            raise ImportError("initialization failed") from None
        raise AssertionError("no SIGINT arrived")

    monkeypatch.setattr(simulate_command, "_simulate", interrupted_import)
    assert cli.main(["simulate", "--no-plots"]) == 130
    assert capsys.readouterr().err == "redundant-arm simulate: interrupted; nothing was written\n"
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored


@pytest.mark.slow
def test_sigint_during_the_write_leaves_one_complete_run(tmp_path):
    """The signal lands while the four figures are drawn: either the previous run
    or the new one is in the folder, complete, never a mixture."""
    out = _first_run(tmp_path)
    proc = _start(["simulate", "--set", "duration_s=1.5", "--plots", "all", "--output", str(out)], tmp_path)
    _wait_for_line(proc.stderr, "100.0%")
    time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert "Traceback" not in err
    new_run = {"summary.json", "log.npz", "overview.png", "tip.png", "torques.png", "joints.png"}
    # the progress lines were read above: a run that finished before the signal may print nothing more
    last = err.strip().splitlines()[-1] if err.strip() else ""
    if proc.returncode == 130 and last.endswith("nothing was written"):  # before the swap: the old run
        _assert_one_complete_run(out, "duration_s=1")
        assert "duration_s=1.5" not in json.loads((out / "summary.json").read_text())["command_line"]
    elif proc.returncode == 130:  # during or after the swap: the new run, whole, and said so
        assert last.endswith("are complete"), last
        assert {p.name for p in out.iterdir()} == new_run
    else:  # the run finished before the signal
        assert proc.returncode == 0, err
        assert {p.name for p in out.iterdir()} == new_run
    _no_temporaries(tmp_path)


@pytest.mark.slow
def test_two_runs_into_one_folder(tmp_path):
    out = tmp_path / "out"
    first = _start(["simulate", "--set", "duration_s=40", "--output", str(out)], tmp_path)
    _wait_for_line(first.stdout, "resolved:")  # printed after the folder is locked
    second = subprocess.run(CLI + ["simulate", "--set", "duration_s=1", "--output", str(out)], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert second.returncode == 2
    assert second.stderr.count("\n") == 1 and "is in use by another run" in second.stderr, second.stderr
    first.communicate(timeout=300)
    assert first.returncode == 0
    summary = _assert_one_complete_run(out, "duration_s=40")
    assert summary["sim_time_s"] == 80.0
    _no_temporaries(tmp_path)


def test_an_overridden_duration_simulates_two_T(tmp_path, capsys):
    from diagrams.cli.main import main

    assert main(["simulate", "--set", "duration_s=3", "--quiet", "--no-plots", "--output", str(tmp_path / "o")]) == 0
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["sim_time_s"] == 6.0
    assert summary["scenario"]["duration_s"] == 3.0 and summary["overrides"] == ["duration_s=3"]
    assert summary["final_tip_error_m"] < 1e-3  # the path was completed, then held for T
    out = capsys.readouterr().out
    assert "resolved: T = 3 s, simulated 6 s" in out and "overrides: duration_s=3" in out


def test_the_command_line_draws_the_overview_itself_when_the_worker_fails(tmp_path, monkeypatch, capsys):
    real = plot_worker.OverviewWorker.__init__

    def broken(self, command=None):
        real(self, [sys.executable, "-c", "import sys; sys.stderr.write('no matplotlib here\\n'); sys.exit(1)"])

    monkeypatch.setattr(plot_worker.OverviewWorker, "__init__", broken)
    out = tmp_path / "o"
    assert main(["simulate", "--set", "duration_s=1", "--quiet", "--output", str(out)]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["redundant-arm simulate: the plot worker did not draw overview.png (no matplotlib here); drawing it here"]
    assert (out / "overview.png").stat().st_size > 10_000


class _Spy(plot_worker.OverviewWorker):
    made = []

    def __init__(self, command=None):
        super().__init__(command)
        type(self).made.append(self)


@pytest.mark.parametrize(
    "argv, started, rc",
    [
        (["simulate", "--set", "duration_s=1", "--quiet"], 1, 0),  # started before argparse, used
        (["simulate", "--set", "duration_s=1", "--quiet", "--no-plots"], 0, 0),
        (["simulate", "--set", "duration_s=1", "--quiet", "--plots", "none"], 0, 0),
        (["simulate", "--set", "duration_s=1", "--quiet", "--plots=overview"], 1, 0),  # started by simulate_command.run
        (["simulate", "--set", "duration_s=1", "--quiet", "--no-plot"], 0, 0),  # argparse's abbreviation
        (["simulate", "--set", "duration_s=-1", "--quiet"], 1, 2),  # bad input: the worker is stopped
        (["simulate", "--bogus"], 1, 2),  # a usage error: started on the words, stopped by main
    ],
)
def test_the_worker_is_started_only_for_the_overview_and_never_outlives_the_command(tmp_path, monkeypatch, argv, started, rc):
    monkeypatch.setattr(plot_worker, "OverviewWorker", _Spy)
    _Spy.made = []
    out = tmp_path / "o"
    assert main(argv + ["--output", str(out)]) == rc
    assert len(_Spy.made) == started
    for w in _Spy.made:
        assert w._proc is None  # handed its job or closed: nothing left running
    if rc == 0:
        assert (out / "overview.png").exists() == bool(started)


#: Paths that pass 1 cm from the shoulder, where the arm folds (J has rank 1 at the shoulder):
#: across the shoulder in the horizontal plane, and over it, crossing the shoulder-roll axis.
NEAR_SHOULDER = {
    "horizontal": ["start=[-0.8,0.01,0]", "goal=[0.8,0.01,0]"],
    "roll_axis": ["start=[-0.8,0.3,0.01]", "goal=[0.8,-0.3,0.01]"],
}


def test_the_cli_prints_the_singularity_warning_once(tmp_path, capsys):
    rc = main(["simulate", "--set", "redundancy.scheme=damped_least_squares", *sum((["--set", o] for o in NEAR_SHOULDER["horizontal"]), []),
               "--set", "sim_time_s=1", "--allow-truncated", "--plots", "none", "--quiet", "--output", str(tmp_path)])
    err = capsys.readouterr().err
    assert rc == 0
    assert err.count("warning:") == 1 and "near a kinematic singularity" in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert json.loads((tmp_path / "summary.json").read_text())["max_reference_tip_deviation_m"] >= 0


#: Three short numeric segments whose boundaries (2.5 s, 4.5 s) are on the 0.01 s log clock.
NUMERIC_TASK = """
start: [-0.8, 1.0, 0.6]
omega_rad_s: 3.0
task:
  - {goal: [-0.6, 1.1, 0.3], payload_mass_kg: 0.0, duration_s: 2.0, dwell_s: 0.5}
  - {goal: [-0.3, 1.2, 0.0], payload_mass_kg: 60.0, duration_s: 1.5, dwell_s: 0.5}
  - {goal: [-0.6, 1.1, 0.2], payload_mass_kg: 0.0, duration_s: 2.0, dwell_s: 0.5}
"""


def test_cli_runs_a_task_and_writes_segments(tmp_path, capsys):
    import json

    path = tmp_path / "task.yaml"
    path.write_text(NUMERIC_TASK + "log_period_s: 0.1\n")
    out = tmp_path / "out"
    assert main(["simulate", "--scenario", str(path), "--output", str(out), "--plots", "none", "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert [s["payload_mass_kg"] for s in summary["segments"]] == [0.0, 60.0, 0.0]
    assert summary["sim_time_s"] == pytest.approx(7.0, abs=1e-9) and summary["task_time_s"] == pytest.approx(7.0)
    assert "task of 3 segments" in capsys.readouterr().out
    log = np.load(out / "log.npz")
    assert log["t"][-1] == pytest.approx(7.0, abs=1e-9)
    np.testing.assert_allclose(log["segment_times_s"], [[0, 2, 2.5], [2.5, 4, 4.5], [4.5, 6.5, 7]], atol=1e-12)
    assert math.isclose(summary["final_tip_error_m"], np.linalg.norm(forward_kinematics(np.array(summary["final_joint_angles_rad"])) - [-0.6, 1.1, 0.2]), rel_tol=1e-9)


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
