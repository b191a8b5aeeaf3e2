"""Tests of :mod:`diagrams.planning.pose_reference`.

The full arm's joint reference along a tool-pose path, and the checks of a full-arm scenario.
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
from diagrams.config.scenario import ScenarioError
from diagrams.planning.pose_path import pose_path
from diagrams.planning.pose_reference import FullRateSpec, full_joint_reference, full_rate_field, full_resolved_rate_path, pose_rpys, rotation_vector
from diagrams.planning.joint_paths import SingularPathWarning
from diagrams.planning.trajectory import minimum_jerk_profile
from diagrams.simulation.validation import scenario_from_yaml


# --------------------------------------------------------------------------- #
# damped_least_squares and null_space with the full 7-DOF arm (``arm: full``, issue 11 item 4).
#
# Every number is checked against something computed independently of the code under test:
#
# * the rate fields, pointwise: Drake's ``CalcJacobianSpatialVelocity`` and an SVD
#   (J* = V diag(σ/(σ² + λ²)) Uᵀ, the null space as the last right singular vector);
# * the offline integration (DOP853, rtol 1e-13): SciPy's LSODA (Adams/BDF
#   multistep, another family) at rtol 1e-12;
# * the fitted reference: Drake's ``CalcRelativeTransform`` and its Jacobian
#   against the pose path and the integrated path;
# * the DLS rate bound: a brute-force maximum over σ of the damped gain, as for
#   the positioning arm (``tests/planning/test_resolved_rate.py``).
#
# Tolerances
# ----------
# DLS against J⁺ far from singularities: the damping is exactly 0 where σ̃ ≥ ε and
# the pose error is at the integration's 1e-12 level, so the two paths agree to
# 1e-9 rad.  Integration against LSODA: both below 1e-11 rad of the exact path on
# these metre-scale paths; 1e-9 is allowed.  Fit against the integrated path: the
# Hermite fit's 1e-10 rad, through lever arms < 7 m: 1e-9 m and rad.
# --------------------------------------------------------------------------- #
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


# --------------------------------------------------------------------------- #
# The fields, the start and the spec by hand (fast: no integration, no fit)
# --------------------------------------------------------------------------- #
def _drake_turn(a, b):
    """(R_i, φ k in the world) of the turn from rpy a to b, by Drake's angle-axis."""
    from pydrake.math import RollPitchYaw, RotationMatrix

    Ri = RotationMatrix(RollPitchYaw(a))
    aa = (Ri.inverse() @ RotationMatrix(RollPitchYaw(b))).ToAngleAxis()
    return Ri.matrix(), aa.angle() * (Ri.matrix() @ aa.axis())


def test_full_rate_fields_by_hand_off_the_path(rng):
    from pydrake.math import RotationMatrix
    from pydrake.trajectories import PiecewiseQuaternionSlerp

    from diagrams.planning.pose_reference import full_objective_name, full_start_configuration
    from diagrams.planning.resolved_rate import elbow_height

    s_ = _scenario(POSES + "redundancy: {scheme: damped_least_squares, " + BRANCH + ", dls_damping_max_m_rad: 0.3, dls_singular_threshold_m_rad: 0.6, dls_path_gain: 2.5}")
    spec = FullRateSpec.of(s_)
    assert (spec.dls_damping_max_m_rad, spec.dls_singular_threshold_m_rad, spec.dls_path_gain) == (0.3, 0.6, 2.5)
    assert spec.start == (0.7, 0.9, 0.5) and spec.goal_rpy == (3.0, -0.8, 1.57) and spec.objective == "elbow_height"
    assert full_objective_name(s_.redundancy) == "elbow_height"
    q0 = full_start_configuration(s_)
    np.testing.assert_allclose(spec.q_start, q0, atol=0)
    assert q0[2] == pytest.approx(0.3, abs=1e-15)
    pose = fk.forward_kinematics(q0)
    np.testing.assert_allclose(pose.position, spec.start, atol=1e-12)
    np.testing.assert_allclose(pose.rotation, fk.rpy_to_rotation(spec.start_rpy), atol=1e-12)
    assert fk.branch_of(q0) == (-1, 1, 1)
    Ri, w = _drake_turn(spec.start_rpy, spec.goal_rpy)
    xi = np.concatenate([w, np.subtract(spec.goal, spec.start)])
    q = np.asarray(q0) + rng.uniform(-0.2, 0.2, (4, 7))
    s = np.array([0.1, 0.35, 0.6, 0.9])
    J = fk.tool_jacobian(q)
    pinv = np.linalg.pinv(J)
    pspec = _pinv_spec(spec)
    np.testing.assert_allclose(full_rate_field(pspec)(s, q), np.einsum("kij,j->ki", pinv, xi), atol=1e-9)
    # DLS: J* (ξ + k_e e), e = [r(R_d Rᵀ); p_d − p], R_d from Drake's slerp, r from Drake's angle-axis
    slerp = PiecewiseQuaternionSlerp([0.0, 1.0], [RotationMatrix(Ri), RotationMatrix(fk.rpy_to_rotation(spec.goal_rpy))])
    pose = fk.forward_kinematics(q)
    U, S, Vt = np.linalg.svd(J, full_matrices=False)
    lam2 = 0.09 * np.maximum(1 - (1.0 / np.sum(1.0 / S**2, axis=1)) / 0.36, 0.0) ** 3
    expected = []
    for k in range(4):
        aa = (RotationMatrix(slerp.orientation(s[k]).rotation()) @ RotationMatrix(pose.rotation[k]).inverse()).ToAngleAxis()
        p_d = np.asarray(spec.start) + s[k] * np.subtract(spec.goal, spec.start)
        v = xi + 2.5 * np.concatenate([aa.angle() * aa.axis(), p_d - pose.position[k]])
        expected.append(Vt[k].T @ ((S[k] / (S[k] ** 2 + lam2[k])) * (U[k].T @ v)))
    np.testing.assert_allclose(full_rate_field(spec)(s, q), expected, atol=1e-9)
    # null space: J⁺ ξ + k (I − J⁺ J) ∇H, H the elbow height above a plane
    plane = ((0.0, 0.0, 0.2), (0.0, 1.0, 1.0))
    nspec = FullRateSpec("null_space", spec.start, spec.goal, spec.start_rpy, spec.goal_rpy, spec.q_start, null_space_gain=0.7, elbow_plane=plane)
    g = elbow_height(q, plane)[1]
    expected = np.einsum("kij,j->ki", pinv, xi) + 0.7 * np.einsum("kij,kj->ki", np.eye(7) - pinv @ J, g)
    np.testing.assert_allclose(full_rate_field(nspec)(s, q), expected, atol=1e-9)
    with pytest.raises(ValueError, match="full-arm resolved-rate scheme must be one of"):
        full_rate_field(FullRateSpec("orbit_angle", spec.start, spec.goal, spec.start_rpy, spec.goal_rpy, spec.q_start))


def test_full_start_configuration_takes_theta3_zero_for_the_pseudo_inverse():
    import dataclasses

    from diagrams.planning.pose_reference import full_start_configuration

    s_ = _scenario(POSES + "redundancy: {scheme: pseudo_inverse, elbow: -1, shoulder: 1, wrist: -1}")
    s_ = dataclasses.replace(s_, redundancy=dataclasses.replace(s_.redundancy, orbit_angle_rad=0.3))  # inert here
    q0 = full_start_configuration(s_)
    assert q0[2] == 0.0 and fk.branch_of(q0) == (-1, 1, -1)
    np.testing.assert_allclose(fk.forward_kinematics(q0).position, s_.start, atol=1e-12)


def test_orbit_angle_sampler_holds_theta3_and_solves_the_twist():
    from diagrams.planning.pose_reference import full_orbit_angle_sampler

    s_ = _scenario(POSES + "redundancy: {scheme: orbit_angle, " + BRANCH + "}")
    t = np.linspace(0.0, 10.0, 9)
    q, qd = full_orbit_angle_sampler(s_)(t, None)
    path = pose_path(t, s_.start, s_.goal, s_.start_rpy, s_.goal_rpy, 10.0)
    pose = fk.forward_kinematics(q)
    np.testing.assert_allclose(pose.position, path.position, atol=1e-12)
    assert fk.rotation_error_rad(pose.rotation, path.rotation).max() < 1e-12
    np.testing.assert_allclose(np.remainder(q[:, 2] - 0.3 + np.pi, 2 * np.pi) - np.pi, 0.0, atol=1e-12)
    assert np.all(qd[:, 2] == 0.0)
    twist = np.concatenate([path.angular_velocity, path.velocity], axis=1)
    np.testing.assert_allclose(np.einsum("kij,kj->ki", fk.tool_jacobian(q), qd), twist, atol=1e-10)
    assert np.abs(np.diff(q, axis=0)).max() < np.pi  # unwrapped along the path
    q2, _ = full_orbit_angle_sampler(s_)(t[3:5], q[2] + 2 * np.pi)
    np.testing.assert_allclose(q2[0], q[3] + 2 * np.pi, atol=1e-9)


@pytest.mark.parametrize("override, match", [
    ("joint_limits_rad=[[-3,3],[-3,3],[-3,3],[-3,3]]", "'joint_limits_rad' is not available with arm: full"),
    ("obstacles=[{sphere: {center: [0, 0, 3], radius: 0.1}}]", "'obstacles' is not available with arm: full"),
    ("motor.model=dc", "'motor.model' = dc is not available with arm: full"),
    ("redundancy.wrist=0", "'redundancy.wrist' must be \\+1 or -1"),
    ("start_rpy=[0, 0, .nan]", "'start_rpy' must be 3 finite angles"),
    ("goal_rpy=[1.5, 0.0, -0.0016]", "within 0.001 rad of a half turn"),
    ("payload_offset_m=2.0", "'payload_offset_m': payload offset must be in"),
    ("payload_inertia_kg_m2=[1, 1, 3]", "'payload_inertia_kg_m2': payload inertia"),
    ("redundancy.scheme=null_space", None),
])
def test_fields_the_full_arm_does_not_support_are_refused(override, match):
    text = POSES + "payload_mass_kg: 10.0\n"
    if match is None:  # the null_space objective the full arm has no limits for
        with pytest.raises(ScenarioError, match="'redundancy.objective' = joint_centering is not available with arm: full and the null_space"):
            _scenario(text, overrides=[override, "redundancy.objective=joint_centering"])
        return
    with pytest.raises(ScenarioError, match=match):
        _scenario(text, overrides=[override])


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

    s = _scenario(POSES + f"redundancy: {{scheme: {scheme}, {BRANCH}{', null_space_gain: 5.0' if scheme == 'null_space' else ''}}}\n")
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
        scenario_from_yaml(STRETCH.replace("damped_least_squares, orbit_angle_rad: 0.5", "pseudo_inverse"))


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


def _values(traj, t):
    return traj.vector_values(list(t)).T, traj.MakeDerivative().vector_values(list(t)).T


def test_the_reference_puts_the_tool_on_the_pose_path_with_the_planned_orbit_angle(planned, rng):
    s, plan, fit = planned
    T = s.duration_s
    t = np.sort(np.concatenate([rng.uniform(0.0, T, 400), [0.0, T]]))
    q, qd = _values(fit.trajectory, t)
    a, b = pose_rpys(s)
    path = pose_path(t, s.start, s.goal, a, b, T)
    plant = make_full_plant()
    ctx = plant.CreateDefaultContext()
    for i in range(len(t)):
        plant.SetPositions(ctx, q[i])
        X = plant.CalcRelativeTransform(ctx, plant.world_frame(), tool_frame(plant))
        assert np.linalg.norm(X.translation() - path.position[i]) < 1e-9
        assert fk.rotation_error_rad(X.rotation().matrix(), path.rotation[i]) < 1e-9
    frac, frac_dot, _ = minimum_jerk_profile(t, T)
    np.testing.assert_allclose(q[:, 2], plan.theta3(frac), atol=1e-9)  # θ3 is the plan's
    np.testing.assert_allclose(qd[:, 2], plan.dtheta3_ds(frac) * frac_dot, atol=1e-8)  # and fed forward
    # the rates move the tool along the path: J θ̇ = (ω, v) of eq. (14) and the geodesic
    J = fk.tool_jacobian(q)
    twist = np.concatenate([path.angular_velocity, path.velocity], axis=-1)
    np.testing.assert_allclose(np.einsum("kij,kj->ki", J, qd), twist, atol=1e-8)


BASE = POSES + "redundancy: {orbit_angle_rad: 0.3, elbow: -1, shoulder: 1, wrist: 1}\n"


@pytest.mark.parametrize("scheme", ["orbit_angle", "pseudo_inverse"])
def test_reference_matches_the_pose_path_by_drakes_fk(scheme):
    s = scenario_from_yaml(POSES + f"redundancy: {{scheme: {scheme}, orbit_angle_rad: {0.3 if scheme == 'orbit_angle' else 0.0}, elbow: -1, shoulder: 1, wrist: 1}}\n")
    fit = full_joint_reference(s)
    t = np.linspace(0.0, 10.0, 201)
    a, b = pose_rpys(s)
    path = pose_path(t, s.start, s.goal, a, b, 10.0)
    plant = make_full_plant()
    ctx = plant.CreateDefaultContext()
    tool, world = tool_frame(plant), plant.world_frame()
    pos_err = rot_err = twist_err = 0.0
    for i, ti in enumerate(t):
        q, qd = fit.trajectory.value(ti).ravel(), fit.trajectory.EvalDerivative(ti, 1).ravel()
        plant.SetPositions(ctx, q)
        X = plant.CalcRelativeTransform(ctx, world, tool)
        pos_err = max(pos_err, np.linalg.norm(X.translation() - path.position[i]))
        rot_err = max(rot_err, float(fk.rotation_error_rad(X.rotation().matrix(), path.rotation[i])))
        J = plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, tool, [0, 0, 0], world, world)
        twist_err = max(twist_err, np.abs(J @ qd - np.concatenate([path.angular_velocity[i], path.velocity[i]])).max())
        if scheme == "orbit_angle":
            assert q[2] == pytest.approx(0.3, abs=1e-10)
            # continuity by nearest_solution: the reference is the IK solution nearest itself
            np.testing.assert_allclose(fk.nearest_solution(path.position[i], path.rotation[i], 0.3, q), q, atol=1e-9)
        else:  # J⁺: the rate is the least-norm one, in the row space of J
            null = np.linalg.svd(J)[2][-1]
            assert abs(null @ qd) < 1e-8
    assert pos_err < 1e-9 and rot_err < 1e-9, (pos_err, rot_err)
    assert twist_err < 1e-8


def test_a_pseudo_inverse_path_through_the_wrist_singularity_is_named():
    """The J⁺ path is checked after integration (validate sees only the θ3 = 0 solution)."""
    from diagrams.planning.pose_reference import _check_resolved_path

    q0 = np.array([0.3, -0.7, 0.4, -1.1, 0.5, 0.9, -0.2])

    def through_zero(s):  # θ6 goes from 0.9 rad through 0 at s = 0.6
        q = np.repeat(q0[:, None], len(s), axis=1)
        q[5] = 0.9 * (1 - s / 0.6)
        return q

    with pytest.raises(ValueError, match=r"meets the wrist singularity \(θ6 = .*at 5\d\.\d% of the way"):
        _check_resolved_path(through_zero, None)
    _check_resolved_path(lambda s: np.repeat(q0[:, None], len(s), axis=1), None)  # a bent wrist passes


def test_the_hand_folded_into_the_arm_is_refused_and_named():
    """Start orientation with the tool pointing back along link 2: SceneGraph finds the fingers inside link 2."""
    from diagrams.planning.pose_reference import first_self_collision

    with pytest.raises(ScenarioError, match=r"collide with itself at 0\.0% of the way.*finger_minus_x_collision and link2_collision overlap"):
        scenario_from_yaml(BASE.replace("start_rpy: [1.5, 0.0, 3.14]", "start_rpy: [3.0, 0.2, 0.0]"))
    # independently: a wrist bent by 175° puts the hand into link 2, a straight wrist does not
    q = np.array([[0.3, -0.7, 0.4, -1.1, 0.0, 0.0, 0.0], [0.3, -0.7, 0.4, -1.1, 0.0, np.radians(175), 0.0]])
    hit = first_self_collision(q)
    assert hit is not None and hit[0] == 1 and "link2_collision" in hit[1]
