"""A made-up game written as an SSL log, with its true positions known.

Everything here is simulated: two teams of three robots on the f180-2006
field, two overhead cameras with an overlap strip (|x| <= 500 mm) running at
different frame rates, a referee that starts, halts and restarts the game,
goes to half time and switches sides and colours for the second half, and a
tracker. Used by the tests and the benchmarks; never presented as real data.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from camplan.core.logs import REFEREE, TRACKER, VISION_2014, LogWriter
from camplan.resources import ssl_referee_pb2, ssl_tracker_pb2, ssl_vision_pb2

T0 = 1_700_000_000 * 10**9  # receiver clock of the first message (ns)
YELLOW, BLUE = 0, 1

# Referee timeline: (from s, stage, command, yellow name, blue name, blue on positive half)
REFEREE_TIMELINE = [
    (0.0, 1, 1, "Alpha", "Beta", None),  # first half, STOP, side not yet announced
    (0.25, 1, 1, "Alpha", "Beta", True),
    (0.5, 1, 2, "Alpha", "Beta", True),  # NORMAL_START
    (2.0, 1, 0, "Alpha", "Beta", True),  # HALT
    (2.5, 1, 3, "Alpha", "Beta", True),  # FORCE_START
    (3.0, 2, 1, "Alpha", "Beta", True),  # half time, STOP
    (3.5, 4, 1, "Alpha", "Beta", False),  # second half: the teams switch sides
    (4.0, 4, 2, "Alpha", "Beta", False),  # NORMAL_START
]
RUNNING_COMMANDS = {2, 3, 8, 9, 10, 11}
CAMERAS = {
    0: {"rate": 60.0, "start": 0.001, "xmax": 500.0, "pos": (-1225.0, 0.0, 4000.0)},
    1: {"rate": 40.0, "start": 0.007, "xmin": -500.0, "pos": (1225.0, 0.0, 4000.0)},
}


@dataclass
class SimGame:
    duration_s: float = 5.5
    seed: int = 0
    tracker: bool = True
    noise_mm: float = 10.0
    colour_swap: bool = False  # the teams also swap colours at half time
    # truth: every detection written, (t_s, colour, id, x, y, camera)
    detections: list = field(default_factory=list)
    tracked: list = field(default_factory=list)  # (t_s, colour, id, x, y)
    balls: list = field(default_factory=list)  # every ball detection, (t_s, x, y, camera)

    @staticmethod
    def position(colour: int, rid: int, t: float) -> tuple[float, float]:
        """Piecewise constant: robots jump at 0.05 s past every whole second."""
        k = max(0, math.floor(t - 0.05))
        x = -1500.0 + 600.0 * rid + 100.0 * k
        y = -300.0 + 200.0 * rid + 50.0 * k
        return (x, y) if colour == YELLOW else (-x, -y - 100.0)

    def ball(self, t: float) -> tuple[float, float]:
        """The ball touches a robot (the robot changes every second) on its side away
        from the field's centre, where a camera near the centre may not see it."""
        k = max(0, math.floor(t - 0.05))
        colour, rid = [(YELLOW, 0), (BLUE, 1), (YELLOW, 2), (BLUE, 0), (YELLOW, 1), (BLUE, 2)][
            k % 6
        ]
        if not self.present(colour, rid, t):
            colour, rid = YELLOW, 1
        x, y = self.position(colour, rid, t)
        return x + (-115.0 if x < 0 else 115.0), y

    @staticmethod
    def present(colour: int, rid: int, t: float) -> bool:
        # Blue robot 2 leaves the field between 1.05 s and 2.05 s.
        return not (colour == BLUE and rid == 2 and 1.05 <= t < 2.05)

    def referee_state(self, t: float):
        state = REFEREE_TIMELINE[0]
        for entry in REFEREE_TIMELINE:
            if entry[0] <= t:
                state = entry
        if self.colour_swap and state[0] >= 3.5:
            state = state[:3] + (state[4], state[3]) + state[5:]
        return state

    def messages(self):
        """(t_s, type, protobuf message) in time order."""
        rng = np.random.default_rng(self.seed)
        self.detections, self.tracked, self.balls = [], [], []
        out = []
        # geometry first, at t = 0, then every second
        for t in np.arange(0.0, self.duration_s, 1.0):
            out.append((float(t), VISION_2014, self._geometry()))
        for t in np.arange(0.03, self.duration_s, 0.1):
            out.append((float(t), REFEREE, self._referee(float(t))))
        for cid, cam in CAMERAS.items():
            n = 0
            for t in np.arange(cam["start"], self.duration_s, 1.0 / cam["rate"]):
                t = float(t)
                pkt = ssl_vision_pb2.SSL_WrapperPacket()
                det = pkt.detection
                det.frame_number = n
                det.camera_id = cid
                det.t_capture = T0 / 1e9 + t
                det.t_sent = det.t_capture + 0.002
                n += 1
                for colour in (YELLOW, BLUE):
                    for rid in range(3):
                        if not self.present(colour, rid, t):
                            continue
                        x, y = self.position(colour, rid, t)
                        if x > cam.get("xmax", math.inf) or x < cam.get("xmin", -math.inf):
                            continue
                        nx, ny = rng.uniform(-self.noise_mm, self.noise_mm, 2)
                        r = (det.robots_yellow if colour == YELLOW else det.robots_blue).add()
                        r.robot_id = rid
                        r.x, r.y = x + nx, y + ny
                        r.confidence = 0.9
                        r.orientation = 0.0
                        r.pixel_x = r.pixel_y = 100.0
                        r.height = 150.0
                        self.detections.append((t, colour, rid, float(r.x), float(r.y), cid))
                bx, by = self.ball(t)
                if cam.get("xmin", -math.inf) <= bx <= cam.get("xmax", math.inf):
                    b = det.balls.add()
                    b.x, b.y, b.confidence = bx, by, 1.0
                    self.balls.append((t, float(b.x), float(b.y), cid))
                out.append((t, VISION_2014, pkt))
        if self.tracker:
            for t in np.arange(0.004, self.duration_s, 0.02):
                t = float(t)
                pkt = ssl_tracker_pb2.TrackerWrapperPacket(
                    uuid="sim-tracker", source_name="simulated"
                )
                fr = pkt.tracked_frame
                fr.timestamp = T0 / 1e9 + t
                for colour in (YELLOW, BLUE):
                    for rid in range(3):
                        if not self.present(colour, rid, t):
                            continue
                        x, y = self.position(colour, rid, t)
                        r = fr.robots.add()
                        r.robot_id.id = rid
                        r.robot_id.team_color = 1 if colour == YELLOW else 2
                        r.pos.x, r.pos.y = x / 1000.0, y / 1000.0
                        self.tracked.append(
                            (t, colour, rid, float(r.pos.x) * 1000.0, float(r.pos.y) * 1000.0)
                        )
                bx, by = self.ball(t)
                tb = fr.balls.add()
                tb.pos.x, tb.pos.y, tb.pos.z = bx / 1000.0, by / 1000.0, 0.0
                out.append((t, TRACKER, pkt))
        out.sort(key=lambda m: m[0])
        return out

    def _geometry(self):
        pkt = ssl_vision_pb2.SSL_WrapperPacket()
        f = pkt.geometry.field
        f.field_length, f.field_width, f.boundary_width = 4900, 3400, 300
        f.goal_width, f.goal_depth = 700, 180
        for cid, cam in CAMERAS.items():
            c = pkt.geometry.calib.add()
            c.camera_id = cid
            c.focal_length = 500.0
            c.derived_camera_world_tx, c.derived_camera_world_ty, c.derived_camera_world_tz = cam[
                "pos"
            ]
            c.pixel_image_width, c.pixel_image_height = 780, 580
        return pkt

    def _referee(self, t: float):
        _, stage, command, yname, bname, blue_pos = self.referee_state(t)
        ref = ssl_referee_pb2.Referee()
        ref.packet_timestamp = int(T0 / 1000 + t * 1e6)
        ref.stage = stage
        ref.command = command
        ref.command_counter = 1
        ref.yellow.name = yname
        ref.blue.name = bname
        if blue_pos is not None:
            ref.blue_team_on_positive_half = blue_pos
        return ref

    def write(self, path, compress: bool = False):
        msgs = self.messages()
        with LogWriter(path, compress=compress) as w:
            for t, mtype, pkt in msgs:
                w.write(T0 + int(round(t * 1e9)), mtype, pkt)
        return path

    # -- the truth ---------------------------------------------------------------------------
    def expected_counts(
        self,
        raster,
        team="all",
        mirror=False,
        running_only=True,
        source="vision",
        rate_hz=10.0,
        staleness_s=0.5,
    ):
        """Counts per raster cell, computed straight from what was written.

        A plain restatement of the sampling rule: at every sample time s (from the first
        message, every 1 / rate_hz, up to the last message), each robot whose latest
        report before s is at most staleness_s old counts once at that report's position,
        if the latest referee message before s says the game is running.
        """
        msgs = self.messages()
        ns = [T0 + int(round(t * 1e9)) for t, _, _ in msgs]
        t_first, t_last = min(ns), max(ns)
        ref = [(T0 + int(round(t * 1e9)), t) for t, mt, _ in msgs if mt == REFEREE]
        events = [
            (T0 + int(round(e[0] * 1e9)),) + tuple(e[1:5])
            for e in (self.detections if source == "vision" else self.tracked)
        ]
        period = int(round(1e9 / rate_hz))
        stale = int(round(staleness_s * 1e9))
        counts = np.zeros(raster.shape)
        k = 0
        while t_first + k * period <= t_last:
            s = t_first + k * period
            k += 1
            before = [t for t_ns, t in ref if t_ns < s]
            if not before:
                continue  # no game state yet (the log has referee messages)
            _, stage, command, yname, bname, blue_pos = self.referee_state(before[-1])
            running = command in RUNNING_COMMANDS and stage in (1, 4, 7, 10, 12)
            if running_only and not running:
                continue
            latest = {}
            for t_ns, colour, rid, x, y in events:
                if t_ns < s:
                    latest[(colour, rid)] = (t_ns, x, y)
            for (colour, _rid), (t_ns, x, y) in latest.items():
                if s - t_ns > stale:
                    continue
                name = yname if colour == YELLOW else bname
                if team in ("yellow", "blue") and colour != ("yellow", "blue").index(team):
                    continue
                if team not in ("yellow", "blue", "all") and name != team:
                    continue
                if mirror and blue_pos is not None:
                    if blue_pos if colour == BLUE else not blue_pos:
                        x, y = -x, -y
                i = math.floor((x - raster.x[0]) / raster.step + 0.5)
                j = math.floor((y - raster.y[0]) / raster.step + 0.5)
                if 0 <= i < raster.nx and 0 <= j < raster.ny:
                    counts[i, j] += 1
        return counts
