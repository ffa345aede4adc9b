"""The Failures panel and its presenter: single failures and placement errors equal the core."""

import numpy as np
import pytest

from tests.guikit import run_job


def test_failures_panel_equals_the_core_and_shows_the_map(qtbot, win):
    """The window's failure table is the core's; a picked failure shows the
    field without that camera; an edit (and its undo) leaves no stale table."""
    from camplan.core import usecases
    from camplan.core.app.failures import failures, without

    assert win.files.new_from_template("ssl-div-a")
    d = win.doc
    plan = d.plan
    win.layer.setCurrentIndex(2)  # coverage
    run_job(qtbot, win, win.failures_job.start)
    got_plan, rows = win.results.failures
    assert got_plan is plan
    want = failures(plan)
    assert rows == want
    t = win.failures_panel.table
    assert t.rowCount() == len(want) + 1
    assert t.item(1, 2).text() == f"{want[0]['with_hole_penalty']:.3f}"
    # a failure's holes are said: its coverage in red, as the core counts them; the note
    # says how the holes are priced in this table
    for i, row in enumerate(want, start=1):
        red = t.item(i, 4).foreground().color().red() > 150
        assert red == (row["hole_count"] > 0)
        assert t.item(i, 3).text() == f"{row['robust_part']:.3f}"
    assert any(r["hole_count"] for r in want)
    assert "'robust part' prices its holes at 1/1000 of that" in win.failures_panel.note.text()
    win.failures_panel.select(0)
    index, rest, rep = win.results.failure_shown
    core = usecases.score(without(plan, 0))
    assert index == 0 and np.array_equal(rest.cameras, plan.cameras[1:])
    assert np.array_equal(rep.counts, core.report.counts)
    shown = win.view.image.image
    assert np.array_equal(shown, core.report.counts.astype(float))
    label = win.value_label.text()
    assert f"{core.value:.4f}" in label and "camera 1 failed" in label
    n = len(plan.cameras)  # the figures are of the cameras left: the header says so
    assert label.endswith(f"({n - 1} of {n} cameras: camera 1 failed)")
    win.failures_panel.select(-1)  # the intact plan again
    assert win.results.failure_shown is None
    assert np.array_equal(win.view.image.image, d.report.counts.astype(float))
    win.failures_panel.select(1)
    assert win.results.failure_shown[0] == 1
    d.move_camera(0, d.cameras[0, 0] + 200.0, d.cameras[0, 1])
    assert win.results.failure_shown is None and win.results.failures is None
    assert t.rowCount() == 0
    d.undo_stack.undo()
    assert win.results.failures is None and t.rowCount() == 0
    assert np.array_equal(win.view.image.image, d.report.counts.astype(float))


@pytest.mark.slow
def test_the_placement_error_check_in_the_window_equals_the_core(qtbot, win):
    """The Failures tab's placement-error check gives what the core
    gives for the same plan, errors, draws, seed and loss; an edit clears it."""
    from camplan.core import usecases
    from camplan.core.io.crew import tolerance_words

    p, d = win.failures_panel, win.doc
    p.position.setValue(40)
    p.angle.setValue(0.5)
    p.draws.setValue(12)
    p.loss.setValue(8)
    run_job(qtbot, win, win.failures_job.start_tolerance)
    got = p.tolerance
    want = usecases.tolerance(d.plan, 40, 0.5, draws=12, seed=d.plan.options.seed, loss=0.08)
    assert got.to_dict() == want.to_dict()
    assert win.results.tolerance[0] is d.plan
    assert p.tol_table.rowCount() == len(d.cameras)
    for i, row in enumerate(want.cameras):
        assert p.tol_table.item(i, 1).text() == tolerance_words(row)
        assert "the objective at most 8 % higher" in tolerance_words(row)
    assert f"{want.draws} draws" in p.tol_note.text()
    # draws short of the coverage required are a warning, as the core's share says
    assert "coverage may not be met" not in p.tol_note.text()  # no lens: every draw sees all
    assert p.tol_note.styleSheet() == ""
    d.move_camera(0, *(d.cameras[0, :2] + 100.0))
    assert p.tolerance is None and p.tol_table.rowCount() == 0 and win.results.tolerance is None
    d.undo_stack.undo()
    assert p.tolerance is None  # the result is not brought back: check again
    # Division A with its lenses: errors of 500 mm and 5 degrees leave holes in some draws,
    # and the note is a warning, as the core's share says
    assert win.files.new_from_template("ssl-div-a")
    d = win.doc
    p.position.setValue(500)
    p.angle.setValue(5.0)
    run_job(qtbot, win, win.failures_job.start_tolerance)
    want = usecases.tolerance(d.plan, 500, 5.0, draws=12, seed=d.plan.options.seed, loss=0.08)
    assert p.tolerance.to_dict() == want.to_dict() and want.coverage["draws_met"] < 1.0
    assert "coverage may not be met" in p.tol_note.text()
    assert "color: rgb(200, 30, 30)" in p.tol_note.styleSheet()
