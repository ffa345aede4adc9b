"""The Lenses & mounting panel: lens and orientation, coverage, heights, where cameras may hang."""

from __future__ import annotations

from PySide6.QtCore import Signal
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QFormLayout,
    QGroupBox,
    QHBoxLayout,
    QLabel,
    QPushButton,
    QVBoxLayout,
    QWidget,
)

from camplan.core.errors import CamplanError
from camplan.core.words import coverage_lines
from camplan.gui.panels._widgets import ispin, spin

#: What the lens' k box holds (its tooltip; the lens' own source is added below it).
DISTORTION_TIP = (
    "The lens' radial distortion, ssl-vision's k: r_u = r_d (1 + k r_d^2) on the image "
    "normalised by the focal length (0: none; from -1 to 2). Coverage, the footprints, "
    "the pixel size and the risk use the distorted view. A catalogue lens carries what "
    "real calibrations of it gave; type one in for a custom lens."
)


class MountPanel(QWidget):
    """Lens and orientation of the cameras, coverage, heights and where cameras may hang."""

    sigApplyOptics = Signal(object)  # an Optic for every camera
    sigApplySelected = Signal(object)  # an Optic for the cameras selected in the table
    sigPlace = Signal(str)  # "truss", "region", "forbidden": place the next one by clicking
    sigError = Signal(str)

    KINDS = [
        ("truss", "Truss line x1,y1,x2,y2[,z]"),
        ("region", "Allowed region xmin,ymin,xmax,ymax"),
        ("forbidden", "Forbidden zone xmin,ymin,xmax,ymax"),
    ]

    def __init__(self, doc, parent=None):
        from PySide6.QtWidgets import QLineEdit, QListWidget

        from camplan.core.model.camera import catalogue

        super().__init__(parent)
        self.doc = doc
        lay = QVBoxLayout(self)
        lens_box = QGroupBox("Lens and orientation")
        form = QFormLayout(lens_box)
        self.catalogue = catalogue()
        self.lens = QComboBox()
        self.lens.addItem("none: sees the whole field (the paper)")
        self.lens.addItems(list(self.catalogue))
        self.lens.addItem("custom")
        form.addRow("Camera", self.lens)
        self.hfov = spin(1, 178, 80, 1, 1, " deg")
        self.vfov = spin(1, 178, 60, 1, 1, " deg")
        self.res_w = ispin(1, 100_000, 1920)
        self.res_h = ispin(1, 100_000, 1200)
        row = QHBoxLayout()
        row.addWidget(self.hfov)
        row.addWidget(self.vfov)
        form.addRow("FOV h, v", row)
        self.lens_k = spin(-1.0, 2.0, 0.0, 0.001, 4, "", tip=DISTORTION_TIP)
        row = QHBoxLayout()
        row.addWidget(self.res_w)
        row.addWidget(self.res_h)
        row.addWidget(self.lens_k)
        form.addRow("Pixels w, h; distortion", row)
        self.pitch = spin(-88, 88, 0, 1, 1, " deg")
        self.yaw = spin(-360, 360, 0, 5, 1, " deg")
        self.roll = spin(-88, 88, 0, 1, 1, " deg")
        row = QHBoxLayout()
        for w in (self.pitch, self.yaw, self.roll):
            row.addWidget(w)
        form.addRow("Pitch, yaw, roll", row)
        self.apply_lens = QPushButton("Apply to every camera")
        self.apply_selected = QPushButton("Apply to the selected cameras")
        self.apply_selected.setToolTip("The cameras selected in the Cameras table")
        row = QHBoxLayout()
        row.addWidget(self.apply_lens)
        row.addWidget(self.apply_selected)
        form.addRow(row)
        lay.addWidget(lens_box)

        cov = QGroupBox("Coverage and heights")
        cform = QFormLayout(cov)
        self.k = ispin(1, 8, 1, "Every point of the required area must be seen by k cameras")
        cform.addRow("Required overlap k", self.k)
        self.area = QComboBox()
        self.area.addItem("the playing area", None)
        self.area.addItem("the whole raster area (with margins)", "raster")
        self.area.setToolTip(
            "Where coverage is a requirement, whatever the robot distribution says: the "
            "solver leaves no point of it unseen when it finds a layout that sees it all"
        )
        cform.addRow("Required area", self.area)
        self.margin = spin(0, 2000, 0, 10, tip="A camera counts only this far inside its view "
                           "(slack for hanging and aiming it; the tolerances show it)")  # fmt: skip
        cform.addRow("Margin inside the views", self.margin)
        self.heights = QCheckBox("Optimise heights within")
        self.zmin = spin(200, 30_000, 3500, 100)
        self.zmax = spin(200, 30_000, 6000, 100)
        row = QHBoxLayout()
        row.addWidget(self.zmin)
        row.addWidget(self.zmax)
        cform.addRow(self.heights, row)
        self.aim = QCheckBox("Optimise pitch and yaw within +-")
        self.aim.setToolTip(
            "Optimise: also turns each free camera with a lens (pitch and yaw, from its "
            "orientation above), within this pitch limit"
        )
        self.aim_limit = spin(1, 80, 35, 5, 1, " deg")
        cform.addRow(self.aim, self.aim_limit)
        self.keep = QCheckBox("Keep each sensor's lie as given")
        self.keep.setToolTip(
            "Optimise chooses which way each free camera's image lies (its long side as "
            "given above, or a quarter turn on) unless this is checked"
        )
        cform.addRow(self.keep)
        self.calib = QCheckBox("Every camera calibratable in ssl-vision")
        self.calib.setToolTip(
            'Optimise keeps every camera "ok" to calibrate in ssl-vision (all four control '
            "points of its tile in its image, field lines along and across, four "
            "intersections), as it keeps coverage; a result that misses it is NOT MET"
        )
        cform.addRow(self.calib)
        self.seam_on = QCheckBox("Seams overlap at least")
        self.seam_on.setToolTip(
            "Neighbouring cameras' views overlap at least this much across their tiles' "
            "edge, at robot-top height (ssl-vision's seams)"
        )
        self.seam = spin(-2000, 5000, 200, 50, tip="The least overlap across each seam (mm)")
        cform.addRow(self.seam_on, self.seam)
        self.info = QLabel()
        self.info.setWordWrap(True)
        cform.addRow(self.info)
        lay.addWidget(cov)

        mount = QGroupBox("Where cameras may hang")
        mlay = QVBoxLayout(mount)
        self.list = QListWidget()
        self.list.setMinimumHeight(70)
        mlay.addWidget(self.list)
        row = QHBoxLayout()
        self.kind = QComboBox()
        for key, label in self.KINDS:
            self.kind.addItem(label, key)
        self.values = QLineEdit()
        self.values.setPlaceholderText("numbers in mm, comma-separated")
        self.add = QPushButton("Add")
        row.addWidget(self.kind, 1)
        row.addWidget(self.add)
        mlay.addLayout(row)
        self.values.setMinimumWidth(260)  # room for "-6000,-3000,6000,-3000,5500"
        mlay.addWidget(self.values)
        row = QHBoxLayout()
        self.place = QPushButton("Place with the mouse (2 clicks)")
        self.remove = QPushButton("Remove selected")
        row.addWidget(self.place)
        row.addWidget(self.remove)
        mlay.addLayout(row)
        sform = QFormLayout()
        self.spacing = spin(0, 20_000, 0, 100, tip="Least distance between cameras (0: none)")
        self.snap = spin(0, 5_000, 0, 50, tip="Mounting grid the result snaps to (0: none)")
        sform.addRow("Minimum spacing", self.spacing)
        sform.addRow("Snap to grid", self.snap)
        mlay.addLayout(sform)
        lay.addWidget(mount)
        lay.addStretch(1)

        self.lens.currentIndexChanged.connect(self._lens_chosen)
        self.apply_lens.clicked.connect(self._apply_lens)
        self.apply_selected.clicked.connect(lambda: self._apply_lens(selected=True))
        self.add.clicked.connect(self._add_typed)
        self.remove.clicked.connect(self._remove)
        self.place.clicked.connect(lambda: self.sigPlace.emit(self.kind.currentData()))
        self.k.valueChanged.connect(self._apply_constraints)
        self.area.currentIndexChanged.connect(self._apply_constraints)
        self.heights.toggled.connect(self._apply_constraints)
        self.aim.toggled.connect(self._apply_aim)
        self.keep.toggled.connect(self._apply_keep)
        self.calib.toggled.connect(self._apply_ssl)
        self.seam_on.toggled.connect(self._apply_ssl)
        self.seam.editingFinished.connect(self._apply_ssl)
        self.aim_limit.editingFinished.connect(self._apply_aim)
        doc.sigPlanChanged.connect(self.refresh_aim)
        for w in (self.zmin, self.zmax, self.spacing, self.snap, self.margin):
            w.editingFinished.connect(self._apply_constraints)
        doc.sigConstraintsChanged.connect(self.refresh)
        doc.sigValueChanged.connect(self.refresh_info)
        self._lens_chosen()
        self.refresh()

    def optic(self):
        from camplan.core.model.camera import Lens, Orientation
        from camplan.core.vision.views import Optic

        ori = Orientation(self.pitch.value(), self.yaw.value(), self.roll.value())
        i = self.lens.currentIndex()
        if i == 0:
            return Optic(None, ori)
        name = self.lens.currentText()
        if name in self.catalogue:
            return Optic(self.catalogue[name], ori)
        lens = Lens(self.hfov.value(), self.vfov.value(), (self.res_w.value(), self.res_h.value()),
                    distortion=self.lens_k.value(),
                    distortion_source="typed in" if self.lens_k.value() else "")  # fmt: skip
        return Optic(lens, ori)

    def show_optic(self, optic) -> None:
        """Show ``optic`` (the lens and orientation of the selected cameras, or of the
        plan's cameras); the plan changes only when Apply is pressed."""
        if optic is None:
            return
        widgets = (self.lens, self.hfov, self.vfov, self.res_w, self.res_h, self.lens_k)
        for w in (*widgets, self.pitch, self.yaw, self.roll):
            w.blockSignals(True)
        lens = optic.lens
        if lens is None:
            self.lens.setCurrentIndex(0)
        elif lens.name in self.catalogue and self.catalogue[lens.name] == lens:
            self.lens.setCurrentText(lens.name)
        else:
            self.lens.setCurrentText("custom")
        if lens is not None:
            self._show_lens(lens)
        o = optic.orientation
        self.pitch.setValue(o.pitch)
        self.yaw.setValue(o.yaw)
        self.roll.setValue(o.roll)
        for w in (*widgets, self.pitch, self.yaw, self.roll):
            w.blockSignals(False)
        custom = self.lens.currentText() == "custom"
        for w in (self.hfov, self.vfov, self.res_w, self.res_h, self.lens_k):
            w.setEnabled(custom)

    def _show_lens(self, lens) -> None:
        """The lens' fields of view, image and distortion in the boxes; the distortion's
        source (or that none is known) in the k box's tooltip."""
        self.hfov.setValue(lens.hfov_deg)
        self.vfov.setValue(lens.vfov_deg)
        self.res_w.setValue(lens.resolution[0])
        self.res_h.setValue(lens.resolution[1])
        self.lens_k.setValue(lens.distortion)
        source = lens.distortion_source or (
            "no calibration of this lens is known to camplan: k 0 (the pinhole)"
            if not lens.distortion else "")  # fmt: skip
        self.lens_k.setToolTip(DISTORTION_TIP + (f"\n\nThis lens: {source}" if source else ""))

    def _lens_chosen(self, *_):
        name = self.lens.currentText()
        custom = name == "custom"
        for w in (self.hfov, self.vfov, self.res_w, self.res_h, self.lens_k):
            w.setEnabled(custom)
        if name in self.catalogue:
            self._show_lens(self.catalogue[name])
        elif custom:
            self.lens_k.setToolTip(DISTORTION_TIP)

    def _apply_lens(self, selected: bool = False):
        try:
            optic = self.optic()
        except CamplanError as e:
            self.sigError.emit(str(e))
            return
        (self.sigApplySelected if selected else self.sigApplyOptics).emit(optic)

    def current_changes(self, **changes) -> dict:
        """The panel's spacing, snap, heights and coverage as changes to the plan (for
        :func:`camplan.core.app.usecases.revise`), with ``changes`` on top."""
        values = {
            "min_spacing": self.spacing.value(),
            "snap": self.snap.value(),
            "height_range": (self.zmin.value(), self.zmax.value())
            if self.heights.isChecked()
            else None,
            "coverage": self.k.value(),
            "coverage_area": self.area.currentData(),
            "coverage_margin": self.margin.value(),
        }
        values.update(changes)
        return values

    def _apply_aim(self, *_):
        """The plan's solver options: optimise the orientations too, or not."""
        from camplan.core.solver import PoseOptions

        if self.aim.isChecked():
            lim = self.aim_limit.value()
            old = self.doc.plan.options.pose
            pose = PoseOptions(
                roll=old.roll if old else False,
                pitch_range=(-lim, lim),
                yaw_range=old.yaw_range if old else None,
            )
            text = "Optimise orientation"
        else:
            pose, text = False, "Keep orientation"
        if not self.doc.revise(text, pose=pose):
            self.refresh_aim()

    def _apply_keep(self, on: bool) -> None:
        """The plan's solver options: keep each sensor's lie, or let Optimise choose it."""
        text = "Keep the sensors' lie" if on else "Let Optimise turn the sensors"
        if not self.doc.revise(text, keep_orientation=bool(on)):
            self.refresh_aim()

    def _apply_ssl(self, *_) -> None:
        """The plan's ssl-vision requirements: every camera "ok", the least seam."""
        seam = float(self.seam.value()) if self.seam_on.isChecked() else None
        if not self.doc.revise(
            "ssl-vision requirements", require_calibration=self.calib.isChecked(), min_seam_mm=seam
        ):
            self.refresh_aim()

    def refresh_aim(self, *_):
        plan = self.doc.plan
        options = plan.options
        pose = options.pose
        boxes = (self.aim, self.aim_limit, self.keep, self.calib, self.seam_on, self.seam)
        for w in boxes:
            w.blockSignals(True)
        self.aim.setChecked(pose is not None)
        if pose is not None:
            self.aim_limit.setValue(max(abs(pose.pitch_range[0]), abs(pose.pitch_range[1])))
        self.keep.setChecked(options.keep_orientation)
        self.calib.setChecked(plan.require_calibration)
        self.seam_on.setChecked(plan.min_seam_mm is not None)
        if plan.min_seam_mm is not None:
            self.seam.setValue(plan.min_seam_mm)
        for w in boxes:
            w.blockSignals(False)

    def _apply_constraints(self, *_):
        if not self.doc.revise("Change constraints", **self.current_changes()):
            self.refresh()

    def add_shape(self, kind: str, values) -> None:
        from camplan.core.model.constraints import Truss, Zone

        c = self.doc.constraints
        try:
            if kind == "truss":
                change = {"trusses": [*c.trusses, Truss.parse(values)]}
            elif kind == "region":
                change = {"regions": [*c.regions, Zone.parse(values)]}
            else:
                change = {"forbidden": [*c.forbidden, Zone.parse(values)]}
        except CamplanError as e:
            self.sigError.emit(str(e))
            return
        self.doc.revise(f"Add {kind}", **self.current_changes(**change))

    def _add_typed(self):
        text = self.values.text().strip()
        try:
            vals = [float(v) for v in text.split(",")]
        except ValueError:
            self.sigError.emit(f"{text!r}: expected comma-separated numbers in mm")
            return
        self.add_shape(self.kind.currentData(), vals)
        self.values.clear()

    def _remove(self):
        row = self.list.currentRow()
        if row < 0:
            return
        kind, idx = self._rows[row]
        c = self.doc.constraints
        lists = {
            "truss": list(c.trusses),
            "region": list(c.regions),
            "forbidden": list(c.forbidden),
        }
        lists[kind].pop(idx)
        self.doc.revise(
            f"Remove {kind}",
            trusses=lists["truss"],
            regions=lists["region"],
            forbidden=lists["forbidden"],
        )

    def refresh(self):
        c = self.doc.constraints
        widgets = (self.k, self.area, self.margin, self.heights, self.zmin, self.zmax,
                   self.spacing, self.snap)  # fmt: skip
        for w in widgets:
            w.blockSignals(True)
        self.k.setValue(self.doc.coverage_k)
        self.margin.setValue(self.doc.coverage_margin)
        self._show_area(self.doc.coverage_area)
        self.heights.setChecked(c.height_range is not None)
        if c.height_range:
            self.zmin.setValue(c.height_range[0])
            self.zmax.setValue(c.height_range[1])
        self.spacing.setValue(c.min_spacing)
        self.snap.setValue(c.snap)
        for w in widgets:
            w.blockSignals(False)
        self.list.clear()
        self._rows = []
        for k, t in enumerate(c.trusses):
            self.list.addItem(
                f"truss {k + 1}: ({t.x1:g}, {t.y1:g}) to ({t.x2:g}, {t.y2:g})"
                + (f" at {t.z:g} mm" if t.z is not None else "")
            )
            self._rows.append(("truss", k))
        for kind, zones in (("region", c.regions), ("forbidden", c.forbidden)):
            for k, z in enumerate(zones):
                p = z.poly
                self.list.addItem(
                    f"{'allowed region' if kind == 'region' else 'forbidden zone'} "
                    f"{k + 1}: x {p[:, 0].min():g}..{p[:, 0].max():g}, "
                    f"y {p[:, 1].min():g}..{p[:, 1].max():g}"
                )
                self._rows.append((kind, k))
        self.refresh_info()

    def _show_area(self, area) -> None:
        """The plan's required area in the choice: a rectangle from a file is an item
        of its own (kept while chosen)."""
        from camplan.core.vision.views import area_words

        while self.area.count() > 2:
            self.area.removeItem(2)
        if area is None or area == "raster":
            self.area.setCurrentIndex(0 if area is None else 1)
            return
        self.area.addItem(area_words(area), tuple(area))
        self.area.setCurrentIndex(2)

    def refresh_info(self, *_):
        rep = self.doc.report
        if rep is None or not self.doc.has_lenses():
            self.info.setText("Cameras without a lens see the whole field (the paper's model).")
            return
        text = "\n".join(coverage_lines(rep))
        if self.doc.scoring:
            text = "Scoring the changed plan... (below: the previous plan's figures)\n" + text
        self.info.setText(text)
