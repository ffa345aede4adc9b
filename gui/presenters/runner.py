"""One job at a time in the worker: starting it, its panels busy meanwhile, its failure
said, cancelling it."""

from __future__ import annotations

from collections.abc import Callable, Iterable

from PySide6.QtWidgets import QWidget

from camplan.gui.messages import Messages
from camplan.gui.worker import Worker


class JobRunner:
    """Runs the presenters' jobs in a :class:`Worker`, one at a time; the panels given are
    busy (their run buttons off, Cancel on) while one runs, and ``restore`` draws the
    plan again after a failure (a job may have drawn other cameras live)."""

    def __init__(self, parent: QWidget, messages: Messages, panels: Iterable = (),
                 restore: Callable[[], None] = lambda: None):  # fmt: skip
        self.parent = parent
        self.messages = messages
        self.panels = list(panels)
        self.restore = restore
        self.worker: Worker | None = None
        self.job: str | None = None  # the running job's name
        self._on_failed: Callable[[str], None] | None = None

    @property
    def idle(self) -> bool:
        return self.worker is None

    def start(self, job: str, make, on_progress, on_done, on_failed=None) -> bool:
        """Run ``make(cancel)``'s generator: ``on_progress`` with its records, ``on_done``
        with its result, ``on_failed`` with the message of a failure (said first)."""
        if self.worker is not None:
            self.messages.error("another job is running; cancel it first")
            return False
        self.job = job
        self._on_failed = on_failed
        w = Worker(make, parent=self.parent)
        w.sigProgress.connect(on_progress)
        w.sigDone.connect(on_done)
        w.sigFailed.connect(self._failed)
        w.finished.connect(self._ended)
        self.worker = w
        for panel in self.panels:
            panel.busy(True)
        w.start()
        return True

    def _failed(self, message: str) -> None:
        self.messages.error(message)
        self.restore()
        if self._on_failed is not None:
            self._on_failed(message)

    def _ended(self) -> None:
        w = self.worker
        self.worker = None
        self.job = None
        self._on_failed = None
        for panel in self.panels:
            panel.busy(False)
        if w is not None:
            w.deleteLater()

    def cancel(self) -> None:
        """Cancel the running job: it ends with its best result so far."""
        if self.worker is not None:
            self.worker.cancel()
            self.messages.note("Cancelling: the best result so far is kept", 3000)

    def stop_and_wait(self) -> None:
        """Cancel the running job and wait for it (the window closes)."""
        if self.worker is not None:
            self.worker.stop_and_wait()
            self.worker = None
            self.job = None
