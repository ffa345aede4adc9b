"""The Replay panel and its presenter: replays and the optimise on the replay equal the core;
what reading warned of; a worse layout asked about."""

import re

import numpy as np
import pytest

from camplan.core import Scenario
from camplan.core.io.layout import Layout
from camplan.gui.window import ScriptedPrompts
from tests.guikit import _feasible_on_trusses, run_core_replay, run_job
from tests.simgame import SimGame


def test_replay_panel(qtbot, tmp_path, win):
    from camplan.core.replay import replay
    from camplan.core.solver import run

    log = SimGame().write(tmp_path / "game.log")
    win.replay_job.set_logs([str(log)])
    run_job(qtbot, win, win.replay_job.start)
    res = win.replay_panel.results
    # The window replays through the same use case as `camplan replay`: same names.
    assert [r.name for r, _ in res] == ["this layout", f"venue cameras of {log}"]
    from camplan.core import usecases

    data = run(usecases.replay_steps([("this layout", win.doc.plan)], [log])).data
    assert data.period_s == pytest.approx(1 / 60)  # the replay's default rate
    want = replay(win.doc.scenario, win.doc.cameras, win.doc.optics, data)
    assert res[0][0].lost_share == pytest.approx(want.lost_share)
    assert res[0][0].ball_in_robot_share == pytest.approx(want.ball_in_robot_share)
    assert res[0][0].dropouts == want.dropouts
    assert "/min" in win.replay_panel.table.item(0, 4).text()
    assert "left out" in win.replay_panel.table.item(0, 5).text()
    assert win.replay_panel.table.rowCount() == 2
    assert "%" in win.replay_panel.table.item(0, 1).text()
    assert win.layer.currentIndex() == 4 and win.layers.loss_map is not None
    # the last column says each layout's coverage, in the core's words for the same plan
    core = run(usecases.replay_steps([("this layout", win.doc.plan)], [log], venue=True))
    col = len(win.replay_panel.COLS) - 1
    assert win.replay_panel.COLS[col] == "coverage"
    for i in range(2):
        h = core.scored[i].headline
        assert win.replay_panel.table.item(i, col).text() == h.coverage_brief
        assert win.replay_panel.table.item(i, col).toolTip() == h.lines()[1]
    assert win.replay_panel.table.item(0, col).text() == "no lens"
    # with a lens and an overlap of 5 cameras that leave part of the field short, the row
    # says so (in red, the holes in its tooltip), as the core scores the plan after the edits
    win.mount.lens.setCurrentText("1/1.8in-1280x1024-f4")
    win.mount._apply_lens()
    win.mount.k.setValue(5)
    assert win.doc.plan.coverage_k == 5
    run_job(qtbot, win, win.replay_job.start)
    want = usecases.score(win.doc.plan).headline
    assert want.lensed and not want.met
    cell = win.replay_panel.table.item(0, col)
    assert cell.text() == want.coverage_brief == f"{100 * want.share:.1f} % NOT MET (k = 5)"
    assert cell.toolTip() == want.lines()[1] and cell.toolTip().startswith("COVERAGE NOT MET")
    assert cell.foreground().color().red() > 150
    again = run(usecases.replay_steps([("this layout", win.doc.plan)], [log]))
    assert win.replay_panel.results[0][1] == pytest.approx(again.rows[0][2])
    # the overlap undone: coverage is met again, and the next replay says so
    win.doc.undo_stack.undo()
    assert win.doc.plan.coverage_k == 1
    run_job(qtbot, win, win.replay_job.start)
    met = usecases.score(win.doc.plan).headline
    cell = win.replay_panel.table.item(0, col)
    assert met.met and cell.text() == met.coverage_brief == "100.0 % met (k = 1)"
    assert cell.toolTip().startswith("coverage met: ") and cell.foreground().color().red() < 150
    # a layout that breaks a mounting constraint: said in the column too, each in the tooltip
    from camplan.core.model.constraints import Constraints, Zone

    c = win.doc.plan.constraints
    fenced = win.doc.plan.replace(constraints=Constraints(
        regions=[Zone.rect(-100.0, -100.0, 100.0, 100.0)], min_spacing=c.min_spacing))  # fmt: skip
    lay = usecases.score(fenced)
    assert lay.violations and lay.headline.met
    win.replay_panel.show_results(win.replay_panel.results[:1], [lay])
    cell = win.replay_panel.table.item(0, col)
    assert cell.text() == f"100.0 % met (k = 1); {len(lay.violations)} constraint(s) NOT MET"
    assert cell.toolTip().splitlines()[1:] == [f"NOT MET: {v}" for v in lay.violations]
    assert cell.foreground().color().red() > 150


@pytest.mark.slow
def test_optimise_on_the_replay_equals_the_core_then_undo_and_the_other_method(
    qtbot, tmp_path, win, div_a_plan
):
    """The replay panel's "Optimise on these logs" is ``optimize --replay-log``: the
    opened Division A plan (lens, trusses, zone) solved with the Optimise panel's settings,
    its restarts ranked by the replay of a simulated Division A match and the best
    polished by the chosen method, as the core does it for the same plan; the layout
    applied (feasible), its replay in the window is the search's figure, undo restores
    the opened layout, and the compass search from there is the core's too."""
    from dataclasses import replace

    from camplan.core import usecases
    from camplan.core.app.narration import search_note
    from camplan.core.replay import SMOOTH_WIDTHS_MM
    from camplan.core.replay.stages import CompassPass, DescentStage, Ranked, SearchStage
    from camplan.core.solver import run
    from camplan.gui.presenters.common import Charted
    from tests.simgame import MatchParams, SimMatch

    div_a = MatchParams(field_length=12000.0, field_width=9000.0, robots_per_team=11)
    log = str(SimMatch(duration_s=15.0, seed=2, params=div_a).write(tmp_path / "a.log"))
    assert win.files.open_layout_file(str(div_a_plan))
    d = win.doc
    opened = d.cameras.copy()
    assert not win.replay_panel.optimize.isEnabled()
    win.replay_job.set_logs([log])
    assert win.replay_panel.optimize.isEnabled()
    win.optimize.n.setValue(4)
    win.optimize.seed.setValue(1)
    win.optimize.restarts.setValue(3)
    win.replay_panel.method.setCurrentIndex(1)
    seen, notes, bests, show = [], [], [], win.replay_job._optimize_progress
    headers = []

    def follow(p):  # what the window was told as the job went, and what it said
        seen.append(p)
        show(p)
        notes.append(win.replay_panel.note.text())
        bests.append(win.optimize.best.text())
        if isinstance(p, SearchStage) and p.cameras is not None:
            headers.append((p, win.value_label.text()))

    win.replay_job._optimize_progress = follow
    run_job(qtbot, win, win.replay_job.start_optimize, timeout=120_000)
    plan = Layout.load(div_a_plan).plan
    want, choice, data = run(usecases.replay_objective_steps(plan, [log], 4, "descent", seed=1,
                                                       restarts=3))  # fmt: skip
    # live: the E''' solve's chart, then the ranking and the descent's stages as they end
    solve_items = [p for p in seen if isinstance(p, Charted)]
    assert solve_items and len(win.optimize.curve.getData()[0]) == len(solve_items[-1].values)
    stages = [p for p in seen if isinstance(p, SearchStage)]
    ranked = Ranked(
        layouts=4,  # the 3 restarts and the plan's own layout
        lost_share=choice.ranked[0]["lost_share"],
        words="3 restart layouts (and the plan's current layout)",
    )
    # the worker forwards the latest record at most every 50 ms: the ranking's may be
    # dropped for the first stage's, but what arrives is the search's own (the cameras and
    # optics, shown as it goes, are not compared)
    assert all(replace(p, warnings=()) == ranked for p in stages if isinstance(p, Ranked))
    assert search_note(ranked)[1] == (
        "Ranked 3 restart layouts (and the plan's current layout): the best loses "
        f"{100 * ranked.lost_share:.2f} % of "
        "samples. Polishing it…"
    )
    last = [p for p in stages if isinstance(p, DescentStage)][-1]  # the last always arrives
    assert last.record() == choice.polish.stages[-1]
    assert last.width_mm == SMOOTH_WIDTHS_MM[-1] == 25.0
    assert (last.step, last.steps) == (4, 4) and search_note(last)[0] == 1.0
    # the header gives the drawn layout's share, saying when it is the mirrored samples'
    p, text = headers[-1]
    assert p is last and text.startswith(
        f"Lost share {100 * last.exact:.2f} % of the samples mirrored for the layout drawn"
    )
    for p, text in headers:
        assert ("of the samples mirrored" in text) == (not isinstance(p, Ranked))
    assert any(f"Smoothed descent: {100 * last.exact:.2f} % lost at width 25 mm" in t
               for t in notes)  # fmt: skip
    # the solve's end: its bar full and its best said, before the search's end
    assert win.optimize.progress.value() == 1000
    best_solved = min(solve_items[-1].best)
    assert f"Best objective: {best_solved:.4f} mm; now the search on the replay (Replay tab)" in (
        bests
    )
    assert win.statusBar().currentMessage() == win.replay_panel.note.text()
    np.testing.assert_allclose(d.cameras, want.cameras)
    assert d.value == pytest.approx(want.value, rel=1e-9)
    got = win.results.replay_choice
    assert got.polish.method == "descent" and got.lost_share == choice.lost_share
    assert got.ranked == choice.ranked and len(got.ranked) == 4  # 3 restarts, the plan's
    assert [r["restart"] for r in got.ranked].count("plan") == 1
    _feasible_on_trusses(d)
    note = win.replay_panel.note.text()
    assert f"{100 * choice.lost_share:.2f} % after ranking 3 restart layouts" in note
    assert re.search(r"smoothed descent \(4 stages, [0-9.]+ s, fitted at 15 Hz\)", note), note
    assert f"E''': {want.value:.4f} mm for the layout optimised" in win.optimize.best.text()
    head = d.headline  # the header: the plan's objective, E''' and coverage, not the search's
    assert win.value_label.text().startswith(head.text())
    # the chosen layout's replay is shown at once, beside the plan's before: the rows, the
    # chosen one's loss map
    shown = win.replay_panel.results
    assert [r.name for r, _ in shown] == ["optimised on the replay", "the plan's layout before"]
    assert shown[0][0].lost_share == choice.lost_share
    assert shown[0][0].dropouts == usecases.replay(want.plan, data).dropouts
    assert shown[1][0].lost_share == pytest.approx(choice.current["lost_share"])
    assert win.layers.loss_map is shown[0][0].loss_map and win.replay_panel.table.rowCount() == 2
    # both rows say their coverage, as the core scores the chosen layout and the plan before
    col = len(win.replay_panel.COLS) - 1
    for i, lay in enumerate((want, usecases.score(plan))):
        assert win.replay_panel.table.item(i, col).text() == lay.headline.coverage_brief != ""
    run_job(qtbot, win, win.replay_job.start)
    assert win.replay_panel.results[0][0].lost_share == pytest.approx(choice.lost_share)
    d.undo_stack.undo()
    np.testing.assert_allclose(d.cameras, opened)
    assert win.replay_panel.table.rowCount() == 0 and win.layers.loss_map is None  # stale: cleared
    win.replay_panel.method.setCurrentIndex(0)
    run_job(qtbot, win, win.replay_job.start_optimize, timeout=120_000)
    want, choice, data = run(usecases.replay_objective_steps(plan, [log], 4, "compass", seed=1,
                                                       restarts=3))  # fmt: skip
    np.testing.assert_allclose(d.cameras, want.cameras)
    assert win.results.replay_choice.polish.method == "compass"
    assert win.results.replay_choice.lost_share == choice.lost_share
    assert "compass search (" in win.replay_panel.note.text()
    passes = [p for p in seen if isinstance(p, CompassPass)]
    assert passes and passes[-1].evaluations == choice.polish.evaluations
    assert passes[-1].max_evaluations == 300
    assert any(f"Compass search: {100 * passes[-1].lost_share:.2f} % lost after "
               f"{passes[-1].evaluations} replays" in t for t in notes)  # fmt: skip
    assert search_note(passes[-1])[0] == passes[-1].evaluations / 300
    _feasible_on_trusses(d)
    # the search with the samples mirrored (the default, as in the core), then without
    assert passes[-1].mirrored is True and "(samples mirrored)…" in search_note(passes[-1])[1]
    assert win.results.replay_choice.polish.searched == choice.polish.searched
    assert "searched with the samples mirrored (" in win.replay_panel.note.text()
    win.replay_panel.mirror.setChecked(False)
    seen.clear()
    plan_now = d.plan  # the compass search's layout is the plan's now (it is ranked too)
    run_job(qtbot, win, win.replay_job.start_optimize, timeout=120_000)
    want, choice, data = run(usecases.replay_objective_steps(plan_now, [log], 4, "compass",
                                                       seed=1, restarts=3,
                                                       mirror=False))  # fmt: skip
    np.testing.assert_allclose(d.cameras, want.cameras)
    got = win.results.replay_choice
    assert got.polish.mirrored is False and got.lost_share == choice.lost_share
    assert got.polish.evaluations == choice.polish.evaluations
    assert "mirrored" not in win.replay_panel.note.text()
    assert all(not p.mirrored for p in seen if isinstance(p, SearchStage))
    _feasible_on_trusses(d)


def test_the_search_on_the_replay_moves_the_cameras_live_and_a_failure_puts_them_back(
    qtbot, tmp_path, win, monkeypatch
):
    """Each stage of the search draws its cameras on the field; a search that fails after
    a stage leaves the plan's cameras drawn (and the plan unchanged), not the stage's."""
    from camplan.core import usecases
    from camplan.core.errors import CamplanError
    from camplan.core.replay.stages import Ranked, SearchStage
    from camplan.core.solver import camera_order
    from tests.simgame import SimMatch

    log = str(SimMatch(duration_s=10.0, seed=2).write(tmp_path / "b.log"))
    real = usecases.replay_objective_search
    drawn, losses = [], []

    def failing(plan, solved, data, logs=(), method="compass", *, cancel=None, mirror=True):
        for st in real(plan, solved, data, logs, method, cancel=cancel, mirror=mirror):
            yield st
            if isinstance(st, Ranked):
                drawn.append(st.cameras.copy())
                losses.append(st.lost_share)
                raise CamplanError("the search broke after the ranking")

    monkeypatch.setattr(usecases, "replay_objective_search", failing)
    win.replay_job.set_logs([log])
    win.optimize.n.setValue(2)
    win.optimize.restarts.setValue(3)
    before = win.doc.cameras.copy()
    shown = []
    show = win.replay_job._optimize_progress

    headers = []

    def follow(p):
        show(p)
        if isinstance(p, SearchStage) and p.cameras is not None:
            shown.append([(m.pos().x(), m.pos().y()) for m in win.view.markers])
            headers.append(win.value_label.text())

    win.replay_job._optimize_progress = follow
    run_job(qtbot, win, win.replay_job.start_optimize)
    assert "the search broke after the ranking" in win.messages.last_error
    n_fixed = int(win.doc.fixed.sum()) if len(win.doc.fixed) else 0
    live = drawn[-1][camera_order(drawn[-1], n_fixed)]  # numbered as the result would be
    np.testing.assert_allclose(shown[-1], live[:, :2])  # the stage's, live
    np.testing.assert_array_equal(win.doc.cameras, before)
    now = [(m.pos().x(), m.pos().y()) for m in win.view.markers]
    np.testing.assert_allclose(now, before[:, :2])
    assert headers[-1].startswith(f"Lost share {100 * losses[-1]:.2f} % for the layout drawn")
    assert win.value_label.text().startswith(win.doc.headline.text())  # the plan's


def test_the_replay_tab_says_what_reading_warned_of_and_when_a_job_stopped(qtbot, tmp_path,
                                                                            win):  # fmt: skip
    """A Division B log replayed on the window's F180 plan: the tab and the status bar say
    the log's field is another size (the core's warning, word for word); an optimise on
    a log that cannot be replayed is refused before any restart is solved, and the tab
    says it stopped instead of showing the last progress."""
    from camplan.core import usecases
    from camplan.core.replay.stages import SearchStage
    from tests.simgame import SimMatch

    log = str(SimMatch(duration_s=5.0, seed=2).write(tmp_path / "b.log"))
    win.replay_job.set_logs([log])
    run_job(qtbot, win, win.replay_job.start)
    core = run_core_replay(usecases, win.doc.plan, log, venue=True)
    want = core.data.warnings + core.venue_notes  # what reading warned of, then the venue's
    assert any("the log's field differs from" in w for w in want)
    assert any("gives a position but no rotation" in w for w in core.venue_notes)
    assert win.results.replay_warnings == want
    note = win.replay_panel.note.text()
    assert note == f"Read with {len(want)} warning(s): " + "; ".join(want)
    assert win.replay_panel.table.rowCount() == len(win.results.replay.rows) >= 1
    # optimising on it: every stage's note says the warning too, not only the last
    notes, show = [], win.replay_job._optimize_progress

    def follow(p):
        show(p)
        if isinstance(p, SearchStage):
            notes.append(win.replay_panel.note.text())

    win.replay_job._optimize_progress = follow
    win.optimize.n.setValue(2)
    win.optimize.restarts.setValue(2)
    run_job(qtbot, win, win.replay_job.start_optimize)
    read = core.data.warnings  # the optimise replays the layouts only, not the venue's
    line = f"Read with {len(read)} warning(s): " + "; ".join(read)
    assert notes and all(t.endswith("\n" + line) for t in notes), notes
    assert win.replay_panel.note.text().endswith("\n" + line)
    win.replay_job._optimize_progress = show
    bad = tmp_path / "text.log"
    bad.write_text("not a log at all")
    win.replay_job.set_logs([log, str(bad)])
    win.optimize.n.setValue(2)
    before = win.doc.cameras.copy()
    run_job(qtbot, win, win.replay_job.start_optimize)
    assert "text.log" in win.messages.last_error and "not an SSL log" in win.messages.last_error
    assert win.replay_panel.note.text().startswith("Stopped: ")
    assert "not an SSL log" in win.replay_panel.note.text()
    assert len(win.optimize.curve.getData()[0] or []) == 0  # no restart was solved
    np.testing.assert_array_equal(win.doc.cameras, before)


def test_a_cancelled_optimise_on_the_replay_applies_the_best_so_far(qtbot, tmp_path, win,
                                                                     monkeypatch):  # fmt: skip
    """Cancel while the restarts are ranked: the window applies the layout ranked best so
    far (the first restart's, unpolished), says it was cancelled, and shows that layout's
    replay; cancelled before the logs are read, it applies the best E''' layout."""
    from camplan.core import usecases
    from tests.simgame import SimMatch

    log = str(SimMatch(duration_s=10.0, seed=2).write(tmp_path / "b.log"))
    real = usecases.replay_objective_search

    def cancelled_at_once(plan, solved, data, logs=(), method="compass", *, cancel=None,
                          mirror=True):  # fmt: skip
        win.runner.worker.cancel_event.set()  # as the Cancel button does, once the search started
        assert cancel.is_set()  # the search is told
        return (yield from real(plan, solved, data, logs, method, cancel=cancel,
                                mirror=mirror))  # fmt: skip

    monkeypatch.setattr(usecases, "replay_objective_search", cancelled_at_once)
    win.replay_job.set_logs([log])
    win.optimize.n.setValue(2)
    win.optimize.restarts.setValue(3)
    run_job(qtbot, win, win.replay_job.start_optimize)
    got = win.results.replay_choice
    assert got.polish.cancelled is True and len(got.ranked) == 1
    assert got.polish.evaluations == 0
    assert "(cancelled: best so far)" in win.replay_panel.note.text()
    assert win.replay_panel.results[0][0].lost_share == got.lost_share
    np.testing.assert_allclose(win.doc.cameras, got.cameras)
    read = usecases._replay_read

    def cancelled_while_reading(logs, options, z_R, cancel=None, jobs=1, field=None):
        cancel.set()
        return (yield from read(logs, options, z_R=z_R, cancel=cancel, jobs=jobs, field=field))

    monkeypatch.setattr(usecases, "_replay_read", cancelled_while_reading)
    run_job(qtbot, win, win.replay_job.start)  # the plain replay, cancelled: no error, no row
    assert win.messages.last_error is None  # a cancel is not an error
    assert "Cancelled before any sample was read." in win.replay_panel.note.text()
    plan = win.doc.plan
    run_job(qtbot, win, win.replay_job.start_optimize)
    assert win.results.replay_choice is None, win.messages.last_error
    assert "Cancelled before the replay" in win.replay_panel.note.text()
    want = usecases.solve(plan, 2, seed=win.optimize.seed.value(), restarts=3)
    np.testing.assert_allclose(win.doc.cameras, want.layout.cameras)
    assert win.replay_panel.table.rowCount() == 0  # the first layout's replay was cleared


def test_loss_map_is_summed_over_cells(win):
    d = win.doc
    grid = np.zeros(d.scenario.raster.shape)
    grid[10, 10] = 3
    grid[11, 12] = 2
    win.layers.loss_map = grid
    full, cell = win.layers.loss_grid()
    assert cell == 250.0 and full.max() == 5.0  # both in one 250 mm cell
    assert full.sum() == 5.0 * (250 / d.scenario.raster.step) ** 2


def test_replay_results_cleared_venue_drawn_shares_shown(qtbot, tmp_path, win):
    log = SimGame().write(tmp_path / "game.log")
    win.replay_job.set_logs([str(log)])
    run_job(qtbot, win, win.replay_job.start)
    assert win.replay_panel.table.rowCount() == 2
    assert "%" in win.replay_panel.table.item(0, 5).text()  # sightings per camera
    assert win.view.overlays.items["venue"] and "venue camera (log)" in win.view.overlays.shown
    win.doc.move_camera(0, 10.0, 10.0)
    assert win.replay_panel.table.rowCount() == 0 and win.layers.loss_map is None
    assert not win.view.overlays.items["venue"]
    assert "replay again" in win.replay_panel.note.text()


def test_the_search_stage_notes_name_their_figures():
    """The Replay tab's note for each kind of stage the core reports (values as given),
    from the one wording module both front ends use."""
    from dataclasses import replace

    from camplan.core.app.narration import search_line, search_note
    from camplan.core.replay.stages import (
        CompassPass,
        DescentStage,
        GridSearched,
        Ranked,
        Searching,
        SearchStage,
    )

    grid = GridSearched(grid_mm=250.0, evaluations=21, lost_share_snapped=0.00391,
                        lost_share_after=0.00349)  # fmt: skip
    frac, text = search_note(grid)
    assert frac == 1.0 and grid.drawn_share == 0.00349
    assert text == ("On the 250 mm mounting grid: 0.39 % lost once snapped, 0.35 % after 21 "
                    "replays on it…")  # fmt: skip
    stage = DescentStage(width_mm=50.0, exact=0.0052, iterations=1, smoothed=0.005,
                         coverage_holes=2, step=3, steps=4)  # fmt: skip
    frac, text = search_note(stage)
    assert frac == 3 / 4  # the third of the four widths
    assert text == "Smoothed descent: 0.52 % lost at width 50 mm (1 iteration, 2 coverage holes)…"
    assert search_note(replace(stage, mirrored=True)) == (
        frac, "Smoothed descent: 0.52 % lost at width 50 mm (1 iteration, 2 coverage holes) "
        "(samples mirrored)…")  # fmt: skip
    assert stage.record() == {"width_mm": 50.0, "smoothed": 0.005, "exact": 0.0052,
                              "iterations": 1, "coverage_holes": 2}  # fmt: skip
    compass = CompassPass(step_mm=100.0, lost_share=0.012, evaluations=30, max_evaluations=300)
    assert search_note(compass) == (0.1, "Compass search: 1.20 % lost after 30 replays "
                                         "(step 100 mm)…")  # fmt: skip
    assert search_line(compass) == "replay compass: step 100 mm, lost share 1.20 % (30 replays)"
    ranked = Ranked(layouts=4, lost_share=0.02, words="3 restart layouts")
    assert search_note(ranked) == (0.0, "Ranked 3 restart layouts: the best loses 2.00 % of "
                                        "samples. Polishing it…")  # fmt: skip
    assert search_line(ranked) == "replay: 3 restart layouts ranked, the best loses 2.00 %"
    assert search_line(ranked, mirror=True).endswith("with the samples mirrored (the shares "
                                                     "of its steps are of those)")  # fmt: skip
    start = Searching(method="descent", samples=900, mirrored=True)
    assert search_note(start) == (0.0, "Ranking the restarts on 900 samples, then the smoothed "
                                       "descent on them mirrored…")  # fmt: skip
    assert start.drawn_share is None
    assert search_note(SearchStage()) == (None, "Searching on the replay…")


@pytest.mark.slow
def test_a_layout_that_replays_worse_is_asked_about_before_it_is_applied(qtbot, tmp_path, win):
    """The plan's layout is not on the truss the plan now has, so it
    cannot be ranked and the search's layout replays worse: the window asks, shows both
    figures side by side, and keeps the plan's layout when told to (and applies it when
    told to), as the core's choice says."""
    from camplan.core import usecases
    from camplan.core.model.camera import Lens
    from camplan.core.model.constraints import Constraints, Truss
    from camplan.core.plan import Plan
    from camplan.core.solver import run
    from camplan.core.vision.views import Optic
    from tests.simgame import SimMatch

    log = SimMatch(duration_s=20.0, seed=6).write(tmp_path / "m.log")
    sc = Scenario.from_preset("ssl-div-b", camera_height=4000, grid_step=200)
    o = Optic(Lens(90.0, 70.0))
    cams = [[-2000.0, 0.0, 4000.0], [2000.0, 0.0, 4000.0]]
    plan = Plan(sc, cams, optics=(o, o),
                constraints=Constraints(trusses=[Truss(-4500, 2800, 4500, 2800)]))  # fmt: skip
    path = tmp_path / "p.json"
    usecases.score(plan).save(path)
    assert win.files.open_layout_file(str(path))
    d = win.doc
    win.replay_job.logs = [str(log)]
    win.optimize.n.setValue(2)
    win.optimize.restarts.setValue(2)
    win.optimize.seed.setValue(1)
    win.replay_panel.method.setCurrentIndex(0)  # compass
    for answer in (False, True):  # kept the first time: the same plan the second
        win.messages.prompts = ScriptedPrompts(apply_worse=answer)
        before, plan_now = d.cameras.copy(), d.plan
        run_job(qtbot, win, win.replay_job.start_optimize, timeout=120_000)
        choice = win.results.replay_choice
        _, want, _ = run(usecases.replay_objective_steps(plan_now, [str(log)], 2, "compass",
                                                         seed=1, restarts=2))  # fmt: skip
        assert choice.worse_than_current and want.worse_than_current
        assert choice.lost_share == pytest.approx(want.lost_share)
        ((kind, text),) = win.messages.prompts.asked
        assert kind == "apply_worse" and "before" in text and "optimised" in text
        assert f"{100 * choice.current['lost_share']:.2f}%" in text
        assert f"{100 * choice.lost_share:.2f}%" in text and "Why: " in text
        names = [r.name for r, _ in win.replay_panel.results]
        assert names == ["optimised on the replay", "the plan's layout before"]
        note = win.replay_panel.note.text()
        if answer:
            assert "applied as asked" in note
            np.testing.assert_allclose(d.cameras, choice.cameras)
        else:
            assert "the plan's layout is kept" in note
            np.testing.assert_allclose(d.cameras, before)
