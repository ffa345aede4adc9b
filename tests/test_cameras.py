"""Real cameras: footprints, coverage, pixels, limited-view risk, constraints."""

import json
import math

import numpy as np
import pytest

from camplan.core import Distribution, ParameterError, Scenario
from camplan.core.io.layout import Layout
from camplan.core.model.camera import Lens, Orientation, catalogue, footprint, lens_by_name
from camplan.core.model.constraints import Constraints, Truss, Zone
from camplan.core.model.parameters import Raster
from camplan.core.solver import optimize
from camplan.core.vision.views import (
    HOLE_MM,
    REQUIRED_WEIGHT,
    Optic,
    ViewObjective,
    kernel_arrays,
    min_fov_tiling,
    required_mask,
    risk_map_views,
    view_report,
)
from tests.reference import E_views_reference, axes_reference, central_differences, seen_reference
from tests.test_cli import run


def test_downward_footprint_by_hand():
    lens = Lens(90.0, 60.0)
    fp = footprint([100.0, -50.0, 4000.0], lens, height=0.0)
    hx, hy = 4000 * math.tan(math.radians(45)), 4000 * math.tan(math.radians(30))
    np.testing.assert_allclose(
        fp,
        [[100 - hx, -50 - hy], [100 + hx, -50 - hy], [100 + hx, -50 + hy], [100 - hx, -50 + hy]],
        atol=1e-9,
    )
    # at robot-top height the footprint is smaller by (z - z_R) / z
    fp2 = footprint([0, 0, 4000.0], lens, height=150.0)
    assert fp2[1, 0] == pytest.approx(3850 * math.tan(math.radians(45)))
    # yaw 90: the width of the image runs along y
    fp3 = footprint([0, 0, 4000.0], lens, Orientation(yaw=90), height=0.0)
    assert np.ptp(fp3[:, 1]) == pytest.approx(2 * hx) and np.ptp(fp3[:, 0]) == pytest.approx(2 * hy)


def test_focal_length_and_catalogue():
    lens = Lens.from_focal(4.0, 7.18, 5.32, (1280, 1024))
    assert lens.hfov_deg == pytest.approx(2 * math.degrees(math.atan(7.18 / 8)))
    cat = catalogue()
    assert "1/1.8in-1280x1024-f4" in cat
    assert cat["1/1.8in-1280x1024-f4"].hfov_deg == pytest.approx(lens.hfov_deg)
    with pytest.raises(ParameterError, match="catalogue"):
        lens_by_name("no such camera")
    with pytest.raises(ParameterError, match="hfov_deg"):
        Lens(0, 50)


@pytest.mark.parametrize("pitch, yaw, roll", [(20, 0, 0), (0, 0, -15), (25, 30, 10), (-10, 135, 5)])
def test_tilted_footprint_matches_a_direct_projection(pitch, yaw, roll):
    lens = Lens(70.0, 50.0)
    ori = Orientation(pitch, yaw, roll)
    for got, want in zip(ori.axes(), axes_reference(pitch, yaw, roll)):
        np.testing.assert_allclose(got, want, atol=1e-12)
    cam = np.array([300.0, -200.0, 4000.0])
    fp = footprint(cam, lens, ori, height=21.5)
    # Each corner is the intersection of an image-corner ray with the plane.
    u, v, a = axes_reference(pitch, yaw, roll)
    tu, tv = lens.tan_half
    corners = []
    for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
        d = a + su * tu * u + sv * tv * v
        corners.append((cam + (21.5 - cam[2]) / d[2] * d)[:2])
    got = {tuple(np.round(p, 6)) for p in fp}
    assert got == {tuple(np.round(p, 6)) for p in corners}
    # The polygon and the kernels' one view test agree on points around it.
    from camplan.core.kernels import views as view_kernels
    from camplan.core.kernels.convention import columns, optics_arrays
    from camplan.core.vision.views import Optic

    rng = np.random.default_rng(1)
    pts = rng.uniform(fp.min(0) - 500, fp.max(0) + 500, (2000, 2))
    inside = np.array([_in_convex(fp, p) for p in pts])
    cx, cy, cz = columns(cam[None, :])
    v = optics_arrays([Optic(lens, ori)])
    seen = [view_kernels._sees(x, y, 21.5, 0, cx, cy, cz, v.U, v.V, v.AX, v.TU, v.TV, v.LIM)
            for x, y in pts]  # fmt: skip
    assert inside.any() and not inside.all()
    np.testing.assert_array_equal(seen, inside)
    if pitch and not roll and not yaw:
        # along the tilt the near and far edges are at (z - h) tan(pitch -+ hfov / 2)
        assert fp[:, 0].min() == pytest.approx(
            cam[0] + (cam[2] - 21.5) * math.tan(math.radians(pitch - 35))
        )
        assert fp[:, 0].max() == pytest.approx(
            cam[0] + (cam[2] - 21.5) * math.tan(math.radians(pitch + 35))
        )


def _in_convex(poly, p):
    e = np.roll(poly, -1, axis=0) - poly
    r = p - poly
    return bool(np.all(e[:, 0] * r[:, 1] - e[:, 1] * r[:, 0] >= 0))


def test_coverage_of_a_tiling():
    sc = Scenario.from_preset("f180-2006", grid_step=50, camera_height=4000)
    r = sc.raster
    t = min_fov_tiling(r.xmax - r.xmin, r.ymax - r.ymin, 4, 4000.0, sc.model.r_B)
    best = next(x for x in t if (x["cols"], x["rows"]) == (2, 2))
    cams = [[x, y, 4000.0] for x, y in best["cameras"]]
    just = Lens(best["hfov_deg"] + 0.01, best["vfov_deg"] + 0.01, (1280, 1024))
    rep = view_report(sc, cams, just)
    assert rep.share == 1.0 and len(rep.holes) == 0
    assert np.all(rep.counts[required_mask(sc)] >= 1)
    # seams are seen twice only where footprints overlap: with the exact fov, nowhere much
    rep2 = view_report(sc, cams, just, k=2)
    assert rep2.share < 0.1
    narrow = Lens(best["hfov_deg"] - 2, best["vfov_deg"] - 2, (1280, 1024))
    rep3 = view_report(sc, cams, narrow)
    assert rep3.share < 1.0 and len(rep3.holes) > 0
    # the holes lie along the seams x = 0 and y = 0 (and the outer edges)
    hx, hy = rep3.holes[:, 0], rep3.holes[:, 1]
    assert np.all(
        (np.abs(hx) < 200) | (np.abs(hy) < 200) | (np.abs(hx) > 2300) | (np.abs(hy) > 1500)
    )


def _case(rng, k: float = 0.0):
    """Three random cameras with lenses (tilted, turned, uneven heights) over a random
    distribution; ``k`` the lenses' distortion (ssl-vision's)."""
    raster = Raster(-1500, 1500, -1000, 1000, 100)
    p = rng.random(raster.shape)
    sc = Scenario.from_preset(
        "f180-2006", distribution=Distribution(raster.x, raster.y, p, source="r")
    )
    n = 3
    cams = np.column_stack(
        [rng.uniform(-1500, 1500, n), rng.uniform(-1000, 1000, n), rng.uniform(2500, 4500, n)]
    )
    optics = [
        Optic(
            Lens(rng.uniform(30, 70), rng.uniform(25, 60), (800, 600), distortion=k),
            Orientation(rng.uniform(-15, 15), rng.uniform(0, 360), rng.uniform(-15, 15)),
        )
        for _ in range(n)
    ]
    return sc, cams, optics


def test_limited_view_kernel_against_reference():
    rng = np.random.default_rng(5)
    for _ in range(8):
        sc, cams, optics = _case(rng)
        x, y = sc.raster.x, sc.raster.y
        seen = np.array(
            [
                seen_reference(
                    x,
                    y,
                    c,
                    o.lens.tan_half,
                    axes_reference(o.orientation.pitch, o.orientation.yaw, o.orientation.roll),
                    sc.model.r_B,
                )
                for c, o in zip(cams, optics)
            ]
        )
        req = required_mask(sc, (-1000, 1000, -600, 600))
        ref, short = E_views_reference(x, y, sc.distribution.p, cams, seen, req)
        obj = ViewObjective(sc, optics, 1, (-1000, 1000, -600, 600))
        risk, total, *_, mass = obj(cams, want_grad=False)
        assert risk == pytest.approx(ref, rel=1e-9, abs=1e-12)
        assert mass == pytest.approx(short, abs=1e-12)
        assert total >= risk + HOLE_MM * REQUIRED_WEIGHT * short - 1e-9
        rep = view_report(sc, cams, optics, area=(-1000, 1000, -600, 600))
        np.testing.assert_array_equal(rep.counts, seen.sum(axis=0))


@pytest.mark.parametrize("dist", [0.0, 0.3, -0.08])
def test_limited_view_gradient_against_finite_differences(dist):
    """The objective's gradient by x, y and z against central differences, for lenses
    with and without distortion (ssl-vision's k)."""
    rng = np.random.default_rng(8)
    checked = 0
    for _ in range(10):
        sc, cams, optics = _case(rng, dist)
        obj = ViewObjective(sc, optics, 1, None)
        _, f, gx, gy, gz, _ = obj(cams)
        g = np.column_stack([gx, gy, gz])
        fd = central_differences(lambda c, obj=obj: obj(c, False)[1], cams)
        # A point that crosses a view's edge within h makes the objective jump: skip
        # those rare cases, compare the rest.
        if np.all(np.abs(fd) < 1e3):
            np.testing.assert_allclose(g, fd, rtol=2e-3, atol=1e-6 * max(1, np.abs(fd).max()))
            checked += 1
    assert checked >= 5


@pytest.mark.parametrize("dist", [0.0, 0.3, -0.08])
def test_orientation_gradient_against_finite_differences(dist):
    """The objective's gradient by pitch, yaw and roll, through the projection
    (the kernel's gradient by the axes u, v, a times the axes' Jacobian), against
    central differences of the objective in the angles; with distortion too."""
    from camplan.core.vision.views import kernel_arrays

    rng = np.random.default_rng(14)
    checked = 0
    for _ in range(12):
        sc, cams, optics = _case(rng, dist)
        for k in (1, 2):
            obj = ViewObjective(sc, optics, k, None)
            U, V, AX = obj.arrays[:3]
            *_, ga = obj.with_axes(cams, U, V, AX)
            grad = np.zeros((len(cams), 3))
            for i, o in enumerate(optics):
                J = o.orientation.axes_jacobian()  # [angle, axis, component]
                grad[i] = np.einsum("kac,ac->k", J, ga[i].reshape(3, 3))
            fd = np.zeros_like(grad)
            h = 1e-4  # degrees
            for i, o in enumerate(optics):
                for q, name in enumerate(("pitch", "yaw", "roll")):
                    vals = []
                    for sgn in (1, -1):
                        d = o.orientation.to_dict()
                        d[name] += sgn * h
                        turned = list(optics)
                        turned[i] = Optic(o.lens, Orientation(**d))
                        Ut, Vt, At = kernel_arrays(turned)[:3]
                        vals.append(obj.with_axes(cams, Ut, Vt, At, want_grad=False)[1])
                    fd[i, q] = (vals[0] - vals[1]) / (2 * h)
            # a raster point crossing a view's edge within h makes the objective jump
            if np.all(np.abs(fd) < 1e4) and np.abs(fd).max() > 1e-6:
                np.testing.assert_allclose(grad, fd, rtol=2e-3, atol=1e-5 * np.abs(fd).max())
                checked += 1
    assert checked >= 8


@pytest.mark.slow
def test_constrained_solve_ends_on_trusses_and_in_regions():
    sc = Scenario.from_preset("f180-2006", grid_step=100)
    trusses = [Truss(-2000, 1200, 2000, 1200), Truss(-2000, -1200, 2000, -1200, 5000)]
    r = optimize(sc, 4, restarts=3, constraints=Constraints(trusses=trusses))
    assert r.violations == []
    for c, a in zip(r.cameras, r.truss_of):
        t = trusses[a]
        q = t.at(t.param(c[:2]))
        assert np.hypot(*(q - c[:2])) < 1e-6
        if t.z is not None:
            assert c[2] == 5000
    region = Zone.rect(-2500, -1800, 0, 1800)
    forbid = Zone.rect(-1500, -400, -700, 400)
    cons = Constraints(regions=[region], forbidden=[forbid], min_spacing=900, snap=100)
    r = optimize(sc, 3, restarts=3, constraints=cons)
    assert r.violations == []
    for c in r.cameras:
        assert region.contains(c[:2], tol=1e-6) and not forbid.contains(c[:2], tol=-1e-6)
        assert c[0] % 100 == 0 and c[1] % 100 == 0  # snapped to the mounting grid
    d = np.hypot(*(r.cameras[:, None, :2] - r.cameras[None, :, :2]).transpose(2, 0, 1))
    assert d[np.triu_indices(3, 1)].min() >= 900 - 1e-6
    assert any("region" in a for a in r.active)  # half the field is out of reach
    assert r.snapped.grid_mm == 100


def test_heights_move_within_their_range_and_cost_pixels():
    sc = Scenario.from_preset("f180-2006", grid_step=100)
    lens = Lens(80, 64, (1280, 1024))
    low = optimize(sc, 4, lens=lens, restarts=2, constraints=Constraints(height_range=(2500, 3000)))
    high = optimize(
        sc, 4, lens=lens, restarts=2, constraints=Constraints(height_range=(5000, 7000))
    )
    assert np.all((low.cameras[:, 2] >= 2500) & (low.cameras[:, 2] <= 3000))
    assert np.all((high.cameras[:, 2] >= 5000) & (high.cameras[:, 2] <= 7000))
    # higher: shorter shadows, coarser pixels
    rl = view_report(sc, low.cameras, lens)
    rh = view_report(sc, high.cameras, lens)
    assert rh.value < rl.value and rh.worst_mm_per_px > rl.worst_mm_per_px
    assert rh.share == 1.0


def test_pixels_of_a_straight_down_camera_by_hand():
    sc = Scenario.from_preset("f180-2006", grid_step=100)
    lens = Lens(90, 60, (1000, 500))
    rep = view_report(sc, [[0, 0, 4000]], lens)
    # straight down, a pinhole camera's pixel is (z - h) / f everywhere it sees
    f_px = min(1000 / (2 * math.tan(math.radians(45))), 500 / (2 * math.tan(math.radians(30))))
    assert rep.worst_mm_per_px == pytest.approx((4000 - 21.5) / f_px, rel=1e-9)
    assert rep.min_ball_px == pytest.approx(43 / rep.worst_mm_per_px)
    assert rep.pixels_dict()["below_threshold"] == (rep.min_ball_px < 6)


def test_division_fields_report(tmp_path):
    # Division A with 2 cameras and Division B with 1, from 6 m.
    code, out, err = run(
        "cover", "--preset", "ssl-div-a", "--cameras", "2", "--height", "6000", "--json"
    )
    a = json.loads(out)
    want = 2 * math.degrees(math.atan(6600 / 2 / (6000 - 21.5)))
    assert a["hfov_deg"] == pytest.approx(want, abs=1e-3) and a["tiling"] == [2, 1]
    code, out, err = run(
        "cover", "--preset", "ssl-div-b", "--cameras", "1", "--height", "6000", "--json"
    )
    b = json.loads(out)
    assert b["hfov_deg"] == pytest.approx(
        2 * math.degrees(math.atan(4800 / (6000 - 21.5))), abs=1e-3
    )
    # a catalogue lens wide enough (turned 90 degrees for Division A): full coverage
    code, out, err = run(
        "optimize",
        "--preset",
        "ssl-div-a",
        "--cameras",
        "2",
        "--height",
        "6000",
        "--grid-step",
        "200",
        "--camera",
        "1/1.8in-1280x1024-f4",
        "--orientation",
        "0,90,0",
        "--restarts",
        "3",
        "--json",
        "--quiet",
    )
    doc = json.loads(out)
    assert doc["coverage"]["share"] == 1.0 and doc["coverage"]["hole_count"] == 0
    assert doc["cameras"][0]["lens"]["resolution"] == [1280, 1024]
    assert doc["cameras"][0]["orientation"]["yaw"] == 90
    assert doc["pixels"]["min_ball_px"] < 6 and doc["pixels"]["below_threshold"]
    # a lens too narrow: the holes are stated
    code, out, err = run(
        "optimize",
        "--preset",
        "ssl-div-b",
        "--cameras",
        "1",
        "--height",
        "6000",
        "--grid-step",
        "200",
        "--camera",
        "2/3in-2448x2048-f6",
        "--restarts",
        "2",
        "--quiet",
    )
    assert code == 3 and "COVERAGE NOT MET: " in out
    share = float(out.split("COVERAGE NOT MET: ")[1].split(" %")[0])
    assert share < 100 and "raster points unseen: " in out
    # said on stderr too (even with --quiet), with where the holes are
    assert "camplan: COVERAGE NOT MET: no layout found has all of the playing area seen" in err
    assert "goal" in err.split("unseen: ")[1]


def test_layout_file_keeps_lenses_and_constraints(tmp_path):
    sc = Scenario.from_preset("f180-2006", grid_step=100)
    lens = Lens(70, 55, (780, 580))
    cons = Constraints(trusses=[Truss(-2000, 0, 2000, 0, 4500)], min_spacing=500)
    r = optimize(sc, 2, lens=lens, restarts=2, constraints=cons)
    lay = Layout(sc, r.cameras, r.fixed, optics=r.optics, constraints=cons, solver=r.solver_dict())
    path = tmp_path / "l.json"
    lay.save(path)
    d = json.loads(path.read_text())
    assert d["cameras"][0]["lens"] == {"hfov_deg": 70.0, "vfov_deg": 55.0, "resolution": [780, 580]}
    assert d["constraints"]["trusses"] == [
        {"x1": -2000.0, "y1": 0.0, "x2": 2000.0, "y2": 0.0, "z": 4500.0}
    ]
    assert set(d["coverage"]) >= {"k", "share", "holes"}
    assert set(d["pixels"]) >= {"worst_mm_per_px", "min_ball_px"}
    back = Layout.load(path)
    assert back.optics[0].lens.hfov_deg == 70 and back.constraints.min_spacing == 500
    assert back.value == pytest.approx(lay.value)
    code, out, err = run("evaluate", str(path), "--json")
    assert json.loads(out)["coverage"]["share"] == d["coverage"]["share"]


def test_cli_constraints_and_bad_input():
    code, out, err = run(
        "optimize",
        "--preset",
        "f180-2006",
        "--cameras",
        "2",
        "--grid-step",
        "100",
        "--restarts",
        "2",
        "--truss",
        "-2000,1000,2000,1000",
        "--region",
        "-2500,-1800,2500,1800",
        "--min-spacing",
        "800",
        "--snap",
        "50",
        "--json",
        "--quiet",
    )
    assert code == 0, err
    doc = json.loads(out)
    assert all(c["y"] == 1000 for c in doc["cameras"])
    assert doc["constraints"]["min_spacing"] == 800
    for argv, words in [
        (["--truss", "1,2,3"], "--truss"),
        (["--fov", "60"], "--fov"),
        (["--camera", "nope"], "catalogue"),
        (["--coverage", "0", "--fov", "60,50"], "coverage"),
        (["--height-range", "100,5000"], "height-range"),
        (["--region", "5,5,1,1"], "region"),
    ]:
        code, out, err = run("optimize", "--cameras", "2", "--grid-step", "200", *argv)
        assert code == 2 and words in err, (argv, err)


@pytest.mark.parametrize("k", [1, 2, 3])
def test_row_split_kernel_equals_the_point_by_point_transcription(k):
    """The limited-view kernel works row by row over the x interval each camera sees; it
    must give what the point-by-point, camera-by-camera transcription gives: value,
    objective, gradient and short mass, on random cameras (tilted, turned, some without
    a lens, uneven heights) and on a tiling whose view edges fall on raster points."""
    from tests.reference import fov_objective_reference

    rng = np.random.default_rng(40 + k)
    cases = [_case(rng) for _ in range(6)]
    cases += [_case(rng, dist) for dist in (0.3, -0.08, 0.9, 0.05)]  # lenses with distortion
    sc, cams, optics = _case(rng)
    optics[1] = Optic()  # a camera without a lens sees everything
    cases.append((sc, cams, optics))
    # view edges exactly on raster points: straight down, 2 x 1 tiling of the area
    sc = Scenario.from_preset("f180-2006", grid_step=50)
    xmin, xmax, ymin, ymax = sc.raster.xmin, sc.raster.xmax, sc.raster.ymin, sc.raster.ymax
    t = min_fov_tiling(xmax - xmin, ymax - ymin, 2, 4000.0, sc.model.r_B)[0]
    lens = Lens(t["hfov_deg"], t["vfov_deg"], (1280, 1024))
    cams = np.array([[x, y, 4000.0] for x, y in t["cameras"]])
    cases.append((sc, cams, [Optic(lens)] * len(cams)))
    for sc, cams, optics in cases:
        obj = ViewObjective(sc, optics, k)
        U, V, AX, TU, TV, LIM, _, K = obj.arrays
        A, B, dA = sc.model.coefficients(cams[:, 2])
        args = (sc.kernel.xr, sc.kernel.yr, sc.kernel.PT, obj.RW, *(np.ascontiguousarray(
            cams[:, q]) for q in range(3)), A, B, dA, dA * sc.model.r_R, U, V, AX, TU, TV, K, LIM,
            obj.h, obj.k, obj.hole, obj.lam, True)  # fmt: skip
        want = fov_objective_reference(*args)
        got = obj(cams)
        for a, b in zip(got, want):
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-9)


@pytest.mark.slow
def test_view_maps_and_risk_map_equal_the_point_by_point_transcriptions():
    from tests.reference import risk_fov_map_reference, view_maps_reference

    rng = np.random.default_rng(77)
    cases = [_case(rng) for _ in range(5)]
    cases += [_case(rng, dist) for dist in (0.3, -0.08, 0.9)]  # lenses with distortion
    sc, cams, optics = _case(rng)
    optics[0] = Optic()
    cases.append((sc, cams, optics))
    for sc, cams, optics in cases:
        U, V, AX, TU, TV, LIM, PIX, K = kernel_arrays(optics)
        cols = [np.ascontiguousarray(cams[:, q]) for q in range(3)]
        k, h = sc.kernel, sc.model.r_B
        count, mmpx = view_maps_reference(k.xr, k.yr, *cols, U, V, AX, TU, TV, K, LIM, h, PIX)
        rep = view_report(sc, cams, optics)
        nx = k.nx
        np.testing.assert_array_equal(rep.counts, count[:, :nx].T)
        np.testing.assert_allclose(rep.mm_per_px, mmpx[:, :nx].T, rtol=1e-12, equal_nan=True)
        A, B, _ = sc.model.coefficients(cams[:, 2])
        ref = risk_fov_map_reference(k.xr, k.yr, *cols, A, B, U, V, AX, TU, TV, K, LIM, h)
        np.testing.assert_allclose(
            risk_map_views(sc, cams, optics), ref[:, :nx].T, rtol=1e-12, equal_nan=True
        )


@pytest.mark.parametrize("pitch, yaw, roll", [(0, 0, 0), (20, 30, 0), (-25, 200, 10), (5, 0, 30)])
def test_pixel_size_of_a_tilted_camera_by_projecting_one_pixel(pitch, yaw, roll):
    """mm per pixel at a floor point: the square root of the floor area that one pixel
    around that point's image covers, found by intersecting its corner rays with the
    floor (an independent construction)."""
    sc = Scenario.from_preset("f180-2006", grid_step=100)
    lens = Lens(60.0, 45.0, (1600, 1200))
    o = Orientation(pitch, yaw, roll)
    cam = np.array([[200.0, -300.0, 4000.0]])
    rep = view_report(sc, cam, [Optic(lens, o)])
    u, v, a = axes_reference(pitch, yaw, roll)
    tu, tv = lens.tan_half
    pix = max(2 * tu / 1600, 2 * tv / 1200)
    h = sc.model.r_B
    X, Y = np.meshgrid(sc.raster.x, sc.raster.y, indexing="ij")
    seen = np.isfinite(rep.mm_per_px)
    assert seen.sum() > 50
    idx = np.argwhere(seen)
    for i, j in idx[:: max(1, len(idx) // 25)]:
        w = np.array([X[i, j], Y[i, j], h]) - cam[0]
        depth = w @ a
        xu, xv = (w @ u) / depth, (w @ v) / depth
        corners = []
        for du, dv in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
            ray = a + (xu + du * pix / 2) * u + (xv + dv * pix / 2) * v
            t = (h - cam[0, 2]) / ray[2]
            corners.append((cam[0] + t * ray)[:2])
        P = np.array(corners)
        area = 0.5 * abs(np.sum(P[:, 0] * np.roll(P[:, 1], -1) - np.roll(P[:, 0], -1) * P[:, 1]))
        assert rep.mm_per_px[i, j] == pytest.approx(np.sqrt(area), rel=2e-3)


def test_constraint_findings_carry_the_cameras_they_name():
    """Each finding carries its cameras as data: the solver renumbers them and the window
    marks them without parsing prose."""
    import pickle

    from camplan.core.model.constraints import Finding

    cons = Constraints(
        trusses=[Truss(-3000.0, 0.0, 3000.0, 0.0)],
        forbidden=[Zone.rect(-500, -500, 500, 500)],
        min_spacing=1000.0,
    )
    cams = np.array([[0.0, 10.0, 4000.0], [2000.0, 300.0, 4000.0], [2400.0, 0.0, 4000.0]])
    found = cons.violations(cams)
    assert all(isinstance(f, Finding) for f in found)
    by_words = {str(f): f.cameras for f in found}
    assert by_words == {
        "camera 1 is 10 mm off the nearest truss": (0,),
        "camera 1 lies in forbidden zone 1": (0,),
        "camera 2 is 300 mm off the nearest truss": (1,),
        "cameras 2 and 3 are 500 mm apart, less than 1000": (1, 2),
    }
    spacing = next(f for f in found if len(f.cameras) == 2)
    # the cameras put in another order: the same finding, their new numbers
    moved = spacing.renumbered({0: 2, 1: 0, 2: 1})
    assert moved == "cameras 1 and 2 are 500 mm apart, less than 1000" and moved.cameras == (0, 1)
    # written and read as the words they are
    assert json.loads(json.dumps(found)) == [str(f) for f in found]
    back = pickle.loads(pickle.dumps(spacing))
    assert isinstance(back, Finding) and back == spacing and back.cameras == (1, 2)
    assert (back.constraint, back.measure, back.limit) == ("too-close", 500.0, 1000.0)
    # the findings are data: the constraint, its index, the measure; words made from them
    kinds = {(f.constraint, f.cameras, f.which): f.measure for f in found}
    assert kinds == {
        ("off-trusses", (0,), None): pytest.approx(10.0),
        ("in-forbidden-zone", (0,), 0): None,
        ("off-trusses", (1,), None): pytest.approx(300.0),
        ("too-close", (1, 2), None): pytest.approx(500.0),
    }
    # a number in the words that is not a camera stays put ("truss 1", "zone 1")
    far = Finding("truss-end", 4, which=0, detail="end").renumbered({4: 0})
    assert far == "camera 1 at the end of truss 1" and far.which == 0
