"""Draws the README's tour pictures with the program itself, from a SIMULATED match.

    .venv/bin/python docs/pictures/make_tour.py

A Division A match is simulated (tests/simgame.py's SimMatch, seed 7, 5 minutes, 11 robots a
side; not real data) and written as an SSL log named SIMULATED-...; then, as an organiser
would, with the `camplan` command: both teams' distribution (and its picture), a
4-camera plan with the league's camera and a 4.5 mm lens on two trusses along the touch
lines (300 mm outside them, over the margins) with a forbidden strip over the halfway
line, the window on that plan (distribution, coverage and ssl-vision calibration layers),
the first page of its crew sheet, and ssl-vision's settings file for it. The pictures
land in docs/pictures/, the files they were drawn from in build/tour/.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
from tests.simgame import MatchParams, SimMatch  # noqa: E402

OUT = ROOT / "docs" / "pictures"
CAMPLAN = [str(Path(sys.executable).with_name("camplan"))]


def run(*argv: str) -> None:
    print("$ camplan", " ".join(argv), flush=True)
    subprocess.run([*CAMPLAN, *argv], check=True)


def main() -> None:
    os.chdir(ROOT)  # the files' names below are what the pictures show
    tmp = Path("build") / "tour"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    log = tmp / "SIMULATED-div-a-match-seed7.log"
    p = MatchParams(field_length=12000.0, field_width=9000.0, robots_per_team=11,
                    goal_width=1800.0)  # fmt: skip
    SimMatch(duration_s=300.0, seed=7, params=p).write(log)
    dist = tmp / "SIMULATED-match.npz"
    run("distribution", str(log), "--preset", "ssl-div-a",
        "--out", str(dist), "--png", str(OUT / "tour_distribution.png"), "--quiet")  # fmt: skip
    plan = tmp / "plan.json"
    run("optimize", "--preset", "ssl-div-a", "--cameras", "4",
        "--camera", "BFS-U3-51S5C-C-f4.5", "--truss=-6000,-4800,6000,-4800",
        "--truss=-6000,4800,6000,4800", "--forbid=-1000,-4800,1000,4800",
        "--distribution", str(dist), "--out", str(plan), "--quiet")  # fmt: skip
    for layer in ("distribution", "coverage", "calibration"):
        picture = OUT / f"tour_window_{layer}.png"
        run("gui", "--layout", str(plan), "--distribution", str(dist), "--layer", layer,
            "--size", "1280x720", "--screenshot", str(picture))  # fmt: skip
    sheet = tmp / "sheet.png"
    run("sheet", str(plan), "--distribution", str(dist), "--out", str(sheet))
    shutil.copy(sheet, OUT / "tour_crew_sheet.png")
    run("calibration", str(plan), "--out", str(tmp / "robocup-ssl.xml"))


if __name__ == "__main__":
    main()
