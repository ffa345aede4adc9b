"""Hostile inputs, round 4: links planted where the writers write, closed and full
standard streams, the environment, absurd values, position CSVs, a solver record that is
not one; each case as the campaign found it, with what camplan must do instead."""

import io
import json
import os
import signal
import subprocess
import sys
import tempfile

import pytest

from camplan.core import usecases
from camplan.core.cli import main

PAPER = ["--preset", "f180-2006"]


def run(*argv, env=None):
    out, err = io.StringIO(), io.StringIO()
    if env:
        old = {k: os.environ.get(k) for k in env}
        os.environ.update(env)
    try:
        code = main(list(map(str, argv)), stdout=out, stderr=err)
    finally:
        if env:
            for k, v in old.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
    return code, out.getvalue(), err.getvalue()


def cli(argv, close=(), env=None, timeout=300, **kw):
    """camplan as a process, with the standard streams in ``close`` (1, 2) closed."""

    def closing():
        for fd in close:
            os.close(fd)

    return subprocess.run([sys.executable, "-m", "camplan.gui.launch", *map(str, argv)],
                          preexec_fn=closing if close else None, capture_output=not close,
                          text=True, env={**os.environ, **(env or {})}, timeout=timeout,
                          **kw)  # fmt: skip


# -- 1. every writer: no planted link is followed ---------------------------------------------
@pytest.fixture
def planted(tmp_path, monkeypatch):
    """The names the writers' temporary files would take, each already a link to a file
    of the user's: (the names to plant in a folder, the victim file)."""
    victim = tmp_path / "victim.txt"
    victim.write_text("what the user had")
    names = [f"planted{k}" for k in range(5)]

    def candidates():
        yield from names  # taken first: every one is a link when tried
        yield from tempfile._RandomNameSequence()

    monkeypatch.setattr(tempfile, "_get_candidate_names", candidates)

    def plant(folder, prefix, suffix=".tmp"):
        folder.mkdir(parents=True, exist_ok=True)
        for n in names:
            os.symlink(victim, folder / f"{prefix}{n}{suffix}")

    return plant, victim


def test_sample_cache_entries_and_memos_never_follow_a_planted_link(tmp_path, planted):
    import numpy as np

    from camplan.core.logs.samplecache import SampleCache
    from tests.simgame import SimGame

    plant, victim = planted
    log = SimGame(duration_s=5.0).write(tmp_path / "g.log")
    cache = SampleCache(tmp_path / "samples")
    from camplan.core.logs.options import OccupancyOptions
    from camplan.core.logs.sampling import read_log_steps
    from camplan.core.model.scenario import Scenario
    from camplan.core.solver import run as drain

    raster = Scenario.from_preset("f180-2006").raster
    entry_name = None
    for sha in ("x",):
        entry_name = cache.entry(sha, {}).name
    plant(cache.root, ".")  # whatever the entry's name, a link at each candidate
    for name in [entry_name]:
        plant(cache.root, f".{name}.")
    occ = drain(read_log_steps(log, raster, OccupancyOptions(), 0, 1, cache=cache))
    assert occ.counts.sum() > 0 and victim.read_text() == "what the user had"
    assert list(cache.root.glob("*.samples")) and np.isfinite(occ.counts).all()


def test_outputs_never_follow_a_planted_temporary_link(tmp_path, planted):
    from camplan.core.system import atomic_write_files

    plant, victim = planted
    target = tmp_path / "out" / "plan.json"
    plant(target.parent, f".{target.name}.")
    atomic_write_files([(target, b"{}")])
    assert target.read_bytes() == b"{}" and victim.read_text() == "what the user had"


# -- 3. a solver record that is not one ------------------------------------------------------
def test_a_robust_mode_that_is_a_list_is_refused_by_name(tmp_path):
    lay = usecases.score(usecases.venue_plan("ssl-div-a"))
    doc = json.loads(lay.to_json())
    doc["solver"] = {"name": "fletcher-reeves", "robust": {"mode": [None], "value": 1.0}}
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    for argv in (["evaluate", bad], ["evaluate", bad, "--json"]):
        code, out, err = run(*argv)
        assert code == 2 and out == "" and "Traceback" not in err
        assert err == (f"camplan: error: {bad}: key 'solver.robust.mode': must be one of "
                       "n-1, worst, got [None]\n")  # fmt: skip


@pytest.mark.slow
def test_the_sheet_and_the_windows_screenshot_refuse_it_too(tmp_path):
    lay = usecases.score(usecases.venue_plan("ssl-div-a"))
    doc = json.loads(lay.to_json())
    doc["solver"] = {"name": "fletcher-reeves", "robust": {"mode": [None]}}
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    r = cli(["sheet", bad, "--out", tmp_path / "s.pdf"], env={"QT_QPA_PLATFORM": "offscreen"})
    assert r.returncode == 2 and "solver.robust.mode" in r.stderr and "Traceback" not in r.stderr
    r = cli(["gui", "--layout", bad, "--screenshot", tmp_path / "w.png"],
            env={"QT_QPA_PLATFORM": "offscreen"})  # fmt: skip
    assert r.returncode == 2 and "solver.robust.mode" in r.stderr and "Traceback" not in r.stderr


# -- 4. the window's headless solve keeps the command line's promises -------------------------
def test_one_restart_cap_for_the_window_and_the_command_line(qtbot):
    from camplan.core.plan import SolverOptions
    from camplan.core.validate import MAX_RESTARTS
    from camplan.gui.panels.optimize import OptimizePanel
    from camplan.gui.panels.sweep import SweepPanel

    code, _, err = run("optimize", *PAPER, "--cameras", 2, "--restarts", MAX_RESTARTS + 1)
    assert code == 2 and "restarts" in err
    with pytest.raises(Exception, match="restarts"):  # a plan file's, as the flag
        SolverOptions(restarts=MAX_RESTARTS + 1)
    panels = [OptimizePanel(), SweepPanel()]
    for p in panels:
        qtbot.addWidget(p)
    # (before: the sweep's box and the headless run stopped at 10 000, the CLI at 100 000)
    assert [p.restarts.maximum() for p in panels] == [MAX_RESTARTS, MAX_RESTARTS]


SIGNALS = [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated (SIGTERM)")]


@pytest.mark.slow
@pytest.mark.parametrize("sig, status, words", SIGNALS)
def test_a_signal_ends_the_windows_headless_solve_with_its_best_saved(tmp_path, sig, status, words):
    plan = tmp_path / "many.json"
    doc = json.loads(usecases.score(usecases.venue_plan("f180-2006")).to_json())
    doc["options"]["restarts"] = 50_000  # within the one cap: taken, and long
    plan.write_text(json.dumps(doc))
    out = tmp_path / "out.json"
    p = subprocess.Popen([sys.executable, "-m", "camplan.gui.launch", "gui", "--layout",
                          str(plan), "--optimize", "9", "--save", str(out)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         env={**os.environ, "QT_QPA_PLATFORM": "offscreen"})  # fmt: skip
    import time

    t0 = time.monotonic()
    while time.monotonic() - t0 < 120:  # the window is up and solving: a moment
        time.sleep(1.0)
        if time.monotonic() - t0 > 8:
            break
    p.send_signal(sig)
    _, err = p.communicate(timeout=120)
    assert p.returncode == status, err
    assert err.strip().splitlines()[-1] == (f"camplan: {words}: the best layout so far, "
                                            f"written to {out}")  # fmt: skip
    assert "Traceback" not in err and "KeyboardInterrupt" not in err
    saved = json.loads(out.read_text())
    assert saved["solver"]["cancelled"] is True and len(saved["cameras"]) == 9


# -- 5, 6, 9. closed and full standard streams -------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("command", ["optimize", "sweep", "distribution"])
def test_a_closed_stderr_loses_nothing(tmp_path, command):
    from tests.simgame import SimGame

    out = tmp_path / ("o.npz" if command == "distribution" else "o.json")
    argv = {"optimize": ["optimize", *PAPER, "--cameras", 2, "--restarts", 1, "--out", out],
            "sweep": ["sweep", *PAPER, "--cameras", "2-3", "--restarts", 1, "--out", out],
            "distribution": ["distribution", SimGame(duration_s=5.0).write(tmp_path / "g.log"),
                             *PAPER, "--out", out]}[command]  # fmt: skip
    r = cli(argv, close=(2,), stdout=subprocess.DEVNULL)
    assert r.returncode == 0 and out.stat().st_size > 0


@pytest.mark.slow
def test_a_closed_stdout_writes_the_files_and_says_141(tmp_path):
    from tests.simgame import SimGame

    out = tmp_path / "o.json"
    r = cli(["optimize", *PAPER, "--cameras", 2, "--restarts", 1, "--out", out], close=(1,),
            stderr=subprocess.PIPE)  # fmt: skip
    assert r.returncode == 141 and "Traceback" not in r.stderr
    assert json.loads(out.read_text())["cameras"]
    log = SimGame(duration_s=5.0).write(tmp_path / "g.log")
    for argv in (["distribution", log, *PAPER, "--out", tmp_path / "d.npz"],
                 ["logs", "info", log]):  # fmt: skip
        r = cli(argv, close=(1,), stderr=subprocess.PIPE)
        assert r.returncode == 141 and "Traceback" not in r.stderr, r.stderr
    assert (tmp_path / "d.npz").stat().st_size > 0


@pytest.mark.slow
def test_a_full_standard_output_is_named(tmp_path):
    out = tmp_path / "o.json"
    with open("/dev/full", "w") as full:
        r = subprocess.run([sys.executable, "-m", "camplan.core.cli", "optimize", *PAPER,
                            "--cameras", "2", "--restarts", "1", "--out", str(out)],
                           stdout=full, stderr=subprocess.PIPE, text=True)  # fmt: skip
    assert r.returncode == 2
    assert r.stderr.strip().splitlines()[-1] == (
        "camplan: error: standard output: No space left on device"
    )
    assert json.loads(out.read_text())["cameras"]  # written before the report


def test_streams_the_process_was_started_without_are_stood_in_for():
    from camplan.core.system import ClosedStream, NamedStream, OutputError

    s = ClosedStream("standard output")
    assert s.write("x") == 1 and s.lost and not s.isatty()

    class Full(io.StringIO):
        def write(self, text):
            raise OSError(28, "No space left on device")

    with pytest.raises(OutputError, match="^standard output: No space left on device$"):
        NamedStream(Full(), "standard output").write("x")
    quiet = NamedStream(Full(), "standard error", quiet=True)
    assert quiet.write("x") == 0 and quiet.failed is not None


# -- 7. the environment ------------------------------------------------------------------------
@pytest.mark.parametrize("value", ["abc", "nan", "-1", "1.5", "0", "65", "1e3"])
def test_camplan_threads_is_checked_like_a_flag(value):
    code, out, err = run("cover", "--cameras", 2, "--height", 4000,
                         env={"CAMPLAN_THREADS": value})  # fmt: skip
    assert code == 2 and out == ""
    assert err == ("camplan: error: CAMPLAN_THREADS: must be a whole number of threads from 1 "
                   f"to 64 (1: one at a time), got {value!r}\n")  # fmt: skip


def test_camplan_threads_that_is_whole_is_used():
    from camplan.core import pool

    for value, want in (("1", 1), ("2", 2), (" 3 ", 3)):
        os.environ["CAMPLAN_THREADS"] = value
        try:
            assert pool.threads() == want and pool.threads(units=1) == 1
        finally:
            del os.environ["CAMPLAN_THREADS"]


@pytest.mark.parametrize("value", ["1e308", "inf", "abc", "2e9"])
def test_the_cache_bound_is_checked_like_a_flag(value):
    code, _, err = run("cover", "--cameras", 2, "--height", 4000,
                       env={"CAMPLAN_CACHE_MAX_MB": value})  # fmt: skip
    assert code == 2 and err.startswith("camplan: error: CAMPLAN_CACHE_MAX_MB: must be a number")
    assert "Traceback" not in err and "OverflowError" not in err


def test_a_relative_xdg_cache_home_is_ignored(tmp_path, monkeypatch):
    from pathlib import Path

    from camplan.core.logs.cachehome import cache_folder

    monkeypatch.setenv("XDG_CACHE_HOME", "relative/cache")
    assert cache_folder("samples") == Path.home() / ".cache" / "camplan" / "samples"
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert cache_folder("samples") == tmp_path / "camplan" / "samples"


# -- 8. absurd values --------------------------------------------------------------------------
def test_absurd_values_are_refused_with_the_range_that_makes_sense(tmp_path):
    from tests.simgame import SimGame

    log = SimGame(duration_s=5.0).write(tmp_path / "g.log")
    plan = tmp_path / "p.json"
    usecases.score(usecases.venue_plan("f180-2006")).save(plan)
    for argv, words in (
        (["distribution", log, *PAPER, "--sigma", "1e-320", "--out", tmp_path / "x.npz"],
         "sigma: must be 0 (no smoothing) or a number of mm from 1 to 10000"),
        (["replay", plan, "--log", log, "--front-mm", "1e308"],
         "front-mm: must be a distance from the robot's centre in mm, above 0 and at most 500"),
        (["sweep", *PAPER, "--cameras", "2,2,2"], "each count once (given more than once: 2)"),
        (["cover", "--cameras", 2, "--height", "1e308"], "a camera at most 50000 mm up"),
    ):  # fmt: skip
        code, out, err = run(*argv)
        assert code == 2 and words in err and err.count("\n") == 1, (argv, err)
        assert "internal numerical" not in err and "Warning" not in err
    assert not (tmp_path / "x.npz").exists()


# -- 10. position CSVs say why nothing counted -------------------------------------------------
@pytest.mark.parametrize("text, words", [
    ("x_mm,y_mm,weight\n0,0,1e308\n10,10,1e308\n",
     "the weights of the positions in the raster cell at x 0, y 0 mm add up to more than a "
     "number holds: scale them down"),
    ("x_mm,y_mm,weight\n0,0,0\n10,10,0\n", "every one of its 2 positions has weight 0"),
    ("", "holds no positions (an empty file, or a header alone)"),
    ("x_mm,y_mm\n", "holds no positions (an empty file, or a header alone)"),
])  # fmt: skip
def test_a_position_csv_that_counts_nothing_says_why(tmp_path, text, words):
    csv = tmp_path / "p.csv"
    csv.write_text(text)
    code, _, err = run("distribution", csv, *PAPER, "--out", tmp_path / "x.npz")
    assert code == 2 and err == f"camplan: error: {csv}: {words}" + err.split(words, 1)[1]
    assert "non-finite value at index" not in err and "no robot positions were counted" not in err
