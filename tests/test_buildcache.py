"""The builds ``camplan distribution`` keeps: the same build again is served from its
record (the file the build wrote, what it printed), without numpy or the logs; any
change of an input, an option or camplan's code makes the build again; a damaged record
is never served."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from camplan.core import Scenario
from camplan.core.cli import build_parser
from camplan.core.logs import buildcache
from camplan.core.logs.buildcache import SUFFIX, BuildCache, build_key, code_fingerprint
from camplan.core.logs.options import OccupancyOptions
from camplan.core.logs.samplecache import SUFFIX as SAMPLES_SUFFIX
from camplan.core.logs.samplecache import SampleCache
from camplan.core.logs.sampling import sample_log_steps
from camplan.core.model.distribution import Distribution
from camplan.core.solver import run as drive
from tests.simgame import SimGame
from tests.test_cli import run

KEPT = "(the distribution kept from an earlier build: its inputs have not changed)"


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    d = tmp_path_factory.mktemp("builds")
    return SimGame().write(d / "sim.log"), SimGame(colour_swap=True, seed=1).write(d / "swap.log")


@pytest.fixture
def cache_home(tmp_path, monkeypatch):
    home = tmp_path / "cache"
    monkeypatch.setenv("XDG_CACHE_HOME", str(home))
    return home


def _records(home):
    return sorted((home / "camplan" / "builds").glob(f"*{SUFFIX}"))


def _build(tmp_path, name, *argv):
    out = tmp_path / name
    code, stdout, stderr = run("distribution", *map(str, argv), "--out", str(out))
    assert code == 0, stderr
    return out.read_bytes(), stdout, stderr


def _key(*argv):
    """The key of ``camplan distribution ARGV``'s build."""
    args = build_parser("distribution").parse_args(
        ["distribution", *map(str, argv), "--out", "x.npz"]
    )
    return build_key(args)


def _fresh(tmp_path, name, *argv):
    return _build(tmp_path, name, *argv, "--no-cache")


def _plain(stderr):
    """stderr without the lines that say where the samples came from."""
    return [line for line in stderr.splitlines() if not line.startswith("read ")]


@pytest.mark.parametrize("json_out", [False, True])
def test_the_same_build_again_is_served_as_the_build_made_it(tmp_path, logs, cache_home,
                                                             json_out):  # fmt: skip
    argv = [*logs, "--preset", "ssl-div-a", "--team", "Beta", "--mirror"]
    argv += ["--json"] if json_out else []
    first = _build(tmp_path, "a.npz", *argv)
    assert len(_records(cache_home)) == 4  # Beta, and all, yellow and blue beside it
    served = _build(tmp_path, "b.npz", *argv)
    fresh = _fresh(tmp_path, "c.npz", *argv)
    assert served[0] == first[0] == fresh[0]  # the same bytes
    assert served[1].replace("b.npz", "c.npz") == fresh[1]
    assert _plain(served[2]) == _plain(fresh[2]) == _plain(first[2])
    assert len(_plain(fresh[2])) == 3 and "differs from preset ssl-div-a" in fresh[2]
    assert "the distribution holds only team Beta's robots" in fresh[2]  # said, and kept
    assert served[2].splitlines()[:2] == [f"read {logs[0]}: 886 messages {KEPT}",
                                          f"read {logs[1]}: 886 messages {KEPT}"]  # fmt: skip
    assert KEPT not in first[2] and KEPT not in fresh[2]
    d = Distribution.load(tmp_path / "b.npz")
    assert d.meta["team"] == "Beta" and d.meta["options"]["mirror"] is True


@pytest.mark.parametrize("team", ["all", "yellow", "blue"])
def test_the_other_colours_are_kept_beside_a_build(tmp_path, logs, cache_home, team):
    argv = [logs[1], "--preset", "f180-2006", "--source", "vision"]
    _build(tmp_path, "first.npz", *argv, "--team", "Beta", "--json")
    served = _build(tmp_path, "s.npz", *argv, "--team", team, "--json")
    fresh = _fresh(tmp_path, "f.npz", *argv, "--team", team, "--json")
    assert KEPT in served[2]
    assert served[0] == fresh[0]
    assert json.loads(served[1]) == {**json.loads(fresh[1]), "out": str(tmp_path / "s.npz")}
    truth = SimGame(colour_swap=True, seed=1).expected_counts(
        Scenario.from_preset("f180-2006").raster, source="vision", team=team
    )
    np.testing.assert_array_equal(Distribution.load(tmp_path / "s.npz").counts, truth)
    assert truth.sum() == json.loads(fresh[1])["samples"] > 0


def test_a_served_build_imports_neither_numpy_nor_the_commands(tmp_path, logs, cache_home):
    out = tmp_path / "d.npz"
    argv = ["distribution", str(logs[0]), "--out", str(out), "--team", "blue"]
    code = (
        "import sys; import camplan.core._io as io; io.SETTLE_NS = 0; "
        "from camplan.core.cli import main; rc = main(sys.argv[1:]); "
        "print(rc, sorted(m for m in ('numpy', 'camplan.core.cli.commands', "
        "'camplan.core.logs.reader') if m in sys.modules))"
    )

    def child():
        env = {**os.environ, "XDG_CACHE_HOME": str(cache_home)}
        done = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True,
                              text=True, env=env, timeout=300)  # fmt: skip
        assert done.returncode == 0, done.stderr
        return done

    made = child()
    assert "numpy" in made.stdout and KEPT not in made.stderr
    out.unlink()
    served = child()
    assert served.stdout.splitlines()[-1] == "0 []"
    assert KEPT in served.stderr
    fresh = _fresh(tmp_path, "f.npz", logs[0], "--team", "blue")
    assert out.read_bytes() == fresh[0]


@pytest.mark.parametrize(
    "change",
    [
        ["--mirror"],
        ["--grid-step", "100"],
        ["--set", "length=4000"],
        ["--sigma", "200"],
        ["--all-time"],
        ["--rate", "5"],
        ["--source", "vision"],
        ["--preset", "ssl-div-b"],
    ],
)
def test_another_option_makes_the_build_again(tmp_path, logs, cache_home, change):
    _build(tmp_path, "a.npz", logs[0])
    other = _build(tmp_path, "b.npz", logs[0], *change)
    assert KEPT not in other[2]
    assert other[0] == _fresh(tmp_path, "c.npz", logs[0], *change)[0]
    assert KEPT in _build(tmp_path, "d.npz", logs[0], *change)[2]  # and kept in its turn


def test_where_the_output_goes_and_how_it_is_printed_are_not_the_build(tmp_path, logs,
                                                                       cache_home):  # fmt: skip
    _build(tmp_path, "a.npz", logs[0])
    for extra in (["--json"], ["--quiet"], ["--jobs", "1"], ["--jobs", "3", "--json"]):
        got = _build(tmp_path, "b.npz", logs[0], *extra)
        assert KEPT in got[2] or "--quiet" in extra
        assert got[0] == (tmp_path / "a.npz").read_bytes()
    code, _, err = run("distribution", str(logs[0]), "--out", str(tmp_path / "e.npz"),
                       "--jobs", "0")  # fmt: skip
    assert code == 2 and "jobs" in err  # checked as a build checks it, served or not
    assert not (tmp_path / "e.npz").exists()


def test_a_log_written_to_makes_the_build_again(tmp_path, logs, cache_home):
    log = tmp_path / "copy.log"
    log.write_bytes(logs[0].read_bytes())
    first = _build(tmp_path, "a.npz", log)
    data = logs[1].read_bytes()  # another game, in the same file
    log.write_bytes(data)
    again = _build(tmp_path, "b.npz", log)
    assert KEPT not in again[2]
    assert again[0] == _fresh(tmp_path, "c.npz", log)[0] != first[0]
    os.utime(log)  # touched, not changed: its identity moves, its samples are the same
    touched = _build(tmp_path, "d.npz", log)
    assert KEPT not in touched[2] and touched[0] == again[0]


def test_the_same_log_under_another_name_is_another_build(tmp_path, logs, cache_home):
    _build(tmp_path, "a.npz", logs[0])
    link = tmp_path / "link.log"
    link.symlink_to(logs[0])
    other = _build(tmp_path, "b.npz", link)
    assert KEPT not in other[2]  # the name is in the distribution's notes
    assert Distribution.load(tmp_path / "b.npz").meta["sources"][0]["path"] == str(link)


def test_a_log_changed_while_it_is_built_is_not_kept(tmp_path, logs, cache_home, monkeypatch):
    from camplan.core.cli import commands

    log = tmp_path / "busy.log"
    log.write_bytes(logs[0].read_bytes())
    real = commands._build_distribution

    def touching(*a, **k):
        got = real(*a, **k)
        os.utime(log, ns=(1, 1))  # written meanwhile (its times moved)
        return got

    monkeypatch.setattr(commands, "_build_distribution", touching)
    _build(tmp_path, "a.npz", log)
    assert _records(cache_home) == []


def test_camplans_code_is_part_of_the_key(tmp_path, logs, cache_home, monkeypatch):
    _build(tmp_path, "a.npz", logs[0])
    monkeypatch.setattr(buildcache, "code_fingerprint", lambda *roots: "another camplan")
    assert KEPT not in _build(tmp_path, "b.npz", logs[0])[2]
    assert KEPT in _build(tmp_path, "c.npz", logs[0])[2]


def test_the_code_fingerprint_follows_every_module(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub" / "__pycache__").mkdir(parents=True)
    (pkg / "a.py").write_text("x = 1\n")
    (pkg / "sub" / "b.py").write_text("y = 2\n")
    first = code_fingerprint(pkg)
    assert code_fingerprint(pkg) == first
    (pkg / "sub" / "__pycache__" / "b.cpython-311.pyc").write_bytes(b"compiled")
    (pkg / "notes.txt").write_text("not a module")
    assert code_fingerprint(pkg) == first
    (pkg / "sub" / "b.py").write_text("y = 3\n")  # the same size, another time
    os.utime(pkg / "sub" / "b.py", ns=(10**18, 10**18))
    second = code_fingerprint(pkg)
    assert second != first
    (pkg / "c.py").write_text("")
    assert code_fingerprint(pkg) != second
    other = tmp_path / "other"
    other.mkdir()
    (other / "m_pb2.py").write_text("z = 1\n")
    both = code_fingerprint(pkg, other)
    (other / "m_pb2.py").write_text("z = 22\n")  # a second folder counts too
    assert code_fingerprint(pkg, other) != both
    assert code_fingerprint() == code_fingerprint() != first  # camplan's own


@pytest.mark.parametrize(
    "damage",
    [
        lambda b: b[:-1],
        lambda b: b[: len(b) // 2],
        lambda b: b[:100] + bytes([b[100] ^ 1]) + b[101:],
        lambda b: b"",
        lambda b: b.replace(b"CAMPLAN-BUILD", b"CAMPLAN-BUILX", 1),
    ],
)
def test_a_damaged_record_is_removed_and_the_build_made(tmp_path, logs, cache_home, damage):
    first = _build(tmp_path, "a.npz", logs[0], "--team", "yellow", "--no-cache")
    _build(tmp_path, "a.npz", logs[0], "--team", "yellow")
    record = BuildCache().record_path(_key(logs[0], "--team", "yellow"))
    record.write_bytes(damage(record.read_bytes()))
    again = _build(tmp_path, "b.npz", logs[0], "--team", "yellow")
    assert KEPT not in again[2] and again[0] == first[0]
    assert KEPT in _build(tmp_path, "c.npz", logs[0], "--team", "yellow")[2]  # kept anew


def test_a_record_of_another_key_under_this_name_is_not_served(tmp_path, logs, cache_home):
    _build(tmp_path, "a.npz", logs[0], "--team", "yellow")
    _build(tmp_path, "b.npz", logs[0], "--team", "blue")  # served: the colours are kept
    records = BuildCache()
    blue, yellow = _key(logs[0], "--team", "blue"), _key(logs[0], "--team", "yellow")
    records.record_path(yellow).replace(records.record_path(blue))  # the yellow one, renamed
    got = _build(tmp_path, "c.npz", logs[0], "--team", "blue")
    assert KEPT not in got[2]
    assert Distribution.load(tmp_path / "c.npz").meta["team"] == "blue"


@pytest.mark.parametrize("extra", [["--no-cache"], ["--png", "p.png"], ["--csv", "g.csv"]])
def test_builds_with_other_outputs_or_no_cache_are_not_kept(tmp_path, logs, cache_home, extra):
    extra = [str(tmp_path / e) if e.endswith((".png", ".csv")) else e for e in extra]
    _build(tmp_path, "a.npz", logs[0], *extra)
    assert _records(cache_home) == []
    assert KEPT not in _build(tmp_path, "b.npz", logs[0], *extra)[2]


def test_every_option_of_the_command_is_keyed_or_said_not_to_change_the_build():
    """An option added to ``camplan distribution`` must be put in KEYED or NOT_KEYED: one
    that is in neither makes every build unkept (never a wrong one served)."""
    args = build_parser("distribution").parse_args(["distribution", "a.log", "--out", "d.npz"])
    names = set(vars(args)) | {"pictures", "build_key"}
    assert names == set(buildcache.KEYED) | set(buildcache.NOT_KEYED)
    args.new_option = 1
    assert build_key(args) is None


def test_a_cache_that_cannot_be_written_never_fails_the_build(tmp_path, logs, monkeypatch):
    blocker = tmp_path / "not-a-folder"
    blocker.write_text("a file where the cache folder would go")
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocker))
    got = _build(tmp_path, "a.npz", logs[0])
    assert got[0] == _fresh(tmp_path, "b.npz", logs[0])[0]


def test_records_are_bounded_least_recently_used_first(tmp_path):
    cache = BuildCache(tmp_path, max_records=3, max_bytes=10**9)
    printed = {"doc": {}, "warnings": [], "read": []}
    keys = [{"n": i} for i in range(5)]
    for i, key in enumerate(keys):
        assert cache.put(key, printed, bytes(100))
        os.utime(cache.record_path(key), ns=(i * 10**9, i * 10**9))
        if i == 2:
            assert cache.get(keys[0]) is not None  # used: now the newest
    assert [cache.get(k) is not None for k in keys] == [True, False, False, True, True]
    small = BuildCache(tmp_path / "b", max_records=100, max_bytes=2500)
    for i, key in enumerate(keys):
        small.put(key, printed, bytes(1000))
        os.utime(small.record_path(key), ns=(i * 10**9, i * 10**9))
    assert [small.get(k) is not None for k in keys] == [False, False, False, True, True]


def test_the_sample_cache_keeps_what_it_read_in_memory_as_copies(tmp_path, logs):
    cache = SampleCache(tmp_path / "c")
    opts = OccupancyOptions(source="vision")
    first = drive(sample_log_steps(logs[0], opts, cache=cache))
    entry = next((tmp_path / "c").glob("*.samples"))
    a = cache.get(first.summary["sha256"], {"source": "vision", "rate_hz": 10.0,
                                            "staleness_s": opts.staleness_s})  # fmt: skip
    assert a is not None
    a.summary["warnings"].append("changed by its user")
    a.summary["path"] = "elsewhere"
    b = drive(sample_log_steps(logs[0], opts, cache=cache))
    assert b.summary == first.summary and b.summary["path"] == str(logs[0])
    np.testing.assert_array_equal(b.xy, first.xy)
    entry.write_bytes(entry.read_bytes()[:-1])  # damaged on disk: read and checked again
    c = drive(sample_log_steps(logs[0], opts, cache=cache))
    assert any("not used" in w for w in c.summary["warnings"])
    np.testing.assert_array_equal(c.xy, first.xy)


def test_an_interrupt_while_the_other_colours_are_kept_ends_the_command_as_done(
    tmp_path, logs, cache_home, monkeypatch
):
    from camplan.core.cli import commands

    real = commands._build_distribution
    calls = []

    def interrupted(*a, **k):
        calls.append(a[1].team)
        if len(calls) == 2:  # the first of the other colours
            raise KeyboardInterrupt
        return real(*a, **k)

    monkeypatch.setattr(commands, "_build_distribution", interrupted)
    got = _build(tmp_path, "a.npz", logs[0], "--team", "blue")  # exit 0, the file written
    assert calls == ["blue", "all"]
    assert got[0] == _fresh(tmp_path, "b.npz", logs[0], "--team", "blue")[0]
    assert len(_records(cache_home)) == 1  # the build asked for; no half-written record
    assert not [p for p in (cache_home / "camplan" / "builds").iterdir() if p.suffix == ".tmp"]


def test_a_build_from_cached_samples_keeps_itself_only(tmp_path, logs, cache_home):
    """The other colours are kept beside a build that read its log (seconds, where they
    add hundredths), not beside one from cached samples (where they would add a third)."""
    _build(tmp_path, "a.npz", logs[0], "--team", "blue")
    assert len(_records(cache_home)) == 3
    mirrored = _build(tmp_path, "b.npz", logs[0], "--team", "blue", "--mirror")
    assert "the samples kept from an earlier read" in mirrored[2]
    assert len(_records(cache_home)) == 4
    assert KEPT in _build(tmp_path, "c.npz", logs[0], "--team", "blue", "--mirror")[2]
    assert KEPT not in _build(tmp_path, "d.npz", logs[0], "--team", "yellow", "--mirror")[2]


def test_what_the_sample_cache_said_of_itself_once_is_not_kept(tmp_path, logs, cache_home):
    """A damaged samples entry is said by the build that finds it (and read again); that
    build is not kept, or every later one would say it again."""
    log = tmp_path / "n.log"
    log.write_bytes(logs[0].read_bytes())
    _build(tmp_path, "a.npz", log, "--mirror", "--quiet")  # the samples, kept
    for record in _records(cache_home):
        record.unlink()
    (entry,) = (cache_home / "camplan" / "samples").glob("*.samples")
    entry.write_bytes(entry.read_bytes()[:-5])
    noted = _build(tmp_path, "b.npz", log)
    assert "not used" in noted[2] and _records(cache_home) == []
    again = _build(tmp_path, "c.npz", log)
    assert "not used" not in again[2] and KEPT not in again[2]
    served = _build(tmp_path, "d.npz", log)
    assert KEPT in served[2] and "not used" not in served[2]
    assert served[0] == again[0] == _fresh(tmp_path, "e.npz", log)[0]


def test_a_build_that_raised_a_python_warning_is_not_kept(tmp_path, logs, cache_home,
                                                          monkeypatch):  # fmt: skip
    import warnings

    from camplan.core.cli import commands

    real = commands._build_distribution
    teams = []

    def warning(*a, **k):
        teams.append(a[1].team)
        if a[1].team in ("blue", "yellow"):  # the build asked for, and one other colour
            warnings.warn(f"a Python warning for {a[1].team}", UserWarning, stacklevel=1)
        return real(*a, **k)

    monkeypatch.setattr(commands, "_build_distribution", warning)
    got = _build(tmp_path, "a.npz", logs[0], "--team", "blue")
    assert "camplan: warning: a Python warning for blue" in got[2]
    assert "for yellow" not in got[2]  # another colour's, not said
    assert teams == ["blue"] and _records(cache_home) == []  # not kept, nor the others
    teams.clear()  # a build that reads the log again (other samples), without a warning
    _build(tmp_path, "c.npz", logs[0], "--team", "all", "--source", "vision")
    assert teams == ["all", "yellow", "blue"]
    kept = [_key(logs[0], "--team", t, "--source", "vision") for t in ("all", "yellow", "blue")]
    assert [BuildCache().record_path(k).exists() for k in kept] == [True, False, False]


def test_an_input_written_a_moment_ago_is_not_kept_by_its_identity(tmp_path, logs, cache_home,
                                                                   monkeypatch):  # fmt: skip
    """On a file system whose clock ticks in seconds (ext2, HFS+, FAT) a file rewritten
    within the tick keeps its identity: nothing is kept by it until SETTLE_NS passed."""
    import time

    import camplan.core._io as io

    monkeypatch.setattr(io, "SETTLE_NS", 3 * 10**9)
    log = tmp_path / "new.log"
    log.write_bytes(logs[0].read_bytes())
    first = _build(tmp_path, "a.npz", log)
    assert _records(cache_home) == []
    assert SampleCache().known_sha256(log) is None  # nor its sha256 by its identity
    real = time.time_ns
    monkeypatch.setattr(time, "time_ns", lambda: real() + 4 * 10**9)  # 4 s later
    later = _build(tmp_path, "b.npz", log)
    assert KEPT not in later[2] and later[0] == first[0]
    assert len(_records(cache_home)) == 1  # from cached samples: itself only
    assert SampleCache().known_sha256(log) is None  # (the samples were not read again)
    assert KEPT in _build(tmp_path, "c.npz", log)[2]


def test_a_served_build_checks_the_sample_cache_bound_as_a_build_does(
    tmp_path, logs, cache_home, monkeypatch
):
    _build(tmp_path, "a.npz", logs[0])
    monkeypatch.setenv("CAMPLAN_CACHE_MAX_MB", "abc")
    code, _, err = run("distribution", str(logs[0]), "--out", str(tmp_path / "b.npz"))
    assert code == 2 and "CAMPLAN_CACHE_MAX_MB" in err and not (tmp_path / "b.npz").exists()
    code, _, err = run("distribution", str(logs[0]), "--out", str(tmp_path / "b.npz"),
                       "--no-cache")  # fmt: skip
    # a variable camplan reads is checked as a flag is, whether this run needs it or not
    assert code == 2 and err.startswith("camplan: error: CAMPLAN_CACHE_MAX_MB: must be")
    monkeypatch.setenv("CAMPLAN_CACHE_MAX_MB", "0")
    code, _, err = run("distribution", str(logs[0]), "--out", str(tmp_path / "b.npz"),
                       "--no-cache")  # fmt: skip
    assert code == 0, err


def test_an_output_where_a_record_would_go_stays_the_output(tmp_path, logs, cache_home):
    record = BuildCache().record_path(_key(logs[0], "--team", "yellow"))
    record.parent.mkdir(parents=True)
    _build(tmp_path, "a.npz", logs[0], "--team", "blue")  # yellow's kept beside it
    record.unlink()
    code, _, err = run("distribution", str(logs[0]), "--team", "yellow", "--out", str(record))
    assert code == 0, err
    assert Distribution.load(record).meta["team"] == "yellow"  # the .npz, not a record


def test_temporary_files_a_killed_process_left_are_removed(tmp_path):
    cache = BuildCache(tmp_path)
    old = tmp_path / f".abc{SUFFIX}.123.tmp"
    new = tmp_path / f".def{SUFFIX}.456.tmp"
    for p in (old, new):
        p.write_bytes(b"half a record")
    os.utime(old, ns=(1, 1))
    cache.put({"k": 1}, {"doc": {}, "warnings": [], "read": []}, b"npz")
    assert not old.exists() and new.exists()  # a write under way is left
    samples = SampleCache(tmp_path / "s")
    samples.root.mkdir()
    left = samples.root / ".entry.x.tmp"  # (as versions before named them)
    now = samples.root / f".abc{SAMPLES_SUFFIX}.x.tmp"
    for p in (left, now):
        p.write_bytes(b"half an entry")
        os.utime(p, ns=(1, 1))
    samples.evict()
    assert not left.exists() and not now.exists()
