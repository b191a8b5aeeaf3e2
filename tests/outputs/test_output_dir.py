"""Output guarantees: whole or nothing, one run per folder, interrupts, full-resolution summaries.

The process tests run the real console script (``python -m diagrams.cli``) and
signal it as a user would.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from diagrams.outputs.output_dir import OutputBusyError, OutputDir, OutputPathError, atomic_write_text, check_output_file

CLI = [sys.executable, "-u", "-m", "diagrams.cli"]


# --------------------------------------------------------------------------- #
# OutputDir on its own
# --------------------------------------------------------------------------- #
def _listing(folder: Path) -> dict:
    return {p.name: p.read_bytes() for p in folder.iterdir()}


def test_commit_replaces_the_folder_whole(tmp_path):
    target = tmp_path / "run"
    with OutputDir(target) as out:
        (out.path / "a.txt").write_text("first")
        (out.path / "b.txt").write_text("first")
        assert not target.exists()  # nothing visible before the commit
        out.commit()
    assert _listing(target) == {"a.txt": b"first", "b.txt": b"first"}
    with OutputDir(target) as out:
        (out.path / "a.txt").write_text("second")
        out.commit()
    assert _listing(target) == {"a.txt": b"second"}  # b.txt of the first run is gone with it
    assert sorted(p.name for p in tmp_path.iterdir()) == [".run.lock", "run"]


def test_a_failure_before_the_commit_leaves_the_previous_run(tmp_path):
    target = tmp_path / "run"
    target.mkdir()
    (target / "summary.json").write_text("old")
    with pytest.raises(RuntimeError, match="boom"):
        with OutputDir(target) as out:
            (out.path / "summary.json").write_text("new, half written")
            raise RuntimeError("boom")
    assert _listing(target) == {"summary.json": b"old"}
    assert sorted(p.name for p in tmp_path.iterdir()) == [".run.lock", "run"]


def test_a_second_holder_fails_at_once(tmp_path):
    with OutputDir(tmp_path / "run"):
        t0 = time.perf_counter()
        with pytest.raises(OutputBusyError, match="is in use by another run"):
            OutputDir(tmp_path / "run").open()
        assert time.perf_counter() - t0 < 1.0
    with OutputDir(tmp_path / "run") as out:  # released: usable again
        out.commit()


def test_the_committed_folder_has_the_usual_permissions(tmp_path):
    with OutputDir(tmp_path / "run") as out:
        out.commit()
    mask = os.umask(0)
    os.umask(mask)
    assert (tmp_path / "run").stat().st_mode & 0o777 == 0o777 & ~mask


@pytest.mark.parametrize("kind", ["file", "through_file"])
def test_bad_targets_are_refused_before_work(tmp_path, kind):
    f = tmp_path / "f"
    f.write_text("x")
    target = f if kind == "file" else f / "sub"
    with pytest.raises(OutputPathError):
        OutputDir(target).open()
    with pytest.raises(OutputPathError):
        check_output_file(f / "replay.html", "--html")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f"]


def test_atomic_write_text_leaves_no_temporary(tmp_path):
    atomic_write_text(tmp_path / "x.html", "one")
    atomic_write_text(tmp_path / "x.html", "two")
    assert [p.name for p in tmp_path.iterdir()] == ["x.html"] and (tmp_path / "x.html").read_text() == "two"


# --------------------------------------------------------------------------- #
# The real process
# --------------------------------------------------------------------------- #
def _start(args, cwd):
    return subprocess.Popen(CLI + args, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for_line(stream, needle, timeout_s=120.0):
    """Read ``stream`` until a line contains ``needle``; return the lines read."""
    lines = []
    box = {}

    def read():
        for line in stream:
            lines.append(line)
            if needle in line:
                box["found"] = True
                return

    t = threading.Thread(target=read, daemon=True)
    t.start()
    t.join(timeout_s)
    assert box.get("found"), f"{needle!r} not seen in {lines!r}"
    return lines


def _first_run(tmp_path) -> Path:
    """A complete short run into tmp_path/out; return the folder."""
    out = tmp_path / "out"
    proc = subprocess.run(CLI + ["simulate", "--set", "duration_s=1", "--quiet", "--output", str(out)], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return out


def _assert_one_complete_run(folder: Path, *needles):
    names = {p.name for p in folder.iterdir()}
    assert {"summary.json", "log.npz", "overview.png"} == names, names
    summary = json.loads((folder / "summary.json").read_text())
    log = np.load(folder / "log.npz")
    assert log["t"][-1] == pytest.approx(summary["sim_time_s"], abs=1e-9)
    png = (folder / "overview.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and png.rstrip(b"\x00")[-8:] == b"IEND\xaeB`\x82"
    line = " ".join(summary["command_line"])
    for needle in needles:
        assert needle in line, (needle, line)
    return summary


def _no_temporaries(parent: Path):
    left = [p.name for p in parent.iterdir() if ".tmp-" in p.name or ".old-" in p.name]
    assert not left, left


@pytest.mark.slow
def test_sigint_during_the_run_leaves_the_previous_results(tmp_path):
    out = _first_run(tmp_path)
    before = _listing(out)
    proc = _start(["simulate", "--set", "duration_s=80", "--output", str(out)], tmp_path)
    _wait_for_line(proc.stderr, "simulating ...  ")  # the first progress line after 0 %
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert err.strip().splitlines()[-1] == "redundant-arm simulate: interrupted; nothing was written"
    assert "Traceback" not in err
    assert _listing(out) == before
    _no_temporaries(tmp_path)


def _children(pid: int) -> list:
    """Process ids whose parent is ``pid`` (Linux /proc)."""
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.parent.name))
    return out


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc to see the plot worker start")
def test_sigint_during_the_imports_is_an_interrupt_not_an_import_error(tmp_path):
    """A Ctrl-C while pydrake's C extensions initialise comes out of the import as an
    ImportError ("initialization failed", "cannot import name ..."), which printed a
    traceback and exit status 1.  Sent at instants spread over the imports that
    follow main()'s start (seen as its plot worker appearing), every run must say it
    was interrupted in one line, with status 130, or have finished; nothing written
    either way."""
    outcomes = []
    for k, delay in enumerate((0.0, 0.1, 0.2, 0.3, 0.4, 0.5)):
        out = tmp_path / f"o{k}"
        proc = subprocess.Popen(CLI + ["simulate", "--quiet", "--output", str(out)], cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        t0 = time.monotonic()
        while not _children(proc.pid) and proc.poll() is None and time.monotonic() - t0 < 30:
            time.sleep(0.005)
        time.sleep(delay)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
        assert "Traceback" not in err and "Error" not in err, (delay, err)
        if proc.returncode == 0:
            outcomes.append("finished")
            continue
        assert proc.returncode == 130, (delay, proc.returncode, err)
        assert len(err.strip().splitlines()) == 1 and err.strip().endswith("interrupted; nothing was written"), err
        assert not out.exists()
        outcomes.append("interrupted")
    assert "interrupted" in outcomes


def test_an_import_error_without_an_interrupt_is_not_called_one(monkeypatch):
    """The ImportError rule above applies only after a SIGINT: a real one still raises."""
    import diagrams.cli.main as cli

    def broken(args, worker):
        raise ImportError("no module named 'something_missing'")

    monkeypatch.setattr(cli, "_simulate", broken)
    with pytest.raises(ImportError, match="something_missing"):
        cli.main(["simulate", "--no-plots"])


def test_an_import_error_after_a_sigint_is_the_interrupt(monkeypatch, capsys):
    """What pydrake's module initialisation does with a KeyboardInterrupt, re-enacted in-process."""
    import diagrams.cli.main as cli

    def interrupted_import(args, worker):
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(5)
        except KeyboardInterrupt:
            raise ImportError("initialization failed") from None
        raise AssertionError("no SIGINT arrived")

    monkeypatch.setattr(cli, "_simulate", interrupted_import)
    assert cli.main(["simulate", "--no-plots"]) == 130
    assert capsys.readouterr().err == "redundant-arm simulate: interrupted; nothing was written\n"
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored


@pytest.mark.slow
def test_sigint_during_the_write_leaves_one_complete_run(tmp_path):
    """The signal lands while the four figures are drawn: either the previous run
    or the new one is in the folder, complete, never a mixture."""
    out = _first_run(tmp_path)
    proc = _start(["simulate", "--set", "duration_s=1.5", "--plots", "all", "--output", str(out)], tmp_path)
    _wait_for_line(proc.stderr, "100.0%")
    time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert "Traceback" not in err
    new_run = {"summary.json", "log.npz", "overview.png", "tip.png", "torques.png", "joints.png"}
    last = err.strip().splitlines()[-1]
    if proc.returncode == 130 and last.endswith("nothing was written"):  # before the swap: the old run
        _assert_one_complete_run(out, "duration_s=1")
        assert "duration_s=1.5" not in json.loads((out / "summary.json").read_text())["command_line"]
    elif proc.returncode == 130:  # during or after the swap: the new run, whole, and said so
        assert last.endswith("are complete"), last
        assert {p.name for p in out.iterdir()} == new_run
    else:  # the run finished before the signal
        assert proc.returncode == 0, err
        assert {p.name for p in out.iterdir()} == new_run
    _no_temporaries(tmp_path)


@pytest.mark.slow
def test_two_runs_into_one_folder(tmp_path):
    out = tmp_path / "out"
    first = _start(["simulate", "--set", "duration_s=40", "--output", str(out)], tmp_path)
    _wait_for_line(first.stdout, "resolved:")  # printed after the folder is locked
    second = subprocess.run(CLI + ["simulate", "--set", "duration_s=1", "--output", str(out)], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert second.returncode == 2
    assert second.stderr.count("\n") == 1 and "is in use by another run" in second.stderr, second.stderr
    first.communicate(timeout=300)
    assert first.returncode == 0
    summary = _assert_one_complete_run(out, "duration_s=40")
    assert summary["sim_time_s"] == 80.0
    _no_temporaries(tmp_path)


# --------------------------------------------------------------------------- #
# Summaries and durations
# --------------------------------------------------------------------------- #
@pytest.mark.parametrize("log_period_s", [0.05, 0.37, 7.0, 100.0])
def test_a_coarse_log_changes_no_summary_number(log_period_s):
    """The summary is taken at every integrator step, not from the samples."""
    from diagrams.simulation.validation import load_scenario
    from diagrams.simulation.run import simulate

    _, fine = load_scenario("fig4")
    _, coarse = load_scenario("fig4", [f"log_period_s={log_period_s}"])
    a, b = simulate(fine).summary(), simulate(coarse).summary()
    for key in ("max_abs_torque_Nm", "max_tip_error_m", "max_joint_rate_rad_s", "final_tip_error_m", "final_joint_angles_rad"):
        np.testing.assert_allclose(b[key], a[key], rtol=1e-9, atol=1e-15, err_msg=key)
    assert a["saturated"] is b["saturated"] is False


@pytest.mark.parametrize(
    "overrides, rtol",
    [([], 1e-12), (["duration_s=2", "gain_update.period_s=0.5"], 1e-3), (["duration_s=4", "sim_time_s=6", "gain_update.mode=pitch_angle"], 1e-12)],
)
def test_the_peak_includes_both_sides_of_every_gain_update(overrides, rtol):
    """At an update the torque jumps; the peak is the larger one-sided value.

    Independent check: the torque just after each update is recomputed from the
    logged state and the new gains (eq. 9); the peak must be at least every
    logged sample and every such value, and exceed their maximum only by what
    integrator steps between samples can add (the Fig. 4 run steps on the log
    clock, so there it is equal)."""
    from diagrams.control.modal import gains_from_vector
    from diagrams.simulation.validation import load_scenario
    from diagrams.simulation.run import simulate

    _, s = load_scenario("fig4", overrides)
    r = simulate(s, log_gains=True)
    after = []
    for t in r.gain_update_times[1:]:
        i = int(np.argmin(np.abs(r.t - t)))
        assert abs(r.t[i] - t) < 1e-9
        if i + 1 == len(r.t):  # an update at the final instant acts on no later sample
            continue
        e = np.concatenate([r.q[i] - r.q_desired[i], r.v[i] - r.v_desired[i]])
        Kp, Kr = gains_from_vector(r.gains[i + 1])  # logged after the update
        after.append(np.abs(Kp @ e[:4] + Kr @ e[4:]))
    independent = np.maximum(np.abs(r.tau).max(axis=0), np.max(after, axis=0))
    assert np.all(r.peak_torque_Nm >= independent * (1 - 1e-12))
    assert np.all(r.peak_torque_Nm <= independent * (1 + rtol))
    if overrides:  # here the value just after an update is a joint's peak, above every sample
        assert np.any(np.max(after, axis=0) > np.abs(r.tau).max(axis=0) * (1 + 1e-3))


def test_an_overridden_duration_simulates_two_T(tmp_path, capsys):
    from diagrams.cli.main import main

    assert main(["simulate", "--set", "duration_s=3", "--quiet", "--no-plots", "--output", str(tmp_path / "o")]) == 0
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["sim_time_s"] == 6.0
    assert summary["scenario"]["duration_s"] == 3.0 and summary["overrides"] == ["duration_s=3"]
    assert summary["final_tip_error_m"] < 1e-3  # the path was completed, then held for T
    out = capsys.readouterr().out
    assert "resolved: T = 3 s, simulated 6 s" in out and "overrides: duration_s=3" in out


def test_summary_records_provenance(tmp_path):
    from importlib import metadata

    from diagrams.cli.main import main

    scenario_file = tmp_path / "mine.yaml"
    scenario_file.write_text("duration_s: 1.0\nomega_rad_s: 3.0\n")
    assert main(["simulate", "--scenario", str(scenario_file), "--set", "zeta=0.9", "--quiet", "--no-plots", "--output", str(tmp_path / "o")]) == 0
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["scenario_source"] == {"kind": "file", "location": str(scenario_file.resolve())}
    assert s["scenario"]["omega_rad_s"] == 3.0 and s["scenario"]["zeta"] == 0.9 and s["overrides"] == ["zeta=0.9"]
    assert s["versions"]["drake"] == metadata.version("drake") and s["versions"]["numpy"] == np.__version__
    assert s["versions"]["control"] == metadata.version("control")
    from diagrams.simulation.validation import scenario_from_yaml
    from pydrake.common.yaml import yaml_dump

    # the recorded scenario reproduces the run
    again = scenario_from_yaml(yaml_dump(s["scenario"]))
    assert again.omega_rad_s == 3.0 and again.zeta == 0.9 and again.duration_s == 1.0
