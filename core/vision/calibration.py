"""Whether each camera of a plan can be calibrated in ssl-vision, and the seams between
neighbouring cameras' tiles.

For every camera (ssl-vision's model of it, :mod:`.sslcam`, with the ssl-vision id and
tile of :mod:`.tiles`), as ssl-vision's calibration goes (its ``plugin_cameracalib.cpp``
and ``camera_calibration.cpp``):

- the initial calibration clicks the four control points, the tile's corners, in the
  image: how many of them lie in it at least :data:`EDGE_PX` px from its edge;
- the full calibration samples the field lines every :data:`SAMPLE_MM` mm (their ends
  left out), skips samples within :data:`EDGE_PX` px of the image's edge or over
  :data:`MAX_RANGE_MM` from the camera, and uses a line with more than 2 samples left
  (the centre circle with more than 3); the TIGERs Vision Processor only lines at least
  half the image's height long;
- the OpenCV model needs at least :data:`MIN_INTERSECTIONS` line intersections in the
  image, else it falls back to the four control points.

The verdict: "ok" when all four control points are in the image, usable lines run both
along and across the field and at least four intersections are in view; "fails" when
fewer than two lines (the circle counted as one) are usable; "weak" otherwise, with why
in words (a camera that sees only a penalty area calibrates imprecisely: ssl-vision
issue 92).

A seam (two cameras whose tiles share an edge): along the edge, at robot-top height, how
far the two views overlap across it (the least along the edge, mm: negative is a gap),
and whether a ball on the edge lies at least :data:`BALL_EDGE_MM` inside both images
(the Vision Processor drops balls nearer the image's edge than that).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from camplan.core.vision.sslcam import SSLCamera
from camplan.core.vision.tiles import Tile

SAMPLE_MM = 150.0
EDGE_PX = 10.0
MAX_RANGE_MM = 20_000.0
MIN_INTERSECTIONS = 4
#: The Vision Processor drops balls nearer an image's edge than this (its default).
BALL_EDGE_MM = 170.0
#: How finely the seams are looked at (mm along the edge, and across it).
SEAM_STEP_MM = 100.0
SEAM_SCAN_MM = 10.0
SEAM_REACH_MM = 3000.0
#: The height error the sheet prices a seam's jump at (mm).
HEIGHT_ERROR_MM = 50.0


@dataclass(frozen=True)
class Line:
    """A field line (ssl-vision's names), from p1 to p2 (mm, on the floor)."""

    name: str
    p1: tuple[float, float]
    p2: tuple[float, float]
    penalty: bool = False

    @property
    def along_x(self) -> bool:
        return abs(self.p2[0] - self.p1[0]) >= abs(self.p2[1] - self.p1[1])

    @property
    def length(self) -> float:
        return math.hypot(self.p2[0] - self.p1[0], self.p2[1] - self.p1[1])


def field_lines(field) -> list[Line]:
    """ssl-vision's twelve field lines of ``field`` (along the lines' centres): touch
    lines, goal lines, the halfway and centre lines, and the penalty areas' six."""
    L, W = field.length, field.width
    X = L / 2 - field.defense_depth
    Y = field.defense_width / 2
    return [
        Line("TopTouchLine", (-L / 2, W / 2), (L / 2, W / 2)),
        Line("BottomTouchLine", (-L / 2, -W / 2), (L / 2, -W / 2)),
        Line("LeftGoalLine", (-L / 2, -W / 2), (-L / 2, W / 2)),
        Line("RightGoalLine", (L / 2, -W / 2), (L / 2, W / 2)),
        Line("HalfwayLine", (0.0, -W / 2), (0.0, W / 2)),
        Line("CenterLine", (-L / 2, 0.0), (L / 2, 0.0)),
        Line("LeftPenaltyStretch", (-X, -Y), (-X, Y), True),
        Line("RightPenaltyStretch", (X, -Y), (X, Y), True),
        Line("LeftFieldLeftPenaltyStretch", (-L / 2, -Y), (-X, -Y), True),
        Line("LeftFieldRightPenaltyStretch", (-L / 2, Y), (-X, Y), True),
        Line("RightFieldRightPenaltyStretch", (L / 2, -Y), (X, -Y), True),
        Line("RightFieldLeftPenaltyStretch", (L / 2, Y), (X, Y), True),
    ]


def line_samples(line: Line, step: float = SAMPLE_MM) -> np.ndarray:
    """ssl-vision's samples of a line (M, 3), its ends left out: N = floor(len / s - 1)."""
    n = int(math.floor(line.length / step - 1))
    if n < 1:
        return np.empty((0, 3))
    a = 1.0 - np.arange(1, n + 1) / (n + 1)
    p1, p2 = np.asarray(line.p1), np.asarray(line.p2)
    xy = a[:, None] * p1 + (1 - a)[:, None] * p2
    return np.column_stack([xy, np.zeros(n)])


def circle_samples(radius: float, step: float = SAMPLE_MM) -> np.ndarray:
    """The centre circle's samples (M, 3), as the lines'."""
    n = int(math.floor(2 * math.pi * radius / step - 1))
    if n < 1:
        return np.empty((0, 3))
    a = 1.0 - np.arange(1, n + 1) / (n + 1)
    th = (1 - a) * 2 * math.pi
    return np.column_stack([radius * np.cos(th), radius * np.sin(th), np.zeros(n)])


def intersections(lines: list[Line]) -> list[tuple[float, float]]:
    """Where the field lines cross or meet (each point once)."""
    out: list = []
    for i in range(len(lines)):
        for j in range(i + 1, len(lines)):
            p = _cross(lines[i], lines[j])
            if p is not None and not any(math.hypot(p[0] - q[0], p[1] - q[1]) < 1.0 for q in out):
                out.append(p)
    return out


def _cross(a: Line, b: Line):
    (x1, y1), (x2, y2) = a.p1, a.p2
    (x3, y3), (x4, y4) = b.p1, b.p2
    d = (x1 - x2) * (y3 - y4) - (y1 - y2) * (x3 - x4)
    if abs(d) < 1e-9:
        return None
    t = ((x1 - x3) * (y3 - y4) - (y1 - y3) * (x3 - x4)) / d
    s = ((x1 - x3) * (y1 - y2) - (y1 - y3) * (x1 - x2)) / d
    eps = 1e-9
    if -eps <= t <= 1 + eps and -eps <= s <= 1 + eps:
        return (x1 + t * (x2 - x1), y1 + t * (y2 - y1))
    return None


@dataclass(frozen=True)
class Feasibility:
    """What camera ``ssl_vision_id`` can be calibrated on (see the module docstring)."""

    ssl_vision_id: int
    tile: list
    control_points_in_view: int
    lines: list  # [{"name", "samples", "usable", "long_enough"}] of the lines it sees
    circle_samples: int
    intersections: int
    verdict: str  # "ok", "weak" or "fails"
    why: str
    #: what the window draws: the control points (x, y, in the image), and per usable
    #: line the stretch of it the camera sees (x1, y1, x2, y2: its first and last sample
    #: kept); the centre circle's samples kept (M, 2)
    control_points: tuple = ()
    segments: tuple = ()
    circle_points: np.ndarray | None = None

    def to_dict(self) -> dict:
        return {
            "ssl_vision_id": self.ssl_vision_id,
            "tile": [float(v) for v in self.tile],
            "control_points_in_view": self.control_points_in_view,
            "lines": self.lines,
            "centre_circle_samples": self.circle_samples,
            "intersections": self.intersections,
            "verdict": self.verdict,
            "why": self.why,
            "control_points": [
                {"field": [float(x), float(y)], "in_image": bool(ok)}
                for x, y, ok in self.control_points
            ],  # fmt: skip
        }


def _usable(cam: SSLCamera, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(mask of the samples ssl-vision keeps, their pixels)."""
    if not len(pts):
        return np.zeros(0, bool), np.empty((0, 2))
    px = cam.field_to_image(pts)
    near = np.linalg.norm(pts - cam.position, axis=1) <= MAX_RANGE_MM
    return cam.in_image(px, EDGE_PX) & near, px


def feasibility(cam: SSLCamera, tile: Tile, field) -> Feasibility:
    """Whether ``cam`` (with its image size) can be calibrated on ``tile`` of ``field``."""
    corners = np.array([[x, y, 0.0] for x, y in tile.corners])
    cp_ok = _usable(cam, corners)[0]
    cps = int(cp_ok.sum())
    cp_list = tuple((float(x), float(y), bool(k)) for (x, y, _), k in zip(corners, cp_ok))
    lines = field_lines(field)
    seen_lines = []
    usable = []
    segments = []
    half = cam.image[1] / 2.0
    for line in lines:
        pts = line_samples(line)
        ok, px = _usable(cam, pts)
        n = int(ok.sum())
        if n == 0:
            continue
        span = float(np.linalg.norm(px[ok][0] - px[ok][-1])) if n > 1 else 0.0
        rec = {"name": line.name, "samples": n, "usable": n > 2, "long_enough": span >= half}
        seen_lines.append(rec)
        if n > 2:
            usable.append(line)
            kept = pts[ok]
            segments.append((float(kept[0, 0]), float(kept[0, 1]), float(kept[-1, 0]),
                             float(kept[-1, 1])))  # fmt: skip
    cpts = circle_samples(field.center_circle_radius)
    ok, _ = _usable(cam, cpts)
    circle = int(ok.sum())
    crossings = np.array([[x, y, 0.0] for x, y in intersections(lines)])
    n_cross = int(_usable(cam, crossings)[0].sum()) if len(crossings) else 0
    n_usable = len(usable) + (circle > 3)
    along = any(ln.along_x for ln in usable)
    across = any(not ln.along_x for ln in usable)
    only_penalty = bool(usable) and all(ln.penalty for ln in usable) and circle <= 3
    weak = []
    if n_usable < 2:
        verdict = "fails"
        why = (f"it sees {plural_lines(n_usable)} ssl-vision can fit (a line needs more than 2 "
               f"of its samples {SAMPLE_MM:g} mm apart, {EDGE_PX:g} px inside the image): the "
               "full calibration has nothing to fit")  # fmt: skip
    else:
        if cps < 4:
            weak.append(f"only {cps} of its tile's 4 corners are in the image: the initial "
                        "calibration needs control points it can click (set their field x, y "
                        "to points it sees)")  # fmt: skip
        if not (along and across):
            weak.append("its usable lines all run " + ("along" if along else "across")
                        + " the field: the fit is loose the other way")  # fmt: skip
        if only_penalty:
            weak.append("it sees only penalty area lines: ssl-vision calibrates imprecisely "
                        "from them (its issue 92)")  # fmt: skip
        if n_cross < MIN_INTERSECTIONS:
            weak.append(f"{n_cross} line intersections in view, fewer than the "
                        f"{MIN_INTERSECTIONS} the OpenCV model needs (it falls back to the "
                        "four control points)")  # fmt: skip
        verdict = "weak" if weak else "ok"
        why = "; ".join(weak) if weak else (
            f"all 4 control points, {plural_lines(n_usable)} (along and across the field) "
            f"and {n_cross} intersections in the image")  # fmt: skip
    return Feasibility(tile.camera_id, tile.rect, cps, seen_lines, circle, n_cross, verdict,
                       why, cp_list, tuple(segments),
                       cpts[ok][:, :2] if circle > 3 else None)  # fmt: skip


def plural_lines(n: int) -> str:
    return f"{n} line{'s' if n != 1 else ''}"


@dataclass(frozen=True)
class Seam:
    """Two cameras whose tiles share an edge (ssl-vision ids ``a`` < ``b``)."""

    a: int
    b: int
    edge: tuple  # (x1, y1, x2, y2) of the shared edge (mm)
    min_overlap_mm: float  # at robot-top height, the least along the edge; < 0: a gap
    ball_margin_mm: float  # the least distance of a ball on the edge to an image's edge
    jump_mm: float  # a ball on the edge, seen by both, with one height HEIGHT_ERROR_MM off

    @property
    def ball_margin_ok(self) -> bool:
        return self.ball_margin_mm >= BALL_EDGE_MM

    def to_dict(self) -> dict:
        return {
            "cameras": [self.a, self.b],
            "edge": [float(v) for v in self.edge],
            "min_overlap_mm": round(float(self.min_overlap_mm), 1),
            "ball_margin_ok": self.ball_margin_ok,
            "ball_margin_mm": round(float(self.ball_margin_mm), 1),
            "jump_mm_per_50mm_height_error": round(float(self.jump_mm), 1),
        }


def shared_edges(tiles: list[Tile]) -> list[tuple[int, int, tuple]]:
    """(id a, id b, edge) of the tiles that share an edge."""
    out = []
    for i, a in enumerate(tiles):
        for b in tiles[i + 1 :]:
            if abs(a.x2 - b.x1) < 1e-6 or abs(b.x2 - a.x1) < 1e-6:
                x = a.x2 if abs(a.x2 - b.x1) < 1e-6 else a.x1
                lo, hi = max(a.y1, b.y1), min(a.y2, b.y2)
                if hi > lo:
                    out.append((a.camera_id, b.camera_id, (x, lo, x, hi)))
            elif abs(a.y2 - b.y1) < 1e-6 or abs(b.y2 - a.y1) < 1e-6:
                y = a.y2 if abs(a.y2 - b.y1) < 1e-6 else a.y1
                lo, hi = max(a.x1, b.x1), min(a.x2, b.x2)
                if hi > lo:
                    out.append((a.camera_id, b.camera_id, (lo, y, hi, y)))
    return out


def view_outline(cam: SSLCamera, z: float, per_side: int = 48) -> np.ndarray:
    """Where the image's edge meets the plane z (M, 2, mm, in order round the image): the
    camera's view there, through its distortion; the corners' rays that miss the plane
    are left out."""
    w, h = cam.image
    t = np.linspace(0.0, 1.0, per_side, endpoint=False)
    px = np.concatenate([
        np.column_stack([t * w, np.zeros(per_side)]),
        np.column_stack([np.full(per_side, w), t * h]),
        np.column_stack([(1 - t) * w, np.full(per_side, h)]),
        np.column_stack([np.zeros(per_side), (1 - t) * h]),
    ])  # fmt: skip
    pts = cam.image_to_field(px, z)[:, :2]
    return pts[np.isfinite(pts).all(axis=1)]


def _crossings(poly: np.ndarray, p: np.ndarray, n: np.ndarray) -> np.ndarray:
    """(P, E): the s at which the lines p + s n (``p`` (P, 2), one direction ``n``) cross
    the closed polygon's E edges, sorted along each line, +inf where an edge is missed."""
    a, b = poly, np.roll(poly, -1, axis=0)
    d = b - a  # (E, 2)
    den = n[0] * d[:, 1] - n[1] * d[:, 0]  # (E,)
    rel = a[None, :, :] - p[:, None, :]  # (P, E, 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (rel[..., 0] * d[:, 1] - rel[..., 1] * d[:, 0]) / den
        u = (rel[..., 0] * n[1] - rel[..., 1] * n[0]) / den
    hit = (np.abs(den) > 1e-12) & (u >= 0) & (u < 1)
    return np.sort(np.where(hit, s, np.inf), axis=1)


def _reach(poly: np.ndarray, p: np.ndarray, n: np.ndarray) -> np.ndarray:
    """(P,): how far (mm) beyond each of ``p`` (P, 2) along ``n`` the view ``poly``
    reaches, its own side being -n: the end of the stretch of the line inside the view
    that is nearest the point on that side (negative: it stops short of it);
    -SEAM_REACH_MM when none of that side is in view."""
    s = _crossings(poly, p, n)
    out = np.full(len(p), -SEAM_REACH_MM)
    best_lo = np.full(len(p), -np.inf)
    for k in range(0, s.shape[1] - 1, 2):  # the line is inside between pairs of crossings
        lo, hi = s[:, k], s[:, k + 1]
        own = np.isfinite(hi) & (lo <= 0.0) & (lo > best_lo)
        out = np.where(own, hi, out)
        best_lo = np.where(own, lo, best_lo)
        if not np.isfinite(hi).any():
            break
    return out


def _edge_distance(poly: np.ndarray, p: np.ndarray) -> np.ndarray:
    """(P,): the distance (mm) from each of ``p`` (P, 2) to the view's edge ``poly`` (0
    for a point outside it)."""
    a, b = poly, np.roll(poly, -1, axis=0)
    d = b - a
    rel = p[:, None, :] - a[None, :, :]  # (P, E, 2)
    t = np.clip((rel * d).sum(-1) / np.maximum((d * d).sum(1), 1e-12), 0.0, 1.0)
    near = a[None] + t[..., None] * d[None] - p[:, None, :]
    dist = np.hypot(near[..., 0], near[..., 1]).min(axis=1)
    s = _crossings(poly, p, np.array([1.0, 0.0]))
    inside = ((s > 0) & np.isfinite(s)).sum(axis=1) % 2 == 1
    return np.where(inside, dist, 0.0)


def seam(cams: dict, a: int, b: int, edge: tuple, z_top: float, z_ball: float) -> Seam:
    """The seam between cameras ``a`` and ``b`` (ssl-vision ids; ``cams``: id -> SSLCamera
    with its image size) along ``edge``, tile a on the edge's low side."""
    x1, y1, x2, y2 = edge
    vertical = abs(x1 - x2) < 1e-9
    n = np.array([1.0, 0.0]) if vertical else np.array([0.0, 1.0])
    length = math.hypot(x2 - x1, y2 - y1)
    m = max(2, int(math.ceil(length / SEAM_STEP_MM)) + 1)
    ts = np.linspace(0.0, 1.0, m)
    ca, cb = cams[a], cams[b]
    p = np.column_stack([x1 + ts * (x2 - x1), y1 + ts * (y2 - y1)])
    top_a, top_b = view_outline(ca, z_top), view_outline(cb, z_top)
    ball_a, ball_b = view_outline(ca, z_ball), view_outline(cb, z_ball)
    overlap = float((_reach(top_a, p, n) + _reach(top_b, p, -n)).min())
    margin = float(np.minimum(_edge_distance(ball_a, p), _edge_distance(ball_b, p)).min())
    jump = 0.0
    for c in (ca, cb):  # a ball on the edge seen with this camera's height 50 mm off
        pos = c.position
        if pos[2] > z_ball:
            d = np.hypot(p[:, 0] - pos[0], p[:, 1] - pos[1])
            jump = max(jump, float(d.max()) * HEIGHT_ERROR_MM / (pos[2] - z_ball))
    return Seam(a, b, edge, overlap, margin, jump)


@dataclass(frozen=True)
class VenueCalibration:
    """A plan's cameras as ssl-vision will hold them: each camera's ssl-vision id and
    tile (None for a count ssl-vision cannot split the field for), whether it can be
    calibrated there, its tz, and the seams between neighbouring tiles."""

    note: str  # "" when every camera has an id and a model; else why not, in words
    ids: tuple  # per camera, in the plan's order: its ssl-vision id, or None
    feasibility: tuple  # per camera: its Feasibility, or None (no id, or no lens)
    seams: tuple  # Seam, for every pair of tiles that share an edge
    tz: tuple  # per camera: the tz ssl-vision wants typed in (mm), or None (no lens)
    cameras: tuple  # per camera: its SSLCamera, or None (no lens)

    @property
    def supported(self) -> bool:
        return any(i is not None for i in self.ids)

    @property
    def all_ok(self) -> bool:
        """Every camera can be calibrated ("ok")."""
        return self.supported and all(f is not None and f.verdict == "ok"
                                      for f in self.feasibility)  # fmt: skip

    def min_seam(self) -> float | None:
        return min((s.min_overlap_mm for s in self.seams), default=None)

    def not_met(self, require: bool = False, min_seam: float | None = None) -> list[str]:
        """What the plan misses of ``require`` (every camera "ok") and ``min_seam`` (mm),
        in the reports' words."""
        out = []
        if require:
            if not self.supported:
                out.append(f"CALIBRATION NOT MET: {self.note}")
            for f in self.feasibility:
                if f is not None and f.verdict != "ok":
                    out.append(f"CALIBRATION NOT MET: ssl-vision camera {f.ssl_vision_id} "
                               f"{f.verdict}: {f.why}")  # fmt: skip
        if min_seam is not None:
            for s in self.seams:
                if s.min_overlap_mm < min_seam:
                    out.append(f"SEAM NOT MET: ssl-vision cameras {s.a} and {s.b} overlap "
                               f"{s.min_overlap_mm:.0f} mm across their tiles' edge at "
                               f"robot-top height, less than {min_seam:g}")  # fmt: skip
        return out

    def to_dict(self) -> dict:
        return {
            "note": self.note,
            "calibration": [f.to_dict() for f in self.feasibility if f is not None],
            "seams": [s.to_dict() for s in self.seams],
        }


def venue_calibration(field, cameras, optics, z_top: float, z_ball: float,
                      known_ids=None, total: int | None = None) -> VenueCalibration:  # fmt: skip
    """ssl-vision's view of ``cameras`` ((N, 3) mm) with their ``optics`` over ``field``:
    ids, tiles, feasibility, seams (see :class:`VenueCalibration`). ``known_ids``: the
    ssl-vision ids the cameras already have (a venue's, from its settings or log), of a
    venue of ``total`` cameras (default: as many as given); those without one (None)
    are given the free tile they see most of."""
    from camplan.core.vision.sslcam import from_camplan
    from camplan.core.vision.tiles import assign, tile_samples, tiles, unsupported_words

    cams = np.asarray(cameras, float).reshape(-1, 3)
    n = len(cams)
    models = []
    for c, o in zip(cams, optics):
        lens = getattr(o, "lens", None)
        models.append(
            None
            if lens is None
            else from_camplan(c, o.orientation, lens, getattr(lens, "distortion", 0.0))
        )
    tz = tuple(None if m is None else float(m.t[2]) for m in models)
    notes = []
    if any(m is None for m in models):
        notes.append("a camera without a lens (it sees everything) has no image ssl-vision "
                     "could calibrate")  # fmt: skip
    count = n if total is None else int(total)
    ts = tiles(count, field.length, field.width)
    if not ts:
        notes.insert(0, unsupported_words(count))
        return VenueCalibration("; ".join(notes), (None,) * n, (None,) * n, (), tz,
                                tuple(models))  # fmt: skip
    ids: list = [None] * n
    if known_ids is not None:
        beyond = []
        for ci, i in enumerate(known_ids):
            if i is None:
                continue
            if 0 <= int(i) < count:
                ids[ci] = int(i)
            else:
                beyond.append(int(i))
        if beyond:
            notes.append(f"camera id {', '.join(map(str, beyond))} is beyond the "
                         f"{count} cameras the field is split for: no tile")  # fmt: skip
    taken = {i for i in ids if i is not None}
    free = [t for t in ts if t.camera_id not in taken]
    todo = [ci for ci in range(n) if ids[ci] is None and not (
        known_ids is not None and known_ids[ci] is not None)]  # fmt: skip
    if todo and free:
        seen = np.zeros((len(todo), len(free)))
        far = np.zeros((len(todo), len(free)))
        for r, ci in enumerate(todo):
            c, m = cams[ci], models[ci]
            look = c[:2]  # where it looks: the optical axis on the floor, else below it
            if m is not None:
                hit = m.image_to_field(np.array([m.principal_point]), z_ball)[0]
                if np.isfinite(hit).all():
                    look = hit[:2]
            for k, t in enumerate(free):
                cx, cy = (t.x1 + t.x2) / 2, (t.y1 + t.y2) / 2
                far[r, k] = math.hypot(look[0] - cx, look[1] - cy)
                if m is not None:
                    xy = tile_samples(t)
                    pts = np.column_stack([xy, np.full(len(xy), z_ball)])
                    seen[r, k] = float(m.in_image(m.field_to_image(pts)).mean())
        got = assign(seen, far)
        for r, ci in enumerate(todo):
            if r < len(got) and got[r] is not None:
                ids[ci] = free[got[r]].camera_id
    if any(i is None for i in ids) and len(todo) > len(free):
        notes.append(f"{n} cameras for the {count} tiles ssl-vision splits the field into: "
                     "those without a tile have no ssl-vision id")  # fmt: skip
    feas = tuple(None if m is None or i is None else feasibility(m, ts[i], field)
                 for m, i in zip(models, ids))  # fmt: skip
    by_id = {i: m for i, m in zip(ids, models) if i is not None}
    seams = tuple(
        seam(by_id, a, b, edge, z_top, z_ball)
        for a, b, edge in shared_edges(ts)
        if by_id.get(a) is not None and by_id.get(b) is not None
    )
    return VenueCalibration("; ".join(notes), tuple(ids), feas, seams, tz, tuple(models))
