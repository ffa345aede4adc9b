"""Coarse work on threads (core/pool.py): whole units side by side, results in the units'
order, so that every figure is the same on one thread and on several (issue 27)."""

import os
import threading
import time

import numpy as np
import pytest

from camplan.core import Scenario, pool, usecases
from camplan.core.replay import rank_and_polish, replay_steps
from camplan.core.solver import optimize, run
from tests.simgame import SimGame


def _no_workers_left() -> bool:
    return not [t for t in threading.enumerate() if t.name.startswith("camplan-work")]


def test_ordered_keeps_the_items_order_whatever_ends_first():
    # the later items end first: each sleeps less than the one before
    got = list(pool.ordered(lambda i: (time.sleep(0.02 * (5 - i)), i)[1], range(6), 3))
    assert got == [0, 1, 2, 3, 4, 5]
    assert _no_workers_left()


def test_ordered_on_one_thread_runs_on_the_callers_thread():
    me = threading.get_ident()
    assert list(pool.ordered(lambda i: threading.get_ident() == me, range(4), 1)) == [True] * 4


def test_ordered_stop_starts_no_further_item_and_finishes_those_started():
    started: list = []
    halt = threading.Event()

    def fn(i):
        started.append(i)
        if i == 1:
            halt.set()
        return i

    got = list(pool.ordered(fn, range(100), 2, stop=halt.is_set))
    # the window holds at most 2 * threads items: those started are all yielded, in order
    assert got == list(range(len(got))) and 2 <= len(got) <= 5
    assert sorted(started) == got
    assert _no_workers_left()


def test_ordered_raises_at_the_failing_items_place():
    def fn(i):
        if i == 3:
            raise ValueError("item 3")
        return i

    seen = []
    with pytest.raises(ValueError, match="item 3"):
        for x in pool.ordered(fn, range(8), 2):
            seen.append(x)
    assert seen == [0, 1, 2]
    assert _no_workers_left()


def test_ordered_closed_early_waits_for_its_workers():
    gen = pool.ordered(lambda i: (time.sleep(0.01), i)[1], range(50), 2)
    assert next(gen) == 0
    gen.close()
    assert _no_workers_left()


@pytest.mark.parametrize("raw, want", [("1", 1), ("3", 3), ("", None), ("x", "refused"),
                                       ("0", "refused"), ("65", "refused")])  # fmt: skip
def test_threads_follow_camplan_threads(monkeypatch, raw, want):
    import os

    monkeypatch.setenv("CAMPLAN_THREADS", raw)
    if want == "refused":  # named as a flag is (issue 42), never silently the cores
        with pytest.raises(ValueError, match="CAMPLAN_THREADS: must be a whole number"):
            pool.threads()
        return
    cores = len(os.sched_getaffinity(0))
    assert pool.threads() == (want if want is not None else cores)
    assert pool.threads(1) == 1  # never more than the units


def test_tolerance_study_is_the_same_on_one_thread_and_on_two(monkeypatch):
    plan = usecases.from_template("ssl-div-a").plan
    got = {}
    for n in ("1", "2"):
        monkeypatch.setenv("CAMPLAN_THREADS", n)
        got[n] = usecases.tolerance(plan, 80.0, 1.0, draws=10, seed=5).to_dict()
    assert got["1"] == got["2"]
    assert len(got["1"]["cameras"]) == plan.n_cameras


def test_tolerance_cancelled_stops_and_leaves_no_worker(monkeypatch):
    monkeypatch.setenv("CAMPLAN_THREADS", "2")
    plan = usecases.from_template("ssl-div-a").plan
    cancel = threading.Event()
    gen = usecases.tolerance_steps(plan, 80.0, 1.0, draws=200, seed=5, cancel=cancel)
    seen = []
    try:
        while True:
            seen.append(next(gen))
            if len(seen) == 3:
                cancel.set()
    except StopIteration as stop:
        assert stop.value is None
    assert len(seen) == 3 and _no_workers_left()


def test_replay_ranking_is_the_same_on_one_thread_and_on_two(monkeypatch, tmp_path):
    log = SimGame().write(tmp_path / "sim.log")
    sc = Scenario.from_preset("f180-2006", grid_step=100)
    data = run(replay_steps([log]))
    res = optimize(sc, 2, restarts=5, seed=1)
    got = {}
    for n in ("1", "2"):
        monkeypatch.setenv("CAMPLAN_THREADS", n)
        choice = rank_and_polish(sc, res, data, max_evals=30)
        got[n] = (
            [(c["restart"], c["lost_share"], c["value"]) for c in choice.ranked],
            choice.lost_share,
            np.asarray(choice.cameras).tolist(),
        )
    assert got["1"] == got["2"]
    assert len(got["1"][0]) >= 5


def test_a_failing_progress_callback_closes_the_solve(monkeypatch):
    """solver.run closes the solve when its progress callback raises (a closed pipe, a
    Ctrl-C): the restarts' threads stop, none is left waiting to hand on an event."""
    monkeypatch.setenv("CAMPLAN_THREADS", "2")
    from camplan.core.solver import solve

    sc = Scenario.from_preset("f180-2006", grid_step=100)
    seen = []

    def fail(p):
        seen.append(p)
        raise BrokenPipeError(32, "Broken pipe")

    with pytest.raises(BrokenPipeError):
        run(solve(sc, 3, seed=0, restarts=12), fail)
    assert len(seen) == 1
    assert not [t for t in threading.enumerate() if t.name.startswith("camplan-restart")]


def test_a_program_that_drops_a_running_solve_still_ends(tmp_path):
    """A script that takes one progress record of a two-thread solve and ends without
    closing it: the restarts see that the main thread has finished and stop, so the
    interpreter's wait for them at exit ends (before, it waited forever)."""
    import subprocess
    import sys

    script = tmp_path / "drop.py"
    script.write_text(
        "from camplan.core import Scenario\n"
        "from camplan.core.solver import solve\n"
        "sc = Scenario.from_preset('f180-2006', grid_step=100)\n"
        "gen = solve(sc, 4, seed=0, restarts=40)\n"
        "print(next(gen).restart, flush=True)\n"
        "keep = [gen]\n"
        "keep.append(keep)  # a cycle: only the garbage collector would close it\n"
    )
    env = {**os.environ, "CAMPLAN_THREADS": "2"}
    p = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                       env=env, timeout=300)  # fmt: skip
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() in {"0", "1"}


# --version prints the program's name; parsing imports no numpy, so a command on a log
# that is not there follows (its modules, numpy among them, are loaded before it runs).
_ENTRIES = {
    "camplan": (
        "from camplan.gui.launch import main\nmain(['--version'])\n"
        "main(['logs', 'info', '/no/such/camplan.log'])"
    ),
    "python -m camplan.core.cli": (
        "import runpy\nsys.argv = ['camplan', '--version']\n"
        "try:\n    runpy.run_module('camplan.core.cli', run_name='__main__')\n"
        "except SystemExit:\n    pass\n"
        "sys.argv = ['camplan', 'logs', 'info', '/no/such/camplan.log']\n"
        "runpy.run_module('camplan.core.cli', run_name='__main__')"
    ),
}


@pytest.mark.parametrize("entry", sorted(_ENTRIES))
@pytest.mark.parametrize("user", [None, "2"])
def test_the_commands_run_numpy_on_one_blas_thread_unless_told(entry, user):
    """OpenBLAS's threads would start at numpy's import, in every process of a command,
    and compete with the work on a busy machine; a number the user set stands."""
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    if user:
        env["OPENBLAS_NUM_THREADS"] = user
    code = (
        "import os, sys\ntry:\n"
        + "".join("    " + line + "\n" for line in _ENTRIES[entry].splitlines())
        + "except SystemExit:\n    pass\n"
        "assert 'numpy' in sys.modules  # the command loaded it\n"
        "print(os.environ.get('OPENBLAS_NUM_THREADS'), len(os.listdir('/proc/self/task')))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True, timeout=120).stdout.split()  # fmt: skip
    assert out[0] == "camplan"  # the command ran
    assert out[-2] == (user or "1")
    if not user:
        assert out[-1] == "1"  # the main thread alone: no BLAS thread started
