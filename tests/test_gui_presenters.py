"""The presenters without the window: each is given its panel, the document, the results,
the runner and what it draws on, and nothing else. Stand-ins that have only the methods a
panel offers (and record what they were asked to show) prove that a presenter talks to its
panel through those methods alone; its results are the core's for the same plan."""

import dataclasses

import numpy as np
import pytest
from PySide6.QtWidgets import QWidget

from camplan.core import usecases
from camplan.core.solver import run
from camplan.gui.document import Document
from camplan.gui.messages import Messages
from camplan.gui.presenters import (
    FailuresPresenter,
    JobRunner,
    OptimizePresenter,
    SweepPresenter,
)
from camplan.gui.results import Results


class Recorder:
    """A stand-in that has only the methods named; every call is recorded."""

    def __init__(self, *methods, answers=None):
        self.calls: list = []
        self._methods = set(methods) | {"busy"}
        self._answers = answers or {}

    def __getattr__(self, name):
        if name.startswith("_") or name not in self._methods:
            raise AttributeError(f"a presenter reached for {name!r}, which is no method here")

        def call(*args, **kwargs):
            self.calls.append((name, args, kwargs))
            return self._answers.get(name)

        return call

    def called(self, name) -> list:
        return [(a, k) for n, a, k in self.calls if n == name]


@pytest.fixture
def host(qtbot):
    w = QWidget()
    qtbot.addWidget(w)
    return w


@pytest.fixture
def parts(host):
    doc = Document(host)
    doc.open_layout(usecases.from_template("paper-f180-2006"))
    status = Recorder("showMessage")
    messages = Messages(host, status)
    return doc, messages, Results()


def _wait(qtbot, runner):
    assert runner.worker is not None
    qtbot.waitUntil(lambda: runner.worker is None, timeout=60_000)


def test_the_optimise_presenter_shows_the_cores_solve_through_the_panels_methods(qtbot, host,
                                                                                parts):  # fmt: skip
    doc, messages, results = parts
    panel = Recorder("asked", "clear", "set_points", "show_progress", "show_result",
                     "take_options", answers={"asked": (3, 7, 2)})  # fmt: skip
    layers = Recorder("show_cameras", "show_plan")
    header = Recorder("show", "say")
    runner = JobRunner(host, messages, [panel])
    p = OptimizePresenter(doc, panel, runner, results, layers, header, messages)
    p.start()
    _wait(qtbot, runner)
    want = run(usecases.solve_steps(doc.plan, 3, seed=7, restarts=2))
    got = results.solved
    assert got is not None and messages.log == []
    np.testing.assert_array_equal(got.layout.cameras, want.layout.cameras)
    assert got.layout.value == want.layout.value
    np.testing.assert_array_equal(doc.cameras, want.layout.cameras)  # applied to the plan
    text = panel.called("show_result")[-1][0][0]
    assert text.startswith(f"Objective {want.layout.headline.objective:.4f}")
    assert "2 restarts" in text
    assert [a for a, _ in panel.called("busy")] == [(True,), (False,)]
    assert panel.called("set_points") and layers.called("show_cameras")


def test_the_sweep_presenter_applies_a_count_while_the_sweep_describes_the_plan(qtbot, host,
                                                                                parts):  # fmt: skip
    doc, messages, results = parts
    panel = Recorder("asked", "show_progress", "show_table", "verdict",
                     answers={"asked": (2, 3, 2), "verdict": "fit: ..."})  # fmt: skip
    optimize_panel = Recorder("asked", "take_options", answers={"asked": (9, 5, 16)})
    runner = JobRunner(host, messages, [panel])
    p = SweepPresenter(doc, panel, optimize_panel, runner, results, messages)
    p.start()
    _wait(qtbot, runner)
    want = run(usecases.sweep_steps(doc.plan, [2, 3], seed=5, restarts=2))
    table = panel.called("show_table")[0][0][0]
    assert [r.value for r in table.rows] == [r.value for r in want.table.rows]
    p.apply_n(3)
    np.testing.assert_array_equal(doc.cameras, want.layout(3).cameras)
    assert optimize_panel.called("take_options") == [((3,), {})]
    before = doc.cameras.copy()
    model = doc.scenario.model  # an edit of the problem: the sweep no longer describes it
    doc.set_model(dataclasses.replace(model, r_R=model.r_R + 10))
    p.apply_n(2)
    assert "was not applied" in messages.last_error
    np.testing.assert_array_equal(doc.cameras[:, :2], before[:, :2])


def test_the_failures_presenter_keeps_the_cores_rows_with_their_plan(qtbot, host, parts):
    doc, messages, results = parts
    panel = Recorder("show_rows", "clear", "tolerance_args", "show_progress", "show_tolerance")
    layers = Recorder("refresh_views", "refresh_layer", "select", "key")
    header = Recorder("show")
    runner = JobRunner(host, messages, [panel])
    p = FailuresPresenter(doc, panel, runner, results, layers, header, messages)
    p.start()
    _wait(qtbot, runner)
    want, _ = run(usecases.failures_steps(doc.plan))
    plan, rows = results.failures
    assert plan is doc.plan
    assert [r["value"] for r in rows] == [r["value"] for r in want]
    shown = panel.called("show_rows")[0][0][1]
    assert shown is rows
    p.plan_changed()
    assert results.failures is None and panel.called("clear")


def test_the_distribution_presenter_builds_what_the_log_holds(qtbot, host, parts, tmp_path,
                                                              monkeypatch):  # fmt: skip
    from camplan.gui.presenters import DistributionPresenter
    from tests.simgame import SimGame

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    doc, messages, results = parts
    log = SimGame().write(tmp_path / "game.log")
    options = {"team": "Beta", "mirror": True, "running_only": True, "source": "vision"}
    panel = Recorder("show_logs", "show_progress", "show_summary", "set_teams", "options",
                     "sigma_mm", answers={"options": options, "sigma_mm": 0.0})  # fmt: skip
    layers = Recorder("show")
    runner = JobRunner(host, messages, [panel])
    p = DistributionPresenter(doc, panel, runner, results, layers, messages)
    p.scan_logs([str(log)])
    _wait(qtbot, runner)
    assert panel.called("show_logs") == [((["game.log"],), {})]
    names = panel.called("set_teams")[0][0][0]
    assert "Alpha" in names and "Beta" in names
    p.build()
    _wait(qtbot, runner)
    truth = SimGame().expected_counts(doc.scenario.raster, source="vision", team="Beta",
                                      mirror=True)  # fmt: skip
    np.testing.assert_array_equal(doc.scenario.distribution.counts, truth)
    text, kw = panel.called("show_summary")[-1]
    assert f"Built: {int(truth.sum())} robot samples." in text[0]
    assert layers.called("show") == [(("distribution",), {})]
