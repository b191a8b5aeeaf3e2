"""Kinematics with unequal links (L1 ≠ L2), against rotation matrices and brute force.

Every other kinematics test uses the paper's L1 = L2 = 1 m, where swapping L1
and L2 changes nothing.  Here the expected values come from an independent
model: the arm written as a product of rotation matrices,

    p = Rz(θ1) Ry(θ2) (L1 ẑ + Rz(θ3) Ry(θ4) L2 ẑ),

and the feasible set of the orbit angle from a brute-force scan over θ2.

Tolerances: positions 1e-10 m (rounding of a few products); the brute-force
feasibility is trusted only farther than 5e-3 rad from an interval edge (the
θ2 grid of 4000 points resolves max |z| to about 3e-7 of the reach).
"""

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from diagrams.arm.kinematics import (
    OrbitLimitError,
    UnreachableError,
    all_solutions,
    branch_of,
    elbow_position,
    forward_kinematics,
    inverse_kinematics,
    nearest_solution,
    orbit_angle_limits,
    tip_jacobian,
)

angles = st.floats(-math.pi, math.pi, allow_nan=False)
lengths = st.floats(0.3, 2.0)


def Rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def Ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


Z = np.array([0.0, 0.0, 1.0])


def fk_rot(q, L1, L2):
    """The tip by rotation matrices (independent of diagrams.arm.kinematics)."""
    return Rz(q[0]) @ Ry(q[1]) @ (L1 * Z + Rz(q[2]) @ Ry(q[3]) @ (L2 * Z))


def _tips_in_link1(p, theta3, L1, L2):
    """(k, 3): the tip in link 1's frame, w = L1 ẑ + Rz(θ3) Ry(θ4) L2 ẑ, for each θ3 (θ4 from |p|, the law of cosines)."""
    r = np.linalg.norm(p)
    c4 = np.clip((r * r - L1 * L1 - L2 * L2) / (2 * L1 * L2), -1.0, 1.0)
    theta4 = math.acos(c4)
    return np.array([L1 * Z + Rz(a) @ Ry(theta4) @ (L2 * Z) for a in np.atleast_1d(theta3)])


def feasible_brute_force(p, theta3, L1, L2, n_theta2=4000):
    """Whether some (θ1, θ2) puts the tip at p, for each θ3 (θ4 from the law of cosines).

    With θ3 and θ4 fixed, the tip in link 1's frame is w = L1 ẑ + Rz(θ3) Ry(θ4) L2 ẑ,
    |w| = |p|.  θ1 turns about ẑ and does not change z, so p is reached iff some θ2
    gives ẑ·Ry(θ2) w = p_z.  z(θ2) is continuous and odd under θ2 → θ2 + π, so it
    takes p_z iff max over θ2 of z(θ2) ≥ |p_z|; scan θ2 on a grid.
    """
    w = _tips_in_link1(p, theta3, L1, L2)
    t2 = np.linspace(-math.pi, math.pi, n_theta2, endpoint=False)
    z = -np.sin(t2)[None, :] * w[:, :1] + np.cos(t2)[None, :] * w[:, 2:]
    return z.max(axis=1) >= abs(p[2])


def decidable_by_the_grid(p, theta3, L1, L2, n_theta2=4000):
    """Where :func:`feasible_brute_force` can decide: the θ3 whose margin max_θ2 z(θ2) − |p_z|
    exceeds the θ2 grid's own error.

    On a grid of step h the scanned maximum of z(θ2) = |w_xz| cos(θ2 − φ) falls short of the
    true one, |w_xz| = √(w_x² + w_z²), by up to |w_xz| h²/8; a point within that of the
    boundary (a tip exactly on the edge of the complete-orbit region, say) is not decided by
    the scan, as the edges of a limited interval are not (they are excluded the same way).
    Only this exclusion uses the closed-form maximum; the answer is the scan's.
    """
    w = _tips_in_link1(p, theta3, L1, L2)
    peak = np.hypot(w[:, 0], w[:, 2])
    h = 2 * math.pi / n_theta2
    return np.abs(peak - abs(p[2])) > 2.0 * peak * h * h / 8 + 1e-12


@st.composite
def unequal_arm_points(draw):
    """(L1, L2, q, p) with |L1 − L2| ≥ 0.05 m, away from the singular shells."""
    L1 = draw(lengths)
    L2 = draw(lengths)
    assume(abs(L1 - L2) >= 0.05)
    q = np.array([draw(angles) for _ in range(4)])
    assume(abs(math.sin(q[3])) > 0.1)
    return L1, L2, q, fk_rot(q, L1, L2)


@given(arm=unequal_arm_points())
def test_fk_and_elbow_are_the_rotation_product(arm):
    L1, L2, q, p = arm
    np.testing.assert_allclose(forward_kinematics(q, L1, L2), p, atol=1e-12)
    np.testing.assert_allclose(elbow_position(q, L1), Rz(q[0]) @ Ry(q[1]) @ (L1 * Z), atol=1e-12)


@given(arm=unequal_arm_points())
@settings(max_examples=60)
def test_jacobian_is_the_derivative_of_the_rotation_product(arm):
    """Central differences of fk_rot, step 1e-6 rad: truncation ~1e-12, rounding ~1e-10."""
    L1, L2, q, _ = arm
    h = 1e-6
    J = np.stack([(fk_rot(q + h * e, L1, L2) - fk_rot(q - h * e, L1, L2)) / (2 * h) for e in np.eye(4)], -1)
    np.testing.assert_allclose(tip_jacobian(q, L1, L2), J, atol=1e-8)


@given(arm=unequal_arm_points())
def test_ik_recovers_the_configuration_on_its_branch(arm):
    """IK(p, θ3, branch_of(q)) = q (mod 2π): branch labels and IK agree for L1 ≠ L2."""
    L1, L2, q, p = arm
    b = branch_of(q, L1, L2)
    q_ik = inverse_kinematics(p, q[2], b.elbow, b.shoulder, L1=L1, L2=L2)
    np.testing.assert_allclose(fk_rot(q_ik, L1, L2), p, atol=1e-10)
    d = (q_ik - q + math.pi) % (2 * math.pi) - math.pi
    np.testing.assert_allclose(d, 0.0, atol=1e-7)


@given(arm=unequal_arm_points())
@settings(max_examples=50)
def test_batch_and_scalar_ik_agree_for_every_branch(arm):
    L1, L2, q, p = arm
    sols = all_solutions(np.array([p, p]), q[2], L1=L1, L2=L2)
    for b, qb in sols.items():
        scalar = inverse_kinematics(list(p), float(q[2]), b.elbow, b.shoulder, L1=L1, L2=L2)
        np.testing.assert_allclose(qb[0], scalar, atol=1e-12)
        np.testing.assert_allclose(fk_rot(scalar, L1, L2), p, atol=1e-10)
        assert branch_of(scalar, L1, L2) == b
    near = nearest_solution(p, q[2], q, L1=L1, L2=L2)
    np.testing.assert_allclose(near, q, atol=1e-7)


@given(arm=unequal_arm_points())
@settings(max_examples=60)
def test_orbit_limits_are_the_brute_force_feasible_set(arm):
    """contains(θ3) and IK's success equal the brute-force answer over a θ3 grid, both intervals.

    Grid points the scan cannot decide (within its error of a boundary) are left out; with
    them, the tip q = (0, 0, 0, 1.5), L2/L1 = 1.19, which lies on the complete-orbit
    boundary, failed by the scan's error at θ3 = ±π/2 (it is also checked by hand below).
    """
    L1, L2, _, p = arm
    lim = orbit_angle_limits(p, L1=L1, L2=L2)
    a = float(lim.half_width_rad)
    t3 = np.linspace(-math.pi, math.pi, 181)
    if not lim.full_circle:
        edges = np.array([-a, a, math.pi - a, -math.pi + a])
        t3 = t3[np.min(np.abs(t3[:, None] - edges[None, :]), axis=1) > 5e-3]
    t3 = t3[decidable_by_the_grid(p, t3, L1, L2)]  # a tip on the complete-orbit boundary: the scan cannot tell
    assume(len(t3) > 0)
    bf = feasible_brute_force(p, t3, L1, L2)
    np.testing.assert_array_equal(lim.contains(t3), bf)
    for elbow, shoulder in ((1, 1), (-1, -1)):
        res = inverse_kinematics(np.broadcast_to(p, (len(t3), 3)), t3, elbow, shoulder, L1=L1, L2=L2, errors="mask")
        np.testing.assert_array_equal(res.valid, bf)
        q = res.q[bf]
        np.testing.assert_allclose(np.array([fk_rot(qi, L1, L2) for qi in q]).reshape(-1, 3), np.broadcast_to(p, (len(q), 3)), atol=1e-10)
    if not bf.all():
        bad = float(t3[np.flatnonzero(~bf)[0]])
        with pytest.raises(OrbitLimitError):
            inverse_kinematics(list(p), bad, L1=L1, L2=L2)


@pytest.mark.parametrize("L1, L2, theta4", [(1.0, 1.19, 1.5), (1.3, 0.7, 2.0), (0.8, 1.0, 0.9)])
def test_a_tip_on_the_complete_orbit_boundary_is_reached_at_a_quarter_turn(L1, L2, theta4):
    """q = (0, 0, 0, θ4) puts the tip at ρ = L2 sin θ4 from the shoulder axis, so D = ρ² − L2² s4² sin²θ3
    is 0 at θ3 = ±π/2: on the boundary, which is inclusive.  By hand: IK at ±π/2 reaches the tip to
    1e-12 m (the case the brute-force scan above cannot decide), and the limits say the full circle
    or a half-width of π/2.  The half-width is asin(ρ / (L2 s4)) of a ratio 1 to rounding, where asin's
    slope is infinite: a ratio 1 − 1e-16 gives π/2 − 1.5e-8, so it is π/2 to 1e-7 only, and
    contains(±π/2) is not asserted for the limited case."""
    p = forward_kinematics(np.array([0.0, 0.0, 0.0, theta4]), L1, L2)
    lim = orbit_angle_limits(p, L1=L1, L2=L2)
    assert lim.full_circle or float(lim.half_width_rad) == pytest.approx(math.pi / 2, abs=1e-7)
    for t3 in (math.pi / 2, -math.pi / 2):
        if lim.full_circle:
            assert bool(lim.contains(np.array([t3]))[0])
        q = np.asarray(inverse_kinematics(list(p), t3, L1=L1, L2=L2))
        np.testing.assert_allclose(forward_kinematics(q, L1, L2), p, rtol=0, atol=1e-12)


def test_a_limited_point_with_unequal_links_by_hand():
    """L1 = 1.5, L2 = 0.5, tip on the z axis side: the half-width from D = ρ² − L2² s4² sin²θ3 = 0.

    At p = (0.1, 0, 1.7): r² = 2.9, cos θ4 = (2.9 − 2.25 − 0.25)/1.5 = 0.4/1.5, so
    sin θ4 = √(1 − (4/15)²); the limit is |sin θ3| = ρ/(L2 |s4|) = 0.1/(0.5 s4).
    """
    L1, L2 = 1.5, 0.5
    p = np.array([0.1, 0.0, 1.7])
    s4 = math.sqrt(1 - (0.4 / 1.5) ** 2)
    alpha = math.asin(0.1 / (0.5 * s4))
    lim = orbit_angle_limits(p, L1=L1, L2=L2)
    assert not lim.full_circle
    assert float(lim.half_width_rad) == pytest.approx(alpha, abs=1e-12)
    np.testing.assert_allclose(lim.intervals(), [(-alpha, alpha), (math.pi - alpha, math.pi + alpha)], atol=1e-12)
    # links swapped: θ4 is the same (the law of cosines is symmetric in L1, L2), the lever is L2 = 1.5
    swapped = orbit_angle_limits(p, L1=L2, L2=L1)
    assert float(swapped.half_width_rad) == pytest.approx(math.asin(0.1 / (1.5 * s4)), abs=1e-12)


def test_the_hole_of_the_shell_is_unreachable_for_unequal_links():
    """|p| < |L1 − L2| cannot be reached: every entry point refuses it."""
    L1, L2 = 1.5, 0.5
    p = [0.2, 0.3, 0.4]  # |p| ≈ 0.539 < 1
    with pytest.raises(UnreachableError, match=r"reachable distances are \[1, 2\] m"):
        inverse_kinematics(p, 0.0, L1=L1, L2=L2)
    with pytest.raises(UnreachableError):
        inverse_kinematics(np.array([p]), 0.0, L1=L1, L2=L2)
    with pytest.raises(UnreachableError):
        orbit_angle_limits(p, L1=L1, L2=L2)


@pytest.mark.parametrize("L1, L2", [(0.0, 1.0), (1.0, -1.0), (math.nan, 1.0), (1.0, math.inf)])
def test_bad_link_lengths_raise(L1, L2):
    with pytest.raises(ValueError, match="link lengths must be finite and > 0"):
        inverse_kinematics([0.5, 0.5, 0.5], 0.0, L1=L1, L2=L2)
    with pytest.raises(ValueError, match="link lengths must be finite and > 0"):
        orbit_angle_limits([0.5, 0.5, 0.5], L1=L1, L2=L2)


@st.composite
def limited_unequal_points(draw):
    """(L1, L2, p) with the orbit limited: ρ = f L2 |s4| for f in (0.1, 0.9), so α = asin f."""
    L1 = draw(lengths)
    L2 = draw(lengths)
    assume(abs(L1 - L2) >= 0.05)
    theta4 = draw(st.floats(0.3, math.pi - 0.3))
    f = draw(st.floats(0.1, 0.9))
    azim = draw(angles)
    sign = draw(st.sampled_from([-1.0, 1.0]))
    r = math.sqrt(L1 * L1 + L2 * L2 + 2 * L1 * L2 * math.cos(theta4))
    rho = f * L2 * math.sin(theta4)
    p = np.array([rho * math.cos(azim), rho * math.sin(azim), sign * math.sqrt(r * r - rho * rho)])
    return L1, L2, p, math.asin(f)


@given(arm=limited_unequal_points())
@settings(max_examples=100)
def test_the_interval_edges_are_sharp_in_the_scalar_and_the_batch_path(arm):
    """1e-6 rad outside an edge is refused, 1e-6 rad inside solves, in both code paths.

    D changes by about 1e-6 · sin 2α · L2² s4² there, far above the 1e-12 relative
    tolerance of the feasibility test and far below any looser one.
    """
    L1, L2, p, alpha_by_hand = arm
    lim = orbit_angle_limits(p, L1=L1, L2=L2)
    assert not lim.full_circle
    alpha = float(lim.half_width_rad)
    assert alpha == pytest.approx(alpha_by_hand, abs=1e-9)
    eps = 1e-6
    for edge, outward in ((alpha, 1), (-alpha, -1), (math.pi - alpha, -1), (math.pi + alpha, 1)):
        with pytest.raises(OrbitLimitError):
            inverse_kinematics(list(p), edge + outward * eps, L1=L1, L2=L2)
        res = inverse_kinematics(np.array([p, p]), np.array([edge + outward * eps, edge - outward * eps]), L1=L1, L2=L2, errors="mask")
        assert res.status.tolist() == [2, 0]  # ORBIT_LIMIT, OK
        np.testing.assert_allclose(fk_rot(res.q[1], L1, L2), p, atol=1e-10)
        assert bool(lim.contains(edge - outward * eps)) and not bool(lim.contains(edge + outward * 1e-9 + outward * eps))
