"""From frames to robot reports: the latest report of every robot (per source), the
detection frames or tracker packets not decoded yet, and which of them a sample time
needs decoded (the lazy decoding).
"""

from __future__ import annotations

from array import array
from collections import Counter, defaultdict

import numpy as np

from camplan.core.logs.referee import (
    BLUE,
    YELLOW,
)

#: Robot ids camplan keeps (a team has at most 16 robots, ids 0-15; twice that allows for
#: odd setups): a damaged frame's ids beyond it are ignored and counted, so that one frame
#: cannot make every sample carry thousands of robots.
MAX_ROBOT_ID = 31


class Sampler:
    """The latest report of every robot from one source, and the samples taken from it.

    With ``record``, every sample time's fresh robots are kept as groups (the sample time's
    game state, a colour, how many) and their positions: the :class:`LogSamples` that
    :func:`bin_samples` turns into counts.
    """

    def __init__(self, record: bool):
        self.latest: tuple[dict, dict] = ({}, {})  # per colour: robot id -> (t_ns, x, y)
        self.packets = 0
        self.stats: Counter = Counter()  # reasons found while reading (other tracker source)
        self.record = record
        self.points = _Points()
        # for replays only: robot heights (colour, id) -> mm, and the latest ball (t, x, y)
        self.heights: tuple[dict, dict] = ({}, {})
        # per colour: robot id -> orientation (rad), for the replay
        self.orient: tuple[dict, dict] = ({}, {})
        self.ball = None

    def sample(self, t_ns, stale_ns, state_id) -> None:
        if not self.record:
            return
        oldest = t_ns - stale_ns
        for colour, latest in zip((YELLOW, BLUE), self.latest, strict=True):
            if latest:
                # the fresh robots' x, y, x, y, ...
                xy = [v for (ts, x, y) in latest.values() if ts >= oldest for v in (x, y)]
                if xy:
                    self.points.add(state_id, colour, xy)


def finite_points(sampler) -> int:
    """How many finite robot positions ``sampler``'s samples hold."""
    xy = sampler.points.array()
    return int(np.isfinite(xy).all(axis=1).sum()) if len(xy) else 0


class _Points:
    """The samples' groups and (x, y) float64 positions, packed as they come (8 bytes a
    number: a long log's samples take a few MB)."""

    def __init__(self):
        self.xy = array("d")  # x, y, x, y, ...
        self.groups = array("q")  # state id, colour, n: three numbers a group

    def add(self, state_id, colour, xy) -> None:
        """A group of robots: ``xy`` their x, y, x, y, ..."""
        self.groups.extend((state_id, colour, len(xy) >> 1))
        self.xy.fromlist(xy)

    def array(self) -> np.ndarray:
        return np.frombuffer(self.xy, dtype=np.float64).reshape(-1, 2)

    def group_array(self) -> np.ndarray:
        return np.frombuffer(self.groups, dtype=np.int64).reshape(-1, 3)


class Pending:
    """Detection frames (or tracker packets) not decoded yet, per camera (or source).

    A robot's report counts at a sample time when it is that robot's latest. Of the frames
    a camera sent since the last sample time, its newest is decoded. An older one is
    decoded only when the newest lacks a robot the camera reported within the staleness
    window (the robot left its view, or was missed in the newest frame): then the camera's
    frames are decoded from the newest back until every such robot's latest report is
    found (a later report by another camera settles it too). A camera's first frames, and
    all frames when ``eager`` (the replay, which reads balls and heights too), are all
    decoded. Reports are applied latest first wins, so a robot two cameras report takes
    the later report, as when every frame is decoded.

    What this leaves out: a robot that a camera had not reported for the staleness window,
    that appears in one of its frames between two sample times and is missing from its
    newest, and that no later frame of another camera reports (a one-frame ghost
    detection, say). Every frame decoded, it would count at the sample time with that
    report; here it counts from the next frame that is decoded. On the test games (and
    the benchmark's) the counts are the same cell by cell as with every frame decoded;
    on logs made to miss most reports they can differ.
    """

    def __init__(self, decode, eager: bool, stale_ns: int):
        self.decode = decode  # payload -> (list of (colour, id, x, y), packet) or None
        self.eager = eager
        self.stale_ns = stale_ns
        # key -> [(FrameBlock, index)]; the stream offset orders them as the file
        self.frames: defaultdict = defaultdict(list)
        self.reported: dict = {}  # key -> per colour {id: (ts, x, y) of its latest report}
        self.decoded = 0
        self.counts: Counter = Counter()  # key -> frames added (counted when consumed)

    def clear(self) -> None:
        self.count()
        self.frames.clear()
        self.reported.clear()

    def count(self) -> Counter:
        """Frames added per key (all of them: call when reading ends)."""
        for key, lst in self.frames.items():
            self.counts[key] += len(lst)
            self.frames[key] = []
        return self.counts

    def resolve(self, und, latest, keep: bool) -> list:
        """Decode what the sample now needs and bring ``latest`` (per colour: robot id ->
        (t_ns, x, y)) up to date; with ``keep`` the frames decoded, as (seq, ts, packet)
        in file order (for the replay's balls and heights)."""
        stale = self.stale_ns
        decode = self.decode
        kept: list = []
        newest = []  # (seq, yellow, blue) of every camera's newest frame
        work = []
        counts = self.counts
        for key, lst in self.frames.items():
            if not lst:
                continue
            counts[key] += len(lst)
            first = key not in self.reported
            rep: tuple[dict, dict] = self.reported.setdefault(key, ({}, {}))
            j = len(lst) - 1
            got = None
            while j >= 0 and got is None:
                block, k = lst[j]
                ts, mtype, seq, payload = block.frame(k)
                got = decode(payload, ts)
                self.decoded += 1
                j -= 1
                if got is None:
                    und.later(mtype, seq)
            if got is None:
                lst.clear()
                continue
            ys, bs, pkt = got
            newest.append((seq, ys, bs))
            if keep:
                kept.append((seq, ts, pkt))
            # the robots this camera reported lately that its newest frame lacks
            ry, rb = rep
            ry.update(ys)
            rb.update(bs)
            need: set | None
            if self.eager or first:
                need = None
            elif len(ry) == len(ys) and len(rb) == len(bs):
                need = set()  # it reported lately only the robots its newest frame has
            else:
                need = set()
                for c, r in ((YELLOW, ry), (BLUE, rb)):
                    for rid, v in list(r.items()):
                        if v[0] == ts:
                            continue
                        if ts - v[0] <= stale:
                            need.add((c, rid))
                        else:
                            del r[rid]  # stale: it no longer counts
            if need is None or need:
                work.append((lst, j, need, rep))
            else:
                lst.clear()
        # the newest frames in file order: a robot two cameras report takes the later
        if len(newest) > 1:
            newest.sort(key=lambda f: f[0])
        ly, lb = latest
        for _, ys, bs in newest:
            ly.update(ys)
            lb.update(bs)
        if not work:
            return kept
        # Back from the newest where a robot is missing, until its latest report is found;
        # a report decoded for a later frame (of another camera too) settles it.
        best: dict = {}  # robot -> the latest frame (seq) decoded that reports it

        def best_of(robot):
            """best[robot], filled from the newest frames when first asked for."""
            seq = best.get(robot)
            if seq is None:
                colour, rid = robot
                seq = -1
                for s, ys, bs in newest:  # in file order: the last that reports it
                    if rid in (bs if colour == BLUE else ys):
                        seq = s
                best[robot] = seq
            return seq

        for lst, j, need, rep in work:
            ry, rb = rep
            while j >= 0:
                block, k = lst[j]
                ts, mtype, seq = block.ts[k], block.type[k], block.offset[k]
                j -= 1
                if need is not None:
                    need = {r for r in need if best_of(r) < seq}
                    if not need:
                        break
                got = decode(block.frame(k)[3], ts)
                self.decoded += 1
                if got is None:
                    und.later(mtype, seq)
                    continue
                ys, bs, pkt = got
                if keep:
                    kept.append((seq, ts, pkt))
                for c, group, r, lat in ((YELLOW, ys, ry, ly), (BLUE, bs, rb, lb)):
                    # within a frame the last report of an id wins (as in file order)
                    for rid, v in group.items():
                        robot = (c, rid)
                        if best_of(robot) <= seq:
                            best[robot] = seq
                            lat[rid] = v
                        if r.get(rid, (-1,))[0] < ts:
                            r[rid] = v
                        if need is not None:
                            need.discard(robot)
            lst.clear()
        if len(kept) > 1:
            kept.sort(key=lambda f: f[0])
        return kept


def vision_frame(bad_ids):
    from google.protobuf.message import DecodeError  # protobuf: only when a log is read

    from camplan.resources import ssl_vision_pb2

    vision = ssl_vision_pb2.SSL_WrapperPacket.FromString
    top = MAX_ROBOT_ID

    def decode(payload, ts):
        try:
            pkt = vision(payload)
        except DecodeError:
            return None
        det = pkt.detection
        # an id twice in a frame: its last report (as in file order)
        ys = {r.robot_id: (ts, r.x, r.y) for r in det.robots_yellow}
        bs = {r.robot_id: (ts, r.x, r.y) for r in det.robots_blue}
        for rows, group in ((ys, det.robots_yellow), (bs, det.robots_blue)):
            if rows and max(rows) > top:
                for r in group:
                    if r.robot_id > top:
                        bad_ids[r.robot_id] += 1
                for rid in [rid for rid in rows if rid > top]:
                    del rows[rid]
        return ys, bs, pkt

    return decode


def tracker_frame(bad_ids, packets: bool = True):
    """payload, ts -> (yellow, blue, packet) of a tracker packet (per colour: robot id ->
    (ts, x mm, y mm)), or None if undecodable. Without ``packets`` (a read that keeps
    none) the robots are read from the wire format by the framing kernel where it can
    (:func:`~camplan.core.kernels.framing.decode_tracked`), the packet None; the
    protobuf runtime reads the rest."""
    from google.protobuf.message import DecodeError  # protobuf: only when a log is read

    from camplan.resources import ssl_tracker_pb2

    tracker = ssl_tracker_pb2.TrackerWrapperPacket.FromString
    if not packets:
        import numpy as np

        from camplan.core.kernels.framing import NID, OK, decode_tracked

        ids = np.zeros((2, NID), np.int64)
        xy = np.zeros((2, NID, 2))
        n = np.zeros(2, np.int64)
        u8 = np.zeros(4, np.uint8)
        u32, f32 = u8.view(np.uint32), u8.view(np.float32)

    def decode(payload, ts):
        if not packets:
            b = np.frombuffer(payload, np.uint8)
            if decode_tracked(b, 0, len(b), ids, xy, n, u32, f32) == OK:
                ys, bs = (
                    {rid: (ts, x, y) for rid, (x, y) in
                     zip(ids[c, : n[c]].tolist(), xy[c, : n[c]].tolist(), strict=True)}
                    for c in (0, 1)
                )  # fmt: skip
                return ys, bs, None
        try:
            pkt = tracker(payload)
        except DecodeError:
            return None
        ys: dict = {}
        bs: dict = {}
        for r in pkt.tracked_frame.robots:
            rid = r.robot_id
            if not 0 <= rid.id <= MAX_ROBOT_ID:
                bad_ids[rid.id] += 1
                continue
            c = rid.team_color
            if c == 1:
                ys[rid.id] = (ts, r.pos.x * 1000.0, r.pos.y * 1000.0)
            elif c == 2:
                bs[rid.id] = (ts, r.pos.x * 1000.0, r.pos.y * 1000.0)
        return ys, bs, pkt

    return decode


def apply_vision(smp, frames) -> None:
    """The replay's extras (heights, orientations, the ball) from decoded frames."""
    for _, ts, pkt in frames:
        det = pkt.detection
        hy, hb = smp.heights
        oy, ob = smp.orient
        for r in det.robots_yellow:
            if r.HasField("height") and r.height > 0:
                hy[r.robot_id] = r.height
            if r.HasField("orientation"):
                oy[r.robot_id] = r.orientation
        for r in det.robots_blue:
            if r.HasField("height") and r.height > 0:
                hb[r.robot_id] = r.height
            if r.HasField("orientation"):
                ob[r.robot_id] = r.orientation
        if len(det.balls):
            b = max(det.balls, key=lambda b: b.confidence)
            smp.ball = (ts, b.x, b.y)


def apply_tracker(smp, frames) -> None:
    """The replay's extras (orientations, the ball) from decoded tracker packets."""
    for _, ts, pkt in frames:
        frame = pkt.tracked_frame
        for r in frame.robots:
            c = r.robot_id.team_color
            if c in (1, 2) and r.HasField("orientation") and 0 <= r.robot_id.id <= MAX_ROBOT_ID:
                smp.orient[YELLOW if c == 1 else BLUE][r.robot_id.id] = r.orientation
        if len(frame.balls):
            b = frame.balls[0]
            smp.ball = (ts, b.pos.x * 1000.0, b.pos.y * 1000.0)
