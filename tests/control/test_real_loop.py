"""The realistic loop (issue 12, items 1-2): a sampled controller, its delay, and first-order drives.

Each test simulates and compares the outputs with what the element must do by
construction (a zero-order hold holds, a delay of d samples shifts by d
samples, a first-order lag answers a step with 1 − e^(−t/τ)) or with the
paper's claims, with stated tolerances.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from diagrams.control.real_loop import drive_time_constant_s, gain_update_torque_steps
from diagrams.simulation.validation import load_scenario
from diagrams.simulation.run import simulate


def _run(*overrides):
    return simulate(load_scenario("fig4", list(overrides))[1])


# --------------------------------------------------------------------------- #
# The pure helpers, against hand values (fast: first, so mutants die at once)
# --------------------------------------------------------------------------- #
from types import SimpleNamespace  # noqa: E402

from diagrams.control.real_loop import sample_period_s_of  # noqa: E402


def test_the_drive_time_constant_is_one_over_two_pi_f_and_refuses_what_is_not_a_bandwidth():
    assert drive_time_constant_s(50.0) == pytest.approx(1.0 / (2.0 * math.pi * 50.0), rel=1e-15)
    assert drive_time_constant_s(1.0 / (2.0 * math.pi)) == pytest.approx(1.0, rel=1e-15)
    for bad in (0.0, -1.0, math.inf, math.nan):
        with pytest.raises(ValueError, match="finite and > 0 Hz"):
            drive_time_constant_s(bad)


def test_the_sample_period_is_one_over_the_rate_and_refuses_what_is_not_a_rate():
    assert sample_period_s_of(250.0) == 0.004 and sample_period_s_of(0.5) == 2.0
    for bad in (0.0, -100.0, math.inf, math.nan):
        with pytest.raises(ValueError, match="finite and > 0 Hz"):
            sample_period_s_of(bad)


def test_gain_update_torque_steps_reads_the_window_after_each_update_but_the_first():
    """A hand-made log: 1 ms samples; τ jumps by +3 Nm (joint 0) and −2 Nm (joint 1) at each update."""
    t = np.round(np.arange(0.0, 1.0 + 1e-12, 0.001), 12)
    updates = np.array([0.0, 0.25, 0.5, 0.995])  # the last one's 10 ms window ends past the log
    tau = np.zeros((len(t), 2))
    for k, tk in enumerate(updates[1:], 1):
        tau[t >= tk + 0.005] += [3.0 * k, -2.0 * k]  # a step inside each window, growing with k
    result = SimpleNamespace(t=t, tau_applied=tau, gain_update_times=updates)
    steps = gain_update_torque_steps(result, window_s=0.01)
    np.testing.assert_allclose(steps, [[3.0, 2.0], [6.0, 4.0]], rtol=0, atol=1e-12)  # |Δτ|, not Δτ
    assert gain_update_torque_steps(result, window_s=0.004).shape == (3, 2)  # the last window now ends inside the log
    np.testing.assert_array_equal(gain_update_torque_steps(result, window_s=0.004), 0.0)  # the step is after the window
    off = SimpleNamespace(t=t, tau_applied=tau, gain_update_times=np.array([0.0, 0.2505]))  # not on a sample
    assert gain_update_torque_steps(off).shape == (0, 2)


@pytest.fixture(scope="module")
def continuous():
    return _run()


def _peak_and_error(r):
    s = r.summary()
    return max(s["max_abs_torque_Nm"]), s["max_tip_error_m"]


def test_defaults_apply_the_commanded_torque(continuous):
    np.testing.assert_array_equal(continuous.tau_applied, continuous.tau)


@pytest.mark.slow
def test_a_1_khz_controller_matches_the_continuous_one(continuous):
    """Issue 12: at 1 kHz and zero delay, the Fig. 4 peak torque and maximum tip
    error are within 0.5 % of the continuous controller's."""
    peak, err = _peak_and_error(continuous)
    peak_1k, err_1k = _peak_and_error(_run("controller.rate_hz=1000"))
    assert peak_1k == pytest.approx(peak, rel=5e-3)
    assert err_1k == pytest.approx(err, rel=5e-3)


def test_lower_rates_degrade_more(continuous):
    peak, err = _peak_and_error(continuous)
    dev = []
    for rate in (200, 50, 10):
        p, e = _peak_and_error(_run(f"controller.rate_hz={rate}"))
        dev.append(abs(p / peak - 1) + abs(e / err - 1))
    assert dev[0] < dev[1] < dev[2], dev


def _hold_start(t, period):
    """Index k of the sample instant k·period that starts the hold a log time t falls in.

    A log sample at an instant k·period is taken before that instant's updates
    (Drake publishes at the end of a step), so it still shows the previous hold:
    holds are (k·period, (k+1)·period]."""
    return np.ceil(np.round(t / period, 9)).astype(int) - 1


def _sample_instants(r, period):
    """{k: log index} of the sample instants k·period that are not gain updates.

    At a gain update the logged commanded torque is the value with the old
    gains (logged before the update), while the sampler sees the new gains."""
    updates = np.asarray(r.gain_update_times)
    out = {}
    for i, t in enumerate(r.t):
        k = round(t / period)
        if abs(t / period - k) < 1e-9 and not np.any(np.abs(updates - t) < 1e-9):
            out[int(k)] = i
    return out


def test_the_sampled_torque_is_held_between_samples():
    """At 20 Hz the applied torque is the commanded torque at k/20 s, held for 50 ms."""
    period = 1 / 20
    r = _run("controller.rate_hz=20", "duration_s=2")
    start = _hold_start(r.t, period)
    at = _sample_instants(r, period)
    checked = 0
    for i, k in enumerate(start):
        if k >= 0 and k in at:
            np.testing.assert_allclose(r.tau_applied[i], r.tau[at[k]], rtol=0, atol=1e-12)
            checked += 1
    assert checked > 0.7 * len(r.t)
    assert np.abs(r.tau_applied - r.tau).max() > 1e-4  # and it is not the continuous torque


@pytest.mark.parametrize("d", [1, 3])
def test_a_delay_shifts_the_held_torque_by_whole_samples(d):
    """With d samples of delay, the hold that starts at k·period applies the torque
    the same loop commanded at (k − d)·period (zero before the first d samples); d = 1 too."""
    rate = 50.0
    period = 1.0 / rate
    late = _run(f"controller.rate_hz={rate}", f"controller.delay_samples={d}", "duration_s=2")
    at = _sample_instants(late, period)
    checked = 0
    for i, k in enumerate(_hold_start(late.t, period)):
        if k - d >= 0 and (k - d) in at:
            np.testing.assert_allclose(late.tau_applied[i], late.tau[at[k - d]], rtol=0, atol=1e-12)
            checked += 1
        elif 0 <= k < d:
            np.testing.assert_array_equal(late.tau_applied[i], 0.0)
    assert checked > 0.6 * len(late.t)


@pytest.mark.parametrize("bandwidth_hz", [5.0, 10.0])
def test_a_first_order_drive_smooths_the_gain_update_jumps(continuous, bandwidth_hz):
    """The paper: "the dynamics of the joint motor will smooth these jumps while not
    degrading the tracking accuracy".  Over the 10 ms after an update, a first-order
    drive of time constant τ passes 1 − e^(−10 ms/τ) of a jump; the measured reduction
    of the largest torque step must match it within 20 % (the rest is the smooth drift
    of the torque over the window), and the maximum tip error change by ≤ 10 %."""
    driven = _run("motor.model=first_order", f"motor.bandwidth_hz={bandwidth_hz}")
    step_ideal = gain_update_torque_steps(continuous).max()
    step_driven = gain_update_torque_steps(driven).max()
    predicted = 1.0 - math.exp(-0.01 / drive_time_constant_s(bandwidth_hz))
    assert step_driven / step_ideal == pytest.approx(predicted, rel=0.2)
    assert step_driven < 0.6 * step_ideal
    _, err = _peak_and_error(continuous)
    _, err_driven = _peak_and_error(driven)
    assert err_driven == pytest.approx(err, rel=0.10)
    assert driven.summary()["max_torque_rate_Nm_s"] > 0


def test_the_drive_output_obeys_its_equation():
    """τ_f dy/dt + y = u between the logged samples (trapezoidal check, 1 ms clock)."""
    bw = 3.0
    r = _run("motor.model=first_order", f"motor.bandwidth_hz={bw}", "duration_s=2", "log_period_s=0.001")
    tf = drive_time_constant_s(bw)
    y, u, t = r.tau_applied, r.tau, r.t
    dydt = np.diff(y, axis=0) / np.diff(t)[:, None]
    mid_u = 0.5 * (u[1:] + u[:-1])
    mid_y = 0.5 * (y[1:] + y[:-1])
    residual = tf * dydt + mid_y - mid_u
    # away from the gain-update jumps of u, the residual is the trapezoid's O(h²) error
    smooth = np.all(np.abs(np.diff(u, axis=0)) < 1e-3, axis=1)
    assert np.abs(residual[smooth]).max() < 1e-4 * np.abs(u).max() + 1e-9


def _delayed_run(omega, delay_samples, rate_hz=100.0):
    """The Fig. 4 run with a sampled, delayed controller, to 4 s after the move.

    Returns (saturated, error decay): whether the commanded torque passed the
    200 Nm limit (the arm's 3.6 Nm peak grows that far only when the loop is
    unstable), and the largest joint error over 12-14 s against 10-12 s."""
    _, s = load_scenario(
        "fig4", [f"omega_rad_s={omega}", f"controller.rate_hz={rate_hz}", f"controller.delay_samples={delay_samples}", "sim_time_s=14"]
    )
    r = simulate(s)
    e = np.abs(r.q - r.q_desired).max(axis=1)
    return r.saturated, e[r.t > 12].max() / e[(r.t > 10) & (r.t < 12)].max()


@pytest.mark.parametrize("omega", [2.4, 4.8])
def test_the_loop_diverges_at_the_delay_python_control_predicts(omega):
    """Issue 12: the delay at which the simulated Fig. 4 loop first diverges is within
    10 % of the prediction of diagrams.control.loop_margins (each mode's loop with the zero-order
    hold and the delay, exact in discrete time, closed in python-control).

    At 100 Hz the prediction is 264.8 ms for ω = 2.4 rad/s and 129.9 ms for 4.8:
    10 % less delay must leave the error decaying after the move and the torque
    far below the limit; 10 % more must drive the torque past the 200 Nm limit.
    (Measured with 60 s runs: for ω = 2.4 the first diverging delay is 27 samples,
    the next whole sample above the predicted 26.5.)"""
    from diagrams.control.loop_margins import critical_delay_s

    rate = 100.0
    predicted = critical_delay_s(omega, 1.0, rate_hz=rate) * rate  # samples
    saturated, decay = _delayed_run(omega, math.floor(0.9 * predicted), rate)
    assert not saturated and decay < 0.5
    saturated, _ = _delayed_run(omega, math.ceil(1.1 * predicted), rate)
    assert saturated
