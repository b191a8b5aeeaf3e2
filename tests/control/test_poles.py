"""Tests of :mod:`diagrams.control.poles`.

Linearised pole placement: Drake's ``Linearize``, closed in python-control (eqs. 7–11).
"""

import math

import control
import numpy as np
import pytest

from helpers import drake_M, equal_hand_poles, loop_poles, ordered

from diagrams.arm.dynamics import mass_matrix
from diagrams.arm.model import make_plant, set_payload_mass
from diagrams.control.modal import ModalPoles, joint_gains
from diagrams.control.poles import as_joint_gains, batched_poles, closed_loop, closed_loop_matrix, closed_loop_poles, frequency_damping, linearize_plant, match_poles, plant_matrices, relative_pole_error


# --------------------------------------------------------------------------- #
# Linearised pole placement (eqs. 7–11): Drake Linearize + python-control, the one-diagram
# cross-check and the batched numpy path.
#
# Tolerances
# ----------
# * Eigenvalues of a diagonalisable matrix with well-separated (or semisimple)
#   eigenvalues are computed to a few ε‖A‖; with ‖A_cl‖ ≲ 60 here that is
#   ~1e-14, so 1e-8 (the figure) has six orders of margin.
# * With ζ = 1 each mode is a defective double pole (a 2×2 Jordan block).  A
#   backward-stable eigensolver returns the eigenvalues of A + E, ‖E‖ ≈ ε‖A‖,
#   and a perturbation E splits a Jordan block of eigenvalue −ω by about
#   √(‖E‖ ω).  The gains also carry the rounding of M⁻¹ S Kp Sᵀ, of order
#   ε κ(M) ‖A‖.  So the pole error bound is √(ε κ(M) ‖A‖ ω): 2e-7 to 9e-6 at
#   the random configurations (κ(M) from 10 to ~4000).  Over 400 random
#   configurations the observed error was at most 0.45 of it; the tests allow
#   3× the bound.  The characteristic polynomial (symmetric functions
#   of each eigenvalue cluster) is well conditioned even so, and is compared to
#   a relative 1e-10.
# --------------------------------------------------------------------------- #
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


def drake_mass_matrix(q, payload_kg=0.0):
    plant = make_plant()
    ctx = plant.CreateDefaultContext()
    set_payload_mass(plant, ctx, payload_kg)
    plant.SetPositions(ctx, q)
    return plant.CalcMassMatrix(ctx)


CONFIGS = [np.array(q) for q in ([0.3, 1.1, 0.0, -1.2], [-2.0, 0.4, 0.9, -2.1], [1.0, -0.7, -2.5, 0.8])]


@pytest.mark.parametrize("q", CONFIGS)
def test_closed_loop_poles_are_the_hand_poles(q):
    """Drake's linearised plant closed with python-control: the 8 poles, two per mode."""
    report = closed_loop_poles(q, POLES)
    np.testing.assert_allclose(np.sort_complex(report.poles), hand_poles((OMEGA,) * 4, ZETAS), atol=1e-8)
    # control.damp's ζ: each assigned ζ appears (twice for an underdamped pair)
    for z in ZETAS:
        if z < 1:
            assert np.sum(np.isclose(report.zeta, z, atol=1e-8)) == 2


def test_a_mode_started_alone_decays_with_its_own_zeta():
    """Initial error along mode i, at rest: the closed loop keeps it along s_i, and its
    time response is the second-order one of (ω, ζ_i) (matrix exponential of the
    python-control closed loop against the scalar formula)."""
    from scipy.linalg import expm

    q = CONFIGS[0]
    M = drake_mass_matrix(q)
    lam, S = np.linalg.eigh(M)
    A = closed_loop(q, POLES).A
    t = 0.7
    for i, z in enumerate(ZETAS):
        x0 = np.concatenate([S[:, i], np.zeros(4)])
        x = expm(A * t) @ x0
        w = OMEGA
        if z < 1:
            wd = w * math.sqrt(1 - z * z)
            eta = math.exp(-z * w * t) * (math.cos(wd * t) + z * w / wd * math.sin(wd * t))
        else:
            r1, r2 = -z * w + w * math.sqrt(z * z - 1), -z * w - w * math.sqrt(z * z - 1)
            eta = (r1 * math.exp(r2 * t) - r2 * math.exp(r1 * t)) / (r1 - r2)
        np.testing.assert_allclose(x[:4], eta * S[:, i], atol=1e-9)


LOADED_POLES = ModalPoles.equal(2.4, 0.7)


def test_batched_poles_with_the_payload_left_out_of_the_model():
    """Plant 100 kg, controller model 0 kg: the poles are those of ω² M_model, 2ζω M_model on
    M_plant (Drake, each with its payload); with the model right they are the assigned ones."""
    from diagrams.control.poles import batched_poles

    qs = np.array([[0.3, 1.1, 0.0, -1.2], [-2.0, 0.4, 0.9, -2.1]])
    w, z = 2.4, 0.7
    got = batched_poles(qs, LOADED_POLES, payload_mass_kg=100.0, model_payload_mass_kg=0.0)
    right = batched_poles(qs, LOADED_POLES, payload_mass_kg=100.0)
    for k, q in enumerate(qs):
        Mp, Mm = drake_M(q, 100.0), drake_M(q, 0.0)
        np.testing.assert_allclose(ordered(got[k]), loop_poles(Mp, w * w * Mm, 2 * z * w * Mm), atol=1e-8)
        np.testing.assert_allclose(ordered(right[k]), equal_hand_poles(w, z), atol=1e-8)


def test_relative_pole_error_by_hand():
    assigned = np.array([-1.0 + 1j, -1.0 - 1j])
    # each computed pole's distance to the nearest assigned one, relative to that one; the worst
    p = np.array([-1.0 + 1.1j, -1.0 - 1j, -1.2 + 1j])
    assert relative_pole_error(p, assigned) == pytest.approx(0.2 / math.sqrt(2), rel=1e-12)
