"""Tests of :mod:`diagrams.control.modal`.

Modal position control gains (eqs. 5–11), as pure functions of the mass matrix.
"""

import math

import numpy as np
import pytest

from diagrams.arm.dynamics import mass_matrix
from diagrams.arm.model import make_plant, set_payload_mass
from diagrams.control.modal import GAINS_SIZE, ModalPoles, equal_pole_gains, gains_from_vector, gains_size, gains_to_vector, joint_gains, modal_decomposition, modal_gains


# --------------------------------------------------------------------------- #
# Per-mode poles with one ω and different ζ: each mode gets its own damping.
#
# With every ω equal, a controller that takes the eq. (11) fast path whenever the
# frequencies agree (ignoring ζ), or that uses the first ζ for every mode, still
# passes every equal-pole test.  Here the expected values are independent of
# diagrams.control.modal: the mass matrix is Drake's (``CalcMassMatrix``), its
# eigenvectors come from numpy, and the poles −ζω ± ω√(ζ² − 1) are written out.
#
# Tolerances: ζ ≠ 1 everywhere, so the poles are simple and python-control
# locates them to ~1e-12; 1e-8 absolute.
# --------------------------------------------------------------------------- #
OMEGA = 2.4
ZETAS = (0.5, 0.8, 1.3, 2.0)
POLES = ModalPoles((OMEGA,) * 4, ZETAS)


def drake_mass_matrix(q, payload_kg=0.0):
    plant = make_plant()
    ctx = plant.CreateDefaultContext()
    set_payload_mass(plant, ctx, payload_kg)
    plant.SetPositions(ctx, q)
    return plant.CalcMassMatrix(ctx)


CONFIGS = [np.array(q) for q in ([0.3, 1.1, 0.0, -1.2], [-2.0, 0.4, 0.9, -2.1], [1.0, -0.7, -2.5, 0.8])]


def test_equal_omega_is_not_the_equal_pole_case():
    assert not POLES.is_equal
    assert ModalPoles.equal(OMEGA, 0.8).is_equal


@pytest.mark.parametrize("q", CONFIGS)
@pytest.mark.parametrize("payload", [0.0, 60.0])
def test_each_mode_gets_its_own_damping(q, payload):
    """On Drake's M with eigenpairs (λ_i, s_i), increasing λ: Kp s_i = λ_i ω² s_i and Kr s_i = 2 λ_i ζ_i ω s_i."""
    M = drake_mass_matrix(q, payload)
    lam, S = np.linalg.eigh(M)
    Kp, Kr = joint_gains(M, POLES)
    for i in range(4):
        np.testing.assert_allclose(Kp @ S[:, i], lam[i] * OMEGA**2 * S[:, i], atol=1e-9 * lam[-1] * OMEGA**2)
        np.testing.assert_allclose(Kr @ S[:, i], 2 * lam[i] * ZETAS[i] * OMEGA * S[:, i], atol=1e-9 * lam[-1] * OMEGA)
    np.testing.assert_allclose(joint_gains(M, POLES)[1], modal_gains(M, POLES)[1], rtol=1e-12, atol=0)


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


def test_a_slightly_indefinite_mass_matrix_is_refused():
    M = np.diag([2.0, 1.0, 0.5, -0.01])
    with pytest.raises(ValueError, match="positive definite"):
        modal_decomposition(M)
    with pytest.raises(ValueError, match="positive definite"):
        modal_decomposition(np.diag([2.0, 1.0, 0.5, 0.0]))


@pytest.mark.parametrize("bad", [0.0, -1.0, math.inf, math.nan])
def test_gain_inputs_refuse_zero_negative_and_non_finite(bad):
    """ω and ζ must be finite and > 0 on every entry point (0 is on the wrong side of the bound)."""
    from diagrams.control.modal import equal_pole_gains

    M = np.diag([4.0, 3.0, 2.0, 1.0])
    with pytest.raises(ValueError, match=r"omega_rad_s\[2\] must be finite and > 0 rad/s"):
        ModalPoles((1.0, 2.0, bad, 3.0), (1.0,) * 4)
    with pytest.raises(ValueError, match=r"zeta\[3\] must be finite and > 0"):
        ModalPoles((1.0,) * 4, (1.0, 1.0, 1.0, bad))
    with pytest.raises(ValueError, match=r"omega_rad_s must be finite and > 0 rad/s"):
        equal_pole_gains(M, bad, 1.0)
    with pytest.raises(ValueError, match=r"zeta must be finite and > 0"):
        equal_pole_gains(M, 1.0, bad)
    M_bad = M.copy()
    M_bad[1, 2] = bad if not math.isfinite(bad) else math.nan  # a non-finite entry in M
    with pytest.raises(ValueError, match="M must be finite"):
        equal_pole_gains(M_bad, 1.0)


def test_poles_are_stored_as_tuples_of_floats():
    p = ModalPoles(np.array([1, 2, 3, 4]), [0.5, 0.6, 0.7, 0.8])
    assert p.omega_rad_s == (1.0, 2.0, 3.0, 4.0) and p.zeta == (0.5, 0.6, 0.7, 0.8)
    assert all(type(x) is float for x in p.omega_rad_s + p.zeta)


def test_batched_modal_gains_equal_one_at_a_time(rng):
    """A batch (N, 4, 4) of mass matrices gives, item by item, S diag(λ ω²) Sᵀ from numpy's eigh."""
    from diagrams.control.modal import modal_gains

    A = rng.normal(size=(5, 4, 4))
    M = A @ np.swapaxes(A, -1, -2) + 0.5 * np.eye(4)
    poles = ModalPoles((1.0, 2.0, 3.0, 4.0), (0.5, 0.7, 0.9, 1.1))
    Kp, Kr = modal_gains(M, poles)
    for k in range(5):
        lam, S = np.linalg.eigh(M[k])
        np.testing.assert_allclose(Kp[k], S @ np.diag(lam * np.array([1.0, 4.0, 9.0, 16.0])) @ S.T, atol=1e-10 * lam.max() * 16)
        np.testing.assert_allclose(Kr[k], S @ np.diag(2 * lam * np.array([0.5, 1.4, 2.7, 4.4])) @ S.T, atol=1e-10 * lam.max() * 9)
    with pytest.raises(ValueError, match=r"need 4 modal poles for a 4x4 M, got 3"):
        modal_gains(M[0], ModalPoles((1.0,) * 3, (1.0,) * 3))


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


def test_bad_gain_vector_names_its_shape():
    with pytest.raises(ValueError, match=r"gain vector must have 2n² entries for n joints \(32 for 4, 98 for 7\), got shape \(31,\)"):
        gains_from_vector(np.zeros(31))
