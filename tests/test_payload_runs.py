"""Payload runs: the nominal run of eq. (16) carries no payload, and constant gains tuned with one.

Expected values are independent of the code under test: the scenarios each run
sees are recorded by a stand-in simulator, peak torques are compared with
plain ``simulate`` runs of the same scenarios, and the constant-gain poles are
the eigenvalues of the closed loop written out on Drake's mass matrix
(``CalcMassMatrix`` with the payload set on the plant).
"""

import dataclasses
import math

import numpy as np
import pytest

from diagrams.arm.model import make_plant, set_payload_mass
from diagrams.control.modal import ModalPoles
from diagrams.studies.payload_scaling import peak_torque_Nm, scale_for_payload, scaled_scenario
from diagrams.simulation.validation import load_scenario
from diagrams.simulation.run import simulate
from diagrams.control.workspace_poles import compare_controllers, nominal_configuration

POLES = ModalPoles.equal(2.4, 0.7)


def drake_M(q, payload_kg):
    plant = make_plant()
    ctx = plant.CreateDefaultContext()
    set_payload_mass(plant, ctx, payload_kg)
    plant.SetPositions(ctx, q)
    return plant.CalcMassMatrix(ctx)


def ordered(p):
    """Poles sorted by (real, imaginary part), rounded to 1e-6 so that repeated poles sort alike."""
    p = np.asarray(p)
    return p[np.lexsort((np.round(p.imag, 6), np.round(p.real, 6)))]


def hand_poles(omega, zeta, n=4):
    root = omega * np.sqrt(complex(zeta * zeta - 1))
    return ordered([-zeta * omega + root, -zeta * omega - root] * n)


def loop_poles(M_plant, Kp, Kr):
    A = np.block([[np.zeros((4, 4)), np.eye(4)], [-np.linalg.solve(M_plant, Kp), -np.linalg.solve(M_plant, Kr)]])
    return ordered(np.linalg.eigvals(A))


class _Result:
    def __init__(self, tau):
        self.tau = np.array([[tau, -tau / 2]])


def test_the_nominal_run_drops_the_scenarios_own_payload():
    """payload_T10 carries 100 kg; scaling it for 50 kg runs 0 kg, then 50 kg, then 50 kg at T′.
    Stand-in torque 2 + m/10 Nm at T = 10 s, ∝ 1/T²: T′ = 10 √(7/2) s exactly."""
    _, scenario = load_scenario("payload_T10")
    assert scenario.payload_mass_kg == 100.0
    seen = []

    def fake(s):
        seen.append((s.payload_mass_kg, s.duration_s, s.omega_rad_s))
        return _Result((2.0 + s.payload_mass_kg / 10.0) * (10.0 / s.duration_s) ** 2)

    res = scale_for_payload(scenario, 50.0, verify=True, simulate=fake)
    T2 = 10.0 * math.sqrt(7.0 / 2.0)
    assert [m for m, _, _ in seen] == [0.0, 50.0, 50.0]
    assert seen[0][1:] == (10.0, 2.4) and seen[1][1:] == (10.0, 2.4)
    assert seen[2][1] == pytest.approx(T2, rel=1e-14) and seen[2][2] == pytest.approx(24.0 / T2, rel=1e-14)
    assert res.peak_torque_nominal_Nm == 2.0 and res.peak_torque_payload_Nm == 7.0
    assert res.peak_torque_scaled_Nm == pytest.approx(2.0, rel=1e-14)
    assert res.scenario.payload_mass_kg == 50.0
    assert scenario.payload_mass_kg == 100.0  # the input is not modified


def test_nominal_and_payload_peaks_are_those_of_plain_runs():
    """With real simulations: the nominal peak of payload_T10 is fig4's (0 kg), and the payload
    peak is payload_T10's own (100 kg, modelled); the runs are deterministic, so 1e-12."""
    _, loaded = load_scenario("payload_T10")
    _, fig4 = load_scenario("fig4")
    runs = []

    def recording(s):
        runs.append(simulate(s))
        return runs[-1]

    res = scale_for_payload(loaded, 100.0, simulate=recording)
    assert res.peak_torque_nominal_Nm == pytest.approx(float(np.abs(simulate(fig4).tau).max()), rel=1e-12)
    assert res.peak_torque_payload_Nm == pytest.approx(float(np.abs(runs[1].tau).max()), rel=1e-12)
    assert res.peak_torque_payload_Nm > 3 * res.peak_torque_nominal_Nm


def test_a_pinned_sim_time_scales_with_the_duration():
    _, fig4 = load_scenario("fig4")
    s = scaled_scenario(dataclasses.replace(fig4, sim_time_s=25.0), 2.0)
    assert s.sim_time_s == 50.0 and s.duration_s == 2 * fig4.duration_s


def test_zero_nominal_torque_is_refused():
    _, fig4 = load_scenario("fig4")
    with pytest.raises(ValueError, match="nothing to scale against"):
        scale_for_payload(fig4, 10.0, simulate=lambda s: _Result(0.0))


def test_peak_torque_counts_negative_torques():
    assert peak_torque_Nm(_Result(4.0)) == 4.0
    assert peak_torque_Nm(type("R", (), {"tau": np.array([[1.0, -5.0]])})()) == 5.0


@pytest.mark.parametrize("payload", [0.0, 100.0])
def test_constant_gains_are_tuned_on_the_loaded_arm(payload):
    """compare_controllers with a payload: the constant gains are ω² M(q0), 2ζω M(q0) of the
    loaded arm, so at q0 their poles are the assigned ones; elsewhere they are the poles of the
    frozen gains on the loaded plant; the diagonal PD uses diag M(q0)."""
    q0 = nominal_configuration()
    qs = np.array([q0, [0.3, 1.1, 0.0, -1.2], [-2.0, 0.4, 0.9, -2.1]])
    out = compare_controllers(qs, POLES, q0, payload_mass_kg=payload)
    M0 = drake_M(q0, payload)
    w, z = 2.4, 0.7
    np.testing.assert_allclose(ordered(out["constant"][0]), hand_poles(w, z), atol=1e-8)
    for k, q in enumerate(qs):
        M = drake_M(q, payload)
        np.testing.assert_allclose(ordered(out["modal"][k]), hand_poles(w, z), atol=1e-8)
        np.testing.assert_allclose(ordered(out["constant"][k]), loop_poles(M, w * w * M0, 2 * z * w * M0), atol=1e-8)
        D0 = np.diag(np.diag(M0))
        np.testing.assert_allclose(ordered(out["diagonal"][k]), loop_poles(M, w * w * D0, 2 * z * w * D0), atol=1e-8)
    if payload:
        # and the payload matters: gains tuned on the empty arm would not place the loaded poles
        M0_empty = drake_M(q0, 0.0)
        wrong = loop_poles(M0, w * w * M0_empty, 2 * z * w * M0_empty)
        assert np.abs(wrong - hand_poles(w, z)).max() > 0.1


def test_batched_poles_with_the_payload_left_out_of_the_model():
    """Plant 100 kg, controller model 0 kg: the poles are those of ω² M_model, 2ζω M_model on
    M_plant (Drake, each with its payload); with the model right they are the assigned ones."""
    from diagrams.control.poles import batched_poles

    qs = np.array([[0.3, 1.1, 0.0, -1.2], [-2.0, 0.4, 0.9, -2.1]])
    w, z = 2.4, 0.7
    got = batched_poles(qs, POLES, payload_mass_kg=100.0, model_payload_mass_kg=0.0)
    right = batched_poles(qs, POLES, payload_mass_kg=100.0)
    for k, q in enumerate(qs):
        Mp, Mm = drake_M(q, 100.0), drake_M(q, 0.0)
        np.testing.assert_allclose(ordered(got[k]), loop_poles(Mp, w * w * Mm, 2 * z * w * Mm), atol=1e-8)
        np.testing.assert_allclose(ordered(right[k]), hand_poles(w, z), atol=1e-8)
