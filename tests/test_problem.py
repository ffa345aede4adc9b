"""The Problem value: a plan's solve, sweep and search on the replay are asked through one
value built once from the plan, and give what the solver, the sweep and the search give
when every part of it is spelled out."""

import numpy as np
import pytest

from camplan.core import usecases
from camplan.core.errors import ParameterError
from camplan.core.model.camera import lens_by_name
from camplan.core.model.constraints import Constraints, Truss, Zone
from camplan.core.replay import rank_and_polish, replay_steps
from camplan.core.solver import Problem, run, solve, sweep_steps
from camplan.core.vision.views import Optic
from tests.simgame import SimGame

F4 = "1/1.8in-1280x1024-f4"


@pytest.fixture(scope="module")
def plan():
    base = usecases.from_template("ssl-div-b").plan
    cons = Constraints(trusses=[Truss(-4500, -2000, 4500, -2000), Truss(-4500, 2000, 4500, 2000)],
                       forbidden=[Zone.rect(-1000, -3500, 1000, -2500)])  # fmt: skip
    plan = usecases.revise(base, grid_step=250.0)
    return plan.replace(constraints=cons,
                        cameras=np.array([[0.0, -2000.0, 6000.0], [0.0, 2000.0, 6000.0]]),
                        fixed=np.array([True, False]), ids=[0, 1],
                        optics=(Optic(lens_by_name(F4)),) * 2)  # fmt: skip


def test_a_plans_problem_holds_what_its_solve_is_asked(plan):
    p = plan.problem(3)
    assert isinstance(p, Problem) and p.scenario is plan.scenario
    np.testing.assert_array_equal(p.fixed, plan.cameras[plan.fixed])
    assert p.fixed_ids == (0,) and len(p.optics) == 3
    assert p.optics[2] == plan.shared_optic() and p.constraints is plan.constraints
    assert (p.coverage, p.coverage_area, p.coverage_margin) == (
        plan.coverage_k, plan.coverage_area, plan.coverage_margin)  # fmt: skip
    assert p.turns == (not plan.options.keep_orientation)
    with pytest.raises(ParameterError, match="n_cameras: must be a whole number from 1"):
        plan.problem(0)
    both = plan.replace(fixed=np.array([True, True]))
    with pytest.raises(ParameterError, match="2 cameras are fixed, more than the 1 asked"):
        both.problem(1)


def test_the_problems_solve_and_sweep_are_the_solvers_spelled_out(plan):
    p = plan.problem(3)
    got = run(p.solve_steps(3, seed=1, restarts=2))
    want = run(solve(plan.scenario, 3, seed=1, restarts=2, fixed=p.fixed, optics=list(p.optics),
                     coverage=p.coverage, coverage_area=p.coverage_area,
                     coverage_margin=p.coverage_margin, constraints=p.constraints,
                     pose=p.pose, robust=p.robust, turns=p.turns))  # fmt: skip
    np.testing.assert_array_equal(got.cameras, want.cameras)
    assert got.value == want.value and got.evaluations == want.evaluations
    table = run(p.sweep_steps([2, 3], seed=1, restarts=2))
    spelled = run(sweep_steps(plan.scenario, [2, 3], seed=1, restarts=2, fixed=p.fixed,
                              optics_for=lambda n: list(p.optics[:n]), coverage=p.coverage,
                              coverage_area=p.coverage_area, constraints=p.constraints,
                              coverage_margin=p.coverage_margin, pose=p.pose,
                              turns=p.turns))  # fmt: skip
    assert [r.value for r in table.rows] == [r.value for r in spelled.rows]
    assert table.rows[1].value == got.value  # the sweep's 3 cameras: the same solve


def test_the_search_on_the_replay_takes_the_problem(plan, tmp_path):
    log = SimGame().write(tmp_path / "g.log")
    data = run(replay_steps([str(log)]))
    solved = usecases.solve(plan, 2, seed=0, restarts=2)
    p = plan.problem(2).with_optics(solved.layout.optics)
    got = rank_and_polish(p, solved.result, data, max_evals=20)
    want = rank_and_polish(plan.scenario, solved.result, data, list(solved.layout.optics),
                           plan.constraints, max_evals=20, coverage_k=plan.coverage_k,
                           coverage_area=plan.coverage_area,
                           coverage_margin=plan.coverage_margin)  # fmt: skip
    np.testing.assert_array_equal(got.cameras, want.cameras)
    assert got.lost_share == want.lost_share and got.ranked == want.ranked
