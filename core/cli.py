"""The ``camplan`` command line.

Bad input exits with status 2 and one line on stderr naming what is wrong;
progress goes to stderr; ``--json`` prints exactly one JSON document on stdout.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import re
import sys
import time

import numpy as np

from camplan.core._version import __version__
from camplan.core.distribution import Distribution, grid_csv
from camplan.core.errors import CamplanError
from camplan.core.field import PRESETS
from camplan.core.layout import Layout
from camplan.core.scenario import Scenario
from camplan.core.solver import DEFAULT_RESTARTS, Progress

EXIT_BAD_INPUT = 2


class UsageError(CamplanError):
    """Command-line input that argparse accepted but that makes no sense."""


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        # Values like "-2000,1000,2000,1000" (--truss, --fix) are numbers, not options.
        self._negative_number_matcher = re.compile(r"^-\.?\d[\d.eE+,-]*$")

    def error(self, message):  # one line, status 2, like every other bad input
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


# -- argument parsing helpers ---------------------------------------------------------------
def _floats(text: str, name: str, counts: tuple[int, ...]) -> list[float]:
    parts = [p.strip() for p in text.split(",")]
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        raise UsageError(
            f"{name} {text!r}: expected {' or '.join(map(str, counts))} comma-separated numbers"
        ) from None
    if len(vals) not in counts or not all(math.isfinite(v) for v in vals):
        raise UsageError(
            f"{name} {text!r}: expected {' or '.join(map(str, counts))} "
            "comma-separated finite numbers"
        )
    return vals


def parse_counts(text: str) -> list[int]:
    """'2-9' -> [2, ..., 9]; '2,4,6' -> [2, 4, 6]; '5' -> [5]."""
    out: list[int] = []
    try:
        for part in text.split(","):
            if "-" in part.strip()[1:]:
                lo, hi = part.split("-", 1)
                lo_i, hi_i = int(lo), int(hi)
                if hi_i < lo_i:
                    raise ValueError
                out.extend(range(lo_i, hi_i + 1))
            else:
                out.append(int(part))
    except ValueError:
        raise UsageError(
            f"--cameras {text!r}: expected a count, a range like 2-9 or a list like 2,4,6"
        ) from None
    return out


def _settings(pairs: list[str]) -> dict:
    out = {}
    for pair in pairs or []:
        if "=" not in pair:
            raise UsageError(f"--set {pair!r}: expected NAME=VALUE")
        k, v = pair.split("=", 1)
        k = k.strip().replace("-", "_")
        try:
            out[k] = float(v)
        except ValueError:
            if v.strip().lower() in ("true", "false"):
                out[k] = v.strip().lower() == "true"
            else:
                raise UsageError(f"--set {pair!r}: {v!r} is not a number") from None
    return out


def _add_scenario_args(p: argparse.ArgumentParser) -> None:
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
        help="field preset (default f180-2006, the paper's field)",
    )
    g.add_argument(
        "--height", type=float, metavar="MM", help="camera height z_C in mm (default 4000)"
    )
    g.add_argument("--grid-step", type=float, metavar="MM", help="raster step in mm (default 50)")
    g.add_argument(
        "--distribution",
        metavar="FILE.npz",
        help="robot distribution (default uniform, or the plan's); its raster is used",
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


def _plan(args, err, with_mounting: bool = True):
    """The plan the options describe: ``--plan``'s, with every option given applied.

    Returns (plan, the optic for cameras the solver adds, or None for the plan's own).
    """
    from camplan.core import usecases
    from camplan.core.plan import Plan
    from camplan.core.views import Optic

    if args.uniform and args.distribution:
        raise UsageError("give either --distribution FILE or --uniform, not both")
    dist = Distribution.load(args.distribution) if args.distribution else None
    base = None
    if args.plan:
        lay = Layout.load(args.plan, distribution=dist, uniform=args.uniform)
        for w in lay.extra.get("warnings", []):
            err.write(f"camplan: warning: {w}\n")
        base = lay.plan
    settings = _settings(args.set)
    if args.height is not None:
        settings["camera_height"] = args.height
    grid_step = args.grid_step
    if grid_step is not None and dist is not None and abs(grid_step - dist.raster.step) > 1e-9:
        err.write(
            f"camplan: warning: --grid-step {grid_step:g} ignored: the "
            f"distribution's raster step is {dist.raster.step:g} mm\n"
        )
        grid_step = None
    kw: dict = {}
    if base is None:
        base = Plan(Scenario.from_preset(args.preset or "f180-2006", grid_step=grid_step or 50.0))
        grid_step = None
    elif args.preset:
        kw["preset"] = args.preset
    if dist is not None:
        kw.update(distribution=dist, distribution_file=args.distribution)
    elif args.uniform:
        kw["distribution"] = None
    new_optic = None
    if with_mounting:
        lens, orientation = _lens_and_orientation(args)
        if lens is not usecases.KEEP:
            kw["lens"] = lens
        if orientation is not None:
            kw["orientation"] = orientation
        kw.update(_constraint_changes(args))
        if lens is not usecases.KEEP or orientation is not None:
            shared = base.shared_optic() if base.n_cameras else Optic()
            new_optic = usecases.optic_with(shared, lens, orientation)
    if args.fix is not None:
        kw["fixed_cameras"] = _fixed(args)
    plan = usecases.revise(
        base,
        settings=settings,
        grid_step=grid_step,
        seed=args.seed,
        restarts=args.restarts,
        **kw,
    )
    return plan, new_optic


def _fixed(args) -> list[list[float]]:
    return [_floats(f, "--fix", (2, 3)) for f in args.fix or []]


# -- output ---------------------------------------------------------------------------------
def _layout_text(layout: Layout) -> str:
    lines = [
        f"E''' = {layout.value:.4f} mm  ({len(layout.ids)} cameras, "
        f"{layout.scenario.field.name}, distribution {layout.scenario.distribution.source})",
        f"{'camera':>6} {'x_mm':>9} {'y_mm':>9} {'z_mm':>8}  fixed",
    ]
    for cid, c, f in zip(layout.ids, layout.cameras, layout.fixed):
        lines.append(f"{cid:>6} {c[0]:9.1f} {c[1]:9.1f} {c[2]:8.1f}  {'yes' if f else ''}")
    rep = layout.report
    if any(o.lens is not None for o in layout.optics):
        cov = rep.coverage_dict()
        lines.append(
            f"coverage: {100 * cov['share']:.1f} % of the playing area seen by at "
            f"least {cov['k']} camera(s); {cov['hole_count']} raster points short"
        )
        if cov["hole_extent"]:
            x0, x1, y0, y1 = cov["hole_extent"]
            lines.append(
                f"holes: {cov['hole_count']} raster points of the playing area are seen by "
                f"fewer than {cov['k']} camera(s), within x {x0:g}..{x1:g} and y {y0:g}..{y1:g} "
                "mm (listed in the layout's coverage.holes)"
            )
        px = rep.pixels_dict()
        if px["worst_mm_per_px"] is not None:
            flag = "  BELOW THE THRESHOLD" if px["below_threshold"] else ""
            lines.append(
                f"pixels: worst {px['worst_mm_per_px']:.2f} mm/px, the ball is at least "
                f"{px['min_ball_px']:.1f} px across (threshold "
                f"{px['threshold_px']:g} px){flag}"
            )
    for a in (layout.solver or {}).get("active_constraints", []):
        lines.append(f"active: {a}")
    for v in (layout.solver or {}).get("violations", []):
        lines.append(f"NOT MET: {v}")
    sn = (layout.solver or {}).get("snapped")
    if sn:
        lines.append(
            f"snapped to a {sn['grid_mm']:g} mm grid: objective "
            f"{sn['objective_before']:.4f} -> {sn['objective_after']:.4f} mm"
        )
    for w in layout.extra.get("warnings", []):
        lines.append(f"warning: {w}")
    return "\n".join(lines) + "\n"


def _lens_and_orientation(args):
    """The lens (KEEP when no lens option is given) and orientation (None) the options name."""
    from camplan.core.camera import Lens, Orientation, lens_by_name
    from camplan.core.usecases import KEEP

    lens = KEEP
    if args.camera and (args.fov or args.resolution):
        raise UsageError("give either --camera NAME or --fov H,V [--resolution W,H]")
    if args.camera:
        lens = lens_by_name(args.camera)
    elif args.fov:
        h, v = _floats(args.fov, "--fov", (2,))
        res = (1920, 1200)
        if args.resolution:
            w_, h_ = _floats(args.resolution, "--resolution", (2,))
            res = (int(w_), int(h_))
        lens = Lens(h, v, res)
    elif args.resolution:
        raise UsageError("--resolution needs --fov")
    ori = None
    if args.orientation:
        ori = Orientation(*_floats(args.orientation, "--orientation", (3,)))
    return lens, ori


def _constraint_changes(args) -> dict:
    """The mounting options given, as changes to the plan's constraints."""
    from camplan.core.constraints import Truss, Zone

    out: dict = {}
    if args.truss is not None:
        out["trusses"] = [Truss.parse(_floats(t, "--truss", (4, 5))) for t in args.truss]
    if args.region is not None:
        out["regions"] = [Zone.parse(_floats(r, "--region", (4,))) for r in args.region]
    if args.forbid is not None:
        out["forbidden"] = [Zone.parse(_floats(r, "--forbid", (4,))) for r in args.forbid]
    if args.min_spacing is not None:
        out["min_spacing"] = args.min_spacing
    if args.snap is not None:
        out["snap"] = args.snap
    if args.height_range is not None:
        out["height_range"] = tuple(_floats(args.height_range, "--height-range", (2,)))
    if args.coverage is not None:
        out["coverage"] = args.coverage
    return out


class _ProgressPrinter:
    """Progress on stderr: one refreshed line on a terminal, one line per restart otherwise."""

    def __init__(self, stream, quiet: bool, label: str = ""):
        self.stream = stream
        self.quiet = quiet
        self.tty = hasattr(stream, "isatty") and stream.isatty()
        self.last = 0.0
        self.label = label
        self.restart = -1

    def __call__(self, p: Progress, prefix: str = "") -> None:
        if self.quiet:
            return
        text = (
            f"{prefix}restart {p.restart + 1}/{p.restarts}  iteration {p.iteration:4d}  "
            f"E''' {p.value:.4f}  best {p.best_value:.4f} mm"
        )
        if self.tty:
            now = time.monotonic()
            if now - self.last > 0.1:
                self.stream.write("\r" + text + "\033[K")
                self.stream.flush()
                self.last = now
        elif p.restart != self.restart and self.restart >= 0:
            self.stream.write(
                f"{prefix}restart {self.restart + 1} done, best so far {p.best_value:.4f} mm\n"
            )
        self.restart = p.restart

    def done(self, text: str) -> None:
        if self.quiet:
            return
        if self.tty:
            self.stream.write("\r\033[K")
        self.stream.write(text + "\n")
        self.stream.flush()


def _drive(gen, on_progress):
    """Run a solver generator; Ctrl-C ends it early with the best result so far."""
    try:
        while True:
            p = next(gen)
            on_progress(p)
    except StopIteration as stop:
        return stop.value, False
    except KeyboardInterrupt:
        return None, True


# -- commands -------------------------------------------------------------------------------
def cmd_optimize(args, out, err) -> int:
    import threading

    from camplan.core import usecases

    plan, new_optic = _plan(args, err)
    n = args.cameras if args.cameras is not None else plan.n_cameras
    if args.cameras is None and not n:
        raise UsageError("optimize needs --cameras N (or a --plan that has cameras)")
    n_fixed = int(plan.fixed.sum())
    if n < n_fixed:
        raise UsageError(f"--cameras {n}: fewer than the {n_fixed} --fix or plan fixed cameras")
    printer = _ProgressPrinter(err, args.quiet or False)
    cancel = threading.Event()
    gen = usecases.solve_steps(plan, n, new_optic=new_optic, cancel=cancel)
    solved, interrupted = _drive(gen, printer)
    if interrupted:
        # Keep the best layout found so far: let the generator return it.
        cancel.set()
        try:
            while True:
                next(gen)
        except StopIteration as stop:
            solved = stop.value
    result, layout = solved.result, solved.layout
    if args.replay_log:
        from camplan.core.replay import rank_and_polish

        sc = plan.scenario
        data = _replay_data(args.replay_log, args, err, sc.model.z_R)
        choice = rank_and_polish(sc, result, data, layout.optics, plan.constraints)
        printer.done(
            f"replay: lost share {100 * choice.before['lost_share']:.2f} % for the "
            f"best E''', {100 * choice.lost_share:.2f} % after ranking "
            f"{len(choice.ranked)} restart layouts and polishing "
            f"({choice.polish['evaluations']} replays)"
        )
        solver = dict(layout.solver or {})
        solver["replay"] = {
            "logs": [str(p) for p in args.replay_log],
            "lost_share": choice.lost_share,
            "before": choice.before,
            "ranked": choice.ranked,
            "polish": choice.polish,
        }
        layout = Layout.of(
            layout.plan.replace(cameras=choice.cameras), value=choice.value, solver=solver
        )
    printer.done(
        f"{result.restarts} restart(s), {result.iterations} iterations in "
        f"{result.elapsed_s:.2f} s"
        + ("; interrupted, best so far kept" if result.cancelled else "")
    )
    if not layout.feasible and not args.allow_violations:
        out.write(_layout_text(layout))
        raise UsageError(
            f"the result breaks {len(layout.violations)} mounting constraint(s) "
            f"({layout.violations[0]}); nothing written (--allow-violations writes it, "
            'marked "feasible": false)'
        )
    _write_outputs(layout, args, out)
    return 130 if interrupted else 0


def _write_outputs(layout: Layout, args, out) -> None:
    if getattr(args, "out", None):
        layout.save(args.out)
    if getattr(args, "csv", None):
        layout.save_csv(args.csv)
    if args.json:
        out.write(layout.to_json())
    else:
        out.write(_layout_text(layout))


def cmd_evaluate(args, out, err) -> int:
    dist = Distribution.load(args.distribution) if args.distribution else None
    if args.cameras_from_log:
        if args.layout:
            raise UsageError("give either LAYOUT.json or --cameras-from-log, not both")
        layout = _layout_from_log(args, dist, err)
    elif not args.layout:
        raise UsageError("evaluate needs LAYOUT.json or --cameras-from-log LOG")
    else:
        if args.uniform and dist is not None:
            raise UsageError("give either --distribution FILE or --uniform, not both")
        layout = Layout.load(args.layout, distribution=dist, uniform=args.uniform)
    for w in layout.extra.get("warnings", []):
        err.write(f"camplan: warning: {w}\n")
    if args.json:
        out.write(layout.to_json())
    else:
        out.write(_layout_text(layout))
    return 0


def _layout_from_log(args, dist, err) -> Layout:
    """The venue's own cameras, from the calibration packets of a log."""
    from camplan.core import occupancy

    log = args.cameras_from_log
    found = occupancy.scan_geometry(log)
    if not found.calibrations:
        raise UsageError(
            f"{log}: the log has no camera calibration with "
            "derived_camera_world_tx/ty/tz: no cameras to score"
        )
    log_field = occupancy.field_from_geometry(found.field_size)
    if args.preset:
        sc = Scenario.from_preset(args.preset, distribution=dist)
        if log_field is not None:
            for d in occupancy.compare_fields(found.field_size, sc.field):
                err.write(f"camplan: warning: {log}: {d}\n")
    elif log_field is not None:
        from camplan.core.model import Model, Raster

        raster = dist.raster if dist is not None else Raster(*log_field.area)
        sc = Scenario(log_field, Model(), raster, dist)
    else:
        sc = Scenario.from_preset("f180-2006", distribution=dist)
        err.write(f"camplan: warning: {log}: no field geometry in the log; using f180-2006\n")
    ids = sorted(found.calibrations)
    cams = [found.calibrations[i] for i in ids]
    for cid, (_, _, z) in zip(ids, cams):
        if not z > sc.model.z_R:
            raise UsageError(
                f"{log}: camera {cid} has derived_camera_world_tz = {z:g} mm, "
                f"not above the robots (z_R = {sc.model.z_R:g} mm)"
            )
    for w in found.warnings:
        err.write(f"camplan: warning: {w}\n")
    return Layout(sc, np.array(cams, dtype=float), ids=ids, extra={"cameras_from_log": str(log)})


def _read_with_progress(gen, err, quiet):
    """Drive a reading generator, drawing a progress bar on stderr; returns its result."""
    tty = hasattr(err, "isatty") and err.isatty()
    last = 0.0
    shown = None
    while True:
        try:
            p = next(gen)
        except StopIteration as stop:
            if tty and not quiet:
                err.write("\r\033[K")
            return stop.value
        if quiet:
            continue
        frac = p.bytes_read / p.total_bytes if p.total_bytes else 1.0
        if tty:
            now = time.monotonic()
            if now - last > 0.1:
                bar = "#" * int(30 * frac)
                err.write(
                    f"\r[{bar:<30}] {100 * frac:5.1f} %  {p.path} ({p.index + 1}/"
                    f"{p.files}, {p.messages} messages)\033[K"
                )
                err.flush()
                last = now
        elif frac >= 1.0 and shown != p.path:
            err.write(f"read {p.path}: {p.messages} messages\n")
            shown = p.path


def cmd_logs_info(args, out, err) -> int:
    from camplan.core import occupancy

    summaries = []
    for i, path in enumerate(args.logs):
        occ = _read_with_progress(
            occupancy.read_log_steps(path, None, index=i, files=len(args.logs)), err, args.quiet
        )
        summaries.append(occ.summary.to_dict())
    doc = occupancy.combine_summaries(summaries)
    if args.json:
        out.write(json.dumps(doc, indent=2) + "\n")
    else:
        out.write(occupancy.summary_text(doc))
    return 0


def cmd_distribution(args, out, err) -> int:
    from camplan.core import occupancy
    from camplan.core.png import write_heatmap

    opts = occupancy.OccupancyOptions(
        team=args.team,
        mirror=args.mirror,
        source=args.source,
        running_only=not args.all_time,
        rate_hz=args.rate,
    )
    kwargs = {} if args.grid_step is None else {"grid_step": args.grid_step}
    if args.preset == "from-log":
        found = occupancy.scan_geometry(args.logs[0])
        fld = occupancy.field_from_geometry(found.field_size)
        if fld is None:
            raise UsageError(
                f"{args.logs[0]}: --preset from-log, but the log has no field geometry"
            )
        from camplan.core.model import Raster

        raster = Raster(*fld.area, step=kwargs.get("grid_step", 50.0))
    else:
        sc = Scenario.from_preset(args.preset, **kwargs, **_settings(args.set))
        raster = sc.raster
        fld = sc.field
    result = _read_with_progress(
        occupancy.distribution_steps(args.logs, raster, opts, sigma_mm=args.sigma), err, args.quiet
    )
    if args.preset != "from-log":
        diffs = occupancy.compare_fields(result.field_size, fld)
        if diffs:
            result.warnings.append(
                f"the log's field differs from preset {args.preset}: " + "; ".join(diffs)
            )
    dist = result.distribution
    dist.meta["warnings"] = result.warnings
    dist.meta["field"] = fld.to_dict()
    dist.save(args.out)
    if args.png:
        write_heatmap(args.png, dist.p)
    if args.csv:
        from camplan.core._io import atomic_write_text

        atomic_write_text(args.csv, grid_csv(dist))
    for w in result.warnings:
        err.write(f"camplan: warning: {w}\n")
    doc = {
        "out": args.out,
        "shape": list(dist.p.shape),
        "sha256": dist.sha256,
        "samples": int(dist.counts.sum()),
        **{k: dist.meta[k] for k in ("sources", "team", "options", "warnings")},
    }
    if args.json:
        out.write(json.dumps(doc, indent=2) + "\n")
    else:
        out.write(
            f"wrote {args.out}: {dist.p.shape[0]} x {dist.p.shape[1]} raster, "
            f"{int(dist.counts.sum())} robot samples from {len(args.logs)} input(s)\n"
        )
    return 0


def _replay_data(logs, args, err, z_R):
    from camplan.core.occupancy import OccupancyOptions
    from camplan.core.replay import replay_steps

    opts = OccupancyOptions(
        source=getattr(args, "source", "auto"),
        running_only=not getattr(args, "all_time", False),
        rate_hz=getattr(args, "rate", 10.0),
    )
    data = _read_with_progress(
        replay_steps(logs, opts, z_R=z_R), err, getattr(args, "quiet", False)
    )
    for w in data.warnings:
        err.write(f"camplan: warning: {w}\n")
    return data


def cmd_replay(args, out, err) -> int:
    from camplan.core import occupancy
    from camplan.core.replay import replay, venue_cameras

    if not args.layouts and not args.venue:
        raise UsageError("replay needs LAYOUT.json files, or --venue")
    layouts = [(str(p), Layout.load(p, uniform=args.uniform)) for p in args.layouts]
    sc = layouts[0][1].scenario if layouts else Scenario.from_preset(args.preset or "f180-2006")
    data = _replay_data(args.log, args, err, sc.model.z_R)
    entries = [
        (name, lay.scenario, lay.cameras, lay.optics, lay.ids, lay.value) for name, lay in layouts
    ]
    if args.venue:
        scan = occupancy.scan_geometry(args.log[0])
        if not scan.calibrations:
            raise UsageError(f"{args.log[0]}: --venue, but the log has no camera calibration")
        ids, cams, optics = venue_cameras(scan)
        vlay = Layout(sc, cams, ids=ids, optics=optics)
        entries.append((f"venue cameras of {args.log[0]}", sc, cams, optics, ids, vlay.value))
    rows = []
    for name, lsc, cams, optics, ids, value in entries:
        r = replay(lsc, cams, optics, data, name=name, ids=ids)
        d = r.to_dict()
        d["objective"] = {"name": "E'''", "value": value, "unit": "mm"}
        rows.append((d, r))
    doc = {
        "layouts": [d for d, _ in rows],
        "logs": data.paths,
        "sources": data.sources,
        "samples": data.samples,
        "period_s": data.period_s,
        "counted_samples": rows[0][1].counted_samples if rows else 0,
        "warnings": data.warnings,
    }
    if args.png and rows:
        from camplan.core.png import write_heatmap

        write_heatmap(args.png, rows[0][1].loss_map)
    if args.json:
        out.write(json.dumps(doc, indent=2) + "\n")
    else:
        out.write(
            f"{data.samples} sample times ({data.period_s:g} s apart) from "
            f"{len(data.paths)} log(s); {doc['counted_samples']} in running time with "
            "the ball's position known\n"
        )
        for d, _ in rows:
            out.write(
                f"{d['name']}: ball lost {100 * d['lost_share']:.2f} % of the time, "
                f"{d['lost_intervals']} interval(s), longest {d['longest_lost_s']:.1f} s; "
                f"E''' {d['objective']['value']:.4f} mm\n"
            )
            out.write(
                "  sightings per camera: "
                + ", ".join(f"{c['id']}: {100 * c['share']:.0f} %" for c in d["cameras"])
                + "\n"
            )
    return 0


def cmd_cover(args, out, err) -> int:
    from camplan.core.views import min_fov_tiling

    sc = Scenario.from_preset(args.preset, **_settings(args.set))
    xmin, xmax, ymin, ymax = sc.raster.xmin, sc.raster.xmax, sc.raster.ymin, sc.raster.ymax
    if args.cameras < 1:
        raise UsageError("--cameras must be at least 1")
    height = args.height
    if height is None or not height > sc.model.r_B:
        raise UsageError(f"--height must be above the ball (r_B = {sc.model.r_B:g} mm)")
    tilings = min_fov_tiling(xmax - xmin, ymax - ymin, args.cameras, height, sc.model.r_B)
    best = tilings[0]
    doc = {
        "preset": sc.field.name,
        "cameras": args.cameras,
        "height_mm": height,
        "area_mm": [xmin, xmax, ymin, ymax],
        "plane_mm": sc.model.r_B,
        "hfov_deg": round(best["hfov_deg"], 3),
        "vfov_deg": round(best["vfov_deg"], 3),
        "tiling": [best["cols"], best["rows"]],
        "positions": [
            [round(x + (xmin + xmax) / 2, 1), round(y + (ymin + ymax) / 2, 1)]
            for x, y in best["cameras"]
        ],
        "tilings": [
            {
                "cols": t["cols"],
                "rows": t["rows"],
                "hfov_deg": round(t["hfov_deg"], 3),
                "vfov_deg": round(t["vfov_deg"], 3),
            }
            for t in tilings
        ],
    }
    if args.json:
        out.write(json.dumps(doc, indent=2) + "\n")
    else:
        out.write(
            f"{args.cameras} straight-down camera(s) at {height:g} mm cover the "
            f"{xmax - xmin:g} x {ymax - ymin:g} mm raster area of {sc.field.name} "
            f"(at ball height) with at least\n  hfov {best['hfov_deg']:.2f} deg x vfov "
            f"{best['vfov_deg']:.2f} deg, tiled {best['cols']} x {best['rows']} "
            "(x by y); yaw 90 deg swaps the two angles\n"
        )
        for t in tilings[1:]:
            out.write(
                f"  or tiled {t['cols']} x {t['rows']}: {t['hfov_deg']:.2f} x "
                f"{t['vfov_deg']:.2f} deg\n"
            )
    return 0


def cmd_sweep(args, out, err) -> int:
    from camplan.core import usecases

    plan, new_optic = _plan(args, err)
    if not args.cameras:
        raise UsageError("sweep needs --cameras RANGE, e.g. 2-9")
    ns = parse_counts(args.cameras)
    printer = _ProgressPrinter(err, args.quiet or False)
    gen = usecases.sweep_steps(plan, ns, new_optic=new_optic)
    swept, interrupted = _drive(gen, lambda sp: printer(sp.progress, prefix=f"N={sp.n}: "))
    if interrupted:
        raise UsageError("sweep interrupted before it finished; nothing written")
    table = swept.table
    doc = table.to_dict()
    doc.update(
        {
            "preset": plan.scenario.field.name,
            "distribution": plan.scenario.distribution.describe(),
            "seed": swept.options.seed,
            "restarts": swept.options.restarts,
        }
    )
    printer.done(f"swept N = {ns[0]}..{ns[-1]}")
    if args.out:
        from camplan.core._io import atomic_write_text

        atomic_write_text(args.out, json.dumps(doc, indent=2) + "\n")
    if args.json:
        out.write(json.dumps(doc, indent=2, allow_nan=False) + "\n")
    else:
        out.write(f"{'N':>3} {'E_mm':>9} {'time_s':>7}\n")
        for r in table.rows:
            out.write(f"{r.n:>3} {r.value:9.4f} {r.result.elapsed_s:7.2f}\n")
        if np.isfinite(table.a):
            out.write(f"fit: E''' = {table.a:.4f} exp(-{table.b:.4f} N)\n")
    return 0


def _add_solve_args(p: argparse.ArgumentParser, sweep: bool = False) -> None:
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
        help="a camera/lens pair of the catalogue (resources/cameras.json) for every camera",
    )
    c.add_argument("--fov", metavar="H,V", help="lens field of view in degrees (full angles)")
    c.add_argument("--resolution", metavar="W,H", help="image size in pixels (with --fov)")
    c.add_argument(
        "--orientation",
        metavar="PITCH,YAW,ROLL",
        help="orientation of the optimised cameras in degrees (default 0,0,0: "
        "straight down, image width along x)",
    )
    c.add_argument(
        "--coverage",
        type=int,
        default=None,
        metavar="K",
        help="required overlap: every point of the playing area seen by K cameras (default 1)",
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
    p.add_argument(
        "--allow-violations",
        action="store_true",
        help='write a result that breaks a mounting constraint (marked "feasible": false)',
    )


def build_parser() -> argparse.ArgumentParser:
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
        choices=["distribution", "risk"],
        default="distribution",
        help="what the field view shows first (default distribution)",
    )
    g.set_defaults(func=None, gui=True)

    o = sub.add_parser(
        "optimize",
        help="optimise a camera layout",
        description="Minimise E''' over the camera positions (Fletcher-Reeves "
        "conjugate gradient from several random starts).",
    )
    _add_scenario_args(o)
    _add_solve_args(o)
    o.add_argument(
        "--replay-log",
        action="append",
        metavar="LOG",
        help="second objective: rank the restart layouts by how often the ball "
        "would have been lost in this logged game, and polish the best "
        "(repeatable)",
    )
    o.add_argument("--out", metavar="layout.json", help="write the layout JSON")
    o.add_argument("--csv", metavar="layout.csv", help="write the crew's coordinate sheet")
    o.add_argument("--json", action="store_true", help="print the layout as JSON on stdout")
    o.add_argument("--quiet", action="store_true", help="no progress on stderr")
    o.set_defaults(func=cmd_optimize)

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
        "--preset",
        choices=sorted(PRESETS),
        help="with --cameras-from-log: the field (default: the log's geometry)",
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
    e.add_argument("--json", action="store_true", help="print the layout as JSON on stdout")
    e.set_defaults(func=cmd_evaluate)

    s = sub.add_parser(
        "sweep",
        help="optimise for a range of camera counts and fit a exp(-b N)",
        description="Solve for every N and fit E''' = a exp(-b N) by least "
        "squares (the paper's Fig. 12).",
    )
    _add_scenario_args(s)
    _add_solve_args(s, sweep=True)
    s.add_argument("--out", metavar="sweep.json", help="write the table as JSON")
    s.add_argument("--json", action="store_true", help="print the table as JSON on stdout")
    s.add_argument("--quiet", action="store_true", help="no progress on stderr")
    s.set_defaults(func=cmd_sweep)

    cv = sub.add_parser(
        "cover",
        help="smallest field of view with which N straight-down cameras cover the field",
        description="For N straight-down cameras at a height, the smallest horizontal and "
        "vertical field of view that covers the raster area (playing area plus margins) at "
        "ball height, over every tiling of the area into N equal rectangles.",
    )
    cv.add_argument(
        "--preset",
        default="f180-2006",
        choices=sorted(PRESETS),
        help="field preset (default f180-2006)",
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
    cv.set_defaults(func=cmd_cover)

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
        help="also replay the venue's own cameras, read from the first log's calibration",
    )
    rp.add_argument(
        "--preset",
        choices=sorted(PRESETS),
        help="field for --venue without layouts (default f180-2006)",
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
        default=10.0,
        metavar="HZ",
        help="sampling rate on the log's clock (default 10)",
    )
    rp.add_argument(
        "--uniform",
        action="store_true",
        help="score the plans on a uniform distribution (their own is then not needed)",
    )
    rp.add_argument("--png", metavar="PATH", help="write the first layout's loss map")
    rp.add_argument("--json", action="store_true", help="print one JSON document on stdout")
    rp.add_argument("--quiet", action="store_true", help="no progress bar")
    rp.set_defaults(func=cmd_replay)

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
    li.set_defaults(func=cmd_logs_info)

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
    d.add_argument(
        "--rate",
        type=float,
        default=10.0,
        metavar="HZ",
        help="sampling rate on the log's clock (default 10)",
    )
    d.add_argument(
        "--preset",
        default="f180-2006",
        choices=sorted(PRESETS) + ["from-log"],
        help="field whose raster the distribution lies on (default f180-2006; "
        "from-log: the log's geometry)",
    )
    d.add_argument("--grid-step", type=float, metavar="MM", help="raster step (default 50)")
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
    d.set_defaults(func=cmd_distribution)
    return p


def main(argv=None, stdout=None, stderr=None, gui=None) -> int:
    """Entry point of ``camplan``; returns the exit status.

    ``gui`` runs the window: a callable taking the parsed ``gui`` arguments. The core
    never imports the window itself; ``camplan.gui.launch`` passes it in. Without it,
    ``camplan`` alone prints the help.
    """
    out = stdout or sys.stdout
    err = stderr or sys.stderr
    parser = build_parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv and gui is not None:
        argv = ["gui"]
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            args = parser.parse_args(argv)
    except SystemExit as e:
        return int(e.code or 0)
    if getattr(args, "gui", False):
        if gui is None:
            err.write(
                "camplan: error: the window is started by the `camplan` command "
                "(camplan.gui.launch)\n"
            )
            return EXIT_BAD_INPUT
        try:
            return gui(args)
        except CamplanError as e:
            err.write(f"camplan: error: {e}\n")
            return EXIT_BAD_INPUT
    if not getattr(args, "func", None):
        parser.print_help(out)
        return 0
    try:
        return args.func(args, out, err)
    except CamplanError as e:
        err.write(f"camplan: error: {e}\n")
        return EXIT_BAD_INPUT
    except OSError as e:  # a path we were told to write or read
        err.write(f"camplan: error: {e.filename or ''}: {e.strerror or e}\n")
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
