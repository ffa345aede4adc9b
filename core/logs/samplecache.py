"""The sampled snapshots of a log, and a cache of them on disk.

A distribution is made in two steps: the log is read into its *samples* (at every sample
time, the fresh robots of each colour, with the game state: :class:`LogSamples`), then
the samples are binned with the team, mirroring and running-time options
(``camplan.core.logs.binning.bin_samples``). Reading is the slow step and depends only on
the log and the sampling options (source, rate, staleness), so its result is kept in
``$XDG_CACHE_HOME/camplan/samples/`` (``~/.cache/camplan/samples/`` without it), keyed
by the log's sha256 and those options: another team, mirroring or raster bins the same
samples again without reading the log.

The cache is bounded (:data:`DEFAULT_MAX_BYTES`, or ``CAMPLAN_CACHE_MAX_MB``): after
every new entry the least recently used are removed until it fits. An entry is one file
(written atomically) ending in the sha256 of everything before it; an entry that does
not check out (damaged, truncated, another format, another key, inconsistent arrays)
is never used: it is removed and the log is read again. Failing to write the cache (a
read-only or full disk) never fails a build.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import io
import json
import os
import shutil
import stat
import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from camplan.core.logs.cachehome import (
    cache_folder,
    remove_stale_temporaries,
    sample_cache_max_bytes,
)
from camplan.core.logs.options import MIN_RATE_HZ, SUMMARY_TYPES
from camplan.core.system import atomic_open, file_identity, settled

#: Bumped whenever what the samples contain or mean changes: older entries are not read.
# 2: the 2010 stream read with its own geometry, each frame once; summaries name the
# streams and the referee states
# 3: no serialised field size (the summary's field_geometry says what the log states)
FORMAT = 3
MAGIC = b"CAMPLAN-SAMPLES\n"
#: A larger entry is not a cache entry of camplan's (a match at 10 Hz takes a few MB).
MAX_ENTRY_BYTES = 1 << 31
SUFFIX = ".samples"


class _TooLarge(Exception):
    """An entry written past the cache's bound: not kept."""


_ARRAYS = {
    "group_state": ("<i4", 1),
    "group_colour": ("<i1", 1),
    "group_n": ("<i4", 1),
    "xy": ("<f8", 2),
}


@dataclass
class LogSamples:
    """One log's samples: everything a distribution needs before team choice, mirroring,
    the running-time filter and binning.

    ``states`` lists the distinct game states at sample times, each [referee seen,
    running, yellow team name, blue team name (names None: not given yet),
    blue_team_on_positive_half (None: unknown)]. Every sample time and colour with
    fresh robots is a *group*: its state (``group_state``), colour (``group_colour``,
    0 yellow, 1 blue) and robot count (``group_n``); ``xy`` holds the positions (mm)
    of the groups' robots in order.
    ``summary`` is the log's :class:`~camplan.core.logs.options.LogSummary` as a dict, with
    the warnings found while reading (the first ``reader_warnings`` from the reader).
    """

    options: dict
    summary: dict
    calibrations: dict  # camera id -> [x, y, z] mm
    period_s: float
    states: list
    group_state: np.ndarray
    group_colour: np.ndarray
    group_n: np.ndarray
    xy: np.ndarray
    reader_warnings: int = 0
    decoded: int = 0  # frames decoded while reading (the rest were not needed)

    def check(self) -> str | None:
        """What is inconsistent in the arrays, or None."""
        g = self.group_state.shape
        if self.group_colour.shape != g or self.group_n.shape != g or len(g) != 1:
            return "group arrays of different lengths"
        if self.xy.ndim != 2 or self.xy.shape[1] != 2:
            return "positions are not (n, 2)"
        if g[0] and (self.group_n.min() < 1 or int(self.group_n.sum()) != self.xy.shape[0]):
            return "group sizes do not add up to the positions"
        if g[0] and (self.group_state.min() < 0 or self.group_state.max() >= len(self.states)):
            return "a group's game state is not in the table"
        if g[0] and not np.isin(self.group_colour, (0, 1)).all():
            return "a colour is neither yellow nor blue"
        for s in self.states:
            if not (
                isinstance(s, list)
                and len(s) == 5
                and isinstance(s[0], bool)
                and isinstance(s[1], bool)
                and (s[2] is None or isinstance(s[2], str))
                and (s[3] is None or isinstance(s[3], str))
                and (s[4] is None or isinstance(s[4], bool))
            ):
                return "a game state is malformed"
        if not isinstance(self.summary, dict) or not isinstance(self.summary.get("warnings"), list):
            return "the summary is malformed"
        return None

    # -- bytes ---------------------------------------------------------------------------
    def to_bytes(self, key: dict) -> bytes:
        buf = io.BytesIO()
        self.write_to(buf, key)
        return buf.getvalue()

    def write_to(self, fh, key: dict) -> None:
        """Write the entry to ``fh`` as it goes (the arrays are not copied), ending in the
        sha256 of everything before it."""
        arrays: list = []
        blobs: list = []
        offset = 0
        for name, (dtype, _ndim) in _ARRAYS.items():
            a = np.ascontiguousarray(getattr(self, name), dtype=dtype)
            arrays.append({"name": name, "shape": list(a.shape), "offset": offset})
            blobs.append(memoryview(a).cast("B"))  # type: ignore[arg-type]
            offset += a.nbytes
        head = {
            "format": FORMAT,
            "key": key,
            "arrays": arrays,
            "options": self.options,
            "summary": self.summary,
            "calibrations": {str(k): v for k, v in self.calibrations.items()},
            "period_s": self.period_s,
            "states": self.states,
            "reader_warnings": self.reader_warnings,
            "decoded": self.decoded,
        }
        # NaN and infinities stay what they were (a damaged log's geometry can carry them)
        text = json.dumps(head, separators=(",", ":")).encode()
        sha = hashlib.sha256()
        for part in (MAGIC, struct.pack("<Q", len(text)), text, *blobs):
            sha.update(part)
            fh.write(part)
        fh.write(sha.digest())

    @classmethod
    def from_bytes(cls, data: bytes, key: dict) -> LogSamples:
        """The samples in ``data``; ValueError saying what is wrong when they do not check
        out (damage, another format, another key)."""
        if len(data) < len(MAGIC) + 8 + 32 or not data.startswith(MAGIC):
            raise ValueError("not a camplan samples file")
        mv = memoryview(data)  # views, not copies, of a file that can be tens of MB
        body, digest = mv[:-32], bytes(mv[-32:])
        if hashlib.sha256(body).digest() != digest:
            raise ValueError("its checksum does not match (damaged or truncated)")
        (n,) = struct.unpack_from("<Q", body, len(MAGIC))
        start = len(MAGIC) + 8
        if start + n > len(body):
            raise ValueError("its header runs past the end")
        try:
            head = json.loads(bytes(body[start : start + n]))
        except (ValueError, UnicodeDecodeError) as e:
            raise ValueError(f"its header is not JSON ({e})") from None
        if not isinstance(head, dict) or head.get("format") != FORMAT:
            raise ValueError("another format version")
        if head.get("key") != key:
            raise ValueError("it belongs to another log or other options")
        blob = body[start + n :]
        arrays: dict = {}
        try:
            specs = {a["name"]: a for a in head["arrays"]}
            for name, (dtype, ndim) in _ARRAYS.items():
                a = specs[name]
                shape = tuple(int(v) for v in a["shape"])
                off = int(a["offset"])
                if len(shape) != ndim or min(shape, default=0) < 0 or off < 0:
                    raise ValueError(f"array {name} has a bad shape")
                count = int(np.prod(shape)) if shape else 1
                size = count * np.dtype(dtype).itemsize
                if off + size > len(blob):
                    raise ValueError(f"array {name} runs past the end")
                # read-only views of ``data`` (kept alive by them): no copy
                arrays[name] = np.frombuffer(blob[off : off + size], dtype=dtype).reshape(shape)
            out = cls(
                options=head["options"],
                summary=head["summary"],
                calibrations={
                    int(k): [float(c) for c in v] for k, v in head["calibrations"].items()
                },
                period_s=float(head["period_s"]),
                states=head["states"],
                reader_warnings=int(head["reader_warnings"]),
                decoded=int(head["decoded"]),
                **arrays,
            )
        except (KeyError, TypeError, AttributeError, ValueError) as e:
            raise ValueError(f"its contents are malformed ({e})") from None
        problem = out.check()
        if problem:
            raise ValueError(problem)
        return out


#: The entries a :class:`SampleCache` keeps in memory too (a 200 MB log's take 10 MB).
MEMORY_ENTRIES = 4


def _copied(samples: LogSamples) -> LogSamples:
    """``samples`` with their own summary and states (what a read changes: the path, the
    warnings); the arrays, never written to, are shared."""
    import copy

    return dataclasses.replace(samples, summary=copy.deepcopy(samples.summary),
                               states=copy.deepcopy(samples.states),
                               options=dict(samples.options))  # fmt: skip


def remove_old_builds(folder: Path) -> None:
    """The builds that versions of camplan before kept beside the samples (``builds/``;
    none are made or served now: a build from cached samples takes a fraction of a
    second): removed when the sample cache is next tidied. A link there is left."""
    if folder.is_dir() and not folder.is_symlink():
        shutil.rmtree(folder, ignore_errors=True)


def default_root() -> Path:
    return cache_folder("samples")


#: How the notes the sample cache makes of itself begin (an entry not used, a record of a
#: file's sha256 that did not match): said once, by the build that found it.
CACHE_NOTES = ("cached samples ", "the sample cache's record")


def is_cache_note(warning: str) -> bool:
    """Whether a build's warning is the sample cache's note of itself ("PATH: NOTE", the
    path may hold ": " too)."""
    return any(warning.startswith(c) or f": {c}" in warning for c in CACHE_NOTES)


class SampleCache:
    """The samples cache in ``root`` (default :func:`default_root`), at most ``max_bytes``.

    ``notes`` collects what the user should know (an entry that did not check out).
    """

    def __init__(self, root=None, max_bytes: int | None = None):
        self.root = Path(root) if root is not None else default_root()
        self.max_bytes = sample_cache_max_bytes() if max_bytes is None else int(max_bytes)
        self.notes: list[str] = []
        self.hits = 0
        self.misses = 0
        # the entries this process read or wrote, kept in memory too (the newest few): a
        # build for another team in the same process bins them without reading them again
        self._memory: dict = {}

    @staticmethod
    def file_sha256(path) -> str:
        h = hashlib.sha256()
        with open(path, "rb") as fh:
            while chunk := fh.read(1 << 20):
                h.update(chunk)
        return h.hexdigest()

    # -- the sha256 of a log already read, by what the file system says of it --------------
    # Hashing a 200 MB log costs about as much as binning its cached samples, so the sha256
    # found when a log is read is kept beside the entries with the file's identity (device,
    # inode, size, modification and change times in ns); while all five are the same the
    # file has not been written (any write moves mtime and ctime, and ctime cannot be set
    # back), and its sha256 is not computed again. (A file never seen is hashed once,
    # before it is read: the same bytes under another name are the same entry.) Samples
    # are kept only when the file's identity after the read is the one before it.
    identity = staticmethod(file_identity)

    def _memo_path(self, path) -> Path:
        name = hashlib.sha256(os.path.realpath(path).encode("utf-8", "surrogateescape"))
        return self.root / "hashes" / f"{name.hexdigest()[:32]}.json"

    def known_sha256(self, path) -> str | None:
        """The sha256 kept for ``path`` when the file is as it was then, else None."""
        ident = self.identity(path)
        if ident is None:
            return None
        try:
            with open(self._memo_path(path), "rb") as fh:
                memo = json.loads(fh.read(4096))
        except (OSError, ValueError):
            return None
        if not isinstance(memo, dict) or memo.get("file") != ident:
            return None
        sha = memo.get("sha256")
        return sha if isinstance(sha, str) and len(sha) == 64 else None

    def remember_sha256(self, path, sha256: str, ident: dict | None) -> None:
        """Keep ``sha256`` for ``path`` as it was when read (``ident``: its identity before
        the read; nothing is kept when the file changed since). Never an error."""
        if ident is None or not settled(ident) or self.identity(path) != ident:
            return  # (a file written a moment ago may be written again unseen: not kept)
        memo = self._memo_path(path)
        try:
            memo.parent.mkdir(parents=True, exist_ok=True)
            with atomic_open(memo, "w", follow=False) as fh:  # the one atomic writer
                json.dump({"file": ident, "sha256": sha256}, fh)
        except OSError:
            pass

    @staticmethod
    def key(sha256: str, options: dict) -> dict:
        return {"sha256": sha256, **options}

    def entry(self, sha256: str, options: dict) -> Path:
        opts = json.dumps(options, sort_keys=True, separators=(",", ":"))
        tag = hashlib.sha256(opts.encode()).hexdigest()[:16]
        return self.root / f"{sha256}-{tag}{SUFFIX}"

    def get(
        self, sha256: str, options: dict, notes: list | None = None, check=None
    ) -> LogSamples | None:
        """The samples kept for this log and these options, or None. Only a regular file
        is read (never a FIFO, a device or what a link points to that is not a file),
        and at most its size. An entry that does not check out (and ``check(samples)``,
        if given, returns what is wrong with it) is removed, and what was wrong goes to
        ``notes``."""
        p = self.entry(sha256, options)
        kept = self._memory.get(p.name)
        if kept is not None and file_identity(p) == kept[0]:  # the entry as it was read
            self.hits += 1
            return _copied(kept[1])

        def reject(why: str, remove: bool = True) -> None:
            self.misses += 1
            note = f"cached samples {p} not used: {why}" + (
                "; the log was read again" if remove else ""
            )
            self.notes.append(note)
            if notes is not None:
                notes.append(note)
            if remove:
                with contextlib.suppress(OSError):
                    p.unlink()

        try:
            st = os.stat(p)
        except (FileNotFoundError, NotADirectoryError):  # no entry (or no cache folder)
            self.misses += 1
            return None
        except OSError as e:
            reject(f"cannot be read ({e.strerror})", remove=False)
            return None
        if stat.S_ISDIR(st.st_mode):
            reject("a folder has its name; nothing is kept for this log", remove=False)
            return None
        if not stat.S_ISREG(st.st_mode):
            reject("not a regular file")
            return None
        if st.st_size > MAX_ENTRY_BYTES:
            reject("larger than any entry camplan writes")
            return None
        try:
            with open(p, "rb") as fh:
                if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):  # replaced meanwhile
                    raise ValueError("not a regular file")
                data = fh.read(st.st_size + 1)
            samples = LogSamples.from_bytes(data, self.key(sha256, options))
            problem = check(samples) if check is not None else None
            if problem:
                raise ValueError(problem)
        except (OSError, ValueError) as e:
            reject(str(e))
            return None
        with contextlib.suppress(OSError):
            os.utime(p)  # the least recently used are evicted first
        self.hits += 1
        self._remember(p, samples)
        return samples

    def _remember(self, p: Path, samples: LogSamples) -> None:
        """Keep ``samples`` in memory while the entry ``p`` is the file it is now (any write
        to it, a damage say, makes it read and checked again)."""
        ident = file_identity(p)
        if ident is None:
            return
        self._memory.pop(p.name, None)
        self._memory[p.name] = (ident, _copied(samples))
        while len(self._memory) > MEMORY_ENTRIES:
            self._memory.pop(next(iter(self._memory)))

    def holds(self, sha256: str, options: dict) -> bool:
        """Whether an entry is kept for this log and these options."""
        return os.path.isfile(self.entry(sha256, options))

    def put(self, sha256: str, options: dict, samples: LogSamples) -> bool:
        """Keep ``samples``; False when the cache could not be written (never an error)."""
        if samples.xy.nbytes > self.max_bytes:
            return False
        p = self.entry(sha256, options)
        try:
            self.root.mkdir(parents=True, exist_ok=True)
            with atomic_open(p, "wb", follow=False) as fh:  # the one atomic writer
                samples.write_to(fh, self.key(sha256, options))
                if fh.tell() > self.max_bytes:
                    raise _TooLarge
        except (OSError, TypeError, ValueError, _TooLarge):  # a full disk: never the build's
            return False
        self._remember(p, samples)
        self.evict(keep=p)
        return True

    def entries(self) -> list:
        """(mtime, size, path) of every entry, oldest use first."""
        out: list = []
        try:
            names = list(self.root.glob(f"*{SUFFIX}"))
        except OSError:
            return out
        for p in names:
            try:
                st = p.stat()
            except OSError:
                continue
            out.append((st.st_mtime_ns, st.st_size, p))
        out.sort()
        return out

    def evict(self, keep=None) -> None:
        if self.root == default_root():
            remove_old_builds(cache_folder("builds"))
        remove_stale_temporaries(self.root, f".*{SUFFIX}.*.tmp")
        remove_stale_temporaries(self.root, ".entry.*.tmp")  # (as versions before named them)
        items = self.entries()
        total = sum(size for _, size, _ in items)
        for _, size, p in items:
            if total <= self.max_bytes:
                break
            if keep is not None and p == keep:
                continue
            with contextlib.suppress(OSError):
                p.unlink()
                total -= size


# -- what an entry read back must be ------------------------------------------------------
_TEAM_KEYS = ("yellow_s", "blue_s", "positive_half_s", "negative_half_s", "unknown_half_s")


#: The fields of SSL_GeometryFieldSize a summary's ``field_geometry`` can hold, by their
#: protobuf type (resources/ssl_vision.proto; field_lines and field_arcs are not kept).
GEOMETRY_INTS = frozenset({
    "field_length", "field_width", "goal_width", "goal_depth", "boundary_width",
    "penalty_area_depth", "penalty_area_width", "center_circle_radius", "line_thickness",
    "goal_center_to_penalty_mark", "goal_height", "boundary_width_goal_line",
})  # fmt: skip
GEOMETRY_FLOATS = frozenset({"ball_radius", "max_robot_radius"})
GEOMETRY_FLAGS = frozenset({"camplan_legacy_rounded"})


def _geometry_value_ok(name, value) -> bool:
    """Whether ``value`` can be what a log's field size says under ``name``: an int32 a
    whole number, a float any number (a damaged log's can be NaN), the flag a bool."""
    if name in GEOMETRY_INTS:
        return type(value) is int and -(2**31) <= value < 2**31
    if name in GEOMETRY_FLOATS:
        return type(value) in (int, float)
    return name in GEOMETRY_FLAGS and type(value) is bool


def samples_problem(s: LogSamples, sha256: str) -> str | None:
    """What in cached samples is not what this version writes (checked before they are
    used: an entry that passes its checksum can still come from another version)."""
    d = s.summary
    if set(d) != set(SUMMARY_TYPES):
        return "its summary has other fields"
    for k, t in SUMMARY_TYPES.items():
        if not isinstance(d[k], t) or (t is int and isinstance(d[k], bool)):
            return f"its summary's {k} is not what camplan writes"
    if d["sha256"] != sha256 or d["source_used"] not in ("vision", "tracker"):
        return "its summary is not this log's"
    m = d["messages"]
    if not isinstance(m.get("total"), int) or not isinstance(m.get("by_type"), dict):
        return "its message counts are malformed"
    for counts in (m["by_type"], d["undecodable"], d["samples"]):
        if not all(isinstance(k, str) and type(v) is int for k, v in counts.items()):
            return "its counts are malformed"
    for c in d["cameras"]:
        if not (isinstance(c, dict) and type(c.get("id")) is int and type(c.get("frames")) is int):
            return "its cameras are malformed"
    for t in d["teams"]:
        if not (
            isinstance(t, dict)
            and isinstance(t.get("name"), str)
            and set(t) == {"name", *_TEAM_KEYS}
            and all(isinstance(t[k], (int, float)) for k in _TEAM_KEYS)
        ):
            return "its teams are malformed"
    if not all(isinstance(x, str) for x in (*d["warnings"], *d["tracker_sources"])):
        return "its warnings are malformed"
    geo = d["field_geometry"]  # the field size the log states, as SSL_GeometryFieldSize
    if geo is not None and not all(_geometry_value_ok(k, v) for k, v in geo.items()):
        return "its field geometry is malformed"
    if not 0 <= s.reader_warnings <= len(d["warnings"]):
        return "its warnings are malformed"
    for xyz in s.calibrations.values():
        if len(xyz) != 3:
            return "its camera positions are malformed"
    if not (isinstance(s.period_s, float) and 0 < s.period_s <= 1 / MIN_RATE_HZ):
        return "its sample period is malformed"
    return None
