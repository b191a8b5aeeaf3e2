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


def _fig4():
    from diagrams.config.scenario import read_scenario_source
    from diagrams.simulation.validation import scenario_from_yaml

    source, text = read_scenario_source("fig4")
    return source, scenario_from_yaml(text, ["zeta=0.9", "omega_rad_s=3"])


def test_provenance_records_what_it_is_given_in_order():
    import datetime
    import re

    from diagrams.outputs.provenance import provenance

    source, scenario = _fig4()
    before = datetime.datetime.now(datetime.timezone.utc).replace(microsecond=0)
    rec = provenance(scenario, source, ["zeta=0.9", "omega_rad_s=3"], argv=["redundant-arm", "simulate", "--set", "zeta=0.9"])
    after = datetime.datetime.now(datetime.timezone.utc)
    assert set(rec) == {"scenario", "scenario_source", "overrides", "versions", "command_line", "finished_utc"}
    assert rec["overrides"] == ["zeta=0.9", "omega_rad_s=3"]  # in the order given, not sorted
    assert rec["command_line"] == ["redundant-arm", "simulate", "--set", "zeta=0.9"]
    assert rec["scenario_source"] == {"kind": "shipped", "location": "fig4"}
    assert rec["scenario"]["zeta"] == 0.9 and rec["scenario"]["omega_rad_s"] == 3.0
    # UTC, to the second, with its offset: "2026-01-01T12:00:00+00:00"
    assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\+00:00", rec["finished_utc"]), rec["finished_utc"]
    t = datetime.datetime.fromisoformat(rec["finished_utc"])
    assert before <= t <= after


def test_provenance_without_argv_records_sys_argv(monkeypatch):
    import sys

    from diagrams.outputs.provenance import provenance

    source, scenario = _fig4()
    monkeypatch.setattr(sys, "argv", ["prog", "x"])
    assert provenance(scenario, source, [])["command_line"] == ["prog", "x"]


def test_versions_names_every_package_and_null_for_a_missing_one(monkeypatch):
    import sys
    from importlib import metadata

    from diagrams.outputs import provenance as prov

    real = metadata.version

    def version(name):
        if name == "matplotlib":
            raise metadata.PackageNotFoundError(name)
        return real(name)

    monkeypatch.setattr(prov.metadata, "version", version)
    v = prov.versions()
    assert v["python"] == ".".join(map(str, sys.version_info[:3]))
    assert set(v) == {"python", "redundant-arm", "drake", "numpy", "control", "matplotlib"}
    assert v["matplotlib"] is None and v["numpy"] == np.__version__
