"""The Distribution panel and its presenter, and the distribution files: logs read and built as
the core builds them, saved and loaded."""

import json

import numpy as np
import pytest

from camplan.core import Scenario, evaluate
from camplan.core.io.layout import Layout
from camplan.gui.window import ScriptedPrompts
from tests.guikit import run_job
from tests.simgame import SimGame


def test_logs_load_through_the_worker(qtbot, tmp_path, win):
    log = SimGame().write(tmp_path / "game.log")
    run_job(qtbot, win, lambda: win.distribution_job.scan_logs([str(log)]))
    teams = [win.distribution.team.itemText(i) for i in range(win.distribution.team.count())]
    assert "Alpha" in teams and "Beta" in teams
    assert "Alpha" in win.distribution.summary.toPlainText()
    win.distribution.team.setCurrentText("Beta")
    win.distribution.src.setCurrentText("vision")
    assert not win.distribution.mirror.isChecked()  # off by default, as on the command line
    win.distribution.mirror.setChecked(True)
    run_job(qtbot, win, win.distribution_job.build)
    dist = win.doc.scenario.distribution
    truth = SimGame().expected_counts(
        win.doc.scenario.raster, source="vision", team="Beta", mirror=True
    )
    np.testing.assert_array_equal(dist.counts, truth)
    assert win.doc.value == pytest.approx(evaluate(win.doc.scenario, win.doc.cameras))


@pytest.mark.slow
def test_the_window_builds_from_cached_samples_after_another_choice(
    qtbot, tmp_path, win, monkeypatch
):
    """The window reads two logs in processes and keeps their samples; building
    again with another team or mirroring reads no log, and every build is the core's
    distribution for the same options (also after the options change back)."""
    from camplan.core.logs.occupancy import OccupancyOptions, distribution_steps
    from camplan.core.solver import run as drive

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    root = tmp_path / "xdg" / "camplan" / "samples"
    a = SimGame().write(tmp_path / "a.log")
    b = SimGame(seed=1, colour_swap=True).write(tmp_path / "b.log")
    run_job(qtbot, win, lambda: win.distribution_job.scan_logs([str(a), str(b)]))
    win.distribution.src.setCurrentText("vision")
    raster = win.doc.scenario.raster

    def core(**opts):
        return drive(distribution_steps([a, b], raster, OccupancyOptions(**opts))).distribution

    import camplan.core.logs.sampling as sampling

    entries = None
    read = []  # the read loop over a log's messages, run in this process (one log of the
    real_read = sampling._read_log  # two is read here, beside one worker process)
    for team, mirror in (("Beta", True), ("Alpha", False), ("yellow", True), ("Beta", True)):
        if entries is not None:  # after the first build: the samples come from the cache
            monkeypatch.setattr(sampling, "_read_log",
                                lambda *a, **k: read.append(1) or real_read(*a, **k))  # fmt: skip
        win.distribution.team.setCurrentText(team)
        win.distribution.mirror.setChecked(mirror)
        run_job(qtbot, win, win.distribution_job.build)
        assert read == []  # (before the core's own build below, which reads the logs)
        monkeypatch.setattr(sampling, "_read_log", real_read)
        dist = win.doc.scenario.distribution
        o = win.distribution.options()
        assert (o["team"], o["mirror"]) == (team, mirror)
        np.testing.assert_array_equal(dist.counts, core(**o).counts)
        assert win.doc.value == pytest.approx(evaluate(win.doc.scenario, win.doc.cameras))
        text = win.distribution.summary.toPlainText()
        assert text.count("Built:") == 1 and f"Built: {int(dist.counts.sum())} " in text
        # an entry written again would be a new file (written beside, then renamed)
        now = [(e, e.stat().st_ino) for e in sorted(root.glob("*.samples"))]
        if entries is None:
            entries = now
        else:  # the same files, used again: no log was read again
            assert now == entries
    assert len(entries) >= 2


def test_distribution_round_trip_through_the_window(qtbot, win, tmp_path):
    from camplan.core import Distribution
    from camplan.core.cli import main

    sc = Scenario.from_preset("f180-2006", grid_step=100)
    p = np.ones(sc.raster.shape)
    p[:12] = 9.0
    Distribution(sc.raster.x, sc.raster.y, p, source="made").save(tmp_path / "D.npz")
    plan = tmp_path / "p.json"
    argv = [
        "optimize",
        "--preset",
        "f180-2006",
        "--cameras",
        "3",
        "--distribution",
        str(tmp_path / "D.npz"),
    ]
    assert main([*argv, "--restarts", "2", "--quiet", "--out", str(plan)]) == 0
    value = json.loads(plan.read_text())["objective"]["value"]
    assert win.files.open_layout_file(str(plan))
    assert win.doc.value == pytest.approx(value, rel=1e-6)
    out = tmp_path / "sub" / "q.json"
    out.parent.mkdir()
    assert win.files.save_layout_to(str(out))
    assert win.files.open_layout_file(str(out))
    assert win.doc.value == pytest.approx(value, rel=1e-6)
    assert Layout.load(out).value == pytest.approx(value, rel=1e-6)
    # Gone: the window asks; "uniform" scores on a uniform distribution.
    (tmp_path / "D.npz").unlink()
    win.messages.prompts.answers["distribution"] = ("cancel", None)
    assert not win.files.open_layout_file(str(out))
    win.messages.prompts.answers["distribution"] = ("uniform", None)
    assert win.files.open_layout_file(str(out))
    assert win.doc.scenario.distribution.source == "uniform"


def test_the_window_refuses_a_distribution_of_another_field(qtbot, win, tmp_path, settings):
    # its raster is resampled onto the field's: coverage is judged where the field is
    import argparse

    from camplan.core import Distribution
    from camplan.gui.app import make_window

    def saved(preset, name):
        sc = Scenario.from_preset(preset, grid_step=100)
        path = tmp_path / name
        p = np.ones(sc.raster.shape)
        p[: sc.raster.nx // 3] = 5.0
        Distribution(sc.raster.x, sc.raster.y, p, source=name).save(path)
        return path

    div_b, f180 = saved("ssl-div-b", "b.npz"), saved("f180-2006", "f.npz")
    plan, errors = win.doc.plan, len(win.messages.log)
    assert win.doc.scenario.field.name == "f180-2006"
    assert not win.files.load_distribution_file(str(div_b))
    assert len(win.messages.log) == errors + 1
    assert "lies on a raster over x -4800..4800, y -3300..3300 mm" in win.messages.last_error
    assert "field 'f180-2006' needs" in win.messages.last_error
    assert win.doc.plan is plan  # nothing changed, nothing to undo
    # this field's own distribution (another step) is taken, and scores as the core does
    assert win.files.load_distribution_file(str(f180))
    assert win.doc.scenario.raster.step == 100.0
    from camplan.core import usecases

    mine = usecases.with_distribution(plan, Distribution.load(f180), str(f180))
    assert win.doc.value == pytest.approx(usecases.score(mine).value, rel=1e-9)
    win.doc.undo_stack.undo()
    assert win.doc.plan.scenario.distribution is plan.scenario.distribution
    # `camplan gui --distribution b.npz` opens on the field it was built for
    args = argparse.Namespace(layout=None, distribution=str(div_b), preset=None, layer=None)
    built = Distribution.load(div_b)
    built.meta["field"] = {"name": "ssl-div-b"}
    built.save(div_b)
    other = make_window(args, settings)
    qtbot.addWidget(other)
    assert other.doc.scenario.field.name == "ssl-div-b"
    assert (
        other.doc.scenario.raster.shape
        == Scenario.from_preset("ssl-div-b", grid_step=100).raster.shape
    )
    other.close()


def test_a_csv_of_positions_loads_in_the_window_as_the_core_builds_it(qtbot, win, tmp_path):
    # Load grid / CSV with a CSV builds with the default sampling options
    from camplan.core import usecases
    from camplan.core.solver import run as drive

    pos = tmp_path / "p.csv"
    pos.write_text("x_mm,y_mm,weight\n0,0,2\n-1000,500,1\n1200,-300,1\n")
    plan, errors = win.doc.plan, len(win.messages.log)
    assert win.files.load_distribution_file(str(pos))
    assert len(win.messages.log) == errors
    core = drive(usecases.distribution_steps([str(pos)], plan)).distribution
    got = win.doc.scenario.distribution
    np.testing.assert_array_equal(got.p, core.p)
    assert got.counts.sum() == 4
    assert win.doc.value == pytest.approx(
        usecases.score(usecases.with_distribution(plan, core)).value, rel=1e-12
    )


def test_a_built_distribution_is_saved_beside_the_plan(qtbot, win, tmp_path):
    from camplan.core import Distribution

    sc = win.doc.scenario
    p = np.ones(sc.raster.shape)
    p[:5] = 4.0
    win.doc.set_distribution(Distribution(sc.raster.x, sc.raster.y, p, source="built from logs"))
    win.doc.move_camera(0, 100.0, 50.0)
    value = win.doc.value
    assert win.files.save_layout_to(str(tmp_path / "p.json"))
    assert ("save_distribution", str(tmp_path / "p.distribution.npz")) in win.messages.prompts.asked
    assert (tmp_path / "p.distribution.npz").is_file()
    back = Layout.load(tmp_path / "p.json")
    assert back.value == pytest.approx(value, rel=1e-6)
    assert json.loads((tmp_path / "p.json").read_text())["distribution"]["path"] == (
        "p.distribution.npz"
    )
    # undo past "Set distribution" and redo bring back the plan with the file it names, so
    # that it saves and opens again
    for _ in range(2):
        win.doc.undo_stack.undo()
    assert win.doc.scenario.distribution.source != "built from logs"
    for _ in range(2):
        win.doc.undo_stack.redo()
    assert win.doc.plan.distribution_file == str(tmp_path / "p.distribution.npz")
    asked = len(win.messages.prompts.asked)
    assert win.files.save_layout_to(str(tmp_path / "p.json"))
    assert len(win.messages.prompts.asked) == asked  # nothing to ask: the file is known
    assert json.loads((tmp_path / "p.json").read_text())["distribution"]["path"] == (
        "p.distribution.npz"
    )
    assert win.files.open_layout_file(str(tmp_path / "p.json"))
    assert win.doc.value == pytest.approx(Layout.load(tmp_path / "p.json").value, rel=1e-9)


def test_a_log_on_another_field_warns_in_the_window(qtbot, win, tmp_path):
    """A log of another field warns in the window as on the command line."""
    from camplan.core.model.field import PRESETS

    log = SimGame().write(tmp_path / "game.log")  # its geometry is the f180-2006 field
    win.doc.set_field(PRESETS["ssl-div-b"], "ssl-div-b")
    run_job(qtbot, win, lambda: win.distribution_job.scan_logs([str(log)]))
    run_job(qtbot, win, win.distribution_job.build)
    assert any("differs from ssl-div-b" in w for w in win.results.distribution_warnings)
    assert "differs from ssl-div-b" in win.distribution.summary.toPlainText()
    assert win.doc.scenario.distribution.meta["field"]["name"] == "ssl-div-b"


def test_a_distribution_is_resampled_not_dropped_and_another_one_is_named(qtbot, win, tmp_path):
    """A new raster step resamples the plan's distribution by area (said
    in the status bar), undo brings the old back; a distribution file with another grid
    than the plan's, chosen when the plan's is missing, is named, and the plan is marked
    unsaved; the question is asked in the window's words."""
    from camplan.core import Distribution
    from camplan.core.cli import main

    sc = Scenario.from_preset("f180-2006", grid_step=100)
    p = np.ones(sc.raster.shape)
    p[:12] = 9.0
    made = Distribution(sc.raster.x, sc.raster.y, p, source="made")
    made.save(tmp_path / "D.npz")
    plan = tmp_path / "p.json"
    argv = [
        "optimize",
        "--preset",
        "f180-2006",
        "--cameras",
        "3",
        "--distribution",
        str(tmp_path / "D.npz"),
    ]
    assert main([*argv, "--grid-step", "100", "--restarts", "2", "--quiet", "--out",
                 str(plan)]) == 0  # fmt: skip
    assert win.files.open_layout_file(str(plan))
    d = win.doc
    assert d.scenario.distribution.sha256 == made.sha256 and not d.is_dirty()
    opened = d.scenario.distribution
    win.model_panel.step.setValue(50)
    win.model_panel.step.editingFinished.emit()
    dist = d.scenario.distribution
    assert dist.source == opened.source
    assert dist.p.shape == (sc.raster.nx * 2 - 1, sc.raster.ny * 2 - 1)
    want = opened.resampled(d.scenario.raster)
    np.testing.assert_allclose(dist.p, want.p)
    assert "resampled by area" in win.statusBar().currentMessage()
    assert "resampled by area" in d.note and d.is_dirty()
    d.undo_stack.undo()
    assert d.scenario.distribution.sha256 == made.sha256
    # the plan's distribution is gone; another grid is chosen
    (tmp_path / "D.npz").unlink()
    other = Distribution(sc.raster.x, sc.raster.y, np.ones(sc.raster.shape) + p, source="other")
    other.save(tmp_path / "E.npz")
    win.messages.prompts = ScriptedPrompts(distribution=("file", str(tmp_path / "E.npz")))
    assert win.files.open_layout_file(str(plan))
    ((kind, text),) = win.messages.prompts.asked
    assert kind == "distribution"
    assert d.scenario.distribution.sha256 == other.sha256
    assert d.is_dirty()
    assert (
        "E.npz" in win.messages.last_error
        and "is not the one the plan was made with" in win.messages.last_error
    )
    # the question in the window's words
    from camplan.core.plan import DistributionMissing

    e = DistributionMissing(str(plan), str(tmp_path / "D.npz"), "no such file", made.sha256)
    assert "--distribution" not in e.window_text() and "uniform distribution" in e.window_text()
