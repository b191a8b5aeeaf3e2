"""Tests of :mod:`diagrams.simulation.held_pose`.

A configuration held by the modal controller: the plant and a ModalController as one Drake diagram.
"""

import control
import numpy as np
import pytest

from diagrams.arm.dynamics import mass_matrix
from diagrams.control.modal import ModalPoles, gains_to_vector, joint_gains
from diagrams.control.poles import closed_loop, closed_loop_matrix, match_poles
from diagrams.simulation.held_pose import linearize_closed_loop_diagram


OMEGA = 2.4


ZETAS = (0.5, 0.8, 1.3, 2.0)


POLES = ModalPoles((OMEGA,) * 4, ZETAS)


def hand_poles(omegas, zetas):
    """−ζω ± ω√(ζ² − 1) per mode, sorted."""
    out = []
    for w, z in zip(omegas, zetas):
        root = w * np.sqrt(complex(z * z - 1))
        out += [-z * w + root, -z * w - root]
    return np.sort_complex(np.array(out))


CONFIGS = [np.array(q) for q in ([0.3, 1.1, 0.0, -1.2], [-2.0, 0.4, 0.9, -2.1], [1.0, -0.7, -2.5, 0.8])]


def test_one_diagram_linearisation_gives_the_hand_poles():
    q = CONFIGS[1]
    p = np.linalg.eigvals(linearize_closed_loop_diagram(q, POLES).A)
    np.testing.assert_allclose(np.sort_complex(p), hand_poles((OMEGA,) * 4, ZETAS), atol=1e-8)


EPS = np.finfo(float).eps


EQUAL_07 = ModalPoles.equal(2.4, 0.7)


# Distinct per mode, and with distinct imaginary parts ω√(1−ζ²), so that sorting
# by (imag, real) pairs the computed poles with the assigned ones unambiguously.
DISTINCT = ModalPoles((1.3, 2.4, 3.1, 4.7), (0.45, 0.7, 0.6, 0.85))


EQUAL_1 = ModalPoles.equal(2.4, 1.0)


def random_configurations(rng, n):
    """Configurations away from full extension (|θ4| ≥ 0.2 rad), any θ1..θ3."""
    q = rng.uniform(-np.pi, np.pi, (n, 4))
    q[:, 3] = np.sign(q[:, 3]) * rng.uniform(0.2, np.pi - 0.2, n)
    return q


def jordan_tolerance(A, M, omega):
    """3 √(ε κ(M) ‖A‖ ω): see the module docstring."""
    return 3 * np.sqrt(EPS * np.linalg.cond(M) * np.linalg.norm(A, 2) * omega)


@pytest.mark.parametrize("poles", [EQUAL_07, DISTINCT, EQUAL_1], ids=["equal-zeta0.7", "distinct", "equal-zeta1"])
def test_one_diagram_linearization_gives_the_same_closed_loop(rng, poles):
    """Plant + ModalController linearised as one diagram: the same A as the plant
    closed in python-control (1e-10 relative), hence the same poles."""
    for q in random_configurations(rng, 3):
        d = linearize_closed_loop_diagram(q, poles)
        cl = closed_loop(q, poles)
        np.testing.assert_allclose(d.A, cl.A, rtol=0, atol=1e-10 * np.abs(cl.A).max())
        tol = 1e-8 if min(poles.zeta) < 1 else jordan_tolerance(d.A, mass_matrix(q), max(poles.omega_rad_s))
        assert match_poles(control.poles(d), poles.s_plane())[1].max() <= tol


def test_diagram_linearization_takes_explicit_gains(rng):
    """Stale gains (from another configuration) as a 32-vector: the diagram's A is
    [[0, I], [−M⁻¹Kp, −M⁻¹Kr]] with the plant's M at q and the given gains."""
    q, q_other = random_configurations(rng, 2)
    Kp, Kr = joint_gains(mass_matrix(q_other), EQUAL_07)
    d = linearize_closed_loop_diagram(q, gains_to_vector(Kp, Kr))
    A = closed_loop_matrix(mass_matrix(q), Kp, Kr)
    np.testing.assert_allclose(d.A, A, rtol=0, atol=1e-10 * np.abs(A).max())


def test_the_payload_is_in_the_linearised_plant_and_the_output_is_the_state():
    """With a 30 kg payload, explicit gains: A = [[0, I], [−M⁻¹Kp, −M⁻¹Kr]] with M(q, 30 kg) of the
    closed form (1e-10 relative); C = I (the output is the plant state), no inputs."""
    q = CONFIGS[0]
    Kp, Kr = joint_gains(mass_matrix(q), EQUAL_07)
    d = linearize_closed_loop_diagram(q, gains_to_vector(Kp, Kr), payload_mass_kg=30.0)
    A = closed_loop_matrix(mass_matrix(q, 30.0), Kp, Kr)
    np.testing.assert_allclose(d.A, A, rtol=0, atol=1e-10 * np.abs(A).max())
    np.testing.assert_array_equal(d.C, np.eye(8))
    assert d.B.shape == (8, 0)
    # ModalPoles become gains on M(q) with the payload: the assigned poles again
    p = linearize_closed_loop_diagram(q, POLES, payload_mass_kg=30.0)
    assert match_poles(control.poles(p), POLES.s_plane())[1].max() <= 1e-8


def test_the_held_loop_holds_q_at_rest_with_the_named_sources():
    """add_held_setpoint_loop: the desired state is [q, 0], the gains source is named gains and
    defaults to zeros; with the plant at q the controller's torque is 0 (eq. 9 at e = 0)."""
    from pydrake.systems.framework import DiagramBuilder

    from diagrams.simulation.held_pose import add_held_setpoint_loop

    q = CONFIGS[2]
    builder = DiagramBuilder()
    plant, held = add_held_setpoint_loop(builder, q)
    diagram = builder.Build()
    ctx = diagram.CreateDefaultContext()
    assert held.get_name() == "gains" and plant.get_name() == "plant"
    np.testing.assert_array_equal(held.get_source_value(held.GetMyContextFromRoot(ctx)).value(), np.zeros(32))
    desired = diagram.GetSubsystemByName("desired_state")
    np.testing.assert_array_equal(desired.get_source_value(desired.GetMyContextFromRoot(ctx)).value(), np.concatenate([q, np.zeros(4)]))
    Kp, Kr = joint_gains(mass_matrix(q), EQUAL_07)
    held.get_mutable_source_value(held.GetMyMutableContextFromRoot(ctx)).SetFromVector(gains_to_vector(Kp, Kr))
    plant_ctx = plant.GetMyMutableContextFromRoot(ctx)
    plant.SetPositions(plant_ctx, q)
    ctl = diagram.GetSubsystemByName("modal_controller")
    np.testing.assert_allclose(ctl.GetOutputPort("torque").Eval(ctl.GetMyContextFromRoot(ctx)), np.zeros(4), atol=1e-12)
    plant.SetPositions(plant_ctx, q + np.array([0.01, 0, 0, 0]))  # and a displaced arm is pushed back: τ = −Kp e
    np.testing.assert_allclose(ctl.GetOutputPort("torque").Eval(ctl.GetMyContextFromRoot(ctx)), -Kp[:, 0] * 0.01, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("kwargs", [dict(payload_mass_kg=-1.0), dict(payload_mass_kg=101.0), dict(q=[0.0, 1.0, 0.0]), dict(gains=np.zeros(31))])
def test_bad_arguments_are_refused_before_building(kwargs):
    args = dict(q=CONFIGS[0], gains=POLES, payload_mass_kg=0.0) | kwargs
    with pytest.raises(ValueError):
        linearize_closed_loop_diagram(**args)
