"""Where cameras may hang: truss lines, allowed regions, forbidden zones, spacing, snapping.

The solver honours every constraint. A camera on a truss line is parametrised by its
position t in [0, 1] along the line (and hangs at the truss height when it has one);
other cameras move in (x, y), are projected into the nearest allowed region and out of
forbidden zones after every step, and are pushed apart to the minimum spacing. Heights
move within ``height_range`` when one is given. After solving, positions can be snapped
to a mounting grid and the layout scored again.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import SupportsInt

import numpy as np

from camplan.core.errors import ParameterError
from camplan.core.validate import number, numbers

#: The words of each kind of finding, by its constraint id. ``{0}``, ``{1}``: the cameras'
#: numbers (1-based); ``{which}``: the truss, region or zone (1-based); ``{measure}``: the
#: figure measured (mm, or deg for an angle); ``{limit}``: the figure it is held to;
#: ``{detail}``: which end, side or angle.
FINDING_WORDS = {
    # violations: a constraint a layout breaks
    "off-trusses": "camera {0} is {measure:.0f} mm off the nearest truss",
    "off-truss": "camera {0} is {measure:.0f} mm off truss {which}",
    "outside-regions": "camera {0} lies outside every allowed region",
    "in-forbidden-zone": "camera {0} lies in forbidden zone {which}",
    "too-close": "cameras {0} and {1} are {measure:.0f} mm apart, less than {limit:g}",
    # active constraints: where a solved layout is held
    "truss-end": "camera {0} at the {detail} of truss {which}",
    "truss-piece-end": (
        "camera {0} at the {detail} of an allowed piece of truss {which} "
        "(next to a forbidden zone or region edge)"
    ),
    "height-limit": "camera {0} at the {detail} height ({measure:.0f} mm)",
    "search-range-edge": "camera {0} on the edge of the search range ({detail})",
    "region-boundary": "camera {0} on the boundary of allowed region {which}",
    "forbidden-zone-edge": "camera {0} on the edge of forbidden zone {which}",
    "min-spacing": "cameras {0} and {1} at the minimum spacing",
    "angle-limit": "camera {0}: {detail} at the end of its range ({measure:g} deg)",
}


class Finding(str):
    """What a constraint says of a layout, as data: ``constraint`` (a key of
    :data:`FINDING_WORDS`), the ``cameras`` it names (0-based), the truss, region or zone
    ``which`` (0-based), the ``measure`` and the ``limit`` it is held to, and a ``detail``
    (which end, side or angle). Its words are made from those by :data:`FINDING_WORDS`,
    and it is those words as a ``str`` (written to layout files and printed as they are);
    ``renumbered(remap)`` is the same finding after the cameras were put in another order.
    """

    constraint: str
    cameras: tuple[int, ...]
    which: int | None
    measure: float | None
    limit: float | None
    detail: str | None

    def __new__(
        cls,
        constraint: str,
        *cameras: SupportsInt,
        which: int | None = None,
        measure: float | None = None,
        limit: float | None = None,
        detail: str | None = None,
    ) -> Finding:
        nums = tuple(int(c) for c in cameras)
        words = FINDING_WORDS[constraint].format(
            *(c + 1 for c in nums),
            which=None if which is None else int(which) + 1,
            measure=measure,
            limit=limit,
            detail=detail,
        )
        self = super().__new__(cls, words)
        self.constraint = constraint
        self.cameras = nums
        self.which = None if which is None else int(which)
        self.measure = None if measure is None else float(measure)
        self.limit = None if limit is None else float(limit)
        self.detail = detail
        return self

    def _fields(self) -> dict:
        return {"which": self.which, "measure": self.measure, "limit": self.limit,
                "detail": self.detail}  # fmt: skip

    def renumbered(self, remap) -> Finding:
        """The finding with camera ``c`` called ``remap[c]`` (0-based)."""
        return Finding(self.constraint, *(remap[c] for c in self.cameras), **self._fields())

    def __reduce__(self):  # (pickled as a Finding: a str subclass has no state otherwise)
        return (_finding, (self.constraint, self.cameras, self._fields()))


def _finding(constraint: str, cameras: tuple, fields: dict) -> Finding:
    return Finding(constraint, *cameras, **fields)


@dataclass(frozen=True)
class Truss:
    """A straight line (mm) on which a camera can slide; ``z`` its height, if fixed."""

    x1: float
    y1: float
    x2: float
    y2: float
    z: float | None = None

    @classmethod
    def parse(cls, values) -> Truss:
        v = numbers("truss", values, (4, 5))
        return cls(*v)

    def __post_init__(self):
        for name in ("x1", "y1", "x2", "y2"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and abs(v) <= 1e6):
                raise ParameterError(
                    "truss", f"{name} = {v!r}: a coordinate within 1 km of the field (mm)"
                )

    @property
    def start(self):
        return np.array([self.x1, self.y1])

    @property
    def vector(self):
        return np.array([self.x2 - self.x1, self.y2 - self.y1])

    @property
    def length(self) -> float:
        return float(np.hypot(*self.vector))

    def at(self, t: float) -> np.ndarray:
        return self.start + t * self.vector

    def param(self, xy) -> float:
        """t of the point of the line nearest to ``xy``, clipped to [0, 1]."""
        d = self.vector
        L2 = float(d @ d)
        return 0.0 if L2 == 0 else float(np.clip((np.asarray(xy) - self.start) @ d / L2, 0, 1))

    def to_dict(self) -> dict:
        d = {"x1": self.x1, "y1": self.y1, "x2": self.x2, "y2": self.y2}
        if self.z is not None:
            d["z"] = self.z
        return d


@dataclass(frozen=True)
class Zone:
    """A convex polygon (counter-clockwise (M, 2) vertices, mm); rectangles from 4 numbers."""

    vertices: tuple

    @classmethod
    def rect(cls, xmin, ymin, xmax, ymax) -> Zone:
        if not (xmax > xmin and ymax > ymin):
            raise ParameterError("region", "needs xmin < xmax and ymin < ymax")
        return cls(((xmin, ymin), (xmax, ymin), (xmax, ymax), (xmin, ymax)))

    @classmethod
    def parse(cls, values) -> Zone:
        v = numbers("region", values, 4)
        return cls.rect(*v)

    @classmethod
    def from_dict(cls, d, where="region") -> Zone:
        if isinstance(d, dict) and "polygon" in d:
            pts = [tuple(numbers(where, p, 2)) for p in d["polygon"]]
            if len(pts) < 3:
                raise ParameterError(where, "a polygon needs at least 3 corners")
            poly = np.array(pts)
            area = 0.5 * np.sum(
                poly[:, 0] * np.roll(poly[:, 1], -1) - np.roll(poly[:, 0], -1) * poly[:, 1]
            )
            if area < 0:
                pts = pts[::-1]
            return cls(tuple(pts))
        if isinstance(d, dict):
            return cls.rect(
                *numbers(where, [d.get(k) for k in ("xmin", "ymin", "xmax", "ymax")], 4)
            )
        return cls.parse(d)

    @property
    def poly(self) -> np.ndarray:
        return np.asarray(self.vertices, dtype=float)

    def contains(self, p, tol=1e-9) -> bool:
        P = self.poly
        e = np.roll(P, -1, axis=0) - P
        r = np.asarray(p) - P
        return bool(np.all(e[:, 0] * r[:, 1] - e[:, 1] * r[:, 0] >= -tol * np.hypot(*e.T)))

    def nearest_on_boundary(self, p) -> np.ndarray:
        P = self.poly
        best, bd = P[0].copy(), math.inf
        for a, b in zip(P, np.roll(P, -1, axis=0)):
            ab = b - a
            t = np.clip((np.asarray(p) - a) @ ab / max(ab @ ab, 1e-12), 0, 1)
            q = a + t * ab
            dist = float(np.hypot(*(q - p)))
            if dist < bd:
                best, bd = q, dist
        return best

    def to_dict(self) -> dict:
        P = self.poly
        if len(P) == 4 and P[0, 1] == P[1, 1] and P[1, 0] == P[2, 0] and P[2, 1] == P[3, 1]:
            return {
                "xmin": float(P[:, 0].min()),
                "ymin": float(P[:, 1].min()),
                "xmax": float(P[:, 0].max()),
                "ymax": float(P[:, 1].max()),
            }
        return {"polygon": P.tolist()}


@dataclass
class Constraints:
    trusses: list = field(default_factory=list)
    regions: list = field(default_factory=list)  # allowed (union)
    forbidden: list = field(default_factory=list)
    min_spacing: float = 0.0
    snap: float = 0.0
    height_range: tuple | None = None

    def __post_init__(self):
        for name in ("min_spacing", "snap"):
            v = number(name.replace("_", "-"), getattr(self, name), low=0.0, high=100_000.0)
            object.__setattr__(self, name, v)
        if 0.0 < self.snap < 1.0:
            raise ParameterError(
                "snap", f"{self.snap:g} mm: give 0 (no grid) or a grid of at least 1 mm"
            )
        if self.height_range is not None:
            lo, hi = (float(v) for v in self.height_range)
            if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo <= hi):
                raise ParameterError("height-range", f"needs 0 < MIN <= MAX, got {lo}, {hi}")
            self.height_range = (lo, hi)

    @property
    def empty(self) -> bool:
        return not (
            self.trusses
            or self.regions
            or self.forbidden
            or self.min_spacing
            or self.snap
            or self.height_range
        )

    @property
    def projects(self) -> bool:
        return bool(self.regions or self.forbidden or self.min_spacing)

    # -- the allowed pieces of the trusses ---------------------------------------------------
    def truss_pieces(self, k: int) -> list[tuple[float, float]]:
        """Intervals of t in [0, 1] along truss ``k`` where a camera may hang.

        The truss minus the forbidden zones, and inside the union of the allowed regions
        when there are any. A piece shorter than 1 mm is dropped.
        """
        t = self.trusses[k]
        pieces = [(0.0, 1.0)]
        if self.regions:
            pieces = _intersect(pieces, _union([_clip(t, r) for r in self.regions]))
        for z in self.forbidden:
            pieces = _subtract(pieces, _clip(t, z))
        L = t.length
        return [(a, b) for a, b in pieces if L == 0 or (b - a) * L >= 1.0]

    def pieces(self) -> list[tuple[int, float, float]]:
        """Every allowed piece of every truss: (truss index, t0, t1)."""
        return [(k, a, b) for k in range(len(self.trusses)) for a, b in self.truss_pieces(k)]

    def check_feasible(self) -> None:
        """Raise ParameterError when the trusses leave no place to hang a camera."""
        if self.trusses and not self.pieces():
            raise ParameterError(
                "constraints",
                "every truss lies entirely in forbidden zones or outside the allowed regions: "
                "no camera can hang anywhere",
            )

    def check_area(self, search_range, samples: int = 120) -> None:
        """Raise ParameterError when no point of the search range (where the solver may
        place cameras) lies in an allowed region and out of every forbidden zone: a grid
        of samples x samples points and every region's corners are tried."""
        if self.trusses or not (self.regions or self.forbidden):
            return
        sr = search_range
        xs = np.linspace(sr.xmin, sr.xmax, samples)
        ys = np.linspace(sr.ymin, sr.ymax, samples)
        points = [(x, y) for x in xs for y in ys]
        for r in self.regions:
            points.extend(tuple(q) for q in r.poly)
            points.append(tuple(r.poly.mean(axis=0)))
        for x, y in points:
            if not (
                sr.xmin - 1e-6 <= x <= sr.xmax + 1e-6 and sr.ymin - 1e-6 <= y <= sr.ymax + 1e-6
            ):
                continue
            p = np.array([x, y])
            if self.regions and not any(r.contains(p) for r in self.regions):
                continue
            if any(z.contains(p, tol=-1e-9) for z in self.forbidden):
                continue
            return
        raise ParameterError(
            "constraints",
            f"no place within the search range x {sr.xmin:g}..{sr.xmax:g}, y "
            f"{sr.ymin:g}..{sr.ymax:g} mm is in an allowed region and out of every forbidden "
            "zone: no camera can hang anywhere",
        )

    def nearest_allowed(self, p) -> np.ndarray:
        """The allowed mounting point nearest to ``p`` (x, y): on a truss piece when there
        are trusses, else in a region and out of the forbidden zones."""
        p = np.asarray(p, dtype=float)
        if not self.trusses:
            return self.project_point(p)
        best, bd = p, math.inf
        for k, a, b in self.pieces():
            t = self.trusses[k]
            q = t.at(float(np.clip(t.param(p), a, b)))
            d = float(np.hypot(*(q - p)))
            if d < bd:
                best, bd = q, d
        return best

    def to_dict(self) -> dict:
        return {
            "trusses": [t.to_dict() for t in self.trusses],
            "regions": [r.to_dict() for r in self.regions],
            "forbidden": [r.to_dict() for r in self.forbidden],
            "min_spacing": self.min_spacing,
            "snap": self.snap,
            "height_range": list(self.height_range) if self.height_range else None,
        }

    @classmethod
    def from_dict(cls, d, where="constraints") -> Constraints:
        if d is None:
            return cls()
        if not isinstance(d, dict):
            raise ParameterError(where, "must be an object")
        try:
            trusses = [
                Truss.parse(
                    numbers(f"{where}.trusses[{i}]", [t[k] for k in ("x1", "y1", "x2", "y2")], 4)
                    + ([] if t.get("z") is None else [float(t["z"])])
                )
                for i, t in enumerate(d.get("trusses") or [])
            ]
        except (KeyError, TypeError) as e:
            raise ParameterError(f"{where}.trusses", f"each needs x1, y1, x2, y2 ({e})") from None
        regions = [
            Zone.from_dict(r, f"{where}.regions[{i}]") for i, r in enumerate(d.get("regions") or [])
        ]
        forbidden = [
            Zone.from_dict(r, f"{where}.forbidden[{i}]")
            for i, r in enumerate(d.get("forbidden") or [])
        ]
        hr = d.get("height_range")
        return cls(
            trusses,
            regions,
            forbidden,
            float(d.get("min_spacing") or 0.0),
            float(d.get("snap") or 0.0),
            tuple(hr) if hr else None,
        )

    # -- projections -------------------------------------------------------------------------
    def project_point(self, p: np.ndarray) -> np.ndarray:
        """Into the nearest allowed region, then out of forbidden zones (a few rounds)."""
        q = np.asarray(p, dtype=float).copy()
        for _ in range(4):
            moved = False
            if self.regions and not any(r.contains(q) for r in self.regions):
                cands = [r.nearest_on_boundary(q) for r in self.regions]
                q = min(cands, key=lambda c: float(np.hypot(*(c - q))))
                moved = True
            for z in self.forbidden:
                if z.contains(q, tol=-1e-9):
                    b = z.nearest_on_boundary(q)
                    d = b - q
                    n = float(np.hypot(*d))
                    q = b + (d / n if n > 0 else np.array([1.0, 0.0])) * 1e-3
                    moved = True
            if not moved:
                break
        return q

    def spread(self, xy: np.ndarray, movable: np.ndarray, rounds: int = 20) -> np.ndarray:
        """Push cameras apart to at least ``min_spacing`` (fixed ones do not move)."""
        s = self.min_spacing
        if s <= 0 or len(xy) < 2:
            return xy
        xy = xy.copy()
        for _ in range(rounds):
            ok = True
            for i in range(len(xy)):
                for j in range(i + 1, len(xy)):
                    d = xy[j] - xy[i]
                    dist = float(np.hypot(*d))
                    if dist >= s - 1e-6:
                        continue
                    ok = False
                    n = d / dist if dist > 0 else np.array([1.0, 0.0])
                    push = s - dist + 1e-6
                    mi, mj = movable[i], movable[j]
                    if mi and mj:
                        xy[i] -= n * push / 2
                        xy[j] += n * push / 2
                    elif mj:
                        xy[j] += n * push
                    elif mi:
                        xy[i] -= n * push
            if ok:
                break
        return xy

    def fixed_findings(self, cams: np.ndarray, free) -> list:
        """What the fixed cameras (``free`` False) alone would break were they judged:
        they hang where the venue has them, so these are said as notes, not violations
        (a fixed camera too close to a free one is a violation already)."""
        free = np.asarray(free, bool)
        if free.all():
            return []
        every = self.violations(cams, free=np.ones(len(cams), bool))
        return [f for f in every if not any(free[c] for c in f.cameras)]

    def violations(
        self, cams: np.ndarray, truss_of: list | None = None, tol=1.0, free=None
    ) -> list:
        """The constraints that ``cams`` break, in words (empty: every one holds).

        ``truss_of`` gives the truss of each camera when known; otherwise every camera
        marked in ``free`` (default: all) must hang on some truss when there are trusses.
        Fixed cameras (``free`` False) are where the venue has them and are not judged.
        """
        out = []
        n = len(cams)
        free = np.ones(n, bool) if free is None else np.asarray(free, bool)
        for i, c in enumerate(cams):
            p = c[:2]
            if not free[i]:
                continue
            if self.trusses and not (truss_of and truss_of[i] is not None):
                d = min(float(np.hypot(*(t.at(t.param(p)) - p))) for t in self.trusses)
                if d > tol:
                    out.append(Finding("off-trusses", i, measure=d))
            if truss_of and truss_of[i] is not None:
                t = self.trusses[truss_of[i]]
                q = t.at(t.param(p))
                if np.hypot(*(q - p)) > tol:
                    off = float(np.hypot(*(q - p)))
                    out.append(Finding("off-truss", i, which=truss_of[i], measure=off))
            if self.regions and not any(r.contains(p, tol=tol) for r in self.regions):
                out.append(Finding("outside-regions", i))
            for k, z in enumerate(self.forbidden):
                if z.contains(p, tol=-tol):
                    out.append(Finding("in-forbidden-zone", i, which=k))
        if self.min_spacing:
            for i in range(len(cams)):
                for j in range(i + 1, len(cams)):
                    if not (free[i] or free[j]):
                        continue
                    d = float(np.hypot(*(cams[i, :2] - cams[j, :2])))
                    if d < self.min_spacing - tol:
                        out.append(Finding("too-close", i, j, measure=d, limit=self.min_spacing))
        return out


class Parametrisation:
    """Maps the solver's variables to camera positions, with bounds and projections.

    Free camera k has variables (x, y) or, on truss a_k, (t); plus z when heights move.
    """

    def __init__(
        self,
        base: np.ndarray,
        free: np.ndarray,
        cons: Constraints,
        search_range,
        assignment: list | None = None,
    ):
        self.base = base.copy()
        self.free_idx = np.flatnonzero(free)
        self.cons = cons
        self.truss_of: list[int | None] = [None] * len(base)
        self.piece_of: list = [None] * len(base)
        if cons.trusses:
            pieces = cons.pieces()
            if not pieces:
                cons.check_feasible()
            if assignment is None:
                assignment = [pieces[k % len(pieces)] for k in range(len(self.free_idx))]
            for k, i in enumerate(self.free_idx):
                a = assignment[k]
                if not isinstance(a, tuple):  # a truss index: the piece nearest the camera
                    own = [pc for pc in pieces if pc[0] == a] or pieces
                    t = cons.trusses[own[0][0]]
                    u = t.param(self.base[i, :2])
                    a = min(own, key=lambda pc: max(pc[1] - u, 0.0, u - pc[2]))
                self.truss_of[i] = int(a[0])
                self.piece_of[i] = (float(a[1]), float(a[2]))
        lo, hi, self.slots = [], [], []
        zr = cons.height_range
        for i in self.free_idx:
            a = self.truss_of[i]
            if a is not None:
                self.slots.append((i, "t"))
                lo.append(self.piece_of[i][0])
                hi.append(self.piece_of[i][1])
                tz = cons.trusses[a].z
                if tz is not None:
                    self.base[i, 2] = tz
                elif zr:
                    self.slots.append((i, "z"))
                    lo.append(zr[0])
                    hi.append(zr[1])
            else:
                self.slots.append((i, "x"))
                lo.append(search_range.xmin)
                hi.append(search_range.xmax)
                self.slots.append((i, "y"))
                lo.append(search_range.ymin)
                hi.append(search_range.ymax)
                if zr:
                    self.slots.append((i, "z"))
                    lo.append(zr[0])
                    hi.append(zr[1])
        self.lo = np.array(lo)
        self.hi = np.array(hi)
        self.movable = np.zeros(len(base), bool)
        self.movable[self.free_idx] = True

    @property
    def size(self) -> int:
        return len(self.slots)

    def truss_index(self, i) -> int:
        """The truss camera ``i`` hangs on (only for cameras on a truss)."""
        a = self.truss_of[i]
        if a is None:
            raise ValueError(f"camera {i + 1} hangs on no truss")
        return a

    def truss(self, i) -> Truss:
        return self.cons.trusses[self.truss_index(i)]

    def cameras(self, v: np.ndarray) -> np.ndarray:
        c = self.base.copy()
        for (i, kind), val in zip(self.slots, v):
            if kind == "t":
                c[i, :2] = self.truss(i).at(val)
            elif kind == "x":
                c[i, 0] = val
            elif kind == "y":
                c[i, 1] = val
            else:
                c[i, 2] = val
        return c

    def variables(self, cams: np.ndarray) -> np.ndarray:
        v = []
        for i, kind in self.slots:
            if kind == "t":
                v.append(self.truss(i).param(cams[i, :2]))
            else:
                v.append(cams[i, "xyz".index(kind)])
        return np.clip(np.array(v), self.lo, self.hi)

    def gradient(self, g_xyz: np.ndarray) -> np.ndarray:
        out = []
        for i, kind in self.slots:
            if kind == "t":
                out.append(float(g_xyz[i, :2] @ self.truss(i).vector))
            else:
                out.append(g_xyz[i, "xyz".index(kind)])
        return np.array(out)

    def random(self, rng) -> np.ndarray:
        v = rng.uniform(self.lo, self.hi)
        return self.project(v)

    def project(self, v: np.ndarray) -> np.ndarray:
        """Variables whose cameras satisfy the region, zone and spacing constraints."""
        v = np.clip(v, self.lo, self.hi)
        if not self.cons.projects:
            return v
        cams = self.cameras(v)
        xy = cams[:, :2].copy()
        for _ in range(3):
            for i in self.free_idx:
                if self.truss_of[i] is None:
                    xy[i] = self.cons.project_point(xy[i])
            xy = self.cons.spread(xy, self.movable)
            for i in self.free_idx:
                a = self.truss_of[i]
                if a is not None:
                    t = self.cons.trusses[a]
                    xy[i] = t.at(t.param(xy[i]))
        cams[:, :2] = xy
        return self.variables(cams)

    def active(self, v: np.ndarray, tol: float = 1e-6) -> list:
        """Human-readable constraints that bind at ``v``."""
        out = []
        cams = self.cameras(v)
        for (i, kind), val, lo, hi in zip(self.slots, v, self.lo, self.hi):
            if kind == "t" and (val <= lo + tol or val >= hi - tol):
                end = "start" if val <= lo + tol else "end"
                whole = (val <= tol) or (val >= 1 - tol)
                kind_t = "truss-end" if whole else "truss-piece-end"
                out.append(Finding(kind_t, i, which=self.truss_index(i), detail=end))
            elif kind == "z" and (val <= lo + tol or val >= hi - tol):
                side = "lowest" if val <= lo + tol else "highest"
                out.append(Finding("height-limit", i, measure=val, detail=side))
            elif kind in "xy" and (val <= lo + tol or val >= hi - tol):
                out.append(Finding("search-range-edge", i, detail=kind))
        for i in self.free_idx:
            if self.truss_of[i] is not None:
                continue
            p = cams[i, :2]
            for k, r in enumerate(self.cons.regions):
                if r.contains(p, tol=1.0) and np.hypot(*(r.nearest_on_boundary(p) - p)) < 1.0:
                    out.append(Finding("region-boundary", i, which=k))
            for k, z in enumerate(self.cons.forbidden):
                if np.hypot(*(z.nearest_on_boundary(p) - p)) < 1.0:
                    out.append(Finding("forbidden-zone-edge", i, which=k))
        s = self.cons.min_spacing
        if s:
            free = {int(i) for i in self.free_idx}
            for a in range(len(cams)):
                for b in range(a + 1, len(cams)):
                    if a not in free and b not in free:
                        continue  # two fixed cameras: where the venue has them, not judged
                    # at the spacing; closer is a violation (Constraints.violations)
                    if abs(np.hypot(*(cams[a, :2] - cams[b, :2])) - s) < 1.0:
                        out.append(Finding("min-spacing", a, b))
        return out

    def snap(self, cams: np.ndarray) -> np.ndarray:
        """Round free cameras to the mounting grid (along the truss for truss cameras)."""
        g = self.cons.snap
        if g <= 0:
            return cams
        out = cams.copy()
        for i in self.free_idx:
            a = self.truss_of[i]
            if a is not None:
                t = self.cons.trusses[a]
                L = t.length
                if L > 0:
                    s = round(t.param(out[i, :2]) * L / g) * g
                    a, b = self.piece_of[i]
                    # Stay on the allowed piece: round inwards at its ends.
                    u = s / L
                    if u < a:
                        u = math.ceil(a * L / g) * g / L
                    if u > b:
                        u = math.floor(b * L / g) * g / L
                    out[i, :2] = t.at(min(max(u, a), b))
            else:
                out[i, :2] = np.round(out[i, :2] / g) * g
        v = self.variables(out)
        return self.cameras(self.project(v)) if self.cons.projects else out


def step_scale(param) -> np.ndarray:
    """Per solver variable, what one mm moves it: 1 for a coordinate, 1 / length for a
    camera's place along its truss (a variable in 0..1)."""
    return np.array(
        [1.0 / max(param.truss(i).length, 1.0) if kind == "t" else 1.0 for i, kind in param.slots]
    )


# -- intervals of a truss's parameter t --------------------------------------------------------
def _clip(truss: Truss, zone: Zone) -> tuple[float, float] | None:
    """The interval of t in [0, 1] for which the truss lies inside the convex ``zone``
    (Cyrus-Beck clipping), or None."""
    S, D = truss.start, truss.vector
    P = zone.poly
    lo, hi = 0.0, 1.0
    for a, b in zip(P, np.roll(P, -1, axis=0)):
        e = b - a
        # inside: cross(e, S + t D - a) >= 0
        c0 = e[0] * (S[1] - a[1]) - e[1] * (S[0] - a[0])
        c1 = e[0] * D[1] - e[1] * D[0]
        if abs(c1) < 1e-12:
            if c0 < 0:
                return None
            continue
        t = -c0 / c1
        if c1 > 0:
            lo = max(lo, t)
        else:
            hi = min(hi, t)
        if lo > hi:
            return None
    return (lo, hi)


def _union(ivs) -> list[tuple[float, float]]:
    out: list = []
    for a, b in sorted(iv for iv in ivs if iv is not None):
        if out and a <= out[-1][1]:
            out[-1] = (out[-1][0], max(out[-1][1], b))
        else:
            out.append((a, b))
    return out


def _intersect(pieces, others) -> list[tuple[float, float]]:
    out = []
    for a, b in pieces:
        for c, d in others:
            lo, hi = max(a, c), min(b, d)
            if lo < hi:
                out.append((lo, hi))
    return out


def _subtract(pieces, iv) -> list[tuple[float, float]]:
    if iv is None:
        return pieces
    c, d = iv
    out = []
    for a, b in pieces:
        if d <= a or c >= b:
            out.append((a, b))
            continue
        if a < c:
            out.append((a, c))
        if d < b:
            out.append((d, b))
    return out
