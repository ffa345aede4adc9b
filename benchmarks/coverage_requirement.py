"""Coverage as a requirement (issue 25, item 1): organiser cases solved with the default
options, each with its E''', the objective minimised, the coverage share and holes, the
restarts that ended with holes, and the wall time. Prints figures; asserts nothing.

    .venv/bin/python benchmarks/coverage_requirement.py [--only NAME]

The robot distributions are SIMULATED: one team's robots (blue) of a simulated Division
A match (tests/simgame.py's SimMatch, seed 7, 60 s, 11 robots a side; not real data),
and a made-up one-team distribution (robots only in the -x half and a strip in front of
it, |y| < 3 m). Every case uses the FLIR Blackfly S 5 MP camera with the 6 mm lens
(catalogue name BFS-U3-51S5C-C-f6) at 6 m unless named otherwise.
"""

from __future__ import annotations

import argparse
import io
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from camplan.core import Distribution, Scenario, usecases  # noqa: E402
from camplan.core.cli import main as cli  # noqa: E402
from camplan.core.cli.args import plan_from_args  # noqa: E402
from camplan.core.cli.parser import build_parser  # noqa: E402
from tests.simgame import MatchParams, SimMatch  # noqa: E402

F6 = ["--height", "6000", "--camera", "BFS-U3-51S5C-C-f6"]


def cases(tmp: Path) -> dict:
    return {
        "blue team, 4 cameras, 100 mm": ["--preset", "ssl-div-a", "--grid-step", "100",
                                         "--cameras", "4", *F6, "--distribution",
                                         str(tmp / "blue.npz")],
        "blue team, 3 cameras aimed, 100 mm": ["--preset", "ssl-div-a", "--grid-step", "100",
                                               "--cameras", "3", *F6, "--distribution",
                                               str(tmp / "blue.npz"), "--optimize-orientation"],
        "one-team half, 4 cameras, 200 mm": ["--preset", "ssl-div-a", "--grid-step", "200",
                                             "--cameras", "4", *F6, "--distribution",
                                             str(tmp / "half.npz"), "--restarts", "6"],
        "uniform, 2 cameras aimed, 100 mm": ["--preset", "ssl-div-a", "--grid-step", "100",
                                             "--cameras", "2", *F6, "--optimize-orientation",
                                             "--restarts", "8"],
        "uniform, 2 cameras aimed, 200 mm": ["--preset", "ssl-div-a", "--grid-step", "200",
                                             "--cameras", "2", *F6, "--optimize-orientation",
                                             "--restarts", "8"],
        "8 cameras, coverage 2, trusses": ["--preset", "ssl-div-a", "--height", "6000",
                                           "--cameras", "8", "--fov", "70,55", "--resolution",
                                           "1920,1200", "--coverage", "2", "--height-range",
                                           "3500,6000", "--truss=-6000,-2500,6000,-2500,5000",
                                           "--truss=-6000,2500,6000,2500,5000"],
        "Division B, 3 cameras f4.5 at 4 m": ["--preset", "ssl-div-b", "--cameras", "3",
                                              "--height", "4000", "--camera",
                                              "BFS-U3-51S5C-C-f4.5", "--grid-step", "200",
                                              "--restarts", "4"],
    }  # fmt: skip


def distributions(tmp: Path) -> None:
    log = tmp / "sim_div_a.log"
    p = MatchParams(field_length=12000.0, field_width=9000.0, robots_per_team=11,
                    goal_width=1800.0)  # fmt: skip
    SimMatch(duration_s=60.0, seed=7, params=p).write(log)
    code = cli(["distribution", str(log), "--team", "blue", "--preset", "ssl-div-a",
                "--grid-step", "100", "--out", str(tmp / "blue.npz"), "--quiet"],
               stdout=io.StringIO(), stderr=io.StringIO())  # fmt: skip
    assert code == 0, "the distribution could not be built"
    sc = Scenario.from_preset("ssl-div-a", grid_step=200)
    x, y = sc.raster.x, sc.raster.y
    half = np.zeros((x.size, y.size))
    half[(x < 1000)[:, None] & (np.abs(y) < 3000)[None, :]] = 1.0
    Distribution(x, y, half, source="one team (made up)").save(tmp / "half.npz")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", help="run the cases whose name contains this")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        distributions(tmp)
        print(f"{'case':38s} {'E_mm':>9} {'objective_mm':>13} {'coverage':>9} {'holes':>6} "
              f"{'restarts with holes':>20} {'time_s':>7}")  # fmt: skip
        for name, argv in cases(tmp).items():
            if args.only and args.only not in name:
                continue
            ns = build_parser().parse_args(["optimize", *argv, "--quiet"])
            plan, new_optic = plan_from_args(ns, None)
            usecases.solve(plan, ns.cameras, new_optic=new_optic, restarts=1)  # compile
            t = time.perf_counter()
            solved = usecases.solve(plan, ns.cameras, new_optic=new_optic)
            dt = time.perf_counter() - t
            rep, res = solved.layout.report, solved.result
            # (an older camplan, run for the figures before: no record of the restarts)
            holed = getattr(res, "restart_holes", None)
            holed = "-" if holed is None else str(sum(holed))
            print(f"{name:38s} {rep.value:9.3f} {rep.objective:13.3f} "
                  f"{100 * rep.share:8.2f}% {len(rep.holes):6d} "
                  f"{holed:>11s} of {res.restarts:<6d} {dt:7.2f}")  # fmt: skip


if __name__ == "__main__":
    main()
