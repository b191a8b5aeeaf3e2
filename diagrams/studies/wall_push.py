"""Wall pushes: the contact force of eqs. (12)–(13) measured by simulation, against its predictions.

Each push runs one scenario with a wall (:mod:`diagrams.control.wall`) and its goal
behind it, and compares the steady contact force with the stick and slide
predictions of the Cartesian stiffness (eq. 13).
"""

from __future__ import annotations

import math

import numpy as np

from diagrams.arm.kinematics import forward_kinematics
from diagrams.config.scenario import Scenario, WallConfig
from diagrams.control.modal import scenario_poles
from diagrams.control.stiffness import cartesian_stiffness
from diagrams.control.wall import (
    DEFAULT_DISSIPATION_S_M,
    DEFAULT_STICTION_TOLERANCE_M_S,
    DEFAULT_WALL_STIFFNESS_N_M,
)
from diagrams.control.wall import slide_force_N, steady_force, stick_force_N, unit_normal, wall_goal
from diagrams.simulation.run import simulate

__all__ = ["WallPush", "wall_push_study"]


class WallPush:
    """One push of :func:`wall_push_study`: simulated and predicted normal forces (N).

    Attributes: ``normal`` (unit), ``depth_m``, ``friction``, ``simulated_N``
    (steady, mean over the last 10 %), ``settled``, ``stick_N`` (d n̂ᵀKn̂),
    ``slide_N`` (d/(n̂ᵀK⁻¹n̂)), ``slide_series_N`` (with 1/k_w in series),
    ``at_rest_N`` (n̂ᵀK (x_goal − x_tip), eq. 12 with the tip's actual rest
    point, wherever it stuck), ``K`` (3×3 at the settled configuration),
    ``result`` (the SimulationResult).

    Parameters
    ----------
    **kw
        The attributes above, by name; each becomes an attribute as given.
    """

    def __init__(self, **kw):
        self.__dict__.update(kw)

    @property
    def predicted_N(self) -> float:
        """The prediction for this push: stick with friction, slide without."""
        return self.stick_N if self.friction > 0 else self.slide_N

    @property
    def relative_error(self) -> float:
        """|simulated − predicted| / predicted (dimensionless)."""
        return abs(self.simulated_N - self.predicted_N) / self.predicted_N

    def as_dict(self) -> dict:
        """The push's numbers for JSON (not ``K`` or ``result``), with the prediction and its error."""
        return {
            "normal": self.normal.tolist(),
            "depth_m": self.depth_m,
            "friction": self.friction,
            "simulated_N": self.simulated_N,
            "settled": self.settled,
            "stick_N": self.stick_N,
            "slide_N": self.slide_N,
            "slide_series_N": self.slide_series_N,
            "at_rest_N": self.at_rest_N,
            "predicted_N": self.predicted_N,
            "relative_error": self.relative_error,
        }


def wall_push_study(
    normals,
    point=(0.6, 1.2, -0.8),
    depth_m: float = 0.01,
    friction: float = 0.0,
    approach_m: float = 0.1,
    duration_s: float = 2.0,
    settle_s: float = 4.0,
    omega_rad_s: float = 2.4,
    stiffness_N_m: float = DEFAULT_WALL_STIFFNESS_N_M,
    stiction_tolerance_m_s: float = DEFAULT_STICTION_TOLERANCE_M_S,
    dissipation_s_m: float = DEFAULT_DISSIPATION_S_M,
    **scenario_fields,
):
    """Push the tip ``depth_m`` into walls through ``point`` and compare with eqs. 12–13.

    For each normal n̂ the tip starts ``approach_m`` in front of the wall at
    point + approach n̂ and is commanded along −n̂ to the goal point − d n̂
    (``goal_behind_wall_m``), so it meets the wall at ``point``, the goal's
    foot.  After ``duration_s`` of motion and ``settle_s`` of holding, the
    steady normal force is compared with d n̂ᵀK n̂ (tip stuck: ``friction`` > 0,
    which must be large enough to hold the tangential force) or
    d/(n̂ᵀK⁻¹n̂) (frictionless, ``friction`` = 0: the tip slides), with K of
    eq. 13 at the settled configuration and the controller's poles.

    Parameters
    ----------
    normals : sequence of array_like (3,)
        Wall normals (normalised here).
    point : array_like (3,)
        A point of every wall (m), reachable, where the tip meets it.
    depth_m, friction, approach_m, duration_s, settle_s, omega_rad_s, stiffness_N_m, stiction_tolerance_m_s
        As named; ``omega_rad_s`` is the equal-pole ω (ζ = 1).
    dissipation_s_m : float
        The wall's Hunt–Crossley dissipation (s/m).
    **scenario_fields
        Further :class:`~diagrams.config.scenario.Scenario` fields (e.g. ``redundancy``).

    Returns
    -------
    list of WallPush
    """

    out = []
    for normal in normals:
        n = unit_normal(normal, "normal")
        wall = WallConfig(
            point=[float(v) for v in point],
            normal=n.tolist(),
            stiffness_N_m=float(stiffness_N_m),
            dissipation_s_m=float(dissipation_s_m),
            friction=float(friction),
            stiction_tolerance_m_s=float(stiction_tolerance_m_s),
        )
        start = np.asarray(point, float) + approach_m * n
        scenario = Scenario(
            start=start.tolist(),
            goal=wall_goal(point, n, depth_m).tolist(),
            duration_s=float(duration_s),
            sim_time_s=float(duration_s + settle_s),
            omega_rad_s=float(omega_rad_s),
            wall=wall,
            goal_behind_wall_m=float(depth_m),
            **scenario_fields,
        )
        result = simulate(scenario)
        K = cartesian_stiffness(result.final_q, scenario_poles(scenario), scenario.controller_payload_mass_kg)
        mean, _, settled = steady_force(result.t, result.contact_normal_force_N)

        offset = np.asarray(scenario.goal, float) - forward_kinematics(result.final_q)
        out.append(
            WallPush(
                normal=n,
                depth_m=float(depth_m),
                friction=float(friction),
                simulated_N=mean,
                settled=settled,
                stick_N=stick_force_N(K, n, depth_m),
                slide_N=slide_force_N(K, n, depth_m),
                slide_series_N=slide_force_N(K, n, depth_m, stiffness_N_m),
                at_rest_N=float(n @ K @ offset),
                K=K,
                result=result,
            )
        )
    return out
