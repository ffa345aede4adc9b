"""What a picture of the field shows, Qt-free: the layer (values, colour scale, its unit
and ticks), the field, the cameras and their footprints, and a title that says what and
whose it is. The window's layers and the command line's ``--png`` both take their
layers from here; :mod:`camplan.gui.pictures` draws a :class:`Picture` (the window's own
field view, offscreen), and the core's bare heatmap writer (:mod:`camplan.core.io.png`) is
the fallback where no renderer was handed in.
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime, timezone
from typing import Any

import numpy as np

from camplan.core.model.distribution import Distribution
from camplan.core.model.field import Field
from camplan.core.model.parameters import Raster
from camplan.core.words import not_met_lines

#: The distribution layer shows 1/100 of uniform and below in one colour.
LOG_FLOOR = -2
#: The replay's loss map is summed over cells about this size (readable at any step).
LOSS_CELL_MM = 250.0


@dataclass(frozen=True)
class Layer:
    """Values on a raster and how to colour them."""

    grid: np.ndarray  # (nx, ny)
    label: str  # the colour bar's label: what, its unit and its scale
    vmin: float
    vmax: float
    ticks: tuple = ()  # (value, text) on the colour bar; () for the default ticks


def distribution_layer(dist: Distribution) -> Layer:
    """P_R relative to uniform on a log scale (0: as often as anywhere on average)."""
    rel = dist.p * dist.p.size
    logrel = np.log10(np.maximum(rel, 10.0**LOG_FLOOR))
    top = max(1.0, float(logrel.max()))
    ticks = tuple((float(v), f"{10.0**v:g}x") for v in range(LOG_FLOOR, int(top) + 1))
    return Layer(
        logrel,
        f"P_R relative to uniform (log scale; below {10.0**LOG_FLOOR:g}x: bottom colour)",
        float(LOG_FLOOR),
        top,
        ticks,
    )


def loss_layer(loss_map: np.ndarray | None, raster: Raster) -> tuple[Layer, float]:
    """The replay's lost samples summed over cells of about :data:`LOSS_CELL_MM` (a raster
    cell is too small to read), spread back onto the raster; and the cell size."""
    if loss_map is None or loss_map.shape != raster.shape:
        grid, cell = np.zeros(raster.shape), raster.step
    else:
        f = max(1, int(round(LOSS_CELL_MM / raster.step)))
        nx, ny = loss_map.shape
        g = np.pad(loss_map, ((0, -nx % f), (0, -ny % f)))
        cells = g.reshape(g.shape[0] // f, f, g.shape[1] // f, f).sum(axis=(1, 3))
        grid, cell = np.kron(cells, np.ones((f, f)))[:nx, :ny], f * raster.step
    label = f"lost samples per {cell:.0f} x {cell:.0f} mm cell (replay; linear scale)"
    return Layer(grid, label, 0.0, max(1.0, float(grid.max()))), cell


@dataclass(frozen=True)
class Picture:
    """A picture of the field: a layer, the cameras, and what it is of."""

    field: Field
    raster: Raster
    layer: Layer
    title: str  # what it shows and whose it is
    subtitle: str  # samples, the logs, the date
    cameras: np.ndarray | None = None  # (N, 3) mm
    optics: tuple | None = None  # per camera: an Optic (footprints where there is a lens)
    ids: tuple = ()
    heights: tuple = (21.5, 150.0)  # the footprints' planes: ball centre, robot top (mm)
    warning: str = ""  # what is not met (coverage, mounting constraints): drawn in red
    constraints: Any = None  # the plan's Constraints: its trusses and zones are drawn


def _when() -> str:
    return datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")


def distribution_picture(dist: Distribution, fld: Field, inputs: list) -> Picture:
    """The distribution built from ``inputs`` (log paths): its source, team, samples."""
    who = dist.meta.get("team")
    team = f"team {who}" if who not in (None, "", "all") else "both teams"
    given = dist.meta.get("options")
    opts: dict = given if isinstance(given, dict) else {}
    how = []  # what was done to the samples, that the picture would not show
    if opts.get("mirror"):
        how.append("mirrored (each team as if it defended -x)")
    sigma = opts.get("sigma_mm")
    if isinstance(sigma, (int, float)) and sigma > 0:
        how.append(f"smoothed (sigma {sigma:g} mm)")
    if opts.get("running_only") is False:
        how.append("all time counted")
    team += "".join(f", {h}" for h in how)
    samples = int(dist.counts.sum()) if dist.counts is not None else None
    names = ", ".join(str(p).rsplit("/", 1)[-1] for p in inputs[:3])
    more = f" and {len(inputs) - 3} more" if len(inputs) > 3 else ""
    return Picture(
        fld,
        dist.raster,
        distribution_layer(dist),
        f"Robot distribution P_R: {team}, on {fld.name}",
        (f"{samples} robot samples" if samples is not None else "no sample counts")
        + f" from {len(inputs)} input{'s' if len(inputs) != 1 else ''}: {names}{more}; "
        f"made {_when()}",
    )


def replay_picture(
    plan: Any, result: Any, logs: list, cameras=None, optics=None, scored: Any = None
) -> Picture:
    """Where the ball was lost in the replay of ``logs`` against ``plan``'s cameras
    (``result``: its ReplayResult; ``cameras`` and their ``optics``: the cameras drawn
    instead, e.g. a venue's as calibrated; ``scored``: their Layout, whose unmet coverage
    and broken mounting constraints the picture says)."""
    sc = plan.scenario
    layer, _ = loss_layer(result.loss_map, sc.raster)
    names = ", ".join(str(p).rsplit("/", 1)[-1] for p in logs[:3])
    more = f" and {len(logs) - 3} more" if len(logs) > 3 else ""
    share = (
        "no sample counted"
        if not result.counted_samples
        else f"ball lost {100 * result.lost_share:.2f} % of {result.counted_samples} "
        "counted samples"
    )
    cams = plan.cameras if cameras is None else np.asarray(cameras, float)
    optics = tuple(plan.optics) if cameras is None else (
        None if optics is None else tuple(optics))  # fmt: skip
    return Picture(
        sc.field,
        sc.raster,
        layer,
        f"Replay of {result.name}: where the ball was lost, on {sc.field.name}",
        f"{share}; logs: {names}{more}; made {_when()}",
        cams,
        optics,
        tuple(result.ids),
        (sc.model.r_B, sc.model.z_R),
        _not_met(scored),
        plan.constraints if cameras is None else None,
    )


def _not_met(layout: Any) -> str:
    """A layout's unmet coverage and broken mounting constraints, in the reports' words
    ("" when all is met or nothing was scored)."""
    if layout is None:
        return ""
    return "\n".join(not_met_lines(layout.headline, layout.violations))
