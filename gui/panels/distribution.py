"""The Distribution panel: where the robot distribution comes from, log options, what was read."""

from __future__ import annotations

from PySide6.QtCore import Signal
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QFormLayout,
    QGroupBox,
    QHBoxLayout,
    QLabel,
    QPlainTextEdit,
    QProgressBar,
    QPushButton,
    QVBoxLayout,
    QWidget,
)

from camplan.gui.panels._widgets import spin


class DistributionPanel(QWidget):
    """Where the robot distribution comes from; log options; what was read."""

    sigUniform = Signal()
    sigLoadLogs = Signal()
    sigLoadGrid = Signal()
    sigBuild = Signal()
    sigCancel = Signal()

    def __init__(self, doc, parent=None):
        super().__init__(parent)
        self.doc = doc
        lay = QVBoxLayout(self)
        self.source = QLabel()
        self.source.setWordWrap(True)
        lay.addWidget(self.source)
        row = QHBoxLayout()
        self.uniform = QPushButton("Uniform")
        self.logs = QPushButton("Load logs…")
        self.grid = QPushButton("Load grid / CSV…")
        for b in (self.uniform, self.logs, self.grid):
            row.addWidget(b)
        lay.addLayout(row)
        box = QGroupBox("From logs")
        form = QFormLayout(box)
        self.files = QLabel("no logs chosen")
        self.files.setWordWrap(True)
        form.addRow("Logs", self.files)
        self.team = QComboBox()
        self.team.addItems(["all", "yellow", "blue"])
        self.team.setToolTip("Robots of which team count: both, a colour, or a team by name")
        form.addRow("Team", self.team)
        self.mirror = QCheckBox("Mirror so that the team always defends -x")
        # off, as on the command line (--mirror): both teams' robots where they stood
        self.mirror.setChecked(False)
        form.addRow(self.mirror)
        self.running = QCheckBox("Only running game time")
        self.running.setChecked(True)
        form.addRow(self.running)
        self.src = QComboBox()
        self.src.addItems(["auto", "vision", "tracker"])
        form.addRow("Positions from", self.src)
        self.sigma = spin(0, 2000, 0, 25, 0, tip="Gaussian smoothing (0: none)")
        form.addRow("Smoothing sigma", self.sigma)
        self.build = QPushButton("Build distribution")
        self.build.setEnabled(False)
        form.addRow(self.build)
        lay.addWidget(box)
        prow = QHBoxLayout()
        self.progress = QProgressBar()
        self.progress.setRange(0, 1000)
        self.progress.setValue(0)
        self.cancel = QPushButton("Cancel")
        self.cancel.setEnabled(False)
        prow.addWidget(self.progress, 1)
        prow.addWidget(self.cancel)
        lay.addLayout(prow)
        self.summary = QPlainTextEdit()
        self.summary.setReadOnly(True)
        self.summary.setPlaceholderText("What the logs hold appears here.")
        lay.addWidget(self.summary, 1)
        self.uniform.clicked.connect(self.sigUniform)
        self.logs.clicked.connect(self.sigLoadLogs)
        self.grid.clicked.connect(self.sigLoadGrid)
        self.build.clicked.connect(self.sigBuild)
        self.cancel.clicked.connect(self.sigCancel)
        doc.sigScenarioChanged.connect(self.refresh)
        self.refresh()

    def refresh(self) -> None:
        from html import escape

        d = self.doc.scenario.distribution
        held = d.robots_per_team
        teams = (f"; robots on the field on average: yellow {held['yellow']:.1f}, blue "
                 f"{held['blue']:.1f}" if held else "")  # fmt: skip
        note = self.doc.plan.distribution_note
        warn = (f"<br><span style='color: rgb(215, 25, 28)'>Note: {escape(note)}</span>"
                if note else "")  # fmt: skip
        self.source.setText(
            f"Robot distribution: <b>{escape(d.source)}</b> "
            f"({d.p.shape[0]} x {d.p.shape[1]}, sha256 {d.sha256[:10]}…{teams}){warn}"
        )

    def set_teams(self, names: list) -> None:
        current = self.team.currentText()
        self.team.clear()
        self.team.addItems(["all", "yellow", "blue", *names])
        if current in ["all", "yellow", "blue", *names]:
            self.team.setCurrentText(current)

    def options(self) -> dict:
        return {
            "team": self.team.currentText(),
            "mirror": self.mirror.isChecked(),
            "running_only": self.running.isChecked(),
            "source": self.src.currentText(),
        }

    def sigma_mm(self) -> float:
        return self.sigma.value()

    def show_logs(self, names: list) -> None:
        """The logs chosen, while what they hold is read."""
        self.files.setText("\n".join(names) if names else "no logs chosen")
        self.summary.setPlainText("Reading…")

    def show_progress(self, permille: int) -> None:
        self.progress.setValue(permille)

    def show_summary(self, text: str, can_build: bool | None = None) -> None:
        """What the logs hold (and what a build made of them); the bar full."""
        self.progress.setValue(1000)
        self.summary.setPlainText(text)
        if can_build is not None:
            self.build.setEnabled(can_build)

    def busy(self, on: bool) -> None:
        self.cancel.setEnabled(on)
        for b in (self.uniform, self.logs, self.grid):
            b.setEnabled(not on)
        self.build.setEnabled(not on and self.files.text() != "no logs chosen")
