"""A diagram's reusable context (``ArmDiagram.create_context(reuse=True)``, ``simulate(reuse_context=True)``).

A sweep worker runs every sample on one context per diagram, reset between
runs, because contexts allocated later lie far from the diagram in memory
and slow Drake's per-step work (see ``ArmDiagram.create_context``).  The
independent reference here is a run on a new context
(``CreateDefaultContext``), the path every run took before: a run on the
reset context must give the same bytes, whatever ran on it before (another
scenario, a run that failed part-way), and results returned earlier must not
change when the context is used again.
"""

from __future__ import annotations

import hashlib
import threading

import numpy as np
import pytest

from diagrams.simulation.validation import load_scenario
from diagrams.simulation.arm_diagram import SimulationDiverged
from diagrams.simulation.diagram import build_diagram
from diagrams.simulation.run import simulate

_ARRAYS = ("t", "q", "v", "tau", "tau_applied", "tip", "tip_desired", "q_desired", "v_desired", "gain_update_times")


def _digest(result) -> str:
    """SHA-256 of a result's arrays and of its summary without the wall time."""
    h = hashlib.sha256()
    for name in _ARRAYS:
        h.update(np.ascontiguousarray(getattr(result, name)).tobytes())
    summary = result.summary()
    summary.pop("wall_time_s")
    h.update(repr(sorted(summary.items())).encode())
    return h.hexdigest()


SHORT = ["duration_s=2.0", "sim_time_s=2.5"]
#: (base scenario, overrides): a plain run, the real loop's pieces, the other
#: schemes and gain-update modes, a wall, and the 7-DOF arm.
CASES = [
    ("fig4", SHORT),
    ("fig4", SHORT + ["log_at=clock"]),
    ("fig4", SHORT + ["sensor.counts_per_rev=4096", "sensor.angle_noise_std_rad=1e-4", "sensor.rate_noise_std_rad_s=1e-3"]),
    ("fig4", SHORT + ["controller.rate_hz=200", "controller.delay_samples=1", "motor.model=dc"]),
    ("fig4", SHORT + ["gain_update.mode=pitch_angle", "redundancy.scheme=pseudo_inverse"]),
    ("fig4", SHORT + ["start=[0.7, 1.2, -0.8]", "wall.point=[0.6, 1.2, -0.8]", "wall.normal=[2, 0, 0]", "wall.goal_behind_wall_m=0.02"]),
    ("full_move_and_turn", ["duration_s=2.0", "sim_time_s=2.5"]),
]


def _other(name, overrides):
    """The same structure with another move: a different duration and simulated time."""
    return load_scenario(name, [*overrides, "duration_s=1.5", "sim_time_s=1.8"])[1]


@pytest.mark.parametrize("name, overrides", CASES, ids=[f"{n}:{' '.join(o[2:]) or 'plain'}" for n, o in CASES])
def test_a_run_on_the_reused_context_is_the_run_on_a_new_one(name, overrides):
    _, s = load_scenario(name, overrides)
    arm = build_diagram(s)
    fresh = simulate(s, diagram=arm)  # a new context, as every run had before
    other = _other(name, overrides)
    arm.retarget(other)
    first = simulate(other, diagram=arm, reuse_context=True)  # dirties the reusable context
    kept = _digest(first)
    arm.retarget(s)
    again = simulate(s, diagram=arm, reuse_context=True)
    assert _digest(again) == _digest(fresh)
    assert _digest(first) == kept  # the earlier result holds copies, not views of the reused context
    assert arm.create_context(reuse=True) is arm.create_context(reuse=True)


def test_a_run_after_a_failed_run_on_the_reused_context_is_the_run_on_a_new_one():
    _, s = load_scenario("fig4", SHORT)
    arm = build_diagram(s)
    fresh = simulate(s, diagram=arm)
    _, failing = load_scenario("fig4", [*SHORT, "simulator.accuracy=1e-300"])  # error control gives up part-way
    arm.retarget(failing)
    with pytest.raises(SimulationDiverged):
        simulate(failing, diagram=arm, reuse_context=True)
    assert arm.create_context(reuse=True).get_time() == 0.0
    arm.retarget(s)
    assert _digest(simulate(s, diagram=arm, reuse_context=True)) == _digest(fresh)


def _context_values(context) -> dict:
    """Everything of a root context that a run reads or writes, as plain arrays."""
    return {
        "time": context.get_time(),
        "accuracy": context.get_accuracy(),
        "continuous": context.get_continuous_state_vector().CopyToVector(),
        "discrete": [context.get_discrete_state(i).value().copy() for i in range(context.num_discrete_state_groups())],
        "parameters": [context.get_numeric_parameter(i).get_value().copy() for i in range(context.num_numeric_parameter_groups())],
    }


@pytest.mark.parametrize("name, overrides", [CASES[0], CASES[3], CASES[6]], ids=["fig4", "real_loop", "full_arm"])
def test_reset_context_gives_back_a_new_contexts_values_and_empty_logs(name, overrides):
    from pydrake.systems.analysis import Simulator

    _, s = load_scenario(name, overrides)
    arm = build_diagram(s)
    context = arm.create_context(reuse=True)
    simulator = Simulator(arm.diagram, context)
    simulator.Initialize()
    simulator.AdvanceTo(0.7)
    context.SetAccuracy(1e-4)
    arm.plant.SetPositions(arm.plant.GetMyMutableContextFromRoot(context), np.full(arm.n_joints, 0.3))
    arm.gain_updater.set_model_payload_mass(arm.gain_updater.GetMyMutableContextFromRoot(context), 7.0)
    sinks = arm._log_sinks
    assert sinks and all(sink.FindLog(context).num_samples() > 0 for sink in sinks)
    arm.reset_context(context)
    new = arm.diagram.CreateDefaultContext()
    got, want = _context_values(context), _context_values(new)
    assert got["time"] == want["time"] == 0.0
    assert got["accuracy"] is None and want["accuracy"] is None
    np.testing.assert_array_equal(got["continuous"], want["continuous"])
    assert len(got["discrete"]) == len(want["discrete"]) and len(got["parameters"]) == len(want["parameters"])
    for a, b in zip(got["discrete"] + got["parameters"], want["discrete"] + want["parameters"]):
        np.testing.assert_array_equal(a, b)
    assert all(sink.FindLog(context).num_samples() == 0 for sink in sinks)
    # the updater's record of its updates (abstract state) is empty again too
    assert arm.gain_updater.update_count(arm.gain_updater.GetMyContextFromRoot(context)) == 0
    assert len(arm.gain_updater.update_times(arm.gain_updater.GetMyContextFromRoot(context))) == 0


def test_each_thread_gets_its_own_reusable_context():
    _, s = load_scenario("fig4", SHORT)
    arm = build_diagram(s)
    mine = arm.create_context(reuse=True)
    theirs = []
    worker = threading.Thread(target=lambda: theirs.extend([arm.create_context(reuse=True), arm.create_context(reuse=True)]))
    worker.start()
    worker.join()
    assert theirs[0] is theirs[1]  # reused within the thread
    assert theirs[0] is not mine  # never shared between threads
    assert arm.create_context() is not mine  # without reuse, a new context as before
