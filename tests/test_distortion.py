"""Lens distortion in the model (issue 39, item 4): ssl-vision's one radial k in the view
test, the footprints, the pixel size, the replay and the venue's cameras, each against a
plain NumPy transcription of ssl-vision's equations (tests/reference.py), not camplan's.

The objective, its gradient and the view maps with distortion are checked against the
point-by-point transcription and finite differences in tests/test_cameras.py (the cases
with ``dist``) and the smoothed replay in tests/test_replay.py (``k``)."""

import math

import numpy as np
import pytest

from camplan.core.kernels import replay as replay_kernels
from camplan.core.kernels import views as view_kernels
from camplan.core.kernels.convention import columns, optics_arrays
from camplan.core.model.camera import EDGE_POINTS, Lens, Orientation, footprint
from camplan.core.vision.views import Optic, view_report
from tests.reference import (
    axes_reference,
    distorted_radius_reference,
    ssl_field2image_reference,
    ssl_image2field_reference,
    ssl_radial_distortion_reference,
    ssl_rotation_reference,
)


@pytest.mark.parametrize("k", [0.0, 0.02, 0.3, 1.5, -0.05, -0.2, -1.0])
def test_the_distortion_ratio_against_polynomial_roots_and_ssl_visions_closed_form(k):
    for r in (0.0, 1e-7, 0.05, 0.3, 0.6, 0.85, 1.2, 2.5):
        rho, drho = view_kernels._rho_of(r, k)
        want = distorted_radius_reference(r, k)
        if np.isnan(want):  # a k < 0 folds back: no image point
            assert k < 0 and rho == np.inf
            continue
        if r == 0.0:
            assert (rho, drho) == (1.0, 0.0)
            continue
        assert rho * r == pytest.approx(want, rel=1e-12)
        if k > 0:  # ssl-vision's own radialDistortion (Cardano) gives the same r_d
            assert ssl_radial_distortion_reference(r, k) == pytest.approx(want, rel=1e-9)
        if r < 1e-3:  # near the axis rho = 1 - k r^2 + ...
            assert drho == pytest.approx(-2 * k * r, rel=1e-3, abs=1e-12)
            continue
        h = 1e-5 * r
        fd = (distorted_radius_reference(r + h, k) / (r + h)
              - distorted_radius_reference(r - h, k) / (r - h)) / (2 * h)  # fmt: skip
        assert drho == pytest.approx(fd, rel=1e-5, abs=1e-9)


def _ssl_pose(position, orientation):
    """ssl-vision's (q, t) of a camera of camplan's, from the documented rotations
    (reference.axes_reference): the camera frame's x along the image's width, y down its
    rows (camplan's v is up), z along the optical axis; t = -R c; q from R by the
    standard formula (x, y, z, w)."""
    u, v, a = axes_reference(orientation.pitch, orientation.yaw, orientation.roll)
    R = np.array([u, -v, a])
    t = -R @ np.asarray(position, float)
    w = math.sqrt(max(0.0, 1 + R[0, 0] + R[1, 1] + R[2, 2])) / 2
    if w > 1e-6:
        q = ((R[2, 1] - R[1, 2]) / (4 * w), (R[0, 2] - R[2, 0]) / (4 * w),
             (R[1, 0] - R[0, 1]) / (4 * w), w)  # fmt: skip
    else:  # a half turn: from the largest diagonal
        i = int(np.argmax(np.diag(R)))
        j, m = (i + 1) % 3, (i + 2) % 3
        s = math.sqrt(1 + R[i, i] - R[j, j] - R[m, m]) * 2
        qv = np.zeros(3)
        qv[i] = s / 4
        qv[j] = (R[j, i] + R[i, j]) / s
        qv[m] = (R[m, i] + R[i, m]) / s
        q = (*qv, (R[m, j] - R[j, m]) / s)
    return q, t


def _project(points, f, cx, cy, k, q, t):
    """Each point's pixel by ssl-vision's field2image (k > 0) or, for k <= 0 (which
    field2image leaves undistorted), the same equations with the reference's root; NaN
    behind the camera or where a k < 0 has no image point."""
    R = ssl_rotation_reference(q)
    out = []
    for p in points:
        if k > 0:
            out.append(ssl_field2image_reference(p, f, cx, cy, k, q, t))
            continue
        pc = R @ np.asarray(p, float) + np.asarray(t, float)
        if pc[2] <= 0:
            out.append(np.array([np.nan, np.nan]))
            continue
        xu, yu = pc[0] / pc[2], pc[1] / pc[2]
        ru = math.hypot(xu, yu)
        rd = distorted_radius_reference(ru, k)
        s = rd / ru if ru > 0 else 1.0
        out.append(np.array([f * xu * s + cx, f * yu * s + cy]))
    return np.array(out)


def _pixels(points, position, orientation, lens):
    """:func:`_project` for a camera of camplan's, with the image's size (px), f, q and
    t: f from the lens' width in pixels and its horizontal field of view, the image's
    height what its vertical field of view spans at that f, the principal point at the
    image's centre."""
    q, t = _ssl_pose(position, orientation)
    tu, tv = lens.tan_half
    w = lens.resolution[0]
    f = (w / 2) / tu
    h = 2 * f * tv
    return _project(points, f, w / 2, h / 2, lens.distortion, q, t), (w, h), f, q, t


@pytest.mark.parametrize("k", [0.0, 0.12, 0.45, -0.04, -0.15])
def test_the_view_test_is_ssl_visions_image_with_its_distortion(k):
    """A point is in camplan's view exactly when ssl-vision's projection of it (with the
    lens' k) falls inside the image; points within a thousandth of a pixel of the edge are
    left out (either answer is right there)."""
    rng = np.random.default_rng(int(1000 * (k + 2)))
    for trial in range(4):
        lens = Lens(rng.uniform(50, 95), rng.uniform(40, 75), (1280, 1024), distortion=k)
        ori = Orientation(rng.uniform(-20, 20), rng.uniform(0, 360), rng.uniform(-15, 15))
        cam = np.array([rng.uniform(-2000, 2000), rng.uniform(-1500, 1500), 4500.0])
        pts = np.column_stack([rng.uniform(-9000, 9000, 4000), rng.uniform(-7000, 7000, 4000),
                               np.full(4000, 21.5)])  # fmt: skip
        px, (w, h), *_ = _pixels(pts, cam, ori, lens)
        v = optics_arrays([Optic(lens, ori)])
        cx, cy, cz = columns(cam[None, :])
        got = np.array([view_kernels.sees_k(x, y, z, 0, cx, cy, cz, v.U, v.V, v.AX, v.TU, v.TV,
                                       v.K, v.LIM) for x, y, z in pts])  # fmt: skip
        with np.errstate(invalid="ignore"):
            inside = (px[:, 0] >= 0) & (px[:, 0] <= w) & (px[:, 1] >= 0) & (px[:, 1] <= h)
            margin = np.minimum.reduce([px[:, 0], w - px[:, 0], px[:, 1], h - px[:, 1]])
        clear = ~(np.abs(margin) < 1e-3)
        assert clear.mean() > 0.99
        np.testing.assert_array_equal(got[clear], inside[clear], err_msg=f"trial {trial}")
        assert 0.05 < inside.mean() < 0.95
        if k != 0:  # the distortion moves the view's edge: the pinhole's answer differs
            v0 = v._replace(K=np.zeros(1))
            pin = np.array([view_kernels.sees_k(x, y, z, 0, cx, cy, cz, v0.U, v0.V, v0.AX, v0.TU,
                                           v0.TV, v0.K, v0.LIM) for x, y, z in pts])  # fmt: skip
            assert (pin != got).sum() > 0
            # k > 0 sees more than the pinhole (barrel: the corners reach further)
            assert (got.sum() > pin.sum()) == (k > 0)


@pytest.mark.parametrize("k", [0.0, 0.2, -0.1])
def test_a_footprint_is_the_image_boundary_through_the_lens(k):
    """Every point of the footprint projects (ssl-vision's field2image) onto the image's
    boundary, and a field point just inside the outline is seen, just outside not."""
    lens = Lens(70.0, 55.0, (1600, 1200), distortion=k)
    ori = Orientation(12.0, 30.0, -6.0)
    cam = np.array([300.0, -200.0, 5000.0])
    fp = footprint(cam, lens, ori, 21.5)
    assert len(fp) == (4 if k == 0 else 4 * EDGE_POINTS)
    px, (w, h), f, q, t = _pixels(np.column_stack([fp, np.full(len(fp), 21.5)]), cam, ori, lens)
    margin = np.minimum.reduce([px[:, 0], w - px[:, 0], px[:, 1], h - px[:, 1]])
    np.testing.assert_allclose(margin, 0.0, atol=1e-6)
    # and image2field of the image's corners lands on the footprint's corners
    corners = ssl_image2field_reference((0.0, 0.0), 21.5, f, w / 2, h / 2, k, q, t)
    assert np.min(np.hypot(*(fp - corners[:2]).T)) < 1e-6

    # the outline's area against the pinhole's: larger for k > 0, smaller for k < 0
    def area(p):
        return 0.5 * np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1])

    pin = footprint(cam, Lens(70.0, 55.0, (1600, 1200)), ori, 21.5)
    assert area(fp) > 0 and np.sign(area(fp) - area(pin)) == np.sign(k)


def test_the_pixel_size_of_a_distorted_lens_by_projecting_one_pixel():
    """The view maps' mm per pixel at a field point equals the size of one pixel there,
    found by casting the rays of that pixel's corners through ssl-vision's image2field
    (the square root of the area it covers)."""
    from camplan.core import Scenario
    from camplan.core.model.distribution import Distribution
    from camplan.core.model.parameters import Raster

    raster = Raster(-3000, 3000, -2000, 2000, 250)
    sc = Scenario.from_preset("f180-2006", distribution=Distribution(
        raster.x, raster.y, np.ones(raster.shape), source="uniform"))  # fmt: skip
    k = 0.3
    lens = Lens(90.0, 75.0, (1280, 1024), distortion=k)
    ori = Orientation(8.0, 20.0, 5.0)
    cam = np.array([[200.0, 100.0, 4000.0]])
    rep = view_report(sc, cam, [Optic(lens, ori)])
    _, (w, h), f, q, t = _pixels(np.zeros((0, 3)), cam[0], ori, lens)
    checked = 0
    for i, x in enumerate(sc.raster.x):
        for j, y in enumerate(sc.raster.y):
            got = rep.mm_per_px[i, j]
            if not np.isfinite(got):
                continue
            p = ssl_field2image_reference((x, y, sc.model.r_B), f, w / 2, h / 2, k, q, t)
            a, b, c = (ssl_image2field_reference(p + d, sc.model.r_B, f, w / 2, h / 2, k, q, t)
                       for d in ((-0.5, -0.5), (0.5, -0.5), (-0.5, 0.5)))  # fmt: skip
            e1, e2 = b - a, c - a
            want = math.sqrt(abs(e1[0] * e2[1] - e1[1] * e2[0]))  # the side of its area
            assert got == pytest.approx(want, rel=2e-3), (x, y)
            checked += 1
    assert checked > 100
    # the pinhole's figure differs by the distortion's stretch away from the centre
    pin = view_report(sc, cam, [Optic(Lens(90.0, 75.0, (1280, 1024)), ori)])
    both = np.isfinite(pin.mm_per_px) & np.isfinite(rep.mm_per_px)
    assert np.max(rep.mm_per_px[both] / pin.mm_per_px[both]) > 1.2


@pytest.mark.parametrize("k", [0.18, -0.05])
def test_the_replay_sees_the_ball_through_the_distorted_view(k):
    """replay_seen with a distorted lens: the ball is in view exactly when the kernels'
    point test says so, and that is ssl-vision's image (the first test)."""
    from camplan.core.kernels.convention import Robots

    lens = Lens(80.0, 60.0, (1280, 1024), distortion=k)
    ori = Orientation(10.0, 45.0, 0.0)
    cams = np.array([[0.0, 0.0, 4000.0]])
    rng = np.random.default_rng(3)
    ball = np.column_stack([rng.uniform(-6000, 6000, 5000), rng.uniform(-5000, 5000, 5000)])
    ok = np.ones(len(ball), bool)
    out = np.zeros((1, len(ball)), bool)
    v = optics_arrays([Optic(lens, ori)])
    replay_kernels.replay_seen(columns(cams), v, ball, ok, Robots.absent(len(ball)), 21.5, out)
    px, (w, h), *_ = _pixels(np.column_stack([ball, np.full(len(ball), 21.5)]), cams[0], ori,
                             lens)  # fmt: skip
    with np.errstate(invalid="ignore"):
        inside = (px[:, 0] >= 0) & (px[:, 0] <= w) & (px[:, 1] >= 0) & (px[:, 1] <= h)
        margin = np.minimum.reduce([px[:, 0], w - px[:, 0], px[:, 1], h - px[:, 1]])
    clear = ~(np.abs(margin) < 1e-3)
    np.testing.assert_array_equal(out[0][clear], inside[clear])


@pytest.mark.parametrize("k", [0.2, -0.03])
def test_a_venue_camera_keeps_its_own_distortion(k):
    """A calibrated camera from a log or a settings file is scored through its own k: the
    view camplan gives it is ssl-vision's image (centred principal point: all of it; off
    centre: the part centred on the principal point, inside the image)."""
    from camplan.core.logs.venue import CameraCalibration, view_of

    ori = Orientation(15.0, 120.0, -4.0)
    cam = np.array([1000.0, -500.0, 5200.0])
    q, t = _ssl_pose(cam, ori)
    w, h, f = 1280, 1024, 700.0
    rng = np.random.default_rng(9)
    pts = np.column_stack([rng.uniform(-9000, 9000, 3000), rng.uniform(-8000, 8000, 3000),
                           np.full(3000, 21.5)])  # fmt: skip
    for pp in ((w / 2, h / 2), (w / 2 + 25.0, h / 2 - 15.0)):
        cal = CameraCalibration(3, f, pp, k, tuple(q), tuple(t), image=(w, h))
        o, lens, source = view_of(cal)
        assert source == "log" and lens.distortion == k
        assert "venue's calibration" in lens.distortion_source
        v = optics_arrays([Optic(lens, o)])
        cx, cy, cz = columns(cam[None, :])
        got = np.array([view_kernels.sees_k(x, y, z, 0, cx, cy, cz, v.U, v.V, v.AX, v.TU, v.TV,
                                       v.K, v.LIM) for x, y, z in pts])  # fmt: skip
        px = _project(pts, f, pp[0], pp[1], k, q, t)
        with np.errstate(invalid="ignore"):
            inside = (px[:, 0] >= 0) & (px[:, 0] <= w) & (px[:, 1] >= 0) & (px[:, 1] <= h)
            margin = np.minimum.reduce([px[:, 0], w - px[:, 0], px[:, 1], h - px[:, 1]])
        clear = ~(np.abs(margin) < 1e-3)
        if pp == (w / 2, h / 2):
            np.testing.assert_array_equal(got[clear], inside[clear])
        else:  # the part centred on the principal point: inside the image, nearly all of it
            assert not np.any(got & ~inside)
            assert got.sum() > 0.9 * inside.sum()


# -- typed in: the command line and the window ------------------------------------------------
def test_the_command_line_takes_a_lens_distortion(tmp_path):
    """--distortion K with --fov (a custom lens) or --camera (in place of the
    catalogue's): the plan's lens carries it, named as given, and the plan is scored
    through it (evaluate gives what the core gives for the same lens)."""
    import json

    from camplan.core import usecases
    from camplan.core.io.layout import Layout
    from tests.test_cli import run

    out = tmp_path / "p.json"
    code, _, err = run("optimize", "--preset", "ssl-div-b", "--cameras", "2", "--grid-step",
                       "200", "--restarts", "2", "--height", "4000", "--fov", "80,65",
                       "--resolution", "1600,1200", "--distortion", "0.12", "--out",
                       str(out))  # fmt: skip
    assert code in (0, 3), err
    lens = json.loads(out.read_text())["cameras"][0]["lens"]
    assert lens["distortion"] == 0.12 and lens["distortion_source"] == "given with --distortion"
    lay = Layout.load(out)
    assert all(o.lens.distortion == 0.12 for o in lay.optics)
    code, text, _ = run("evaluate", str(out), "--json")
    doc = json.loads(text)
    core = usecases.score(lay.plan)
    assert doc["objective"]["value"] == pytest.approx(core.report.value, rel=1e-12)
    # the same plan without the distortion sees a different field: k is in the model
    flat = lay.plan.replace(optics=[Optic(Lens(o.lens.hfov_deg, o.lens.vfov_deg,
                                               o.lens.resolution), o.orientation)
                                    for o in lay.optics])  # fmt: skip
    pin = usecases.score(flat).report
    assert pin.counts.sum() < core.report.counts.sum()  # a k > 0 sees more
    assert doc["pixels"]["worst_mm_per_px"] == pytest.approx(core.report.worst_mm_per_px, abs=1e-3)
    assert core.report.worst_mm_per_px > pin.worst_mm_per_px  # ... with coarser pixels
    # a catalogue lens' own k, replaced
    code, _, err = run("optimize", "--preset", "ssl-div-b", "--cameras", "1", "--grid-step",
                       "250", "--restarts", "1", "--camera", "BFS-U3-51S5C-C-f5",
                       "--distortion", "0", "--out", str(tmp_path / "q.json"))  # fmt: skip
    assert code in (0, 3), err
    q = json.loads((tmp_path / "q.json").read_text())["cameras"][0]["lens"]
    assert q.get("distortion", 0.0) == 0.0 and q["name"] == "BFS-U3-51S5C-C-f5"
    for argv, words in ((["--distortion", "5", "--fov", "60,50"], "from -1 to 2"),
                        (["--distortion", "abc", "--fov", "60,50"], "--distortion"),
                        (["--distortion", "0.1", "--camera", "none"], "needs a lens")):  # fmt: skip
        code, _, err = run("optimize", "--cameras", "1", "--grid-step", "250", "--restarts",
                           "1", *argv)  # fmt: skip
        assert code == 2 and words in err and len(err.strip().splitlines()) == 1, (argv, err)


def test_the_window_types_in_a_lens_distortion_and_scores_through_it(qtbot, window):
    """The lens box's k: a catalogue lens shows its own (its source in the tooltip), a
    custom lens takes one typed in; after Apply the plan's lenses carry it, the window's
    score is the core's for the same plan, the footprints drawn are the distorted
    outlines; undo gives the lens back without it."""
    from camplan.core import usecases
    from camplan.core.model.camera import catalogue

    w = window
    m = w.mount
    m.lens.setCurrentText("BFS-U3-51S5C-C-f5")
    f5 = catalogue()["BFS-U3-51S5C-C-f5"]
    assert m.lens_k.value() == pytest.approx(f5.distortion) and not m.lens_k.isEnabled()
    assert "calibrated competition cameras" in m.lens_k.toolTip()
    m.lens.setCurrentText("1/1.8in-1280x1024-f4")
    assert m.lens_k.value() == 0.0 and "no calibration of this lens" in m.lens_k.toolTip()
    m.lens.setCurrentText("custom")
    assert m.lens_k.isEnabled()
    m.hfov.setValue(85.0)
    m.vfov.setValue(70.0)
    m.lens_k.setValue(0.15)
    m._apply_lens()
    w.doc.settle()
    plan = w.doc.plan
    assert all(o.lens.distortion == pytest.approx(0.15) for o in plan.optics)
    assert all(o.lens.distortion_source == "typed in" for o in plan.optics)
    col = w.cameras.COLS.index("lens")
    tip = w.cameras.table.item(0, col).toolTip()
    assert "85.0 x 70.0 deg" in tip and "distortion k 0.15 (typed in)" in tip
    core = usecases.score(plan).report
    assert w.doc.report.value == pytest.approx(core.value, rel=1e-12)
    np.testing.assert_array_equal(w.doc.report.counts, core.counts)
    curves = w.view.overlays.items["footprints"]
    assert curves and all(len(c.foot_points) == 4 * EDGE_POINTS + 1 for c in curves)
    w.doc.undo_stack.undo()
    w.doc.settle()
    assert all(o.lens is None or o.lens.distortion != pytest.approx(0.15)
               for o in w.doc.plan.optics)  # fmt: skip
    assert w.doc.report.value == pytest.approx(usecases.score(w.doc.plan).report.value,
                                               rel=1e-12)  # fmt: skip
