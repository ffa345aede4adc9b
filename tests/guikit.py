"""What the window tests share: running a job to its end, the Division A plan of the
command line, the mouse and the legend, a fine raster."""

from PySide6.QtCore import Qt


def run_job(qtbot, win, start, timeout=60_000):
    """Start a job in the window's worker and wait until the window has taken its result."""
    start()
    assert win.runner.worker is not None, win.messages.last_error
    qtbot.waitUntil(lambda: win.runner.worker is None, timeout=timeout)


DIV_A_ARGS = [
    "--preset", "ssl-div-a", "--height", "6000", "--camera", "1/1.8in-1280x1024-f4",
    "--orientation", "0,90,0", "--keep-orientation", "--truss=-6000,-3000,6000,-3000",
    "--truss=-6000,3000,6000,3000",
    "--forbid=-4000,-5000,-2000,5000", "--grid-step", "200", "--restarts", "3", "--quiet",
]  # fmt: skip


def _feasible_on_trusses(doc):
    zone = doc.constraints.forbidden[0]
    for c, o in zip(doc.cameras, doc.optics):
        assert abs(abs(c[1]) - 3000) < 1e-6 and not zone.contains(c[:2], tol=-1.0)
        assert o.lens.name == "1/1.8in-1280x1024-f4" and o.orientation.yaw == 90
    assert doc.violations == []


def run_core_replay(usecases, plan, log, venue=False):
    from camplan.core.solver import run

    return run(usecases.replay_steps([("this layout", plan)], [log], venue=venue))


class _Drag:
    """A left-button drag event as pyqtgraph's scene gives one (for the legend)."""

    def __init__(self, pos, last):
        self._pos, self._last, self.accepted = pos, last, False

    def button(self):
        return Qt.MouseButton.LeftButton

    def pos(self):
        return self._pos

    def lastPos(self):
        return self._last

    def accept(self):
        self.accepted = True

    def isAccepted(self):
        return self.accepted


class _Hover:
    def __init__(self, leaving):
        self.leaving = leaving

    def isExit(self):
        return self.leaving


def _legend_shown(qtbot, win):
    """The window's overlays, with a forbidden zone drawn (the legend then shows)."""
    ov = win.view.overlays
    win.mount.add_shape("forbidden", [-200, 800, 200, 1000])
    qtbot.wait(50)
    assert ov.legend.isVisible()
    return ov


def _ticks_given(monkeypatch, axis) -> list:
    """What the window hands ``axis.setTicks`` (pyqtgraph's public call), in order."""
    given: list = []
    real = axis.setTicks

    def spy(ticks=None):
        given.append(ticks)
        return real(ticks)

    monkeypatch.setattr(axis, "setTicks", spy)
    return given


def _fine(qtbot, win, div_a_plan):
    """The Division A plan (lenses, trusses, a zone) on a 10 mm raster: 1.3 million raster
    points, scored in the background."""
    assert win.files.open_layout_file(str(div_a_plan))
    d = win.doc
    assert d.revise("Raster 10 mm", grid_step=10.0)
    assert d.background() and d.scoring
    assert "scoring" in win.value_label.text()
    win.on_hover(1234.0, -567.0)  # the map of the 200 mm raster is not read on the 10 mm one
    assert "scoring" in win.status_pos.text()
    qtbot.waitUntil(lambda: not d.scoring, timeout=30_000)
    from camplan.core.vision.views import risk_map_views

    want = risk_map_views(d.scenario, d.cameras, d.optics)
    r = d.scenario.raster
    i, j = int(round((1234.0 - r.x[0]) / r.step)), int(round((-567.0 - r.y[0]) / r.step))
    win.on_hover(1234.0, -567.0)
    assert f"min_i d_i {want[i, j]:.1f} mm" in win.status_pos.text()
    assert "scoring" not in win.status_pos.text()
    return d
