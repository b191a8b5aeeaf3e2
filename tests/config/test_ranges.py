"""Tests of :mod:`diagrams.config.ranges`.

The table of allowed ranges: each range is ordered, holds the schema's defaults
and the paper's values, and sits where the docstrings and the README say.
"""

import ast
import math
from pathlib import Path

import pytest

from diagrams.config import ranges as R
from diagrams.config.scenario import (
    FrictionConfig,
    GainUpdateConfig,
    MotorConfig,
    RedundancyConfig,
    Scenario,
    WallConfig,
    list_scenarios,
    read_scenario_source,
)

#: Every (lo, hi) range of the table.
RANGES = {name: value for name, value in vars(R).items() if name.endswith("_RANGE") or "_RANGE_" in name}


def test_the_table_imports_nothing():
    tree = ast.parse(Path(R.__file__).read_text())
    assert not [n for n in ast.walk(tree) if isinstance(n, (ast.Import, ast.ImportFrom))]


@pytest.mark.parametrize("name", sorted(RANGES))
def test_every_range_is_an_ordered_finite_pair(name):
    lo, hi = RANGES[name]
    assert math.isfinite(lo) and math.isfinite(hi) and lo < hi


@pytest.mark.parametrize(
    "name",
    ["OMEGA_RANGE_RAD_S", "ZETA_RANGE", "DURATION_RANGE_S", "RATE_RANGE_HZ", "DRIVE_BANDWIDTH_RANGE_HZ", "WALL_STIFFNESS_RANGE_N_M",
     "STICTION_TOLERANCE_RANGE_M_S", "FRICTION_SMOOTHING_RANGE_RAD_S", "ORBIT_RATE_RANGE_RAD_S", "DLS_DAMPING_RANGE_M_RAD",
     "MARGINS_DRIVE_BANDWIDTH_RANGE_HZ", "MARGINS_RATE_RANGE_HZ"],
)
def test_ranges_of_fields_that_must_be_positive_exclude_zero(name):
    assert RANGES[name][0] > 0


@pytest.mark.parametrize(
    "name",
    ["WALL_DISSIPATION_RANGE_S_M", "WALL_FRICTION_RANGE", "CLEARANCE_MARGIN_RANGE_M", "DLS_PATH_GAIN_RANGE", "NULL_SPACE_GAIN_RANGE",
     "GOAL_BEHIND_WALL_RANGE_M", "MARGINS_DELAY_RANGE_S"],
)
def test_ranges_of_fields_that_may_be_zero_start_at_zero(name):
    assert RANGES[name][0] == 0.0


def _inside(value, rng):
    return rng[0] <= value <= rng[1]


def test_the_schema_defaults_are_inside_their_ranges():
    s, g, r, m, f, w = Scenario(), GainUpdateConfig(), RedundancyConfig(), MotorConfig(), FrictionConfig(), WallConfig()
    assert _inside(s.omega_rad_s, R.OMEGA_RANGE_RAD_S) and _inside(s.zeta, R.ZETA_RANGE) and _inside(s.duration_s, R.DURATION_RANGE_S)
    assert 0 < g.threshold_deg <= R.MAX_THRESHOLD_DEG
    assert _inside(m.bandwidth_hz, R.DRIVE_BANDWIDTH_RANGE_HZ) and m.model in R.MOTOR_MODELS and s.arm in R.ARMS
    assert _inside(f.smoothing_velocity_rad_s, R.FRICTION_SMOOTHING_RANGE_RAD_S)
    assert _inside(w.stiffness_N_m, R.WALL_STIFFNESS_RANGE_N_M) and _inside(w.dissipation_s_m, R.WALL_DISSIPATION_RANGE_S_M)
    assert _inside(w.friction, R.WALL_FRICTION_RANGE) and _inside(w.stiction_tolerance_m_s, R.STICTION_TOLERANCE_RANGE_M_S)
    assert _inside(r.clearance_margin_m, R.CLEARANCE_MARGIN_RANGE_M) and _inside(r.max_orbit_rate_rad_s, R.ORBIT_RATE_RANGE_RAD_S)
    assert _inside(r.dls_damping_max_m_rad, R.DLS_DAMPING_RANGE_M_RAD) and _inside(r.dls_singular_threshold_m_rad, R.DLS_DAMPING_RANGE_M_RAD)
    assert _inside(r.dls_path_gain, R.DLS_PATH_GAIN_RANGE) and _inside(r.null_space_gain, R.NULL_SPACE_GAIN_RANGE)
    assert _inside(s.payload_mass_kg, (0.0, R.MAX_PAYLOAD_KG))
    assert R.MARGINS_PADE_ORDER_RANGE[0] <= R.MARGINS_PADE_ORDER <= R.MARGINS_PADE_ORDER_RANGE[1]


def test_the_papers_values_are_inside_the_ranges():
    # Fig. 4/5: 2.4 rad/s at T = 10 s; Fig. 6: 1.2 rad/s at T = 20 s with 100 kg; gain updates every 5° of pitch.
    for omega in (1.2, 2.4):
        assert _inside(omega, R.OMEGA_RANGE_RAD_S)
    for T in (10.0, 20.0):
        assert _inside(T, R.DURATION_RANGE_S)
    assert R.MAX_PAYLOAD_KG == 100.0 and 5.0 <= R.MAX_THRESHOLD_DEG == 180.0
    assert R.EFFORT_LIMIT_NM == 200.0  # the joint torque capability the paper sizes the arm for
    assert R.PLAN_TORQUE_FRACTION * R.EFFORT_LIMIT_NM == pytest.approx(3.0, rel=1e-15)  # Fig. 4's ~3 Nm peak
    assert R.DEFAULT_TIP_SPEED_M_S == 0.5  # the paper's tip-speed requirement


def test_the_documented_bounds():
    # The values the module's comments and the README's table of fields give.
    assert R.OMEGA_RANGE_RAD_S == (1e-3, 1e3) and R.ZETA_RANGE == (1e-3, 1e2) and R.DURATION_RANGE_S == (1e-3, 1e5)
    assert R.RATE_RANGE_HZ == (0.1, 1e5) and R.MAX_DELAY_SAMPLES == 10_000 and R.DRIVE_BANDWIDTH_RANGE_HZ == (1e-2, 1e4)
    assert R.GOAL_BEHIND_WALL_RANGE_M == (0.0, 0.5) and R.MAX_OBSTACLES == 100
    assert R.PLAN_TOLERANCE == 0.02 and R.PLAN_MAX_ITERATIONS == 8 and R.MARGINS_PADE_ORDER == 6


def test_peak_speed_factor_is_the_quintics_peak_over_mean():
    # s(u) = 10u³ - 15u⁴ + 6u⁵: ds/du = 30u²(1 - u)², largest at u = 1/2.
    assert R.PEAK_SPEED_FACTOR == 30 * 0.25 * 0.25 == 15 / 8


def test_the_tables_are_the_arm_layers():
    from diagrams.arm import parameters
    from diagrams.arm.seven_dof.geometry import FULL_JOINT_NAMES

    assert R.ARM_JOINT_COUNTS == {"positioning": len(parameters.JOINT_NAMES), "full": len(FULL_JOINT_NAMES)}
    assert set(R.ARM_JOINT_COUNTS) == set(R.ARMS)
    assert parameters.MAX_PAYLOAD_KG == R.MAX_PAYLOAD_KG and parameters.EFFORT_LIMIT_NM == R.EFFORT_LIMIT_NM
    assert R.MOTOR_MODELS == ("none", "first_order", "dc")


def test_the_size_bounds_leave_room_for_every_shipped_scenario():
    for name in list_scenarios():
        _, text = read_scenario_source(name)
        assert 50 * len(text.encode()) <= R.MAX_SCENARIO_BYTES
    assert R.MAX_STRING_CHARS >= 1000 and R.MAX_OVERRIDE_CHARS >= R.MAX_STRING_CHARS
    assert R.MAX_SCENARIO_BYTES == 262_144  # ~1 s of pydrake's YAML parser
