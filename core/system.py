"""Atomic file writes: a temporary file beside the target, fsync, then rename."""

from __future__ import annotations

import contextlib
import os
from pathlib import Path


class Terminated(KeyboardInterrupt):
    """SIGTERM (``timeout``, systemd and docker stop all send it), taken as Ctrl-C is: what
    is running stops cleanly (its ``finally`` blocks run, worker processes are stopped);
    the command exits with status 143."""


def terminate_as_interrupt() -> None:
    """From now on SIGTERM raises :class:`Terminated` in the main thread (which a solve
    turns into a cancel, as Ctrl-C): call it in the command's own process only."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        return

    def handler(signum, frame):
        raise Terminated

    signal.signal(signal.SIGTERM, handler)


class OutputError(OSError):
    """An output cannot be written where asked; the message names the output, not a
    temporary file (a CamplanError subclass wraps it at the command line)."""


def file_identity(path) -> dict | None:
    """What the file system says of a regular file (device, inode, size, modification and
    change times in ns; while all five are the same the file has not been written: any
    write moves mtime and ctime, and ctime cannot be set back), or None when ``path`` is
    not one."""
    import stat

    try:
        st = os.stat(path)
    except OSError:
        return None
    if not stat.S_ISREG(st.st_mode):
        return None
    return {"dev": st.st_dev, "ino": st.st_ino, "size": st.st_size,
            "mtime_ns": st.st_mtime_ns, "ctime_ns": st.st_ctime_ns}  # fmt: skip


#: A file whose modification or change time lies this close to now may be written again
#: within the same tick of a coarse clock (1 s on ext2 or HFS+, 2 s on FAT) without its
#: identity moving: nothing is kept by its identity until it has settled (as git does
#: with a "racily clean" file).
SETTLE_NS = 3 * 10**9


def settled(identity: dict | None) -> bool:
    """Whether a :func:`file_identity` is old enough to say that the file is unchanged
    while it stays the same (see :data:`SETTLE_NS`)."""
    import time

    if identity is None:
        return False
    return max(identity["mtime_ns"], identity["ctime_ns"]) <= time.time_ns() - SETTLE_NS


def output_target(path) -> Path:
    """Where writing ``path`` really goes: a symlink's target (the link itself stays), so
    that the link is not replaced by a file. Refuses (OutputError) a target that exists
    and is not a regular file (a device, a FIFO, a directory: camplan would otherwise
    replace ``/dev/null`` with a file, or block), and a folder that does not exist."""
    path = Path(path)
    real = path
    if path.is_symlink():
        try:
            real = Path(os.path.realpath(path, strict=True))
        except FileNotFoundError:  # a link to a file not there yet: written through
            real = Path(os.path.realpath(path))
        except OSError as e:  # a loop of links: there is nothing to write through to
            raise OutputError(
                f"{path}: a symbolic link that cannot be followed ({e.strerror})"
            ) from None
    problem = input_kind_problem(real)
    if problem is not None and real.exists():
        raise OutputError(f"{path}: {problem.replace('reads inputs from', 'writes outputs to')}")
    folder = real.parent if str(real.parent) else Path(".")
    if not folder.is_dir():
        raise OutputError(f"{path}: the folder {folder} does not exist")
    return real


def _staged(path: Path) -> tuple[int, str]:
    """A new temporary file beside ``path``, under an unpredictable name, created with
    O_EXCL (so never through a link or over a file planted at that name): the one way
    camplan starts writing a file. (fd, its name); mode 0600 until set."""
    import tempfile  # (at first use: it and `random` cost start-up)

    directory = path.parent if str(path.parent) else Path(".")
    return tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=directory)


@contextlib.contextmanager
def atomic_open(path, mode: str = "w", follow: bool = True, **kwargs):
    """Open a temporary file that replaces ``path`` only if the block succeeds.

    A crash or an exception inside the block leaves ``path`` as it was, and the
    temporary file is removed (a full disk included: the error names ``path``). The
    target is resolved by :func:`output_target` (``follow`` False: a cache's own record,
    whose name is replaced as it is, never a file a link there points to); the file keeps
    the target's mode, or gets the umask's for a new file.
    """
    shown = Path(path)
    path = output_target(shown) if follow else shown
    try:
        fd, tmp = _staged(path)
    except OSError as e:
        raise OutputError(f"{shown}: cannot be written ({e.strerror})") from None
    try:
        os.chmod(tmp, _mode_for(path) if follow else 0o600)
        with os.fdopen(fd, mode, **kwargs) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except OSError as e:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        if isinstance(e, OutputError):
            raise
        raise OutputError(f"{shown}: cannot be written ({e.strerror or e})") from None
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def _mode_for(path: Path) -> int:
    """The mode the written file gets: the target's own when it exists, else what the
    umask gives a new file (mkstemp's temporary files are 0600)."""
    try:
        return path.stat().st_mode & 0o7777
    except OSError:
        mask = os.umask(0)
        os.umask(mask)
        return 0o666 & ~mask


def atomic_write_files(items) -> list[Path]:
    """Write several files all or nothing: ``items`` is (path, bytes) pairs. Each goes to
    a temporary file beside its target (created with O_EXCL under an unpredictable name),
    with the target's mode or the umask's, flushed and fsynced; only when every one is
    written are they renamed into place. On any error no target is touched, the
    temporary files are removed, and OutputError names the output. Returns the targets."""
    staged: list = []  # (temporary file, target, the path as given)
    shown = None
    try:
        for path, data in items:
            shown = Path(path)
            real = output_target(shown)
            fd, tmp = _staged(real)
            staged.append((tmp, real, shown))
            with os.fdopen(fd, "wb") as fh:
                os.chmod(tmp, _mode_for(real))
                fh.write(data)
                fh.flush()
                os.fsync(fh.fileno())
        for tmp, real, given in staged:
            shown = given  # named if its rename fails
            os.replace(tmp, real)
        return [real for _, real, _ in staged]
    except OSError as e:
        if isinstance(e, OutputError):
            raise
        raise OutputError(f"{shown}: cannot be written ({e.strerror or e})") from None
    finally:
        for tmp, _, _ in staged:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)


def atomic_write_text(path, text: str) -> None:
    with atomic_open(path, "w", encoding="utf-8", newline="") as fh:
        fh.write(text)


def atomic_write_bytes(path, data: bytes) -> None:
    with atomic_open(path, "wb") as fh:
        fh.write(data)


def input_kind_problem(path) -> str | None:
    """Why ``path`` is not a file camplan reads (None: a regular file, or missing, which
    the reader reports itself). A FIFO, a device, a socket or a directory would block or
    never end: every reader refuses them before opening."""
    import stat

    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        return None
    except OSError as e:
        return f"cannot be opened ({e.strerror})"
    if stat.S_ISREG(mode):
        return None
    for test, what in (
        (stat.S_ISDIR, "a directory"),
        (stat.S_ISFIFO, "a FIFO or pipe"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
    ):
        if test(mode):
            return f"is {what}, not a regular file (camplan reads inputs from files)"
    return "is not a regular file (camplan reads inputs from files)"


def read_limited(path, limit: int) -> bytes:
    """The file's bytes, refusing (ValueError) a file larger than ``limit`` bytes without
    reading more than limit + 1 of them."""
    parts: list = []
    got = 0
    with open(path, "rb") as fh:  # by pieces: one read(limit + 1) would allocate all of it
        while got <= limit:
            piece = fh.read(min(1 << 20, limit + 1 - got))
            if not piece:
                break
            parts.append(piece)
            got += len(piece)
    data = b"".join(parts)
    if len(data) > limit:
        raise ValueError(f"is larger than the limit of {limit} bytes for this kind of file")
    return data


def strict_json(obj, indent: int | None = 2) -> str:
    """``obj`` as strict JSON: a number that is not finite (NaN, Infinity, from a log's
    calibration or a failed fit) is written as null, never as the NaN that strict
    parsers refuse; bytes (an unreadable string from a log) as text."""
    import json
    import math

    def clean(o):
        if isinstance(o, float):
            return o if math.isfinite(o) else None
        if isinstance(o, dict):
            return {str(k) if not isinstance(k, str) else k: clean(v) for k, v in o.items()}
        if isinstance(o, (list, tuple)):
            return [clean(v) for v in o]
        if isinstance(o, bytes):
            return o.decode("utf-8", "replace")
        if hasattr(o, "item") and hasattr(o, "dtype"):  # a numpy scalar
            return clean(o.item())
        return o

    return json.dumps(clean(obj), indent=indent, allow_nan=False)


@contextlib.contextmanager
def interrupts_deferred():
    """Ctrl-C (SIGINT) held back for the duration, then raised (KeyboardInterrupt) at its
    end: for work that an interrupt in the middle would leave broken (numba loading a
    compiled kernel through ctypes callbacks can crash the process). In the main thread
    only (Python handles signals there); elsewhere it does nothing."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    got: list = []
    old = signal.signal(signal.SIGINT, lambda signum, frame: got.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)
        if got and old is not signal.SIG_IGN:
            if callable(old):
                old(signal.SIGINT, None)
            else:
                raise KeyboardInterrupt


class ClosedStream:
    """A standard stream the process was started without (``>&-``, ``2>&-``: Python then
    has none): what is written to it is dropped, and ``lost`` says whether anything was.
    The commands' results never depend on it: their files are written all the same."""

    encoding = "utf-8"

    def __init__(self, name: str):
        self.name = name
        self.lost = False

    def write(self, text: str) -> int:
        if text:
            self.lost = True
        return len(text)

    def flush(self) -> None:
        pass

    def isatty(self) -> bool:
        return False

    def writable(self) -> bool:
        return True


class NamedStream:
    """A standard stream that says its name when it cannot be written: a write or flush
    that fails (a full device, ``> /dev/full``) raises :class:`OutputError` naming it
    ("standard output: No space left on device"); a reader gone (BrokenPipeError) goes
    on as it is. ``quiet``: such a failure drops the text instead (standard error: what
    could it be said on?)."""

    def __init__(self, stream, name: str, quiet: bool = False):
        self.stream = stream
        self.name = name
        self.quiet = quiet
        self.failed: OSError | None = None

    def _guard(self, call, *args):
        if self.failed is not None and self.quiet:
            return 0
        try:
            return call(*args)
        except BrokenPipeError:
            raise
        except OSError as e:
            self.failed = e
            if self.quiet:
                return 0
            raise OutputError(f"{self.name}: {e.strerror or e}") from None

    def write(self, text: str) -> int:
        return self._guard(self.stream.write, text)

    def flush(self) -> None:
        self._guard(self.stream.flush)

    def isatty(self) -> bool:
        try:
            return bool(self.stream.isatty())
        except (AttributeError, ValueError, OSError):
            return False

    def __getattr__(self, name):
        return getattr(self.stream, name)


def standard_streams() -> None:
    """A process started without standard output or error (``>&-``) gets a
    :class:`ClosedStream` in its place, so that nothing it does fails for want of one."""
    import sys

    if sys.stdout is None:
        sys.stdout = ClosedStream("standard output")
    if sys.stderr is None:
        sys.stderr = ClosedStream("standard error")
