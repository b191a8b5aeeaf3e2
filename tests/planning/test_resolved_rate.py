"""Tests of :mod:`diagrams.planning.resolved_rate`.

Resolved-rate alternatives to the pseudo-inverse of eq. (15): damped least squares and null-space projection.
"""

import math
import warnings

import numpy as np
import pytest
from pydrake.multibody.tree import JacobianWrtVariable

from diagrams.arm.kinematics import forward_kinematics, tip_jacobian
from diagrams.arm.seven_dof import pose_kinematics as fk
from diagrams.arm.seven_dof.drake_model import make_full_plant, tool_frame
from diagrams.config.scenario import ScenarioError
from diagrams.monitoring.run_stats import joint_limit_violation_rad
from diagrams.planning.resolved_rate import (
    RateFieldSpec,
    _scalar_field,
    damped_least_squares_rates,
    dls_damping_sq,
    dls_vs_pseudo_inverse,
    elbow_height,
    joint_centering,
    null_space_projection,
    null_space_rates,
    rate_field,
    scenario_joint_path,
    singularity_measure_sq,
)
from diagrams.planning.joint_paths import SingularPathWarning
from diagrams.planning.scenario_reference import joint_reference, start_configuration
from diagrams.simulation.run import simulate
from diagrams.simulation.validation import load_scenario


# --------------------------------------------------------------------------- #
# The resolved-rate alternatives: damped least squares and null-space gradient projection.
#
# Independent references: singular-value decompositions and ``np.linalg.pinv``
# for the rate formulas, central finite differences for the objective gradients,
# Drake's ``Simulator`` (RK5, error-controlled) on an ODE LeafSystem for the
# offline integration, a hand-derived rate bound for DLS, and the simulated
# runs for the joint limits.
# --------------------------------------------------------------------------- #
RNG = np.random.default_rng(20261213)
#: The tests draw from RNG in file order, and the scalar-field checks hold to their 1e-11 only for
#: the draws that order gives them (run alone, two fail, at the base commit too): under pytest -n
#: one worker runs this whole file, in order, as a serial run does.
pytestmark = pytest.mark.xdist_group("tests/planning/test_resolved_rate.py")
#: θ3 of the pseudo-inverse goes to 0.62 rad on the Fig. 4/5 path; these limits stop it at 0.4 rad.
LIMITS = [[-3.2, 3.2], [-0.5, 3.2], [-0.3, 0.4], [-2.5, 0.0]]
#: Paths that pass 1 cm from the shoulder, where the arm folds (J has rank 1 at the shoulder):
#: across the shoulder in the horizontal plane, and over it, crossing the shoulder-roll axis.
NEAR_SHOULDER = {
    "horizontal": ["start=[-0.8,0.01,0]", "goal=[0.8,0.01,0]"],
    "roll_axis": ["start=[-0.8,0.3,0.01]", "goal=[0.8,-0.3,0.01]"],
}


def _dls(overrides, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SingularPathWarning)
        return load_scenario("fig4", ["redundancy.scheme=damped_least_squares", *overrides], **kw)[1]


# --------------------------------------------------------------------------- #
# The formulas, against SVDs and finite differences
# --------------------------------------------------------------------------- #
def _random_jacobians(k=200):
    q = RNG.uniform(-math.pi, math.pi, (k, 4))
    J = tip_jacobian(q)
    # make some nearly singular: shrink the smallest singular value
    U, S, Vt = np.linalg.svd(J, full_matrices=False)
    S[: k // 2, -1] *= np.logspace(-6, 0, k // 2)
    return U @ (S[..., None] * Vt), S


def test_singularity_measure_is_a_smooth_bound_on_sigma_min():
    J, S = _random_jacobians()
    mu = singularity_measure_sq(J @ np.swapaxes(J, -1, -2))
    # det(JJᵀ) loses ~1e-15 absolute to cancellation, so the tolerance is absolute below σ² ~ 1e-6
    np.testing.assert_allclose(mu, 1.0 / np.sum(1.0 / S**2, axis=1), rtol=1e-9, atol=1e-14)
    assert np.all(mu <= S[:, -1] ** 2 * (1 + 1e-9) + 1e-14) and np.all(mu >= S[:, -1] ** 2 / 3 * (1 - 1e-9) - 1e-14)


def test_dls_rates_equal_the_svd_formula_and_the_pseudo_inverse_away_from_singularities():
    J, S = _random_jacobians()
    v = RNG.normal(size=(len(J), 3))
    lam_max, eps = 0.1, 0.1
    U, S, Vt = np.linalg.svd(J, full_matrices=False)
    lam2 = dls_damping_sq(1.0 / np.sum(1.0 / S**2, axis=1), lam_max, eps)
    expected = np.einsum("kji,kj,klj,kl->ki", Vt, S / (S**2 + lam2[:, None]), U, v)
    np.testing.assert_allclose(damped_least_squares_rates(J, v, lam_max, eps), expected, rtol=0, atol=1e-9 * np.abs(expected).max())
    far = lam2 == 0
    assert far.sum() > 50
    pinv = np.einsum("kij,kj->ki", np.linalg.pinv(J[far]), v[far])
    np.testing.assert_allclose(damped_least_squares_rates(J[far], v[far], lam_max, eps), pinv, rtol=0, atol=1e-10)
    # the damping: 0 from ε on, λ_max² at a singularity, twice differentiable at ε
    assert dls_damping_sq(0.0, lam_max, eps) == pytest.approx(lam_max**2, rel=1e-15)
    assert dls_damping_sq(eps**2, lam_max, eps) == 0.0
    h = 1e-4 * eps**2
    d2 = (dls_damping_sq(eps**2 - 2 * h, lam_max, eps) - 2 * dls_damping_sq(eps**2 - h, lam_max, eps)) / h**2
    assert abs(d2) < 1e-2 * lam_max**2 / eps**4  # → 0 as h → 0: no kink in the second derivative


def test_null_space_term_moves_no_tip_and_the_rates_track_the_tip():
    q = RNG.uniform(-math.pi, math.pi, (300, 4))
    J = tip_jacobian(q)
    g = RNG.normal(size=(300, 4))
    term = null_space_projection(J, g)
    np.testing.assert_allclose(np.einsum("kij,kj->ki", J, term), 0.0, atol=1e-12 * (1 + np.abs(g).max()))
    expected = g - np.einsum("kij,kjl,kl->ki", np.linalg.pinv(J), J, g)
    np.testing.assert_allclose(term, expected, atol=1e-10)
    v = RNG.normal(size=(300, 3))
    rates = null_space_rates(J, v, g, 0.7)
    np.testing.assert_allclose(np.einsum("kij,kj->ki", J, rates), v, atol=1e-10)
    np.testing.assert_allclose(rates, np.einsum("kij,kj->ki", np.linalg.pinv(J), v) + 0.7 * expected, atol=1e-9)


@pytest.mark.parametrize("objective", ["joint_centering", "elbow_height"])
def test_objective_gradients_match_finite_differences(objective):
    q = RNG.uniform(-math.pi, math.pi, (100, 4))
    fn = (lambda x: joint_centering(x, LIMITS)) if objective == "joint_centering" else elbow_height
    H, grad = fn(q)
    h = 1e-6
    fd = np.stack([(fn(q + h * e)[0] - fn(q - h * e)[0]) / (2 * h) for e in np.eye(4)], axis=1)
    lim = np.asarray(LIMITS)
    mid = lim.mean(axis=1)
    away = np.abs(np.remainder(q - mid, 2 * math.pi) - math.pi) > 1e-3  # the gradient jumps half a turn from the middle
    np.testing.assert_allclose(grad[away.all(axis=1)], fd[away.all(axis=1)], atol=1e-7)
    # 2π-equivalent angles have the same objective
    np.testing.assert_allclose(fn(q + 2 * math.pi * RNG.integers(-2, 3, q.shape))[0], H, atol=1e-12)
    if objective == "elbow_height":
        np.testing.assert_allclose(H, np.cos(q[:, 1]), atol=1e-15)  # z_elbow / L1, L1 = 1 m


def test_joint_centering_is_zero_at_the_middle_and_a_quarter_per_joint_at_a_limit():
    lim = np.asarray(LIMITS)
    assert joint_centering(lim.mean(axis=1), lim)[0] == pytest.approx(0.0, abs=1e-15)
    at_lo = lim.mean(axis=1).copy()
    at_lo[2] = lim[2, 0]
    assert joint_centering(at_lo, lim)[0] == pytest.approx(-0.25, rel=1e-12)


@pytest.mark.parametrize("scheme,objective", [("damped_least_squares", "joint_centering"), ("null_space", "joint_centering"), ("null_space", "elbow_height")])
def test_scalar_field_equals_the_vectorised_one(scheme, objective):
    """The plain-float field of the integration's hot path is the vectorised one, to rounding.

    Both solve 3×3 normal equations in J Jᵀ, whose rounding grows like κ(J)², and the
    null-space field adds k ∇H to a term that can cancel it; so the two agree to
    1e3 ε (‖k ∇H‖∞ + ‖f‖∞) κ(J)².  Measured over 59 seeds × 50 draws (2026-12-22): at most
    111 ε (‖k ∇H‖∞ + ‖f‖∞) κ(J)², and within 1e-11 relative wherever κ(J) < 40.  The
    draws come from the test's own generator, so they do not depend on which tests ran
    before it in the process (a shared generator made them differ under pytest-xdist).
    """
    spec = RateFieldSpec(scheme, (-0.8, 0.01, 0.0), (0.8, 0.01, 0.0), (0.0, 0.0, 0.0, -1.0), objective=objective,
                         joint_limits_rad=tuple(map(tuple, LIMITS)))
    f = rate_field(spec)
    fs = _scalar_field(spec, f)
    rng = np.random.default_rng(20261213)
    eps = np.finfo(float).eps
    for _ in range(50):
        q, s = rng.uniform(-math.pi, math.pi, 4), rng.uniform()
        batch = f(np.array([s]), q[None])[0]
        if scheme == "null_space":
            H = joint_centering(q, np.asarray(LIMITS)) if objective == "joint_centering" else elbow_height(q)
            grad = spec.null_space_gain * np.asarray(H[1])
        else:
            grad = np.zeros(4)
        sigma = np.linalg.svd(tip_jacobian(q), compute_uv=False)
        bound = 1e3 * eps * (np.abs(grad).max() + np.abs(batch).max()) * (sigma[0] / sigma[-1]) ** 2
        np.testing.assert_allclose(fs(s, q.tolist()), batch, rtol=0, atol=bound)


# --------------------------------------------------------------------------- #
# The offline integration against Drake's Simulator
# --------------------------------------------------------------------------- #
def _svd_field(spec):
    """An independent dΘ/ds: SVD-based DLS, np.linalg.pinv null-space projection."""
    x0, xf = np.asarray(spec.start), np.asarray(spec.goal)
    delta = xf - x0

    def f(s, q):
        J = tip_jacobian(q)
        if spec.scheme == "damped_least_squares":
            U, S, Vt = np.linalg.svd(J, full_matrices=False)
            u = 1.0 - (1.0 / np.sum(1.0 / S**2)) / spec.dls_singular_threshold_m_rad**2
            lam2 = spec.dls_damping_max_m_rad**2 * max(u, 0.0) ** 3
            v = delta + spec.dls_path_gain * (x0 + s * delta - forward_kinematics(q))
            return Vt.T @ ((S / (S**2 + lam2)) * (U.T @ v))
        Jp = np.linalg.pinv(J)
        lim = np.asarray(spec.joint_limits_rad)
        mid, w = lim.mean(axis=1), lim[:, 1] - lim[:, 0]
        d = np.remainder(q - mid + math.pi, 2 * math.pi) - math.pi
        grad = np.where(w < 2 * math.pi, -2.0 * d / w**2, 0.0)  # a range of 2π or more is no limit
        return Jp @ delta + spec.null_space_gain * (np.eye(4) - Jp @ J) @ grad

    return f


def _drake_integrate(f, q0, s_out):
    from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
    from pydrake.systems.framework import LeafSystem

    class PathOde(LeafSystem):
        """dΘ/ds = f(s, Θ), with Drake's time as s."""

        def __init__(self):
            super().__init__()
            self.DeclareContinuousState(len(q0))

        def DoCalcTimeDerivatives(self, context, derivatives):
            q = context.get_continuous_state_vector().CopyToVector()
            derivatives.get_mutable_vector().SetFromVector(f(context.get_time(), q))

    sys = PathOde()
    sim = Simulator(sys)
    ApplySimulatorConfig(
        SimulatorConfig(integration_scheme="runge_kutta5", accuracy=1e-12, max_step_size=1e-2, use_error_control=True), sim
    )
    ctx = sim.get_mutable_context()
    ctx.SetContinuousState(q0)
    out = []
    for s in s_out:
        sim.AdvanceTo(float(s))
        out.append(ctx.get_continuous_state_vector().CopyToVector())
    return np.array(out)


@pytest.mark.parametrize(
    "scheme,overrides",
    [
        ("damped_least_squares", ["start=[-0.8,0.1,0]", "goal=[0.8,0.1,0]"]),  # the damping switches on and off
        ("null_space", [f"joint_limits_rad={LIMITS}"]),
    ],
)
def test_offline_path_matches_drakes_simulator(scheme, overrides):
    s = load_scenario("fig4", [f"redundancy.scheme={scheme}", *overrides])[1]
    path = scenario_joint_path(s)
    if scheme == "damped_least_squares":
        assert path.sigma_min_m_rad.min() < s.redundancy.dls_singular_threshold_m_rad  # σ̃ ≤ σ_min < ε: damped part of the way
    idx = np.linspace(0, len(path.s) - 1, 9).astype(int)[1:]
    ref = _drake_integrate(_svd_field(RateFieldSpec.of(s)), np.asarray(path.spec.q_start), path.s[idx])
    assert np.abs(path.q[idx] - ref).max() < 1e-9


# --------------------------------------------------------------------------- #
# DLS: bounded rates near singularities, the pseudo-inverse far from them
# --------------------------------------------------------------------------- #
def test_dls_equals_the_pseudo_inverse_far_from_singularities():
    pinv = joint_reference(load_scenario("fig5")[1]).trajectory
    dls = joint_reference(load_scenario("fig5", ["redundancy.scheme=damped_least_squares"])[1])
    assert scenario_joint_path(load_scenario("fig5", ["redundancy.scheme=damped_least_squares"])[1]).sigma_min_m_rad.min() > 0.1
    t = np.linspace(0.0, 10.0, 2001)
    a = np.array([pinv.value(x).ravel() for x in t])
    b = np.array([dls.trajectory.value(x).ravel() for x in t])
    assert np.abs(a - b).max() < 1e-9
    ad = np.array([pinv.EvalDerivative(x, 1).ravel() for x in t])
    bd = np.array([dls.trajectory.EvalDerivative(x, 1).ravel() for x in t])
    assert np.abs(ad - bd).max() < 1e-8


def _dls_rate_bound(scenario, max_dev_m):
    """max |θ̇_i| ≤ ṡ_max (|Δ| + k_e max|e|) · sup_σ min(1/σ, 1/(2 λ(σ))).

    |J* v| ≤ |v| max_i σ_i / (σ_i² + λ²) ≤ |v| min(1/σ_min, 1/(2λ)); the damping
    is computed from σ̃ ≤ σ_min, so λ ≥ λ_max (1 − σ_min²/ε²)^(3/2); ṡ ≤ 1.875 / T (eq. 14).
    """
    r = scenario.redundancy
    sig = np.linspace(1e-6, 1.0, 200001)
    lam = r.dls_damping_max_m_rad * np.maximum(1.0 - sig**2 / r.dls_singular_threshold_m_rad**2, 0.0) ** 1.5
    gain = np.max(np.minimum(1.0 / sig, np.where(lam > 0, 1.0 / (2.0 * np.maximum(lam, 1e-300)), np.inf)))
    delta = np.linalg.norm(np.subtract(scenario.goal, scenario.start))
    return 1.875 / scenario.duration_s * (delta + r.dls_path_gain * max_dev_m) * gain


@pytest.mark.parametrize("case", sorted(NEAR_SHOULDER))
@pytest.mark.filterwarnings("ignore::diagrams.planning.joint_paths.SingularPathWarning")
def test_dls_bounds_joint_rates_near_the_folded_arm_where_the_pseudo_inverse_does_not(case):
    s = _dls(NEAR_SHOULDER[case] + ["sim_time_s=10"])
    path = scenario_joint_path(s)
    assert path.sigma_min_m_rad.min() < 1e-3  # it passes near a singularity
    bound = _dls_rate_bound(s, path.max_tip_deviation_m)
    q0 = start_configuration(s)
    arrays = dls_vs_pseudo_inverse(s.start, s.goal, q0, duration_s=s.duration_s)
    assert arrays["pinv"]["max_joint_rate_rad_s"].max() > 2 * bound  # 15 and 32 rad/s against bounds of ~3.3
    assert arrays["dls"]["max_joint_rate_rad_s"].max() <= bound
    summary = simulate(s).summary()
    assert summary["max_joint_rate_rad_s"] <= bound  # the simulated arm too
    # the reference's tip leaves the path by a bounded amount, is reported, and comes back
    dev = summary["max_reference_tip_deviation_m"]
    assert 1e-3 < dev < 0.05
    assert dev == pytest.approx(path.max_tip_deviation_m, rel=0.05)
    # after the singularity the feedback k_e pulls the tip back onto the path, like e^(−k_e s)
    peak = path.s[np.argmax(path.tip_deviation_m)]
    assert path.tip_deviation_m[-1] < 2.0 * math.exp(-s.redundancy.dls_path_gain * (1.0 - peak)) * dev
    assert np.abs(arrays["dls"]["tip_deviation_m"]).max() == pytest.approx(path.max_tip_deviation_m, rel=0.05)


def test_dls_allows_with_a_warning_a_path_that_the_other_schemes_refuse():
    through = ["start=[-0.8,0.001,0]", "goal=[0.8,0.001,0]"]  # 1 mm from the shoulder
    for scheme in ("pseudo_inverse", "null_space"):
        with pytest.raises(ScenarioError, match="singularity"):
            load_scenario("fig4", [f"redundancy.scheme={scheme}", *(["redundancy.objective=elbow_height"] if scheme == "null_space" else []), *through])
    with pytest.warns(SingularPathWarning, match="near a kinematic singularity at 50.*m/rad < 0.001"):
        s = load_scenario("fig4", ["redundancy.scheme=damped_least_squares", *through])[1]
    path = scenario_joint_path(s)
    rates = np.abs(path.joint_rates_per_unit_path()).max() * 1.875 / s.duration_s  # ≥ max |θ̇_d|
    assert rates <= _dls_rate_bound(s, path.max_tip_deviation_m)
    assert 1e-3 < path.max_tip_deviation_m < 0.05


# --------------------------------------------------------------------------- #
# null_space: joint limits that the pseudo-inverse violates
# --------------------------------------------------------------------------- #
def test_null_space_keeps_joint_limits_that_the_pseudo_inverse_violates():
    lim = f"joint_limits_rad={LIMITS}"
    with pytest.raises(ScenarioError, match=r"pseudo_inverse joint path violates 'joint_limits_rad' .* elbow_roll"):
        load_scenario("fig5", [lim])
    pinv = simulate(load_scenario("fig5", ["sim_time_s=12"])[1])
    assert joint_limit_violation_rad(pinv.q, LIMITS).max() > 0.15  # θ3 reaches 0.62 rad > 0.4
    assert pinv.summary()["max_reference_tip_deviation_m"] < 1e-9  # the exact schemes stay on the path
    ns = simulate(load_scenario("fig4", ["redundancy.scheme=null_space", lim, "sim_time_s=12"])[1]).summary()
    assert ns["max_joint_limit_violation_rad"] == 0.0
    assert ns["orbit_angle_range_rad"][1] < 0.4
    assert ns["final_tip_error_m"] < 2e-3 and ns["max_reference_tip_deviation_m"] < 1e-9


def test_null_space_elbow_height_raises_the_elbow_over_the_pseudo_inverse():
    pinv = scenario_joint_path(load_scenario("fig5")[1])
    ns = scenario_joint_path(load_scenario("fig4", ["redundancy.scheme=null_space", "redundancy.objective=elbow_height"])[1])
    assert np.cos(ns.q[:, 1]).mean() > np.cos(pinv.q[:, 1]).mean() + 1e-3
    assert ns.max_tip_deviation_m < 1e-9


def test_null_space_refuses_a_path_through_a_singularity():
    with pytest.raises(ScenarioError, match="singularity"):
        load_scenario("fig4", ["redundancy.scheme=null_space", "redundancy.objective=elbow_height", "start=[-0.8,0,0]", "goal=[0.8,0,0]"])


# --------------------------------------------------------------------------- #
# elbow_height with redundancy.elbow_plane: the same plane as planned_orbit's objective
# --------------------------------------------------------------------------- #
TILTED = ((0.1, -0.2, 0.3), (0.3, -0.4, 0.5))  # a point and a normal of any length


def test_elbow_height_with_a_plane_is_planned_orbits_objective_and_its_gradient_is_exact():
    from diagrams.planning.objectives import elbow_height_objective

    q = RNG.uniform(-math.pi, math.pi, (200, 4))
    H, grad = elbow_height(q, TILTED)
    # the value: the planned_orbit objective's signed distance, computed from elbow_position
    np.testing.assert_allclose(H, elbow_height_objective(q, *TILTED), atol=1e-14)
    # the gradient: central differences (1e-6 rad steps, error ~1e-12)
    h = 1e-6
    fd = np.stack([(elbow_height(q + h * e, TILTED)[0] - elbow_height(q - h * e, TILTED)[0]) / (2 * h) for e in np.eye(4)], axis=1)
    np.testing.assert_allclose(grad, fd, atol=1e-8)
    # no plane: the shoulder's horizontal plane, H = L1 cos θ2 (L1 = 1 m)
    np.testing.assert_allclose(elbow_height(q)[0], np.cos(q[:, 1]), atol=1e-15)


def test_scalar_field_with_an_elbow_plane_equals_the_vectorised_one():
    spec = RateFieldSpec("null_space", (-0.8, 0.01, 0.0), (0.8, 0.01, 0.0), (0.0, 0.0, 0.0, -1.0), objective="elbow_height",
                         elbow_plane=TILTED)
    f = rate_field(spec)
    fs = _scalar_field(spec, f)
    rng = np.random.default_rng(20261213)  # its own draws: the same 50 points whichever worker runs it, in whatever order
    eps = np.finfo(float).eps
    for _ in range(50):
        q, s = rng.uniform(-math.pi, math.pi, 4), rng.uniform()
        batch = f(np.array([s]), q[None])[0]
        grad = spec.null_space_gain * np.asarray(elbow_height(q, TILTED)[1])
        sigma = np.linalg.svd(tip_jacobian(q), compute_uv=False)
        bound = 1e3 * eps * (np.abs(grad).max() + np.abs(batch).max()) * (sigma[0] / sigma[-1]) ** 2  # as in the test above
        np.testing.assert_allclose(fs(s, q.tolist()), batch, rtol=0, atol=bound)


def test_null_space_elbow_height_follows_the_elbow_plane():
    """A plane with a downward normal: null_space now lowers the elbow, where it raised it without a plane."""
    from diagrams.planning.objectives import elbow_height_objective

    pinv = scenario_joint_path(load_scenario("fig5")[1])
    fields = ["redundancy.scheme=null_space", "redundancy.objective=elbow_height", "redundancy.null_space_gain=5"]
    up = scenario_joint_path(load_scenario("fig4", fields)[1])
    down = scenario_joint_path(load_scenario("fig4", fields + ["redundancy.elbow_plane={point: [0, 0, 0], normal: [0, 0, -1]}"])[1])
    below = lambda q: elbow_height_objective(q, (0, 0, 0), (0, 0, -1)).mean()  # noqa: E731  mean depth of the elbow (m)
    assert below(down.q) > below(pinv.q) + 1e-3 > below(up.q) + 2e-3
    assert down.max_tip_deviation_m < 1e-9


def _random_configurations(rng, k):
    q = rng.uniform(-math.pi, math.pi, (k, 7))
    q[:, 5] = rng.uniform(0.3, 2.8, k) * rng.choice([-1, 1], k)  # the wrist bent
    q[:, 3] = rng.uniform(0.3, 2.8, k)  # the elbow bent
    return q


def _drake_jacobian(plant, ctx, q):
    plant.SetPositions(ctx, q)
    return plant.CalcJacobianSpatialVelocity(
        ctx, JacobianWrtVariable.kV, tool_frame(plant), [0, 0, 0], plant.world_frame(), plant.world_frame()
    )


# --------------------------------------------------------------------------- #
# The shared formulas on the 6×7 Jacobian, against Drake and SVDs
# --------------------------------------------------------------------------- #
def test_singularity_measure_of_the_pose_jacobian_is_one_over_the_trace_of_the_inverse(rng):
    plant = make_full_plant()
    ctx = plant.CreateDefaultContext()
    for q in _random_configurations(rng, 50):
        J = _drake_jacobian(plant, ctx, q)
        sig = np.linalg.svd(J, compute_uv=False)
        measure = float(singularity_measure_sq(J @ J.T))
        assert measure == pytest.approx(1.0 / np.sum(1.0 / sig**2), rel=1e-10)
        assert sig[-1] ** 2 / 6 * (1 - 1e-12) <= measure <= sig[-1] ** 2 * (1 + 1e-12)
    assert float(singularity_measure_sq(np.diag([1.0, 2.0, 3.0, 4.0, 5.0, 0.0]))) == 0.0


def test_dls_and_null_space_rates_of_the_pose_jacobian_match_the_svd_formulas(rng):
    plant = make_full_plant()
    ctx = plant.CreateDefaultContext()
    lam_max, eps = 0.1, 0.3  # a threshold large enough for the damping to be on at some of these
    damped = 0
    for q in _random_configurations(rng, 60):
        J = _drake_jacobian(plant, ctx, q)
        v = rng.normal(size=6)
        U, sig, Vt = np.linalg.svd(J)
        lam2 = float(dls_damping_sq(1.0 / np.sum(1.0 / sig**2), lam_max, eps))
        damped += lam2 > 0
        expected = Vt[:6].T @ ((sig / (sig**2 + lam2)) * (U.T @ v))
        np.testing.assert_allclose(damped_least_squares_rates(fk.tool_jacobian(q), v, lam_max, eps), expected, rtol=0, atol=1e-10)
        # the null-space term: k (n·∇H) n, n the last right singular vector (the 1-D self-motion)
        grad = rng.normal(size=7)
        term = null_space_rates(J, np.zeros(6), grad, 2.0)
        n = Vt[-1]
        np.testing.assert_allclose(term, 2.0 * (n @ grad) * n, rtol=0, atol=1e-12)
        assert np.abs(J @ term).max() < 1e-12
        # and J⁺ v from the SVD
        np.testing.assert_allclose(null_space_rates(J, v, grad, 0.0), Vt[:6].T @ ((U.T @ v) / sig), rtol=0, atol=1e-10)
    assert damped >= 5


# --------------------------------------------------------------------------- #
# Stated conventions not covered above (own generator: RNG's draw order above is kept)
# --------------------------------------------------------------------------- #
def test_joint_centering_ignores_joints_whose_range_spans_two_pi_and_wraps_to_the_middle():
    lim = np.array([[-math.pi, math.pi], [0.0, 1.0], [-1.0, 3.0 * math.pi], [2.0, 3.0]])  # joints 0, 2: no limit
    q = np.array([2.5, 0.75 + 2 * math.pi, -0.4, 2.0])
    H, grad = joint_centering(q, lim)
    # hand: joint 1 is 0.25 from its middle 0.5 over a width of 1; joint 3 is 0.5 below 2.5 over 1
    assert H == pytest.approx(-(0.25**2) - 0.5**2, abs=1e-12)
    np.testing.assert_allclose(grad, [0.0, -2 * 0.25, 0.0, 2 * 0.5], atol=1e-12)
    # half a turn from the middle: d is taken in [−π, π)
    H, _ = joint_centering(np.array([0.0, 0.5 + math.pi, 0.0, 2.5]), lim)
    assert H == pytest.approx(-(math.pi**2), rel=1e-12)


def test_elbow_height_normalises_the_plane_normal_and_refuses_a_bad_plane():
    q = np.array([0.4, 1.1, 0.3, -0.7])
    e = np.array([math.cos(0.4) * math.sin(1.1), math.sin(0.4) * math.sin(1.1), math.cos(1.1)])  # L1 = 1 m
    p0, n = np.array([0.1, -0.2, 0.3]), np.array([0.0, 3.0, 4.0])
    H, grad = elbow_height(q, (p0, n))
    assert H == pytest.approx(float((e - p0) @ (n / 5.0)), abs=1e-14)
    h = 1e-6
    fd = [(elbow_height(q + h * d, (p0, n))[0] - elbow_height(q - h * d, (p0, n))[0]) / (2 * h) for d in np.eye(4)]
    np.testing.assert_allclose(grad, fd, atol=1e-8)
    assert grad[2] == 0.0 and grad[3] == 0.0
    assert elbow_height(q, None)[0] == pytest.approx(math.cos(1.1), abs=1e-15)
    for bad in (((0, 0, 0), (0, 0, 0)), ((0, 0, 0), (0, 0, 1e-12)), ((0, math.nan, 0), (0, 0, 1)), ((0, 0), (0, 0, 1))):
        with pytest.raises(ValueError, match="elbow plane must be"):
            elbow_height(q, bad)


def test_singularity_measure_is_zero_at_rank_deficiency_and_one_over_the_trace_of_the_inverse():
    rng = np.random.default_rng(7)
    A = rng.normal(size=(5, 3, 3))
    G = A @ np.swapaxes(A, -1, -2)
    np.testing.assert_allclose(singularity_measure_sq(G), 1.0 / np.trace(np.linalg.inv(G), axis1=-2, axis2=-1), rtol=1e-10)
    rank1 = np.outer([1.0, 2.0, 3.0], [1.0, 2.0, 3.0])
    assert singularity_measure_sq(rank1) == 0.0
    rank2 = np.diag([2.0, 3.0, 0.0])
    assert singularity_measure_sq(rank2) == 0.0
    B = rng.normal(size=(4, 6, 7))
    G6 = B @ np.swapaxes(B, -1, -2)
    np.testing.assert_allclose(singularity_measure_sq(G6), 1.0 / np.trace(np.linalg.inv(G6), axis1=-2, axis2=-1), rtol=1e-9)
    assert singularity_measure_sq(np.diag([1.0, 2.0, 3.0, 4.0, 5.0, 0.0])) == 0.0
    # the damping law by hand: λ_max² (1 − σ̃²/ε²)³
    assert dls_damping_sq(0.25 * 0.01, 0.2, 0.1) == pytest.approx(0.04 * 0.75**3, rel=1e-14)
    assert dls_damping_sq(0.02, 0.2, 0.1) == 0.0


def test_rate_fields_by_hand_off_the_path():
    """f of each scheme at a configuration off the path, against its formula with np.linalg.pinv / the SVD."""
    rng = np.random.default_rng(11)
    start, goal = (-0.8, 1.0, 0.6), (-0.6, 1.1, 0.3)
    q = rng.uniform(-2, 2, (6, 4))
    s = rng.uniform(0, 1, 6)
    J = tip_jacobian(q)
    delta = np.subtract(goal, start)
    spec = RateFieldSpec("pseudo_inverse", start, goal, tuple(q[0]))
    np.testing.assert_allclose(rate_field(spec)(s, q), np.einsum("kij,j->ki", np.linalg.pinv(J), delta), atol=1e-9)
    spec = RateFieldSpec("damped_least_squares", start, goal, tuple(q[0]), 0.3, 0.5, 2.5)
    v = delta + 2.5 * (np.asarray(start) + s[:, None] * delta - forward_kinematics(q))
    U, S, Vt = np.linalg.svd(J, full_matrices=False)
    lam2 = 0.09 * np.maximum(1 - (1.0 / np.sum(1.0 / S**2, axis=1)) / 0.25, 0.0) ** 3
    expected = np.einsum("kji,kj,klj,kl->ki", Vt, S / (S**2 + lam2[:, None]), U, v)
    np.testing.assert_allclose(rate_field(spec)(s, q), expected, atol=1e-9)
    lim = ((-3.0, 3.0), (-0.5, 3.0), (-0.3, 0.4), (-2.5, 0.0))
    spec = RateFieldSpec("null_space", start, goal, tuple(q[0]), objective="joint_centering", null_space_gain=0.6, joint_limits_rad=lim)
    g = joint_centering(q, np.asarray(lim))[1]
    P = np.eye(4) - np.linalg.pinv(J) @ J
    expected = np.einsum("kij,j->ki", np.linalg.pinv(J), delta) + 0.6 * np.einsum("kij,kj->ki", P, g)
    np.testing.assert_allclose(rate_field(spec)(s, q), expected, atol=1e-9)
    # the plain-float field agrees with these (the integration uses it)
    for sp in (RateFieldSpec("damped_least_squares", start, goal, tuple(q[0]), 0.3, 0.5, 2.5), spec):
        fs = _scalar_field(sp, rate_field(sp))
        np.testing.assert_allclose([fs(float(si), list(qi)) for si, qi in zip(s, q)], rate_field(sp)(s, q), atol=1e-9)
    with pytest.raises(ValueError, match="resolved-rate scheme must be one of"):
        rate_field(RateFieldSpec("orbit_angle", start, goal, tuple(q[0])))


def test_spec_of_a_scenario_reads_every_setting_in_its_place():
    _, s = load_scenario("fig4", [
        "redundancy.scheme=null_space", "redundancy.objective=elbow_height",
        "redundancy.null_space_gain=0.3", "redundancy.elbow_plane={point: [0, 0, 0.1], normal: [0, 0, 2]}",
    ])
    spec = RateFieldSpec.of(s)
    assert spec.scheme == "null_space" and spec.objective == "elbow_height" and spec.null_space_gain == 0.3
    assert spec.start == tuple(s.start) and spec.goal == tuple(s.goal)
    assert spec.elbow_plane == ((0.0, 0.0, 0.1), (0.0, 0.0, 2.0)) and spec.joint_limits_rad is None
    s = _dls(["redundancy.dls_damping_max_m_rad=0.05", "redundancy.dls_singular_threshold_m_rad=0.2", "redundancy.dls_path_gain=4"])
    spec = RateFieldSpec.of(s)
    assert (spec.dls_damping_max_m_rad, spec.dls_singular_threshold_m_rad, spec.dls_path_gain) == (0.05, 0.2, 4.0)
    np.testing.assert_allclose(spec.q_start, start_configuration(s), atol=1e-12)
