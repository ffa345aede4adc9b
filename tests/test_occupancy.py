"""Occupancy sampling from logs against the simulated game's known truth."""

import json
import threading

import numpy as np
import pytest

from camplan.core import Distribution, Scenario, evaluate
from camplan.core.errors import CamplanError, FileFormatError, ParameterError
from camplan.core.logs.occupancy import (
    OccupancyOptions,
    distribution_steps,
    field_from_geometry,
    gaussian_smooth,
    read_log_steps,
    scan_geometry,
)
from camplan.core.logs.reader import LogWriter
from camplan.core.model.parameters import Raster
from camplan.core.solver import run
from tests.simgame import T0, SimGame


@pytest.fixture(scope="module")
def raster():
    return Scenario.from_preset("f180-2006").raster


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    d = tmp_path_factory.mktemp("occ")
    return {
        "sim": SimGame().write(d / "sim.log"),
        "gz": SimGame().write(d / "sim.log.gz", compress=True),
        "swap": SimGame(colour_swap=True, seed=1).write(d / "swap.log"),
        "vision_only": SimGame(tracker=False).write(d / "vision.log"),
    }


def occupancy(path, raster, **opts):
    return run(read_log_steps(path, raster, OccupancyOptions(**opts)))


@pytest.mark.parametrize(
    "opts",
    [
        {"source": "vision"},
        {"source": "tracker"},
        {"source": "vision", "team": "yellow"},
        {"source": "vision", "team": "blue", "mirror": True},
        {"source": "vision", "team": "Beta", "mirror": True},
        {"source": "tracker", "team": "Alpha", "mirror": True, "running_only": False},
        {"source": "vision", "running_only": False},
        {"source": "vision", "rate_hz": 25.0, "staleness_s": 0.2},
    ],
)
def test_counts_equal_the_truth(logs, raster, opts):
    occ = occupancy(logs["sim"], raster, **opts)
    truth = SimGame().expected_counts(raster, **opts)
    assert truth.sum() > 50
    np.testing.assert_array_equal(occ.counts, truth)
    assert occ.summary.samples["counted"] == truth.sum()


def test_gzip_log_gives_the_same_counts(logs, raster):
    a = occupancy(logs["sim"], raster, source="vision")
    b = occupancy(logs["gz"], raster, source="vision")
    np.testing.assert_array_equal(a.counts, b.counts)
    assert b.summary.compressed


def test_overlap_counted_once_and_frame_rates_do_not_bias(logs, raster):
    # Yellow robot 2 stays in the overlap strip |x| <= 500, seen by both cameras; yellow 0
    # is seen only by camera 0 (60 Hz), blue 0 only by camera 1 (40 Hz). All three are on
    # the field the whole time, so each counts once per running sample.
    occ = occupancy(logs["sim"], raster, source="vision", team="yellow")
    running_samples = round(occ.summary.running_s * 10)
    assert occ.summary.samples["counted"] == 3 * running_samples
    g = SimGame()
    cams = {(c, r): set() for c in (0, 1) for r in range(3)}
    for _, c, r, _, _, cam in g.detections or (g.messages() and g.detections):
        cams[(c, r)].add(cam)
    assert cams[(0, 2)] == {0, 1} and cams[(0, 0)] == {0} and cams[(1, 0)] == {1}
    # Blue robots 0 and 1 (camera 1 only, 40 Hz) are always present too.
    blue = occupancy(logs["sim"], raster, source="vision", team="blue")
    blue_truth = SimGame().expected_counts(raster, source="vision", team="blue")
    assert blue.summary.samples["counted"] == blue_truth.sum() > 2 * running_samples


def test_staleness_keeps_a_robot_half_a_second_after_its_last_report(logs, raster):
    opts = {"source": "vision", "team": "blue"}
    base = occupancy(logs["sim"], raster, **opts).summary.samples["counted"]
    short = occupancy(logs["sim"], raster, staleness_s=0.05, **opts).summary.samples["counted"]
    # Blue 2 leaves at 1.05 s: with 0.5 s it still counts at 1.1 .. 1.5 s (5 samples).
    assert base - short == 5
    assert SimGame().expected_counts(raster, staleness_s=0.05, **opts).sum() == short


def test_auto_source_prefers_the_tracker(logs, raster):
    assert occupancy(logs["sim"], raster).summary.source_used == "tracker"
    assert occupancy(logs["vision_only"], raster).summary.source_used == "vision"
    occ = occupancy(logs["vision_only"], raster, source="tracker")
    assert any("no tracker packets" in w for w in occ.summary.warnings)


def test_team_names_map_to_colours_per_log_and_combine(logs, raster):
    opts = OccupancyOptions(source="vision", team="Alpha", mirror=True)
    res = run(distribution_steps([logs["sim"], logs["swap"]], raster, opts))
    truth = SimGame().expected_counts(raster, source="vision", team="Alpha", mirror=True) + SimGame(
        colour_swap=True, seed=1
    ).expected_counts(raster, source="vision", team="Alpha", mirror=True)
    np.testing.assert_array_equal(res.distribution.counts, truth)
    np.testing.assert_allclose(res.distribution.p, truth / truth.sum())
    # In the swapped log, Alpha plays blue in the second half: the summary says so.
    swap = res.summaries[1]
    alpha = next(t for t in swap.teams if t["name"] == "Alpha")
    assert alpha["yellow_s"] > 0 and alpha["blue_s"] > 0


def test_outside_the_raster_is_dropped_and_counted(logs):
    small = Raster(-1000, 1000, -500, 500, 50)
    occ = occupancy(logs["sim"], small, source="vision")
    truth = SimGame().expected_counts(small, source="vision")
    np.testing.assert_array_equal(occ.counts, truth)
    assert occ.summary.samples["outside the raster area"] > 0
    assert (
        occ.summary.samples["outside the raster area"] + occ.summary.samples["counted"]
        == SimGame()
        .expected_counts(Scenario.from_preset("f180-2006").raster, source="vision")
        .sum()
    )


def test_log_without_referee_counts_all_time_and_says_so(tmp_path, raster):
    g = SimGame()
    path = tmp_path / "noref.log"
    with LogWriter(path) as w:
        for t, mtype, pkt in g.messages():
            if mtype != 3:
                w.write(T0 + int(round(t * 1e9)), mtype, pkt)
    occ = occupancy(path, raster, source="vision")
    assert any("no referee messages" in w for w in occ.summary.warnings)
    # The reference skips samples before the first referee message; in this log there are
    # no robots on the field at that time (t = 0), so the totals agree.
    assert (
        occ.summary.samples["counted"]
        == g.expected_counts(raster, source="vision", running_only=False).sum()
    )
    assert occ.summary.running_s == pytest.approx(5.5)


def test_summary_of_the_log(logs, raster):
    s = occupancy(logs["sim"], raster).summary
    assert s.messages == {"total": 886, "by_type": {"3": 55, "4": 556, "5": 275}}
    assert s.duration_s == pytest.approx(5.484, abs=0.01)
    assert s.running_s == pytest.approx(3.4)  # 34 running samples at 10 Hz
    assert [c["id"] for c in s.cameras] == [0, 1]
    assert s.cameras[0]["frames"] == 330 and s.cameras[1]["position_mm"] == [1225, 0, 4000]
    names = {t["name"]: t for t in s.teams}
    assert set(names) == {"Alpha", "Beta"}
    assert names["Beta"]["positive_half_s"] > 0 and names["Beta"]["negative_half_s"] > 0
    assert s.field_geometry["field_length"] == 4900
    assert s.warnings == []


def test_geometry_gives_the_field_and_the_venue_cameras(logs):
    found = scan_geometry(logs["sim"])
    assert found.calibrations == {0: (-1225.0, 0.0, 4000.0), 1: (1225.0, 0.0, 4000.0)}
    f = field_from_geometry(found.field_size)
    assert (f.length, f.width, f.margin_touch, f.goal_width) == (4900, 3400, 300, 700)


def test_distribution_file_contract(tmp_path, logs, raster):
    res = run(distribution_steps([logs["sim"]], raster, OccupancyOptions(), sigma_mm=75))
    d = res.distribution
    path = tmp_path / "d.npz"
    d.save(path)
    with np.load(path) as z:
        assert set(z.files) == {"x_mm", "y_mm", "p", "counts", "meta"}
        assert z["p"].shape == (z["x_mm"].size, z["y_mm"].size) == raster.shape
        assert z["p"].sum() == pytest.approx(1.0)
        meta = json.loads(str(z["meta"]))
    assert meta["sources"][0]["sha256"] == res.summaries[0].sha256
    assert meta["team"] == "all" and meta["options"]["sigma_mm"] == 75
    assert meta["summary"][0]["messages"]["total"] == 886
    back = Distribution.load(path)
    sc = Scenario.from_preset("f180-2006", distribution=back)
    assert evaluate(sc, [[0, 0]]) > 0


def test_progress_reports_bytes_and_cancel_keeps_what_was_read(logs, raster):
    gen = distribution_steps([logs["sim"], logs["swap"]], raster, OccupancyOptions())
    seen = []
    try:
        while True:
            seen.append(next(gen))
    except StopIteration:
        pass
    assert seen[-1].bytes_read == seen[-1].total_bytes
    assert {p.index for p in seen} == {0, 1}
    cancel = threading.Event()
    gen = distribution_steps([logs["sim"], logs["swap"]], raster, OccupancyOptions(), cancel=cancel)
    next(gen)
    try:
        while True:
            p = next(gen)
            if p.index == 1:
                cancel.set()
    except StopIteration as stop:
        res = stop.value
    assert any("cancelled" in w for w in res.warnings)
    assert len(res.summaries) == 1  # the first log is kept


def test_smoothing_keeps_mass_and_spreads():
    c = np.zeros((21, 21))
    c[10, 10] = 1.0
    s = gaussian_smooth(c, 100.0, 50.0)
    assert s.sum() == pytest.approx(1.0, abs=1e-6)
    assert s[10, 10] < 0.2 and s[12, 10] > 0
    assert s[12, 10] == pytest.approx(s[10, 12]) == pytest.approx(s[8, 10])


def test_positions_csv_and_saved_grid(tmp_path, raster):
    csv = tmp_path / "pos.csv"
    csv.write_text("x_mm,y_mm,weight\n0,0,2\n100,0\n9999,0\n")
    res = run(distribution_steps([csv], raster))
    c = res.distribution.counts
    assert c.sum() == 3 and c[55, 40] == 2 and c[57, 40] == 1
    assert any("outside the raster area" in w for w in res.warnings)
    grid = tmp_path / "g.npz"
    res.distribution.save(grid)
    res2 = run(distribution_steps([grid, csv], raster))
    assert res2.distribution.counts.sum() == 6
    bad = tmp_path / "bad.csv"
    bad.write_text("x_mm,y_mm\n1,2\n3,oops\n")
    with pytest.raises(FileFormatError, match="line 3"):
        run(distribution_steps([bad], raster))


def test_bad_options_and_empty_results(tmp_path, raster):
    with pytest.raises(ParameterError, match="source"):
        OccupancyOptions(source="radar")
    with pytest.raises(ParameterError, match="rate_hz"):
        OccupancyOptions(rate_hz=0)
    empty = tmp_path / "empty.csv"
    empty.write_text("x_mm,y_mm\n")
    with pytest.raises(CamplanError, match="holds no positions .an empty file, or a header"):
        run(distribution_steps([empty], raster))


def test_a_read_finalized_inside_the_gc_lock_does_not_hang():
    """The collector may finalize a read abandoned in a reference cycle while the same
    thread is inside the reads' bookkeeping lock (any allocation can start it there);
    that read's exit takes the lock again and must not wait for itself."""
    import threading

    from camplan.core.logs import sampling

    abandoned = sampling._fewer_collections()
    abandoned.__enter__()  # a read that never ended
    done = threading.Event()

    def finalized_inside():
        with sampling._GC_LOCK:  # as if the collector ran inside the block
            abandoned.__exit__(None, None, None)
        done.set()

    th = threading.Thread(target=finalized_inside, daemon=True)
    th.start()
    th.join(5.0)
    assert done.is_set(), "the read's exit waited for the lock its own thread holds"
    assert sampling._GC_STATE["depth"] == 0


@pytest.fixture(scope="module")
def two_fields(tmp_path_factory):
    """A log of the F180 field (4900 x 3400) and one of a 9000 x 6000 field."""
    from tests.simgame import SimMatch

    d = tmp_path_factory.mktemp("fields")
    return SimGame().write(d / "small.log"), SimMatch(duration_s=5.0, seed=2).write(d / "big.log")


def _cli(*argv):
    import io

    from camplan.core.cli import main

    out, err = io.StringIO(), io.StringIO()
    rc = main([str(a) for a in argv], stdout=out, stderr=err)
    return rc, out.getvalue(), err.getvalue()


def _warned(out: str, words: str) -> list:
    """The warnings of a ``--json`` document that say ``words``."""
    return [w for w in json.loads(out)["warnings"] if words in w]


@pytest.mark.parametrize("order", [0, 1])
def test_every_log_is_compared_with_the_field_and_named(tmp_path, two_fields, order):
    # every log's field is compared and the warning names the log: the larger field's
    # log first, its robots off a smaller preset, is said
    small, big = two_fields
    logs = [big, small] if order == 0 else [small, big]
    rc, out, err = _cli("distribution", *logs, "--preset", "f180-2006", "--out",
                        tmp_path / "d.npz", "--quiet", "--no-cache", "--json")  # fmt: skip
    assert rc == 0
    said = _warned(out, "the log's field differs")
    assert said == [
        f"{big}: the log's field differs from preset f180-2006: field_length 9000 mm in the "
        "log, length 4900 mm in f180-2006; field_width 6000 mm in the log, width 3400 mm in "
        "f180-2006; goal_width 1000 mm in the log, goal_width 700 mm in f180-2006"
    ]
    # the robots of the larger field that fall off the raster are counted and said
    outside = _warned(out, "outside the raster area")
    assert len(outside) == 1 and outside[0].startswith(f"{big}: ")
    d = Distribution.load(tmp_path / "d.npz")
    big_summary = next(s for s in d.meta["summary"] if s["path"] == str(big))
    n_out = big_summary["samples"]["outside the raster area"]
    n_in = big_summary["samples"]["counted"]
    assert n_out > 0.01 * (n_out + n_in)
    assert outside[0] == (f"{big}: {n_out} of {n_out + n_in} robot samples "
                          f"({100 * n_out / (n_out + n_in):.1f} %) lie outside the raster area "
                          "(the field and its margins) and were not counted")  # fmt: skip
    assert f"camplan: warning: {said[0]}\n" in err
    # the small log fits its preset: nothing said of it
    assert not any(w.startswith(f"{small}: ") for w in json.loads(out)["warnings"])


def test_from_log_compares_every_other_log_with_the_first(tmp_path, two_fields):
    # the logs' fields differ: each difference is said
    small, big = two_fields
    rc, out, _ = _cli("distribution", small, big, "--preset", "from-log", "--out",
                      tmp_path / "d.npz", "--quiet", "--no-cache", "--json")  # fmt: skip
    assert rc == 0
    said = _warned(out, "the log's field differs")
    assert said == [
        f"{big}: the log's field differs from the first log's ({small}, --preset from-log): "
        f"field_length 9000 mm in the log, length 4900 mm in {small.name}; field_width 6000 "
        f"mm in the log, width 3400 mm in {small.name}; goal_width 1000 mm in the log, "
        f"goal_width 700 mm in {small.name}"
    ]
    assert json.loads(out)["shape"] == list(Scenario.from_preset("f180-2006").raster.shape)


def test_the_same_log_twice_is_counted_once_and_said(tmp_path, logs):
    import shutil

    copy = tmp_path / "copy.log"
    shutil.copy(logs["sim"], copy)
    rc, out, _ = _cli("distribution", logs["sim"], logs["sim"], copy, "--out",
                      tmp_path / "twice.npz", "--quiet", "--no-cache", "--json")  # fmt: skip
    assert rc == 0
    rc, once, _ = _cli("distribution", logs["sim"], "--out", tmp_path / "once.npz", "--quiet",
                       "--no-cache", "--json")  # fmt: skip
    a, b = Distribution.load(tmp_path / "twice.npz"), Distribution.load(tmp_path / "once.npz")
    np.testing.assert_array_equal(a.counts, b.counts)
    assert json.loads(out)["samples"] == json.loads(once)["samples"]
    sha = json.loads(once)["sources"][0]["sha256"]
    dup = _warned(out, "the same log as")
    assert dup == [f"{p}: the same log as {logs['sim']} (sha256 {sha[:12]}...): counted once"
                   for p in (logs["sim"], copy)]  # fmt: skip
    assert [s["path"] for s in json.loads(out)["sources"]] == [str(logs["sim"])]
    rc, text, _ = _cli("distribution", logs["sim"], copy, "--preset", "f180-2006", "--out",
                       tmp_path / "t.npz", "--quiet", "--no-cache")  # fmt: skip
    assert text == (f"wrote {tmp_path / 't.npz'}: 111 x 81 raster, {json.loads(once)['samples']} "
                    "robot samples from 1 input (of 2 given)\n")  # fmt: skip


def test_a_team_the_log_does_not_name_is_the_reason_given(tmp_path, logs):
    # the error names the real cause first, not the tracker's packets
    rc, _, err = _cli("distribution", logs["sim"], "--team", "Gamma", "--out",
                      tmp_path / "g.npz", "--quiet", "--no-cache")  # fmt: skip
    assert rc == 2
    line = err.strip().splitlines()[-1]
    names = sorted({t["name"] for t in read_summary_teams(logs["sim"])})
    assert line == (
        f"camplan: error: no robot positions were counted from {logs['sim']}: team 'Gamma' "
        f"does not appear in the referee messages (the teams: {', '.join(names)}; names are "
        "matched exactly)"
    )


def read_summary_teams(path):
    occ = run(read_log_steps(path, None, OccupancyOptions()))
    return occ.summary.teams


def test_set_is_refused_with_from_log_and_named_with_a_preset(tmp_path, logs):
    # --preset from-log takes --set, and a field changed by --set is named as changed
    rc, _, err = _cli("distribution", logs["sim"], "--preset", "from-log", "--set",
                      "width=3000", "--out", tmp_path / "a.npz", "--quiet")  # fmt: skip
    assert rc == 2 and not (tmp_path / "a.npz").exists()
    assert err == (
        "camplan: error: --set changes a preset's field; --preset from-log takes "
        "the first log's field as the log gives it (name a preset to change it)\n"
    )
    rc, out, _ = _cli("distribution", logs["sim"], "--preset", "f180-2006", "--set",
                      "length=5000", "--out", tmp_path / "b.npz", "--quiet", "--no-cache",
                      "--json")  # fmt: skip
    assert rc == 0
    said = _warned(out, "the log's field differs")
    assert said == [
        f"{logs['sim']}: the log's field differs from preset f180-2006 with --set: "
        "field_length 4900 mm in the log, length 5000 mm in f180-2006 with --set"
    ]
