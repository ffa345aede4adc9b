"""Every log shape of tests/logshapes.py read right, and alike by the kernel's fast path
and by the sampler in Python: 1, 2, 4 and 8 cameras; every optional field present and
only the required ones; geometry alone and inside a detection wrapper; the legacy + 2014
double stream; tracker packets; vision restarts; robots seen twice; fields in reverse
order. The truth is what the writer wrote (it shares no code with the reader)."""

import numpy as np
import pytest

from camplan.core.logs.options import OccupancyOptions
from camplan.core.logs.reader import LogReader
from camplan.core.logs.sampling import _read
from camplan.core.solver import run
from tests import logshapes as ls

SHAPES = {s.name: s for s in ls.SHAPES}
NO_ID = ls.Shape("4 cameras, required fields without robot_id", every_field=False,
                 robot_id=False)  # fmt: skip


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    d = tmp_path_factory.mktemp("shapes")
    out = {}
    for k, shape in enumerate([*ls.SHAPES, NO_ID]):
        path = d / f"shape{k}.log"
        out[shape.name] = (str(path), ls.write(shape, path, 1.5, block_s=4.0), shape)
    return out


def _read_both(path, **opts):
    o = OccupancyOptions(**opts)
    got = []
    for kernel in (True, False):
        reader = LogReader(path)
        try:
            got.append((run(_read(reader, o, 0, 1, 4096, None, False, kernel)),
                        dict(reader.undecodable)))  # fmt: skip
        finally:
            reader.close()
    return got


@pytest.mark.parametrize("name", list(SHAPES))
@pytest.mark.parametrize("source", ["auto", "vision"])
def test_every_shape_reads_alike_in_the_kernel_and_in_python(written, name, source):
    path, truth, shape = written[name]
    (ks, ku), (ps, pu) = _read_both(path, source=source)
    assert ks.summary == ps.summary and ku == pu == {}
    assert ks.decoded == ps.decoded and ks.states == ps.states
    np.testing.assert_array_equal(ks.group_n, ps.group_n)
    np.testing.assert_array_equal(ks.group_colour, ps.group_colour)
    np.testing.assert_array_equal(ks.xy, ps.xy)


@pytest.mark.parametrize("name", list(SHAPES))
def test_every_shape_gives_what_was_written(written, name):
    path, truth, shape = written[name]
    (ks, _), _ = _read_both(path, source="vision")
    s = ks.summary
    assert s["warnings"] == []
    assert s["messages"]["total"] == truth["messages"]
    frames = {c["id"]: c["frames"] for c in s["cameras"]}
    per_camera = truth["vision_frames"] // shape.cameras  # each frame once, of one stream
    assert frames == {cam: per_camera for cam in range(shape.cameras)}
    assert set(s["vision_streams"]["used"].values()) == {"vision-2014"}
    assert s["vision_streams"]["duplicates"] == (truth["vision_frames"] if shape.double else 0)
    g = s["field_geometry"]
    assert (g["field_length"], g["field_width"], g["boundary_width"]) == ls.FIELD[:3]
    assert [c.get("position_mm", [])[:2] for c in s["cameras"]] == [
        [round(cx, 1), round(cy, 1)] for cx, cy, _, _ in ls.tiles(shape.cameras)
    ]
    # every robot is on a camera's tile at all times: each sample holds all 11 of a
    # team (a robot seen twice in a frame, or by two cameras, is one robot)
    n = ks.group_n[ks.group_n > 0]
    assert len(n) > 100 and set(n.tolist()) == {shape.robots_per_team}
    # the robots' positions lie on their paths: within the field the writer uses
    assert np.all(np.abs(ks.xy[:, 0]) <= 5400.0 + 40.0 + 1e-3)
    assert np.all(np.abs(ks.xy[:, 1]) <= 4000.0 + 1e-3)


@pytest.mark.parametrize("source", ["auto", "vision"])
def test_robots_without_ids_are_all_robot_0(written, source):
    # robot_id is optional: a writer that leaves it out sends robot 0 every time (the
    # proto2 default), and the reader takes them as one robot a team, as the runtime does
    path, truth, shape = written[NO_ID.name]
    (ks, ku), (ps, pu) = _read_both(path, source=source)
    assert ks.summary == ps.summary and ku == pu == {}
    np.testing.assert_array_equal(ks.xy, ps.xy)
    n = ks.group_n[ks.group_n > 0]
    assert set(n.tolist()) == {1}


def test_the_tracker_is_taken_where_it_is_and_gives_every_robot(written):
    path, truth, shape = written["4 cameras, tracker packets"]
    (ks, _), _ = _read_both(path, source="auto")
    assert ks.summary["source_used"] == "tracker"
    n = ks.group_n[ks.group_n > 0]
    assert set(n.tolist()) == {shape.robots_per_team}


def test_the_writer_moves_every_time_on_when_it_writes_a_block_again(tmp_path):
    # the corpus itself: a second block is the first with its times and frame numbers
    # moved on by a block (read back with protobuf's runtime, camplan's schema aside)
    from camplan.resources import ssl_vision_pb2

    path = tmp_path / "two.log"
    truth = ls.write(ls.SHAPES[0], path, 0.0, block_s=1.0)
    assert truth["blocks"] == 1
    truth = ls.write(ls.SHAPES[0], path, 0.2, block_s=1.0)
    data = path.read_bytes()
    pos, frames = 16, []
    while pos < len(data):
        t, mt, size = ls._HEAD.unpack_from(data, pos)
        if mt == 4:
            pkt = ssl_vision_pb2.SSL_WrapperPacket.FromString(data[pos + 16 : pos + 16 + size])
            if pkt.HasField("detection"):
                d = pkt.detection
                frames.append((t, d.frame_number, d.t_capture, d.t_capture_camera))
        pos += 16 + size
    f = np.array([r[2:] for r in frames])
    t_ns = np.array([r[0] for r in frames], np.int64)
    assert truth["blocks"] >= 2 and len(f) == 60 * truth["blocks"]
    assert set(np.diff([r[1] for r in frames]).tolist()) == {1}
    np.testing.assert_allclose(np.diff(t_ns), 1e9 / 60, atol=1)
    np.testing.assert_allclose(np.diff(f[:, 0]), 1 / 60, atol=1e-6)
    np.testing.assert_allclose(np.diff(f[:, 1]), 1 / 60, atol=1e-6)


def test_a_geometry_is_keyed_by_its_own_bytes_where_it_can_be():
    # a packet that repeats the geometry beside a new detection frame is the same
    # geometry (not read again); anything unusual keys on the whole packet
    from camplan.core.logs.sampling import _geometry_bytes

    def field(number, body):
        return bytes([number << 3 | 2, len(body)]) + body

    geo = b"\x0a\x04\x08\x01\x10\x02"
    assert _geometry_bytes(field(1, b"\x08\x07") + field(2, geo)) == ("geometry", geo)
    assert _geometry_bytes(field(2, geo) + field(1, b"\x08\x09")) == ("geometry", geo)
    assert _geometry_bytes(field(2, geo)) == ("geometry", geo)
    for odd in (field(2, geo) + field(2, geo),  # twice: merged by the runtime
                field(1, b"\x08\x07"),  # no geometry
                field(2, geo) + b"\x18\x01",  # another field
                field(2, geo)[:-1],  # cut short
                b"\x12\xff\xff\xff\xff\xff\xff"):  # a length that never ends  # fmt: skip
        assert _geometry_bytes(odd) == ("packet", odd)


def _tracked_by_runtime(payload):
    from collections import Counter

    from camplan.core.logs.frames import tracker_frame

    got = tracker_frame(Counter(), packets=True)(payload, 7)
    return None if got is None else got[:2]


def _tracked_by_kernel(payload):
    from camplan.core.kernels import framing

    b = np.frombuffer(payload, np.uint8)
    ids = np.zeros((2, framing.NID), np.int64)
    xy = np.zeros((2, framing.NID, 2))
    n = np.zeros(2, np.int64)
    u8 = np.zeros(4, np.uint8)
    st = framing.decode_tracked(b, 0, len(b), ids, xy, n, u8.view(np.uint32), u8.view(np.float32))
    got = tuple({int(ids[c, k]): (7, *xy[c, k].tolist()) for k in range(n[c])} for c in (0, 1))
    return st, got


def _tracked_payloads():
    def robot(rid, colour, x, y, extra=b""):
        r = ls._len(1, ls._vint(1, rid) + ls._vint(2, colour))
        return r + ls._len(2, ls._f32(1, x) + ls._f32(2, y)) + ls._f32(3, 0.5) + extra

    def frame(*robots, head=b"", frame_extra=b""):
        f = ls._vint(1, 9) + ls._f64(2, 1.5) + frame_extra
        f += b"".join(ls._len(4, r) for r in robots)
        return head + ls._len(1, b"uuid") + ls._len(3, f)

    plain = frame(robot(1, 1, 0.5, -1.25), robot(2, 2, 3.0, 4.0), robot(1, 1, 0.75, 0.0))
    return {
        "plain": plain,
        "shape": ls.tracked(5, 1.5, (100.0, 200.0), ls.players(3.0, 11)),
        "no robots": frame(),
        "no frame": ls._len(1, b"uuid"),
        "unknown colour": frame(robot(3, 0, 1.0, 1.0), robot(4, 1, 1.0, 2.0)),
        "no pos": frame(ls._len(1, ls._vint(1, 5) + ls._vint(2, 2))),
        "nan": frame(robot(6, 2, float("nan"), 1.0)),
        "id above 31": frame(robot(40, 1, 1.0, 1.0)),
        "team colour 7": frame(robot(4, 7, 1.0, 1.0)),
        "negative colour": frame(robot(4, -1, 1.0, 1.0)),
        "robot_id twice": frame(ls._len(1, ls._vint(1, 2)) + ls._len(1, ls._vint(2, 1))),
        "frame twice": plain + ls._len(3, ls._vint(1, 3)),
        "a ball": frame(frame_extra=ls._len(3, ls._len(1, ls._f32(1, 1.0)) + ls._f32(3, 1.0))),
        "a bad ball": frame(frame_extra=ls._len(3, ls._len(1, b"\x0d\x00"))),
        "vel": frame(robot(7, 1, 1.0, 1.0, ls._len(4, ls._f32(1, 0.1)))),
        "bad vel": frame(robot(7, 1, 1.0, 1.0, ls._len(4, b"\x0d"))),
        "unknown field": frame(frame_extra=ls._vint(9, 1)),
        "name not ascii": ls._len(2, "Tür".encode()) + frame(),
        "name not utf-8": ls._len(2, b"\xff\xfe") + frame(),
        "cut short": plain[:-3],
        "garbage": bytes(range(200, 256)) * 2,
        "long id varint": frame(
            ls._len(1, b"\x08\x81\x80\x80\x80\x80\x00" + ls._vint(2, 1))
        ),  # id 1 in six bytes: the runtime takes it, the kernel leaves it
    }


@pytest.mark.parametrize("name", list(_tracked_payloads()))
def test_the_kernel_reads_a_tracker_packet_as_the_runtime_or_leaves_it(name):
    from camplan.core.kernels import framing

    payload = _tracked_payloads()[name]
    st, got = _tracked_by_kernel(payload)
    want = _tracked_by_runtime(payload)
    if st == framing.OK:
        assert want is not None
        assert [list(d) for d in got] == [list(d) for d in want]  # the dicts' order too
        for g, w in zip(got, want, strict=True):
            np.testing.assert_array_equal(np.array(list(g.values())), np.array(list(w.values())))
    plain = {"plain", "shape", "no robots", "no frame", "unknown colour", "no pos", "nan",
             "a ball", "vel"}  # fmt: skip
    assert (st == framing.OK) == (name in plain)


def _referee_sequence():
    """Referee payloads in a row, each with whether it gives the state what the one
    before gave (the kernel may skip decoding it)."""
    v, ln = ls._vint, ls._len

    def team(name=b"Y", extra=b""):
        return ln(1, name) + v(2, 0) + extra + v(8, 1)

    plain_yellow, plain_blue = team(), team(b"B")

    def ref(t, stage=1, command=2, yellow=plain_yellow, blue=plain_blue, half=1, extra=b""):
        body = v(1, t) + (v(2, stage) if stage is not None else b"") + v(3, 2 * t)
        body += v(4, command) if command is not None else b""
        body += v(5, 1) + v(6, 99) + extra
        body += (ln(7, yellow) if yellow is not None else b"") + ln(8, blue)
        return body + (v(10, half) if half is not None else b"")

    return [
        (ref(1), False),  # the first: decoded
        (ref(2), True),  # only the clocks changed
        (ref(3), True),
        (ref(4, command=3), False),  # a new command
        (ref(5, command=3), True),
        (ref(6, command=3, yellow=team(b"Z")), False),  # a new name
        (ref(7, command=3, yellow=team(b"Z", v(5, 2))), True),  # TeamInfo's unknown field
        (ref(8, command=3, yellow=None), False),  # no yellow: absent is not the same
        (ref(9, command=3, yellow=None), True),
        (ref(10, command=3, yellow=team(b"Z"), half=None), False),
        (ref(11, command=3, yellow=team(b"Z"), half=None), True),
        (ref(12, command=3, yellow=team(b"Z"), half=None, extra=ln(9, b"\x0d\0\0\0\0")), True),
        (ref(13, command=3, yellow=team(b"Z"), half=None) + ln(7, team(b"Q")), False),  # twice
        (ref(14, command=3, yellow=team(b"Z"), half=None), False),  # after one not plain
        (ref(15, command=3, yellow=team(b"Z"), half=None)[:-1], False),  # cut short
        (ref(16, command=3, yellow=team(b"Z"), half=None), False),
        (ref(17, command=3, yellow=team(b"Z"), half=None, extra=v(2, 2**40)), False),
        (ref(18, stage=None, command=None), False),
        (ref(19, stage=None, command=None), True),
        (ref(20, command=1, yellow=team(b"\xff\xfe")), False),  # a name not UTF-8
        (ref(21, command=1, yellow=team(b"\xff\xfe")), True),
    ]


def test_a_referee_message_that_gives_the_state_nothing_new_is_found_so():
    from camplan.core.kernels import framing
    from camplan.core.logs.messages import DecodeError
    from camplan.core.logs.referee import GameState
    from camplan.resources import ssl_referee_pb2

    seq = _referee_sequence()
    buf = b"".join(p for p, _ in seq)
    start, pos = [], 0
    for p, _ in seq:
        start.append(pos)
        pos += len(p)
    n = len(seq)
    same = np.empty(n + 1, np.int64)
    types = np.array([3] * n + [4], np.int64)  # (a vision message after them: not referee)
    framing.referee_repeats(np.frombuffer(buf + b"\0", np.uint8),
                            np.array(start + [pos], np.int64),
                            np.array([len(p) for p, _ in seq] + [1], np.int64), types,
                            same)  # fmt: skip
    assert same.tolist() == [int(want) for _, want in seq] + [0]
    # and where it says so, the runtime's state after the message is the one before it
    values = GameState().values()
    for k, (p, _) in enumerate(seq):
        try:
            pkt = ssl_referee_pb2.Referee.FromString(p)
        except DecodeError:
            assert not same[k]
            continue
        after = GameState.after(values, pkt)
        if same[k]:
            assert after == values
        values = after
