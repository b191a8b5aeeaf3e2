"""The joint sensor (issue 12, item 1 `sensor`): encoder quantisation and seeded noise.

Checked against what the sensor must do by construction: a quantised angle is
within half a count of the true one (brute force, and on the signal the
modal controller sees inside the Fig. 4 diagram); the noise has the asked
standard deviation (sample statistics over many samples, tolerance six
standard errors); the same seed gives the same run and another seed another;
and the Fig. 4 tracking degradation of a coarse encoder stays inside the bound
of a hand derivation (the closed loop's response to a bounded measurement error).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from diagrams.arm.kinematics import forward_kinematics, tip_jacobian
from diagrams.config.scenario import SensorConfig
from diagrams.simulation.validation import load_scenario
from diagrams.control.sensor_model import quantize_angle
from diagrams.simulation.diagram import build_diagram
from diagrams.simulation.run import simulate
from diagrams.systems.joint_sensor import JointSensor


# --------------------------------------------------------------------------- #
# the LeafSystem alone
# --------------------------------------------------------------------------- #
def _run_sensor(cfg, x, period, samples):
    builder = DiagramBuilder()
    src = builder.AddSystem(ConstantVectorSource(np.asarray(x, float)))
    sensor = builder.AddSystem(JointSensor(cfg, period, len(x) // 2))
    builder.Connect(src.get_output_port(), sensor.get_input_port())
    log = LogVectorOutput(sensor.get_output_port(), builder, period)
    diagram = builder.Build()
    sim = Simulator(diagram)
    sim.AdvanceTo((samples - 0.5) * period)
    return log.FindLog(sim.get_context()).data().T


def test_the_system_noise_has_the_asked_std_and_is_seeded():
    x = np.array([0.2, -0.4, 0.6, -0.8, 0.0, 0.1, 0.0, -0.1])
    cfg = SensorConfig(angle_noise_std_rad=1e-3, rate_noise_std_rad_s=2e-2, seed=11)
    a = _run_sensor(cfg, x, 1e-3, 4000)
    assert a.shape[0] == 4000
    err = a - x
    # 4 channels × 4000 samples each: relative standard error of a std 1/√(2·16000)
    assert err[:, :4].std() == pytest.approx(1e-3, rel=6 / math.sqrt(2 * 16_000))
    assert err[:, 4:].std() == pytest.approx(2e-2, rel=6 / math.sqrt(2 * 16_000))
    np.testing.assert_array_equal(a, _run_sensor(cfg, x, 1e-3, 4000))
    other = _run_sensor(SensorConfig(angle_noise_std_rad=1e-3, rate_noise_std_rad_s=2e-2, seed=12), x, 1e-3, 4000)
    assert np.abs(other - a).max() > 1e-3


# --------------------------------------------------------------------------- #
# in the Fig. 4 diagram
# --------------------------------------------------------------------------- #
def _controller_sees(arm, context):
    c = arm.controller
    return c.GetInputPort("measured_state").Eval(c.GetMyContextFromRoot(context))


def _true_state(arm, context):
    return arm.plant.GetPositionsAndVelocities(arm.plant.GetMyContextFromRoot(context))


@pytest.mark.parametrize("rate", [100.0, None])
def test_the_controller_sees_angles_within_half_a_count(rate):
    """At every sample instant the angle the controller sees is within half a count of the plant's."""
    counts = 256
    delta = 2 * math.pi / counts
    over = ["sensor.counts_per_rev=256"]  # sampled every 0.01 s: by its own period, or on the 100 Hz controller's clock
    over.append("sensor.sample_period_s=0.01" if rate is None else f"controller.rate_hz={rate:g}")
    scenario = load_scenario("fig4", over)[1]
    arm = build_diagram(scenario)
    context = arm.create_context()
    sim = Simulator(arm.diagram, context)
    sim.Initialize()
    h = 0.01
    errs = []
    for k in range(1, 400, 3):  # 4 s of the manoeuvre
        sim.AdvanceTo(k * h)
        sim.AdvancePendingEvents()  # the sample at k h has been taken
        x = _true_state(arm, context)
        seen = _controller_sees(arm, context)
        errs.append(seen[:4] - x[:4])
        np.testing.assert_allclose(seen[4:], x[4:], rtol=0, atol=1e-15)  # tachometer: θ̇ exact
        np.testing.assert_allclose(seen[:4] / delta, np.round(seen[:4] / delta), atol=1e-6)
        if rate is None:  # the continuous controller's measurement is held over the sample
            sim.AdvanceTo((k + 0.5) * h)
            np.testing.assert_array_equal(_controller_sees(arm, context), seen)
    errs = np.abs(np.array(errs))
    assert errs.max() <= delta / 2 * (1 + 1e-9)
    assert errs.max() > 0.3 * delta  # the quantisation is visible, not bypassed


def _deviation_bound_factor(zeta=1.0):
    """∫|h| dt of T(s) = (2ζω s + ω²)/(s² + 2ζω s + ω²) at ζ = 1: h = ω e^{−ωt} (2 − ωt), so
    ∫ e^{−u} |2 − u| du = 1 + 2 e^{−2} (hand derivation; checked here by quadrature)."""
    u = np.linspace(0, 60, 600_001)
    numeric = np.trapezoid(np.exp(-u) * np.abs(2 - u), u)
    closed = 1 + 2 * math.exp(-2)
    assert numeric == pytest.approx(closed, rel=1e-6)
    return closed


@pytest.fixture(scope="module")
def ideal_200hz():
    return simulate(load_scenario("fig4", ["controller.rate_hz=200"])[1])


def test_a_coarse_encoder_degrades_fig4_within_the_hand_bound(ideal_200hz):
    """Fig. 4 at 200 Hz with a 1024-count encoder against the ideal sensor.

    The measurement error e is bounded by Δ/2 per joint; with equal poles the
    closed loop of eq. (11) answers it per joint through T(s) (above), so the
    joint deviation from the ideal run is at most ∫|h| · Δ/2 (a 10 % allowance
    for the held gains and the sampling), and the tip deviation at most
    σ_max(J) times its norm.  Measured: the largest joint deviation is 2.15 mrad
    against the bound's 3.90 mrad (before the allowance); the largest tip error
    grows from 19.612 to 19.661 mm (+0.25 %), the final one from 9e-12 m to 2.87 mm.
    """
    counts = 1024
    delta = 2 * math.pi / counts
    coarse = simulate(load_scenario("fig4", ["controller.rate_hz=200", f"sensor.counts_per_rev={counts}"])[1])
    assert np.array_equal(coarse.t, ideal_200hz.t)
    dq = np.abs(coarse.q - ideal_200hz.q)
    bound_q = 1.10 * _deviation_bound_factor() * delta / 2
    assert dq.max() <= bound_q, (dq.max(), bound_q)
    smax = np.linalg.svd(tip_jacobian(ideal_200hz.q), compute_uv=False)[:, 0].max()
    dtip = np.linalg.norm(forward_kinematics(coarse.q) - forward_kinematics(ideal_200hz.q), axis=1)
    assert dtip.max() <= 1.05 * smax * bound_q * 2.0  # ‖δθ‖₂ ≤ √4 · max|δθ_i|
    # it does degrade: the final error is set by the counts, not by the ideal loop
    s0, s1 = ideal_200hz.summary(), coarse.summary()
    assert s1["final_tip_error_m"] > 100 * s0["final_tip_error_m"]
    assert s1["final_tip_error_m"] > 0.05 * delta  # of the order of a count times a link length
    assert abs(s1["max_tip_error_m"] - s0["max_tip_error_m"]) <= dtip.max() + 1e-12


def test_the_same_seed_repeats_a_run_and_another_differs():
    over = ["controller.rate_hz=100", "sensor.angle_noise_std_rad=1e-4", "sensor.rate_noise_std_rad_s=1e-3", "sim_time_s=10"]
    a = simulate(load_scenario("fig4", over + ["sensor.seed=3"])[1])
    b = simulate(load_scenario("fig4", over + ["sensor.seed=3"])[1])
    c = simulate(load_scenario("fig4", over + ["sensor.seed=4"])[1])
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.tau, b.tau)
    assert a.summary()["max_abs_torque_Nm"] == b.summary()["max_abs_torque_Nm"]
    assert np.abs(a.tau - c.tau).max() > 1e-3


def test_the_loggers_keep_the_true_state(ideal_200hz):
    """With noise, the logged q is the plant's (smooth), not the measurement (noisy)."""
    noisy = simulate(load_scenario("fig4", ["controller.rate_hz=200", "sensor.angle_noise_std_rad=1e-3", "sim_time_s=10"])[1])
    # a measurement would jump by ~1e-3 rad between 10 ms samples; the true angle moves smoothly
    second_diff = np.abs(np.diff(noisy.q, 2, axis=0))
    assert second_diff.max() < 1e-4
    # and the summary's tip error is the true one, of the same size as the ideal sensor's
    assert noisy.summary()["max_tip_error_m"] == pytest.approx(ideal_200hz.summary()["max_tip_error_m"], rel=0.05)


# --------------------------------------------------------------------------- #
# defaults and bad input
# --------------------------------------------------------------------------- #
def test_the_default_sensor_adds_nothing():
    arm = build_diagram(load_scenario("fig4")[1])
    names = {s.get_name() for s in arm.diagram.GetSystems()}
    assert "joint_sensor" not in names


def test_the_controller_sees_the_backward_difference_of_counts():
    """rate_source: encoder_difference at 100 Hz: at the sample t_k the controller's θ̇ is
    (q(θ(t_k)) − q(θ(t_{k−1}))) / h, with q of the plant's true angles at those instants."""
    counts, h = 4096, 0.01
    scenario = load_scenario("fig4", [f"sensor.counts_per_rev={counts}", "sensor.rate_source=encoder_difference", "controller.rate_hz=100"])[1]
    arm = build_diagram(scenario)
    context = arm.create_context()
    sim = Simulator(arm.diagram, context)
    sim.Initialize()
    previous = quantize_angle(_true_state(arm, context)[:4], counts)
    moving = 0
    for k in range(1, 300):
        sim.AdvanceTo(k * h)  # the sample at t_k is due: what the controller sees now is what its hold takes
        q = quantize_angle(_true_state(arm, context)[:4], counts)
        seen = _controller_sees(arm, context)
        np.testing.assert_allclose(seen[4:], (q - previous) / h, rtol=0, atol=1e-9)
        sim.AdvancePendingEvents()
        moving += bool(np.any(q != previous))
        previous = q
    assert moving > 100  # the counts do change along the manoeuvre


# --------------------------------------------------------------------------- #
# The LeafSystem's two output conventions (held / current sample), by hand, input changed by FixValue
# --------------------------------------------------------------------------- #
COUNTS = 16  # Δ = 2π/16: angles well inside a count and a quantised difference that is not 0
H = 0.1


def _q(theta):
    d = 2 * math.pi / COUNTS
    return d * np.rint(np.asarray(theta, float) / d)


def _leaf(hold, **cfg):
    from diagrams.systems.joint_sensor import JointSensor

    sensor = JointSensor(SensorConfig(counts_per_rev=COUNTS, rate_source="encoder_difference", **cfg), H, 2, hold=hold)
    sim = Simulator(sensor)
    return sensor, sim, sim.get_mutable_context()


X0 = np.array([0.1, -0.5, 3.0, -4.0])
X1 = np.array([0.9, -1.3, 5.0, 6.0])


def test_held_sensor_holds_the_kth_measurement_over_its_period():
    """hold=True: over [t_k, t_{k+1}) the output is the k-th measurement, [q(θ_k); (q(θ_k) − q(θ_{k−1}))/h],
    whatever the input does in between (the first sample's difference is 0)."""
    sensor, sim, ctx = _leaf(True)
    assert sensor.period_s == H
    assert sensor.get_input_port().size() == 4 and sensor.get_output_port().size() == 4
    sensor.get_input_port().FixValue(ctx, X0)
    sim.Initialize()
    np.testing.assert_allclose(sensor.get_output_port().Eval(ctx), np.concatenate([_q(X0[:2]), [0.0, 0.0]]), atol=1e-12)
    sim.AdvanceTo(0.5 * H)
    sensor.get_input_port().FixValue(ctx, X1)
    np.testing.assert_allclose(sensor.get_output_port().Eval(ctx), np.concatenate([_q(X0[:2]), [0.0, 0.0]]), atol=1e-12)
    sim.AdvanceTo(1.5 * H)  # the sample at t = h took X1
    want = np.concatenate([_q(X1[:2]), (_q(X1[:2]) - _q(X0[:2])) / H])
    np.testing.assert_allclose(sensor.get_output_port().Eval(ctx), want, atol=1e-9)


def test_unheld_sensor_measures_the_current_input_against_the_last_samples_count():
    """hold=False: the output is the measurement of the current input, its rate the difference
    from the quantised angle of the last sample (not the last output)."""
    sensor, sim, ctx = _leaf(False)
    sensor.get_input_port().FixValue(ctx, X0)
    sim.Initialize()
    sim.AdvanceTo(0.5 * H)
    sensor.get_input_port().FixValue(ctx, X1)
    want = np.concatenate([_q(X1[:2]), (_q(X1[:2]) - _q(X0[:2])) / H])
    np.testing.assert_allclose(sensor.get_output_port().Eval(ctx), want, atol=1e-9)


def test_before_initialisation_both_give_the_measurement_of_the_input():
    for hold in (True, False):
        sensor, sim, ctx = _leaf(hold)
        sensor.get_input_port().FixValue(ctx, X0)
        np.testing.assert_allclose(sensor.get_output_port().Eval(ctx), np.concatenate([_q(X0[:2]), [0.0, 0.0]]), atol=1e-12)


def test_the_noise_is_that_of_the_current_sample_index_and_scaled_per_half():
    """At t in [k h, (k+1) h) the noise is noise_row(seed, k), σ_θ on θ and σ_θ̇ on θ̇ (tachometer, no counts)."""
    from diagrams.control.sensor_model import noise_row
    from diagrams.systems.joint_sensor import JointSensor

    cfg = SensorConfig(angle_noise_std_rad=0.01, rate_noise_std_rad_s=0.5, seed=7)
    sensor = JointSensor(cfg, H, 2, hold=False)
    sim = Simulator(sensor)
    ctx = sim.get_mutable_context()
    sensor.get_input_port().FixValue(ctx, X0)
    sim.Initialize()
    sim.AdvanceTo(2.5 * H)
    want = X0 + np.array([0.01, 0.01, 0.5, 0.5]) * noise_row(7, 2, 4)
    np.testing.assert_allclose(sensor.get_output_port().Eval(ctx), want, rtol=0, atol=1e-15)


def test_add_sensor_holds_under_the_continuous_controller_at_the_sensors_period():
    """add_sensor: nothing added for the ideal sensor; otherwise a sensor named joint_sensor at
    sample_period_s that holds (rate_hz null), or at 1/rate_hz that does not."""
    from pydrake.systems.primitives import ConstantVectorSource

    from diagrams.systems.joint_sensor import add_sensor

    for overrides, period, hold in (
        (["sensor.counts_per_rev=4096", "sensor.sample_period_s=0.004"], 0.004, True),
        (["sensor.counts_per_rev=4096", "controller.rate_hz=250"], 0.004, False),
    ):
        scenario = load_scenario("fig4", overrides)[1]
        b = DiagramBuilder()
        src = b.AddSystem(ConstantVectorSource(np.zeros(8)))
        port = add_sensor(b, scenario, src.get_output_port(), 4)
        sensor = b.GetSubsystemByName("joint_sensor")
        assert port.size() == 8 and sensor.period_s == pytest.approx(period, rel=1e-15) and sensor._hold is hold
    b = DiagramBuilder()
    src = b.AddSystem(ConstantVectorSource(np.zeros(8)))
    assert add_sensor(b, load_scenario("fig4")[1], src.get_output_port(), 4) is src.get_output_port()
    assert len(b.GetSystems()) == 1
