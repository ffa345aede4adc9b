"""numba kernels of a log's framing and of the vision envelope. Private: used by
:class:`camplan.core.logs.reader.LogReader`.

:func:`frame_buffer` frames the messages that lie whole in a buffer in one call (the
16-byte headers, big-endian: int64 timestamp, int32 type, int32 size) and stops where
the careful path of the reader must take over (the end of the buffer, a type outside
1..5, a negative or absurd size or timestamp). For each vision-2014 message it also reads
the one thing the sampling needs before it decodes a frame: the camera of a detection
frame. That is a walk over the protobuf wire format (tags and lengths) of the wrapper
and of the detection frame, the same structure the protobuf runtime parses when it
reads camplan's envelope schema (``resources/ssl_envelope.proto``). The kernel gives a
camera id only for the plain case: one detection frame, no geometry, one ``camera_id``
(field 4, a varint under 2**32), every field well formed. Anything else -- geometry,
damage, a field twice, groups, long varints -- is :data:`ASK`: the reader decodes that
envelope with the protobuf runtime, as before. The robots themselves are always decoded
by the runtime. :func:`frame_reference` is the same in plain Python (and the runtime),
for the tests.
"""

from __future__ import annotations

import struct
from typing import Any

import numpy as np
from numba import njit

#: Integer work only: no fastmath. cache: the second start does not compile again.
FLAGS: dict[str, Any] = {"cache": True, "nogil": True, "boundscheck": False}

#: ``cam`` of a message that is not vision-2014.
NOT_VISION = -1
#: ``cam`` of a vision-2014 message whose envelope the runtime must read.
ASK = -2
#: Message types framed by the kernel (unknown 1 to tracker 5, ssl-go-tools numbering).
FIRST_TYPE, LAST_TYPE, VISION_2014 = 1, 5, 4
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
        cam[n] = vision_camera(buf, pos + 16, nxt) if ty == VISION_2014 else NOT_VISION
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
        if ty == VISION_2014:
            c = ASK
            try:
                pkt = head(bytes(buf[pos + 16 : nxt]))
            except DecodeError:
                pass
            else:
                if pkt.HasField("detection") and not pkt.HasField("geometry"):
                    c = pkt.detection.camera_id
        for lst, v in zip(out, (t, ty, pos, sz, c), strict=True):
            lst.append(v)
        pos = nxt
    return (len(out[0]), pos, *out)
