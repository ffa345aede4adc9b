"""What a plan is worth when a camera fails, and how exactly the crew must hang it.

- :func:`failures`: the plan scored with each camera removed in turn (a camera that dies
  mid-match): E''', the objective with the hole penalty, the coverage share and holes,
  and, given logged games, the replayed lost share. Every row is the score of
  :func:`without` the camera, nothing else.
- :func:`tolerance`: random placement errors (position, height, pitch, yaw), seeded:
  the median and 95th percentile of E''' and the median, 5th and 95th percentiles of
  the coverage share;
  and per camera the largest position error and the largest aiming error that keep the
  plan's coverage, each found by bisection over the worst of several directions.
"""

from __future__ import annotations

import dataclasses as dc
import math
from dataclasses import dataclass, field

import numpy as np

from camplan.core.camera import Orientation
from camplan.core.errors import ParameterError
from camplan.core.layout import Layout
from camplan.core.plan import Plan
from camplan.core.replay import replay
from camplan.core.validate import number, whole
from camplan.core.views import FAILURE_WEIGHT, Optic, coverage_share

#: Draws of the random placement errors (``--tolerance``), and the largest allowed.
TOLERANCE_DRAWS = 200
MAX_TOLERANCE_DRAWS = 100_000
#: Upper ends of the per-camera bisections, and where they stop.
POSITION_LIMIT_MM = 2000.0
POSITION_STEP_MM = 5.0
ANGLE_LIMIT_DEG = 30.0
ANGLE_STEP_DEG = 0.1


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


def failures(plan: Plan, data=None) -> list[dict]:
    """One row per camera: the plan scored without it (see the module docstring).

    Keys: ``camera`` (its id), ``value`` (E''' in mm), ``with_hole_penalty`` (holes
    priced at :data:`~camplan.core.views.FAILURE_WEIGHT`, as ``--robust`` prices them),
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
            # a failure is allowed holes: priced as --robust prices them
            "with_hole_penalty": lay.report.objective_at(FAILURE_WEIGHT),
            "coverage_share": lay.report.share,
            "hole_count": cov["hole_count"],
            "hole_extent": cov["hole_extent"],
        }
        if data is not None:
            row["lost_share"] = replay(
                rest.scenario, rest.cameras, list(rest.optics), data, ids=list(rest.ids)
            ).lost_share
        rows.append(row)
    return rows


@dataclass
class Tolerance:
    """Placement errors and what they do (see :func:`tolerance`)."""

    position_mm: float
    angle_deg: float
    draws: int
    seed: int
    value: dict  # E''': intact, median, p95 (mm)
    coverage: dict  # share: intact, median, p05, p95, and "kept": the share the limits keep
    cameras: list = field(default_factory=list)  # per camera: id, position_mm, angle_deg

    def to_dict(self) -> dict:
        return dc.asdict(self)


def _turned(optic: Optic, dpitch: float, dyaw: float) -> Optic:
    o = optic.orientation
    pitch = float(np.clip(o.pitch + dpitch, -88.9, 88.9))
    return Optic(optic.lens, Orientation(pitch, o.yaw + dyaw, o.roll))


def _share(plan: Plan, cams, optics) -> float:
    return coverage_share(plan.scenario, cams, optics, plan.coverage_k, plan.coverage_area)


def tolerance(
    plan: Plan,
    position_mm: float,
    angle_deg: float,
    draws: int = TOLERANCE_DRAWS,
    seed: int = 0,
    keep_share: float | None = None,
) -> Tolerance:
    """Random placement errors and the per-camera limits that keep the plan's coverage.

    Each draw moves every camera by a horizontal error uniform in a disc of radius
    ``position_mm``, a height error uniform in +-``position_mm``, and turns it by pitch
    and yaw errors uniform in +-``angle_deg`` (a camera without a lens is only moved).
    Per camera, the largest position error r (to 5 mm) such that moving that camera
    alone by r in any of 8 horizontal directions or by +-r in height keeps the coverage
    share at least ``keep_share`` (default the plan's own), and likewise the largest
    aiming error (to 0.1 deg, pitch or yaw by +-a); both are found by bisection, ``None``
    where even the upper end (2000 mm, 30 deg) keeps it (a camera without a lens covers
    everything).
    """
    pos = number("tolerance position", position_mm, low=0.0, what="a position error in mm")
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
    values, shares = [], []
    n = len(cams0)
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
        lay = Layout.of(plan.replace(cameras=cams, optics=tuple(optics)))
        values.append(lay.value)
        shares.append(lay.report.share)
    per_camera = camera_limits(plan, share0)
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
            "intact": share0,
            "median": float(np.median(shares)),
            "p05": float(np.percentile(shares, 5)),
            "p95": float(np.percentile(shares, 95)),
            "kept": share0,
        },
        cameras=per_camera,
    )


def camera_limits(plan: Plan, keep_share: float | None = None) -> list[dict]:
    """Per camera: ``camera`` (id), ``position_mm`` and ``angle_deg``, the largest error
    of that camera alone that keeps the coverage share at least ``keep_share`` (default
    the plan's own), by bisection (see :func:`tolerance`); None: any error up to the
    bisection's upper end keeps it. ``kept`` is the share kept."""
    if keep_share is None:
        share0 = Layout.of(plan).report.share
    else:
        share0 = number("keep coverage", keep_share, low=0.0, high=1.0, what="a share 0..1")
    out = []
    for i, o in enumerate(plan.optics):
        out.append(
            {
                "camera": plan.ids[i],
                "position_mm": _bisect(
                    lambda r, i=i: _keeps_position(plan, i, r, share0),
                    POSITION_LIMIT_MM,
                    POSITION_STEP_MM,
                ),
                "angle_deg": None
                if o.lens is None
                else _bisect(
                    lambda a, i=i: _keeps_angle(plan, i, a, share0),
                    ANGLE_LIMIT_DEG,
                    ANGLE_STEP_DEG,
                ),
                "kept": share0,
            }
        )
    return out


def _keeps_position(plan: Plan, i: int, r: float, share0: float) -> bool:
    cams0 = plan.cameras
    optics = list(plan.optics)
    z_low = plan.scenario.model.z_R
    moves = [(r * math.cos(k * math.pi / 4), r * math.sin(k * math.pi / 4), 0.0) for k in range(8)]
    moves += [(0.0, 0.0, r), (0.0, 0.0, -r)]
    for dx, dy, dz in moves:
        cams = cams0.copy()
        cams[i] += (dx, dy, dz)
        if cams[i, 2] <= z_low:
            return False  # hung lower than the robots: not a placement the crew can make
        if _share(plan, cams, optics) < share0 - 1e-12:
            return False
    return True


def _keeps_angle(plan: Plan, i: int, a: float, share0: float) -> bool:
    optics0 = list(plan.optics)
    for dp, dy in ((a, 0.0), (-a, 0.0), (0.0, a), (0.0, -a)):
        optics = list(optics0)
        optics[i] = _turned(optics0[i], dp, dy)
        if _share(plan, plan.cameras, optics) < share0 - 1e-12:
            return False
    return True


def _bisect(keeps, limit: float, step: float) -> float | None:
    """The largest x in [0, limit] (to ``step``) with keeps(x), assuming keeps holds
    below some x and fails above; None when keeps(limit) holds."""
    if keeps(limit):
        return None
    lo, hi = 0.0, limit
    while hi - lo > step:
        mid = 0.5 * (lo + hi)
        if keeps(mid):
            lo = mid
        else:
            hi = mid
    return float(math.floor(lo / step) * step)
