"""The cameras' (and the tracker's) side of sampling, in two forms with one interface:
:class:`PythonVision` and :class:`PythonTracker`
(:class:`~camplan.core.logs.frames.Sampler` and
:class:`~camplan.core.logs.frames.Pending`, which decode with the protobuf runtime and
can keep the decoded packets, as the replay needs) and :class:`KernelVision` and
:class:`KernelTracker` (the same in arrays, with the framing kernel's numba functions:
for a read that keeps no packets, as a distribution or ``logs info``; the kernel's loop
fills both). The sampler of
:mod:`~camplan.core.logs.sampling` calls them alike; the tests hold the two to the same
samples, the same frames decoded and the same undecodable payloads.

A frame the kernel cannot read the way the runtime would (geometry beside the detection,
a field of another wire type, damage, an id above
:data:`~camplan.core.logs.frames.MAX_ROBOT_ID`) is decoded by the runtime when the
kernel comes to it, and the kernel goes on with what the runtime found.
"""

from __future__ import annotations

from collections import Counter

import numpy as np

from camplan.core.logs.frames import MAX_ROBOT_ID, Pending, Sampler, vision_frame


class _PythonSource:
    """One source's frames (or packets) pending (:class:`Pending`, decoded by
    ``decode``) and its samples (:class:`Sampler`), in Python."""

    def __init__(self, record: bool, eager: bool, stale_ns: int, decode):
        self.sampler = Sampler(record)
        self.pending = Pending(decode, eager, stale_ns)
        self.frames = self.pending.frames
        self.points = self.sampler.points
        self.stats = self.sampler.stats
        self.packets = 0

    @property
    def decoded(self) -> int:
        return self.pending.decoded

    @property
    def ball(self):
        return self.sampler.ball

    def resolve(self, und, keep: bool) -> list:
        return self.pending.resolve(und, self.sampler.latest, keep)

    def sample(self, t_ns: int, stale_ns: int, state_id: int) -> None:
        self.sampler.sample(t_ns, stale_ns, state_id)

    def newest(self):
        """The newest report's time, or None."""
        return max((t for d in self.sampler.latest for (t, _, _) in d.values()), default=None)

    def reset(self) -> None:
        """A clock jump: what was seen before is forgotten."""
        self.sampler.latest = ({}, {})
        self.sampler.ball = None
        self.pending.clear()


class PythonVision(_PythonSource):
    """The cameras' frames pending, their robots and the samples, in Python."""

    run = None  # (no loop of its own: see KernelVision.run)

    def __init__(self, record: bool, eager: bool, stale_ns: int, bad_ids: Counter,
                 legacy: set):  # fmt: skip
        super().__init__(record, eager, stale_ns, vision_frame(bad_ids))
        self.legacy = legacy  # cameras whose frames come from the 2010 stream

    def append_run(self, block, k: int, j: int) -> int:
        """The plain detection frames k..j-1 of ``block``; returns how many were duplicates
        (their camera's frames come from the 2010 stream)."""
        frames = self.frames
        cams = block.cam
        if not self.legacy:
            for i in range(k, j):
                frames[cams[i]].append((block, i))
            return 0
        dup = 0
        legacy = self.legacy
        for i in range(k, j):
            if cams[i] in legacy:
                dup += 1
            else:
                frames[cams[i]].append((block, i))
        return dup

    def append(self, block, k: int, cam: int) -> None:
        self.frames[cam].append((block, k))

    def mark_legacy(self, cam: int) -> None:
        """(``self.legacy`` is the reader's set: nothing to do.)"""

    def mark_both(self, cam: int) -> None:
        """(The reader's sets say it: nothing to do.)"""

    def any_pending(self) -> bool:
        return any(self.frames.values())

    def count(self) -> Counter:
        return self.pending.count()


#: Room the kernel's tables start with (they grow by doubling).
_SLOTS, _PENDING, _CARRY, _POINTS = 8, 256, 1 << 16, 1 << 15


def _grown(a: np.ndarray, n: int, fill=0) -> np.ndarray:
    """``a`` with room for ``n`` rows at least (doubling), its rows kept."""
    rows = max(n, 2 * len(a))
    out = np.full((rows, *a.shape[1:]), fill, a.dtype)
    out[: len(a)] = a
    return out


class _Points:
    """The samples' points and groups, as :class:`~camplan.core.logs.frames._Points`
    (copies, as long as they are)."""

    def __init__(self, xy: np.ndarray, groups: np.ndarray):
        self.xy = xy
        self.groups = groups

    def array(self) -> np.ndarray:
        return self.xy

    def group_array(self) -> np.ndarray:
        return self.groups


class KernelVision:
    """:class:`PythonVision` (not eager, keeping nothing) in the sampler's kernel tables,
    through its one entry point :func:`~camplan.core.kernels.tables.store`."""

    def __init__(self, stale_ns: int, bad_ids: Counter):
        from camplan.core.kernels import tables as k

        assert k.NID == MAX_ROBOT_ID + 1
        self.k = k
        self.stale_ns = stale_ns
        self.runtime = vision_frame(bad_ids)  # a frame the kernel leaves to the runtime
        self.meta = np.zeros(k.META, np.int64)
        self.slots = np.zeros((_SLOTS, k.SLOT_COLUMNS), np.int64)
        self.order = np.zeros(_SLOTS, np.int64)
        self.cam_slot = np.full(k.CAM_MAP, -1, np.int64)
        self.far: dict = {}  # camera ids from CAM_MAP up -> slot
        self.pf = np.zeros((_PENDING, k.PENDING_COLUMNS), np.int64)
        self.und = np.zeros(_PENDING, np.int64)
        self.carry = np.zeros(_CARRY, np.uint8)
        self.pre = np.zeros((64, 4), np.float64)
        self.rep_t = np.full((_SLOTS, 2, k.NID), -1, np.int64)
        self.rep_xy = np.zeros((_SLOTS, 2, k.NID, 2), np.float64)
        self.lat_t = np.full((2, k.NID), -1, np.int64)
        self.lat_xy = np.zeros((2, k.NID, 2), np.float64)
        self.lat_ord = np.zeros((2, k.NID + 1), np.int64)
        self.pts = np.zeros((_POINTS, 2), np.float64)
        self.grp = np.zeros((_POINTS // 2, 3), np.int64)
        self.loop = np.zeros(k.LOOP, np.int64)  # (the staleness for OP_RESOLVE)
        self.loop[k.L_STALE] = stale_ns
        self.args = np.zeros(4, np.int64)
        self._none = np.zeros(0, np.int64)
        self._nobuf = np.frombuffer(b"", np.uint8)  # (read-only, as the blocks: one signature)
        self.stats: Counter = Counter()
        self.packets = 0
        self.ball = None
        #: the tracker's tables, which the loop (:meth:`run`) fills beside these
        self.tracker: KernelTracker | None = None

    def tables(self) -> tuple:
        """The tables after ``cam_slot``, as the kernel's loop takes the tracker's."""
        return (self.slots, self.order, self.pf, self.carry, self.pre, self.rep_t,
                self.rep_xy, self.lat_t, self.lat_xy, self.lat_ord, self.und, self.pts,
                self.grp, self.meta)  # fmt: skip

    def _call(self, op, buf=None, block=None, k=0, m=0, loop=None, referee=None) -> int:
        """:func:`~camplan.core.kernels.tables.store` with the tables as they are now."""
        none = self._none
        if block is not None:
            start, size, ts, offset, cam = block.arrays
            types = block.type_array
        else:
            start = size = ts = offset = cam = types = none
        ref = referee if referee is not None else (none, none, none, none)
        mine = self.tables()
        trk = self.tracker.tables() if self.tracker is not None else mine
        return self.k.store(op, self._nobuf if buf is None else buf, start, size, ts, offset,
                            cam, types, k, m, self.cam_slot, *mine,
                            self.loop if loop is None else loop, *ref, trk,
                            self.args)  # fmt: skip

    @property
    def decoded(self) -> int:
        return int(self.meta[self.k.M_DECODED])

    @property
    def points(self) -> _Points:
        """The samples so far."""
        meta, kern = self.meta, self.k
        return _Points(self.pts[: meta[kern.M_NPTS]].copy(), self.grp[: meta[kern.M_NGRP]].copy())

    # -- room --------------------------------------------------------------------------
    def _slot(self, cam: int) -> int:
        """The slot of camera ``cam``, made if new."""
        k = self.k
        s = self.cam_slot[cam] if cam < k.CAM_MAP else self.far.get(cam, -1)
        if s >= 0:
            return int(s)
        s = int(self.meta[k.M_NSLOTS])
        if s >= len(self.slots):
            self.slots = _grown(self.slots, s + 1)
            self.order = _grown(self.order, s + 1)
            self.rep_t = _grown(self.rep_t, s + 1, -1)
            self.rep_xy = _grown(self.rep_xy, s + 1)
        self.slots[s] = 0
        self.slots[s, k.S_CAM] = cam
        self.slots[s, k.S_RANK] = -1
        if cam < k.CAM_MAP:
            self.cam_slot[cam] = s
        else:
            self.far[cam] = s
        self.meta[k.M_NSLOTS] = s + 1
        return s

    def _room(self, size: int) -> None:
        """Room for one more pending frame of ``size`` bytes."""
        k, meta = self.k, self.meta
        if meta[k.M_NPF] + 1 > len(self.pf):
            self.pf = _grown(self.pf, int(meta[k.M_NPF]) + 1)
            self.und = _grown(self.und, len(self.pf))
        if meta[k.M_CARRY] + size > len(self.carry):
            self.carry = _grown(self.carry, int(meta[k.M_CARRY]) + size)

    # -- the interface -----------------------------------------------------------------
    def append_run(self, block, k: int, j: int) -> int:
        kern = self.k
        cam, size = block.arrays[4], block.arrays[1]
        dup0 = int(self.meta[kern.M_DUP])
        while k < j:
            i = self._call(kern.OP_APPEND_RUN, block.view, block, k, j)
            if i == j:
                break
            c = int(cam[i])
            s = self._slot(c)  # (a camera new where no slot was free, or outside the map)
            self._room(int(size[i]))
            if c >= kern.CAM_MAP:
                if self.slots[s, kern.S_LEGACY]:
                    self.meta[kern.M_DUP] += 1
                else:
                    self.append(block, i, c)
                i += 1
            k = i
        return int(self.meta[kern.M_DUP]) - dup0

    def run(self, block, k: int, m: int, loop: np.ndarray, und, referee) -> tuple[int, int]:
        """The sampler's loop over block[k:m] in the kernel
        (:func:`~camplan.core.kernels.tables.sample_run`: ``loop`` holds its variables,
        ``referee`` the block's referee states: ref_snap, snap_key, key_sid, snap_ticks);
        returns where it stopped and how many frames it found duplicates (of a frame the
        other stream gives). Undecodable frames it found are reported to ``und``."""
        dup0 = int(self.meta[self.k.M_DUP])
        trk = self.tracker  # (its tables full, the loop stops: the Python loop makes room)
        i = self._call(self.k.OP_RUN, block.view, block, k, m, loop, referee)
        if self.meta[self.k.M_NUND]:
            self._report(und)
        if trk is not None and trk.meta[self.k.M_NUND]:
            trk._report(und)
        return i, int(self.meta[self.k.M_DUP]) - dup0

    def _report(self, und) -> None:
        kern, meta = self.k, self.meta
        for f in self.und[: meta[kern.M_NUND]].tolist():
            und.later(int(self.pf[f, kern.P_TYPE]), int(self.pf[f, kern.P_SEQ]))
        meta[kern.M_NUND] = 0

    def append(self, block, k: int, cam: int) -> None:
        ts, mtype, seq, payload = block.frame(k)
        s = self._slot(cam)
        self._room(len(payload))
        self.args[:4] = ts, seq, mtype, s
        self._call(self.k.OP_APPEND_FRAME, np.frombuffer(payload, np.uint8))

    def mark_legacy(self, cam: int) -> None:
        """Camera ``cam``'s frames come from the 2010 stream: its 2014 frames in a run are
        duplicates."""
        self.slots[self._slot(cam), self.k.S_LEGACY] = 1

    def mark_both(self, cam: int) -> None:
        """Camera ``cam``, whose frames came from the 2010 stream, is seen in the 2014
        one too: its frames of either stream are duplicates from now on."""
        self.slots[self._slot(cam), self.k.S_LEGACY] = 2

    def any_pending(self) -> bool:
        return bool(self.meta[self.k.M_NPF])

    def resolve(self, und, keep: bool) -> list:
        kern, meta = self.k, self.meta
        assert not keep, "KernelVision keeps no packets (the replay reads with PythonVision)"
        while self._call(kern.OP_RESOLVE) == kern.FAIL:
            self._decode_with_runtime(int(meta[kern.M_FAIL]))
        if meta[kern.M_NUND]:
            self._report(und)
        return []

    def _decode_with_runtime(self, f: int) -> None:
        """Pending frame f, which the kernel cannot read, decoded by the protobuf runtime:
        its robots (in the order the runtime's dicts give) or that it is undecodable."""
        kern, pf = self.k, self.pf
        s = int(pf[f, kern.P_START])
        got = self.runtime(bytes(self.carry[s : s + pf[f, kern.P_SIZE]]), int(pf[f, kern.P_TS]))
        if got is None:
            pf[f, kern.P_KIND] = kern.BAD
            return
        rows = [(c, rid, x, y) for c, d in enumerate(got[:2]) for rid, (_, x, y) in d.items()]
        used = int(self.meta[kern.M_PRE])
        if used + len(rows) > len(self.pre):
            self.pre = _grown(self.pre, used + len(rows))
        if rows:
            self.pre[used : used + len(rows)] = rows
        pf[f, kern.P_KIND] = kern.DECODED
        pf[f, kern.P_START] = used
        pf[f, kern.P_SIZE] = len(rows)
        self.meta[kern.M_PRE] = used + len(rows)

    def sample(self, t_ns: int, stale_ns: int, state_id: int) -> None:
        kern, meta = self.k, self.meta
        if meta[kern.M_NPTS] + 2 * kern.NID > len(self.pts):
            self.pts = _grown(self.pts, int(meta[kern.M_NPTS]) + 2 * kern.NID)
        if meta[kern.M_NGRP] + 2 > len(self.grp):
            self.grp = _grown(self.grp, int(meta[kern.M_NGRP]) + 2)
        self.args[:3] = t_ns, stale_ns, state_id
        self._call(kern.OP_SAMPLE)

    def newest(self):
        t = int(self.lat_t.max())
        return t if t >= 0 else None

    def reset(self) -> None:
        kern, meta = self.k, self.meta
        self.lat_t[:] = -1
        self.lat_ord[:, kern.NID] = 0
        meta[[kern.M_NPF, kern.M_CARRY, kern.M_PRE, kern.M_NRANK]] = 0
        n = int(meta[kern.M_NSLOTS])
        self.slots[:n, kern.S_HASREP] = 0
        self.slots[:n, kern.S_RANK] = -1
        self.slots[:n, kern.S_REPN : kern.S_REPN + 2] = 0
        self.rep_t[:] = -1

    def count(self) -> Counter:
        kern = self.k
        n = int(self.meta[kern.M_NSLOTS])
        return Counter(
            {int(c): int(m) for c, m in self.slots[:n, [kern.S_CAM, kern.S_COUNT]].tolist() if m}
        )


class KernelTracker(KernelVision):
    """The tracker's packets pending, their robots and the samples, in the kernel's tables
    (one slot: the source taken), filled by the cameras' loop beside theirs
    (``KernelVision.tracker``) and by the Python loop through the same interface as
    :class:`PythonTracker`. A packet's robots are read by
    :func:`~camplan.core.kernels.framing.decode_tracked`, or the runtime."""

    def __init__(self, stale_ns: int, bad_ids: Counter):
        from camplan.core.logs.frames import tracker_frame

        super().__init__(stale_ns, bad_ids)
        self.runtime = tracker_frame(bad_ids)
        self._slot(0)

    def append(self, block, k: int, cam: int = 0) -> None:
        super().append(block, k, 0)

    @property
    def latest(self):
        """(Not kept as dicts: the kernel's loop samples it.)"""
        return None


class PythonTracker(_PythonSource):
    """The tracker's packets pending (one source, key 0) and the samples, in Python: for
    the replay, which keeps the packets, and for comparisons."""

    def __init__(self, record: bool, eager: bool, stale_ns: int, bad_ids: Counter):
        from camplan.core.logs.frames import tracker_frame

        super().__init__(record, eager, stale_ns, tracker_frame(bad_ids))

    def append(self, block, k: int, cam: int = 0) -> None:
        self.frames[0].append((block, k))

    def any_pending(self) -> bool:
        return bool(self.frames[0])
