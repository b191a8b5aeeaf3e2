"""A wall the tip pushes on: compliant point contact, and eqs. (12)–(13) against it.

This module holds the wall's geometry, contact properties and predictions;
:class:`diagrams.systems.tip_contact.TipContactForce` reads the contact force in a
diagram, and :func:`diagrams.studies.wall_push.wall_push_study` runs the pushes.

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

__all__ = [
    "DEFAULT_DISSIPATION_S_M",
    "DEFAULT_FRICTION",
    "DEFAULT_STICTION_TOLERANCE_M_S",
    "DEFAULT_WALL_STIFFNESS_N_M",
    "STEADY_WINDOW_FRACTION",
    "TIP_SPHERE_RADIUS_M",
    "register_wall",
    "slide_force_N",
    "steady_force",
    "stick_force_N",
    "unit_normal",
    "wall_goal",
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
    """``normal`` / |``normal``|; a zero, non-finite or non-3 vector raises ValueError.

    Parameters
    ----------
    normal : array_like, shape (3,)
        The wall's normal, pointing into free space (any length > 1e-12).
    name : str
        The scenario field, for the message.

    Returns
    -------
    ndarray, shape (3,)
        n̂.

    Raises
    ------
    ValueError
        Not 3 finite numbers, or a zero vector.
    """
    n = np.asarray(normal, dtype=float)
    if n.shape != (3,) or not np.all(np.isfinite(n)):
        raise ValueError(f"scenario field '{name}' must be 3 finite numbers, got {list(np.ravel(normal))!r}")
    length = float(np.linalg.norm(n))
    if not length > 1e-12:
        raise ValueError(f"scenario field '{name}' must be a non-zero vector (it points into free space), got {n.tolist()!r}")
    return n / length


def wall_goal(point, normal, depth_m: float) -> np.ndarray:
    """The goal ``depth_m`` behind the wall: point − d n̂ (m).

    Parameters
    ----------
    point : array_like, shape (3,)
        A point of the wall plane (m).
    normal : array_like, shape (3,)
        The wall's normal, into free space (normalised here).
    depth_m : float
        d (m), how far behind the wall the goal lies.
    """
    return np.asarray(point, float) - float(depth_m) * unit_normal(normal)


def stick_force_N(K, normal, depth_m: float) -> float:
    """Normal force (N) of a tip stuck at the goal's foot: d n̂ᵀK n̂ (eq. 12 with Δx = d n̂).

    Parameters
    ----------
    K : array_like, shape (3, 3)
        Cartesian stiffness (N/m), eq. (13).
    normal : array_like, shape (3,)
        The wall's normal (normalised here).
    depth_m : float
        d (m), the goal's depth behind the wall.
    """
    n = unit_normal(normal)
    return float(depth_m * n @ np.asarray(K, float) @ n)


def slide_force_N(K, normal, depth_m: float, wall_stiffness_N_m: float = math.inf) -> float:
    """Normal force (N) of a tip sliding on a frictionless wall: d / (n̂ᵀK⁻¹n̂ + 1/k_w).

    Parameters
    ----------
    K : array_like, shape (3, 3)
        Cartesian stiffness (N/m), eq. (13).
    normal : array_like, shape (3,)
        The wall's normal (normalised here).
    depth_m : float
        d (m), the goal's depth behind the wall.
    wall_stiffness_N_m : float
        k_w (N/m); inf (the default) is the rigid wall of eq. 12.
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

    Parameters
    ----------
    t : array_like, shape (k,)
        Sample times (s), increasing.
    force_N : array_like, shape (k,)
        The contact force at those times (N).
    fraction : float
        The window, as a fraction of the run's duration.

    Returns
    -------
    mean, spread : float
        (N).
    settled : bool

    Raises
    ------
    ValueError
        If there are no samples.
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
