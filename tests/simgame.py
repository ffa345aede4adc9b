"""Made-up games written as SSL logs, with their truth known.

``SimGame`` is the log readers' fixture (exact truth for counts, timing, referee
states, colour and side changes); ``SimMatch`` is a plausible match (the ball never
passes through robots, dribbles, passes and shots, goalkeepers, formations; see its
``MatchParams`` for every parameter and its source) for the replay and the agreement
study.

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

from camplan.core.logs.reader import REFEREE, TRACKER, VISION_2014, LogWriter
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


# -- a plausible match -------------------------------------------------------------------------
@dataclass
class MatchParams:
    """The simulated match's parameters, and where each comes from.

    From the rules and the league (../shared/ssl.md): robot radius 90 mm and height at
    most 150 mm; ball radius 21.5 mm; a kick at most 6.5 m/s; Division B fields 9 x 6 m
    with 6 robots a side. From TIGERs Mannheim's Sumatra: the dribbler's flat front at
    75 mm from the centre. Assumed (typical of SSL play, not measured here): robots
    move at up to 2 m/s accelerating at 3 m/s^2; a free ball decelerates at 0.4 m/s^2
    rolling on carpet; passes at 2.5-4.5 m/s, shots at 5-6.5 m/s; a dribble lasts 0.8-3 s
    at up to 1.2 m/s; contacts with robots rebound with restitution 0.5; vision noise
    5 mm; two cameras at 60 Hz splitting the field at x = 0 with a 300 mm overlap.
    """

    field_length: float = 9000.0
    field_width: float = 6000.0
    goal_width: float = 1000.0
    robots_per_team: int = 6
    r_robot: float = 90.0
    front_mm: float = 75.0
    r_ball: float = 21.5
    heights: tuple = (140.0, 120.0)  # yellow, blue (mm)
    robot_speed: float = 2000.0  # mm/s
    robot_accel: float = 3000.0  # mm/s^2
    dribble_speed: float = 1200.0
    dribble_s: tuple = (0.8, 3.0)
    ball_decel: float = 400.0  # mm/s^2
    pass_speed: tuple = (2500.0, 4500.0)
    shot_speed: tuple = (5000.0, 6500.0)
    shoot_from: float = 2500.0  # mm from the opponent's goal
    restitution: float = 0.5
    noise_mm: float = 5.0
    dt: float = 1.0 / 60.0


class SimMatch:
    """A simulated match whose games could be real (issue 13): the ball never passes
    through a robot (contact and rebound against the robot's shape, the disc cut by its
    flat front), a robot dribbles the ball at its front for seconds at a time facing where
    it goes, passes and shots travel at plausible speeds and slow down, goalkeepers guard
    their goals, the others keep a formation shifted toward the ball and face it. Written
    as an SSL log (vision at 60 Hz from two cameras, referee at 10 Hz, geometry at 1 Hz).

    Truth, per simulation step: ``truth`` rows (t_s, ball x, y, state, holder) where state
    is "free", "dribbled" or "contact" (touching a robot this step) and holder is
    (colour, id) or None; ``robots_truth`` (t_s -> (colour, id, x, y, orientation)).
    Never presented as real data.
    """

    def __init__(self, duration_s: float = 60.0, seed: int = 0, params: MatchParams | None = None):
        self.duration_s = float(duration_s)
        self.seed = int(seed)
        self.p = params or MatchParams()
        self.truth: list = []
        self.robot_log: list = []
        self.placements = 0  # balls placed back into play after 3 s stuck

    # -- the game ----------------------------------------------------------------------------
    def simulate(self):
        """Run the match; returns the per-step states (t, robots (2, n, 4), ball (2,))."""
        p = self.p
        rng = np.random.default_rng(self.seed)
        n = p.robots_per_team
        hl, hw = p.field_length / 2, p.field_width / 2
        # formation (yellow defends -x): keeper, then field players
        home = np.zeros((2, n, 2))
        for c, sgn in ((YELLOW, -1.0), (BLUE, 1.0)):
            home[c, 0] = (sgn * (hl - 250.0), 0.0)
            for k in range(1, n):
                row, col = divmod(k - 1, 3)
                home[c, k] = (sgn * (hl * (0.65 - 0.35 * row)), (col - 1) * hw * 0.55)
        pos = home + rng.normal(0, 100, home.shape)
        vel = np.zeros_like(pos)
        ori = np.where(np.arange(2)[:, None] == YELLOW, 0.0, math.pi) * np.ones((2, n))
        ball = np.zeros(2)
        bvel = np.zeros(2)
        holder = None  # (colour, id)
        release_at = 0.0
        cooldown = {}  # (colour, id) -> time it may touch the ball again
        still_since, still_at = 0.0, ball.copy()  # a ball no robot can get out is placed
        states = []
        steps = int(self.duration_s / p.dt)
        dribble_off = p.front_mm + p.r_ball
        for step in range(steps):
            t = step * p.dt
            contact = False
            # -- robots choose where to go ------------------------------------------------
            target = np.empty_like(pos)
            for c in (YELLOW, BLUE):
                sgn = -1.0 if c == YELLOW else 1.0
                for k in range(n):
                    if k == 0:  # the goalkeeper: on its goal line, between ball and goal
                        gy = float(np.clip(ball[1], -p.goal_width / 2, p.goal_width / 2))
                        target[c, k] = (sgn * (hl - 250.0), gy)
                    else:
                        target[c, k] = home[c, k] + 0.35 * (ball - home[c, k])
                # the field player nearest a free ball chases it
                if holder is None:
                    d = np.hypot(*(pos[c, 1:] - ball).T)
                    k = 1 + int(np.argmin(d))
                    ahead = (
                        ball - np.array([math.cos(ori[c, k]), math.sin(ori[c, k])]) * dribble_off
                    )
                    target[c, k] = ahead
            if holder is not None:
                hc, hk = holder
                goal = np.array([hl if hc == YELLOW else -hl, 0.0])
                target[hc, hk] = pos[hc, hk] + 600.0 * (goal - pos[hc, hk]) / max(
                    np.hypot(*(goal - pos[hc, hk])), 1.0)  # fmt: skip
            # -- robots move (speed and acceleration limited) and keep apart -----------------
            for c in (YELLOW, BLUE):
                for k in range(n):
                    top = p.dribble_speed if holder == (c, k) else p.robot_speed
                    want = target[c, k] - pos[c, k]
                    dist = np.hypot(*want)
                    v_des = want / dist * min(top, dist / 0.3) if dist > 1 else np.zeros(2)
                    dv = v_des - vel[c, k]
                    lim = p.robot_accel * p.dt
                    if np.hypot(*dv) > lim:
                        dv *= lim / np.hypot(*dv)
                    vel[c, k] += dv
            pos += vel * p.dt
            flat = pos.reshape(-1, 2)
            for _ in range(2):  # robots do not overlap
                for a in range(len(flat)):
                    for b in range(a + 1, len(flat)):
                        d = flat[b] - flat[a]
                        dd = np.hypot(*d)
                        if dd < 2 * p.r_robot and dd > 1e-9:
                            push = (2 * p.r_robot - dd) / 2 * d / dd
                            flat[a] -= push
                            flat[b] += push
            pos[..., 0] = np.clip(pos[..., 0], -hl - 200, hl + 200)
            pos[..., 1] = np.clip(pos[..., 1], -hw - 200, hw + 200)
            # orientation: the dribbler faces where it goes, the others face the ball
            for c in (YELLOW, BLUE):
                for k in range(n):
                    if holder == (c, k):
                        v = vel[c, k]
                        if np.hypot(*v) > 50:
                            ori[c, k] = math.atan2(v[1], v[0])
                    else:
                        d = ball - pos[c, k]
                        if np.hypot(*d) > 1:
                            want = math.atan2(d[1], d[0])
                            turn = (want - ori[c, k] + math.pi) % (2 * math.pi) - math.pi
                            ori[c, k] += float(np.clip(turn, -6.0 * p.dt, 6.0 * p.dt))
            # -- the ball ------------------------------------------------------------------
            if holder is not None:
                hc, hk = holder
                u = np.array([math.cos(ori[hc, hk]), math.sin(ori[hc, hk])])
                ball = pos[hc, hk] + u * dribble_off
                bvel = vel[hc, hk].copy()
                goal = np.array([hl if hc == YELLOW else -hl, 0.0])
                if t >= release_at:
                    if np.hypot(*(goal - ball)) < p.shoot_from:
                        aim = goal + (0.0, rng.uniform(-0.4, 0.4) * p.goal_width)
                        speed = rng.uniform(*p.shot_speed)
                    else:
                        mates = [k for k in range(1, n) if k != hk]
                        mate = int(rng.choice(mates))
                        aim = pos[hc, mate] + vel[hc, mate] * 0.5
                        speed = rng.uniform(*p.pass_speed)
                    d = aim - ball
                    bvel = d / max(np.hypot(*d), 1.0) * speed
                    ori[hc, hk] = math.atan2(d[1], d[0])
                    u = np.array([math.cos(ori[hc, hk]), math.sin(ori[hc, hk])])
                    ball = pos[hc, hk] + u * (dribble_off + 2.0)
                    cooldown[holder] = t + 0.4
                    holder = None
            else:
                speed = np.hypot(*bvel)
                if speed > 0:
                    bvel *= max(0.0, speed - p.ball_decel * p.dt) / speed
                ball = ball + bvel * p.dt
                # contact with a robot: a catch at its front, else a rebound off its shape
                for c in (YELLOW, BLUE):
                    for k in range(n):
                        d = ball - pos[c, k]
                        dist = np.hypot(*d)
                        reach = p.r_robot + p.r_ball
                        if dist >= reach:
                            continue
                        u = np.array([math.cos(ori[c, k]), math.sin(ori[c, k])])
                        along = float(d @ u)
                        frontal = along > p.front_mm - 5 and abs(float(d @ (-u[1], u[0]))) < 60
                        slow = np.hypot(*(bvel - vel[c, k])) < 3000
                        if frontal and slow and cooldown.get((c, k), -1) <= t:
                            holder = (c, k)
                            release_at = t + rng.uniform(*p.dribble_s)
                            ball = pos[c, k] + u * dribble_off
                            bvel = vel[c, k].copy()
                            contact = True
                            break
                        # rebound: the nearest point of the cut disc to the ball's centre
                        if along > p.front_mm:  # against the flat front
                            normal = u
                            depth = p.front_mm + p.r_ball - along
                        else:
                            normal = d / max(dist, 1e-9)
                            depth = reach - dist
                        if depth > 0:
                            ball = ball + normal * depth
                            rel = bvel - vel[c, k]
                            vn = float(rel @ normal)
                            if vn < 0:
                                bvel = bvel - (1 + p.restitution) * vn * normal
                            contact = True
                    if holder is not None:
                        break
                # walls at the field's boundary, goals
                if abs(ball[0]) > hl and abs(ball[1]) < p.goal_width / 2:
                    ball = np.zeros(2)  # a goal: the ball back to the centre
                    bvel = np.zeros(2)
                for axis, lim in ((0, hl + 250.0), (1, hw + 250.0)):
                    if abs(ball[axis]) > lim:
                        ball[axis] = math.copysign(lim, ball[axis])
                        bvel[axis] = -p.restitution * bvel[axis]
            # no robot overlaps the ball: one that still does (pushed by another, or next to
            # a dribbled ball) steps back from it
            for c in (YELLOW, BLUE):
                for k in range(n):
                    if holder == (c, k):
                        continue
                    gap, normal = self._gap(ball, pos[c, k], ori[c, k])
                    if gap < p.r_ball:
                        pos[c, k] -= normal * (p.r_ball - gap + 0.5)
                        contact = True
            # ball placement (as the referee orders): a free ball that has not moved for
            # 3 s (pinned in a corner between two chasers) is put 1 m toward the centre
            if holder is not None or np.hypot(*(ball - still_at)) > 30.0:
                still_since, still_at = t, ball.copy()
            elif t - still_since > 3.0:
                ball = ball - 1000.0 * ball / max(np.hypot(*ball), 1.0)
                bvel = np.zeros(2)
                still_since, still_at = t, ball.copy()
                self.placements += 1
            state = "dribbled" if holder is not None else ("contact" if contact else "free")
            self.truth.append((t, float(ball[0]), float(ball[1]), state, holder))
            states.append((t, np.concatenate([pos, ori[..., None]], axis=2).copy(), ball.copy()))
        return states

    def _gap(self, ball, centre, orientation):
        """Distance from the ball's centre to a robot's shape (the disc cut by its flat
        front; 0 inside) and the unit normal from the shape toward the ball."""
        p = self.p
        d = ball - centre
        u = np.array([math.cos(orientation), math.sin(orientation)])
        w = np.array([-u[1], u[0]])
        along, lat = float(d @ u), float(d @ w)
        half = math.sqrt(p.r_robot**2 - p.front_mm**2)
        if along > p.front_mm and abs(lat) <= half:
            return along - p.front_mm, u
        if along > p.front_mm:  # beyond a corner of the flat face
            corner = u * p.front_mm + w * math.copysign(half, lat)
            v = d - corner
            dist = float(np.hypot(*v))
            return dist, v / max(dist, 1e-9)
        dist = float(np.hypot(*d))
        return max(0.0, dist - p.r_robot), d / max(dist, 1e-9)

    # -- the log -----------------------------------------------------------------------------
    def write(self, path, cameras=None):
        """Write the match as an SSL log; ``cameras``: (x, y, z) of the two vision
        cameras in the calibration packets (default 4 m over each half's centre)."""
        p = self.p
        rng = np.random.default_rng(self.seed + 1)
        states = self.simulate()
        hl = p.field_length / 2
        cams = cameras or [(-hl / 2, 0.0, 4000.0), (hl / 2, 0.0, 4000.0)]
        with LogWriter(path) as w:
            frame = 0
            for t, robots, ball in states:
                ts = T0 + int(round(t * 1e9))
                if frame % 60 == 0:
                    w.write(ts, VISION_2014, self._geometry(cams))
                if frame % 6 == 0:
                    w.write(ts + 1000, REFEREE, self._referee(t))
                for cid, (xlo, xhi) in enumerate(((-1e9, 150.0), (-150.0, 1e9))):
                    pkt = ssl_vision_pb2.SSL_WrapperPacket()
                    det = pkt.detection
                    det.frame_number, det.camera_id = frame, cid
                    det.t_capture = ts / 1e9
                    det.t_sent = det.t_capture + 0.002
                    for c in (YELLOW, BLUE):
                        for k in range(p.robots_per_team):
                            x, y, o = robots[c, k]
                            if not xlo <= x <= xhi:
                                continue
                            r = (det.robots_yellow if c == YELLOW else det.robots_blue).add()
                            r.robot_id = k
                            r.x = float(x + rng.normal(0, p.noise_mm))
                            r.y = float(y + rng.normal(0, p.noise_mm))
                            r.orientation = float(o)
                            r.confidence = 0.95
                            r.pixel_x = r.pixel_y = 100.0
                            r.height = p.heights[c]
                    if xlo <= ball[0] <= xhi:
                        b = det.balls.add()
                        b.x = float(ball[0] + rng.normal(0, p.noise_mm))
                        b.y = float(ball[1] + rng.normal(0, p.noise_mm))
                        b.confidence, b.pixel_x, b.pixel_y = 0.9, 100.0, 100.0
                    w.write(ts + 2000 + cid, VISION_2014, pkt)
                self.robot_log.append((t, robots))
                frame += 1
        return path

    def _geometry(self, cams):
        p = self.p
        pkt = ssl_vision_pb2.SSL_WrapperPacket()
        f = pkt.geometry.field
        f.field_length, f.field_width = int(p.field_length), int(p.field_width)
        f.boundary_width, f.goal_width, f.goal_depth = 300, int(p.goal_width), 180
        for cid, (x, y, z) in enumerate(cams):
            c = pkt.geometry.calib.add()
            c.camera_id, c.focal_length = cid, 500.0
            c.derived_camera_world_tx, c.derived_camera_world_ty = x, y
            c.derived_camera_world_tz = z
            c.pixel_image_width, c.pixel_image_height = 780, 580
        return pkt

    def _referee(self, t: float):
        ref = ssl_referee_pb2.Referee()
        ref.packet_timestamp = int(T0 / 1000 + t * 1e6)
        ref.stage = 1
        ref.command = 2 if t >= 0.5 else 1  # NORMAL_START after half a second of STOP
        ref.command_counter = 1
        ref.yellow.name, ref.blue.name = "Sim Yellow", "Sim Blue"
        ref.blue_team_on_positive_half = True
        return ref
