"""Tests of :mod:`diagrams.cli.sweep_commands`.

Sweep subcommands of ``redundant-arm``: ``sweep`` and ``sweep-plot``.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from diagrams.studies.sweeps import expand, load_results, run_sweep, spec_from_yaml


SHORT = "set: [sim_time_s=1.0, duration_s=1.0]\n"


def _spec(text: str, tmp_path: Path | None = None, name="spec.yaml"):
    if tmp_path is None:
        return spec_from_yaml(text)
    path = tmp_path / name
    path.write_text(text)
    return path


def _cli(spec, out, *extra):
    return subprocess.Popen(
        [sys.executable, "-m", "diagrams.cli", "sweep", str(spec), "--output", str(out), "--workers", "1", "--quiet", *extra],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group: the signal reaches its workers too, as Ctrl-C would
        # the default actions: started from a background job, the child would inherit an ignored SIGINT
        preexec_fn=lambda: [signal.signal(s, signal.SIG_DFL) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)],
    )


def _wait_for_parts(out, n, proc, timeout_s=90):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout_s:
        parts = list((out / "parts").glob("*.json")) if (out / "parts").is_dir() else []
        if len(parts) >= n:
            return len(parts)
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    raise AssertionError(f"fewer than {n} runs finished in {timeout_s} s")


def _stop(proc, sig):
    try:
        os.killpg(proc.pid, sig)
    except ProcessLookupError:
        pass
    try:
        return proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()


@pytest.fixture(scope="module")
def client():
    from distributed import Client

    from diagrams.studies.sweeps import local_cluster

    cluster = local_cluster(2)  # the sweep's own embedded cluster
    c = Client(cluster)
    yield c
    c.close()
    cluster.close()


# --------------------------------------------------------------------------- #
# Signals: SIGTERM and SIGHUP stop a sweep as Ctrl-C does, even from a gc callback
# --------------------------------------------------------------------------- #
def test_a_stop_signal_that_lands_in_a_gc_callback_is_delivered_again():
    """SIGTERM was swallowed: Dask's scheduler keeps a gc callback in this process, and an
    exception raised inside one is only printed ("Exception ignored in ...").  The signal sent
    inside the callback must not raise there, and must raise once ordinary code runs."""
    import gc

    from diagrams.cli import sweep_commands as sc

    fired, raised_inside = [], []

    def measure():  # as GCDiagnosis calls psutil and logging: the signal lands a frame below the callback
        os.kill(os.getpid(), signal.SIGTERM)
        try:
            for _ in range(1000):  # Python code after the signal: its handler runs in here
                pass
        except BaseException:
            raised_inside.append(True)
            raise

    def callback(phase, info):
        if phase == "stop" and not fired:
            fired.append(True)
            measure()

    stop = sc._StopOnSignal()
    gc.callbacks.append(callback)
    try:
        gc.collect()  # the signal lands in the callback and is held
        gc.callbacks.remove(callback)
        gc.disable()  # the wait below is ordinary code only: no other collection (and its callbacks) in it
        t0 = time.monotonic()
        with pytest.raises(sc._Terminated) as exc:
            while time.monotonic() - t0 < 10:
                pass
    finally:
        gc.enable()
        if callback in gc.callbacks:
            gc.callbacks.remove(callback)
        stop._pending = None  # a failure above must not send SIGTERM to this test process on restore
        stop.restore()
    assert fired and not raised_inside and exc.value.signum == signal.SIGTERM
    assert time.monotonic() - t0 < 10 * sc.REDELIVER_S + 1.0  # delivered again REDELIVER_S later, not at the 10 s bound


def test_restore_cancels_a_pending_redelivery_and_hands_the_signal_to_the_restored_handler():
    """No redelivery outlives the handler: a stop signal still pending at restore goes to the
    previous handler then, and no timer fires afterwards (it would meet SIG_DFL and kill)."""
    from diagrams.cli import sweep_commands as sc

    got = []
    previous = signal.signal(signal.SIGHUP, lambda signum, frame: got.append(signum))
    try:
        stop = sc._StopOnSignal()
        stop._pending = signal.SIGHUP
        stop._timers.append(sc._redeliver(signal.SIGHUP))
        stop.restore()
        time.sleep(5 * sc.REDELIVER_S)
        assert got == [signal.SIGHUP]  # once: at restore, not again from the cancelled timer
    finally:
        signal.signal(signal.SIGHUP, previous)


def test_stop_signals_are_restored_and_an_ignored_one_stays_ignored():
    from diagrams.cli import sweep_commands as sc

    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    old_hup = signal.signal(signal.SIGHUP, signal.SIG_IGN)  # as under nohup
    try:
        stop = sc._StopOnSignal()
        assert signal.getsignal(signal.SIGHUP) is signal.SIG_IGN
        assert signal.getsignal(signal.SIGTERM) == stop._handle
        with pytest.raises(sc._Terminated) as exc:
            stop._handle(signal.SIGTERM, None)
        assert exc.value.signum == signal.SIGTERM and isinstance(exc.value, KeyboardInterrupt)
        stop.restore()
        assert signal.getsignal(signal.SIGTERM) == before[signal.SIGTERM]
        assert signal.getsignal(signal.SIGINT) == before[signal.SIGINT]
    finally:
        signal.signal(signal.SIGHUP, old_hup)
    assert signal.getsignal(signal.SIGHUP) == before[signal.SIGHUP]


def test_a_stopped_sweep_names_no_table_in_a_folder_that_does_not_exist(tmp_path):
    from diagrams.cli.sweep_commands import _kept
    from diagrams.studies.sweeps import PARTS_DIR, _row, _write_part

    assert _kept(tmp_path / "never") == "nothing was written"
    (tmp_path / "empty").mkdir()
    assert "no run had finished" in _kept(tmp_path / "empty") and "holds" not in _kept(tmp_path / "empty")
    out = tmp_path / "some"
    (out / PARTS_DIR).mkdir(parents=True)
    _write_part(_row(0, "a", "ok", None, 0.1, {}, {}, [], ""), out)
    assert "holds the 1 finished run(s); continue with --resume" in _kept(out)


# --------------------------------------------------------------------------- #
# Bounds, exit statuses and one-line errors
# --------------------------------------------------------------------------- #
def test_a_sweep_above_the_bounds_is_one_line_exit_2_and_allow_long_lifts_the_time_bound(tmp_path, capsys):
    from diagrams.cli.main import main
    from diagrams.config.ranges import MAX_SWEEP_RUNS

    huge = _spec("random: {n: 1000000000, fields: {payload_mass_kg: [0, 10]}}\n", tmp_path, "huge.yaml")
    long = _spec(f"random: {{n: {MAX_SWEEP_RUNS + 1}, fields: {{payload_mass_kg: [0, 10]}}}}\n", tmp_path, "long.yaml")
    for spec, extra, words in [
        (huge, [], ["1,000,000,000 runs", "bound of 100,000", "memory"]),
        (huge, ["--allow-long"], ["1,000,000,000 runs", "even with --allow-long"]),
        (long, [], [f"{MAX_SWEEP_RUNS + 1:,} runs", f"bound of {MAX_SWEEP_RUNS:,}", "--allow-long"]),
    ]:
        capsys.readouterr()
        t0 = time.monotonic()
        assert main(["sweep", str(spec), "--output", str(tmp_path / "o"), *extra]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and all(w in err[0] for w in words) and time.monotonic() - t0 < 30, err
        assert not (tmp_path / "o").exists() and "results.parquet" not in err[0]
    # --allow-long lifts the time bound: the sweep goes on to the next step (here: no scheduler)
    assert main(["sweep", str(long), "--output", str(tmp_path / "o"), "--allow-long", "--scheduler", "not-an-address"]) == 2
    assert "cannot reach the Dask scheduler" in capsys.readouterr().err and not (tmp_path / "o").exists()


def test_a_spec_that_is_not_text_is_named_exit_2(tmp_path, capsys):
    from diagrams.cli.main import main

    bad = tmp_path / "bad.yaml"
    bad.write_bytes(b"\xff\xfe\x00grid: {}\n")
    assert main(["sweep", str(bad), "--output", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "bad.yaml" in err[0] and "UTF-8" in err[0]
    dup = _spec("grid: {omega_rad_s: [1.0]}\ngrid: {duration_s: [1.0]}\n", tmp_path, "dup.yaml")
    assert main(["sweep", str(dup), "--output", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "duplicate key 'grid' at line 2 (first at line 1)" in err[0]
    assert not (tmp_path / "o").exists()


def test_every_sample_invalid_exits_1_and_resume_of_another_spec_exits_2(client, tmp_path, capsys):
    from diagrams.cli.main import main
    from diagrams.cli.sweep_commands import EXIT_NOTHING_RAN
    from diagrams.studies.sweeps import SPEC_COPY

    assert EXIT_NOTHING_RAN == 1
    bad = _spec(SHORT + "grid: {omega_rad_s: [-1.0, 0.0]}\n", tmp_path, "bad.yaml")
    out = tmp_path / "out"
    capsys.readouterr()
    assert main(["sweep", str(bad), "--output", str(out), "--scheduler", client.scheduler.address, "--quiet"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nothing valid ran: 2 invalid sample(s), 0 failed run(s), 0 ok" in err[0] and "'omega_rad_s'" in err[0]
    assert [r["status"] for r in load_results(out).to_pylist()] == ["invalid", "invalid"]
    recorded = (out / SPEC_COPY).read_text()
    other = _spec(SHORT + "grid: {omega_rad_s: [2.0]}\n", tmp_path, "other.yaml")
    assert main(["sweep", str(other), "--output", str(out), "--resume", "--scheduler", client.scheduler.address, "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "another spec" in err[0] and "grid.omega_rad_s" in err[0]
    assert (out / SPEC_COPY).read_text() == recorded
    # the same spec with another --set differs too: its runs would differ
    assert main(["sweep", str(bad), "--output", str(out), "--resume", "--set", "zeta=0.9", "--scheduler", client.scheduler.address, "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "another spec: set differ" in err[0] and "zeta=0.9" in err[0]


def test_sweep_plot_refusals_are_one_line_exit_2_and_write_nothing(tmp_path, capsys):
    from diagrams.cli.main import main
    from diagrams.studies.sweeps import PARTS_DIR, _row, _write_part

    out = tmp_path / "s"
    (out / PARTS_DIR).mkdir(parents=True)
    for k, (d, w) in enumerate((d, w) for d in (1.0, 2.0) for w in (1.0, 2.0)):
        outputs = {"max_tip_error_m": d + w, **{f"max_abs_torque_Nm[{i}]": d * i for i in range(4)}, "peak_abs_torque_Nm": 3 * d}
        _write_part(_row(k, f"r{k}", "ok", None, 0.1, {"duration_s": d, "omega_rad_s": w}, outputs, [], ""), out)
    for extra, words in [
        (["--value", "nosuch"], ["'nosuch'"]),
        (["--value", "max_abs_torque_Nm"], ["nearest", "max_abs_torque_Nm[0]"]),
        (["--scatter", "nosuch"], ["scatter x 'nosuch'"]),
        (["--heatmap", "duration_s", "duration_s"], ["both 'duration_s'"]),
        (["--value", "worker"], ["'worker'", "not numbers"]),
    ]:
        capsys.readouterr()
        assert main(["sweep-plot", str(out), *extra]) == 2, extra
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and all(w in err[0] for w in words), err
        assert len(err[0]) < 400  # the nearest names, not ~110 columns
        assert not (out / "plots").exists()
    assert main(["sweep-plot", str(out), "--value", "peak_abs_torque_Nm"]) == 0
    assert sorted(p.name for p in (out / "plots").iterdir()) == ["heatmap.png", "scatter.png"]


@pytest.mark.slow
def test_sigterm_stops_a_sweep_with_143_and_the_parts_resume(client, tmp_path):
    from diagrams.studies.sweeps import load_spec

    spec = _spec(SHORT + "grid: {omega_rad_s: [1.6, 1.8, 2.0, 2.2, 2.4, 2.6, 2.8, 3.0]}\n", tmp_path)
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [sys.executable, "-m", "diagrams.cli", "sweep", str(spec), "--output", str(out), "--workers", "1", "--quiet"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=lambda: signal.signal(signal.SIGTERM, signal.SIG_DFL),
    )
    _wait_for_parts(out, 1, proc)
    os.kill(proc.pid, signal.SIGTERM)  # the sweep's own process only, as timeout(1) and kill(1) do
    try:
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    assert proc.returncode == 143, err
    assert err.strip().splitlines()[-1].startswith("redundant-arm sweep: terminated;") and "--resume" in err
    done = {r["run_id"] for r in load_results(out).to_pylist()}
    assert len(done) >= 1
    report = run_sweep(load_spec(spec), out, client=client, resume=True)
    assert report.skipped == len(done) and report.skipped + report.ran == 8 and report.counts == {"ok": 8}


@pytest.mark.slow
def test_interrupt_kill_and_resume_lose_no_row_and_duplicate_none(client, tmp_path):
    import pyarrow.parquet as pq

    from diagrams.studies.sweeps import load_spec

    spec = _spec(SHORT + "grid: {omega_rad_s: [1.6, 1.8, 2.0, 2.2, 2.4, 2.6, 2.8, 3.0, 3.2, 3.4]}\n", tmp_path)
    out = tmp_path / "out"
    expected = {s.run_id for s in expand(spec_from_yaml(spec.read_text()))}
    assert len(expected) == 10

    # Ctrl-C: exit 130, one line, a readable table of every finished run.
    proc = _cli(spec, out)
    _wait_for_parts(out, 2, proc)
    _, err = _stop(proc, signal.SIGINT)
    assert proc.returncode == 130, err
    assert err.strip().splitlines()[-1].startswith("redundant-arm sweep: interrupted;") and "--resume" in err
    first = {r["run_id"]: r for r in pq.read_table(out / "results.parquet").to_pylist()}
    assert len(first) >= 2 and set(first) <= expected
    assert all(r["status"] == "ok" for r in first.values())

    # A kill (SIGKILL of the whole process group) in the middle of the resumed sweep.
    proc = _cli(spec, out, "--resume")
    _wait_for_parts(out, len(first) + 2, proc)
    _stop(proc, signal.SIGKILL)
    assert proc.returncode == -signal.SIGKILL
    pq.read_table(out / "results.parquet")  # still readable
    second = {r["run_id"]: r for r in load_results(out).to_pylist()}
    assert set(first) <= set(second) <= expected and len(second) >= len(first) + 2

    # Resume to the end (in this process, to save a start-up): every run exactly once,
    # and the earlier rows were not run again.
    report = run_sweep(load_spec(spec), out, client=client, resume=True)
    assert (report.skipped, report.ran) == (len(second), 10 - len(second))
    final = pq.read_table(out / "results.parquet").to_pylist()
    ids = [r["run_id"] for r in final]
    assert sorted(ids) == sorted(expected) and len(ids) == len(set(ids))
    assert all(r["status"] == "ok" for r in final)
    by_id = {r["run_id"]: r for r in final}
    for rid, row in second.items():
        assert by_id[rid]["worker"] == row["worker"] and by_id[rid]["run_wall_time_s"] == row["run_wall_time_s"]


@pytest.fixture
def scheduler(tmp_path):
    import json

    bindir = Path(sys.executable).parent
    dask = str(bindir / "dask")
    sched_file = tmp_path / "scheduler.json"
    env = dict(os.environ, DASK_DISTRIBUTED__WORKER__DAEMON="False")
    procs = []
    try:
        procs.append(
            subprocess.Popen(
                [dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard", "--scheduler-file", str(sched_file)],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                env=env,
            )
        )
        t0 = time.monotonic()
        while not sched_file.is_file() or not sched_file.read_text().strip():
            assert procs[0].poll() is None, "dask scheduler exited"
            assert time.monotonic() - t0 < 60, "dask scheduler did not start in 60 s"
            time.sleep(0.1)
        address = json.loads(sched_file.read_text())["address"]
        procs.append(
            subprocess.Popen(
                [dask, "worker", address, "--host", "127.0.0.1", "--nthreads", "1", "--nworkers", "1", "--no-dashboard"],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                env=env,
            )
        )
        from distributed import Client

        with Client(address, timeout="30s") as c:
            c.wait_for_workers(1, timeout=60)
            worker_pids = set(c.run(os.getpid).values())
        yield address, worker_pids
    finally:
        for p in reversed(procs):  # the worker first, while its scheduler still answers
            p.terminate()
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=10)


def test_sweep_against_a_localhost_scheduler(scheduler, tmp_path):
    from diagrams.cli.main import main

    address, worker_pids = scheduler
    assert address.startswith("tcp://127.0.0.1:")
    spec = _spec(SHORT + "grid: {simulator.accuracy: [1.0e-6, 1.0e-7, 1.0e-300]}\n", tmp_path)
    assert main(["sweep", str(spec), "--output", str(tmp_path / "out"), "--scheduler", address, "--quiet"]) == 0
    rows = load_results(tmp_path / "out").to_pylist()
    assert [r["status"] for r in rows] == ["ok", "ok", "failed"]
    pids = {int(r["worker"].rsplit(":", 1)[1]) for r in rows}
    assert pids <= worker_pids and os.getpid() not in pids  # ran on the external worker
    assert main(["sweep", str(spec), "--output", str(tmp_path / "o2"), "--scheduler", address, "--workers", "2"]) == 2


def test_cli_errors_exit_2(tmp_path, capsys):
    from diagrams.cli.main import main

    assert main(["sweep", str(tmp_path / "missing.yaml"), "--output", str(tmp_path / "o")]) == 2
    spec = _spec("grid: {omgea: [1]}\n", tmp_path)
    assert main(["sweep", str(spec), "--output", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "'grid.omgea'" in err[1]
    assert main(["sweep-plot", str(tmp_path / "nothing")]) == 2
    assert main(["sweep", str(spec), "--output", str(tmp_path / "o"), "--workers", "0"]) == 2


def test_a_bad_output_or_too_many_local_workers_is_one_line_and_exit_2(tmp_path, capsys):
    """Found by trying: ``--workers 1000`` and an ``--output`` that is a file ended in tracebacks."""
    import os

    from diagrams.studies.sweeps import max_local_workers
    from diagrams.cli.main import main

    assert max_local_workers() == 2 * (os.cpu_count() or 1)
    spec = _spec("scenario: fig4\n" + SHORT + "grid: {omega_rad_s: [2.0]}\n", tmp_path)
    a_file = tmp_path / "a_file"
    a_file.write_text("not a directory")
    too_many = str(max_local_workers() + 1)
    for output, extra, words in [
        (a_file, [], ["--output", "is a file"]),
        (a_file / "sub", [], ["cannot create the output directory", "Not a directory"]),
        (tmp_path / "o", ["--workers", too_many], [f"--workers {too_many}", f"1 to {max_local_workers()}", "--scheduler"]),
    ]:
        capsys.readouterr()
        assert main(["sweep", str(spec), "--output", str(output), *extra]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and all(w in err[0] for w in words), err
    assert a_file.read_text() == "not a directory" and not (tmp_path / "o").exists()  # nothing written
    # a sweep that stops before writing anything leaves no empty directory behind
    assert main(["sweep", str(spec), "--output", str(tmp_path / "o2"), "--scheduler", "not-an-address"]) == 2
    assert "cannot reach the Dask scheduler" in capsys.readouterr().err and not (tmp_path / "o2").exists()
    (tmp_path / "mine").mkdir()
    assert main(["sweep", str(spec), "--output", str(tmp_path / "mine"), "--scheduler", "not-an-address"]) == 2
    assert (tmp_path / "mine").is_dir()  # a directory the user made is left, with the lock file
