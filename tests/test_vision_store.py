"""The cameras' side of sampling in arrays (``KernelVision``, the framing kernel's
robots decoder and its resolution of the pending frames) against the same in Python
(``PythonVision``: ``Pending`` and the protobuf runtime): the robots of a frame as the
runtime reads them, and whole reads giving the same samples, the same frames decoded and
the same undecodable payloads on clean, damaged and odd logs."""

import os
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from camplan.core.kernels import tables as kern
from camplan.core.logs.frames import vision_frame
from camplan.core.logs.options import OccupancyOptions
from camplan.core.logs.reader import (
    REFEREE,
    VISION_2010,
    VISION_2014,
    LogError,
    LogReader,
    LogWriter,
)
from camplan.core.logs.sampling import _read
from camplan.core.solver import run
from camplan.resources import ssl_vision_pb2
from tests import logcorpus as lc
from tests.simgame import SimGame, SimMatch

# -- one frame's robots ----------------------------------------------------------------


def _kernel_robots(payload: bytes):
    """(status, [(id, x, y)] yellow, [(id, x, y)] blue) from the kernel."""
    b = np.frombuffer(payload, np.uint8)
    ids = np.zeros((2, kern.NID), np.int64)
    xy = np.zeros((2, kern.NID, 2))
    n = np.zeros(2, np.int64)
    u8 = np.zeros(4, np.uint8)
    st = kern.decode_robots(b, 0, len(b), ids, xy, n, u8.view(np.uint32), u8.view(np.float32))
    groups = [[(int(ids[c, i]), *xy[c, i].tolist()) for i in range(n[c])] for c in (0, 1)]
    return st, *groups


def _runtime_robots(payload: bytes):
    """None (undecodable) or ([(id, x, y)] yellow, [(id, x, y)] blue), from the runtime,
    in the order of its dicts (ids above 31 dropped)."""
    got = vision_frame(Counter())(payload, 0)
    if got is None:
        return None
    return tuple([(rid, x, y) for rid, (_, x, y) in d.items()] for d in got[:2])


def _frame(robots_y=((1, 10.5, -20.25),), robots_b=((2, 3.0, 4.0),), cam=1, extra=b"") -> bytes:
    body = lc.uint(1, 7) + lc.f64(2, 1.5) + lc.f64(3, 1.6) + lc.uint(4, cam)
    body += lc.sub(5, lc.detection_ball(100.0, 200.0))
    for rid, x, y in robots_y:
        body += lc.sub(6, lc.detection_robot(rid, x, y, 0.5))
    for rid, x, y in robots_b:
        body += lc.sub(7, lc.detection_robot(rid, x, y, -0.5))
    return lc.sub(1, body + extra)


def _odd_frames():
    """Payloads the kernel must read as the runtime does, or leave to it (FAIL)."""
    robot = lc.detection_robot
    out = {
        "plain": _frame(),
        "many": _frame(
            [(i, i * 10.0, -i * 1.0) for i in range(11)],
            [(i, -i * 10.0, i * 3.0) for i in range(11)],
        ),  # fmt: skip
        "no robots": _frame((), ()),
        "an id twice": _frame([(3, 1.0, 1.0), (5, 2.0, 2.0), (3, 9.0, 9.0)]),
        "id 31": _frame([(31, 1.0, 2.0)]),
        "id 32": _frame([(32, 1.0, 2.0), (1, 5.0, 5.0)]),
        "id 2**32": _frame([(2**32 + 3, 1.0, 2.0)]),
        "empty wrapper": b"",
        "no detection, unknown field": lc.uint(9, 3),
        "geometry too": _frame() + lc.sub(2, lc.sub(1, lc.uint(1, 9000))),
        "two detection frames": _frame() + _frame(((4, 1.0, 1.0),)),
        "unknown field in the frame": _frame(extra=lc.uint(20, 5) + lc.f32(21, 1.0)),
        "a group in the frame": _frame(extra=bytes([0x9B, 0x01, 0x9C, 0x01])),
        "x as a varint": lc.sub(1, lc.uint(4, 1) + lc.sub(6, lc.uint(2, 1) + lc.uint(3, 5))),
        "x twice": lc.sub(1, lc.sub(6, robot(1, 1.0, 2.0, 0.0) + lc.f32(3, 77.0))),
        "a robot without fields": lc.sub(1, lc.sub(6, b"") + lc.sub(7, b"")),
        "unknown field in a robot": lc.sub(1, lc.sub(6, robot(1, 1.0, 2.0, 0.0) + lc.uint(30, 1))),
        "nan": _frame([(1, float("nan"), float("inf"))]),
        "ball area as a float": lc.sub(1, lc.sub(5, lc.f32(2, 1.0)) + lc.sub(6, robot(1, 1, 2, 0))),
        "camera as a double": lc.sub(1, lc.f64(4, 1.0) + lc.sub(6, robot(1, 1.0, 2.0, 0.0))),
        "long varint id": lc.sub(1, lc.sub(6, bytes([0x10, 0x81, 0x80, 0x80, 0x80, 0x00]))),
    }
    rng = np.random.default_rng(3)
    base = _frame([(i, i * 10.0, 1.0) for i in range(6)], [(i, 2.0, i * 5.0) for i in range(6)])
    for k in range(300):
        b = bytearray(base)
        for _ in range(int(rng.integers(1, 4))):
            b[int(rng.integers(len(b)))] = int(rng.integers(256))
        out[f"flipped {k}"] = bytes(b)
    for k in range(0, len(base), 7):
        out[f"cut at {k}"] = base[:k]
    return out


ODD = _odd_frames()


@pytest.mark.parametrize("name", sorted(ODD, key=lambda n: (n.split()[0], len(n), n)))
def test_the_kernel_reads_a_frames_robots_as_the_runtime_or_leaves_it(name):
    payload = ODD[name]
    st, ys, bs = _kernel_robots(payload)
    runtime = _runtime_robots(payload)
    if st == kern.OK:
        assert runtime is not None, "the kernel read what the runtime cannot"
        # the same ids, in the same order, the same values (repr: exact, and NaN as NaN)
        assert repr((ys, bs)) == repr(runtime)
    else:
        assert st == kern.FAIL


@pytest.mark.parametrize(
    "name",
    ["plain", "many", "no robots", "an id twice", "id 31", "empty wrapper", "x twice",
     "unknown field in the frame", "a robot without fields", "unknown field in a robot",
     "long varint id"],
)  # fmt: skip
def test_the_kernel_takes_the_plain_frames_itself(name):
    st, ys, bs = _kernel_robots(ODD[name])
    assert st == kern.OK
    assert (ys, bs) == _runtime_robots(ODD[name])


def test_the_kernel_leaves_the_odd_frames_to_the_runtime():
    for name in ["id 32", "id 2**32", "geometry too", "two detection frames", "x as a varint",
                 "a group in the frame", "ball area as a float", "camera as a double"]:  # fmt: skip
        assert _kernel_robots(ODD[name])[0] == kern.FAIL, name
    # and the runtime reads some of them: their robots then come from it
    assert _runtime_robots(ODD["id 32"]) == ([(1, 5.0, 5.0)], [(2, 3.0, 4.0)])
    assert _runtime_robots(ODD["geometry too"]) is not None


def test_a_nan_is_read_as_the_runtime_reads_it():
    st, ys, _ = _kernel_robots(ODD["nan"])
    assert st == kern.OK
    (rid, x, y), = ys  # fmt: skip
    assert rid == 1 and np.isnan(x) and y == float("inf")


# -- whole reads -----------------------------------------------------------------------


def _read_both(path, **opts):
    """(kernel, python) reads of ``path``: the LogSamples and the reader's undecodable
    counts."""
    o = OccupancyOptions(**opts)
    out = []
    for kernel in (True, False):
        reader = LogReader(path)
        try:
            samples = run(_read(reader, o, 0, 1, 4096, None, False, kernel))
            out.append((samples, dict(reader.undecodable)))
        finally:
            reader.close()
    return out


def _assert_same(path, **opts):
    (ks, ku), (ps, pu) = _read_both(path, **opts)
    assert ks.summary == ps.summary
    assert ku == pu
    assert ks.decoded == ps.decoded
    assert ks.states == ps.states
    np.testing.assert_array_equal(ks.group_state, ps.group_state)
    np.testing.assert_array_equal(ks.group_colour, ps.group_colour)
    np.testing.assert_array_equal(ks.group_n, ps.group_n)
    np.testing.assert_array_equal(ks.xy, ps.xy)  # (NaN where NaN)
    assert ks.reader_warnings == ps.reader_warnings
    return ks


def _rewritten(src, dst, change):
    """``src``'s messages through ``change(k, t_ns, type, payload) -> [(t, type, payload)]``."""
    reader = LogReader(src)
    try:
        with LogWriter(dst) as w:
            for k, (t, mtype, _, payload) in enumerate(reader.frames()):
                for m in change(k, t, mtype, bytes(payload)):
                    w.write(*m)
    finally:
        reader.close()
    return dst


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    d = tmp_path_factory.mktemp("store")
    out = {
        "sim": SimGame().write(d / "sim.log"),
        "gz": SimGame(seed=2).write(d / "sim.log.gz", compress=True),
        "swap": SimGame(colour_swap=True, seed=1).write(d / "swap.log"),
        "match": SimMatch(duration_s=12.0, seed=5).write(d / "match.log"),
    }
    for name, log in {
        "2010": lc.CorpusLog(streams=("2010",)),
        "both": lc.CorpusLog(streams=("2010", "2014")),
        "larc": lc.CorpusLog(
            streams=("2010", "2014"), cameras=lc.larc_like_cameras(), referee="timeout"
        ),  # fmt: skip
    }.items():
        log.write(d / f"{name}.log")
        out[name] = d / f"{name}.log"
    vision = SimGame(tracker=False, duration_s=6.0).write(d / "vision.log")
    out["vision"] = vision
    rng = np.random.default_rng(1)

    def misses(k, t, mtype, payload):
        # each robot report dropped with probability 0.4: the kernel goes back for them
        if mtype == VISION_2014:
            pkt = ssl_vision_pb2.SSL_WrapperPacket.FromString(payload)
            for group in (pkt.detection.robots_yellow, pkt.detection.robots_blue):
                for i in reversed(range(len(group))):
                    if rng.random() < 0.4:
                        del group[i]
            payload = pkt.SerializeToString()
        return [(t, mtype, payload)]

    out["misses"] = _rewritten(vision, d / "misses.log", misses)

    def damaged(k, t, mtype, payload):
        # bit flips in one vision payload of 15; some frames with geometry beside the
        # detection, ids above 31 and cameras from 1020 up (more than the slots at first)
        if mtype != VISION_2014:
            return [(t, mtype, payload)]
        pkt = ssl_vision_pb2.SSL_WrapperPacket.FromString(payload)
        if pkt.HasField("detection"):
            if k % 11 == 0:
                pkt.geometry.field.field_length = 9000
            if k % 13 == 0:
                r = pkt.detection.robots_blue.add()
                r.robot_id, r.x, r.y = 40 + k % 5, 1.0, 2.0
            if k % 17 == 0:
                pkt.detection.camera_id = 1020 + k % 9
            if k % 19 == 0 and len(pkt.detection.robots_yellow) > 1:
                r = pkt.detection.robots_yellow.add()
                r.CopyFrom(pkt.detection.robots_yellow[0])
                r.x += 5.0
        b = bytearray(pkt.SerializeToString())
        if k % 15 == 0 and b:
            for _ in range(2):
                b[int(rng.integers(len(b)))] = int(rng.integers(256))
        return [(t, mtype, bytes(b))]

    out["damaged"] = _rewritten(vision, d / "damaged.log", damaged)

    def clock(k, t, mtype, payload):
        # a jump forward at message 400, a stretch back at 900, late packets now and then
        if k >= 400:
            t += 900 * 10**9
        if 900 <= k < 960:
            t -= 2 * 10**9
        if k % 37 == 0:
            t -= 30 * 10**6
        return [(t, mtype, payload)]

    out["clock"] = _rewritten(vision, d / "clock.log", clock)

    def gaps(k, t, mtype, payload):
        # a camera silent for a while (its robots go stale), referee messages twice
        if mtype == VISION_2014:
            pkt = ssl_vision_pb2.SSL_WrapperPacket.FromString(payload)
            if pkt.detection.camera_id == 0 and 300 <= k < 1200:
                return []
        if mtype == REFEREE:
            return [(t, mtype, payload), (t + 1, mtype, payload)]
        return [(t, mtype, payload)]

    out["gaps"] = _rewritten(vision, d / "gaps.log", gaps)

    def legacy_late(k, t, mtype, payload):
        # a 2010 copy of every other frame: cameras change stream as the log goes on
        out = [(t, mtype, payload)]
        if mtype == VISION_2014 and k % 2 == 0:
            out.insert(0, (t, VISION_2010, payload))
        return out

    out["legacy"] = _rewritten(vision, d / "legacy.log", legacy_late)

    def referee_damage(k, t, mtype, payload):
        # a match whose referee changes its state often: some referee payloads damaged
        # (undecodable, or decoded to another state), some sent twice, the copy late
        if mtype != REFEREE:
            return [(t, mtype, payload)]
        b = bytearray(payload)
        if k % 7 == 0 and b:
            b[int(rng.integers(len(b)))] ^= 0xFF
        out = [(t, mtype, bytes(b))]
        if k % 5 == 0:
            out.append((t - 3 * 10**6, mtype, payload))
        return out

    out["referee"] = _rewritten(out["match"], d / "referee.log", referee_damage)

    reader = LogReader(vision)
    try:
        last = max(t for t, *_ in reader.frames())
    finally:
        reader.close()

    def clock_end(k, t, mtype, payload):
        # the clock jumps to the end of int64 (the last message at 2**63 - 1): the next
        # sample time passes 2**63, which the kernel's int64 cannot hold
        return [(t - last + (2**63 - 1) if k >= 300 else t, mtype, payload)]

    out["clock end"] = _rewritten(vision, d / "clock_end.log", clock_end)

    def cameras(k, t, mtype, payload):
        # every other detection frame from a camera of its own, as damage can name them
        # (thousands of cameras: the kernel's tables grow, and a resolution saves only
        # the cameras it changes)
        if mtype == VISION_2014:
            pkt = ssl_vision_pb2.SSL_WrapperPacket.FromString(payload)
            if pkt.HasField("detection") and k % 2 == 0:
                pkt.detection.camera_id = 100 + k
            payload = pkt.SerializeToString()
        return [(t, mtype, payload)]

    out["cameras"] = _rewritten(vision, d / "cameras.log", cameras)
    return out


@pytest.mark.parametrize(
    "name", ["sim", "gz", "swap", "match", "2010", "both", "larc", "vision", "misses",
             "damaged", "clock", "gaps", "legacy", "referee", "clock end", "cameras"],
)  # fmt: skip
@pytest.mark.parametrize(
    "opts",
    [{"source": "vision"}, {"source": "vision", "rate_hz": 60.0, "staleness_s": 0.1}],
    ids=["10Hz", "60Hz"],
)
def test_the_kernel_samples_as_python_does(logs, name, opts):
    ks = _assert_same(logs[name], **opts)
    if name not in ("2010",):
        assert len(ks.xy) > 0


def test_the_damaged_log_takes_every_path(logs, monkeypatch):
    # what the damaged log is for: undecodable frames, frames the runtime reads for the
    # kernel, ids above 31 and far cameras all occur
    from camplan.core.logs import store

    asked: Counter = Counter()
    real = store.KernelVision._decode_with_runtime

    def spy(self, f):
        real(self, f)
        asked[int(self.pf[f, kern.P_KIND])] += 1

    monkeypatch.setattr(store.KernelVision, "_decode_with_runtime", spy)
    (ks, ku), _ = _read_both(logs["damaged"], source="vision")
    assert asked[kern.DECODED] > 10 and asked[kern.BAD] > 0
    assert ku.get(VISION_2014, 0) > 0
    assert any("ids above 31" in w for w in ks.summary["warnings"])
    assert any(c["id"] >= 1020 for c in ks.summary["cameras"])


def test_a_distribution_reads_with_the_kernel(logs, monkeypatch):
    # the default read (no replay) is the kernel's; the replay's keeps the packets
    from camplan.core.logs import store

    made = []
    real = store.KernelVision.__init__

    def spy(self, *a, **k):
        made.append(self)
        real(self, *a, **k)

    monkeypatch.setattr(store.KernelVision, "__init__", spy)
    reader = LogReader(logs["sim"])
    try:
        s = run(_read(reader, OccupancyOptions(source="vision"), 0, 1, 4096))
    finally:
        reader.close()
    # the cameras' tables and, beside them, the tracker's
    assert [type(m).__name__ for m in made] == ["KernelVision", "KernelTracker"]
    assert made[0].tracker is made[1]
    assert 0 < made[0].decoded and made[0].decoded + made[1].decoded == s.decoded


def test_the_referee_log_has_damaged_referee_messages_and_many_states(logs):
    # what the referee log is for: referee messages the runtime cannot decode (the
    # kernel's loop leaves them to the Python loop) among many states in a block
    (ks, ku), (ps, _) = _read_both(logs["referee"], source="vision")
    assert ku.get(REFEREE, 0) > 0
    assert len(ks.states) >= 4 and ks.summary["referee_states"] == ps.summary["referee_states"]


@pytest.mark.slow
@pytest.mark.parametrize("name", ["sim", "both", "referee"])
def test_mutated_logs_are_read_alike_by_the_kernel_and_python(tmp_path, logs, name):
    # bit flips, truncations, spliced garbage, bad sizes, types and timestamps, gzip
    # damage (test_fuzz_logs' mutations) of a log with referee, tracker and geometry, of
    # one with both vision streams, and of a match with damaged referee messages
    from tests.test_fuzz_logs import mutate

    base = Path(logs[name]).read_bytes()
    rng = np.random.default_rng(27)
    path = tmp_path / "m.log"
    read = 0
    for _ in range(int(os.environ.get("CAMPLAN_FUZZ_SCALE", "1")) * 60):
        path.write_bytes(mutate(base, rng))
        try:
            _assert_same(path, source="vision")
            _assert_same(path, source="auto", rate_hz=30.0)
        except LogError:
            continue
        read += 1
    assert read > 30
