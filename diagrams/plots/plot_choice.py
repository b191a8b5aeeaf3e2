"""Which figures a run has: decided without importing matplotlib, for the command line."""

from __future__ import annotations

__all__ = ["wants_redundancy_plot"]


def wants_redundancy_plot(scenario) -> bool:
    """Whether a run has a redundancy figure (redundancy.png): a planned orbit angle, or obstacles.

    Here, not in :mod:`diagrams.plots.figures`, so that the command line can ask
    without importing matplotlib.

    Parameters
    ----------
    scenario : Scenario or None

    Returns
    -------
    bool
    """
    return scenario is not None and (scenario.redundancy.scheme == "planned_orbit" or bool(scenario.obstacles))
