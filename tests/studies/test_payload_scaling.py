"""Tests of :mod:`diagrams.studies.payload_scaling`.

Payload time scaling, eq. (16): stretch the manoeuvre so the peak torque stays put.
"""

import dataclasses
import math

import numpy as np
import pytest

from diagrams.config.scenario import ModalPole
from diagrams.simulation.run import simulate
from diagrams.simulation.validation import load_scenario
from diagrams.studies.payload_scaling import (
    bandwidth_rule_rad_s,
    check_payload_mass,
    check_single_move,
    peak_torque_Nm,
    scale_for_payload,
    scaled_scenario,
)


# --------------------------------------------------------------------------- #
# Payload time scaling, eq. (16), verified by simulation; the bandwidth rule.
# --------------------------------------------------------------------------- #
@pytest.fixture(scope="module")
def fig4():
    return load_scenario("fig4")[1]


@pytest.fixture(scope="module")
def scaling(fig4):
    """Three simulations: fig4, fig4 with 100 kg, and the scaled payload run (~1.5 s)."""
    return scale_for_payload(fig4, 100.0, verify=True)


@pytest.mark.slow
def test_scaled_run_peak_torque_is_within_10_percent_of_nominal(scaling):
    """The issue's criterion.  The time scaling is exact for the model except the
    gain hold (0.25 s in both runs), so the match is much better than 10 %."""
    assert scaling.peak_torque_scaled_Nm == pytest.approx(scaling.peak_torque_nominal_Nm, rel=0.10)
    assert abs(scaling.peak_torque_scaled_Nm / scaling.peak_torque_nominal_Nm - 1) < 0.02


@pytest.mark.slow
def test_eq16_numbers(scaling, fig4):
    """T′ = T √(τp/τn), ω′ = ω T/T′ and the simulated time scale together (exact arithmetic)."""
    s = scaling
    assert s.peak_torque_payload_Nm > 3 * s.peak_torque_nominal_Nm  # 100 kg on 60 kg of arm
    assert s.scaled_duration_s == pytest.approx(10.0 * math.sqrt(s.peak_torque_payload_Nm / s.peak_torque_nominal_Nm), rel=1e-12)
    assert s.scaled_omega_rad_s == pytest.approx(2.4 * 10.0 / s.scaled_duration_s, rel=1e-12)
    assert s.scenario.sim_time == pytest.approx(20.0 * s.time_scale, rel=1e-12)
    assert s.scenario.payload_mass_kg == 100.0 and s.scenario.model_payload
    assert fig4.payload_mass_kg == 0.0 and fig4.duration_s == 10.0  # the input is not modified
    # ω T, hence the ratio to the rule 2π·4/T, is unchanged by the scaling
    assert s.scaled_omega_rad_s / s.scaled_bandwidth_rule_rad_s == pytest.approx(2.4 / bandwidth_rule_rad_s(10.0), rel=1e-12)
    d = s.as_dict()
    assert d["time_scale"] == s.time_scale and "scenario" not in d


def test_scale_for_payload_logic_with_a_stand_in_simulator(fig4):
    """A stand-in for simulate() whose peak torque is 3 Nm without payload and 12 Nm with
    it (the paper's numbers): T′ = 10 √(12/3) = 20 s, ω′ = 1.2 rad/s, as in Fig. 6; with
    verify, the scaled run's peak is what the 1/T² law predicts."""
    import numpy as np

    seen = []

    class Result:
        def __init__(self, tau):
            self.tau = np.array([[tau]])

    def fake(scenario):
        seen.append((scenario.payload_mass_kg, scenario.duration_s))
        base = 3.0 if scenario.payload_mass_kg == 0 else 12.0
        return Result(base * (10.0 / scenario.duration_s) ** 2)

    s = scale_for_payload(fig4, 100.0, verify=True, simulate=fake)
    assert seen[:2] == [(0.0, 10.0), (100.0, 10.0)]
    assert s.scaled_duration_s == pytest.approx(20.0, rel=1e-15)
    assert s.scaled_omega_rad_s == pytest.approx(1.2, rel=1e-15)
    assert s.scenario.sim_time == pytest.approx(40.0, rel=1e-15)
    assert s.peak_torque_scaled_Nm == pytest.approx(3.0, rel=1e-15)


def test_bandwidth_rule_and_the_papers_2_4_rad_s():
    """4/T Hz = 2π·4/T rad/s = 2.513 rad/s at T = 10 s; the paper's 2.4 is 4.5 % below it."""
    assert bandwidth_rule_rad_s(10.0) == pytest.approx(0.8 * math.pi, rel=1e-15)
    assert 2.4 / bandwidth_rule_rad_s(10.0) == pytest.approx(0.9549, abs=1e-4)


def test_scaled_scenario_scales_per_mode_poles_and_keeps_null_sim_time(fig4):
    s = dataclasses.replace(fig4, sim_time_s=None, modal_poles=[ModalPole(2.0, 0.7), ModalPole(3.0, 0.8), ModalPole(4.0, 0.9), ModalPole(5.0, 1.0)])
    out = scaled_scenario(s, 2.0)
    assert out.sim_time_s is None and out.sim_time == pytest.approx(2 * s.sim_time)
    assert [p.omega_rad_s for p in out.modal_poles] == [1.0, 1.5, 2.0, 2.5]
    assert [p.zeta for p in out.modal_poles] == [0.7, 0.8, 0.9, 1.0]
    assert out.duration_s == 20.0 and out.omega_rad_s == s.omega_rad_s  # unused with modal_poles: left as it is
    assert s.modal_poles[0].omega_rad_s == 2.0  # the input is not modified
    assert scaled_scenario(fig4, 2.0).omega_rad_s == pytest.approx(1.2, rel=1e-15)  # without them, ω′ = ω T/T′


@pytest.mark.parametrize("bad", [0.0, -1.0, 150.0, float("nan")])
def test_bad_payload_raises_naming_it(fig4, bad):
    with pytest.raises(ValueError, match=r"payload mass must be in \(0, 100\] kg, got"):
        scale_for_payload(fig4, bad, simulate=lambda s: pytest.fail("must not simulate"))


def test_bad_time_scale_raises(fig4):
    with pytest.raises(ValueError, match="time_scale must be finite and > 0, got 0"):
        scaled_scenario(fig4, 0.0)


def test_peak_torque_is_the_max_over_joints_and_time():
    import numpy as np

    class R:
        tau = np.array([[0.0, -3.0], [2.5, 1.0]])

    assert peak_torque_Nm(R()) == 3.0


# --------------------------------------------------------------------------- #
# Payload runs: the nominal run of eq. (16) carries no payload, and constant gains tuned with one.
#
# Expected values are independent of the code under test: the scenarios each run
# sees are recorded by a stand-in simulator, peak torques are compared with
# plain ``simulate`` runs of the same scenarios, and the constant-gain poles are
# the eigenvalues of the closed loop written out on Drake's mass matrix
# (``CalcMassMatrix`` with the payload set on the plant).
# --------------------------------------------------------------------------- #
class _Result:
    def __init__(self, tau):
        self.tau = np.array([[tau, -tau / 2]])


def test_the_nominal_run_drops_the_scenarios_own_payload():
    """payload_T10 carries 100 kg; scaling it for 50 kg runs 0 kg, then 50 kg, then 50 kg at T′.
    Stand-in torque 2 + m/10 Nm at T = 10 s, ∝ 1/T²: T′ = 10 √(7/2) s exactly."""
    _, scenario = load_scenario("payload_T10")
    assert scenario.payload_mass_kg == 100.0
    seen = []

    def fake(s):
        seen.append((s.payload_mass_kg, s.duration_s, s.omega_rad_s))
        return _Result((2.0 + s.payload_mass_kg / 10.0) * (10.0 / s.duration_s) ** 2)

    res = scale_for_payload(scenario, 50.0, verify=True, simulate=fake)
    T2 = 10.0 * math.sqrt(7.0 / 2.0)
    assert [m for m, _, _ in seen] == [0.0, 50.0, 50.0]
    assert seen[0][1:] == (10.0, 2.4) and seen[1][1:] == (10.0, 2.4)
    assert seen[2][1] == pytest.approx(T2, rel=1e-14) and seen[2][2] == pytest.approx(24.0 / T2, rel=1e-14)
    assert res.peak_torque_nominal_Nm == 2.0 and res.peak_torque_payload_Nm == 7.0
    assert res.peak_torque_scaled_Nm == pytest.approx(2.0, rel=1e-14)
    assert res.scenario.payload_mass_kg == 50.0
    assert scenario.payload_mass_kg == 100.0  # the input is not modified


def test_nominal_and_payload_peaks_are_those_of_plain_runs():
    """With real simulations: the nominal peak of payload_T10 is fig4's (0 kg), and the payload
    peak is payload_T10's own (100 kg, modelled); the runs are deterministic, so 1e-12."""
    _, loaded = load_scenario("payload_T10")
    _, fig4 = load_scenario("fig4")
    runs = []

    def recording(s):
        runs.append(simulate(s))
        return runs[-1]

    res = scale_for_payload(loaded, 100.0, simulate=recording)
    assert res.peak_torque_nominal_Nm == pytest.approx(float(np.abs(simulate(fig4).tau).max()), rel=1e-12)
    assert res.peak_torque_payload_Nm == pytest.approx(float(np.abs(runs[1].tau).max()), rel=1e-12)
    assert res.peak_torque_payload_Nm > 3 * res.peak_torque_nominal_Nm


def test_a_pinned_sim_time_scales_with_the_duration():
    _, fig4 = load_scenario("fig4")
    s = scaled_scenario(dataclasses.replace(fig4, sim_time_s=25.0), 2.0)
    assert s.sim_time_s == 50.0 and s.duration_s == 2 * fig4.duration_s


def test_zero_nominal_torque_is_refused():
    _, fig4 = load_scenario("fig4")
    with pytest.raises(ValueError, match="nothing to scale against"):
        scale_for_payload(fig4, 10.0, simulate=lambda s: _Result(0.0))


def test_peak_torque_counts_negative_torques():
    assert peak_torque_Nm(_Result(4.0)) == 4.0
    assert peak_torque_Nm(type("R", (), {"tau": np.array([[1.0, -5.0]])})()) == 5.0


# --------------------------------------------------------------------------- #
# A task is named, not its payload field; the nominal run holds no payload model.
# --------------------------------------------------------------------------- #
def test_a_task_is_refused_naming_the_task():
    _, task = load_scenario("pick_and_place")
    with pytest.raises(ValueError) as info:
        scale_for_payload(task, 10.0, simulate=lambda s: pytest.fail("must not simulate"))
    msg = str(info.value)
    assert msg.startswith("the scenario is a task of 3 segment(s) (scenario field 'task'") and "payload_mass_kg' =" not in msg
    check_single_move(load_scenario("fig4")[1])  # a single move passes


@pytest.mark.parametrize("bad, shown", [(np.float64("nan"), "nan"), (100.0000001, "100.0000001"), (True, "true"), ("5", "'5'")])
def test_payload_refusals_print_plain_values(bad, shown):
    with pytest.raises(ValueError) as info:
        check_payload_mass(bad)
    assert str(info.value) == f"payload mass must be in (0, 100] kg, got {shown}"


def test_payload_bounds_are_open_below_and_closed_above():
    assert check_payload_mass(100.0) == 100.0 and check_payload_mass(np.float64(1e-9)) == 1e-9
    with pytest.raises(ValueError):
        check_payload_mass(0.0)


def test_the_nominal_run_holds_no_payload_model_and_the_payload_run_keeps_the_scenarios():
    _, scenario = load_scenario("payload_T10", ["controller_payload_error=-0.2"])
    seen = []

    def fake(s):
        seen.append(s)
        return _Result((2.0 + s.payload_mass_kg / 10.0) * (10.0 / s.duration_s) ** 2)

    scale_for_payload(scenario, 50.0, verify=True, simulate=fake)
    nominal, loaded, scaled = seen
    assert nominal.payload_mass_kg == 0.0 and nominal.controller_payload_error == 0.0 and nominal.controller_payload_mass_kg == 0.0
    assert loaded.controller_payload_error == -0.2 and loaded.controller_payload_mass_kg == pytest.approx(40.0, rel=1e-15)
    assert scaled.controller_payload_mass_kg == pytest.approx(40.0, rel=1e-15)


def test_the_full_arms_nominal_run_drops_the_payload_body():
    _, s = load_scenario("full_move_and_turn")
    seen = []

    def fake(x):
        seen.append(x)
        return _Result((2.0 + x.payload_mass_kg / 10.0) * (10.0 / x.duration_s) ** 2)

    scale_for_payload(s, 20.0, simulate=fake)
    assert seen[0].payload_inertia_kg_m2 is None and seen[0].payload_offset_m == 0.0 and seen[0].payload_mass_kg == 0.0
    assert seen[1].payload_inertia_kg_m2 == s.payload_inertia_kg_m2 and seen[1].payload_offset_m == 0.15


def test_an_invalid_scaled_run_names_eq16s_T():
    """ω = 0.0015 rad/s and a time scale of 2 give ω′ = 0.00075, below the range: refused naming T′, before its run."""
    from diagrams.config.scenario import ScenarioError

    _, s = load_scenario("fig4", ["omega_rad_s=0.0015"])
    runs = []

    def fake(x):
        runs.append(x)
        return _Result(1.0 if x.payload_mass_kg == 0 else 4.0)

    with pytest.raises(ScenarioError) as info:
        scale_for_payload(s, 10.0, verify=True, simulate=fake)
    msg = str(info.value)
    assert msg.startswith("eq. 16 scales T = 10 s by √(τ_payload/τ_nominal) = √(4/1) = 2 to T′ = 20 s, and that run is refused: ")
    assert "'omega_rad_s' must be in [0.001, 1000] rad/s, got 0.00075" in msg and len(runs) == 2


def test_a_scaled_run_above_the_work_bound_is_refused_before_it_runs():
    from diagrams.config.scenario import ScenarioError

    _, s = load_scenario("fig4", ["duration_s=2000", "omega_rad_s=0.0125"])
    runs = []

    def fake(x):
        runs.append(x)
        return _Result(1.0 if x.payload_mass_kg == 0 else 9.0)  # T′ = 3 T: 12000 s simulated, above the step bound

    with pytest.raises(ScenarioError, match=r"to T′ = 6000 s, and that run is refused: this run needs at least"):
        scale_for_payload(s, 10.0, verify=True, simulate=fake)
    assert len(runs) == 2
    assert scale_for_payload(s, 10.0, verify=False, simulate=fake).scaled_duration_s == 6000.0  # not run: not bounded
    runs.clear()
    res = scale_for_payload(s, 10.0, verify=True, simulate=fake, allow_long=True)  # --allow-long: the scaled run is made
    assert len(runs) == 3 and runs[2].duration_s == 6000.0 and res.peak_torque_scaled_Nm == 9.0
