"""Small widget helpers shared by the panels."""

from __future__ import annotations

from PySide6.QtWidgets import (
    QDoubleSpinBox,
    QSpinBox,
)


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
