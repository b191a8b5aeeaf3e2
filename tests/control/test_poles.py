"""Linearised pole placement (eqs. 7–11): Drake Linearize + python-control, the one-diagram
cross-check and the batched numpy path.

Tolerances
----------
* Eigenvalues of a diagonalisable matrix with well-separated (or semisimple)
  eigenvalues are computed to a few ε‖A‖; with ‖A_cl‖ ≲ 60 here that is
  ~1e-14, so 1e-8 (the issue's figure) has six orders of margin.
* With ζ = 1 each mode is a defective double pole (a 2×2 Jordan block).  A
  backward-stable eigensolver returns the eigenvalues of A + E, ‖E‖ ≈ ε‖A‖,
  and a perturbation E splits a Jordan block of eigenvalue −ω by about
  √(‖E‖ ω).  The gains also carry the rounding of M⁻¹ S Kp Sᵀ, of order
  ε κ(M) ‖A‖.  So the pole error bound is √(ε κ(M) ‖A‖ ω): 2e-7 to 9e-6 at
  the random configurations (κ(M) from 10 to ~4000).  Over 400 random
  configurations the observed error was at most 0.45 of it; the tests allow
  3× the bound.  The characteristic polynomial (symmetric functions
  of each eigenvalue cluster) is well conditioned even so, and is compared to
  a relative 1e-10.
"""

import control
import numpy as np
import pytest

from diagrams.arm.dynamics import mass_matrix
from diagrams.control.modal import ModalPoles, gains_to_vector, joint_gains
from diagrams.control.poles import (
    as_joint_gains,
    batched_poles,
    closed_loop,
    closed_loop_matrix,
    closed_loop_poles,
    frequency_damping,
    linearize_plant,
    match_poles,
    plant_matrices,
    relative_pole_error,
)
from diagrams.simulation.held_pose import linearize_closed_loop_diagram
from diagrams.systems.modal_controller import ModalController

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


def sorted_poles(p):
    """Sort by imaginary then real part (python-control's statefbk tests sort too)."""
    p = np.asarray(p)
    return p[np.lexsort((p.real, p.imag))]


def jordan_tolerance(A, M, omega):
    """3 √(ε κ(M) ‖A‖ ω): see the module docstring."""
    return 3 * np.sqrt(EPS * np.linalg.cond(M) * np.linalg.norm(A, 2) * omega)


# --------------------------------------------------------------------------- #
# The plant's linearisation
# --------------------------------------------------------------------------- #
@pytest.mark.parametrize("payload", [0.0, 100.0])
def test_drake_linearization_is_the_closed_form_at_rest(rng, payload):
    """At v = 0, no gravity, τ0 = 0: A = [[0, I], [0, 0]], B = [[0], [M⁻¹]] exactly.
    Drake's AutoDiff derivative is exact up to rounding of M⁻¹ (entries ≤ ~10),
    so 1e-12 absolute; the closed-form M equals Drake's to 1e-11 relative."""
    for q in random_configurations(rng, 6):
        lin = linearize_plant(q, payload)
        A, B = plant_matrices(mass_matrix(q, payload))
        np.testing.assert_allclose(lin.A, A, rtol=0, atol=1e-12)
        Minv = B[4:]
        np.testing.assert_allclose(lin.B, B, rtol=0, atol=1e-10 * np.abs(Minv).max())
        np.testing.assert_array_equal(lin.C, np.eye(8))
        np.testing.assert_array_equal(lin.D, np.zeros((8, 4)))


def test_batched_closed_loop_equals_drake_and_python_control(rng):
    """closed_loop_matrix (numpy) equals the Drake-linearised, control.feedback-closed A to 1e-10 relative."""
    for q in random_configurations(rng, 5):
        for poles in (EQUAL_07, DISTINCT):
            M = mass_matrix(q)
            A_np = closed_loop_matrix(M, *joint_gains(M, poles))
            A_pc = closed_loop(q, poles).A
            np.testing.assert_allclose(A_pc, A_np, rtol=0, atol=1e-10 * np.abs(A_np).max())


# --------------------------------------------------------------------------- #
# Assigned poles
# --------------------------------------------------------------------------- #
@pytest.mark.parametrize("poles", [EQUAL_07, DISTINCT], ids=["equal-zeta0.7", "distinct"])
def test_closed_loop_poles_are_the_assigned_ones(rng, poles):
    """Sorted comparison to 1e-8 at random configurations (ζ ≠ 1: no Jordan blocks)."""
    for q in random_configurations(rng, 10):
        report = closed_loop_poles(q, poles)
        np.testing.assert_allclose(sorted_poles(report.poles), sorted_poles(poles.s_plane()), rtol=0, atol=1e-8)
        # control.damp's ω_n and ζ: the assigned ones, pole by pole
        matched, err = match_poles(report.poles, poles.s_plane())
        assert err.max() <= 1e-8
        wn, zeta = frequency_damping(poles.s_plane())
        order = [int(np.argmin(np.abs(report.poles - m))) for m in matched]
        np.testing.assert_allclose(report.wn_rad_s[order], wn, rtol=1e-9)
        np.testing.assert_allclose(report.zeta[order], zeta, rtol=1e-9)


def test_critically_damped_poles_within_the_jordan_block_bound(rng):
    """ζ = 1: double poles at −ω, located to 3 √(ε κ(M) ‖A‖ ω) (module docstring); the
    characteristic polynomial is Π (s + ω_i)² to 1e-10 relative."""
    for poles in (EQUAL_1, ModalPoles((1.3, 2.4, 3.1, 4.7), (1.0,) * 4)):
        for q in random_configurations(rng, 8):
            sys = closed_loop(q, poles)
            p = control.poles(sys)
            w = max(poles.omega_rad_s)
            tol = jordan_tolerance(sys.A, mass_matrix(q), w)
            assert tol < 1e-4 * w  # the bound is meaningful, not vacuous
            _, err = match_poles(p, poles.s_plane())
            assert err.max() <= tol
            c = np.real(np.poly(p))
            c_assigned = np.real(np.poly(poles.s_plane()))
            np.testing.assert_allclose(c, c_assigned, rtol=1e-10, atol=0)


def test_payload_in_the_model_keeps_the_poles_and_leaving_it_out_slows_them(rng):
    """Payload section: modelled, the poles are the assigned ones; left out of the
    controller's M, M_plant ⪰ M_model, so every mode's ω√μ and ζ√μ (μ = eig(M_plant⁻¹ M_model) ≤ 1)
    come out no faster and no better damped, and some strictly lower."""
    for q in random_configurations(rng, 4):
        p = closed_loop_poles(q, EQUAL_07, payload_mass_kg=100.0).poles
        assert match_poles(p, EQUAL_07.s_plane())[1].max() <= 1e-8
        gains = joint_gains(mass_matrix(q, 0.0), EQUAL_07)  # the model without the payload
        r = closed_loop_poles(q, gains, payload_mass_kg=100.0)
        assert np.all(r.wn_rad_s <= 2.4 * (1 + 1e-12))
        assert np.all(r.zeta <= 0.7 * (1 + 1e-12))
        assert r.wn_rad_s.min() < 0.9 * 2.4  # 100 kg at the tip matters


# --------------------------------------------------------------------------- #
# Cross-check: the whole diagram linearised by Drake
# --------------------------------------------------------------------------- #
def test_modal_controller_supports_autodiff_and_symbolic():
    """Linearize needs every system of the diagram in AutoDiffXd."""
    c = ModalController()
    assert c.ToAutoDiffXdMaybe() is not None
    assert c.ToSymbolicMaybe() is not None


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


# --------------------------------------------------------------------------- #
# Batched path
# --------------------------------------------------------------------------- #
def test_batched_poles_match_python_control_and_are_vectorised(rng):
    q = random_configurations(rng, 200)
    p = batched_poles(q, EQUAL_07)
    assert p.shape == (200, 8)
    assert relative_pole_error(p, EQUAL_07.s_plane()).max() <= 1e-8 / 2.4
    for i in (0, 57, 199):
        np.testing.assert_allclose(sorted_poles(p[i]), sorted_poles(closed_loop_poles(q[i], EQUAL_07).poles), atol=1e-8)
    # stale gains: q_gains given
    p_stale = batched_poles(q[1:], EQUAL_07, q_gains=q[:-1])
    Kp, Kr = joint_gains(mass_matrix(q[0]), EQUAL_07)
    np.testing.assert_allclose(
        sorted_poles(p_stale[0]), sorted_poles(control.poles(closed_loop(q[1], (Kp, Kr)))), atol=1e-8
    )


def test_frequency_damping_is_control_damp(rng):
    q = random_configurations(rng, 1)[0]
    gains = joint_gains(mass_matrix(random_configurations(rng, 1)[0]), EQUAL_07)  # stale, so spread out
    sys = closed_loop(q, gains)
    wn, zeta, p = control.damp(sys, doprint=False)
    wn2, zeta2 = frequency_damping(p)
    np.testing.assert_allclose(wn2, wn, rtol=1e-14)
    np.testing.assert_allclose(zeta2, zeta, rtol=1e-14)


# --------------------------------------------------------------------------- #
# Bad input
# --------------------------------------------------------------------------- #
def test_bad_dimensions_and_values_raise():
    q = np.array([0.1, 1.0, 0.0, -1.0])
    with pytest.raises(ValueError, match=r"q must be 4 joint angles.*\(3,\)"):
        closed_loop(q[:3], EQUAL_07)
    with pytest.raises(ValueError, match="q must be finite"):
        closed_loop([0.0, np.nan, 0.0, 1.0], EQUAL_07)
    with pytest.raises(ValueError, match=r"vector of 32.*\(31,\)"):
        closed_loop(q, np.zeros(31))
    with pytest.raises(ValueError, match=r"Kp_joint must be \(\.\.\., 4, 4\).*\(3, 3\)"):
        closed_loop(q, (np.eye(3), np.eye(3)))
    with pytest.raises(ValueError, match="need 4 modal poles, got 3"):
        closed_loop(q, ModalPoles.equal(2.4, 0.7, n=3))
    with pytest.raises(ValueError, match=r"payload_mass_kg must be in \[0, 100\] kg, got 150"):
        linearize_plant(q, 150.0)
    with pytest.raises(ValueError, match="Kr_joint must be finite"):
        as_joint_gains((np.eye(4), np.full((4, 4), np.inf)))
    with pytest.raises(ValueError, match="need as many poles"):
        match_poles(np.ones(8), np.ones(6))
    with pytest.raises(ValueError, match="origin"):
        frequency_damping([0.0, -1.0])
