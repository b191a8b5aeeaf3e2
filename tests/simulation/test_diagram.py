"""The assembled diagram: structure, closed-loop dynamics, and the zero-order hold on the gains."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.primitives import LogVectorOutput

from diagrams.arm.parameters import EFFORT_LIMIT_NM
from diagrams.arm.dynamics import mass_matrix
from diagrams.arm.kinematics import inverse_kinematics
from diagrams.control.modal import equal_pole_gains, gains_from_vector, gains_to_vector
from diagrams.simulation.validation import scenario_from_yaml
from diagrams.simulation.diagram import build_diagram
from diagrams.simulation.run import simulate
from diagrams.planning.trajectory import quintic_tip_path
from diagrams.planning.joint_paths import orbit_angle_rates, unwrap_to

SHORT = """
start: [-0.8, 1.0, 0.6]
goal: [0.6, 1.2, -0.8]
duration_s: 10.0
allow_truncated_run: true  # these tests look at the first seconds of the path only
"""


def _scenario(extra="", sim_time_s=3.0):
    return scenario_from_yaml(SHORT + f"sim_time_s: {sim_time_s}\n" + extra)


def test_diagram_structure_orbit_angle():
    arm = build_diagram(_scenario(), reference="leafsystem")
    names = {s.get_name() for s in arm.diagram.GetSystems()}
    assert {"plant", "quintic_source", "orbit_angle_reference", "gain_updater", "modal_controller"} <= names
    ctx = arm.create_context()
    assert ctx.num_continuous_states() == 8  # the plant's [q; v]
    # reference unwrap anchor (1 group) + gain updater (gains, bookkeeping) + run monitor (maxima);
    # no hold: the torque just after each update is in the updater's log
    assert ctx.num_discrete_state_groups() == 4
    assert ctx.num_abstract_states() == 1  # the gain updater's log: each update's time and the torque just after it
    assert arm.controller_plant is not arm.plant


def test_diagram_structure_pseudo_inverse():
    arm = build_diagram(_scenario("redundancy: {scheme: pseudo_inverse}\n"), reference="leafsystem")
    names = {s.get_name() for s in arm.diagram.GetSystems()}
    assert "resolved_rate_reference" in names
    ctx = arm.create_context()
    assert ctx.num_continuous_states() == 12  # plant 8 + θ_d 4
    assert ctx.num_discrete_state_groups() == 3  # gain updater (2) + run monitor (1)


def _coriolis_from_closed_form(q, v, payload, h=1e-6):
    """C(q, v) v = Ṁ v − ½ ∂(vᵀ M v)/∂q, by central differences of the closed-form M."""
    dM = np.array([(mass_matrix(q + h * e, payload) - mass_matrix(q - h * e, payload)) / (2 * h) for e in np.eye(4)])
    Mdot = np.einsum("k,kij->ij", v, dM)
    grad = np.einsum("i,kij,j->k", v, dM, v)
    return Mdot @ v - 0.5 * grad


@pytest.mark.parametrize("payload, modelled", [(0.0, True), (60.0, True), (60.0, False)])
def test_closed_loop_derivatives_are_Minv_tau_minus_Cv(payload, modelled, rng):
    """q̈ = M⁻¹(sat(τ) − C(q, v) v), sat = the plant's 200 Nm effort limit.

    The perturbed state gives |τ| up to ~270 Nm in the modelled-payload case, so
    that case also checks that the plant saturates exactly at the limit.
    """
    s = _scenario(f"payload_mass_kg: {payload}\nmodel_payload: {str(modelled).lower()}\n")
    arm = build_diagram(s)
    ctx = arm.create_context()
    Simulator(arm.diagram, ctx).Initialize()  # runs the t = 0 gain update
    q0 = arm.q_start
    Kp, Kr = gains_from_vector(arm.gain_updater.GetOutputPort("gains").Eval(arm.gain_updater.GetMyContextFromRoot(ctx)))
    M0 = mass_matrix(q0, payload if modelled else 0.0)
    np.testing.assert_allclose(Kp, 2.4**2 * M0, rtol=0, atol=1e-12 * np.abs(Kp).max())  # eq. (11) at q(0)

    t = 2.7
    q = q0 + rng.normal(scale=0.05, size=4)
    v = rng.normal(scale=0.1, size=4)
    ctx.SetTime(t)
    pc = arm.plant.GetMyMutableContextFromRoot(ctx)
    arm.plant.SetPositions(pc, q)
    arm.plant.SetVelocities(pc, v)

    # the reference at t, in closed form
    p_d, v_d, _ = quintic_tip_path(t, s.start, s.goal, s.duration_s)
    q_d = unwrap_to(inverse_kinematics(p_d, 0.0, -1, 1), q0)
    qdot_d = orbit_angle_rates(q_d, v_d)
    tau = -Kp @ (q - q_d) - Kr @ (v - qdot_d)  # eq. (9)
    np.testing.assert_allclose(arm.controller.get_output_port().Eval(arm.controller.GetMyContextFromRoot(ctx)), tau, rtol=1e-9, atol=1e-12)

    M = mass_matrix(q, payload)
    Cv_drake = arm.plant.CalcBiasTerm(pc)
    Cv_fd = _coriolis_from_closed_form(q, v, payload)
    np.testing.assert_allclose(Cv_drake, Cv_fd, rtol=0, atol=1e-6 * max(1.0, np.abs(Cv_drake).max()))
    xdot = arm.diagram.EvalTimeDerivatives(ctx).CopyToVector()
    plant_xdot = xdot[:8]  # the plant is the first continuous-state owner
    np.testing.assert_allclose(plant_xdot[:4], v, atol=1e-15)
    expected = np.linalg.solve(M, np.clip(tau, -EFFORT_LIMIT_NM, EFFORT_LIMIT_NM) - Cv_drake)
    np.testing.assert_allclose(plant_xdot[4:], expected, rtol=1e-9, atol=1e-12)


# --------------------------------------------------------------------------- #
# The zero-order hold
# --------------------------------------------------------------------------- #
@pytest.mark.parametrize("sim_time, period", [(3.0, 0.25), (3.1, 0.25), (1.0, 0.3), (2.0, 0.1)])
def test_periodic_update_count(sim_time, period):
    s = _scenario(f"gain_update: {{mode: periodic, period_s: {period}}}\n", sim_time_s=sim_time)
    res = simulate(s, chunks=1)
    expected = math.floor(sim_time / period + 1e-9) + 1  # t = 0, period, 2 period, ... <= sim_time
    assert res.gain_updates == expected
    np.testing.assert_allclose(res.gain_update_times, np.arange(expected) * period, atol=1e-9)


def test_gains_are_held_between_updates():
    s = _scenario("gain_update: {mode: periodic, period_s: 0.25}\nlog_period_s: 0.005\n")
    res = simulate(s, chunks=1, log_gains=True)
    t, G, q = res.t, res.gains, res.q
    updates = np.arange(0.0, s.sim_time + 1e-9, 0.25)
    for k, t_k in enumerate(updates):
        # samples strictly after this update and at or before the next one
        t_next = updates[k + 1] if k + 1 < len(updates) else np.inf
        sel = (t > t_k + 1e-9) & (t <= t_next + 1e-9)
        if not sel.any():
            continue
        block = G[sel]
        np.testing.assert_array_equal(block, np.broadcast_to(block[0], block.shape))  # constant: a hold
        # ... equal to eq. (11) from the measured q at the update instant
        i_k = int(np.argmin(np.abs(t - t_k)))
        expected = gains_to_vector(*equal_pole_gains(mass_matrix(q[i_k]), 2.4, 1.0))
        np.testing.assert_allclose(block[0], expected, rtol=0, atol=1e-9 * np.abs(expected).max())
    # and the held gains do change from one update to the next (the arm moves)
    assert np.abs(np.diff(G, axis=0)).max() > 1e-3


def test_pitch_angle_mode_updates_by_the_5_degree_rule():
    """Replay the rule on the logged pitch angles: an update at a check instant iff
    θ2 or θ4 has moved ≥ 5° since the previous update."""
    check = 0.01
    # 10 s: long enough for the pitch joints to sweep many 5° steps
    s = _scenario(f"gain_update: {{mode: pitch_angle, threshold_deg: 5.0, check_period_s: {check}}}\nlog_period_s: {check}\n", 10.0)
    res = simulate(s, chunks=1)
    times = res.gain_update_times
    assert res.gain_updates == len(times) >= 5
    assert times[0] == 0.0
    # replay at the check instants (log samples are at the same instants)
    thr = math.radians(5.0)
    last = res.q[0, [1, 3]]
    replay = [0.0]
    for tk, qk in zip(res.t[1:], res.q[1:]):
        if np.max(np.abs(qk[[1, 3]] - last)) >= thr:
            replay.append(tk)
            last = qk[[1, 3]]
    np.testing.assert_allclose(times, replay, atol=1e-9)


def test_continuous_mode_counts_gain_evaluations():
    s = _scenario("gain_update: {mode: continuous}\n")
    res = simulate(s, chunks=1)
    assert len(res.gain_update_times) == 0
    assert res.gain_updates > res.integrator_steps  # at least one evaluation per step
