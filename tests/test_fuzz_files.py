"""A bounded, seeded campaign against every file camplan reads besides logs
(those are in test_fuzz_logs.py) and the `.npz` bit flips (test_robust_inputs.py):
plan/layout JSON, position CSVs, the camera catalogue, and the window's Open. Only the
program's own errors come out, the JSON printed is strict, nothing is half written.

CAMPLAN_FUZZ_SCALE=20 (say) runs twenty times as many cases.
"""

import copy
import io
import json
import os
import random

import pytest

from camplan.core import usecases
from camplan.core.cli import main
from camplan.core.cli.reports import layout_text
from camplan.core.errors import CamplanError
from camplan.core.io.layout import Layout
from camplan.core.model.camera import parse_catalogue

SCALE = int(os.environ.get("CAMPLAN_FUZZ_SCALE", "1"))
VALUES = [[], "str", 5, -1, 0, 1e308, -1e308, None, {}, True, False, [1], [1, 2, 3],
          ["a", "b"], {"a": 1}, 10**20, 1e-300, "\ud800", -0.0, 2**63, [[]], "high",
          [None, None], "60", "x" * 10_000, [1e308, 1e308], {"x": {"y": {"z": []}}}]  # fmt: skip


def _paths(d, prefix=()):
    if isinstance(d, dict):
        for k, v in d.items():
            yield prefix + (k,)
            yield from _paths(v, prefix + (k,))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            yield prefix + (i,)
            yield from _paths(v, prefix + (i,))


def _mutate(doc, rng):
    doc = copy.deepcopy(doc)
    for _ in range(rng.randint(1, 3)):
        p = rng.choice(list(_paths(doc)))
        parent = doc
        for k in p[:-1]:
            parent = parent[k]
        if rng.random() < 0.15:
            if isinstance(parent, dict):
                del parent[p[-1]]
            else:
                parent.pop(p[-1])
        else:
            parent[p[-1]] = copy.deepcopy(rng.choice(VALUES))
    return doc


@pytest.fixture(scope="module")
def plans(tmp_path_factory):
    d = tmp_path_factory.mktemp("fuzzplans")
    out = [usecases.from_template(k).to_dict() for k in ("ssl-div-a", "paper-f180-2006")]
    f = d / "c.json"
    code = main(["optimize", "--preset", "ssl-div-a", "--cameras", "2", "--camera",
                 "BFS-U3-51S5C-C-f5", "--truss=-6000,-3000,6000,-3000,5000",
                 "--region=-6000,-5000,6000,5000", "--forbid=-1000,-5000,1000,5000",
                 "--height-range", "3000,6000", "--min-spacing", "500", "--snap", "10",
                 "--grid-step", "200", "--restarts", "1", "--quiet", "--out", str(f),
                 "--allow-violations"], stdout=io.StringIO(), stderr=io.StringIO())  # fmt: skip
    assert code in (0, 3)  # written (3: it misses a requirement, as --allow-violations lets it)
    out.append(json.loads(f.read_text()))
    return out


@pytest.mark.slow
def test_mutated_plan_files_only_give_our_errors(tmp_path, plans):
    import tracemalloc

    rng = random.Random(1600)
    path = tmp_path / "m.json"
    outcome = {"error": 0, "read": 0}
    tracemalloc.start()
    for _ in range(300 * SCALE):
        doc = _mutate(rng.choice(plans), rng)
        path.write_text(json.dumps(doc))
        try:
            lay = Layout.load(path, uniform=True)
        except CamplanError as e:
            assert str(path) in str(e), e  # every error names the file it is about
            outcome["error"] += 1
            continue
        layout_text(lay).encode("utf-8")  # printable
        json.loads(lay.to_json())  # strict JSON back out
        outcome["read"] += 1
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert outcome["error"] > 30 and outcome["read"] > 30
    assert peak < 200 << 20  # bounded memory, whatever the file claims


def test_the_command_line_on_mutated_plans_exits_0_2_or_3_with_strict_json(tmp_path, plans):
    rng = random.Random(1601)
    path = tmp_path / "m.json"
    for k in range(40 * SCALE):
        doc = _mutate(rng.choice(plans), rng)
        path.write_text(json.dumps(doc))
        out, err = io.StringIO(), io.StringIO()
        argv = ["evaluate", str(path), "--uniform", "--json"] if k % 2 else [
            "evaluate", str(path), "--uniform"]  # fmt: skip
        code = main(argv, stdout=out, stderr=err)
        assert code in (0, 2, 3), err.getvalue()
        if code == 2:
            lines = err.getvalue().splitlines()
            assert len(lines) == 1 and lines[0].startswith("camplan: error:")
            assert out.getvalue() == ""
        elif "--json" in argv:
            json.loads(out.getvalue(), parse_constant=lambda c: pytest.fail(c))


def test_mutated_position_csvs_only_give_our_errors(tmp_path):
    from camplan.core import Scenario
    from camplan.core.errors import FileFormatError
    from camplan.core.logs.occupancy import positions_csv

    raster = Scenario.from_preset("f180-2006").raster
    good = "x_mm,y_mm,weight\n" + "".join(f"{10 * i},{-5 * i},1\n" for i in range(60))
    rng = random.Random(1602)
    junk = ["nan", "inf", "-", ",,,", "\x00", "é", "1e999", "x" * 200_000, '"', "1,2,3,4",
            "-1", "1,2,-3", "#", "\n\n", "\ufeff"]  # fmt: skip
    path = tmp_path / "p.csv"
    errors = 0
    for _ in range(200 * SCALE):
        text = list(good)
        for _ in range(rng.randint(1, 4)):
            i = rng.randrange(len(text))
            text[i:i] = list(rng.choice(junk))
        data = "".join(text).encode("utf-8")
        if rng.random() < 0.1:
            data = data[: rng.randrange(len(data))] + b"\xff\xfe"
        path.write_bytes(data)
        try:
            counts, info = positions_csv(path, raster)
        except FileFormatError as e:
            assert str(path) in str(e)
            errors += 1
            continue
        assert counts.shape == raster.shape and (counts >= 0).all()
    assert errors > 20


def test_mutated_camera_catalogues_only_give_our_errors():
    from importlib import resources

    text = (resources.files("camplan.resources") / "cameras.json").read_text(encoding="utf-8")
    base = json.loads(text)
    assert len(parse_catalogue(text)) >= 4
    rng = random.Random(1603)
    errors = 0
    for _ in range(200 * SCALE):
        doc = _mutate(base, rng)
        try:
            cat = parse_catalogue(json.dumps(doc))
        except CamplanError as e:
            assert "cameras.json" in str(e)
            errors += 1
            continue
        assert all(lens.hfov_deg > 0 and lens.vfov_deg > 0 for lens in cat.values())
    assert errors > 20
    for bad in ("", "[", "[]", '{"cameras": 5}', '{"cameras": [5]}', "[" * 10_000):
        with pytest.raises(CamplanError, match="cameras.json"):
            parse_catalogue(bad)


@pytest.mark.slow
def test_the_windows_open_shows_a_message_for_every_bad_file(qtbot, tmp_path, plans, settings):
    """File > Open of each malformed plan returns False with a message, and the plan the
    window had is untouched."""
    from camplan.gui.app import make_window
    from camplan.gui.window import ScriptedPrompts

    win = make_window(None, settings)
    win.messages.prompts = ScriptedPrompts()
    qtbot.addWidget(win)
    before = win.doc.plan
    rng = random.Random(1604)
    files = [tmp_path / "fifo.json"]
    os.mkfifo(files[0])
    for k, text in enumerate(["", "{", "[]", '{"version": NaN}', "[" * 5000]):
        f = tmp_path / f"t{k}.json"
        f.write_text(text)
        files.append(f)
    opened = refused = 0
    for k in range(40):
        f = tmp_path / f"m{k}.json"
        f.write_text(json.dumps(_mutate(rng.choice(plans), rng)))
        files.append(f)
    for f in files:
        win.messages.last_error = None
        ok = win.files.open_layout_file(str(f))
        if ok:
            opened += 1
            win.doc.reset(before)
            continue
        refused += 1
        assert win.messages.last_error and str(f) in win.messages.last_error
        assert win.doc.plan is before
    assert refused >= 6 and opened > 0


@pytest.fixture
def settings(tmp_path):
    from PySide6.QtCore import QSettings

    return QSettings(str(tmp_path / "settings.ini"), QSettings.Format.IniFormat)


def test_the_windows_load_grid_shows_a_message_for_every_bad_distribution(
    qtbot, tmp_path, settings
):
    """The window's other Open dialog (Distribution > Load grid): damaged .npz files give
    a message and leave the plan's distribution as it was, or load the same grid."""
    import numpy as np

    from camplan.core.model.distribution import Distribution
    from camplan.gui.app import make_window
    from camplan.gui.window import ScriptedPrompts

    win = make_window(None, settings)
    win.messages.prompts = ScriptedPrompts()
    qtbot.addWidget(win)
    sc = win.doc.scenario
    rng = np.random.default_rng(1605)
    good = tmp_path / "good.npz"
    Distribution(sc.raster.x, sc.raster.y, rng.random(sc.raster.shape) + 0.1).save(good)
    ref = Distribution.load(good)
    data = good.read_bytes()
    bad = tmp_path / "bad.npz"
    refused = 0
    for bit in rng.choice(len(data) * 8, size=60 * SCALE, replace=False):
        b = bytearray(data)
        b[bit // 8] ^= 1 << (bit % 8)
        bad.write_bytes(bytes(b))
        before = win.doc.scenario.distribution
        win.messages.last_error = None
        if win.files.load_distribution_file(str(bad)):
            assert np.array_equal(win.doc.scenario.distribution.p, ref.p)
            win.doc.undo_stack.undo()
        else:
            refused += 1
            assert win.messages.last_error and str(bad) in win.messages.last_error
            assert win.doc.scenario.distribution is before
    assert refused > 10
