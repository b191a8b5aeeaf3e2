"""The reference logs computed after the run (``diagrams.monitoring.trajectory_log``).

On the trajectory path the tip path [x_d; ẋ_d] and the joint reference
[θ_d; θ̇_d] come from C++ ``TrajectorySource`` systems, and their logs are
evaluated at the state log's sample times after the run instead of being
logged at every step.  The independent check is Drake itself: the source's
own output port, evaluated in a context set to each sample time, must give
the same numbers to the bit, inside the trajectory's span, at its end and
after it (where the source zeroes the derivative).
"""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.systems.primitives import LogVectorOutput, TrajectorySource, VectorLogSink
from pydrake.trajectories import PiecewisePolynomial

from diagrams.monitoring.trajectory_log import TrajectoryLog
from diagrams.simulation.validation import load_scenario, scenario_from_yaml
from diagrams.simulation.diagram import build_diagram
from diagrams.simulation.run import simulate


def _source_output(source, times) -> np.ndarray:
    """What ``source`` outputs at each time, (k, size): Drake's own evaluation, one context per time."""
    ctx = source.CreateDefaultContext()
    out = []
    for t in times:
        ctx.SetTime(float(t))
        out.append(np.array(source.get_output_port(0).Eval(ctx)))
    return np.array(out).reshape(len(times), -1)


def _trajectory_logs(arm) -> list:
    """(name, log, source) of every TrajectoryLog of ``arm``."""
    sources = {"tip_desired": arm.source, "desired_state": arm.reference}
    out = []
    for group in (arm.loggers, arm.step_loggers):
        for name, log in group.items():
            if isinstance(log, TrajectoryLog):
                out.append((name, log, sources[name]))
    return out


def _run(arm):
    """Run ``arm``'s scenario on it; (result, the final root context)."""
    from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

    ctx = arm.create_context()
    sim = Simulator(arm.diagram, ctx)
    ApplySimulatorConfig(arm.scenario.simulator, sim)
    sim.Initialize()
    sim.AdvanceTo(arm.scenario.sim_time)
    return ctx


class _Clock:
    def __init__(self, times):
        self.times = np.asarray(times, dtype=float)

    def FindLog(self, context):  # noqa: N802
        return self

    def sample_times(self):
        return self.times


def test_a_trajectory_log_is_the_sources_output_inside_at_the_ends_and_outside():
    breaks = [0.0, 0.4, 1.0]
    values = np.array([[0.0, 1.0, -2.0], [3.0, 0.5, 0.25]])
    traj = PiecewisePolynomial.CubicShapePreserving(breaks, values, zero_end_point_derivatives=False)
    times = [-0.5, 0.0, 0.1, 0.4, 0.7, 1.0, 1.5, 30.0]
    log = TrajectoryLog(_Clock(times), traj).FindLog(None)
    want = _source_output(TrajectorySource(traj, output_derivative_order=1), times)
    np.testing.assert_array_equal(log.data().T, want)
    assert log.num_samples() == len(times) and np.array_equal(log.sample_times(), times)
    rate = log.data()[2:]
    assert np.all(rate[:, [0, 6, 7]] == 0.0) and np.any(rate[:, [2, 4]] != 0.0)  # zero outside [0, 1] only
    empty = TrajectoryLog(_Clock([]), traj).FindLog(None)
    assert empty.data().shape == (4, 0)
    # the same log read again at other sample times (another run of the diagram) follows them
    clock = _Clock(times)
    again = TrajectoryLog(clock, traj)
    again.FindLog(None)
    clock.times = np.array([0.2, 0.9])
    np.testing.assert_array_equal(again.FindLog(None).data().T, _source_output(TrajectorySource(traj, output_derivative_order=1), [0.2, 0.9]))


def test_a_trajectory_log_follows_set_trajectory():
    a = PiecewisePolynomial.FirstOrderHold([0.0, 1.0], np.array([[0.0, 1.0]]))
    b = PiecewisePolynomial.FirstOrderHold([0.0, 2.0], np.array([[5.0, 1.0]]))
    log = TrajectoryLog(_Clock([0.5, 1.5]), a)
    first = log.FindLog(None).data().copy()
    log.set_trajectory(b)
    assert log.trajectory is b
    np.testing.assert_array_equal(log.FindLog(None).data().T, _source_output(TrajectorySource(b, output_derivative_order=1), [0.5, 1.5]))
    assert not np.array_equal(first, log.FindLog(None).data())


@pytest.mark.parametrize(
    "name, overrides",
    [
        ("fig4", ["log_at=steps"]),
        ("fig4", []),  # on the 10 ms clock: t = T = 10 s is a sample
        ("fig4", ["redundancy.scheme=pseudo_inverse", "log_at=steps", "sim_time_s=12"]),
        ("full_move_and_turn", ["log_at=steps"]),
    ],
)
def test_reference_logs_equal_the_sources_output_at_every_sample(name, overrides):
    _, s = load_scenario(name, overrides)
    arm = build_diagram(s)
    ctx = _run(arm)
    logs = _trajectory_logs(arm)
    assert {n for n, _, _ in logs} == {"tip_desired", "desired_state"}
    T = s.duration_s
    for _, log, source in logs:
        got = log.FindLog(ctx)
        t = got.sample_times()
        assert np.any(t > T) and np.any(t < T)  # inside the span and after it, where the rate is zeroed
        np.testing.assert_array_equal(got.data().T, _source_output(source, t))
    if s.log_at == "clock":
        assert np.any(arm.loggers["state"].FindLog(ctx).sample_times() == T)


def test_the_leafsystem_path_logs_its_reference_in_cpp_and_agrees():
    _, s = load_scenario("fig4", ["log_at=steps", "sim_time_s=12"])
    leaf = build_diagram(s, reference="leafsystem")
    assert not _trajectory_logs(leaf)
    assert isinstance(leaf.step_loggers["tip_desired"], VectorLogSink)
    a, b = simulate(s, diagram=leaf), simulate(s)
    # different step sequences of one integration: compare where both have samples (T = 10 s) and the end
    np.testing.assert_allclose(b.tip_desired[-1], a.tip_desired[-1], atol=1e-12)
    np.testing.assert_allclose(b.q_desired[-1], a.q_desired[-1], atol=1e-9)


def test_retarget_and_a_task_move_the_logs_with_the_sources():
    _, s = load_scenario("fig4", ["log_at=steps", "sim_time_s=12"])
    _, other = load_scenario("fig4", ["log_at=steps", "sim_time_s=12", "goal=[0.9, 0.9, 0.3]", "duration_s=6"])
    arm = build_diagram(s)
    arm.retarget(other)
    ctx = _run(arm)
    for _, log, source in _trajectory_logs(arm):
        got = log.FindLog(ctx)
        np.testing.assert_array_equal(got.data().T, _source_output(source, got.sample_times()))
    assert np.allclose(arm.step_loggers["tip_desired"].FindLog(ctx).data()[:3, -1], [0.9, 0.9, 0.3], atol=1e-12)
    task = scenario_from_yaml(
        "start: [-0.8, 1.0, 0.6]\nomega_rad_s: 3.0\nlog_at: steps\ntask:\n"
        "  - {goal: [-0.6, 1.1, 0.3], payload_mass_kg: 0.0, duration_s: 1.0, dwell_s: 0.2}\n"
        "  - {goal: [-0.3, 1.2, 0.0], payload_mass_kg: 20.0, duration_s: 1.0, dwell_s: 0.2}\n"
    )
    r = simulate(task)
    np.testing.assert_allclose(r.tip_desired[-1], [-0.3, 1.2, 0.0], atol=1e-12)
    # the logged path is each segment's quintic: the first segment's end at t = 1 s
    k = int(np.argmin(np.abs(r.t - 1.0)))
    assert abs(r.t[k] - 1.0) < 0.05
    assert np.linalg.norm(r.tip_desired[k] - [-0.6, 1.1, 0.3]) < 1e-3


def test_a_logger_of_the_source_in_the_same_run_agrees_to_the_bit(monkeypatch):
    """An extra C++ per-step logger on the joint source, in the run itself, against the TrajectoryLog."""
    _, s = load_scenario("fig4", ["log_at=steps", "sim_time_s=12"])
    import diagrams.simulation.diagram as simulation

    real = simulation.add_monitor_and_loggers
    extra = {}

    def with_extra(builder, scenario, plant, torque_port, applied_port, tip_port, desired_port, *args, **kwargs):
        out = real(builder, scenario, plant, torque_port, applied_port, tip_port, desired_port, *args, **kwargs)
        extra["log"] = LogVectorOutput(desired_port, builder)
        return out

    monkeypatch.setattr(simulation, "add_monitor_and_loggers", with_extra)
    arm = build_diagram(s)
    ctx = _run(arm)
    cpp = extra["log"].FindLog(ctx)
    ours = arm.step_loggers["desired_state"].FindLog(ctx)
    np.testing.assert_array_equal(ours.sample_times(), cpp.sample_times())
    np.testing.assert_array_equal(ours.data(), cpp.data())


def test_a_trajectory_swapped_into_the_source_behind_the_logs_back_raises():
    """UpdateTrajectory on the source alone would leave the log on the old path: it says so instead."""
    _, s = load_scenario("fig4", ["log_at=steps", "sim_time_s=12"])
    _, other = load_scenario("fig4", ["log_at=steps", "sim_time_s=12", "goal=[0.9, 0.9, 0.3]", "duration_s=6"])
    arm = build_diagram(s)
    from diagrams.planning.scenario_reference import joint_reference

    arm.reference.UpdateTrajectory(joint_reference(other).trajectory)  # not arm.set_trajectories
    with pytest.raises(RuntimeError, match="serves another trajectory.*set_trajectories"):
        simulate(s, diagram=arm)
    # the unit: a log given one trajectory, its source serving another
    a = PiecewisePolynomial.FirstOrderHold([0.0, 1.0], np.array([[0.0, 1.0]]))
    b = PiecewisePolynomial.FirstOrderHold([0.0, 1.0], np.array([[0.0, 2.0]]))
    src = TrajectorySource(a, output_derivative_order=1)
    assert TrajectoryLog(_Clock([0.0, 0.5, 1.0]), a, source=src).FindLog(None).num_samples() == 3
    src.UpdateTrajectory(b)
    with pytest.raises(RuntimeError, match="serves another trajectory"):
        TrajectoryLog(_Clock([0.0, 0.5, 1.0]), a, source=src, name="x").FindLog(None)


# --------------------------------------------------------------------------- #
# TrajectoryLog on a stub clock and a hand trajectory: y = [t², −t²] on [1, 3] (cubic Hermite
# reproduces a quadratic exactly), so ẏ = [2t, −2t] inside [1, 3], ends included, and 0 outside
# --------------------------------------------------------------------------- #
class _Clock:
    """A stand-in for a VectorLogSink: FindLog(context) returns a log with the given sample times."""

    def __init__(self, times):
        self.times = np.asarray(times, dtype=float)

    def FindLog(self, context):  # noqa: N802
        from diagrams.monitoring.trajectory_log import SampledLog

        return SampledLog(self.times, np.zeros((1, len(self.times))))


def _square():
    from pydrake.trajectories import PiecewisePolynomial

    return PiecewisePolynomial.CubicHermite([1.0, 3.0], np.array([[1.0, 9.0], [-1.0, -9.0]]), np.array([[2.0, 6.0], [-2.0, -6.0]]))


def test_the_log_rows_are_the_values_then_the_rates_and_the_rate_is_zero_only_outside_the_span():
    from diagrams.monitoring.trajectory_log import TrajectoryLog

    t = np.array([0.0, 0.5, 1.0, 2.0, 3.0, 3.5])
    log = TrajectoryLog(_Clock(t), _square(), name="ref").FindLog(None)
    assert log.num_samples() == 6 and log.data().shape == (4, 6)
    np.testing.assert_array_equal(log.sample_times(), t)
    clipped = np.clip(t, 1.0, 3.0)  # a trajectory holds its end values outside its span
    np.testing.assert_allclose(log.data()[0], clipped**2, rtol=0, atol=1e-12)
    np.testing.assert_allclose(log.data()[1], -(clipped**2), rtol=0, atol=1e-12)
    inside = (t >= 1.0) & (t <= 3.0)
    np.testing.assert_allclose(log.data()[2], np.where(inside, 2 * t, 0.0), rtol=0, atol=1e-12)
    np.testing.assert_allclose(log.data()[3], np.where(inside, -2 * t, 0.0), rtol=0, atol=1e-12)


def test_an_empty_clock_gives_an_empty_log_of_twice_the_rows():
    from diagrams.monitoring.trajectory_log import TrajectoryLog

    log = TrajectoryLog(_Clock([]), _square()).FindLog(None)
    assert log.data().shape == (4, 0) and log.num_samples() == 0


def test_the_log_is_cached_per_sample_times_and_forgotten_on_a_swap():
    from pydrake.trajectories import PiecewisePolynomial

    from diagrams.monitoring.trajectory_log import TrajectoryLog

    clock = _Clock([1.0, 2.0])
    tl = TrajectoryLog(clock, _square(), name="a")
    first = tl.FindLog(None)
    assert tl.FindLog(None) is first  # the same times: the same object
    clock.times = np.array([1.0, 2.5])
    second = tl.FindLog(None)
    assert second is not first
    np.testing.assert_allclose(second.data()[0], [1.0, 6.25], atol=1e-12)
    other = PiecewisePolynomial.FirstOrderHold([1.0, 3.0], np.array([[0.0, 2.0], [0.0, 0.0]]))  # y1 = t − 1
    tl.set_trajectory(other)
    assert tl.trajectory is other
    third = tl.FindLog(None)
    np.testing.assert_allclose(third.data()[0], [0.0, 1.5], atol=1e-12)
    np.testing.assert_allclose(third.data()[2], [1.0, 1.0], atol=1e-12)  # its own derivative, not the old one's
    assert tl.get_name() == "a"
    tl.set_name("b")
    assert tl.get_name() == "b"


def test_a_sampled_log_holds_its_arrays():
    from diagrams.monitoring.trajectory_log import SampledLog

    t, d = np.array([0.0, 1.0, 2.0]), np.arange(6.0).reshape(2, 3)
    log = SampledLog(t, d)
    assert log.sample_times() is t and log.data() is d and log.num_samples() == 3
