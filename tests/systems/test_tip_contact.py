"""Tests of :mod:`diagrams.systems.tip_contact`: the force on the tip, whichever body of the pair it is.

Drake's ``PointPairContactInfo.contact_force()`` is the force on body B (applied at the
contact point, world frame); body A feels its negative.  The stubs below stand in for
``ContactResults`` with either ordering, so the sign is checked without a simulation.
"""

from __future__ import annotations

import numpy as np
import pytest

from diagrams.systems.tip_contact import TipContactForce, tip_contact_force


class _Info:
    def __init__(self, a, b, f):
        self._a, self._b, self._f = a, b, np.asarray(f, float)

    def bodyA_index(self):
        return self._a

    def bodyB_index(self):
        return self._b

    def contact_force(self):
        return self._f.copy()


class _Results:
    def __init__(self, *infos):
        self._infos = infos

    def num_point_pair_contacts(self):
        return len(self._infos)

    def point_pair_contact_info(self, i):
        return self._infos[i]


TIP, WALL, OTHER = 7, 0, 3


def test_the_tip_as_body_b_feels_the_contact_force():
    f = [1.0, -2.0, 30.0]
    np.testing.assert_array_equal(tip_contact_force(_Results(_Info(WALL, TIP, f)), TIP), f)


def test_the_tip_as_body_a_feels_minus_the_contact_force():
    """The same push with the pair listed the other way round: the force on the tip is the same."""
    f = [1.0, -2.0, 30.0]
    np.testing.assert_array_equal(tip_contact_force(_Results(_Info(TIP, WALL, np.negative(f))), TIP), f)
    np.testing.assert_array_equal(tip_contact_force(_Results(_Info(TIP, WALL, f)), TIP), np.negative(f))


def test_forces_on_other_bodies_are_left_out_and_the_tips_are_summed():
    r = _Results(_Info(WALL, TIP, [0, 0, 5.0]), _Info(WALL, OTHER, [100.0, 0, 0]), _Info(TIP, WALL, [0, 1.0, -2.0]), _Info(OTHER, WALL, [0, 7.0, 0]))
    np.testing.assert_allclose(tip_contact_force(r, TIP), [0.0, -1.0, 7.0], atol=0)
    np.testing.assert_array_equal(tip_contact_force(_Results(), TIP), np.zeros(3))


def test_drakes_contact_force_is_on_body_b():
    """A sphere resting on a half-space in Drake: the pair's force, signed for the sphere, pushes it up."""
    from pydrake.geometry import HalfSpace, Sphere
    from pydrake.math import RigidTransform
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, CoulombFriction, ContactModel
    from pydrake.multibody.tree import SpatialInertia, UnitInertia
    from pydrake.systems.framework import DiagramBuilder

    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, 0.0)
    ball = plant.AddRigidBody("ball", SpatialInertia(1.0, np.zeros(3), UnitInertia.SolidSphere(0.05)))
    friction = CoulombFriction(0.5, 0.5)
    plant.RegisterCollisionGeometry(plant.world_body(), RigidTransform(), HalfSpace(), "ground", friction)
    plant.RegisterCollisionGeometry(ball, RigidTransform(), Sphere(0.05), "ball", friction)
    plant.set_contact_model(ContactModel.kPoint)
    plant.Finalize()
    diagram = builder.Build()
    ctx = diagram.CreateDefaultContext()
    pctx = plant.GetMyContextFromRoot(ctx)
    plant.SetFreeBodyPose(pctx, ball, RigidTransform([0.0, 0.0, 0.049]))  # 1 mm into the ground
    results = plant.get_contact_results_output_port().Eval(pctx)
    assert results.num_point_pair_contacts() == 1
    f = tip_contact_force(results, ball.index())
    assert f[2] > 0 and abs(f[0]) < 1e-9 * f[2] and abs(f[1]) < 1e-9 * f[2]  # up, on the ball, whichever body it is


def test_the_system_outputs_the_force_and_its_normal_component():
    from pydrake.multibody.plant import ContactResults

    from diagrams.arm.model import make_plant

    plant = make_plant()
    sys_ = TipContactForce(plant, [0.0, 0.0, 2.0])
    ctx = sys_.CreateDefaultContext()
    sys_.get_input_port(0).FixValue(ctx, ContactResults())
    np.testing.assert_array_equal(sys_.GetOutputPort("force").Eval(ctx), np.zeros(3))
    assert sys_.GetOutputPort("normal_force").Eval(ctx)[0] == 0.0
    with pytest.raises(ValueError):
        TipContactForce(plant, [0.0, 0.0, 0.0])


def test_the_tip_pushed_into_a_wall_feels_it_along_the_unit_normal():
    """The arm's tip held 1 mm inside a frictionless wall of normal (0, 0, 2) (any length) in the built
    diagram: the force on the tip points out of the wall, along n̂, and normal_force = |force| ≈ k_w · 1 mm
    (Drake's point contact, damping 0 at rest)."""
    from diagrams.arm.kinematics import inverse_kinematics
    from diagrams.simulation.diagram import build_diagram
    from diagrams.simulation.validation import load_scenario

    _, s = load_scenario("fig4", ["wall.point=[0.6,1.2,-0.8]", "wall.normal=[0,0,2]", "wall.friction=0", "wall.stiffness_N_m=1e4"])
    arm = build_diagram(s)
    ctx = arm.diagram.CreateDefaultContext()
    pctx = arm.plant.GetMyContextFromRoot(ctx)
    arm.plant.SetPositions(pctx, inverse_kinematics([0.6, 1.2, -0.801], 0.0, -1, 1))
    sys_ = arm.diagram.GetSubsystemByName("tip_contact_force")
    sctx = sys_.GetMyContextFromRoot(ctx)
    f = sys_.GetOutputPort("force").Eval(sctx)
    fn = sys_.GetOutputPort("normal_force").Eval(sctx)[0]
    assert f[2] > 0 and np.hypot(f[0], f[1]) < 1e-9 * f[2]
    assert fn == pytest.approx(np.linalg.norm(f), rel=1e-12)
    assert fn == pytest.approx(1e4 * 1e-3, rel=0.05)
