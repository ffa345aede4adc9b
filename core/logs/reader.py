"""Streaming reader of SSL game logs (``.log`` and ``.log.gz``).

Format (all integers big-endian): the 12 bytes ``SSL_LOG_FILE``, an int32
version (1), then messages to the end of the file, each an int64 receiver
timestamp (ns since the Unix epoch), an int32 message type, an int32 payload
size and the payload. gzip is recognised by its magic bytes, not the name.

Memory stays flat: the file is read in buffers of about 256 kB, each framed at once
(:meth:`LogReader.frame_blocks`, by the kernel of :mod:`camplan.core.kernels.framing`); a
buffer lives while a message of it is still wanted, and payloads camplan does not
read (blank, index) are skipped in chunks. A message larger than a buffer is read
whole, up to :data:`MAX_PAYLOAD`.

Damage never ends in a traceback. A file that cannot be a log (empty, wrong
magic, unknown version) raises :class:`LogError`. Damage further in -- a
truncated message, a size field larger than what is left or absurdly large,
an impossible header, gzip damage -- ends reading at that byte offset with a
warning naming it (``LogReader.warnings``); what was read before stays usable.
An undecodable payload is skipped and counted.
"""

from __future__ import annotations

import gzip
import hashlib
import io
import os
import re
import struct
import zlib
from collections import Counter
from collections.abc import Iterator
from pathlib import Path
from typing import NamedTuple

import numpy as np

from camplan.core.errors import FileFormatError
from camplan.core.system import input_kind_problem, interrupts_deferred

MAGIC = b"SSL_LOG_FILE"
SUPPORTED_VERSIONS = (1,)
GZIP_MAGIC = b"\x1f\x8b"
_HEADER = struct.Struct(">qii")


class _GzipStream:
    """A gzip stream read incrementally (members one after another, as gzip does): each
    chunk of compressed input gives what it can, so that a truncated or damaged file
    yields everything before the damage, then raises (EOFError: it ends early; the
    module's error: bad data). Each member's header is read here and its deflate data
    inflated raw, so that a trailer whose CRC or length does not match what was inflated
    loses nothing: the data is kept and :attr:`trailer_problems` says so. The same code for
    python-isal's inflater (measured: 2.4x the standard zlib's speed on a simulated log;
    zlib-ng's 1.9x) and zlib's."""

    MAX_OUT = 1 << 20  # decompressed bytes per call at most (a zero run stays bounded)

    def __init__(self, fileobj, zmod):
        self.f = fileobj
        self.z = zmod
        self.d = None  # the raw inflater of the member being read (None: at a header)
        self.tail = b""  # compressed input not consumed yet
        self.started = False
        self.crc = 0
        self.size = 0
        self.members = 0
        self.trailer_problems: list[str] = []

    def _more(self) -> bool:
        data = self.f.read1(1 << 14)  # small: damage loses at most this much
        if data:
            self.tail += data
        return bool(data)

    def _header(self) -> bool:
        """Read a member's header from the input; False at a clean end (nothing but zeros
        left). Raises the module's error for a header that is not gzip's, EOFError when
        the input ends inside one."""
        while True:
            rest = self.tail.lstrip(b"\x00")
            if rest or not self._more():
                break
        if not rest:
            if self.members == 0 and self.started:
                raise EOFError("the compressed stream ends early")
            return False
        self.tail = rest
        while True:
            got = _gzip_header_length(self.tail)
            if got is not None:
                break
            if not self._more():
                raise EOFError("the compressed stream ends early (in a member's header)")
        if got < 0:
            raise zlib.error("not a gzip member header")
        self.tail = self.tail[got:]
        self.d = self.z.decompressobj(-15)
        self.crc, self.size = 0, 0
        return True

    def _trailer(self, rest: bytes) -> None:
        """The member's 8-byte trailer (CRC32, length mod 2^32) after its deflate data."""
        while len(rest) < 8:
            data = self.f.read1(1 << 14)
            if not data:
                raise EOFError("the compressed stream ends early (in a member's trailer)")
            rest += data
        crc, size = struct.unpack("<II", rest[:8])
        self.members += 1
        if crc != self.crc or size != self.size & 0xFFFFFFFF:
            what = "CRC" if crc != self.crc else "length"
            self.trailer_problems.append(
                f"member {self.members}'s trailer {what} does not match the data inflated "
                f"({self.size} bytes); the data is kept"
            )
        self.tail = rest[8:]
        self.d = None

    def read1(self, n: int = -1) -> bytes:
        want = self.MAX_OUT if n is None or n < 0 else max(1, min(n, self.MAX_OUT))
        while True:
            if self.d is None:
                if not self.started and not self.tail and not self._more():
                    return b""
                self.started = True
                if not self._header():
                    return b""
            if not self.tail and not self._more():
                raise EOFError("the compressed stream ends early")
            data, self.tail = self.tail, b""
            out = self.d.decompress(data, want)
            self.tail = self.d.unconsumed_tail
            if out:
                self.crc = self.z.crc32(out, self.crc)
                self.size += len(out)
            if self.d.eof:
                rest = self.d.unused_data + self.tail
                self.tail = b""
                self._trailer(rest)
            if out:
                return out


def _gzip_header_length(buf: bytes) -> int | None:
    """The length of the gzip member header at the start of ``buf`` (RFC 1952), None
    when ``buf`` ends inside it, -1 when it is not one."""
    if len(buf) < 10:
        return None if GZIP_MAGIC.startswith(buf[:2]) else -1
    if buf[:2] != GZIP_MAGIC or buf[2] != 8:
        return -1
    flags = buf[3]
    pos = 10
    if flags & 4:  # FEXTRA
        if len(buf) < pos + 2:
            return None
        pos += 2 + int.from_bytes(buf[pos : pos + 2], "little")
    for bit in (8, 16):  # FNAME, FCOMMENT: zero-terminated
        if flags & bit:
            end = buf.find(b"\x00", pos)
            if end < 0:
                return None
            pos = end + 1
    if flags & 2:  # FHCRC
        pos += 2
    return pos if len(buf) >= pos else None


def _gzip_module():
    """The inflater: python-isal's where it is installed, else zlib (the fallback).
    Returns (module, the exception types its damage raises)."""
    try:
        from isal import isal_zlib

        return isal_zlib, (isal_zlib.error,)
    except ImportError:  # pragma: no cover - the standard module is the fallback
        return zlib, ()


_ZMOD, _GZIP_ERRORS = _gzip_module()
GZIP_READER = "zlib" if _ZMOD is zlib else "isal"
_NONZERO = re.compile(rb"[^\x00]")

#: Message types (ssl-go-tools numbering).
BLANK, UNKNOWN, VISION_2010, REFEREE, VISION_2014, TRACKER, INDEX = range(7)
VISION_TYPES = (UNKNOWN, VISION_2010, VISION_2014)
TYPE_NAMES = {
    BLANK: "blank",
    UNKNOWN: "unknown",
    VISION_2010: "vision-2010",
    REFEREE: "referee",
    VISION_2014: "vision-2014",
    TRACKER: "tracker",
    INDEX: "index",
}
#: Messages framed per kernel call at most (a buffer of 256 kB holds about a thousand).
FRAMES_PER_CALL = 2048
#: ``FrameBlock.cam`` of a message that is not vision, and of one whose envelope the
#: protobuf runtime must read (geometry, damage, anything unusual); a plain detection
#: frame of the legacy (2010) stream from camera c is ``LEGACY0 - c``.
NOT_VISION, ASK, LEGACY0 = -1, -2, -3
#: Largest payload read into memory; a real message is a few kB. Larger ones are damage.
MAX_PAYLOAD = 64 << 20
#: Message types above this are taken as garbage, not as a newer type to skip.
MAX_PLAUSIBLE_TYPE = 1 << 16
#: This many undecodable payloads in a row mean the reader has lost the framing.
MAX_UNDECODABLE_RUN = 50


class LogError(FileFormatError):
    """The file cannot be an SSL log at all (empty, wrong magic or version, unreadable)."""


class LogMessage(NamedTuple):
    timestamp_ns: int
    type: int
    offset: int  # byte offset of the message header (in the decompressed stream)
    payload: bytes


class FrameBlock:
    """Messages framed from one buffer, as parallel lists: ``ts``, ``type``, ``offset``
    (of the message in the stream), ``cam`` (the camera of a plain vision-2014 detection
    frame, ``LEGACY0 - camera`` of a plain legacy one, else :data:`ASK` or
    :data:`NOT_VISION`: see :mod:`camplan.core.kernels.framing`),
    ``run_end`` (where the run of plain detection frames with timestamps that never go back
    that starts at a message ends). A payload is sliced from the buffer only when asked for
    (:meth:`frame`)."""

    __slots__ = ("buf", "ts", "type", "offset", "_start", "_size", "cam", "run_end", "arrays",
                 "type_array", "view")  # fmt: skip

    def __init__(self, buf, ts, mtype, offset, start, size, cam, run_end, arrays=None,
                 type_array=None, view=None):  # fmt: skip
        self.buf = buf
        # (payload start, size, ts, offset, cam) and the types as int64 arrays and the
        # buffer as uint8, for the kernels (a block the framing kernel framed; None for a
        # block of one)
        self.arrays = arrays
        self.type_array = type_array
        self.view = view
        self.ts = ts
        self.type = mtype
        self.offset = offset
        self._start = start
        self._size = size
        self.cam = cam
        self.run_end = run_end

    def __len__(self) -> int:
        return len(self.ts)

    def __iter__(self):
        """The messages as (timestamp_ns, type, offset, payload) tuples."""
        for k in range(len(self.ts)):
            yield self.frame(k)

    def frame(self, k: int) -> tuple:
        """Message k as (timestamp_ns, type, offset, payload)."""
        p = self._start[k]
        return self.ts[k], self.type[k], self.offset[k], self.buf[p : p + self._size[k]]


_KERNEL: list = []


def _framing_kernel():
    """The framing kernel, imported and loaded on first use (numba is not needed before a
    log is read); Ctrl-C waits until it is loaded (an interrupt inside numba's loading
    can crash the process)."""
    if not _KERNEL:
        with interrupts_deferred():
            from camplan.core.kernels.framing import frame_buffer, run_ends

            empty = np.frombuffer(bytes(16), np.uint8)  # read-only, as the reader's buffers
            frame_buffer(empty, 0, 16, MAX_PAYLOAD, *(np.empty(1, np.int64) for _ in range(6)))
            run_ends(*(np.zeros(1, np.int64) for _ in range(2)), 0, np.zeros(1, np.int64))
            _KERNEL.extend((frame_buffer, run_ends))
    return _KERNEL[0]


class _HashingRaw(io.RawIOBase):
    """A raw file that feeds every byte read into a sha256 and counts them."""

    def __init__(self, fh):
        self.fh = fh
        self.sha = hashlib.sha256()
        self.pos = 0
        self.hashing = True

    def readable(self):
        return True

    def readinto(self, b):
        n = self.fh.readinto(b)
        if n:
            if self.hashing:
                self.sha.update(memoryview(b)[:n])
            self.pos += n
        return n

    def close(self):
        self.fh.close()
        super().close()


class LogReader:
    """Reads one log file as a stream of :class:`LogMessage`.

    Attributes after (or during) :meth:`messages`: ``by_type`` (complete messages
    read per type), ``warnings`` (strings naming byte offsets), ``undecodable``
    (per type), ``bytes_read`` and ``total_bytes`` (of the file on disk, for progress).
    """

    def __init__(self, path):
        self.path = Path(path)
        problem = input_kind_problem(self.path)
        if problem:
            raise LogError(self.path, problem)
        try:
            self.total_bytes = os.path.getsize(self.path)
            raw = open(self.path, "rb", buffering=0)  # noqa: SIM115 - closed in close()
        except FileNotFoundError:
            raise LogError(self.path, "no such file") from None
        except OSError as e:
            raise LogError(self.path, f"cannot be opened ({e.strerror})") from None
        self._raw = _HashingRaw(raw)
        self._known_sha256: str | None = None
        self._buffered = io.BufferedReader(self._raw, 1 << 16)
        head = self._buffered.peek(2)[:2]
        self.compressed = head == GZIP_MAGIC
        # Both kinds are read in chunks into our own buffer (for gzip with read1), so that
        # damage further on never takes with it the data read before it.
        self._gz = _GzipStream(self._buffered, _ZMOD) if self.compressed else None
        self._chunk = self._gz.read1 if self._gz is not None else self._buffered.read1
        self._chunk_size = 1 << 18
        self._buf = b""
        self._pos = 0
        self._damage = None
        self._eof = False
        self.by_type: Counter = Counter()
        self.undecodable: Counter = Counter()
        self.unknown_types: Counter = Counter()
        self.warnings: list[str] = []
        self.offset = 0  # in the (decompressed) stream
        self.version = None
        self._finished = False
        self._check_header()

    # -- low level ---------------------------------------------------------------------------
    def _fill(self, n: int) -> bool:
        """Make n bytes available at self._pos; False at the end of the data (or damage)."""
        have = len(self._buf) - self._pos
        if have >= n:
            return True
        parts = [self._buf[self._pos :]]
        while have < n and not self._eof:
            try:
                chunk = self._chunk(max(self._chunk_size, n - have))
            except (EOFError, zlib.error, gzip.BadGzipFile, OSError, *_GZIP_ERRORS) as e:
                if isinstance(e, EOFError):
                    self._damage = "the compressed stream ends early (gzip file truncated)"
                else:
                    self._damage = f"gzip data is damaged ({e})"
                self._eof = True
                break
            if not chunk:
                self._eof = True
                break
            parts.append(chunk)
            have += len(chunk)
        self.offset += self._pos
        self._buf = b"".join(parts)  # one copy, however many chunks it took
        self._pos = 0
        return have >= n

    def _damage_text(self, at: int) -> str:
        return (
            f"{self._damage} at byte offset {at} of the decompressed stream "
            f"(about byte {self._raw.pos} of the file)"
        )

    def _read(self, n: int) -> bytes:
        """Up to n bytes from the stream (used for the file header)."""
        self._fill(n)
        out = self._buf[self._pos : self._pos + n]
        self._pos += len(out)
        return out

    def _check_header(self) -> None:
        head = self._read(16)
        if self._damage and len(head) < 16:
            self.close()
            raise LogError(self.path, f"not a readable log: {self._damage_text(len(head))}")
        if not head:
            self.close()
            raise LogError(self.path, "empty file: not an SSL log")
        if head[:12] != MAGIC[: len(head[:12])] or len(head) < 12:
            self.close()
            raise LogError(
                self.path,
                f"not an SSL log: starts with {head[:12]!r}, expected {MAGIC!r} at byte offset 0",
            )
        if len(head) < 16:
            self.close()
            raise LogError(self.path, "truncated in the file header (byte offset 12): no version")
        (self.version,) = struct.unpack(">i", head[12:16])
        if self.version not in SUPPORTED_VERSIONS:
            self.close()
            raise LogError(
                self.path,
                f"log format version {self.version} at byte offset 12 "
                f"is not supported (supported: {SUPPORTED_VERSIONS})",
            )

    @property
    def bytes_read(self) -> int:
        """Bytes of the file on disk consumed so far (compressed bytes for .gz)."""
        return self._raw.pos

    # -- messages ----------------------------------------------------------------------------
    def messages(self) -> Iterator[LogMessage]:
        """Every complete message, in file order, until the end or the first damage."""
        for frame in self.frames():
            yield LogMessage(*frame)

    def frames(self) -> Iterator[tuple]:
        """As :meth:`messages`, as plain (timestamp_ns, type, offset, payload) tuples (faster)."""
        for block in self.frame_blocks():
            yield from block

    def frame_blocks(self) -> Iterator[FrameBlock]:
        """As :meth:`frames`, as :class:`FrameBlock`: the framing of a whole buffer at once.

        The messages camplan reads (types 1 to 5) that lie whole in the buffer are framed by
        the kernel (:mod:`camplan.core.kernels.framing`, :data:`FRAMES_PER_CALL` a call), which
        also reads the camera of each plain vision-2014 detection frame; anything else
        (the end of the buffer, zeros, blank and index messages, unknown types, damage)
        goes through the careful path one at a time, as a block of one. ``self.offset`` is
        the stream offset of ``self._buf[0]``; a message starts at
        ``self.offset + self._pos``.
        """
        kernel = _framing_kernel()
        by_type = self.by_type
        where = " of the decompressed stream" if self.compressed else ""
        while True:
            buf, pos, end = self._buf, self._pos, len(self._buf)
            if end - pos >= 16:
                # every whole message of the buffer, FRAMES_PER_CALL at a time (the block is
                # the buffer's, as the message counts and progress have always been)
                view = np.frombuffer(buf, np.uint8)
                parts = []
                while True:
                    cap = min((end - pos) // 16, FRAMES_PER_CALL)
                    if cap <= 0:
                        break
                    arrays = [np.empty(cap, np.int64) for _ in range(6)]
                    k, pos = kernel(view, pos, end, MAX_PAYLOAD, *arrays)
                    if k:
                        parts.append([a[:k] for a in arrays])
                    if k < cap:
                        break
                k = sum(len(p[0]) for p in parts)
                if k:
                    ts, mtype, start, size, cam, run_end = (
                        np.concatenate([p[q] for p in parts]) if len(parts) > 1 else parts[0][q]
                        for q in range(6)
                    )
                    if len(parts) > 1:  # a run may go on across two calls
                        _KERNEL[1](ts, cam, k, run_end)
                    self._pos = pos
                    for t, c in enumerate(np.bincount(mtype, minlength=TRACKER + 1).tolist()):
                        if c:
                            by_type[t] += c
                    offset = start + self.offset
                    first = start + 16
                    yield FrameBlock(
                        buf,
                        ts.tolist(),
                        mtype.tolist(),
                        offset.tolist(),
                        first.tolist(),
                        size.tolist(),
                        cam.tolist(),
                        run_end.tolist(),
                        (first, size, ts, offset, cam),
                        mtype,
                        view,
                    )
            if len(self._buf) - self._pos < 16 and not self._fill(16):
                left = len(self._buf) - self._pos
                at = self.offset + self._pos
                if self._damage:
                    self._warn(self._damage_text(at + left))
                elif left:
                    self._warn(
                        f"truncated message header at byte offset {at}{where} ({left} of 16 bytes)"
                    )
                break
            pos = self._pos
            start = self.offset + pos
            ts, mtype, size = _HEADER.unpack_from(self._buf, pos)
            if ts == 0 and mtype == 0 and size == 0:
                # Zeros where a message should start (a pre-allocated or zero-filled
                # file): skipped in whole headers, in one step however long, and named.
                zeros = self._skip_zeros()
                self._warn(
                    f"{zeros} zero bytes from byte offset {start}{where} (no messages: "
                    "zero padding or a zero-filled tail); skipped"
                )
                continue
            if mtype < 0 or mtype > MAX_PLAUSIBLE_TYPE or size < 0 or ts < 0:
                self._warn(
                    f"garbage at byte offset {start}{where}: impossible message "
                    f"header (timestamp {ts}, type {mtype}, size {size}); reading "
                    f"stopped{self._left_unread(start)}"
                )
                break
            if not self.compressed and start + 16 + size > self.total_bytes:
                self._warn(
                    f"message at byte offset {start} claims {size} payload bytes but "
                    f"only {self.total_bytes - start - 16} are left; reading stopped"
                    f"{self._left_unread(start)}"
                )
                break
            if mtype in (BLANK, INDEX):
                if not self._skip_payload(start, size, where):
                    break
                by_type[mtype] += 1
                continue
            if size > MAX_PAYLOAD:
                self._warn(
                    f"message at byte offset {start}{where} claims {size} payload "
                    f"bytes, more than the limit of {MAX_PAYLOAD}; reading stopped"
                    f"{self._left_unread(start)}"
                )
                break
            end = pos + 16 + size
            if end > len(self._buf):
                if not self._fill(16 + size):
                    got = len(self._buf) - self._pos - 16
                    if self._damage:
                        self._warn(self._damage_text(self.offset + len(self._buf)))
                    else:
                        self._warn(
                            f"message at byte offset {start}{where} truncated: "
                            f"{got} of {size} payload bytes"
                        )
                    break
                pos = self._pos
                end = pos + 16 + size
            payload = self._buf[pos + 16 : end]
            self._pos = end
            by_type[mtype] += 1
            if mtype > INDEX:
                self.unknown_types[mtype] += 1
            yield FrameBlock(payload, [ts], [mtype], [start], [0], [size], [ASK], [0])
        if self._gz is not None:  # a damaged trailer: said, the data it closed kept
            for problem in self._gz.trailer_problems:
                self._warn(f"gzip: {problem}")
        self._finished = True

    def _skip_zeros(self) -> int:
        """Consume 16-byte blocks of zeros from self._pos; returns how many bytes."""
        skipped = 0
        while True:
            buf, pos = self._buf, self._pos
            m = _NONZERO.search(buf, pos)
            end = len(buf) if m is None else m.start()
            whole = (end - pos) // 16 * 16
            self._pos += whole
            skipped += whole
            if m is not None:
                return skipped  # the next header has a byte that is not zero
            if not self._fill(16):  # the zeros left (under 16) and more data, if any
                return skipped

    def _skip_payload(self, start: int, size: int, where: str) -> bool:
        """Consume a payload camplan does not read without holding it in memory."""
        self._pos += 16
        left = size
        while left:
            avail = len(self._buf) - self._pos
            if avail == 0 and not self._fill(1):
                if self._damage:
                    self._warn(self._damage_text(self.offset + self._pos))
                else:
                    self._warn(
                        f"message at byte offset {start}{where} truncated: "
                        f"{size - left} of {size} payload bytes"
                    )
                return False
            take = min(left, len(self._buf) - self._pos)
            self._pos += take
            left -= take
        return True

    def _left_unread(self, start: int) -> str:
        """' (the last 1.9 MB, 90 % of the file, not read)': how much of an uncompressed
        file a stop at ``start`` leaves out, so that a warning says what it costs."""
        left = self.total_bytes - start
        if self.compressed or left <= 0 or self.total_bytes <= 0:
            return ""
        size = f"{left / 1e6:.3g} MB" if left >= 1e6 else f"{left} bytes"
        pct = 100 * left / self.total_bytes
        share = f"{pct:.0f} %" if pct >= 1 else "under 1 %"
        return f" (the last {size}, {share} of the file, not read)"

    def _warn(self, text: str) -> None:
        self.warnings.append(f"{self.path}: {text}")

    def sha256(self) -> str:
        """sha256 of the whole file on disk (reads what is left unread)."""
        if self._known_sha256 is not None:
            return self._known_sha256
        while self._raw.readinto(bytearray(1 << 20)):
            pass
        return self._raw.sha.hexdigest()

    def known_sha256(self, sha256: str) -> None:
        """The file's sha256, computed just before by the caller: not computed again."""
        self._known_sha256 = sha256
        self._raw.hashing = False

    def close(self) -> None:
        try:
            self._raw.close()
        except OSError:
            pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


# -- damage while decoding (the decoding itself: camplan.core.logs.messages) -----------------
class Undecodable:
    """Counts the undecodable payloads of a reader and says when there are so many in a
    row that the framing is lost. Type 1 (unknown) is tried as a vision packet: when it is
    not one it is counted apart and never ends reading."""

    def __init__(self, reader: LogReader):
        self.reader = reader
        self.run = 0
        self.first: int | None = None

    def bad(self, mtype: int, offset: int) -> bool:
        """Count one; True when reading must stop."""
        self.reader.undecodable[mtype] += 1
        if mtype == UNKNOWN:
            return False
        if self.first is None:
            self.first = offset
        self.run += 1
        if self.run >= MAX_UNDECODABLE_RUN:
            self.reader._warn(
                f"{self.run} undecodable payloads in a row up to byte offset "
                f"{offset}: the rest is taken as garbage; reading stopped"
            )
            return True
        return False

    def later(self, mtype: int, offset: int) -> None:
        """A payload found undecodable after its envelope was read (never ends reading)."""
        self.reader.undecodable[mtype] += 1
        if mtype != UNKNOWN and self.first is None:
            self.first = offset

    def finish(self) -> None:
        bad = sum(n for t, n in self.reader.undecodable.items() if t != UNKNOWN)
        if bad:
            self.reader._warn(
                f"{bad} undecodable payload(s) skipped (first at byte offset {self.first})"
            )


class LogWriter:
    """Writes an SSL log (used by tests, and by anyone who wants to cut or make a log)."""

    def __init__(self, path, compress: bool = False, version: int = 1):
        self.path = Path(path)
        self._fh = (
            gzip.open(self.path, "wb", compresslevel=1) if compress else open(self.path, "wb")
        )  # noqa: SIM115 - closed in close()
        self._fh.write(MAGIC + struct.pack(">i", version))

    def write(self, timestamp_ns: int, mtype: int, payload) -> None:
        if not isinstance(payload, (bytes, bytearray)):
            payload = payload.SerializeToString()
        self._fh.write(_HEADER.pack(int(timestamp_ns), int(mtype), len(payload)))
        self._fh.write(payload)

    def close(self) -> None:
        self._fh.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
