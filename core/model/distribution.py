"""Robot distributions P_R on the model's raster (Eq. 1).

A distribution is a grid of probabilities, one per raster cell centre, with
shape ``(len(x_mm), len(y_mm))`` summing to 1. It is stored as ``.npz`` with
the keys ``x_mm``, ``y_mm``, ``p``, ``counts`` and ``meta`` (a JSON string).
"""

from __future__ import annotations

import hashlib
import io
import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from camplan.core.errors import CamplanWarning, FileFormatError, ParameterError
from camplan.core.model.parameters import Raster
from camplan.core.system import atomic_write_bytes, input_kind_problem


def normalise(p, where: str = "distribution") -> np.ndarray:
    """Check that ``p`` is finite, non-negative with positive sum; return it summing to 1."""
    p = np.array(p, dtype=np.float64)
    if p.ndim != 2:
        raise ParameterError(where, f"must be a 2-D grid, got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        i = np.argwhere(~np.isfinite(p))[0]
        raise ParameterError(where, f"has a non-finite value at index {tuple(int(k) for k in i)}")
    if np.any(p < 0):
        i = np.argwhere(p < 0)[0]
        raise ParameterError(where, f"has a negative value at index {tuple(int(k) for k in i)}")
    with np.errstate(over="ignore"):
        total = p.sum()
    if not np.isfinite(total):
        raise ParameterError(
            where,
            f"its values are too large to add up (the largest is {float(p.max()):.3g}; the sum "
            "overflows): scale them down",
        )
    if not total > 0:
        raise ParameterError(where, "sums to zero: no robot position has any weight")
    # A grid that already sums to 1 is kept bit for bit, so that saving and reading it
    # again gives the same sha256 (a plan refers to its distribution by that).
    return p if abs(total - 1.0) <= 1e-12 else p / total


def grid_sha256(p: np.ndarray) -> str:
    """sha256 of the grid's shape and float64 values (C order)."""
    p = np.ascontiguousarray(p, dtype="<f8")
    h = hashlib.sha256()
    h.update(f"{p.shape[0]}x{p.shape[1]}:".encode())
    h.update(p.tobytes())
    return h.hexdigest()


@dataclass(frozen=True)
class Distribution:
    """Probability of a robot standing at each raster cell centre.

    Attributes
    ----------
    x_mm, y_mm : ndarray
        Cell centres along x and y.
    p : ndarray, shape (len(x_mm), len(y_mm))
        Probabilities summing to 1.
    counts : ndarray or None
        Raw sample counts behind ``p`` (same shape), when it came from data.
    source : str
        Where it came from: ``"uniform"``, a file path, or a description.
    meta : dict
        Anything else worth keeping (sources with sha256, options, summary).
    """

    x_mm: np.ndarray
    y_mm: np.ndarray
    p: np.ndarray
    counts: np.ndarray | None = None
    source: str = "uniform"
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        x = np.asarray(self.x_mm, dtype=np.float64)
        y = np.asarray(self.y_mm, dtype=np.float64)
        p = normalise(self.p, f"distribution {self.source!r}")
        if p.shape != (x.size, y.size):
            raise ParameterError(
                "distribution",
                f"p has shape {p.shape}, expected (len(x_mm), len(y_mm)) = ({x.size}, {y.size})",
            )
        if x.ndim != 1 or y.ndim != 1:
            raise ParameterError(
                "distribution", f"x_mm and y_mm must be 1-D, got shapes {x.shape} and {y.shape}"
            )
        if self.counts is not None:
            c = np.asarray(self.counts, dtype=np.float64)
            if c.shape != p.shape:
                raise ParameterError(
                    "distribution", f"counts has shape {c.shape}, expected p's {p.shape}"
                )
            if not np.all(np.isfinite(c)) or np.any(c < 0):
                raise ParameterError("distribution", "counts must be finite and non-negative")
            object.__setattr__(self, "counts", c)
        object.__setattr__(self, "x_mm", x)
        object.__setattr__(self, "y_mm", y)
        object.__setattr__(self, "p", p)
        for a in (x, y, p):
            a.setflags(write=False)

    @property
    def raster(self) -> Raster:
        return Raster.from_axes(self.x_mm, self.y_mm, where=f"distribution {self.source!r}")

    @property
    def sha256(self) -> str:
        return grid_sha256(self.p)

    @classmethod
    def uniform(cls, raster: Raster) -> Distribution:
        return cls(raster.x, raster.y, np.ones(raster.shape), source="uniform")

    def describe(self) -> dict:
        """What a plan file records of its distribution: source, sha256 and shape, and
        for one built from logs whose robots it holds (``team``: the team chosen;
        ``robots_per_team``: the robots of each colour on the field on average at the
        sample times counted)."""
        out: dict = {"source": self.source, "sha256": self.sha256, "shape": list(self.p.shape)}
        team = self.meta.get("team") if isinstance(self.meta, dict) else None
        if isinstance(team, str):
            out["team"] = team
        held = self.robots_per_team
        if held is not None:
            out["robots_per_team"] = held
        return out

    @property
    def robots_record(self) -> dict | None:
        """The robots counted and the sample times they were counted at, per colour, as
        the notes record them ({"yellow": {"robots": .., "times": ..}, "blue": ...}); None
        when not known (uniform, positions from a CSV, a file from before camplan kept
        it, or a record that does not add up)."""
        rec = self.meta.get("robots") if isinstance(self.meta, dict) else None
        if not isinstance(rec, dict) or set(rec) != {"yellow", "blue"}:
            return None
        for c in rec.values():
            if not isinstance(c, dict) or set(c) != {"robots", "times"}:
                return None
            if not all(isinstance(v, int) and not isinstance(v, bool) and v >= 0
                       for v in c.values()):  # fmt: skip
                return None
        return rec

    @property
    def robots_per_team(self) -> dict | None:
        """The robots of each colour on the field on average, at the sample times the
        distribution counts ({"yellow": 10.9, "blue": 0.0}); None when not known."""
        rec = self.robots_record
        if rec is None or not any(c["times"] for c in rec.values()):
            return None
        return {k: round(c["robots"] / max(c["times"], 1), 2) for k, c in rec.items()}

    def fewer_robots_words(self, robots_per_team: int) -> str:
        """ "" for a distribution of both teams' robots; else why it holds fewer than a
        match puts on the field (``robots_per_team`` a side), in words: a plan on it
        guards the ball against some of the robots only, though every robot hides it."""
        team = self.meta.get("team") if isinstance(self.meta, dict) else None
        held = self.robots_per_team
        match = 2 * int(robots_per_team)
        tail = (f", where a match puts {match} on it ({robots_per_team} a side) and every "
                "robot hides the ball: build it with --team all (Team: all) for a "
                "venue")  # fmt: skip
        rec = self.robots_record
        if isinstance(team, str) and team.lower() not in ("all", "yellow", "blue"):
            # a team by name: one team's robots, in whichever colour it played
            counted = list(rec.values()) if rec else []
            times = sum(c["times"] for c in counted)
            n = (f" ({sum(c['robots'] for c in counted) / times:.1f} on the field on "
                 "average)" if times else "")  # fmt: skip
            return f"holds only team {team}'s robots{n}{tail}"
        if held is not None:
            on = {k: v for k, v in held.items() if v > 0}
            if len(on) == 1:
                ((colour, n),) = on.items()
                other = "blue" if colour == "yellow" else "yellow"
                return (f"holds only the {colour} team's robots ({n:.1f} on the field on "
                        f"average; {other}: none){tail}")  # fmt: skip
            total = sum(held.values())
            if total < 0.5 * match:
                return (f"holds {held['yellow']:.1f} yellow and {held['blue']:.1f} blue "
                        f"robots on the field on average, fewer than half{tail}")  # fmt: skip
            return ""
        if isinstance(team, str) and team != "all":
            return f"holds only one team's robots (team {team}){tail}"
        return ""

    def resampled(self, raster: Raster) -> Distribution:
        """This distribution on another raster, by area: each old cell (its centre, one
        step wide) gives each new cell the share of its mass that their squares overlap;
        mass outside the new raster is dropped and the rest normalised. The counts are
        carried over the same way; ``meta["resampled_from"]`` records the old raster."""
        old = self.raster
        wx = _overlap(raster.x, raster.step, self.x_mm, old.step)
        wy = _overlap(raster.y, raster.step, self.y_mm, old.step)
        p = wx @ self.p @ wy.T
        if not p.sum() > 0:
            raise ParameterError(
                "distribution",
                f"{self.source!r} has no mass on the new raster (it lies outside it)",
            )
        counts = None if self.counts is None else wx @ self.counts @ wy.T
        meta = dict(self.meta)
        meta["resampled_from"] = {
            "step": old.step,
            "area": [old.xmin, old.xmax, old.ymin, old.ymax],
            "shape": list(self.p.shape),
            "sha256": self.sha256,
            "kept": float(p.sum()),
        }
        return Distribution(raster.x, raster.y, p, counts, source=self.source, meta=meta)

    @property
    def built_for(self) -> str | None:
        """The name of the field the distribution was built for, as its notes record it
        (a preset's name, or "from log"), or None."""
        fld = self.meta.get("field") if isinstance(self.meta, dict) else None
        name = fld.get("name") if isinstance(fld, dict) else None
        return name if isinstance(name, str) and name else None

    def area_problem(self, area, field_name: str) -> str:
        """Why this distribution cannot be the robot distribution of a plan whose raster
        area (the field and its margins) is ``area`` (xmin, xmax, ymin, ymax), or "": its
        grid must be that area's raster at its own step. (Before, its raster replaced the
        field's without a word, and coverage was checked on it alone: "met" with a goal
        mouth outside it.)"""
        r = self.raster
        x0, x1, y0, y1 = area
        try:
            want = Raster(x0, x1, y0, y1, step=r.step)
        except ParameterError:
            want = None
        if (
            want is not None
            and self.p.shape == want.shape
            and np.allclose(self.x_mm, want.x)
            and np.allclose(self.y_mm, want.y)
        ):
            return ""
        built = self.built_for
        return (
            f"{self.source!r} lies on a raster over x {r.xmin:g}..{r.xmax:g}, y {r.ymin:g}.."
            f"{r.ymax:g} mm"
            + (f" (built for the field {built!r})" if built else "")
            + f"; field {field_name!r} needs x {x0:g}..{x1:g}, y {y0:g}..{y1:g} mm (the field "
            "and its margins): build the distribution for this field, or choose this "
            "distribution's field, or score on a uniform distribution"
        )

    def save(self, path) -> None:
        """Write the ``.npz`` file atomically."""
        atomic_write_bytes(path, self.to_bytes())

    def to_bytes(self) -> bytes:
        """The ``.npz`` file's bytes."""
        buf = io.BytesIO()
        counts = self.counts if self.counts is not None else np.zeros_like(self.p)
        meta = dict(self.meta)
        meta.setdefault("source", self.source)
        arrays = {
            "x_mm": self.x_mm,
            "y_mm": self.y_mm,
            "p": self.p,
            "counts": np.asarray(counts, dtype=np.float64),
            "meta": np.array(_fitted_meta(meta)),
        }
        # what np.savez_compressed writes, at the fastest compression: a third of its
        # time, for a file that is 1.7x its size (tens of kB on the usual rasters)
        # Every member is dated 1980-01-01 (zip's first day), not the time of writing: the
        # same distribution is the same bytes (a build kept and served again is the
        # file the build wrote).
        with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED, compresslevel=1) as zf:
            for name, value in arrays.items():
                info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
                info.compress_type = zipfile.ZIP_DEFLATED
                with zf.open(info, "w", force_zip64=True) as fh:
                    np.lib.format.write_array(fh, np.asanyarray(value), allow_pickle=False)
        return buf.getvalue()

    @classmethod
    def load(cls, path) -> Distribution:
        """Read a ``.npz`` distribution; a bad file raises :class:`FileFormatError`."""
        path = Path(path)
        data = _read_npz(path)
        for key in ("x_mm", "y_mm", "p"):
            if key not in data:
                raise FileFormatError(path, f"missing key {key!r}")
        meta = {}
        if "meta" in data:
            try:
                meta = json.loads(str(data["meta"]))
            except (ValueError, RecursionError) as e:
                raise FileFormatError(path, f"key 'meta' is not JSON camplan reads ({e})") from None
            if not isinstance(meta, dict):
                raise FileFormatError(path, "key 'meta' is not a JSON object")
        try:
            counts = data.get("counts")
            dist = cls(
                data["x_mm"], data["y_mm"], data["p"], counts=counts, source=str(path), meta=meta
            )
            dist.raster  # noqa: B018 - validates that the axes are a regular raster
        except ParameterError as e:
            raise FileFormatError(path, str(e)) from None
        return dist


def _fitted_meta(meta: dict) -> str:
    """``meta`` as the JSON a file holds, within :data:`MAX_META_BYTES` (so that camplan
    reads back every file it writes): when it is longer (the summaries of thousands of
    logs), the longest lists lose their last entries, "left_out" says how many, and a
    :class:`CamplanWarning` says so."""
    text = json.dumps(meta)
    if 4 * len(text) <= MAX_META_BYTES:
        return text
    meta, dropped = dict(meta), []
    for key in ("summary", "warnings", "sources"):
        entries = meta.get(key)
        if not isinstance(entries, list) or not entries:
            continue
        keep = len(entries)
        while keep and 4 * len(json.dumps({**meta, key: entries[:keep], "left_out": ""})) > (
            MAX_META_BYTES - 4096
        ):
            keep //= 2
        meta[key] = entries[:keep]
        dropped.append(f"{len(entries) - keep} of the {len(entries)} entries of {key!r}")
        if 4 * len(json.dumps(meta)) <= MAX_META_BYTES - 4096:
            break
    meta["left_out"] = (
        f"{'; '.join(dropped)} (a file keeps at most {MAX_META_BYTES >> 20} MB of notes)"
    )
    import warnings

    warnings.warn(CamplanWarning(f"the distribution's notes left out {meta['left_out']}"),
                  stacklevel=3)  # fmt: skip
    return json.dumps(meta)


def grid_csv(dist: Distribution) -> str:
    """The grid as CSV, one row per cell: ``x_mm,y_mm,p,count``."""
    counts = dist.counts if dist.counts is not None else np.zeros_like(dist.p)
    lines = ["x_mm,y_mm,p,count"]
    for i, x in enumerate(dist.x_mm):
        for j, y in enumerate(dist.y_mm):
            lines.append(f"{x:g},{y:g},{dist.p[i, j]:.9g},{counts[i, j]:g}")
    return "\n".join(lines) + "\n"


#: What a distribution file may hold: its members, and the most bytes each may take once
#: uncompressed (a 10 mm raster of the largest field is about 3 million cells: 24 MB).
NPZ_MEMBERS = ("x_mm", "y_mm", "p", "counts", "meta")
MAX_NPZ_MEMBER_BYTES = 256 << 20
MAX_META_BYTES = 16 << 20  # (numpy's text takes 4 bytes a character: 4 M characters)
MAX_NPZ_ENTRIES = 64
#: The most bytes the members read may take once uncompressed, all together (checked from
#: the zip's directory before any is inflated).
MAX_NPZ_TOTAL_BYTES = 256 << 20
#: The longest .npy header camplan reads (numpy writes under 200 bytes for ours).
MAX_NPY_HEADER_BYTES = 1 << 16


def _read_npz(path: Path) -> dict:
    """The members of a ``.npz`` distribution that camplan reads, checked before any is
    loaded: a regular file, a zip archive, each member a ``.npy`` array of a plain
    numeric (or, for ``meta``, text) type whose header claims no more than
    :data:`MAX_NPZ_MEMBER_BYTES` and no more bytes than the member holds; the zip's CRC of
    each member read is checked. Other members are not read. Every problem raises
    :class:`FileFormatError` naming the member."""
    problem = input_kind_problem(path)
    if problem:
        raise FileFormatError(path, problem)
    try:
        zf = zipfile.ZipFile(path)
    except FileNotFoundError:
        raise FileFormatError(path, "no such file") from None
    except PermissionError as e:
        raise FileFormatError(path, f"cannot be opened ({e.strerror})") from None
    except NotImplementedError as e:  # "zip file version 9.9": a newer zip than Python reads
        raise FileFormatError(path, f"a zip archive camplan cannot read ({e})") from None
    except (zipfile.BadZipFile, OSError, EOFError, ValueError) as e:
        raise FileFormatError(path, f"not a .npz (zip) archive ({_first_line(e)})") from None
    out: dict = {}
    with zf:
        if len(zf.infolist()) > MAX_NPZ_ENTRIES:
            raise FileFormatError(
                path, f"{len(zf.infolist())} members, more than a distribution's {MAX_NPZ_ENTRIES}"
            )
        for entry in zf.infolist():
            # Each member's local header must agree with the directory (a damaged name
            # would otherwise hide a member); only the header is read, not the data.
            try:
                zf.open(entry).close()
            except Exception as e:
                raise FileFormatError(
                    path, f"member {entry.filename!r} is damaged ({_first_line(e)})"
                ) from None
        infos = {i.filename: i for i in zf.infolist()}
        wanted = [infos[k + ".npy"] for k in NPZ_MEMBERS if k + ".npy" in infos]
        for member in wanted:  # each member's own limit first: the error names it
            key = member.filename[: -len(".npy")]
            limit = MAX_META_BYTES if key == "meta" else MAX_NPZ_MEMBER_BYTES
            if member.file_size > limit + 1024:
                raise FileFormatError(
                    path,
                    f"member {key!r} holds {member.file_size} bytes, over the limit of {limit}",
                )
        total = sum(i.file_size for i in wanted)
        if total > MAX_NPZ_TOTAL_BYTES:
            raise FileFormatError(
                path,
                f"its members would take {total} bytes uncompressed, over the limit of "
                f"{MAX_NPZ_TOTAL_BYTES} for a distribution",
            )
        for key in NPZ_MEMBERS:
            info = infos.get(key + ".npy")
            if info is None:
                continue
            limit = MAX_META_BYTES if key == "meta" else MAX_NPZ_MEMBER_BYTES
            if info.file_size > limit + 1024:
                raise FileFormatError(
                    path, f"member {key!r} holds {info.file_size} bytes, over the limit of {limit}"
                )
            try:
                raw = zf.read(info)  # checks the CRC
            except Exception as e:  # zlib, CRC, encryption, compression kinds: a bad file
                raise FileFormatError(
                    path, f"member {key!r} cannot be read ({_first_line(e)})"
                ) from None
            out[key] = _npy(path, key, raw, limit)
    return out


def _npy(path, key: str, raw: bytes, limit: int):
    """A ``.npy`` member's array, its header checked before the data is touched."""
    from numpy.lib import format as npformat

    fh = io.BytesIO(raw)
    if raw[:6] == b"\x93NUMPY" and len(raw) >= 12:
        size = int.from_bytes(raw[8:10] if raw[6] == 1 else raw[8:12], "little")
        if size > MAX_NPY_HEADER_BYTES:
            raise FileFormatError(
                path,
                f"member {key!r} has a .npy header of {size} bytes, over the "
                f"{MAX_NPY_HEADER_BYTES} camplan reads (not a distribution's array)",
            )
    try:
        version = npformat.read_magic(fh)
        if version == (1, 0):
            shape, fortran, dtype = npformat.read_array_header_1_0(fh)
        elif version in ((2, 0), (3, 0)):
            shape, fortran, dtype = npformat.read_array_header_2_0(fh)
        else:
            raise ValueError(f".npy version {version}")
    except Exception as e:  # a header numpy cannot parse: not an array of ours
        raise FileFormatError(
            path, f"member {key!r} is not a .npy array ({_first_line(e)})"
        ) from None
    text = key == "meta"
    allowed = "U" if text else "biuf"
    if dtype.hasobject or dtype.kind not in allowed:
        raise FileFormatError(
            path, f"member {key!r} has type {dtype}, not {'text' if text else 'numbers'}"
        )
    count = 1
    for d in shape:
        count *= int(d)
    nbytes = count * dtype.itemsize
    left = len(raw) - fh.tell()
    if nbytes > limit or nbytes > left:
        raise FileFormatError(
            path,
            f"member {key!r} claims shape {shape} ({nbytes} bytes) but holds {left}"
            + (f" (limit {limit})" if nbytes > limit else ""),
        )
    arr = np.frombuffer(raw, dtype=dtype, count=count, offset=fh.tell())
    return arr.reshape(shape, order="F" if fortran else "C").copy()


def _overlap(new: np.ndarray, new_step: float, old: np.ndarray, old_step: float) -> np.ndarray:
    """(len(new), len(old)): the share of each old cell (centre ``old``, ``old_step`` wide)
    that lies in each new cell (centre ``new``, ``new_step`` wide), along one axis."""
    lo = np.maximum(new[:, None] - new_step / 2, old[None, :] - old_step / 2)
    hi = np.minimum(new[:, None] + new_step / 2, old[None, :] + old_step / 2)
    return np.clip(hi - lo, 0.0, None) / old_step


def _first_line(e: BaseException) -> str:
    """An exception's message on one line (numpy's and zlib's can run to several)."""
    text = str(e).strip()
    return text.splitlines()[0] if text else type(e).__name__
