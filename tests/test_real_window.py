"""The real window on a real X display (Xvfb), started as a user starts it: the `camplan`
command, a fresh configuration, no --size (issue 25, item 6)."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from camplan.core.cli import main

CAMPLAN = Path(sys.executable).with_name("camplan")

pytestmark = pytest.mark.skipif(
    shutil.which("xvfb-run") is None or not CAMPLAN.exists(),
    reason="needs Xvfb (Debian's xvfb; CI installs it) and the installed camplan command",
)


def _start(tmp_path, screen: str, *args) -> dict:
    """Start `camplan` on an Xvfb screen of size ``screen`` with a fresh configuration;
    the window writes its geometry once shown and closes (CAMPLAN_GEOMETRY_REPORT)."""
    report = tmp_path / f"geometry-{screen}.json"
    env = {k: v for k, v in os.environ.items() if k != "QT_QPA_PLATFORM"}
    env["XDG_CONFIG_HOME"] = str(tmp_path / f"config-{screen}")  # a first start
    env["CAMPLAN_GEOMETRY_REPORT"] = str(report)
    cmd = ["xvfb-run", "-a", "-s", f"-screen 0 {screen}x24", str(CAMPLAN), *args]
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=180)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "Traceback" not in done.stderr, done.stderr
    return json.loads(report.read_text())


@pytest.mark.slow
@pytest.mark.parametrize("screen", ["1280x720", "1920x1080"])
def test_the_first_start_fits_the_screen_it_opens_on(tmp_path, screen):
    sw, sh = (int(v) for v in screen.split("x"))
    got = _start(tmp_path, screen)
    x, y, w, h = got["frame"]
    assert got["screen"] == [0, 0, sw, sh]
    assert 0 <= x and 0 <= y and x + w <= sw and y + h <= sh  # never larger than the screen
    assert w >= min(1280, sw) and h >= min(720, sh)  # at least 1280 x 720 where it can be
    if sw > 1280:
        assert w >= 0.8 * sw  # a large screen is used
    dock_w, _ = got["plan_dock"]
    assert dock_w >= got["plan_dock_minimum"] >= 380  # its tabs and buttons all shown
    assert got["header"].startswith("Objective ")


@pytest.mark.slow
def test_a_long_red_header_does_not_widen_the_window(tmp_path):
    """A plan that breaks a mounting constraint and does not meet coverage: its header is
    longer than the window; the window stays inside a 1280 x 720 screen."""
    plan = tmp_path / "bad.json"
    argv = ["optimize", "--preset", "ssl-div-a", "--cameras", "2", "--height", "6000",
            "--camera", "BFS-U3-51S5C-C-f6", "--grid-step", "200", "--restarts", "1",
            "--truss=-6000,-2000,6000,-2000", "--min-spacing", "20000", "--allow-violations",
            "--quiet", "--out", str(plan)]  # fmt: skip
    assert main(argv) == 3  # written, and what it misses said
    got = _start(tmp_path, "1280x720", "gui", "--layout", str(plan))
    x, y, w, h = got["frame"]
    assert "NOT MET" in got["header"] and len(got["header"]) > 120
    assert x + w <= 1280 and y + h <= 720
