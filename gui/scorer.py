"""Rescoring off the window's thread, coalesced: only the latest request of a kind is computed.

A plan on a fine raster takes longer to score than a frame (a 10 mm raster of Division A
with lenses: hundreds of milliseconds). The document and the drag hand such work to a
:class:`Scorer`: one thread that computes, for each kind of request ("score" of the plan,
"preview" of a drag), only the newest one that is waiting; a request that arrives while
another of its kind waits replaces it. Results come back on ``sigDone`` in the window's
thread, with the token given by the requester, who keeps only the answer to its latest
request. Scores go first: a drag never holds up the score of the plan that was edited.
"""

from __future__ import annotations

import threading
import traceback
from collections.abc import Callable
from typing import Any

from PySide6.QtCore import QObject, Signal

from camplan.core.errors import CamplanError

#: Kinds of request, in the order they are served when several wait.
KINDS = ("score", "preview")


class Scorer(QObject):
    """One background thread computing the latest request of each kind.

    Signals
    -------
    sigDone(str, int, object) : kind, token, result of a computed request.
    sigFailed(str, int, str) : kind, token, a one-line error (CamplanError) or a traceback.
    """

    sigDone = Signal(str, int, object)
    sigFailed = Signal(str, int, str)

    def __init__(self, parent=None):
        super().__init__(parent)
        self._cond = threading.Condition()
        self._waiting: dict[str, tuple[int, Callable[[], Any]]] = {}
        self._busy = False
        self._stop = False
        self.computed = 0  # requests computed (the others were replaced before their turn)
        self.requested = 0
        self._thread = threading.Thread(target=self._run, name="camplan-scorer", daemon=True)
        self._thread.start()

    def request(self, kind: str, token: int, fn) -> None:
        """Compute ``fn()`` in the background; a waiting request of ``kind`` is dropped."""
        if kind not in KINDS:
            raise ValueError(f"unknown kind of request {kind!r}")
        with self._cond:
            self._waiting[kind] = (token, fn)
            self.requested += 1
            self._cond.notify()

    def idle(self) -> bool:
        """Nothing computing and nothing waiting."""
        with self._cond:
            return not self._busy and not self._waiting

    def drop(self, kind: str) -> None:
        """Forget a waiting request of ``kind`` (one being computed still reports)."""
        with self._cond:
            self._waiting.pop(kind, None)

    def _run(self) -> None:
        while True:
            with self._cond:
                while not self._waiting and not self._stop:
                    self._cond.wait()
                if self._stop:
                    return
                kind = next(k for k in KINDS if k in self._waiting)
                token, fn = self._waiting.pop(kind)
                self._busy = True
            try:
                result = fn()
            except CamplanError as e:
                self._finish()
                self.sigFailed.emit(kind, token, str(e))
                continue
            except Exception:  # a bug: show it rather than lose it in a thread
                self._finish()
                self.sigFailed.emit(kind, token, traceback.format_exc())
                continue
            self._finish()
            self.sigDone.emit(kind, token, result)

    def _finish(self) -> None:
        with self._cond:
            self.computed += 1
            self._busy = False

    def stop(self, timeout_s: float = 10.0) -> bool:
        """End the thread after the request it is computing (used on close)."""
        with self._cond:
            self._stop = True
            self._waiting.clear()
            self._cond.notify()
        self._thread.join(timeout_s)
        return not self._thread.is_alive()
