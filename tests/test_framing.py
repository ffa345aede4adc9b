"""The framing kernel against its plain-Python reference, and its vision envelope against
the protobuf runtime: on the test games, on every kind of header, and on envelopes
mutated at random (the kernel may leave a camera to the runtime, never get one wrong)."""

import random
import struct

import numpy as np
import pytest

from camplan.core.kernels import framing as _framing
from camplan.core.logs import reader as logs
from camplan.core.logs.messages import VISION_HEAD
from camplan.core.logs.reader import LogReader
from camplan.resources import ssl_vision_pb2
from tests.simgame import SimGame, SimMatch

HEADER = struct.Struct(">qii")


def _kernel(buf: bytes, pos: int = 0, end: int | None = None, cap: int | None = None):
    end = len(buf) if end is None else end
    cap = (end - pos) // 16 + 1 if cap is None else cap
    arrays = [np.empty(cap, np.int64) for _ in range(6)]
    b = np.frombuffer(buf, np.uint8)
    n, p = _framing.frame_buffer(b, pos, end, logs.MAX_PAYLOAD, *arrays)
    return (n, p, *(a[:n].tolist() for a in arrays))


def _run_ends(ts, cam):
    """The reference of run_end: from k, plain detection frames whose times never go back."""
    out = []
    for k in range(len(ts)):
        if cam[k] < 0:
            out.append(k)
            continue
        j = k + 1
        while j < len(ts) and cam[j] >= 0 and ts[j] >= ts[j - 1]:
            j += 1
        out.append(j)
    return out


def _reference(buf: bytes, pos: int = 0, end: int | None = None, cap: int | None = None):
    end = len(buf) if end is None else end
    cap = (end - pos) // 16 + 1 if cap is None else cap
    return _framing.frame_reference(buf, pos, end, logs.MAX_PAYLOAD, cap, VISION_HEAD)


def _agree(kernel, reference):
    """Everything equal, except a camera the kernel leaves to the runtime (ASK)."""
    kn, kp, *k = kernel
    rn, rp, *r = reference
    assert (kn, kp) == (rn, rp)
    assert k[:4] == r[:4]
    for kc, rc in zip(k[4], r[4], strict=True):
        assert kc == rc or kc == _framing.ASK, (kc, rc)
    assert k[5] == _run_ends(k[0], k[4])


def test_constants_agree_with_the_reader():
    assert (_framing.NOT_VISION, _framing.ASK, _framing.LEGACY0) == (
        logs.NOT_VISION, logs.ASK, logs.LEGACY0)  # fmt: skip
    assert _framing.VISION_2014 == logs.VISION_2014
    assert (_framing.FIRST_TYPE, _framing.LAST_TYPE) == (logs.UNKNOWN, logs.TRACKER)


@pytest.fixture(scope="module")
def game_bytes(tmp_path_factory):
    d = tmp_path_factory.mktemp("framing")
    out = {}
    for name, g in (("sim", SimGame(duration_s=6.0)), ("match", SimMatch(duration_s=6.0))):
        path = g.write(d / f"{name}.log")
        out[name] = path.read_bytes()
    return out


@pytest.mark.parametrize("name", ["sim", "match"])
def test_kernel_equals_the_reference_on_the_test_games(game_bytes, name):
    data = game_bytes[name]
    kernel, reference = _kernel(data, 16), _reference(data, 16)
    _agree(kernel, reference)
    n, pos, ts, mtype, start, size, cam, run_end = kernel
    assert pos == len(data) and n > 500
    assert max(e - k for k, e in enumerate(run_end)) >= 2  # runs of several frames
    # every plain detection frame gets its camera from the kernel; ASK only with geometry
    vision = [i for i in range(n) if mtype[i] == logs.VISION_2014]
    asked = [i for i in vision if cam[i] == _framing.ASK]
    for i in asked:
        pkt = VISION_HEAD(data[start[i] + 16 : start[i] + 16 + size[i]])
        assert pkt.HasField("geometry")
    assert len(asked) < len(vision) / 20
    assert set(reference[6]) - {_framing.ASK, _framing.NOT_VISION} == set(cam) - {
        _framing.ASK,
        _framing.NOT_VISION,
    }


def test_the_legacy_streams_frames_get_their_camera_too(tmp_path):
    # the double stream of 2014-2017 (tests/logshapes.py): each frame as a type 2 and a
    # type 4 message; the kernel gives the type 2 copy's camera as LEGACY0 - camera
    from tests import logshapes

    shape = logshapes.Shape("double", cameras=4, double=True)
    logshapes.write(shape, tmp_path / "double.log", 0.3, block_s=1.0)
    data = (tmp_path / "double.log").read_bytes()
    kernel, reference = _kernel(data, 16), _reference(data, 16)
    _agree(kernel, reference)
    n, pos, ts, mtype, start, size, cam, run_end = kernel
    legacy = [c for t, c in zip(mtype, cam, strict=True) if t == logs.VISION_2010]
    new = [c for t, c in zip(mtype, cam, strict=True) if t == logs.VISION_2014]
    plain = [c for c in new if c >= 0]  # (geometry packets are ASK)
    assert len(plain) >= 4 * 60 and sorted({_framing.LEGACY0 - c for c in legacy if c <= -3}) == [
        0, 1, 2, 3]  # fmt: skip
    assert sorted(_framing.LEGACY0 - c for c in legacy if c <= -3) == sorted(plain)


@pytest.mark.parametrize("name", ["sim", "match"])
def test_kernel_equals_the_reference_cut_anywhere(game_bytes, name):
    """Buffers that end mid-message, and outputs shorter than the messages."""
    data = game_bytes[name]
    rng = random.Random(3)
    for _ in range(60):
        end = rng.randrange(16, len(data))
        cap = rng.choice([1, 7, 1000, None])
        _agree(_kernel(data, 16, end, cap), _reference(data, 16, end, cap))


def _msg(ts: int, mtype: int, payload: bytes, size: int | None = None) -> bytes:
    return HEADER.pack(ts, mtype, len(payload) if size is None else size) + payload


@pytest.mark.parametrize(
    ("header", "framed"),
    [
        ((5, 4, 3), 3),  # plain
        ((-1, 4, 3), 1),  # a timestamp with the top bit set is negative: stop
        ((1 << 62, 3, 0), 2),  # size 0: then 'xyz' is read as a header
        ((5, 0, 3), 1),  # blank: the careful path's
        ((5, 6, 3), 1),  # index
        ((5, 7, 3), 1),
        ((5, -1, 3), 1),
        ((5, 1, 3), 3),
        ((5, 5, 3), 3),
        ((5, 4, -3), 1),
        ((5, 4, logs.MAX_PAYLOAD + 1), 1),
        ((5, 4, 1000), 1),  # beyond the buffer
    ],
)
def test_headers_stop_where_the_reference_stops(header, framed):
    ts, mtype, size = header
    buf = _msg(1, 3, b"abc") + HEADER.pack(ts, mtype, size) + b"xyz" + _msg(2, 3, b"")
    kernel = _kernel(buf)
    _agree(kernel, _reference(buf))
    assert kernel[0] == framed


def _varint(v: int) -> bytes:
    out = bytearray()
    while True:
        b = v & 0x7F
        v >>= 7
        if v:
            out.append(b | 0x80)
        else:
            out.append(b)
            return bytes(out)


def _field(num: int, wt: int, value: bytes) -> bytes:
    return _varint(num << 3 | wt) + value


def _len(num: int, body: bytes) -> bytes:
    return _field(num, 2, _varint(len(body)) + body)


def _frame(camera_id=None, extra: bytes = b"") -> bytes:
    det = ssl_vision_pb2.SSL_DetectionFrame(frame_number=7, t_capture=1.5, t_sent=1.6)
    if camera_id is not None:
        det.camera_id = camera_id
    r = det.robots_yellow.add()
    r.confidence, r.robot_id, r.x, r.y, r.pixel_x, r.pixel_y = 0.9, 3, 10.0, -20.0, 1.0, 2.0
    return det.SerializePartialToString() + extra


def _camera(payload: bytes) -> int:
    b = np.frombuffer(payload, np.uint8)
    return _framing.vision_camera(b, 0, len(b))


def _runtime(payload: bytes):
    from google.protobuf.message import DecodeError

    try:
        pkt = VISION_HEAD(payload)
    except DecodeError:
        return "error"
    if not pkt.HasField("detection") or pkt.HasField("geometry"):
        return "other"
    return pkt.detection.camera_id


@pytest.mark.parametrize(
    ("payload", "expected"),
    [
        (_len(1, _frame(3)), 3),
        (_len(1, _frame(0)), 0),
        (_len(1, _frame(2**32 - 1)), 2**32 - 1),
        (_len(1, _frame(3, _field(99, 0, _varint(5)))), 3),  # an unknown field inside
        (_len(1, _frame(3)) + _field(40, 5, b"abcd"), 3),  # and one outside
        (_len(1, _frame(3)) + _len(3, b"xx"), 3),
        (_len(1, _frame(None)), _framing.ASK),  # no camera id: the runtime's default
        (_len(1, _frame(3, _field(4, 0, _varint(5)))), _framing.ASK),  # id twice
        (_len(1, _frame(3)) + _len(1, _frame(4)), _framing.ASK),  # frame twice: merged
        (_len(1, _frame(3)) + _len(2, b"geometry"), _framing.ASK),
        (_len(2, b"geometry"), _framing.ASK),
        (b"", _framing.ASK),
        (_len(1, _frame(3))[:-1], _framing.ASK),  # truncated
        (_len(1, _frame(3)) + b"\x0b", _framing.ASK),  # a group
        (_len(1, _frame(3, _field(9, 3, b""))), _framing.ASK),
        (_len(1, _frame(3)) + b"\x07", _framing.ASK),  # wire type 7, field 0
        (_len(1, _frame(3, b"\x25\x01\x02\x03\x04")), _framing.ASK),  # id as fixed32
        (_len(1, _frame(3, b"\x20\x80\x80\x80\x80\x80\x01")), _framing.ASK),  # long varint
        (_field(1, 2, b"\x80\x80\x80\x80\x80\x00" + _frame(3)), _framing.ASK),
        (_field(1, 0, _varint(3)), _framing.ASK),
    ],
)
def test_envelope_cases(payload, expected):
    got = _camera(payload)
    assert got == expected
    if got >= 0:
        assert _runtime(payload) == got


def test_envelope_mutations_never_give_a_wrong_camera():
    """Random byte flips, cuts, insertions and splices of real envelopes: wherever the
    kernel names a camera, the runtime reads the same camera (and no geometry)."""
    rng = random.Random(11)
    seeds = [
        _len(1, _frame(c, _field(9, 1, b"12345678"))) + tail
        for c in (0, 1, 7, 300, 2**31)
        for tail in (b"", _field(17, 0, b"\x01"), _len(2, b"g"))
    ]
    answered = 0
    for _ in range(20000):
        p = bytearray(rng.choice(seeds))
        for _ in range(rng.randrange(1, 4)):
            op = rng.randrange(4)
            i = rng.randrange(len(p) + 1)
            if op == 0 and p:
                p[min(i, len(p) - 1)] = rng.randrange(256)
            elif op == 1:
                del p[i:]
            elif op == 2:
                p[i:i] = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 4)))
            else:
                p[i:i] = rng.choice(seeds)[: rng.randrange(1, 12)]
        payload = bytes(p)
        got = _camera(payload)
        assert got >= 0 or got == _framing.ASK
        if got >= 0:
            answered += 1
            assert _runtime(payload) == got, payload
    assert answered > 1000  # mutated envelopes it could still read


def test_reader_frames_are_unchanged_across_buffers(tmp_path):
    """LogReader.frames() built on the kernel: every message, offsets and payloads as the
    plain walk of the file gives, with buffers far smaller than the log."""
    path = SimGame(duration_s=3.0).write(tmp_path / "g.log")
    data = path.read_bytes()
    expected = []
    pos = 16
    while pos + 16 <= len(data):
        ts, mtype, size = HEADER.unpack_from(data, pos)
        expected.append((ts, mtype, pos, data[pos + 16 : pos + 16 + size]))
        pos += 16 + size
    reader = LogReader(path)
    reader._chunk_size = 1000  # many buffer ends: the careful path between blocks
    got = list(reader.frames())
    assert got == expected
    assert sum(reader.by_type.values()) == len(expected)


def test_ctrl_c_waits_until_the_kernel_is_loaded():
    """An interrupt inside numba's loading could crash the process: it is held back until
    the block ends, then raised."""
    import os
    import signal

    from camplan.core.system import interrupts_deferred

    # Python's own Ctrl-C handler, whatever the process was started with (a shell's
    # background job starts with SIGINT ignored, which the block rightly keeps)
    started_with = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        reached = False
        with pytest.raises(KeyboardInterrupt):
            with interrupts_deferred():
                os.kill(os.getpid(), signal.SIGINT)
                for _ in range(1000):  # the handler has run by now: nothing was raised here
                    pass
                reached = True
        assert reached
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
        with interrupts_deferred():  # no interrupt: nothing raised
            pass
    finally:
        signal.signal(signal.SIGINT, started_with)


def test_run_ends_on_times_that_go_back():
    ts = np.array([5, 6, 6, 4, 7, 8, 1, 2], np.int64)
    cam = np.array([0, 1, 0, 0, -1, 2, 3, -2], np.int64)
    out = np.empty(8, np.int64)
    _framing.run_ends(ts, cam, 8, out)
    assert out.tolist() == [3, 3, 3, 4, 4, 6, 7, 7] == _run_ends(ts.tolist(), cam.tolist())


def test_a_buffer_of_many_small_messages_is_one_block(tmp_path):
    """More messages in a buffer than one kernel call frames (FRAMES_PER_CALL): still one
    block, so message counts and progress are what they were, also when reading stops
    inside it (found by a differential campaign against the Python framing: 2048 counted
    of 2050). Runs of frames go on across the calls."""
    from camplan.core.logs.occupancy import OccupancyOptions
    from camplan.core.logs.sampling import read_log_steps
    from camplan.core.solver import run

    t0 = 1_700_000_000 * 10**9
    plain = b"\x0a\x02\x20\x00"  # a detection frame of camera 0, nothing else
    n = logs.FRAMES_PER_CALL + 2
    head = b"SSL_LOG_FILE" + struct.pack(">i", 1)
    bad = b"".join(_msg(t0 + k * 10**6, 4, b"\x80") for k in range(50))  # undecodable
    good = b"".join(_msg(t0 + k * 10**6, 4, plain) for k in range(50, n))
    path = tmp_path / "stop.log"
    path.write_bytes(head + bad + good)
    occ = run(read_log_steps(path, None, OccupancyOptions(source="vision")))
    assert occ.summary.messages["total"] == n  # every message framed in the buffer
    assert "reading stopped" in " ".join(occ.summary.warnings)
    path.write_bytes(head + _msg(t0, 4, plain) + good)
    reader = LogReader(path)
    blocks = list(reader.frame_blocks())
    assert [len(b) for b in blocks] == [n - 49]
    assert blocks[0].run_end[0] == n - 49  # one run of plain frames across both calls
    assert [m[2] for m in blocks[0]][:2] == [16, 16 + 16 + len(plain)]
    progress = []
    gen = read_log_steps(path, None, OccupancyOptions(source="vision"), every=1000)
    try:
        while True:
            progress.append(next(gen).messages)
    except StopIteration as stop:
        occ = stop.value
    assert progress == [n - 49, n - 49]
    assert occ.summary.cameras == [{"id": 0, "frames": n - 49}]
