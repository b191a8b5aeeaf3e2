"""One ``simulate`` run read back from the files a user reads: log.npz, summary.json, the table.

The fig4 run is made once through ``diagrams.cli.main``.  Expected values are
independent of the code that wrote the files:

* the logged velocities v are the time derivative of the logged angles q
  (second-order central differences of the 10 ms samples; truncation
  h² |q⃛|/6 ≈ 1e-7 rad/s, integrator error ~1e-6: tolerance 1e-4 rad/s,
  away from the gain updates, where q̈ jumps), and
  the arm is at rest at the end (|v| < 1e-5 rad/s after 2T with ω T = 24);
* the desired tip is eq. (14) written out; the desired rates are the
  derivative of the desired angles;
* summary.json agrees with the log: the peaks are at least the logged ones
  and (10 ms samples of a smooth signal) within 1 % of them, the final values
  are those of the last sample, and the gain updates are ⌊t_end/0.25⌋ + 1;
* every number printed in the table is summary.json's, to the printed digits.
"""

import contextlib
import io
import json
import math
import re

import numpy as np
import pytest

from diagrams.cli.main import main
from diagrams.arm.kinematics import forward_kinematics, inverse_kinematics
from diagrams.config.scenario import load_scenario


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
