"""numba kernels of a log's framing and of the wire format of its messages: used by
:class:`camplan.core.logs.reader.LogReader` and the sampler.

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

The second part of the module reads what sampling needs from the wire format: a
detection frame's robots (:func:`decode_robots`, only where the runtime would read them
alike; anything else is left to the runtime), a tracker packet's (:func:`decode_tracked`)
and whether a referee message changes the game state (:func:`referee_repeats`). The
cameras' tables they fill are :mod:`camplan.core.kernels.tables`.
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
#: The referee's and the tracker's message types (ssl-go-tools numbering).
REFEREE_TYPE, TRACKER_TYPE = 3, 5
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


#: Robot ids kept (camplan.core.logs.frames.MAX_ROBOT_ID + 1).
NID = 32
#: Results.
OK, FAIL = 0, 1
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
