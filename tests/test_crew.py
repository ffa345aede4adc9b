"""What the crew hangs: aim points, pose in words, trusses, offsets from the lines, CSV."""

import csv
import io
import math

import pytest

from camplan.core import Scenario
from camplan.core.io.crew import CSV_COLUMNS, aim_point, camera_sheets, crew_csv, pose_words
from camplan.core.io.layout import Layout
from camplan.core.model.camera import Orientation, lens_by_name
from camplan.core.model.constraints import Constraints, Truss
from camplan.core.vision.views import Optic

LENS = lens_by_name("1/1.8in-1280x1024-f4")


@pytest.mark.parametrize("pitch, yaw", [(0, 0), (12, 0), (-20, 0), (12, 90), (30, 45)])
def test_aim_point_is_z_tan_pitch_along_the_tilt(pitch, yaw):
    z = 6000.0
    aim = aim_point([100.0, -200.0, z], Optic(LENS, Orientation(pitch, yaw, 0)))
    d = z * math.tan(math.radians(pitch))
    assert aim[0] == pytest.approx(100 + d * math.cos(math.radians(yaw)), abs=1e-6)
    assert aim[1] == pytest.approx(-200 + d * math.sin(math.radians(yaw)), abs=1e-6)


def test_pose_in_words():
    assert pose_words(Optic(LENS)) == "looking straight down; image width along +x"
    w = pose_words(Optic(LENS, Orientation(12, 90, 0)))
    assert w.startswith("tilted 12.0 deg toward +y; image width along +y")
    assert "turned 90 deg" in w
    assert "toward -x" in pose_words(Optic(LENS, Orientation(-5, 0, 0)))
    assert "toward +y" in pose_words(Optic(LENS, Orientation(0, 0, 7)))  # roll: image height


def test_camera_records_and_csv():
    sc = Scenario.from_preset("ssl-div-a", grid_step=200)
    cons = Constraints(trusses=[Truss(-6000, 5700, 6000, 5700)])
    lay = Layout(
        sc,
        [[-3000, 5700, 6000], [3000, -1000, 5000]],
        optics=[Optic(LENS, Orientation(10, 90, 0)), Optic()],
        constraints=cons,
    )
    a, b = camera_sheets(lay)
    assert a.truss == 1 and a.along_mm == pytest.approx(3000.0)
    assert b.truss is None and b.along_mm is None
    assert "3000 mm from the halfway line x = 0 toward the goal at -x" in a.lines_words
    assert "1200 mm outside the touch line y = +4500" in a.lines_words
    assert "3000 mm in front of the goal line x = -6000" in a.lines_words
    assert "3500 mm inside the touch line y = -4500" in b.lines_words
    rows = list(csv.reader(io.StringIO(crew_csv(lay))))
    assert rows[0] == CSV_COLUMNS and rows[0][:4] == ["camera", "x_mm", "y_mm", "z_mm"]
    r = dict(zip(rows[0], rows[1]))
    assert r["lens"] == LENS.name and float(r["hfov_deg"]) == pytest.approx(LENS.hfov_deg, 1e-3)
    assert (int(r["width_px"]), int(r["height_px"])) == LENS.resolution
    assert float(r["yaw_deg"]) == 90 and float(r["pitch_deg"]) == 10
    assert float(r["aim_y_mm"]) == pytest.approx(5700 + 6000 * math.tan(math.radians(10)), 0.1)
    r = dict(zip(rows[0], rows[2]))
    assert [r[k] for k in ("lens", "hfov_deg", "vfov_deg", "width_px", "height_px")] == [""] * 5
    assert float(r["aim_x_mm"]) == 3000.0


def test_angles_are_printed_as_the_crew_reads_them():
    """Angles are printed as the crew reads them: an optimised pitch of -1.28682e-08 deg
    is 0 in the CSV and on the sheet."""
    from camplan.core.words import deg

    assert [deg(v) for v in (-1.28682e-08, -0.0, 12.34567, -3.0004, 90)] == [
        "0", "0", "12.346", "-3", "90"]  # fmt: skip
    sc = Scenario.from_preset("ssl-div-a", grid_step=200)
    lay = Layout(sc, [[0, 0, 6000]], optics=[Optic(LENS, Orientation(-1.28682e-08, 2e-10, 0))])
    rows = list(csv.reader(io.StringIO(crew_csv(lay))))
    r = dict(zip(rows[0], rows[1]))
    assert (r["pitch_deg"], r["yaw_deg"], r["roll_deg"]) == ("0", "0", "0")
    (s,) = camera_sheets(lay)
    assert "turned" not in s.pose_words and "e-" not in s.pose_words
