"""Runs a core generator (solver, sweep, log reading) in a thread, with progress signals.

The core's long jobs are plain generators that yield progress records and return a
result. The worker iterates one in a QThread, forwards at most one progress record per
``interval_s`` through a queued signal (the latest one wins), and stops it on
:meth:`cancel` through the ``threading.Event`` the generator was given, so that the
generator itself returns its best result so far.
"""

from __future__ import annotations

import threading
import time
import traceback
import warnings

from PySide6.QtCore import QThread, Signal

from camplan.core.errors import CamplanError
from camplan.core.steps import run as drive


class Worker(QThread):
    """Iterate ``make(cancel_event)``'s generator in a thread.

    Signals
    -------
    sigProgress(object) : a progress record (throttled).
    sigDone(object) : the generator's return value (also after cancel).
    sigFailed(str) : a one-line error (CamplanError) or a traceback (a bug).
    """

    sigProgress = Signal(object)
    sigDone = Signal(object)
    sigFailed = Signal(str)

    def __init__(self, make, interval_s: float = 0.05, parent=None):
        super().__init__(parent)
        self._make = make
        self.cancel_event = threading.Event()
        self.interval_s = interval_s
        self.result = None
        self._pending = None
        self._last = 0.0

    def cancel(self) -> None:
        self.cancel_event.set()
        self.requestInterruption()

    def run(self) -> None:
        self._pending = None  # the latest record the throttle held back
        self._last = 0.0
        try:
            self.result = drive(self._make(self.cancel_event), self._forward)
            self._flush()
            self.sigDone.emit(self.result)
        except CamplanError as e:
            self._flush()
            self.sigFailed.emit(str(e))
        except Exception:  # a bug: show it rather than lose it in a thread
            self._flush()
            self.sigFailed.emit(traceback.format_exc())

    def _forward(self, p) -> None:
        """A record to the window, at most one per ``interval_s`` (the latest wins)."""
        self._pending = p
        now = time.monotonic()
        if now - self._last >= self.interval_s:
            self.sigProgress.emit(p)
            self._pending = None
            self._last = now

    def _flush(self) -> None:
        """The last progress record held back by the throttle, before the end or a failure
        is told (so that the window shows where the job was when it ended or failed)."""
        if self._pending is not None:
            self.sigProgress.emit(self._pending)
            self._pending = None

    def stop_and_wait(self, timeout_ms: int = 5000) -> bool:
        """Cancel, wait for the thread to end, then disconnect it (used on close)."""
        self.cancel()
        ok = self.wait(timeout_ms)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "nothing to disconnect" is fine here
            for sig in (self.sigProgress, self.sigDone, self.sigFailed):
                try:
                    sig.disconnect()
                except (RuntimeError, TypeError):
                    pass
        return ok
