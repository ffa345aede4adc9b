"""The commands of ``camplan``: each takes the parsed options and the output streams and
returns the exit status. They parse options into a plan and call the use cases."""

from __future__ import annotations

import contextlib
import dataclasses
import math
import os
import signal
import threading
import time
import warnings
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from camplan.core.app.narration import search_line
from camplan.core.cli.args import (
    UsageError,
    floats,
    jobs_option,
    parse_counts,
    parse_settings,
    plan_from_args,
)
from camplan.core.cli.reports import (
    ProgressPrinter,
    cover_text,
    distribution_text,
    failures_text,
    layout_text,
    logs_text,
    replay_text,
    say_unmet,
    sweep_text,
    tolerance_text,
)
from camplan.core.errors import CamplanError
from camplan.core.model.distribution import Distribution, grid_csv
from camplan.core.model.field import DEFAULT_PRESET
from camplan.core.model.scenario import Scenario
from camplan.core.steps import run
from camplan.core.system import Terminated, strict_json
from camplan.core.words import COVERAGE_HINT, mm, not_met_lines, plural

if TYPE_CHECKING:  # imported where used: a command that reads logs starts without them
    from camplan.core.io.layout import Layout


@contextlib.contextmanager
def _ctrl_c_cancels(cancel):
    """While inside: Ctrl-C or SIGTERM sets ``cancel`` instead of raising (yields the list
    that records the signals); a second one raises KeyboardInterrupt (Terminated) at once.

    Ctrl-C does not raise inside a kernel (numba cannot unwind through one: the
    interrupt would surface as a SystemError and lose the result): the solvers read
    ``cancel`` between iterations and return the best result so far.
    """
    hit: list = []
    main = threading.current_thread() is threading.main_thread()

    def handler(signum, frame):
        if hit:
            raise Terminated if signum == signal.SIGTERM else KeyboardInterrupt
        hit.append(signum)
        cancel.set()

    old = {}
    if main:
        for sig in (signal.SIGINT, signal.SIGTERM):
            old[sig] = signal.signal(sig, handler)
    try:
        yield hit
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)


def _drive(gen, on_progress, cancel):
    """Run a solver generator to its end; returns (its result, the signal that stopped it
    or 0: see :func:`_ctrl_c_cancels`)."""
    with _ctrl_c_cancels(cancel) as hit:
        # closed after an error too: the solve's threads stop, none is left behind
        got = run(gen, on_progress)
        return got, (hit[0] if hit else 0)


def _slack_mm() -> float:
    from camplan.core.vision.views import SOLVER_SLACK_MM

    return SOLVER_SLACK_MM


def _stopped_words(signum: int) -> str:
    return "terminated (SIGTERM)" if signum == signal.SIGTERM else "interrupted"


# -- commands -------------------------------------------------------------------------------
def cmd_optimize(args, out, err) -> int:
    from camplan.core.app import usecases

    if args.replay_method is not None and not args.replay_log:
        raise UsageError("--replay-method needs --replay-log LOG (the logs to replay)")
    if getattr(args, "replay_mirror", None) is not None and not args.replay_log:
        raise UsageError("--replay-mirror needs --replay-log LOG (the logs to replay)")
    if any(not str(p).strip() for p in args.replay_log or []):
        raise UsageError("--replay-log: an empty path was given for a log")
    if args.replay_log:  # a log that cannot be replayed is said now, not after the solve
        from camplan.core.replay import check_logs

        check_logs(args.replay_log)
    plan, new_optic = plan_from_args(args, err)
    n = args.cameras if args.cameras is not None else plan.n_cameras
    if args.cameras is None and not n:
        raise UsageError("optimize needs --cameras N (or a --plan that has cameras)")
    n_fixed = int(plan.fixed.sum())
    if n < n_fixed:
        raise UsageError(f"--cameras {n}: fewer than the {n_fixed} --fix or plan fixed cameras")
    printer = ProgressPrinter(err, args.quiet or False)
    cancel = threading.Event()
    gen = usecases.solve_steps(plan, n, new_optic=new_optic, cancel=cancel)
    solved, interrupted = _drive(gen, printer, cancel)
    result, layout = solved.result, solved.layout
    if args.replay_log and not interrupted:
        layout, interrupted = _replay_objective(args, err, plan, solved, printer)
    elif args.replay_log:
        printer.done("replay: skipped (interrupted during the E''' restarts; logs not read)")
    printer.done(
        f"{plural(result.restarts, 'restart')}, {result.iterations} iterations in "
        f"{result.elapsed_s:.2f} s"
        + (f"; {_stopped_words(interrupted)}, best so far kept" if result.cancelled else "")
    )
    pol = result.polish
    if pol is not None and pol.evaluations:
        printer.done(
            f"polish (compass search of the {plural(pol.candidates, 'best restart')}): "
            f"objective {mm(pol.before)} -> {mm(pol.after)} "
            f"({plural(pol.evaluations, 'evaluation')}; judged {_slack_mm():g} mm further "
            "inside the views than the result, which scores "
            f"{mm(solved.layout.report.objective)} as written)"
        )
    head = layout.headline
    unmet = [f"NOT MET: {v}" for v in layout.violations] + layout.calibration_unmet
    if head.lensed and not head.met:  # said even with --quiet: never shown as if fine
        unmet.insert(0, f"COVERAGE NOT MET: no layout found has all of {head.area} "
                     f"{head.seen_words}; {head.holes_words}. Try: {COVERAGE_HINT}")  # fmt: skip
    elif not head.met:
        unmet.insert(0, head.lines()[1])
    if not layout.feasible and not args.allow_violations:
        if not args.json:  # --json prints one JSON document or nothing
            out.write(layout_text(layout))
        raise UsageError(
            f"the result breaks {len(layout.violations)} mounting constraint(s) "
            f"({'; '.join(layout.violations[:3])}"
            + ("; ..." if len(layout.violations) > 3 else "")
            + '); nothing written (--allow-violations writes it, marked "feasible": false)'
        )
    extra_text = ""
    if layout.plan.options.robust is not None and layout.plan.n_cameras >= 2:
        from camplan.core.app.failures import failures

        rows = failures(layout.plan)
        layout.extra["failures"] = rows
        rb = (layout.solver or {}).get("robust") or {}
        extra_text = failures_text(layout, rows)
        if rb:
            extra_text += (
                f"robust ({rb['mode']}): minimised {rb['value']:.3f} mm over the intact "
                "layout and every single failure\n"
            )
    _write_outputs(layout, args, out, extra_text)
    status = say_unmet(err, unmet)
    if interrupted:  # said even with --quiet: what was kept, and where
        where = f", written to {args.out}" if getattr(args, "out", None) else ""
        err.write(f"camplan: {_stopped_words(interrupted)}: the best layout so far{where}\n")
        return 128 + interrupted
    return status


def _replay_objective(args, err, plan, solved, printer) -> tuple[Layout, int]:
    """--replay-log: rank the restart layouts by replayed lost share and polish the best,
    by the compass search or by the smoothed share's descent (--replay-method). Returns
    (the layout, whether Ctrl-C stopped it): stopped while the logs are read, the E'''
    layout is kept; stopped while ranking or polishing, the best layout so far."""
    from camplan.core.app import usecases
    from camplan.core.app.narration import (
        current_words,
        descent_words,
        grid_words,
        mirror_words,
    )
    from camplan.core.replay import ranked_words

    try:
        data = _replay_data(args.replay_log, args, err, plan.scenario.model.z_R,
                            plan.scenario.field)  # fmt: skip
    except KeyboardInterrupt as e:
        signum = signal.SIGTERM if isinstance(e, Terminated) else signal.SIGINT
        printer.done(f"replay: {_stopped_words(signum)} while reading the logs; the best E''' "
                     "layout kept")  # fmt: skip
        return solved.layout, int(signum)
    method = getattr(args, "replay_method", None) or "compass"
    mirror = (getattr(args, "replay_mirror", None) or "on") == "on"
    cancel = threading.Event()

    def stage(st):
        printer.done(search_line(st, mirror))

    with _ctrl_c_cancels(cancel) as hit:
        out, choice = usecases.replay_objective(plan, solved, data, args.replay_log, method,
                                                cancel=cancel, on_stage=stage,
                                                mirror=mirror)  # fmt: skip
    how = (
        f"the smoothed share's descent ({descent_words(choice.polish, data.period_s)})"
        if method == "descent"
        else f"polishing ({choice.polish.evaluations} replays)"
    )
    printer.done(
        f"replay: lost share {100 * choice.before['lost_share']:.2f} % for the best E''' "
        f"layout{_holes(choice.before['coverage_holes'])}, "
        f"{100 * choice.lost_share:.2f} % ({_holes(len(out.report.holes), True)}) "
        f"after ranking {ranked_words(choice.ranked)} "
        f"and {how}{grid_words(choice.polish)}{mirror_words(choice.polish)}"
        + (f"; {_stopped_words(hit[0])}, best so far kept" if hit else "")
    )
    printer.done(
        f"replay: the layout chosen has E''' = {choice.value:.4f} mm "
        f"(the best E''' layout: {choice.before['value']:.4f} mm)"
    )
    if choice.worse_than_current:  # said even with --quiet: never a silent worsening
        err.write(f"camplan: REPLAYS WORSE THAN THE PLAN'S LAYOUT: {current_words(choice)}\n")
    return out, (int(hit[0]) if hit else 0)


def _holes(n: int, always: bool = False) -> str:
    """' (3 coverage holes)' for the replay's summary; coverage comes before the loss."""
    if always:
        return f"{n} coverage holes" if n else "no coverage hole"
    return f" ({n} coverage holes)" if n else ""


def _log_field(venue, found, log):
    """The field a log's geometry gives; a geometry that gives none camplan can use is an
    error naming the log."""
    try:
        return venue.field_from_geometry(found.field_size)
    except CamplanError as e:
        raise UsageError(
            f"{log}: its field geometry gives no field camplan can use ({e})"
        ) from None


def _write_outputs(layout: Layout, args, out, extra_text: str = "") -> None:
    files = []  # all or nothing: a full disk on the CSV leaves the layout file as it was
    if getattr(args, "out", None):
        files.append((args.out, layout.to_json(args.out).encode("utf-8")))
    if getattr(args, "csv", None):
        files.append((args.csv, layout.to_csv().encode("utf-8")))
    if files:
        from camplan.core.system import atomic_write_files

        atomic_write_files(files)
    if args.json:
        out.write(layout.to_json())
    else:
        out.write(layout_text(layout) + extra_text)


def cmd_evaluate(args, out, err) -> int:
    from camplan.core.io.layout import Layout

    dist = Distribution.load(args.distribution) if args.distribution else None
    settings = getattr(args, "cameras_from_ssl_vision", None)
    if args.cameras_from_log and settings:
        raise UsageError("give either --cameras-from-log or --cameras-from-ssl-vision, not both")
    if args.cameras_from_log:
        if args.layout:
            raise UsageError("give either LAYOUT.json or --cameras-from-log, not both")
        layout = _layout_from_log(args, dist, err)
    elif settings:
        if args.layout:
            raise UsageError("give either LAYOUT.json or --cameras-from-ssl-vision, not both")
        layout = _layout_from_settings(args, dist, err)
    elif args.uncalibrated or args.camera or args.preset:
        flag = ("--uncalibrated" if args.uncalibrated else
                "--camera" if args.camera else "--preset")  # fmt: skip
        raise UsageError(f"{flag} goes with --cameras-from-log LOG or --cameras-from-ssl-vision "
                         "FILE (the venue's cameras)")  # fmt: skip
    elif not args.layout:
        raise UsageError("evaluate needs LAYOUT.json or --cameras-from-log LOG or "
                         "--cameras-from-ssl-vision FILE")  # fmt: skip
    else:
        if args.uniform and dist is not None:
            raise UsageError("give either --distribution FILE or --uniform, not both")
        layout = Layout.load(args.layout, distribution=dist, uniform=args.uniform)
    for w in layout.extra.get("warnings", []):
        err.write(f"camplan: warning: {w}\n")
    if layout.plan.distribution_note:
        err.write(f"camplan: warning: {layout.plan.distribution_note}\n")
    extra_text = ""
    if args.log and args.failures is None:
        raise UsageError("--log goes with --failures 1 (the replay of each failure)")
    if args.failures is not None:
        from camplan.core.app import usecases

        if args.failures != 1:
            raise UsageError(f"--failures {args.failures}: only 1 (single failures) is supported")
        if layout.plan.n_cameras < 2:
            raise UsageError("--failures 1 needs a plan of at least 2 cameras")
        opts = _occupancy_options(args)
        rows, data = _read_with_progress(
            usecases.failures_steps(layout.plan, args.log, opts), err, args.quiet
        )
        intact = None
        if data is not None:
            from camplan.core.app.failures import lost_share_of

            for w in data.warnings:
                err.write(f"camplan: warning: {w}\n")
            intact = lost_share_of(layout.plan, data)
            layout.extra["failures_replay"] = {"rate_hz": opts.rate_hz, **intact}
        layout.extra["failures"] = rows
        extra_text += failures_text(layout, rows, intact)
    if args.tolerance is None:
        given = {"--tolerance-loss": args.tolerance_loss, "--draws": args.draws,
                 "--seed": args.seed, "--keep-coverage": args.keep_coverage}  # fmt: skip
        for flag, value in given.items():
            if value is not None:  # before: --draws, --seed, --keep-coverage were ignored
                raise UsageError(f"{flag} needs --tolerance POS_MM,ANGLE_DEG")
    if args.tolerance is not None:
        from camplan.core.app import usecases

        pos, ang = floats(args.tolerance, "--tolerance", (2,))
        tol = usecases.tolerance(
            layout.plan,
            pos,
            ang,
            draws=200 if args.draws is None else args.draws,
            seed=0 if args.seed is None else args.seed,
            keep_share=args.keep_coverage,
            **({} if args.tolerance_loss is None else {"loss": args.tolerance_loss}),
        )
        layout.extra["tolerance"] = tol.to_dict()
        extra_text += tolerance_text(tol)
    if args.json:
        out.write(layout.to_json())
    else:
        out.write(layout_text(layout) + extra_text)
    # said on stderr even with --quiet, and the status says it to a script
    return say_unmet(err, not_met_lines(layout.headline, layout.violations)
                     + layout.calibration_unmet)  # fmt: skip


def cmd_calibration(args, out, err) -> int:
    """ssl-vision's calibration of a plan, and its settings file (--out)."""
    from camplan.core.cli.reports import calibration_text
    from camplan.core.io import sslxml
    from camplan.core.io.layout import Layout
    from camplan.core.system import atomic_write_text

    layout = Layout.load(args.plan)
    for w in layout.extra.get("warnings", []):
        err.write(f"camplan: warning: {w}\n")
    planned = sslxml.planned_cameras(layout)  # one line, exit 2, for a plan it cannot take
    if args.into and not args.out:
        raise UsageError("--into VENUE.xml goes with --out FILE (the merged settings)")
    if args.out:
        text = (sslxml.merged_settings_xml(layout, args.into) if args.into
                else sslxml.settings_xml(layout))  # fmt: skip
        atomic_write_text(args.out, text)
    if args.json:
        d = layout.to_dict()
        doc = {
            "plan": str(args.plan),
            "settings": args.out,
            "ssl_vision": d["ssl_vision"],
            "calibration": d["calibration"],
            "seams": d["seams"],
            "cameras": [c.to_dict() for c in planned],
        }
        out.write(strict_json(doc) + "\n")
    else:
        out.write(calibration_text(layout, planned, args.out))
    for c in planned:
        if c.outside:
            cps = ", ".join(f"CP {j}" for j in c.outside)
            err.write(f"camplan: warning: ssl-vision camera {c.ssl_vision_id} (camera "
                      f"{c.plan_id}) does not see {cps} of its tile: set those control "
                      "points' field x, y to marks it sees before the initial "
                      "calibration\n")  # fmt: skip
    return say_unmet(err, layout.calibration_unmet)


def _occupancy_options(args):
    from camplan.core.logs.options import OccupancyOptions
    from camplan.core.replay import REPLAY_RATE_HZ

    return OccupancyOptions(
        source=getattr(args, "source", "auto"),
        running_only=not getattr(args, "all_time", False),
        # evaluate has no --rate: the samples of camplan replay's default (60 Hz), so
        # that a failure's lost share is the one `replay` gives its layout
        rate_hz=getattr(args, "rate", REPLAY_RATE_HZ),
    )


def _layout_from_log(args, dist, err) -> Layout:
    """The venue's own cameras, from the calibration packets of a log."""
    from camplan.core.logs import venue

    log = args.cameras_from_log
    found = venue.scan_geometry(log)
    if not found.calibrations:
        raise UsageError(
            f"{log}: the log has no camera calibration with "
            "derived_camera_world_tx/ty/tz: no cameras to score"
        )
    log_field = _log_field(venue, found, args.cameras_from_log)
    if args.preset:
        sc = Scenario.of_venue(args.preset, distribution=dist)
        if log_field is not None:
            for d in venue.compare_fields(found.field_size, sc.field):
                err.write(f"camplan: warning: {log}: {d}\n")
    elif log_field is not None:
        from camplan.core.model.parameters import Model, Raster

        raster = dist.raster if dist is not None else Raster(*log_field.area)
        sc = Scenario(log_field, Model(), raster, dist)
    else:
        sc = Scenario.of_venue(DEFAULT_PRESET, distribution=dist)
        err.write(
            f"camplan: warning: {log}: no field geometry in the log; using {DEFAULT_PRESET}\n"
        )
    venue_cams = found.cameras(image=_venue_image(args), uncalibrated=args.uncalibrated)
    extra = {"cameras_from_log": str(log)}
    total = max([len(found.raw or found.calibrations), *(int(i) + 1 for i in venue_cams.ids)])
    return _venue_layout(args, err, log, sc, venue_cams, found.warnings, extra, "the log's",
                         "derived_camera_world_tz", total)  # fmt: skip


def _layout_from_settings(args, dist, err) -> Layout:
    """The venue's own cameras, from ssl-vision's settings file (robocup-ssl.xml)."""
    from camplan.core.app import usecases

    layout, notes, warns = usecases.settings_layout(
        args.cameras_from_ssl_vision, args.preset, dist, _venue_image(args), args.uncalibrated
    )
    for n in notes:
        err.write(f"camplan: {n}\n")
    for w in warns:
        err.write(f"camplan: warning: {w}\n")
    return layout


def _venue_layout(args, err, source, sc, venue_cams, warnings_, extra, whose, height_key,
                  total):  # fmt: skip
    """The layout of a venue's cameras (see :func:`camplan.core.app.usecases.venue_layout`),
    its notes and warnings said on ``err``."""
    from camplan.core.app import usecases

    layout, notes = usecases.venue_layout(source, sc, venue_cams, extra, total, whose,
                                          height_key, args.uncalibrated)  # fmt: skip
    for n in notes:
        err.write(f"camplan: {n}\n")
    for w in warnings_:
        err.write(f"camplan: warning: {w}\n")
    return layout


def _venue_scenario(args, err) -> Scenario:
    """The field of a replay of the venue's cameras alone: --preset's, else the first
    log's geometry, else the default preset (said)."""
    if args.preset:
        return Scenario.of_venue(args.preset)
    from camplan.core.logs import venue

    log = args.log[0]
    if not str(log).strip():  # the replay refuses it by name
        return Scenario.of_venue(DEFAULT_PRESET)
    fld = _log_field(venue, venue.scan_geometry(log), log)
    if fld is None:
        err.write(
            f"camplan: warning: {log}: no field geometry in the log; using {DEFAULT_PRESET}\n"
        )
        return Scenario.of_venue(DEFAULT_PRESET)
    from camplan.core.model.parameters import Model, Raster

    return Scenario(fld, Model(), Raster(*fld.area), None)


def _venue_image(args):
    """The image size of venue cameras whose calibration has none: --camera NAME's."""
    name = getattr(args, "camera", None)
    if not name:
        return None
    from camplan.core.model.camera import lens_by_name

    return lens_by_name(name).resolution


def _read_with_progress(gen, err, quiet, read: list | None = None):
    """Drive a reading generator, drawing a progress bar on stderr (per file, and over
    all files with an estimate of the time left); returns its result. ``read``, if
    given, receives [path, messages, whether from the sample cache] of every file read
    to its end."""
    tty = hasattr(err, "isatty") and err.isatty()
    last = 0.0
    shown = None
    start = time.monotonic()
    per_file: dict = {}  # index -> (bytes read, bytes)

    def show(p) -> None:
        nonlocal last, shown
        frac = p.bytes_read / p.total_bytes if p.total_bytes else 1.0
        if read is not None and frac >= 1.0 and (not read or read[-1][0] != p.path):
            read.append([p.path, p.messages, bool(p.cached)])
        if quiet:
            return
        per_file[p.index] = (p.bytes_read, p.total_bytes)
        if tty:
            now = time.monotonic()
            if now - last > 0.1:
                got = sum(b for b, _ in per_file.values())
                seen = sum(t for _, t in per_file.values())
                overall = got / seen if seen else 1.0
                left = (now - start) * (1 - overall) / overall if overall > 0.01 else None
                eta = f", about {left:.0f} s left" if left is not None and p.files > 1 else ""
                bar = "#" * int(30 * frac)
                err.write(
                    f"\r[{bar:<30}] {100 * frac:5.1f} %  {p.path} ({p.index + 1}/"
                    f"{p.files}, {p.messages} messages{eta})\033[K"
                )
                err.flush()
                last = now
        elif frac >= 1.0 and shown != p.path:
            kept = " (the samples kept from an earlier read)" if p.cached else ""
            err.write(f"read {p.path}: {p.messages} messages{kept}\n")
            shown = p.path

    result = run(gen, show)
    if tty and not quiet:
        err.write("\r\033[K")
    return result


def _cache(args):
    """The sample cache, unless --no-cache."""
    from camplan.core.logs.samplecache import SampleCache

    return None if getattr(args, "no_cache", False) else SampleCache()


def cmd_logs_info(args, out, err) -> int:
    from camplan.core.logs import sampling

    summaries = []
    cache = _cache(args)
    for i, path in enumerate(args.logs):
        occ = _read_with_progress(
            sampling.read_log_steps(path, None, index=i, files=len(args.logs), cache=cache),
            err,
            args.quiet,
        )
        summaries.append(occ.summary.to_dict())
    from camplan.core.logs.binning import combine_summaries

    doc = combine_summaries(summaries)
    if args.json:
        out.write(strict_json(doc) + "\n")
    else:
        out.write(logs_text(doc))
    return 0


def _picture_png(args, err, picture) -> bytes:
    """``--png``'s bytes: the picture as the window draws it (the renderer ``camplan``
    hands in), else the bare heatmap, said."""
    draw = getattr(args, "pictures", None)
    if draw is not None:
        return draw(picture)
    from camplan.core.io.png import colourise, encode_png

    err.write(
        f"camplan: warning: {args.png}: a bare heatmap (no field lines, axes or colour bar): "
        "run the `camplan` command for the window's drawing\n"
    )
    img = colourise(np.asarray(picture.layer.grid - picture.layer.vmin).T[::-1])
    return encode_png(np.repeat(np.repeat(img, 4, axis=0), 4, axis=1))


def cmd_distribution(args, out, err) -> int:
    from camplan.core.logs import venue
    from camplan.core.logs.options import OccupancyOptions

    opts = OccupancyOptions(
        team=args.team,
        mirror=args.mirror,
        source=args.source,
        running_only=not args.all_time,
        rate_hz=args.rate,
    )
    kwargs = {} if args.grid_step is None else {"grid_step": args.grid_step}
    if args.preset == "from-log":
        if args.set:  # before: silently ignored
            raise UsageError(
                "--set changes a preset's field; --preset from-log takes the first log's "
                "field as the log gives it (name a preset to change it)"
            )
        from camplan.core.logs.occupancy import input_kind

        kind = input_kind(Path(args.logs[0]))
        if kind != "log":
            what = "a saved grid" if kind == "npz" else "a CSV of positions"
            raise UsageError(
                f"{args.logs[0]}: --preset from-log takes the field from the first input, "
                f"which must be a log; this is {what} (give a log first, or name a preset)"
            )
        found = venue.scan_geometry(args.logs[0])
        fld = _log_field(venue, found, args.logs[0])
        if fld is None:
            raise UsageError(
                f"{args.logs[0]}: --preset from-log, but the log has no field geometry"
            )
        from camplan.core.model.parameters import Raster

        xmin, xmax, ymin, ymax = fld.area
        raster = Raster(xmin, xmax, ymin, ymax, step=kwargs.get("grid_step", 50.0))
    else:
        sc = Scenario.of_venue(args.preset, **kwargs, **parse_settings(args.set))
        raster = sc.raster
        fld = sc.field
    cache = _cache(args)
    read: list = []
    caught: list = []
    with _recording_warnings(caught):
        dist, result = _build_distribution(args, opts, raster, fld, err, args.quiet, read,
                                           jobs_option(args.jobs), cache)  # fmt: skip
        payload = dist.to_bytes()
    for w in caught:  # said as every command's Python warnings are (camplan.core.cli.main)
        warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    from camplan.core.system import atomic_write_files

    files = [(args.out, payload)]  # all or nothing
    if args.png:
        from camplan.core.io.pictures import distribution_picture

        files.append((args.png, _picture_png(args, err, distribution_picture(
            dist, fld, list(args.logs)))))  # fmt: skip
    if args.csv:
        files.append((args.csv, grid_csv(dist).encode("utf-8")))
    atomic_write_files(files)
    for w in result.warnings:
        err.write(f"camplan: warning: {w}\n")
    doc = {"out": args.out, **_summary(dist)}
    out.write(strict_json(doc) + "\n" if args.json else distribution_text(doc, len(args.logs)))
    return 0


@contextlib.contextmanager
def _recording_warnings(into: list):
    """Python's warnings raised in the block go to ``into`` (not said)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            yield
        finally:
            into.extend(caught)


def _build_distribution(args, opts, raster, fld, err, quiet, read, jobs, cache):
    """``camplan distribution``'s distribution (its notes: the warnings, the field) and
    the reading's result."""
    from camplan.core.logs import occupancy

    result = _read_with_progress(
        occupancy.distribution_steps(
            args.logs, raster, opts, sigma_mm=args.sigma, jobs=jobs, cache=cache
        ),
        err,
        quiet,
        read,
    )
    if args.preset != "from-log":
        # the field compared is the preset's as --set changed it, and named so
        named = dataclasses.replace(fld, name=f"{args.preset} with --set") if args.set else fld
        result.warnings.extend(
            occupancy.field_warnings(result.summaries, named, f"preset {named.name}")
        )
    else:  # the first log's field: every other log is compared with it
        first = dataclasses.replace(fld, name=Path(args.logs[0]).name)
        what = f"the first log's ({args.logs[0]}, --preset from-log)"
        result.warnings.extend(occupancy.field_warnings(result.summaries, first, what))
    dist = result.distribution
    result.warnings.extend(occupancy.robots_warnings(dist, fld))
    dist.meta["warnings"] = result.warnings
    dist.meta["field"] = fld.to_dict()
    return dist, result


def _summary(dist) -> dict:
    """What ``camplan distribution`` says of its build (without where it went)."""
    return {
        "shape": list(dist.p.shape),
        "sha256": dist.sha256,
        "samples": int(dist.counts.sum()),
        **{k: dist.meta[k] for k in ("sources", "team", "options", "warnings")},
    }


def _replay_data(logs, args, err, z_R, field=None):
    from camplan.core.logs.options import OccupancyOptions
    from camplan.core.replay import REPLAY_RATE_HZ, replay_steps

    opts = OccupancyOptions(
        source=getattr(args, "source", "auto"),
        running_only=not getattr(args, "all_time", False),
        # optimize --replay-log has no --rate: the same samples as camplan replay's default
        rate_hz=getattr(args, "rate", REPLAY_RATE_HZ),
    )
    data = _read_with_progress(
        replay_steps(logs, opts, z_R=z_R, field=field), err, getattr(args, "quiet", False)
    )
    for w in data.warnings:
        err.write(f"camplan: warning: {w}\n")
    return data


def cmd_replay(args, out, err) -> int:
    from camplan.core.app import usecases
    from camplan.core.io.layout import Layout
    from camplan.core.logs.options import OccupancyOptions

    if not args.layouts and not args.venue:
        raise UsageError("replay needs LAYOUT.json files, or --venue")
    plans = [(str(p), Layout.load(p, uniform=args.uniform).plan) for p in args.layouts]
    for name, plan in plans:
        if plan.distribution_note:
            err.write(f"camplan: warning: {name}: {plan.distribution_note}\n")
    opts = OccupancyOptions(source=args.source, running_only=not args.all_time, rate_hz=args.rate)
    venue_sc = None if plans else _venue_scenario(args, err)
    from camplan.core.replay import RobotShape

    heights = {}
    for item in args.robot_height or []:
        name, _, mm = item.partition("=")
        try:
            heights[name.strip()] = float(mm)
        except ValueError:
            raise UsageError(f"--robot-height {item!r}: give COLOUR=MM, e.g. yellow=140") from None
    shape = RobotShape.of(args.front_mm, heights)
    run = usecases.replay_steps(
        plans, args.log, opts, venue=args.venue, venue_scenario=venue_sc, shape=shape,
        dropout_s=args.dropout_s, jobs=jobs_option(args.jobs), venue_uncalibrated=args.uncalibrated,
    )  # fmt: skip
    if args.uncalibrated and not args.venue:
        raise UsageError("--uncalibrated goes with --venue (the venue's cameras)")
    replayed = _read_with_progress(run, err, args.quiet)
    for note in replayed.venue_notes:
        err.write(f"camplan: {note}\n")
    if replayed.venue_missing:
        raise UsageError(
            f"{args.log[0]}: --venue, but the log's calibration gives no camera to replay"
            + ("" if args.uncalibrated else " (--uncalibrated takes default-calibrated ones)")
        )
    for w in replayed.data.warnings:
        err.write(f"camplan: warning: {w}\n")
    doc = replayed.to_dict()
    if args.png and replayed.rows:
        _replay_pictures(args, err, plans, replayed, venue_sc)
    headlines = [s.headline for s in replayed.scored]
    out.write(strict_json(doc) + "\n" if args.json else replay_text(doc, headlines))
    status = 0
    for (name, _r, _v), s in zip(replayed.rows, replayed.scored):
        status |= say_unmet(err, not_met_lines(s.headline, s.violations)
                            + s.calibration_unmet, f"{name}: ")  # fmt: skip
    return status


def replay_picture_paths(png: str, count: int) -> list:
    """The replay's pictures, one per layout replayed: ``png`` for the first, then
    ``NAME-2.png``, ``NAME-3.png``, ... beside it (as the crew sheet's pages)."""
    p = Path(png)
    return [str(p)] + [str(p.with_name(f"{p.stem}-{i}{p.suffix}")) for i in range(2, count + 1)]


def _replay_pictures(args, err, plans, replayed, venue_sc) -> None:
    """``replay --png``: a picture of every layout replayed (the venue's cameras too), each
    with its plan's trusses and zones; written all or none, and said when more than one."""
    from camplan.core.io.pictures import replay_picture
    from camplan.core.plan import Plan
    from camplan.core.system import atomic_write_files

    paths = replay_picture_paths(args.png, len(replayed.rows))
    given = {os.path.realpath(p) for p in [*args.layouts, *args.log]}
    for p in paths[1:]:
        if os.path.realpath(p) in given:
            raise UsageError(f"--png {args.png}: the picture of another layout would be {p}, "
                             "one of the inputs: camplan never writes over an input")  # fmt: skip
    files = []
    for i, (_name, result, _value) in enumerate(replayed.rows):
        venue = i >= len(plans)  # the venue's cameras, on the first plan's field or a preset's
        if plans:
            plan = plans[0 if venue else i][1]
        else:
            assert venue_sc is not None  # replay without layouts is --venue on a preset
            plan = Plan(venue_sc)
        cams = replayed.venue_cameras if venue else None
        optics = replayed.venue_optics if venue else None
        pic = replay_picture(plan, result, list(args.log), cams, optics, replayed.scored[i])
        files.append((paths[i], _picture_png(args, err, pic)))
    atomic_write_files(files)
    if len(files) > 1:
        said = ", ".join(f"{p} ({row[0]})" for p, row in zip(paths, replayed.rows))
        err.write(f"camplan: a picture of each layout replayed: {said}\n")


def cmd_cover(args, out, err) -> int:
    from camplan.core.vision.views import min_fov_tiling

    sc = Scenario.from_preset(args.preset, **parse_settings(args.set))
    xmin, xmax, ymin, ymax = sc.raster.xmin, sc.raster.xmax, sc.raster.ymin, sc.raster.ymax
    from camplan.core.model.parameters import MAX_CAMERAS

    if not 1 <= args.cameras <= MAX_CAMERAS:
        raise UsageError(f"--cameras must be from 1 to {MAX_CAMERAS}, got {args.cameras}")
    height = args.height
    from camplan.core.model.parameters import MAX_CAMERA_HEIGHT_MM

    if height is not None and not math.isfinite(height):
        raise UsageError(f"--height must be a finite number of mm, got {height}")
    if height is None or not height > sc.model.r_B:
        raise UsageError(f"--height must be above the ball (r_B = {sc.model.r_B:g} mm)")
    if height > MAX_CAMERA_HEIGHT_MM:
        raise UsageError(f"--height {height:g}: a camera at most {MAX_CAMERA_HEIGHT_MM:g} mm up "
                         "(no hall is higher)")  # fmt: skip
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
    out.write(strict_json(doc) + "\n" if args.json else cover_text(doc))
    return 0


def cmd_sweep(args, out, err) -> int:
    from camplan.core.app import usecases

    plan, new_optic = plan_from_args(args, err)
    if not args.cameras:
        raise UsageError("sweep needs --cameras RANGE, e.g. 2-9")
    ns = parse_counts(args.cameras)
    printer = ProgressPrinter(err, args.quiet or False)
    cancel = threading.Event()
    gen = usecases.sweep_steps(plan, ns, new_optic=new_optic, cancel=cancel)
    swept, interrupted = _drive(gen, lambda sp: printer(sp.progress, prefix=f"N={sp.n}: "), cancel)
    table = swept.table
    if interrupted and not table.rows:
        raise UsageError("sweep interrupted before any camera count was solved")
    doc = table.to_dict()
    doc.update(
        {
            "preset": plan.scenario.field.name,
            "distribution": plan.scenario.distribution.describe(),
            "seed": swept.options.seed,
            "restarts": swept.options.restarts,
        }
    )
    done = [r.n for r in table.rows]
    printer.done(
        f"swept N = {done[0]}..{done[-1]}"
        + (
            f"; {_stopped_words(interrupted)}: the counts solved so far are kept"
            if interrupted
            else ""
        )  # fmt: skip
    )
    broken = [r for r in table.rows if r.result.violations]
    if broken and not getattr(args, "allow_violations", False):
        if not args.json:  # --json prints one JSON document or nothing
            out.write(sweep_text(table))
        raise UsageError(
            "the layouts of N = " + ", ".join(str(r.n) for r in broken) + " break mounting "
            f"constraints ({'; '.join(broken[0].result.violations[:2])}"
            + ("; ..." if len(broken) > 1 or len(broken[0].result.violations) > 2 else "")
            + '); nothing written (--allow-violations writes them, marked "feasible": false)'
        )
    if args.out:
        from camplan.core.system import atomic_write_text

        atomic_write_text(args.out, strict_json(doc) + "\n")
    out.write(strict_json(doc) + "\n" if args.json else sweep_text(table))
    status = 0
    for r in table.rows:
        lines = [f"NOT MET: {v}" for v in r.result.violations]
        cov = r.result.coverage
        if cov is not None and not cov["met"]:
            lines.insert(0, f"COVERAGE NOT MET: {100 * cov['share']:.1f} % of the required "
                         f"area seen by at least {plural(cov['k'], 'camera')}")  # fmt: skip
        status |= say_unmet(err, lines, f"N = {r.n}: ")
    if interrupted:
        where = f", written to {args.out}" if args.out else ""
        err.write(f"camplan: {_stopped_words(interrupted)}: the counts solved so far{where}\n")
        return 128 + interrupted
    return status
