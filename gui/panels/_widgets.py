"""Small widget helpers shared by the panels."""

from __future__ import annotations

from PySide6.QtCore import QSize, Qt
from PySide6.QtGui import QPainter
from PySide6.QtWidgets import (
    QAbstractItemView,
    QDoubleSpinBox,
    QHeaderView,
    QLabel,
    QSizePolicy,
    QSpinBox,
    QTableWidget,
)


class ElidedLabel(QLabel):
    """A label that never asks for more width than it gets: a text too long for one line
    goes on to a second (``lines=2``, broken between the parts its ``parts_sep``
    separates, else between words) and what is still too long is drawn elided at the
    right. ``text()`` is always the whole text (a long header must not widen the window
    past the screen)."""

    def __init__(self, text: str = "", parent=None, lines: int = 1, parts_sep: str = "   "):
        super().__init__(text, parent)
        self.lines = lines
        self.parts_sep = parts_sep
        self._rows = 1  # the lines the text takes at the present width
        self.setSizePolicy(QSizePolicy.Policy.Ignored, QSizePolicy.Policy.Preferred)

    def minimumSizeHint(self) -> QSize:
        extra = (self._rows - 1) * self.fontMetrics().lineSpacing()
        return QSize(40, super().minimumSizeHint().height() + extra)

    def sizeHint(self) -> QSize:
        hint = super().sizeHint()
        extra = (self._rows - 1) * self.fontMetrics().lineSpacing()
        return QSize(min(hint.width(), 400), hint.height() + extra)

    def shown_lines(self) -> list:
        """The lines drawn at the present width (the last elided if still too long)."""
        fm = self.fontMetrics()
        width = self.contentsRect().width()
        text = self.text()
        if self.lines < 2 or fm.horizontalAdvance(text) <= width:
            return [fm.elidedText(text, Qt.TextElideMode.ElideRight, width)]
        for sep in (self.parts_sep, " "):
            cuts = [i for i in range(len(text)) if text.startswith(sep, i)]
            fits = [i for i in cuts if fm.horizontalAdvance(text[:i]) <= width]
            if fits:
                first, rest = text[: fits[-1]], text[fits[-1] :].strip()
                return [first, fm.elidedText(rest, Qt.TextElideMode.ElideRight, width)]
        return [fm.elidedText(text, Qt.TextElideMode.ElideRight, width)]

    def elided(self) -> bool:
        """Whether the text is shown cut short at the label's present width."""
        shown = self.shown_lines()
        return shown[-1].endswith("\u2026") or not self.text().startswith(shown[0])

    def _refit(self) -> None:
        rows = len(self.shown_lines())
        if rows != self._rows:
            self._rows = rows
            self.updateGeometry()

    def setText(self, text: str) -> None:
        super().setText(text)
        self._refit()

    def resizeEvent(self, event) -> None:
        super().resizeEvent(event)
        self._refit()

    def paintEvent(self, event) -> None:
        painter = QPainter(self)
        painter.setPen(self.palette().color(self.foregroundRole()))
        r = self.contentsRect()
        shown = self.shown_lines()
        step = self.fontMetrics().lineSpacing()
        top = r.top() + (r.height() - step * len(shown)) // 2
        for k, line in enumerate(shown):
            row = r.adjusted(0, 0, 0, 0)
            row.setTop(top + k * step)
            row.setHeight(step)
            painter.drawText(row, int(Qt.AlignmentFlag.AlignVCenter | Qt.AlignmentFlag.AlignLeft),
                             line)  # fmt: skip
        painter.end()


def spin(lo, hi, value, step=10.0, decimals=0, suffix=" mm", tip=None) -> QDoubleSpinBox:
    s = QDoubleSpinBox()
    s.setRange(lo, hi)
    s.setDecimals(decimals)
    s.setSingleStep(step)
    s.setValue(value)
    s.setSuffix(suffix)
    s.setKeyboardTracking(False)
    s.setAccelerated(True)
    if tip:
        s.setToolTip(tip)
    return s


def ispin(lo, hi, value, tip=None) -> QSpinBox:
    s = QSpinBox()
    s.setRange(lo, hi)
    s.setValue(value)
    s.setKeyboardTracking(False)
    if tip:
        s.setToolTip(tip)
    return s


def two_lines(text: str, longest: int = 12) -> str:
    """``text`` broken at the space nearest its middle when it is longer than ``longest``
    characters (a table's header), else as it is."""
    if len(text) <= longest or " " not in text:
        return text
    spaces = [i for i, ch in enumerate(text) if ch == " "]
    at = min(spaces, key=lambda i: abs(i - len(text) / 2))
    return text[:at] + "\n" + text[at + 1 :]


def result_table(columns) -> QTableWidget:
    """A read-only table of results with these column headers, stretched to the width."""
    t = QTableWidget(0, len(columns))
    # a long header on two lines (stretched columns are narrow in a small window, where
    # "with hole penalty" showed as "th hole penal"); the whole of it in its tooltip
    t.setHorizontalHeaderLabels([two_lines(c) for c in columns])
    for k, c in enumerate(columns):
        item = t.horizontalHeaderItem(k)
        if item is not None:
            item.setToolTip(c)
    t.horizontalHeader().setSectionResizeMode(QHeaderView.ResizeMode.Stretch)
    t.verticalHeader().setVisible(False)
    compact_rows(t)
    t.setEditTriggers(QAbstractItemView.EditTrigger.NoEditTriggers)
    return t


def compact_rows(t: QTableWidget) -> None:
    """Rows a line of text high (and a little): the tables show more of their rows in a
    small window (the camera table showed 3 of 4 at 1280 x 720)."""
    t.verticalHeader().setDefaultSectionSize(t.fontMetrics().height() + 8)
