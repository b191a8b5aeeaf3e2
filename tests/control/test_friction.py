"""Joint friction (``friction`` scenario field, diagrams.control.friction): the torque law, the
system, and what it does to simulated runs, checked against hand derivations.

* Coulomb: a joint with friction F_c that is dragged to its set-point stalls
  where the controller's torque has fallen to F_c; with the other joints free,
  the steady error is e = G⁻¹ (F_c s e_j), G = ω² M(θ) the held joint-space
  position gain of eq. (11) (S Kp Sᵀ with Kp = ω² diag(modal inertias)), s the
  sign of the joint's last motion.  The reference's final deceleration must be
  slow against the loop (ω T = 80 here) for the stall to be quasi-static.
* Viscous: the power balance d/dt(½ θ̇ᵀMθ̇) = θ̇ᵀτ − θ̇ᵀF(θ̇) (no gravity; the
  Coriolis terms do no work), integrated over a run that starts and ends at
  rest: the controller's net work equals the energy friction took.
"""

import dataclasses

import numpy as np
import pytest

from diagrams.arm.dynamics import mass_matrix
from diagrams.control.friction import JointFriction, friction_torque, per_joint
from diagrams.config.scenario import FrictionConfig
from diagrams.simulation.validation import load_scenario, scenario_from_yaml
from diagrams.simulation.run import simulate


def test_friction_torque_is_the_documented_law():
    v = np.array([0.3, -2e-4, 0.0, 1e-3])
    b = np.array([1.0, 2.0, 0.5, 0.0])
    fc = np.array([0.5, 1.0, 2.0, 3.0])
    vs = 1e-4
    expected = [1.0 * 0.3 + 0.5 * np.tanh(3000.0), 2.0 * -2e-4 + 1.0 * np.tanh(-2.0), 0.0, 3.0 * np.tanh(10.0)]
    np.testing.assert_allclose(friction_torque(v, b, fc, vs), expected, rtol=1e-14)
    # the smoothed sign is within 0.1 % of sign(v) beyond 4 v_s (module docstring)
    assert abs(np.tanh(4.0) - 1.0) < 1e-3


def test_joint_friction_system_outputs_minus_the_law():
    b, fc, vs = [1.0, 0.0, 2.0, 0.5], [0.2, 1.0, 0.0, 3.0], 1e-3
    sys = JointFriction(b, fc, vs)
    ctx = sys.CreateDefaultContext()
    x = np.array([0.1, 0.2, 0.3, 0.4, 0.5, -1e-3, 2.0, -0.01])
    sys.get_input_port(0).FixValue(ctx, x)
    np.testing.assert_allclose(sys.get_output_port(0).Eval(ctx), -friction_torque(x[4:], b, fc, vs), rtol=1e-15)


def test_one_number_means_every_joint():
    np.testing.assert_array_equal(per_joint(1.5, 4, "x"), [1.5] * 4)
    np.testing.assert_array_equal(per_joint([0.5], 4, "x"), [0.5] * 4)
    s = scenario_from_yaml("friction: {coulomb_Nm: 1.5, viscous_Nm_s_rad: [1, 2, 3, 4]}")
    assert s.friction.coulomb_Nm == [1.5]
    assert s.friction.viscous_Nm_s_rad == [1.0, 2.0, 3.0, 4.0]


def _coulomb_run(joint: int, level_Nm: float):
    fc = [0.0] * 4
    fc[joint] = level_Nm
    return scenario_from_yaml(
        f"""
start: [-0.8, 1.0, 0.6]
goal: [-0.5, 1.1, 0.3]
duration_s: 8
sim_time_s: 10
omega_rad_s: 10.0
friction: {{coulomb_Nm: {fc}, smoothing_velocity_rad_s: 1.0e-5}}
simulator: {{integration_scheme: implicit_euler, max_step_size: 0.05, accuracy: 1.0e-6, use_error_control: true}}
"""
    )


@pytest.mark.parametrize("joint, level_Nm", [(1, 20.0), (3, 8.0)])
def test_coulomb_steady_error_is_friction_over_the_position_gain(joint, level_Nm):
    s = _coulomb_run(joint, level_Nm)
    r = simulate(s)
    T = s.duration_s
    moving = (r.t > T - 2.0) & (r.t < T - 0.5)
    sign = np.sign(r.v[moving, joint])
    assert np.all(sign == sign[0]) and np.all(np.abs(r.v[moving, joint]) > 100 * s.friction.smoothing_velocity_rad_s)
    G = s.omega_rad_s**2 * mass_matrix(r.final_q, 0.0)  # eq. (11): S Kp Sᵀ = ω² M, the held gains at rest
    predicted = np.linalg.solve(G, level_Nm * sign[0] * np.eye(4)[joint])
    error = r.q_desired[-1] - r.final_q
    # 5 %: the stall is quasi-static to about 2 %, and the smoothed sign creeps ~1 % in the 2 s after T
    np.testing.assert_allclose(error, predicted, rtol=0, atol=0.05 * np.abs(predicted).max())
    assert abs(error[joint] - predicted[joint]) <= 0.05 * abs(predicted[joint])
    # without friction the same run ends on the set-point
    free = simulate(dataclasses.replace(s, friction=None))
    assert np.abs(free.q_desired[-1] - free.final_q).max() < 1e-3 * np.abs(predicted).max()


def test_viscous_friction_takes_the_controllers_net_work():
    _, s = load_scenario("fig4")
    b = np.array([4.0, 6.0, 2.0, 2.0])
    s = dataclasses.replace(s, friction=FrictionConfig(viscous_Nm_s_rad=b.tolist()))
    r = simulate(s)
    v, tau = r.v, r.tau_applied
    work = np.trapezoid(np.einsum("ki,ki->k", v, tau), r.t)
    dissipated = np.trapezoid(np.einsum("ki,ki->k", v, b * v), r.t)
    kinetic_end = 0.5 * r.final_v @ mass_matrix(r.final_q, 0.0) @ r.final_v
    assert dissipated > 0.01  # J: the friction did something
    # the run starts at rest; trapezoid rule on 10 ms samples: 0.5 %
    assert abs(work - dissipated - kinetic_end) <= 5e-3 * dissipated
    # and the frictionless run's net work is ~0 (the same balance with b = 0)
    free = simulate(dataclasses.replace(s, friction=None))
    free_work = np.trapezoid(np.einsum("ki,ki->k", free.v, free.tau_applied), free.t)
    assert abs(free_work) <= 5e-3 * dissipated


def test_zero_friction_changes_nothing_bit_for_bit():
    """The friction system itself adds nothing: b = F_c = 0 gives the frictionless Fig. 4 summary exactly."""
    _, s = load_scenario("fig4")
    base = simulate(s).summary()
    zero = simulate(dataclasses.replace(s, friction=FrictionConfig(viscous_Nm_s_rad=[0.0], coulomb_Nm=[0.0]))).summary()
    for key in ("max_abs_torque_Nm", "max_tip_error_m", "final_joint_angles_rad", "final_tip_error_m", "integrator_steps"):
        assert zero[key] == base[key], key


@pytest.mark.parametrize("bad", [-0.1, [0.5, -1.0, 0.0, 0.0], [1.0, 2.0], [np.nan], [np.inf, 0, 0, 0]])
def test_per_joint_refuses_negative_non_finite_or_miscounted_values(bad):
    with pytest.raises(ValueError, match="friction.coulomb_Nm") as info:
        per_joint(bad, 4, "friction.coulomb_Nm")
    assert "\n" not in str(info.value)
    np.testing.assert_array_equal(per_joint([0.0, 0.0, 0.0, 0.0], 4, "x"), np.zeros(4))  # zero is allowed


@pytest.mark.parametrize("vs", [0.0, -1e-4, float("inf"), float("nan")])
def test_the_smoothing_velocity_must_be_finite_and_positive(vs):
    with pytest.raises(ValueError, match="smoothing velocity"):
        friction_torque(np.zeros(4), np.zeros(4), np.ones(4), vs)
    with pytest.raises(ValueError, match="smoothing velocity"):
        JointFriction([0.0] * 4, [1.0] * 4, vs)
