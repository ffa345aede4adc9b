import json
import math

import numpy as np
import pytest

from camplan.core import Distribution, ParameterError, Scenario
from camplan.core.model.field import PRESETS, preset
from camplan.core.model.parameters import Model, Raster


def test_presets_carry_the_rule_numbers():
    f = PRESETS["f180-2006"]
    assert (f.length, f.width, f.margin_touch, f.margin_goal) == (4900, 3400, 300, 300)
    assert f.area == (-2750, 2750, -2000, 2000)
    b = PRESETS["ssl-div-b"]
    assert b.area == (-4800, 4800, -3300, 3300)
    assert (b.goal_width, b.defense_depth, b.defense_width) == (1000, 1000, 2000)
    a = PRESETS["ssl-div-a"]
    assert a.area == (-6600, 6600, -4800, 4800)  # 600 behind goal lines, 300 along touch lines
    assert (a.goal_width, a.defense_depth, a.defense_width, a.robots_per_team) == (
        1800,
        1800,
        3600,
        11,
    )


def test_every_field_number_can_be_overridden():
    f = preset("ssl-div-b", length=9900, goal_width=1100)
    assert f.length == 9900 and f.goal_width == 1100 and f.width == 6000
    with pytest.raises(ParameterError, match="length"):
        preset("ssl-div-b", length=-1)
    with pytest.raises(ParameterError, match="preset"):
        preset("nope")


def test_paper_raster_is_111_by_81():
    sc = Scenario.from_preset("f180-2006")
    assert sc.raster.shape == (111, 81)
    assert sc.raster.x[0] == -2750 and sc.raster.x[-1] == 2750
    assert sc.raster.y[0] == -2000 and sc.raster.y[-1] == 2000
    assert np.allclose(np.diff(sc.raster.x), 50)


def test_occlusion_length_matches_the_paper_linearisation():
    # "d = 0.027792 u_R - 19.0 mm" with the paper's numbers.
    A, B, _ = Model().coefficients(np.array([4000.0]))
    assert A[0] == pytest.approx(0.027792, abs=5e-7)
    assert B[0] == pytest.approx(-19.0, abs=0.01)
    assert -B[0] / A[0] == pytest.approx(684, abs=1)  # d > 0 beyond about 684 mm


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"r_R": 0}, "r_R"),
        ({"r_B": -1}, "r_B"),
        ({"z_R": math.nan}, "z_R"),
        ({"camera_height": 150}, "camera_height"),  # not above the robot
        ({"camera_height": math.inf}, "camera_height"),
        ({"grid_step": 0}, "grid_step"),
        ({"grid_step": 1}, "grid_step"),  # too many raster points
        ({"length": 0}, "length"),
        ({"bogus": 1}, "bogus"),
    ],
)
def test_invalid_parameters_name_themselves(kwargs, name):
    with pytest.raises(ParameterError) as e:
        Scenario.from_preset("f180-2006", **kwargs)
    assert e.value.name == name


def test_camera_counts_and_values_are_checked():
    sc = Scenario.from_preset("f180-2006")
    with pytest.raises(ParameterError, match="between 1 and"):
        sc.cameras_array(np.zeros((0, 2)))
    with pytest.raises(ParameterError, match="between 1 and"):
        sc.cameras_array(np.zeros((65, 2)))
    with pytest.raises(ParameterError, match="non-finite"):
        sc.cameras_array([[0, np.nan]])
    with pytest.raises(ParameterError, match="not above the robot"):
        sc.cameras_array([[0, 0, 100]])
    c = sc.cameras_array([[1, 2], [3, 4, 5000]])
    assert c.tolist() == [[1, 2, 4000], [3, 4, 5000]]


def test_distribution_is_checked_and_normalised(tmp_path):
    r = Raster(-100, 100, -50, 50, 50)
    with pytest.raises(ParameterError, match="negative"):
        Distribution(r.x, r.y, -np.ones(r.shape))
    with pytest.raises(ParameterError, match="non-finite"):
        p = np.ones(r.shape)
        p[1, 1] = np.inf
        Distribution(r.x, r.y, p)
    with pytest.raises(ParameterError, match="sums to zero"):
        Distribution(r.x, r.y, np.zeros(r.shape))
    with pytest.raises(ParameterError, match="shape"):
        Distribution(r.x, r.y, np.ones((2, 2)))
    p = np.arange(r.nx * r.ny, dtype=float).reshape(r.shape)
    d = Distribution(r.x, r.y, p, source="test")
    assert d.p.sum() == pytest.approx(1.0)
    assert d.p[2, 1] == pytest.approx(p[2, 1] / p.sum())
    path = tmp_path / "d.npz"
    d.save(path)
    back = Distribution.load(path)
    assert np.array_equal(back.p, d.p) and back.sha256 == d.sha256
    assert back.raster == r


def test_distribution_defines_the_scenario_raster():
    r = Raster(-1000, 1000, -500, 500, 100)
    d = Distribution(r.x, r.y, np.ones(r.shape), source="t")
    sc = Scenario.from_preset("f180-2006", distribution=d)
    assert sc.raster.shape == (21, 11) and sc.raster.step == 100
    with pytest.raises(ParameterError, match="raster"):
        Scenario(sc.field, sc.model, Raster(-1000, 1000, -500, 500, 50), d)


def test_a_distribution_with_the_notes_of_thousands_of_logs_is_read_back(tmp_path):
    """A distribution with the notes of thousands of logs is read back: what `distribution`
    writes, camplan reads."""
    import warnings

    from camplan.core.errors import CamplanWarning
    from camplan.core.model.distribution import MAX_META_BYTES

    r = Raster(-1000, 1000, -500, 500, 100)
    summary = {"path": "x" * 40, "messages": {"by_type": {str(k): k for k in range(40)}},
               "warnings": ["a damaged packet at byte offset 123456789"] * 20}  # fmt: skip
    small = {"sources": [{"path": f"g{k}.log", "sha256": "ab" * 32} for k in range(3)],
             "summary": [summary] * 3, "warnings": []}  # fmt: skip
    d = Distribution(r.x, r.y, np.ones(r.shape), source="t", meta=small)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # small notes: kept whole, without a word
        d.save(tmp_path / "small.npz")
    assert Distribution.load(tmp_path / "small.npz").meta == {**small, "source": "t"}
    n = 4000  # logs: about 7 MB of summaries, 4 bytes a character
    big = {"sources": [{"path": f"g{k}.log", "sha256": f"{k:064x}"} for k in range(n)],
           "summary": [summary] * n, "warnings": ["w"] * 10}  # fmt: skip
    assert 4 * len(json.dumps(big)) > MAX_META_BYTES
    d = Distribution(r.x, r.y, np.ones(r.shape), source="t", meta=big)
    with pytest.warns(CamplanWarning, match="of the 4000 entries of 'summary'"):
        d.save(tmp_path / "big.npz")
    back = Distribution.load(tmp_path / "big.npz").meta
    assert back["sources"] == big["sources"] and back["warnings"] == big["warnings"]
    assert 0 < len(back["summary"]) < n and back["summary"][0] == summary
    assert back["left_out"].startswith(f"{n - len(back['summary'])} of the 4000 entries")
