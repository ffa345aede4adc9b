"""Python's cyclic garbage collection, run in the GUI thread only while a window is open.

The automatic collector runs in whichever thread happens to allocate when a threshold is
crossed, and it can free there a Qt object that was left in a reference cycle (a closed
dialog, a replaced plot item, an old window). Freeing a QObject outside its thread is
unsafe, and it deadlocks: ``QObject::~QObject`` takes Qt's signal lock and then needs the
GIL to ask PySide for a Python override, while the GUI thread holds the GIL and waits
for that lock (seen in the GUI tests: the replay worker stuck in a log read, the window
deleting widgets, both for good).

So while a window is open the automatic collector is off, and a timer in the GUI thread
collects with the collector's own rule: the oldest generation whose count is above its
threshold (thresholds as :func:`gc.get_threshold` gives them at each tick, so a reading
that raises them is respected). Reference counting frees everything else at once, in
any thread, as before.
"""

from __future__ import annotations

import gc

from PySide6.QtCore import QObject, QThread, QTimer

#: How often the GUI thread looks at the collector's counts.
INTERVAL_MS = 100


class MainThreadCollection(QObject):
    """Held by each open window (:meth:`hold`, :meth:`release`); the first hold turns the
    automatic collector off, the last release collects once and turns it back on (if it
    was on)."""

    _instance: MainThreadCollection | None = None

    def __init__(self, parent=None):
        super().__init__(parent)
        self.holders = 0
        self.was_enabled = True
        self.collections = [0, 0, 0]  # per generation, by this timer
        self.timer = QTimer(self)
        self.timer.setInterval(INTERVAL_MS)
        self.timer.timeout.connect(self.tick)

    @classmethod
    def shared(cls) -> MainThreadCollection:
        if cls._instance is None:
            cls._instance = cls()
        return cls._instance

    def hold(self) -> None:
        if QThread.currentThread() is not self.thread():
            raise RuntimeError("the garbage collection is held from the GUI thread only")
        if self.holders == 0:
            self.was_enabled = gc.isenabled()
            gc.disable()
            self.timer.start()
        self.holders += 1

    def release(self) -> None:
        if self.holders == 0:
            return
        self.holders -= 1
        if self.holders == 0:
            self.timer.stop()
            gc.collect()
            if self.was_enabled:
                gc.enable()

    def tick(self) -> int | None:
        """Collect the oldest generation due, as the automatic collector would; the
        generation collected, or None."""
        counts, thresholds = gc.get_count(), gc.get_threshold()
        if thresholds[0] == 0:  # set_threshold(0): collection is off
            return None
        for gen in (2, 1, 0):
            if counts[gen] > thresholds[gen]:
                gc.collect(gen)
                self.collections[gen] += 1
                return gen
        return None
