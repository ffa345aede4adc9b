import threading

import numpy as np
import pytest

from camplan.core import ParameterError, Scenario, evaluate, value_and_gradient
from camplan.core.solver import Progress, fit_exponential, optimize, solve, sweep

PAPER_TABLE_2 = [7.809, 5.558, 4.026, 2.668, 1.813, 1.263, 0.951, 0.636]


@pytest.fixture(scope="module")
def sc():
    return Scenario.from_preset("f180-2006", grid_step=100)


def test_same_seed_same_layout(sc):
    a = optimize(sc, 4, seed=3, restarts=3)
    b = optimize(sc, 4, seed=3, restarts=3)
    assert np.array_equal(a.cameras, b.cameras) and a.value == b.value
    c = optimize(sc, 4, seed=4, restarts=3)
    assert not np.array_equal(a.cameras, c.cameras)


def test_result_is_a_local_minimum_inside_the_range(sc):
    r = optimize(sc, 5, seed=0, restarts=4)
    assert r.value == pytest.approx(evaluate(sc, r.cameras), rel=1e-12)
    sr = sc.search_range
    assert np.all(r.cameras[:, 0] >= sr.xmin) and np.all(r.cameras[:, 0] <= sr.xmax)
    assert np.all(r.cameras[:, 1] >= sr.ymin) and np.all(r.cameras[:, 1] <= sr.ymax)
    _, g = value_and_gradient(sc, r.cameras)
    _, g0 = value_and_gradient(sc, np.random.default_rng(0).uniform(-1500, 1500, (5, 2)))
    assert np.abs(g[:, :2]).max() < 1e-2 * np.abs(g0[:, :2]).max()
    # Every random start ends no better than the kept best, and the history never goes up
    # within a restart.
    assert min(r.restart_values) == pytest.approx(r.value)
    for k in range(r.restarts):
        vals = [v for (rs, _, v) in r.history if rs == k]
        assert all(b <= a + 1e-12 for a, b in zip(vals, vals[1:]))


def test_more_restarts_never_worse(sc):
    a = optimize(sc, 6, seed=1, restarts=2)
    b = optimize(sc, 6, seed=1, restarts=6)
    assert b.value <= a.value
    assert b.restart_values[:2] == a.restart_values


def test_fixed_cameras_never_move(sc):
    fixed = [[0.0, 0.0, 4000.0], [1000.0, 500.0, 5000.0]]
    r = optimize(sc, 4, seed=0, restarts=2, fixed=fixed)
    assert r.cameras[:2].tolist() == fixed
    assert r.fixed.tolist() == [True, True, False, False]
    for p in solve(sc, 4, seed=0, restarts=1, fixed=fixed):
        assert p.cameras[:2].tolist() == fixed
    only = optimize(sc, 2, fixed=fixed)
    assert only.cameras.tolist() == fixed and only.value == pytest.approx(evaluate(sc, fixed))


def test_search_range_is_honoured():
    sc = Scenario.from_preset("f180-2006", grid_step=100, search_range=(0, 500, -200, 200))
    r = optimize(sc, 3, seed=0, restarts=2)
    assert np.all((r.cameras[:, 0] >= 0) & (r.cameras[:, 0] <= 500))
    assert np.all(np.abs(r.cameras[:, 1]) <= 200)
    assert np.any(r.cameras[:, 0] == 500)  # the field lies mostly outside: cameras pushed out


def test_progress_records_and_generator_return(sc):
    gen = solve(sc, 3, seed=0, restarts=2)
    seen = []
    try:
        while True:
            seen.append(next(gen))
    except StopIteration as stop:
        result = stop.value
    assert seen and all(isinstance(p, Progress) for p in seen)
    assert {p.restart for p in seen} == {0, 1}
    assert all(b.best_value <= a.best_value for a, b in zip(seen, seen[1:]))
    assert seen[-1].best_value == pytest.approx(result.value)
    # One record per iteration, and one more as each restart ends (the count of those ended).
    counts = [p.completed for p in seen]
    assert counts == sorted(counts) and counts[-1] == 2 == result.restarts
    assert sorted(p.restart for p in seen if p.ended) == [0, 1]  # in the order they end
    assert result.iterations == len([p for p in seen if not p.ended]) == len(result.history)


def test_cancel_returns_best_so_far(sc):
    cancel = threading.Event()
    gen = solve(sc, 5, seed=0, restarts=50, cancel=cancel)
    seen = []
    try:
        while True:
            p = next(gen)
            seen.append(p)
            if len(seen) == 12:
                cancel.set()
    except StopIteration as stop:
        result = stop.value
    # the restarts running beside the reader stop at their next iteration: a few more
    # records may come, never the 50 restarts
    assert result.cancelled and len(seen) >= 12 and result.restarts < 50
    assert result.value == pytest.approx(seen[-1].best_value)
    assert result.value == pytest.approx(evaluate(sc, result.cameras))


def test_bad_solver_arguments(sc):
    with pytest.raises(ParameterError, match="n_cameras"):
        solve(sc, 0)
    with pytest.raises(ParameterError, match="restarts"):
        solve(sc, 2, restarts=0)
    with pytest.raises(ParameterError, match="fixed"):
        solve(sc, 1, fixed=[[0, 0], [1, 1]])


def test_fit_reproduces_the_papers_a():
    a, b = fit_exponential(range(2, 10), PAPER_TABLE_2)
    assert a == pytest.approx(16.01, abs=0.01)  # Fig. 12: a = 16.01
    assert b == pytest.approx(0.355, abs=0.001)  # the paper prints 0.38
    a2, b2 = fit_exponential([1, 2, 3], [3 * np.exp(-0.5), 3 * np.exp(-1), 3 * np.exp(-1.5)])
    assert (a2, b2) == (pytest.approx(3), pytest.approx(0.5))


def test_sweep_falls_with_n(sc):
    t = sweep(sc, range(2, 6), seed=0, restarts=3)
    values = [r.value for r in t.rows]
    assert [r.n for r in t.rows] == [2, 3, 4, 5]
    assert all(b < a for a, b in zip(values, values[1:]))
    assert t.b > 0 and t.a > values[0]
    d = t.to_dict()
    assert d["fit"]["a"] == t.a and len(d["rows"]) == 4


def test_the_documented_python_api():
    # README and the issue: these calls keep working.
    from camplan.core import Scenario, evaluate, optimize, sweep

    sc = Scenario.from_preset("f180-2006", grid_step=100)
    cameras = np.array([[-1000.0, 0.0], [1000.0, 0.0]])
    value = evaluate(sc, cameras)
    assert value > 0 and evaluate(sc, np.column_stack([cameras, [4000, 4000]])) == value
    result = optimize(sc, n_cameras=3, seed=0)
    assert result.cameras.shape == (3, 3) and result.value < value
    assert result.history and result.elapsed_s > 0
    table = sweep(sc, range(2, 4), seed=0)
    assert [r.n for r in table.rows] == [2, 3] and table.a > 0 and table.b > 0


def _real_eight(seed=0):
    from camplan.core import usecases
    from camplan.core.cli.args import plan_from_args
    from camplan.core.cli.parser import build_parser

    argv = ["optimize", "--preset", "ssl-div-a", "--grid-step", "50", "--height", "6000",
            "--cameras", "8",
            "--fov", "70,55", "--resolution", "1920,1200", "--coverage", "2",
            "--height-range", "3500,6000", "--truss=-6000,-2500,6000,-2500,5000",
            "--truss=-6000,2500,6000,2500,5000", "--seed", str(seed)]  # fmt: skip
    args = build_parser().parse_args(argv)
    plan, new_optic = plan_from_args(args, None)
    return usecases.solve(plan, args.cameras, new_optic=new_optic)


@pytest.mark.slow
def test_the_real_eight_camera_case_reaches_the_best_known_basin():
    """The 8-camera real case (coverage 2, trusses) with the default options ends within
    0.5 % of the best known 18.76 mm (160 restarts with the polish), its two best
    restarts polished by the compass search."""
    solved = _real_eight(0)
    rep = solved.layout.report
    pol = solved.result.polish
    assert pol.candidates == 2 and pol.evaluations > 0
    assert pol.after <= pol.before
    assert pol.after == pytest.approx(rep.objective, rel=1e-9)
    assert rep.objective <= 18.76 * 1.005
    assert rep.share == 1.0
    assert solved.layout.violations == []
    cams = solved.layout.cameras
    assert np.allclose(np.abs(cams[:, 1]), 2500.0) and np.allclose(cams[:, 2], 5000.0)
    assert solved.result.solver_dict()["polish"]["candidates"] == 2


def test_compass_keeps_bounds_and_only_improves():
    from camplan.core.model.constraints import Constraints, Parametrisation
    from camplan.core.solver import compass_polish

    sc = Scenario.from_preset("f180-2006", grid_step=100)
    cams = np.array([[100.0, 50.0, 4000.0], [-900.0, 300.0, 4000.0]])
    param = Parametrisation(cams, np.ones(2, bool), Constraints(), sc.search_range, None)
    target = np.array([1234.0, -456.0, -1500.0, 700.0])

    def value(v):
        return float(np.sum((v - target) ** 2))

    v0 = param.variables(cams)
    gen = compass_polish(value, param, v0, value(v0), (400.0, 200.0, 100.0, 50.0, 25.0), 1000, None)
    seen = []
    try:
        while True:
            seen.append(next(gen)[1])
    except StopIteration as stop:
        f, v, evals = stop.value
    assert seen == sorted(seen, reverse=True) and f == seen[-1]
    # every coordinate moved in steps of 25 mm at the finest: within 12.5 mm of the target
    assert np.all(np.abs(v - target) <= 12.5 + 1e-9)
    assert np.all(v >= param.lo) and np.all(v <= param.hi)


def test_a_line_search_never_exceeds_its_budget():
    """On |x - 0.3| the strong Wolfe curvature condition never holds (the slope's size is
    the same everywhere), so the search runs to its budget and returns its best
    sufficient decrease."""
    from camplan.core.search.descent import line_search

    calls = []

    def fun(v):
        calls.append(v.copy())
        return float(np.abs(v - 0.3).sum()), np.sign(v - 0.3)

    v = np.zeros(2)
    f0, g0 = fun(v)
    for budget in (3, 8, 25):
        calls.clear()
        alpha, f, _ = line_search(fun, v, -g0, f0, g0, 1.0, 10.0, max_evals=budget)
        assert len(calls) == budget
        assert alpha > 0 and f < f0


@pytest.mark.parametrize("case", ["paper", "lens, coverage 2, truss"])
def test_the_result_does_not_depend_on_the_number_of_threads(monkeypatch, case):
    """Restarts run on threads (CAMPLAN_THREADS, default the cores); the
    layout, every restart's value, the history and the counts are the same on 1, 2 and 3
    threads (the restarts are merged in their own order, and a restart's pruning looks
    only at restarts PRUNE_LAG places before it)."""
    from camplan.core import usecases
    from camplan.core.model.camera import Lens
    from camplan.core.model.constraints import Constraints, Truss
    from camplan.core.plan import Plan, SolverOptions
    from camplan.core.vision.views import Optic

    if case == "paper":
        sc = Scenario.from_preset("f180-2006", grid_step=100)
        plan = Plan(sc, options=SolverOptions(seed=3, restarts=6))
        optic = None
    else:
        sc = Scenario.from_preset("ssl-div-b", grid_step=200, camera_height=5000)
        cons = Constraints(trusses=(Truss(-4000, -1500, 4000, -1500, 5000),
                                    Truss(-4000, 1500, 4000, 1500, 5000)))  # fmt: skip
        plan = Plan(sc, constraints=cons, coverage_k=2, options=SolverOptions(seed=3, restarts=6))
        optic = Optic(Lens(70, 55))
    got = []
    for threads in ("1", "2", "3"):
        monkeypatch.setenv("CAMPLAN_THREADS", threads)
        solved = usecases.solve(plan, 4, new_optic=optic)
        r = solved.result
        got.append((r.cameras.tolist(), r.value, r.restart_values, r.history, r.iterations,
                    r.evaluations, r.restarts, solved.layout.report.objective))  # fmt: skip
    assert got[0] == got[1] == got[2]


def test_a_solve_closed_early_leaves_no_thread_running(monkeypatch, sc):
    monkeypatch.setenv("CAMPLAN_THREADS", "2")
    gen = solve(sc, 4, seed=0, restarts=40)
    for _ in range(5):
        next(gen)
    gen.close()  # the window dropped it, a script broke off
    assert not [t for t in threading.enumerate() if t.name.startswith("camplan-restart")]


def test_a_failing_restart_fails_the_solve(monkeypatch, sc):
    """An error in a restart's thread reaches the caller as itself, and the others stop."""
    from camplan.core.kernels import restart as restart_kernels  # the lensless solve's restart

    monkeypatch.setenv("CAMPLAN_THREADS", "2")
    real = restart_kernels.fletcher_reeves_restart
    calls = []

    def failing(*a, **k):
        calls.append(1)
        if len(calls) == 3:
            raise RuntimeError("restart 3 broke")
        return real(*a, **k)

    monkeypatch.setattr(restart_kernels, "fletcher_reeves_restart", failing)
    with pytest.raises(RuntimeError, match="restart 3 broke"):
        optimize(sc, 3, seed=0, restarts=8)
    assert not [t for t in threading.enumerate() if t.name.startswith("camplan-restart")]


def test_the_one_compass_search():
    """One compass search serves the solver's polish, the replay search and the
    grid search (core/search/compass.py). On a separable bowl it walks to the minimum a step at a
    time, halving its steps; it says every move and every pass; the budget and a stop
    end it where they say."""
    from camplan.core.search.compass import Move, Pass, compass_search, halving

    def f(p):
        return float((p[0] - 3.0) ** 2 + 2.0 * (p[1] + 1.0) ** 2)

    def trial(p, q, sign, step):
        t = p.copy()
        t[q] += sign * step
        return t, f(t)

    start = np.array([0.0, 0.0])
    events = []
    search = compass_search(start, f(start), 2, trial, lambda s, c: s < c,
                            halving(2.0, 0.25), 10_000)  # fmt: skip
    while True:
        try:
            events.append(next(search))
        except StopIteration as done:
            best, point, evals = done.value
            break
    assert list(halving(2.0, 0.25)) == [2.0, 1.0, 0.5, 0.25]
    assert np.allclose(point, [3.0, -1.0]) and best == 0.0
    moves = [e for e in events if isinstance(e, Move)]
    passes = [e for e in events if isinstance(e, Pass)]
    assert len(moves) + len(passes) == len(events) and moves and passes
    assert [e.evaluations for e in moves] == sorted(e.evaluations for e in moves)
    assert all(b.score < a.score for a, b in zip(moves, moves[1:]))  # each move lowers it
    assert [p.step for p in passes][-1] == 0.25 and passes[-1].evaluations == evals
    with pytest.raises(AttributeError):  # frozen records
        moves[0].score = -1.0
    # a move that goes nowhere (None) is not counted
    evals_none = compass_search(start, 5.0, 2, lambda p, q, s, st: None, lambda s, c: s < c,
                                (1.0,), 100)  # fmt: skip
    try:
        while True:
            next(evals_none)
    except StopIteration as done:
        assert done.value[2] == 0
    # the budget: at most that many trials are scored, the last pass is said
    small = list(compass_search(start, f(start), 2, trial, lambda s, c: s < c, (2.0,), 3))
    assert isinstance(small[-1], Pass) and small[-1].evaluations == 3
    # stop: nothing after it is tried (set before the search: not even a pass)
    tried: list = []

    def counting(p, q, sign, step):
        tried.append(q)
        return trial(p, q, sign, step)

    said = list(compass_search(start, f(start), 2, counting, lambda s, c: s < c, (2.0,), 100,
                               stop=lambda: len(tried) >= 3))  # fmt: skip
    assert len(tried) == 3 and isinstance(said[-1], Pass) and said[-1].evaluations == 3


def test_every_progress_and_result_record_is_a_frozen_dataclass_of_its_own():
    """The front ends dispatch on a record's type; each is a frozen dataclass of its
    own, never a dict or a tuple whose keys are guessed."""
    import dataclasses

    from camplan.core.app.failures import ToleranceProgress
    from camplan.core.logs.options import LoadProgress
    from camplan.core.replay import stages as records
    from camplan.core.solver import Polish, Progress, Robust, Snapped, SweepProgress

    classes = [Progress, SweepProgress, LoadProgress, ToleranceProgress, Polish, Robust,
               Snapped, records.Searching, records.Ranked, records.CompassPass,
               records.GridSearched, records.DescentStage]  # fmt: skip
    assert len(set(classes)) == len(classes)
    for c in classes:
        assert dataclasses.is_dataclass(c) and c.__dataclass_params__.frozen, c
    st = records.CompassPass(step_mm=100.0, lost_share=0.1, evaluations=3, max_evaluations=9)
    with pytest.raises(dataclasses.FrozenInstanceError):
        st.lost_share = 0.0


@pytest.mark.parametrize("preset, n, fixed", [("f180-2006", 5, 0), ("f180-2006", 9, 2),
                                              ("ssl-div-a", 4, 1)])  # fmt: skip
def test_the_compiled_restart_is_the_python_descent(preset, n, fixed):
    """The lensless solve's restart compiled whole (kernels/restart.py) takes the steps of
    the Python Fletcher-Reeves (search/descent.py) on the same objective: the same values
    after every iteration, the same evaluations, the same points to rounding."""
    from camplan.core.kernels import restart as compiled
    from camplan.core.search import descent
    from camplan.core.solver.lensless import LINE_EVALS, _Objective

    sc = Scenario.from_preset(preset)
    sr = sc.search_range
    n_free = n - fixed
    lo, hi = np.tile(sr.lower, n_free), np.tile(sr.upper, n_free)
    base = np.column_stack([np.zeros((n, 2)), np.full(n, sc.model.camera_height)])
    for i in range(fixed):
        base[i, :2] = 500.0 * (i + 1), -300.0 * i
    free = np.arange(n) >= fixed
    move = 0.1 * min(sr.xmax - sr.xmin, sr.ymax - sr.ymin)
    for r in range(4):
        v0 = np.random.default_rng([7, r]).uniform(lo, hi)
        if r == 3:
            v0[:2] = lo[:2]  # a camera on the search range's corner: its bounds active
        fun = _Objective(sc, base, free)
        steps, gen = [], descent.fletcher_reeves(fun, v0, lo, hi, 1e-6, 200, move, project=None,
                                                 line_evals=LINE_EVALS)  # fmt: skip
        try:
            while True:
                steps.append(next(gen))
        except StopIteration as stop:
            f_py, v_py, it_py = stop.value
        f, v, it, evaluations, fs, vs = compiled.fletcher_reeves_restart(
            fun.problem(), v0, lo, hi, 1e-6, 200, move, LINE_EVALS
        )
        assert it == it_py == len(steps) == fs.size and it > 3
        assert evaluations == fun.evaluations
        assert f == pytest.approx(f_py, rel=1e-12)
        np.testing.assert_allclose(fs, [s.value for s in steps], rtol=1e-12)
        np.testing.assert_allclose(vs, [s.point for s in steps], rtol=0, atol=1e-6)
        np.testing.assert_allclose(v, v_py, rtol=0, atol=1e-6)
        assert np.all((lo <= v) & (v <= hi))


def test_a_large_raster_solves_with_the_python_descent_and_the_same_steps(monkeypatch):
    """Above COMPILED_PAIRS a restart is the Python descent (a cancel is seen every
    iteration): the same result as the compiled restart."""
    from camplan.core.solver import lensless

    sc = Scenario.from_preset("f180-2006")
    compiled = optimize(sc, 4, seed=2, restarts=3)
    monkeypatch.setattr(lensless, "COMPILED_PAIRS", 0)
    stepped = optimize(sc, 4, seed=2, restarts=3)
    assert stepped.value == pytest.approx(compiled.value, rel=1e-12)
    assert stepped.evaluations == compiled.evaluations
    assert [h[:2] for h in stepped.history] == [h[:2] for h in compiled.history]
    np.testing.assert_allclose(stepped.cameras, compiled.cameras, atol=1e-6)
