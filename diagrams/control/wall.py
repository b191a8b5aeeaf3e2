"""A wall the tip pushes on: compliant point contact, and eqs. (12)–(13) against it.

The paper: "if the tip is commanded to a position behind a wall", the
controller's stiffness K (eq. 13) sets the contact force, F = −K Δx (eq. 12).
A scenario's ``wall: {point, normal}`` makes that wall real in the simulated
plant:

* the **wall** is a ``HalfSpace`` collision geometry on the world body; its
  solid side is {x : (x − point)·n̂ < 0}, with n̂ = normal/|normal| pointing
  into free space;
* the **tip** (the wrist centre, :func:`diagrams.arm.model.tip_frame`) carries a
  contact sphere of radius :data:`TIP_SPHERE_RADIUS_M`.  The half-space's
  collision surface is placed that radius *inside* the solid side, so that the
  sphere touches it exactly when the tip point reaches the wall plane and the
  penetration is the depth of the tip point behind the plane,
  δ = −(x_tip − point)·n̂;
* **contact** is Drake's compliant point contact (``ContactModel.kPoint``,
  the penalty method of a continuous plant): the normal force is Hunt–Crossley,
  f_n = k δ (1 + d δ̇), and friction is regularised Coulomb (Stribeck) with the
  plant's stiction tolerance v_s: a sliding speed below v_s gives a friction
  force below μ f_n in proportion, so "sticking" is a slow creep at speed
  ≈ v_s f_t / (μ f_n).  Drake combines the two geometries' parameters as
  springs in series (k = k₁k₂/(k₁+k₂)), stiffness-weighted dissipation and
  μ = 2μ₁μ₂/(μ₁+μ₂); both geometries get 2k, d and μ, so the pair has
  exactly the scenario's ``wall.stiffness_N_m``, ``wall.dissipation_s_m`` and
  ``wall.friction``.

Only these two geometries collide (the links carry none), and they are added
only when a wall is given, so the paper's runs are untouched.

Predictions (eqs. 12–13)
------------------------
With the goal d behind the wall (``goal_behind_wall_m``: x_goal = point − d n̂)
and K the Cartesian stiffness at the settled configuration:

* the tip **sticks** where it met the wall, at the foot of the goal (it was
  driven there along −n̂): Δx = d n̂, the force K d n̂ has the normal part
  F = d n̂ᵀK n̂ and a tangential part that friction holds (it needs
  μ ≥ |tangential| / F);
* the tip **slides** on a frictionless wall until the tangential force
  vanishes: K Δx ∥ n̂ with n̂ᵀΔx = d gives F = d / (n̂ᵀK⁻¹n̂).

Since n̂ᵀK⁻¹n̂ · n̂ᵀK n̂ ≥ 1 (Cauchy–Schwarz), sliding never pushes harder than
sticking.  The wall's finite stiffness k_w puts a compliance 1/k_w in series
with the arm's: the slide force is d / (n̂ᵀK⁻¹n̂ + 1/k_w), i.e. relative to
eq. 12 a factor 1 / (1 + F/(k_w d)).  With the default k_w = 10⁵ N/m and the
paper's gains (K between about 50 and 250 N/m, forces of 0.5–2.5 N for
d = 1 cm) that is 0.05–0.25 %.
"""

from __future__ import annotations

import logging
import math

import numpy as np
from pydrake.systems.framework import LeafSystem

__all__ = [
    "DEFAULT_DISSIPATION_S_M",
    "DEFAULT_FRICTION",
    "DEFAULT_STICTION_TOLERANCE_M_S",
    "DEFAULT_WALL_STIFFNESS_N_M",
    "STEADY_WINDOW_FRACTION",
    "TIP_SPHERE_RADIUS_M",
    "TipContactForce",
    "WallPush",
    "register_wall",
    "slide_force_N",
    "steady_force",
    "stick_force_N",
    "unit_normal",
    "wall_goal",
    "wall_push_study",
]

class _NoDeformableHalfSpaceWarning(logging.Filter):
    """Drops Drake's warning, at every context made, that a rigid half-space takes no part in
    *deformable* contact: there is no deformable body here, so it says nothing about this model."""

    def filter(self, record) -> bool:
        return not record.getMessage().startswith("Rigid (non-deformable) half spaces are not currently supported")


logging.getLogger("drake").addFilter(_NoDeformableHalfSpaceWarning())

#: Radius of the tip's contact sphere (m); see the module notes (the wall surface is offset by it).
TIP_SPHERE_RADIUS_M = 0.01
#: Size of the slab that draws the wall (m) and its colour.
_WALL_SLAB_M = (4.0, 4.0, 0.01)
_WALL_RGBA = (0.55, 0.55, 0.6, 0.35)
#: Default contact stiffness k_w of the wall–tip pair (N/m).
DEFAULT_WALL_STIFFNESS_N_M = 1.0e5
#: Default Hunt–Crossley dissipation d (s/m).
DEFAULT_DISSIPATION_S_M = 1.0
#: Default Coulomb friction coefficient μ (static = dynamic) of the pair.
DEFAULT_FRICTION = 0.5
#: Default stiction tolerance v_s of the regularised friction (m/s); Drake's own default is 1e-3.
DEFAULT_STICTION_TOLERANCE_M_S = 3.0e-5
#: The steady contact force is the mean over this last fraction of the run.
STEADY_WINDOW_FRACTION = 0.1
#: The force counts as settled when its spread over that window is within this fraction of its mean ...
SETTLED_RELATIVE = 0.01
#: ... or within this many newtons.
SETTLED_ABSOLUTE_N = 1e-3


def unit_normal(normal, name: str = "wall.normal") -> np.ndarray:
    """``normal`` / |``normal``|; a zero, non-finite or non-3 vector raises ValueError."""
    n = np.asarray(normal, dtype=float)
    if n.shape != (3,) or not np.all(np.isfinite(n)):
        raise ValueError(f"scenario field '{name}' must be 3 finite numbers, got {list(np.ravel(normal))!r}")
    length = float(np.linalg.norm(n))
    if not length > 1e-12:
        raise ValueError(f"scenario field '{name}' must be a non-zero vector (it points into free space), got {n.tolist()!r}")
    return n / length


def wall_goal(point, normal, depth_m: float) -> np.ndarray:
    """The goal ``depth_m`` behind the wall: point − d n̂ (m)."""
    return np.asarray(point, float) - float(depth_m) * unit_normal(normal)


def stick_force_N(K, normal, depth_m: float) -> float:
    """Normal force (N) of a tip stuck at the goal's foot: d n̂ᵀK n̂ (eq. 12 with Δx = d n̂)."""
    n = unit_normal(normal)
    return float(depth_m * n @ np.asarray(K, float) @ n)


def slide_force_N(K, normal, depth_m: float, wall_stiffness_N_m: float = math.inf) -> float:
    """Normal force (N) of a tip sliding on a frictionless wall: d / (n̂ᵀK⁻¹n̂ + 1/k_w).

    ``wall_stiffness_N_m`` = inf (the default) is the rigid wall of eq. 12.
    """
    n = unit_normal(normal)
    compliance = float(n @ np.linalg.solve(np.asarray(K, float), n))
    return float(depth_m / (compliance + 1.0 / wall_stiffness_N_m))


def steady_force(t, force_N, fraction: float = STEADY_WINDOW_FRACTION):
    """(mean, spread, settled) of ``force_N`` over the last ``fraction`` of the run.

    ``mean`` is the time average over the window (trapezoidal, so samples at
    uneven times, such as integrator step ends with ``log_at: steps``, weigh
    by the time they cover); ``spread`` is max − min over the window;
    ``settled`` is spread ≤ max(:data:`SETTLED_RELATIVE` · |mean|,
    :data:`SETTLED_ABSOLUTE_N`).
    """
    t = np.asarray(t, float)
    f = np.asarray(force_N, float)
    if len(t) == 0:
        raise ValueError("no samples to take a steady force from")
    window = t >= t[-1] - fraction * (t[-1] - t[0])
    w, tw = f[window], t[window]
    dt = np.diff(tw)
    mean = float(np.sum(0.5 * (w[1:] + w[:-1]) * dt) / np.sum(dt)) if len(dt) and np.sum(dt) > 0 else float(w.mean())
    spread = float(w.max() - w.min())
    return mean, spread, bool(spread <= max(SETTLED_RELATIVE * abs(mean), SETTLED_ABSOLUTE_N))


def _contact_properties(wall):
    from pydrake.geometry import AddContactMaterial, ProximityProperties
    from pydrake.multibody.plant import CoulombFriction

    props = ProximityProperties()
    mu = float(wall.friction)
    # each of the two geometries at 2k: in series the pair has k (see the module notes)
    AddContactMaterial(
        dissipation=float(wall.dissipation_s_m),
        point_stiffness=2.0 * float(wall.stiffness_N_m),
        friction=CoulombFriction(mu, mu),
        properties=props,
    )
    return props


def register_wall(plant, wall) -> None:
    """Register the wall half-space and the tip's contact sphere on ``plant`` (before ``Finalize``).

    Also selects point contact and sets the plant's stiction tolerance to
    ``wall.stiction_tolerance_m_s``.

    Parameters
    ----------
    plant : MultibodyPlant
        Not yet finalised, holding the arm (with its ``tip`` frame).
    wall : diagrams.config.scenario.WallConfig
    """
    from pydrake.geometry import HalfSpace, Sphere
    from pydrake.math import RigidTransform
    from pydrake.multibody.plant import ContactModel

    n = unit_normal(wall.normal)
    surface = np.asarray(wall.point, float) - TIP_SPHERE_RADIUS_M * n
    X_WG = RigidTransform(HalfSpace.MakePose(n, surface))
    props = _contact_properties(wall)
    plant.RegisterCollisionGeometry(plant.world_body(), X_WG, HalfSpace(), "wall", props)
    # drawn (Meshcat) as a 4 m square slab whose face is the wall plane; no contact role
    from pydrake.geometry import Box

    R = X_WG.rotation()  # its z axis is n̂
    X_slab = RigidTransform(R, np.asarray(wall.point, float) - 0.5 * _WALL_SLAB_M[2] * n)
    plant.RegisterVisualGeometry(plant.world_body(), X_slab, Box(*_WALL_SLAB_M), "wall_visual", np.array(_WALL_RGBA))
    tip = plant.GetFrameByName("tip")
    plant.RegisterCollisionGeometry(
        tip.body(), tip.GetFixedPoseInBodyFrame(), Sphere(TIP_SPHERE_RADIUS_M), "tip_contact", _contact_properties(wall)
    )
    plant.set_contact_model(ContactModel.kPoint)
    plant.set_stiction_tolerance(float(wall.stiction_tolerance_m_s))


def _tip_contact_force(contact_results, tip_body_index) -> np.ndarray:
    """Sum of the contact forces on the tip body (N, world frame)."""
    f = np.zeros(3)
    for i in range(contact_results.num_point_pair_contacts()):
        info = contact_results.point_pair_contact_info(i)
        if info.bodyB_index() == tip_body_index:
            f += info.contact_force()
        elif info.bodyA_index() == tip_body_index:
            f -= info.contact_force()
    return f


class TipContactForce(LeafSystem):
    """Reads the plant's ``ContactResults`` and outputs the contact force on the tip.

    Input ``contact_results`` (abstract ``ContactResults``); outputs
    ``force`` (3, N, world frame, summed over the tip's contacts: the force
    the wall exerts on the tip) and ``normal_force`` (1, N, its component
    along the wall's unit normal, ≥ 0 when pushing).
    """

    def __init__(self, plant, normal):
        super().__init__()
        from pydrake.common.value import AbstractValue
        from pydrake.multibody.plant import ContactResults

        self._n = unit_normal(normal)
        self._tip_body = plant.GetFrameByName("tip").body().index()
        self.DeclareAbstractInputPort("contact_results", AbstractValue.Make(ContactResults()))
        self.DeclareVectorOutputPort("force", 3, self._calc_force)
        self.DeclareVectorOutputPort("normal_force", 1, self._calc_normal)

    def _force(self, context):
        return _tip_contact_force(self.get_input_port(0).Eval(context), self._tip_body)

    def _calc_force(self, context, output):
        output.SetFromVector(self._force(context))

    def _calc_normal(self, context, output):
        output.SetAtIndex(0, float(self._force(context) @ self._n))


class WallPush:
    """One push of :func:`wall_push_study`: simulated and predicted normal forces (N).

    Attributes: ``normal`` (unit), ``depth_m``, ``friction``, ``simulated_N``
    (steady, mean over the last 10 %), ``settled``, ``stick_N`` (d n̂ᵀKn̂),
    ``slide_N`` (d/(n̂ᵀK⁻¹n̂)), ``slide_series_N`` (with 1/k_w in series),
    ``at_rest_N`` (n̂ᵀK (x_goal − x_tip), eq. 12 with the tip's actual rest
    point, wherever it stuck), ``K`` (3×3 at the settled configuration),
    ``result`` (the SimulationResult).
    """

    def __init__(self, **kw):
        self.__dict__.update(kw)

    @property
    def predicted_N(self) -> float:
        """The prediction for this push: stick with friction, slide without."""
        return self.stick_N if self.friction > 0 else self.slide_N

    @property
    def relative_error(self) -> float:
        return abs(self.simulated_N - self.predicted_N) / self.predicted_N

    def as_dict(self) -> dict:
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
    **scenario_fields
        Further :class:`~diagrams.config.scenario.Scenario` fields (e.g. ``redundancy``).

    Returns
    -------
    list of WallPush
    """
    from diagrams.config.scenario import Scenario, WallConfig
    from diagrams.simulation.diagram import simulate
    from diagrams.control.stiffness import cartesian_stiffness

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
        K = cartesian_stiffness(result.final_q, scenario.poles, scenario.controller_payload_mass_kg)
        mean, _, settled = steady_force(result.t, result.contact_normal_force_N)
        from diagrams.arm.kinematics import forward_kinematics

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
