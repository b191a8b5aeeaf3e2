"""The control systems take their sizes from the model (issue 11, item 5).

The GainUpdater, the ModalController (LeafSystem and primitives) and the
references are built on the 7-DOF plant here, and their ports, gains and
torques are checked against independent computations: Drake's own mass matrix
of that plant and eq. (9)/(11) written out by hand.
"""

import numpy as np
import pytest

from diagrams.arm.seven_dof.drake_model import make_full_plant
from diagrams.arm.model import make_plant
from diagrams.control.modal import ModalPoles, gains_from_vector, gains_size, gains_to_vector
from diagrams.systems.gain_updater import GainUpdater
from diagrams.systems.modal_controller import ModalController, modal_controller_diagram
from diagrams.systems.references import ResolvedRateReference
from diagrams.systems.gain_updater import pitch_joint_indices


def test_gain_sizes_follow_the_joint_count():
    assert [gains_size(n) for n in (1, 4, 7)] == [2, 32, 98]
    rng = np.random.default_rng(3)
    Kp, Kr = rng.normal(size=(7, 7)), rng.normal(size=(7, 7))
    a, b = gains_from_vector(gains_to_vector(Kp, Kr))
    np.testing.assert_array_equal(a, Kp)
    np.testing.assert_array_equal(b, Kr)
    with pytest.raises(ValueError, match="98 entries for 7 joints"):
        gains_from_vector(np.zeros(32), 7)
    assert len(ModalPoles.equal(2.0, 1.0, n=7)) == 7
    assert len(ModalPoles.equal(2.0)) == 4  # the positioning arm's default


def test_pitch_joints_come_from_the_model_names():
    assert pitch_joint_indices(make_plant()) == (1, 3)  # θ2, θ4: the paper's criterion
    assert pitch_joint_indices(make_full_plant()) == (1, 3, 5)  # and the wrist pitch θ6


def test_gain_updater_on_the_full_arm_is_omega_squared_M():
    """Equal poles: the held gains are ω² M and 2ζω M (eq. 11), M from a separate Drake plant."""
    plant = make_full_plant()
    upd = GainUpdater(plant, ModalPoles.equal(2.0, 0.8, n=7), mode="continuous")
    assert upd.GetInputPort("measured_state").size() == 14
    assert upd.GetOutputPort("gains").size() == 98
    ctx = upd.CreateDefaultContext()
    q = np.array([0.3, -0.7, 0.4, -1.1, 0.5, 0.9, -0.2])
    upd.GetInputPort("measured_state").FixValue(ctx, np.concatenate([q, np.zeros(7)]))
    other = make_full_plant()
    oc = other.CreateDefaultContext()
    other.SetPositions(oc, q)
    M = other.CalcMassMatrix(oc)
    Kp, Kr = gains_from_vector(upd.GetOutputPort("gains").Eval(ctx), 7)
    np.testing.assert_allclose(Kp, 4.0 * M, rtol=0, atol=1e-12 * np.abs(M).max())
    np.testing.assert_allclose(Kr, 3.2 * M, rtol=0, atol=1e-12 * np.abs(M).max())


def test_pitch_angle_mode_watches_the_wrist_pitch():
    """A 6° move of θ6 alone (the full arm's extra pitch joint) triggers an update at a 5° threshold."""
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource

    plant = make_full_plant()
    q0 = np.array([0.3, -0.7, 0.4, -1.1, 0.5, 0.9, -0.2])
    builder = DiagramBuilder()
    src = builder.AddSystem(ConstantVectorSource(np.concatenate([q0, np.zeros(7)])))
    upd = builder.AddSystem(GainUpdater(plant, ModalPoles.equal(2.0, 1.0, n=7), mode="pitch_angle"))
    builder.Connect(src.get_output_port(), upd.GetInputPort("measured_state"))
    diagram = builder.Build()
    sim = Simulator(diagram)
    ctx = sim.get_mutable_context()
    sim.AdvanceTo(0.05)
    uc = upd.GetMyContextFromRoot(ctx)
    assert upd.update_count(uc) == 1
    q1 = q0.copy()
    q1[5] += np.radians(6.0)
    src.get_mutable_source_value(src.GetMyMutableContextFromRoot(ctx)).SetFromVector(np.concatenate([q1, np.zeros(7)]))
    sim.AdvanceTo(0.1)
    assert upd.update_count(uc) == 2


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


def test_resolved_rate_reference_takes_any_size_and_rates():
    q0 = np.arange(7.0) / 10
    ref = ResolvedRateReference(q0, rates=lambda q, v: np.full(7, v[0]))
    ctx = ref.CreateDefaultContext()
    ref.GetInputPort("tip_state").FixValue(ctx, [0, 0, 0, 2.0, 0, 0])
    np.testing.assert_array_equal(ref.GetOutputPort("desired_state").Eval(ctx), np.concatenate([q0, np.full(7, 2.0)]))
