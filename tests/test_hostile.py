"""Hostile inputs, the campaign's findings (issue 29): each case as the campaign found it,
each fixed; nothing a user made is lost, every error is one line naming what and where."""

import io
import json
import os
import re
import resource
import signal
import subprocess
import sys
import time
import zipfile

import numpy as np
import pytest

from camplan.core import Distribution, Scenario
from camplan.core.cli import main as core_main
from camplan.core.errors import FileFormatError
from tests.simgame import SimGame

PROG = "import sys; from camplan.gui.launch import main; sys.exit(main())"


def run(*argv):
    out, err = io.StringIO(), io.StringIO()
    code = core_main(list(argv), stdout=out, stderr=err)
    return code, out.getvalue(), err.getvalue()


def camplan(*argv, limit_bytes=None, env=None, timeout=120):
    """The `camplan` command in a process of its own; ``limit_bytes``: no file it writes may
    grow past this many bytes (RLIMIT_FSIZE: a write past it fails as on a full disk)."""

    def limit():
        if limit_bytes is not None:
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # the write fails, no signal
            resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))

    e = dict(os.environ, QT_QPA_PLATFORM="offscreen", **(env or {}))
    return subprocess.run([sys.executable, "-c", PROG, *map(str, argv)], capture_output=True,
                          text=True, timeout=timeout, preexec_fn=limit, env=e)  # fmt: skip


@pytest.fixture(scope="module")
def plan_file(tmp_path_factory):
    d = tmp_path_factory.mktemp("plan")
    path = d / "plan.json"
    assert core_main(["optimize", "--cameras", "2", "--camera", "BFS-U3-51S5C-C-f5",
                      "--restarts", "1", "--quiet", "--out", str(path)]) == 0  # fmt: skip
    return path


@pytest.mark.slow
def test_the_sheet_on_a_full_disk_keeps_the_old_sheet(tmp_path, plan_file):
    """On a full disk the sheet keeps the old PDF or PNG, says the file cannot be written,
    leaves no temporary file, and exits 2."""
    for name in ("sheet.pdf", "sheet.png"):
        out = tmp_path / name
        out.write_bytes(b"the old sheet")
        done = camplan("sheet", plan_file, "--out", out, limit_bytes=20_000)
        assert done.returncode == 2, done.stderr
        assert f"{out}: cannot be written" in done.stderr and "wrote" not in done.stdout
        assert out.read_bytes() == b"the old sheet"
        assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary


@pytest.mark.slow
def test_a_symlink_planted_at_the_old_temporary_name_is_not_followed(tmp_path, plan_file):
    """A symlink planted at the name a temporary file once had (.NAME.tmp) is not
    followed: the sheet is written, the link's target untouched."""
    victim = tmp_path / "victim.txt"
    victim.write_text("mine")
    out = tmp_path / "sheet.pdf"
    (tmp_path / ".sheet.pdf.tmp").symlink_to(victim)
    done = camplan("sheet", plan_file, "--out", out)
    assert done.returncode == 0, done.stderr
    assert victim.read_text() == "mine" and out.is_file() and not out.is_symlink()
    assert out.read_bytes()[:5] == b"%PDF-"


@pytest.mark.slow
def test_the_sheets_file_modes_are_kept_or_the_umasks(tmp_path, plan_file):
    """A sheet written again keeps its file's mode; a new one gets the umask's."""
    old = os.umask(0o022)
    try:
        png = tmp_path / "new.png"
        assert camplan("sheet", plan_file, "--out", png).returncode == 0
        assert png.stat().st_mode & 0o777 == 0o644
        png.chmod(0o644)
        assert camplan("sheet", plan_file, "--out", png).returncode == 0
        assert png.stat().st_mode & 0o777 == 0o644
        pdf = tmp_path / "s.pdf"
        pdf.write_bytes(b"x")
        pdf.chmod(0o640)
        assert camplan("sheet", plan_file, "--out", pdf).returncode == 0
        assert pdf.stat().st_mode & 0o777 == 0o640
    finally:
        os.umask(old)


def _npz(tmp_path, name="u.npz"):
    sc = Scenario.from_preset("f180-2006", grid_step=200)
    path = tmp_path / name
    Distribution.uniform(sc.raster).save(path)
    return path


def test_a_zip_too_new_for_python_is_our_error(tmp_path):
    """A zip too new for Python's zipfile is camplan's one-line error, not a traceback."""
    b = bytearray(_npz(tmp_path).read_bytes())
    i = b.find(b"PK\x01\x02")
    while i >= 0:
        b[i + 6] = 99  # version needed to extract: 9.9
        i = b.find(b"PK\x01\x02", i + 4)
    bad = tmp_path / "new.npz"
    bad.write_bytes(bytes(b))
    with pytest.raises(FileFormatError, match="zip archive camplan cannot read"):
        Distribution.load(bad)
    code, _, err = run("optimize", "--cameras", "2", "--distribution", str(bad), "--quiet")
    assert code == 2 and err.count("\n") == 1 and "new.npz" in err


def test_huge_values_that_overflow_their_sum_are_refused(tmp_path):
    """Values so large their sum overflows are refused with a message naming them."""
    sc = Scenario.from_preset("f180-2006", grid_step=200)
    x, y = sc.raster.x, sc.raster.y
    np.savez(tmp_path / "huge.npz", x_mm=x, y_mm=y, p=np.full((x.size, y.size), 1e308))
    code, out, err = run("optimize", "--cameras", "2", "--distribution",
                         str(tmp_path / "huge.npz"), "--quiet")  # fmt: skip
    assert code == 2 and "too large to add up" in err and err.count("\n") == 1


def test_the_npz_budget_is_for_the_whole_file(tmp_path):
    """The .npz budget is for the whole file: the sizes the zip's directory gives are added
    up first, and a file whose members would take more than MAX_NPZ_TOTAL_BYTES is
    refused unread."""
    import struct

    from camplan.core.model.distribution import MAX_NPZ_TOTAL_BYTES

    path = _npz(tmp_path)
    b = bytearray(path.read_bytes())
    claim = MAX_NPZ_TOTAL_BYTES // 3  # each under the per-member cap, together over
    i = b.find(b"PK\x01\x02")
    while i >= 0:
        (name_len,) = struct.unpack("<H", b[i + 28 : i + 30])
        if bytes(b[i + 46 : i + 46 + name_len]) != b"meta.npy":  # meta has a cap of its own
            b[i + 24 : i + 28] = struct.pack("<I", claim)  # the uncompressed size it claims
        i = b.find(b"PK\x01\x02", i + 4)
    big = tmp_path / "big.npz"
    big.write_bytes(bytes(b))
    with pytest.raises(FileFormatError, match="would take .* bytes uncompressed"):
        Distribution.load(big)


def test_a_npy_header_too_long_is_one_line(tmp_path):
    """A .npy header too long to read is one line of camplan's, not numpy's advice."""
    path = tmp_path / "h.npz"
    header = b"{'descr': '<f8', 'fortran_order': False, 'shape': (2,), " + b" " * (2 << 20) + b"}\n"
    npy = b"\x93NUMPY\x02\x00" + len(header).to_bytes(4, "little") + header + bytes(16)
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("p.npy", npy)
        z.writestr("x_mm.npy", npy)
        z.writestr("y_mm.npy", npy)
    with pytest.raises(FileFormatError) as e:
        Distribution.load(path)
    text = str(e.value)
    assert "header of" in text and "allow_pickle" not in text and "\n" not in text


@pytest.mark.parametrize(
    "option",
    ["--plan=", "--distribution=", "--camera=", "--fov=", "--resolution=", "--pitch-range=",
     "--yaw-range=", "--grid-step=0"],
)  # fmt: skip
def test_empty_values_and_a_zero_step_are_refused(option):
    """Empty values and --grid-step 0 are refused by name (exit 2)."""
    code, out, err = run("optimize", "--cameras", "2", option, "--quiet")
    assert code == 2 and option.split("=")[0] in err and out == ""


def test_a_gzip_log_whose_trailer_is_damaged_keeps_its_messages(tmp_path):
    """A gzip log whose trailer is damaged keeps every message that inflated cleanly."""
    import gzip

    from camplan.core.logs.reader import LogReader

    raw = SimGame(duration_s=3.0).write(tmp_path / "g.log")
    data = gzip.compress(raw.read_bytes())
    damaged = bytearray(data)
    damaged[-8] ^= 0xFF  # the CRC32 of the trailer
    (tmp_path / "ok.log.gz").write_bytes(data)
    (tmp_path / "bad.log.gz").write_bytes(bytes(damaged))

    def messages(p):
        r = LogReader(p)
        try:
            n = sum(len(b.ts) for b in r.frame_blocks())
        finally:
            r.close()
        return n, r.warnings

    n_ok, w_ok = messages(tmp_path / "ok.log.gz")
    n_bad, w_bad = messages(tmp_path / "bad.log.gz")
    assert n_bad == n_ok > 0 and not w_ok
    assert any("trailer CRC does not match" in w and "kept" in w for w in w_bad)


def test_a_symlink_loop_as_output_is_refused(tmp_path):
    """A symlink loop given as an output is refused, left as it was."""
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    a.symlink_to(b)
    b.symlink_to(a)
    code, _, err = run("optimize", "--cameras", "2", "--restarts", "1", "--quiet", "--out",
                       str(a))  # fmt: skip
    assert code == 2 and "cannot be followed" in err
    assert a.is_symlink() and b.is_symlink()


@pytest.mark.slow
def test_several_outputs_are_written_all_or_nothing(tmp_path):
    """Several outputs of one command are written all or nothing: on a full disk neither
    the .npz nor the CSV is written."""
    log = SimGame(duration_s=2.0).write(tmp_path / "g.log")
    npz, csv = tmp_path / "d.npz", tmp_path / "d.csv"
    npz.write_bytes(b"old")
    done = camplan("distribution", log, "--out", npz, "--csv", csv, "--quiet",
                   limit_bytes=100_000)  # fmt: skip
    assert done.returncode == 2, done.stderr
    assert "d.csv: cannot be written" in done.stderr
    assert npz.read_bytes() == b"old" and not csv.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.npz", "g.log"]


def test_a_log_whose_timestamps_run_backwards_is_warned_of(tmp_path):
    from camplan.core.logs.reader import VISION_2014, LogWriter
    from camplan.resources import ssl_vision_pb2

    t0 = 1_700_000_000 * 10**9
    path = tmp_path / "back.log"
    with LogWriter(path) as w:
        for f in range(300):
            ts = t0 - f * 16_666_667
            pkt = ssl_vision_pb2.SSL_WrapperPacket()
            det = pkt.detection
            det.frame_number, det.camera_id, det.t_capture, det.t_sent = f, 0, ts / 1e9, ts / 1e9
            w.write(ts, VISION_2014, pkt)
    code, out, err = run("logs", "info", str(path), "--no-cache")
    assert "the timestamps run backwards: 299 of 300 messages" in out + err


def _children(pid: int) -> list[int]:
    done = subprocess.run(["ps", "-o", "pid=", "--ppid", str(pid)], capture_output=True,
                          text=True)  # fmt: skip
    return [int(p) for p in done.stdout.split()]


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    with open(f"/proc/{pid}/stat") as fh:
        return fh.read().split()[2] != "Z"


SLOW_WORKERS = """
import sys, time
from camplan.core.system import terminate_as_interrupt
from camplan.core.logs.workers import run_parallel, set_worker_start

def slow(task):
    time.sleep(120)
    return task

set_worker_start("fork")
terminate_as_interrupt()
for _ in run_parallel(slow, [("a",), ("b",), ("c",)], 2):
    pass
"""


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
def test_worker_processes_die_with_their_parent(sig):
    """SIGTERM to `distribution --jobs 2` stops its workers too: none is left running."""
    p = subprocess.Popen([sys.executable, "-c", SLOW_WORKERS], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)  # fmt: skip
    kids: list = []
    for _ in range(500):  # until both workers are there
        kids = _children(p.pid)
        if len(kids) >= 2:
            break
        time.sleep(0.02)
    assert len(kids) >= 2
    p.send_signal(sig)
    p.communicate(timeout=60)
    for _ in range(200):
        if not any(_alive(k) for k in kids):
            break
        time.sleep(0.05)
    assert not any(_alive(k) for k in kids), "a worker outlived its parent"


@pytest.mark.slow
def test_sigterm_keeps_the_best_layout_and_the_counts_solved(tmp_path):
    """SIGTERM mid-optimize or mid-sweep keeps what Ctrl-C keeps: the best so far written,
    exit 143 with one line."""
    e = dict(os.environ, QT_QPA_PLATFORM="offscreen")
    out = tmp_path / "best.json"
    for cmd, said in (
        (["optimize", "--restarts", "10000", "--out", str(out)],
         f"terminated (SIGTERM): the best layout so far, written to {out}"),
        (["sweep", "--cameras", "2-9", "--restarts", "400", "--out", str(tmp_path / "s.json")],
         "terminated (SIGTERM): the counts solved so far"),
    ):  # fmt: skip
        p = subprocess.Popen([sys.executable, "-c", PROG, *cmd[:1], "--preset", "ssl-div-a",
                              "--grid-step", "100", *(["--cameras", "4"] if cmd[0] ==
                              "optimize" else []), "--camera", "BFS-U3-51S5C-C-f6", "--height",
                              "6000", *cmd[1:]],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             env=e)  # fmt: skip
        _peek.seen = ""
        for _ in range(1200):
            time.sleep(0.05)
            if p.poll() is not None or re.search(r"\b2 of \d+ restarts done", _peek(p)):
                break
        p.send_signal(signal.SIGTERM)
        _, err = p.communicate(timeout=120)
        err = _peek.seen + err
        assert p.returncode == 143, err
        assert said in err and "Traceback" not in err, err
    doc = json.loads(out.read_text())
    assert doc["solver"]["cancelled"] is True and len(doc["cameras"]) == 4
    sweep = json.loads((tmp_path / "s.json").read_text())
    assert sweep["cancelled"] is True


def _peek(p) -> str:
    """What the process has said on stderr so far (non-blocking)."""
    import select

    got = ""
    while select.select([p.stderr], [], [], 0)[0]:
        line = p.stderr.readline()
        if not line:
            break
        got += line
    _peek.seen = getattr(_peek, "seen", "") + got
    return _peek.seen


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["optimize", "--cameras", "2", "--snap", "1e-320"], "a grid of at least 1 mm"),
        (["optimize", "--cameras", "2", "--set", "robots_per_team=0"], "whole number from 1"),
    ],
)
def test_messages_say_what_is_wrong(argv, words):
    code, _, err = run(*argv, "--quiet")
    assert code == 2 and words in err and "non-finite" not in err and " mm, got 0" not in err


@pytest.mark.slow
def test_more_messages_that_misled(tmp_path, plan_file):
    from camplan.core.replay import RobotShape

    with pytest.raises(Exception, match="above 0"):
        RobotShape.of(None, {"blue": 0.0})
    done = camplan("gui", "--sweep", "9-2", "--screenshot", tmp_path / "x.png")
    assert done.returncode == 2 and "--sweep '9-2'" in done.stderr
    doc = json.loads(plan_file.read_text())
    doc["cameras"][0]["orientation"] = {"pitch": "steep"}
    (tmp_path / "o.json").write_text(json.dumps(doc))
    code, _, err = run("evaluate", str(tmp_path / "o.json"))
    assert code == 2 and "cameras[0].orientation.pitch" in err and "convert" not in err
    doc = json.loads(plan_file.read_text())
    doc["distribution"] = {"source": "x", "sha256": "0" * 64, "path": str(tmp_path)}
    (tmp_path / "d.json").write_text(json.dumps(doc))
    code, _, err = run("evaluate", str(tmp_path / "d.json"))
    assert code == 2 and "it is a folder" in err
    import warnings

    from camplan.gui.app import _one_line_warnings

    buf = io.StringIO()
    old = sys.stderr
    sys.stderr = buf
    try:
        saved = warnings.showwarning
        _one_line_warnings()
        warnings.showwarning("overflow in multiply\nsecond line", RuntimeWarning, "f.py", 1)
    finally:
        sys.stderr = old
        warnings.showwarning = saved
    assert buf.getvalue() == "camplan: warning: RuntimeWarning: overflow in multiply\n"


def test_no_robot_positions_says_why(tmp_path):
    """No robot positions counted: the message says why (the game was halted: --all-time;
    times never go forward; a tracker gave too few: --source vision)."""
    from camplan.core.errors import CamplanError
    from camplan.core.logs.occupancy import _why_nothing
    from camplan.core.logs.options import LogSummary, OccupancyOptions

    halted = LogSummary(path="t.log", duration_s=34.0, running_s=0.0)
    assert "--all-time" in _why_nothing([halted], OccupancyOptions())
    assert "never go forward" in _why_nothing([LogSummary(path="t")], OccupancyOptions())
    tracked = LogSummary(path="t", duration_s=5, running_s=5, source_used="tracker",
                         samples={"counted": 9})  # fmt: skip
    assert "--source vision" in _why_nothing([tracked], OccupancyOptions())
    assert issubclass(CamplanError, Exception)


def test_random_damage_to_a_distribution_file_gives_only_our_error(tmp_path):
    """The campaign's .npz part, regenerated: random bit flips (including the zip's
    directory, where 6 of 3000 flips gave NotImplementedError before) and truncations
    give a distribution or FileFormatError, never another exception."""
    good = _npz(tmp_path).read_bytes()
    rng = np.random.default_rng(29)
    bad = tmp_path / "bad.npz"
    outcomes = {"read": 0, "refused": 0}
    for k in range(600):
        b = bytearray(good)
        if k % 5 == 4:
            b = b[: int(rng.integers(1, len(b)))]
        else:
            for _ in range(int(rng.integers(1, 4))):
                i = int(rng.integers(0, len(b)))
                b[i] ^= 1 << int(rng.integers(0, 8))
        bad.write_bytes(bytes(b))
        try:
            Distribution.load(bad)
            outcomes["read"] += 1
        except FileFormatError as e:
            assert "\n" not in str(e) and str(bad) in str(e)
            outcomes["refused"] += 1
    assert outcomes["refused"] > 300  # most damage is found (the CRCs)


def test_auto_does_not_pick_a_tracker_without_positions(tmp_path):
    """--source auto takes the tracker only where it has positions; a tracker whose
    positions are NaN is passed over for the vision frames."""
    import struct

    from camplan.resources import ssl_tracker_pb2

    src = SimGame(duration_s=3.0, tracker=True).write(tmp_path / "g.log").read_bytes()
    out, pos = bytearray(src[:16]), 16  # the file header as it is
    while pos + 16 <= len(src):
        ts, kind, size = struct.unpack(">qii", src[pos : pos + 16])
        payload = src[pos + 16 : pos + 16 + size]
        if kind == 5:  # a tracker packet: its robots' positions made not numbers
            pkt = ssl_tracker_pb2.TrackerWrapperPacket.FromString(payload)
            for r in pkt.tracked_frame.robots:
                r.pos.x = r.pos.y = float("nan")
            payload = pkt.SerializeToString()
        out += struct.pack(">qii", ts, kind, len(payload)) + payload
        pos += 16 + size
    nan_log = tmp_path / "nan.log"
    nan_log.write_bytes(bytes(out))
    code, stdout, err = run("distribution", str(nan_log), "--out", str(tmp_path / "d.npz"),
                            "--json", "--no-cache")  # fmt: skip
    assert code == 0, err
    doc = json.loads(stdout)
    assert doc["samples"] > 0
    assert "the tracker's packets give no robot positions" in err
    code, _, err = run("distribution", str(nan_log), "--source", "tracker", "--out",
                       str(tmp_path / "e.npz"), "--no-cache")  # fmt: skip
    assert code == 2 and "--source vision" in err


def test_a_permission_error_on_a_distribution_is_named(tmp_path, monkeypatch):
    """A distribution that cannot be read for its permissions says so (tests run as root,
    who may read anything: the error is made the way the OS gives it)."""
    import camplan.core.model.distribution as distribution

    path = _npz(tmp_path)

    def refuse(*args, **kwargs):
        raise PermissionError(13, "Permission denied", str(path))

    monkeypatch.setattr(distribution.zipfile, "ZipFile", refuse)
    with pytest.raises(FileFormatError, match="cannot be opened \\(Permission denied\\)"):
        Distribution.load(path)


def test_a_logs_geometry_that_gives_no_field_names_the_log(tmp_path):
    """--preset from-log with geometry camplan cannot use names the log beside the field's
    error."""
    from camplan.core.logs.reader import VISION_2014, LogWriter
    from camplan.resources import ssl_vision_pb2

    t0 = 1_700_000_000 * 10**9
    path = tmp_path / "geo.log"
    with LogWriter(path) as w:
        for f in range(120):
            ts = t0 + f * 16_666_667
            pkt = ssl_vision_pb2.SSL_WrapperPacket()
            if f % 60 == 0:
                g = pkt.geometry.field
                g.field_length, g.field_width = 10, 9000  # as a legacy packet misread gives
                g.penalty_area_depth, g.penalty_area_width = 1000, 2000
            det = pkt.detection
            det.frame_number, det.camera_id, det.t_capture, det.t_sent = f, 0, ts / 1e9, ts / 1e9
            r = det.robots_blue.add()
            r.robot_id, r.x, r.y, r.confidence, r.pixel_x, r.pixel_y = 1, 100.0, 100.0, 0.9, 1, 1
            w.write(ts, VISION_2014, pkt)
    code, _, err = run("distribution", str(path), "--preset", "from-log", "--all-time",
                       "--out", str(tmp_path / "d.npz"), "--no-cache")  # fmt: skip
    assert code == 2 and str(path) in err and "field geometry" in err, err
