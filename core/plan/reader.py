"""Reading a plan file: the JSON read within limits and checked as text (a file cut
short, a constant JSON does not have, a number too large), the distribution it names found
and checked, and the errors that name the key where a value is wrong."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import NoReturn

from camplan.core.errors import CamplanError, FileFormatError, ParameterError
from camplan.core.model.camera import Lens
from camplan.core.model.distribution import Distribution
from camplan.core.system import input_kind_problem, read_limited
from camplan.core.validate import (
    number,
)

FORMAT = "camplan-layout"
VERSION = 2
READABLE_VERSIONS = (1, 2)


class DistributionMissing(FileFormatError):
    """A plan names a distribution file that is missing or holds another grid.

    Attributes
    ----------
    plan_path : str
        The plan file.
    dist_path : str or None
        The distribution file the plan names (absolute), or None when it was never saved.
    reason : str
        What is wrong ("no such file", "its sha256 differs", ...).
    sha256 : str or None
        The sha256 of the grid the plan was made with, as the plan file records it.
    """

    def __init__(self, plan_path, dist_path, reason: str, sha256: str | None = None):
        self.plan_path = str(plan_path)
        self.dist_path = None if dist_path is None else str(dist_path)
        self.reason = reason
        self.sha256 = sha256 if isinstance(sha256, str) else None
        what = self.dist_path or "(never saved)"
        super().__init__(
            plan_path,
            f"distribution {what}: {reason}; give --distribution FILE or --uniform to say "
            "what to score on instead",
        )
        self._made_with = (plan_path, dist_path, reason, sha256)

    def window_text(self) -> str:
        """The same in the window's words (no command-line options)."""
        what = f"the robot distribution {self.dist_path}" if self.dist_path else (
            "a robot distribution that was never saved")  # fmt: skip
        return (
            f"The plan {self.plan_path} is scored on {what}, but {self.reason}.\n\n"
            "Choose the distribution file to score it on, or use a uniform distribution."
        )


def _cut_short(text: str, pos: int) -> bool:
    """Whether JSON ``text`` that fails at ``pos`` was cut short: it fails in its last 64
    characters and ends with brackets (or a string) still open."""
    if len(text.rstrip()) - pos > 64:
        return False
    depth, in_string, escaped = 0, False, False
    for ch in text:
        if in_string:
            if escaped:
                escaped = False
            elif ch == "\\":
                escaped = True
            elif ch == '"':
                in_string = False
        elif ch == '"':
            in_string = True
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
    return in_string or depth > 0


def known_ids(pairs, ids) -> tuple:
    """The (camera id, ssl-vision id) pairs of a plan, checked against its camera ids."""
    out = []
    try:
        items = [(int(c), int(s)) for c, s in (pairs or ())]
    except (TypeError, ValueError):
        raise ParameterError("ssl_vision.venue_ids", "must be (camera id, ssl-vision id) "
                             "pairs") from None  # fmt: skip
    seen: set = set()
    for c, s in items:
        if c not in ids:
            raise ParameterError("ssl_vision.venue_ids", f"camera {c} is not one of the plan's")
        if s in seen:
            raise ParameterError("ssl_vision.venue_ids", f"ssl-vision id {s} is given twice")
        seen.add(s)
        out.append((c, s))
    return tuple(sorted(out))


def read_json(path) -> dict:
    """A plan or layout file's JSON, with errors that name the file, line and column."""
    path = Path(path)
    problem = input_kind_problem(path)
    if problem:
        raise FileFormatError(path, problem)
    try:
        text = read_limited(path, MAX_JSON_BYTES).decode("utf-8")
    except FileNotFoundError:
        raise FileFormatError(path, "no such file") from None
    except UnicodeDecodeError as e:
        raise FileFormatError(
            path, f"not UTF-8 text ({e.reason} at byte offset {e.start})"
        ) from None
    except (OSError, ValueError) as e:
        raise FileFormatError(path, f"cannot be read ({e})") from None
    try:
        data = json.loads(
            text, parse_constant=_no_constant, parse_int=_bounded_int, parse_float=_finite_float
        )
        _check_text(data, path)
        return data
    except json.JSONDecodeError as e:
        # nothing but white space after where it failed, or the text stops inside its
        # last value with brackets left open (a file cut short mid-number or mid-string)
        if e.pos >= len(text.rstrip()) or _cut_short(text, e.pos):
            raise FileFormatError(
                path,
                f"the file ends early, at line {e.lineno}, column {e.colno} (byte "
                f"{len(text.encode('utf-8'))}), before its JSON does: cut short while it was "
                "written or copied?",
            ) from None
        raise FileFormatError(
            path, f"not JSON: {e.msg.removesuffix(' at')} at line {e.lineno}, column {e.colno}"
        ) from None
    except RecursionError:
        raise FileFormatError(path, "not JSON this program reads: nested too deeply") from None
    except ValueError as e:
        raise FileFormatError(path, f"not JSON this program reads: {e}") from None


#: The largest plan or layout file read (a plan of the most cameras is well under 1 MB).
MAX_JSON_BYTES = 64 << 20
#: The most digits an integer in a plan file may have.
MAX_INT_DIGITS = 30


def _check_text(obj, path, where: str = "") -> None:
    """No text of the file may hold a lone surrogate (an escape like \\ud800 that is
    not half of a pair): it cannot be printed or written back."""
    stack = [(obj, where)]
    while stack:
        o, at = stack.pop()
        if isinstance(o, str):
            try:
                o.encode("utf-8")
            except UnicodeEncodeError:
                raise FileFormatError(
                    path, f"key {at or '(top)'!r}: text with a lone surrogate escape (\\ud8..)"
                ) from None
        elif isinstance(o, dict):
            for k, v in o.items():
                stack.append((k, at))
                stack.append((v, f"{at}.{k}" if at else str(k)))
        elif isinstance(o, list):
            stack.extend((v, f"{at}[{i}]") for i, v in enumerate(o))


def _no_constant(name: str):
    raise ValueError(f"{name} is not a number JSON allows (strict JSON: no NaN or Infinity)")


def _finite_float(text: str) -> float:
    v = float(text)
    if not math.isfinite(v):
        raise ValueError(f"{text} is out of range for a number (finite numbers only)")
    return v


def _bounded_int(text: str) -> int:
    if len(text.lstrip("-")) > MAX_INT_DIGITS:
        raise ValueError(f"an integer of {len(text.lstrip('-'))} digits is not a plan's number")
    return int(text)


def lens_of(d, where):
    if not isinstance(d, dict):
        raise ParameterError(where, f"must be an object, got {d!r}")
    return Lens.from_dict(d, where)


def read_distribution(dd, version, where, base_dir, distribution, uniform, warnings):
    """(Distribution or None for uniform, its absolute file or None)."""
    if distribution is not None:
        return distribution, (
            None if distribution.source == "uniform" else _existing(distribution.source)
        )
    source = dd.get("source")
    if uniform or source == "uniform":
        return None, None
    sha = dd.get("sha256")
    rel = dd.get("path") if version >= 2 else None
    if version < 2:
        # Version 1 stored only the distribution's source: use it when it is still
        # there with the same grid, else score on a uniform distribution and say so.
        cand = _resolve(source, base_dir) if isinstance(source, str) else None
        if cand is not None and cand.is_file():
            try:
                d = Distribution.load(cand)
                if d.sha256 == sha:
                    return d, str(cand)
            except CamplanError:
                pass
        warnings.append(
            f"the layout was scored on distribution {source!r} "
            f"(sha256 {str(sha)[:12]}...), which was not given: "
            "scored on a uniform distribution instead"
        )
        return None, None
    if rel is None:
        raise DistributionMissing(where, None, f"{source!r} was not saved with the plan", sha)
    if not isinstance(rel, str):
        raise FileFormatError(where, f"key 'distribution.path': must be a string, got {rel!r}")
    p = _resolve(rel, base_dir)
    if p.is_dir():
        raise DistributionMissing(where, p, "it is a folder, not a .npz file", sha)
    if p.exists() and not p.is_file():
        raise DistributionMissing(where, p, "it is not a regular file (a device or FIFO?)", sha)
    if not p.is_file():
        raise DistributionMissing(where, p, "no such file", sha)
    try:
        d = Distribution.load(p)
    except FileFormatError as e:
        raise DistributionMissing(where, p, f"cannot be read ({e})", sha) from None
    if sha is not None and d.sha256 != sha:
        raise DistributionMissing(
            where,
            p,
            "it holds another grid than the plan was made with (its sha256 differs)",
            sha,
        )
    return d, str(p)


def files_a_plan_reads(path) -> list:
    """The files besides itself that reading the plan file ``path`` reads: the robot
    distribution it names (as :meth:`Plan.from_dict` finds it), as absolute paths. A
    file that cannot be read as a plan names none (reading it says why)."""
    try:
        data = read_json(path)
    except CamplanError:
        return []
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        return []
    dd = data.get("distribution")
    if not isinstance(dd, dict) or dd.get("source") == "uniform":
        return []
    named = dd.get("path") if data.get("version") == 2 else dd.get("source")
    if not isinstance(named, str) or not named or "\0" in named:
        return []
    return [_resolve(named, Path(os.path.abspath(path)).parent)]


def _resolve(rel: str, base_dir) -> Path:
    p = Path(rel)
    if not p.is_absolute() and base_dir is not None:
        p = Path(base_dir) / p
    return p.absolute()


def _existing(source: str) -> str | None:
    p = Path(source)
    return str(p.absolute()) if p.is_file() else None


def relative_path(dist_file: str | None, plan_path) -> str | None:
    """``dist_file`` relative to the plan's folder when it lies beside or below it."""
    if dist_file is None:
        return None
    if plan_path is None:
        return dist_file
    base = Path(os.path.abspath(Path(plan_path).parent))
    target = Path(os.path.abspath(dist_file))
    try:
        return target.relative_to(base).as_posix()
    except ValueError:
        return str(target)


def rounded(v: float) -> float:
    return round(float(v), 3) + 0.0  # + 0.0: no "-0.0" in the file


class Reader:
    """Small helpers that turn a bad key into a FileFormatError naming it."""

    def __init__(self, where: str):
        self.where = where

    def fail(self, key: str, message: str) -> NoReturn:
        raise FileFormatError(self.where, f"key {key!r}: {message}" if key else message)

    def obj(self, d: dict, key: str, parent: str = "") -> dict:
        full = f"{parent}.{key}" if parent else key
        v = d.get(key)
        if not isinstance(v, dict):
            self.fail(full, "missing" if v is None else "must be an object")
        return v

    def num(self, d: dict, key: str, parent: str = "") -> float:
        full = f"{parent}.{key}" if parent else key
        if key not in d:
            self.fail(full, "missing")
        try:
            return number(full, d[key], what="a finite number")
        except ParameterError as e:
            self.fail(full, str(e).split(": ", 1)[1])


def area_json(area):
    """A plan's required area as its file holds it: "playing", "raster" or [4 numbers]."""
    if area is None:
        return "playing"
    return area if isinstance(area, str) else [rounded(v) for v in area]
