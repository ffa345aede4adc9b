"""numba kernels of a log's framing and of the vision envelope. Private: used by
:class:`camplan.core.logs.reader.LogReader`.

:func:`frame_buffer` frames the messages that lie whole in a buffer in one call (the
16-byte headers, big-endian: int64 timestamp, int32 type, int32 size) and stops where
the careful path of the reader must take over (the end of the buffer, a type outside
1..5, a negative or absurd size or timestamp). For each vision message it also reads
the one thing the sampling needs before it decodes a frame: the camera of a detection
frame (of a legacy, type 2, message given as ``LEGACY0 - camera``). That is a walk over
the protobuf wire format (tags and lengths) of the wrapper and of the detection frame,
the same structure the protobuf runtime parses when it reads camplan's envelope schema
(``resources/ssl_envelope.proto``). The kernel gives a camera id only for the plain
case: one detection frame, no geometry, one ``camera_id`` (field 4, a varint under
2**32), every field well formed. Anything else -- geometry, damage, a field twice,
groups, long varints -- is :data:`ASK`: the reader decodes that envelope with the
protobuf runtime, as before. :func:`frame_reference` is the same in
plain Python (and the runtime), for the tests.

The second part of the module is the cameras' side of sampling for a read that keeps no
packets (a distribution, ``logs info``): a detection frame's robots read from the wire
format (:func:`decode_robots`, only where the runtime would read them alike; anything
else is left to the runtime), the frames pending since the last sample time and their
resolution (:func:`resolve_pending`, ``Pending.resolve`` in arrays), the samples
(:func:`sample_latest`) and the sampler's loop over a block of messages
(:func:`sample_run`), behind one entry point (:func:`store`). They live here because
numba's cache does not see a change in a function another module defines.
"""

from __future__ import annotations

import struct
from typing import Any

import numpy as np
from numba import njit

from camplan.core.kernels.flags import CACHED

#: Integer work only: no fastmath. cache: the second start does not compile again.
FLAGS: dict[str, Any] = {"cache": CACHED, "nogil": True, "boundscheck": False}

#: ``cam`` of a message that is not vision-2014.
NOT_VISION = -1
#: ``cam`` of a vision-2014 message whose envelope the runtime must read.
ASK = -2
#: ``cam`` of a plain legacy (2010 stream) detection frame of camera c: LEGACY0 - c.
LEGACY0 = -3
#: Message types framed by the kernel (unknown 1 to tracker 5, ssl-go-tools numbering).
FIRST_TYPE, LAST_TYPE, VISION_2010, VISION_2014 = 1, 5, 2, 4
_U32 = 0xFFFFFFFF


@njit(**FLAGS)
def _small_varint(b, p, end):
    """(value, next position) of a varint of at most 5 bytes; (-1, -1) otherwise."""
    v = 0
    for k in range(5):
        if p >= end:
            return -1, -1
        c = np.int64(b[p])
        p += 1
        v |= (c & 0x7F) << (7 * k)
        if c < 0x80:
            return v, p
    return -1, -1


@njit(**FLAGS)
def _skip(b, p, end, wt):
    """The position after a field's value of wire type ``wt``; -1 if malformed or a group."""
    if wt == 0:
        for _ in range(10):
            if p >= end:
                return -1
            c = b[p]
            p += 1
            if c < 0x80:
                return p
        return -1
    if wt == 1:
        p += 8
    elif wt == 5:
        p += 4
    elif wt == 2:
        n, p = _small_varint(b, p, end)
        if n < 0:
            return -1
        p += n
    else:
        return -1  # groups (3, 4) and the invalid types 6, 7
    return p if p <= end else -1


@njit(**FLAGS)
def _tag(b, p, end):
    """(field number, wire type, next position) of the tag at p; field -1 if malformed."""
    if p < end:
        c = np.int64(b[p])
        if 8 <= c < 0x80:  # a field number below 16 in one byte: most tags
            return c >> 3, c & 7, p + 1
    tag, p = _small_varint(b, p, end)
    if tag <= 0 or tag > _U32 or (tag >> 3) == 0:
        return -1, 0, p
    return tag >> 3, tag & 7, p


@njit(**FLAGS)
def vision_camera(b, p, end):
    """The camera id of the SSL_WrapperPacket in ``b[p:end]``, or :data:`ASK`."""
    det = -1
    det_end = -1
    while p < end:
        field, wt, p = _tag(b, p, end)
        if field < 0:
            return ASK
        if field == 1:
            if wt != 2 or det >= 0:
                return ASK  # another wire type, or a second frame the runtime would merge
            n, q = _small_varint(b, p, end)
            if n < 0 or q + n > end:
                return ASK
            det = q
            det_end = q + n
            p = q + n
        elif field == 2:
            return ASK  # geometry: read by the runtime
        else:
            p = _skip(b, p, end, wt)
            if p < 0:
                return ASK
    if det < 0:
        return ASK
    cam = -1
    p = det
    while p < det_end:
        field, wt, p = _tag(b, p, det_end)
        if field < 0:
            return ASK
        if field == 4:
            if wt != 0 or cam >= 0:
                return ASK
            v, p = _small_varint(b, p, det_end)
            if v < 0 or v > _U32:
                return ASK
            cam = v
        else:
            p = _skip(b, p, det_end, wt)
            if p < 0:
                return ASK
    return cam if cam >= 0 else ASK


@njit(**FLAGS)
def _be(b, p, n):
    v = np.int64(0)
    for k in range(n):
        v = (v << 8) | np.int64(b[p + k])
    return v


@njit(**FLAGS)
def run_ends(ts, cam, n, out):
    """``out[k]``: the end of the run of plain detection frames (``cam`` >= 0) with
    timestamps that never go back, starting at k (k itself when k is not plain)."""
    for k in range(n - 1, -1, -1):
        if cam[k] < 0:
            out[k] = k
        elif k + 1 < n and cam[k + 1] >= 0 and ts[k + 1] >= ts[k]:
            out[k] = out[k + 1]
        else:
            out[k] = k + 1


@njit(**FLAGS)
def frame_buffer(buf, pos, end, max_payload, ts, mtype, start, size, cam, run_end):
    """Frame the messages of ``buf[pos:end]`` (uint8) into the output arrays (int64, as
    long as the most messages wanted; ``run_end``: see :func:`run_ends`). Returns
    (messages framed, position after them)."""
    n = 0
    cap = ts.shape[0]
    while n < cap and pos + 16 <= end:
        t = _be(buf, pos, 8)  # wraps to negative past 2**63, as the signed field does
        ty = _be(buf, pos + 8, 4)
        if ty >= 1 << 31:
            ty -= 1 << 32
        sz = _be(buf, pos + 12, 4)
        if sz >= 1 << 31:
            sz -= 1 << 32
        if ty < FIRST_TYPE or ty > LAST_TYPE or sz < 0 or t < 0 or sz > max_payload:
            break
        nxt = pos + 16 + sz
        if nxt > end:
            break
        ts[n] = t
        mtype[n] = ty
        start[n] = pos
        size[n] = sz
        c = NOT_VISION
        if ty == VISION_2014 or ty == VISION_2010:
            c = vision_camera(buf, pos + 16, nxt)  # (the legacy wrapper numbers it alike)
            if ty == VISION_2010 and c >= 0:
                c = LEGACY0 - c
        cam[n] = c
        n += 1
        pos = nxt
    run_ends(ts, cam, n, run_end)
    return n, pos


_HEADER = struct.Struct(">qii")


def frame_reference(buf: bytes, pos: int, end: int, max_payload: int, cap: int, head):
    """:func:`frame_buffer` in plain Python, the camera read by the protobuf runtime
    (``head``: the envelope's parser). Returns (n, pos, ts, mtype, start, size, cam) as
    lists; a camera the kernel may not give (geometry, a second frame, ...) is ASK."""
    from google.protobuf.message import DecodeError

    out: tuple[list, ...] = ([], [], [], [], [])
    while len(out[0]) < cap and pos + 16 <= end:
        t, ty, sz = _HEADER.unpack_from(buf, pos)
        if not FIRST_TYPE <= ty <= LAST_TYPE or sz < 0 or t < 0 or sz > max_payload:
            break
        nxt = pos + 16 + sz
        if nxt > end:
            break
        c = NOT_VISION
        if ty in (VISION_2014, VISION_2010):
            c = ASK
            try:
                pkt = head(bytes(buf[pos + 16 : nxt]))
            except DecodeError:
                pass
            else:
                if pkt.HasField("detection") and not pkt.HasField("geometry"):
                    c = pkt.detection.camera_id
                    if ty == VISION_2010:
                        c = LEGACY0 - c
        for lst, v in zip(out, (t, ty, pos, sz, c), strict=True):
            lst.append(v)
        pos = nxt
    return (len(out[0]), pos, *out)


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

#: Robot ids kept (camplan.core.logs.frames.MAX_ROBOT_ID + 1).
NID = 32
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
#: Results.
OK, FAIL = 0, 1
#: The camera-to-slot map covers ids below this; a frame of another camera stops a run.
CAM_MAP = 1024
_NO = np.int64(-1)


@njit(**FLAGS)
def _f32(b, p, u32, f32):
    u32[0] = (
        np.uint32(b[p])
        | (np.uint32(b[p + 1]) << 8)
        | (np.uint32(b[p + 2]) << 16)
        | (np.uint32(b[p + 3]) << 24)
    )
    return np.float64(f32[0])


@njit(**FLAGS)
def _plain_message(b, p, end, floats, varints, doubles):
    """True if ``b[p:end]`` is a well-formed message whose known fields have their wire
    types: ``floats`` fields (1..31 as bits) are wire type 5, ``varints`` 0, ``doubles`` 1;
    unknown fields are skipped (the runtime keeps them), groups are not plain."""
    while p < end:
        field, wt, p = _tag(b, p, end)
        if field < 0:
            return False
        if field < 32:
            bit = np.int64(1) << field
            if (floats & bit and wt != 5) or (varints & bit and wt != 0):
                return False
            if doubles & bit and wt != 1:
                return False
        p = _skip(b, p, end, wt)
        if p < 0:
            return False
    return True


#: SSL_DetectionBall: floats 1, 3-7; area (2) a varint.
_BALL_FLOATS = (1 << 1) | (1 << 3) | (1 << 4) | (1 << 5) | (1 << 6) | (1 << 7)
_BALL_VARINTS = 1 << 2
#: SSL_DetectionRobot: floats 1, 3-8; robot_id (2) a varint.
_ROBOT_FLOATS = (1 << 1) | (1 << 3) | (1 << 4) | (1 << 5) | (1 << 6) | (1 << 7) | (1 << 8)


@njit(**FLAGS)
def _robot(b, p, end, u32, f32):
    """(id, x, y) of the SSL_DetectionRobot in ``b[p:end]``; id -1 if not plain (or an
    id above NID - 1). Missing fields are the runtime's defaults (0); the last of a field
    given twice wins, as in the runtime. One walk: every known field of its wire type
    (robot_id a varint, the others floats), unknown fields skipped, groups not plain."""
    rid = np.int64(0)
    x = 0.0
    y = 0.0
    while p < end:
        field, wt, p = _tag(b, p, end)
        if field < 0:
            return _NO, 0.0, 0.0
        if field == 2:
            if wt != 0:
                return _NO, 0.0, 0.0
            rid, p = _small_varint(b, p, end)
            if rid < 0 or rid >= NID:
                return _NO, 0.0, 0.0
            continue
        if field < 32 and _ROBOT_FLOATS & (np.int64(1) << field):
            if wt != 5 or p + 4 > end:
                return _NO, 0.0, 0.0
            if field == 3:
                x = _f32(b, p, u32, f32)
            elif field == 4:
                y = _f32(b, p, u32, f32)
            p += 4
            continue
        p = _skip(b, p, end, wt)
        if p < 0:
            return _NO, 0.0, 0.0
    return rid, x, y


@njit(**FLAGS)
def _put_report(ids, xy, n, c, rid, x, y):
    """Robot ``rid`` of colour c at (x, y) in a frame's reports: an id reported before in
    the frame keeps its first place and takes the last report, as a dict filled in order."""
    k = 0
    while k < n[c] and ids[c, k] != rid:
        k += 1
    if k == n[c]:
        ids[c, k] = rid
        n[c] += 1
    xy[c, k, 0] = x
    xy[c, k, 1] = y


@njit(**FLAGS)
def decode_robots(b, p, end, ids, xy, n, u32, f32):
    """The robots of the SSL_WrapperPacket in ``b[p:end]`` as the runtime gives them,
    into ``ids[c, :n[c]]`` and ``xy[c, :n[c]]`` per colour (0 yellow, 1 blue): an id
    reported twice in the frame keeps its first place and its last report, as a dict
    filled in order does. Returns OK, or FAIL where the runtime must decide (geometry, a
    second detection frame, anything not plain)."""
    n[0] = 0
    n[1] = 0
    det = -1
    det_end = -1
    while p < end:
        field, wt, p = _tag(b, p, end)
        if field != 1 or wt != 2 or det >= 0:
            return FAIL  # not a lone detection frame: geometry, unknown fields, damage
        ln, q = _small_varint(b, p, end)
        if ln < 0 or q + ln > end:
            return FAIL
        det = q
        det_end = q + ln
        p = det_end
    if det < 0:
        return OK  # no detection frame: no robots
    p = det
    while p < det_end:
        field, wt, p = _tag(b, p, det_end)
        if field < 0:
            return FAIL
        if field == 1 or field == 4:
            if wt != 0:
                return FAIL
        elif field == 2 or field == 3 or field == 8:
            if wt != 1:
                return FAIL
        elif field >= 5 and field <= 7:
            if wt != 2:
                return FAIL
            ln, q = _small_varint(b, p, det_end)
            if ln < 0 or q + ln > det_end:
                return FAIL
            if field == 5:
                if not _plain_message(b, q, q + ln, _BALL_FLOATS, _BALL_VARINTS, 0):
                    return FAIL
            else:
                rid, x, y = _robot(b, q, q + ln, u32, f32)
                if rid < 0:
                    return FAIL
                _put_report(ids, xy, n, field - 6, rid, x, y)
            p = q + ln
            continue
        p = _skip(b, p, det_end, wt)
        if p < 0:
            return FAIL
    return OK


@njit(**FLAGS)
def _ascii(b, p, end):
    for q in range(p, end):
        if b[q] >= 0x80:
            return False
    return True


@njit(**FLAGS)
def _sub(b, p, end, wt):
    """(start, end) of the length-delimited value at p; (-1, -1) if not one or cut."""
    if wt != 2:
        return _NO, _NO
    ln, q = _small_varint(b, p, end)
    if ln < 0 or q + ln > end:
        return _NO, _NO
    return q, q + ln


#: Vector2 (x 1, y 2) and Vector3 (x 1, y 2, z 3): floats.
_VEC2 = (1 << 1) | (1 << 2)
_VEC3 = _VEC2 | (1 << 3)


@njit(**FLAGS)
def _tracked_robot(b, p, end, u32, f32):
    """(colour 0 yellow / 1 blue / -1 neither, id, x mm, y mm) of a TrackedRobot; id -1
    if not plain (or above NID - 1)."""
    rid = np.int64(0)
    colour = np.int64(0)
    x = 0.0
    y = 0.0
    have_id = False
    have_pos = False
    while p < end:
        field, wt, p = _tag(b, p, end)
        if field == 1 or field == 2 or field == 4:  # robot_id, pos, vel
            q, qe = _sub(b, p, end, wt)
            if q < 0:
                return _NO, _NO, 0.0, 0.0
            if field == 1:
                if have_id:
                    return _NO, _NO, 0.0, 0.0  # twice: the runtime merges them
                have_id = True
                while q < qe:  # RobotId: id 1 (uint32), team_color 2 (int32)
                    f2, w2, q = _tag(b, q, qe)
                    if (f2 != 1 and f2 != 2) or w2 != 0:
                        return _NO, _NO, 0.0, 0.0
                    v, q = _small_varint(b, q, qe)
                    if v < 0 or v > _U32:
                        return _NO, _NO, 0.0, 0.0
                    if f2 == 1:
                        rid = v
                    else:
                        colour = v
            elif field == 2:
                if have_pos:
                    return _NO, _NO, 0.0, 0.0
                have_pos = True
                while q < qe:  # Vector2
                    f2, w2, q = _tag(b, q, qe)
                    if (f2 != 1 and f2 != 2) or w2 != 5 or q + 4 > qe:
                        return _NO, _NO, 0.0, 0.0
                    if f2 == 1:
                        x = _f32(b, q, u32, f32) * 1000.0
                    else:
                        y = _f32(b, q, u32, f32) * 1000.0
                    q += 4
            elif not _plain_message(b, q, qe, _VEC2, 0, 0):
                return _NO, _NO, 0.0, 0.0
            p = qe
        elif field == 3 or field == 5 or field == 6:  # orientation, vel_angular, visibility
            if wt != 5 or p + 4 > end:
                return _NO, _NO, 0.0, 0.0
            p += 4
        else:
            return _NO, _NO, 0.0, 0.0  # unknown: the runtime decides
    if rid >= NID or colour > 2:
        return _NO, _NO, 0.0, 0.0  # (ids above 31 are counted by the runtime's path)
    return colour - 1, rid, x, y


@njit(**FLAGS)
def decode_tracked(b, p, end, ids, xy, n, u32, f32):
    """The robots of the TrackerWrapperPacket in ``b[p:end]`` as the runtime gives them
    (camplan's schema, resources/ssl_tracker.proto), into ``ids[c, :n[c]]`` and
    ``xy[c, :n[c]]`` (mm) per colour (team_color 1 yellow, 2 blue; others left out): an
    id reported twice keeps its first place and its last report. Returns OK, or FAIL
    where the runtime must decide (anything not plain, a name not ASCII, an id above
    NID - 1)."""
    n[0] = 0
    n[1] = 0
    frame = np.int64(-1)
    frame_end = np.int64(-1)
    while p < end:  # uuid 1, source_name 2 (strings), tracked_frame 3
        field, wt, p = _tag(b, p, end)
        q, qe = _sub(b, p, end, wt)
        if q < 0 or field < 1 or field > 3:
            return FAIL
        if field == 3:
            if frame >= 0:
                return FAIL  # twice: merged by the runtime
            frame, frame_end = q, qe
        elif not _ascii(b, q, qe):
            return FAIL
        p = qe
    if frame < 0:
        return OK
    p = frame
    while p < frame_end:  # frame_number 1, timestamp 2, balls 3, robots 4
        field, wt, p = _tag(b, p, frame_end)
        if field == 1:
            if wt != 0:
                return FAIL
            p = _skip(b, p, frame_end, 0)
        elif field == 2:
            if wt != 1 or p + 8 > frame_end:
                return FAIL
            p += 8
        elif field == 3 or field == 4:
            q, qe = _sub(b, p, frame_end, wt)
            if q < 0:
                return FAIL
            if field == 3:  # TrackedBall: pos 1, vel 2 (Vector3), visibility 3 (float)
                while q < qe:
                    f2, w2, q = _tag(b, q, qe)
                    if f2 == 1 or f2 == 2:
                        r, re = _sub(b, q, qe, w2)
                        if r < 0 or not _plain_message(b, r, re, _VEC3, 0, 0):
                            return FAIL
                        q = re
                    elif f2 == 3 and w2 == 5 and q + 4 <= qe:
                        q += 4
                    else:
                        return FAIL
            else:
                c, rid, x, y = _tracked_robot(b, q, qe, u32, f32)
                if rid < 0:
                    return FAIL
                if c >= 0:
                    _put_report(ids, xy, n, c, rid, x, y)
            p = qe
        else:
            return FAIL
        if p < 0:
            return FAIL
    return OK


@njit(**FLAGS)
def _referee_fields(b, p, end, out):
    """What a game state takes from the Referee in ``b[p:end]`` (camplan's schema,
    resources/ssl_referee.proto) into ``out``: stage, command, blue_team_on_positive_half
    (-1 where absent), and the yellow and blue names as (start, length) (-1, -1 where
    absent). False where the runtime must decide (anything not plain)."""
    out[:] = -1
    have = np.zeros(2, np.bool_)
    while p < end:
        field, wt, p = _tag(b, p, end)
        if field < 0:
            return False
        if field == 1 or field == 5 or field == 6:  # timestamps, the counter
            if wt != 0:
                return False
            q = _skip(b, p, end, 0)
            if q < 0 or q - p > 9:
                return False
            p = q
        elif field == 2 or field == 4 or field == 10:  # stage, command, blue's half
            if wt != 0:
                return False
            v, p = _small_varint(b, p, end)
            if v < 0 or v >= 1 << 31 or (field == 10 and v > 1):
                return False
            out[0 if field == 2 else (1 if field == 4 else 2)] = v
        elif field == 7 or field == 8:  # TeamInfo: name 1, score 2, goalkeeper 8
            c = field - 7
            q, qe = _sub(b, p, end, wt)
            if q < 0 or have[c]:
                return False  # (twice: the runtime merges them)
            have[c] = True
            while q < qe:
                f2, w2, q = _tag(b, q, qe)
                if f2 < 0:
                    return False
                if f2 == 1:
                    r, re = _sub(b, q, qe, w2)
                    if r < 0:
                        return False
                    out[3 + 2 * c] = r
                    out[4 + 2 * c] = re - r
                    q = re
                else:
                    if (f2 == 2 or f2 == 8) and w2 != 0:
                        return False
                    q = _skip(b, q, qe, w2)
                    if q < 0:
                        return False
            p = qe
        else:
            p = _skip(b, p, end, wt)  # unknown to the schema: skipped, if well formed
            if p < 0:
                return False
    return True


@njit(**FLAGS)
def referee_repeats(buf, start, size, mtype, same):
    """``same[i]`` 1 where referee message i of a framed block gives a game state what
    the referee message before it in the block gave (its stage, command, blue's half and
    team names, each present or absent alike; both plain), else 0: a state the packet
    before it left, it leaves as it is (a state's update is idempotent)."""
    prev = np.full(7, -1, np.int64)
    cur = np.full(7, -1, np.int64)
    have_prev = False
    for i in range(start.shape[0]):
        same[i] = 0
        if mtype[i] != REFEREE_TYPE:
            continue
        if not _referee_fields(buf, start[i], start[i] + size[i], cur):
            have_prev = False
            continue
        eq = have_prev
        for k in range(3):
            if cur[k] != prev[k]:
                eq = False
        for k in (3, 5):
            if eq and cur[k + 1] != prev[k + 1]:
                eq = False
            if eq and cur[k] >= 0:
                for q in range(cur[k + 1]):
                    if buf[cur[k] + q] != buf[prev[k] + q]:
                        eq = False
                        break
        if eq:
            same[i] = 1
        prev[:] = cur
        have_prev = True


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
#: The referee's and the tracker's message types (ssl-go-tools numbering).
REFEREE_TYPE, TRACKER_TYPE = 3, 5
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
