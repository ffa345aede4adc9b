"""The log reader: framing, types, gzip, and damage."""

import gzip
import struct

import pytest

from camplan.core.logs.messages import decoded_messages
from camplan.core.logs.reader import (
    INDEX,
    MAGIC,
    LogError,
    LogReader,
    LogWriter,
)
from camplan.resources import ssl_vision_pb2
from tests.simgame import SimGame


@pytest.fixture(scope="module")
def sim_log(tmp_path_factory):
    path = tmp_path_factory.mktemp("logs") / "sim.log"
    SimGame().write(path)
    return path


def read_all(path):
    reader = LogReader(path)
    msgs = list(reader.messages())
    reader.close()
    return reader, msgs


def test_reads_every_message(sim_log):
    reader, msgs = read_all(sim_log)
    assert reader.warnings == []
    assert dict(reader.by_type) == {3: 55, 4: 556, 5: 275}
    assert len(msgs) == 886
    ts = [m.timestamp_ns for m in msgs]
    assert ts == sorted(ts)
    assert msgs[0].offset == 16
    assert reader.bytes_read == reader.total_bytes == sim_log.stat().st_size


def test_gzip_is_recognised_by_magic_not_name(tmp_path, sim_log):
    disguised = tmp_path / "looks_plain.log"
    disguised.write_bytes(gzip.compress(sim_log.read_bytes()))
    reader, msgs = read_all(disguised)
    assert reader.compressed and len(msgs) == 886 and reader.warnings == []
    plain = tmp_path / "looks_zipped.log.gz"
    plain.write_bytes(sim_log.read_bytes())
    reader, msgs = read_all(plain)
    assert not reader.compressed and len(msgs) == 886


@pytest.mark.parametrize(
    "data, words",
    [
        (b"", "empty"),
        (b"NOT_A_LOG_FILE..", "not an SSL log"),
        (MAGIC + struct.pack(">i", 2), "version 2"),
        (MAGIC, "truncated in the file header"),
        (gzip.compress(b"hello world, no log"), "not an SSL log"),
    ],
)
def test_files_that_cannot_be_logs(tmp_path, data, words):
    path = tmp_path / "bad.log"
    path.write_bytes(data)
    with pytest.raises(LogError, match=words) as e:
        LogReader(path)
    assert str(path) in str(e.value)


def test_missing_file(tmp_path):
    with pytest.raises(LogError, match="no such file"):
        LogReader(tmp_path / "nope.log")


def _log_with(tmp_path, entries, name="x.log"):
    path = tmp_path / name
    with LogWriter(path) as w:
        for t, mtype, payload in entries:
            w.write(t, mtype, payload)
    return path


def _vision(cid=0):
    pkt = ssl_vision_pb2.SSL_WrapperPacket()
    pkt.detection.camera_id = cid
    r = pkt.detection.robots_blue.add()
    r.robot_id, r.x, r.y = 1, 100.0, 200.0
    return pkt.SerializeToString()


def test_types_skipped_counted_and_tried(tmp_path):
    path = _log_with(
        tmp_path,
        [
            (1, 0, b"\x00" * 10),  # blank: skipped
            (2, 4, _vision()),
            (3, 1, _vision(2)),  # unknown: tried as vision
            (4, 1, b"\xff\xff\xff"),  # unknown and not vision: dropped
            (5, 9, b"future type"),  # unknown type: skipped and counted
            (6, 4, b"\x0a\x05\xff\xff"),  # undecodable vision: skipped and counted
            (7, 2, _vision(3)),  # legacy wrapper, same detection message
            (8, INDEX, struct.pack(">q", 16) * 4),  # index at the end: skipped
        ],
    )
    reader = LogReader(path)
    decoded = list(decoded_messages(reader))
    assert [m[1] for m in decoded] == [4, 1, 2]
    assert [m[3].detection.camera_id for m in decoded] == [0, 2, 3]
    assert dict(reader.by_type) == {0: 1, 4: 2, 1: 2, 9: 1, 2: 1, 6: 1}
    assert dict(reader.unknown_types) == {9: 1}
    assert reader.undecodable[4] == 1 and reader.undecodable[1] == 1
    assert any("1 undecodable payload(s) skipped" in w for w in reader.warnings)


def _damaged(tmp_path, sim_log, how):
    data = bytearray(sim_log.read_bytes())
    # offset of the 100th message
    off, k = 16, 0
    while k < 100:
        size = struct.unpack(">i", data[off + 12 : off + 16])[0]
        off += 16 + size
        k += 1
    if how == "truncated":
        data = data[: off + 20]
    elif how == "huge size":
        data[off + 12 : off + 16] = struct.pack(">i", 2_000_000_000)
    elif how == "size past end":
        data[off + 12 : off + 16] = struct.pack(">i", len(data))
    elif how == "garbage":
        data = data[:off] + bytes(range(256)) * 4
    path = tmp_path / f"{how.replace(' ', '_')}.log"
    path.write_bytes(bytes(data))
    return path, off


@pytest.mark.parametrize("how", ["truncated", "huge size", "size past end", "garbage"])
def test_damage_ends_reading_with_offset_and_keeps_what_was_read(tmp_path, sim_log, how):
    path, off = _damaged(tmp_path, sim_log, how)
    reader, msgs = read_all(path)
    assert len(msgs) == 100
    assert len(reader.warnings) == 1
    assert f"byte offset {off}" in reader.warnings[0] and str(path) in reader.warnings[0]
    if how in ("huge size", "size past end", "garbage"):  # it says what the stop costs
        left = path.stat().st_size - off
        pct = 100 * left / path.stat().st_size
        share = f"{pct:.0f} %" if pct >= 1 else "under 1 %"
        assert left < 1e6  # a small log: said in bytes
        assert reader.warnings[0].endswith(
            f"reading stopped (the last {left} bytes, {share} of the file, not read)"
        ), reader.warnings[0]


def test_gzip_damage(tmp_path, sim_log):
    z = gzip.compress(sim_log.read_bytes())
    path = tmp_path / "cut.log.gz"
    path.write_bytes(z[: len(z) // 2])
    reader, msgs = read_all(path)
    assert 0 < len(msgs) < 886
    assert len(reader.warnings) == 1 and "gzip" in reader.warnings[0]
    assert "byte offset" in reader.warnings[0]
    flipped = bytearray(z)
    flipped[len(z) // 3] ^= 0xFF
    path2 = tmp_path / "flipped.log.gz"
    path2.write_bytes(bytes(flipped))
    reader, msgs = read_all(path2)
    assert len(msgs) < 886 and reader.warnings


def test_sha256_covers_the_whole_file(sim_log):
    import hashlib

    reader = LogReader(sim_log)
    next(iter(reader.messages()))
    assert reader.sha256() == hashlib.sha256(sim_log.read_bytes()).hexdigest()
    reader.close()


@pytest.mark.parametrize("cut", ["whole", "truncated", "flipped"])
def test_the_fast_inflater_reads_what_zlib_reads(tmp_path, sim_log, monkeypatch, cut):
    """.log.gz is inflated with python-isal where it is installed (2.4x the
    standard module's speed, measured), zlib otherwise; both through one incremental
    reader, so that whole, truncated and damaged files give the same messages and
    warnings whichever is used."""
    import zlib

    from camplan.core.logs import reader as logs

    z = gzip.compress(sim_log.read_bytes())
    if cut == "truncated":
        z = z[: len(z) // 2]
    elif cut == "flipped":
        b = bytearray(z)
        b[len(z) // 3] ^= 0xFF
        z = bytes(b)
    path = tmp_path / "g.log.gz"
    path.write_bytes(z)
    # isal is a dependency (pyproject): the reader under test is isal's, not zlib twice
    assert logs.GZIP_READER == "isal" and logs._ZMOD is not zlib
    got = read_all(path)
    monkeypatch.setattr(logs, "_ZMOD", zlib)
    monkeypatch.setattr(logs, "_GZIP_ERRORS", ())
    want = read_all(path)
    assert [m[:3] for m in got[1]] == [m[:3] for m in want[1]]
    assert got[0].warnings == want[0].warnings  # the same words, not only as many
    if cut == "whole":
        assert not got[0].warnings and len(got[1]) == 886
