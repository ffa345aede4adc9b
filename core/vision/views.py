"""What a set of real cameras sees: risk with limited views, coverage, pixel density.

Inputs are the cameras (N, 3) and their optics: a list of (Lens or None, Orientation)
per camera. A camera with no lens sees the whole raster area (the paper's assumption),
so every earlier layout means what it meant.

Coverage is judged on the plane of the ball's centre (z = r_B). A raster point is a
coverage hole when fewer than k cameras see it; holes count inside the required area
(default: the playing area). Coverage is a requirement over the field, not a price paid
where robots stood: a hole is weighted by the area it leaves unseen (every raster point
the same, 1 / the raster's point count), never by the robot distribution P_R, so that a
distribution with zeros cannot buy holes. In the objective every missing camera at a
required point costs ``hole_mm`` (1000 mm) plus ``lam`` (1) times how far in mm the
point lies outside the view of the nearest camera that misses it (the gradient that
closes the hole), both times the point's area weight and times the requirement's
``weight``. The objective the solver minimises and every report gives is at
:data:`REQUIRED_WEIGHT`. The solver's descent gets there by a continuation: while a
layout still has holes it descends again with the slope (the pull over the holes) at
each weight of :data:`COVERAGE_WEIGHTS` in turn, the per-point step kept light (a
staircase that heavy stalls the line search); restarts are ranked layouts without holes
first, and a search from a layout without holes never accepts one with holes. A layout
without holes has objective = E'''. E''' itself is reported over the points that are
seen; points outside the required area that no camera sees are scored by the nearest
camera as in the paper, so that a layout gains nothing by not seeing the margins.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from camplan.core.errors import ParameterError
from camplan.core.kernels import labels as label_kernels
from camplan.core.kernels import views as view_kernels
from camplan.core.kernels.convention import (
    Coverage,
    Shadows,
    columns,
    from_kernel,
    optics_arrays,
    to_kernel,
)
from camplan.core.model.camera import DOWN, Lens, Orientation
from camplan.core.model.scenario import Scenario
from camplan.core.validate import coverage_k
from camplan.core.vision.risk import risk_map

HOLE_MM = 1000.0
LAMBDA = 1.0
#: The coverage requirement's weight in the objective: one per cent of the raster left
#: unseen by one camera costs 0.01 * 1000 mm * 1000 = 10 m, far above any E''' (mm).
REQUIRED_WEIGHT = 1000.0
#: The solver's continuation: the slope's weights it descends at in turn while holes
#: remain, with the step at STAGE_STEP_WEIGHT (measured on seven organiser cases, the
#: step raised with the slope closed the same holes and ended at a higher E''' in 3).
COVERAGE_WEIGHTS = (1.0, 10.0, 100.0, REQUIRED_WEIGHT)
STAGE_STEP_WEIGHT = 1.0
#: A layout with a camera failed is allowed holes: its objective (``--robust``, the
#: failure table) prices them at the continuation's lightest weight.
FAILURE_WEIGHT = COVERAGE_WEIGHTS[0]
MIN_BALL_PX = 6.0
#: The solver keeps this much further inside the views than the plan's margin asks, so
#: that the layout it hands out still meets its coverage once its positions are rounded to
#: the file's 0.001 mm (an optimum otherwise sits exactly on a view's edge).
SOLVER_SLACK_MM = 1.0
#: The largest margin a plan may ask for (mm).
MAX_MARGIN_MM = 5000.0


def coverage_margin(value) -> float:
    """A plan's margin inside the views (mm, ``coverage.margin_mm``): a finite number from 0
    to :data:`MAX_MARGIN_MM`; ParameterError naming ``coverage.margin_mm`` otherwise."""
    try:
        m = float(value)
    except (TypeError, ValueError):
        raise ParameterError("coverage.margin_mm", f"{value!r}: give a distance in mm") from None
    if isinstance(value, bool) or not np.isfinite(m) or not 0.0 <= m <= MAX_MARGIN_MM:
        raise ParameterError(
            "coverage.margin_mm", f"{value!r}: give a distance from 0 to {MAX_MARGIN_MM:g} mm"
        )
    return m


def margin_tangents(TU, TV, LIM, cz, h: float, margin: float):
    """The half-angle tangents of each camera's view less a margin of ``margin`` mm: both
    scaled by 1 - margin / ((cz - h) min(TU, TV)), which for a camera looking straight down
    takes ``margin`` mm off the footprint's shorter half-width on the plane z = h (and a
    little more off the longer); about so for a tilted one. A camera without a lens (LIM
    false) is unchanged."""
    if margin <= 0.0:
        return TU, TV
    depth = np.maximum(np.asarray(cz, float) - h, 1e-9)
    scale = 1.0 - margin / (depth * np.minimum(TU, TV))
    scale = np.where(LIM, np.clip(scale, 1e-6, 1.0), 1.0)
    return np.ascontiguousarray(TU * scale), np.ascontiguousarray(TV * scale)


@dataclass(frozen=True)
class Optic:
    lens: Lens | None = None
    orientation: Orientation = DOWN

    @property
    def limited(self) -> bool:
        return self.lens is not None or not self.orientation.is_down


def optics_list(optics, n: int) -> list[Optic]:
    """Normalise ``optics`` (None, one Optic/Lens for all, or a list) to n Optic."""
    if optics is None:
        return [Optic()] * n
    if isinstance(optics, Lens):
        return [Optic(optics)] * n
    if isinstance(optics, Optic):
        return [optics] * n
    out = [
        o if isinstance(o, Optic) else Optic(o) if isinstance(o, Lens) or o is None else Optic(*o)
        for o in optics
    ]
    if len(out) != n:
        raise ParameterError("optics", f"{len(out)} optics for {n} cameras")
    return out


def any_limited(optics: list[Optic]) -> bool:
    return any(o.lens is not None for o in optics)


def kernel_arrays(optics: list[Optic]):
    """The optics as the kernels take them (:func:`.kernels.convention.optics_arrays`)."""
    return optics_arrays(optics)


def camera_inputs(sc: Scenario, cameras, optics):
    """Validated cameras (N, 3), their x, y, z columns (contiguous) and the optics arrays."""
    cams = sc.cameras_array(cameras)
    opt = optics_list(optics, len(cams))
    return cams, opt, columns(cams), optics_arrays(opt)


#: Named required areas (a plan's ``coverage.area``): the default, and the whole raster.
AREA_NAMES = {
    "playing": "the playing area",
    "raster": "the whole raster area (the playing area and its margins)",
}


def coverage_area(value):
    """A required area as a plan holds it: None (the playing area), ``"raster"``, or a
    rectangle (xmin, xmax, ymin, ymax) in mm; ``"playing"`` is None. Raises
    ParameterError naming ``coverage.area`` for anything else."""
    if value is None or value == "playing":
        return None
    if isinstance(value, str):
        if value in AREA_NAMES:
            return value
        raise ParameterError(
            "coverage.area",
            f"{value!r}: give playing, raster or XMIN,XMAX,YMIN,YMAX (mm)",
        )
    try:
        rect = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise ParameterError(
            "coverage.area", f"{value!r}: give playing, raster or XMIN,XMAX,YMIN,YMAX (mm)"
        ) from None
    if len(rect) != 4 or not all(np.isfinite(rect)) or max(map(abs, rect)) > 200_000:
        raise ParameterError(
            "coverage.area", f"{value!r}: four finite numbers XMIN,XMAX,YMIN,YMAX (mm)"
        )
    if not (rect[0] < rect[1] and rect[2] < rect[3]):
        shown = ",".join(f"{v:g}" for v in rect)
        raise ParameterError("coverage.area", f"{shown}: needs XMIN < XMAX and YMIN < YMAX")
    return rect


def area_rect(sc: Scenario, area=None) -> tuple[float, float, float, float]:
    """The rectangle (xmin, xmax, ymin, ymax) of a required area (see :func:`coverage_area`)."""
    area = coverage_area(area)
    if area is None:
        return sc.field.playing_area
    if area == "raster":
        r = sc.raster
        return (r.xmin, r.xmax, r.ymin, r.ymax)
    return area


def area_words(area=None) -> str:
    """A required area in words: "the playing area", or its rectangle."""
    area = coverage_area(area)
    if area is None or isinstance(area, str):
        return AREA_NAMES[area or "playing"]
    x0, x1, y0, y1 = area
    return f"the area x {x0:g}..{x1:g}, y {y0:g}..{y1:g} mm"


def required_mask(sc: Scenario, area=None) -> np.ndarray:
    """(nx, ny) bool: raster points where coverage is required (default the playing area;
    ``area`` as :func:`coverage_area` takes it)."""
    xmin, xmax, ymin, ymax = area_rect(sc, area)
    x, y = sc.raster.x, sc.raster.y
    tol = sc.raster.step * 1e-6
    in_x = (x >= xmin - tol) & (x <= xmax + tol)
    in_y = (y >= ymin - tol) & (y <= ymax + tol)
    return in_x[:, None] & in_y[None, :]


def unchecked_share(sc: Scenario, area=None) -> float:
    """The share of the required ``area`` (see :func:`coverage_area`) that lies outside
    the raster's cells, where coverage cannot be checked: 0 when the raster reaches over
    it (the raster area is the field and its margins), more when the raster is another
    field's (a plan made before camplan refused a distribution of another field)."""
    x0, x1, y0, y1 = area_rect(sc, area)
    r = sc.raster
    h = r.step / 2
    cx0, cx1 = max(x0, r.x[0] - h), min(x1, r.x[-1] + h)
    cy0, cy1 = max(y0, r.y[0] - h), min(y1, r.y[-1] + h)
    inside = max(cx1 - cx0, 0.0) * max(cy1 - cy0, 0.0)
    whole = (x1 - x0) * (y1 - y0)
    share = 1.0 - inside / whole if whole > 0 else 0.0
    return share if share > 1e-9 else 0.0


def hole_weights(req: np.ndarray) -> np.ndarray:
    """(nx, ny): each required raster point's share of the area (1 / the raster's point
    count: the weight a uniform P_R gives it), 0 elsewhere; holes are priced by it."""
    return req.astype(float) / max(req.size, 1)


class ViewValue(NamedTuple):
    """What :class:`ViewObjective` gives for a layout: ``risk`` (E''' over the points some
    camera sees, mm), ``objective`` (with the price of the holes), its gradient ``gx``,
    ``gy``, ``gz`` by the cameras' x, y, z, ``short`` (the hole weight of the required
    points seen by too few cameras)."""

    risk: float
    objective: float
    gx: np.ndarray
    gy: np.ndarray
    gz: np.ndarray
    short: float


class TurnedValue(NamedTuple):
    """:class:`ViewValue` and ``ga`` (n, 9), the objective's gradient by the cameras' axes
    u, v and a (:meth:`ViewObjective.with_axes`)."""

    risk: float
    objective: float
    gx: np.ndarray
    gy: np.ndarray
    gz: np.ndarray
    short: float
    ga: np.ndarray


class ViewObjective:
    """Kernel inputs for E''' with limited views, prepared once per solve.

    ``weight`` prices the coverage requirement (see the module's docstring); the default
    is the price every report uses, :meth:`at` gives the same inputs at another price.
    """

    def __init__(
        self,
        sc: Scenario,
        optics: list[Optic],
        k: int = 1,
        area=None,
        hole_mm: float = HOLE_MM,
        lam: float = LAMBDA,
        weight: float = REQUIRED_WEIGHT,
        margin: float = 0.0,
    ):
        self.sc = sc
        self.k = coverage_k(k)
        self.h = sc.model.r_B
        self.hole_mm = float(hole_mm)
        self.lam_mm = float(lam)
        self.arrays = kernel_arrays(optics)
        self.area = coverage_area(area)  # as the reports hold it
        req = required_mask(sc, area)
        self.RW = to_kernel(hole_weights(req), sc.kernel.pad)
        self.req = req
        self.margin = float(margin)  # a camera counts only this far inside its view (mm)
        self._price(weight)

    def _price(self, weight: float, step_weight: float | None = None) -> None:
        self.weight = float(weight)
        self.step_weight = self.weight if step_weight is None else float(step_weight)
        self.hole = self.hole_mm * self.step_weight
        self.lam = self.lam_mm * self.weight

    def at(self, weight: float, step_weight: float | None = None) -> ViewObjective:
        """The same objective with the requirement priced at ``weight``; ``step_weight``
        (default ``weight``) prices the per-point step apart from the slope."""
        new = object.__new__(ViewObjective)
        new.__dict__.update(self.__dict__)
        new._price(weight, step_weight)
        return new

    def with_optics(self, optics: list[Optic]) -> ViewObjective:
        """The same objective for other ``optics`` (one per camera): the required area
        and its weights are kept, not made again."""
        new = object.__new__(ViewObjective)
        new.__dict__.update(self.__dict__)
        new.arrays = kernel_arrays(optics)
        return new

    @property
    def at_required(self) -> bool:
        return self.weight == REQUIRED_WEIGHT and self.step_weight == REQUIRED_WEIGHT

    def __call__(self, cams: np.ndarray, want_grad: bool = True) -> ViewValue:
        """E''', the objective, its gradient by x, y, z and the short mass of ``cams``
        (see the kernel)."""
        v = self.arrays
        return ViewValue(*self.with_axes(cams, v.U, v.V, v.AX, want_grad=want_grad)[:6])

    def seen(self, cams: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """What ``cams`` see (raster shape): how many cameras see each point, the size of
        a pixel there (mm, inf where none sees it), and the share of the required area's
        points seen by at least k cameras (1.0: coverage met)."""
        sc, views = self.sc, self.arrays
        TU, TV = margin_tangents(views.TU, views.TV, views.LIM, cams[:, 2], self.h, self.margin)
        count, mmpx = view_kernels.view_maps(
            sc.kernel.xr, sc.kernel.yr, columns(cams), views._replace(TU=TU, TV=TV), self.h
        )
        count = from_kernel(count, sc.kernel.nx)
        mmpx = from_kernel(mmpx, sc.kernel.nx)
        req = self.req
        return count, mmpx, float(np.mean(count[req] >= self.k)) if req.any() else 1.0

    def report(self, cams: np.ndarray, ball_px_threshold: float = MIN_BALL_PX) -> ViewReport:
        """``cams`` scored: E''', the objective, coverage, holes and pixels (see
        :func:`view_report`)."""
        sc = self.sc
        got = self(cams, want_grad=False)
        count, mmpx, share = self.seen(cams)
        req, k = self.req, self.k
        ii, jj = np.nonzero(req & (count < k))
        holes = np.column_stack([sc.raster.x[ii], sc.raster.y[jj]])
        play = required_mask(sc, None)
        seen_play = play & np.isfinite(mmpx)
        worst = float(np.max(mmpx[seen_play])) if seen_play.any() else None
        ball = 2 * sc.model.r_B / worst if worst else None
        return ViewReport(
            float(got.risk),
            float(got.objective),
            int(k),
            share,
            count,
            holes,
            float(got.short),
            mmpx,
            worst,
            ball,
            ball_px_threshold,
            self.area,
            float(self.margin),
            req,
            sc,
            unchecked_share(sc, self.area),
        )

    def with_axes(self, cams: np.ndarray, U, V, AX, want_grad: bool = True) -> TurnedValue:
        """As calling it, with the cameras' axes (n, 3) each given (a camera turned), and
        the objective's gradient by the axes (``ga``, n by 9: u, v, a)."""
        v = self.arrays
        TU, TV = margin_tangents(v.TU, v.TV, v.LIM, cams[:, 2], self.h, self.margin)
        sc = self.sc
        A, B, dA = sc.model.coefficients(cams[:, 2])
        return TurnedValue(*view_kernels.risk_fov_value_grad(
            sc.kernel.xr,
            sc.kernel.yr,
            sc.kernel.PT,
            columns(cams),
            Shadows(A, B, dA, dA * sc.model.r_R),
            v._replace(U=U, V=V, AX=AX, TU=TU, TV=TV),
            self.h,
            Coverage(self.RW, self.k, self.hole, self.lam),
            want_grad,
        ))  # fmt: skip


@dataclass(frozen=True)
class HoleRegion:
    """One connected patch of coverage holes (raster points of the required area seen by
    fewer than k cameras, 4-neighbours joined) and where it lies on the field."""

    points: int
    share: float  # of the required area's raster points
    extent: tuple[float, float, float, float]  # xmin, xmax, ymin, ymax of its points (mm)
    place: str  # where it lies, in words ("the +x goal mouth", "the (-x, +y) corner", ...)
    goal_mouth: bool  # it reaches into a goal mouth

    def to_dict(self) -> dict:
        return {
            "points": self.points,
            "share": round(self.share, 6),
            "extent": [float(v) for v in self.extent],
            "place": self.place,
            "goal_mouth": self.goal_mouth,
        }

    @property
    def at(self) -> str:
        """The place after a verb: "at the +x goal mouth", "along the -y touch line"."""
        return f"at {self.place}" if self.place.startswith("the ") else self.place

    def words(self) -> str:
        x0, x1, y0, y1 = self.extent
        x = f"x {x0:g}" if x0 == x1 else f"x {x0:g}..{x1:g}"
        y = f"y {y0:g}" if y0 == y1 else f"y {y0:g}..{y1:g}"
        return f"{self.place} ({self.points} point{'s' if self.points != 1 else ''}, {x}, {y} mm)"


def _components(mask: np.ndarray) -> list[np.ndarray]:
    """The 4-connected components of a boolean (nx, ny) mask, each as (M, 2) indices, in
    the order of their first point (the kernel's labels)."""
    labels, count = label_kernels.label_components(np.ascontiguousarray(mask, dtype=np.bool_))
    ii, jj = np.nonzero(labels >= 0)
    lab = labels[ii, jj]
    order = np.argsort(lab, kind="stable")
    ii, jj, lab = ii[order], jj[order], lab[order]
    cuts = np.searchsorted(lab, np.arange(1, count))
    return [np.column_stack([a, b]) for a, b in zip(np.split(ii, cuts), np.split(jj, cuts))]


def _place(
    sc: Scenario,
    x0: float,
    x1: float,
    y0: float,
    y1: float,
    mouths: tuple[str, ...] = (),
    fill: float = 1.0,
) -> str:
    """Where the extent x0..x1, y0..y1 lies on the field, in words; ``mouths``: the ends
    ("+x", "-x") whose goal mouth the patch reaches; ``fill``: the share of the extent's
    raster points that are in the patch (a ring round the field fills little of it)."""
    f = sc.field
    hl, hw = f.length / 2, f.width / 2
    near = 1.5 * sc.raster.step
    ends = [s for s, hit in (("+x", x1 >= hl - near), ("-x", x0 <= -hl + near)) if hit]
    sides = [s for s, hit in (("+y", y1 >= hw - near), ("-y", y0 <= -hw + near)) if hit]
    mouth_words = (
        ", both goal mouths" if len(mouths) == 2 else f", the {mouths[0]} goal mouth" if mouths
        else ""
    )  # fmt: skip
    wide, deep = x1 - x0, y1 - y0  # along the touch lines, along the goal lines
    if len(ends) == 2 and len(sides) == 2:  # from every line of the field to the others
        if fill >= 0.9:
            return "the whole field" + mouth_words
        if fill < 0.35:  # (before: the outline of the field was "all round the field")
            return "round the edge of the field, along all four of its lines" + mouth_words
        return "most of the field" + mouth_words
    if len(sides) == 2 and not ends and wide < hl:  # from touch line to touch line
        # (before: a strip along the halfway line was "at the +y touch line")
        if abs(x0 + x1) / 2 <= max(near, 0.05 * f.length):
            return "along the halfway line, from touch line to touch line" + mouth_words
        return "across the field, from touch line to touch line" + mouth_words
    if len(mouths) == 2:
        return "along the field, from goal to goal" + mouth_words
    if mouths:
        end = mouths[0]
        whole = y1 - y0 >= f.width - 2 * near and len(ends) == 1
        # a patch much wider than the mouth along the goal line is named by where it lies,
        # reaching into the mouth (before: a quarter of the field was "the -x goal mouth")
        big = y1 - y0 > 1.5 * f.goal_width + near
        if whole or not big:
            return f"the {end} goal mouth" + (f", the whole {end} goal line" if whole else "")
        return _place(sc, x0, x1, y0, y1, (), fill) + f", reaching into the {end} goal mouth"
    if ends and (deep >= hw or (deep > 4 * wide and len(ends) == 1)):
        return f"along the {ends[0]} goal line"
    if sides and (wide >= hl or (wide > 4 * deep and len(sides) == 1)):
        return f"along the {sides[0]} touch line"
    if len(ends) == 1 and len(sides) == 1:
        return f"the ({ends[0]}, {sides[0]}) corner"
    if ends:
        return f"at the {ends[0]} goal line"
    if sides:
        return f"at the {sides[0]} touch line"
    return f"inside the field around ({(x0 + x1) / 2:.0f}, {(y0 + y1) / 2:.0f}) mm"


def hole_regions(sc: Scenario, holes: np.ndarray, required: int) -> list[HoleRegion]:
    """The connected patches of ``holes`` ((nx, ny) bool) of a required area of
    ``required`` raster points, largest first, each with where it lies: a goal mouth (the
    goal's width, within a defense area's depth of its goal line), a corner, along a goal
    or touch line, or inside the field."""
    f = sc.field
    x, y = sc.raster.x, sc.raster.y
    out = []
    for comp in _components(holes):
        px, py = x[comp[:, 0]], y[comp[:, 1]]
        x0, x1, y0, y1 = float(px.min()), float(px.max()), float(py.min()), float(py.max())
        in_mouth = (np.abs(px) >= f.length / 2 - f.defense_depth) & (np.abs(py) <= f.goal_width / 2)
        hits = (("+x", (in_mouth & (px > 0)).any()), ("-x", (in_mouth & (px < 0)).any()))
        mouths = tuple(end for end, hit in hits if hit)
        box = (int(np.ptp(comp[:, 0])) + 1) * (int(np.ptp(comp[:, 1])) + 1)
        out.append(
            HoleRegion(
                len(comp),
                len(comp) / max(required, 1),
                (x0, x1, y0, y1),
                _place(sc, x0, x1, y0, y1, mouths, len(comp) / box),
                bool(mouths),
            )  # fmt: skip
        )
    out.sort(key=lambda r: (-r.points, r.extent))
    return out


@dataclass
class ViewReport:
    """Coverage and pixels of a layout with real cameras."""

    value: float  # E''' over the seen points (mm)
    objective: float  # E''' + the coverage requirement's price (mm): what the solver lowers
    k: int
    share: float  # fraction of the required area's raster points seen by >= k cameras
    counts: np.ndarray  # (nx, ny) cameras seeing each point
    holes: np.ndarray  # (M, 2) raster points of the required area seen by < k cameras
    short_mass: float  # area weight of those points (their share of the raster's points)
    mm_per_px: np.ndarray  # (nx, ny) best camera's mm per pixel (NaN: no lens sees it)
    worst_mm_per_px: float | None
    min_ball_px: float | None
    ball_px_threshold: float = MIN_BALL_PX
    area: Any = None  # the required area (see coverage_area); None: the playing area
    margin: float = 0.0  # a camera counted only this far inside its view (mm)
    required: np.ndarray | None = None  # (nx, ny) bool: the required area's points
    scenario: Scenario | None = field(default=None, repr=False, compare=False)
    #: the share of the required area outside the raster, where nothing is checked
    unchecked: float = 0.0

    @property
    def met(self) -> bool:
        """Every point of the required area is seen by at least k cameras, and the raster
        reaches over all of the area (a part it leaves out is not known to be seen)."""
        return not len(self.holes) and self.unchecked <= 0

    def regions(self) -> list[HoleRegion]:
        """Where the holes are (see :func:`hole_regions`), largest first."""
        if not len(self.holes) or self.scenario is None or self.required is None:
            return []
        return hole_regions(self.scenario, self.required & (self.counts < self.k),
                            int(self.required.sum()))  # fmt: skip

    def coverage_dict(self, max_holes: int = 20_000, max_regions: int = 20) -> dict:
        sc = self.scenario
        regions = self.regions()
        return {
            "k": self.k,
            "met": self.met,
            "area": None
            if self.area is None
            else (self.area if isinstance(self.area, str) else list(self.area)),  # fmt: skip
            "required_area": None if sc is None else list(area_rect(sc, self.area)),
            "margin_mm": self.margin,
            "share": round(self.share, 6),
            "unchecked_share": round(self.unchecked, 6),
            "hole_count": int(len(self.holes)),
            "holes": [[round(float(x), 1), round(float(y), 1)] for x, y in self.holes[:max_holes]],
            "holes_listed": int(min(len(self.holes), max_holes)),
            "hole_extent": None
            if not len(self.holes)
            else [
                float(self.holes[:, 0].min()),
                float(self.holes[:, 0].max()),
                float(self.holes[:, 1].min()),
                float(self.holes[:, 1].max()),
            ],
            "regions": [r.to_dict() for r in regions[:max_regions]],
            "region_count": len(regions),
        }

    def objective_at(self, weight: float) -> float:
        """The objective with the coverage requirement priced at ``weight`` (the price is
        linear in it): e.g. :data:`FAILURE_WEIGHT` for a layout with a camera failed."""
        return self.value + (self.objective - self.value) * float(weight) / REQUIRED_WEIGHT

    def pixels_dict(self) -> dict:
        d = {
            "worst_mm_per_px": None
            if self.worst_mm_per_px is None
            else round(self.worst_mm_per_px, 3),
            "min_ball_px": None if self.min_ball_px is None else round(self.min_ball_px, 2),
            "threshold_px": self.ball_px_threshold,
        }
        d["below_threshold"] = (
            self.min_ball_px is not None and self.min_ball_px < self.ball_px_threshold
        )
        return d


def view_report(
    sc: Scenario,
    cameras,
    optics,
    k: int = 1,
    area=None,
    ball_px_threshold: float = MIN_BALL_PX,
    margin: float = 0.0,
) -> ViewReport:
    """E''', coverage at overlap k over the required ``area`` (see :func:`coverage_area`;
    default the playing area) and pixel density of ``cameras`` with ``optics``; a camera
    counts only ``margin`` mm or more inside its view (see :func:`margin_tangents`)."""
    cams = sc.cameras_array(cameras)
    obj = ViewObjective(sc, optics_list(optics, len(cams)), k, coverage_area(area), margin=margin)
    return obj.report(cams, ball_px_threshold)


def coverage_share(
    sc: Scenario, cameras, optics, k: int = 1, area=None, margin: float = 0.0
) -> float:
    """The share of the required area's raster points (default the playing area) seen by
    at least k cameras: the ``share`` of :func:`view_report`, from the coverage map alone."""
    cams = sc.cameras_array(cameras)
    views = optics_arrays(optics_list(optics, len(cams)))
    TU, TV = margin_tangents(views.TU, views.TV, views.LIM, cams[:, 2], sc.model.r_B, margin)
    views = views._replace(TU=TU, TV=TV)
    count, _ = view_kernels.view_maps(
        sc.kernel.xr, sc.kernel.yr, columns(cams), views, sc.model.r_B
    )
    count = from_kernel(count, sc.kernel.nx)
    req = required_mask(sc, area)
    return float(np.mean(count[req] >= coverage_k(k))) if req.any() else 1.0


def min_fov_tiling(width: float, depth: float, n: int, height: float, plane: float = 0.0):
    """Tilings of a width x depth area by n straight-down cameras and the fov each needs.

    For every factorisation n = cols x rows, each camera sits above the centre of its
    tile; the fields of view that just cover the tile from ``height`` down to the plane
    z = ``plane`` are 2 atan(tile / 2 / (height - plane)). Returned sorted by the larger
    of the two angles, smallest first.
    """
    if height <= plane:
        raise ParameterError("height", f"{height:g} mm is not above the plane z = {plane:g}")
    out: list[dict[str, Any]] = []
    for cols in range(1, n + 1):
        if n % cols:
            continue
        rows = n // cols
        tw, td = width / cols, depth / rows
        hf = np.degrees(2 * np.arctan(tw / 2 / (height - plane)))
        vf = np.degrees(2 * np.arctan(td / 2 / (height - plane)))
        xs = -width / 2 + tw * (np.arange(cols) + 0.5)
        ys = -depth / 2 + td * (np.arange(rows) + 0.5)
        centres = [[float(x), float(y)] for y in ys for x in xs]
        out.append(
            {
                "cols": cols,
                "rows": rows,
                "hfov_deg": float(hf),
                "vfov_deg": float(vf),
                "cameras": centres,
            }
        )
    out.sort(key=lambda t: (max(t["hfov_deg"], t["vfov_deg"]), t["hfov_deg"]))
    return out


def risk_map_views(sc: Scenario, cameras, optics, margin: float = 0.0) -> np.ndarray:
    """(nx, ny): min_i d_i over the cameras that see each point; NaN where none does.

    The one risk map for any optics: with no limited view it is the paper's map
    (:func:`camplan.core.vision.risk.risk_map`), computed by its faster kernel.
    """
    cams, opt, cols, views = camera_inputs(sc, cameras, optics)
    if not any(o.limited for o in opt):
        return risk_map(sc, cams)[0]
    TU, TV = margin_tangents(views.TU, views.TV, views.LIM, cams[:, 2], sc.model.r_B, margin)
    A, B, _ = sc.model.coefficients(cams[:, 2])
    m = view_kernels.risk_fov_map(
        sc.kernel.xr, sc.kernel.yr, cols, A, B, views._replace(TU=TU, TV=TV), sc.model.r_B
    )
    return from_kernel(m, sc.kernel.nx)
