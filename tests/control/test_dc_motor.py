"""The dc joint drive (issue 12, item 2 `motor.model: dc`).

The drive's torque response is compared with transfer functions that
python-control builds from the loop's parts (armature 1/(Ls + R), PI
controller, feedback), not from the simplified form the module states; the
rotor inertia with the hand derivation M + N² J_m I (mass matrix and
accelerations); the Fig. 4 run with the default drive with the ideal one.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput, Sine

from diagrams.control.dc_motor import (
    add_dc_drive,
    current_loop_gains,
    reflected_inertia_kg_m2,
    set_reflected_inertia,
    torque_transfer_functions,
)
from diagrams.control.loop_margins import loop_margins
from diagrams.arm.model import make_plant
from diagrams.config.scenario import DcMotorConfig
from diagrams.simulation.validation import load_scenario
from diagrams.simulation.diagram import build_diagram
from diagrams.simulation.run import simulate

N_JOINTS = 4


def _drive_response(config, torque_cmd, state_source, t_end, dt):
    builder = DiagramBuilder()
    cmd = builder.AddSystem(ConstantVectorSource(np.asarray(torque_cmd, float)))
    state = builder.AddSystem(state_source)
    out = add_dc_drive(builder, config, cmd.get_output_port(), state.get_output_port(0), N_JOINTS)
    log = LogVectorOutput(out, builder, dt)
    diagram = builder.Build()
    sim = Simulator(diagram)
    ApplySimulatorConfig(SimulatorConfig(integration_scheme="runge_kutta5", max_step_size=dt / 4, accuracy=1e-10), sim)
    sim.AdvanceTo(t_end)
    data = log.FindLog(sim.get_context())
    return data.sample_times(), data.data().T


@pytest.mark.parametrize(
    "config",
    [DcMotorConfig(), DcMotorConfig(inductance_H=5e-3, resistance_ohm=2.5, torque_constant_Nm_A=0.5, gear_ratio=50, current_bandwidth_hz=300)],
    ids=["defaults", "other"],
)
def test_the_torque_step_response_matches_python_control(config):
    """A step of τ* (θ̇ = 0): Drake's LinearSystem against control.step_response of C P / (1 + C P), within 1e-6 of the step."""
    tau = np.array([10.0, -50.0, 120.0, 200.0])
    t, y = _drive_response(config, tau, ConstantVectorSource(np.zeros(2 * N_JOINTS)), 8e-3, 2e-5)
    command, _ = torque_transfer_functions(config)
    _, step = ct.step_response(command, T=t)
    np.testing.assert_allclose(y, np.outer(step, tau), rtol=0, atol=1e-6 * np.abs(tau).max())
    # and it is the first-order lag the module states: 1 − e^{−ω_c t}
    wc = 2 * math.pi * config.current_bandwidth_hz
    np.testing.assert_allclose(step, 1 - np.exp(-wc * t), atol=1e-9)


def test_the_back_emf_response_matches_python_control():
    """θ̇ = A sin(w t) with τ* = 0: the torque against control.forced_response of −N² k_t k_e P / (1 + C P)."""
    config = DcMotorConfig()
    w = 2 * math.pi * 50.0
    amp = np.array([0.0, 0.0, 0.0, 0.0, 0.5, -1.0, 0.2, 2.0])  # θ: 0; θ̇: these amplitudes
    sine = Sine(amp, np.full(8, w), np.zeros(8))
    t, y = _drive_response(config, np.zeros(N_JOINTS), sine, 0.06, 2e-5)
    _, back_emf = torque_transfer_functions(config)
    u = np.sin(w * t)
    _, resp = ct.forced_response(back_emf, T=t, U=u)
    expected = np.outer(resp, amp[4:])
    scale = np.abs(expected).max()
    assert scale > 1e-3  # the back-EMF torque is there
    np.testing.assert_allclose(y, expected, rtol=0, atol=2e-4 * scale)


def test_the_simplified_transfer_functions():
    """The module's closed forms: τ/τ* = ω_c/(s + ω_c), τ/θ̇ = −N² k_t k_e s / ((L s + R)(s + ω_c))."""
    c = DcMotorConfig()
    command, back_emf = torque_transfer_functions(c)
    wc = 2 * math.pi * c.current_bandwidth_hz
    for f in (0.1, 10.0, 1e3, 1e5):
        s = 2j * math.pi * f
        assert complex(command(s)) == pytest.approx(wc / (s + wc), rel=1e-9)
        expected = -(c.gear_ratio**2) * c.torque_constant_Nm_A * c.back_emf_V_s_rad * s / ((c.inductance_H * s + c.resistance_ohm) * (s + wc))
        assert complex(back_emf(s)) == pytest.approx(expected, rel=1e-9)
    kp, ki = current_loop_gains(c)
    assert ki / kp == pytest.approx(c.resistance_ohm / c.inductance_H)


def test_margins_model_the_dc_drive_as_its_current_loop_lag():
    """With the PI zero on the armature pole the dc drive in the mode loop is ω_c/(s + ω_c), which
    diagrams.control.loop_margins models as a first-order drive at current_bandwidth_hz: its margins
    equal those of the loop built here from the drive's own transfer function."""
    c = DcMotorConfig(current_bandwidth_hz=5.0)  # slow, so that it matters
    omega, zeta = 2.4, 1.0
    command, _ = torque_transfer_functions(c)
    loop = ct.tf([2 * zeta * omega, omega**2], [1, 0, 0]) * command
    gm, pm, _, wpc, wgc, _ = ct.stability_margins(loop, returnall=False)
    ours = loop_margins(omega, zeta, drive_bandwidth_hz=c.current_bandwidth_hz)
    assert ours.phase_margin_deg == pytest.approx(pm, rel=1e-4)


def test_rotor_inertia_is_reflected_as_n_squared_jm():
    """M(θ) of the plant gains N² J_m on its diagonal, and θ̈ = (M + N² J_m I)⁻¹ τ (hand derivation)."""
    c = DcMotorConfig(gear_ratio=120.0, rotor_inertia_kg_m2=3e-4)
    assert reflected_inertia_kg_m2(c) == pytest.approx(120.0**2 * 3e-4)
    bare, geared = make_plant(), make_plant()
    set_reflected_inertia(geared, c)
    q = np.array([0.3, -0.5, 0.2, -1.0])
    tau = np.array([5.0, -3.0, 2.0, 1.0])
    out = []
    for plant in (bare, geared):
        ctx = plant.CreateDefaultContext()
        plant.SetPositions(ctx, q)
        plant.get_actuation_input_port().FixValue(ctx, tau)
        out.append((plant.CalcMassMatrix(ctx), plant.EvalTimeDerivatives(ctx).CopyToVector()[4:]))
    (M0, _), (M1, vdot) = out
    np.testing.assert_allclose(M1 - M0, 120.0**2 * 3e-4 * np.eye(4), atol=1e-12)
    np.testing.assert_allclose(vdot, np.linalg.solve(M0 + 120.0**2 * 3e-4 * np.eye(4), tau), rtol=1e-10)


@pytest.mark.parametrize("modelled", [True, False])
def test_the_scenario_gives_the_plant_and_the_controller_the_rotor_inertia(modelled):
    scenario = load_scenario("fig4", ["motor.model=dc", f"motor.dc.model_rotor_inertia={str(modelled).lower()}"])[1]
    arm = build_diagram(scenario)
    context = arm.create_context()
    q = arm.q_start
    Jr = reflected_inertia_kg_m2(scenario.motor.dc)
    bare = make_plant()
    bctx = bare.CreateDefaultContext()
    bare.SetPositions(bctx, q)
    M0 = bare.CalcMassMatrix(bctx)
    pctx = arm.plant.GetMyContextFromRoot(context)
    np.testing.assert_allclose(arm.plant.CalcMassMatrix(pctx) - M0, Jr * np.eye(4), atol=1e-12)
    upd = arm.gain_updater
    Mc = upd.mass_matrix(upd.GetMyContextFromRoot(context), q)
    np.testing.assert_allclose(Mc - M0, (Jr if modelled else 0.0) * np.eye(4), atol=1e-12)
    names = {s.get_name() for s in arm.diagram.GetSystems()}
    assert "dc_drives" in names


@pytest.mark.slow
def test_the_default_dc_drive_changes_the_fig4_tip_error_by_a_bounded_amount():
    """Fig. 4 with the default dc drive against the ideal drive.

    Measured (this machine): max tip error 19.615 mm ideal, 19.425 mm dc
    (−1.0 %); peak torque 3.615 Nm ideal, 3.715 Nm dc (+2.7 %).  Bounds: the
    tip error within 5 %, and the peak torque's increase no more than the
    torque the reflected inertia needs, N² J_m · max|θ̈|, plus 5 %.
    """
    ideal = simulate(load_scenario("fig4")[1])
    dc = simulate(load_scenario("fig4", ["motor.model=dc"])[1])
    e0, e1 = ideal.summary()["max_tip_error_m"], dc.summary()["max_tip_error_m"]
    assert abs(e1 / e0 - 1) <= 0.05, (e0, e1)
    p0, p1 = max(ideal.summary()["max_abs_torque_Nm"]), max(dc.summary()["max_abs_torque_Nm"])
    acc = np.abs(np.gradient(ideal.v, ideal.t, axis=0)).max()
    assert p1 - p0 <= 1.05 * reflected_inertia_kg_m2(DcMotorConfig()) * acc + 0.05 * p0, (p0, p1, acc)
    # the applied torque follows the command with the current loop's lag: within 1 %
    assert np.abs(dc.tau_applied - dc.tau).max() <= 0.01 * np.abs(dc.tau).max()
    assert dc.summary()["final_tip_error_m"] < 1e-6


def test_defaults_leave_the_paper_runs_unchanged():
    """No drive system, no sensor, no rotor inertia in the paper's scenarios; and spelling the defaults
    out gives the very same Fig. 4 numbers."""
    for name in ("fig4", "fig5", "fig6", "payload_T10"):
        scenario = load_scenario(name)[1]
        arm = build_diagram(scenario)
        names = {s.get_name() for s in arm.diagram.GetSystems()}
        assert not names & {"dc_drives", "dc_drive_inputs", "joint_sensor", "joint_drives", "controller_sampler"}
        ctx = arm.plant.GetMyContextFromRoot(arm.create_context())
        from pydrake.multibody.tree import JointActuatorIndex

        for i in range(arm.plant.num_actuators()):
            assert arm.plant.get_joint_actuator(JointActuatorIndex(i)).rotor_inertia(ctx) == 0.0
    a = simulate(load_scenario("fig4")[1]).summary()
    b = simulate(
        load_scenario("fig4", ["motor.model=none", "sensor.counts_per_rev=null", "sensor.angle_noise_std_rad=0", "motor.dc.gear_ratio=100"])[1]
    ).summary()
    for key in ("max_abs_torque_Nm", "max_tip_error_m", "final_tip_error_m", "final_joint_angles_rad", "integrator_steps"):
        assert a[key] == b[key], key


def test_check_dc_motor_names_the_field_and_keeps_the_closed_bounds():
    """Each range of DC_RANGES is closed: its ends are accepted (k_e = 0, N = 1, J_m = 0), beyond them refused in one line."""
    import dataclasses

    from diagrams.control.dc_motor import DC_RANGES, check_dc_motor

    for name, (lo, hi, _, _) in DC_RANGES.items():
        for ok in (lo, hi):
            check_dc_motor(dataclasses.replace(DcMotorConfig(), **{name: ok}))
        for bad in (lo - max(abs(lo), 1e-3) * 0.5, hi * 1.5, math.nan, math.inf):
            with pytest.raises(ValueError, match=rf"'motor\.dc\.{name}' must be in") as info:
                check_dc_motor(dataclasses.replace(DcMotorConfig(), **{name: bad}))
            assert "\n" not in str(info.value)
