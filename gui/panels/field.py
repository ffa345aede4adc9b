"""The Field panel: the preset and every field dimension."""

from __future__ import annotations

from PySide6.QtCore import Signal
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QFormLayout,
    QWidget,
)

from camplan.core.errors import CamplanError
from camplan.core.model.field import PRESETS
from camplan.gui.panels._widgets import spin


class FieldPanel(QWidget):
    """Preset and every field dimension."""

    DIMENSIONS = [
        ("length", "Length (x)"),
        ("width", "Width (y)"),
        ("margin_touch", "Margin beyond touch lines"),
        ("margin_goal", "Margin behind goal lines"),
        ("goal_width", "Goal width"),
        ("goal_depth", "Goal depth"),
        ("defense_depth", "Defense area depth"),
        ("defense_width", "Defense area width"),
        ("center_circle_radius", "Centre circle radius"),
    ]

    sigError = Signal(str)

    def __init__(self, doc, parent=None):
        super().__init__(parent)
        self.doc = doc
        form = QFormLayout(self)
        self.preset = QComboBox()
        self.preset.addItems(list(PRESETS))
        self.preset.setToolTip("Field preset from the rules; every number below can be edited")
        form.addRow("Preset", self.preset)
        self.spins = {}
        for key, label in self.DIMENSIONS:
            s = spin(0, 50_000, 0, step=50)
            s.editingFinished.connect(self._apply)
            self.spins[key] = s
            form.addRow(label, s)
        self.rounded = QCheckBox("Rounded defense area (2006 rules)")
        self.rounded.toggled.connect(self._apply)
        form.addRow("", self.rounded)
        self.preset.currentTextChanged.connect(self._preset_chosen)
        doc.sigScenarioChanged.connect(self.refresh)
        self.refresh()

    def refresh(self) -> None:
        f = self.doc.scenario.field
        for w in (self.preset, self.rounded, *self.spins.values()):
            w.blockSignals(True)
        if f.name in PRESETS:
            self.preset.setCurrentText(f.name)
        for key, s in self.spins.items():
            s.setValue(getattr(f, key))
        self.rounded.setChecked(f.defense_rounded)
        for w in (self.preset, self.rounded, *self.spins.values()):
            w.blockSignals(False)

    def _preset_chosen(self, name: str) -> None:
        self.doc.set_field(PRESETS[name], preset=name)

    def _apply(self) -> None:
        f = self.doc.scenario.field
        values = {k: s.value() for k, s in self.spins.items()}
        if all(values[k] == getattr(f, k) for k in values) and (
            self.rounded.isChecked() == f.defense_rounded
        ):
            return
        try:
            new = f.replace(**values, defense_rounded=self.rounded.isChecked())
        except CamplanError as e:
            self.sigError.emit(str(e))
            self.refresh()
            return
        self.doc.set_field(new)
