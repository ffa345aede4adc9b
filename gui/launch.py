"""The ``camplan`` command: the core's command line, with the window for ``camplan gui``.

No Qt import happens here, so that the command-line tools start fast and work on a
machine without a display; Qt is loaded only when the window is asked for.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path


def _frozen_numba_cache() -> None:
    """In the packaged app, numba's cache goes to a writable user folder, not the bundle."""
    if getattr(sys, "frozen", False) and "NUMBA_CACHE_DIR" not in os.environ:
        base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
        folder = Path(base) / "camplan" / "numba"
        try:
            folder.mkdir(parents=True, exist_ok=True)
            os.environ["NUMBA_CACHE_DIR"] = str(folder)
        except OSError:
            pass  # numba then compiles every start, which still works


def run_window(args) -> int:
    """The commands that need Qt: the window (``camplan gui``) and the crew sheet."""
    if getattr(args, "front_end", None) == "sheet":
        from camplan.gui.crew_sheet import run_sheet

        return run_sheet(args)
    from camplan.gui.app import run

    return run(args)


def draw_picture(picture) -> bytes:
    """A ``--png`` drawn as the window draws the field (Qt is loaded only now)."""
    from camplan.gui.pictures import render

    return render(picture)


def main(argv=None) -> int:
    try:  # Ctrl-C from the first moment on (a loaded machine starts slowly): one line
        if getattr(sys, "frozen", False):
            # The packaged app reads several logs in worker processes (spawn): a worker is
            # this executable started again, which must run the worker, not the command.
            import multiprocessing

            multiprocessing.freeze_support()
        _frozen_numba_cache()
        from camplan.core.system import interrupts_deferred, standard_streams

        standard_streams()  # started without standard output or error (`>&-`): still works
        # Ctrl-C during the imports is raised once they are done: one that lands inside a
        # module's finaliser (numba has one) would otherwise be swallowed and printed
        with interrupts_deferred():
            from camplan.core.cli import main as cli_main
    except KeyboardInterrupt:  # Ctrl-C while the program starts
        sys.unraisablehook = lambda unraisable: None  # a half-imported module's complaints
        if sys.stderr is not None:
            sys.stderr.write("camplan: interrupted\n")
        return 130
    code = cli_main(argv, gui=run_window, pictures=draw_picture)
    if argv is None:  # the program itself (not a call from Python, which goes on)
        # The command is done and its outputs are written: a Ctrl-C while Python shuts
        # down (worker processes, queues) must not make it look interrupted (exit 130).
        import signal

        signal.signal(signal.SIGINT, signal.SIG_IGN)
    return code


if __name__ == "__main__":
    sys.exit(main())
