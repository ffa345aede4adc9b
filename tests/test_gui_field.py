"""The field view: drags, layers, the colour bar, the legend, the hover, the background scorer."""

import numpy as np
import pytest
from PySide6.QtCore import Qt

from camplan.core import evaluate
from camplan.core.io.layout import Layout
from tests.guikit import _Drag, _fine, _Hover, _legend_shown, _ticks_given


@pytest.mark.slow
def test_drag_updates_value_live_and_on_drop(qtbot, win):
    d = win.doc
    before = d.cameras.copy()
    win.layer.setCurrentIndex(1)  # risk map, redrawn while dragging
    win.view.markerDragged(2, 300.0, -400.0, False)
    expected = evaluate(d.scenario, np.vstack([before[:2], [[300, -400, 4000]], before[3:]]))
    qtbot.waitUntil(lambda: "dragging" in win.value_label.text(), timeout=2000)
    assert f"{expected:.4f}" in win.value_label.text()
    win.view.markerDragged(2, 300.0, -400.0, True)
    assert d.cameras[2].tolist() == [300.0, -400.0, 4000.0]
    assert d.value == pytest.approx(expected)
    assert f"{expected:.4f}" in win.value_label.text()
    # undo and redo the move
    d.undo_stack.undo()
    assert np.array_equal(d.cameras, before)
    assert win.view.markers[2].pos().x() == pytest.approx(before[2, 0])
    d.undo_stack.redo()
    assert d.cameras[2, 0] == 300.0


def test_fixed_marker_does_not_move(win):
    win.doc.set_fixed(0, True)
    m = win.view.markers[0]

    class Ev:
        def button(self):
            return Qt.MouseButton.LeftButton

        def ignore(self):
            self.ignored = True

    ev = Ev()
    m.mouseDragEvent(ev)
    assert ev.ignored


def test_a_robust_plan_dragged_says_its_objective_is_not_the_robust_one(qtbot, win, tmp_path):
    # the header says which figure it shows: the mean over failures, or plain E''' during a
    # drag, never both under the name "Objective"
    from camplan.core.cli import main
    from camplan.core.words import mm

    path = tmp_path / "r.json"
    argv = ["optimize", "--preset", "ssl-div-a", "--cameras", "3", "--camera",
            "BFS-U3-51S5C-C-f6", "--height", "6000", "--orientation", "0,0,0", "--robust", "n-1",
            "--restarts", "1", "--grid-step", "200", "--quiet", "--out", str(path)]  # fmt: skip
    assert main(argv) == (0 if Layout.load(path).headline.met else 3)
    assert win.files.open_layout_file(str(path))
    robust = Layout.load(path).solver["robust"]["value"]
    assert f"Objective {mm(robust)}   " in win.value_label.text()
    c = win.doc.cameras[0]
    win.on_drop(0, float(c[0]) + 50.0, float(c[1]))
    qtbot.waitUntil(lambda: not win.doc.scoring, timeout=10_000)
    text = win.value_label.text() + win.value_label.toolTip()
    assert "the robust n-1 figure is not recomputed after an edit" in text
    assert f"Objective {mm(win.doc.report.objective)} (without" in text
    win.doc.undo_stack.undo()
    qtbot.waitUntil(lambda: not win.doc.scoring, timeout=10_000)
    assert f"Objective {mm(robust)}   " in win.value_label.text()
    assert "not recomputed" not in win.value_label.text()


def test_drag_slides_along_the_allowed_truss_piece(qtbot, win, div_a_plan):
    assert win.files.open_layout_file(str(div_a_plan))
    d = win.doc
    i = int(np.argmin(d.cameras[:, 0]))  # a camera on the left piece
    y = d.cameras[i, 1]
    win.on_drag(i, -3000.0, y + 700)  # into the forbidden strip, off the truss
    assert win._preview[i, :2] == pytest.approx([-4000.0, y])
    win.on_drop(i, -3000.0, y + 700)
    assert d.cameras[i, :2] == pytest.approx([-4000.0, y]) and d.violations == []
    # A camera placed into the zone by typing is flagged and drawn red.
    d.move_camera(i, -3000.0, y, text="Edit camera")
    assert d.violations and i in d.violating_cameras()
    assert win.view.markers[i].bad
    assert "NOT MET: camera" in win.value_label.text()
    d.undo_stack.undo()
    assert not d.violations and not win.view.markers[i].bad


def test_derived_pictures_are_fresh_when_a_change_is_announced(qtbot, win):
    from camplan.core.vision.views import view_report

    d = win.doc
    win.mount.lens.setCurrentText("1/1.8in-1280x1024-f4")
    win.mount._apply_lens()
    seen = []

    def check():
        rep = view_report(d.scenario, d.cameras, d.optics, d.coverage_k)
        seen.append((d.report.share, rep.share, len(d.report.holes), len(rep.holes)))

    d.sigCamerasChanged.connect(check)
    d.sigScenarioChanged.connect(check)
    win.model_panel.camera_height.setValue(1500)
    win.model_panel._apply()
    assert seen and all(a == b and h == k for a, b, h, k in seen)
    assert np.all(d.cameras[~d.fixed, 2] == 1500)
    # The holes drawn are the report's.
    assert len(win.view.overlays.items.get("holes", [])) >= (1 if len(d.report.holes) else 0)


def test_layers_scales_and_legend(qtbot, win, monkeypatch):
    from camplan.core import Distribution

    d = win.doc
    sc = d.scenario
    p = np.ones(sc.raster.shape)
    p[:10] = 50.0
    d.set_distribution(Distribution(sc.raster.x, sc.raster.y, p, source="made"))
    win.layer.setCurrentIndex(0)
    lo, hi = win.view.image.levels
    rel = d.scenario.distribution.p * p.size
    assert lo == -2 and hi == pytest.approx(max(1.0, np.log10(rel.max())))
    np.testing.assert_allclose(win.view.image.image, np.log10(np.maximum(rel, 0.01)))
    # the colour bar keeps its range while a camera is dragged
    win.layer.setCurrentIndex(1)
    before = tuple(win.view.image.levels)
    win.on_drag(0, 0.0, 0.0)
    assert tuple(win.view.image.levels) == before
    win.on_drop(0, 0.0, 0.0)
    # coverage: whole numbers in their own colours
    win.mount.lens.setCurrentText("1/1.8in-1280x1024-f4")
    win.mount._apply_lens()
    given = _ticks_given(monkeypatch, win.view.colorbar.axis)
    win.layer.setCurrentIndex(2)
    n = len(d.cameras)
    assert tuple(win.view.image.levels) == (-0.5, n + 0.5)
    assert given[-1] == [[(k, str(k)) for k in range(n + 1)]]  # the colour bar's ticks
    # pixels: the 6 px ball is a line
    win.layer.setCurrentIndex(3)
    assert win.view.isocurve is not None
    assert win.view.isocurve.level == pytest.approx(2 * d.scenario.model.r_B / 6)
    # the legend names what is drawn
    win.mount.add_shape("truss", [-2000, 1000, 2000, 1000])
    win.mount.add_shape("forbidden", [-300, -300, 300, 300])
    shown = win.view.overlays.shown
    for name in ("seen on the floor", "truss (dot: first end)", "forbidden zone (hatched)"):
        assert name in shown


def test_the_layer_is_drawn_in_the_colour_bars_colours_over_the_field(qtbot, win):
    """Each raster cell of the layer's picture is the colour bar's colour for its value,
    mixed over the field's green at the layer's opacity."""
    from PySide6.QtGui import QColor

    from camplan.gui.field_view import FIELD_GREEN, LAYER_OPACITY

    win.layer.setCurrentIndex(1)
    item = win.view.image
    item.render()
    grid = item.image  # (nx, ny) as given
    lo, hi = item.levels
    lut = np.asarray(item.lut, float)
    n = len(lut)
    q = item.qimage
    assert (q.width(), q.height()) == grid.shape
    ground = np.array([FIELD_GREEN.red(), FIELD_GREEN.green(), FIELD_GREEN.blue()], float)
    for i, j in [(0, 0), (grid.shape[0] // 2, grid.shape[1] // 3), (grid.shape[0] - 1, 5)]:
        at = int(np.clip((grid[i, j] - lo) * n / (hi - lo), 0, n - 1))
        want = np.rint(LAYER_OPACITY * lut[at, :3] + (1 - LAYER_OPACITY) * ground)
        got = QColor(q.pixel(i, j))
        assert (got.red(), got.green(), got.blue()) == tuple(int(v) for v in want)
        assert got.alpha() == 255  # drawn opaque: the opacity is in the colour
    assert item.opacity() == 1.0


def test_the_colour_bar_title_fits_the_bar_and_its_tooltip_is_whole(qtbot, win):
    # at 1280x720 the distribution's title fits the bar, clear of its tick labels
    axis = win.view.colorbar.axis
    win.layer.setCurrentIndex(0)
    full = win.view.bar_label
    assert full.startswith("P_R relative to uniform")
    for size, whole in (((1280, 720), False), ((1900, 1200), True)):
        win.resize(*size)
        qtbot.wait(150)  # the layouts settle
        shown = axis.labelText
        assert axis.label.boundingRect().width() <= axis.size().height()  # along the bar
        assert axis.toolTip() == full
        if whole:
            assert shown == full
        else:  # shortened by whole words before its key to the bottom colour, which is
            # kept whole, its bracket balanced (before: "(lo…; below 0.01x: ...)")
            key = "; below 0.01x: bottom colour)"
            assert full.endswith(key)
            head, _, tail = shown.partition("\u2026")
            assert tail in (key, " (" + key[2:]) and full.startswith(head)
            assert full[len(head)] in " (;"  # cut between words
            assert shown.count("(") == shown.count(")")
            assert len(shown) > len(key) + 10  # still says what it is
    # another layer: its own title, whole or elided, never the one before
    win.layer.setCurrentIndex(1)
    assert win.view.bar_label == "min_i d_i (mm)" == axis.labelText == axis.toolTip()
    # where no camera sees, the key to the top colour is kept whole; the title before it
    # is what is shortened
    sc = win.doc.scenario
    grid = np.ones(sc.raster.shape)
    grid[0, 0] = np.nan
    long = "mm per pixel (white line, tick: 12.5 mm/px = a 6 px ball) at the floor, all cameras"
    win.resize(1280, 720)
    qtbot.wait(150)
    win.view.setLayer(grid, sc.raster, long)
    assert win.view.bar_label == long + " (unseen: top colour)" == axis.toolTip()
    shown = axis.labelText
    assert shown.endswith("\u2026 (unseen: top colour)") and long.startswith(shown[:10])
    assert axis.label.boundingRect().width() <= axis.size().height()


def test_the_legend_moves_off_a_camera_and_stays_where_the_user_drags_it(qtbot, win):
    # the legend moves off what lies under it (a truss's end, a camera at 1280 x 720)
    from PySide6.QtCore import QPointF

    ov = _legend_shown(qtbot, win)
    assert ov.legend_place == (1, "bottom left")
    assert ov.legend_covers(1, "bottom left") == 0
    # a camera under the legend: it moves to a place that hides nothing
    spot = ov.legend_rect(1, "bottom left").center()
    win.on_drop(0, spot.x(), spot.y())
    qtbot.wait(50)
    cam = win.doc.cameras[0]
    assert ov.legend_rect(1, "bottom left").contains(QPointF(cam[0], cam[1]))
    assert ov.legend_place != (1, "bottom left")
    assert ov.legend_covers(*ov.legend_place) == 0
    marker = win.view.markers[0].sceneBoundingRect()
    assert not ov.legend.sceneBoundingRect().intersects(marker)
    # coverage holes under it: it moves again (the holes drawn are the window's own
    # afterwards: put back below)
    here = ov.legend_rect(*ov.legend_place).center()
    before = ov.legend_place
    ov.setHoles(np.array([[here.x(), here.y()]]))
    assert ov.legend_place != before and ov.legend_covers(*ov.legend_place) == 0
    ov.setHoles(np.zeros((0, 2)))
    # a tie keeps it where it is; back where nothing is under the first choice, it returns
    place = ov.legend_place
    win.on_drop(0, 0.0, -500.0)
    qtbot.wait(50)
    assert ov.legend_place == place  # still hides nothing there: it does not jump
    # dragged by the user, it stays where it was put, whatever moves under it (a resize
    # keeps it at its distance from the corner pyqtgraph anchors it to)
    ov.legend.mouseDragEvent(_Drag(QPointF(40, 30), QPointF(0, 0)))
    assert ov.legend.moved
    at = ov.legend.pos()
    spot = ov.legend.mapRectToItem(win.view.plotItem.vb, ov.legend.boundingRect())
    inside = win.view.plotItem.vb.mapToView(spot.center())
    win.on_drop(0, inside.x(), inside.y())
    qtbot.wait(50)
    assert ov.legend.pos() == at


def test_a_legend_that_must_lie_over_a_camera_lets_it_show_through(qtbot, win):
    # where every place of the legend hides a camera (an 8-camera plan at 1280 x 720), the
    # camera shows through it
    from PySide6.QtCore import QPointF

    ov = _legend_shown(qtbot, win)
    assert not ov.legend.see_through
    assert ov.legend.opacity() == 1.0 and not ov.legend_hides_camera()
    # a camera under every place the legend can take
    spots = {}
    for choice in ov.LEGEND_CHOICES:
        c = ov.legend_rect(*choice).center()
        spots[(round(c.x()), round(c.y()))] = None
    cams = np.array([[x, y, 4000.0] for x, y in spots])
    win.doc.apply(cams, text="Crowd the legend")
    qtbot.wait(50)
    assert len(win.view.markers) == len(cams)
    assert all(ov.legend_covers(*c) >= 3 for c in ov.LEGEND_CHOICES)
    assert ov.legend_hides_camera()  # no place is free: it lies over a camera ...
    assert ov.legend.see_through and ov.legend.opacity() == ov.legend.SEE_THROUGH
    assert "over a camera" in ov.legend.toolTip()
    # whole while the pointer is over it, see-through again when it leaves
    ov.legend.hoverEvent(_Hover(leaving=False))
    assert ov.legend.opacity() == 1.0
    ov.legend.hoverEvent(_Hover(leaving=True))
    assert ov.legend.opacity() == ov.legend.SEE_THROUGH
    # a plan with a free place: the legend goes there, whole
    win.doc.apply(np.array([[0.0, 0.0, 4000.0], [500.0, 0.0, 4000.0]]), text="Two cameras")
    qtbot.wait(50)
    assert ov.legend_covers(*ov.legend_place) == 0 and not ov.legend_hides_camera()
    assert not ov.legend.see_through and ov.legend.opacity() == 1.0
    assert "over a camera" not in ov.legend.toolTip()
    # undo: the crowded plan again, and the legend see-through again
    win.doc.undo_stack.undo()
    qtbot.wait(50)
    assert len(win.view.markers) == len(cams)
    assert ov.legend_hides_camera() and ov.legend.opacity() == ov.legend.SEE_THROUGH
    # dragged by the user over a camera, it stays there, see-through
    win.doc.undo_stack.redo()
    qtbot.wait(50)
    assert ov.legend.opacity() == 1.0
    spot = ov.legend.mapRectToItem(win.view.plotItem.vb, ov.legend.boundingRect())
    inside = win.view.plotItem.vb.mapToView(spot.center())
    win.on_drop(0, inside.x(), inside.y())
    qtbot.wait(50)
    assert ov.legend.opacity() == 1.0  # it moved off the camera (a place is free)
    ov.legend.mouseDragEvent(_Drag(QPointF(40, 30), QPointF(0, 0)))
    assert ov.legend.moved
    marker = win.view.markers[0].sceneBoundingRect()
    at = ov.legend.sceneBoundingRect()
    ov.legend.mouseDragEvent(_Drag(marker.center(), at.center()))
    win.view.setCameras(win.doc.cameras, win.doc.fixed, win.doc.ids)
    assert ov.legend_hides_camera() and ov.legend.opacity() == ov.legend.SEE_THROUGH


def test_hover_never_recomputes_a_map(qtbot, win, monkeypatch):
    import camplan.gui.document as document
    import camplan.gui.window as window

    calls = []
    real = document.risk_map_views
    spy = lambda *a, **k: calls.append(1) or real(*a, **k)  # noqa: E731
    # every binding of it in the window's modules, not only the document's
    monkeypatch.setattr(document, "risk_map_views", spy)
    monkeypatch.setattr(window, "risk_map_views", spy)
    win.layer.setCurrentIndex(1)
    win.on_drag(1, 100.0, 200.0)
    n = len(calls)
    r = win.doc.scenario.raster
    for k in range(10):
        x, y = -1000.0 + 100 * k, 300.0
        win.on_hover(x, y)
        # during the drag the read-out is the dragged layout's map, the one the layer drew
        i, j = int(round((x - r.x[0]) / r.step)), int(round((y - r.y[0]) / r.step))
        assert f"min_i d_i {win.layers.preview_risk[i, j]:.1f} mm" in win.status_pos.text()
        assert "(before the drag)" not in win.status_pos.text()
    assert len(calls) == n and "min_i d_i" in win.status_pos.text()
    win.on_drop(1, 100.0, 200.0)
    win.layer.setCurrentIndex(0)
    win.on_hover(0.0, 0.0)
    n = len(calls)
    for k in range(10):
        win.on_hover(-1000.0 + 100 * k, 300.0)
    assert len(calls) == n


@pytest.mark.slow
def test_fine_raster_rescoring_runs_in_the_background_coalesced(
    qtbot, win, div_a_plan, tmp_path, monkeypatch
):
    """A rescoring longer than a frame runs off the window's thread; edits that
    come while it runs replace each other (only the latest plan is scored); every state
    between (after the edits, after undo, at a save) ends with the plan's own score."""
    import threading

    from camplan.core import usecases
    from camplan.gui import document

    d = _fine(qtbot, win, div_a_plan)
    assert d.value == pytest.approx(usecases.score(d.plan).value, rel=1e-12)
    assert f"{d.value:.4f}" in win.value_label.text()
    threads = []
    real = document._score
    calls: list = []  # the cameras of every plan scored
    entered, release = threading.Event(), threading.Event()

    def spy(plan, info):
        threads.append(threading.current_thread() is threading.main_thread())
        calls.append(plan.cameras.copy())
        if len(calls) == 1:  # the first scoring waits until the other moves are made
            entered.set()
            release.wait(60)
        return real(plan, info)

    monkeypatch.setattr(document, "_score", spy)
    scorer = d.scorer()
    start = d.cameras.copy()
    for k in range(5):  # five moves in a row, each announced at once
        d.move_camera(0, start[0, 0] + 100.0 * (k + 1), start[0, 1])
        assert d.scoring and "scoring" in win.value_label.text()
        if k == 0:
            assert entered.wait(60)  # the first move's scoring is under way (and held)
    release.set()
    qtbot.waitUntil(lambda: not d.scoring and scorer.idle(), timeout=30_000)
    assert threads and not any(threads)  # never on the window's thread
    # The moves that came while the first was scored replaced each other: only the
    # first and the last were scored (held, so not a race: the same on a busy machine).
    assert [c[0, 0] for c in calls] == [start[0, 0] + 100.0, start[0, 0] + 500.0]
    want = usecases.score(d.plan)
    assert d.cameras[0, 0] == start[0, 0] + 500.0
    assert d.value == pytest.approx(want.value, rel=1e-12)
    assert d.report.share == want.report.share
    assert np.array_equal(d.report.counts, want.report.counts)
    assert f"{d.value:.4f}" in win.value_label.text()
    # undo while the score of the redo is on its way: the undone plan's score wins
    d.undo_stack.undo()
    d.undo_stack.undo()
    qtbot.waitUntil(lambda: not d.scoring, timeout=30_000)
    assert d.cameras[0, 0] == start[0, 0] + 300.0
    assert d.value == pytest.approx(usecases.score(d.plan).value, rel=1e-12)
    # a save while the score is on its way writes the plan's own score
    d.move_camera(1, 0.0, d.cameras[1, 1])
    assert d.scoring
    out = tmp_path / "fine.json"
    assert win.files.save_layout_to(str(out))
    saved = Layout.load(str(out), distribution=d.scenario.distribution)
    assert saved.value == pytest.approx(usecases.score(d.plan).value, rel=1e-9)
    assert not d.scoring and f"{d.value:.4f}" in win.value_label.text()


def test_fine_raster_drag_is_computed_in_the_background(qtbot, win, div_a_plan):
    from camplan.core import usecases
    from camplan.core.vision.views import view_report

    d = _fine(qtbot, win, div_a_plan)
    win.layer.setCurrentIndex(2)  # coverage: the report of the dragged position
    i = 0
    x, y = d.cameras[i, 0] - 300.0, d.cameras[i, 1]
    win.on_drag(i, x - 200.0, y)
    win.on_drag(i, x, y)  # the newer position replaces the older
    qtbot.waitUntil(lambda: win.last_preview is not None, timeout=30_000)
    qtbot.waitUntil(lambda: d.scorer().idle(), timeout=30_000)
    cams, value = win.last_preview
    assert cams[i, 0] == pytest.approx(d.allowed_position(i, x, y)[0])
    want = view_report(d.scenario, cams, d.optics, d.coverage_k)
    assert value == pytest.approx(want.value, rel=1e-12)
    assert f"{want.value:.4f}" in win.value_label.text() and "dragging" in win.value_label.text()
    win.on_drop(i, x, y)
    qtbot.waitUntil(lambda: not d.scoring, timeout=30_000)
    assert d.value == pytest.approx(usecases.score(d.plan).value, rel=1e-12)
    assert d.value == pytest.approx(want.value, rel=1e-12)


def test_many_holes_are_drawn_one_per_coarser_cell():
    from camplan.gui.field_view import thin_holes

    xs = np.arange(-995.0, 1000.0, 10.0)  # a 2 m square of holes on a 10 mm raster
    holes = np.array([[x, y] for x in xs for y in xs[:100]])  # 200 x 100 = 20,000
    few = holes[:50]
    assert thin_holes(few) is few  # few enough: drawn as they are
    marks = thin_holes(holes, limit=1000)
    assert len(marks) <= 1000
    cell = 50.0  # the first grid tried: 40 x 20 cells of 50 mm hold the 20,000 holes
    assert len(marks) == 40 * 20
    # every mark is a cell centre with a hole in it, and every hole lies in a marked cell
    keys = {tuple(k) for k in np.floor(holes / cell).astype(int)}
    mk = {tuple(k) for k in np.floor(marks / cell).astype(int)}
    assert keys == mk
    assert np.allclose((marks / cell) % 1.0, 0.5)
    assert len(thin_holes(holes, limit=300)) <= 300  # doubled to 100 mm cells: 200


def test_a_drag_moves_the_footprints_without_rebuilding_the_legend(qtbot, win):
    """While a camera with a lens is dragged, its footprints move (the
    same curves, new data: the footprint of the dragged position) and the legend is not
    rebuilt; the header's preview is the core's score of the dragged layout."""
    from camplan.core import usecases
    from camplan.core.model.camera import Lens, footprint

    d = win.doc
    assert d.revise("Set lens", lens=Lens(60.0, 45.0, (1280, 1024)))
    ov = win.view.overlays
    curves = list(ov.items["footprints"])
    builds = ov.legend_builds
    assert len(curves) == 2 * len(d.cameras) and "seen on the floor" in ov.shown
    for k in range(5):
        win.on_drag(2, 300.0 + 50 * k, -400.0)
    assert ov.items["footprints"] == curves and ov.legend_builds == builds
    moved = d.cameras.copy()
    moved[2, :2] = (500.0, -400.0)
    want = footprint(moved[2], d.optics[2].lens, d.optics[2].orientation, d.scenario.model.r_B)
    x, y = curves[2].getData()
    np.testing.assert_allclose(np.column_stack([x, y])[:4], want, atol=1e-6)
    head = usecases.score(d.plan.replace(cameras=moved)).headline
    assert win.value_label.text() == head.text() + "   (9 cameras, dragging)"
    win.on_drop(2, 500.0, -400.0)
    assert ov.legend_builds == builds  # the same overlays: the same legend
