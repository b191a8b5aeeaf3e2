"""The reference served by C++ (issue 9): accuracy, agreement with the LeafSystems, retargeting.

Expected values, and where they come from:

* orbit angle: the closed-form IK and rates along eq. (14), evaluated here at
  dense random times and unwrapped sample to sample (``orbit_angle_joint_path``,
  ``orbit_angle_rates``, which keeps its SVD check) -- not the fitter's sampler;
* pseudo-inverse: Drake's RK5 integrator with error control at accuracy 1e-12
  on the ``ResolvedRateReference`` LeafSystem (integration in t, against ours in s);
* the paper's runs: the diagram as it was, Python reference LeafSystems and the
  Python ModalController (``reference="leafsystem", controller="leafsystem"``);
* retargeting: a freshly built diagram of the same scenario.
"""

import math

import numpy as np
import pytest
from pydrake.common.yaml import yaml_dump, yaml_load
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from diagrams.planning.joint_paths import orbit_angle_joint_path, orbit_angle_rates
from diagrams.planning.reference_trajectory import fit_cubic_hermite, fit_hermite, hermite5_eval
from diagrams.planning.scenario_reference import joint_reference
from diagrams.simulation.validation import load_scenario, scenario_from_yaml
from diagrams.simulation.diagram import build_diagram
from diagrams.systems.trajectory_source import QuinticTrajectorySource
from diagrams.systems.references import ResolvedRateReference
from diagrams.planning.trajectory import quintic_tip_path
from diagrams.planning.scenario_reference import start_configuration

TOL_RAD = 1e-9  # the bound, on values (rad) and rates (rad/s)


FIG4 = """
start: [-0.8, 1.0, 0.6]
goal: [0.6, 1.2, -0.8]
duration_s: 10.0
sim_time_s: 20.0
allow_truncated_run: true  # several tests look at the first seconds only
omega_rad_s: 2.4
zeta: 1.0
gain_update: {mode: periodic, period_s: 0.25}
redundancy: {scheme: orbit_angle, orbit_angle_rad: 0.0, elbow: -1, shoulder: 1}
"""


def _scenario(extra: str):
    """Fig. 4 with the top-level fields of ``extra`` (YAML) replaced."""
    data = yaml_load(data=FIG4)
    data.update(yaml_load(data=extra) if extra.strip() else {})
    return scenario_from_yaml(yaml_dump(data))


def _values(traj, t):
    return traj.vector_values(list(t)).T, traj.MakeDerivative().vector_values(list(t)).T


def _rk5_resolved_rate(s, h=0.01):
    """θ_d, θ̇_d of eq. (15) by Drake's RK5 (accuracy 1e-12) on the LeafSystem path, sampled every h."""
    b = DiagramBuilder()
    src = b.AddSystem(QuinticTrajectorySource(s.start, s.goal, s.duration_s))
    ref = b.AddSystem(ResolvedRateReference(start_configuration(s)))
    b.Connect(src.GetOutputPort("tip_state"), ref.GetInputPort("tip_state"))
    log = LogVectorOutput(ref.GetOutputPort("desired_state"), b, h)
    diagram = b.Build()
    ctx = diagram.CreateDefaultContext()
    sim = Simulator(diagram, ctx)
    ApplySimulatorConfig(SimulatorConfig(integration_scheme="runge_kutta5", accuracy=1e-12, max_step_size=h), sim)
    sim.AdvanceTo(s.duration_s + 1.0)
    data = log.FindLog(ctx)
    return data.sample_times(), data.data().T


# --------------------------------------------------------------------------- #
# The pieces, against polynomials, closed-form ODEs and the kinematics
# --------------------------------------------------------------------------- #
def test_hermite_interpolants_reproduce_polynomials_of_their_degree(rng):
    from diagrams.planning.reference_trajectory import hermite_eval

    a, b = np.array([0.5, -1.0]), np.array([1.25, 2.0])
    t = np.array([0.8, 1.5])
    c = rng.normal(size=(6, 2))  # per column: y = Σ c_k t^k, k ≤ 5

    def poly(x, deg, der=0):
        k = np.arange(deg + 1)
        coef = c[: deg + 1]
        if der == 0:
            return (x[:, None, None] ** k[None, :, None] * coef[None]).sum(axis=1)
        if der == 1:
            return (k[None, 1:, None] * x[:, None, None] ** (k[None, 1:, None] - 1) * coef[None, 1:]).sum(axis=1)
        return (k[None, 2:, None] * (k[None, 2:, None] - 1) * x[:, None, None] ** (k[None, 2:, None] - 2) * coef[None, 2:]).sum(axis=1)

    y, dy = hermite_eval(t, a, b, poly(a, 3), poly(b, 3), poly(a, 3, 1), poly(b, 3, 1))
    np.testing.assert_allclose(y, poly(t, 3), atol=1e-12)
    np.testing.assert_allclose(dy, poly(t, 3, 1), atol=1e-12)
    y, dy = hermite5_eval(t, a, b, poly(a, 5), poly(b, 5), poly(a, 5, 1), poly(b, 5, 1), poly(a, 5, 2), poly(b, 5, 2))
    np.testing.assert_allclose(y, poly(t, 5), atol=1e-11)
    np.testing.assert_allclose(dy, poly(t, 5, 1), atol=1e-11)


def test_integrate_path_is_fourth_order_rk4_to_its_tolerance():
    from diagrams.planning.reference_trajectory import integrate_path

    # dΘ/ds = (Θ1, −Θ0), Θ(0) = (0, 1): Θ(s) = (sin s, cos s)
    def f(s, q):
        return [q[1], -q[0]]

    s, Th = integrate_path(f, [0.0, 1.0], 1e-10, min_steps=8)
    assert s[0] == 0.0 and s[-1] == 1.0 and len(s) == len(Th) and (len(s) - 1) % 2 == 0
    np.testing.assert_allclose(Th, np.stack([np.sin(s), np.cos(s)], axis=1), atol=1e-10)
    s2, Th2 = integrate_path(lambda s, q: [math.exp(s)], [1.0], 1e-6, min_steps=4)
    np.testing.assert_allclose(Th2[:, 0], np.exp(s2), atol=1e-6)
    # the classical RK4 step itself, written out, on the grid the integrator returns
    def rk4(g, n):
        h, y, out = 1.0 / n, np.array([0.3, -0.2]), [np.array([0.3, -0.2])]
        for i in range(n):
            x = i * h
            k1 = g(x, y)
            k2 = g(x + h / 2, y + h / 2 * k1)
            k3 = g(x + h / 2, y + h / 2 * k2)
            k4 = g(x + h, y + h * k3)
            y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            out.append(y)
        return np.array(out)

    def g(x, y):
        return np.array([y[1] * x, -y[0] + y[0] * y[1]])

    s4, Th4 = integrate_path(lambda x, q: list(g(x, np.array(q))), [0.3, -0.2], 1e-8, min_steps=4)
    np.testing.assert_allclose(Th4, rk4(g, len(s4) - 1), atol=1e-14)
    # the first N is taken when it already meets the tolerance: a linear field is exact
    s3, _ = integrate_path(lambda s, q: [2.0], [0.0], 1e-10, min_steps=16)
    assert len(s3) == 33
    for bad in (1e-15, math.nan, -1.0):
        with pytest.raises(ValueError, match="reference tolerance must be finite and >= 1e-14 rad"):
            integrate_path(f, [0.0, 1.0], bad)


def test_rate_field_sampler_steps_from_the_grid_point_below():
    from diagrams.planning.reference_trajectory import rate_field_sampler
    from diagrams.planning.trajectory import minimum_jerk_profile

    c = np.array([0.5, -1.0])
    s_grid = np.linspace(0.0, 1.0, 5)
    Theta = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0], [3.0, 3.0], [4.0, 4.0]])  # not on the field: the step shows
    sample = rate_field_sampler(lambda s, q: np.broadcast_to(c, q.shape), s_grid, Theta, 2.0)
    t = np.array([0.0, 0.7, 1.0, 2.0])
    q, qd = sample(t, None)
    s, s_dot, _ = minimum_jerk_profile(t, 2.0)
    i = np.clip(np.floor(s * 4).astype(int), 0, 3)
    np.testing.assert_allclose(q, Theta[i] + (s - s_grid[i])[:, None] * c, atol=1e-15)
    np.testing.assert_allclose(qd, s_dot[:, None] * c, atol=1e-15)
    np.testing.assert_allclose(q[-1], Theta[3] + 0.25 * c, atol=1e-15)  # s = 1 steps from the last interval


def test_orbit_angle_and_pseudo_inverse_samplers_follow_the_tip_path():
    from diagrams.arm.kinematics import forward_kinematics, inverse_kinematics, tip_jacobian
    from diagrams.planning.reference_trajectory import orbit_angle_sampler, pseudo_inverse_sampler, resolved_rate_path

    start, goal, T = np.array([-0.8, 1.0, 0.6]), np.array([-0.6, 1.1, 0.3]), 2.0
    q_start = inverse_kinematics(start, 0.4, -1, 1) + 2 * np.pi * np.array([1, 0, -1, 0])
    t = np.linspace(0.0, T, 11)
    p, v, _ = quintic_tip_path(t, start, goal, T)
    q, qd = orbit_angle_sampler(start, goal, T, 0.4, -1, 1, q_start)(t, None)
    np.testing.assert_allclose(forward_kinematics(q), p, atol=1e-12)
    np.testing.assert_allclose(q[0], q_start, atol=1e-12)
    np.testing.assert_allclose(q[:, 2], q_start[2], atol=1e-12)
    assert np.all(qd[:, 2] == 0.0)
    np.testing.assert_allclose(np.einsum("kij,kj->ki", tip_jacobian(q), qd), v, atol=1e-12)
    q2, _ = orbit_angle_sampler(start, goal, T, 0.4, -1, 1, q_start)(t[4:6], q[4:6] + 2 * np.pi)
    np.testing.assert_allclose(q2, q[4:6] + 2 * np.pi, atol=1e-12)
    # eq. (15): the integrated path stays on the line, the rates are the minimum-norm ones
    q0 = inverse_kinematics(start, 0.0, -1, 1)
    s_grid, Th = resolved_rate_path(start, goal, q0, 1e-10)
    np.testing.assert_allclose(forward_kinematics(Th), start + s_grid[:, None] * (goal - start), atol=1e-9)
    q, qd = pseudo_inverse_sampler(start, goal, T, q0)(t, None)
    np.testing.assert_allclose(forward_kinematics(q), p, atol=1e-9)
    np.testing.assert_allclose(qd, np.einsum("kij,kj->ki", np.linalg.pinv(tip_jacobian(q)), v), atol=1e-10)
    np.testing.assert_allclose(q[0], q0, atol=1e-15)


def test_fit_cubic_hermite_meets_its_tolerance_on_a_known_function(rng):
    w = np.array([1.3, 7.0])

    def sample(t, near):
        return np.sin(np.outer(t, w)), np.cos(np.outer(t, w)) * w

    fit = fit_cubic_hermite(sample, 0.0, 3.0, tol_rad=1e-10, tol_rad_s=1e-9)
    t = rng.uniform(0.0, 3.0, 20000)
    y, dy = _values(fit.trajectory, t)
    assert np.abs(y - np.sin(np.outer(t, w))).max() < 1e-10
    assert np.abs(dy - np.cos(np.outer(t, w)) * w).max() < 1e-9
    # The spacing follows the rate bound √3/216 · h³ · max|y''''| (checked at half the
    # tolerance): bisection from a uniform start ends between h_req / 2 and h_req.
    h_req = (0.5e-9 * 216 / math.sqrt(3) / w.max() ** 4) ** (1 / 3)
    assert np.diff(fit.breaks_s).max() >= h_req / 2
    assert len(fit.breaks_s) - 1 <= 2 * 3.0 / h_req


def test_fit_quintic_hermite_meets_its_tolerance_with_its_own_error_order(rng):
    """The default fit (degree 5): knot accelerations from the exact rates, errors falling as h⁶ and h⁵.

    Expected spacing from the quintic Hermite remainder f⁽⁶⁾/720 · (t − a)³(t − b)³:
    the rate error peaks at u = ½ ± 1/(2√5), where |3u²(1 − u)²(1 − 2u)| = 0.05367,
    so h_req = (0.5e-9 · 720 / 0.05367 / max|y⁽⁶⁾|)^(1/5) (half the tolerance, as
    checked).  Stencil accelerations that were not accurate would need many more knots.
    """
    w = np.array([1.3, 7.0])

    def sample(t, near):
        return np.sin(np.outer(t, w)), np.cos(np.outer(t, w)) * w

    fit = fit_hermite(sample, 0.0, 3.0, tol_rad=1e-10, tol_rad_s=1e-9)
    assert fit.degree == 5 and fit.trajectory.getSegmentPolynomialDegree(0) == 5
    t = rng.uniform(0.0, 3.0, 20000)
    y, dy = _values(fit.trajectory, t)
    assert np.abs(y - np.sin(np.outer(t, w))).max() < 1e-10
    assert np.abs(dy - np.cos(np.outer(t, w)) * w).max() < 1e-9
    h_req = (0.5e-9 * 720 / 0.05367 / w.max() ** 6) ** (1 / 5)
    assert np.diff(fit.breaks_s).max() >= h_req / 2
    assert len(fit.breaks_s) - 1 <= 2 * 3.0 / h_req
    cubic = fit_cubic_hermite(sample, 0.0, 3.0, tol_rad=1e-10, tol_rad_s=1e-9)
    assert len(fit.breaks_s) * 10 < len(cubic.breaks_s)  # measured: 369 knots against 10,600


def test_the_quintic_trajectory_is_the_hermite_interpolant_with_accelerations_at_the_ends(rng):
    """Drake's PiecewisePolynomial built from the fit equals hermite5_eval of its knots, and the
    knot accelerations (five-point stencils, one-sided at the ends) are the function's."""
    w = np.array([0.9, 2.3, 4.0])

    def sample(t, near):
        return np.sin(np.outer(t, w) + 0.3), np.cos(np.outer(t, w) + 0.3) * w

    fit = fit_hermite(sample, 0.0, 2.0, tol_rad=1e-10, tol_rad_s=1e-9)
    b = fit.breaks_s
    acc = fit.trajectory.derivative(2)
    a_knots = np.array([acc.value(x).ravel() for x in b[:-1]] + [acc.value(b[-1] - 1e-15).ravel()])
    np.testing.assert_allclose(a_knots, -np.sin(np.outer(b, w) + 0.3) * w**2, rtol=0, atol=1e-7)
    y_k, dy_k = sample(b, None)
    t = rng.uniform(0.0, 2.0, 500)
    i = np.clip(np.searchsorted(b, t, side="right") - 1, 0, len(b) - 2)
    y_h, dy_h = hermite5_eval(t, b[i], b[i + 1], y_k[i], y_k[i + 1], dy_k[i], dy_k[i + 1], a_knots[i], a_knots[i + 1])
    y, dy = _values(fit.trajectory, t)
    np.testing.assert_allclose(y, y_h, rtol=0, atol=1e-12)
    np.testing.assert_allclose(dy, dy_h, rtol=0, atol=1e-10)
    with pytest.raises(ValueError, match="degree must be 3 or 5, got 4"):
        fit_hermite(sample, 0.0, 2.0, degree=4)


def test_the_bulk_built_trajectory_is_the_polynomial_built_one_to_the_bit(rng):
    """_quintic_piecewise builds the PiecewisePolynomial through pydrake's serialisation
    attributes (one C++ call); it must be the trajectory of the documented Polynomial
    constructor: the same values, derivatives and TrajectorySource output, compared as bytes,
    at random times, at every knot and outside the span, on a Fig. 4 fit and on coefficients
    spanning 10 decades with zeros."""
    from pydrake.systems.primitives import TrajectorySource

    from diagrams.planning.reference_trajectory import _piecewise_from_coefficients, _piecewise_from_polynomials

    fit = joint_reference(_scenario(""))
    b = fit.breaks_s
    coeffs = np.array([[fit.trajectory.getPolynomial(k, r, 0).GetCoefficients() for r in range(4)] for k in range(len(b) - 1)])
    k = 30
    odd = rng.normal(size=(k, 3, 6)) * 10.0 ** rng.integers(-8, 3, size=(k, 3, 6))
    odd[4, 1, 5] = odd[9, 2, :] = 0.0
    for t_knots, c in ((b, coeffs), (np.cumsum(rng.uniform(0.01, 0.5, k + 1)), odd)):
        fast = _piecewise_from_coefficients(t_knots, c)
        assert fast is not None, "this pydrake no longer takes the bulk path: the reference fit is ~3 ms slower"
        slow = _piecewise_from_polynomials(t_knots, c)
        t = np.concatenate([rng.uniform(t_knots[0] - 1.0, t_knots[-1] + 1.0, 2000), t_knots])
        assert fast.vector_values(t).tobytes() == slow.vector_values(t).tobytes()
        assert fast.MakeDerivative().vector_values(t).tobytes() == slow.MakeDerivative().vector_values(t).tobytes()
        outs = []
        for traj in (fast, slow):
            source = TrajectorySource(traj, output_derivative_order=1)
            ctx = source.CreateDefaultContext()
            rows = []
            for ti in t[::37]:
                ctx.SetTime(ti)
                rows.append(source.get_output_port().Eval(ctx).copy())
            outs.append(np.array(rows).tobytes())
        assert outs[0] == outs[1]
    assert _piecewise_from_coefficients(b[:-1], coeffs) is None  # one break too few: refused, not half-built


def test_a_bulk_build_that_does_not_read_back_is_refused_and_the_documented_path_is_used(monkeypatch):
    """If the serialisation attributes stop meaning what they do in pydrake 1.51 (simulated: a
    PiecewisePolynomial whose polynomials read back otherwise), the bulk build returns None and
    _quintic_piecewise builds the trajectory through Polynomial objects instead."""
    import diagrams.planning.reference_trajectory as rt
    from pydrake.polynomial import Polynomial
    from pydrake.trajectories import PiecewisePolynomial

    class Drifted(PiecewisePolynomial):
        def getPolynomial(self, segment, row=0, col=0):
            c = PiecewisePolynomial.getPolynomial(self, segment, row, col).GetCoefficients()
            return Polynomial(c[::-1].copy())

    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.1, 0.5, 9))
    c = rng.normal(size=(8, 2, 6))
    monkeypatch.setattr(rt, "PiecewisePolynomial", Drifted)
    assert rt._piecewise_from_coefficients(t, c) is None
    y, dy, ddy = rng.normal(size=(3, 9, 2))
    built = rt._quintic_piecewise(t, y, dy, ddy)  # through the fallback: Polynomial objects
    monkeypatch.undo()
    np.testing.assert_allclose(built.vector_values(t), y.T, rtol=0, atol=1e-12)
    assert built.vector_values(t).tobytes() == rt._quintic_piecewise(t, y, dy, ddy).vector_values(t).tobytes()


def test_the_scenario_reference_is_quintic_with_a_fraction_of_the_cubic_knots():
    """joint_reference fits the quintic; on Fig. 4 it needs a fraction of the cubic's knots at the same bounds."""
    from diagrams.planning.reference_trajectory import orbit_angle_sampler

    s = _scenario("")
    fit = joint_reference(s)
    r = s.redundancy
    sample = orbit_angle_sampler(s.start, s.goal, s.duration_s, r.orbit_angle_rad, r.elbow, r.shoulder, start_configuration(s))
    cubic = fit_cubic_hermite(sample, 0.0, s.duration_s, 1e-10, 1e-9, rate_relative=True)
    assert fit.degree == 5 and cubic.degree == 3
    assert len(fit.breaks_s) * 4 < len(cubic.breaks_s)
    t = np.linspace(0.0, s.duration_s, 3001)
    y, dy = _values(fit.trajectory, t)
    ye, dye = sample(t, y)
    assert np.abs(y - ye).max() < 1e-10 and np.abs(dy - dye).max() < 1e-9


NEAR_THE_ROLL_AXIS = {
    # a random move of the sweep benchmark, 5 cm from the shoulder roll axis at 1.7 m/s
    "5cm": ["start=[-1.7473084895603144, -0.750116482647314, -0.0061564794403809785]",
            "goal=[1.7665310203118483, 0.648484810781148, 0.21939063495131483]", "duration_s=4"],
    # 6 mm from the axis: θ̇1 reaches 149 rad/s, and no spacing fits 1e-9 rad/s
    "6mm": ["start=[-0.7906228681522933, -0.937219155087314, -0.42305641015972206]",
            "goal=[0.9670557966340101, 1.1677784036302312, -0.7572435400483489]", "duration_s=5.557602619269213"],
    # 7 mm from the axis, with the pseudo-inverse (θ̇1 up to 32 rad/s)
    "7mm_pinv": ["start=[-0.39807882184316123, 1.5633655430412094, 0.7554204241431863]",
                 "goal=[0.4130992674112628, -1.5643879404948398, -0.9753863075068513]",
                 "duration_s=2.2428518607990773", "redundancy.scheme=pseudo_inverse"],
}


@pytest.mark.parametrize("name", sorted(NEAR_THE_ROLL_AXIS))
def test_paths_near_the_roll_axis_are_fitted_within_the_reported_bounds(name, rng):
    """Near the shoulder roll axis θ1 turns at tens of rad/s and rounding sets a floor
    under the attainable rate error (fit_cubic_hermite, Notes).  The fit must still
    converge, meet the value bound everywhere, and meet the rate bound it reports,
    1e-9 of the largest rate (that rate found independently on a dense grid), or the
    floor, 1e-7 of it, where it says it stopped there."""
    _, s = load_scenario("fig4", NEAR_THE_ROLL_AXIS[name])
    T = s.duration_s
    fit = joint_reference(s)
    p, _, _ = quintic_tip_path(np.linspace(0.0, T, 200001), s.start, s.goal, T)
    rho = np.hypot(p[:, 0], p[:, 1]).min()
    assert rho < 0.06  # the case is what it claims
    # the exact reference, independently: the closed form (orbit angle) or a tight RK5 integration
    if s.redundancy.scheme == "orbit_angle":
        t = np.sort(np.concatenate([rng.uniform(0.0, T, 20000), np.linspace(0.0, T, 200001)]))
        p, v, _ = quintic_tip_path(t, s.start, s.goal, T)
        q_exp = orbit_angle_joint_path(p, 0.0, s.redundancy.elbow, s.redundancy.shoulder, q_start=start_configuration(s))
        qd_exp = orbit_angle_rates(q_exp, v)
    else:
        t, x = _rk5_resolved_rate(s)
        q_exp, qd_exp = x[:, :4], x[:, 4:]
    largest = np.abs(qd_exp).max()
    assert largest > 5.0
    q, qd = _values(fit.trajectory, t)
    assert np.abs(q - q_exp).max() < TOL_RAD
    rate_bound = max(TOL_RAD, 1e-9 * largest)
    # within 2 %: the independent grid can miss the sharp peak of θ̇1 by that much
    assert rate_bound / 1.02 <= fit.rate_tolerance_rad_s <= rate_bound * 1.02
    err = np.abs(qd - qd_exp).max()
    assert err < (1e-7 * largest if fit.rate_floor_reached else rate_bound), (err, fit)
    # and the diagram serves it from C++, and retarget takes it
    arm = build_diagram(load_scenario("fig4")[1])
    arm.retarget(s)
    assert arm.reference_path == "trajectory" and arm.reference_fit.rate_tolerance_rad_s == fit.rate_tolerance_rad_s


def test_a_sampler_that_is_not_smooth_is_refused():
    """A kink (|t − 1|) cannot be fitted at any spacing: the fit says so."""

    def sample(t, near):
        return np.abs(t - 1.0)[:, None], np.sign(t - 1.0)[:, None]

    with pytest.raises(RuntimeError, match="could not be fitted"):
        fit_cubic_hermite(sample, 0.0, 2.1, tol_rad=1e-10, tol_rad_s=1e-9)
