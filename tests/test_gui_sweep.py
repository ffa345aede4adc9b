"""The Camera count panel and its presenter: the sweep equals the core, one count applied, the
counts that miss a requirement marked."""

import pytest

from camplan.core.io.layout import Layout
from tests.guikit import _feasible_on_trusses, _ticks_given, run_job


def test_sweep_and_apply_n(qtbot, win):
    win.sweep.n_from.setValue(2)
    win.sweep.n_to.setValue(4)
    win.sweep.restarts.setValue(2)
    run_job(qtbot, win, win.sweep_job.start)
    t = win.sweep.table
    assert [r.n for r in t.rows] == [2, 3, 4]
    assert "exp(-" in win.sweep.fit.text()
    win.sweep_job.apply_n(3)
    assert len(win.doc.cameras) == 3
    assert win.doc.value == pytest.approx(t.rows[1].value)
    win.sweep_job.apply_n(4)  # another count of the same sweep: the same problem
    assert len(win.doc.cameras) == 4
    assert win.doc.value == pytest.approx(t.rows[2].value)
    # an edit after the sweep (a zone added, another plan opened) makes the sweep stale:
    # applying a count neither drops the zone nor replaces the opened plan
    errors = len(win.messages.log)
    win.mount.add_shape("forbidden", [-200, 800, 200, 1000])
    plan = win.doc.plan
    win.sweep_job.apply_n(3)
    assert win.doc.plan is plan and len(win.messages.log) == errors + 1
    assert "the sweep's layout of N = 3 was not applied" in win.messages.last_error
    assert "Run the sweep again" in win.messages.last_error
    win.doc.undo_stack.undo()  # back to the problem it was swept on: it applies again
    win.sweep_job.apply_n(2)
    assert len(win.doc.cameras) == 2 and win.doc.value == pytest.approx(t.rows[0].value)


def test_sweep_and_apply_keep_the_plan(qtbot, win, div_a_plan):
    from camplan.core import usecases

    assert win.files.open_layout_file(str(div_a_plan))
    win.sweep.n_from.setValue(2)
    win.sweep.n_to.setValue(3)
    win.sweep.restarts.setValue(2)
    run_job(qtbot, win, win.sweep_job.start)
    win.sweep_job.apply_n(3)
    d = win.doc
    assert len(d.cameras) == 3
    _feasible_on_trusses(d)
    from camplan.core.solver import run

    core = run(usecases.sweep_steps(Layout.load(div_a_plan).plan, [2, 3], restarts=2))
    assert d.value == pytest.approx(core.layout(3).value, rel=1e-9)
    d.undo_stack.undo()
    assert len(d.cameras) == 4


def test_sweep_axis_shows_whole_counts(qtbot, win, monkeypatch):
    win.sweep.n_from.setValue(2)
    win.sweep.n_to.setValue(4)
    win.sweep.restarts.setValue(1)
    given = _ticks_given(monkeypatch, win.sweep.plot.getAxis("bottom"))
    run_job(qtbot, win, win.sweep_job.start)
    assert given and given[-1] == [[(2, "2"), (3, "3"), (4, "4")]]


@pytest.mark.slow
def test_the_sweep_marks_the_counts_that_do_not_meet_coverage(qtbot, win):
    """A count whose layout leaves holes is not shown as if it were fine: a red cross on
    the chart and a NOT MET line, as the core's sweep rows say."""
    from camplan.core import usecases
    from camplan.core.model.camera import Lens
    from camplan.core.solver import run

    d = win.doc
    assert d.revise("Set lens", lens=Lens(40.0, 30.0, (1280, 1024)))
    win.sweep.n_from.setValue(1)
    win.sweep.n_to.setValue(3)
    win.sweep.restarts.setValue(2)
    run_job(qtbot, win, win.sweep_job.start)
    core = run(usecases.sweep_steps(d.plan, [1, 2, 3], restarts=2, seed=win.optimize.seed.value()))
    short = [r.n for r in core.table.rows if not r.result.coverage["met"]]
    assert short and short[0] == 1  # one camera does not see the F180 field from 4 m
    xs, _ = win.sweep.not_met.getData()
    assert list(xs) == short
    assert f"COVERAGE NOT MET with N = {', '.join(map(str, short))}" in win.sweep.fit.text()
    # counts whose layouts break the mounting constraints: crossed and said too, as the core
    # sweeps the same plan (two or three cameras 3 m apart in a 1 m square cannot all fit)
    from camplan.core.model.constraints import Zone

    assert d.revise("Fence", regions=[Zone.rect(-500.0, -500.0, 500.0, 500.0)], min_spacing=3000.0)
    win.sweep.n_from.setValue(2)
    run_job(qtbot, win, win.sweep_job.start)
    core = run(usecases.sweep_steps(d.plan, [2, 3], restarts=2, seed=win.optimize.seed.value()))
    broken = [r for r in core.table.rows if r.result.violations]
    assert [r.n for r in broken] == [2, 3]
    shown = [r.result.violations for r in win.sweep.table.rows]
    assert shown == [r.result.violations for r in core.table.rows]
    xs, _ = win.sweep.not_met.getData()
    assert list(xs) == [2, 3]
    said = ", ".join(f"{r.n} ({len(r.result.violations)})" for r in broken)
    assert f"MOUNTING CONSTRAINTS NOT MET with N = {said}" in win.sweep.fit.text()
    # said in the status bar too: the tab's lines can be below a small dock's fold
    assert win.statusBar().currentMessage() == win.sweep.fit.text().replace("\n", "; ")
