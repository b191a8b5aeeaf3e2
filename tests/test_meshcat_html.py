"""The ``--html`` replay of ``redundant-arm simulate``, opened in a real headless Chromium.

The run is a short manoeuvre (T = 2 s, so that the arm crosses the whole path in
the replay).  The checks:

* the HTML is self-contained: no external script or stylesheet, every literal
  ``fetch`` is a ``data:`` URL, and the embedded Meshcat commands hold the arm's
  geometry and a recorded animation;
* Chromium, with name resolution blocked (so nothing can come from the network),
  draws it on a three.js WebGL canvas: the screenshot is not blank, has many
  colours, and shows the SDF's link 2 blue, joint orange and payload red;
* the replay plays: the payload is drawn in a different place early and late.

Skipped, with the reason, when no Chromium is installed (Debian: ``apt-get
install chromium``; or point ``REDUNDANT_ARM_CHROMIUM`` at a binary).
"""

from __future__ import annotations

import base64
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from helpers import CHROMIUM, GUI_BAR_ROWS, WINDOW, arm_masks, needs_chromium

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
