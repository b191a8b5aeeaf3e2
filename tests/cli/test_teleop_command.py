"""Tests of :mod:`diagrams.cli.teleop_command`.

``redundant-arm teleop``: drive the arm from sliders in Meshcat (:mod:`diagrams.apps.teleoperation`).
"""

from __future__ import annotations

import re

import pytest

from diagrams.cli.main import main


def test_teleop_cli_prints_the_url_and_ends(capsys, monkeypatch):
    import sys

    monkeypatch.setattr(sys, "stdin", None)  # no terminal
    assert main(["teleop", "--arm", "full", "--duration", "0.2"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"Meshcat teleop of the full arm at http://\S+:\d+", out), out
    assert "server closes when this command ends" in out and "ended after 0.2 s" in out
    assert "following: orbit angle 0 rad" in out  # the status line of the first step


@pytest.mark.parametrize("argv, text", [
    (["teleop", "--arm", "left"], "invalid choice: 'left'"),
    (["teleop", "--duration", "-1"], "--duration must be in [0, 86400] s, got '-1'"),
    (["teleop", "--duration", "nan"], "--duration must be finite, got 'nan'"),
])  # fmt: skip
def test_teleop_cli_bad_input(argv, text, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and text in err[0], err
