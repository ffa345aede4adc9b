"""The league's logs as the archives hold them, read right.

Every log here is written by tests/logcorpus.py, byte by byte from the published message
definitions (its own protobuf encoder and framing, not camplan's): the legacy 2010
stream alone, the 2014 stream alone, both (the logs of 2014-2017: every frame twice),
tracker packets (2020+), the index message of 2021 at the end, a referee that never
leaves a timeout or a halt, four camera ids of which two were never calibrated, tilted
cameras, the field of 2016 (9000 x 6000) and of today's Division A (12000 x 9000).
All simulated; the truth is what the corpus wrote.
"""

import json
import math

import numpy as np
import pytest

from camplan.core import Scenario
from camplan.core.logs.occupancy import distribution_steps
from camplan.core.logs.options import OccupancyOptions
from camplan.core.logs.venue import (
    CameraCalibration,
    field_from_geometry,
    orientation_of,
    scan_geometry,
    view_of,
)
from camplan.core.model.camera import footprint
from camplan.core.solver import run as run_steps
from tests import logcorpus as lc
from tests.test_cli import run


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    """One log of every shape, by name."""
    d = tmp_path_factory.mktemp("corpus")
    larc = lc.larc_like_cameras()
    div_a = lc.two_cameras_over(lc.FIELD_DIV_A, 6000.0, image=(2448, 2048), send_image=True)
    shapes = {
        "2010": lc.CorpusLog(streams=("2010",)),
        "2014": lc.CorpusLog(streams=("2014",)),
        "both": lc.CorpusLog(streams=("2010", "2014")),
        "larc": lc.CorpusLog(streams=("2010", "2014"), cameras=larc, referee="timeout"),
        "halt": lc.CorpusLog(referee="halt"),
        "div-a": lc.CorpusLog(
            field_size=lc.FIELD_DIV_A, cameras=div_a, tracker=True, index=True, robots_per_team=11
        ),  # fmt: skip
        "gz": lc.CorpusLog(streams=("2010", "2014"), gzip=True),
    }
    out = {}
    for name, log in shapes.items():
        path = d / (name + (".log.gz" if log.gzip else ".log"))
        log.write(path)
        out[name] = (str(path), log)
    return out


def _info(path):
    code, out, err = run("logs", "info", path, "--json")
    assert code == 0, err
    return json.loads(out)["files"][0], err


# -- 1. the legacy wrapper, its own geometry, each frame once ----------------------------------
@pytest.mark.parametrize("shape", ["2010", "2014", "both", "gz"])
def test_every_stream_gives_the_field_and_each_frame_once(corpus, shape):
    """A 2010 log's geometry is read with the 2010 field numbers (not the 2014 ones, which
    gave "10 x 9000 mm, boundary 425 mm"), and a two-stream log's frames count once."""
    path, log = corpus[shape]
    info, err = _info(path)
    assert info["warnings"] == [] and "warning" not in err
    assert {c["id"]: c["frames"] for c in info["cameras"]} == log.truth["frames"]
    g = info["field_geometry"]
    assert (g["field_length"], g["field_width"], g["boundary_width"]) == (9000, 6000, 250)
    assert (g["goal_width"], g["goal_depth"]) == (1000, 180)
    streams = info["vision_streams"]
    want = "vision-2010" if shape == "2010" else "vision-2014"
    assert set(streams["used"].values()) == {want}
    both = len(log.streams) == 2
    assert streams["duplicates"] == (sum(log.truth["frames"].values()) if both else 0)
    code, text, _ = run("logs", "info", path)
    assert f"camera 0: {log.truth['frames'][0]} frames ({want})" in text
    assert ("every frame came twice" in text) == both
    assert "field 9000 x 6000 mm, boundary 250 mm" in text


def test_the_legacy_defense_area_is_two_quarter_circles_and_a_stretch(corpus):
    """The 2010 field message's defense_radius 1000 and stretch 500 become a rounded
    defense area 1000 deep, 2500 wide; where both streams are there, the 2014 packet
    (which in 2016 carried no penalty area) is completed by the legacy one."""
    for shape in ("2010", "both"):
        f = field_from_geometry(scan_geometry(corpus[shape][0]).field_size)
        assert (f.length, f.width, f.margin_touch) == (9000, 6000, 250)
        assert (f.defense_depth, f.defense_width, f.defense_rounded) == (1000, 2500, True)
    f = field_from_geometry(scan_geometry(corpus["2014"][0]).field_size)
    assert f.defense_rounded is False  # the 2014 packet alone: camplan's default area


def test_the_streams_give_the_same_robot_counts(corpus):
    """The same game in either stream or both: the same robot samples, cell by cell
    (a doubled frame would not double a count, but it would move the sample times'
    choice of frame; the counts are equal only if the frames are the same)."""
    raster = Scenario.from_preset("ssl-div-b").raster
    counts = {}
    for shape in ("2010", "2014", "both"):
        res = run_steps(distribution_steps([corpus[shape][0]], raster, OccupancyOptions()))
        counts[shape] = res.distribution.counts
    assert counts["2014"].sum() > 100
    np.testing.assert_array_equal(counts["2010"], counts["2014"])
    np.testing.assert_array_equal(counts["both"], counts["2014"])


@pytest.mark.slow
def test_the_legacy_geometry_serves_evaluate_and_a_distribution_of_its_field(corpus, tmp_path):
    """The 2010 log's legacy geometry serves evaluate --cameras-from-log and distribution
    --preset from-log: its defense areas fit its field."""
    path = corpus["2010"][0]
    code, out, err = run("evaluate", "--cameras-from-log", path)
    assert code == 0, err
    assert "2 cameras, from log" in out
    npz = tmp_path / "d.npz"
    code, out, err = run("distribution", path, "--preset", "from-log", "--out", str(npz),
                         "--quiet")  # fmt: skip
    assert code == 0, err
    from camplan.core import Distribution

    d = Distribution.load(npz)
    assert (d.x_mm[0], d.x_mm[-1]) == (-4750, 4750)  # 9000 + 2 x 250, the log's own field


# -- 2. logs of every state ---------------------------------------------------------------------
@pytest.mark.parametrize("shape, state", [("larc", "TIMEOUT_YELLOW"), ("halt", "HALT")])
def test_a_log_with_no_running_time_says_so(corpus, shape, state, tmp_path):
    path, _ = corpus[shape]
    code, text, _ = run("logs", "info", path)
    assert f"no running game time: the referee says NORMAL_FIRST_HALF, {state}" in text
    assert "--all-time" in text
    code, out, err = run("distribution", path, "--preset", "ssl-div-b", "--out",
                         str(tmp_path / "d.npz"), "--quiet")  # fmt: skip
    assert code == 2 and err.count("\n") == 1
    assert f"NORMAL_FIRST_HALF, {state}" in err and "--all-time counts all of it" in err
    code, out, err = run("distribution", path, "--preset", "ssl-div-b", "--out",
                         str(tmp_path / "d.npz"), "--quiet", "--all-time")  # fmt: skip
    assert code == 0, err


@pytest.mark.slow
def test_a_replay_that_counts_nothing_has_no_share(corpus, tmp_path):
    """A replay with no sample counted says so instead of "ball lost 0.00 %", and
    --all-time counts every sample."""
    path, log = corpus["larc"]
    code, out, err = run("replay", "--venue", "--log", path, "--json", "--quiet")
    # two of four cameras (seen through their own distortion: 59.9 % with the old
    # conservative rectangle, whose edges were undistorted at their midpoints only)
    assert code == 3 and ": COVERAGE NOT MET: 60.4 %" in err, err
    row = json.loads(out)["layouts"][0]
    assert row["lost_share"] is None and row["counted_samples"] == 0
    assert "TIMEOUT_YELLOW" in row["not_counted_because"]
    code, text, _ = run("replay", "--venue", "--log", path, "--quiet")
    assert "no lost share: no sample counted" in text and "0.00 %" not in text
    code, out, err = run("replay", "--venue", "--log", path, "--json", "--quiet", "--all-time")
    doc = json.loads(out)
    row = doc["layouts"][0]
    assert doc["all_time"] is True
    # every sample time at which a camera saw the ball counts (none is inside a robot here)
    assert row["counted_samples"] > 0 and row["lost_share"] is not None
    seen = sum(log.truth["ball_detections"].values())
    assert row["counted_samples"] <= doc["samples"] and seen > 0


# -- 3. venue cameras as calibrated --------------------------------------------------------------
def test_a_hand_computed_calibration():
    """A camera at (1000, -500, 4000) tilted 20 degrees toward +x, its image's columns
    along +x. Its rotation is the half turn about (cos 10, 0, sin 10) (a straight-down
    camera, image columns along +x, is the half turn about x; tilting it by 20 degrees
    about y moves that axis by 10): q = (cos 10, 0, sin 10, 0), scalar last. By hand,
    R = [[cos 20, 0, sin 20], [0, -1, 0], [sin 20, 0, -cos 20]] and
    t = -R C = (-(939.69 + 1368.08), -500, -(342.02 - 3758.77)) = (-2307.77, -500, 3416.75)."""
    c10, s10 = math.cos(math.radians(10)), math.sin(math.radians(10))
    cal = CameraCalibration(7, 1000.0, (640.0, 512.0), 0.0, (c10, 0.0, s10, 0.0),
                            (-2307.77, -500.0, 3416.75), None, (1280, 1024))  # fmt: skip
    np.testing.assert_allclose(cal.rotation(),
                               [[0.93969, 0, 0.34202], [0, -1, 0], [0.34202, 0, -0.93969]],
                               atol=1e-5)  # fmt: skip
    np.testing.assert_allclose(cal.position(), (1000, -500, 4000), atol=0.02)
    orient, lens, source = view_of(cal)
    assert (orient.pitch, orient.yaw, orient.roll) == pytest.approx((20, 0, 0), abs=1e-6)
    # 1280 px at f 1000: 2 atan(0.64) = 65.24 degrees; 1024 px: 2 atan(0.512) = 54.225
    assert (lens.hfov_deg, lens.vfov_deg) == pytest.approx((65.2385, 54.2249), abs=1e-3)
    assert source == "log"


def test_the_default_calibration_is_named_and_left_out():
    """ssl-vision's default (f 500, q (0.7, -0.7, 0, 0), t (0, 1250, 3500)) looks straight
    down from (1250, 0, 3500), its columns along -y: by hand R = [[0, -1, 0], [-1, 0, 0],
    [0, 0, -1]] (the half turn about (1, -1, 0)), -R^T t = (1250, 0, 3500)."""
    cal = CameraCalibration(2, 500.0, (390.0, 290.0), 0.0, (0.7, -0.7, 0.0, 0.0),
                            (0.0, 1250.0, 3500.0))  # fmt: skip
    assert cal.is_default
    np.testing.assert_allclose(cal.rotation(), [[0, -1, 0], [-1, 0, 0], [0, 0, -1]], atol=1e-12)
    np.testing.assert_allclose(cal.position(), (1250, 0, 3500), atol=1e-9)
    orient, lens, source = view_of(cal)
    assert (orient.pitch, orient.yaw, orient.roll) == pytest.approx((0, -90, 0), abs=1e-9)
    assert source == "principal point" and lens.resolution == (780, 580)


def test_orientation_round_trips_camplans_own_axes():
    from camplan.core.model.camera import Orientation

    for p, y, r in [(0, 0, 0), (12, 35, -7), (-30, -170, 20), (5, 90, 40)]:
        u, v, a = Orientation(p, y, r).axes()
        back = orientation_of(u, v, a)
        assert (back.pitch, back.yaw, back.roll) == pytest.approx((p, y, r), abs=1e-9)


def _to_boundary(poly, pt) -> float:
    """The distance (mm) from pt to the polygon's edges."""
    best = math.inf
    for k in range(len(poly)):
        p1, p2 = np.asarray(poly[k]), np.asarray(poly[(k + 1) % len(poly)])
        d = p2 - p1
        t = min(1.0, max(0.0, float((np.asarray(pt) - p1) @ d / (d @ d))))
        best = min(best, float(np.hypot(*(p1 + t * d - pt))))
    return best


def _inside(poly, pt) -> bool:
    """Whether pt is inside the convex counter-clockwise polygon (0.5 mm on its edge
    counts as inside)."""
    for k in range(len(poly)):
        (x1, y1), (x2, y2) = poly[k], poly[(k + 1) % len(poly)]
        cross = (x2 - x1) * (pt[1] - y1) - (y2 - y1) * (pt[0] - x1)
        if cross < -0.5 * math.hypot(x2 - x1, y2 - y1):
            return False
    return True


@pytest.mark.parametrize("which", [0, 1])
def test_a_tilted_venue_camera_sees_what_ssl_vision_says(which):
    """The corpus' tilted 2016 cameras (distortion 0.2): the optical axis meets the floor
    where ssl-vision's model (the corpus' own image_to_floor) maps the principal point;
    camplan's footprint, the image's boundary through the lens' own distortion, passes
    through the points the image's corners, its edges' midpoints and the points between
    map to, and a point a little inside an edge is inside it."""
    cal = lc.larc_like_cameras()[which]
    w, h = 780, 580
    mine = CameraCalibration(cal.camera_id, cal.focal_length, cal.principal_point,
                             cal.distortion, cal.q, cal.t, None, None)  # fmt: skip
    orient, lens, source = view_of(mine)
    assert source == "principal point" and lens.resolution == (w, h)
    assert abs(orient.pitch) > 1 and abs(orient.roll) > 1  # it is tilted
    pos = mine.position()
    np.testing.assert_allclose(pos, cal.derived, atol=0.05)  # -R^T t is the derived position
    u, v, a = orient.axes()
    np.testing.assert_allclose(pos[:2] - pos[2] / a[2] * a[:2],
                               lc.image_to_floor(cal, *cal.principal_point), atol=0.5)  # fmt: skip
    assert lens.distortion == cal.distortion  # its own k, not folded into the view
    poly = footprint(pos, lens, orient, 0.0)
    edge = [(0, h / 2), (w, h / 2), (w / 2, 0), (w / 2, h), (0, 0), (w, 0), (w, h), (0, h),
            (w / 4, 0), (w, 3 * h / 4), (w / 8, h)]  # fmt: skip
    for px, py in edge:
        assert _to_boundary(poly, lc.image_to_floor(cal, px, py)) < 2.0, (px, py)
    # the old pinhole rectangle through the edge midpoints missed the corners by far more
    corner = lc.image_to_floor(cal, 0, 0)
    assert min(np.hypot(*(poly - corner).T)) < 1.0
    inner = lc.image_to_floor(cal, w / 2, 12)  # 12 px inside the top edge
    assert 50 < _to_boundary(poly, inner)


def test_an_off_centre_principal_point_turns_the_view():
    """A principal point 60 px right of and 40 px below the image's centre: the view is
    the one between the image's edges (each edge's angle from the optical axis kept),
    so the edges' midpoints map onto camplan's footprint (within 3 mm at 5 m; the
    corners, which a turned symmetric view cannot match exactly, within 8 cm)."""
    cal = lc.calibrated(0, (0.0, 0.0, 5000.0), (300.0, -200.0, 0.0), 1200.0, (1600, 1200),
                        principal=(860.0, 640.0))  # fmt: skip
    mine = CameraCalibration(0, cal.focal_length, cal.principal_point, 0.0, cal.q, cal.t,
                             cal.derived, (1600, 1200))  # fmt: skip
    orient, lens, _ = view_of(mine)
    poly = footprint(mine.position(), lens, orient, 0.0)
    for px, py in [(0, 640), (1600, 640), (860, 0), (860, 1200)]:
        assert _to_boundary(poly, lc.image_to_floor(cal, px, py)) < 3.0
    for px, py in [(0, 0), (1600, 0), (1600, 1200), (0, 1200)]:
        assert _to_boundary(poly, lc.image_to_floor(cal, px, py)) < 80.0
    # left edge 860 px, right 740 px from the axis at f 1200
    want = math.degrees(math.atan(860 / 1200) + math.atan(740 / 1200))
    assert lens.hfov_deg == pytest.approx(want, abs=1e-9)


def test_evaluate_scores_the_venue_cameras_as_calibrated(corpus):
    """The venue's cameras are scored where and as they were calibrated: their heights and
    aims, their views; default-calibrated cameras are left out and said."""
    path, _ = corpus["larc"]
    code, out, err = run("evaluate", "--cameras-from-log", path, "--json")
    assert code == 3 and "camplan: COVERAGE NOT MET: 60.4 %" in err, err  # two of four
    doc = json.loads(out)
    cams = doc["cameras"]
    assert [c["id"] for c in cams] == [0, 1]
    scan = scan_geometry(path)
    for c in cams:
        orient, lens, _ = view_of(scan.raw[c["id"]])
        assert c["orientation"] == pytest.approx(orient.to_dict())
        assert c["lens"]["hfov_deg"] == pytest.approx(lens.hfov_deg)
    for k in (2, 3):
        assert f"camera {k}: ssl-vision's default calibration: never calibrated, left out" in err
    assert "twice the principal point, 780 x 580 px (--camera NAME" in err
    assert not doc["coverage"]["met"]  # two cameras over one half: said, not hidden
    code, out, err = run("evaluate", "--cameras-from-log", path, "--json", "--uncalibrated")
    assert [c["id"] for c in json.loads(out)["cameras"]] == [0, 1, 2, 3]
    # --camera: the catalogue camera's image size where the log gives none; with its
    # distortion (k 0.2) centred on the principal point (390, 290), the part of the
    # 1280 x 1024 image centred there is scored, and the lens says so
    code, out, err = run("evaluate", "--cameras-from-log", path, "--json", "--camera",
                         "1/1.8in-1280x1024-f4")  # fmt: skip
    assert code == 3, err
    lens = json.loads(out)["cameras"][0]["lens"]
    assert lens["resolution"] == [780, 580] and lens["distortion"] == pytest.approx(0.2)
    assert (
        "of its 1280 x 1024 px image centred on its principal point" in (lens["distortion_source"])
    )
    assert "twice the principal point" not in err
    code, _, err = run("evaluate", "--uncalibrated", "--preset", "ssl-div-b")
    assert code == 2 and "--uncalibrated goes with --cameras-from-log" in err


def test_todays_cameras_take_the_logs_image_size(corpus):
    path, log = corpus["div-a"]
    venue = scan_geometry(path).cameras()
    assert venue.ids == [0, 1] and not venue.left_out and venue.notes() == []
    for c in venue.cameras:
        assert c.image_from == "log" and c.optic.lens.resolution == (2448, 2048)
        o = c.optic.orientation
        # straight down, image width along y (yaw 90), as the corpus hung them
        assert (o.pitch, o.roll) == pytest.approx((0, 0), abs=1e-6)
        assert abs(o.yaw) == pytest.approx(90, abs=1e-6)
    code, out, err = run("evaluate", "--cameras-from-log", path, "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert doc["field"]["length"] == 12000 and doc["field"]["width"] == 9000
    assert doc["coverage"]["met"]  # each camera sees its half (and the overlap)


def test_replay_takes_the_venue_cameras_as_calibrated(corpus):
    from camplan.core import usecases

    path, _ = corpus["larc"]
    got = run_steps(usecases.replay_steps([], [path], OccupancyOptions(running_only=False),
                                          venue=True))  # fmt: skip
    assert got.venue_optics is not None and len(got.venue_optics) == 2
    assert any("camera 2: ssl-vision's default calibration" in n for n in got.venue_notes)
    scan = scan_geometry(path)
    for o, cid in zip(got.venue_optics, (0, 1)):
        want, lens, _ = view_of(scan.raw[cid])
        assert o.orientation == want and o.lens == lens
    more = run_steps(usecases.replay_steps([], [path], OccupancyOptions(running_only=False),
                                           venue=True, venue_uncalibrated=True))  # fmt: skip
    assert len(more.venue_optics) == 4


# -- 4. the other shapes --------------------------------------------------------------------------
def test_tracker_and_index_of_todays_logs(corpus):
    path, log = corpus["div-a"]
    info, err = _info(path)
    assert info["warnings"] == []
    assert info["messages"]["by_type"]["6"] == 1  # the index, skipped whole
    assert info["messages"]["by_type"]["5"] == log.truth["tracked_frames"]
    assert info["source_used"] == "tracker"
    assert info["running_s"] == pytest.approx(log.truth["running_s"], abs=0.2)
    g = info["field_geometry"]
    assert (g["field_length"], g["field_width"]) == (12000, 9000)
    assert (g["penalty_area_depth"], g["penalty_area_width"]) == (1800, 3600)


def test_four_camera_ids_two_never_calibrated(corpus):
    path, log = corpus["larc"]
    info, _ = _info(path)
    cams = {c["id"]: c for c in info["cameras"]}
    assert set(cams) == {0, 1, 2, 3}
    assert all(cams[k].get("calibration") is None for k in (0, 1))
    assert all("default" in cams[k]["calibration"] for k in (2, 3))
    code, text, _ = run("logs", "info", path)
    assert "camera 2: 240 frames (vision-2014), at x 1250, y 0, z 3500 mm; calibration: " in text


# -- the window ---------------------------------------------------------------------------------
def test_the_window_draws_the_venue_cameras_views_as_the_core_computes_them(qtbot, tmp_path,
                                                                            corpus):  # fmt: skip
    """The Replay tab on the 2016-like log (timeout: --all-time is not the window's, so
    nothing counts): the venue's two calibrated cameras are drawn with their footprints,
    which are the core's for the same calibration; the two never calibrated are named in
    the tab's note; the results equal the core's replay of the same plan and log."""
    from PySide6.QtCore import QSettings

    from camplan.core import usecases
    from camplan.gui.app import make_window
    from camplan.gui.window import ScriptedPrompts
    from tests.guikit import run_job

    w = make_window(None, QSettings(str(tmp_path / "s.ini"), QSettings.Format.IniFormat))
    w.messages.prompts = ScriptedPrompts()
    assert w.files.new_from_template("ssl-div-b")
    qtbot.addWidget(w)
    w.show()
    try:
        path, _ = corpus["larc"]
        w.replay_job.set_logs([path])
        run_job(qtbot, w, w.replay_job.start)
        ov = w.view.overlays
        assert "venue camera's view, as calibrated" in ov.shown
        scan = scan_geometry(path)
        assert [k for k, _ in ov.venue_footprints] == [0, 1]
        for (_, pts), cid in zip(ov.venue_footprints, (0, 1)):
            orient, lens, _ = view_of(scan.raw[cid])
            np.testing.assert_allclose(pts, footprint(scan.raw[cid].position(), lens, orient,
                                                      0.0, max_range=5e4))  # fmt: skip
        note = w.replay_panel.note.text()
        assert "camera 2: ssl-vision's default calibration" in note
        core = run_steps(usecases.replay_steps([("this layout", w.doc.plan)], [path],
                                               venue=True))  # fmt: skip
        got = [(r.name, r.counted_samples, r.lost_share) for _, r, _ in w.results.replay.rows]
        want = [(r.name, r.counted_samples, r.lost_share) for _, r, _ in core.rows]
        assert got == want
        # and with the uncalibrated ones asked for, four cameras are drawn
        w.replay_panel.uncalibrated.setChecked(True)
        run_job(qtbot, w, w.replay_job.start)
        assert [k for k, _ in ov.venue_footprints] == [0, 1, 2, 3]
    finally:
        if w.runner.worker is not None:
            w.runner.worker.stop_and_wait()
