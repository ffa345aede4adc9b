"""The window and the command line solve one venue alike: a template optimised in the
window gives what `camplan optimize --preset` gives; the header says the raster; the
switch that keeps each sensor's lie is a plan option, undoable."""

import io
import json

import numpy as np
import pytest
from PySide6.QtCore import QSettings

from camplan.core import usecases
from camplan.core.cli import main
from camplan.core.model.field import VENUES
from camplan.gui.window import ScriptedPrompts


@pytest.fixture
def settings(tmp_path):
    return QSettings(str(tmp_path / "settings.ini"), QSettings.Format.IniFormat)


@pytest.fixture
def window(qtbot, settings):
    from camplan.gui.app import make_window

    w = make_window(None, settings)
    w.prompts = ScriptedPrompts()
    qtbot.addWidget(w)
    w.resize(1280, 720)
    w.show()
    yield w
    if w.worker is not None:
        w.worker.stop_and_wait()


def _optimise(qtbot, w):
    w.jobs.start_optimise()
    assert w.worker is not None, w.last_error
    qtbot.waitUntil(lambda: w.worker is None, timeout=120_000)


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
    assert window.jobs.load_distribution_file(str(dist))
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
