"""Provenance: what produced a run's files, recorded in its ``summary.json``."""

from __future__ import annotations

import datetime
import platform
import sys
from importlib import metadata
from diagrams.config.scenario import scenario_to_yaml

__all__ = ["provenance", "versions"]

_PACKAGES = ("redundant-arm", "drake", "numpy", "control", "matplotlib")


def versions() -> dict:
    """Installed versions of this package and of the libraries its results depend on."""
    out = {"python": platform.python_version()}
    for name in _PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def provenance(scenario, source, overrides, argv=None) -> dict:
    """The provenance record of one run.

    Parameters
    ----------
    scenario : Scenario
        The resolved scenario (overrides applied).
    source : ScenarioSource
        Where the scenario came from.
    overrides : list of str
        The ``key=value`` overrides, in order.
    argv : list of str, optional
        The command line; ``sys.argv`` by default.
    """
    from pydrake.common.yaml import yaml_load


    return {
        "scenario": yaml_load(data=scenario_to_yaml(scenario)),
        "scenario_source": {"kind": source.kind, "location": source.location},
        "overrides": list(overrides),
        "versions": versions(),
        "command_line": list(sys.argv if argv is None else argv),
        "finished_utc": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
    }
