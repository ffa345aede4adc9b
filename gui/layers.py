"""The field view's layers and overlays: distribution, risk, coverage, pixels, loss map,
footprints and holes, drawn from the document's current score."""

from __future__ import annotations

import numpy as np

from camplan.core.errors import CamplanError

LAYERS = (
    "Robot distribution P_R",
    "Risk map min_i d_i (mm)",
    "Coverage: cameras seeing each point",
    "Pixel size (mm per pixel)",
    "Replay: where the ball was lost",
)


class LayersMixin:
    """What the field view shows (a part of :class:`~camplan.gui.window.MainWindow`)."""

    def refresh_views(self, cams=None) -> None:
        """Footprints (floor and robot-top height) and coverage holes."""
        from camplan.core.camera import footprint

        d = self.doc
        cams = d.cameras if cams is None else cams
        floor, top = [], []
        for c, o in zip(cams, d.optics):
            if o.lens is None:
                continue
            try:
                floor.append(
                    footprint(c, o.lens, o.orientation, d.scenario.model.r_B, max_range=30_000)
                )
                top.append(
                    footprint(c, o.lens, o.orientation, d.scenario.model.z_R, max_range=30_000)
                )
            except CamplanError:
                continue
        self.view.overlays.setFootprints(floor, top)
        holes = d.report.holes if (d.report is not None and d.has_lenses()) else None
        self.view.overlays.setHoles(holes)

    def refresh_layer(self, *_args, cams=None) -> None:
        sc = self.doc.scenario
        idx = self.layer.currentIndex()
        if idx == 4:
            grid = self.loss_map if self.loss_map is not None else np.zeros(sc.raster.shape)
            if grid.shape != sc.raster.shape:
                grid = np.zeros(sc.raster.shape)
            self.view.setLayer(
                grid, sc.raster, "lost samples (replay)", vmax=max(1.0, float(grid.max()))
            )
            return
        if idx >= 2:
            from camplan.core.views import view_report

            d = self.doc
            rep = (
                (d.report if cams is None else view_report(sc, cams, d.optics, d.coverage_k))
                if len(d.cameras)
                else None
            )
            if rep is None:
                self.view.setLayer(np.zeros(sc.raster.shape), sc.raster, "")
            elif idx == 2:
                self.view.setLayer(
                    rep.counts.astype(float),
                    sc.raster,
                    "cameras seeing",
                    vmax=max(2.0, float(rep.counts.max())),
                )
            else:
                self.view.setLayer(rep.mm_per_px, sc.raster, "mm per pixel")
            return
        if idx == 0:
            # Relative to uniform, so that 1 means "as often as anywhere on average".
            rel = sc.distribution.p * sc.distribution.p.size
            self.view.setLayer(
                rel, sc.raster, "P_R relative to uniform", vmax=max(2.0, float(rel.max()))
            )
        else:
            self.view.setLayer(self.doc.risk(cams), sc.raster, "min_i d_i (mm)")
