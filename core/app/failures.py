"""What a plan is worth when a camera fails, and how exactly the crew must hang it.

- :func:`failures`: the plan scored with each camera removed in turn (a camera that dies
  mid-match): E''', the objective with the hole penalty, the coverage share and holes,
  and, given logged games, the replayed lost share. Every row is the score of
  :func:`without` the camera, nothing else.
- :func:`tolerance`: random placement errors (position, height, pitch, yaw), seeded:
  the median and 95th percentile of E''' and of the objective, the median, 5th and 95th
  percentiles of the coverage share and how many draws still meet the requirement;
  and per camera (:func:`camera_limits`) the largest position error and the largest
  aiming error for which the coverage requirement still holds and the objective rises
  by at most a stated share (5 %), each found by bisection over the worst of several
  directions, with what stops a larger one.
"""

from __future__ import annotations

import dataclasses as dc
import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from camplan.core import pool
from camplan.core.errors import ParameterError
from camplan.core.io.layout import Layout
from camplan.core.model.camera import Orientation
from camplan.core.plan import Plan
from camplan.core.replay import replay
from camplan.core.steps import run
from camplan.core.validate import number, whole
from camplan.core.vision.views import (
    FAILURE_WEIGHT,
    Optic,
    ViewObjective,
    coverage_area,
    optics_list,
)

#: Draws of the random placement errors (``--tolerance``), and the largest allowed.
TOLERANCE_DRAWS = 200
MAX_TOLERANCE_DRAWS = 100_000
#: Upper ends of the per-camera bisections, and where they stop.
POSITION_LIMIT_MM = 2000.0
POSITION_STEP_MM = 5.0
ANGLE_LIMIT_DEG = 30.0
ANGLE_STEP_DEG = 0.1
#: A camera's tolerance keeps the objective within this share of the plan's
#: (``--tolerance-loss``).
TOLERANCE_LOSS = 0.05
#: The horizontal directions of a position error and their names on the sheet.
_DIRECTIONS = [
    (math.cos(k * math.pi / 4), math.sin(k * math.pi / 4), name)
    for k, name in enumerate(("+x", "+x +y", "+y", "-x +y", "-x", "-x -y", "-y", "+x -y"))
]


def without(plan: Plan, index: int) -> Plan:
    """``plan`` with camera ``index`` (0-based) removed: its id, lens and flags go too."""
    n = plan.n_cameras
    if not 0 <= index < n:
        raise ParameterError("camera", f"no camera {index + 1} in a plan of {n}")
    keep = [i for i in range(n) if i != index]
    return plan.replace(
        cameras=plan.cameras[keep],
        fixed=plan.fixed[keep],
        ids=tuple(plan.ids[i] for i in keep),
        optics=tuple(plan.optics[i] for i in keep),
    )


#: The largest placement error a tolerance study draws (mm): beyond it a drawn camera can
#: sink below the robots' tops (before: 7 m errors were drawn, with a "median" E''' below
#: the intact one); the window's field stops there too.
MAX_POSITION_ERROR_MM = 2000.0


def failures(plan: Plan, data=None) -> list[dict]:
    """One row per camera: the plan scored without it (see the module docstring).

    Keys: ``camera`` (its id), ``value`` (E''' in mm), ``with_hole_penalty`` (the
    objective with the hole penalty at the requirement's own price: what ``evaluate`` of
    the layout without that camera gives), ``robust_part`` (the same with its holes priced
    at :data:`~camplan.core.vision.views.FAILURE_WEIGHT`, as ``--robust`` counts a failure),
    ``coverage_share``, ``hole_count``, ``hole_extent`` and, with replay ``data``,
    ``lost_share``.
    """
    if plan.n_cameras < 2:
        raise ParameterError("failures", "needs at least 2 cameras (a failure leaves one)")
    rows = []
    for i in range(plan.n_cameras):
        rest = without(plan, i)
        lay = Layout.of(rest)
        cov = lay.report.coverage_dict(max_holes=0)
        row = {
            "camera": plan.ids[i],
            "value": lay.value,
            # one name, one price: the layout's own objective, as evaluate gives it
            "with_hole_penalty": lay.report.objective,
            # a failure is allowed holes: its part of a robust objective is lighter
            "robust_part": lay.report.objective_at(FAILURE_WEIGHT),
            "coverage_share": lay.report.share,
            "hole_count": cov["hole_count"],
            "hole_extent": cov["hole_extent"],
        }
        if data is not None:
            row.update(lost_share_of(rest, data))
        rows.append(row)
    return rows


def lost_share_of(plan: Plan, data) -> dict:
    """The replay's ``lost_share`` of ``plan``'s cameras on ``data`` (a failure's row, or
    the intact plan's): None, with ``not_counted_because``, when no sample counted (never
    a 0 % that is no figure)."""
    r = replay(plan.scenario, plan.cameras, list(plan.optics), data, ids=list(plan.ids))
    if r.counted_samples:
        return {"lost_share": r.lost_share}
    return {"lost_share": None, "not_counted_because": r.uncounted}


@dataclass
class Tolerance:
    """Placement errors and what they do (see :func:`tolerance`)."""

    position_mm: float
    angle_deg: float
    draws: int
    seed: int
    value: dict  # E''': intact, median, p95 (mm)
    # share: intact, median, p05, p95; "kept": the share the limits keep; "met": the plan
    # meets the requirement; "draws_met": the share of draws that still meet it
    coverage: dict
    cameras: list = field(default_factory=list)  # per camera: see camera_limits
    objective: dict = field(default_factory=dict)  # the objective: intact, median, p95 (mm)
    loss: float = TOLERANCE_LOSS  # the objective's rise the per-camera limits allow

    def to_dict(self) -> dict:
        return dc.asdict(self)


def _turned(optic: Optic, dpitch: float, dyaw: float) -> Optic:
    o = optic.orientation
    pitch = float(np.clip(o.pitch + dpitch, -88.9, 88.9))
    return Optic(optic.lens, Orientation(pitch, o.yaw + dyaw, o.roll))


@dataclass(frozen=True)
class ToleranceProgress:
    """How far :func:`tolerance_steps` is: ``stage`` "draws" (``done`` of ``total``
    random draws) or "limits" (``done`` of ``total`` cameras bisected)."""

    stage: str
    done: int
    total: int


def tolerance(
    plan: Plan,
    position_mm: float,
    angle_deg: float,
    draws: int = TOLERANCE_DRAWS,
    seed: int = 0,
    keep_share: float | None = None,
    loss: float = TOLERANCE_LOSS,
) -> Tolerance:
    """:func:`tolerance_steps` run to its end."""
    return run(tolerance_steps(plan, position_mm, angle_deg, draws, seed, keep_share, loss))


def tolerance_steps(
    plan: Plan,
    position_mm: float,
    angle_deg: float,
    draws: int = TOLERANCE_DRAWS,
    seed: int = 0,
    keep_share: float | None = None,
    loss: float = TOLERANCE_LOSS,
    cancel=None,
):
    """Random placement errors of every camera at once, and each camera's own limits.

    Each draw moves every camera by a horizontal error uniform in a disc of radius
    ``position_mm``, a height error uniform in +-``position_mm``, and turns it by pitch
    and yaw errors uniform in +-``angle_deg`` (a camera without a lens is only moved);
    the draws give the median and 95th percentile of E''' and of the objective, the
    percentiles of the coverage share and the share of draws that still meet the
    coverage requirement. Per camera, :func:`camera_limits` (the coverage requirement
    kept, or ``keep_share``, and the objective within ``loss``).

    A generator: yields a :class:`ToleranceProgress` after every draw and every camera's
    limits and returns the :class:`Tolerance`; ``cancel`` (a threading.Event), once set,
    stops it at the next of those and it returns None.
    """
    pos = number("tolerance position", position_mm, low=0.0, high=MAX_POSITION_ERROR_MM,
                 what="a position error in mm")  # fmt: skip
    ang = number("tolerance angle", angle_deg, low=0.0, high=45.0, what="an angle error in deg")
    draws = whole("tolerance draws", draws, 1, MAX_TOLERANCE_DRAWS)
    seed = whole("seed", seed, 0, 2**63 - 1)
    if plan.n_cameras < 1:
        raise ParameterError("tolerance", "the plan has no cameras")
    sc = plan.scenario
    cams0 = plan.cameras
    optics0 = list(plan.optics)
    z_low = sc.model.z_R
    intact = Layout.of(plan)
    share0 = intact.report.share
    if keep_share is not None:
        share0 = number("keep coverage", keep_share, low=0.0, high=1.0, what="a share 0..1")
    rng = np.random.default_rng(seed)
    n = len(cams0)
    drawn = []  # every draw's cameras and optics, drawn in order (the same on any threads)
    for _ in range(draws):
        r = pos * np.sqrt(rng.uniform(0, 1, n))
        phi = rng.uniform(0, 2 * np.pi, n)
        cams = cams0.copy()
        cams[:, 0] += r * np.cos(phi)
        cams[:, 1] += r * np.sin(phi)
        cams[:, 2] = np.maximum(cams[:, 2] + rng.uniform(-pos, pos, n), z_low + 1.0)
        dp = rng.uniform(-ang, ang, n)
        dy = rng.uniform(-ang, ang, n)
        optics = [
            _turned(o, dp[i], dy[i]) if o.lens is not None else o for i, o in enumerate(optics0)
        ]
        drawn.append((cams, tuple(optics)))

    def stopped() -> bool:
        return cancel is not None and cancel.is_set()

    def scored(draw):
        lay = Layout.of(plan.replace(cameras=draw[0], optics=draw[1]))
        return lay.value, lay.report.share, lay.report.objective, lay.report.met

    values, shares, objectives, met = [], [], [], []
    # The draws, and below the cameras' limits, are scored side by side on threads.
    for value, share, objective, ok in pool.ordered(scored, drawn, stop=stopped):
        values.append(value)
        shares.append(share)
        objectives.append(objective)
        met.append(ok)
        yield ToleranceProgress("draws", len(values), draws)
        if stopped():
            return None
    per_camera = []
    limits = pool.ordered(
        lambda i: camera_limits(plan, keep_share, loss, cameras=[i]),
        range(plan.n_cameras),
        stop=stopped,
    )
    for i, limit in enumerate(limits):
        per_camera += limit
        yield ToleranceProgress("limits", i + 1, plan.n_cameras)
        if stopped():
            return None
    return Tolerance(
        position_mm=pos,
        angle_deg=ang,
        draws=draws,
        seed=int(seed),
        value={
            "intact": intact.value,
            "median": float(np.median(values)),
            "p95": float(np.percentile(values, 95)),
        },
        coverage={
            "intact": float(intact.report.share),  # (not the share asked to be kept)
            "median": float(np.median(shares)),
            "p05": float(np.percentile(shares, 5)),
            "p95": float(np.percentile(shares, 95)),
            "kept": share0,
            "met": bool(intact.report.met),
            "draws_met": float(np.mean(met)),
        },
        cameras=per_camera,
        objective={
            "intact": float(intact.report.objective),
            "median": float(np.median(objectives)),
            "p95": float(np.percentile(objectives, 95)),
        },
        loss=float(per_camera[0]["loss"]) if per_camera else float(loss),
    )


@dataclass(frozen=True)
class _Base:
    """What a camera's tolerance keeps: the plan's coverage (or ``keep_share``) and its
    objective within ``loss``."""

    plan: Plan
    met: bool
    share: float
    objective: float
    keep_share: float | None
    loss: float

    @classmethod
    def of(cls, plan: Plan, keep_share=None, loss=TOLERANCE_LOSS) -> _Base:
        rep = Layout.of(plan).report
        if keep_share is not None:
            keep_share = number("keep coverage", keep_share, low=0.0, high=1.0,
                                what="a share 0..1")  # fmt: skip
        loss = number("tolerance-loss", loss, low=0.0, high=1.0,
                      what="a share of the objective (0.05 is 5 %)")  # fmt: skip
        return cls(plan, rep.met, rep.share, rep.objective, keep_share, loss)

    @cached_property
    def scoring(self) -> ViewObjective:
        """The plan's scoring (its required area and weights), made once."""
        plan = self.plan
        return ViewObjective(plan.scenario, optics_list(plan.optics, len(plan.optics)),
                             plan.coverage_k, coverage_area(plan.coverage_area),
                             margin=plan.coverage_margin)  # fmt: skip

    def objective_for(self, optics) -> ViewObjective:
        """The plan's scoring with ``optics``: the plan's own (a camera moved keeps
        them), or, for a camera turned, the same with its new view."""
        plan = self.plan
        mine = len(optics) == len(plan.optics) and all(a is b for a, b in zip(optics, plan.optics))
        return self.scoring if mine else self.scoring.with_optics(optics_list(optics, len(optics)))

    def broken(self, cams, optics) -> tuple[str, str] | None:
        """None when ``cams`` with ``optics`` keep what the tolerance keeps, else (what
        breaks: "coverage" or "objective", how, in words). As :func:`view_report` scores
        them; coverage is looked at first, the objective only where coverage holds."""
        obj = self.objective_for(optics)
        cams = self.plan.scenario.cameras_array(cams)
        share = obj.seen(cams)[2]
        if self.keep_share is not None:
            if share < self.keep_share - 1e-12:
                now, kept = _shares(share, self.keep_share)
                return ("coverage", f"coverage falls to {now} % (below the {kept} % kept)")
        elif self.met:
            if share < 1.0:  # holes opened: where (the whole report, only now)
                where = obj.report(cams).regions()
                return ("coverage", "opens coverage holes" + (
                    f" {where[0].at}" if where else ""))  # fmt: skip
        elif share < self.share - 1e-12:
            now, was = _shares(share, self.share)
            return ("coverage", f"coverage falls to {now} % (from {was} %)")
        if float(obj(cams, want_grad=False).objective) > self.objective * (1.0 + self.loss) + 1e-9:
            return ("objective", f"raises the objective by more than {100 * self.loss:g} %")
        return None


def _shares(a: float, b: float) -> tuple[str, str]:
    """Two shares in per cent, with as many decimals (1 to 4) as it takes to tell them
    apart: "97.46" against "97.50", never "97.5 % (from 97.5 %)"."""
    for d in range(1, 5):
        x, y = f"{100 * a:.{d}f}", f"{100 * b:.{d}f}"
        if x != y:
            break
    return x, y


def camera_limits(
    plan: Plan, keep_share: float | None = None, loss: float = TOLERANCE_LOSS, cameras=None
) -> list[dict]:
    """Per camera, the largest placement errors of that camera alone (the others in place)
    for which the coverage requirement still holds (a plan that does not meet it: its
    share is kept; ``keep_share``: that share instead) and the objective rises by at most
    ``loss`` (a share, default 5 %): ``position_mm`` (moved by it in any of 8 horizontal
    directions or up or down) and ``angle_deg`` (pitch or yaw turned by it), found by
    bisection to 5 mm and 0.1 deg; None where even the upper end (2000 mm, 30 deg) keeps
    both, or (angle) the camera has no lens. ``position_by`` and ``angle_by`` say what
    stops a larger error: ``{"by": "coverage" | "objective" | "height", "words": ...,
    "at": the smallest error found to break it}``; ``at_limit`` when even the smallest
    step breaks it (the crew must hang it exactly). ``kept`` is the share kept.
    ``cameras``: the indices to do (default all)."""
    base = _Base.of(plan, keep_share, loss)
    out = []
    for i, o in enumerate(plan.optics):
        if cameras is not None and i not in cameras:
            continue
        mounting, moves = _moves(plan, i)
        directions = []
        for vec, name, room, room_words in moves:
            top = min(POSITION_LIMIT_MM, room)
            if top < POSITION_STEP_MM:  # the mounting allows no move this way
                got, by = 0.0, {"by": "mounting", "words": room_words, "at": 0.0,
                                "at_limit": True}  # fmt: skip
            else:
                got, by = _bisect(lambda r, v=vec, n=name, i=i: _move_broken(base, i, v, r, n),
                                  top, POSITION_STEP_MM)  # fmt: skip
                if got is None and room < POSITION_LIMIT_MM:  # the mounting stops it first
                    got, by = room, {"by": "mounting", "words": room_words, "at": room,
                                     "at_limit": False}  # fmt: skip
            directions.append({"toward": name, "mm": got, "by": by})
        limited = [d for d in directions if d["mm"] is not None]
        worst = min(limited, key=lambda d: d["mm"]) if limited else None
        row = {
            "camera": plan.ids[i],
            "position_mm": None if worst is None else worst["mm"],
            "angle_deg": None,
            "kept": base.keep_share if base.keep_share is not None else base.share,
            "coverage_met": base.met,
            "keep_share": base.keep_share,
            "lens": o.lens is not None,
            "loss": base.loss,
            "position_by": None if worst is None else worst["by"],
            "angle_by": None,
            "mounting": mounting,
            "directions": directions,
        }
        if o.lens is not None:
            row["angle_deg"], row["angle_by"] = _bisect(
                lambda a, i=i: _angle_broken(base, i, a), ANGLE_LIMIT_DEG, ANGLE_STEP_DEG
            )
        out.append(row)
    return out


def _moves(plan: Plan, i: int) -> tuple[str, list]:
    """How camera ``i`` hangs ("fixed", "truss K" (1-based), "free") and the ways it can
    be off as its mounting allows, each (unit vector (x, y, z), its name, how far the
    mounting lets it go that way (mm; inf: no limit), why it stops there, in words): a
    camera on a truss along the truss (its allowed piece) and up or down; any other in
    the 8 horizontal directions (out of forbidden zones, within the allowed regions, at
    the spacing from the others) and up or down (within the height range). Fixed cameras
    hang where the venue has them: every direction, no mounting limit."""
    cons = plan.constraints
    c = plan.cameras[i]
    p = c[:2]
    moves: list = []
    inf = math.inf
    if plan.fixed[i]:
        kind = "fixed"
    else:
        kind = "free"
        on = None
        for k, t in enumerate(cons.trusses):
            d = float(np.hypot(*(t.at(t.param(p)) - p)))
            if d <= 1.0 and (on is None or d < on[1]):
                on = (k, d)
        if on is not None:
            k = on[0]
            t = cons.trusses[k]
            kind = f"truss {k + 1}"
            u = t.vector / max(t.length, 1e-9)
            tp = t.param(p)
            piece = next(((a, b) for a, b in cons.truss_pieces(k) if a - 1e-9 <= tp <= b + 1e-9),
                         (tp, tp))  # fmt: skip
            for sign, end in ((1.0, piece[1]), (-1.0, piece[0])):
                room = abs(end - tp) * t.length
                stop = "its end" if end in (0.0, 1.0) else (
                    "a forbidden zone or the edge of the allowed regions")  # fmt: skip
                name = f"along truss {k + 1} toward {_axis_name(sign * u)}"
                moves.append((np.array([*(sign * u), 0.0]), name, room,
                              f"the truss's allowed piece ends {room:.0f} mm that way, at "
                              f"{stop}"))  # fmt: skip
    if not moves:
        others = np.delete(plan.cameras[:, :2], i, 0)
        for cx, cy, name in _DIRECTIONS:
            ray = np.array([cx, cy])
            room, why = (inf, "") if kind == "fixed" else _ray_room(cons, p, ray, others)
            moves.append((np.array([cx, cy, 0.0]), f"toward {name}", room, why))
    lo, hi = cons.height_range if cons.height_range and kind != "fixed" else (-inf, inf)
    z = float(c[2])
    moves.append((np.array([0.0, 0.0, 1.0]), "up", max(hi - z, 0.0),
                  f"the height range ends at {hi:g} mm"))  # fmt: skip
    moves.append((np.array([0.0, 0.0, -1.0]), "down", max(z - lo, 0.0),
                  f"the height range ends at {lo:g} mm"))  # fmt: skip
    return kind, moves


def _axis_name(u) -> str:
    """ "+x", "-y", "+x +y": the field's directions nearest to a unit vector."""
    parts = [f"{'+' if v > 0 else '-'}{a}" for a, v in zip("xy", u) if abs(v) > 0.38]
    return " ".join(parts)


def _ray_room(cons, p, d, others, limit: float = POSITION_LIMIT_MM) -> tuple[float, str]:
    """How far (mm, to 1 mm; inf beyond ``limit``) a camera hanging at ``p`` may move along
    unit ``d`` before it enters a forbidden zone, leaves the allowed regions or comes
    closer to another camera (``others``, (M, 2)) than the minimum spacing; and why."""

    def why_not(t: float) -> str:
        q = p + t * d
        for k, z in enumerate(cons.forbidden):
            if z.contains(q, tol=-1e-6):
                return f"forbidden zone {k + 1} begins"
        if cons.regions and not any(r.contains(q, tol=1e-6) for r in cons.regions):
            return "the allowed regions end"
        if cons.min_spacing and len(others):
            near = float(np.min(np.hypot(*(others - q).T)))
            if near < cons.min_spacing - 1e-6 and near < float(np.min(np.hypot(*(others - p).T))):
                return f"another camera comes within the {cons.min_spacing:g} mm spacing"
        return ""

    if not (cons.forbidden or cons.regions or cons.min_spacing):
        return math.inf, ""
    ok = 0.0
    for t in np.arange(1.0, limit + 5.0, 5.0):  # the first place it breaks, to 5 mm
        if why_not(float(t)):
            lo, hi = ok, float(t)
            while hi - lo > 1.0:  # then to 1 mm
                mid = 0.5 * (lo + hi)
                lo, hi = (lo, mid) if why_not(mid) else (mid, hi)
            return lo, f"{why_not(hi)} {lo:.0f} mm that way"
        ok = float(t)
    return math.inf, ""


def _move_broken(base: _Base, i: int, vec, r: float, name: str):
    """None when camera ``i`` moved by r (mm) along ``vec`` keeps what ``base`` keeps,
    else (what breaks, words)."""
    cams = base.plan.cameras.copy()
    cams[i] += r * np.asarray(vec)
    if cams[i, 2] <= base.plan.scenario.model.z_R:  # lower than the robots: not a placement
        return ("height", f"a {r:.0f} mm move down hangs it below the robots' tops")
    got = base.broken(cams, list(base.plan.optics))
    if got is not None:
        return (got[0], f"a {math.ceil(r):.0f} mm move {name}: {got[1]}")
    return None


def _position_broken(base: _Base, i: int, r: float):
    """None when camera ``i`` moved by r (mm) in any direction keeps what ``base`` keeps,
    else (what breaks, words)."""
    plan = base.plan
    cams0 = plan.cameras
    optics = list(plan.optics)
    z_low = plan.scenario.model.z_R
    moves = [(r * c, r * s, 0.0, f"toward {name}") for c, s, name in _DIRECTIONS]
    moves += [(0.0, 0.0, r, "up"), (0.0, 0.0, -r, "down")]
    for dx, dy, dz, name in moves:
        cams = cams0.copy()
        cams[i] += (dx, dy, dz)
        if cams[i, 2] <= z_low:  # hung lower than the robots: not a placement to make
            return ("height", f"a {r:.0f} mm move down hangs it below the robots' tops")
        got = base.broken(cams, optics)
        if got is not None:
            return (got[0], f"a {math.ceil(r):.0f} mm move {name}: {got[1]}")
    return None


def _angle_broken(base: _Base, i: int, a: float):
    plan = base.plan
    optics0 = list(plan.optics)
    for dp, dy, name in ((a, 0.0, "pitch +"), (-a, 0.0, "pitch -"), (0.0, a, "yaw +"),
                         (0.0, -a, "yaw -")):  # fmt: skip
        optics = list(optics0)
        optics[i] = _turned(optics0[i], dp, dy)
        got = base.broken(plan.cameras, optics)
        if got is not None:
            return (got[0], f"a {math.ceil(a * 10) / 10:.1f}° turn ({name}): {got[1]}")
    return None


def _keeps_position(plan: Plan, i: int, r: float, keep_share=None, loss=TOLERANCE_LOSS) -> bool:
    """Whether camera ``i`` moved by r keeps what its tolerance keeps (see
    :func:`camera_limits`)."""
    return _position_broken(_Base.of(plan, keep_share, loss), i, r) is None


def _keeps_angle(plan: Plan, i: int, a: float, keep_share=None, loss=TOLERANCE_LOSS) -> bool:
    return _angle_broken(_Base.of(plan, keep_share, loss), i, a) is None


def _bisect(broken, limit: float, step: float):
    """(the largest x in [0, limit], to ``step``, for which ``broken(x)`` is None, what
    breaks beyond it) assuming it holds below some x and breaks above; (None, None) when
    it holds at ``limit``. What breaks is ``{"by", "words", "at", "at_limit"}``."""
    why = broken(limit)
    if why is None:
        return None, None
    lo, hi = 0.0, limit
    while hi - lo > step:
        mid = 0.5 * (lo + hi)
        got = broken(mid)
        if got is None:
            lo = mid
        else:
            hi, why = mid, got
    return lo, {"by": why[0], "words": why[1], "at": hi, "at_limit": lo < step}
