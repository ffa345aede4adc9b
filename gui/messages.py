"""What the window says and asks: errors in one message box, notes on the status bar, and
the questions a job or a file asks (through scripted answers or dialogs)."""

from __future__ import annotations

from typing import Any

from PySide6.QtCore import Qt
from PySide6.QtWidgets import QMessageBox, QStatusBar, QWidget


class Messages:
    """The window's voice, an object the window owns (``window.messages``) and hands to
    its files and presenters, which say things through it and nothing else of the window.

    ``prompts``: answers to the questions asked (unsaved changes, a missing distribution,
    a worse layout); None asks with dialogs. Scripts and tests give an object with
    ``discard()``, ``distribution(error)``, ``save_distribution(path)`` and
    ``apply_worse(text)`` (:class:`~camplan.gui.files.ScriptedPrompts`).
    """

    def __init__(self, parent: QWidget, status: QStatusBar):
        self.parent = parent
        self.status = status
        self.prompts: Any = None
        self.log: list = []  # every message shown, oldest first
        self.last_error: str | None = None
        self._box: QMessageBox | None = None  # the message box open, if any
        self._shown = 0  # the first message of the open box, in ``log``

    def error(self, message: str) -> None:
        """One message box at a time: while one is open a newer message replaces its text
        and the earlier ones are in its details (``log`` keeps them all)."""
        self.last_error = message
        self.log.append(message)
        first = message.splitlines()[0] if len(message) < 400 else message[:400]
        box = self._box
        if box is None:
            box = QMessageBox(QMessageBox.Icon.Warning, "camplan", first, parent=self.parent)
            box.setAttribute(Qt.WidgetAttribute.WA_DeleteOnClose)
            box.finished.connect(self._closed)
            self._box, self._shown = box, len(self.log) - 1
            if "\n" in message:
                box.setDetailedText(message)
            box.open()
        else:
            box.setText(first)
            n = len(self.log) - self._shown
            box.setInformativeText(f"({n} messages since this box opened; all in the details)")
            box.setDetailedText("\n\n".join(self.log[self._shown :]))
        self.note(message.splitlines()[-1] if message else "", 8000)

    def failed_quietly(self, message: str) -> None:
        """A failure kept for the record but not shown (a file opened at start-up)."""
        self.last_error = message

    def note(self, text: str, ms: int = 0) -> None:
        """A line on the status bar, for ``ms`` milliseconds (0: until the next)."""
        self.status.showMessage(text, ms)

    def ask_apply_worse(self, text: str) -> bool:
        """Apply a layout that replays worse than the plan's own? ``text``: both side by
        side (its first line the question, its third on the details)."""
        if self.prompts is not None:
            return bool(self.prompts.apply_worse(text))
        box = QMessageBox(QMessageBox.Icon.Warning, "camplan", text.split("\n")[0],
                          parent=self.parent)  # fmt: skip
        box.setInformativeText(text.split("\n", 2)[2])
        apply = box.addButton("Apply it anyway", QMessageBox.ButtonRole.AcceptRole)
        keep = box.addButton("Keep the plan's layout", QMessageBox.ButtonRole.RejectRole)
        box.setDefaultButton(keep)
        box.exec()
        return box.clickedButton() is apply

    def _closed(self, *_) -> None:
        self._box = None
