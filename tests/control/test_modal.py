"""Per-mode poles with one ω and different ζ: each mode gets its own damping.

With every ω equal, a controller that takes the eq. (11) fast path whenever the
frequencies agree (ignoring ζ), or that uses the first ζ for every mode, still
passes every equal-pole test.  Here the expected values are independent of
diagrams.control.modal: the mass matrix is Drake's (``CalcMassMatrix``), its
eigenvectors come from numpy, and the poles −ζω ± ω√(ζ² − 1) are written out.

Tolerances: ζ ≠ 1 everywhere, so the poles are simple and python-control
locates them to ~1e-12; 1e-8 absolute.
"""

import math

import numpy as np
import pytest

from diagrams.arm.model import make_plant, set_payload_mass
from diagrams.control.modal import ModalPoles, joint_gains, modal_gains
from diagrams.control.poles import closed_loop, closed_loop_poles
from diagrams.simulation.held_pose import linearize_closed_loop_diagram
from diagrams.simulation.validation import load_scenario
from diagrams.simulation.diagram import build_diagram
from diagrams.control.modal import scenario_poles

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


@pytest.mark.parametrize("q", CONFIGS)
def test_closed_loop_poles_are_the_hand_poles(q):
    """Drake's linearised plant closed with python-control: the 8 poles, two per mode."""
    report = closed_loop_poles(q, POLES)
    np.testing.assert_allclose(np.sort_complex(report.poles), hand_poles((OMEGA,) * 4, ZETAS), atol=1e-8)
    # control.damp's ζ: each assigned ζ appears (twice for an underdamped pair)
    for z in ZETAS:
        if z < 1:
            assert np.sum(np.isclose(report.zeta, z, atol=1e-8)) == 2


def test_one_diagram_linearisation_gives_the_hand_poles():
    q = CONFIGS[1]
    p = np.linalg.eigvals(linearize_closed_loop_diagram(q, POLES).A)
    np.testing.assert_allclose(np.sort_complex(p), hand_poles((OMEGA,) * 4, ZETAS), atol=1e-8)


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


def test_scenario_modal_poles_reach_the_gain_updater():
    """A scenario with per-mode ζ: the GainUpdater's initial gains give the hand poles on Drake's M."""
    text_poles = "[" + ",".join(f"{{omega_rad_s: {OMEGA}, zeta: {z}}}" for z in ZETAS) + "]"
    _, scenario = load_scenario("fig4", [f"modal_poles={text_poles}"])
    assert scenario_poles(scenario).zeta == ZETAS
    arm = build_diagram(scenario)
    ctx = arm.create_context()
    upd_ctx = arm.gain_updater.GetMyContextFromRoot(ctx)
    g = arm.gain_updater.compute_gains(upd_ctx, arm.q_start)
    Kp, Kr = g.reshape(4, 8)[:, :4], g.reshape(4, 8)[:, 4:]
    M = drake_mass_matrix(arm.q_start)
    A = np.block([[np.zeros((4, 4)), np.eye(4)], [-np.linalg.solve(M, Kp), -np.linalg.solve(M, Kr)]])
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(A)), hand_poles((OMEGA,) * 4, ZETAS), atol=1e-8)
