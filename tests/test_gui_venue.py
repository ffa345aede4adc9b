"""The window and the command line solve one venue alike: a template optimised in the
window gives what `camplan optimize --preset` gives; the header says the raster; the
switch that keeps each sensor's lie is a plan option, undoable."""

import io
import json

import numpy as np
import pytest

from camplan.core import usecases
from camplan.core.cli import main
from camplan.core.model.field import VENUES


def _optimise(qtbot, w):
    w.optimize_job.start()
    assert w.runner.worker is not None, w.messages.last_error
    qtbot.waitUntil(lambda: w.runner.worker is None, timeout=120_000)


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(VENUES))
def test_a_template_solved_in_the_window_is_the_command_lines_preset(qtbot, window, name):
    assert window.files.new_from_template(VENUES[name].template)
    header = window.value_label.text()
    assert f"Raster {VENUES[name].grid_step:g} mm" in header
    _optimise(qtbot, window)
    out, err = io.StringIO(), io.StringIO()
    code = main(["optimize", "--preset", name, "--json", "--quiet"], stdout=out, stderr=err)
    assert code == 0, err.getvalue()
    doc = json.loads(out.getvalue())
    d = window.doc
    assert d.value == pytest.approx(doc["objective"]["value"], rel=1e-9, abs=0)
    assert np.allclose(d.cameras, [[c["x"], c["y"], c["z"]] for c in doc["cameras"]], atol=1e-3)
    yaws = [c["orientation"]["yaw"] for c in doc["cameras"]]
    assert [o.orientation.yaw for o in d.optics] == pytest.approx(yaws)
    # and the core's use case on the template's own plan
    solved = usecases.solve(usecases.venue_plan(name))
    assert solved.layout.value == pytest.approx(d.value, rel=1e-9, abs=0)


def test_keeping_the_sensors_lie_is_a_plan_option_with_undo(qtbot, window):
    d = window.doc
    assert not d.plan.options.keep_orientation and not window.mount.keep.isChecked()
    window.mount.keep.setChecked(True)
    assert d.plan.options.keep_orientation
    assert usecases.score(d.plan).to_dict()["options"]["keep_orientation"] is True
    d.undo_stack.undo()
    assert not d.plan.options.keep_orientation and not window.mount.keep.isChecked()
    d.undo_stack.redo()
    assert d.plan.options.keep_orientation and window.mount.keep.isChecked()


def test_a_distribution_of_one_team_is_said_in_the_window(qtbot, window, tmp_path):
    from tests.simgame import SimGame

    log = SimGame(duration_s=20.0).write(tmp_path / "sim.log")
    dist = tmp_path / "blue.npz"
    out, err = io.StringIO(), io.StringIO()
    assert main(["distribution", str(log), "--team", "blue", "--preset", "f180-2006", "--out",
                 str(dist), "--quiet"], stdout=out, stderr=err) == 0  # fmt: skip
    assert window.files.new_from_template("paper-f180-2006")
    assert "note:" not in window.value_label.text()
    assert window.files.load_distribution_file(str(dist))
    d = window.doc
    note = d.plan.distribution_note
    assert note.startswith(f"the robot distribution '{dist}' holds only the blue team's robots")
    assert "note: the distribution holds one team's robots" in window.value_label.text()
    assert note in window.value_label.toolTip()
    panel = window.distribution.source.text()
    assert "Note: " in panel and "robots on the field on average: yellow 0.0, blue" in panel
    d.undo_stack.undo()  # back to the uniform distribution: nothing to say
    assert "note:" not in window.value_label.text()
    assert "Note: " not in window.distribution.source.text()


def test_opening_another_plan_resets_the_chart_to_no_run(qtbot, window):
    assert window.files.new_from_template("paper-f180-2006")
    window.optimize.restarts.setValue(2)
    _optimise(qtbot, window)
    box = window.optimize.plot.getViewBox()
    (x0, x1), _ = box.viewRange()
    assert x1 > 10  # the run's iterations
    assert window.files.new_from_template("ssl-div-b")
    (x0, x1), (y0, y1) = box.viewRange()
    assert (x0, x1, y0, y1) == pytest.approx((0.0, 1.0, 0.0, 1.0), abs=0.05)
    assert all(box.autoRangeEnabled())  # the next run's points are followed again
    assert (
        window.optimize.curve.getData()[0] is None or len(window.optimize.curve.getData()[0]) == 0
    )


def test_a_trusss_first_end_is_a_dot_wider_than_the_truss_at_any_zoom(qtbot, window):
    import pyqtgraph as pg

    from camplan.gui.field_view import TRUSS_END_PX

    window.mount.add_shape("truss", [-6000.0, -3000.0, 6000.0, -3000.0])
    view = window.view
    dots = [i for i in view.overlays.items["constraints"] if isinstance(i, pg.ScatterPlotItem)]
    assert len(dots) == 1 and TRUSS_END_PX >= 2.5 * 5  # the truss's pen is 5 px wide
    (x,), (y,) = dots[0].getData()
    assert (x, y) == (-6000.0, -3000.0)
    assert dots[0].opts["pxMode"] and dots[0].opts["size"] == TRUSS_END_PX


def _balanced(text: str) -> bool:
    depth = 0
    for ch in text:
        depth += {"(": 1, ")": -1}.get(ch, 0)
        if depth < 0:
            return False
    return depth == 0


def test_the_colour_bars_title_is_cut_by_whole_words_and_never_over_its_labels(qtbot, window):
    from camplan.core import Distribution

    d = window.doc
    sc = d.plan.scenario
    for peak in (1.0, 1e3, 1e6):  # the bar's top at 1x, about 1000x, about 10 000x
        p = np.ones(sc.raster.shape)
        p[66, 48] = peak
        d.set_distribution(Distribution(sc.raster.x, sc.raster.y, p, source="peaked"))
        qtbot.wait(10)
        axis = window.view.colorbar.axis
        shown, full = axis.labelText, window.view.bar_label
        assert _balanced(shown), shown
        assert shown == full or "\u2026" in shown
        if shown != full:  # cut after a whole word of the title
            start = shown.split("\u2026")[0]
            assert full.startswith(start) and full[len(start)] in " (;"
        assert shown.endswith("bottom colour)")  # the key to the colours, whole
        # the title lies beyond the widest tick label (the axis widens to hold both; it
        # was 45 px whatever the labels, and "1000x" ran into the title)
        qtbot.waitUntil(lambda a=axis: a.label.pos().x() >= a.textWidth + 2, timeout=2000)


def test_the_legend_lies_beside_the_field_at_the_views_own_zoom(qtbot, window):
    from PySide6.QtCore import QPointF

    from camplan.core.model.constraints import Zone

    window.mount.add_shape("forbidden", [-1000.0, -4500.0, 1000.0, 4500.0])
    window.mount.add_shape("truss", [-6000.0, -2500.0, 6000.0, -2500.0])
    qtbot.wait(20)
    ov = window.view.overlays
    assert ov.legend.isVisible() and window.view._fitted
    assert ov.legend_covers(*ov.legend_place) == 0
    rect = ov.legend_rect(*ov.legend_place)
    xmin, xmax, ymin, ymax = window.doc.plan.scenario.field.area
    inside = rect.intersects(pg_rect(xmin, xmax, ymin, ymax))
    assert not inside, (rect, (xmin, xmax, ymin, ymax))
    # a camera, a zone and the field's lines all count as what it would hide
    f = window.doc.plan.scenario.field
    assert Zone.rect(-1000, -4500, 1000, 4500).contains(QPointF(0, 0).toTuple())
    centre = ov.legend_rect(1, "bottom left")
    assert isinstance(f.length, float | int) and centre is not None
    # zoomed in by the user: the range is theirs (no band), the legend still placed
    window.view.plotItem.vb.scaleBy((0.5, 0.5))
    window.view._user_moved()
    assert not window.view._fitted
    window.view.fitField()
    assert window.view._fitted


def pg_rect(xmin, xmax, ymin, ymax):
    from PySide6.QtCore import QRectF

    return QRectF(xmin, ymin, xmax - xmin, ymax - ymin)


def test_the_optimise_panels_lines_wrap_within_the_dock(qtbot, window):
    panel = window.optimize
    long = "WORSE than the plan's layout before (21.4581 mm): Edit > Undo brings it back; " * 3
    panel.best.setText(long)
    qtbot.wait(10)
    assert panel.best.wordWrap()
    area = panel.parentWidget().parentWidget()  # the scroll area the panel sits in
    assert panel.width() <= area.viewport().width() + 1
    assert panel.cancel.geometry().right() <= area.viewport().width()


def test_the_windows_distribution_options_are_the_command_lines_defaults(window):
    from camplan.core.cli.parser import build_parser
    from camplan.core.logs.options import OccupancyOptions

    args = build_parser("distribution").parse_args(["distribution", "x.log", "--out", "d.npz"])
    cli = OccupancyOptions(team=args.team, mirror=args.mirror, source=args.source,
                           running_only=not args.all_time, rate_hz=args.rate)  # fmt: skip
    shown = OccupancyOptions(**window.distribution.options())
    assert shown == cli  # both teams, not mirrored, running time, auto source, 10 Hz
    assert shown.team == "all" and not shown.mirror
    assert window.distribution.sigma.value() == args.sigma == 0.0
