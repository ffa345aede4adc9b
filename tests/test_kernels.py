"""The numba kernels against the NumPy reference written from the equations."""

import re

import numpy as np
import pytest

from camplan.core import Distribution, Scenario, evaluate, risk_map, value_and_gradient
from camplan.core.model.parameters import Raster
from tests.reference import E_reference, gradient_fd, risk_map_reference


def _random_case(rng, same_height):
    step = rng.choice([40.0, 50.0, 75.0])
    raster = Raster(
        -rng.uniform(1000, 3000),
        rng.uniform(1000, 3000),
        -rng.uniform(800, 2000),
        rng.uniform(800, 2000),
        step,
    )
    p = rng.random(raster.shape) ** 3
    p[rng.random(raster.shape) < 0.2] = 0.0
    dist = Distribution(raster.x, raster.y, p, source="random")
    model = {"r_R": rng.uniform(60, 110), "z_R": rng.uniform(100, 200), "r_B": rng.uniform(15, 30)}
    sc = Scenario.from_preset(
        "f180-2006", distribution=dist, camera_height=rng.uniform(2500, 7000), **model
    )
    n = int(rng.integers(1, 12))
    xy = rng.uniform([raster.xmin, raster.ymin], [raster.xmax, raster.ymax], (n, 2))
    z = (
        np.full(n, sc.model.camera_height)
        if same_height
        else rng.uniform(model["z_R"] + 500, 8000, n)
    )
    return sc, np.column_stack([xy, z]), model


@pytest.mark.parametrize("same_height", [True, False])
def test_value_and_map_match_reference(same_height):
    rng = np.random.default_rng(1 if same_height else 2)
    for _ in range(15):
        sc, cams, model = _random_case(rng, same_height)
        x, y, P = sc.raster.x, sc.raster.y, sc.distribution.p
        ref = E_reference(x, y, P, cams, **model)
        assert evaluate(sc, cams) == pytest.approx(ref, rel=1e-6, abs=1e-6)
        v, _ = value_and_gradient(sc, cams)
        assert v == pytest.approx(ref, rel=1e-6, abs=1e-6)
        dmap, best = risk_map(sc, cams)
        ref_map = risk_map_reference(x, y, cams, **model)
        assert dmap.shape == ref_map.shape == sc.raster.shape
        np.testing.assert_allclose(dmap, ref_map, rtol=1e-6, atol=1e-5)
        # The best camera really attains the minimum wherever d > 0.
        from tests.reference import d_reference

        d_all = d_reference(x, y, cams, **model)
        chosen = np.take_along_axis(d_all, best[None], axis=0)[0]
        np.testing.assert_allclose(chosen, ref_map, rtol=1e-6, atol=1e-5)


@pytest.mark.parametrize("same_height", [True, False])
def test_gradient_matches_finite_differences(same_height):
    rng = np.random.default_rng(10 if same_height else 11)
    for _ in range(6):
        sc, cams, model = _random_case(rng, same_height)
        _, g = value_and_gradient(sc, cams)
        fd = gradient_fd(sc.raster.x, sc.raster.y, sc.distribution.p, cams, **model)
        scale = np.abs(fd).max()
        np.testing.assert_allclose(g, fd, rtol=1e-3, atol=1e-4 * scale)


def test_paper_case_uniform_value():
    sc = Scenario.from_preset("f180-2006")
    cams = [
        [-1877, 27],
        [2044, 15],
        [-1784, 1258],
        [1496, -1216],
        [707, -32],
        [1393, 1215],
        [-421, -833],
        [-1734, -1196],
        [-471, 782],
    ]  # Table 1, optimised C
    ref = E_reference(sc.raster.x, sc.raster.y, sc.distribution.p, sc.cameras_array(cams))
    assert evaluate(sc, cams) == pytest.approx(ref, rel=1e-7)
    assert 1.5 < ref < 3.0  # uniform P: larger than the paper's 0.636 (its robots were not)


def test_one_camera_in_the_centre_by_hand():
    # A single camera above a single robot cell 2000 mm away: d = A (u + r_R) - r_B.
    r = Raster(-2000, 2000, -100, 100, 100)
    p = np.zeros(r.shape)
    p[0, 1] = 1.0  # x = -2000, y = 0
    sc = Scenario.from_preset("f180-2006", distribution=Distribution(r.x, r.y, p, source="t"))
    A = (150 - 43) / (4000 - 150)
    assert evaluate(sc, [[0, 0]]) == pytest.approx(A * (2000 + 90) - 21.5, rel=1e-9)
    assert evaluate(sc, [[-2000, 0]]) == 0.0


@pytest.mark.parametrize("same_height", [True, False])
def test_evaluate_of_an_array_is_the_value_of_the_same_cameras_as_a_list(same_height):
    """An (N, 2) or (N, 3) float array is checked and priced in the kernel's own call; the
    value is the one of the same cameras given any other way, to the last bit."""
    rng = np.random.default_rng(21 if same_height else 22)
    for _ in range(20):
        sc, cams, model = _random_case(rng, same_height)
        arrays = [cams, np.asfortranarray(cams)]
        if same_height:
            arrays.append(np.ascontiguousarray(cams[:, :2]))
        for a in arrays:
            assert evaluate(sc, a) == evaluate(sc, a.tolist())
            assert type(evaluate(sc, a)) is float
        ref = E_reference(sc.raster.x, sc.raster.y, sc.distribution.p, cams, **model)
        assert evaluate(sc, cams) == pytest.approx(ref, rel=1e-6, abs=1e-6)


@pytest.mark.parametrize(
    "cams, said",
    [
        ([[0.0, 0.0, 100.0]], "cameras[1].z: 100 mm is not above the robot height"),
        ([[0.0, 0.0, 4000.0], [0.0, 0.0, 60_000.0]], "cameras[2].z: 60000 mm: a camera at most"),
        ([[np.nan, 0.0]], "camera 1 has a non-finite coordinate"),
        ([[0.0, np.inf, 4000.0]], "camera 1 has a non-finite coordinate"),
        ([[3e5, 0.0]], "a coordinate is absurdly far from the field"),
    ],
)
def test_evaluate_of_an_array_says_what_is_wrong_with_a_camera(cams, said):
    from camplan.core.errors import ParameterError

    sc = Scenario.from_preset("f180-2006")
    for given in (np.array(cams), cams):
        with pytest.raises(ParameterError, match=re.escape(said)):
            evaluate(sc, given)


def test_the_kernels_checks_and_prices_are_the_models():
    """risk_value_of: NaN for a camera that fails a check, else risk_value with the
    shadow coefficients Model.coefficients makes, bit for bit."""
    from camplan.core.kernels import risk as risk_kernels

    sc = Scenario.from_preset("ssl-div-a")
    k, m = sc.kernel, sc.kernel_model
    rng = np.random.default_rng(5)
    for n in (1, 2, 3, 8, 9, 17):
        c = np.column_stack([rng.uniform(-6000, 6000, (n, 2)), rng.uniform(2000, 9000, n)])
        A, B, _ = sc.model.coefficients(c[:, 2])
        want = risk_kernels.risk_value(k.xr, k.yr, k.PT, c[:, 0].copy(), c[:, 1].copy(), A, B)
        assert risk_kernels.risk_value_of(k.xr, k.yr, k.PT, c, m) == want
        for bad in ([0, 2, 150.0], [0, 2, 50_001.0], [0, 0, np.nan], [0, 1, -2e5 - 1]):
            b = c.copy()
            b[bad[0], int(bad[1])] = bad[2]
            assert np.isnan(risk_kernels.risk_value_of(k.xr, k.yr, k.PT, b, m))
