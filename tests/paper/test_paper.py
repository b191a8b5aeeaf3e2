"""The paper's reported results (Figs. 4–6), reproduced by simulating the shipped scenarios.

Tolerances, and why:

* The paper reports its peak torques as "about 3 Nm" and "about 12 Nm", read
  off its plots, for an arm whose inertia distribution it does not give (the
  uniform-rod links are this project's choice).  Peaks are therefore held to
  ±30 % of 3 Nm and ±12.5 % of 12 Nm (measured here: 3.62, 3.10 and 12.47 Nm).
* Fig. 5's final θ3 ("about 35°", read off a plot) is held to ±3° (measured 35.7°).
* Relations that the paper's argument implies are held tighter: eq. (16) with ω
  scaled as 1/T makes the whole response scale as 1/T², so the T = 10 s and
  T = 20 s payload peaks must be in the ratio 4 to within 2 % (the 0.25 s gain
  update period is not scaled, which is the only departure; measured 4.02).
"""

import numpy as np
import pytest

from diagrams.arm.kinematics import forward_kinematics
from diagrams.simulation.validation import load_scenario
from diagrams.simulation.run import simulate

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def runs():
    out = {}
    for name in ("fig4", "fig5", "payload_T10", "fig6"):
        _, s = load_scenario(name)
        out[name] = (s, simulate(s, chunks=1))
    return out


def _peak(result):
    return float(np.abs(result.tau).max())


def test_fig4_tip_converges_and_peak_torque_is_about_3_Nm(runs):
    s, r = runs["fig4"]
    assert r.summary()["final_tip_error_m"] < 1e-3  # the paper: "converges to the goal"
    assert 3.0 * 0.7 <= _peak(r) <= 3.0 * 1.3
    # "the tip lags slightly": the lag is real but small next to the 2 m path
    err = np.linalg.norm(r.tip - r.tip_desired, axis=1)
    assert 1e-3 < err.max() < 0.05
    # θ3 is held at 0 by the reference; the arm follows it within its tracking
    # error (measured: at most 1.94° mid-path) and ends on it
    np.testing.assert_array_equal(r.q_desired[:, 2], 0.0)
    assert np.abs(r.q[:, 2]).max() < np.radians(3.0)
    assert abs(r.q[-1, 2]) < 1e-6


def test_fig5_pseudo_inverse_ends_with_orbit_angle_about_35_deg(runs):
    s, r = runs["fig5"]
    assert abs(np.degrees(r.q[-1, 2]) - 35.0) <= 3.0
    assert abs(np.degrees(r.q_desired[-1, 2]) - 35.0) <= 3.0
    # resolved rate (eq. 15) follows the tip path exactly: the reference's tip ends on the goal
    np.testing.assert_allclose(forward_kinematics(r.q_desired[-1]), s.goal, atol=1e-6)
    assert r.summary()["final_tip_error_m"] < 1e-3
    # "otherwise the run is the same": peak torque about as in Fig. 4
    assert abs(_peak(r) - _peak(runs["fig4"][1])) / _peak(runs["fig4"][1]) < 0.15


def test_payload_at_nominal_duration_peaks_about_12_Nm(runs):
    _, r = runs["payload_T10"]
    assert 12.0 * 0.875 <= _peak(r) <= 12.0 * 1.125


def test_fig6_time_scaling_brings_the_peak_back_to_about_3_Nm(runs):
    _, r6 = runs["fig6"]
    assert 3.0 * 0.7 <= _peak(r6) <= 3.0 * 1.3
    # eq. (16): stretching T by 2 with ω halved divides every torque by 4
    ratio = _peak(runs["payload_T10"][1]) / _peak(r6)
    assert abs(ratio - 4.0) / 4.0 < 0.02
    # "tracking as good as without the payload"
    err6 = np.linalg.norm(r6.tip - r6.tip_desired, axis=1).max()
    err4 = np.linalg.norm(runs["fig4"][1].tip - runs["fig4"][1].tip_desired, axis=1).max()
    assert abs(err6 - err4) / err4 < 0.1
    assert r6.summary()["final_tip_error_m"] < 1e-3


def test_an_unmodelled_payload_tracks_visibly_worse(runs):
    _, modelled = runs["payload_T10"]
    _, s = load_scenario("payload_T10", ["model_payload=false"])
    unmodelled = simulate(s, chunks=1)
    e_mod = np.linalg.norm(modelled.tip - modelled.tip_desired, axis=1)
    e_unm = np.linalg.norm(unmodelled.tip - unmodelled.tip_desired, axis=1)
    assert e_unm.max() > 5 * e_mod.max()  # measured: 299 mm against 19 mm
    # slower poles: still far from the goal when the modelled run has settled
    assert unmodelled.summary()["final_tip_error_m"] > 1e-3 > modelled.summary()["final_tip_error_m"]


@pytest.mark.parametrize("name", ["fig4", "fig5"])
def test_results_do_not_depend_on_integrator_accuracy(runs, name):
    """Tightening the accuracy 100× (1e-6 → 1e-8) moves no peak torque by 0.5 %."""
    s, r = runs[name]
    _, tight = load_scenario(name, [f"simulator.accuracy={s.simulator.accuracy / 100}"])
    rt = simulate(tight, chunks=1)
    assert rt.integrator_steps > r.integrator_steps  # the tighter run really took smaller steps
    peak, peak_t = np.abs(r.tau).max(axis=0), np.abs(rt.tau).max(axis=0)
    np.testing.assert_array_less(np.abs(peak_t - peak) / peak, 0.005)
    np.testing.assert_allclose(rt.q[-1], r.q[-1], atol=1e-6)
