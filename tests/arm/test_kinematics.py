"""Closed-form kinematics: eq. (1), the Fig. 2 IK tree and the Fig. 3 orbit limits.

Tolerances: round trips FK(IK(p)) are held to 1e-10 m (the issue's bound; the
measured worst case over 10⁵ random configurations is about 1e-12 m, near the
singular folded configurations).
"""

import math

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from diagrams.arm.kinematics import (
    BRANCHES,
    IKStatus,
    OrbitLimitError,
    UnreachableError,
    all_solutions,
    branch_of,
    forward_kinematics,
    in_complete_orbit_region,
    inverse_kinematics,
    nearest_solution,
    orbit_angle_limits,
    tip_jacobian,
)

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
