"""The numbers the ``ik`` and ``poles`` subcommands print, against hand derivations and Drake.

* ``ik``: the feasible orbit interval at p = (0.3, 0.2, 1.0) m by hand (L1 = L2 = 1):
  r² = 1.13, cos θ4 = (1.13 − 2)/2 = −0.435, so |sin θ3| ≤ ρ/|s4| with
  ρ = √0.13; every solution has θ3 as asked and reaches p (rotation matrices);
  the table prints the JSON's angles in degrees to its 3 decimals.
* ``poles``: the modal inertias are the eigenvalues of Drake's M(q), and the
  closed-loop poles are −ζω ± ω√(ζ² − 1) of each mode, written out (1e-8).
"""

import json
import math

import numpy as np
import pytest

from diagrams.cli.main import main
from diagrams.arm.model import make_plant

TIP = (0.3, 0.2, 1.0)


def Rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def Ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def fk_rot(q):
    z = np.array([0.0, 0.0, 1.0])
    return Rz(q[0]) @ Ry(q[1]) @ (z + Rz(q[2]) @ Ry(q[3]) @ z)


@pytest.mark.parametrize("theta3", [0.2, -0.35, math.pi - 0.1])
def test_ik_json_by_hand(capsys, theta3):
    assert main(["ik", "--tip", *map(str, TIP), "--orbit-angle", repr(theta3), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    alpha = math.asin(math.sqrt(0.13) / math.sqrt(1 - 0.435**2))
    assert d["complete_orbit"] is False
    # |θ3| ≤ α or |θ3 − π| ≤ α, reported inside (−π, π]: the second interval is split at ±π
    np.testing.assert_allclose(
        d["feasible_orbit_intervals_rad"], [(-math.pi, -math.pi + alpha), (-alpha, alpha), (math.pi - alpha, math.pi)], atol=1e-12
    )
    assert {(s["elbow"], s["shoulder"]) for s in d["solutions"]} == {(1, 1), (1, -1), (-1, 1), (-1, -1)}
    for s in d["solutions"]:
        q = np.array(s["q_rad"])
        assert q[2] == pytest.approx(theta3, abs=1e-15)
        assert np.sign(q[3]) == s["elbow"]
        assert abs(q[3]) == pytest.approx(math.acos(-0.435), abs=1e-12)
        np.testing.assert_allclose(fk_rot(q), TIP, atol=1e-12)
        assert s["fk_error_m"] < 1e-12


def test_ik_table_prints_the_json_in_degrees(capsys):
    argv = ["ik", "--tip", *map(str, TIP), "--orbit-angle", "0.2"]
    assert main([*argv, "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert main(argv) == 0
    out = capsys.readouterr().out
    for s in d["solutions"]:
        text = f"{s['elbow']:+5d} {s['shoulder']:+8d}   " + " ".join(f"{x:8.3f}" for x in np.degrees(s["q_rad"]))
        assert text in out


def test_ik_infeasible_orbit_angle_is_refused(capsys):
    assert main(["ik", "--tip", *map(str, TIP), "--orbit-angle", "1.0"]) == 2
    err = capsys.readouterr().err
    assert "orbit angle 1 rad is infeasible" in err and len(err.strip().splitlines()) == 1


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
