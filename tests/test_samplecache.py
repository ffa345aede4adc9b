"""The cache of log samples: reused across team, mirroring and raster; keyed by the log's
sha256 and the sampling options; bounded; damaged entries never trusted."""

import io
import os

import numpy as np
import pytest

from camplan.core import Scenario
from camplan.core.cli import main
from camplan.core.logs.occupancy import distribution_steps
from camplan.core.logs.options import OccupancyOptions
from camplan.core.logs.samplecache import SUFFIX, LogSamples, SampleCache
from camplan.core.logs.sampling import read_log_steps, sample_log_steps
from camplan.core.model.distribution import Distribution
from camplan.core.solver import run
from tests.simgame import SimGame


@pytest.fixture(scope="module")
def game(tmp_path_factory):
    d = tmp_path_factory.mktemp("cache")
    return {
        "sim": SimGame().write(d / "sim.log"),
        "swap": SimGame(colour_swap=True, seed=1).write(d / "swap.log"),
    }


def _entries(cache):
    return sorted(cache.root.glob(f"*{SUFFIX}"))


OPTION_SETS = [
    {"source": "vision"},
    {"source": "vision", "team": "yellow", "mirror": True},
    {"source": "vision", "team": "Beta", "mirror": True, "running_only": False},
    {"source": "vision", "team": "blue"},
]


@pytest.mark.parametrize("preset", ["f180-2006", "ssl-div-b"])
def test_another_team_mirroring_or_raster_reuses_the_samples(tmp_path, game, preset):
    cache = SampleCache(tmp_path / "c")
    raster = Scenario.from_preset(preset).raster
    first = run(
        read_log_steps(game["swap"], raster, OccupancyOptions(source="vision"), cache=cache)
    )
    assert cache.misses == 1 and len(_entries(cache)) == 1
    for opts in OPTION_SETS:
        o = OccupancyOptions(**opts)
        cached = run(read_log_steps(game["swap"], raster, o, cache=cache))
        fresh = run(read_log_steps(game["swap"], raster, o))  # no cache: read again
        np.testing.assert_array_equal(cached.counts, fresh.counts)
        assert cached.summary == fresh.summary
        assert cached.calibrations == fresh.calibrations
        assert cached.field_size == fresh.field_size == fresh.summary.field_geometry
        assert fresh.field_size is not None and fresh.field_size["field_length"] > 0
    assert cache.hits == len(OPTION_SETS) and cache.misses == 1
    assert len(_entries(cache)) == 1
    assert first.counts.sum() > 0


def test_the_key_is_the_file_and_the_sampling_options(tmp_path, game):
    cache = SampleCache(tmp_path / "c")
    for opts in ({"source": "vision"}, {"source": "vision", "rate_hz": 20.0}):
        run(sample_log_steps(game["sim"], OccupancyOptions(**opts), cache=cache))
    assert cache.misses == 2 and len(_entries(cache)) == 2
    # the same bytes under another name: the same entry
    copy = tmp_path / "copy.log"
    copy.write_bytes(game["sim"].read_bytes())
    s = run(sample_log_steps(copy, OccupancyOptions(source="vision"), cache=cache))
    assert cache.hits == 1 and s.summary["path"] == str(copy)
    # one byte changed: another log
    data = bytearray(copy.read_bytes())
    data[-3] ^= 0xFF
    copy.write_bytes(bytes(data))
    run(sample_log_steps(copy, OccupancyOptions(source="vision"), cache=cache))
    assert cache.misses == 3 and len(_entries(cache)) == 3


@pytest.mark.parametrize("damage", ["truncate", "flip", "garbage", "empty", "other-key"])
def test_a_damaged_entry_is_ignored_and_rebuilt(tmp_path, game, damage):
    cache = SampleCache(tmp_path / "c")
    raster = Scenario.from_preset("f180-2006").raster
    o = OccupancyOptions(source="vision")
    good = run(read_log_steps(game["sim"], raster, o, cache=cache))
    (entry,) = _entries(cache)
    data = entry.read_bytes()
    if damage == "truncate":
        entry.write_bytes(data[: len(data) // 2])
    elif damage == "flip":
        b = bytearray(data)
        b[len(b) // 2] ^= 0x01
        entry.write_bytes(bytes(b))
    elif damage == "garbage":
        entry.write_bytes(os.urandom(len(data)))
    elif damage == "empty":
        entry.write_bytes(b"")
    else:  # a valid entry of another log under this one's name
        other = run(sample_log_steps(game["swap"], o))
        entry.write_bytes(other.to_bytes(cache.key("0" * 64, {"source": "vision"})))
    again = run(read_log_steps(game["sim"], raster, o, cache=cache))
    np.testing.assert_array_equal(again.counts, good.counts)
    assert cache.hits == 0 and cache.misses == 2
    assert any("not used" in w for w in again.summary.warnings)
    # rebuilt: the entry checks out again and is used, without a warning
    third = run(read_log_steps(game["sim"], raster, o, cache=cache))
    assert cache.hits == 1
    assert not any("not used" in w for w in third.summary.warnings)
    assert third.summary == good.summary


@pytest.mark.parametrize(
    "change, problem",
    [
        (lambda s: setattr(s, "group_n", s.group_n + 1), "do not add up"),
        (lambda s: setattr(s, "group_state", s.group_state + 1000), "not in the table"),
        (lambda s: setattr(s, "group_colour", s.group_colour + 5), "neither yellow nor blue"),
        (lambda s: setattr(s, "xy", s.xy[:-1]), "do not add up"),
        (lambda s: s.states.append(["yes", 1, 2, 3, 4]), "malformed"),
    ],
)
def test_entries_whose_arrays_do_not_fit_together_are_refused(game, change, problem):
    # A checksum guards against damage; the arrays are checked against each other too.
    s = run(sample_log_steps(game["sim"], OccupancyOptions(source="vision")))
    key = {"k": 1}
    assert LogSamples.from_bytes(s.to_bytes(key), key).check() is None
    change(s)
    with pytest.raises(ValueError, match=problem):
        LogSamples.from_bytes(s.to_bytes(key), key)


def test_least_recently_used_entries_go_first(tmp_path, game):
    probe = run(sample_log_steps(game["sim"], OccupancyOptions(source="vision")))
    size = len(probe.to_bytes({"probe": 1}))
    cache = SampleCache(tmp_path / "c", max_bytes=int(2.5 * size))
    rates = (5.0, 10.0, 20.0)
    for rate in rates[:2]:
        run(
            sample_log_steps(
                game["sim"], OccupancyOptions(source="vision", rate_hz=rate), cache=cache
            )
        )
    first = cache.entry(
        probe.summary["sha256"], {"source": "vision", "rate_hz": 5.0, "staleness_s": 0.5}
    )
    second = cache.entry(
        probe.summary["sha256"], {"source": "vision", "rate_hz": 10.0, "staleness_s": 0.5}
    )
    os.utime(first, ns=(10**18, 10**18))  # used long after the second
    os.utime(second, ns=(10**17, 10**17))
    run(sample_log_steps(game["sim"], OccupancyOptions(source="vision", rate_hz=20.0), cache=cache))
    names = [p.name for p in _entries(cache)]
    assert first.name in names and second.name not in names and len(names) == 2
    assert sum(p.stat().st_size for p in _entries(cache)) <= cache.max_bytes


def test_an_unwritable_cache_never_fails_a_build(tmp_path, game):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    cache = SampleCache(blocker / "samples")
    raster = Scenario.from_preset("f180-2006").raster
    occ = run(read_log_steps(game["sim"], raster, OccupancyOptions(source="vision"), cache=cache))
    assert occ.counts.sum() > 0 and cache.misses == 1


def _cli(*argv):
    out, err = io.StringIO(), io.StringIO()
    code = main(list(argv), stdout=out, stderr=err)
    return code, out.getvalue(), err.getvalue()


@pytest.mark.slow
def test_the_command_line_uses_the_cache_unless_no_cache(tmp_path, game, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    root = tmp_path / "xdg" / "camplan" / "samples"
    code, _, err = _cli(
        "distribution", str(game["sim"]), "--preset", "f180-2006", "--out",
        str(tmp_path / "a.npz"), "--quiet", "--no-cache", "--jobs", "1",
    )  # fmt: skip
    assert code == 0, err
    assert not root.exists() or not list(root.glob(f"*{SUFFIX}"))
    entries = {}
    for name, extra in (("b", []), ("c", ["--team", "yellow", "--mirror"]), ("d", [])):
        code, _, err = _cli(
            "distribution", str(game["sim"]), str(game["swap"]), "--preset", "f180-2006",
            "--out", str(tmp_path / f"{name}.npz"), "--quiet", "--jobs", "2", *extra,
        )  # fmt: skip
        assert code == 0, err
        entries[name] = {(e.name, e.stat().st_ino) for e in root.glob(f"*{SUFFIX}")}
    assert len(entries["d"]) == 2  # one per log
    # "c" and "d" read the cache: its entries are the very files "b" wrote (an entry
    # written again on a miss would be a new file under the same name)
    assert entries["b"] == entries["c"] == entries["d"]
    a, b, d = (Distribution.load(tmp_path / f"{n}.npz") for n in "abd")
    np.testing.assert_array_equal(b.counts, d.counts)  # from the cache: the same
    raster = Scenario.from_preset("f180-2006").raster
    fresh = run(distribution_steps([game["sim"]], raster, OccupancyOptions())).distribution
    np.testing.assert_array_equal(a.counts, fresh.counts)
    code, out, err = _cli("logs", "info", str(game["sim"]), "--json", "--quiet")
    assert code == 0, err
    code, out2, err = _cli("logs", "info", str(game["sim"]), "--json", "--quiet", "--no-cache")
    assert code == 0, err
    assert out == out2


def test_the_size_bound_comes_from_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("CAMPLAN_CACHE_MAX_MB", "3")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    c = SampleCache()
    assert c.max_bytes == 3 << 20 and c.root == tmp_path / "camplan" / "samples"


def _entry_of(cache, log, opts=None):
    o = opts or OccupancyOptions(source="vision")
    run(sample_log_steps(log, o, cache=cache))
    (entry,) = _entries(cache)
    return entry


@pytest.mark.parametrize("kind", ["fifo", "device", "folder"])
def test_only_a_regular_file_is_read_as_an_entry(tmp_path, game, kind):
    # a FIFO in place of an entry, a link to /dev/zero and a folder with an entry's name
    # are skipped with the right warning: the build neither hangs nor reads without end
    cache = SampleCache(tmp_path / "c")
    entry = _entry_of(cache, game["sim"])
    entry.unlink()
    if kind == "fifo":
        os.mkfifo(entry)
    elif kind == "device":
        entry.symlink_to("/dev/zero")
    else:
        entry.mkdir()
    raster = Scenario.from_preset("f180-2006").raster
    occ = run(read_log_steps(game["sim"], raster, OccupancyOptions(source="vision"), cache=cache))
    assert occ.counts.sum() > 0
    (note,) = [w for w in occ.summary.warnings if "cached samples" in w]
    if kind == "folder":
        assert "a folder has its name" in note and entry.is_dir()
    else:
        assert "not a regular file" in note
        assert entry.is_file() and not entry.is_symlink()  # removed, and written anew


def _forge(entry, change):
    """Rewrite an entry's header with ``change`` and a valid checksum (an entry another
    version could have written)."""
    import hashlib
    import json
    import struct

    from camplan.core.logs.samplecache import MAGIC

    data = entry.read_bytes()[:-32]
    (n,) = struct.unpack_from("<Q", data, len(MAGIC))
    start = len(MAGIC) + 8
    head = json.loads(data[start : start + n])
    change(head)
    text = json.dumps(head).encode()
    body = MAGIC + struct.pack("<Q", len(text)) + text + data[start + n :]
    entry.write_bytes(body + hashlib.sha256(body).digest())


@pytest.mark.parametrize(
    "change",
    [
        lambda h: h["summary"].update(new_field=1),
        lambda h: h["summary"].pop("duration_s"),
        lambda h: h["summary"].update(teams=[1, 2]),
        lambda h: h["summary"].update(duration_s="long"),
        lambda h: h["summary"].update(sha256="0" * 64),
        lambda h: h["summary"].update(field_geometry={"field_length": "long"}),
        lambda h: h["summary"].update(field_geometry=[9000]),
        lambda h: h["summary"]["field_geometry"].update(field_length=True),
        lambda h: h["summary"]["field_geometry"].update(field_width=1e300),
        lambda h: h["summary"]["field_geometry"].update(goal_width=float("inf")),
        lambda h: h["summary"]["field_geometry"].update(not_a_field=3),
        lambda h: h.update(reader_warnings=99),
        lambda h: h.update(period_s=-1.0),
    ],
)
def test_an_entry_from_another_version_is_not_trusted(tmp_path, game, change):
    # a valid checksum over another header is a damaged entry, not a crash
    cache = SampleCache(tmp_path / "c")
    raster = Scenario.from_preset("f180-2006").raster
    o = OccupancyOptions(source="vision")
    good = run(read_log_steps(game["sim"], raster, o, cache=cache))
    (entry,) = _entries(cache)
    _forge(entry, change)
    again = run(read_log_steps(game["sim"], raster, o, cache=cache))
    np.testing.assert_array_equal(again.counts, good.counts)
    assert any("not used" in w for w in again.summary.warnings)
    third = run(read_log_steps(game["sim"], raster, o, cache=cache))
    assert third.summary == good.summary and cache.hits == 1


def test_a_hit_names_the_file_that_was_asked_for(tmp_path, game):
    # the same bytes under another name are reported with that name
    cache = SampleCache(tmp_path / "c")
    damaged = tmp_path / "first.log"
    data = game["sim"].read_bytes()
    damaged.write_bytes(data[: len(data) - 40])  # truncated: a warning with the name
    raster = Scenario.from_preset("f180-2006").raster
    o = OccupancyOptions(source="vision")
    first = run(read_log_steps(damaged, raster, o, cache=cache))
    other = tmp_path / "second.log"
    other.write_bytes(damaged.read_bytes())
    second = run(read_log_steps(other, raster, o, cache=cache))
    assert cache.hits == 1
    assert any(w.startswith(f"{damaged}: ") and "are left" in w for w in first.summary.warnings)
    assert any(w.startswith(f"{other}: ") and "are left" in w for w in second.summary.warnings)
    assert not any(str(damaged) in w for w in second.summary.warnings)
    assert second.summary.path == str(other)


@pytest.mark.parametrize("value", ["inf", "1e400", "garbage", "nan"])
def test_a_bound_that_is_not_a_number_is_an_error(monkeypatch, tmp_path, value, game):
    monkeypatch.setenv("CAMPLAN_CACHE_MAX_MB", value)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    code, _, err = _cli("logs", "info", str(game["sim"]), "--quiet")
    assert code == 2 and "CAMPLAN_CACHE_MAX_MB" in err and "Traceback" not in err


def test_a_log_read_before_is_not_hashed_again_while_it_is_unchanged(tmp_path, game, monkeypatch):
    """A second build does not hash the log again: its sha256 is kept with the file's
    identity (device, inode, size, mtime, ctime)."""
    import hashlib

    log = tmp_path / "log.log"
    log.write_bytes(game["sim"].read_bytes())
    cache = SampleCache(tmp_path / "c")
    hashed: list = []
    real = SampleCache.file_sha256

    def counting(path):
        hashed.append(str(path))
        return real(path)

    monkeypatch.setattr(SampleCache, "file_sha256", staticmethod(counting))
    o = OccupancyOptions(source="vision")
    first = run(sample_log_steps(log, o, cache=cache))
    assert hashed == [str(log)]  # once, before the read (not again while reading)
    assert first.summary["sha256"] == hashlib.sha256(log.read_bytes()).hexdigest()
    assert cache.known_sha256(log) == first.summary["sha256"]
    again = run(sample_log_steps(log, o, cache=cache))
    assert hashed == [str(log)] and cache.hits == 1  # the kept sha256: no second hash
    assert again.summary == first.summary
    # the same bytes changed in place, its modification time put back: the change time
    # moved, so the file is hashed again and read again
    st = os.stat(log)
    data = bytearray(log.read_bytes())
    data[-3] ^= 0xFF
    log.write_bytes(bytes(data))
    os.utime(log, ns=(st.st_atime_ns, st.st_mtime_ns))
    assert os.stat(log).st_size == st.st_size and os.stat(log).st_mtime_ns == st.st_mtime_ns
    assert cache.known_sha256(log) is None
    changed = run(sample_log_steps(log, o, cache=cache))
    assert hashed == [str(log)] * 2 and cache.misses == 2
    assert changed.summary["sha256"] == hashlib.sha256(bytes(data)).hexdigest()
    # a damaged record of the hash is not trusted
    memo = next((tmp_path / "c" / "hashes").glob("*.json"))
    for junk in (b"[1, 2]", b"{", b'{"file": 1}', b"\xff" * 10):
        memo.write_bytes(junk)
        assert cache.known_sha256(log) is None


def _binned_by_hand(samples, raster, opts):
    """The counts and the counted / outside totals of :func:`bin_samples`, point by point
    from its docstring's rules (the reference for its arrays)."""
    counts = np.zeros(raster.shape)
    counted = outside = 0
    referee = any(s[0] for s in samples.states)
    team = opts.team
    k = 0
    for g in range(samples.group_state.size):
        seen, running, yellow, blue, blue_right = samples.states[samples.group_state[g]]
        colour, n = int(samples.group_colour[g]), int(samples.group_n[g])
        points, k = samples.xy[k : k + n], k + n
        if seen and opts.running_only and not running:
            continue
        tc = {"yellow": 0, "blue": 1, "all": -1}.get(
            team.lower(), 0 if yellow == team else 1 if blue == team else -1
        )
        if tc >= 0 and colour != tc or tc < 0 and team.lower() != "all":
            continue
        flip = opts.mirror and blue_right is not None and bool(blue_right) == (colour == 1)
        for x, y in points:
            if not (np.isfinite(x) and np.isfinite(y)):
                outside += seen or not referee
                continue
            if flip:
                x, y = -x, -y
            i = int(np.floor((x - raster.x[0]) * (1.0 / raster.step) + 0.5))
            j = int(np.floor((y - raster.y[0]) * (1.0 / raster.step) + 0.5))
            inside = 0 <= i < raster.nx and 0 <= j < raster.ny
            if seen or not referee:
                counted += inside
                outside += not inside
                if inside:
                    counts[i, j] += 1
    return counts, counted, outside


@pytest.mark.parametrize(
    "opts",
    [
        OccupancyOptions(source="vision"),
        OccupancyOptions(source="vision", team="blue", mirror=True),
        OccupancyOptions(source="vision", team="Beta", mirror=True, running_only=False),
        OccupancyOptions(source="vision", team="yellow", running_only=False),
    ],
)
@pytest.mark.parametrize("referee", [True, False])
def test_binning_equals_the_samples_counted_one_by_one(game, opts, referee):
    """More groups than one chunk of the binning, points outside the raster, on its edges,
    NaN and inf, every kind of game state: the counts and the totals are those counted
    point by point."""
    import dataclasses

    from camplan.core.logs.binning import bin_samples

    base = run(sample_log_steps(game["swap"], OccupancyOptions(source="vision")))
    raster = Scenario.from_preset("ssl-div-b").raster
    rng = np.random.default_rng(7)
    states = [
        [seen, running, yellow, blue, side]
        for seen in (True, False)
        if seen or not referee  # fmt: skip
        for running in (True, False)
        for yellow, blue in (("Alpha", "Beta"), ("Beta", "Alpha"), (None, None))
        for side in (True, False, None)
    ]
    if not referee:  # a log without referee messages: no state is seen
        states = [[False, False, None, None, None]]
    groups = 20_000  # more than one chunk (16 384 groups)
    gn = rng.integers(1, 5, groups)
    xy = rng.uniform(-1.3, 1.3, (int(gn.sum()), 2)) * [raster.x[-1], raster.y[-1]]
    edges = rng.random(len(xy)) < 0.05  # on the raster's outer edges and cell borders
    xy[edges, 0] = raster.x[0] + raster.step * (rng.integers(-2, raster.nx + 2, edges.sum()) - 0.5)
    bad = rng.choice(len(xy), 300, replace=False)
    xy[bad[:100], 0] = np.nan
    xy[bad[100:200], 1] = np.inf
    xy[bad[200:], 0] = -np.inf
    samples = dataclasses.replace(
        base,
        states=states,
        group_state=rng.integers(0, len(states), groups),
        group_colour=rng.integers(0, 2, groups),
        group_n=gn,
        xy=xy,
        summary={**base.summary, "referee": referee},
    )
    assert samples.check() is None
    occ = bin_samples(samples, raster, opts)
    counts, counted, outside = _binned_by_hand(samples, raster, opts)
    if referee or opts.team != "Beta":  # without referee messages no team has a name
        assert counted > 1000 and outside > 100
    np.testing.assert_array_equal(occ.counts, counts)
    assert occ.summary.samples.get("counted", 0) == counted
    assert occ.summary.samples.get("outside the raster area", 0) == outside


def test_a_build_from_the_cache_loads_neither_protobuf_nor_numba(tmp_path, game):
    """A second build (another team) reads only the cache entry: protobuf's modules and
    numba's kernels are start-up a cached build does not need. It gives the same file as a
    build that reads the log."""
    import json
    import subprocess
    import sys

    env = {**os.environ, "XDG_CACHE_HOME": str(tmp_path / "cache")}

    def build(out, *extra):
        argv = ["distribution", str(game["sim"]), "--preset", "f180-2006", "--out", str(out),
                "--quiet", *extra]  # fmt: skip
        code = (
            "import json, sys\nfrom camplan.core.cli import main\n"
            f"rc = main({argv!r})\n"
            "print(json.dumps([rc, sorted(m for m in sys.modules\n"
            "                  if m.startswith(('google.protobuf', 'numba')))]))\n"
        )
        done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                              text=True, check=True, timeout=300)  # fmt: skip
        return json.loads(done.stdout.splitlines()[-1])

    rc, first = build(tmp_path / "all.npz")  # reads the log and fills the cache
    assert rc == 0 and "google.protobuf" in first
    rc, second = build(tmp_path / "yellow.npz", "--team", "yellow")
    assert rc == 0 and second == []
    assert main(["distribution", str(game["sim"]), "--preset", "f180-2006", "--out",
                 str(tmp_path / "fresh.npz"), "--quiet", "--no-cache", "--team", "yellow"],
                stdout=io.StringIO(), stderr=io.StringIO()) == 0  # fmt: skip
    cached, fresh = (Distribution.load(tmp_path / n) for n in ("yellow.npz", "fresh.npz"))
    np.testing.assert_array_equal(cached.counts, fresh.counts)
    np.testing.assert_array_equal(cached.p, fresh.p)
    assert cached.sha256 == fresh.sha256 and cached.meta["warnings"] == fresh.meta["warnings"]


def test_the_cache_knows_every_number_of_a_field_size_by_its_protobuf_type():
    """The cache checks a summary's field geometry against these sets: they must be the
    message's own fields (all but the lines and arcs), each of its type."""
    from google.protobuf.descriptor import FieldDescriptor as F

    from camplan.core.logs.samplecache import GEOMETRY_FLAGS, GEOMETRY_FLOATS, GEOMETRY_INTS
    from camplan.resources.ssl_vision_pb2 import SSL_GeometryFieldSize

    by_type: dict = {}
    for f in SSL_GeometryFieldSize.DESCRIPTOR.fields:
        if f.name not in ("field_lines", "field_arcs"):
            by_type.setdefault(f.type, set()).add(f.name)
    assert by_type == {F.TYPE_INT32: GEOMETRY_INTS, F.TYPE_FLOAT: GEOMETRY_FLOATS,
                       F.TYPE_BOOL: GEOMETRY_FLAGS}  # fmt: skip


def test_a_kept_sha256_that_is_not_the_files_own_is_not_trusted(tmp_path, game):
    """The sha256 kept for a file (its record in ``hashes/``) pointing at another log's
    samples, a damaged record: the entry's size is not the file's, so the file is hashed
    again and its own samples are used, with a warning; the other log's samples never
    stand for this file's."""
    import json

    cache = SampleCache(tmp_path / "c")
    raster = Scenario.from_preset("f180-2006").raster
    o = OccupancyOptions(source="vision")
    own = run(read_log_steps(game["sim"], raster, o, cache=cache))
    longer = SimGame(duration_s=7.0, seed=2).write(tmp_path / "longer.log")
    other = run(read_log_steps(longer, raster, o, cache=cache))
    assert own.summary.bytes != other.summary.bytes
    memo = cache._memo_path(game["sim"])
    record = json.loads(memo.read_text())
    record["sha256"] = other.summary.sha256  # the same file, another log's sha256
    memo.write_text(json.dumps(record))
    again = run(read_log_steps(game["sim"], raster, o, cache=cache))
    np.testing.assert_array_equal(again.counts, own.counts)
    assert again.summary.sha256 == own.summary.sha256 and cache.misses == 2  # not read again
    assert again.summary.warnings[-1] == (
        f"{game['sim']}: the sample cache's record of this file's sha256 did not match the "
        "file (another size): hashed again"
    )


def test_the_sample_cache_keeps_what_it_read_in_memory_as_copies(tmp_path, game):
    cache = SampleCache(tmp_path / "c")
    opts = OccupancyOptions(source="vision")
    first = run(sample_log_steps(game["sim"], opts, cache=cache))
    entry = next((tmp_path / "c").glob(f"*{SUFFIX}"))
    a = cache.get(first.summary["sha256"], {"source": "vision", "rate_hz": 10.0,
                                            "staleness_s": opts.staleness_s})  # fmt: skip
    assert a is not None
    a.summary["warnings"].append("changed by its user")
    a.summary["path"] = "elsewhere"
    b = run(sample_log_steps(game["sim"], opts, cache=cache))
    assert b.summary == first.summary and b.summary["path"] == str(game["sim"])
    np.testing.assert_array_equal(b.xy, first.xy)
    entry.write_bytes(entry.read_bytes()[:-1])  # damaged on disk: read and checked again
    c = run(sample_log_steps(game["sim"], opts, cache=cache))
    assert any("not used" in w for w in c.summary["warnings"])
    np.testing.assert_array_equal(c.xy, first.xy)


def test_a_log_written_a_moment_ago_is_not_known_by_its_identity(tmp_path, game, monkeypatch):
    """On a file system whose clock ticks in seconds (ext2, HFS+, FAT) a file rewritten
    within the tick keeps its identity: its sha256 is not kept by it until SETTLE_NS
    has passed."""
    import time

    import camplan.core.system as camplan_io

    monkeypatch.setattr(camplan_io, "SETTLE_NS", 3 * 10**9)
    log = tmp_path / "new.log"
    log.write_bytes(game["sim"].read_bytes())
    cache = SampleCache(tmp_path / "c")
    ident = cache.identity(log)
    cache.remember_sha256(log, "a" * 64, ident)
    assert cache.known_sha256(log) is None  # written a moment ago: not kept
    real = time.time_ns
    monkeypatch.setattr(time, "time_ns", lambda: real() + 4 * 10**9)  # 4 s later
    cache.remember_sha256(log, "a" * 64, ident)
    assert cache.known_sha256(log) == "a" * 64
    log.write_bytes(game["sim"].read_bytes() + b"\0")  # written to: its identity moves
    assert cache.known_sha256(log) is None


def test_temporary_files_a_killed_process_left_are_removed(tmp_path):
    samples = SampleCache(tmp_path / "s")
    samples.root.mkdir()
    left = samples.root / ".entry.x.tmp"  # (as versions before named them)
    now = samples.root / f".abc{SUFFIX}.x.tmp"
    fresh = samples.root / f".def{SUFFIX}.y.tmp"
    for p in (left, now, fresh):
        p.write_bytes(b"half an entry")
    for p in (left, now):
        os.utime(p, ns=(1, 1))
    samples.evict()
    assert not left.exists() and not now.exists() and fresh.exists()  # a write under way


def test_the_builds_versions_before_kept_are_removed(tmp_path, game, monkeypatch):
    """Versions of camplan before kept whole builds beside the samples (builds/); none are
    made now, and the folder goes when the sample cache is next tidied."""
    home = tmp_path / "home"
    monkeypatch.setenv("XDG_CACHE_HOME", str(home))
    old = home / "camplan" / "builds"
    old.mkdir(parents=True)
    (old / "abc.build").write_bytes(b"an old record")
    code, _, err = _cli("distribution", str(game["sim"]), "--preset", "f180-2006", "--source",
                        "vision", "--out", str(tmp_path / "d.npz"))  # fmt: skip
    assert code == 0, err
    assert not old.exists()
    assert list((home / "camplan" / "samples").glob(f"*{SUFFIX}"))
