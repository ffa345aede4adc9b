"""Log shapes for the reader's speed and its agreement with the protobuf runtime.

A second corpus beside :mod:`tests.logcorpus`: the same independence (the messages are
encoded here from the published field numbers, see ``../shared/ssl.md``, with
:mod:`struct`; nothing of camplan is imported), but written fast enough for logs of
hundreds of MB, and in every shape a league archive holds:

- 1, 2, 4 and 8 cameras, tiled as ssl-vision tiles the field (1x1, 2x1, 2x2, 4x2),
  each at 60 Hz, a robot in an overlap strip reported by every camera whose tile it is
  near;
- every optional field of SSL_DetectionRobot and SSL_DetectionBall present (robot_id,
  orientation, height; area, z; the frame's t_capture_camera) or only the required ones
  (with or without robot_id);
- geometry in wrappers of its own, or together with a detection frame in one wrapper;
- the 2014 stream alone, or the legacy (type 2) and 2014 (type 4) copies of every frame;
- the 2013 referee (type 3) at 10 Hz, with or without tracker packets (type 5) at 60 Hz;
- vision restarts (every camera's frame numbers start again);
- robots seen twice in a frame (one id at two places in one detection frame);
- the fields of each message in field-number order (as the C++, Go and Python
  runtimes write them) or reversed (legal: a parser takes fields in any order).

Everything is simulated: robots on smooth made-up paths. (numpy moves a block's times
on when it is written again; the encoding is struct's.) :class:`Shape` names a shape;
:func:`write` writes it up to a size and returns what a correct reader must count.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

import numpy as np

T0_NS = 1_500_000_000 * 10**9  # receiver clock of the first message (2017-07)
#: The first frame number: a vision system that has run for a while (and a number whose
#: varint keeps its 4 bytes for the whole file, so that a block can be written again
#: with its numbers moved on).
FRAME0 = 1 << 21
FIELD = (12000, 9000, 300, 1800, 180)  # length, width, boundary, goal width, goal depth

# -- the wire format -------------------------------------------------------------------------


def _varint(n: int) -> bytes:
    n &= (1 << 64) - 1
    out = bytearray()
    while n >= 0x80:
        out.append(n & 0x7F | 0x80)
        n >>= 7
    out.append(n)
    return bytes(out)


def _len(number: int, body: bytes) -> bytes:
    return _varint(number << 3 | 2) + _varint(len(body)) + body


def _vint(number: int, v: int) -> bytes:
    return _varint(number << 3) + _varint(v)


_F = struct.Struct("<f")
_D = struct.Struct("<d")


def _f32(number: int, v: float) -> bytes:
    return bytes([number << 3 | 5]) + _F.pack(v)


def _f64(number: int, v: float) -> bytes:
    return bytes([number << 3 | 1]) + _D.pack(v)


def _join(parts: list[bytes], reverse: bool) -> bytes:
    return b"".join(reversed(parts) if reverse else parts)


# SSL_DetectionRobot: confidence 1 f, robot_id 2 u32, x 3 f, y 4 f, orientation 5 f,
# pixel_x 6 f, pixel_y 7 f, height 8 f. Required (proto2): confidence, x, y, pixel_x, pixel_y.
_ROBOT_ALL = struct.Struct("<BfBBBfBfBfBfBfBf")  # the 8 fields, robot_id < 128
_ROBOT_REQ = struct.Struct("<BfBfBfBfBf")


_ROBOT_ID = struct.Struct("<BfBBBfBfBfBf")  # the required ones and robot_id


def robot(rid: int, x: float, y: float, o: float, every: bool, reverse: bool,
          with_id: bool = True) -> bytes:  # fmt: skip
    """``every``: every optional field; otherwise the required ones and (``with_id``)
    robot_id, which ssl-vision always sends (without it every robot is robot 0)."""
    if not reverse:
        if every:
            return _ROBOT_ALL.pack(0x0D, 0.9, 0x10, rid, 0x1D, x, 0x25, y, 0x2D, o,
                                   0x35, 300.0, 0x3D, 200.0, 0x45, 150.0)  # fmt: skip
        if with_id:
            return _ROBOT_ID.pack(0x0D, 0.9, 0x10, rid, 0x1D, x, 0x25, y, 0x35, 300.0,
                                  0x3D, 200.0)  # fmt: skip
        return _ROBOT_REQ.pack(0x0D, 0.9, 0x1D, x, 0x25, y, 0x35, 300.0, 0x3D, 200.0)
    parts = [_f32(1, 0.9), _vint(2, rid) if every or with_id else b"", _f32(3, x), _f32(4, y),
             _f32(5, o) if every else b"", _f32(6, 300.0), _f32(7, 200.0),
             _f32(8, 150.0) if every else b""]  # fmt: skip
    return _join(parts, True)


# SSL_DetectionBall: confidence 1 f, area 2 u32, x 3 f, y 4 f, z 5 f, pixel_x 6 f,
# pixel_y 7 f. Required: confidence, x, y, pixel_x, pixel_y.
def ball(x: float, y: float, every: bool, reverse: bool) -> bytes:
    parts = [_f32(1, 0.8), _vint(2, 70) if every else b"", _f32(3, x), _f32(4, y),
             _f32(5, 0.0) if every else b"", _f32(6, 310.0), _f32(7, 210.0)]  # fmt: skip
    return _join(parts, reverse)


# SSL_DetectionFrame: frame_number 1 u32, t_capture 2 d, t_sent 3 d, camera_id 4 u32,
# balls 5, robots_yellow 6, robots_blue 7, t_capture_camera 8 d.
def detection(frame: int, t_capture: float, cam: int, balls, yellow, blue, every: bool,
              reverse: bool) -> bytes:  # fmt: skip
    parts = [_vint(1, frame), _f64(2, t_capture), _f64(3, t_capture + 0.003), _vint(4, cam)]
    parts += [_len(5, b) for b in balls]
    parts += [_len(6, r) for r in yellow]
    parts += [_len(7, r) for r in blue]
    if every:
        parts.append(_f64(8, t_capture - 1_500_000_000.0))
    return _join(parts, reverse)


# SSL_GeometryData: field 1 (SSL_GeometryFieldSize: field_length 1, field_width 2,
# goal_width 3, goal_depth 4, boundary_width 5 (int32), penalty_area_depth 8,
# penalty_area_width 9), calib 2 (SSL_GeometryCameraCalibration: camera_id 1,
# focal_length 2, principal_point_x 3, principal_point_y 4, distortion 5, q0..q3 6..9,
# tx ty tz 10..12, derived_camera_world_tx/ty/tz 13..15, pixel_image_width 16, height 17).
# The legacy (2010) wrapper's SSL_GeometryFieldSize numbers its fields otherwise:
# line_width 1, field_length 2, field_width 3, boundary_width 4, referee_width 5,
# goal_width 6, goal_depth 7, goal_wall_width 8, center_circle_radius 9,
# defense_radius 10, defense_stretch 11.
def geometry(tiles, height: float, legacy: bool = False) -> bytes:
    length, width, boundary, goal_w, goal_d = FIELD
    if legacy:
        fs = (_vint(1, 10) + _vint(2, length) + _vint(3, width) + _vint(4, boundary)
              + _vint(5, 425) + _vint(6, goal_w) + _vint(7, goal_d) + _vint(8, 20)
              + _vint(9, 500) + _vint(10, 1800) + _vint(11, 500))  # fmt: skip
    else:
        fs = (_vint(1, length) + _vint(2, width) + _vint(3, goal_w) + _vint(4, goal_d)
              + _vint(5, boundary) + _vint(8, 1800) + _vint(9, 3600))  # fmt: skip
    body = _len(1, fs)
    for cam, (cx, cy, _, _) in enumerate(tiles):
        # straight down, image width along field x: R = diag(1, -1, -1), q = (1, 0, 0, 0)
        c = _vint(1, cam) + _f32(2, 1100.0) + _f32(3, 1224.0) + _f32(4, 1024.0)
        c += _f32(5, 0.0) + _f32(6, 1.0) + _f32(7, 0.0) + _f32(8, 0.0) + _f32(9, 0.0)
        c += _f32(10, -cx) + _f32(11, cy) + _f32(12, height)
        c += _f32(13, cx) + _f32(14, cy) + _f32(15, height) + _vint(16, 2448) + _vint(17, 2048)
        body += _len(2, c)
    return body


# Referee (2013): packet_timestamp 1 u64, stage 2, stage_time_left 3 sint64,
# command 4, command_counter 5, command_timestamp 6, yellow 7 / blue 8 (TeamInfo: name 1,
# score 2, red_cards 3, yellow_cards 5, timeouts 6, timeout_time 7, goalkeeper 8),
# blue_team_on_positive_half 10. Like a game controller's, every message differs from
# the one before in its time and the stage's time left.
def referee(t_us: int, command: int, counter: int, command_us: int, left_us: int) -> bytes:
    def team(name, keeper):
        return (_len(1, name.encode()) + _vint(2, 0) + _vint(3, 0) + _vint(5, 0)
                + _vint(6, 4) + _vint(7, 300_000_000) + _vint(8, keeper))  # fmt: skip

    zigzag = left_us << 1 if left_us >= 0 else (-left_us << 1) - 1
    return (_vint(1, t_us) + _vint(2, 1) + _vint(3, zigzag) + _vint(4, command)
            + _vint(5, counter) + _vint(6, command_us) + _len(7, team("Shape Yellow", 0))
            + _len(8, team("Shape Blue", 1)) + _vint(10, 1))  # fmt: skip


# TrackerWrapperPacket: uuid 1, source_name 2, tracked_frame 3 (frame_number 1,
# timestamp 2 d, balls 3 {pos 1 {x 1, y 2, z 3}, visibility 3}, robots 4 {robot_id 1
# {id 1, team_color 2}, pos 2 {x 1, y 2}, orientation 3, visibility 6}); metres.
def tracked(frame: int, t_s: float, bxy, robots) -> bytes:
    f = _vint(1, frame) + _f64(2, t_s)
    f += _len(3, _len(1, _f32(1, bxy[0] / 1e3) + _f32(2, bxy[1] / 1e3) + _f32(3, 0.0))
              + _f32(3, 1.0))  # fmt: skip
    for colour, rid, x, y, o in robots:
        r = _len(1, _vint(1, rid) + _vint(2, 1 if colour == 0 else 2))
        r += _len(2, _f32(1, x / 1e3) + _f32(2, y / 1e3)) + _f32(3, o) + _f32(6, 1.0)
        f += _len(4, r)
    return _len(1, b"shape-tracker") + _len(2, b"shape tracker") + _len(3, f)


# -- the shapes ------------------------------------------------------------------------------

TILINGS = {1: (1, 1), 2: (2, 1), 4: (2, 2), 8: (4, 2)}  # columns along x, rows along y
OVERLAP = 300.0  # mm beyond its tile a camera still reports a robot


@dataclass(frozen=True)
class Shape:
    name: str
    cameras: int = 4
    every_field: bool = True
    robot_id: bool = True  # without every field: robot_id sent or not
    geometry_in_frame: bool = False
    double: bool = False  # legacy (type 2) and 2014 (type 4) copy of every frame
    tracker: bool = False
    restart_every_s: float = 0.0  # 0: no vision restart
    twice: bool = False  # two robots of each frame seen twice
    reverse: bool = False
    robots_per_team: int = 11
    rate_hz: float = 60.0


SHAPES = (
    Shape("1 camera, every field", cameras=1),
    Shape("2 cameras, every field", cameras=2),
    Shape("4 cameras, every field", cameras=4),
    Shape("8 cameras, every field", cameras=8),
    Shape("4 cameras, no optional field but robot_id", every_field=False),
    Shape("4 cameras, geometry inside detection wrappers", geometry_in_frame=True),
    Shape("4 cameras, legacy + 2014 double stream", double=True),
    Shape("4 cameras, tracker packets", tracker=True),
    Shape("4 cameras, vision restarts every 20 s", restart_every_s=20.0),
    Shape("4 cameras, robots seen twice", twice=True),
    Shape("4 cameras, fields in reverse order", reverse=True),
    Shape(
        "1 camera, legacy + 2014, required fields, tracker",
        cameras=1,
        double=True,
        every_field=False,
        tracker=True,
    ),  # fmt: skip
)


def tiles(n: int):
    """(centre x, centre y, half length, half width) of each camera's tile, numbered
    from negative to positive coordinates (x first)."""
    length, width = FIELD[0] + 2 * FIELD[2], FIELD[1] + 2 * FIELD[2]
    nx, ny = TILINGS[n]
    out = []
    for j in range(ny):
        for i in range(nx):
            cx = -length / 2 + (i + 0.5) * length / nx
            cy = -width / 2 + (j + 0.5) * width / ny
            out.append((cx, cy, length / nx / 2, width / ny / 2))
    return out


def players(t: float, per_team: int):
    """(colour 0 yellow / 1 blue, id, x, y, orientation) of every robot at t (s)."""
    out = []
    for colour in (0, 1):
        for rid in range(per_team):
            ph = 2 * math.pi * rid / per_team + 1.1 * colour
            x = 5400.0 * math.sin(0.17 * t + ph) * (1 if colour else -1)
            y = 4000.0 * math.sin(0.23 * t + 1.7 * ph)
            out.append((colour, rid, x, y, math.remainder(0.4 * t + ph, 2 * math.pi)))
    return out


def ball_at(t: float):
    return 5000.0 * math.sin(0.6 * t), 3800.0 * math.sin(0.9 * t + 0.5)


_HEAD = struct.Struct(">qii")


def messages(shape: Shape, seconds: float):
    """(receiver ns, type, payload, moving) of ``seconds`` of play, and the truth
    counted. ``moving``: the fields whose values move on when the block is written
    again, as (kind, the field's bytes with its tag): "s" a double in seconds, "us" a
    varint in microseconds, "frame" a frame number's varint."""
    tl = tiles(shape.cameras)
    geo = {4: geometry(tl, 6000.0), 2: geometry(tl, 6000.0, legacy=True)}
    streams = (2, 4) if shape.double else (4,)
    n = int(round(seconds * shape.rate_hz))
    frame_no = [FRAME0] * shape.cameras
    detections = [0] * shape.cameras  # robot detections written, per camera (one stream)
    out = []
    next_restart = shape.restart_every_s or math.inf
    restarts = 0
    for k in range(n):
        t = k / shape.rate_hz
        t_ns = T0_NS + round(t * 1e9)
        if t >= next_restart:
            frame_no = [FRAME0] * shape.cameras
            next_restart += shape.restart_every_s
            restarts += 1
        if k % round(shape.rate_hz / 10) == 0:
            # STOP, then NORMAL_START half a second on (each block: a new kick-off)
            t_us = t_ns // 1000
            command, counter = (2, 1) if t >= 0.5 else (1, 0)
            command_us = T0_NS // 1000 + (500_000 if t >= 0.5 else 0)
            ref = referee(t_us, command, counter, command_us, 300_000_000 - round(t * 1e6))
            out.append((t_ns, 3, ref, [("us", _vint(1, t_us)), ("us", _vint(6, command_us))]))
        geometry_now = k % round(shape.rate_hz) == 0
        if geometry_now and not shape.geometry_in_frame:
            for s in streams:
                out.append((t_ns + 500, s, _len(2, geo[s]), []))
        robots = players(t, shape.robots_per_team)
        bx, by = ball_at(t)
        for cam, (cx, cy, hx, hy) in enumerate(tl):

            def near(x, y, cx=cx, cy=cy, hx=hx, hy=hy):
                return abs(x - cx) <= hx + OVERLAP and abs(y - cy) <= hy + OVERLAP

            seen = [r for r in robots if near(r[2], r[3])]
            if shape.twice:  # the first two seen again 40 mm away
                seen += [(c, i, x + 40.0, y, o) for c, i, x, y, o in seen[:2]]
            form = (shape.every_field, shape.reverse, shape.robot_id)
            yellow = [robot(i, x, y, o, *form) for c, i, x, y, o in seen if c == 0]
            blue = [robot(i, x, y, o, *form) for c, i, x, y, o in seen if c == 1]
            balls = [ball(bx, by, shape.every_field, shape.reverse)] if near(bx, by) else []
            t_capture = T0_NS / 1e9 + t - 0.01
            det = detection(frame_no[cam], t_capture, cam, balls, yellow, blue,
                            shape.every_field, shape.reverse)  # fmt: skip
            moving = [("frame", _vint(1, frame_no[cam])), ("s", _f64(2, t_capture)),
                      ("s", _f64(3, t_capture + 0.003))]  # fmt: skip
            if shape.every_field:
                moving.append(("s", _f64(8, t_capture - 1_500_000_000.0)))
            for s in streams:
                wrapper = [_len(1, det)]
                if geometry_now and shape.geometry_in_frame:
                    wrapper.append(_len(2, geo[s]))
                payload = _join(wrapper, shape.reverse)
                out.append((t_ns + 2000 + 100 * cam + (50 if s == 2 else 0), s, payload, moving))
            frame_no[cam] += 1
            detections[cam] += len(seen)
        if shape.tracker:
            t_s = T0_NS / 1e9 + t
            out.append(
                (
                    t_ns + 9000,
                    5,
                    tracked(FRAME0 + k, t_s, (bx, by), robots),
                    [("frame", _vint(1, FRAME0 + k)), ("s", _f64(2, t_s))],
                )
            )
    truth = {"vision_frames": n * shape.cameras, "robot_detections": sum(detections),
             "restarts": restarts, "streams": len(streams)}  # fmt: skip
    return out, truth


def _sites(block):
    """The framed block's bytes, and where each moving field's value starts: (kind,
    absolute offsets)."""
    data = bytearray()
    sites: dict[str, list[int]] = {"head": [], "s": [], "us": [], "frame": []}
    for t, mt, p, moving in block:
        sites["head"].append(len(data))
        data += _HEAD.pack(t, mt, len(p))
        for kind, pattern in moving:
            at = p.find(pattern)
            assert at >= 0 and p.find(pattern, at + 1) < 0, (kind, pattern)
            sites[kind].append(len(data) + at + 1)  # past the one-byte tag
        data += p
    return bytes(data), {k: np.asarray(v, dtype=np.int64) for k, v in sites.items()}


def _varints(buf, at, width: int, delta: int) -> None:
    """Add ``delta`` to the varints of ``width`` bytes at ``at`` (their width kept)."""
    idx = at[:, None] + np.arange(width)
    b = buf[idx].astype(np.uint64)
    shifts = (7 * np.arange(width)).astype(np.uint64)
    v = ((b & np.uint64(0x7F)) << shifts).sum(axis=1) + np.uint64(delta)
    assert int(v.max()) < 1 << (7 * width) and int(v.min()) >= 1 << (7 * (width - 1))
    out = ((v[:, None] >> shifts) & np.uint64(0x7F)).astype(np.uint8)
    out[:, :-1] |= 0x80
    buf[idx] = out


def write(shape: Shape, path, megabytes: float, block_s: float = 60.0) -> dict:
    """Write ``shape`` to ``path`` until it holds ``megabytes`` MB: one block of
    ``block_s`` seconds of play, then the same block again and again with every time
    (the receiver's, t_capture, t_sent, t_capture_camera, the referee's and the
    tracker's) and every frame number moved on by a block, so that the file reads as one
    long recording. Returns the truth of the whole file: size, messages, vision frames
    and robot detections (one stream)."""
    block, truth = messages(shape, block_s)
    data, sites = _sites(block)
    reps = max(1, math.ceil(megabytes * 1e6 / len(data)))
    frames = round(block_s * shape.rate_hz)
    with open(path, "wb") as fh:
        fh.write(b"SSL_LOG_FILE" + struct.pack(">i", 1))
        for r in range(reps):
            buf = np.frombuffer(data, dtype=np.uint8).copy()
            if r:
                head = sites["head"][:, None] + np.arange(8)
                ns = buf[head].copy().view(">i8")[:, 0] + r * round(block_s * 1e9)
                buf[head] = ns.astype(">i8").view(np.uint8).reshape(-1, 8)
                at = sites["s"][:, None] + np.arange(8)
                s = buf[at].copy().view("<f8")[:, 0] + r * block_s
                buf[at] = s.astype("<f8").view(np.uint8).reshape(-1, 8)
                _varints(buf, sites["us"], 8, r * round(block_s * 1e6))
                _varints(buf, sites["frame"], 4, r * frames)
            fh.write(buf.tobytes())
    return {"bytes": 16 + reps * len(data), "messages": reps * len(block),
            "vision_frames": reps * truth["vision_frames"],
            "robot_detections": reps * truth["robot_detections"], "blocks": reps,
            "streams": truth["streams"], "restarts": reps * truth["restarts"]}  # fmt: skip
