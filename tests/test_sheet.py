"""The crew sheet as a crew reads it: the PDF's text and the CSV's columns."""

import math
import re
import subprocess
import sys
import unicodedata

import pytest
from PySide6.QtGui import QImage

from camplan.core import Scenario
from camplan.core.io.crew import camera_sheets
from camplan.core.io.layout import Layout
from camplan.core.model.camera import Orientation, lens_by_name
from camplan.core.model.constraints import Constraints, Truss, Zone
from camplan.core.vision.views import Optic
from camplan.gui.crew_sheet import export_crew_sheet

LENS = lens_by_name("2/3in-2448x2048-f6")


def pdf_text(path) -> list[str]:
    from pypdf import PdfReader

    out = []
    for page in PdfReader(str(path)).pages:
        t = unicodedata.normalize("NFKC", page.extract_text())
        out.append(re.sub(r"\s+", " ", t))
    return out


def tilted_layout(n=2):
    sc = Scenario.from_preset("ssl-div-a", grid_step=200)
    cons = Constraints(
        trusses=[Truss(-6000, 0, 6000, 0, 6000)], forbidden=[Zone.rect(-500, -800, 500, 800)]
    )
    xs = [-6000 + 12000 * (k + 0.5) / n for k in range(n)]
    cams = [[x, 0.0, 6000.0] for x in xs]
    optics = [Optic(LENS, Orientation(12 if k % 2 else -12, 90, 0)) for k in range(n)]
    return Layout(sc, cams, optics=optics, constraints=cons)


def test_pdf_text_holds_what_the_crew_needs(qapp, tmp_path):
    lay = tilted_layout(2)
    path = tmp_path / "sheet.pdf"
    assert export_crew_sheet(lay, path, "Division A") == [path]
    text = "\n".join(pdf_text(path))  # the cards run on to a second page
    for s in camera_sheets(lay):
        assert f"Camera {s.id}: x {s.x:.0f}, y {s.y:.0f}, z {s.z:.0f} mm" in text
        # the aim point is z tan(pitch) from the camera, along the tilt (+y at yaw 90)
        pitch = s.optic.orientation.pitch
        aim_y = s.y + s.z * math.tan(math.radians(pitch))
        assert f"Aim point (optical axis on the floor): x {s.x:.0f}, y {aim_y:.0f} mm" in text
        assert f"tilted {abs(pitch):.1f} deg toward {'+y' if pitch > 0 else '-y'}" in text
        assert f"On truss 1, {s.x + 6000:.0f} mm from its first end" in text
    assert "2/3in-2448x2048-f6: 70.3 x 61.0 deg, 2448 x 2048 px" in text
    assert "height of the lens' optical centre above the floor" in text
    for words in ("goal at -x", "goal at +x", "origin (0, 0)", "+x", "+y", "scale:",
                  "truss 1", "forbidden 1", "forbidden zone", "aim point", "x (mm)",
                  "Objective ", "raster points unseen: ",
                  "COVERAGE NOT MET: 80.9 % of the playing area seen by at least 1 camera",
                  "Pixels: worst", "E''' =", "robot distribution: uniform", "camplan 0.1.0",
                  "3000 mm from the halfway line x = 0 toward the goal at -x"):  # fmt: skip
        assert words in text, words
    assert "6000" in text and "-4000" in text  # labelled ticks


@pytest.mark.slow
def test_more_cameras_than_fit_continue_on_the_next_pages(qapp, tmp_path):
    lay = tilted_layout(16)
    pages = pdf_text(export_crew_sheet(lay, tmp_path / "many.pdf")[0])
    assert len(pages) >= 2 and "page 1 of" in pages[0] and f"page 2 of {len(pages)}" in pages[1]
    joined = " ".join(pages)
    for cid in lay.ids:
        assert joined.count(f"Camera {cid}: x ") == 1, cid
    files = export_crew_sheet(lay, tmp_path / "many.png")
    assert len(files) == len(pages) and files[1].name == "many-2.png"
    img = QImage(str(files[0]))
    assert (img.width(), img.height()) == (1754, 1240)
    # a shorter sheet written there later takes the longer one's later pages (of another
    # plan) away; a file that is no page of a sheet stays
    stranger = tmp_path / f"many-{len(files) + 1}.png"
    QImage(20, 20, QImage.Format.Format_RGB32).save(str(stranger))
    import warnings

    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always")
        short = export_crew_sheet(tilted_layout(1), tmp_path / "many.png")
    assert short == [tmp_path / "many.png"]
    assert len(files) > 2  # pages 2 .. n were there
    assert {p.name for p in tmp_path.glob("many*.png")} == {"many.png", stranger.name}
    assert len(said) == 1 and f"{stranger} is not a page of this sheet" in str(said[0].message)


@pytest.mark.slow
def test_camplan_sheet_command(tmp_path):
    plan = tmp_path / "plan.json"
    tilted_layout(2).save(plan)
    cmd = [sys.executable, "-m", "camplan.gui.launch", "sheet", str(plan)]
    r = subprocess.run([*cmd, "--out", str(tmp_path / "s.pdf")], capture_output=True, text=True)
    # the two tilted cameras leave two corners unseen: the sheet is written, and says so
    # on stderr with exit status 3, as evaluate does
    assert r.returncode == 3, r.stderr
    assert r.stderr.startswith("camplan: COVERAGE NOT MET: 80.9 % of the playing area")
    assert (tmp_path / "s.pdf").read_bytes()[:5] == b"%PDF-"
    r = subprocess.run([*cmd, "--out", str(tmp_path / "s.txt")], capture_output=True, text=True)
    assert r.returncode == 2 and "pdf or .png" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "s.txt").exists()


@pytest.fixture
def qapp():
    from PySide6.QtWidgets import QApplication

    return QApplication.instance() or QApplication(["camplan-test"])


@pytest.mark.slow
def test_the_sheet_prints_each_cameras_placement_limits(qapp, tmp_path):
    """Every camera's card says "hang within +-X mm, aim within +-Y deg", the bisected
    limits of :func:`camplan.core.app.failures.camera_limits`."""
    from camplan.core import usecases
    from camplan.core.io.crew import tolerance_words

    lay = usecases.from_template("ssl-div-a")
    limits = usecases.camera_limits(lay.plan)
    path = tmp_path / "sheet.pdf"
    export_crew_sheet(lay, path, "Division A")
    (text,) = pdf_text(path)
    for row in limits:
        assert row["position_mm"] is not None and row["angle_deg"] is not None
        words = tolerance_words(row)
        # across the floor, then up and down: the largest errors each way keeps
        ways = [d for d in row["directions"] if d["mm"] is not None]  # (None: over 2 m)
        flat = min(d["mm"] for d in ways if d["toward"].startswith("toward "))
        height = min(d["mm"] for d in ways if d["toward"] in ("up", "down"))
        assert row["position_mm"] == min(flat, height)
        assert words.startswith(f"hang within ±{math.floor(flat):.0f} mm (a ")
        assert f"; height within ±{math.floor(height):.0f} mm (a " in words
        assert "; aim within ±" in words and "±0 " not in words
        assert f"Tolerance: {words}" in text
    # without lenses the coverage never depends on where a camera hangs, the objective
    # does: the limit is the objective's
    plain = Layout(Scenario.from_preset("f180-2006", grid_step=200), [[0, 0, 4000.0]])
    export_crew_sheet(plain, tmp_path / "plain.pdf")
    (text,) = pdf_text(tmp_path / "plain.pdf")
    assert "Tolerance: hang within ±" in text and "raises the objective by more than 5 %" in text
    assert "aim" not in text.split("Tolerance:")[1].split(".")[0]


def test_a_camera_that_breaks_a_constraint_says_so_on_its_card():
    """The crew must not hang a camera in a forbidden zone as if it were fine: its card
    says what it breaks (in the sheet's warning colour); a fixed camera's card says what
    it would break, as a note; the other cards say nothing."""
    from camplan.core import Scenario, usecases
    from camplan.core.io.crew import camera_sheets
    from camplan.core.model.constraints import Constraints, Zone
    from camplan.core.plan import Plan
    from camplan.gui.crew_sheet import _card_lines

    sc = Scenario.from_preset("ssl-div-a", grid_step=100)
    cams = [[0.0, 0.0, 6000.0], [-4000.0, 0.0, 6000.0], [4000.0, 0.0, 6000.0]]
    cons = Constraints(forbidden=[Zone.rect(-500.0, -500.0, 500.0, 500.0)])
    lay = usecases.score(Plan(sc, cams, constraints=cons))
    cards = camera_sheets(lay)
    assert cards[0].not_met == ("NOT MET: camera 1 lies in forbidden zone 1",)
    assert [c.not_met for c in cards[1:]] == [(), ()]
    assert ("NOT MET: camera 1 lies in forbidden zone 1", True) in _card_lines(cards[0])
    fixed = usecases.score(Plan(sc, cams, fixed=[True, False, False], constraints=cons))
    assert fixed.feasible
    assert camera_sheets(fixed)[0].not_met == (
        "note: camera 1 lies in forbidden zone 1 (fixed, not judged)",
    )


def test_the_plans_names_keep_clear_of_the_cameras(qapp):
    """The names on the plan (goals, trusses, zones) go where they cover no camera and
    no other name: a camera on a truss's first end, in a small zone or by the goal
    leaves "truss 1", the zone's name and "goal at -x" readable."""
    from PySide6.QtCore import QRectF
    from PySide6.QtGui import QPainter

    from camplan.gui.crew_sheet import _draw_plan, _Sheet

    sc = Scenario.from_preset("ssl-div-a", grid_step=200)
    cons = Constraints(
        trusses=[Truss(-5600, 4200, 5600, 4200, 6000), Truss(-5600, -4200, 5600, -4200, 6000)],
        forbidden=[Zone.rect(-6100, 900, -5500, 1400), Zone.rect(-1000, -4800, 1000, 4800)],
    )
    cams = [[-5600, 4200, 6000], [-5600, -4200, 6000], [0, 4200, 6000], [-5800, 1100, 6000],
            [-5700, -1100, 6000], [5600, 0, 6000]]  # fmt: skip
    lay = Layout(sc, cams, optics=[Optic(LENS, Orientation())] * len(cams), constraints=cons)
    image = QImage(1400, 1000, QImage.Format.Format_RGB32)
    painter = QPainter(image)
    try:
        names, markers = _draw_plan(_Sheet(painter, QRectF(0, 0, 1400, 1000)),
                                    QRectF(20, 20, 900, 700), lay, camera_sheets(lay))  # fmt: skip
    finally:
        painter.end()
    assert [t for t, _ in names][:6] == ["goal at -x", "goal at +x", "forbidden 1",
                                         "forbidden 2", "truss 1", "truss 2"]  # fmt: skip
    # then ssl-vision's seams of six tiles (3 x 2): 3 across the width, 4 along the length
    seams = [t for t, _ in names[6:]]
    assert len(seams) == 7 and all(t.startswith("seam ") for t in seams)
    assert len(markers) == len(cams)
    for k, (text, rect) in enumerate(names):
        assert not any(rect.intersects(m) for m in markers), text
        assert not any(rect.intersects(r) for _, r in names[:k]), text
        assert QRectF(20, 20, 900, 700).contains(rect), text
