"""Tests of :mod:`diagrams.control.sensor_model`.

The joint sensors: encoder quantisation and seeded Gaussian noise on θ and θ̇.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from diagrams.config.scenario import SensorConfig
from diagrams.control.sensor_model import encoder_resolution_rad, measure, noise_row, quantize_angle, sensor_is_ideal


# --------------------------------------------------------------------------- #
# pure functions
# --------------------------------------------------------------------------- #
@pytest.mark.parametrize("counts", [8, 1000, 4096, 2**20])
def test_quantisation_is_within_half_a_count_and_on_the_grid(counts):
    rng = np.random.default_rng(1)
    theta = rng.uniform(-20.0, 20.0, 200_000)
    delta = 2 * math.pi / counts
    q = quantize_angle(theta, counts)
    err = np.abs(q - theta)
    assert err.max() <= delta / 2 * (1 + 1e-9)
    assert err.max() > 0.99 * delta / 2  # uniform θ reaches the bound: it does quantise
    np.testing.assert_allclose(q / delta, np.round(q / delta), atol=1e-6)  # on the grid of counts
    # brute force: the nearest of the neighbouring grid points
    k = np.floor(theta / delta)
    nearest = np.where(theta - k * delta <= (k + 1) * delta - theta, k, k + 1) * delta
    np.testing.assert_allclose(q, nearest, atol=1e-12 * max(1.0, delta))


def test_no_encoder_is_the_identity():
    theta = np.array([0.123456789, -3.0, 7.5])
    np.testing.assert_array_equal(quantize_angle(theta, None), theta)
    assert encoder_resolution_rad(None) == 0.0
    assert sensor_is_ideal(SensorConfig())


def test_noise_statistics_and_seed():
    """20 000 samples per channel: mean within 6/√N, std within 6/√(2N) relative (six standard errors)."""
    N = 20_000
    rows = np.array([noise_row(7, k, 8) for k in range(N)])
    assert np.all(np.abs(rows.mean(axis=0)) < 6 / math.sqrt(N))
    np.testing.assert_allclose(rows.std(axis=0), 1.0, rtol=6 / math.sqrt(2 * N))
    corr = np.corrcoef(rows.T) - np.eye(8)
    assert np.abs(corr).max() < 6 / math.sqrt(N)  # channels independent
    lag = np.corrcoef(rows[:-1, 0], rows[1:, 0])[0, 1]
    assert abs(lag) < 6 / math.sqrt(N)  # samples independent
    np.testing.assert_array_equal(rows[12345], noise_row(7, 12345, 8))  # a pure function of (seed, k)
    assert np.abs(noise_row(8, 12345, 8) - rows[12345]).max() > 0.1


def test_measure_adds_the_asked_noise_after_quantising():
    cfg = SensorConfig(counts_per_rev=4096, angle_noise_std_rad=2e-4, rate_noise_std_rad_s=3e-3, seed=5)
    x = np.array([0.1, -0.7, 0.3, -1.2, 0.01, 0.02, -0.03, 0.04])
    m = np.array([measure(x, np.zeros(4), cfg, k, 1e-3) for k in range(20_000)])
    dq = m[:, :4] - quantize_angle(x[:4], 4096)
    dv = m[:, 4:] - x[4:]
    np.testing.assert_allclose(dq.std(axis=0), 2e-4, rtol=6 / math.sqrt(2 * 20_000))
    np.testing.assert_allclose(dv.std(axis=0), 3e-3, rtol=6 / math.sqrt(2 * 20_000))


def test_encoder_difference_is_the_backward_difference_of_counts():
    cfg = SensorConfig(counts_per_rev=1024, rate_source="encoder_difference")
    d = 2 * math.pi / 1024
    x = np.array([10.2 * d, 0.0, -3.4 * d, 1.0, 9.0, 9.0, 9.0, 9.0])
    prev = np.array([7 * d, 0.0, -5 * d, 160 * d])
    m = measure(x, prev, cfg, 0, 0.002)
    np.testing.assert_allclose(m[4:], (np.array([10, 0, -3, 163]) * d - prev) / 0.002, rtol=1e-12)


# --------------------------------------------------------------------------- #
# sample_index: the hold [k h, (k+1) h) that contains t, robust at t = k h
# --------------------------------------------------------------------------- #
@pytest.mark.parametrize("h", [0.1, 1e-3, 0.01, 1 / 3, 2e-5])
def test_sample_index_at_each_sample_instant_is_that_sample(h):
    """t = k·h in floating point (0.7/0.1 = 6.999…9) is sample k, not k − 1; the hold's interior is k too."""
    from diagrams.control.sensor_model import sample_index

    ks = np.arange(0, 2000)
    assert any(math.floor(k * h / h) != k for k in ks) or h in (1e-3, 2e-5, 1 / 3)  # the rounding does occur for some h
    for k in ks:
        t = float(k * h)
        assert sample_index(t, h) == k
        assert sample_index(t + 0.5 * h, h) == k
        assert sample_index(t + 0.99 * h, h) == k
    # just before the instant, by more than rounding, is still the previous hold
    assert sample_index(7 * h - 1e-4 * h, h) == 6


def test_sample_index_of_a_time_below_a_sample_by_rounding_alone():
    from diagrams.control.sensor_model import sample_index

    assert 0.7 / 0.1 < 7 and 0.3 / 0.1 < 3 and 2.3 / 0.1 < 23  # the rounding that the guard absorbs
    assert sample_index(0.7, 0.1) == 7 and sample_index(2.3, 0.1) == 23 and sample_index(0.3, 0.1) == 3
    assert sample_index(0.0, 0.1) == 0 and sample_index(0.0999, 0.1) == 0


def test_only_the_papers_sensor_is_ideal():
    """Ideal: no counts, no noise, a tachometer; any one of the four makes it a real sensor."""
    import dataclasses

    ideal = SensorConfig()
    assert sensor_is_ideal(ideal)
    for change in ({"counts_per_rev": 4096}, {"angle_noise_std_rad": 1e-6}, {"rate_noise_std_rad_s": 1e-6}, {"rate_source": "encoder_difference"}):
        assert not sensor_is_ideal(dataclasses.replace(ideal, **change)), change


def test_the_sensor_period_is_the_controllers_when_it_is_sampled():
    from diagrams.control.sensor_model import sensor_period_s
    from diagrams.simulation.validation import load_scenario

    _, sampled = load_scenario("fig4", ["controller.rate_hz=250", "sensor.counts_per_rev=4096"])
    assert sensor_period_s(sampled) == pytest.approx(1 / 250, rel=1e-15)
    _, own = load_scenario("fig4", ["sensor.sample_period_s=0.002", "sensor.counts_per_rev=4096"])
    assert sensor_period_s(own) == 0.002


def test_encoder_resolution_is_two_pi_over_counts():
    assert encoder_resolution_rad(4096) == pytest.approx(2 * math.pi / 4096, rel=1e-15)
    assert encoder_resolution_rad(1) == pytest.approx(2 * math.pi, rel=1e-15) and encoder_resolution_rad(None) == 0.0
    for bad in (0, -3, 2.5):
        with pytest.raises(ValueError, match="integer >= 1"):
            encoder_resolution_rad(bad)
