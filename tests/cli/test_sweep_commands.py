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
