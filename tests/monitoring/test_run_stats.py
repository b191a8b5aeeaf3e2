"""Tests of :mod:`diagrams.monitoring.run_stats`.

Run statistics at full resolution: running maxima over every integrator step.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from diagrams.monitoring.run_stats import joint_limit_violation_rad
from diagrams.simulation.run import simulate
from diagrams.simulation.validation import load_scenario


@pytest.mark.parametrize(
    "q, limits, expected",
    [
        ([0.5], [[0.0, 1.0]], 0.0),
        ([1.25], [[0.0, 1.0]], 0.25),
        ([-0.25], [[0.0, 1.0]], 0.25),
        ([0.5 + 2 * math.pi], [[0.0, 1.0]], 0.0),  # a 2π-equivalent is inside
        ([-3.2], [[-3.0, 3.0]], 2 * math.pi - 6.2),  # ≡ 3.083, 0.083 past the upper end
        ([3.0 + math.pi], [[-1.0, 1.0]], 0.0),  # ≡ 3 − π = −0.14, inside
        ([2.5], [[-1.0, 1.0]], 1.5),  # nearer to 1 (1.5) than to −1 + 2π (2.28)
        ([10.0], [[-4.0, 4.0]], 0.0),  # width ≥ 2π: no limit at all
    ],
)
def test_joint_limit_violation_by_hand(q, limits, expected):
    got = joint_limit_violation_rad(np.array([q]), np.array(limits))
    assert got.shape == (1, 1)
    assert got[0, 0] == pytest.approx(expected, abs=1e-12)


def test_the_summary_reports_a_joint_limit_violation_the_run_makes():
    """With θ3's limits [−0.01, 0.01] the path is feasible (θ3 is held at 0), but the
    tracking error moves θ3 by up to the orbit_angle_range the run reports."""
    _, s = load_scenario("fig4", ["joint_limits_rad=[[-4,4],[-4,4],[-0.01,0.01],[-4,4]]"])
    r = simulate(s).summary()
    lo, hi = r["orbit_angle_range_rad"]
    assert lo < -0.01 or hi > 0.01
    assert r["max_joint_limit_violation_rad"] == pytest.approx(max(-0.01 - lo, hi - 0.01, 0.0), abs=1e-12)


# --------------------------------------------------------------------------- #
# Summaries and durations
# --------------------------------------------------------------------------- #
@pytest.mark.parametrize("log_period_s", [0.05, 0.37, 7.0, 100.0])
def test_a_coarse_log_changes_no_summary_number(log_period_s):
    """The summary is taken at every integrator step, not from the samples."""
    from diagrams.simulation.validation import load_scenario
    from diagrams.simulation.run import simulate

    _, fine = load_scenario("fig4")
    _, coarse = load_scenario("fig4", [f"log_period_s={log_period_s}"])
    a, b = simulate(fine).summary(), simulate(coarse).summary()
    for key in ("max_abs_torque_Nm", "max_tip_error_m", "max_joint_rate_rad_s", "final_tip_error_m", "final_joint_angles_rad"):
        np.testing.assert_allclose(b[key], a[key], rtol=1e-9, atol=1e-15, err_msg=key)
    assert a["saturated"] is b["saturated"] is False


@pytest.mark.parametrize(
    "overrides, rtol",
    [([], 1e-12), (["duration_s=2", "gain_update.period_s=0.5"], 1e-3), (["duration_s=4", "sim_time_s=6", "gain_update.mode=pitch_angle"], 1e-12)],
)
def test_the_peak_includes_both_sides_of_every_gain_update(overrides, rtol):
    """At an update the torque jumps; the peak is the larger one-sided value.

    Independent check: the torque just after each update is recomputed from the
    logged state and the new gains (eq. 9); the peak must be at least every
    logged sample and every such value, and exceed their maximum only by what
    integrator steps between samples can add (the Fig. 4 run steps on the log
    clock, so there it is equal)."""
    from diagrams.control.modal import gains_from_vector
    from diagrams.simulation.validation import load_scenario
    from diagrams.simulation.run import simulate

    _, s = load_scenario("fig4", overrides)
    r = simulate(s, log_gains=True)
    after = []
    for t in r.gain_update_times[1:]:
        i = int(np.argmin(np.abs(r.t - t)))
        assert abs(r.t[i] - t) < 1e-9
        if i + 1 == len(r.t):  # an update at the final instant acts on no later sample
            continue
        e = np.concatenate([r.q[i] - r.q_desired[i], r.v[i] - r.v_desired[i]])
        Kp, Kr = gains_from_vector(r.gains[i + 1])  # logged after the update
        after.append(np.abs(Kp @ e[:4] + Kr @ e[4:]))
    independent = np.maximum(np.abs(r.tau).max(axis=0), np.max(after, axis=0))
    assert np.all(r.peak_torque_Nm >= independent * (1 - 1e-12))
    assert np.all(r.peak_torque_Nm <= independent * (1 + rtol))
    if overrides:  # here the value just after an update is a joint's peak, above every sample
        assert np.any(np.max(after, axis=0) > np.abs(r.tau).max(axis=0) * (1 + 1e-3))


def test_with_torques_folds_only_the_torque_maxima():
    """run_stats.with_torques: hand values; the tip error and rates are left as they were."""
    from diagrams.monitoring import run_stats

    base = run_stats.RunStats(np.array([1.0, 2.0]), 0.5, np.array([0.1, 0.2]))
    out = run_stats.with_torques(base, [[-3.0, 1.0], [0.5, -1.5]])
    np.testing.assert_array_equal(out.max_abs_torque_Nm, [3.0, 2.0])
    assert out.max_tip_error_m == 0.5
    np.testing.assert_array_equal(out.max_abs_joint_rate_rad_s, [0.1, 0.2])
    assert run_stats.with_torques(base, np.zeros((0, 2))) is base
    with pytest.raises(FloatingPointError, match="non-finite torque"):
        run_stats.with_torques(base, [[np.nan, 0.0]])


# --------------------------------------------------------------------------- #
# The running-max vector and its reductions, against hand values
# --------------------------------------------------------------------------- #
def test_size_initial_and_unpack_follow_the_documented_layout():
    """[ max|τ_1..n| | max|e_tip| | max|θ̇_1..n| ], length 2n + 1, all zeros before any sample."""
    from diagrams.monitoring import run_stats

    assert [run_stats.size(n) for n in (1, 4, 7)] == [3, 9, 15]
    with pytest.raises(ValueError, match="n_joints must be >= 1, got 0"):
        run_stats.size(0)
    np.testing.assert_array_equal(run_stats.initial(2), np.zeros(5))
    u = run_stats.unpack([1.0, 2.0, 0.5, 3.0, 4.0])
    np.testing.assert_array_equal(u.max_abs_torque_Nm, [1.0, 2.0])
    assert u.max_tip_error_m == 0.5
    np.testing.assert_array_equal(u.max_abs_joint_rate_rad_s, [3.0, 4.0])
    with pytest.raises(ValueError, match="odd length"):
        run_stats.unpack([1.0, 2.0, 3.0, 4.0])


def test_fold_keeps_the_larger_absolute_value_entry_by_entry():
    from diagrams.monitoring import run_stats

    stats = [1.0, 5.0, 0.2, 0.5, 0.1]
    # |τ| = (3, 2), e_tip = |(0, 3, 4) − (0, 0, 0)| = 5, |θ̇| = (0.4, 0.7)
    out = run_stats.fold(stats, [-3.0, 2.0], [0.0, 0.0], [0.4, -0.7], [0.0, 3.0, 4.0], [0.0, 0.0, 0.0])
    assert out == [3.0, 5.0, 5.0, 0.5, 0.7]
    # a sample equal to the running max changes nothing
    assert run_stats.fold(out, [3.0, -5.0], [0.0, 0.0], [0.5, 0.7], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]) == [3.0, 5.0, 5.0, 0.5, 0.7]
    with pytest.raises(FloatingPointError):
        run_stats.fold(stats, [np.inf, 0.0], [0.0, 0.0], [0.0, 0.0], [0, 0, 0], [0, 0, 0])
    with pytest.raises(FloatingPointError):
        run_stats.fold(stats, [0.0, 0.0], [np.nan, 0.0], [0.0, 0.0], [0, 0, 0], [0, 0, 0])
    with pytest.raises(ValueError, match="expected stats of 5"):
        run_stats.fold(stats[:4], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0, 0, 0], [0, 0, 0])


def test_from_samples_and_combine_by_hand():
    from diagrams.monitoring import run_stats

    tau = [[1.0, -4.0], [-2.0, 3.0]]
    v = [[0.5, 0.0], [-0.1, -0.9]]
    tip = [[1.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
    des = [[0.0, 0.0, 0.0], [0.0, 2.0, 0.0]]
    s = run_stats.from_samples(tau, np.zeros((2, 2)), v, tip, des)
    np.testing.assert_array_equal(s.max_abs_torque_Nm, [2.0, 4.0])
    assert s.max_tip_error_m == 2.0  # |(1,0,0)| = 1 and |(0,-2,0)| = 2
    np.testing.assert_array_equal(s.max_abs_joint_rate_rad_s, [0.5, 0.9])
    with pytest.raises(ValueError, match="at least one sample"):
        run_stats.from_samples(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 3)), np.zeros((0, 3)))
    with pytest.raises(FloatingPointError):
        run_stats.from_samples(tau, [[0.0, np.nan], [0.0, 0.0]], v, tip, des)
    other = run_stats.RunStats(np.array([3.0, 1.0]), 0.5, np.array([0.1, 2.0]))
    c = run_stats.combine(s, other)
    np.testing.assert_array_equal(c.max_abs_torque_Nm, [3.0, 4.0])
    assert c.max_tip_error_m == 2.0
    np.testing.assert_array_equal(c.max_abs_joint_rate_rad_s, [0.5, 2.0])
    assert run_stats.combine(other, s).max_tip_error_m == 2.0


def test_peak_abs_torque_is_the_largest_joint_peak():
    from diagrams.monitoring import run_stats

    s = run_stats.RunStats(np.array([1.5, 7.25, 3.0, 0.0]), 0.1, np.zeros(4))
    assert run_stats.peak_abs_torque_Nm(s) == 7.25
    assert run_stats.peak_abs_torque_Nm(s._replace(max_abs_torque_Nm=np.array([9.0, 1.0]))) == 9.0
    with pytest.raises(ValueError, match="at least one joint"):
        run_stats.peak_abs_torque_Nm(s._replace(max_abs_torque_Nm=np.zeros(0)))


def test_the_summary_carries_the_peak_torque_over_all_joints():
    """summary.json's peak_abs_torque_Nm is max over joints of its own max_abs_torque_Nm."""
    _, s = load_scenario("fig4", ["sim_time_s=0.5", "duration_s=0.5"])
    summary = simulate(s).summary()
    assert summary["peak_abs_torque_Nm"] == max(summary["max_abs_torque_Nm"])
    assert isinstance(summary["peak_abs_torque_Nm"], float) and summary["peak_abs_torque_Nm"] > 0


def test_max_rate_by_hand():
    from diagrams.monitoring import run_stats

    assert run_stats.max_rate([0.0, 0.5, 1.5], [0.0, 1.0, 1.5]) == 2.0  # 1/0.5, then 0.5/1
    assert run_stats.max_rate([0.0, 1.0], [[0.0, 0.0], [-3.0, 1.0]]) == 3.0  # |Δy| over every column
    assert run_stats.max_rate([0.0, 0.0, 2.0], [0.0, 5.0, 6.0]) == 0.5  # same-instant samples are skipped
    assert run_stats.max_rate([1.0], [4.0]) == 0.0
    assert run_stats.max_rate([1.0, 1.0], [0.0, 9.0]) == 0.0
