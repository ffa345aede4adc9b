"""A plan the venue can calibrate (issue 39): ssl-vision's camera model, ids and tiles,
each camera's calibration feasibility, the seams, and ssl-vision's settings file both
ways. The model is checked against a NumPy transcription of ssl-vision's own equations
(tests/reference.py); the settings files read here are written by the test from
VarTypes' published layout, not by camplan's writer."""

import io
import json
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from camplan.core import Scenario
from camplan.core.cli import main
from camplan.core.errors import FileFormatError, ParameterError
from camplan.core.io import sslxml
from camplan.core.io.layout import Layout
from camplan.core.model.camera import Lens, Orientation, lens_by_name
from camplan.core.vision import calibration as cal
from camplan.core.vision.sslcam import SSLCamera, distort, from_camplan, rotation, to_camplan
from camplan.core.vision.tiles import assign, tiles
from camplan.core.vision.views import Optic
from tests.reference import (
    ssl_field2image_reference,
    ssl_image2field_reference,
    ssl_radial_distortion_reference,
    ssl_rotation_reference,
)

F5 = "BFS-U3-51S5C-C-f5"


def run(*argv):
    out, err = io.StringIO(), io.StringIO()
    code = main(list(map(str, argv)), stdout=out, stderr=err)
    return code, out.getvalue(), err.getvalue()


def layout_of(preset, cams, lens, orientations=None):
    sc = Scenario.of_venue(preset)
    orientations = orientations or [Orientation()] * len(cams)
    return Layout(sc, np.array(cams, float), optics=[Optic(lens, o) for o in orientations])


# -- the camera model against ssl-vision's equations -------------------------------------------
CAMS = [  # f, cx, cy, k, q, t: calibrations of the shapes venues hold
    (793.043436, 983.3, 478.9, 0.28, (0.709, -0.699, 0.075, 0.053), (179.0, -1468.0, 2605.0)),
    (1304.28, 1224.0, 1024.0, 0.0, (0.7071068, 0.7071068, 0.0, 0.0), (0.0, 0.0, 6000.0)),
    (500.0, 390.0, 290.0, 0.05, (0.7, -0.7, 0.0, 0.0), (0.0, 1250.0, 3500.0)),
    (1100.0, 800.0, 600.0, 1.2, (0.1, 0.95, 0.2, 0.05), (-300.0, 200.0, 4100.0)),
]


@pytest.mark.parametrize("f, cx, cy, k, q, t", CAMS)
def test_field_to_image_is_ssl_visions(f, cx, cy, k, q, t):
    cam = SSLCamera(f, (cx, cy), k, q, t, (int(2 * cx), int(2 * cy)))
    rng = np.random.default_rng(1)
    c = cam.position
    pts = []
    while len(pts) < 40:  # field points in front of the camera
        p = np.array([*rng.uniform(-3000, 3000, 2) + c[:2], rng.uniform(0, 200)])
        if (cam.R @ p + np.asarray(t))[2] > 100:
            pts.append(p)
    got = cam.field_to_image(np.array(pts))
    want = np.array([ssl_field2image_reference(p, f, cx, cy, k, q, t) for p in pts])
    np.testing.assert_allclose(got, want, atol=1e-6)


@pytest.mark.parametrize("f, cx, cy, k, q, t", CAMS + [
    (900.0, 640.0, 512.0, -0.08, (0.0, 1.0, 0.0, 0.0), (0.0, 0.0, 4000.0))])  # fmt: skip
def test_image_to_field_is_ssl_visions(f, cx, cy, k, q, t):
    cam = SSLCamera(f, (cx, cy), k, q, t, (int(2 * cx), int(2 * cy)))
    px = np.array([[u, v] for u in np.linspace(0, 2 * cx, 7) for v in np.linspace(0, 2 * cy, 5)])
    for z in (0.0, 150.0):
        got = cam.image_to_field(px, z)
        want = np.array([ssl_image2field_reference(p, z, f, cx, cy, k, q, t) for p in px])
        ok = np.isfinite(got).all(1)
        np.testing.assert_allclose(got[ok], want[ok], atol=1e-6)
        assert ok.sum() >= len(px) // 2


def test_the_cubic_inverts_the_distortion_both_ways():
    """Cardano's root (ssl-vision) and camplan's r_d agree for k > 0; for k < 0 ssl-vision
    skips it in field to image, camplan inverts it so that a pixel maps back to itself."""
    ru = np.linspace(0.0, 1.5, 61)
    for k in (0.01, 0.28, 1.0, 2.0):
        np.testing.assert_allclose(distort(ru, k), ssl_radial_distortion_reference(ru, k),
                                   atol=1e-12)  # fmt: skip
        np.testing.assert_allclose(distort(ru, k) * (1 + k * distort(ru, k) ** 2), ru, atol=1e-12)
    rd = distort(ru[:30], -0.08)
    np.testing.assert_allclose(rd * (1 - 0.08 * rd**2), ru[:30], atol=1e-12)
    cam = SSLCamera(900.0, (640.0, 512.0), -0.08, (0.0, 1.0, 0.0, 0.0), (0.0, 0.0, 4000.0),
                    (1280, 1024))  # fmt: skip
    px = np.array([[100.0, 80.0], [1200.0, 1000.0], [640.0, 512.0]])
    back = cam.field_to_image(cam.image_to_field(px, 0.0))
    np.testing.assert_allclose(back, px, atol=1e-6)


def test_the_default_rotation_and_position():
    """ssl-vision's default q (0.7, -0.7, 0, 0), normalised: camera x = -field y, camera y
    = -field x, looking down; it hangs at (1250, 0, 3500)."""
    R = rotation((0.7, -0.7, 0.0, 0.0))
    np.testing.assert_allclose(R, [[0, -1, 0], [-1, 0, 0], [0, 0, -1]], atol=1e-12)
    np.testing.assert_allclose(R, ssl_rotation_reference((0.7, -0.7, 0.0, 0.0)), atol=1e-12)
    cam = SSLCamera(500.0, (390.0, 290.0), 0.0, (0.7, -0.7, 0.0, 0.0), (0.0, 1250.0, 3500.0))
    np.testing.assert_allclose(cam.position, [1250.0, 0.0, 3500.0], atol=1e-9)
    assert cam.never_calibrated
    with pytest.raises(ParameterError, match="has no direction"):
        rotation((0.0, 0.0, 0.0, 0.0))


@pytest.mark.parametrize("o", [Orientation(), Orientation(0, 90, 0), Orientation(20, -35, 0),
                               Orientation(-12, 170, 8), Orientation(5, 45, -25)])  # fmt: skip
def test_camplan_camera_to_ssl_vision_and_back(o):
    lens = lens_by_name(F5)
    c = np.array([1200.0, -800.0, 5500.0])
    m = from_camplan(c, o, lens, lens.distortion)
    np.testing.assert_allclose(m.position, c, atol=1e-9)
    assert m.principal_point == (lens.resolution[0] / 2, lens.resolution[1] / 2)
    pos, back = to_camplan(m)
    np.testing.assert_allclose(pos, c, atol=1e-9)
    U1, _, A1 = o.axes()
    U2, _, A2 = back.axes()
    np.testing.assert_allclose(U2, U1, atol=1e-9)
    np.testing.assert_allclose(A2, A1, atol=1e-9)
    # the optical axis through the principal point; the image's width along U
    aim = c + A1 * 3000.0
    np.testing.assert_allclose(m.field_to_image(aim[None])[0], m.principal_point, atol=1e-6)
    right = m.field_to_image((aim + U1 * 100.0)[None])[0]
    assert right[0] > m.principal_point[0] and abs(right[1] - m.principal_point[1]) < 1e-6


def test_focal_length_is_the_lens_fov():
    lens = Lens(90.0, 2 * math.degrees(math.atan(0.75)), (1600, 1200))
    m = from_camplan([0, 0, 4000], Orientation(), lens)
    assert m.focal_length == pytest.approx(800.0)  # (1600 / 2) / tan(45)


# -- ids and tiles -------------------------------------------------------------------------
@pytest.mark.parametrize("n, grid", [(1, (1, 1)), (2, (2, 1)), (4, (2, 2)), (6, (3, 2)),
                                     (8, (4, 2))])  # fmt: skip
def test_tiles_of_every_supported_count(n, grid):
    L, W = 12000.0, 9000.0
    nx, ny = grid
    ts = tiles(n, L, W)
    assert [t.camera_id for t in ts] == list(range(n))
    for i, t in enumerate(ts):
        xi, yi = i // ny, i % ny
        x1, y1 = -L / 2 + xi * L / nx, -W / 2 + yi * W / ny
        assert t.rect == pytest.approx([x1, y1, x1 + L / nx, y1 + W / ny])
        x1, y1, x2, y2 = t.rect
        assert t.corners == [(x1, y1), (x1, y2), (x2, y2), (x2, y1)]
    # the tiles cover the field once
    assert sum((t.x2 - t.x1) * (t.y2 - t.y1) for t in ts) == pytest.approx(L * W)


def test_the_league_numbering_in_words():
    two, four = tiles(2, 9000, 6000), tiles(4, 9000, 6000)
    assert two[0].rect == [-4500, -3000, 0, 3000] and two[1].rect == [0, -3000, 4500, 3000]
    assert [(t.x1 < 0, t.y1 < 0) for t in four] == [(True, True), (True, False), (False, True),
                                                    (False, False)]  # fmt: skip


@pytest.mark.parametrize("n", [3, 5, 7, 9])
def test_other_counts_have_no_tiles_and_say_so_once(n):
    assert tiles(n, 9000, 6000) == []
    lens = lens_by_name(F5)
    xs = np.linspace(-3000, 3000, n)
    lay = layout_of("ssl-div-b", [[x, 0, 6000] for x in xs], lens)
    d = lay.to_dict()
    assert all(c["ssl_vision_id"] is None for c in d["cameras"])
    assert d["calibration"] == [] and d["seams"] == []
    assert d["ssl_vision"]["note"].count("ssl-vision splits a field among 1, 2, 4, 6, 8") == 1
    code, _, err = run_calibration(lay)
    assert code == 2 and err.count("\n") == 1 and f"a plan of {n} has no ssl-vision ids" in err


def test_ids_follow_where_the_cameras_look():
    """Cameras listed in any order get the id of the tile they see most of."""
    lens = lens_by_name(F5)
    centres = {0: (-3000, -2250), 1: (-3000, 2250), 2: (3000, -2250), 3: (3000, 2250)}
    order = [2, 0, 3, 1]
    lay = layout_of("ssl-div-a", [[*centres[i], 6000] for i in order], lens)
    assert list(lay.ssl_vision.ids) == order
    d = lay.to_dict()
    assert [c["ssl_vision_id"] for c in d["cameras"]] == order
    # eight cameras, shuffled
    L, W = 12000, 9000
    cs = [(-L / 2 + (i // 2 + 0.5) * L / 4, -W / 2 + (i % 2 + 0.5) * W / 2) for i in range(8)]
    perm = [5, 2, 7, 0, 3, 6, 1, 4]
    lay8 = layout_of("ssl-div-a", [[*cs[i], 6000] for i in perm], lens)
    assert list(lay8.ssl_vision.ids) == perm


def test_assign_prefers_the_least_seen_tile_seen_most():
    seen = np.array([[0.9, 0.8], [0.85, 0.1]])  # greedy would give camera 0 tile 0
    assert assign(seen) == [1, 0]


# -- feasibility ----------------------------------------------------------------------------
def test_a_camera_over_a_quadrant_at_6_m_is_ok():
    lens = lens_by_name(F5)
    lay = layout_of("ssl-div-a", [[-3000, -2250, 6000], [-3000, 2250, 6000],
                                  [3000, -2250, 6000], [3000, 2250, 6000]], lens)  # fmt: skip
    for f in lay.ssl_vision.feasibility:
        assert f.verdict == "ok", f.why
        assert f.control_points_in_view == 4
        assert f.intersections >= cal.MIN_INTERSECTIONS
        names = {ln["name"] for ln in f.lines if ln["usable"]}
        assert {"HalfwayLine", "CenterLine"} <= names
    d = lay.to_dict()["calibration"][0]
    assert {"ssl_vision_id", "tile", "control_points_in_view", "lines", "intersections",
            "verdict", "why"} <= set(d)  # fmt: skip
    assert d["tile"] == [-6000.0, -4500.0, 0.0, 0.0]


def test_a_camera_1_8_m_above_a_corner_of_its_tile_is_not_ok():
    lens = lens_by_name(F5)
    cams = [[-6000, -4500, 1800], [-3000, 2250, 6000], [3000, -2250, 6000], [3000, 2250, 6000]]
    lay = layout_of("ssl-div-a", cams, lens)
    f = lay.ssl_vision.feasibility[0]
    assert lay.ssl_vision.ids[0] == 0
    assert f.verdict != "ok"
    assert f.control_points_in_view < 4
    assert "corners are in the image" in f.why or f.verdict == "fails"


def test_line_samples_are_ssl_visions():
    """N = floor(len / 150 - 1) samples, the ends left out, at 1 - i / (N + 1)."""
    line = cal.Line("x", (0.0, 0.0), (1000.0, 0.0))
    s = cal.line_samples(line)
    n = math.floor(1000 / 150 - 1)
    assert len(s) == n
    want = [(1 - (1 - i / (n + 1))) * 1000.0 for i in range(1, n + 1)]
    np.testing.assert_allclose(sorted(s[:, 0]), sorted(want))


# -- seams -----------------------------------------------------------------------------------
def _two(height, tan_y=0.75):
    # Division B, two cameras straight down over the halves' centres; the view 90 degrees
    # along x (tan 1) and 2 atan(tan_y) along y: f = 800 px on 1600 x 1600 tan_y
    lens = Lens(90.0, 2 * math.degrees(math.atan(tan_y)), (1600, round(1600 * tan_y)))
    return layout_of("ssl-div-b", [[-2250, 0, height], [2250, 0, height]], lens)


def test_a_two_camera_seam_worked_by_hand():
    """At robot-top height (150 mm) each view reaches (h - 150) tan 45 from its camera:
    past the halfway line by (h - 150) - 2250 each; a ball (21.5 mm) on the halfway line
    is nearest the views' y edges at its ends (y = +-3000): (h - 21.5) 0.75 - 3000; a
    ball at (0, 3000), 3750 mm from each camera, moves 3750 * 50 / (h - 21.5) when one
    height is 50 mm off."""
    for h, ok in ((4500.0, True), (4200.0, False)):
        s = _two(h).ssl_vision.seams
        assert len(s) == 1
        s = s[0]
        assert (s.a, s.b) == (0, 1) and s.edge == (0.0, -3000.0, 0.0, 3000.0)
        assert s.min_overlap_mm == pytest.approx(2 * ((h - 150) - 2250), abs=0.5)
        assert s.ball_margin_mm == pytest.approx((h - 21.5) * 0.75 - 3000, abs=0.5)
        assert s.ball_margin_ok is ok
        assert s.jump_mm == pytest.approx(3750 * 50 / (h - 21.5), abs=0.05)
    d = _two(4500.0).to_dict()["seams"][0]
    assert d["cameras"] == [0, 1] and d["min_overlap_mm"] == pytest.approx(4200, abs=0.5)
    assert d["ball_margin_ok"] is True


def test_a_seam_with_a_gap_is_negative_and_min_seam_says_so(tmp_path):
    lay = _two(2300.0, 1.8)  # (2300 - 150) - 2250 = -100 each side: a 200 mm gap
    s = lay.ssl_vision.seams[0]
    assert s.min_overlap_mm == pytest.approx(-200, abs=0.5)
    # where the edge runs out of both views (their y reach 2150 * 0.75 < 3000), nothing
    # of either side is seen: the least is -2 x SEAM_REACH_MM
    assert _two(2300.0).ssl_vision.seams[0].min_overlap_mm == -2 * cal.SEAM_REACH_MM
    said = lay.ssl_vision.not_met(min_seam=0.0)
    assert said[0].startswith("SEAM NOT MET: ssl-vision cameras 0 and 1 overlap -200")


# -- the settings file ------------------------------------------------------------------------
def run_calibration(lay, *extra, tmp=None):
    import tempfile
    from pathlib import Path

    d = Path(tmp or tempfile.mkdtemp())
    plan = d / "plan.json"
    lay.save(plan)
    return run("calibration", plan, *extra)


def _quadrants(lens=None, **kw):
    lens = lens or lens_by_name(F5)
    return layout_of("ssl-div-a", [[-3000, 2250, 6000], [-3000, -2250, 6000],
                                   [3000, -2250, 6000], [3000, 2250, 6000]], lens,
                     [Orientation(3, 10, -2), Orientation(), Orientation(0, 90, 0),
                      Orientation(-4, 180, 0)])  # fmt: skip


def _var(node, name):
    for c in node.findall("Var"):
        if c.get("name") == name:
            return c
    raise AssertionError(f"no Var {name!r} under {node.get('name')}")


def test_the_settings_file_read_by_a_plain_xml_parser(tmp_path):
    lay = _quadrants()
    out = tmp_path / "robocup-ssl.xml"
    code, text, err = run_calibration(lay, "--out", out, tmp=tmp_path)
    assert code == 0, err
    raw = out.read_text()
    assert raw.startswith('<?xml version="1.0" encoding="utf-8"?>\n<VarXML>\n\t<Var name="Global"')
    root = ET.parse(out).getroot()
    assert root.tag == "VarXML"
    fc = _var(_var(root, "Global"), "Field Configuration")
    assert float(_var(fc, "Field Length").text) == 12000.0
    assert float(_var(fc, "Field Width").text) == 9000.0
    assert int(_var(fc, "Total Number of Cameras").text) == 4
    threads = [v.get("name") for v in root.findall("Var")][1:]
    assert threads == ["Thread 0", "Thread 1", "Thread 2", "Thread 3"]
    ids = lay.ssl_vision.ids
    ts = tiles(4, 12000, 9000)
    for sid in range(4):
        th = _var(root, f"Thread {sid}")
        cc = _var(th, "Camera Calibrator")
        cp = _var(cc, "Camera Parameters")
        names = [v.get("name") for v in cp.findall("Var")]
        assert names == ["focal length", "principal point x", "principal point y", "distortion",
                         "q0", "q1", "q2", "q3", "tx", "ty", "tz"]  # fmt: skip
        assert all(v.get("type") == "double" for v in cp.findall("Var"))
        assert _var(cp, "tz").get("minval") == "0.000000"
        assert _var(cp, "tz").get("maxval") == "6500.000000"
        vals = {n: float(_var(cp, n).text) for n in names}
        # the camera whose id this is: its exact model
        ci = list(ids).index(sid)
        c, o = lay.cameras[ci], lay.optics[ci]
        m = from_camplan(c, o.orientation, o.lens, o.lens.distortion)
        assert vals["focal length"] == pytest.approx(m.focal_length, abs=1e-6)
        assert vals["distortion"] == pytest.approx(o.lens.distortion, abs=1e-6)
        assert [vals["tx"], vals["ty"], vals["tz"]] == pytest.approx(list(m.t), abs=1e-6)
        # position from the file's own numbers, by ssl-vision's equations
        q = [vals[k] for k in ("q0", "q1", "q2", "q3")]
        t = [vals["tx"], vals["ty"], vals["tz"]]
        R = ssl_rotation_reference(q)
        np.testing.assert_allclose(-R.T @ np.array(t), c, atol=0.05)
        calp = _var(cc, "Calibration Parameters")
        assert int(_var(calp, "camera index").text) == sid
        assert int(_var(calp, "Image width").text) == o.lens.resolution[0]
        assert int(_var(calp, "Image height").text) == o.lens.resolution[1]
        for j, corner in enumerate(ts[sid].corners):
            p = _var(calp, f"Control Point {j}")
            assert _var(p, f"Control point {j} name").text.strip() == f"CP {j}"
            fx, fy = (float(_var(p, f"Control point {j} field {a}").text) for a in "xy")
            assert (fx, fy) == corner
            u, v = (float(_var(p, f"Control point {j} image {a}").text) for a in "xy")
            want = ssl_field2image_reference([fx, fy, 0.0], vals["focal length"],
                                             vals["principal point x"], vals["principal point y"],
                                             vals["distortion"], q, t)  # fmt: skip
            # ssl-vision skips k <= 0 in field to image; the file has where the corner is
            # through the lens (k = -0.0045 moves it by at most a few pixels)
            assert np.hypot(u - want[0], v - want[1]) < 5.0
    assert "wrote" in text and "Thread 0 (camera" in text


def test_export_then_import_gives_the_cameras_back(tmp_path):
    lay = _quadrants()
    out = tmp_path / "robocup-ssl.xml"
    assert run_calibration(lay, "--out", out, tmp=tmp_path)[0] == 0
    code, text, err = run("evaluate", "--cameras-from-ssl-vision", out, "--json")
    assert code == 0, err
    d = json.loads(text)
    by_sid = {c["ssl_vision_id"]: c for c in d["cameras"]}
    for c, o, sid in zip(lay.cameras, lay.optics, lay.ssl_vision.ids):
        got = by_sid[sid]
        assert got["id"] == sid  # the venue's camera is its ssl-vision id
        assert [got["x"], got["y"], got["z"]] == pytest.approx(list(c), abs=1.0)
        back = Orientation.from_dict(got["orientation"])
        U1, _, A1 = o.orientation.axes()
        U2, _, A2 = back.axes()
        assert math.degrees(math.acos(min(1.0, float(A1 @ A2)))) < 0.01
        assert math.degrees(math.acos(min(1.0, float(U1 @ U2)))) < 0.01
        assert got["lens"]["resolution"] == list(o.lens.resolution)
        assert got["lens"]["distortion"] == pytest.approx(o.lens.distortion)
    assert d["field"]["length"] == 12000 and d["field"]["width"] == 9000
    assert [c["verdict"] for c in d["calibration"]] == ["ok"] * 4
    # the same with the preset: the field is the preset's
    code, text, err = run("evaluate", "--cameras-from-ssl-vision", out, "--preset", "ssl-div-a",
                          "--json")  # fmt: skip
    assert code == 0 and json.loads(text)["field"]["name"] == "ssl-div-a"


def test_calibration_refuses_what_ssl_vision_cannot_take(tmp_path):
    lens = lens_by_name(F5)
    # a camera without a lens
    lay = layout_of("ssl-div-b", [[-2250, 0, 6000], [2250, 0, 6000]], None)
    code, _, err = run_calibration(lay, "--out", tmp_path / "x.xml")
    assert code == 2 and "has no lens" in err and err.count("\n") == 1
    assert not (tmp_path / "x.xml").exists()
    # tz beyond ssl-vision's 6500 mm
    lay = layout_of("ssl-div-b", [[-2250, 0, 7000], [2250, 0, 6000]], lens)
    code, _, err = run_calibration(lay, "--out", tmp_path / "y.xml")
    assert code == 2 and "tz 7000 mm" in err and "0 to 6500" in err
    assert not (tmp_path / "y.xml").exists()


def test_calibration_json_and_control_points(tmp_path):
    lay = _quadrants()
    code, text, err = run_calibration(lay, "--json", tmp=tmp_path)
    assert code == 0, err
    d = json.loads(text)
    assert [c["ssl_vision_id"] for c in d["cameras"]] == [0, 1, 2, 3]
    for c in d["cameras"]:
        assert len(c["control_points"]) == 4 and all(p["in_image"] for p in c["control_points"])
    assert len(d["seams"]) == 4 and len(d["calibration"]) == 4


# -- reading settings files in the shapes the venues hold -------------------------------------
def varxml(tree, comma=False):
    """VarTypes XML as ssl-vision writes it (tabs, each value on its own line, %lf), from
    nested (name, type, value-or-children) tuples; ``comma``: a German locale's numbers."""
    lines = ['<?xml version="1.0" encoding="utf-8"?>', "<VarXML>"]

    def num(v):
        s = f"{v:f}" if isinstance(v, float) else str(v)  # C's %lf
        return s.replace(".", ",") if comma else s

    def emit(node, depth):
        name, kind, value = node
        tab = "\t" * depth
        if kind == "list":
            lines.append(f'{tab}<Var name="{name}" type="list">')
            for c in value:
                emit(c, depth + 1)
        else:
            attrs = ' minval="" maxval=""' if kind in ("double", "int") else ""
            lines.append(f'{tab}<Var name="{name}" type="{kind}"{attrs}>')
            lines.append(f"{tab}\t{num(value) if kind in ('double', 'int') else value}")
        lines.append(f"{tab}</Var>")

    for n in tree:
        emit(n, 1)
    lines.append("</VarXML>")
    return "\n".join(lines) + "\n"


def _thread(name, f, pp, k, q, t, index=None, image=(1920, 1080), calibrator=True):
    params = ("Camera Parameters", "list", [
        ("focal length", "double", float(f)), ("principal point x", "double", float(pp[0])),
        ("principal point y", "double", float(pp[1])), ("distortion", "double", float(k)),
        ("q0", "double", float(q[0])), ("q1", "double", float(q[1])),
        ("q2", "double", float(q[2])), ("q3", "double", float(q[3])),
        ("tx", "double", float(t[0])), ("ty", "double", float(t[1])),
        ("tz", "double", float(t[2]))])  # fmt: skip
    calp = ("Calibration Parameters", "list", [
        ("Control Point 0", "list", [("Control point 0 name", "string", "CP 0"),
                                     ("Control point 0 image x", "double", 50.0)]),
        ("camera index", "int", index if index is not None else int(name.split()[1])),
        ("Image width", "int", image[0]), ("Image height", "int", image[1])])  # fmt: skip
    kids = [("Global", "list", [("print stack timings", "bool", "false")]),
            ("Camera Calibrator", "list", [params, calp])] if calibrator else [
            ("Global", "list", [])]  # fmt: skip
    return (name, "list", kids)


def _field_config(L=9000.0, W=6000.0, total=4):
    return ("Global", "list", [("Field Configuration", "list", [
        ("Field Length", "double", L), ("Field Width", "double", W),
        ("Goal Width", "double", 1000.0), ("Penalty Area Depth", "double", 1000.0),
        ("Penalty Area Width", "double", 2000.0),
        ("Total Number of Cameras", "int", total)])])  # fmt: skip


def _real_camera(position, yaw_deg=0.0):
    """(q, t) of a camera at ``position`` looking straight down, its image's width turned
    by ``yaw_deg`` from field x, worked out by hand: R's rows are the camera's x (the
    width's direction), y (= z x x, the rows going down) and z (down) in the field."""
    a = math.radians(yaw_deg)
    x = np.array([math.cos(a), math.sin(a), 0.0])
    z = np.array([0.0, 0.0, -1.0])
    R = np.vstack([x, np.cross(z, x), z])
    # the quaternion of R (a turn of 180 degrees about an axis in the floor's plane)
    w = 0.0
    ax = np.array([math.cos(a / 2), math.sin(a / 2), 0.0])  # R = 2 n n^T - I
    np.testing.assert_allclose(2 * np.outer(ax, ax) - np.eye(3), R, atol=1e-12)
    q = (*ax, w)
    t = -R @ np.asarray(position, float)
    return q, t


def test_read_a_german_locale_file_of_camera_i_lists(tmp_path):
    q0, t0 = _real_camera((-2250.0, -1500.0, 4000.0))
    q1, t1 = _real_camera((2250.0, 1500.0, 4000.0), 90.0)
    tree = [_field_config(),
            _thread("Camera 0", 1100.5, (960.0, 540.0), 0.05, q0, t0),
            _thread("Camera 3", 1100.5, (960.0, 540.0), 0.05, q1, t1),
            # never calibrated: ssl-vision's defaults
            _thread("Camera 1", 500.0, (390.0, 290.0), 0.0, (0.7, -0.7, 0.0, 0.0),
                    (0.0, 1250.0, 3500.0)),
            # never connected: defaults, a zero rotation, no image size
            _thread("Camera 2", 500.0, (390.0, 290.0), 0.0, (0.0, 0.0, 0.0, 0.0),
                    (0.0, 1250.0, 3500.0), image=(0, 0))]  # fmt: skip
    path = tmp_path / "robocup-ssl.xml"
    path.write_text(varxml(tree, comma=True))
    assert "1100,500000" in path.read_text()
    s = sslxml.read_settings(path)
    assert s.field is not None and (s.field.length, s.field.width) == (9000.0, 6000.0)
    assert s.cameras_total == 4
    assert sorted(s.raw) == [0, 1, 2, 3]
    assert s.raw[0].focal_length == pytest.approx(1100.5)
    assert s.raw[1].is_default and s.raw[2].is_default
    assert [c.never_connected for c in s.cameras] == [False, False, False, True]
    code, text, err = run("evaluate", "--cameras-from-ssl-vision", path, "--json")
    assert code == 3 and "COVERAGE NOT MET" in err  # two cameras of four: said, exit 3
    d = json.loads(text)
    assert [c["id"] for c in d["cameras"]] == [0, 3]
    np.testing.assert_allclose([[c["x"], c["y"], c["z"]] for c in d["cameras"]],
                               [[-2250, -1500, 4000], [2250, 1500, 4000]], atol=1e-3)  # fmt: skip
    assert [c["orientation"]["yaw"] for c in d["cameras"]] == pytest.approx([0.0, 90.0])
    assert [c["uncalibrated"] for c in d["cameras"]] == [False, False]
    assert "camera 1: ssl-vision's default calibration" in err
    assert "Camera 2 (line" in err and "never connected" in err
    # the ssl-vision ids are the file's, the tiles of its 4 cameras
    assert [c["ssl_vision_id"] for c in d["cameras"]] == [0, 3]
    assert d["calibration"][0]["tile"] == [-4500.0, -3000.0, 0.0, 0.0]
    # --uncalibrated scores them where the defaults place them, flagged
    code, text, err = run("evaluate", "--cameras-from-ssl-vision", path, "--json",
                          "--uncalibrated")  # fmt: skip
    assert code in (0, 3), err
    d = json.loads(text)
    flags = {c["id"]: c["uncalibrated"] for c in d["cameras"]}
    assert flags == {0: False, 1: True, 2: True, 3: False}
    by = {c["id"]: c for c in d["cameras"]}
    assert [by[1]["x"], by[1]["y"], by[1]["z"]] == pytest.approx([1250.0, 0.0, 3500.0], abs=1e-6)


def test_a_zero_rotation_that_moved_is_left_out_named(tmp_path):
    q0, t0 = _real_camera((0.0, 0.0, 4500.0))
    tree = [_field_config(total=2),
            _thread("Thread 0", 1000.0, (960.0, 540.0), 0.0, q0, t0),
            _thread("Thread 1", 1000.0, (960.0, 540.0), 0.0, (0.0, 0.0, 0.0, 0.0),
                    (10.0, 20.0, 4000.0))]  # fmt: skip
    path = tmp_path / "s.xml"
    path.write_text(varxml(tree))
    code, text, err = run("evaluate", "--cameras-from-ssl-vision", path)
    assert code == 3 and "COVERAGE NOT MET" in err, err
    assert "Thread 1 (line" in err and "rotation q0..q3 is zero" in err


def test_settings_xml_points_to_robocup_ssl_xml(tmp_path):
    q0, t0 = _real_camera((0.0, 0.0, 4500.0))
    one = _thread("Thread 0", 1000.0, (960.0, 540.0), 0.0, q0, t0)
    (tmp_path / "robocup-ssl.xml").write_text(varxml([_field_config(total=1), one]))
    (tmp_path / "settings.xml").write_text(
        '<?xml version="1.0" encoding="utf-8"?>\n<VarXML>\n\t<Var name="Vision System" '
        'type="list">\n\t\t<Var name="Save Settings" type="trigger">\n\t\t</Var>\n\t\t<Var '
        'name="RoboCup SSL Multi-Cam" type="external" filename="robocup-ssl.xml">\n\t\t</Var>'
        "\n\t</Var>\n</VarXML>\n"
    )
    s = sslxml.read_settings(tmp_path / "settings.xml")
    assert sorted(s.raw) == [0] and "read from there" in s.warnings[0]


@pytest.mark.parametrize("text, words", [
    ("<VarXML><Var name='Thread 0' type='list'>", "not well-formed XML at line 1"),
    ("<html><body>hello</body></html>", "the root element is <html>, not <VarXML>"),
    ("<VarXML><Var name='Global' type='list'></Var></VarXML>", "no <Var name=\"Thread i\">"),
    ("", "not well-formed XML"),
    (b"\xff\xfe\x00garbage", "not well-formed XML"),
])  # fmt: skip
def test_damaged_or_foreign_files_get_one_line(tmp_path, text, words):
    path = tmp_path / "bad.xml"
    (path.write_bytes if isinstance(text, bytes) else path.write_text)(text)
    with pytest.raises(FileFormatError, match=words) as e:
        sslxml.read_settings(path)
    assert str(path) in str(e.value) and "\n" not in str(e.value)
    code, _, err = run("evaluate", "--cameras-from-ssl-vision", path)
    assert code == 2 and err.count("\n") == 1 and str(path) in err


def test_a_value_missing_or_not_a_number_is_named_by_element_and_line(tmp_path):
    q0, t0 = _real_camera((0.0, 0.0, 4500.0))
    good = varxml([_field_config(total=1), _thread("Thread 0", 1000.0, (960.0, 540.0), 0.0,
                                                    q0, t0)])  # fmt: skip
    path = tmp_path / "s.xml"
    path.write_text(good.replace("4500.000000", "viertausend"))
    want = (
        r"line \d+, <Var name=\"tz\"> \(Thread 0 > Camera Calibrator > Camera "
        r"Parameters > tz\): 'viertausend' is not a number"
    )
    with pytest.raises(FileFormatError, match=want):
        sslxml.read_settings(path)
    lines = good.splitlines()
    i = next(k for k, ln in enumerate(lines) if 'name="q2"' in ln)
    path.write_text("\n".join(lines[:i] + lines[i + 3 :]))
    with pytest.raises(FileFormatError, match=r"Camera Parameters\): no \"q2\" value"):
        sslxml.read_settings(path)


def test_two_threads_with_one_camera_index_are_refused(tmp_path):
    q0, t0 = _real_camera((0.0, 0.0, 4500.0))
    path = tmp_path / "s.xml"
    path.write_text(varxml([_field_config(total=2),
                            _thread("Thread 0", 1000.0, (960.0, 540.0), 0.0, q0, t0, index=1),
                            _thread("Thread 1", 1000.0, (960.0, 540.0), 0.0, q0, t0)]))  # fmt: skip
    with pytest.raises(FileFormatError, match="both have camera index 1"):
        sslxml.read_settings(path)


# -- the crew's sheet and CSV ------------------------------------------------------------------
def test_the_sheet_and_csv_say_what_ssl_vision_needs(qapp, tmp_path):
    import csv

    from camplan.gui.crew_sheet import export_crew_sheet
    from tests.test_sheet import pdf_text

    lay = _quadrants()
    sv = lay.ssl_vision
    path = tmp_path / "sheet.pdf"
    export_crew_sheet(lay, path, "ssl-vision")
    text = " ".join(pdf_text(path))
    for sid, f in zip(sv.ids, sv.feasibility):
        x1, y1, x2, y2 = f.tile
        assert (
            f"ssl-vision Thread {sid} (camera id {sid}), calibrated on its tile x "
            f"{x1:g}..{x2:g}, y {y1:g}..{y2:g} mm"
        ) in text
    assert f"type in tz = {sv.tz[1]:.0f} mm (its height above the floor: measure it)" in text
    # a tilted camera's tz is not its height, and the sheet says so
    tilted = [k for k, o in enumerate(lay.optics) if o.orientation.pitch or o.orientation.roll]
    assert tilted and f"type in tz = {sv.tz[tilted[0]]:.0f} mm (not its height" in text
    assert text.count("calibration ok;") == 4
    for s in sv.seams:
        assert f"Seam {s.a}|{s.b}: overlap {s.min_overlap_mm:.0f} mm at robot-top height" in text
        tol = 10 * 50 / s.jump_mm
        assert f"measure to +-{tol:.0f} mm for under 10 mm" in text
        assert f"seam {s.a}|{s.b}: {s.min_overlap_mm:.0f} mm" in text  # drawn on the plan
    rows = list(csv.reader(io.StringIO(lay.to_csv())))
    col = rows[0].index("ssl_vision_id")
    assert [int(r[col]) for r in rows[1:]] == list(sv.ids)
    assert [float(r[col + 1]) for r in rows[1:]] == pytest.approx(list(sv.tz), abs=0.05)
    assert [r[col + 2] for r in rows[1:]] == ["ok"] * 4


def test_a_required_calibration_missed_is_not_met_everywhere(tmp_path):
    lens = lens_by_name(F5)
    cams = [[-6000, -4500, 1800], [-3000, 2250, 6000], [3000, -2250, 6000], [3000, 2250, 6000]]
    sc = Scenario.of_venue("ssl-div-a")
    lay = Layout(sc, np.array(cams, float), optics=[Optic(lens, Orientation())] * 4)
    lay = Layout.of(lay.plan.replace(require_calibration=True))
    assert lay.calibration_unmet and lay.calibration_unmet[0].startswith("CALIBRATION NOT MET")
    d = lay.to_dict()
    assert d["ssl_vision"]["met"] is False and d["ssl_vision"]["require_calibration"] is True
    code, _, err = run_calibration(lay, tmp=tmp_path)
    assert code == 3 and "CALIBRATION NOT MET: ssl-vision camera 0" in err
    plan = tmp_path / "plan.json"
    code, _, err = run("evaluate", plan)
    assert code == 3 and "CALIBRATION NOT MET" in err
    sheet = [s for s in __import__("camplan.core.io.crew", fromlist=["x"]).camera_sheets(lay)]
    assert sheet[0].ssl_warn and sheet[0].ssl_warn[0].startswith("NOT MET: Calibration")


def test_venue_ids_stay_with_the_cameras_through_edits(tmp_path):
    """A venue's cameras keep the ids ssl-vision gave them after a drag and a save; once
    the cameras are renumbered (one removed), the ids are assigned again."""
    q0, t0 = _real_camera((-2250.0, 1500.0, 4000.0))  # over tile 1 (-x, +y) ...
    q1, t1 = _real_camera((2250.0, -1500.0, 4000.0))
    tree = [_field_config(total=4),
            _thread("Thread 0", 1100.5, (960.0, 540.0), 0.0, q0, t0, index=2),  # ... but id 2
            _thread("Thread 1", 1100.5, (960.0, 540.0), 0.0, q1, t1, index=1)]  # fmt: skip
    path = tmp_path / "s.xml"
    path.write_text(varxml(tree))
    from camplan.core import usecases

    lay, notes, warns = usecases.settings_layout(path)
    assert lay.ids == [1, 2] and list(lay.ssl_vision.ids) == [1, 2]
    # its tile is ssl-vision's tile 2 (+x, -y) whatever it sees
    assert lay.ssl_vision.feasibility[1].tile == [0.0, -3000.0, 4500.0, 0.0]
    moved = Layout.of(lay.plan.replace(cameras=lay.cameras + [100.0, 0.0, 0.0]))
    assert list(moved.ssl_vision.ids) == [1, 2]
    lay.save(tmp_path / "v.json")
    back = Layout.load(tmp_path / "v.json")
    assert list(back.ssl_vision.ids) == [1, 2] and back.plan.ssl_vision_total == 4
    one = Layout.of(lay.plan.replace(cameras=lay.cameras[:1]))
    assert one.plan.ssl_vision_known == ()


def test_into_the_venues_own_settings_keeps_the_rest(tmp_path):
    """--into: the plan's cameras written into the venue's file (its ``Camera i`` lists,
    a decimal comma), what else it holds kept; read back, the plan's cameras."""
    q0, t0 = _real_camera((0.0, 0.0, 4500.0))
    venue = [_field_config(L=12000.0, W=9000.0, total=4)]
    for i in range(4):
        th = _thread(f"Camera {i}", 1000.0, (960.0, 540.0), 0.0, q0, t0)
        th[2].append(("Color Threshold", "list", [("LUT size", "int", 7 + i)]))
        venue.append(th)
    base = tmp_path / "venue.xml"
    base.write_text(varxml(venue, comma=True))
    lay = _quadrants()
    out = tmp_path / "robocup-ssl.xml"
    code, _, err = run_calibration(lay, "--out", out, "--into", base, tmp=tmp_path)
    assert code == 0, err
    root = ET.parse(out).getroot()
    names = [v.get("name") for v in root.findall("Var")]
    assert names == ["Global", "Camera 0", "Camera 1", "Camera 2", "Camera 3"]
    for i in range(4):
        th = _var(root, f"Camera {i}")
        assert int(_var(_var(th, "Color Threshold"), "LUT size").text) == 7 + i
        assert _var(th, "Global") is not None
    s = sslxml.read_settings(out)
    sv = lay.ssl_vision
    for c, sid in zip(lay.cameras, sv.ids):
        cal = s.raw[sid]
        np.testing.assert_allclose(-rotation(cal.q).T @ np.array(cal.t), c, atol=0.05)
    assert (s.field.length, s.field.width) == (12000.0, 9000.0)
    # --into alone, or a base that is no settings file: one line, nothing written
    code, _, err = run_calibration(lay, "--into", base, tmp=tmp_path)
    assert code == 2 and "--into VENUE.xml goes with --out" in err
    junk = tmp_path / "junk.xml"
    junk.write_text("<html/>")
    code, _, err = run_calibration(lay, "--out", tmp_path / "n.xml", "--into", junk, tmp=tmp_path)
    assert code == 2 and "not <VarXML>" in err and not (tmp_path / "n.xml").exists()
