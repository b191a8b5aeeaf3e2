"""Tests of :mod:`diagrams.plots.plot_choice`: which figures a run has, without matplotlib."""

from __future__ import annotations

import subprocess
import sys

import pytest

from diagrams.plots.plot_choice import wants_redundancy_plot
from diagrams.simulation.validation import load_scenario


@pytest.mark.parametrize(
    "name, overrides, expected",
    [
        ("fig4", [], False),  # orbit_angle, no obstacles
        ("fig4", ["redundancy.scheme=pseudo_inverse"], False),
        ("fig4_obstacle", [], True),  # a planned orbit with obstacles
        ("fig4_obstacle", ["obstacles=[]", "redundancy.objective=joint_centering", "joint_limits_rad=[[-3.1, 3.1], [-3.1, 3.1], [-3.1, 3.1], [-3.1, 3.1]]"], True),  # the planned orbit alone
    ],
)
def test_a_redundancy_figure_for_a_planned_orbit_or_obstacles(name, overrides, expected):
    assert wants_redundancy_plot(load_scenario(name, overrides)[1]) is expected


def test_obstacles_alone_ask_for_the_figure():
    import dataclasses

    s = load_scenario("fig4_obstacle")[1]
    assert s.obstacles and s.redundancy.scheme == "planned_orbit"
    s = dataclasses.replace(s, redundancy=dataclasses.replace(s.redundancy, scheme="orbit_angle"))
    assert wants_redundancy_plot(s) is True
    assert wants_redundancy_plot(dataclasses.replace(s, obstacles=[])) is False


def test_no_scenario_no_figure():
    assert wants_redundancy_plot(None) is False


def test_the_answer_is_a_bool_not_the_obstacle_list():
    s = load_scenario("fig4_obstacle")[1]
    import dataclasses

    s = dataclasses.replace(s, redundancy=dataclasses.replace(s.redundancy, scheme="orbit_angle"))
    assert type(wants_redundancy_plot(s)) is bool


def test_importing_it_does_not_import_matplotlib():
    code = "import sys, diagrams.plots.plot_choice; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "False"
