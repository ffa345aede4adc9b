"""The ``camplan`` command line.

Bad input exits with status 2 and one line on stderr naming what is wrong;
progress goes to stderr; ``--json`` prints exactly one JSON document on stdout.
The package: :mod:`.parser` (the options), :mod:`.args` (options to a plan),
:mod:`.commands` (one function per command, over :mod:`camplan.core.app.usecases`) and
:mod:`.reports` (what is printed).
"""

from __future__ import annotations

import contextlib
import importlib
import os
import sys
import warnings

from camplan.core.pool import serial_blas

serial_blas()  # before numpy is imported (``python -m camplan.core.cli`` comes here first)

from camplan.core.cli.args import (  # noqa: E402
    EXIT_BAD_INPUT,
    UsageError,
    check_environment,
    check_outputs,
    parse_counts,
)
from camplan.core.cli.parser import COMMANDS, build_parser  # noqa: E402
from camplan.core.errors import CamplanError  # noqa: E402
from camplan.core.system import (  # noqa: E402
    ClosedStream,
    NamedStream,
    OutputError,
    Terminated,
    interrupts_deferred,
    standard_streams,
    terminate_as_interrupt,
)

__all__ = ["EXIT_BAD_INPUT", "UsageError", "build_parser", "main", "parse_counts"]

#: The modules a command needs (imported before it runs: see :func:`main`).
_SOLVING = ("camplan.core.app.usecases",)
_MODULES = {
    "distribution": ("camplan.core.logs.occupancy",),
    "logs": ("camplan.core.logs.occupancy",),
}


def _interrupted(err, terminated: bool = False) -> int:
    """Ctrl-C (or SIGTERM) outside a solve: one line, exit status 130 (143)."""
    # An object the interrupt left half-built (numba's compiler, say) may complain when it
    # is collected on the way out: the one line below is the whole story.
    sys.unraisablehook = lambda unraisable: None
    err.write("camplan: terminated (SIGTERM)\n" if terminated else "camplan: interrupted\n")
    return 143 if terminated else 130


def main(argv=None, stdout=None, stderr=None, gui=None, pictures=None) -> int:
    """Entry point of ``camplan``; returns the exit status.

    ``gui`` runs the window: a callable taking the parsed ``gui`` arguments. The core
    never imports the window itself; ``camplan.gui.launch`` passes it in. Without it,
    ``camplan`` alone prints the help. ``pictures`` draws a ``--png``: a callable taking
    a :class:`camplan.core.io.pictures.Picture` and returning the PNG's bytes; without it a
    bare heatmap is written, with a warning.
    """
    standard_streams()
    out = stdout or sys.stdout
    err = stderr or sys.stderr
    # a full device says which stream it is; standard error that cannot be written is
    # left unsaid (there is nowhere else to say it)
    out = out if isinstance(out, ClosedStream) else NamedStream(out, "standard output")
    err = err if isinstance(err, ClosedStream) else NamedStream(err, "standard error", True)
    from_command_line = argv is None
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv and gui is not None:
        argv = ["gui"]
    try:
        # only the chosen command's parser: what it parses is the same, built sooner
        parser = build_parser(argv[0] if argv and argv[0] in COMMANDS else None)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            args = parser.parse_args(argv)
    except SystemExit as e:
        return int(e.code or 0)
    except KeyboardInterrupt:  # Ctrl-C while the options are read: nothing was started
        return _interrupted(err)
    try:
        check_outputs(args)
        check_environment()
    except CamplanError as e:
        err.write(f"camplan: error: {e}\n")
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:  # Ctrl-C while the outputs and the environment are checked
        return _interrupted(err)
    if getattr(args, "gui", False):
        if gui is None:
            err.write(
                "camplan: error: the window is started by the `camplan` command "
                "(camplan.gui.launch)\n"
            )
            return EXIT_BAD_INPUT
        try:
            return gui(args)
        except CamplanError as e:
            err.write(f"camplan: error: {e}\n")
            return EXIT_BAD_INPUT
    if not getattr(args, "func", None):
        parser.print_help(out)
        return 0
    args.pictures = pictures
    try:
        # What the command needs is imported here, Ctrl-C held back until it is (an
        # interrupt that lands in a module's finaliser, numba has one, would be swallowed);
        # the rest stays unimported (a command that reads logs starts without the solver).
        with interrupts_deferred():
            for module in _MODULES.get(str(getattr(args, "command", "")), _SOLVING):
                importlib.import_module(module)
            if from_command_line:
                # a command's own process, without threads: --jobs workers are forked from
                # it (they start with its imports and compiled kernels; see workers._START)
                from camplan.core.logs.workers import set_worker_start

                set_worker_start("fork")
                terminate_as_interrupt()  # SIGTERM stops cleanly, as Ctrl-C does
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                status = args.func(args, out, err)
                out.flush()  # (a full device says so here, not at the exit)
            finally:
                _report_warnings(caught, err)
        if isinstance(out, ClosedStream) and out.lost and status == 0:
            # no standard output: what it would have said is lost, the files are written
            return EXIT_PIPE_CLOSED
        return status
    except KeyboardInterrupt as e:  # outside a solve (reading, writing): nothing half-done kept
        return _interrupted(err, isinstance(e, Terminated))
    except CamplanError as e:
        err.write(f"camplan: error: {e}\n")
        return EXIT_BAD_INPUT
    except BrokenPipeError:  # the reader of our output went away (`camplan ... | head`)
        return _pipe_closed(out, err)
    except OutputError as e:  # names the output (never a temporary file)
        err.write(f"camplan: error: {e}\n")
        return EXIT_BAD_INPUT
    except OSError as e:  # a path we were told to write or read
        where = f"{e.filename}: " if e.filename else ""
        err.write(f"camplan: error: {where}{e.strerror or e}\n")
        return EXIT_BAD_INPUT


#: The exit status of a command whose output pipe was closed (a shell's 128 + SIGPIPE).
EXIT_PIPE_CLOSED = 141


def _pipe_closed(*streams) -> int:
    """The output pipe was closed by its reader: stop without a word (nobody reads it) and
    point the closed streams at /dev/null, so that Python's flush at exit stays quiet."""
    for stream in streams:
        try:
            stream.flush()
        except OSError:
            try:
                devnull = os.open(os.devnull, os.O_WRONLY)
                os.dup2(devnull, stream.fileno())
            except (OSError, AttributeError, ValueError):
                pass  # not a file descriptor (a test's buffer): nothing to quiet
    return EXIT_PIPE_CLOSED


def _report_warnings(caught, err) -> None:
    """Python warnings raised during a command, as camplan's own one-line warnings
    (never Python's two-line format with a source line); each distinct one once."""
    seen = set()
    for w in caught:
        text = str(w.message).splitlines()[0] if str(w.message) else w.category.__name__
        if issubclass(w.category, (RuntimeWarning, FutureWarning, DeprecationWarning)):
            text = f"internal numerical or library warning ({w.category.__name__}: {text})"
        if text in seen or issubclass(w.category, (DeprecationWarning, PendingDeprecationWarning)):
            continue
        seen.add(text)
        err.write(f"camplan: warning: {text}\n")
