"""`plan_move` and `redundant-arm plan`: every plan checked by simulating its answer.

Each plan is re-simulated here from the returned T and ω alone (a scenario built
from YAML, not the plan's own scenario), and the peak commanded torque of that
run is compared with torque_fraction × 200 Nm.  Moves are short and torque
fractions high where the test allows, so that each simulation is a few seconds
of simulated time.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from diagrams.studies.move_planning import plan_move
from diagrams.config.scenario import Scenario
from diagrams.simulation.validation import scenario_from_yaml
from diagrams.simulation.run import simulate
from diagrams.planning.trajectory import quintic_tip_path

#: The paper's Fig. 4–6 move.
FIG4_START, FIG4_GOAL = np.array([-0.8, 1.0, 0.6]), np.array([0.6, 1.2, -0.8])
_MID = 0.5 * (FIG4_START + FIG4_GOAL)
_DIR = (FIG4_GOAL - FIG4_START) / np.linalg.norm(FIG4_GOAL - FIG4_START)
#: Thin the kept samples (the integrator and the full-resolution peaks do not change).
BASE = Scenario(log_period_s=1.0)


def _segment(length_m, centre=_MID, direction=_DIR):
    return (centre - 0.5 * length_m * direction).tolist(), (centre + 0.5 * length_m * direction).tolist()


def _resimulate(plan):
    """Peak |τ| of a fresh run built from the plan's T and ω only (default scenario otherwise)."""
    text = (
        f"start: {list(plan.start)}\ngoal: {list(plan.goal)}\nduration_s: {plan.duration_s!r}\n"
        f"omega_rad_s: {plan.omega_rad_s!r}\npayload_mass_kg: {plan.payload_mass_kg!r}\nlog_period_s: 1.0\n"
    )
    result = simulate(scenario_from_yaml(text))
    return max(result.summary()["max_abs_torque_Nm"]), result


@pytest.mark.parametrize(
    "length_m, payload_kg, fraction",
    [
        (0.6, 0.0, 0.04),  # short, no payload
        (1.0, 40.0, 0.08),  # longer, with a payload
        (0.5, 100.0, 0.1),  # the largest payload
    ],
)
def test_plan_peak_torque_is_the_target_when_simulated(length_m, payload_kg, fraction):
    start, goal = _segment(length_m)
    plan = plan_move(start, goal, payload_mass_kg=payload_kg, torque_fraction=fraction, base=BASE)
    assert plan.binding_rule == "torque_fraction"
    target = fraction * 200.0
    peak, _ = _resimulate(plan)
    assert abs(peak / target - 1.0) <= 0.05  # the tolerance
    assert abs(peak / target - 1.0) <= plan.tolerance + 1e-9  # and the plan's own, stated one
    assert plan.iterations == len(plan.history) >= 1
    # the 4/T Hz rule, ω = 2π·4/T, met exactly by default
    assert plan.omega_rad_s == pytest.approx(2 * math.pi * 4 / plan.duration_s, rel=1e-12)
    # the quintic's peak speed is within the default 0.5 m/s (checked on the path itself)
    t = np.linspace(0, plan.duration_s, 20001)
    _, v, _ = quintic_tip_path(t, start, goal, plan.duration_s)
    assert np.linalg.norm(v, axis=1).max() <= 0.5


def test_tip_speed_binds_a_fast_move():
    # a 100 Nm target would allow a move of about 1.5 s; 0.5 m/s on the peak asks for 1.875·d/0.5
    start, goal = _segment(1.0)
    plan = plan_move(start, goal, torque_fraction=0.5, tip_speed_m_s=0.5, base=BASE)
    assert plan.binding_rule == "tip_speed"
    t = np.linspace(0, plan.duration_s, 20001)
    _, v, _ = quintic_tip_path(t, start, goal, plan.duration_s)
    assert np.linalg.norm(v, axis=1).max() == pytest.approx(0.5, rel=1e-6)  # the limit, reached
    peak, result = _resimulate(plan)
    assert peak < 0.5 * 200.0  # the torque rule alone would have allowed a faster move
    assert plan.peak_torque_Nm == pytest.approx(peak, rel=1e-9)
    # the simulated tip (not only the command) stays near the limit: lag only lowers the peak speed
    tip_speed = np.linalg.norm(np.diff(result.tip, axis=0), axis=1) / np.diff(result.t)
    assert tip_speed.max() <= 0.5 * 1.05


def test_bandwidth_binds_when_the_poles_are_capped():
    # poles at most 4 rad/s: the 4/T Hz rule then needs T >= 2π·4/4 = 6.28 s
    start, goal = _segment(0.8)
    plan = plan_move(start, goal, torque_fraction=0.5, tip_speed_m_s=5.0, max_omega_rad_s=4.0, base=BASE)
    assert plan.binding_rule == "bandwidth"
    assert plan.duration_s == pytest.approx(2 * math.pi, rel=1e-12)
    assert plan.omega_rad_s == pytest.approx(4.0, rel=1e-12)
    peak, _ = _resimulate(plan)
    assert peak < 0.5 * 200.0


def test_doubling_the_distance_scales_T_by_sqrt2():
    """The torque rule with ω·T fixed: peak ≈ K(path) d / T², so at a fixed peak T ∝ √d.

    Doubling d (same midpoint and direction) should multiply T by √2 and the
    average tip speed d/T by √2 -- not keep it constant (T ∝ d), which would
    halve the peak torque.  K changes because the longer path visits other
    configurations; its effect is estimated here from Drake's mass matrix along
    the two desired joint paths (the design-model torque M(θ) θ̈, independent
    of the planner), and the tolerance is that estimate plus the two plans'
    own 2 % peak tolerances (1 % each on T).
    """
    from diagrams.arm.kinematics import inverse_kinematics
    from diagrams.arm.model import make_plant, set_payload_mass

    payload = 50.0
    plans = {}
    for L in (0.6, 1.2):
        plans[L] = plan_move(*_segment(L), payload_mass_kg=payload, torque_fraction=0.1, tip_speed_m_s=5.0, base=BASE)
        assert plans[L].binding_rule == "torque_fraction"
    ratio = plans[1.2].duration_s / plans[0.6].duration_s

    plant = make_plant()
    ctx = plant.CreateDefaultContext()
    set_payload_mass(plant, ctx, payload)

    def design_peak(L):  # max |M(θ(s)) θ''(s)| s̈ at T = 1, the inertia term of eq. 3 at its peak
        u = np.linspace(0, 1, 801)
        start, goal = map(np.asarray, _segment(L))
        q = np.unwrap(inverse_kinematics(start + u[:, None] * (goal - start), 0.0, -1, 1), axis=0)
        t = np.linspace(0, 1, 801)
        frac = t * t * t * (10 - 15 * t + 6 * t * t)
        s_dot = 30 * t**2 * (1 - t) ** 2
        s_ddot = 60 * t * (1 - t) * (1 - 2 * t)
        d1 = np.gradient(q, u, axis=0)
        d2 = np.gradient(d1, u, axis=0)
        peak = 0.0
        for k in range(len(t)):
            i = min(int(round(frac[k] * 800)), 800)
            plant.SetPositions(ctx, q[i])
            qdd = d2[i] * s_dot[k] ** 2 + d1[i] * s_ddot[k]
            peak = max(peak, np.abs(plant.CalcMassMatrix(ctx) @ qdd).max())
        return peak

    config_effect = abs(math.sqrt(design_peak(1.2) / (2 * design_peak(0.6))) - 1.0)
    assert config_effect < 0.06  # the configuration changes K by a few percent here
    assert ratio == pytest.approx(math.sqrt(2), rel=config_effect + 0.02)
    speed_ratio = plans[1.2].average_tip_speed_m_s / plans[0.6].average_tip_speed_m_s
    assert speed_ratio == pytest.approx(math.sqrt(2), rel=config_effect + 0.02)


@pytest.mark.slow
def test_paper_fig4_to_fig6_move():
    """The paper: 3 Nm nominal at T = 10 s with 2.4 rad/s; with 100 kg, T → 20 s and ω → 1.2 rad/s.

    With the paper's ω T = 24 (bandwidth factor 0.955) the plan for 3 Nm
    should give T near 10 s, and with 100 kg T about twice that and ω about
    1.2 rad/s.  The project's model peaks at 3.6 Nm at T = 10 s (the paper
    reads "about 3 Nm" off a plot) and 12.5 Nm with 100 kg, so T0 is about
    10 % above 10 s and the stretch √(12.5/3.6) = 1.86, 7 % below 2: hence
    15 % and 10 % tolerances.
    """
    c = 24.0 / (8 * math.pi)
    nominal = plan_move(FIG4_START, FIG4_GOAL, torque_fraction=0.015, bandwidth_factor=c, base=BASE)
    loaded = plan_move(FIG4_START, FIG4_GOAL, payload_mass_kg=100.0, torque_fraction=0.015, bandwidth_factor=c, base=BASE)
    for plan in (nominal, loaded):
        assert plan.binding_rule == "torque_fraction"
        assert plan.peak_torque_Nm == pytest.approx(3.0, rel=0.05)
    assert nominal.duration_s == pytest.approx(10.0, rel=0.15)
    assert nominal.omega_rad_s == pytest.approx(2.4, rel=0.15)
    assert loaded.duration_s / nominal.duration_s == pytest.approx(2.0, rel=0.10)
    assert loaded.omega_rad_s == pytest.approx(1.2, rel=0.10)
    # eq. 16's own prediction from the two T = 10 s peaks, against the iterated plan
    tau = {m: max(simulate(Scenario(payload_mass_kg=m, log_period_s=1.0)).summary()["max_abs_torque_Nm"]) for m in (0.0, 100.0)}
    assert loaded.duration_s / nominal.duration_s == pytest.approx(math.sqrt(tau[100.0] / tau[0.0]), rel=0.03)


# --------------------------------------------------------------------------- #
# bad input
# --------------------------------------------------------------------------- #
@pytest.mark.parametrize(
    "kwargs, words",
    [
        (dict(torque_fraction=0.0), "torque fraction"),
        (dict(torque_fraction=2.0), "torque fraction"),
        (dict(torque_fraction=float("nan")), "torque fraction"),
        (dict(payload_mass_kg=-1.0), "payload"),
        (dict(tip_speed_m_s=0.0), "tip speed"),
        (dict(tolerance=0.0), "tolerance"),
        (dict(max_iterations=0), "max iterations"),
    ],
)
def test_plan_move_refuses_bad_parameters(kwargs, words):
    with pytest.raises(ValueError, match=words) as info:
        plan_move(FIG4_START, FIG4_GOAL, base=BASE, **kwargs)
    assert "\n" not in str(info.value)


def test_plan_move_refuses_bad_moves():
    with pytest.raises(ValueError, match="coincide"):
        plan_move(FIG4_START, FIG4_START, base=BASE)
    with pytest.raises(ValueError, match="reachable distances"):
        plan_move(FIG4_START, [3.0, 0.0, 0.0], base=BASE)


# --------------------------------------------------------------------------- #
# Refusals name the rule and the parameter that set T, before any simulation.
# --------------------------------------------------------------------------- #
class _Peak:
    def __init__(self, peak):
        self.peak_torque_Nm = peak


def _no_simulation(scenario):
    pytest.fail("must be refused before simulating")


@pytest.mark.parametrize(
    "kwargs, words",
    [
        (dict(max_omega_rad_s=1e-3), "the bandwidth rule (T >= c·2π·4 / max omega, max omega 0.001 rad/s, bandwidth factor 1.0) sets T = 25132.7 s"),
        (dict(tip_speed_m_s=1e-3), "the tip-speed rule (T >= 1.875 d / tip speed, tip speed 0.001 m/s) sets T = "),
        (dict(tip_speed_m_s=1e-6), "the tip-speed rule (T >= 1.875 d / tip speed, tip speed 1e-06 m/s) needs T = "),
        (dict(torque_fraction=1e-9), "the torque rule (peak torque = torque fraction 1e-09 × 200 Nm) needs T = "),
        (dict(torque_fraction=1e-13), "the torque rule (peak torque = torque fraction 1e-13 × 200 Nm) needs T = "),
    ],
)
def test_a_plan_beyond_the_bounds_names_the_rule_that_set_T(kwargs, words):
    with pytest.raises(ValueError) as info:
        plan_move(FIG4_START, FIG4_GOAL, base=BASE, simulate=_no_simulation, **kwargs)
    msg = str(info.value)
    assert msg.startswith(words) and "\n" not in msg
    for blamed in ("log clock", "'omega_rad_s'", "'duration_s'", "set by"):
        assert blamed not in msg


def test_the_bounds_named_are_the_rules():
    with pytest.raises(ValueError) as info:
        plan_move(FIG4_START, FIG4_GOAL, base=BASE, simulate=_no_simulation, max_omega_rad_s=1e-3)
    T = 1.0 * 2 * math.pi * 4 / 1e-3  # c·2π·4/ω_max
    assert f"sets T = {T:.6g} s" in str(info.value) and "raise max omega or lower the bandwidth factor, or pass --allow-long" in str(info.value)
    d = float(np.linalg.norm(FIG4_GOAL - FIG4_START))
    with pytest.raises(ValueError, match=r"above the longest duration 100000 s; raise the tip speed$") as info:
        plan_move(FIG4_START, FIG4_GOAL, base=BASE, simulate=_no_simulation, tip_speed_m_s=1e-6)
    assert f"needs T = {1.875 * d / 1e-6:.6g} s" in str(info.value)
    with pytest.raises(ValueError, match=r"is below the lowest 0.001 rad/s; raise the torque fraction$"):
        plan_move(FIG4_START, FIG4_GOAL, base=BASE, simulate=_no_simulation, torque_fraction=1e-9)


def test_allow_long_lets_a_long_plan_through_to_the_simulation():
    seen = []

    def stub(s):
        seen.append(s)
        return _Peak(3.0)  # the target of the default fraction: one iteration

    plan = plan_move(FIG4_START, FIG4_GOAL, base=BASE, simulate=stub, max_omega_rad_s=1e-2, allow_long=True)
    assert plan.binding_rule == "bandwidth" or plan.duration_s >= 2 * math.pi * 4 / 1e-2
    assert seen and seen[0].duration_s == pytest.approx(2 * math.pi * 4 / 1e-2, rel=1e-12)


@pytest.mark.parametrize(
    "kwargs, text",
    [
        (dict(payload_mass_kg=np.float64("nan")), "payload mass must be in [0, 100] kg, got nan"),
        (dict(payload_mass_kg=100.0000001), "payload mass must be in [0, 100] kg, got 100.0000001"),
        (dict(torque_fraction=0.0), "torque fraction must be in (0, 1] of 200 Nm, got 0.0"),
        (dict(torque_fraction=np.float64(1.0000000001)), "torque fraction must be in (0, 1] of 200 Nm, got 1.0000000001"),
        (dict(tip_speed_m_s=0.0), "tip speed must be in (0, 1000] m/s, got 0.0"),
        (dict(tolerance=0.5000001), "tolerance must be in [0.0001, 0.5], got 0.5000001"),
        (dict(bandwidth_factor=0.0999), "bandwidth factor must be in [0.1, 10], got 0.0999"),
        (dict(max_omega_rad_s=1000.5), "max omega must be in [0.001, 1000] rad/s, got 1000.5"),
        (dict(max_iterations=51), "max iterations must be an integer in [1, 50], got 51"),
    ],
)
def test_parameter_refusals_print_plain_values_with_their_digits(kwargs, text):
    with pytest.raises(ValueError) as info:
        plan_move(FIG4_START, FIG4_GOAL, base=BASE, simulate=_no_simulation, **kwargs)
    assert str(info.value) == text


def test_the_range_bounds_are_inclusive_where_they_say_so():
    stub = lambda s: _Peak(s.payload_mass_kg * 0 + 200.0 * 0.015)  # noqa: E731  the default target, met at once
    for kwargs in (dict(payload_mass_kg=100.0), dict(tolerance=0.5), dict(tolerance=1e-4), dict(bandwidth_factor=10.0),
                   dict(max_iterations=1), dict(max_iterations=50), dict(torque_fraction=1.0, simulate=lambda s: _Peak(200.0))):
        kw = dict(simulate=stub) | kwargs
        assert plan_move(FIG4_START, FIG4_GOAL, base=BASE, **kw).iterations == 1


def test_a_base_with_a_payload_model_error_plans_an_empty_move():
    from diagrams.config.scenario import Scenario

    seen = []
    base = Scenario(log_period_s=1.0, controller_payload_error=0.2)
    plan = plan_move(FIG4_START, FIG4_GOAL, base=base, simulate=lambda s: seen.append(s) or _Peak(3.0))
    assert seen[0].controller_payload_error == 0.0 and seen[0].payload_mass_kg == 0.0 and plan.iterations == 1
    seen.clear()
    plan_move(FIG4_START, FIG4_GOAL, base=base, payload_mass_kg=10.0, simulate=lambda s: seen.append(s) or _Peak(3.0))
    assert seen[0].controller_payload_error == 0.2 and seen[0].controller_payload_mass_kg == pytest.approx(12.0, rel=1e-15)


def test_a_base_with_a_long_duration_is_only_a_probe():
    """τ_ff ∝ 1/T² exactly, so the base's own T (here 1e5 s, whose rule ω is below the range) does not matter."""
    from diagrams.config.scenario import Scenario

    seen = []
    plan = plan_move(FIG4_START, FIG4_GOAL, base=Scenario(log_period_s=1.0, duration_s=1e5), simulate=lambda s: seen.append(s) or _Peak(3.0))
    ref = plan_move(FIG4_START, FIG4_GOAL, base=BASE, simulate=lambda s: _Peak(3.0))
    assert plan.duration_s == pytest.approx(ref.duration_s, rel=1e-9) and seen[0].duration_s < 1e5


@pytest.mark.parametrize("name, words", [("pick_and_place", "the base scenario is a task of 3 segment(s)"), ("full_move_and_turn", "the base scenario has arm: full")])
def test_a_base_the_plan_cannot_use_is_named(name, words):
    from diagrams.simulation.validation import load_scenario

    with pytest.raises(ValueError) as info:
        plan_move(FIG4_START, FIG4_GOAL, base=load_scenario(name)[1], simulate=_no_simulation)
    assert str(info.value).startswith(words) and "'goal'" not in str(info.value) and "payload_inertia" not in str(info.value)
