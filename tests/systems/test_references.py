"""The orbit-angle reference on a path where the shoulder roll turns by more than π.

Along start (0.74, −0.33, −0.12) → goal (−1.17, 1.3, 0.63) m with θ3 = 0.94 rad
on the branch (elbow −1, shoulder −1), θ1 turns by 3.24 rad: more than π from
where it started, and across the ±π wrap of atan2.  An unwrap anchor that is
never refreshed (or missing) then shifts the reference by 2π mid-path.

Expected values: the closed-form IK of each desired tip position (eq. 14
written out), which the reference must equal modulo 2π; continuity (no step
larger than the path's own per-sample change, < 0.02 rad in 10 ms); and the
derivative of the reference angles, which must be the reference rates
(central differences of 10 ms samples; this fast path has |q⃛| up to about
10 rad/s³, so the truncation h² |q⃛|/6 reaches 2e-4 rad/s: tolerance 1e-3).
"""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from diagrams.arm.kinematics import forward_kinematics, inverse_kinematics
from diagrams.simulation.validation import load_scenario
from diagrams.simulation.run import simulate
from diagrams.systems.references import OrbitAngleReference
from diagrams.systems.trajectory_source import QuinticTrajectorySource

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
