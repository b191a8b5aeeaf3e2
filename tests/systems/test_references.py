"""Tests of :mod:`diagrams.systems.references`.

Joint-space references for the tip path: θ3 held fixed, or resolved rate (eq. 15).
"""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from diagrams.arm.kinematics import forward_kinematics, inverse_kinematics, tip_jacobian
from diagrams.planning.trajectory import quintic_tip_path
from diagrams.simulation.run import simulate
from diagrams.simulation.validation import load_scenario
from diagrams.systems.references import OrbitAngleReference, ResolvedRateReference
from diagrams.systems.trajectory_source import QuinticTrajectorySource


# --------------------------------------------------------------------------- #
# The orbit-angle reference on a path where the shoulder roll turns by more than π.
#
# Along start (0.74, −0.33, −0.12) → goal (−1.17, 1.3, 0.63) m with θ3 = 0.94 rad
# on the branch (elbow −1, shoulder −1), θ1 turns by 3.24 rad: more than π from
# where it started, and across the ±π wrap of atan2.  An unwrap anchor that is
# never refreshed (or missing) then shifts the reference by 2π mid-path.
#
# Expected values: the closed-form IK of each desired tip position (eq. 14
# written out), which the reference must equal modulo 2π; continuity (no step
# larger than the path's own per-sample change, < 0.02 rad in 10 ms); and the
# derivative of the reference angles, which must be the reference rates
# (central differences of 10 ms samples; this fast path has |q⃛| up to about
# 10 rad/s³, so the truncation h² |q⃛|/6 reaches 2e-4 rad/s: tolerance 1e-3).
# --------------------------------------------------------------------------- #
START = (0.74, -0.33, -0.12)
GOAL = (-1.17, 1.3, 0.63)
THETA3, ELBOW, SHOULDER = 0.94, -1, -1
T = 10.0
OVERRIDES = [
    f"start=[{', '.join(map(str, START))}]",
    f"goal=[{', '.join(map(str, GOAL))}]",
    f"redundancy.orbit_angle_rad={THETA3}",
    f"redundancy.elbow={ELBOW}",
    f"redundancy.shoulder={SHOULDER}",
]


def wrapped(a):
    return (np.asarray(a) + math.pi) % (2 * math.pi) - math.pi


def eq14(t):
    tau = np.clip(t / T, 0, 1)[:, None]
    return np.array(START) + (10 * tau**3 - 15 * tau**4 + 6 * tau**5) * (np.array(GOAL) - np.array(START))


@pytest.fixture(scope="module")
def reference_log():
    q_start = inverse_kinematics(START, THETA3, ELBOW, SHOULDER)
    builder = DiagramBuilder()
    src = builder.AddSystem(QuinticTrajectorySource(START, GOAL, T))
    ref = builder.AddSystem(OrbitAngleReference(q_start, THETA3, ELBOW, SHOULDER))
    builder.Connect(src.GetOutputPort("tip_state"), ref.GetInputPort("tip_state"))
    logger = LogVectorOutput(ref.GetOutputPort("desired_state"), builder, 0.01)
    diagram = builder.Build()
    sim = Simulator(diagram)
    sim.AdvanceTo(12.0)
    log = logger.FindLog(sim.get_context())
    return q_start, log.sample_times(), log.data().T


def test_the_path_turns_the_shoulder_roll_by_more_than_pi(reference_log):
    _, t, x = reference_log
    q_closed = np.unwrap(inverse_kinematics(eq14(t), THETA3, ELBOW, SHOULDER), axis=0)
    assert np.ptp(q_closed[:, 0]) > math.pi + 0.05


def test_the_reference_is_continuous_and_is_the_closed_form_mod_2pi(reference_log):
    q_start, t, x = reference_log
    qd = x[:, :4]
    np.testing.assert_allclose(qd[0], q_start, atol=1e-12)
    assert np.abs(np.diff(qd, axis=0)).max() < 0.02
    q_closed = inverse_kinematics(eq14(t), THETA3, ELBOW, SHOULDER)
    np.testing.assert_allclose(wrapped(qd - q_closed), 0.0, atol=1e-9)
    assert np.ptp(qd[:, 0]) > math.pi + 0.05  # it really turned, rather than wrapping back
    np.testing.assert_allclose(qd[:, 2], THETA3, atol=1e-15)


def test_the_reference_rates_are_the_derivative_of_the_reference(reference_log):
    _, t, x = reference_log
    dq = np.gradient(x[:, :4], t, axis=0, edge_order=2)
    keep = (np.abs(t - T) > 0.025) & (t > 0.0) & (t < t[-1])
    np.testing.assert_allclose(x[keep, 4:], dq[keep], atol=1e-3)
    # and they move the tip along eq. (14)'s velocity: J(θ_d) θ̇_d = ẋ_d (finite differences of FK)
    h = 1e-6
    for k in range(50, 1000, 97):
        q, qdot = x[k, :4], x[k, 4:]
        v = (forward_kinematics(q + h * qdot) - forward_kinematics(q - h * qdot)) / (2 * h)
        v_path = (eq14(np.array([t[k] + 1e-5]))[0] - eq14(np.array([t[k] - 1e-5]))[0]) / 2e-5
        np.testing.assert_allclose(v, v_path, atol=1e-6)


def test_the_arm_follows_the_reference_through_the_turn():
    """The whole closed loop on this path: the arm turns θ1 by > π with the reference and stops
    at the goal; the joints never lag the reference by anything like 2π."""
    _, s = load_scenario("fig4", OVERRIDES)
    r = simulate(s)
    assert np.abs(r.q - r.q_desired).max() < 1.0  # it lags by up to 0.52 rad on this fast path; a 2π slip is 6.3
    assert r.q[-1, 0] - r.q[0, 0] == pytest.approx(r.q_desired[-1, 0] - r.q_desired[0, 0], abs=1e-3)
    assert abs(r.q[-1, 0] - r.q[0, 0]) > math.pi
    assert np.linalg.norm(r.tip[-1] - np.array(GOAL)) < 1e-6
    np.testing.assert_allclose(wrapped(r.q[-1] - inverse_kinematics(GOAL, THETA3, ELBOW, SHOULDER)), 0.0, atol=1e-6)


def test_resolved_rate_reference_takes_any_size_and_rates():
    q0 = np.arange(7.0) / 10
    ref = ResolvedRateReference(q0, rates=lambda q, v: np.full(7, v[0]))
    ctx = ref.CreateDefaultContext()
    ref.GetInputPort("tip_state").FixValue(ctx, [0, 0, 0, 2.0, 0, 0])
    np.testing.assert_array_equal(ref.GetOutputPort("desired_state").Eval(ctx), np.concatenate([q0, np.full(7, 2.0)]))


def _scenario(*overrides):
    return load_scenario("fig4_obstacle", list(overrides))[1]


def test_leafsystem_reference_matches_trajectory_reference():
    s = _scenario("sim_time_s=3", "allow_truncated_run=true")  # the first 3 s: the Python path is slow
    a = simulate(s, reference="trajectory").summary()
    b = simulate(s, reference="leafsystem").summary()
    for key in ("max_tip_error_m", "min_clearance_m", "peak_torque_Nm"):
        if key in a:
            assert np.allclose(a[key], b[key], rtol=1e-6, atol=1e-9), key


PATH_START = np.array([-0.8, 1.0, 0.6])


PATH_GOAL = np.array([0.6, 1.2, -0.8])


def _port_sizes(system):
    ins = {system.get_input_port(i).get_name(): system.get_input_port(i).size() for i in range(system.num_input_ports())}
    outs = {system.get_output_port(i).get_name(): system.get_output_port(i).size() for i in range(system.num_output_ports())}
    return ins, outs


# --------------------------------------------------------------------------- #
# References
# --------------------------------------------------------------------------- #
def test_orbit_angle_reference_output():
    q0 = inverse_kinematics(PATH_START, 0.0, -1, 1)
    ref = OrbitAngleReference(q0, 0.0, -1, 1)
    ins, outs = _port_sizes(ref)
    assert ins == {"tip_state": 6} and outs == {"desired_state": 8}
    ctx = ref.CreateDefaultContext()
    assert ctx.num_discrete_state_groups() == 1 and ctx.num_continuous_states() == 0
    p, v, _ = quintic_tip_path(3.0, PATH_START, PATH_GOAL, 10.0)
    ref.get_input_port().FixValue(ctx, np.concatenate([p, v]))
    out = ref.get_output_port().Eval(ctx)
    q = inverse_kinematics(p, 0.0, -1, 1)
    np.testing.assert_allclose(out[:4], q, atol=1e-12)
    assert out[2] == 0.0 and out[6] == 0.0
    np.testing.assert_allclose(tip_jacobian(out[:4]) @ out[4:], v, atol=1e-12)  # θ̇_d moves the tip at ẋ_d


def test_orbit_angle_reference_is_continuous_across_the_atan2_wrap():
    """A path past the −x axis: θ1 = atan2(y, x) passes ±π; the reference must not jump by 2π."""
    start, goal = np.array([-1.2, 0.4, 0.3]), np.array([-1.2, -0.4, 0.3])
    b = DiagramBuilder()
    src = b.AddSystem(QuinticTrajectorySource(start, goal, 4.0))
    ref = b.AddSystem(OrbitAngleReference(inverse_kinematics(start, 0.0, -1, 1), 0.0, -1, 1, unwrap_period_s=0.1))
    b.Connect(src.GetOutputPort("tip_state"), ref.get_input_port())
    log = LogVectorOutput(ref.get_output_port(), b, 0.01)
    d = b.Build()
    sim = Simulator(d)
    sim.AdvanceTo(5.0)
    data = log.FindLog(sim.get_context()).data()
    q = data[:4].T
    assert np.abs(np.diff(q, axis=0)).max() < 0.05  # continuous
    assert q[0, 0] < np.pi < q[-1, 0]  # and θ1 really did pass π (wrapped atan2 would jump to −π)
    np.testing.assert_allclose(forward_kinematics(q[-1]), goal, atol=1e-12)


def test_resolved_rate_reference_derivative_is_eq15():
    q0 = inverse_kinematics(PATH_START, 0.0, -1, 1)
    ref = ResolvedRateReference(q0)
    ins, outs = _port_sizes(ref)
    assert ins == {"tip_state": 6} and outs == {"desired_state": 8}
    ctx = ref.CreateDefaultContext()
    assert ctx.num_continuous_states() == 4
    np.testing.assert_array_equal(ctx.get_continuous_state_vector().CopyToVector(), q0)
    v = np.array([0.05, -0.02, 0.1])
    ref.get_input_port().FixValue(ctx, np.concatenate([PATH_START, v]))
    J = tip_jacobian(q0)
    expected = J.T @ np.linalg.solve(J @ J.T, v)
    np.testing.assert_allclose(ref.EvalTimeDerivatives(ctx).CopyToVector(), expected, atol=1e-12)
    np.testing.assert_allclose(ref.get_output_port().Eval(ctx), np.concatenate([q0, expected]), atol=1e-12)


# --------------------------------------------------------------------------- #
# Conventions the docstrings state: the branch and θ3 passed through, the unwrap anchor,
# the refusals, and the planned-orbit reference reading s off the tip
# --------------------------------------------------------------------------- #
@pytest.mark.parametrize("elbow, shoulder", [(1, -1), (-1, -1), (1, 1)])
def test_orbit_angle_reference_is_the_ik_of_its_branch_and_theta3_unwrapped_to_the_anchor(elbow, shoulder):
    """θ_d = IK(x_d, θ3, elbow, shoulder) shifted by the 2π multiples nearest the anchor (q_start):
    an anchor 2π above in θ1 and 2π below in θ4 gives exactly those shifts; θ̇3 = 0 and
    J θ̇_d = ẋ_d (1e-12)."""
    theta3 = 0.35
    p, v, _ = quintic_tip_path(4.0, PATH_START, PATH_GOAL, 10.0)
    q = inverse_kinematics(p, theta3, elbow, shoulder)
    anchor = q + np.array([2 * math.pi, 0.0, 0.0, -2 * math.pi])
    ref = OrbitAngleReference(anchor, theta3, elbow, shoulder)
    ctx = ref.CreateDefaultContext()
    ref.get_input_port().FixValue(ctx, np.concatenate([p, v]))
    out = ref.get_output_port().Eval(ctx)
    np.testing.assert_allclose(out[:4], anchor, rtol=0, atol=1e-12)
    assert out[2] == theta3 and out[6] == 0.0
    np.testing.assert_allclose(tip_jacobian(out[:4]) @ out[4:], v, rtol=0, atol=1e-12)
    np.testing.assert_allclose(forward_kinematics(out[:4]), p, rtol=0, atol=1e-12)


def test_the_anchor_is_refreshed_every_unwrap_period_from_t_0():
    """The anchor (discrete state) starts at q_start and, at t = 0, k·period, becomes θ_d."""
    p, v, _ = quintic_tip_path(4.0, PATH_START, PATH_GOAL, 10.0)
    q = inverse_kinematics(p, 0.0, -1, 1)
    ref = OrbitAngleReference(q + 0.01, 0.0, -1, 1, unwrap_period_s=0.25)
    sim = Simulator(ref)
    ctx = sim.get_mutable_context()
    ref.get_input_port().FixValue(ctx, np.concatenate([p, v]))
    np.testing.assert_array_equal(ctx.get_discrete_state_vector().value(), q + 0.01)
    sim.AdvanceTo(0.1)
    np.testing.assert_allclose(ctx.get_discrete_state_vector().value(), q, rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: OrbitAngleReference(np.zeros(4), unwrap_period_s=0.0), "unwrap_period_s must be finite and > 0"),
        (lambda: OrbitAngleReference(np.zeros(4), unwrap_period_s=math.inf), "unwrap_period_s must be finite and > 0"),
        (lambda: OrbitAngleReference(np.zeros(4), elbow=0), "elbow and shoulder must be"),
        (lambda: OrbitAngleReference(np.zeros(4), shoulder=2), "elbow and shoulder must be"),
        (lambda: OrbitAngleReference([0.0, math.nan, 0.0, 0.0]), "q_start must be a vector of finite angles"),
        (lambda: OrbitAngleReference(np.zeros((2, 2))), "q_start must be a vector of finite angles"),
        (lambda: ResolvedRateReference([]), "q_start must be a vector of finite angles"),
        (lambda: ResolvedRateReference([0.0, math.inf]), "q_start must be a vector of finite angles"),
    ],
)
def test_references_refuse_bad_arguments(make, match):
    with pytest.raises(ValueError, match=match):
        make()


class _LinearPlan:
    """A hand-made orbit plan θ3(s) = 0.1 + 0.2 s, θ3'(s) = 0.2, for any s: it does not clip, so
    only the reference's own clipping keeps s in [0, 1]."""

    def theta3(self, s):
        return 0.1 + 0.2 * np.atleast_1d(np.asarray(s, dtype=float))

    def dtheta3_ds(self, s):
        return np.full(np.atleast_1d(s).shape, 0.2)


@pytest.mark.parametrize("s_true, s_used", [(0.3, 0.3), (0.75, 0.75), (-0.05, 0.0), (1.05, 1.0)])
def test_planned_orbit_reference_reads_s_off_the_tip(s_true, s_used):
    """s = (x_d − x_i)·Δ/|Δ|² clipped to [0, 1], ṡ = ẋ_d·Δ/|Δ|²: θ3 = θ3(s) of the plan, θ̇3 = θ3'(s) ṡ (ṡ not clipped),
    FK(θ_d) = x_d and J θ̇_d = ẋ_d (1e-12), against a hand-made linear plan."""
    from diagrams.systems.references import PlannedOrbitReference

    delta = PATH_GOAL - PATH_START
    p = PATH_START + s_true * delta + np.array([0.0, 0.0, 0.0])
    s_dot = 0.07
    v = s_dot * delta + np.array([0.01, -0.02, 0.0])  # a velocity off the path too: ṡ is its projection
    s_dot_hand = float(v @ delta / (delta @ delta))
    q0 = inverse_kinematics(p, 0.1 + 0.2 * s_used, -1, 1) + np.array([2 * math.pi, 0.0, 0.0, -2 * math.pi])  # anchor a turn away
    ref = PlannedOrbitReference(q0, _LinearPlan(), PATH_START, PATH_GOAL, -1, 1)
    ctx = ref.CreateDefaultContext()
    ref.get_input_port().FixValue(ctx, np.concatenate([p, v]))
    out = ref.get_output_port().Eval(ctx)
    assert out[2] == pytest.approx(0.1 + 0.2 * s_used, abs=1e-12)
    assert out[6] == pytest.approx(0.2 * s_dot_hand, abs=1e-12)
    np.testing.assert_allclose(forward_kinematics(out[:4]), p, rtol=0, atol=1e-12)
    np.testing.assert_allclose(tip_jacobian(out[:4]) @ out[4:], v, rtol=0, atol=1e-12)
    np.testing.assert_allclose(out[:4], q0, rtol=0, atol=1e-12)  # unwrapped to the anchor q0: θ1 + 2π, θ4 − 2π
