"""The plan as one value: :class:`Plan`, its parts and its solver options, written to
and read from the layout file's dict (its reader is :mod:`camplan.core.plan.reader`)."""

from __future__ import annotations

import dataclasses
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from camplan.core.errors import CamplanError, FileFormatError, ParameterError
from camplan.core.model.camera import DOWN, Orientation
from camplan.core.model.constraints import Constraints
from camplan.core.model.distribution import Distribution
from camplan.core.model.field import Field
from camplan.core.model.parameters import MAX_CAMERAS, Model, Raster
from camplan.core.model.scenario import Scenario, SearchRange
from camplan.core.plan.reader import (
    FORMAT,
    READABLE_VERSIONS,
    VERSION,
    Reader,
    area_json,
    known_ids,
    lens_of,
    read_distribution,
    relative_path,
    rounded,
)
from camplan.core.solver import ROBUST, PoseOptions
from camplan.core.solver.problem import Problem
from camplan.core.validate import (
    DEFAULT_RESTARTS,
    MAX_RESTARTS,
    MAX_SEED,
    coverage_k,
    number,
    whole,
)
from camplan.core.vision.views import Optic, coverage_area, coverage_margin, optics_list


@dataclass(frozen=True)
class SolverOptions:
    """How the plan is solved: the seed of the random starts and their number; whether
    the free cameras' orientations are optimised too (``pose``) and whether single
    camera failures count (``robust``: "n-1" the mean, "worst" the largest);
    ``keep_orientation``: the free cameras keep the orientation they are given (without
    it the solver also chooses which way each sensor lies, the image's long side as
    given or a quarter turn on)."""

    seed: int = 0
    restarts: int = DEFAULT_RESTARTS
    pose: PoseOptions | None = None
    robust: str | None = None
    keep_orientation: bool = False

    def __post_init__(self):
        for name, lo, hi in (("seed", 0, MAX_SEED), ("restarts", 1, MAX_RESTARTS)):
            object.__setattr__(self, name, whole(name, getattr(self, name), lo, hi))
        if self.robust is not None and self.robust not in ROBUST:
            raise ParameterError("robust", f"{self.robust!r}: choose one of {', '.join(ROBUST)}")

    def to_dict(self) -> dict:
        out: dict = {"seed": self.seed, "restarts": self.restarts}
        if self.pose is not None:
            out["optimize_orientation"] = self.pose.to_dict()
        if self.robust is not None:
            out["robust"] = self.robust
        if self.keep_orientation:
            out["keep_orientation"] = True
        return out

    @classmethod
    def from_dict(cls, d, where: str = "options") -> SolverOptions:
        if d is None:
            return cls()
        if not isinstance(d, dict):
            raise ParameterError(where, "must be an object")
        pose = d.get("optimize_orientation")
        if pose is not None:
            if not isinstance(pose, dict):
                raise ParameterError(f"{where}.optimize_orientation", "must be an object")
            try:
                pr = pose.get("pitch_range", [-35.0, 35.0])
                yr = pose.get("yaw_range")
                pose = PoseOptions(
                    roll=bool(pose.get("roll", False)),
                    pitch_range=(number("pitch_range", pr[0]), number("pitch_range", pr[1])),
                    yaw_range=None
                    if yr is None
                    else (number("yaw_range", yr[0]), number("yaw_range", yr[1])),
                )
            except (TypeError, IndexError, KeyError) as e:
                raise ParameterError(
                    f"{where}.optimize_orientation",
                    f"needs pitch_range [min, max] and yaw_range [min, max] or null ({e})",
                ) from None
        robust = d.get("robust")
        if robust is not None and not isinstance(robust, str):
            raise ParameterError(f"{where}.robust", "must be n-1, worst or null")
        keep = d.get("keep_orientation", False)
        if not isinstance(keep, bool):
            raise ParameterError(f"{where}.keep_orientation", "must be true or false")
        return cls(d.get("seed", 0), d.get("restarts", DEFAULT_RESTARTS), pose, robust, keep)


class PlanParts:
    """Read-through properties of a ``plan`` attribute, for the objects that hold a plan
    (a scored :class:`~camplan.core.io.layout.Layout`, the window's document)."""

    plan: Plan

    @property
    def scenario(self) -> Scenario:
        return self.plan.scenario

    @property
    def cameras(self) -> np.ndarray:
        return self.plan.cameras

    @property
    def fixed(self) -> np.ndarray:
        return self.plan.fixed

    @property
    def ids(self) -> list:
        return list(self.plan.ids)

    @property
    def optics(self) -> list:
        return list(self.plan.optics)

    @property
    def constraints(self) -> Constraints:
        return self.plan.constraints

    @property
    def coverage_k(self) -> int:
        return self.plan.coverage_k

    @property
    def coverage_area(self):
        return self.plan.coverage_area

    @property
    def coverage_margin(self) -> float:
        return self.plan.coverage_margin


@dataclass(frozen=True, eq=False)
class Plan:
    """Everything needed to solve, score and hang a camera layout.

    Attributes
    ----------
    scenario : Scenario
        Field, model, raster, search range and the robot distribution.
    cameras : ndarray (N, 3)
        Camera positions (mm); N may be 0 (a plan not solved yet).
    fixed : ndarray (N,) bool
        Cameras the solver never moves.
    ids : tuple of int
    optics : tuple of Optic
        Lens and orientation per camera.
    constraints : Constraints
    coverage_k : int
        Required overlap: every point of the required area seen by k cameras.
    coverage_area : None, "raster" or (xmin, xmax, ymin, ymax)
        The required area (see :func:`camplan.core.vision.views.coverage_area`); None: the
        playing area.
    coverage_margin : float
        A camera counts (for coverage and in E''') only this far inside its view, mm
        (see :func:`camplan.core.vision.views.margin_tangents`): slack for hanging it.
    options : SolverOptions
    distribution_file : str or None
        Absolute path of the ``.npz`` the distribution was read from or saved to; None
        for a uniform distribution or one not saved yet.
    """

    scenario: Scenario
    cameras: np.ndarray = field(default_factory=lambda: np.empty((0, 3)))
    # Given as None (the defaults) or any sequence; once built, fixed is an (N,) bool
    # array, ids a tuple of int and optics a tuple of Optic.
    fixed: Any = None
    ids: Any = None
    optics: Any = None
    constraints: Constraints = field(default_factory=Constraints)
    coverage_k: int = 1
    options: SolverOptions = field(default_factory=SolverOptions)
    distribution_file: str | None = None
    coverage_area: Any = None
    coverage_margin: float = 0.0
    #: ssl-vision's requirements: every camera "ok" to calibrate, and the least overlap
    #: of neighbouring cameras across their tiles' edge (mm; None: none asked)
    require_calibration: bool = False
    min_seam_mm: float | None = None
    #: a venue's cameras as ssl-vision knows them (from its settings file or a log):
    #: (camera id, ssl-vision id) pairs, and how many cameras ssl-vision splits the field
    #: for; a camera not paired gets the id of the tile it sees most of
    ssl_vision_known: Any = ()
    ssl_vision_total: int | None = None

    def __post_init__(self):
        cams = np.asarray(self.cameras, dtype=float)
        if cams.size == 0:
            cams = np.empty((0, 3))
        else:
            cams = self.scenario.cameras_array(cams)
        cams.setflags(write=False)
        n = len(cams)
        fixed = (
            np.zeros(n, bool) if self.fixed is None else np.asarray(self.fixed, bool).reshape(-1)
        )
        if len(fixed) != n:
            raise ParameterError("fixed", f"{len(fixed)} fixed flags for {n} cameras")
        fixed = fixed.copy()
        fixed.setflags(write=False)
        ids = tuple(range(1, n + 1)) if self.ids is None else tuple(int(i) for i in self.ids)
        if len(ids) != n or len(set(ids)) != n:
            raise ParameterError("cameras", "ids must be unique, one per camera")
        optics = tuple(optics_list(None if self.optics is None else list(self.optics), n))
        k = coverage_k(self.coverage_k)
        area = coverage_area(self.coverage_area)
        margin = coverage_margin(self.coverage_margin)
        if isinstance(area, tuple):  # coverage is judged on the raster's points only
            r, tol = self.scenario.raster, self.scenario.raster.step
            if (area[0] < r.xmin - tol or area[1] > r.xmax + tol or area[2] < r.ymin - tol
                    or area[3] > r.ymax + tol):  # fmt: skip
                raise ParameterError(
                    "coverage.area",
                    "x {:g}..{:g}, y {:g}..{:g} reaches beyond the raster (x {:g}..{:g}, "
                    "y {:g}..{:g} mm): coverage is judged on its points only".format(
                        *area, r.xmin, r.xmax, r.ymin, r.ymax),
                )  # fmt: skip
        if not isinstance(self.constraints, Constraints):
            raise ParameterError("constraints", "must be a Constraints value")
        if not isinstance(self.require_calibration, bool):
            raise ParameterError("require_calibration", "must be true or false")
        seam = self.min_seam_mm
        if seam is not None:
            seam = number("min-seam", seam, low=-5000.0, high=5000.0,
                          what="a number of mm from -5000 to 5000")  # fmt: skip
            object.__setattr__(self, "min_seam_mm", float(seam))
        known = known_ids(self.ssl_vision_known, ids)
        total = self.ssl_vision_total
        if total is not None:
            total = whole("ssl_vision.venue_cameras_total", total, 1, 64)
        object.__setattr__(self, "ssl_vision_known", known)
        object.__setattr__(self, "ssl_vision_total", total)
        df = self.distribution_file
        if df is not None:
            df = str(Path(df).absolute())
        if self.scenario.distribution.source == "uniform":
            df = None
        for name, value in (
            ("cameras", cams),
            ("fixed", fixed),
            ("ids", ids),
            ("optics", optics),
            ("coverage_k", int(k)),
            ("coverage_area", area),
            ("coverage_margin", margin),
            ("distribution_file", df),
        ):
            object.__setattr__(self, name, value)

    # -- changing a plan (a plan is a value: every change makes a new one) ------------------
    def replace(self, **changes) -> Plan:
        """A new plan with ``changes`` (any attribute); the rest is kept."""
        if "cameras" in changes and "fixed" not in changes:
            n = len(np.asarray(changes["cameras"]).reshape(-1, 3))
            if n != len(self.cameras):
                changes.setdefault("fixed", None)
                changes.setdefault("ids", None)
                changes.setdefault("optics", self.optics_for(n))
        if "ids" in changes and "ssl_vision_known" not in changes:
            # renumbered: the venue's pairs no longer name its cameras; ids given: those
            # of its cameras still in the plan keep theirs
            new = changes["ids"]
            keep = set() if new is None else {int(i) for i in new}
            changes["ssl_vision_known"] = tuple(p for p in self.ssl_vision_known if p[0] in keep)
        return dataclasses.replace(self, **changes)

    def with_scenario(self, scenario: Scenario, distribution_file: str | None = None) -> Plan:
        """The same cameras and constraints in ``scenario``.

        The distribution file is kept while the distribution is the same grid.
        """
        df = distribution_file
        if df is None and scenario.distribution.sha256 == self.scenario.distribution.sha256:
            df = self.distribution_file
        return self.replace(scenario=scenario, distribution_file=df)

    def optics_for(self, n: int) -> tuple:
        """Optics for ``n`` cameras: the plan's own in order, then for added cameras the
        lens the plan's cameras share (or, when they differ, the most common one)."""
        own = list(self.optics[:n])
        if len(own) < n:
            own += [self.shared_optic()] * (n - len(own))
        return tuple(own)

    def problem(self, n_cameras: int | None = None, new_optic: Optic | None = None) -> Problem:
        """What a solve of this plan for ``n_cameras`` (default its own count, fixed
        cameras included) is asked: its scenario, its fixed cameras, every slot's optic
        (each camera keeps its own; added cameras get ``new_optic``, or the one the free
        cameras share: :meth:`shared_optic`), its constraints and requirements, and its
        solver options' pose, robust objective and turns."""
        n = self.n_cameras if n_cameras is None else n_cameras
        n = whole("n_cameras", n, 1, MAX_CAMERAS)
        fixed = self.fixed
        n_fixed = int(fixed.sum())
        if n_fixed > n:
            more = f"{n_fixed} cameras are fixed, more than the {n} asked for"
            raise ParameterError("cameras", more)
        fixed_optics = [o for o, f in zip(self.optics, fixed) if f]
        free_optics = [o for o, f in zip(self.optics, fixed) if not f]
        extra = new_optic if new_optic is not None else self.shared_optic()
        free_optics = (free_optics + [extra] * n)[: n - n_fixed]
        o = self.options
        return Problem(
            scenario=self.scenario,
            fixed=self.cameras[fixed],
            optics=tuple(fixed_optics + free_optics),
            fixed_ids=tuple(i for i, f in zip(self.ids, fixed) if f),
            constraints=self.constraints,
            coverage=self.coverage_k,
            coverage_area=self.coverage_area,
            coverage_margin=self.coverage_margin,
            pose=o.pose,
            robust=o.robust,
            turns=not o.keep_orientation,
        )

    def shared_optic(self) -> Optic:
        """The optic of the plan's free cameras: the one they share, else the most common."""
        free = [o for o, f in zip(self.optics, self.fixed) if not f] or list(self.optics)
        if not free:
            return Optic()
        return Counter(free).most_common(1)[0][0]

    @property
    def distribution_note(self) -> str:
        """ "" for a robot distribution of both teams' robots (or a uniform one); else what
        it holds, in words (see :meth:`Distribution.fewer_robots_words`): said wherever
        the plan is used on it, the command line's warnings, the window, the sheet."""
        d = self.scenario.distribution
        words = d.fewer_robots_words(self.scenario.field.robots_per_team)
        return f"the robot distribution {d.source!r} {words}" if words else ""

    @property
    def n_cameras(self) -> int:
        return len(self.cameras)

    @property
    def has_lenses(self) -> bool:
        return any(o.lens is not None for o in self.optics)

    @property
    def distribution(self) -> Distribution:
        return self.scenario.distribution

    # -- file ---------------------------------------------------------------------------------
    def to_dict(self, path=None) -> dict:
        """The problem part of the plan file; ``path`` is where the file will be written
        (the distribution's path is stored relative to it when it lies beside or below)."""
        sc = self.scenario
        d = sc.to_dict()
        dist = dict(d["distribution"])
        dist["path"] = relative_path(self.distribution_file, path)
        return {
            "format": FORMAT,
            "version": VERSION,
            "field": d["field"],
            "model": d["model"],
            "distribution": dist,
            "cameras": [
                {
                    "id": cid,
                    "x": rounded(c[0]),
                    "y": rounded(c[1]),
                    "z": rounded(c[2]),
                    "fixed": bool(f),
                    "lens": None if o.lens is None else o.lens.to_dict(),
                    "orientation": o.orientation.to_dict(),
                }
                for cid, c, f, o in zip(self.ids, self.cameras, self.fixed, self.optics)
            ],
            "constraints": self.constraints.to_dict(),
            "coverage": {
                "k": self.coverage_k,
                "area": area_json(self.coverage_area),
                "margin_mm": self.coverage_margin,
            },
            "options": self.options.to_dict(),
            "ssl_vision": {
                "require_calibration": self.require_calibration,
                "min_seam_mm": self.min_seam_mm,
                **(
                    {
                        "venue_ids": {str(c): s for c, s in self.ssl_vision_known},
                        "venue_cameras_total": self.ssl_vision_total,
                    }
                    if self.ssl_vision_known
                    else {}
                ),  # fmt: skip
            },
        }

    def ssl_vision_ids(self) -> list:
        """Per camera, the ssl-vision id the venue gave it (None: to be assigned)."""
        known = dict(self.ssl_vision_known)
        return [known.get(int(c)) for c in self.ids]

    @classmethod
    def from_dict(
        cls,
        data,
        *,
        where: str = "plan",
        base_dir=None,
        distribution: Distribution | None = None,
        uniform: bool = False,
        warnings: list | None = None,
    ) -> Plan:
        """Read a plan (version 1 or 2); a bad key raises FileFormatError naming it.

        ``distribution`` or ``uniform`` replace the distribution the file names.
        ``warnings`` (a list) receives what was read but not trusted.
        """
        r = Reader(where)
        warnings = [] if warnings is None else warnings
        if not isinstance(data, dict):
            r.fail("", "the top level must be a JSON object")
        if data.get("format") != FORMAT:
            r.fail("format", f"must be {FORMAT!r}, got {data.get('format')!r}")
        version = data.get("version")
        if isinstance(version, bool) or version not in READABLE_VERSIONS:
            r.fail(
                "version",
                f"version {version!r} is not supported (this camplan reads versions "
                f"{', '.join(map(str, READABLE_VERSIONS))})",
            )
        fd = r.obj(data, "field")
        try:
            fld = Field.from_dict(fd)
        except (CamplanError, TypeError) as e:
            r.fail("field", str(e))
        md = r.obj(data, "model")
        try:
            model = Model(
                **{k: r.num(md, k, "model") for k in ("r_R", "z_R", "r_B", "camera_height")}
            )
            area = r.obj(md, "area", "model")
            xmin, xmax, ymin, ymax = (
                r.num(area, k, "model.area") for k in ("xmin", "xmax", "ymin", "ymax")
            )
            raster = Raster(xmin, xmax, ymin, ymax, step=r.num(md, "grid_step", "model"))
            srd = r.obj(md, "search_range", "model")
            sr = SearchRange(
                *(r.num(srd, k, "model.search_range") for k in ("xmin", "xmax", "ymin", "ymax"))
            )
        except FileFormatError:
            raise
        except CamplanError as e:
            r.fail("model", str(e))
        dd = r.obj(data, "distribution")
        dist, dist_file = read_distribution(
            dd, version, where, base_dir, distribution, uniform, warnings
        )
        if distribution is not None and dist is not None:
            # a distribution given for the plan's own: it must lie on the plan's raster
            # area (any step), else coverage would be checked on its raster alone
            problem = dist.area_problem((raster.xmin, raster.xmax, raster.ymin, raster.ymax),
                                        fld.name)  # fmt: skip
            if problem:
                raise ParameterError("distribution", problem)
        try:
            sc = Scenario(fld, model, raster if dist is None else dist.raster, dist, sr)
        except CamplanError as e:
            r.fail("distribution", str(e))
        cams = data.get("cameras")
        if not isinstance(cams, list) or not cams:
            r.fail("cameras", "must be a non-empty list")
        if len(cams) > MAX_CAMERAS:
            r.fail("cameras", f"{len(cams)} cameras, more than the limit of {MAX_CAMERAS}")
        xyz, fixed, ids, optics = [], [], [], []
        for i, c in enumerate(cams):
            key = f"cameras[{i}]"
            if not isinstance(c, dict):
                r.fail(key, "must be an object")
            try:
                lens = None if c.get("lens") is None else lens_of(c["lens"], f"{key}.lens")
            except CamplanError as e:
                r.fail(f"{key}.lens", str(e))
            try:
                ori = (
                    DOWN
                    if c.get("orientation") is None
                    else Orientation.from_dict(c["orientation"], f"{key}.orientation")
                )
            except ParameterError as e:
                r.fail(e.name if hasattr(e, "name") else f"{key}.orientation",
                       str(e).split(": ", 1)[-1])  # fmt: skip
            optics.append(Optic(lens, ori))
            xyz.append([r.num(c, k, key) for k in ("x", "y", "z")])
            f = c.get("fixed", False)
            if not isinstance(f, bool):
                r.fail(f"{key}.fixed", f"must be true or false, got {f!r}")
            fixed.append(f)
            cid = c.get("id", i + 1)
            if isinstance(cid, bool) or not isinstance(cid, int) or not 0 <= cid < 10**9:
                r.fail(f"{key}.id", f"must be a whole number, got {cid!r}")
            ids.append(cid)
        try:
            cons = Constraints.from_dict(data.get("constraints"))
        except CamplanError as e:
            r.fail("constraints", str(e))
        except (TypeError, ValueError) as e:
            r.fail("constraints", f"malformed ({e})")
        cov = data.get("coverage") or {}
        k = cov.get("k", 1) if isinstance(cov, dict) else 1
        try:
            k = coverage_k(k)
        except ParameterError as e:
            r.fail("coverage.k", str(e))
        cov_area = None
        try:
            cov_area = coverage_area(cov.get("area") if isinstance(cov, dict) else None)
        except ParameterError as e:
            r.fail("coverage.area", str(e).split(": ", 1)[-1])
        cov_margin = 0.0
        try:
            cov_margin = coverage_margin(
                cov.get("margin_mm", 0.0) if isinstance(cov, dict) else 0.0
            )
        except ParameterError as e:
            r.fail("coverage.margin_mm", str(e).split(": ", 1)[-1])
        opts_d = data.get("options")
        if opts_d is None and isinstance(data.get("solver"), dict):
            # Version 1 kept only what the last run used.
            s = data["solver"]
            opts_d = {k: s[k] for k in ("seed", "restarts") if k in s}
        try:
            options = SolverOptions.from_dict(opts_d)
        except CamplanError as e:
            r.fail("options", str(e))
        sv = data.get("ssl_vision") or {}
        if not isinstance(sv, dict):
            r.fail("ssl_vision", "must be an object")
        require = sv.get("require_calibration", False)
        if not isinstance(require, bool):
            r.fail("ssl_vision.require_calibration", f"must be true or false, got {require!r}")
        seam = sv.get("min_seam_mm")
        if seam is not None:
            try:
                seam = number("min_seam_mm", seam, low=-5000.0, high=5000.0,
                              what="a number of mm from -5000 to 5000")  # fmt: skip
            except ParameterError as e:
                r.fail("ssl_vision.min_seam_mm", str(e).split(": ", 1)[-1])
        venue_ids = sv.get("venue_ids") or {}
        known: list = []
        if not isinstance(venue_ids, dict):
            r.fail("ssl_vision.venue_ids", "must be an object: camera id -> ssl-vision id")
        for key, sid in venue_ids.items():
            if not (str(key).isdigit() and isinstance(sid, int) and not isinstance(sid, bool)
                    and 0 <= sid < 64):  # fmt: skip
                r.fail(f"ssl_vision.venue_ids.{key}", f"must be an ssl-vision id 0..63 of a "
                       f"camera id, got {sid!r}")  # fmt: skip
            known.append((int(key), sid))
        total = sv.get("venue_cameras_total")
        if total is not None and not (isinstance(total, int) and 1 <= total <= 64):
            r.fail("ssl_vision.venue_cameras_total", f"must be 1..64 cameras, got {total!r}")
        try:
            return cls(
                sc,
                np.array(xyz),
                np.array(fixed),
                tuple(ids),
                tuple(optics),
                cons,
                k,
                options,
                dist_file,
                cov_area,
                cov_margin,
                require,
                seam,
                tuple(known),
                total,
            )
        except CamplanError as e:
            r.fail("cameras", str(e))
