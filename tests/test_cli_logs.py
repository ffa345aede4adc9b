import json

import numpy as np
import pytest

from camplan.core import Distribution, Scenario, evaluate
from tests.simgame import SimGame
from tests.test_cli import run


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    d = tmp_path_factory.mktemp("cli_logs")
    return SimGame().write(d / "sim.log"), d


def test_logs_info_json(sim):
    log, _ = sim
    code, out, err = run("logs", "info", str(log), "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert doc["messages"] == {"total": 886, "by_type": {"3": 55, "4": 556, "5": 275}}
    assert doc["warnings"] == []
    assert {t["name"] for t in doc["teams"]} == {"Alpha", "Beta"}
    assert doc["duration_s"] == pytest.approx(5.484, abs=0.01)
    assert [c["id"] for c in doc["cameras"]] == [0, 1]


def test_logs_info_damaged_and_not_a_log(sim):
    log, d = sim
    data = log.read_bytes()
    cut = d / "cut.log"
    cut.write_bytes(data[: len(data) // 2])
    code, out, err = run("logs", "info", str(cut), "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert 0 < doc["messages"]["total"] < 886
    assert len(doc["warnings"]) == 1 and "byte offset" in doc["warnings"][0]
    junk = d / "junk.log"
    junk.write_bytes(b"this is not a log at all")
    code, out, err = run("logs", "info", str(junk))
    assert code == 2 and "not an SSL log" in err and "Traceback" not in err
    empty = d / "empty.log"
    empty.write_bytes(b"")
    assert run("logs", "info", str(empty))[0] == 2


def test_distribution_command(sim):
    log, d = sim
    out_npz, png, csv = d / "dist.npz", d / "dist.png", d / "grid.csv"
    code, out, err = run(
        "distribution",
        str(log),
        "--preset",
        "f180-2006",
        "--team",
        "Beta",
        "--mirror",
        "--source",
        "vision",
        "--out",
        str(out_npz),
        "--png",
        str(png),
        "--csv",
        str(csv),
        "--json",
        "--quiet",
    )
    assert code == 0, err
    doc = json.loads(out)
    truth = SimGame().expected_counts(
        Scenario.from_preset("f180-2006").raster, source="vision", team="Beta", mirror=True
    )
    assert doc["samples"] == truth.sum()
    dist = Distribution.load(out_npz)
    np.testing.assert_array_equal(dist.counts, truth)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert csv.read_text().splitlines()[0] == "x_mm,y_mm,p,count"
    code, out, err = run(
        "optimize",
        "--preset",
        "f180-2006",
        "--cameras",
        "2",
        "--restarts",
        "2",
        "--distribution",
        str(out_npz),
        "--json",
        "--quiet",
    )
    assert code == 0, err
    assert json.loads(out)["distribution"]["sha256"] == dist.sha256


def test_distribution_options(sim):
    log, d = sim
    code, out, err = run(
        "distribution",
        str(log),
        "--preset",
        "f180-2006",
        "--all-time",
        "--rate",
        "20",
        "--grid-step",
        "100",
        "--sigma",
        "50",
        "--out",
        str(d / "d2.npz"),
        "--quiet",
    )
    assert code == 0, err
    dist = Distribution.load(d / "d2.npz")
    assert dist.p.shape == (56, 41)
    assert dist.meta["options"]["rate_hz"] == 20 and not dist.meta["options"]["running_only"]
    code, out, err = run(
        "distribution", str(log), "--preset", "ssl-div-b", "--out", str(d / "d3.npz"), "--quiet"
    )
    assert code == 0 and "differs from preset ssl-div-b" in err
    code, out, err = run(
        "distribution", str(log), "--preset", "from-log", "--out", str(d / "d4.npz"), "--quiet"
    )
    assert code == 0 and Distribution.load(d / "d4.npz").p.shape == (111, 81)
    code, out, err = run("distribution", str(log), "--rate", "-1", "--out", str(d / "x.npz"))
    assert code == 2 and "rate_hz" in err


def test_evaluate_cameras_from_log(sim):
    log, d = sim
    code, out, err = run("evaluate", "--cameras-from-log", str(log), "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert [(c["id"], c["x"], c["y"], c["z"]) for c in doc["cameras"]] == [
        (0, -1225.0, 0.0, 4000.0),
        (1, 1225.0, 0.0, 4000.0),
    ]
    sc = Scenario.from_preset("f180-2006")
    assert doc["objective"]["value"] == pytest.approx(
        evaluate(sc, [[-1225, 0, 4000], [1225, 0, 4000]]), rel=1e-9
    )
    code, out, err = run("evaluate")
    assert code == 2 and "LAYOUT.json or --cameras-from-log" in err


def test_several_logs_in_forked_workers_give_the_same_distribution(tmp_path, start_method):
    from camplan.core.logs.occupancy import distribution_steps
    from camplan.core.logs.options import OccupancyOptions
    from camplan.core.solver import run as drive

    logs = [SimGame(duration_s=3.0, seed=k).write(tmp_path / f"{k}.log") for k in range(3)]
    raster = Scenario.from_preset("f180-2006").raster
    one = drive(distribution_steps(logs, raster, OccupancyOptions()))
    two = drive(distribution_steps(logs, raster, OccupancyOptions(), jobs=3))
    assert np.array_equal(one.distribution.counts, two.distribution.counts)
    assert one.distribution.meta == two.distribution.meta


@pytest.mark.slow
def test_several_logs_in_parallel_give_the_same_distribution(tmp_path):
    """--jobs N reads the logs in N processes; the distribution is the same
    cell by cell (and its record of the sources), progress comes from every file."""
    import threading

    import numpy as np

    from camplan.core import Scenario
    from camplan.core.logs.occupancy import distribution_steps
    from camplan.core.logs.options import OccupancyOptions
    from camplan.core.solver import run as drive

    a = SimGame(duration_s=4.0).write(tmp_path / "a.log")
    b = SimGame(duration_s=5.0, seed=1, colour_swap=True).write(tmp_path / "b.log")
    raster = Scenario.from_preset("f180-2006").raster
    one = drive(distribution_steps([a, b], raster, OccupancyOptions()))
    seen = []
    gen = distribution_steps([a, b], raster, OccupancyOptions(), jobs=2)
    try:
        while True:
            seen.append(next(gen).path)
    except StopIteration as stop:
        two = stop.value
    assert np.array_equal(one.distribution.counts, two.distribution.counts)
    assert np.array_equal(one.distribution.p, two.distribution.p)
    assert one.distribution.meta == two.distribution.meta
    assert set(seen) == {str(a), str(b)}
    # the command line: the same file either way
    for j in ("1", "2"):
        code, _, err = run("distribution", str(a), str(b), "--out", str(tmp_path / f"d{j}.npz"),
                           "--jobs", j, "--quiet")  # fmt: skip
        assert code == 0, err
    z1, z2 = np.load(tmp_path / "d1.npz"), np.load(tmp_path / "d2.npz")
    assert np.array_equal(z1["counts"], z2["counts"]) and np.array_equal(z1["p"], z2["p"])
    code, _, err = run("distribution", str(a), "--out", str(tmp_path / "x.npz"), "--jobs", "0")
    assert code == 2 and "jobs" in err
    # cancelled: every worker stops and no log is read (each is left out, None), and no
    # worker process is left behind
    import multiprocessing

    from camplan.core.errors import CamplanError
    from camplan.core.logs.occupancy import read_logs_parallel

    cancel = threading.Event()
    cancel.set()
    got = drive(read_logs_parallel([a, b], raster, OccupancyOptions(), 2, cancel, [0, 1], 2))
    assert got == {0: None, 1: None}
    assert multiprocessing.active_children() == []
    gen = distribution_steps([a, b], raster, OccupancyOptions(), jobs=2, cancel=cancel)
    with pytest.raises(CamplanError, match="no robot positions"):
        drive(gen)


def _die(task):
    """A worker that is killed (as by the kernel when out of memory)."""
    import os
    import signal

    os.kill(os.getpid(), signal.SIGKILL)


def _fail(task):
    raise ValueError(f"bad task {task[0]}")


def _square(task):
    return task[1] ** 2


def _not_a_log(task):
    from camplan.core.logs.reader import LogError

    raise LogError(task[0], "not an SSL log: starts with b''")


def _square_here(task):
    yield task
    return task[1] ** 2


def _start_method(task):
    """What a worker knows of its parent: a value set there at run time (forked) or not."""
    from camplan.core.logs import workers

    return workers._START.get("probe")


@pytest.fixture(params=["spawn", "fork"])
def start_method(request):
    from camplan.core.logs import workers

    saved = dict(workers._START)
    workers.set_worker_start(request.param)
    workers._START["probe"] = request.param
    yield request.param
    workers._START.clear()
    workers._START.update(saved)


@pytest.mark.slow
def test_the_runner_balances_tasks_and_names_a_worker_that_dies(monkeypatch, start_method):
    """More tasks than processes, this process reading beside the workers: every result
    in order. A killed worker, or a worker's error, ends the run with an error. Workers
    spawned fresh, or forked from this process (as the command line does)."""
    from pathlib import Path

    from camplan.core.logs.workers import run_parallel
    from camplan.core.solver import run as drive

    # the workers (fresh processes, given this sys.path) import this module's functions
    monkeypatch.syspath_prepend(str(Path(__file__).resolve().parent.parent))
    forked = drive(run_parallel(_start_method, [("a", 0), ("b", 1)], 2))
    assert forked == [start_method if start_method == "fork" else None] * 2

    tasks = [(f"t{k}", k) for k in range(7)]
    for inline in (None, _square_here):
        got = drive(run_parallel(_square, tasks, 2, inline=inline))
        assert got == [k * k for k in range(7)]
    with pytest.raises(RuntimeError, match="exit code -9 while reading t0"):
        drive(run_parallel(_die, tasks[:2], 2))
    with pytest.raises(ValueError, match="bad task t"):
        drive(run_parallel(_fail, tasks[:3], 2))
    # an input error reaches this process whole (before: its unpickling failed here)
    from camplan.core.logs.reader import LogError

    with pytest.raises(LogError, match=r"^t\d: not an SSL log") as err:
        drive(run_parallel(_not_a_log, tasks[:3], 2))
    assert err.value.path in ("t0", "t1", "t2")


@pytest.mark.slow
def test_ctrl_c_while_workers_start_or_read_stops_cleanly(tmp_path):
    """Ctrl-C while the --jobs workers start or read: exit 130 with one line, no output
    written, no worker left and no worker's 'Fatal Python error' (or, if it came too
    late, a finished run)."""
    import os
    import signal
    import subprocess
    import sys
    import time

    logs = [SimGame(duration_s=6.0, seed=k).write(tmp_path / f"g{k}.log") for k in range(6)]
    prog = "import sys; from camplan.gui.launch import main; sys.exit(main())"
    for k, delay in enumerate((0.15, 0.3, 0.5, 0.8, 1.2)):
        out = tmp_path / f"d{k}.npz"
        p = subprocess.Popen(
            [sys.executable, "-c", prog, "distribution", *map(str, logs), "--jobs", "8",
             "--no-cache", "--quiet", "--out", str(out)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
        )  # fmt: skip
        time.sleep(delay)
        os.killpg(p.pid, signal.SIGINT)  # as a terminal does: the whole group
        _, err = p.communicate(timeout=60)
        assert "Traceback" not in err and "Fatal Python error" not in err, err
        if p.returncode == 130:
            assert "interrupted" in err and not out.exists()
        else:
            assert p.returncode == 0 and out.exists(), err
        for _ in range(50):  # a worker (or multiprocessing's helper) may take a moment
            left = subprocess.run(["pgrep", "-a", "-g", str(p.pid)], capture_output=True, text=True)
            if not left.stdout.strip():
                break
            time.sleep(0.1)
        assert left.stdout.strip() == "", left.stdout


def test_every_input_error_pickles_whole():
    """Every input error raised in a --jobs worker reaches the parent whole (it pickles
    and unpickles with its message), so the command says it in one line."""
    import pickle

    from camplan.core.errors import CamplanError, FileFormatError, ParameterError, UsageError
    from camplan.core.logs.reader import LogError
    from camplan.core.plan import DistributionMissing

    made = [
        CamplanError("what"),
        UsageError("--seed: needs --optimize"),
        ParameterError("grid_step", "must be positive"),
        FileFormatError("a/b.npz", "member 'p': not a number"),
        LogError("x.log", "not an SSL log: starts with b'abc'"),
        DistributionMissing("p.json", "/d/dist.npz", "no such file", "ab" * 32),
        DistributionMissing("p.json", None, "it was never saved"),
    ]
    seen = set()
    for e in made:
        seen.add(type(e))
        back = pickle.loads(pickle.dumps(e))
        assert type(back) is type(e) and str(back) == str(e) and back.args == e.args
        assert vars(back) == vars(e)

    # every kind camplan raises is among them
    def kinds(cls):
        return {cls}.union(*(kinds(c) for c in cls.__subclasses__()))

    assert {k for k in kinds(CamplanError) if k.__module__.startswith("camplan.")} <= seen


@pytest.mark.slow
@pytest.mark.parametrize("bad_first", [False, True])
def test_a_file_that_is_no_log_among_several_read_in_workers_is_one_line(tmp_path, bad_first):
    """With the default --jobs (2 on two cores), a file that is not a log among several
    gives one line and exit 2, first in line or not: the worker's error reaches the
    parent whole, and no worker prints a traceback."""
    import subprocess
    import sys

    good = [SimGame(duration_s=3.0, seed=k).write(tmp_path / f"g{k}.log") for k in range(2)]
    empty = tmp_path / "empty.log"
    empty.write_bytes(b"")
    text = tmp_path / "notes.log"
    text.write_text("not a log\n")
    prog = "import sys; from camplan.gui.launch import main; sys.exit(main())"
    for bad in (empty, text):
        logs = [bad, *good] if bad_first else [*good, bad]
        out = tmp_path / "d.npz"
        p = subprocess.run(
            [sys.executable, "-c", prog, "distribution", *map(str, logs), "--jobs", "2",
             "--no-cache", "--quiet", "--out", str(out)],
            capture_output=True, text=True, timeout=120,
        )  # fmt: skip
        assert p.returncode == 2, p.stderr
        lines = p.stderr.strip().splitlines()
        assert len(lines) == 1 and str(bad) in lines[0] and "not an SSL log" in lines[0], p.stderr
        assert not out.exists()


def test_a_saved_grid_or_positions_file_given_twice_counts_once(sim, tmp_path):
    """The same grid twice, or a grid and the log it was built from, counts once, and it
    is said (as a log given twice is)."""
    log, _ = sim
    grid = tmp_path / "g.npz"
    code, out, err = run("distribution", str(log), "--preset", "f180-2006", "--out", str(grid),
                         "--json", "--quiet")  # fmt: skip
    assert code == 0, err
    once = json.loads(out)
    n = once["samples"]
    counts = Distribution.load(grid).counts
    copy = tmp_path / "copy.npz"
    copy.write_bytes(grid.read_bytes())

    def build(*inputs, team="all"):
        code, out, err = run("distribution", *map(str, inputs), "--team", team, "--preset",
                             "f180-2006", "--out", str(tmp_path / "y.npz"), "--json",
                             "--quiet")  # fmt: skip
        assert code == 0, err
        return json.loads(out), Distribution.load(tmp_path / "y.npz")

    doc, d = build(grid, copy)
    assert doc["samples"] == n and np.array_equal(d.counts, counts)
    assert f"{copy}: the same grid as {grid} (sha256 " in doc["warnings"][0]
    assert doc["warnings"][0].endswith("counted once")
    # a grid and the log it was built from: both counted, and said (either order)
    doc, d = build(log, grid)
    assert doc["samples"] == 2 * n and np.array_equal(d.counts, 2 * counts)
    assert doc["warnings"] == [
        f"{grid} was built from {log}, which is given too: its robots are counted twice"
    ]
    doc, _ = build(grid, log, team="yellow")
    assert f"{grid}: built with other options: team 'all' (here 'yellow')" in doc["warnings"][0]
    assert doc["warnings"][1] == (f"{log}: {grid} was built from this log, which is given "
                                  "too: its robots are counted twice")  # fmt: skip
    # positions: the same file twice counts once too
    pos = tmp_path / "p.csv"
    pos.write_text("x_mm,y_mm\n0,0\n100,200\n")
    other = tmp_path / "q.csv"
    other.write_text("x_mm,y_mm\n0,0\n")
    doc, d = build(pos, other, pos)
    assert d.counts.sum() == 3
    import hashlib

    sha = hashlib.sha256(pos.read_bytes()).hexdigest()
    assert doc["warnings"] == [
        f"{pos}: the same positions file as {pos} (sha256 {sha[:12]}...): counted once"
    ]


def test_from_log_needs_a_log_first(sim, tmp_path):
    """A CSV of positions is read as the input it is, never refused as "not an SSL log"."""
    log, _ = sim
    pos = tmp_path / "pos.csv"
    pos.write_text("x_mm,y_mm\n0,0\n")
    code, _, err = run("distribution", str(pos), str(log), "--preset", "from-log",
                       "--out", str(tmp_path / "d.npz"))  # fmt: skip
    assert code == 2 and err.count("\n") == 1
    assert (f"{pos}: --preset from-log takes the field from the first input, which must be a "
            "log; this is a CSV of positions") in err  # fmt: skip
    code, _, err = run("distribution", str(log), str(pos), "--preset", "from-log",
                       "--out", str(tmp_path / "d.npz"), "--quiet")  # fmt: skip
    assert code == 0, err
