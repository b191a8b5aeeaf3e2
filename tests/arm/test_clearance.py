"""Obstacles and clearance (issue 10, item 2 and the summary outputs of item 5).

The clearance comes from Drake's SceneGraph (``ComputeSignedDistancePairwiseClosestPoints``);
here it is checked against independent geometry: capsule–sphere distances in
closed form, and capsule–box / capsule–cylinder distances by dense sampling of
the link's axis against the analytic point–box and point–cylinder distances.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from diagrams.arm.clearance import LINK_CAPSULE_RADIUS_M, ClearanceModel
from diagrams.arm.kinematics import elbow_position, forward_kinematics
from diagrams.config.scenario import ObstacleConfig, SphereConfig
from diagrams.simulation.validation import load_scenario
from diagrams.simulation.run import simulate
from diagrams.planning.scenario_reference import start_configuration


def _segments(q):
    """The two links' axes: (shoulder, elbow), (elbow, tip)."""
    e, t = elbow_position(q), forward_kinematics(q)
    return [(np.zeros(3), e), (e, t)]


def _point_segment(p, a, b):
    t = np.clip(np.dot(p - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
    return float(np.linalg.norm(p - (a + t * (b - a))))


def _rot(rpy):
    from pydrake.math import RollPitchYaw

    return RollPitchYaw(np.asarray(rpy, float)).ToRotationMatrix().matrix()


def _point_box(points, center, size, rpy):
    """Unsigned distance of points outside a box (0 inside), analytic."""
    local = (points - center) @ _rot(rpy)
    d = np.maximum(np.abs(local) - 0.5 * np.asarray(size), 0.0)
    return np.linalg.norm(d, axis=1)


def _point_cylinder(points, center, radius, length, rpy):
    local = (points - center) @ _rot(rpy)
    radial = np.maximum(np.hypot(local[:, 0], local[:, 1]) - radius, 0.0)
    axial = np.maximum(np.abs(local[:, 2]) - 0.5 * length, 0.0)
    return np.hypot(radial, axial)


def _sampled(q, distance_fn, n=20001):
    out = []
    for a, b in _segments(q):
        s = np.linspace(0.0, 1.0, n)[:, None]
        out.append(distance_fn(a + s * (b - a)).min() - LINK_CAPSULE_RADIUS_M)
    return out


def test_sphere_clearance_matches_the_closed_form(rng):
    for _ in range(30):
        center = rng.uniform(-1.5, 1.5, size=3)
        radius = rng.uniform(0.05, 0.4)
        model = ClearanceModel([ObstacleConfig(sphere=SphereConfig(center.tolist(), radius))])
        q = rng.uniform(-math.pi, math.pi, size=4)
        got = model.pair_distances(q)
        for (a, b), name in zip(_segments(q), ("link1", "link2")):
            expected = _point_segment(center, a, b) - LINK_CAPSULE_RADIUS_M - radius
            if expected > 1e-3:  # separated: an exact distance
                assert got[(name, "obstacle_0_sphere")] == pytest.approx(expected, abs=1e-9)
            else:  # penetrating: a signed (negative) depth
                assert got[(name, "obstacle_0_sphere")] <= 1e-3


def test_box_and_cylinder_clearance_match_dense_sampling(rng):
    box = dict(center=[0.9, 0.8, 0.3], size=[0.3, 0.2, 0.4], rpy=[0.2, -0.4, 0.7])
    cyl = dict(center=[-0.7, 0.9, -0.2], radius=0.15, length=0.6, rpy=[0.9, 0.1, -0.3])
    _, s = load_scenario("fig4", [f"obstacles=[{{box: {box}}}, {{cylinder: {cyl}}}]".replace("'", "")])
    model = ClearanceModel(s.obstacles)
    checked = 0
    for _ in range(40):
        q = rng.uniform(-math.pi, math.pi, size=4)
        got = model.pair_distances(q)
        for kind, fn in (
            ("obstacle_0_box", lambda p: _point_box(p, np.array(box["center"]), box["size"], box["rpy"])),
            ("obstacle_1_cylinder", lambda p: _point_cylinder(p, np.array(cyl["center"]), cyl["radius"], cyl["length"], cyl["rpy"])),
        ):
            for name, sampled in zip(("link1", "link2"), _sampled(q, fn)):
                if sampled > 1e-3:
                    # Separated.  Sampling the axis every 5e-5 m over-estimates by at
                    # most half a spacing times the slope (2.5e-5 m); Drake computes
                    # these convex pairs by GJK, which here lands up to 5e-6 m above
                    # that upper bound.  So 3e-5 m, stated for what it is.
                    assert got[(name, kind)] == pytest.approx(sampled, abs=3e-5), (name, kind)
                    checked += 1
    assert checked > 40


def test_an_obstacle_at_the_elbow_is_a_penetration_of_both_radii():
    _, s = load_scenario("fig4")
    q = start_configuration(s)
    e = elbow_position(q)
    model = ClearanceModel([ObstacleConfig(sphere=SphereConfig(e.tolist(), 0.2))])
    for d in model.pair_distances(q).values():
        assert d == pytest.approx(-(0.2 + LINK_CAPSULE_RADIUS_M), abs=1e-9)


HIT = "obstacles=[{sphere: {center: [-0.1, 1.1, -0.1], radius: 0.15}}]"  # on the Fig. 4 tip path's midpoint


def test_summary_reports_the_clearance_over_the_motion(tmp_path):
    """θ3 = 0 carries the tip through a sphere on its path: the clearance is negative,
    at most the smallest at the logged samples, and equals the closed form there."""
    _, s = load_scenario("fig4", [HIT, "log_period_s=0.05"])
    r = simulate(s)
    summary = r.summary()
    assert summary["min_clearance_m"] < -0.1
    assert summary["min_clearance_m"] <= r.clearance_m.min() + 1e-12
    c = np.array([-0.1, 1.1, -0.1])
    by_hand = np.array([min(_point_segment(c, a, b) for a, b in _segments(q)) for q in r.q]) - 0.15 - LINK_CAPSULE_RADIUS_M
    separated = by_hand > 1e-3
    np.testing.assert_allclose(r.clearance_m[separated], by_hand[separated], atol=1e-9)


def test_obstacles_are_drawn_but_do_not_touch_the_arm():
    """The motion with an obstacle is the motion without it, to the last bit; the obstacle
    is in the SceneGraph with an illustration role and no proximity role."""
    from pydrake.geometry import Role

    from diagrams.simulation.diagram import build_diagram

    _, free = load_scenario("fig4", ["duration_s=2"])
    _, blocked = load_scenario("fig4", ["duration_s=2", HIT])
    a, b = simulate(free), simulate(blocked)
    np.testing.assert_array_equal(a.q, b.q)
    assert a.summary()["min_clearance_m"] is None and b.summary()["min_clearance_m"] < 0
    arm = build_diagram(blocked)
    inspector = arm.scene_graph.model_inspector()
    names = {inspector.GetName(g): g for g in inspector.GetAllGeometryIds()}
    gid = names["obstacle_0_sphere"]
    assert inspector.GetIllustrationProperties(gid) is not None
    assert inspector.GetProximityProperties(gid) is None
    assert inspector.NumGeometriesWithRole(Role.kProximity) == 0


def test_no_obstacles_means_null_clearance(tmp_path):
    from diagrams.cli.main import main

    assert main(["simulate", "--set", "duration_s=1", "--quiet", "--no-plots", "--output", str(tmp_path / "o")]) == 0
    import json

    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["min_clearance_m"] is None and summary["max_joint_limit_violation_rad"] == 0.0
    assert "clearance_m" not in np.load(tmp_path / "o" / "log.npz").files


def test_clearance_is_the_smallest_pair_and_clearances_one_per_row(rng):
    # two spheres on the z axis above the straight-up arm (θ = 0: links along +z, tip at 2 m)
    near = ObstacleConfig(sphere=SphereConfig([0.5, 0.0, 1.5], 0.1))
    far = ObstacleConfig(sphere=SphereConfig([0.0, -1.2, 0.5], 0.2))
    model = ClearanceModel([far, near])
    assert model.n_obstacles == 2
    q0 = np.zeros(4)
    d = model.pair_distances(q0)
    assert set(d) == {(link, ob) for link in ("link1", "link2") for ob in ("obstacle_0_sphere", "obstacle_1_sphere")}
    r = LINK_CAPSULE_RADIUS_M
    # hand: near sphere 0.5 m off link 2's axis (z from 1 to 2 m), far sphere 1.2 m off link 1's axis
    assert d[("link2", "obstacle_1_sphere")] == pytest.approx(0.5 - r - 0.1, abs=1e-9)
    assert d[("link1", "obstacle_0_sphere")] == pytest.approx(1.2 - r - 0.2, abs=1e-9)
    assert model.clearance(q0) == pytest.approx(0.5 - r - 0.1, abs=1e-9)
    assert model.clearance(q0) == min(d.values())
    qs = np.vstack([q0, rng.uniform(-3, 3, (3, 4))])
    c = model.clearances(qs)
    assert c.shape == (4,)
    np.testing.assert_allclose(c, [model.clearance(q) for q in qs], atol=0)


def test_a_model_needs_an_obstacle_and_every_pair_measured(monkeypatch):
    with pytest.raises(ValueError, match="at least one obstacle"):
        ClearanceModel([])
    model = ClearanceModel([ObstacleConfig(sphere=SphereConfig([0.5, 0.0, 1.5], 0.1))])
    assert model.n_obstacles == 1 and len(model.pair_distances(np.zeros(4))) == 2
    far = ClearanceModel([ObstacleConfig(sphere=SphereConfig([0.0, 0.0, 6.0], 0.5))])  # metres away: still measured
    d = far.pair_distances(np.zeros(4))
    assert d[("link2", "obstacle_0_sphere")] == pytest.approx(4.0 - LINK_CAPSULE_RADIUS_M - 0.5, abs=1e-9)
    assert d[("link1", "obstacle_0_sphere")] == pytest.approx(5.0 - LINK_CAPSULE_RADIUS_M - 0.5, abs=1e-9)
    monkeypatch.setitem(model._obstacle_ids, object(), "ghost")  # a pair SceneGraph never returns
    with pytest.raises(RuntimeError, match="measured 2 of 4"):
        model.pair_distances(np.zeros(4))


def test_obstacle_geometries_names_shapes_and_poses():
    from pydrake.geometry import Box, Cylinder, Sphere, SceneGraph

    from diagrams.arm.clearance import add_obstacles_to_scene, obstacle_geometries

    box = dict(center=[0.9, 0.8, 0.3], size=[0.3, 0.2, 0.4], rpy=[0.2, -0.4, 0.7])
    cyl = dict(center=[-0.7, 0.9, -0.2], radius=0.15, length=0.6, rpy=[0.9, 0.1, -0.3])
    sph = dict(center=[0.1, 0.2, 0.3], radius=0.25)
    text = f"obstacles=[{{sphere: {sph}}}, {{box: {box}}}, {{cylinder: {cyl}}}]".replace("'", "")
    _, s = load_scenario("fig4", [text])
    g = obstacle_geometries(s.obstacles)
    assert [n for n, _, _ in g] == ["obstacle_0_sphere", "obstacle_1_box", "obstacle_2_cylinder"]
    assert isinstance(g[0][1], Sphere) and g[0][1].radius() == 0.25
    assert isinstance(g[1][1], Box) and (g[1][1].width(), g[1][1].depth(), g[1][1].height()) == (0.3, 0.2, 0.4)
    assert isinstance(g[2][1], Cylinder) and (g[2][1].radius(), g[2][1].length()) == (0.15, 0.6)
    np.testing.assert_allclose(g[0][2].rotation().matrix(), np.eye(3), atol=0)
    np.testing.assert_allclose(g[1][2].translation(), box["center"], atol=0)
    np.testing.assert_allclose(g[1][2].rotation().matrix(), _rot(box["rpy"]), atol=1e-15)
    np.testing.assert_allclose(g[2][2].rotation().matrix(), _rot(cyl["rpy"]), atol=1e-15)
    sg = SceneGraph()
    assert add_obstacles_to_scene(sg, []) == []
    ids = add_obstacles_to_scene(sg, s.obstacles)
    inspector = sg.model_inspector()
    assert len(ids) == 3 and [inspector.GetName(i) for i in ids] == ["obstacle_0_sphere", "obstacle_1_box", "obstacle_2_cylinder"]
    assert all(inspector.GetIllustrationProperties(i) is not None and inspector.GetProximityProperties(i) is None for i in ids)
    np.testing.assert_allclose(inspector.GetPoseInFrame(ids[2]).translation(), cyl["center"], atol=0)
