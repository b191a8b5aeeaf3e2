"""Tests of :mod:`diagrams.arm.kinematics`.

Closed-form kinematics of the 4-DOF positioning arm (pure numpy, no Drake).
"""

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings, strategies as st

from diagrams.arm.kinematics import BRANCHES, IKStatus, OrbitLimitError, UnreachableError, all_solutions, branch_of, elbow_position, forward_kinematics, in_complete_orbit_region, inverse_kinematics, nearest_solution, orbit_angle_limits, tip_jacobian


# --------------------------------------------------------------------------- #
# Closed-form kinematics: eq. (1), the Fig. 2 IK tree and the Fig. 3 orbit limits.
#
# Tolerances: round trips FK(IK(p)) are held to 1e-10 m (the bound; the
# measured worst case over 10⁵ random configurations is about 1e-12 m, near the
# singular folded configurations).
# --------------------------------------------------------------------------- #
PAPER_START = np.array([-0.8, 1.0, 0.6])
PAPER_GOAL = np.array([0.6, 1.2, -0.8])

def _wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


angles = st.floats(-math.pi, math.pi, allow_nan=False)
joint_vectors = st.tuples(angles, angles, angles, angles).map(np.array)
branches = st.sampled_from(BRANCHES)


# --------------------------------------------------------------------------- #
# Forward kinematics
# --------------------------------------------------------------------------- #
def test_fk_zero_points_straight_up():
    np.testing.assert_allclose(forward_kinematics([0, 0, 0, 0]), [0, 0, 2], atol=1e-15)


def test_fk_matches_eq1_written_out(rng):
    """eq. (1) term by term, as printed in the paper."""
    q = rng.uniform(-np.pi, np.pi, (50, 4))
    c1, c2, c3, c4 = np.cos(q).T
    s1, s2, s3, s4 = np.sin(q).T
    L1 = L2 = 1.0
    x = L1 * c1 * s2 + L2 * (c1 * s2 * c4 - s1 * s3 * s4 + c1 * c2 * c3 * s4)
    y = L1 * s1 * s2 + L2 * (s1 * s2 * c4 + c1 * s3 * s4 + s1 * c2 * c3 * s4)
    z = L1 * c2 + L2 * (c2 * c4 - s2 * c3 * s4)
    np.testing.assert_allclose(forward_kinematics(q), np.stack([x, y, z], -1), atol=1e-14)


def test_fk_rotation_form_with_unequal_links(rng):
    """p = Rz(θ1)Ry(θ2) L1 ẑ + Rz(θ1)Ry(θ2)Rz(θ3)Ry(θ4) L2 ẑ for L1 ≠ L2."""

    def Rz(a):
        return np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])

    def Ry(a):
        return np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])

    ez = np.array([0, 0, 1.0])
    for q in rng.uniform(-np.pi, np.pi, (20, 4)):
        R12 = Rz(q[0]) @ Ry(q[1])
        p = R12 @ (0.7 * ez) + R12 @ Rz(q[2]) @ Ry(q[3]) @ (1.3 * ez)
        np.testing.assert_allclose(forward_kinematics(q, L1=0.7, L2=1.3), p, atol=1e-14)


def test_jacobian_matches_central_differences(rng):
    h = 1e-6
    for q in rng.uniform(-np.pi, np.pi, (20, 4)):
        Jn = np.stack(
            [(forward_kinematics(q + h * e, 0.8, 1.2) - forward_kinematics(q - h * e, 0.8, 1.2)) / (2 * h) for e in np.eye(4)],
            -1,
        )
        np.testing.assert_allclose(tip_jacobian(q, 0.8, 1.2), Jn, atol=1e-9)


def test_jacobian_is_the_cross_products_of_its_docstring_bit_for_bit(rng):
    """Column i = aᵢ × (p − oᵢ), written with stacked vectors and np.cross: the same numbers to the bit."""
    q = rng.uniform(-7.0, 7.0, (300, 4))
    q[0] = [0.0, -0.0, np.pi, 0.0]  # signed zeros and exact multiples of π
    q[1] = [np.pi / 2, 0.0, -np.pi / 2, np.pi]
    L1, L2 = 0.8, 1.2
    c1, c2, c3 = np.cos(q[:, 0]), np.cos(q[:, 1]), np.cos(q[:, 2])
    s1, s2, s3 = np.sin(q[:, 0]), np.sin(q[:, 1]), np.sin(q[:, 2])
    zero = np.zeros_like(c1)
    p = forward_kinematics(q, L1, L2)
    u1 = np.stack([c1 * s2, s1 * s2, c2], axis=-1)
    r = p - L1 * u1
    a1 = np.stack([zero, zero, np.ones_like(c1)], axis=-1)
    a2 = np.stack([-s1, c1, zero], axis=-1)
    a4 = np.stack([-c1 * c2 * s3 - s1 * c3, -s1 * c2 * s3 + c1 * c3, s2 * s3], axis=-1)
    want = np.stack([np.cross(a1, p), np.cross(a2, p), np.cross(u1, r), np.cross(a4, r)], axis=-1)
    got = tip_jacobian(q, L1, L2)
    assert got.shape == want.shape and got.tobytes() == want.tobytes()
    assert tip_jacobian(q[5], L1, L2).tobytes() == want[5].tobytes()  # one configuration, shape (3, 4)


def test_batch_shapes():
    q = np.zeros((2, 3, 4))
    assert forward_kinematics(q).shape == (2, 3, 3)
    assert tip_jacobian(q).shape == (2, 3, 3, 4)
    assert inverse_kinematics(np.tile([1.0, 0.5, 0.2], (2, 3, 1))).shape == (2, 3, 4)


# --------------------------------------------------------------------------- #
# Inverse kinematics: property tests
# --------------------------------------------------------------------------- #
@given(q=joint_vectors, branch=branches)
def test_round_trip_through_every_branch(q, branch):
    """FK(IK(p)) = p to 1e-10 m, and IK returns the requested θ3, on all branches."""
    p = forward_kinematics(q)
    theta3 = q[2]
    sol = inverse_kinematics(p, theta3, branch.elbow, branch.shoulder)
    np.testing.assert_allclose(forward_kinematics(sol), p, atol=1e-10)
    assert sol[2] == theta3
    # and the batch path agrees with the scalar path
    sol_b = inverse_kinematics(p[None], np.array([theta3]), branch.elbow, branch.shoulder)[0]
    np.testing.assert_allclose(_wrap(sol_b - sol), 0.0, atol=1e-12)  # equal modulo 2π (±π ties)


@given(q=joint_vectors)
def test_ik_recovers_the_configuration_on_its_own_branch(q):
    assume(abs(math.sin(q[3])) > 1e-3)  # away from the extended/folded singularities
    p = forward_kinematics(q)
    b = branch_of(q)
    sol = inverse_kinematics(p, q[2], b.elbow, b.shoulder)
    np.testing.assert_allclose(_wrap(sol - q), 0, atol=1e-7)


@given(q=joint_vectors, L1=st.floats(0.3, 2.0), L2=st.floats(0.3, 2.0), branch=branches)
def test_round_trip_with_unequal_links(q, L1, L2, branch):
    p = forward_kinematics(q, L1, L2)
    sol = inverse_kinematics(p, q[2], branch.elbow, branch.shoulder, L1=L1, L2=L2)
    np.testing.assert_allclose(forward_kinematics(sol, L1, L2), p, atol=1e-10 * max(L1, L2, 1))


# Reachable points where the orbit is limited: inside a sphere, away from its
# surface and from the singular axis, so the interval edge is well conditioned.
@st.composite
def limited_points(draw):
    L = 1.0
    sign = draw(st.sampled_from([-1.0, 1.0]))
    rho = draw(st.floats(0.15, 0.85))  # distance from the sphere centre, in units of L
    polar = draw(st.floats(0.3, 2.8))
    azim = draw(st.floats(-math.pi, math.pi))
    centre = np.array([0, 0, sign * L])
    d = rho * np.array([math.sin(polar) * math.cos(azim), math.sin(polar) * math.sin(azim), math.cos(polar)])
    return centre + d


@given(p=limited_points(), branch=branches, frac=st.floats(0.0, 1.0))
def test_feasible_orbit_angles_solve(p, branch, frac):
    lim = orbit_angle_limits(p)
    assume(not lim.full_circle)
    alpha = float(lim.half_width_rad)
    for centre in (0.0, math.pi):
        theta3 = centre + (2 * frac - 1) * alpha
        sol = inverse_kinematics(p, theta3, branch.elbow, branch.shoulder)
        np.testing.assert_allclose(forward_kinematics(sol), p, atol=1e-10)
        assert sol[2] == theta3


@given(p=limited_points(), branch=branches)
def test_just_outside_the_interval_edge_raises(p, branch):
    lim = orbit_angle_limits(p)
    assume(not lim.full_circle)
    alpha = float(lim.half_width_rad)
    assume(0.05 < alpha < math.pi / 2 - 0.05)
    eps = 1e-4  # rad; D changes by ≈ eps·sin 2α·L2²s4², far above the 1e-12 tolerance
    for edge in (alpha, -alpha, math.pi - alpha, math.pi + alpha):
        outward = math.copysign(1.0, edge - (0.0 if abs(edge) < math.pi / 2 else math.pi))
        with pytest.raises(OrbitLimitError, match="feasible orbit angles are"):
            inverse_kinematics(p, edge + outward * eps, branch.elbow, branch.shoulder)
        inverse_kinematics(p, edge - outward * eps, branch.elbow, branch.shoulder)  # inside: solves


# --------------------------------------------------------------------------- #
# Fig. 3: the geometric claim
# --------------------------------------------------------------------------- #
def test_fig3_outside_the_two_spheres_is_the_full_circle(rng):
    p = rng.uniform(-2, 2, (200000, 3))
    r = np.linalg.norm(p, axis=1)
    p = p[r <= 2.0]
    outside = p[:, 0] ** 2 + p[:, 1] ** 2 + (np.abs(p[:, 2]) - 1.0) ** 2 >= 1.0
    full = in_complete_orbit_region(p)
    np.testing.assert_array_equal(full, outside)
    # and there every θ3 solves
    theta3 = rng.uniform(-np.pi, np.pi, outside.sum())
    res = inverse_kinematics(p[outside], theta3, errors="mask")
    assert res.valid.all()


def test_fig3_inside_the_spheres_the_bound_is_the_stated_formula(rng):
    p = rng.uniform(-2, 2, (200000, 3))
    p = p[np.linalg.norm(p, axis=1) <= 2.0]
    inside = p[:, 0] ** 2 + p[:, 1] ** 2 + (np.abs(p[:, 2]) - 1.0) ** 2 < 1.0
    p = p[inside]
    L = 1.0
    r2 = np.sum(p * p, axis=1)
    z2 = p[:, 2] ** 2
    stated = np.arccos(np.sqrt((4 * L**2 * z2 - r2**2) / (r2 * (4 * L**2 - r2))))
    lim = orbit_angle_limits(p)
    assert not lim.full_circle.any()
    np.testing.assert_allclose(lim.half_width_rad, stated, atol=1e-9)
    # The γ form of the paper: arccos √((z²/L² − (1 − γ)²) / (1 − γ²))
    gamma = (2 * L**2 - r2) / (2 * L**2)
    paper = np.arccos(np.sqrt((z2 / L**2 - (1 - gamma) ** 2) / (1 - gamma**2)))
    np.testing.assert_allclose(lim.half_width_rad, paper, atol=1e-9)


def test_orbit_limits_intervals_text():
    lim = orbit_angle_limits([0.3, 0.2, 1.0])
    (lo1, hi1), (lo2, hi2) = lim.intervals()
    assert lo1 == -hi1 and math.isclose(lo2 + hi2, 2 * math.pi)
    assert orbit_angle_limits(PAPER_START).intervals() == [(-math.pi, math.pi)]
    assert lim.contains(0.0) and lim.contains(math.pi) and not lim.contains(math.pi / 2)


def test_the_paper_path_is_in_the_complete_orbit_region():
    s = np.linspace(0, 1, 2001)[:, None]
    assert in_complete_orbit_region(PAPER_START + s * (PAPER_GOAL - PAPER_START)).all()


# --------------------------------------------------------------------------- #
# Singular cases: defined answers, never NaN
# --------------------------------------------------------------------------- #
def test_fully_extended_returns_requested_orbit_angle():
    p = np.array([1.2, -0.9, 1.2])
    p *= 2.0 / np.linalg.norm(p)
    for theta3 in (0.0, 1.0, -2.5):
        q = inverse_kinematics(p, theta3)
        assert q[2] == theta3 and q[3] == 0.0
        np.testing.assert_allclose(forward_kinematics(q), p, atol=1e-12)


def test_tip_on_the_roll_axis_gives_zero_shoulder_roll():
    for z in (0.5, -1.3, 1.9):
        for b in BRANCHES:
            q = inverse_kinematics([0.0, 0.0, z], 0.0, b.elbow, b.shoulder)
            assert q[0] == 0.0
            np.testing.assert_allclose(forward_kinematics(q), [0, 0, z], atol=1e-12)


def test_folded_onto_the_base():
    for b in BRANCHES:
        q = inverse_kinematics([0.0, 0.0, 0.0], 0.4, b.elbow, b.shoulder)
        np.testing.assert_allclose(q, [0.0, 0.0, 0.4, b.elbow * math.pi], atol=1e-15)
        assert np.all(np.isfinite(q))
        np.testing.assert_allclose(forward_kinematics(q), 0.0, atol=1e-15)


def test_boundary_rounding_is_projected_not_nan():
    p = np.array([0.0, 2.0 + 1e-14, 0.0])
    q = inverse_kinematics(p)
    assert np.all(np.isfinite(q))
    np.testing.assert_allclose(forward_kinematics(q), [0, 2, 0], atol=1e-12)


# --------------------------------------------------------------------------- #
# Bad input
# --------------------------------------------------------------------------- #
def test_unreachable_names_distance_and_range():
    with pytest.raises(UnreachableError, match=r"distance 2\.5 m .* reachable distances are \[0, 2\] m"):
        inverse_kinematics([2.5, 0, 0])
    with pytest.raises(UnreachableError, match=r"reachable distances are \[0\.5, 2\.1\] m"):
        inverse_kinematics([0.1, 0, 0], L1=0.8, L2=1.3)


def test_orbit_limit_names_the_intervals():
    with pytest.raises(OrbitLimitError, match=r"orbit angle 1\.2 rad .* \[-0\.41198"):
        inverse_kinematics([0.3, 0.2, 1.0], 1.2)


@pytest.mark.parametrize("p", [[np.nan, 0, 0], [0, np.inf, 0]])
def test_non_finite_raises_value_error(p):
    with pytest.raises(ValueError, match="finite"):
        inverse_kinematics(p)
    with pytest.raises(ValueError, match="point 1 of a batch"):
        inverse_kinematics([[1, 0, 0], p])
    with pytest.raises(ValueError, match="finite"):
        forward_kinematics([0, 0, 0, np.nan])


def test_bad_shapes_and_signs():
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 3\)"):
        inverse_kinematics([1.0, 2.0])
    with pytest.raises(ValueError, match="elbow must be"):
        inverse_kinematics([1.0, 0, 0], elbow=0)
    with pytest.raises(ValueError, match="errors must be"):
        inverse_kinematics([1.0, 0, 0], errors="ignore")
    with pytest.raises(ValueError, match="link lengths"):
        inverse_kinematics([1.0, 0, 0], L1=-1)


def test_batch_raise_names_the_first_bad_point():
    with pytest.raises(UnreachableError, match="point 2 of a batch of shape"):
        inverse_kinematics([[1, 0, 0], [0, 1, 0], [3, 0, 0], [4, 0, 0]])
    with pytest.raises(OrbitLimitError, match="point 1 of a batch"):
        inverse_kinematics([[1, 0, 0], [0.3, 0.2, 1.0]], 1.2)


def test_batch_mask_flags_bad_points_and_keeps_good_ones():
    p = np.array([[1.0, 0.5, 0.2], [3.0, 0, 0], [0.3, 0.2, 1.0], [np.nan, 0, 0], [0.0, 1.0, 0.0]])
    res = inverse_kinematics(p, 1.2, errors="mask")
    assert res.status.tolist() == [IKStatus.OK, IKStatus.UNREACHABLE, IKStatus.ORBIT_LIMIT, IKStatus.NON_FINITE, IKStatus.OK]
    assert np.isnan(res.q[~res.valid]).all()  # NaN only where flagged ...
    assert np.isfinite(res.q[res.valid]).all()  # ... and nowhere else
    np.testing.assert_allclose(forward_kinematics(res.q[res.valid]), p[res.valid], atol=1e-12)


def test_all_solutions_are_four_distinct_branches():
    sols = all_solutions(PAPER_START, 0.3)
    assert list(sols) == list(BRANCHES)
    qs = np.array(list(sols.values()))
    for b, q in sols.items():
        np.testing.assert_allclose(forward_kinematics(q), PAPER_START, atol=1e-12)
        assert branch_of(q) == b
    assert np.min([np.linalg.norm(a - b) for i, a in enumerate(qs) for b in qs[i + 1:]]) > 0.1


# --------------------------------------------------------------------------- #
# Continuity along the paper's path
# --------------------------------------------------------------------------- #
@pytest.mark.parametrize("branch", BRANCHES)
def test_nearest_solution_is_continuous_along_the_paper_path(branch):
    length = np.linalg.norm(PAPER_GOAL - PAPER_START)
    n = int(np.ceil(length / 1e-3)) + 1  # samples 1 mm apart
    s = np.linspace(0, 1, n)[:, None]
    path = PAPER_START + s * (PAPER_GOAL - PAPER_START)
    q = inverse_kinematics(path[0], 0.0, branch.elbow, branch.shoulder)
    qs = [q]
    for p in path[1:]:
        q = nearest_solution(p, 0.0, q)
        qs.append(q)
    qs = np.array(qs)
    steps = np.abs(np.diff(qs, axis=0)).max()
    assert steps < 0.05, f"largest joint step {steps} rad between samples 1 mm apart"
    np.testing.assert_allclose(forward_kinematics(qs), path, atol=1e-10)
    b = branch_of(qs)
    assert (b.elbow == branch.elbow).all() and (b.shoulder == branch.shoulder).all()


def test_nearest_solution_unwraps_2pi():
    q_prev = inverse_kinematics(PAPER_GOAL, 0.0, -1, 1) + np.array([2 * np.pi, -2 * np.pi, 0, 0])
    q = nearest_solution(PAPER_GOAL, 0.0, q_prev)
    np.testing.assert_allclose(q, q_prev, atol=1e-12)


def test_nearest_solution_batch_matches_scalar(rng):
    q0 = rng.uniform(-3, 3, (30, 4))
    p = forward_kinematics(q0)
    batch = nearest_solution(p, q0[:, 2], q0)
    for i in range(30):
        np.testing.assert_allclose(batch[i], nearest_solution(p[i], q0[i, 2], q0[i]), atol=1e-9)


def test_array_valued_signs_and_numpy_scalars_take_the_general_path():
    p = np.array([0.6, 1.2, -0.8])
    q_fast = inverse_kinematics(p, 0.0, -1, 1)
    np.testing.assert_array_equal(inverse_kinematics(p, np.float32(0.0), np.int64(-1), np.int8(1)), q_fast)
    q = inverse_kinematics(np.tile(p, (4, 1)), 0.0, np.array([1, 1, -1, -1]), np.array([1, -1, 1, -1]))
    np.testing.assert_allclose(q[2], q_fast, atol=1e-15)
    with pytest.raises(ValueError, match="elbow must be"):
        inverse_kinematics(p, 0.0, np.array([1, 0]))


def test_one_point_as_an_array_takes_every_path():
    """A single point given as an ndarray, with errors='mask' or an array branch, gives the
    same solution as the scalar path (it once crashed in an in-place sqrt)."""
    p = np.array([0.5, 0.5, 0.5])
    q = inverse_kinematics([0.5, 0.5, 0.5], 0.0)
    res = inverse_kinematics(p, 0.0, errors="mask")
    np.testing.assert_allclose(res.q, q, atol=1e-15)
    assert res.q.shape == (4,) and int(res.status) == 0
    np.testing.assert_allclose(inverse_kinematics(p, 0.0, elbow=np.array(1)), q, atol=1e-15)
    two = inverse_kinematics(p, np.array([0.0, 0.1]), errors="mask")
    assert two.q.shape == (2, 4)
    np.testing.assert_allclose(forward_kinematics(two.q), [p, p], atol=1e-12)


def test_first_out_of_reach_names_the_first_point_outside_the_shell():
    """Against the shell by hand: |L1 − L2| ≤ |p| ≤ L1 + L2 (1 m and 0.6 m links here), to the IK's 1e-12 tolerance."""
    from diagrams.arm.kinematics import first_out_of_reach

    L1, L2 = 1.0, 0.6
    d = np.array([0.5, 1.0, 1.6, 1.6 + 1e-13, 1.7, 0.39])
    pts = d[:, None] * np.array([0.6, 0.0, 0.8])
    assert first_out_of_reach(pts, L1=L1, L2=L2) == (4, pytest.approx(1.7, abs=1e-15))
    assert first_out_of_reach(pts[:4], L1=L1, L2=L2) is None
    assert first_out_of_reach(pts[5:], L1=L1, L2=L2) == (0, pytest.approx(0.39, abs=1e-15))


# --------------------------------------------------------------------------- #
# Kinematics with unequal links (L1 ≠ L2), against rotation matrices and brute force.
#
# Every other kinematics test uses the paper's L1 = L2 = 1 m, where swapping L1
# and L2 changes nothing.  Here the expected values come from an independent
# model: the arm written as a product of rotation matrices,
#
#     p = Rz(θ1) Ry(θ2) (L1 ẑ + Rz(θ3) Ry(θ4) L2 ẑ),
#
# and the feasible set of the orbit angle from a brute-force scan over θ2.
#
# Tolerances: positions 1e-10 m (rounding of a few products); the brute-force
# feasibility is trusted only farther than 5e-3 rad from an interval edge (the
# θ2 grid of 4000 points resolves max |z| to about 3e-7 of the reach).
# --------------------------------------------------------------------------- #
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


def test_branch_of_maps_zero_to_plus_one():
    """The docstring: elbow is the sign of θ4 and shoulder that of P = A s2 + C c2; zero maps to +1."""
    assert branch_of([0.4, 0.0, 0.0, 0.0]) == (1, 1)  # θ4 = 0 and P = 0: the tip on the z axis
    assert branch_of([0.4, 0.0, 0.0, -0.0]) == (1, 1)
    assert branch_of([0.4, 0.0, 0.0, -1e-300]).elbow == -1
    # P by hand: θ2 = 0.3, θ3 = 0, θ4 = −0.6 (L1 = L2 = 1): P = (1 + cos θ4) sin θ2 + sin θ4 cos θ2
    P = (1 + math.cos(-0.6)) * math.sin(0.3) + math.sin(-0.6) * math.cos(0.3)
    assert branch_of([0.0, 0.3, 0.0, -0.6]) == (-1, 1 if P >= 0 else -1)
    # θ2 = −θ4 / 2 puts the tip on the roll axis: P = 0 exactly only by rounding, so test a P < 0 case too
    assert branch_of([0.0, -0.5, 0.0, 0.2]).shoulder == -1
    b = branch_of(np.array([[0.0, 0.0, 0.0, 0.0], [0.0, -0.5, 0.0, 0.2], [0.0, 0.5, 0.0, -0.2]]))
    np.testing.assert_array_equal(b.elbow, [1, 1, -1])
    np.testing.assert_array_equal(b.shoulder, [1, -1, 1])
