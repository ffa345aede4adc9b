"""Finished distributions, kept so that the same build is not made twice.

``camplan distribution`` keeps what every build from logs made (the ``.npz``'s bytes, the
warnings and the summary it printed) in ``$XDG_CACHE_HOME/camplan/builds/``
(``~/.cache/camplan/builds/`` without it), keyed by everything the build depends on:

- camplan's own code (the size and modification time of every module of
  ``camplan.core``), its version, Python's and numpy's;
- the command's options, except those that say where the output goes and how it is
  printed (:data:`NOT_KEYED`; an option this module does not know makes a build that is
  not kept, :data:`KEYED` lists the others);
- every input as given and its identity on disk (device, inode, size, modification and
  change times in ns: the file is the same while all five are; see
  :meth:`camplan.core.logs.samplecache.SampleCache.identity`).

The same build again is served from the record: the file is written (atomically) with the
kept bytes, the warnings and the summary are printed as the build printed them, and
neither numpy nor the logs are read. When a build reads a log (its samples were not in
the sample cache), the same build for the other colour choices (``all``, ``yellow``,
``blue``) is kept too, binned from the samples in memory: a few hundredths of a second
beside the seconds of reading. (A build from cached samples keeps itself only: it takes
a fraction of a second, and so would the others.) A record is kept only when no input
changed while it was built.

A record is one file ending in the sha256 of everything before it; one that does not
check out (damaged, truncated, another format, another key) is removed and the build
is made. At most :data:`MAX_RECORDS` records are kept, the least recently used removed
first. ``--no-cache`` uses neither cache. Failing to write a record (a read-only or full
disk) never fails a build.

This module imports no numpy: serving a build costs the interpreter's start and a copy.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import struct
import sys

from camplan.core._io import atomic_open
from camplan.core._version import __version__
from camplan.core.logs.cachehome import cache_folder, remove_stale_temporaries

#: Bumped whenever a record's layout or meaning changes: older records are not read.
FORMAT = 1
MAGIC = b"CAMPLAN-BUILD\n"
SUFFIX = ".build"
#: The records kept (a Division A distribution's is 20-30 kB), and their bytes at most.
MAX_RECORDS = 200
MAX_BYTES = 256 << 20
#: A larger record is not one of camplan's.
MAX_RECORD_BYTES = 1 << 28
#: The options of ``camplan distribution`` that the result depends on.
KEYED = ("preset", "set", "grid_step", "team", "mirror", "source", "all_time", "rate", "sigma")
#: Its options that change where the result goes, how it is printed or how it is made
#: (``jobs``: the same result in any number of processes), not what it is.
NOT_KEYED = ("command", "func", "pictures", "build_key", "logs", "out", "json", "quiet", "jobs",
             "no_cache",
             "png", "csv")  # fmt: skip
#: The colour choices of ``--team`` whose builds are kept beside the one asked for.
COLOURS = ("all", "yellow", "blue")


def default_root():
    return cache_folder("builds")


def code_fingerprint(*roots) -> str:
    """The sha256 of what camplan's results depend on besides the inputs: the size and
    modification time (ns) of every module under ``roots`` (default: the folders of
    ``camplan.core`` and of ``camplan.resources``, which holds the log messages' decoders),
    camplan's version, Python's, and the libraries' (:data:`LIBRARIES`, by the file that
    starts each: an upgrade writes it again)."""
    if not roots:
        import camplan.core
        import camplan.resources

        roots = tuple(os.path.dirname(os.path.abspath(m.__file__ or ""))
                      for m in (camplan.core, camplan.resources))  # fmt: skip
    parts = [__version__, sys.version, *map(_library_stamp, LIBRARIES)]
    for root in roots:
        parts.append(f"root {len(parts)}")
        for folder, dirs, files in os.walk(root):
            dirs[:] = sorted(d for d in dirs if d != "__pycache__")
            for name in sorted(files):
                if name.endswith(".py"):
                    full = os.path.join(folder, name)
                    st = os.stat(full)
                    rel = os.path.relpath(full, root)
                    parts.append(f"{rel}:{st.st_size}:{st.st_mtime_ns}")
    return hashlib.sha256("\n".join(parts).encode("utf-8", "surrogateescape")).hexdigest()


#: The libraries a distribution is built with (reading, decoding, binning).
LIBRARIES = ("numpy", "google.protobuf", "numba", "isal")


def _library_stamp(name: str) -> str:
    """A library's first file, its size and modification time (not importing it)."""
    import importlib.util

    try:
        spec = importlib.util.find_spec(name)
    except (ImportError, ValueError):
        spec = None
    if spec is None or not spec.origin:
        return f"{name}: none"
    try:
        st = os.stat(spec.origin)
    except OSError:
        return f"{name}: {spec.origin}"
    return f"{name}: {spec.origin}:{st.st_size}:{st.st_mtime_ns}"


def inputs_identity(logs) -> list | None:
    """Every input as given, where it really is, and its identity; None when one is not
    a regular file (nothing is kept for it)."""
    from camplan.core._io import file_identity

    out = []
    for given in logs:
        ident = file_identity(given)
        if ident is None:
            return None
        out.append({"given": str(given), "real": os.path.realpath(given), "file": ident})
    return out


def build_key(args, code: str | None = None) -> dict | None:
    """The key of the build that ``camplan distribution``'s ``args`` ask for, or None when
    it is not kept (``--no-cache``, a ``--png`` or ``--csv`` asked for, an input that is not
    a regular file, an option this module does not know)."""
    given = vars(args)
    if given.get("no_cache") or given.get("png") or given.get("csv"):
        return None
    if set(given) - set(KEYED) - set(NOT_KEYED):
        return None
    inputs = inputs_identity(given.get("logs") or ())
    if not inputs:
        return None
    options = {name: given.get(name) for name in KEYED}
    return {"format": FORMAT, "code": code or code_fingerprint(), "options": options,
            "inputs": inputs}  # fmt: skip


class BuildCache:
    """The records in ``root`` (default :func:`default_root`)."""

    def __init__(self, root=None, max_records: int = MAX_RECORDS, max_bytes: int = MAX_BYTES):
        from pathlib import Path

        self.root = Path(root) if root is not None else default_root()
        self.max_records = int(max_records)
        self.max_bytes = int(max_bytes)

    @staticmethod
    def _tag(key: dict) -> str:
        text = json.dumps(key, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode("utf-8", "surrogateescape")).hexdigest()[:32]

    def record_path(self, key: dict):
        return self.root / f"{self._tag(key)}{SUFFIX}"

    def get(self, key: dict) -> tuple[dict, bytes] | None:
        """(what the build printed, the ``.npz``'s bytes) kept for ``key``, or None. A
        record that does not check out is removed."""
        import stat

        p = self.record_path(key)
        try:
            st = os.stat(p)
        except OSError:
            return None
        try:
            if not stat.S_ISREG(st.st_mode) or st.st_size > MAX_RECORD_BYTES:
                raise ValueError("not a record")
            with open(p, "rb") as fh:
                data = fh.read(st.st_size + 1)
            head, payload = _parse(data)
            if head.get("key") != json.loads(json.dumps(key)):
                raise ValueError("another build's record")
        except (OSError, ValueError, UnicodeDecodeError, RecursionError):
            if stat.S_ISREG(st.st_mode):
                with contextlib.suppress(OSError):
                    p.unlink()
            return None
        with contextlib.suppress(OSError):
            os.utime(p)  # the least recently used are removed first
        return head, payload

    def put(self, key: dict, printed: dict, payload: bytes) -> bool:
        """Keep a build; False when it could not be written (never an error)."""
        head = {**printed, "format": FORMAT, "key": key, "size": len(payload)}
        text = json.dumps(head, separators=(",", ":"), allow_nan=False).encode("utf-8")
        body = MAGIC + struct.pack("<Q", len(text)) + text + payload
        data = body + hashlib.sha256(body).digest()
        if len(data) > MAX_RECORD_BYTES:
            return False
        p = self.record_path(key)
        try:
            self.root.mkdir(parents=True, exist_ok=True)
            # the one atomic writer: an unpredictable temporary name made with O_EXCL, the
            # record's own name replaced (a link planted there is replaced, not followed)
            with atomic_open(p, "wb", follow=False) as fh:
                fh.write(data)
        except (OSError, ValueError):  # a full or read-only disk: never the build's failure
            return False
        self.evict(keep=p)
        return True

    def evict(self, keep=None) -> None:
        """Remove the least recently used records beyond :attr:`max_records` records or
        :attr:`max_bytes` bytes (never ``keep``, the one just written), and what a killed
        process left."""
        remove_stale_temporaries(self.root, f".*{SUFFIX}.*.tmp")
        try:
            found = []
            for entry in os.scandir(self.root):
                if entry.name.endswith(SUFFIX) and entry.is_file(follow_symlinks=False):
                    st = entry.stat(follow_symlinks=False)
                    found.append((st.st_mtime_ns, st.st_size, entry.path))
        except OSError:
            return
        found.sort()
        count, size = len(found), sum(f[1] for f in found)
        keep = None if keep is None else os.path.realpath(keep)
        for _, nbytes, path in found:
            if count <= self.max_records and size <= self.max_bytes:
                break
            if os.path.realpath(path) == keep:
                continue
            with contextlib.suppress(OSError):
                os.unlink(path)
                count, size = count - 1, size - nbytes


def _parse(data: bytes) -> tuple[dict, bytes]:
    n = len(MAGIC)
    if len(data) < n + 8 + 32 or not data.startswith(MAGIC):
        raise ValueError("not a record")
    body, digest = data[:-32], data[-32:]
    if hashlib.sha256(body).digest() != digest:
        raise ValueError("damaged")
    (size,) = struct.unpack("<Q", body[n : n + 8])
    if size > len(body) - n - 8:
        raise ValueError("truncated head")
    head = json.loads(body[n + 8 : n + 8 + size].decode("utf-8"))
    payload = body[n + 8 + size :]
    if not isinstance(head, dict) or head.get("format") != FORMAT:
        raise ValueError("another format")
    if head.get("size") != len(payload) or not isinstance(head.get("doc"), dict):
        raise ValueError("inconsistent")
    if not isinstance(head.get("warnings"), list) or not isinstance(head.get("read"), list):
        raise ValueError("inconsistent")
    return head, payload
