"""The field view's layers and overlays: distribution, risk, coverage, pixels, loss map,
footprints and holes, drawn from the document's current score.

:class:`FieldLayers` is an object the window owns (not a part of the window mixed in):
it draws on the field view what the layer chooser asks for, and keeps what that needs
(the colour bar's range per layer while a camera is dragged, the dragged layout's risk
map the hover reads, the replay's loss map)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from camplan.core.errors import CamplanError
from camplan.core.io.pictures import LOG_FLOOR, LOSS_CELL_MM, distribution_layer, loss_layer

if TYPE_CHECKING:
    from PySide6.QtWidgets import QComboBox

    from camplan.gui.document import Document
    from camplan.gui.field_view import FieldView

__all__ = ["LAYERS", "LAYER_KEYS", "LOG_FLOOR", "LOSS_CELL_MM", "FieldLayers"]

#: The layers by name, in the chooser's order (the names of ``camplan gui --layer``).
LAYER_KEYS = ("distribution", "risk", "coverage", "pixels", "loss", "calibration")
#: What the chooser says of each.
LAYERS = (
    "Robot distribution P_R",
    "Risk map min_i d_i (mm)",
    "Coverage: cameras seeing each point",
    "Pixel size (mm per pixel)",
    "Replay: where the ball was lost",
    "ssl-vision calibration",
)


class FieldLayers:
    """What the field view shows: the layer ``chooser`` (a combo box of :data:`LAYERS`)
    picks, drawn on ``view`` from ``doc``'s current score."""

    def __init__(self, doc: Document, view: FieldView, chooser: QComboBox):
        self.doc = doc
        self.view = view
        self.chooser = chooser
        #: layer -> the colour bar's levels (kept while a camera is dragged)
        self.levels: dict[str, tuple] = {}
        #: the risk map of the cameras being dragged, as the layer drew it (the hover's)
        self.preview_risk: np.ndarray | None = None
        #: the replay's loss map (raster counts of lost samples), when one was replayed
        self.loss_map: np.ndarray | None = None
        #: the footprints drawn last, by camera (position, optic, the two planes)
        self._footprints: dict = {}

    def key(self) -> str:
        """The layer shown, by name (:data:`LAYER_KEYS`)."""
        return LAYER_KEYS[self.chooser.currentIndex()]

    def show(self, key: str) -> None:
        """Show the layer named ``key`` (the chooser follows, and the field is drawn)."""
        self.chooser.setCurrentIndex(LAYER_KEYS.index(key))

    def refresh_views(self, cams=None, optics=None, holes="plan") -> None:
        """Footprints (floor and robot-top height) and coverage holes; ``cams`` and
        ``optics`` (default the plan's): others shown (a drag, a solve, a failure),
        ``holes``: the holes to mark ("plan": the plan's)."""
        from camplan.core.model.camera import footprint

        d = self.doc
        cams = d.cameras if cams is None else cams
        optics = d.optics if optics is None else optics
        floor, top = [], []
        model = d.scenario.model
        seen: dict = {}  # this call's footprints, by camera: a drag moves one camera only
        for c, o in zip(cams, optics):
            if o.lens is None:
                continue
            key = (tuple(float(v) for v in c), o, model.r_B, model.z_R)
            got = self._footprints.get(key)
            if got is None:
                try:
                    got = tuple(footprint(c, o.lens, o.orientation, z, max_range=30_000)
                                for z in (model.r_B, model.z_R))  # fmt: skip
                except CamplanError:
                    continue
            seen[key] = got
            floor.append(got[0])
            top.append(got[1])
        self._footprints = seen
        self.view.overlays.setFootprints(floor, top)
        if isinstance(holes, str):
            holes = d.report.holes if (d.report is not None and d.has_lenses()) else None
        self.view.overlays.setHoles(holes)

    def refresh_layer(self, *_args, cams=None, rep=None, risk=None) -> None:
        """Draw the chosen layer; ``cams``: the cameras being dragged (the colour bar then
        keeps the range it had, so that colours compare during the drag), with ``rep`` and
        ``risk`` their report and risk map when they were computed in the background."""
        sc = self.doc.scenario
        d = self.doc
        key = self.key()
        keep = self.levels.get(key) if cams is not None else None
        if key != "calibration" and self.view.overlays.calibration_shown is not None:
            self.view.overlays.setCalibration(None)
        if key == "calibration":
            # the coverage under ssl-vision's tiles, lines and seams (of the plan; during a
            # drag they stay where the plan has them until the camera is dropped)
            rep = d.report if len(d.cameras) else None
            counts = rep.counts.astype(float) if rep is not None else np.zeros(sc.raster.shape)
            levels = self.view.setLayer(counts, sc.raster,
                                        f"cameras seeing each point (k = {d.coverage_k} required)",
                                        discrete=max(len(d.cameras), 1))  # fmt: skip
            if cams is None:
                sv = d.ssl_vision()
                self.view.overlays.setCalibration(sv, d.plan.min_seam_mm)
                if sv is not None and sv.note:  # a count it cannot tile, a lensless camera
                    d.sigNote.emit("ssl-vision: " + sv.note)
        elif key == "loss":
            layer, _ = loss_layer(self.loss_map, sc.raster)
            levels = self.view.setLayer(layer.grid, sc.raster, layer.label, vmax=layer.vmax)
        elif key in ("coverage", "pixels"):
            rep = (
                (d.report if cams is None else rep if rep is not None else d.report_of(cams))
                if len(d.cameras)
                else None
            )
            if rep is None:
                levels = self.view.setLayer(np.zeros(sc.raster.shape), sc.raster, "")
            elif key == "coverage":
                levels = self.view.setLayer(
                    rep.counts.astype(float),
                    sc.raster,
                    f"cameras seeing each point (k = {d.coverage_k} required)",
                    discrete=max(len(d.cameras), 1),
                )
            else:
                threshold = 2 * sc.model.r_B / rep.ball_px_threshold
                seen = rep.mm_per_px[np.isfinite(rep.mm_per_px)]
                top = max(1.25 * threshold, float(seen.max()) if seen.size else 0.0)
                px = f"{rep.ball_px_threshold:g} px ball"
                levels = self.view.setLayer(
                    rep.mm_per_px,
                    sc.raster,
                    f"mm per pixel (white line, tick: {threshold:.1f} mm/px = {px})",
                    vmax=keep[1] if keep else top,
                    ticks=[(threshold, "")]
                    + [
                        (float(v), f"{v:g}")
                        for v in range(0, int(top) + 1, 2)
                        if abs(v - threshold) > 0.12 * top
                    ],
                    # the white line is traced again once the camera is dropped (tracing
                    # it took 20 ms of every drag update)
                    isoline=None if cams is not None else threshold,
                )
        elif key == "distribution":
            # log10 of P_R relative to uniform: 0 means "as often as anywhere on average"
            layer = distribution_layer(sc.distribution)
            top = keep[1] if keep else layer.vmax
            ticks = [(float(v), f"{10.0**v:g}x") for v in range(LOG_FLOOR, int(top) + 1)]
            levels = self.view.setLayer(layer.grid, sc.raster, layer.label, vmin=layer.vmin,
                                        vmax=top, ticks=ticks)  # fmt: skip
        else:
            grid = risk if risk is not None else self.doc.risk(cams)
            if cams is not None:
                self.preview_risk = grid  # the hover read-out reads it, never recomputes
            levels = self.view.setLayer(
                grid, sc.raster, "min_i d_i (mm)", vmax=keep[1] if keep else None
            )
        if cams is None:
            self.levels[key] = levels

    # -- what the presenters draw -----------------------------------------------------------
    def show_plan(self) -> None:
        """The plan's own cameras, their footprints and the layer (after a job drew others)."""
        d = self.doc
        self.view.setCameras(d.cameras, d.fixed, d.ids)
        self.view.setViolations(d.violating_cameras())
        self.refresh_views()
        self.refresh_layer()

    def show_cameras(self, cams, optics=None, footprints: bool = True) -> None:
        """Cameras other than the plan's (a solve's best so far, a search's place), numbered
        from 1 in order with the plan's fixed cameras first; ``footprints``: theirs too
        (with ``optics``, default the plan's)."""
        d = self.doc
        n_fixed = int(d.fixed.sum()) if len(d.fixed) else 0
        flags = np.arange(len(cams)) < n_fixed
        self.view.setCameras(cams, flags, list(range(1, len(cams) + 1)))
        if footprints:
            self.refresh_views(cams, optics)

    def show_loss(self, loss_map: np.ndarray) -> None:
        """A replay's loss map, in the loss layer (shown)."""
        self.loss_map = loss_map
        self.show("loss")
        self.refresh_layer()

    def clear_loss(self) -> bool:
        """The replay no longer describes the layout: its map goes, and the venue's
        cameras it drew. False (and nothing drawn again) when there was no map."""
        if self.loss_map is None:
            return False
        self.loss_map = None
        self.view.overlays.setVenueCameras(None)
        if self.key() == "loss":
            self.refresh_layer()
        return True

    def select(self, indices: list) -> None:
        """Mark the cameras ``indices`` (0-based) as selected on the field."""
        self.view.setSelected(indices)

    def show_venue_cameras(self, cams, optics=None) -> None:
        """The venue's own cameras a replay read from its log (None: none)."""
        self.view.overlays.setVenueCameras(cams, optics)

    def loss_grid(self) -> tuple[np.ndarray, float]:
        """The replay's loss map summed over cells of about 250 mm (readable at any
        raster step), spread back onto the raster for display; and the cell size (see
        :func:`camplan.core.io.pictures.loss_layer`)."""
        layer, cell = loss_layer(self.loss_map, self.doc.scenario.raster)
        return layer.grid, cell
