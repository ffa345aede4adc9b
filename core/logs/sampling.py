"""Sampling logged games: time-weighted snapshots of the robots (and, for the replay, the
ball) on the log's own clock.

At a fixed rate on the log's own clock (receiver timestamps, default 10 Hz),
every robot (colour, id) seen within a staleness window (default 0.5 s) counts
once at its latest position. A robot reported by two cameras in an overlap
strip therefore counts once, and cameras with different frame rates do not
bias the result. Vision detections and tracker packets are sampled side by
side; ``source="auto"`` uses the tracker's when the log has tracker packets.

The referee messages give the game state (only running time counts by
default), the team names per colour (which may change inside a log) and the
side each team defends (``blue_team_on_positive_half``; absent means
unknown, never false).

Reading is two steps: :func:`sample_log_steps` reads a log into its samples
(:class:`~camplan.core.logs.samplecache.LogSamples`: the fresh robots of every
sample time with the game state; what the sample cache keeps), and
:func:`bin_samples` applies the team, mirroring, running-time and raster options.
Only the frames a sample needs are decoded (see :class:`Pending`). A read that keeps no
packets (no replay) runs the cameras' side and the loop over plain detection frames,
referee messages and sample times in the framing kernel
(:class:`~camplan.core.logs.store.KernelVision`,
:func:`~camplan.core.kernels.tables.sample_run`), which hands back to the loop here for
anything else; ``_read(..., kernel=False)`` reads the same in Python, and the tests hold
the two to the same samples.
"""

from __future__ import annotations

import gc
import threading
from bisect import bisect_left
from collections import Counter
from collections.abc import Generator
from contextlib import contextmanager

import numpy as np

from camplan.core.logs.binning import bin_samples
from camplan.core.logs.frames import (
    MAX_ROBOT_ID,
    apply_tracker,
    apply_vision,
    finite_points,
)
from camplan.core.logs.options import (
    LoadProgress,
    LogOccupancy,
    LogSummary,
    OccupancyOptions,
    sampling_key,
)
from camplan.core.logs.reader import (
    LEGACY0,
    REFEREE,
    TRACKER,
    VISION_2010,
    VISION_2014,
    VISION_TYPES,
    LogReader,
    Undecodable,
)
from camplan.core.logs.referee import (  # noqa: F401
    BLUE,
    COLOUR_NAMES,
    STAGE_NAMES,
    YELLOW,
    GameState,
    state_words,
    text,
)
from camplan.core.logs.samplecache import LogSamples, SampleCache, samples_problem
from camplan.core.logs.store import KernelTracker, KernelVision, PythonTracker, PythonVision
from camplan.core.logs.venue import geometry_of, merged_field
from camplan.core.model.parameters import Raster

#: A message whose timestamp lies this far after the previous one's (or this far before)
#: starts a new stretch of the clock: the gap is not counted and sampling restarts.
MAX_JUMP_NS = 600 * 10**9


MAX_BACK_NS = 5 * 10**9


MAX_JUMP_WARNINGS = 5


def read_log_steps(
    path,
    raster: Raster | None,
    opts: OccupancyOptions = OccupancyOptions(),
    index: int = 0,
    files: int = 1,
    every: int = 4096,
    collect=None,
    cache: SampleCache | None = None,
) -> Generator[LoadProgress, None, LogOccupancy]:
    """Read one log; yields :class:`LoadProgress` every ``every`` messages.

    With ``raster=None`` nothing is counted (the summary only, as for ``logs info``).
    ``collect(t_ns, running, vision, tracker)``, if given, is called at every sample time
    with the two samplers (their latest robots, heights and ball), for replays; then every
    frame is decoded. ``cache`` (a :class:`SampleCache`) keeps the log's samples: a log
    read before with the same sampling options is not read again.
    Raises :class:`camplan.core.logs.reader.LogError` if the file cannot be a log.
    """
    if collect is None and cache is not None:
        samples = yield from sample_log_steps(path, opts, index, files, every, cache)
        return bin_samples(samples, raster, opts)
    reader = LogReader(path)
    try:
        samples = yield from _read(reader, opts, index, files, every, collect)
    finally:
        reader.close()
    if collect is not None:
        return LogOccupancy(None, LogSummary(**samples.summary), {}, None, samples.period_s)
    return bin_samples(samples, raster, opts)


def sample_log_steps(
    path,
    opts: OccupancyOptions = OccupancyOptions(),
    index: int = 0,
    files: int = 1,
    every: int = 4096,
    cache: SampleCache | None = None,
) -> Generator[LoadProgress, None, LogSamples]:
    """The samples of one log (:class:`LogSamples`), from ``cache`` when it has them
    (keyed by the file's sha256 and the sampling options), else read (and then kept)."""
    key_opts = sampling_key(opts)
    reader = LogReader(path)  # checks that the file can be a log before anything else
    try:
        notes: list = []
        ident = cache.identity(path) if cache is not None else None
        if cache is not None:
            # The file's sha256: kept from an earlier read while the file is as it was
            # then (see SampleCache.known_sha256), else computed now, once (not again as
            # the file is read).
            def lookup(sha):
                reader.known_sha256(sha)
                return cache.get(sha, key_opts, notes, check=lambda s: samples_problem(s, sha))

            found = lookup(cache.known_sha256(path) or cache.file_sha256(path))
            if found is not None and found.summary.get("bytes") != reader.total_bytes:
                # samples of another size than the file: the sha256 kept for it was not its
                # own (a damaged record); the file is hashed again
                notes.append("the sample cache's record of this file's sha256 did not match "
                             "the file (another size): hashed again")  # fmt: skip
                found = lookup(cache.file_sha256(path))
            if found is not None:
                size = reader.total_bytes
                total = (found.summary.get("messages") or {}).get("total", 0)
                yield LoadProgress(str(path), index, files, size, size,
                                   int(total) if isinstance(total, int) else 0, True)  # fmt: skip
                found = _as_read_from(found, str(path))
                found.summary["warnings"] = found.summary["warnings"] + [
                    f"{path}: {note}" for note in notes
                ]
                return found
        samples = yield from _read(reader, opts, index, files, every, None)
    finally:
        reader.close()
    if cache is not None and cache.identity(path) == ident:  # (not written to while read)
        cache.put(samples.summary["sha256"], key_opts, samples)
        cache.remember_sha256(path, samples.summary["sha256"], ident)
        samples.summary["warnings"] = samples.summary["warnings"] + [
            f"{path}: {note}" for note in notes
        ]
    return samples


def _as_read_from(samples: LogSamples, path: str) -> LogSamples:
    """Cached samples as if read from ``path`` (the same bytes under another name, say):
    the summary's path and the warnings that name the file."""
    old = samples.summary["path"]
    if old != path:
        samples.summary["path"] = path
        samples.summary["warnings"] = [
            f"{path}: {w[len(old) + 2 :]}" if w.startswith(f"{old}: ") else w
            for w in samples.summary["warnings"]
        ]
    return samples


def _geometry_bytes(payload):
    """A key of a vision wrapper's geometry: ("geometry", its bytes) where it is one field
    beside a detection frame or alone, as writers send it; else ("packet", the payload),
    which still tells two geometries apart (the wrapper as a whole)."""
    p, end, geo = 0, len(payload), None
    while p < end:
        tag = payload[p]
        if tag not in (0x0A, 0x12):  # detection 1 or geometry 2, length-delimited
            return "packet", payload
        n, shift, p = 0, 0, p + 1
        while p < end and shift < 35:
            c = payload[p]
            n |= (c & 0x7F) << shift
            p += 1
            shift += 7
            if c < 0x80:
                break
        else:
            return "packet", payload
        if tag == 0x12:
            if geo is not None:
                return "packet", payload  # twice: the runtime merges them
            geo = payload[p : p + n]
        p += n
    return ("packet", payload) if geo is None or p != end else ("geometry", geo)


def _geometry(payload, calib, und, msg, raw=None):
    """The field size of a vision packet with geometry (either stream: a legacy packet's
    is converted; its calibrations go to ``calib`` and, whole, to ``raw``), or None; an
    undecodable one is counted."""
    from camplan.core.logs.messages import DecodeError, vision_packet

    try:
        geo = vision_packet(payload, msg[1]).geometry
    except DecodeError:
        und.later(msg[1], msg[2])
        return None
    return geometry_of(geo, calib, {}, raw)


#: While a log is read, the cyclic garbage collector runs every this many new objects, not
#: Python's default 700: reading makes hundreds of thousands of small objects (frame
#: handles, reports), none of them in a cycle (measured: a read 7 % faster).
READ_GC_THRESHOLD = 20000


#: Reentrant: the collector can run inside the lock's block (any allocation may start
#: it) and finalize a read abandoned in a reference cycle, whose ``finally`` takes the
#: lock again in the same thread; a plain Lock deadlocks there (a test shows it).
_GC_LOCK = threading.RLock()


_GC_STATE: dict = {"depth": 0, "saved": None}


@contextmanager
def _fewer_collections():
    """Raise the collector's first threshold while any read runs (threads included), and
    restore it when the last one ends; a collector that is off stays off."""
    with _GC_LOCK:
        if _GC_STATE["depth"] == 0:
            saved = gc.get_threshold()
            _GC_STATE["saved"] = saved
            if saved[0]:
                gc.set_threshold(max(saved[0], READ_GC_THRESHOLD), *saved[1:])
        _GC_STATE["depth"] += 1
    try:
        yield
    finally:
        with _GC_LOCK:
            _GC_STATE["depth"] -= 1
            if _GC_STATE["depth"] == 0:
                gc.set_threshold(*_GC_STATE["saved"])


def _source(head) -> str:
    """A tracker packet's source: its uuid, else its source name, else "?"."""
    return text(head.uuid) or text(head.source_name) or "?"


def _referee_ahead(block, state: GameState, referee):
    """The referee messages of ``block``, decoded: (snapshots, their state keys, the
    snapshot after each message as an int64 array (-1: not a referee message, or one the
    runtime cannot decode: the loop takes it), the packets by message index). Snapshot 0
    is ``state``; a message that changes nothing the samples tell apart keeps the
    snapshot."""
    snaps = [state]
    keys = [state.key()]
    ref_snap = np.full(len(block), -1, np.int64)
    packets: dict = {}
    where = np.flatnonzero(block.type_array == REFEREE).tolist()
    if not where:
        return snaps, keys, ref_snap, packets
    from camplan.core.kernels.framing import referee_repeats
    from camplan.core.logs.messages import DecodeError  # loaded (by _read_log) when reading

    # a referee sends the same state ten times a second, with its clocks changed: a
    # message that gives the state what the one before it gave is not decoded again
    same = np.empty(len(block), np.int64)
    referee_repeats(block.view, block.arrays[0], block.arrays[1], block.type_array, same)
    same_at = same.tolist()
    cur = state
    seen = cur.values()
    after = GameState.after
    last = None
    for i in where:
        if same_at[i] and last is not None:
            packets[i] = last
            ref_snap[i] = len(snaps) - 1
            continue
        try:
            pkt = referee(block.frame(i)[3])
        except DecodeError:
            last = None
            continue
        last = packets[i] = pkt
        now = after(seen, pkt)  # (most messages change nothing of it: no copy made)
        if now != seen:
            cur = cur.copy()
            cur.update(pkt)
            seen = now
            snaps.append(cur)
            keys.append(cur.key())
        ref_snap[i] = len(snaps) - 1
    return snaps, keys, ref_snap, packets


def _read(reader, opts, index, files, every, collect=None, decode_all=False, kernel=True):
    """Read a log into its :class:`LogSamples` (the generator's value), yielding
    :class:`LoadProgress`. ``decode_all``: decode every frame; ``kernel=False``: the
    cameras' frames in Python (:class:`PythonVision`) even where the kernel could take
    them (both for comparisons)."""
    with _fewer_collections():
        return (
            yield from _read_log(reader, opts, index, files, every, collect, decode_all, kernel)
        )


def _read_log(reader, opts, index, files, every, collect, decode_all, kernel):
    period_ns = int(round(1e9 / opts.rate_hz))
    stale_ns = int(round(opts.staleness_s * 1e9))
    record = collect is None
    bad_ids: Counter = Counter()  # robot ids beyond MAX_ROBOT_ID, ignored
    eager = collect is not None or decode_all  # decode_all: every frame (for comparisons)
    legacy_cams: set = set()  # cameras whose frames are taken from the 2010 stream
    vision: PythonVision | KernelVision
    tracker: PythonTracker | KernelTracker
    if eager or not kernel:
        vision = PythonVision(record, eager, stale_ns, bad_ids, legacy_cams)
        tracker = PythonTracker(record, eager, stale_ns, bad_ids)
    else:
        # nothing kept: the frames and packets pending, their robots and the samples in
        # arrays, the tracker's beside the cameras'
        vision = KernelVision(stale_ns, bad_ids)
        tracker = vision.tracker = KernelTracker(stale_ns, bad_ids)
    und = Undecodable(reader)
    state = GameState()
    states: dict = {}  # (seen, running, yellow name, blue name, blue_positive) -> id
    state_id = None
    teams: dict = {}
    calib: dict = {}
    field_size = None
    tracker_ids: list = []
    tracker_id = None
    next_t = None
    first_t = last_t = None
    counted: Counter = Counter()  # state id -> sample times in it (empty ones too)
    ticked: Counter = Counter()  # state id -> sample times taken in it
    referee_ticks: Counter = Counter()  # (stage, command) or None -> sample times
    n = 0
    path = str(reader.path)

    keep = collect is not None

    def resolve():
        if vision.any_pending():
            frames = vision.resolve(und, keep)
            if keep:
                apply_vision(vision.sampler, frames)
        if tracker.any_pending():
            frames = tracker.resolve(und, keep)
            if keep:
                apply_tracker(tracker.sampler, frames)

    def take_tracker(pkt, block, here, kept=False):
        """A tracker packet (its envelope ``pkt``): pending, if of the source taken
        (``kept``: the kernel's loop made it so)."""
        nonlocal tracker_id
        src = _source(pkt)
        if src not in tracker_ids:
            tracker_ids.append(src)
            if tracker_id is None:
                tracker_id = src
        if src != tracker_id:
            tracker.stats["other tracker source ignored"] += 1
            return
        tracker.packets += 1
        if not kept:
            tracker.append(block, here)

    def take_legacy(c, block, here):
        """A detection frame of camera c from the 2010 stream: taken, or 1 if its 2014
        copy is taken (the camera is seen there)."""
        if c in seen_2014:
            return 1
        if c not in legacy_cams:
            legacy_cams.add(c)
            vision.mark_legacy(c)
        vision.append(block, here, c)
        return 0

    def current_state():
        nonlocal state_id
        if state_id is None:
            key = state.key()
            state_id = states.setdefault(key, len(states))
        return state_id

    def count_ticks(k):
        counted[current_state()] += k

    def tick(t):
        sid = current_state()
        counted[sid] += 1
        ticked[sid] += 1
        referee_ticks[(state.stage, state.command) if state.seen else None] += 1
        if collect is not None:
            collect(t, state.running() if state.seen else None, vision.sampler, tracker.sampler)
        vision.sample(t, stale_ns, sid)
        tracker.sample(t, stale_ns, sid)

    prev = 1 << 63  # timestamp of the previous message (none yet: no fast path)
    seg_start = seg_end = None  # the current stretch of plausible timestamps
    counted_ns = 0  # duration of the stretches before it
    jumps = 0
    backs = 0  # messages stamped before the one before them (a clock going back)
    # protobuf is loaded only now, when a log is read (not for samples from the cache)
    from camplan.core.logs.messages import REFEREE_MESSAGE, TRACKER_HEAD, VISION_HEAD, DecodeError

    vision_head, tracker_head, referee = VISION_HEAD, TRACKER_HEAD, REFEREE_MESSAGE
    stop = False
    next_report = every
    kernel_run = vision.run
    if kernel_run is not None:
        from camplan.core.kernels.tables import (
            L_BACKS,
            L_MAXBACK,
            L_MAXJUMP,
            L_NEXTSID,
            L_PERIOD,
            L_SNAP,
            L_STALE,
            LATEST_T,
            LOOP,
            TRACKER_AHEAD,
            TRACKER_OTHER,
        )

        loop = np.zeros(LOOP, np.int64)
        loop[L_PERIOD], loop[L_STALE], loop[L_MAXJUMP] = period_ns, stale_ns, MAX_JUMP_NS
        loop[L_MAXBACK] = MAX_BACK_NS
    # Logs of 2010-2016 hold every vision packet twice, as message type 2 (the legacy
    # wrapper) and type 4: a camera's frames are taken from one stream only, the 2014 one
    # where both are there (seen in a block, its cameras are known at once); the other's
    # copies are counted as duplicates.
    seen_2014: set = set()  # cameras with plain 2014 detection frames
    duplicates = 0
    field_2014 = field_2010 = None
    raw_calib: dict = {}  # camera id -> CameraCalibration (whole)
    last_geometry = None  # (type, geometry) of the last geometry packet taken, if it decoded
    pre_referee: dict  # message index -> its referee packet, decoded ahead (kernel)
    for block in reader.frame_blocks():
        times, cams, ends = block.ts, block.cam, block.run_end
        seen_2014.update(cams)
        if legacy_cams:
            for c in legacy_cams & seen_2014:
                vision.mark_both(c)  # (its frames of either stream: duplicates from now)
        k, m = 0, len(times)
        pre_referee = {}
        trk_heads = {}
        if kernel_run is not None and block.arrays is not None:
            # The block's referee messages decoded ahead, and the game state after each
            # (a snapshot; snapshot 0 is the state now), for the kernel's loop.
            snaps, snap_keys, ref_snap, pre_referee = _referee_ahead(block, state, referee)
            rows = list(dict.fromkeys(snap_keys))  # the block's distinct state keys
            key_sid = np.array([states.get(key, -1) for key in rows], np.int64)
            snap_key = np.array([rows.index(key) for key in snap_keys], np.int64)
            snap_ticks = np.zeros(len(snaps), np.int64)
            # and its tracker packets' envelopes: those that decode the kernel's loop
            # keeps pending (of the source taken: the first source, if none is yet) or
            # passes over (of another), the others stop it; each is counted when passed
            trk_heads = {}
            taken = tracker_id
            for i in np.flatnonzero(block.type_array == TRACKER).tolist():
                try:
                    head = trk_heads[i] = tracker_head(block.frame(i)[3])
                except DecodeError:
                    continue
                src = _source(head)
                if taken is None:
                    taken = src
                ref_snap[i] = TRACKER_AHEAD if src == taken else TRACKER_OTHER
            trk_at = list(trk_heads)
            ref_at = ref_snap.tolist()
            block_ref = (ref_snap, snap_key, key_sid, snap_ticks)
            snap_now = 0
            known_states = len(states)
        while k < m:
            ts = times[k]
            cam = cams[k]
            if (
                kernel_run is not None
                and (
                    cam >= 0
                    or cam <= LEGACY0
                    or (block.arrays is not None and (ref_at[k] >= 0 or k in trk_heads))
                )
                and first_t is not None
                and not und.run
                and next_t <= LATEST_T  # (and so is prev: the kernel's numbers are int64)
            ):
                if len(states) != known_states:  # states the loop below gave ids since
                    known_states = len(states)
                    for q, key in enumerate(rows):
                        if key_sid[q] < 0:
                            key_sid[q] = states.get(key, -1)
                # The kernel's loop: plain detection frames, referee messages and their
                # sample times, until something the loop below must do (tables.sample_run).
                loop[:6] = prev, next_t, seg_end, last_t, n, 0
                loop[L_SNAP] = snap_now
                loop[L_BACKS] = backs
                loop[L_NEXTSID] = len(states)
                i, dup = kernel_run(block, k, m, loop, und, block_ref)
                duplicates += dup
                if trk_at and i > k:  # the tracker packets it passed over, in order
                    for j in trk_at[bisect_left(trk_at, k) : bisect_left(trk_at, i)]:
                        take_tracker(trk_heads[j], block, j, kept=True)
                if i > k:
                    prev, next_t, seg_end, last_t, n, ticks = loop[:6].tolist()
                    backs = int(loop[L_BACKS])
                    if ticks:
                        # the states first sampled here, in the order they were
                        for sid, key in sorted(
                            (sid, key)
                            for key, sid in zip(rows, key_sid.tolist())
                            if sid >= len(states)
                        ):
                            states[key] = sid
                        for j in np.flatnonzero(snap_ticks).tolist():
                            c = int(snap_ticks[j])
                            sid = int(key_sid[snap_key[j]])
                            counted[sid] += c
                            ticked[sid] += c
                            st = snaps[j]
                            referee_ticks[(st.stage, st.command) if st.seen else None] += c
                        snap_ticks[:] = 0
                    if loop[L_SNAP] != snap_now:
                        snap_now = int(loop[L_SNAP])
                        state = snaps[snap_now]
                        state_id = None
                    k = i
                    continue
            if cam >= 0 and prev <= ts < next_t and not und.run:
                # The common case: plain detection frames (their cameras read with the
                # framing) with timestamps that never go back, on time and no sample due
                # (next_t is at most a sample period after prev, so no jump either): kept
                # by camera, not decoded yet; the run up to the next sample time at once.
                j = bisect_left(times, next_t, k + 1, ends[k])
                n += j - k
                prev = times[j - 1]
                if prev > seg_end:
                    seg_end = prev
                    if prev > last_t:
                        last_t = prev
                duplicates += vision.append_run(block, k, j)
                k = j
                continue
            here = k
            k += 1
            msg = block.frame(here)
            _, mtype, offset, payload = msg
            # Each message's envelope only (its camera, its tracker source); the robots
            # are decoded when a sample needs them (see Pending).
            try:
                if cam >= 0 or cam <= LEGACY0:
                    pkt = None  # its camera is known
                elif mtype == VISION_2014 or mtype in VISION_TYPES:
                    pkt = vision_head(payload)
                elif mtype == REFEREE:
                    pkt = pre_referee.get(here)
                    if pkt is None:
                        pkt = referee(payload)
                elif mtype == TRACKER:
                    pkt = trk_heads[here] if here in trk_heads else tracker_head(payload)
                else:
                    continue
            except DecodeError:
                if und.bad(mtype, offset):
                    stop = True
                    break
                continue
            if und.run:
                und.run = 0
            n += 1
            if first_t is not None and -MAX_BACK_NS <= ts - prev < 0:
                backs += 1  # a little back: kept (a late packet), counted
            if first_t is None:
                first_t = last_t = prev = ts
                next_t = ts
                seg_start = seg_end = ts
            elif not -MAX_BACK_NS <= ts - prev <= MAX_JUMP_NS:
                # A clock that jumps (a bit flip, a restarted logger, a spliced file): the
                # gap is not counted, sampling restarts at the new time, and what was seen
                # before is forgotten (its timestamps belong to the other clock).
                jumps += 1
                if jumps <= MAX_JUMP_WARNINGS:
                    way = "forward" if ts > prev else "back"
                    reader._warn(
                        f"timestamp jumps {way} by {abs(ts - prev) / 1e9:.6g} s at byte "
                        f"offset {offset} (message {n}): the gap is not counted, sampling "
                        "restarts there"
                    )
                counted_ns += seg_end - seg_start
                seg_start = seg_end = ts
                next_t = ts
                vision.reset()
                tracker.reset()
            prev = ts
            if ts > seg_end:
                seg_end = ts
                if ts > last_t:
                    last_t = ts
            if ts >= next_t:
                resolve()
                # Samples after every robot went stale are empty: skip them, keeping the
                # count; so are those before anything was seen (no tick where no data is).
                newest = None
                if ts - next_t > stale_ns + period_ns:
                    newest = max(
                        (
                            t
                            for t in (
                                vision.newest(),
                                tracker.newest(),
                            )
                            if t is not None
                        ),
                        default=None,
                    )
                    if newest is None:
                        balls = [s.ball[0] for s in (vision, tracker) if s.ball is not None]
                        newest = max(balls) if balls else next_t - stale_ns - 1
                while next_t <= ts:
                    if newest is not None and next_t > newest + stale_ns:
                        skipped = (ts - next_t) // period_ns + 1
                        count_ticks(skipped)
                        next_t += skipped * period_ns
                        break
                    tick(next_t)
                    next_t += period_ns
            if mtype == REFEREE:
                state.update(pkt)
                state_id = None
                if kernel_run is not None and block.arrays is not None:
                    snap_now = ref_at[here]  # (the state is that snapshot's now)
            elif mtype == TRACKER:
                take_tracker(pkt, block, here)
            elif pkt is None:
                if cam <= LEGACY0:  # a plain frame of the 2010 stream
                    duplicates += take_legacy(LEGACY0 - cam, block, here)
                elif cam in legacy_cams:
                    duplicates += 1
                else:
                    vision.append(block, here, cam)
            else:
                if pkt.HasField("detection"):
                    c = pkt.detection.camera_id
                    if mtype == VISION_2010:
                        duplicates += take_legacy(c, block, here)
                    elif c in legacy_cams:
                        duplicates += 1
                    else:
                        seen_2014.add(c)
                        vision.append(block, here, c)
                geo_key = (mtype, *_geometry_bytes(payload)) if pkt.HasField("geometry") else None
                if geo_key is not None and geo_key != last_geometry:
                    # (a packet the same as the geometry packet taken just before it, of
                    # the same stream, changes nothing: a log repeats its geometry)
                    got = _geometry(payload, calib, und, msg, raw_calib)
                    if got is not None and mtype == VISION_2010:
                        field_2010 = got
                    elif got is not None:
                        field_2014 = got
                    field_size = merged_field(field_2014, field_2010) or field_size
                    last_geometry = geo_key if got is not None else None
        if stop:
            break
        if n >= next_report:
            next_report = n + every
            yield LoadProgress(path, index, files, reader.bytes_read, reader.total_bytes, n)
    if eager:
        resolve()  # the frames after the last sample time (not needed by a sample)
    cams = vision.count()  # camera id -> detection frames
    vision.packets = sum(cams.values())
    und.finish()
    yield LoadProgress(path, index, files, reader.bytes_read, reader.total_bytes, n)

    period_s = period_ns / 1e9
    if opts.source == "vision":
        used = vision
    elif opts.source == "tracker":
        used = tracker
    else:
        used = tracker if tracker.packets else vision
        if used is tracker and not finite_points(tracker) and finite_points(vision):
            # the tracker's packets gave no position camplan can use (none, or not numbers):
            # the cameras' own are taken instead, and it is said
            used = vision
            reader._warn("the tracker's packets give no robot positions (none, or not "
                         "numbers): the cameras' detections are used (--source auto)")  # fmt: skip
    used_name = "tracker" if used is tracker else "vision"
    summary = LogSummary(path=path, compressed=reader.compressed)
    summary.sha256 = reader.sha256()
    summary.bytes = reader.total_bytes
    summary.messages = {
        "total": sum(reader.by_type.values()),
        "by_type": {str(k): v for k, v in sorted(reader.by_type.items())},
    }
    summary.undecodable = {str(k): v for k, v in sorted(reader.undecodable.items())}
    summary.first_timestamp_ns = first_t
    summary.last_timestamp_ns = last_t
    # the stretches of plausible timestamps, without the gaps of clock jumps
    summary.duration_s = (counted_ns + seg_end - seg_start) / 1e9 if first_t is not None else 0.0
    if jumps > MAX_JUMP_WARNINGS:
        reader._warn(f"{jumps} timestamp jumps in all (the first {MAX_JUMP_WARNINGS} named)")
    if n > 10 and backs > n // 2:
        reader._warn(
            f"the timestamps run backwards: {backs} of {n} messages are stamped before the "
            "one before them (a clock running back, or the messages in reverse order); "
            "sampling goes forward in time, so little or nothing is sampled"
        )
    # Sample times before the first referee message have no game state: they count as
    # running only if the log turns out to have no referee messages at all.
    running_ticks = 0
    for (seen, running, *names, blue_pos), sid in states.items():
        if running if seen else not state.seen:
            running_ticks += counted[sid]
        k = ticked[sid]
        if not (seen and k):
            continue
        for c in (YELLOW, BLUE):
            name = names[c]
            if not name:
                continue
            rec = teams.setdefault(
                name,
                {
                    "name": name,
                    "yellow_s": 0.0,
                    "blue_s": 0.0,
                    "positive_half_s": 0.0,
                    "negative_half_s": 0.0,
                    "unknown_half_s": 0.0,
                },
            )
            rec[f"{COLOUR_NAMES[c]}_s"] += k
            if blue_pos is None:
                rec["unknown_half_s"] += k
            elif blue_pos if c == BLUE else not blue_pos:
                rec["positive_half_s"] += k
            else:
                rec["negative_half_s"] += k
    summary.running_s = running_ticks * period_s
    summary.referee = state.seen
    summary.cameras = [
        {
            "id": int(cid),
            "frames": int(cams.get(cid, 0)),
            **({"position_mm": [round(float(v), 1) for v in calib[cid]]} if cid in calib else {}),
            **(
                {"calibration": "ssl-vision's default (uncalibrated)"}
                if cid in raw_calib and raw_calib[cid].is_default
                else {}
            ),  # fmt: skip
        }
        for cid in sorted(set(cams) | set(calib))
    ]
    summary.teams = [
        {k: (round(v * period_s, 3) if k != "name" else v) for k, v in t.items()}
        for t in teams.values()
    ]
    summary.tracker_sources = tracker_ids
    summary.source_used = used_name
    summary.vision_streams = {
        "used": {
            str(c): ("vision-2010" if c in legacy_cams else "vision-2014") for c in sorted(cams)
        },  # fmt: skip
        "duplicates": int(duplicates),
    }
    summary.referee_states = {
        ("before the first referee message" if key is None else state_words(*key)):
            round(ticks * period_s, 3)
        for key, ticks in sorted(referee_ticks.items(), key=lambda kv: -kv[1])
    }  # fmt: skip
    summary.samples = dict(used.stats)
    if field_size is not None:
        summary.field_geometry = {
            f.name: getattr(field_size, f.name)
            for f, _ in field_size.ListFields()
            if f.name not in ("field_lines", "field_arcs")
        }
    warnings = list(reader.warnings)
    if opts.source == "tracker" and not tracker.packets:
        warnings.append(f"{path}: --source tracker, but the log has no tracker packets")
    if bad_ids:
        warnings.append(
            f"{path}: {sum(bad_ids.values())} robot reports with ids above {MAX_ROBOT_ID} "
            f"({len(bad_ids)} distinct ids, e.g. {min(bad_ids)}) ignored: damaged frames"
        )
    if len(tracker_ids) > 1:
        warnings.append(f"{path}: {len(tracker_ids)} tracker sources; only {tracker_id!r} used")
    summary.warnings = warnings
    table = sorted(states.items(), key=lambda kv: kv[1])
    groups = used.points.group_array()
    return LogSamples(
        options=sampling_key(opts),
        summary=summary.to_dict(),
        calibrations={int(k): [float(v) for v in xyz] for k, xyz in calib.items()},
        period_s=period_s,
        states=[list(k) for k, _ in table],
        group_state=groups[:, 0].astype(np.int32),
        group_colour=groups[:, 1].astype(np.int8),
        group_n=groups[:, 2].astype(np.int32),
        xy=used.points.array(),
        reader_warnings=len(reader.warnings),
        decoded=vision.decoded + tracker.decoded,
    )
