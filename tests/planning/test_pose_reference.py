"""damped_least_squares and null_space with the full 7-DOF arm (``arm: full``, issue 11 item 4).

Every number is checked against something computed independently of the code under test:

* the rate fields, pointwise: Drake's ``CalcJacobianSpatialVelocity`` and an SVD
  (J* = V diag(σ/(σ² + λ²)) Uᵀ, the null space as the last right singular vector);
* the offline integration (DOP853, rtol 1e-13): SciPy's LSODA (Adams/BDF
  multistep, another family) at rtol 1e-12;
* the fitted reference: Drake's ``CalcRelativeTransform`` and its Jacobian
  against the pose path and the integrated path;
* the DLS rate bound: a brute-force maximum over σ of the damped gain, as for
  the positioning arm (``tests/test_resolved_rate.py``).

Tolerances
----------
DLS against J⁺ far from singularities: the damping is exactly 0 where σ̃ ≥ ε and
the pose error is at the integration's 1e-12 level, so the two paths agree to
1e-9 rad.  Integration against LSODA: both below 1e-11 rad of the exact path on
these metre-scale paths; 1e-9 is allowed.  Fit against the integrated path: the
Hermite fit's 1e-10 rad, through lever arms < 7 m: 1e-9 m and rad.
"""

import json
import math
import warnings

import numpy as np
import pytest
from pydrake.multibody.tree import JacobianWrtVariable

from diagrams.arm.seven_dof import pose_kinematics as fk
from diagrams.arm.seven_dof.drake_model import make_full_plant, tool_frame
from diagrams.cli.main import main
from diagrams.planning.pose_path import pose_path
from diagrams.planning.pose_reference import (
    FullRateSpec,
    full_joint_reference,
    full_rate_field,
    full_resolved_rate_path,
    pose_rpys,
    rotation_vector,
)
from diagrams.planning.resolved_rate import (
    SingularPathWarning,
    damped_least_squares_rates,
    dls_damping_sq,
    null_space_rates,
    singularity_measure_sq,
)
from diagrams.planning.trajectory import minimum_jerk_profile
from diagrams.config.scenario import ScenarioError
from diagrams.simulation.validation import scenario_from_yaml

POSES = """
arm: full
start: [0.7, 0.9, 0.5]
goal: [-0.6, 1.1, -0.5]
start_rpy: [1.5, 0.0, 3.14]
goal_rpy: [3.0, -0.8, 1.57]
duration_s: 10.0
"""
BRANCH = "orbit_angle_rad: 0.3, elbow: -1, shoulder: 1, wrist: 1"

#: Tool along +x, moving radially out to 0.1 mm short of the stretched arm
#: (|p| = L1 + L2 + tool = 2.2 m, θ4 = θ6 = 0: no radial motion possible).
STRETCH = """
arm: full
start: [1.8, 0.0, 0.0]
goal: [2.1999, 0.0, 0.0]
start_rpy: [0.0, 1.5707963267948966, 0.0]
goal_rpy: [0.0, 1.5707963267948966, 0.0]
duration_s: 10.0
redundancy: {scheme: damped_least_squares, orbit_angle_rad: 0.5}
"""
#: Tool along the radius, passing 1 cm inside the stretched arm sideways: θ6 ≈ 0.03 rad.
GRAZE = """
arm: full
start: [2.19, -0.2, 0.0]
goal: [2.19, 0.2, 0.0]
start_rpy: [0.0, 1.5707963267948966, -0.09106]
goal_rpy: [0.0, 1.5707963267948966, 0.09106]
duration_s: 10.0
"""


def _scenario(text, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SingularPathWarning)
        return scenario_from_yaml(text, **kw)


def _pinv_spec(spec: FullRateSpec) -> FullRateSpec:
    """The pseudo-inverse path from the same start configuration."""
    return FullRateSpec("pseudo_inverse", spec.start, spec.goal, spec.start_rpy, spec.goal_rpy, spec.q_start)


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


def test_rotation_vector_is_drakes_angle_axis(rng):
    from pydrake.common.eigen_geometry import AngleAxis
    from pydrake.math import RotationMatrix

    for _ in range(50):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        angle = rng.uniform(0.0, 3.0)
        R = RotationMatrix(AngleAxis(angle, axis)).matrix()
        np.testing.assert_allclose(rotation_vector(R), angle * axis, rtol=0, atol=1e-12)
    tiny = RotationMatrix(AngleAxis(1e-10, [0.0, 0.0, 1.0])).matrix()
    np.testing.assert_allclose(rotation_vector(tiny), [0.0, 0.0, 1e-10], rtol=0, atol=1e-20)


# --------------------------------------------------------------------------- #
# The integrated paths
# --------------------------------------------------------------------------- #
def test_dls_equals_the_pseudo_inverse_far_from_singularities():
    s = _scenario(POSES + f"redundancy: {{scheme: damped_least_squares, {BRANCH}}}\n")
    dls = full_resolved_rate_path(s)
    pinv = full_resolved_rate_path(_pinv_spec(dls.spec))
    # σ̃ ≥ σ_min/√6 stays above ε = 0.1 here: the damping is off everywhere
    assert dls.sigma_min.min() / math.sqrt(6) > s.redundancy.dls_singular_threshold_m_rad
    np.testing.assert_allclose(dls.q, pinv.q, rtol=0, atol=1e-9)
    assert dls.max_tip_deviation_m < 1e-9 and dls.max_orientation_deviation_rad < 1e-9


@pytest.mark.parametrize("scheme", ["damped_least_squares", "null_space"])
def test_offline_integration_matches_an_independent_tight_integration(scheme):
    from scipy.integrate import solve_ivp

    s = _scenario(POSES + f"redundancy: {{scheme: {scheme}, {BRANCH}, null_space_gain: 5.0}}\n")
    path = full_resolved_rate_path(s)
    f = full_rate_field(path.spec)
    ref = solve_ivp(lambda si, q: f(np.array([si]), q[None])[0], (0.0, 1.0), np.asarray(path.spec.q_start), method="LSODA",
                    rtol=1e-12, atol=1e-14, dense_output=True)
    assert ref.success
    frac = np.linspace(0.0, 1.0, 101)
    np.testing.assert_allclose(path.theta(frac), ref.sol(frac), rtol=0, atol=1e-9)


def test_null_space_raises_the_elbow_over_the_pseudo_inverse_and_keeps_the_pose():
    s = _scenario(POSES + f"redundancy: {{scheme: null_space, {BRANCH}, null_space_gain: 20.0}}\n")
    assert s.redundancy.objective is None  # the full arm's default objective: elbow_height
    ns = full_resolved_rate_path(s)
    pinv = full_resolved_rate_path(_pinv_spec(ns.spec))
    H_ns, H_pinv = np.cos(ns.q[:, 1]), np.cos(pinv.q[:, 1])
    assert np.all(H_ns[1:] > H_pinv[1:])  # higher at every point after the common start
    assert H_ns[-1] - H_pinv[-1] > 1.0  # the elbow ends above the shoulder (cos θ2 ≈ 0.58) instead of below (≈ −0.94)
    # the null-space term moves no pose: the path stays on the pose path (Drake's FK)
    plant = make_full_plant()
    ctx = plant.CreateDefaultContext()
    a, b = pose_rpys(s)
    for i in range(0, len(ns.s), 100):
        plant.SetPositions(ctx, ns.q[i])
        X = plant.CalcRelativeTransform(ctx, plant.world_frame(), tool_frame(plant))
        t = _time_of_fraction(ns.s[i], s.duration_s)
        path = pose_path([t], s.start, s.goal, a, b, s.duration_s)
        assert np.linalg.norm(X.translation() - path.position[0]) < 1e-9
        assert fk.rotation_error_rad(X.rotation().matrix(), path.rotation[0]) < 1e-9


def _time_of_fraction(frac, T):
    lo, hi = 0.0, T
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if minimum_jerk_profile(mid, T)[0] < frac else (lo, mid)
    return 0.5 * (lo + hi)


@pytest.mark.parametrize("scheme", ["damped_least_squares", "null_space"])
def test_fitted_reference_through_drakes_fk_matches_the_integrated_path(scheme):
    s = _scenario(POSES + f"redundancy: {{scheme: {scheme}, {BRANCH}}}\n")
    path = full_resolved_rate_path(s)
    fit = full_joint_reference(s)
    plant = make_full_plant()
    ctx = plant.CreateDefaultContext()
    tool, world = tool_frame(plant), plant.world_frame()
    t = np.linspace(0.0, s.duration_s, 101)
    frac, frac_dot, _ = minimum_jerk_profile(t, s.duration_s)
    q_path = path.theta(frac).T
    a, b = pose_rpys(s)
    pp = pose_path(t, s.start, s.goal, a, b, s.duration_s)
    for i, ti in enumerate(t):
        q, qd = fit.trajectory.value(ti).ravel(), fit.trajectory.EvalDerivative(ti, 1).ravel()
        np.testing.assert_allclose(q, q_path[i], rtol=0, atol=1e-9)
        plant.SetPositions(ctx, q)
        X = plant.CalcRelativeTransform(ctx, world, tool)
        Xp = fk.forward_kinematics(q_path[i])
        assert np.linalg.norm(X.translation() - Xp.position) < 1e-9
        assert fk.rotation_error_rad(X.rotation().matrix(), Xp.rotation) < 1e-9
        # far from singularities both follow the pose path, and the twist of the rates is the path's
        assert np.linalg.norm(X.translation() - pp.position[i]) < 1e-9
        J = plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, tool, [0, 0, 0], world, world)
        np.testing.assert_allclose(J @ qd, np.concatenate([pp.angular_velocity[i], pp.velocity[i]]), rtol=0, atol=1e-8)


# --------------------------------------------------------------------------- #
# Near the singularities: rates bounded, the deviation reported
# --------------------------------------------------------------------------- #
def _dls_rate_bound(s, max_pos_dev_m, max_rot_dev_rad):
    """max |θ̇_i| ≤ ṡ_max (|ξ| + k_e max|e|) · sup_σ min(1/σ, 1/(2 λ(σ))) (brute force over σ).

    |J* v| ≤ |v| max_i σ_i/(σ_i² + λ²) ≤ |v| min(1/σ_min, 1/(2λ)); λ comes from
    σ̃ ≤ σ_min, so λ ≥ λ_max (1 − σ_min²/ε²)^(3/2); |e| ≤ position + angle
    deviation; ṡ ≤ 1.875/T (eq. 14).
    """
    r = s.redundancy
    sig = np.linspace(1e-6, 1.0, 200001)
    lam = r.dls_damping_max_m_rad * np.maximum(1.0 - sig**2 / r.dls_singular_threshold_m_rad**2, 0.0) ** 1.5
    gain = np.max(np.minimum(1.0 / sig, np.where(lam > 0, 1.0 / (2.0 * np.maximum(lam, 1e-300)), np.inf)))
    a, b = pose_rpys(s)
    pp = pose_path([0.0, s.duration_s], s.start, s.goal, a, b, s.duration_s)
    turn = fk.rotation_error_rad(pp.rotation[0], pp.rotation[1])
    xi = math.hypot(np.linalg.norm(np.subtract(s.goal, s.start)), turn)
    return 1.875 / s.duration_s * (xi + r.dls_path_gain * (max_pos_dev_m + max_rot_dev_rad)) * gain


def test_dls_bounds_the_rates_near_the_stretched_arm_where_the_pseudo_inverse_does_not(tmp_path):
    s = _scenario(STRETCH)
    dls = full_resolved_rate_path(s)
    pinv = full_resolved_rate_path(_pinv_spec(dls.spec))
    bound = _dls_rate_bound(s, dls.max_tip_deviation_m, dls.max_orientation_deviation_rad)
    rate = lambda p: np.abs(p.field(p.s, p.q)).max() * 1.875 / s.duration_s  # noqa: E731  ≥ max |θ̇_d|
    assert rate(pinv) > 5 * bound  # 7.5 rad/s against a bound of 1.2
    assert rate(dls) <= bound
    # J⁺ runs into the stretched arm: the wrist straightens (θ6 → 0.01 rad) and σ_min → 7e-3
    assert np.abs(np.sin(pinv.q[:, 5])).min() < 0.02 and pinv.sigma_min.min() < 0.01
    # the DLS pose leaves the path by a bounded amount, which the simulated run reports
    assert 1e-3 < dls.max_tip_deviation_m < 0.02 and dls.max_orientation_deviation_rad < 1e-3
    out = tmp_path / "out"
    assert main(["simulate", "--quiet", "--no-plots", "--scenario", _write(tmp_path, STRETCH), "--output", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["max_reference_tip_deviation_m"] == pytest.approx(dls.max_tip_deviation_m, rel=0.05)
    assert summary["max_reference_orientation_deviation_rad"] == pytest.approx(dls.max_orientation_deviation_rad, rel=0.05)
    assert summary["max_joint_rate_rad_s"] <= bound  # the simulated arm too
    # the pseudo-inverse scenario is refused before simulating, in one line
    with pytest.raises(ScenarioError, match="singularity"):
        scenario_from_yaml(STRETCH.replace("damped_least_squares", "pseudo_inverse"))


def _write(tmp_path, text):
    path = tmp_path / "scenario.yaml"
    path.write_text(text)
    return str(path)


def test_dls_allows_with_a_warning_a_path_past_the_wrist_singularity_that_the_others_refuse():
    for scheme in ("pseudo_inverse", "null_space"):
        with pytest.raises(ScenarioError, match="wrist singularity"):
            scenario_from_yaml(GRAZE + f"redundancy: {{scheme: {scheme}}}\n")
    with pytest.warns(SingularPathWarning, match=r"near the wrist singularity \(θ6 = .*damped least squares keeps the joint rates bounded.*m and"):
        s = scenario_from_yaml(GRAZE + "redundancy: {scheme: damped_least_squares}\n")
    path = full_resolved_rate_path(s)
    rates = np.abs(path.field(path.s, path.q)).max() * 1.875 / s.duration_s
    assert rates <= _dls_rate_bound(s, path.max_tip_deviation_m, path.max_orientation_deviation_rad)
    assert 1e-3 < path.max_tip_deviation_m < 0.02
    assert np.abs(np.sin(path.q[:, 5])).min() < 0.05


# --------------------------------------------------------------------------- #
# The CLI: a run of each scheme, and bad values
# --------------------------------------------------------------------------- #
@pytest.mark.parametrize("scheme", ["damped_least_squares", "null_space"])
def test_simulate_cli_runs_each_scheme_on_the_full_arm(scheme, tmp_path):
    out = tmp_path / "out"
    rc = main(["simulate", "--quiet", "--no-plots", "--scenario", "full_move_and_turn", "--set", f"redundancy.scheme={scheme}",
               "--output", str(out)])
    assert rc == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["arm"] == "full" and summary["scenario"]["redundancy"]["scheme"] == scheme
    assert len(summary["final_joint_angles_rad"]) == 7
    # the run ends at the goal pose (the reference does, and the loop settles in the extra 10 s)
    assert summary["final_tip_error_m"] < 1e-6 and summary["final_orientation_error_rad"] < 1e-6
    assert summary["max_reference_tip_deviation_m"] < 1e-9 and summary["max_reference_orientation_deviation_rad"] < 1e-9
    s = _scenario(POSES + f"redundancy: {{scheme: {scheme}, {BRANCH}}}\n")
    assert summary["final_joint_angles_rad"] == pytest.approx(full_resolved_rate_path(s).q[-1].tolist(), abs=1e-6)


SIM = ["simulate", "--quiet", "--no-plots", "--scenario", "full_move_and_turn"]
BAD = [
    (["redundancy.scheme=null_space", "redundancy.objective=joint_centering"],
     "'redundancy.objective' = joint_centering is not available with arm: full and the null_space scheme"),
    (["redundancy.scheme=null_space", "redundancy.objective=stiffness"], "'redundancy.objective' must be one of"),
    (["redundancy.scheme=damped_least_squares", "redundancy.dls_damping_max_m_rad=0"], "'redundancy.dls_damping_max_m_rad'"),
    (["redundancy.scheme=damped_least_squares", "redundancy.dls_path_gain=-1"], "'redundancy.dls_path_gain'"),
    (["redundancy.scheme=null_space", "redundancy.null_space_gain=1e6"], "'redundancy.null_space_gain'"),
    (["redundancy.scheme=planned_orbit", "redundancy.objective=joint_centering"], "'redundancy.objective' = joint_centering is not available with arm: full and planned_orbit"),
    (["redundancy.scheme=damped_least_squares", "redundancy.orbit_angle_rad=2.5", "start=[0.0, 0.3, 1.95]", "start_rpy=[0, 0, 0]"],
     "'redundancy.orbit_angle_rad' (the damped_least_squares start)"),
    (["redundancy.scheme=null_space", "goal=[3, 0, 0]"], "the tool path leaves the workspace at"),
]


@pytest.mark.parametrize("sets, expected", BAD, ids=[" ".join(e)[:60] for e, _ in BAD])
def test_bad_values_are_one_line_and_exit_2(sets, expected, tmp_path, capsys):
    rc = main(SIM + sum((["--set", x] for x in sets), []) + ["--output", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert len(err.splitlines()) == 1, err
    assert expected in err, err
    assert "Traceback" not in err and not (tmp_path / "out").exists()


def test_the_cli_prints_the_singularity_warning_once(tmp_path, capsys):
    path = tmp_path / "graze.yaml"
    path.write_text(GRAZE + "redundancy: {scheme: damped_least_squares}\n")
    rc = main(["simulate", "--quiet", "--no-plots", "--scenario", str(path), "--output", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 0
    assert err.count("warning:") == 1 and "near the wrist singularity" in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert 1e-3 < summary["max_reference_tip_deviation_m"] < 0.02


def test_a_null_space_path_into_the_stretched_arm_is_refused_in_one_line(capsys, tmp_path, monkeypatch):
    """J⁺ (and the null-space term) has no bounded rate at |p| = 2.2 m: refused before integrating, named, exit 2."""
    import diagrams.planning.pose_reference as fr

    text = STRETCH.replace("2.1999", "2.2").replace("damped_least_squares", "null_space")
    rc = main(["simulate", "--quiet", "--no-plots", "--scenario", _write(tmp_path, text), "--output", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 2 and len(err.splitlines()) == 1, err
    assert "kinematic singularity at 100.0% of the way" in err and "use damped_least_squares" in err
    # DLS runs the same path to its end, 2 cm short of the unreachable stretched goal at most
    s = _scenario(text.replace("null_space", "damped_least_squares"))
    assert full_resolved_rate_path(s).tip_deviation_m[-1] < 0.02
    # an integration that needs too many steps is refused in one line, at the point it reached
    spec = fr.FullRateSpec.of(_scenario(POSES + f"redundancy: {{scheme: null_space, {BRANCH}, null_space_gain: 3.0}}\n"))
    monkeypatch.setattr(fr, "MAX_FIELD_EVALUATIONS", 50)
    fr._integrate_full.cache_clear()
    with pytest.raises(ValueError, match=r"^the null_space joint path needs more than 50 rate evaluations \(stopped at \d+\.\d\d% of the way"):
        full_resolved_rate_path(spec)
    fr._integrate_full.cache_clear()


def test_null_space_elbow_height_follows_the_elbow_plane_on_the_full_arm():
    """With a vertical plane the null-space motion pushes the elbow to that plane's normal side: the mean
    signed distance (diagrams.planning.objectives, the planned_orbit objective) grows by more than 0.5 m
    over the pseudo-inverse's, for either normal, which the default (horizontal) plane would not do."""
    from diagrams.planning.objectives import elbow_height_objective

    base = f"redundancy: {{scheme: null_space, {BRANCH}, null_space_gain: 20.0"
    pinv = full_resolved_rate_path(_pinv_spec(full_resolved_rate_path(_scenario(POSES + base + "}\n")).spec))
    for n in ([1, 0, 0], [-1, 0, 0]):
        ns = full_resolved_rate_path(_scenario(POSES + base + f", elbow_plane: {{point: [0, 0, 0], normal: {n}}}}}\n"))
        side = lambda q: elbow_height_objective(q[:, :4], (0, 0, 0), n).mean()  # noqa: E731  (m)
        assert side(ns.q) > side(pinv.q) + 0.5, n
