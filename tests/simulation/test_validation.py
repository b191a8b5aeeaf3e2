"""Every numeric scenario field that must be positive refuses 0, negatives, inf and NaN.

``threshold_deg`` and ``log_period_s`` were accepted unchecked once; this table
covers each positive field, naming it in a one-line ScenarioError (a
ValueError).  Only the lower bound (> 0, finite) is tested here; upper bounds
are documented with the work bounds of the preflight.
"""

import pytest

from diagrams.config.scenario import ScenarioError
from diagrams.simulation.validation import load_scenario
from diagrams.control.modal import scenario_poles
from diagrams.planning.scenario_reference import start_configuration

POSITIVE_FIELDS = [
    "duration_s",
    "sim_time_s",
    "omega_rad_s",
    "zeta",
    "log_period_s",
    "gain_update.period_s",
    "gain_update.threshold_deg",
    "gain_update.check_period_s",
    "simulator.max_step_size",
    "simulator.accuracy",
]
BAD_VALUES = ["0", "-1", "-1e-3", ".inf", "-.inf", ".nan"]


@pytest.mark.parametrize("value", BAD_VALUES)
@pytest.mark.parametrize("field", POSITIVE_FIELDS)
def test_positive_fields_refuse_non_positive_and_non_finite(field, value):
    with pytest.raises(ScenarioError) as info:
        load_scenario("fig4", [f"{field}={value}"])
    msg = str(info.value)
    assert "\n" not in msg
    assert f"'{field}'" in msg


@pytest.mark.parametrize("value", BAD_VALUES)
@pytest.mark.parametrize("key", ["omega_rad_s", "zeta"])
def test_per_mode_poles_refuse_non_positive_and_non_finite(key, value):
    poles = [{"omega_rad_s": 2.4, "zeta": 1.0} for _ in range(4)]
    poles[2][key] = value
    text = "[" + ",".join("{" + ", ".join(f"{k}: {v}" for k, v in p.items()) + "}" for p in poles) + "]"
    with pytest.raises(ScenarioError, match=rf"'modal_poles\[2\]\.{key}'"):
        load_scenario("fig4", [f"modal_poles={text}"])


@pytest.mark.parametrize("n", [1, 3, 5])
def test_modal_poles_need_one_per_mode(n):
    text = "[" + ",".join(["{omega_rad_s: 2.4, zeta: 1.0}"] * n) + "]"
    with pytest.raises(ScenarioError, match=rf"'modal_poles' must list 4 poles .*got {n}"):
        load_scenario("fig4", [f"modal_poles={text}"])


@pytest.mark.parametrize("field, value", [("payload_mass_kg", "-0.5"), ("payload_mass_kg", "100.001"), ("payload_mass_kg", ".nan"), ("redundancy.orbit_angle_rad", ".inf"), ("redundancy.shoulder", "2"), ("simulator.start_time", "1.0")])
def test_other_ranges(field, value):
    with pytest.raises(ScenarioError, match=rf"'{field}'"):
        load_scenario("fig4", [f"{field}={value}"])


@pytest.mark.parametrize("override", ["gain_update.threshold_deg=0.5", "log_period_s=0.05", "payload_mass_kg=100", "payload_mass_kg=0", "modal_poles=[{omega_rad_s: 2.4, zeta: 0.5},{omega_rad_s: 2.4, zeta: 0.8},{omega_rad_s: 2.4, zeta: 1.3},{omega_rad_s: 2.4, zeta: 2.0}]"])
def test_values_in_range_are_accepted(override):
    _, s = load_scenario("fig4", [override])
    key, value = override.split("=", 1)
    if key == "modal_poles":
        assert scenario_poles(s).zeta == (0.5, 0.8, 1.3, 2.0) and scenario_poles(s).omega_rad_s == (2.4,) * 4
    elif "." in key:
        assert getattr(s.gain_update, key.split(".")[1]) == float(value)
    else:
        assert getattr(s, key) == float(value)


def test_sim_time_defaults_to_twice_the_duration():
    _, s = load_scenario("fig4", ["sim_time_s=null", "duration_s=7"])
    assert s.sim_time_s is None and s.sim_time == 14.0
    _, s = load_scenario("fig4", ["sim_time_s=30"])
    assert s.sim_time == 30.0


def test_controller_payload_follows_model_payload():
    _, s = load_scenario("payload_T10", ["model_payload=false"])
    assert s.payload_mass_kg == 100.0 and s.controller_payload_mass_kg == 0.0
    _, s = load_scenario("payload_T10")
    assert s.controller_payload_mass_kg == 100.0


def test_pseudo_inverse_starts_from_theta3_zero():
    """The pseudo-inverse scheme starts at the IK with θ3 = 0 whatever orbit_angle_rad says."""
    _, s = load_scenario("fig5", ["redundancy.orbit_angle_rad=0.3"])
    assert start_configuration(s)[2] == 0.0
    _, s = load_scenario("fig4", ["redundancy.orbit_angle_rad=0.3"])
    assert start_configuration(s)[2] == 0.3
