"""Tests of :mod:`diagrams.outputs.provenance`.

Provenance: what produced a run's files, recorded in its ``summary.json``.
"""

from __future__ import annotations

import json

import numpy as np


def test_summary_records_provenance(tmp_path):
    from importlib import metadata

    from diagrams.cli.main import main

    scenario_file = tmp_path / "mine.yaml"
    scenario_file.write_text("duration_s: 1.0\nomega_rad_s: 3.0\n")
    assert main(["simulate", "--scenario", str(scenario_file), "--set", "zeta=0.9", "--quiet", "--no-plots", "--output", str(tmp_path / "o")]) == 0
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["scenario_source"] == {"kind": "file", "location": str(scenario_file.resolve())}
    assert s["scenario"]["omega_rad_s"] == 3.0 and s["scenario"]["zeta"] == 0.9 and s["overrides"] == ["zeta=0.9"]
    assert s["versions"]["drake"] == metadata.version("drake") and s["versions"]["numpy"] == np.__version__
    assert s["versions"]["control"] == metadata.version("control")
    from diagrams.simulation.validation import scenario_from_yaml
    from pydrake.common.yaml import yaml_dump

    # the recorded scenario reproduces the run
    again = scenario_from_yaml(yaml_dump(s["scenario"]))
    assert again.omega_rad_s == 3.0 and again.zeta == 0.9 and again.duration_s == 1.0
