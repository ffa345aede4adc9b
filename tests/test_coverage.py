"""Coverage is a requirement over the field (issue 25, item 1): holes are priced by the
area they leave unseen, never by the robot distribution, and the solver ends without
holes whenever it finds a layout without them."""

import numpy as np
import pytest

from camplan.core import Distribution, Scenario
from camplan.core.camera import lens_by_name
from camplan.core.solver import PoseOptions, _better, optimize
from camplan.core.views import (
    FAILURE_WEIGHT,
    HOLE_MM,
    REQUIRED_WEIGHT,
    Optic,
    ViewObjective,
    hole_weights,
    required_mask,
    view_report,
)

F6 = "BFS-U3-51S5C-C-f6"


def _one_team(grid):
    """A distribution like one team's: robots only in its own half and a strip in front
    of it (zero on most of the field)."""
    sc = Scenario.from_preset("ssl-div-a", grid_step=grid)
    x, y = sc.raster.x, sc.raster.y
    p = np.zeros((x.size, y.size))
    p[(x < 1000)[:, None] & (np.abs(y) < 3000)[None, :]] = 1.0
    return Distribution(x, y, p, source="one team")


def test_holes_cost_the_same_where_no_robot_stood():
    """The same cameras with the same holes: the price of the holes does not depend on
    P_R, and is the area share of the holes times the hole price."""
    uniform = Scenario.from_preset("ssl-div-a", grid_step=200, camera_height=6000)
    zeros = Scenario.from_preset(
        "ssl-div-a", grid_step=200, camera_height=6000, distribution=_one_team(200)
    )
    cams = np.array([[-3000.0, 0.0, 6000.0], [3000.0, 0.0, 6000.0]])
    optics = [Optic(lens_by_name(F6))] * 2
    prices = []
    for sc in (uniform, zeros):
        rep = view_report(sc, cams, optics)
        assert len(rep.holes) > 100  # two cameras do not see Division A
        prices.append(rep.objective - rep.value)
        # at least the step of every hole point, by area
        share = len(rep.holes) / sc.raster.x.size / sc.raster.y.size
        assert rep.objective - rep.value >= HOLE_MM * REQUIRED_WEIGHT * share * (1 - 1e-9)
    assert prices[0] == pytest.approx(prices[1], rel=1e-12)
    # the holes of the one-team plan lie where it has no robots: P_R there is zero
    sc = zeros
    rep = view_report(sc, cams, optics)
    ii = np.searchsorted(sc.raster.x, rep.holes[:, 0])
    jj = np.searchsorted(sc.raster.y, rep.holes[:, 1])
    assert (sc.distribution.p[ii, jj] == 0).mean() > 0.5


def test_the_price_is_linear_in_the_weight():
    sc = Scenario.from_preset("ssl-div-b", grid_step=200)
    cams = np.array([[-2000.0, 0.0, 4000.0], [2500.0, 500.0, 4000.0]])
    optics = [Optic(lens_by_name("BFS-U3-51S5C-C-f4.5"))] * 2
    obj = ViewObjective(sc, optics)
    e, j, *_ = obj(cams, want_grad=False)
    e1, j1, *_ = obj.at(FAILURE_WEIGHT)(cams, want_grad=False)
    assert e1 == e and j > j1 > e
    assert (j1 - e) * REQUIRED_WEIGHT / FAILURE_WEIGHT == pytest.approx(j - e, rel=1e-12)
    rep = view_report(sc, cams, optics)
    assert rep.objective == pytest.approx(j, rel=1e-12)
    assert rep.objective_at(FAILURE_WEIGHT) == pytest.approx(j1, rel=1e-12)
    # the weights are by area on the required area only
    req = required_mask(sc)
    w = hole_weights(req)
    assert w.sum() == pytest.approx(req.sum() / req.size) and (w[~req] == 0).all()


def test_a_layout_without_holes_beats_any_with_holes():
    assert _better(False, 50.0, (10.0, None, None, True))
    assert not _better(True, 10.0, (50.0, None, None, False))
    assert _better(True, 10.0, (50.0, None, None, True))
    assert _better(False, 1.0, None)


def test_a_distribution_with_zeros_cannot_buy_holes():
    """Before, the hole penalty was weighted by P_R: on this one-team distribution the
    solve ended with 630 of 2745 playing-area points unseen (77 % coverage) and a
    penalised objective equal to E'''."""
    sc = Scenario.from_preset(
        "ssl-div-a", grid_step=200, camera_height=6000, distribution=_one_team(200)
    )
    r = optimize(sc, 4, seed=0, restarts=6, optics=[Optic(lens_by_name(F6))] * 4)
    rep = view_report(sc, r.cameras, r.optics)
    assert len(rep.holes) == 0 and rep.share == 1.0
    assert r.objective == pytest.approx(r.value, rel=1e-12)
    assert len(r.restart_holes) == 6


def test_coverage_is_not_traded_for_risk_with_aiming():
    """Issue 25's second case on a 150 mm raster: two f6 cameras turned by the solver
    ended at 99.7 % coverage (13 points short) before; the requirement now holds."""
    sc = Scenario.from_preset("ssl-div-a", grid_step=150, camera_height=6000)
    r = optimize(sc, 2, seed=0, restarts=8, optics=[Optic(lens_by_name(F6))] * 2,
                 pose=PoseOptions())  # fmt: skip
    rep = view_report(sc, r.cameras, r.optics)
    assert len(rep.holes) == 0
    assert r.objective == pytest.approx(rep.objective, rel=1e-9)
    assert r.polish["after"] <= r.polish["before"]
