"""The argument parser of ``camplan`` and its commands."""

from __future__ import annotations

import argparse
import re

from camplan.core._version import __version__
from camplan.core.cli.args import EXIT_BAD_INPUT
from camplan.core.model.field import DEFAULT_PRESET, PRESETS, VENUES
from camplan.core.validate import DEFAULT_RESTARTS


class _Command:
    """A command's function in :mod:`camplan.core.cli.commands`, imported when it runs:
    parsing the options imports neither the commands nor numpy (``--help`` and a bad
    option answer at once)."""

    def __init__(self, name: str):
        self.name = name

    def __call__(self, args, out, err) -> int:
        from camplan.core.cli import commands

        return int(getattr(commands, self.name)(args, out, err))

    def __repr__(self) -> str:
        return f"<camplan command {self.name}>"

    def __eq__(self, other) -> bool:
        return isinstance(other, _Command) and other.name == self.name

    def __hash__(self) -> int:
        return hash(self.name)


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        # Values like "-2000,1000,2000,1000" (--truss, --fix) are numbers, not options.
        self._negative_number_matcher = re.compile(r"^-\.?\d[\d.eE+,-]*$")

    def error(self, message):  # one line, status 2, like every other bad input
        sub = self.prog.split(" ", 1)[1] if " " in self.prog else ""
        where = f"{sub}: " if sub else ""
        self.exit(EXIT_BAD_INPUT, f"camplan: error: {where}{message}\n")


def _venue_values(name: str) -> str:
    """'6000 for ssl-div-a, 6000 for ssl-div-b, 4000 for f180-2006' (a venue's defaults)."""
    return ", ".join(f"{getattr(v, name):g} for {k}" for k, v in VENUES.items())


def add_scenario_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--plan",
        metavar="PLAN.json",
        help="solve this plan (a layout file): its field, model, distribution, cameras "
        "with their lenses, constraints and solver options; every other option given "
        "overrides the plan's value",
    )
    g = p.add_argument_group("field and model")
    g.add_argument(
        "--preset",
        default=None,
        choices=sorted(PRESETS),
        help="the venue: the plan starts on its template, as the window's File > New from "
        "template does (its field, camera height, raster, lenses and orientations; default "
        f"{DEFAULT_PRESET}, the league's Division A setup; f180-2006 is the paper's case)",
    )
    g.add_argument(
        "--height",
        type=float,
        metavar="MM",
        help="camera height z_C in mm (default the venue's: "
        + _venue_values("camera_height")
        + ")",
    )
    g.add_argument(
        "--grid-step",
        type=float,
        metavar="MM",
        help="raster step in mm (default the venue's: " + _venue_values("grid_step") + ")",
    )
    g.add_argument(
        "--distribution",
        metavar="FILE.npz",
        help="robot distribution (default uniform, or the plan's); it must lie on the "
        "field's raster area (its step is used)",
    )
    g.add_argument(
        "--uniform",
        action="store_true",
        help="a uniform robot distribution (instead of the plan's)",
    )
    g.add_argument(
        "--set",
        action="append",
        metavar="NAME=VALUE",
        default=[],
        help="override a field dimension or model parameter, e.g. length=5000, "
        "r_R=90, z_R=150, r_B=21.5 (repeatable)",
    )


def add_solve_args(p: argparse.ArgumentParser, sweep: bool = False) -> None:
    """The options of optimize and sweep: counts, solver, cameras and mounting."""
    if sweep:
        p.add_argument("--cameras", metavar="RANGE", help="camera counts: 2-9, or 2,4,6")
    else:
        p.add_argument(
            "--cameras",
            type=int,
            metavar="N",
            help="number of cameras, fixed ones included (default: the plan's)",
        )
    p.add_argument(
        "--seed",
        type=int,
        default=None,
        help="seed of the random starts (default 0, or the plan's)",
    )
    p.add_argument(
        "--restarts",
        type=int,
        default=None,
        help=f"random starts, the best is kept (default {DEFAULT_RESTARTS}, or the plan's)",
    )
    p.add_argument(
        "--fix",
        action="append",
        metavar="x,y[,z]",
        help="a camera that must stay where it is (mm; repeatable)",
    )
    c = p.add_argument_group("real cameras and where they may hang")
    c.add_argument(
        "--camera",
        metavar="NAME",
        help="a camera/lens pair of the catalogue (resources/cameras.json) for every camera; "
        "none: no lens (each camera sees the whole field, as in the paper)",
    )
    c.add_argument("--fov", metavar="H,V", help="lens field of view in degrees (full angles)")
    c.add_argument("--resolution", metavar="W,H", help="image size in pixels (with --fov)")
    c.add_argument(
        "--distortion",
        metavar="K",
        help="the lens' radial distortion, ssl-vision's k (r_u = r_d (1 + k r_d^2), from -1 "
        "to 2; with --fov, default 0; with --camera, in place of the catalogue's)",
    )
    c.add_argument(
        "--orientation",
        metavar="PITCH,YAW,ROLL",
        help="orientation of the optimised cameras in degrees (default the venue's; "
        "0,0,0 is straight down with the image width along x). The solver also chooses "
        "which way each sensor lies, as given or a quarter turn on, unless "
        "--keep-orientation",
    )
    c.add_argument(
        "--keep-orientation",
        action="store_true",
        default=None,
        help="the free cameras keep the orientation given (the solver does not turn a "
        "sensor a quarter; with --optimize-orientation, it starts every restart from it)",
    )
    c.add_argument(
        "--coverage",
        type=int,
        default=None,
        metavar="K",
        help="required overlap: every point of the required area seen by K cameras (default 1)",
    )
    c.add_argument(
        "--coverage-area",
        metavar="AREA",
        help="where coverage is required, whatever the robot distribution: playing (the "
        "playing area, the default), raster (the whole raster area, margins included) or "
        "XMIN,XMAX,YMIN,YMAX in mm",
    )
    c.add_argument(
        "--coverage-margin",
        type=float,
        default=None,
        metavar="MM",
        help="a camera counts only this far inside its view (default 0): slack for hanging "
        "and aiming it, which the per-camera tolerances then show",
    )
    c.add_argument(
        "--height-range",
        metavar="MIN,MAX",
        help="let the solver choose camera heights in this range (mm)",
    )
    c.add_argument(
        "--truss",
        action="append",
        metavar="x1,y1,x2,y2[,z]",
        help="a truss line cameras may slide on (repeatable; all free cameras hang "
        "on trusses when any is given)",
    )
    c.add_argument(
        "--region",
        action="append",
        metavar="xmin,ymin,xmax,ymax",
        help="a rectangle cameras may hang in (repeatable: their union)",
    )
    c.add_argument(
        "--forbid",
        action="append",
        metavar="xmin,ymin,xmax,ymax",
        help="a rectangle where no camera may hang (repeatable)",
    )
    c.add_argument("--min-spacing", type=float, metavar="MM", help="least distance between cameras")
    c.add_argument(
        "--snap",
        type=float,
        metavar="MM",
        help="snap the result to a mounting grid and score it again",
    )
    a = p.add_argument_group("where the cameras look, and failures")
    a.add_argument(
        "--optimize-orientation",
        action="store_true",
        help="optimise each free camera's pitch and yaw with its position (from the "
        "--orientation or the plan's; cameras need a lens)",
    )
    a.add_argument(
        "--optimize-roll",
        action="store_true",
        help="with --optimize-orientation: the roll too (within the pitch range)",
    )
    a.add_argument(
        "--pitch-range",
        metavar="MIN,MAX",
        help="with --optimize-orientation: pitch (and roll) limits in degrees (default -35,35)",
    )
    a.add_argument(
        "--yaw-range",
        metavar="MIN,MAX",
        help="with --optimize-orientation: yaw limits in degrees (default: free)",
    )
    if not sweep:
        a.add_argument(
            "--robust",
            choices=["n-1", "worst", "off"],
            help="count single camera failures: minimise the mean (n-1) or the largest "
            "(worst) of the objective over the intact layout and each layout with one "
            "camera removed; off: the plan's setting cleared",
        )
    s = p.add_argument_group("ssl-vision's calibration")
    s.add_argument(
        "--require-calibration",
        action="store_true",
        default=None,
        help='every camera must be "ok" to calibrate in ssl-vision (its tile\'s corners in '
        "the image, field lines along and across the field, 4 intersections): held as "
        "coverage is, the restarts' layouts ranked by it; a result that misses it says so "
        "(exit status 3)",
    )
    s.add_argument(
        "--min-seam",
        type=float,
        metavar="MM",
        help="the least overlap of neighbouring cameras across their tiles' edge, at "
        "robot-top height (mm): held as --require-calibration is",
    )
    p.add_argument(
        "--allow-violations",
        action="store_true",
        help='write a result that breaks a mounting constraint (marked "feasible": false)',
    )


def add_jobs_arg(p: argparse.ArgumentParser) -> None:
    """--jobs of the commands that read several logs."""
    p.add_argument(
        "--jobs",
        type=int,
        default=None,
        metavar="N",
        help="read this many logs at once, each in a process (default: the machine's cores)",
    )


def add_cache_arg(p: argparse.ArgumentParser) -> None:
    """--no-cache of the commands that sample logs."""
    p.add_argument(
        "--no-cache",
        action="store_true",
        help="read every log again, without the samples kept in "
        "$XDG_CACHE_HOME/camplan/samples/, and keep none",
    )


def _gui_command(sub: argparse._SubParsersAction) -> None:
    g = sub.add_parser(
        "gui",
        help="open the window (also what plain `camplan` does)",
        description="Open camplan's window. With --screenshot, render it offscreen as it "
        "would appear and write a PNG instead.",
    )
    g.add_argument("--screenshot", metavar="PATH", help="write a PNG of the window and exit")
    g.add_argument("--layout", metavar="FILE", help="open this layout JSON")
    g.add_argument("--distribution", metavar="FILE", help="use this distribution (.npz)")
    g.add_argument("--preset", choices=sorted(PRESETS), help="start on this field preset")
    g.add_argument(
        "--optimize",
        type=int,
        metavar="N",
        help="with --save or --screenshot: optimise N cameras in the window first "
        "(through its Optimise button's handler and worker)",
    )
    g.add_argument("--seed", type=int, help="with --optimize or --sweep: the solver's seed")
    g.add_argument("--restarts", type=int, help="with --optimize or --sweep: random starts")
    g.add_argument(
        "--sweep", metavar="A-B", help="with --save: run the camera-count sweep in the window"
    )
    g.add_argument("--apply", type=int, metavar="N", help="with --sweep: apply the layout of N")
    g.add_argument(
        "--save",
        metavar="OUT.json",
        help="run headless: do what --optimize/--sweep say, then write what File > Save writes",
    )
    g.add_argument(
        "--size",
        default="1500x950",
        metavar="WxH",
        help="window size for --screenshot (default 1500x950)",
    )
    g.add_argument(
        "--layer",
        choices=["distribution", "risk", "coverage", "pixels", "calibration"],
        default="distribution",
        help="what the field view shows first (default distribution)",
    )
    g.set_defaults(func=None, gui=True)


def _sheet_command(sub: argparse._SubParsersAction) -> None:
    sh = sub.add_parser(
        "sheet",
        help="the crew sheet of a plan: PDF (vector, selectable text) or PNG",
        description="Draw what the crew hangs: per camera its position (z: the lens' optical "
        "centre above the floor), lens, pitch/yaw/roll in words, aim point, truss and distance "
        "along it, offsets from the field lines; the plan with the field, goals, origin, axes, "
        "scale, trusses, zones, footprints and aim points; the coverage and pixel summary. "
        "Cameras that do not fit continue on the next pages (PNG: FILE-2.png, ...).",
    )
    sh.add_argument("plan", metavar="PLAN.json", help="a plan (layout) file")
    sh.add_argument("--out", required=True, metavar="FILE.pdf|FILE.png", help="the sheet")
    sh.add_argument("--distribution", metavar="FILE.npz", help="score on this distribution")
    sh.add_argument("--uniform", action="store_true", help="score on a uniform distribution")
    sh.add_argument("--title", help="the sheet's title (default: cameras and field)")
    sh.add_argument(
        "--tolerance-loss",
        type=float,
        default=None,
        metavar="SHARE",
        help="how much the objective may rise within each camera's printed tolerance (a "
        "share: default 0.05, 5 %%)",
    )
    sh.set_defaults(func=None, gui=True, front_end="sheet")


def _optimize_command(sub: argparse._SubParsersAction) -> None:
    o = sub.add_parser(
        "optimize",
        help="optimise a camera layout",
        description="Minimise E''' over the camera positions (Fletcher-Reeves "
        "conjugate gradient from several random starts).",
    )
    add_scenario_args(o)
    add_solve_args(o)
    o.add_argument(
        "--replay-log",
        action="append",
        metavar="LOG",
        help="second objective: rank the restart layouts by how often the ball "
        "would have been lost in this logged game, and polish the best "
        "(repeatable)",
    )
    o.add_argument(
        "--replay-method",
        choices=("compass", "descent"),
        default=None,
        help="with --replay-log: rank the restarts by replay, then polish the best by "
        "a compass search ('compass', the default) or by the smoothed lost share's "
        "gradient descent ('descent')",
    )
    o.add_argument(
        "--replay-mirror",
        choices=("on", "off"),
        default=None,
        help="with --replay-log: the polish searches on the logs' samples dealt in turn to "
        "the field's four mirror images ('on', the default: a few logs stand better for "
        "games to come), or on the logs as they are ('off'); the shares reported are "
        "always of the logs as they are",
    )
    o.add_argument("--out", metavar="layout.json", help="write the layout JSON")
    o.add_argument("--csv", metavar="layout.csv", help="write the crew's coordinate sheet")
    o.add_argument("--json", action="store_true", help="print the layout as JSON on stdout")
    o.add_argument("--quiet", action="store_true", help="no progress on stderr")
    o.set_defaults(func=_Command("cmd_optimize"))


def _evaluate_command(sub: argparse._SubParsersAction) -> None:
    e = sub.add_parser(
        "evaluate",
        help="score a saved layout or a venue's cameras",
        description="Recompute E''' of a layout file, or of the cameras "
        "that a log's calibration packets describe.",
    )
    e.add_argument("layout", metavar="LAYOUT.json", nargs="?")
    e.add_argument(
        "--cameras-from-log",
        metavar="LOG",
        help="score the venue's cameras (derived_camera_world_tx/ty/tz) of LOG",
    )
    e.add_argument(
        "--cameras-from-ssl-vision",
        metavar="robocup-ssl.xml",
        help="score the venue's cameras as ssl-vision's settings file holds their "
        "calibration (each Thread's Camera Parameters; settings.xml is followed to it)",
    )
    e.add_argument(
        "--preset",
        choices=sorted(PRESETS),
        help="with --cameras-from-log or --cameras-from-ssl-vision: the field (default: the "
        "log's geometry, the file's Field Configuration)",
    )
    e.add_argument(
        "--uncalibrated",
        action="store_true",
        help="with --cameras-from-log or --cameras-from-ssl-vision: also score the cameras "
        "left at ssl-vision's default calibration (never calibrated or never connected: they "
        'are left out otherwise), as it places them, flagged "uncalibrated": true',
    )
    e.add_argument(
        "--camera",
        metavar="NAME",
        help="with --cameras-from-log or --cameras-from-ssl-vision: the catalogue camera "
        "whose image size the venue's cameras have, where the log or file gives none "
        "(default: twice the principal point)",
    )
    e.add_argument(
        "--distribution",
        metavar="FILE.npz",
        help="score on this robot distribution (default: the plan's)",
    )
    e.add_argument(
        "--uniform",
        action="store_true",
        help="score on a uniform distribution instead of the plan's",
    )
    e.add_argument(
        "--failures",
        type=int,
        metavar="K",
        help="score the plan with each camera removed in turn (K = 1: single failures)",
    )
    e.add_argument(
        "--log",
        action="append",
        metavar="LOG",
        help="with --failures: also replay these games against each failure (repeatable)",
    )
    e.add_argument(
        "--tolerance",
        metavar="POS_MM,ANGLE_DEG",
        help="random placement errors (position and height within POS_MM, pitch and yaw "
        "within ANGLE_DEG) and, per camera, the largest errors that keep the coverage",
    )
    e.add_argument(
        "--keep-coverage",
        type=float,
        metavar="SHARE",
        help="with --tolerance: the coverage share (0..1) the per-camera limits keep "
        "(default: the plan's own)",
    )
    e.add_argument(
        "--tolerance-loss",
        type=float,
        default=None,
        metavar="SHARE",
        help="with --tolerance: how much the objective may rise within a camera's limits "
        "(a share: default 0.05, 5 %%)",
    )
    e.add_argument(
        "--draws",
        type=int,
        default=None,
        metavar="N",
        help="with --tolerance: random draws (default 200)",
    )
    e.add_argument(
        "--seed", type=int, default=None, help="with --tolerance: seed of the draws (default 0)"
    )
    e.add_argument("--quiet", action="store_true", help="no progress on stderr")
    e.add_argument("--json", action="store_true", help="print the layout as JSON on stdout")
    e.set_defaults(func=_Command("cmd_evaluate"))


def _sweep_command(sub: argparse._SubParsersAction) -> None:
    s = sub.add_parser(
        "sweep",
        help="optimise for a range of camera counts and fit a exp(-b N)",
        description="Solve for every N and fit E''' = a exp(-b N) by least "
        "squares (the paper's Fig. 12).",
    )
    add_scenario_args(s)
    add_solve_args(s, sweep=True)
    s.add_argument("--out", metavar="sweep.json", help="write the table as JSON")
    s.add_argument("--json", action="store_true", help="print the table as JSON on stdout")
    s.add_argument("--quiet", action="store_true", help="no progress on stderr")
    s.set_defaults(func=_Command("cmd_sweep"))


def _cover_command(sub: argparse._SubParsersAction) -> None:
    cv = sub.add_parser(
        "cover",
        help="smallest field of view with which N straight-down cameras cover the field",
        description="For N straight-down cameras at a height, the smallest horizontal and "
        "vertical field of view that covers the raster area (playing area plus margins) at "
        "ball height, over every tiling of the area into N equal rectangles.",
    )
    cv.add_argument(
        "--preset",
        default=DEFAULT_PRESET,
        choices=sorted(PRESETS),
        help=f"field preset (default {DEFAULT_PRESET})",
    )
    cv.add_argument(
        "--cameras", type=int, required=True, metavar="N", help="number of straight-down cameras"
    )
    cv.add_argument(
        "--height", type=float, required=True, metavar="MM", help="camera height above the floor"
    )
    cv.add_argument(
        "--set",
        action="append",
        metavar="NAME=VALUE",
        default=[],
        help="override a field dimension or model parameter",
    )
    cv.add_argument("--json", action="store_true", help="print one JSON document on stdout")
    cv.set_defaults(func=_Command("cmd_cover"))


def _replay_command(sub: argparse._SubParsersAction) -> None:
    rp = sub.add_parser(
        "replay",
        help="replay logged games against layouts: how often was the ball lost?",
        description="At every sample time of the logs, is the ball visible to some camera "
        "(in its view, and no robot on the straight line from the camera to the top of the "
        "ball)? Reports, per layout, the lost share of running game time, the lost "
        "intervals and each camera's share of sightings.",
    )
    rp.add_argument("layouts", nargs="*", metavar="LAYOUT.json", help="layouts to compare")
    rp.add_argument(
        "--log",
        action="extend",
        nargs="+",
        required=True,
        metavar="LOG",
        help="logged games: --log a.log b.log, or --log a.log --log b.log",
    )
    rp.add_argument(
        "--venue",
        action="store_true",
        help="also replay the venue's own cameras, read from the first log's calibration "
        "(each with its view as calibrated)",
    )
    rp.add_argument(
        "--uncalibrated",
        action="store_true",
        help="with --venue: also the cameras left at ssl-vision's default calibration "
        "(never calibrated: left out otherwise)",
    )
    rp.add_argument(
        "--preset",
        choices=sorted(PRESETS),
        help="field for --venue without layouts (default: the log's geometry, else "
        f"{DEFAULT_PRESET})",
    )
    rp.add_argument(
        "--source",
        default="auto",
        choices=["auto", "vision", "tracker"],
        help="ball and robots from vision or tracker packets (auto: tracker)",
    )
    rp.add_argument(
        "--all-time", action="store_true", help="count all time, not only running game time"
    )
    rp.add_argument(
        "--rate",
        type=float,
        default=60.0,
        metavar="HZ",
        help="sampling rate on the log's clock (default 60: vision's frame rate, fine "
        "enough for 0.2 s dropouts)",
    )
    add_jobs_arg(rp)
    rp.add_argument(
        "--dropout-s",
        type=float,
        default=0.2,
        metavar="S",
        help="a lost interval at least this long is a dropout (default 0.2 s)",
    )
    rp.add_argument(
        "--front-mm",
        type=float,
        default=75.0,
        metavar="MM",
        help="distance from a robot's centre to its flat front (default 75)",
    )
    rp.add_argument(
        "--robot-height",
        action="append",
        metavar="COLOUR=MM",
        help="height of a team's robots where the log gives none: yellow=140, blue=120 "
        "(repeatable; default z_R)",
    )
    rp.add_argument(
        "--uniform",
        action="store_true",
        help="score the plans on a uniform distribution (their own is then not needed)",
    )
    rp.add_argument("--png", metavar="PATH", help="write the first layout's loss map")
    rp.add_argument("--json", action="store_true", help="print one JSON document on stdout")
    rp.add_argument("--quiet", action="store_true", help="no progress bar")
    rp.set_defaults(func=_Command("cmd_replay"))


def _logs_command(sub: argparse._SubParsersAction) -> None:
    lg = sub.add_parser(
        "logs", help="inspect SSL game logs", description="Inspect SSL game logs (.log or .log.gz)."
    )
    lsub = lg.add_subparsers(
        dest="logs_command", metavar="COMMAND", parser_class=_Parser, required=True
    )
    li = lsub.add_parser(
        "info",
        help="what a log holds: messages, teams, cameras, damage",
        description="Summarise SSL logs (.log or .log.gz): duration, messages "
        "by type, cameras, team names with colours and sides, warnings.",
    )
    li.add_argument("logs", nargs="+", metavar="LOG")
    li.add_argument("--json", action="store_true", help="print one JSON document on stdout")
    li.add_argument("--quiet", action="store_true", help="no progress bar")
    add_cache_arg(li)
    li.set_defaults(func=_Command("cmd_logs_info"))


def _distribution_command(sub: argparse._SubParsersAction) -> None:
    d = sub.add_parser(
        "distribution",
        help="build the robot distribution from game logs",
        description="Sample robot positions from logs (or CSV positions "
        "x_mm,y_mm[,weight], or saved grids) into a distribution file.",
    )
    d.add_argument("logs", nargs="+", metavar="LOG")
    d.add_argument(
        "--team",
        default="all",
        help="yellow, blue, all (default) or a team name from the referee messages",
    )
    d.add_argument(
        "--mirror",
        action="store_true",
        help="rotate by 180 degrees whenever a robot's team defends positive x",
    )
    d.add_argument(
        "--source",
        default="auto",
        choices=["auto", "vision", "tracker"],
        help="robot positions from vision or tracker packets (auto: tracker when present)",
    )
    d.add_argument(
        "--all-time", action="store_true", help="count all time, not only running game time"
    )
    add_jobs_arg(d)
    add_cache_arg(d)
    d.add_argument(
        "--rate",
        type=float,
        default=10.0,
        metavar="HZ",
        help="sampling rate on the log's clock (default 10)",
    )
    d.add_argument(
        "--preset",
        default=DEFAULT_PRESET,
        choices=sorted(PRESETS) + ["from-log"],
        help=f"the venue whose raster the distribution lies on (default {DEFAULT_PRESET}; "
        "from-log: the log's geometry)",
    )
    d.add_argument(
        "--grid-step",
        type=float,
        metavar="MM",
        help="raster step (default the venue's, as its plan has it: "
        + _venue_values("grid_step")
        + "; 50 for from-log)",
    )
    d.add_argument(
        "--set",
        action="append",
        metavar="NAME=VALUE",
        default=[],
        help="override a field dimension (repeatable)",
    )
    d.add_argument(
        "--sigma",
        type=float,
        default=0.0,
        metavar="MM",
        help="Gaussian smoothing, sigma in mm (default none)",
    )
    d.add_argument("--out", required=True, metavar="dist.npz", help="distribution file")
    d.add_argument("--png", metavar="dist.png", help="also write a heatmap picture")
    d.add_argument("--csv", metavar="grid.csv", help="also write the grid as CSV")
    d.add_argument("--json", action="store_true", help="print a JSON report on stdout")
    d.add_argument("--quiet", action="store_true", help="no progress bar")
    d.set_defaults(func=_Command("cmd_distribution"))


def _calibration_command(sub: argparse._SubParsersAction) -> None:
    c = sub.add_parser(
        "calibration",
        help="ssl-vision's calibration of a plan: ids, tiles, what each camera can be "
        "calibrated on, the seams; its settings file (robocup-ssl.xml)",
        description="Say what ssl-vision will make of a plan's cameras: each camera's "
        "ssl-vision id and tile, its four control points (the tile's corners) where it sees "
        "them, the field lines it can be calibrated on, its verdict (ok, weak, fails), the tz "
        "to type in, and the seams between neighbouring tiles. --out writes ssl-vision's "
        "settings file with each camera's exact parameters, so that the calibration starts "
        "from the answer. Exit status 2 for a plan ssl-vision cannot take (a count other "
        "than 1, 2, 4, 6, 8; a camera without a lens; tz over 6500 mm), 3 when the plan "
        "requires calibration or a seam it misses.",
    )
    c.add_argument("plan", metavar="PLAN.json", help="a plan (layout) file")
    c.add_argument(
        "--out",
        metavar="robocup-ssl.xml",
        help="write ssl-vision's settings file (its Field Configuration, and per camera a "
        "Thread with its Camera Parameters and control points)",
    )
    c.add_argument(
        "--into",
        metavar="VENUE.xml",
        help="with --out: write the plan's cameras into (a copy of) the venue's own settings "
        "file, keeping everything else it holds (colour thresholds, capture, plugins)",
    )
    c.add_argument("--json", action="store_true", help="print the calibration as JSON")
    c.set_defaults(func=_Command("cmd_calibration"))


#: The commands, in the order of the help, each with what adds its parser.
COMMANDS = {
    "gui": _gui_command,
    "sheet": _sheet_command,
    "optimize": _optimize_command,
    "evaluate": _evaluate_command,
    "calibration": _calibration_command,
    "sweep": _sweep_command,
    "cover": _cover_command,
    "replay": _replay_command,
    "logs": _logs_command,
    "distribution": _distribution_command,
}


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser of ``camplan``; with ``command`` (a key of :data:`COMMANDS`), of that
    command only: ``camplan COMMAND ...`` parses the same with either, and the parser of
    one command is built in a fraction of the time (start-up: issue 27)."""
    p = _Parser(
        prog="camplan",
        description="Plan where to hang the overhead vision cameras of "
        "a RoboCup SSL field so that robots hide the ball as rarely as possible "
        "(minimum-risk layout, Narita, Murakami, Naruse).",
        epilog="Without a command, camplan opens its window. Lengths are in mm, angles in "
        "degrees, coordinates in the SSL-Vision convention (origin at the field centre, x "
        "along the length). Exit status: 0 done, 2 bad input (one line on stderr), 130 "
        "interrupted (optimize keeps the best layout so far). `camplan COMMAND --help` "
        "describes each command.",
    )
    p.add_argument("--version", action="version", version=f"camplan {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, add in COMMANDS.items():
        if command is None or name == command:
            add(sub)
    return p
