"""overview.png drawn by the second process (diagrams.plots.plot_worker) is the figure the
process itself would draw, and a worker that fails costs nothing but time.

Independent check: the same result saved by ``save_overview`` in this process; the PNG
files must be equal byte for byte (Agg is deterministic), for a positioning-arm run, a
task with segment boundaries and the full arm's tool frame.
"""

from __future__ import annotations

import sys

import pytest

from diagrams.plots import plot_worker
from diagrams.simulation.validation import load_scenario
from diagrams.simulation.run import simulate
from diagrams.studies.tasks import run_task


@pytest.fixture(scope="module")
def results():
    out = {}
    for name, overrides in (("fig4", ["duration_s=1"]), ("pick_and_place", []), ("full_move_and_turn", ["duration_s=1", "sim_time_s=1.5"])):
        _, s = load_scenario(name, overrides)
        out[name] = run_task(s)  # plans a task's auto durations first
    return out


@pytest.mark.parametrize("name", ["fig4", "pick_and_place", "full_move_and_turn"])
def test_the_workers_png_is_the_one_this_process_draws(results, name, tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    from diagrams.plots.figures import save_overview

    result = results[name]
    (tmp_path / "worker").mkdir()
    path, why = plot_worker.OverviewWorker().finish(result, tmp_path / "worker", title=f"{name}\nsecond line")
    assert why is None and path == tmp_path / "worker" / "overview.png"
    here = save_overview(result, tmp_path, title=f"{name}\nsecond line")
    assert path.read_bytes() == here.read_bytes()


@pytest.mark.parametrize(
    "command, reason",
    [
        ([sys.executable, "-c", "import sys; sys.stderr.write('worker broke\\n'); sys.exit(3)"], "worker broke"),
        ([sys.executable, "-c", "import sys; sys.exit(4)"], "exit status 4"),
        ([sys.executable, "-c", "print('ok')"], "exit status 0"),  # says ok but wrote nothing
        (["/nonexistent/python"], "FileNotFoundError"),
    ],
)
def test_a_failing_worker_reports_why_and_leaves_no_file(results, tmp_path, command, reason):
    path, why = plot_worker.OverviewWorker(command).finish(results["fig4"], tmp_path)
    assert path is None and reason in why
    assert not (tmp_path / "overview.png").exists()


def test_a_worker_closed_after_its_job_was_handed_over_leaves_nothing_running(results, tmp_path):
    """The caller's run can fail after submit (a full disk while writing log.npz): close() stops all."""
    w = plot_worker.OverviewWorker([sys.executable, "-c", "import sys, time; sys.stdin.buffer.read(); time.sleep(30)"])
    proc = w._proc
    w.submit(results["fig4"], tmp_path)
    w.close()
    assert proc.poll() is not None and not w._thread.is_alive()
    assert w.wait() == (None, "stopped before it finished")
    assert not (tmp_path / "overview.png").exists()
