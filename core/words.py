"""The words both front ends use for a scored layout: one headline (the objective the
solver minimised, E''' beside it, and coverage), the coverage lines and the verdicts;
how a running job and its result are said is :mod:`camplan.core.app.narration`.

The command line's summary, the window's header, the crew sheet and the JSON all take
their figures from :func:`headline`, so that a number the optimiser lowered is the one
shown first everywhere and coverage that is not met is said in the same words.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the command line's start-up loads neither the kernels nor the views
    from camplan.core.vision.views import HoleRegion, ViewReport

#: How many hole regions a line names before "and N more".
REGIONS_NAMED = 3

ROBUST_NAMES = {
    "n-1": "the mean of the objective over the intact layout and every single failure",
    "worst": "the worst of the objective over the intact layout and every single failure",
}


def plural(n: int, word: str, words: str | None = None) -> str:
    """'1 camera', '2 cameras' (``words``: the plural when it is not word + s)."""
    return f"{n} {word if n == 1 else (words or word + 's')}"


def deg(value: float) -> str:
    """An angle in degrees as the crew reads it: to 0.001 deg, no "-0", no "1e-08"."""
    return f"{round(float(value), 3) + 0.0:g}"


def mm(value: float) -> str:
    """A length in mm as the headline says it: 4 decimals below 1 m, whole mm above."""
    return f"{value:.4f} mm" if abs(value) < 1000 else f"{value:,.0f} mm"


@dataclass(frozen=True)
class Headline:
    """What a layout is worth, as every front end shows it first."""

    objective: float  # what the solver minimised (mm)
    objective_name: str  # what that is, in words
    value: float  # E''' (mm)
    lensed: bool  # some camera has a lens (else every camera sees everything)
    k: int
    share: float  # of the required area seen by >= k cameras
    met: bool  # the coverage requirement holds
    holes: int  # raster points short
    area: str  # the required area, in words
    regions: tuple[HoleRegion, ...] = ()
    region_count: int = 0
    margin: float = 0.0  # mm inside each view a camera counts
    unchecked: float = 0.0  # share of the required area outside the raster (not checked)
    #: the robust mode the plan is solved for, when its figure was not computed for these
    #: cameras (moved since): the objective shown is then the one without failures
    robust_stale: str | None = None
    step: float = 0.0  # the raster's step (mm): coverage is checked at its points
    cameras: int = 0  # how many cameras the layout has

    @property
    def too_few(self) -> str:
        """Without lenses every camera sees everything: coverage k is then missed only
        by a layout of fewer than k cameras; what to say of it ("" when it is not)."""
        if self.lensed or self.met:
            return ""
        return (f"COVERAGE NOT MET: every point of {self.area} must be seen by "
                f"{plural(self.k, 'camera')}, and the layout has "
                f"{plural(self.cameras, 'camera')}")  # fmt: skip

    def to_dict(self) -> dict:
        return {"name": self.objective_name, "value": self.objective, "unit": "mm"}

    @property
    def coverage_words(self) -> str:
        """ "coverage 100.0 % (k = 1, met)" or "coverage 92.3 % (k = 1) NOT MET"."""
        if not self.lensed:
            return self.too_few or "every camera sees the whole field (no lens given)"
        state = "met" if self.met else "NOT MET"
        return f"coverage {100 * self.share:.1f} % of {self.area} (k = {self.k}, {state})"

    @property
    def coverage_brief(self) -> str:
        """'100.0 % met (k = 1)', '92.3 % NOT MET (k = 2)', or 'no lens' (a table's cell)."""
        if not self.lensed:
            return "no lens" if self.met else f"NOT MET (k = {self.k}, {self.cameras} cameras)"
        return f"{100 * self.share:.1f} % {'met' if self.met else 'NOT MET'} (k = {self.k})"

    @property
    def seen_words(self) -> str:
        """'seen by at least 1 camera (100 mm inside its view)'."""
        inside = f", {self.margin:g} mm inside its view" if self.margin > 0 else ""
        where = f" (checked at raster points {self.step:g} mm apart)" if self.step > 0 else ""
        return f"seen by at least {plural(self.k, 'camera')}{inside}{where}"

    @property
    def holes_words(self) -> str:
        """Where the holes are: "" when coverage is met."""
        if self.met:
            return ""
        said = []
        if self.holes:
            named = [r.words() for r in self.regions[:REGIONS_NAMED]]
            more = self.region_count - len(named)
            tail = f"; and {more} more patch{'es' if more > 1 else ''}" if more > 0 else ""
            by = "unseen" if self.k == 1 else f"seen by fewer than {self.k} cameras"
            where = ": " + "; ".join(named) + tail if named else ""
            said.append(f"{self.holes} raster point{'s' if self.holes != 1 else ''} {by}"
                        + where)  # fmt: skip
        if self.unchecked > 0:
            said.append(
                f"{100 * self.unchecked:.1f} % of {self.area} lies outside the raster (the "
                "robot distribution's), where coverage is not checked: use a distribution "
                "of this field"
            )
        return "; ".join(said)

    def text(self) -> str:
        """One short line: the objective, E''' and coverage (the window's header; the
        required area and where the holes are go in its tooltip)."""
        stale = (f" (without failures: the robust {self.robust_stale} figure is not "
                 "recomputed after an edit)" if self.robust_stale else "")  # fmt: skip
        line = f"Objective {mm(self.objective)}{stale}   E''' {mm(self.value)}   "
        raster = f"   Raster {self.step:g} mm" if self.step > 0 else ""
        if not self.lensed:
            seen = "every camera sees the whole field (no lens)"
            if not self.met:
                seen = f"Coverage {self.coverage_brief}"
            return line + seen + raster
        return line + f"Coverage {self.coverage_brief}" + raster

    def lines(self) -> list[str]:
        """The command line's and the sheet's lines."""
        out = [f"objective {mm(self.objective)}: {self.objective_name}"]
        if not self.lensed:
            out.append(self.coverage_words)
        elif self.met:
            out.append(f"coverage met: {100 * self.share:.1f} % of {self.area} {self.seen_words}")
        else:
            of = "the raster points in " if self.unchecked > 0 else ""
            out.append(
                f"COVERAGE NOT MET: {100 * self.share:.1f} % of {of}{self.area} "
                f"{self.seen_words}; {self.holes_words}"
            )
        return out


def not_met_lines(head: Headline, violations) -> list[str]:
    """What a scored layout does not meet, in the reports' words: the coverage line when
    its coverage is not met, then a ``NOT MET:`` line per broken mounting constraint."""
    said = [head.lines()[1]] if not head.met else []
    return said + [f"NOT MET: {v}" for v in violations]


def fit_words(a: float, b: float, digits: int = 4) -> str:
    """ "E''' = 24.8284 exp(-0.1144 N)"; a fit that rises with N reads exp(+...)."""
    return f"E''' = {a:.{digits}f} exp({'-' if b >= 0 else '+'}{abs(b):.{digits}f} N)"


def objective_name(
    lensed: bool, met: bool, robust: str | None = None, unchecked: bool = False
) -> str:
    """What the solver minimised, in words (``met``: no hole on the raster; ``unchecked``:
    part of the required area lies outside the raster)."""
    if robust in ROBUST_NAMES:
        return ROBUST_NAMES[robust]
    if not lensed:
        return "E''' (the paper's risk; every camera sees the whole field)"
    if met and unchecked:
        return ("E''' (no hole on the raster, so none is priced; but the raster does not "
                "reach over all of the required area)")  # fmt: skip
    if met:
        return "E''' (coverage met, so no hole is priced)"
    return (
        "E''' + the price of the coverage holes (by the area they leave unseen: 1 % of the "
        "raster unseen by one camera costs 10 m), so large because the layout does not meet "
        "the requirement"
    )


def headline(
    report: ViewReport,
    value: float,
    lensed: bool,
    solver: dict | None = None,
    robust_mode: str | None = None,
    regions: bool = True,
) -> Headline:
    """The headline of a layout scored as ``report`` (E''' ``value``); ``solver``: the
    layout's solver record (a ``robust`` entry there is what was minimised);
    ``robust_mode``: the plan's own robust option, said when the record has no robust
    figure for these cameras (they were moved since); ``regions`` False: where the holes
    lie is not named (a drag's header: its one line says coverage, the tooltip waits for
    the drop)."""
    rb = (solver or {}).get("robust") or {}
    robust = rb.get("mode") if isinstance(rb, dict) else None
    robust = robust if isinstance(robust, str) else None  # (a file's record, checked)
    robust_mode = robust_mode if isinstance(robust_mode, str) else None
    met = report.met
    priced = not len(report.holes)  # (what the objective's name says: holes priced or not)
    if robust in ROBUST_NAMES and isinstance(rb.get("value"), (int, float)):
        objective = float(rb["value"])
    else:
        robust = None
        objective = float(report.objective) if lensed else float(value)
    named = report.regions() if lensed and not met and regions else []
    stale = robust_mode if robust is None and robust_mode in ROBUST_NAMES else None
    name = objective_name(lensed, priced, robust, float(getattr(report, "unchecked", 0.0)) > 0)
    if stale:
        name += (f"; not the objective this plan is solved for ({ROBUST_NAMES[stale]}), which "
                 "Optimise computes again")  # fmt: skip
    return Headline(
        objective=objective,
        objective_name=name,
        value=float(value),
        lensed=lensed,
        k=report.k,
        share=float(report.share),
        met=met,
        holes=int(len(report.holes)),
        area=_area_words(report.area),
        regions=tuple(named[:REGIONS_NAMED]),
        region_count=len(named),
        margin=float(getattr(report, "margin", 0.0)),
        unchecked=float(getattr(report, "unchecked", 0.0)),
        robust_stale=stale,
        step=float(report.scenario.raster.step) if report.scenario is not None else 0.0,
        cameras=int(report.counts.max()) if not lensed and report.counts.size else 0,
    )


#: What to try when no layout meets the coverage requirement.
COVERAGE_HINT = (
    "more cameras, a wider lens, cameras higher up (--height, --height-range), or turned "
    "and aimed (--orientation, --optimize-orientation) may meet it"
)


def coverage_lines(rep: ViewReport) -> list[str]:
    """Coverage, holes and pixel size of a layout with real cameras, in words: the
    command line's report and the window's lens panel both say it so."""
    h = headline(rep, rep.value, True)
    lines = h.lines()[1:]
    px = rep.pixels_dict()
    if px["worst_mm_per_px"] is not None:
        flag = "  BELOW THE THRESHOLD" if px["below_threshold"] else ""
        lines.append(
            f"pixels: worst {px['worst_mm_per_px']:.2f} mm/px, the ball is at least "
            f"{px['min_ball_px']:.1f} px across (threshold "
            f"{px['threshold_px']:g} px){flag}"
        )
    return lines


def _area_words(area) -> str:
    from camplan.core.vision.views import area_words

    return area_words(area)


#: The exit status of a command that wrote its outputs but whose result misses a
#: requirement: coverage, a mounting constraint (documented in the README).
EXIT_UNMET = 3

_RED = "\033[1;31m"
_GREEN = "\033[32m"
_RESET = "\033[0m"


def coloured(stream) -> bool:
    """Whether verdicts on ``stream`` are in colour: a terminal, and NO_COLOR unset or
    empty (https://no-color.org)."""
    if os.environ.get("NO_COLOR", ""):
        return False
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError, OSError):  # no stream, or a closed one
        return False


def paint(stream, text: str, ok: bool = False) -> str:
    """``text`` in red (green when ``ok``) on a terminal; as it is elsewhere."""
    if not coloured(stream):
        return text
    return f"{_GREEN if ok else _RED}{text}{_RESET}"


def say_unmet(err, lines: list, what: str = "") -> int:
    """Say on ``err`` (even with --quiet: never shown as if fine) each requirement the
    result misses, one line each, in red on a terminal; returns :data:`EXIT_UNMET`
    when there is one, else 0. ``what``: whose result it is ("N = 4: ")."""
    for line in lines:
        err.write(f"camplan: {paint(err, what + line)}\n")
    return EXIT_UNMET if lines else 0
