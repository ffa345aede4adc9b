"""From command-line options to a plan: the parsing helpers and the one function that
turns the options of ``optimize`` and ``sweep`` into a :class:`~camplan.core.plan.Plan`
(through :func:`camplan.core.app.usecases.revise`)."""

from __future__ import annotations

import math
import os

from camplan.core.errors import CamplanError, ParameterError, UsageError  # noqa: F401

# The solver, the views and their kernels are imported by the functions that need them,
# not here: a command that only reads logs (or prints its help) starts without them.

EXIT_BAD_INPUT = 2


def parse_counts(text: str, option: str = "--cameras") -> list[int]:
    """The command line's camera counts (:func:`camplan.core.model.parameters.parse_counts`,
    imported when called: parsing the options needs no numpy)."""
    from camplan.core.model.parameters import parse_counts as parse

    return parse(text, option)


def jobs_option(value) -> int:
    """--jobs: processes reading logs at once (default: the machine's cores)."""
    from camplan.core.validate import whole

    if value is None:
        return max(1, os.cpu_count() or 1)
    try:
        return whole("jobs", value, 1, 256)
    except CamplanError as e:
        raise UsageError(str(e)) from None


def floats(text: str, name: str, counts: tuple[int, ...]) -> list[float]:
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


def parse_settings(pairs: list[str]) -> dict:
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


#: Options whose value is a name or numbers: given empty ('--plan ""'), they are refused
#: rather than read as not given.
NON_EMPTY = ("plan", "distribution", "camera", "fov", "resolution", "pitch_range", "yaw_range",
             "orientation", "height_range", "coverage_area")  # fmt: skip


def check_not_empty(args) -> None:
    """Refuse an option given with an empty value (UsageError naming it), and a raster
    step that is not positive."""
    for name in NON_EMPTY:
        v = getattr(args, name, None)
        if isinstance(v, str) and not v.strip():
            raise UsageError(f"--{name.replace('_', '-')}: an empty value was given")
    step = getattr(args, "grid_step", None)
    if step is not None and not step > 0:
        raise UsageError(
            f"--grid-step {step:g}: the raster step (grid_step) must be a positive number of mm"
        )


def plan_from_args(args, err, with_mounting: bool = True):
    """The plan the options describe: ``--plan``'s, with every option given applied.

    Returns (plan, the optic for cameras the solver adds, or None for the plan's own).
    """
    from camplan.core.app import usecases
    from camplan.core.io.layout import Layout
    from camplan.core.model.distribution import Distribution
    from camplan.core.vision.views import Optic

    check_not_empty(args)
    if args.uniform and args.distribution:
        raise UsageError("give either --distribution FILE or --uniform, not both")
    dist = Distribution.load(args.distribution) if args.distribution else None
    base = None
    if args.plan:
        lay = Layout.load(args.plan, distribution=dist, uniform=args.uniform)
        for w in lay.extra.get("warnings", []):
            err.write(f"camplan: warning: {w}\n")
        base = lay.plan
    settings = parse_settings(args.set)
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
    if base is None:  # the venue's plan, as the window's template of that preset holds it
        base = usecases.venue_plan(args.preset)
    elif args.preset:
        kw["preset"] = args.preset
    if dist is not None:
        kw.update(distribution=dist, distribution_file=args.distribution)
    elif args.uniform:
        kw["distribution"] = None
    new_optic = None
    if with_mounting:
        lens, orientation = lens_and_orientation(args)
        if lens is not usecases.KEEP:
            kw["lens"] = lens
        if orientation is not None:
            kw["orientation"] = orientation
        kw.update(constraint_changes(args))
        if lens is not usecases.KEEP or orientation is not None:
            shared = base.shared_optic() if base.n_cameras else Optic()
            new_optic = usecases.optic_with(shared, lens, orientation)
    if args.fix is not None:
        kw["fixed_cameras"] = fixed_cameras(args)
    kw.update(pose_changes(args, base))
    plan = usecases.revise(
        base,
        settings=settings,
        grid_step=grid_step,
        seed=args.seed,
        restarts=args.restarts,
        **kw,
    )
    if plan.distribution_note:
        err.write(f"camplan: warning: {plan.distribution_note}\n")
    return plan, new_optic


def pose_changes(args, base) -> dict:
    """The pose and robust options the arguments set (for :func:`usecases.revise`)."""
    from camplan.core.solver import PoseOptions

    out: dict = {}
    want = getattr(args, "optimize_orientation", False)
    detail = [f for f in ("optimize_roll", "pitch_range", "yaw_range") if getattr(args, f, None)]
    if detail and not want and base.options.pose is None:
        raise UsageError(f"--{detail[0].replace('_', '-')} needs --optimize-orientation")
    if want or detail:
        old = base.options.pose or PoseOptions()
        pr = getattr(args, "pitch_range", None)
        yr = getattr(args, "yaw_range", None)
        try:
            out["pose"] = PoseOptions(
                roll=bool(getattr(args, "optimize_roll", False)) or old.roll,
                pitch_range=tuple(floats(pr, "--pitch-range", (2,))) if pr else old.pitch_range,
                yaw_range=tuple(floats(yr, "--yaw-range", (2,))) if yr else old.yaw_range,
            )
        except ParameterError as e:
            raise UsageError(str(e)) from None
    robust = getattr(args, "robust", None)
    if robust is not None:
        out["robust"] = "" if robust == "off" else robust
    if getattr(args, "keep_orientation", None):
        out["keep_orientation"] = True
    if getattr(args, "require_calibration", None):
        out["require_calibration"] = True
    seam = getattr(args, "min_seam", None)
    if seam is not None:
        if not math.isfinite(seam) or abs(seam) > 5000:
            raise UsageError(f"--min-seam {seam:g}: a number of mm from -5000 to 5000")
        out["min_seam_mm"] = float(seam)
    return out


def fixed_cameras(args) -> list[list[float]]:
    return [floats(f, "--fix", (2, 3)) for f in args.fix or []]


def lens_and_orientation(args):
    """The lens (KEEP when no lens option is given) and orientation (None) the options name."""
    from camplan.core.app.usecases import KEEP
    from camplan.core.model.camera import Lens, Orientation, lens_by_name

    lens = KEEP
    if args.camera and (args.fov or args.resolution):
        raise UsageError("give either --camera NAME or --fov H,V [--resolution W,H]")
    if args.camera and args.camera.strip().lower() == "none":
        lens = None  # the paper's cameras: each sees the whole field
    elif args.camera:
        lens = lens_by_name(args.camera)
    elif args.fov:
        h, v = floats(args.fov, "--fov", (2,))
        res = (1920, 1200)
        if args.resolution:
            w_, h_ = floats(args.resolution, "--resolution", (2,))
            res = (int(w_), int(h_))
        lens = Lens(h, v, res)
    elif args.resolution:
        raise UsageError("--resolution needs --fov")
    k = getattr(args, "distortion", None)
    if k is not None:
        import dataclasses

        if lens is KEEP or lens is None:
            raise UsageError("--distortion needs a lens: --camera NAME or --fov H,V")
        value = floats(k, "--distortion", (1,))[0]
        try:
            lens = dataclasses.replace(lens, distortion=value,
                                       distortion_source="given with --distortion")  # fmt: skip
        except ParameterError as e:
            raise UsageError(f"--distortion {k}: {e._made_with[1]}") from None
    ori = None
    if args.orientation:
        ori = Orientation(*floats(args.orientation, "--orientation", (3,)))
    return lens, ori


def constraint_changes(args) -> dict:
    """The mounting options given, as changes to the plan's constraints."""
    from camplan.core.model.constraints import Truss, Zone
    from camplan.core.vision.views import coverage_area, coverage_margin

    out: dict = {}
    if args.truss is not None:
        out["trusses"] = [Truss.parse(floats(t, "--truss", (4, 5))) for t in args.truss]
    if args.region is not None:
        out["regions"] = [Zone.parse(floats(r, "--region", (4,))) for r in args.region]
    if args.forbid is not None:
        out["forbidden"] = [Zone.parse(floats(r, "--forbid", (4,))) for r in args.forbid]
    if args.min_spacing is not None:
        out["min_spacing"] = args.min_spacing
    if args.snap is not None:
        out["snap"] = args.snap
    if args.height_range is not None:
        out["height_range"] = tuple(floats(args.height_range, "--height-range", (2,)))
    if args.coverage is not None:
        out["coverage"] = args.coverage
    margin = getattr(args, "coverage_margin", None)
    if margin is not None:
        try:
            out["coverage_margin"] = coverage_margin(margin)
        except ParameterError as e:
            raise UsageError("--coverage-margin: " + str(e).split(": ", 1)[-1]) from None
    area = getattr(args, "coverage_area", None)
    if area is not None:
        text = area.strip()
        if text.lower() in ("playing", "raster"):
            spec = text.lower()
        elif "," in text:
            spec = floats(text, "--coverage-area", (4,))
        else:
            raise UsageError(
                f"--coverage-area {area!r}: give playing, raster or XMIN,XMAX,YMIN,YMAX (mm)"
            )
        try:
            out["coverage_area"] = coverage_area(spec)
        except ParameterError as e:
            raise UsageError("--coverage-area: " + str(e).split(": ", 1)[-1]) from None
    return out


#: The options that name files a command writes, and those that name files it reads.
OUTPUT_OPTIONS = ("out", "csv", "png", "save", "screenshot")
INPUT_OPTIONS = ("plan", "layout", "layouts", "logs", "log", "distribution", "replay_log",
                 "cameras_from_log", "cameras_from_ssl_vision", "into")  # fmt: skip
#: the inputs that are plans (layout files): the files they name are inputs too
PLAN_OPTIONS = ("plan", "layout", "layouts")


def check_outputs(args) -> None:
    """Before a command does any work: every output it was asked for can be written (its
    folder exists, it is not a device, FIFO or directory), no two outputs are the same
    file, and none is one of its inputs. A command that fails here writes nothing."""
    from camplan.core.system import OutputError, output_target

    outputs = []
    for name in OUTPUT_OPTIONS:
        value = getattr(args, name, None)
        if value is None or isinstance(value, bool):
            continue
        flag = "--" + name.replace("_", "-")
        if str(value) == "":
            raise UsageError(f"{flag}: an empty file name")
        try:
            target = output_target(value)
            real = os.path.realpath(target)
            _probe_writable(target)
        except OutputError as e:
            raise UsageError(str(e)) from None
        except OSError as e:
            raise UsageError(f"{flag} {value}: cannot be written ({e.strerror or e})") from None
        outputs.append((flag, str(value), real))
    inputs = []
    for name in INPUT_OPTIONS:
        value = getattr(args, name, None)
        if value is None or isinstance(value, bool):
            continue
        for v in value if isinstance(value, (list, tuple)) else [value]:
            inputs.append((f"the input {v}", os.path.realpath(v)))
            if name in PLAN_OPTIONS and outputs:
                # and what the plan reads: its robot distribution
                from camplan.core.plan import files_a_plan_reads

                for f in files_a_plan_reads(v):
                    what = f"the robot distribution that {v} names ({f})"
                    inputs.append((what, os.path.realpath(f)))
    seen: dict = {}
    for flag, value, real in outputs:
        if real in seen:
            raise UsageError(f"{flag} {value} and {seen[real]} are the same file")
        seen[real] = f"{flag} {value}"
        for given, inp in inputs:
            if real == inp:
                raise UsageError(f"{flag} {value} is {given}: camplan never writes over an input")


def check_environment() -> None:
    """The environment variables camplan reads, checked as flags are: a bad value is
    refused with one line naming the variable (UsageError), before any work."""
    from camplan.core.logs.cachehome import sample_cache_max_bytes
    from camplan.core.pool import thread_setting

    try:
        thread_setting()
    except ValueError as e:
        raise UsageError(str(e)) from None
    try:
        sample_cache_max_bytes()
    except CamplanError as e:
        raise UsageError(str(e)) from None


def _probe_writable(target) -> None:
    """A temporary file can be made beside ``target`` (the folder is writable, the name
    not too long): found out before the command does any work, so that a command
    whose second output would fail writes no first one."""
    import tempfile
    from pathlib import Path

    target = Path(target)
    folder = target.parent if str(target.parent) else Path(".")
    if len(target.name.encode("utf-8", "surrogateescape")) > 255:
        raise OSError(36, "File name too long")
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name[:100]}.", suffix=".probe", dir=folder)
    os.close(fd)
    os.unlink(tmp)
