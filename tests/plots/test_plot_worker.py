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


# --------------------------------------------------------------------------- #
# The job's contents, and the caller's side against stub workers (no simulation: a hand-made result)
# --------------------------------------------------------------------------- #
def _stub_result():
    import types

    import numpy as np

    return types.SimpleNamespace(
        t=np.array([0.0, 1.0]), tip=np.zeros((2, 3)), tip_desired=np.ones((2, 3)), tau=np.array([[1.0, 2.0], [3.0, -4.0]]),
        q=np.zeros((2, 2)), gain_update_times=np.array([0.0]), peak_torque_Nm=np.array([3.0, 4.0]), boundary_times_s=None,
        extra_summary={"arm": "full"}, stats=types.SimpleNamespace(max_tip_error_m=0.25), v=np.ones((2, 2)),
    )


def test_overview_data_takes_the_plotted_fields_that_exist_and_the_max_tip_error():
    r = _stub_result()
    data = plot_worker.overview_data(r)
    assert set(data) == {"t", "tip", "tip_desired", "tau", "q", "gain_update_times", "peak_torque_Nm", "extra_summary", "max_tip_error_m"}
    assert data["max_tip_error_m"] == 0.25 and data["tau"] is r.tau  # boundary_times_s (None) and v (not plotted) left out
    del r.stats
    assert "max_tip_error_m" not in plot_worker.overview_data(r)


def test_result_view_gives_back_the_attributes_and_the_stats():
    data = plot_worker.overview_data(_stub_result())
    view = plot_worker.result_view(data)
    assert view.stats.max_tip_error_m == 0.25 and not hasattr(view, "max_tip_error_m")
    assert view.tau is data["tau"] and view.extra_summary == {"arm": "full"}
    assert not hasattr(plot_worker.result_view({"t": 1}), "stats")


def test_the_worker_is_handed_the_data_the_title_and_the_folder(tmp_path):
    """A stub worker unpickles its stdin into a file and answers ok after writing overview.png."""
    import pickle

    code = (
        "import pickle, sys, pathlib; job = pickle.loads(sys.stdin.buffer.read()); "
        f"pathlib.Path({str(tmp_path / 'job.pkl')!r}).write_bytes(pickle.dumps(job)); "
        "pathlib.Path(job['out_dir'], 'overview.png').write_bytes(b'png'); print('ok')"
    )
    path, why = plot_worker.OverviewWorker([sys.executable, "-c", code]).finish(_stub_result(), tmp_path, title="T\n2")
    assert why is None and path == tmp_path / "overview.png"
    job = pickle.loads((tmp_path / "job.pkl").read_bytes())
    assert job["title"] == "T\n2" and job["out_dir"] == str(tmp_path) and job["data"]["max_tip_error_m"] == 0.25


@pytest.mark.parametrize(
    "tail, reason",
    [
        ("print('ok'); sys.exit(5)", "exit status 5"),  # wrote a file, said ok, but failed
        ("print('not ok')", "exit status 0"),  # wrote a file but did not say ok
    ],
)
def test_a_worker_that_did_not_finish_cleanly_leaves_no_file(tmp_path, tail, reason):
    code = f"import sys, pathlib; sys.stdin.buffer.read(); pathlib.Path({str(tmp_path)!r}, 'overview.png').write_bytes(b'x'); {tail}"
    path, why = plot_worker.OverviewWorker([sys.executable, "-c", code]).finish(_stub_result(), tmp_path)
    assert path is None and why == reason
    assert not (tmp_path / "overview.png").exists()


def test_a_worker_that_does_not_answer_in_time_is_stopped_and_its_file_removed(tmp_path, monkeypatch):
    monkeypatch.setattr(plot_worker, "TIMEOUT_S", 0.5)
    code = f"import sys, time, pathlib; sys.stdin.buffer.read(); pathlib.Path({str(tmp_path)!r}, 'overview.png').write_bytes(b'x'); time.sleep(30)"
    w = plot_worker.OverviewWorker([sys.executable, "-c", code])
    proc = w._proc
    path, why = w.finish(_stub_result(), tmp_path)
    assert path is None and why == "no answer in 0.5 s"
    assert proc.poll() is not None and not (tmp_path / "overview.png").exists()


def test_the_default_command_is_this_module_by_the_same_python():
    w = plot_worker.OverviewWorker(["true"])
    assert w.command == ["true"]
    w.close()
    assert plot_worker.OverviewWorker.__init__.__defaults__ == (None,)
    w = plot_worker.OverviewWorker.__new__(plot_worker.OverviewWorker)
    import subprocess

    class _NoStart:
        def __init__(self, *a, **k):
            raise OSError("no")

    import unittest.mock as mock

    with mock.patch.object(subprocess, "Popen", _NoStart):
        w.__init__()
    assert w.command == [sys.executable, "-m", "diagrams.plots.plot_worker"]
    assert w.wait() == (None, "OSError: no")


def test_the_workers_main_draws_the_job_from_stdin_and_says_ok(tmp_path, monkeypatch, capsys):
    """main() in this process, with the job on a stand-in stdin: overview.png is the figure
    save_overview draws for the same data and title (equal bytes: Agg is deterministic)."""
    import io
    import pickle
    import types

    import matplotlib

    matplotlib.use("Agg")
    from diagrams.plots.figures import save_overview

    r = _stub_result()
    r.tip_desired = r.tip + 0.01
    data = plot_worker.overview_data(r)
    job = pickle.dumps({"data": data, "out_dir": str(tmp_path), "title": "job title"})
    monkeypatch.setattr(sys, "stdin", types.SimpleNamespace(buffer=io.BytesIO(job)))
    assert plot_worker.main() == 0
    assert capsys.readouterr().out == "ok\n"
    (tmp_path / "here").mkdir()
    here = save_overview(plot_worker.result_view(data), tmp_path / "here", title="job title")
    assert (tmp_path / "overview.png").read_bytes() == here.read_bytes()


def test_a_failing_worker_is_reported_by_its_last_stderr_line(tmp_path):
    """A traceback's last line says what went wrong: that one, not the first."""
    code = "import sys; sys.stdin.buffer.read(); sys.stderr.write('Traceback (most recent call last):\\n  File x\\nValueError: the cause\\n'); sys.exit(1)"
    path, why = plot_worker.OverviewWorker([sys.executable, "-c", code]).finish(_stub_result(), tmp_path)
    assert path is None and why == "ValueError: the cause"
