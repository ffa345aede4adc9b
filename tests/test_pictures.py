"""The command line's pictures (issue 25, item 7): what they show is decided in the core
(the layer, its scale and unit, the title) and drawn by the window's field view."""

import io

import numpy as np
import pytest
from PySide6.QtGui import QImage

from camplan.core import Distribution, Scenario
from camplan.core.io.pictures import distribution_layer, distribution_picture, loss_layer
from camplan.core.model.parameters import Raster
from tests.simgame import SimGame


def test_the_distribution_layer_is_log_relative_to_uniform():
    r = Raster(-500, 500, -300, 300, 100)
    p = np.ones(r.shape)
    p[0, 0] = 1000.0
    d = Distribution(r.x, r.y, p, source="t")
    layer = distribution_layer(d)
    rel = d.p * d.p.size
    np.testing.assert_allclose(layer.grid, np.log10(rel))  # none below 0.01x here
    assert layer.vmin == -2 and layer.vmax == pytest.approx(np.log10(rel.max()))
    assert [t for _, t in layer.ticks] == ["0.01x", "0.1x", "1x", "10x"]  # the top: 72x
    assert "log scale" in layer.label and "relative to uniform" in layer.label


def test_the_loss_layer_sums_cells_of_about_250_mm():
    r = Raster(-1000, 1000, -500, 500, 50)  # 5 x 5 raster points a 250 mm cell
    loss = np.zeros(r.shape)
    loss[0, 0] = 3
    loss[4, 4] = 2  # the same cell
    loss[5, 0] = 7  # the next cell along x
    layer, cell = loss_layer(loss, r)
    assert cell == 250.0
    assert layer.grid[0, 0] == layer.grid[4, 4] == 5 and layer.grid[5, 0] == 7
    assert layer.grid.sum() == 5 * 25 + 7 * 25 and layer.vmax == 7
    assert "250 x 250 mm" in layer.label and "linear" in layer.label


def test_a_distribution_picture_says_whose_it_is():
    sc = Scenario.from_preset("f180-2006", grid_step=100)
    d = Distribution(sc.raster.x, sc.raster.y, np.ones(sc.raster.shape),
                     counts=np.full(sc.raster.shape, 2.0), source="x",
                     meta={"team": "blue"})  # fmt: skip
    pic = distribution_picture(d, sc.field, ["/a/one.log", "two.log.gz"])
    assert pic.title == "Robot distribution P_R: team blue, on f180-2006"
    assert pic.subtitle.startswith(f"{2 * d.p.size} robot samples from 2 inputs: one.log, ")
    assert "made 20" in pic.subtitle and "UTC" in pic.subtitle
    # what was done to the samples is in the title too (before: a mirrored picture's
    # title read as an unmirrored one's); "all" is both teams
    meta = {"team": "all", "options": {"mirror": True, "sigma_mm": 150.0, "running_only": False}}
    d = Distribution(sc.raster.x, sc.raster.y, np.ones(sc.raster.shape), source="x", meta=meta)
    pic = distribution_picture(d, sc.field, ["one.log"])
    assert pic.title == (
        "Robot distribution P_R: both teams, mirrored (each team as if it defended -x), "
        "smoothed (sigma 150 mm), all time counted, on f180-2006"
    )


def _png(path) -> np.ndarray:
    """The picture's pixels, (h, w, 3) uint8."""
    img = QImage(str(path))
    assert not img.isNull()
    img = img.convertToFormat(QImage.Format.Format_RGB888)
    h, w, line = img.height(), img.width(), img.bytesPerLine()
    raw = np.frombuffer(img.constBits(), np.uint8).reshape(h, line)[:, : 3 * w].copy()
    return raw.reshape(h, w, 3)


def _near(px: np.ndarray, rgb, tol=12) -> int:
    return int((np.abs(px.astype(int) - rgb).max(axis=2) <= tol).sum())


def test_the_command_lines_pictures_are_the_windows_drawing(qapp, tmp_path):
    """Through the `camplan` command (gui.launch), --png of distribution and replay draws
    the field lines, the axes and colour bar, the title; cameras and footprints for a
    replay. Through the core alone it writes the bare heatmap and says so."""
    from camplan.core.cli import main as core_main
    from camplan.gui.launch import main

    log = SimGame(duration_s=2.0).write(tmp_path / "g.log")
    png = tmp_path / "d.png"
    assert main(["distribution", str(log), "--out", str(tmp_path / "d.npz"), "--png", str(png),
                 "--quiet"]) == 0  # fmt: skip
    img = _png(png)
    assert img.shape == (1000, 1400, 3)
    # the field lines are white, the page's background dark: both there
    assert _near(img, (255, 255, 255), 30) > 2000 and _near(img, (28, 31, 36), 2) > 50_000
    lay = tmp_path / "l.json"
    assert core_main(["optimize", "--cameras", "2", "--camera", "BFS-U3-51S5C-C-f5",
                      "--restarts", "1", "--quiet", "--out", str(lay)]) == 0  # fmt: skip
    png2 = tmp_path / "r.png"
    assert main(["replay", str(lay), "--log", str(log), "--png", str(png2), "--quiet"]) == 0
    img2 = _png(png2)
    assert img2.shape == (1000, 1400, 3)
    # the camera markers are orange (235, 90, 40), the footprints light blue
    assert _near(img2, (235, 90, 40), 25) > 200 and _near(img, (235, 90, 40), 25) < 50
    out, err = io.StringIO(), io.StringIO()
    bare = tmp_path / "bare.png"
    assert core_main(["distribution", str(log), "--out", str(tmp_path / "e.npz"), "--png",
                      str(bare), "--quiet"], stdout=out, stderr=err) == 0  # fmt: skip
    assert "a bare heatmap" in err.getvalue() and _png(bare).shape[0] > 0
