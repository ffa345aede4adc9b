"""Layout files for venue crews: versioned JSON (readable back) and a CSV coordinate sheet.

JSON, ``"format": "camplan-layout", "version": 1``::

    {"format", "version", "camplan_version", "created",
     "field": {...}, "model": {r_R, z_R, r_B, camera_height, grid_step, area, search_range},
     "distribution": {"source", "sha256", "shape"},
     "cameras": [{"id", "x", "y", "z", "fixed",              # mm
                  "lens": {"hfov_deg", "vfov_deg", "resolution": [w, h]} or null,
                  "orientation": {"pitch", "yaw", "roll"}}, ...],   # degrees
     "objective": {"name": "E'''", "value", "unit": "mm", "with_hole_penalty"},
     "solver": {"name", "seed", "restarts", "iterations", "elapsed_s", ...} or null,
     "constraints": {"trusses", "regions", "forbidden", "min_spacing", "snap",
                     "height_range"},
     "coverage": {"k", "share", "holes": [[x, y], ...], "hole_count"},
     "pixels": {"worst_mm_per_px", "min_ball_px", "threshold_px", "below_threshold"}}

A camera with "lens": null sees the whole raster area (the paper's assumption).

CSV: header ``camera,x_mm,y_mm,z_mm``, one row per camera.
All writes are atomic.
"""

from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from camplan.core._io import atomic_write_text
from camplan.core.distribution import Distribution
from camplan.core.errors import CamplanError, FileFormatError
from camplan.core.field import Field
from camplan.core.model import Model, Raster
from camplan.core.risk import evaluate
from camplan.core.scenario import Scenario, SearchRange

FORMAT = "camplan-layout"
VERSION = 1


@dataclass
class Layout:
    """Cameras in a scenario, with the objective and how they were found."""

    scenario: Scenario
    cameras: np.ndarray  # (N, 3) mm
    fixed: np.ndarray | None = None  # (N,) bool
    ids: list | None = None
    value: float | None = None  # E''' (mm); computed when None
    solver: dict | None = None
    created: str | None = None
    extra: dict = field(default_factory=dict)
    optics: list | None = None  # per camera Optic (lens or None, orientation)
    constraints: object | None = None  # camplan.core.constraints.Constraints
    coverage_k: int = 1

    def __post_init__(self):
        self.cameras = self.scenario.cameras_array(self.cameras)
        n = self.cameras.shape[0]
        self.fixed = (
            np.zeros(n, bool)
            if self.fixed is None
            else np.asarray(self.fixed, dtype=bool).reshape(n)
        )
        self.ids = list(range(1, n + 1)) if self.ids is None else [int(i) for i in self.ids]
        if len(self.ids) != n or len(set(self.ids)) != n:
            raise CamplanError("cameras: ids must be unique, one per camera")
        from camplan.core.constraints import Constraints
        from camplan.core.views import optics_list, view_report

        self.optics = optics_list(self.optics, n)
        if self.constraints is None:
            self.constraints = Constraints()
        self.report = view_report(self.scenario, self.cameras, self.optics, self.coverage_k)
        if self.value is None:
            self.value = (
                self.report.value
                if any(o.limited for o in self.optics)
                else evaluate(self.scenario, self.cameras)
            )

    def rescored(self, scenario: Scenario | None = None) -> Layout:
        """The same cameras scored (again) in ``scenario`` (default: its own)."""
        sc = scenario or self.scenario
        return Layout(
            sc,
            self.cameras,
            self.fixed,
            self.ids,
            None,
            self.solver,
            self.created,
            dict(self.extra),
            self.optics,
            self.constraints,
            self.coverage_k,
        )

    # -- JSON -------------------------------------------------------------------------------
    def to_dict(self) -> dict:
        from camplan.core import __version__

        sc = self.scenario
        d = sc.to_dict()
        return {
            "format": FORMAT,
            "version": VERSION,
            "camplan_version": __version__,
            "created": self.created or datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "field": d["field"],
            "model": d["model"],
            "distribution": d["distribution"],
            "cameras": [
                {
                    "id": cid,
                    "x": _r(c[0]),
                    "y": _r(c[1]),
                    "z": _r(c[2]),
                    "fixed": bool(f),
                    "lens": None if o.lens is None else o.lens.to_dict(),
                    "orientation": o.orientation.to_dict(),
                }
                for cid, c, f, o in zip(self.ids, self.cameras, self.fixed, self.optics)
            ],
            "objective": {
                "name": "E'''",
                "value": self.value,
                "unit": "mm",
                "with_hole_penalty": self.report.objective,
            },
            "solver": self.solver,
            "constraints": self.constraints.to_dict(),
            "coverage": self.report.coverage_dict(),
            "pixels": self.report.pixels_dict(),
            **self.extra,
        }

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2, allow_nan=False) + "\n"

    def save(self, path) -> None:
        atomic_write_text(path, self.to_json())

    def to_csv(self) -> str:
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["camera", "x_mm", "y_mm", "z_mm"])
        for cid, c in zip(self.ids, self.cameras):
            w.writerow([cid, f"{c[0]:.1f}", f"{c[1]:.1f}", f"{c[2]:.1f}"])
        return buf.getvalue()

    def save_csv(self, path) -> None:
        atomic_write_text(path, self.to_csv())

    @classmethod
    def load(cls, path, distribution: Distribution | None = None) -> Layout:
        """Read a layout JSON file; a malformed file raises FileFormatError naming the bad key.

        The cameras are scored again on ``distribution`` if given, else on the
        distribution the file names when that is ``uniform``; otherwise on a
        uniform distribution, with ``layout.extra['warnings']`` saying so.
        """
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except FileNotFoundError:
            raise FileFormatError(path, "no such file") from None
        except (OSError, UnicodeDecodeError) as e:
            raise FileFormatError(path, f"cannot be read ({e})") from None
        try:
            data = json.loads(text)
        except json.JSONDecodeError as e:
            raise FileFormatError(
                path, f"not JSON: {e.msg} at line {e.lineno}, column {e.colno}"
            ) from None
        return cls.from_dict(data, distribution=distribution, where=str(path))

    @classmethod
    def from_dict(
        cls, data, distribution: Distribution | None = None, where: str = "layout"
    ) -> Layout:
        r = _Reader(where)
        if not isinstance(data, dict):
            r.fail("", "the top level must be a JSON object")
        if data.get("format") != FORMAT:
            r.fail("format", f"must be {FORMAT!r}, got {data.get('format')!r}")
        version = data.get("version")
        if version != VERSION:
            r.fail(
                "version",
                f"version {version!r} is not supported (this camplan reads version {VERSION})",
            )
        fd = r.obj(data, "field")
        try:
            fld = Field.from_dict(fd)
        except (CamplanError, TypeError) as e:
            r.fail("field", str(e))
        md = r.obj(data, "model")
        try:
            model = Model(
                **{k: r.num(md, k, "model") for k in ("r_R", "z_R", "r_B", "camera_height")}
            )
            area = r.obj(md, "area", "model")
            raster = Raster(
                *(r.num(area, k, "model.area") for k in ("xmin", "xmax", "ymin", "ymax")),
                step=r.num(md, "grid_step", "model"),
            )
            srd = r.obj(md, "search_range", "model")
            sr = SearchRange(
                *(r.num(srd, k, "model.search_range") for k in ("xmin", "xmax", "ymin", "ymax"))
            )
        except CamplanError as e:
            if isinstance(e, FileFormatError):
                raise
            r.fail("model", str(e))
        dd = r.obj(data, "distribution")
        warnings = []
        if distribution is None:
            source = dd.get("source")
            if source != "uniform":
                warnings.append(
                    f"the layout was scored on distribution {source!r} "
                    f"(sha256 {str(dd.get('sha256'))[:12]}...), which was not given: "
                    "scored on a uniform distribution instead"
                )
            sc = Scenario(fld, model, raster, None, sr)
        else:
            try:
                sc = Scenario(fld, model, distribution.raster, distribution, sr)
            except CamplanError as e:
                r.fail("distribution", str(e))
        cams = data.get("cameras")
        if not isinstance(cams, list) or not cams:
            r.fail("cameras", "must be a non-empty list")
        from camplan.core.camera import DOWN, Lens, Orientation
        from camplan.core.constraints import Constraints
        from camplan.core.views import Optic

        xyz, fixed, ids, optics = [], [], [], []
        for i, c in enumerate(cams):
            key = f"cameras[{i}]"
            if not isinstance(c, dict):
                r.fail(key, "must be an object")
            try:
                lens = None if c.get("lens") is None else Lens.from_dict(c["lens"], f"{key}.lens")
                ori = (
                    DOWN
                    if c.get("orientation") is None
                    else Orientation.from_dict(c["orientation"], f"{key}.orientation")
                )
            except CamplanError as e:
                r.fail(f"{key}.lens", str(e))
            optics.append(Optic(lens, ori))
            xyz.append([r.num(c, k, key) for k in ("x", "y", "z")])
            f = c.get("fixed", False)
            if not isinstance(f, bool):
                r.fail(f"{key}.fixed", f"must be true or false, got {f!r}")
            fixed.append(f)
            cid = c.get("id", i + 1)
            if isinstance(cid, bool) or not isinstance(cid, int):
                r.fail(f"{key}.id", f"must be a whole number, got {cid!r}")
            ids.append(cid)
        obj = data.get("objective")
        if obj is not None and not isinstance(obj, dict):
            r.fail("objective", "must be an object")
        solver = data.get("solver")
        if solver is not None and not isinstance(solver, dict):
            r.fail("solver", "must be an object or null")
        known = {
            "format",
            "version",
            "camplan_version",
            "created",
            "field",
            "model",
            "distribution",
            "cameras",
            "objective",
            "solver",
            "constraints",
            "coverage",
            "pixels",
        }
        try:
            cons = Constraints.from_dict(data.get("constraints"))
        except CamplanError as e:
            r.fail("constraints", str(e))
        cov = data.get("coverage") or {}
        k = cov.get("k", 1) if isinstance(cov, dict) else 1
        if isinstance(k, bool) or not isinstance(k, int) or not 1 <= k <= 8:
            r.fail("coverage.k", f"must be a whole number from 1 to 8, got {k!r}")
        extra = {k: v for k, v in data.items() if k not in known}
        if warnings:
            extra["warnings"] = warnings
        try:
            return cls(
                sc,
                np.array(xyz),
                np.array(fixed),
                ids,
                None,
                solver,
                data.get("created"),
                extra,
                optics,
                cons,
                k,
            )
        except CamplanError as e:
            r.fail("cameras", str(e))


def _r(v: float) -> float:
    return round(float(v), 3)


class _Reader:
    """Small helpers that turn a bad key into a FileFormatError naming it."""

    def __init__(self, where: str):
        self.where = where

    def fail(self, key: str, message: str):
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
        v = d[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            self.fail(full, f"must be a finite number, got {v!r}")
        return float(v)
