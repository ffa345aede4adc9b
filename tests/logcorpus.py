"""The shapes of log the league's archives hold, written byte by byte.

Everything here is simulated (a made-up game with its truth known); nothing is a real
log. What is taken from the public definitions is the *shape*: the file framing
(``SSL_LOG_FILE``, version 1, big-endian int64 time, int32 type, int32 size), the
message types (2 the legacy 2010 vision wrapper, 3 the referee, 4 the 2014 vision
wrapper, 5 the tracker of 2020+, 6 the index of 2021 at the end of the file) and the
protobuf field numbers of each message (ssl-vision's legacy and 2014 messages, the
game controller's referee and tracker messages; see ``../shared/ssl.md``).

The messages are encoded by the small protobuf wire encoder below, from the field
numbers written out here, and framed with :mod:`struct`: nothing of camplan (not its
``LogWriter``, not its ``.proto`` files) is used, so a reader that numbers a field
otherwise, or frames a message otherwise, fails the tests that read these logs.

``CorpusLog`` writes one log; its parameters choose the variant (streams, tracker,
index, referee, cameras and their calibration, field size, gzip). Its ``truth`` is what
a correct reader must find.
"""

from __future__ import annotations

import gzip
import math
import struct
from dataclasses import dataclass, field

T0_NS = 1_460_000_000 * 10**9  # receiver clock of the first message (2016-04)

# -- a protobuf wire encoder of its own ---------------------------------------------------------


def varint(n: int) -> bytes:
    n &= (1 << 64) - 1  # a negative int32 is sent as its 64-bit two's complement
    out = bytearray()
    while True:
        b = n & 0x7F
        n >>= 7
        if n:
            out.append(b | 0x80)
        else:
            out.append(b)
            return bytes(out)


def _key(number: int, wire: int) -> bytes:
    return varint(number << 3 | wire)


def uint(number: int, value: int) -> bytes:
    """int32, uint32, uint64, bool or enum (varint, wire type 0)."""
    return _key(number, 0) + varint(int(value))


def f32(number: int, value: float) -> bytes:
    return _key(number, 5) + struct.pack("<f", value)


def f64(number: int, value: float) -> bytes:
    return _key(number, 1) + struct.pack("<d", value)


def sub(number: int, body: bytes) -> bytes:
    """A sub-message, string or bytes (length-delimited, wire type 2)."""
    return _key(number, 2) + varint(len(body)) + body


def text(number: int, value: str) -> bytes:
    return sub(number, value.encode("utf-8"))


# -- the messages, by their published field numbers --------------------------------------------


def detection_ball(x: float, y: float) -> bytes:
    # SSL_DetectionBall: confidence 1, area 2, x 3, y 4, z 5, pixel_x 6, pixel_y 7
    return f32(1, 0.93) + uint(2, 80) + f32(3, x) + f32(4, y) + f32(6, 100.0) + f32(7, 80.0)


def detection_robot(rid: int, x: float, y: float, orientation: float) -> bytes:
    # SSL_DetectionRobot: confidence 1, robot_id 2, x 3, y 4, orientation 5, pixel_x 6,
    # pixel_y 7, height 8
    return (f32(1, 0.91) + uint(2, rid) + f32(3, x) + f32(4, y) + f32(5, orientation)
            + f32(6, 200.0) + f32(7, 150.0) + f32(8, 140.0))  # fmt: skip


def detection_frame(frame_number, t_capture, t_sent, camera_id, balls, yellow, blue) -> bytes:
    # SSL_DetectionFrame: frame_number 1, t_capture 2, t_sent 3, camera_id 4, balls 5,
    # robots_yellow 6, robots_blue 7
    body = uint(1, frame_number) + f64(2, t_capture) + f64(3, t_sent) + uint(4, camera_id)
    for b in balls:
        body += sub(5, b)
    for r in yellow:
        body += sub(6, r)
    for r in blue:
        body += sub(7, r)
    return body


def field_lines(length: float, width: float) -> bytes:
    """Two of the 2014 field-size message's line segments and one arc (fields 6 and 7;
    a reader may ignore them, it must not trip on them)."""

    # SSL_FieldLineSegment: name 1, p1 2, p2 3 (Vector2f x 1, y 2), thickness 4
    def seg(name, x1, y1, x2, y2):
        return (text(1, name) + sub(2, f32(1, x1) + f32(2, y1)) + sub(3, f32(1, x2) + f32(2, y2))
                + f32(4, 10.0))  # fmt: skip

    # SSL_FieldCircularArc: name 1, center 2, radius 3, a1 4, a2 5, thickness 6
    arc = text(1, "CenterCircle") + sub(2, f32(1, 0.0) + f32(2, 0.0)) + f32(3, 495.0)
    arc += f32(4, 0.0) + f32(5, 2 * math.pi) + f32(6, 10.0)
    top = seg("TopTouchLine", -length / 2, width / 2, length / 2, width / 2)
    halfway = seg("HalfwayLine", 0.0, -width / 2, 0.0, width / 2)
    return sub(6, top) + sub(6, halfway) + sub(7, arc)


@dataclass(frozen=True)
class FieldSize:
    """A field as a log states it (mm)."""

    length: int
    width: int
    boundary: int
    goal_width: int
    goal_depth: int
    # 2014 messages of 2018+: the penalty area as depth x width; before, none
    penalty_depth: int | None = None
    penalty_width: int | None = None
    # the legacy (2010) message: two quarter circles of this radius joined by a stretch
    defense_radius: int = 1000
    defense_stretch: int = 500
    referee_width: int = 425

    def field_2014(self) -> bytes:
        # SSL_GeometryFieldSize: field_length 1, field_width 2, goal_width 3, goal_depth 4,
        # boundary_width 5, field_lines 6, field_arcs 7, penalty_area_depth 8,
        # penalty_area_width 9, center_circle_radius 10, line_thickness 11
        body = (uint(1, self.length) + uint(2, self.width) + uint(3, self.goal_width)
                + uint(4, self.goal_depth) + uint(5, self.boundary)
                + field_lines(self.length, self.width))  # fmt: skip
        if self.penalty_depth is not None:
            body += uint(8, self.penalty_depth) + uint(9, self.penalty_width)
            body += uint(10, 500) + uint(11, 10)
        return body

    def field_2010(self) -> bytes:
        # the legacy SSL_GeometryFieldSize: line_width 1, field_length 2, field_width 3,
        # boundary_width 4, referee_width 5, goal_width 6, goal_depth 7,
        # goal_wall_width 8, center_circle_radius 9, defense_radius 10,
        # defense_stretch 11, free_kick_from_defense_dist 12,
        # penalty_spot_from_field_line_dist 13, penalty_line_from_spot_dist 14
        return (uint(1, 10) + uint(2, self.length) + uint(3, self.width)
                + uint(4, self.boundary) + uint(5, self.referee_width)
                + uint(6, self.goal_width) + uint(7, self.goal_depth) + uint(8, 20)
                + uint(9, 500) + uint(10, self.defense_radius)
                + uint(11, self.defense_stretch) + uint(12, 200) + uint(13, 1000)
                + uint(14, 400))  # fmt: skip


FIELD_2016 = FieldSize(9000, 6000, 250, 1000, 180)  # the 2016 field (both divisions' size)
FIELD_DIV_A = FieldSize(12000, 9000, 300, 1800, 180, 1800, 3600)  # today's Division A


# -- camera calibrations -----------------------------------------------------------------------
def _unit(v):
    n = math.sqrt(sum(c * c for c in v))
    return tuple(c / n for c in v)


def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def look_at(position, aim, width_along=(1.0, 0.0, 0.0)):
    """The world-to-camera rotation (rows: the camera's x, y, z axes in field
    coordinates) of a camera at ``position`` looking at ``aim``, its image x (pixel
    columns) as near ``width_along`` as the view allows. The camera frame is
    ssl-vision's: z along the optical axis, x along the image's columns, y along its
    rows (x, y, z right-handed)."""
    z = _unit(tuple(a - p for a, p in zip(aim, position)))
    d = sum(w * c for w, c in zip(width_along, z))
    x = _unit(tuple(w - d * c for w, c in zip(width_along, z)))
    y = _cross(z, x)
    return (x, y, z)


def rotation(q):
    """The rotation matrix of ssl-vision's (q0, q1, q2, q3), q3 the scalar, normalised."""
    n = math.sqrt(sum(v * v for v in q))
    x, y, z, w = (v / n for v in q)
    return (
        (1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)),
        (2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)),
        (2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)),
    )


def image_to_floor(c, px: float, py: float, z: float = 0.0):
    """Where the ray through pixel (px, py) of calibration ``c`` meets the plane at
    height ``z``, by ssl-vision's camera model: normalised image coordinates
    ((p - principal point) / f), undistorted by r_u = r_d (1 + distortion r_d^2), the ray
    (x_u, y_u, 1) in the camera frame turned into the field by R^T from the camera's
    position -R^T t."""
    rot = rotation(c.q)
    xd = (px - c.principal_point[0]) / c.focal_length
    yd = (py - c.principal_point[1]) / c.focal_length
    scale = 1 + c.distortion * (xd * xd + yd * yd)
    ray_c = (xd * scale, yd * scale, 1.0)
    ray = tuple(sum(rot[i][j] * ray_c[i] for i in range(3)) for j in range(3))
    pos = tuple(-sum(rot[i][j] * c.t[i] for i in range(3)) for j in range(3))
    s = (z - pos[2]) / ray[2]
    return (pos[0] + s * ray[0], pos[1] + s * ray[1])


def quaternion(rot) -> tuple[float, float, float, float]:
    """(q0, q1, q2, q3) of a rotation matrix as ssl-vision stores it: q0..q2 the vector
    part, q3 the scalar (Shepperd's method)."""
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = rot
    tr = m00 + m11 + m22
    if tr > 0:
        s = 2 * math.sqrt(1 + tr)
        w, x, y, z = s / 4, (m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s
    elif m00 > m11 and m00 > m22:
        s = 2 * math.sqrt(1 + m00 - m11 - m22)
        w, x, y, z = (m21 - m12) / s, s / 4, (m01 + m10) / s, (m02 + m20) / s
    elif m11 > m22:
        s = 2 * math.sqrt(1 + m11 - m00 - m22)
        w, x, y, z = (m02 - m20) / s, (m01 + m10) / s, s / 4, (m12 + m21) / s
    else:
        s = 2 * math.sqrt(1 + m22 - m00 - m11)
        w, x, y, z = (m10 - m01) / s, (m02 + m20) / s, (m12 + m21) / s, s / 4
    return (x, y, z, w)


@dataclass(frozen=True)
class Calibration:
    """One camera's calibration as ssl-vision sends it."""

    camera_id: int
    focal_length: float
    principal_point: tuple[float, float]
    distortion: float
    q: tuple[float, float, float, float]
    t: tuple[float, float, float]
    derived: tuple[float, float, float] | None  # the camera's position in the field
    image: tuple[int, int] | None = None  # pixel_image_width/height (logs of 2019+)

    def message(self) -> bytes:
        # SSL_GeometryCameraCalibration: camera_id 1, focal_length 2, principal_point_x 3,
        # principal_point_y 4, distortion 5, q0..q3 6..9, tx 10, ty 11, tz 12,
        # derived_camera_world_tx/ty/tz 13..15, pixel_image_width 16, pixel_image_height 17
        body = uint(1, self.camera_id) + f32(2, self.focal_length)
        body += f32(3, self.principal_point[0]) + f32(4, self.principal_point[1])
        body += f32(5, self.distortion)
        for k, v in enumerate(self.q):
            body += f32(6 + k, v)
        for k, v in enumerate(self.t):
            body += f32(10 + k, v)
        if self.derived is not None:
            for k, v in enumerate(self.derived):
                body += f32(13 + k, v)
        if self.image is not None:
            body += uint(16, self.image[0]) + uint(17, self.image[1])
        return body


def calibrated(camera_id, position, aim, focal, image, principal=None, distortion=0.0,
               width_along=(1.0, 0.0, 0.0), send_image=True) -> Calibration:  # fmt: skip
    """The calibration of a real camera at ``position`` looking at ``aim``: q from the
    rotation, t = -R position (a field point p is at R p + t in the camera frame)."""
    rot = look_at(position, aim, width_along)
    t = tuple(-sum(r * p for r, p in zip(row, position)) for row in rot)
    pp = principal or (image[0] / 2, image[1] / 2)
    return Calibration(camera_id, focal, pp, distortion, quaternion(rot), t,
                       tuple(position), image if send_image else None)  # fmt: skip


def default_calibration(camera_id: int) -> Calibration:
    """ssl-vision's calibration of a camera nobody calibrated: f 500, principal point
    (390, 290), q (0.7, -0.7, 0, 0), t (0, 1250, 3500); its derived position as
    ssl-vision computes it, -R^T t with q normalised, is (1250, 0, 3500)."""
    return Calibration(camera_id, 500.0, (390.0, 290.0), 0.0, (0.7, -0.7, 0.0, 0.0),
                       (0.0, 1250.0, 3500.0), (1250.0, 0.0, 3500.0))  # fmt: skip


# -- the referee ---------------------------------------------------------------------------------
def team_info(name: str, goalkeeper: int) -> bytes:
    # TeamInfo: name 1, score 2, red_cards 3, yellow_card_times 4, yellow_cards 5,
    # timeouts 6, timeout_time 7, goalkeeper 8
    return (text(1, name) + uint(2, 0) + uint(3, 0) + uint(5, 0) + uint(6, 4)
            + uint(7, 300_000_000) + uint(8, goalkeeper))  # fmt: skip


def referee(t_us: int, stage: int, command: int, counter: int, cmd_t_us: int,
            blue_positive: bool | None) -> bytes:  # fmt: skip
    # Referee: packet_timestamp 1, stage 2, command 4, command_counter 5,
    # command_timestamp 6, yellow 7, blue 8, blue_team_on_positive_half 10
    body = uint(1, t_us) + uint(2, stage) + uint(4, command) + uint(5, counter)
    body += uint(6, cmd_t_us) + sub(7, team_info("Corpus Yellow", 0))
    body += sub(8, team_info("Corpus Blue", 1))
    if blue_positive is not None:
        body += uint(10, int(blue_positive))
    return body


STAGE_FIRST_HALF = 1
HALT, STOP, NORMAL_START, FORCE_START, TIMEOUT_YELLOW = 0, 1, 2, 3, 12

# referee timelines: (from s, stage, command)
REFEREE_TIMELINES = {
    "game": [(0.0, STAGE_FIRST_HALF, STOP), (0.5, STAGE_FIRST_HALF, NORMAL_START),
             (2.5, STAGE_FIRST_HALF, HALT), (3.0, STAGE_FIRST_HALF, FORCE_START)],
    "timeout": [(0.0, STAGE_FIRST_HALF, TIMEOUT_YELLOW)],
    "halt": [(0.0, STAGE_FIRST_HALF, HALT)],
}  # fmt: skip
RUNNING = {NORMAL_START, FORCE_START}


# -- the tracker (2020+) -------------------------------------------------------------------------
def tracked_frame(frame_number: int, t_s: float, ball, robots) -> bytes:
    """TrackerWrapperPacket: uuid 1, source_name 2, tracked_frame 3 (TrackedFrame:
    frame_number 1, timestamp 2, balls 3 {pos 1 (Vector3 x 1, y 2, z 3), visibility 3},
    robots 4 {robot_id 1 (id 1, team_color 2: 1 yellow, 2 blue), pos 2 (Vector2),
    orientation 3, visibility 6}); positions in metres."""
    frame = uint(1, frame_number) + f64(2, t_s)
    if ball is not None:
        frame += sub(3, sub(1, f32(1, ball[0] / 1000) + f32(2, ball[1] / 1000) + f32(3, 0.0))
                     + f32(3, 1.0))  # fmt: skip
    for colour, rid, x, y, o in robots:
        rob = sub(1, uint(1, rid) + uint(2, 1 if colour == 0 else 2))
        rob += sub(2, f32(1, x / 1000) + f32(2, y / 1000)) + f32(3, o) + f32(6, 1.0)
        frame += sub(4, rob)
    return text(1, "corpus-tracker-uuid") + text(2, "corpus tracker") + sub(3, frame)


# -- the game and the file -----------------------------------------------------------------------
@dataclass
class CorpusLog:
    """One simulated log. ``streams``: which vision wrappers carry every frame ("2010",
    "2014", or both, as the logs of 2014-2017 do: the same frame, camera id, frame number
    and t_capture in each); ``cameras``: the calibrations, one per camera id (the
    cameras with ``default_calibration`` see nothing and send empty frames); the
    calibrated ones tile the field along x."""

    field_size: FieldSize = FIELD_2016
    streams: tuple = ("2014",)
    cameras: tuple = ()
    tracker: bool = False
    index: bool = False
    referee: str = "game"  # a key of REFEREE_TIMELINES, or "none"
    duration_s: float = 4.0
    rate_hz: float = 60.0
    robots_per_team: int = 6
    geometry_every_s: float = 1.0
    gzip: bool = False
    truth: dict = field(default_factory=dict)

    def __post_init__(self):
        if not self.cameras:
            self.cameras = two_cameras_over(self.field_size, 4000.0)

    # the game: robots on slow ellipses, the ball on a faster one
    def robots(self, t: float):
        half_l, half_w = self.field_size.length / 2 - 300, self.field_size.width / 2 - 300
        out = []
        for colour in (0, 1):
            for rid in range(self.robots_per_team):
                phase = 2 * math.pi * (rid / self.robots_per_team) + colour * 0.7
                x = half_l * 0.9 * math.cos(0.3 * t + phase) * (1 if colour else -1)
                y = half_w * 0.8 * math.sin(0.2 * t + 1.3 * phase)
                out.append((colour, rid, x, y, (0.3 * t + phase) % (2 * math.pi) - math.pi))
        return out

    def ball(self, t: float):
        return (self.field_size.length * 0.4 * math.cos(0.9 * t),
                self.field_size.width * 0.35 * math.sin(1.1 * t))  # fmt: skip

    def _reach(self):
        """Which part of the floor each calibrated camera reports: the box its image
        spans around the point below it (from its height, focal length and image size;
        the image's columns along the camera's x axis), cut where the next camera is
        nearer by more than half an overlap strip of 300 mm."""
        live = [c for c in self.cameras if c.focal_length != 500.0]
        out = {}
        for c in live:
            rot = rotation(c.q)
            w, h = c.image or (2 * c.principal_point[0], 2 * c.principal_point[1])
            z = c.derived[2]
            along_x = abs(rot[0][0]) >= abs(rot[0][1])  # the image's width along field x?
            rw, rh = z * w / 2 / c.focal_length, z * h / 2 / c.focal_length
            out[c.camera_id] = (c.derived[0], c.derived[1], *((rw, rh) if along_x else (rh, rw)))
        return out

    def _sees(self, reach, cid, x, y):
        if cid not in reach:
            return False  # a default-calibrated camera looks at nothing
        cx, cy, rx, ry = reach[cid]
        if abs(x - cx) > rx or abs(y - cy) > ry:
            return False
        d = math.hypot(x - cx, y - cy)
        return all(math.hypot(x - ox, y - oy) >= d - 300.0
                   for o, (ox, oy, _, _) in reach.items() if o != cid)  # fmt: skip

    def referee_at(self, t: float):
        timeline = REFEREE_TIMELINES[self.referee]
        k = max(i for i, (t0, _, _) in enumerate(timeline) if t0 <= t)
        return k, timeline[k]

    def messages(self):
        """(receiver time ns, type, payload) in the order a logger writes them."""
        reach = self._reach()
        geometry_2014 = sub(1, self.field_size.field_2014())
        geometry_2010 = sub(1, self.field_size.field_2010())
        for c in self.cameras:
            geometry_2014 += sub(2, c.message())
            geometry_2010 += sub(2, c.message())
        frames = {c.camera_id: 0 for c in self.cameras}
        balls = {c.camera_id: 0 for c in self.cameras}
        seen_at = {}  # camera id -> frame times
        states: dict = {}
        n = int(self.duration_s * self.rate_hz)
        next_geometry = 0.0
        next_referee = 0.0
        tracked = 0
        out = []
        for k in range(n):
            t = k / self.rate_hz
            t_ns = T0_NS + int(round(t * 1e9))
            if self.referee != "none" and t >= next_referee:
                idx, (t0, stage, command) = self.referee_at(t)
                out.append((t_ns, 3, referee(t_ns // 1000, stage, command, idx,
                                             (T0_NS // 1000) + int(t0 * 1e6), True)))  # fmt: skip
                next_referee += 0.1
            if t >= next_geometry:
                for s in self.streams:
                    payload = sub(2, geometry_2010 if s == "2010" else geometry_2014)
                    out.append((t_ns + 1000, 2 if s == "2010" else 4, payload))
                next_geometry += self.geometry_every_s
            robots = self.robots(t)
            bx, by = self.ball(t)
            for c in self.cameras:
                cid = c.camera_id
                yellow = [detection_robot(r, x, y, o) for col, r, x, y, o in robots
                          if col == 0 and self._sees(reach, cid, x, y)]  # fmt: skip
                blue = [detection_robot(r, x, y, o) for col, r, x, y, o in robots
                        if col == 1 and self._sees(reach, cid, x, y)]  # fmt: skip
                ball = [detection_ball(bx, by)] if self._sees(reach, cid, bx, by) else []
                t_capture = (T0_NS / 1e9) + t - 0.004
                det = sub(1, detection_frame(frames[cid] + 1000, t_capture, t_capture + 0.002,
                                             cid, ball, yellow, blue))  # fmt: skip
                for s in self.streams:
                    out.append((t_ns + 2000 + 100 * cid, 2 if s == "2010" else 4, det))
                frames[cid] += 1
                balls[cid] += len(ball)
                seen_at.setdefault(cid, []).append(t)
            if self.tracker and k % 2 == 0:
                out.append((t_ns + 5000, 5, tracked_frame(tracked, (T0_NS / 1e9) + t,
                                                          (bx, by), robots)))  # fmt: skip
                tracked += 1
            if self.referee != "none":
                _, (_, stage, command) = self.referee_at(t)
                states[(stage, command)] = states.get((stage, command), 0) + 1
        self.truth = {
            "frames": frames,  # distinct frames per camera id (each written once per stream)
            "ball_detections": balls,
            "vision_messages": n * len(self.cameras) * len(self.streams),
            "running_s": sum(v for (s, c), v in states.items() if c in RUNNING) / self.rate_hz,
            "states_frames": states,
            "tracked_frames": tracked,
        }
        return out

    def write(self, path):
        """Write the log; returns the path. With ``index``, the 2021 index message ends
        the file: timestamp 0, its payload the int64 offset of every message, then the
        int64 size of the index message itself and the ASCII marker ``INDEXED`` (the
        marker's text is this corpus' assumption; readers skip the message whole)."""
        body = bytearray(b"SSL_LOG_FILE" + struct.pack(">i", 1))
        offsets = []
        for t_ns, mtype, payload in self.messages():
            offsets.append(len(body))
            body += struct.pack(">qii", t_ns, mtype, len(payload)) + payload
        if self.index:
            marker = b"INDEXED"
            payload = b"".join(struct.pack(">q", o) for o in offsets)
            size = 16 + len(payload) + 8 + len(marker)
            payload += struct.pack(">q", size) + marker
            body += struct.pack(">qii", 0, 6, len(payload)) + payload
        data = gzip.compress(bytes(body)) if self.gzip else bytes(body)
        with open(path, "wb") as f:
            f.write(data)
        return path


def two_cameras_over(fs: FieldSize, height: float, image=(780, 580), focal=None,
                     send_image=False) -> tuple:  # fmt: skip
    """Two calibrated cameras, one over each half, looking straight down (their image
    width along y, as a venue hangs them), focal length so that each sees its half."""
    half_x = fs.length / 4
    need = (fs.width / 2 + fs.boundary) / height  # tan of the half view across the field
    f = focal or image[0] / 2 / need
    return tuple(
        calibrated(k, (sx * half_x, 0.0, height), (sx * half_x, 0.0, 0.0), f, image,
                   width_along=(0.0, 1.0, 0.0), send_image=send_image)
        for k, sx in enumerate((-1, 1))
    )  # fmt: skip


def larc_like_cameras(fs: FieldSize = FIELD_2016) -> tuple:
    """Four camera ids as a 2016 venue sent them: two calibrated over the -x half (at
    4390 and 4520 mm, y = -1648 and +1624 mm, slightly tilted toward the field's
    length), two left at ssl-vision's default calibration. The heights and positions
    follow the published facts (../shared/ssl.md); the tilt and lens are made up."""
    x = -fs.length / 4
    return (
        calibrated(0, (x, -1648.0, 4390.0), (x - 200.0, -1500.0, 0.0), 560.0, (780, 580),
                   distortion=0.2, width_along=(1.0, 0.0, 0.0), send_image=False),
        calibrated(1, (x, 1624.0, 4520.0), (x - 150.0, 1500.0, 0.0), 560.0, (780, 580),
                   distortion=0.2, width_along=(1.0, 0.0, 0.0), send_image=False),
        default_calibration(2),
        default_calibration(3),
    )  # fmt: skip
