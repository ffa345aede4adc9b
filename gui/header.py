"""The window's header: the plan's objective, E''' beside it, coverage and what is not
met, on a line of its own above the field."""

from __future__ import annotations

import math

from camplan.core.words import Headline, mm
from camplan.gui.document import Document
from camplan.gui.panels._widgets import ElidedLabel


class Header:
    """The header ``label`` (an :class:`ElidedLabel`) saying ``doc``'s plan, or a layout
    shown instead of it (a solve's best so far, a drag, a failure)."""

    def __init__(self, doc: Document, label: ElidedLabel):
        self.doc = doc
        self.label = label

    def show(
        self, value: Headline | float | None = None, note: str = "", shown: int | None = None
    ) -> None:
        """The header: ``value`` is a layout's :class:`Headline` (the objective minimised,
        E''' beside it, coverage), an objective alone (while the solver runs: its best so
        far), or None for the plan's own; ``shown``: the figures are of that many of the
        plan's cameras (a failure). In warning colour when coverage or a mounting
        constraint is not met; a text too long for the window is elided, whole in the
        tooltip."""
        n = len(self.doc.cameras)
        if self.doc.scoring and not note:
            self._set(f"Objective: scoring...   ({n} cameras)", False,
                             "The changed plan is being scored in the background.")  # fmt: skip
            return
        head = self.doc.headline if value is None else value
        bad = list(self.doc.violations)
        tip = [
            "Objective: what the solver minimises, E''' + the price of coverage holes (by "
            "the area they leave unseen; none when coverage is met). E''': the paper's risk, "
            "the sum over raster points of the occlusion length min_i d_i weighted by the "
            "robot distribution (mm)."
        ]
        if isinstance(head, Headline):
            text = head.text()
            warn = not head.met
            if head.holes_words:
                tip.append("Coverage not met: " + head.holes_words)
        elif head is None or not math.isfinite(float(head)):
            text, warn = "Objective –", False
        else:
            text, warn = f"Objective {mm(float(head))}", False
        if bad:
            more = f" (+{len(bad) - 1} more)" if len(bad) > 1 else ""
            text += f"   NOT MET: {bad[0]}{more}"
            tip.append("Constraints not met:\n" + "\n".join(bad))
        calib = self.doc.calibration_unmet()
        if calib:  # ssl-vision's requirements the plan asks for and misses
            more = f" (+{len(calib) - 1} more)" if len(calib) > 1 else ""
            text += f"   {calib[0].split(':', 1)[0]}{more}"
            tip.append("ssl-vision's requirements not met:\n" + "\n".join(calib))
        notes = list(self.doc.fixed_notes)
        if notes:  # said, not hidden: where the venue has them, they are not judged
            text += f"   note: fixed camera(s) outside the constraints ({len(notes)})"
            tip.append("Fixed cameras, not judged (where the venue has them):\n"
                       + "\n".join(notes))  # fmt: skip
        held = self.doc.plan.distribution_note
        if held:  # a plan on one team's robots guards the ball against half of them
            text += "   note: the distribution holds one team's robots"
            tip.append("Robot distribution: " + held)
        count = f"{n} cameras" if shown is None else f"{shown} of {n} cameras"
        self._set(f"{text}   ({count}{note})", warn or bool(bad) or bool(calib),
                         "\n".join(tip))  # fmt: skip

    def _set(self, text: str, warn: bool, tip: str) -> None:
        label = self.label  # an ElidedLabel: text() is the whole text, always
        if text != label.text():
            label.setText(text)
        style = "color: rgb(215, 25, 28);" if warn else ""
        if style != label.styleSheet():  # (a style set again restyles the label: 0.3 ms)
            label.setStyleSheet(style)
        label.setToolTip(text + "\n\n" + tip)

    def say(self, text: str) -> None:
        """A line of the job's own instead of the plan's (a search on the replay)."""
        self.label.setText(text)
