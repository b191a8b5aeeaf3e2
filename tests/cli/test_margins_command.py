"""Tests of :mod:`diagrams.cli.margins_command`.

The ``redundant-arm margins`` subcommand: per-mode loop margins (issue 12, item 5).
"""

import json
import math

import pytest

from diagrams.cli.main import main
from diagrams.control import loop_margins as mg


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
