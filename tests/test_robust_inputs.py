"""What a file can do to camplan -- clocks that jump, zero-filled logs, ..."""

import struct

import numpy as np
import pytest

from camplan.core import Scenario
from camplan.core.logs.occupancy import OccupancyOptions, read_log_steps
from camplan.core.logs.reader import LogReader
from camplan.core.replay import replay_steps
from camplan.core.solver import run
from tests.simgame import SimGame


@pytest.fixture(scope="module")
def game(tmp_path_factory):
    path = tmp_path_factory.mktemp("clock") / "game.log"
    SimGame(duration_s=20.0).write(path)
    data = path.read_bytes()
    offsets = [f[2] for f in LogReader(path).frames()]
    return path, data, offsets


def _with_ts(data: bytes, offsets, changes: dict) -> bytes:
    """The log with message k's timestamp set to changes[k]."""
    b = bytearray(data)
    for k, ts in changes.items():
        b[offsets[k] : offsets[k] + 8] = struct.pack(">q", ts)
    return bytes(b)


def _counts(path):
    raster = Scenario.from_preset("f180-2006").raster
    occ = run(read_log_steps(path, raster, OccupancyOptions(source="vision")))
    return occ


def _ts(data, off):
    return struct.unpack(">q", data[off : off + 8])[0]


def test_a_zero_first_timestamp_does_not_make_the_readers_tick_across_the_gap(tmp_path, game):
    """A zero first timestamp does not make the sampler tick across the gap to the real
    ones: logs info, distribution and replay end at once, in bounded memory."""
    path, data, offsets = game
    bad = tmp_path / "zero.log"
    bad.write_bytes(_with_ts(data, offsets, {0: 0}))
    occ = _counts(bad)
    ref = _counts(path)
    w = [x for x in occ.summary.warnings if "timestamp jumps forward" in x]
    assert len(w) == 1 and f"byte offset {offsets[1]}" in w[0] and "message 2" in w[0]
    # the stretch after the jump is the whole game but its first message
    assert occ.summary.duration_s == pytest.approx(ref.summary.duration_s, abs=0.1)
    assert abs(int(occ.counts.sum()) - int(ref.counts.sum())) <= 2 * 12
    data_r = run(replay_steps([bad]))
    ref_r = run(replay_steps([path]))
    assert abs(data_r.samples - ref_r.samples) <= 2
    assert any("timestamp jumps forward" in x for x in data_r.warnings)


def test_a_single_flipped_timestamp_costs_a_moment_not_the_rest_of_the_game(tmp_path, game):
    """One message far in the future costs a moment of sampling, not the rest of the game,
    and does not inflate the duration."""
    path, data, offsets = game
    k = len(offsets) // 2
    far = _ts(data, offsets[k]) + (1 << 50)  # a high bit flipped: 13 days later
    bad = tmp_path / "flip.log"
    bad.write_bytes(_with_ts(data, offsets, {k: far}))
    occ = _counts(bad)
    ref = _counts(path)
    jumps = [x for x in occ.summary.warnings if "timestamp jumps" in x]
    assert len(jumps) == 2
    assert f"byte offset {offsets[k]}" in jumps[0] and "forward" in jumps[0]
    assert f"byte offset {offsets[k + 1]}" in jumps[1] and "back" in jumps[1]
    assert occ.summary.duration_s == pytest.approx(ref.summary.duration_s, abs=0.5)
    assert occ.counts.sum() >= 0.97 * ref.counts.sum()
    assert np.all(occ.counts <= ref.counts + 12)


@pytest.mark.slow
def test_a_zero_filled_tail_is_skipped_in_one_step_and_named(tmp_path, game):
    """A zero-filled tail is skipped in one step and named, not parsed as blank messages."""
    path, data, offsets = game
    bad = tmp_path / "tail.log"
    bad.write_bytes(data + bytes(64 << 20))
    occ = _counts(bad)
    ref = _counts(path)
    assert np.array_equal(occ.counts, ref.counts)
    (w,) = [x for x in occ.summary.warnings if "zero bytes" in x]
    assert f"{64 << 20} zero bytes from byte offset {len(data)}" in w
    assert occ.summary.messages["total"] == ref.summary.messages["total"]
    # zeros in the middle, between two messages: the rest is read
    k = len(offsets) // 3
    mid = tmp_path / "mid.log"
    mid.write_bytes(data[: offsets[k]] + bytes(16 * 999) + data[offsets[k] :])
    occ = _counts(mid)
    assert np.array_equal(occ.counts, ref.counts)
    assert any(f"{16 * 999} zero bytes from byte offset {offsets[k]}" in x
               for x in occ.summary.warnings)  # fmt: skip


def test_a_log_whose_clock_runs_backwards_still_samples(tmp_path, game):
    """The second half of the game logged with a clock set back by an hour."""
    path, data, offsets = game
    half = len(offsets) // 2
    hour = 3600 * 10**9
    changes = {k: _ts(data, offsets[k]) - hour for k in range(half, len(offsets))}
    bad = tmp_path / "back.log"
    bad.write_bytes(_with_ts(data, offsets, changes))
    occ = _counts(bad)
    ref = _counts(path)
    (w,) = [x for x in occ.summary.warnings if "timestamp jumps" in x]
    assert "back by 3599.9" in w and f"byte offset {offsets[half]}" in w
    assert occ.summary.duration_s == pytest.approx(ref.summary.duration_s, abs=0.5)
    assert occ.counts.sum() >= 0.97 * ref.counts.sum()


def _dist_file(tmp_path):
    from camplan.core.model.distribution import Distribution

    raster = Scenario.from_preset("f180-2006", grid_step=200).raster
    rng = np.random.default_rng(5)
    counts = rng.integers(0, 50, raster.shape).astype(float)
    d = Distribution(raster.x, raster.y, counts + 1.0, counts=counts, source="t", meta={"a": 1})
    path = tmp_path / "d.npz"
    d.save(path)
    return path, d


def test_damaged_distributions_give_our_error_or_the_same_grid(tmp_path):
    """Every single-bit flip of a distribution file gives camplan's FileFormatError or the
    very same grid (the zip's CRC is checked)."""
    from camplan.core.errors import FileFormatError
    from camplan.core.model.distribution import Distribution

    path, _ = _dist_file(tmp_path)
    ref = Distribution.load(path)
    data = path.read_bytes()
    rng = np.random.default_rng(16)
    bad = tmp_path / "bad.npz"
    outcomes = {"error": 0, "same": 0}
    positions = rng.choice(len(data) * 8, size=400, replace=False)
    for bit in positions:
        b = bytearray(data)
        b[bit // 8] ^= 1 << (bit % 8)
        bad.write_bytes(bytes(b))
        try:
            d = Distribution.load(bad)
        except FileFormatError as e:
            assert str(bad) in str(e)
            outcomes["error"] += 1
            continue
        assert np.array_equal(d.p, ref.p) and np.array_equal(d.x_mm, ref.x_mm)
        assert np.array_equal(d.counts, ref.counts) and d.meta == ref.meta
        outcomes["same"] += 1
    assert outcomes["error"] > 100 and outcomes["same"] > 0


@pytest.mark.slow
def test_distribution_files_that_would_take_memory_or_are_not_ours(tmp_path):
    """Distribution files that would take memory or are not camplan's (a zip bomb, a
    header claiming 80 GB, a .npy named .npz, a string x_mm, a wrong shape of counts, a
    deep meta) are refused with one line, before anything large is loaded."""
    import io
    import os
    import tracemalloc
    import zipfile

    from camplan.core.errors import FileFormatError
    from camplan.core.model.distribution import Distribution

    path, ref = _dist_file(tmp_path)

    def npz(members: dict, name="x.npz"):
        out = tmp_path / name
        with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as zf:
            for k, v in members.items():
                if isinstance(v, bytes):
                    zf.writestr(k + ".npy", v)
                else:
                    buf = io.BytesIO()
                    np.save(buf, v)
                    zf.writestr(k + ".npy", buf.getvalue())
        return out

    base = {"x_mm": ref.x_mm, "y_mm": ref.y_mm, "p": ref.p}
    # a bomb in a member camplan does not read, and in one it does
    bomb = npz({**base, "junk": np.zeros(400 << 20, np.uint8)}, "bomb1.npz")
    assert os.path.getsize(bomb) < 2 << 20
    tracemalloc.start()
    Distribution.load(bomb)  # the unused member is never read
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak < 50 << 20
    bomb2 = npz({**base, "counts": np.zeros(300 << 20, np.uint8)}, "bomb2.npz")
    with pytest.raises(FileFormatError, match="counts.*over the limit"):
        Distribution.load(bomb2)
    # a header that claims 80 GB
    hdr = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        hdr, {"descr": "<f8", "fortran_order": False, "shape": (100_000, 100_000)}
    )
    huge = npz({**base, "p": hdr.getvalue() + b"\0" * 64}, "huge.npz")
    with pytest.raises(FileFormatError, match="claims shape"):
        Distribution.load(huge)
    cases = [
        (npz({**base, "x_mm": np.array(["a", "b"])}, "s.npz"), "not numbers"),
        (npz({**base, "counts": np.ones((3, 3))}, "c.npz"), "counts has shape"),
        (npz({**base, "meta": np.array("[" * 5000)}, "m.npz"), "meta"),
        (npz({**base, "p": b"not an array"}, "n.npz"), "not a .npy array"),
        (npz({"x_mm": ref.x_mm}, "k.npz"), "missing key"),
    ]
    npy = tmp_path / "plain.npz"
    np.save(npy.with_suffix(".npy"), ref.p)
    npy.write_bytes(npy.with_suffix(".npy").read_bytes())
    cases.append((npy, "not a .npz"))
    for p, words in cases:
        with pytest.raises(FileFormatError, match=words):
            Distribution.load(p)
    fifo = tmp_path / "fifo.npz"
    os.mkfifo(fifo)
    with pytest.raises(FileFormatError, match="FIFO"):
        Distribution.load(fifo)


@pytest.mark.slow
def test_special_files_and_non_strict_json_are_refused_with_a_message(tmp_path):
    """Special files and non-strict JSON are refused with a message: a FIFO without a
    writer, a symlink to /dev/zero, NaN in a plan file."""
    import os
    import subprocess
    import sys

    from camplan.core.errors import FileFormatError
    from camplan.core.io.layout import Layout
    from camplan.core.logs.reader import LogError

    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    zero = tmp_path / "zero.json"
    zero.symlink_to("/dev/zero")
    for target, words in ((fifo, "FIFO"), (zero, "character device"), (tmp_path, "directory")):
        with pytest.raises(FileFormatError, match=words):
            Layout.load(target)
        with pytest.raises(LogError, match=words):
            LogReader(target)
    for text, words in (
        ('{"version": NaN}', "NaN"),
        ('{"version": 1e999}', "out of range"),
        ('{"version": ' + "9" * 5000 + "}", "5000 digits"),
        ("[" * 100_000 + "]" * 100_000, "nested too deeply"),
        (b"\xff\xfe{}", "not UTF-8"),
    ):
        p = tmp_path / "bad.json"
        p.write_bytes(text if isinstance(text, bytes) else text.encode())
        with pytest.raises(FileFormatError, match=words):
            Layout.load(p)
    # the command line: one line, exit 2, no hang (a FIFO with no writer)
    for argv in (["evaluate", str(fifo)], ["logs", "info", str(fifo)],
                 ["distribution", str(fifo), "--out", str(tmp_path / "d.npz")]):  # fmt: skip
        r = subprocess.run([sys.executable, "-m", "camplan.core.cli", *argv], capture_output=True,
                           text=True, timeout=60)  # fmt: skip
        assert r.returncode == 2, (argv, r.stderr)
        assert "FIFO" in r.stderr and "Traceback" not in r.stderr
        assert not (tmp_path / "d.npz").exists()


def _cli(*argv):
    import io

    from camplan.core.cli import main

    out, err = io.StringIO(), io.StringIO()
    code = main(list(argv), stdout=out, stderr=err)
    return code, out.getvalue(), err.getvalue()


def test_outputs_resolve_their_target_and_never_replace_a_device_or_an_input(tmp_path, game):
    """--out, --csv and --png never rename a temporary file over a symlink, /dev/null or a
    device; --out equal to the input log is refused; distribution --out ok.npz --png
    bad/x.png writes nothing when it exits 2; gui --screenshot "" is refused at once."""
    import os
    import stat

    path, data, _ = game
    real = tmp_path / "real.json"
    real.write_text("old")
    os.chmod(real, 0o644)
    link = tmp_path / "link.json"
    link.symlink_to(real)
    base = ["optimize", "--cameras", "2", "--grid-step", "200", "--restarts", "1", "--quiet"]
    code, _, err = _cli(*base, "--out", str(link))
    assert code == 0, err
    assert link.is_symlink() and os.readlink(link) == str(real)
    assert '"format"' in real.read_text() and stat.S_IMODE(real.stat().st_mode) == 0o644
    code, _, err = _cli(*base, "--out", "/dev/null")
    assert code == 2 and "character device" in err and "/dev/null" in err
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)
    code, _, err = _cli(*base, "--out", str(tmp_path / "no" / "x.json"))
    assert code == 2 and "does not exist" in err
    # never over an input, and nothing written when one output cannot be
    before = path.read_bytes()
    code, _, err = _cli("distribution", str(path), "--out", str(path), "--quiet")
    assert code == 2 and "never writes over an input" in err and path.read_bytes() == before
    ok = tmp_path / "ok.npz"
    code, _, err = _cli("distribution", str(path), "--out", str(ok), "--png",
                        str(tmp_path / "bad" / "x.png"), "--quiet")  # fmt: skip
    assert code == 2 and "bad" in err and not ok.exists()
    code, _, err = _cli("distribution", str(path), "--out", str(ok), "--csv", str(ok))
    assert code == 2 and "same file" in err and not ok.exists()
    code, _, err = _cli("gui", "--screenshot", "")
    assert code == 2 and "empty file name" in err
    assert not [p for p in os.listdir(tmp_path) if p.endswith(".tmp")]


def test_a_full_disk_is_reported_on_the_output_and_leaves_no_temporary_file(tmp_path, monkeypatch):
    import errno
    import os

    from camplan.core import system

    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(system.os, "fsync", full)
    target = tmp_path / "plan.json"
    target.write_text("what the user had")
    with pytest.raises(system.OutputError) as e:
        system.atomic_write_text(target, "x" * 1000)
    assert str(e.value) == f"{target}: cannot be written (No space left on device)"
    assert target.read_text() == "what the user had"
    assert os.listdir(tmp_path) == ["plan.json"]
    code, _, err = _cli("optimize", "--cameras", "1", "--grid-step", "200", "--restarts", "1",
                        "--quiet", "--out", str(target))  # fmt: skip
    assert (
        code == 2
        and err == f"camplan: error: {target}: cannot be written (No space left on device)\n"
    )


def test_counts_and_sizes_from_flags_are_checked_before_anything_is_made(game):
    """Counts and sizes from flags are checked before anything is made: huge camera counts,
    --rate 1e-300, --sigma 1e6 and 1e308, cover --height inf are each refused by name."""
    import tracemalloc

    path, _, _ = game
    tracemalloc.start()
    for argv, words in (
        (["sweep", "--cameras", "1-1000000000"], "from 1 to 64"),
        (["sweep", "--cameras", "1-100"], "from 1 to 64"),
        (["sweep", "--cameras", ",".join(["2"] * 100)], "from 1 to 64"),
        (["sweep", "--cameras", "99999999999999999999999"], "from 1 to 64"),
        (["cover", "--cameras", "1000000000", "--height", "4000"], "from 1 to 64"),
        (["cover", "--cameras", "2", "--height", "inf", "--json"], "finite"),
        (["optimize", "--cameras", "99999999999999999999999"], "64"),
        (["distribution", str(path), "--out", "/tmp/never.npz", "--rate", "1e-300"], "0.01"),
        (["distribution", str(path), "--out", "/tmp/never.npz", "--sigma", "1e6"], "10000"),
        (["distribution", str(path), "--out", "/tmp/never.npz", "--sigma", "1e308"], "10000"),
    ):
        code, out, err = _cli(*argv)
        assert code == 2 and words in err and "Traceback" not in err, (argv, err)
        assert out == ""
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak < 50 << 20


def test_the_widest_smoothing_keeps_the_raster(tmp_path, game):
    from camplan.core.model.distribution import Distribution

    path, _, _ = game
    out = tmp_path / "wide.npz"
    code, _, err = _cli("distribution", str(path), "--preset", "f180-2006", "--out", str(out),
                        "--sigma", "10000", "--quiet")  # fmt: skip
    assert code == 0, err
    d = Distribution.load(out)
    assert d.p.shape == Scenario.from_preset("f180-2006").raster.shape
    assert d.p.sum() == pytest.approx(1.0)


def test_json_from_log_data_is_always_strict(tmp_path):
    """Every --json output parses as strict JSON and the .npz is written, whatever the log
    holds (a tracker uuid of invalid UTF-8, a NaN calibration)."""
    import json

    from camplan.core.logs.reader import TRACKER, VISION_2014, LogWriter
    from camplan.resources import ssl_tracker_pb2, ssl_vision_pb2
    from tests.simgame import T0

    game = SimGame(duration_s=3.0)
    msgs = game.messages()
    geo = ssl_vision_pb2.SSL_WrapperPacket()
    c = geo.geometry.calib.add()
    c.camera_id, c.focal_length = 7, 500.0
    c.derived_camera_world_tx = float("nan")
    c.derived_camera_world_ty, c.derived_camera_world_tz = float("inf"), 4000.0
    geo.geometry.field.field_length, geo.geometry.field.field_width = 4900, 3400
    trk = ssl_tracker_pb2.TrackerWrapperPacket()
    trk.uuid = "abc"
    trk.tracked_frame.frame_number = 1
    trk.tracked_frame.timestamp = 1.0
    raw = trk.SerializeToString().replace(b"\n\x03abc", b"\n\x03a\xffc")
    assert b"a\xffc" in raw
    path = tmp_path / "odd.log"
    with LogWriter(path) as w:
        w.write(T0, VISION_2014, geo)
        w.write(T0 + 1, TRACKER, raw)
        for t, mtype, pkt in msgs:
            w.write(T0 + int(round(t * 1e9)), mtype, pkt)

    def strict(text):
        return json.loads(text, parse_constant=lambda c: pytest.fail(f"{c} in --json"))

    code, out, err = _cli("logs", "info", str(path), "--json", "--quiet")
    assert code == 0, err
    doc = strict(out)
    assert "a\ufffdc" in json.dumps(doc, ensure_ascii=False)
    npz = tmp_path / "d.npz"
    code, out, err = _cli(
        "distribution", str(path), "--out", str(npz), "--json", "--quiet", "--source", "vision"
    )
    assert code == 0, err
    strict(out)
    assert npz.exists()
    code, out, err = _cli("replay", "--venue", "--log", str(path), "--json", "--quiet")
    assert code == 0, err  # (the venue's cameras: the log's own calibration)
    doc = strict(out)
    assert doc["layouts"], doc
    # the camera whose calibration gives a NaN position is left out, and said so
    assert "camera 7" in err and "no finite position" in err, err


def test_a_frame_of_thousands_of_robots_does_not_make_every_sample_carry_them(tmp_path):
    """A frame of thousands of robots does not make every sample carry them: ids beyond 31
    are ignored, counted and named."""
    from camplan.core.logs.reader import VISION_2014, LogWriter
    from camplan.resources import ssl_vision_pb2
    from tests.simgame import T0

    game = SimGame(duration_s=3.0)
    path = tmp_path / "crowd.log"
    crowd = ssl_vision_pb2.SSL_WrapperPacket()
    det = crowd.detection
    det.frame_number, det.t_capture, det.t_sent, det.camera_id = 1, 1.0, 1.0, 0
    for k in range(10_000):
        r = det.robots_yellow.add()
        r.robot_id, r.x, r.y, r.confidence, r.pixel_x, r.pixel_y = k, 0.0, 0.0, 1.0, 0, 0
    with LogWriter(path) as w:
        for t, mtype, pkt in game.messages():
            w.write(T0 + int(round(t * 1e9)), mtype, pkt)
            if abs(t - 1.5) < 1e-9:
                w.write(T0 + int(round(t * 1e9)), VISION_2014, crowd)
        w.write(T0 + int(1.5e9), VISION_2014, crowd)
    data = run(replay_steps([path]))
    assert data.robots.shape[1] <= 2 * 32
    assert any("robot reports with ids above 31" in x for x in data.warnings)


@pytest.mark.slow
def test_impossible_constraints_exit_2_before_solving():
    """K above the camera count, a region outside the field, a zone covering everything:
    refused before the solve, not exit 0 with "NOT MET" after it."""
    for extra, words in (
        (["--coverage", "3", "--fov", "60,50"], "only 2"),
        (["--region=9000,9000,10000,10000"], "no camera can hang anywhere"),
        (["--forbid=-20000,-20000,20000,20000"], "no camera can hang anywhere"),
    ):
        code, out, err = _cli("optimize", "--preset", "ssl-div-b", "--cameras", "2",
                              "--grid-step", "200", "--restarts", "1", *extra)  # fmt: skip
        assert code == 2 and words in err and out == "", (extra, err)


def test_a_field_of_view_given_as_text_is_refused(tmp_path):
    import json

    from camplan.core import usecases
    from camplan.core.errors import CamplanError
    from camplan.core.io.layout import Layout

    doc = usecases.from_template("ssl-div-a").to_dict()
    doc["cameras"][0]["lens"]["hfov_deg"] = "60"
    path = tmp_path / "s.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(CamplanError, match="hfov"):
        Layout.load(path)


def test_python_warnings_become_one_line_camplan_warnings(monkeypatch):
    """Python's warnings (numpy's RuntimeWarnings) become one-line camplan warnings."""
    import warnings

    from camplan.core.vision import views

    real = views.min_fov_tiling

    def noisy(*a, **k):
        np.log(np.zeros(2))  # numpy: "divide by zero encountered in log"
        warnings.warn("something odd", RuntimeWarning, stacklevel=1)
        return real(*a, **k)

    monkeypatch.setattr(views, "min_fov_tiling", noisy)
    code, out, err = _cli("cover", "--cameras", "2", "--height", "4000")
    assert code == 0 and out
    lines = err.splitlines()
    assert lines and all(x.startswith("camplan: warning: ") for x in lines), err
    assert any("divide by zero" in x for x in lines)
    assert not any("np.log" in x or ".py:" in x for x in lines)


def test_the_window_checks_qts_platform_plugin_before_qt_aborts(monkeypatch):
    """The window checks Qt's platform plugin before Qt could abort: exit 2 naming the
    Debian/Ubuntu packages missing, or the plugins there are."""
    from camplan.core.errors import CamplanError
    from camplan.gui import platform_check as pc

    monkeypatch.delenv("QT_QPA_PLATFORM", raising=False)
    monkeypatch.setenv("DISPLAY", ":99")
    assert pc.wanted_platform() == "xcb"
    monkeypatch.setattr(
        pc, "missing_libraries", lambda plugin: ["libxcb-icccm.so.4", "libxcb-keysyms.so.1"]
    )
    with pytest.raises(CamplanError) as e:
        pc.check_platform()
    assert "sudo apt-get install libxcb-icccm4 libxcb-keysyms1" in str(e.value)
    monkeypatch.setattr(pc, "missing_libraries", lambda plugin: ["libodd.so.7"])
    with pytest.raises(CamplanError, match="libodd.so.7 with apt-file search"):
        pc.check_platform()
    # ldd not there: the plugin is loaded in a child process, whose failure is reported
    monkeypatch.setattr(pc, "missing_libraries", lambda plugin: None)
    monkeypatch.setattr(pc, "_probe_child", lambda p: "qt.qpa.plugin: Could not load xcb")
    with pytest.raises(CamplanError, match="libxcb-icccm4"):
        pc.check_platform()
    monkeypatch.setenv("QT_QPA_PLATFORM", "bogus")
    with pytest.raises(CamplanError, match="no platform plugin 'bogus'.*offscreen"):
        pc.check_platform()
    monkeypatch.setenv("QT_QPA_PLATFORM", "offscreen")
    pc.check_platform()  # nothing to check


def test_ldd_output_is_read_for_the_libraries_not_found(monkeypatch):
    import subprocess

    from camplan.gui import platform_check as pc

    out = (
        "\tlinux-vdso.so.1 (0x00007ffd)\n"
        "\tlibxcb-icccm.so.4 => not found\n"
        "\tlibQt6XcbQpa.so.6 => /x/libQt6XcbQpa.so.6 (0x7f)\n"
        "\tlibxcb-keysyms.so.1 => not found\n"
        "\tlibxcb-icccm.so.4 => not found\n"
    )
    monkeypatch.setattr(pc.shutil, "which", lambda name: "/usr/bin/ldd")
    monkeypatch.setattr(
        pc.subprocess, "run", lambda *a, **k: subprocess.CompletedProcess(a, 0, out, "")
    )
    assert pc.missing_libraries(pc.plugins_dir() / "libqxcb.so") == [
        "libxcb-icccm.so.4",
        "libxcb-keysyms.so.1",
    ]
    monkeypatch.setattr(pc.shutil, "which", lambda name: None)
    assert pc.missing_libraries(pc.plugins_dir() / "libqxcb.so") is None


@pytest.mark.slow
def test_a_screenshot_leaves_nothing_in_the_temporary_folder(tmp_path):
    """`camplan gui --screenshot` leaves nothing in the temporary folder."""
    import os
    import subprocess
    import sys

    tmp = tmp_path / "tmp"
    tmp.mkdir()
    env = dict(os.environ, TMPDIR=str(tmp), QT_QPA_PLATFORM="offscreen")
    shot = tmp_path / "w.png"
    r = subprocess.run([sys.executable, "-m", "camplan.gui.launch", "gui", "--screenshot",
                        str(shot)], capture_output=True, text=True, env=env,
                       timeout=120)  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert shot.stat().st_size > 20_000
    assert os.listdir(tmp) == []
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


@pytest.mark.slow
def test_the_campaigns_findings_exit_2_with_one_line_and_write_nothing(tmp_path, game):
    """A bad-input campaign on this version (1,010 cases) found these; each now exits 2
    with one line starting "camplan: error:" and writes nothing."""
    import os

    path, _, _ = game
    long = str(tmp_path / ("a" * 300))
    cases = [
        (["optimize", "--height", "abc"], "invalid float"),
        (["optimize", "--grid-step", "1e-308", "--cameras", "2"], "finest raster"),
        (["optimize", "--grid-step", "200", "--cameras", "2", "--truss=-1e308,0,1e308,0"],
         "within 1 km"),
        (["optimize", "--grid-step", "200", "--restarts", "1", "--cameras", "2", "--out", long],
         "File name too long"),
        (["distribution", str(path), "--quiet", "--out", str(tmp_path / "o.npz"), "--png",
          "/proc/version"], "cannot be written"),
        (["gui", "--screenshot", "/proc/version"], "cannot be written"),
    ]  # fmt: skip
    for argv, words in cases:
        code, out, err = _cli(*argv)
        lines = err.splitlines()
        assert code == 2 and len(lines) == 1 and lines[0].startswith("camplan: error:"), err
        assert words in err, (argv, err)
    assert not (tmp_path / "o.npz").exists()
    # --json: one JSON document or nothing, also when a result breaks a constraint
    argv = ["optimize", "--grid-step", "200", "--restarts", "1", "--cameras", "3", "--region",
            "0,0,1,1", "--min-spacing", "500", "--json", "--quiet"]  # fmt: skip
    code, out, err = _cli(*argv)
    assert code == 2 and out == ""
    plan = tmp_path / "plan.json"
    assert _cli("optimize", "--grid-step", "200", "--restarts", "1", "--cameras", "50",
                "--quiet", "--out", str(plan))[0] == 0  # fmt: skip
    code, _, err = _cli("evaluate", str(plan), "--tolerance", "10,1", "--draws", "2", "--seed",
                        "-1")  # fmt: skip
    assert code == 2 and "seed" in err
    # the crew sheet's further pages are outputs too
    os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
    from camplan.gui.launch import main as launch

    page2 = tmp_path / "s-2.png"
    os.mkfifo(page2)
    assert launch(["sheet", str(plan), "--out", str(tmp_path / "s.png")]) == 2
    assert page2.is_fifo() and not (tmp_path / "s.png").exists()
    os.unlink(page2)
    twin = tmp_path / "p-2.png"
    twin.write_bytes(plan.read_bytes())
    assert launch(["sheet", str(twin), "--out", str(tmp_path / "p.png")]) == 2
    assert twin.read_bytes() == plan.read_bytes()
    assert launch(["sheet", str(plan), "--out", str(tmp_path / "ok.png")]) == 0
    assert (tmp_path / "ok-2.png").exists()
    assert not [p for p in os.listdir(tmp_path) if p.startswith(".")]
