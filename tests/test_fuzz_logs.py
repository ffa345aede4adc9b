"""Mutated logs: only our error and warning types come out, and memory stays bounded."""

import gzip
import os
import struct
import tracemalloc

import numpy as np
import pytest

from camplan.core import Scenario
from camplan.core.logs.occupancy import OccupancyOptions, read_log_steps
from camplan.core.logs.reader import LogError
from camplan.core.solver import run
from tests.simgame import SimGame

SCALE = int(os.environ.get("CAMPLAN_FUZZ_SCALE", "1"))  # longer runs: e.g. 20


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    path = tmp_path_factory.mktemp("fuzz") / "base.log"
    SimGame(duration_s=2.0).write(path)
    return path.read_bytes()


def _offsets(data):
    out, off = [], 16
    while off + 16 <= len(data):
        out.append(off)
        off += 16 + struct.unpack(">i", data[off + 12 : off + 16])[0]
    return out


def mutate(data: bytes, rng) -> bytes:
    b = bytearray(data)
    kind = rng.integers(5)
    if kind == 0:  # bit flips
        for _ in range(rng.integers(1, 20)):
            i = rng.integers(len(b))
            b[i] ^= 1 << rng.integers(8)
    elif kind == 1:  # truncation
        b = b[: rng.integers(len(b))]
    elif kind == 2:  # spliced garbage
        i = rng.integers(len(b))
        b[i:i] = rng.integers(0, 256, rng.integers(1, 400), dtype=np.uint8).tobytes()
    elif kind == 3:  # huge or negative size field
        off = rng.choice(_offsets(data))
        b[off + 12 : off + 16] = struct.pack(">i", int(rng.choice([2**31 - 1, -5, 10**8])))
    else:  # a bad type or timestamp
        off = rng.choice(_offsets(data))
        b[off : off + 12] = struct.pack(
            ">qi", int(rng.integers(-(2**62), 2**62)), int(rng.integers(-(2**31), 2**31))
        )
    if rng.random() < 0.3:
        b = bytearray(gzip.compress(bytes(b)))
        if rng.random() < 0.5:  # and damage the gzip stream too
            b = b[: rng.integers(10, len(b))]
    return bytes(b)


@pytest.mark.slow
def test_mutated_logs_only_raise_our_types(tmp_path, base):
    raster = Scenario.from_preset("f180-2006").raster
    rng = np.random.default_rng(2024)
    outcomes = {"error": 0, "warned": 0, "clean": 0}
    path = tmp_path / "m.log"
    tracemalloc.start()
    try:
        for _ in range(150 * SCALE):
            path.write_bytes(mutate(base, rng))
            try:
                occ = run(read_log_steps(path, raster, OccupancyOptions(source="vision")))
            except LogError as e:
                assert str(path) in str(e)
                outcomes["error"] += 1
                continue
            assert all(isinstance(w, str) for w in occ.summary.warnings)
            assert occ.counts.shape == raster.shape and np.all(occ.counts >= 0)
            outcomes["warned" if occ.summary.warnings else "clean"] += 1
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert outcomes["warned"] > 50 and outcomes["error"] > 0
    assert peak < 40 * 2**20, f"peak traced memory {peak / 2**20:.1f} MiB"


def _peak_reading(path, raster):
    tracemalloc.start()
    try:
        run(read_log_steps(path, raster, OccupancyOptions(source="vision")))
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_memory_flat_on_a_long_log(tmp_path):
    # Traced memory while reading must not grow with the log's length (6x longer here).
    raster = Scenario.from_preset("f180-2006").raster
    short, long = tmp_path / "short.log", tmp_path / "long.log"
    SimGame(duration_s=10.0, tracker=False).write(short)
    SimGame(duration_s=60.0, tracker=False).write(long)
    assert long.stat().st_size > 5 * short.stat().st_size
    p_short, p_long = _peak_reading(short, raster), _peak_reading(long, raster)
    assert p_long < 1.2 * p_short + 256 * 1024, (p_short, p_long)
    assert p_long < 4 * 2**20
