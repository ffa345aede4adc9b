"""The window as a whole, offscreen: opening, closing, settings, its header, its messages, its
layout on the screen, headless runs."""

import json

import numpy as np
import pytest

from camplan.core import Scenario, evaluate
from camplan.gui.window import ScriptedPrompts
from tests.guikit import run_job


def test_a_fresh_window_opens_on_division_a_then_on_the_last_plan(qtbot, settings, tmp_path):
    from camplan.core import usecases
    from camplan.gui.app import make_window

    w = make_window(None, settings)
    qtbot.addWidget(w)
    d = w.doc
    assert d.scenario.field.name == "ssl-div-a" and len(d.cameras) == 2
    assert all(o.lens.name == "BFS-U3-51S5C-C-f5" for o in d.optics)
    assert d.value == pytest.approx(usecases.from_template("ssl-div-a").value)
    assert d.report.share == 1.0 and not d.is_dirty()
    names = [a.text() for a in w.template_menu.actions()]
    assert names == [
        "SSL Division A: 2 cameras at 6 m",
        "SSL Division B: 1 camera at 6 m",
        "Paper: F180 2006, 9 cameras at 4 m",
    ]
    w.template_menu.actions()[1].trigger()
    assert d.scenario.field.name == "ssl-div-b" and len(d.cameras) == 1
    assert w.files.save_layout_to(str(tmp_path / "b.json"))
    w.close()
    again = make_window(None, settings)
    qtbot.addWidget(again)
    assert again.doc.path == str(tmp_path / "b.json")
    assert again.doc.scenario.field.name == "ssl-div-b"


def test_window_opens_on_a_ready_plan(win):
    d = win.doc
    assert d.scenario.field.name == "f180-2006" and d.scenario.distribution.source == "uniform"
    assert len(d.cameras) == 9 and len(win.view.markers) == 9
    assert d.value == pytest.approx(evaluate(Scenario.from_preset("f180-2006"), d.cameras))
    assert f"{d.value:.4f}" in win.value_label.text()
    assert win.cameras.table.rowCount() == 9


def test_close_mid_run_stops_the_worker(qtbot, settings):
    from camplan.gui.app import make_window

    w = make_window(None, settings)
    qtbot.addWidget(w)
    w.show()
    w.optimize.restarts.setValue(5000)
    w.optimize_job.start()
    worker = w.runner.worker
    seen: list = []  # (not qtbot.waitSignal: see test_cancel_keeps_the_best_so_far)
    worker.sigProgress.connect(lambda item: seen.append(1))
    qtbot.waitUntil(lambda: bool(seen), timeout=30_000)
    before = w.doc.cameras.copy()
    w.optimize.seed.setValue(77)  # changed while the job runs: saved by the close itself
    w.close()
    assert worker.isFinished() and w.runner.worker is None
    assert int(settings.value("params/seed")) == 77  # (start_optimize saved the old one)
    assert np.array_equal(w.doc.cameras, before)  # the stopped solve was not applied


def test_settings_survive_a_restart(qtbot, settings):
    from camplan.gui.app import make_window

    a = make_window(None, settings)
    qtbot.addWidget(a)
    a.optimize.n.setValue(6)
    a.optimize.seed.setValue(42)
    a.close()
    b = make_window(None, settings)
    qtbot.addWidget(b)
    assert b.optimize.seed.value() == 42
    assert b.settings.value("window/geometry") is not None


@pytest.mark.slow
def test_screenshot_and_exports_are_real_pictures(tmp_path, win):
    from PySide6.QtGui import QImage

    from camplan.gui.app import write_screenshot

    shot = tmp_path / "shot.png"
    sheet_png, sheet_pdf, view_png = (tmp_path / n for n in ("s.png", "s.pdf", "v.png"))
    win.files.export_sheet(str(sheet_png))
    win.files.export_sheet(str(sheet_pdf))
    win.files.export_view(str(view_png))
    assert sheet_pdf.read_bytes()[:5] == b"%PDF-"
    write_screenshot(win, str(shot), (1200, 800))
    for path in (shot, sheet_png, view_png):
        img = QImage(str(path))
        assert img.width() > 300 and img.height() > 300
        arr = np.frombuffer(
            img.convertToFormat(QImage.Format.Format_RGB32).constBits(), np.uint8
        ).reshape(img.height(), img.width(), 4)[..., :3]
        assert arr.std() > 20, f"{path.name} looks blank"
        assert len(np.unique(arr.reshape(-1, 3)[::97], axis=0)) > 20


@pytest.mark.slow
def test_headless_window_run_equals_the_command_line(tmp_path, div_a_plan):
    import subprocess
    import sys

    from camplan.core.cli import main

    code = main(["optimize", "--plan", str(div_a_plan), "--seed", "2", "--quiet", "--out",
                 str(tmp_path / "cli.json")])  # fmt: skip
    assert code == 0
    r = subprocess.run(
        [sys.executable, "-m", "camplan.gui.launch", "gui", "--layout", str(div_a_plan),
         "--optimize", "4", "--seed", "2", "--save", str(tmp_path / "gui.json")],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    a = json.loads((tmp_path / "cli.json").read_text())
    b = json.loads((tmp_path / "gui.json").read_text())
    assert b["objective"]["value"] == pytest.approx(a["objective"]["value"], rel=1e-3)
    assert b["feasible"] and b["constraints"] == a["constraints"]
    assert [c["lens"] for c in b["cameras"]] == [c["lens"] for c in a["cameras"]]


def test_quit_asks_before_discarding(qtbot, win):
    win.doc.move_camera(0, 123.0, 45.0)
    win.messages.prompts.answers["discard"] = "cancel"
    assert not win.close()  # the close is refused: the plan stays
    assert win.isVisible() and win.doc.cameras[0, 0] == 123.0
    win.messages.prompts.answers["discard"] = "discard"
    assert win.close()


@pytest.mark.slow
def test_headless_sweep_and_apply(tmp_path, div_a_plan):
    import subprocess
    import sys

    out = tmp_path / "swept.json"
    r = subprocess.run(
        [sys.executable, "-m", "camplan.gui.launch", "gui", "--layout", str(div_a_plan),
         "--sweep", "2-3", "--apply", "3", "--restarts", "2", "--save", str(out)],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    d = json.loads(out.read_text())
    assert len(d["cameras"]) == 3 and d["feasible"]
    for c in d["cameras"]:
        assert abs(abs(c["y"]) - 3000) < 1e-3 and not (-3999 < c["x"] < -2001)
        assert c["lens"]["name"] == "1/1.8in-1280x1024-f4" and c["orientation"]["yaw"] == 90


def test_window_fits_1280_by_720(qtbot, win):
    hint = win.minimumSizeHint()
    assert hint.width() <= 1280 and hint.height() <= 720
    win.resize(1280, 720)
    qtbot.wait(10)
    assert win.height() <= 720 and win.width() <= 1280


def test_a_long_header_takes_a_second_line_before_it_is_cut(qtbot):
    # at 1280 px the header names the constraint a plan breaks, whole, on a second line if
    # need be (not cut to "... NOT MET: c…")
    from camplan.gui.panels._widgets import ElidedLabel

    label = ElidedLabel(lines=2)
    qtbot.addWidget(label)
    label.show()
    parts = ["Objective 37,161 mm", "E''' 16.5230 mm", "Coverage 96.6 % NOT MET (k = 1)",
             "NOT MET: camera 5 lies in forbidden zone 1 (+3 more)", "(8 cameras)"]  # fmt: skip
    text = "   ".join(parts)
    label.setText(text)
    fm = label.fontMetrics()
    one = label.sizeHint().height()
    for width, rows in ((fm.horizontalAdvance(text) + 20, 1),
                        (fm.horizontalAdvance("   ".join(parts[:3])) + 20, 2)):  # fmt: skip
        label.resize(width, 60)
        qtbot.wait(10)
        shown = label.shown_lines()
        assert len(shown) == rows and not label.elided()
        assert "   ".join(shown) == text  # broken between the header's parts, nothing cut
        assert label.sizeHint().height() == one + (rows - 1) * fm.lineSpacing()
    assert shown[0] == "   ".join(parts[:3])
    # narrower still: the second line is elided, the whole text stays text()
    label.resize(fm.horizontalAdvance(parts[0] + "   " + parts[1]) + 10, 60)
    qtbot.wait(10)
    shown = label.shown_lines()
    assert len(shown) == 2 and shown[1].endswith("\u2026") and label.elided()
    assert label.text() == text
    # one line (the default) elides at once
    single = ElidedLabel(text)
    qtbot.addWidget(single)
    single.resize(300, 30)
    assert len(single.shown_lines()) == 1 and single.elided()


def test_cycles_are_collected_in_the_gui_thread_while_a_window_is_open(qtbot, settings):
    """While a window is open, a cycle made garbage is not collected in a job's thread,
    however much that thread allocates, but by the window's thread (a Qt object freed
    in a job's thread deadlocked the replay job); the automatic collector is back on
    when the last window closes."""
    import gc
    import threading

    from camplan.gui.app import make_window
    from camplan.gui.collector import MainThreadCollection

    assert gc.isenabled()
    w = make_window(None, settings)
    w.messages.prompts = ScriptedPrompts()
    qtbot.addWidget(w)
    shared = MainThreadCollection.shared()
    assert not gc.isenabled() and shared.holders == 1
    freed_in: list = []

    class Witness:
        def __del__(self):
            freed_in.append(threading.current_thread().name)

    a = Witness()
    a.cycle = [a]  # only the collector can free it
    del a

    def allocate():
        junk = []
        for _ in range(50):
            junk = [[junk] for _ in range(2000)]  # containers: counted by the collector
        assert gc.get_count()[0] > gc.get_threshold()[0]  # automatic one would have run

    t = threading.Thread(target=allocate, name="job")
    t.start()
    t.join()
    assert freed_in == []
    before = list(shared.collections)
    qtbot.waitUntil(lambda: freed_in != [], timeout=5000)
    assert freed_in == [threading.main_thread().name]
    assert sum(shared.collections) > sum(before)
    w.close()
    assert gc.isenabled() and shared.holders == 0


def test_error_boxes_do_not_pile_up(qtbot, win):
    """One message box at a time; newer messages go into it."""
    from PySide6.QtWidgets import QMessageBox

    for k in range(5):
        win.show_error(f"problem {k}\nline two of {k}")
    boxes = [b for b in win.findChildren(QMessageBox) if b.isVisible()]
    assert len(boxes) == 1
    box = boxes[0]
    assert box.text() == "problem 4" and "5 messages" in box.informativeText()
    assert all(f"problem {k}" in box.detailedText() for k in range(5))
    assert win.messages.log[-1] == "problem 4\nline two of 4" and len(win.messages.log) == 5
    box.done(0)
    qtbot.waitUntil(lambda: win.messages._box is None)
    win.show_error("a new one")
    boxes = [b for b in win.findChildren(QMessageBox) if b.isVisible()]
    assert len(boxes) == 1 and boxes[0].text() == "a new one"
    boxes[0].done(0)


def test_every_plan_panel_fits_its_dock_whole(qtbot, win):
    """At a 1280 x 720 window no panel of the plan dock is cut off on the right (its
    coverage words were): each fits its scroll area's width, with room for the bar."""
    win.resize(1280, 720)
    tabs = win.side_tabs
    for i in range(tabs.count()):
        tabs.setCurrentIndex(i)
        qtbot.wait(10)
        area = tabs.widget(i)
        panel = area.widget()
        assert area.viewport().width() >= panel.minimumSizeHint().width(), tabs.tabText(i)
        assert not area.horizontalScrollBar().isVisible(), tabs.tabText(i)


def test_long_table_headers_take_two_lines_and_keep_their_text(qtbot):
    # at 1280 x 720 the Failures tab's headers are whole (two lines where a column is
    # narrower than its header)
    from camplan.gui.panels._widgets import result_table, two_lines

    assert two_lines("coverage") == "coverage"
    assert two_lines("with hole penalty") == "with hole\npenalty"
    assert two_lines("raster points short") == "raster\npoints short"
    cols = ["camera failed", "E''' (mm)", "with hole penalty", "coverage", "raster points short"]
    t = result_table(cols)
    qtbot.addWidget(t)
    t.resize(420, 200)
    t.show()
    qtbot.wait(10)
    head = t.horizontalHeader()
    fm = head.fontMetrics()
    for k, c in enumerate(cols):
        item = t.horizontalHeaderItem(k)
        assert item.toolTip() == c and item.text().replace("\n", " ") == c
        for line in item.text().split("\n"):  # each line fits its section
            assert fm.horizontalAdvance(line) <= head.sectionSize(k), (c, line)
    assert head.height() >= 2 * fm.lineSpacing()


@pytest.mark.slow
def test_the_header_shows_what_was_minimised_and_coverage_not_met(qtbot, win):
    """The header's first figure is the objective the solver lowers
    (E''' + the price of holes), E''' beside it, then coverage; in warning colour when
    coverage is not met; after an optimise the objective never appears to rise; the
    states between actions (an edit, undo, redo) show the plan's own figures."""
    from camplan.core import usecases
    from camplan.core.model.camera import Lens
    from camplan.core.words import mm

    d = win.doc
    assert "every camera sees the whole field" in win.value_label.text()  # no lens
    # a lens too narrow for nine cameras to see the whole F180 field from 4 m
    assert d.revise("Set lens", lens=Lens(22.0, 17.0, (640, 480)))
    want = usecases.score(d.plan)
    head = d.headline
    assert not head.met and head.holes == len(want.report.holes) > 0
    assert head.objective == pytest.approx(want.report.objective, rel=1e-12)
    assert head.objective > head.value == pytest.approx(want.value, rel=1e-12)
    text = win.value_label.text()
    assert text == head.text() + "   (9 cameras)"
    assert text.startswith(f"Objective {mm(head.objective)}   E''' {mm(want.value)}   Coverage")
    assert "NOT MET" in text and "215, 25, 28" in win.value_label.styleSheet()
    assert "raster points unseen: " in win.value_label.toolTip()
    # the long red header does not widen the window
    win.resize(900, 700)
    qtbot.wait(20)
    assert win.width() <= 900 and win.value_label.elided()
    before = head.objective
    win.optimize.n.setValue(9)
    win.optimize.restarts.setValue(2)
    run_job(qtbot, win, win.optimize_job.start)
    after = d.headline
    core = usecases.solve(d.plan.replace(cameras=want.cameras), 9, seed=d.plan.options.seed,
                          restarts=2)  # fmt: skip
    assert after.objective == pytest.approx(core.layout.report.objective, rel=1e-9)
    assert after.objective <= before
    assert win.value_label.text().startswith(after.text())
    d.undo_stack.undo()  # the narrow-lens plan again: its own figures
    assert win.value_label.text().startswith(head.text())
    d.undo_stack.undo()  # no lens
    assert "every camera sees the whole field" in win.value_label.text()
    assert win.value_label.styleSheet() == ""


def test_the_header_says_a_large_objective_in_whole_mm(qtbot, win):
    """While a solve runs the header shows its best objective so far, in the words of the
    finished header (whole mm above 1 m), not 1095651.6015 mm."""
    win.header.show(1095651.6015)
    assert win.value_label.text().startswith("Objective 1,095,652 mm")
    win.header.show(41.84091)
    assert win.value_label.text().startswith("Objective 41.8409 mm")


def test_fixed_cameras_outside_the_constraints_are_noted_in_the_header(qtbot, win, tmp_path):
    """A layout whose fixed cameras lie outside the allowed region opens feasible (they are
    not judged), and the header says what they break, all of it in its tooltip."""
    from camplan.core import usecases
    from camplan.core.model.constraints import Constraints, Zone
    from camplan.core.plan import Plan

    sc = Scenario.from_preset("ssl-div-a", grid_step=100)
    plan = Plan(sc, [[0.0, 0.0, 6000.0], [100.0, 0.0, 6000.0], [-4000.0, 0.0, 6000.0]],
                fixed=[True, True, False],
                constraints=Constraints(regions=[Zone.rect(-6600.0, -4800.0, -1000.0, 4800.0)],
                                        min_spacing=1000.0))  # fmt: skip
    lay = usecases.score(plan)
    assert lay.feasible and len(lay.fixed_notes) == 3
    path = tmp_path / "fixed.json"
    lay.save(path)
    assert win.files.open_layout_file(str(path))
    assert "note: fixed camera(s) outside the constraints (3)" in win.value_label.text()
    assert "NOT MET" not in win.value_label.text()
    tip = win.value_label.toolTip()
    assert all(n in tip for n in lay.fixed_notes)
