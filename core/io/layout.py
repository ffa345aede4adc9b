"""Layout files for venue crews: versioned JSON (readable back) and a CSV coordinate sheet.

A layout is a :class:`~camplan.core.plan.Plan` whose cameras have been scored. Its file
is the plan's file, ``"format": "camplan-layout", "version": 2``::

    {"format", "version", "camplan_version", "created",
     "field": {...}, "model": {r_R, z_R, r_B, camera_height, grid_step, area, search_range},
     "distribution": {"source", "sha256", "shape", "path"},   # path: relative to the file
     "cameras": [{"id", "x", "y", "z", "fixed",              # mm
                  "lens": {"hfov_deg", "vfov_deg", "resolution": [w, h]} or null,
                  "orientation": {"pitch", "yaw", "roll"}}, ...],   # degrees
     "constraints": {"trusses", "regions", "forbidden", "min_spacing", "snap",
                     "height_range"},
     "options": {"seed", "restarts"},                        # how to solve it again
     "objective": {"name": "E'''", "value", "unit": "mm", "with_hole_penalty"},
     "solver": {"name", "seed", "restarts", "iterations", "elapsed_s", ...} or null,
     "coverage": {"k", "share", "holes": [[x, y], ...], "hole_count"},
     "pixels": {"worst_mm_per_px", "min_ball_px", "threshold_px", "below_threshold"},
     "feasible": true, "violations": []}

Version 1 files (no ``path``, no ``options``) are still read. A camera with
"lens": null sees the whole raster area (the paper's assumption).

CSV: header ``camera,x_mm,y_mm,z_mm,lens,hfov_deg,vfov_deg,width_px,height_px,pitch_deg,
yaw_deg,roll_deg,aim_x_mm,aim_y_mm`` (the lens columns empty for a camera without one),
one row per camera.
All writes are atomic.
"""

from __future__ import annotations

from datetime import datetime, timezone
from pathlib import Path

from camplan.core._version import __version__
from camplan.core.errors import CamplanError, FileFormatError
from camplan.core.io.crew import crew_csv
from camplan.core.model.constraints import Constraints
from camplan.core.model.distribution import Distribution
from camplan.core.model.scenario import Scenario
from camplan.core.plan import FORMAT, VERSION, Plan, PlanParts, SolverOptions, read_json
from camplan.core.system import atomic_write_text, strict_json
from camplan.core.vision.calibration import VenueCalibration, venue_calibration
from camplan.core.vision.risk import evaluate
from camplan.core.vision.views import ViewReport, optics_list, view_report
from camplan.core.words import Headline, headline

__all__ = ["FORMAT", "VERSION", "Layout"]

_KNOWN_KEYS = {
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
    "options",
    "feasible",
    "violations",
    "fixed_notes",
    "ssl_vision",
    "calibration",
    "seams",
}


class Layout(PlanParts):
    """A plan's cameras scored: the objective, coverage, pixels, and how they were found.

    ``Layout(scenario, cameras, ...)`` builds the plan from its parts (the form scripts
    use); :meth:`of` wraps an existing :class:`~camplan.core.plan.Plan`. The plan's parts
    read through (``layout.scenario``, ``layout.cameras``, ``layout.optics``, ...).
    ``violations`` lists the mounting constraints the cameras break (empty: feasible).
    """

    def __init__(
        self,
        scenario: Scenario,
        cameras,
        fixed=None,
        ids=None,
        value: float | None = None,
        solver: dict | None = None,
        created: str | None = None,
        extra: dict | None = None,
        optics=None,
        constraints=None,
        coverage_k: int = 1,
        options: SolverOptions | None = None,
        distribution_file: str | None = None,
        *,
        plan: Plan | None = None,
        report: ViewReport | None = None,
    ):
        if plan is None:
            cams = scenario.cameras_array(cameras)
            plan = Plan(
                scenario,
                cams,
                fixed,
                ids,
                None if optics is None else tuple(optics_list(optics, len(cams))),
                constraints if constraints is not None else Constraints(),
                coverage_k,
                options or SolverOptions(),
                distribution_file,
            )
        if plan.n_cameras == 0:
            raise CamplanError("cameras: a layout needs at least one camera")
        self.plan = plan
        self.solver = solver
        self.created = created
        self.extra = dict(extra or {})
        # ``report``: the plan's cameras already scored at its coverage and margin (a solve's
        # result), so that a result is scored once, not again here
        self.report = report if report is not None else view_report(
            plan.scenario,
            plan.cameras,
            list(plan.optics),
            plan.coverage_k,
            plan.coverage_area,
            margin=plan.coverage_margin,
        )  # fmt: skip
        if value is None:
            value = (
                self.report.value
                if any(o.limited for o in plan.optics)
                else evaluate(plan.scenario, plan.cameras)
            )
        self.value = float(value)
        self.violations = plan.constraints.violations(plan.cameras, free=~plan.fixed)
        #: what the fixed cameras would break were they judged (notes, not violations)
        self.fixed_notes = plan.constraints.fixed_findings(plan.cameras, ~plan.fixed)

    @classmethod
    def of(cls, plan: Plan, value=None, solver=None, extra=None, created=None,
           report: ViewReport | None = None) -> Layout:  # fmt: skip
        """The layout of ``plan``'s cameras, scored (``report``: as it was already, see
        :class:`Layout`)."""
        return cls(
            plan.scenario,
            plan.cameras,
            value=value,
            solver=solver,
            extra=extra,
            created=created,
            plan=plan,
            report=report,
        )

    @property
    def headline(self) -> Headline:
        """The objective the solver minimised, E''' and coverage: what every front end
        shows first (see :mod:`camplan.core.words`)."""
        lensed = any(o.lens is not None for o in self.optics)
        plan = getattr(self, "plan", None)
        mode = plan.options.robust if plan is not None else None
        return headline(self.report, self.value, lensed, self.solver, mode)

    @property
    def feasible(self) -> bool:
        """Every mounting constraint holds."""
        return not self.violations

    @property
    def ssl_vision(self) -> VenueCalibration:
        """The cameras as ssl-vision will hold them: ids, tiles, whether each can be
        calibrated, the seams (see :mod:`camplan.core.vision.calibration`); made when first
        asked for."""
        got = self.__dict__.get("_ssl_vision")
        if got is None:
            m = self.plan.scenario.model
            p = self.plan
            known = p.ssl_vision_ids() if p.ssl_vision_known else None
            got = venue_calibration(p.scenario.field, p.cameras, list(p.optics), m.z_R, m.r_B,
                                    known, p.ssl_vision_total)  # fmt: skip
            self.__dict__["_ssl_vision"] = got
        return got

    @property
    def calibration_unmet(self) -> list[str]:
        """The plan's ssl-vision requirements its cameras miss, in the reports' words."""
        p = self.plan
        if not (p.require_calibration or p.min_seam_mm is not None):
            return []
        return self.ssl_vision.not_met(p.require_calibration, p.min_seam_mm)

    def rescored(self, scenario: Scenario | None = None) -> Layout:
        """The same cameras scored (again) in ``scenario`` (default: its own)."""
        plan = self.plan if scenario is None else self.plan.with_scenario(scenario)
        return Layout.of(plan, solver=self.solver, extra=dict(self.extra), created=self.created)

    # -- JSON -------------------------------------------------------------------------------
    def to_dict(self, path=None) -> dict:
        """The file's contents; ``path`` is where it is written (the distribution's path
        is stored relative to it when it lies beside or below)."""

        d = self.plan.to_dict(path)
        out = {
            "format": d.pop("format"),
            "version": d.pop("version"),
            "camplan_version": __version__,
            "created": self.created or datetime.now(timezone.utc).isoformat(timespec="seconds"),
        }
        out.update(d)
        out["objective"] = {
            "name": "E'''",
            "value": self.value,
            "unit": "mm",
            "with_hole_penalty": self.report.objective,
            "minimised": self.headline.to_dict(),
        }
        out["solver"] = self.solver
        out["coverage"] = self.report.coverage_dict()
        out["pixels"] = self.report.pixels_dict()
        out["feasible"] = self.feasible
        out["violations"] = list(self.violations)
        out["fixed_notes"] = list(self.fixed_notes)
        sv = self.ssl_vision
        uncal = self.extra.get("uncalibrated_cameras")
        for cam, sid in zip(out["cameras"], sv.ids):
            cam["ssl_vision_id"] = sid
            if uncal is not None:
                cam["uncalibrated"] = cam["id"] in uncal
        out["ssl_vision"] = {
            **out.get("ssl_vision", {}),
            "note": sv.note,
            "met": not self.calibration_unmet,
            "not_met": self.calibration_unmet,
        }
        out["calibration"] = [
            {"camera": cid, **f.to_dict(), "tz_mm": None if tz is None else round(tz, 1)}
            for cid, f, tz in zip(self.plan.ids, sv.feasibility, sv.tz)
            if f is not None
        ]  # fmt: skip
        out["seams"] = [s.to_dict() for s in sv.seams]
        out.update({k: v for k, v in self.extra.items() if k not in _KNOWN_KEYS})
        return out

    def to_json(self, path=None) -> str:
        return strict_json(self.to_dict(path)) + "\n"

    def save(self, path) -> None:
        atomic_write_text(path, self.to_json(path))

    def to_csv(self) -> str:
        """The crew's CSV (see :func:`camplan.core.io.crew.crew_csv`)."""
        return crew_csv(self)

    def save_csv(self, path) -> None:
        atomic_write_text(path, self.to_csv())

    @classmethod
    def load(cls, path, distribution: Distribution | None = None, uniform: bool = False) -> Layout:
        """Read a layout (plan) file; a malformed file raises FileFormatError naming the key.

        The plan's distribution is loaded from the path the file names (relative to the
        file's folder); a missing or changed one raises
        :class:`~camplan.core.plan.DistributionMissing` unless ``distribution`` or
        ``uniform`` says what to use instead. Version 1 files named their distribution
        only by source: they are scored on it when it is still there with the same
        sha256, else on a uniform distribution with ``layout.extra['warnings']`` saying so.
        """
        path = Path(path)
        return cls.from_dict(
            read_json(path),
            distribution=distribution,
            where=str(path),
            base_dir=path.parent,
            uniform=uniform,
        )

    @classmethod
    def from_dict(
        cls,
        data,
        distribution: Distribution | None = None,
        where: str = "layout",
        base_dir=None,
        uniform: bool = False,
    ) -> Layout:
        warnings: list = []
        plan = Plan.from_dict(
            data,
            where=where,
            base_dir=base_dir,
            distribution=distribution,
            uniform=uniform,
            warnings=warnings,
        )
        obj = data.get("objective")
        if obj is not None and not isinstance(obj, dict):
            raise FileFormatError(where, "key 'objective': must be an object")
        solver = _solver_record(data.get("solver"), where)
        extra = {k: v for k, v in data.items() if k not in _KNOWN_KEYS}
        if warnings:
            extra["warnings"] = warnings
        created = data.get("created")
        return cls.of(
            plan,
            solver=solver,
            extra=extra,
            created=created if isinstance(created, str) else None,
        )


def _solver_record(solver, where):
    """The file's record of the solve that made it, checked where the reports read it."""
    if solver is None:
        return None
    if not isinstance(solver, dict):
        raise FileFormatError(where, "key 'solver': must be an object or null")
    active = solver.get("active_constraints", [])
    if not isinstance(active, list) or not all(isinstance(a, str) for a in active):
        raise FileFormatError(where, "key 'solver.active_constraints': must be a list of text")
    sn = solver.get("snapped")
    if sn is not None:
        keys = ("grid_mm", "objective_before", "objective_after")
        if not isinstance(sn, dict) or not all(
            isinstance(sn.get(k), (int, float)) and not isinstance(sn.get(k), bool) for k in keys
        ):
            raise FileFormatError(
                where, "key 'solver.snapped': must hold the numbers " + ", ".join(keys)
            )
    rb = solver.get("robust")
    if rb is not None:
        from camplan.core.solver import ROBUST

        if not isinstance(rb, dict):
            raise FileFormatError(where, "key 'solver.robust': must be an object or null")
        mode = rb.get("mode")
        if not (isinstance(mode, str) and mode in ROBUST):
            raise FileFormatError(
                where,
                f"key 'solver.robust.mode': must be one of {', '.join(ROBUST)}, got {mode!r}"[:200],
            )
        value = rb.get("value")
        if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))):
            raise FileFormatError(where, "key 'solver.robust.value': must be a number")
    return solver
