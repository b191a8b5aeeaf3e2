"""Obstacles and the arm's clearance to them, by Drake's SceneGraph distance queries.

Obstacles (the scenario's ``obstacles``: spheres, boxes, cylinders) are
*kinematic*: they are drawn, and the arm's distance to them is measured, but
the simulated plant does not touch them (contact is simulated only where a
scenario asks for it, as for a wall).  So a run whose arm passes through an
obstacle reports a negative clearance rather than being stopped.

The clearance is computed on a model of its own, :class:`ClearanceModel`: the
arm's plant from the same SDF, each link given a collision capsule of the rod's
radius (:data:`LINK_CAPSULE_RADIUS_M`, the radius the inertia model already
uses) from joint to joint, and every obstacle registered as anchored collision
geometry.  Its ``QueryObject.ComputeSignedDistancePairwiseClosestPoints``
gives the signed distance of every link–obstacle pair (negative: penetration
depth); no distance code of our own.  The simulated plant carries no collision
geometry, since continuous contact queries at every derivative evaluation
cost it 15–40 % of a run (measured) for nothing.
"""

from __future__ import annotations

import math

import numpy as np

from diagrams.arm.parameters import NASA_ARM
from diagrams.arm.model import add_arm

__all__ = [
    "LINK_CAPSULE_RADIUS_M",
    "LINK_NAMES",
    "ClearanceModel",
    "add_obstacles_to_scene",
    "obstacle_geometries",
]

#: Radius of each link's collision capsule (m): the rod radius of the inertia model.
LINK_CAPSULE_RADIUS_M = NASA_ARM.radius_m
#: The bodies that get a capsule, from their joint to the next (length L1, L2).
LINK_NAMES = ("link1", "link2")
_OBSTACLE_RGBA = (0.85, 0.25, 0.2, 0.6)
#: Pairs farther apart than this (m) are not measured: far beyond the 2 m reach
#: plus any obstacle worth reporting.  (An infinite bound hangs the query in Drake 1.51.)
_MAX_DISTANCE_M = 1e3


def obstacle_geometries(obstacles):
    """(name, shape, X_WG) of each obstacle config (:class:`diagrams.config.scenario.ObstacleConfig`).

    Parameters
    ----------
    obstacles : sequence of ObstacleConfig
        Spheres, boxes and cylinders, each with its ``center`` (m); a box's or
        cylinder's ``rpy`` (rad) orients it.

    Returns
    -------
    list of tuple
        One ``(name, shape, X_WG)`` per obstacle, in order: the name
        ``obstacle_<i>_<kind>``, the Drake ``Sphere``, ``Box`` or ``Cylinder``,
        and its pose in the world (``RigidTransform``).
    """
    from pydrake.geometry import Box, Cylinder, Sphere
    from pydrake.math import RigidTransform, RollPitchYaw

    out = []
    for i, ob in enumerate(obstacles):
        kind, c = ob.shape
        rpy = getattr(c, "rpy", (0.0, 0.0, 0.0))
        X = RigidTransform(RollPitchYaw(np.asarray(rpy, float)), np.asarray(c.center, float))
        if kind == "sphere":
            shape = Sphere(c.radius)
        elif kind == "box":
            shape = Box(*c.size)
        else:
            shape = Cylinder(c.radius, c.length)
        out.append((f"obstacle_{i}_{kind}", shape, X))
    return out


def add_obstacles_to_scene(scene_graph, obstacles) -> list:
    """Register the obstacles as anchored, illustration-only geometry (drawn, not touched).

    Call before the diagram is built.

    Parameters
    ----------
    scene_graph : pydrake.geometry.SceneGraph
        The scene graph to draw them in; a source named ``obstacles`` is
        registered on it when there is at least one obstacle.
    obstacles : sequence of ObstacleConfig
        As for :func:`obstacle_geometries`; may be empty.

    Returns
    -------
    list of GeometryId
        The anchored geometries, one per obstacle (empty without obstacles).
    """
    from pydrake.geometry import GeometryInstance, MakePhongIllustrationProperties

    if not obstacles:
        return []
    source = scene_graph.RegisterSource("obstacles")
    ids = []
    for name, shape, X in obstacle_geometries(obstacles):
        instance = GeometryInstance(X, shape, name)
        instance.set_illustration_properties(MakePhongIllustrationProperties(np.array(_OBSTACLE_RGBA)))
        ids.append(scene_graph.RegisterAnchoredGeometry(source, instance))
    return ids


class ClearanceModel:
    """The arm with link capsules and the obstacles, for signed-distance queries.

    Parameters
    ----------
    obstacles : list of ObstacleConfig
        At least one.

    Examples
    --------
    >>> from diagrams.config.scenario import load_scenario               # doctest: +SKIP
    >>> _, s = load_scenario("fig4", ["obstacles=[{sphere: {center: [0, 1.2, 0], radius: 0.2}}]"])
    >>> from diagrams.planning.scenario_reference import start_configuration
    >>> ClearanceModel(s.obstacles).clearance(start_configuration(s))
    """

    def __init__(self, obstacles):
        from pydrake.geometry import Capsule
        from pydrake.math import RigidTransform
        from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, CoulombFriction
        from pydrake.systems.framework import DiagramBuilder


        if not obstacles:
            raise ValueError("ClearanceModel needs at least one obstacle")
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
        add_arm(plant)
        friction = CoulombFriction(0.0, 0.0)
        self._link_ids = {}
        for name, length in zip(LINK_NAMES, (NASA_ARM.L1_m, NASA_ARM.L2_m)):
            body = plant.GetBodyByName(name)
            gid = plant.RegisterCollisionGeometry(
                body, RigidTransform([0.0, 0.0, 0.5 * length]), Capsule(LINK_CAPSULE_RADIUS_M, length), f"{name}_capsule", friction
            )
            self._link_ids[gid] = name
        self._obstacle_ids = {}
        for name, shape, X in obstacle_geometries(obstacles):
            gid = plant.RegisterCollisionGeometry(plant.world_body(), X, shape, name, friction)
            self._obstacle_ids[gid] = name
        plant.Finalize()
        # The capsules meet at the elbow; their pair is not a clearance (and its
        # degenerate penetration, two segments sharing an end, stalls the query).
        from pydrake.geometry import CollisionFilterDeclaration, GeometrySet

        scene_graph.collision_filter_manager().Apply(
            CollisionFilterDeclaration().ExcludeWithin(GeometrySet(list(self._link_ids)))
        )
        self._plant = plant
        self._scene_graph = scene_graph
        self._diagram = builder.Build()
        self._context = self._diagram.CreateDefaultContext()
        self._plant_context = plant.GetMyMutableContextFromRoot(self._context)
        self._sg_context = scene_graph.GetMyContextFromRoot(self._context)

    @property
    def n_obstacles(self) -> int:
        """The number of obstacles registered."""
        return len(self._obstacle_ids)

    def pair_distances(self, q) -> dict:
        """Signed distance (m) of every (link, obstacle) pair at one configuration.

        Parameters
        ----------
        q : array_like, shape (4,)
            Joint angles θ1..θ4 (rad) of the positioning arm.

        Returns
        -------
        dict
            ``{(link_name, obstacle_name): distance}`` (m), negative for a
            penetration depth.

        Raises
        ------
        RuntimeError
            If SceneGraph did not measure every link–obstacle pair.
        """
        self._plant.SetPositions(self._plant_context, np.asarray(q, float))
        query = self._scene_graph.get_query_output_port().Eval(self._sg_context)
        out = {}
        for pair in query.ComputeSignedDistancePairwiseClosestPoints(_MAX_DISTANCE_M):
            a, b = pair.id_A, pair.id_B
            if a in self._link_ids and b in self._obstacle_ids:
                out[(self._link_ids[a], self._obstacle_ids[b])] = float(pair.distance)
            elif b in self._link_ids and a in self._obstacle_ids:
                out[(self._link_ids[b], self._obstacle_ids[a])] = float(pair.distance)
        expected = len(self._link_ids) * len(self._obstacle_ids)
        if len(out) != expected:  # a shape pair Drake cannot measure would silently drop out
            raise RuntimeError(f"SceneGraph measured {len(out)} of {expected} link-obstacle pairs")
        return out

    def clearance(self, q) -> float:
        """The smallest link–obstacle signed distance (m) at one configuration.

        Parameters
        ----------
        q : array_like, shape (4,)
            Joint angles θ1..θ4 (rad), as for :meth:`pair_distances`.
        """
        return min(self.pair_distances(q).values())

    def clearances(self, q_samples) -> np.ndarray:
        """The smallest link–obstacle signed distance (m) at each row of ``q_samples``.

        Parameters
        ----------
        q_samples : array_like, shape (k, 4)
            Joint angles θ1..θ4 (rad), one configuration per row.

        Returns
        -------
        ndarray, shape (k,)
            :meth:`clearance` of each row (m).
        """
        return np.array([self.clearance(q) for q in np.asarray(q_samples, float)])
