"""Issue 16: what a file can do to camplan -- clocks that jump, zero-filled logs, ..."""

import struct

import numpy as np
import pytest

from camplan.core import Scenario
from camplan.core.logs import LogReader
from camplan.core.occupancy import OccupancyOptions, read_log_steps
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


def test_a_zero_first_timestamp_no_longer_makes_every_reader_tick_across_the_gap(tmp_path, game):
    """Before: the sampler ticked every 0.1 s from t = 0 to the real timestamps (1.7e10
    ticks): logs info, distribution and replay hung, replay grew until out of memory."""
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
    """Before: one message far in the future put the sampling clock there; every later
    sample was lost (or the duration inflated)."""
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


def test_a_zero_filled_tail_is_skipped_in_one_step_and_named(tmp_path, game):
    """Before: a zero-filled tail parsed as millions of blank messages, silently."""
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
