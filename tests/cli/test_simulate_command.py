"""Tests of :mod:`diagrams.cli.simulate_command`: ``redundant-arm simulate``, its files, its table, its signals."""

import base64
import contextlib
import io
import json
import math
import re
import signal
import subprocess
import sys
import threading
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

from diagrams.arm.kinematics import forward_kinematics, inverse_kinematics
from diagrams.arm.seven_dof.drake_model import tool_frame
from diagrams.cli.main import main
from diagrams.planning.pose_reference import full_resolved_rate_path
from diagrams.planning.joint_paths import SingularPathWarning
from diagrams.plots import plot_worker
from diagrams.simulation.validation import load_scenario, scenario_from_yaml

from helpers import CHROMIUM, GUI_BAR_ROWS, WINDOW, arm_masks, needs_chromium
import diagrams.cli.simulate_command as simulate_command


# --------------------------------------------------------------------------- #
# The command line: the main job's files, and one-line errors for bad input.
# --------------------------------------------------------------------------- #
SUMMARY_KEYS = {
    "max_abs_torque_Nm",
    "peak_abs_torque_Nm",
    "max_tip_error_m",
    "final_tip_error_m",
    "final_joint_angles_rad",
    "max_joint_rate_rad_s",
    "saturated",
    "max_torque_rate_Nm_s",
    "min_clearance_m",
    "steady_contact_force_N",
    "max_contact_force_N",
    "contact_force_settled",
    "max_joint_limit_violation_rad",
    "orbit_angle_range_rad",
    "max_reference_tip_deviation_m",
    "integrator_steps",
    "gain_updates",
    "sim_time_s",
    "wall_time_s",
}
PROVENANCE_KEYS = {"scenario", "scenario_source", "overrides", "versions", "command_line", "finished_utc"}


def test_simulate_writes_summary_log_and_plots(tmp_path, capsys):
    rc = main(["simulate", "--set", "sim_time_s=2", "--allow-truncated", "--plots", "all", "--output", str(tmp_path), "--quiet"])
    assert rc == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert set(summary) == SUMMARY_KEYS | PROVENANCE_KEYS | {"warnings"}
    assert summary["warnings"] == []  # a clean run: nothing to warn about
    assert len(summary["max_abs_torque_Nm"]) == 4 and len(summary["final_joint_angles_rad"]) == 4
    assert summary["gain_updates"] == 9  # t = 0, 0.25, ..., 2.0
    assert summary["sim_time_s"] == 2.0
    log = np.load(tmp_path / "log.npz")
    assert set(log.files) == {"t", "q", "v", "tau", "tau_applied", "tip", "tip_desired", "q_desired", "v_desired", "gain_update_times"}
    assert log["q"].shape == (len(log["t"]), 4) and log["tip"].shape == (len(log["t"]), 3)
    # the summary is at full resolution: every logged sample is within it
    assert np.all(np.abs(log["tau"]).max(axis=0) <= np.array(summary["max_abs_torque_Nm"]) + 1e-12)
    for png in ("overview.png", "tip.png", "torques.png", "joints.png"):
        data = (tmp_path / png).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    out = capsys.readouterr().out
    assert "peak |torque| (Nm)" in out and "gain updates" in out


def test_simulate_prints_progress(tmp_path, capsys):
    assert main(["simulate", "--set", "duration_s=1", "--no-plots", "--output", str(tmp_path)]) == 0
    err = capsys.readouterr().err
    assert "simulating ...   0.0%" in err and "simulating ... 100.0%  (t =    2.000 s)" in err


POSES = """
arm: full
start: [0.7, 0.9, 0.5]
goal: [-0.6, 1.1, -0.5]
start_rpy: [1.5, 0.0, 3.14]
goal_rpy: [3.0, -0.8, 1.57]
duration_s: 10.0
"""


BRANCH = "orbit_angle_rad: 0.3, elbow: -1, shoulder: 1, wrist: 1"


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


# --------------------------------------------------------------------------- #
# The CLI: a run of each scheme, and bad values
# --------------------------------------------------------------------------- #
@pytest.mark.parametrize("scheme", ["damped_least_squares", "null_space"])
def test_simulate_cli_runs_each_scheme_on_the_full_arm(scheme, tmp_path):
    out = tmp_path / "out"
    rc = main(["simulate", "--quiet", "--no-plots", "--scenario", "full_move_and_turn", "--set", f"redundancy.scheme={scheme}",
               "--output", str(out)])
    assert rc == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["arm"] == "full" and summary["scenario"]["redundancy"]["scheme"] == scheme
    assert len(summary["final_joint_angles_rad"]) == 7
    # the run ends at the goal pose (the reference does, and the loop settles in the extra 10 s)
    assert summary["final_tip_error_m"] < 1e-6 and summary["final_orientation_error_rad"] < 1e-6
    assert summary["max_reference_tip_deviation_m"] < 1e-9 and summary["max_reference_orientation_deviation_rad"] < 1e-9
    s = _scenario(POSES + f"redundancy: {{scheme: {scheme}, {BRANCH}}}\n")
    assert summary["final_joint_angles_rad"] == pytest.approx(full_resolved_rate_path(s).q[-1].tolist(), abs=1e-6)


def test_the_cli_prints_the_singularity_warning_once_on_the_full_arm(tmp_path, capsys):
    path = tmp_path / "graze.yaml"
    path.write_text(GRAZE + "redundancy: {scheme: damped_least_squares}\n")
    rc = main(["simulate", "--quiet", "--no-plots", "--scenario", str(path), "--output", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 0
    assert err.count("warning:") == 1 and "near the wrist singularity" in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert 1e-3 < summary["max_reference_tip_deviation_m"] < 0.02


N = 7


from helpers import plant_at  # noqa: E402  (the 7-DOF plant with a 25 kg rigid payload, shared)




def test_simulate_cli_writes_the_full_arm_summary_and_plots(tmp_path, capsys):
    """`redundant-arm simulate --scenario full_move_and_turn`: summary.json has the orientation errors,
    log.npz has 7 joints, and the printed table names θ1..θ7."""
    import json

    out = tmp_path / "out"
    assert main(["simulate", "--quiet", "--scenario", "full_move_and_turn", "--output", str(out), "--plots", "overview"]) == 0
    printed = capsys.readouterr().out
    assert "θ1..θ7" in printed and "max orientation error (mrad)" in printed
    summary = json.loads((out / "summary.json").read_text())
    assert summary["arm"] == "full" and len(summary["max_abs_torque_Nm"]) == N
    assert 0 < summary["max_orientation_error_rad"] < 0.04 and summary["final_orientation_error_rad"] < 1e-6
    log = np.load(out / "log.npz")
    assert log["q"].shape[1] == N and log["tip"].shape[1] == 3
    # the logged tool positions are Drake's FK of the logged joints
    plant, ctx = plant_at(log["q"][-1])
    X = plant.CalcRelativeTransform(ctx, plant.world_frame(), tool_frame(plant))
    np.testing.assert_allclose(log["tip"][-1], X.translation(), atol=1e-12)
    assert (out / "overview.png").stat().st_size > 10_000


# --------------------------------------------------------------------------- #
# One ``simulate`` run read back from the files a user reads: log.npz, summary.json, the table.
#
# The fig4 run is made once through ``diagrams.cli.main``.  Expected values are
# independent of the code that wrote the files:
#
# * the logged velocities v are the time derivative of the logged angles q
#   (second-order central differences of the 10 ms samples; truncation
#   h² |q⃛|/6 ≈ 1e-7 rad/s, integrator error ~1e-6: tolerance 1e-4 rad/s,
#   away from the gain updates, where q̈ jumps), and
#   the arm is at rest at the end (|v| < 1e-5 rad/s after 2T with ω T = 24);
# * the desired tip is eq. (14) written out; the desired rates are the
#   derivative of the desired angles;
# * summary.json agrees with the log: the peaks are at least the logged ones
#   and (10 ms samples of a smooth signal) within 1 % of them, the final values
#   are those of the last sample, and the gain updates are ⌊t_end/0.25⌋ + 1;
# * every number printed in the table is summary.json's, to the printed digits.
# --------------------------------------------------------------------------- #
@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """fig4 through the CLI: (summary.json, log.npz, stdout)."""
    out = tmp_path_factory.mktemp("fig4")
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["simulate", "--output", str(out), "--quiet"])
    assert rc == 0
    summary = json.loads((out / "summary.json").read_text())
    log = dict(np.load(out / "log.npz"))
    return summary, log, buf.getvalue()


def test_logged_velocity_is_the_derivative_of_the_logged_angles(run):
    _, log, _ = run
    t, q, v = log["t"], log["q"], log["v"]
    assert np.abs(v).max() > 0.05  # the arm does move (rad/s)
    dq = np.gradient(q, t, axis=0, edge_order=2)
    # the acceleration jumps where the held gains change (every 0.25 s): skip the samples next to an update
    updates = log["gain_update_times"]
    keep = np.min(np.abs(t[:, None] - updates[None, :]), axis=1) > 0.015
    keep[[0, -1]] = False
    assert keep.sum() > 0.8 * len(t)
    np.testing.assert_allclose(v[keep], dq[keep], atol=1e-4)


def test_the_arm_is_at_rest_at_the_end(run):
    _, log, _ = run
    assert np.abs(log["v"][-1]).max() < 1e-5
    assert np.abs(log["v_desired"][-1]).max() == 0.0  # the path holds the goal after T


def test_desired_rates_are_the_derivative_of_the_desired_angles(run):
    _, log, _ = run
    t = log["t"]
    dqd = np.gradient(log["q_desired"], t, axis=0, edge_order=2)
    # the reference is smooth except at t = T (the quintic's jerk jumps); skip two samples there
    keep = np.abs(t - 10.0) > 0.025
    keep[[0, -1]] = False
    np.testing.assert_allclose(log["v_desired"][keep], dqd[keep], atol=1e-4)


def test_desired_tip_is_eq14(run):
    _, log, _ = run
    _, s = load_scenario("fig4")
    t = log["t"]
    tau = np.clip(t / s.duration_s, 0, 1)[:, None]
    shape = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    expected = np.array(s.start) + shape * (np.array(s.goal) - np.array(s.start))
    np.testing.assert_allclose(log["tip_desired"], expected, atol=1e-12)
    np.testing.assert_allclose(log["tip"], forward_kinematics(log["q"]), atol=1e-12)


def test_summary_agrees_with_the_log(run):
    summary, log, _ = run
    _, s = load_scenario("fig4")
    logged_peak = np.abs(log["tau"]).max(axis=0)
    peak = np.array(summary["max_abs_torque_Nm"])
    assert np.all(peak >= logged_peak - 1e-12) and np.all(peak <= logged_peak * 1.01 + 1e-12)
    err = np.linalg.norm(log["tip"] - log["tip_desired"], axis=1).max()
    assert err - 1e-12 <= summary["max_tip_error_m"] <= 1.01 * err + 1e-12
    np.testing.assert_allclose(summary["final_joint_angles_rad"], log["q"][-1], atol=1e-9)
    final_err = np.linalg.norm(forward_kinematics(np.array(summary["final_joint_angles_rad"])) - np.array(s.goal))
    assert summary["final_tip_error_m"] == pytest.approx(final_err, rel=1e-6, abs=1e-12)
    assert summary["final_tip_error_m"] < 1e-4
    # the arm ends where the IK of the goal puts it (θ3 = 0, the fig4 branch)
    q_goal = inverse_kinematics(s.goal, 0.0, -1, 1)
    d = (np.array(summary["final_joint_angles_rad"]) - q_goal + math.pi) % (2 * math.pi) - math.pi
    assert np.abs(d).max() < 1e-3
    assert summary["sim_time_s"] == pytest.approx(s.sim_time, abs=1e-9)
    assert summary["gain_updates"] == math.floor(s.sim_time / s.gain_update.period_s + 1e-9) + 1
    np.testing.assert_allclose(log["gain_update_times"], np.arange(summary["gain_updates"]) * 0.25, atol=1e-9)


def test_the_printed_table_is_summary_json(run):
    summary, _, out = run
    lines = out.splitlines()

    def row(label):
        (line,) = [line for line in lines if label in line]
        return [float(x) for x in re.findall(r"[-+]?\d+(?:\.\d+)?", line[line.index(label) + len(label):])]

    np.testing.assert_allclose(row("peak |torque| (Nm), θ1..θ4"), summary["max_abs_torque_Nm"], atol=0.0005 + 1e-12)
    np.testing.assert_allclose(row("final joint angles (deg), θ1..θ4"), np.degrees(summary["final_joint_angles_rad"]), atol=0.005 + 1e-12)
    assert row("max tip tracking error (mm)")[0] == pytest.approx(summary["max_tip_error_m"] * 1e3, abs=0.005 + 1e-12)
    assert row("final tip error (mm)")[0] == pytest.approx(summary["final_tip_error_m"] * 1e3, abs=0.00005 + 1e-12)
    assert row("gain updates")[0] == summary["gain_updates"]
    sim, wall = row("simulated / wall time (s)")[:2]
    assert sim == pytest.approx(summary["sim_time_s"], abs=0.005)


# --------------------------------------------------------------------------- #
# The ``--html`` replay of ``redundant-arm simulate``, opened in a real headless Chromium.
#
# The run is a short manoeuvre (T = 2 s, so that the arm crosses the whole path in
# the replay).  The checks:
#
# * the HTML is self-contained: no external script or stylesheet, every literal
#   ``fetch`` is a ``data:`` URL, and the embedded Meshcat commands hold the arm's
#   geometry and a recorded animation;
# * Chromium, with name resolution blocked (so nothing can come from the network),
#   draws it on a three.js WebGL canvas: the screenshot is not blank, has many
#   colours, and shows the SDF's link 2 blue, joint orange and payload red;
# * the replay plays: the payload is drawn in a different place early and late.
#
# Skipped, with the reason, when no Chromium is installed (Debian: ``apt-get
# install chromium``; or point ``REDUNDANT_ARM_CHROMIUM`` at a binary).
# --------------------------------------------------------------------------- #
#: Virtual time before the screenshots (ms): early (the replay has just started)
#: and late (the replay of the 2.5 s run has finished and is clamped at its end).
EARLY_MS, LATE_MS = 200, 6000


CHROMIUM_TIMEOUT_S = 120


# --------------------------------------------------------------------------- #
# Fixtures
# --------------------------------------------------------------------------- #
@pytest.fixture(scope="module")
def replay(tmp_path_factory) -> Path:
    """Run ``redundant-arm simulate --html`` in a subprocess and return the HTML file."""
    out = tmp_path_factory.mktemp("replay")
    html = out / "replay.html"
    script = Path(sys.executable).with_name("redundant-arm")
    cmd = [str(script)] if script.is_file() else [sys.executable, "-m", "diagrams.cli"]
    cmd += [
        "simulate",
        "--set", "duration_s=2",
        "--set", "sim_time_s=2.5",
        "--output", str(out / "run"),
        "--html", str(html),
        "--quiet",
    ]  # fmt: skip
    proc = subprocess.run(cmd, cwd=out, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    assert html.is_file(), f"{html} was not written; stdout:\n{proc.stdout}"
    return html


def _chromium(args, user_data_dir: Path) -> subprocess.CompletedProcess:
    cmd = [
        CHROMIUM,
        "--headless",
        "--no-sandbox",
        "--use-gl=angle",
        "--use-angle=swiftshader",
        "--enable-unsafe-swiftshader",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--no-first-run",
        "--host-resolver-rules=MAP * ~NOTFOUND",  # offline: no host name resolves
        f"--user-data-dir={user_data_dir}",
        f"--window-size={WINDOW[0]},{WINDOW[1]}",
        *args,
    ]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=CHROMIUM_TIMEOUT_S)


def _screenshot(html: Path, png: Path, budget_ms: int) -> np.ndarray:
    proc = _chromium([f"--screenshot={png}", f"--virtual-time-budget={budget_ms}", html.as_uri()], png.parent / f"profile-{budget_ms}")
    assert png.is_file(), f"Chromium wrote no screenshot ({proc.returncode}):\n{proc.stderr[-3000:]}"
    import matplotlib.image as mpimg

    rgb = mpimg.imread(png)[..., :3]  # float in [0, 1]
    assert rgb.shape[:2] == (WINDOW[1], WINDOW[0]), rgb.shape
    return rgb[GUI_BAR_ROWS:]


@pytest.fixture(scope="module")
def screenshots(replay, tmp_path_factory):
    """Early and late screenshots: name -> (rgb array without the GUI bar, PNG path)."""
    if CHROMIUM is None:
        pytest.skip("no Chromium")
    d = tmp_path_factory.mktemp("chromium")
    return {
        "early": (_screenshot(replay, d / "early.png", EARLY_MS), d / "early.png"),
        "late": (_screenshot(replay, d / "late.png", LATE_MS), d / "late.png"),
    }


# --------------------------------------------------------------------------- #
# Pixel classes: the arm's materials in sdf/redundant_arm.sdf, by hue
# (shading changes brightness, not hue; Meshcat's background and grid are grey)
# --------------------------------------------------------------------------- #
#: Least pixel count of each class in a 1024x744 view.  Measured with Drake
#: 1.51.1's default Meshcat camera: about 650-1400 blue, 560-640 orange and
#: 50-140 red; Meshcat's own axis triad adds well under 100 blue or orange.
MIN_PIXELS = {"link2 blue": 250, "joint orange": 150, "payload red": 20}


# --------------------------------------------------------------------------- #
# The HTML file itself
# --------------------------------------------------------------------------- #
def _embedded_commands(text: str) -> list[bytes]:
    return [base64.b64decode(b) for b in re.findall(r'fetch\(\s*"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"', text)]


def test_replay_html_is_self_contained(replay):
    text = replay.read_text()
    assert "<html" in text.lower()
    external_scripts = re.findall(r"<script\b[^>]*\bsrc\s*=", text, flags=re.IGNORECASE)
    assert not external_scripts, f"the replay loads external scripts: {external_scripts}"
    links = re.findall(r"<link\b[^>]*\bhref\s*=\s*[\"']?https?:[^>]*>", text, flags=re.IGNORECASE)
    assert not links, f"the replay links network resources: {links}"
    assert not re.search(r"\bimport\b[^;\n]*[\"']https?://", text), "the replay imports a module from the network"
    fetched = re.findall(r"fetch\(\s*[\"'`]([^\"'`]{0,40})", text)
    assert fetched, "no embedded Meshcat commands found"
    assert all(f.startswith("data:") for f in fetched), f"literal fetches that are not data: URLs: {[f for f in fetched if not f.startswith('data:')]}"


def test_replay_embeds_the_arm_and_its_animation(replay):
    commands = _embedded_commands(replay.read_text())
    objects = b"".join(c for c in commands if b"set_object" in c)
    for visual in (b"link1_visual", b"link2_visual", b"payload_visual", b"elbow_visual", b"shoulder_visual"):
        assert visual in objects, f"the replay has no geometry for {visual.decode()}"
    animations = [c for c in commands if b"set_animation" in c]
    assert len(animations) == 1, (
        "the replay holds no recorded animation (the run must be recorded with "
        "MeshcatVisualizer.StartRecording() and published with PublishRecording())"
    )
    assert b"redundant_arm/link2" in animations[0]


# --------------------------------------------------------------------------- #
# In the browser
# --------------------------------------------------------------------------- #
@needs_chromium
def test_replay_draws_a_webgl_canvas(replay, tmp_path):
    proc = _chromium(["--dump-dom", f"--virtual-time-budget={EARLY_MS}", replay.as_uri()], tmp_path / "profile")
    canvases = re.findall(r"<canvas\b[^>]*>", proc.stdout)
    three = [c for c in canvases if "three.js" in c]
    assert three, f"no three.js canvas in the rendered page (canvases: {canvases}); stderr:\n{proc.stderr[-2000:]}"
    width = int(re.search(r'width="(\d+)"', three[0]).group(1))
    height = int(re.search(r'height="(\d+)"', three[0]).group(1))
    assert width >= 0.5 * WINDOW[0] and height >= 0.5 * WINDOW[1] - GUI_BAR_ROWS, (width, height)


@needs_chromium
def test_replay_renders_the_arm_in_headless_chromium(screenshots):
    for when, (rgb, png) in screenshots.items():
        grey = rgb @ np.array([0.299, 0.587, 0.114]) * 255.0
        # not blank: a blank page (WebGL unavailable) is uniformly white, std 0
        assert grey.std() > 10.0, f"{when} ({png}): the screenshot is nearly uniform (luminance std {grey.std():.2f})"
        distinct = len(np.unique((rgb * 255).astype(np.uint8).reshape(-1, 3) // 8, axis=0))
        assert distinct > 100, f"{when} ({png}): only {distinct} distinct colours (5 bits per channel)"
        counts = {name: int(m.sum()) for name, m in arm_masks(rgb).items()}
        for name, least in MIN_PIXELS.items():
            assert counts[name] >= least, f"{when} ({png}): too few {name} pixels: {counts} (need {MIN_PIXELS})"


@needs_chromium
def test_replay_plays_the_recorded_motion(screenshots):
    # The manoeuvre moves the tip 2 m; the payload (at the tip) must be drawn elsewhere at the end.
    centres = {}
    for when, (rgb, _) in screenshots.items():
        ys, xs = np.nonzero(arm_masks(rgb)["payload red"])
        centres[when] = np.array([xs.mean(), ys.mean()])
    moved = float(np.linalg.norm(centres["late"] - centres["early"]))
    assert moved > 50.0, f"the payload moved only {moved:.1f} px between {EARLY_MS} ms and {LATE_MS} ms: {centres}"


def test_simulate_writes_the_redundancy_plot(tmp_path, capsys):
    import json

    out = tmp_path / "run"
    assert main(["simulate", "--scenario", "fig4_obstacle", "--quiet", "--output", str(out), "--set", "sim_time_s=10"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["min_clearance_m"] >= 0.05
    assert (out / "redundancy.png").stat().st_size > 10_000 and (out / "overview.png").exists()


CLI = [sys.executable, "-u", "-m", "diagrams.cli"]


def _listing(folder: Path) -> dict:
    return {p.name: p.read_bytes() for p in folder.iterdir()}


def default_signals():
    """``preexec_fn`` of a child the test signals: the default action for SIGINT, SIGTERM and SIGHUP.

    A test run started as a background job (``( pytest & )``) has SIGINT ignored, and its
    children inherit that; the program is right to keep an ignored SIGINT ignored, so the
    signal the test sends would never arrive.
    """
    for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(s, signal.SIG_DFL)


def _start(args, cwd):
    return subprocess.Popen(CLI + args, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=default_signals)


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
@pytest.mark.parametrize(
    "sig, status, what",
    [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated (SIGTERM)"), (signal.SIGHUP, 129, "terminated (SIGHUP)")],
)
def test_a_signal_during_the_run_leaves_the_previous_results(tmp_path, sig, status, what):
    """SIGTERM (``timeout``, ``kill``) and SIGHUP (the terminal closed) as Ctrl-C: one line, 128 + signum,
    the previous files intact and no staging folder left."""
    out = _first_run(tmp_path)
    before = _listing(out)
    proc = _start(["simulate", "--set", "duration_s=80", "--output", str(out)], tmp_path)
    _wait_for_line(proc.stderr, "simulating ...  ")  # the first progress line after 0 %
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == status, err
    assert err.strip().splitlines()[-1] == f"redundant-arm simulate: {what}; nothing was written"
    assert "Traceback" not in err
    assert _listing(out) == before
    _no_temporaries(tmp_path)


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
    # the progress lines were read above: a run that finished before the signal may print nothing more
    last = err.strip().splitlines()[-1] if err.strip() else ""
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


def test_an_overridden_duration_simulates_two_T(tmp_path, capsys):
    from diagrams.cli.main import main

    assert main(["simulate", "--set", "duration_s=3", "--quiet", "--no-plots", "--output", str(tmp_path / "o")]) == 0
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["sim_time_s"] == 6.0
    assert summary["scenario"]["duration_s"] == 3.0 and summary["overrides"] == ["duration_s=3"]
    assert summary["final_tip_error_m"] < 1e-3  # the path was completed, then held for T
    out = capsys.readouterr().out
    assert "resolved: T = 3 s, simulated 6 s" in out and "overrides: duration_s=3" in out


def test_the_command_line_draws_the_overview_itself_when_the_worker_fails(tmp_path, monkeypatch, capsys):
    real = plot_worker.OverviewWorker.__init__

    def broken(self, command=None):
        real(self, [sys.executable, "-c", "import sys; sys.stderr.write('no matplotlib here\\n'); sys.exit(1)"])

    monkeypatch.setattr(plot_worker.OverviewWorker, "__init__", broken)
    out = tmp_path / "o"
    assert main(["simulate", "--set", "duration_s=1", "--quiet", "--output", str(out)]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["redundant-arm simulate: the plot worker did not draw overview.png (no matplotlib here); drawing it here"]
    assert (out / "overview.png").stat().st_size > 10_000


#: Paths that pass 1 cm from the shoulder, where the arm folds (J has rank 1 at the shoulder):
#: across the shoulder in the horizontal plane, and over it, crossing the shoulder-roll axis.
NEAR_SHOULDER = {
    "horizontal": ["start=[-0.8,0.01,0]", "goal=[0.8,0.01,0]"],
    "roll_axis": ["start=[-0.8,0.3,0.01]", "goal=[0.8,-0.3,0.01]"],
}


def test_the_cli_prints_the_singularity_warning_once(tmp_path, capsys):
    rc = main(["simulate", "--set", "redundancy.scheme=damped_least_squares", *sum((["--set", o] for o in NEAR_SHOULDER["horizontal"]), []),
               "--set", "sim_time_s=1", "--allow-truncated", "--plots", "none", "--quiet", "--output", str(tmp_path)])
    err = capsys.readouterr().err
    assert rc == 0
    assert err.count("warning:") == 1 and "near a kinematic singularity" in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert json.loads((tmp_path / "summary.json").read_text())["max_reference_tip_deviation_m"] >= 0


#: Three short numeric segments whose boundaries (2.5 s, 4.5 s) are on the 0.01 s log clock.
from helpers import NUMERIC_TASK  # noqa: E402


def test_cli_runs_a_task_and_writes_segments(tmp_path, capsys):
    import json

    path = tmp_path / "task.yaml"
    path.write_text(NUMERIC_TASK + "log_period_s: 0.1\n")
    out = tmp_path / "out"
    assert main(["simulate", "--scenario", str(path), "--output", str(out), "--plots", "none", "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert [s["payload_mass_kg"] for s in summary["segments"]] == [0.0, 60.0, 0.0]
    assert summary["sim_time_s"] == pytest.approx(7.0, abs=1e-9) and summary["task_time_s"] == pytest.approx(7.0)
    assert "task of 3 segments" in capsys.readouterr().out
    log = np.load(out / "log.npz")
    assert log["t"][-1] == pytest.approx(7.0, abs=1e-9)
    np.testing.assert_allclose(log["segment_times_s"], [[0, 2, 2.5], [2.5, 4, 4.5], [4.5, 6.5, 7]], atol=1e-12)
    assert math.isclose(summary["final_tip_error_m"], np.linalg.norm(forward_kinematics(np.array(summary["final_joint_angles_rad"])) - [-0.6, 1.1, 0.2]), rel_tol=1e-9)


def test_cli_writes_the_contact_force(tmp_path, capsys):
    path = tmp_path / "wall.yaml"
    path.write_text(
        "start: [0.6, 1.2, -0.78]\nduration_s: 1.5\nsim_time_s: 5\n"
        "wall: {point: [0.6, 1.2, -0.8], normal: [0, 0, 1], friction: 0.0}\ngoal_behind_wall_m: 0.01\n"
    )
    out = tmp_path / "out"
    assert main(["simulate", "--scenario", str(path), "--output", str(out), "--quiet"]) == 0
    import json

    summary = json.loads((out / "summary.json").read_text())
    log = np.load(out / "log.npz")
    assert log["contact_force_N"].shape == (len(log["t"]), 3)
    np.testing.assert_allclose(log["contact_normal_force_N"], log["contact_force_N"][:, 2], rtol=0, atol=1e-15)  # n̂ = z
    # the steady force is the time average of the logged normal force over the last 10 % of the run
    # (still ringing here by ±1.5 %: the contact spring is lightly damped, so not 'settled')
    t, f = log["t"], log["contact_normal_force_N"]
    window = t >= t[-1] - 0.1 * (t[-1] - t[0])
    expected = np.trapezoid(f[window], t[window]) / (t[window][-1] - t[window][0])
    assert summary["steady_contact_force_N"] == pytest.approx(expected, rel=1e-12)
    assert f[window].min() <= summary["steady_contact_force_N"] <= f[window].max()
    assert summary["contact_force_settled"] is bool(np.ptp(f[window]) <= max(0.01 * expected, 1e-3))
    assert summary["max_contact_force_N"] >= summary["steady_contact_force_N"] > 0.1
    assert (out / "contact.png").is_file()


# --------------------------------------------------------------------------- #
# Output paths: refused before any work; --html inside --output arrives with the folder
# --------------------------------------------------------------------------- #
@pytest.mark.parametrize(
    "given, match",
    [
        ("", "--output is empty"),
        (".", "names a folder by . or .."),
        ("sub/..", "names a folder by . or .."),
        ("/", "names the root"),
        ("n" * 300, "its name is 300 bytes; at most"),
        ("/" + "/".join(["d" * 200] * 21), "its absolute path is"),
    ],
)
def test_an_output_path_that_cannot_be_swapped_in_is_refused_before_any_work(tmp_path, monkeypatch, capsys, given, match):
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)

    def no_work(*a, **k):
        raise AssertionError("the run started")

    monkeypatch.setattr(simulate_command, "run_task", no_work)
    assert main(["simulate", "--quiet", "--no-plots", "--output", given]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("redundant-arm simulate: error: --output") and match in err[0], err
    assert list(work.iterdir()) == [] and sorted(p.name for p in tmp_path.iterdir()) == ["work"]  # no ..lock either


def test_an_html_inside_the_output_is_written_with_the_folder(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "old.txt").write_text("the previous run")
    html = out / "replays" / "run.html"
    assert main(["simulate", "--set", "duration_s=1", "--quiet", "--no-plots", "--output", str(out), "--html", str(html)]) == 0
    text = capsys.readouterr().out
    assert f"wrote {html} (self-contained Meshcat replay)" in text
    assert html.read_bytes()[:200].lower().count(b"<html") + html.read_bytes()[:200].lower().count(b"<!doctype") >= 1
    assert sorted(p.name for p in out.iterdir()) == ["log.npz", "replays", "summary.json"]  # old.txt went with the old folder
    _no_temporaries(tmp_path)


def test_an_html_that_is_the_output_folder_is_refused(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["simulate", "--quiet", "--no-plots", "--output", str(out), "--html", str(out)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "is the --output folder itself" in err[0]
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------- #
# Harm the run did: a warning line on stderr, and in summary.json
# --------------------------------------------------------------------------- #
def test_run_warnings_by_hand():
    clean = {"min_clearance_m": None, "max_joint_limit_violation_rad": 0.0, "saturated": True}
    assert simulate_command.run_warnings(clean) == []  # saturation has its own line and field
    assert simulate_command.run_warnings({"min_clearance_m": 0.0, "max_joint_limit_violation_rad": 0.0}) == []  # touching
    assert simulate_command.run_warnings({"min_clearance_m": 0.01}) == []
    inside = simulate_command.run_warnings({"min_clearance_m": -0.0625, "max_joint_limit_violation_rad": 0.0})
    assert len(inside) == 1 and inside[0].startswith("the arm entered an obstacle: its smallest clearance was -0.0625 m")
    both = simulate_command.run_warnings({"min_clearance_m": -1e-9, "max_joint_limit_violation_rad": 0.25})
    assert len(both) == 2 and "-1e-09 m" in both[0] and both[1] == "a joint went past its limit, by up to 0.25 rad"
    assert simulate_command.run_warnings({"min_clearance_m": None, "max_joint_limit_violation_rad": 1e-12}) == ["a joint went past its limit, by up to 1e-12 rad"]


OBSTACLE_IN_THE_WAY = """
description: "Fig. 4 path, theta3 held at 0, a sphere at the elbow (diagrams/scenarios/fig4_obstacle.yaml)"
start: [-0.8, 1.0, 0.6]
goal: [0.6, 1.2, -0.8]
duration_s: 10.0
gain_update: {{mode: periodic, period_s: 0.25}}
obstacles:
  - sphere: {{center: {center}, radius: 0.15}}
"""


@pytest.mark.parametrize("center, inside", [("[-0.13, 0.57, -0.81]", True), ("[3.0, 3.0, 3.0]", False)])
def test_an_arm_that_enters_an_obstacle_says_so_on_stderr_and_in_the_summary(tmp_path, capsys, center, inside):
    scenario = tmp_path / "obstacle.yaml"
    scenario.write_text(OBSTACLE_IN_THE_WAY.format(center=center))
    out = tmp_path / "out"
    assert main(["simulate", "--scenario", str(scenario), "--quiet", "--no-plots", "--output", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    err = capsys.readouterr().err.splitlines()
    assert (summary["min_clearance_m"] < 0.0) == inside
    if inside:
        (line,) = summary["warnings"]
        assert line.startswith(f"the arm entered an obstacle: its smallest clearance was {summary['min_clearance_m']!r} m")
        assert err == [f"redundant-arm simulate: warning: {line}"]
    else:
        assert summary["warnings"] == [] and err == []


# --------------------------------------------------------------------------- #
# A signal after the swap: the files are complete, and the status says which signal
# --------------------------------------------------------------------------- #
def test_sigterm_during_the_swap_reports_complete_results_with_status_143(tmp_path, monkeypatch, capsys):
    from diagrams.cli.arguments import Terminated
    from diagrams.outputs.output_dir import OutputDir

    real = OutputDir.commit

    def commit_then_terminated(self):
        real(self)
        raise Terminated(signal.SIGTERM)  # what the deferred SIGTERM raises once the folder is in place

    monkeypatch.setattr(OutputDir, "commit", commit_then_terminated)
    out = tmp_path / "out"
    stale = tmp_path / ".out.tmp-999999999-abcdefgh"  # a killed run's leftover, its process long gone
    stale.mkdir()
    assert main(["simulate", "--set", "duration_s=1", "--quiet", "--no-plots", "--output", str(out)]) == 143
    err = capsys.readouterr().err.splitlines()
    assert err == [f"redundant-arm simulate: terminated (SIGTERM); the results in {out} are complete"]
    assert sorted(p.name for p in out.iterdir()) == ["log.npz", "summary.json"]
    _no_temporaries(tmp_path)


@pytest.mark.parametrize(
    "extra, text",
    [
        (["--wait", "5"], "--wait needs --meshcat"),
        (["--set", "gain_update.period_s=1e-6"], "change that, or pass --allow-long"),
        (["--html", "{tmp}"], "is a folder; give a file path"),
    ],
)
def test_simulate_refuses_before_any_work(tmp_path, monkeypatch, capsys, extra, text):
    def no_work(*a, **k):
        raise AssertionError("the run started")

    monkeypatch.setattr(simulate_command, "run_task", no_work)
    out = tmp_path / "out"
    argv = ["simulate", "--quiet", "--no-plots", "--output", str(out)] + [a.replace("{tmp}", str(tmp_path)) for a in extra]
    assert main(argv) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and text in err[0], err
    assert list(tmp_path.iterdir()) == []


def test_allow_long_lifts_the_work_bound(tmp_path, monkeypatch):
    class Stop(Exception):
        pass

    def stop(*a, **k):
        raise Stop  # the run would start here: the bound did not refuse it

    monkeypatch.setattr(simulate_command, "run_task", stop)
    with pytest.raises(Stop):
        main(["simulate", "--quiet", "--no-plots", "--allow-long", "--set", "gain_update.period_s=1e-6", "--output", str(tmp_path / "o")])
    assert list(tmp_path.iterdir()) == [Path(tmp_path / ".o.lock")]  # the folder was staged, and discarded
