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
from diagrams.arm.kinematics import inverse_kinematics
from diagrams.planning.reference_trajectory import fit_cubic_hermite, fit_hermite, hermite5_eval
from diagrams.planning.scenario_reference import joint_reference, tip_reference
from diagrams.simulation.validation import load_scenario, scenario_from_yaml
from diagrams.simulation.diagram import build_diagram
from diagrams.simulation.run import simulate
from diagrams.systems.modal_controller import ModalController, modal_controller_diagram
from diagrams.systems.trajectory_source import QuinticTrajectorySource
from diagrams.systems.references import ResolvedRateReference
from diagrams.planning.trajectory import quintic_tip_path
from diagrams.control.modal import scenario_poles
from diagrams.planning.scenario_reference import start_configuration

TOL_RAD = 1e-9  # the bound, on values (rad) and rates (rad/s)

ORBIT_SCENARIOS = {
    "fig4": "",
    # another start and goal, crossing the workspace the other way
    "unequal_path": "start: [0.96, -0.4, 0.35]\ngoal: [-0.94, 0.54, -0.006]\nduration_s: 7.0\n",
    # another orbit angle on the paper's path
    "orbit_angle_0.3": "redundancy: {scheme: orbit_angle, orbit_angle_rad: 0.3, elbow: -1, shoulder: 1}\n",
    # the other elbow and shoulder branch
    "other_branch": "start: [0.5, -1.0, 0.6]\ngoal: [-0.3, -1.2, -0.7]\n"
    "redundancy: {scheme: orbit_angle, orbit_angle_rad: 0.0, elbow: 1, shoulder: -1}\n",
    # θ1 turns by more than π
    "joint_beyond_pi": "start: [-0.0624, 0.6983, -0.1417]\ngoal: [-0.756, -1.493, 0.327]\nduration_s: 12.0\n"
    "redundancy: {scheme: orbit_angle, orbit_angle_rad: 1.2, elbow: -1, shoulder: -1}\n",
    # θ1 passes ±π, where atan2 wraps, so the unwrap matters
    "across_the_wrap": "start: [-1.2, 0.6, -0.3]\ngoal: [-0.9, -0.7, 0.4]\n"
    "redundancy: {scheme: orbit_angle, orbit_angle_rad: 0.0, elbow: 1, shoulder: 1}\n",
}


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


@pytest.mark.parametrize("name", sorted(ORBIT_SCENARIOS))
def test_orbit_angle_reference_matches_the_closed_form(name, rng):
    s = _scenario(ORBIT_SCENARIOS[name])
    T = s.duration_s
    fit = joint_reference(s)
    t = np.sort(np.concatenate([rng.uniform(0.0, T, 20000), [0.0, T]]))
    p, v, _ = quintic_tip_path(t, s.start, s.goal, T)
    r = s.redundancy
    q_exp = orbit_angle_joint_path(p, r.orbit_angle_rad, r.elbow, r.shoulder, q_start=start_configuration(s))
    qd_exp = orbit_angle_rates(q_exp, v)
    q, qd = _values(fit.trajectory, t)
    np.testing.assert_array_less(np.abs(q - q_exp).max(), TOL_RAD)
    # rates: 1e-9 rad/s, or 1e-9 of the largest rate where that is larger (fit_cubic_hermite, Notes)
    rate_bound = max(TOL_RAD, 1e-9 * np.abs(qd_exp).max())
    assert fit.rate_tolerance_rad_s <= rate_bound * 1.001 and not fit.rate_floor_reached
    np.testing.assert_array_less(np.abs(qd - qd_exp).max(), rate_bound)
    np.testing.assert_allclose(q[:, 2], r.orbit_angle_rad, atol=1e-12)  # θ3 held
    # the cases are what they claim
    if name == "joint_beyond_pi":
        assert np.ptp(q_exp[:, 0]) > math.pi
    if name == "across_the_wrap":
        assert np.ptp(inverse_kinematics(p, r.orbit_angle_rad, r.elbow, r.shoulder)[:, 0]) > 1.9 * math.pi
        assert np.abs(np.diff(q[:, 0])).max() < 0.01  # while the reference stays continuous


@pytest.mark.parametrize("name", ["fig4", "across_the_wrap"])
def test_reference_holds_the_goal_after_T(name):
    """Through the C++ TrajectorySource, as the diagram sees it: θ_d = IK(goal), θ̇_d = 0 for t > T."""
    s = _scenario(ORBIT_SCENARIOS[name])
    arm = build_diagram(s)
    ctx = arm.diagram.CreateDefaultContext()
    r = s.redundancy
    path = quintic_tip_path(np.linspace(0, s.duration_s, 4001), s.start, s.goal, s.duration_s)[0]
    q_goal = orbit_angle_joint_path(path, r.orbit_angle_rad, r.elbow, r.shoulder, q_start=start_configuration(s))[-1]
    for t in (s.duration_s + 1e-6, 1.5 * s.duration_s, 2 * s.duration_s, 5 * s.duration_s):
        ctx.SetTime(t)
        xd = arm.desired_state_port.Eval(arm.reference.GetMyContextFromRoot(ctx))
        np.testing.assert_allclose(xd[:4], q_goal, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(xd[4:], 0.0)
        tip = arm.tip_state_port.Eval(arm.source.GetMyContextFromRoot(ctx))
        np.testing.assert_allclose(tip[:3], s.goal, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(tip[3:], 0.0)


def test_tip_reference_is_eq14(rng):
    s = _scenario(ORBIT_SCENARIOS["unequal_path"])
    traj = tip_reference(s)
    t = rng.uniform(0, s.duration_s, 2000)
    p, v, _ = quintic_tip_path(t, s.start, s.goal, s.duration_s)
    pt, vt = _values(traj, t)
    np.testing.assert_allclose(pt, p, rtol=0, atol=1e-13)
    np.testing.assert_allclose(vt, v, rtol=0, atol=1e-13)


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


@pytest.mark.parametrize(
    "extra",
    [
        "redundancy: {scheme: pseudo_inverse}\n",
        "start: [0.5, -1.0, 0.6]\ngoal: [-0.3, -1.2, -0.7]\nduration_s: 6.0\n"
        "redundancy: {scheme: pseudo_inverse, elbow: 1, shoulder: -1}\n",
    ],
    ids=["fig5", "other_path_and_branch"],
)
def test_pseudo_inverse_reference_matches_a_tight_rk5_integration(extra):
    s = _scenario(extra)
    t, x = _rk5_resolved_rate(s)
    q, qd = _values(joint_reference(s).trajectory, t)
    np.testing.assert_array_less(np.abs(q - x[:, :4]).max(), TOL_RAD)
    np.testing.assert_array_less(np.abs(qd - x[:, 4:]).max(), TOL_RAD)
    # held after T (exactly 0 through the TrajectorySource, which zeroes derivatives beyond T)
    assert np.abs(x[-1, 4:]).max() == 0.0 and np.abs(qd[t > s.duration_s]).max() < 1e-15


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


@pytest.mark.parametrize("tol", [0.0, -1.0, float("nan"), 1e-16])
def test_bad_tolerance_raises(tol):
    with pytest.raises(ValueError, match="tolerance"):
        joint_reference(_scenario(""), tol_rad=tol)


def test_bad_paths_raise():
    s = _scenario("sim_time_s: 1.0\n")
    with pytest.raises(ValueError, match="reference must be one of trajectory, leafsystem; got 'cpp'"):
        build_diagram(s, reference="cpp")
    with pytest.raises(ValueError, match="controller must be one of primitives, leafsystem"):
        build_diagram(s, controller="python")


# --------------------------------------------------------------------------- #
# The diagram
# --------------------------------------------------------------------------- #
@pytest.mark.parametrize("scheme", ["orbit_angle", "pseudo_inverse"])
def test_trajectory_diagram_structure(scheme):
    arm = build_diagram(_scenario(f"redundancy: {{scheme: {scheme}}}\nsim_time_s: 1.0\n"))
    names = {s.get_name() for s in arm.diagram.GetSystems()}
    assert {"plant", "tip_trajectory", "joint_trajectory", "gain_updater", "modal_controller"} <= names
    assert not names & {"quintic_source", "orbit_angle_reference", "resolved_rate_reference"}
    ctx = arm.create_context()
    assert ctx.num_continuous_states() == 8  # the plant only: θ_d is not integrated online
    assert ctx.num_discrete_state_groups() == 3  # the gain updater's (2) and the run monitor's maxima (1)
    assert arm.reference_path == "trajectory" and arm.reference_fit.max_rate_error_rad_s <= 0.5e-9


def test_primitive_controller_equals_the_python_modal_controller(rng):
    cpp, py = modal_controller_diagram(), ModalController()
    for _ in range(20):
        x, xd, g = rng.normal(size=8), rng.normal(size=8), rng.normal(scale=10, size=32)
        out = []
        for system in (cpp, py):
            ctx = system.CreateDefaultContext()
            system.GetInputPort("measured_state").FixValue(ctx, x)
            system.GetInputPort("desired_state").FixValue(ctx, xd)
            system.GetInputPort("gains").FixValue(ctx, g)
            out.append(system.GetOutputPort("torque").Eval(ctx).copy())
        expected = -g.reshape(4, 8) @ (x - xd)  # eq. (9), by hand
        np.testing.assert_allclose(out[0], expected, rtol=1e-14, atol=1e-13)
        np.testing.assert_allclose(out[1], expected, rtol=1e-14, atol=1e-13)


def _summary_numbers(res):
    s = res.summary()
    return np.array(s["max_abs_torque_Nm"]), s["max_tip_error_m"], np.array(s["final_joint_angles_rad"])


def _assert_same_run(fast, slow, rtol):
    tau_f, err_f, q_f = _summary_numbers(fast)
    tau_s, err_s, q_s = _summary_numbers(slow)
    np.testing.assert_allclose(tau_f, tau_s, rtol=rtol, atol=0)
    np.testing.assert_allclose(err_f, err_s, rtol=rtol, atol=0)
    # final angles: relative to 1 rad, since θ3 ends at 0 in Figs. 4 and 6
    np.testing.assert_allclose(q_f, q_s, rtol=rtol, atol=rtol)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["fig4", "fig6"])
def test_paper_runs_agree_with_the_leafsystem_path(name):
    _, s = load_scenario(name)
    fast = simulate(s, chunks=1)
    slow = simulate(s, chunks=1, reference="leafsystem", controller="leafsystem")
    _assert_same_run(fast, slow, 1e-6)


@pytest.mark.slow
def test_fig5_agrees_with_the_leafsystem_path():
    """At the default accuracy (1e-6) the LeafSystem path integrates θ_d online with
    RK3 in 10 ms steps, 5e-9 rad off eq. (15), which moves Fig. 5's peak torque by
    1.4e-6 relative (as much as the plant's own integration error does: tightening
    the accuracy to 1e-8 moves it by 1.4e-6 too).  Both paths are therefore compared
    at accuracy 1e-8, where the online integration is 6e-10 rad off."""
    _, s = load_scenario("fig5", ["simulator.accuracy=1e-8"])  # the shipped scenario
    fast = simulate(s, chunks=1)
    slow = simulate(s, chunks=1, reference="leafsystem", controller="leafsystem")
    _assert_same_run(fast, slow, 1e-6)
    np.testing.assert_allclose(fast.q_desired, slow.q_desired, rtol=0, atol=2e-9)


RETARGET = [
    "",
    "start: [0.5, -1.0, 0.6]\ngoal: [-0.3, -1.2, -0.7]\nduration_s: 3.0\nsim_time_s: 1.5\npayload_mass_kg: 30.0\n"
    "redundancy: {scheme: orbit_angle, orbit_angle_rad: 0.0, elbow: 1, shoulder: -1}\n",
    "start: [0.96, -0.4, 0.35]\ngoal: [-0.94, 0.54, -0.006]\nduration_s: 3.0\nsim_time_s: 1.5\n"
    "redundancy: {scheme: pseudo_inverse}\n",
    "duration_s: 2.0\nsim_time_s: 1.5\nomega_rad_s: 3.7\nzeta: 0.8\n",  # other equal poles
    "duration_s: 2.0\nsim_time_s: 1.5\nmodal_poles: [{omega_rad_s: 2.0, zeta: 0.7}, {omega_rad_s: 3.0, zeta: 0.8}, "
    "{omega_rad_s: 4.0, zeta: 0.9}, {omega_rad_s: 5.0, zeta: 1.0}]\n",  # one pair per mode (eq. 9)
]


def _assert_results_equal(a, b, rtol=1e-9):
    for field in ("t", "q", "v", "tau", "tip", "tip_desired", "q_desired", "v_desired", "gain_update_times"):
        x, y = getattr(a, field), getattr(b, field)
        assert x.shape == y.shape, field
        np.testing.assert_allclose(x, y, rtol=rtol, atol=rtol * max(1.0, np.abs(y).max()), err_msg=field)
    assert a.gain_updates == b.gain_updates and a.integrator_steps == b.integrator_steps


def test_retarget_equals_a_fresh_build():
    base = _scenario("duration_s: 2.0\nsim_time_s: 1.5\n")
    arm = build_diagram(base)
    for extra in RETARGET[1:] + RETARGET[:1]:
        s = _scenario(extra) if extra else base
        arm.retarget(s)
        assert arm.scenario is s
        _assert_results_equal(simulate(s, diagram=arm, chunks=1), simulate(s, chunks=1))


def test_retargeted_poles_give_the_bytes_of_a_fresh_build():
    """ω and ζ are a parameter of the gain updater's context (``GainUpdater.set_poles``), not the diagram's structure.

    Before, a change of poles was refused and a sweep over ω rebuilt its
    diagram for every run.  The gains are computed from the same numbers
    either way, so the runs must agree bit for bit, in the held and the
    continuous modes, and back again to the poles the diagram was built with;
    the reused diagram runs on its reused context (``reuse_context=True``,
    as a sweep does), which must take each scenario's poles.
    """
    from diagrams.control.modal import ModalPoles

    for mode in ("periodic", "continuous"):
        base = _scenario(f"duration_s: 2.0\nsim_time_s: 1.5\ngain_update: {{mode: {mode}}}\n")
        arm = build_diagram(base)
        upd = arm.gain_updater
        assert upd.default_poles == scenario_poles(base)
        for extra in RETARGET[-2:] + [""]:
            s = _scenario(f"gain_update: {{mode: {mode}}}\n" + extra) if extra else base
            arm.retarget(s)
            assert upd.default_poles == scenario_poles(base)  # the system is not changed: the context is
            assert upd.poles(upd.GetMyContextFromRoot(arm.create_context(reuse=True))) == scenario_poles(s)
            assert upd.poles(upd.GetMyContextFromRoot(arm.create_context())) == scenario_poles(s)
            a, b = simulate(s, diagram=arm, chunks=1, reuse_context=True), simulate(s, chunks=1)
            for field in ("t", "q", "v", "tau", "tip", "q_desired", "v_desired", "gain_update_times"):
                np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=f"{mode} {extra!r}: {field}")
            assert {k: v for k, v in a.summary().items() if k != "wall_time_s"} == {k: v for k, v in b.summary().items() if k != "wall_time_s"}
    with pytest.raises(ValueError, match="one pair per joint"):
        arm.gain_updater.set_poles(arm.gain_updater.CreateDefaultContext(), ModalPoles.equal(2.0, 1.0, n=3))
    # two contexts of the one diagram, each set up for its own scenario, keep their own poles
    other = _scenario(f"gain_update: {{mode: {mode}}}\n" + RETARGET[-1])
    arm.retarget(other)
    a = arm.create_context()
    arm.retarget(base)
    b = arm.create_context()
    assert upd.poles(upd.GetMyContextFromRoot(a)) == scenario_poles(other) != scenario_poles(base) == upd.poles(upd.GetMyContextFromRoot(b))


def test_retarget_refuses_what_is_built_in():
    s = _scenario("sim_time_s: 1.0\n")
    arm = build_diagram(s)
    for extra, field in [
        ("gain_update: {mode: pitch_angle}\n", "gain_update.mode"),
        ("gain_update: {period_s: 0.1}\n", "gain_update.period_s"),
        ("log_period_s: 0.02\n", "log_period_s"),
    ]:
        with pytest.raises(ValueError, match=f"retarget cannot change '{field}'"):
            arm.retarget(_scenario("sim_time_s: 1.0\n" + extra))
    with pytest.raises(ValueError, match="reference='trajectory'"):
        build_diagram(s, reference="leafsystem").retarget(s)


def _python_calls_into_systems(run):
    """Calls from Drake into methods defined in diagrams/systems during ``run()``."""
    import sys
    from pathlib import Path

    import diagrams.systems

    root = str(Path(diagrams.systems.__file__).resolve().parent)
    count = 0

    def profile(frame, event, arg):
        nonlocal count
        if event == "call" and frame.f_code.co_filename.startswith(root):
            if frame.f_back is None or not frame.f_back.f_code.co_filename.startswith(root):
                count += 1

    sys.setprofile(profile)
    try:
        result = run()
    finally:
        sys.setprofile(None)
    return count, result


def test_default_diagram_runs_python_only_at_gain_updates():
    """With the C++ reference and controller, Python runs at the held-gain updates only
    (the update and the RunMonitor's sample just after it, plus the initialisation),
    not at every step."""
    s = _scenario("sim_time_s: 2.0\n")
    fast = build_diagram(s)
    calls, res = _python_calls_into_systems(lambda: simulate(s, diagram=fast, chunks=1))
    assert res.gain_updates == 9  # t = 0, 0.25, ..., 2.0
    assert calls <= 3 * res.gain_updates
    # the counter does see the Python path: several calls per integrator step
    slow = build_diagram(s, reference="leafsystem", controller="leafsystem")
    calls_slow, res_slow = _python_calls_into_systems(lambda: simulate(s, diagram=slow, chunks=1))
    assert calls_slow > 3 * res_slow.integrator_steps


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


def test_a_reference_that_cannot_be_fitted_falls_back_to_the_closed_form_systems(monkeypatch):
    """If the fit fails, the diagram serves the closed form from the LeafSystems (and
    says so), and retarget refuses with a ValueError so that a caller rebuilds."""
    import diagrams.simulation.diagram as simulation

    def refuse(*args, **kwargs):
        raise RuntimeError("the reference could not be fitted (forced by the test)")

    _, s = load_scenario("fig4", ["sim_time_s=1", "allow_truncated_run=true"])
    fitted = build_diagram(load_scenario("fig4")[1])  # before the fit is made to fail
    monkeypatch.setattr(simulation, "joint_reference", refuse)
    arm = build_diagram(s)
    assert arm.reference_path == "leafsystem" and arm.reference_fit is None
    fallback = simulate(s, diagram=arm).summary()
    explicit = simulate(s, reference="leafsystem").summary()
    assert fallback["max_abs_torque_Nm"] == explicit["max_abs_torque_Nm"]
    with pytest.raises(ValueError, match="retarget cannot fit"):
        fitted.retarget(s)
