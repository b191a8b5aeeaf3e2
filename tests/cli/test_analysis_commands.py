"""Tests of :mod:`diagrams.cli.analysis_commands`.

Analysis subcommands of ``redundant-arm``: ``poles``, ``stiffness`` and ``margins``.
"""

import argparse
import json

import numpy as np
import pytest
from pydrake.multibody.tree import JacobianWrtVariable

from diagrams.arm.kinematics import forward_kinematics, inverse_kinematics
from diagrams.arm.model import make_plant, tip_frame
from diagrams.cli import analysis_commands, plan_commands
from diagrams.cli.arguments import UsageError
from diagrams.cli.parser import build_parser
from diagrams.cli.main import main
from diagrams.control.modal import ModalPoles
from diagrams.control.stiffness import cartesian_stiffness
import math
from diagrams.control import loop_margins as mg


# --------------------------------------------------------------------------- #
# The analysis subcommands: poles, stiffness, payload-scaling (tables, --json, one-line errors).
# --------------------------------------------------------------------------- #
def parser():
    return build_parser()


def run(argv, capsys):
    """Parse and run like diagrams.cli.main (its command modules): (exit status, stdout, stderr); ValueError → 2."""
    args = parser().parse_args(argv)
    module = plan_commands if args.command == "payload-scaling" else analysis_commands
    try:
        status = module.run(args)
    except ValueError as exc:
        print(f"redundant-arm {args.command}: error: {exc}", file=__import__("sys").stderr)
        status = 2
    out = capsys.readouterr()
    return status, out.out, out.err


@pytest.mark.parametrize(
    "module, command, function",
    [
        (analysis_commands, "poles", "cmd_poles"),
        (analysis_commands, "stiffness", "cmd_stiffness"),
        (analysis_commands, "margins", "cmd_margins"),
        (plan_commands, "plan", "cmd_plan"),
        (plan_commands, "payload-scaling", "cmd_payload_scaling"),
    ],
)
def test_each_command_module_runs_its_subcommands(monkeypatch, module, command, function):
    monkeypatch.setattr(module, function, lambda args: f"ran {args.command}")
    assert module.run(argparse.Namespace(command=command)) == f"ran {command}"


# --------------------------------------------------------------------------- #
# poles
# --------------------------------------------------------------------------- #
def test_poles_table(capsys):
    status, out, err = run(["poles", "--q", "0", "1", "0", "1"], capsys)
    assert status == 0 and err == ""
    assert "equal-pole, eq. (11)" in out and "max |error|" in out
    assert len([line for line in out.splitlines() if line.strip().startswith(("1 ", "2 ", "3 ", "4 "))]) == 8


def test_poles_json_equal_and_modal(capsys):
    """ζ = 0.7: every pole within 1e-8 of the assigned one, on both linearisation paths."""
    status, out, _ = run(["poles", "--q", "0.3", "1.0", "0.2", "-1.2", "--omega", "3", "--zeta", "0.7", "--json"], capsys)
    d = json.loads(out)
    assert status == 0 and d["max_error"] <= 1e-8 and d["max_error_diagram_linearization"] <= 1e-8
    assert all(abs(r["wn_rad_s"] - 3.0) <= 1e-8 and abs(r["zeta"] - 0.7) <= 1e-8 for r in d["poles"])
    status, out, _ = run(["poles", "--q", "0.3", "1.0", "0.2", "-1.2", "--modal-poles", "1", "0.5", "2", "0.6", "3", "0.7", "4", "0.8", "--json"], capsys)
    d = json.loads(out)
    assert d["gains"] == "modal, eq. (9)" and d["max_error"] <= 1e-8
    by_mode = {r["mode"]: (r["wn_rad_s"], r["zeta"]) for r in d["poles"]}
    np.testing.assert_allclose([by_mode[m] for m in (1, 2, 3, 4)], [(1, 0.5), (2, 0.6), (3, 0.7), (4, 0.8)], atol=1e-8)
    lam = [r["modal_inertia_kg_m2"] for r in d["poles"]]
    assert lam == sorted(lam)  # mode 1 has the smallest modal inertia


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--omega", "-1"], "--omega must be in [0.001, 1000] rad/s, got -1"),
        (["--zeta", "0"], "--zeta must be in [0.001, 100], got 0"),
        (["--modal-poles", "1", "2", "3"], "--modal-poles needs 8 numbers"),
        (["--omega", "2", "--modal-poles", "1", "1", "1", "1", "1", "1", "1", "1"], "either --omega/--zeta or --modal-poles"),
    ],
)
def test_poles_bad_values_are_one_line_errors(capsys, argv, message):
    status, out, err = run(["poles", "--q", "0", "1", "0", "1", *argv], capsys)
    assert status == 2 and out == ""
    assert message in err and err.count("\n") == 1


def test_non_numbers_are_rejected_by_the_parser():
    with pytest.raises(UsageError) as exc:
        parser().parse_args(["poles", "--q", "0", "1", "0", "nan"])
    assert str(exc.value) == "redundant-arm poles: error: argument --q: joint angle must be finite, got 'nan'"


# --------------------------------------------------------------------------- #
# stiffness
# --------------------------------------------------------------------------- #
def test_stiffness_json_matches_the_library(capsys):
    status, out, _ = run(["stiffness", "--tip", "-0.8", "1.0", "0.6", "--json"], capsys)
    d = json.loads(out)
    assert status == 0
    q = inverse_kinematics([-0.8, 1.0, 0.6], 0.0, -1, 1)
    np.testing.assert_allclose(d["q_rad"], q, rtol=1e-15)
    K = cartesian_stiffness(q, ModalPoles.equal(2.4))
    np.testing.assert_allclose(d["stiffness_N_per_m"], K, rtol=1e-12)
    k = np.linalg.eigvalsh(K)
    np.testing.assert_allclose(d["principal_stiffness_N_per_m"], k, rtol=1e-12)
    assert d["deflection_under_100N_m"]["most_compliant_direction"] == pytest.approx(100 / k[0], rel=1e-12)
    assert d["dcgain_check_max_abs_C_K_minus_I"] <= 1e-9


def test_stiffness_table_and_options(capsys):
    status, out, _ = run(["stiffness", "--tip", "0.6", "1.2", "-0.8", "--orbit-angle", "0.3", "--elbow", "+1", "--shoulder", "-1", "--omega", "4.8"], capsys)
    assert status == 0
    assert "elbow +1, shoulder -1" in out and "ω = 4.8 rad/s" in out and "python-control dcgain" in out


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--tip", "3", "0", "0"], "tip position [3.0, 0.0, 0.0] is at distance 3 m"),
        (["--tip", "0", "0", "1.5", "--orbit-angle", "1.5"], "orbit angle 1.5 rad is infeasible"),
        (["--tip", "0", "0", "2"], "is at a kinematic singularity"),
        (["--tip", "-0.8", "1", "0.6", "--omega", "0"], "--omega must be in [0.001, 1000] rad/s, got 0"),
    ],
)
def test_stiffness_bad_values_are_one_line_errors(capsys, argv, message):
    status, out, err = run(["stiffness", *argv], capsys)
    assert status == 2 and out == ""
    assert message in err and err.count("\n") == 1


def test_stiffness_bad_sign_is_rejected_by_the_parser():
    with pytest.raises(UsageError) as exc:
        parser().parse_args(["stiffness", "--tip", "0", "1", "0", "--elbow", "2"])
    assert str(exc.value) == "redundant-arm stiffness: error: argument --elbow: must be +1 or -1, got '2'"


# --------------------------------------------------------------------------- #
# payload-scaling
# --------------------------------------------------------------------------- #
SHORT = """
description: "a short manoeuvre for the CLI test"
duration_s: 4.0
sim_time_s: 6.0
omega_rad_s: 6.0
zeta: 1.0
"""


@pytest.mark.slow
def test_payload_scaling_json(capsys, tmp_path):
    """A 4 s version of fig4 (three runs, ~1 s): the scaled peak within 10 % of the nominal."""
    path = tmp_path / "short.yaml"
    path.write_text(SHORT)
    status, out, _ = run(["payload-scaling", "--scenario", str(path), "--payload", "50", "--json"], capsys)
    d = json.loads(out)
    assert status == 0 and d["scenario"] == "short" and d["payload_mass_kg"] == 50.0
    assert d["scaled_duration_s"] == pytest.approx(4.0 * np.sqrt(d["peak_torque_payload_Nm"] / d["peak_torque_nominal_Nm"]), rel=1e-12)
    assert abs(d["scaled_to_nominal_peak_ratio"] - 1) < 0.10


def test_payload_scaling_table(capsys, tmp_path, monkeypatch):
    """The table, with a stand-in simulator (the numbers are tested above and in test_payload)."""
    import diagrams.studies.payload_scaling

    class Result:
        def __init__(self, tau):
            self.tau = np.array([[tau]])

    monkeypatch.setattr(diagrams.studies.payload_scaling, "simulate_once", lambda s: Result((3.0 if s.payload_mass_kg == 0 else 12.0) * (10 / s.duration_s) ** 2))
    status, out, _ = run(["payload-scaling", "--payload", "100"], capsys)
    assert status == 0
    assert "scenario fig4, payload 100 kg" in out
    assert "T′/T = 2.0000; scaled peak / nominal peak = 1.0000" in out


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--payload", "0"], "payload mass must be in (0, 100] kg, got 0.0"),
        (["--payload", "150"], "payload mass must be in (0, 100] kg, got 150.0"),
        (["--payload", "10", "--scenario", "nope"], "unknown scenario 'nope'"),
    ],
)
def test_payload_scaling_bad_values_are_one_line_errors(capsys, argv, message):
    status, out, err = run(["payload-scaling", *argv], capsys)
    assert status == 2 and out == ""
    assert message in err and err.count("\n") == 1


def test_poles_json_modal_inertias_and_poles_by_hand(capsys):
    q = [0.3, 1.0, 0.2, -1.2]
    wz = [(1.0, 0.5), (2.0, 0.6), (2.0, 1.4), (4.0, 0.8)]
    assert main(["poles", "--q", *map(str, q), "--modal-poles", *[str(x) for p in wz for x in p], "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    plant = make_plant()
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q)
    lam = np.linalg.eigvalsh(plant.CalcMassMatrix(ctx))
    for r in d["poles"]:
        i = r["mode"] - 1
        w, z = wz[i]
        assert r["modal_inertia_kg_m2"] == pytest.approx(lam[i], rel=1e-10)
        root = w * np.sqrt(complex(z * z - 1))
        expected = {-z * w + root, -z * w - root}
        assigned = complex(*r["assigned"])
        closed = complex(*r["closed_loop"])
        assert min(abs(assigned - e) for e in expected) < 1e-12
        assert abs(closed - assigned) < 1e-8
    assert d["assigned_zeta"] == [z for _, z in wz] and d["assigned_omega_rad_s"] == [w for w, _ in wz]


@pytest.mark.parametrize("value", ["0", "2", "+0", "-2", "1.0"])
def test_a_branch_sign_other_than_plus_or_minus_one_is_refused_by_the_parser(capsys, value):
    from diagrams.cli.main import main

    assert main(["stiffness", "--tip", "0", "1", "0", "--elbow", value]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and f"must be +1 or -1, got '{value}'" in err[0]


# --------------------------------------------------------------------------- #
# The JSON of ``redundant-arm stiffness``, against Drake's plant and the eigen-relations.
#
# Expected values: K = ω² (J M⁻¹ Jᵀ)⁻¹ (eqs. 11, 13) with J and M from Drake's
# ``CalcJacobianTranslationalVelocity`` and ``CalcMassMatrix`` at the IK
# configuration, and the principal directions checked by what they must be (unit
# length, mutually orthogonal, K v = k v), read back from the printed JSON.
# Tolerance 1e-9 relative to the largest stiffness (K is inverted from a
# well-conditioned 3×3 compliance).
# --------------------------------------------------------------------------- #
def drake_stiffness(q, omega):
    plant = make_plant()
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q)
    J = plant.CalcJacobianTranslationalVelocity(
        ctx, JacobianWrtVariable.kV, tip_frame(plant), np.zeros(3), plant.world_frame(), plant.world_frame()
    )
    M = plant.CalcMassMatrix(ctx)
    return omega**2 * np.linalg.inv(J @ np.linalg.solve(M, J.T))


CASES = [
    (["--tip", "-0.8", "1.0", "0.6"], (-0.8, 1.0, 0.6), 0.0, -1, 1, 2.4),
    (["--tip", "0.6", "1.2", "-0.8", "--orbit-angle", "0.3", "--elbow", "+1", "--shoulder", "-1", "--omega", "4.8"], (0.6, 1.2, -0.8), 0.3, 1, -1, 4.8),
    (["--tip", "1.1", "-0.4", "0.9", "--orbit-angle", "-0.7", "--omega", "1.5"], (1.1, -0.4, 0.9), -0.7, -1, 1, 1.5),
]


@pytest.mark.parametrize("argv, tip, theta3, elbow, shoulder, omega", CASES)
def test_stiffness_json_is_drakes_and_its_directions_are_eigenvectors(capsys, argv, tip, theta3, elbow, shoulder, omega):
    assert main(["stiffness", *argv, "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    q = np.array(d["q_rad"])
    # the configuration: on the asked branch, θ3 as asked, tip where asked
    np.testing.assert_allclose(forward_kinematics(q), tip, atol=1e-12)
    assert q[2] == pytest.approx(theta3, abs=1e-15)
    assert np.sign(q[3]) == elbow
    np.testing.assert_allclose(q, inverse_kinematics(tip, theta3, elbow, shoulder), atol=1e-12)
    K_expected = drake_stiffness(q, omega)
    K = np.array(d["stiffness_N_per_m"])
    scale = np.abs(K_expected).max()
    np.testing.assert_allclose(K, K_expected, atol=1e-9 * scale)
    k = np.array(d["principal_stiffness_N_per_m"])
    V = np.array(d["principal_directions"])  # one direction per row, matching k
    assert V.shape == (3, 3) and k.shape == (3,)
    assert np.all(np.diff(k) > 0)
    np.testing.assert_allclose(k, np.linalg.eigvalsh(K_expected), atol=1e-9 * scale)
    np.testing.assert_allclose(np.linalg.norm(V, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(V @ V.T, np.eye(3), atol=1e-12)
    for ki, vi in zip(k, V):
        np.testing.assert_allclose(K_expected @ vi, ki * vi, atol=1e-9 * scale)
    defl = d["deflection_under_100N_m"]
    assert defl["stiffest_direction"] == pytest.approx(100.0 / k.max(), rel=1e-12)
    assert defl["most_compliant_direction"] == pytest.approx(100.0 / k.min(), rel=1e-12)
    # the deflection along the most compliant direction under 100 N along it: K⁻¹ F
    np.testing.assert_allclose(np.linalg.solve(K_expected, 100.0 * V[0]), defl["most_compliant_direction"] * V[0], atol=1e-8 * defl["most_compliant_direction"])
    assert d["omega_rad_s"] == omega and d["elbow"] == elbow and d["shoulder"] == shoulder


def test_the_stiffness_table_prints_the_principal_directions(capsys):
    """The table's rows: k, then the unit direction, as in the JSON."""
    argv = ["stiffness", "--tip", "1.1", "-0.4", "0.9", "--orbit-angle", "-0.7"]
    assert main([*argv, "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert main(argv) == 0
    out = capsys.readouterr().out
    for k, v in zip(d["principal_stiffness_N_per_m"], d["principal_directions"]):
        line = next(line for line in out.splitlines() if f"{k:27.4f}" in line)
        assert f"[{v[0]:+.4f} {v[1]:+.4f} {v[2]:+.4f}]" in line
        assert f"{100.0 / k:8.4f} m" in line


# --------------------------------------------------------------------------- #
# margins: per-mode loop margins (issue 12, item 5)
# --------------------------------------------------------------------------- #
def hand_crossover(w, z):
    return math.sqrt(2 * z * z * w * w + w * w * math.sqrt(4 * z**4 + 1))


def hand_pm_rad(w, z):
    return math.atan(2 * z * hand_crossover(w, z) / w)


def _run(argv, capsys):
    status = main(argv)
    out = capsys.readouterr()
    return status, out.out, out.err


def test_cli_json_keys_and_values(capsys):
    status, out, err = _run(
        ["margins", "--omega", "34", "--drive-bandwidth-hz", "20", "--delay-s", "0.002", "--rate-hz", "1000", "--json"], capsys
    )
    assert status == 0, err
    d = json.loads(out)
    assert {"drive_bandwidth_hz", "delay_s", "rate_hz", "pade_order", "modes", "stable"} <= set(d)
    assert len(d["modes"]) == 4
    keys = {
        "mode", "omega_rad_s", "zeta", "gain_margin", "gain_margin_dB", "phase_margin_deg", "crossover_rad_s",
        "phase_crossover_rad_s", "delay_margin_s", "stable", "critical_delay_s", "critical_drive_bandwidth_hz",
        "first_unstable_delay_samples",
    }  # fmt: skip
    for r in d["modes"]:
        assert keys <= set(r)
    r = d["modes"][0]
    m = mg.loop_margins(34.0, 1.0, 20.0, 0.002, 1000.0)
    assert r["phase_margin_deg"] == pytest.approx(m.phase_margin_deg, rel=1e-12)
    # the delay margin left over plus the delay already in the loop is the critical delay
    assert r["delay_margin_s"] + 0.002 == pytest.approx(r["critical_delay_s"], rel=1e-3)
    assert r["first_unstable_delay_samples"] == math.floor(r["critical_delay_s"] * 1000) + 1
    assert not mg.closed_loop_stable(34.0, 1.0, 20.0, r["first_unstable_delay_samples"] / 1000, 1000.0)
    assert mg.closed_loop_stable(34.0, 1.0, 20.0, (r["first_unstable_delay_samples"] - 1) / 1000, 1000.0)


def test_cli_modal_poles_give_one_row_per_mode(capsys):
    status, out, err = _run(["margins", "--modal-poles", "1", "1", "2", "1", "4", "0.7", "8", "1", "--json"], capsys)
    assert status == 0, err
    rows = json.loads(out)["modes"]
    assert [r["omega_rad_s"] for r in rows] == [1, 2, 4, 8]
    for r in rows:
        assert r["critical_delay_s"] == pytest.approx(hand_pm_rad(r["omega_rad_s"], r["zeta"]) / hand_crossover(r["omega_rad_s"], r["zeta"]))
        assert r["gain_margin"] is None  # infinite
    status, out, _ = _run(["margins", "--modal-poles", "1", "1", "2", "1", "4", "0.7", "8", "1"], capsys)
    assert status == 0 and "τ_crit" in out and len([ln for ln in out.splitlines() if ln.strip()[:1].isdigit()]) == 4


@pytest.mark.parametrize(
    "argv",
    [
        ["--delay-s", "-1"],
        ["--delay-s", "nan"],
        ["--rate-hz", "0"],
        ["--drive-bandwidth-hz", "inf"],
        ["--omega", "0"],
        ["--zeta", "1e9"],
        ["--modal-poles", "1", "1", "2"],
        ["--omega", "2", "--modal-poles", "1", "1", "2", "1", "3", "1", "4", "1"],
        ["--pade-order", "2.5"],
        ["--pade-order", "0"],
    ],
)
def test_cli_bad_input_exits_2_with_one_line(argv, capsys):
    status, out, err = _run(["margins", *argv], capsys)
    assert status == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and "error" in err


def _rows(out):
    return [ln.split() for ln in out.splitlines() if ln.strip()[:1].isdigit()]


def test_cli_a_long_delay_prints_the_unwrapped_phase_margin_and_no_gain_margin(capsys):
    """--delay-s 1: PM = atan(2ζω_c/ω) − ω_c τ = −206.67° (hand), GM none, stable NO: nothing contradicts."""
    status, out, err = _run(["margins", "--delay-s", "1"], capsys)
    assert status == 0, err
    pm = math.degrees(hand_pm_rad(2.4, 1.0) - hand_crossover(2.4, 1.0) * 1.0)
    for r in _rows(out):
        assert r[3] == "none" and float(r[4]) == pytest.approx(pm, abs=0.006) and r[-1] == "NO"
    status, out, _ = _run(["margins", "--delay-s", "1", "--json"], capsys)
    for r in json.loads(out)["modes"]:
        assert r["gain_margin"] is None and r["phase_margin_deg"] == pytest.approx(pm, rel=1e-9) and r["stable"] is False


@pytest.mark.parametrize(
    "argv",
    [
        ["--omega", "100", "--rate-hz", "1"],
        ["--omega", "1000", "--rate-hz", "0.01"],
        ["--omega", "2.4", "--rate-hz", "0.01", "--delay-s", "10"],
        ["--omega", "100", "--zeta", "0.7", "--rate-hz", "100", "--delay-s", "0.003"],
        ["--omega", "0.1", "--zeta", "10", "--rate-hz", "1"],
    ],
)
def test_cli_a_sampled_loop_without_margins_prints_none(argv, capsys):
    """No gain crossover below the Nyquist frequency (or one on −180°): 'none' in the table, null in JSON, no traceback."""
    status, out, err = _run(["margins", *argv], capsys)
    assert status == 0, err
    for r in _rows(out):
        assert r[-1] == "NO" and r[3] == "none"
        assert r[4] == "none" or float(r[4]) <= 0
    assert "first unstable whole-sample delay: 0, 0, 0, 0 samples" in out or "--delay-s" in argv
    status, out, _ = _run(["margins", *argv, "--json"], capsys)
    for r in json.loads(out)["modes"]:
        assert r["stable"] is False and r["gain_margin"] is None and r["delay_margin_s"] == 0
        assert r["phase_margin_deg"] is None or r["phase_margin_deg"] <= 0


def test_cli_a_stable_loop_prints_inf_gain_margin_and_its_positive_margins(capsys):
    status, out, err = _run(["margins", "--zeta", "0.7"], capsys)
    assert status == 0, err
    for r in _rows(out):
        assert r[3] == "inf" and float(r[4]) == pytest.approx(math.degrees(hand_pm_rad(2.4, 0.7)), abs=0.006) and r[-1] == "yes"


def test_cli_json_is_strict_json_when_the_pade_loop_never_goes_unstable(capsys):
    """ω = 0.001 rad/s: the exact critical delay, 39.6 s (hand: PM/ω_c), lies beyond the 10 s searched with Padé,
    whose answer is 'never' (null), not Infinity, so the JSON parses with a strict parser."""
    status, out, err = _run(["margins", "--omega", "0.001", "--zeta", "0.1", "--drive-bandwidth-hz", "0.001", "--delay-s", "1e-6", "--json"], capsys)
    assert status == 0, err
    d = json.loads(out, parse_constant=lambda c: pytest.fail(f"non-JSON constant {c}"))
    r = d["modes"][0]
    assert r["critical_delay_pade_s"] is None and r["critical_delay_s"] > 10.0 and r["stable"] is True
