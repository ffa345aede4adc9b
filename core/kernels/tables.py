"""numba kernels of the cameras' side of sampling a log, for a read that keeps no packets
(a distribution, ``logs info``): the frames pending since the last sample time and their
resolution (:func:`resolve_pending`, ``Pending.resolve`` in arrays), the samples
(:func:`sample_latest`) and the sampler's loop over a block of messages
(:func:`sample_run`), behind one entry point (:func:`store`): the tables
:class:`camplan.core.logs.store.KernelVision` owns. The robots of a frame are read from
the wire format by :mod:`camplan.core.kernels.framing`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from camplan.core.kernels.framing import (
    FAIL,
    FLAGS,
    LEGACY0,
    NID,
    NOT_VISION,
    OK,
    REFEREE_TYPE,
    TRACKER_TYPE,
    VISION_2010,
    VISION_2014,
    decode_robots,
    decode_tracked,
)

# -- the robots of detection frames, and the sampling of the cameras' newest reports ----
#
# camplan.core.logs.frames.Pending in numba, for a read that keeps no packets (a
# distribution, ``logs info``): the frames pending since the last sample time, the robots
# every camera reported lately, the latest report of every robot and the samples taken
# from them, as arrays (see camplan.core.logs.store.KernelVision, which owns them and is
# tested against Pending). A detection frame's robots are read from the wire format here
# only when the protobuf runtime would read them the same way: every field well formed,
# every known field of its declared wire type, robot ids up to MAX_ROBOT_ID. Anything
# else is FAIL: the state is restored as it was and the caller decodes that frame with
# the runtime (its robots, or that it is undecodable, go into the pending table) and
# calls again.

#: Columns of the slots table (one row a camera).
S_CAM, S_LEGACY, S_HASREP, S_RANK, S_COUNT, S_REPN = 0, 1, 2, 3, 4, 5  # S_REPN, S_REPN + 1
SLOT_COLUMNS = 8
#: Columns of the pending table (one row a frame, in file order).
P_SLOT, P_KIND, P_START, P_SIZE, P_TS, P_SEQ, P_TYPE = 0, 1, 2, 3, 4, 5, 6
PENDING_COLUMNS = 8
#: ``P_KIND``: the payload in the carry buffer; robots decoded by the runtime (rows of the
#: predecoded table from P_START, P_SIZE of them); undecodable.
WIRE, DECODED, BAD = 0, 1, 2
#: The meta vector.
M_NPF, M_CARRY, M_PRE, M_NSLOTS, M_NRANK, M_DECODED, M_DUP, M_NPTS, M_NGRP, M_NUND = range(10)
M_FAIL = 10
META = 16
#: The camera-to-slot map covers ids below this; a frame of another camera stops a run.
CAM_MAP = 1024


@njit(**FLAGS)
def _frame_robots(f, pf, carry, pre, ids, xy, n, u32, f32):
    """The robots of pending frame f into ids/xy/n: OK, FAIL (not plain) or BAD."""
    kind = pf[f, P_KIND]
    if kind == BAD:
        return BAD
    if kind == DECODED:
        n[0] = 0
        n[1] = 0
        for r in range(pf[f, P_START], pf[f, P_START] + pf[f, P_SIZE]):
            c = np.int64(pre[r, 0])
            k = n[c]
            ids[c, k] = np.int64(pre[r, 1])
            xy[c, k, 0] = pre[r, 2]
            xy[c, k, 1] = pre[r, 3]
            n[c] += 1
        return OK
    s = pf[f, P_START]
    if pf[f, P_TYPE] == TRACKER_TYPE:
        return decode_tracked(carry, s, s + pf[f, P_SIZE], ids, xy, n, u32, f32)
    return decode_robots(carry, s, s + pf[f, P_SIZE], ids, xy, n, u32, f32)


@njit(**FLAGS)
def _put_latest(lat_t, lat_xy, lat_ord, c, rid, t, x, y):
    """latest[c][rid] = (t, x, y), a new id in the colour's order at its end."""
    if lat_t[c, rid] < 0:
        k = lat_ord[c, NID]
        lat_ord[c, k] = rid
        lat_ord[c, NID] = k + 1
    lat_t[c, rid] = t
    lat_xy[c, rid, 0] = x
    lat_xy[c, rid, 1] = y


@njit(**FLAGS)
def _rows_saved(a, rows, n):
    """A copy of rows ``rows[:n]`` of ``a`` (C order), one row a line."""
    size = a.size // a.shape[0]
    flat = a.reshape((a.shape[0], size))
    out = np.empty((n, size), a.dtype)
    for q in range(n):
        for i in range(size):
            out[q, i] = flat[rows[q], i]
    return out


@njit(**FLAGS)
def _rows_put_back(a, rows, saved):
    """Rows ``rows`` of ``a`` as :func:`_rows_saved` copied them. (Plain loops: numba's
    slice assignments made :func:`resolve_pending` slow to compile.)"""
    size = saved.shape[1]
    flat = a.reshape((a.shape[0], size))
    for q in range(saved.shape[0]):
        for i in range(size):
            flat[rows[q], i] = saved[q, i]


@njit(**FLAGS)
def _restore(saved, rows, meta, slots, rep_t, rep_xy, lat_t, lat_xy, lat_ord):
    """The state :func:`resolve_pending` saved before it changed anything: the meta
    vector, the rows of the cameras with pending frames, the latest reports."""
    one = np.zeros(1, np.int64)
    _rows_put_back(meta.reshape((1, meta.size)), one, saved[0])
    _rows_put_back(slots, rows, saved[1])
    _rows_put_back(rep_t, rows, saved[2])
    _rows_put_back(rep_xy, rows, saved[3])
    _rows_put_back(lat_t.reshape((1, lat_t.size)), one, saved[4])
    _rows_put_back(lat_xy.reshape((1, lat_xy.size)), one, saved[5])
    _rows_put_back(lat_ord.reshape((1, lat_ord.size)), one, saved[6])


@njit(**FLAGS)
def resolve_pending(meta, slots, order, pf, carry, pre, rep_t, rep_xy, lat_t, lat_xy, lat_ord,
                    und, stale):  # fmt: skip
    """:meth:`camplan.core.logs.frames.Pending.resolve` (not eager, nothing kept) over the
    arrays. Returns OK (the pending table is then empty; the frames found undecodable,
    in the order they were, are ``und[:meta[M_NUND]]``), or FAIL with every array as it
    was and the frame to decode with the runtime in ``meta[M_FAIL]``."""
    npf = meta[M_NPF]
    nslots = meta[M_NSLOTS]
    # (NID, read from an array: a loop bound LLVM does not unroll, which kept compiling
    # this function slow)
    nid = lat_t.shape[1]
    u8 = np.zeros(4, np.uint8)
    u32 = u8.view(np.uint32)
    f32 = u8.view(np.float32)
    # every camera's pending frames, in file order: members[first[s]:first[s] + cnt[s]]
    cnt = np.zeros(nslots, np.int64)
    for f in range(npf):
        cnt[pf[f, P_SLOT]] += 1
    first = np.zeros(nslots, np.int64)
    acc = 0
    for s in range(nslots):
        first[s] = acc
        acc += cnt[s]
    fill = first.copy()
    members = np.empty(npf, np.int64)
    for f in range(npf):
        s = pf[f, P_SLOT]
        members[fill[s]] = f
        fill[s] += 1
    # the state a FAIL restores: only the cameras with pending frames change (however many
    # cameras a damaged log names)
    rows = np.empty(npf, np.int64)
    n_rows = 0
    for s in range(nslots):
        if cnt[s]:
            rows[n_rows] = s
            n_rows += 1
    one = np.zeros(1, np.int64)
    saved = (_rows_saved(meta.reshape((1, meta.size)), one, 1), _rows_saved(slots, rows, n_rows),
             _rows_saved(rep_t, rows, n_rows), _rows_saved(rep_xy, rows, n_rows),
             _rows_saved(lat_t.reshape((1, lat_t.size)), one, 1),
             _rows_saved(lat_xy.reshape((1, lat_xy.size)), one, 1),
             _rows_saved(lat_ord.reshape((1, lat_ord.size)), one, 1))  # fmt: skip
    nrank = meta[M_NRANK]
    # the newest frame of every camera: its robots, seq and ts
    n_ids = np.empty((nrank, 2, NID), np.int64)
    n_xy = np.empty((nrank, 2, NID, 2), np.float64)
    n_n = np.zeros((nrank, 2), np.int64)
    n_seq = np.empty(nrank, np.int64)
    n_ts = np.empty(nrank, np.int64)
    k_new = 0
    # work: (slot, next frame back, whether every older frame is wanted, the robots needed)
    w_slot = np.empty(nrank, np.int64)
    w_j = np.empty(nrank, np.int64)
    w_all = np.zeros(nrank, np.bool_)
    w_need = np.zeros((nrank, 2, NID), np.bool_)
    n_work = 0
    nund = 0
    for r in range(nrank):
        s = order[r]
        if cnt[s] == 0:
            continue
        is_first = slots[s, S_HASREP] == 0
        slots[s, S_HASREP] = 1
        j = cnt[s] - 1
        got = False
        ts = np.int64(0)
        while j >= 0 and not got:
            f = members[first[s] + j]
            st = _frame_robots(f, pf, carry, pre, n_ids[k_new], n_xy[k_new], n_n[k_new], u32, f32)
            j -= 1
            if st == FAIL:
                _restore(saved, rows, meta, slots, rep_t, rep_xy, lat_t, lat_xy, lat_ord)
                meta[M_FAIL] = f
                return FAIL
            meta[M_DECODED] += 1
            if st == BAD:
                und[nund] = f
                nund += 1
            else:
                got = True
                ts = pf[f, P_TS]
                n_seq[k_new] = pf[f, P_SEQ]
                n_ts[k_new] = ts
        if not got:
            continue
        kn = k_new
        k_new += 1
        # the robots this camera reported lately that its newest frame lacks
        for c in range(2):
            for q in range(n_n[kn, c]):
                rid = n_ids[kn, c, q]
                if rep_t[s, c, rid] < 0:
                    slots[s, S_REPN + c] += 1
                rep_t[s, c, rid] = ts
                rep_xy[s, c, rid, 0] = n_xy[kn, c, q, 0]
                rep_xy[s, c, rid, 1] = n_xy[kn, c, q, 1]
        wanted = False
        if is_first:
            wanted = True
            w_all[n_work] = True
        elif slots[s, S_REPN] == n_n[kn, 0] and slots[s, S_REPN + 1] == n_n[kn, 1]:
            pass  # it reported lately only the robots its newest frame has
        else:
            w_all[n_work] = False
            for c in range(2):
                for rid in range(nid):
                    w_need[n_work, c, rid] = False
                    t0 = rep_t[s, c, rid]
                    if t0 < 0 or t0 == ts:
                        continue
                    if ts - t0 <= stale:
                        w_need[n_work, c, rid] = True
                        wanted = True
                    else:
                        rep_t[s, c, rid] = -1  # stale: it no longer counts
                        slots[s, S_REPN + c] -= 1
        if wanted:
            w_slot[n_work] = s
            w_j[n_work] = j
            n_work += 1
    # the newest frames in file order: a robot two cameras report takes the later
    by_seq = np.empty(k_new, np.int64)  # (an insertion sort: a few cameras; quick to compile)
    for q in range(k_new):
        r = q
        while r > 0 and n_seq[by_seq[r - 1]] > n_seq[q]:
            by_seq[r] = by_seq[r - 1]
            r -= 1
        by_seq[r] = q
    for q in range(k_new):
        kn = by_seq[q]
        for c in range(2):
            for i in range(n_n[kn, c]):
                rid = n_ids[kn, c, i]
                _put_latest(lat_t, lat_xy, lat_ord, c, rid, n_ts[kn], n_xy[kn, c, i, 0],
                            n_xy[kn, c, i, 1])  # fmt: skip
    if n_work:
        # best[c, rid]: the latest frame (seq) decoded that reports it; -2 not asked yet
        best = np.full((2, NID), -2, np.int64)
        ids = np.empty((2, NID), np.int64)
        xy = np.empty((2, NID, 2), np.float64)
        nn = np.zeros(2, np.int64)
        for w in range(n_work):
            s = w_slot[w]
            j = w_j[w]
            need_all = w_all[w]
            need = w_need[w]
            while j >= 0:
                f = members[first[s] + j]
                ts = pf[f, P_TS]
                seq = pf[f, P_SEQ]
                j -= 1
                if not need_all:
                    left = False
                    for c in range(2):
                        for rid in range(nid):
                            if need[c, rid]:
                                if _best_of(best, c, rid, k_new, by_seq, n_ids, n_n, n_seq) >= seq:
                                    need[c, rid] = False
                                else:
                                    left = True
                    if not left:
                        break
                st = _frame_robots(f, pf, carry, pre, ids, xy, nn, u32, f32)
                if st == FAIL:
                    _restore(saved, rows, meta, slots, rep_t, rep_xy, lat_t, lat_xy, lat_ord)
                    meta[M_FAIL] = f
                    return FAIL
                meta[M_DECODED] += 1
                if st == BAD:
                    und[nund] = f
                    nund += 1
                    continue
                for c in range(2):
                    for i in range(nn[c]):
                        rid = ids[c, i]
                        x = xy[c, i, 0]
                        y = xy[c, i, 1]
                        if _best_of(best, c, rid, k_new, by_seq, n_ids, n_n, n_seq) <= seq:
                            best[c, rid] = seq
                            _put_latest(lat_t, lat_xy, lat_ord, c, rid, ts, x, y)
                        if rep_t[s, c, rid] < ts:
                            if rep_t[s, c, rid] < 0:
                                slots[s, S_REPN + c] += 1
                            rep_t[s, c, rid] = ts
                            rep_xy[s, c, rid, 0] = x
                            rep_xy[s, c, rid, 1] = y
                        need[c, rid] = False
    meta[M_NUND] = nund
    meta[M_NPF] = 0
    meta[M_CARRY] = 0
    meta[M_PRE] = 0
    return OK


@njit(**FLAGS)
def _best_of(best, c, rid, k_new, by_seq, n_ids, n_n, n_seq):
    """best[c, rid], filled from the newest frames (the last in file order that reports
    it) when first asked for."""
    v = best[c, rid]
    if v == -2:
        v = -1
        for q in range(k_new):
            kn = by_seq[q]
            for i in range(n_n[kn, c]):
                if n_ids[kn, c, i] == rid:
                    v = n_seq[kn]
        best[c, rid] = v
    return v


@njit(**FLAGS)
def _add_pending(buf, p, size, t, seq, mtype, s, slots, order, pf, carry, meta):
    """Add the frame ``buf[p:p + size]`` (of camera slot s) to the pending table, its
    payload copied into the carry buffer (blocks come and go; the carry stays until the
    next sample time). The caller makes room first."""
    f = meta[M_NPF]
    c0 = meta[M_CARRY]
    for q in range(size):  # (a loop, not a slice assignment: quicker to compile)
        carry[c0 + q] = buf[p + q]
    pf[f, P_SLOT] = s
    pf[f, P_KIND] = WIRE
    pf[f, P_START] = c0
    pf[f, P_SIZE] = size
    pf[f, P_TS] = t
    pf[f, P_SEQ] = seq
    pf[f, P_TYPE] = mtype
    meta[M_NPF] = f + 1
    meta[M_CARRY] = c0 + size
    slots[s, S_COUNT] += 1
    if slots[s, S_RANK] < 0:  # the camera's place in the order cameras are resolved in
        r = meta[M_NRANK]
        slots[s, S_RANK] = r
        order[r] = s
        meta[M_NRANK] = r + 1


@njit(**FLAGS)
def append_run(buf, start, size, ts, offset, cam, k, j, cam_slot, slots, order, pf, carry,
               meta):  # fmt: skip
    """Add the plain detection frames k..j-1 of a framed block to the pending table (a
    camera whose 2014 frames are duplicates of its 2010 ones only counts them). Returns
    where it stopped: j, or the first frame that needs the caller (a camera without a
    slot where none is free or outside CAM_MAP, a full table or carry buffer)."""
    for i in range(k, j):
        c = cam[i]
        if c >= CAM_MAP:
            return i
        s = cam_slot[c]
        if s < 0:
            s = meta[M_NSLOTS]
            if s >= slots.shape[0]:
                return i
            slots[s, :] = 0
            slots[s, S_CAM] = c
            slots[s, S_RANK] = -1
            cam_slot[c] = s
            meta[M_NSLOTS] = s + 1
        if slots[s, S_LEGACY]:
            meta[M_DUP] += 1
            continue
        if meta[M_NPF] >= pf.shape[0] or meta[M_CARRY] + size[i] > carry.shape[0]:
            return i
        _add_pending(buf, start[i], size[i], ts[i], offset[i], VISION_2014, s, slots, order, pf,
                     carry, meta)  # fmt: skip
    return j


@njit(**FLAGS)
def sample_latest(lat_t, lat_xy, lat_ord, t, stale, sid, pts, grp, meta):
    """:meth:`camplan.core.logs.frames.Sampler.sample`: the robots reported within the
    staleness window, per colour in the order they were first reported, as one group each
    (sample state, colour, how many) and their x, y. The caller makes room first."""
    oldest = t - stale
    for c in range(2):
        start = meta[M_NPTS]
        m = 0
        for q in range(lat_ord[c, NID]):
            rid = lat_ord[c, q]
            if lat_t[c, rid] >= oldest:
                pts[start + m, 0] = lat_xy[c, rid, 0]
                pts[start + m, 1] = lat_xy[c, rid, 1]
                m += 1
        if m:
            g = meta[M_NGRP]
            grp[g, 0] = sid
            grp[g, 1] = c
            grp[g, 2] = m
            meta[M_NGRP] = g + 1
            meta[M_NPTS] = start + m


#: The sampler's loop variables (an int64 vector) that :func:`sample_run` reads and
#: updates: the previous message's time, the next sample time, the end of the current
#: stretch of the clock, the last time seen, messages counted, sample times taken, the
#: current referee state (a snapshot index), the next state id to give and the messages
#: stamped a little before the one before them; and, read only, the period, the
#: staleness window and the largest steps of the clock forward and back that are not
#: jumps. (8 is free.)
L_PREV, L_NEXT, L_SEGEND, L_LAST, L_N, L_TICKS = 0, 1, 2, 3, 4, 5
L_PERIOD, L_STALE, L_MAXJUMP, L_SNAP, L_NEXTSID = 6, 7, 9, 10, 11
L_BACKS, L_MAXBACK = 12, 13
LOOP = 16
#: ``ref_snap`` of a tracker packet whose envelope the caller decoded, of the source taken
#: (the loop keeps it pending in the tracker's tables) or of another (the loop counts it);
#: the caller counts the packets the loop passed over when it stops.
TRACKER_AHEAD, TRACKER_OTHER = -2, -3
#: The loop takes messages stamped up to this (2**62 ns: the year 2116 on the Unix clock);
#: later ones go to the Python loop, whose integers do not overflow when the next sample
#: time passes 2**63 (a damaged or odd log's clock can end there).
LATEST_T = 1 << 62


@njit(**FLAGS)
def sample_run(buf, start, size, ts, offset, cam, mtype, k, m, cam_slot, slots, order, pf,
               carry, pre, rep_t, rep_xy, lat_t, lat_xy, lat_ord, und, pts, grp, meta, loop,
               ref_snap, snap_key, key_sid, snap_ticks, trk):  # fmt: skip
    """The sampler's loop (camplan.core.logs.sampling) over messages k.. of a framed
    block: plain detection frames (of either stream; a copy of a frame the other stream
    gives is counted as a duplicate) are counted and kept pending; referee messages
    (decoded before by the caller: ``ref_snap[i]``, the game state after message i as a
    snapshot index, -1 for any other message) change the state; tracker packets whose
    envelopes the caller decoded (``ref_snap[i]`` TRACKER_AHEAD: of the source taken,
    kept pending in the tracker's tables ``trk``, the cameras' tables' 14 after cam_slot
    in their order; TRACKER_OTHER: counted); at a sample time the pending frames of both
    are resolved and the samples of both taken, as the loop does in Python. A sample
    time in snapshot j counts in ``snap_ticks[j]`` and takes the state id
    ``key_sid[snap_key[j]]`` (given here, from L_NEXTSID, when the state has none yet).
    Stops (returns the message) where the loop must go on in Python: another message, a
    clock jump (forward or back), a gap after which samples may be skipped, a frame the
    runtime must decode, undecodable frames found (the caller reports them), a full
    table. Returns m at the block's end."""
    prev = loop[L_PREV]
    next_t = loop[L_NEXT]
    period = loop[L_PERIOD]
    stale = loop[L_STALE]
    # the tracker's tables, as the cameras' (its source is slot 0)
    (t_slots, t_order, t_pf, t_carry, t_pre, t_rep_t, t_rep_xy, t_lat_t, t_lat_xy, t_lat_ord,
     t_und, t_pts, t_grp, t_meta) = trk  # fmt: skip
    i = k
    while i < m:
        c = cam[i]
        t = ts[i]
        if prev - t > loop[L_MAXBACK] or t - prev > loop[L_MAXJUMP] or t > LATEST_T:
            break  # a jump of the clock, or a time near the end of int64
        s = np.int64(-1)
        dup = False
        ty = VISION_2014
        tracker = 0  # 1 a tracker packet taken, 2 one of another source
        if NOT_VISION >= c > LEGACY0:
            if mtype[i] == TRACKER_TYPE and ref_snap[i] == TRACKER_AHEAD:
                tracker = 1
                if t_meta[M_NPF] >= t_pf.shape[0] or t_meta[M_CARRY] + size[i] > t_carry.shape[0]:
                    break
            elif mtype[i] == TRACKER_TYPE and ref_snap[i] == TRACKER_OTHER:
                tracker = 2
            elif mtype[i] != REFEREE_TYPE or ref_snap[i] < 0:
                break
        else:
            if c <= LEGACY0:  # a plain frame of the 2010 stream
                c = LEGACY0 - c
                ty = VISION_2010
            if c >= CAM_MAP:
                break
            s = cam_slot[c]
            if s < 0:
                break  # a new camera: its slot is made by the caller
            # the camera's frames come from one stream: S_LEGACY 0 the 2014 one, 1 the
            # 2010 one, 2 neither (a 2010 camera that the 2014 stream has since sent)
            if ty == VISION_2014:
                dup = slots[s, S_LEGACY] != 0
            else:
                dup = slots[s, S_LEGACY] != 1
            if not dup and (meta[M_NPF] >= pf.shape[0] or meta[M_CARRY] + size[i] > carry.shape[0]):
                break
        if t >= next_t:
            if t - next_t > stale + period:
                break
            ticks = (t - next_t) // period + 1
            if meta[M_NPTS] + ticks * 2 * NID > pts.shape[0]:
                break
            if meta[M_NGRP] + 2 * ticks > grp.shape[0]:
                break
            if t_meta[M_NPTS] + ticks * 2 * NID > t_pts.shape[0]:
                break
            if t_meta[M_NGRP] + 2 * ticks > t_grp.shape[0]:
                break
            if meta[M_NPF]:
                if resolve_pending(meta, slots, order, pf, carry, pre, rep_t, rep_xy, lat_t,
                                   lat_xy, lat_ord, und, stale) == FAIL:  # fmt: skip
                    break
            if t_meta[M_NPF]:
                if resolve_pending(t_meta, t_slots, t_order, t_pf, t_carry, t_pre, t_rep_t,
                                   t_rep_xy, t_lat_t, t_lat_xy, t_lat_ord, t_und,
                                   stale) == FAIL:  # fmt: skip
                    break
            j = loop[L_SNAP]
            key = snap_key[j]
            if key_sid[key] < 0:
                key_sid[key] = loop[L_NEXTSID]
                loop[L_NEXTSID] += 1
            sid = key_sid[key]
            while next_t <= t:
                sample_latest(lat_t, lat_xy, lat_ord, next_t, stale, sid, pts, grp, meta)
                sample_latest(t_lat_t, t_lat_xy, t_lat_ord, next_t, stale, sid, t_pts, t_grp,
                              t_meta)  # fmt: skip
                snap_ticks[j] += 1
                loop[L_TICKS] += 1
                next_t += period
        if tracker == 1:
            _add_pending(buf, start[i], size[i], t, offset[i], TRACKER_TYPE, 0, t_slots, t_order,
                         t_pf, t_carry, t_meta)  # fmt: skip
        elif tracker == 2:
            pass  # (counted by the caller)
        elif s < 0:
            loop[L_SNAP] = ref_snap[i]
        elif dup:
            meta[M_DUP] += 1
        else:
            _add_pending(buf, start[i], size[i], t, offset[i], ty, s, slots, order, pf, carry,
                         meta)  # fmt: skip
        loop[L_N] += 1
        if t < prev:
            loop[L_BACKS] += 1  # a little back: kept (a late packet), counted
        prev = t
        if t > loop[L_SEGEND]:
            loop[L_SEGEND] = t
            if t > loop[L_LAST]:
                loop[L_LAST] = t
        i += 1
        if meta[M_NUND] or t_meta[M_NUND]:
            break  # undecodable frames found by the resolution: the caller reports them
    loop[L_PREV] = prev
    loop[L_NEXT] = next_t
    return i


#: :func:`store` operations.
OP_RUN, OP_APPEND_RUN, OP_APPEND_FRAME, OP_RESOLVE, OP_SAMPLE = 0, 1, 2, 3, 4


@njit(**FLAGS)
def store(op, buf, start, size, ts, offset, cam, mtype, k, m, cam_slot, slots, order, pf,
          carry, pre, rep_t, rep_xy, lat_t, lat_xy, lat_ord, und, pts, grp, meta, loop,
          ref_snap, snap_key, key_sid, snap_ticks, trk, args):  # fmt: skip
    """The one entry point of the cameras' tables (camplan.core.logs.store.KernelVision):
    numba loads a cached function on its first call, at a cost that grows with each entry
    point, so the operations share one. ``op``: OP_RUN (:func:`sample_run` over messages
    k..m-1), OP_APPEND_RUN (:func:`append_run`, frames k..m-1), OP_APPEND_FRAME
    (the whole of ``buf`` as a pending frame: args = ts, seq, type, slot),
    OP_RESOLVE (:func:`resolve_pending`), OP_SAMPLE (:func:`sample_latest`: args = t,
    staleness, state id). Returns what the operation returns (0 for a sample)."""
    if op == OP_RUN:
        return sample_run(buf, start, size, ts, offset, cam, mtype, k, m, cam_slot, slots,
                          order, pf, carry, pre, rep_t, rep_xy, lat_t, lat_xy, lat_ord, und,
                          pts, grp, meta, loop, ref_snap, snap_key, key_sid,
                          snap_ticks, trk)  # fmt: skip
    if op == OP_APPEND_RUN:
        return append_run(buf, start, size, ts, offset, cam, k, m, cam_slot, slots, order, pf,
                          carry, meta)  # fmt: skip
    if op == OP_APPEND_FRAME:
        _add_pending(buf, 0, buf.shape[0], args[0], args[1], args[2], args[3], slots, order, pf,
                     carry, meta)  # fmt: skip
        return 0
    if op == OP_RESOLVE:
        return resolve_pending(meta, slots, order, pf, carry, pre, rep_t, rep_xy, lat_t, lat_xy,
                               lat_ord, und, loop[L_STALE])  # fmt: skip
    sample_latest(lat_t, lat_xy, lat_ord, args[0], args[1], args[2], pts, grp, meta)
    return 0
