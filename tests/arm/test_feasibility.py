"""The exact feasible orbit-angle sets (diagrams.arm.feasibility) against brute force.

Brute force, independent of the module's method: evaluate the public IK
(``inverse_kinematics(..., errors="mask")``) at many orbit angles θ3 per tip
and check each joint against its limits directly (some 2π-equivalent in
[lo, hi], no tolerance).  Every sample must agree with the intervals, except
within 1e-9 rad of an interval end.  Every end is then checked at its own
point: the named limiting function equals its bound to 1e-9 (for the orbit
limit, |sin θ3| L2 |sin θ4| = ρ), and 1e-9 rad outside it the named
constraint is violated.
"""

import math

import numpy as np
import pytest

from diagrams.arm import kinematics as kin
from diagrams.arm.parameters import JOINT_NAMES
from diagrams.arm.feasibility import (
    REASONS,
    FeasibleSet,
    FeasibleSets,
    check_joint_limits,
    explain_infeasible,
    feasible_at,
    feasible_orbit_set,
    feasible_orbit_sets,
    feasible_sets_all_branches,
    wrap_angle,
)

TWO_PI = 2 * math.pi
END_TOL = 1e-9  # the bound on every interval end (rad)


def _random_tips(rng, n, L1=1.0, L2=1.0):
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    r = rng.uniform(abs(L1 - L2) ** 3, (L1 + L2) ** 3, n) ** (1 / 3)
    return d * r[:, None]


def _random_limits(rng):
    """Random limits: each joint's arc 0.3 rad to past 2π (then no limit), from any start."""
    lo = rng.uniform(-4.0, 4.0, 4)
    w = rng.uniform(0.3, TWO_PI + 0.5, 4)
    w[3] = rng.uniform(2.0, TWO_PI + 0.5)  # θ4 alone removes a whole branch; keep most branches alive
    return np.stack([lo, lo + w], axis=1)


def _brute_feasible(P, theta3, elbow, shoulder, limits, L1, L2):
    res = kin.inverse_kinematics(P[:, None, :], theta3, elbow, shoulder, L1=L1, L2=L2, errors="mask")
    ok = res.valid
    if limits is not None:
        q = np.where(ok[..., None], res.q, 0.0)
        w = limits[:, 1] - limits[:, 0]
        inside = (np.remainder(q - limits[:, 0], TWO_PI) <= w) | (w >= TWO_PI)
        ok &= inside.all(axis=-1)
    return ok


def _padded(fs):
    n = len(fs)
    counts = np.diff(fs.offsets)
    m = max(int(counts.max(initial=0)), 1)
    lo = np.full((n, m), np.nan)
    hi = np.full((n, m), np.nan)
    col = np.arange(len(fs.lo)) - fs.offsets[fs.tip]
    lo[fs.tip, col] = fs.lo
    hi[fs.tip, col] = fs.hi
    return lo, hi


def _check_against_brute_force(P, elbow, shoulder, limits, rng, n_samples, L1=1.0, L2=1.0):
    fs = feasible_orbit_sets(P, (elbow, shoulder), limits, L1=L1, L2=L2)
    # structure: sorted, disjoint, inside [−π, π]
    assert np.all(fs.lo <= fs.hi) and np.all(fs.lo >= -math.pi) and np.all(fs.hi <= math.pi)
    same = fs.tip[1:] == fs.tip[:-1]
    assert np.all(fs.lo[1:][same] > fs.hi[:-1][same])
    lo, hi = _padded(fs)
    for chunk in np.array_split(np.arange(len(P)), max(1, len(P) // 500)):
        th = rng.uniform(-math.pi, math.pi, (len(chunk), n_samples))
        brute = _brute_feasible(P[chunk], th, elbow, shoulder, limits, L1, L2)
        l, h = lo[chunk][:, None, :], hi[chunk][:, None, :]
        t = th[..., None]
        inside = ((t >= l) & (t <= h)).any(axis=-1)
        near_end = (np.minimum(np.abs(t - l), np.abs(t - h)) <= END_TOL).any(axis=-1)
        bad = (inside != brute) & ~near_end
        assert not bad.any(), (
            f"{int(bad.sum())} samples disagree, first at tip {P[chunk][np.argwhere(bad)[0][0]].tolist()}, "
            f"θ3 = {th[tuple(np.argwhere(bad)[0])]!r}, brute force says {brute[tuple(np.argwhere(bad)[0])]}"
        )
    return fs


def _check_ends(P, fs, limits, L1=1.0, L2=1.0):
    """Each end: its limiting function at its bound (1e-9), its constraint violated 1e-9 outside."""
    tips = np.concatenate([fs.tip, fs.tip])
    ends = np.concatenate([fs.lo, fs.hi])
    codes = np.concatenate([fs.reason_lo, fs.reason_hi])
    outward = np.concatenate([-np.ones_like(fs.lo), np.ones_like(fs.hi)])
    real = codes != REASONS.index("wrap")
    tips, ends, codes, outward = tips[real], ends[real], codes[real], outward[real]
    if len(ends) == 0:
        return 0
    p = P[tips]
    q = kin.inverse_kinematics(p, ends, fs.elbow, fs.shoulder, L1=L1, L2=L2)  # raises if an end were infeasible
    outside_t = ends + outward * END_TOL
    # an outside point that falls in the neighbouring interval is no test
    lo, hi = _padded(fs)
    in_other = ((wrap_angle(outside_t)[:, None] >= lo[tips]) & (wrap_angle(outside_t)[:, None] <= hi[tips])).any(axis=1)
    out = kin.inverse_kinematics(p, outside_t, fs.elbow, fs.shoulder, L1=L1, L2=L2, errors="mask")
    orbit = codes == 0
    if orbit.any():
        # Fig. 3: at the orbit limit L2 |sin θ4| |sin θ3| = ρ
        rho = np.hypot(p[orbit, 0], p[orbit, 1])
        lever = L2 * np.abs(np.sin(q[orbit, 3]))
        np.testing.assert_allclose(lever * np.abs(np.sin(ends[orbit])), rho, atol=END_TOL)
        # 1e-9 outside, D < 0 (the IK refuses it), unless the two orbit intervals
        # nearly touch (α within 1e-3 of π/2), where 1e-9 rad moves D by less than
        # the IK's rounding allowance; there the angle criterion says it directly.
        alpha = kin.orbit_angle_limits(p[orbit], L1=L1, L2=L2).half_width_rad
        flat = (np.pi / 2 - alpha) < 1e-3
        dist = np.abs(np.remainder(outside_t[orbit] + np.pi / 2, np.pi) - np.pi / 2)
        assert np.all(dist[~in_other[orbit]] > alpha[~in_other[orbit]])
        steep = ~flat & ~in_other[orbit]
        assert np.all(out.status[orbit][steep] == kin.IKStatus.ORBIT_LIMIT)
    for code in np.unique(codes[~orbit]):
        sel = codes == code
        j, upper = divmod(int(code) - 1, 2)
        bound = limits[j, upper]
        # the named joint is at the named bound, modulo 2π, to 1e-9 rad; or, where
        # θj is too steep in θ3 for that (|dθj/dθ3| ≳ 1e6, within ~1e-6 m of the
        # roll axis), the crossing is within 1e-9 rad of the end: 1e-9 inside, θj
        # is within its limits (and 1e-9 outside it is not, checked below)
        off = np.abs(wrap_angle(q[sel, j] - bound)) > END_TOL
        if off.any():
            ins_t = ends[sel][off] - outward[sel][off] * END_TOL
            ins = kin.inverse_kinematics(p[sel][off], ins_t, fs.elbow, fs.shoulder, L1=L1, L2=L2, errors="mask")
            w = limits[j, 1] - limits[j, 0]
            u = np.remainder(ins.q[:, j] - limits[j, 0], TWO_PI)
            assert np.all(~ins.valid | (u <= w)), f"{REASONS[code]}: the end is not within 1e-9 rad of the crossing"
            assert off.mean() < 0.05, "only near-singular tips may be this steep"
        # and 1e-9 rad outside it is outside its arc (strictly, no tolerance)
        chk = sel & ~in_other & out.valid
        w = limits[j, 1] - limits[j, 0]
        u = np.remainder(out.q[chk, j] - limits[j, 0], TWO_PI)
        assert np.all(u > w), f"{REASONS[code]}: a point 1e-9 rad outside is still within the limits"
    return len(ends)


# --------------------------------------------------------------------------- #
# The stated conventions, one by one, against hand values
# --------------------------------------------------------------------------- #


def test_wrap_angle_returns_minus_pi_as_pi():
    np.testing.assert_array_equal(wrap_angle([-math.pi, math.pi, -3 * math.pi, 0.5, -0.5]), [math.pi, math.pi, math.pi, 0.5, -0.5])
    assert wrap_angle(TWO_PI + 1.0) == pytest.approx(1.0, abs=1e-15)
    assert wrap_angle(-TWO_PI - 1.0) == pytest.approx(-1.0, abs=1e-15)


def test_feasible_set_methods_on_a_hand_built_set():
    s = FeasibleSet(1, -1, [(-math.pi, -2.5), (-0.5, 0.25), (2.0, math.pi)],
                    [("wrap", "orbit limit"), ("shoulder_roll lower", "shoulder_roll upper"), ("elbow_roll lower", "wrap")], 0.7, "")
    assert s.branch == kin.Branch(1, -1) and not s.empty
    assert s.measure_rad() == pytest.approx((math.pi - 2.5) + 0.75 + (math.pi - 2.0), abs=1e-15)
    # the piece across the cut is joined again: [2, −2.5 + 2π]
    assert s.arcs() == [(-0.5, 0.25, "shoulder_roll lower", "shoulder_roll upper"), (2.0, -2.5 + TWO_PI, "elbow_roll lower", "orbit limit")]
    np.testing.assert_array_equal(s.contains([-0.5, 0.25, 0.26, -0.51, 2.0, 1.99, math.pi, -math.pi, -2.5, -2.49, 0.25 + TWO_PI]),
                                  [True, True, False, False, True, False, True, True, True, False, True])
    assert s.contains(0.0) is True and s.contains(1.0) is False
    d = s.as_dict()
    assert d == {"elbow": 1, "shoulder": -1, "intervals_rad": [[-math.pi, -2.5], [-0.5, 0.25], [2.0, math.pi]],
                 "bounds": [["wrap", "orbit limit"], ["shoulder_roll lower", "shoulder_roll upper"], ["elbow_roll lower", "wrap"]],
                 "theta4_rad": 0.7, "note": ""}
    assert s.describe().startswith("[-3.141592654 (wrap), -2.500000000 (orbit limit)] ∪ [-0.500000000 (shoulder_roll lower)")
    whole = FeasibleSet(1, 1, [(-math.pi, math.pi)], [("wrap", "wrap")], 0.1, "")
    assert whole.arcs() == [(-math.pi, math.pi, "wrap", "wrap")] and whole.measure_rad() == pytest.approx(TWO_PI)
    empty = FeasibleSet(1, 1, [], [], 0.1, "because")
    assert empty.empty and empty.describe() == "no feasible orbit angle (because)" and empty.measure_rad() == 0.0


def test_feasible_sets_flat_storage_and_contains():
    fs = FeasibleSets(1, 1, tip=np.array([0, 0, 2]), lo=np.array([-1.0, 2.0, 0.5]), hi=np.array([-0.5, 3.0, 0.5]),
                      reason_lo=np.array([0, 1, 5]), reason_hi=np.array([0, 2, 6]), offsets=np.array([0, 2, 2, 3]),
                      theta4_rad=np.array([0.1, 0.2, 0.3]), theta4_ok=np.array([True, False, True]))
    assert len(fs) == 3
    np.testing.assert_array_equal(fs.contains(np.array([-0.5, 0.0, 0.5])), [True, False, True])
    np.testing.assert_array_equal(fs.contains(np.array([-1.0 + TWO_PI, 0.0, 0.5 - TWO_PI])), [True, False, True])
    np.testing.assert_array_equal(fs.contains(2.5), [True, False, False])
    s0, s1, s2 = fs[0], fs[1], fs[2]
    assert s0.intervals == [(-1.0, -0.5), (2.0, 3.0)] and s0.reasons == [(REASONS[0], REASONS[0]), (REASONS[1], REASONS[2])]
    assert s1.empty and "elbow_pitch" in s1.note and s1.theta4_rad == 0.2
    assert s2.intervals == [(0.5, 0.5)] and s2.reasons == [(REASONS[5], REASONS[6])] and s2.note == ""
    fs = FeasibleSets(1, 1, fs.tip[:2], fs.lo[:2], fs.hi[:2], fs.reason_lo[:2], fs.reason_hi[:2],
                      np.array([0, 2, 2, 2]), fs.theta4_rad, np.array([True, True, True]))
    assert fs[2].note == "no orbit angle satisfies the orbit limit and every joint limit"


def test_the_tolerances_of_the_module_notes():
    """A joint within 1e-12 rad of its arc is inside, on either side of it; 1e-9 rad away it is not;
    θ3 within α + 1e-12 of 0 is orbit-feasible, α + 1e-9 is not."""
    p = [0.2, 0.1, 1.2]
    alpha = float(kin.orbit_angle_limits(p).half_width_rad)
    assert feasible_at(p, alpha + 5e-13) and not feasible_at(p, alpha + 1e-9)
    assert feasible_at(p, math.pi - alpha - 5e-13) and not feasible_at(p, math.pi - alpha - 1e-9)
    q1 = float(kin.inverse_kinematics(p, 0.1, 1, 1)[0])
    wide = [-9, 9]
    for lo_hi, ok in (([q1 + 5e-13, q1 + 1], True), ([q1 + 1e-9, q1 + 1], False),
                      ([q1 - 1, q1 - 5e-13], True), ([q1 - 1, q1 - 1e-9], False),
                      ([q1 + TWO_PI - 0.5, q1 + TWO_PI + 0.5], True)):
        assert feasible_at(p, 0.1, (1, 1), [lo_hi, wide, wide, wide]) is ok, lo_hi
    # a pair of width 2π is no limit, even with the joint outside [lo, hi] as written
    assert feasible_at(p, 0.1, (1, 1), [[q1 + 1.0, q1 + 1.0 + TWO_PI], wide, wide, wide])


def test_feasible_at_is_false_inside_the_inner_shell_and_broadcasts():
    L1, L2 = 0.7, 1.3  # reachable distances [0.6, 2.0]
    assert feasible_at([0.0, 0.3, 0.0], 0.0, L1=L1, L2=L2) is False
    assert feasible_at([0.0, 0.3, 2.0], 0.0, L1=L1, L2=L2) is False
    assert feasible_at([0.0, 1.0, 0.3], 0.0, L1=L1, L2=L2) is True
    out = feasible_at([[0.2, 0.1, 1.2]], [0.0, 1.0, math.pi])
    assert out.shape == (3,) and out.tolist() == [True, False, True]


def test_explain_infeasible_names_each_blocking_bound():
    p = [0.2, 0.1, 1.2]
    alpha = float(kin.orbit_angle_limits(p).half_width_rad)
    text = explain_infeasible(p, 1.0 + TWO_PI, (1, 1))
    assert text == f"orbit limit (Fig. 3): θ3 = 1 rad is outside |θ3| <= {alpha:.6g} or |θ3 − π| <= {alpha:.6g}"
    q = kin.inverse_kinematics(p, 0.1, 1, 1)
    limits = [[-9, 9], [q[1] + 0.1, q[1] + 0.2], [-9, 9], [-9, 9]]
    text = explain_infeasible(p, 0.1, (1, 1), limits)
    assert text == f"shoulder_pitch = {q[1]:.6g} rad is outside its limits [{q[1] + 0.1:g}, {q[1] + 0.2:g}] (mod 2π)"
    assert explain_infeasible([3.0, 0.0, 0.0], 0.0) == "tip [3.0, 0.0, 0.0] is unreachable"
    assert explain_infeasible(p, 0.1 - TWO_PI, (1, 1)) == ""


def test_empty_note_names_the_joints_alone_or_together():
    p = [-0.8, 1.0, 0.6]  # complete orbit capability
    th = np.linspace(-math.pi, math.pi, 2001)
    q = kin.inverse_kinematics(np.broadcast_to(p, (len(th), 3)), th, 1, 1)
    wide = [-9, 9]
    # θ3 limited to [−0.3, 0.3] and θ2 limited to where θ3 is outside [−0.5, 0.5]: together empty
    outside = np.abs(th) > 0.5
    t2 = q[outside, 1]
    lim2 = [float(t2.min()), float(t2.max())]
    inside = (np.remainder(q[:, 1] - lim2[0], TWO_PI) <= lim2[1] - lim2[0])
    if inside[np.abs(th) <= 0.3].any():
        pytest.skip("θ2's range over |θ3| > 0.5 covers |θ3| <= 0.3 at this tip")
    s = feasible_orbit_set(p, (1, 1), [wide, lim2, [-0.3, 0.3], wide])
    assert s.empty and s.note == "the limits of shoulder_pitch, elbow_roll together exclude every orbit-feasible angle"
    s = feasible_orbit_set(p, (1, 1), [[0.0, 0.0], [0.0, 0.0], wide, wide])
    assert s.empty and s.note.startswith("the limits of shoulder_roll, shoulder_pitch each alone")


# --------------------------------------------------------------------------- #
# Brute force at many tips, with and without limits
# --------------------------------------------------------------------------- #
@pytest.mark.parametrize("L1, L2", [(1.0, 1.0), (1.0, 0.7), (0.6, 1.0)])
def test_intervals_match_brute_force_at_1e3_tips(rng, L1, L2):
    P = _random_tips(rng, 1000, L1, L2)
    n_ends = 0
    for b in kin.BRANCHES:
        fs = _check_against_brute_force(P, b.elbow, b.shoulder, None, rng, 400, L1, L2)
        n_ends += _check_ends(P, fs, None, L1, L2)
        limits = _random_limits(rng)
        fs = _check_against_brute_force(P, b.elbow, b.shoulder, limits, rng, 400, L1, L2)
        n_ends += _check_ends(P, fs, limits, L1, L2)
    assert n_ends > 2000  # the check had real ends to look at


@pytest.mark.slow
def test_intervals_match_brute_force_at_1e4_tips(rng):
    """The issue's acceptance: ≥ 10⁴ random tips, with and without random joint limits."""
    P = _random_tips(rng, 10_000)
    reasons_seen = set()
    for b in kin.BRANCHES:
        fs = _check_against_brute_force(P, b.elbow, b.shoulder, None, rng, 300)
        _check_ends(P, fs, None)
        limits = _random_limits(rng)
        fs = _check_against_brute_force(P, b.elbow, b.shoulder, limits, rng, 300)
        _check_ends(P, fs, limits)
        reasons_seen |= set(fs.reason_lo.tolist()) | set(fs.reason_hi.tolist())
    assert len(reasons_seen) >= 6


@pytest.mark.parametrize("L1, L2", [(1.0, 1.0), (1.0, 0.7), (0.6, 1.0)])
def test_near_singular_tips_match_brute_force(rng, L1, L2):
    """Tips 1e-13 … 1e-3 (relative) from the outer and inner shells, near the roll axis, near z = 0."""
    n = 150
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    sets = [
        d * ((L1 + L2) * (1 - 10 ** rng.uniform(-13, -3, n)))[:, None],
        d * (abs(L1 - L2) + (L1 + L2) * 10 ** rng.uniform(-13, -3, n))[:, None],
        np.column_stack([10 ** rng.uniform(-6, -3, n) * rng.choice([-1, 1], n), 10 ** rng.uniform(-6, -3, n), rng.uniform(-1, 1, n) * (L1 + L2)]),
        np.column_stack([d[:, :2] / np.linalg.norm(d[:, :2], axis=1)[:, None] * rng.uniform(abs(L1 - L2), L1 + L2, n)[:, None], 10 ** rng.uniform(-14, -4, n)]),
    ]
    P = np.concatenate(sets)
    r = np.linalg.norm(P, axis=1)
    P = P[(r <= L1 + L2) & (r >= abs(L1 - L2))]
    for b in kin.BRANCHES:
        for limits in (None, _random_limits(rng)):
            fs = _check_against_brute_force(P, b.elbow, b.shoulder, limits, rng, 400, L1, L2)
            _check_ends(P, fs, limits, L1, L2)


def test_dense_sampling_near_every_end(rng):
    """Samples packed around each end (±1e-8 … ±1e-3 rad) agree with the brute force too."""
    P = _random_tips(rng, 300)
    limits = np.array([[-1.0, 1.5], [-2.0, 0.4], [-2.5, 2.9], [-3.0, 3.0]])
    for b in kin.BRANCHES:
        fs = feasible_orbit_sets(P, b, limits)
        lo, hi = _padded(fs)
        offs = np.concatenate([-np.logspace(-3, -8, 12), np.logspace(-8, -3, 12)])
        ends = np.concatenate([fs.lo, fs.hi])
        tips = np.concatenate([fs.tip, fs.tip])
        th = wrap_angle(ends[:, None] + offs)
        brute = _brute_feasible(P[tips], th, b.elbow, b.shoulder, limits, 1.0, 1.0)
        inside = ((th[..., None] >= lo[tips][:, None, :]) & (th[..., None] <= hi[tips][:, None, :])).any(-1)
        np.testing.assert_array_equal(inside, brute)


# --------------------------------------------------------------------------- #
# Closed-form special cases
# --------------------------------------------------------------------------- #
def test_without_limits_it_is_the_fig3_set_split_at_the_cut(rng):
    P = _random_tips(rng, 200)
    lim = kin.orbit_angle_limits(P)
    for i, p in enumerate(P):
        s = feasible_orbit_set(p, (1, -1))
        if lim.full_circle[i]:
            assert s.intervals == [(-math.pi, math.pi)] and s.reasons == [("wrap", "wrap")]
            continue
        a = float(lim.half_width_rad[i])
        expected = [(-math.pi, -math.pi + a), (-a, a), (math.pi - a, math.pi)]
        np.testing.assert_allclose(s.intervals, expected, atol=1e-15)
        assert s.reasons == [("wrap", "orbit limit"), ("orbit limit", "orbit limit"), ("orbit limit", "wrap")]


def test_a_limit_of_width_2pi_is_no_limit_and_limits_are_mod_2pi(rng):
    P = _random_tips(rng, 50)
    wide = [[-5.0, -5.0 + TWO_PI]] * 4
    for b in kin.BRANCHES:
        a = feasible_orbit_sets(P, b, None)
        c = feasible_orbit_sets(P, b, wide)
        np.testing.assert_array_equal(a.lo, c.lo)
        np.testing.assert_array_equal(a.hi, c.hi)
    limits = np.array([[-1.0, 1.5], [-2.0, 0.4], [-2.5, 2.9], [-3.0, 3.0]])
    shifted = limits + TWO_PI * np.array([[1], [-2], [3], [0]])
    for b in kin.BRANCHES:
        a = feasible_orbit_sets(P, b, limits)
        c = feasible_orbit_sets(P, b, shifted)
        np.testing.assert_allclose(a.lo, c.lo, atol=1e-12)
        np.testing.assert_allclose(a.hi, c.hi, atol=1e-12)
        np.testing.assert_array_equal(a.reason_lo, c.reason_lo)


def test_elbow_roll_limit_intersects_directly():
    p = [0.2, 0.1, 1.2]  # two orbit intervals, ±α and π ± α, α ≈ 0.2334
    a = float(kin.orbit_angle_limits(np.array(p)).half_width_rad)
    limits = [[-10, 10], [-10, 10], [-0.1, 3.0], [-10, 10]]
    s = feasible_orbit_set(p, (1, 1), limits)
    np.testing.assert_allclose(s.intervals, [(-0.1, a), (math.pi - a, 3.0)], atol=1e-15)
    assert s.reasons == [("elbow_roll lower", "orbit limit"), ("orbit limit", "elbow_roll upper")]


@pytest.mark.parametrize(
    "l3, intervals, reasons",
    [
        # ends at π itself: a real bound, not the cut
        ([0.0, math.pi], [(0.0, math.pi)], [("elbow_roll lower", "elbow_roll upper")]),
        # crosses the cut: split at ±π, the split ends labelled "wrap"
        ([3.0, 4.0], [(-math.pi, 4.0 - TWO_PI), (3.0, math.pi)], [("wrap", "elbow_roll upper"), ("elbow_roll lower", "wrap")]),
        # starts at −π ≡ π: the point π is reported as [π, π], −π only as a split end
        ([-math.pi, 0.0], [(-math.pi, 0.0), (math.pi, math.pi)], [("wrap", "elbow_roll upper"), ("elbow_roll lower", "wrap")]),
        # a locked elbow roll
        ([1.0, 1.0], [(1.0, 1.0)], [("elbow_roll lower", "elbow_roll lower")]),
    ],
)
def test_intervals_at_the_cut(l3, intervals, reasons):
    p = [-0.8, 1.0, 0.6]  # complete orbit capability: only the θ3 limit bounds the set
    s = feasible_orbit_set(p, (1, 1), [[-9, 9], [-9, 9], l3, [-9, 9]])
    np.testing.assert_allclose(s.intervals, intervals, atol=1e-15)
    assert s.reasons == reasons
    assert s.contains(math.pi) == (l3[1] >= math.pi or l3[0] <= -math.pi)
    # as arcs on the circle: one arc from lo to hi, whatever the 2π-shift of the limits
    ((lo, hi, rl, rh),) = s.arcs()
    assert (rl, rh) == ("elbow_roll lower", "elbow_roll upper") or l3[0] == l3[1]
    np.testing.assert_allclose([hi - lo, np.cos(lo), np.sin(lo)], [l3[1] - l3[0], np.cos(l3[0]), np.sin(l3[0])], atol=1e-15)


def test_elbow_pitch_limit_removes_the_whole_branch():
    p = [-0.8, 1.0, 0.6]
    t4 = kin.inverse_kinematics(p, 0.0, 1, 1)[3]
    limits = [[-10, 10], [-10, 10], [-10, 10], [t4 + 1e-6, t4 + 1.0]]
    s = feasible_orbit_set(p, (1, 1), limits)
    assert s.empty and "elbow_pitch" in s.note
    assert not feasible_at(p, 0.3, (1, 1), limits)
    limits[3][0] = t4  # inclusive
    assert feasible_orbit_set(p, (1, 1), limits).intervals == [(-math.pi, math.pi)]


def test_a_locked_shoulder_roll_gives_isolated_points():
    """lo = hi: θ1 fixed, so the feasible θ3 are the isolated roots of θ1(θ3) = lo."""
    p = [-0.8, 1.0, 0.6]
    th = np.linspace(-math.pi, math.pi, 20001)
    t1 = kin.inverse_kinematics(np.broadcast_to(p, (len(th), 3)), th, -1, 1)[:, 0]
    target = float(kin.inverse_kinematics(p, 0.7, -1, 1)[0])
    s = feasible_orbit_set(p, (-1, 1), [[target, target], [-9, 9], [-9, 9], [-9, 9]])
    assert s.intervals and all(0.0 <= hi - lo < 1e-12 for lo, hi in s.intervals)
    assert any(abs(lo - 0.7) < END_TOL for lo, _ in s.intervals)
    for lo, _ in s.intervals:
        q = kin.inverse_kinematics(p, lo, -1, 1)
        assert abs(q[0] - target) < END_TOL
    # as many roots as sign changes of θ1 − target on the fine grid
    assert len(s.intervals) == np.count_nonzero(np.diff(np.sign(t1 - target)))


def test_singular_tips():
    # on the shoulder roll axis: θ3 ∈ {0, π} only
    s = feasible_orbit_set([0.0, 0.0, 1.5], (1, 1))
    assert s.intervals == [(0.0, 0.0), (math.pi, math.pi)]
    # fully extended: θ1, θ2 do not depend on θ3, so a θ1 limit keeps all or nothing
    p = [0.0, 2.0, 0.0]
    assert feasible_orbit_set(p, (1, 1)).intervals == [(-math.pi, math.pi)]
    q = kin.inverse_kinematics(p, 0.0, 1, 1)
    ok = [[q[0] - 0.1, q[0] + 0.1], [-9, 9], [-9, 9], [-9, 9]]
    assert feasible_orbit_set(p, (1, 1), ok).intervals == [(-math.pi, math.pi)]
    no = [[q[0] + 0.1, q[0] + 0.2], [-9, 9], [-9, 9], [-9, 9]]
    s = feasible_orbit_set(p, (1, 1), no)
    assert s.empty and s.note == "the shoulder_roll limits alone exclude every orbit-feasible angle"
    # folded onto the shoulder (L1 = L2): θ1 = θ2 = 0 by convention
    s = feasible_orbit_set([0.0, 0.0, 0.0], (-1, 1), [[-0.1, 0.1], [-0.1, 0.1], [-9, 9], [-4, 4]])
    assert s.intervals == [(-math.pi, math.pi)]


def test_feasible_at_agrees_with_the_intervals(rng):
    P = _random_tips(rng, 300)
    limits = np.array([[-1.0, 1.5], [-2.0, 0.4], [-2.5, 2.9], [-3.0, 3.0]])
    th = rng.uniform(-4 * math.pi, 4 * math.pi, 300)  # any 2π-equivalent
    for b in kin.BRANCHES:
        fs = feasible_orbit_sets(P, b, limits)
        np.testing.assert_array_equal(feasible_at(P, th, b, limits), fs.contains(th))
        # every end is feasible (inclusive)
        assert np.all(feasible_at(P[fs.tip], fs.lo, b, limits))
        assert np.all(feasible_at(P[fs.tip], fs.hi, b, limits))
    assert feasible_at([5.0, 0.0, 0.0], 0.0) is False  # unreachable: nothing is feasible


def test_all_branches_and_describe():
    sets = feasible_sets_all_branches([0.2, 0.1, 1.2], [[-1, 1], [-2, 0.5], [-2.5, 2.9], [-3, 3]])
    assert list(sets) == list(kin.BRANCHES)
    d = sets[kin.Branch(1, 1)].as_dict()
    assert set(d) >= {"elbow", "shoulder", "intervals_rad", "bounds"}
    assert "shoulder_roll" in sets[kin.Branch(1, 1)].describe()
    text = explain_infeasible([0.2, 0.1, 1.2], 1.0, (1, 1), [[-1, 1], [-2, 0.5], [-2.5, 2.9], [-3, 3]])
    assert text.startswith("orbit limit (Fig. 3)")
    assert explain_infeasible([0.2, 0.1, 1.2], 0.0, (1, 1)) == ""


@pytest.mark.parametrize(
    "limits, match",
    [
        ([[0, 1]] * 3, "4 \\[lo, hi\\] pairs"),
        ([[0, 1, 2]] * 4, "4 \\[lo, hi\\] pairs"),
        ([[0, 1], [0, 1], [2, 1], [0, 1]], "elbow_roll limits need lo <= hi"),
        ([[0, 1], [0, math.inf], [0, 1], [0, 1]], "shoulder_pitch limits must be finite"),
        ([[0, 1], [0, 1], [0, 1], [math.nan, 1]], "elbow_pitch limits must be finite"),
        ("abc", "pairs"),
    ],
)
def test_bad_limits_raise_one_line(limits, match):
    with pytest.raises(ValueError, match=match) as exc:
        check_joint_limits(limits)
    assert "\n" not in str(exc.value)


def test_unreachable_and_bad_input_raise():
    with pytest.raises(kin.UnreachableError, match="reachable distances"):
        feasible_orbit_set([3.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="finite"):
        feasible_at([math.nan, 0.0, 0.0], 0.0)
    with pytest.raises(ValueError, match="elbow must be"):
        feasible_orbit_set([1.0, 0.0, 0.0], (0, 1))


def test_reason_names_are_the_joint_names():
    assert REASONS[0] == "orbit limit" and REASONS[-1] == "wrap"
    assert {r.split()[0] for r in REASONS[1:-1]} == set(JOINT_NAMES)

