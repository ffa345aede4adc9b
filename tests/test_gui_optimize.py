"""The Optimise panel and its presenter: the solve in the worker equals the core, cancel keeps
the best, a stale result is not applied."""

import numpy as np
import pytest

from camplan.core import evaluate
from camplan.core.io.layout import Layout
from tests.guikit import _feasible_on_trusses, run_job


def test_optimise_through_the_worker(qtbot, win):
    win.optimize.n.setValue(4)
    win.optimize.restarts.setValue(3)
    run_job(qtbot, win, win.optimize_job.start)
    r = win.results.result
    assert not r.cancelled and r.restarts == 3
    d = win.doc
    assert len(d.cameras) == 4 and np.allclose(d.cameras, r.cameras)
    assert d.value == pytest.approx(evaluate(d.scenario, d.cameras))
    assert win.optimize.curve.getData()[0] is not None
    assert len(win.optimize.curve.getData()[1]) == r.iterations
    assert win.optimize.best.text().startswith("Objective ")
    # another plan opened: the chart and the lines of this one's optimise are gone
    assert win.files.new_from_template("ssl-div-a")
    assert win.optimize.best.text() == "Best objective: –"
    assert win.optimize.progress.value() == 0
    data = win.optimize.curve.getData()
    assert data[0] is None or len(data[0]) == 0


def test_the_window_jobs_handlers_run_on_the_window_thread(qtbot, win, monkeypatch):
    """The presenters are objects the window owns (not QObjects): the worker's progress
    and its result still reach their handlers on the window's thread, never the worker's
    (a widget touched from another thread corrupts Qt)."""
    import threading

    jobs = win.optimize_job
    where = []
    for name in ("show_progress", "_done"):
        real = getattr(jobs, name)

        def spy(item, real=real, name=name):
            where.append((name, threading.current_thread() is threading.main_thread()))
            return real(item)

        monkeypatch.setattr(jobs, name, spy)
    win.optimize.n.setValue(3)
    win.optimize.restarts.setValue(2)
    run_job(qtbot, win, jobs.start)
    assert {n for n, _ in where} == {"show_progress", "_done"}
    assert all(on_main for _, on_main in where)
    assert win.runner.worker is None and win.results.result.restarts == 2


def test_cancel_keeps_the_best_so_far(qtbot, win):
    win.optimize.n.setValue(9)
    win.optimize.restarts.setValue(5000)
    win.optimize_job.start()
    w = win.runner.worker
    ended = []
    w.sigProgress.connect(lambda item: ended.append(item.progress.completed))
    # cancel once a restart has run to its end (restarts may run side by side)
    qtbot.waitUntil(lambda: bool(ended) and ended[-1] >= 1, timeout=30_000)
    win.runner.cancel()
    # Not qtbot.waitSignal on the worker's signals: pytest-qt's blocker is not a QObject,
    # and a signal from another thread could reach it after it was freed (a segfault).
    qtbot.waitUntil(lambda: win.runner.worker is None, timeout=30_000)  # a bound for a hang only
    r = win.results.result
    assert r.cancelled and 0 < r.restarts < 5000
    assert win.doc.value == pytest.approx(r.value)


def test_a_result_for_a_plan_no_longer_open_is_not_applied(qtbot, win):
    # a plan opened while another is optimised never receives that plan's result (its
    # trusses, distribution and lens), so Save cannot write it into the opened file
    win.optimize.n.setValue(3)
    win.optimize.restarts.setValue(4)
    win.optimize_job.start()
    assert win.runner.worker is not None
    # (the job's end is handled on this thread: it cannot land before these lines)
    assert win.files.new_from_template("ssl-div-a")
    opened = win.doc.plan
    errors = len(win.messages.log)
    qtbot.waitUntil(lambda: win.runner.worker is None, timeout=60_000)
    assert win.doc.plan is opened and len(win.doc.cameras) == len(opened.cameras)
    assert len(win.messages.log) == errors + 1
    assert "the optimised layout was not applied. Optimise again." in win.messages.last_error
    assert [tuple(m.pos().toTuple()) for m in win.view.markers] == [
        (float(c[0]), float(c[1])) for c in opened.cameras
    ]
    # a drag while it runs changes no part of the problem: the result is applied
    win.optimize.n.setValue(3)
    win.optimize_job.start()
    win.on_drop(0, 100.0, 100.0)
    qtbot.waitUntil(lambda: win.runner.worker is None, timeout=60_000)
    assert len(win.doc.cameras) == 3 and win.doc.solver_info is not None
    assert len(win.messages.log) == errors + 1


def test_open_then_optimise_keeps_lenses_and_constraints(qtbot, win, div_a_plan):
    from camplan.core import usecases

    assert win.files.open_layout_file(str(div_a_plan))
    d = win.doc
    # The lens panel shows the plan's lens, not "none".
    assert win.mount.lens.currentText() == "1/1.8in-1280x1024-f4"
    assert win.mount.yaw.value() == 90
    # A lens picked but never applied is not used.
    win.mount.lens.setCurrentIndex(0)
    win.optimize.n.setValue(4)
    win.optimize.seed.setValue(1)
    run_job(qtbot, win, win.optimize_job.start)
    _feasible_on_trusses(d)
    core = usecases.solve(Layout.load(div_a_plan).plan, 4, seed=1, restarts=3)
    assert d.value == pytest.approx(core.layout.value, rel=1e-9)
    np.testing.assert_allclose(d.cameras, core.layout.cameras)
    assert d.report.objective == pytest.approx(core.layout.report.objective, rel=1e-9)


def test_aim_checkbox_and_the_window_optimise_equal_the_core(qtbot, win):
    """The mounting panel's check box sets the plan's pose option (undoable);
    the window's optimise turns the cameras exactly as the core does for that plan."""
    from camplan.core import usecases

    assert win.files.new_from_template("ssl-div-a")
    d = win.doc
    assert d.plan.options.pose is None and not win.mount.aim.isChecked()
    win.mount.aim_limit.setValue(20.0)
    win.mount.aim.setChecked(True)
    assert d.plan.options.pose is not None and d.plan.options.pose.pitch_range == (-20.0, 20.0)
    d.undo_stack.undo()
    assert d.plan.options.pose is None and not win.mount.aim.isChecked()
    d.undo_stack.redo()
    assert win.mount.aim.isChecked()
    plan = d.plan
    win.optimize.n.setValue(2)
    win.optimize.restarts.setValue(2)
    win.optimize.seed.setValue(1)
    run_job(qtbot, win, win.optimize_job.start)
    core = usecases.solve(plan, 2, seed=1, restarts=2).layout
    assert np.allclose(d.cameras, core.cameras)
    assert [o.orientation for o in d.optics] == [o.orientation for o in core.optics]
    assert any(o.orientation.pitch != 0.0 for o in d.optics)
    assert all(abs(o.orientation.pitch) <= 20.0 for o in d.optics)
    assert d.value == pytest.approx(core.value, rel=1e-12)


def test_an_optimise_that_ends_worse_than_the_plan_says_so(qtbot, win):
    """One restart from another seed can end above the plan's own layout: the window
    applies the result, as the core solves it, and says it is worse and how to go back;
    a result that is better says nothing of the kind."""
    from camplan.core import usecases
    from camplan.core.words import mm

    d = win.doc
    good = usecases.solve(d.plan, 2, seed=0, restarts=8).layout
    d.apply_layout(good, "Apply a good layout")
    before = d.headline.objective
    seed = next((s for s in range(1, 40)
                 if usecases.solve(d.plan, 2, seed=s, restarts=1).layout.headline.objective
                 > before * (1 + 1e-9)), None)  # fmt: skip
    assert seed is not None  # one restart from some seed ends above 8 restarts' best
    want = usecases.solve(d.plan, 2, seed=seed, restarts=1).layout
    win.optimize.n.setValue(2)
    win.optimize.restarts.setValue(1)
    win.optimize.seed.setValue(seed)
    run_job(qtbot, win, win.optimize_job.start)
    np.testing.assert_allclose(d.cameras, want.cameras)
    text = win.optimize.best.text()
    assert f"WORSE than the plan's layout before ({mm(before)}): Edit > Undo" in text
    d.undo_stack.undo()
    assert d.headline.objective == pytest.approx(before)
    win.optimize.restarts.setValue(8)
    win.optimize.seed.setValue(0)
    run_job(qtbot, win, win.optimize_job.start)  # the same best again: not worse
    assert "WORSE" not in win.optimize.best.text()
