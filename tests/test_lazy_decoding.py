"""The sampler decodes only the frames a sample needs: the same counts and summaries as
decoding every frame, on the test games and on a camera that misses robots."""

import numpy as np
import pytest

from camplan.core import Scenario
from camplan.core.logs.binning import bin_samples
from camplan.core.logs.options import OccupancyOptions
from camplan.core.logs.reader import VISION_2014, LogReader, LogWriter
from camplan.core.logs.sampling import _read
from camplan.core.solver import run
from tests.simgame import T0, SimGame, SimMatch


def _both(path, raster, **opts):
    o = OccupancyOptions(**opts)
    out = []
    for decode_all in (False, True):
        reader = LogReader(path)
        try:
            samples = run(_read(reader, o, 0, 1, 4096, None, decode_all))
        finally:
            reader.close()
        out.append((samples, bin_samples(samples, raster, o)))
    return out


@pytest.fixture(scope="module")
def games(tmp_path_factory):
    d = tmp_path_factory.mktemp("lazy")
    return {
        "sim": SimGame().write(d / "sim.log"),
        "gz": SimGame(seed=2).write(d / "sim.log.gz", compress=True),
        "swap": SimGame(colour_swap=True, seed=1).write(d / "swap.log"),
        "vision": SimGame(tracker=False, duration_s=8.0).write(d / "vision.log"),
        "match": SimMatch(duration_s=20.0, seed=5).write(d / "match.log"),
    }


@pytest.mark.parametrize("game", ["sim", "gz", "swap", "vision", "match"])
@pytest.mark.parametrize(
    "opts",
    [
        {"source": "vision"},
        {"source": "tracker"},
        {"source": "auto", "team": "blue", "mirror": True},
        {"source": "vision", "team": "Alpha", "mirror": True, "running_only": False},
        {"source": "vision", "rate_hz": 60.0, "staleness_s": 0.1},
    ],
)
@pytest.mark.slow
def test_same_counts_and_summary_as_decoding_every_frame(games, game, opts):
    raster = Scenario.from_preset("ssl-div-b" if game == "match" else "f180-2006").raster
    (lazy_s, lazy), (full_s, full) = _both(games[game], raster, **opts)
    named = opts.get("team") == "Alpha" and game == "match"  # SimMatch's teams are others
    untracked = opts["source"] == "tracker" and game in ("vision", "match")  # no tracker
    assert (lazy.counts.sum() == 0) == (named or untracked)
    np.testing.assert_array_equal(lazy.counts, full.counts)
    assert lazy.summary == full.summary
    # and it did leave frames undecoded
    assert lazy_s.decoded < full_s.decoded


def _flicker_log(path, miss: float, seed: int = 0):
    """SimGame's vision frames with each robot report dropped with probability ``miss``
    (a camera that misses robots now and then)."""
    rng = np.random.default_rng(seed)
    game = SimGame(tracker=False, duration_s=6.0)
    with LogWriter(path) as w:
        for t, mtype, pkt in game.messages():
            if mtype == VISION_2014 and pkt.HasField("detection"):
                det = pkt.detection
                for group in (det.robots_yellow, det.robots_blue):
                    for i in reversed(range(len(group))):
                        if rng.random() < miss:
                            del group[i]
            w.write(T0 + int(round(t * 1e9)), mtype, pkt)
    return path


@pytest.mark.parametrize("miss", [0.2, 0.5])
def test_a_camera_that_misses_robots_gives_the_same_counts(tmp_path, miss):
    # The newest frame often lacks a robot the camera saw a frame before: the sampler
    # goes back for it, and every count is the same as with every frame decoded.
    raster = Scenario.from_preset("f180-2006").raster
    path = _flicker_log(tmp_path / "flicker.log", miss)
    (lazy_s, lazy), (full_s, full) = _both(path, raster, source="vision")
    np.testing.assert_array_equal(lazy.counts, full.counts)
    assert lazy.summary == full.summary
    assert lazy_s.decoded < full_s.decoded
