"""Tests of :mod:`diagrams.systems.modal_controller`.

ModalController: the joint torque of eq. (9) from held gains, AutoDiff-capable.
"""

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd

from diagrams.arm.dynamics import mass_matrix
from diagrams.control.modal import ModalPoles, gains_to_vector, joint_gains, modal_gains, modal_torque
from diagrams.systems.modal_controller import ModalController, ModalController_, modal_controller_diagram


@pytest.mark.parametrize("n", [4, 7])
def test_both_controllers_compute_eq9_for_n_joints(n):
    rng = np.random.default_rng(n)
    G = rng.normal(size=(n, 2 * n))
    x, xd = rng.normal(size=2 * n), rng.normal(size=2 * n)
    expected = -G @ (x - xd)
    for system in (ModalController(n), modal_controller_diagram(n)):
        ctx = system.CreateDefaultContext()
        system.GetInputPort("measured_state").FixValue(ctx, x)
        system.GetInputPort("desired_state").FixValue(ctx, xd)
        system.GetInputPort("gains").FixValue(ctx, G.ravel())
        tau = system.GetOutputPort("torque").Eval(ctx)
        np.testing.assert_allclose(tau, expected, rtol=1e-13, atol=1e-13)
    # the LeafSystem converts to AutoDiff with its size (needed by Linearize)
    assert ModalController(n).ToAutoDiffXd().GetOutputPort("torque").size() == n


# --------------------------------------------------------------------------- #
# Cross-check: the whole diagram linearised by Drake
# --------------------------------------------------------------------------- #
def test_modal_controller_supports_autodiff_and_symbolic():
    """Linearize needs every system of the diagram in AutoDiffXd."""
    c = ModalController()
    assert c.ToAutoDiffXdMaybe() is not None
    assert c.ToSymbolicMaybe() is not None


def test_primitive_controller_equals_the_python_modal_controller(rng):
    cpp, py = modal_controller_diagram(), ModalController()
    for _ in range(20):
        x, xd, g = rng.normal(size=8), rng.normal(size=8), rng.normal(scale=10, size=32)
        out = []
        for system in (cpp, py):
            ctx = system.CreateDefaultContext()
            system.GetInputPort("measured_state").FixValue(ctx, x)
            system.GetInputPort("desired_state").FixValue(ctx, xd)
            system.GetInputPort("gains").FixValue(ctx, g)
            out.append(system.GetOutputPort("torque").Eval(ctx).copy())
        expected = -g.reshape(4, 8) @ (x - xd)  # eq. (9), by hand
        np.testing.assert_allclose(out[0], expected, rtol=1e-14, atol=1e-13)
        np.testing.assert_allclose(out[1], expected, rtol=1e-14, atol=1e-13)


def _port_sizes(system):
    ins = {system.get_input_port(i).get_name(): system.get_input_port(i).size() for i in range(system.num_input_ports())}
    outs = {system.get_output_port(i).get_name(): system.get_output_port(i).size() for i in range(system.num_output_ports())}
    return ins, outs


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
# Conventions the docstrings state: the row-major n×2n gain block, the port sizes for n,
# the desired rate fed forward, the refusal of n < 1, the diagram's name
# --------------------------------------------------------------------------- #
@pytest.mark.parametrize("make", [ModalController, modal_controller_diagram], ids=["leaf", "primitives"])
def test_each_gain_entry_multiplies_its_own_error_component(make):
    """G[i, j] = g[2n·i + j] (row-major): a single 1 at g[2n·i + j] gives τ_i = −e_j and τ_k = 0
    for k ≠ i; e = [θ − θ_d; θ̇ − θ̇_d] with the desired rate fed forward."""
    n = 3
    system = make(n)
    ctx = system.CreateDefaultContext()
    x = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    xd = np.array([0.5, 0.25, 0.125, 1.0, 0.5, 0.25])
    e = x - xd
    system.GetInputPort("measured_state").FixValue(ctx, x)
    system.GetInputPort("desired_state").FixValue(ctx, xd)
    for i in range(n):
        for j in range(2 * n):
            g = np.zeros(2 * n * n)
            g[2 * n * i + j] = 1.0
            system.GetInputPort("gains").FixValue(ctx, g)
            want = np.zeros(n)
            want[i] = -e[j]
            np.testing.assert_array_equal(system.GetOutputPort("torque").Eval(ctx), want)


@pytest.mark.parametrize("make", [ModalController, modal_controller_diagram], ids=["leaf", "primitives"])
def test_port_sizes_follow_num_joints_and_n_below_one_is_refused(make):
    for n in (1, 2, 7):
        ins, outs = _port_sizes(make(n))
        assert ins == {"measured_state": 2 * n, "desired_state": 2 * n, "gains": 2 * n * n} and outs == {"torque": n}
    with pytest.raises(ValueError, match="num_joints must be >= 1, got 0"):
        make(0)


def test_the_primitive_controller_is_named_modal_controller():
    assert modal_controller_diagram().get_name() == "modal_controller"


def test_autodiff_and_symbolic_copies_keep_the_joint_count():
    """The scalar conversion copies n: a 7-joint controller converts to 7-joint ones."""
    c = ModalController(7)
    for converted in (c.ToAutoDiffXd(), c.ToSymbolic()):
        ins, outs = _port_sizes(converted)
        assert ins == {"measured_state": 14, "desired_state": 14, "gains": 98} and outs == {"torque": 7}
