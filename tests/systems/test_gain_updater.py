"""The LeafSystems on their own: ports, state, and outputs against closed-form numbers.

Tolerances: outputs that are the same arithmetic as the closed form are held to
1e-12 (relative where the values are large); derivatives that go through
Drake's articulated-body algorithm against M⁻¹(τ − Cv) computed separately are
held to 1e-9 relative (two different O(n) / O(n³) evaluation orders).
"""

import math

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from diagrams.arm.dynamics import mass_matrix
from diagrams.planning.joint_paths import (
    SingularConfigurationError,
    orbit_angle_rates,
    orbit_angle_reference_point,
    pseudo_inverse,
    pseudo_inverse_rates,
    unwrap_to,
)
from diagrams.arm.kinematics import forward_kinematics, inverse_kinematics, tip_jacobian
from diagrams.control.modal import (
    GAINS_SIZE,
    ModalPoles,
    equal_pole_gains,
    gains_from_vector,
    gains_to_vector,
    joint_gains,
    modal_decomposition,
    modal_gains,
    modal_torque,
)
from diagrams.arm.model import make_plant
from diagrams.systems.gain_updater import GainUpdater
from diagrams.systems.modal_controller import ModalController, ModalController_
from diagrams.systems.references import OrbitAngleReference, ResolvedRateReference
from diagrams.systems.trajectory_source import QuinticTrajectorySource
from diagrams.planning.trajectory import quintic_tip_path

START = np.array([-0.8, 1.0, 0.6])
GOAL = np.array([0.6, 1.2, -0.8])


def _assert_matrix_close(actual, desired, rel):
    """Equal to ``rel`` times the largest entry: zero entries carry rounding of the big ones."""
    np.testing.assert_allclose(actual, desired, rtol=0, atol=rel * np.abs(desired).max())


def _port_sizes(system):
    ins = {system.get_input_port(i).get_name(): system.get_input_port(i).size() for i in range(system.num_input_ports())}
    outs = {system.get_output_port(i).get_name(): system.get_output_port(i).size() for i in range(system.num_output_ports())}
    return ins, outs


# --------------------------------------------------------------------------- #
# Pure functions under the systems
# --------------------------------------------------------------------------- #
def test_modal_decomposition_diagonalises(rng):
    for q in rng.uniform(-np.pi, np.pi, (20, 4)):
        M = mass_matrix(q, 30.0)
        lam, S = modal_decomposition(M)
        np.testing.assert_allclose(S.T @ S, np.eye(4), atol=1e-12)
        np.testing.assert_allclose(S.T @ M @ S, np.diag(lam), atol=1e-10 * lam.max())
        assert np.all(np.diff(lam) >= 0)


def test_equal_poles_fast_path_equals_the_eigendecomposition(rng):
    """eq. (11): S (λω²) Sᵀ = ω² M, so both routes give the same gains."""
    poles = ModalPoles.equal(2.4, 0.8)
    for q in rng.uniform(-np.pi, np.pi, (20, 4)):
        M = mass_matrix(q)
        Kp_eig, Kr_eig = modal_gains(M, poles)  # forced through eigh
        Kp, Kr = equal_pole_gains(M, 2.4, 0.8)
        np.testing.assert_allclose(Kp, Kp_eig, rtol=0, atol=1e-10 * np.abs(Kp).max())
        np.testing.assert_allclose(Kr, Kr_eig, rtol=0, atol=1e-10 * np.abs(Kr).max())
        np.testing.assert_array_equal(joint_gains(M, poles)[0], Kp)  # dispatcher takes the fast path


def test_modal_gains_give_each_mode_its_pole():
    """In modal coordinates the gains are diagonal, λᵢωᵢ² and 2λᵢζᵢωᵢ (eq. 7)."""
    M = mass_matrix([0.3, 1.1, -0.4, 0.9], 20.0)
    poles = ModalPoles((1.0, 2.0, 3.0, 4.0), (0.5, 0.7, 0.9, 1.1))
    Kp, Kr = modal_gains(M, poles)
    lam, S = modal_decomposition(M)
    w, z = np.array(poles.omega_rad_s), np.array(poles.zeta)
    np.testing.assert_allclose(S.T @ Kp @ S, np.diag(lam * w**2), atol=1e-9)
    np.testing.assert_allclose(S.T @ Kr @ S, np.diag(2 * lam * z * w), atol=1e-9)


def test_gain_vector_layout_round_trips():
    Kp = np.arange(16.0).reshape(4, 4)
    Kr = -np.arange(16.0).reshape(4, 4)
    g = gains_to_vector(Kp, Kr)
    assert g.shape == (GAINS_SIZE,)
    np.testing.assert_array_equal(g.reshape(4, 8), np.hstack([Kp, Kr]))
    a, b = gains_from_vector(g)
    np.testing.assert_array_equal(a, Kp)
    np.testing.assert_array_equal(b, Kr)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(omega_rad_s=(1.0, -1.0), zeta=(1.0, 1.0)), r"omega_rad_s\[1\] must be finite and > 0"),
        (dict(omega_rad_s=(1.0,), zeta=(0.0,)), r"zeta\[0\] must be finite and > 0"),
        (dict(omega_rad_s=(1.0, 2.0), zeta=(1.0,)), "one zeta per omega"),
    ],
)
def test_bad_poles(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ModalPoles(**kwargs)


def test_bad_mass_matrices():
    with pytest.raises(ValueError, match="square"):
        equal_pole_gains(np.ones((3, 4)), 1.0)
    with pytest.raises(ValueError, match="positive definite"):
        modal_gains(-np.eye(4), ModalPoles.equal(1.0))
    with pytest.raises(ValueError, match="need 4 modal poles"):
        modal_gains(np.eye(4), ModalPoles.equal(1.0, n=3))


def test_rates_against_numpy(rng):
    for q in rng.uniform(-np.pi, np.pi, (50, 4)):
        J = tip_jacobian(q)
        if np.linalg.svd(J, compute_uv=False)[-1] < 0.05 or np.linalg.svd(J[:, [0, 1, 3]], compute_uv=False)[-1] < 0.05:
            continue  # well-conditioned draws only: the reference below is itself a numerical solve
        v = rng.normal(size=3)
        np.testing.assert_allclose(pseudo_inverse_rates(q, v), np.linalg.pinv(J) @ v, atol=1e-10)
        np.testing.assert_allclose(pseudo_inverse(J) @ v, np.linalg.pinv(J) @ v, atol=1e-10)
        w = np.linalg.solve(J[:, [0, 1, 3]], v)
        np.testing.assert_allclose(orbit_angle_rates(q, v), [w[0], w[1], 0, w[2]], atol=1e-10)
        # batch path agrees with the scalar path
        np.testing.assert_allclose(orbit_angle_rates(q[None], v[None])[0], orbit_angle_rates(q, v), atol=1e-10)


def test_rates_raise_at_singularities():
    q_extended = np.array([0.3, 0.7, 0.2, 0.0])
    with pytest.raises(SingularConfigurationError, match="singular"):
        pseudo_inverse_rates(q_extended, [0.1, 0, 0])
    with pytest.raises(SingularConfigurationError, match="singular"):
        orbit_angle_rates(q_extended, [0.1, 0, 0])


def test_reference_point_equals_the_composed_functions(rng):
    for _ in range(50):
        q0 = rng.uniform(-np.pi, np.pi, 4)
        q0[2] = 0.0
        p = forward_kinematics(q0)
        v = rng.normal(size=3)
        near = q0 + rng.uniform(-1, 1, 4) + 2 * np.pi * rng.integers(-2, 3, 4)
        for elbow, shoulder in ((1, 1), (-1, 1), (1, -1), (-1, -1)):
            q = unwrap_to(inverse_kinematics(p, 0.0, elbow, shoulder), near)
            try:
                expected = np.concatenate([q, orbit_angle_rates(q, v)])
            except SingularConfigurationError:
                continue
            got = orbit_angle_reference_point(p, v, 0.0, elbow, shoulder, near)
            np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-9)


# --------------------------------------------------------------------------- #
# QuinticTrajectorySource
# --------------------------------------------------------------------------- #
def test_quintic_source_structure_and_outputs():
    src = QuinticTrajectorySource(START, GOAL, 10.0)
    ins, outs = _port_sizes(src)
    assert ins == {} and outs == {"position": 3, "velocity": 3, "acceleration": 3, "tip_state": 6}
    ctx = src.CreateDefaultContext()
    assert ctx.num_continuous_states() == 0 and ctx.num_discrete_state_groups() == 0
    for t in (0.0, 1.3, 5.0, 9.99, 10.0, 15.0):
        ctx.SetTime(t)
        p, v, a = quintic_tip_path(t, START, GOAL, 10.0)
        np.testing.assert_allclose(src.GetOutputPort("position").Eval(ctx), p, atol=1e-15)
        np.testing.assert_allclose(src.GetOutputPort("velocity").Eval(ctx), v, atol=1e-15)
        np.testing.assert_allclose(src.GetOutputPort("acceleration").Eval(ctx), a, atol=1e-15)
        np.testing.assert_allclose(src.GetOutputPort("tip_state").Eval(ctx), np.concatenate([p, v]), atol=1e-15)
    ctx.SetTime(12.0)
    np.testing.assert_array_equal(src.GetOutputPort("position").Eval(ctx), GOAL)  # holds the goal after T
    np.testing.assert_array_equal(src.GetOutputPort("velocity").Eval(ctx), np.zeros(3))


def test_quintic_path_is_eq14():
    T = 7.0
    for t in np.linspace(0, T, 15):
        tau = t / T
        p, v, a = quintic_tip_path(t, START, GOAL, T)
        np.testing.assert_allclose(p, START + (10 * tau**3 - 15 * tau**4 + 6 * tau**5) * (GOAL - START), atol=1e-15)
        np.testing.assert_allclose(v, (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / T * (GOAL - START), atol=1e-15)
        np.testing.assert_allclose(a, (60 * tau - 180 * tau**2 + 120 * tau**3) / T**2 * (GOAL - START), atol=1e-15)
    with pytest.raises(ValueError, match=r"duration T must be finite and > 0 s"):
        quintic_tip_path(0.0, START, GOAL, 0.0)


# --------------------------------------------------------------------------- #
# References
# --------------------------------------------------------------------------- #
def test_orbit_angle_reference_output():
    q0 = inverse_kinematics(START, 0.0, -1, 1)
    ref = OrbitAngleReference(q0, 0.0, -1, 1)
    ins, outs = _port_sizes(ref)
    assert ins == {"tip_state": 6} and outs == {"desired_state": 8}
    ctx = ref.CreateDefaultContext()
    assert ctx.num_discrete_state_groups() == 1 and ctx.num_continuous_states() == 0
    p, v, _ = quintic_tip_path(3.0, START, GOAL, 10.0)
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
    q0 = inverse_kinematics(START, 0.0, -1, 1)
    ref = ResolvedRateReference(q0)
    ins, outs = _port_sizes(ref)
    assert ins == {"tip_state": 6} and outs == {"desired_state": 8}
    ctx = ref.CreateDefaultContext()
    assert ctx.num_continuous_states() == 4
    np.testing.assert_array_equal(ctx.get_continuous_state_vector().CopyToVector(), q0)
    v = np.array([0.05, -0.02, 0.1])
    ref.get_input_port().FixValue(ctx, np.concatenate([START, v]))
    J = tip_jacobian(q0)
    expected = J.T @ np.linalg.solve(J @ J.T, v)
    np.testing.assert_allclose(ref.EvalTimeDerivatives(ctx).CopyToVector(), expected, atol=1e-12)
    np.testing.assert_allclose(ref.get_output_port().Eval(ctx), np.concatenate([q0, expected]), atol=1e-12)


# --------------------------------------------------------------------------- #
# ModalController
# --------------------------------------------------------------------------- #
def _fixed_controller(g, x, xd):
    ctl = ModalController()
    ctx = ctl.CreateDefaultContext()
    ctl.GetInputPort("measured_state").FixValue(ctx, x)
    ctl.GetInputPort("desired_state").FixValue(ctx, xd)
    ctl.GetInputPort("gains").FixValue(ctx, g)
    return ctl, ctx


def test_modal_controller_structure():
    ctl = ModalController()
    ins, outs = _port_sizes(ctl)
    assert ins == {"measured_state": 8, "desired_state": 8, "gains": 32} and outs == {"torque": 4}
    ctx = ctl.CreateDefaultContext()
    assert ctx.num_total_states() == 0
    assert ctl.HasAnyDirectFeedthrough()


def test_modal_controller_is_eq9_by_hand(rng):
    """Per-mode poles: τ = −S Kp Sᵀ e − S Kr Sᵀ ė with S, λ from an independent eig."""
    q = np.array([0.4, 1.2, -0.3, 0.8])
    M = mass_matrix(q, 10.0)
    poles = ModalPoles((1.0, 2.0, 2.5, 3.0), (0.6, 0.8, 1.0, 1.2))
    lam, S = np.linalg.eig(M)  # unsorted, not eigh: an independent route
    order = np.argsort(lam)
    lam, S = lam[order].real, S[:, order].real
    S /= np.linalg.norm(S, axis=0)
    w, z = np.array(poles.omega_rad_s), np.array(poles.zeta)
    Kp = S @ np.diag(lam * w**2) @ S.T
    Kr = S @ np.diag(2 * lam * z * w) @ S.T
    x = np.concatenate([q, rng.normal(size=4)])
    xd = np.concatenate([q + rng.normal(scale=0.1, size=4), rng.normal(size=4)])
    ctl, ctx = _fixed_controller(gains_to_vector(*modal_gains(M, poles)), x, xd)
    e, edot = x[:4] - xd[:4], x[4:] - xd[4:]
    tau = ctl.get_output_port().Eval(ctx)
    np.testing.assert_allclose(tau, -Kp @ e - Kr @ edot, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(tau, modal_torque(Kp, Kr, e, edot), rtol=1e-10, atol=1e-12)


def test_modal_controller_is_eq11_with_equal_poles(rng):
    """Equal poles: τ = −M (ω² e + 2ζω ė)."""
    q = np.array([-0.2, 2.1, 0.5, -1.4])
    M = mass_matrix(q)
    w, z = 2.4, 1.0
    x = np.concatenate([q, rng.normal(size=4)])
    xd = np.concatenate([q + rng.normal(scale=0.1, size=4), rng.normal(size=4)])
    ctl, ctx = _fixed_controller(gains_to_vector(*joint_gains(M, ModalPoles.equal(w, z))), x, xd)
    e, edot = x[:4] - xd[:4], x[4:] - xd[4:]
    np.testing.assert_allclose(ctl.get_output_port().Eval(ctx), -M @ (w * w * e + 2 * z * w * edot), rtol=1e-12, atol=1e-12)


def test_modal_controller_supports_autodiff():
    ctl = ModalController()
    ad = ctl.ToAutoDiffXd()
    assert isinstance(ad, ModalController_[AutoDiffXd])
    ctx = ad.CreateDefaultContext()
    K = np.diag([1.0, 2.0, 3.0, 4.0])
    ad.GetInputPort("gains").FixValue(ctx, gains_to_vector(K, 0.5 * K).astype(object) * AutoDiffXd(1.0))
    x = np.array([AutoDiffXd(0.1 * i, np.eye(8)[i]) for i in range(8)])
    ad.GetInputPort("measured_state").FixValue(ctx, x)
    ad.GetInputPort("desired_state").FixValue(ctx, np.array([AutoDiffXd(0.0)] * 8))
    tau = ad.get_output_port().Eval(ctx)
    jac = np.array([t.derivatives() for t in tau])
    np.testing.assert_allclose(jac, -np.hstack([K, 0.5 * K]), atol=1e-15)  # ∂τ/∂x = −[Kp Kr]


# --------------------------------------------------------------------------- #
# GainUpdater
# --------------------------------------------------------------------------- #
def test_gain_updater_structure_and_initial_gains():
    plant = make_plant()
    upd = GainUpdater(plant, ModalPoles.equal(2.4, 1.0))
    ins, outs = _port_sizes(upd)
    # update_book: [count, last update time, the two pitch angles at it]
    assert ins == {"measured_state": 8} and outs == {"gains": 32, "update_book": 4}
    ctx = upd.CreateDefaultContext()
    assert ctx.num_discrete_state_groups() == 2 and ctx.num_abstract_states() == 1
    assert ctx.num_numeric_parameter_groups() == 2  # [payload, pole scale], [ω…, ζ…]
    q = np.array([0.1, 1.0, 0.2, -0.9])
    upd.get_input_port().FixValue(ctx, np.concatenate([q, np.zeros(4)]))
    _assert_matrix_close(upd.compute_gains(ctx, q), gains_to_vector(*equal_pole_gains(mass_matrix(q), 2.4)), 1e-12)
    upd.set_model_payload_mass(ctx, 50.0)
    _assert_matrix_close(upd.compute_gains(ctx, q), gains_to_vector(*equal_pole_gains(mass_matrix(q, 50.0), 2.4)), 1e-12)


def test_gain_updater_contexts_with_different_models_share_one_scratch_plant_correctly():
    """Two contexts of one GainUpdater, with different payloads and pole scales, alternate.

    The updater writes the payload into its scratch plant context only when it
    changed since the last call; each context must still get its own model's
    gains, eq. (11) from the closed-form M(q, m) (diagrams.arm.dynamics), and the
    updates the event handler makes must hold them too."""
    plant = make_plant()
    upd = GainUpdater(plant, ModalPoles.equal(2.4, 0.8))
    q = np.array([0.3, 0.9, -0.4, -1.1])
    a, b = upd.CreateDefaultContext(), upd.CreateDefaultContext()
    for ctx in (a, b):
        upd.get_input_port().FixValue(ctx, np.concatenate([q, np.zeros(4)]))
    upd.set_model_payload_mass(b, 40.0)
    upd.set_pole_scale(b, 0.5)

    def expected(m, k):
        return gains_to_vector(*equal_pole_gains(mass_matrix(q, m), 2.4 * k, 0.8))

    for ctx, m, k in [(a, 0.0, 1.0), (b, 40.0, 0.5), (a, 0.0, 1.0), (b, 40.0, 0.5), (b, 40.0, 0.5)]:
        _assert_matrix_close(upd.compute_gains(ctx, q), expected(m, k), 1e-12)
        upd.update_now(ctx)
        _assert_matrix_close(upd.get_output_port(0).Eval(ctx), expected(m, k), 1e-12)
    upd.set_model_payload_mass(a, 10.0)  # a change in the context is seen at the next update
    upd.update_now(a)
    _assert_matrix_close(upd.get_output_port(0).Eval(a), expected(10.0, 1.0), 1e-12)
    assert upd.update_count(a) == 3 and upd.update_count(b) == 3


PER_MODE = ModalPoles((1.0, 2.0, 3.0, 4.0), (0.7, 0.8, 0.9, 1.0))


def test_gain_updater_contexts_with_different_poles_get_their_own_gains():
    """The poles are a parameter of the context: three contexts of one updater hold the built
    equal poles, per-mode poles and other equal poles, and alternate.  Each gets the gains of its
    own poles, from the closed-form M(q) (diagrams.arm.dynamics) and diagrams.control.modal: eq. (11)
    for equal poles, eq. (9) for per-mode ones, also with a pole scale; 1e-12 relative (1e-10 for
    eq. (9), whose eigenvectors carry the rounding of two ways of computing M)."""
    plant = make_plant()
    built = ModalPoles.equal(2.4, 0.8)
    upd = GainUpdater(plant, built)
    q = np.array([0.3, 0.9, -0.4, -1.1])
    M = mass_matrix(q)
    a, b, c = upd.CreateDefaultContext(), upd.CreateDefaultContext(), upd.CreateDefaultContext()
    for ctx in (a, b, c):
        upd.get_input_port().FixValue(ctx, np.concatenate([q, np.zeros(4)]))
    upd.set_poles(b, PER_MODE)
    upd.set_poles(c, ((3.7,) * 4, (0.6,) * 4))  # as (ω, ζ) sequences
    assert upd.default_poles == built and upd.poles(a) == built
    assert upd.poles(b) == PER_MODE and upd.poles(c) == ModalPoles.equal(3.7, 0.6)
    want = {
        "a": (gains_to_vector(*equal_pole_gains(M, 2.4, 0.8)), 1e-12),
        "b": (gains_to_vector(*modal_gains(M, PER_MODE)), 1e-10),
        "c": (gains_to_vector(*equal_pole_gains(M, 3.7, 0.6)), 1e-12),
    }
    assert np.abs(want["a"][0] - want["b"][0]).max() > 1.0 and np.abs(want["a"][0] - want["c"][0]).max() > 1.0
    for name in "abcbacab":
        ctx = {"a": a, "b": b, "c": c}[name]
        expected, rel = want[name]
        _assert_matrix_close(upd.compute_gains(ctx, q), expected, rel)
        upd.update_now(ctx)
        _assert_matrix_close(upd.get_output_port(0).Eval(ctx), expected, rel)
    # the pole scale applies to the context's own poles
    upd.set_pole_scale(b, 0.5)
    scaled = ModalPoles((0.5, 1.0, 1.5, 2.0), PER_MODE.zeta)
    assert upd.scaled_poles(b) == scaled and upd.poles(b) == PER_MODE and upd.scaled_poles(a) == built
    _assert_matrix_close(upd.compute_gains(b, q), gains_to_vector(*modal_gains(M, scaled)), 1e-10)
    _assert_matrix_close(upd.compute_gains(a, q), want["a"][0], 1e-12)
    # the held gains change at the next update, not before
    upd.set_poles(a, PER_MODE)
    _assert_matrix_close(upd.get_output_port(0).Eval(a), want["a"][0], 1e-12)
    upd.update_now(a)
    _assert_matrix_close(upd.get_output_port(0).Eval(a), want["b"][0], 1e-10)
    # a reset context holds the built poles again
    upd.SetDefaultContext(b)
    assert upd.poles(b) == built and upd.pole_scale(b) == 1.0


def test_continuous_gains_follow_the_poles_in_the_context():
    """In continuous mode the gains output depends on the poles parameter: a change is seen at the next Eval."""
    upd = GainUpdater(make_plant(), ModalPoles.equal(1.5, 0.9), mode="continuous")
    q = np.array([1.0, -0.4, 2.0, 1.9])
    ctx = upd.CreateDefaultContext()
    upd.get_input_port().FixValue(ctx, np.concatenate([q, np.zeros(4)]))
    M = mass_matrix(q)
    _assert_matrix_close(upd.get_output_port().Eval(ctx), gains_to_vector(*equal_pole_gains(M, 1.5, 0.9)), 1e-12)
    upd.set_poles(ctx, PER_MODE)
    _assert_matrix_close(upd.get_output_port().Eval(ctx), gains_to_vector(*modal_gains(M, PER_MODE)), 1e-10)
    upd.set_poles(ctx, ModalPoles.equal(2.2, 1.1))
    _assert_matrix_close(upd.get_output_port().Eval(ctx), gains_to_vector(*equal_pole_gains(M, 2.2, 1.1)), 1e-12)


@pytest.mark.parametrize(
    "poles, match",
    [
        (ModalPoles.equal(2.4, 1.0, n=3), r"one pair per joint \(4 omegas and 4 zetas\), got 3 omegas and 3 zetas"),
        (((1.0, 2.0, 3.0, 4.0), (1.0, 1.0, 1.0)), r"one pair per joint \(4 omegas and 4 zetas\), got 4 omegas and 3 zetas"),
        (((1.0, 2.0, 3.0, math.nan), (1.0,) * 4), r"omega_rad_s\[3\] must be finite and > 0 rad/s, got nan"),
        (((1.0, math.inf, 3.0, 4.0), (1.0,) * 4), r"omega_rad_s\[1\] must be finite and > 0 rad/s, got inf"),
        (((1.0, 2.0, -3.0, 4.0), (1.0,) * 4), r"omega_rad_s\[2\] must be finite and > 0 rad/s, got -3.0"),
        (((1.0, 2.0, 3.0, 4.0), (1.0, 0.0, 1.0, 1.0)), r"zeta\[1\] must be finite and > 0, got 0.0"),
        (((1.0, 2.0, 3.0, 4.0), (1.0, 1.0, 1.0, -math.inf)), r"zeta\[3\] must be finite and > 0, got -inf"),
        ((2.4, 1.0, 0.5), r"poles must be ModalPoles or \(omega_rad_s, zeta\) sequences, got \(2.4, 1.0, 0.5\)"),
    ],
)
def test_set_poles_refuses_bad_poles_and_leaves_the_context_alone(poles, match):
    upd = GainUpdater(make_plant(), ModalPoles.equal(2.4, 0.8))
    ctx = upd.CreateDefaultContext()
    upd.set_poles(ctx, PER_MODE)
    with pytest.raises(ValueError, match=match):
        upd.set_poles(ctx, poles)
    assert upd.poles(ctx) == PER_MODE
    with pytest.raises(ValueError, match=match):  # the constructor checks its poles the same way
        GainUpdater(make_plant(), poles)


def test_a_context_cloned_after_set_poles_keeps_the_poles():
    """Clone() copies the poles parameter: the clone computes the gains of the poles set before
    cloning (eq. 9 against diagrams.control.modal), and a later change to either is not seen by the other."""
    upd = GainUpdater(make_plant(), ModalPoles.equal(2.4, 0.8))
    q = np.array([-0.2, 0.7, 0.5, -1.3])
    M = mass_matrix(q)
    ctx = upd.CreateDefaultContext()
    upd.get_input_port().FixValue(ctx, np.concatenate([q, np.zeros(4)]))
    upd.set_poles(ctx, PER_MODE)
    clone = ctx.Clone()
    assert upd.poles(clone) == PER_MODE
    upd.set_poles(ctx, ModalPoles.equal(3.0, 1.0))
    assert upd.poles(clone) == PER_MODE and upd.poles(ctx) == ModalPoles.equal(3.0, 1.0)
    upd.update_now(clone)
    _assert_matrix_close(upd.get_output_port(0).Eval(clone), gains_to_vector(*modal_gains(M, PER_MODE)), 1e-10)
    _assert_matrix_close(upd.compute_gains(ctx, q), gains_to_vector(*equal_pole_gains(M, 3.0, 1.0)), 1e-12)
    upd.set_poles(clone, ModalPoles.equal(1.2, 0.5))
    assert upd.poles(ctx) == ModalPoles.equal(3.0, 1.0)


@pytest.mark.parametrize("controller", ["primitives", "leafsystem"])
def test_gain_updater_records_its_controllers_torque_with_the_new_gains(controller):
    """With ``controller=``, each update records τ⁺ = −G_new (x − x_d), eq. (9) with the gains it
    just computed (eq. 11 from the closed-form M): checked by hand, with numpy, to 1e-12 relative.
    40 updates: the log's capacity doubles twice (at 16 and 32 records) and keeps every record."""
    from diagrams.systems.modal_controller import ModalController, modal_controller_diagram

    plant = make_plant()
    ctl = modal_controller_diagram(4) if controller == "primitives" else ModalController(4)
    upd = GainUpdater(plant, ModalPoles.equal(2.4, 0.7), controller=ctl)
    assert upd.records_torque_after_update and upd.GetInputPort("desired_state").size() == 8
    ctx = upd.CreateDefaultContext()
    rng = np.random.default_rng(7)
    expected = []
    for k in range(40):
        x, xd = rng.uniform(-1.5, 1.5, 8), rng.uniform(-1.5, 1.5, 8)
        upd.GetInputPort("measured_state").FixValue(ctx, x)
        upd.GetInputPort("desired_state").FixValue(ctx, xd)
        ctx.SetTime(0.5 * k)
        upd.update_now(ctx)
        Kp, Kr = equal_pole_gains(mass_matrix(x[:4]), 2.4, 0.7)
        expected.append(-(np.hstack([Kp, Kr]) @ (x - xd)))
    np.testing.assert_array_equal(upd.update_times(ctx), 0.5 * np.arange(40))
    assert upd.update_count(ctx) == 40
    got = upd.torques_after_update(ctx)
    assert got.shape == (40, 4)
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12 * np.abs(expected).max())
    # a copy: writing into it does not change the record
    got[:] = 0.0
    assert np.abs(upd.torques_after_update(ctx)).max() > 0


def test_gain_updater_without_a_controller_records_times_only():
    from diagrams.systems.gain_updater import TorqueAfterUpdateLog

    upd = GainUpdater(make_plant(), ModalPoles.equal(2.4, 1.0))
    assert not upd.records_torque_after_update and not upd.HasInputPort("desired_state")
    ctx = upd.CreateDefaultContext()
    upd.get_input_port().FixValue(ctx, np.zeros(8))
    upd.update_now(ctx)
    np.testing.assert_array_equal(upd.update_times(ctx), [0.0])
    with pytest.raises(RuntimeError, match="built without a controller"):
        upd.torques_after_update(ctx)
    with pytest.raises(ValueError, match="records no torque after its updates"):
        TorqueAfterUpdateLog(upd)
    # continuous mode has no updates to record after: the controller is not used
    from diagrams.systems.modal_controller import modal_controller_diagram

    cont = GainUpdater(make_plant(), ModalPoles.equal(2.4, 1.0), mode="continuous", controller=modal_controller_diagram(4))
    assert not cont.records_torque_after_update and not cont.HasInputPort("desired_state")


def test_an_updater_that_records_the_torque_after_updates_needs_its_desired_state_connected():
    """connect_gain_updater refuses to leave the recording updater's desired_state unconnected."""
    from diagrams.simulation.arm_diagram import connect_gain_updater
    from diagrams.systems.modal_controller import modal_controller_diagram

    builder = DiagramBuilder()
    upd = builder.AddSystem(GainUpdater(make_plant(), ModalPoles.equal(2.4, 1.0), controller=modal_controller_diagram(4)))
    state = builder.AddSystem(ConstantVectorSource(np.zeros(8)))
    with pytest.raises(ValueError, match="records the torque after its updates: connect its desired_state too"):
        connect_gain_updater(builder, upd, state.get_output_port())


def test_the_diagrams_torque_after_update_log_is_the_controller_output_just_after_each_update():
    """In a run, each record equals the diagram's own controller output evaluated, after the run,
    at that update's instant: state from the per-step log (a step ends at every update), θ_d from
    the joint trajectory, the gains recomputed (eq. 11) from that state.  To 1e-12 relative."""
    import diagrams.simulation.diagram as simulation
    import diagrams.simulation.arm_diagram as arm_diagram
    from diagrams.simulation.validation import load_scenario

    _, s = load_scenario("fig4", ["duration_s=2", "sim_time_s=3", "log_at=steps"])
    arm = simulation.build_diagram(s)
    ctx = arm.create_context()
    sim = Simulator(arm.diagram, ctx)
    sim.Initialize()
    sim.AdvanceTo(s.sim_time)  # the update at t = 3 s is still pending: AdvanceTo stops before it
    rec = arm.step_loggers[simulation.TORQUE_AFTER_UPDATE].FindLog(ctx)
    times, taus = rec.sample_times(), rec.data().T
    np.testing.assert_array_equal(times, 0.25 * np.arange(12))
    states = arm.step_loggers["state"].FindLog(ctx)
    desired = arm.step_loggers["desired_state"].FindLog(ctx)
    for t, tau in zip(times, taus):
        i = int(np.flatnonzero(states.sample_times() == t)[-1])
        x, xd = states.data()[:, i], desired.data()[:, i]
        Kp, Kr = equal_pole_gains(mass_matrix(x[:4]), s.omega_rad_s, s.zeta)
        want = -(np.hstack([Kp, Kr]) @ (x - xd))
        np.testing.assert_allclose(tau, want, rtol=1e-12, atol=1e-12 * np.abs(want).max())


@pytest.mark.parametrize(
    "name, overrides",
    [
        ("fig4", ["gain_update.mode=pitch_angle", "duration_s=4", "sim_time_s=6"]),
        ("fig4", ["gain_update.mode=pitch_angle", "gain_update.threshold_deg=2", "log_at=steps", "duration_s=3"]),
        ("full_move_and_turn", ["gain_update.mode=pitch_angle", "duration_s=2", "sim_time_s=3"]),
    ],
)
def test_the_cxx_pitch_deviation_makes_the_python_checks_decisions(name, overrides, monkeypatch):
    """pitch_angle mode's 10 ms check reads θ_i − b_k from C++ primitives (connect_pitch_deviation)
    instead of the measured state and the book: the same updates at the same instants, the same
    gains and the same summary, to the bit, on both arms (θ2, θ4; θ2, θ4, θ6)."""
    import diagrams.simulation.diagram as simulation
    import diagrams.simulation.arm_diagram as arm_diagram
    from diagrams.simulation.validation import load_scenario

    _, s = load_scenario(name, overrides)
    with_port = simulation.simulate_move(s, log_gains=True)
    real = GainUpdater

    class WithoutPort(real):
        def __init__(self, *a, **k):
            k["deviation_input"] = False
            super().__init__(*a, **k)

    monkeypatch.setattr(arm_diagram, "GainUpdater", WithoutPort)
    without = simulation.simulate_move(s, log_gains=True)
    assert with_port.gain_updates == without.gain_updates > 3
    np.testing.assert_array_equal(with_port.gain_update_times, without.gain_update_times)
    np.testing.assert_array_equal(with_port.gains, without.gains)
    a, b = with_port.summary(), without.summary()
    a.pop("wall_time_s"), b.pop("wall_time_s")
    assert a == b


def test_the_pitch_deviation_input_is_for_pitch_angle_mode():
    plant = make_plant()
    upd = GainUpdater(plant, ModalPoles.equal(2.4, 1.0), mode="pitch_angle", deviation_input=True)
    assert upd.GetInputPort("pitch_deviation").size() == 2  # θ2, θ4
    assert not GainUpdater(plant, ModalPoles.equal(2.4, 1.0), mode="pitch_angle").HasInputPort("pitch_deviation")
    with pytest.raises(ValueError, match="deviation_input is for pitch_angle mode only, not periodic"):
        GainUpdater(plant, ModalPoles.equal(2.4, 1.0), mode="periodic", deviation_input=True)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(mode="sometimes"), "gain update mode must be one of periodic, pitch_angle, continuous"),
        (dict(period_s=0.0), r"period_s must be finite and > 0 s"),
        (dict(threshold_deg=-5.0), r"threshold_deg must be finite and > 0 deg"),
        (dict(model_payload_mass_kg=150.0), r"model payload mass must be in \[0, 100\] kg"),
    ],
)
def test_gain_updater_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        GainUpdater(make_plant(), ModalPoles.equal(2.4), **kwargs)


def test_continuous_mode_tracks_the_input():
    plant = make_plant()
    upd = GainUpdater(plant, ModalPoles.equal(1.5, 0.9), mode="continuous")
    ctx = upd.CreateDefaultContext()
    for q in ([0.0, 0.5, 0.0, 0.5], [1.0, -0.4, 2.0, 1.9]):
        upd.get_input_port().FixValue(ctx, np.concatenate([q, np.zeros(4)]))
        Kp, Kr = gains_from_vector(upd.get_output_port().Eval(ctx))
        M = mass_matrix(q)
        _assert_matrix_close(Kp, 1.5**2 * M, 1e-12)
        _assert_matrix_close(Kr, 2 * 0.9 * 1.5 * M, 1e-12)
